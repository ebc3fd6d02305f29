"""The "Render Comparison Video" operator: the scene's comparison set-up to MP4 (and PNG frames).

The work (checks before anything renders, one pass to temporary files then
the replace, the scene's settings restored) is :class:`blender.render.RenderJob`.
With a window the operator steps it from a timer: the status bar shows the
progress and Esc cancels (the old files stay); in background mode it renders
at once.
"""

from pathlib import Path

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty

from ..blender import comparison as cmp
from ..blender import figures as fig
from ..blender import render as render_mod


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
    resolution_x: IntProperty(name="Width", min=16, default=render_mod.DEFAULT_RESOLUTION[0])
    resolution_y: IntProperty(name="Height", min=16, default=render_mod.DEFAULT_RESOLUTION[1])
    engine: EnumProperty(
        name="Engine",
        items=[
            ("WORKBENCH", "Workbench", "Fast, CPU-only machines"),
            ("EEVEE", "EEVEE", "Needs a GPU (slow shader compilation otherwise)"),
            ("CYCLES", "Cycles", "Path traced on the CPU: slow"),
        ],
        default="WORKBENCH",
    )
    ground: BoolProperty(name="Ground", default=True, description="A ground under the figures")
    shadows: BoolProperty(name="Shadows", default=True)
    png: BoolProperty(name="Also PNG Frames", default=False, description="Into a folder beside the video")
    overwrite: BoolProperty(
        name="Overwrite",
        default=True,
        description="Replace PNG frames already in the folder (as Blender's Output)",
    )
    keep_setup: BoolProperty(
        name="Keep Set-up", default=True,
        description="Keep the figures, camera and labels (collection \"Mocap Comparison\") after the render",
    )  # fmt: skip

    _job = None
    _timer = None

    @classmethod
    def poll(cls, context):
        return context.scene is not None

    def invoke(self, context, event):
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def job(self, context):
        """The checked job for the scene's set-up (built here), or None with the error reported."""
        scene = context.scene
        figures, layout = _scene_figures(context)
        if not figures:
            self.report(
                {"ERROR"},
                "No comparison set-up: run Resample & Interpolate with Compare, or select armatures",
            )
            return None
        video = Path(bpy.path.abspath(self.filepath))
        size = (self.resolution_x, self.resolution_y)
        options = render_mod.RenderOptions(
            video=video, png_dir=video.with_suffix("") if self.png else None,
            every=self.every or render_mod.default_every(scene), resolution=size, engine=self.engine,
            shadows=self.shadows, overwrite=self.overwrite, keep_setup=self.keep_setup, progress=False,
        )  # fmt: skip
        try:
            render_mod.check(scene, options, methods=[f.method for f in figures], require_camera=False)
            cmp.build_scene(scene, figures, layout, every=options.every, ground=self.ground, resolution=size)
            return render_mod.RenderJob(scene, options)
        except (render_mod.RenderError, ValueError) as exc:
            self.report({"ERROR"}, str(exc))
            return None

    def execute(self, context):
        job = self.job(context)
        if job is None:
            return {"CANCELLED"}
        if bpy.app.background or context.window is None:
            return self._finish(job)
        try:
            job.start()
        except (render_mod.RenderError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        wm = context.window_manager
        self._job = job
        wm.progress_begin(0, job.total)
        self._timer = wm.event_timer_add(0.01, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC":
            return self._end(context, cancel=True)
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        try:
            more = self.step()
        except (render_mod.RenderError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return self._end(context, cancel=True)
        context.window_manager.progress_update(self._job.done)
        context.workspace.status_text_set(
            f"Rendering comparison: frame {self._job.done}/{self._job.total} (Esc: cancel)"
        )
        return {"RUNNING_MODAL"} if more else self._end(context, cancel=False)

    def step(self) -> bool:
        """Render one frame of the running job; False when all are rendered."""
        return self._job.step()

    def _end(self, context, *, cancel: bool):
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        wm.progress_end()
        context.workspace.status_text_set(None)
        job, self._job = self._job, None
        if cancel:
            job.abort()
            self.report({"WARNING"}, "Render cancelled: nothing was replaced")
            return {"CANCELLED"}
        return self._finish(job)

    def _finish(self, job):
        try:
            if job.started is None:
                job.start()
            result = job.finish()
        except (render_mod.RenderError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report(
            {"INFO"}, f"Rendered {len(result.frames)} frames to {result.video.name} in {result.seconds:.1f} s"
        )
        return {"FINISHED"}


CLASSES = (ANIM_OT_mocap_render_comparison,)
