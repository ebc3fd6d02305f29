"""ASF reader: an Acclaim 1.10 skeleton file into a :class:`Skeleton`.

Grammar as in the CMU files and the Acclaim spec: ``#`` comments, blank
lines, CRLF, tabs, keywords in any case; sections ``:version``, ``:name``,
``:units`` (any subset of mass/length/angle), ``:documentation`` (kept
verbatim), ``:root`` (order, axis, position, orientation), ``:bonedata``
(``begin … end`` blocks; ``limits`` may run over several lines, one
``(min max)`` pair per dof) and ``:hierarchy`` (``parent child child …``).

Invalid input raises :class:`AcclaimFormatError` with file, line, text and
what was expected.  Recoverable oddities (an unknown section or keyword) are
reported with :func:`warnings.warn` as :class:`AcclaimFormatWarning`, message
naming file and line, and skipped.
"""

from __future__ import annotations

import math
import os
import re

import numpy as np

from . import text_file
from ._numbers import NUMBER
from .errors import AcclaimFormatError, warn_format
from .skeleton import ALL_DOFS, AXIS_ORDERS, Bone, Root, Skeleton

MAX_ASF_BYTES = 16 * 1024 * 1024  # a CMU skeleton is 10 KB; 16 MiB holds tens of thousands of bones

_NUMBER = re.compile(NUMBER.pattern.decode())
_INTEGER = re.compile(r"[0-9]+")
_LIMIT = re.compile(r"[+-]?inf", re.IGNORECASE)  # a limit may be infinite: no limit that way
_SECTIONS = ("version", "name", "units", "documentation", "root", "bonedata", "hierarchy")
#: The keywords of an AMC header: one before any ASF section means the files were given the wrong way round.
AMC_KEYWORDS = (":FULLY-SPECIFIED", ":DEGREES", ":RADIANS", ":FORCE-ALL-JOINTS-BE-3DOF")


def read_asf(path) -> Skeleton:
    """Read an ASF file (see :func:`parse_asf`); anything but a regular file is refused unread."""
    path = os.fspath(path)
    with text_file.open_input(path, limit=MAX_ASF_BYTES, kind="ASF") as f:
        return _AsfParser(_lines(text_file.read_chunks(f, path), path), path).parse()


def parse_asf(text: str | bytes, path: str | None = None) -> Skeleton:
    """Parse the text of an ASF file; ``path`` only names the file in messages."""
    data = text.encode("utf-8", "surrogatepass") if isinstance(text, str) else text
    return _AsfParser(_lines(text_file.memory_chunks(data), path), path).parse()


def _lines(raw, path: str | None) -> list[str]:
    """The lines of the file, without their ends; empty, binary and over-long-line files refused."""
    data = b"".join(text_file.LineChunks(raw, path, kind="ASF"))
    if not data.strip():
        raise AcclaimFormatError("empty file", path=path, line=1, expected="ASF text")
    return text_file.decode(data).split("\n")[:-1]


class _Entry:
    """One non-blank line of a section: its number, tokens and raw text."""

    __slots__ = ("line", "tokens", "raw")

    def __init__(self, line: int, tokens: list[str], raw: str):
        self.line, self.tokens, self.raw = line, tokens, raw


