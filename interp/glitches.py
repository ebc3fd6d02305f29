"""Glitch finder: the frames of a capture that look broken, per bone, as gaps to refill.

Three kinds, each measured against the clip itself:

* ``pop``: a bone's angular acceleration (the second difference of its
  rotations, in the tangent space) or angular speed is an outlier against
  the bone's own distribution: robust z-score (median and median absolute
  deviation) above a threshold *and* above an absolute floor (a still bone
  has a tiny MAD).  Spikes close together make one candidate (a pop of
  ``n`` frames raises spikes on its first and last frames and their
  neighbours); it is a pop when its frames lie off the path the frames
  around them predict (a fast but real move stays on it: a foot strike);
* ``flip``: the Euler angles jump by more than :data:`FLIP_DEG` between two
  frames while the rotation barely moves (a change of branch or of whole
  turns), and jump back within :data:`FLIP_MAX` frames: the frames between
  are on the wrong representation (Euler curves through them spin);
* ``frozen``: a bone's rotation is exactly still for :data:`FROZEN_MIN`
  frames or more while its neighbours (:func:`neighbours`) move, and then
  catches up with a step well above its speed before (a bone that merely
  stopped starts again smoothly) or was moving before and stays held
  :data:`FROZEN_LONG` frames or more (its capture back near the held pose);
  a bone held at a value its dof reaches elsewhere as its extreme is at a
  joint limit (frozen only if it leaves it far faster than it ever moves
  otherwise), and bones still most of the time (held on purpose) are never
  frozen.

:func:`find` returns them as :class:`interp.gaps.Gap` with a score (larger:
surer) and the kind, overlapping gaps of a bone merged.
"""

from __future__ import annotations

import numpy as np

from . import rotations as rot
from .channels import Channels
from .gaps import Gap, runs

#: Robust z-score (|x − median| / (1.4826 · MAD)) above which an acceleration or speed is a spike.
Z_THRESHOLD = 12.0
#: And the absolute floors (degrees per frame², per frame) a spike must exceed too.
ACC_FLOOR_DEG = 6.0
SPEED_FLOOR_DEG = 12.0
#: Spikes of one bone at most this many frames apart are one candidate; a candidate is a pop when its
#: frames are more than this far (degrees) from their prediction from the frames around it.
MERGE = 6
RESIDUAL_DEG = 10.0
#: Euler jump (degrees, largest angle) with a rotation step below :data:`FLIP_STEP_DEG`: a flip.
FLIP_DEG = 90.0
FLIP_STEP_DEG = 30.0
#: A flip and its return at most this many frames apart make a gap.
FLIP_MAX = 60
#: Still frames (rotation step below :data:`STILL_DEG`) that make a frozen bone, and the neighbours'
#: median speed (degrees per frame) over them that says they move.
FROZEN_MIN = 4
STILL_DEG = 1e-4
MOVING_DEG = 0.05
#: A frozen run ends with a catch-up step at least this many times the bone's speed before the run, and
#: at least STEP_DEG degrees.
CATCH_UP = 1.5
STEP_DEG = 0.5
#: Still frames that make a frozen bone without a catch-up step (a bone that was moving just before).
FROZEN_LONG = 12
#: How close (degrees) to a dof's extreme a held value is at that joint limit.
LIMIT_DEG = 1e-6
#: A step leaving a joint limit ends a freeze if it is this many times the bone's fastest step elsewhere.
LIMIT_FAST = 1.3


def neighbours(skeleton, names, hops: int = 2) -> list[list[int]]:
    """The bones at most ``hops`` steps away in the skeleton's hierarchy (parent, children, siblings,
    grandparent…) of every bone ``(B,)``, as indices in ``names``."""
    index = {n: b for b, n in enumerate(names)}
    adjacent: list[set[int]] = [set() for _ in names]
    for b, name in enumerate(names):
        if name == "root" or name not in skeleton.bones:
            continue
        p = index.get(skeleton.bones[name].parent)
        if p is not None:
            adjacent[b].add(p)
            adjacent[p].add(b)
    out = []
    for b in range(len(names)):
        seen, edge = {b}, {b}
        for _ in range(hops):
            edge = set().union(*(adjacent[c] for c in edge)) - seen
            seen |= edge
        out.append(sorted(seen - {b}))
    return out


def angular_velocity(quats) -> np.ndarray:
    """Rotation vectors ``(F-1, B, 3)`` (radians per frame) from each frame to the next (local frame)."""
    q = np.asarray(quats)
    step = rot.quat_multiply(rot.quat_conjugate(q[:-1]), q[1:])
    step = rot.quat_align(step, np.array([1.0, 0.0, 0.0, 0.0]))
    return 2.0 * rot.quat_log(step)


