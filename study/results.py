"""A study's results folder, resumable: one small file per finished clip, merged at the end of every run.

``rows/<key>.csv`` holds one clip's rows (``rows/<key>.reduction.csv`` its key
reduction rows, ``rows/<key>.gaps.csv`` its gap benchmark rows, both written
first: the rows file marks the clip done); ``key`` hashes the ASF and AMC
contents, the options and the clip's name, so a clip already studied with the
same options is skipped, and a changed file or option is studied again.  Every
file is written by :func:`io_asf_amc.files.atomic_write`: a run killed at any
point leaves whole files only, and the next run finishes the rest.
``study.csv``, ``reduction.csv``, ``gaps.csv`` and ``failures.csv`` are rebuilt
from them at the end of a run.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
from pathlib import Path

from ..io_asf_amc.files import atomic_write, clean_stale, write_text
from .task import GAP_COLUMNS, REDUCTION_COLUMNS, STUDY_COLUMNS

FAILURE_COLUMNS = ("clip", "amc", "asf", "error")
_INTEGER_COLUMNS = {"N", "frames", "keys", "gap", "trials"}
_TEXT_COLUMNS = {"clip", "subject", "method", "mode"}


def _digest(path: str | None, h) -> None:
    if path is None:
        h.update(b"\0no skeleton\0")
        return
    from ..io_asf_amc.amc import MAX_AMC_BYTES
    from ..io_asf_amc.text_file import open_input

    with open_input(path, limit=MAX_AMC_BYTES, kind="AMC or ASF") as f:  # a FIFO is refused, not waited on
        h.update(hashlib.file_digest(f, "sha256").digest())


def clip_key(amc: str, asf: str | None, options: dict, name: str | None = None) -> str:
    """The result key of a clip: SHA-256 of the AMC and ASF contents, the options and the clip's name
    (hex, 24 digits): a clip moved keeps its results; a copy under another name is a clip of its own."""
    h = hashlib.sha256()
    _digest(amc, h)
    _digest(asf, h)
    h.update(json.dumps(options, sort_keys=True).encode())
    if name is not None:
        h.update(b"\0name\0" + name.encode("utf-8", "surrogateescape"))
    return h.hexdigest()[:24]


def write_atomic(path: Path, text: str) -> None:
    """``text`` into ``path`` whole or not at all (:func:`io_asf_amc.files.write_text`)."""
    write_text(path, text, newline="")


def csv_text(rows: list[dict], columns) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def _typed(row: dict) -> dict:
    out = {}
    for c, v in row.items():
        out[c] = v if c in _TEXT_COLUMNS else int(v) if c in _INTEGER_COLUMNS else float(v)
    return out


def read_rows(path) -> list[dict]:
    """The rows of a ``study.csv`` or ``rows/<key>.csv``, numbers as numbers."""
    with open(path, newline="", encoding="utf-8") as f:
        return [_typed(r) for r in csv.DictReader(f)]


class ResultStore:
    """The folder ``out``: ``rows/``, ``study.csv``, ``failures.csv``."""

    def __init__(self, out):
        self.out = Path(out)
        self.rows_dir = self.out / "rows"
        self.rows_dir.mkdir(parents=True, exist_ok=True)
        clean_stale(self.rows_dir)  # a run killed while writing: its temporary files, never read

    def path(self, key: str) -> Path:
        return self.rows_dir / f"{key}.csv"

    def has(self, key: str) -> bool:
        return self.path(key).is_file()

    def reduction_path(self, key: str) -> Path:
        return self.rows_dir / f"{key}.reduction.csv"

    def gaps_path(self, key: str) -> Path:
        return self.rows_dir / f"{key}.gaps.csv"

    def save(self, key: str, rows: list[dict], reductions: list[dict] = (), gaps: list[dict] = ()) -> None:
        if reductions:
            write_atomic(self.reduction_path(key), csv_text(list(reductions), REDUCTION_COLUMNS))
        if gaps:
            write_atomic(self.gaps_path(key), csv_text(list(gaps), GAP_COLUMNS))
        write_atomic(self.path(key), csv_text(rows, STUDY_COLUMNS))

    def merge(
        self, keys, *, reduction: bool = False, gaps: bool = False
    ) -> tuple[list[dict], list[dict], list[dict]]:
        """``study.csv`` (and ``reduction.csv``, ``gaps.csv``) from the clips ``keys``, each once, in the
        given order; returns the three lists of rows."""
        rows, reductions, gap_rows = [], [], []
        for key in dict.fromkeys(keys):
            if self.has(key):
                rows.extend(read_rows(self.path(key)))
                if reduction and self.reduction_path(key).is_file():
                    reductions.extend(read_rows(self.reduction_path(key)))
                if gaps and self.gaps_path(key).is_file():
                    gap_rows.extend(read_rows(self.gaps_path(key)))
        write_atomic(self.out / "study.csv", csv_text(rows, STUDY_COLUMNS))
        if reduction:
            write_atomic(self.out / "reduction.csv", csv_text(reductions, REDUCTION_COLUMNS))
        if gaps:
            write_atomic(self.out / "gaps.csv", csv_text(gap_rows, GAP_COLUMNS))
        return rows, reductions, gap_rows

    def write_failures(self, failures: list[dict]) -> None:
        write_atomic(self.out / "failures.csv", csv_text(failures, FAILURE_COLUMNS))

    def write_parquet(self, rows: list[dict]) -> Path:
        """``study.parquet`` (needs pyarrow), written like the rest (:func:`atomic_write`)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        path = self.out / "study.parquet"
        table = pa.Table.from_pylist([{c: r[c] for c in STUDY_COLUMNS} for r in rows])
        with atomic_write(path) as f:
            pq.write_table(table, f)
        return path
