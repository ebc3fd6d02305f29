"""The error table of ``cli.py evaluate`` and ``cli.py study``: one row per (clip, N, method).

numpy only (no matplotlib, no bpy), so that a study worker imports just the
format and interpolation layers and this module.
"""

from __future__ import annotations

import csv
import math
import time

from ..interp import keyframes
from ..interp.metrics import ROW_COLUMNS, Evaluator
from ..io_asf_amc.files import atomic_write
from .reduction import reduction_points

#: The columns of ``cli.py evaluate --csv``.
CSV_COLUMNS = (*ROW_COLUMNS, "mpjpe_vs_slerp")


def evaluate_rows(
    clips, method_ids, n_skips, *, keep_last=True, progress=None, baseline=None, budgets=(), decimate=None
) -> list[dict]:
    """One row per (clip, N, method); ``clips`` are ``(name, skeleton, channels)``.

    Each row also has ``seconds``: the wall time of that method's refill and
    scoring.  ``baseline(name, schedule) -> Interpolation``, when given, adds
    one more row per group (its ``method``, e.g. ``blender_fcurve``).
    ``budgets``: after a clip's N groups, key reduction at each fraction of
    keys kept (:func:`reduction.reduction_points`): rows ``reduce_poses``,
    ``reduce_curves`` and, with ``decimate(name, keep)``, ``blender_decimate``,
    ``N`` the budget, errors over every frame, ``mpjpe_vs_slerp`` NaN.
    """
    rows = []
    for name, skeleton, channels in clips:
        evaluator = Evaluator(skeleton, channels)
        for n in n_skips:
            schedule = keyframes.uniform(channels.n_frames, n, keep_last=keep_last)
            group = []
            extra = [] if baseline is None else [None]
            for method in [*method_ids, *extra]:
                started = time.perf_counter()
                if method is None:
                    e = evaluator.score(baseline(name, schedule))
                    method = e.method.lower()
                else:
                    e = evaluator.evaluate(schedule, method)
                group.append({**e.row(name, n, method), "seconds": time.perf_counter() - started})
                if progress is not None:
                    progress.step(f"{name} N={n} {method}")
            slerp = next((r["mpjpe_mean_cm"] for r in group if r["method"] == "slerp"), None)
            for r in group:
                r["mpjpe_vs_slerp"] = relative(r["mpjpe_mean_cm"], slerp)
            rows.extend(group)
        if budgets:
            dec = None if decimate is None else (lambda keep, name=name: decimate(name, keep))
            points = reduction_points(name, skeleton, channels, budgets, decimate=dec, progress=progress)
            rows.extend({**p, "N": p["budget"], "mpjpe_vs_slerp": float("nan")} for p in points)
    return rows


def relative(error: float, reference: float | None) -> float:
    """A method's mean error over a reference's (SLERP, Blender) on the same keys: 1 when both are 0
    (N = 0: no frame dropped, every method exact), NaN without a reference or when only it is exact."""
    if reference is None or not math.isfinite(reference):
        return float("nan")
    if reference == 0:
        return 1.0 if error == 0 else float("nan")
    return error / reference


def _ratio(x: float) -> str:
    return f"{x:.3f}" if math.isfinite(x) else "–"


def markdown_table(rows: list[dict]) -> str:
    """The rows as a Markdown table (``cli.py evaluate``'s output)."""
    head = (
        "| clip | N | method | geodesic mean ° | p95 ° | max ° | MPJPE mean cm | p95 cm | max cm | vs SLERP |"
    )
    lines = [head, "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(
            f"| {r['clip']} | {r['N']} | {r['method']} | {r['geo_mean_deg']:.3f} | {r['geo_p95_deg']:.3f} "
            f"| {r['geo_max_deg']:.2f} | {r['mpjpe_mean_cm']:.3f} | {r['mpjpe_p95_cm']:.3f} "
            f"| {r['mpjpe_max_cm']:.2f} | {_ratio(r['mpjpe_vs_slerp'])} |"
        )
    return "\n".join(lines)


def write_csv(path, rows: list[dict], columns=CSV_COLUMNS) -> None:
    """The rows as CSV, ``columns`` of each (floats as Python writes them: they read back exactly)."""
    with atomic_write(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
