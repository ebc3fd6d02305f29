"""Pose-bone F-curves ↔ numpy arrays: the one reader and writer of armature actions.

Any armature (bone space, :class:`~interp.tracks.Track` per pose bone):
:func:`pose_curves` fetches every pose-bone rotation/location curve's keys
(one ``foreach_get`` each), :func:`read_tracks` samples them at the clip
frames (key values where keys sit, ``fcurve.evaluate`` elsewhere), and
:func:`write_tracks` keys tracks back.  Our ASF armatures (joint space, the
stored axis frames): :func:`joint_clip` / :func:`read_channels` bring tracks
back to ASF joint-space ``Channels``, :func:`write_action` keys ``Channels``
(or quaternions) and :func:`joint_result_tracks` a method's result.  The
importer, the AMC exporter, Resample & Interpolate and the Blender baseline
all go through here.

Keys: one per sample, written with ``keyframe_points.add`` + ``foreach_set``
(``co``, ``interpolation``, ``type``), never per-frame ``keyframe_insert``;
a Resample result keeps only its kept keys where Blender's own curve is the
method (:func:`exact_keys`).  Interpolation of dense keys is LINEAR: a
dense capture at its own rate needs none, and linear keeps every in-between
(sub-frames, time stretch) inside the captured samples, where Bézier handles
would overshoot.  Curves are grouped per bone;
:func:`write_action` keys rotation curves only for bones with rotation dofs,
location curves only for the root.

``fcurve.update()`` (sort the keys, recalculate every handle: about 40 % of
a write) runs only where it changes something (:func:`set_keys`): for keys
out of order, a non-LINEAR interpolation or explicit handle types.  LINEAR
keys in order evaluate without their handles, which are left as
``keyframe_points.add`` makes them (``AUTO_CLAMPED``, not placed).  Blender
places them itself whenever keys are edited or their interpolation or
handle type is changed in an editor; code that switches keys to Bézier
through the Python API must call ``fcurve.update()`` after, as the baseline
(:func:`baseline.keep_keys`, through :func:`set_keys`) does.
"""

from __future__ import annotations

from dataclasses import dataclass

import bpy
import numpy as np

from ..interp import euler as euler_angles
from ..interp import methods
from ..interp import rotations as rot
from ..interp.channels import Channels, euler_to_quats
from ..interp.tracks import EULER_MODES, Track
from . import compat
from .armature import ROOT, joint_frames, skeleton_from_armature

_PROPS = bpy.types.Keyframe.bl_rna.properties
_INTERPOLATION = {item.identifier: item.value for item in _PROPS["interpolation"].enum_items}
_HANDLE = {item.identifier: item.value for item in _PROPS["handle_left_type"].enum_items}
_KEY_TYPE = {item.identifier: item.value for item in _PROPS["type"].enum_items}  # KEYFRAME … GENERATED (4.2+)
_POSE_PROPS = ("rotation_quaternion", "rotation_euler", "location")


class BoneMismatchError(ValueError):
    """A motion whose bones are not the armature's (the message names them)."""


class NonFiniteKeyError(ValueError):
    """A key (or an evaluated value) that is NaN or infinite; the message names the curve and frame."""


def fcurve_path(bone: str, prop: str) -> str:
    """The F-curve data path of pose bone ``bone``'s property ``prop``."""
    return f'pose.bones["{bpy.utils.escape_identifier(bone)}"].{prop}'


def check_bones(armature_names, motion_names, *, what="motion", target="armature") -> None:
    """Raise :class:`BoneMismatchError` naming the bones missing from / extra in ``motion_names``.

    ``armature_names`` are the bones that need channels (those with dofs).
    """
    have = set(motion_names)
    missing = [n for n in armature_names if n not in have]
    extra = [n for n in motion_names if n not in set(armature_names)]
    if missing or extra:
        parts = []
        if missing:
            parts.append("missing bones: " + ", ".join(missing))
        if extra:
            parts.append("extra bones: " + ", ".join(extra))
        raise BoneMismatchError(f"{what} does not match {target}: " + "; ".join(parts))


# --- reading ----------------------------------------------------------------------------


def fcurve_keys(fc) -> tuple[np.ndarray, np.ndarray]:
    """Key times and values of ``fc`` (float32, as stored), one ``foreach_get``."""
    points = fc.keyframe_points
    co = np.empty(2 * len(points), dtype=np.float32)
    points.foreach_get("co", co)
    return co[0::2], co[1::2]


