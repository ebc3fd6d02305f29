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

Placement (:mod:`interp.key_placement`) is a dynamic programme over a table of
segment costs (:mod:`interp.segment_costs`; Salient Poses, Roberts et al.
2019: optimal key sets from an error table).  Joint errors come from the
channel errors through per-channel sensitivities (:mod:`interp.sensitivity`),
so a segment's cost is independent of the other segments.  POSES: exactly
``K`` keys by a DP over the number of segments; CURVES: one Lagrangian DP per
channel with one common λ, which allocates the budget where it buys the most.
The chosen keys are then refitted globally (key values and handles,
:func:`bezier.fit`).

Long clips: the tables, the DP and the fit grow with the clip (POSES' DP
with the key count times the frames), so a clip of more than :data:`WINDOW`
frames is cut into windows of about equal length (:func:`window_bounds`),
each reduced as a clip of its own, and the windows joined.  Neighbouring
windows share the frame between them, a key on every channel whose value is
the capture's (and, for ALIGNED handles, whose slope is the capture's:
``bezier.fit(pinned_ends=...)``), so the curves meet there on one value and,
ALIGNED, one tangent: the memory is a window's, the time a window's times
the windows.  A budget is shared in proportion to the windows' lengths (each window keeps
the clip's ratio; POSES: the poses, CURVES: the keyframe points, hit
exactly once the joins are counted once); a tolerance holds in every window,
hence on the clip (``mean_cm``: each window's bound lowered for the joins,
exact frames that two windows count).  Flat channels are flat on the clip:
keyed at its two ends.  A clip within the window is reduced in one piece; a
budget too small to key every join, in fewer, longer windows (or one piece).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..parallel import blas_threads, heap
from . import bezier
from .key_placement import CurvesDP, PosesDP, curves_search, lambda_scale
from .segment_costs import FREE, Aligned, curve_costs, default_lengths, pose_costs
from .sensitivity import Sensitivity, frame_errors, sensitivities

MODES = ("POSES", "CURVES")
TOLERANCE_KINDS = ("max_cm", "mean_cm", "max_deg")
WINDOW = 4096  # frames: a longer clip is reduced window by window
NO_JOINS = (None, None)  # the ends of a whole clip: joined to nothing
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


# --- flat channels ------------------------------------------------------------------------


def flat_channels(values: np.ndarray) -> np.ndarray:
    """``(C,)``: the channels constant on the clip, within ``FLAT_SPAN`` of their magnitude.

    Such a channel is exact with two keys (its first and last frame), so both
    modes key it there only.  ``FLAT_SPAN`` is a few float32 steps (F-curves store
    float32): the noise left on a component that a joint's dofs never move.
    """
    v = np.asarray(values, dtype=np.float64)
    top, bottom = v.max(axis=0), v.min(axis=0)
    return top - bottom <= FLAT_SPAN * np.maximum(np.maximum(np.abs(top), np.abs(bottom)), 1.0)


