"""Render a comparison set-up to an MP4 (H.264) and/or PNG frames, headless or from the UI.

One render pass: a :class:`RenderJob` renders frame after frame (every k-th:
120 fps capture → 30 fps video by default) to PNG files in a hidden
``.mocap_interp-partial-<pid>`` folder beside the outputs
(:func:`files.partial_folder`), checks each one, and at the end encodes the
video from those same frames (Blender's sequencer: no second 3D render),
checks it holds every frame, and only then replaces the user's files
(:func:`files.replace_with`).  Interrupted, killed or out of disk space, the
old outputs are intact; the partial folder is removed (after a SIGKILL: by
the next render into that folder).

For the job only the comparison's helper collection renders (every other
object is hidden from the render) through its camera with its look
(Workbench, object colours, stamp); the scene's camera, render settings,
frame range, world and objects' visibility are restored afterwards.
Headless, :func:`render` steps the job with a console progress bar and keeps
Blender's per-frame chatter (EGL warnings, "Saved:") off the console; the
operator steps the same job from a timer (progress, Esc cancels).

:func:`setup_files` is the ``cli.py render`` set-up: import an ASF/AMC, one
Resample & Interpolate run per method (the panel's own :func:`resample.plan`
and :func:`resample.run`), optional Reduce Keys runs, then
:func:`comparison.build_scene`.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import bpy

from ..arguments import check_frame_range, method_ids
from ..console import ProgressBar
from ..io_asf_amc import files
from ..view import media
from . import camera as camera_mod
from . import comparison as cmp
from . import compat
from . import figures as fig

ENGINES = ("WORKBENCH", "EEVEE", "CYCLES")
DEFAULT_RESOLUTION = (1280, 720)
VIDEO_FPS = 30.0  # what "every k-th frame" aims at by default
FRAME_NAME = "frame_{:04d}.png"


class RenderError(ValueError):
    """A render that cannot start (raised before anything is rendered)."""


class RenderWriteError(OSError):
    """An output that was not written completely (full disk, failing encoder); nothing was replaced."""


@dataclass
class RenderOptions:
    """What to render and how: outputs, frames, size and look."""

    video: Path | None = None  # .mp4
    png_dir: Path | None = None  # frames as DIR/frame_<scene frame>.png
    frame_start: int | None = None  # default: the scene's range
    frame_end: int | None = None
    every: int | None = None  # render every k-th frame; None/0: scene fps / 30
    resolution: tuple[int, int] = DEFAULT_RESOLUTION
    percentage: int = 100
    engine: str = "WORKBENCH"
    aa: str | None = None  # Workbench anti-aliasing ("OFF", "FXAA", "5", ...); None: FXAA
    shadows: bool = True
    overwrite: bool = True  # replace frames already in png_dir
    progress: bool = True
    keep_setup: bool = True  # leave the helper collection in the scene afterwards


@dataclass
class RenderResult:
    video: Path | None
    png_dir: Path | None
    frames: list[int]
    seconds: float
    video_fps: float
    png_files: list[Path] = field(default_factory=list)

    @property
    def fps(self) -> float:
        """Rendered frames per second of wall time."""
        return len(self.frames) / self.seconds if self.seconds > 0 else float("inf")


def scene_fps(scene) -> float:
    return scene.render.fps / scene.render.fps_base


def default_every(scene, video_fps: float = VIDEO_FPS) -> int:
    """The frame step that brings the scene rate down to ~``video_fps`` (120 → 4)."""
    return max(1, round(scene_fps(scene) / video_fps))


def engine_id(engine: str) -> str:
    engine = engine.upper()
    if engine in {"WORKBENCH", "BLENDER_WORKBENCH"}:
        return "BLENDER_WORKBENCH"
    if engine.startswith("EEVEE") or engine.startswith("BLENDER_EEVEE"):
        return compat.eevee_engine()
    if engine == "CYCLES":
        return "CYCLES"
    raise RenderError(f"unknown render engine {engine!r} (one of {', '.join(ENGINES)})")


def _writable_folder(folder: Path, what: str) -> None:
    """Refuse a folder that cannot be made or written into (checked on its nearest existing parent)."""
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise RenderError(f"cannot create the {what} folder {folder}: {existing} is not a folder")
    try:  # a real probe: os.access says yes to root even on read-only file systems
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError:
        raise RenderError(f"the {what} folder {folder} is not writable") from None


def _make_folder(folder: Path) -> list[Path]:
    """``mkdir -p``; the folders it made, outermost first."""
    made = []
    path = folder
    while not path.exists():
        made.append(path)
        path = path.parent
    folder.mkdir(parents=True, exist_ok=True)
    return made[::-1]


@dataclass
class Plan:
    """A checked render job."""

    video: Path | None
    png_dir: Path | None
    frames: list[int]
    every: int
    size: tuple[int, int]
    engine: str

    @property
    def png_files(self) -> list[Path]:
        return [self.png_dir / FRAME_NAME.format(f) for f in self.frames] if self.png_dir else []


def check(scene, options: RenderOptions, *, methods=(), inputs=(), require_camera=True) -> Plan:
    """Validate a render job before anything renders; :class:`RenderError` for the user otherwise.

    ``inputs``: files the outputs must not be (the ASF/AMC of a CLI render).
    """
    o = options
    if o.video is None and o.png_dir is None:
        raise RenderError("nothing to render: give a video file (.mp4) and/or a PNG folder")
    names = [m for m in methods if m is not None]
    if names:
        try:
            method_ids(names, sorted(_method_ids()))
        except ValueError as exc:
            raise RenderError(str(exc)) from None
    engine = engine_id(o.engine)
    start = scene.frame_start if o.frame_start is None else int(o.frame_start)
    end = scene.frame_end if o.frame_end is None else int(o.frame_end)
    every = default_every(scene) if not o.every else int(o.every)
    if every < 1:
        raise RenderError(f"the frame step must be at least 1, got {every}")
    try:
        check_frame_range((start, end), start, end)
    except ValueError as exc:
        raise RenderError(str(exc)) from None
    w, h = o.resolution or DEFAULT_RESOLUTION
    if w < 16 or h < 16 or w % 2 or h % 2:
        raise RenderError(f"bad resolution {w}x{h} (even numbers, at least 16)")
    video = png_dir = None
    if o.video is not None:
        video = Path(bpy.path.abspath(str(o.video))).resolve()
        if video.suffix.lower() != ".mp4":
            raise RenderError(f"the video must be an .mp4 file, got {video.name}")
        if not compat.has_ffmpeg():
            raise RenderError("this Blender build has no FFmpeg: cannot write MP4 (render PNG frames)")
        _writable_folder(video.parent, "output")
        try:
            if video.parent.is_dir():  # (a folder still to make holds nothing to replace)
                files.check_output(video, inputs)
        except files.OutputError as exc:
            raise RenderError(str(exc)) from None
    if o.png_dir is not None:
        png_dir = Path(bpy.path.abspath(str(o.png_dir))).resolve()
        if png_dir.exists() and not png_dir.is_dir():
            raise RenderError(f"{png_dir}: is a file; expected a folder for the PNG frames")
        if video is not None and png_dir == video:
            raise RenderError(f"{png_dir}: is the video file; expected a different folder for the PNG frames")
        _writable_folder(png_dir, "PNG")
    frames = list(range(start, end + 1, every))
    plan = Plan(video, png_dir, frames, every, (int(w), int(h)), engine)
    if png_dir is not None and not o.overwrite:  # frames of an earlier render: refused, not mixed in
        taken = sorted(png_dir.glob("frame_*.png"))
        if taken:
            more = f" (and {len(taken) - 1} more frames)" if len(taken) > 1 else ""
            raise RenderError(f"{taken[0]}: exists{more}; expected a folder without frames (or overwrite)")
    if require_camera and _camera(scene) is None:
        raise RenderError("no comparison set-up in the scene (build it first: Resample & Interpolate)")
    return plan


def _method_ids():
    from ..interp.methods import METHODS
    from ..view import palette

    return set(METHODS) | set(palette.METHOD_COLORS)


def _camera(scene):
    cam = bpy.data.objects.get(camera_mod.CAMERA_NAME)
    coll = bpy.data.collections.get(fig.COLLECTION)
    if cam is None or coll is None or cam.name not in coll.objects or cam.name not in scene.objects:
        return None
    return cam


class _Saved:
    """Restores settings changed for a render (in reverse order)."""

    def __init__(self):
        self.values = []

    def set(self, owner, attr: str, value) -> None:
        self.keep(owner, attr)
        setattr(owner, attr, value)

    def keep(self, owner, attr: str) -> None:
        value = getattr(owner, attr)
        if hasattr(value, "__len__") and not isinstance(value, str):
            value = tuple(value)  # a copy: an RNA array is a live view
        self.values.append((owner, attr, value))

    def restore(self) -> None:
        for owner, attr, value in reversed(self.values):
            with contextlib.suppress(TypeError, ValueError, AttributeError, ReferenceError):
                setattr(owner, attr, value)
        self.values.clear()


_NOISE = ("EGL Error", "| Saved: ", "Saved: '", "Video append frame", "Append frame ", "Fra:", "Time: ")


@contextlib.contextmanager
def quiet_output(enabled: bool = True):
    """Blender's own per-frame lines (EGL warnings, "Saved:", "Video append frame") kept off the console.

    The C-level stdout and stderr go to a temporary file for the block; what
    is not known chatter (an error of Blender's, say) is passed on to stderr.
    """
    if not enabled:
        yield
        return
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    log = tempfile.TemporaryFile()
    try:
        os.dup2(log.fileno(), 1)
        os.dup2(log.fileno(), 2)
        yield
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved:
            os.close(fd)
        log.seek(0)
        lines = log.read().decode("utf-8", "replace").splitlines()
        log.close()
        kept = [line for line in lines if line.strip() and not any(n in line for n in _NOISE)]
        if kept:
            print("\n".join(kept), file=sys.stderr)


def _look(scene, saved: _Saved, plan: Plan, options: RenderOptions, helpers) -> None:
    """The comparison look for the job: engine, shading, colours, stamp, camera, range, outputs."""
    r = scene.render
    saved.set(scene, "camera", _camera(scene))
    saved.set(scene, "frame_start", plan.frames[0])
    saved.set(scene, "frame_end", plan.frames[-1])
    saved.set(scene, "frame_step", plan.every)
    saved.keep(scene, "frame_current")
    for attr, value in (
        ("resolution_x", plan.size[0]), ("resolution_y", plan.size[1]),
        ("resolution_percentage", int(options.percentage)), ("pixel_aspect_x", 1.0), ("pixel_aspect_y", 1.0),
        ("use_persistent_data", True), ("use_file_extension", True), ("use_overwrite", True),
        ("use_placeholder", False), ("use_border", False), ("use_single_layer", True),
        ("use_compositing", False), ("use_sequencer", False), ("filepath", r.filepath),
    ):  # fmt: skip
        saved.set(r, attr, value)
    settings = r.image_settings
    if hasattr(settings, "media_type"):
        saved.keep(settings, "media_type")
    saved.keep(settings, "file_format")
    saved.keep(settings, "color_mode")
    saved.keep(settings, "compression")
    compat.set_image_output(scene, "PNG")
    settings.color_mode = "RGB"
    settings.compression = 15
    fig.setup_look(scene, saved.set, shadows=options.shadows, aa=options.aa)
    cmp.stamp(scene, saved.set)
    _prepare_engine(scene, saved, plan.engine, helpers)
    for obj in scene.objects:  # only the comparison renders
        if obj.name not in helpers.objects and not obj.hide_render:
            saved.set(obj, "hide_render", True)
    saved.set(helpers, "hide_render", False)


def _prepare_engine(scene, saved: _Saved, engine: str, helpers) -> None:
    saved.set(scene.render, "engine", engine)
    if engine == "BLENDER_WORKBENCH":
        return
    if bpy.data.objects.get("Mocap sun") is None:
        sun = bpy.data.objects.new("Mocap sun", bpy.data.lights.new("Mocap sun", "SUN"))
        helpers.objects.link(sun)
        sun.rotation_euler = (math.radians(40), 0.0, math.radians(-30))
        sun.data.energy = 3.0
    for obj in helpers.objects:
        if obj.type in {"MESH", "FONT"} and not obj.data.materials:
            obj.data.materials.append(fig.figure_material())
    if engine == "CYCLES":
        saved.set(scene.cycles, "samples", 16)
        saved.set(scene.cycles, "device", "CPU")


def _render_frame(scene, path: str) -> None:
    """Blender's still render of the current frame, written to ``path`` (a seam for tests)."""
    scene.render.filepath = path
    result = bpy.ops.render.render(write_still=True, scene=scene.name)
    if result != {"FINISHED"}:
        raise RenderError(f"rendering frame {scene.frame_current} was cancelled")


def _encode(frames: list[Path], video: Path, fps: float, size: tuple[int, int]) -> None:
    """Encode PNG ``frames`` into an H.264 MP4 at ``video`` (Blender's sequencer in a temporary scene)."""
    enc = bpy.data.scenes.new("Mocap encode")
    try:
        strip = compat.sequencer_strips(enc).new_image("frames", str(frames[0]), 1, 1)
        for path in frames[1:]:
            strip.elements.append(path.name)
        strip.frame_final_duration = len(frames)  # appended elements do not lengthen the strip
        enc.frame_start, enc.frame_end = 1, len(frames)
        r = enc.render
        r.resolution_x, r.resolution_y = size
        r.resolution_percentage = 100
        if abs(fps - round(fps)) < 1e-6:
            r.fps, r.fps_base = int(round(fps)), 1.0
        else:  # e.g. 29.97 / 2: an integer time base for the encoder
            r.fps, r.fps_base = int(round(fps * 100)), 100.0
        r.use_sequencer = True
        r.use_compositing = False
        r.use_file_extension = False
        r.use_stamp = False
        enc.view_settings.view_transform = "Standard"
        enc.view_settings.look = "None"
        compat.set_video_output(enc)
        r.filepath = str(video)
        if bpy.ops.render.render(animation=True, scene=enc.name) != {"FINISHED"}:
            raise RenderError(f"encoding {video.name} was cancelled")
    finally:
        bpy.data.scenes.remove(enc)


class RenderJob:
    """One render, frame by frame: :meth:`start`, :meth:`step` until it returns False, :meth:`finish`.

    :meth:`abort` (or an exception in any step) leaves the user's files and
    scene as they were.  The operator drives it from a timer; :func:`render`
    from a loop.
    """

    def __init__(self, scene, options: RenderOptions, *, inputs=()):
        self.scene, self.options = scene, options
        self.plan = check(scene, options, inputs=inputs)
        self.done = 0
        self.saved = _Saved()
        self.partials: list[str] = []
        self.frames_dir: Path | None = None
        self.started = None
        self.made: list[Path] = []  # output folders this job made (removed again when it fails)
        self.finished = False

    @property
    def total(self) -> int:
        return len(self.plan.frames)

    def start(self) -> None:
        self.started = time.perf_counter()
        helpers = bpy.data.collections[fig.COLLECTION]
        try:
            for folder in (self.plan.png_dir, self.plan.video.parent if self.plan.video else None):
                if folder is not None:
                    self.made += _make_folder(folder)
            _look(self.scene, self.saved, self.plan, self.options, helpers)
            if self.plan.video is not None:
                files.remove_stale_partials(self.plan.video.parent)
            where = self.plan.png_dir or self.plan.video.parent
            self.frames_dir = Path(files.partial_folder(where))
            self.partials.append(str(self.frames_dir))
        except BaseException:
            self.abort()
            raise

    def step(self) -> bool:
        """Render the next frame; False when every frame is rendered."""
        if self.done >= self.total:
            return False
        frame = self.plan.frames[self.done]
        path = self.frames_dir / FRAME_NAME.format(frame)
        try:
            self.scene.frame_current = frame
            _render_frame(self.scene, str(path))
            if media.png_size(path) != self._pixels():
                raise RenderWriteError(
                    0, f"frame {frame} was not written completely (disk full?)", str(self.frames_dir.parent)
                )
        except BaseException:
            self.abort()
            raise
        self.done += 1
        return self.done < self.total

    def _pixels(self) -> tuple[int, int]:
        pct = self.options.percentage
        return (self.plan.size[0] * pct // 100, self.plan.size[1] * pct // 100)

    def finish(self) -> RenderResult:
        """Encode the video from the frames, check it, then put every output in place."""
        try:
            while self.step():
                pass
            rendered = [self.frames_dir / FRAME_NAME.format(f) for f in self.plan.frames]
            video_fps = scene_fps(self.scene) / self.plan.every
            self.saved.restore()  # the scene is the user's again before the files move
            video = self.plan.video
            if video is not None:
                folder = Path(files.partial_folder(video.parent))
                self.partials.append(str(folder))
                partial = folder / video.name
                _encode(rendered, partial, video_fps, self._pixels())
                if not media.mp4_complete(partial, len(rendered), self._pixels()):
                    raise RenderWriteError(
                        0, f"the video was not written completely (disk full?); {video.name} is unchanged",
                        str(video.parent),
                    )  # fmt: skip
            if video is not None:
                files.replace_with(partial, video)
            for src, dst in zip(rendered, self.plan.png_files, strict=False):
                files.replace_with(src, dst)
            self.finished = True
        finally:
            self.abort()
        return RenderResult(
            video, self.plan.png_dir, self.plan.frames, time.perf_counter() - self.started, video_fps,
            self.plan.png_files,
        )  # fmt: skip

    def abort(self) -> None:
        """Restore the scene and remove every temporary file (idempotent)."""
        self.saved.restore()
        for path in self.partials:
            shutil.rmtree(path, ignore_errors=True)
        self.partials.clear()
        if not self.finished:
            for folder in reversed(self.made):
                with contextlib.suppress(OSError):
                    folder.rmdir()  # only when empty
        self.made.clear()
        helpers = bpy.data.collections.get(fig.COLLECTION)
        if helpers is not None:
            helpers.hide_render = True  # not in the user's own renders
            if not self.options.keep_setup:
                fig.clear_helpers(collection=True)


def render(scene, options: RenderOptions, *, inputs=()) -> RenderResult:
    """Render the scene's comparison set-up (:func:`comparison.build_scene`) with a console progress bar."""
    job = RenderJob(scene, options, inputs=inputs)
    quiet = bool(bpy.app.background)
    bar = ProgressBar(job.total, "render", unit="frame", enabled=options.progress)
    job.start()
    try:
        bar.draw()
        more = job.total > 0
        while more:
            with quiet_output(quiet):
                more = job.step()
            bar.step()
        with quiet_output(quiet):
            return job.finish()
    except BaseException:
        job.abort()
        raise


# --- the cli.py set-up -------------------------------------------------------------------


@dataclass
class SetupOptions:
    """A comparison of a clip: which figures, laid out how, over which frames."""

    asf: Path
    amc: Path
    n_skip: int = 40
    methods: list[str] = field(default_factory=lambda: ["bezier_slerp"])
    layout: str = "superimposed"
    reductions: list[tuple[str, float]] = field(default_factory=list)  # (POSES|CURVES, ratio)
    frames: tuple[int, int] | None = None  # AMC frames (scene frame = AMC frame); None: the clip
    every: int | None = None
    resolution: tuple[int, int] = DEFAULT_RESOLUTION
    ground: bool = True
    labels: bool = True
    keep_last: bool = True


def check_setup(options: SetupOptions) -> tuple[list[str], str]:
    """Method ids (upper case) and layout id, or a :class:`RenderError` (before anything is imported)."""
    from ..interp.methods import METHODS

    try:
        methods = method_ids(options.methods, list(METHODS)) if options.methods else []
    except ValueError as exc:
        raise RenderError(str(exc)) from None
    try:
        layout = cmp.normalize_layout(options.layout)
    except ValueError as exc:
        raise RenderError(str(exc)) from None
    if not methods and not options.reductions:
        raise RenderError("nothing to compare: give methods or key reductions")
    if layout == "SIDE" and len(methods) + len(options.reductions) + 1 > cmp.MAX_SIDE:
        raise RenderError(f"side by side shows at most {cmp.MAX_SIDE} figures (input + {cmp.MAX_SIDE - 1})")
    for mode, ratio in options.reductions:
        if str(mode).upper() not in ("POSES", "CURVES") or not 0.0 < float(ratio) < 1.0:
            raise RenderError(f"key reduction {mode}:{ratio}: expected POSES or CURVES and a ratio in (0, 1)")
    return methods, layout


def _clip_range(frames, lo: int, hi: int, amc) -> tuple[int, int]:
    first, last = frames if frames else (lo, hi)
    try:
        check_frame_range((first, last), lo, hi, what=Path(amc).name)
    except ValueError as exc:
        raise RenderError(str(exc)) from None
    return first, last


def setup_files(options: SetupOptions):
    """Import the ASF + AMC and build the comparison set-up; returns ``(comparison, every, timings)``.

    Scene frame = AMC frame (from 1).  One Resample & Interpolate run per
    method (N = ``n_skip``, the action's whole range, compared superimposed or
    side by side) through the operator's own :func:`resample.plan` and
    :func:`resample.run`, then one Reduce Keys run per reduction (the panel's
    defaults: Ratio target, Aligned handles, the action's range): the scene
    holds exactly what a user gets from the panel, found again by
    :func:`comparison.figures_from_scene` as the render operator does.
    """
    from . import import_asf_amc, resample

    o = options
    methods, layout = check_setup(o)
    context = bpy.context
    scene = context.scene
    timings = {}
    t0 = time.perf_counter()
    messages = []
    result = import_asf_amc.load(
        context, str(o.asf), files=[str(o.asf), str(o.amc)], frame_start=1,
        update_scene_fps=True, update_scene_duration=True,
        report=lambda kind, msg: messages.append((kind, msg)),
    )  # fmt: skip
    if result != {"FINISHED"}:
        raise RenderError("; ".join(m for k, m in messages if "ERROR" in k) or f"could not import {o.amc}")
    source = context.view_layer.objects.active
    timings["import"] = time.perf_counter() - t0

    t1 = time.perf_counter()
    compare = "SIDE_BY_SIDE" if layout == "SIDE" else "SUPERIMPOSED"
    span = None
    for m in methods:
        context.view_layer.objects.active = source  # a run starts from the capture, as in the panel
        try:
            p = resample.plan(
                context, n_skip=int(o.n_skip), method_id=m, keep_last=o.keep_last, frame_range="ACTION",
                compare=compare,
            )  # fmt: skip
        except resample.ResampleError as exc:
            raise RenderError(str(exc)) from None
        if span is None:
            span = _clip_range(o.frames, int(p.frames[0]), int(p.frames[-1]), o.amc)
        resample.run(context, p)
    if o.reductions:  # (imported here: a render without them does not load the reduction)
        from . import fcurves as fcurve_io
        from . import reduce as reduce_keys

        if span is None:
            action = source.animation_data.action
            frames = resample.clip_frames(action, fcurve_io.pose_curves(action), scene, "ACTION")
            span = _clip_range(o.frames, int(frames[0]), int(frames[-1]), o.amc)
    for mode, ratio in o.reductions:
        context.view_layer.objects.active = source
        try:
            p = reduce_keys.plan(
                context, mode=str(mode).upper(), target="RATIO", ratio=float(ratio), tolerance_cm=0.5,
                handles="ALIGNED", frame_range="ACTION", compare=compare,
            )  # fmt: skip
            reduce_keys.run(context, p)
        except reduce_keys.ReduceError as exc:
            raise RenderError(str(exc)) from None
    context.view_layer.objects.active = source
    found, _ = cmp.figures_from_scene(scene)
    figures = [
        f for f in found if f.armature == source or f.armature.get(resample.SOURCE_OBJECT_TAG) == source.name
    ]
    timings["interpolate"] = time.perf_counter() - t1

    t2 = time.perf_counter()
    every = o.every or default_every(scene)
    scene.frame_start, scene.frame_end = span
    title = f"{Path(o.amc).stem}   N = {o.n_skip}" if methods else f"{Path(o.amc).stem}   Reduce Keys"
    comparison = cmp.build_scene(
        scene, figures, layout, every=every, ground=o.ground, labels=o.labels, title=title,
        resolution=o.resolution,
    )  # fmt: skip
    timings["build"] = time.perf_counter() - t2
    timings["setup"] = time.perf_counter() - t0
    return comparison, every, timings


def video_frame(video, index: int, png) -> None:
    """Frame ``index`` (from 0) of ``video`` as decoded by Blender's FFmpeg, written as a PNG (a check)."""
    scene = bpy.data.scenes.new("Mocap decode")
    png = Path(png)
    folder = Path(files.partial_folder(png.parent))
    try:
        strip = compat.sequencer_strips(scene).new_movie("video", str(video), 1, 1)
        r = scene.render
        r.resolution_x, r.resolution_y = strip.elements[0].orig_width, strip.elements[0].orig_height
        r.resolution_percentage = 100
        r.use_sequencer = True
        r.use_stamp = False
        scene.view_settings.view_transform = "Standard"
        compat.set_image_output(scene, "PNG")
        r.image_settings.color_mode = "RGB"
        frame = 1 + int(index)
        scene.frame_start = scene.frame_end = scene.frame_current = frame
        r.filepath = str(folder / "frame_")  # an animation render: a still one shows the first frame
        with quiet_output(bool(bpy.app.background)):
            bpy.ops.render.render(animation=True, scene=scene.name)
        files.replace_with(folder / FRAME_NAME.format(frame), png)
    finally:
        bpy.data.scenes.remove(scene)
        shutil.rmtree(folder, ignore_errors=True)
