"""The "Fill Gaps" and "Find Glitches" operators: plan, refuse bad cases, run (:mod:`blender.fill`)."""

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty

from ..blender import fill

MAX_REPORTED = 8  # gaps named in the report line


class FillOptions:
    """The options of a fill: the operator's properties and the panel's scene settings (one definition)."""

    source: EnumProperty(name="Gaps", description="Which frames to refill", items=fill.SOURCE_ITEMS)
    method: EnumProperty(name="Method", description="How to refill them", items=fill.method_items())
    frame_start: IntProperty(name="Start", description="First frame to refill (Selected Bones)", default=1)
    frame_end: IntProperty(name="End", description="Last frame to refill (Selected Bones)", default=40)
    new_action: BoolProperty(
        name="New Action",
        description='Write the result into a new action "<source>.filled" (the source untouched, kept '
        "with a fake user); off: fill the action in place (undo restores it)",
        default=False,
    )

    OPTIONS = ("source", "method", "frame_start", "frame_end", "new_action")


def _poll(context) -> bool:
    return context.scene is not None and (context.object is None or context.object.mode != "EDIT")


class ANIM_OT_mocap_fill_gaps(bpy.types.Operator, FillOptions):
    """Refill the missing or broken frames of the active armature's action per bone, from the capture \
around them (in place, or into a new action)"""

    bl_idname = "anim.mocap_fill_gaps"
    bl_label = "Fill Gaps"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _poll(context)

    def execute(self, context):
        options = {name: getattr(self, name) for name in FillOptions.OPTIONS}
        wm = context.window_manager
        try:
            p = fill.plan(context, **options)
            wm.progress_begin(0, 100)
            try:
                outcome = fill.run(context, p, progress=lambda f: wm.progress_update(int(100 * f)))
            finally:
                wm.progress_end()
        except fill.FillError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        shown = "; ".join(outcome.lines[:MAX_REPORTED])
        more = f"; … {len(outcome.lines) - MAX_REPORTED} more" if len(outcome.lines) > MAX_REPORTED else ""
        seconds = f"{outcome.seconds:.2f} s"
        self.report({"INFO"}, f"{outcome.action.name}: {outcome.summary}: {shown}{more} ({seconds})")
        return {"FINISHED"}


class ANIM_OT_mocap_find_glitches(bpy.types.Operator):
    """Find the suspicious frames of the active armature's action (pops, flipped and frozen bones, \
dropouts to the rest pose) and select their keys per bone for review"""

    bl_idname = "anim.mocap_find_glitches"
    bl_label = "Find Glitches"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _poll(context)

    def execute(self, context):
        try:
            c = fill.read(context, what="search")
        except fill.FillError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        found = fill.find_glitches(c)
        n_keys = fill.select_keys(c, found)
        summary = fill.glitch_summary(c, found)
        c.action[fill.GLITCH_TAG] = summary
        if found:
            how = "review them, then Fill Gaps with Gaps: Selected Keys or Glitches"
            self.report({"INFO"}, f"{c.action.name}: {summary}; {n_keys} keys selected ({how})")
        else:
            self.report({"INFO"}, f"{c.action.name}: no glitch found; keys deselected")
        return {"FINISHED"}


CLASSES = (ANIM_OT_mocap_fill_gaps, ANIM_OT_mocap_find_glitches)
