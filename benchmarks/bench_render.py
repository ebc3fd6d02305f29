"""Comparison-video render throughput and scene set-up time (issue 7).

    python benchmarks/bench_render.py [--frames 48] [--clip ../shared/mocap/135_06-martialArts.amc]

Workbench, two figures (input + Bezier SLERP, superimposed) and five (input
+ four methods, side by side), at 1280×720 and 640×360: rendered frames per
second of wall time into an MP4 (the "lean" settings: no anti-aliasing, no
shadows; the video default — FXAA, soft shadows — is measured too).  Set-up
time = import + interpolated copies + figures/camera/labels for 135_06
(falls back to the embedded sample without ../shared).  Runs the source
tree with the bpy module.
"""

from __future__ import annotations

import argparse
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
    parser.add_argument("--frames", type=int, default=48, help="rendered frames per case")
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
    print(
        f"Blender {bpy.app.version_string}, clip {args.amc.name}, "
        f"frames {frames[0]}-{frames[1]} every {every}"
    )

    setups = []
    for _ in range(3):
        extension.fresh_scene(bpy)
        _, _, t = render.setup_files(args.asf, args.amc, n_skip=40, methods=["bezier_slerp"], frames=frames)
        setups.append(t)
    best = min(setups, key=lambda t: t["setup"])
    print(
        f"set-up (2 figures, N=40): {best['setup']:.2f} s  (import {best['import']:.2f}, "
        f"interpolated copy {best['interpolate']:.2f}, figures + camera + labels {best['build']:.2f}); "
        "target <= 2 s"
    )
    extension.fresh_scene(bpy)
    _, _, t = render.setup_files(args.asf, args.amc, n_skip=40, methods=["bezier_slerp"])
    print(f"set-up, whole clip as in make videos (2 figures, camera over every frame): {t['setup']:.2f} s")

    print("| figures | resolution | settings | frames/s |")
    print("|---|---|---|---:|")
    for label, methods, layout in cases:
        for lean in (True, False):
            extension.fresh_scene(bpy)
            render.setup_files(
                args.asf, args.amc, methods=methods, layout=layout, frames=frames, shadows=not lean
            )
            scene = bpy.context.scene
            render.render(  # warm-up: EGL context, shaders, first depsgraph evaluation
                scene, video=out / "warm.mp4", frame_start=frames[0], frame_end=frames[0] + 3 * every,
                every=every, resolution=(320, 180), progress=False,
            )  # fmt: skip
            for w, h in ((640, 360), (1280, 720)):
                t0 = time.perf_counter()
                result = render.render(
                    scene, video=out / f"{layout}_{w}.mp4", every=every, resolution=(w, h),
                    aa="OFF" if lean else None, progress=False,
                )  # fmt: skip
                fps = len(result.frames) / (time.perf_counter() - t0)
                settings = "lean (no AA, no shadows)" if lean else "video default (FXAA, shadows)"
                print(f"| {label} | {w}x{h} | {settings} | {fps:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
