"""Comparison-video render: set-up time, throughput, and PNG + MP4 in one pass against two.

    python benchmarks/bench_render.py [--frames 48] [--amc ../shared/mocap/135_06-martialArts.amc]

Workbench, two figures (input + Bezier SLERP, superimposed) and five (input
+ four methods, side by side), at 640×360 and 1280×720: rendered frames per
second of wall time into an MP4 (the "lean" settings: no anti-aliasing, no
shadows; and the video default: FXAA, soft shadows).  Then PNG frames and an
MP4 of the same frames: one pass (the MP4 encoded from the rendered frames,
what ``cli.py render --out --png`` does) against two passes (a PNG render,
then a video render, as before).  Set-up time = import + interpolated copies
+ figures/camera/labels for 135_06 (falls back to the embedded sample
without ../shared).  Runs the source tree with the bpy module.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"

sys.path.insert(0, str(ROOT / "tools"))
import extension  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=48, help="rendered frames per case (default: 48)")
    parser.add_argument("--asf", type=Path, default=MOCAP / "135-martialArts.asf")
    parser.add_argument("--amc", type=Path, default=MOCAP / "135_06-martialArts.amc")
    args = parser.parse_args(argv)
    if not args.amc.exists():
        args.asf, args.amc = ROOT / "samples" / "sample.asf", ROOT / "samples" / "sample.amc"
    extension.load_source_package()
    import bpy

    from mocap_interp.blender import render

    out = Path(tempfile.mkdtemp(prefix="bench_render_"))
    cases = [
        ("2 figures", ["bezier_slerp"], "superimposed"),
        ("5 figures", ["linear_euler", "bezier_euler", "slerp", "bezier_slerp"], "side"),
    ]
    every = 4
    first = 600 if "135_06" in args.amc.name else 1
    frames = (first, first + every * args.frames - 1)
    print(f"Blender {bpy.app.version_string}, clip {args.amc.name}, {frames[0]}-{frames[1]}/{every}")

    def setup(methods=("bezier_slerp",), layout="superimposed", span=frames, size=(1280, 720)):
        extension.fresh_scene(bpy)
        options = render.SetupOptions(
            args.asf, args.amc, methods=list(methods), layout=layout, frames=span, resolution=size
        )
        return render.setup_files(options)[2]

    best = min((setup() for _ in range(3)), key=lambda t: t["setup"])
    print(
        f"set-up (2 figures, N=40): {best['setup']:.2f} s  (import {best['import']:.2f}, "
        f"interpolated copy {best['interpolate']:.2f}, figures + camera + labels {best['build']:.2f}); "
        "target <= 2 s"
    )
    t = setup(span=None)
    print(f"set-up, whole clip as in make videos (2 figures, camera over every frame): {t['setup']:.2f} s")

    def warm():  # EGL context, shaders, first depsgraph evaluation
        run((320, 180), video=out / "warm.mp4", frame_start=frames[0], frame_end=frames[0] + 3 * every)

    def run(size, **kwargs):
        scene = bpy.context.scene
        t0 = time.perf_counter()
        options = render.RenderOptions(every=every, resolution=size, progress=False, **kwargs)
        result = render.render(scene, options)
        return len(result.frames) / (time.perf_counter() - t0)

    print("| figures | resolution | settings | frames/s |")
    print("|---|---|---|---:|")
    for label, methods, layout in cases:
        for lean in (True, False):
            for w, h in ((640, 360), (1280, 720)):
                setup(methods, layout, size=(w, h))
                warm()
                aa = "OFF" if lean else None
                fps = run((w, h), video=out / f"{layout}_{w}.mp4", aa=aa, shadows=not lean)
                settings = "lean (no AA, no shadows)" if lean else "video default (FXAA, shadows)"
                print(f"| {label} | {w}x{h} | {settings} | {fps:.1f} |", flush=True)

    label, methods, layout = cases[1]
    size = (1280, 720)
    setup(methods, layout, size=size)
    warm()
    n = len(range(frames[0], frames[1] + 1, every))
    t0 = time.perf_counter()
    run(size, video=out / "one.mp4", png_dir=out / "one")
    one = time.perf_counter() - t0
    t0 = time.perf_counter()
    run(size, png_dir=out / "two")
    run(size, video=out / "two.mp4")
    two = time.perf_counter() - t0
    print(
        f"\nPNG + MP4 of {n} frames ({label} side by side, {size[0]}x{size[1]}, video default): "
        f"one pass {one:.1f} s, two passes {two:.1f} s ({100 * (1 - one / two):.0f} % saved)"
    )
    shutil.rmtree(out, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
