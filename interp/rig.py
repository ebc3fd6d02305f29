"""Forward kinematics of any armature in bone space, exactly as Blender poses it: the key-reduction error model.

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

No bpy here: the Blender side (:mod:`scene.reduce`) builds the :class:`Rig`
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
        rest = {"location": (0, 0, 0), "rotation_quaternion": (1, 0, 0, 0), "rotation_euler": (0, 0, 0),
                "scale": (1, 1, 1)}  # fmt: skip
        for prop in PROPERTIES:
            given = self.base.get(prop)
            self.base[prop] = np.tile(rest[prop], (n, 1)).astype(np.float64) if given is None else (
                np.asarray(given, dtype=np.float64).reshape(n, WIDTH[prop])
            )  # fmt: skip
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
        """``(F, B, 4, 4)``: ``pose_bone.matrix`` of every bone (armature space) at every frame."""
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

    def positions(self, values) -> np.ndarray:
        """``(F, 2B, 3)``: world heads (bones in rig order) then tails, in cm."""
        pose = self.rig.world @ self.pose_matrices(values)
        heads = pose[..., :3, 3]
        tails = heads + pose[..., :3, 1] * self.rig.lengths[None, :, None]
        return np.concatenate([heads, tails], axis=1) * self.rig.cm_per_unit