def sample(fc, frames, keys=None, *, evaluate: bool = False) -> np.ndarray:
    """Values of ``fc`` at ``frames``: the key values where keys sit exactly there, else evaluated.

    ``keys``: ``fc``'s :func:`fcurve_keys` when already fetched; ``evaluate``: Blender's
    evaluation (``fcurve.evaluate``) at every frame.
    """
    frames = np.asarray(frames, dtype=np.float64)
    out = np.empty(len(frames), dtype=np.float64)
    exact = np.zeros(len(frames), dtype=bool)
    if not evaluate:
        t, v = fcurve_keys(fc) if keys is None else keys
        want = frames.astype(np.float32)
        idx = np.clip(np.searchsorted(t, want), 0, max(len(t) - 1, 0))
        if len(t):
            exact = t[idx] == want
        out[exact] = v[idx[exact]]
    for i in np.flatnonzero(~exact):  # only sparse, hand-keyed curves (or evaluate) get here
        out[i] = fc.evaluate(float(frames[i]))
    return out


def check_finite(action, curves: dict) -> None:
    """Raise :class:`NonFiniteKeyError` at the first key of ``curves`` (:func:`pose_curves`) whose frame
    or value is NaN or infinite, naming ``action``, the curve and the frame."""
    for group in curves.values():
        for fc, t, v in group.values():
            bad = ~(np.isfinite(t) & np.isfinite(v))
            if bad.any():
                k = int(np.flatnonzero(bad)[0])
                more = f" (and {int(bad.sum()) - 1} more)" if bad.sum() > 1 else ""
                raise NonFiniteKeyError(
                    f"{action.name}: {fc.data_path}[{fc.array_index}] has a non-finite key ({v[k]:g}) "
                    f"at frame {t[k]:g}{more}: fix or delete it first"
                )


def frame_range(action) -> tuple[int, int]:
    """The integer frames ``action`` spans: its manual frame range when set, else its first to last key."""
    if action.use_frame_range:
        first, last = action.frame_start, action.frame_end
    else:
        times = action_key_times(action)
        if not len(times):
            raise ValueError(f"{action.name} has no keys")
        first, last = times[0], times[-1]
    return int(round(first)), int(round(last))


def action_key_times(action) -> np.ndarray:
    """The sorted frames at which any F-curve of ``action`` has a key."""
    times = [fcurve_keys(fc)[0] for fc in compat.fcurves(action)]
    return np.unique(np.concatenate(times)).astype(np.float64) if times else np.zeros(0)


def pose_curves(action) -> dict:
    """``{(bone, prop): {index: (fcurve, key times, key values)}}`` of the pose-bone rotation and
    location curves (keys float32, fetched once)."""
    out: dict = {}
    for fc in compat.fcurves(action):
        path = fc.data_path
        if not path.startswith("pose.bones["):
            continue
        head, _, prop = path.rpartition(".")
        if prop not in _POSE_PROPS:
            continue
        bone = head[len('pose.bones["') : -2].replace('\\"', '"').replace("\\\\", "\\")
        out.setdefault((bone, prop), {})[fc.array_index] = (fc, *fcurve_keys(fc))
    return out


