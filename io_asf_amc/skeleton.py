"""Skeleton: what an ASF file says about a performer's bones.

Values are kept as written in the file (lengths in ASF units, angles in the
file's ``:units angle``); the helpers convert on request.  The root is not a
``Bone``: it has an ``order`` of channels instead of ``dof`` and no length.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

ROTATION_DOFS = ("rx", "ry", "rz")
TRANSLATION_DOFS = ("tx", "ty", "tz")
ALL_DOFS = ROTATION_DOFS + TRANSLATION_DOFS + ("l",)
AXIS_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")


@dataclass
class Root:
    """The ``:root`` section: channel order, axis order, rest position and orientation."""

    order: tuple[str, ...] = ("tx", "ty", "tz", "rx", "ry", "rz")
    axis: str = "XYZ"
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    orientation: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass
class Bone:
    """One ``begin … end`` block of ``:bonedata``.

    ``direction`` is a unit vector in the ASF global frame, ``axis`` the three
    angles of the bone's local joint frame C (applied in ``axis_order``),
    ``dofs`` the channels in file order (``rx ry rz tx ty tz l``), ``limits``
    one ``(min, max)`` pair per dof.  ``parent`` and ``children`` come from
    ``:hierarchy``.
    """

    id: int
    name: str
    direction: np.ndarray
    length: float
    axis: np.ndarray
    axis_order: str = "XYZ"
    dofs: tuple[str, ...] = ()
    limits: list[tuple[float, float]] = field(default_factory=list)
    parent: str | None = None
    children: list[str] = field(default_factory=list)
    bodymass: float | None = None
    cofmass: float | None = None


@dataclass
class Skeleton:
    """A whole ASF file."""

    name: str = ""
    version: str = "1.10"
    units: dict[str, object] = field(default_factory=lambda: {"mass": 1.0, "length": 1.0, "angle": "deg"})
    documentation: str = ""
    root: Root = field(default_factory=Root)
    bones: dict[str, Bone] = field(default_factory=dict)  # file order
    source: str | None = None

    @property
    def angle_unit(self) -> str:
        """``"deg"`` or ``"rad"``, from ``:units angle``."""
        return str(self.units.get("angle", "deg")).lower()[:3]

    @property
    def length_unit(self) -> float:
        """``:units length``: ASF units per inch is ``1 / length`` (CMU: 0.45)."""
        return float(self.units.get("length", 1.0))

    def to_degrees(self, values) -> np.ndarray:
        """File angles (axis, limits, orientation) in degrees."""
        a = np.asarray(values, dtype=np.float64)
        return np.degrees(a) if self.angle_unit == "rad" else a

    @property
    def bone_names(self) -> list[str]:
        """``"root"`` then every bone, parents before children (stable in file order)."""
        order = ["root"]
        queue = ["root"]
        children = self.children_of
        while queue:
            name = queue.pop(0)
            for child in children.get(name, []):
                order.append(child)
                queue.append(child)
        return order

    @property
    def children_of(self) -> dict[str, list[str]]:
        """Children per bone name (``"root"`` included), in hierarchy order."""
        out: dict[str, list[str]] = {"root": []}
        for bone in self.bones.values():
            out.setdefault(bone.name, [])
        for bone in self.bones.values():
            if bone.parent is not None:
                out.setdefault(bone.parent, []).append(bone.name)
        for bone in self.bones.values():  # hierarchy order when given
            if bone.children:
                out[bone.name] = list(bone.children)
        return out

    def dofs_of(self, name: str) -> tuple[str, ...]:
        """Channels of a bone in file order (the root's ``order``)."""
        return tuple(self.root.order) if name == "root" else tuple(self.bones[name].dofs)
