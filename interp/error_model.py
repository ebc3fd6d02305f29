"""Error models for key reduction: what a change of the channel curves does to the pose.

Key reduction works on plain channel values ``(F, C)`` (F-curve values at
consecutive frames); an error model says what those values mean.  The
interface is small so that the Blender side can supply its own over
bone-space F-curves:

* ``values`` ``(F, C)``: the source curves' values at every frame;
* ``names`` ``(C,)``: one label per channel (e.g. ``"lfemur.rx"``);
* ``positions(values) -> (F, J, 3)``: world joint positions in cm, exact
  (quaternion channels normalised first, as Blender does when posing);
* ``rotations(values) -> (F, B, 4)``: unit local rotations, for the joint
  angle tolerance.

:class:`AmcErrorModel` is the one for ASF/AMC motions: the AMC dof channels
(Euler degrees in ASF joint space, or quaternion components per bone) and the
root translation, positions by :func:`interp.kinematics.forward_kinematics`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Protocol

import numpy as np

from ..io_asf_amc.skeleton import Skeleton
from . import euler as euler_angles
from . import rotations
from .channels import Channels
from .kinematics import cm_per_unit, forward_kinematics

AXES = ("x", "y", "z")


class ErrorModel(Protocol):
    """What key reduction needs to know about the channels it reduces."""

    values: np.ndarray
    names: list[str]

    def positions(self, values: np.ndarray) -> np.ndarray: ...

    def rotations(self, values: np.ndarray) -> np.ndarray: ...


class AmcErrorModel:
    """The AMC channels of a clip: root ``tx ty tz``, then each bone's rotation channels.

    ``rotation="euler"``: the bone's dof angles in degrees (its ASF axis
    order); ``"quaternion"``: ``w x y z`` of every bone that has rotation dofs
    (sign-continuous along frames), normalised when posing.
    """

    def __init__(self, skeleton: Skeleton, channels: Channels, rotation: str = "euler"):
        if rotation not in ("euler", "quaternion"):
            raise ValueError(f"rotation must be 'euler' or 'quaternion', not {rotation!r}")
        # the layout (names, dofs, orders) of the channels; their frames too for the quaternions, whose
        # conversion back follows the source angles (in Euler mode ``values`` hold every frame)
        self.template = channels if rotation == "quaternion" else _layout_of(channels)
        self.skeleton, self.rotation = skeleton, rotation
        self.cm = cm_per_unit(skeleton)
        names = [f"root.t{a}" for a in AXES]
        rotating = channels.dof_mask.any(axis=1)
        self.rotating = np.flatnonzero(rotating)
        if rotation == "euler":
            self.dofs = np.argwhere(channels.dof_mask)  # (D, 2) bone, axis
            self._groups = _order_groups(channels, self.dofs)
            names += [f"{channels.names[b]}.r{AXES[a]}" for b, a in self.dofs]
            self.values = np.empty((channels.n_frames, 3 + len(self.dofs)))
            self.values[:, :3] = channels.translation
            for d, (b, a) in enumerate(self.dofs.tolist()):  # column by column: no whole-clip temporary
                self.values[:, 3 + d] = channels.euler[:, b, a]
        else:
            q = channels.quaternions()[:, self.rotating]  # (F, B', 4)
            names += [f"{channels.names[b]}.q{c}" for b in self.rotating for c in "wxyz"]
            self.values = np.concatenate([channels.translation, q.reshape(len(q), -1)], axis=1)
        self.names = names

    @property
    def n_channels(self) -> int:
        return len(self.names)

    def to_channels(self, values: np.ndarray) -> Channels:
        """Euler channels (degrees) and root translation of ``values`` ``(F, C)``."""
        values = np.asarray(values, dtype=np.float64)
        t = self.template
        euler = np.zeros((len(values), t.n_bones, 3))
        if self.rotation == "euler":
            euler[:, self.dofs[:, 0], self.dofs[:, 1]] = values[:, 3:]
        else:
            q = self._quats(values)
            same_frames = len(values) == t.n_frames
            for b in self.rotating:  # onto the bone's dofs, continuous (ties: the source angles)
                order, mask = t.orders[b], t.dof_mask[b]
                capture = np.radians(t.euler[:, b : b + 1]) if same_frames else None
                rad = euler_angles.continuous(q[:, b : b + 1], [order], mask[None], capture=capture)
                euler[:, b] = np.degrees(rad[:, 0])
        return Channels(list(t.names), euler, t.dof_mask.copy(), list(t.orders), values[:, :3].copy())

    def _quats(self, values: np.ndarray) -> np.ndarray:
        q = np.zeros((len(values), self.template.n_bones, 4))
        q[..., 0] = 1.0
        q[:, self.rotating] = values[:, 3:].reshape(len(values), -1, 4)
        return rotations.quat_normalize(q)

    def rotations(self, values: np.ndarray) -> np.ndarray:
        """Unit local rotations ``(F, B, 4)``."""
        values = np.asarray(values, dtype=np.float64)
        if self.rotation == "quaternion":
            return self._quats(values)
        return self._euler_quats(values[:, 3:])

    def _euler_quats(self, angles: np.ndarray) -> np.ndarray:
        """Local rotations ``(F, B, 4)`` of the dof angles ``(F, D)`` (degrees), per Euler-order group.

        The same rotations as :func:`interp.channels.euler_to_quats`, composed on
        component planes (only the dofs a bone has: a missing angle is the identity).
        """
        n = len(angles)
        out = np.zeros((n, self.template.n_bones, 4))
        out[..., 0] = 1.0
        half = np.radians(angles) * 0.5
        c, s = np.cos(half), np.sin(half)
        for bones, steps in self._groups.values():
            q = (
                np.ones((n, len(bones))),
                np.zeros((n, len(bones))),
                np.zeros((n, len(bones))),
                np.zeros((n, len(bones))),
            )
            for axis, col, rows in steps:  # first axis of the order first: q = q_axis · q
                ca = np.ones((n, len(bones)))
                sa = np.zeros((n, len(bones)))
                ca[:, rows] = c[:, col]
                sa[:, rows] = s[:, col]
                q = _axis_times(ca, sa, axis, q)
            out[:, bones] = np.stack(q, axis=-1)
        return out

    def positions(self, values: np.ndarray) -> np.ndarray:
        """World joint positions ``(F, J, 3)`` in cm: the root, then every bone's end."""
        values = np.asarray(values, dtype=np.float64)
        pos = forward_kinematics(
            self.skeleton, self.template, rotations_q=self.rotations(values), translation=values[:, :3]
        )
        return pos * self.cm


