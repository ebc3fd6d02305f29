"""Key reduction: the fewest Bezier keys that keep a clip's joints where the capture has them.

Input: an error model (:mod:`interp.error_model`): the channel values
``(F, C)`` at consecutive frames and ``positions(values)`` in cm.  Output: a
:class:`Reduction`, per channel the kept key frames with their values and
fitted handles (ordinary Blender Bezier keys, :mod:`interp.bezier`).

* ``POSES``: the same key frames on every channel (every key an editable
  pose); ``CURVES``: keys chosen per channel, as Blender's Decimate does.
  Both key a flat channel (:func:`flat_channels`: constant on the clip,
  such as the quaternion components a 1-dof joint never moves) at its first
  and last frame only: two keys are exact there, and the budget goes to the
  channels that move.
* Targets: a budget (``ratio`` of frames × channels, or ``count`` keyframe
  points, hit exactly) or a tolerance (``max_cm``: every frame's mean joint
  error; ``mean_cm``: the clip's; ``max_deg``: every joint angle on every
  frame), checked with the exact error model after fitting, keys inserted
  where it does not hold, until it does.

Placement is a dynamic programme over segments (Salient Poses, Roberts et
al. 2019: optimal key sets from an error table).  Joint errors come from the
channel errors through per-channel sensitivities (cm of joint displacement
per unit of channel, finite differences of the error model on a subsample of
frames), so a segment's cost is the weighted squared error of its best FREE
Bezier with the key values on the data (for ALIGNED handles: of the C1
segment with the capture's own tangents at its keys) — independent of the
other segments.
The cost of every segment ``(start, length)`` for a set of lengths comes from
running moments ``Σ s^i v[a + s]`` (one whole-array update per wanted length).
POSES: exactly ``K`` keys by a DP over the number of segments; CURVES: one
Lagrangian DP per channel (cost + λ per key) with one common λ for every
channel, which allocates the budget where it buys the most.  The chosen keys
are then refitted globally (key values and handles, :func:`bezier.fit`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..parallel import blas_threads, workers
from . import bezier

MODES = ("POSES", "CURVES")
TOLERANCE_KINDS = ("max_cm", "mean_cm", "max_deg")
FLAT_SPAN = 1e-6  # relative: a channel whose values differ by less is constant (see flat_channels)


# --- the result -------------------------------------------------------------------------


@dataclass
class Reduction:
    """Kept keys per channel, their fitted values and handles, and the reconstruction."""

    mode: str
    handles: str
    n_frames: int
    names: list[str]
    keys: list[np.ndarray]  # per channel: increasing key frames (0-based)
    fitted: bezier.Fit
    measure: Callable[[np.ndarray], dict] | None = field(default=None, repr=False)  # values → errors
    _errors: dict | None = field(default=None, repr=False)

    @property
    def errors(self) -> dict:
        """Exact errors of the result (:func:`frame_errors`), measured when first asked for."""
        if self._errors is None:
            self._errors = self.measure(self.evaluate()) if self.measure is not None else {}
        return self._errors

    @property
    def n_keys(self) -> int:
        """Keyframe points over every channel."""
        return int(sum(len(k) for k in self.keys))

    @property
    def n_channels(self) -> int:
        return len(self.keys)

    @property
    def poses(self) -> np.ndarray:
        """POSES: the pose key frames (those of the channels keyed most; flat channels keep two)."""
        return max(self.keys, key=len)

    @property
    def ratio(self) -> float:
        return self.n_keys / (self.n_frames * self.n_channels)

    def curves(self) -> list[bezier.BezierCurve]:
        """One Blender Bezier F-curve per channel."""
        return bezier.curves_from_fit(self.keys, self.fitted, self.handles)

    def evaluate(self, frames=None) -> np.ndarray:
        """The curves' values ``(F', C)``: at every frame, or at ``frames`` by Blender's evaluation."""
        if frames is None:
            return bezier.evaluate_fit(self.keys, self.fitted, self.n_frames)
        frames = np.asarray(frames, dtype=np.float64)
        return np.stack([curve.evaluate(frames) for curve in self.curves()], axis=-1)


# --- sensitivities and exact errors ----------------------------------------------------------


@dataclass
class Sensitivity:
    """Squared cm of mean joint displacement per squared unit of each channel (``(C,)``)."""

    weights: np.ndarray  # (C,) (1/J) Σ_j |∂p_j/∂v_c|², averaged over the sampled frames
    degrees: np.ndarray | None  # (C, B) joint angle (degrees) per unit of channel c, per bone


