"""Resample & Interpolate: keep every (N+1)-th frame of an armature action, refill the rest.

The operator never touches the source action.  It writes a new action
``"<source>.<METHOD>.N<n>"`` (re-running replaces that one, found by name and
tag), tagged with its source and the run's metrics, and assigns it to the
active armature (the source keeps a fake user) or, for a comparison, to a
linked duplicate of the armature placed by :func:`comparison.arrange`.

Two spaces:

* **joint space** for armatures of our ASF importer: the pose-bone curves go
  back to ASF joint-space channels (:func:`action.joint_clip`, the stored axis
  frames), ``interp.methods`` runs on them exactly as ``cli.py interpolate``
  runs on the files, and :func:`action.joint_result_tracks` turns the result
  back into the source's curves; geodesic and MPJPE by
  :func:`interp.metrics.dropped_errors`;
* **bone space** for any other armature (BVH, FBX, hand-made):
  :func:`interp.tracks.interpolate_tracks` on each pose bone's rotation
  curves in its own mode and its location curves.

Kept keys are the source key values bit for bit, Blender key type
``'KEYFRAME'``; refilled frames are ``'GENERATED'`` keys, and a curve that
Blender's own F-curve plays exactly (Linear / Bezier Euler on Euler bones, a
linear or Bezier root translation) holds the kept keys only
(:func:`fcurves.write_tracks`).  The curves are read and written by
:mod:`blender.fcurves` (one ``foreach_get`` / ``foreach_set`` per F-curve);
this module only plans, runs, tags and arranges.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import bpy
import numpy as np

from ..interp import keyframes, methods
from ..interp.metrics import TruthCache, dropped_errors
from ..interp.tracks import curve_of, interpolate_tracks
from ..view import palette
from . import armature as asf_armature
from . import compat
from . import fcurves as fcurve_io

SOURCE_TAG = "mocap_source"  # on a result action: the source action's name
SOURCE_OBJECT_TAG = "mocap_source_object"  # on a comparison copy: the source armature's name

COMPARE_ITEMS = (
    ("NONE", "None", "Put the result on the active armature (the source action keeps a fake user)"),
    ("SUPERIMPOSED", "Superimposed", "A linked duplicate at the same place, drawn in the method's colour"),
    ("SIDE_BY_SIDE", "Side by Side", "A linked duplicate beside the capture (1.5 × skeleton width)"),
)
_TRUTH = TruthCache()  # the true FK of the last source clip (re-used by runs on the same content)
RANGE_ITEMS = (
    ("ACTION", "Action", "The action's frame range (its manual range when set, else its keys)"),
    ("SCENE", "Scene", "The scene's start and end frames"),
)


def method_items(_self=None, _context=None):
    """EnumProperty items over the interp registry: (id, label, description)."""
    return [(m.id, m.label, m.description) for m in methods.METHODS.values()]


class ResampleError(ValueError):
    """A case the operator refuses, with the message for the user."""


# --- the run -----------------------------------------------------------------------------


@dataclass
class Plan:
    """A checked request: everything needed to run, made before anything changes."""

    obj: object  # the active armature
    source_obj: object  # the armature a comparison copy duplicates
    source: object  # the source action
    curves: dict
    frames: np.ndarray  # (F,) scene frames of the clip
    schedule: object
    method: object
    n_skip: int
    name: str  # of the result action (and copy)
    existing: object  # the result action to replace, or None
    compare: str
    joint: bool  # ASF joint space, else bone space
    real: np.ndarray = None  # (F,) bool: frames the source has a key on (the only ones errors look at)
    warnings: tuple = ()  # messages for the user (the range clamped to the source's keys)


def result_name(source_name: str, method_id: str, n_skip: int) -> str:
    return f"{source_name}.{method_id}.N{n_skip}"


def source_action(obj):
    """The action a run on ``obj`` resamples: its active action, or that result's source."""
    adt = obj.animation_data
    action = adt.action if adt is not None else None
    if action is None:
        raise ResampleError(f"{obj.name} has no action to resample")
    name = action.get(SOURCE_TAG)
    if name is None:
        return action
    source = bpy.data.actions.get(name)
    if source is None:
        raise ResampleError(f"{action.name} is a result of {name!r}, which is no longer in the file")
    return source


