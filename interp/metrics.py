"""Error metrics of an interpolation against the capture, on dropped frames only.

* geodesic angle (degrees) between the true and rebuilt local rotation ``L``
  of every bone that has rotation dofs, per dropped frame;
* MPJPE (cm): per dropped frame, the mean over joints (root and every bone
  end) of the world-space distance between true and rebuilt forward
  kinematics;
* summaries: mean, 95th percentile, max.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..io_asf_amc.skeleton import Skeleton
from . import rotations
from .channels import Channels
from .keyframes import KeySchedule
from .kinematics import cm_per_unit, forward_kinematics, joint_frames, rest_offsets
from .methods import Interpolation, run


def geodesic_degrees(qa, qb) -> np.ndarray:
    """Angle (degrees) of ``qa⁻¹ · qb``: ``acos((tr(RaᵀRb) - 1) / 2)``, computed as ``2·atan2`` (precise)."""
    return np.degrees(rotations.quat_angle(qa, qb))


def geodesic_degrees_matrix(ra, rb) -> np.ndarray:
    """The same from rotation matrices ``(..., 3, 3)`` (clipped ``acos`` of the trace)."""
    tr = np.einsum("...ij,...ij->...", ra, rb)
    return np.degrees(np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0)))


def joint_errors_cm(pa, pb, skeleton: Skeleton) -> np.ndarray:
    """World distances ``(F, J)`` in cm between two sets of joint positions in ASF units."""
    return np.linalg.norm(np.asarray(pa) - np.asarray(pb), axis=-1) * cm_per_unit(skeleton)


def check_finite_positions(positions, skeleton: Skeleton, names, what: str) -> None:
    """``ValueError`` naming the bone and frame (from 1) of the first joint position ``(F, J, 3)``
    that is not finite, in ASF units or in cm."""
    scale = cm_per_unit(skeleton)
    with np.errstate(over="ignore", invalid="ignore"):
        if not len(positions) or np.isfinite([positions.max() * scale, positions.min() * scale]).all():
            return  # (NaN propagates through max and min: no temporary the size of the positions)
        bad = ~np.isfinite(positions * scale).all(axis=-1)
    if bad.any():
        frame, joint = np.argwhere(bad)[0]
        raise ValueError(
            f"{what}: the position of {names[joint]} at frame {int(frame) + 1} is not a finite number "
            "(bone lengths, directions, units or root offsets too large or too small for float64)"
        )


#: Dropped frames whose errors are computed at a time: the temporaries of FK stay a few MB.
ERROR_BLOCK = 4096
#: The true rotations of a clip are kept up to this size (the longest CMU clips are well under it).
KEEP_TRUTH_BYTES = 32 << 20


class _TruthBlocks:
    """The true local rotations of any frames, converted when indexed (``truth[frames]``), up to each
    quaternion's sign: what the errors need, without the whole ``(F, B, 4)`` array."""

    def __init__(self, channels: Channels):
        self.channels, self.groups = channels, channels.order_groups()

    def __len__(self) -> int:
        return self.channels.n_frames

    def __getitem__(self, frames) -> np.ndarray:
        from .channels import euler_to_quats

        return euler_to_quats(self.channels.euler[frames], self.channels.orders, self.groups)


def positions_in_blocks(skeleton: Skeleton, channels: Channels, rotations_q, translation) -> np.ndarray:
    """:func:`forward_kinematics` ``(F, J, 3)`` of every frame, :data:`ERROR_BLOCK` frames at a time (the
    same numbers: each frame's own; the temporaries of a block only)."""
    n = len(rotations_q)
    out = np.empty((n, len(channels.names), 3))
    for start in range(0, n, ERROR_BLOCK):
        part = slice(start, start + ERROR_BLOCK)
        out[part] = forward_kinematics(
            skeleton, channels, rotations_q=rotations_q[part], translation=translation[part]
        )
    return out


