"""The "Resample & Interpolate" operator: plan the run, refuse bad cases, run it (:mod:`blender.resample`)."""

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty

from ..blender.resample import COMPARE_ITEMS, RANGE_ITEMS, ResampleError, method_items, plan, run


class ResampleOptions:
    """The options of a run: the operator's properties and the panel's scene settings (one definition)."""

    n_skip: IntProperty(
        name="N", description="Frames dropped between two kept keys", soft_min=0, soft_max=120, default=40
    )
    method: EnumProperty(name="Method", description="Interpolation method", items=method_items())
    keep_last_key: BoolProperty(
        name="Keep Last Key",
        description="Make the last frame a key too (off: frames after the last whole segment are "
        "copied, as mocapPlayer does)",
        default=True,
    )
    frame_range: EnumProperty(name="Frame Range", items=RANGE_ITEMS, default="ACTION")
    compare: EnumProperty(name="Compare", items=COMPARE_ITEMS, default="SIDE_BY_SIDE")

    OPTIONS = ("n_skip", "method", "keep_last_key", "frame_range", "compare")


class ANIM_OT_mocap_resample(bpy.types.Operator, ResampleOptions):
    """Keep every (N+1)-th frame of the active armature's action and refill the others with an \
interpolation method, into a new action (the source is never changed)"""

    bl_idname = "anim.mocap_resample"
    bl_label = "Resample & Interpolate"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None and (context.object is None or context.object.mode != "EDIT")

    def execute(self, context):
        try:
            p = plan(
                context, n_skip=self.n_skip, method_id=self.method, keep_last=self.keep_last_key,
                frame_range=self.frame_range, compare=self.compare,
            )  # fmt: skip
        except ResampleError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        for message in p.warnings:
            self.report({"WARNING"}, message)
        outcome = run(context, p)
        self.report({"INFO"}, f"{outcome.action.name}: {outcome.summary} ({outcome.seconds:.2f} s)")
        return {"FINISHED"}


CLASSES = (ANIM_OT_mocap_resample,)
