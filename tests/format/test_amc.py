"""AMC reader and writer: exact values, 3-DOF files, round trips, bounded reading."""

from __future__ import annotations

import io
import os
import random
import warnings

import numpy as np
import pytest
from conftest import MOCAP, REFERENCE, need_shared
from texts import MINI_AMC, MINI_ASF

from mocap_interp.io_asf_amc import AcclaimFormatError, AcclaimFormatWarning, amc, asf

REFERENCE_METHODS = ["linear_euler", "slerp", "bezier_euler", "bezier_slerp"]


def read_plain(path) -> list[tuple[int, dict[str, list[float]]]]:
    """An independent reading: (frame number, {bone: values}) by plain split and float."""
    frames = []
    with open(path) as f:
        for line in f:
            tokens = line.split()
            if not tokens or tokens[0][0] in "#:":
                continue
            if len(tokens) == 1 and tokens[0].isdigit():
                frames.append((int(tokens[0]), {}))
            else:
                frames[-1][1][tokens[0]] = [float(t) for t in tokens[1:]]
    return frames


def mini():
    return asf.parse_asf(MINI_ASF, "mini.asf")


def test_cmu_clips_equal_the_text(cmu_clip):
    asf_path, amc_path, n_frames = cmu_clip
    sk = asf.read_asf(asf_path)
    motion = amc.read_amc(amc_path, sk)
    plain = read_plain(amc_path)
    assert motion.n_frames == n_frames == len(plain)
    assert list(motion.frame_numbers) == [n for n, _ in plain] == list(range(1, n_frames + 1))
    assert motion.bone_names[0] == "root"
    order = list(sk.bones)
    assert [order.index(b) for b in motion.bone_names[1:]] == sorted(
        order.index(b) for b in motion.bone_names[1:]
    )
    assert set(motion.bone_names) == set(plain[0][1])
    for bone, block in motion.channels.items():
        assert block.dtype == np.float64 and motion.dofs[bone] == sk.dofs_of(bone)
        expected = np.array([values[bone] for _, values in plain])
        assert np.array_equal(block, expected), bone  # bit for bit, signs of zeros included
        assert np.array_equal(np.signbit(block), np.signbit(expected)), bone
    assert motion.header[0].startswith("#!OML:ASF") and motion.fully_specified and not motion.force_3dof
    assert motion.angle_unit == "deg" and motion.frame_rate == 120.0


def test_unwrapped_values_kept(martial_arts):
    motion = amc.read_amc(martial_arts[1], asf.read_asf(martial_arts[0]))
    assert motion.channel("root", "rx").max() > 1250  # CMU root rx reaches 1251°


def test_shuffled_bone_lines_read_the_same(martial_arts):
    """Bones in any order within each frame (the line-by-line path) give the same motion."""
    asf_path, amc_path = martial_arts
    sk = asf.read_asf(asf_path)
    text = amc_path.read_text()
    head, _, body = text.partition("\n1\n")
    frames = ("1\n" + body).split("\n")
    rng = random.Random(3)
    out, k = [], 0
    while k < len(frames) and frames[k]:
        bones = frames[k + 1 : k + 30]
        rng.shuffle(bones)
        out += [frames[k], *bones]
        k += 30
    shuffled = amc.parse_amc(head + "\n" + "\n".join(out) + "\n", sk)
    regular = amc.read_amc(amc_path, sk)
    assert shuffled.bone_names == regular.bone_names
    for bone in regular.channels:
        assert np.array_equal(shuffled.channels[bone], regular.channels[bone])


def test_late_irregular_frame_reads_the_same(martial_arts):
    """A frame far into the file (another chunk of the regular reader) with its lines swapped."""
    asf_path, amc_path = martial_arts
    sk = asf.read_asf(asf_path)
    lines = amc_path.read_text().split("\n")
    at = lines.index("3000")
    lines[at + 1], lines[at + 2] = lines[at + 2], lines[at + 1]
    swapped = amc.parse_amc("\n".join(lines), sk)
    regular = amc.read_amc(amc_path, sk)
    for bone in regular.channels:
        assert np.array_equal(swapped.channels[bone], regular.channels[bone])


def test_frame_omitting_a_bone_holds_previous_values():
    text = MINI_AMC.replace(
        "2\nroot 1.5 2.5 3.5 4.5 5.5 6.5\nhip 11 21 31\n", "2\nroot 1.5 2.5 3.5 4.5 5.5 6.5\n"
    )
    with pytest.warns(AcclaimFormatWarning, match=r"m\.amc, line 8: bone 'hip' omitted from frame 2") as rec:
        motion = amc.parse_amc(text, mini(), "m.amc")
    assert len(rec) == 1
    assert motion.channels["hip"].tolist() == [[10, 20, 30], [10, 20, 30], [12, 22, 32]]