def with_flat_ends(moving_keys, flat: np.ndarray, n_frames: int) -> list[np.ndarray]:
    """Per channel: the next of ``moving_keys`` (one per moving channel, in order), or the first and
    last frame for a flat channel."""
    ends = np.array([0, n_frames - 1], dtype=np.int64)
    it = iter(moving_keys)
    return [ends if f else next(it) for f in flat]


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
    ends: tuple = NO_JOINS  # the capture's slopes (C,) at an end joined to a neighbouring window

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
        return frame_errors(
            self.model,
            values,
            truth_positions=self.truth,
            truth_rotations=self.truth_rotations,
            degrees=self.degrees,
        )

    def poses(self, frames: np.ndarray) -> Reduction:
        """The POSES result keyed at ``frames`` (flat channels at their ends)."""
        n_moving = int((~self.flat).sum())
        return self.build("POSES", with_flat_ends([frames] * n_moving, self.flat, len(self.values)))

    def curves(self, moving_keys: list[np.ndarray]) -> Reduction:
        """The CURVES result with ``moving_keys`` on the moving channels (flat channels at their ends)."""
        return self.build("CURVES", with_flat_ends(moving_keys, self.flat, len(self.values)))

    def build(self, mode: str, keys: list[np.ndarray], *, exact_values: bool = False) -> Reduction:
        """The result keyed at ``keys``, fitted; ``exact_values``: the key values on the data."""
        fit_values = self.fit_values and not exact_values
        fitted = bezier.fit(
            self.values, keys, handles=self.handles, fit_values=fit_values, pinned_ends=self.ends
        )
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
    window: int | None = WINDOW,
) -> Reduction:
    """Reduce ``model.values`` to Bezier keys: a budget (``ratio``/``count``) or a ``tolerance``.

    ``tolerance = (kind, value)``, kind ``max_cm`` / ``mean_cm`` / ``max_deg``.
    POSES counts keys per pose: ``count`` keyframe points are the nearest
    number of poses keyed on the moving channels, two keys on each flat one
    (about ``count / C`` poses when none is flat).  ``max_length``: the
    longest segment the DP considers (default grows with the budget).
    ``window``: a clip of more frames is reduced window by window (None: in one piece).
    """
    with blas_threads.single_thread():  # many small products: threads that spin cost more than they save
        return _reduce(model, mode, handles, ratio, count, tolerance, fit_values, max_length, window)


def _reduce(model, mode, handles, ratio, count, tolerance, fit_values, max_length, window) -> Reduction:
    mode, handles = mode.upper(), handles.upper()
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, not {mode!r}")
    values = np.asarray(model.values, dtype=np.float64)
    n_frames, n_ch = values.shape
    flat = flat_channels(values)
    target = _check_target(n_frames, n_ch, mode, ratio, count, tolerance, int(flat.sum()))
    if window is not None and window < 3:
        raise ValueError(f"a window holds at least 3 frames, not {window}")
    if window is not None and n_frames > window and not flat.all():
        return _reduce_windows(model, values, flat, mode, handles, target, tolerance, fit_values,
                               max_length, window)  # fmt: skip
    return _reduce_piece(model, values, flat, mode, handles, target, tolerance, fit_values, max_length)


def _reduce_piece(
    model, values, flat, mode, handles, target, tolerance, fit_values, max_length, slopes=None, ends=NO_JOINS
) -> Reduction:
    """The reduction of ``values`` (the whole clip, or one window of it) in one piece.

    ``target``: poses (POSES) or keyframe points (CURVES), None for a tolerance;
    ``slopes``: the capture's slopes ``(F, C)`` (default: of ``values``); ``ends``:
    the slopes at a window's ends where it joins another (:class:`_Problem`).
    """
    n_frames, n_ch = values.shape
    degrees = tolerance is not None and tolerance[0] == "max_deg"
    problem = _Problem(
        model,
        values,
        sensitivities(model, degrees=degrees, channels=~flat),
        handles,
        fit_values,
        degrees,
        flat,
        ends,
    )
    moving = ~flat
    if not moving.any():  # every channel constant: its two ends are exact
        return problem.poses(np.array([0, n_frames - 1], dtype=np.int64))
    # the DP places keys on the moving channels only; the flat ones take their two ends
    placed, weights = values[:, moving], problem.sens.weights[moving]
    # ALIGNED: segments through the capture's own tangents at the keys
    if handles == "ALIGNED":
        segments = Aligned(np.gradient(placed, axis=0) if slopes is None else slopes[:, moving])
    else:
        segments = FREE
    if mode == "POSES":
        lengths = default_lengths(mode, n_frames, n_ch, target, max_length)
        dp = PosesDP(pose_costs(placed, lengths, weights, segments=segments), lengths)
        if target is not None:
            return problem.poses(dp.keys(target))
        return _poses_tolerance(problem, dp, tolerance)
    n_moving = int(moving.sum())
    target = None if target is None else target - 2 * (n_ch - n_moving)
    lengths = default_lengths(mode, n_frames, n_moving, target, max_length)
    cost = curve_costs(placed, lengths, weights, segments=segments)
    if target is not None:
        return _curves_budget(problem, cost, lengths, target)
    return _curves_tolerance(problem, cost, lengths, tolerance)


