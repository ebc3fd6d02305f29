"""Fill Gaps and Find Glitches on an armature action: the runner of ``anim.mocap_fill_gaps`` and
``anim.mocap_find_glitches``.

The gaps come from the action itself (:func:`plan`):

* ``MISSING``: the frames where a bone's curves have no key, between that
  bone's first and last key, on the integer frames of the action's range
  (the user deleted bad keys in the Dope Sheet or the Graph Editor; a bone
  missing a key on any of its curves misses that frame);
* ``SELECTED``: the selected pose bones over a frame range;
* ``GLITCHES``: what :func:`interp.glitches.find` finds (pops, flips, frozen
  bones, dropouts to the rest pose), whose keys are there but wrong;
* ``SELECTED_KEYS``: the frames of each bone's selected keys (Find Glitches
  selects its finds, the user reviews the selection).

Two spaces, as Resample & Interpolate reads armatures: our ASF armatures in
ASF joint space (:func:`fcurves.joint_clip`: the AMC's angles and dofs, the
skeleton for the glitch finder's neighbours); any other armature (BVH, FBX,
hand-made) in bone space (:func:`bone_channels`: each pose bone's rotation
in its own mode as a 3-dof bone, the top bone with a location as the root,
the armature's hierarchy for the neighbours).  :func:`interp.gaps.fill`
refills the gaps and only the gap frames are keyed back
(:func:`fcurves.put_keys`): known keys keep their values.  In place (the
operator is undoable) or on a copy ``"<source>.filled"`` assigned to the
armature, the source kept with a fake user.  Everything is computed before
the first key changes, so a refused or failed fill leaves the file as it was.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass
from types import SimpleNamespace

import bpy
import numpy as np

from ..interp import euler as euler_angles
from ..interp import gaps as gap_fill
from ..interp import glitches, kinematics, methods
from ..interp import rotations as rot
from ..interp.channels import Channels
from . import armature as asf_armature
from . import compat
from . import fcurves as fcurve_io
from .resample import clip_frames, keyed_frames

SOURCE_ITEMS = (
    ("MISSING", "Missing Keys", "The frames where a bone's curves have no key between its keys "
     "(keys deleted in the Dope Sheet or Graph Editor)"),
    ("SELECTED", "Selected Bones", "The selected pose bones over the frame range below"),
    ("GLITCHES", "Glitches", "What Find Glitches finds: pops, flipped and frozen bones, dropouts to the "
     "rest pose"),
    ("SELECTED_KEYS", "Selected Keys", "The frames of each bone's selected keys (what Find Glitches "
     "selected, once reviewed)"),
)  # fmt: skip
FILLED_TAG = "mocap_filled_from"  # on a new action: the source action's name
SUMMARY_TAG = "mocap_fill_summary"  # on the filled action: the last fill's summary line
GAPS_TAG = "mocap_fill_gaps"  # and one line per gap filled
GLITCH_TAG = "mocap_glitch_summary"  # on an action: what Find Glitches found last
DENSE = 0.5  # a capture has keys on at least this share of its range's frames


def method_items(_self=None, _context=None):
    """EnumProperty items: Auto, Pattern, then the interp registry's methods."""
    return [
        (gap_fill.AUTO, "Auto", "Per gap the best of the measurements: the C2 spline, "
         "averaged with pattern fill on long gaps where the clip repeats itself"),
        (gap_fill.PATTERN, "Pattern", "The best-matching stretch of the same clip, blended onto the "
         "gap's ends (the C2 spline where none matches)"),
    ] + [(m.id, m.label, m.description) for m in methods.METHODS.values()]  # fmt: skip


class FillError(ValueError):
    """A case the operator refuses, with the message for the user."""


@dataclass
class Clip:
    """An armature's action read for a fill: its channels and where each bone's keys are."""

    obj: object
    action: object
    curves: dict
    frames: np.ndarray  # (F,) integer scene frames of the range
    tracks: list
    channels: Channels  # joint space (ASF armatures) or bone space (the others, :func:`bone_channels`)
    known: np.ndarray  # (F, B) bool, bones in channels.names order: every curve of the bone keyed
    bones: list  # (B,) the pose bone of each channel (bone space: the root channel is "root")
    near: list  # (B,) the neighbours of each bone (interp.glitches.neighbours)
    joint: object = None  # fcurves.JointClip of an ASF armature, else None
    chain: object = None  # interp.kinematics.Chain: the fill's world rotations (None: on local ones)


