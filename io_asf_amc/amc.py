"""AMC reader and writer: Acclaim motion files against a :class:`Skeleton`.

Reading keeps every value exactly as written (float64, correctly rounded,
angles not wrapped).  A regular file (every frame lists the same bones in the
same order, the CMU case) is parsed with numpy in chunks of whole frames: a
tokenisation of the bytes and a vectorised decimal parser, no Python call per
number.  Written numbers are formatted the same way (:mod:`.decimal_text`).
Anything else goes through a line-by-line reader that accepts what the
grammar allows (bones in any order, frames that omit a bone, comments) and
raises :class:`AcclaimFormatError` with file, line, text and expectation for
what it does not.  A frame that omits a bone holds the bone's previous values
(zeros before its first appearance); this is reported once per file with
:func:`warnings.warn` (:class:`AcclaimFormatWarning`, naming file and line),
as are unknown header keywords.

``:FORCE-ALL-JOINTS-BE-3DOF`` (mocapPlayer) means every bone lists its ASF
dofs, then the missing ones of rx, ry, rz in that order; the root keeps its
``order``.  :class:`Motion` ``dofs`` names the columns either way.
"""

from __future__ import annotations

import bisect
import io
import os
import re

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from .asf import _CONTROL_BYTES, _CONTROL_SET, _NUMBER, MAX_LINE_BYTES, check_bytes, decode
from .decimal_text import format_g_cells
from .errors import AcclaimFormatError, warn_format
from .motion import DEFAULT_FRAME_RATE, Motion
from .skeleton import ROTATION_DOFS, Skeleton

MAX_AMC_BYTES = 1 << 30  # an hour at 120 fps is ~350 MB; bigger is not a motion we can hold
_CHUNK = 1 << 20
_MAX_FRAME_DIGITS = 9
_NUMBER_BYTES = re.compile(_NUMBER.pattern.encode())


# -- reading ---------------------------------------------------------------------------


def read_amc(path, skeleton: Skeleton, *, frame_rate: float = DEFAULT_FRAME_RATE) -> Motion:
    """Read an AMC file (see :func:`parse_amc`), in bounded memory.

    A file over ``MAX_AMC_BYTES`` is rejected unread; otherwise it is read in
    chunks and rejected as soon as a chunk holds a control byte or a line
    grows past ``MAX_LINE_BYTES`` (a 1 GB file of one line costs one chunk).
    """
    path = os.fspath(path)
    return _parse(_read_bounded(path), skeleton, path, frame_rate, checked=True)


def _read_bounded(path: str) -> bytes:
    try:
        size = os.path.getsize(path)
        if size > MAX_AMC_BYTES:
            raise AcclaimFormatError(
                f"file is {size} bytes, too big for an AMC motion",
                path=path,
                expected=f"at most {MAX_AMC_BYTES} bytes",
            )
        parts, lines, run = [], 0, 0  # run: bytes since the last newline
        with open(path, "rb") as f:
            while chunk := f.read(_CHUNK):
                if len(chunk.translate(None, _CONTROL_SET)) != len(chunk):
                    m = _CONTROL_BYTES.search(chunk)
                    raise AcclaimFormatError(
                        f"binary data (byte 0x{chunk[m.start()]:02x}), not a text file",
                        path=path,
                        line=lines + chunk.count(b"\n", 0, m.start()) + 1,
                        expected="AMC text",
                    )
                last = chunk.rfind(b"\n")
                if last < 0:
                    run += len(chunk)
                else:
                    if run + chunk.find(b"\n") > MAX_LINE_BYTES:
                        raise _long_line(path, lines + 1)
                    run = len(chunk) - last - 1
                if run > MAX_LINE_BYTES:
                    raise _long_line(path, lines + chunk.count(b"\n") + 1)
                lines += chunk.count(b"\n")
                parts.append(chunk)
    except OSError as e:
        raise AcclaimFormatError(f"cannot read file: {e.strerror or e}", path=path) from e
    return b"".join(parts)


def _long_line(path: str | None, line: int) -> AcclaimFormatError:
    return AcclaimFormatError(
        f"line longer than {MAX_LINE_BYTES} bytes: not an AMC file",
        path=path,
        line=line,
        expected=f"lines shorter than {MAX_LINE_BYTES} bytes",
    )


