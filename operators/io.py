"""File > Import / Export of Acclaim ASF/AMC, and drag-and-drop onto the 3D viewport.

Thin operators in the style of Blender's BVH add-on: properties and the
file-browser side panels here, the work in ``blender``
(``import_asf_amc.load``, ``export_amc.save``).
"""

import bpy
from bpy.props import (
    BoolProperty,
    CollectionProperty,
    EnumProperty,
    FloatProperty,
    IntProperty,
    StringProperty,
)
from bpy_extras.io_utils import (
    ExportHelper,
    ImportHelper,
    axis_conversion,
    orientation_helper,
    poll_file_object_drop,
)


class _ImportOptions:
    """The options shared by the .asf and .amc importers."""

    files: CollectionProperty(type=bpy.types.OperatorFileListElement, options={"HIDDEN", "SKIP_SAVE"})
    directory: StringProperty(subtype="DIR_PATH", options={"HIDDEN", "SKIP_SAVE"})

    use_metric: BoolProperty(
        name="Metres",
        description="Convert ASF units to metres (0.0254 / ':units length' per unit); off: 1 unit = 1 m",
        default=True,
    )
    global_scale: FloatProperty(
        name="Scale",
        description="Scale on top of the unit conversion",
        min=1e-4,
        max=1e6,
        soft_min=1e-3,
        soft_max=100.0,
        default=1.0,
    )
    rotate_mode: EnumProperty(
        name="Rotation",
        description="Rotation mode of the pose bones",
        items=(
            ("QUATERNION", "Quaternion", "Quaternions, sign-continuous frame to frame"),
            ("NATIVE", "Euler (ASF Axis Order)", "Euler angles in each bone's ASF axis order, continuous"),
        ),
        default="QUATERNION",
    )
    frame_start: IntProperty(name="Start Frame", description="Frame of the first AMC sample", default=1)
    frame_step: IntProperty(
        name="Frame Step",
        description="Key every n-th AMC frame on consecutive frames (4: 120 fps capture at 30 fps)",
        min=1,
        max=120,
        default=1,
    )
    frame_rate: FloatProperty(
        name="Capture Rate",
        description="Frame rate of the AMC files (they do not say; CMU captures at 120 fps)",
        min=1.0,
        max=10000.0,
        default=120.0,
    )
    update_scene_fps: BoolProperty(
        name="Update Scene FPS",
        description="Play at the capture's speed: scene frame rate = capture rate / frame step "
        "(off: the scene's rate is left alone)",
        default=True,
    )
    update_scene_duration: BoolProperty(
        name="Update Scene Range",
        description="Set the scene's start and end frames to the imported motion's "
        "(off: the scene's range is left alone)",
        default=True,
    )
    use_limits: BoolProperty(
        name="Joint Limits",
        description="Add the ASF joint limits as Limit Rotation constraints",
        default=False,
    )

    def invoke(self, context, event):
        return self.invoke_popup(context)  # drag-and-drop: options popup; else the file browser

    def execute(self, context):
        from ..blender import import_asf_amc

        keywords = self.as_keywords(ignore=("axis_forward", "axis_up", "filter_glob", "filepath", "files"))
        keywords["axis_matrix"] = [list(r) for r in axis_conversion(self.axis_forward, self.axis_up)]
        return import_asf_amc.load(
            context, self.filepath, files=[f.name for f in self.files], report=self.report, **keywords
        )

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        header, body = layout.panel(f"{self.bl_idname}_transform", default_closed=False)
        header.label(text="Transform")
        if body:
            body.prop(self, "use_metric")
            body.prop(self, "global_scale")
            body.prop(self, "axis_forward")
            body.prop(self, "axis_up")
        header, body = layout.panel(f"{self.bl_idname}_armature", default_closed=False)
        header.label(text="Armature")
        if body:
            body.prop(self, "rotate_mode")
            body.prop(self, "use_limits")
        header, body = layout.panel(f"{self.bl_idname}_animation", default_closed=False)
        header.label(text="Animation")
        if body:
            body.prop(self, "frame_start")
            body.prop(self, "frame_step")
            body.prop(self, "frame_rate")
            body.prop(self, "update_scene_fps")
            body.prop(self, "update_scene_duration")


