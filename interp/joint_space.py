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
