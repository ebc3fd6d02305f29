"""Format errors: one test per kind of bad input, each naming file, line and expectation."""

from __future__ import annotations

import os
import random

import numpy as np
import pytest
from conftest import SAMPLES
from texts import MINI_AMC, MINI_ASF

from mocap_interp.io_asf_amc import AcclaimFormatError, AcclaimFormatWarning, amc, asf


def line_of(text: str, fragment: str, *, whole: bool = False) -> int:
    """1-based line of the first line containing (or, ``whole``, being) ``fragment``."""
    lines = enumerate(text.splitlines(), start=1)
    return next(i for i, line in lines if (line == fragment if whole else fragment in line))


def check(err: pytest.ExceptionInfo, path: str, line: int, expected: str, message: str = "") -> None:
    e = err.value
    assert (e.path, e.line) == (path, line)
    assert expected in e.expected and message in e.message
    shown = str(e)
    assert shown.startswith(f"{path}, line {line}: ") and f"expected {e.expected}" in shown


def asf_error(text: str) -> pytest.ExceptionInfo:
    with pytest.raises(AcclaimFormatError) as err:
        asf.parse_asf(text, "bad.asf")
    return err


def amc_error(text: str | bytes) -> pytest.ExceptionInfo:
    with pytest.raises(AcclaimFormatError) as err:
        amc.parse_amc(text, asf.parse_asf(MINI_ASF), "bad.amc")
    return err


def drop_section(text: str, name: str) -> str:
    head, _, rest = text.partition(f":{name}\n")
    tail = rest[rest.index("\n:") + 1 :] if "\n:" in rest else ""
    return head + tail


# -- ASF ------------------------------------------------------------------------------


@pytest.mark.parametrize("section", ["root", "bonedata", "hierarchy"])
def test_missing_section(section):
    text = drop_section(MINI_ASF, section)
    if section == "bonedata":
        text = text.replace("    root hip\n    hip knee\n    knee toe\n", "")
    check(asf_error(text), "bad.asf", len(text.splitlines()), f"a :{section} section", f"missing :{section}")


def test_hierarchy_bone_not_defined():
    text = MINI_ASF.replace("    knee toe\n", "    knee toe ankle\n")
    check(asf_error(text), "bad.asf", line_of(text, "knee toe ankle"), "a bone of :bonedata", "'ankle'")


def test_duplicate_bone():
    text = MINI_ASF.replace("name toe", "name knee")
    check(asf_error(text), "bad.asf", line_of(text, "id 3") + 1, "not used by another bone", "duplicate")


def test_wrong_number_of_values_asf():
    text = MINI_ASF.replace("direction 0 -1 0", "direction 0 -1")
    check(asf_error(text), "bad.asf", line_of(text, "direction 0 -1"), "3 numbers", "wrong number")


def test_wrong_number_of_limits():
    text = MINI_ASF.replace("           (-60.0 70.0)\n", "")
    check(asf_error(text), "bad.asf", line_of(text, "limits (-160"), "3 (min max) pairs", "limits")


def test_non_numeric_value_asf():
    text = MINI_ASF.replace("length 3", "length three")
    check(asf_error(text), "bad.asf", line_of(text, "length three"), "a finite number", "'three'")


def test_cyclic_hierarchy():
    text = MINI_ASF.replace("    root hip\n", "    toe hip\n")
    check(asf_error(text), "bad.asf", line_of(text, "toe hip"), "a tree rooted at root", "cyclic")


def test_disconnected_hierarchy():
    text = MINI_ASF.replace("    knee toe\n", "")
    check(asf_error(text), "bad.asf", line_of(text, "name toe"), "'<parent> toe'", "not reachable from root")


def test_unknown_dof():
    text = MINI_ASF.replace("dof rx\n", "dof rw\n")
    check(asf_error(text), "bad.asf", line_of(text, "dof rw"), "one of rx ry rz", "unknown dof 'rw'")


