"""Read and write speed of the format layer on 135_06-martialArts (2.5 MB, 3261 frames); the tuned
number parser against its plain reference, alone and as a share of ``cli.py interpolate``.

Run from the project root: ``.venv/bin/python benchmarks/bench_parse.py [--runs 10] [--process-runs 7]``.

Prints the median of ``--runs`` runs (after one warm-up), side by side in one process:

* reading the ASF, and the AMC (file to Motion) with the tuned ``_numbers.parse_floats`` and with
  ``parse_floats_plain`` (``float()`` per token) in its place;
* the numbers alone (every value token of the clip) both ways;
* formatting and writing the AMC (exact text, ``%.6g``, ``%.10g``);
* the whole ``python cli.py interpolate`` process (bezier_slerp, N = 40), tuned and plain reader
  alternating, median wall time of ``--process-runs`` runs each: the share of that time the tuned
  parser buys;
* with ``--blender``: the Blender import of 135_06 (``import_anim.asf``, ASF + AMC, the installed
  extension) with the tuned and the plain parser alternating, median of ``--process-runs`` each.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _timing import median_ms

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"
ASF, AMC = MOCAP / "135-martialArts.asf", MOCAP / "135_06-martialArts.amc"

sys.path.insert(0, str(ROOT / "tools"))
import extension  # noqa: E402

CHILD = """
import importlib.util, sys
spec = importlib.util.spec_from_file_location("mocap_interp_cli", {cli!r})
cli = importlib.util.module_from_spec(spec)
spec.loader.exec_module(cli)
if {plain!r}:
    from mocap_interp.io_asf_amc import _numbers, amc
    amc.parse_floats = _numbers.parse_floats_plain
sys.argv = ["cli.py", *{argv!r}]
sys.exit(cli.main())
"""


def process_seconds(argv: list[str], *, plain: bool) -> float:
    code = CHILD.format(cli=str(ROOT / "cli.py"), plain=plain, argv=argv)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--process-runs", type=int, default=7)
    parser.add_argument("--blender", action="store_true", help="also the Blender import, tuned vs plain")
    args = parser.parse_args()
    extension.load_source_package()
    from mocap_interp.io_asf_amc import _numbers, amc, asf

    sk = asf.read_asf(ASF)
    motion = amc.read_amc(AMC, sk)
    data = AMC.read_bytes()
    body = data[data.index(b"\n1\n") :]
    numbers = b" ".join(t for t in body.split() if not t[:1].isalpha())
    buf = sys.modules["numpy"].frombuffer(numbers, "uint8")
    st, en = amc._token_bounds(buf)
    mb = len(data) / 1e6
    out = Path(tempfile.mkdtemp()) / "out.amc"

    def plain_read():
        amc.parse_floats = _numbers.parse_floats_plain
        try:
            return amc.read_amc(AMC, sk)
        finally:
            amc.parse_floats = _numbers.parse_floats

    rows = [
        ("read_asf", lambda: asf.read_asf(ASF)),
        ("read_amc tuned", lambda: amc.read_amc(AMC, sk)),
        ("read_amc plain", plain_read),
        (f"numbers tuned ({len(st)})", lambda: _numbers.parse_floats(numbers, st, en)),
        (f"numbers plain ({len(st)})", lambda: _numbers.parse_floats_plain(numbers, st, en)),
        ("format_amc exact", lambda: amc.format_amc(motion, sk)),
        ("format_amc %.6g", lambda: amc.format_amc(motion, sk, precision=6)),
        ("write_amc %.10g", lambda: amc.write_amc(out, motion, sk, precision=10)),
    ]
    print(f"135_06-martialArts: {mb:.2f} MB, {motion.n_frames} frames, median of {args.runs} runs")
    times = {}
    for name, fn in rows:
        times[name] = ms = median_ms(fn, args.runs)
        print(f"  {name:26s} {ms:8.1f} ms  {mb / (ms / 1e3):7.1f} MB/s")

    argv = ["interpolate", str(ASF), str(AMC), "--method", "bezier_slerp", "-N", "40", "-o", str(out)]
    tuned, plain = [], []
    process_seconds(argv, plain=False)  # warm the file cache
    for _ in range(args.process_runs):
        tuned.append(process_seconds(argv, plain=False))
        plain.append(process_seconds(argv, plain=True))
    t, p = statistics.median(tuned), statistics.median(plain)
    print(f"cli.py interpolate (bezier_slerp, N = 40), median of {args.process_runs} processes each:")
    print(f"  tuned reader {t:.3f} s, plain reader {p:.3f} s: the tuned parser buys {(p - t) / p:.0%}")
    if args.blender:
        blender_import(args.process_runs)


def blender_import(runs: int) -> None:
    """The Blender import of the clip with the installed extension's parser, tuned vs plain."""
    import os

    os.environ["BLENDER_USER_RESOURCES"] = tempfile.mkdtemp(prefix="mocap_interp_bench_")
    import importlib

    import bpy

    extension.install(bpy, extension.build(Path(tempfile.mkdtemp())))
    amc = importlib.import_module("bl_ext.user_default.mocap_interp.io_asf_amc.amc")
    numbers = importlib.import_module("bl_ext.user_default.mocap_interp.io_asf_amc._numbers")

    def timed(parse) -> float:
        extension.fresh_scene(bpy)
        amc.parse_floats = parse
        t0 = time.perf_counter()
        result = bpy.ops.import_anim.asf(
            filepath=str(ASF), directory=str(ASF.parent), files=[{"name": ASF.name}, {"name": AMC.name}]
        )
        t = time.perf_counter() - t0
        amc.parse_floats = numbers.parse_floats
        assert result == {"FINISHED"}, result
        return t

    timed(numbers.parse_floats)
    tuned, plain = [], []
    for _ in range(runs):
        tuned.append(timed(numbers.parse_floats))
        plain.append(timed(numbers.parse_floats_plain))
    t, p = statistics.median(tuned), statistics.median(plain)
    print(f"Blender import of 135_06 (bpy {bpy.app.version_string}), median of {runs} runs each:")
    print(f"  tuned reader {t * 1e3:.0f} ms, plain reader {p * 1e3:.0f} ms: ", end="")
    print(f"the tuned parser buys {(p - t) / p:.0%}")


if __name__ == "__main__":
    main()
