"""Child processes that end with their parent, however it ends.

:func:`die_with_parent` runs first in every worker process (a pool's
initializer): on Linux the kernel sends the child SIGKILL when its parent
dies (``prctl(PR_SET_PDEATHSIG)``), so that a parent killed by SIGKILL, or
by SIGHUP when its terminal closes, leaves no worker behind.  The child
ignores the terminal's SIGINT and SIGHUP, which reach the whole process
group: the parent handles them and ends its children (:func:`end`).
A Dask worker that a ``LocalCluster`` starts gets the same through
:func:`dask_setup` (this file as its preload).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys

PR_SET_PDEATHSIG = 1
#: The environment variable naming the process that a cluster's worker ends with (:func:`dask_setup`).
PARENT_PID = "MOCAP_INTERP_PARENT_PID"


def die_with_parent(parent_pid: int | None = None) -> None:
    """In a child: SIGKILL when the parent ``parent_pid`` dies (Linux); exits now if it is already gone."""
    for name in ("SIGINT", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the parent's handler, inherited by fork
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if parent_pid is not None and os.getppid() != parent_pid:  # the parent died before the prctl
        os._exit(1)


def dask_setup(worker=None) -> None:
    """A Dask worker's preload (``preload=[this file]``): :func:`die_with_parent` of the process that
    :data:`PARENT_PID` names.  The kernel ends the worker with it, even a worker that cannot run Python
    code then (stopped, or in a C call that holds the GIL): Dask's own watch of the parent is a thread
    of the worker, which must run to see it gone."""
    pid = os.environ.get(PARENT_PID)
    die_with_parent(int(pid) if pid else None)


def end(processes) -> None:
    """SIGKILL to every process of ``processes`` (``multiprocessing.Process``) still alive, then reap them."""
    processes = list(processes)
    for p in processes:
        with contextlib.suppress(OSError, ValueError, AttributeError):
            if p.is_alive():
                p.kill()
    for p in processes:
        with contextlib.suppress(OSError, ValueError, AttributeError, AssertionError):
            p.join(5)
