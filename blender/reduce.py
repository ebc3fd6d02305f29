"""Reduce Keys: the fewest Bezier keys that keep an armature's joints where its action has them.

The runner of ``anim.mocap_reduce_keys``.  It never touches the source action:

1. the pose-bone rotation and location F-curves of the action the active
   armature plays (a comparison copy's result too; curves of bones the armature
   lacks are left out with a warning; NaN keys and ranges without keys refused)
   (:func:`fcurves.pose_curves`) are sampled by Blender's own evaluation at
   every frame of the range (:func:`action.bake_values`, a baked temporary copy);
2. :class:`interp.rig.RigModel` — bone-space forward kinematics exactly as
   Blender poses the armature — is the error model (heads and tails in cm);
3. :func:`interp.reduce.reduce` picks the keys (``POSES``: the same frames on
   every curve that moves, every key an editable pose, a constant curve keyed
   at its ends; ``CURVES``: per curve) for a
   budget (``ratio`` of the frames) or a tolerance (every frame's MPJPE ≤
   ``tolerance_cm``) and fits FREE or ALIGNED handles;
4. the new action ``"<source>.reduced.<MODE>.<percent>"`` gets only the kept
   keys, ordinary Bezier keys with the fitted handles
   (:func:`action.set_bezier_keys`), on the active armature or on the linked
   duplicate of a comparison (:mod:`blender.resample`'s copy and arrangement);
5. the result is measured by Blender's evaluation of both actions at every
   frame (baked, then the same FK): MPJPE mean and worst frame, in the
   summary on the action and in the panel.

Keyframe points are counted over the reduced curves (rotation and location),
the same way for every method (:func:`keyframe_points`).  What the model
leaves out: constraints, drivers and non-default bone inheritance (the pose
Blender shows then differs from the FK by those, equally for source and result).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from types import SimpleNamespace

import bpy
import numpy as np

from ..interp import reduce as key_reduction
from ..interp.rig import EULER_MODES, Rig, RigModel
from . import compat, resample
from . import fcurves as fcurve_io
from .resample import Outcome

MODE_ITEMS = (
    ("POSES", "Poses", "The same key frames on every curve that moves: every key is an editable pose"),
    ("CURVES", "Curves", "Key frames chosen per curve (as Graph Editor > Decimate): fewer keys, no poses"),
)
TARGET_ITEMS = (
    ("RATIO", "Ratio", "Keep a fraction of the frames as keys"),
    ("ERROR", "Error", "As few keys as keep every frame's MPJPE within the tolerance"),
)
HANDLE_ITEMS = (
    ("ALIGNED", "Aligned", "Both handles of a key on one line (smooth through the key, editable)"),
    ("FREE", "Free", "Each handle fitted on its own (closest, may kink at keys)"),
)
METHOD_PREFIX = "reduce_"  # the result's mocap_method: reduce_poses / reduce_curves


class ReduceError(ValueError):
    """A case the operator refuses, with the message for the user."""


# --- the rig ---------------------------------------------------------------------------


def rig_of(obj, scene) -> Rig:
    """The :class:`Rig` of armature ``obj`` (bones parents-first, its pose bones' current values)."""
    bones = obj.data.bones
    depth = {}
    for b in bones:
        d, p = 0, b.parent
        while p is not None:
            d, p = d + 1, p.parent
        depth[b.name] = d
    order = sorted(range(len(bones)), key=lambda i: depth[bones[i].name])  # stable: parents first
    names = [bones[i].name for i in order]
    index = {n: i for i, n in enumerate(names)}
    pose = obj.pose.bones
    modes = []
    for n in names:
        mode = pose[n].rotation_mode
        if mode != "QUATERNION" and mode not in EULER_MODES:
            raise ReduceError(f"{obj.name}: bone {n} uses rotation mode {mode}: quaternion or Euler needed")
        modes.append(mode)
    base = {
        prop: np.array([tuple(getattr(pose[n], prop)) for n in names])
        for prop in ("location", "rotation_quaternion", "rotation_euler", "scale")
    }
    return Rig(
        names=names,
        parents=[index[bones[n].parent.name] if bones[n].parent else -1 for n in names],
        matrix_local=np.array([np.array(bones[n].matrix_local) for n in names]),
        lengths=np.array([bones[n].length for n in names]),
        modes=modes,
        world=np.array(obj.matrix_world),
        cm_per_unit=100.0 * scene.unit_settings.scale_length,
        base=base,
    )


def channel_layout(curves: dict) -> list[tuple[str, str, int]]:
    """The reduced channels ``(bone, property, index)`` of :func:`action.pose_curves`, in a fixed order."""
    return sorted((bone, prop, i) for (bone, prop), group in curves.items() for i in group)


def keyframe_points(action, layout) -> int:
    """Keyframe points of ``action`` on the curves of ``layout`` (how every method's keys are counted)."""
    want = {(fcurve_io.fcurve_path(b, p), i) for b, p, i in layout}
    return sum(
        len(fc.keyframe_points) for fc in compat.fcurves(action) if (fc.data_path, fc.array_index) in want
    )


def curve_paths(layout) -> list[tuple[str, int]]:
    return [(fcurve_io.fcurve_path(b, p), i) for b, p, i in layout]


def frame_mpjpe(model: RigModel, truth_positions: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``(F,)``: each frame's mean joint distance (heads and tails, cm) to ``truth_positions``."""
    return np.linalg.norm(model.positions(values) - truth_positions, axis=-1).mean(axis=-1)


# --- the run ---------------------------------------------------------------------------


@dataclass
class Plan:
    """A checked request: everything needed to run, made before anything changes."""

    obj: object
    source_obj: object  # the armature a comparison copy duplicates
    source: object  # the source action
    layout: list
    frames: np.ndarray  # (F,) integer scene frames
    mode: str
    target: str
    ratio: float
    tolerance_cm: float
    handles: str
    compare: str
    method: object = None  # SimpleNamespace(id=…): what scene.resample's arrangement colours by
    schedule: object = None  # SimpleNamespace(keys=…): the kept pose frames (indices into frames)
    name: str = ""
    existing: object = None
    timings: dict = field(default_factory=dict)
    warnings: tuple = ()  # messages for the user (curves left out, the range clamped to the keys)


def plan(context, *, mode: str, target: str, ratio: float, tolerance_cm: float, handles: str,
         frame_range: str, compare: str) -> Plan:  # fmt: skip
    """Check a request (raising :class:`ReduceError` with the user's message); changes nothing."""
    obj = context.active_object
    if obj is None or obj.type != "ARMATURE":
        what = "nothing is active" if obj is None else f"{obj.name} is a {obj.type.lower()}"
        raise ReduceError(f"Select an armature with an action ({what})")
    source = playing_action(obj)
    if source is None:
        raise ReduceError(f"{obj.name} has no action to reduce")
    if source.library is not None:
        raise ReduceError(f"{source.name} is linked from {source.library.filepath}: make it local first")
    curves, notes = _own_curves(obj, source)
    if not curves:
        raise ReduceError(f"{source.name} has no pose-bone rotation or location curves of {obj.name}'s bones")
    try:
        fcurve_io.check_finite(source, curves)
        frames = resample.clip_frames(source, curves, context.scene, frame_range)
        frames, clamped = resample.fit_range(frames, resample.keyed_frames(curves), frame_range.lower())
    except (resample.ResampleError, fcurve_io.NonFiniteKeyError) as exc:
        raise ReduceError(str(exc)) from None
    notes += clamped
    if len(frames) < 3:
        raise ReduceError(
            f"The {frame_range.lower()} range has {len(frames)} frame(s): at least 3 are needed"
        )
    if target == "RATIO" and not 0.0 < ratio < 1.0:
        raise ReduceError(
            f"Ratio must be between 0 and 1 (the fraction of frames kept as keys), not {ratio:g}"
        )
    if target == "ERROR" and not tolerance_cm > 0.0:
        raise ReduceError(f"Tolerance must be more than 0 cm, not {tolerance_cm:g}")
    layout = channel_layout(curves)
    if target == "RATIO" and round(ratio * len(frames)) < 2:
        raise ReduceError(
            f"Ratio {ratio:g} keeps fewer than 2 keys of {len(frames)} frames: at least {2 / len(frames):.3g}"
        )
    src_obj_name = obj.get(resample.SOURCE_OBJECT_TAG)
    source_obj = bpy.data.objects.get(src_obj_name) if src_obj_name else None
    source_obj = source_obj if source_obj is not None and source_obj.data == obj.data else obj
    rig_of(source_obj, context.scene)  # refuses unsupported rotation modes now
    if compare == "SIDE_BY_SIDE":
        count = len(resample._comparison_figures(context.scene, source_obj, "")) + 2  # + input, + this one
        if count > resample._max_side():
            raise ReduceError(
                f"Side by side shows at most {resample._max_side()} figures ({count} with this one): "
                "use Superimposed, or delete some copies"
            )
    return Plan(obj, source_obj, source, layout, frames, mode, target, ratio, tolerance_cm, handles, compare,
                method=SimpleNamespace(id=METHOD_PREFIX + mode.lower()), warnings=tuple(notes))  # fmt: skip


def playing_action(obj):
    """The action armature ``obj`` plays (what Reduce Keys reduces: a comparison copy's result too)."""
    adt = obj.animation_data
    return adt.action if adt is not None else None


def _own_curves(obj, action) -> tuple[dict, list[str]]:
    """:func:`fcurves.pose_curves` of ``action`` on ``obj``'s bones, and a warning naming the bones
    the action animates that ``obj`` lacks (their curves are left out of the result)."""
    curves = fcurve_io.pose_curves(action)
    bones = obj.pose.bones
    ghosts = sorted({bone for bone, _ in curves if bone not in bones})
    if not ghosts:
        return curves, []
    shown = ", ".join(ghosts[:5]) + (f" and {len(ghosts) - 5} more" if len(ghosts) > 5 else "")
    note = f"{action.name} animates bones {obj.name} does not have ({shown}): their curves are left out"
    return {key: group for key, group in curves.items() if key[0] in bones}, [note]


def result_name(source_name: str, mode: str, percent: float) -> str:
    """``<source>.reduced.<MODE>.<percent>``, the percent as the summary shows it (one decimal)."""
    return f"{source_name}.reduced.{mode}.{percent:.1f}"


def _reduce(model: RigModel, p: Plan):
    """The core's reduction of ``model`` for the plan's target (its error messages become the user's)."""
    options = {"mode": p.mode, "handles": p.handles}
    if p.target == "RATIO":
        options["ratio"] = p.ratio
    else:
        options["tolerance"] = ("max_cm", p.tolerance_cm)
    try:
        return key_reduction.reduce(model, **options)
    except ValueError as exc:
        raise ReduceError(f"Reduce Keys: {exc}") from None


def run(context, p: Plan, progress=None) -> Outcome:
    """Reduce, write the result action (and, for a comparison, the copy), measure; returns the outcome.

    ``progress(fraction)`` is called between the stages.  Raises
    :class:`ReduceError` before anything changes when the request cannot be met.
    """
    step = progress or (lambda _f: None)
    start = time.perf_counter()
    first, last = int(p.frames[0]), int(p.frames[-1])
    paths = curve_paths(p.layout)
    values = fcurve_io.bake_values(p.source, paths, first, last)
    model = RigModel(rig_of(p.source_obj, context.scene), p.layout, values)
    step(0.1)
    red = _reduce(model, p)
    step(0.7)
    n_frames, n_curves = len(p.frames), len(p.layout)
    percent = 100.0 * red.n_keys / (n_frames * n_curves)
    p.name = result_name(p.source.name, p.mode, percent)
    existing = bpy.data.actions.get(p.name)
    if existing is not None and (existing.get(resample.SOURCE_TAG) != p.source.name or existing.library):
        raise ReduceError(f"An action {p.name!r} exists and is not a result of {p.source.name}: rename it")
    pose_keys = np.asarray(red.poses if p.mode == "POSES" else np.zeros(0), dtype=np.int64)
    p.schedule = SimpleNamespace(keys=pose_keys, n_keys=len(pose_keys))
    # Everything is computed: from here on the file changes.
    curves = red.curves()
    action = existing or bpy.data.actions.new(p.name)
    try:
        if existing is not None:
            bag = compat.channelbag(action, ensure=False)
            for fc in list(bag.fcurves) if bag is not None else []:
                bag.fcurves.remove(fc)
        shift = np.array([float(first), 0.0])
        for (bone, _prop, i), (path, _), curve in zip(p.layout, paths, curves, strict=True):
            fc = compat.new_fcurve(action, path, i, bone)
            fcurve_io.set_bezier_keys(fc, curve.co + shift, curve.handle_left + shift,
                                      curve.handle_right + shift, handle_type=p.handles)  # fmt: skip
    except BaseException:
        if existing is None:  # a new action half written is not left behind
            bpy.data.actions.remove(action)
        raise
    target = p.obj if p.compare == "NONE" else resample._copy(context, p)
    compat.assign_action(target, action)
    action.use_fake_user = True  # kept on save when another run takes its place (the Motions list's F)
    if p.compare == "NONE":
        p.source.use_fake_user = True
    seconds = time.perf_counter() - start
    step(0.8)
    blender = fcurve_io.bake_values(action, paths, first, last)  # the new curves as Blender evaluates them
    per_frame = frame_mpjpe(model, model.positions(values), blender)
    metrics = {
        "mpjpe_cm": float(per_frame.mean()),
        "mpjpe_max_cm": float(per_frame.max()),
        "keyframe_points": red.n_keys,
        "keys_percent": percent,
    }
    summary = _summary(p, red, metrics)
    _tag(action, p, red, metrics, summary)
    if p.compare != "NONE":
        resample._arrange(context, p, target)
    step(1.0)
    return Outcome(action, target, summary, metrics, seconds)


def _summary(p: Plan, red, metrics: dict) -> str:
    n_frames = len(p.frames)
    if p.mode == "POSES":
        head = f"POSES: {len(red.poses)} keys of {n_frames} frames ({metrics['keys_percent']:.1f} %)"
    else:
        head = (
            f"CURVES: {red.n_keys} keys on {len(p.layout)} curves of {n_frames} frames "
            f"({metrics['keys_percent']:.1f} %)"
        )
    return f"{head}; MPJPE {metrics['mpjpe_cm']:.2f} cm, max {metrics['mpjpe_max_cm']:.2f} cm vs source"


def _tag(action, p: Plan, red, metrics: dict, summary: str) -> None:
    action[resample.SOURCE_TAG] = p.source.name
    action["mocap_method"] = p.method.id
    action["mocap_reduce_mode"] = p.mode
    action["mocap_reduce_target"] = p.target
    action["mocap_reduce_handles"] = p.handles
    action["mocap_frames"] = [int(p.frames[0]), int(p.frames[-1])]
    if p.mode == "POSES":
        action["mocap_keys"] = [int(k) for k in p.frames[p.schedule.keys]]
    action["mocap_keys_kept"] = int(red.n_keys)
    action["mocap_space"] = "BONE"
    if p.target == "ERROR":
        action["mocap_tolerance_cm"] = p.tolerance_cm
    for k, v in metrics.items():
        action[f"mocap_{k}"] = v
    action["mocap_summary"] = summary
