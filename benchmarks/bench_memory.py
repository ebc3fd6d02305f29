"""Peak memory of reading big AMC files, and of every numpy command of ``cli.py`` on them.

    python benchmarks/bench_memory.py [--sizes 50 250]
        [--commands interpolate evaluate reduce reduce_curves study fill]
        [--method slerp] [-N 40] [--keep DIR]

Generates, in a temporary folder, AMC files of about each size in MB: 135_06-martialArts repeated,
frames renumbered (so that the file is one valid motion).  For each, in a fresh process: the peak
RSS of ``read_amc`` (with ``read_asf``), that of a process that only imports the package (the fixed
overhead), the reader's peak over the file size (target: peak ≤ 3 × size + 100 MB), its wall time;
then the peak RSS and wall time of each command's whole process (its worker processes included, for
``study``): ``interpolate`` (parse, interpolation, writing), ``evaluate`` (one method at one N),
``reduce`` (``--ratio 0.048``), ``reduce_curves`` (the same, ``--mode curves``), ``study`` (one
clip, one method at one N), ``fill`` (``--glitches``: the finder over the whole clip, then the fill
of what it flags), against the same bound.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"
ASF, AMC = MOCAP / "135-martialArts.asf", MOCAP / "135_06-martialArts.amc"

LOAD = f"""
import resource, sys
sys.path.insert(0, {str(ROOT / "tools")!r})
import extension
extension.load_source_package()
from mocap_interp.io_asf_amc import amc, asf
"""
READ = """
sk = asf.read_asf(sys.argv[1])
m = amc.read_amc(sys.argv[2], sk)
print(m.n_frames)
"""
CLI = f"""
import importlib.util
spec = importlib.util.spec_from_file_location("mocap_interp_cli", {str(ROOT / "cli.py")!r})
cli = importlib.util.module_from_spec(spec)
spec.loader.exec_module(cli)
print("status", cli.main(sys.argv[1:]))
"""
PEAK = """
_peaks = [resource.getrusage(who).ru_maxrss for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
print('peak_kib', max(_peaks))
"""


def _command(command: str, amc: Path, out: Path, method: str, n: int) -> list[str]:
    """The arguments of one benchmarked ``cli.py`` run on ``amc``."""
    asf, amc, out, n = str(ASF), str(amc), str(out), str(n)
    return {
        "interpolate": ["interpolate", asf, amc, "--method", method, "-N", n, "-o", out],
        "evaluate": ["evaluate", asf, amc, "--methods", method, "-N", n, "--no-progress"],
        "reduce": ["reduce", asf, amc, "--ratio", "0.048", "-o", out],
        "reduce_curves": ["reduce", asf, amc, "--ratio", "0.048", "--mode", "curves", "-o", out],
        "study": ["study", amc, "--asf", asf, "--methods", method, "-N", n, "--out", out, "--no-progress"],
        "fill": ["fill", asf, amc, "--glitches", "-o", out],
    }[command]


COMMANDS = ("interpolate", "evaluate", "reduce", "reduce_curves", "study", "fill")


def make_amc(path: Path, megabytes: float) -> int:
    """135_06 repeated to about ``megabytes`` MB, frames renumbered; the number of frames."""
    data = AMC.read_bytes()
    start = data.index(b"\n1\n") + 1
    head, body = data[:start], data[start:]
    parts = re.split(rb"(?m)^(\d+)\r?\n", body)[1:]  # number, frame text, number, frame text, ...
    numbers = [int(n) for n in parts[0::2]]
    frames = parts[1::2]
    copies = max(1, round(megabytes * 1e6 / len(body)))
    with open(path, "wb") as f:
        f.write(head)
        for k in range(copies):
            offset = k * len(frames)
            f.write(b"".join(b"%d\n%s" % (n + offset, text) for n, text in zip(numbers, frames, strict=True)))
    return copies * len(frames)


def run(code: str, *args: str) -> tuple[float, float, str]:
    """Peak RSS (MB) and wall seconds of a fresh Python process running ``code``; its stdout."""
    t0 = time.perf_counter()
    # cli.main returns its exit status; the peak is printed either way
    r = subprocess.run([sys.executable, "-c", code + PEAK, *args], capture_output=True, text=True)
    if "peak_kib" not in r.stdout or re.search(r"status (?!0\b)", r.stdout):
        raise SystemExit(f"{args[:1]}: {r.stderr.strip().splitlines()[-1:]}")
    wall = time.perf_counter() - t0
    peak = int(re.search(r"peak_kib (\d+)", r.stdout).group(1)) * 1024 / 1e6
    return peak, wall, r.stdout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=float, nargs="+", default=[50, 250])
    parser.add_argument("--commands", nargs="+", default=list(COMMANDS), choices=COMMANDS)
    parser.add_argument("--method", default="slerp")
    parser.add_argument("-N", type=int, default=40)
    parser.add_argument("--keep", help="folder for the generated files (default: a temporary one, removed)")
    args = parser.parse_args()
    if not (ASF.exists() and AMC.exists()):
        raise SystemExit(f"needs {ASF} and {AMC}")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.keep or tmp)
        folder.mkdir(parents=True, exist_ok=True)
        base, _, _ = run(LOAD)
        print(f"fixed overhead (python + numpy + the package): {base:.0f} MB")
        for mb in args.sizes:
            path = folder / f"big_{mb:g}MB.amc"
            n_frames = make_amc(path, mb)
            size = path.stat().st_size / 1e6
            peak, wall, out = run(LOAD + READ, str(ASF), str(path))
            assert int(out.split()[0]) == n_frames
            print(f"{path.name}: {size:.0f} MB, {n_frames} frames")
            print(
                f"  read_amc:    peak {peak:7.0f} MB = {peak / size:.2f} x size "
                f"({(peak - base) / size:.2f} x above the fixed overhead); "
                f"limit 3 x size + 100 MB = {3 * size + 100:.0f} MB; {wall:.1f} s"
            )
            for command in args.commands:
                out = folder / f"out_{command}"
                peak, wall, _ = run(LOAD + CLI, *_command(command, path, out, args.method, args.N))
                bound = 3 * size + 100
                verdict = "within" if peak <= bound else "OVER"
                print(
                    f"  {command + ':':12} peak {peak:7.0f} MB = {peak / size:5.2f} x size, {verdict} the "
                    f"bound ({bound:.0f} MB); {wall:.1f} s"
                )
                for p in (out, out / "rows"):
                    if p.is_dir():
                        for f in p.iterdir():
                            if f.is_file():
                                f.unlink()
                if out.is_file():
                    out.unlink()
            path.unlink()


if __name__ == "__main__":
    main()