@orientation_helper(axis_forward="-Z", axis_up="Y")
class IMPORT_ANIM_OT_asf(bpy.types.Operator, _ImportOptions, ImportHelper):
    """Load an Acclaim ASF skeleton as an armature (with any .amc selected with it as actions)"""

    bl_idname = "import_anim.asf"
    bl_label = "Import ASF/AMC"
    bl_options = {"REGISTER", "UNDO"}

    filename_ext = ".asf"
    filter_glob: StringProperty(default="*.asf;*.amc", options={"HIDDEN"})


@orientation_helper(axis_forward="-Z", axis_up="Y")
class IMPORT_ANIM_OT_amc(bpy.types.Operator, _ImportOptions, ImportHelper):
    """Load Acclaim AMC motions (several files, or a folder's) as actions, one each: onto the active \
armature, or the .asf beside them"""

    bl_idname = "import_anim.amc"
    bl_label = "Import AMC"
    bl_options = {"REGISTER", "UNDO"}

    filename_ext = ".amc"
    filter_glob: StringProperty(default="*.amc;*.asf", options={"HIDDEN"})


class EXPORT_ANIM_OT_amc(bpy.types.Operator, ExportHelper):
    """Save the active armature's action as an Acclaim AMC motion (ASF joint space): every frame of the \
range, as Blender evaluates the action"""

    bl_idname = "export_anim.amc"
    bl_label = "Export AMC"
    bl_options = {"REGISTER"}

    filename_ext = ".amc"
    filter_glob: StringProperty(default="*.amc", options={"HIDDEN"})

    frame_range: EnumProperty(
        name="Frame Range",
        description="The frames written, each as Blender evaluates the action there",
        items=(
            ("ACTION", "Action", "The action's frame range (its manual range when set, else its keys)"),
            ("SCENE", "Scene", "The scene's start and end frames"),
        ),
        default="ACTION",
    )
    joint_dofs: EnumProperty(
        name="Joint DOFs",
        description="Which rotation channels each bone gets",
        items=(
            (
                "AUTO",
                "Automatic",
                "The ASF dofs, or all three when the action turns a bone about an axis its "
                "dofs lack (a Reduce Keys result): the file plays as Blender shows the action",
            ),
            ("ASF", "ASF DOFs", "Each bone's ASF dofs only (turns about other axes are dropped)"),
            (
                "ALL",
                "All Joints 3-DOF",
                "rx ry rz for every bone (:FORCE-ALL-JOINTS-BE-3DOF, as mocapPlayer can)",
            ),
        ),
        default="AUTO",
    )
    precision: IntProperty(
        name="Digits",
        description="Significant digits of the values (0: shortest text that reads back exactly)",
        min=0,
        max=17,
        default=9,
    )

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "ARMATURE" and "asf_scale" in obj.data

    def execute(self, context):
        from ..blender import export_amc

        return export_amc.save(
            context,
            self.filepath,
            use_scene_range=self.frame_range == "SCENE",
            force_3dof={"AUTO": None, "ASF": False, "ALL": True}[self.joint_dofs],
            precision=self.precision or None,
            report=self.report,
        )

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(self, "frame_range")
        layout.prop(self, "joint_dofs")
        layout.prop(self, "precision")


class IO_FH_acclaim(bpy.types.FileHandler):
    """Drop .asf/.amc files on the 3D viewport (or the Outliner) to import them."""

    bl_idname = "IO_FH_acclaim_asf_amc"
    bl_label = "Acclaim ASF/AMC"
    bl_import_operator = "import_anim.asf"
    bl_file_extensions = ".asf;.amc"

    @classmethod
    def poll_drop(cls, context):
        return poll_file_object_drop(context)


def menu_import(self, context):
    self.layout.operator(IMPORT_ANIM_OT_asf.bl_idname, text="Acclaim Skeleton (.asf)")
    self.layout.operator(IMPORT_ANIM_OT_amc.bl_idname, text="Acclaim Motion (.amc)")


def menu_export(self, context):
    self.layout.operator(EXPORT_ANIM_OT_amc.bl_idname, text="Acclaim Motion (.amc)")


CLASSES = (IMPORT_ANIM_OT_asf, IMPORT_ANIM_OT_amc, EXPORT_ANIM_OT_amc, IO_FH_acclaim)


def register_menus():
    bpy.types.TOPBAR_MT_file_import.append(menu_import)
    bpy.types.TOPBAR_MT_file_export.append(menu_export)


def unregister_menus():
    bpy.types.TOPBAR_MT_file_import.remove(menu_import)
    bpy.types.TOPBAR_MT_file_export.remove(menu_export)
