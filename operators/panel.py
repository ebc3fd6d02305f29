"""The "Resample & Interpolate" panel in the 3D viewport sidebar, tab "Mocap"."""

import bpy


class VIEW3D_PT_mocap_resample(bpy.types.Panel):
    """Sidebar panel: the interpolation study on the active armature."""

    bl_label = "Resample & Interpolate"
    bl_idname = "VIEW3D_PT_mocap_resample"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Mocap"

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        if obj is None or obj.type != "ARMATURE":
            layout.label(text="Select an armature", icon="INFO")
            return
        layout.label(text=obj.name, icon="ARMATURE_DATA")


CLASSES = (VIEW3D_PT_mocap_resample,)
