"""The layout tells the truth: one straight chain of packages, and bpy only on the Blender side.

Every module of the extension is parsed (``ast``, nothing is imported), its
imports resolved to modules of the tree — module-level and function-level
alike, since a deferred import is still a dependency.  The packages form one
chain, each importing only those before it:

    console | arguments | io_asf_amc | parallel → interp → view → report → study → blender → operators → root

and ``bpy``/``mathutils``/``bpy_extras`` are never reached, directly or
through other modules, from ``console``, the format layer, ``interp`` or ``report``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE_ROOTS = ("io_asf_amc", "parallel", "interp", "view", "report", "study", "blender", "operators")
#: The chain: a module may import modules of its own package or of a package with a lower rank.
RANK = {
    "console": 0,  # the console progress bar (no imports of the tree)
    "arguments": 0,  # checks of what a user asks for (no imports of the tree)
    "io_asf_amc": 0,
    "parallel": 0,
    "interp": 1,
    "view": 2,
    "report": 3,
    "study": 4,
    "blender": 5,
    "operators": 6,
    "": 7,  # the package root (__init__.py: register / unregister)
}
BPY_FREE = ("console", "arguments", "io_asf_amc", "parallel", "interp", "view", "report", "study")
BLENDER_MODULES = {"bpy", "mathutils", "bpy_extras", "bl_math", "gpu", "blf"}


def module_files() -> dict[str, Path]:
    """Dotted names (relative to the extension root) of every module of the extension."""
    # the root's modules (cli.py is the command-line entry, not part of the extension)
    out = {("" if p.stem == "__init__" else p.stem): p for p in ROOT.glob("*.py") if p.name != "cli.py"}
    for top in PACKAGE_ROOTS:
        for path in sorted((ROOT / top).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def package_of(module: str) -> str:
    return module.split(".")[0]


def imports_of(module: str, path: Path, known: set[str]) -> tuple[set[str], set[str]]:
    """(modules of the tree, outside top-level modules) that ``module`` imports anywhere in its file."""
    is_package = path.name == "__init__.py"
    here = module.split(".") if module else []
    base = here if is_package else here[:-1]
    inner, outer = set(), set()

    def add(name: str) -> None:
        # the longest known prefix: "interp.rotations.quat_multiply" -> "interp.rotations"
        parts = name.split(".")
        for n in range(len(parts), -1, -1):
            candidate = ".".join(parts[:n])
            if candidate in known and (n or not name):
                inner.add(candidate)
                return
        if name:
            inner.add(name)

    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                top = alias.name.split(".")[0]
                if alias.name.startswith("mocap_interp."):
                    add(alias.name.removeprefix("mocap_interp."))
                else:
                    outer.add(top)
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                if (node.module or "").startswith("mocap_interp"):
                    target = (node.module or "").removeprefix("mocap_interp").lstrip(".")
                else:
                    outer.add((node.module or "").split(".")[0])
                    continue
            else:
                up = base[: len(base) - (node.level - 1)] if node.level > 1 else base
                target = ".".join(up + ([node.module] if node.module else []))
            if node.module:
                add(target)
            for alias in node.names:  # "from . import rotations" names a module
                full = f"{target}.{alias.name}" if target else alias.name
                if full in known:
                    add(full)
                elif not node.module:
                    add(target)
    inner.discard(module)
    return inner, outer


@pytest.fixture(scope="module")
def graph():
    files = module_files()
    known = set(files)
    return {m: imports_of(m, p, known) for m, p in files.items()}


def test_every_import_resolves_to_a_module_of_the_tree(graph):
    known = set(graph)
    unknown = {(m, t) for m, (inner, _) in graph.items() for t in inner if t not in known}
    assert not unknown, f"imports of nothing in the tree: {sorted(unknown)}"


def test_packages_form_one_straight_chain(graph):
    wrong = []
    for module, (inner, _) in graph.items():
        src = package_of(module)
        for target in inner:
            dst = package_of(target)
            if dst != src and RANK[dst] >= RANK[src]:
                wrong.append(f"{module} ({src}) imports {target} ({dst})")
    assert not wrong, "imports against the chain:\n" + "\n".join(sorted(wrong))


def test_package_graph_has_no_cycle(graph):
    edges = {package_of(m): set() for m in graph}
    for module, (inner, _) in graph.items():
        edges[package_of(module)] |= {package_of(t) for t in inner} - {package_of(module)}
    state: dict[str, int] = {}

    def visit(node, path):
        state[node] = 1
        for nxt in edges[node]:
            if state.get(nxt) == 1:
                raise AssertionError(f"package cycle: {' -> '.join([*path, node, nxt])}")
            if nxt not in state:
                visit(nxt, [*path, node])
        state[node] = 2

    for node in edges:
        if node not in state:
            visit(node, [])


def test_bpy_is_never_reached_from_the_bpy_free_layers(graph):
    def reaches_blender(module, seen):
        if module in seen:
            return None
        seen.add(module)
        inner, outer = graph[module]
        if outer & BLENDER_MODULES:
            return [module]
        for target in inner:
            chain = reaches_blender(target, seen)
            if chain:
                return [module, *chain]
        return None

    bad = []
    for module in graph:
        if package_of(module) in BPY_FREE:
            chain = reaches_blender(module, set())
            if chain:
                bad.append(" -> ".join(chain) + " -> bpy")
    assert not bad, "bpy-free modules that reach Blender:\n" + "\n".join(bad)


def test_blender_packages_import_bpy_and_bpy_free_ones_do_not_sit_there(graph):
    """bpy-free code never sits in a Blender folder: every module there imports a Blender module."""
    plain = [
        m
        for m, (inner, outer) in graph.items()
        if package_of(m) in ("blender", "operators")
        and m not in ("blender", "operators")  # package docstrings
        and not outer & BLENDER_MODULES
        and not any(package_of(t) == "blender" for t in inner)
    ]
    assert not plain, f"modules of a Blender folder that use no Blender API: {plain}"


def test_the_checker_sees_a_cycle_and_bpy(tmp_path):
    """The checks can fail: a back-import and a bpy import are caught on a copy of two modules."""
    known = {"interp", "interp.rotations", "io_asf_amc", "io_asf_amc.amc"}
    bad = tmp_path / "amc.py"
    bad.write_text("import bpy\nfrom ..interp import rotations\n")
    inner, outer = imports_of("io_asf_amc.amc", bad, known)
    assert "interp.rotations" in inner and "bpy" in outer
    assert RANK[package_of("interp.rotations")] > RANK[package_of("io_asf_amc.amc")]
