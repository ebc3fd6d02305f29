"""Segment costs of key reduction: the squared error of the best Bezier segment for every start and length.

A segment from key frame ``a`` to ``a + L`` with its key values on the data
has a residual sum of squares that is a quadratic form in the moments
``M_i = Σ_s s^i v[a + s]`` of its frames (and its key values, and for ALIGNED
handles its key slopes): one small matrix per length (:func:`free_segment_form`,
:func:`aligned_segment_form`), applied to whole arrays of starts and channels.
Two tables are built from them, one per mode of :mod:`interp.reduce`:

* :func:`pose_costs` ``(F, L)``: summed over channels (weighted), by start frame
  (POSES: the same keys on every channel);
* :func:`curve_costs` ``(F, L, C)`` float32: per channel, by end frame (CURVES:
  the Lagrangian DP of :mod:`interp.key_placement` reads it by end).

The segment model is :data:`FREE` (the two inner handles fitted per segment)
or :class:`Aligned` (the capture's slopes at the keys, nothing fitted: the
placement for ALIGNED handles).
"""

from __future__ import annotations

import math

import numpy as np

from ..parallel import workers
from . import bezier


def default_lengths(mode: str, n_frames: int, n_ch: int, target: int | None, max_length=None) -> np.ndarray:
    """The segment lengths :func:`reduce` gives its DP: long enough for the budget, denser for POSES.

    ``target``: poses (POSES) or keyframe points (CURVES), None for a tolerance.
    """
    if max_length is None:
        if mode == "POSES":
            expected = n_frames / target if target else 40.0
            max_length = max(48, 4 * expected)
            if target:  # K keys must be able to cover the clip
                max_length = max(max_length, np.ceil((n_frames - 1) / (target - 1)) + 1)
        else:
            expected = n_frames * n_ch / target if target else 40.0
            max_length = max(128, 8 * expected)
    max_length = int(min(n_frames - 1, max_length))
    if mode == "POSES":
        return candidate_lengths(max_length, dense=20, growth=1.08)
    lengths = candidate_lengths(max_length)
    # Without segments of one or two frames (keys one or two frames apart) the CURVES DP settles three
    # end frames per step, and its budget goes to longer segments, which fit better per key; a channel
    # that needs closer keys gets them from the tolerance's key insertion.
    return lengths[lengths >= 3] if max_length >= 6 else lengths


def candidate_lengths(max_length: int, *, dense: int = 12, growth: float = 1.12) -> np.ndarray:
    """Segment lengths the DP may use: all up to ``dense``, then geometrically up to ``max_length``."""
    lengths = list(range(1, min(dense, max_length) + 1))
    x = float(dense)
    while lengths[-1] < max_length:
        x *= growth
        lengths.append(min(max(int(round(x)), lengths[-1] + 1), max_length))
    return np.asarray(lengths, dtype=np.int64)


def _gram(length: int) -> np.ndarray:
    """``Σ_s B_k(s/L) B_l(s/L)`` over ``s = 0..L`` ``(4, 4)``."""
    b = bezier.basis(np.arange(length + 1) / length)
    return b.T @ b


def handles_fit_exactly(length: int) -> bool:
    """A segment of ``length`` has at most two inner frames: a FREE segment's two handles fit them exactly."""
    return length < 4


def _power_basis(length: int) -> np.ndarray:
    """Bernstein coefficients in powers of ``s`` (``t = s / L``): ``B_k(s/L) = Σ_i c[i, k] s^i``."""
    power = np.array([[1, -3, 3, -1], [0, 3, -6, 3], [0, 0, 3, -3], [0, 0, 0, 1]], dtype=np.float64)
    return power * (1.0 / length) ** np.arange(4)


