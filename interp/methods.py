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

# --- the two spaces ---------------------------------------------------------------------


@dataclass(frozen=True)
class _Space:
    lerp: Callable  # (a, b, t) with t broadcastable to a[..., 0]
    log_at: Callable  # (p, q) -> tangent at p pointing to q
    exp_at: Callable  # (p, v) -> point
    is_sphere: bool


def _lerp(a, b, t):
    t = np.asarray(t, dtype=np.float64)[..., None]
    return a * (1.0 - t) + b * t


def _sphere_log_at(p, q):
    return rot.quat_log(rot.quat_multiply(rot.quat_conjugate(p), rot.quat_align(q, p)))


EUCLID = _Space(_lerp, lambda p, q: q - p, lambda p, v: p + v, False)
SPHERE = _Space(rot.slerp, _sphere_log_at, lambda p, v: rot.quat_multiply(p, rot.quat_exp(v)), True)


# --- curves on keys: P (K, ...) keys, x (K,) key frames; out at frames with (seg, t) -------


def _de_casteljau(lerp, p0, p1, p2, p3, t):
    """Cubic Bezier by three levels of ``lerp`` (slerp on the sphere)."""
    a, b, c = lerp(p0, p1, t), lerp(p1, p2, t), lerp(p2, p3, t)
    d, e = lerp(a, b, t), lerp(b, c, t)
    return lerp(d, e, t)


def linear_curve(sp: _Space, P, x, frames, seg, t):
    return sp.lerp(P[seg], P[seg + 1], t)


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
    return _de_casteljau(sp.lerp, P[seg], a[seg], b[seg + 1], P[seg + 1], t)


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
    return _de_casteljau(sp.lerp, P[seg], a[seg], b[seg], P[seg + 1], t)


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
        q = euler_to_quats(ch.euler, ch.orders)
        q[self.schedule.dropped] = self._dropped_quats
        return rot.quat_continuous(q, axis=0)

    def channels(self, *, full_3dof: bool = False) -> Channels:
        """As Euler channels (for AMC output).

        Quaternion results go back per bone to the Euler branch nearest the
        linear interpolation of the keys; a bone with fewer than 3 dofs keeps
        its absent dofs at 0 unless ``full_3dof`` (mocapPlayer's
        ``:FORCE-ALL-JOINTS-BE-3DOF`` output, where they may be written).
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
        near = np.radians(_linear_euler_dropped(ch, self.schedule))
        groups: dict[tuple, list[int]] = {}
        for b, order in enumerate(ch.orders):
            mask = tuple(bool(m) for m in ch.dof_mask[b])
            if full_3dof and sum(mask) > 1:  # a 0/1-dof bone's result stays exactly on its axis
                mask = (True, True, True)
            groups.setdefault((order, mask), []).append(b)
        # Bone-major component blocks (c, B, D): each group is a contiguous slab.
        qT = np.ascontiguousarray(self._dropped_quats.transpose(2, 1, 0))
        nT = np.ascontiguousarray(near.transpose(2, 1, 0))
        eT = np.empty(nT.shape)
        for (order, mask), idx in groups.items():
            sel = np.asarray(idx)
            qc, nc = tuple(qT[:, sel]), tuple(nT[:, sel])
            e = rot.euler_components(qc, order, dof_mask=np.array(mask), near=nc)
            for c in range(3):
                eT[c, sel] = e[c]
        euler_d = eT.transpose(2, 1, 0)
        out.euler[d] = np.degrees(euler_d)
        return out


def _dropped(schedule: KeySchedule):
    frames = np.flatnonzero(schedule.dropped)
    return frames, schedule.segment[frames], schedule.t[frames]


def _linear_euler_dropped(ch: Channels, schedule: KeySchedule) -> np.ndarray:
    frames, seg, t = _dropped(schedule)
    E = ch.euler[schedule.keys].reshape(schedule.n_keys, -1)  # (K, B*3): contiguous rows, fast lerp
    return linear_curve(EUCLID, E, schedule.keys, frames, seg, t).reshape(len(frames), -1, 3)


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
