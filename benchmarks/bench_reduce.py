"""Reduce Keys (bpy-free core): error, time and memory on the four CMU clips.

    python benchmarks/bench_reduce.py [--clips 135_06 09_06 ...] [--ratios 0.025 0.048 0.091]
        [--memory big|all|none]

For every clip, ratio (keyframe points / frames × channels), mode (POSES,
CURVES) and handles (FREE, ALIGNED): MPJPE on every frame against the
capture (mean and worst frame, cm; the bpy-free evaluation of the kept
Bezier keys, FK of interp.kinematics), the run's process CPU seconds and
wall seconds (the machine is shared: CPU time is the steadier figure), and
with ``--memory`` its peak traced memory (a second run under tracemalloc).
For context, the best uniform refill (evenly spaced keys, the best of the
interpolation methods) with the same number of key poses.  On 135_06 the
ratio to Blender's own Graph Editor Decimate (RATIO mode), measured in
Blender at the same keyframe-point ratios: 0.165 / 0.458 / 1.49 cm at
9.1 / 4.8 / 2.5 %.  Last, how close the DP's length set comes to the
unbounded optimum on 09_06.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import tracemalloc
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"
sys.path.insert(0, str(ROOT / "tools"))
import extension  # noqa: E402

extension.load_source_package()

from mocap_interp.interp import key_placement as KP  # noqa: E402
from mocap_interp.interp import keyframes, methods  # noqa: E402
from mocap_interp.interp import reduce as R  # noqa: E402
from mocap_interp.interp import segment_costs as SC  # noqa: E402
from mocap_interp.interp import sensitivity as S  # noqa: E402
from mocap_interp.interp.channels import Channels  # noqa: E402
from mocap_interp.interp.error_model import AmcErrorModel  # noqa: E402
from mocap_interp.interp.kinematics import forward_kinematics  # noqa: E402
from mocap_interp.io_asf_amc.amc import read_amc  # noqa: E402
from mocap_interp.io_asf_amc.asf import read_asf  # noqa: E402

CLIPS = {
    "07_05": ("07-walk.asf", "07_05-walk.amc"),
    "09_06": ("09-run.asf", "09_06-run.amc"),
    "131_04": ("131-dance.asf", "131_04-dance.amc"),
    "135_06": ("135-martialArts.asf", "135_06-martialArts.amc"),
}
DECIMATE_135 = {0.091: 0.165, 0.048: 0.458, 0.025: 1.49}  # cm, Blender 5.0 Graph Editor Decimate
TARGET = {"POSES": 0.5, "CURVES": 0.4}  # × Decimate


def load(clip: str):
    asf, amc = CLIPS[clip]
    skeleton = read_asf(MOCAP / asf)
    channels = Channels.from_motion(skeleton, read_amc(MOCAP / amc, skeleton))
    return skeleton, channels


def uniform_refill(skeleton, channels, model, n_keys: int) -> tuple[float, str]:
    """The best interpolation method's MPJPE (every frame) with ``n_keys`` evenly spaced key poses."""
    keys = np.unique(np.linspace(0, channels.n_frames - 1, n_keys).round().astype(int))
    schedule = keyframes.explicit(keys, channels.n_frames)
    truth = model.positions(model.values)
    best = (np.inf, "")
    for name in methods.METHODS:
        result = methods.run(channels, schedule, name)
        pos = forward_kinematics(
            skeleton, channels, rotations_q=result.rotations, translation=result.translation
        )
        e = float(np.linalg.norm(pos * model.cm - truth, axis=-1).mean())
        best = min(best, (e, name.lower()))
    return best


def timed(model, **kwargs):
    wall, cpu = time.perf_counter(), time.process_time()
    red = R.reduce(model, **kwargs)
    return red, time.process_time() - cpu, time.perf_counter() - wall


def peak_mb(model, **kwargs) -> float:
    tracemalloc.start()
    R.reduce(model, **kwargs)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 2**20


def optimality(clip: str = "09_06") -> list[str]:
    """The DP with reduce()'s lengths against every length 1..F-1 (POSES, exactly-K costs)."""
    skeleton, channels = load(clip)
    model = AmcErrorModel(skeleton, channels)
    n = channels.n_frames
    sens = S.sensitivities(model)
    full = np.arange(1, n)
    exact = KP.PosesDP(SC.pose_costs(model.values, full, sens.weights), full)
    rows = []
    for k in (4, 7, 13, 20, 30):
        lengths = SC.default_lengths("POSES", n, model.n_channels, k)
        bounded = KP.PosesDP(SC.pose_costs(model.values, lengths, sens.weights), lengths)
        rows.append(f"K = {k:>2}: {bounded.total(k) / exact.total(k):.4f}")
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clips", nargs="+", default=list(CLIPS), choices=list(CLIPS))
    parser.add_argument("--ratios", nargs="+", type=float, default=[0.025, 0.048, 0.091])
    parser.add_argument("--modes", nargs="+", default=["POSES", "CURVES"], type=str.upper)
    parser.add_argument("--handles", nargs="+", default=["FREE", "ALIGNED"], type=str.upper)
    parser.add_argument(
        "--memory",
        choices=["big", "all", "none"],
        default="big",
        help="peak memory (tracemalloc, a second run): 135_06 only (big), every run, none",
    )
    args = parser.parse_args(argv)
    print(
        "| clip | ratio | mode | handles | keys | MPJPE cm | max cm | × Decimate | CPU s | wall s | peak MB |"
    )
    print("|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for clip in args.clips:
        skeleton, channels = load(clip)
        model = AmcErrorModel(skeleton, channels)
        for ratio in args.ratios:
            for mode in args.modes:
                for handles in args.handles:
                    red, cpu, wall = timed(model, mode=mode, handles=handles, ratio=ratio)
                    e = red.errors["mpjpe"]
                    vs = ""
                    if clip == "135_06" and ratio in DECIMATE_135:
                        x = e.mean() / DECIMATE_135[ratio]
                        vs = f"{x:.2f} {'ok' if x <= TARGET[mode] else 'MISS'}"
                    mem = ""
                    if args.memory == "all" or (args.memory == "big" and clip == "135_06"):
                        mem = f"{peak_mb(model, mode=mode, handles=handles, ratio=ratio):.0f}"
                    print(
                        f"| {clip} | {100 * red.ratio:.2f} % | {mode} | {handles} | {red.n_keys} "
                        f"| {e.mean():.3f} | {e.max():.3f} | {vs} | {cpu:.2f} | {wall:.2f} | {mem} |",
                        flush=True,
                    )
            poses = int(round(ratio * channels.n_frames))
            err, name = uniform_refill(skeleton, channels, model, poses)
            keys = poses * model.n_channels
            print(
                f"| {clip} | {100 * ratio:.2f} % | uniform | {name} | {keys} | {err:.3f} | | | | | |",
                flush=True,
            )
    print("\nPOSES DP with reduce()'s segment lengths / the unbounded optimum (every length), 09_06:")
    for row in optimality():
        print("  " + row)
    print("load average (1, 5, 15 min) at end: " + " ".join(f"{x:.1f}" for x in os.getloadavg()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