# --- long clips: window by window -----------------------------------------------------------


class _Window:
    """An error model over some of the frames of ``model`` (``values``: those frames' rows)."""

    def __init__(self, model, values: np.ndarray):
        self.model, self.values, self.names = model, values, model.names

    def positions(self, values: np.ndarray) -> np.ndarray:
        return self.model.positions(values)

    def rotations(self, values: np.ndarray) -> np.ndarray:
        return self.model.rotations(values)


def _reduce_windows(model, values, flat, mode, handles, target, tolerance, fit_values, max_length, window):
    """A clip of more than ``window`` frames, reduced window by window and joined (module docstring)."""
    n_frames, n_ch = values.shape
    n_flat, n_moving = int(flat.sum()), int((~flat).sum())
    least = 1 if mode == "POSES" else n_moving  # a window's fewest segments: its two ends keyed
    most = None
    if target is not None:  # segments between keys to share: poses - 1, or moving keyframe points - 1 each
        segments = target - 1 if mode == "POSES" else target - 2 * n_flat - n_moving
        most = segments // least
    bounds = window_bounds(n_frames, window, most)
    n_windows = len(bounds) - 1
    if n_windows < 2:  # a budget too small to key every join
        return _reduce_piece(model, values, flat, mode, handles, target, tolerance, fit_values, max_length)
    if target is not None:
        shares = _shares(segments, np.diff(bounds), least)
        targets = shares + 1 if mode == "POSES" else shares + n_moving + 2 * n_flat
    if tolerance is not None and tolerance[0] == "mean_cm":  # the joins (exact) are in two windows
        tolerance = (tolerance[0], tolerance[1] * n_frames / (n_frames + n_windows - 1))
    parts = []
    for i, (a, b) in enumerate(itertools.pairwise(bounds.tolist())):
        lo = max(a - 1, 0)  # the capture's slopes: central differences across the joins
        slopes = np.gradient(values[lo : b + 2], axis=0)[a - lo : a - lo + b - a + 1]
        ends = (slopes[0] if i > 0 else None, slopes[-1] if i < n_windows - 1 else None)
        red = _reduce_piece(
            _Window(model, values[a : b + 1]), values[a : b + 1], flat, mode, handles,
            None if target is None else int(targets[i]), tolerance, fit_values, max_length, slopes, ends,
        )  # fmt: skip
        fit = red.fitted  # copied: its arrays are views of the whole solution of the window's fit
        copies = ([a.copy() for a in part] for part in (fit.values, fit.right, fit.left))
        parts.append((red.keys, bezier.Fit(*copies)))
        del red, fit
        heap.release_freed_memory()  # the window's tables: back to the system, not holes in the heap
    red = _joined(model, values, flat, mode, handles, fit_values, tolerance, bounds[:-1], parts)
    del parts
    heap.release_freed_memory()
    return red