def sensitivities(model, *, samples: int = 24, degrees: bool = False, channels=None) -> Sensitivity:
    """Forward finite differences of ``model.positions`` (and ``rotations``) on ``samples`` frames.

    The step is far inside the linear regime (a relative error of the order of
    the step, 1e-4 of a channel's range) and far above rounding.  ``channels``
    ``(C,)`` bool: the channels to probe (default all); the others get zero (a
    flat channel, keyed exactly, never needs its weight).
    """
    values = np.asarray(model.values, dtype=np.float64)
    n_frames, n_ch = values.shape
    probed = np.ones(n_ch, dtype=bool) if channels is None else np.asarray(channels, dtype=bool)
    frames = np.unique(np.linspace(0, n_frames - 1, min(samples, n_frames)).round().astype(int))
    base = values[frames]
    span = values.max(axis=0) - values.min(axis=0)
    step = 1e-4 * np.maximum(span, 1.0)
    moves = np.eye(n_ch)[probed] * step  # (P, C): one probed channel stepped per row
    probe = np.concatenate([base, (base[:, None, :] + moves).reshape(-1, n_ch)])  # S + S·P frames
    n, p = len(frames), len(moves)
    at = step[probed][None, :, None, None]
    pos = model.positions(probe)
    d = (pos[n:].reshape(n, p, *pos.shape[1:]) - pos[:n, None]) / at  # (S, P, J, 3) cm/unit
    weights = np.zeros(n_ch)
    weights[probed] = (d**2).sum(-1).mean(-1).mean(0)
    angle = None
    if degrees:
        rot = model.rotations(probe)
        moved, still = rot[n:].reshape(n, p, *rot.shape[1:]), rot[:n, None]
        dot = np.abs((moved * still).sum(-1)).clip(0.0, 1.0)
        angle = np.zeros((n_ch, rot.shape[1]))
        angle[probed] = (np.degrees(2.0 * np.arccos(dot)) / at[..., 0]).mean(0)  # (C, B)
    return Sensitivity(weights, angle)


def frame_errors(model, values: np.ndarray, *, truth_positions=None, truth_rotations=None,
                 degrees: bool = True, block: int = 4096) -> dict:  # fmt: skip
    """Exact errors of ``values`` against ``model.values``, per frame.

    ``mpjpe`` ``(F,)``: mean over joints of the joint distance (cm);
    ``deg`` ``(F,)`` (with ``degrees``): the largest joint angle error of the frame (degrees).
    Computed ``block`` frames at a time (each frame's numbers are its own; the angle ignores a
    quaternion's sign): the model's temporaries stay a block's.
    """
    n = len(values)
    out = {"mpjpe": np.empty(n)}
    if degrees:
        out["deg"] = np.empty(n)
    for start in range(0, n, block):
        part = slice(start, start + block)
        truth = model.positions(model.values[part]) if truth_positions is None else truth_positions[part]
        out["mpjpe"][part] = np.linalg.norm(model.positions(values[part]) - truth, axis=-1).mean(-1)
        if degrees:
            qa = model.rotations(model.values[part]) if truth_rotations is None else truth_rotations[part]
            dot = np.abs((qa * model.rotations(values[part])).sum(-1)).clip(0.0, 1.0)
            out["deg"][part] = np.degrees(2.0 * np.arccos(dot)).max(-1)
    return out


def flat_channels(values: np.ndarray) -> np.ndarray:
    """``(C,)``: the channels constant on the clip, within ``FLAT_SPAN`` of their magnitude.

    Such a channel is exact with two keys (its first and last frame), so both
    modes key it there only.  ``FLAT_SPAN`` is a few float32 steps (F-curves store
    float32): the noise left on a component that a joint's dofs never move.
    """
    v = np.asarray(values, dtype=np.float64)
    return np.ptp(v, axis=0) <= FLAT_SPAN * np.maximum(np.abs(v).max(axis=0), 1.0)


def with_flat_ends(moving_keys, flat: np.ndarray, n_frames: int) -> list[np.ndarray]:
    """Per channel: the next of ``moving_keys`` (one per moving channel, in order), or the first and
    last frame for a flat channel."""
    ends = np.array([0, n_frames - 1], dtype=np.int64)
    it = iter(moving_keys)
    return [ends if f else next(it) for f in flat]


# --- segment costs ------------------------------------------------------------------------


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


def segment_form(length: int) -> np.ndarray:
    """``H`` ``(6, 6)`` with ``SS = Σ v² + zᵀ H z`` for ``z = (M_0..M_3, v_a, v_b)``.

    ``SS`` is the residual sum of squares over the segment's frames of the
    Bezier from key value ``v_a`` to ``v_b`` (frames ``a .. a + L``) whose two
    inner handle values are fitted by least squares; ``M_i = Σ_s s^i v[a+s]``.
    With ``t = s/L`` the basis sums are ``S_k = Σ_s B_k(t) v = (C M)_k``; the
    residual of the key-only curve is ``Σ v² - 2 v_a S_0 - 2 v_b S_3 + …`` and
    the handles remove ``gᵀ G⁻¹ g``, ``g = (S_1, S_2) - G[1:3, (0, 3)] (v_a, v_b)``.
    """
    g = _gram(length)
    inv = 1.0 / length
    # Bernstein coefficients in powers of t, then of s (t^i = s^i / L^i)
    power = np.array([[1, -3, 3, -1], [0, 3, -6, 3], [0, 0, 3, -3], [0, 0, 0, 1]], dtype=np.float64)
    c = power * inv ** np.arange(4)
    e = np.zeros((6, 6))
    e[4, :4] = e[:4, 4] = -c[0]
    e[5, :4] = e[:4, 5] = -c[3]
    e[4, 4], e[5, 5] = g[0, 0], g[3, 3]
    e[4, 5] = e[5, 4] = g[0, 3]
    if length < 4:  # at most two inner frames: the two handles fit them exactly
        return None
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
    power = np.array([[1, -3, 3, -1], [0, 3, -6, 3], [0, 0, 3, -3], [0, 0, 0, 1]], dtype=np.float64)
    c = power * (1.0 / length) ** np.arange(4)
    third = length / 3.0
    t = np.array([[1, 0, 0, 0], [1, 0, third, 0], [0, 1, 0, -third], [0, 1, 0, 0]], dtype=np.float64)
    h = np.zeros((8, 8))
    h[:4, 4:] = -c.T @ t
    h[4:, :4] = h[:4, 4:].T
    h[4:, 4:] = t.T @ g @ t
    return h


