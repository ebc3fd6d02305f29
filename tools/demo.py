"""The demo: the whole pipeline on the embedded sample, in headless Blender.

    python tools/demo.py [--out out/demo]

Builds and validates the extension zip with Blender's own tools, installs it
into a throw-away Blender user folder, enables it, and runs what the
extension offers on ``samples/sample.asf`` + ``sample.amc``; prints where the
outputs are.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SAMPLE_ASF = ROOT / "samples" / "sample.asf"
SAMPLE_AMC = ROOT / "samples" / "sample.amc"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "demo")
    args = parser.parse_args(argv)
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()

    sys.path.insert(0, str(ROOT / "tools"))
    import extension

    zip_path = extension.build(out)
    os.environ["BLENDER_USER_RESOURCES"] = tempfile.mkdtemp(prefix="mocap_interp_demo_")
    import bpy

    result = bpy.ops.extensions.package_install_files(
        filepath=str(zip_path), repo="user_default", enable_on_install=True
    )
    if result != {"FINISHED"}:
        raise SystemExit(f"installing {zip_path} failed: {result}")
    print(f"[demo] Blender {bpy.app.version_string}: installed and enabled {zip_path.name}")

    if hasattr(bpy.ops.import_anim, "asf"):
        bpy.ops.import_anim.asf(
            filepath=str(SAMPLE_ASF),
            files=[{"name": SAMPLE_ASF.name}, {"name": SAMPLE_AMC.name}],
            directory=str(SAMPLE_ASF.parent),
        )
        blend = out / "sample.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(blend))
        print(f"[demo] imported the sample: {blend}")
    else:
        print("[demo] the importer is not there yet: nothing imported")
    print(f"[demo] outputs in {out} ({time.perf_counter() - started:.1f} s)")


if __name__ == "__main__":
    main()
