"""Safe output files: every writer of the project goes through :func:`atomic_write`.

A file is written under no name of its own in the destination's folder
(Linux ``O_TMPFILE``; elsewhere a hidden ``.<name>.<random>.tmp``), flushed
and fsynced, then renamed onto the target with :func:`os.replace`.  Killed,
interrupted or out of disk space at any point before that rename, the old
file is intact; on an exception or a signal Python can handle the temporary
file is removed (an unnamed one vanishes even on SIGKILL).  A symlinked
target keeps its link: the file it points to is replaced.

:func:`refuse_inputs` stops an output that is one of the inputs (the same
file through links too) before anything is written.
"""

from __future__ import annotations

import contextlib
import os

TMP_SUFFIX = ".tmp"


class OutputError(OSError):
    """An output path refused before writing (it is an input, or not a file we may replace)."""


def same_file(a, b) -> bool:
    """Whether paths ``a`` and ``b`` name the same existing file (symlinks and hard links included)."""
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        return False


def refuse_inputs(output, inputs, *, what: str = "input") -> None:
    """Raise :class:`OutputError` when ``output`` is the same file as one of ``inputs`` (None ignored)."""
    for source in inputs:
        if source and same_file(output, source):
            raise OutputError(
                f"{os.fspath(output)}: is the {what} {os.fspath(source)}; "
                "expected a different output file (it would replace its own input)"
            )


def check_output(path, inputs=(), *, what: str = "input") -> str:
    """The file a write to ``path`` would replace, checked before any work: :class:`OutputError` if
    ``path`` is a directory or a device, its folder is missing, or it is one of ``inputs``."""
    target = _target(path)
    folder = os.path.dirname(target) or "."
    if not os.path.isdir(folder):
        raise OutputError(
            f"{os.fspath(path)}: the folder {folder} does not exist; expected an existing folder"
        )
    refuse_inputs(path, inputs, what=what)
    return target


def _target(path) -> str:
    """The file a write to ``path`` replaces: a symlink's target, and never a directory."""
    path = os.path.realpath(os.fspath(path))
    if os.path.isdir(path):
        raise OutputError(f"{path}: is a directory; expected a file name")
    if os.path.exists(path) and not os.path.isfile(path):
        raise OutputError(f"{path}: is not a regular file; expected a file name to write")
    return path


def _mode_of(path: str) -> int:
    try:
        return os.stat(path).st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def _open_unnamed(folder: str):
    """An ``O_TMPFILE`` file in ``folder`` (fd), or None where the system or file system has none."""
    flag = getattr(os, "O_TMPFILE", 0)
    if not flag or not os.path.isdir("/proc/self/fd"):
        return None
    try:
        return os.open(folder, flag | os.O_WRONLY, 0o600)
    except OSError as exc:
        if exc.errno in (getattr(os, "EOPNOTSUPP", -1), getattr(os, "EISDIR", -1), getattr(os, "EINVAL", -1)):
            return None
        raise


@contextlib.contextmanager
def atomic_write(path, mode: str = "wb", *, encoding: str | None = "utf-8", newline: str | None = None):
    """A file object for ``path``'s new content; the target is replaced only when the block ends cleanly.

    ``mode`` ``"wb"`` or ``"w"`` (text: ``encoding``, ``newline`` as :func:`open`).
    On any exception (``KeyboardInterrupt`` and ``SystemExit`` included) the
    temporary file is removed and the target is left as it was.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_write mode must be 'w' or 'wb', not {mode!r}")
    target = _target(path)
    folder = os.path.dirname(target) or "."
    fd = _open_unnamed(folder)
    named = None
    if fd is None:  # no O_TMPFILE here: a named temporary file (tempfile: loaded only then)
        import tempfile

        fd, named = tempfile.mkstemp(prefix=f".{os.path.basename(target)}.", suffix=TMP_SUFFIX, dir=folder)
    try:
        kwargs = {} if mode == "wb" else {"encoding": encoding, "newline": newline}
        with os.fdopen(fd, mode, closefd=False, **kwargs) as f:
            yield f
            f.flush()
            os.fchmod(fd, _mode_of(target))
            os.fsync(fd)
        if named is None:  # give the unnamed file a name beside the target, then rename it over
            named = _name_unnamed(fd, folder, os.path.basename(target))
        os.replace(named, target)
        named = None
        _fsync_folder(folder)
    finally:
        os.close(fd)
        if named is not None:
            with contextlib.suppress(OSError):
                os.unlink(named)


def _linkat():
    """libc's ``linkat`` (ctypes), or None; ``os.link`` cannot follow ``/proc/self/fd`` links."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.linkat
    except (ImportError, OSError, AttributeError):
        return None


