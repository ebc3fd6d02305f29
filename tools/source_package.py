"""The source tree as the package ``mocap_interp``, with no install: what ``cli.py``, the tests and the
benchmarks import it as.  Standard library only, so that the command line starts quickly."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def load_source_package():
    """``mocap_interp`` from ``ROOT``; once per process (later calls return the loaded package)."""
    if "mocap_interp" in sys.modules:
        return sys.modules["mocap_interp"]
    spec = importlib.util.spec_from_file_location(
        "mocap_interp", ROOT / "__init__.py", submodule_search_locations=[str(ROOT)]
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules["mocap_interp"] = module
    spec.loader.exec_module(module)
    return module
