"""The demo: the whole product on the embedded sample, headless, in one command.

    python tools/demo.py [--out out/demo]        (what `make demo` runs)

1. builds and validates the extension zip with Blender's own tools, installs
   it into a throw-away Blender user folder and enables it, as a user would;
2. imports ``samples/sample.asf`` + ``sample.amc`` with the installed
   importer, runs "Resample & Interpolate" (N = 20) with the four classic
   methods and the natural cubic quaternion spline (the best of the extra
   ones on the CMU clips) beside the capture, and saves
   the scene as ``sample.blend`` (open it in Blender, press Play);
3. writes the analysis report (graphs, tables, Blender's F-curve baseline);
4. renders the side-by-side comparison video (960×540, H.264), a 1280×720
   still of it, and decodes one frame of the video back to a PNG (what a
   viewer of the MP4 sees).

Steps 3 and 4 run ``cli.py report`` / ``cli.py render`` in their own
processes (each a fresh Blender), so each output can also be remade alone.
``--docs DIR`` also copies the still and the decoded frame there (the
README's pictures).  Prints where the outputs are.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import extension  # tools/extension.py (this folder is on sys.path when run as a script)

ROOT = Path(__file__).resolve().parents[1]
SAMPLE_ASF = ROOT / "samples" / "sample.asf"
SAMPLE_AMC = ROOT / "samples" / "sample.amc"
N_SKIP = 20
METHODS = ("linear_euler", "bezier_euler", "slerp", "bezier_slerp", "cubic_quat")
STILL_FRAME = 237  # mid-spin, the methods visibly disagree; a frame of the video (1, 5, 9, ...)


def step(title: str, started: float) -> None:
    print(f"[demo {time.perf_counter() - started:5.1f} s] {title}", flush=True)


def cli(*args: str) -> None:
    """Run one ``cli.py`` subcommand in its own process (fails the demo if it fails)."""
    subprocess.run([sys.executable, str(ROOT / "cli.py"), *args], check=True)


def blender_scene(out: Path, started: float) -> Path:
    """Install the zip, import the sample, resample it five ways; save the .blend."""
    zip_path = extension.build(out)
    os.environ["BLENDER_USER_RESOURCES"] = tempfile.mkdtemp(prefix="mocap_interp_demo_")
    import bpy

    extension.install(bpy, zip_path)
    step(f"Blender {bpy.app.version_string}: installed and enabled {zip_path.name}", started)

    extension.fresh_scene(bpy)
    bpy.ops.import_anim.asf(
        filepath=str(SAMPLE_ASF),
        directory=str(SAMPLE_ASF.parent),
        files=[{"name": SAMPLE_ASF.name}, {"name": SAMPLE_AMC.name}],
    )
    source = bpy.context.active_object
    step(f"imported {source.name}: {len(source.data.bones)} bones", started)
    for method in METHODS:
        bpy.context.view_layer.objects.active = source
        source.select_set(True)
        bpy.ops.anim.mocap_resample(n_skip=N_SKIP, method=method.upper(), compare="SIDE_BY_SIDE")
        result = [a for a in bpy.data.actions if a.get("mocap_method") == method.upper()][-1]
        step(f"  {result.get('mocap_summary', result.name)}", started)
    blend = out / "sample.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    return blend


def video_frame(video: Path, scene_frame: int, png: Path) -> None:
    """The video's picture of ``scene_frame`` as Blender's FFmpeg decodes it (in its own process)."""
    code = (
        "import sys; sys.path.insert(0, sys.argv[1]); import extension; extension.load_source_package(); "
        "from mocap_interp.blender.render import video_frame; "
        "video_frame(sys.argv[2], int(sys.argv[3]), sys.argv[4])"
    )
    index = (scene_frame - 1) // 4  # the video starts at scene frame 1, every 4th frame (120 -> 30 fps)
    subprocess.run(
        [sys.executable, "-c", code, str(ROOT / "tools"), str(video), str(index), str(png)],
        check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "demo")
    parser.add_argument("--docs", type=Path, help="also copy the still and a decoded video frame here")
    args = parser.parse_args(argv)
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()

    blend = blender_scene(out, started)
    step(f"saved {blend}", started)

    report = out / "report"
    cli(
        "report",
        str(SAMPLE_ASF),
        str(SAMPLE_AMC),
        "-N",
        str(N_SKIP),
        "--frames",
        "120-360",
        "--root-axis",
        "y",
        "--root-frames",
        "1-480",
        "--joint",
        "lhumerus",
        "--axis",
        "y",
        "--out",
        str(report),
        "--no-progress",
    )
    step(f"report: {report / 'report.md'}", started)

    video = out / "comparison.mp4"
    common = [
        "--asf", str(SAMPLE_ASF), "--amc", str(SAMPLE_AMC), "-N", str(N_SKIP), "--methods", *METHODS,
        "--layout", "side", "--no-progress",
    ]  # fmt: skip
    cli("render", *common, "--resolution", "960x540", "--out", str(video))
    step(f"video: {video}", started)
    still = out / "still"
    frames = f"{STILL_FRAME}-{STILL_FRAME}"
    cli("render", *common, "--png", str(still), "--frames", frames, "--resolution", "1280x720", "--overwrite")
    still_png = still / f"frame_{STILL_FRAME:04d}.png"
    step(f"still: {still_png}", started)
    decoded = out / "comparison-h264.png"
    video_frame(video, STILL_FRAME, decoded)
    step(f"frame {STILL_FRAME} of the video, decoded: {decoded}", started)
    if args.docs is not None:
        args.docs.mkdir(parents=True, exist_ok=True)
        pictures = {"side-by-side-1280x720.png": still_png, "side-by-side-h264-960x540.png": decoded}
        for name, src in pictures.items():
            shutil.copyfile(src, args.docs / name)
        step(f"pictures for the README in {args.docs}", started)

    print(f"\nDone in {time.perf_counter() - started:.0f} s. Outputs in {out}:")
    for path in (blend, report / "report.md", video, still_png, decoded):
        print(f"  {path}")


if __name__ == "__main__":
    main()
