"""Bone-space tracks of any skeleton and their interpolation, pure numpy (no bpy).

A :class:`Track` is one bone's rotation (quaternions, or Euler angles in one
order) and location over the frames of a clip, as a Blender pose bone keys
them (BVH, FBX, hand-made armatures: no ASF joint space).
:func:`interpolate_tracks` rebuilds the dropped frames of a
:class:`~interp.keyframes.KeySchedule` with one method of the registry: its
curve on Euler angles (Euler methods: each bone in its own order, unwrapped)
or on quaternions (quaternion methods, written back in the bone's mode,
Euler angles continuous with the keys by :func:`interp.euler.refill`), and
its root curve on locations.  Kept keys and copied frames are the source
values bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import euler as euler_angles
from . import methods
from . import rotations as rot
from .metrics import geodesic_degrees

EULER_MODES = rot.ORDERS


@dataclass
class Track:
    """One bone's rotation (and location) over the clip frames, in bone space."""

    bone: str
    mode: str  # "QUATERNION" or an Euler order
    rotation: np.ndarray | None  # (F, 4) quaternion or (F, 3) Euler radians
    location: np.ndarray | None = None  # (F, 3)
    paths: set = field(default_factory=set)  # which source curves exist (opaque here: the caller's keys)

    @property
    def quaternions(self) -> np.ndarray:
        if self.mode == "QUATERNION":
            return rot.quat_normalize(self.rotation)
        return rot.euler_to_quat(self.rotation, self.mode)


def curve_of(method_id: str, n_keys: int):
    """The method that runs on ``n_keys`` keys (its fallback below 3 keys) and its rotation curve."""
    method = methods.get_method(method_id).resolved(n_keys)
    return method, method.curve


def refill(values, schedule, curve, space) -> np.ndarray:
    """``values`` ``(F, ...)`` with the dropped frames rebuilt from the keys by ``curve`` in ``space``."""
    out = np.array(values, dtype=np.float64, copy=True)
    frames = np.flatnonzero(schedule.dropped)
    if len(frames):
        out[frames] = curve(schedule.keys, out[schedule.keys], space)(frames)
    return out


def interpolate_tracks(tracks: list[Track], schedule, method_id: str) -> tuple[list[Track], np.ndarray]:
    """Result tracks (keys = source values bit for bit) and the geodesic errors ``(D, B)`` (degrees)."""
    method = methods.get_method(method_id).resolved(schedule.n_keys)
    keys, dropped = schedule.keys, schedule.dropped
    euler_method = method.rotation == "euler"
    rotating = [t for t in tracks if t.rotation is not None]
    out = []
    src_q = np.stack([t.quaternions for t in rotating], axis=1) if rotating else None
    if euler_method:
        euler = []
        for t in rotating:
            if t.mode == "QUATERNION":  # no order of its own: Blender's default XYZ, made continuous
                euler.append(euler_angles.continuous(t.quaternions[:, None], ["XYZ"])[:, 0])
            else:
                euler.append(np.unwrap(t.rotation, axis=0))
        res_e = refill(np.stack(euler, axis=1), schedule, method.curve, methods.EUCLID) if euler else None
    else:
        res_q = refill(src_q, schedule, method.curve, methods.SPHERE) if rotating else None
    res_qs = []
    for i, t in enumerate(rotating):
        if euler_method:
            e = res_e[:, i]
            q = rot.euler_to_quat(e, "XYZ" if t.mode == "QUATERNION" else t.mode)
            if t.mode == "QUATERNION":
                value = rot.quat_align(q, t.rotation)
            else:  # back to the source's own turns: shift each segment by its start key's unwrap
                offset = (t.rotation - np.unwrap(t.rotation, axis=0))[keys][schedule.segment]
                value = e + offset
        else:
            q = res_q[:, i]
            if t.mode == "QUATERNION":
                value = rot.quat_align(q, t.rotation)  # the source's sign convention, frame by frame
            else:  # Euler angles continuous with the source's own angles at the keys
                value = t.rotation.copy()
                value[dropped] = euler_angles.refill(
                    q[dropped, None],
                    schedule,
                    t.rotation[keys, None],
                    [t.mode],
                    capture=t.rotation[dropped, None],
                )[:, 0]
        res_qs.append(q)
        value[~dropped] = t.rotation[~dropped]  # keys (and copied frames): the source values
        out.append(Track(t.bone, t.mode, value, paths=t.paths))
    located = [t for t in tracks if t.location is not None]
    if located:
        loc = refill(
            np.stack([t.location for t in located], axis=1), schedule, method.root_curve, methods.EUCLID
        )
        by_name = {t.bone: t for t in out}
        for i, t in enumerate(located):
            value = loc[:, i]
            value[~dropped] = t.location[~dropped]
            if t.bone in by_name:
                by_name[t.bone].location = value
            else:
                out.append(Track(t.bone, t.mode, None, value, paths=t.paths))
    geo = np.zeros((int(dropped.sum()), 0))
    if rotating:
        geo = geodesic_degrees(src_q[dropped], np.stack(res_qs, axis=1)[dropped])
    return out, geo