def read_tracks(
    obj, curves: dict, frames, *, quaternion_first: bool = False, euler_orders=None, evaluate: bool = False
) -> list[Track]:
    """Bone-space tracks of every pose bone of ``obj`` with rotation curves (or a location).

    ``curves`` from :func:`pose_curves`; sampled at ``frames`` (:func:`sample`).
    A bone's rotation comes from the curves of its current mode when they
    exist, else from whichever rotation curves it has (quaternion, then Euler
    in the bone's mode, else ``euler_orders[bone]``, else XYZ);
    ``quaternion_first``: quaternion curves whenever there are some.  Missing
    components take the rest value.  ``Track.paths``: the ``(data_path,
    index)`` of the curves read.
    """
    frames = np.asarray(frames, dtype=np.float64)
    euler_orders = euler_orders or {}

    def read(name, group, prop, n, default, paths):
        values = np.empty((len(frames), n))
        for i in range(n):
            if i in group:
                fc, t, v = group[i]
                values[:, i] = sample(fc, frames, (t, v), evaluate=evaluate)
                paths.add((fcurve_path(name, prop), i))
            else:
                values[:, i] = default[i]
        return values

    tracks = []
    for pb in obj.pose.bones:
        name, mode, paths = pb.name, pb.rotation_mode, set()
        q, e, loc = (curves.get((name, p)) for p in _POSE_PROPS)
        if q and (mode == "QUATERNION" or quaternion_first or not e):
            track = Track(name, "QUATERNION", read(name, q, "rotation_quaternion", 4, (1, 0, 0, 0), paths))
        elif e:
            order = mode if mode in EULER_MODES else euler_orders.get(name, "XYZ")
            track = Track(name, order, read(name, e, "rotation_euler", 3, (0, 0, 0), paths))
        elif loc:
            track = Track(name, "QUATERNION", None)
        else:
            continue
        if loc:
            track.location = read(name, loc, "location", 3, (0, 0, 0), paths)
        track.paths = paths
        tracks.append(track)
    return tracks


# --- writing ----------------------------------------------------------------------------


def _replace_keys(fc, co, interpolation):
    """``fc``'s keys replaced by ``co`` ``(n, 2)`` float32 ``(frame, value)``; ``interpolation`` one name for
    all, or one per key."""
    points = fc.keyframe_points
    if len(points):
        points.clear()
    points.add(len(co))
    points.foreach_set("co", co.ravel())
    if isinstance(interpolation, str):
        ids = np.full(len(co), _INTERPOLATION[interpolation], dtype=np.int32)
    else:
        ids = np.array([_INTERPOLATION[i] for i in interpolation], dtype=np.int32)
    points.foreach_set("interpolation", ids)
    return points


def _set_handle_types(points, handle_type: str) -> None:
    types = np.full(len(points), _HANDLE[handle_type], dtype=np.int32)
    points.foreach_set("handle_left_type", types)
    points.foreach_set("handle_right_type", types)


def set_key_types(points, is_key) -> None:
    """Keys where ``is_key`` (bool per key) Blender's ``'KEYFRAME'``, the others ``'GENERATED'``: the Dope
    Sheet and Graph Editor draw the kept keys apart from the frames a method filled in."""
    kinds = np.where(np.asarray(is_key, dtype=bool), _KEY_TYPE["KEYFRAME"], _KEY_TYPE["GENERATED"])
    points.foreach_set("type", kinds.astype(np.int32))


def set_keys(
    fc, frames, values, *, interpolation: str = "LINEAR", handle_type=None, update=None, is_key=None
) -> None:
    """Make ``(frames, values)`` the keys of ``fc`` (its old keys removed), one ``foreach_set`` each.

    ``handle_type`` (e.g. ``'AUTO_CLAMPED'``) on both sides when given;
    ``is_key`` (bool per key): :func:`set_key_types`.
    ``update`` (default: only when it matters, see the module notes) calls
    ``fcurve.update()``: keys sorted, handles placed by Blender.
    """
    f32 = np.asarray(frames, dtype=np.float32)
    co = np.empty((len(f32), 2), dtype=np.float32)
    co[:, 0] = f32
    co[:, 1] = values
    points = _replace_keys(fc, co, interpolation)
    if handle_type is not None:
        _set_handle_types(points, handle_type)
    if is_key is not None:
        set_key_types(points, is_key)
    if update is None:
        update = interpolation != "LINEAR" or handle_type is not None or bool(np.any(np.diff(f32) <= 0))
    if update:
        fc.update()


def new_curve(action, data_path: str, index: int, group: str):
    """A new, empty F-curve ``data_path[index]`` on ``action`` (replacing one of that path)."""
    bag = compat.channelbag(action)
    old = bag.fcurves.find(data_path, index=index)
    if old is not None:
        bag.fcurves.remove(old)
    return compat.new_fcurve(action, data_path, index, group)


def key_curve(action, data_path: str, index: int, group: str, frames, values, **options):
    """A new F-curve ``data_path[index]`` on ``action`` (replacing one of that path) keyed by
    :func:`set_keys`; returns it."""
    fc = new_curve(action, data_path, index, group)
    set_keys(fc, frames, values, **options)
    return fc


