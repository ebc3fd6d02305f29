"""ASF joint space ↔ Blender bone space, pure numpy (no bpy, no mathutils).

An ASF bone ``b`` turns with world rotation ``W_b = W_parent · C · L · C⁻¹``
(``C`` its ``axis`` frame, ``L`` the AMC dof rotation, both in the ASF
frame).  A Blender pose bone turns with ``P_b = P_parent · R_parent⁻¹ · R_b ·
B`` (``R`` the rest rotation in armature space, ``B`` the pose-bone
rotation).  With ``A`` the ASF → Blender axis change, ``P_b = A · W_b · Aᵀ ·
R_b`` for every bone exactly when

    B = R⁻¹ · (A C) · L · (A C)⁻¹ · R = K · L · K⁻¹,   K = R⁻¹ · A · C,

i.e. ``B`` is ``L`` conjugated by one fixed rotation per bone (Blender's BVH
importer uses the same formula with ``C = I``).  The root bone's location
follows from ``head(T) = s · A · T`` (``T`` the AMC ``tx ty tz``, absolute;
``s`` the scale): ``location = R⁻¹ · (s · A · T − rest head)``.

Quaternions are ``(w, x, y, z)``, arrays frames × bones × 4, as in ``interp``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import rotations

#: ASF (x, y, z) → Blender (x, −z, y): ASF Y-up, forward −Z → Blender Z-up, forward Y.
ASF_TO_BLENDER = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

#: Metres per inch: an ASF unit is ``INCH / :units length`` metres (CMU: 0.0254 / 0.45).
INCH = 0.0254

_TAU = 2.0 * np.pi


def metres_per_unit(length_unit: float) -> float:
    """Metres per ASF length unit: file lengths are inches × ``:units length`` (CMU 0.45)."""
    return INCH / float(length_unit)


def axis_frame(angles_deg, order: str) -> np.ndarray:
    """The ASF ``axis`` frame ``C`` (3×3, ASF frame) of angles in degrees applied in ``order``."""
    return rotations.euler_to_matrix(np.radians(np.asarray(angles_deg, dtype=np.float64)), order)


def rest_frame(direction, frame) -> np.ndarray:
    """A bone rest rotation (columns x, y, z; Blender frame) with Y along ``direction``.

    The roll puts the bone's X axis as close as possible to the joint
    frame's X axis ``frame[:, 0]`` (the hinge axis ``rx`` of knees and
    elbows), i.e. X is that axis projected on the plane across the bone;
    when it is (nearly) along the bone, Z follows the frame's Z axis instead.
    CMU bones lie along an axis of their frame, so this rest frame is then
    the joint frame turned 180° about X (or about Z): Blender's local axes
    are the ASF ones up to signs.
    """
    y = np.asarray(direction, dtype=np.float64)
    y = y / np.linalg.norm(y)
    frame = np.asarray(frame, dtype=np.float64)
    x = frame[:, 0] - np.dot(frame[:, 0], y) * y
    if np.linalg.norm(x) > 1e-3:
        x /= np.linalg.norm(x)
        z = np.cross(x, y)
    else:
        z = frame[:, 2] - np.dot(frame[:, 2], y) * y
        z /= np.linalg.norm(z)
        x = np.cross(y, z)
    return np.stack((x, y, z), axis=1)


@dataclass(frozen=True)
class EulerMap:
    """Bone Euler angles ↔ joint Euler angles of one bone: ``bone[perm[i]] = sign[i] · joint[i]``."""

    order: str  # the pose bone's Euler order (the ASF order in bone axes)
    perm: np.ndarray  # (3,) int
    sign: np.ndarray  # (3,) ±1

    def to_bone(self, joint) -> np.ndarray:
        joint = np.asarray(joint, dtype=np.float64)
        out = np.empty_like(joint)
        out[..., self.perm] = joint * self.sign
        return out

    def to_joint(self, bone) -> np.ndarray:
        return np.asarray(bone, dtype=np.float64)[..., self.perm] * self.sign


@dataclass
class JointFrames:
    """What converts between one armature's bone space and ASF joint space.

    ``names`` root first (parents before children); ``axis`` the ``C``
    quaternions in the ASF frame; ``rest`` the bone rest rotations ``R``
    (armature space, as Blender stores them); ``root_head`` the root bone's
    rest head (armature space); ``axis_matrix`` ``A``; ``scale`` ``s``
    (armature units per ASF unit).
    """

    names: list[str]
    axis: np.ndarray  # (B, 4)
    rest: np.ndarray  # (B, 3, 3)
    root_head: np.ndarray  # (3,)
    axis_matrix: np.ndarray  # (3, 3)
    scale: float
    orders: list[str]  # ASF axis order of each bone (its dof Euler order)
    dof_mask: np.ndarray  # (B, 3) bool: rx ry rz present

    @property
    def conjugators(self) -> np.ndarray:
        """``K = R⁻¹ · A · C`` per bone, as quaternions ``(B, 4)``."""
        rest = _orthonormal(self.rest)
        c = rotations.quat_to_matrix(self.axis)
        k = np.swapaxes(rest, -1, -2) @ self.axis_matrix[None] @ c
        return rotations.matrix_to_quat(k)

    def to_bone(self, joint_quats) -> np.ndarray:
        """Joint-space ``L`` ``(F, B, 4)`` → pose-bone ``B``, sign-continuous along frames."""
        k = self.conjugators
        b = rotations.quat_multiply(k, rotations.quat_multiply(joint_quats, rotations.quat_conjugate(k)))
        return rotations.quat_continuous(b, axis=0)

    def to_joint(self, bone_quats) -> np.ndarray:
        """Pose-bone ``B`` ``(F, B, 4)`` → joint-space ``L`` (sign as given)."""
        k = self.conjugators
        kc = rotations.quat_conjugate(k)
        return rotations.quat_multiply(kc, rotations.quat_multiply(bone_quats, k))

    def euler_maps(self, tol: float = 1e-5) -> list[EulerMap | None]:
        """Per bone, the exact Euler correspondence when ``K`` is a signed axis permutation.

        Then ``B = P · L · Pᵀ``: a turn θ about joint axis ``i`` is a turn
        ``sign[i] · θ`` about bone axis ``perm[i]``, so the bone's Euler angles
        (in the permuted order) *are* the ASF angles, signs flipped, with no
        decomposition (exact at gimbal lock, turns past 360° kept).  CMU bones
        lie along their frame's Y axis: ``perm`` is the identity there.
        ``tol`` bounds ``|K − P|`` (float32 rest matrices, 6-decimal directions).
        """
        out: list[EulerMap | None] = []
        for k, order in zip(rotations.quat_to_matrix(self.conjugators), self.orders, strict=True):
            p = np.round(k)
            if not (np.array_equal(np.abs(p).sum(0), np.ones(3)) and np.abs(k - p).max() < tol):
                out.append(None)
                continue
            perm = np.argmax(np.abs(p), axis=0)  # joint axis i → bone axis perm[i]
            sign = p[perm, np.arange(3)]
            out.append(EulerMap("".join("XYZ"[perm["XYZ".index(c)]] for c in order.upper()), perm, sign))
        return out

    def root_location(self, translation) -> np.ndarray:
        """AMC root ``tx ty tz`` ``(F, 3)`` (ASF units, absolute) → root pose-bone location."""
        r = _orthonormal(self.rest[0])
        world = self.scale * np.asarray(translation, dtype=np.float64) @ self.axis_matrix.T
        return (world - self.root_head) @ r

    def root_translation(self, location) -> np.ndarray:
        """Root pose-bone location ``(F, 3)`` → AMC ``tx ty tz`` (ASF units)."""
        r = _orthonormal(self.rest[0])
        world = np.asarray(location, dtype=np.float64) @ r.T + self.root_head
        return world @ self.axis_matrix / self.scale


def _orthonormal(m) -> np.ndarray:
    """The rotation nearest a (float32-rounded) rest matrix."""
    return rotations.quat_to_matrix(rotations.matrix_to_quat(np.asarray(m, dtype=np.float64)))


def _groups(orders, dof_mask) -> dict[tuple[str, tuple[bool, ...]], list[int]]:
    """Bone indices per (Euler order, dof mask)."""
    groups: dict[tuple[str, tuple[bool, ...]], list[int]] = {}
    for b, order in enumerate(orders):
        groups.setdefault((order.upper(), tuple(bool(m) for m in dof_mask[b])), []).append(b)
    return groups


def principal_euler(quats, orders, dof_mask=None) -> np.ndarray:
    """Quaternions ``(F, B, 4)`` → principal Euler angles ``(F, B, 3)`` radians, frame by frame.

    Bone ``b`` in ``orders[b]`` restricted to ``dof_mask[b]`` (absent angles exactly 0).
    """
    q = np.asarray(quats, dtype=np.float64)
    mask = np.ones((q.shape[1], 3), dtype=bool) if dof_mask is None else np.asarray(dof_mask, dtype=bool)
    out = np.zeros(q.shape[:-1] + (3,))
    for (order, m), idx in _groups(orders, mask).items():
        if any(m):
            out[:, idx] = rotations.quat_to_euler(q[:, idx], order, dof_mask=np.asarray(m))
    return out


def continuous_euler(quats, orders, dof_mask=None, *, start=None) -> np.ndarray:
    """Quaternions ``(F, B, 4)`` → Euler angles ``(F, B, 3)`` radians, continuous along frames.

    Bone ``b`` is decomposed in ``orders[b]`` restricted to ``dof_mask[b]``
    (absent angles exactly 0).  Each frame takes, of the two equivalent
    three-angle solutions and their ``2π`` multiples, the one nearest the
    previous frame (``start`` for the first, default 0): raw-looking, unwrapped
    angles such as a root spin past 360° or a wrist past ±180°.

    Vectorised (no per-frame loop): which of the two solutions is nearer
    depends only on the previous frame's choice, so the choice is a two-state
    chain (reset where both states agree, flip or keep elsewhere) solved with
    cumulative sums; the chosen solution is then unwrapped component by
    component, each ``2π`` multiple nearest the previous frame's angle.
    """
    q = np.asarray(quats, dtype=np.float64)
    n_frames, n_bones = q.shape[:2]
    mask = np.ones((n_bones, 3), dtype=bool) if dof_mask is None else np.asarray(dof_mask, dtype=bool)
    a = principal_euler(q, orders, mask)
    b = a.copy()
    for (order, m), idx in _groups(orders, mask).items():
        if all(m):
            b[:, idx] = other_branch(a[:, idx], order)
    prev0 = np.zeros((n_bones, 3)) if start is None else np.asarray(start, dtype=np.float64)
    return _chain(a, b, prev0)


def other_branch(euler, order: str) -> np.ndarray:
    """The other three-angle solution ``(α + π, π − β, γ + π)`` (application order) of Euler
    angles ``(..., 3)`` (radians, x y z slots) in ``order``: the same rotations."""
    i, j, k = ("XYZ".index(c) for c in order.upper())
    out = np.array(euler, dtype=np.float64)
    out[..., i] += np.pi
    out[..., j] = np.pi - out[..., j]
    out[..., k] += np.pi
    return out


def _dist(x, y):
    d = x - y
    return np.sum((d - _TAU * np.round(d / _TAU)) ** 2, axis=-1)


def _chain(a, b, prev0) -> np.ndarray:
    """Of ``a`` or ``b`` ``(F, N, 3)`` (two representations of each rotation) and their ``2π``
    multiples, per frame the one nearest the previous frame's choice (``prev0`` before the first)."""
    n_frames, n_bones = a.shape[:2]
    if n_frames == 0:
        return a
    pick = np.empty((n_frames, n_bones), dtype=bool)  # True: the second solution
    pick[0] = _dist(b[0], prev0) < _dist(a[0], prev0)
    if n_frames > 1:
        from_a = _dist(b[1:], a[:-1]) < _dist(a[1:], a[:-1])
        from_b = _dist(b[1:], b[:-1]) < _dist(a[1:], b[:-1])
        reset = np.ones((n_frames, n_bones), dtype=bool)
        reset[1:] = from_a == from_b
        value = np.empty_like(pick)
        value[0] = pick[0]
        value[1:] = from_a
        flip = np.zeros((n_frames, n_bones), dtype=np.int64)
        flip[1:] = from_a & ~from_b
        last = np.maximum.accumulate(np.where(reset, np.arange(n_frames)[:, None], 0), axis=0)
        flips = np.cumsum(flip, axis=0)
        cols = np.arange(n_bones)[None, :]
        pick = value[last, cols] ^ ((flips - flips[last, cols]) % 2 == 1)
    chosen = np.where(pick[..., None], b, a)
    turns = np.empty_like(chosen)
    turns[0] = np.round((prev0 - chosen[0]) / _TAU)
    turns[1:] = np.round(-np.diff(chosen, axis=0) / _TAU)
    return chosen + _TAU * np.cumsum(turns, axis=0)


