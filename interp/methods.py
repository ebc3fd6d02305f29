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
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from . import rotations as rot
from .channels import Channels, euler_to_quats
from .keyframes import KeySchedule

_TAU = 2.0 * np.pi
_REPAIR_JUMP = np.radians(90.0)  # a 3-dof run jumping by more than this is repaired

# --- the two spaces ---------------------------------------------------------------------


@dataclass(frozen=True)
class _Space:
    lerp: Callable  # (a, b, t) with t broadcastable to a[..., 0]
    log_at: Callable  # (p, q) -> tangent at p pointing to q
    exp_at: Callable  # (p, v) -> point
    is_sphere: bool
    lerp_segments: Callable  # (a, b, seg, t): lerp(a[seg], b[seg], t), a/b per segment


def _lerp(a, b, t):
    t = np.asarray(t, dtype=np.float64)[..., None]
    return a * (1.0 - t) + b * t


def _sphere_log_at(p, q):
    return rot.quat_log(rot.quat_multiply(rot.quat_conjugate(p), rot.quat_align(q, p)))


def _slerp_segments(a, b, seg, t):
    """``slerp(a[seg], b[seg], t)``: the angles once per segment (arccos, sqrt), gathered per frame."""
    angles = rot.slerp_angles(rot._dot4(a, b))
    if a.ndim == 3:  # (S, B, 4): gathered along the last axis of (B, S) copies (C-contiguous (D, B) planes)
        gather = lambda x: None if x is None else np.ascontiguousarray(x.T)[:, seg].T  # noqa: E731
    else:
        gather = lambda x: None if x is None else x[seg]  # noqa: E731
    pa = [gather(a[..., c]) for c in range(4)]  # component planes, contiguous
    pb = [gather(b[..., c]) for c in range(4)]
    return rot.slerp_combine(pa, pb, *rot.slerp_weights(*map(gather, angles), t))


EUCLID = _Space(
    _lerp, lambda p, q: q - p, lambda p, v: p + v, False, lambda a, b, seg, t: _lerp(a[seg], b[seg], t)
)
SPHERE = _Space(
    rot.slerp, _sphere_log_at, lambda p, v: rot.quat_multiply(p, rot.quat_exp(v)), True, _slerp_segments
)


# --- curves on keys: P (K, ...) keys, x (K,) key frames; out at frames with (seg, t) -------


def _de_casteljau(sp: _Space, p0, p1, p2, p3, seg, t):
    """Cubic Bezier by three levels of ``lerp`` (slerp on the sphere); ``p0..p3`` per segment."""
    L = sp.lerp_segments  # the first level: pairs of per-segment points
    a, b, c = L(p0, p1, seg, t), L(p1, p2, seg, t), L(p2, p3, seg, t)
    d, e = sp.lerp(a, b, t), sp.lerp(b, c, t)
    return sp.lerp(d, e, t)


def linear_curve(sp: _Space, P, x, frames, seg, t):
    return sp.lerp_segments(P[:-1], P[1:], seg, t)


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


def bezier_curve(sp: _Space, P, x, frames, seg, t):
    a, b = bezier_controls(sp, P)
    return _de_casteljau(sp, P[:-1], a[:-1], b[1:], P[1:], seg, t)


def squad_curve(sp: _Space, P, x, frames, seg, t):
    """Shoemake's squad: ``slerp(slerp(q_i, q_{i+1}, t), slerp(s_i, s_{i+1}, t), 2t(1-t))``."""
    s = P.copy()
    cur = P[1:-1]
    s[1:-1] = sp.exp_at(cur, -0.25 * (sp.log_at(cur, P[2:]) + sp.log_at(cur, P[:-2])))
    L = sp.lerp if not sp.is_sphere else (lambda a, b, u: rot.slerp(a, b, u, shortest=False))
    return L(L(P[seg], P[seg + 1], t), L(s[seg], s[seg + 1], t), 2.0 * t * (1.0 - t))


