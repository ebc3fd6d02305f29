"""Resample & Interpolate speed on 135_06-martialArts (3261 frames, 31 bones) vs Blender's BVH import.

    python benchmarks/bench_resample.py [--repeat 7] [--n 40] [--rotate-mode QUATERNION|NATIVE]

Same process, same motion: ``anim.mocap_resample`` (compare off, N = 40) on
the imported action, per method, and ``import_anim.bvh`` of that armature
written by Blender's BVH exporter (fresh empty scene each), interleaved;
medians of the runs, and each method's ratio to the BVH import (targets:
≤ 0.2 s and ≤ 0.25 × BVH).  The extension is built with Blender's builder and
installed in a temporary user folder, as a user gets it.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"
ASF, AMC = MOCAP / "135-martialArts.asf", MOCAP / "135_06-martialArts.amc"
TARGET_S, TARGET_RATIO = 0.2, 0.25

sys.path.insert(0, str(ROOT / "tools"))
import extension  # noqa: E402
from _timing import blender_with_extension  # noqa: E402

os.environ["BLENDER_USER_RESOURCES"] = tempfile.mkdtemp(prefix="mocap_interp_bench_")


def import_ours(bpy, rotate_mode: str):
    result = bpy.ops.import_anim.asf(
        filepath=str(ASF),
        directory=str(ASF.parent),
        files=[{"name": ASF.name}, {"name": AMC.name}],
        rotate_mode=rotate_mode,
    )
    assert result == {"FINISHED"}, result
    return bpy.context.view_layer.objects.active


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--n", type=int, default=40, help="N, frames dropped between keys")
    parser.add_argument("--rotate-mode", default="QUATERNION", choices=["QUATERNION", "NATIVE"])
    args = parser.parse_args(sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:])
    bpy, tmp = blender_with_extension(ASF, AMC)
    from bl_ext.user_default.mocap_interp.interp.methods import METHODS

    bvh = tmp / "135_06.bvh"
    extension.fresh_scene(bpy)
    import_ours(bpy, args.rotate_mode)
    n_frames = 3261
    bpy.ops.export_anim.bvh(filepath=str(bvh), frame_start=1, frame_end=n_frames)

    def bvh_import() -> float:
        extension.fresh_scene(bpy)
        t = time.perf_counter()
        assert bpy.ops.import_anim.bvh(filepath=str(bvh)) == {"FINISHED"}
        return time.perf_counter() - t

    def resample(obj, source, method: str) -> float:
        bpy.context.view_layer.objects.active = obj
        obj.animation_data.action = source
        t = time.perf_counter()
        result = bpy.ops.anim.mocap_resample(n_skip=args.n, method=method, compare="NONE")
        elapsed = time.perf_counter() - t
        assert result == {"FINISHED"}, result
        return elapsed

    bvh_import()  # warm-up (module imports, caches)
    bvh_t = []
    times = {m: [] for m in METHODS}
    for _ in range(args.repeat):  # interleaved: the same machine load for both
        bvh_t.append(bvh_import())
        extension.fresh_scene(bpy)
        obj = import_ours(bpy, args.rotate_mode)
        source = obj.animation_data.action
        resample(obj, source, "SLERP")  # warm-up in this scene
        for method in METHODS:
            times[method].append(resample(obj, source, method))
    med_bvh = statistics.median(bvh_t)
    print(
        f"bpy {bpy.app.version_string}, 135_06-martialArts: {n_frames} frames, 31 bones, N = {args.n}, "
        f"{args.rotate_mode.lower()} pose bones, {args.repeat} runs"
    )
    print(f"Blender BVH import: median {med_bvh * 1000:7.1f} ms (min {min(bvh_t) * 1000:.1f})")
    worst = 0.0
    for method, ts in times.items():
        med = statistics.median(ts)
        ratio = med / med_bvh
        worst = max(worst, ratio)
        flag = "" if med <= TARGET_S and ratio <= TARGET_RATIO else "  <- above target"
        print(
            f"  {method:17s} median {med * 1000:6.1f} ms (min {min(ts) * 1000:6.1f})  "
            f"ratio to BVH {ratio:.3f}{flag}"
        )
    print(f"worst ratio {worst:.3f} (targets: <= {TARGET_S} s and <= {TARGET_RATIO} x BVH import)")


if __name__ == "__main__":
    main()
