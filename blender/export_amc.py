"""Export the action of one of our armatures as AMC: ``save(context, filepath, *, …)``.

The action is read back into ASF joint space (:func:`action.read_channels`:
raw, continuous Euler angles in each bone's axis order and dofs, on their
smooth path through gimbal lock) and written
with the format layer's writer, with the skeleton rebuilt from the
armature's custom properties, so the file opens with the original .asf.
"""

from __future__ import annotations

import bpy
import numpy as np

from ..io_asf_amc.amc import write_amc
from ..io_asf_amc.files import atomic_write, check_output
from ..io_asf_amc.motion import DEFAULT_FRAME_RATE
from .armature import is_acclaim_armature, skeleton_from_armature
from .fcurves import action_key_times, read_channels


def save(
    context,
    filepath,
    *,
    obj=None,
    action=None,
    frame_start: float | None = None,
    frame_end: float | None = None,
    force_3dof: bool = False,
    precision: int | None = 9,
    report=print,
):
    """Write ``action`` (default: the active armature's) to ``filepath``; ``{'FINISHED'}``/``{'CANCELLED'}``.

    Frames: every key of the action within ``[frame_start, frame_end]``
    (default all), numbered from the AMC's first frame number as imported
    (else 1).  ``precision`` significant digits (``None``: shortest exact
    ``repr``); ``force_3dof`` writes every bone with rx ry rz as mocapPlayer does.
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
    times = action_key_times(action)
    if frame_start is not None:
        times = times[times >= frame_start]
    if frame_end is not None:
        times = times[times <= frame_end]
    if len(times) == 0:
        report({"ERROR"}, f"{action.name} has no keys in the frame range")
        return {"CANCELLED"}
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
    skeleton = skeleton_from_armature(obj)
    channels = read_channels(obj, action, frames=times, smooth=True)
    motion = channels.to_motion(skeleton, force_3dof=force_3dof)
    first = int(action.get("amc_first_frame_number", 1))
    step = int(action.get("amc_frame_step", 1))
    start = float(action.get("amc_frame_start", times[0]))
    motion.frame_numbers = first + np.round(times - start).astype(np.int64)  # consecutive frames
    motion.frame_rate = float(action.get("amc_frame_rate", DEFAULT_FRAME_RATE)) / max(step, 1)
    motion.header = [f"exported by mocap_interp from {obj.name} / {action.name}"]
    motion.fully_specified = True
    try:  # a complete new file or the old one intact (full disk, interrupted)
        with atomic_write(bpy.path.abspath(str(filepath))) as f:
            write_amc(f, motion, skeleton, force_3dof=force_3dof, precision=precision)
    except OSError as exc:
        report({"ERROR"}, f"Cannot write {filepath}: {exc.strerror or exc}; nothing was changed")
        return {"CANCELLED"}
    report({"INFO"}, f"Exported {action.name}: {len(times)} frames to {filepath}")
    return {"FINISHED"}