def bone_channels(obj, tracks) -> tuple[Channels, list[str]]:
    """Bone-space tracks of any armature as ``Channels`` and the pose bone of each channel.

    Every bone with a rotation is a 3-dof bone in its own Euler order (its
    curves' angles themselves) or, for a quaternion bone, in XYZ (continuous
    angles; the fill writes its quaternions).  The top bone with a location is
    the channel ``"root"``, its location the root translation.
    """
    depth = {}
    for b in obj.data.bones:
        d, parent = 0, b.parent
        while parent is not None:
            d, parent = d + 1, parent.parent
        depth[b.name] = d
    located = [t for t in tracks if t.location is not None]
    root = min(located, key=lambda t: depth.get(t.bone, 0)).bone if located else None
    used = [t for t in tracks if t.rotation is not None or t.bone == root]
    F = len(next(t.rotation if t.rotation is not None else t.location for t in used))
    euler = np.zeros((F, len(used), 3))
    orders, mask = [], np.zeros((len(used), 3), dtype=bool)
    for b, t in enumerate(used):
        orders.append("XYZ" if t.mode == "QUATERNION" else t.mode)
        if t.rotation is None:
            continue
        mask[b] = True
        if t.mode == "QUATERNION":
            euler[:, b] = np.degrees(euler_angles.continuous(t.quaternions[:, None], ["XYZ"])[:, 0])
        else:
            euler[:, b] = np.degrees(t.rotation)
    names = ["root" if t.bone == root else t.bone for t in used]
    names = [f"{n} (bone)" if n == "root" and t.bone != root else n for n, t in zip(names, used, strict=True)]
    translation = next((t.location for t in used if t.bone == root), np.zeros((F, 3)))
    channels = Channels(names, euler, mask, orders, np.array(translation, dtype=np.float64))
    return channels, [t.bone for t in used]


def _hierarchy(obj, bones) -> dict:
    """``{channel: parent channel or None}`` from the armature's hierarchy (through bones without curves)."""
    index = {n: b for b, n in enumerate(bones)}
    parents = {}
    for b, name in enumerate(bones):
        parent = obj.data.bones[name].parent if name in obj.data.bones else None
        while parent is not None and parent.name not in index:  # through bones with no curves
            parent = parent.parent
        parents[b] = index.get(parent.name) if parent is not None else None
    return parents


def _bone_chain(obj, bones, parents) -> kinematics.Chain | None:
    """The armature's rest pose as a :class:`interp.kinematics.Chain` of the bone-space channels: a bone's
    joint frame its rest orientation in the armature, its offset head to tail (a bone's head off its
    parent's tail is left out: the offsets only weigh the probes of the C2 spline's layout).  None where a
    channel comes before its parent's (the fill then runs on local rotations)."""
    if any(p is not None and p > b for b, p in parents.items()):
        return None
    rest = [obj.data.bones[n] for n in bones]
    return kinematics.Chain(
        np.array([-1 if parents[b] is None else parents[b] for b in range(len(bones))]),
        np.array([tuple(b.matrix_local.to_quaternion()) for b in rest], dtype=np.float64),
        np.array([tuple(b.tail_local - b.head_local) for b in rest], dtype=np.float64),
    )


def read(context, *, what: str = "fill") -> Clip:
    """The active armature's action as a :class:`Clip`; :class:`FillError` for what cannot be read."""
    obj = context.active_object
    if obj is None or obj.type != "ARMATURE":
        state = "nothing is active" if obj is None else f"{obj.name} is a {obj.type.lower()}"
        raise FillError(f"Select an armature with an action to {what} ({state})")
    action = obj.animation_data.action if obj.animation_data else None
    if action is None:
        raise FillError(f"{obj.name} has no action to {what}")
    if action.library is not None:
        raise FillError(f"{action.name} is linked from {action.library.filepath}: make it local first")
    curves = fcurve_io.pose_curves(action)
    if not any(prop.startswith("rotation") for _, prop in curves):
        raise FillError(f"{action.name} has no pose-bone rotation curves")
    frames = clip_frames(action, curves, context.scene, "ACTION")
    keyed = keyed_frames(curves)
    inside = np.count_nonzero(np.isin(frames, keyed))
    if inside < DENSE * len(frames):
        tool = "Fill Gaps" if what == "fill" else "Find Glitches"
        raise FillError(
            f"{action.name} has keys on {inside} of its {len(frames)} frames "
            f"({int(frames[0])}-{int(frames[-1])}): {tool} works on a capture keyed on (nearly) every frame"
        )
    tracks = fcurve_io.read_tracks(obj, curves, frames)
    joint = None
    if asf_armature.is_acclaim_armature(obj):
        joint = fcurve_io.joint_clip(obj, tracks)
        channels, bones = joint.channels, list(joint.channels.names)
        near = glitches.neighbours(joint.skeleton, bones)
        chain = kinematics.chain(joint.skeleton, bones)
    else:
        channels, bones = bone_channels(obj, tracks)
        parents = _hierarchy(obj, bones)
        skeleton = SimpleNamespace(bones={
            channels.names[b]: SimpleNamespace(parent=None if p is None else channels.names[p])
            for b, p in parents.items()
        })  # fmt: skip
        near = glitches.neighbours(skeleton, channels.names)
        chain = _bone_chain(obj, bones, parents)
    times = {
        (fcurve_io.fcurve_path(bone, prop), i): t
        for (bone, prop), group in curves.items()
        for i, (_fc, t, _v) in group.items()
    }
    f32 = frames.astype(np.float32)
    known = np.ones((len(frames), len(bones)), dtype=bool)
    index = {n: b for b, n in enumerate(bones)}
    for t in tracks:
        b = index.get(t.bone)
        if b is None:
            continue
        for path in t.paths:
            known[:, b] &= np.isin(f32, times[path])
    return Clip(obj, action, curves, frames, tracks, channels, known, bones, near, joint, chain)


