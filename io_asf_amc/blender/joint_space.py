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

from ...interp import rotations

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
        if all(m):  # the other solution: (α + π, π − β, γ + π) in application order
            i, j, k = ("XYZ".index(c) for c in order)
            alt = a[:, idx]
            alt[..., i] += np.pi
            alt[..., j] = np.pi - alt[..., j]
            alt[..., k] += np.pi
            b[:, idx] = alt
    prev0 = np.zeros((n_bones, 3)) if start is None else np.asarray(start, dtype=np.float64)

    def dist(x, y):
        d = x - y
        return np.sum((d - _TAU * np.round(d / _TAU)) ** 2, axis=-1)

    pick = np.empty((n_frames, n_bones), dtype=bool)  # True: the second solution
    if n_frames == 0:
        return a
    pick[0] = dist(b[0], prev0) < dist(a[0], prev0)
    if n_frames > 1:
        from_a = dist(b[1:], a[:-1]) < dist(a[1:], a[:-1])
        from_b = dist(b[1:], b[:-1]) < dist(a[1:], b[:-1])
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


def euler_quats(euler_rad, orders) -> np.ndarray:
    """Euler angles ``(F, B, 3)`` radians, bone ``b`` in ``orders[b]`` → quaternions ``(F, B, 4)``."""
    e = np.asarray(euler_rad, dtype=np.float64)
    out = np.empty(e.shape[:-1] + (4,))
    groups: dict[str, list[int]] = {}
    for b, order in enumerate(orders):
        groups.setdefault(order.upper(), []).append(b)
    for order, idx in groups.items():
        out[..., idx, :] = rotations.euler_to_quat(e[..., idx, :], order)
    return out
