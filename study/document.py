"""``study.md`` of a database study: error against N (median and IQR over the clips), the winning
method per clip, the key-reduction curves, the gap benchmark (mean over the clips), and per category
with the CMU index.

The aggregates are plain numpy functions (tested); the drawing is matplotlib
(PNG into ``graphs/``), imported with this module only.
"""

from __future__ import annotations

import math
import shlex
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

from ..interp import keyframes, methods  # noqa: E402
from ..io_asf_amc.files import atomic_write  # noqa: E402
from ..report import gap_bench  # noqa: E402
from ..view import palette  # noqa: E402
from . import clips as clip_files  # noqa: E402
from .results import write_atomic  # noqa: E402

DPI = 100
KEY = "mpjpe_mean_cm"


def save_png(fig, path: Path) -> Path:
    """``fig`` as a PNG at ``path``, whole or not at all (the one safe write), then closed."""
    try:
        with atomic_write(path) as f:
            fig.savefig(f, format="png")
    finally:
        plt.close(fig)
    return path


def label(method: str) -> str:
    try:
        return methods.get_method(method).label
    except (KeyError, ValueError):
        return method


def _method_order(rows) -> list[str]:
    return list(dict.fromkeys(r["method"] for r in rows))


def quartiles(rows, key: str = KEY) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """method → (Ns, (3, len(Ns)) 25th, 50th, 75th percentiles of ``key`` over the clips)."""
    out = {}
    for m in _method_order(rows):
        ns = sorted({int(r["N"]) for r in rows if r["method"] == m})
        q = [
            np.percentile([r[key] for r in rows if r["method"] == m and r["N"] == n], [25, 50, 75])
            for n in ns
        ]
        out[m] = (np.array(ns), np.array(q).T)
    return out


def winners(rows, key: str = KEY) -> dict[tuple[str, int], str]:
    """(clip, N) → the method with the lowest ``key`` (the first listed on a tie)."""
    best: dict[tuple[str, int], dict] = {}
    for r in rows:
        k = (r["clip"], int(r["N"]))
        if k not in best or r[key] < best[k][key]:
            best[k] = r
    return {k: r["method"] for k, r in best.items()}


def win_counts(rows, key: str = KEY) -> dict[int, dict[str, int]]:
    """N → method → the number of clips it wins (every method of the rows listed, zeros included)."""
    order = _method_order(rows)
    out: dict[int, dict[str, int]] = {}
    for (_, n), m in winners(rows, key).items():
        out.setdefault(n, dict.fromkeys(order, 0))[m] += 1
    return dict(sorted(out.items()))


def category_table(rows, descriptions: dict[str, str], key: str = KEY) -> list[dict]:
    """Per category of the CMU index: clips, and per N the method of lowest median ``key`` and that median."""
    groups: dict[str, list[dict]] = {}
    for r in rows:
        clip_id, _ = clip_files.cmu_id(r["clip"])
        cat = clip_files.category(descriptions[clip_id]) if clip_id in descriptions else "not in the index"
        groups.setdefault(cat, []).append(r)
    table = []
    for cat, group in sorted(groups.items(), key=lambda kv: (-len({r["clip"] for r in kv[1]}), kv[0])):
        entry = {"category": cat, "clips": len({r["clip"] for r in group}), "best": {}}
        for n in sorted({int(r["N"]) for r in group}):
            medians = {
                m: float(np.median([r[key] for r in group if r["method"] == m and r["N"] == n]))
                for m in _method_order(group)
                if any(r["method"] == m and r["N"] == n for r in group)
            }
            m = min(medians, key=medians.get)
            entry["best"][n] = (m, medians[m])
        table.append(entry)
    return table