def free_segment_form(length: int) -> np.ndarray:
    """``H`` ``(6, 6)`` with ``SS = Σ v² + zᵀ H z`` for ``z = (M_0..M_3, v_a, v_b)`` (``length`` ≥ 4).

    ``SS`` is the residual sum of squares over the segment's frames of the
    Bezier from key value ``v_a`` to ``v_b`` (frames ``a .. a + L``) whose two
    inner handle values are fitted by least squares; ``M_i = Σ_s s^i v[a+s]``.
    With ``t = s/L`` the basis sums are ``S_k = Σ_s B_k(t) v = (C M)_k``; the
    residual of the key-only curve is ``Σ v² - 2 v_a S_0 - 2 v_b S_3 + …`` and
    the handles remove ``gᵀ G⁻¹ g``, ``g = (S_1, S_2) - G[1:3, (0, 3)] (v_a, v_b)``.
    Shorter segments are fitted exactly (:func:`handles_fit_exactly`).
    """
    if handles_fit_exactly(length):
        raise ValueError(f"a segment of {length} frames has no residual: its handles fit it exactly")
    g = _gram(length)
    c = _power_basis(length)
    e = np.zeros((6, 6))
    e[4, :4] = e[:4, 4] = -c[0]
    e[5, :4] = e[:4, 5] = -c[3]
    e[4, 4], e[5, 5] = g[0, 0], g[3, 3]
    e[4, 5] = e[5, 4] = g[0, 3]
    d = np.zeros((2, 6))
    d[:, :4] = c[1:3]
    d[:, 4] = -g[1:3, 0]
    d[:, 5] = -g[1:3, 3]
    return e - d.T @ np.linalg.inv(g[1:3, 1:3]) @ d


def aligned_segment_form(length: int) -> np.ndarray:
    """``H`` ``(8, 8)`` with ``SS = Σ v² + zᵀ H z``, ``z = (M_0..M_3, v_a, v_b, m_a, m_b)``.

    The segment of an ALIGNED curve whose key slopes ``m`` (per frame) are
    given: handles ``v_a + m_a L/3`` and ``v_b - m_b L/3``, nothing fitted.
    """
    g = _gram(length)
    c = _power_basis(length)
    third = length / 3.0
    t = np.array([[1, 0, 0, 0], [1, 0, third, 0], [0, 1, 0, -third], [0, 1, 0, 0]], dtype=np.float64)
    h = np.zeros((8, 8))
    h[:4, 4:] = -c.T @ t
    h[4:, :4] = h[:4, 4:].T
    h[4:, 4:] = t.T @ g @ t
    return h


# --- segment models: what ``z`` holds and the form per length ---------------------------------------


class _Free:
    """FREE segments: ``z = (M_0..M_3, v_a, v_b)``, ``SS = Σ v² + zᵀ H z``."""

    rows = 6

    def forms(self, lengths):
        return [None if handles_fit_exactly(int(L)) else free_segment_form(int(L)) for L in lengths]

    def start_rows(self, z, a0, nb):
        pass

    def end_rows(self, z, a1, n):
        pass

    def key_part(self, zn):
        return zn


FREE = _Free()


class Aligned(_Free):
    """ALIGNED segments through the keys with the given ``slopes`` ``(F, C)`` (per frame): ``z`` adds
    ``(m_a, m_b)`` and, the M·M block of ``H`` being zero, ``SS = Σ v² + kᵀ (K z)`` with
    ``k = (v_a, v_b, m_a, m_b)``."""

    rows = 8

    def __init__(self, slopes):
        self.slopes = slopes

    def forms(self, lengths):
        return [aligned_segment_form(int(L))[4:] * np.repeat([2.0, 1.0], 4) for L in lengths]

    def start_rows(self, z, a0, nb):
        z[6, :nb] = self.slopes[a0 : a0 + nb]

    def end_rows(self, z, a1, n):
        z[7, :n] = self.slopes[a1 : a1 + n]

    def key_part(self, zn):
        return zn[4:]


# --- the two tables -----------------------------------------------------------------------------------


