"""Interpolation speed on 135_06 (3261 frames × 31 bones), N = 40.

    python benchmarks/bench_interp.py [--repeat 7] [--process-repeat 3]

Per method: the interpolation step alone (Channels -> Channels, AMC-ready
Euler, median of runs) in both modes, and the wall time of the whole
``python cli.py interpolate`` process (start, parse, interpolate, write).
Targets: ≤ 20 ms (linear), ≤ 60 ms (Bezier and other cubic) per method;
whole process ≤ 0.3 s.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"
ASF, AMC = MOCAP / "135-martialArts.asf", MOCAP / "135_06-martialArts.amc"


def _load_source_package():
    if "mocap_interp" not in sys.modules:
        spec = importlib.util.spec_from_file_location(
            "mocap_interp", ROOT / "__init__.py", submodule_search_locations=[str(ROOT)]
        )
        module = importlib.util.module_from_spec(spec)
        sys.modules["mocap_interp"] = module
        spec.loader.exec_module(module)


def median_ms(fn, repeat: int) -> float:
    fn()  # warm up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--process-repeat", type=int, default=3)
    p.add_argument("-N", type=int, default=40)
    args = p.parse_args()
    _load_source_package()
    from mocap_interp.interp import keyframes, methods
    from mocap_interp.interp.channels import Channels
    from mocap_interp.io_asf_amc.amc import read_amc
    from mocap_interp.io_asf_amc.asf import read_asf

    skeleton = read_asf(ASF)
    motion = read_amc(AMC, skeleton)
    channels = Channels.from_motion(skeleton, motion)
    default = keyframes.uniform(channels.n_frames, args.N)
    player = keyframes.uniform(channels.n_frames, args.N, keep_last=False)
    print(f"135_06: {channels.n_frames} frames x {channels.n_bones} bones, N = {args.N}")
    print("| method | interpolate ms | mocapPlayer mode ms | rotations only ms | whole process s |")
    print("|---|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for mid in methods.METHODS:
            t_default = median_ms(lambda: methods.interpolate(channels, default, mid), args.repeat)  # noqa: B023
            t_player = median_ms(
                lambda: methods.interpolate(channels, player, mid, full_3dof=True),  # noqa: B023
                args.repeat,
            )
            t_rot = median_ms(lambda: methods.interpolate_rotations(channels, default, mid), args.repeat)  # noqa: B023
            cmd = [sys.executable, str(ROOT / "cli.py"), "interpolate", str(ASF), str(AMC)]
            out = str(Path(tmp) / "out.amc")
            cmd += ["--method", mid.lower(), "-N", str(args.N), "-o", out, "--mocapplayer"]
            walls = []
            for _ in range(args.process_repeat):
                t0 = time.perf_counter()
                subprocess.run(cmd, check=True)
                walls.append(time.perf_counter() - t0)
            print(
                f"| {mid.lower()} | {t_default:.1f} | {t_player:.1f} | {t_rot:.1f} "
                f"| {statistics.median(walls):.3f} |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