def clip_frames(action, curves: dict, scene, frame_range: str) -> np.ndarray:
    """The integer scene frames of the clip: the action's range or the scene's."""
    if frame_range == "SCENE":
        first, last = scene.frame_start, scene.frame_end
    elif action.use_frame_range:
        first, last = action.frame_start, action.frame_end
    else:
        times = [t for group in curves.values() for _, t, _ in group.values() if len(t)]
        if not times:
            raise ResampleError(f"{action.name} has no keys")
        first, last = min(float(t[0]) for t in times), max(float(t[-1]) for t in times)
    first, last = int(round(first)), int(round(last))
    return np.arange(first, last + 1, dtype=np.float64)


def keyed_frames(curves: dict) -> np.ndarray:
    """The integer frames holding a key of any of the source's pose curves (sorted, unique)."""
    times = [np.asarray(t, dtype=np.float64) for group in curves.values() for _, t, _ in group.values()]
    times = [t for t in times if len(t)]
    return np.unique(np.round(np.concatenate(times))) if times else np.zeros(0)


def fit_range(frames: np.ndarray, keyed: np.ndarray, what: str) -> tuple[np.ndarray, list[str]]:
    """``frames`` clamped to the source's keyed frames ``keyed``, with a warning when clamped.

    A range holding fewer than two keyed frames has nothing to resample:
    :class:`ResampleError`.
    """
    first, last = int(frames[0]), int(frames[-1])
    inside = keyed[(keyed >= first) & (keyed <= last)]
    if len(inside) < 2:
        span = f"frames {int(keyed[0])}-{int(keyed[-1])}" if len(keyed) else "no keys"
        raise ResampleError(
            f"The {what} range {first}-{last} holds {len(inside)} of the source's keyed frames ({span}): "
            "at least 2 are needed"
        )
    lo, hi = int(inside[0]), int(inside[-1])
    if (lo, hi) == (first, last):
        return frames, []
    message = f"The {what} range {first}-{last} reaches beyond the source's keys: resampling frames {lo}-{hi}"
    return np.arange(lo, hi + 1, dtype=np.float64), [message]


def plan(context, *, n_skip: int, method_id: str, keep_last: bool, frame_range: str, compare: str) -> Plan:
    """Check a request (raising :class:`ResampleError` with the user's message); changes nothing."""
    obj = context.active_object
    if obj is None or obj.type != "ARMATURE":
        what = "nothing is active" if obj is None else f"{obj.name} is a {obj.type.lower()}"
        raise ResampleError(f"Select an armature with an action ({what})")
    source = source_action(obj)
    if source.library is not None:
        raise ResampleError(f"{source.name} is linked from {source.library.filepath}: make it local first")
    curves = fcurve_io.pose_curves(source)
    if not any(prop.startswith("rotation") for _, prop in curves):
        raise ResampleError(f"{source.name} has no pose-bone rotation curves")
    joint = asf_armature.is_acclaim_armature(obj)
    try:
        fcurve_io.check_finite(source, curves)
        if joint:
            asf_armature.check_skeleton(obj)
    except (fcurve_io.NonFiniteKeyError, asf_armature.SkeletonError) as exc:
        raise ResampleError(str(exc)) from None
    frames = clip_frames(source, curves, context.scene, frame_range)
    keyed = keyed_frames(curves)
    frames, notes = fit_range(frames, keyed, frame_range.lower())
    n = len(frames)
    try:
        keyframes.check_n_skip(n_skip, n, what="the range")
    except ValueError as exc:
        where = f"the {frame_range.lower()} range, frames {int(frames[0])}-{int(frames[-1])}"
        raise ResampleError(f"{exc} ({where})") from None
    real = np.isin(frames, keyed)
    method = methods.get_method(method_id)
    name = result_name(source.name, method.id, n_skip)
    existing = bpy.data.actions.get(name)
    if existing is not None and (existing.get(SOURCE_TAG) != source.name or existing.library is not None):
        raise ResampleError(f"An action {name!r} exists and is not a result of {source.name}: rename it")
    src_obj_name = obj.get(SOURCE_OBJECT_TAG)
    source_obj = bpy.data.objects.get(src_obj_name) if src_obj_name else None
    source_obj = source_obj if source_obj is not None and source_obj.data == obj.data else obj
    if compare == "SIDE_BY_SIDE":
        count = len(_comparison_figures(context.scene, source_obj, name)) + 2  # + input, + this one
        limit = _max_side()
        if count > limit:
            raise ResampleError(
                f"Side by side shows at most {limit} figures ({count} with this one): "
                "use Superimposed, or delete some copies"
            )
    schedule = keyframes.uniform(n, n_skip, keep_last=keep_last)
    return Plan(
        obj, source_obj, source, curves, frames, schedule, method, n_skip, name, existing, compare, joint,
        real, tuple(notes),
    )  # fmt: skip


