"""A camera that keeps every figure in frame while the performer travels.

The camera keeps one orientation (a front view, slightly from above, looking
across the row of a side-by-side layout) and dollies: on every k-th frame
the bone heads and tails of all figures are sampled, the position that fits
them all into the 16:9 frustum (with margins, more at the top where the
labels are) is solved in closed form, the sideways/vertical path is smoothed
with a Gaussian, the distance is smoothed over a running maximum (so that
smoothing never cuts anyone off), and the result is keyed with
``foreach_set`` (Bezier, auto-clamped).  The fit is pure numpy
(:func:`view.framing.fit_positions`), testable without Blender.  A side-by-side
grid uses :func:`orthographic` instead (still; the figures keep to their cells).
The scene's own camera is never changed here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import bpy
import numpy as np

from ..view.framing import dolly_track, view_rotation
from . import compat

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


def key_vectors(obj, data_path: str, frames, values, *, group: str = "") -> None:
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


@dataclass(frozen=True)
class FramingOptions:
    """How the comparison camera looks at the figures."""

    every: int | None = None  # sample step (frames); None: ~1/15 s, at most ~400 samples
    aspect: float | None = None  # width / height; None: the scene's render resolution
    lens: float = 35.0
    azimuth: float = 0.0  # degrees; 0 = Blender's front view
    elevation: float = 12.0  # degrees, looking down
    smooth_seconds: float = 0.6  # of the camera's sideways and vertical path
    margin: float = 0.1  # free fraction of the half-frame at the sides and the bottom
    top: float = 0.28  # free fraction of the half-frame at the top (the labels)


def camera_object(scene, collection=None):
    """The comparison camera (made in ``collection`` when missing); the scene's camera is left alone."""
    cam = bpy.data.objects.get(CAMERA_NAME)
    if cam is None or cam.type != "CAMERA":
        cam = bpy.data.objects.new(CAMERA_NAME, bpy.data.cameras.new(CAMERA_NAME))
        (collection or scene.collection).objects.link(cam)
    return cam


def sample_step(scene, frame_start: int, frame_end: int, every: int | None = None) -> int:
    """The camera's sample step: ``every``, else ~1/15 s and at most ~400 samples over the range."""
    if every is not None:
        return max(1, int(every))
    fps = scene.render.fps / scene.render.fps_base
    return max(1, round(fps / 15), math.ceil((frame_end - frame_start + 1) / 400))


def scene_aspect(scene) -> float:
    r = scene.render
    return (r.resolution_x * r.pixel_aspect_x) / (r.resolution_y * r.pixel_aspect_y)


def frame_figures(
    scene, armatures, frame_start, frame_end, options: FramingOptions | None = None, *, collection=None
):
    """The comparison camera, keyed to keep ``armatures`` in frame on ``[frame_start, frame_end]``.

    Returns a :class:`Framing`; the scene's own camera is not changed (the
    render job makes this one active for its duration).
    """
    o = options or FramingOptions()
    fps = scene.render.fps / scene.render.fps_base
    every = sample_step(scene, frame_start, frame_end, o.every)
    frames = sample_frames(frame_start, frame_end, every)
    points = sample_points(scene, armatures, frames)
    aspect = o.aspect or scene_aspect(scene)
    cam = camera_object(scene, collection)
    data = cam.data
    data.type = "PERSP"
    data.lens = o.lens
    data.sensor_fit = "HORIZONTAL"
    data.sensor_width = 36.0
    rotation = view_rotation(o.azimuth, o.elevation)
    tan_x, tan_y = frustum_tangents(data, aspect)
    sigma = o.smooth_seconds * fps / every
    track = dolly_track(points, rotation, tan_x, tan_y, sigma=sigma, margin=o.margin, top=o.top)
    _orient(cam, rotation)
    key_vectors(cam, "location", frames, track, group="Camera")
    reach = np.linalg.norm(points - track[:, None], axis=-1).max()  # per sample: (S, P)
    data.clip_start = 0.05
    data.clip_end = float(max(100.0, 2 * reach))
    return Framing(cam, frames, points, track, rotation, tan_x, tan_y)


def _orient(cam, rotation) -> None:
    import mathutils

    cam.rotation_mode = "XYZ"
    cam.rotation_euler = mathutils.Matrix(np.asarray(rotation).tolist()).to_euler("XYZ")


def orthographic(scene, rotation, width: float, distance: float, *, collection=None):
    """A still orthographic comparison camera ``width`` wide, ``distance`` back from the origin."""
    cam = camera_object(scene, collection)
    if cam.animation_data is not None and cam.animation_data.action is not None:
        action = cam.animation_data.action
        cam.animation_data.action = None
        if action.users == 0:
            bpy.data.actions.remove(action)
    data = cam.data
    data.type = "ORTHO"
    data.sensor_fit = "HORIZONTAL"
    data.ortho_scale = float(width)
    data.clip_start = 0.05
    data.clip_end = float(2 * distance)
    _orient(cam, rotation)
    cam.location = tuple(float(v) for v in np.asarray(rotation) @ np.array([0.0, 0.0, distance]))
    return cam


def in_view(scene, camera, points) -> np.ndarray:
    """Normalised view coordinates ``(P, 3)`` of world ``points`` (x, y in 0..1 inside; z depth)."""
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector

    return np.array([tuple(world_to_camera_view(scene, camera, Vector(p))) for p in points])
