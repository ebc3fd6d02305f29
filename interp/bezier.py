"""Blender Bezier F-curves: keys with handles, evaluated as Blender does, and least-squares handle fits.

A curve is a list of keys ``co = (frame, value)`` with ``handle_left`` and
``handle_right`` points ``(frame, value)``, exactly as Blender stores a
``BezTriple``.  Between keys ``k0`` and ``k1`` the curve is the 2-D cubic
Bezier ``(co[k0], handle_right[k0], handle_left[k1], co[k1])``; Blender
(``fcurve_eval_keyframes``) evaluates a frame ``x`` by

* a frame on or before the first key / on or after the last: that key's value
  (constant extrapolation, Blender's default);
* a frame within 1e-4 of a key: the key's value;
* all four values equal (within FLT_EPSILON): that value;
* otherwise each inner handle's x is clamped to the segment
  (``BKE_fcurve_correct_bezpart``: a handle longer in x than the segment is
  shrunk along itself), ``x(t) = x`` is solved for ``t`` in [0, 1] and ``y(t)``
  returned.  After the clamp ``x(t)`` is monotone, so the root is unique.

The fits put the inner handles at 1/3 and 2/3 of each segment in x, which
makes ``x(t)`` linear (``t = (x - x0) / (x1 - x0)``) and every value linear in
the unknowns: FREE (two independent handle values per segment) or ALIGNED
(one slope per key, its two handles collinear with it: C1), with the key
values given or fitted too.  All are one banded least-squares problem per
channel, solved for all channels at once (:func:`solve_banded_spd`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FLT_EPSILON = 1.1920929e-07
KEY_THRESHOLD = 1e-4  # BKE_fcurve_bezt_binarysearch_index_ex's threshold in fcurve_eval_keyframes
HANDLE_TYPES = ("FREE", "ALIGNED")


@dataclass
class BezierCurve:
    """One F-curve of Bezier keys, as Blender stores them (frames increasing)."""

    co: np.ndarray  # (K, 2) key (frame, value)
    handle_left: np.ndarray  # (K, 2)
    handle_right: np.ndarray  # (K, 2)
    handle_type: str = "FREE"  # Blender's handle type of every key: FREE or ALIGNED

    @property
    def n_keys(self) -> int:
        return int(len(self.co))

    @property
    def frames(self) -> np.ndarray:
        return self.co[:, 0]

    def evaluate(self, frames) -> np.ndarray:
        """The curve's values at ``frames`` (any floats), by Blender's rules."""
        return evaluate(self.co, self.handle_left, self.handle_right, frames)

    def to_dict(self, frame_offset: float = 0.0) -> dict:
        """Plain lists (JSON), frames shifted by ``frame_offset``."""
        shift = np.array([frame_offset, 0.0])
        return {
            "handle_type": self.handle_type,
            "co": (self.co + shift).tolist(),
            "handle_left": (self.handle_left + shift).tolist(),
            "handle_right": (self.handle_right + shift).tolist(),
        }


def correct_handles(p0, p1, p2, p3) -> tuple[np.ndarray, np.ndarray]:
    """``BKE_fcurve_correct_bezpart``: inner handles ``p1``, ``p2`` ``(..., 2)`` shortened to the segment."""
    p1 = np.array(p1, dtype=np.float64)
    p2 = np.array(p2, dtype=np.float64)
    length = p3[..., 0] - p0[..., 0]
    h1 = p0 - p1
    h2 = p3 - p2
    len1, len2 = np.abs(h1[..., 0]), np.abs(h2[..., 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        over1 = len1 > length
        fac1 = np.where(over1, length / np.where(over1, len1, 1.0), 1.0)
        over2 = len2 > length
        fac2 = np.where(over2, length / np.where(over2, len2, 1.0), 1.0)
    p1 = np.where(over1[..., None], p0 - fac1[..., None] * h1, p1)
    p2 = np.where(over2[..., None], p3 - fac2[..., None] * h2, p2)
    return p1, p2


def solve_t(x, x0, x1, x2, x3, *, iterations: int = 60) -> np.ndarray:
    """The ``t`` in [0, 1] with ``x(t) = x`` on monotone cubics ``(x0, x1, x2, x3)`` (bisection)."""
    c1 = 3.0 * (x1 - x0)
    c2 = 3.0 * (x0 - 2.0 * x1 + x2)
    c3 = x3 - x0 + 3.0 * (x1 - x2)
    target = x - x0
    lo = np.zeros(np.broadcast(x, x0).shape)
    hi = np.ones_like(lo)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        below = ((c3 * mid + c2) * mid + c1) * mid < target
        lo = np.where(below, mid, lo)
        hi = np.where(below, hi, mid)
    return 0.5 * (lo + hi)


def _thirds(p0x, p1x, p2x, p3x) -> np.ndarray:
    """Whether the inner handles sit at 1/3 and 2/3 of the segment in x (then ``x(t)`` is linear)."""
    length = p3x - p0x
    tol = 1e-9 * np.maximum(np.abs(length), 1.0)
    return (np.abs(p1x - (p0x + length / 3.0)) <= tol) & (np.abs(p2x - (p3x - length / 3.0)) <= tol)


def evaluate(co, handle_left, handle_right, frames) -> np.ndarray:
    """Values of the F-curve ``(co, handle_left, handle_right)`` ``(K, 2)`` at ``frames``, as Blender does."""
    co = np.asarray(co, dtype=np.float64)
    hl = np.asarray(handle_left, dtype=np.float64)
    hr = np.asarray(handle_right, dtype=np.float64)
    x = np.asarray(frames, dtype=np.float64)
    out = np.empty(x.shape)
    if len(co) == 0:
        out[...] = 0.0
        return out
    kx = co[:, 0]
    before = x <= kx[0]
    after = x >= kx[-1]
    out[before] = co[0, 1]
    out[after & ~before] = co[-1, 1]
    inside = ~(before | after)
    if not inside.any():
        return out
    xi = x[inside]
    seg = np.clip(np.searchsorted(kx, xi, side="right") - 1, 0, len(co) - 2)
    p0, p3 = co[seg], co[seg + 1]
    p1, p2 = hr[seg], hl[seg + 1]
    flat = (
        (np.abs(p0[:, 1] - p3[:, 1]) < FLT_EPSILON)
        & (np.abs(p1[:, 1] - p2[:, 1]) < FLT_EPSILON)
        & (np.abs(p2[:, 1] - p3[:, 1]) < FLT_EPSILON)
    )
    p1, p2 = correct_handles(p0, p1, p2, p3)
    linear = _thirds(p0[:, 0], p1[:, 0], p2[:, 0], p3[:, 0])
    t = np.empty(len(xi))
    t[linear] = (xi[linear] - p0[linear, 0]) / (p3[linear, 0] - p0[linear, 0])
    general = ~linear
    if general.any():
        t[general] = solve_t(xi[general], p0[general, 0], p1[general, 0], p2[general, 0], p3[general, 0])
    y = _bernstein(t, p0[:, 1], p1[:, 1], p2[:, 1], p3[:, 1])
    y = np.where(flat, p0[:, 1], y)
    on_key = np.abs(kx[seg + 1] - xi) < KEY_THRESHOLD
    y = np.where(on_key, p3[:, 1], y)
    on_key = np.abs(kx[seg] - xi) < KEY_THRESHOLD
    out[inside] = np.where(on_key, p0[:, 1], y)
    return out


def _bernstein(t, y0, y1, y2, y3):
    s = 1.0 - t
    return s * s * s * y0 + 3.0 * s * s * t * y1 + 3.0 * s * t * t * y2 + t * t * t * y3


def basis(t) -> np.ndarray:
    """The cubic Bernstein basis ``(..., 4)`` at ``t``."""
    t = np.asarray(t, dtype=np.float64)
    s = 1.0 - t
    return np.stack((s * s * s, 3.0 * s * s * t, 3.0 * s * t * t, t * t * t), axis=-1)


# --- least-squares fits ------------------------------------------------------------------


def solve_banded_spd(band: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve ``A x = rhs`` for a batch of symmetric positive definite banded matrices.

    ``band[b, i, d] = A[b, i, i - d]`` (lower band, ``d = 0..w``), ``rhs`` ``(B, n)``
    or ``(B, n, R)``.  Banded ``L D Lᵀ`` (Cholesky without square roots; no
    pivoting: SPD), then the two triangular sweeps: loops over the ``n`` rows,
    each step whole ``(B,)`` arrays of the batch, ``O(n w²)`` work per matrix.
    Row ``i`` keeps ``U[d] = L[i, i-d] D[i-d]`` while it is factored:
    ``U[d] = A[i, i-d] - Σ_{e>d} U[e] L[i-d, i-e]`` and ``D[i] = A[i, i] - Σ_d U[d] L[i, i-d]``.
    """
    band = np.asarray(band, dtype=np.float64)
    batch, n, w1 = band.shape
    w = w1 - 1
    rhs = np.asarray(rhs, dtype=np.float64)
    vector = rhs.ndim == 2
    y = np.ascontiguousarray((rhs[..., None] if vector else rhs).transpose(1, 2, 0))  # (n, R, B)
    cols = np.ascontiguousarray(band.transpose(1, 2, 0))  # (n, w + 1, B): row i's band, batch last
    low = np.zeros((n, w1, batch))  # low[i, d] = L[i, i - d] (d >= 1)
    diag = np.empty((n, batch))
    for i in range(n):
        top = min(i, w)
        row, li = cols[i], low[i]
        u = [None] * (top + 1)
        for d in range(top, 0, -1):  # from the farthest column in: U[e > d] are known
            acc = row[d].copy()
            for e in range(d + 1, top + 1):
                acc -= u[e] * low[i - d, e - d]
            u[d] = acc
            np.divide(acc, diag[i - d], out=li[d])
        dd = row[0].copy()
        for d in range(1, top + 1):
            dd -= u[d] * li[d]
        diag[i] = dd
    for i in range(1, n):  # L z = y: y[i] -= Σ_d L[i, i-d] y[i-d]
        top = min(i, w)
        y[i] -= (low[i, top:0:-1, None] * y[i - top : i]).sum(axis=0)
    y /= diag[:, None, :]  # D
    column = np.zeros_like(low)  # column[i, d] = L[i + d, i]: row i of Lᵀ
    for d in range(1, min(w1, n)):
        column[: n - d, d] = low[d:, d]
    for i in range(n - 2, -1, -1):  # Lᵀ x = z
        top = min(n - 1 - i, w)
        y[i] -= (column[i, 1 : top + 1, None] * y[i + 1 : i + top + 1]).sum(axis=0)
    x = y.transpose(2, 0, 1)
    return x[..., 0] if vector else x


