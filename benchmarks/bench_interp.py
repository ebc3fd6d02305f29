"""Interpolation speed on 135_06 (3261 frames × 31 bones), N = 40.

    python benchmarks/bench_interp.py [--repeat 7] [--process-repeat 7] [-N 40] [--before REV]

Per method:

* the interpolation step alone (Channels -> Channels, AMC-ready Euler,
  median of ``--repeat`` runs) in both modes, and the rotations only;
* the whole ``python cli.py interpolate`` process (python start, imports,
  parse, interpolate, write), default options and ``--mocapplayer``: median
  wall time of ``--process-repeat`` runs, and its CPU time (user + sys, less
  sensitive to a loaded machine);
* the same process of git revision ``--before`` (default 8196126, the code
  of the issue that set the target: its process took 0.22–0.26 s when
  the C++ mocapPlayer's ``interpolate`` took 0.30–0.39 s on this machine; no
  mocapPlayer binary is here to run), interleaved, and the CPU ratio
  now / before (median of the per-round ratios);
* the floor, ``python -c 'import numpy'``, run between them (this machine's speed varies by
  ~1.5x over minutes: the process time less the floor is the share of this project's code);
* the split of one ``cli.py interpolate`` run: python start, imports (cli.py,
  the package, numpy, the argument parser), read (ASF + AMC + channels),
  interp (the library call), write (AMC text), the rest.

Processes run with the environment as it is (``PYTHONDONTWRITEBYTECODE=1``
means every module is compiled from source at every start) and, for the
``cached`` column, with bytecode written to and read from a temporary
``PYTHONPYCACHEPREFIX`` (a user's usual setting).
Targets: ≤ 20 ms (linear), ≤ 60 ms (Bezier and other cubic) per method;
whole process ≤ 0.3 s.
"""

from __future__ import annotations

import sys
import time

_T0 = time.perf_counter()  # the split child times its imports from here

import argparse  # noqa: E402
import importlib.util  # noqa: E402
import os  # noqa: E402
import resource  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

from _timing import export_revision, median_ms  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"
ASF, AMC = MOCAP / "135-martialArts.asf", MOCAP / "135_06-martialArts.amc"
PHASES = ("start", "imports", "read", "interp", "write", "rest")
FLOOR = [sys.executable, "-c", "import numpy"]  # what any numpy command line costs on this machine


def _split_child(argv: list[str]) -> int:
    """``cli.py interpolate argv`` in this process, its phases timed (printed as ``phase=seconds``)."""
    spent = dict.fromkeys(PHASES[1:], 0.0)

    def timed(fn, phase):
        def wrapper(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[phase] += time.perf_counter() - t0

        return wrapper

    spec = importlib.util.spec_from_file_location("mocap_interp_cli", ROOT / "cli.py")
    cli = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cli)  # loads the package, as `python cli.py` does
    args = cli.build_parser().parse_args(argv)  # imports interp.methods (the method choices)
    from mocap_interp.interp import methods
    from mocap_interp.io_asf_amc import amc

    spent["imports"] = time.perf_counter() - _T0
    cli._load_clip = timed(cli._load_clip, "read")
    methods.interpolate = timed(methods.interpolate, "interp")
    amc.write_amc = timed(amc.write_amc, "write")
    t0 = time.perf_counter()
    args.func(args)
    spent["rest"] = time.perf_counter() - t0 - spent["read"] - spent["interp"] - spent["write"]
    print(" ".join(f"{k}={v:.6f}" for k, v in spent.items()))
    return 0


def _cli_args(method: str, n: int, out: str, extra=()) -> list[str]:
    return ["interpolate", str(ASF), str(AMC), "--method", method, "-N", str(n), "-o", out, *extra]


