"""Safe output files: every writer of the project goes through :func:`atomic_write` or :func:`atomic_path`.

A file is written under no name of its own in the destination's folder
(Linux ``O_TMPFILE``; elsewhere a hidden ``.<name>.mocap-tmp-<pid>-<random>.tmp``),
flushed and fsynced, then renamed onto the target (:func:`_commit`, the one
rename of the project).  Killed, interrupted or out of disk space at any point
before that rename, the old file is intact; on an exception or a signal Python
can handle, the temporary file is removed (its name is recorded before the
file is made, so no handler can run in between), and an unnamed one vanishes
even on SIGKILL.  A named temporary file left by a killed process (SIGKILL cannot be
caught) carries its PID: the next write into that folder removes it once that
process is gone (:func:`clean_stale`).

Only regular files are replaced: a symlinked target keeps its link (the file
it points to is replaced); a directory, a device, a FIFO or a name ending in
``/`` is refused.  :func:`check_output` / :func:`check_outputs` refuse, before
any work, an output that is one of the inputs (the same file through links
too), two outputs that are one file, a missing or unwritable folder.
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import stat

TMP_MARK = ".mocap-tmp-"  # in every temporary file's name: .<name>.mocap-tmp-<pid>-<random><suffix>
TMP_SUFFIX = ".tmp"
_TEMPORARY = re.compile(r"^\..+\.mocap-tmp-(?P<pid>\d+)-[0-9a-f]+(\.[^.]*)?$")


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
    ``path`` names a folder (an existing one, or ending in ``/``), anything but a regular file, is in
    a missing or unwritable folder, or is one of ``inputs``."""
    target = _target(path)
    folder = os.path.dirname(target) or "."
    if not os.path.isdir(folder):
        raise OutputError(
            f"{os.fspath(path)}: the folder {folder} does not exist; expected an existing folder"
        )
    _check_writable(path, folder)
    refuse_inputs(path, inputs, what=what)
    return target


def check_outputs(paths, inputs=()) -> list[str]:
    """:func:`check_output` of every path (None skipped), and no two of them the same file."""
    targets: list[tuple[str, str]] = []
    for path in paths:
        if path is None:
            continue
        target = check_output(path, inputs)
        for other, other_target in targets:
            if target == other_target or same_file(path, other):
                raise OutputError(
                    f"{os.fspath(path)}: is also the output {os.fspath(other)}; expected a different file "
                    "for each output (one would replace the other)"
                )
        targets.append((os.fspath(path), target))
    return [t for _p, t in targets]


def is_temporary(name) -> bool:
    """Whether a file name is one of :func:`atomic_write`'s temporary files."""
    return _TEMPORARY.match(os.path.basename(os.fspath(name))) is not None


_cleaned: set[tuple[int, str]] = set()


def clean_stale(folder) -> list[str]:
    """Remove the temporary files in ``folder`` left by processes that are gone (once per process and
    folder); returns their names.  A live process's temporary files are never touched."""
    folder = os.path.abspath(os.fspath(folder))
    if (os.getpid(), folder) in _cleaned:
        return []
    _cleaned.add((os.getpid(), folder))
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        m = _TEMPORARY.match(entry.name)
        if m is None or int(m["pid"]) == os.getpid() or _alive(int(m["pid"])):
            continue
        with contextlib.suppress(OSError):
            if entry.is_file(follow_symlinks=False):
                os.unlink(entry.path)
                removed.append(entry.name)
    return removed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True  # another user's process, or no way to tell: keep its files
    return True


