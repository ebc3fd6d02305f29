"""Comparison layouts: the capture and its refilled copies, superimposed or side by side.

:func:`arrange` only places the armatures and tags them (layout, order,
label, method, kept keys as custom properties), so the Resample & Interpolate
operator can call it for its copies without rendering anything, and
:func:`figures_from_scene` finds the set-up again later.  :func:`build_scene`
adds what a render needs, all in one collection the user can delete: proxy
meshes, the ground, the camera (superimposed: one dollying view with a
legend row above the figures; side by side: a grid of cells, each figure on
its own tile and framed in its cell), labels in each figure's colour
(parented to the camera, so they stay put on screen), a dot beside a label
on the kept keys (``hide_render`` keyed with ``foreach_set``) and what the
dot means, the clip and N.  The scene's own settings are not touched: the
render job sets the look for its duration.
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

    Superimposed: all at the capture's place, the methods opaque (each keeps its
    colour where it differs), the capture a see-through grey ghost.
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
            alpha = fig.GHOST_ALPHA if f.method is None else 1.0  # opaque methods over a ghost of the input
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
    cells: list = field(default_factory=list)  # side by side: (x0, y0, x1, y1) of each figure's cell, 0..1


@dataclass(frozen=True)
class Screen:
    """The frame as seen by text parented to the camera: half sizes at ``depth`` in front of it."""

    half_w: float
    half_h: float
    depth: float


# Side by side: fractions of a cell (label band at its top) and of the frame (the footer line).
LABEL_BAND = 0.135
CELL_MARGIN = 0.03
FOOTER = 0.035
LABEL_SIZE = 0.054  # × frame height: the font size of a label (39 px at 720, 29 px at 540)
GRID_ELEVATION = 10.0  # degrees: the side-by-side view looks slightly down onto each cell's ground


def grid_shape(n: int) -> tuple[int, int]:
    """Rows and columns of a side-by-side grid of ``n`` figures (one row up to three)."""
    if n <= 3:
        return 1, max(n, 1)
    return 2, (n + 1) // 2


def cell_boxes(n: int, aspect: float) -> list[tuple[float, float, float, float]]:
    """Each figure's cell ``(x0, y0, x1, y1)`` in frame fractions (0..1, y down), rows filled left to right.

    A short last row is centred.  The cells fill the frame above the footer.
    """
    rows, cols = grid_shape(n)
    h = (1.0 - FOOTER) / rows
    w = 1.0 / cols
    out = []
    for i in range(n):
        r, c = divmod(i, cols)
        in_row = min(cols, n - r * cols)
        x0 = (cols - in_row) * w / 2 + c * w
        out.append((x0, r * h, x0 + w, (r + 1) * h))
    return out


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
    title: str = "",
    resolution: tuple[int, int] | None = None,
) -> Comparison:
    """Everything a comparison render needs, for ``figures`` already :func:`arrange`-d, in one collection.

    Superimposed: one dollying perspective camera keeps the figures in frame,
    the labels a legend row above them.  Side by side: a grid of cells (one
    row up to three figures, two rows up to six), each figure on its own
    ground tile and framed in its cell (an orthographic camera; a copy of each
    armature follows its performer's smoothed path, so that a travelling
    figure stays in its cell), its label at the top of the cell.  ``every``
    is the render step (key marks last long enough to be seen on rendered
    frames); the frame range defaults to the scene's, the aspect to the
    scene's resolution (or ``resolution``).  The scene's own settings are not
    touched (:mod:`render` sets the look for the job).  Rebuilding replaces
    the previous helpers.
    """
    layout = normalize_layout(layout or "SUPERIMPOSED")
    frame_start = scene.frame_start if frame_start is None else int(frame_start)
    frame_end = scene.frame_end if frame_end is None else int(frame_end)
    if frame_end < frame_start:
        raise ValueError(f"empty frame range {frame_start}-{frame_end}")
    aspect = resolution[0] / resolution[1] if resolution else camera_mod.scene_aspect(scene)
    fig.clear_helpers()
    coll = fig.helper_collection(scene)
    fig.figure_material()
    if layout == "SIDE":
        comparison, screen = _grid(scene, list(figures), frame_start, frame_end, coll, aspect, ground)
    else:
        comparison, screen = _superimposed(
            scene, list(figures), frame_start, frame_end, coll, aspect, ground, labels
        )
    if labels:
        _labels(scene, comparison, screen, coll, every)
        _footer(comparison, screen, coll, title)
    coll.hide_render = True  # in the job's renders only (the job shows it)
    return comparison


def _superimposed(scene, figures, frame_start, frame_end, coll, aspect, ground, labels):
    rows = _legend_rows(figures) if labels else 0
    top = min(0.6, 0.06 + rows * 2.4 * LABEL_SIZE) if labels else 0.1
    framing = camera_mod.frame_figures(  # before the proxies: sampling frames then skips their modifiers
        scene, [f.armature for f in figures], frame_start, frame_end,
        camera_mod.FramingOptions(aspect=aspect, top=top, margin=0.12), collection=coll,
    )  # fmt: skip
    proxies = [fig.build_proxy(f, coll, **_superimposed_shape(i, f)) for i, f in enumerate(figures)]
    c = Comparison(
        figures, "SUPERIMPOSED", framing.camera, proxies, frame_start=frame_start, frame_end=frame_end
    )
    if ground:
        p = framing.points.reshape(-1, 3)
        lo, hi = p.min(0), p.max(0)
        reach = np.abs(framing.track[:, :2] - ((lo + hi) / 2)[:2]).max()
        c.ground = fig.ground(scene, float(lo[2]), (lo + hi) / 2, float(2 * reach + 20.0), collection=coll)
    return c, Screen(framing.tan_x, framing.tan_y, 1.0)


def _superimposed_shape(index: int, figure) -> dict:
    """Bone thickness of a superimposed figure: the capture's ghost thin inside the others, each method a
    little thinner than the one before, so that figures that agree never z-fight (the first one shows)."""
    scale = 0.6 if figure.method is None else 1.0 - 0.07 * (index - 1)
    return {"thickness": 0.13 * scale, "min_radius": 0.012 * scale, "max_radius": 0.06 * scale}


def _legend_rows(figures) -> int:
    """Rows of the superimposed legend: up to three labels a row."""
    return max(1, math.ceil(len(figures) / 3))


def _cell_armature(figure, coll):
    """A copy of the figure's armature (same data, same animation) that the job may move: the user's stays."""
    src = figure.armature
    name = f"{src.name}.cell"
    old = bpy.data.objects.get(name)
    if old is not None:
        bpy.data.objects.remove(old, do_unlink=True)
    arm = src.copy()
    arm.name = name
    for key in (TAG, KEYS_TAG, "mocap_source_object"):
        if key in arm:
            del arm[key]
    arm.delta_location = (0.0, 0.0, 0.0)
    arm.parent = None
    coll.objects.link(arm)
    arm.hide_select = True
    arm.hide_viewport = True
    return arm


def _grid(scene, figures, frame_start, frame_end, coll, aspect, ground):
    """Side by side in cells: the copies, the still camera, their paths and ground tiles."""
    from ..view.framing import gaussian_smooth, view_rotation

    rotation = view_rotation(0.0, GRID_ELEVATION)
    arms = [_cell_armature(f, coll) for f in figures]
    for arm in arms:
        arm.hide_viewport = False  # evaluated while sampled
    every = camera_mod.sample_step(scene, frame_start, frame_end)
    frames = camera_mod.sample_frames(frame_start, frame_end, every)
    points = camera_mod.sample_points(scene, arms, frames)
    fps = scene.render.fps / scene.render.fps_base
    sigma = 0.8 * fps / every
    bounds = np.cumsum([0] + [2 * len(a.pose.bones) for a in arms])
    paths, boxes, floors, widths = [], [], [], []
    for i in range(len(arms)):
        p = points[:, bounds[i] : bounds[i + 1]]
        centre = p.mean(axis=1)
        centre[:, :2] = gaussian_smooth(centre[:, :2], sigma)
        centre[:, 2] = centre[:, 2].mean()  # heights as they are: a jump shows
        floor = float(np.median(p[..., 2].min(axis=1)))  # where the feet usually are
        rel = p - centre[:, None]
        width = np.ptp(rel[..., 0])
        tile = _tile_corners(width, floor - centre[0, 2])
        local = np.concatenate([rel.reshape(-1, 3), tile]) @ rotation
        lo, hi = np.percentile(local[:, :2], 0.5, axis=0), np.percentile(local[:, :2], 99.5, axis=0)
        lo, hi = (
            np.minimum(lo, (tile @ rotation)[:, :2].min(0)),
            np.maximum(hi, (tile @ rotation)[:, :2].max(0)),
        )
        paths.append(centre)
        boxes.append((lo, hi))
        floors.append(floor - centre[0, 2])
        widths.append(float(width))
    need_w = max(hi[0] - lo[0] for lo, hi in boxes)
    need_h = max(hi[1] - lo[1] for lo, hi in boxes)
    rows, cols = grid_shape(len(arms))
    cell_w = need_w / (1 - 2 * CELL_MARGIN)
    cell_h = need_h / (1 - LABEL_BAND - CELL_MARGIN)
    frame_h = max(rows * cell_h, cols * cell_w / aspect) / (1 - FOOTER)
    frame_w = frame_h * aspect
    distance = 50.0 + 4 * max(frame_w, float(np.abs(points).max()))
    cam = camera_mod.orthographic(scene, rotation, frame_w, distance, collection=coll)
    cells = cell_boxes(len(arms), aspect)
    c = Comparison(figures, "SIDE", cam, frame_start=frame_start, frame_end=frame_end, cells=cells)
    for i, (f, arm) in enumerate(zip(figures, arms, strict=True)):
        x0, y0, x1, y1 = cells[i]
        lo, hi = boxes[i]
        # the figure's box centred in the cell below the label band (camera axes, origin = frame centre)
        bx = ((x0 + x1) / 2 - 0.5) * frame_w
        top, bottom = y0 + LABEL_BAND * (y1 - y0), y1 - CELL_MARGIN * (y1 - y0)
        by = (0.5 - (top + bottom) / 2) * frame_h
        target = rotation @ np.array([bx - (lo[0] + hi[0]) / 2, by - (lo[1] + hi[1]) / 2, 0.0])
        anchor = bpy.data.objects.new(f"Cell {i}", None)
        coll.objects.link(anchor)
        anchor.hide_select = True
        anchor.empty_display_size = 0.2
        camera_mod.key_vectors(anchor, "location", frames, target[None] - paths[i], group="Cell")
        arm.parent = anchor
        arm.matrix_parent_inverse.identity()
        c.proxies.append(fig.build_proxy(dataclasses.replace(f, armature=arm), coll, name=f.armature.name))
        if ground:
            centre = target + np.array([0.0, 0.0, floors[i]])  # under the smoothed path, in the cell
            c.ground.append(fig.tile(f"Ground {i}", centre, widths[i], depth=TILE_DEPTH, collection=coll))
    for arm in arms:
        arm.hide_viewport = True  # the user's armature is the one to look at in the viewport
    return c, Screen(frame_w / 2, frame_h / 2, 1.0)


TILE_DEPTH = 0.4  # metres


def _tile_corners(width: float, z: float) -> np.ndarray:
    """The corners of a ground tile ``width`` wide (×1.1) at height ``z`` under a figure's path."""
    w, d = 0.55 * width, TILE_DEPTH / 2
    return np.array([[-w, -d, z], [w, -d, z], [w, d, z], [-w, d, z]])