# --- Find Glitches --------------------------------------------------------------------------


def find_glitches(c: Clip) -> list:
    """The glitches of ``c`` (:func:`interp.glitches.find`, frozen bones judged by their neighbours in the
    hierarchy, pops of an ASF armature by the pose below the bone), as :class:`interp.gaps.Gap` on
    frames ``0..F-1`` of ``c.frames``, channel names."""
    skeleton = c.joint.skeleton if c.joint is not None else None  # bone-space clips: no skeleton
    return glitches.find(c.channels, skeleton=skeleton, near=c.near)


def bone_of(c: Clip, channel: str) -> str:
    """The pose bone of channel ``channel``."""
    return c.bones[c.channels.names.index(channel)]


def bone_paths(c: Clip) -> dict:
    """``{pose bone: [(data_path, index)]}``: the curves each bone's pose was read from."""
    return {t.bone: sorted(t.paths) for t in c.tracks}


def select_keys(c: Clip, gaps) -> int:
    """Select the keys of ``gaps``' bones at their frames (control points and handles) and deselect every
    other key of the action's pose curves; returns the keys selected."""
    frames_of = {}
    for g in gaps:
        frames_of.setdefault(bone_of(c, g.bone), []).append(c.frames[g.first : g.last + 1])
    wanted = {}
    for bone, paths in bone_paths(c).items():
        if bone in frames_of:
            f = np.concatenate(frames_of[bone]).astype(np.float32)
            wanted.update((p, f) for p in paths)
    count = 0
    for group in c.curves.values():
        for fc, t, _v in group.values():
            f = wanted.get((fc.data_path, fc.array_index))
            sel = np.isin(t, f) if f is not None else np.zeros(len(t), dtype=bool)
            for prop in ("select_control_point", "select_left_handle", "select_right_handle"):
                fc.keyframe_points.foreach_set(prop, sel)
            fc.select = bool(sel.any())
            count += int(sel.sum())
    return count


def glitch_summary(c: Clip, gaps) -> str:
    if not gaps:
        return "No glitch found"
    kinds = Counter(k for g in gaps for k in g.kind.split("+"))
    what = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items()))
    bones = sorted({bone_of(c, g.bone) for g in gaps})
    shown = ", ".join(bones[:5]) + (", …" if len(bones) > 5 else "")
    return f"{len(gaps)} glitch{'es' if len(gaps) != 1 else ''} ({what}) on {shown}"


# --- Fill Gaps -------------------------------------------------------------------------------


@dataclass
class Plan:
    """A checked fill: everything needed to run, made before anything changes."""

    c: Clip
    mask: np.ndarray  # (F, B) bool: the frames to fill, in c.channels' bone order
    gaps: list  # interp.gaps.Gap on frames 0..F-1, channel names
    method: str
    new_action: bool
    source: str


def selected_frames(c: Clip) -> np.ndarray:
    """``(F, B)`` bool: the frames where one of the bone's curves has a selected key."""
    index = {bone: b for b, bone in enumerate(c.bones)}
    f32 = c.frames.astype(np.float32)
    mask = np.zeros_like(c.known)
    for (bone, _prop), group in c.curves.items():
        b = index.get(bone)
        if b is None:
            continue
        for fc, t, _v in group.values():
            sel = np.empty(len(t), dtype=bool)
            fc.keyframe_points.foreach_get("select_control_point", sel)
            mask[:, b] |= np.isin(f32, t[sel])
    return mask


