"""Render a comparison set-up to an MP4 (H.264) and/or PNG frames, headless or from the UI.

:func:`render` checks every bad case *before* anything renders (no figures,
output folder not writable, wrong extension, empty frame range, no ffmpeg in
the build, unknown engine), renders every k-th frame (120 fps capture → 30
fps video by default: ``frame_step`` + the video frame rate) to a temporary
name beside the target and renames it at the end, so an interrupted render
never leaves a half-written file under the final name; the scene's own
settings are restored afterwards.  Progress goes to ``wm.progress_*`` when a
window exists and to a console bar otherwise.

:func:`render_files` is the ``cli.py render`` job: import an ASF/AMC, one
Resample & Interpolate run per method (:func:`resample.plan` +
:func:`resample.run`, so the scene is the panel's: same actions, tags,
copies, colours), :func:`comparison.build_scene`, render.  Operator:
``anim.mocap_render_comparison`` (:func:`draw_button` for a panel).
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import bpy

from ..arguments import check_frame_range, method_ids, parse_frame_range
from ..console import ProgressBar
from ..io_asf_amc.files import refuse_inputs
from . import comparison as cmp
from . import compat
from . import figures as fig

ENGINES = ("WORKBENCH", "EEVEE", "CYCLES")
DEFAULT_RESOLUTION = (1280, 720)
VIDEO_FPS = 30.0  # what "every k-th frame" aims at by default


class RenderError(ValueError):
    """A render that cannot start (raised before anything is rendered)."""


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
        passes = (self.video is not None) + (self.png_dir is not None)
        return passes * len(self.frames) / self.seconds if self.seconds > 0 else float("inf")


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
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RenderError(f"cannot create the {what} folder {folder}: {exc.strerror or exc}") from None
    try:  # a real probe: os.access says yes to root even on read-only file systems
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError:
        raise RenderError(f"the {what} folder {folder} is not writable") from None


def check(scene, *, video=None, png_dir=None, frame_start=None, frame_end=None, every=None,
          resolution=None, engine="WORKBENCH", methods=(), require_camera=True):  # fmt: skip
    """Validate a render job; returns ``(video, png_dir, frames, every, (w, h), engine id)``.

    Raises :class:`RenderError` with a message for the user on any bad case.
    """
    if video is None and png_dir is None:
        raise RenderError("nothing to render: give a video file (.mp4) and/or a PNG folder")
    names = [m for m in methods if m is not None]
    if names:
        try:
            method_ids(names, sorted(_method_ids()), allow_all=False)
        except ValueError as exc:
            raise RenderError(str(exc)) from None
    engine = engine_id(engine)
    start = scene.frame_start if frame_start is None else int(frame_start)
    end = scene.frame_end if frame_end is None else int(frame_end)
    every = default_every(scene) if not every else int(every)
    if every < 1:
        raise RenderError(f"--every must be at least 1, got {every}")
    try:
        check_frame_range((start, end), start, end)
    except ValueError as exc:
        raise RenderError(str(exc)) from None
    w, h = resolution or DEFAULT_RESOLUTION
    if w < 16 or h < 16 or w % 2 or h % 2:
        raise RenderError(f"bad resolution {w}x{h} (even numbers, at least 16)")
    if video is not None:
        video = Path(bpy.path.abspath(str(video))).resolve()
        if video.suffix.lower() != ".mp4":
            raise RenderError(f"the video must be an .mp4 file, got {video.name}")
        if not compat.has_ffmpeg():
            raise RenderError("this Blender build has no FFmpeg: cannot write MP4 (ask for --png frames)")
        _writable_folder(video.parent, "output")
    if png_dir is not None:
        png_dir = Path(bpy.path.abspath(str(png_dir))).resolve()
        _writable_folder(png_dir, "PNG")
    if require_camera and scene.camera is None:
        raise RenderError("the scene has no camera (build the comparison set-up first)")
    return video, png_dir, list(range(start, end + 1, every)), every, (int(w), int(h)), engine


def _method_ids():
    from ..interp.methods import METHODS
    from ..view import palette

    return set(METHODS) | set(palette.METHOD_COLORS)


class _Saved:
    """Restores scene settings changed for a render (in reverse order)."""

    def __init__(self):
        self.values = []

    def set(self, owner, attr: str, value) -> None:
        self.values.append((owner, attr, getattr(owner, attr)))
        setattr(owner, attr, value)

    def restore(self) -> None:
        for owner, attr, value in reversed(self.values):
            try:
                setattr(owner, attr, value)
            except (TypeError, ValueError, AttributeError):
                pass
        self.values.clear()


class _Progress:
    """Counts written frames: ``wm.progress_*`` with a window, the console bar otherwise."""

    def __init__(self, total: int, label: str, *, enabled: bool = True):
        self.total = max(total, 1)
        self.wm = self.bar = None
        if enabled and not bpy.app.background and bpy.context.window is not None:
            self.wm = bpy.context.window_manager
            self.wm.progress_begin(0, self.total)
        elif enabled:
            self.bar = ProgressBar(self.total, label, unit="frame")
        self.done = 0

    def __call__(self, *_args) -> None:
        self.done += 1
        if self.wm is not None:
            self.wm.progress_update(min(self.done, self.total))
        elif self.bar is not None:
            self.bar.step()

    def end(self) -> None:
        if self.wm is not None:
            self.wm.progress_end()


def _render_animation(scene):
    """Blender's animation render (a seam for tests that simulate an interrupted render)."""
    return bpy.ops.render.render(animation=True, scene=scene.name)


