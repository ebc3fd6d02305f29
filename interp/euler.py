"""Rotations → continuous Euler angles: the one algorithm every reader and writer of angles uses.

A rotation has, in a 3-dof Euler order, two angle triples (the *branches*
``(α, β, γ)`` and :func:`other_branch` ``(α + π, π − β, γ + π)``, in the
order's application order), each up to whole turns of every angle; a bone
with fewer dofs has one decomposition, up to whole turns.  Decomposing a
clip frame by frame (principal angles) gives 360° and 180° jumps that are
not motion, so every output takes, frame after frame, the representation
*nearest the previous frame* (Euclidean length of the raw step): no written
angle takes a turn or a branch change its rotations do not ask for.  Where
continuations are equally short (within :data:`TIE`), and at the first
frame with none before, the one nearest the capture's own angles wins.

* :func:`continuous`: a whole clip (import, export, bone-space Euler
  tracks), from a start value before the first frame;
* :func:`refill`: the dropped frames of an interpolation, each run continued
  from the key before; where the rotations reach the key after on another
  turn or branch than the key's text, the difference is the step into the
  key (whose text is the capture's);
* :func:`smooth`: :func:`continuous`, then captured angles kept on their
  smooth path through gimbal lock (:func:`through_gimbal_lock`), what the
  AMC exporter reads back from float32 quaternions;
* :func:`follow`: a result drawn along a reference (the report's graphs).

Angles are radians in the ``(x, y, z)`` slots, arrays frames first
``(F, N, 3)``.  Every vectorised path here has a plain per-frame loop
(:func:`continuous_loop`, :func:`refill_loop`) that is its test reference: the nearest-previous choice is
a chain, but branch and turn changes are isometries that map the set of
representations of a rotation onto itself, so the move from one frame to
the next does not depend on the representation chosen for the previous
one: the branch is a running parity and the turns a running sum.
"""

from __future__ import annotations

import numpy as np

from . import rotations as rot

_TAU = 2.0 * np.pi
_ALL = slice(None)

#: ``|cos β|`` (middle angle) below which a frame is "near gimbal lock" for :func:`through_gimbal_lock`.
LOCK = 0.05

#: Rotation noise (radians) of the rotations decomposed by :func:`smooth`: float32 F-curve quaternions.
FLOAT32_NOISE = 3e-8


def other_branch(euler, order: str) -> np.ndarray:
    """The other three-angle solution ``(α + π, π − β, γ + π)`` of ``euler`` ``(..., 3)`` in ``order``."""
    i, j, k = rot.axes(order)
    out = np.array(euler, dtype=np.float64)
    out[..., i] += np.pi
    out[..., j] = np.pi - out[..., j]
    out[..., k] += np.pi
    return out


def _wrap(x):
    """Into ``[-π, π]`` by whole turns."""
    return x - _TAU * np.round(x / _TAU)


def _squares(x):
    """``np.sum(x * x, axis=-1)`` of ``(..., 3)``, written out: numpy reduces a short last axis slowly."""
    return x[..., 0] * x[..., 0] + x[..., 1] * x[..., 1] + x[..., 2] * x[..., 2]


def groups(orders, dof_mask) -> dict[tuple[str, tuple[bool, ...]], np.ndarray]:
    """Bone indices per (Euler order, dof mask): the bones one vectorised call can take together."""
    out: dict[tuple[str, tuple[bool, ...]], list[int]] = {}
    for b, order in enumerate(orders):
        out.setdefault((order.upper(), tuple(bool(m) for m in dof_mask[b])), []).append(b)
    return {key: np.asarray(idx) for key, idx in out.items()}


def _mask(n_bones, dof_mask):
    return np.ones((n_bones, 3), dtype=bool) if dof_mask is None else np.asarray(dof_mask, dtype=bool)


def principal(quats, orders, dof_mask=None) -> np.ndarray:
    """Quaternions ``(F, B, 4)`` → principal Euler angles ``(F, B, 3)``, bone ``b`` in ``orders[b]``
    restricted to ``dof_mask[b]`` (absent angles exactly 0)."""
    q = np.asarray(quats, dtype=np.float64)
    mask = _mask(q.shape[1], dof_mask)
    out = np.zeros(q.shape[:-1] + (3,))
    for (order, m), idx in groups(orders, mask).items():
        if any(m):
            out[:, idx] = rot.quat_to_euler(q[:, idx], order, dof_mask=np.asarray(m))
    return out


# --- one step, and the chain it makes ---------------------------------------------------


