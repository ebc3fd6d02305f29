"""Rotation math on whole arrays: Euler angles, quaternions, matrices.

Conventions (the same as Blender's):

* quaternions are ``(w, x, y, z)`` in the last axis;
* angles are radians, Euler angles always in the ``(x, y, z)`` slots;
* an order string names the axes in the order they are applied: ``"XYZ"``
  is ``R = Rz · Ry · Rx`` (x first), the six orders of :data:`ORDERS`;
* matrices act on column vectors, shape ``(..., 3, 3)``.
"""

from __future__ import annotations

import numpy as np

ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
_AXIS = {"X": 0, "Y": 1, "Z": 2}
_TAU = 2.0 * np.pi


def _axes(order: str) -> tuple[int, int, int]:
    try:
        axes = tuple(_AXIS[c] for c in order.upper())
    except KeyError:
        axes = ()
    if len(axes) != 3 or len(set(axes)) != 3:
        raise ValueError(f"not an Euler order: {order!r} (one of {', '.join(ORDERS)})")
    return axes  # type: ignore[return-value]


def _parity(i: int, j: int, k: int) -> float:
    """+1 for the cyclic orders (XYZ, YZX, ZXY), -1 for the others."""
    return 1.0 if (j - i) % 3 == 1 else -1.0


# --- quaternion algebra ---------------------------------------------------------------