def _layout_of(channels: Channels) -> Channels:
    """``channels`` without their frames: names, dofs and orders only."""
    n_bones = channels.n_bones
    return replace(channels, euler=np.zeros((0, n_bones, 3)), translation=np.zeros((0, 3)))


def _order_groups(channels: Channels, dofs: np.ndarray) -> dict:
    """Per Euler order: its bones, and per axis of the order the dof columns and their rows in the group."""
    groups = {}
    for order, bones in channels.order_groups().items():
        row_of = {int(b): r for r, b in enumerate(bones)}
        steps = []
        for letter in order.lower():
            axis = AXES.index(letter)
            cols = [d for d, (b, a) in enumerate(dofs) if a == axis and int(b) in row_of]
            steps.append(
                (
                    axis,
                    np.asarray(cols, dtype=np.int64),
                    np.asarray([row_of[int(dofs[d][0])] for d in cols], dtype=np.int64),
                )
            )
        groups[order] = (np.asarray(bones), steps)
    return groups


def _axis_times(ca, sa, axis: int, q: tuple) -> tuple:
    """``(cos, sin of the half angle about axis) · q`` on component planes (Hamilton product)."""
    w, x, y, z = q
    if axis == 0:
        return (ca * w - sa * x, ca * x + sa * w, ca * y - sa * z, ca * z + sa * y)
    if axis == 1:
        return (ca * w - sa * y, ca * x + sa * z, ca * y + sa * w, ca * z - sa * x)
    return (ca * w - sa * z, ca * x - sa * y, ca * y + sa * x, ca * z + sa * w)