@dataclass
class Outcome:
    action: object
    target: object
    summary: str
    metrics: dict
    seconds: float


def run(context, p: Plan) -> Outcome:
    """Interpolate, then write the result action and (for a comparison) the copy; returns the outcome."""
    start = time.perf_counter()
    tracks = fcurve_io.read_tracks(p.obj, p.curves, p.frames)
    schedule = p.schedule
    metrics = {}
    if p.joint:
        clip = fcurve_io.joint_clip(p.obj, tracks, continuous=p.method.rotation == "euler")
        result = methods.run(clip.channels, schedule, p.method.id)
        true_pos = _TRUTH.positions(clip.skeleton, clip.channels, clip.truth)  # shared by runs on one source
        geo, per_frame = dropped_errors(
            clip.skeleton, clip.channels, clip.truth, result, truth_positions=true_pos
        )
        per_frame = per_frame[p.real[schedule.dropped]] if per_frame.size else per_frame
        metrics["mpjpe_cm"] = float(per_frame.mean()) if per_frame.size else float("nan")
        result_tracks = fcurve_io.joint_result_tracks(p.obj, clip, result, tracks)
        used = result.method
    else:
        result_tracks, geo = interpolate_tracks(tracks, schedule, p.method.id)
        used = curve_of(p.method.id, schedule.n_keys)[0].id
    geo = geo[p.real[schedule.dropped]] if len(geo) else geo  # errors on the source's own frames only
    metrics["measured_frames"] = int(np.count_nonzero(p.real & schedule.dropped))
    # Everything is computed: from here on the file changes.
    action = p.existing or bpy.data.actions.new(p.name)
    if p.existing is not None:
        bag = compat.channelbag(action, ensure=False)
        for fc in list(bag.fcurves) if bag is not None else []:
            bag.fcurves.remove(fc)
    target = p.obj if p.compare == "NONE" else _copy(context, p)
    resolved = methods.get_method(p.method.id).resolved(schedule.n_keys)
    fcurve_io.write_tracks(action, result_tracks, p.frames, schedule=schedule, method=resolved)
    compat.assign_action(target, action)
    action.use_fake_user = True  # kept on save when another run takes its place (the Motions list's F)
    if p.compare == "NONE":
        p.source.use_fake_user = True
    metrics.update(geodesic_mean_deg=float(geo.mean()) if geo.size else float("nan"),
                   geodesic_max_deg=float(geo.max()) if geo.size else float("nan"))  # fmt: skip
    summary = _summary(p, used, metrics)
    _tag(action, p, used, metrics, summary)
    if p.compare != "NONE":
        _arrange(context, p, target)
    return Outcome(action, target, summary, metrics, time.perf_counter() - start)


def _summary(p: Plan, used: str, metrics: dict) -> str:
    label = p.method.label if used == p.method.id else f"{p.method.label} (as {used}: < 3 keys)"
    head = f"{label}, N = {p.n_skip}: {p.schedule.n_keys} keys kept of {len(p.frames)}"
    if not metrics.get("measured_frames", 1):
        return f"{head}; no source frame between the keys to measure the error on"
    if "mpjpe_cm" in metrics:
        return f"{head}; MPJPE {metrics['mpjpe_cm']:.1f} cm vs source"
    mean, worst = metrics["geodesic_mean_deg"], metrics["geodesic_max_deg"]
    return f"{head}; geodesic {mean:.2f}° mean, {worst:.1f}° max vs source"


