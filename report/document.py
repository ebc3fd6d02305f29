"""The analysis report: graphs (matplotlib, PNG + SVG), ``report.md`` and ``report.csv``.

Run through ``python cli.py report ASF AMC [ASF AMC …] --out DIR`` (the
command line is there); this module is the report's computation loop and its
drawing.  The graph data comes from :mod:`.graphs` (numpy,
tested); only this file imports matplotlib, and it is not part of the
extension zip (``tools/`` is excluded from the build).
"""

from __future__ import annotations

import math
import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.patheffects as path_effects  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

from ..interp import keyframes, methods  # noqa: E402
from ..interp.metrics import ROW_COLUMNS, SUMMARY_COLUMNS, Evaluator  # noqa: E402
from ..io_asf_amc.files import atomic_write, write_text  # noqa: E402
from ..view import palette  # noqa: E402
from . import gap_bench, reduction  # noqa: E402
from . import gaps as gap_study  # noqa: E402
from . import graphs as graph_data  # noqa: E402
from .evaluation import relative, write_csv  # noqa: E402

BLENDER = "BLENDER_FCURVE"
BLENDER_LABEL = "Blender F-curves"
BLENDER_REFILL = "Blender's refill (F-curves)"
DPI = 100
#: Figure sizes in inches; PNGs are these × :data:`DPI` pixels exactly.
CHANNEL_SIZE = (10.0, 4.5)
ERROR_SIZE = (8.0, 5.0)
JOINT_SIZE = (14.0, 5.0)
REDUCTION_SIZE = (11.0, 5.0)
GAP_SIZE = (9.0, 5.0)
CSV_COLUMNS = (*ROW_COLUMNS, "mpjpe_vs_slerp", "mpjpe_vs_blender")


def label(method: str) -> str:
    if method.upper() == BLENDER:
        return BLENDER_LABEL
    if method.lower() in reduction.LABELS:
        return reduction.LABELS[method.lower()]
    if method.upper() in gap_study.LABELS:
        return gap_study.LABELS[method.upper()]
    return methods.get_method(method).label


# --- the computation -----------------------------------------------------------------------------


@dataclass
class ClipStudy:
    """Everything the report shows about one clip."""

    name: str
    n_frames: int
    rows: list[dict] = field(default_factory=list)
    graphs: list[graph_data.ChannelGraph] = field(default_factory=list)
    joints: list[str] = field(default_factory=list)
    joint_errors: dict[str, np.ndarray] = field(default_factory=dict)  # method → (J,) cm at N = n_graph
    #: (N, method as in rows) → (geodesic degrees (D, B'), per-frame MPJPE (D,) cm): what rows summarise
    samples: dict[tuple, tuple] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)  # shown under the clip's heading
    reduction: list[dict] = field(default_factory=list)  # :data:`reduction.POINT_COLUMNS` rows, --reduce
    gaps: gap_study.GapStudy | None = None  # the Fill Gaps section, --gaps


#: The channel graphs' default AMC frame ranges (from 1), used where the clip is long enough.
DEFAULT_GRAPH_FRAMES = {"frames": (600, 800), "root_frames": (200, 500)}


@dataclass
class ReportOptions:
    """What a report studies: the methods, the N of the error table and of the graphs, and more."""

    methods: list[str]
    ns: list[int]
    n_graph: int  # the N of the channel graphs and per-joint errors
    keep_last: bool = True  # the last frame stays a key
    budgets: list[float] = field(default_factory=list)  # the key-reduction section's fractions of keys kept
    graphs: dict | None = None  # graph ranges: joint, axis, frames, root_axis, root_frames (graph_ranges)
    argv: list[str] | None = None  # the command line, quoted in the report
    gaps: list[int] = field(default_factory=list)  # the Fill Gaps section's gap lengths (frames)
    gap_trials: int = 20  # seeded gaps per length and clip
    gap_seed: int = 0


def graph_ranges(options: dict | None, name: str, n_frames: int) -> tuple[dict, list[str]]:
    """``options`` with every graph range set for a clip of ``n_frames`` frames, and notes for the report.

    A range the user gave is kept (the command line checked it against the
    clip); a default that does not fit the clip becomes a window of the same
    length (at most the clip) in its middle, and a note says so.
    """
    options = dict(options or {})
    notes = []
    for key, (first, last) in DEFAULT_GRAPH_FRAMES.items():
        if options.get(key) is not None:
            continue
        if last <= n_frames:
            options[key] = (first, last)
            continue
        length = min(last - first, n_frames - 1)
        start = 1 + (n_frames - 1 - length) // 2
        options[key] = (start, start + length)
        what = "channel" if key == "frames" else "root"
        notes.append(
            f"*{name}*: the default {what} graph frames {first}-{last} are past its {n_frames} frames: "
            f"frames {start}-{start + length} are shown."
        )
    return options, notes


