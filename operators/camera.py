"""A camera that keeps every figure in frame while the performer travels.

The camera keeps one orientation (a front view, slightly from above, looking
across the row of a side-by-side layout) and dollies: on every k-th frame
the bone heads and tails of all figures are sampled, the position that fits
them all into the 16:9 frustum (with margins, more at the top where the
labels are) is solved in closed form, the sideways/vertical path is smoothed
with a Gaussian, the distance is smoothed over a running maximum (so that
smoothing never cuts anyone off), and the result is keyed with
``foreach_set`` (Bezier, auto-clamped).  The fit is pure numpy
(:func:`fit_positions`), testable without Blender.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import bpy
import numpy as np

from .. import compat

CAMERA_NAME = "Comparison camera"


class Framing(NamedTuple):
    """The keyed camera and what it was fitted to."""

    camera: object
    frames: np.ndarray  # (S,) sampled frames (the camera's keys)
    points: np.ndarray  # (S, P, 3) world bone heads and tails, figure after figure
    track: np.ndarray  # (S, 3) camera positions
    rotation: np.ndarray  # (3, 3) camera-to-world
    tan_x: float
    tan_y: float


# --- pure numpy ---------------------------------------------------------------------------


def view_rotation(azimuth_deg: float = 0.0, elevation_deg: float = 12.0) -> np.ndarray:
    """Camera-to-world rotation ``(3, 3)``: columns = camera right, up, backward (local x, y, z).

    Azimuth 0 looks along +Y (Blender's front view), the row of a
    side-by-side layout (along +X) runs left to right; the elevation tilts the
    view down onto the figures.
    """
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    forward = np.array([math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), -math.sin(el)])
    right = np.array([math.cos(az), -math.sin(az), 0.0])
    up = np.cross(right, forward)
    return np.stack([right, up, -forward], axis=1)


def _fit_axis(depth, coord, lo, hi):
    """Camera coordinate along one image axis and the depth it needs, per sample.

    Points with ``coord`` (along the axis) and ``depth`` (along the camera's
    backward axis) must satisfy ``-lo ≤ (coord - c) / (d - depth) ≤ hi``;
    returns the centre ``c`` and the smallest ``d`` (closed form of the
    two families of half-planes).
    """
    a1 = np.max(depth + coord / hi, axis=-1)
    a2 = np.max(depth - coord / lo, axis=-1)
    c = (a1 - a2) / (1.0 / hi + 1.0 / lo)
    return c, a1 - c / hi


def fit_positions(points, rotation, tan_x, tan_y, *, margin=0.1, top=0.2):
    """Camera positions ``(S, 3)`` that frame each sample's points ``(S, P, 3)``.

    ``tan_x``/``tan_y`` are the half-angle tangents of the frustum;
    ``margin`` the fraction of the half-frame kept free at the sides and
    bottom, ``top`` at the top (labels).
    """
    local = np.asarray(points, dtype=np.float64) @ rotation  # (S, P, 3) in camera axes
    sx = tan_x * (1 - margin)
    cx, dx = _fit_axis(local[..., 2], local[..., 0], sx, sx)
    cy, dy = _fit_axis(local[..., 2], local[..., 1], tan_y * (1 - margin), tan_y * (1 - top))
    d = np.maximum(dx, dy)
    # The binding axis fixed d; centre the other one in its (now wider) feasible interval.
    cx = _centre(local[..., 2], local[..., 0], sx, sx, d)
    cy = _centre(local[..., 2], local[..., 1], tan_y * (1 - margin), tan_y * (1 - top), d)
    return np.stack([cx, cy, d], axis=-1) @ rotation.T


def _centre(depth, coord, lo, hi, d):
    """The middle of the camera coordinates that keep every point in view at backward coordinate ``d``."""
    room = d[..., None] - depth
    return (np.max(coord - hi * room, axis=-1) + np.min(coord + lo * room, axis=-1)) / 2


def required_depth(points, centre_xy, rotation, tan_x, tan_y, *, margin=0.1, top=0.2):
    """Smallest backward coordinate per sample for cameras at fixed sideways/vertical centres."""
    local = np.asarray(points, dtype=np.float64) @ rotation
    sx, lo, hi = tan_x * (1 - margin), tan_y * (1 - margin), tan_y * (1 - top)
    du = np.abs(local[..., 0] - centre_xy[:, 0:1]) / sx
    dv = local[..., 1] - centre_xy[:, 1:2]
    dv = np.where(dv > 0, dv / hi, -dv / lo)
    return np.max(local[..., 2] + np.maximum(du, dv), axis=-1)


def gaussian_smooth(values, sigma: float) -> np.ndarray:
    """Gaussian smoothing along axis 0 (edges padded with the end values)."""
    values = np.asarray(values, dtype=np.float64)
    if sigma <= 0 or len(values) < 2:
        return values.copy()
    radius = max(1, int(math.ceil(3 * sigma)))
    kernel = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma) ** 2)
    kernel /= kernel.sum()
    pad = np.concatenate([np.repeat(values[:1], radius, 0), values, np.repeat(values[-1:], radius, 0)])
    out = np.empty_like(values)
    flat = pad.reshape(len(pad), -1)
    for j in range(flat.shape[1]):
        out.reshape(len(values), -1)[:, j] = np.convolve(flat[:, j], kernel, mode="valid")
    return out


def running_max(values, radius: int) -> np.ndarray:
    """The maximum over a window of ``2 radius + 1`` samples, along axis 0."""
    values = np.asarray(values, dtype=np.float64)
    if radius <= 0:
        return values.copy()
    pad = np.concatenate([np.repeat(values[:1], radius), values, np.repeat(values[-1:], radius)])
    windows = np.lib.stride_tricks.sliding_window_view(pad, 2 * radius + 1)
    return windows.max(axis=-1)


def dolly_track(points, rotation, tan_x, tan_y, *, sigma: float = 4.0, margin=0.1, top=0.2):
    """Smoothed camera positions ``(S, 3)`` framing every sample of ``points`` ``(S, P, 3)``."""
    fit = fit_positions(points, rotation, tan_x, tan_y, margin=margin, top=top) @ rotation
    centre = gaussian_smooth(fit[:, :2], sigma)
    need = required_depth(points, centre, rotation, tan_x, tan_y, margin=margin, top=top)
    radius = int(math.ceil(2 * sigma))
    depth = np.maximum(gaussian_smooth(running_max(need, radius), sigma), need)
    return np.column_stack([centre, depth]) @ rotation.T


# --- Blender ----------------------------------------------------------------------------


def sample_frames(frame_start: int, frame_end: int, every: int) -> np.ndarray:
    """Every ``every``-th frame of the range, always with both ends."""
    frames = np.arange(frame_start, frame_end + 1, max(1, every))
    if frames[-1] != frame_end:
        frames = np.append(frames, frame_end)
    return frames


def sample_points(scene, armatures, frames) -> np.ndarray:
    """World positions ``(S, P, 3)`` of every bone head and tail of ``armatures`` at ``frames``.

    One ``frame_set`` per sample for all figures together (the scene is
    restored to its current frame afterwards).
    """
    current = scene.frame_current
    counts = [len(a.pose.bones) for a in armatures]
    out = np.empty((len(frames), 2 * sum(counts), 3))
    buf = [np.empty(3 * c, dtype=np.float32) for c in counts]
    try:
        for s, frame in enumerate(frames):
            scene.frame_set(int(frame))
            parts = []
            for arm, b in zip(armatures, buf, strict=True):
                m = np.array(arm.matrix_world)
                for attr in ("head", "tail"):
                    arm.pose.bones.foreach_get(attr, b)
                    p = b.reshape(-1, 3).astype(np.float64)
                    parts.append(p @ m[:3, :3].T + m[:3, 3])
            out[s] = np.concatenate(parts)
    finally:
        scene.frame_set(current)
    return out


def frustum_tangents(camera_data, aspect: float) -> tuple[float, float]:
    """Half-angle tangents (x, y) of a camera with horizontal sensor fit at ``aspect`` (w/h)."""
    tan_x = camera_data.sensor_width / (2.0 * camera_data.lens)
    return tan_x, tan_x / aspect


def _key_vectors(obj, data_path: str, frames, values, *, group: str = "") -> None:
    """Key ``obj.<data_path>[0..n]`` at ``frames`` with ``values`` ``(S, n)``: Bezier, auto-clamped."""
    adt = obj.animation_data or obj.animation_data_create()
    action = adt.action
    if action is None:
        action = bpy.data.actions.new(f"{obj.name} track")
        compat.assign_action(obj, action)
    values = np.asarray(values, dtype=np.float64)
    for i in range(values.shape[1]):
        bag = compat.channelbag(action)
        old = bag.fcurves.find(data_path, index=i)
        if old is not None:
            bag.fcurves.remove(old)
        fc = compat.new_fcurve(action, data_path, index=i, group=group)
        fc.keyframe_points.add(len(frames))
        co = np.column_stack([frames, values[:, i]]).astype(np.float32)
        fc.keyframe_points.foreach_set("co", co.ravel())
        fc.keyframe_points.foreach_set("handle_left", co.ravel())
        fc.keyframe_points.foreach_set("handle_right", co.ravel())
        kinds = bpy.types.Keyframe.bl_rna.properties["handle_left_type"].enum_items
        auto = kinds["AUTO_CLAMPED"].value
        fc.keyframe_points.foreach_set("handle_left_type", [auto] * len(frames))
        fc.keyframe_points.foreach_set("handle_right_type", [auto] * len(frames))
        bezier = bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items["BEZIER"].value
        fc.keyframe_points.foreach_set("interpolation", [bezier] * len(frames))
        fc.update()


def frame_figures(
    scene,
    armatures,
    frame_start: int,
    frame_end: int,
    *,
    every: int | None = None,
    aspect: float | None = None,
    lens: float = 35.0,
    azimuth: float = 0.0,
    elevation: float = 12.0,
    smooth_seconds: float = 0.6,
    margin: float = 0.1,
    top: float = 0.28,
    collection=None,
    points=None,
):
    """The comparison camera, keyed to keep ``armatures`` in frame on ``[frame_start, frame_end]``.

    Samples every ``every``-th frame (default: ~1/15 s, at most ~400
    samples); ``aspect`` defaults to the render resolution's.  Makes it the
    scene camera; returns a :class:`Framing`.  ``points`` ``(S, P, 3)`` at
    :func:`sample_frames` may be passed when already sampled.
    """
    fps = scene.render.fps / scene.render.fps_base
    span = frame_end - frame_start + 1
    if every is None:
        every = max(1, round(fps / 15), math.ceil(span / 400))
    frames = sample_frames(frame_start, frame_end, every)
    if points is None:
        points = sample_points(scene, armatures, frames)
    if aspect is None:
        r = scene.render
        aspect = (r.resolution_x * r.pixel_aspect_x) / (r.resolution_y * r.pixel_aspect_y)

    cam = bpy.data.objects.get(CAMERA_NAME)
    if cam is None or cam.type != "CAMERA":
        cam = bpy.data.objects.new(CAMERA_NAME, bpy.data.cameras.new(CAMERA_NAME))
        (collection or scene.collection).objects.link(cam)
    data = cam.data
    data.lens = lens
    data.sensor_fit = "HORIZONTAL"
    data.sensor_width = 36.0
    rotation = view_rotation(azimuth, elevation)
    tan_x, tan_y = frustum_tangents(data, aspect)
    sigma = smooth_seconds * fps / every
    track = dolly_track(points, rotation, tan_x, tan_y, sigma=sigma, margin=margin, top=top)

    import mathutils

    cam.rotation_mode = "XYZ"
    cam.rotation_euler = mathutils.Matrix(rotation.tolist()).to_euler("XYZ")
    _key_vectors(cam, "location", frames, track, group="Camera")
    reach = np.linalg.norm(points - track[:, None], axis=-1).max()  # per sample: (S, P)
    data.clip_start = 0.05
    data.clip_end = float(max(100.0, 2 * reach))
    scene.camera = cam
    return Framing(cam, frames, points, track, rotation, tan_x, tan_y)


def in_view(scene, camera, points) -> np.ndarray:
    """Normalised view coordinates ``(P, 3)`` of world ``points`` (x, y in 0..1 inside; z depth)."""
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector

    return np.array([tuple(world_to_camera_view(scene, camera, Vector(p))) for p in points])
