"""Decimal numbers of AMC text as float64, all at once: the tuned parser and its plain reference.

:func:`parse_floats` and :func:`parse_floats_plain` take the text and the
offsets of its number tokens and give the same values bit for bit (the
correctly rounded double, as ``float()``) and the same first bad token.  A
token is good when it is a decimal number of the grammar (``[+-]``, digits
with an optional ``.``, an optional exponent) whose value is finite: NaN,
infinities, hex and overflowing exponents (``1e400``) are bad.

The tuned parser reads each token as two 64-bit words (little-endian: the
token's first byte is the word's lowest byte) with SWAR arithmetic, all
tokens of a block at once: the sign, the '.' and the 'e' found by byte
comparison, the integer and fraction parts checked to be ASCII digits (up to
8 each) and turned into integers with three multiply-add steps.  The integer
mantissa m (exact below 2**53) and a decimal exponent e give m * 10**e or
m / 10**-e: for |e| <= 22 the power of ten is exact, so that one rounding
gives the correctly rounded value.  The tokens outside these bounds (longer
than 16 bytes, more than 8 digits on a side, 4-digit exponents, anything
invalid) go through :func:`parse_floats_plain` one by one.
"""

from __future__ import annotations

import re

import numpy as np

__all__ = ["NUMBER", "parse_floats", "parse_floats_plain"]

NUMBER = re.compile(rb"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")


def parse_floats_plain(text: bytes, starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, int]:
    """Values of the tokens ``text[starts[k]:ends[k]]`` by ``float()``, and the first bad index (or -1).

    ``float()`` also reads NaN, infinities and digits with underscores: those are bad here.
    """
    tokens = [text[a:b] for a, b in zip(starts.tolist(), ends.tolist(), strict=True)]
    try:
        values = np.array(list(map(float, tokens)), np.float64).reshape(len(tokens))
        if np.isfinite(values).all() and b"_" not in b"".join(tokens):
            return values, -1
    except ValueError:
        values = np.empty(len(tokens))
    for k, token in enumerate(tokens):  # find the first bad token
        value = float(token) if NUMBER.fullmatch(token) else float("nan")
        if value - value != 0:  # nan or inf
            return values, k
        values[k] = value
    return values, -1


def parse_floats(text: bytes, starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, int]:
    """:func:`parse_floats_plain`, vectorised: the same values bit for bit, the same first bad index."""
    pad = np.frombuffer(text + bytes(32), np.uint8)
    return _numbers(text, pad, np.asarray(starts, np.intp), np.asarray(ends, np.intp))


_U64 = np.uint64
_ONES = _U64(0x0101010101010101)
_LOW7 = _U64(0x7F7F7F7F7F7F7F7F)
_HIGH_NIBBLES = _U64(0xF0F0F0F0F0F0F0F0)
_ASCII_ZEROS = _U64(0x3030303030303030)
_BYTE_MASK = np.array([(1 << (8 * k)) - 1 for k in range(9)], np.uint64)  # the k lowest bytes
_SHIFT_UP = np.array([1 << (8 * k) for k in range(8)] + [0], np.uint64)  # * 256**k: k bytes up
_BYTE_INDEX = _U64(0x0001020304050607)  # (256**k * this) >> 56 == k
_POW10 = 10.0 ** np.arange(23)
_POW10_INT = 10 ** np.arange(9, dtype=np.uint64)
_MAX_TOKEN = 16
_BLOCK = 1 << 14  # tokens per pass of the parser: its ~20 temporaries of 128 KiB stay in cache


def _bytes_equal(words: np.ndarray, byte: int) -> np.ndarray:
    """0x80 in each byte of ``words`` equal to ``byte``, 0 elsewhere (exact: no carry between bytes)."""
    x = words ^ (_ONES * _U64(byte))
    return ~(((x & _LOW7) + _LOW7) | x | _LOW7)


def _first_byte(flags0: np.ndarray, flags1: np.ndarray, default: np.ndarray) -> np.ndarray:
    """Index of the first flagged byte of the 16-byte windows (``flags0`` bytes 0-7, ``flags1`` 8-15)."""

    def lowest(flags):  # the lowest flag alone is 0x80 * 256**k; its k
        alone = flags & (~flags + _U64(1))
        return (((alone >> _U64(7)) * _BYTE_INDEX) >> _U64(56)).astype(np.int64)

    return np.where(flags0 != 0, lowest(flags0), np.where(flags1 != 0, lowest(flags1) + 8, default))


def _all_digits(words: np.ndarray) -> np.ndarray:
    """Whether every byte of ``words`` is an ASCII digit."""
    low = words & ~_HIGH_NIBBLES
    return ((words & _HIGH_NIBBLES) == _ASCII_ZEROS) & (((low + _ONES * _U64(6)) & _HIGH_NIBBLES) == 0)