def _ratios(group: list[dict]) -> None:
    ref = {r["method"]: r["mpjpe_mean_cm"] for r in group}
    for r in group:
        for col, m in (("mpjpe_vs_slerp", "slerp"), ("mpjpe_vs_blender", BLENDER.lower())):
            r[col] = relative(r["mpjpe_mean_cm"], ref.get(m))


def study_clip(
    name, skeleton, channels, options: ReportOptions, *, baseline=None, progress=None
) -> ClipStudy:
    """Evaluate every method (and ``baseline(schedule)``, Blender's) at every N; graph data at ``n_graph``."""
    evaluator = Evaluator(skeleton, channels)
    out = ClipStudy(name, channels.n_frames, joints=graph_data.joint_names(skeleton))
    graph_options, out.notes = graph_ranges(options.graphs, name, channels.n_frames)
    ns, n_graph = options.ns, options.n_graph
    for n in sorted(set(ns) | {n_graph}):
        schedule = keyframes.uniform(channels.n_frames, n, keep_last=options.keep_last)
        results = {}
        for m in options.methods:
            results[m.upper()] = methods.run(channels, schedule, m)
            if progress:
                progress.step(f"{name} N={n} {m}")
        if baseline is not None:
            results[BLENDER] = baseline(schedule)
            if progress:
                progress.step(f"{name} N={n} blender")
        errors = {m: evaluator.errors(r) for m, r in results.items()}
        group = [evaluator.score(r, errors[m]).row(name, n, m.lower()) for m, r in results.items()]
        _ratios(group)
        if n in ns:
            out.rows.extend(group)
            out.samples.update({(n, m.lower()): e for m, e in errors.items()})
        if n == n_graph:
            extra = (BLENDER,) if BLENDER in results else ()
            labels = {m: label(m) for m in results}
            out.graphs = graph_data.study_graphs(
                name, channels, results, schedule, extra=extra, labels=labels, **graph_options
            )
            out.joint_errors = {m: graph_data.joint_errors(evaluator, r) for m, r in results.items()}
    return out


def _clip_reduction(name, skeleton, channels, options: ReportOptions, clip, progress) -> list[dict]:
    """The clip's key-reduction points; Blender's Decimate on ``clip`` (the baseline's) if there is one."""
    decimate = None if clip is None else (lambda keep: clip.decimate(channels, keep))
    return reduction.reduction_points(
        name,
        skeleton,
        channels,
        sorted(options.budgets),
        method_ids=options.methods,
        keep_last=options.keep_last,
        progress=progress,
        decimate=decimate,
    )


# --- drawing -------------------------------------------------------------------------------------

_STROKE = [path_effects.withStroke(linewidth=3.2, foreground="0.25")]
_REDUCTION_STYLE = {
    "reduce_poses": dict(color=palette.hex_color("reduce_poses"), lw=2.6, marker="s", ms=6, zorder=4),
    "reduce_curves": dict(color=palette.hex_color("reduce_curves"), lw=2.6, marker="s", ms=6, zorder=4),
    reduction.DECIMATE: dict(
        color=palette.hex_color(reduction.DECIMATE), lw=2.2, ls=(0, (5, 2)), marker="D", ms=6, zorder=3
    ),
}


def _style(method: str | None) -> dict:
    if method is None:
        return dict(color=palette.hex_color(None), lw=3.0, alpha=0.9, zorder=1)
    if method.lower() in _REDUCTION_STYLE:
        return dict(_REDUCTION_STYLE[method.lower()])
    if method.upper() == BLENDER:
        return dict(color=palette.hex_color(BLENDER), lw=1.8, ls=(0, (5, 2)), path_effects=_STROKE, zorder=3)
    if method.upper() == gap_study.G.AUTO:  # dotted: the method it chose shows through
        return dict(color=palette.hex_color(method), lw=2.0, ls=(0, (1.5, 1.5)), zorder=4)
    return dict(color=palette.hex_color(method), lw=1.7, zorder=2)


def _save(fig, stem: Path) -> list[Path]:
    paths = [stem.with_suffix(".png"), stem.with_suffix(".svg")]
    try:
        with atomic_write(paths[0]) as f:
            fig.savefig(f, format="png", dpi=DPI)
        with atomic_write(paths[1]) as f:
            fig.savefig(f, format="svg")
    finally:
        plt.close(fig)
    return paths


