"""The "Resample & Interpolate" panel in the 3D viewport sidebar, tab "Mocap".

The panel's settings live on the scene (``scene.mocap_resample``, saved with
the file, shared by every armature); the button passes them to
``anim.mocap_resample`` as operator properties, so the Adjust Last Operation
panel (F9) can still tweak a run.  Below: the last run's summary and metrics
(from the active object's action, or the results of its source), and the
other operations of the extension that are registered.
"""

import bpy
from bpy.props import IntProperty, PointerProperty, StringProperty

from ..blender import fill, import_asf_amc, reduce, resample
from . import fill as fill_op
from . import reduce as reduce_op
from .resample import ANIM_OT_mocap_resample, ResampleOptions

MAX_LISTED = 6  # results of one source listed in the panel


class MocapResampleSettings(bpy.types.PropertyGroup, ResampleOptions):
    """The panel's values for the next Resample & Interpolate run."""


OPTIONS = ResampleOptions.OPTIONS


def _registered(idname: str) -> bool:
    """Whether operator ``idname`` (``"anim.mocap_render_comparison"``) is registered."""
    module, name = idname.split(".")
    return hasattr(bpy.types, f"{module.upper()}_OT_{name}")


def _results_of(action) -> list:
    """The result actions of ``action`` (itself a result: its source's), newest name last."""
    source = action.get(resample.SOURCE_TAG, action.name)
    return sorted((a for a in bpy.data.actions if a.get(resample.SOURCE_TAG) == source), key=lambda a: a.name)


def draw_metrics(layout, action) -> None:
    """The stored run of one result action: its summary line and its error figures."""
    col = layout.column(align=True)
    col.label(text=action.get("mocap_summary", action.name), icon="GRAPH")
    geo = action.get("mocap_geodesic_mean_deg")
    if geo is not None:
        worst = action.get("mocap_geodesic_max_deg", 0.0)
        col.label(text=f"Geodesic error: {geo:.2f}° mean, {worst:.1f}° max")
    mpjpe = action.get("mocap_mpjpe_cm")
    if mpjpe is not None:
        col.label(text=f"MPJPE: {mpjpe:.2f} cm")


class _MocapSidebar:
    """Where the panels sit: the 3D viewport's sidebar (N), tab "Mocap"."""

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Mocap"


def _split(layout):
    """Labels beside the properties, no animate buttons (the panels' layout)."""
    layout.use_property_split = True
    layout.use_property_decorate = False
    return layout


def active_action(context):
    """The active object and its action (None when it has none)."""
    obj = context.active_object
    return obj, (obj.animation_data.action if obj is not None and obj.animation_data else None)


def _motion_label(action) -> str:
    """A motion's line in the list: its name, and its frames and rate (imported) or its summary."""
    if resample.SOURCE_TAG in action:
        return f"{action.name}"
    first, last = import_asf_amc.motion_range(action)
    fps = import_asf_amc.motion_fps(action)
    rate = f", {fps:g} fps" if fps else ""
    return f"{action.name}  ({first}-{last}{rate})"


class MOCAP_UL_motions(bpy.types.UIList):
    """The motions of the active armature (imported ones, each with its results): click one to play it."""

    bl_idname = "MOCAP_UL_motions"

    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index=0):
        result = resample.SOURCE_TAG in item
        row = layout.row(align=True)
        row.label(text=("    " if result else "") + _motion_label(item), icon="GRAPH" if result else "ACTION")
        row.prop(item, "use_fake_user", text="", emboss=False)

    def filter_items(self, context, data, propname):
        actions = getattr(data, propname)
        shown = import_asf_amc.motions(context.active_object)
        order = {a.name: i for i, a in enumerate(shown)}
        flags = [self.bitflag_filter_item if a.name in order else 0 for a in actions]
        neworder = sorted(range(len(actions)), key=lambda i: order.get(actions[i].name, len(order) + i))
        ranks = [0] * len(actions)
        for rank, i in enumerate(neworder):
            ranks[i] = rank
        return flags, ranks


def _get_motion_index(obj) -> int:
    adt = obj.animation_data
    action = adt.action if adt is not None else None
    return bpy.data.actions.find(action.name) if action is not None else -1


def _set_motion_index(obj, value: int) -> None:
    if 0 <= value < len(bpy.data.actions):
        action = bpy.data.actions[value]
        if action in import_asf_amc.motions(obj):
            import_asf_amc.play_motion(obj, action, bpy.context.scene)