def nearest(p, near, order: str | None) -> np.ndarray:
    """Of the representations of the principal angles ``p`` ``(..., 3)``, the one nearest ``near``.

    ``order`` for 3-dof bones (both branches); None: whole turns per angle only.
    """
    a = near + _wrap(p - near)
    if order is None:
        return a
    b = other_branch(p, order)
    b = near + _wrap(b - near)
    pick = np.sum((b - near) ** 2, axis=-1) < np.sum((a - near) ** 2, axis=-1)
    return np.where(pick[..., None], b, a)


#: Steps whose lengths (radians, all angles) differ by less than this are equally short: of those
#: continuations the one nearest the capture's angles is written.
TIE = np.radians(0.5)


def _candidates(p, near, order: str | None) -> np.ndarray:
    """``(..., C, 3)``: the representations of ``p`` ``(..., 3)`` that can be (or tie with) the nearest
    ``near``: each branch with, per angle, its two nearest whole turns."""
    branches = [p] if order is None else [p, other_branch(p, order)]
    out = []
    for x in branches:
        one = near + _wrap(x - near)
        two = one - _TAU * np.where(one >= near, 1.0, -1.0)
        for pick in np.ndindex(2, 2, 2):
            out.append(np.stack([(one, two)[c][..., i] for i, c in enumerate(pick)], axis=-1))
    return np.stack(out, axis=-2)


def nearest_tied(p, near, order: str | None, capture) -> np.ndarray:
    """:func:`nearest`, and of the continuations as short within :data:`TIE`, the one nearest
    ``capture`` (raw angles, no whole turns taken off): the step of every loop reference here."""
    c = _candidates(p, near, order)
    length = np.sqrt(_squares(c - near[..., None, :]))
    far = _squares(c - capture[..., None, :])
    far = np.where(length <= length.min(axis=-1, keepdims=True) + TIE, far, np.inf)
    return np.take_along_axis(c, np.argmin(far, axis=-1)[..., None, None], axis=-2)[..., 0, :]


#: A step whose squared length (less whole turns) is below this keeps its branch: the other branch
#: of any frame is at least ``√2·π`` from every representation of the frame (its first and third
#: angles differ by π plus whole turns), so it is nearer the frame before only after a step of
#: ``√2·π / 2`` or more (a squared length of ``π² / 2`` ≈ 4.93).  Below, no comparison is needed.
_SAME_BRANCH = 4.0


def _chain(P, starts, start_values, order: str | None, capture=None) -> np.ndarray:
    """The nearest-previous chain of principal angles ``P`` ``(D, N, 3)``, in runs.

    Runs begin at the frames ``starts`` (increasing, the first 0); the value
    before run ``r`` is ``start_values[r]`` ``(S, N, 3)``.  Vectorised: the
    branch is a running parity of "the other branch is nearer" and the turns
    a running sum of each step's whole turns (see the module notes).  The
    other branch is tried only on the steps that could take it
    (:data:`_SAME_BRANCH`), and only the bones that change branch are
    chained again on their new branches.  ``capture`` ``(D, N, 3)``: the
    tie-break (:func:`_break_ties`).
    """
    P = np.asarray(P, dtype=np.float64)
    if not len(P):
        return P.copy()
    starts = np.asarray(starts, dtype=np.intp)
    start_values = np.asarray(start_values, dtype=np.float64)

    def minus_previous(values, base, cols=_ALL):  # values[f] - base[f - 1], the start value at the starts
        out = np.empty(values.shape)
        np.subtract(values[1:], base[:-1], out=out[1:])
        out[starts] = values[starts] - start_values[:, cols]
        return out

    def run_sum(v):  # running sum along the frames, restarting at every run (whole numbers: exact)
        v[starts[1:]] -= np.add.reduceat(v, starts, axis=0)[:-1]
        return np.cumsum(v, axis=0)

    step = minus_previous(P, P)
    turns = -np.round(step / _TAU)
    if order is not None or capture is not None:
        step += _TAU * turns  # each step less whole turns
        own = _squares(step)
    if order is not None:
        f, n = np.nonzero(own >= _SAME_BRANCH)  # the steps the other branch could win
        if len(f):
            run = np.searchsorted(starts, f, side="right") - 1
            before = np.where((f == starts[run])[:, None], start_values[run, n], P[f - 1, n])
            other = _squares(_wrap(other_branch(P[f, n], order) - before))
            won = other < own[f, n]
            cols = np.unique(n[won])
            if len(cols):  # those bones: the branch a running parity, their turns on it
                flips = np.zeros((len(P), len(cols)), dtype=np.int64)
                flips[f[won], np.searchsorted(cols, n[won])] = 1
                parity = run_sum(flips) % 2 == 1
                sub = P[:, cols]
                sub = np.where(parity[..., None], other_branch(sub, order), sub)
                P = P.copy()
                P[:, cols] = sub
                turns[:, cols] = -np.round(minus_previous(sub, sub, cols) / _TAU)
                own[f[won], n[won]] = other[won]
    out = P + _TAU * run_sum(turns)
    if capture is not None:  # two representations are √2·π apart or more: ties only on long steps
        tie_from = ((np.sqrt(2.0) * np.pi - TIE) / 2.0) ** 2
        _break_ties(out, starts, start_values, order, capture, np.nonzero(own >= tie_from))
    return out