def catmull_rom_curve(sp: _Space, P, x, frames, seg, t):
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
    return _de_casteljau(sp, P[:-1], a, b, P[1:], seg, t)


def natural_cubic_curve(sp: _Space, P, x, frames, seg, t):
    """C2 natural cubic spline through the keys (component-wise), at the frames' times."""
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
    xf = np.asarray(frames, dtype=np.float64)
    hs = h[seg][:, None]
    A = (x[seg + 1] - xf)[:, None]
    B = (xf - x[seg])[:, None]
    Mi, Mj, Yi, Yj = M[seg], M[seg + 1], Y[seg], Y[seg + 1]
    out = (Mi * A**3 + Mj * B**3) / (6.0 * hs) + (Yi / hs - Mi * hs / 6.0) * A + (Yj / hs - Mj * hs / 6.0) * B
    out = out.reshape((len(seg),) + P.shape[1:])
    return rot.quat_normalize(out) if sp.is_sphere else out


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
        out = ch.copy()
        out.translation = self.translation
        if self._euler is not None:
            out.euler = self._euler
            return out
        d = self.schedule.dropped
        if not d.any():
            return out
        groups: dict[tuple, list[int]] = {}
        for b, order in enumerate(ch.orders):
            mask = tuple(bool(m) for m in ch.dof_mask[b])
            if full_3dof and sum(mask) > 1:  # a 0/1-dof bone's result stays exactly on its axis
                mask = (True, True, True)
            groups.setdefault((order, mask), []).append(b)
        runs = _Runs(self.schedule)
        key_a = np.radians(ch.euler[self.schedule.keys[runs.segment]]).transpose(2, 1, 0)  # (c, B, S)
        key_b = np.radians(ch.euler[self.schedule.keys[runs.segment + 1]]).transpose(2, 1, 0)
        # Bone-major component blocks (c, B, D): each group is a contiguous slab.
        qT = np.ascontiguousarray(self._dropped_quats.transpose(2, 1, 0))
        eT = np.zeros((3,) + qT.shape[1:])
        for (order, mask), idx in groups.items():
            sel, axes = np.asarray(idx), np.flatnonzero(mask)  # the angles of the group's dofs only
            if not len(axes):
                continue
            principal = rot.euler_components(tuple(qT[:, sel]), order, dof_mask=np.array(mask))
            principal = [principal[a] for a in axes]
            ka, kb = key_a[axes[:, None], sel], key_b[axes[:, None], sel]
            three = order if len(axes) == 3 else None
            eT[axes[:, None], sel] = runs.continuous(principal, ka, kb, three)
        out.euler[d] = np.degrees(eT.transpose(2, 1, 0))
        return out


