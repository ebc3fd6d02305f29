"""Joint-space channels ↔ the action of one of our armatures.

:func:`write_action` keys ASF joint-space rotations (``Channels`` Euler
degrees, or quaternions) and the root translation as pose-bone curves;
:func:`read_channels` reads such an action back into joint-space
``Channels``.  The importer, the AMC exporter and "Resample & Interpolate"
all go through these two.

Keys: one per sample, written with ``keyframe_points.add`` + ``foreach_set``
(``co`` and ``interpolation``) + ``fcurve.update()``, never per-frame
``keyframe_insert``.  Interpolation is LINEAR: a dense capture at its own rate
needs none, and linear keeps every in-between (sub-frames, time stretch)
inside the captured samples, where Bézier handles would overshoot.  Curves are
grouped per bone; rotation curves only for bones with rotation dofs, location
curves only for the root.
"""

from __future__ import annotations

import bpy
import numpy as np

from ... import compat
from ...interp import rotations
from ...interp.channels import Channels, euler_to_quats
from .armature import ROOT, joint_frames, skeleton_from_armature
from .joint_space import continuous_euler, euler_quats

_INTERPOLATION = {
    item.identifier: item.value for item in bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items
}
_EULER = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}


class BoneMismatchError(ValueError):
    """A motion whose bones are not the armature's (the message names them)."""


def _path(bone: str, prop: str) -> str:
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
    for b in (b for b in keyed if modes[b] in _EULER):
        if quaternions is None and maps[b] is not None and modes[b] == maps[b].order:
            euler[b] = maps[b].to_bone(np.radians(channels.euler[:, idx[b]]))  # the ASF angles themselves
        else:
            decompose.append(b)
    if decompose:
        e = continuous_euler(bone_q[:, decompose], [modes[b] for b in decompose])
        euler.update({b: e[:, i] for i, b in enumerate(decompose)})

    interp = np.full(n_frames, _INTERPOLATION[interpolation], dtype=np.int32)
    co = np.empty(2 * n_frames, dtype=np.float32)
    co[0::2] = times
    bag = compat.channelbag(action)

    def key(data_path, index, group, values):
        old = bag.fcurves.find(data_path, index=index)
        if old is not None:
            bag.fcurves.remove(old)
        fc = compat.new_fcurve(action, data_path, index, group)
        points = fc.keyframe_points
        points.add(n_frames)
        co[1::2] = values
        points.foreach_set("co", co)
        points.foreach_set("interpolation", interp)
        fc.update()

    skeleton_root_dofs = [d.lower() for d in obj.data["asf_root_order"].split()]
    if any(d in skeleton_root_dofs for d in ("tx", "ty", "tz")):
        loc = frames_of.root_location(channels.translation)
        for i in range(3):
            key(_path(ROOT, "location"), i, ROOT, loc[:, i])
    for done, b in enumerate(keyed):
        name = names[b]
        if b in euler:
            for i in range(3):
                key(_path(name, "rotation_euler"), i, name, euler[b][:, i])
        else:
            for i in range(4):
                key(_path(name, "rotation_quaternion"), i, name, bone_q[:, b, i])
        if progress is not None:
            progress((done + 1) / len(keyed))
    if assign:
        compat.assign_action(obj, action)
    return action


def action_key_times(action) -> np.ndarray:
    """The sorted frames at which any F-curve of ``action`` has a key."""
    times = [_keys(fc)[0] for fc in compat.fcurves(action)]
    return np.unique(np.concatenate(times)) if times else np.zeros(0)


def _keys(fc) -> tuple[np.ndarray, np.ndarray]:
    points = fc.keyframe_points
    co = np.empty(2 * len(points), dtype=np.float32)
    points.foreach_get("co", co)
    return co[0::2].astype(np.float64), co[1::2].astype(np.float64)


def _sample(fc, times) -> np.ndarray:
    """Values of ``fc`` at ``times``: its keys when they are exactly there, else evaluated."""
    t, v = _keys(fc)
    if len(t) == len(times) and np.array_equal(t, times.astype(np.float32).astype(np.float64)):
        return v
    return np.array([fc.evaluate(float(f)) for f in times])


def read_channels(obj, action=None, *, frames=None) -> Channels:
    """``action`` (default: ``obj``'s active action) as ASF joint-space ``Channels``.

    Sampled at ``frames`` (default: every key of the action).  Euler angles
    come out continuous frame to frame (nearest the previous frame, the first
    frame nearest 0), restricted to each bone's dofs.
    """
    if action is None:
        action = obj.animation_data.action if obj.animation_data else None
    if action is None:
        raise ValueError(f"{obj.name} has no action")
    skeleton = skeleton_from_armature(obj)
    frames_of = joint_frames(obj, skeleton)
    names = frames_of.names
    times = action_key_times(action) if frames is None else np.asarray(frames, dtype=np.float64)
    n_frames = len(times)
    curves = {(fc.data_path, fc.array_index): fc for fc in compat.fcurves(action)}

    def channel(path, index, default):
        fc = curves.get((path, index))
        return np.full(n_frames, default) if fc is None else _sample(fc, times)

    maps = frames_of.euler_maps()
    bone_q = np.zeros((n_frames, len(names), 4))
    bone_q[..., 0] = 1.0
    direct = {}
    for b, name in enumerate(names):
        qpath, epath = _path(name, "rotation_quaternion"), _path(name, "rotation_euler")
        if any((qpath, i) in curves for i in range(4)):
            bone_q[:, b] = np.stack([channel(qpath, i, 1.0 if i == 0 else 0.0) for i in range(4)], -1)
        elif any((epath, i) in curves for i in range(3)):
            mode = obj.pose.bones[name].rotation_mode
            order = mode if mode in _EULER else frames_of.orders[b]
            e = np.stack([channel(epath, i, 0.0) for i in range(3)], -1)
            if maps[b] is not None and maps[b].order == order:
                direct[b] = maps[b].to_joint(e) * frames_of.dof_mask[b]  # no decomposition: exact
            bone_q[:, b] = euler_quats(e[:, None], [order])[:, 0]
    bone_q = rotations.quat_normalize(bone_q)
    joint = frames_of.to_joint(bone_q)
    euler = continuous_euler(joint, frames_of.orders, frames_of.dof_mask)
    for b, e in direct.items():
        euler[:, b] = e
    euler = np.degrees(euler)
    loc = np.stack([channel(_path(ROOT, "location"), i, 0.0) for i in range(3)], -1)
    translation = frames_of.root_translation(loc)
    return Channels(list(names), euler, frames_of.dof_mask.copy(), list(frames_of.orders), translation)