def write_tracks(action, tracks: list[Track], frames, *, schedule=None, method=None) -> None:
    """Key bone-space tracks on ``action``: one curve per source curve in ``paths``.

    Without ``schedule``: every frame, linear.  With the ``schedule`` and the
    (resolved) ``method`` of a Resample & Interpolate result: a curve that
    Blender's own F-curve plays exactly (:func:`exact_keys`: Linear or Bezier
    Euler on Euler bones, a linear or Bezier root translation) gets only the
    kept keys (and copied frames); any other is baked on every frame.  Kept
    keys are ``'KEYFRAME'``, every other key ``'GENERATED'``.
    """
    f32 = np.asarray(frames, dtype=np.float32)
    is_key = None if schedule is None else schedule.is_key
    euler_method = method is not None and method.rotation == "euler"
    for t in tracks:
        props = []
        if t.rotation is not None:
            prop = "rotation_quaternion" if t.mode == "QUATERNION" else "rotation_euler"
            props.append(
                (prop, t.rotation, method.curve if euler_method and prop == "rotation_euler" else None)
            )
        if t.location is not None:
            props.append(("location", t.location, method.root_curve if method is not None else None))
        for prop, values, curve in props:
            path = fcurve_path(t.bone, prop)
            for i in range(values.shape[1]):
                if (path, i) not in t.paths:
                    continue
                exact = exact_keys(values[:, i], schedule, curve) if curve is not None else None
                if exact is None:
                    key_curve(action, path, i, t.bone, f32, values[:, i], is_key=is_key)
                    continue
                index, interpolation, left, right = exact
                fc = new_curve(action, path, i, t.bone)
                if left is None:
                    set_keys(
                        fc, f32[index], values[index, i], interpolation=interpolation, is_key=is_key[index]
                    )
                else:
                    co = np.stack([index + frames[0], values[index, i]], axis=1)
                    shift = np.array([frames[0], 0.0])
                    set_bezier_keys(fc, co, left + shift, right + shift, interpolation=interpolation,
                                    is_key=is_key[index])  # fmt: skip


def exact_keys(values, schedule, curve):
    """The sparse keys with which Blender's own F-curve plays ``values`` ``(F,)`` exactly, or None.

    ``values`` hold a method's result (kept keys, refilled and copied
    frames); ``curve`` its curve class.  When the refilled frames are that
    curve through the kept keys' values (within float64 rounding): a
    ``LinearCurve`` is LINEAR keys; the spec's ``BezierCurve`` is Bezier keys
    whose handles are its control points at 1/3 and 2/3 of each segment in
    time (handle_right of key n = ``(x_n + h/3, a_n)``, handle_left of key
    n + 1 = ``(x_{n+1} − h/3, b_{n+1})``; Blender's Bezier segment with
    handles there is the cubic Bezier in ``t``).  Copied frames (outside the
    keys) are LINEAR keys too.  Returns ``(index, interpolation, handle_left,
    handle_right)``: frame indices of the keys, one interpolation per key and
    the handles ``(n, 2)`` (frames from the clip's first) or None for LINEAR.
    """
    if curve not in (methods.LinearCurve, methods.BezierCurve):
        return None
    values = np.asarray(values, dtype=np.float64)
    keys = schedule.keys
    if len(keys) < 2 or (curve is methods.BezierCurve and len(keys) < 3):
        return None
    fitted = curve(keys, values[keys], methods.EUCLID)
    dropped = np.flatnonzero(schedule.dropped)
    if len(dropped):
        tol = 1e-9 * max(1.0, float(np.abs(values).max()))
        if not np.abs(fitted(dropped) - values[dropped]).max() <= tol:  # NaN: not exact either
            return None
    index = np.union1d(keys, np.flatnonzero(schedule.copied))
    if curve is methods.LinearCurve:
        return index, "LINEAR", None, None
    starts = np.isin(index, keys[:-1])  # a kept key that starts a Bezier segment
    interpolation = np.where(starts, "BEZIER", "LINEAR")
    x = index.astype(np.float64)
    v = values[index]
    left = np.stack([x - 1.0 / 3.0, v], axis=1)  # copied frames: short flat handles (LINEAR anyway)
    right = np.stack([x + 1.0 / 3.0, v], axis=1)
    k = np.searchsorted(index, keys)  # where the kept keys sit among the written ones
    h = np.diff(keys).astype(np.float64)
    right[k[:-1], 0] = keys[:-1] + h / 3.0
    right[k[:-1], 1] = fitted.a[:-1]
    left[k[1:], 0] = keys[1:] - h / 3.0
    left[k[1:], 1] = fitted.b[1:]
    left[k[0]] = 2.0 * np.array([keys[0], values[keys[0]]]) - right[k[0]]  # outer handles: mirrored
    right[k[-1]] = 2.0 * np.array([keys[-1], values[keys[-1]]]) - left[k[-1]]
    return index, interpolation, left, right