def _tag(action, p: Plan, used: str, metrics: dict, summary: str) -> None:
    action[SOURCE_TAG] = p.source.name
    action["mocap_method"] = p.method.id
    action["mocap_method_used"] = used
    action["mocap_n_skip"] = p.n_skip
    action["mocap_keep_last"] = bool(p.schedule.keys[-1] == len(p.frames) - 1)
    action["mocap_frames"] = [int(p.frames[0]), int(p.frames[-1])]
    action["mocap_keys"] = [int(k) for k in p.frames[p.schedule.keys]]
    action["mocap_keys_kept"] = p.schedule.n_keys
    action["mocap_space"] = "JOINT" if p.joint else "BONE"
    for k, v in metrics.items():
        action[f"mocap_{k}"] = v
    action["mocap_summary"] = summary


# --- comparison copies -------------------------------------------------------------------


def _layout_module():
    try:
        from . import comparison, figures
    except ImportError:  # the comparison module is optional: a plain offset then
        return None, None
    return comparison, figures


def _max_side() -> int:
    comparison, _ = _layout_module()
    return comparison.MAX_SIDE if comparison is not None else 5


def _comparison_figures(scene, source_obj, name: str) -> list:
    """The copies of ``source_obj`` already in ``scene`` (other than ``name``), oldest first."""
    found = [
        o
        for o in scene.objects
        if o.type == "ARMATURE" and o.get(SOURCE_OBJECT_TAG) == source_obj.name and o.name != name
    ]
    return sorted(found, key=lambda o: o.get("mocap_order", 0))


def _copy(context, p: Plan):
    """The linked duplicate ``p.name`` of the source armature (made once, re-used on re-runs)."""
    copy = bpy.data.objects.get(p.name)
    if copy is None or copy.get(SOURCE_OBJECT_TAG) != p.source_obj.name or copy.data != p.source_obj.data:
        copy = p.source_obj.copy()  # shares the armature data: a linked duplicate
        copy.name = p.name
        for coll in p.source_obj.users_collection:
            coll.objects.link(copy)
        copy[SOURCE_OBJECT_TAG] = p.source_obj.name
        copy["mocap_order"] = 1 + max(
            (o.get("mocap_order", 0) for o in bpy.data.objects if o.get(SOURCE_OBJECT_TAG)), default=0
        )
    if copy.name not in context.scene.objects:
        context.scene.collection.objects.link(copy)
    return copy


def _kept_keys(obj, act) -> frozenset:
    """The kept-key frames of an earlier copy: its action's ``mocap_keys`` tag (else the figure's)."""
    keys = act.get("mocap_keys") if act is not None else None
    if keys is None:
        keys = obj.get("mocap_keys", ())
    return frozenset(int(k) for k in keys)


def _arrange(context, p: Plan, copy) -> None:
    """Place the source and its copies (superimposed or side by side) and colour the copy's bones."""
    comparison, figures = _layout_module()
    others = _comparison_figures(context.scene, p.source_obj, copy.name) + [copy]
    keys = frozenset(int(k) for k in p.frames[p.schedule.keys])
    layout = "SUPERIMPOSED" if p.compare == "SUPERIMPOSED" else "SIDE"
    if comparison is not None:
        figs = [figures.Figure(p.source_obj, "Input")]
        for o in others:
            act = o.animation_data.action if o.animation_data else None
            method = act.get("mocap_method") if act is not None else None
            n = act.get("mocap_n_skip") if act is not None else None
            label = comparison.method_label(method, n) if method else o.name
            if method and act.get("mocap_keys_percent") is not None:  # a Reduce Keys result: its share kept
                label = f"{label} {float(act['mocap_keys_percent']):.1f} %"
            kept = keys if o == copy else _kept_keys(o, act)  # re-arranging must not erase earlier marks
            figs.append(figures.Figure(o, label, method, kept))
        comparison.arrange(figs, layout)
        rgb = palette.color(p.method.id)  # sRGB, as bone colours take it
    else:
        width = max(p.source_obj.dimensions.x, 0.5)
        for i, o in enumerate(others, start=1):
            o.delta_location = (1.5 * width * i, 0.0, 0.0) if layout == "SIDE" else (0.0, 0.0, 0.0)
        rgb = palette.color(p.method.id)
    copy.show_in_front = layout == "SUPERIMPOSED"
    for pb in copy.pose.bones:
        pb.color.palette = "CUSTOM"
        pb.color.custom.normal = rgb
        pb.color.custom.select = tuple(min(1.0, c * 1.3 + 0.1) for c in rgb)
        pb.color.custom.active = (1.0, 1.0, 1.0)
    copy.select_set(True)
    p.source_obj.select_set(True)
