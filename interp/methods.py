"""Interpolators: rebuild the dropped frames of a clip from its keys.

Every method is a rotation scheme plus its root translation twin, behind one
registry (:data:`METHODS`, keyed by id).  The four classic ones follow
../shared/SPEC-interpolation.md to the letter (control points in key-index
space, De Casteljau with three levels, raw unwrapped Euler values); the
others are better schemes beyond them.  Key frames and copied frames are
never touched: the output holds the input's own values there.

The curve code is written once for two spaces: R^n (lerp, difference, sum)
and unit quaternions (shortest-arc slerp, ``log(p⁻¹q)``, ``p·exp(v)``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from . import rotations as rot
from .channels import Channels, euler_to_quats
from .keyframes import KeySchedule

_TAU = 2.0 * np.pi
_REPAIR_JUMP = np.radians(90.0)  # a 3-dof run jumping by more than this is repaired
# Bone × frame rotations per block of a quaternion curve and of the conversion back to Euler
# angles: the arrays of a block stay small (near the cache, and reused by the allocator: not fresh
# pages from the system, ~2.5 µs each), the numpy calls per block few enough.
_CURVE_BLOCK = 1 << 14
_BLOCK = 1 << 14
_BIG = 1e6  # radians: keys beyond this take the whole continuity algorithm (see _Runs.continuous)
_BRANCH_MARGIN = 1e-6  # rad², far above the rounding of the wrapped steps of angles below _BIG

# --- the two spaces ---------------------------------------------------------------------
#
# Points at the keys are arrays ``(K, ..., n)``.  At the frames, R^n keeps that layout
# ``(D, ..., n)``; the sphere uses component planes ``(4, ..., D)`` (frames last): every
# slerp then reads and writes whole contiguous planes, and channels() takes them as they are.


@dataclass(frozen=True)
class _Space:
    lerp: Callable  # (a, b, t) with t broadcastable to a[..., 0]: at the keys
    log_at: Callable  # (p, q) -> tangent at p pointing to q
    exp_at: Callable  # (p, v) -> point
    is_sphere: bool
    # (points, seg, t, shortest) -> [lerp(p[seg], q[seg], t) for consecutive points p, q given per
    # segment], at the frames; lerp_frames: the same on two results of it.
    lerp_segments: Callable
    lerp_frames: Callable
    at_frames: Callable  # (values per segment (S, ...), seg) -> at the frames, in the frames' layout


def _lerp(a, b, t):
    t = np.asarray(t, dtype=np.float64)[..., None]
    return a * (1.0 - t) + b * t


def _sphere_log_at(p, q):
    return rot.quat_log(rot.quat_multiply(rot.quat_conjugate(p), rot.quat_align(q, p)))


def _frames_last(x):
    """``(S, ..., n)`` -> ``(n, ..., S)``: per-segment quaternions as component planes."""
    return np.swapaxes(x, 0, -1)


def _gather(x, seg):
    """``x[..., seg]`` as a contiguous copy: per-segment values (segments last) at the frames."""
    if len(seg) > 1 and np.all(seg[1:] >= seg[:-1]):  # frames in order: each segment's value repeated
        return np.repeat(x, np.bincount(seg, minlength=x.shape[-1]), axis=-1)  # ~3x faster than take
    return np.take(x, seg, axis=-1)


def _slerp_segments(points, seg, t, shortest=True):
    """Slerps of consecutive per-segment quaternions ``(S, ..., 4)`` at the frames: planes ``(4, ..., D)``.

    The angles once per segment (arccos, sqrt); then one gather of everything
    to the frames: the points' planes, θ and sin θ of each pair, its masks.
    """
    pairs = zip(points, points[1:], strict=False)
    angles = [rot.slerp_angles(rot._dot4(p, q), shortest=shortest) for p, q in pairs]
    angles = [[None if v is None else _frames_last(v) for v in a] for a in angles]  # (..., S)
    n = len(angles)
    values = [_frames_last(p) for p in points] + [np.stack(a[:2]) for a in angles]
    values = _gather(np.concatenate(values), seg)
    planes, thetas = values[: 4 * (n + 1)], values[4 * (n + 1) :]
    masks = _gather(np.stack([a[2] for a in angles] + ([a[3] for a in angles] if shortest else [])), seg)
    out = []
    for i in range(n):
        negative = masks[n + i] if shortest else None  # d < 0: the flip to the shortest arc
        w0, w1 = rot.slerp_weights(thetas[2 * i], thetas[2 * i + 1], masks[i], negative, t)
        out.append(rot.combine_planes(planes[4 * i : 4 * i + 4], planes[4 * i + 4 : 4 * i + 8], w0, w1))
    return out


def _euclid_segments(points, seg, t, shortest=True):
    at = [p[seg] for p in points]
    return [_lerp(a, b, t) for a, b in zip(at, at[1:], strict=False)]


EUCLID = _Space(
    _lerp,
    lambda p, q: q - p,
    lambda p, v: p + v,
    False,
    _euclid_segments,
    lambda a, b, t, shortest=True: _lerp(a, b, t),
    lambda x, seg: x[seg],
)
SPHERE = _Space(
    rot.slerp,
    _sphere_log_at,
    lambda p, v: rot.quat_multiply(p, rot.quat_exp(v)),
    True,
    _slerp_segments,
    rot.slerp_planes,
    lambda x, seg: _gather(_frames_last(x), seg),
)


# --- curves: controls at the keys P (K, ...), x (K,) key frames; points at the frames (seg, t) --


@dataclass(frozen=True)
class _Curve:
    """A curve family: ``controls`` at the keys, then ``evaluate`` at the frames.

    ``controls(sp, P, x)``: a tuple of arrays with keys or segments first (for
    quaternion keys ``(K, B, 4)`` the bones next: a block of bones is a slice);
    ``evaluate(sp, controls, x, frames, seg, t)``: the points at the frames
    in the space's layout.  Called as ``curve(sp, P, x, frames, seg, t)`` it
    gives both steps, frames first (quaternions ``(D, ..., 4)``).
    """

    controls: Callable
    evaluate: Callable

    def __call__(self, sp: _Space, P, x, frames, seg, t):
        if not sp.is_sphere:
            return self.evaluate(sp, self.controls(sp, P, x), x, frames, seg, t)
        t = None if t is None else np.ravel(t)  # one parameter per frame
        return _frames_last(self.evaluate(sp, self.controls(sp, P, x), x, frames, seg, t))


def _de_casteljau(sp: _Space, controls, x, frames, seg, t):
    """Cubic Bezier by three levels of ``lerp`` (slerp on the sphere) on per-segment ``p0..p3``."""
    a, b, c = sp.lerp_segments(controls, seg, t)  # the first level: pairs of per-segment points
    d, e = sp.lerp_frames(a, b, t), sp.lerp_frames(b, c, t)
    return sp.lerp_frames(d, e, t)


linear_curve = _Curve(
    lambda sp, P, x: (P[:-1], P[1:]),
    lambda sp, controls, x, frames, seg, t: sp.lerp_segments(controls, seg, t)[0],
)


def bezier_controls(sp: _Space, P):
    """Control points ``(a_n, b_n)`` of the spec (Catmull-Rom-like, key-index space); K ≥ 3."""
    L = sp.lerp
    a = np.empty_like(P)
    b = np.empty_like(P)
    prev, cur, nxt = P[:-2], P[1:-1], P[2:]
    abar = L(L(prev, cur, 2.0), nxt, 0.5)
    a[1:-1] = L(cur, abar, 1.0 / 3.0)
    b[1:-1] = L(cur, abar, -1.0 / 3.0)
    a[0] = L(P[0], L(P[2], P[1], 2.0), 1.0 / 3.0)
    b[-1] = L(P[-1], L(P[-3], P[-2], 2.0), 1.0 / 3.0)
    a[-1] = P[-1]  # never used
    b[0] = P[0]
    return a, b


def _bezier_segments(sp: _Space, P, x):
    a, b = bezier_controls(sp, P)
    return P[:-1], a[:-1], b[1:], P[1:]


bezier_curve = _Curve(_bezier_segments, _de_casteljau)


def _squad_controls(sp: _Space, P, x):
    s = P.copy()
    cur = P[1:-1]
    s[1:-1] = sp.exp_at(cur, -0.25 * (sp.log_at(cur, P[2:]) + sp.log_at(cur, P[:-2])))
    return P[:-1], P[1:], s[:-1], s[1:]


def _squad_evaluate(sp: _Space, controls, x, frames, seg, t):
    """Shoemake's squad: ``slerp(slerp(q_i, q_{i+1}, t), slerp(s_i, s_{i+1}, t), 2t(1-t))``."""
    p0, p1, s0, s1 = controls
    (q,), (r,) = (sp.lerp_segments(pair, seg, t, shortest=False) for pair in ((p0, p1), (s0, s1)))
    return sp.lerp_frames(q, r, 2.0 * t * (1.0 - t), shortest=False)