# --- joint space (our ASF armatures) ----------------------------------------------------


@dataclass
class JointClip:
    """An ASF armature's tracks in joint space: what ``read_channels`` gives, plus the true rotations."""

    skeleton: object
    channels: Channels
    truth: np.ndarray  # (F, B, 4) joint-space rotations as read (not projected on the dofs)


def joint_clip(
    obj,
    tracks: list[Track],
    *,
    continuous: bool = True,
    n_frames=None,
    skeleton=None,
    smooth: bool = False,
    full_3dof: bool = False,
) -> JointClip:
    """Bone-space tracks of our ASF armature ``obj`` → ASF joint-space channels.

    Bone → joint by the stored axis frames; Euler bones whose frame is a
    signed axis permutation give the ASF angles exactly, the others come out
    continuous from the quaternions (nearest the previous frame, the first
    frame nearest 0), restricted to each bone's dofs; vectorised over frames.
    ``continuous=False`` (enough for quaternion methods, which only see
    rotations) takes principal angles instead; ``smooth=True`` follows the
    angles' smooth path through gimbal lock (``interp.euler.smooth``: what
    the AMC exporter reads).  ``n_frames``: the clip length when no
    track has a rotation.
    """
    skeleton = skeleton_from_armature(obj) if skeleton is None else skeleton
    frames_of = joint_frames(obj, skeleton)
    names = frames_of.names
    by_name = {t.bone: t for t in tracks}
    if n_frames is None:
        n_frames = len(next(t.rotation if t.rotation is not None else t.location for t in tracks))
    maps = frames_of.euler_maps()
    dofs = frames_of.dof_mask
    if full_3dof:
        dofs = dofs | (dofs.sum(axis=1, keepdims=True) > 1)  # a 1-dof bone stays on its axis anyway
    bone_q = np.zeros((n_frames, len(names), 4))
    bone_q[..., 0] = 1.0
    direct = {}
    for b, name in enumerate(names):
        t = by_name.get(name)
        if t is None or t.rotation is None:
            continue
        if t.mode != "QUATERNION" and maps[b] is not None and maps[b].order == t.mode:
            direct[b] = maps[b].to_joint(t.rotation) * dofs[b]  # no decomposition: exact
        bone_q[:, b] = t.quaternions
    joint = frames_of.to_joint(bone_q)
    to_euler = (
        (euler_angles.smooth if smooth else euler_angles.continuous) if continuous else euler_angles.principal
    )
    euler = to_euler(joint, frames_of.orders, dofs)
    for b, e in direct.items():
        euler[:, b] = e
    root = by_name.get(ROOT)
    loc = root.location if root is not None and root.location is not None else np.zeros((n_frames, 3))
    translation = frames_of.root_translation(loc)
    mask, orders = frames_of.dof_mask.copy(), list(frames_of.orders)
    return JointClip(skeleton, Channels(list(names), np.degrees(euler), mask, orders, translation), joint)


def asf_tracks(obj, action, frames, skeleton, *, evaluated: bool = False) -> list[Track]:
    """The pose tracks of our ASF armature ``obj`` for ``action`` at ``frames`` (quaternion curves first,
    Euler ones in the pose bone's mode, else the bone's ASF axis order).

    ``evaluated``: ``frames`` are consecutive integers and every curve without
    a key on each of them is sampled by Blender's own evaluation in one go
    (:func:`evaluated_curves`), not frame by frame.
    """
    curves = pose_curves(action)
    if evaluated and len(frames):
        curves = evaluated_curves(action, curves, int(frames[0]), int(frames[-1]))
    orders = {ROOT: skeleton.root.axis.upper()}
    orders.update((n, b.axis_order.upper()) for n, b in skeleton.bones.items())
    return read_tracks(obj, curves, frames, quaternion_first=True, euler_orders=orders)


