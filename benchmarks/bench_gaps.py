"""Fill Gaps on the four CMU clips: error per gap length and method against Blender's own refill, the
boundaries' acceleration, the glitch finder's recall and false gaps, and the fill speed on 135_06.

    python benchmarks/bench_gaps.py [--quick] [--trials 100] [--lengths 5 10 20 40 80] [--seed 0]
        [--methods all] [--no-blender] [--csv FILE]

Per clip and gap length, ``--trials`` seeded gaps (half whole-body, half one
limb), each filled by every method and by Blender (the clip imported with
Euler bones, every F-curve thinned to the frames left, auto-clamped Bezier,
evaluated by Blender: ``scene.baseline``); MPJPE (cm) on the gap frames.
Then injected glitches (pops of 15–90° over 1–5 frames, Euler branch flips
and frozen bones of 5–30 frames, dropouts to the rest pose of 1–30 frames)
and the gaps flagged on the clips as they are: all, those on the main bones
and, of these, the false gaps (those the raw values do not show as a
dropout: ``report.gap_bench.on_rest_pose``), and the time to fill 40 gaps ×
40 frames of 135_06 at once.  Prints figures; nothing is asserted.
``--quick``: 10 trials.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"
CLIPS = [
    ("07-walk.asf", "07_05-walk.amc"),
    ("09-run.asf", "09_06-run.amc"),
    ("131-dance.asf", "131_04-dance.amc"),
    ("135-martialArts.asf", "135_06-martialArts.amc"),
]

sys.path.insert(0, str(ROOT / "tools"))
import extension  # noqa: E402

extension.load_source_package()
os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="mocap_interp_bench_"))


def load(asf, amc):
    from mocap_interp.interp.channels import Channels
    from mocap_interp.io_asf_amc.amc import read_amc
    from mocap_interp.io_asf_amc.asf import read_asf

    skeleton = read_asf(asf)
    return skeleton, Channels.from_motion(skeleton, read_amc(amc, skeleton))


def blender_baseline(files):
    """``baseline(name, schedule)`` of :func:`report.gap_bench.gap_rows`: one clip in Blender at a time."""
    import bpy

    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    from mocap_interp.blender.baseline import BlenderClip

    opened = {}
    channels = {}

    def baseline(name, schedule):
        if name not in opened:
            for clip in opened.values():
                clip.remove()
            opened.clear()
            opened[name] = BlenderClip(*files[name])
            channels.clear()
            channels[name] = load(*files[name])[1]
        return opened[name].interpolate(channels[name], schedule)

    return baseline


def summary(rows) -> str:
    """The targets of issue 24, read off the rows."""
    import numpy as np

    from mocap_interp.interp.gaps import FILL_METHODS

    splines = [m.lower() for m in FILL_METHODS if m not in ("PATTERN", "AUTO")]
    out = []
    by = {(r["clip"], r["gap"], r["method"]): r for r in rows}
    clips = sorted({r["clip"] for r in rows})
    lengths = sorted({r["gap"] for r in rows})
    for length in lengths:
        parts = []
        for clip in clips:
            if (clip, length, "blender_fcurve") not in by:
                continue
            best = min((by[(clip, length, m)]["mpjpe_cm"], m) for m in splines if (clip, length, m) in by)
            ratio = best[0] / by[(clip, length, "blender_fcurve")]["mpjpe_cm"]
            parts.append(f"{clip} {ratio:.2f} ({best[1]})")
        if parts:
            out.append(f"best spline / Blender at {length} frames: " + ", ".join(parts))
    for clip in clips:
        for length in lengths:
            key = (clip, length, "pattern")
            if key not in by:
                continue
            best = min(by[(clip, length, m)]["mpjpe_cm"] for m in splines if (clip, length, m) in by)
            auto = by.get((clip, length, "auto"), {}).get("mpjpe_cm", np.nan)
            if length >= 40:
                out.append(f"{clip} {length} frames: pattern / best spline {by[key]['mpjpe_cm'] / best:.2f}, "
                           f"auto / best spline {auto / best:.2f}")  # fmt: skip
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="10 trials per length")
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--lengths", type=int, nargs="+", default=[5, 10, 20, 40, 80])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--methods", nargs="+", default=["all"])
    parser.add_argument("--no-blender", dest="blender", action="store_false")
    parser.add_argument("--no-glitches", dest="glitches", action="store_false")
    parser.add_argument("--csv")
    args = parser.parse_args()
    trials = 10 if args.quick else args.trials
    from mocap_interp.arguments import method_ids
    from mocap_interp.interp.gaps import FILL_METHODS
    from mocap_interp.report import gap_bench

    methods = method_ids(args.methods, FILL_METHODS)
    files = {Path(amc).stem: (MOCAP / asf, MOCAP / amc) for asf, amc in CLIPS}
    missing = [str(p) for pair in files.values() for p in pair if not p.exists()]
    if missing:
        raise SystemExit(f"needs {', '.join(missing)}")
    clips = [(name, *load(*paths)) for name, paths in files.items()]
    baseline = blender_baseline(files) if args.blender else None
    rows = gap_bench.gap_rows(clips, methods, args.lengths, trials=trials, seed=args.seed, baseline=baseline)
    print(
        f"## Gaps: MPJPE (cm) on the gap frames, {trials} trials per length (half whole-body, half a limb)\n"
    )
    print(gap_bench.markdown(rows))
    print()
    print(summary(rows))
    if args.csv:
        import csv

        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    if args.glitches:
        g = gap_bench.glitch_rows(clips, trials=trials, seed=args.seed)
        print("\n## Glitch finder: recall (%) on injected glitches; gaps flagged on the clips as they are\n")
        print(gap_bench.markdown(g, ("clip", "kind", "trials", "found", "per_1000", "seconds")))
        print(
            "\n(per_1000: recall in % for injected kinds; flagged gaps per 1000 frames on the clip as it is:"
            " all of them, those on the main bones (not gap_bench.END_BONES), and those of them counted as"
            " false: all but the dropouts the raw values show, every dof exactly 0 off 0 next to it)"
        )
    from mocap_interp.interp.kinematics import chain

    skeleton, channels = {name: (sk, ch) for name, sk, ch in clips}["135_06-martialArts"]
    print("\n## 40 gaps × 40 frames (whole body) on 135_06 at once: seconds (best of 3)\n")
    body = chain(skeleton, channels.names)
    for m in methods:
        print(f"- {m.lower()}: {gap_bench.fill_speed(channels, m, chain=body):.3f} s")


if __name__ == "__main__":
    main()