def test_bone_missing_from_first_frames_is_zero_until_it_appears():
    text = MINI_AMC.replace("hip 10 20 30\n", "")
    with pytest.warns(AcclaimFormatWarning):
        motion = amc.parse_amc(text, mini())
    assert motion.channels["hip"][0].tolist() == [0, 0, 0]


def test_header_units_crlf_tabs_comments():
    text = MINI_AMC.replace(":DEGREES", ":radians").replace(" ", "\t").replace("knee 46", "# note\nknee 46")
    motion = amc.parse_amc(text.replace("\n", "\r\n").encode(), mini())
    assert motion.angle_unit == "rad" and motion.header == ["#!OML:ASF\tmini.asf"]
    assert motion.channels["knee"][:, 0].tolist() == [45, 46, 47]
    assert motion.channels["root"][1].tolist() == [1.5, 2.5, 3.5, 4.5, 5.5, 6.5]


def test_frame_rate_option():
    assert amc.parse_amc(MINI_AMC, mini(), frame_rate=60).frame_rate == 60.0


def test_numbers_as_float_parses_them():
    """Every number spelling of the grammar reads as float() reads it, in the vectorised path."""
    spellings = ["0", "-0", "+1", ".5", "-.5e-3", "1.", "1E5", "7.62852e-016", "123456789012345678", "1e-300"]
    spellings += ["0.1", "2.2250738585072014e-308", "9007199254740993", "1e22", "1e23", "-12.5e+02"]
    body = "".join(f"{i + 1}\nroot {v} 0 0 0 0 0\n" for i, v in enumerate(spellings))
    with pytest.warns(AcclaimFormatWarning, match="bones with dofs in no frame: hip, knee"):
        motion = amc.parse_amc(body, mini())
    got = motion.channels["root"][:, 0]
    assert np.array_equal(got, [float(v) for v in spellings])
    assert np.array_equal(np.signbit(got), np.signbit([float(v) for v in spellings]))


@pytest.fixture(scope="module")
def martial_motion():
    asf_path = need_shared(MOCAP / "135-martialArts.asf")
    sk = asf.read_asf(asf_path)
    return sk, amc.read_amc(need_shared(MOCAP / "135_06-martialArts.amc"), sk)


@pytest.mark.parametrize("method", REFERENCE_METHODS)
def test_reference_files_read_with_3dof_rule(martial_motion, method):
    sk, motion = martial_motion
    path = need_shared(REFERENCE / f"135_06-martialArts.{method}.N40.amc")
    ref = amc.read_amc(path, sk)
    assert ref.force_3dof and ref.n_frames == motion.n_frames
    assert ref.dofs["lfoot"] == ("rx", "rz", "ry") and ref.dofs["root"] == sk.root.order
    assert ref.dofs["ltibia"] == ("rx", "ry", "rz")
    plain = read_plain(path)
    for bone, block in ref.channels.items():
        assert np.array_equal(block, [values[bone] for _, values in plain]), bone
    for frame in range(0, motion.n_frames, 41):  # the keys of N = 40
        for bone, block in motion.channels.items():
            n = block.shape[1]
            assert np.array_equal(ref.channels[bone][frame, :n], block[frame]), (frame, bone)
            assert not ref.channels[bone][frame, n:].any(), (frame, bone)


def test_round_trip_exact(cmu_clip, tmp_path):
    asf_path, amc_path, _ = cmu_clip
    sk = asf.read_asf(asf_path)
    motion = amc.read_amc(amc_path, sk)
    out = tmp_path / "out.amc"
    amc.write_amc(out, motion, sk)
    again = amc.read_amc(out, sk)
    assert again.header == motion.header and again.bone_names == motion.bone_names
    assert np.array_equal(again.frame_numbers, motion.frame_numbers)
    for bone in motion.channels:
        assert np.array_equal(again.channels[bone], motion.channels[bone]), bone