def segment_costs(
    values: np.ndarray, lengths: np.ndarray, weights=None, *, per_channel: bool = False, by_end: bool = False,
    slopes=None, block: int = 192,
) -> np.ndarray:  # fmt: skip
    """Squared error of the best FREE Bezier segment from every start frame, for every length.

    ``values`` ``(F, C)``; returns ``cost[a, l]`` ``(F, L)``: the sum over channels
    (weighted by ``weights`` ``(C,)``) for the segment from key ``a`` to key
    ``a + lengths[l]`` with the key values on the data and the two inner
    handles fitted (POSES), or with ``per_channel`` ``cost[a, l, c]`` ``(F, L, C)``
    float32 (CURVES); ``by_end``: indexed by the segment's last frame instead
    of its first.  Infinite where the segment leaves the clip.  With ``slopes``
    ``(F, C)`` (per frame): the ALIGNED segment through the keys with those
    slopes instead (:func:`aligned_segment_form`), placement for ALIGNED handles.

    Each length's costs are one quadratic form (:func:`segment_form`) of the
    moments ``M_i[a] = Σ_{s≤L} s^i v[a+s]``, for blocks of start frames whose
    arrays stay in cache; no loop over frames or channels.  The moments grow
    from one wanted length to the next by the moments of the frames between
    (:func:`_gap_moments`, re-centred by :func:`_shift_moments`), so lengths
    the table does not want cost nothing.
    """
    v = np.asarray(values, dtype=np.float64)
    v = v - v.mean(axis=0)  # the Bernstein basis sums to 1: residuals do not change, numbers shrink
    n_frames, n_ch = v.shape
    lengths = np.asarray(lengths, dtype=np.int64)
    weights = np.ones(n_ch) if weights is None else np.asarray(weights, dtype=np.float64)
    shape = (n_frames, len(lengths), n_ch) if per_channel else (n_frames, len(lengths))
    out = np.full(shape, np.inf, dtype=np.float32 if per_channel else np.float64)
    longest = int(lengths.max())
    previous = np.concatenate([[0], lengths[:-1]])
    gaps: dict[int, list[int]] = {}  # gap → the lengths it follows (whose frames x it is needed at)
    for length, before in zip(lengths.tolist(), previous.tolist(), strict=True):
        gaps.setdefault(length - before, []).append(before)
    shifts = {int(L): _shift_moments(int(L)) for L in previous}
    if slopes is None:  # SS = Σ v² + zᵀ H z, z = (M_0..M_3, v_a, v_b)
        rows, forms = 6, [segment_form(int(L)) for L in lengths]
    else:  # SS = Σ v² + kᵀ (K z), k = (v_a, v_b, m_a, m_b): the M·M block of H is zero
        rows = 8
        forms = [aligned_segment_form(int(L))[4:] * np.repeat([2.0, 1.0], 4) for L in lengths]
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
            if slopes is not None:
                z[6, :nb] = slopes[a0 : a0 + nb]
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
                at = a0 + length if by_end else a0  # where the n segments go in the table
                form = forms[i]
                if form is None:  # at most two inner frames: the two handles fit them exactly
                    out[at : at + n, i] = 0.0
                    continue
                z[5, :n] = v[a0 + length : a0 + length + n]
                if slopes is not None:
                    z[7, :n] = slopes[a0 + length : a0 + length + n]
                zn = z[:, :n].reshape(rows, n * n_ch)
                hn = hz[: len(form), : n * n_ch]
                np.matmul(form, zn, out=hn)
                k = zn if slopes is None else zn[4:]
                if per_channel:
                    ss = np.einsum("ij,ij->j", hn, k).reshape(n, n_ch)
                    ss += q[:n]
                    np.maximum(ss, 0.0, out=ss)
                    ss *= weights
                    out[at : at + n, i] = ss
                else:  # the weighted sum over channels first: rows × starts
                    hn *= k
                    ss = (hn.reshape(len(form) * n, n_ch) @ weights).reshape(len(form), n).sum(axis=0)
                    ss += q[:n] @ weights
                    out[at : at + n, i] = np.maximum(ss, 0.0)

    workers.run(fill, workers.interleaved(range(0, n_frames - 1, block)))
    return out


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


# --- dynamic programmes -------------------------------------------------------------------