@dataclass
class Fit:
    """Fitted key values and inner handle values of curves sharing the channel axis."""

    values: list[np.ndarray]  # per channel (K_c,) key values
    right: list[np.ndarray]  # per channel (K_c - 1,) right handle value of each key but the last
    left: list[np.ndarray]  # per channel (K_c - 1,) left handle value of each key but the first


def _segments_of(keys: np.ndarray, n_frames: int):
    """Per frame of [keys[0], keys[-1]]: its segment, ``t`` and the segment's length."""
    frames = np.arange(keys[0], keys[-1] + 1)
    seg = np.clip(np.searchsorted(keys, frames, side="right") - 1, 0, len(keys) - 2)
    length = (keys[seg + 1] - keys[seg]).astype(np.float64)
    t = (frames - keys[seg]) / length
    return frames, seg, t, length


class _Unknowns:
    """What a fit solves for, per channel: how many unknowns, the design columns of each frame, the band
    width of the normal matrix, the curve back from a solution and the straight line (the ridge's
    target).  One subclass per (handle type, key values fitted or given)."""

    width = 1  # the normal matrix's bandwidth above the diagonal

    def count(self, k: int) -> int:
        raise NotImplementedError

    def columns(self, b, length, seg, y, va, vb):
        """``(cols (n, m), first unknown of each frame (n,), y minus what the given values explain)``."""
        raise NotImplementedError

    def curve(self, u, data_keys, seg_len):
        """``(values, right, left)`` of one channel from its solution ``u``."""
        raise NotImplementedError

    def straight_line(self, v, keys):
        raise NotImplementedError

    def end_unknowns(self, n: int, end: int) -> dict:
        """``{index: "value" | "slope"}``: the unknowns of the first (``end`` 0) or last (1) key, of ``n``."""
        return {}