def draw_channel(graph: graph_data.ChannelGraph, stem: Path) -> list[Path]:
    fig, ax = plt.subplots(figsize=CHANNEL_SIZE, dpi=DPI, layout="constrained")
    for k in graph.key_frames:
        ax.axvline(k, color="0.85", lw=0.8, zorder=0)
    if graph.gap is not None:
        first, last = graph.gap
        gap = f"gap (frames {first}–{last})"
        ax.axvspan(first - 0.5, last + 0.5, color="0.88", lw=0, zorder=0, label=gap)
    ax.plot(graph.frames, graph.capture.values, label="Input (capture)", **_style(None))
    shown = slice(None)
    if graph.gap is not None:  # a refill is the capture outside its gap: drawn from the frame before to after
        shown = (graph.frames >= graph.gap[0] - 1) & (graph.frames <= graph.gap[1] + 1)
    for s in graph.results:
        ax.plot(graph.frames[shown], s.values[shown], label=s.label, **_style(s.method))
    if len(graph.key_frames):
        ax.plot(
            graph.key_frames,
            graph.key_values,
            "o",
            ms=5.5,
            mfc="white",
            mec="black",
            mew=1.2,
            zorder=4,
            label=f"keys (1 frame in {graph.n_skip + 1})",
        )
    ax.set_title(graph.title, fontsize=11)
    ax.set_xlabel("frame")
    ax.set_ylabel(f"{graph.joint} r{graph.axis} (degrees, unwrapped)")
    ax.set_xlim(graph.frames[0], graph.frames[-1])
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=9, framealpha=0.9)
    return _save(fig, stem)


def draw_error_curves(curves: dict[str, tuple], title: str, stem: Path) -> list[Path]:
    fig, ax = plt.subplots(figsize=ERROR_SIZE, dpi=DPI, layout="constrained")
    ns = sorted({int(n) for x, _ in curves.values() for n in x})
    for m, (x, y) in curves.items():
        ax.plot(x, y, marker="o", ms=4, label=label(m), **_style(m))
    ax.set_xticks(ns)
    ax.set_xlabel("N (frames dropped between keys)")
    ax.set_ylabel("MPJPE (cm)")
    ax.set_title(title, fontsize=11)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9)
    return _save(fig, stem)


def gap_label(method: str) -> str:
    return BLENDER_REFILL if method.upper() == BLENDER else label(method)


def draw_gap_errors(curves: dict[str, tuple], title: str, stem: Path) -> list[Path]:
    """MPJPE on the gap frames against gap length per fill method (log-log), Blender's refill dashed."""
    fig, ax = plt.subplots(figsize=GAP_SIZE, dpi=DPI, layout="constrained")
    lengths = sorted({int(n) for x, _ in curves.values() for n in x})
    for m, (x, y) in curves.items():
        style = _style(m)
        if m.upper() == BLENDER:
            style.update(lw=2.4, zorder=5)
        ax.plot(x, y, marker="o", ms=4, label=gap_label(m), **style)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xticks(lengths, [str(n) for n in lengths])
    ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
    ax.yaxis.set_major_locator(matplotlib.ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("gap length (frames missing, 120 fps)")
    ax.set_ylabel("MPJPE on the gap frames (cm)")
    ax.set_title(title, fontsize=11)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return _save(fig, stem)


def draw_joint_errors(clip: ClipStudy, n: int, stem: Path) -> list[Path]:
    fig, ax = plt.subplots(figsize=JOINT_SIZE, dpi=DPI, layout="constrained")
    items = list(clip.joint_errors.items())
    x = np.arange(len(clip.joints))
    width = 0.85 / max(len(items), 1)
    for i, (m, e) in enumerate(items):
        style = {"color": palette.hex_color(m)}
        if m == BLENDER:
            style.update(edgecolor="0.25", linewidth=0.6)
        ax.bar(x + (i - (len(items) - 1) / 2) * width, e, width, label=label(m), **style)
    ax.set_xticks(x, clip.joints, rotation=60, ha="right", fontsize=8)
    ax.set_xlim(-0.6, len(x) - 0.4)
    top = max((float(np.max(e)) for _, e in items), default=1.0)
    ax.set_ylim(0, 1.2 * top if top > 0 else 1.0)  # room for the legend
    ax.set_ylabel("mean position error (cm)")
    ax.set_title(f"{clip.name}: error per joint over the dropped frames, N = {n}", fontsize=11)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8, ncol=4)
    return _save(fig, stem)


