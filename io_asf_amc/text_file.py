"""Reading ASF/AMC text safely: regular files only, size caps, binary refused, any line ending.

:func:`open_input` opens without blocking and looks at what it opened before
reading (a FIFO would block forever, a device could stream without end, a
``/proc`` file of size 0 may block), counts the bytes it reads, and
:class:`LineChunks` streams the bytes as chunks of whole lines ending in
``b"\\n"`` (LF, CRLF and CR alike), refusing control bytes and over-long lines
as they come, so that a reader never holds more than one chunk of raw text.
"""

from __future__ import annotations

import io
import os
import stat
from collections.abc import Iterable, Iterator

import numpy as np

from .errors import AcclaimFormatError

MAX_LINE_BYTES = 64 * 1024  # no real ASF/AMC line comes near; longer means not a text file of ours
CHUNK_BYTES = 1 << 20

CONTROL_BYTES = bytes([*range(9), *range(14, 32), 127])  # tab, LF, VT, FF, CR are text
_UTF16_BOMS = (b"\xff\xfe", b"\xfe\xff")


def open_input(path, *, limit: int, kind: str, why: str = ""):
    """``path`` opened for binary reading, once its open descriptor shows a regular file of at most
    ``limit`` bytes; reading past ``limit`` (a file that grows while read) raises too.

    Opened with ``O_NONBLOCK`` (a FIFO would block ``open`` forever) and checked
    with ``fstat`` on what was opened; a file of the kernel's ``/proc`` or
    ``/sys`` (its size says nothing, reading it may block) is refused.  Every
    refusal is an :class:`AcclaimFormatError` naming the file; ``why``
    explains the limit in the message.
    """
    path = os.fspath(path)
    flags = (
        os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0)
    )
    try:
        fd = os.open(path, flags)
    except OSError as e:
        raise AcclaimFormatError(f"cannot read file: {e.strerror or e}", path=path) from e
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise AcclaimFormatError("is a directory", path=path, expected=f"an {kind} file")
        if not stat.S_ISREG(info.st_mode):
            raise AcclaimFormatError(
                "is not a regular file (a FIFO, device or socket)", path=path, expected=f"an {kind} file"
            )
        if info.st_dev in _kernel_file_systems():
            raise AcclaimFormatError(
                "is a file of the kernel (/proc, /sys): not a file on disk",
                path=path,
                expected=f"an {kind} file",
            )
        if info.st_size > limit:
            raise AcclaimFormatError(
                f"file is {info.st_size} bytes, too big for {kind}{why}",
                path=path,
                expected=f"at most {limit} bytes",
            )
        return InputFile(fd, path, limit, kind, why)
    except BaseException:
        os.close(fd)
        raise


_KERNEL_DEVICES: list[set[int]] = []


def _kernel_file_systems() -> set[int]:
    """The devices of ``/proc`` and ``/sys`` (where they are mounted)."""
    if not _KERNEL_DEVICES:
        found = set()
        for root in ("/proc", "/sys"):
            try:
                if os.path.ismount(root):
                    found.add(os.stat(root).st_dev)
            except OSError:
                pass
        _KERNEL_DEVICES.append(found)
    return _KERNEL_DEVICES[0]


class InputFile(io.FileIO):
    """A file opened by :func:`open_input`: raw reads that count the bytes and stop past the limit."""

    def __init__(self, fd: int, path: str, limit: int, kind: str, why: str = ""):
        super().__init__(fd, "rb", closefd=True)
        self.path, self.limit, self.kind, self.why, self.taken = path, limit, kind, why, 0

    def _count(self, n: int) -> None:
        self.taken += n
        if self.taken > self.limit:
            raise AcclaimFormatError(
                f"file grew past {self.limit} bytes while being read: too big for {self.kind}{self.why}",
                path=self.path,
                expected=f"at most {self.limit} bytes",
            )

    def read(self, size: int | None = -1) -> bytes:
        if size is None or size < 0:
            return self.readall()
        data = super().read(min(size, self.limit - self.taken + 1))
        self._count(len(data or b""))
        return data

    def readinto(self, buffer) -> int:
        view = memoryview(buffer).cast("B")
        n = super().readinto(view[: self.limit - self.taken + 1])
        self._count(n or 0)
        return n

    def readall(self) -> bytes:
        parts = []
        while chunk := self.read(CHUNK_BYTES):
            parts.append(chunk)
        return b"".join(parts)


