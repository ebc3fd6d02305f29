"""Fuzzing with mutations of the real CMU files: a parse or AcclaimFormatError, nothing else.

Works on the 135 skeleton and the first 30 frames of 135_06 so that each
example takes milliseconds; the deadline catches a hang or a slow path gone
quadratic.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np
import pytest
from conftest import MOCAP, need_shared
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mocap_interp.io_asf_amc import AcclaimFormatError, AcclaimFormatWarning, Motion, Skeleton, amc, asf

FRAMES = 30
BONES_PER_FRAME = 29  # 135_06: root + 28 bones with dofs
FUZZ = settings(max_examples=80, deadline=1000, suppress_health_check=[HealthCheck.too_slow])


@functools.cache
def clip() -> tuple[str, list[str], int]:
    """ASF text, the AMC lines of the first FRAMES frames, and the header length."""
    asf_text = need_shared(MOCAP / "135-martialArts.asf").read_text()
    lines = need_shared(MOCAP / "135_06-martialArts.amc").read_text().split("\n")
    header = 3
    return asf_text, lines[: header + FRAMES * (BONES_PER_FRAME + 1)], header


@functools.cache
def skeleton() -> Skeleton:
    return asf.parse_asf(clip()[0])


junk = st.text(alphabet="0123456789.-+eE xXa#:()\t", min_size=0, max_size=8)


@st.composite
def mutated(draw, lines: list[str], header: int = 0, frame_lines: int = 0) -> str:
    """``lines`` after 1–3 mutations, joined; sometimes truncated at a random character."""
    lines = list(lines)
    for _ in range(draw(st.integers(1, 3))):
        if not lines:
            break
        i = draw(st.integers(0, len(lines) - 1))
        op = draw(st.sampled_from(["delete", "duplicate", "corrupt", "case", "shuffle", "binary"]))
        if op == "delete":
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, lines[i])
        elif op == "corrupt":
            tokens = lines[i].split() or [""]
            tokens[draw(st.integers(0, len(tokens) - 1))] = draw(junk)
            lines[i] = " ".join(tokens)
        elif op == "case":
            lines[i] = lines[i].swapcase()
        elif op == "shuffle" and frame_lines:
            start = header + (max(i - header, 0) // frame_lines) * frame_lines + 1
            block = lines[start : start + frame_lines - 1]
            lines[start : start + frame_lines - 1] = draw(st.permutations(block))
        elif op == "binary":
            lines[i] = lines[i][: len(lines[i]) // 2] + draw(st.sampled_from(["\x00", "\x07", "\x1b[0m"]))
    text = "\n".join(lines)
    if draw(st.booleans()):
        text = text[: draw(st.integers(0, len(text)))]
    return text


def parse_or_error(parse, *args):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AcclaimFormatWarning)
        try:
            return parse(*args)
        except AcclaimFormatError as e:
            assert e.message and (e.line is None or e.line >= 1)
            return None


@st.composite
def amc_mutation(draw):
    _, lines, header = clip()
    return draw(mutated(lines, header, BONES_PER_FRAME + 1))


@st.composite
def asf_mutation(draw):
    return draw(mutated(clip()[0].split("\n")))


@FUZZ
@given(text=amc_mutation())
def test_mutated_amc_parses_or_raises(text):
    motion = parse_or_error(amc.parse_amc, text, skeleton(), "fuzz.amc")
    if motion is not None:
        assert isinstance(motion, Motion) and motion.n_frames >= 1
        for bone, block in motion.channels.items():
            assert block.shape == (motion.n_frames, len(motion.dofs[bone]))
            assert np.isfinite(block).all()


@FUZZ
@given(text=asf_mutation())
def test_mutated_asf_parses_or_raises(text):
    sk = parse_or_error(asf.parse_asf, text, "fuzz.asf")
    if sk is not None:
        assert isinstance(sk, Skeleton) and set(sk.bone_names) == {"root", *sk.bones}


@FUZZ
@given(data=st.data())
def test_shuffled_bone_lines_give_the_same_motion(data):
    _, lines, header = clip()
    lines = list(lines)
    per_frame = BONES_PER_FRAME + 1
    for frame in data.draw(st.lists(st.integers(0, FRAMES - 1), min_size=1, max_size=5)):
        start = header + frame * per_frame + 1
        lines[start : start + BONES_PER_FRAME] = data.draw(
            st.permutations(lines[start : start + BONES_PER_FRAME])
        )
    shuffled = amc.parse_amc("\n".join(lines), skeleton())
    original = amc.parse_amc("\n".join(clip()[1]), skeleton())
    assert shuffled.bone_names == original.bone_names
    for bone in original.channels:
        assert np.array_equal(shuffled.channels[bone], original.channels[bone])


@FUZZ
@given(blob=st.binary(max_size=2000))
def test_random_bytes_parse_or_raise(blob):
    parse_or_error(amc.parse_amc, blob, skeleton(), "fuzz.amc")
    parse_or_error(asf.parse_asf, blob.decode("latin-1"), "fuzz.asf")


@FUZZ
@given(
    size=st.integers(1, 64),
    endings=st.lists(st.sampled_from([b"\n", b"\r", b"\r\n"]), min_size=1, max_size=40),
)
def test_line_chunks_any_cut_any_ending(size, endings):
    """Whole lines ending in LF, whatever the line endings and wherever the raw chunks are cut."""
    from mocap_interp.io_asf_amc import text_file

    lines = [b"root 1 2 3", b"", b"lfemur -4.5 6 7", b"1"] * 10
    data = b"".join(line + endings[k % len(endings)] for k, line in enumerate(lines))
    chunks = list(text_file.LineChunks(text_file.memory_chunks(data, size), "x.amc", kind="AMC"))
    assert all(c.endswith(b"\n") for c in chunks)
    whole = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")  # (a CR line then an empty LF line is a CRLF)
    assert b"".join(chunks) == whole


def test_small_blocks_read_the_same(monkeypatch):
    """The whole of 135_06 in blocks of a few frames, a shuffled frame among them: the same arrays."""
    sk = skeleton()
    lines = need_shared(MOCAP / "135_06-martialArts.amc").read_text().split("\n")
    regular = amc.parse_amc("\n".join(lines), sk)
    at = lines.index("1500")
    lines[at + 1], lines[at + 5] = lines[at + 5], lines[at + 1]
    monkeypatch.setattr(amc, "_BLOCK_BYTES", 3000)
    small = amc.parse_amc("\n".join(lines), sk)
    assert np.array_equal(small.frame_numbers, regular.frame_numbers)
    for bone, block in regular.channels.items():
        assert np.array_equal(small.channels[bone], block), bone


def test_line_length_limit_exact_wherever_the_line_lies():
    """A line of MAX_LINE_BYTES passes and one byte more is reported with its line, wherever it lies
    among short lines (the check's half-windows start anywhere relative to it)."""
    from mocap_interp.io_asf_amc import text_file

    limit = text_file.MAX_LINE_BYTES
    for before in (0, 1, 7, limit // 2 - 3, limit // 2, limit // 2 + 5, limit - 1, limit + 3):
        head = b"x\n" * (before // 2) + b"y" * (before % 2) + b"\n"  # ``before`` bytes of short lines
        lines_before = head.count(b"\n")
        for extra, too_long in ((0, False), (1, True)):
            data = head + b"a" * (limit + extra) + b"\n" + b"1 2 3\n" * 30000
            chunks = text_file.LineChunks(text_file.memory_chunks(data), "x.amc", kind="AMC")
            if too_long:
                with pytest.raises(AcclaimFormatError, match="line longer than") as err:
                    list(chunks)
                assert err.value.line == lines_before + 1, (before, extra)
            else:
                assert b"".join(chunks) == data, (before, extra)
