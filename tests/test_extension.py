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
    import_menu = getattr(bpy.types, "TOPBAR_MT_file_import")
    draws = [f for f in getattr(import_menu.draw, "_draw_funcs", []) if "mocap_interp" in getattr(f, "__module__", "")]
    assert len(draws) == len(set(draws))


def test_bpy_free_layers_import_without_bpy():
    code = (
        "import sys, importlib.util\n"
        "sys.modules['bpy'] = None; sys.modules['mathutils'] = None\n"
        f"spec = importlib.util.spec_from_file_location('mocap_interp', r'{ROOT / '__init__.py'}',"
        f" submodule_search_locations=[r'{ROOT}'])\n"
        "m = importlib.util.module_from_spec(spec); sys.modules['mocap_interp'] = m; spec.loader.exec_module(m)\n"
        "import pkgutil, importlib\n"
        "for pkg in ('mocap_interp.io_asf_amc', 'mocap_interp.interp'):\n"
        "    p = importlib.import_module(pkg)\n"
        "    for info in pkgutil.iter_modules(p.__path__):\n"
        "        if info.name != 'blender':\n"
        "            importlib.import_module(pkg + '.' + info.name)\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