_KINDS = ((stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO"),
          (stat.S_ISSOCK, "a socket"))  # fmt: skip


def _target(path) -> str:
    """The file a write to ``path`` replaces: a symlink's target, never a folder or a special file."""
    text = os.fspath(path)
    if text.endswith(("/", os.sep)) or (os.altsep and text.endswith(os.altsep)):
        raise OutputError(f"{text}: ends in '/', a directory; expected a file name")
    target = os.path.realpath(text)
    try:
        info = os.stat(target)
    except FileNotFoundError:
        return target
    except OSError as exc:
        raise OutputError(f"{text}: {exc.strerror or exc}") from None
    if stat.S_ISDIR(info.st_mode):
        raise OutputError(f"{text}: is a directory; expected a file name")
    if not stat.S_ISREG(info.st_mode):
        kind = next((name for test, name in _KINDS if test(info.st_mode)), "not a regular file")
        raise OutputError(f"{text}: is {kind}; expected a regular file to write (it is never replaced)")
    return target


def _check_writable(path, folder: str) -> None:
    """A file can be made in ``folder`` (an unnamed one, made and dropped; elsewhere ``os.access``)."""
    flag = getattr(os, "O_TMPFILE", 0)
    try:
        if flag:
            os.close(os.open(folder, flag | os.O_WRONLY, 0o600))
        elif not os.access(folder, os.W_OK):
            raise PermissionError(13, "Permission denied")
    except OSError as exc:
        if exc.errno in (getattr(os, "EOPNOTSUPP", -1), getattr(os, "EISDIR", -1), getattr(os, "EINVAL", -1)):
            if os.access(folder, os.W_OK):
                return
        raise OutputError(
            f"{os.fspath(path)}: cannot write in the folder {folder} ({exc.strerror or exc}); "
            "expected a writable folder"
        ) from None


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


def _temporary_name(folder: str, target: str, suffix: str) -> str:
    name = f".{os.path.basename(target)}{TMP_MARK}{os.getpid()}-{secrets.token_hex(4)}{suffix}"
    return os.path.join(folder, name)


def _create_named(folder: str, target: str, names: list, suffix: str = TMP_SUFFIX) -> int:
    """A new, empty, hidden temporary file beside ``target`` (its fd); its path is appended to ``names``
    before the file exists, so that whoever removes ``names`` on the way out never misses it."""
    for _attempt in range(100):
        names.append(_temporary_name(folder, target, suffix))
        try:
            return os.open(
                names[-1], os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o600
            )
        except FileExistsError:
            names.pop()  # another's file: not ours to remove
    raise FileExistsError(17, "no free temporary file name", folder)


def _remove(names: list) -> None:
    while names:
        with contextlib.suppress(OSError):
            os.unlink(names.pop())


def _commit(tmp: str, target: str) -> None:
    """The one rename of the project: the complete ``tmp`` takes ``target``'s place."""
    os.replace(tmp, target)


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
    clean_stale(folder)
    fd, names = None, []  # names: the temporary file's, once it has one (removed on the way out)
    try:
        fd = _open_unnamed(folder)
        if fd is None:  # no O_TMPFILE here: a named temporary file
            fd = _create_named(folder, target, names)
        kwargs = {} if mode == "wb" else {"encoding": encoding, "newline": newline}
        with os.fdopen(fd, mode, closefd=False, **kwargs) as f:
            yield f
            f.flush()
            os.fchmod(fd, _mode_of(target))
            os.fsync(fd)
        if not names:  # give the unnamed file a name beside the target, then rename it over
            _name_unnamed(fd, folder, target, names)
        _target(path)  # still a file we may replace (or none)
        _commit(names[-1], target)
        names.clear()
        _fsync_folder(folder)
    finally:
        if fd is not None:
            os.close(fd)
        _remove(names)


@contextlib.contextmanager
def atomic_path(path, *, suffix: str = TMP_SUFFIX):
    """A temporary file name beside ``path``'s target, for a writer that needs a name (Blender's video
    output, a library that writes by path); replaces the target only when the block ends cleanly.

    The file exists (empty) when the block starts; the writer may write it
    or replace it.  ``suffix`` ends the name (e.g. ``".mp4"`` for a writer
    that picks its format by extension).  On any exception it is removed.
    """
    target = _target(path)
    folder = os.path.dirname(target) or "."
    clean_stale(folder)
    names: list = []
    try:
        os.close(_create_named(folder, target, names, suffix))
        yield names[-1]
        info = os.lstat(names[-1])
        if not stat.S_ISREG(info.st_mode):
            raise OutputError(f"{names[-1]}: the writer left no regular file")
        fd = os.open(names[-1], os.O_RDONLY)
        try:
            os.fchmod(fd, _mode_of(target))
            os.fsync(fd)
        finally:
            os.close(fd)
        _target(path)
        _commit(names[-1], target)
        names.clear()
        _fsync_folder(folder)
    finally:
        _remove(names)


def _linkat():
    """libc's ``linkat`` (ctypes), or None; ``os.link`` cannot follow ``/proc/self/fd`` links."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.linkat
    except (ImportError, OSError, AttributeError):
        return None


def _name_unnamed(fd: int, folder: str, target: str, names: list) -> None:
    """A hidden temporary name in ``folder`` for the ``O_TMPFILE`` file ``fd``, appended to ``names``
    (a copy if it cannot be linked)."""
    linkat = _linkat()
    if linkat is not None:
        import ctypes

        for _attempt in range(100):
            names.append(_temporary_name(folder, target, TMP_SUFFIX))
            if linkat(-100, f"/proc/self/fd/{fd}".encode(), -100, os.fsencode(names[-1]), 0x400) == 0:
                return  # AT_FDCWD = -100, AT_SYMLINK_FOLLOW = 0x400
            names.pop()
            if ctypes.get_errno() != 17:  # EEXIST: try the next name; anything else: copy
                break
    out = _create_named(folder, target, names)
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
    finally:
        os.close(out)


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


def write_text(path, text: str, *, encoding: str = "utf-8", newline: str | None = None) -> None:
    """Replace ``path`` with ``text`` safely (:func:`atomic_write`)."""
    with atomic_write(path, "w", encoding=encoding, newline=newline) as f:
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
    """Delete the :func:`partial_folder` s in ``folder`` whose process has ended."""
    import shutil

    try:
        names = os.listdir(folder)
    except OSError:
        return
    for name in names:
        if not name.startswith(PARTIAL_PREFIX):
            continue
        pid = name[len(PARTIAL_PREFIX) :].split(".")[0]
        if not pid.isdigit() or not _alive(int(pid)):
            shutil.rmtree(os.path.join(folder, name), ignore_errors=True)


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
    _commit(os.fspath(finished), target)
    _fsync_folder(os.path.dirname(target) or ".")
