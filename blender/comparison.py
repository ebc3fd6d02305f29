"""Comparison layouts: the capture and its refilled copies, superimposed or side by side.

:func:`arrange` only places the armatures and tags them (layout, order,
label, method, kept keys as custom properties), so the Resample & Interpolate
operator can call it for its copies without rendering anything, and
:func:`figures_from_scene` finds the set-up again later.  :func:`build_scene`
adds what a render needs: proxy meshes, a ground, the framing camera, labels
in each figure's colour (parented to the camera, so they stay put on
screen), a dot beside a label on the kept keys (``hide_render`` keyed with
``foreach_set``), and the frame counter (the render stamp).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import bpy
import numpy as np

from . import camera as camera_mod
from . import compat
from . import figures as fig

LAYOUTS = ("SUPERIMPOSED", "SIDE")
MAX_SIDE = 6  # the capture, the four classic methods and one more
SPACING = 1.5  # × skeleton width, between neighbours of a side-by-side row
TAG = "mocap_comparison"
KEYS_TAG = "mocap_keys"


def method_label(method_id: str | None, n_skip: int | None = None) -> str:
    """``"Input"`` for the capture, else e.g. ``"Bezier SLERP N=40"``."""
    if method_id is None:
        return "Input"
    if method_id.lower().startswith("reduce_"):  # Reduce Keys' result (scene.reduce.METHOD_PREFIX)
        return f"Reduced {method_id[7:].upper()}"
    try:
        from ..interp.methods import get_method

        name = get_method(method_id).label
    except (ImportError, KeyError):
        name = method_id.replace("_", " ").title()
    return name if n_skip is None else f"{name} N={n_skip}"


def normalize_layout(layout: str) -> str:
    """``'superimposed'``/``'side'`` (any case, also ``'side_by_side'``) → a :data:`LAYOUTS` id."""
    key = layout.upper().replace("-", "_")
    key = {"SIDE_BY_SIDE": "SIDE", "SUPER": "SUPERIMPOSED", "OVERLAY": "SUPERIMPOSED"}.get(key, key)
    if key not in LAYOUTS:
        raise ValueError(f"unknown layout {layout!r} (superimposed or side)")
    return key


def skeleton_width(armature) -> float:
    """Rest-pose extent of ``armature`` sideways (world X, object scale applied), never tiny."""
    bones = armature.data.bones
    n = len(bones)
    if n == 0:
        return 1.0
    heads = np.empty(3 * n, dtype=np.float32)
    tails = np.empty(3 * n, dtype=np.float32)
    bones.foreach_get("head_local", heads)
    bones.foreach_get("tail_local", tails)
    p = np.concatenate([heads.reshape(-1, 3), tails.reshape(-1, 3)])
    m = np.array(armature.matrix_world)[:3, :3]
    world = p @ m.T
    extent = np.ptp(world, axis=0)
    return float(max(extent[0], 0.25 * extent.max(), 1e-3))


def arrange(figures, layout: str = "SUPERIMPOSED", *, spacing: float = SPACING):
    """Place ``figures`` (a list of :class:`figures.Figure`) for ``layout``; returns them updated.

    Superimposed: all at the capture's place, method figures semi-transparent.
    Side by side: the first stays, the others follow to its right (+X) every
    ``spacing`` × skeleton width (``delta_location``, so object animation is
    left alone), all opaque.  Each armature is tagged for
    :func:`figures_from_scene`.
    """
    layout = normalize_layout(layout)
    figures = list(figures)
    if not figures:
        raise ValueError("a comparison needs at least one figure")
    if layout == "SIDE" and len(figures) > MAX_SIDE:
        raise ValueError(f"side by side shows at most {MAX_SIDE} figures, got {len(figures)}")
    step = spacing * max(skeleton_width(f.armature) for f in figures)
    out = []
    for i, f in enumerate(figures):
        if layout == "SIDE":
            alpha = 1.0
            offset = (i * step, 0.0, 0.0)
        else:
            alpha = 1.0 if f.method is None else min(f.alpha, fig.SUPERIMPOSED_ALPHA)
            offset = (0.0, 0.0, 0.0)
        f = dataclasses.replace(f, alpha=alpha)
        arm = f.armature
        arm.delta_location = offset
        arm.color = f.rgba
        arm[TAG] = {"layout": layout, "index": i, "label": f.label, "method": f.method or "", "alpha": alpha}
        arm[KEYS_TAG] = sorted(int(k) for k in f.keys)
        out.append(f)
    return out


def figures_from_scene(scene):
    """The figures :func:`arrange` tagged in ``scene``, in order, and their layout."""
    found = []
    for obj in scene.objects:
        tag = obj.get(TAG)
        if obj.type == "ARMATURE" and tag is not None:
            tag = tag.to_dict() if hasattr(tag, "to_dict") else dict(tag)
            keys = frozenset(int(k) for k in obj.get(KEYS_TAG, ()))
            figure = fig.Figure(obj, str(tag["label"]), tag["method"] or None, keys, float(tag["alpha"]))
            found.append((int(tag["index"]), str(tag["layout"]), figure))
    found.sort(key=lambda t: t[0])
    layout = found[0][1] if found else None
    return [f for _, _, f in found], layout


# --- labels and key marks ------------------------------------------------------------------


def _text(name: str, body: str, size: float, rgba, collection, *, align: str = "LEFT"):
    curve = bpy.data.curves.get(name) or bpy.data.curves.new(name, "FONT")
    curve.body = body
    curve.size = size
    curve.align_x = align
    curve.align_y = "TOP"
    obj = bpy.data.objects.new(name, curve)
    collection.objects.link(obj)
    obj.color = rgba
    obj.hide_select = True
    return obj


def _disc(name: str, radius: float, rgba, collection, segments: int = 16):
    a = np.linspace(0, 2 * math.pi, segments, endpoint=False)
    verts = np.column_stack([radius * np.cos(a), radius * np.sin(a), np.zeros(segments)])
    verts = np.vstack([[0.0, 0.0, 0.0], verts])
    tris = np.column_stack(
        [np.zeros(segments), 1 + np.arange(segments), 1 + (np.arange(segments) + 1) % segments]
    )
    obj = bpy.data.objects.new(name, fig.mesh_from_arrays(name, verts, tris))
    collection.objects.link(obj)
    obj.color = rgba
    obj.hide_select = True
    return obj


def key_windows(keys, frame_start: int, frame_end: int, hold: int) -> np.ndarray:
    """(F,) bool over ``[frame_start, frame_end]``: within ``hold`` frames of a kept key."""
    frames = np.arange(frame_start, frame_end + 1)
    keys = np.unique(np.asarray(list(keys), dtype=np.int64))
    if len(keys) == 0:
        return np.zeros(len(frames), dtype=bool)
    right = np.clip(np.searchsorted(keys, frames), 0, len(keys) - 1)
    left = np.clip(right - 1, 0, len(keys) - 1)
    nearest = np.minimum(np.abs(frames - keys[left]), np.abs(frames - keys[right]))
    return nearest <= hold


def key_hold(every: int, fps: float, seconds: float = 0.05) -> int:
    """Frames a key mark stays on either side of its key: at least one rendered frame, ~0.1 s in all."""
    return max(every // 2, round(seconds * fps))


def key_visibility(obj, visible, frame_start: int) -> None:
    """Key ``hide_render``/``hide_viewport`` of ``obj`` from a per-frame ``visible`` mask (constant keys)."""
    visible = np.asarray(visible, dtype=bool)
    change = np.flatnonzero(np.concatenate([[True], visible[1:] != visible[:-1]]))
    frames = (frame_start + change).astype(np.float32)
    hidden = (~visible[change]).astype(np.float32)
    action = bpy.data.actions.new(f"{obj.name} keys")
    compat.assign_action(obj, action)
    constant = bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items["CONSTANT"].value
    for path in ("hide_render", "hide_viewport"):
        fc = compat.new_fcurve(action, path, group="Key marks")
        fc.keyframe_points.add(len(frames))
        fc.keyframe_points.foreach_set("co", np.column_stack([frames, hidden]).ravel())
        fc.keyframe_points.foreach_set("interpolation", [constant] * len(frames))
        fc.update()


# --- the whole set-up ----------------------------------------------------------------------------


@dataclass
class Comparison:
    """What :func:`build_scene` made (all in the helper collection)."""

    figures: list
    layout: str
    camera: object
    proxies: list = field(default_factory=list)
    labels: list = field(default_factory=list)
    marks: list = field(default_factory=list)
    ground: list = field(default_factory=list)
    frame_start: int = 0
    frame_end: int = 0


def _screen_x(points, track, rotation, tan_x) -> float:
    """Mean normalised screen x (-1..1) of ``points`` ``(S, P, 3)`` seen from ``track`` ``(S, 3)``."""
    local = np.einsum("spi,ij->spj", points - track[:, None], rotation)
    return float(np.mean(local[..., 0] / (-local[..., 2] * tan_x)))


def build_scene(
    scene,
    figures,
    layout: str | None = None,
    *,
    frame_start: int | None = None,
    frame_end: int | None = None,
    every: int = 4,
    ground: bool = True,
    labels: bool = True,
    shadows: bool = True,
    title: str = "",
) -> Comparison:
    """Everything a comparison render needs, for ``figures`` already :func:`arrange`-d.

    ``every`` is the render step (key marks last long enough to be seen on
    rendered frames); the frame range defaults to the scene's.  Rebuilding
    replaces the previous helpers.
    """
    layout = normalize_layout(layout or "SUPERIMPOSED")
    frame_start = scene.frame_start if frame_start is None else int(frame_start)
    frame_end = scene.frame_end if frame_end is None else int(frame_end)
    if frame_end < frame_start:
        raise ValueError(f"empty frame range {frame_start}-{frame_end}")
    fig.clear_helpers()
    coll = fig.helper_collection(scene)
    fig.setup_workbench(scene, shadows=shadows)
    fig.figure_material()
    framing = camera_mod.frame_figures(  # before the proxies: sampling frames then skips their modifiers
        scene, [f.armature for f in figures], frame_start, frame_end, collection=coll
    )
    proxies = [fig.build_proxy(f, coll) for f in figures]
    comparison = Comparison(
        list(figures), layout, framing.camera, proxies, frame_start=frame_start, frame_end=frame_end
    )
    if ground:
        p = framing.points.reshape(-1, 3)
        lo, hi = p.min(0), p.max(0)
        reach = np.abs(framing.track[:, :2] - ((lo + hi) / 2)[:2]).max()
        comparison.ground = fig.ground(
            scene, float(lo[2]), (lo + hi) / 2, float(2 * reach + 20.0), collection=coll
        )
    if labels:
        _labels(scene, comparison, framing, coll, every)
        if title:
            _title(comparison, framing, coll, title)
    stamp(scene)
    scene.frame_start, scene.frame_end = frame_start, frame_end
    return comparison


def _labels(scene, comparison: Comparison, framing, coll, every: int) -> None:
    """Text labels (figure colour) parented to the camera, and a key-mark dot left of each."""
    cam = framing.camera
    tan_x, tan_y = framing.tan_x, framing.tan_y
    size = 0.13 * tan_y
    depth = 1.0
    fps = scene.render.fps / scene.render.fps_base
    hold = key_hold(every, fps)
    counts = [2 * len(f.armature.pose.bones) for f in comparison.figures]
    bounds = np.cumsum([0] + counts)
    texts = []
    for i, f in enumerate(comparison.figures):
        rgba = (*(0.7 * c for c in f.rgba[:3]), 1.0)  # a little darker: readable on the light sky
        if comparison.layout == "SIDE":
            pts = framing.points[:, bounds[i] : bounds[i + 1]]
            x = np.clip(_screen_x(pts, framing.track, framing.rotation, tan_x), -0.8, 0.8) * tan_x
            text = _text(f"Label {i}", f.label, size, rgba, coll, align="CENTER")
            text.location = (x, tan_y * 0.95, -depth)
        else:
            x = -tan_x * 0.94 + 0.7 * size
            text = _text(f"Label {i}", f.label, size, rgba, coll, align="LEFT")
            text.location = (x, tan_y * 0.95 - i * 1.25 * size, -depth)
        texts.append(text)
    bpy.context.view_layer.update()  # text dimensions
    if comparison.layout == "SIDE":  # shrink to fit between neighbours, keep inside the frame
        xs = np.array([t.location.x for t in texts])
        widths = np.array([t.dimensions.x for t in texts]) + 0.6 * size  # + the key dot
        gaps = np.diff(np.sort(xs))
        room = 0.9 * min(gaps.min() if len(gaps) else 2 * tan_x, 1.9 * tan_x)
        scale = min(1.0, room / widths.max())
        for t, x, w in zip(texts, xs, widths * scale, strict=True):
            t.data.size = size * scale
            half = tan_x * 0.97 - w / 2
            t.location.x = float(np.clip(x, -half, half))
        size *= scale
        bpy.context.view_layer.update()
    for i, (f, text) in enumerate(zip(comparison.figures, texts, strict=True)):
        text.parent = cam
        text.visible_shadow = False
        text.show_in_front = True  # Workbench: in-front objects cast no shadow
        comparison.labels.append(text)
        if not f.keys:
            continue
        radius = 0.22 * size
        left = text.location.x - (text.dimensions.x / 2 if text.data.align_x == "CENTER" else 0.0)
        dot = _disc(f"Key mark {i}", radius, (*f.rgba[:3], 1.0), coll)
        dot.location = (left - 1.6 * radius, text.location.y - 0.36 * size, -depth)
        dot.parent = cam
        dot.visible_shadow = False
        dot.show_in_front = True  # Workbench: in-front objects cast no shadow
        key_visibility(
            dot,
            key_windows(f.keys, comparison.frame_start, comparison.frame_end, hold),
            comparison.frame_start,
        )
        comparison.marks.append(dot)


def _title(comparison: Comparison, framing, coll, title: str) -> None:
    """The clip and N, bottom right (the stamp's frame counter is bottom left)."""
    size = 0.09 * framing.tan_y
    text = _text("Title", title, size, (0.08, 0.08, 0.09, 1.0), coll, align="RIGHT")
    text.data.align_y = "BOTTOM"
    text.location = (framing.tan_x * 0.96, -framing.tan_y * 0.95, -1.0)
    text.parent = framing.camera
    text.visible_shadow = False
    text.show_in_front = True  # Workbench: in-front objects cast no shadow
    comparison.labels.append(text)


def stamp(scene) -> None:
    """The frame counter burnt into every rendered frame."""
    r = scene.render
    for name in r.bl_rna.properties.keys():
        if name.startswith("use_stamp_"):
            setattr(r, name, False)
    r.use_stamp = True
    r.use_stamp_frame = True
    r.use_stamp_labels = True
    r.stamp_font_size = max(12, r.resolution_y * r.resolution_percentage // 100 // 28)
    r.stamp_foreground = (1.0, 1.0, 1.0, 1.0)
    r.stamp_background = (0.0, 0.0, 0.0, 0.45)
