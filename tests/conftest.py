"""Test harness.

* The source tree is loaded as the package ``mocap_interp`` for bpy-free tests.
* Blender tests use the *installed* extension (``bl_ext.user_default.mocap_interp``),
  built and installed once per session with Blender's own tools; the Blender user
  folder is a temporary directory, set before the first ``import bpy``.
* Data from ``../shared`` skips when absent on a developer machine, fails in CI.
"""

from __future__ import annotations

import importlib
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
MOCAP = SHARED / "mocap"
REFERENCE = SHARED / "reference"
SAMPLES = ROOT / "samples"
IN_CI = os.environ.get("CI", "").lower() == "true"

# Keep Blender away from the user's own configuration (before any `import bpy`).
os.environ["BLENDER_USER_RESOURCES"] = tempfile.mkdtemp(prefix="mocap_interp_blender_user_")


sys.path.insert(0, str(ROOT / "tools"))
try:
    import extension  # the build / install / source-package helpers (no bpy at import)
finally:
    sys.path.pop(0)

extension.load_source_package()

# The four CMU clips: (skeleton, motion, frames).
CMU_CLIPS = [
    ("07-walk.asf", "07_05-walk.amc", 517),
    ("09-run.asf", "09_06-run.amc", 141),
    ("131-dance.asf", "131_04-dance.amc", 1086),
    ("135-martialArts.asf", "135_06-martialArts.amc", 3261),
]
CMU_IDS = [amc.split("-")[0] for _, amc, _ in CMU_CLIPS]


def run_cli(*args, check: bool = True, **kwargs) -> subprocess.CompletedProcess:
    """``python cli.py ARGS`` in a new process from the folder above the repository, output captured as
    text; with ``check`` a non-zero exit fails the test with the command's stderr."""
    kwargs.setdefault("cwd", ROOT.parent)
    command = [sys.executable, str(ROOT / "cli.py"), *map(str, args)]
    r = subprocess.run(command, capture_output=True, text=True, **kwargs)
    assert not check or r.returncode == 0, (
        f"cli.py {' '.join(map(str, args))} exited {r.returncode}: {r.stderr}"
    )
    return r


def need_shared(path: Path) -> Path:
    """A file of ../shared: skip without it on a developer machine, fail in CI."""
    if not path.exists():
        msg = f"{path} is missing (../shared beside the clone holds the CMU clips and references)"
        if IN_CI:
            pytest.fail(msg + " — required when CI=true")
        pytest.skip(msg)
    return path


def repeated_amc(amc: Path, out: Path, times: int) -> Path:
    """``amc``'s frames ``times`` over, renumbered from 1: a longer clip of the same motion, at ``out``."""
    text = amc.read_text()
    start = text.index("\n1\n") + 1
    parts = re.split(r"(?m)^(\d+)\n", text[start:])[1:]  # number, frame text, number, frame text, …
    frames = parts[1::2]
    body = "".join(f"{k + 1}\n{frames[k % len(frames)]}" for k in range(times * len(frames)))
    out.write_text(text[:start] + body)
    return out


def need_distributed():
    """Dask distributed (``requirements/study.txt``, which ``make test`` installs): skip without it on a
    developer machine, fail in CI."""
    try:
        import distributed
    except ImportError as exc:
        if IN_CI:
            pytest.fail(f"Dask distributed is required when CI=true (make test installs it): {exc}")
        pytest.skip(f"Dask distributed not installed (pip install -r requirements/study.txt): {exc}")
    return distributed


@pytest.fixture(params=CMU_CLIPS, ids=CMU_IDS)
def cmu_clip(request):
    """(asf path, amc path, frame count) of each CMU clip in turn."""
    asf, amc, frames = request.param
    return need_shared(MOCAP / asf), need_shared(MOCAP / amc), frames


@pytest.fixture
def martial_arts():
    return need_shared(MOCAP / "135-martialArts.asf"), need_shared(MOCAP / "135_06-martialArts.amc")


# --- Blender (the real bpy module) ------------------------------------------------

EXTENSION_MODULE = "bl_ext.user_default.mocap_interp"


def _import_bpy():
    try:
        import bpy
    except ImportError as exc:  # a plain-Python run of the bpy-free tests
        if IN_CI:
            pytest.fail(f"bpy is required in CI: {exc}")
        pytest.skip(f"bpy not installed: {exc}")
    return bpy


@pytest.fixture(scope="session")
def extension_zip(tmp_path_factory):
    """The extension zip, built and validated by Blender's own builder."""
    _import_bpy()
    return extension.build(tmp_path_factory.mktemp("dist"))


@pytest.fixture(scope="session")
def installed_extension(extension_zip):
    """The extension installed from its zip and enabled, as a user gets it."""
    bpy = _import_bpy()
    extension.install(bpy, extension_zip)
    module = importlib.import_module(EXTENSION_MODULE)
    assert module.__file__.startswith(os.environ["BLENDER_USER_RESOURCES"]), module.__file__
    return module


class InstalledExtension:
    """The installed package; ``ext.sub("blender.armature")``… import on access."""

    def __init__(self, module):
        self.module = module
        self.__name__ = module.__name__

    def __getattr__(self, name):
        try:
            return importlib.import_module(f"{self.__name__}.{name}")
        except ModuleNotFoundError:
            return getattr(self.module, name)

    def sub(self, dotted: str):
        """A submodule by dotted path, e.g. ``ext.sub("blender.armature")``."""
        return importlib.import_module(f"{self.__name__}.{dotted}")


@pytest.fixture
def blender(installed_extension):
    """``(bpy, ext)`` on an empty factory scene, with the installed extension enabled."""
    bpy = _import_bpy()
    extension.fresh_scene(bpy)
    import addon_utils

    enabled = {mod.__name__ for mod in addon_utils.modules() if addon_utils.check(mod.__name__)[1]}
    assert EXTENSION_MODULE in enabled, "the extension was disabled by the reset"
    return bpy, InstalledExtension(installed_extension)


def pytest_collection_modifyitems(config, items):
    """Tests that use Blender get the ``blender`` marker (the version matrix runs only those)."""
    for item in items:
        if {"blender", "installed_extension", "extension_zip"} & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.blender)


@pytest.fixture
def full_disk(tmp_path):
    """A 64 KiB tmpfs (unmounted afterwards); skipped when the test cannot mount one."""
    folder = tmp_path / "small"
    folder.mkdir()
    if os.geteuid() != 0:
        pytest.skip("a real full disk needs a tmpfs mount: run as root (mount -t tmpfs -o size=64k)")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(folder)], capture_output=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.decode().strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], check=True)