squad_curve = _Curve(_squad_controls, _squad_evaluate)


def _catmull_rom_segments(sp: _Space, P, x):
    """Catmull-Rom through the keys at their frame times, chord tangents at both ends."""
    x = np.asarray(x, dtype=np.float64)
    h = np.diff(x)  # (K-1,)
    shape = (-1,) + (1,) * (P.ndim - 1)
    fwd = sp.log_at(P[:-1], P[1:])  # chord n -> n+1, in the tangent space at n
    back = sp.log_at(P[1:], P[:-1])  # chord n+1 -> n, at n+1
    tangent = np.empty(P.shape[:-1] + (P.shape[-1] if not sp.is_sphere else 3,))
    tangent[1:-1] = (fwd[1:] - back[:-1]) / (x[2:] - x[:-2]).reshape(shape)
    tangent[0] = fwd[0] / h[0]
    tangent[-1] = -back[-1] / h[-1]
    a = sp.exp_at(P[:-1], tangent[:-1] * (h / 3.0).reshape(shape))  # after key n
    b = sp.exp_at(P[1:], -tangent[1:] * (h / 3.0).reshape(shape))  # before key n+1
    return P[:-1], a, b, P[1:]


catmull_rom_curve = _Curve(_catmull_rom_segments, _de_casteljau)


