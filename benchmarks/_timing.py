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


def blender_with_extension(*needed: Path):
    """``(bpy, tmp)``: Blender with the extension built and installed from this tree (a user's install);
    stops with a message when a file of ``needed`` (the shared clips) is missing."""
    import sys

    missing = [str(p) for p in needed if not Path(p).exists()]
    if missing:
        raise SystemExit(f"needs {', '.join(missing)}")
    import bpy

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
    import extension

    tmp = Path(tempfile.mkdtemp(prefix="mocap_interp_bench_out_"))
    extension.install(bpy, extension.build(tmp))
    return bpy, tmp