def robust_z(x, axis: int = 0) -> np.ndarray:
    """``(x − median) / (1.4826 · MAD)`` along ``axis`` (a MAD of 0 counts as the smallest positive one)."""
    med = np.median(x, axis=axis, keepdims=True)
    mad = 1.4826 * np.median(np.abs(x - med), axis=axis, keepdims=True)
    return (x - med) / np.maximum(mad, 1e-12)


def _merge(gaps: list[Gap]) -> list[Gap]:
    """Overlapping or touching gaps of a bone as one (the largest score, the kinds joined)."""
    out: list[Gap] = []
    for g in sorted(gaps, key=lambda g: (g.bone, g.first, g.last)):
        if out and out[-1].bone == g.bone and g.first <= out[-1].last + 1:
            h = out[-1]
            kinds = h.kind if g.kind in h.kind.split("+") else f"{h.kind}+{g.kind}"
            out[-1] = Gap(h.bone, h.first, max(h.last, g.last), max(h.score, g.score), kinds)
        else:
            out.append(g)
    return sorted(out, key=lambda g: (g.first, g.bone))


def _predicted(q, a: int, z: int) -> np.ndarray:
    """The rotations ``(z - a + 1, 4)`` of frames ``a..z`` predicted from the two frames on each side (a cubic
    Hermite on the sign-continuous quaternion components, renormalised); one side only: held."""
    F = len(q)
    n = z - a + 1
    if a < 2 or z > F - 3:
        hold = q[a - 1] if a >= 1 else q[min(z + 1, F - 1)]
        return np.broadcast_to(hold, (n, 4))
    p0, p1 = q[a - 1], rot.quat_align(q[z + 1], q[a - 1])
    m0, m1 = (q[a - 1] - rot.quat_align(q[a - 2], q[a - 1])), (rot.quat_align(q[z + 2], p1) - p1)
    span = n + 1
    t = (np.arange(1, n + 1) / span)[:, None]
    h = (2 * t**3 - 3 * t**2 + 1) * p0 + (t**3 - 2 * t**2 + t) * m0 * span
    h += (-2 * t**3 + 3 * t**2) * p1 + (t**3 - t**2) * m1 * span
    return rot.quat_normalize(h)


def _pops(
    names, quats, omega, rotating, z_threshold, acc_floor, speed_floor, merge, residual_deg
) -> list[Gap]:
    speed = np.linalg.norm(omega, axis=-1)  # (F-1, B): frame f → f + 1
    acc = np.linalg.norm(np.diff(omega, axis=0), axis=-1)  # (F-2, B): at frame f + 1
    z_acc, z_speed = robust_z(acc), robust_z(speed)
    spike_acc = (z_acc > z_threshold) & (acc > np.radians(acc_floor))
    spike_speed = (z_speed > z_threshold) & (speed > np.radians(speed_floor))
    F = len(omega) + 1
    spikes = np.zeros((F, omega.shape[1]), dtype=bool)
    spikes[1:-1] |= spike_acc
    for shift in (0, 1):  # a fast step marks both its frames
        spikes[shift : F - 1 + shift] |= spike_speed
    spikes[:, ~rotating] = False
    out = []
    for b in np.flatnonzero(spikes.any(axis=0)):
        frames = np.flatnonzero(spikes[:, b])
        cuts = np.flatnonzero(np.diff(frames) > merge) + 1
        for part in np.split(frames, cuts):  # a candidate: a pop leaves the path and comes back to it
            a, z = int(part[0]), int(part[-1])
            off = np.degrees(rot.quat_angle(quats[a : z + 1, b], _predicted(quats[:, b], a, z)))
            if off.max() <= residual_deg:
                continue
            wrong = np.flatnonzero(off > 0.5 * residual_deg)
            out.append(Gap(names[b], a + int(wrong[0]), a + int(wrong[-1]), float(off.max()), "pop"))
    return out


def _flips(channels: Channels, omega, flip_deg, step_deg, flip_max) -> list[Gap]:
    jump = np.abs(np.diff(channels.euler, axis=0)).max(axis=-1)  # (F-1, B) degrees
    step = np.degrees(np.linalg.norm(omega, axis=-1))
    flip = (jump > flip_deg) & (step < step_deg)
    out = []
    for b in np.flatnonzero(flip.sum(axis=0) >= 2):
        at = np.flatnonzero(flip[:, b]) + 1  # the first frame after each jump
        i = 0
        while i + 1 < len(at):
            if at[i + 1] - at[i] <= flip_max:
                score = float(jump[at[i] - 1, b])
                out.append(Gap(channels.names[b], int(at[i]), int(at[i + 1] - 1), score, "flip"))
                i += 2
            else:
                i += 1
    return out