def _labels(scene, comparison: Comparison, screen: Screen, coll, every: int) -> None:
    """Text labels (figure colour) parented to the camera, and a key-mark dot left of each."""
    cam = comparison.camera
    hw, hh, depth = screen.half_w, screen.half_h, screen.depth
    size = LABEL_SIZE * 2 * hh
    fps = scene.render.fps / scene.render.fps_base
    hold = key_hold(every, fps)
    names = _label_texts(comparison.figures)
    texts = []
    side = comparison.layout == "SIDE"
    for i, f in enumerate(comparison.figures):
        rgba = (*(0.45 * c for c in f.rgba[:3]), 1.0)  # darker (scene-linear): readable on the light sky
        text = _text(f"Label {i}", names[i], size, rgba, coll, align="CENTER" if side else "LEFT")
        texts.append(text)
    bpy.context.view_layer.update()  # text dimensions
    dot_room = 0.9 * size
    if side:
        widths = np.array([t.dimensions.x for t in texts]) + dot_room
        cell_w = min((x1 - x0) for x0, _, x1, _ in comparison.cells) * 2 * hw
        scale = min(1.0, 0.92 * cell_w / max(widths.max(), 1e-9))
        for t, (x0, y0, x1, _) in zip(texts, comparison.cells, strict=True):
            t.data.size = size * scale
            t.location = (((x0 + x1) / 2 - 0.5) * 2 * hw + dot_room * scale / 2,
                          (0.5 - y0) * 2 * hh - 0.012 * 2 * hh, -depth)  # fmt: skip
        size *= scale
    else:  # a legend: rows of up to three labels across the top
        per_row = 3
        x, row = -hw * 0.95, 0
        for i, t in enumerate(texts):
            if i and i % per_row == 0:
                x, row = -hw * 0.95, row + 1
            t.location = (x + dot_room, hh * 0.95 - row * 1.45 * size, -depth)
            x += t.dimensions.x + dot_room + 1.2 * size
        right = max(t.location.x + t.dimensions.x for t in texts)
        if right > hw * 0.95:  # too wide: shrink the legend
            scale = (1.9 * hw) / (right + hw * 0.95)
            for t in texts:
                t.data.size *= scale
                t.location.x = -hw * 0.95 + (t.location.x + hw * 0.95) * scale
                t.location.y = hh * 0.95 - (hh * 0.95 - t.location.y) * scale
            size *= scale
    bpy.context.view_layer.update()
    for i, (f, text) in enumerate(zip(comparison.figures, texts, strict=True)):
        _on_screen(text, cam)
        comparison.labels.append(text)
        if not f.keys:
            continue
        radius = 0.24 * size
        left = text.location.x - (text.dimensions.x / 2 if text.data.align_x == "CENTER" else 0.0)
        dot = _disc(f"Key mark {i}", radius, (*f.rgba[:3], 1.0), coll)
        dot.location = (left - 1.7 * radius, text.location.y - 0.36 * size, -depth)
        _on_screen(dot, cam)
        key_visibility(
            dot,
            key_windows(f.keys, comparison.frame_start, comparison.frame_end, hold),
            comparison.frame_start,
        )
        comparison.marks.append(dot)