def quat_multiply(a, b) -> np.ndarray:
    """Hamilton product ``a · b`` (apply ``b`` first), broadcasting."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    # Written per component (not np.stack of the four): ~2.5x faster on (F, B, 4) blocks.
    out[..., 0] = aw * bw - ax * bx - ay * by - az * bz
    out[..., 1] = aw * bx + ax * bw + ay * bz - az * by
    out[..., 2] = aw * by - ax * bz + ay * bw + az * bx
    out[..., 3] = aw * bz + ax * by - ay * bx + az * bw
    return out


def quat_conjugate(q) -> np.ndarray:
    """``(w, -x, -y, -z)``: the inverse of a unit quaternion."""
    q = np.array(q, dtype=np.float64)
    q[..., 1:] *= -1.0
    return q


def quat_normalize(q) -> np.ndarray:
    """Unit length along the last axis."""
    q = np.asarray(q, dtype=np.float64)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_dot(a, b) -> np.ndarray:
    return np.sum(np.asarray(a) * np.asarray(b), axis=-1)


def quat_align(q, ref) -> np.ndarray:
    """``q`` or ``-q``, whichever has ``q · ref ≥ 0`` (same rotation, shortest arc to ``ref``)."""
    q = np.asarray(q, dtype=np.float64)
    return np.where((quat_dot(q, ref) < 0.0)[..., None], -q, q)


def quat_continuous(q, axis: int = 0) -> np.ndarray:
    """Flip signs along ``axis`` so each quaternion has ``q_i · q_{i-1} ≥ 0``."""
    q = np.moveaxis(np.asarray(q, dtype=np.float64), axis, 0)
    if len(q) < 2:
        return np.moveaxis(q.copy(), 0, axis)
    a, b = q[1:], q[:-1]
    dot = a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2] + a[..., 3] * b[..., 3]
    flips = dot < 0.0
    sign = np.ones(q.shape[:-1])
    sign[1:] = np.where(np.cumsum(flips, axis=0) % 2 == 1, -1.0, 1.0)
    return np.moveaxis(q * sign[..., None], 0, axis)


def quat_angle(a, b) -> np.ndarray:
    """Rotation angle (radians, in ``[0, π]``) between unit quaternions, sign-agnostic."""
    d = quat_multiply(quat_conjugate(a), b)
    return 2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))


def quat_log(q) -> np.ndarray:
    """Log map of a unit quaternion: the vector ``θ·axis`` with ``q = (cos θ, sin θ · axis)``.

    ``θ`` is half the rotation angle; ``quat_exp(quat_log(q)) == q`` (sign kept).
    """
    q = np.asarray(q, dtype=np.float64)
    v = q[..., 1:]
    n = np.linalg.norm(v, axis=-1)
    theta = np.arctan2(n, q[..., 0])
    tiny = n < 1e-12
    w = np.where(q[..., 0] == 0.0, 1.0, q[..., 0])
    scale = np.where(tiny, 1.0 / w, theta / np.where(tiny, 1.0, n))
    return v * scale[..., None]


def quat_exp(v) -> np.ndarray:
    """Exp map: the unit quaternion ``(cos |v|, sin |v| · v/|v|)`` of a 3-vector ``v``."""
    v = np.asarray(v, dtype=np.float64)
    theta = np.linalg.norm(v, axis=-1)
    small = theta < 1e-8
    sinc = np.where(small, 1.0 - theta * theta / 6.0, np.sin(theta) / np.where(small, 1.0, theta))
    return np.concatenate((np.cos(theta)[..., None], v * sinc[..., None]), axis=-1)


def _dot4(a, b) -> np.ndarray:
    """``a · b`` over the last axis of length 4, summed as ``(a0 b0 + a2 b2) + (a1 b1 + a3 b3)``.

    The order of numpy's ``einsum("...i,...i->...")`` on contiguous (…, 4)
    blocks (two-lane SIMD), written out: the same values, without einsum.
    """
    return (a[..., 0] * b[..., 0] + a[..., 2] * b[..., 2]) + (a[..., 1] * b[..., 1] + a[..., 3] * b[..., 3])


def slerp_angles(d, *, shortest: bool = True) -> tuple:
    """The ``t``-independent part of :func:`slerp` from the dot products ``d = q0 · q1``.

    Returns ``(theta, sin_theta, small, negative)``: ``sin_theta`` is 1 where
    ``small`` (the lerp fallback), ``negative`` the ``d < 0`` mask (None when
    not ``shortest``).  Computed once per key pair, gathered per frame.
    """
    ad = np.minimum(np.abs(d), 1.0) if shortest else np.clip(d, -1.0, 1.0)
    theta = np.arccos(ad)
    s = np.subtract(1.0, ad)
    s *= np.add(1.0, ad)
    s = np.sqrt(s)  # sin θ = sqrt((1 - ad)(1 + ad)), consistent with θ also for tiny angles
    small = s < 1e-10
    if small.any():
        if np.ndim(s):
            np.copyto(s, 1.0, where=small)  # s is fresh: in place, faster than np.where
        else:
            s = np.where(small, 1.0, s)
    return theta, s, small, (d < 0.0) if shortest else None


def slerp_weights(theta, sin_theta, small, negative, t) -> tuple:
    """Weights ``(w0, w1)`` of :func:`slerp` (``out = w0 q0 + w1 q1``) from :func:`slerp_angles`."""
    t = np.asarray(t, dtype=np.float64)
    w0 = np.sin((1.0 - t) * theta)
    w0 /= sin_theta
    w1 = np.sin(t * theta)
    w1 /= sin_theta
    # Masked copies into the fresh weights where they have the shape of the result (much faster than
    # np.where, or a masked ufunc); np.where for scalars and weights broadcast beyond the angles.
    in_place = isinstance(w1, np.ndarray) and w1.shape == np.shape(small)
    if small.any():
        # Inside the fallback the two inputs agree to ~1e-10: lerp is unit to ~1e-20.
        if in_place:
            np.copyto(w0, 1.0 - t, where=small)
            np.copyto(w1, t, where=small)
        else:
            w0 = np.where(small, 1.0 - t, w0)
            w1 = np.where(small, t, w1)
    if negative is not None and negative.any():
        if in_place:
            np.copyto(w1, -w1, where=negative)
        else:
            w1 = np.where(negative, -w1, w1)
    return w0, w1


def dot_planes(a, b) -> np.ndarray:
    """:func:`_dot4` of quaternions given as component planes ``(4, ...)`` (the same sum order)."""
    p = np.multiply(a, b)
    return (p[0] + p[2]) + (p[1] + p[3])


def combine_planes(q0, q1, w0, w1) -> np.ndarray:
    """``w0 q0 + w1 q1`` on component planes: ``q0``/``q1`` ``(4, ...)`` arrays, the result ``(4, ...)``."""
    out = np.multiply(q0, w0)
    out += np.multiply(q1, w1)
    return out


def slerp_planes(q0, q1, t, *, shortest: bool = True) -> np.ndarray:
    """:func:`slerp` of quaternions given as component planes ``(4, ...)``; the result ``(4, ...)``."""
    angles = slerp_angles(dot_planes(q0, q1), shortest=shortest)
    return combine_planes(q0, q1, *slerp_weights(*angles, t))


def slerp(q0, q1, t, *, shortest: bool = True) -> np.ndarray:
    """Shortest-arc spherical interpolation, broadcasting ``t`` over the leading axes.

    ``q1`` is aligned to ``q0`` first (``q ≡ -q``); ``t`` outside ``[0, 1]``
    extrapolates along the same great circle (``t = 2`` is Shoemake's *double*).
    Near-identical inputs (``sin θ ≈ 0``) use normalised lerp.  ``shortest=False``
    keeps the 4-D great arc between the given signs (Shoemake's squad needs it).
    """
    q0 = np.asarray(q0, dtype=np.float64)
    q1 = np.asarray(q1, dtype=np.float64)
    angles = slerp_angles(_dot4(q0, q1), shortest=shortest)
    planes = combine_planes(np.moveaxis(q0, -1, 0), np.moveaxis(q1, -1, 0), *slerp_weights(*angles, t))
    return np.moveaxis(planes, 0, -1)


# --- conversions ----------------------------------------------------------------------


def _axis_quat(angle, axis: int) -> np.ndarray:
    half = 0.5 * np.asarray(angle, dtype=np.float64)
    q = np.zeros(half.shape + (4,))
    q[..., 0] = np.cos(half)
    q[..., 1 + axis] = np.sin(half)
    return q


def euler_to_quat(angles, order: str = "XYZ") -> np.ndarray:
    """Euler angles ``(..., 3)`` (radians, x y z slots) to unit quaternions ``(..., 4)``."""
    angles = np.asarray(angles, dtype=np.float64)
    i, j, k = _axes(order)
    q = quat_multiply(_axis_quat(angles[..., j], j), _axis_quat(angles[..., i], i))
    return quat_multiply(_axis_quat(angles[..., k], k), q)


def _axis_matrix(angle, axis: int) -> np.ndarray:
    angle = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    m = np.zeros(angle.shape + (3, 3))
    a, b = (axis + 1) % 3, (axis + 2) % 3
    m[..., axis, axis] = 1.0
    m[..., a, a] = c
    m[..., b, b] = c
    m[..., a, b] = -s
    m[..., b, a] = s
    return m


def euler_to_matrix(angles, order: str = "XYZ") -> np.ndarray:
    """Euler angles ``(..., 3)`` (radians, x y z slots) to rotation matrices ``(..., 3, 3)``."""
    angles = np.asarray(angles, dtype=np.float64)
    i, j, k = _axes(order)
    return _axis_matrix(angles[..., k], k) @ _axis_matrix(angles[..., j], j) @ _axis_matrix(angles[..., i], i)


def quat_to_matrix(q) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` to rotation matrices ``(..., 3, 3)``."""
    q = np.asarray(q, dtype=np.float64)
    w, x, y, z = np.moveaxis(q, -1, 0)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    m = np.empty(q.shape[:-1] + (3, 3))
    m[..., 0, 0] = 1.0 - 2.0 * (yy + zz)
    m[..., 0, 1] = 2.0 * (xy - wz)
    m[..., 0, 2] = 2.0 * (xz + wy)
    m[..., 1, 0] = 2.0 * (xy + wz)
    m[..., 1, 1] = 1.0 - 2.0 * (xx + zz)
    m[..., 1, 2] = 2.0 * (yz - wx)
    m[..., 2, 0] = 2.0 * (xz - wy)
    m[..., 2, 1] = 2.0 * (yz + wx)
    m[..., 2, 2] = 1.0 - 2.0 * (xx + yy)
    return m


def matrix_to_quat(m) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` to unit quaternions with ``w ≥ 0`` (Shepperd's method)."""
    m = np.asarray(m, dtype=np.float64)
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    d = np.stack(
        (1.0 + m00 + m11 + m22, 1.0 + m00 - m11 - m22, 1.0 - m00 + m11 - m22, 1.0 - m00 - m11 + m22), -1
    )
    best = np.argmax(d, axis=-1)
    r = 0.5 * np.sqrt(np.maximum(np.take_along_axis(d, best[..., None], -1)[..., 0], 1e-300))
    f = 0.25 / r
    a21, a12 = m[..., 2, 1], m[..., 1, 2]
    a02, a20 = m[..., 0, 2], m[..., 2, 0]
    a10, a01 = m[..., 1, 0], m[..., 0, 1]
    cand = np.stack(
        (
            np.stack((r, (a21 - a12) * f, (a02 - a20) * f, (a10 - a01) * f), -1),
            np.stack(((a21 - a12) * f, r, (a01 + a10) * f, (a02 + a20) * f), -1),
            np.stack(((a02 - a20) * f, (a01 + a10) * f, r, (a12 + a21) * f), -1),
            np.stack(((a10 - a01) * f, (a02 + a20) * f, (a12 + a21) * f, r), -1),
        ),
        -2,
    )
    q = np.take_along_axis(cand, best[..., None, None], -2)[..., 0, :]
    q = np.where((q[..., :1] < 0.0), -q, q)
    return quat_normalize(q)


def _nearest_turn(angle, near) -> np.ndarray:
    """``angle + 2πk`` nearest to ``near``."""
    return near + _wrap(angle - near)


def _wrap(angle) -> np.ndarray:
    """Into ``[-π, π]`` (by whole turns)."""
    return angle - _TAU * np.round(angle / _TAU)


def quat_to_euler(q, order: str = "XYZ", *, dof_mask=None, near=None) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` to Euler angles ``(..., 3)`` (radians, x y z slots).

    ``dof_mask`` ``(3,)`` bool (rx, ry, rz present) restricts the result to the
    rotations a bone can express, absent angles exactly 0: one dof gives the
    twist angle about that axis, two dofs the two-angle decomposition in
    ``order`` (the closest such rotation when ``q`` has a component outside).
    ``near`` ``(..., 3)`` radians picks the branch and the ``2π`` multiples
    nearest a reference (continuity); without it angles are principal.
    """
    q = np.asarray(q, dtype=np.float64)
    qc = tuple(np.ascontiguousarray(q[..., c]) for c in range(4))  # contiguous components: faster
    if near is not None:
        near = np.broadcast_to(np.asarray(near, dtype=np.float64), q.shape[:-1] + (3,))
        near = tuple(np.ascontiguousarray(near[..., c]) for c in range(3))
    return np.stack(euler_components(qc, order, dof_mask=dof_mask, near=near), axis=-1)


def euler_components(qc, order: str, *, dof_mask=None, near=None) -> tuple:
    """:func:`quat_to_euler` on component arrays: ``qc = (w, x, y, z)``, ``near = (x, y, z)`` or None.

    Returns ``(x, y, z)`` angle arrays; the fast path for big contiguous blocks.
    """
    mask = np.ones(3, dtype=bool) if dof_mask is None else np.asarray(dof_mask, dtype=bool)
    axes = [a for a in _axes(order) if mask[a]]
    if len(axes) == 3:
        return _euler3(qc, order, near)
    out = [np.zeros(qc[0].shape) for _ in range(3)]
    if len(axes) == 1:
        (a,) = axes
        angle = _wrap(2.0 * np.arctan2(qc[1 + a], qc[0]))
        out[a] = angle if near is None else _nearest_turn(angle, near[a])
    elif len(axes) == 2:
        a, b = axes  # R = Rb(β) · Ra(α), a applied first
        c = 3 - a - b
        sgn = 1.0 if (b - a) % 3 == 1 else -1.0  # e_a × e_b = sgn · e_c
        # R e_a = cos β e_a + sin β (e_b × e_a) = cos β e_a - sgn sin β e_c
        beta = np.arctan2(-sgn * _entry(qc, c, a), _entry(qc, a, a))
        # Rᵀ e_b = cos α e_b - sin α (e_a × e_b)  ->  (Rᵀe_b)·e_c = -sgn sin α
        alpha = np.arctan2(-sgn * _entry(qc, b, c), _entry(qc, b, b))
        if near is not None:
            alpha = _nearest_turn(alpha, near[a])
            beta = _nearest_turn(beta, near[b])
        out[a], out[b] = alpha, beta
    return tuple(out)


def euler_continuous(principal, starts, start_values, order: str | None = None) -> np.ndarray:
    """Euler angles along the last axis, each the representation nearest the one before.

    ``principal`` ``(3, ..., D)``: one Euler representation (x, y, z) per
    sample (e.g. :func:`euler_components` without ``near``), radians.  The
    samples form runs beginning at the indices ``starts`` (increasing, the
    first 0); the sample before a run's first one is ``start_values``
    ``(3, ..., S)``.  Every sample gets the representation of its rotation
    nearest (sum of squared differences) the previous output: whole turns per
    angle, and with ``order`` (3-dof bones) also the other branch
    ``(α + π, π - β, γ + π)``.  The same result as a loop calling
    :func:`euler_components` with ``near`` the previous output, without the
    loop: branch and turn moves are isometries, so the move from one sample
    to the next does not depend on the representation of the previous one —
    the branch is a running parity, the turns a running sum.
    """
    P = np.asarray(principal, dtype=np.float64)
    starts = np.asarray(starts, dtype=np.intp)

    def minus_previous(values, base):  # values - (base shifted by one, start_values at the starts)
        out = np.empty(values.shape)
        np.subtract(values[..., 1:], base[..., :-1], out=out[..., 1:])
        out[..., starts] = values[..., starts] - start_values
        return out

    def run_sum(v):  # in place: running sum restarting at every run (whole numbers: exact)
        v[..., starts[1:]] -= np.add.reduceat(v, starts, axis=-1)[..., :-1]
        return np.cumsum(v, axis=-1, out=v)

    def wrapped_square_sum(x):  # sum over the angles of _wrap(x) ** 2 (x is consumed)
        turns = x / _TAU
        np.round(turns, out=turns)
        turns *= _TAU
        np.subtract(x, turns, out=x)
        x *= x
        return x[0] + x[1] + x[2]

    if order is not None:
        i, j, k = _axes(order)
        flip = P.copy()
        flip[i] += np.pi
        np.subtract(np.pi, P[j], out=flip[j])
        flip[k] += np.pi
        d1 = wrapped_square_sum(minus_previous(P, P))
        d2 = wrapped_square_sum(minus_previous(flip, P))
        change = d2 < d1
        if change.any():
            parity = run_sum(change.astype(np.int64))
            parity &= 1
            np.copyto(flip, P, where=~parity.astype(bool))  # flip where the parity is odd, else P
            P = flip
    steps = minus_previous(P, P)
    steps /= _TAU
    np.round(steps, out=steps)
    np.negative(steps, out=steps)
    steps = run_sum(steps)
    steps *= _TAU
    steps += P
    return steps


def _entry(qc, r: int, c: int) -> np.ndarray:
    """One entry ``R[r, c]`` of the matrices of unit quaternions given as components ``(w, x, y, z)``."""
    if r == c:
        a, b = (r + 1) % 3, (r + 2) % 3
        return 1.0 - 2.0 * (qc[1 + a] * qc[1 + a] + qc[1 + b] * qc[1 + b])
    rc, wq = qc[1 + r] * qc[1 + c], qc[0] * qc[1 + (3 - r - c)]
    # 2 (rc + sign w q), sign = ±1 by a subtraction or an addition: the same values, one product less.
    return 2.0 * (rc - wq if (c - r) % 3 == 1 else rc + wq)


def _half_turn(r):
    """``wrap(r + π)`` for ``r`` already in ``[-π, π]``."""
    r = r + np.pi
    return np.where(r > np.pi, r - _TAU, r)


def _euler3(qc, order: str, near) -> tuple:
    i, j, k = _axes(order)
    s = _parity(i, j, k)

    def times_s(x):  # s · x (s = ±1), exactly
        return x if s > 0 else -x

    m_ii, m_ji = _entry(qc, i, i), _entry(qc, j, i)
    cy = np.hypot(m_ii, m_ji)
    beta = np.arctan2(-times_s(_entry(qc, k, i)), cy)
    alpha = np.arctan2(times_s(_entry(qc, k, j)), _entry(qc, k, k))
    gamma = np.arctan2(times_s(m_ji), m_ii)
    locked = cy < 1e-9
    if np.any(locked):  # gimbal lock: only alpha ± gamma is defined, put it all in alpha
        alpha = np.where(locked, np.arctan2(-times_s(_entry(qc, j, k)), _entry(qc, j, j)), alpha)
        gamma = np.where(locked, 0.0, gamma)
    out = [None, None, None]
    if near is None:
        out[i], out[j], out[k] = alpha, beta, gamma
        return tuple(out)
    ni, nj, nk = near[i], near[j], near[k]
    # Residuals (mod 2π) of both branches: (α, β, γ) and (α + π, π - β, γ + π).
    r1 = (_wrap(alpha - ni), _wrap(beta - nj), _wrap(gamma - nk))
    r2 = (_half_turn(r1[0]), _wrap(np.pi - beta - nj), _half_turn(r1[2]))
    pick = r2[0] * r2[0] + r2[1] * r2[1] + r2[2] * r2[2] < r1[0] * r1[0] + r1[1] * r1[1] + r1[2] * r1[2]
    for axis, n, a1, a2 in zip((i, j, k), (ni, nj, nk), r1, r2, strict=True):
        out[axis] = n + np.where(pick, a2, a1)
    return tuple(out)