def parse_amc(
    data: bytes | str,
    skeleton: Skeleton,
    path: str | None = None,
    *,
    frame_rate: float = DEFAULT_FRAME_RATE,
) -> Motion:
    """Parse the bytes (or text) of an AMC file; ``path`` only names the file in messages."""
    if isinstance(data, str):
        data = data.encode("utf-8", "surrogatepass")
    return _parse(data, skeleton, path, frame_rate, checked=False)


def _parse(data: bytes, skeleton: Skeleton, path: str | None, frame_rate: float, *, checked: bool) -> Motion:
    """:func:`parse_amc`; ``checked``: the bytes hold no control byte (:func:`_read_bounded` looked)."""
    data = data.removeprefix(b"\xef\xbb\xbf")
    if checked and not data.strip():
        raise AcclaimFormatError("empty file", path=path, line=1, expected="AMC text")
    if not checked:
        check_bytes(data, path, kind="AMC")
    if b"\r" in data:
        data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    newlines = np.flatnonzero(np.frombuffer(data, np.uint8) == 10)
    gaps = np.diff(newlines, prepend=-1, append=len(data)) - 1
    if gaps.max() > MAX_LINE_BYTES:
        raise _long_line(path, int(np.argmax(gaps > MAX_LINE_BYTES)) + 1)
    reader = _AmcReader(data, skeleton, path)
    header, flags, start, first_line = reader.header()
    columns = _columns(skeleton, flags["force_3dof"])
    body = data[start:]
    body_newlines = newlines[np.searchsorted(newlines, start) :] - start
    result = _parse_regular(body, body_newlines, columns) or reader.parse_irregular(body, first_line, columns)
    frames, channels = result
    order = {name: k for k, name in enumerate(["root", *skeleton.bones])}
    names = sorted(channels, key=order.__getitem__)
    return Motion(
        frame_numbers=frames,
        channels={n: channels[n] for n in names},
        dofs={n: columns[n] for n in names},
        angle_unit=flags["angle_unit"] or skeleton.angle_unit,
        fully_specified=flags["fully_specified"],
        force_3dof=flags["force_3dof"],
        frame_rate=float(frame_rate),
        header=header,
        source=path,
    )


def _columns(skeleton: Skeleton, force_3dof: bool) -> dict[str, tuple[str, ...]]:
    """Names of the values on each bone's line: its dofs (the root's order), 3-DOF padded on request."""
    out = {"root": tuple(skeleton.root.order)}
    for name, bone in skeleton.bones.items():
        dofs = tuple(bone.dofs)
        if force_3dof:
            dofs += tuple(r for r in ROTATION_DOFS if r not in dofs)
        out[name] = dofs
    return out


