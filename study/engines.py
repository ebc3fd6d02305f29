"""Where a study's tasks run: a process pool on this machine, or a Dask distributed cluster.

Both take the same picklable task function and yield ``(item, result,
error)`` as tasks finish, in any order; ``error`` (one line) is set when the
task could not return (its worker process died).  A crash is isolated: the
pool's clips that were in flight when a process died are run again, each on
its own process, so only the clip that kills its process is a failure.
Dask is optional (``requirements/study.txt``); it is imported only here.
"""

from __future__ import annotations

import multiprocessing
import os
import tempfile
import zipfile
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from ..parallel import children
from ..parallel.children import die_with_parent, end

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
#: The parts of the source tree a worker needs (bpy-free): shipped to Dask workers as a zip.
WORKER_PACKAGES = ("io_asf_amc", "parallel", "interp", "view", "report", "study")
WORKER_MODULES = ("__init__.py", "console.py", "arguments.py")  # the root modules the bpy-free packages use


class EngineError(Exception):
    """An engine that cannot start (no dask, no scheduler at the address): one line for the user."""


#: The schemes of a Dask scheduler address.
SCHEMES = ("tcp://", "tls://", "ws://", "wss://", "inproc://")
#: Seconds to wait for a scheduler's first bytes: a Dask scheduler sends its handshake on connect.
CONNECT_TIMEOUT = 10.0


def check_scheduler(scheduler: str | None) -> None:
    """``ValueError`` unless ``scheduler`` is None, ``processes``, ``local`` or a Dask address."""
    if scheduler is None or scheduler in ("processes", "local"):
        return
    if not scheduler.startswith(SCHEMES):
        raise ValueError(f"--scheduler {scheduler!r}: expected local or tcp://HOST:PORT")
    if scheduler.startswith("tcp://"):
        host, _, port = scheduler[len("tcp://") :].rstrip("/").rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ValueError(f"--scheduler {scheduler!r}: expected tcp://HOST:PORT with a port number")


def probe_scheduler(address: str, timeout: float = CONNECT_TIMEOUT) -> None:
    """:class:`EngineError` unless something at ``tcp://HOST:PORT`` answers as a Dask scheduler does:
    its handshake, unasked, as a message of a plausible length (8 bytes, little-endian)."""
    import socket

    host, _, port = address[len("tcp://") :].rstrip("/").rpartition(":")
    host = host.strip("[]")
    try:
        with socket.create_connection((host, int(port)), timeout=timeout) as sock:
            sock.settimeout(timeout)
            head = b""
            while len(head) < 8:
                part = sock.recv(8 - len(head))
                if not part:
                    break
                head += part
    except TimeoutError:
        raise EngineError(
            f"--scheduler {address}: no Dask scheduler there (connected, but no Dask handshake in "
            f"{timeout:g} s)"
        ) from None
    except OSError as exc:
        raise EngineError(
            f"--scheduler {address}: cannot reach the Dask scheduler ({exc.strerror or exc})"
        ) from None
    if len(head) < 8 or not 0 < int.from_bytes(head, "little") < 1 << 24:
        raise EngineError(
            f"--scheduler {address}: no Dask scheduler there (the service answers another protocol)"
        )


def _context():
    # fork: the children inherit the loaded source package (``mocap_interp`` is not on sys.path).
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods else None)


