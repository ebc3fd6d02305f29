"""Channels: a motion as dense arrays, the form every interpolator works on.

``euler[f, b]`` holds bone ``b``'s rotation channels ``(rx, ry, rz)`` in
degrees, exactly the file values (unwrapped, not round-tripped), 0 for the
dofs the bone does not have; the root comes first, then the bones parents
before children (``Skeleton.bone_names``).  ``translation`` is the root's
``(tx, ty, tz)`` in ASF units.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..io_asf_amc.motion import Motion
from ..io_asf_amc.skeleton import ROTATION_DOFS, TRANSLATION_DOFS, Skeleton
from . import rotations

#: Frames converted at a time (the temporaries of a block only).
_BLOCK = 4096


@dataclass
class Channels:
    """Rotation and root translation channels of a whole clip."""

    names: list[str]  # (B,) "root" first, parents before children
    euler: np.ndarray  # (F, B, 3) degrees, rx ry rz slots
    dof_mask: np.ndarray  # (B, 3) bool: rx ry rz present in the ASF
    orders: list[str]  # (B,) Euler axis order of each bone ("XYZ": R = Rz·Ry·Rx)
    translation: np.ndarray  # (F, 3) root tx ty tz, ASF units

    @property
    def n_frames(self) -> int:
        return int(self.euler.shape[0])

    @property
    def n_bones(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def copy(self) -> Channels:
        return replace(self, euler=self.euler.copy(), translation=self.translation.copy())

    def order_groups(self) -> dict[str, np.ndarray]:
        """Bone indices per Euler order (to vectorise over bones)."""
        groups: dict[str, list[int]] = {}
        for b, order in enumerate(self.orders):
            groups.setdefault(order, []).append(b)
        return {order: np.asarray(idx) for order, idx in groups.items()}

    def quaternions(self, frames=None) -> np.ndarray:
        """Local rotations ``L`` as quaternions ``(F, B, 4)``, sign-continuous along frames."""
        euler = self.euler if frames is None else self.euler[frames]
        groups = self.order_groups()
        q = np.empty(euler.shape[:-1] + (4,))
        for start in range(0, len(euler), _BLOCK):  # the conversion's temporaries: a block's only
            q[start : start + _BLOCK] = euler_to_quats(euler[start : start + _BLOCK], self.orders, groups)
        return rotations.quat_continuous(q, axis=0, in_place=True)

    @classmethod
    def from_motion(cls, skeleton: Skeleton, motion: Motion) -> Channels:
        """The rotation and root translation channels of ``motion`` (degrees whatever the file unit)."""
        names = skeleton.bone_names
        n_frames = motion.n_frames
        euler = np.zeros((n_frames, len(names), 3))
        mask = np.zeros((len(names), 3), dtype=bool)
        orders = []
        to_deg = np.degrees if motion.angle_unit == "rad" else (lambda a: a)
        for b, name in enumerate(names):
            asf_dofs = [d.lower() for d in skeleton.dofs_of(name)]
            mask[b] = [d in asf_dofs for d in ROTATION_DOFS]
            orders.append(_order_of(skeleton, name))
            if name not in motion.channels:
                continue
            cols = [d.lower() for d in motion.dofs[name]]
            data = motion.channels[name]
            for j, dof in enumerate(ROTATION_DOFS):
                if dof in cols:  # also the appended columns of a 3-dof-forced file
                    euler[:, b, j] = to_deg(data[:, cols.index(dof)])
        translation = np.zeros((n_frames, 3))
        if "root" in motion.channels:
            cols = [d.lower() for d in motion.dofs["root"]]
            for j, dof in enumerate(TRANSLATION_DOFS):
                if dof in cols:
                    translation[:, j] = motion.channels["root"][:, cols.index(dof)]
        return cls(names, euler, mask, orders, translation)

    def to_motion(
        self, skeleton: Skeleton, template_motion: Motion | None = None, *, force_3dof: bool = False
    ) -> Motion:
        """A ``Motion`` with these rotations and root translation (degrees).

        Bones, column order, frame numbers and non-rotation channels come from
        ``template_motion`` when given (else the ASF dofs, frames numbered from 1).
        ``force_3dof`` appends each bone's missing rx/ry/rz (mocapPlayer's
        ``:FORCE-ALL-JOINTS-BE-3DOF``); otherwise absent dofs are dropped.
        """
        n_frames = self.n_frames
        if template_motion is not None:
            bones = list(template_motion.channels)
            frame_numbers = np.asarray(template_motion.frame_numbers).copy()
        else:
            bones = [n for n in self.names if skeleton.dofs_of(n)]
            frame_numbers = np.arange(1, n_frames + 1)
        channels: dict[str, np.ndarray] = {}
        dofs: dict[str, tuple[str, ...]] = {}
        for name in bones:
            asf_dofs = tuple(d.lower() for d in skeleton.dofs_of(name))
            cols = list(asf_dofs)
            if force_3dof:
                cols += [d for d in ROTATION_DOFS if d not in asf_dofs]
            data = np.zeros((n_frames, len(cols)))
            template_cols = []
            if template_motion is not None and name in template_motion.channels:
                template_cols = [d.lower() for d in template_motion.dofs[name]]
            b = self.names.index(name) if name in self.names else None
            for c, dof in enumerate(cols):
                if b is not None and dof in ROTATION_DOFS:
                    data[:, c] = self.euler[:, b, ROTATION_DOFS.index(dof)]
                elif name == "root" and dof in TRANSLATION_DOFS:
                    data[:, c] = self.translation[:, TRANSLATION_DOFS.index(dof)]
                elif dof in template_cols:  # e.g. a bone's l / tx channels: kept as they were
                    data[:, c] = template_motion.channels[name][:, template_cols.index(dof)]
            channels[name] = data
            dofs[name] = tuple(cols)
        kwargs = {}
        if template_motion is not None:
            kwargs = dict(
                fully_specified=template_motion.fully_specified,
                frame_rate=template_motion.frame_rate,
                header=list(template_motion.header),
                source=template_motion.source,
            )
        return Motion(frame_numbers, channels, dofs, angle_unit="deg", force_3dof=force_3dof, **kwargs)


def motion_template(motion: Motion) -> Motion:
    """``motion`` without the columns :class:`Channels` holds (the rotations, the root's translation): all
    that :meth:`Channels.to_motion` takes from a template, so that a caller holding the clip as channels
    can let the motion's values go (a long clip's memory)."""
    channels, dofs = {}, {}
    for name, cols in motion.dofs.items():
        keep = [
            j for j, d in enumerate(cols)
            if d.lower() not in ROTATION_DOFS and not (name == "root" and d.lower() in TRANSLATION_DOFS)
        ]  # fmt: skip
        channels[name] = motion.channels[name][:, keep]
        dofs[name] = tuple(cols[j] for j in keep)
    return replace(motion, channels=channels, dofs=dofs)


def _order_of(skeleton: Skeleton, name: str) -> str:
    order = skeleton.root.axis if name == "root" else skeleton.bones[name].axis_order
    return str(order).upper()


def euler_to_quats(euler_deg: np.ndarray, orders: list[str], groups=None) -> np.ndarray:
    """``(..., B, 3)`` degrees to ``(..., B, 4)`` quaternions, bone ``b`` in ``orders[b]``."""
    if groups is None:
        groups = {}
        for b, order in enumerate(orders):
            groups.setdefault(order, []).append(b)
    out = np.empty(euler_deg.shape[:-1] + (4,))
    rad = np.radians(euler_deg)
    for order, idx in groups.items():
        out[..., idx, :] = rotations.euler_to_quat(rad[..., idx, :], order)
    return out
