"""One BLAS thread for a block of small numpy products: the OpenBLAS numpy ships with, through ctypes.

Key reduction's products are many small ones (``(8, 4) @ (4, n)``, batched
6×6 solves); OpenBLAS splits each over all cores and its waiting threads spin,
which on a busy machine costs more CPU than the split saves.  Inside Blender
numpy is already imported, so ``OPENBLAS_NUM_THREADS`` cannot be set; this
sets the count at run time (as ``threadpoolctl`` does) and puts it back.
Where numpy's BLAS is not a bundled OpenBLAS (or ctypes cannot reach it) it
does nothing.
"""

from __future__ import annotations

import contextlib
import ctypes
import glob
import os
from pathlib import Path

import numpy as np

_PREFIXES = ("openblas", "scipy_openblas")  # numpy < 2 / numpy >= 2 wheels
_SUFFIXES = ("64_", "_64_", "")


def _library_paths() -> list[str]:
    root = Path(np.__file__).resolve().parent
    folders = [root.parent / "numpy.libs", root / ".libs", root / ".dylibs"]
    found = []
    for folder in folders:
        for pattern in ("lib*openblas*", "*openblas*.dll"):
            found.extend(glob.glob(str(folder / pattern)))
    return sorted(set(found))


def _functions():
    """``(get, set)`` of the OpenBLAS numpy uses, or None."""
    for path in _library_paths():
        try:
            lib = ctypes.CDLL(path, mode=os.RTLD_NOLOAD if hasattr(os, "RTLD_NOLOAD") else 0)
        except OSError:
            continue
        for prefix in _PREFIXES:
            for suffix in _SUFFIXES:
                get = getattr(lib, f"{prefix}_get_num_threads{suffix}", None)
                put = getattr(lib, f"{prefix}_set_num_threads{suffix}", None)
                if get is not None and put is not None:
                    get.restype, put.argtypes = ctypes.c_int, [ctypes.c_int]
                    return get, put
    return None


_CACHE: list = []


def _cached():
    if not _CACHE:
        _CACHE.append(_functions())
    return _CACHE[0]


def threads() -> int | None:
    """numpy's OpenBLAS thread count, or None where it is not reachable."""
    found = _cached()
    return None if found is None else int(found[0]())


@contextlib.contextmanager
def single_thread():
    """Run the block with one OpenBLAS thread, then restore the count."""
    found = _cached()
    if found is None:
        yield
        return
    get, put = found
    before = int(get())
    if before == 1:
        yield
        return
    put(1)
    try:
        yield
    finally:
        put(before)