class PosesDP:
    """Exactly-K keys on every channel: ``best[k][b]`` the least cost of ``k`` segments from 0 to ``b``.

    The rows ``best[k]`` are kept at every :data:`CHECKPOINT`-th stage only (and the last): a
    backtrack recomputes the rows of one span of stages at a time from the checkpoint below, the same
    numbers, so that memory grows with ``K / CHECKPOINT + CHECKPOINT`` rows, not ``K``.
    """

    CHECKPOINT = 128

    def __init__(self, cost: np.ndarray, lengths: np.ndarray):
        self.cost, self.lengths = cost, np.asarray(lengths)
        self.by_length = np.ascontiguousarray(cost.T)  # (L, F): each stage reads whole rows
        self.n_frames = cost.shape[0]
        first = np.where(np.arange(self.n_frames) == 0, 0.0, np.inf)
        self.checkpoints = {0: first}  # stage -> best[stage]
        self.last, self.stage = first, 0
        self.ends = [float(first[-1])]  # best[k][-1] of every stage

    def _step(self, prev: np.ndarray, tmp: np.ndarray) -> np.ndarray:
        """``best[k + 1]`` from ``best[k]`` (whole arrays, one per length)."""
        n = self.n_frames
        best = np.full(n, np.inf)
        for i, length in enumerate(self.lengths):
            if length >= n:
                break
            t = tmp[: n - length]
            np.add(prev[: n - length], self.by_length[i, : n - length], out=t)
            np.minimum(best[length:], t, out=best[length:])
        return best

    def extend(self, n_segments: int) -> None:
        """Run the stages up to ``n_segments`` segments."""
        tmp = np.empty(self.n_frames)
        while self.stage < n_segments:
            self.last = self._step(self.last, tmp)
            self.stage += 1
            self.ends.append(float(self.last[-1]))
            if self.stage % self.CHECKPOINT == 0:
                self.checkpoints[self.stage] = self.last

    def _rows(self, first: int, last: int) -> dict[int, np.ndarray]:
        """``best[k]`` for ``first <= k <= last`` (within one span above a checkpoint), recomputed."""
        rows = {first: self.checkpoints[first]}
        tmp = np.empty(self.n_frames)
        for k in range(first + 1, last + 1):
            rows[k] = self.last if k == self.stage else self._step(rows[k - 1], tmp)
        return rows

    def total(self, n_keys: int) -> float:
        self.extend(n_keys - 1)
        return self.ends[n_keys - 1]

    def keys(self, n_keys: int) -> np.ndarray:
        """The optimal ``n_keys`` key frames (first and last frame included)."""
        self.extend(n_keys - 1)
        if not np.isfinite(self.ends[n_keys - 1]):
            raise ValueError(f"{n_keys} keys cannot cover {self.n_frames} frames with these lengths")
        out = [self.n_frames - 1]
        b = self.n_frames - 1
        rows: dict[int, np.ndarray] = {}
        for k in range(n_keys - 1, 0, -1):  # the segment into b that achieves best[k][b]
            if k - 1 not in rows:  # the span of stages below: from its checkpoint
                base = (k - 1) // self.CHECKPOINT * self.CHECKPOINT
                rows = self._rows(base, min(k - 1, base + self.CHECKPOINT - 1))
            starts = b - self.lengths
            ok = starts >= 0
            cand = np.full(len(self.lengths), np.inf)
            cand[ok] = rows[k - 1][starts[ok]] + self.cost[starts[ok], np.flatnonzero(ok)]
            b = int(starts[int(np.argmin(cand))])
            out.append(b)
        return np.asarray(out[::-1], dtype=np.int64)


