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
4. renders the side-by-side comparison video and one still of it.

Steps 3 and 4 run ``cli.py report`` / ``cli.py render`` in their own
processes (each a fresh Blender), so each output can also be remade alone.
Prints where the outputs are.
"""

from __future__ import annotations

import argparse
import os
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
STILL_FRAME = 238  # mid-spin: the methods visibly disagree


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


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "demo")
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
        "--asf",
        str(SAMPLE_ASF),
        "--amc",
        str(SAMPLE_AMC),
        "-N",
        str(N_SKIP),
        "--methods",
        *METHODS,
        "--layout",
        "side",
        "--resolution",
        "960x540",
    ]
    cli("render", *common, "--out", str(video), "--no-progress")
    step(f"video: {video}", started)
    still = out / "still"
    cli(
        "render",
        *common,
        "--png",
        str(still),
        "--frames",
        f"{STILL_FRAME}-{STILL_FRAME}",
        "--resolution",
        "1280x720",
        "--no-progress",
    )
    step(f"still: {sorted(still.glob('*.png'))[0] if still.exists() else still}", started)

    print(f"\nDone in {time.perf_counter() - started:.0f} s. Outputs in {out}:")
    for path in (blend, report / "report.md", video, still):
        print(f"  {path}")


if __name__ == "__main__":
    main()
