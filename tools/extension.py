"""Validate, build and install the extension with Blender's own tools.

    python tools/extension.py validate|build [--out dist]

Runs ``blender_ext.py`` shipped inside the ``bpy`` module (the same builder and
validator Blender uses), with Blender's list of valid tags.  Found without
importing bpy, so it is quick.

Also the set-up shared by the tests, benchmarks and demo: the source tree as
the package ``mocap_interp`` (:func:`load_source_package`), the zip installed
into Blender (:func:`install`), an empty factory scene (:func:`fresh_scene`).
Nothing here imports bpy at module level: the functions that need it take it.
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tomllib
from pathlib import Path

from source_package import load_source_package  # noqa: F401 - the tests' and benchmarks' entry

ROOT = Path(__file__).resolve().parents[1]


def blender_scripts() -> Path:
    """``<bpy>/<version>/scripts`` of the installed bpy module."""
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("bpy is not installed in this Python (make venvs it: see README)")
    pkg = Path(next(iter(spec.submodule_search_locations)))
    versions = sorted(p for p in pkg.iterdir() if p.is_dir() and p.name[:1].isdigit())
    if not versions:
        raise SystemExit(f"no Blender version folder in {pkg}")
    return versions[-1] / "scripts"


def blender_ext(*args: str) -> None:
    scripts = blender_scripts()
    tool = scripts / "addons_core" / "bl_pkg" / "cli" / "blender_ext.py"
    tags = scripts / "modules" / "_bpy_internal" / "extensions" / "tags.py"
    cmd = [sys.executable, str(tool), *args, "--valid-tags", str(tags)]
    if subprocess.run(cmd).returncode:
        raise SystemExit(f"blender_ext {args[0]} failed")


def zip_path(out: Path) -> Path:
    manifest = tomllib.loads((ROOT / "blender_manifest.toml").read_text())
    return out / f"{manifest['id']}-{manifest['version']}.zip"


def build(out: Path) -> Path:
    """Build ``out/mocap_interp-<version>.zip``, validate the zip, return its path."""
    out.mkdir(parents=True, exist_ok=True)
    target = zip_path(out)
    target.unlink(missing_ok=True)
    blender_ext("build", "--source-dir", str(ROOT), "--output-dir", str(out))
    blender_ext("validate", str(target))
    return target


def install(bpy, zip_path: Path) -> None:
    """Install the zip into Blender's ``user_default`` repository and enable it, as a user does."""
    result = bpy.ops.extensions.package_install_files(
        filepath=str(zip_path), repo="user_default", enable_on_install=True
    )
    if result != {"FINISHED"}:
        raise RuntimeError(f"installing {zip_path} failed: {result}")


def fresh_scene(bpy) -> None:
    """An empty factory scene (installed extensions stay enabled)."""
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=["validate", "build"])
    parser.add_argument("--out", type=Path, default=ROOT / "dist")
    args = parser.parse_args(argv)
    if args.action == "validate":
        blender_ext("validate", str(ROOT))
    else:
        print(build(args.out))


if __name__ == "__main__":
    main()