class CurvesDP:
    """Per channel: the key frames minimising cost + λ · keys (Lagrangian DP), for a batch of ``λ``.

    ``cost_by_end`` ``(F, L, C)``: the cost of the segment of each length ending at
    each frame (:func:`segment_costs` with ``by_end``); the programme runs in its
    precision (float32 for :func:`segment_costs`' table: half the memory traffic
    of float64).  The forward pass is a loop over end frames, each step whole
    ``(lengths, λ, channels)`` arrays; the key count of every channel comes from
    the envelope theorem (``count = ∂ total / ∂λ``, a twin ``λ / (1 + ε)`` beside
    each ``λ``), and keys from a backtrack of one ``λ``'s values.
    """

    def __init__(self, cost_by_end: np.ndarray, lengths: np.ndarray):
        n_frames, _, n_ch = cost_by_end.shape
        self.lengths = np.asarray(lengths)
        self.n_frames, self.n_ch = n_frames, n_ch
        self.by_end = cost_by_end
        self.dtype = np.float64 if cost_by_end.dtype == np.float64 else np.float32
        self.nvs = np.searchsorted(self.lengths, np.arange(n_frames), side="right")
        self._best: dict[float, np.ndarray] = {}  # λ → the forward pass's values (F, C)

    @property
    def eps(self) -> float:
        """The twin's relative step: exact counts in float64; in float32 a step the rounding cannot hide."""
        return 1e-7 if self.dtype == np.float64 else 1e-2

    def run(self, lam: np.ndarray) -> np.ndarray:
        """Forward pass for ``lam`` ``(Λ,)``: ``best`` ``(F, Λ, C)``, the least cost + λ · segments up to
        each frame."""
        lam = np.asarray(lam, dtype=np.float64)
        best = np.full((self.n_frames, len(lam), self.n_ch), np.inf, dtype=self.dtype)
        best[0] = 0.0
        lam_col = lam[:, None].astype(self.dtype)
        lengths, by_end, nvs = self.lengths, self.by_end[:, :, None, :], self.nvs
        step = int(lengths[0])  # ends closer than the shortest segment do not depend on each other
        b = 1
        while b < self.n_frames:
            e = min(b + step, self.n_frames)
            nv = nvs[e - 1]
            starts = np.arange(b, e)[:, None] - lengths[None, :nv]
            cand = best[np.maximum(starts, 0)]  # (k, nv, Λ, C); a start before 0: infinite cost
            cand += by_end[b:e, :nv]
            np.add(cand.min(axis=1), lam_col, out=best[b:e])
            b = e
        return best

    def counts(self, lam: np.ndarray) -> np.ndarray:
        """Key counts ``(Λ, C)`` of the optimum at each ``λ`` (first and last frame included).

        Exact for a float64 table; for float32 the mean count over ``[λ / (1 + ε), λ]``, within a few
        keys per channel and not under the count at ``λ`` (a smaller λ keeps more keys): enough to
        search λ (:func:`_curves_search`); keys are counted exactly.
        """
        lam = np.asarray(lam, dtype=np.float64)
        twin = lam / (1.0 + self.eps)
        n = len(lam)
        run = self.run(np.concatenate([lam, twin]))
        for j, value in enumerate(lam.tolist()):  # for keys() at the λ the search ends on
            self._best[value] = run[:, j].copy()
        best = run[-1].astype(np.float64)
        segments = (best[:n] - best[n:]) / (lam - twin)[:, None]
        return np.rint(segments).astype(np.int64) + 1

    def keys(self, lams) -> list[list[np.ndarray]]:
        """The optimal key frames of every channel at each of ``lams``: ``keys[j][c]``.

        The forward pass's values of a λ already run are reused; the backtrack
        re-takes, at each key of every channel at once, the segment that gave its value.
        """
        lams = np.atleast_1d(np.asarray(lams, dtype=np.float64))
        missing = [lam for lam in lams.tolist() if lam not in self._best]
        if missing:
            run = self.run(np.asarray(missing))
            self._best.update((lam, run[:, j]) for j, lam in enumerate(missing))
        return self._backtrack(np.stack([self._best[lam] for lam in lams.tolist()], axis=1))

    def _backtrack(self, best: np.ndarray) -> list[list[np.ndarray]]:
        """Key frames per λ and channel from the forward values ``best`` ``(F, Λ, C)``.

        Every channel of every λ still short of frame 0 steps back at once: of
        the segments into its current key, the one that gave the key its value
        (the first of equal values, as the forward pass's minimum).  Indices
        into the flat arrays: one gather per step.
        """
        n_lam, n_ch, n_len = best.shape[1], self.n_ch, len(self.lengths)
        width = n_lam * n_ch  # one path per (λ, channel)
        best, cost = np.ascontiguousarray(best).reshape(-1), self.by_end.reshape(-1)  # (F·Λ·C,), (F·L·C,)
        along = np.arange(n_len) * n_ch
        at = np.full(width, self.n_frames - 1)
        steps = [at.copy()]
        live = np.arange(width)
        while len(live):
            b, channel = at[live], live % n_ch
            starts = b[:, None] - self.lengths  # (n, L); before 0: infinite cost
            cand = (
                best[np.maximum(starts, 0) * width + live[:, None]]
                + cost[(b * (n_len * n_ch) + channel)[:, None] + along]
            )
            at[live] = starts[np.arange(len(live)), cand.argmin(axis=1)]
            steps.append(at.copy())
            live = live[at[live] > 0]
        path = np.stack(steps)  # (steps, Λ·C): each path's keys backwards, then 0 repeated
        return [[np.unique(path[:, j * n_ch + c]) for c in range(n_ch)] for j in range(n_lam)]


# --- the reduction ------------------------------------------------------------------------


@dataclass
class _Problem:
    model: object
    values: np.ndarray
    sens: Sensitivity
    handles: str
    fit_values: bool
    degrees: bool  # joint angle errors too (a joint angle tolerance)
    flat: np.ndarray  # (C,) bool: the channels keyed at their ends only

    @cached_property
    def truth(self) -> np.ndarray:
        """The capture's joint positions ``(F, J, 3)`` cm, computed when an error is first measured."""
        return self.model.positions(self.values)

    @cached_property
    def truth_rotations(self) -> np.ndarray | None:
        """The capture's bone rotations ``(F, B, 4)`` for a joint angle tolerance, else None."""
        return self.model.rotations(self.values) if self.degrees else None

    def measure(self, values: np.ndarray) -> dict:
        """Exact errors of ``values`` against the capture (:func:`frame_errors`)."""
        return frame_errors(self.model, values, truth_positions=self.truth,
                            truth_rotations=self.truth_rotations, degrees=self.degrees)  # fmt: skip

    def poses(self, frames: np.ndarray) -> Reduction:
        """The POSES result keyed at ``frames`` (flat channels at their ends)."""
        n_moving = int((~self.flat).sum())
        return self.build("POSES", with_flat_ends([frames] * n_moving, self.flat, len(self.values)))

    def curves(self, moving_keys: list[np.ndarray]) -> Reduction:
        """The CURVES result with ``moving_keys`` on the moving channels (flat channels at their ends)."""
        return self.build("CURVES", with_flat_ends(moving_keys, self.flat, len(self.values)))

    def build(self, mode: str, keys: list[np.ndarray]) -> Reduction:
        fitted = bezier.fit(self.values, keys, handles=self.handles, fit_values=self.fit_values)
        names = list(self.model.names)
        return Reduction(mode, self.handles, len(self.values), names, keys, fitted, self.measure)


