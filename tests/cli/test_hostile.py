"""Hostile input (issue #13): every case refused with one clear line, nothing written, inputs unchanged.

The corpus is generated here from the embedded sample and the shared 09_06
run clip.  Each case runs ``cli.py interpolate`` (or the named subcommand) as
a user does, in a subprocess: the exit status, the one ``error:`` line (file
and line where there is one), no traceback, no output file created or
changed, the inputs byte-identical afterwards.  The file cases then go
through Blender's ``import_anim.asf`` on real bpy: refused with an error
report, nothing left in ``bpy.data``.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import re
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from conftest import MOCAP, ROOT, SAMPLES, need_shared

TIMEOUT = 20  # s per case: a reader that blocks on a FIFO or a device fails here instead of hanging


@dataclass
class Case:
    name: str
    asf: str = "sample.asf"  # file names in the case folder
    amc: str = "sample.amc"
    args: list = field(default_factory=list)  # extra arguments, or the whole command (see ``command``)
    code: int = 2
    message: str = ""  # a fragment of the error line (regex)
    line: int | None = None  # the line the error names
    command: list | None = None  # a full argument list (``{asf}``, ``{amc}``, ``{out}`` filled in)
    blender: bool = True  # also through Blender's import (input-file cases)
    warning: str = ""  # a warning line expected (for accepted files)
    shared: bool = False  # needs a CMU clip of ../shared


def _sample() -> tuple[str, str]:
    return (SAMPLES / "sample.asf").read_text(), (SAMPLES / "sample.amc").read_text()


def _bone_block(name: str, parent_dir="0 1 0", length=1.0, dof="rx ry rz") -> str:
    dofs = f"    dof {dof}\n" if dof else ""
    return (
        f"  begin\n    name {name}\n    direction {parent_dir}\n    length {length}\n"
        f"    axis 0 0 0 XYZ\n{dofs}  end\n"
    )


def _chain_files(n: int, frames: int = 3) -> tuple[str, str]:
    """An ASF of ``n`` bones in one chain, and an AMC of ``frames`` frames for it."""
    head = (
        ":version 1.10\n:name chain\n:units\n  mass 1.0\n  length 0.45\n  angle deg\n"
        ":root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0\n:bonedata\n"
    )
    bones = "".join(_bone_block(f"b{i}", dof="rx") for i in range(n))
    hierarchy = ":hierarchy\n  begin\n    root b0\n"
    hierarchy += "".join(f"    b{i} b{i + 1}\n" for i in range(n - 1)) + "  end\n"
    amc = [":FULLY-SPECIFIED", ":DEGREES"]
    for f in range(1, frames + 1):
        amc += [str(f), "root 0 0 0 0 0 0"] + [f"b{i} {f * 0.1:.1f}" for i in range(n)]
    return head + bones + hierarchy, "\n".join(amc) + "\n"


def _line(text: str, fragment: str) -> int:
    """1-based line holding ``fragment`` (ending in a newline: the line ends there)."""
    return next(i for i, line in enumerate(text.splitlines(keepends=True), 1) if fragment in line)


def _replace_once(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


class _Folder:
    """The corpus folder; with ``write=False`` (collecting the case names) nothing is written."""

    def __init__(self, path: Path | None):
        self.path = path

    def __truediv__(self, name):
        return _Null() if self.path is None else self.path / name


class _Null:
    def __getattr__(self, _name):
        return lambda *a, **k: None


def _sparse(path, size: int) -> None:
    if isinstance(path, Path):
        with open(path, "wb") as f:
            f.truncate(size)  # holes: no real bytes


def _mkfifo(path) -> None:
    if isinstance(path, Path):
        os.mkfifo(path)


def _hard_link(src, dst) -> None:
    if isinstance(dst, Path):
        os.link(src, dst)


def build_corpus(path: Path | None) -> list[Case]:
    """Write every case's files into ``path`` (None: write nothing); the cases."""
    folder = _Folder(path)
    asf, amc = _sample()
    cases: list[Case] = []

    def add(case: Case, *, asf_text=None, amc_text=None, asf_bytes=None, amc_bytes=None) -> None:
        for name, text, data in ((case.asf, asf_text, asf_bytes), (case.amc, amc_text, amc_bytes)):
            if data is None and text is not None:
                data = text.encode("utf-8")
            if data is not None:
                (folder / name).write_bytes(data)
        cases.append(case)

    (folder / "sample.asf").write_text(asf)
    (folder / "sample.amc").write_text(amc)

    # --- the skeleton ---------------------------------------------------------------------------------
    def bad_asf(name, text=None, data=None, **kw):
        add(Case(name, asf=f"{name}.asf", **kw), asf_text=text, asf_bytes=data)

    bad_asf("asf_empty", "", message="empty")
    bad_asf("asf_blank", "\n \n\t\n", message="empty|no :|missing")
    bad_asf("asf_binary", data=bytes(range(256)) * 8, message="binary", line=1)
    bad_asf("asf_utf16", data=asf.encode("utf-16"), message="UTF-16|binary|not a text")
    bad_asf("asf_truncated", asf[: len(asf) // 2], message="missing|ends|expected")
    bad_asf("asf_nan_length", _replace_once(asf, "length 7\n", "length nan\n"),
            message="nan|finite", line=_line(asf, "length 7\n"))  # fmt: skip
    bad_asf("asf_inf_length", _replace_once(asf, "length 7\n", "length inf\n"),
            message="inf|finite", line=_line(asf, "length 7\n"))  # fmt: skip
    bad_asf("asf_hex_length", _replace_once(asf, "length 7\n", "length 0x7\n"),
            message="0x7|number", line=_line(asf, "length 7\n"))  # fmt: skip
    direction = "direction 0.340136 -0.940376 0\n"
    bad_asf("asf_nan_direction", _replace_once(asf, direction, "direction nan 1 0\n"),
            message="nan|finite", line=_line(asf, "direction 0.340136 -0.940376 0"))  # fmt: skip
    bad_asf("asf_huge_number", _replace_once(asf, "length 7\n", "length 1e999\n"),
            message="finite|1e999", line=_line(asf, "length 7\n"))  # fmt: skip
    bad_asf("asf_duplicate_bone", _replace_once(asf, "name ltibia", "name lfemur"), message="lfemur")
    cycle = ":hierarchy\n  begin\n    ltibia lfemur\n"
    bad_asf("asf_hierarchy_cycle", asf.replace(":hierarchy\n  begin\n", cycle),
            message="cycle|twice|parent|lfemur")  # fmt: skip
    i = asf.index(":hierarchy")
    bad_asf("asf_orphan_bone", asf[:i] + _bone_block("orphan") + asf[i:], message="orphan")
    bad_asf("asf_hierarchy_unknown_bone",
            _replace_once(asf, ":hierarchy\n  begin\n", ":hierarchy\n  begin\n    lfemur ghost\n"),
            message="ghost")  # fmt: skip
    bad_asf("asf_bad_dof", _replace_once(asf, "dof rx ry rz", "dof rx rq rz"), message="rq",
            line=_line(asf, "dof rx ry rz"))  # fmt: skip
    bad_asf("asf_bad_limits_text", _replace_once(asf, "limits (-160.0 20.0)", "limits (-160.0 abc)"),
            message="abc|limit", line=_line(asf, "limits (-160.0 20.0)"))  # fmt: skip
    bad_asf("asf_limits_unclosed", _replace_once(asf, "limits (-160.0 20.0)", "limits (-160.0 20.0"),
            message="limit|\\)", line=_line(asf, "limits (-160.0 20.0)"))  # fmt: skip
    bad_asf("asf_limits_count", _replace_once(asf, "           (-60.0 70.0)\n", ""), message="limit")
    bad_asf("asf_bad_axis_order", _replace_once(asf, "axis 0 0 20 XYZ", "axis 0 0 20 XYQ"),
            message="XYQ|axis", line=_line(asf, "axis 0 0 20 XYZ"))  # fmt: skip
    bad_asf("asf_bad_root_order", _replace_once(asf, "order TX TY TZ RX RY RZ", "order TX TY TZ RX RY RW"),
            message="RW|order", line=_line(asf, "order TX TY TZ"))  # fmt: skip
    bad_asf("asf_no_root", asf.replace(":root\n", ":rootx\n", 1), message="root")
    bad_asf("asf_no_hierarchy", asf[: asf.index(":hierarchy")], message="hierarchy")
    bad_asf("asf_10mb_line", asf.replace("# mocap_interp", "#" + "x" * 10_000_000 + " mocap_interp", 1),
            message="longer|line", line=1)  # fmt: skip
    chain_asf, chain_amc = _chain_files(5000)
    (folder / "chain.amc").write_text(chain_amc)
    add(Case("asf_5000_bone_chain", asf="chain.asf", amc="chain.amc", args=["-N", "0"], code=0,
             blender=False), asf_text=chain_asf)  # fmt: skip
    _sparse(folder / "sparse.asf", 2 << 30)  # 2 GiB
    cases.append(Case("asf_sparse_2gb", asf="sparse.asf", message="too big|bytes"))
    (folder / "dir.asf").mkdir()
    cases.append(Case("asf_directory", asf="dir.asf", message="directory"))
    _mkfifo(folder / "fifo.asf")
    cases.append(Case("asf_fifo", asf="fifo.asf", message="FIFO|pipe|not a regular"))
    (folder / "device.asf").symlink_to("/dev/null")
    cases.append(Case("asf_device", asf="device.asf", message="device|not a regular|empty"))
    cases.append(Case("asf_missing", asf="missing.asf", message="No such file|cannot read"))
    add(Case("asf_cr_only", asf="cr.asf", code=0), asf_text=asf.replace("\n", "\r"))
    add(Case("asf_crlf", asf="crlf.asf", code=0), asf_text=asf.replace("\n", "\r\n"))
    add(Case("asf_utf8_bom", asf="bom.asf", code=0), asf_bytes=b"\xef\xbb\xbf" + asf.encode())

    # --- the motion -----------------------------------------------------------------------------------
    def bad_amc(name, text=None, data=None, **kw):
        add(Case(name, amc=f"{name}.amc", **kw), amc_text=text, amc_bytes=data)

    first_lfemur = _line(amc, "lfemur ")
    bad_amc("amc_empty", "", message="empty")
    bad_amc("amc_binary", data=b"\x00\x01\x02" * 1000, message="binary", line=1)
    bad_amc("amc_utf16", data=amc.encode("utf-16"), message="UTF-16|binary|not a text")
    bad_amc("amc_utf16_le_no_bom", data=amc.encode("utf-16-le"), message="UTF-16|binary|not a text")
    cut = amc.index("\n", amc.index("\n10\n") + 4) + 5  # inside frame 10's first bone line
    bad_amc("amc_truncated_mid_frame", amc[:cut], message="middle of frame 10|frame 10")
    bad_amc("amc_abc", _replace_once(amc, "lfemur -10 6.731768 -5", "lfemur -10 abc -5"),
            message="abc", line=first_lfemur)  # fmt: skip
    bad_amc("amc_nan", _replace_once(amc, "lfemur -10 6.731768 -5", "lfemur -10 nan -5"),
            message="nan|finite", line=first_lfemur)  # fmt: skip
    bad_amc("amc_inf", _replace_once(amc, "lfemur -10 6.731768 -5", "lfemur -10 -inf -5"),
            message="inf|finite", line=first_lfemur)  # fmt: skip
    bad_amc("amc_overflow", _replace_once(amc, "lfemur -10 6.731768 -5", "lfemur -10 1e999 -5"),
            message="finite|1e999", line=first_lfemur)  # fmt: skip
    bad_amc("amc_hex", _replace_once(amc, "lfemur -10 6.731768 -5", "lfemur -10 0x1A -5"),
            message="0x1A|number", line=first_lfemur)  # fmt: skip
    bad_amc("amc_trailing_garbage", _replace_once(amc, "lfemur -10 6.731768 -5", "lfemur -10 6.73x -5"),
            message="6.73x|number", line=first_lfemur)  # fmt: skip
    bad_amc("amc_unknown_bone", _replace_once(amc, "lfemur -10 6.731768 -5", "lfemurx -10 6.731768 -5"),
            message="lfemurx", line=first_lfemur)  # fmt: skip
    bad_amc("amc_duplicate_bone", _replace_once(amc, "ltibia 62.961173\n", "ltibia 62.961173\nltibia 1\n"),
            message="ltibia|twice|duplicate", line=first_lfemur + 2)  # fmt: skip
    bad_amc("amc_too_few_values", _replace_once(amc, "lfemur -10 6.731768 -5", "lfemur -10 6.731768"),
            message="values", line=first_lfemur)  # fmt: skip
    bad_amc("amc_too_many_values", _replace_once(amc, "lfemur -10 6.731768 -5", "lfemur -10 6.7 -5 1"),
            message="values", line=first_lfemur)  # fmt: skip
    bad_amc("amc_out_of_order", _replace_once(amc, "\n3\n", "\n1\n"), message="frame|order|increas")
    bad_amc("amc_frame_not_integer", _replace_once(amc, "\n3\n", "\n3.5\n"), message="3.5|frame")
    bad_amc("amc_no_frames", amc[: amc.index("\n1\n") + 1], message="no frames|frame")
    bad_amc("amc_one_frame", amc[: amc.index("\n2\n") + 1], message="at least 2|1 frame", blender=False)
    long_line = "lfemur -10 6.731768 -5" + " " * 10_000_000
    bad_amc("amc_10mb_line", _replace_once(amc, "lfemur -10 6.731768 -5", long_line),
            message="longer|line", line=first_lfemur)  # fmt: skip
    bad_amc("amc_bone_before_frame", _replace_once(amc, ":DEGREES\n", ":DEGREES\nlfemur 1 2 3\n"),
            message="frame|lfemur", line=_line(amc, ":DEGREES") + 1)  # fmt: skip
    missing = re.sub(r"\nlfemur [^\n]*", "", amc, count=1)
    bad_amc("amc_bone_missing_in_frame", missing, code=0, warning="lfemur", blender=False)
    bad_amc("amc_cr_only", amc.replace("\n", "\r"), code=0, blender=False)
    bad_amc("amc_unknown_keyword", _replace_once(amc, ":DEGREES\n", ":DEGREES\n:SHOUTING\n"), code=0,
            warning="SHOUTING", blender=False)  # fmt: skip
    _sparse(folder / "sparse.amc", 2 << 30)
    cases.append(Case("amc_sparse_2gb", amc="sparse.amc", message="too big|bytes"))
    (folder / "dir.amc").mkdir()
    cases.append(Case("amc_directory", amc="dir.amc", message="directory"))
    _mkfifo(folder / "fifo.amc")
    cases.append(Case("amc_fifo", amc="fifo.amc", message="FIFO|pipe|not a regular"))
    (folder / "device.amc").symlink_to("/dev/null")
    cases.append(Case("amc_device", amc="device.amc", message="device|not a regular|empty"))
    cases.append(Case("amc_missing", amc="missing.amc", message="No such file|cannot read"))
    for name in ("09-run.asf", "09_06-run.amc"):  # a CMU clip (its test skips without ../shared)
        if path is not None and (MOCAP / name).exists():
            (folder / name).write_bytes((MOCAP / name).read_bytes())
    cases.append(Case("amc_of_another_skeleton", asf="09-run.asf", amc="sample.amc",
                      message="bone|rtoes|lhand", shared=True))  # fmt: skip
    cases.append(Case("amc_wrong_skeleton_for_run", asf="sample.asf", amc="09_06-run.amc",
                      message="bone|lthumb|rthumb|lhand", shared=True))  # fmt: skip

    # --- arguments and outputs (no Blender part) ------------------------------------------------------
    def arg(name, args, **kw):
        cases.append(Case(name, args=args, blender=False, **kw))

    arg("n_negative", ["-N", "-1"], message=">= 0")
    arg("n_larger_than_clip", ["-N", "100000"], message="larger than")
    arg("n_not_a_number", ["-N", "ten"], message="invalid int|-N")
    arg("digits_negative", ["--digits", "-1"], message="digits")
    arg("digits_too_many", ["--digits", "100"], message="digits")
    arg("unknown_method", ["--method", "cubic_euler"], message="cubic_euler|invalid choice")
    arg("project_dofs_with_mocapplayer", ["--project-dofs", "--mocapplayer"], message="contradicts")
    arg("output_is_the_amc", ["-o", "{amc}"], message="input")
    arg("output_is_the_asf", ["-o", "{asf}"], message="input")
    (folder / "link.amc").symlink_to("sample.amc")
    arg("output_symlink_to_amc", ["-o", "{dir}/link.amc"], message="input")
    _hard_link(folder / "sample.asf", folder / "hard.asf")
    arg("output_hard_link_to_asf", ["-o", "{dir}/hard.asf"], message="input")
    arg("output_is_a_directory", ["-o", "{dir}"], message="directory")
    arg("output_folder_missing", ["-o", "{dir}/no/such/out.amc"], message="folder")
    base = ["{asf}", "{amc}", "--no-progress"]
    cmd = [
        ("evaluate_frames_outside", ["evaluate", *base, "-N", "5", "--frames", "5000-6000"], "outside"),
        ("evaluate_frames_empty", ["evaluate", *base, "-N", "5", "--frames", "50-10"], "empty frame range"),
        ("evaluate_frames_text", ["evaluate", *base, "-N", "5", "--frames", "abc"], "bad frame range"),
        ("evaluate_odd_files", ["evaluate", "{asf}", "--no-progress"], "pairs"),
        ("evaluate_n_negative", ["evaluate", *base, "-N", "-3"], ">= 0"),
        ("evaluate_csv_is_input", ["evaluate", *base, "-N", "5", "--csv", "{amc}"], "input"),
        ("evaluate_unknown_method", ["evaluate", *base, "--methods", "slerp,nope"], "nope"),
        (
            "report_frames_outside",
            ["report", *base, "--frames", "5000-6000", "--no-blender-baseline", "--out", "{dir}/report"],
            "outside",
        ),  # fmt: skip
        (
            "report_root_frames_zero",
            ["report", *base, "--root-frames", "0-10", "--no-blender-baseline", "--out", "{dir}/report"],
            "outside",
        ),  # fmt: skip
        (
            "report_n_too_large",
            ["report", *base, "-N", "100000", "--no-blender-baseline", "--out", "{dir}/report"],
            "larger than",
        ),  # fmt: skip
    ]
    for name, command, message in cmd:
        cases.append(Case(name, command=command, message=message, blender=False))
    return cases


def _digest(path: Path) -> str | None:
    if path.is_symlink() or not path.is_file() or path.stat().st_size > 100 << 20:
        return "special" if path.exists() or path.is_symlink() else None
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _snapshot(folder: Path) -> dict:
    return {p.name: _digest(p) for p in folder.iterdir()}


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("hostile")
    return folder, build_corpus(folder)


def test_corpus_is_large_enough(corpus):
    _, cases = corpus
    assert len(cases) >= 60 and len({c.name for c in cases}) == len(cases)


def _command(case: Case, folder: Path, out: Path) -> list[str]:
    fill = {"asf": str(folder / case.asf), "amc": str(folder / case.amc), "out": str(out), "dir": str(folder)}
    if case.command is not None:
        return [a.format(**fill) for a in case.command]
    args = [a.format(**fill) for a in case.args]
    tail = [] if "-o" in args else ["-o", str(out)]
    return ["interpolate", fill["asf"], fill["amc"], "-m", "slerp", "-N", "3", *args, *tail]


CASE_NAMES = [c.name for c in build_corpus(None)]


@contextlib.contextmanager
def fifo_feeder(folder: Path, case: Case):
    """For a FIFO case: if a reader opens the FIFO (instead of refusing it), feed it text and close, so
    that a reader that blocks fails the test (wrong message) instead of hanging the session."""
    fifos = [p for p in folder.iterdir() if p.is_fifo()]  # (an importer may look for a FIFO .asf beside)
    stop = threading.Event()

    def feed(path):
        while not stop.is_set():
            try:
                fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK)
            except OSError as exc:
                if exc.errno != errno.ENXIO:  # ENXIO: no reader yet
                    return
                time.sleep(0.05)
                continue
            with contextlib.suppress(OSError):
                os.write(fd, b"fed text\n")
            os.close(fd)

    threads = [threading.Thread(target=feed, args=(f,), daemon=True) for f in fifos]
    for t in threads:
        t.start()
    try:
        yield
    finally:
        stop.set()
        for t in threads:
            t.join(timeout=5)


def _said(message: str, case: Case, folder: Path) -> str:
    """``message`` without the folder and file names (so that ``fifo.amc`` cannot match "FIFO")."""
    for name in (str(folder), case.asf, case.amc):
        message = message.replace(name, "<file>")
    return message


def _case(cases: list[Case], name: str) -> Case:
    case = next(c for c in cases if c.name == name)
    if case.shared:
        need_shared(MOCAP / "09_06-run.amc")
    return case


@pytest.mark.parametrize("name", CASE_NAMES)
def test_cli_refuses_cleanly(corpus, name, tmp_path):
    folder, cases = corpus
    case = _case(cases, name)
    out = tmp_path / "out.amc"
    pre_existing = CASE_NAMES.index(name) % 2 == 0  # half the cases write over an existing file
    if pre_existing:
        out.write_bytes(b"the user's earlier result\n")
    before_inputs, before_out = _snapshot(folder), _digest(out)
    with fifo_feeder(folder, case):
        r = subprocess.run(
            [sys.executable, str(ROOT / "cli.py"), *_command(case, folder, out)],
            capture_output=True, text=True, timeout=TIMEOUT, cwd=tmp_path,
        )  # fmt: skip
    assert "Traceback" not in r.stderr, r.stderr[-2000:]
    assert r.returncode == case.code, r.stderr[-2000:]
    assert _snapshot(folder) == before_inputs  # the inputs are byte-identical
    leftovers = [
        p.name for p in tmp_path.iterdir() if p.name != "out.amc" and not p.name.startswith("report")
    ]
    assert leftovers == []  # no temporary file
    lines = r.stderr.strip().splitlines()
    if case.code == 0:
        assert all(line.startswith("cli.py ") and ": warning: " in line for line in lines), r.stderr
        if case.warning:
            assert any(re.search(case.warning, line) for line in lines), r.stderr
        if case.command is None:
            assert out.is_file() and out.stat().st_size > 0 and _digest(out) != before_out
        return
    errors = [line for line in lines if ": error: " in line]
    assert len(errors) == 1 and errors[0] == lines[-1], r.stderr
    assert all(line.startswith("cli.py ") for line in lines), r.stderr  # no source lines, no usage block
    assert re.search(case.message, _said(errors[0], case, folder), re.IGNORECASE), errors[0]
    if case.line is not None:
        assert f", line {case.line}:" in errors[0], errors[0]
    assert _digest(out) == before_out  # an earlier output intact, or none created
    assert list(folder.glob("*.tmp")) == [] and list(folder.glob(".*.tmp")) == []


# --- the same files through Blender's import -----------------------------------------------------------


def _data_counts(bpy) -> dict:
    names = ("objects", "armatures", "actions", "meshes", "collections")
    return {n: len(getattr(bpy.data, n)) for n in names}


BLENDER_NAMES = [n for n in CASE_NAMES if not n.startswith(("n_", "digits", "unknown", "project", "output",
                                                           "evaluate", "report"))]  # fmt: skip


@pytest.mark.parametrize("name", BLENDER_NAMES)
def test_blender_import_refuses_cleanly(blender, corpus, name):
    bpy, _ext = blender
    folder, cases = corpus
    case = _case(cases, name)
    if not case.blender:
        pytest.skip("a file the importer accepts (or too large for this test's Blender run)")
    before_inputs, before = _snapshot(folder), _data_counts(bpy)
    files = [case.asf, case.amc]
    if case.code == 0:  # an accepted file: it imports
        bpy.ops.import_anim.asf(filepath=str(folder / files[0]), directory=str(folder),
                                files=[{"name": n} for n in files])  # fmt: skip
        assert _data_counts(bpy)["armatures"] == before["armatures"] + 1
        return
    with fifo_feeder(folder, case), pytest.raises(RuntimeError) as err:  # an operator's ERROR report
        bpy.ops.import_anim.asf(filepath=str(folder / files[0]), directory=str(folder),
                                files=[{"name": n} for n in files])  # fmt: skip
    message = str(err.value)
    assert message.startswith("Error:") and "Traceback" not in message, message
    assert re.search(case.message, _said(message, case, folder), re.IGNORECASE), message
    assert _data_counts(bpy) == before  # nothing created
    assert _snapshot(folder) == before_inputs


def test_blender_amc_alone_refuses_cleanly(blender, corpus):
    """The .amc importer (motion onto the active armature, or the .asf beside it) refuses bad motions too."""
    bpy, _ext = blender
    folder, cases = corpus
    bpy.ops.import_anim.asf(filepath=str(folder / "sample.asf"), directory=str(folder),
                            files=[{"name": "sample.asf"}])  # fmt: skip
    before = _data_counts(bpy)
    # (not the CMU clip: alone, it finds its own .asf beside it and imports, as it should)
    refused = [c for c in cases if c.name.startswith("amc_") and c.code == 2 and c.asf == "sample.asf"
               and c.blender and not c.shared]  # fmt: skip
    assert len(refused) > 20
    wrong = []
    for case in refused:
        with fifo_feeder(folder, case):
            try:
                bpy.ops.import_anim.amc(filepath=str(folder / case.amc), directory=str(folder),
                                        files=[{"name": case.amc}])  # fmt: skip
                wrong.append((case.name, "imported"))
            except RuntimeError as err:  # the operator's ERROR report
                if not re.search(case.message, _said(str(err), case, folder), re.IGNORECASE):
                    wrong.append((case.name, str(err)))
        if _data_counts(bpy) != before:
            wrong.append((case.name, "left data behind"))
            break
    assert wrong == [], "\n".join(f"{n}: {m[:160]}" for n, m in wrong)
