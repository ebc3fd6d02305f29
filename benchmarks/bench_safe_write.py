"""What the safe write costs: 135_06's AMC written in place vs through ``io_asf_amc.files.atomic_write``.

Run from the project root: ``.venv/bin/python benchmarks/bench_safe_write.py``.  Prints
the median of ``--runs`` alternating runs of each (after a warm-up), in one process, so
that the ratio is measured side by side; the difference is the temporary file's fsync
and rename.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from _timing import median_ms

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"

sys.path.insert(0, str(ROOT / "tools"))
import extension  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10)
    args = parser.parse_args()
    extension.load_source_package()
    from mocap_interp.io_asf_amc.amc import read_amc, write_amc
    from mocap_interp.io_asf_amc.files import atomic_write

    skeleton_path, motion_path = MOCAP / "135-martialArts.asf", MOCAP / "135_06-martialArts.amc"
    if not motion_path.exists():
        sys.exit(f"{motion_path} is missing (../shared/mocap beside the clone)")
    from mocap_interp.io_asf_amc.asf import read_asf

    skeleton = read_asf(skeleton_path)
    motion = read_amc(motion_path, skeleton)
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "out.amc"

        def in_place():
            write_amc(out, motion, skeleton, precision=10)

        def safe():
            with atomic_write(out) as f:
                write_amc(f, motion, skeleton, precision=10)

        plain_ms, safe_ms = [], []
        for _ in range(args.runs):
            plain_ms.append(median_ms(in_place, 1))
            safe_ms.append(median_ms(safe, 1))
        size = out.stat().st_size
    plain, guarded = sorted(plain_ms)[len(plain_ms) // 2], sorted(safe_ms)[len(safe_ms) // 2]
    print(f"135_06 AMC, {size / 1e6:.1f} MB, %.10g, median of {args.runs}:")
    print(f"  written in place        {plain:7.1f} ms")
    print(f"  atomic_write (fsync)    {guarded:7.1f} ms  ({guarded / plain:.2f}x)")


if __name__ == "__main__":
    main()
