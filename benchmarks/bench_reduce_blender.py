"""Reduce Keys (POSES, CURVES) against Blender's Graph Editor Decimate on the CMU clips.

    python benchmarks/bench_reduce_blender.py [--clips 07_05 09_06 131_04 135_06] [--keep 0.025 0.048 0.091]
        [--rotate-mode QUATERNION|NATIVE] [--tolerance 0.5] [--no-tolerance]

Per clip (imported by our importer into a factory scene, the extension built
and installed in a temporary user folder as a user gets it) and per budget:

* Decimate (``mode='RATIO'``, ``factor = 1 - keep``) on a copy of the action;
* POSES and CURVES (``blender.reduce``) at Decimate's keyframe-point count;

keyframe points counted the same way for all (every rotation and location
F-curve of the pose bones), MPJPE (heads and tails, cm) on every frame by
Blender's evaluation of each action (baked F-curves, then the armature's FK)
against the source; seconds (Decimate: the operator; ours: reduction +
writing the action); peak memory (resident-set high-water mark over the
step, ``/proc/self/clear_refs``).  Ratios POSES/Decimate and CURVES/Decimate
per clip and their mean.  Tolerance mode: ``max_cm`` on every frame — the
worst frame as Blender evaluates it, the key count, and Decimate's ERROR
mode at the largest margin (of a few tried) whose worst frame is within the
same bound.  Prints Markdown tables.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MOCAP = ROOT.parent / "shared" / "mocap"
CLIPS = {
    "07_05": ("07-walk.asf", "07_05-walk.amc"),
    "09_06": ("09-run.asf", "09_06-run.amc"),
    "131_04": ("131-dance.asf", "131_04-dance.amc"),
    "135_06": ("135-martialArts.asf", "135_06-martialArts.amc"),
}
MARGINS = (0.001, 0.002, 0.004)  # Decimate ERROR margins tried (F-curve units)

sys.path.insert(0, str(ROOT / "tools"))
import extension  # noqa: E402

os.environ["BLENDER_USER_RESOURCES"] = tempfile.mkdtemp(prefix="mocap_interp_bench_")


def peak_reset() -> None:
    try:
        Path("/proc/self/clear_refs").write_text("5")
    except OSError:
        pass


def peak_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


class Clip:
    """One imported clip: its armature, source action, layout, Blender-evaluated values and truth."""

    def __init__(self, bpy, ext, clip_id: str, rotate_mode: str):
        asf, amc = (MOCAP / n for n in CLIPS[clip_id])
        bpy.ops.wm.read_homefile(use_factory_startup=True)
        for o in list(bpy.data.objects):
            bpy.data.objects.remove(o)
        result = bpy.ops.import_anim.asf(
            filepath=str(asf),
            directory=str(MOCAP),
            files=[{"name": asf.name}, {"name": amc.name}],
            rotate_mode=rotate_mode,
        )
        assert result == {"FINISHED"}, result
        self.bpy, self.ext, self.id = bpy, ext, clip_id
        self.R = ext.sub("blender.reduce")
        self.fio = ext.sub("blender.fcurves")
        self.obj = bpy.context.view_layer.objects.active
        self.source = self.obj.animation_data.action
        curves = self.fio.pose_curves(self.source)
        self.layout = self.R.channel_layout(curves)
        self.paths = self.R.curve_paths(self.layout)
        frames = ext.sub("blender.resample").clip_frames(self.source, curves, bpy.context.scene, "ACTION")
        self.first, self.last = int(frames[0]), int(frames[-1])
        self.n_frames = len(frames)
        values = self.fio.bake_values(self.source, self.paths, self.first, self.last)
        self.model = self.R.RigModel(self.R.rig_of(self.obj, bpy.context.scene), self.layout, values)
        self.truth = self.model.positions(values)
        self.source_keys = self.R.keyframe_points(self.source, self.layout)

    def measure(self, action) -> tuple[int, float, float]:
        """(keyframe points, MPJPE mean, worst frame) of ``action`` by Blender's evaluation."""
        values = self.fio.bake_values(action, self.paths, self.first, self.last)
        per_frame = self.R.frame_mpjpe(self.model, self.truth, values)
        return self.R.keyframe_points(action, self.layout), float(per_frame.mean()), float(per_frame.max())

    def decimate(self, **options):
        dec = self.ext.sub("blender.decimate")
        peak_reset()
        copy, seconds = dec.decimate(self.obj, self.source, **options)
        mem = peak_mb()
        try:
            return (*self.measure(copy), seconds, mem)
        finally:
            self.bpy.data.actions.remove(copy)

    def ours(self, mode: str, **options):
        """(keys, mean, max, seconds, peak MB) of scene.reduce, or the error message."""
        bpy, R = self.bpy, self.R
        bpy.context.view_layer.objects.active = self.obj
        compat = self.ext.compat
        compat.assign_action(self.obj, self.source)
        args = {
            "target": "RATIO",
            "ratio": 0.05,
            "tolerance_cm": 1.0,
            "handles": "ALIGNED",
            "frame_range": "ACTION",
            "compare": "NONE",
        }
        args.update(options)
        try:
            peak_reset()
            p = R.plan(bpy.context, mode=mode, **args)
            outcome = R.run(bpy.context, p)
            mem = peak_mb()
        except (R.ReduceError, ValueError, TypeError) as exc:
            return str(exc)
        action = outcome.action
        try:
            return (*self.measure(action), outcome.seconds, mem)
        finally:
            compat.assign_action(self.obj, self.source)
            bpy.data.actions.remove(action)