def reduction_curves(points: list[dict]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Method → (kept fractions, MPJPE means) by budget; over several clips, the mean of the clips."""
    out = {}
    for m in dict.fromkeys(p["method"] for p in points):
        budgets = sorted({p["budget"] for p in points if p["method"] == m})
        group = [[p for p in points if p["method"] == m and p["budget"] == b] for b in budgets]
        out[m] = (
            np.array([np.mean([p["kept"] for p in g]) for g in group]),
            np.array([np.mean([p["mpjpe_mean_cm"] for p in g]) for g in group]),
        )
    return out


def draw_reduction(points: list[dict], title: str, stem: Path) -> list[Path]:
    """MPJPE over every frame against the keys kept (%), log-log: uniform keys per method, reductions."""
    fig, ax = plt.subplots(figsize=REDUCTION_SIZE, dpi=DPI, layout="constrained")
    for m, (x, y) in reduction_curves(points).items():
        style = _style(m)
        style.setdefault("marker", "o")
        style.setdefault("ms", 4)
        ax.plot(
            100 * x, y, label=label(m) if m in reduction.LABELS else f"{label(m)} (uniform keys)", **style
        )
    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(matplotlib.ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("keys kept (% of keyframe points: rotation and root location channels × frames)")
    ax.set_ylabel("MPJPE mean over every frame (cm)")
    ax.set_title(title, fontsize=11)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return _save(fig, stem)


# --- tables --------------------------------------------------------------------------------------

_MD_COLUMNS = (
    ("geo_mean_deg", "geodesic mean °", "{:.3f}"),
    ("geo_p95_deg", "p95 °", "{:.3f}"),
    ("geo_max_deg", "max °", "{:.2f}"),
    ("mpjpe_mean_cm", "MPJPE mean cm", "{:.3f}"),
    ("mpjpe_p95_cm", "p95 cm", "{:.3f}"),
    ("mpjpe_max_cm", "max cm", "{:.2f}"),
    ("mpjpe_vs_slerp", "vs SLERP", "{:.3f}"),
    ("mpjpe_vs_blender", "vs Blender", "{:.3f}"),
)
_LOWER_IS_BETTER = set(SUMMARY_COLUMNS)


def markdown_table(rows: list[dict], *, with_clip: bool = True) -> str:
    """Rows grouped by (clip, N); in each group the lowest value of every error column in bold,
    and the method with the lowest mean MPJPE."""
    head = (["clip"] if with_clip else []) + ["N", "method"] + [h for _, h, _ in _MD_COLUMNS]
    lines = [
        "| " + " | ".join(head) + " |",
        "|" + "|".join("---" if h in ("clip", "method") else "---:" for h in head) + "|",
    ]
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["clip"], int(r["N"])), []).append(r)
    for group in groups.values():
        best = {c: min(r[c] for r in group) for c in _LOWER_IS_BETTER}
        for r in group:
            cells = ([r["clip"]] if with_clip else []) + [str(r["N"])]
            name = label(r["method"])
            cells.append(f"**{name}**" if r["mpjpe_mean_cm"] == best["mpjpe_mean_cm"] else name)
            for c, _, fmt in _MD_COLUMNS:
                text = fmt.format(r[c]) if math.isfinite(r.get(c, float("nan"))) else "–"
                cells.append(f"**{text}**" if c in best and r[c] == best[c] else text)
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


_POOLED = {"geo_p95_deg": 0, "mpjpe_p95_cm": 1}  # p95 column → index in a samples pair


def summary_rows(rows: list[dict], samples: list[dict] | None = None) -> list[dict]:
    """Per (N, method) over the clips: means averaged (every clip weighs the same), max the worst
    of all clips, p95 of all (frame, bone) geodesic and all per-frame MPJPE samples pooled.

    ``samples``: one :attr:`ClipStudy.samples` per clip; without them the p95 columns are NaN.
    """
    acc: dict[tuple, list[dict]] = {}
    for r in rows:
        acc.setdefault((int(r["N"]), r["method"]), []).append(r)
    out = []
    for (n, m), group in sorted(acc.items(), key=lambda kv: kv[0][0]):
        row = {"clip": "all clips", "N": n, "method": m}
        for c in SUMMARY_COLUMNS:
            values = [g[c] for g in group]
            if c.endswith("_max_deg") or c.endswith("_max_cm"):
                row[c] = float(np.max(values))
            elif c in _POOLED:
                pooled = [s[(n, m)][_POOLED[c]].ravel() for s in samples or () if (n, m) in s]
                pooled = [p for p in pooled if p.size]
                ok = samples is not None and len(pooled) > 0
                row[c] = float(np.percentile(np.concatenate(pooled), 95)) if ok else float("nan")
            else:
                row[c] = float(np.mean(values))
        out.append(row)
    groups: dict[int, list[dict]] = {}
    for r in out:
        groups.setdefault(r["N"], []).append(r)
    for group in groups.values():
        _ratios(group)
    return out


def best_per_n(summary: list[dict]) -> list[str]:
    lines = []
    for (_, n), best in sorted(graph_data.best_rows(summary).items(), key=lambda kv: kv[0][1]):
        ratio = best.get("mpjpe_vs_blender", float("nan"))
        vs = f", {ratio:.2f}× Blender's F-curves" if math.isfinite(ratio) else ""
        lines.append(f"- N = {n}: **{label(best['method'])}**, {best['mpjpe_mean_cm']:.3f} cm{vs}")
    return lines


def _fmt(value, spec: str) -> str:
    return spec.format(value) if isinstance(value, float) and math.isfinite(value) else "–"


def reduction_table(points: list[dict], *, with_clip: bool = True) -> str:
    """Every method at every budget: keyframe points, fraction kept, MPJPE over every frame, vs Decimate."""
    head = (["clip"] if with_clip else []) + [
        "budget",
        "method",
        "N",
        "keys",
        "kept %",
        "MPJPE mean cm",
        "p95 cm",
        "max cm",
        "vs Decimate",
    ]
    lines = [
        "| " + " | ".join(head) + " |",
        "|" + "|".join("---" if h in ("clip", "method") else "---:" for h in head) + "|",
    ]
    groups: dict[tuple, list[dict]] = {}
    for p in points:
        groups.setdefault((p["clip"], p["budget"]), []).append(p)
    for group in groups.values():
        dec = next((p["mpjpe_mean_cm"] for p in group if p["method"] == reduction.DECIMATE), None)
        best = min(p["mpjpe_mean_cm"] for p in group)
        for p in group:
            name = label(p["method"])
            mean = f"{p['mpjpe_mean_cm']:.3f}"
            cells = ([p["clip"]] if with_clip else []) + [
                f"{100 * p['budget']:.1f} %",
                f"**{name}**" if p["mpjpe_mean_cm"] == best else name,
                str(p["N"]),
                str(p["keys"]),
                f"{100 * p['kept']:.2f}",
                f"**{mean}**" if p["mpjpe_mean_cm"] == best else mean,
                _fmt(p["mpjpe_p95_cm"], "{:.3f}"),
                _fmt(p["mpjpe_max_cm"], "{:.2f}"),
                _fmt(p["mpjpe_mean_cm"] / dec if dec else float("nan"), "{:.3f}"),
            ]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def mean_points(points: list[dict]) -> list[dict]:
    """Per (budget, method) over the clips: keys summed, kept fraction and errors the mean of the clips."""
    acc: dict[tuple, list[dict]] = {}
    for p in points:
        acc.setdefault((p["budget"], p["method"]), []).append(p)
    out = []
    for (budget, m), group in acc.items():
        row = {
            "clip": "all clips",
            "budget": budget,
            "method": m,
            "N": group[0]["N"],
            "keys": sum(p["keys"] for p in group),
        }
        for c in ("kept", "mpjpe_mean_cm", "mpjpe_p95_cm", "mpjpe_max_cm", "geo_mean_deg", "seconds"):
            row[c] = float(np.mean([p[c] for p in group]))
        out.append(row)
    return out


def reduction_summary(points: list[dict]) -> str:
    """One line per budget: the best uniform interpolator, POSES, CURVES, Decimate, and ours / Decimate."""
    head = "| budget | best uniform keys | cm | POSES | CURVES | Decimate | POSES / Dec. | CURVES / Dec. |"
    lines = [head, "|---:|---|---:|---:|---:|---:|---:|---:|"]
    for budget in sorted({p["budget"] for p in points}):
        group = {p["method"]: p["mpjpe_mean_cm"] for p in points if p["budget"] == budget}
        uniform = {m: v for m, v in group.items() if m not in reduction.LABELS}
        best = min(uniform, key=uniform.get) if uniform else None
        dec = group.get(reduction.DECIMATE)
        poses, curves = group.get("reduce_poses", float("nan")), group.get("reduce_curves", float("nan"))

        def ratio(v, dec=dec):
            return _fmt(v / dec, "{:.3f}") if dec else "–"

        lines.append(
            f"| {100 * budget:.1f} % | {label(best) if best else '–'} | "
            f"{_fmt(uniform[best], '{:.3f}') if best else '–'} | {poses:.3f} | {curves:.3f} | "
            f"{_fmt(dec, '{:.3f}') if dec else '–'} | {ratio(poses)} | {ratio(curves)} |"
        )
    return "\n".join(lines)


REDUCTION_NOTE = (
    "Keys are counted the same way for every method: keyframe points summed over the rotation and root "
    "location channels — for the interpolators and Reduce Keys the AMC dof channels and the root "
    "translation (uniform keys: every channel keyed every N + 1 frames, N nearest the budget); for "
    "Blender's Decimate its F-curves on the imported armature, as a fraction of the source action's "
    "keyframe points. *kept %*: that fraction. Errors over every frame of the clip against the capture "
    "(a reduced key is refitted, so key frames count too). Reduce Keys: POSES and CURVES of "
    "`interp.reduce` with FREE handles, as `cli.py reduce`. *vs Decimate*: mean MPJPE / Decimate's. "
    "Data: [reduction.csv](reduction.csv)."
)


def gap_table(rows: list[dict]) -> str:
    """Method × gap length: MPJPE on the gap frames (cm) and, with Blender's refill, its ratio to Blender's;
    the lowest of each length in bold."""
    lengths = sorted({r["gap"] for r in rows})
    cell = {(r["method"], r["gap"]): r for r in rows}
    best = {n: min(r["mpjpe_cm"] for r in rows if r["gap"] == n) for n in lengths}
    lines = [
        "| method | " + " | ".join(f"{n} frames" for n in lengths) + " |",
        "|---|" + "---:|" * len(lengths),
    ]
    for m in dict.fromkeys(r["method"] for r in rows):
        cells = []
        for n in lengths:
            r = cell.get((m, n))
            if r is None:
                cells.append("–")
                continue
            text = f"{r['mpjpe_cm']:.3f}"
            text = f"**{text}**" if r["mpjpe_cm"] == best[n] else text
            if math.isfinite(r["vs_blender"]) and m != BLENDER.lower():
                text += f" ({r['vs_blender']:.2f}×)"
            cells.append(text)
        lines.append(f"| {gap_label(m)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def gap_note(blender: bool, trials: int, seed: int) -> str:
    what = (
        "Blender's refill (dashed): the clip imported with Euler bones, the gap frames' keys deleted on "
        "every rotation and root location F-curve, the keys left Bezier with auto-clamped handles, evaluated "
        "by Blender; a one-limb trial takes the limb's bones from it (F-curves are per channel). "
        "*(0.45×)*: MPJPE relative to Blender's refill on the same gaps."
        if blender
        else "*Blender's refill*: not included (no `bpy` in this Python, or `--no-blender-baseline`)."
    )
    return (
        f"Seeded random gaps (seed {seed}), {trials} per gap length and clip (where the clip holds the gap "
        f"and {gap_bench.MARGIN} known frames each side): even trials the whole body, odd ones one limb "
        "(a leg or an arm). Each method refills the gap from the capture around it (`interp.gaps.fill`, "
        "as `cli.py fill`: the quaternion methods on the bones' world rotations and the joints' positions, "
        "the pose fitted to both); the score is the MPJPE "
        "(cm) over the gap's frames, the mean over the trials. "
        "Pattern fill: the best-matching stretch of the same clip blended onto the gap's ends; auto: per "
        f"gap, the C2 spline, averaged with pattern fill on gaps of {gap_study.G.AUTO_PATTERN_MIN} frames "
        f"or more where the clip holds a match. {what} The gap graphs: one whole-body gap of "
        f"{gap_study.GRAPH_LENGTH} frames in the middle of each clip (shaded). Data, with the boundary "
        "accelerations against the capture's 99th percentile: [gaps.csv](gaps.csv)."
    )


# --- the whole report ----------------------------------------------------------------------------


def _link(path: Path, out: Path) -> str:
    return path.relative_to(out).as_posix()


def _figure(alt: str, stem: Path, out: Path) -> str:
    return f"![{alt}]({_link(stem, out)}.png) ([SVG]({_link(stem, out)}.svg))"


def gap_section(clips: list[ClipStudy], out: Path, graphs_dir: Path, notes=()) -> list[str]:
    """The Fill Gaps section's Markdown lines, its figures and ``gaps.csv`` (nothing without clips)."""
    if not clips:
        return []
    rows = [r for c in clips for r in c.gaps.rows]
    write_csv(out / "gaps.csv", rows, gap_study.CSV_COLUMNS)
    md = ["## Fill Gaps: error against gap length", ""]
    for note in notes:
        md += [note, ""]
    if len(clips) > 1:
        mean = gap_study.mean_rows(rows)
        stem = graphs_dir / "all_gaps"
        title = "MPJPE on the gap frames against gap length, mean of the clips"
        draw_gap_errors(gap_study.curves(mean), title, stem)
        md += ["Mean of the clips (each clip weighing the same):", "", gap_table(mean), ""]
        md += [_figure("MPJPE against gap length", stem, out), ""]
    for c in clips:
        md += [f"### {c.name}: gaps", "", gap_table(c.gaps.rows), ""]
        stem = graphs_dir / f"{c.name}_gaps"
        title = f"{c.name}: MPJPE on the gap frames against gap length"
        draw_gap_errors(gap_study.curves(c.gaps.rows), title, stem)
        md += [_figure("MPJPE against gap length", stem, out), ""]
        g = c.gaps.graph
        if g is None:
            continue
        first, last = g.gap
        stem = graphs_dir / f"{c.name}_{g.joint}_r{g.axis}_gap{last - first + 1}"
        draw_channel(g, stem)
        md += [_figure(g.title, stem, out), ""]
        chosen = c.gaps.filled.get(gap_study.G.AUTO)
        if chosen:
            f = chosen[0]
            used = gap_study.G.PATTERN in f.method
            match = ""
            if f.match:
                source = f"the clip's frames from {f.match[0] + 1}, {f.match[1]:.2f}° RMS match"
                match = f" ({source})" if used else f" (the best pattern, {source}, not taken)"
            md += [f"Auto on this gap: `{f.method.lower()}`{match}.", ""]
    return md


def write_report(
    clips: list[ClipStudy],
    out: Path,
    *,
    n_graph: int,
    ns,
    command: str = "",
    notes=(),
    reduction_notes=(),
    gap_notes=(),
) -> Path:
    """Graphs into ``out/graphs``, ``out/report.md``, ``out/report.csv``; returns the report path."""
    graphs_dir = out / "graphs"
    graphs_dir.mkdir(parents=True, exist_ok=True)
    rows = [r for c in clips for r in c.rows]
    write_csv(out / "report.csv", rows, CSV_COLUMNS)
    md = ["# Keyframe interpolation report", ""]
    if command:
        md += [f"Made by `{command}`.", ""]
    md += [
        f"Clips: {', '.join(f'{c.name} ({c.n_frames} frames)' for c in clips)}. "
        f"N = frames dropped between keys ({', '.join(map(str, ns))}); errors on dropped frames only: "
        "geodesic angle of every bone's local rotation (°), MPJPE = mean world distance of the joints (cm). "
        "Bold: the lowest value of each column per clip and N; the method in bold has the lowest mean MPJPE. "
        "*vs SLERP*, *vs Blender*: mean MPJPE relative to SLERP and to Blender's own F-curves. "
        "Data: [report.csv](report.csv).",
        "",
        *notes,
    ]
    points = [p for c in clips for p in c.reduction]
    if points:
        write_csv(out / "reduction.csv", points, reduction.POINT_COLUMNS)
        md += ["## Key reduction against uniform keys", "", REDUCTION_NOTE, ""]
        for note in reduction_notes:
            md += [note, ""]
        if len(clips) > 1:
            stem = graphs_dir / "all_reduction"
            draw_reduction(points, "MPJPE against the keys kept, mean of the clips", stem)
            link = f"![MPJPE against keys kept]({_link(stem, out)}.png) ([SVG]({_link(stem, out)}.svg))"
            md += [
                "Mean of the clips (each clip weighing the same):",
                "",
                reduction_summary(mean_points(points)),
                "",
                link,
                "",
            ]
        for c in clips:
            stem = graphs_dir / f"{c.name}_reduction"
            draw_reduction(c.reduction, f"{c.name}: MPJPE against the keys kept", stem)
            md += [
                f"### {c.name}: key reduction",
                "",
                reduction_summary(c.reduction),
                "",
                reduction_table(c.reduction, with_clip=False),
                "",
                f"![MPJPE against keys kept]({_link(stem, out)}.png) ([SVG]({_link(stem, out)}.svg))",
                "",
            ]
    md += gap_section([c for c in clips if c.gaps is not None], out, graphs_dir, gap_notes)
    if len(clips) > 1:
        summary = summary_rows(rows, [c.samples for c in clips])
        stem = graphs_dir / "all_mpjpe_vs_N"
        draw_error_curves(graph_data.error_curves(summary), "MPJPE against N, mean of the clips", stem)
        md += [
            "## All clips",
            "",
            "Means: the mean of the clips' means (each clip weighing the same); max: the worst of all "
            "clips; p95: over the samples of all clips together.",
            "",
            "Best method per N (mean MPJPE over the clips, each clip weighing the same):",
            "",
        ]
        md += best_per_n(summary)
        md += [
            "",
            markdown_table(summary, with_clip=False),
            "",
            f"![MPJPE against N]({_link(stem, out)}.png)",
            "",
        ]
    for c in clips:
        md += [f"## {c.name}", ""]
        md += [*(f"{n}" for n in c.notes), ""] if c.notes else []
        md += ["Best method per N:", ""]
        md += best_per_n(c.rows)
        md += ["", markdown_table(c.rows), ""]
        stem = graphs_dir / f"{c.name}_mpjpe_vs_N"
        draw_error_curves(graph_data.error_curves(c.rows), f"{c.name}: MPJPE against N", stem)
        md += [f"![MPJPE against N]({_link(stem, out)}.png) ([SVG]({_link(stem, out)}.svg))", ""]
        stem = graphs_dir / f"{c.name}_joint_errors_N{n_graph}"
        draw_joint_errors(c, n_graph, stem)
        md += [f"![Error per joint]({_link(stem, out)}.png) ([SVG]({_link(stem, out)}.svg))", ""]
        md += [f"### Channels at N = {n_graph}", ""]
        for g in c.graphs:
            pair = "_vs_".join(s.method.lower() for s in g.results if s.method != BLENDER)
            stem = graphs_dir / f"{c.name}_{g.joint}_r{g.axis}_{pair}_N{g.n_skip}"
            draw_channel(g, stem)
            md += [f"![{g.title}]({_link(stem, out)}.png) ([SVG]({_link(stem, out)}.svg))", ""]
    path = out / "report.md"
    write_text(path, "\n".join(md) + "\n")
    return path


def make_report(clips_in, options: ReportOptions, out, *, blender=None, progress_factory=None) -> Path:
    """The whole report; ``clips_in`` are ``(name, skeleton, channels, asf path, amc path)``.

    ``blender(asf, amc)`` opens Blender's side of one clip
    (:class:`blender.baseline.BlenderClip`): a context with
    ``interpolate(channels, schedule)`` (the baseline), ``decimate(channels,
    keep)`` (the key-reduction section's Decimate) and ``remove()``;
    ``blender.describe()`` / ``describe_decimate()`` are the report's notes on
    them.  ``None``: neither.
    """
    started = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    n_methods = len(options.methods)
    total = len(clips_in) * len(set(options.ns) | {options.n_graph}) * (n_methods + (blender is not None))
    total += len(clips_in) * reduction.steps(len(options.budgets), n_methods, blender is not None)
    gap_methods = gap_study.fill_methods(options.methods)
    if options.gaps:
        frames = [c[2].n_frames for c in clips_in]
        total += sum(1 + gap_study.n_trials(f, options.gaps, options.gap_trials) for f in frames)
    progress = progress_factory(total) if progress_factory else None
    studies = []
    notes = []
    for name, skeleton, channels, asf, amc in clips_in:
        clip = blender(asf, amc) if blender is not None else None
        try:
            baseline = None
            if clip is not None:

                def baseline(schedule, clip=clip, channels=channels):
                    return clip.interpolate(channels, schedule)

            one = study_clip(name, skeleton, channels, options, baseline=baseline, progress=progress)
            if options.budgets:
                one.reduction = _clip_reduction(name, skeleton, channels, options, clip, progress)
            if options.gaps:
                graph = options.graphs or {}
                one.gaps = gap_study.study(
                    name, skeleton, channels, gap_methods, sorted(options.gaps), trials=options.gap_trials,
                    seed=options.gap_seed, joint=graph.get("joint", "lfemur"), axis=graph.get("axis", "x"),
                    baseline=baseline, labels={m: gap_label(m) for m in (*gap_methods, BLENDER)},
                    progress=progress,
                )  # fmt: skip
            studies.append(one)
        finally:
            if clip is not None:
                clip.remove()
    if blender is not None:
        notes += [blender.describe(), ""]
    else:
        notes += [
            "*Blender F-curves*: not included (no `bpy` in this Python, or `--no-blender-baseline`).",
            "",
        ]
    reduction_notes = []
    if options.budgets:
        reduction_notes.append(
            blender.describe_decimate()
            if blender is not None
            else "*Blender Decimate*: not included (no `bpy` in this Python, or `--no-blender-baseline`)."
        )
    gap_notes = [gap_note(blender is not None, options.gap_trials, options.gap_seed)] if options.gaps else []
    argv = options.argv
    command = "python cli.py " + " ".join(shlex.quote(a) for a in argv) if argv else ""
    path = write_report(
        studies,
        out,
        n_graph=options.n_graph,
        ns=sorted(options.ns),
        command=command,
        notes=notes,
        reduction_notes=reduction_notes,
        gap_notes=gap_notes,
    )
    print(
        f"[report] {len(studies)} clip(s), {time.perf_counter() - started:.1f} s -> {path}", file=sys.stderr
    )
    return path