class _Runs:
    """The dropped frames of a schedule as runs, one per segment with dropped frames."""

    def __init__(self, schedule: KeySchedule):
        seg = schedule.segment[schedule.dropped]  # (D,) non-decreasing
        n = len(seg)
        self.starts = np.flatnonzero(np.diff(seg, prepend=-1))  # (S,) first dropped frame of each run
        self.ends = np.append(self.starts[1:], n) - 1  # (S,) last one
        self.segment = seg[self.starts]  # (S,) schedule segment of each run
        self.run = np.cumsum(np.isin(np.arange(n), self.starts)) - 1  # (D,) run of each dropped frame
        self.position = np.arange(n) - self.starts[self.run]  # (D,) index inside its run

    def continuous(self, principal, key_a, key_b, order):
        """Continuous angles ``(A, B, D)`` from principal ones; ``key_a``/``key_b`` ``(A, B, S)`` radians.

        ``order`` for 3-dof bones (``A = 3``, x y z); None when the ``A``
        angles are independent (a bone's dofs when it has fewer than 3).
        """
        # Both runs in one pass: the frames, then the frames backwards (from the key after).
        n = len(self.run)
        doubled = np.empty((len(principal),) + principal[0].shape[:-1] + (2 * n,))
        for a, angle in enumerate(principal):
            doubled[a, ..., :n] = angle
            doubled[a, ..., n:] = angle[..., ::-1]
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
        if order is not None:
            self._repair(out, key_a, key_b, order)
        return out

    def _jumps(self, prev, x, key_a):
        """``|left - x|`` with ``left`` the frame before in ``prev`` (``key_a`` at the run starts)."""
        out = np.empty(x.shape)
        np.subtract(prev[..., :-1], x[..., 1:], out=out[..., 1:])
        out[..., self.starts] = key_a - x[..., self.starts]
        return np.abs(out, out=out)

    def _repair(self, x, key_a, key_b, order, threshold=_REPAIR_JUMP):
        """3-dof runs still jumping by more than ``threshold``: best representations by dynamic programming.

        Near gimbal lock the two runs above can disagree by a branch (the
        other branch costs ~180° in the outer angles there), and a jump is
        then unavoidable; its size depends on where the branch and turn
        changes go.  Each frame of such a run gets the candidates ``x`` and
        its other branch, each with -1/0/+1 turns of the outer angles; the
        path from key to key minimising the sum of the 4th powers of the
        frame-to-frame jumps (max over the angles) wins (in place on ``x``).
        """
        bad = np.maximum.reduceat(self._jumps(x, x, key_a), self.starts, axis=-1)  # (3, B, S)
        bad = np.maximum(bad, np.abs(x[..., self.ends] - key_b))
        bad = np.maximum(np.maximum(bad[0], bad[1]), bad[2])
        bones, runs = np.nonzero(bad > threshold)
        if not len(bones):
            return
        i, j, k = rot._axes(order)
        turns = np.zeros((9, 3))
        turns[:, [i, k]] = np.stack(np.meshgrid((-1, 0, 1), (-1, 0, 1), indexing="ij"), -1).reshape(-1, 2)
        turns *= _TAU
        lengths = self.ends[runs] - self.starts[runs] + 1
        for n in np.unique(lengths).tolist():
            sel = np.flatnonzero(lengths == n)
            b, r = bones[sel], runs[sel]
            frames = self.starts[r][:, None] + np.arange(n)  # (P, n)
            base = x[:, b[:, None], frames]  # (3, P, n)
            other = base.copy()
            other[i] += np.pi
            other[j] = base[j] + rot._wrap(np.pi - 2.0 * base[j])  # the middle angle's turn nearest base
            other[k] += np.pi
            cand = np.concatenate(
                [c[..., None] + turns.T[:, None, None] for c in (base, other)], -1
            )  # (3, P, n, C)
            cost = _jump4(cand[:, :, 0], key_a[:, b, r][..., None])  # (P, C)
            back = np.empty(cand.shape[1:], dtype=np.intp)
            for f in range(1, n):
                total = cost[:, :, None] + _jump4(
                    cand[:, :, f, None, :], cand[:, :, f - 1, :, None]
                )  # (P, C, C)
                back[:, f] = np.argmin(total, axis=1)
                cost = np.take_along_axis(total, back[:, f, None, :], axis=1)[:, 0]
            cost = cost + _jump4(cand[:, :, -1], key_b[:, b, r][..., None])
            pick = np.argmin(cost, axis=1)  # (P,)
            rows = np.arange(len(sel))
            for f in range(n - 1, -1, -1):
                x[:, b, frames[:, f]] = cand[:, rows, f, pick]
                if f:
                    pick = back[rows, f, pick]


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
                euler[frames] = curve(EUCLID, E, keys, frames, seg, t).reshape(len(frames), -1, 3)
            return Interpolation("", ch, schedule, trans, _euler=euler)
        Q = euler_to_quats(ch.euler[keys], ch.orders)
        Q = rot.quat_continuous(Q, axis=0)
        qd = curve(SPHERE, Q, keys, frames, seg, t[:, None]) if len(frames) else np.zeros((0,) + Q.shape[1:])
        return Interpolation("", ch, schedule, trans, _dropped_quats=qd)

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
