"""AMC reader and writer: Acclaim motion files against a :class:`Skeleton`.

An AMC file is a header (``#`` comments, ``:`` keywords), then frames: a
line with the frame number, then one line per bone, ``<bone> <values>``,
the values in the bone's ASF ``dof`` order (the root's ``order``).

Reading keeps every value exactly as written (float64, correctly rounded,
angles not wrapped) and streams the file in blocks of whole frames, so that
it holds the values and one block of text, never the whole text.  A block
whose frames all list the same bones in the same order (the CMU case) is
read with numpy, all its numbers at once (:mod:`._numbers`); any other block
goes line by line, which accepts what the grammar allows (bones in any
order, frames that omit a bone, comments) and raises
:class:`AcclaimFormatError` with file, line, text and expectation for what
it does not.  A frame that omits a bone holds the bone's previous values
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

import numpy as np

from . import text_file
from ._numbers import NUMBER, parse_floats
from .errors import AcclaimFormatError, warn_format
from .motion import DEFAULT_FRAME_RATE, Motion
from .skeleton import ROTATION_DOFS, Skeleton
from .text_file import decode

#: The sections of an ASF skeleton: one in an AMC header means the files were given the wrong way round.
ASF_SECTIONS = ("version", "name", "units", "documentation", "root", "bonedata", "hierarchy")

# Reading holds the values (8 bytes per number, less than the text's bytes per number) and a
# block of text: about the file's size.  1 GiB is an hour of CMU capture at 120 fps three times
# over; past it, the interpolation and Blender need many times the file's size.
MAX_AMC_BYTES = 1 << 30
_BLOCK_BYTES = 1 << 20  # text per block: whole frames
_MAX_FRAME_DIGITS = 9


# -- reading ---------------------------------------------------------------------------


def read_amc(path, skeleton: Skeleton, *, frame_rate: float = DEFAULT_FRAME_RATE) -> Motion:
    """Read an AMC file (see :func:`parse_amc`), streamed: memory about the file's size.

    Anything but a regular file (a FIFO, a device, a directory) and files over
    ``MAX_AMC_BYTES`` are refused before reading.
    """
    path = os.fspath(path)
    why = ": reading holds its values in memory, about the file's size"
    with text_file.open_input(path, limit=MAX_AMC_BYTES, kind="AMC", why=why) as f:
        size = os.fstat(f.fileno()).st_size
        return _read(text_file.read_chunks(f, path), size, skeleton, path, frame_rate)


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
    return _read(text_file.memory_chunks(data), len(data), skeleton, path, frame_rate)


def _read(raw, size: int, skeleton: Skeleton, path: str | None, frame_rate: float) -> Motion:
    columns = _columns(skeleton, False)
    lines = text_file.LineChunks(raw, path, kind="AMC")
    chunks = iter(lines)
    header = _Header(path)
    body, line = b"", 1
    for chunk in chunks:
        start, line = header.read(chunk, line)
        if start is not None:
            body = chunk[start:]
            break
    else:
        if header.empty:
            raise AcclaimFormatError("empty file", path=path, line=1, expected="AMC text")
        raise AcclaimFormatError(
            "no frames", path=path, line=max(line - 1, 1), expected="a frame number line after the header"
        )
    columns = _columns(skeleton, header.force_3dof)
    frames = _FrameReader(columns, skeleton, path, line, size)
    frames.feed(body)
    for chunk in chunks:
        frames.feed(chunk)
    numbers, channels = frames.finish(lines.unterminated)
    order = {name: k for k, name in enumerate(["root", *skeleton.bones])}
    names = sorted(channels, key=order.__getitem__)
    return Motion(
        frame_numbers=numbers,
        channels={n: channels[n] for n in names},
        dofs={n: columns[n] for n in names},
        angle_unit=header.angle_unit or skeleton.angle_unit,
        fully_specified=header.fully_specified,
        force_3dof=header.force_3dof,
        frame_rate=float(frame_rate),
        header=header.comments,
        source=path,
    )


def first_frame_bones(path, limit: int = 1 << 16) -> list[str] | None:
    """The bone names of an AMC's first frame (read from its first ``limit`` bytes), or None.

    For messages that name every bone that does not match at once; None for
    anything but a regular file (never opened: a FIFO would block), an
    unreadable file, or no whole first frame with bones in ``limit`` bytes.
    """
    try:
        with text_file.open_input(os.fspath(path), limit=1 << 62, kind="AMC") as f:
            raw = f.read(limit)
        text = decode(raw)
    except (AcclaimFormatError, OSError):
        return None
    whole = len(raw) < limit  # else the first frame may go on past what was read: only a whole one counts
    names: list[str] = []
    in_frame = False
    for line in text.splitlines():
        tokens = line.split("#")[0].split()
        if not tokens or tokens[0].startswith(":"):
            continue
        if len(tokens) == 1 and tokens[0].isdigit():
            if in_frame:
                return names
            in_frame = True
        elif in_frame:
            names.append(tokens[0])
    return names if in_frame and names and whole else None


def _columns(skeleton: Skeleton, force_3dof: bool) -> dict[str, tuple[str, ...]]:
    """Names of the values on each bone's line: its dofs (the root's order), 3-DOF padded on request."""
    out = {"root": tuple(skeleton.root.order)}
    for name, bone in skeleton.bones.items():
        dofs = tuple(bone.dofs)
        if force_3dof:
            dofs += tuple(r for r in ROTATION_DOFS if r not in dofs)
        out[name] = dofs
    return out


def _error(path, message: str, line: int | None, text: bytes | None, expected: str | None):
    shown = None if text is None else decode(text.strip())
    return AcclaimFormatError(message, path=path, line=line, text=shown, expected=expected)


class _Header:
    """Comment lines and keywords before the first frame."""

    def __init__(self, path: str | None):
        self.path = path
        self.comments: list[str] = []
        self.fully_specified = self.force_3dof = False
        self.angle_unit: str | None = None
        self.empty = True  # only blank lines so far

    def read(self, chunk: bytes, line: int) -> tuple[int | None, int]:
        """The offset of the first frame line in ``chunk`` (None: not in it), and its line number."""
        pos = 0
        while pos < len(chunk):
            end = chunk.index(b"\n", pos)
            stripped = chunk[pos:end].strip()
            if stripped:
                self.empty = False
            if stripped.startswith(b"#"):
                self.comments.append(decode(stripped))
            elif stripped.startswith(b":"):
                self.keyword(decode(stripped.split()[0]).upper(), line, stripped)
            elif stripped:
                return pos, line
            pos, line = end + 1, line + 1
        return None, line

    def keyword(self, keyword: str, line: int, text: bytes) -> None:
        if keyword == ":FULLY-SPECIFIED":
            self.fully_specified = True
        elif keyword == ":FORCE-ALL-JOINTS-BE-3DOF":
            self.force_3dof = True
        elif keyword in (":DEGREES", ":RADIANS"):
            unit = keyword[1:4].lower()
            if self.angle_unit not in (None, unit):
                raise _error(self.path, "both :DEGREES and :RADIANS", line, text, "one angle unit")
            self.angle_unit = unit
        elif keyword[1:].lower() in ASF_SECTIONS:
            what = f"an ASF section ({keyword.lower()}): this is a skeleton, not a motion"
            expected = "an AMC motion file (are the ASF and AMC arguments swapped?)"
            raise _error(self.path, what, line, text, expected)
        else:
            warn_format(f"unknown keyword {keyword!r} skipped", path=self.path, line=line)


class _FrameReader:
    """The frames, fed as text of whole lines: each bone's values in a (frames, n) array grown in place.

    Text is cut into blocks that end before a frame number line; a block of
    regular frames is read all at once (:meth:`regular`), any other line by
    line (:meth:`lines`).  Both write the rows they read and mark them present;
    :meth:`finish` fills the rows of omitted bones with the values held.
    """

    def __init__(self, columns, skeleton: Skeleton, path: str | None, first_line: int, size: int):
        self.columns, self.skeleton, self.path = columns, skeleton, path
        self.by_bytes = {}  # a bone name as the file may spell it -> the skeleton's name
        for name in columns:
            for encoding in ("utf-8", "latin-1"):
                try:
                    self.by_bytes[name.encode(encoding)] = name
                except UnicodeEncodeError:
                    pass
        self.size = size  # bytes of the whole file: the first estimate of the number of frames
        self.pending = b""  # text not read yet (the start of a block)
        self.line = first_line  # line number of the first line of ``pending``
        self.n = 0  # frames read
        self.capacity = 0
        self.numbers = np.zeros(0, np.int64)  # frame numbers
        self.frame_lines = np.zeros(0, np.int64)  # line of each frame number
        self.values: dict[str, np.ndarray] = {}  # bone -> (capacity, n) values
        self.present: dict[str, np.ndarray] = {}  # bone -> (capacity,) bool: the row was read
        self.seen: set[str] = set()  # bones of the last frame so far
        self.previous: set[str] = set()  # bones of the frame before it

    # -- blocks -------------------------------------------------------------------

    def feed(self, text: bytes) -> None:
        self.pending += text
        while len(self.pending) >= _BLOCK_BYTES:
            cut = _last_frame_line(self.pending, len(self.columns) + 100)
            if not cut:  # a block without a second frame line (comments, a huge frame): line by line
                cut = len(self.pending)
            self.block(self.pending[:cut])
            self.pending = self.pending[cut:]

    def block(self, text: bytes, *, cut_short: bool = False) -> None:
        """Read a block; ``cut_short``: it ends the file, whose last line has no end (an error there
        is reported as a file cut in the middle of its last frame)."""
        lines = self.regular(text)
        if lines is None:
            lines = text.count(b"\n")
            try:
                self.lines(text)
            except AcclaimFormatError as e:
                if cut_short and e.line == self.line + lines - 1 and self.n:
                    e = AcclaimFormatError(
                        f"file ends in the middle of frame {self.numbers[self.n - 1]} ({e.message})",
                        path=e.path,
                        line=e.line,
                        text=e.text,
                        expected=e.expected,
                    )
                raise e from None
        self.line += lines

    def finish(self, unterminated: bool) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Frame numbers and per-bone arrays; ``unterminated``: the file's last line has no end."""
        if self.pending:
            self.block(self.pending, cut_short=unterminated)
        if not self.n:
            raise _error(self.path, "no frames", self.line - 1, None, "a frame number line")
        missing = [b for b in self.previous if b not in self.seen] if self.n > 1 else []
        if not self.seen or missing:
            raise _error(
                self.path,
                f"file ends in the middle of frame {self.numbers[self.n - 1]}",
                self.line - 1,
                None,
                "the lines of " + (", ".join(sorted(missing)) if missing else "its bones"),
            )
        n = self.n
        channels, omitted = {}, []
        for name in list(self.values):
            block, present = self.values.pop(name), self.present[name][:n]
            if not present.all():
                have = np.where(present, np.arange(n), -1)
                omitted.append((int(np.argmax(~present)), name))
                have = np.maximum.accumulate(have)
                block[n] = 0.0  # zeros before the first appearance
                block[:n] = block[np.where(have < 0, n, have)]
            channels[name] = block[:n].copy()  # one bone at a time: the spare rows freed
        if omitted:
            frame, name = min(omitted)
            others = len(omitted) - 1
            warn_format(
                f"bone {name!r} omitted from frame {self.numbers[frame]}"
                + (f" (and {others} more bone{'s' * (others > 1)} omitted somewhere)" if others else "")
                + "; the previous frame's values are held",
                path=self.path,
                line=int(self.frame_lines[frame]),
            )
        absent = [b for b in self.columns if self.skeleton.dofs_of(b) and b not in channels]
        if absent:
            shown = ", ".join(absent[:5]) + (f" and {len(absent) - 5} more" if len(absent) > 5 else "")
            warn_format(
                f"bone{'s' * (len(absent) > 1)} with dofs in no frame: {shown} (held at zero)",
                path=self.path,
                line=int(self.frame_lines[0]),
            )
        return self.numbers[:n].copy(), channels

    # -- storage ------------------------------------------------------------------

    def reserve(self, frames: int, bytes_per_frame: float | None = None) -> None:
        """Room for ``frames`` more frames (one spare row: the zeros of :meth:`finish`)."""
        need = self.n + frames + 1
        if need <= self.capacity:
            return
        estimate = int(self.size / bytes_per_frame * 1.02) + 16 if bytes_per_frame else 0
        capacity = max(need, estimate if need <= estimate else int(self.capacity * 1.5) + 16)
        self.numbers = _grown(self.numbers, capacity, self.n)
        self.frame_lines = _grown(self.frame_lines, capacity, self.n)
        for name in self.values:
            self.values[name] = _grown(self.values[name], capacity, self.n)
            self.present[name] = _grown(self.present[name], capacity, self.n)
        self.capacity = capacity

    def bone(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        if name not in self.values:
            self.values[name] = np.zeros((self.capacity, len(self.columns[name])))
            self.present[name] = np.zeros(self.capacity, bool)
        return self.values[name], self.present[name]

    # -- regular frames, all at once ----------------------------------------------

    def regular(self, text: bytes) -> int | None:
        """Read ``text`` if it is whole frames listing the same bones in the same order: its number
        of lines; else None.

        Checks everything before writing anything: on None, :meth:`lines`
        reads the block again and reports what is wrong, with its line.
        """
        buf = np.frombuffer(text, np.uint8)
        st, en = _token_bounds(buf)
        if len(st) < 2:
            return None
        newlines = np.flatnonzero(buf == 10)
        head = np.zeros(len(st) + 1, bool)  # the token starts its line: the first after a newline
        head[np.searchsorted(st, newlines)] = True
        head[0] = True
        head = head[:-1]
        heads = np.flatnonzero(head)
        if len(heads) < 2 or heads[1] != 1 or not _is_frame_number(text[st[0] : en[0]]):
            return None
        per_frame = len(st)  # tokens per frame: up to the second frame number
        for j in heads[2 : len(self.columns) + 3].tolist():
            if _is_frame_number(text[st[j] : en[j]]):
                per_frame = j
                break
        n_frames = len(st) // per_frame
        layout = head[:per_frame]
        if len(st) % per_frame or not (head.reshape(n_frames, per_frame) == layout).all():
            return None

        # the bones of the first frame, then the same names at the same places in every frame
        bone_heads = np.flatnonzero(layout)[1:]
        line_ends = [*bone_heads[1:].tolist(), per_frame]
        bones: dict[str, None] = {}
        for j, end in zip(bone_heads.tolist(), line_ends, strict=True):
            name = self.by_bytes.get(text[st[j] : en[j]])
            if name is None or name in bones or end - j - 1 != len(self.columns[name]):
                return None
            bones[name] = None
        name_tokens = (np.arange(n_frames)[:, None] * per_frame + bone_heads).ravel()
        if not _same_words(buf, st[name_tokens], en[name_tokens], n_frames):
            return None

        frame_tokens = np.arange(0, len(st), per_frame)
        numbers = _frame_numbers(text, buf, st[frame_tokens], en[frame_tokens])
        if numbers is None:
            return None
        first = self.numbers[self.n - 1] + 1 if self.n else numbers[0]
        if not np.array_equal(numbers, first + np.arange(n_frames)):
            return None
        is_value = ~head
        values, bad = parse_floats(text, st[is_value], en[is_value])
        if bad >= 0:
            return None

        self.reserve(n_frames, len(text) / n_frames)
        rows = slice(self.n, self.n + n_frames)
        self.numbers[rows] = numbers
        self.frame_lines[rows] = self.line + np.searchsorted(newlines, st[frame_tokens])
        values = values.reshape(n_frames, -1)
        col = 0
        for name in bones:
            block, present = self.bone(name)
            k = len(self.columns[name])
            block[rows] = values[:, col : col + k]
            present[rows] = True
            col += k
        self.n += n_frames
        self.previous = self.seen = set(bones)
        return len(newlines)

    # -- any frames, line by line -------------------------------------------------

    def lines(self, text: bytes) -> None:
        """Read ``text`` line by line: any bone order, omitted bones, comments; every error located."""
        records: list[tuple[int, str, int, int]] = []  # frame index, bone, line, first value index
        tokens: list[bytes] = []
        for lineno, raw in enumerate(text.split(b"\n")[:-1], start=self.line):
            parts = raw.split()
            if not parts or parts[0].startswith(b"#"):
                continue
            head = parts[0]
            if head.isdigit():
                self.frame_number(head, parts, lineno, raw)
                continue
            if head.startswith(b":"):
                raise _error(
                    self.path, "keyword among the frames", lineno, raw, "keywords before the first frame"
                )
            if NUMBER.fullmatch(head):
                raise _error(
                    self.path,
                    "frame number is not a whole number, or a bone line lacks its name",
                    lineno,
                    raw,
                    "a whole frame number alone on its line, or '<bone> <values>'",
                )
            if not self.n:
                raise _error(
                    self.path, "bone line before any frame number", lineno, raw, "a frame number line"
                )
            name = self.by_bytes.get(head)
            if name is None:
                raise _error(
                    self.path,
                    f"bone {decode(head)!r} not defined in the skeleton",
                    lineno,
                    raw,
                    f"a bone of {self.skeleton.source or 'the ASF'}",
                )
            if name in self.seen:
                raise _error(
                    self.path,
                    f"bone {name!r} twice in frame {self.numbers[self.n - 1]} (is a frame number missing?)",
                    lineno,
                    raw,
                    "each bone once per frame",
                )
            expected = self.columns[name]
            if len(parts) - 1 != len(expected):
                raise _error(
                    self.path,
                    f"wrong number of values for {name}: {len(parts) - 1}",
                    lineno,
                    raw,
                    f"{len(expected)} values ({' '.join(expected) or 'none'})",
                )
            self.seen.add(name)
            records.append((self.n - 1, name, lineno, len(tokens)))
            tokens.extend(parts[1:])
        if not records:
            return

        lengths = np.fromiter(map(len, tokens), np.intp, len(tokens))
        ends = np.cumsum(lengths + 1) - 1
        values, bad = parse_floats(b" ".join(tokens), ends - lengths, ends)
        if bad >= 0:
            k = bisect.bisect_right([r[3] for r in records], bad) - 1
            _, name, lineno, _ = records[k]
            raise _error(
                self.path,
                f"non-numeric value {decode(tokens[bad])!r} for {name}",
                lineno,
                tokens[bad],
                "a finite number",
            )
        by_bone: dict[str, list[tuple[int, int]]] = {}
        for frame, name, _, start in records:
            by_bone.setdefault(name, []).append((frame, start))
        for name, rows in by_bone.items():
            block, present = self.bone(name)
            frames = np.array([r[0] for r in rows])
            starts = np.array([r[1] for r in rows])
            block[frames] = values[starts[:, None] + np.arange(len(self.columns[name]))]
            present[frames] = True

    def frame_number(self, head: bytes, parts: list[bytes], lineno: int, raw: bytes) -> None:
        if len(parts) > 1:
            raise _error(self.path, "text after the frame number", lineno, raw, "the frame number alone")
        if len(head) > _MAX_FRAME_DIGITS:
            raise _error(self.path, "frame number too large", lineno, raw, "a frame number below 1e9")
        number = int(head)
        if self.n and number != self.numbers[self.n - 1] + 1:
            last = int(self.numbers[self.n - 1])
            word = "repeated" if number == last else "out-of-order" if number <= last else "non-sequential"
            raise _error(
                self.path, f"{word} frame number {number} after {last}", lineno, raw, f"frame {last + 1}"
            )
        self.reserve(1)
        self.numbers[self.n] = number
        self.frame_lines[self.n] = lineno
        self.n += 1
        self.previous, self.seen = self.seen, set()


def _grown(a: np.ndarray, capacity: int, used: int) -> np.ndarray:
    out = np.zeros((capacity, *a.shape[1:]), a.dtype)
    out[:used] = a[:used]
    return out


def _is_frame_number(token: bytes) -> bool:
    return token.isdigit() and len(token) <= _MAX_FRAME_DIGITS


def _last_frame_line(text: bytes, max_lines: int) -> int:
    """Offset of the last frame number line of ``text`` (whole lines), searched among its last
    ``max_lines`` lines; 0 if none there but the first."""
    end = len(text) - 1  # the last line's newline
    for _ in range(max_lines):
        start = text.rfind(b"\n", 0, end) + 1
        if start <= 0:
            return 0
        if _is_frame_number(text[start:end].strip()):
            return start
        end = start - 1
    return 0


def _token_bounds(buf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end offsets of the whitespace-separated tokens of ``buf``."""
    solid = np.concatenate(([False], buf > 32, [False]))
    edges = np.flatnonzero(solid[1:] != solid[:-1])
    return edges[0::2], edges[1::2]


def _same_words(buf: np.ndarray, st: np.ndarray, en: np.ndarray, n_frames: int) -> bool:
    """Whether the tokens ``(frames, k)`` are the same words as the first frame's, frame by frame."""
    lengths = (en - st).reshape(n_frames, -1)
    if not (lengths == lengths[0]).all():
        return False
    width = int(lengths.max(initial=1))
    if width > 64:
        return False
    at = st.reshape(n_frames, -1)[:, :, None] + np.arange(width)
    chars = np.where(np.arange(width) < lengths[0][:, None], buf.take(at, mode="clip"), 0)
    return bool((chars == chars[0]).all())


def _frame_numbers(text: bytes, buf: np.ndarray, st: np.ndarray, en: np.ndarray) -> np.ndarray | None:
    """The frame number tokens as int64 (whole numbers below 1e9), else None."""
    lengths = en - st
    if lengths.max() > _MAX_FRAME_DIGITS:
        return None
    chars = buf.take(st[:, None] + np.arange(_MAX_FRAME_DIGITS), mode="clip")
    inside = np.arange(_MAX_FRAME_DIGITS) < lengths[:, None]
    if not ((chars >= 48) & (chars <= 57) | ~inside).all():
        return None
    values, bad = parse_floats(text, st, en)
    return values.astype(np.int64) if bad < 0 else None


# -- writing ---------------------------------------------------------------------------

_WRITE_FRAMES = 1024  # frames formatted per ``%`` call: the text of a block at a time


def format_amc(
    motion: Motion, skeleton: Skeleton, *, force_3dof: bool = False, precision: int | None = None
) -> str:
    """The AMC text of ``motion``: header comments, keywords, one block per frame.

    Each bone of ``motion`` is written with its ASF dofs (with
    ``force_3dof``: then the missing rx, ry, rz, as mocapPlayer does), values
    taken by dof name (absent ones are 0).  ``precision=None`` writes text
    that reads back bit for bit: the shortest (``repr``) text for whole
    numbers and values of up to 6 significant digits (every value of a CMU
    file), ``%.17g`` for the others (computed values: at most a digit longer
    than the shortest text, and quicker to find); an int writes that many
    significant digits, the text of ``'%.{precision}g'`` (``%.6g`` like
    mocapPlayer).
    """
    return "".join(_amc_texts(motion, skeleton, force_3dof, precision))


def write_amc(
    path_or_file,
    motion: Motion,
    skeleton: Skeleton,
    *,
    force_3dof: bool = False,
    precision: int | None = None,
) -> None:
    """Write ``motion`` as AMC to a path or an open (text or binary) file; see :func:`format_amc`.

    A path is written by :func:`files.atomic_write`: a failed write leaves the previous file as it was.
    """
    texts = _amc_texts(motion, skeleton, force_3dof, precision)
    if not hasattr(path_or_file, "write"):
        from .files import atomic_write

        with atomic_write(path_or_file) as f:
            for text in texts:
                f.write(text.encode("utf-8"))
        return
    binary = not isinstance(path_or_file, io.TextIOBase)
    for text in texts:
        path_or_file.write(text.encode("utf-8") if binary else text)


def _amc_texts(motion: Motion, skeleton: Skeleton, force_3dof: bool, precision: int | None):
    """The AMC text in pieces: the header, then blocks of frames."""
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
    yield "\n".join(lines) + "\n"
    frames = np.asarray(motion.frame_numbers, dtype=np.int64)
    values = np.column_stack(blocks) if blocks else np.zeros((len(frames), 0))
    _check_finite(values, frames, [(name, d) for name, n in heads for d in columns[name][:n]])
    for f0 in range(0, len(frames), _WRITE_FRAMES):
        yield _frame_texts(frames[f0 : f0 + _WRITE_FRAMES], values[f0 : f0 + _WRITE_FRAMES], heads, precision)


def _check_finite(values: np.ndarray, frames: np.ndarray, names) -> None:
    """``ValueError`` naming the first value that is not a finite number (an AMC holds only numbers)."""
    bad = ~np.isfinite(values)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        bone, dof = names[col]
        raise ValueError(
            f"{bone} {dof} at frame {int(frames[row])} is {values[row, col]!r}, not a finite number "
            f"({int(bad.sum())} such values): refusing to write them into an AMC"
        )


def _frame_texts(frames: np.ndarray, values: np.ndarray, heads, precision: int | None) -> str:
    """Frame blocks as text by Python's ``%``: exact (``precision=None``) or ``%.{precision}g``.

    One template per frame, a ``%`` code per value; exact text is ``%.1f``
    for whole numbers (1.0, -0.0: repr's text), ``%.6g`` for the values
    that it writes exactly (repr's text too), ``%.17g`` for the others.
    """
    table = np.column_stack((frames.astype(np.float64), values))

    def template(codes) -> str:  # one frame: the frame number, then a line per bone
        parts, it = ["%d\n"], iter(codes)
        for name, n in heads:
            parts.append(name + "".join(" " + next(it) for _ in range(n)) + "\n")
        return "".join(parts)

    if precision is not None:
        frame = template([f"%.{int(precision)}g"] * values.shape[1])
        return (frame * len(table)) % tuple(table.ravel().tolist())
    whole = (np.abs(values) < 1e16) & (values == np.rint(values))
    short = fits_digits(values, 6) & ~whole
    codes = np.where(whole, "%.1f", np.where(short, "%.6g", "%.17g"))
    packed = np.packbits(np.concatenate((whole, short), axis=1), axis=1)
    templates: dict[bytes, str] = {}  # one template per pattern of value kinds (few: keys, dropped)
    for row, key in enumerate(map(bytes, packed)):
        if key not in templates:
            templates[key] = template(codes[row].tolist())
    return "".join([templates[k] for k in map(bytes, packed)]) % tuple(table.ravel().tolist())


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


_POW10 = 10.0 ** np.arange(23)
