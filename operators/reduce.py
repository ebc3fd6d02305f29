"""The "Reduce Keys" operator: plan the run, refuse bad cases, run it (:mod:`blender.reduce`)."""

import bpy
from bpy.props import EnumProperty, FloatProperty

from ..blender.reduce import HANDLE_ITEMS, MODE_ITEMS, TARGET_ITEMS, ReduceError, plan, run
from ..blender.resample import COMPARE_ITEMS, RANGE_ITEMS


class ReduceOptions:
    """The options of a run: the operator's properties and the panel's scene settings (one definition)."""

    mode: EnumProperty(name="Mode", items=MODE_ITEMS, default="POSES")
    target: EnumProperty(name="Target", items=TARGET_ITEMS, default="RATIO")
    ratio: FloatProperty(
        name="Ratio", description="Fraction of the frames kept as keys", default=0.048,
        soft_min=0.005, soft_max=0.5, precision=3, step=0.1,
    )  # fmt: skip
    tolerance_cm: FloatProperty(
        name="Tolerance (cm)", description="Largest MPJPE allowed on any frame (mean joint distance, cm)",
        default=0.5, soft_min=0.01, soft_max=10.0, precision=2,
    )  # fmt: skip
    handles: EnumProperty(name="Handles", items=HANDLE_ITEMS, default="ALIGNED")
    frame_range: EnumProperty(name="Frame Range", items=RANGE_ITEMS, default="ACTION")
    compare: EnumProperty(name="Compare", items=COMPARE_ITEMS, default="SIDE_BY_SIDE")

    OPTIONS = ("mode", "target", "ratio", "tolerance_cm", "handles", "frame_range", "compare")


class ANIM_OT_mocap_reduce_keys(bpy.types.Operator, ReduceOptions):
    """Keep as few Bezier keys of the action the active armature plays as hold its poses (fitted \
handles), into a new action (the source is never changed)"""

    bl_idname = "anim.mocap_reduce_keys"
    bl_label = "Reduce Keys"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None and (context.object is None or context.object.mode != "EDIT")

    def execute(self, context):
        options = {name: getattr(self, name) for name in OPTIONS}
        wm = context.window_manager
        try:
            p = plan(context, **options)
            for message in p.warnings:
                self.report({"WARNING"}, message)
            wm.progress_begin(0, 100)
            try:
                outcome = run(context, p, progress=lambda f: wm.progress_update(int(100 * f)))
            finally:
                wm.progress_end()
        except ReduceError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"{outcome.action.name}: {outcome.summary} ({outcome.seconds:.2f} s)")
        return {"FINISHED"}


OPTIONS = ReduceOptions.OPTIONS
CLASSES = (ANIM_OT_mocap_reduce_keys,)