def _thirds_of_line(v):
    return v[:-1] + (v[1:] - v[:-1]) / 3.0, v[1:] - (v[1:] - v[:-1]) / 3.0


class _FreeFitted(_Unknowns):
    """FREE, key values fitted: ``[v0, r0, l1, v1, r1, l2, …]``."""

    width = 3

    def count(self, k):
        return 3 * k - 2

    def columns(self, b, length, seg, y, va, vb):
        return b, 3 * seg, y

    def curve(self, u, data_keys, seg_len):
        return u[0::3], u[1::3], u[2::3]

    def end_unknowns(self, n, end):
        return {(0, n - 1)[end]: "value"}

    def straight_line(self, v, keys):
        r, lft = _thirds_of_line(v)
        out = np.empty(3 * len(v) - 2)
        out[0::3], out[1::3], out[2::3] = v, r, lft
        return out


class _FreeHandles(_Unknowns):
    """FREE, key values given: ``[r0, l1, r1, l2, …]``."""

    def count(self, k):
        return 2 * (k - 1)

    def columns(self, b, length, seg, y, va, vb):
        return b[:, 1:3], 2 * seg, y - b[:, :1] * va - b[:, 3:] * vb

    def curve(self, u, data_keys, seg_len):
        return data_keys.copy(), u[0::2], u[1::2]

    def straight_line(self, v, keys):
        return np.stack(_thirds_of_line(v), -1).ravel()


