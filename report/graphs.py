"""The data behind the report's graphs, numpy only (no matplotlib, no bpy): testable arrays.

* :func:`channel_graph` — one Euler channel (joint, axis) of the capture and
  of each method's result over a frame range, with the key frames: the
  study's comparison graphs.  The values are each result's Euler channels
  (:meth:`Interpolation.channels`, what ``cli.py interpolate`` writes) shifted
  by whole turns for display only (:func:`unwrap_degrees`): a turn of 360° on
  one Euler angle is the same rotation, so no false ±180° jump is drawn and
  no real swing is hidden.
* :func:`joint_errors` — mean world-space error (cm) of every joint over the
  dropped frames: the per-joint bar chart.
* :func:`error_curves` — MPJPE against N per method, from evaluation rows.
* :data:`STUDY_PAIRS` — the four graphs of the study.

Frame numbers here are AMC frames counted from 1 (``index + 1``), as in
``cli.py render --frames``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..interp import euler as euler_angles
from ..interp.channels import Channels
from ..interp.keyframes import KeySchedule
from ..interp.kinematics import forward_kinematics
from ..interp.methods import Interpolation
from ..interp.metrics import Evaluator, joint_errors_cm
from ..io_asf_amc.skeleton import Skeleton

AXES = {"x": 0, "y": 1, "z": 2}

#: The study's four comparison graphs: (which channel, the two methods).
STUDY_PAIRS = (
    ("joint", ("LINEAR_EULER", "BEZIER_EULER")),
    ("joint", ("SLERP", "BEZIER_SLERP")),
    ("root", ("LINEAR_EULER", "SLERP")),
    ("root", ("BEZIER_EULER", "BEZIER_SLERP")),
)


def unwrap_degrees(values, reference=None) -> np.ndarray:
    """``values`` (degrees, 1-D) shifted by whole turns, each frame nearest the previous one.

    The first frame is taken nearest ``reference[0]`` when given (a method's
    curve starts on the capture's branch).  Rotations are unchanged: only
    multiples of 360° are added.
    """
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        return v.copy()
    out = np.empty_like(v)
    start = v[0] if reference is None else float(np.asarray(reference, dtype=np.float64)[0])
    out[0] = v[0] + 360.0 * np.round((start - v[0]) / 360.0)
    steps = np.diff(v)
    steps -= 360.0 * np.round(steps / 360.0)
    out[1:] = out[0] + np.cumsum(steps)
    # cumsum of wrapped steps drifts from v by whole turns only; snap back to exact v + k·360
    out = v + 360.0 * np.round((out - v) / 360.0)
    return out


def track_euler(quats, order: str, dof_mask, reference) -> np.ndarray:
    """Quaternions ``(R, 4)`` of one bone → Euler degrees ``(R, 3)`` that move as ``reference`` moves.

    :func:`interp.euler.follow` (frame 0 nearest ``reference[0]``): continuous,
    and on the capture's branch wherever the result follows the capture (keys
    are the capture itself), also through the fast swings near gimbal lock.
    """
    return np.degrees(euler_angles.follow(quats, order, dof_mask, np.radians(reference)))


@dataclass
class Series:
    """One curve of a channel graph."""

    method: str | None  # None: the capture
    label: str
    raw: np.ndarray  # (R,) the Euler channel as the method outputs it (``cli.py interpolate``), degrees
    values: np.ndarray  # (R,) as plotted (degrees): the same rotations, drawn continuously
    euler: np.ndarray  # (R, 3) the bone's three plotted angles (``values`` is one column)


@dataclass
class ChannelGraph:
    """One Euler channel of the capture and of several results over a frame range."""

    clip: str
    joint: str
    axis: str
    n_skip: int
    frames: np.ndarray  # (R,) AMC frame numbers (from 1)
    capture: Series
    results: list[Series] = field(default_factory=list)
    key_frames: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))  # within the range
    key_values: np.ndarray = field(default_factory=lambda: np.zeros(0))  # the capture there (plotted)
    gap: tuple[int, int] | None = None  # a gap graph's missing frames (AMC, from 1, inclusive)

    @property
    def title(self) -> str:
        if self.gap is not None:
            first, last = self.gap
            return (
                f"{self.clip}: {self.joint} {self.axis.upper()} rotation refilled over a "
                f"{last - first + 1}-frame whole-body gap (frames {first}–{last})"
            )
        names = " vs ".join(s.label for s in self.results)
        return f"{self.clip}: {self.joint} {self.axis.upper()} rotation, N = {self.n_skip} — {names}"

    def series(self, method: str | None) -> Series:
        if method is None:
            return self.capture
        return next(s for s in self.results if s.method == method.upper())


def clamp_range(frame_range, n_frames: int) -> tuple[int, int]:
    """A ``(first, last)`` AMC frame range (from 1) clipped to the clip; the whole clip when empty."""
    if frame_range is None:
        return 1, n_frames
    first, last = max(1, int(frame_range[0])), min(n_frames, int(frame_range[1]))
    return (first, last) if first <= last else (1, n_frames)


def _unwrap_columns(euler, reference) -> np.ndarray:
    return np.stack([unwrap_degrees(euler[:, c], reference[:, c]) for c in range(3)], axis=-1)


def channel_graph(
    clip: str,
    capture: Channels,
    results: dict[str, Interpolation],
    schedule: KeySchedule,
    joint: str,
    axis: str,
    frame_range=None,
    *,
    labels: dict[str, str] | None = None,
) -> ChannelGraph:
    """The graph data of ``joint``'s ``axis`` rotation: capture, each result (method id → result), keys.

    Euler results (Linear/Bezier Euler, Blender's F-curves) are drawn as they
    are, up to whole turns (:func:`unwrap_degrees`); quaternion results are
    decomposed along the capture (:func:`track_euler`).  ``raw`` keeps what
    :meth:`Interpolation.channels` gives (the AMC ``cli.py interpolate`` writes).
    The schedule's keys inside ``frame_range`` (AMC frames from 1, clipped to
    the clip) are marked.
    """
    b, c = capture.index(joint), AXES[axis.lower()]
    first, last = clamp_range(frame_range, capture.n_frames)
    idx = np.arange(first - 1, last)
    euler_in = _unwrap_columns(capture.euler[idx, b], capture.euler[idx[:1], b])
    n_skip = int(schedule.segment_lengths.max() - 1) if schedule.n_keys > 1 else 0
    capture_series = Series(None, "Input", capture.euler[idx, b, c], euler_in[:, c], euler_in)
    graph = ChannelGraph(clip, joint, axis.lower(), n_skip, idx + 1, capture_series)
    labels = labels or {}
    for method, result in results.items():
        out = result.channels()
        raw3 = out.euler[idx, b]
        if getattr(result, "_euler", None) is not None:  # an Euler method: its own curves
            euler = _unwrap_columns(raw3, euler_in)
        else:
            euler = track_euler(result.rotations[idx, b], capture.orders[b], capture.dof_mask[b], euler_in)
        name = method.upper()
        graph.results.append(Series(name, labels.get(method, method), raw3[:, c], euler[:, c], euler))
    keys = schedule.keys[(schedule.keys >= first - 1) & (schedule.keys <= last - 1)]
    graph.key_frames = keys + 1
    graph.key_values = euler_in[keys - (first - 1), c]
    return graph


def gap_graph(
    clip: str,
    capture: Channels,
    fills: dict[str, Channels],
    first: int,
    last: int,
    joint: str,
    axis: str,
    *,
    context: int | None = None,
    labels: dict[str, str] | None = None,
) -> ChannelGraph:
    """One Euler channel of the capture and of each refill (method id → the filled clip's Euler
    channels, e.g. :attr:`interp.gaps.GapFill.channels`) around the gap ``first..last`` (0-based).

    Shown: ``context`` frames each side (default: the gap's length), clipped to the clip; each fill's
    values are its channels up to whole turns (:func:`unwrap_degrees`, from the capture's branch).
    """
    b, c = capture.index(joint), AXES[axis.lower()]
    pad = last - first + 1 if context is None else int(context)
    idx = np.arange(max(first - pad, 0), min(last + pad, capture.n_frames - 1) + 1)
    euler_in = _unwrap_columns(capture.euler[idx, b], capture.euler[idx[:1], b])
    capture_series = Series(None, "Input", capture.euler[idx, b, c], euler_in[:, c], euler_in)
    graph = ChannelGraph(clip, joint, axis.lower(), 0, idx + 1, capture_series, gap=(first + 1, last + 1))
    labels = labels or {}
    for method, filled in fills.items():
        raw3 = filled.euler[idx, b]
        euler = _unwrap_columns(raw3, euler_in)
        name = method.upper()
        graph.results.append(Series(name, labels.get(method, method), raw3[:, c], euler[:, c], euler))
    return graph


def study_graphs(
    clip: str,
    capture: Channels,
    results: dict[str, Interpolation],
    schedule: KeySchedule,
    *,
    joint: str = "lfemur",
    axis: str = "x",
    frames=(600, 800),
    root_axis: str = "z",
    root_frames=(200, 500),
    extra: tuple[str, ...] = (),
    labels: dict[str, str] | None = None,
) -> list[ChannelGraph]:
    """The four comparison graphs of the study (:data:`STUDY_PAIRS`), plus ``extra`` methods on each.

    Pairs whose methods are not all in ``results`` are left out.
    """
    graphs = []
    for which, pair in STUDY_PAIRS:
        if not all(m in results for m in pair):
            continue
        chosen = {m: results[m] for m in (*pair, *extra) if m in results}
        bone, ax, rng = (joint, axis, frames) if which == "joint" else ("root", root_axis, root_frames)
        graphs.append(channel_graph(clip, capture, chosen, schedule, bone, ax, rng, labels=labels))
    return graphs


def joint_errors(evaluator: Evaluator, result: Interpolation) -> np.ndarray:
    """Mean world-space error (cm) of every joint ``(B,)`` (``Channels.names`` order) over dropped frames."""
    d = result.schedule.dropped
    if not d.any():
        return np.zeros(evaluator.channels.n_bones)
    rebuilt = forward_kinematics(
        evaluator.skeleton,
        evaluator.channels,
        rotations_q=result.rotations[d],
        translation=result.translation[d],
    )
    return joint_errors_cm(evaluator.truth_positions[d], rebuilt, evaluator.skeleton).mean(axis=0)


def error_curves(rows: list[dict], clip: str | None = None, key: str = "mpjpe_mean_cm") -> dict[str, tuple]:
    """Per method: ``(Ns, values)`` sorted by N, from evaluation rows (one clip, or the mean over clips)."""
    acc: dict[str, dict[int, list[float]]] = {}
    for r in rows:
        if clip is not None and r["clip"] != clip:
            continue
        acc.setdefault(r["method"], {}).setdefault(int(r["N"]), []).append(float(r[key]))
    out = {}
    for method, by_n in acc.items():
        ns = np.array(sorted(by_n))
        out[method] = (ns, np.array([np.mean(by_n[n]) for n in ns]))
    return out


def best_rows(rows: list[dict], key: str = "mpjpe_mean_cm") -> dict[tuple, dict]:
    """The row with the lowest ``key`` per ``(clip, N)``."""
    best: dict[tuple, dict] = {}
    for r in rows:
        g = (r["clip"], int(r["N"]))
        if g not in best or r[key] < best[g][key]:
            best[g] = r
    return best


def joint_names(skeleton: Skeleton) -> list[str]:
    """The joints of :func:`joint_errors` (the root's position, then every bone's end)."""
    return list(skeleton.bone_names)