def read_chunks(f, path: str | None, size: int = CHUNK_BYTES) -> Iterator[bytes]:
    """The raw bytes of an open file, ``size`` at a time; read errors as :class:`AcclaimFormatError`."""
    while True:
        try:
            chunk = f.read(size)
        except OSError as e:
            raise AcclaimFormatError(f"cannot read file: {e.strerror or e}", path=path) from e
        if not chunk:
            return
        yield chunk


def memory_chunks(data: bytes, size: int = CHUNK_BYTES) -> Iterator[bytes]:
    """Bytes already in memory, as :func:`read_chunks` gives a file's."""
    for i in range(0, len(data), size):
        yield data[i : i + size]


class LineChunks:
    """Chunks of whole lines of ``raw`` (an iterable of bytes), each line ending in ``b"\\n"``.

    A UTF-8 BOM is dropped; UTF-16 text, control bytes (binary data) and lines
    longer than ``MAX_LINE_BYTES`` raise :class:`AcclaimFormatError` with the
    line.  A last line without its end gets one; ``unterminated`` says so once
    the chunks are all read (a file cut short usually ends that way).
    """

    def __init__(self, raw: Iterable[bytes], path: str | None, *, kind: str):
        self.raw, self.path, self.kind = raw, path, kind
        self.unterminated = False

    def __iter__(self) -> Iterator[bytes]:
        path, kind = self.path, self.kind
        carry = b""  # the start of a line continued in the next raw chunk (a CR there may start a CRLF)
        lines = 0  # lines given so far
        first = True
        for chunk in self.raw:
            if first:
                if chunk.startswith(_UTF16_BOMS):
                    raise AcclaimFormatError(
                        "UTF-16 text", path=path, line=1, expected=f"{kind} text in ASCII or UTF-8"
                    )
                chunk = chunk.removeprefix(b"\xef\xbb\xbf")
                first = False
            if len(chunk.translate(None, CONTROL_BYTES)) != len(chunk):
                at = next(i for i, b in enumerate(chunk) if b in CONTROL_BYTES)
                raise AcclaimFormatError(
                    f"binary data (byte 0x{chunk[at]:02x}), not a text file",
                    path=path,
                    line=lines + _ends(carry + chunk[:at]) + 1,
                    expected=f"{kind} text",
                )
            text = carry + chunk
            end = max(text.rfind(b"\n"), text.rfind(b"\r", 0, len(text) - 1))
            carry = text[end + 1 :]
            if len(carry) > MAX_LINE_BYTES:
                raise _long_line(path, lines + _ends(text[: end + 1]) + 1, kind)
            if end >= 0:
                whole = _to_lf(text[: end + 1])
                _check_line_lengths(whole, path, lines, kind)
                lines += whole.count(b"\n")
                yield whole
        if carry:
            whole = _to_lf(carry)
            if not whole.endswith(b"\n"):
                whole += b"\n"
                self.unterminated = True
            yield whole


def _to_lf(text: bytes) -> bytes:
    if b"\r" in text:
        text = text.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    return text


def _ends(text: bytes) -> int:
    """Line ends in ``text`` (LF, CRLF or CR)."""
    return _to_lf(text).count(b"\n")


def _check_line_lengths(text: bytes, path: str | None, lines: int, kind: str) -> None:
    if len(text) <= MAX_LINE_BYTES:
        return
    # A longer line holds a whole aligned window of half that length without a line end: when every
    # window has one (``find``: a memchr), no line is too long; else every line end is measured.
    half = MAX_LINE_BYTES // 2
    if all(text.find(b"\n", p, p + half) >= 0 for p in range(0, len(text), half)):
        return
    ends = np.flatnonzero(np.frombuffer(text, np.uint8) == 10)
    long = np.flatnonzero(np.diff(ends, prepend=-1) > MAX_LINE_BYTES + 1)
    if len(long):
        raise _long_line(path, lines + int(long[0]) + 1, kind)


def _long_line(path: str | None, line: int, kind: str) -> AcclaimFormatError:
    return AcclaimFormatError(
        f"line longer than {MAX_LINE_BYTES} bytes: not an {kind} file",
        path=path,
        line=line,
        expected=f"lines shorter than {MAX_LINE_BYTES} bytes",
    )


def decode(data: bytes) -> str:
    """UTF-8 or, failing that, Latin-1: every byte is a character."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")