def _break_ties(x, starts, start_values, order: str | None, capture, where) -> None:
    """The chain ``x`` ``(D, N, 3)`` with every tie (:data:`TIE`) taken nearest ``capture``, in place.

    ``where``: ``(frames, bones)`` of the steps long enough to tie.  A
    different choice at frame ``f`` is a branch change and whole turns, an
    isometry of every frame's representations: the rest of the run takes it
    too.  Ties are rare: a loop over them, in frame order per bone.
    """
    ends = np.append(starts[1:], len(x))
    for f, n in sorted(zip(*where, strict=True), key=lambda fn: (fn[1], fn[0])):
        r = np.searchsorted(starts, f, side="right") - 1
        before = start_values[r, n] if f == starts[r] else x[f - 1, n]
        y = nearest_tied(x[f, n], before, order, capture[f, n])
        turns = (y - x[f, n]) / _TAU
        rest = x[f : ends[r], n]  # a view: changed in place
        if np.abs(turns - np.round(turns)).max() < 1e-6:
            rest += _TAU * np.round(turns)
        else:
            flipped = other_branch(rest, order)
            rest[:] = flipped + _TAU * np.round((y - flipped[0]) / _TAU)


def _chain_loop(P, starts, start_values, order: str | None, capture=None) -> np.ndarray:
    """The plain reference of :func:`_chain`: one :func:`nearest` (:func:`nearest_tied`) step per frame."""
    out = np.empty(np.shape(P))
    run = -1
    for f in range(len(P)):
        if run + 1 < len(starts) and f == starts[run + 1]:
            run += 1
            prev = np.asarray(start_values[run], dtype=np.float64)
        if capture is None:
            prev = out[f] = nearest(P[f], prev, order)
        else:
            prev = out[f] = nearest_tied(P[f], prev, order, capture[f])
    return out


def _per_group(quats, orders, dof_mask, convert):
    """``convert(principal (F, n, 3), order or None, idx)`` for every group of bones, into ``(F, B, 3)``."""
    q = np.asarray(quats, dtype=np.float64)
    mask = _mask(q.shape[1], dof_mask)
    out = np.zeros(q.shape[:-1] + (3,))
    for (order, m), idx in groups(orders, mask).items():
        if any(m):
            p = rot.quat_to_euler(np.take(q, idx, axis=1), order, dof_mask=np.asarray(m))
            out[:, idx] = convert(p, order if all(m) else None, idx)
    return out


def continuous(quats, orders, dof_mask=None, *, start=None, capture=None) -> np.ndarray:
    """Quaternions ``(F, B, 4)`` → Euler angles ``(F, B, 3)``, each frame nearest the frame before.

    Bone ``b`` in ``orders[b]`` restricted to ``dof_mask[b]``; the first frame
    nearest ``start`` ``(B, 3)`` (default: the capture's first frame, else 0):
    raw-looking, unwrapped angles such as a root spin past 360° or a wrist
    past ±180°.  ``capture`` ``(F, B, 3)`` radians: the capture's own angles,
    the tie-break (:data:`TIE`).
    """
    return _continuous(_chain, quats, orders, dof_mask, start, capture)


def continuous_loop(quats, orders, dof_mask=None, *, start=None, capture=None) -> np.ndarray:
    """:func:`continuous` by the plain per-frame loop: its test reference."""
    return _continuous(_chain_loop, quats, orders, dof_mask, start, capture)


def _continuous(chain, quats, orders, dof_mask, start, capture) -> np.ndarray:
    q = np.asarray(quats, dtype=np.float64)
    cap = None if capture is None else np.asarray(capture, dtype=np.float64)
    if start is None:
        start = np.zeros((q.shape[1], 3)) if cap is None or not len(cap) else cap[0]
    start = np.asarray(start, dtype=np.float64)
    return _per_group(
        q,
        orders,
        dof_mask,
        lambda p, order, idx: chain(p, [0], start[None, idx], order, None if cap is None else cap[:, idx]),
    )


