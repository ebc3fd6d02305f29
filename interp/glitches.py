"""Glitch finder: the frames of a capture that look broken, per bone, as gaps to refill.

Four kinds, each measured against the clip itself:

* ``pop``: a bone's angular acceleration (the second difference of its
  rotations, in the tangent space) or angular speed is an outlier against
  the bone's own distribution: robust z-score (median and median absolute
  deviation) above a threshold *and* above an absolute floor (a still bone
  has a tiny MAD).  Spikes close together make one candidate (a pop of
  ``n`` frames raises spikes on its first and last frames and their
  neighbours); it is a pop when its frames lie off the path the frames
  around them predict (a fast but real move stays on it: a foot strike)
  and, given the skeleton, the pose below the bone leaves its path with it
  (:func:`_passed_down`: a spike a descendant cancels is a rotation the
  solver moved from one joint to another, as the upper arm's twist at a
  straightened elbow);
* ``flip``: the Euler angles jump by more than :data:`FLIP_DEG` between two
  frames while the rotation barely moves (a change of branch or of whole
  turns), and jump back within :data:`FLIP_MAX` frames: the frames between
  are on the wrong representation (Euler curves through them spin);
* ``frozen``: a bone's rotation is exactly still for :data:`FROZEN_MIN`
  frames or more while its neighbours (:func:`neighbours`) move, and then
  catches up with a step well above its speed before (a bone that merely
  stopped starts again smoothly) or was moving before and stays held
  :data:`FROZEN_LONG` frames or more (its capture back near the held pose);
  a bone held at a value its dof reaches elsewhere as its extreme, or that
  its dofs all pass nowhere else, is at a joint limit (frozen only if it
  leaves it far faster than it ever moves otherwise), and bones still most
  of the time (held on purpose) are never frozen.  A run from the clip's
  first frame takes that frame in: nothing before it shows the held value
  is a capture;
* ``dropout``: frames (one or more) where a bone's dofs are all 0 (within
  :data:`ZERO_DEG`: the file's exact 0, read back from Blender's curves
  too), its rest pose as the capture writes a bone whose markers it lost,
  while the frames next to them are off it by more than :data:`REST_DEG`;
  a bone at 0 all through the clip is never one, nor one at 0 where 0 is
  its joint limit (a knee held straight, :func:`_is_limit`) unless it snaps
  there and back with spikes of its speed (the pops' test).  Searched on
  the whole clip, however long (a run, its two neighbours, the bone's own
  values).

:func:`find` returns them as :class:`interp.gaps.Gap` with a score (larger:
surer) and the kind, overlapping or touching gaps of a bone merged (kinds
joined with ``+`` in the order above; a freeze on a dropout's frames is
that dropout, so ``frozen`` is left out of a gap that is a ``dropout``).
"""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np

from . import rotations as rot
from .channels import Channels
from .gaps import Gap, runs
from .kinematics import world_pose

#: Robust z-score (|x − median| / (1.4826 · MAD)) above which an acceleration or speed is a spike.
Z_THRESHOLD = 12.0
#: And the absolute floors (degrees per frame², per frame) a spike must exceed too.
ACC_FLOOR_DEG = 6.0
SPEED_FLOOR_DEG = 12.0
#: Spikes of one bone at most this many frames apart are one candidate; a candidate is a pop when its
#: frames are more than this far (degrees) from their prediction from the frames around it.
MERGE = 6
RESIDUAL_DEG = 10.0
#: A descendant off its path by less than this fraction of a spike turns a part of it back
#: (:func:`_passed_down`).
PASSED = 0.75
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
#: A dof within this of 0 (degrees) is at its rest pose: the file's 0, through Blender's curves and the
#: bones' rest frames off it by rounding only (1e-14), far below an AMC's last digit (1e-6).
ZERO_DEG = 1e-9
#: A dropout's bone is off its rest pose by more than this (degrees, on one of its dofs) on the frames
#: next to the run (it is written back to rest, not eased into it).
REST_DEG = 0.5
#: Kinds, in the order a merged gap names them.
KINDS = ("pop", "flip", "frozen", "dropout")
#: Clips longer than :data:`WINDOW` frames are searched window by window, the windows overlapping by
#: :data:`OVERLAP` frames (a quarter of a shorter window; each keeps the gaps that start in its half of
#: the overlaps): the statistics are a window's (over a minute at 120 fps, plenty for a median), and
#: memory and time grow linearly with the clip's length.
WINDOW = 8192
OVERLAP = 512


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


