"""Independent pieces of one numpy computation run on the machine's cores, in threads.

numpy releases the GIL inside its loops over arrays, so pieces that work on
large arrays (the blocks of start frames of the segment cost table) run side
by side in one process, sharing their inputs and writing disjoint parts of one
output.  Pieces of many small operations gain nothing: the GIL serialises them.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

#: At most this many threads: past it the pieces get too small to pay for their Python overhead.
MAX_THREADS = 4


def count() -> int:
    """Threads to use: the cores this process may run on, at most :data:`MAX_THREADS`;
    ``MOCAP_INTERP_THREADS`` in the environment sets it (1: everything in the calling thread)."""
    wanted = os.environ.get("MOCAP_INTERP_THREADS")
    if wanted:
        return max(1, int(wanted))
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, min(cores, MAX_THREADS))


def interleaved(items) -> list[list]:
    """``items`` in :func:`count` parts taken in turn (``items[i::n]``): early and late items, often
    unequal in cost, spread over every part."""
    items = list(items)
    n = max(1, min(count(), len(items)))
    return [items[i::n] for i in range(n)]


def run(fn, parts) -> list:
    """``fn(part)`` for every part, one thread each (the calling thread alone for one part); the
    results in part order.  An exception in a part is raised here once every part is done."""
    parts = list(parts)
    if len(parts) <= 1:
        return [fn(part) for part in parts]
    with ThreadPoolExecutor(max_workers=len(parts), thread_name_prefix="mocap_interp") as pool:
        futures = [pool.submit(fn, part) for part in parts]
        return [f.result() for f in futures]