# --- the dropped frames between keys ----------------------------------------------------


def refill(quats, schedule, key_euler, orders, dof_mask=None, *, capture=None) -> np.ndarray:
    """The Euler angles ``(D, B, 3)`` of the dropped frames of ``schedule``, continuous from the keys.

    ``quats`` ``(D, B, 4)``: the rotations of the dropped frames (in frame
    order); ``key_euler`` ``(K, B, 3)`` radians: the angles at the keys.  Each
    run of dropped frames is the chain from the key before, every frame the
    representation nearest the frame before: no step longer than the
    rotations ask for.  Where the method's rotations reach the key after on
    another turn or branch than its text, that is the step into the key (its
    text is the capture's).  ``capture`` ``(D, B, 3)`` radians: the capture's
    own angles at the dropped frames, the tie-break (:data:`TIE`).
    """
    seg = schedule.segment[schedule.dropped]
    return refill_runs(quats, seg, key_euler, orders, dof_mask, capture=capture)


def refill_loop(quats, schedule, key_euler, orders, dof_mask=None, *, capture=None) -> np.ndarray:
    """:func:`refill` by the plain per-frame loop: its test reference."""
    seg = schedule.segment[schedule.dropped]
    return _refill_runs(_chain_loop, quats, seg, key_euler, orders, dof_mask, capture)


def refill_runs(quats, seg, key_euler, orders, dof_mask=None, *, capture=None) -> np.ndarray:
    """:func:`refill` of dropped frames given by their segments ``seg`` ``(D,)`` (key before: ``seg``),
    increasing; runs are independent, so a clip can be refilled a block of whole runs at a time."""
    return _refill_runs(_chain, quats, seg, key_euler, orders, dof_mask, capture)


def _refill_runs(chain, quats, seg, key_euler, orders, dof_mask, capture) -> np.ndarray:
    firsts = np.flatnonzero(np.diff(seg, prepend=-1))
    key_a = np.asarray(key_euler, dtype=np.float64)[seg[firsts]]
    cap = None if capture is None else np.asarray(capture, dtype=np.float64)
    return _per_group(
        quats,
        orders,
        dof_mask,
        lambda p, order, idx: chain(p, firsts, key_a[:, idx], order, None if cap is None else cap[:, idx]),
    )


# --- captured angles through gimbal lock ------------------------------------------------


def smooth(quats, orders, dof_mask=None, *, start=None, noise=FLOAT32_NOISE) -> np.ndarray:
    """:func:`continuous`, then the 3-dof bones through gimbal lock by :func:`through_gimbal_lock`.

    What the AMC exporter reads: captured Euler angles that pass close to (or
    through) gimbal lock come back on their own smooth path, where the
    nearest-previous choice alone splits the first and third angles as the
    (ill-conditioned) decomposition happens to.
    """
    q = np.asarray(quats, dtype=np.float64)
    mask = _mask(q.shape[1], dof_mask)
    out = continuous(q, orders, mask, start=start)
    prev0 = np.zeros((q.shape[1], 3)) if start is None else np.asarray(start, dtype=np.float64)
    for (order, m), idx in groups(orders, mask).items():
        if all(m):
            out[:, idx] = through_gimbal_lock(out[:, idx], order, start=prev0[idx], noise=noise)
    return out


