"""Vectorised ``'%.{p}g' % x`` for float64 arrays: Python's text byte for byte, as NUL-padded cells.

The AMC writer formats ~300k numbers per clip, and Python's per-number ``%`` formatting is most of the
``cli.py interpolate`` run time. :func:`format_g_cells` writes the text of each value into one row of a
``uint8`` matrix, W = :func:`cell_width` (p) bytes wide, whose NUL (0) bytes are padding (anywhere in
the row): the caller places many such cells in a bigger matrix and drops every NUL with one
``a[a != 0]`` at the end.

Method, all numpy, in blocks of rows that stay in cache: the decimal exponent E comes from the binary
exponent and one comparison, the significand ``m = rint(|x| * 10**(p-1-E))`` from exact powers of ten
(one rounding; two for |x| below 10**(p-23) or from 10**(p+22)), its digits, with a placeholder 0
where the point goes, from 3- and 4-digit group tables as uint64 words, and the point, the '0's up
to the last nonzero digit, the sign and the exponent from one table indexed by (E, digits used, sign).
Rows whose rounding the float64 arithmetic cannot prove (the scaled value within a few ulps of a
half-integer: decimal ties like 0.125 or 2.675), nan, inf, subnormals and |x| outside about 1e±44 are
Python's own ``%`` text.
"""

from __future__ import annotations

import math
import sys
from functools import cache

import numpy as np

__all__ = ["cell_width", "format_g_cells"]

_MAX_PRECISION = 15  # p-digit significands (and the digits with the point slot, p <= 14) exact in float64
_POW10 = np.array([float(10**i) for i in range(23)])  # exact: 10**i is a float64 for i <= 22
_MAX_STEP = 22
_MAX_SCALE = 2 * _MAX_STEP  # |p - 1 - E| beyond this (|x| outside about 1e±44): Python's text
# 10**k = _SCALE_A[k] * _SCALE_B[k] for 0 <= k <= 44: one exact factor up to 22, then two
_SCALE_A = _POW10[np.minimum(np.arange(_MAX_SCALE + 1), _MAX_STEP)]
_SCALE_B = _POW10[np.maximum(np.arange(_MAX_SCALE + 1) - _MAX_STEP, 0)]
_TOLERANCE = np.where(np.arange(_MAX_SCALE + 1) > _MAX_STEP, 2.0**-51, 2.0**-52)  # relative, p >= 13
_E_OFF, _E_ROWS = 50, 115  # table rows for the exponents -50..64 (every row of the fast path)
_BOUNDS = (0, 3, 7, 11, 15, 19, 23)  # digit groups of the text after the sign byte: 3 digits, then 4s
_BLOCK = 1 << 15  # rows per pass: the temporaries stay in cache
_U64 = np.uint64


def _check_precision(precision: int) -> int:
    p = int(precision)
    if p != precision or not 1 <= p <= _MAX_PRECISION:
        raise ValueError(f"precision must be an integer in 1..{_MAX_PRECISION}, got {precision!r}")
    return p


