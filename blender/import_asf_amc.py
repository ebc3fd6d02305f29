"""Import ASF skeletons and AMC motions: ``load(context, filepath, *, …, report)``.

An .asf with any number of .amc (or a folder: its .amc files): one armature,
one action per motion, the first assigned.  An .amc alone goes onto the
active armature when its bones match, else onto the .asf beside it with the
same subject prefix (``135_06-martialArts.amc`` → ``135-martialArts.asf``).
Everything is parsed and checked before any data-block is made, and whatever
was made is removed again if the import fails: a failed import leaves nothing.

Motions are never lost: every imported action has a fake user (it survives
save and reopen while another motion plays) and is tagged with its armature
(:data:`ARMATURE_TAG`); :func:`motions` lists an armature's motions (and
their Resample / Reduce results), :func:`play_motion` switches between them.
No NLA track is made: the active action is what plays, what Resample, Reduce
Keys and Export read.  By default the scene plays the motion at the capture's
speed (scene fps = capture rate / frame step) over its frames.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import bpy
import numpy as np

from ..interp.channels import Channels
from ..interp.joint_space import ASF_TO_BLENDER, metres_per_unit
from ..io_asf_amc.amc import first_frame_bones, read_amc
from ..io_asf_amc.asf import read_asf
from ..io_asf_amc.errors import AcclaimFormatError, AcclaimFormatWarning
from ..io_asf_amc.files import same_file
from ..io_asf_amc.motion import DEFAULT_FRAME_RATE
from ..io_asf_amc.skeleton import Skeleton
from . import compat
from .armature import SkeletonError, build_armature, is_acclaim_armature, skeleton_from_armature
from .fcurves import BoneMismatchError, check_bones, write_action
from .resample import SOURCE_TAG

ARMATURE_TAG = "mocap_armature"  # on an imported action: the name of the armature data it was made for


class _Progress:
    """``window_manager.progress_*`` when there is a window (none in background mode)."""

    def __init__(self, context, steps: int):
        self.wm = context.window_manager if context.window is not None else None
        self.steps = max(1, steps)
        if self.wm is not None:
            self.wm.progress_begin(0.0, float(self.steps))

    def __call__(self, value: float) -> None:
        if self.wm is not None:
            self.wm.progress_update(min(float(value), self.steps))

    def end(self) -> None:
        if self.wm is not None:
            self.wm.progress_end()


def find_skeleton(amc_path) -> Path | None:
    """The .asf beside an .amc: same stem, ``<subject>-<rest>``, ``<subject>``, or the only ``<subject>-*``.

    The subject is the stem up to the first ``_`` (CMU: ``135_06-martialArts``
    → ``135``, tried as ``135-martialArts.asf``, ``135.asf``, ``135-*.asf``).  Regular
    files only: a FIFO or device named ``.asf`` is never opened unasked.
    """
    amc = Path(amc_path)
    stem = amc.stem
    subject = stem.split("_")[0]
    rest = stem.split("-", 1)[1] if "-" in stem else ""
    names = [stem, f"{subject}-{rest}" if rest else None, subject]
    by_lower = {p.name.lower(): p for p in amc.parent.glob("*") if p.suffix.lower() == ".asf" and p.is_file()}
    for name in names:
        if name and f"{name}.asf".lower() in by_lower:
            return by_lower[f"{name}.asf".lower()]
    matches = [p for n, p in by_lower.items() if n.startswith(f"{subject}-".lower())]
    return matches[0] if len(matches) == 1 else None


def bones_needing_channels(skeleton: Skeleton) -> list[str]:
    """The bones an AMC must give values for: the root and every bone with dofs."""
    return [n for n in skeleton.bone_names if skeleton.dofs_of(n)]


def _read_motion(path: Path, skeleton: Skeleton, frame_rate: float, target: str):
    """Parse an AMC for ``skeleton``; bones that do not match are named all at once."""
    needed = bones_needing_channels(skeleton)
    try:
        motion = read_amc(str(path), skeleton, frame_rate=frame_rate)
    except AcclaimFormatError:
        first = first_frame_bones(path)
        if first is not None:  # the parser stops at the first odd bone: name them all
            check_bones(needed, first, what=path.name, target=target)
        raise
    check_bones(needed, motion.bone_names, what=path.name, target=target)
    return motion


def _remove(created: list) -> None:
    """Remove data-blocks made by a failed import (newest first)."""
    collections = {
        bpy.types.Object: bpy.data.objects,
        bpy.types.Armature: bpy.data.armatures,
        bpy.types.Action: bpy.data.actions,
    }
    for block in reversed(created):
        for kind, coll in collections.items():
            if isinstance(block, kind):
                try:
                    coll.remove(block)
                except ReferenceError:
                    pass
                break
    created.clear()


@dataclass(frozen=True)
class ImportOptions:
    """How files become an armature and actions (:func:`load`'s keywords but the files and ``report``)."""

    global_scale: float = 1.0
    use_metric: bool = True
    axis_matrix: np.ndarray = field(default_factory=ASF_TO_BLENDER.copy)  # (3, 3) ASF → Blender
    rotate_mode: str = "QUATERNION"
    frame_start: int = 1
    frame_step: int = 1
    frame_rate: float = DEFAULT_FRAME_RATE
    update_scene_fps: bool = True
    update_scene_duration: bool = True
    use_limits: bool = False


def load(
    context,
    filepath,
    *,
    files=(),
    directory="",
    global_scale: float = 1.0,
    use_metric: bool = True,
    axis_matrix=None,
    rotate_mode: str = "QUATERNION",
    frame_start: int = 1,
    frame_step: int = 1,
    frame_rate: float = DEFAULT_FRAME_RATE,
    update_scene_fps: bool = True,
    update_scene_duration: bool = True,
    use_limits: bool = False,
    report=print,
):
    """Import the ASF/AMC files ``files`` (names in ``directory``, or paths), else ``filepath``.

    ``use_metric``: ASF units to metres (``0.0254 / :units length``), times
    ``global_scale``.  ``axis_matrix`` (3×3, ASF → Blender; default ASF Y-up
    → Blender Z-up: (x, y, z) → (x, −z, y)).  ``rotate_mode`` ``'QUATERNION'``
    or ``'NATIVE'`` (Euler in each bone's ASF axis order) for new armatures
    (an existing armature keeps its pose bones' modes).  ``frame_step`` keys
    every n-th AMC frame (4: 120 → 30 fps) on consecutive frames from
    ``frame_start``.  ``update_scene_fps``: the scene plays at the capture's
    speed (``frame_rate / frame_step``); ``update_scene_duration``: the scene's
    range is the frames of the motions made active (both off: the scene is
    left alone).  A folder as ``filepath`` with no ``files`` (the file browser
    with nothing selected) stands for its .amc files.
    Returns ``{'FINISHED'}`` or ``{'CANCELLED'}`` (after ``report({'ERROR'}, …)``).
    """
    start = time.perf_counter()
    paths = [Path(directory, getattr(f, "name", f)) for f in files if getattr(f, "name", f)]
    if not paths:  # no file selected: the file, or the folder the browser is in (its .amc files)
        folder = Path(filepath or directory)
        is_folder = folder.is_dir() and folder.suffix.lower() not in {".asf", ".amc"}
        paths = sorted(p for p in folder.glob("*") if p.suffix.lower() == ".amc") if is_folder else [folder]
        if not paths:
            report({"ERROR"}, f"{folder}: no .amc file in the folder")
            return {"CANCELLED"}
    axes = ASF_TO_BLENDER if axis_matrix is None else np.asarray(axis_matrix, dtype=np.float64)[:3, :3]
    o = ImportOptions(
        global_scale=global_scale, use_metric=use_metric, axis_matrix=axes,
        rotate_mode=rotate_mode, frame_start=frame_start, frame_step=max(1, int(frame_step)),
        frame_rate=frame_rate, update_scene_fps=update_scene_fps, update_scene_duration=update_scene_duration,
        use_limits=use_limits,
    )  # fmt: skip
    created: list = []
    progress = _Progress(context, 4)
    previous_active = context.view_layer.objects.active
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = _load(context, paths, o, created, progress)
        for w in caught[:5]:
            report({"WARNING"}, str(w.message))
        if len(caught) > 5:
            report({"WARNING"}, f"… and {len(caught) - 5} more warnings")
    except (AcclaimFormatError, BoneMismatchError, SkeletonError, OSError) as exc:
        _cleanup(context, created, previous_active)
        report({"ERROR"}, str(exc))
        return {"CANCELLED"}
    except (ValueError, KeyError, IndexError, RecursionError, MemoryError, UnicodeError) as exc:
        # not a case the readers name (yet): still one message, and nothing left behind
        _cleanup(context, created, previous_active)
        names = ", ".join(p.name for p in paths)
        report({"ERROR"}, f"{names}: cannot import ({type(exc).__name__}: {str(exc)[:200]})")
        return {"CANCELLED"}
    except BaseException:
        _cleanup(context, created, previous_active)
        raise
    finally:
        progress.end()
    elapsed = time.perf_counter() - start
    for name, frames, bones in result:
        what = f"{frames} frames" if frames is not None else "skeleton"
        report({"INFO"}, f"Imported {name}: {what}, {bones} bones, {elapsed:.1f} s")
    return {"FINISHED"}


def _cleanup(context, created, previous_active) -> None:
    if context.object is not None and context.object.mode != "OBJECT":
        bpy.ops.object.mode_set(mode="OBJECT")
    _remove(created)
    try:
        if previous_active is not None and previous_active.name in context.view_layer.objects:
            context.view_layer.objects.active = previous_active
    except ReferenceError:
        pass


def _load(context, paths, o: ImportOptions, created, progress):
    frame_start, frame_step, frame_rate, rotate_mode = (
        o.frame_start,
        o.frame_step,
        o.frame_rate,
        o.rotate_mode,
    )
    asfs = [p for p in paths if p.suffix.lower() == ".asf"]
    amcs = [p for p in paths if p.suffix.lower() == ".amc"]
    others = [p.name for p in paths if p.suffix.lower() not in {".asf", ".amc"}]
    if others:
        raise AcclaimFormatError("not an Acclaim .asf or .amc file", path=", ".join(others))
    if context.object is not None and context.object.mode != "OBJECT":
        bpy.ops.object.mode_set(mode="OBJECT")

    # 1. Parse and check everything first.
    skeletons: dict[Path, Skeleton] = {p: read_asf(str(p)) for p in asfs}
    progress(1)
    targets: list[tuple[Path | object, Path, object]] = []  # (asf path or armature object, amc, motion)
    active = context.view_layer.objects.active
    for amc in amcs:
        if asfs:
            asf = _pick_skeleton(amc, asfs)
            targets.append((asf, amc, _read_motion(amc, skeletons[asf], frame_rate, asf.name)))
            continue
        mismatch = None
        if is_acclaim_armature(active):
            try:
                own = skeleton_from_armature(active)
                motion = _read_motion(amc, own, frame_rate, active.name)
                _warn_other_skeleton(amc, active, own)
                targets.append((active, amc, motion))
                continue
            except (AcclaimFormatError, BoneMismatchError, SkeletonError) as exc:
                mismatch = exc
        asf = find_skeleton(amc)
        if asf is None and isinstance(mismatch, AcclaimFormatError):
            raise mismatch  # the file itself is broken (its bones fit): its own message, file and line
        if asf is None:
            why = f"it does not fit the active armature ({mismatch}) and" if mismatch else ""
            raise BoneMismatchError(
                f"{amc.name}: no skeleton to put it on: {why} no matching .asf next to it "
                f"(e.g. {amc.stem.split('_')[0]}-….asf); select its .asf file together with the .amc"
            )
        skeletons.setdefault(asf, read_asf(str(asf)))
        targets.append((asf, amc, _read_motion(amc, skeletons[asf], frame_rate, asf.name)))
    progress(2)

    # 2. Build armatures, then actions.
    objects = {}
    result = []
    for asf, skeleton in skeletons.items():
        scale = (metres_per_unit(skeleton.length_unit) if o.use_metric else 1.0) * float(o.global_scale)
        objects[asf] = build_armature(
            context, skeleton, name=asf.stem, scale=scale, axis_matrix=o.axis_matrix,
            rotation_mode=rotate_mode, use_limits=o.use_limits, created=created,
        )  # fmt: skip
        if not any(t[0] == asf for t in targets):
            result.append((asf.stem, None, len(skeleton.bone_names)))
    progress(3)
    assigned = set()
    span = None  # (first, last) frames of the motions made active
    for i, (target, amc, motion) in enumerate(targets):
        obj = objects[target] if isinstance(target, Path) else target
        skeleton = skeletons[target] if isinstance(target, Path) else skeleton_from_armature(obj)
        channels = Channels.from_motion(skeleton, motion)
        if frame_step > 1:
            channels = _every(channels, frame_step)
        action = bpy.data.actions.new(amc.stem)
        created.append(action)
        action["amc_file"] = str(amc)
        action["amc_frame_rate"] = float(motion.frame_rate)
        action["amc_frame_step"] = frame_step
        action["amc_frame_start"] = int(frame_start)
        action["amc_first_frame_number"] = int(motion.frame_numbers[0]) if motion.n_frames else 1
        action[ARMATURE_TAG] = obj.data.name
        action.use_fake_user = True  # kept on save while another motion plays
        first = obj.name not in assigned
        write_action(
            obj, action, channels, frame_start=float(frame_start),
            rotation_mode=rotate_mode if isinstance(target, Path) else None, assign=first,
            progress=lambda f, i=i: progress(3 + (i + f) / len(targets)),
        )  # fmt: skip
        n = channels.n_frames
        if first:
            assigned.add(obj.name)
            last = int(frame_start) + max(n, 1) - 1
            span = (
                (int(frame_start), last) if span is None else (min(span[0], frame_start), max(span[1], last))
            )
        result.append((amc.stem, n, len(skeleton.bone_names)))
        if o.update_scene_fps and i == 0:
            _set_scene_fps(context.scene, motion.frame_rate / frame_step)
    if o.update_scene_duration and span is not None:
        _set_scene_range(context.scene, *span)
    progress(4)
    return result


def skeleton_differences(a: Skeleton, b: Skeleton, *, rtol: float = 1e-4) -> list[str]:
    """How ``b`` differs from ``a`` by bone name: lengths (in inches, units aside), bones one lacks."""
    out = []
    only_a = [n for n in a.bones if n not in b.bones]
    only_b = [n for n in b.bones if n not in a.bones]
    if only_a or only_b:
        out.append(f"bones {', '.join(only_a + only_b)[:80]} in one only")
    for name, bone in a.bones.items():
        other = b.bones.get(name)
        if other is None:
            continue
        la, lb = bone.length / a.length_unit, other.length / b.length_unit
        if abs(la - lb) > rtol * max(abs(la), abs(lb), 1e-9):
            out.append(f"{name} {lb:.3g} instead of {la:.3g} in")
    return out


def _warn_other_skeleton(amc: Path, armature, own: Skeleton) -> None:
    """Warn when the .asf beside ``amc`` (its own skeleton) is not the active armature's."""
    beside = find_skeleton(amc)
    stored = armature.data.get("asf_file") or ""
    if beside is None or (stored and same_file(stored, beside)):
        return
    try:
        theirs = read_asf(str(beside))
    except (AcclaimFormatError, OSError):
        return  # not readable: nothing to compare with (the motion fits the armature's bones)
    diff = skeleton_differences(theirs, own)
    if diff:
        shown = "; ".join(diff[:4]) + (f"; … {len(diff) - 4} more" if len(diff) > 4 else "")
        warnings.warn(
            f"{amc.name} is put on {armature.name}, whose skeleton differs from {beside.name} beside it "
            f"({shown}): the motion plays on other bone lengths",
            AcclaimFormatWarning,
            stacklevel=2,
        )


def _pick_skeleton(amc: Path, asfs: list[Path]) -> Path:
    if len(asfs) == 1:
        return asfs[0]
    beside = find_skeleton(amc)
    for asf in asfs:
        if beside is not None and asf.resolve() == beside.resolve():
            return asf
    subject = amc.stem.split("_")[0].lower()
    matches = [p for p in asfs if p.stem.lower().split("-")[0] == subject]
    if len(matches) == 1:
        return matches[0]
    raise BoneMismatchError(f"{amc.name}: which of the selected skeletons? none has subject {subject!r}")


def _every(channels: Channels, step: int) -> Channels:
    c = channels.copy()
    c.euler = c.euler[::step].copy()
    c.translation = c.translation[::step].copy()
    return c


def _set_scene_range(scene, first: int, last: int) -> None:
    scene.frame_start = int(first)
    scene.frame_end = max(int(first), int(last))


def motion_fps(action) -> float | None:
    """The rate an imported motion plays at (capture rate / frame step), or None when not imported."""
    rate = action.get("amc_frame_rate")
    return None if rate is None else float(rate) / max(int(action.get("amc_frame_step", 1)), 1)


def motion_range(action) -> tuple[int, int]:
    """The integer frames an action spans (its manual range when set, else its keys)."""
    first, last = action.frame_range
    return int(round(first)), int(round(last))


def motions(obj) -> list:
    """The motions imported for armature ``obj`` (by :data:`ARMATURE_TAG`), each followed by its
    Resample & Interpolate / Reduce Keys results; the active action too when it is none of these."""
    if obj is None or obj.type != "ARMATURE":
        return []
    own = sorted((a for a in bpy.data.actions if a.get(ARMATURE_TAG) == obj.data.name), key=lambda a: a.name)
    names = {a.name for a in own}
    results: dict[str, list] = {}
    for a in bpy.data.actions:
        source = a.get(SOURCE_TAG)
        if source in names:
            results.setdefault(source, []).append(a)
    out = [x for a in own for x in (a, *sorted(results.get(a.name, ()), key=lambda r: r.name))]
    current = obj.animation_data.action if obj.animation_data else None
    if current is not None and current not in out:
        out.insert(0, current)
    return out


def play_motion(obj, action, scene=None) -> None:
    """Make ``action`` the motion ``obj`` plays (:func:`compat.assign_action`, slotted actions too).

    ``scene`` (when given) follows the motion where it followed the previous
    one: its range when it was the previous action's range, its fps when it
    was the previous motion's rate.
    """
    adt = obj.animation_data
    old = adt.action if adt is not None else None
    if old is not None and old != action:
        old.use_fake_user = True  # the motion switched away from is kept on save
    compat.assign_action(obj, action)
    if scene is None or old is None or old == action:
        return
    if (scene.frame_start, scene.frame_end) == motion_range(old):
        _set_scene_range(scene, *motion_range(action))
    old_fps, new_fps = motion_fps(old), motion_fps(action)
    fps = scene.render.fps / scene.render.fps_base
    if old_fps is not None and new_fps is not None and abs(fps - old_fps) < 1e-6 * old_fps:
        _set_scene_fps(scene, new_fps)


def _set_scene_fps(scene, fps: float) -> None:
    """Scene frame rate ``fps`` as Blender stores it (integer ``fps`` / ``fps_base``)."""
    if fps <= 0:
        return
    scene.render.fps = max(1, int(round(fps)))
    scene.render.fps_base = scene.render.fps / fps
