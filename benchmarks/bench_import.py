"""Import speed of 135_06-martialArts (ASF + AMC, 3261 frames) vs Blender's own BVH importer.

    python benchmarks/bench_import.py [--repeat 7]

Same process, same motion: our ``import_anim.asf`` of the .asf + .amc, and
``import_anim.bvh`` of that armature written by Blender's BVH exporter; each
in a fresh empty scene, median of the runs, ratio ours / BVH (target ≤ 0.3).
Peak memory of our import: tracemalloc peak (Python + numpy allocations)
in a separate untimed run, and the process's max-RSS growth.  The extension
is built with Blender's builder and installed in a temporary user folder,
exactly as a user gets it.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"
ASF, AMC = MOCAP / "135-martialArts.asf", MOCAP / "135_06-martialArts.amc"

sys.path.insert(0, str(ROOT / "tools"))
import extension  # noqa: E402
from _timing import blender_with_extension  # noqa: E402

os.environ["BLENDER_USER_RESOURCES"] = tempfile.mkdtemp(prefix="mocap_interp_bench_")


def ours(bpy) -> None:
    result = bpy.ops.import_anim.asf(
        filepath=str(ASF), directory=str(ASF.parent), files=[{"name": ASF.name}, {"name": AMC.name}]
    )
    assert result == {"FINISHED"}, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args(sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:])
    bpy, tmp = blender_with_extension(ASF, AMC)
    bvh = tmp / "135_06.bvh"
    extension.fresh_scene(bpy)  # memory first: max RSS only grows
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    tracemalloc.start()
    ours(bpy)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    n_frames = 3261
    bpy.ops.export_anim.bvh(filepath=str(bvh), frame_start=1, frame_end=n_frames)

    def timed(fn) -> float:
        extension.fresh_scene(bpy)
        t = time.perf_counter()
        fn()
        return time.perf_counter() - t

    def theirs() -> None:
        assert bpy.ops.import_anim.bvh(filepath=str(bvh)) == {"FINISHED"}

    timed(lambda: ours(bpy))  # warm up both (module imports, caches)
    timed(theirs)
    ours_t, bvh_t = [], []
    for _ in range(args.repeat):  # interleaved: same machine load for both
        ours_t.append(timed(lambda: ours(bpy)))
        bvh_t.append(timed(theirs))
    ratios = [a / b for a, b in zip(ours_t, bvh_t, strict=True)]

    med_ours, med_bvh = statistics.median(ours_t), statistics.median(bvh_t)
    print(f"bpy {bpy.app.version_string}, 135_06-martialArts: {n_frames} frames, {args.repeat} runs")
    print(f"ours (ASF + AMC):  median {med_ours * 1000:7.1f} ms  (min {min(ours_t) * 1000:.1f})")
    print(f"Blender BVH:       median {med_bvh * 1000:7.1f} ms  (min {min(bvh_t) * 1000:.1f})")
    print(f"ratio ours / BVH:  median {statistics.median(ratios):.3f}  (target <= 0.3)")
    print(f"peak memory (tracemalloc, Python + numpy): {peak / 2**20:.1f} MiB")
    rss = f"{(rss1 - rss0) / 1024:.1f} MiB (process: {rss1 / 1024:.0f} MiB)"
    print(f"max RSS growth, first import: {rss}")
    if statistics.median(ratios) > 0.3:
        raise SystemExit("ratio above the 0.3 target")


if __name__ == "__main__":
    main()