def _aligned_curve(v, slope, seg_len):
    return v, v[:-1] + slope[:-1] * seg_len / 3.0, v[1:] - slope[1:] * seg_len / 3.0


def _key_slopes(v, keys):
    return np.gradient(v, keys) if len(v) > 1 else np.zeros(1)


class _AlignedFitted(_Unknowns):
    """ALIGNED, key values fitted: ``[v0, m0, v1, m1, …]`` (values and slopes per frame)."""

    width = 3

    def count(self, k):
        return 2 * k

    def columns(self, b, length, seg, y, va, vb):
        third = length / 3.0
        cols = np.stack((b[:, 0] + b[:, 1], b[:, 1] * third, b[:, 2] + b[:, 3], -b[:, 2] * third), -1)
        return cols, 2 * seg, y

    def curve(self, u, data_keys, seg_len):
        return _aligned_curve(u[0::2], u[1::2], seg_len)

    def end_unknowns(self, n, end):
        return {0: "value", 1: "slope"} if end == 0 else {n - 2: "value", n - 1: "slope"}

    def straight_line(self, v, keys):
        return np.stack((v, _key_slopes(v, keys)), -1).ravel()


class _AlignedSlopes(_Unknowns):
    """ALIGNED, key values given: ``[m0, m1, …]``."""

    def count(self, k):
        return k

    def columns(self, b, length, seg, y, va, vb):
        third = length / 3.0
        cols = np.stack((b[:, 1] * third, -b[:, 2] * third), -1)
        return cols, seg, y - (b[:, :1] + b[:, 1:2]) * va - (b[:, 2:3] + b[:, 3:]) * vb

    def curve(self, u, data_keys, seg_len):
        return _aligned_curve(data_keys.copy(), u, seg_len)

    def end_unknowns(self, n, end):
        return {(0, n - 1)[end]: "slope"}

    def straight_line(self, v, keys):
        return _key_slopes(v, keys)


