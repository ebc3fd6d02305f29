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


def world_pose(
    skeleton: Skeleton, channels: Channels, *, rotations_q=None, translation=None
) -> tuple[np.ndarray, np.ndarray]:
    """Joint positions ``(F, B, 3)`` (the root's position, then every bone's end point) and every bone's
    world rotation ``(F, B, 4)`` (the root's and the joints' frames composed, parents before children).

    Local rotations come from ``channels`` (Euler) unless ``rotations_q``
    ``(F, B, 4)`` quaternions are given; likewise ``translation`` ``(F, 3)``.
    ``W_b = W_parent · C_b L_b C_b⁻¹`` is composed as quaternions, all
    frames at once, parents before children.
    """
    names = channels.names
    quats = channels.quaternions() if rotations_q is None else np.asarray(rotations_q, dtype=np.float64)
    trans = channels.translation if translation is None else np.asarray(translation, dtype=np.float64)
    mul, conj = rotations.quat_multiply, rotations.quat_conjugate
    c = rotations.matrix_to_quat(joint_frames(skeleton, names))  # (B, 4)
    local = mul(mul(c, quats), conj(c))  # C L C⁻¹, (F, B, 4)
    offsets = np.concatenate((np.zeros((len(names), 1)), rest_offsets(skeleton, names)), axis=1)  # pure
    index = {name: b for b, name in enumerate(names)}
    world = np.empty(local.shape)
    pos = np.empty(local.shape[:-1] + (3,))
    for b, name in enumerate(names):  # parents before children
        if name == "root":
            world[:, b] = local[:, b]
            pos[:, b] = np.asarray(skeleton.root.position, dtype=np.float64) + trans
            continue
        p = index[skeleton.bones[name].parent]
        w = world[:, b] = mul(world[:, p], local[:, b])
        pos[:, b] = pos[:, p] + mul(mul(w, offsets[b]), conj(w))[:, 1:]  # W · offset · W⁻¹
    return pos, world


def cm_per_unit(skeleton: Skeleton) -> float:
    """Centimetres per ASF length unit (``:units length`` is units per inch: CMU 2.54 / 0.45)."""
    return 2.54 / skeleton.length_unit
