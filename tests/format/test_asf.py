"""ASF parser: the CMU skeletons and the grammar variants of the Acclaim spec."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import CMU_CLIPS, MOCAP, need_shared
from texts import MINI_ASF

from mocap_interp.io_asf_amc import AcclaimFormatWarning, asf


# A three-bone skeleton in the CMU layout; other tests edit it line by line.
@pytest.mark.parametrize("clip", CMU_CLIPS, ids=[c[0] for c in CMU_CLIPS])
def test_cmu_skeletons(clip):
    path = need_shared(MOCAP / clip[0])
    sk = asf.read_asf(path)
    assert sk.source == str(path)
    assert sk.units == {"mass": 1.0, "length": 0.45, "angle": "deg"}
    assert sk.root.order == ("tx", "ty", "tz", "rx", "ry", "rz") and sk.root.axis == "XYZ"
    assert len(sk.bones) == 30 and len(sk.bone_names) == 31
    assert "BodyBuilder" in sk.documentation
    assert sk.bones["lhipjoint"].dofs == () and sk.bones["lhipjoint"].parent == "root"
    femur = sk.bones["lfemur"]
    assert femur.dofs == ("rx", "ry", "rz") and femur.axis_order == "XYZ"
    assert femur.limits == [(-160.0, 20.0), (-70.0, 70.0), (-60.0, 70.0)]
    assert femur.parent == "lhipjoint" and femur.children == ["ltibia"]
    assert sk.bones["thorax"].children == ["lowerneck", "lclavicle", "rclavicle"]


@pytest.mark.parametrize("clip", CMU_CLIPS, ids=[c[0] for c in CMU_CLIPS])
def test_cmu_bone_values_match_text(clip):
    """Every bone's id, direction, length, axis and dof equal an independent reading of the text."""
    path = need_shared(MOCAP / clip[0])
    sk = asf.read_asf(path)
    text = path.read_text()
    blocks = text.split(":bonedata")[1].split(":hierarchy")[0].split("begin")[1:]
    assert len(blocks) == len(sk.bones)
    for block in blocks:
        fields = {line.split()[0]: line.split()[1:] for line in block.splitlines() if line.split()}
        bone = sk.bones[fields["name"][0]]
        assert bone.id == int(fields["id"][0])
        assert list(bone.direction) == [float(v) for v in fields["direction"]]
        assert bone.length == float(fields["length"][0])
        assert list(bone.axis) == [float(v) for v in fields["axis"][:3]]
        assert bone.dofs == tuple(fields.get("dof", ()))
        assert len(bone.limits) == len(bone.dofs)


def test_grammar_variants():
    """CRLF, tabs, comments, keyword case, root order, axis order, one-line limits, masses, 'l' dof."""
    text = (
        "# header comment\r\n:VERSION 1.10\r\n:Name\tvariant\r\n:units\r\n  angle rad # only the angle\r\n"
        ":documentation\r\n  keep   this  # verbatim\r\n:ROOT\r\n\tORDER rx ry rz tx ty tz\r\n\tAxis zyx\r\n"
        "\tposition 1 2 3\r\n\torientation 0.1 0.2 0.3\r\n:BoneData\r\n BEGIN\r\n\tID 7\r\n\tNAME a\r\n"
        "\tDIRECTION 1 0 0\r\n\tLENGTH 1e1\r\n\tAXIS 10 20 30 zxy\r\n\tDOF RZ rx l\r\n"
        "\tLIMITS (-1 1) (-2 2)\r\n\t(-inf inf)\r\n\tbodymass 3.5\r\n\tcofmass 0.5\r\n END\r\n"
        " begin\r\n  name b\r\n  direction 0 1 0\r\n  length 2\r\n  axis 0 0 0 XYZ\r\n end\r\n"
        ":Hierarchy\r\n begin\r\n  root a\r\n  a b\r\n end\r\n"
    )
    sk = asf.parse_asf(text, "variant.asf")
    assert (sk.version, sk.name) == ("1.10", "variant")
    assert sk.units == {"mass": 1.0, "length": 1.0, "angle": "rad"} and sk.angle_unit == "rad"
    assert sk.documentation == "  keep   this  # verbatim"
    assert sk.root.order == ("rx", "ry", "rz", "tx", "ty", "tz") and sk.root.axis == "ZYX"
    assert list(sk.root.position) == [1, 2, 3] and list(sk.root.orientation) == [0.1, 0.2, 0.3]
    a = sk.bones["a"]
    assert (a.id, a.length, a.axis_order, a.dofs) == (7, 10.0, "ZXY", ("rz", "rx", "l"))
    assert a.limits == [(-1, 1), (-2, 2), (-np.inf, np.inf)]
    assert (a.bodymass, a.cofmass) == (3.5, 0.5)
    assert sk.bones["b"].id == 2 and sk.bones["b"].dofs == () and sk.bones["b"].parent == "a"
    assert a.children == ["b"]


def test_mini_skeleton():
    sk = asf.parse_asf(MINI_ASF)
    assert sk.name == "mini" and sk.documentation == "   two lines\n   of text"
    assert sk.bone_names == ["root", "hip", "knee", "toe"]
    assert sk.bones["knee"].limits == [(-10.0, 170.0)]


def test_units_subset_keeps_defaults():
    text = MINI_ASF.replace("  mass 1.0\n  length 0.45\n", "")
    assert asf.parse_asf(text).units == {"mass": 1.0, "length": 1.0, "angle": "deg"}


def test_unknown_section_warned_and_skipped():
    text = MINI_ASF.replace(":root", ":extras\n  anything here 1 2 3\n:root")
    with pytest.warns(AcclaimFormatWarning, match=r"mini\.asf, line 11: unknown section ':extras'"):
        sk = asf.parse_asf(text, "mini.asf")
    assert list(sk.bones) == ["hip", "knee", "toe"]


def test_clean_file_gives_no_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        asf.parse_asf(MINI_ASF)


def test_read_asf_latin1_and_bom(tmp_path):
    path = tmp_path / "doc.asf"
    path.write_bytes(b"\xef\xbb\xbf" + MINI_ASF.replace("two lines", "caf\xe9").encode("latin-1"))
    assert "caf\xe9" in asf.read_asf(path).documentation