def _natural_cubic_controls(sp: _Space, P, x):
    """The keys and the spline's second derivatives there (natural ends), component-wise."""
    x = np.asarray(x, dtype=np.float64)
    K = len(P)
    Y = P.reshape(K, -1)
    h = np.diff(x)
    n = K - 2
    sub, diag, sup = h[:-1], 2.0 * (h[:-1] + h[1:]), h[1:]
    slope = np.diff(Y, axis=0) / h[:, None]
    rhs = 6.0 * np.diff(slope, axis=0)  # (n, C)
    # Thomas algorithm (the matrix is the same for every column).
    cp = np.empty(n)
    dp = np.empty_like(rhs)
    cp[0] = sup[0] / diag[0]
    dp[0] = rhs[0] / diag[0]
    for i in range(1, n):
        m = diag[i] - sub[i] * cp[i - 1]
        cp[i] = sup[i] / m
        dp[i] = (rhs[i] - sub[i] * dp[i - 1]) / m
    M = np.zeros_like(Y)
    for i in range(n - 2, -1, -1):
        dp[i] -= cp[i] * dp[i + 1]
    M[1:-1] = dp
    return P, M.reshape(P.shape)


def _natural_cubic_evaluate(sp: _Space, controls, x, frames, seg, t):
    """The spline at the frames' times (renormalised on the sphere)."""
    P, M = controls
    x = np.asarray(x, dtype=np.float64)
    h = np.diff(x)
    xf = np.asarray(frames, dtype=np.float64)
    hs, A, B = h[seg], x[seg + 1] - xf, xf - x[seg]  # (D,): per frame
    if not sp.is_sphere:  # frames first: broadcast over the rest
        hs, A, B = (v.reshape((-1,) + (1,) * (P.ndim - 1)) for v in (hs, A, B))
    Mi, Mj, Yi, Yj = (sp.at_frames(v, seg) for v in (M[:-1], M[1:], P[:-1], P[1:]))
    out = (Mi * A**3 + Mj * B**3) / (6.0 * hs) + (Yi / hs - Mi * hs / 6.0) * A + (Yj / hs - Mj * hs / 6.0) * B
    if not sp.is_sphere:
        return out
    # Unit length: np.linalg.norm's sum over the components, ((w² + x²) + y²) + z², per plane.
    norm = out[0] * out[0]
    for c in range(1, 4):
        norm += out[c] * out[c]
    np.sqrt(norm, out=norm)
    return np.divide(out, norm, out=out)


natural_cubic_curve = _Curve(_natural_cubic_controls, _natural_cubic_evaluate)


# --- methods ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Method:
    """One interpolator of the registry."""

    id: str
    label: str
    description: str
    function: Callable[[Channels, KeySchedule], Interpolation]
    rotation: str = field(default="quaternion")  # "euler" or "quaternion"
    fallback: str | None = None  # method used with fewer than 3 keys


