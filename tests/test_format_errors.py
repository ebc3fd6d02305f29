"""The error table of issue 3: one test per row, each naming file, line and expectation."""

from __future__ import annotations

import pytest
from test_asf import MINI_AMC, MINI_ASF

from mocap_interp.io_asf_amc import AcclaimFormatError, amc, asf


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