def dropped_errors(
    skeleton: Skeleton, channels: Channels, truth_q, result: Interpolation, *, truth_positions=None
) -> tuple[np.ndarray, np.ndarray]:
    """Errors of ``result`` (a method run on ``channels``) on its dropped frames.

    Against the true local rotations ``truth_q`` ``(F, B, 4)`` and the true
    root translation ``channels.translation``: the geodesic angles ``(D, B')``
    (degrees, bones with rotation dofs) and the per-frame MPJPE ``(D,)`` (cm,
    the mean over joints).  ``truth_positions`` ``(F, J, 3)``: the true
    forward kinematics when already known (else computed on the dropped frames only).
    Computed :data:`ERROR_BLOCK` dropped frames at a time (each frame's numbers do not depend on the
    others'; both measures ignore a quaternion's sign).
    """
    frames = np.flatnonzero(result.schedule.dropped)
    rotating = channels.dof_mask.any(axis=1)
    truth_q = truth_q if isinstance(truth_q, _TruthBlocks) else np.asarray(truth_q)
    geo = np.empty((len(frames), int(rotating.sum())))
    per_frame = np.empty(len(frames))
    for start in range(0, len(frames), ERROR_BLOCK):
        part = slice(start, start + ERROR_BLOCK)
        d = frames[part]
        truth = truth_q[d]
        rebuilt = result.dropped_rotations(part)
        geo[part] = geodesic_degrees(truth[:, rotating], rebuilt[:, rotating])
        if truth_positions is None:
            true_pos = forward_kinematics(
                skeleton, channels, rotations_q=truth, translation=channels.translation[d]
            )
        else:
            true_pos = truth_positions[d]
        new_pos = forward_kinematics(
            skeleton, channels, rotations_q=rebuilt, translation=result.translation[d]
        )
        per_frame[part] = joint_errors_cm(true_pos, new_pos, skeleton).mean(axis=1)
    return geo, per_frame


class TruthCache:
    """The true forward kinematics of the last clip seen, reused while its content stays the same.

    Resample & Interpolate reads its source action afresh at every run; the
    runs of several methods (or Ns) on one source share the truth's FK of
    every frame (the slice of the dropped frames is the same bits as FK on
    those frames alone: the computation is per frame).  The key is the
    content itself: the true rotations, root translation and skeleton
    geometry (joint frames, rest offsets, root position), compared exactly.
    """

    def __init__(self):
        self._key = None
        self._positions = None

    @staticmethod
    def _key_of(skeleton: Skeleton, channels: Channels, truth_q) -> tuple:
        names = channels.names
        return (
            tuple(names),
            np.asarray(truth_q, dtype=np.float64),
            np.asarray(channels.translation, dtype=np.float64),
            joint_frames(skeleton, names),
            rest_offsets(skeleton, names),
            np.asarray(skeleton.root.position, dtype=np.float64),
        )

    def positions(self, skeleton: Skeleton, channels: Channels, truth_q) -> np.ndarray:
        """FK ``(F, J, 3)`` of ``truth_q`` with ``channels.translation`` (cached; do not modify)."""
        key = self._key_of(skeleton, channels, truth_q)
        old = self._key
        same = old is not None and key[0] == old[0]
        same = same and all(
            a.shape == b.shape and np.array_equal(a, b) for a, b in zip(key[1:], old[1:], strict=True)
        )
        if not same:
            positions = forward_kinematics(skeleton, channels, rotations_q=key[1])
            self._key = (key[0], *(a.copy() for a in key[1:]))
            self._positions = positions
        return self._positions


@dataclass(frozen=True)
class Summary:
    mean: float
    p95: float
    max: float

    @classmethod
    def of(cls, values) -> Summary:
        v = np.asarray(values, dtype=np.float64).ravel()
        if v.size == 0:
            return cls(0.0, 0.0, 0.0)
        return cls(float(v.mean()), float(np.percentile(v, 95)), float(v.max()))