class _PoseTable:
    """``(F, L)`` float64 by start: the weighted sum over channels."""

    def __init__(self, n_frames, n_lengths, n_ch):
        self.out = np.full((n_frames, n_lengths), np.inf)

    def at(self, a0, length):
        return a0

    def store(self, i, at, n, hn, k, q, weights, n_ch):
        hn *= k  # the weighted sum over channels first: rows × starts
        rows = hn.shape[0]
        ss = (hn.reshape(rows * n, n_ch) @ weights).reshape(rows, n).sum(axis=0)
        ss += q[:n] @ weights
        self.out[at : at + n, i] = np.maximum(ss, 0.0)


class _CurveTable:
    """``(F, L, C)`` float32 by end frame: per channel."""

    def __init__(self, n_frames, n_lengths, n_ch):
        self.out = np.full((n_frames, n_lengths, n_ch), np.inf, dtype=np.float32)

    def at(self, a0, length):
        return a0 + length

    def store(self, i, at, n, hn, k, q, weights, n_ch):
        ss = np.einsum("ij,ij->j", hn, k).reshape(n, n_ch)
        ss += q[:n]
        np.maximum(ss, 0.0, out=ss)
        ss *= weights
        self.out[at : at + n, i] = ss


def pose_costs(
    values: np.ndarray, lengths: np.ndarray, weights=None, *, segments=FREE, block: int = 192
) -> np.ndarray:
    """``cost[a, l]`` ``(F, L)``: the weighted sum over channels of the best segment from key ``a`` to key
    ``a + lengths[l]``, ``values`` ``(F, C)``, ``weights`` ``(C,)``; infinite where it leaves the clip."""
    return _table(_PoseTable, values, lengths, weights, segments, block)


def curve_costs(
    values: np.ndarray, lengths: np.ndarray, weights=None, *, segments=FREE, block: int = 192
) -> np.ndarray:
    """``cost[b, l, c]`` ``(F, L, C)`` float32: channel ``c``'s (weighted) best segment of
    ``lengths[l]`` frames ending at key ``b``; infinite where it starts before the clip."""
    return _table(_CurveTable, values, lengths, weights, segments, block)


def _table(kind, values, lengths, weights, segments, block: int) -> np.ndarray:
    """The cost table ``kind`` for the segment model ``segments``.

    Each length's costs are one quadratic form of the moments
    ``M_i[a] = Σ_{s≤L} s^i v[a+s]``, for blocks of start frames whose arrays
    stay in cache; no loop over frames or channels.  The moments grow from one
    wanted length to the next by the moments of the frames between
    (:func:`_gap_moments`, re-centred by :func:`_shift_moments`), so lengths
    the table does not want cost nothing.
    """
    v = np.asarray(values, dtype=np.float64)
    v = v - v.mean(axis=0)  # the Bernstein basis sums to 1: residuals do not change, numbers shrink
    n_frames, n_ch = v.shape
    lengths = np.asarray(lengths, dtype=np.int64)
    weights = np.ones(n_ch) if weights is None else np.asarray(weights, dtype=np.float64)
    table = kind(n_frames, len(lengths), n_ch)
    longest = int(lengths.max())
    previous = np.concatenate([[0], lengths[:-1]])
    gaps: dict[int, list[int]] = {}  # gap → the lengths it follows (whose frames x it is needed at)
    for length, before in zip(lengths.tolist(), previous.tolist(), strict=True):
        gaps.setdefault(length - before, []).append(before)
    shifts = {int(L): _shift_moments(int(L)) for L in previous}
    rows, forms = segments.rows, segments.forms(lengths)
    pad = np.zeros((n_frames + block + longest + 1, n_ch))  # zeros past the clip: starts that do not fit
    pad[:n_frames] = v
    pad2 = pad * pad

    def fill(first_blocks):  # the blocks of start frames ``first_blocks``, with buffers of their own
        z = np.empty((rows, block, n_ch))  # M_0..M_3, v_a, v_b (, m_a, m_b)
        q = np.empty((block, n_ch))  # Σ v²
        hz = np.empty((rows, block * n_ch))
        for a0 in first_blocks:
            nb = min(block, n_frames - 1 - a0)  # starts a0 .. a0 + nb - 1 (a segment ends by F - 1)
            window = _gap_moments(pad, pad2, a0, nb, gaps)
            z[:, :nb] = 0.0
            z[0, :nb] = z[4, :nb] = v[a0 : a0 + nb]
            segments.start_rows(z, a0, nb)
            q[:nb] = pad2[a0 : a0 + nb]
            for i, (length, before) in enumerate(zip(lengths.tolist(), previous.tolist(), strict=True)):
                n = min(nb, n_frames - length - a0)  # starts whose segment of this length fits
                if n <= 0:
                    break
                first, moments = window[length - before]
                w = moments[:, before - first : before - first + n]  # frames before+1 .. length
                zm = z[:4, :n].reshape(4, n * n_ch)
                zm += shifts[before] @ w[:4].reshape(4, n * n_ch)
                q[:n] += w[4]
                at = table.at(a0, length)  # where the n segments go in the table
                form = forms[i]
                if form is None:  # at most two inner frames: the two handles fit them exactly
                    table.out[at : at + n, i] = 0.0
                    continue
                z[5, :n] = v[a0 + length : a0 + length + n]
                segments.end_rows(z, a0 + length, n)
                zn = z[:, :n].reshape(rows, n * n_ch)
                hn = hz[: len(form), : n * n_ch]
                np.matmul(form, zn, out=hn)
                table.store(i, at, n, hn, segments.key_part(zn), q, weights, n_ch)

    workers.run(fill, workers.interleaved(range(0, n_frames - 1, block)))
    return table.out


