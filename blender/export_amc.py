"""Export the action of one of our armatures as AMC: ``save(context, filepath, *, …)``.

Every frame of the range is written, as Blender evaluates the action's own
F-curves there (key values on keys; a curve without a key on every frame
baked by Blender, F-curve modifiers included; NLA strips, drivers and
constraints are not part of the motion): a dense capture, a Reduce Keys
result, a hand-keyed or a one-key action all give a whole motion with
sequential frame numbers.  The frames are read back into ASF joint space
(:func:`fcurves.asf_tracks`, :func:`fcurves.joint_clip`: raw, continuous Euler
angles in each bone's axis order and dofs, on their smooth path through
gimbal lock) and written with the format layer's writer, with the skeleton
rebuilt from the armature's custom properties, so the file opens with the
original .asf.
"""

from __future__ import annotations

import bpy
import numpy as np

from ..interp import rotations
from ..interp.channels import euler_to_quats
from ..io_asf_amc.amc import write_amc
from ..io_asf_amc.files import atomic_write, check_output
from ..io_asf_amc.motion import DEFAULT_FRAME_RATE
from .armature import SkeletonError, is_acclaim_armature, skeleton_from_armature
from .fcurves import NonFiniteKeyError, asf_tracks, check_finite, frame_range, joint_clip, pose_curves
from .resample import SOURCE_TAG

OFF_DOF_DEG = 1e-3  # a turn about an axis a bone's dofs lack beyond this (≈ 5 µm at 30 cm) needs 3 dofs


def save(
    context,
    filepath,
    *,
    obj=None,
    action=None,
    frame_start: float | None = None,
    frame_end: float | None = None,
    use_scene_range: bool = False,
    force_3dof: bool | None = None,
    precision: int | None = 9,
    report=print,
):
    """Write ``action`` (default: the active armature's) to ``filepath``; ``{'FINISHED'}``/``{'CANCELLED'}``.

    Frames: every integer frame of ``[frame_start, frame_end]`` (default: the
    action's frame range, or the scene's with ``use_scene_range``), numbered
    from the AMC's first frame number as imported (else 1).  ``precision``
    significant digits (``None``: shortest exact ``repr``).  ``force_3dof``
    writes every bone with rx ry rz as mocapPlayer does
    (``:FORCE-ALL-JOINTS-BE-3DOF``); ``None``: only when the action turns a
    2-dof bone about the axis it lacks (a Reduce Keys result, a hand-keyed
    pose), so that the file plays as Blender shows the action.
    """
    obj = context.active_object if obj is None else obj
    if not filepath or str(filepath).endswith(("/", "\\")):
        report({"ERROR"}, f"No file name to export to (got {str(filepath)!r})")
        return {"CANCELLED"}
    if not is_acclaim_armature(obj):
        report({"ERROR"}, "Select an armature imported from an ASF skeleton")
        return {"CANCELLED"}
    if action is None:
        action = obj.animation_data.action if obj.animation_data else None
    if action is None:
        report({"ERROR"}, f"{obj.name} has no action to export")
        return {"CANCELLED"}
    try:
        check_finite(action, pose_curves(action))
        first, last = frame_range(action)
    except ValueError as exc:
        report({"ERROR"}, f"Cannot export: {exc}")
        return {"CANCELLED"}
    if use_scene_range:
        first, last = context.scene.frame_start, context.scene.frame_end
    first = first if frame_start is None else int(round(frame_start))
    last = last if frame_end is None else int(round(frame_end))
    if last < first:
        report({"ERROR"}, f"Cannot export {action.name}: the frame range {first}-{last} is empty")
        return {"CANCELLED"}
    times = np.arange(first, last + 1, dtype=np.float64)
    inputs = [
        obj.data.get("asf_file"),
        *(a.get("amc_file") for a in bpy.data.actions),
        bpy.data.filepath,
    ]
    try:  # never over an input: the armature's skeleton, any motion imported into this file, the .blend
        check_output(bpy.path.abspath(str(filepath)), [bpy.path.abspath(p) for p in inputs if p])
    except OSError as exc:
        report({"ERROR"}, f"Cannot export: {exc}")
        return {"CANCELLED"}
    try:
        skeleton = skeleton_from_armature(obj)
        tracks = asf_tracks(obj, action, times, skeleton, evaluated=True)
        clip = joint_clip(obj, tracks, n_frames=len(times), skeleton=skeleton, smooth=True)
        off, bones = _off_dofs(clip)
        if force_3dof is None:
            force_3dof = off > OFF_DOF_DEG
            if force_3dof:
                report({"INFO"}, f"{action.name} turns {bones} about axes their ASF dofs lack "
                       f"(up to {off:.2g}°): written with all joints 3-DOF, as Blender plays it")  # fmt: skip
        elif not force_3dof and off > OFF_DOF_DEG:
            report({"WARNING"}, f"{action.name} turns {bones} about axes their ASF dofs lack "
                   f"(up to {off:.2g}°): dropped (All Joints 3-DOF keeps them)")  # fmt: skip
        if force_3dof and off > 0.0:
            clip = joint_clip(
                obj, tracks, n_frames=len(times), skeleton=skeleton, smooth=True, full_3dof=True
            )
        channels = clip.channels
        _check_values(action, channels, times)
    except (SkeletonError, NonFiniteKeyError) as exc:
        report({"ERROR"}, f"Cannot export: {exc}")
        return {"CANCELLED"}
    motion = channels.to_motion(skeleton, force_3dof=force_3dof)
    timing = _timing_of(action)
    number = int(timing.get("amc_first_frame_number", 1))
    step = int(timing.get("amc_frame_step", 1))
    start = float(timing.get("amc_frame_start", times[0]))
    numbers = number + np.round(times - start).astype(np.int64)  # consecutive frames
    motion.frame_numbers = numbers - min(int(numbers[0]) - 1, 0)  # from 1 at the lowest
    motion.frame_rate = float(timing.get("amc_frame_rate", DEFAULT_FRAME_RATE)) / max(step, 1)
    motion.header = [f"exported by mocap_interp from {obj.name} / {action.name}"]
    motion.fully_specified = True
    try:  # a complete new file or the old one intact (full disk, interrupted)
        with atomic_write(bpy.path.abspath(str(filepath))) as f:
            write_amc(f, motion, skeleton, force_3dof=force_3dof, precision=precision)
    except OSError as exc:
        report({"ERROR"}, f"Cannot write {filepath}: {exc.strerror or exc}; nothing was changed")
        return {"CANCELLED"}
    report({"INFO"}, f"Exported {action.name}: {len(times)} frames ({first}-{last}) to {filepath}")
    return {"FINISHED"}


