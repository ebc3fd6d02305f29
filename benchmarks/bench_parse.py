"""Parse and write speed of the format layer on 135_06-martialArts (2.5 MB, 3261 frames).

Run from the project root: ``.venv/bin/python benchmarks/bench_parse.py``.
Prints the median of ``--runs`` runs (after one warm-up) for reading the ASF,
reading the AMC (file to Motion), parsing the AMC bytes already in memory,
and formatting and writing it back, with MB/s.  Target (issue 3): AMC parse
≤ 60 ms.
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
    from mocap_interp.io_asf_amc import amc, asf

    asf_path, amc_path = MOCAP / "135-martialArts.asf", MOCAP / "135_06-martialArts.amc"
    sk = asf.read_asf(asf_path)
    data = amc_path.read_bytes()
    motion = amc.parse_amc(data, sk)
    mb = len(data) / 1e6
    out = Path(tempfile.mkdtemp()) / "out.amc"
    rows = [
        ("read_asf", asf_path.stat().st_size / 1e6, lambda: asf.read_asf(asf_path)),
        ("read_amc (file)", mb, lambda: amc.read_amc(amc_path, sk)),
        ("read ASF + AMC", mb, lambda: amc.read_amc(amc_path, asf.read_asf(asf_path))),
        ("parse_amc (bytes)", mb, lambda: amc.parse_amc(data, sk)),
        ("format_amc (exact)", mb, lambda: amc.format_amc(motion, sk)),
        ("format_amc (%.6g)", mb, lambda: amc.format_amc(motion, sk, precision=6)),
        ("write_amc (exact)", mb, lambda: amc.write_amc(out, motion, sk)),
    ]
    print(f"135_06-martialArts: {mb:.2f} MB, {motion.n_frames} frames, median of {args.runs} runs")
    for name, size, fn in rows:
        ms = median_ms(fn, args.runs)
        print(f"  {name:20s} {ms:8.1f} ms  {size / (ms / 1e3):7.1f} MB/s")


if __name__ == "__main__":
    main()