@dataclass
class Interpolation:
    """The result of one method on one clip: rotations, translation, Euler on demand."""

    method: str
    source: Channels
    schedule: KeySchedule
    translation: np.ndarray  # (F, 3)
    _euler: np.ndarray | None = None  # (F, B, 3) degrees, Euler methods
    _dropped_quats: np.ndarray | None = None  # (D, B, 4), quaternion methods

    @cached_property
    def rotations(self) -> np.ndarray:
        """Local rotations ``(F, B, 4)`` (quaternion methods: as computed, no Euler round trip)."""
        ch = self.source
        if self._euler is not None:
            return rot.quat_continuous(euler_to_quats(self._euler, ch.orders), axis=0)
        d = self.schedule.dropped
        q = np.empty(ch.euler.shape[:-1] + (4,))
        kept = ~d
        q[kept] = euler_to_quats(ch.euler[kept], ch.orders)  # the keys and copied frames only
        q[d] = self._dropped_quats
        return rot.quat_continuous(q, axis=0)

    def channels(self, *, full_3dof: bool = False) -> Channels:
        """As Euler channels (for AMC output).

        Quaternion results go back per bone to Euler angles continuous along
        every channel, keys included: each dropped frame takes the
        representation (branch and whole turns) nearest the frame before it,
        a run starting from the key before; a run from the key after (nearest
        the frame after) meets it, and each segment switches from the first
        run to the second where they are closest (the whole first run when
        it reaches the key after as well as any switch), so no segment
        carries a false Euler jump at its far key.  A bone with fewer than 3
        dofs keeps its absent dofs at 0 unless ``full_3dof`` (mocapPlayer's
        ``:FORCE-ALL-JOINTS-BE-3DOF`` output, where they may be written).
        The rotations are not changed by any of this, nor the keys.
        """
        ch = self.source
        if self._euler is not None:
            return replace(ch, euler=self._euler, translation=self.translation)
        d = self.schedule.dropped
        if not d.any():
            return replace(ch, euler=ch.euler.copy(), translation=self.translation)
        groups: dict[tuple, list[int]] = {}
        for b, (order, mask) in enumerate(zip(ch.orders, map(tuple, ch.dof_mask.tolist()), strict=True)):
            if full_3dof and sum(mask) > 1:  # a 0/1-dof bone's result stays exactly on its axis
                mask = (True, True, True)
            groups.setdefault((order, mask), []).append(b)
        runs = _Runs.of(self.schedule)
        key_a = np.radians(ch.euler[self.schedule.keys[runs.segment]]).transpose(2, 1, 0)  # (c, B, S)
        key_b = np.radians(ch.euler[self.schedule.keys[runs.segment + 1]]).transpose(2, 1, 0)
        qT = self._dropped_quats.transpose(2, 1, 0)  # (c, B, D): the curves write this block
        # The angles of the dropped frames, (D, B, c) as the output takes them, written by the blocks
        # through its transpose eT (c, B, D); 0 for the absent dofs.
        dropped = np.zeros((qT.shape[2], qT.shape[1], 3))
        eT = dropped.transpose(2, 1, 0)
        per_block = max(1, _BLOCK // qT.shape[-1])  # bones per block
        for (order, mask), idx in groups.items():
            axes = np.flatnonzero(mask)  # the angles of the group's dofs only
            if not len(axes):
                continue
            three = order if len(axes) == 3 else None
            jumping = []  # (bones, runs) of the 3-dof runs to repair
            for first in range(0, len(idx), per_block):
                sel = np.asarray(idx[first : first + per_block])
                # Contiguous planes (the SIMD loops of arctan2, their ulps); take: the fast copy of rows.
                q = np.take(qT, sel, axis=1) if qT.flags.c_contiguous else np.ascontiguousarray(qT[:, sel])
                principal = rot.euler_components(tuple(q), order, dof_mask=np.array(mask))
                principal = [principal[a] for a in axes]
                ka, kb = key_a[axes[:, None], sel], key_b[axes[:, None], sel]
                x = runs.continuous(principal, ka, kb, three)
                eT[axes[:, None], sel] = x
                if three:
                    bones, r = runs.jumping(x, ka, kb)
                    jumping.append((sel[bones], r))
            if jumping:
                runs.repair(eT, *map(np.concatenate, zip(*jumping, strict=True)), key_a, key_b, three)
        euler = np.empty_like(ch.euler)
        euler[~d] = ch.euler[~d]
        # np.degrees is x * (180 / π) (numpy's npy_rad2deg), one element at a time: the product is
        # the same numbers, vectorised.
        np.multiply(dropped, 180.0 / np.pi, out=dropped)
        euler[np.flatnonzero(d)] = dropped
        return replace(ch, euler=euler, translation=self.translation)


class _Runs:
    """Runs of consecutive samples (the last axis); :meth:`of` a schedule: its dropped frames, by segment."""

    def __init__(self, lengths):
        lengths = np.asarray(lengths, dtype=np.intp)
        self.ends = np.cumsum(lengths) - 1  # (S,) last sample of each run
        self.starts = self.ends - (lengths - 1)  # (S,) first one
        self.run = np.repeat(np.arange(len(lengths)), lengths)  # (D,) run of each sample
        self.position = np.arange(len(self.run)) - self.starts[self.run]  # (D,) index inside its run
        self.segment = None  # (S,) schedule segment of each run

    @classmethod
    def of(cls, schedule: KeySchedule) -> _Runs:
        seg = schedule.segment[schedule.dropped]  # (D,) non-decreasing
        starts = np.flatnonzero(np.diff(seg, prepend=-1))
        runs = cls(np.diff(np.append(starts, len(seg))))
        runs.segment = seg[starts]
        return runs

    def continuous(self, principal, key_a, key_b, order):
        """Continuous angles ``(A, B, D)`` from principal ones; ``key_a``/``key_b`` ``(A, B, S)`` radians.

        ``order`` for 3-dof bones (``A = 3``, x y z); None when the ``A``
        angles are independent (a bone's dofs when it has fewer than 3).

        The result of :meth:`_both_ways` (the runs from both keys, switched
        where they are closest).  Only a few runs need it: where another
        branch may be nearer than a frame's own (:meth:`_branch_may_change`),
        or where the run from the key after arrives with other whole turns.
        Elsewhere both runs are the same numbers, and so is any switch of
        them: the run from the key before, computed here directly.
        """
        P = np.stack(principal)
        shape = P.shape
        if order is None:  # independent angles: each one a row
            P, key_a, key_b = (a.reshape(1, -1, a.shape[-1]) for a in (P, key_a, key_b))
        # The run from key a without branch changes, the arithmetic of rotations.euler_continuous.
        step = self._jumps(P, P, key_a, absolute=False)  # P_f - P_(f-1), P_s - key a
        turns = step / _TAU
        np.round(turns, out=turns)
        end_step = P[..., self.ends] - key_b  # the first step of the run from key b
        end_turns = np.round(end_step / _TAU)
        hard = np.zeros((P.shape[1], len(self.starts)), dtype=bool)  # (row, run): by _both_ways
        if order is not None:
            hard |= np.logical_or.reduceat(self._branch_may_change(step, turns, order), self.starts, axis=-1)
            hard |= self._branch_may_change(end_step, end_turns, order)
            hard |= (np.abs(key_a) > _BIG).any(axis=0) | (np.abs(key_b) > _BIG).any(axis=0)
        fwd, end_sum = self._with_turns(P, turns)
        # The run from key b takes the same steps backwards: its turns differ by a constant per run.
        hard |= (end_sum.reshape(end_turns.shape) + end_turns != 0.0).any(axis=0)
        # Otherwise both are the same numbers, but for the sign of zero turns: -0 only in the first
        # run (a running sum of -0 alone), which matters for exact zeros there.
        hard[:, 0] |= (P[..., : self.ends[0] + 1] == 0.0).any(axis=(0, -1))
        rows, runs = np.nonzero(hard)
        if len(rows):
            self._both_ways_at(fwd, rows, runs, P, key_a, key_b, order)
        return fwd.reshape(shape)

    def _with_turns(self, P, turns):
        """``P + 2π K``, ``K`` minus the running sum of ``turns`` per run; and ``K`` at the run ends.

        The arithmetic of rotations.euler_continuous, signed zeros included:
        the rows without turns (most) have ``K = ±0``, +0 after the first run,
        so ``P + 0.0`` (where ``P`` is -0 in the first run, ``continuous``
        takes the whole way).
        """
        n = P.shape[-1]
        fwd = P + 0.0
        by_row, fwd_rows = turns.reshape(-1, n), fwd.reshape(-1, n)
        turning = np.flatnonzero(by_row.any(axis=-1))
        end_sum = np.zeros(by_row.shape[:1] + self.ends.shape)
        if len(turning):
            k = np.negative(by_row[turning])
            k[:, self.starts[1:]] -= np.add.reduceat(k, self.starts, axis=-1)[:, :-1]
            np.cumsum(k, axis=-1, out=k)  # whole numbers: exact
            end_sum[turning] = k[:, self.ends]
            k *= _TAU
            k += P.reshape(-1, n)[turning]
            fwd_rows[turning] = k
        return fwd, end_sum

    def _both_ways_at(self, out, rows, runs, P, key_a, key_b, order):
        """``out`` at the runs ``(rows, runs)`` by :meth:`_both_ways` on those runs only (independent).

        The first run of a row is special (zero turns may be -0 there): the
        first runs go as rows of one run each, the others one after the
        other in one row, after a 1-frame placeholder run.
        """
        first = runs == 0
        if first.any():
            r, n = rows[first], self.ends[0] + 1
            out[:, r, :n] = _Runs([n])._both_ways(P[:, r, :n], key_a[:, r, :1], key_b[:, r, :1], order)
        r, s = rows[~first], runs[~first]
        if len(r):
            lengths = self.ends[s] - self.starts[s] + 1
            offsets = np.repeat(self.starts[s] - (np.cumsum(lengths) - lengths), lengths)
            at = np.repeat(r, lengths), np.arange(lengths.sum()) + offsets  # (row, frame) of each sample
            x, ka, kb = (np.zeros((P.shape[0], 1, 1 + n)) for n in (len(offsets), len(s), len(s)))
            x[:, 0, 1:], ka[:, 0, 1:], kb[:, 0, 1:] = P[:, at[0], at[1]], key_a[:, r, s], key_b[:, r, s]
            out[:, at[0], at[1]] = _Runs(np.append(1, lengths))._both_ways(x, ka, kb, order)[:, 0, 1:]

    @staticmethod
    def _branch_may_change(step, turns, order):
        """Where the other branch may be nearer than the frame's own: ``(3, B, n)`` steps -> ``(B, n)``.

        The own branch is ``d1 = Σ wrap(step)²`` away; the other one
        ``(α + π, π - β, γ + π)`` at least ``(π - |wrap(step_α)|)² +
        (π - |wrap(step_γ)|)²`` (its middle term dropped), less a margin far
        above the rounding of both for angles below :data:`_BIG`.
        """
        i, _, k = rot._axes(order)
        wrapped = turns * _TAU
        np.subtract(step, wrapped, out=wrapped)
        own = np.square(wrapped)
        own = own[0] + own[1] + own[2]
        far = np.abs(wrapped[[i, k]])
        np.subtract(np.pi, far, out=far)
        np.square(far, out=far)
        return own > far[0] + far[1] - _BRANCH_MARGIN

    def _both_ways(self, principal, key_a, key_b, order):
        """:meth:`continuous` by the whole algorithm: the runs from both keys, switched where closest."""
        # Both runs in one pass: the frames, then the frames backwards (from the key after).
        n = len(self.run)
        doubled = np.empty(principal.shape[:-1] + (2 * n,))
        doubled[..., :n] = principal
        doubled[..., n:] = principal[..., ::-1]
        both = rot.euler_continuous(
            doubled,
            np.concatenate((self.starts, 2 * n - 1 - self.ends[::-1])),
            np.concatenate((key_a, key_b[..., ::-1]), axis=-1),
            order,
        )
        fwd, bwd = both[..., :n], both[..., n:][..., ::-1]
        # Switch from fwd to bwd before frame f (cost: the jump there), or never (the jump into key b);
        # per angle when the angles are independent (< 3 dofs: turns only), per bone otherwise.
        before = self._jumps(fwd, bwd, key_a)  # |previous fwd (key a at a start) - bwd|, (3, B, D)
        never = np.abs(fwd[..., self.ends] - key_b)  # (3, B, S)
        if order is not None:
            before = _max3(before)
            never = _max3(never)
        best = np.minimum.reduceat(before, self.starts, axis=-1)  # (…, S)
        at = np.where(before <= best[..., self.run], self.position, -1)
        switch = np.maximum.reduceat(at, self.starts, axis=-1)  # the last of the best switch points
        lengths = self.ends - self.starts + 1
        switch = np.where(never <= best, lengths, switch)  # (…, S): frames taken from fwd
        out = fwd  # fwd, bwd from the switch on (in place: fwd is not used after this)
        np.copyto(out, bwd, where=self.position >= switch[..., self.run])
        return out

    def _jumps(self, prev, x, key_a, *, absolute=True):
        """``|left - x|`` with ``left`` the frame before in ``prev`` (``key_a`` at the run starts).

        Not ``absolute``: ``x - left``.
        """
        out = np.empty(x.shape)
        if absolute:
            np.subtract(prev[..., :-1], x[..., 1:], out=out[..., 1:])
            out[..., self.starts] = key_a - x[..., self.starts]
            return np.abs(out, out=out)
        np.subtract(x[..., 1:], prev[..., :-1], out=out[..., 1:])
        out[..., self.starts] = x[..., self.starts] - key_a
        return out

    def jumping(self, x, key_a, key_b, threshold=_REPAIR_JUMP):
        """``(bones, runs)`` of the 3-dof runs of ``x`` ``(3, B, D)`` jumping by more than ``threshold``."""
        bad = np.maximum.reduceat(self._jumps(x, x, key_a), self.starts, axis=-1)  # (3, B, S)
        bad = np.maximum(bad, np.abs(x[..., self.ends] - key_b))
        return np.nonzero(_max3(bad) > threshold)

    def repair(self, x, bones, runs, key_a, key_b, order):
        """The runs ``(bones, runs)`` of ``x`` ``(3, B, D)``: best representations by dynamic programming.

        Near gimbal lock the two runs of :meth:`continuous` can disagree by a
        branch (the other branch costs ~180° in the outer angles there), and a
        jump is then unavoidable; its size depends on where the branch and
        turn changes go.  Each frame of such a run gets the candidates ``x``
        and its other branch, each with -1/0/+1 turns of the outer angles;
        the path from key to key minimising the sum of the 4th powers of the
        frame-to-frame jumps (max over the angles) wins (in place on ``x``).
        """
        i, j, k = rot._axes(order)
        turns = np.zeros((9, 3))
        turns[:, [i, k]] = np.stack(np.meshgrid((-1, 0, 1), (-1, 0, 1), indexing="ij"), -1).reshape(-1, 2)
        turns *= _TAU
        lengths = self.ends[runs] - self.starts[runs] + 1
        for n in np.unique(lengths).tolist():
            same = np.flatnonzero(lengths == n)
            per_batch = max(1, (1 << 17) // (n * 18 * 18))  # the (P, n - 1, C, C) jump costs stay small
            for first in range(0, len(same), per_batch):
                sel = same[first : first + per_batch]
                self._repair_runs(x, bones[sel], runs[sel], n, key_a, key_b, turns, (i, j, k))

    def _repair_runs(self, x, b, r, n, key_a, key_b, turns, axes):
        """:meth:`repair` of ``P`` runs of ``n`` frames (bones ``b``, runs ``r``)."""
        i, j, k = axes
        frames = self.starts[r][:, None] + np.arange(n)  # (P, n)
        base = x[:, b[:, None], frames]  # (3, P, n)
        other = base.copy()
        other[i] += np.pi
        other[j] = base[j] + rot._wrap(np.pi - 2.0 * base[j])  # the middle angle's turn nearest base
        other[k] += np.pi
        cand = [c[..., None] + turns.T[:, None, None] for c in (base, other)]
        cand = np.concatenate(cand, -1)  # (3, P, n, C)
        cost = _jump4(cand[:, :, 0], key_a[:, b, r][..., None])  # (P, C)
        # The jumps from every candidate to every next one, candidates first (long inner loops):
        # (C to, C from, n - 1, P), then frame by frame (n - 1, P, C to, C from) for the recursion.
        by_cand = np.ascontiguousarray(cand.transpose(0, 3, 2, 1))  # (3, C, n, P)
        step = _jump4(by_cand[:, :, None, 1:], by_cand[:, None, :, :-1])
        step = np.ascontiguousarray(step.transpose(2, 3, 0, 1))
        back = np.empty((n, len(b), cand.shape[-1]), dtype=np.intp)  # (n, P, C): the best candidate before
        total = np.empty(step.shape[1:])
        rows_of_total = np.arange(0, total.size, total.shape[-1])  # flat index of each (P, C to) row
        for f in range(1, n):
            np.add(cost[:, None, :], step[f - 1], out=total)
            back[f] = np.argmin(total, axis=-1)
            cost = total.reshape(-1)[rows_of_total + back[f].reshape(-1)].reshape(cost.shape)  # the minima
        cost = cost + _jump4(cand[:, :, -1], key_b[:, b, r][..., None])
        pick = np.empty((len(b), n), dtype=np.intp)
        pick[:, -1] = np.argmin(cost, axis=1)
        rows = np.arange(len(b))
        for f in range(n - 1, 0, -1):
            pick[:, f - 1] = back[f, rows, pick[:, f]]
        x[:, b[:, None], frames] = cand[:, rows[:, None], np.arange(n), pick]


def _max3(a):
    """``max(a[0], a[1], a[2])`` (the first axis)."""
    return np.maximum(np.maximum(a[0], a[1]), a[2])


def _jump4(a, b):
    """Max over the angles (first axis) of ``|a - b|``, to the 4th power."""
    d = np.maximum(np.maximum(np.abs(a[0] - b[0]), np.abs(a[1] - b[1])), np.abs(a[2] - b[2]))
    d *= d
    return d * d


def _dropped(schedule: KeySchedule):
    frames = np.flatnonzero(schedule.dropped)
    return frames, schedule.segment[frames], schedule.t[frames]


def _make(curve, rotation: str, translation_curve=None, *, min_keys: int = 3, fallback=None):
    translation_curve = translation_curve or curve

    def function(ch: Channels, schedule: KeySchedule) -> Interpolation:
        frames, seg, t = _dropped(schedule)
        keys = schedule.keys
        if fallback is not None and schedule.n_keys < min_keys:
            result = METHODS[fallback].function(ch, schedule)
            return result
        trans = ch.translation.copy()
        if len(frames):
            trans[frames] = translation_curve(EUCLID, ch.translation[keys], keys, frames, seg, t)
        if rotation == "euler":
            euler = ch.euler.copy()
            if len(frames):
                E = ch.euler[keys].reshape(len(keys), -1)  # (K, B*3): contiguous rows, fast lerp
                controls, rows = curve.controls(EUCLID, E, keys), euler.reshape(len(euler), -1)
                step = max(1, _CURVE_BLOCK // E.shape[1])  # frames per block: small temporaries
                for a in range(0, len(frames), step):
                    b = slice(a, a + step)
                    rows[frames[b]] = curve.evaluate(EUCLID, controls, keys, frames[b], seg[b], t[b])
            return Interpolation("", ch, schedule, trans, _euler=euler)
        Q = euler_to_quats(ch.euler[keys], ch.orders)
        Q = rot.quat_continuous(Q, axis=0)
        # Component planes (4, B, D), the layout channels() reads; the frames in blocks of bones
        # (every curve is per bone), so that the temporaries stay small.
        qd = np.empty((4, Q.shape[1], len(frames)))
        controls = curve.controls(SPHERE, Q, keys) if len(frames) else ()
        per_block = max(1, _CURVE_BLOCK // max(1, len(frames)))
        for first in range(0, Q.shape[1], per_block) if len(frames) else ():
            block = slice(first, first + per_block)
            qd[:, block] = curve.evaluate(SPHERE, [c[:, block] for c in controls], keys, frames, seg, t)
        return Interpolation("", ch, schedule, trans, _dropped_quats=qd.transpose(2, 1, 0))

    return function


def _register(*methods: Method) -> dict[str, Method]:
    return {m.id: m for m in methods}


METHODS: dict[str, Method] = _register(
    Method(
        "LINEAR_EULER",
        "Linear Euler",
        "Per-channel linear interpolation of the raw Euler angles; root translation linear.",
        _make(linear_curve, "euler"),
        "euler",
    ),
    Method(
        "BEZIER_EULER",
        "Bezier Euler",
        "Cubic Bezier (spec control points, De Casteljau) on the raw Euler angles; root translation "
        "the same Bezier (uniform Catmull-Rom).",
        _make(bezier_curve, "euler", fallback="LINEAR_EULER"),
        "euler",
        "LINEAR_EULER",
    ),
    Method(
        "SLERP",
        "SLERP",
        "Shortest-arc spherical linear interpolation of the key quaternions; root translation linear.",
        _make(linear_curve, "quaternion"),
    ),
    Method(
        "BEZIER_SLERP",
        "Bezier SLERP",
        "Spherical Bezier (spec control points, De Casteljau with slerp); root translation Bezier.",
        _make(bezier_curve, "quaternion", fallback="SLERP"),
        fallback="SLERP",
    ),
    Method(
        "SQUAD",
        "Squad",
        "Shoemake's spherical quadrangle interpolation; root translation its Euclidean twin "
        "(Catmull-Rom tangents, chord tangents at the ends).",
        _make(squad_curve, "quaternion", fallback="SLERP"),
        fallback="SLERP",
    ),
    Method(
        "CATMULL_ROM_QUAT",
        "Catmull-Rom quaternion",
        "Catmull-Rom on sign-aligned quaternions (log-map tangents at the key times, chord end "
        "tangents), spherical Bezier; root translation Catmull-Rom.",
        _make(catmull_rom_curve, "quaternion", fallback="SLERP"),
        fallback="SLERP",
    ),
    Method(
        "CUBIC_QUAT",
        "Natural cubic quaternion",
        "C2 natural cubic spline on sign-aligned quaternion components, renormalised; root "
        "translation natural cubic spline.",
        _make(natural_cubic_curve, "quaternion", fallback="SLERP"),
        fallback="SLERP",
    ),
)


def get_method(name: str) -> Method:
    """A method by id, case-insensitive (``"bezier_slerp"`` is ``BEZIER_SLERP``)."""
    try:
        return METHODS[name.upper()]
    except KeyError:
        raise KeyError(f"unknown method {name!r} (one of {', '.join(m.lower() for m in METHODS)})") from None


def run(channels: Channels, schedule: KeySchedule, method_id: str) -> Interpolation:
    """Interpolate the dropped frames of ``channels`` with one method."""
    if schedule.n_frames != channels.n_frames:
        raise ValueError(f"schedule has {schedule.n_frames} frames, channels {channels.n_frames}")
    method = get_method(method_id)
    result = method.function(channels, schedule)
    result.method = method.id
    return result


def interpolate(
    channels: Channels, schedule: KeySchedule, method_id: str, *, full_3dof: bool = False
) -> Channels:
    """The dropped frames rebuilt, as Euler channels (keys and copied frames bit-identical)."""
    return run(channels, schedule, method_id).channels(full_3dof=full_3dof)


def interpolate_rotations(channels: Channels, schedule: KeySchedule, method_id: str) -> np.ndarray:
    """The local rotations ``(F, B, 4)`` of the result (no Euler round trip)."""
    return run(channels, schedule, method_id).rotations