def window_bounds(n_frames: int, window: int, most: int | None = None) -> np.ndarray:
    """The first frame of every window and the last frame: a clip cut in windows of about equal length,
    each of at most ``window`` frames (its ends included), or in ``most`` windows if fewer."""
    n_windows = max(1, -(-(n_frames - 1) // (window - 1)))
    if most is not None:
        n_windows = max(1, min(n_windows, most))
    return np.round(np.linspace(0, n_frames - 1, n_windows + 1)).astype(np.int64)


def _shares(total: int, sizes: np.ndarray, least: int) -> np.ndarray:
    """``total`` in integers in proportion to ``sizes`` (largest remainders), each at least ``least``."""
    exact = total * sizes / sizes.sum()
    share = np.maximum(np.floor(exact).astype(np.int64), least)
    rest = total - int(share.sum())
    for i in np.argsort(np.floor(exact) - exact, kind="stable")[: max(rest, 0)]:
        share[i] += 1
    while rest < 0:  # a share raised to ``least``: taken back from the largest
        share[int(np.argmax(share))] -= 1
        rest += 1
    return share


def _joined(model, values, flat, mode, handles, fit_values, tolerance, starts, parts) -> Reduction:
    """One reduction of the windows' ``parts`` (keys, fit), each from its frame in ``starts``.

    A join is the last key of one window and the first of the next, with the
    same value (the capture's): kept once.  A flat channel is keyed at the
    clip's two ends, as in one piece.
    """
    n_frames = len(values)
    keys, fitted = [], bezier.Fit([], [], [])
    for c in range(len(flat)):  # every window after the first without its first key (the join)
        keys.append(np.concatenate([k[c][int(a > 0) :] + a for (k, _), a in zip(parts, starts, strict=True)]))
        fitted.values.append(np.concatenate([f.values[c][int(i > 0) :] for i, (_, f) in enumerate(parts)]))
        fitted.right.append(np.concatenate([f.right[c] for _, f in parts]))
        fitted.left.append(np.concatenate([f.left[c] for _, f in parts]))
    if flat.any():
        ends = np.array([0, n_frames - 1], dtype=np.int64)
        whole = bezier.fit(values[:, flat], [ends] * int(flat.sum()), handles=handles, fit_values=fit_values)
        for j, c in enumerate(np.flatnonzero(flat).tolist()):
            keys[c] = ends
            fitted.values[c], fitted.right[c], fitted.left[c] = whole.values[j], whole.right[j], whole.left[j]
    degrees = tolerance is not None and tolerance[0] == "max_deg"

    def measure(evaluated):
        return frame_errors(model, evaluated, degrees=degrees)

    return Reduction(mode, handles, n_frames, list(model.names), keys, fitted, measure)


# --- budgets and tolerances -----------------------------------------------------------------


def _curves_budget(problem: _Problem, cost, lengths, target: int) -> Reduction:
    dp = CurvesDP(cost, lengths)
    under, over = curves_search(dp, lambda_scale(cost), target)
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
        red = _coverable_poses(problem, dp, k)
        if red is not None and (_holds(red, tolerance) or k == n_frames):
            hi, best = k, red
        else:
            lo, k = k, 2 * k
    while hi - lo > 1:  # then bisect (the DP's optimum is near monotone in K)
        mid = (lo + hi) // 2
        red = _coverable_poses(problem, dp, mid)
        if red is not None and _holds(red, tolerance):
            hi, best = mid, red
        else:
            lo = mid
    return best


def _coverable_poses(problem: _Problem, dp: PosesDP, k: int) -> Reduction | None:
    """The POSES result of ``k`` keys, or None where no ``k - 1`` of the DP's lengths add up to the clip."""
    return problem.poses(dp.keys(k)) if np.isfinite(dp.total(k)) else None


def _curves_tolerance(problem: _Problem, cost, lengths, tolerance, *, refine: int = 4) -> Reduction:
    kind, _ = tolerance
    n_frames = len(problem.values)
    dp = CurvesDP(cost, lengths)
    lams = np.logspace(-8, 4, 7) * lambda_scale(cost)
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
    exact_values = False
    for _ in range(n_frames * problem.values.shape[1]):  # insert keys where frames exceed the tolerance
        bad = _violations(best, tolerance)
        if not bad.any():
            return best
        keys = _insert_at(problem, best, bad, kind)
        if all(len(a) == len(b) for a, b in zip(keys, best.keys, strict=True)):
            # every exceeding frame already a key on its worst channels: key it on every channel, with
            # the key values on the data from now on (a frame keyed everywhere is then exact)
            exact_values = True
            frames = np.flatnonzero(bad)
            keys = [np.union1d(k, frames) for k in best.keys]
        best = problem.build("CURVES", keys, exact_values=exact_values)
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
