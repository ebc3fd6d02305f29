"""The clips of a study: every ``.amc`` under folders or globs, each paired with its skeleton.

CMU names a motion ``NN_MM.amc`` and its subject's skeleton ``NN.asf`` (the
shared clips add a suffix: ``135_06-martialArts.amc`` ↔ ``135-martialArts.asf``);
the database's own layout is ``subjects/NN/NN.asf`` beside ``subjects/NN/NN_MM.amc``.
The CMU index (``cmu-mocap-index`` text) gives each clip id a description whose
first words are its category.
"""

from __future__ import annotations

import glob
import os
import re
from dataclasses import dataclass
from pathlib import Path

_CMU_NAME = re.compile(r"^(?P<subject>\d+)_(?P<take>\d+)(?:[-_.](?P<suffix>.*))?$")


@dataclass(frozen=True)
class Clip:
    """One motion of the study and the skeleton it is read with (``asf`` None: none was found)."""

    amc: str
    asf: str | None
    name: str  # the AMC file's stem, e.g. "135_06-martialArts"
    clip_id: str  # CMU "NN_MM" (the stem when the name is not CMU's)
    subject: str  # CMU subject "NN" (the stem before "_" otherwise)


def cmu_id(stem: str) -> tuple[str, str]:
    """``(clip id, subject)`` of an AMC stem: ``"135_06-martialArts"`` → ``("135_06", "135")``."""
    m = _CMU_NAME.match(stem)
    if m is None:
        return stem, stem.split("_", 1)[0]
    return f"{m['subject']}_{m['take']}", m["subject"]


def skeleton_for(amc: Path) -> Path | None:
    """The ASF of a CMU motion: beside it (``NN.asf``, ``NN-suffix.asf``, the one ``NN-*.asf``),
    or in an enclosing ``subjects/NN/`` folder."""
    stem = amc.stem
    _, subject = cmu_id(stem)
    m = _CMU_NAME.match(stem)
    folder = amc.parent
    names = [f"{subject}.asf"]
    if m is not None and m["suffix"]:
        names.append(f"{subject}-{m['suffix']}.asf")
    for name in names:
        if (folder / name).is_file():
            return folder / name
    others = sorted(
        {*folder.glob(f"{glob.escape(subject)}-*.asf"), *folder.glob(f"{glob.escape(subject)}_*.asf")}
    )
    if len(others) == 1:
        return others[0]
    for parent in amc.parents:
        candidate = parent / "subjects" / subject / f"{subject}.asf"
        if candidate.is_file():
            return candidate
    return None


def _amc_files(pattern, unreadable: list) -> list[Path]:
    pattern = os.fspath(pattern)
    path = Path(pattern)
    if path.is_dir():
        return [
            Path(root) / f
            for root, _, files in os.walk(path, onerror=unreadable.append)
            for f in files
            if f.lower().endswith(".amc")
        ]
    if path.is_file():
        if path.suffix.lower() == ".asf":
            raise ValueError(
                f"{pattern}: is a skeleton (.asf), not a motion; expected .amc files or folders "
                "(one skeleton for every clip: --asf)"
            )
        return [path]
    matched = [Path(p) for p in glob.glob(pattern, recursive=True)]
    out = []
    for p in matched:
        out.extend(
            _amc_files(str(p), unreadable) if p.is_dir() else [p] if p.suffix.lower() == ".amc" else []
        )
    return out


def find_clips(patterns, *, asf: str | None = None, unreadable: list | None = None) -> list[Clip]:
    """Every ``.amc`` under the folders / files / globs, sorted by path, each once.

    ``asf`` forces one skeleton for all; otherwise :func:`skeleton_for`.  A
    pattern that matches nothing raises ``FileNotFoundError`` (a typo must not
    look like an empty database), a skeleton given as a motion ``ValueError``.
    Folders that cannot be read are appended to ``unreadable`` (their
    ``OSError``), so that the caller reports them.
    """
    found: dict[str, Path] = {}
    errors: list[OSError] = [] if unreadable is None else unreadable
    for pattern in patterns:
        before = len(errors)
        files = _amc_files(pattern, errors)
        if not files and len(errors) == before:
            raise FileNotFoundError(f"{pattern}: no .amc file here")
        for f in files:
            found.setdefault(os.path.realpath(f), f)
    clips = []
    for f in sorted(found.values()):
        skeleton = Path(asf) if asf else skeleton_for(f)
        clip_id, subject = cmu_id(f.stem)
        clips.append(Clip(str(f), None if skeleton is None else str(skeleton), f.stem, clip_id, subject))
    return clips


MAX_INDEX_BYTES = 16 << 20  # the CMU index is ~200 KB


def read_index(path) -> dict[str, str]:
    """The CMU index text: ``clip id → description`` (lines ``01_01<TAB>playground - forward jumps``).

    Lines that do not start with a clip id (titles, blank lines) are ignored; anything but a regular
    file is refused unread (:func:`io_asf_amc.text_file.open_input`).
    """
    from ..io_asf_amc.text_file import decode, open_input

    with open_input(path, limit=MAX_INDEX_BYTES, kind="index") as f:
        text = decode(f.read())
    out = {}
    for line in text.splitlines():
        parts = line.strip().split(None, 1)
        if len(parts) == 2 and _CMU_NAME.match(parts[0]):
            out[cmu_id(parts[0])[0]] = parts[1].strip()
    return out


def category(description: str) -> str:
    """The category of a CMU description: its words before the first ``-``, ``,`` or ``(``, lower case
    (``"playground - forward jumps"`` → ``"playground"``, ``"walk"`` → ``"walk"``)."""
    head = re.split(r"\s-\s|[,(;:]", description, maxsplit=1)[0]
    return " ".join(head.lower().split()) or "uncategorised"