def test_unknown_axis_order():
    text = MINI_ASF.replace("axis 0 0 20 XYZ", "axis 0 0 20 XYW")
    check(asf_error(text), "bad.asf", line_of(text, "XYW"), "one of XYZ", "unknown axis order")


def test_empty_asf(tmp_path):
    path = tmp_path / "empty.asf"
    path.write_bytes(b"  \n\n")
    with pytest.raises(AcclaimFormatError) as err:
        asf.read_asf(path)
    check(err, str(path), 1, "ASF text", "empty file")


def test_binary_asf(tmp_path):
    path = tmp_path / "garbage.asf"
    path.write_bytes(b":version 1.10\n\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
    with pytest.raises(AcclaimFormatError) as err:
        asf.read_asf(path)
    check(err, str(path), 3, "ASF text", "binary data")


# -- AMC ------------------------------------------------------------------------------


def test_amc_bone_not_in_skeleton():
    text = MINI_AMC.replace("knee 46", "elbow 46")
    check(amc_error(text), "bad.amc", line_of(text, "elbow"), "a bone of", "'elbow' not defined")


def test_wrong_number_of_values_amc():
    text = MINI_AMC.replace("hip 11 21 31", "hip 11 21")
    check(amc_error(text), "bad.amc", line_of(text, "hip 11 21"), "3 values (rx ry rz)", "wrong number")


def test_wrong_number_of_values_3dof():
    text = MINI_AMC.replace(":DEGREES", ":DEGREES\n:FORCE-ALL-JOINTS-BE-3DOF")
    check(amc_error(text), "bad.amc", line_of(text, "knee 45"), "3 values (rx ry rz)", "wrong number")
    text = text.replace("knee 45\n", "knee 45 0 0\n").replace("knee 46\n", "knee 46 0\n")
    check(amc_error(text), "bad.amc", line_of(text, "knee 46 0"), "3 values (rx ry rz)", "wrong number")


def test_non_numeric_value_amc():
    text = MINI_AMC.replace("hip 11 21 31", "hip 11 2l 31")
    check(amc_error(text), "bad.amc", line_of(text, "2l"), "a finite number", "'2l'")


def test_frame_with_no_number_first():
    text = MINI_AMC.replace(":DEGREES\n1\n", ":DEGREES\n")
    check(amc_error(text), "bad.amc", line_of(text, "root 1 2"), "a frame number line", "before any frame")


def test_frame_with_no_number_inside():
    text = MINI_AMC.replace("knee 45\n2\n", "knee 45\n")
    check(
        amc_error(text),
        "bad.amc",
        line_of(text, "root 1.5"),
        "each bone once per frame",
        "frame number missing",
    )


def test_frame_number_not_whole():
    text = MINI_AMC.replace("\n2\n", "\n2.5\n")
    check(
        amc_error(text),
        "bad.amc",
        line_of(text, "2.5", whole=True),
        "a whole frame number",
        "not a whole number",
    )


def test_non_sequential_frames():
    text = MINI_AMC.replace("\n3\n", "\n5\n")
    check(amc_error(text), "bad.amc", line_of(text, "5", whole=True), "frame 3", "non-sequential")


def test_empty_amc():
    check(amc_error(b"\n \n"), "bad.amc", 1, "AMC text", "empty file")


def test_amc_without_frames():
    check(amc_error(":FULLY-SPECIFIED\n:DEGREES\n"), "bad.amc", 2, "a frame number line", "no frames")


def test_binary_amc():
    check(amc_error(b":DEGREES\n1\nroot \x00\x01\x02\xff"), "bad.amc", 3, "AMC text", "binary data")


def test_one_huge_line_amc():
    check(
        amc_error(b":DEGREES\n1\nroot" + b" 0" * 40000 + b"\n"), "bad.amc", 3, "lines shorter than", "longer"
    )


def test_huge_file_amc(tmp_path):
    path = tmp_path / "huge.amc"
    with open(path, "wb") as f:
        f.truncate(amc.MAX_AMC_BYTES + 1)
    with pytest.raises(AcclaimFormatError) as err:
        amc.read_amc(path, asf.parse_asf(MINI_ASF))
    assert err.value.path == str(path) and "at most" in err.value.expected and "too big" in str(err.value)


# -- hostile input: through read_asf / read_amc, files generated into tmp_path --------
# Each case: an AcclaimFormatError naming the file (and the line where there is one), or a
# correct result; never another exception, a hang or NaN values.

SAMPLE_ASF = (SAMPLES / "sample.asf").read_text()
SAMPLE_AMC = (SAMPLES / "sample.amc").read_text()


def sample_skeleton():
    return asf.parse_asf(SAMPLE_ASF, "sample.asf")


def file_error(reader, tmp_path, name: str, content: bytes | str, *args) -> AcclaimFormatError:
    path = tmp_path / name
    path.write_bytes(content.encode() if isinstance(content, str) else content)
    with pytest.raises(AcclaimFormatError) as err:
        reader(path, *args)
    e = err.value
    assert e.path == str(path) and str(e).startswith(f"{path}")
    assert "\n" not in str(e)
    return e


def amc_file_error(tmp_path, content, name="bad.amc") -> AcclaimFormatError:
    return file_error(amc.read_amc, tmp_path, name, content, sample_skeleton())


def asf_file_error(tmp_path, content, name="bad.asf") -> AcclaimFormatError:
    return file_error(asf.read_asf, tmp_path, name, content)


def located(e: AcclaimFormatError, line: int, *fragments: str) -> None:
    assert e.line == line and f", line {line}: " in str(e), str(e)
    for fragment in fragments:
        assert fragment in str(e), (fragment, str(e))


@pytest.mark.parametrize("reader", ["asf", "amc"])
def test_hostile_empty_and_blank(tmp_path, reader):
    error = asf_file_error if reader == "asf" else amc_file_error
    for content in (b"", b" \n\t\n\r\n"):
        located(error(tmp_path, content), 1, "empty file")


@pytest.mark.parametrize("reader", ["asf", "amc"])
def test_hostile_binary_garbage(tmp_path, reader):
    error = asf_file_error if reader == "asf" else amc_file_error
    rng = random.Random(13)
    garbage = bytes(rng.randrange(256) for _ in range(5000))
    e = error(tmp_path, garbage)
    first = min(i for i, b in enumerate(garbage) if b < 9 or 13 < b < 32 or b == 127)
    located(e, garbage[:first].replace(b"\r\n", b"\n").replace(b"\r", b"\n").count(b"\n") + 1, "binary data")


@pytest.mark.parametrize("reader", ["asf", "amc"])
@pytest.mark.parametrize("encoding", ["utf-16", "utf-16-le", "utf-16-be"])
def test_hostile_utf16(tmp_path, reader, encoding):
    text = SAMPLE_ASF if reader == "asf" else SAMPLE_AMC
    error = asf_file_error if reader == "asf" else amc_file_error
    e = error(tmp_path, text.encode(encoding))
    assert e.line == 1 and ("UTF-16" in e.message or "binary data" in e.message), str(e)
    if encoding == "utf-16":  # with its byte-order mark: named as such
        assert "UTF-16 text" in str(e) and "ASCII or UTF-8" in str(e)


@pytest.mark.parametrize("cut", [0.37, 0.5, 0.99])
def test_hostile_truncated_amc(tmp_path, cut):
    data = SAMPLE_AMC.encode()
    at = int(len(data) * cut)
    e = amc_file_error(tmp_path, data[:at])
    frame = data[:at].decode().split("\n")
    number = [ln for ln in frame if ln.isdigit()][-1]
    assert f"file ends in the middle of frame {number}" in e.message, str(e)
    assert e.line == data[:at].count(b"\n") + (not data[:at].endswith(b"\n"))


def test_hostile_truncated_at_a_line_end(tmp_path):
    lines = SAMPLE_AMC.splitlines(keepends=True)
    at = lines.index("300\n") + 5  # frame 300 and four of its bones
    e = amc_file_error(tmp_path, "".join(lines[:at]))
    located(e, at, "file ends in the middle of frame 300", "rfemur")


def test_hostile_truncated_asf(tmp_path):
    text = SAMPLE_ASF[: SAMPLE_ASF.index("    name rfemur")]
    located(asf_file_error(tmp_path, text), len(text.splitlines()), "missing :hierarchy section")


def test_hostile_duplicate_bone_line(tmp_path):
    text = SAMPLE_AMC.replace("rtibia 7.038827\n", "rtibia 7.038827\nrtibia 7.038827\n")
    located(amc_file_error(tmp_path, text), line_of(text, "rtibia 7.038827") + 1, "'rtibia' twice in frame 1")


def test_hostile_unknown_bone(tmp_path):
    text = SAMPLE_AMC.replace("\nrtibia 7.038827\n", "\nrtibiaX 7.038827\n")
    located(amc_file_error(tmp_path, text), line_of(text, "rtibiaX"), "'rtibiaX' not defined")


def test_hostile_missing_bone_warns_and_holds(tmp_path):
    path = tmp_path / "held.amc"
    path.write_text(SAMPLE_AMC.replace("\nrtibia 7.038827\n", "\n"))
    with pytest.warns(AcclaimFormatWarning, match=rf"{path}, line 4: bone 'rtibia' omitted from frame 1"):
        motion = amc.read_amc(path, sample_skeleton())
    assert motion.channels["rtibia"][0, 0] == 0 and np.isfinite(motion.channels["rtibia"]).all()


def test_hostile_bone_absent_from_every_frame_warns(tmp_path):
    path = tmp_path / "absent.amc"
    path.write_text("\n".join(ln for ln in SAMPLE_AMC.split("\n") if not ln.startswith("rwrist ")))
    with pytest.warns(AcclaimFormatWarning, match=r"line 4: bone with dofs in no frame: rwrist"):
        motion = amc.read_amc(path, sample_skeleton())
    assert "rwrist" not in motion.channels


def test_hostile_wrong_number_of_values(tmp_path):
    text = SAMPLE_AMC.replace("\nlfemur -10 6.731768 -5\n", "\nlfemur -10 6.731768\n")
    located(
        amc_file_error(tmp_path, text),
        line_of(text, "lfemur -10 6.731768"),
        "lfemur: 2",
        "3 values (rx ry rz)",
    )


@pytest.mark.parametrize(
    "number", ["nan", "NaN", "inf", "-Infinity", "0x1A", "1e400", "-1e309", "1_0", "abc"]
)
def test_hostile_numbers_amc(tmp_path, number):
    text = SAMPLE_AMC.replace("\nrtibia 7.038827\n", f"\nrtibia {number}\n")
    e = amc_file_error(tmp_path, text)
    located(
        e, line_of(text, f"rtibia {number}"), f"non-numeric value {number!r} for rtibia", "a finite number"
    )


@pytest.mark.parametrize("number", ["nan", "inf", "-inf", "0x10", "1e400", "abc"])
@pytest.mark.parametrize(
    "where",
    ["length 7.4", "direction 0.340136 -0.940376 0", "axis 0 0 20 XYZ", "(-160.0 20.0)", "position 0 0 0"],
)
def test_hostile_numbers_asf(tmp_path, number, where):
    first = where.strip("()").split()[1 if not where.startswith("(") else 0]
    bad = where.replace(first, number, 1)
    text = SAMPLE_ASF.replace(where, bad, 1)
    if where.startswith("(") and number in ("inf", "-inf"):  # a limit may be infinite
        assert asf.parse_asf(text).bones["lfemur"].limits[0][0] == float(number)
        return
    e = asf_file_error(tmp_path, text)
    located(e, line_of(text, bad), f"non-numeric value {number!r}", "a finite number")


@pytest.mark.parametrize(
    ("old", "new", "fragment"),
    [
        ("  mass 1.0", "  mass 0", "not positive"),
        ("direction 0.340136 -0.940376 0", "direction 0 0 0", "zero vector"),
        ("orientation 0 0 0", "orientation 0 0 nan", "non-numeric"),
    ],
)
def test_hostile_other_asf_values(tmp_path, old, new, fragment):
    text = SAMPLE_ASF.replace(old, new, 1)
    located(asf_file_error(tmp_path, text), line_of(text, new), fragment)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("\n3\n", "out-of-order frame number 3 after 4"),
        ("\n4\n", "repeated frame number 4 after 4"),
        ("\n9\n", "non-sequential frame number 9 after 4"),
    ],
)
def test_hostile_frame_numbers(tmp_path, text, fragment):
    bad = SAMPLE_AMC.replace("\n5\n", text, 1)
    located(amc_file_error(tmp_path, bad), line_of(SAMPLE_AMC, "5", whole=True), fragment)


