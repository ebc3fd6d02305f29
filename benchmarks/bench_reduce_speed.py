"""Reduce Keys' speed: a git revision (``--before``) against the working tree.

    python benchmarks/bench_reduce_speed.py [--before REV] [--clip 135_06] [--ratio 0.048]
        [--modes POSES CURVES] [--handles ALIGNED] [--repeat 2] [--threads 1 0]

The clip is imported by our importer (Quaternion bones) into a headless
Blender; both source trees are loaded side by side as packages
(``mocap_interp_before`` from ``git archive REV``, ``mocap_interp`` from the
working tree) and run alternately in the same process on the same armature,
so the machine's load affects both alike; the working tree once per ``--threads``
count (``MOCAP_INTERP_THREADS``; 0: its default).  Per tree, mode and repeat: the
operator's runner (``blender.reduce.run``: bake, reduce, write the action; its
``seconds``), its process CPU seconds, and the core alone
(``interp.reduce.reduce`` on the same values) CPU and wall seconds; the
MPJPE by Blender's evaluation, so that quality can be compared too.  Prints a
Markdown table, then the load average.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"
sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_reduce_blender as blender_bench  # noqa: E402
from _timing import export_revision  # noqa: E402

sys.path.insert(0, str(ROOT / "tools"))
from source_package import load_source_package  # noqa: E402


def runner_of(pkg):
    """The Reduce Keys runner of a tree: ``blender.reduce``, or ``scene.reduce`` in revisions before the
    Blender side had its own package."""
    try:
        return importlib.import_module(f"{pkg.__name__}.blender.reduce")
    except ModuleNotFoundError:
        return importlib.import_module(f"{pkg.__name__}.scene.reduce")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", default="fd3f28c", help="git revision to compare with")
    parser.add_argument("--clip", default="135_06", choices=list(blender_bench.CLIPS))
    parser.add_argument("--ratio", type=float, default=0.048)
    parser.add_argument("--modes", nargs="+", default=["POSES", "CURVES"], type=str.upper)
    parser.add_argument("--handles", nargs="+", default=["ALIGNED"], type=str.upper)
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument(
        "--threads", nargs="+", type=int, default=[1, 0], help="the working tree's thread counts"
    )
    args = parser.parse_args(sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:])
    import bpy

    tmp = Path(tempfile.mkdtemp(prefix="mocap_interp_bench_out_"))
    blender_bench.extension.install(bpy, blender_bench.extension.build(tmp))
    ext = blender_bench.Extension("bl_ext.user_default.mocap_interp")
    clip = blender_bench.Clip(bpy, ext, args.clip, "QUATERNION")
    before = load_source_package("mocap_interp_before", export_revision(args.before))
    after = load_source_package()
    workers = importlib.import_module("mocap_interp.parallel.workers")
    os.environ.pop("MOCAP_INTERP_THREADS", None)
    trees = {f"before ({args.before})": (before, None)}
    for n in args.threads:
        trees[f"after, {n or workers.count()} thread(s)"] = (after, n or None)
    runners = {label: runner_of(pkg) for label, (pkg, _) in trees.items()}
    cores = {
        label: importlib.import_module(f"{pkg.__name__}.interp.reduce") for label, (pkg, _) in trees.items()
    }
    print(f"{args.clip}: {clip.n_frames} frames × {len(clip.layout)} curves, ratio {args.ratio}\n")
    print(
        "| tree | mode | handles | run | operator s | operator CPU s | core CPU s | core wall s | keys "
        "| MPJPE cm (Blender) |"
    )
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for mode in args.modes:
        for handles in args.handles:
            for r in range(args.repeat):
                for label, (_, threads) in trees.items():
                    R, core = runners[label], cores[label]
                    if threads:
                        os.environ["MOCAP_INTERP_THREADS"] = str(threads)
                    else:
                        os.environ.pop("MOCAP_INTERP_THREADS", None)
                    bpy.context.view_layer.objects.active = clip.obj
                    ext.compat.assign_action(clip.obj, clip.source)
                    p = R.plan(
                        bpy.context,
                        mode=mode,
                        target="RATIO",
                        ratio=args.ratio,
                        tolerance_cm=1.0,
                        handles=handles,
                        frame_range="ACTION",
                        compare="NONE",
                    )
                    cpu = time.process_time()
                    outcome = R.run(bpy.context, p)
                    cpu = time.process_time() - cpu
                    keys, mean, _ = clip.measure(outcome.action)
                    ext.compat.assign_action(clip.obj, clip.source)
                    bpy.data.actions.remove(outcome.action)
                    c0, w0 = time.process_time(), time.perf_counter()
                    core.reduce(clip.model, mode=mode, handles=handles, ratio=args.ratio)
                    core_cpu, core_wall = time.process_time() - c0, time.perf_counter() - w0
                    cells = [outcome.seconds, cpu, core_cpu, core_wall]
                    figures = " | ".join(f"{x:.2f}" for x in cells)
                    print(
                        f"| {label} | {mode} | {handles} | {r + 1} | {figures} | {keys} | {mean:.4f} |",
                        flush=True,
                    )
    print("\nload average (1, 5, 15 min) at end: " + " ".join(f"{x:.1f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
