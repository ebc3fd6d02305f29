"""One colour per method, shared by the rendered figures and the report's plots.

The capture is neutral grey everywhere; each interpolator keeps its colour in
every video and graph, so a viewer learns it once.  Colours are
sRGB triples in 0..1 (matplotlib takes them as they are; Blender's
``object.color`` is in the scene-linear space, see :func:`srgb_to_linear`).
"""

from __future__ import annotations

INPUT = (0.62, 0.62, 0.62)  # the capture

METHOD_COLORS: dict[str, tuple[float, float, float]] = {
    "LINEAR_EULER": (0.90, 0.62, 0.00),  # orange
    "BEZIER_EULER": (0.80, 0.20, 0.20),  # red
    "SLERP": (0.34, 0.71, 0.91),  # sky blue
    "BEZIER_SLERP": (0.00, 0.45, 0.70),  # blue
    "SQUAD": (0.80, 0.47, 0.65),  # purple-pink
    "CATMULL_ROM_QUAT": (0.00, 0.62, 0.45),  # green
    "CUBIC_QUAT": (0.35, 0.20, 0.60),  # violet
    "BLENDER_FCURVE": (0.94, 0.89, 0.26),  # yellow: Blender's own F-curves
    # Fill Gaps: pattern fill and the per-gap choice
    "PATTERN": (0.55, 0.55, 0.00),  # olive
    "AUTO": (0.10, 0.10, 0.10),  # near black
    # key reduction (Reduce Keys' results, Blender's Decimate)
    "REDUCE_POSES": (0.90, 0.10, 0.75),  # magenta
    "REDUCE_CURVES": (0.45, 0.80, 0.05),  # lime
    "BLENDER_DECIMATE": (0.55, 0.34, 0.29),  # brown
}


def color(method_id: str | None) -> tuple[float, float, float]:
    """The colour of a method id (``None`` = the capture)."""
    if method_id is None:
        return INPUT
    return METHOD_COLORS.get(method_id.upper(), (0.5, 0.5, 0.5))


def hex_color(method_id: str | None) -> str:
    r, g, b = color(method_id)
    return f"#{round(r * 255):02x}{round(g * 255):02x}{round(b * 255):02x}"


def srgb_to_linear(rgb) -> tuple[float, ...]:
    """sRGB display values → scene-linear (what Blender colour properties store)."""
    return tuple(c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in rgb)