def _at_limit(channels: Channels, b: int, f: int, last: int) -> bool:
    """Whether bone ``b`` is held on frames ``f..last`` at a value one of its dofs reaches elsewhere in the
    clip as its extreme (a joint limit the capture clamps to, not a freeze)."""
    dofs = channels.dof_mask[b]
    e = channels.euler[:, b][:, dofs]
    outside = np.r_[e[:f], e[last + 1 :]]
    if not len(outside):
        return False
    held = e[f]
    near = np.abs(held - outside.min(axis=0)) < LIMIT_DEG, np.abs(outside.max(axis=0) - held) < LIMIT_DEG
    return bool(np.any(near[0] | near[1]))


def _frozen(channels: Channels, omega, rotating, near, frozen_min, still_deg, moving_deg) -> list[Gap]:
    names = channels.names
    speed = np.degrees(np.linalg.norm(omega, axis=-1))  # (F-1, B)
    still = speed < still_deg
    out = []
    moves = np.median(speed, axis=0) > moving_deg  # bones held still on purpose are not frozen
    for b in np.flatnonzero(rotating & moves & (still.sum(axis=0) >= frozen_min - 1)):
        if not near[b]:
            continue
        for f, last in zip(*runs(still[:, b]), strict=True):
            n = last - f + 1  # still steps f → last + 1: frames f + 1 .. last + 1 repeat frame f
            if n + 1 < frozen_min or last + 1 >= len(speed):
                continue
            moving = np.median(speed[f : last + 1][:, near[b]], axis=0).max()
            # A held bone catches up when the capture comes back: a step far above its speed before
            # (a bone that stopped, at a joint limit or at rest, starts again smoothly).
            before = np.median(speed[max(f - 5, 0) : f, b]) if f else 0.0
            jump = speed[last + 1, b]
            # held at a joint limit (a knee straight): frozen only if it leaves it with a leap
            if _at_limit(channels, b, f, last + 1):
                elsewhere = np.r_[speed[: max(f - 1, 0), b], speed[last + 3 :, b]]
                if not len(elsewhere) or jump <= LIMIT_FAST * elsewhere.max():
                    continue
            # or held longer than the bone ever holds still elsewhere while it moved before (its capture
            # back near the held pose, so no step shows)
            held_long = n + 1 >= FROZEN_LONG and before > moving_deg
            if moving > moving_deg and (held_long or jump > max(CATCH_UP * before, STEP_DEG)):
                out.append(Gap(names[b], int(f + 1), int(last + 1), float(jump), "frozen"))
    return out


def find(
    channels: Channels,
    *,
    near=None,
    z_threshold: float = Z_THRESHOLD,
    acc_floor_deg: float = ACC_FLOOR_DEG,
    speed_floor_deg: float = SPEED_FLOOR_DEG,
    merge: int = MERGE,
    residual_deg: float = RESIDUAL_DEG,
    flip_deg: float = FLIP_DEG,
    flip_step_deg: float = FLIP_STEP_DEG,
    flip_max: int = FLIP_MAX,
    frozen_min: int = FROZEN_MIN,
    still_deg: float = STILL_DEG,
    moving_deg: float = MOVING_DEG,
) -> list[Gap]:
    """The suspicious frames of ``channels`` as gaps (``kind`` pop, flip or frozen; ``score`` larger: surer).

    ``near``: the neighbours of every bone (:func:`neighbours`), for frozen bones; default every other
    bone.  Bones without rotation dofs are never reported.
    """
    names = channels.names
    F, B = channels.n_frames, channels.n_bones
    if F < 4:
        return []
    rotating = channels.dof_mask.any(axis=1)
    quats = channels.quaternions()
    omega = angular_velocity(quats)
    if near is None:
        near = [[c for c in range(B) if c != b and rotating[c]] for b in range(B)]
    near = [[c for c in n if rotating[c]] for n in near]
    gaps = _pops(
        names, quats, omega, rotating, z_threshold, acc_floor_deg, speed_floor_deg, merge, residual_deg
    )
    gaps += _flips(channels, omega, flip_deg, flip_step_deg, flip_max)
    gaps += _frozen(channels, omega, rotating, near, frozen_min, still_deg, moving_deg)
    return _merge(gaps)