def selected_bones(obj) -> list[str]:
    """The names of ``obj``'s selected pose bones (``PoseBone.select`` on 5.0, ``Bone.select`` before)."""
    if "select" in bpy.types.PoseBone.bl_rna.properties:
        return [pb.name for pb in obj.pose.bones if pb.select]
    return [b.name for b in obj.data.bones if b.select]


def plan(
    context, *, source: str = "MISSING", method: str = gap_fill.AUTO, frame_start: int = 1,
    frame_end: int = 1, new_action: bool = False,
) -> Plan:  # fmt: skip
    """Check a fill (raising :class:`FillError` with the user's message); changes nothing."""
    c = read(context)
    names = c.channels.names
    first, last = int(c.frames[0]), int(c.frames[-1])
    paths = bone_paths(c)
    keyed_bones = np.array([bone in paths for bone in c.bones])
    if source == "MISSING":
        mask = ~c.known
        for b in range(len(names)):  # between the bone's first and last key only
            have = np.flatnonzero(c.known[:, b])
            if not len(have):
                mask[:, b] = False
                continue
            mask[: have[0], b] = False
            mask[have[-1] + 1 :, b] = False
        mask[:, ~keyed_bones] = False
        if not mask.any():
            raise FillError(
                f"No gaps in {c.action.name}: every bone has a key on every frame between its keys "
                f"({first}-{last}); delete the bad keys first, or choose Selected Bones or Glitches"
            )
    elif source == "SELECTED":
        chosen = set(selected_bones(c.obj))
        cols = [b for b, bone in enumerate(c.bones) if bone in chosen and keyed_bones[b]]
        if not cols:
            raise FillError(
                f"No selected bone of {c.obj.name} has keys: select the bones to fill in pose mode"
            )
        lo, hi = sorted((int(frame_start), int(frame_end)))
        if lo < first or hi > last:
            raise FillError(f"The frame range {lo}-{hi} is outside {c.action.name} (frames {first}-{last})")
        mask = np.zeros_like(c.known)
        mask[lo - first : hi - first + 1, cols] = True
    elif source == "GLITCHES":
        found = find_glitches(c)
        if not found:
            raise FillError(f"No glitch found in {c.action.name} (frames {first}-{last}): nothing to fill")
        mask = gap_fill.gaps_to_mask(found, names, len(c.frames))
    elif source == "SELECTED_KEYS":
        mask = selected_frames(c)
        if not mask.any():
            raise FillError(f"No key of {c.action.name}'s pose curves is selected: select the keys to refill")
        every = [c.bones[b] for b in np.flatnonzero(mask.all(axis=0))]
        if every:
            raise FillError(
                f"Every key of {every[0]} is selected: select only the keys to refill (Find Glitches "
                "selects what it finds)"
            )
    else:
        raise FillError(
            f"Unknown gap source {source!r}; expected MISSING, SELECTED, GLITCHES or SELECTED_KEYS"
        )
    gaps = gap_fill.mask_to_gaps(mask, names)
    known = ~mask
    for b in np.flatnonzero(mask.any(axis=0)):
        if not known[:, b].any():
            g = next(g for g in gaps if g.bone == names[b])
            a, z = int(c.frames[g.first]), int(c.frames[g.last])
            raise FillError(f"{c.bones[b]} has no known frame around frames {a}-{z}: nothing to fill from")
    method_id = method.upper()
    if method_id not in gap_fill.FILL_METHODS:
        raise FillError(f"Unknown method {method!r}; expected one of {', '.join(gap_fill.FILL_METHODS)}")
    return Plan(c, mask, gaps, method_id, bool(new_action), source)


@dataclass
class Outcome:
    action: object
    summary: str
    lines: list  # one per gap filled
    seconds: float


def gap_line(p: Plan, filled) -> str:
    """``"lfemur, ltibia 200-239 (40): PATTERN+CUBIC_QUAT"``: one filled gap in scene frames."""
    names = [bone_of(p.c, n) for n in filled.bones]
    bones = ", ".join(names[:4]) + (f" +{len(names) - 4}" if len(names) > 4 else "")
    a, b = int(p.c.frames[filled.first]), int(p.c.frames[filled.last])
    return f"{bones} {a}-{b} ({filled.last - filled.first + 1}): {filled.method}"