#: ``|cos β|`` (middle angle) below which a frame is "near gimbal lock" for :func:`through_gimbal_lock`.
LOCK = 0.05

#: Rotation noise (radians) of the rotations decomposed: float32 F-curve quaternions.
FLOAT32_NOISE = 3e-8


def smooth_euler(quats, orders, dof_mask=None, *, start=None, noise=FLOAT32_NOISE) -> np.ndarray:
    """:func:`continuous_euler`, then the 3-dof bones through gimbal lock by :func:`through_gimbal_lock`.

    What the AMC exporter reads: captured Euler angles that pass close to (or
    through) gimbal lock come back on their own smooth path, where the
    nearest-previous choice alone splits the first and third angles as the
    (ill-conditioned) decomposition happens to.
    """
    q = np.asarray(quats, dtype=np.float64)
    n_bones = q.shape[1]
    mask = np.ones((n_bones, 3), dtype=bool) if dof_mask is None else np.asarray(dof_mask, dtype=bool)
    out = continuous_euler(q, orders, mask, start=start)
    prev0 = np.zeros((n_bones, 3)) if start is None else np.asarray(start, dtype=np.float64)
    for (order, m), idx in _groups(orders, mask).items():
        if all(m):
            out[:, idx] = through_gimbal_lock(out[:, idx], order, start=prev0[idx], noise=noise)
    return out