def _timing_of(action):
    """The imported motion whose AMC timing (frame numbers, rate, step) ``action`` keeps: itself, or the
    source of a Resample / Reduce result (followed back to the import)."""
    seen = set()
    while "amc_frame_rate" not in action and action.get(SOURCE_TAG) and action.name not in seen:
        seen.add(action.name)
        source = bpy.data.actions.get(action[SOURCE_TAG])
        if source is None:
            break
        action = source
    return action


def _off_dofs(clip) -> tuple[float, str]:
    """How far (degrees, worst frame) the read rotations turn the bones about axes their dofs lack, and
    the bones that do beyond :data:`OFF_DOF_DEG` (named, for the message)."""
    ch = clip.channels
    partial = np.flatnonzero(ch.dof_mask.sum(axis=1) == 2)
    if not len(partial) or not ch.n_frames:
        return 0.0, ""
    kept = euler_to_quats(ch.euler[:, partial], [ch.orders[b] for b in partial])
    off = np.degrees(rotations.quat_angle(kept, clip.truth[:, partial])).max(axis=0)
    names = [ch.names[b] for b in partial[off > OFF_DOF_DEG]]
    shown = ", ".join(names[:4]) + (f" and {len(names) - 4} more" if len(names) > 4 else "")
    return float(np.nan_to_num(off, nan=0.0).max()), shown


def _check_values(action, channels, times) -> None:
    """Refuse values Blender evaluates to NaN or infinity (e.g. from a handle or a modifier)."""
    for what, values in (("rotation", channels.euler), ("root translation", channels.translation)):
        bad = ~np.isfinite(values.reshape(len(times), -1)).all(axis=1)
        if bad.any():
            frame = times[np.flatnonzero(bad)[0]]
            raise NonFiniteKeyError(f"{action.name} evaluates to a non-finite {what} at frame {frame:g}")