def _eight_digits(words: np.ndarray) -> np.ndarray:
    """The integer written by 8 ASCII digits (first digit in the lowest byte)."""
    x = words - _ASCII_ZEROS
    x = ((x * _U64(10)) + (x >> _U64(8))) & _U64(0x00FF00FF00FF00FF)
    x = ((x * _U64(100)) + (x >> _U64(16))) & _U64(0x0000FFFF0000FFFF)
    return ((x * _U64(10000)) + (x >> _U64(32))) & _U64(0xFFFFFFFF)


def _numbers(text: bytes, pad: np.ndarray, st: np.ndarray, en: np.ndarray) -> tuple[np.ndarray, int]:
    """Values of the tokens ``text[st:en]`` (``pad``: the bytes plus >= 32 zeros), first bad index or -1.

    In blocks of ``_BLOCK`` tokens, so that the temporaries stay in cache and their memory is
    reused from block to block (whole-clip temporaries would be fresh pages every time).
    """
    n = len(st)
    values = np.empty(n)
    words = np.ndarray((len(pad) - 7,), np.uint64, pad, 0, (1,))  # words[i]: bytes i .. i+7
    for lo in range(0, n, _BLOCK):
        bad = _number_block(
            text, pad, words, st[lo : lo + _BLOCK], en[lo : lo + _BLOCK], values[lo : lo + _BLOCK]
        )
        if bad >= 0:
            return values, lo + bad
    return values, -1


def _number_block(text, pad, words, st, en, out) -> int:
    """:func:`_numbers` on one block, written to ``out``; the first bad index or -1."""
    length = en - st
    w0 = words[st] & _BYTE_MASK[np.minimum(length, 8)]
    w1 = words[st + 8] & _BYTE_MASK[np.clip(length - 8, 0, 8)]
    first = w0 & _U64(0xFF)
    negative = first == ord("-")
    signed = (negative | (first == ord("+"))).astype(np.intp)
    exp_at = _first_byte(
        _bytes_equal(w0 | _ONES * _U64(0x20), ord("e")),
        _bytes_equal(w1 | _ONES * _U64(0x20), ord("e")),
        length,
    )
    dot_at = _first_byte(_bytes_equal(w0, ord(".")), _bytes_equal(w1, ord(".")), exp_at)
    dot_at = np.minimum(dot_at, exp_at)  # a '.' after the 'e' fails the exponent's digits
    n_int = dot_at - signed
    n_frac = np.maximum(exp_at - dot_at - 1, 0)
    fast = (length <= _MAX_TOKEN) & (n_int <= 8) & (n_frac <= 8) & (n_int + n_frac >= 1)
    n_int = np.clip(n_int, 0, 8)
    n_frac = np.minimum(n_frac, 8)
    whole = (words[st + signed] & _BYTE_MASK[n_int]) * _SHIFT_UP[8 - n_int] | (
        _ASCII_ZEROS & _BYTE_MASK[8 - n_int]
    )
    part = (words[st + dot_at + 1] & _BYTE_MASK[n_frac]) * _SHIFT_UP[8 - n_frac] | (
        _ASCII_ZEROS & _BYTE_MASK[8 - n_frac]
    )
    fast &= _all_digits(whole) & _all_digits(part)
    digits = _eight_digits(whole) * _POW10_INT[n_frac] + _eight_digits(part)
    fast &= digits <= _U64(2**53)  # exact as a double
    mantissa = digits.astype(np.float64)
    e10 = -n_frac
    with_e = np.flatnonzero(exp_at < length)
    if len(with_e):
        at = st[with_e] + exp_at[with_e] + 1  # the exponent: [+-]?d{1,3}
        rest = length[with_e] - exp_at[with_e] - 1
        sign = pad[at]
        e_signed = (sign == ord("-")) | (sign == ord("+"))
        n_digits = rest - e_signed
        ok = (n_digits >= 1) & (n_digits <= 3)
        exponent = np.zeros(len(with_e), np.intp)
        for k in range(3):
            digit = pad[at + e_signed + k].astype(np.intp) - 48
            inside = k < n_digits
            ok &= ~inside | ((digit >= 0) & (digit <= 9))
            exponent = np.where(inside, exponent * 10 + digit, exponent)
        e10[with_e] += np.where(sign == ord("-"), -exponent, exponent)
        fast[with_e] &= ok
    fast &= np.abs(e10) <= 22
    e = np.clip(e10, -22, 22)
    np.copyto(
        out, np.where(e >= 0, mantissa * _POW10[np.maximum(e, 0)], mantissa / _POW10[np.maximum(-e, 0)])
    )
    np.negative(out, out=out, where=negative)
    slow = np.flatnonzero(~fast)
    if len(slow):
        values, bad = parse_floats_plain(text, st[slow], en[slow])
        out[slow] = values  # past a bad token: unset values, not used
        if bad >= 0:
            return int(slow[bad])
    return -1
