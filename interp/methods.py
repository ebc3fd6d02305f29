"""Interpolators: rebuild the dropped frames of a clip from its keys.

Every method is a record of the registry (:data:`METHODS`, keyed by id)
carrying its rotation curve and its root translation curve.  A curve is
built from the key times and values, then called at frames, like scipy's
interpolators: ``BezierCurve(key_times, key_values, SPHERE)(frames)``.  The
four classic methods follow ``docs/interpolation-spec.md`` to the letter
(control points in key-index space, De Casteljau with three levels, raw
unwrapped Euler values); the others are better schemes beyond them.  Key
frames and copied frames are never touched: the output holds the input's
own values there.

Each curve is written once for two spaces: R^n (lerp, difference, sum) and
unit quaternions (shortest-arc slerp, ``log(p⁻¹q)``, ``p·exp(v)``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from . import euler as euler_angles
from . import rotations as rot
from .channels import Channels, euler_to_quats
from .keyframes import KeySchedule

# --- the two spaces ---------------------------------------------------------------------


@dataclass(frozen=True)
class Space:
    """Where a curve's values live: the operations the curves are written with."""

    name: str
    is_sphere: bool

    def lerp(self, a, b, t, shortest: bool = True):
        """``a → b`` at ``t`` (broadcast over the leading axes of the values); slerp on the sphere.

        ``shortest=False`` keeps the 4-D great arc between the given signs (squad).
        """
        if self.is_sphere:
            return rot.slerp(a, b, t, shortest=shortest)
        return a * (1.0 - t) + b * t

    def log_at(self, p, q):
        """The tangent at ``p`` pointing to ``q``."""
        if self.is_sphere:
            return rot.quat_log(rot.quat_multiply(rot.quat_conjugate(p), rot.quat_align(q, p)))
        return q - p

    def exp_at(self, p, v):
        """The point reached from ``p`` along the tangent ``v``."""
        if self.is_sphere:
            return rot.quat_multiply(p, rot.quat_exp(v))
        return p + v

    def arcs(self, a, b, shortest: bool = True):
        """``a[i] → b[i]`` evaluated as ``arcs(index, t)``: ``lerp(a[index], b[index], t)``, the same
        values, with the sphere's arc angles computed once per pair (:class:`rotations.Arcs`)."""
        if self.is_sphere:
            return rot.Arcs(a, b, shortest=shortest)
        return lambda index, t: a[index] * (1.0 - t) + b[index] * t

    def per_frame(self, t, values):
        """``t`` ``(D,)`` shaped to broadcast over values ``(D, ..., n)`` (the last axis a point's)."""
        return np.reshape(t, (-1,) + (1,) * (np.ndim(values) - 2 if self.is_sphere else np.ndim(values) - 1))


EUCLID = Space("euclid", False)
SPHERE = Space("sphere", True)


# --- curves -----------------------------------------------------------------------------


class Curve:
    """A curve through keys: built from key times ``(K,)`` and values ``(K, ...)``, called at frames.

    Values at the frames ``(D, ...)``; between keys ``n`` and ``n + 1`` a
    frame has ``t = (frame − x_n) / (x_{n+1} − x_n)`` (the schedule's).  On the
    sphere the values are quaternions ``(K, ..., 4)``, made sign-continuous
    along the keys.
    """

    def __init__(self, key_times, key_values, space: Space = EUCLID):
        self.x = np.asarray(key_times)
        values = np.asarray(key_values, dtype=np.float64)
        self.P = rot.quat_continuous(values, axis=0) if space.is_sphere else values
        self.space = space

    def __call__(self, frames):
        frames = np.asarray(frames)
        x = self.x
        seg = np.clip(np.searchsorted(x, frames, side="right") - 1, 0, len(x) - 2)
        start = x[seg]
        t = np.clip((frames - start) / (x[seg + 1] - start), 0.0, 1.0)
        return self.evaluate(frames, seg, t)

    def evaluate(self, frames, seg, t):
        raise NotImplementedError


class LinearCurve(Curve):
    """Lerp (slerp) from key to key."""

    def evaluate(self, frames, seg, t):
        sp, P = self.space, self.P
        return self._arcs(seg, sp.per_frame(t, P))

    @cached_property
    def _arcs(self):
        return self.space.arcs(self.P[:-1], self.P[1:])


def _de_casteljau(sp: Space, p0, p1, p2, p3, t):
    """Cubic Bezier by three levels of ``lerp`` (slerp on the sphere)."""
    a, b, c = sp.lerp(p0, p1, t), sp.lerp(p1, p2, t), sp.lerp(p2, p3, t)
    return sp.lerp(sp.lerp(a, b, t), sp.lerp(b, c, t), t)