def _kinds(*labels: str) -> str:
    """The kinds of ``labels`` (each ``"a+b"``) as one label, in :data:`KINDS` order; ``frozen`` left out
    beside ``dropout`` (a dropout's frames are exactly still: that freeze is the dropout)."""
    kinds = {k for label in labels for k in label.split("+")}
    if "dropout" in kinds:
        kinds.discard("frozen")
    return "+".join(k for k in KINDS if k in kinds)


def _merge(gaps: list[Gap]) -> list[Gap]:
    """Overlapping or touching gaps of a bone as one (the largest score, the kinds joined: :func:`_kinds`)."""
    out: list[Gap] = []
    for g in sorted(gaps, key=lambda g: (g.bone, g.first, g.last)):
        if out and out[-1].bone == g.bone and g.first <= out[-1].last + 1:
            h = out[-1]
            out[-1] = Gap(h.bone, h.first, max(h.last, g.last), max(h.score, g.score), _kinds(h.kind, g.kind))
        else:
            out.append(replace(g, kind=_kinds(g.kind)))
    return sorted(out, key=lambda g: (g.first, g.bone))


def _hermite(x, a: int, z: int) -> np.ndarray:
    """Frames ``a..z`` of ``x`` ``(F, ...)`` predicted from the two frames on each side (a cubic Hermite,
    the tangents their differences); ``2 <= a``, ``z <= F - 3``."""
    n = z - a + 1
    p0, p1, m0, m1 = x[a - 1], x[z + 1], x[a - 1] - x[a - 2], x[z + 2] - x[z + 1]
    span = n + 1
    t = (np.arange(1, n + 1) / span).reshape((n,) + (1,) * (x.ndim - 1))
    h = (2 * t**3 - 3 * t**2 + 1) * p0 + (t**3 - 2 * t**2 + t) * m0 * span
    return h + (-2 * t**3 + 3 * t**2) * p1 + (t**3 - t**2) * m1 * span


def _predicted(q, a: int, z: int) -> np.ndarray:
    """The rotations ``(z - a + 1, 4)`` of frames ``a..z`` predicted from the two frames on each side (a cubic
    Hermite on the sign-continuous quaternion components, renormalised); one side only: held."""
    F = len(q)
    n = z - a + 1
    if a < 2 or z > F - 3:
        hold = q[a - 1] if a >= 1 else q[min(z + 1, F - 1)]
        return np.broadcast_to(hold, (n, 4))
    after = rot.quat_align(q[z + 1], q[a - 1])
    around = np.stack([rot.quat_align(q[a - 2], q[a - 1]), q[a - 1], after, rot.quat_align(q[z + 2], after)])
    x = np.empty((z + 3 - (a - 2), 4))
    x[[0, 1, -2, -1]] = around
    return rot.quat_normalize(_hermite(x, 2, n + 1))


def _points_off_path(arm, a: int, z: int) -> float:
    """The largest angle (degrees) at which points ``arm`` ``(F, P, 3)`` (seen from a joint) on frames
    ``a..z`` lie off their prediction from the frames around them (:func:`_hermite`), as seen from that
    joint; near the clip's ends, with one side to predict from: infinite (no path to stay on)."""
    if a < 2 or z > len(arm) - 3:
        return np.inf
    off = np.linalg.norm(arm[a : z + 1] - _hermite(arm, a, z), axis=-1)
    reach = np.linalg.norm(arm[a : z + 1], axis=-1)
    return float(np.degrees(np.max(off / np.maximum(reach, 1e-9))))


