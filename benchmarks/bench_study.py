"""Throughput of ``cli.py study``: clips per second with 1 and 2 worker processes, and Dask's overhead.

Run from the project root: ``.venv/bin/python benchmarks/bench_study.py [--methods all] [-N 5 10 20 40]``.
The clips are the four CMU clips of ``../shared/mocap`` and the embedded
sample, every method × N (the study's real work per clip).  Prints, side by
side in one run:

* the cost of one clip (one worker: parse, every method × N, scoring), per clip;
* clips per second through the process pool with ``--workers`` 1 and 2;
* the same clips through a Dask ``LocalCluster`` (2 processes, 1 thread each)
  against the process pool, plus the cluster's start-up;
* the round trip of a no-op task through each engine (the overhead per task).

The engines alone are timed (results are not written, no ``study.md``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"

sys.path.insert(0, str(ROOT / "tools"))
import extension  # noqa: E402


def timed(engine, fn, tasks) -> tuple[float, list]:
    started = time.perf_counter()
    out = list(engine.map_unordered(fn, tasks))
    return time.perf_counter() - started, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", nargs="+", default=["all"])
    parser.add_argument("-N", dest="ns", nargs="+", type=int, default=[5, 10, 20, 40])
    parser.add_argument("--noop", type=int, default=200, help="no-op tasks per engine")
    parser.add_argument("--no-dask", dest="dask", action="store_false")
    args = parser.parse_args()
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    extension.load_source_package()
    from mocap_interp.interp.methods import METHODS
    from mocap_interp.study import clips as clip_files
    from mocap_interp.study.engines import DaskCluster, ProcessPool
    from mocap_interp.study.runner import largest_first, tasks_of
    from mocap_interp.study.task import StudyOptions, noop, study_clip

    methods = [m.lower() for m in METHODS] if args.methods == ["all"] else args.methods
    options = StudyOptions(tuple(methods), tuple(args.ns))
    files = [str(p) for p in sorted(MOCAP.glob("*.amc"))] + [str(ROOT / "samples" / "sample.amc")]
    tasks = largest_first(tasks_of(clip_files.find_clips(files), options))
    print(
        f"{len(tasks)} clips, {len(methods)} methods x N {' '.join(map(str, args.ns))}; "
        f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}"
    )

    seconds, outcomes = timed(ProcessPool(1), study_clip, tasks)
    print("one clip on one worker (parse + every method x N + scoring):")
    frames = 0
    for task, outcome, error in sorted(outcomes, key=lambda o: o[0].name):
        assert error is None and outcome.error is None, error or outcome.error
        n = outcome.rows[0]["frames"]
        frames += n
        print(
            f"  {task.name:22s} {n:5d} frames  {outcome.seconds:6.2f} s  "
            f"{1e3 * outcome.seconds / n:5.2f} ms/frame"
        )
    one = seconds
    print(f"process pool, --workers 1: {seconds:6.2f} s  {len(tasks) / seconds:5.2f} clips/s")
    seconds, _ = timed(ProcessPool(2), study_clip, tasks)
    bound = max(max(o.seconds for _, o, _ in outcomes), sum(o.seconds for _, o, _ in outcomes) / 2)
    print(
        f"process pool, --workers 2: {seconds:6.2f} s  {len(tasks) / seconds:5.2f} clips/s  "
        f"({one / seconds:.2f}x the 1-worker rate; two free cores would give {bound:.2f} s: the longest "
        "clip or half the work)"
    )
    pool_seconds = seconds

    noop_tasks = list(range(args.noop))
    seconds, _ = timed(ProcessPool(2), noop, noop_tasks)
    print(
        f"no-op round trip, process pool (2): {1e3 * seconds / args.noop:6.2f} ms/task (pool start included)"
    )

    if not args.dask:
        return
    try:
        import distributed  # noqa: F401
    except ImportError:
        print("Dask: not installed (pip install -r requirements/study.txt)")
        return
    started = time.perf_counter()
    with DaskCluster("local", 2) as cluster:
        start = time.perf_counter() - started
        seconds, _ = timed(cluster, study_clip, tasks)
        print(f"Dask LocalCluster (2 processes): start {start:5.2f} s (cluster + workers + package upload)")
        print(
            f"  clips: {seconds:6.2f} s  {len(tasks) / seconds:5.2f} clips/s  "
            f"(process pool 2: {pool_seconds:.2f} s; "
            f"{(seconds - pool_seconds) / len(tasks) * 1e3:+.0f} ms/clip)"
        )
        timed(cluster, noop, noop_tasks[:10])  # warm
        seconds, _ = timed(cluster, noop, noop_tasks)
        print(f"  no-op round trip: {1e3 * seconds / args.noop:6.2f} ms/task")
    print(f"  (all clips' frames: {frames}; the database: 2,600+ clips)")


if __name__ == "__main__":
    main()