def _segment_arcs(sp: Space, p0, p1, p2, p3):
    """De Casteljau's first level ``p0 → p1``, ``p1 → p2``, ``p2 → p3`` as arcs (per-segment points)."""
    return sp.arcs(p0, p1), sp.arcs(p1, p2), sp.arcs(p2, p3)


def bezier_controls(sp: Space, P):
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


class _CubicSegments(Curve):
    """A cubic Bezier per segment, De Casteljau on ``(p_n, after_n, before_n, p_{n+1})``; subclasses set
    the inner controls ``after`` and ``before`` (one per segment)."""

    after: np.ndarray
    before: np.ndarray

    def evaluate(self, frames, seg, t):
        t = self.space.per_frame(t, self.P)
        a, b, c = (arc(seg, t) for arc in self._first)
        return self.space.lerp(self.space.lerp(a, b, t), self.space.lerp(b, c, t), t)

    @cached_property
    def _first(self):  # De Casteljau's first level, one arc per segment
        P = self.P
        return _segment_arcs(self.space, P[:-1], self.after, self.before, P[1:])


class BezierCurve(_CubicSegments):
    """The spec's cubic Bezier: segment ``n`` is De Casteljau on ``(p_n, a_n, b_{n+1}, p_{n+1})``."""

    def __init__(self, key_times, key_values, space: Space = EUCLID):
        super().__init__(key_times, key_values, space)
        self.a, self.b = bezier_controls(space, self.P)
        self.after, self.before = self.a[:-1], self.b[1:]


class SquadCurve(Curve):
    """Shoemake's squad: ``slerp(slerp(q_i, q_{i+1}, t), slerp(s_i, s_{i+1}, t), 2t(1-t))``."""

    def __init__(self, key_times, key_values, space: Space = EUCLID):
        super().__init__(key_times, key_values, space)
        P, sp = self.P, space
        self.s = P.copy()
        cur = P[1:-1]
        self.s[1:-1] = sp.exp_at(cur, -0.25 * (sp.log_at(cur, P[2:]) + sp.log_at(cur, P[:-2])))

    def evaluate(self, frames, seg, t):
        sp, P = self.space, self.P
        t = sp.per_frame(t, P)
        q, r = (arc(seg, t) for arc in self._arcs)
        return sp.lerp(q, r, 2.0 * t * (1.0 - t), shortest=False)

    @cached_property
    def _arcs(self):  # key to key and control to control, one arc per segment
        P, s, sp = self.P, self.s, self.space
        return sp.arcs(P[:-1], P[1:], shortest=False), sp.arcs(s[:-1], s[1:], shortest=False)


class CatmullRomCurve(_CubicSegments):
    """Catmull-Rom through the keys at their frame times (log-map tangents, chord tangents at the
    ends), as a cubic Bezier (spherical on the sphere)."""

    def __init__(self, key_times, key_values, space: Space = EUCLID):
        super().__init__(key_times, key_values, space)
        P, sp = self.P, space
        x = self.x.astype(np.float64)
        h = np.diff(x)  # (K-1,)
        shape = (-1,) + (1,) * (P.ndim - 1)
        fwd = sp.log_at(P[:-1], P[1:])  # chord n -> n+1, in the tangent space at n
        back = sp.log_at(P[1:], P[:-1])  # chord n+1 -> n, at n+1
        tangent = np.empty((len(P),) + fwd.shape[1:])
        tangent[1:-1] = (fwd[1:] - back[:-1]) / (x[2:] - x[:-2]).reshape(shape)
        tangent[0] = fwd[0] / h[0]
        tangent[-1] = -back[-1] / h[-1]
        self.after = sp.exp_at(P[:-1], tangent[:-1] * (h / 3.0).reshape(shape))  # after key n
        self.before = sp.exp_at(P[1:], -tangent[1:] * (h / 3.0).reshape(shape))  # before key n+1


class NaturalCubicCurve(Curve):
    """C2 natural cubic spline through the keys at their frame times, component-wise (renormalised
    on the sphere)."""

    def __init__(self, key_times, key_values, space: Space = EUCLID):
        super().__init__(key_times, key_values, space)
        P = self.P
        x = self.x.astype(np.float64)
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
        self.M = M.reshape(P.shape)

    def evaluate(self, frames, seg, t):
        P, M = self.P, self.M
        x = self.x.astype(np.float64)
        xf = np.asarray(frames, dtype=np.float64)
        shape = (-1,) + (1,) * (P.ndim - 1)
        hs, A, B = (
            (x[seg + 1] - x[seg]).reshape(shape),
            (x[seg + 1] - xf).reshape(shape),
            (xf - x[seg]).reshape(shape),
        )
        Mi, Mj, Yi, Yj = M[seg], M[seg + 1], P[seg], P[seg + 1]
        out = (
            (Mi * A**3 + Mj * B**3) / (6.0 * hs)
            + (Yi / hs - Mi * hs / 6.0) * A
            + (Yj / hs - Mj * hs / 6.0) * B
        )
        return rot.quat_normalize(out) if self.space.is_sphere else out