def evaluated_curves(action, curves: dict, first: int, last: int) -> dict:
    """``curves`` (:func:`pose_curves`) where each curve lacking a key on some frame ``first..last`` has
    Blender's evaluation at every one of those frames as its keys (:func:`bake_values`, one baked copy)."""
    frames = np.arange(first, last + 1, dtype=np.float32)
    sparse = [
        (key, i)
        for key, group in curves.items()
        for i, (_, t, _) in group.items()
        if not np.isin(frames, t).all()
    ]
    if not sparse:
        return curves
    out = {key: dict(group) for key, group in curves.items()}
    paths = [(curves[key][i][0].data_path, i) for key, i in sparse]
    values = bake_values(action, paths, first, last).astype(np.float32)
    for c, (key, i) in enumerate(sparse):
        out[key][i] = (curves[key][i][0], frames, values[:, c])
    return out


def read_joint_clip(
    obj, action=None, *, frames=None, smooth: bool = False, full_3dof: bool = False, evaluated: bool = False
):
    """``action`` (default: ``obj``'s active action) as a :class:`JointClip` (ASF joint space).

    Sampled at ``frames`` (default: every key of the action; ``evaluated``:
    :func:`asf_tracks`).  Euler angles come out continuous frame to frame
    (nearest the previous frame, the first frame nearest 0), restricted to
    each bone's dofs.  A bone's quaternion curves win over its Euler ones;
    Euler curves are read in the pose bone's Euler mode, else in the bone's
    ASF axis order.  ``smooth``: through gimbal lock on the angles' smooth
    path (:func:`joint_clip`), as the AMC exporter reads; ``full_3dof``: all
    three angles of every bone with two dofs (:func:`joint_clip`).
    """
    if action is None:
        action = obj.animation_data.action if obj.animation_data else None
    if action is None:
        raise ValueError(f"{obj.name} has no action")
    skeleton = skeleton_from_armature(obj)
    times = action_key_times(action) if frames is None else np.asarray(frames, dtype=np.float64)
    tracks = asf_tracks(obj, action, times, skeleton, evaluated=evaluated)
    return joint_clip(obj, tracks, n_frames=len(times), skeleton=skeleton, smooth=smooth, full_3dof=full_3dof)


def read_channels(
    obj, action=None, *, frames=None, smooth: bool = False, full_3dof: bool = False
) -> Channels:
    """``action`` as ASF joint-space ``Channels`` (:func:`read_joint_clip`)."""
    return read_joint_clip(obj, action, frames=frames, smooth=smooth, full_3dof=full_3dof).channels


def joint_result_tracks(obj, clip: JointClip, result, tracks: list[Track]) -> list[Track]:
    """The joint-space ``result`` (an ``Interpolation`` of ``clip.channels``) as bone-space tracks
    with the source's curves (and modes).

    Quaternion bones: the method's rotations through the stored axis frames
    (``JointFrames.to_bone``), in the source's sign convention frame by frame.
    Euler bones whose frame is a signed axis permutation: the result's ASF
    angles themselves (Euler methods as interpolated, quaternion methods on
    all three slots, as ``cli.py --force-3dof``); other Euler bones: the
    angles continuous from the keys (``interp.euler.refill``, ties to the
    source angles).
    Root location from the root translation.  Kept keys: the source values.
    """
    frames_of = joint_frames(obj, clip.skeleton)
    index = {n: b for b, n in enumerate(frames_of.names)}
    maps = frames_of.euler_maps()
    euler = methods.get_method(result.method).rotation == "euler"
    bone_q = frames_of.to_bone(result.rotations)
    angles = None
    keep = ~result.schedule.dropped
    out = []
    for t in tracks:
        b = index.get(t.bone)
        if b is None:
            continue
        value = None
        if t.rotation is not None and t.mode == "QUATERNION":
            value = rot.quat_align(bone_q[:, b], t.rotation)
        elif t.rotation is not None:
            if maps[b] is not None and maps[b].order == t.mode:
                if angles is None:
                    angles = np.radians(result.channels(full_3dof=not euler).euler)
                value = maps[b].to_bone(angles[:, b])
            else:
                value = t.rotation.copy()
                value[~keep] = euler_angles.refill(
                    bone_q[~keep, b, None],
                    result.schedule,
                    t.rotation[result.schedule.keys, None],
                    [t.mode],
                    capture=t.rotation[~keep, None],
                )[:, 0]
        if value is not None:
            value[keep] = t.rotation[keep]
        location = None
        if t.location is not None and t.bone == ROOT:
            location = frames_of.root_location(result.translation)
            location[keep] = t.location[keep]
        elif t.location is not None:
            location = t.location
        out.append(Track(t.bone, t.mode, value, location, t.paths))
    return out