class ANIM_OT_mocap_play_motion(bpy.types.Operator):
    """Make one of the active armature's motions (or their results) the action it plays"""

    bl_idname = "anim.mocap_play_motion"
    bl_label = "Play Motion"
    bl_options = {"REGISTER", "UNDO"}

    action: StringProperty(name="Action", description="Name of the action to play")

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "ARMATURE"

    def execute(self, context):
        obj = context.active_object
        action = bpy.data.actions.get(self.action)
        if action is None:
            self.report({"ERROR"}, f"No action named {self.action!r}")
            return {"CANCELLED"}
        if action not in import_asf_amc.motions(obj):
            self.report({"ERROR"}, f"{action.name} is not a motion of {obj.name}")
            return {"CANCELLED"}
        import_asf_amc.play_motion(obj, action, context.scene)
        self.report({"INFO"}, f"{obj.name} plays {action.name}")
        return {"FINISHED"}


class VIEW3D_PT_mocap_motions(_MocapSidebar, bpy.types.Panel):
    """Sidebar panel: the motions of the active armature, one click to switch."""

    bl_label = "Motions"
    bl_idname = "VIEW3D_PT_mocap_motions"

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        if obj is None or obj.type != "ARMATURE":
            layout.label(text="Select an armature", icon="INFO")
            return
        layout.template_list(
            MOCAP_UL_motions.bl_idname, "", bpy.data, "actions", obj, "mocap_motion_index", rows=4
        )
        col = layout.column(align=True)
        if _registered("import_anim.amc"):
            col.operator("import_anim.amc", text="Import AMC…", icon="IMPORT")


class VIEW3D_PT_mocap_resample(_MocapSidebar, bpy.types.Panel):
    """Sidebar panel: the interpolation study on the active armature."""

    bl_label = "Resample & Interpolate"
    bl_idname = "VIEW3D_PT_mocap_resample"

    def draw(self, context):
        layout = _split(self.layout)
        settings = context.scene.mocap_resample
        obj, action = active_action(context)

        if obj is None or obj.type != "ARMATURE":
            layout.label(text="Select an armature", icon="INFO")
        else:
            layout.label(text=f"{obj.name}: {action.name if action else 'no action'}", icon="ARMATURE_DATA")
            source = bpy.data.actions.get(action.get(resample.SOURCE_TAG, "")) if action else None
            if source is not None:  # a result resamples its source
                layout.label(text=f"Resamples {source.name}", icon="ACTION")
        col = layout.column()
        for name in OPTIONS:
            col.prop(settings, name)
        row = layout.row()
        row.scale_y = 1.4
        row.enabled = action is not None
        op = row.operator(ANIM_OT_mocap_resample.bl_idname, icon="IPO_BEZIER")
        for name in OPTIONS:
            setattr(op, name, getattr(settings, name))

        if action is not None:
            box = layout.box()
            if resample.SOURCE_TAG in action:
                draw_metrics(box, action)
                box.label(text=f"Source: {action[resample.SOURCE_TAG]}", icon="ACTION")
            else:
                results = _results_of(action)
                if not results:
                    box.label(text="No run yet on this action", icon="INFO")
                for result in results[-MAX_LISTED:]:
                    box.label(text=result.get("mocap_summary", result.name), icon="GRAPH")

        layout.separator()
        col = layout.column(align=True)
        if _registered("import_anim.asf"):
            col.operator("import_anim.asf", text="Import ASF/AMC…", icon="IMPORT")
        if _registered("anim.mocap_render_comparison"):
            col.operator("anim.mocap_render_comparison", text="Render Comparison…", icon="RENDER_ANIMATION")
        if _registered("export_anim.amc"):
            col.operator("export_anim.amc", text="Export AMC…", icon="EXPORT")


class MocapReduceSettings(bpy.types.PropertyGroup, reduce_op.ReduceOptions):
    """The panel's values for the next Reduce Keys run."""