def _render_pass(scene, filepath: str, label: str, progress: bool) -> None:
    bar = _Progress(
        len(range(scene.frame_start, scene.frame_end + 1, scene.frame_step)), label, enabled=progress
    )
    handler = bpy.app.handlers.render_write
    handler.append(bar)
    try:
        scene.render.filepath = filepath
        result = _render_animation(scene)
        if result != {"FINISHED"}:
            raise RenderError(f"rendering {label} was cancelled")
    finally:
        if bar in handler:
            handler.remove(bar)
        bar.end()


def _prepare_engine(scene, saved: _Saved, engine: str, aa: str | None) -> None:
    saved.set(scene.render, "engine", engine)
    if engine == "BLENDER_WORKBENCH":
        if aa is not None:
            saved.set(scene.display, "render_aa", aa)
        return
    coll = fig.helper_collection(scene)
    if bpy.data.objects.get("Mocap sun") is None:
        sun = bpy.data.objects.new("Mocap sun", bpy.data.lights.new("Mocap sun", "SUN"))
        coll.objects.link(sun)
        sun.rotation_euler = (math.radians(40), 0.0, math.radians(-30))
        sun.data.energy = 3.0
    for obj in coll.objects:
        if obj.type in {"MESH", "FONT"} and not obj.data.materials:
            obj.data.materials.append(fig.figure_material())
    if engine == "CYCLES":
        saved.set(scene.cycles, "samples", 16)
        saved.set(scene.cycles, "device", "CPU")


def _remove_stale_partials(video: Path) -> None:
    """Delete temporary videos left by killed renders (their process is gone)."""
    for path in video.parent.glob(f".{video.stem}.partial-*{video.suffix}"):
        try:
            pid = int(path.stem.rsplit("-", 1)[1])
            os.kill(pid, 0)
        except (ValueError, IndexError, ProcessLookupError):
            path.unlink(missing_ok=True)
        except PermissionError:  # alive, someone else's
            pass