def reduction_curves(reductions, rows, *, keep_last: bool = True) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Mean MPJPE over every frame (cm) against the share of keys kept, median over the clips.

    ``"reduce_poses"`` / ``"reduce_curves"``: one point per budget (median
    ``key_ratio``, median error); each interpolation method: one point per N,
    its uniform keys (``keys / frames``) and its error over every frame — the
    dropped frames' mean × dropped / frames, keys being exact.
    """
    out = {}
    for mode in dict.fromkeys(r["mode"] for r in reductions):
        budgets = sorted({r["budget"] for r in reductions if r["mode"] == mode})
        pts = [[r for r in reductions if r["mode"] == mode and r["budget"] == b] for b in budgets]
        x = [np.median([r["key_ratio"] for r in p]) for p in pts]
        y = [np.median([r[KEY] for r in p]) for p in pts]
        out[f"reduce_{mode}"] = (np.array(x), np.array(y))
    for m in _method_order(rows):
        ns = sorted({int(r["N"]) for r in rows if r["method"] == m})
        x, y = [], []
        for n in ns:
            share, error = [], []
            for r in rows:
                if r["method"] == m and r["N"] == n:
                    dropped = int(keyframes.uniform(r["frames"], n, keep_last=keep_last).dropped.sum())
                    share.append((r["frames"] - dropped) / r["frames"])
                    error.append(r[KEY] * dropped / r["frames"])
            x.append(np.median(share))
            y.append(np.median(error))
        out[m] = (np.array(x), np.array(y))
    return out


# --- drawing ---------------------------------------------------------------------------------------


def _log_axis(axis) -> None:
    """A log axis labelled 0.1, 0.2, 0.5, 1, 2, 5 … in plain numbers (no minor labels)."""
    axis.set_major_locator(matplotlib.ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(matplotlib.ticker.NullFormatter())


def draw_error_vs_n(rows, path: Path) -> Path:
    fig, axes = plt.subplots(1, 2, figsize=(13, 5), dpi=DPI, layout="constrained")
    for ax, key, unit in ((axes[0], KEY, "MPJPE mean (cm)"), (axes[1], "geo_mean_deg", "geodesic mean (°)")):
        for m, (ns, q) in quartiles(rows, key).items():
            color = palette.hex_color(m.upper())
            ax.plot(ns, q[1], marker="o", ms=4, color=color, lw=1.7, label=label(m))
            ax.fill_between(ns, q[0], q[2], color=color, alpha=0.15, lw=0)
        ax.set_xticks(sorted({int(r["N"]) for r in rows}))
        ax.set_xlabel("N (frames dropped between keys)")
        ax.set_ylabel(unit)
        ax.set_yscale("log")
        _log_axis(ax.yaxis)
        ax.grid(alpha=0.3, which="both")
    n_clips = len({r["clip"] for r in rows})
    axes[0].set_title(f"MPJPE against N: median and IQR over {n_clips} clips", fontsize=11)
    axes[1].set_title("Geodesic error against N: median and IQR", fontsize=11)
    axes[0].legend(fontsize=9)
    return save_png(fig, path)


def draw_winners(rows, path: Path) -> Path:
    counts = win_counts(rows)
    order = _method_order(rows)
    ns = list(counts)
    fig, ax = plt.subplots(figsize=(10, 5), dpi=DPI, layout="constrained")
    width = 0.8 / max(len(order), 1)
    x = np.arange(len(ns))
    for i, m in enumerate(order):
        ax.bar(
            x + (i - (len(order) - 1) / 2) * width,
            [counts[n][m] for n in ns],
            width,
            color=palette.hex_color(m.upper()),
            label=label(m),
        )
    ax.set_xticks(x, [f"N = {n}" for n in ns])
    ax.set_ylabel("clips won (lowest MPJPE mean)")
    ax.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    ax.set_title("The winning method per clip", fontsize=11)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=9)
    return save_png(fig, path)


def draw_reduction(curves, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(10, 5.5), dpi=DPI, layout="constrained")
    for m, (x, y) in curves.items():
        if m.startswith("reduce_"):
            ax.plot(
                100 * x,
                y,
                marker="s",
                ms=6,
                lw=2.6,
                color="black" if m.endswith("poses") else "0.45",
                label=f"key reduction, {m[7:].upper()}",
            )
        else:
            ax.plot(100 * x, y, marker="o", ms=4, lw=1.2, color=palette.hex_color(m.upper()), label=label(m))
    ax.set_xlabel("keys kept (% of frames × channels)")
    ax.set_ylabel("MPJPE mean over every frame (cm)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    _log_axis(ax.xaxis)
    _log_axis(ax.yaxis)
    ax.set_title("Key reduction against uniform keys: median over the clips", fontsize=11)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=9)
    return save_png(fig, path)


# --- the document ----------------------------------------------------------------------------------


def _fmt(v: float, digits: int = 3) -> str:
    return f"{v:.{digits}f}" if math.isfinite(v) else "–"


def gap_section(gaps, graphs: Path) -> list[str]:
    """The Fill Gaps lines of ``study.md`` and ``graphs/gaps.png``: MPJPE on the gap frames against gap
    length per method, the mean over the clips (:func:`report.gaps.mean_rows`, drawn and tabled as the
    report's Fill Gaps section)."""
    from ..report import document as report_document
    from ..report import gaps as gap_study

    mean = gap_study.mean_rows(gaps)
    title = "MPJPE on the gap frames against gap length, mean of the clips"
    report_document.draw_gap_errors(gap_study.curves(mean), title, graphs / "gaps")
    trials = sorted({r["trials"] for r in gaps})
    per_length = f"{trials[0]}" if len(trials) == 1 else f"{trials[0]}–{trials[-1]}"
    return [
        "## Fill Gaps: error against gap length",
        "",
        f"Seeded random gaps, {per_length} per gap length and clip (where the clip holds the gap and "
        f"{gap_bench.MARGIN} known frames each side): even trials the whole body, odd ones one limb. Each "
        "method refills the gap from the capture around it (`interp.gaps.fill`, as `cli.py fill`); "
        "MPJPE (cm) over the gap's frames, the mean over the trials, then over the clips that hold the gap "
        "(each clip weighing the same); the lowest of each length in bold. No Blender refill (it needs "
        "`bpy`: `cli.py report --gaps`). Data, per clip: [gaps.csv](gaps.csv).",
        "",
        report_document.gap_table(mean),
        "",
        "![error against gap length](graphs/gaps.png)",
        "",
    ]


def write_study_report(
    rows, out, *, failures=(), descriptions=None, reductions=(), gaps=(), keep_last=True, argv=None
) -> Path:
    """``out/study.md`` and its graphs (``out/graphs/*.png``); returns the path."""
    out = Path(out)
    graphs = out / "graphs"
    graphs.mkdir(parents=True, exist_ok=True)
    n_clips = len({r["clip"] for r in rows})
    md = ["# Keyframe interpolation over the database", ""]
    if argv:
        md += [f"Made by `{' '.join(shlex.quote(a) for a in argv)}`.", ""]
    md += [
        f"{n_clips} clip(s) studied, {len(failures)} failed ([failures.csv](failures.csv)). "
        "N = frames dropped between keys; errors on the dropped frames only: MPJPE = mean world distance "
        "of the joints (cm), geodesic = angle of every bone's local rotation (°). Medians and quartiles "
        "over the clips, each clip weighing the same. Data: [study.csv](study.csv).",
        "",
    ]
    if rows:
        draw_error_vs_n(rows, graphs / "error_vs_N.png")
        draw_winners(rows, graphs / "winners.png")
        counts = win_counts(rows)
        md += ["## Error against N", "", "![error against N](graphs/error_vs_N.png)", ""]
        md += [
            "| N | method | MPJPE median cm | IQR cm | geodesic median ° | clips won |",
            "|---:|---|---:|---|---:|---:|",
        ]
        q_mpjpe, q_geo = quartiles(rows), quartiles(rows, "geo_mean_deg")
        for n in sorted({int(r["N"]) for r in rows}):
            for m in _method_order(rows):
                ns, q = q_mpjpe[m]
                if n not in ns:
                    continue
                i = list(ns).index(n)
                g = q_geo[m][1][1][i]
                md.append(
                    f"| {n} | {label(m)} | {_fmt(q[1][i])} | {_fmt(q[0][i])}–{_fmt(q[2][i])} | {_fmt(g)} "
                    f"| {counts.get(n, {}).get(m, 0)} |"
                )
        md += ["", "## The winning method per clip", "", "![winners](graphs/winners.png)", ""]
    if rows and descriptions is not None:
        table = category_table(rows, descriptions)
        ns = sorted({int(r["N"]) for r in rows})
        md += [
            "## By category (CMU index)",
            "",
            "Best method by median MPJPE mean (cm) of the category's clips.",
            "",
        ]
        md += ["| category | clips | " + " | ".join(f"N = {n}" for n in ns) + " |"]
        md += ["|---|---:|" + "---|" * len(ns)]
        for e in table:
            cells = [
                f"{label(e['best'][n][0])} {_fmt(e['best'][n][1])}" if n in e["best"] else "–" for n in ns
            ]
            md.append(f"| {e['category']} | {e['clips']} | " + " | ".join(cells) + " |")
        md.append("")
    if rows and reductions:
        curves = reduction_curves(reductions, rows, keep_last=keep_last)
        draw_reduction(curves, graphs / "reduction.png")
        md += [
            "## Key reduction",
            "",
            "The fewest Bezier keys (FREE handles) for a budget of keyframe points: POSES (the same frames "
            "on every channel) and CURVES (per channel, like Blender's Decimate), against the uniform keys "
            "of the interpolators; MPJPE over every frame (the keys too). "
            "Data: [reduction.csv](reduction.csv).",
            "",
            "![key reduction](graphs/reduction.png)",
            "",
            "| budget | mode | keys kept % (median) | MPJPE median cm | IQR cm | max cm (median) |",
            "|---:|---|---:|---:|---|---:|",
        ]
        for b in sorted({r["budget"] for r in reductions}):
            for mode in dict.fromkeys(r["mode"] for r in reductions):
                group = [r for r in reductions if r["budget"] == b and r["mode"] == mode]
                q = np.percentile([r[KEY] for r in group], [25, 50, 75])
                share = 100 * np.median([r["key_ratio"] for r in group])
                peak = np.median([r["mpjpe_max_cm"] for r in group])
                md.append(
                    f"| {b:g} | {mode.upper()} | {share:.2f} | {_fmt(q[1])} | {_fmt(q[0])}–{_fmt(q[2])} "
                    f"| {_fmt(peak)} |"
                )
        md.append("")
    if gaps:
        md += gap_section(gaps, graphs)
    if failures:
        md += ["## Failures", "", "| clip | error |", "|---|---|"]
        for f in list(failures)[:50]:
            error = f["error"].replace("|", r"\|")
            md.append(f"| {f['clip']} | {error} |")
        if len(failures) > 50:
            md.append(f"| … | {len(failures) - 50} more in failures.csv |")
        md.append("")
    path = out / "study.md"
    write_atomic(path, "\n".join(md) + "\n")
    return path