def through_gimbal_lock(euler, order: str, *, start=None, noise=FLOAT32_NOISE, lock=LOCK) -> np.ndarray:
    """Continuous Euler angles ``(F, N, 3)`` (one ``order``) kept smooth through gimbal lock.

    Near lock (``|cos β| < lock``) a rotation fixes only one combination of the
    first and third angles; the other, ``d``, is known only to about
    ``noise / |cos β|``.  Those frames are taken in order, each as the
    representation (branch and turns) nearest the constant-velocity prediction
    ``2·e[f−1] − e[f−2]`` (so that the middle angle passes through 90° rather
    than bouncing off it), with ``d`` moved from the decomposition's towards the
    prediction's in proportion to their precisions: ``(|cos β| / noise)²``
    for the decomposition, the inverse square of the prediction's recent miss
    for the prediction.  The frames after each such frame are re-chained from
    it (nearest previous).  Frames away from gimbal lock are not changed,
    except by whole turns and branches when a repaired frame moves them; the
    rotations move by about ``noise`` at most.  ``start`` ``(N, 3)``: the angles
    before the first frame (default 0).
    """
    e = np.array(euler, dtype=np.float64)
    n_frames = e.shape[0]
    i, j, k = rot.axes(order)
    parity = 1.0 if (j - i) % 3 == 1 else -1.0
    near = np.abs(np.cos(e[..., j])) < lock  # (F, N)
    near[0] = False  # no velocity before the first frame
    if not near.any():
        return e
    prev0 = np.zeros(e.shape[1:]) if start is None else np.asarray(start, dtype=np.float64)
    for n in np.flatnonzero(near.any(axis=0)):
        x = e[:, n]
        frames = np.flatnonzero(near[:, n])
        for at, f in enumerate(frames):
            free = np.zeros(3)  # the direction of d (the same for both branches and all turns)
            free[i] = parity * np.sign(np.sin(x[f, j])) or 1.0
            free[k] = 1.0
            free /= np.sqrt(2.0)
            p, miss = _predict(x, f, prev0[n], free)
            precision_p = 0.0 if miss is None else 1.0 / max(miss, noise) ** 2
            precision_q = (np.cos(x[f, j]) / noise) ** 2
            total = precision_p + precision_q
            w = precision_p / total if total > 0 else 1.0  # how much of d comes from the prediction
            # Branch and turns: nearest constant velocity, d counting as far as it is known.
            p1 = 2.0 * x[f - 1] - (x[f - 2] if f >= 2 else prev0[n])
            r = _wrap(np.stack((x[f], other_branch(x[f], order))) - p1)
            y = p1 + r[np.argmin(np.sum(r * r, axis=-1) - w * (r @ free) ** 2)]
            x[f] = y + float((p - y) @ free) * w * free
            end = frames[at + 1] if at + 1 < len(frames) else n_frames
            if end > f + 1:
                x[f + 1 : end] = _chain(x[f + 1 : end, None], [0], x[f][None, None], order)[:, 0]
        e[:, n] = x
    return e


#: Extrapolation from the frames before (newest first): constant velocity, acceleration, jerk.
_EXTRAPOLATE = (np.array([2.0, -1.0]), np.array([3.0, -3.0, 1.0]), np.array([4.0, -6.0, 4.0, -1.0]))
_BACKTEST = 3  # frames on which each extrapolation is tried before frame f
_SAFETY = 10.0  # the prediction error assumed: this many times its worst on those frames


def _predict(x, f, before, along):
    """Frame ``f`` of ``x`` ``(F, 3)`` predicted from the frames before it, and how far off (along
    the unit vector ``along``) that prediction was on the last :data:`_BACKTEST` frames (times
    :data:`_SAFETY`), None without the history to tell.

    Of constant velocity, acceleration and jerk, the one that predicted those
    frames best (smooth motion: a higher order; noisy capture: constant
    velocity).  ``before``: the angles before frame 0.
    """
    if f < 2:
        return 2.0 * x[f - 1] - before if f == 1 else before, None
    best, miss = _EXTRAPOLATE[0], None
    for c in _EXTRAPOLATE:
        if f < len(c) + _BACKTEST:
            break
        g = np.arange(f - _BACKTEST, f)
        past = sum(ci * x[g - 1 - m] for m, ci in enumerate(c))
        err = _SAFETY * float(np.abs((x[g] - past) @ along).max())
        if miss is None or err < miss:
            best, miss = c, err
    return sum(ci * x[f - 1 - m] for m, ci in enumerate(best)), miss


# --- a result drawn along a reference ---------------------------------------------------


def follow(quats, order: str, dof_mask, reference) -> np.ndarray:
    """Quaternions ``(R, 4)`` of one bone → Euler angles ``(R, 3)`` that move as ``reference`` moves.

    Frame ``f`` takes the representation nearest ``out[f-1] + (reference[f] −
    reference[f-1])`` (frame 0: nearest ``reference[0]``): continuous, and on
    the reference's branch wherever the result follows it, also through fast
    swings near gimbal lock.  A chain on a moving target, so a plain loop
    (a graph's frame range, not a hot path).
    """
    q = np.asarray(quats, dtype=np.float64)
    ref = np.asarray(reference, dtype=np.float64)
    mask = np.asarray(dof_mask, dtype=bool)
    p = rot.quat_to_euler(q, order, dof_mask=mask)
    three = order if mask.all() else None
    out = np.empty((len(q), 3))
    for f in range(len(q)):
        target = ref[0] if f == 0 else out[f - 1] + (ref[f] - ref[f - 1])
        out[f] = nearest(p[f], target, three)
    return out