# --- methods ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Method:
    """One interpolator of the registry: its curves and the space its rotations are interpolated in."""

    id: str
    label: str
    description: str
    curve: type[Curve]  # the rotation curve
    root_curve: type[Curve]  # the root translation's (in R³)
    rotation_space: str  # "euler" (raw angles in R³) or "quaternion" (the unit sphere)
    fallback: str | None = None  # the method used with fewer than 3 keys

    @property
    def rotation(self) -> str:
        """``rotation_space`` (the name callers compare)."""
        return self.rotation_space

    def resolved(self, n_keys: int) -> Method:
        """The method that runs on ``n_keys`` keys: this one, or its fallback below 3 keys."""
        return METHODS[self.fallback] if self.fallback is not None and n_keys < 3 else self


#: Dropped frames per block (whole runs of frames between two keys): a block's rotations and their
#: Euler angles are computed together, so the working arrays stay this size, not the clip's.
BLOCK = 2048
_ALL = slice(None)


def blocks(seg, size: int | None = None) -> list[slice]:
    """Slices of the dropped frames (their segments ``seg`` ``(D,)``, increasing) into blocks of whole
    runs: each holds the runs starting in ``size`` (default :data:`BLOCK`) consecutive dropped frames."""
    size = BLOCK if size is None else size
    firsts = np.flatnonzero(np.diff(seg, prepend=-1))
    cuts = firsts[np.flatnonzero(np.diff(firsts // size, prepend=-1))]
    bounds = np.append(cuts, len(seg)).tolist()
    return [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


@dataclass
class Interpolation:
    """The result of one method on one clip: rotations, translation, Euler on demand.

    A quaternion method keeps its rotation curve (``_curve``) and evaluates it on the dropped
    frames when asked, a block at a time for the Euler channels; ``_dropped_quats`` holds them
    when they come from elsewhere (a baseline).
    """

    method: str
    source: Channels
    schedule: KeySchedule
    translation: np.ndarray  # (F, 3)
    _euler: np.ndarray | None = None  # (F, B, 3) degrees, Euler methods
    _dropped_quats: np.ndarray | None = None  # (D, B, 4), quaternion methods
    _curve: Curve | None = None  # quaternion methods: the rotation curve, called at dropped frames

    @property
    def dropped_quats(self) -> np.ndarray:
        """The rotations ``(D, B, 4)`` of all dropped frames, as the method computed them."""
        return self._dropped()

    def _dropped(self, part: slice = _ALL) -> np.ndarray:
        """The rotations ``(d, B, 4)`` of the dropped frames ``part`` (slice of the dropped frames); all
        of them are kept once computed (the rotations and then the Euler channels evaluate it once)."""
        if self._dropped_quats is None:
            frames = np.flatnonzero(self.schedule.dropped)
            if part is not _ALL:
                return self._curve(frames[part])
            self._dropped_quats = self._curve(frames)
        return self._dropped_quats[part]

    def dropped_rotations(self, part: slice = _ALL) -> np.ndarray:
        """Local rotations ``(d, B, 4)`` of the dropped frames ``part`` (a slice of the dropped frames),
        up to each quaternion's sign (:attr:`rotations` makes them continuous); nothing kept."""
        if self._euler is None:
            return self._dropped(part)
        frames = np.flatnonzero(self.schedule.dropped)[part]
        return euler_to_quats(self._euler[frames], self.source.orders)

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
        q[d] = self._dropped()
        return rot.quat_continuous(q, axis=0)

    def channels(self, *, full_3dof: bool = False) -> Channels:
        """As Euler channels (for AMC output): keys and copied frames the input's values.

        Quaternion results go back to Euler angles continuous with the keys
        (:func:`interp.euler.refill`).  A bone with fewer than 3 dofs keeps its
        absent dofs at 0 unless ``full_3dof`` (mocapPlayer's
        ``:FORCE-ALL-JOINTS-BE-3DOF`` output, where a 2-dof bone's result may
        use all three); a 1-dof bone's result stays on its axis anyway.
        """
        ch = self.source
        if self._euler is not None:
            return replace(ch, euler=self._euler, translation=self.translation)
        s = self.schedule
        euler = ch.euler.copy()
        if s.dropped.any():
            mask = ch.dof_mask.copy()
            if full_3dof:
                mask[mask.sum(axis=1) > 1] = True
            keys = np.radians(ch.euler[s.keys])
            frames = np.flatnonzero(s.dropped)
            seg = s.segment[frames]
            for part in blocks(seg):
                dropped = euler_angles.refill_runs(
                    self._dropped(part),
                    seg[part],
                    keys,
                    ch.orders,
                    mask,
                    capture=np.radians(ch.euler[frames[part]]),
                )
                euler[frames[part]] = np.degrees(dropped)
        return replace(ch, euler=euler, translation=self.translation)


def _compute(method: Method, ch: Channels, schedule: KeySchedule) -> Interpolation:
    frames = np.flatnonzero(schedule.dropped)
    keys = schedule.keys
    trans = ch.translation.copy()
    if not len(frames):
        if method.rotation_space == "euler":
            return Interpolation(method.id, ch, schedule, trans, _euler=ch.euler.copy())
        return Interpolation(method.id, ch, schedule, trans, _dropped_quats=np.zeros((0, ch.n_bones, 4)))
    trans[frames] = method.root_curve(keys, ch.translation[keys], EUCLID)(frames)
    if method.rotation_space == "euler":
        euler = ch.euler.copy()
        curve = method.curve(keys, ch.euler[keys], EUCLID)
        for part in blocks(schedule.segment[frames]):
            euler[frames[part]] = curve(frames[part])
        return Interpolation(method.id, ch, schedule, trans, _euler=euler)
    curve = method.curve(keys, euler_to_quats(ch.euler[keys], ch.orders), SPHERE)
    return Interpolation(method.id, ch, schedule, trans, _curve=curve)


METHODS: dict[str, Method] = {
    m.id: m
    for m in (
        Method(
            "LINEAR_EULER",
            "Linear Euler",
            "Per-channel linear interpolation of the raw Euler angles; root translation linear.",
            LinearCurve,
            LinearCurve,
            "euler",
        ),
        Method(
            "BEZIER_EULER",
            "Bezier Euler",
            "Cubic Bezier (spec control points, De Casteljau) on the raw Euler angles; root translation "
            "the same Bezier (uniform Catmull-Rom).",
            BezierCurve,
            BezierCurve,
            "euler",
            "LINEAR_EULER",
        ),
        Method(
            "SLERP",
            "SLERP",
            "Shortest-arc spherical linear interpolation of the key quaternions; root translation linear.",
            LinearCurve,
            LinearCurve,
            "quaternion",
        ),
        Method(
            "BEZIER_SLERP",
            "Bezier SLERP",
            "Spherical Bezier (spec control points, De Casteljau with slerp); root translation Bezier.",
            BezierCurve,
            BezierCurve,
            "quaternion",
            "SLERP",
        ),
        Method(
            "SQUAD",
            "Squad",
            "Shoemake's spherical quadrangle interpolation; root translation its Euclidean twin "
            "(Catmull-Rom tangents, chord tangents at the ends).",
            SquadCurve,
            SquadCurve,
            "quaternion",
            "SLERP",
        ),
        Method(
            "CATMULL_ROM_QUAT",
            "Catmull-Rom quaternion",
            "Catmull-Rom on sign-aligned quaternions (log-map tangents at the key times, chord end "
            "tangents), spherical Bezier; root translation Catmull-Rom.",
            CatmullRomCurve,
            CatmullRomCurve,
            "quaternion",
            "SLERP",
        ),
        Method(
            "CUBIC_QUAT",
            "Natural cubic quaternion",
            "C2 natural cubic spline on sign-aligned quaternion components, renormalised; root "
            "translation natural cubic spline.",
            NaturalCubicCurve,
            NaturalCubicCurve,
            "quaternion",
            "SLERP",
        ),
    )
}


def get_method(name: str) -> Method:
    """A method by id, case-insensitive (``"bezier_slerp"`` is ``BEZIER_SLERP``)."""
    try:
        return METHODS[name.upper()]
    except KeyError:
        raise KeyError(f"unknown method {name!r} (one of {', '.join(m.lower() for m in METHODS)})") from None


def run(channels: Channels, schedule: KeySchedule, method_id: str) -> Interpolation:
    """Interpolate the dropped frames of ``channels`` with one method (its fallback below 3 keys)."""
    if schedule.n_frames != channels.n_frames:
        raise ValueError(f"schedule has {schedule.n_frames} frames, channels {channels.n_frames}")
    method = get_method(method_id)
    result = _compute(method.resolved(schedule.n_keys), channels, schedule)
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