def test_hostile_hierarchy_cycle_and_orphan(tmp_path):
    cycle = SAMPLE_ASF.replace(
        "  root lhipjoint rhipjoint lowerback", "  root rhipjoint lowerback\n  lfoot lhipjoint"
    )
    e = asf_file_error(tmp_path, cycle)
    assert "cyclic hierarchy" in e.message and e.line == line_of(cycle, "lfoot lhipjoint")
    orphan = SAMPLE_ASF.replace("  root lhipjoint rhipjoint lowerback", "  root rhipjoint lowerback")
    located(
        asf_file_error(tmp_path, orphan), line_of(orphan, "name lhipjoint"), "'lhipjoint'", "not reachable"
    )


def test_hostile_duplicate_bone_definition(tmp_path):
    text = SAMPLE_ASF.replace("name rfemur", "name lfemur")
    located(
        asf_file_error(tmp_path, text),
        [i for i, ln in enumerate(text.splitlines(), 1) if "name lfemur" in ln][1],
        "duplicate bone 'lfemur'",
    )


@pytest.mark.parametrize(
    ("old", "new", "fragment"),
    [
        ("dof rx ry rz", "dof rx ry rq", "unknown dof 'rq'"),
        ("dof rx ry rz", "dof rx rx rz", "twice"),
        ("(-160.0 20.0)", "(-160.0 20.0", "malformed limits"),
        ("(-160.0 20.0)", "(-160.0)", "malformed limits"),
        ("axis 0 0 20 XYZ", "axis 0 0 20 XYQ", "unknown axis order"),
        ("axis 0 0 20 XYZ", "axis 0 0 XYZ", "wrong number of values for axis"),
        ("order TX TY TZ RX RY RZ", "order TX TY TZ RX RY RW", "unknown dof"),
    ],
)
def test_hostile_bad_dofs_limits_axis(tmp_path, old, new, fragment):
    text = SAMPLE_ASF.replace(old, new, 1)
    located(asf_file_error(tmp_path, text), line_of(text, new), fragment)