class VIEW3D_PT_mocap_reduce(_MocapSidebar, bpy.types.Panel):
    """Sidebar panel (tab "Mocap", after Resample & Interpolate): Reduce Keys on the active armature."""

    bl_label = "Reduce Keys"
    bl_idname = "VIEW3D_PT_mocap_reduce"

    def draw(self, context):
        layout = _split(self.layout)
        settings = context.scene.mocap_reduce
        obj, action = active_action(context)
        if obj is None or obj.type != "ARMATURE":
            layout.label(text="Select an armature", icon="INFO")
        else:  # what a run reduces: the action the armature plays
            layout.label(text=f"Reduces {action.name if action else 'nothing (no action)'}", icon="ACTION")
        col = layout.column()
        for name in reduce_op.OPTIONS:
            if name == ("tolerance_cm" if settings.target == "RATIO" else "ratio"):
                continue
            col.prop(settings, name)
        row = layout.row()
        row.scale_y = 1.4
        row.enabled = action is not None
        op = row.operator(reduce_op.ANIM_OT_mocap_reduce_keys.bl_idname, icon="IPO_EASE_IN_OUT")
        for name in reduce_op.OPTIONS:
            setattr(op, name, getattr(settings, name))
        if action is None:
            return
        box = layout.box()
        if str(action.get("mocap_method", "")).startswith(reduce.METHOD_PREFIX):
            box.label(text=action.get("mocap_summary", action.name), icon="GRAPH")
            box.label(text=f"Source: {action[resample.SOURCE_TAG]}", icon="ACTION")
            return
        results = [
            a for a in _results_of(action) if str(a.get("mocap_method", "")).startswith(reduce.METHOD_PREFIX)
        ]
        if not results:
            box.label(text="No reduction yet on this action", icon="INFO")
        for result in results[-MAX_LISTED:]:
            box.label(text=result.get("mocap_summary", result.name), icon="GRAPH")


class MocapFillSettings(bpy.types.PropertyGroup, fill_op.FillOptions):
    """The panel's values for the next Fill Gaps run."""


class VIEW3D_PT_mocap_fill(_MocapSidebar, bpy.types.Panel):
    """Sidebar panel (tab "Mocap"): Find Glitches and Fill Gaps on the active armature's action."""

    bl_label = "Fill Gaps"
    bl_idname = "VIEW3D_PT_mocap_fill"

    def draw(self, context):
        layout = _split(self.layout)
        settings = context.scene.mocap_fill
        _obj, action = active_action(context)
        layout.operator(fill_op.ANIM_OT_mocap_find_glitches.bl_idname, icon="VIEWZOOM")
        col = layout.column()
        for name in fill_op.FillOptions.OPTIONS:
            if name in ("frame_start", "frame_end") and settings.source != "SELECTED":
                continue
            col.prop(settings, name)
        row = layout.row()
        row.scale_y = 1.4
        row.enabled = action is not None
        op = row.operator(fill_op.ANIM_OT_mocap_fill_gaps.bl_idname, icon="MOD_SMOOTH")
        for name in fill_op.FillOptions.OPTIONS:
            setattr(op, name, getattr(settings, name))
        if action is None:
            return
        lines = [action.get(key) for key in (fill.GLITCH_TAG, fill.SUMMARY_TAG)]
        if not any(lines):
            return
        box = layout.box()
        col = box.column(align=True)
        if lines[0]:
            col.label(text=lines[0], icon="VIEWZOOM")
        if lines[1]:
            col.label(text=lines[1], icon="CHECKMARK")
            gaps = list(action.get(fill.GAPS_TAG, ()))
            for line in gaps[:MAX_LISTED]:
                col.label(text=str(line))
            if len(gaps) > MAX_LISTED:
                col.label(text=f"… {len(gaps) - MAX_LISTED} more")


CLASSES = (
    MocapResampleSettings, MocapReduceSettings, MocapFillSettings,
    MOCAP_UL_motions, ANIM_OT_mocap_play_motion,
    VIEW3D_PT_mocap_motions, VIEW3D_PT_mocap_resample, VIEW3D_PT_mocap_reduce, VIEW3D_PT_mocap_fill,
)  # fmt: skip


def register_properties():
    """(Called after the classes are registered) the scene's settings pointers, the motion list's index."""
    bpy.types.Scene.mocap_resample = PointerProperty(type=MocapResampleSettings)
    bpy.types.Scene.mocap_reduce = PointerProperty(type=MocapReduceSettings)
    bpy.types.Scene.mocap_fill = PointerProperty(type=MocapFillSettings)
    bpy.types.Object.mocap_motion_index = IntProperty(
        name="Motion", description="The motion the armature plays (click one to switch)",
        get=_get_motion_index, set=_set_motion_index,
    )  # fmt: skip


def unregister_properties():
    del bpy.types.Object.mocap_motion_index
    del bpy.types.Scene.mocap_fill
    del bpy.types.Scene.mocap_reduce
    del bpy.types.Scene.mocap_resample