class _AsfParser:
    def __init__(self, lines: list[str], path: str | None):
        self.lines = lines
        self.path = path
        self.skeleton = Skeleton(source=path)
        self.bone_lines: dict[str, int] = {}  # bone name -> line of its ``name``

    def error(self, message: str, entry: _Entry | int | None = None, expected: str | None = None):
        if isinstance(entry, _Entry):
            return AcclaimFormatError(
                message, path=self.path, line=entry.line, text=entry.raw.strip(), expected=expected
            )
        return AcclaimFormatError(message, path=self.path, line=entry, expected=expected)

    def warn(self, message: str, line: int) -> None:
        warn_format(message, path=self.path, line=line)

    # -- sections -----------------------------------------------------------------

    def parse(self) -> Skeleton:
        sections: dict[str, tuple[_Entry, list[_Entry]]] = {}
        key: str | None = None  # the section being read, None while skipping
        for i, raw in enumerate(self.lines, start=1):
            stripped = raw.strip()
            if stripped.startswith(":"):
                tokens = stripped.split("#", 1)[0].split() or [stripped]
                head = _Entry(i, tokens, raw)
                key = tokens[0][1:].lower()
                if key not in _SECTIONS and not sections and tokens[0].upper() in AMC_KEYWORDS:
                    raise self.error(
                        f"an AMC keyword ({tokens[0]}): this is a motion, not a skeleton", head,
                        "an ASF skeleton file (are the ASF and AMC arguments swapped?)",
                    )  # fmt: skip
                if key not in _SECTIONS:
                    self.warn(f"unknown section {tokens[0]!r} skipped", i)
                    key = None
                    continue
                if key in sections:
                    raise self.error(f"section :{key} given twice", head, f"one :{key} section")
                sections[key] = (head, [])
                if key == "documentation":
                    rest = stripped[len(tokens[0]) :].strip()
                    if rest:
                        sections[key][1].append(_Entry(i, [], rest))
                elif len(tokens) > 1 and key not in ("version", "name"):
                    sections[key][1].append(_Entry(i, tokens[1:], raw))
                continue
            if key == "documentation":
                sections[key][1].append(_Entry(i, [], raw))
                continue
            tokens = raw.split("#", 1)[0].split()
            if not tokens:
                continue
            if key is None:
                if not sections and len(tokens) == 1 and tokens[0].isdigit():
                    what = "a frame number before any section: this is a motion, not a skeleton"
                    expected = "an ASF skeleton file (are the ASF and AMC arguments swapped?)"
                    raise self.error(what, _Entry(i, tokens, raw), expected)
                if not sections:
                    self.warn("text before the first section skipped", i)
                continue
            if key in ("version", "name"):
                self.warn(f"text after :{key} skipped", i)
                continue
            sections[key][1].append(_Entry(i, tokens, raw))

        end = len(self.lines)
        for key in ("root", "bonedata", "hierarchy"):
            if key not in sections:
                raise self.error(f"missing :{key} section", end, f"a :{key} section")
        sk = self.skeleton
        for key in ("version", "name"):
            if key in sections:
                head = sections[key][0]
                value = " ".join(head.tokens[1:])
                if not value:
                    raise self.error(f"empty :{key}", head, f":{key} followed by a value")
                setattr(sk, key, value)
        if "units" in sections:
            self.parse_units(sections["units"][1])
        if "documentation" in sections:
            doc = [e.raw for e in sections["documentation"][1]]
            while doc and not doc[-1].strip():
                doc.pop()
            sk.documentation = "\n".join(doc)
        self.parse_root(sections["root"][1])
        self.parse_bonedata(sections["bonedata"][1], sections["bonedata"][0])
        self.parse_hierarchy(sections["hierarchy"][1], sections["hierarchy"][0])
        return sk

    # -- values -------------------------------------------------------------------

    def floats(self, entry: _Entry, values: list[str], n: int, what: str, *, inf: bool = False) -> np.ndarray:
        """``n`` finite numbers (``inf``: or the words inf, -inf, as limits may be)."""
        if len(values) != n:
            raise self.error(
                f"wrong number of values for {what}: {len(values)}", entry, f"{n} number{'s' * (n > 1)}"
            )
        out = np.empty(n)
        for k, v in enumerate(values):
            if inf and _LIMIT.fullmatch(v):
                out[k] = float(v)
                continue
            value = float(v) if _NUMBER.fullmatch(v) else math.nan
            if not math.isfinite(value):
                expected = "a finite number" + (" or inf, -inf" if inf else "")
                raise self.error(f"non-numeric value {v!r} for {what}", entry, expected)
            out[k] = value
        return out

    def dof_names(self, entry: _Entry, names: list[str], *, allow_length: bool) -> tuple[str, ...]:
        allowed = ALL_DOFS if allow_length else ALL_DOFS[:-1]
        dofs = tuple(d.lower() for d in names)
        for d, raw in zip(dofs, names, strict=True):
            if d not in allowed:
                raise self.error(f"unknown dof {raw!r}", entry, "one of " + " ".join(allowed))
        if len(set(dofs)) != len(dofs):
            raise self.error("a dof is listed twice", entry, "each dof once")
        return dofs

    def axis_order(self, entry: _Entry, token: str) -> str:
        order = token.upper()
        if order not in AXIS_ORDERS:
            raise self.error(f"unknown axis order {token!r}", entry, "one of " + " ".join(AXIS_ORDERS))
        return order

    def parse_units(self, entries: list[_Entry]) -> None:
        units = self.skeleton.units
        for e in entries:
            key = e.tokens[0].lower()
            if len(e.tokens) != 2:
                raise self.error(f"wrong number of values for units {key!r}", e, f"{key} <value>")
            value = e.tokens[1]
            if key in ("mass", "length"):
                units[key] = float(self.floats(e, [value], 1, f"units {key}")[0])
                if units[key] <= 0:
                    raise self.error(f"units {key} is not positive", e, "a number above 0")
            elif key == "angle":
                unit = value.lower()
                if unit not in ("deg", "degree", "degrees", "rad", "radian", "radians"):
                    raise self.error(f"unknown angle unit {value!r}", e, "deg or rad")
                units[key] = unit[:3]
            else:
                self.warn(f"unknown unit {key!r} kept as text", e.line)
                units[key] = value

    def parse_root(self, entries: list[_Entry]) -> None:
        root = Root()
        for e in entries:
            key, values = e.tokens[0].lower(), e.tokens[1:]
            if key == "order":
                if not values:
                    raise self.error("root order without channels", e, "order TX TY TZ RX RY RZ")
                root.order = self.dof_names(e, values, allow_length=False)
            elif key == "axis":
                if len(values) != 1:
                    raise self.error("wrong number of values for root axis", e, "one axis order, e.g. XYZ")
                root.axis = self.axis_order(e, values[0])
            elif key in ("position", "orientation"):
                setattr(root, key, self.floats(e, values, 3, f"root {key}"))
            else:
                self.warn(f"unknown root keyword {e.tokens[0]!r} skipped", e.line)
        self.skeleton.root = root

    # -- bones --------------------------------------------------------------------

    def parse_bonedata(self, entries: list[_Entry], head: _Entry) -> None:
        block: list[_Entry] | None = None
        begin: _Entry | None = None
        for e in entries:
            key = e.tokens[0].lower()
            if block is None:
                if key != "begin" or len(e.tokens) != 1:
                    raise self.error("bone data outside a begin … end block", e, "begin")
                block, begin = [], e
            elif key == "end" and len(e.tokens) == 1:
                self.add_bone(begin, block)
                block = None
            elif key == "begin":
                raise self.error("begin inside a bone block", e, "end before the next begin")
            else:
                block.append(e)
        if block is not None:
            raise self.error("bone block not closed", begin, "end")

    def add_bone(self, begin: _Entry, block: list[_Entry]) -> None:
        fields: dict[str, object] = {}
        name_entry = begin
        i = 0
        while i < len(block):
            e = block[i]
            key, values = e.tokens[0].lower(), e.tokens[1:]
            i += 1
            if key in fields:
                raise self.error(f"{key} given twice in a bone", e, f"one {key} line")
            if key == "id":
                if len(values) != 1 or not _INTEGER.fullmatch(values[0]):
                    raise self.error("bone id is not a whole number", e, "id <integer>")
                fields[key] = int(values[0])
            elif key == "name":
                if len(values) != 1:
                    raise self.error("wrong number of values for bone name", e, "name <one word>")
                fields[key], name_entry = values[0], e
            elif key == "direction":
                fields[key] = self.floats(e, values, 3, "direction")
                if not fields[key].any():
                    raise self.error("direction is the zero vector", e, "a nonzero direction")
                largest = float(np.abs(fields[key]).max())
                if not 1e-150 < largest < 1e150:  # its length would overflow or vanish: the same direction
                    fields[key] = fields[key] / largest
            elif key in ("length", "bodymass", "cofmass"):
                fields[key] = float(self.floats(e, values, 1, key)[0])
            elif key == "axis":
                if len(values) != 4:
                    raise self.error("wrong number of values for axis", e, "axis <a> <b> <c> <order>")
                fields[key] = self.floats(e, values[:3], 3, "axis")
                fields["axis_order"] = self.axis_order(e, values[3])
            elif key == "dof":
                fields[key] = self.dof_names(e, values, allow_length=True)
            elif key == "limits":
                text = [" ".join(values)]
                while i < len(block) and block[i].tokens[0].startswith("("):
                    text.append(" ".join(block[i].tokens))
                    i += 1
                fields[key] = (e, " ".join(text))
            else:
                self.warn(f"unknown bone keyword {e.tokens[0]!r} skipped", e.line)
        for key in ("name", "direction", "length", "axis"):
            if key not in fields:
                raise self.error(f"bone block without {key}", begin, f"a {key} line before end")
        name = fields["name"]
        if name in self.skeleton.bones or name.lower() == "root":
            raise self.error(
                f"duplicate bone {name!r}", name_entry, "a name not used by another bone or root"
            )
        dofs = fields.get("dof", ())
        limits: list[tuple[float, float]] = []
        if "limits" in fields:
            limits = self.limits(*fields["limits"], len(dofs))
        self.bone_lines[name] = name_entry.line
        self.skeleton.bones[name] = Bone(
            id=fields.get("id", len(self.skeleton.bones) + 1),
            name=name,
            direction=fields["direction"],
            length=fields["length"],
            axis=fields["axis"],
            axis_order=fields["axis_order"],
            dofs=dofs,
            limits=limits,
            bodymass=fields.get("bodymass"),
            cofmass=fields.get("cofmass"),
        )

    def limits(self, entry: _Entry, text: str, n_dofs: int) -> list[tuple[float, float]]:
        tokens = text.replace("(", " ( ").replace(")", " ) ").split()
        pairs = []
        for k in range(0, len(tokens), 4):
            group = tokens[k : k + 4]
            if len(group) != 4 or group[0] != "(" or group[3] != ")":
                raise self.error("malformed limits", entry, "one (min max) pair per dof")
            lo, hi = self.floats(entry, group[1:3], 2, "limits", inf=True)
            pairs.append((float(lo), float(hi)))
        if len(pairs) != n_dofs:
            raise self.error(
                f"wrong number of limits: {len(pairs)} pairs for {n_dofs} dofs",
                entry,
                f"{n_dofs} (min max) pairs",
            )
        return pairs

    # -- hierarchy ----------------------------------------------------------------

    def parse_hierarchy(self, entries: list[_Entry], head: _Entry) -> None:
        bones = self.skeleton.bones
        parent_line: dict[str, _Entry] = {}
        for e in entries:
            if len(e.tokens) == 1 and e.tokens[0].lower() in ("begin", "end"):
                continue
            parent, children = e.tokens[0], e.tokens[1:]
            if parent != "root" and parent not in bones:
                raise self.error(
                    f"bone {parent!r} not defined in :bonedata", e, "a bone of :bonedata or root"
                )
            for child in children:
                if child == "root":
                    raise self.error("root given as a child (cyclic hierarchy)", e, "root only as a parent")
                if child not in bones:
                    raise self.error(f"bone {child!r} not defined in :bonedata", e, "a bone of :bonedata")
                if child in parent_line:
                    raise self.error(
                        f"bone {child!r} given a second parent (first on line {parent_line[child].line})",
                        e,
                        "one parent per bone",
                    )
                parent_line[child] = e
                bones[child].parent = parent
                if parent != "root":
                    bones[parent].children.append(child)
        reached = {"root"}
        queue = ["root"]
        children_of = self.skeleton.children_of
        while queue:
            for child in children_of.get(queue.pop(), []):
                if child not in reached:
                    reached.add(child)
                    queue.append(child)
        for name in bones:
            if name in reached:
                continue
            if name not in parent_line:
                raise self.error(
                    f"bone {name!r} is not in :hierarchy (not reachable from root)",
                    self.bone_lines[name],
                    f"a :hierarchy line '<parent> {name}'",
                )
            chain, node = [name], bones[name].parent
            on_chain = {name}
            while node in parent_line and node not in on_chain:
                chain.append(node)
                on_chain.add(node)
                node = bones[node].parent
            if node in on_chain:
                cycle = chain[chain.index(node) :]
                shown = [*reversed(cycle), cycle[-1]]
                if len(shown) > 10:
                    shown = [*shown[:4], f"… ({len(cycle)} bones)", *shown[-3:]]
                raise self.error(
                    "cyclic hierarchy: " + " -> ".join(shown),
                    parent_line[node],
                    "a tree rooted at root",
                )
            raise self.error(
                f"bone {name!r} is not connected to root (bone {node!r} above it has no parent)",
                self.bone_lines[node],
                f"a :hierarchy line '<parent> {node}'",
            )
