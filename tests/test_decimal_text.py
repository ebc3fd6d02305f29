"""decimal_text.format_g_cells: every row is Python's ``'%.{p}g' % x``, byte for byte."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mocap_interp.io_asf_amc import decimal_text
from mocap_interp.io_asf_amc.decimal_text import cell_width, format_g_cells

PRECISIONS = range(1, 16)


def python_text(values, p: int) -> list[bytes]:
    fmt = f"%.{p}g"
    return [(fmt % x).encode("ascii") for x in np.asarray(values, np.float64).tolist()]


def assert_python_text(values, p: int) -> np.ndarray:
    """The cells of `values` (NULs removed) are Python's texts: the whole joined byte string, and row by
    row on a mismatch."""
    values = np.asarray(values, np.float64)
    cells = format_g_cells(values, p)
    assert cells.dtype == np.uint8
    assert cells.shape == (len(values), cell_width(p))
    assert not cells[:, -1].any()  # the last byte is free (the AMC writer's separator)
    expected = python_text(values, p)
    joined = np.concatenate([cells, np.full((len(values), 1), ord("|"), np.uint8)], axis=1)
    if joined[joined != 0].tobytes() != b"".join(t + b"|" for t in expected):
        wrong = [
            (x, bytes(row[row != 0]), want)
            for x, row, want in zip(values.tolist(), cells, expected, strict=True)
            if bytes(row[row != 0]) != want
        ]
        pytest.fail(f"p={p}: {len(wrong)} rows differ, e.g. (value, got, Python) {wrong[:5]}")
    return cells


def crafted() -> np.ndarray:
    base = [0.0, 0.5, 2.5, 1e-4, 9.99995e-5, 1e-5, 123456789012345.0, 1e16, 1e22, 1e23, 1e300, 5e-324]
    base += [2.2250738585072014e-308, 2.225073858507201e-308, 1.7976931348623157e308, np.nan, np.inf]
    base += [9.9999999995, 0.99999999995, 9.5, 0.95, 99.5, 0.125, 1.5, 2.5e-3, 0.375, 1.0000000005]
    base += [0.15, 0.25, 0.35, 2.675, 1.005, 12.5, 100.0, 1234567.0, 10.0**15 - 1, 2.0**53, 2.0**63]
    base += [float(i) for i in range(-12, 13)] + [7.0 * 10**j for j in range(-25, 26)]
    for j in range(-40, 50):
        x = 10.0**j
        base += [x, np.nextafter(x, 0), np.nextafter(x, np.inf), 5 * x, 9.5 * x, 9.95 * x, 0.5 * x]
    values = np.array(base)
    return np.concatenate([values, -values])


@pytest.mark.parametrize("p", PRECISIONS)
def test_crafted_values(p):
    assert_python_text(crafted(), p)


def random_values(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    angles = rng.uniform(-360, 360, 6000)
    magnitudes = np.exp(rng.uniform(np.log(1e-20), np.log(1e20), 6000)) * rng.choice([-1.0, 1.0], 6000)
    cmu = np.array(
        [float(f"{x:.6g}") for x in angles[:2000]] + [float(f"{x:.7g}") for x in angles[2000:4000]]
    )
    bits = rng.integers(0, 2**64, 3000, dtype=np.uint64).view(np.float64)  # every exponent, nan, subnormals
    ints = rng.integers(-(10**16), 10**16, 1000).astype(np.float64)
    halves = np.round(angles[:2000] * 8) / 8  # exact binary fractions: 12.5, -0.375, ...
    zeros = np.zeros(200) * rng.choice([-1.0, 1.0], 200)
    wide = np.exp(rng.uniform(np.log(1e-60), np.log(1e60), 2000)) * rng.choice([-1.0, 1.0], 2000)
    subnormals = rng.integers(1, 2**52, 100, dtype=np.int64).view(np.float64)
    small = angles[:3000] * np.array([1e-3, 1e-6])[:, None]  # 0.000ddd and exponent notation
    return np.concatenate([angles, magnitudes, cmu, bits, ints, halves, zeros, wide, subnormals, *small])


@pytest.mark.parametrize("p", PRECISIONS)
def test_random_values(p):
    assert_python_text(random_values(p), p)


def test_values_rounded_to_fewer_digits():
    """Decimals of p + 1 digits (often a decimal tie at p digits) and explicit ties d.dd5e±x."""
    rng = np.random.default_rng(99)
    angles = rng.uniform(-360, 360, 1500)
    for p in PRECISIONS:
        short = np.array([float(f"{x:.{p}e}") for x in angles])  # p + 1 digits: often a tie at p
        tie = np.array([float(f"{x:.{p - 1}e}".replace("e", "5e")) for x in angles])
        assert_python_text(np.concatenate([short, tie]), p)


def test_several_blocks():
    """More rows than one block pass: the second pass and the fallback rows land in their rows."""
    v = random_values(7)
    with np.errstate(over="ignore"):
        v = np.concatenate([v, v[::-1], v * 3.7])
    assert len(v) > 2 * decimal_text._BLOCK
    assert_python_text(v, 10)
    assert_python_text(v, 6)


@settings(deadline=None, max_examples=300)
@given(st.floats(allow_nan=True, allow_infinity=True), st.integers(1, 15))
def test_property_single_value(x, p):
    assert_python_text([x], p)


@settings(deadline=None, max_examples=150)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=40), st.integers(1, 15))
def test_property_small_arrays(xs, p):
    assert_python_text(xs, p)


def test_empty_input():
    for p in (1, 6, 10, 15):
        cells = format_g_cells(np.zeros(0), p)
        assert cells.shape == (0, cell_width(p)) and cells.dtype == np.uint8


@pytest.mark.parametrize("p", [0, 16, -1, 2.5])
def test_precision_out_of_range(p):
    with pytest.raises(ValueError):
        format_g_cells(np.ones(3), p)
    with pytest.raises(ValueError):
        cell_width(p)


def test_values_must_be_1d():
    with pytest.raises(ValueError):
        format_g_cells(np.ones((2, 3)), 6)


def test_cell_width():
    assert [cell_width(p) for p in PRECISIONS] == [16] * 8 + [24] * 7
    extremes = [
        -1.2345678901234567e-308,
        -9.876543210987654e-100,
        -1.2345678901234567e300,
        -0.00012345678901234,
    ]
    for p in PRECISIONS:  # room for the longest texts, -d.ddde-308
        assert cell_width(p) > max(map(len, python_text(extremes, p))) == p + 7 - (p == 1)
        cells = format_g_cells(np.array(extremes + [np.nan, -np.inf, 5e-324, -0.0, 1.5]), p)
        assert not cells[:, -1].any()  # the last byte: always free for a separator


def test_other_inputs():
    v = np.linspace(-3, 3, 101)
    assert_python_text(v[::3], 8)  # strided
    cells = format_g_cells(v.astype(np.float32), 8)  # converted to float64 first
    assert_python_text(v.astype(np.float32).astype(np.float64), 8)
    assert cells.shape == (101, 16)
    assert_python_text([1, -2, 3], 4)  # a list of ints


@pytest.fixture
def fallback_values(monkeypatch):
    """The values each call leaves to Python's formatting."""
    seen = []
    python_rows = decimal_text._python_rows

    def spy(values, p, width):
        seen.extend(values.tolist())
        return python_rows(values, p, width)

    monkeypatch.setattr(decimal_text, "_python_rows", spy)
    return seen


@pytest.mark.parametrize(
    ("x", "p"),
    [(0.15, 1), (0.25, 1), (-0.35, 1), (1.0000000005, 10), (2.675, 3), (1.005, 3), (0.125, 2), (2.5, 1)],
)
def test_near_half_way_goes_to_python(fallback_values, x, p):
    """Decimal ties (0.15, 2.675, 1.0000000005, exact halves like 0.125) scale to s = k + 0.5 or within
    rounding of it: the fast path cannot prove the rounding, Python writes the row."""
    assert_python_text([x, 1.0, x], p)
    assert fallback_values.count(x) == 2


def test_fallback_rows_are_rare_for_angles(fallback_values):
    v = np.random.default_rng(5).uniform(-360, 360, 100_000)
    for p in (6, 10):
        fallback_values.clear()
        assert_python_text(v, p)
        assert len(fallback_values) <= 5  # ~1e-6 expected
    fallback_values.clear()
    assert_python_text([np.nan, np.inf, -np.inf, 5e-324, 1e-300, 1e300], 10)
    assert len(fallback_values) == 6
