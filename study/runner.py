"""``cli.py study``: the interpolation study over a whole database of clips, resumable.

Finds the clips (:mod:`.clips`), skips those whose results are already in the
results folder (:mod:`.results`, keyed by content and options), runs the rest
as one task per clip on an engine (:mod:`.engines`: process pool or Dask),
saves each clip's rows as soon as they arrive, then writes ``study.csv``,
``reduction.csv`` (with key-reduction budgets), ``gaps.csv`` (with the gap
benchmark), ``failures.csv`` and ``study.md`` (:mod:`.document`) from every
clip of the run.  A clip that fails (bad file, no skeleton, its process died)
is one failure row; the others finish.
"""

from __future__ import annotations

import hashlib
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..console import ProgressBar
from ..io_asf_amc.errors import AcclaimFormatError
from . import clips as clip_files
from .engines import make_engine
from .results import ResultStore, clip_key
from .task import ClipTask, StudyOptions, study_clip


@dataclass
class StudyRun:
    """What a run did: its rows (every clip of the run), failures, and counts."""

    rows: list[dict] = field(default_factory=list)
    reductions: list[dict] = field(default_factory=list)  # with --reduce
    gaps: list[dict] = field(default_factory=list)  # with --gaps-bench
    failures: list[dict] = field(default_factory=list)
    clips: int = 0
    skipped: int = 0  # already in the results folder
    duplicates: int = 0  # clips with the same name and content as another clip of the run (one row set)
    studied: int = 0  # studied by this run
    seconds: float = 0.0
    out: Path | None = None


def tasks_of(clips, options: StudyOptions) -> list[ClipTask]:
    """One task per clip (key: content hash of its files, the options and its name); unreadable files
    keep no key."""
    tasks = []
    for c in clips:
        try:
            key = clip_key(c.amc, c.asf, options.as_key(), c.name)
        except (OSError, AcclaimFormatError):  # unreadable or not a file here: the task reports it
            key = "unreadable-" + hashlib.sha256(os.path.abspath(c.amc).encode()).hexdigest()[:24]
        tasks.append(ClipTask(key, c.amc, c.asf, c.name, c.subject, options))
    return tasks


def largest_first(tasks: list[ClipTask]) -> list[ClipTask]:
    """The tasks by AMC size, largest first: the long clips start early and do not end the run alone."""

    def size(task):
        try:
            return os.path.getsize(task.amc)
        except OSError:
            return 0

    return sorted(tasks, key=size, reverse=True)


def run_study(
    patterns,
    options: StudyOptions,
    out,
    *,
    asf: str | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    index: str | None = None,
    parquet: bool = False,
    progress: bool = True,
    task_fn=study_clip,
    warn=None,
) -> StudyRun:
    """The whole study into ``out``: rows/, study.csv, reduction.csv, gaps.csv, failures.csv, study.md.

    ``warn(message)`` tells the user of what the counts summarise (duplicates).
    """
    started = time.perf_counter()
    if asf is not None and not os.path.isfile(asf):
        why = "no such file" if not os.path.lexists(asf) else "not a regular file"
        raise FileNotFoundError(f"--asf {asf}: {why}")
    unreadable: list[OSError] = []
    clips = clip_files.find_clips(patterns, asf=asf, unreadable=unreadable)
    try:
        descriptions = clip_files.read_index(index) if index else None
    except AcclaimFormatError as exc:
        raise FileNotFoundError(f"--index {exc}") from None
    store = ResultStore(out)
    tasks = tasks_of(clips, options)
    done_before = {t.key for t in tasks if store.has(t.key)}
    todo: dict[str, ClipTask] = {}
    first: dict[str, ClipTask] = {}
    duplicates = 0
    for t in tasks:  # the same name and content twice (two folders): studied once, said so
        if t.key in first:
            duplicates += 1
            if warn is not None:
                warn(f"{t.amc}: the same clip as {first[t.key].amc} (name and content): one set of rows")
            continue
        first[t.key] = t
        if t.key not in done_before:
            todo[t.key] = t
    run = StudyRun(
        clips=len(tasks), skipped=len(first.keys() & done_before), duplicates=duplicates, out=store.out
    )
    bar = ProgressBar(len(todo), unit="clip", failures=True, enabled=progress, width=28, interval=0.2)
    failures = {}
    if todo:
        with make_engine(scheduler, workers, len(todo)) as engine:
            bar.draw()
            for task, outcome, crash in engine.map_unordered(task_fn, largest_first(list(todo.values()))):
                error = crash if outcome is None else outcome.error
                if error is None:
                    store.save(task.key, outcome.rows, outcome.reductions, outcome.gaps)
                    run.studied += 1
                else:
                    failures[task.key] = {
                        "clip": task.name,
                        "amc": task.amc,
                        "asf": task.asf or "",
                        "error": error,
                    }
                bar.step(failed=error is not None)
    run.failures = [failures[t.key] for t in first.values() if t.key in failures]
    for exc in unreadable:  # a folder that could not be searched: its clips are not in the study
        folder = os.fspath(exc.filename or "?")
        error = f"{folder}: cannot read the folder: {exc.strerror or exc}"
        run.failures.append({"clip": os.path.basename(os.path.normpath(folder)), "amc": folder, "asf": "",
                             "error": error})  # fmt: skip
    run.rows, run.reductions, run.gaps = store.merge(
        (t.key for t in tasks), reduction=bool(options.reduce), gaps=bool(options.gaps)
    )
    store.write_failures(run.failures)
    if parquet:
        store.write_parquet(run.rows)
    from .document import write_study_report  # matplotlib: only once the results are safe

    write_study_report(
        run.rows,
        store.out,
        failures=run.failures,
        descriptions=descriptions,
        reductions=run.reductions,
        gaps=run.gaps,
        keep_last=options.keep_last,
        argv=sys.argv,
    )
    run.seconds = time.perf_counter() - started
    return run
