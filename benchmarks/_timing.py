"""Helpers of the benchmarks (``benchmarks/`` is on ``sys.path`` when one runs as a script)."""

from __future__ import annotations

import io
import statistics
import subprocess
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def median_ms(fn, runs: int) -> float:
    """Median wall time of ``runs`` calls of ``fn()`` in milliseconds, after one warm-up call."""
    fn()
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def export_revision(rev: str) -> Path:
    """The source tree of git revision ``rev`` in a new temporary folder (``git archive``)."""
    out = Path(tempfile.mkdtemp(prefix="mocap_interp_before_"))
    data = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(out, filter="data")
    return out
