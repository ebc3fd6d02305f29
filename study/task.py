"""One clip of a study, as one task: parse, run every method at every N, return its rows or its error.

The same function runs in a process pool on this machine and on Dask
workers; it reads the files itself (workers see the same paths) and never
raises for a bad clip: the error comes back as text naming the file (and the
line, for a format error), so that one clip's failure is one row.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from ..interp.metrics import SUMMARY_COLUMNS
from ..io_asf_amc.errors import AcclaimFormatError
from ..parallel.heap import keep_freed_memory
from ..report import gap_bench
from ..report.gaps import CSV_COLUMNS as _GAP_BENCH_COLUMNS

#: One row of ``study.csv``: one (clip, method, N).
STUDY_COLUMNS = ("clip", "subject", "frames", "fps", "method", "N", *SUMMARY_COLUMNS, "seconds")
#: One row of ``reduction.csv``: one (clip, mode, budget) of key reduction (:mod:`interp.reduce`, FREE
#: handles); ``budget`` the ratio asked, ``key_ratio`` the one kept (keyframe points / frames × channels),
#: MPJPE over every frame against the capture.
REDUCTION_COLUMNS = (
    "clip", "subject", "frames", "fps", "mode", "budget", "keys", "key_ratio",
    "mpjpe_mean_cm", "mpjpe_p95_cm", "mpjpe_max_cm", "seconds",
)  # fmt: skip
#: One row of ``gaps.csv``: one (clip, gap length, fill method) of the gap benchmark
#: (:func:`report.gap_bench.gap_rows`, no Blender baseline, so no ``vs_blender``).
GAP_COLUMNS = (
    "clip", "subject", "frames", "fps",
    *(c for c in _GAP_BENCH_COLUMNS if c not in ("clip", "vs_blender")),
)  # fmt: skip
#: The gap lengths (frames) and trials per length of ``--gaps-bench`` unless given.
GAP_LENGTHS = gap_bench.LENGTHS
GAP_TRIALS = 20


@dataclass(frozen=True)
class StudyOptions:
    """What every clip is asked; part of each clip's result key."""

    methods: tuple[str, ...]
    ns: tuple[int, ...]
    keep_last: bool = True
    reduce: tuple[float, ...] = ()  # key-reduction budgets (ratios), POSES and CURVES each
    gaps: tuple[int, ...] = ()  # the gap benchmark's gap lengths (frames)
    gap_trials: int = GAP_TRIALS  # its seeded gaps per length
    gap_seed: int = 0

    def as_key(self) -> dict:
        key = {"methods": list(self.methods), "ns": list(self.ns), "keep_last": self.keep_last}
        if self.reduce:
            key["reduce"] = list(self.reduce)
        if self.gaps:
            key["gaps"] = {"lengths": list(self.gaps), "trials": self.gap_trials, "seed": self.gap_seed}
        return key


@dataclass(frozen=True)
class ClipTask:
    """A clip to study: its files, its names and the options."""

    key: str  # content hash of ASF + AMC + options (results/rows/<key>.csv)
    amc: str
    asf: str | None
    name: str
    subject: str
    options: StudyOptions


@dataclass
class ClipOutcome:
    """What a task returns: the rows, or the error (one line) and no rows."""

    rows: list[dict] = field(default_factory=list)
    reductions: list[dict] = field(default_factory=list)
    gaps: list[dict] = field(default_factory=list)
    error: str | None = None
    seconds: float = 0.0


def _message(exc: BaseException, task: ClipTask) -> str:
    if isinstance(exc, AcclaimFormatError):
        return str(exc)  # "path, line N: what (found …); expected …"
    if isinstance(exc, OSError) and exc.filename:
        return f"{exc.filename}: {exc.strerror or exc}"
    tb = exc.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    where = f" (at {tb.tb_frame.f_code.co_filename.rsplit('/', 1)[-1]}:{tb.tb_lineno})" if tb else ""
    return f"{task.amc}: {type(exc).__name__}: {exc}{where}"


def study_clip(task: ClipTask) -> ClipOutcome:
    """The rows of one clip (:data:`STUDY_COLUMNS`), or its error."""
    keep_freed_memory()  # a worker allocates and frees whole-clip arrays over and over
    from ..interp.channels import Channels
    from ..io_asf_amc.amc import read_amc
    from ..io_asf_amc.asf import read_asf
    from ..report.evaluation import evaluate_rows

    started = time.perf_counter()
    try:
        if task.asf is None:
            raise FileNotFoundError(
                f"{task.amc}: no skeleton found (looked for {task.subject}.asf beside it and in "
                f"subjects/{task.subject}/); give one with --asf"
            )
        skeleton = read_asf(task.asf)
        motion = read_amc(task.amc, skeleton)
        channels = Channels.from_motion(skeleton, motion)
        fps = motion.frame_rate
        del motion  # the channels hold its values (peak memory: a clip's less)
        options = task.options
        rows = evaluate_rows(
            [(task.name, skeleton, channels)],
            list(options.methods),
            list(options.ns),
            keep_last=options.keep_last,
        )
        extra = {"subject": task.subject, "frames": channels.n_frames, "fps": fps}
        out = [{c: {**r, **extra}[c] for c in STUDY_COLUMNS} for r in rows]
        reductions = [{**extra, **r} for r in reduction_rows(task.name, skeleton, channels, options.reduce)]
        gaps = [{**extra, **r} for r in gap_rows(task.name, skeleton, channels, options)]
    except Exception as exc:  # one clip's failure is one failure row, whatever it is
        message = str(exc) if isinstance(exc, FileNotFoundError) and not exc.filename else _message(exc, task)
        return ClipOutcome(error=" ".join(message.split()), seconds=time.perf_counter() - started)
    return ClipOutcome(rows=out, reductions=reductions, gaps=gaps, seconds=time.perf_counter() - started)


def reduction_rows(name, skeleton, channels, budgets) -> list[dict]:
    """Key reduction of the clip at every budget, POSES and CURVES (:data:`REDUCTION_COLUMNS` less the
    clip's own columns)."""
    if not budgets:
        return []
    from ..interp import reduce as key_reduction
    from ..interp.error_model import AmcErrorModel
    from ..interp.metrics import Summary

    model = AmcErrorModel(skeleton, channels)
    out = []
    for budget in budgets:
        for mode in key_reduction.MODES:
            started = time.perf_counter()
            red = key_reduction.reduce(model, mode=mode, ratio=budget)
            error = Summary.of(red.errors["mpjpe"])
            out.append(
                {
                    "clip": name,
                    "mode": mode.lower(),
                    "budget": budget,
                    "keys": red.n_keys,
                    "key_ratio": red.ratio,
                    "mpjpe_mean_cm": error.mean,
                    "mpjpe_p95_cm": error.p95,
                    "mpjpe_max_cm": error.max,
                    "seconds": time.perf_counter() - started,
                }
            )
    return out


def gap_rows(name, skeleton, channels, options: StudyOptions) -> list[dict]:
    """The gap benchmark of the clip (:func:`report.gap_bench.gap_rows`, without Blender's refill): the
    study's methods, pattern fill and auto, as the report's Fill Gaps section."""
    if not options.gaps:
        return []
    from ..report.gaps import fill_methods

    return gap_bench.gap_rows([(name, skeleton, channels)], fill_methods(options.methods), options.gaps,
                              trials=options.gap_trials, seed=options.gap_seed)  # fmt: skip


def noop(task):
    """A task that does nothing (the engines' round-trip cost, in benchmarks)."""
    return ClipOutcome()