def cell_width(precision: int) -> int:
    """Row width W (bytes) of :func:`format_g_cells`: 16 (p <= 8), 24 (p <= 15).

    The longest text, ``-d.ddde-308``, has p + 7 characters; W is that and one byte more (the last
    byte of every row is NUL: room for the caller's separator), rounded up to whole uint64 words.
    """
    return 8 * ((_check_precision(precision) + 8 + 7) // 8)


def _binade_exponents() -> tuple[np.ndarray, np.ndarray]:
    """By biased binary exponent b (the top bits of a float64): E with 10**E <= 2**(b-1023) < 10**(E+1)
    and float(10**(E+1)) (so E + (|x| >= that) is x's exponent, or x is within an ulp of 10**(E+1) and
    rounds to it); E = 0 for zeros (and subnormals, see _fill), -10**6 for inf and nan."""
    e2 = np.arange(1, 2047) - 1023
    t = e2 * math.log10(2)  # error < 1e-12; exact floor as no t is within 1e-9 of an integer but 0:
    frac = t - np.floor(t)
    assert ((frac > 1e-9) & (frac < 1 - 1e-9) | (e2 == 0)).all()
    e = np.floor(t).astype(np.intp)
    low = np.full(2048, -(10**6), np.intp)
    low[0] = 0
    low[1:2047] = e
    powers = np.array([float(f"1e{j}") for j in range(-400, 400)])  # correctly rounded
    above = np.full(2048, np.inf)
    above[1:2047] = powers[e + 1 + 400]
    return low, above


_E_LOW, _E_ABOVE = _binade_exponents()


class _Tables:
    """Per-precision lookup tables; ``row`` = E + _E_OFF, E the decimal exponent of the rounded value.

    Cell layout (little-endian uint64 words): byte 0 is the sign, bytes 1.. the text: the digits with a
    slot after the integer part (its placeholder digit 0 becomes '.', or is cut with the zeros after the
    last nonzero digit), for 0.000ddd "0", the slot, the zeros and the digits, and for exponent notation
    'e', sign and two digits at bytes p + 2 to p + 5 (three exponent digits only occur in Python's rows).
    """

    def __init__(self, p: int):
        self.p = p
        self.words = fast = (p + 6 + 7) // 8  # words written by the fast path (the cell may have one more)
        self.used = used_count = 8 * fast + 1  # bytes up to the last nonzero digit: 0..8 * fast
        self.k = np.where(_E_LOW > -(10**6), p - 1 - _E_LOW, 10**6)  # k = p - 1 - E (then minus a >= above)
        e = np.arange(_E_ROWS) - _E_OFF
        expo = (e < -4) | (e >= p)
        negfix = ~expo & (e < 0)  # 0.000ddd: the p digits start at text position 1 - E
        dp1 = np.where(expo | negfix, 1, e + 1)  # digits before the point, whose slot is text[dp1]
        self.gp = _POW10[np.where(negfix, p, p - dp1)]  # m = ip * gp + fraction (negfix: ip = 0)

        # added to the digit values: sign, '0' up to the end of the shown digits, '.', exponent
        used = np.arange(used_count)
        end = np.maximum(used[None, :] - 1, dp1[:, None])  # (row, used): text[:end] is shown
        pos = np.arange(8 * fast) - 1  # text position of each byte
        text = np.zeros((_E_ROWS, used_count, 2, 8 * fast), np.uint8)
        digit = (pos >= 0) & (pos < end[:, :, None])
        text[..., :] += (digit * ord("0")).astype(np.uint8)[:, :, None, :]
        dot = (pos == dp1[:, None, None]) & digit
        text -= (dot * 2).astype(np.uint8)[:, :, None, :]  # '0' - 2 == '.' (the digit there is 0)
        text[:, :, 1, 0] = ord("-")
        for i in np.flatnonzero(expo):
            tail = b"e%+03d" % e[i]
            text[i, :, :, p + 2 : p + 2 + len(tail)] = np.frombuffer(tail, np.uint8)
        self.add = np.ascontiguousarray(text.view("<u8").astype(_U64).reshape(-1, fast).T)  # [word, code]

        # digit groups -> their digit values (one per byte, first digit lowest) at the group's bytes
        self.group = []
        for a, b in zip(_BOUNDS, _BOUNDS[1:], strict=False):
            d = np.arange(10 ** (b - a))
            vals = sum((d // 10 ** (b - a - 1 - q) % 10).astype(_U64) << _U64(8 * q) for q in range(b - a))
            self.group.append(((a + 1) // 8, vals << _U64(8 * ((a + 1) % 8))))


@cache
def _tables(p: int) -> _Tables:
    return _Tables(p)


def _scale(a: np.ndarray, k: np.ndarray) -> np.ndarray:
    """a * 10**k for |k| <= 44: one correctly rounded step when |k| <= 22, else two."""
    k1 = np.clip(k, -_MAX_STEP, _MAX_STEP)
    s = a * _POW10[np.maximum(k1, 0)] / _POW10[np.maximum(-k1, 0)]
    k2 = k - k1
    two = k2 != 0
    if two.any():
        s[two] = s[two] * _POW10[np.maximum(k2[two], 0)] / _POW10[np.maximum(-k2[two], 0)]
    return s


def _python_rows(values: np.ndarray, p: int, width: int) -> np.ndarray:
    fmt = f"%.{p}g"  # the reference itself: Python's % formatting
    texts = [(fmt % x).encode("ascii").ljust(width, b"\0") for x in values.tolist()]
    return np.frombuffer(b"".join(texts), np.uint8).reshape(len(texts), width)


def format_g_cells(values: np.ndarray, precision: int) -> np.ndarray:
    """uint8 matrix (len(values), W): row i with its NUL (0) bytes removed is the ASCII of
    ``'%.{precision}g' % values[i]``; W = :func:`cell_width` (precision), 1 <= precision <= 15.

    The last byte of each row is NUL (free for a separator)."""
    p = _check_precision(precision)
    v = np.asarray(values, dtype=np.float64)
    if v.ndim != 1:
        raise ValueError(f"values must be 1-D, got shape {v.shape}")
    tables = _tables(p)
    out = np.zeros((len(v), cell_width(p) // 8), _U64)
    special, slow = [], []
    with np.errstate(all="ignore"):  # the rows left to Python (nan, inf, ...) compute garbage first
        for i in range(0, len(v), _BLOCK):
            sp, sl = _fill(np.ascontiguousarray(v[i : i + _BLOCK]), tables, out[i : i + _BLOCK], False)
            special.append(sp + i)
            slow.append(sl + i)
        if len(v) and len(special := np.concatenate(special)):
            # 0.000ddd rows: a second pass over them only writes their digits
            sub = np.zeros((len(special), out.shape[1]), _U64)
            _, sl = _fill(v[special], tables, sub, True)
            out[special] = sub
            slow.append(special[sl])
    if len(v):
        slow = np.unique(np.concatenate(slow))
        if sys.byteorder == "big":  # the words hold the text little-endian
            out.byteswap(inplace=True)
        if len(slow):
            out.view(np.uint8)[slow] = _python_rows(v[slow], p, 8 * out.shape[1])
    return out.view(np.uint8)


def _int32_parts(x: np.ndarray, digits: int) -> list:
    """x (integers, float64 below 10**15 or int64) written with `digits` digits, cut at the group
    bounds 7 and 15 into int32 parts: [(part, first digit, end digit)]."""
    if digits <= 9:
        return [(x.astype(np.int32), 0, digits)]
    scale = 10 ** (digits - 7)
    if x.dtype.kind == "f":  # x < 10**15: exact quotient's floor (astype truncates) and remainder
        hi = (x / float(scale)).astype(np.int32)
        lo = x - hi.astype(np.float64) * float(scale)
        return [(hi, 0, 7), (lo.astype(np.int32), 7, digits)]
    hi = x // scale
    rest = x - hi * scale
    parts = [(hi.astype(np.int32), 0, 7)]
    if digits > 15:
        mid = rest // 10 ** (digits - 15)
        parts.append((mid.astype(np.int32), 7, 15))
        rest -= mid * 10 ** (digits - 15)
        parts.append((rest.astype(np.int32), 15, digits))
    else:
        parts.append((rest.astype(np.int32), 7, digits))
    return parts


def _digit_words(x: np.ndarray, digits: int, tb: _Tables) -> tuple[list, np.ndarray]:
    """The digit values of the integers x (float64 below 10**15, or int64) written with `digits` digits,
    at text positions 0.. (bytes 1..), as uint64 words (None: no digit there); and twice the number of
    bytes up to the last nonzero digit (the table code's part)."""
    words = [None] * tb.words
    groups = iter(zip(tb.group, _BOUNDS, _BOUNDS[1:], strict=False))
    for part, _, c1 in _int32_parts(x, digits):
        prev = None  # part // 10**(c1 - a), a the group's start
        while True:
            (w, table), a, b = next(groups)
            if b <= c1:
                t = part if b == c1 else part // 10 ** (c1 - b)
                g = t if prev is None else t - prev * 10 ** (b - a)
                prev = t
            else:  # the last digits, zero-padded on the right
                g = part if prev is None else part - prev * 10 ** (c1 - a)
                g *= 10 ** (b - c1)
            d = table.take(g.astype(np.intp), mode="clip")
            if words[w] is None:
                words[w] = d
            else:
                words[w] |= d
            if b >= c1:
                break
    f = None
    for w, d in enumerate(words):
        if d is not None:
            fw = d.view(np.int64).astype(np.float64)
            if w:
                fw *= 2.0 ** (64 * w)
            f = fw if f is None else np.add(f, fw, out=f)
    used = np.frexp(f)[1].astype(np.intp)
    used += 7
    used >>= 3
    used <<= 1
    return words, used


def _fill(v: np.ndarray, tb: _Tables, out: np.ndarray, special: bool) -> tuple[np.ndarray, np.ndarray]:
    """Write the cells of the values v into out (len(v), words) uint64. Returns the 0.000ddd rows, whose
    digits only the second pass (special=True) writes, and the rows left to Python's formatting."""
    p = tb.p
    lo_s, hi_s = _POW10[p - 1], _POW10[p]
    slow = []
    a = np.abs(v)
    bits = a.view(np.int64)
    # zeros: E = 0 and s = m = 0 give "0"; subnormals: Python's text
    subnormal = (bits - 1).view(_U64) < _U64((1 << 52) - 1)
    if subnormal.any():
        slow.append(np.flatnonzero(subnormal))
    # E from the binary exponent: 10**E <= a < 10**(E+1), then k = p - 1 - E
    b = bits >> 52
    k = tb.k.take(b)
    k -= a >= _E_ABOVE.take(b)
    # s = a * 10**k: exact factors, one rounding for 0 <= k <= 22, two up to 44 (|x| down to ~1e-44)
    s = a * _SCALE_A.take(k, mode="clip")
    s *= _SCALE_B.take(k, mode="clip")
    odd = k.view(np.uintp) > _MAX_SCALE  # k < 0 (|x| >= 10**p: a division) or k > 44
    odd = np.flatnonzero(odd) if odd.any() else None
    if odd is not None:
        far = np.abs(k[odd]) > _MAX_SCALE  # also inf, nan
        if far.any():
            slow.append(odd[far])
            a[odd[far]] = 1.0
            k[odd[far]] = p - 1
        s[odd] = _scale(a[odd], k[odd])

    # s is in [10**(p-1), 10**p] up to its rounding; m = rint(s) is the correctly rounded significand
    # unless s may be on the other side of a half-integer than the exact a * 10**k:
    # |s - exact| <= s * 2**-53 after one rounding, s * 2**-52 (and a hair) after two; the tolerances
    # below are twice that (at least)
    m = np.rint(s)
    r = np.subtract(s, m)
    np.abs(r, out=r)  # exact (Sterbenz)
    if p <= 12:  # a constant tolerance, 10**p * 2**-51 <= 4.5e-4: fallbacks stay rare
        ok = r < 0.5 - hi_s * 2.0**-51
    else:  # s * 2**-52 for one rounding, s * 2**-51 for two
        s *= _TOLERANCE.take(k, mode="clip")
        np.subtract(0.5, s, out=s)
        ok = r < s
    if odd is not None:  # two roundings for k < -22; the range, as a safety net
        mo = m[odd]
        ok[odd] &= (r[odd] < 0.5 - mo * 2.0**-50) & (mo >= lo_s) & (mo <= hi_s)
    if not ok.all():
        slow.append(np.flatnonzero(~ok))

    carry = m == hi_s  # 9.99..95 -> 10.0..0: one more exponent
    if carry.any():
        m[carry] = lo_s
        k -= carry
    row = np.subtract(p - 1 + _E_OFF, k, out=k)  # E + _E_OFF

    # the digits of m with a placeholder 0 inserted where the point goes: m2 = m + 9 * ip * g
    g = tb.gp.take(row, mode="clip")
    ip = m / g
    np.floor(ip, out=ip)
    if p <= 14:  # m2 < 10**15: exact in float64
        g *= 9.0
        ip *= g
        words, used = _digit_words(np.add(m, ip, out=ip), p + 1, tb)
    else:
        m2 = m.astype(np.int64) + 9 * ip.astype(np.int64) * g.astype(np.int64)
        words, used = _digit_words(m2, p + 1, tb)
    # 0.000ddd (E = -1..-4): "0", the slot, -1 - E zeros and the p digits, as p + 5 digits (int64)
    negfix = (row - (_E_OFF - 4)).view(np.uintp) < 4
    if special and negfix.any():
        idx = np.flatnonzero(negfix)
        x = m[idx].astype(np.int64) * (10 ** np.arange(4))[row[idx] - (_E_OFF - 4)]  # 10**(3 - zeros)
        nwords, nused = _digit_words(x, p + 5, tb)
        for w, d in enumerate(nwords):
            if d is not None:
                if words[w] is None:
                    words[w] = np.zeros(len(v), _U64)
                words[w][idx] = d
        used[idx] = nused

    code = row * (2 * tb.used)
    code += used
    code -= v.view(np.int64) >> 63  # the sign
    for w in range(tb.words):
        add = tb.add[w].take(code, mode="clip")
        if words[w] is None:
            out[:, w] = add
        else:
            np.add(add, words[w], out=out[:, w])

    rest = np.concatenate(slow) if slow else np.zeros(0, np.intp)
    return np.zeros(0, np.intp) if special else np.flatnonzero(negfix), rest