def check_target(
    n_frames: int,
    n_ch: int,
    *,
    ratio: float | None = None,
    count: int | None = None,
    tolerance: tuple[str, float] | None = None,
    names: dict[str, str] | None = None,
) -> int | None:
    """The keyframe points a target asks for (None for a tolerance), or ``ValueError`` in the caller's
    words: ``names`` maps ``ratio``, ``count``, ``tolerance`` to what the user set (``--ratio``, Ratio).

    ``ratio`` is the fraction of the frames kept as keys: keyframe points kept /
    (frames × channels), the same quantity as the panel's Ratio.
    """
    name = {"ratio": "ratio", "count": "count", "tolerance": "tolerance", **(names or {})}
    given = [x is not None for x in (ratio, count, tolerance)]
    if sum(given) != 1:
        raise ValueError(f"give exactly one of {name['ratio']}, {name['count']}, {name['tolerance']}")
    if n_frames < 3:
        raise ValueError(f"key reduction needs at least 3 frames, not {n_frames}")
    if tolerance is not None:
        kind, value = tolerance
        if kind not in TOLERANCE_KINDS:
            raise ValueError(f"tolerance kind must be one of {TOLERANCE_KINDS}, not {kind!r}")
        if not value > 0 or not math.isfinite(value):
            raise ValueError(f"{name['tolerance']} must be > 0, not {value:g}")
        return None
    lowest, highest = 2 * n_ch, n_frames * n_ch
    if ratio is not None:
        if not 0 < ratio < 1:
            raise ValueError(
                f"{name['ratio']} must be in (0, 1) (the fraction of the frames kept as keys), not {ratio:g}"
            )
        count = int(round(ratio * highest))
        if count < lowest:
            raise ValueError(
                f"{name['ratio']} {ratio:g} keeps {count} of the {highest} keyframe points "
                f"({n_ch} channels × {n_frames} frames), fewer than 2 keys per channel; "
                f"expected at least {lowest / highest:.3g}"
            )
        return count
    if count < lowest or count > highest:
        raise ValueError(
            f"{name['count']} must be in [{lowest}, {highest}] keyframe points "
            f"({n_ch} channels × {n_frames} frames), not {count}"
        )
    return count