#: The names of an :class:`Evaluation`'s summary numbers: the error columns of the tables and CSVs.
SUMMARY_COLUMNS = (
    "geo_mean_deg",
    "geo_p95_deg",
    "geo_max_deg",
    "mpjpe_mean_cm",
    "mpjpe_p95_cm",
    "mpjpe_max_cm",
)
#: One table row (:meth:`Evaluation.row`): which clip, N (frames dropped between keys) and method, then
#: :data:`SUMMARY_COLUMNS`.
ROW_COLUMNS = ("clip", "N", "method", *SUMMARY_COLUMNS)


@dataclass(frozen=True)
class Evaluation:
    """Metrics of one method on one clip and schedule."""

    method: str
    n_dropped: int
    geodesic: Summary  # degrees, over (dropped frame, bone with rotation dofs)
    mpjpe: Summary  # cm, over dropped frames (each the mean over joints)

    def summary(self) -> dict[str, float]:
        """:data:`SUMMARY_COLUMNS` → value."""
        g, p = self.geodesic, self.mpjpe
        return dict(zip(SUMMARY_COLUMNS, (g.mean, g.p95, g.max, p.mean, p.p95, p.max), strict=True))

    def row(self, clip: str, n: int, method: str) -> dict:
        """The table row of :data:`ROW_COLUMNS` (``method`` as the table names it)."""
        return {"clip": clip, "N": n, "method": method, **self.summary()}


class Evaluator:
    """Ground truth of one clip (rotations, FK) computed once, then any method scored against it."""

    def __init__(self, skeleton: Skeleton, channels: Channels):
        self.skeleton = skeleton
        self.channels = channels
        if channels.n_frames * channels.n_bones * 32 <= KEEP_TRUTH_BYTES:  # kept: each method reuses it
            truth = self.truth_rotations
        else:  # a long clip: converted again for each method, a block at a time
            truth = _TruthBlocks(channels)
        self.truth_positions = positions_in_blocks(skeleton, channels, truth, channels.translation)
        check_finite_positions(self.truth_positions, skeleton, channels.names, skeleton.source or "the clip")
        self.rotating = channels.dof_mask.any(axis=1)

    @cached_property
    def truth_rotations(self) -> np.ndarray:
        """The true local rotations ``(F, B, 4)``, sign-continuous (kept once asked for; the errors of
        :meth:`errors` take them a block at a time instead)."""
        return self.channels.quaternions()

    def errors(self, result: Interpolation) -> tuple[np.ndarray, np.ndarray]:
        """The samples behind :meth:`score`: geodesic degrees ``(D, B')`` and per-frame MPJPE ``(D,)`` cm."""
        truth = self.__dict__.get("truth_rotations")
        return dropped_errors(
            self.skeleton, self.channels, _TruthBlocks(self.channels) if truth is None else truth, result,
            truth_positions=self.truth_positions,
        )  # fmt: skip

    def score(self, result: Interpolation, errors=None) -> Evaluation:
        """Summaries of ``result``'s errors (``errors``: :meth:`errors` when already computed);
        ``ValueError`` naming the frame if one is not a finite number."""
        geo, per_frame = self.errors(result) if errors is None else errors
        bad = ~np.isfinite(geo).all(axis=-1)
        if len(per_frame):
            bad |= ~np.isfinite(per_frame)
        if bad.any():
            frame = int(np.flatnonzero(result.schedule.dropped)[np.argmax(bad)]) + 1
            raise ValueError(
                f"{result.method.lower()}: its result at frame {frame} is not a finite number "
                "(the clip's values are too large for its arithmetic)"
            )
        return Evaluation(
            result.method, int(result.schedule.dropped.sum()), Summary.of(geo), Summary.of(per_frame)
        )

    def evaluate(self, schedule: KeySchedule, method_id: str) -> Evaluation:
        return self.score(run(self.channels, schedule, method_id))
