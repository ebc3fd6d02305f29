"""Child processes that end with their parent, however it ends.

:func:`die_with_parent` runs first in every worker process (a pool's
initializer): on Linux the kernel sends the child SIGKILL when its parent
dies (``prctl(PR_SET_PDEATHSIG)``), so that a parent killed by SIGKILL, or
by SIGHUP when its terminal closes, leaves no worker behind.  The child
ignores the terminal's SIGINT and SIGHUP, which reach the whole process
group: the parent handles them and ends its children (:func:`end`).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys

PR_SET_PDEATHSIG = 1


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