def render(scene, *, video=None, png_dir=None, frame_start=None, frame_end=None, every=None,
           resolution=DEFAULT_RESOLUTION, engine="WORKBENCH", aa=None, progress=True,
           percentage=100) -> RenderResult:  # fmt: skip
    """Render ``scene`` (its camera: a :func:`comparison.build_scene` set-up) to ``video`` and/or PNGs.

    Every ``every``-th frame of ``[frame_start, frame_end]`` (default: the
    scene range, step :func:`default_every`); the video plays at scene fps /
    ``every``.  PNG frames are ``png_dir/frame_<scene frame>.png``.
    """
    video, png_dir, frames, every, (w, h), engine = check(
        scene, video=video, png_dir=png_dir, frame_start=frame_start, frame_end=frame_end,
        every=every, resolution=resolution, engine=engine,
    )  # fmt: skip
    video_fps = scene_fps(scene) / every
    saved = _Saved()
    partial = None
    started = time.perf_counter()
    png_files = []
    try:
        r = scene.render
        saved.set(scene, "frame_start", frames[0])
        saved.set(scene, "frame_end", frames[-1])
        saved.set(scene, "frame_step", every)
        saved.set(r, "resolution_x", w)
        saved.set(r, "resolution_y", h)
        saved.set(r, "resolution_percentage", int(percentage))
        saved.set(r, "use_persistent_data", True)
        saved.set(r, "use_file_extension", True)
        saved.set(r, "use_overwrite", True)
        saved.set(r, "use_placeholder", False)
        saved.set(r, "stamp_font_size", max(10, h * int(percentage) // 100 // 28))
        _prepare_engine(scene, saved, engine, aa)
        settings = r.image_settings
        if hasattr(settings, "media_type"):
            saved.values.append((settings, "media_type", settings.media_type))
        saved.values.append((settings, "file_format", settings.file_format))
        if video is not None:
            compat.set_video_output(scene)
            fps0, base0 = r.fps, r.fps_base
            if abs(video_fps - round(video_fps)) < 1e-6:
                saved.set(r, "fps", int(round(video_fps)))
                saved.set(r, "fps_base", 1.0)
            else:  # e.g. 29.97 / 2: integer time base for the encoder
                saved.set(r, "fps", int(round(video_fps * 100)))
                saved.set(r, "fps_base", 100.0)
            _remove_stale_partials(video)
            partial = video.with_name(f".{video.stem}.partial-{os.getpid()}{video.suffix}")
            partial.unlink(missing_ok=True)
            _render_pass(scene, str(partial), video.name, progress)
            if not partial.exists() or partial.stat().st_size == 0:
                raise RenderError(f"Blender wrote no video to {partial}")
            os.replace(partial, video)
            partial = None
            r.fps, r.fps_base = fps0, base0
        if png_dir is not None:
            compat.set_image_output(scene, "PNG")
            settings.color_mode = "RGB"
            _render_pass(scene, str(png_dir / "frame_"), f"PNG frames in {png_dir.name}", progress)
            png_files = [png_dir / f"frame_{f:04d}.png" for f in frames]
    finally:
        if partial is not None:
            partial.unlink(missing_ok=True)
        saved.restore()
    return RenderResult(video, png_dir, frames, time.perf_counter() - started, video_fps, png_files)


# --- the cli.py job --------------------------------------------------------------------


def parse_frames(text):
    """``"600-800"`` → ``(600, 800)`` (:func:`arguments.parse_frame_range`); a pair passes;
    ``None`` → ``None`` (the whole clip)."""
    if not text:
        return None
    if not isinstance(text, str):
        return int(text[0]), int(text[1])
    try:
        return parse_frame_range(text)
    except ValueError as exc:
        raise RenderError(str(exc)) from None


def parse_resolution(text: str) -> tuple[int, int]:
    """``"1280x720"`` → ``(1280, 720)``."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise RenderError(f"bad resolution {text!r} (e.g. 1280x720)") from None
    return w, h


def _check_methods(methods, layout):
    """Method ids (upper case) and layout id, or a :class:`RenderError`."""
    from ..interp.methods import METHODS

    try:
        methods = method_ids(methods, list(METHODS), allow_all=False) if methods else []
    except ValueError as exc:
        raise RenderError(str(exc)) from None
    try:
        layout = cmp.normalize_layout(layout)
    except ValueError as exc:
        raise RenderError(str(exc)) from None
    if layout == "SIDE" and len(methods) + 1 > cmp.MAX_SIDE:
        raise RenderError(f"side by side shows at most {cmp.MAX_SIDE} figures (input + {cmp.MAX_SIDE - 1})")
    return methods, layout


def parse_reductions(specs) -> list[tuple[str, float]]:
    """``--reduce MODE:RATIO`` texts (``poses:0.048``) → ``(MODE, ratio)``, or a :class:`RenderError`."""
    out = []
    for text in specs or ():
        mode, sep, ratio = str(text).partition(":")
        try:
            value = float(ratio) if sep else float("nan")
        except ValueError:
            value = float("nan")
        if mode.upper() not in ("POSES", "CURVES") or not 0.0 < value < 1.0:
            raise RenderError(f"--reduce {text}: expected MODE:RATIO, MODE poses or curves, RATIO in (0, 1)")
        out.append((mode.upper(), value))
    return out


def _check_reductions(reductions, methods, layout):
    reductions = [(str(m).upper(), float(r)) for m, r in reductions]
    if not methods and not reductions:
        raise RenderError("nothing to compare: give --methods or --reduce")
    if layout == "SIDE" and len(methods) + len(reductions) + 1 > cmp.MAX_SIDE:
        raise RenderError(f"side by side shows at most {cmp.MAX_SIDE} figures (input + {cmp.MAX_SIDE - 1})")
    return reductions


def setup_files(asf, amc, *, n_skip=40, methods=("bezier_slerp",), layout="superimposed", frames=None,
                resolution=DEFAULT_RESOLUTION, every=None, ground=True, shadows=True, keep_last=True,
                labels=True, reductions=()):  # fmt: skip
    """Import ``asf`` + ``amc`` and build the comparison set-up; returns ``(comparison, every, timings)``.

    Scene frame = AMC frame (from 1).  One Resample & Interpolate run per
    method (N = ``n_skip``, the action's whole range, compare superimposed or
    side by side), through the operator's own :func:`resample.plan` and
    :func:`resample.run`: the scene has exactly the actions, tags, copies and
    colours a user gets from the panel, and :func:`comparison.figures_from_scene`
    finds the figures as the render operator does.  ``frames`` is the
    rendered ``(first, last)`` (default: the whole clip).  ``reductions``:
    ``(mode, ratio)`` pairs, one Reduce Keys run each (:func:`reduce.plan` and
    :func:`reduce.run`, the panel's defaults: Ratio target, Aligned handles,
    the action's range, the same comparison), after the methods.
    """
    from . import import_asf_amc, resample

    methods, layout = _check_methods(methods, layout)
    reductions = _check_reductions(reductions, methods, layout)
    context = bpy.context
    scene = context.scene
    timings = {}
    t0 = time.perf_counter()
    messages = []
    result = import_asf_amc.load(
        context, str(asf), files=[str(asf), str(amc)], frame_start=1,
        update_scene_fps=True, update_scene_duration=True,
        report=lambda kind, msg: messages.append((kind, msg)),
    )  # fmt: skip
    if result != {"FINISHED"}:
        raise RenderError("; ".join(m for k, m in messages if "ERROR" in k) or f"could not import {amc}")
    source = context.view_layer.objects.active
    timings["import"] = time.perf_counter() - t0

    t1 = time.perf_counter()
    compare = "SIDE_BY_SIDE" if layout == "SIDE" else "SUPERIMPOSED"
    first = last = None
    for m in methods:
        context.view_layer.objects.active = source  # a run starts from the capture, as in the panel
        try:
            p = resample.plan(
                context, n_skip=int(n_skip), method_id=m, keep_last=keep_last, frame_range="ACTION",
                compare=compare,
            )  # fmt: skip
        except resample.ResampleError as exc:
            raise RenderError(str(exc)) from None
        if first is None:
            lo, hi = int(p.frames[0]), int(p.frames[-1])
            first, last = frames if frames else (lo, hi)
            try:
                check_frame_range((first, last), lo, hi, what=Path(amc).name)
            except ValueError as exc:
                raise RenderError(str(exc)) from None
        resample.run(context, p)
    if reductions:  # (imported here: a render without them does not load the reduction)
        from . import fcurves as fcurve_io
        from . import reduce as reduce_keys
    if reductions and first is None:
        lo, hi = (int(v) for v in resample.clip_frames(
            source.animation_data.action, fcurve_io.pose_curves(source.animation_data.action), scene, "ACTION"
        )[[0, -1]])  # fmt: skip
        first, last = frames if frames else (lo, hi)
        try:
            check_frame_range((first, last), lo, hi, what=Path(amc).name)
        except ValueError as exc:
            raise RenderError(str(exc)) from None
    for mode, ratio in reductions:
        context.view_layer.objects.active = source
        try:
            p = reduce_keys.plan(context, mode=mode, target="RATIO", ratio=ratio, tolerance_cm=0.5,
                                 handles="ALIGNED", frame_range="ACTION", compare=compare)  # fmt: skip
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
    every = every or default_every(scene)
    scene.frame_start, scene.frame_end = first, last
    scene.render.resolution_x, scene.render.resolution_y = resolution
    title = f"{Path(amc).stem}   N = {n_skip}" if methods else f"{Path(amc).stem}   Reduce Keys"
    comparison = cmp.build_scene(
        scene, figures, layout, every=every, ground=ground, shadows=shadows, labels=labels, title=title
    )
    timings["build"] = time.perf_counter() - t2
    timings["setup"] = time.perf_counter() - t0
    return comparison, every, timings


def render_files(asf, amc, *, n_skip=40, methods=("bezier_slerp",), layout="superimposed",
                 video=None, png_dir=None, frames=None, resolution=DEFAULT_RESOLUTION, every=None,
                 engine="WORKBENCH", ground=True, shadows=True, keep_last=True, aa=None,
                 progress=True, log=print, reductions=()):  # fmt: skip
    """The ``cli.py render`` job on the current (empty) scene; returns ``(RenderResult, timings)``.

    Everything is checked before the import (output, range, engine), the
    set-up is :func:`setup_files`, then :func:`render`.
    """
    methods, layout = _check_methods(methods, layout)
    _check_reductions(reductions, methods, layout)
    if video is not None:
        try:
            refuse_inputs(video, (asf, amc))
        except OSError as exc:
            raise RenderError(str(exc)) from None
    scene = bpy.context.scene
    first, last = frames if frames else (scene.frame_start, scene.frame_end)
    check(scene, video=video, png_dir=png_dir, frame_start=first, frame_end=last, every=every or 1,
          resolution=resolution, engine=engine, require_camera=False)  # fmt: skip
    comparison, every, timings = setup_files(
        asf, amc, n_skip=n_skip, methods=methods, layout=layout, frames=frames, resolution=resolution,
        every=every, ground=ground, shadows=shadows, keep_last=keep_last, reductions=reductions,
    )  # fmt: skip
    log(
        f"[render] set-up {timings['setup']:.2f} s (import {timings['import']:.2f}, interpolate "
        f"{timings['interpolate']:.2f}, scene {timings['build']:.2f}); {len(comparison.figures)} figures, "
        f"frames {comparison.frame_start}-{comparison.frame_end} every {every}"
    )
    out = render(scene, video=video, png_dir=png_dir, every=every, resolution=resolution,
                 engine=engine, aa=aa, progress=progress)  # fmt: skip
    timings["render"] = out.seconds
    return out, timings


def run_cli(args) -> int:
    """``cli.py render``: a fresh empty scene, then :func:`render_files`; errors as one line."""
    try:
        bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
        reductions = parse_reductions(getattr(args, "reduce", None))
        methods = args.methods if args.methods is not None else ([] if reductions else ["bezier_slerp"])
        result, timings = render_files(
            args.asf, args.amc, n_skip=args.n_skip, methods=methods, layout=args.layout,
            reductions=reductions,
            video=args.out, png_dir=args.png, frames=parse_frames(args.frames),
            resolution=parse_resolution(args.resolution), every=args.every or None,
            engine=args.engine, ground=args.ground, shadows=args.shadows, progress=args.progress,
            aa=getattr(args, "aa", "fxaa").upper(),
        )  # fmt: skip
    except RenderError as exc:
        print(f"cli.py render: error: {exc}", file=sys.stderr)
        return 2
    where = ", ".join(str(p) for p in (result.video, result.png_dir) if p is not None)
    print(
        f"[render] {len(result.frames)} frames at {result.video_fps:g} fps in {result.seconds:.1f} s "
        f"({result.fps:.1f} frames/s) -> {where}"
    )
    return 0