class _AmcReader:
    """The header and the line-by-line path, with located errors."""

    def __init__(self, data: bytes, skeleton: Skeleton, path: str | None):
        self.data, self.skeleton, self.path = data, skeleton, path

    def error(self, message: str, line: int | None, text: bytes | None, expected: str | None):
        shown = None if text is None else decode(text.strip())
        return AcclaimFormatError(message, path=self.path, line=line, text=shown, expected=expected)

    def header(self) -> tuple[list[str], dict, int, int]:
        """Comment lines, keyword flags, and the offset and line number where frames start."""
        data = self.data
        header: list[str] = []
        flags = {"fully_specified": False, "force_3dof": False, "angle_unit": None}
        pos, line = 0, 1
        while pos < len(data):
            nl = data.find(b"\n", pos)
            end = len(data) if nl < 0 else nl
            stripped = data[pos:end].strip()
            if stripped.startswith(b"#"):
                header.append(decode(stripped))
            elif stripped.startswith(b":"):
                keyword = decode(stripped.split()[0]).upper()
                if keyword == ":FULLY-SPECIFIED":
                    flags["fully_specified"] = True
                elif keyword == ":FORCE-ALL-JOINTS-BE-3DOF":
                    flags["force_3dof"] = True
                elif keyword in (":DEGREES", ":RADIANS"):
                    unit = keyword[1:4].lower()
                    if flags["angle_unit"] not in (None, unit):
                        raise self.error("both :DEGREES and :RADIANS", line, stripped, "one angle unit")
                    flags["angle_unit"] = unit
                else:
                    warn_format(f"unknown keyword {keyword!r} skipped", path=self.path, line=line)
            elif stripped:
                return header, flags, pos, line
            pos, line = end + 1, line + 1
        raise self.error("no frames", max(line - 1, 1), None, "a frame number line after the header")

    def parse_irregular(self, body: bytes, first_line: int, columns: dict[str, tuple[str, ...]]):
        """Line by line: any bone order, omitted bones held, every error located."""
        frames: list[int] = []
        frame_lines: list[int] = []
        records: list[tuple[int, str, int, int]] = []  # frame index, bone, line, first value index
        tokens: list[bytes] = []
        seen: set[str] = set()
        for lineno, raw in enumerate(body.split(b"\n"), start=first_line):
            parts = raw.split()
            if not parts or parts[0].startswith(b"#"):
                continue
            head = parts[0]
            if head.isdigit():
                if len(parts) > 1:
                    raise self.error("text after the frame number", lineno, raw, "the frame number alone")
                if len(head) > _MAX_FRAME_DIGITS:
                    raise self.error("frame number too large", lineno, raw, "a frame number below 1e9")
                number = int(head)
                if frames and number != frames[-1] + 1:
                    raise self.error(
                        f"non-sequential frame number {number} after {frames[-1]}",
                        lineno,
                        raw,
                        f"frame {frames[-1] + 1}",
                    )
                frames.append(number)
                frame_lines.append(lineno)
                seen = set()
                continue
            if head.startswith(b":"):
                raise self.error("keyword among the frames", lineno, raw, "keywords before the first frame")
            if _NUMBER_BYTES.fullmatch(head):
                raise self.error(
                    "frame number is not a whole number, or a bone line lacks its name",
                    lineno,
                    raw,
                    "a whole frame number alone on its line, or '<bone> <values>'",
                )
            name = decode(head)
            if not frames:
                raise self.error("bone line before any frame number", lineno, raw, "a frame number line")
            if name not in columns:
                raise self.error(
                    f"bone {name!r} not defined in the skeleton",
                    lineno,
                    raw,
                    f"a bone of {self.skeleton.source or 'the ASF'}",
                )
            if name in seen:
                raise self.error(
                    f"bone {name!r} twice in frame {frames[-1]} (is a frame number missing?)",
                    lineno,
                    raw,
                    "each bone once per frame",
                )
            expected = columns[name]
            if len(parts) - 1 != len(expected):
                raise self.error(
                    f"wrong number of values for {name}: {len(parts) - 1}",
                    lineno,
                    raw,
                    f"{len(expected)} values ({' '.join(expected) or 'none'})",
                )
            seen.add(name)
            records.append((len(frames) - 1, name, lineno, len(tokens)))
            tokens.extend(parts[1:])
        if not frames:
            raise self.error("no frames", first_line, None, "a frame number line")

        values, bad = _parse_tokens(b" ".join(tokens))
        if bad >= 0:
            k = bisect.bisect_right([r[3] for r in records], bad) - 1
            _, name, lineno, _ = records[k]
            raise self.error(
                f"non-numeric value {decode(tokens[bad])!r} for {name}",
                lineno,
                tokens[bad],
                "a finite number",
            )
        return np.asarray(frames, dtype=np.int64), self.assemble(
            frames, frame_lines, records, values, columns
        )

    def assemble(self, frame_numbers, frame_lines, records, values, columns) -> dict[str, np.ndarray]:
        """Per-bone (F, n) arrays; a frame without the bone holds the previous frame's values."""
        n_frames = len(frame_numbers)
        by_bone: dict[str, list[tuple[int, int]]] = {}
        for frame, name, _, start in records:
            by_bone.setdefault(name, []).append((frame, start))
        channels = {}
        omitted: list[tuple[int, str]] = []
        for name, rows in by_bone.items():
            n = len(columns[name])
            frames = np.array([r[0] for r in rows])
            starts = np.array([r[1] for r in rows])
            have = np.full(n_frames, -1)
            have[frames] = np.arange(len(rows))
            if len(rows) < n_frames:
                omitted.append((int(np.argmax(have < 0)), name))
                have = np.maximum.accumulate(have)
            block = np.zeros((len(rows) + 1, n))  # last row: zeros, before the first appearance
            block[:-1] = values[starts[:, None] + np.arange(n)]
            channels[name] = block[have]
        if omitted:
            frame, name = min(omitted)
            others = len(omitted) - 1
            warn_format(
                f"bone {name!r} omitted from frame {frame_numbers[frame]}"
                + (f" (and {others} more bone{'s' * (others > 1)} omitted somewhere)" if others else "")
                + "; the previous frame's values are held",
                path=self.path,
                line=frame_lines[frame],
            )
        return channels


