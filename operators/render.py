"""The "Render Comparison Video" operator: the scene's comparison set-up to MP4 (and PNG frames).

The work (checks before anything renders, the temporary-then-rename output,
progress, the scene's settings restored) is :func:`blender.render.render`.
"""

from pathlib import Path

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty

from ..blender import comparison as cmp
from ..blender import figures as fig
from ..blender.render import DEFAULT_RESOLUTION, RenderError, check, default_every, render


def _scene_figures(context):
    """The tagged comparison figures of the scene, else the selected armatures (active = input)."""
    figures, layout = cmp.figures_from_scene(context.scene)
    if figures:
        return figures, layout
    arms = [o for o in context.selected_objects if o.type == "ARMATURE"]
    active = context.active_object
    if active in arms:
        arms.remove(active)
        arms.insert(0, active)
    figures = [fig.Figure(a, "Input" if i == 0 else a.name) for i, a in enumerate(arms)]
    layout = "SIDE" if 1 < len(figures) <= cmp.MAX_SIDE else "SUPERIMPOSED"
    return (cmp.arrange(figures, layout) if figures else []), layout


class ANIM_OT_mocap_render_comparison(bpy.types.Operator):
    """Render the comparison set-up (capture and interpolated copies) to an MP4 video"""

    bl_idname = "anim.mocap_render_comparison"
    bl_label = "Render Comparison Video"
    bl_options = {"REGISTER"}

    filepath: StringProperty(name="File", subtype="FILE_PATH", default="//comparison.mp4")
    filter_glob: StringProperty(default="*.mp4", options={"HIDDEN"})
    every: IntProperty(name="Every k-th Frame", min=0, default=0, description="0: scene rate / 30 fps")
    resolution_x: IntProperty(name="Width", min=16, default=DEFAULT_RESOLUTION[0])
    resolution_y: IntProperty(name="Height", min=16, default=DEFAULT_RESOLUTION[1])
    engine: EnumProperty(
        name="Engine",
        items=[
            ("WORKBENCH", "Workbench", "Fast, CPU-only machines"),
            ("EEVEE", "EEVEE", "Needs a GPU (slow shader compilation otherwise)"),
            ("CYCLES", "Cycles", "Path traced on the CPU: slow"),
        ],
        default="WORKBENCH",
    )
    ground: BoolProperty(name="Ground", default=True, description="Ground plane with a grid")
    shadows: BoolProperty(name="Shadows", default=True)
    png: BoolProperty(name="Also PNG Frames", default=False, description="Into a folder beside the video")

    @classmethod
    def poll(cls, context):
        return context.scene is not None

    def invoke(self, context, event):
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        scene = context.scene
        figures, layout = _scene_figures(context)
        if not figures:
            self.report(
                {"ERROR"},
                "No comparison set-up: run Resample & Interpolate with Compare, or select armatures",
            )
            return {"CANCELLED"}
        video = Path(bpy.path.abspath(self.filepath))
        every = self.every or default_every(scene)
        try:
            check(scene, video=video, every=every, resolution=(self.resolution_x, self.resolution_y),
                  engine=self.engine, methods=[f.method for f in figures], require_camera=False)  # fmt: skip
            cmp.build_scene(scene, figures, layout, every=every, ground=self.ground, shadows=self.shadows)
            result = render(
                scene, video=video, png_dir=video.with_suffix("") if self.png else None, every=every,
                resolution=(self.resolution_x, self.resolution_y), engine=self.engine,
            )  # fmt: skip
        except (RenderError, ValueError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report(
            {"INFO"}, f"Rendered {len(result.frames)} frames to {video.name} in {result.seconds:.1f} s"
        )
        return {"FINISHED"}


CLASSES = (ANIM_OT_mocap_render_comparison,)