def fmt(row) -> str:
    if isinstance(row, str):
        return f"failed: {row[:60]} | | | |"
    keys, mean, worst, seconds, mem = row
    return f"{keys} | {mean:.3f} | {worst:.2f} | {seconds:.2f} | {mem:.0f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clips", nargs="+", default=list(CLIPS), choices=list(CLIPS))
    parser.add_argument("--keep", nargs="+", type=float, default=[0.025, 0.048, 0.091])
    parser.add_argument("--rotate-mode", default="QUATERNION", choices=["QUATERNION", "NATIVE"])
    parser.add_argument("--handles", default="ALIGNED", choices=["ALIGNED", "FREE"])
    parser.add_argument("--tolerance", type=float, default=0.5, help="max_cm bound for the tolerance mode")
    parser.add_argument("--no-tolerance", action="store_true")
    args = parser.parse_args(sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:])
    import bpy

    tmp = Path(tempfile.mkdtemp(prefix="mocap_interp_bench_out_"))
    extension.install(bpy, extension.build(tmp))
    ext = Extension("bl_ext.user_default.mocap_interp")
    print(f"bpy {bpy.app.version_string}, {args.rotate_mode} bones, {args.handles} handles\n")
    print(
        "| clip | kept | Decimate keys | MPJPE | max | s | MB | POSES keys | MPJPE | max | s | MB "
        "| CURVES keys | MPJPE | max | s | MB | POSES/Dec | CURVES/Dec |"
    )
    print("|---|---:|" + "---:|" * 17)
    ratios = {"POSES": [], "CURVES": []}
    tolerance_rows = []
    for clip_id in args.clips:
        clip = Clip(bpy, ext, clip_id, args.rotate_mode)
        for keep in args.keep:
            dec = clip.decimate(keep=keep)
            share = dec[0] / (clip.n_frames * len(clip.layout))  # ours at Decimate's count
            rows = {m: clip.ours(m, ratio=share, handles=args.handles) for m in ("POSES", "CURVES")}
            cells = []
            for m, row in rows.items():
                if isinstance(row, str):
                    cells.append("–")
                else:
                    ratios[m].append(row[1] / dec[1])
                    cells.append(f"{row[1] / dec[1]:.2f}")
            line = f"| {clip_id} | {100 * keep:.1f} % | {fmt(dec)} | {fmt(rows['POSES'])}"
            line += f" | {fmt(rows['CURVES'])}"
            print(f"{line} | {' | '.join(cells)} |", flush=True)
        if not args.no_tolerance:
            tolerance_rows.append((clip_id, clip_tolerance(clip, args)))
        bpy.data.objects.remove(clip.obj)
    for m, r in ratios.items():
        if r:
            print(f"\nMean MPJPE ratio {m}/Decimate: {sum(r) / len(r):.3f} over {len(r)} runs")
    if tolerance_rows:
        print(
            f"\nTolerance: every frame's MPJPE ≤ {args.tolerance} cm (worst frame by Blender's evaluation)\n"
        )
        print(
            "| clip | POSES keys | max | holds | s | CURVES keys | max | holds | s | Decimate ERROR margin "
            "| keys | max |"
        )
        print("|---|" + "---:|" * 11)
        for clip_id, cells in tolerance_rows:
            print(f"| {clip_id} | {cells} |")


def clip_tolerance(clip: Clip, args) -> str:
    cells = []
    for m in ("POSES", "CURVES"):
        row = clip.ours(m, target="ERROR", tolerance_cm=args.tolerance, handles=args.handles)
        if isinstance(row, str):
            cells.append(f"failed: {row[:40]} | | |")
        else:
            holds = "yes" if row[2] <= args.tolerance * (1 + 1e-6) else "NO"
            cells.append(f"{row[0]} | {row[2]:.3f} | {holds} | {row[3]:.2f}")
    best = None
    for margin in MARGINS:
        dec = clip.decimate(error=margin)
        if dec[2] > args.tolerance:
            break
        best = (margin, dec)
    if best is None:
        cells.append("none within the bound | | ")
    else:
        cells.append(f"{best[0]:g} | {best[1][0]} | {best[1][2]:.3f}")
    return " | ".join(cells)


class Extension:
    """The installed package: ``ext.sub("blender.reduce")``, ``ext.compat``."""

    def __init__(self, name: str):
        import importlib

        self._import, self.name = importlib.import_module, name

    def sub(self, dotted: str):
        return self._import(f"{self.name}.{dotted}")

    @property
    def compat(self):
        return self.sub("blender.compat")


if __name__ == "__main__":
    main()