def bone_values(p: Plan, result) -> dict:
    """``{(data_path, index): (scene frames, values)}``: the gap frames' keys of every curve to write."""
    c = p.c
    index = {bone: b for b, bone in enumerate(c.bones)}
    if c.joint is not None:  # joint space → the armature's bone space
        frames_of = asf_armature.joint_frames(c.obj, c.joint.skeleton)
        maps = frames_of.euler_maps()
        bone_q = frames_of.to_bone(result.rotations[:, [index[n] for n in frames_of.names]])
        bone_q = bone_q[:, [list(frames_of.names).index(n) for n in c.bones]]
        root_location = frames_of.root_location(result.channels.translation)
    else:
        maps = [None] * len(c.bones)
        bone_q = result.rotations
        root_location = result.channels.translation
    root = c.channels.names.index("root") if "root" in c.channels.names else None
    angles = np.radians(result.channels.euler)
    out = {}
    for t in c.tracks:
        b = index.get(t.bone)
        if b is None:
            continue
        rows = np.flatnonzero(p.mask[:, b])
        if not len(rows):
            continue
        values = {}
        if t.rotation is not None and t.mode == "QUATERNION":
            values["rotation_quaternion"] = rot.quat_align(bone_q[rows, b], t.rotation[rows])
        elif t.rotation is not None and c.joint is None:
            values["rotation_euler"] = angles[rows, b]  # the bone's own order, continuous with its keys
        elif t.rotation is not None and maps[b] is not None and maps[b].order == t.mode:
            values["rotation_euler"] = maps[b].to_bone(angles[rows, b])
        elif t.rotation is not None:
            values["rotation_euler"] = _euler_runs(bone_q[:, b], t.rotation, rows, t.mode)
        if t.location is not None and b == root:
            values["location"] = root_location[rows]
        elif t.location is not None:  # another bone's location (BVH keys one per bone): linear
            known = np.setdiff1d(np.arange(len(c.frames)), rows)
            values["location"] = np.stack(
                [np.interp(rows, known, t.location[known, i]) for i in range(3)], axis=-1
            )
        for prop, v in values.items():
            path = fcurve_io.fcurve_path(t.bone, prop)
            for i in range(v.shape[1]):
                if (path, i) in t.paths:
                    out[(path, i)] = (c.frames[rows], v[:, i])
    return out


def _euler_runs(bone_q, source_euler, rows, mode) -> np.ndarray:
    """The Euler angles ``(len(rows), 3)`` of ``bone_q`` at ``rows``, each run of rows continuous from the
    known frame before it (after it, for a run at the clip's start)."""
    out = np.empty((len(rows), 3))
    firsts, lasts = gap_fill.runs(np.isin(np.arange(len(bone_q)), rows))
    at = 0
    for a, z in zip(firsts, lasts, strict=True):
        q = bone_q[a : z + 1, None]
        if a > 0:
            e = euler_angles.continuous(q, [mode], start=source_euler[a - 1][None])[:, 0]
        else:
            e = euler_angles.continuous(q[::-1], [mode], start=source_euler[z + 1][None])[::-1, 0]
        out[at : at + len(q)] = e
        at += len(q)
    return out


def run(context, p: Plan, progress=None) -> Outcome:
    """Fill, then key the gap frames in place or on a new action; returns the outcome.
    ``progress(fraction)`` is called as the gaps are filled (each run of frames) and once keyed."""
    start = time.perf_counter()
    step = progress or (lambda _f: None)
    try:
        result = gap_fill.fill(p.c.channels, p.mask, p.method, full_3dof=True, chain=p.c.chain,
                               progress=lambda done, total: step(0.9 * done / total))  # fmt: skip
    except ValueError as exc:
        raise FillError(f"{p.c.action.name}: {exc}") from None
    writes = bone_values(p, result)
    lines = [gap_line(p, f) for f in result.filled]
    n_frames = int(p.mask.sum())
    # Everything is computed: from here on the file changes.
    source = p.c.action
    if p.new_action:
        action = source.copy()
        action.name = f"{source.name}.filled"
        action[FILLED_TAG] = source.name
        for key in (SUMMARY_TAG, GAPS_TAG, GLITCH_TAG):
            if key in action:
                del action[key]
    else:
        action = source
    curves = {(fc.data_path, fc.array_index): fc for fc in compat.fcurves(action)}
    for path, (frames, values) in writes.items():
        fcurve_io.put_keys(curves[path], frames, values)
    if p.new_action:
        compat.assign_action(p.c.obj, action)
        source.use_fake_user = True
    n = len(result.filled)
    where = "in place" if not p.new_action else f"from {source.name}"
    summary = f"{n} gap{'s' if n != 1 else ''} filled ({n_frames} bone frames, {where})"
    action[SUMMARY_TAG] = summary
    action[GAPS_TAG] = lines
    step(1.0)
    return Outcome(action, summary, lines, time.perf_counter() - start)
