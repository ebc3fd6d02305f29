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

#: One row of ``study.csv``: one (clip, method, N).
STUDY_COLUMNS = ("clip", "subject", "frames", "fps", "method", "N", *SUMMARY_COLUMNS, "seconds")


@dataclass(frozen=True)
class StudyOptions:
    """What every clip is asked; part of each clip's result key."""

    methods: tuple[str, ...]
    ns: tuple[int, ...]
    keep_last: bool = True

    def as_key(self) -> dict:
        return {"methods": list(self.methods), "ns": list(self.ns), "keep_last": self.keep_last}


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
    from ..interp.channels import Channels
    from ..io_asf_amc.amc import read_amc
    from ..io_asf_amc.asf import read_asf
    from .evaluation import evaluate_rows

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
        options = task.options
        rows = evaluate_rows(
            [(task.name, skeleton, channels)],
            list(options.methods),
            list(options.ns),
            keep_last=options.keep_last,
        )
        extra = {"subject": task.subject, "frames": channels.n_frames, "fps": motion.frame_rate}
        out = [{c: {**r, **extra}[c] for c in STUDY_COLUMNS} for r in rows]
    except Exception as exc:  # one clip's failure is one failure row, whatever it is
        message = str(exc) if isinstance(exc, FileNotFoundError) and not exc.filename else _message(exc, task)
        return ClipOutcome(error=" ".join(message.split()), seconds=time.perf_counter() - started)
    return ClipOutcome(rows=out, seconds=time.perf_counter() - started)


def noop(task):
    """A task that does nothing (the engines' round-trip cost, in benchmarks)."""
    return ClipOutcome()