_UNKNOWNS = {
    ("FREE", True): _FreeFitted(),
    ("FREE", False): _FreeHandles(),
    ("ALIGNED", True): _AlignedFitted(),
    ("ALIGNED", False): _AlignedSlopes(),
}


def fit(
    data: np.ndarray,
    keys_per_channel: list[np.ndarray],
    *,
    handles: str = "FREE",
    fit_values: bool = True,
    ridge: float = 1e-9,
    pinned_ends: tuple = (None, None),
) -> Fit:
    """Least-squares key values and handle values of every channel, handle x at 1/3 and 2/3.

    ``data`` ``(F, C)``: the values at frames ``0..F-1``; ``keys_per_channel[c]``:
    increasing key frames of channel ``c`` (first 0, last F-1, at least two).
    Minimises the sum of squared differences over every frame, per channel.
    FREE: unknowns ``[v0, r0, l1, v1, r1, l2, …]`` (key values, right/left
    handle values); ALIGNED: ``[v0, m0, v1, m1, …]`` (values and slopes per
    frame).  Without ``fit_values`` the key values are the data's.  A tiny
    ``ridge`` pulls unknowns no frame determines (segments of 1-2 frames)
    towards the straight line between their keys.  ``pinned_ends`` ``(first, last)``: at an end given
    as slopes ``(C,)`` (per frame) rather than None, every channel's key value is the data's and an
    ALIGNED key's slope the given one (where two fits meet: their curves join on one value and line).
    """
    handles = handles.upper()
    if handles not in HANDLE_TYPES:
        raise ValueError(f"handles must be one of {HANDLE_TYPES}, not {handles!r}")
    unknowns = _UNKNOWNS[handles, bool(fit_values)]
    data = np.asarray(data, dtype=np.float64)
    n_frames, n_ch = data.shape
    n_unknown = [unknowns.count(len(keys)) for keys in keys_per_channel]
    n_max = max(n_unknown)
    band = np.zeros((n_ch, n_max, unknowns.width + 1))
    rhs = np.zeros((n_ch, n_max))
    prior = np.zeros((n_ch, n_max))  # the straight-line value of each unknown (the ridge's target)
    for keys, cs in _groups(keys_per_channel):  # channels keyed on the same frames share their matrix
        frames, seg, t, length = _segments_of(keys, n_frames)
        y = data[frames[:, None], cs]  # (n, g)
        va, vb = data[keys[seg][:, None], cs], data[keys[seg + 1][:, None], cs]
        cols, start, y = unknowns.columns(basis(t), length, seg, y, va, vb)
        m = cols.shape[1]
        n = n_unknown[cs[0]]
        first = np.flatnonzero(np.diff(start, prepend=-1))  # start is nondecreasing: runs of one segment
        for p in range(m):
            idx = start + p
            if len(cs) == 1:
                rhs[cs[0], :n] += np.bincount(idx, cols[:, p] * y[:, 0], minlength=n)[:n]
            else:
                rhs[cs[:, None], idx[first]] += np.add.reduceat(cols[:, p, None] * y, first, axis=0).T
            for q in range(p + 1):
                band[cs, :n, p - q] += np.bincount(idx, cols[:, p] * cols[:, q], minlength=n)[:n]
        for c in cs:
            prior[c, :n] = unknowns.straight_line(data[keys, c], keys)
        band[cs, n:, 0] = 1.0  # padding: identity rows
    scale = np.maximum(band[:, :, 0].max(axis=1, keepdims=True), 1.0)
    band[:, :, 0] += ridge * scale
    rhs += ridge * scale * prior
    for end, slopes in enumerate(pinned_ends):
        if slopes is None:
            continue
        for c, keys in enumerate(keys_per_channel):
            given = {"value": data[keys[-end], c], "slope": slopes[c]}
            pins = unknowns.end_unknowns(n_unknown[c], end).items()
            _pin(band[c], rhs[c], {j: given[kind] for j, kind in pins})
    x = solve_banded_spd(band, rhs)
    values, right, left = [], [], []
    for c, keys in enumerate(keys_per_channel):
        keys = np.asarray(keys, dtype=np.int64)
        v, r, lft = unknowns.curve(x[c, : n_unknown[c]], data[keys, c], np.diff(keys).astype(np.float64))
        values.append(v)
        right.append(r)
        left.append(lft)
    return Fit(values, right, left)