def _descendants(parent) -> list[list[int]]:
    """The bones below every bone (children, grandchildren…) from each bone's ``parent`` index (None at
    the top)."""
    out: list[list[int]] = [[] for _ in parent]
    for d in range(len(parent)):
        p = parent[d]
        while p is not None:
            out[p].append(d)
            p = parent[p]
    return out


def _off_path(q, a: int, z: int) -> np.ndarray:
    """Degrees ``(z - a + 1,)`` between the rotations ``q`` ``(F, 4)`` of frames ``a..z`` and their
    prediction from the frames around them (:func:`_predicted`)."""
    return np.degrees(rot.quat_angle(q[a : z + 1], _predicted(q, a, z)))


class _Below:
    """The hierarchy of a clip's bones and its pose (:func:`kinematics.world_pose`, computed when first
    asked for): what a pop candidate is judged by in :func:`_passed_down`."""

    def __init__(self, skeleton, channels: Channels, quats):
        names = channels.names
        index = {n: b for b, n in enumerate(names)}
        self.skeleton, self.channels, self.quats = skeleton, channels, quats
        self.parent = [index.get(skeleton.bones[n].parent) if n in skeleton.bones else None for n in names]
        self.children = [[c for c, p in enumerate(self.parent) if p == b] for b in range(len(names))]
        self.descendants = _descendants(self.parent)

    @functools.cached_property
    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions ``(F, B, 3)`` and world rotations ``(F, B, 4)``."""
        return world_pose(self.skeleton, self.channels, rotations_q=self.quats)


def _passed_down(below, b: int, a: int, z: int, spike_deg: float, residual_deg: float) -> bool:
    """Whether the spike of bone ``b`` (``spike_deg`` off its path on frames ``a..z``) carries to the pose
    below it.

    A pop turns the bone and all it carries as one: each descendant's rotation relative to the bone's
    parent leaves its path by the pop, and the joints it carries (its end, its children's ends) leave
    theirs as seen from the bone's start.  Two spikes that are no pop:

    * one descendant stays on its path (within ``residual_deg``, the bone's own test): the spike was
      cancelled below it, the capture's solver trading a rotation between two joints;
    * the joints it carries stay on their path (within half ``residual_deg``) and a descendant turns
      back a part of the spike (off its path by less than :data:`PASSED` of it): a twist about the
      straightened limb, which the elbow's and wrist's markers do not see, spun by the solver and
      partly returned at the wrist (the upper arm as a punch locks the elbow).

    A pop about the bone's own axis on a straight limb moves no joint either, but every descendant
    turns with it whole.  Bones with nothing below are judged by their own path alone.
    """
    if not below.descendants[b]:
        return True
    lo, hi = max(a - 2, 0), min(z + 3, len(below.quats))
    pos, world = below.pose[0][lo:hi], below.pose[1][lo:hi]
    w, p = world[:, below.descendants[b]], below.parent[b]  # (n, D, 4)
    if p is not None:
        w = rot.quat_multiply(rot.quat_conjugate(world[:, p])[:, None], w)
    w = rot.quat_continuous(w, axis=0)
    off = min(_off_path(w[:, d], a - lo, z - lo).max() for d in range(w.shape[1]))
    if off <= residual_deg:
        return False
    if off >= PASSED * spike_deg:
        return True
    # the joints at the ends of the bone and of its children, seen from the bone's start in its parent's
    # frame (the root: from its position, in the world's)
    carried = below.children[b] if p is None else [b, *below.children[b]]
    arm = pos[:, carried] - pos[:, b if p is None else p][:, None]
    if p is not None:
        arm = np.einsum("fji,fpj->fpi", rot.quat_to_matrix(world[:, p]), arm)  # Rᵀ · arm
    return _points_off_path(arm, a - lo, z - lo) > 0.5 * residual_deg


def _pops(
    names, quats, omega, rotating, z_threshold, acc_floor, speed_floor, merge, residual_deg, below=None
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
            off = _off_path(quats[:, b], a, z)
            if off.max() <= residual_deg:
                continue
            if below is not None and not _passed_down(below, b, a, z, float(off.max()), residual_deg):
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
    """Whether bone ``b`` is held on frames ``f..last`` at a joint limit the capture clamps to, not a
    freeze: at a value one of its dofs reaches elsewhere in the clip as its extreme, or at or beyond the
    extremes of every one of its dofs elsewhere (a knee held straight, and straight nowhere else; a limit
    stops one dof, so a bone whose other dofs are held too must be at each one's limit)."""
    dofs = channels.dof_mask[b]
    e = channels.euler[:, b][:, dofs]
    return _is_limit(e[f], np.r_[e[:f], e[last + 1 :]])


def _is_limit(held, outside) -> bool:
    """Whether dof values ``held`` ``(D,)`` are a joint limit of the values ``outside`` ``(n, D)``: one of
    them the extreme of its dof, or all at or beyond theirs (:func:`_at_limit`)."""
    if not len(outside):
        return False
    low, high = held - outside.min(axis=0), outside.max(axis=0) - held
    reached = (np.abs(low) < LIMIT_DEG) | (np.abs(high) < LIMIT_DEG)
    beyond = (low < LIMIT_DEG) | (high < LIMIT_DEG)
    return bool(reached.any() or beyond.all())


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
                # held from the clip's first frame: that frame is the held value, no capture shows it good
                out.append(Gap(names[b], int(f + 1) if f else 0, int(last + 1), float(jump), "frozen"))
    return out


def _dropouts(channels: Channels, z_threshold: float, speed_floor: float) -> list[Gap]:
    """The runs of frames where a bone's dofs are all 0 (:data:`ZERO_DEG`) while the frames next to them
    (those the clip has, one at least) are more than :data:`REST_DEG` off 0.  Where 0 is the bone's
    joint limit (:func:`_is_limit` of its values off 0), only if it snaps there and back: each step to
    and from the run the clip has (the largest change of one of its dofs) a spike of its speed, robust
    z-score above ``z_threshold`` and above ``speed_floor`` (the pops' test; a bone that eases to its
    limit and leaves it at a leap is held there, a freeze).  Score: 180 (a pop's, an angle off its path,
    is at most that) plus the largest dof's value next to the run (the step to the rest pose)."""
    F, names, dofs = channels.n_frames, channels.names, channels.dof_mask
    rotating = dofs.any(axis=1)
    rest = np.empty((F + 2, channels.n_bones), dtype=np.int8)  # padded with a frame not at rest each side
    rest[[0, -1]] = 0
    for a in range(0, F, WINDOW):  # a block's comparison at a time
        e = channels.euler[a : a + WINDOW]
        rest[a + 1 : a + 1 + len(e)] = np.all((np.abs(e) <= ZERO_DEG) | ~dofs, axis=-1) & rotating
    edge = np.diff(rest, axis=0).T  # (B, F + 1): +1 where a run starts, -1 a frame after it ends
    del rest
    bone, first = np.nonzero(edge == 1)  # by bone, then frame: each start with its end
    end = np.nonzero(edge == -1)[1]
    del edge

    def off_rest(frames):  # the largest dof's distance from 0 on those frames of each run's bone
        return np.max(np.abs(channels.euler[frames, bone]) * dofs[bone], axis=-1, initial=0.0)

    before = np.where(first > 0, off_rest(np.maximum(first - 1, 0)), np.inf)
    after = np.where(end < F, off_rest(np.minimum(end, F - 1)), np.inf)
    keep = ((first > 0) | (end < F)) & (before > REST_DEG) & (after > REST_DEG)
    step = np.maximum(np.where(first > 0, before, 0.0), np.where(end < F, after, 0.0))
    bone, first, last, step = bone[keep], first[keep], end[keep] - 1, step[keep]
    snapped = np.ones(len(bone), dtype=bool)
    for b in np.unique(bone):  # a bone at 0 at its joint limit: only the runs it snaps to and from
        e = channels.euler[:, b][:, dofs[b]]
        if not _is_limit(np.zeros(e.shape[1]), e[np.any(np.abs(e) > ZERO_DEG, axis=1)]):
            continue
        speed = np.abs(np.diff(e, axis=0)).max(axis=1)  # (F-1,): frame f → f + 1
        # at f: the step into frame f (none before the first frame, nor after the last: no test there)
        spike = np.r_[True, (robust_z(speed) > z_threshold) & (speed > speed_floor), True]
        at = bone == b
        snapped[at] = spike[first[at]] & spike[last[at] + 1]  # the steps into and out of each run
    found = zip(bone[snapped], first[snapped], last[snapped], step[snapped], strict=True)
    return [Gap(names[b], int(f), int(z), 180.0 + float(s), "dropout") for b, f, z, s in found]


def find(
    channels: Channels,
    *,
    skeleton=None,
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
    window: int = WINDOW,
    kinds=KINDS,
) -> list[Gap]:
    """The suspicious frames of ``channels`` as gaps (``kind`` pop, flip, frozen or dropout, or those of a
    merged gap joined by ``+``; ``score`` larger: surer).

    ``skeleton``: the clip's skeleton (:mod:`io_asf_amc.asf`), for pops judged by the pose below the
    bone (:func:`_passed_down`) and the default ``near``.  ``near``: the neighbours of every bone
    (:func:`neighbours`), for frozen bones; default the skeleton's, else every other bone.  Bones without
    rotation dofs are never reported.  ``window``: the longest stretch searched at once (:data:`WINDOW`;
    dropouts: the whole clip).  ``kinds``: those searched for (of :data:`KINDS`).
    """
    F = channels.n_frames
    unknown = set(kinds) - set(KINDS)
    if unknown:
        raise ValueError(f"unknown glitch kinds {sorted(unknown)}: expected some of {', '.join(KINDS)}")
    gaps = _dropouts(channels, z_threshold, speed_floor_deg) if "dropout" in kinds else []
    if F < 4 or not set(kinds) - {"dropout"}:
        return _merge(gaps)
    if F > window:  # window by window, each searched whole by this function
        options = dict(
            skeleton=skeleton, near=near, z_threshold=z_threshold, acc_floor_deg=acc_floor_deg,
            speed_floor_deg=speed_floor_deg, merge=merge, residual_deg=residual_deg, flip_deg=flip_deg,
            flip_step_deg=flip_step_deg, flip_max=flip_max, frozen_min=frozen_min, still_deg=still_deg,
            moving_deg=moving_deg, window=window, kinds=[k for k in kinds if k != "dropout"],
        )  # fmt: skip
        overlap = min(OVERLAP, window // 4)
        half = overlap // 2
        for a in range(0, F - overlap, window - overlap):
            z = min(a + window, F)
            part = replace(channels, euler=channels.euler[a:z], translation=channels.translation[a:z])
            own = (a + half if a else 0, z - half if z < F else F)  # the frames whose gaps it reports
            gaps += [replace(g, first=g.first + a, last=g.last + a) for g in find(part, **options)
                     if own[0] <= g.first + a < own[1]]  # fmt: skip
        return _merge(gaps)
    names = channels.names
    B = channels.n_bones
    rotating = channels.dof_mask.any(axis=1)
    quats = channels.quaternions()
    omega = angular_velocity(quats)
    if near is None:
        near = neighbours(skeleton, names) if skeleton is not None else [list(range(B)) for _ in range(B)]
        near = [[c for c in n if c != b] for b, n in enumerate(near)]
    near = [[c for c in n if rotating[c]] for n in near]
    below = _Below(skeleton, channels, quats) if skeleton is not None else None
    if "pop" in kinds:
        gaps += _pops(
            names, quats, omega, rotating, z_threshold, acc_floor_deg, speed_floor_deg, merge, residual_deg,
            below,
        )  # fmt: skip
    if "flip" in kinds:
        gaps += _flips(channels, omega, flip_deg, flip_step_deg, flip_max)
    if "frozen" in kinds:
        gaps += _frozen(channels, omega, rotating, near, frozen_min, still_deg, moving_deg)
    return _merge(gaps)