def _label_texts(figures) -> list[str]:
    """The figures' labels, without an ``N=..`` they all share (the title says it)."""
    labels = [f.label for f in figures]
    tails = {lab.rsplit(" ", 1)[-1] for lab, f in zip(labels, figures, strict=True) if f.method}
    if len(tails) == 1 and next(iter(tails)).startswith("N="):
        tail = " " + next(iter(tails))
        labels = [lab[: -len(tail)] if lab.endswith(tail) else lab for lab in labels]
    return labels


def _on_screen(obj, cam) -> None:
    obj.parent = cam
    obj.visible_shadow = False
    obj.show_in_front = True  # Workbench: in-front objects cast no shadow


def _footer(comparison: Comparison, screen: Screen, coll, title: str) -> None:
    """The clip and N bottom right, what the dots mean bottom centre (the frame counter is bottom left)."""
    hw, hh = screen.half_w, screen.half_h
    size = 0.042 * 2 * hh
    y = -hh + 0.018 * 2 * hh
    ink = (0.08, 0.08, 0.09, 1.0)
    if title:
        text = _text("Title", title, size, ink, coll, align="RIGHT")
        text.data.align_y = "BOTTOM"
        text.location = (hw * 0.97, y, -screen.depth)
        _on_screen(text, comparison.camera)
        comparison.labels.append(text)
    if any(f.keys for f in comparison.figures):
        text = _text("Key legend", "on a kept key", size, ink, coll, align="LEFT")
        text.data.align_y = "BOTTOM"
        radius = 0.24 * LABEL_SIZE * 2 * hh
        text.location = (-0.05 * hw + 2.2 * radius, y, -screen.depth)
        dot = _disc("Key legend dot", radius, (0.25, 0.25, 0.27, 1.0), coll)
        dot.location = (-0.05 * hw, y + 0.33 * size, -screen.depth)
        for obj in (text, dot):
            _on_screen(obj, comparison.camera)
            comparison.labels.append(obj)


def stamp(scene, set_value=setattr) -> None:
    """The frame counter burnt into every rendered frame (changes through ``set_value``, as the job's)."""
    r = scene.render
    for name in r.bl_rna.properties.keys():
        if name.startswith("use_stamp_"):
            set_value(r, name, False)
    set_value(r, "use_stamp", True)
    set_value(r, "use_stamp_frame", True)
    set_value(r, "use_stamp_labels", True)
    set_value(r, "stamp_font_size", max(12, r.resolution_y * r.resolution_percentage // 100 // 30))
    set_value(r, "stamp_foreground", (1.0, 1.0, 1.0, 1.0))
    set_value(r, "stamp_background", (0.0, 0.0, 0.0, 0.45))
