"""The heap of a numpy process: glibc's malloc set to keep freed memory for the next array.

By default a block over 128 KiB (up to a threshold that moves with what was
freed before) is mapped fresh from the kernel and unmapped when freed, so a
whole-clip array pays its page faults again every time; under Dask's nanny
(``MALLOC_TRIM_THRESHOLD_=65536``) more so.  High mmap and trim thresholds
(``M_MMAP_THRESHOLD`` = -3, ``M_TRIM_THRESHOLD`` = -1 in malloc.h) keep freed
memory in the heap for the next array; it goes back to the system when the
process ends.  For short numpy processes (the CLI's numpy subcommands, study
workers), not Blender.  :func:`release_freed_memory` is the other way: the
freed memory the heap holds, given back now (between the windows of a long
key reduction, whose tables would otherwise leave holes that the next
whole-clip array does not fit).
"""

from __future__ import annotations

import os
import sys

_kept = []


def keep_freed_memory() -> None:
    """Once per process, on Linux with glibc; ``MALLOC_MMAP_THRESHOLD_`` set by the user wins."""
    if _kept or not sys.platform.startswith("linux") or "MALLOC_MMAP_THRESHOLD_" in os.environ:
        return
    _kept.append(True)
    try:
        import ctypes

        libc = ctypes.CDLL(None)
        libc.mallopt(-3, 256 << 20)
        libc.mallopt(-1, 512 << 20)
    except (OSError, AttributeError):  # no mallopt (not glibc): the default allocator
        pass


def release_freed_memory() -> None:
    """glibc's ``malloc_trim(0)``: the heap's free pages back to the system (elsewhere: nothing)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        ctypes.CDLL(None).malloc_trim(0)
    except (OSError, AttributeError):  # not glibc
        pass