def _parse_regular(body: bytes, newlines: np.ndarray, columns: dict[str, tuple[str, ...]]):
    """Every frame the same lines in the same order: all numbers at once, or None to fall back.

    In chunks of whole frames of ~``_CHUNK_BYTES``, whose arrays stay in cache
    and reuse their memory; every chunk must have the first one's layout.
    """
    cuts = _frame_cuts(body, newlines)
    layout, frames, blocks = None, [], []
    for a, b in zip(cuts, cuts[1:], strict=False):
        lines = newlines[np.searchsorted(newlines, a) : np.searchsorted(newlines, b)] - a
        part = _parse_frames(body[a:b], lines, columns)
        if part is None or (layout is not None and part[0] != layout):
            return None
        layout = part[0]
        frames.append(part[1])
        blocks.append(part[2])
    frame_numbers = np.concatenate(frames)
    if not np.array_equal(frame_numbers, frame_numbers[0] + np.arange(len(frame_numbers), dtype=np.int64)):
        return None
    values = np.concatenate(blocks)
    channels, col = {}, 0
    for name, n in layout:
        channels[name] = np.ascontiguousarray(values[:, col : col + n])
        col += n
    return frame_numbers, channels


def _frame_cuts(body: bytes, newlines: np.ndarray) -> list[int]:
    """0, the offsets of frame-number lines about every ``_CHUNK_BYTES``, and ``len(body)``."""
    cuts = [0]
    for target in range(_CHUNK_BYTES, len(body) - _CHUNK_BYTES // 4, _CHUNK_BYTES):
        near = int(np.searchsorted(newlines, max(target, cuts[-1])))
        for k in range(near, min(near + 1000, len(newlines) - 1)):  # a frame is a few dozen lines
            if body[newlines[k] + 1 : newlines[k + 1]].strip().isdigit():
                cuts.append(int(newlines[k]) + 1)
                break
    return [*cuts, len(body)]


def _parse_frames(body: bytes, newlines: np.ndarray, columns: dict[str, tuple[str, ...]]):
    """Whole frames of one layout: ``((name, n values) per line, frame numbers, values)``, or None."""
    buf = np.frombuffer(body, np.uint8)
    st, en = _token_bounds(buf)
    if len(st) < 2:
        return None
    first = np.zeros(len(st), bool)  # the token heads its line
    first[0] = True
    after_newline = np.searchsorted(st, newlines)
    first[after_newline[after_newline < len(st)]] = True
    starts = np.flatnonzero(first)
    if starts[0] != 0 or len(starts) < 2 or starts[1] != 1 or not body[st[0] : en[0]].isdigit():
        return None
    per_frame = len(st)
    for j in starts[1 : len(columns) + 2].tolist():  # a frame: its number, at most a line per bone
        if body[st[j] : en[j]].isdigit():
            per_frame = j
            break
    if len(st) % per_frame:
        return None
    n_frames = len(st) // per_frame
    layout = first[:per_frame]
    if not (first.reshape(n_frames, per_frame) == layout).all():
        return None

    heads = np.flatnonzero(layout)  # token index of each line head in a frame
    line_ends = np.append(heads[1:], per_frame)
    lines = []
    for j, end in zip(heads[1:].tolist(), line_ends[1:].tolist(), strict=True):
        name = body[st[j] : en[j]].decode("latin-1")
        if name not in columns or name in dict(lines) or end - j - 1 != len(columns[name]):
            return None
        lines.append((name, end - j - 1))

    pad = np.concatenate((buf, np.zeros(64, np.uint8)))
    frame_heads = st[::per_frame]
    frame_numbers = _whole_numbers(pad, frame_heads, en[::per_frame] - frame_heads)
    if frame_numbers is None:
        return None

    name_tokens = (np.arange(n_frames)[:, None] * per_frame + heads[1:]).ravel()
    ns, ne = st[name_tokens], en[name_tokens]
    lengths = (ne - ns).reshape(n_frames, -1)
    if not (lengths == lengths[0]).all():
        return None
    width = int(lengths.max(initial=1))
    if width > 60:
        return None
    chars = sliding_window_view(pad, width)[ns].reshape(n_frames, len(lines), width)
    inside = np.arange(width) < lengths[0][:, None]
    if not ((chars == chars[0]) | ~inside).all():
        return None

    is_value = ~first
    values, bad = _numbers(body, pad, st[is_value], en[is_value])
    if bad >= 0:
        return None
    return lines, frame_numbers, values.reshape(n_frames, -1)


def _token_bounds(buf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end offsets of the whitespace-separated tokens of ``buf``."""
    if not len(buf):
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    solid = buf > 32
    edges = np.flatnonzero(solid[1:] != solid[:-1]) + 1
    if solid[0]:
        edges = np.concatenate(([0], edges))
    if solid[-1]:
        edges = np.concatenate((edges, [len(buf)]))
    return edges[0::2], edges[1::2]


def _whole_numbers(pad: np.ndarray, st: np.ndarray, lengths: np.ndarray) -> np.ndarray | None:
    """Tokens of ASCII digits only (at most 9) as int64, else None."""
    if lengths.max() > _MAX_FRAME_DIGITS:
        return None
    chars = sliding_window_view(pad, _MAX_FRAME_DIGITS)[st].astype(np.int64) - 48
    inside = np.arange(_MAX_FRAME_DIGITS) < lengths[:, None]
    if not ((chars >= 0) & (chars <= 9) | ~inside).all():
        return None
    out = np.zeros(len(st), np.int64)
    for k in range(_MAX_FRAME_DIGITS):
        out = np.where(inside[:, k], out * 10 + chars[:, k], out)
    return out


def _parse_tokens(blob: bytes) -> tuple[np.ndarray, int]:
    """The numbers of a space-separated blob, and the index of the first bad token (or -1)."""
    buf = np.frombuffer(blob, np.uint8)
    st, en = _token_bounds(buf)
    return _numbers(blob, np.concatenate((buf, np.zeros(64, np.uint8))), st, en)


# -- the vectorised decimal parser -----------------------------------------------------
# Each token is read as 64-bit words (little-endian: the token's first byte is the word's
# lowest byte) and parsed with SWAR arithmetic, all tokens at once: find the sign, the '.' and
# the 'e' by byte comparison, check that the integer and fraction parts are ASCII digits (up to
# 8 each), turn each part's 8 digits into an integer with three multiply-add steps.  The
# integer mantissa m (exact below 2**53) and a decimal exponent e give m * 10**e or
# m / 10**-e: for |e| <= 22 the power of ten is exact, so this is the correctly rounded
# value, bit for bit what float() gives.  Other tokens (longer than 16 bytes, more than 8
# digits on a side, 4-digit exponents, anything invalid) go through float() one by one.

_U64 = np.uint64
_ONES = _U64(0x0101010101010101)
_LOW7 = _U64(0x7F7F7F7F7F7F7F7F)
_HIGH_NIBBLES = _U64(0xF0F0F0F0F0F0F0F0)
_ASCII_ZEROS = _U64(0x3030303030303030)
_BYTE_MASK = np.array([(1 << (8 * k)) - 1 for k in range(9)], np.uint64)  # the k lowest bytes
_SHIFT_UP = np.array([1 << (8 * k) for k in range(8)] + [0], np.uint64)  # * 256**k: k bytes up
_BYTE_INDEX = _U64(0x0001020304050607)  # (256**k * this) >> 56 == k
_POW10 = 10.0 ** np.arange(23)
_POW10_INT = 10 ** np.arange(9, dtype=np.uint64)
_MAX_TOKEN = 16
_BLOCK = 1 << 14  # tokens per pass of the parser: its ~20 temporaries of 128 KiB stay in cache
_WRITE_BLOCK = 1 << 16  # values per pass of the %g writer
_CHUNK_BYTES = 1 << 18  # text per pass of the regular reader: whole frames, ~30k tokens


def _bytes_equal(words: np.ndarray, byte: int) -> np.ndarray:
    """0x80 in each byte of ``words`` equal to ``byte``, 0 elsewhere (exact: no carry between bytes)."""
    x = words ^ (_ONES * _U64(byte))
    return ~(((x & _LOW7) + _LOW7) | x | _LOW7)


def _first_byte(flags0: np.ndarray, flags1: np.ndarray, default: np.ndarray) -> np.ndarray:
    """Index of the first flagged byte of the 16-byte windows (``flags0`` bytes 0-7, ``flags1`` 8-15)."""

    def lowest(flags):  # the lowest flag alone is 0x80 * 256**k; its k
        alone = flags & (~flags + _U64(1))
        return (((alone >> _U64(7)) * _BYTE_INDEX) >> _U64(56)).astype(np.int64)

    return np.where(flags0 != 0, lowest(flags0), np.where(flags1 != 0, lowest(flags1) + 8, default))


def _all_digits(words: np.ndarray) -> np.ndarray:
    """Whether every byte of ``words`` is an ASCII digit."""
    low = words & ~_HIGH_NIBBLES
    return ((words & _HIGH_NIBBLES) == _ASCII_ZEROS) & (((low + _ONES * _U64(6)) & _HIGH_NIBBLES) == 0)


def _eight_digits(words: np.ndarray) -> np.ndarray:
    """The integer written by 8 ASCII digits (first digit in the lowest byte)."""
    x = words - _ASCII_ZEROS
    x = ((x * _U64(10)) + (x >> _U64(8))) & _U64(0x00FF00FF00FF00FF)
    x = ((x * _U64(100)) + (x >> _U64(16))) & _U64(0x0000FFFF0000FFFF)
    return ((x * _U64(10000)) + (x >> _U64(32))) & _U64(0xFFFFFFFF)


def _numbers(text: bytes, pad: np.ndarray, st: np.ndarray, en: np.ndarray) -> tuple[np.ndarray, int]:
    """Values of the tokens ``text[st:en]`` (``pad``: the bytes plus >= 32 zeros), first bad index or -1.

    In blocks of ``_BLOCK`` tokens, so that the temporaries stay in cache and their memory is
    reused from block to block (whole-clip temporaries would be fresh pages every time).
    """
    n = len(st)
    values = np.empty(n)
    words = np.ndarray((len(pad) - 7,), np.uint64, pad, 0, (1,))  # words[i]: bytes i .. i+7
    for lo in range(0, n, _BLOCK):
        bad = _number_block(
            text, pad, words, st[lo : lo + _BLOCK], en[lo : lo + _BLOCK], values[lo : lo + _BLOCK]
        )
        if bad >= 0:
            return values, lo + bad
    return values, -1


def _number_block(text, pad, words, st, en, out) -> int:
    """:func:`_numbers` on one block, written to ``out``; the first bad index or -1."""
    length = en - st
    w0 = words[st] & _BYTE_MASK[np.minimum(length, 8)]
    w1 = words[st + 8] & _BYTE_MASK[np.clip(length - 8, 0, 8)]
    first = w0 & _U64(0xFF)
    negative = first == ord("-")
    signed = (negative | (first == ord("+"))).astype(np.intp)
    exp_at = _first_byte(
        _bytes_equal(w0 | _ONES * _U64(0x20), ord("e")),
        _bytes_equal(w1 | _ONES * _U64(0x20), ord("e")),
        length,
    )
    dot_at = _first_byte(_bytes_equal(w0, ord(".")), _bytes_equal(w1, ord(".")), exp_at)
    dot_at = np.minimum(dot_at, exp_at)  # a '.' after the 'e' fails the exponent's digits
    n_int = dot_at - signed
    n_frac = np.maximum(exp_at - dot_at - 1, 0)
    fast = (length <= _MAX_TOKEN) & (n_int <= 8) & (n_frac <= 8) & (n_int + n_frac >= 1)
    n_int = np.clip(n_int, 0, 8)
    n_frac = np.minimum(n_frac, 8)
    whole = (words[st + signed] & _BYTE_MASK[n_int]) * _SHIFT_UP[8 - n_int] | (
        _ASCII_ZEROS & _BYTE_MASK[8 - n_int]
    )
    part = (words[st + dot_at + 1] & _BYTE_MASK[n_frac]) * _SHIFT_UP[8 - n_frac] | (
        _ASCII_ZEROS & _BYTE_MASK[8 - n_frac]
    )
    fast &= _all_digits(whole) & _all_digits(part)
    digits = _eight_digits(whole) * _POW10_INT[n_frac] + _eight_digits(part)
    fast &= digits <= _U64(2**53)  # exact as a double
    mantissa = digits.astype(np.float64)
    e10 = -n_frac
    with_e = np.flatnonzero(exp_at < length)
    if len(with_e):
        at = st[with_e] + exp_at[with_e] + 1  # the exponent: [+-]?d{1,3}
        rest = length[with_e] - exp_at[with_e] - 1
        sign = pad[at]
        e_signed = (sign == ord("-")) | (sign == ord("+"))
        n_digits = rest - e_signed
        ok = (n_digits >= 1) & (n_digits <= 3)
        exponent = np.zeros(len(with_e), np.intp)
        for k in range(3):
            digit = pad[at + e_signed + k].astype(np.intp) - 48
            inside = k < n_digits
            ok &= ~inside | ((digit >= 0) & (digit <= 9))
            exponent = np.where(inside, exponent * 10 + digit, exponent)
        e10[with_e] += np.where(sign == ord("-"), -exponent, exponent)
        fast[with_e] &= ok
    fast &= np.abs(e10) <= 22
    e = np.clip(e10, -22, 22)
    np.copyto(
        out, np.where(e >= 0, mantissa * _POW10[np.maximum(e, 0)], mantissa / _POW10[np.maximum(-e, 0)])
    )
    np.negative(out, out=out, where=negative)
    for k in np.flatnonzero(~fast).tolist():
        token = text[st[k] : en[k]]
        value = float(token) if _NUMBER_BYTES.fullmatch(token) else float("nan")
        if not np.isfinite(value):
            return k
        out[k] = value
    return -1


# -- writing ---------------------------------------------------------------------------


def format_amc(
    motion: Motion, skeleton: Skeleton, *, force_3dof: bool = False, precision: int | None = None
) -> str:
    """The AMC text of ``motion``: header comments, keywords, one block per frame.

    Each bone of ``motion`` is written with its ASF dofs (with
    ``force_3dof``: then the missing rx, ry, rz, as mocapPlayer does), values
    taken by dof name (absent ones are 0).  ``precision=None`` writes text
    that reads back bit for bit: the shortest (``repr``) text for whole
    numbers and values of up to 6 significant digits (every value of a CMU
    file), ``%.17g`` for the others (computed values: ~1.4x faster than
    ``repr``'s shortest search, at most a digit longer); an int writes that
    many significant digits (``%.6g`` like mocapPlayer), exactly the text of
    ``%g``, formatted for all values at once (:mod:`.decimal_text`).
    """
    return amc_bytes(motion, skeleton, force_3dof=force_3dof, precision=precision).decode("utf-8")


def amc_bytes(
    motion: Motion, skeleton: Skeleton, *, force_3dof: bool = False, precision: int | None = None
) -> bytes:
    """:func:`format_amc` as UTF-8 bytes (what :func:`write_amc` writes)."""
    columns = _columns(skeleton, force_3dof)
    blocks, heads = [], []
    for name in motion.channels:
        if name not in columns:
            raise ValueError(f"bone {name!r} of the motion is not in the skeleton")
        dofs = columns[name]
        if not dofs:
            continue
        blocks.append(np.column_stack([motion.channel(name, d) for d in dofs]))
        heads.append((name, len(dofs)))
    lines = [h if h.startswith("#") else "# " + h for h in motion.header]
    if motion.fully_specified:
        lines.append(":FULLY-SPECIFIED")
    if force_3dof:
        lines.append(":FORCE-ALL-JOINTS-BE-3DOF")
    lines.append(":RADIANS" if motion.angle_unit == "rad" else ":DEGREES")
    header = "\n".join(lines).encode("utf-8")
    frames = np.asarray(motion.frame_numbers, dtype=np.int64)
    values = np.column_stack(blocks) if blocks else np.zeros((len(frames), 0))
    if precision is not None and 1 <= precision <= 15:
        return header + _frame_blocks(frames, values, heads, int(precision)) + b"\n"
    return header + b"\n" + _frame_blocks_exact(frames, values, heads, precision).encode("utf-8")


def _frame_blocks(
    frames: np.ndarray, values: np.ndarray, heads: list[tuple[str, int]], precision: int
) -> bytes:
    """Every frame block, each line led by its newline, with ``%.{precision}g`` numbers.

    Laid out as a (frames, cells, width) byte array, one NUL-padded cell per
    frame number, bone name (then a space) and value (its text from
    :func:`decimal_text.format_g_cells`, at most ``precision + 7`` bytes, then
    a space, but for the line's last value); the text is that array with its
    NULs removed.  In blocks of frames of ~64k values, so that the arrays
    reuse their memory instead of asking the system for fresh pages.
    """
    n_frames, n_values = values.shape
    text = precision + 7  # the longest %g text, -d.ddde-308: the cell's bytes that can be set
    labels = [b"\n" + name.encode("utf-8") + b" " for name, _ in heads]
    frame_labels = np.array([b"\n%d" % f for f in frames.tolist()])
    width = max(text + 1, frame_labels.dtype.itemsize, *map(len, labels))

    def cells(texts):  # NUL-padded cells, one per text
        return np.asarray(texts, dtype=f"S{width}").view(np.uint8).reshape(len(texts), 1, width)

    separators = np.full(n_values, ord(" "), np.uint8)
    separators[np.cumsum([n for _, n in heads]) - 1] = 0  # a line's last value: the next cell's newline
    step = max(1, _WRITE_BLOCK // max(n_values, 1))
    label_cells = [np.broadcast_to(label, (step, 1, width)) for label in cells(labels)]
    table = np.zeros((step, 1 + len(heads) + n_values, width), np.uint8)
    out = []
    for f0 in range(0, n_frames, step):
        block = values[f0 : f0 + step]
        rows = len(block)
        numbers = format_g_cells(block.ravel(), precision).reshape(rows, n_values, -1)
        numbers[:, :, text] = separators
        if width > numbers.shape[2]:  # a long bone name
            numbers = np.pad(numbers, ((0, 0), (0, 0), (0, width - numbers.shape[2])))
        parts, col = [cells(frame_labels[f0 : f0 + step])], 0
        for label, (_, n) in zip(label_cells, heads, strict=True):
            parts += [label[:rows], numbers[:, col : col + n, :width]]
            col += n
        t = np.concatenate(parts, axis=1, out=table[:rows])
        out.append(t[t != 0].tobytes())
    return b"".join(out)


def _frame_blocks_exact(frames, values, heads, precision) -> str:
    """The frame blocks as text with Python's formatting: exact (``precision=None``) or ``%.{precision}g``."""
    table = np.column_stack((frames.astype(np.float64), values))

    def template(codes) -> str:  # one frame: the frame number, then a line per bone
        parts, it = ["%d\n"], iter(codes)
        for name, n in heads:
            parts.append(name + "".join(" " + next(it) for _ in range(n)) + "\n")
        return "".join(parts)

    if precision is not None:
        frame = template([f"%.{int(precision)}g"] * values.shape[1])
        return (frame * len(table)) % tuple(table.ravel().tolist())
    whole = (np.abs(values) < 1e16) & (values == np.rint(values))  # "%.1f": 1.0, 0.0, -0.0 as repr
    short = fits_digits(values, 6) & ~whole  # "%.6g": the repr text of these too
    codes = np.where(whole, "%.1f", np.where(short, "%.6g", "%.17g"))
    packed = np.packbits(np.concatenate((whole, short), axis=1), axis=1)
    blocks: dict[bytes, str] = {}  # one template per pattern of value kinds (few: keys, dropped)
    for row, key in enumerate(map(bytes, packed)):
        if key not in blocks:
            blocks[key] = template(codes[row].tolist())
    return "".join([blocks[k] for k in map(bytes, packed)]) % tuple(table.ravel().tolist())


def fits_digits(values, digits: int = 6) -> np.ndarray:
    """Which values ``%.{digits}g`` writes as text that reads back exactly (bool, same shape); digits <= 15.

    True when the value is the correctly rounded double of a decimal with at
    most ``digits`` significant digits (then that decimal is its ``%g`` text):
    ``rint(x / 10^k) / 10^-k`` with an exact power of ten rounds like ``float()``.
    """
    x = np.asarray(values, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ax = np.abs(x)
        e = np.floor(np.log10(np.where(ax > 0, ax, 1.0))).astype(np.int64) - (digits - 1)  # x ~ m·10^e
        ok = (np.abs(e) <= 22) & np.isfinite(x)
        e = np.where(ok, e, 0)
        p = _POW10[np.abs(e)]
        m = np.rint(np.where(e >= 0, x / p, x * p))
        back = np.where(e >= 0, m * p, m / p)
        return (ax == 0) | (ok & (np.abs(m) < 10.0**digits) & (back == x))


def write_amc(
    path_or_file,
    motion: Motion,
    skeleton: Skeleton,
    *,
    force_3dof: bool = False,
    precision: int | None = None,
) -> None:
    """Write ``motion`` as AMC to a path or an open (text or binary) file; see :func:`format_amc`."""
    data = amc_bytes(motion, skeleton, force_3dof=force_3dof, precision=precision)
    if hasattr(path_or_file, "write"):
        if isinstance(path_or_file, io.TextIOBase):
            path_or_file.write(data.decode("utf-8"))
        else:
            path_or_file.write(data)
        return
    with open(path_or_file, "wb") as f:
        f.write(data)
