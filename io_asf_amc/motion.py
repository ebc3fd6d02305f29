"""Motion: what an AMC file says, frame by frame.

One float64 array per bone, frames × channels, in the order the file lists
the channels (the ASF ``dof`` order, or the root ``order``; with
``:FORCE-ALL-JOINTS-BE-3DOF`` the missing rx/ry/rz appended).  Values are
kept exactly as in the file: angles are not wrapped, not converted.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

DEFAULT_FRAME_RATE = 120.0


@dataclass
class Motion:
    """A whole AMC file."""

    frame_numbers: np.ndarray  # (F,) int, as numbered in the file
    channels: dict[str, np.ndarray]  # bone name -> (F, n) float64, file order of bones
    dofs: dict[str, tuple[str, ...]]  # bone name -> names of the n columns
    angle_unit: str = "deg"  # "deg" (:DEGREES) or "rad" (:RADIANS)
    fully_specified: bool = True
    force_3dof: bool = False
    frame_rate: float = DEFAULT_FRAME_RATE
    header: list[str] = field(default_factory=list)  # comment lines before the keywords
    source: str | None = None

    @property
    def n_frames(self) -> int:
        return int(len(self.frame_numbers))

    @property
    def bone_names(self) -> list[str]:
        return list(self.channels)

    def channel(self, bone: str, dof: str) -> np.ndarray:
        """One channel (F,) of a bone, e.g. ``channel("root", "rx")``; zeros if absent."""
        names = self.dofs[bone]
        if dof in names:
            return self.channels[bone][:, names.index(dof)]
        return np.zeros(self.n_frames)
