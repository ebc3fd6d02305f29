"""_numbers: the tuned parser gives parse_floats_plain's values bit for bit and the same first bad token."""

from __future__ import annotations

import random

import numpy as np
import pytest
from conftest import CMU_CLIPS, MOCAP, need_shared
from texts import BAD_SPELLINGS, NUMBER_SPELLINGS

from mocap_interp.io_asf_amc import _numbers
from mocap_interp.io_asf_amc._numbers import parse_floats, parse_floats_plain


def bounds(blob: bytes) -> tuple[np.ndarray, np.ndarray]:
    """Token offsets by an independent split (Python's bytes.split)."""
    starts, ends, pos = [], [], 0
    for token in blob.split():
        pos = blob.index(token, pos)
        starts.append(pos)
        ends.append(pos + len(token))
        pos += len(token)
    return np.array(starts, np.intp), np.array(ends, np.intp)


def both(blob: bytes):
    st, en = bounds(blob)
    fast, plain = parse_floats(blob, st, en), parse_floats_plain(blob, st, en)
    assert fast[1] == plain[1]
    n = len(st) if plain[1] < 0 else plain[1]
    assert np.array_equal(fast[0][:n].view(np.int64), plain[0][:n].view(np.int64))  # bits, -0.0 included
    return plain


def test_spellings_match_float():
    tokens = NUMBER_SPELLINGS + [t.upper() for t in NUMBER_SPELLINGS]
    rng = random.Random(5)
    for _ in range(3000):  # digit strings of every length around the 8-digit word boundaries
        whole = "".join(rng.choices("0123456789", k=rng.randrange(0, 10)))
        frac = "".join(rng.choices("0123456789", k=rng.randrange(0, 10)))
        if not whole + frac:
            continue
        text = rng.choice(["", "-", "+"]) + whole + rng.choice(["."] if frac else ["", "."]) + frac
        tokens.append(text + rng.choice(["", "", f"e{rng.randrange(-30, 30)}", f"E+0{rng.randrange(10)}"]))
    values, bad = both(" ".join(tokens).encode())
    assert bad == -1
    expected = np.array([float(t) for t in tokens])
    assert np.array_equal(values.view(np.int64), expected.view(np.int64))


@pytest.mark.parametrize(
    "spelling", BAD_SPELLINGS + ["NaN", "-inf", "Infinity", "1e400", "-1e309", "1_0", "0x1p3"]
)
def test_bad_spellings_flagged_at_their_index(spelling):
    assert both(f"1 -2.5 {spelling} 3".encode())[1] == 2


def test_random_doubles_round_trip():
    """repr text of random doubles over the whole exponent range, and %.6g / %.10g text."""
    rng = np.random.default_rng(7)
    x = rng.standard_normal(20000) * 10.0 ** rng.integers(-30, 30, 20000)
    texts = [repr(v) for v in x] + [f"{v:.6g}" for v in x] + [f"{v:.10g}" for v in x]
    values, bad = both(" ".join(texts).encode())
    assert bad == -1 and np.array_equal(values[:20000], x)


def test_more_tokens_than_a_block():
    blob = b" ".join(b"%d.%d" % (k, k % 97) for k in range(3 * _numbers._BLOCK + 5))
    values, bad = both(blob + b" x")
    assert bad == 3 * _numbers._BLOCK + 5


@pytest.mark.parametrize("clip", CMU_CLIPS, ids=[c[1] for c in CMU_CLIPS])
def test_cmu_clips_fast_equals_plain(clip):
    """Every number of the shared clips: the same float64 bits both ways, and those of float()."""
    data = need_shared(MOCAP / clip[1]).read_bytes()
    body = data[data.index(b"\n1\n") :]
    numbers = b" ".join(t for t in body.split() if not t[:1].isalpha())
    values, bad = both(numbers)
    assert bad == -1 and len(values) > 5000
    assert np.array_equal(values, [float(t) for t in numbers.split()])
