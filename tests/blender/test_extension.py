"""The extension as a package: manifest, zip, install, register/unregister, bpy-free layers."""

import subprocess
import sys
import zipfile

from conftest import EXTENSION_MODULE, ROOT

PANEL = "VIEW3D_PT_mocap_resample"


def test_zip_holds_the_addon_only(extension_zip):
    names = zipfile.ZipFile(extension_zip).namelist()
    assert "blender_manifest.toml" in names and "__init__.py" in names
    assert any(n.startswith("io_asf_amc/") for n in names)
    for excluded in ("tests/", "samples/", "tools/", ".venv", "benchmarks/", ".ci/", "cli.py", "Makefile"):
        assert not any(n.startswith(excluded) for n in names), excluded
    assert extension_zip.name.startswith("mocap_interp-")


def test_installed_and_enabled(blender):
    bpy, ext = blender
    assert ext.__name__ == EXTENSION_MODULE
    assert hasattr(bpy.types, PANEL)


def test_register_unregister_register(blender):
    bpy, ext = blender
    import addon_utils

    classes_before = {name for name in dir(bpy.types)}
    addon_utils.disable(EXTENSION_MODULE, default_set=True)
    assert not hasattr(bpy.types, PANEL)
    leftovers = {n for n in dir(bpy.types) if "mocap" in n.lower()}
    assert not leftovers, leftovers
    addon_utils.enable(EXTENSION_MODULE, default_set=True)
    assert hasattr(bpy.types, PANEL)
    assert {name for name in dir(bpy.types)} == classes_before
    # menus are not duplicated by a second register
    import_menu = bpy.types.TOPBAR_MT_file_import
    draws = [
        f
        for f in getattr(import_menu.draw, "_draw_funcs", [])
        if "mocap_interp" in getattr(f, "__module__", "")
    ]
    assert len(draws) == len(set(draws))


BPY_FREE_IMPORT = """
import importlib, importlib.util, pkgutil, sys
sys.modules["bpy"] = None  # any `import bpy` now fails
sys.modules["mathutils"] = None
root = sys.argv[1]
spec = importlib.util.spec_from_file_location(
    "mocap_interp", root + "/__init__.py", submodule_search_locations=[root]
)
package = importlib.util.module_from_spec(spec)
sys.modules["mocap_interp"] = package
spec.loader.exec_module(package)
for name in ("mocap_interp.io_asf_amc", "mocap_interp.interp"):
    layer = importlib.import_module(name)
    for info in pkgutil.iter_modules(layer.__path__):
        if info.name != "blender":
            importlib.import_module(name + "." + info.name)
print("ok")
"""


def test_bpy_free_layers_import_without_bpy():
    out = subprocess.run([sys.executable, "-c", BPY_FREE_IMPORT, str(ROOT)], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