def _gap_moments(v: np.ndarray, v2: np.ndarray, a0: int, nb: int, gaps: dict) -> dict:
    """``{g: (x0, W)}``, ``W[i, x - x0] = Σ_{r=1..g} r^i v[a0 + x + r]`` (``i = 0..3``), ``W[4]``: of ``v²``.

    The moments of the ``g`` frames after frame ``a0 + x``: a length ``L``
    following ``L'`` adds those of the ``L - L'`` frames after ``a + L'``, for
    the ``nb`` starts ``a`` of a block.  ``gaps``: ``{g: [L', …]}``; each ``W``
    covers the frames ``x`` its lengths need (from ``x0 = min L'``).  Small
    powers of ``r``: no cancellation.
    """
    lo = min(min(after) for after in gaps.values())
    span = max(max(after) for after in gaps.values()) + nb - lo
    acc = np.zeros((5, span, v.shape[1]))
    t = np.empty((span, v.shape[1]))
    out = {}
    for r in range(1, max(gaps) + 1):
        # only the frames that gaps of r or more frames are needed at (long gaps follow long lengths)
        s0 = min(min(after) for g, after in gaps.items() if g >= r) - lo
        x = v[a0 + lo + s0 + r : a0 + lo + r + span]
        a, tn = acc[:, s0:], t[: span - s0]
        a[0] += x
        np.multiply(x, float(r), out=tn)
        a[1] += tn
        tn *= r
        a[2] += tn
        tn *= r
        a[3] += tn
        a[4] += v2[a0 + lo + s0 + r : a0 + lo + r + span]
        if r in gaps:
            first, last = min(gaps[r]), max(gaps[r])
            out[r] = first, acc[:, first - lo : last - lo + nb].copy()
    return out


def _shift_moments(offset: int) -> np.ndarray:
    """``S`` ``(4, 4)``: moments about frame ``a + offset`` to moments about ``a``.

    ``(offset + r)^i = Σ_k C(i, k) offset^(i-k) r^k`` (the binomial theorem), so
    ``Σ (offset + r)^i v = Σ_k S[i, k] Σ r^k v``.
    """
    s = np.zeros((4, 4))
    for i in range(4):
        for k in range(i + 1):
            s[i, k] = math.comb(i, k) * float(offset) ** (i - k)
    return s