def test_round_trip_6_digits_and_3dof(cmu_clip):
    asf_path, amc_path, _ = cmu_clip
    sk = asf.read_asf(asf_path)
    motion = amc.read_amc(amc_path, sk)
    six = amc.parse_amc(amc.format_amc(motion, sk, precision=6), sk)
    three = amc.parse_amc(amc.format_amc(motion, sk, force_3dof=True), sk)
    assert three.force_3dof and not six.force_3dof
    for bone, block in motion.channels.items():
        np.testing.assert_allclose(six.channels[bone], block, rtol=0, atol=1e-6)
        assert np.array_equal(three.channels[bone][:, : block.shape[1]], block)
        assert not three.channels[bone][:, block.shape[1] :].any()
        assert three.dofs[bone][: block.shape[1]] == motion.dofs[bone]
    # 3-DOF back to the ASF dofs: the padding is dropped by name
    back = amc.parse_amc(amc.format_amc(three, sk), sk)
    for bone, block in motion.channels.items():
        assert np.array_equal(back.channels[bone], block)


def test_reference_round_trip_3dof(martial_motion):
    sk, _ = martial_motion
    path = need_shared(REFERENCE / "135_06-martialArts.slerp.N40.amc")
    ref = amc.read_amc(path, sk)
    again = amc.parse_amc(amc.format_amc(ref, sk, force_3dof=True), sk)
    assert again.force_3dof and again.dofs == ref.dofs
    for bone in ref.channels:
        assert np.array_equal(again.channels[bone], ref.channels[bone])


def test_write_to_open_files():
    sk, motion = mini(), amc.parse_amc(MINI_AMC, mini())
    text, binary = io.StringIO(), io.BytesIO()
    amc.write_amc(text, motion, sk)
    amc.write_amc(binary, motion, sk, precision=6)
    assert text.getvalue().startswith("#!OML:ASF mini.asf\n:FULLY-SPECIFIED\n:DEGREES\n1\nroot 1.0 2.0")
    assert binary.getvalue().decode().splitlines()[3:6] == ["1", "root 1 2 3 4 5 6", "hip 10 20 30"]


def test_clean_file_gives_no_warning(martial_arts):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        amc.read_amc(martial_arts[1], asf.read_asf(martial_arts[0]))


def test_huge_sparse_file_rejected_unread(tmp_path):
    path = tmp_path / "huge.amc"
    with open(path, "wb") as f:
        f.truncate(amc.MAX_AMC_BYTES + 1)  # sparse: no disk, no reading
    with pytest.raises(AcclaimFormatError, match="too big") as err:
        amc.read_amc(path, mini())
    assert err.value.path == str(path)


def test_one_line_file_rejected_after_one_chunk(tmp_path, monkeypatch):
    """A file of one endless line is refused while streaming, not read whole."""
    path = tmp_path / "line.amc"
    with open(path, "wb") as f:
        f.write(b":DEGREES\n1\nroot")
        for _ in range(64):
            f.write(b" 1.5" * 65536)  # 16 MiB, one line
    reads = []
    real_open = open

    def counting_open(*args, **kwargs):
        f = real_open(*args, **kwargs)
        real_read = f.read
        f.read = lambda n=-1: reads.append(n) or real_read(n)
        return f

    monkeypatch.setattr("builtins.open", counting_open)
    with pytest.raises(AcclaimFormatError, match="line longer than") as err:
        amc.read_amc(path, mini())
    assert err.value.line == 3 and sum(reads) <= 2 * (1 << 20)
    assert os.path.getsize(path) > 16 * (1 << 20)


def test_sparse_zeros_rejected_as_binary_after_one_chunk(tmp_path):
    path = tmp_path / "zeros.amc"
    with open(path, "wb") as f:
        f.truncate(512 * (1 << 20))
    with pytest.raises(AcclaimFormatError, match="binary data") as err:
        amc.read_amc(path, mini())
    assert err.value.line == 1


@pytest.mark.parametrize("digits", [1, 6, 10, 15])
def test_fits_digits_agrees_with_the_text(digits):
    """fits_digits: yes exactly when %.{digits}g reads back, for usual magnitudes (never a wrong yes)."""
    rng = np.random.default_rng(digits)
    x = rng.uniform(-1, 1, 4000) * 10.0 ** rng.integers(-12, 12, 4000)
    x = np.concatenate((x, [float(f"%.{digits}g" % v) for v in x], [0.0, -0.0, 1e-30, 5e-324, 1e300]))
    fits = amc.fits_digits(x, digits)
    reads_back = np.array([float(f"%.{digits}g" % v) == v for v in x])
    assert not (fits & ~reads_back).any()
    usual = (np.abs(x) >= 10.0 ** (digits - 22)) & (np.abs(x) < 1e12)  # exact powers of ten suffice
    assert np.array_equal(fits[usual], reads_back[usual])
    assert fits[4000:8000][usual[4000:8000]].all() and usual[4000:8000].sum() > 2000  # the rounded half
