"""The source tree as the package ``mocap_interp``, with no install: what ``cli.py``, the tests and the
benchmarks import it as.  Standard library only, so that the command line starts quickly."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def load_source_package(name: str = "mocap_interp", root: Path = ROOT):
    """The tree ``root`` (default this one) as the package ``name``; once per process and name (later
    calls return the loaded package).  Another name loads another tree beside it (benchmarks)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(
        name, Path(root) / "__init__.py", submodule_search_locations=[str(root)]
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
