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


def axes(order: str) -> tuple[int, int, int]:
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
    return q / np.sqrt(quat_dot(q, q))[..., None]


def quat_dot(a, b) -> np.ndarray:
    """``np.sum(a * b, axis=-1)`` of quaternions, the same sum written out (numpy reduces a short
    last axis slowly)."""
    a, b = np.asarray(a), np.asarray(b)
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2] + a[..., 3] * b[..., 3]


def quat_align(q, ref) -> np.ndarray:
    """``q`` or ``-q``, whichever has ``q · ref ≥ 0`` (same rotation, shortest arc to ``ref``)."""
    q = np.asarray(q, dtype=np.float64)
    return np.where((quat_dot(q, ref) < 0.0)[..., None], -q, q)


def quat_continuous(q, axis: int = 0, *, in_place: bool = False) -> np.ndarray:
    """Flip signs along ``axis`` so each quaternion has ``q_i · q_{i-1} ≥ 0`` (``in_place``: in ``q``, a
    float64 array the caller owns, instead of a copy)."""
    q = np.moveaxis(np.asarray(q, dtype=np.float64), axis, 0)
    if len(q) < 2:
        return np.moveaxis(q if in_place else q.copy(), 0, axis)
    a, b = q[1:], q[:-1]
    dot = a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2] + a[..., 3] * b[..., 3]
    flips = dot < 0.0
    sign = np.ones(q.shape[:-1])
    sign[1:] = np.where(np.cumsum(flips, axis=0) % 2 == 1, -1.0, 1.0)
    if in_place:
        q *= sign[..., None]
        return np.moveaxis(q, 0, axis)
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


def slerp(q0, q1, t, *, shortest: bool = True) -> np.ndarray:
    """Shortest-arc spherical interpolation, broadcasting ``t`` over the leading axes.

    ``q1`` is aligned to ``q0`` first (``q ≡ -q``); ``t`` outside ``[0, 1]``
    extrapolates along the same great circle (``t = 2`` is Shoemake's *double*).
    Near-identical inputs (``sin θ ≈ 0``) use lerp, unit there to rounding.
    ``shortest=False`` keeps the 4-D great arc between the given signs
    (Shoemake's squad needs it).
    """
    q0 = np.asarray(q0, dtype=np.float64)
    q1 = np.asarray(q1, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    d = quat_dot(q0, q1)
    cos = np.minimum(np.abs(d), 1.0) if shortest else np.clip(d, -1.0, 1.0)
    theta = np.arccos(cos)
    sin = np.sqrt((1.0 - cos) * (1.0 + cos))  # sin θ, consistent with θ also for tiny angles
    small = sin < 1e-10
    sin = np.where(small, 1.0, sin)
    w0 = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / sin)
    w1 = np.where(small, t, np.sin(t * theta) / sin)
    if shortest:
        w1 = np.where(d < 0.0, -w1, w1)
    return w0[..., None] * q0 + w1[..., None] * q1


class Arcs:
    """Great arcs ``q0[i] → q1[i]`` whose points are wanted at many ``t``: :func:`slerp`'s angle and
    its sine computed once per arc, then ``arcs(index, t)`` is ``slerp(q0[index], q1[index], t)``,
    the same values (a curve's segments: one arc each, many frames on it)."""

    def __init__(self, q0, q1, *, shortest: bool = True):
        self.q0 = np.asarray(q0, dtype=np.float64)
        self.q1 = np.asarray(q1, dtype=np.float64)
        d = quat_dot(self.q0, self.q1)
        cos = np.minimum(np.abs(d), 1.0) if shortest else np.clip(d, -1.0, 1.0)
        self.theta = np.arccos(cos)
        sin = np.sqrt((1.0 - cos) * (1.0 + cos))
        self.small = sin < 1e-10
        self.sin = np.where(self.small, 1.0, sin)
        self.flip = d < 0.0 if shortest else None

    def __call__(self, index, t) -> np.ndarray:
        t = np.asarray(t, dtype=np.float64)
        theta, sin, small = self.theta[index], self.sin[index], self.small[index]
        w0 = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / sin)
        w1 = np.where(small, t, np.sin(t * theta) / sin)
        if self.flip is not None:
            w1 = np.where(self.flip[index], -w1, w1)
        return w0[..., None] * self.q0[index] + w1[..., None] * self.q1[index]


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
    i, j, k = axes(order)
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
    i, j, k = axes(order)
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