def chain_asf(n: int) -> str:
    blocks = "".join(
        f"  begin\n    id {k}\n    name b{k}\n    direction 0 1 0\n    length 1\n    axis 0 0 0 XYZ\n"
        "    dof rx ry rz\n  end\n"
        for k in range(1, n + 1)
    )
    links = "".join(f"  {'root' if k == 1 else f'b{k - 1}'} b{k}\n" for k in range(1, n + 1))
    head = ":version 1.10\n:name chain\n:units\n  angle deg\n:root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n"
    return (
        head
        + "  position 0 0 0\n  orientation 0 0 0\n:bonedata\n"
        + blocks
        + ":hierarchy\n  begin\n"
        + links
        + "  end\n"
    )


def test_hostile_5000_bone_chain(tmp_path):
    n = 5000
    (tmp_path / "chain.asf").write_text(chain_asf(n))
    sk = asf.read_asf(tmp_path / "chain.asf")
    assert len(sk.bone_names) == n + 1 and sk.bones[f"b{n}"].parent == f"b{n - 1}"
    frames = "".join(
        f"{f}\nroot 0 0 0 0 0 0\n" + "".join(f"b{k} {f} 2 3\n" for k in range(1, n + 1)) for f in (1, 2, 3)
    )
    (tmp_path / "chain.amc").write_text(":DEGREES\n" + frames)
    motion = amc.read_amc(tmp_path / "chain.amc", sk)
    assert motion.n_frames == 3 and motion.channels[f"b{n}"][:, 0].tolist() == [1, 2, 3]
    cycle = chain_asf(n).replace("  b1 b2\n", f"  b{n} b2\n")
    located(
        asf_file_error(tmp_path, cycle),
        line_of(cycle, f"  b{n} b2"),
        "cyclic hierarchy: b3 -> b4",
        "(4999 bones)",
    )