def run_process(cmd, env=None) -> tuple[float, float, str]:
    """Wall and CPU (user + sys) seconds of one child process, and its stdout."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, r.stdout


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == "--split-child":
        return _split_child(sys.argv[2:])
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--process-repeat", type=int, default=7, help="runs per process median (>= 5)")
    p.add_argument("-N", type=int, default=40)
    p.add_argument("--before", default="8196126", help="git revision to run side by side ('' for none)")
    args = p.parse_args()
    sys.path.insert(0, str(ROOT / "tools"))  # not at module level: the split child times its imports
    import extension

    extension.load_source_package()
    from mocap_interp.interp import keyframes, methods
    from mocap_interp.interp.channels import Channels
    from mocap_interp.io_asf_amc.amc import read_amc
    from mocap_interp.io_asf_amc.asf import read_asf

    skeleton = read_asf(ASF)
    motion = read_amc(AMC, skeleton)
    channels = Channels.from_motion(skeleton, motion)
    default = keyframes.uniform(channels.n_frames, args.N)
    player = keyframes.uniform(channels.n_frames, args.N, keep_last=False)
    env = os.environ.copy()
    print(f"135_06: {channels.n_frames} frames x {channels.n_bones} bones, N = {args.N}; ", end="")
    print(
        f"PYTHONDONTWRITEBYTECODE={env.get('PYTHONDONTWRITEBYTECODE', '')!r}, load {os.getloadavg()[0]:.1f}"
    )
    rows, splits = [], []
    before_cli = [sys.executable, str(export_revision(args.before) / "cli.py")] if args.before else None
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "out.amc")
        cached = dict(env, PYTHONPYCACHEPREFIX=str(Path(tmp) / "pycache"))
        cached.pop("PYTHONDONTWRITEBYTECODE", None)
        floor_env = dict(env, OPENBLAS_NUM_THREADS=env.get("OPENBLAS_NUM_THREADS", "1"))  # as cli.py sets it
        for mid in methods.METHODS:
            name = mid.lower()
            t_default = median_ms(lambda: methods.interpolate(channels, default, mid), args.repeat)  # noqa: B023
            t_player = median_ms(
                lambda: methods.interpolate(channels, player, mid, full_3dof=True),  # noqa: B023
                args.repeat,
            )
            t_rot = median_ms(lambda: methods.interpolate_rotations(channels, default, mid), args.repeat)  # noqa: B023
            cli = [sys.executable, str(ROOT / "cli.py")]
            runs = {"default": [], "mocapplayer": [], "cached": [], "floor": [], "before": []}
            run_process(cli + _cli_args(name, args.N, out), cached)  # fill the bytecode cache
            for _ in range(args.process_repeat):  # interleaved: the same load for each variant
                runs["floor"].append(run_process(FLOOR, floor_env))
                if before_cli:
                    runs["before"].append(run_process(before_cli + _cli_args(name, args.N, out)))
                runs["default"].append(run_process(cli + _cli_args(name, args.N, out)))
                runs["mocapplayer"].append(run_process(cli + _cli_args(name, args.N, out, ["--mocapplayer"])))
                runs["cached"].append(run_process(cli + _cli_args(name, args.N, out), cached))
            med = {
                k: (statistics.median(r[0] for r in v), statistics.median(r[1] for r in v))
                for k, v in runs.items()
                if v
            }
            if runs["before"]:  # CPU now / before, per round (each pair ran under the same load)
                pairs = zip(runs["default"], runs["before"], strict=True)
                med["ratio"] = statistics.median(a[1] / b[1] for a, b in pairs)
            rows.append((name, t_default, t_player, t_rot, med))
            child = [
                sys.executable,
                str(Path(__file__).resolve()),
                "--split-child",
                *_cli_args(name, args.N, out),
            ]
            wall, _cpu, text = run_process(child)
            phases = {k: float(v) for k, v in (item.split("=") for item in text.split())}
            phases["start"] = wall - sum(phases.values())  # python start and exit, outside the child's clock
            splits.append((name, wall, phases))
    print()
    head = "| method | interpolate ms | mocapPlayer mode ms | rotations only ms | process s (CPU s) "
    print(head + "| --mocapplayer s (CPU s) | cached bytecode s (CPU s) | floor s | process − floor s |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, t_default, t_player, t_rot, med in rows:
        cells = " | ".join(f"{med[k][0]:.3f} ({med[k][1]:.3f})" for k in ("default", "mocapplayer", "cached"))
        floor = med["floor"][0]
        share = f"{floor:.3f} | {med['default'][0] - floor:.3f}"
        print(f"| {name} | {t_default:.1f} | {t_player:.1f} | {t_rot:.1f} | {cells} | {share} |")
    print("floor: `python -c 'import numpy'` (python start, numpy import, exit), run between the others")
    if before_cli:
        print()
        print(f"Side by side with revision {args.before} (the same command, interleaved):")
        print("| method | now s (CPU s) | before s (CPU s) | CPU now / before |")
        print("|---|---:|---:|---:|")
        for name, *_, med in rows:
            now, then = med["default"], med["before"]
            cells = f"{now[0]:.3f} ({now[1]:.3f}) | {then[0]:.3f} ({then[1]:.3f}) | {med['ratio']:.2f}"
            print(f"| {name} | {cells} |")
    print()
    print("One `cli.py interpolate` run (default options), seconds:")
    print("| method | " + " | ".join(PHASES) + " | total |")
    print("|---|" + "---:|" * (len(PHASES) + 1))
    for name, wall, phases in splits:
        print(f"| {name} | " + " | ".join(f"{phases[k]:.3f}" for k in PHASES) + f" | {wall:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