def _name_unnamed(fd: int, folder: str, name: str) -> str:
    """A hidden name in ``folder`` for the ``O_TMPFILE`` file ``fd`` (a copy if it cannot be linked)."""
    linkat = _linkat()
    if linkat is not None:
        for attempt in range(100):
            link = os.path.join(folder, f".{name}.{os.getpid()}.{attempt}{TMP_SUFFIX}")
            if linkat(-100, f"/proc/self/fd/{fd}".encode(), -100, os.fsencode(link), 0x400) == 0:
                return link  # AT_FDCWD = -100, AT_SYMLINK_FOLLOW = 0x400
            import ctypes

            if ctypes.get_errno() != 17:  # EEXIST: try the next name; anything else: copy
                break
    import tempfile

    out, link = tempfile.mkstemp(prefix=f".{name}.", suffix=TMP_SUFFIX, dir=folder)
    try:
        offset, size = 0, os.fstat(fd).st_size
        src = os.open(f"/proc/self/fd/{fd}", os.O_RDONLY)
        try:
            while offset < size:
                sent = os.sendfile(out, src, offset, size - offset)
                if sent == 0:
                    break
                offset += sent
        finally:
            os.close(src)
        os.fchmod(out, os.fstat(fd).st_mode & 0o7777)
        os.fsync(out)
    except BaseException:
        os.close(out)
        os.unlink(link)
        raise
    os.close(out)
    return link


def _fsync_folder(folder: str) -> None:
    """Make the rename durable (where a folder can be opened: not on Windows)."""
    try:
        dfd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dfd)
    except OSError:
        pass
    finally:
        os.close(dfd)


def write_bytes(path, data: bytes) -> None:
    """Replace ``path`` with ``data`` safely (:func:`atomic_write`)."""
    with atomic_write(path, "wb") as f:
        f.write(data)


def write_text(path, text: str, *, encoding: str = "utf-8") -> None:
    """Replace ``path`` with ``text`` safely (:func:`atomic_write`)."""
    with atomic_write(path, "w", encoding=encoding) as f:
        f.write(text)


# --- outputs written by another program (Blender's renderer) --------------------------------------

PARTIAL_PREFIX = ".mocap_interp-partial-"


def partial_folder(folder) -> str:
    """A new hidden folder in ``folder`` for outputs another program writes by name (rendered frames).

    Named ``.mocap_interp-partial-<pid>`` (and a number when taken): recognisable, and removed by
    :func:`remove_stale_partials` once its process is gone (e.g. after a SIGKILL).
    """
    folder = os.fspath(folder)
    remove_stale_partials(folder)
    for attempt in range(100):
        path = os.path.join(folder, f"{PARTIAL_PREFIX}{os.getpid()}" + (f".{attempt}" if attempt else ""))
        try:
            os.mkdir(path, 0o700)
            return path
        except FileExistsError:
            continue
    raise OutputError(f"{folder}: cannot make a temporary folder")


def remove_stale_partials(folder) -> None:
    """Delete the :func:`partial_folder` s in ``folder`` whose process no longer runs."""
    import shutil

    try:
        names = os.listdir(folder)
    except OSError:
        return
    for name in names:
        if not name.startswith(PARTIAL_PREFIX):
            continue
        try:
            pid = int(name[len(PARTIAL_PREFIX) :].split(".")[0])
            os.kill(pid, 0)
        except (ValueError, ProcessLookupError):
            shutil.rmtree(os.path.join(folder, name), ignore_errors=True)
        except PermissionError:  # alive, someone else's
            pass


def replace_with(finished, path) -> None:
    """Replace ``path`` with the complete file ``finished`` (in the same file system): fsync, rename.

    For files a writer of ours cannot stream through :func:`atomic_write` (Blender's renderer
    writes by name): the caller writes and checks ``finished`` first.  The same target rules
    (a symlink's target is replaced; never a directory or a device).
    """
    target = _target(path)
    fd = os.open(os.fspath(finished), os.O_RDONLY)
    try:
        os.fsync(fd)
        os.fchmod(fd, _mode_of(target))
    finally:
        os.close(fd)
    os.replace(finished, target)
    _fsync_folder(os.path.dirname(target) or ".")