@pytest.mark.parametrize(("reader", "cap"), [("asf", asf.MAX_ASF_BYTES), ("amc", amc.MAX_AMC_BYTES)])
def test_hostile_sparse_2gb_refused_unread(tmp_path, reader, cap, monkeypatch):
    path = tmp_path / f"huge.{reader}"
    with open(path, "wb") as f:
        f.truncate(2 << 30)  # sparse: no disk
    monkeypatch.setattr("builtins.open", lambda *a, **k: pytest.fail("opened a file over the cap"))
    with pytest.raises(AcclaimFormatError) as err:
        asf.read_asf(path) if reader == "asf" else amc.read_amc(path, sample_skeleton())
    assert (
        err.value.path == str(path)
        and f"at most {cap} bytes" in str(err.value)
        and "too big" in str(err.value)
    )


@pytest.mark.parametrize("reader", ["asf", "amc"])
def test_hostile_10mb_single_line(tmp_path, reader):
    error = asf_file_error if reader == "asf" else amc_file_error
    e = error(tmp_path, b":DEGREES\n1\nroot" + b" 0.25" * (2 << 20))
    located(e, 3, "line longer than")


@pytest.mark.parametrize("reader", ["asf", "amc"])
def test_hostile_fifo_device_directory_refused_unopened(tmp_path, reader):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    read = asf.read_asf if reader == "asf" else (lambda p: amc.read_amc(p, sample_skeleton()))
    for path, fragment in (
        (fifo, "not a regular file"),
        ("/dev/zero", "not a regular file"),
        (tmp_path, "directory"),
    ):
        with pytest.raises(AcclaimFormatError, match=fragment) as err:
            read(path)  # a FIFO opened would block here forever
        assert err.value.path == str(path)
    with pytest.raises(AcclaimFormatError, match="cannot read file") as err:
        read(tmp_path / "missing")


