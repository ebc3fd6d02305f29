"""The report's Fill Gaps section, numpy only: error against gap length and one filled channel.

Per clip, the seeded gap benchmark (:func:`.gap_bench.gap_rows`: random gaps,
half whole-body, half one limb, MPJPE on the gap frames per fill method and,
with ``baseline``, Blender's refill of the same frames), its mean over the
clips (:func:`mean_rows`), and one graph (:func:`.graphs.gap_graph`) of a
channel over a whole-body gap of :data:`GRAPH_LENGTH` frames in the middle
of the clip: the capture, Blender's refill and :data:`GRAPH_METHODS`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..interp import gaps as G
from ..interp.keyframes import explicit
from ..interp.kinematics import chain
from . import gap_bench
from . import graphs as graph_data

BLENDER = gap_bench.BLENDER
#: The methods drawn on the gap graph (those of the report's), besides the capture and Blender's refill.
GRAPH_METHODS = ("CUBIC_QUAT", G.AUTO)
GRAPH_LENGTH = 40
LABELS = {G.PATTERN: "Pattern fill", G.AUTO: "Auto (per gap)"}
CSV_COLUMNS = (*gap_bench.GAP_COLUMNS, "acc_p99_cm")


def fill_methods(method_ids) -> list[str]:
    """The report's registry methods, then pattern fill and auto (upper case, once each)."""
    return list(dict.fromkeys([m.upper() for m in method_ids] + [G.PATTERN, G.AUTO]))


def graph_gap(n_frames: int, length: int = GRAPH_LENGTH) -> tuple[int, int]:
    """``(first, last)`` (0-based) of a gap of ``length`` frames (at most the clip less
    :data:`.gap_bench.MARGIN` known frames each side) in the middle of the clip."""
    length = max(1, min(int(length), n_frames - 2 * gap_bench.MARGIN))
    first = (n_frames - length) // 2
    return first, first + length - 1


def n_trials(n_frames: int, lengths, trials: int) -> int:
    """The trials :func:`.gap_bench.gap_rows` runs on a clip (a length the clip cannot hold has none)."""
    return sum(trials for n in lengths if n_frames >= n + 2 * gap_bench.MARGIN)


@dataclass
class GapStudy:
    """One clip's gap section: the benchmark rows and the gap graph (with what each fill did)."""

    rows: list[dict] = field(default_factory=list)
    graph: graph_data.ChannelGraph | None = None
    filled: dict[str, list[G.FilledGap]] = field(default_factory=dict)  # graph method → its gaps


def study(name, skeleton, channels, method_ids, lengths, *, trials: int, seed: int = 0, joint="lfemur",
          axis="x", baseline=None, labels=None, progress=None) -> GapStudy:  # fmt: skip
    """The gap benchmark of one clip and its gap graph; ``baseline(schedule) -> Interpolation`` is
    Blender's F-curves on a schedule's keys (the benchmark's and the graph's Blender refill)."""
    bench = None if baseline is None else (lambda _name, schedule: baseline(schedule))
    out = GapStudy()
    out.rows = gap_bench.gap_rows([(name, skeleton, channels)], method_ids, lengths, trials=trials,
                                  seed=seed, baseline=bench, progress=progress)  # fmt: skip
    F = channels.n_frames
    first, last = graph_gap(F)
    fills = {}
    if baseline is not None:
        fills[BLENDER] = baseline(explicit(np.r_[0:first, last + 1 : F], F)).channels()
    whole = [G.Gap(n, first, last) for n in channels.names]
    shown = [m for m in GRAPH_METHODS if m in method_ids] or list(method_ids[:1])
    for m in shown:
        result = G.fill(channels, whole, m, chain=chain(skeleton, channels.names))
        fills[m], out.filled[m] = result.channels, result.filled
    out.graph = graph_data.gap_graph(name, channels, fills, first, last, joint, axis, labels=labels)
    if progress is not None:
        progress.step(f"{name} gap graph")
    return out


def mean_rows(rows: list[dict]) -> list[dict]:
    """Per (gap, method) over the clips: MPJPE (mean and p95) the mean of the clips' (each clip weighs
    the same), trials summed, vs_blender the mean over Blender's on the same clips."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["gap"], r["method"]), []).append(r)
    out = []
    for (gap, method), group in sorted(groups.items(), key=lambda kv: kv[0][0]):
        row = dict(clip="all clips", gap=gap, method=method, trials=sum(r["trials"] for r in group))
        for c in ("mpjpe_cm", "mpjpe_p95_cm", "boundary_within_p99", "capture_within_p99", "seconds"):
            row[c] = float(np.mean([r[c] for r in group]))
        out.append(row)
    ref = {r["gap"]: r["mpjpe_cm"] for r in out if r["method"] == BLENDER.lower()}
    for r in out:
        r["vs_blender"] = r["mpjpe_cm"] / ref[r["gap"]] if ref.get(r["gap"]) else float("nan")
    return out


def curves(rows: list[dict]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Method → (gap lengths, MPJPE cm), sorted by length, in the rows' method order."""
    out = {}
    for m in dict.fromkeys(r["method"] for r in rows):
        mine = sorted((r["gap"], r["mpjpe_cm"]) for r in rows if r["method"] == m)
        out[m] = (np.array([g for g, _ in mine]), np.array([v for _, v in mine]))
    return out