def _pin(band: np.ndarray, rhs: np.ndarray, pins: dict) -> None:
    """Fix unknowns of one banded system ``(band (n, w + 1), rhs (n,))`` in place: ``{index: value}``.

    Their columns move to the right-hand side and their rows become identity rows, so that the
    solution holds exactly those values and the others are the least squares given them.
    """
    n, w1 = band.shape
    for j, x in pins.items():
        for d in range(1, w1):
            if j + d < n:
                rhs[j + d] -= band[j + d, d] * x  # A[j + d, j]
            if j - d >= 0:
                rhs[j - d] -= band[j, d] * x  # A[j, j - d]
    for j, x in pins.items():
        band[j, 1:] = 0.0
        for d in range(1, min(w1, n - j)):
            band[j + d, d] = 0.0
        band[j, 0], rhs[j] = 1.0, x


def _groups(keys_per_channel):
    """``(keys, channels)`` for each distinct key array, channels an index array (in first-seen order)."""
    groups: dict = {}
    for c, keys in enumerate(keys_per_channel):
        keys = np.asarray(keys, dtype=np.int64)
        groups.setdefault(keys.tobytes(), (keys, []))[1].append(c)
    return [(keys, np.asarray(cs)) for keys, cs in groups.values()]


def curves_from_fit(
    keys_per_channel: list[np.ndarray], fitted: Fit, handles: str = "FREE"
) -> list[BezierCurve]:
    """Blender keys (frame, value) with handles at 1/3 and 2/3 of their segments; outer handles mirrored."""
    handles = handles.upper()
    out = []
    for keys, v, r, lft in zip(keys_per_channel, fitted.values, fitted.right, fitted.left, strict=True):
        x = np.asarray(keys, dtype=np.float64)
        third = np.diff(x) / 3.0
        co = np.stack((x, v), -1)
        hr = np.empty_like(co)
        hl = np.empty_like(co)
        hr[:-1, 0], hr[:-1, 1] = x[:-1] + third, r
        hl[1:, 0], hl[1:, 1] = x[1:] - third, lft
        hl[0] = 2.0 * co[0] - hr[0]  # the outer handles (unused inside the range): mirrored, collinear
        hr[-1] = 2.0 * co[-1] - hl[-1]
        out.append(BezierCurve(co, hl, hr, handles))
    return out


def evaluate_fit(
    keys_per_channel: list[np.ndarray], fitted: Fit, n_frames: int, *, block: int = 4096
) -> np.ndarray:
    """The fitted curves ``(F, C)`` at frames ``0..F-1`` (handles at thirds: ``t`` linear, exact).

    ``block`` frames at a time (each frame's value is its own): the temporaries stay a block's.
    """
    out = np.empty((n_frames, len(keys_per_channel)))
    for keys, cs in _groups(keys_per_channel):
        v, r, lft = (
            np.stack([part[c] for c in cs], axis=-1) for part in (fitted.values, fitted.right, fitted.left)
        )
        for first in range(keys[0], keys[-1] + 1, block):
            frames = np.arange(first, min(first + block, keys[-1] + 1))
            seg = np.clip(np.searchsorted(keys, frames, side="right") - 1, 0, len(keys) - 2)
            t = (frames - keys[seg]) / (keys[seg + 1] - keys[seg]).astype(np.float64)
            out[frames[:, None], cs] = _bernstein(t[:, None], v[seg], r[seg], lft[seg], v[seg + 1])
        out[: keys[0], cs] = v[0]
        out[keys[-1] :, cs] = v[-1]
    return out