@pytest.mark.parametrize("ending", [b"\r", b"\r\n"])
def test_cr_and_crlf_files_of_megabytes_read_as_lf(tmp_path, ending, martial_arts):
    asf_path, amc_path = martial_arts
    sk = asf.read_asf(asf_path)
    data = amc_path.read_bytes()
    assert len(data) > 2 << 20
    path = tmp_path / "cr.amc"
    path.write_bytes(data.replace(b"\n", ending))
    lf, other = amc.read_amc(amc_path, sk), amc.read_amc(path, sk)
    assert other.header == lf.header and np.array_equal(other.frame_numbers, lf.frame_numbers)
    for bone, block in lf.channels.items():
        assert np.array_equal(other.channels[bone], block), bone
    (tmp_path / "cr.asf").write_bytes(asf_path.read_bytes().replace(b"\n", ending))
    assert asf.read_asf(tmp_path / "cr.asf").bones.keys() == sk.bones.keys()


def test_cr_file_errors_count_cr_lines(tmp_path):
    text = SAMPLE_AMC.replace("\nrtibia 7.038827\n", "\nrtibia seven\n")
    e = amc_file_error(tmp_path, text.replace("\n", "\r"))
    assert e.line == line_of(text, "rtibia seven")


def test_first_frame_bones(tmp_path):
    path = tmp_path / "m.amc"
    path.write_bytes(SAMPLE_AMC.replace("\n", "\r").encode())
    assert amc.first_frame_bones(path)[:3] == ["root", "lfemur", "ltibia"]
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    assert amc.first_frame_bones(fifo) is None and amc.first_frame_bones(tmp_path) is None  # never opened
    assert amc.first_frame_bones(tmp_path / "missing") is None