def _run_in_child(fn, item, conn, parent: int) -> None:
    die_with_parent(parent)
    try:
        conn.send((True, fn(item)))
    except BaseException as exc:  # noqa: BLE001 - reported to the parent, which decides
        conn.send((False, f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


def run_isolated(fn, item) -> tuple[object, str | None]:
    """``fn(item)`` in a process of its own: ``(result, None)``, or ``(None, why it failed)``."""
    ctx = _context()
    parent, child = ctx.Pipe(duplex=False)
    process = ctx.Process(target=_run_in_child, args=(fn, item, child, os.getpid()), daemon=True)
    process.start()
    child.close()
    try:
        ok, value = parent.recv()
    except EOFError:  # the process died before answering
        process.join()
        code = process.exitcode
        how = f"killed by signal {-code}" if code is not None and code < 0 else f"exit code {code}"
        return None, f"worker process died ({how})"
    finally:
        parent.close()
        end([process])  # at once when the parent is interrupted; a finished one is only reaped
    process.join()
    return (value, None) if ok else (None, value)


def cores() -> int:
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


class ProcessPool:
    """A pool of ``workers`` processes on this machine (at most one per core and per task); one task per
    process at a time.  The workers end with the pool, and with this process however it ends
    (:mod:`parallel.children`)."""

    name = "process pool"

    def __init__(self, workers: int | None = None, tasks: int | None = None):
        self.workers = max(1, min(workers or cores(), cores(), tasks or cores()))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def map_unordered(self, fn: Callable, items: Iterable) -> Iterator[tuple[object, object, str | None]]:
        pending = list(items)[::-1]
        while pending:
            suspects = []
            pool = ProcessPoolExecutor(
                self.workers, mp_context=_context(), initializer=die_with_parent, initargs=(os.getpid(),)
            )
            inflight: dict = {}
            finished = False
            try:
                while pending or inflight:
                    # no more than one task per process: when one dies, the in-flight ones are the suspects
                    while pending and len(inflight) < self.workers:
                        item = pending.pop()
                        try:
                            inflight[pool.submit(fn, item)] = item
                        except BrokenProcessPool:  # a process died since the last wait: not run, kept
                            pending.append(item)
                            break
                    done, _ = wait(inflight, return_when=FIRST_COMPLETED)
                    broken = False
                    for future in done:
                        item = inflight.pop(future)
                        try:
                            yield item, future.result(), None
                        except BrokenProcessPool:
                            suspects.append(item)
                            broken = True
                        except Exception as exc:  # the task raised: its error, not a crash
                            yield item, None, f"{type(exc).__name__}: {exc}"
                    if broken:
                        suspects.extend(inflight.values())
                        inflight.clear()
                        break
                finished = True
            finally:
                if not finished:  # interrupted, terminated or closed early: the workers end now
                    end(list(getattr(pool, "_processes", {}).values()))
                pool.shutdown(wait=True, cancel_futures=True)
            for item in suspects:  # each alone: a crash now is that clip's own
                result, error = run_isolated(fn, item)
                yield item, result, error


def package_zip(directory) -> Path:
    """The bpy-free source package as ``mocap_interp/…`` in a zip (what Dask workers import)."""
    path = Path(directory) / "mocap_interp_study.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for module in WORKER_MODULES:
            z.write(PACKAGE_ROOT / module, f"mocap_interp/{module}")
        for package in WORKER_PACKAGES:
            for f in sorted((PACKAGE_ROOT / package).rglob("*.py")):
                rel = f.relative_to(PACKAGE_ROOT)
                z.write(f, f"mocap_interp/{rel.as_posix()}")
    return path


#: Seconds to wait for a Dask worker before running again the clips whose worker died.
WORKER_WAIT = 120


class DaskCluster:
    """A Dask distributed cluster: ``"local"`` (a ``LocalCluster`` of ``workers`` processes, one thread
    each) or the address of a running scheduler (``tcp://HOST:PORT``).

    The workers get the source package as a zip (``Client.upload_file``); they
    need numpy and must see the clips' paths.
    """

    def __init__(self, scheduler: str, workers: int | None = None):
        self.scheduler = scheduler
        self.workers = max(1, workers or os.cpu_count() or 1)
        self.name = "Dask LocalCluster" if scheduler == "local" else f"Dask {scheduler}"
        self.cluster = self.client = None

    def __enter__(self):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise EngineError(
                "--scheduler needs Dask distributed: pip install -r requirements/study.txt"
            ) from None
        try:
            if self.scheduler == "local":
                # each worker ends with this process, however it ends (:func:`parallel.children.dask_setup`)
                self.cluster = LocalCluster(
                    n_workers=self.workers, threads_per_worker=1, processes=True, dashboard_address=None,
                    preload=[children.__file__], env={children.PARENT_PID: str(os.getpid())},
                )  # fmt: skip
                self.client = Client(self.cluster)
            else:
                if self.scheduler.startswith("tcp://"):
                    probe_scheduler(self.scheduler)
                self.client = Client(self.scheduler, timeout=f"{CONNECT_TIMEOUT:g}s")
            # to the workers only (Client.upload_file also loads it into the scheduler, which for a
            # LocalCluster is this process: it would replace the package this process runs from)
            from distributed.diagnostics.plugin import UploadFile

            with tempfile.TemporaryDirectory(prefix="mocap_interp_study_") as tmp:
                self.client.register_plugin(UploadFile(str(package_zip(tmp)), load=True), name="mocap_interp")
        except EngineError:
            self.__exit__(None, None, None)
            raise
        except (OSError, MemoryError, ValueError, TypeError) as exc:  # a service that is not Dask's, too
            self.__exit__(None, None, None)
            raise EngineError(
                f"--scheduler {self.scheduler}: cannot reach the Dask scheduler "
                f"({type(exc).__name__}: {' '.join(str(exc).split())})"
            ) from None
        return self

    def __exit__(self, *exc):
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        return False

    def map_unordered(self, fn: Callable, items: Iterable) -> Iterator[tuple[object, object, str | None]]:
        """Every item once; an item whose worker died is run again alone, after the others, so that
        only the clip that kills its worker fails (a crash also takes the tasks running beside it)."""
        from distributed import KilledWorker, as_completed

        def outcome(future, item):
            try:
                return item, future.result(), None
            except Exception as exc:
                return item, None, f"{type(exc).__name__}: {' '.join(str(exc).split())}"
            finally:
                future.release()

        futures = {self.client.submit(fn, item, pure=False): item for item in items}
        again = []
        for future in as_completed(futures):
            if future.status == "error" and isinstance(future.exception(), KilledWorker):
                again.append(futures[future])
                future.release()
                continue
            yield outcome(future, futures[future])
        for item in again:
            try:  # a LocalCluster does not replace dead workers by itself
                if self.cluster is not None:
                    self.cluster.scale(self.workers)
                self.client.wait_for_workers(1, timeout=WORKER_WAIT)
            except (TimeoutError, OSError) as exc:
                yield item, None, f"KilledWorker: no Dask worker left to run it again ({exc})"
                continue
            yield outcome(self.client.submit(fn, item, pure=False), item)


def make_engine(scheduler: str | None, workers: int | None, tasks: int | None = None):
    """The engine of ``--scheduler`` (None: the process pool; ``ValueError`` for an address that is
    none, :func:`check_scheduler`); ``tasks``: how many there are (no more local workers than that)."""
    check_scheduler(scheduler)
    if scheduler is None or scheduler == "processes":
        return ProcessPool(workers, tasks)
    if scheduler == "local":
        workers = max(1, min(workers or cores(), cores(), tasks or cores()))
    return DaskCluster(scheduler, workers)