def through_gimbal_lock(euler, order: str, *, start=None, noise=FLOAT32_NOISE, lock=LOCK) -> np.ndarray:
    """Continuous Euler angles ``(F, N, 3)`` (radians, x y z slots, one ``order``) kept smooth
    through gimbal lock; the same rotations.

    Near lock (``|cos β| < lock``) a rotation fixes only one combination of the
    first and third angles (``γ ∓ α``, the sign that of ``sin β`` and the
    order's parity); the other, ``d``, is known only to about ``noise / |cos β|``
    and not at all at the lock.  Those frames are taken in order, each as the
    representation (branch and turns) nearest the constant-velocity
    prediction ``2·e[f−1] − e[f−2]`` (so that the middle angle passes through
    90° rather than bouncing off it), with ``d`` moved from the
    decomposition's towards the prediction's in proportion to their
    precisions: ``(|cos β| / noise)²`` for the decomposition, and for the
    prediction the inverse square of the last second difference of ``d``
    (how far constant velocity was off one frame before).  The frames after
    each such frame are re-chained from it (nearest previous, vectorised).
    Frames away from gimbal lock are not changed, except by whole turns and
    branches when a repaired frame moves them.  ``start`` ``(N, 3)``: the
    angles before the first frame (default 0).

    Independent of how ``euler`` was made (any continuous representations,
    e.g. ``interp.rotations.euler_continuous`` with frames last, transposed).
    """
    e = np.array(euler, dtype=np.float64)
    n_frames = e.shape[0]
    i, j, k = ("XYZ".index(c) for c in order.upper())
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
            r = np.stack((x[f], other_branch(x[f], order))) - p1
            r -= _TAU * np.round(r / _TAU)
            y = p1 + r[np.argmin(np.sum(r * r, axis=-1) - w * (r @ free) ** 2)]
            x[f] = y + float((p - y) @ free) * w * free
            end = frames[at + 1] if at + 1 < len(frames) else n_frames
            if end > f + 1:
                seg = x[f + 1 : end, None]
                x[f + 1 : end] = _chain(seg, other_branch(seg, order), x[f][None])[:, 0]
        e[:, n] = x
    return e


#: Extrapolation from the frames before (newest first): constant velocity, acceleration, jerk.
_EXTRAPOLATE = (np.array([2.0, -1.0]), np.array([3.0, -3.0, 1.0]), np.array([4.0, -6.0, 4.0, -1.0]))
_BACKTEST = 3  # frames on which each extrapolation is tried before frame f
_SAFETY = 10.0  # the prediction error assumed: this many times its worst on those frames


def _predict(x, f, before, along):
    """Frame ``f`` of ``x`` ``(F, 3)`` predicted from the frames before it, and how far off (along
    the unit vector ``along``) that prediction was on the last :data:`_BACKTEST` frames: twice
    the worst miss, None without the history to tell.

    Of constant velocity (``2·e[f−1] − e[f−2]``), acceleration and jerk, the one
    that predicted those frames best (smooth motion: a higher order; noisy
    capture: constant velocity).  ``before``: the angles before frame 0.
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
