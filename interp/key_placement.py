"""Key placement for key reduction: dynamic programmes over a segment cost table, and the λ search.

* :class:`PosesDP`: exactly ``K`` keys shared by every channel, the least total
  cost (a DP over the number of segments; :func:`interp.segment_costs.pose_costs`);
* :class:`CurvesDP`: per channel, the keys minimising cost + λ · keys, one λ for
  every channel (a Lagrangian DP, Salient Poses, Roberts et al. 2019;
  :func:`interp.segment_costs.curve_costs`), and :func:`curves_search`, the λ
  whose keys meet a budget.
"""

from __future__ import annotations

import numpy as np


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
    each frame (:func:`interp.segment_costs.curve_costs`); the programme runs in its
    precision (float32 for :func:`~interp.segment_costs.curve_costs`' table: half the memory traffic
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
        search λ (:func:`curves_search`); keys are counted exactly.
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


def curves_search(dp: CurvesDP, scale: float, target: int, *, steps: int = 3, spread: float = 1.15):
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


def lambda_scale(cost) -> float:
    """A typical segment cost: the mean over channels and starts of the longest segments' costs."""
    longest = cost[:, -1]
    return float(longest[np.isfinite(longest)].mean()) + 1e-30
