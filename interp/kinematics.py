"""Forward kinematics of an Acclaim skeleton, vectorised over frames.

Acclaim (and the CMU mocapPlayer): a bone's dof rotations ``L`` act in its
joint frame ``C`` (the ASF ``axis``), so in the global rest frame the bone
turns by ``C · L · C⁻¹`` relative to its parent, and its rest offset is
``direction × length`` in global rest coordinates:

    W_b   = W_parent · C_b · L_b · C_b⁻¹
    end_b = end_parent + W_b · direction_b · length_b

The root has ``C`` from ``orientation`` (in ``root.axis`` order) and sits at
``position + (tx, ty, tz)``.  Positions are in ASF units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..io_asf_amc.skeleton import Skeleton
from . import rotations
from .channels import Channels


def joint_frames(skeleton: Skeleton, names: list[str]) -> np.ndarray:
    """``C`` of every bone ``(B, 3, 3)`` (the root's from its orientation)."""
    out = np.empty((len(names), 3, 3))
    for b, name in enumerate(names):
        if name == "root":
            angles, order = skeleton.root.orientation, skeleton.root.axis
        else:
            bone = skeleton.bones[name]
            angles, order = bone.axis, bone.axis_order
        out[b] = rotations.euler_to_matrix(np.radians(skeleton.to_degrees(angles)), str(order).upper())
    return out


def rest_offsets(skeleton: Skeleton, names: list[str]) -> np.ndarray:
    """``direction × length`` of every bone ``(B, 3)`` (0 for the root)."""
    out = np.zeros((len(names), 3))
    for b, name in enumerate(names):
        if name != "root":
            bone = skeleton.bones[name]
            out[b] = np.asarray(bone.direction, dtype=np.float64) * float(bone.length)
    return out


def forward_kinematics(
    skeleton: Skeleton, channels: Channels, *, rotations_q=None, translation=None
) -> np.ndarray:
    """Joint positions ``(F, B, 3)``: the root's position, then every bone's end point (:func:`world_pose`'s
    first)."""
    return world_pose(skeleton, channels, rotations_q=rotations_q, translation=translation)[0]


@dataclass(frozen=True)
class Chain:
    """A hierarchy to compose rotations on: ``parents`` ``(B,)`` (-1 for a root, parents before children),
    each bone's joint frame ``frames`` ``(B, 4)`` (the quaternion of ``C``) and its rest offset
    ``offsets`` ``(B, 3)`` (the vector its own rotation carries).  Built from an Acclaim skeleton by
    :func:`chain`, or from any armature's rest pose (bone space: ``C`` the bone's rest orientation)."""

    parents: np.ndarray
    frames: np.ndarray
    offsets: np.ndarray

    def world(self, local) -> np.ndarray:
        """World rotations ``(..., B, 4)`` of local rotations ``(..., B, 4)``:
        ``W_b = W_parent · C_b L_b C_b⁻¹``, parents before children."""
        mul, conj = rotations.quat_multiply, rotations.quat_conjugate
        world = mul(mul(self.frames, local), conj(self.frames))  # C L C⁻¹, every bone at once
        for b, p in enumerate(self.parents):  # parents before children
            if p >= 0:
                world[..., b, :] = mul(world[..., p, :], world[..., b, :])
        return world

    def local(self, world, parent_world, b: int) -> np.ndarray:
        """Bone ``b``'s local rotation ``L = C⁻¹ (W_parent⁻¹ W) C`` for its world rotation ``world`` under
        ``parent_world`` (None: a root)."""
        mul, conj = rotations.quat_multiply, rotations.quat_conjugate
        turn = world if parent_world is None else mul(conj(parent_world), world)
        return mul(mul(conj(self.frames[b]), turn), self.frames[b])

    def compose(self, local, parent_world, b: int) -> np.ndarray:
        """Bone ``b``'s world rotation ``W_parent · C L C⁻¹`` (:meth:`local`'s inverse)."""
        mul, conj = rotations.quat_multiply, rotations.quat_conjugate
        turn = mul(mul(self.frames[b], local), conj(self.frames[b]))
        return turn if parent_world is None else mul(parent_world, turn)

    def positions(self, world, origin) -> np.ndarray:
        """Joint positions ``(..., B, 3)``: a root at ``origin`` ``(..., 3)``, every other bone's end point
        ``end_parent + W_b · offset_b``."""
        mul, conj = rotations.quat_multiply, rotations.quat_conjugate
        pure = np.concatenate((np.zeros((len(self.parents), 1)), self.offsets), axis=1)
        pos = np.empty(world.shape[:-1] + (3,))
        for b, p in enumerate(self.parents):
            w = world[..., b, :]
            pos[..., b, :] = origin if p < 0 else pos[..., p, :] + mul(mul(w, pure[b]), conj(w))[..., 1:]
        return pos


def chain(skeleton: Skeleton, names: list[str]) -> Chain:
    """The :class:`Chain` of an Acclaim skeleton's bones ``names`` (``"root"`` first)."""
    index = {name: b for b, name in enumerate(names)}
    parents = np.array([-1 if n == "root" else index[skeleton.bones[n].parent] for n in names])
    frames = rotations.matrix_to_quat(joint_frames(skeleton, names))
    return Chain(parents, frames, rest_offsets(skeleton, names))


def world_pose(
    skeleton: Skeleton, channels: Channels, *, rotations_q=None, translation=None
) -> tuple[np.ndarray, np.ndarray]:
    """Joint positions ``(F, B, 3)`` (the root's position, then every bone's end point) and every bone's
    world rotation ``(F, B, 4)`` (:meth:`Chain.world`, all frames at once).

    Local rotations come from ``channels`` (Euler) unless ``rotations_q``
    ``(F, B, 4)`` quaternions are given; likewise ``translation`` ``(F, 3)``.
    """
    quats = channels.quaternions() if rotations_q is None else np.asarray(rotations_q, dtype=np.float64)
    trans = channels.translation if translation is None else np.asarray(translation, dtype=np.float64)
    body = chain(skeleton, channels.names)
    world = body.world(quats)
    origin = np.asarray(skeleton.root.position, dtype=np.float64) + trans
    return body.positions(world, origin), world


def cm_per_unit(skeleton: Skeleton) -> float:
    """Centimetres per ASF length unit (``:units length`` is units per inch: CMU 2.54 / 0.45)."""
    return 2.54 / skeleton.length_unit