def _wrap(angle) -> np.ndarray:
    """Into ``[-π, π]`` (by whole turns)."""
    return angle - _TAU * np.round(angle / _TAU)


def quat_to_euler(q, order: str = "XYZ", *, dof_mask=None) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` to principal Euler angles ``(..., 3)`` (radians, x y z slots).

    ``dof_mask`` ``(3,)`` bool (rx, ry, rz present) restricts the result to the
    rotations a bone can express, absent angles exactly 0: one dof gives the
    twist angle about that axis, two dofs the two-angle decomposition in
    ``order`` (the closest such rotation when ``q`` has a component outside).
    Continuous angles (branches, whole turns): :mod:`interp.euler`.
    """
    q = np.asarray(q, dtype=np.float64)
    qc = tuple(q[..., c] for c in range(4))
    mask = np.ones(3, dtype=bool) if dof_mask is None else np.asarray(dof_mask, dtype=bool)
    present = [a for a in axes(order) if mask[a]]
    out = [np.zeros(q.shape[:-1]) for _ in range(3)]
    if len(present) == 3:
        out = _euler3(qc, order)
    elif len(present) == 1:
        (a,) = present
        # Contiguous copies: on strided views numpy's arctan2 takes its SIMD or its scalar loop (an
        # ulp apart) by whether the output happens to lie just past the input's memory.
        out[a] = _wrap(2.0 * np.arctan2(np.ascontiguousarray(qc[1 + a]), np.ascontiguousarray(qc[0])))
    elif len(present) == 2:
        a, b = present  # R = Rb(β) · Ra(α), a applied first
        c = 3 - a - b
        sgn = 1.0 if (b - a) % 3 == 1 else -1.0  # e_a × e_b = sgn · e_c
        # R e_a = cos β e_a + sin β (e_b × e_a) = cos β e_a - sgn sin β e_c
        out[b] = np.arctan2(-sgn * _entry(qc, c, a), _entry(qc, a, a))
        # Rᵀ e_b = cos α e_b - sin α (e_a × e_b)  ->  (Rᵀe_b)·e_c = -sgn sin α
        out[a] = np.arctan2(-sgn * _entry(qc, b, c), _entry(qc, b, b))
    return np.stack(out, axis=-1)


def _entry(qc, r: int, c: int) -> np.ndarray:
    """One entry ``R[r, c]`` of the matrices of unit quaternions given as components ``(w, x, y, z)``."""
    if r == c:
        a, b = (r + 1) % 3, (r + 2) % 3
        return 1.0 - 2.0 * (qc[1 + a] * qc[1 + a] + qc[1 + b] * qc[1 + b])
    rc, wq = qc[1 + r] * qc[1 + c], qc[0] * qc[1 + (3 - r - c)]
    return 2.0 * (rc - wq if (c - r) % 3 == 1 else rc + wq)


def _euler3(qc, order: str) -> list:
    i, j, k = axes(order)
    s = _parity(i, j, k)
    m_ii, m_ji = _entry(qc, i, i), _entry(qc, j, i)
    cy = np.hypot(m_ii, m_ji)
    beta = np.arctan2(-s * _entry(qc, k, i), cy)
    alpha = np.arctan2(s * _entry(qc, k, j), _entry(qc, k, k))
    gamma = np.arctan2(s * m_ji, m_ii)
    locked = cy < 1e-9
    if np.any(locked):  # gimbal lock: only alpha ± gamma is defined, put it all in alpha
        alpha = np.where(locked, np.arctan2(-s * _entry(qc, j, k), _entry(qc, j, j)), alpha)
        gamma = np.where(locked, 0.0, gamma)
    out = [None, None, None]
    out[i], out[j], out[k] = alpha, beta, gamma
    return out