def _check_target(n_frames, n_ch, mode, ratio, count, tolerance, n_flat: int = 0) -> int | None:
    """The target: POSES poses, CURVES keyframe points, None for a tolerance (:func:`check_target`).

    POSES: the most poses whose keyframe points stay within the count (a budget,
    never exceeded, as CURVES hits it exactly), flat channels keyed twice
    (``n_flat`` of the ``n_ch``).
    """
    count = check_target(n_frames, n_ch, ratio=ratio, count=count, tolerance=tolerance)
    if count is None or mode != "POSES":
        return count
    moving = n_ch - n_flat
    return min(max((count - 2 * n_flat) // moving, 2), n_frames) if moving else 2


def reduce(
    model,
    *,
    mode: str = "POSES",
    handles: str = "FREE",
    ratio: float | None = None,
    count: int | None = None,
    tolerance: tuple[str, float] | None = None,
    fit_values: bool = True,
    max_length: int | None = None,
) -> Reduction:
    """Reduce ``model.values`` to Bezier keys: a budget (``ratio``/``count``) or a ``tolerance``.

    ``tolerance = (kind, value)``, kind ``max_cm`` / ``mean_cm`` / ``max_deg``.
    POSES counts keys per pose: ``count`` keyframe points are the nearest
    number of poses keyed on the moving channels, two keys on each flat one
    (about ``count / C`` poses when none is flat).  ``max_length``: the
    longest segment the DP considers (default grows with the budget).
    """
    with blas_threads.single_thread():  # many small products: threads that spin cost more than they save
        return _reduce(model, mode, handles, ratio, count, tolerance, fit_values, max_length)


def _reduce(model, mode, handles, ratio, count, tolerance, fit_values, max_length) -> Reduction:
    mode, handles = mode.upper(), handles.upper()
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, not {mode!r}")
    values = np.asarray(model.values, dtype=np.float64)
    n_frames, n_ch = values.shape
    flat = flat_channels(values)
    target = _check_target(n_frames, n_ch, mode, ratio, count, tolerance, int(flat.sum()))
    degrees = tolerance is not None and tolerance[0] == "max_deg"
    problem = _Problem(
        model,
        values,
        sensitivities(model, degrees=degrees, channels=~flat),
        handles,
        fit_values,
        degrees,
        flat,
    )
    moving = ~flat
    if not moving.any():  # every channel constant: its two ends are exact
        return problem.poses(np.array([0, n_frames - 1], dtype=np.int64))
    # the DP places keys on the moving channels only; the flat ones take their two ends
    placed, weights = values[:, moving], problem.sens.weights[moving]
    slopes = np.gradient(placed, axis=0) if handles == "ALIGNED" else None  # the capture's own tangents
    if mode == "POSES":
        lengths = default_lengths(mode, n_frames, n_ch, target, max_length)
        dp = PosesDP(segment_costs(placed, lengths, weights, slopes=slopes), lengths)
        if target is not None:
            return problem.poses(dp.keys(target))
        return _poses_tolerance(problem, dp, tolerance)
    n_moving = int(moving.sum())
    target = None if target is None else target - 2 * (n_ch - n_moving)
    lengths = default_lengths(mode, n_frames, n_moving, target, max_length)
    cost = segment_costs(placed, lengths, weights, per_channel=True, by_end=True, slopes=slopes)
    if target is not None:
        return _curves_budget(problem, cost, lengths, target)
    return _curves_tolerance(problem, cost, lengths, tolerance)


# --- budgets and tolerances -----------------------------------------------------------------


def _curves_search(dp: CurvesDP, scale: float, target: int, *, steps: int = 3, spread: float = 1.15):
    """λ just at or under ``target`` total keys and just over it: ``((λ, total), (λ, total) | None)``.

    Three λ a hundredfold apart around those of budgets of a few % of the keys
    (``scale`` × 1e-8, 1e-6, 1e-4), grown by a hundredfold at either end while
    the target lies beyond, bracket it; then each step evaluates three λ in
    one run, around the point where log count against log λ (close to a power
    law) crosses the target, ``spread`` apart.
    """
    lams = np.logspace(-8.0, -4.0, 3) * scale
    totals = dp.counts(lams).sum(axis=1)  # decreasing with λ
    while totals[-1] > target and lams[-1] < 1e6 * scale:
        lams = np.append(lams, lams[-1] * 1e2)
        totals = np.append(totals, dp.counts(lams[-1:]).sum())
    while totals[0] < target and lams[0] > 1e-9 * scale:  # more keys: a smaller λ (float32 ends near 1e-10)
        lams = np.insert(lams, 0, lams[0] * 1e-2)
        totals = np.insert(totals, 0, dp.counts(lams[:1]).sum())
    if totals[-1] > target:
        raise ValueError(f"{target} keys are too few for segments of at most {dp.lengths[-1]} frames")
    tried = dict(zip(lams.tolist(), totals.tolist(), strict=False))

    def bracket():
        under = min((target - n, lam) for lam, n in tried.items() if n <= target)[1]
        over = [(n - target, lam) for lam, n in tried.items() if n > target]
        return under, (min(over)[1] if over else None)

    for _ in range(steps):
        under, over = bracket()
        if over is None or target - tried[under] <= 0.004 * target or tried[over] - tried[under] <= 1:
            break
        x0, x1 = np.log(over), np.log(under)
        y0, y1 = np.log(tried[over] / target), np.log(tried[under] / target)
        x = x1 - y1 * (x1 - x0) / (y1 - y0)
        w = min(np.log(spread), 0.25 * (x1 - x0))
        new = np.exp(np.clip(x + np.array([-w, 0.0, w]), x0 + 1e-3 * (x1 - x0), x1 - 1e-3 * (x1 - x0)))
        tried.update(zip(new.tolist(), dp.counts(new).sum(axis=1).tolist(), strict=False))
    under, over = bracket()
    return (under, tried[under]), (None if over is None else (over, tried[over]))


def _lambda_scale(cost) -> float:
    """A typical segment cost: the mean over channels and starts of the longest segments' costs."""
    longest = cost[:, -1]
    return float(longest[np.isfinite(longest)].mean()) + 1e-30


def _curves_budget(problem: _Problem, cost, lengths, target: int) -> Reduction:
    dp = CurvesDP(cost, lengths)
    under, over = _curves_search(dp, _lambda_scale(cost), target)
    lams = [under[0]] if over is None else [under[0], over[0]]
    keys, *rest = dp.keys(lams)
    for _ in range(20):  # the search's counts are estimates: λ up while the exact keys are too many
        if sum(len(k) for k in keys) <= target:
            break
        rest, lams[0] = [keys], lams[0] * 1.05
        keys = dp.keys(lams[0])[0]
    if rest:  # channels that the next λ keys more: take the best of them while they fit
        over_keys = rest[0]
        gain = []
        for c in range(len(keys)):
            extra = len(over_keys[c]) - len(keys[c])
            if extra > 0:
                d = _keys_cost(cost, lengths, keys[c], c) - _keys_cost(cost, lengths, over_keys[c], c)
                gain.append((d / extra, c, extra))
        room = target - sum(len(k) for k in keys)
        for _, c, extra in sorted(gain, reverse=True):
            if extra <= room:
                keys[c] = over_keys[c]
                room -= extra
    keys = _split_costliest(cost, lengths, keys, target - sum(len(k) for k in keys))
    red = problem.curves(keys)
    total = target + 2 * int(problem.flat.sum())  # the flat channels' two keys each
    while red.n_keys < total:  # splits the table could not place (lengths outside it)
        red = problem.build("CURVES", _insert_worst(problem, red, total - red.n_keys))
    return red


def _split_costliest(cost, lengths, keys: list[np.ndarray], n: int) -> list[np.ndarray]:
    """``n`` more keys: each splits one of the costliest segments where the table says it gains most."""
    if n <= 0:
        return keys
    keys = [k.copy() for k in keys]
    where = {int(L): i for i, L in enumerate(lengths)}
    segs = []
    for c, k in enumerate(keys):
        li = np.searchsorted(lengths, np.diff(k))
        segs.append(np.stack([np.full(len(k) - 1, c), k[:-1], k[1:], cost[k[1:], li, c]], -1))
    segs = np.concatenate(segs)
    added = 0
    for c, a, b, seg_cost in segs[np.argsort(segs[:, 3])[::-1]]:
        c, a, b = int(c), int(a), int(b)
        if added >= n or seg_cost <= 0:
            break
        splits = [s for s in range(a + 1, b) if (s - a) in where and (b - s) in where]
        if not splits:
            continue
        both = [cost[s, where[s - a], c] + cost[b, where[b - s], c] for s in splits]
        best = splits[int(np.argmin(both))]
        keys[c] = np.insert(keys[c], np.searchsorted(keys[c], best), best)
        added += 1
    return keys


def _keys_cost(cost, lengths, keys, c) -> float:
    """The table's cost of channel ``c``'s segments between ``keys`` (``cost`` indexed by segment end)."""
    keys = np.asarray(keys)
    li = np.searchsorted(lengths, np.diff(keys))
    return float(cost[keys[1:], li, c].sum())


def _weighted_residual(problem: _Problem, red: Reduction) -> np.ndarray:
    return (red.evaluate() - problem.values) ** 2 * problem.sens.weights


def _insert_worst(problem: _Problem, red: Reduction, n: int) -> list[np.ndarray]:
    """``red``'s keys plus ``n`` keys at the (frame, channel) of largest weighted error, one per segment."""
    r = _weighted_residual(problem, red)
    keys = [k.copy() for k in red.keys]
    order = np.argsort(r, axis=None)[::-1]
    taken: set = set()
    added = 0
    for flat in order:
        if added >= n:
            break
        f, c = divmod(int(flat), r.shape[1])
        if r[f, c] <= 0:
            break
        seg = int(np.searchsorted(keys[c], f))
        if keys[c][min(seg, len(keys[c]) - 1)] == f or (c, seg) in taken:
            continue
        taken.add((c, seg))
        keys[c] = np.insert(keys[c], seg, f)
        added += 1
    return keys


def _violations(red: Reduction, tolerance) -> np.ndarray:
    """Frames whose error exceeds the tolerance (``mean_cm``: the worst frames while the mean does)."""
    kind, value = tolerance
    if kind == "max_cm":
        return red.errors["mpjpe"] > value
    if kind == "max_deg":
        return red.errors["deg"] > value
    e = red.errors["mpjpe"]
    if e.mean() <= value:
        return np.zeros(len(e), dtype=bool)
    return e >= np.quantile(e, 0.98)


def _holds(red: Reduction, tolerance) -> bool:
    return not _violations(red, tolerance).any()


def _error_of(red: Reduction, kind: str) -> np.ndarray:
    return red.errors["deg"] if kind == "max_deg" else red.errors["mpjpe"]


def _poses_tolerance(problem: _Problem, dp: PosesDP, tolerance) -> Reduction:
    n_frames = len(problem.values)
    lo, hi = 2, None
    k = max(8, int(np.ceil((n_frames - 1) / dp.lengths[-1])) + 1)  # the fewest keys the lengths allow
    while hi is None:  # grow the key count geometrically until the tolerance holds
        k = min(k, n_frames)
        red = problem.poses(dp.keys(k))
        if _holds(red, tolerance) or k == n_frames:
            hi, best = k, red
        else:
            lo, k = k, 2 * k
    while hi - lo > 1:  # then bisect (the DP's optimum is near monotone in K)
        mid = (lo + hi) // 2
        red = problem.poses(dp.keys(mid))
        if _holds(red, tolerance):
            hi, best = mid, red
        else:
            lo = mid
    return best


def _curves_tolerance(problem: _Problem, cost, lengths, tolerance, *, refine: int = 4) -> Reduction:
    kind, _ = tolerance
    n_frames = len(problem.values)
    dp = CurvesDP(cost, lengths)
    lams = np.logspace(-8, 4, 7) * _lambda_scale(cost)
    lo, hi = 0, len(lams) - 1  # λ index: a small λ keeps more keys
    runs = dp.keys(lams)
    best = problem.curves(runs[lo])
    if _holds(best, tolerance):
        while hi - lo > 1:  # the largest λ of the grid whose keys hold (near monotone)
            mid = (lo + hi) // 2
            cand = problem.curves(runs[mid])
            if _holds(cand, tolerance):
                lo, best = mid, cand
            else:
                hi = mid
        x0, x1 = np.log(lams[lo]), np.log(lams[hi])
        for _ in range(refine):  # bisection in log λ between the holding and the failing λ
            mid = 0.5 * (x0 + x1)
            cand = problem.curves(dp.keys(float(np.exp(mid)))[0])
            if _holds(cand, tolerance):
                x0, best = mid, cand
            else:
                x1 = mid
    for _ in range(n_frames * problem.values.shape[1]):  # insert keys where frames exceed the tolerance
        bad = _violations(best, tolerance)
        if not bad.any():
            return best
        keys = _insert_at(problem, best, bad, kind)
        if all(len(a) == len(b) for a, b in zip(keys, best.keys, strict=True)):
            # every exceeding frame already a key on its worst channels: key it on every channel, with
            # the key values on the data (a frame keyed everywhere is then exact)
            problem.fit_values = False
            frames = np.flatnonzero(bad)
            keys = [np.union1d(k, frames) for k in best.keys]
        best = problem.build("CURVES", keys)
    raise RuntimeError("key insertion did not converge")  # unreachable: each round adds a key


def _insert_at(problem: _Problem, red: Reduction, bad: np.ndarray, kind: str) -> list[np.ndarray]:
    """Keys at the worst exceeding frame of each segment run, on the channel that errs most there."""
    keys = [k.copy() for k in red.keys]
    err = _error_of(red, kind)
    frames = np.flatnonzero(bad)
    resid = red.evaluate() - problem.values
    if kind == "max_deg":
        contrib = np.abs(resid) * problem.sens.degrees.max(axis=1)
    else:
        contrib = resid**2 * problem.sens.weights
    # one frame per run of consecutive bad frames: its worst
    runs = np.split(frames, np.flatnonzero(np.diff(frames) > 1) + 1)
    for run in runs:
        f = int(run[np.argmax(err[run])])
        order = np.argsort(contrib[f])[::-1]
        top = contrib[f, order[0]]
        for c in order:
            if contrib[f, c] < 0.25 * top:
                break
            if f not in keys[c]:
                keys[c] = np.insert(keys[c], np.searchsorted(keys[c], f), f)
    return keys
