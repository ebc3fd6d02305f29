"""Forward kinematics of any armature in bone space, as Blender poses it: the key-reduction error model.

Blender poses a bone (``BKE_pose_where_is_bone`` with the default inheritance:
rotation inherited, scale ``FULL``, no constraints) as::

    pose[b] = pose[parent] @ (parent.matrix_local⁻¹ @ matrix_local[b]) @ basis[b]
    pose[root] = matrix_local[root] @ basis[root]
    basis = T(location) @ R(rotation in the bone's mode) @ S(scale)

with quaternions normalised first and Euler angles (radians) in the bone's
order (``'XYZ'``: X applied first).  A bone's head is ``world @ pose[b]``'s
origin and its tail that matrix applied to ``(0, length, 0)``.

A :class:`Rig` describes the armature (bone names in hierarchy order,
parents, rest ``matrix_local``, lengths, each bone's rotation mode and the
values its properties hold where no F-curve drives them, the object's world
matrix, cm per Blender unit).  :class:`RigModel` adds the channel layout —
which column of a ``(F, C)`` value array is which ``(bone, property,
index)`` F-curve — and is what :mod:`interp.reduce` asks for:
``positions(values) -> (F, 2B, 3)`` (heads then tails, world space, cm) and
``rotations(values) -> (F, B, 4)`` (each bone's unit basis rotation).

No bpy here: the Blender side (:mod:`blender.reduce`) builds the :class:`Rig`
from an armature object.  Vectorised over frames; the only Python loop is over
bones in hierarchy order.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import rotations as rot

PROPERTIES = ("location", "rotation_quaternion", "rotation_euler", "scale")
WIDTH = {"location": 3, "rotation_quaternion": 4, "rotation_euler": 3, "scale": 3}
EULER_MODES = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")


@dataclass
class Rig:
    """An armature at rest, as Blender stores it (bones parents-first)."""

    names: list[str]
    parents: np.ndarray  # (B,) index of each bone's parent, -1 for a root; parents come first
    matrix_local: np.ndarray  # (B, 4, 4) rest matrix of each bone in armature space
    lengths: np.ndarray  # (B,) bone lengths (rest head to tail)
    modes: list[str]  # per bone: 'QUATERNION' or an Euler order
    world: np.ndarray = field(default_factory=lambda: np.eye(4))  # the armature object's matrix_world
    cm_per_unit: float = 100.0  # scene unit scale × 100
    base: dict = field(default_factory=dict)  # {property: (B, width)} values where no channel drives them

    def __post_init__(self):
        self.parents = np.asarray(self.parents, dtype=np.int64)
        self.matrix_local = np.asarray(self.matrix_local, dtype=np.float64)
        self.lengths = np.asarray(self.lengths, dtype=np.float64)
        self.world = np.asarray(self.world, dtype=np.float64)
        n = len(self.names)
        if np.any(self.parents >= np.arange(n)):
            raise ValueError("rig bones must come after their parents")
        for mode in self.modes:
            if mode != "QUATERNION" and mode not in EULER_MODES:
                raise ValueError(f"rotation mode {mode} is not supported (quaternion or Euler)")
        rest = {
            "location": (0, 0, 0),
            "rotation_quaternion": (1, 0, 0, 0),
            "rotation_euler": (0, 0, 0),
            "scale": (1, 1, 1),
        }
        for prop in PROPERTIES:
            given = self.base.get(prop)
            self.base[prop] = (
                np.tile(rest[prop], (n, 1)).astype(np.float64)
                if given is None
                else (np.asarray(given, dtype=np.float64).reshape(n, WIDTH[prop]))
            )
        offsets = self.matrix_local.copy()
        child = self.parents >= 0
        offsets[child] = np.linalg.inv(self.matrix_local[self.parents[child]]) @ self.matrix_local[child]
        self.offsets = offsets  # parent.matrix_local⁻¹ @ matrix_local (the root: matrix_local)

    @property
    def n_bones(self) -> int:
        return len(self.names)

    def index(self, bone: str) -> int:
        return self.names.index(bone)


class RigModel:
    """A rig and its channel layout: the error model of key reduction over its F-curves.

    ``layout``: one ``(bone, property, index)`` per column, property one of
    :data:`PROPERTIES`; ``values`` ``(F, C)``: the source curves at every frame
    (what the reduction keeps close to).
    """

    def __init__(self, rig: Rig, layout, values=None):
        self.rig = rig
        self.layout = [(str(b), str(p), int(i)) for b, p, i in layout]
        self.names = [f"{b}.{p}[{i}]" for b, p, i in self.layout]
        self._columns: dict = {}  # (bone index, property) -> [(component, column)]
        for c, (bone, prop, i) in enumerate(self.layout):
            if prop not in PROPERTIES:
                raise ValueError(f"channel {bone}.{prop}[{i}]: not a pose-bone property {PROPERTIES}")
            if not 0 <= i < WIDTH[prop]:
                raise ValueError(f"channel {bone}.{prop}[{i}]: index out of range")
            self._columns.setdefault((rig.index(bone), prop), []).append((i, c))
        self.values = None if values is None else np.asarray(values, dtype=np.float64)

    @property
    def n_channels(self) -> int:
        return len(self.layout)

    def _property(self, values: np.ndarray, b: int, prop: str) -> np.ndarray:
        """``(F, width)``: bone ``b``'s property at every frame (channels over the base values)."""
        out = np.broadcast_to(self.rig.base[prop][b], (len(values), WIDTH[prop])).copy()
        for i, c in self._columns.get((b, prop), ()):
            out[:, i] = values[:, c]
        return out

    def _rotation(self, values: np.ndarray, b: int) -> np.ndarray:
        """``(F, 4)``: bone ``b``'s unit basis rotation, as Blender reads its mode."""
        mode = self.rig.modes[b]
        if mode == "QUATERNION":
            q = self._property(values, b, "rotation_quaternion")
            norm = np.linalg.norm(q, axis=-1, keepdims=True)
            zero = norm[:, 0] == 0.0
            q = q / np.where(norm == 0.0, 1.0, norm)
            q[zero] = (1.0, 0.0, 0.0, 0.0)
            return q
        return rot.euler_to_quat(self._property(values, b, "rotation_euler"), mode)

    def rotations(self, values) -> np.ndarray:
        """``(F, B, 4)``: every bone's unit basis rotation."""
        values = np.asarray(values, dtype=np.float64)
        return np.stack([self._rotation(values, b) for b in range(self.rig.n_bones)], axis=1)

    def pose_matrices(self, values) -> np.ndarray:
        """``(F, B, 4, 4)``: ``pose_bone.matrix`` of every bone (armature space), plain 4×4 products.

        The reference of :meth:`positions` (which composes the same products component-wise).
        """
        values = np.asarray(values, dtype=np.float64)
        rig = self.rig
        n_frames = len(values)
        out = np.empty((n_frames, rig.n_bones, 4, 4))
        basis = np.zeros((n_frames, 4, 4))
        basis[:, 3, 3] = 1.0
        for b in range(rig.n_bones):
            m = rot.quat_to_matrix(self._rotation(values, b))
            basis[:, :3, :3] = m * self._property(values, b, "scale")[:, None, :]
            basis[:, :3, 3] = self._property(values, b, "location")
            local = rig.offsets[b] @ basis
            p = rig.parents[b]
            out[:, b] = local if p < 0 else out[:, p] @ local
        return out

    def _planes(self, vt: np.ndarray, b: int, prop: str) -> np.ndarray:
        """``(width, F)``: bone ``b``'s property from the frames-last values ``vt`` ``(C, F)``."""
        out = np.repeat(self.rig.base[prop][b][:, None], vt.shape[1], axis=1)
        for i, c in self._columns.get((b, prop), ()):
            out[i] = vt[c]
        return out

    def _driven(self, b: int, prop: str) -> bool:
        return (b, prop) in self._columns

    def _basis_planes(self, vt: np.ndarray, b: int) -> list:
        """Bone ``b``'s basis rotation × scale as a 3×3 nested list of ``(F,)`` planes."""
        mode = self.rig.modes[b]
        if mode == "QUATERNION":
            w, x, y, z = self._planes(vt, b, "rotation_quaternion")
            norm2 = w * w + x * x + y * y + z * z
            zero = norm2 == 0.0
            if zero.any():  # Blender poses a zero quaternion as the identity
                norm2[zero], w[zero] = 1.0, 1.0
            s = 2.0 / norm2
        else:
            w, x, y, z = rot.euler_to_quat(self._planes(vt, b, "rotation_euler").T, mode).T
            s = 2.0
        xx, yy, zz, xy, xz, yz = x * x, y * y, z * z, x * y, x * z, y * z
        wx, wy, wz = w * x, w * y, w * z
        m = [
            [1.0 - s * (yy + zz), s * (xy - wz), s * (xz + wy)],
            [s * (xy + wz), 1.0 - s * (xx + zz), s * (yz - wx)],
            [s * (xz - wy), s * (yz + wx), 1.0 - s * (xx + yy)],
        ]
        if self._driven(b, "scale") or np.any(self.rig.base["scale"][b] != 1.0):
            scale = self._planes(vt, b, "scale")
            m = [[m[i][k] * scale[k] for k in range(3)] for i in range(3)]
        return m

    def positions(self, values) -> np.ndarray:
        """``(F, 2B, 3)``: world heads (bones in rig order) then tails, in cm.

        The products of :meth:`pose_matrices` on component planes: rotations
        3×3 lists of ``(F,)`` planes and translations 3 planes (or scalars for
        a bone without location), each entry a sum of three whole-frame
        vector products (numpy's stacked 3×3 products go one small matrix at
        a time).
        """
        vt = np.ascontiguousarray(np.asarray(values, dtype=np.float64).T)
        rig = self.rig
        n_bones = rig.n_bones
        rots: list = [None] * n_bones
        trans: list = [None] * n_bones
        for b in range(n_bones):
            basis = self._basis_planes(vt, b)
            off_r, off_t = rig.offsets[b, :3, :3], rig.offsets[b, :3, 3]
            local_r = _times(off_r, basis)
            if self._driven(b, "location"):
                loc = self._planes(vt, b, "location")
                local_t = [
                    off_r[i, 0] * loc[0] + off_r[i, 1] * loc[1] + off_r[i, 2] * loc[2] + off_t[i]
                    for i in range(3)
                ]
            else:
                local_t = list(off_r @ rig.base["location"][b] + off_t)  # scalars
            p = rig.parents[b]
            if p < 0:
                rots[b], trans[b] = local_r, [np.broadcast_to(t, vt.shape[1:]) for t in local_t]
            else:
                pr, pt = rots[p], trans[p]
                rots[b] = _times(pr, local_r)
                trans[b] = [
                    pr[i][0] * local_t[0] + pr[i][1] * local_t[1] + pr[i][2] * local_t[2] + pt[i]
                    for i in range(3)
                ]
        heads = np.array(trans)  # (B, 3, F)
        tails = heads + np.array([[r[i][1] for i in range(3)] for r in rots]) * rig.lengths[:, None, None]
        points = np.concatenate([heads, tails], axis=0)  # (2B, 3, F)
        w_r, w_t = rig.world[:3, :3] * rig.cm_per_unit, rig.world[:3, 3] * rig.cm_per_unit
        out = np.empty((points.shape[2], points.shape[0], 3))
        for i in range(3):
            out[:, :, i] = (
                w_r[i, 0] * points[:, 0] + w_r[i, 1] * points[:, 1] + w_r[i, 2] * points[:, 2]
            ).T + w_t[i]
        return out


def _times(a, b) -> list:
    """The 3×3 product of component planes ``a @ b`` (entries scalars or ``(F,)`` arrays), as nested lists."""
    return [[a[i][0] * b[0][k] + a[i][1] * b[1][k] + a[i][2] * b[2][k] for k in range(3)] for i in range(3)]