def write_action(
    obj,
    action,
    channels: Channels,
    *,
    quaternions=None,
    frames=None,
    frame_start: float = 1.0,
    rotation_mode: str | None = None,
    interpolation: str = "LINEAR",
    assign: bool = True,
    progress=None,
):
    """Key ``channels`` (ASF joint space) onto ``action`` for armature ``obj``; returns ``action``.

    ``quaternions`` ``(F, B, 4)`` (bones in ``channels.names`` order), when
    given, replace the rotations of ``channels.euler`` (e.g. a SLERP result).
    Keys sit at ``frames`` ``(F,)`` (default ``frame_start, frame_start + 1, …``).
    ``rotation_mode`` ``'QUATERNION'`` or ``'NATIVE'`` (Euler in each bone's
    ASF axis order, continuous); default: each pose bone's current mode.
    Curves of the same paths already on ``action`` are replaced.
    ``progress(fraction)`` is called while keying.
    """
    frames_of = joint_frames(obj)
    names = frames_of.names
    check_bones(names, channels.names, what="channels", target=obj.name)
    idx = [channels.index(n) for n in names]
    if quaternions is None:
        joint = euler_to_quats(channels.euler[:, idx], frames_of.orders)
    else:
        joint = np.asarray(quaternions, dtype=np.float64)[:, idx]
    bone_q = frames_of.to_bone(joint)
    n_frames = bone_q.shape[0]
    times = frame_start + np.arange(n_frames) if frames is None else np.asarray(frames, dtype=np.float64)

    maps = frames_of.euler_maps()
    modes = []
    for b, (name, order) in enumerate(zip(names, frames_of.orders, strict=True)):
        pb = obj.pose.bones[name]
        if rotation_mode == "QUATERNION":
            pb.rotation_mode = "QUATERNION"
        elif rotation_mode == "NATIVE":
            pb.rotation_mode = maps[b].order if maps[b] is not None else order
        modes.append(pb.rotation_mode)
    keyed = [b for b in range(len(names)) if frames_of.dof_mask[b].any()]
    euler = {}
    decompose = []
    for b in (b for b in keyed if modes[b] in EULER_MODES):
        if quaternions is None and maps[b] is not None and modes[b] == maps[b].order:
            euler[b] = maps[b].to_bone(np.radians(channels.euler[:, idx[b]]))  # the ASF angles themselves
        else:
            decompose.append(b)
    if decompose:
        e = euler_angles.continuous(bone_q[:, decompose], [modes[b] for b in decompose])
        euler.update({b: e[:, i] for i, b in enumerate(decompose)})

    def key(data_path, index, group, values):
        key_curve(action, data_path, index, group, times, values, interpolation=interpolation)

    skeleton_root_dofs = [d.lower() for d in obj.data["asf_root_order"].split()]
    if any(d in skeleton_root_dofs for d in ("tx", "ty", "tz")):
        loc = frames_of.root_location(channels.translation)
        for i in range(3):
            key(fcurve_path(ROOT, "location"), i, ROOT, loc[:, i])
    for done, b in enumerate(keyed):
        name = names[b]
        if b in euler:
            for i in range(3):
                key(fcurve_path(name, "rotation_euler"), i, name, euler[b][:, i])
        else:
            for i in range(4):
                key(fcurve_path(name, "rotation_quaternion"), i, name, bone_q[:, b, i])
        if progress is not None:
            progress((done + 1) / len(keyed))
    if assign:
        compat.assign_action(obj, action)
    return action


# --- Bezier keys with given handles (Reduce Keys) ----------------------------------------


def set_bezier_keys(
    fc, co, handle_left, handle_right, *, handle_type: str = "FREE", interpolation="BEZIER", is_key=None
) -> None:
    """Make the Bezier keys ``co`` ``(K, 2)`` with these handles ``(K, 2)`` the keys of ``fc``.

    ``fcurve.update()`` recalculates every handle that is not ``FREE`` (an
    ``ALIGNED`` handle is turned to line up with its twin), so the keys are
    written ``FREE``, updated (sorted; ``FREE`` handles stay where they are),
    and only then given ``handle_type`` on both sides: the stored handles are
    the ones passed here, to float32.  Frames must be increasing.
    ``interpolation``: one for all keys or one per key; ``is_key``: :func:`set_key_types`.
    """
    points = _replace_keys(fc, np.asarray(co, dtype=np.float32), interpolation)
    if is_key is not None:
        set_key_types(points, is_key)
    points.foreach_set("handle_left", np.asarray(handle_left, dtype=np.float32).ravel())
    points.foreach_set("handle_right", np.asarray(handle_right, dtype=np.float32).ravel())
    _set_handle_types(points, "FREE")
    fc.update()
    if handle_type != "FREE":
        _set_handle_types(points, handle_type)


def bake_values(action, paths, first: int, last: int) -> np.ndarray:
    """Blender's evaluation of ``action``'s curves ``paths`` ``[(data_path, index)]`` at every frame
    ``first..last``: ``(F, C)`` (float32 values, as F-curves store them).

    A temporary copy of the action is baked (``fcurve.convert_to_samples``: the
    animation system's own F-curve evaluation, modifiers included, in C) and
    read with one ``foreach_get`` per curve, then removed; ``action`` is not changed.
    A path the action has no curve for raises ``KeyError``.
    """
    n = last - first + 1
    out = np.empty((n, len(paths)), dtype=np.float64)
    copy = action.copy()
    try:
        found = {(fc.data_path, fc.array_index): fc for fc in compat.fcurves(copy)}
        buf = np.empty(2 * n, dtype=np.float32)
        for c, path in enumerate(paths):
            fc = found[path]
            fc.convert_to_samples(first, last + 1)
            points = fc.sampled_points
            if len(points) != n:
                raise RuntimeError(f"{path}: {len(points)} samples baked for {n} frames")
            points.foreach_get("co", buf)
            out[:, c] = buf[1::2]
    finally:
        bpy.data.actions.remove(copy)
    return out


# --- keys at some frames, the others kept (Fill Gaps) ------------------------------------


def put_keys(fc, frames, values) -> None:
    """Key ``values`` at ``frames`` on ``fc`` and keep its other keys as they are.

    A key already at one of ``frames`` takes the new value (its handles moved
    with it); the other frames get new keys with the interpolation of the key
    before them (LINEAR before the first).  One ``foreach_get`` / ``foreach_set``
    per property, then ``fcurve.update()`` sorts the keys and places the new
    ones' handles.
    """
    f32 = np.asarray(frames, dtype=np.float32)
    val = np.asarray(values, dtype=np.float32)
    points = fc.keyframe_points
    t, v = fcurve_keys(fc)
    n_old = len(t)
    idx = np.clip(np.searchsorted(t, f32), 0, max(n_old - 1, 0))
    hit = (t[idx] == f32) if n_old else np.zeros(len(f32), dtype=bool)
    if hit.any():
        delta = np.zeros(n_old, dtype=np.float32)
        delta[idx[hit]] = val[hit] - v[idx[hit]]
        for prop in ("handle_left", "handle_right"):
            h = np.empty(2 * n_old, dtype=np.float32)
            points.foreach_get(prop, h)
            h[1::2] += delta
            points.foreach_set(prop, h)
        v = v.copy()
        v[idx[hit]] = val[hit]
    new = ~hit
    interp = np.empty(n_old, dtype=np.int32)
    points.foreach_get("interpolation", interp)
    before = np.searchsorted(t, f32[new]) - 1
    linear = _INTERPOLATION["LINEAR"]
    new_interp = np.where(before >= 0, interp[np.maximum(before, 0)] if n_old else linear, linear)
    points.add(int(new.sum()))
    co = np.empty((len(points), 2), dtype=np.float32)
    co[:n_old, 0], co[:n_old, 1] = t, v
    co[n_old:, 0], co[n_old:, 1] = f32[new], val[new]
    points.foreach_set("co", co.ravel())
    points.foreach_set("interpolation", np.concatenate([interp, new_interp.astype(np.int32)]))
    fc.update()
