"""Comparison videos: figures, layouts, camera, one render pass to MP4 + PNG, and their safety.

Blender tests use the installed extension.  Renders stay small (320×180,
except the legibility test) so the suite stays fast on a 2-core machine; the
MP4 is checked by reading its boxes (avc1 sample entry, track size, sample
count) and decoding frames with Blender's FFmpeg, the PNG frames by decoding
them and looking for every figure's colour away from the edges.  The CLI
tests run ``cli.py render`` in its own process: refusals, signals, a full
disk, the console.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, SAMPLES, run_cli

from mocap_interp.view.media import mp4_video_track, png_size

# --- a hand-made performer (plain bpy) ---------------------------------------------------

BONES = [  # name, parent, head, tail (rest, metres; Z up, facing -Y)
    ("hips", None, (0, 0, 1.0), (0, 0, 1.15)),
    ("spine", "hips", (0, 0, 1.15), (0, 0, 1.45)),
    ("head", "spine", (0, 0, 1.5), (0, 0, 1.72)),
    ("upperarm.L", "spine", (0.18, 0, 1.42), (0.45, 0, 1.42)),
    ("forearm.L", "upperarm.L", (0.45, 0, 1.42), (0.7, 0, 1.42)),
    ("upperarm.R", "spine", (-0.18, 0, 1.42), (-0.45, 0, 1.42)),
    ("forearm.R", "upperarm.R", (-0.45, 0, 1.42), (-0.7, 0, 1.42)),
    ("thigh.L", "hips", (0.1, 0, 1.0), (0.1, 0, 0.52)),
    ("shin.L", "thigh.L", (0.1, 0, 0.52), (0.1, 0, 0.08)),
    ("thigh.R", "hips", (-0.1, 0, 1.0), (-0.1, 0, 0.52)),
    ("shin.R", "thigh.R", (-0.1, 0, 0.52), (-0.1, 0, 0.08)),
]


def make_performer(bpy, compat, name="Performer", frames=48, travel=(1.5, 2.0), phase=0.0):
    """An armature walking ``travel`` metres (x, y) over ``frames`` frames, keyed with foreach_set."""
    data = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, data)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    edit = {}
    for bone, parent, head, tail in BONES:
        eb = data.edit_bones.new(bone)
        eb.head, eb.tail = head, tail
        if parent:
            eb.parent = edit[parent]
            eb.use_connect = False
        edit[bone] = eb
    bpy.ops.object.mode_set(mode="OBJECT")
    action = bpy.data.actions.new(f"{name} walk")
    compat.assign_action(obj, action)
    f = np.arange(frames, dtype=np.float64)
    t = f / max(frames - 1, 1)
    swing = 0.6 * np.sin(2 * math.pi * 2 * t + phase)
    curves = {
        ('pose.bones["hips"].location', 0): travel[0] * t,  # bone-local axes: x, y (up), z
        ('pose.bones["hips"].location', 2): -travel[1] * t,
        ('pose.bones["hips"].location', 1): 0.05 * np.sin(2 * math.pi * 4 * t),
    }
    for bone, sign in (("thigh.L", 1), ("thigh.R", -1), ("upperarm.L", -1), ("upperarm.R", 1)):
        pb = obj.pose.bones[bone]
        pb.rotation_mode = "XYZ"
        curves[(f'pose.bones["{bone}"].rotation_euler', 0)] = sign * swing
    obj.pose.bones["spine"].rotation_mode = "XYZ"
    curves[('pose.bones["spine"].rotation_euler', 1)] = 0.8 * np.sin(2 * math.pi * t + phase)
    for (path, index), values in curves.items():
        fc = compat.new_fcurve(action, path, index=index, group=path.split('"')[1])
        fc.keyframe_points.add(frames)
        fc.keyframe_points.foreach_set("co", np.column_stack([f, values]).astype(np.float32).ravel())
        fc.update()
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = 0, frames - 1
    bpy.context.scene.render.fps = 120
    return obj


# --- images ----------------------------------------------------------------------------


def load_rgb(bpy, path) -> np.ndarray:
    """An image file as ``(H, W, 3)`` floats, row 0 at the top."""
    img = bpy.data.images.load(str(path), check_existing=False)
    try:
        w, h = img.size
        px = np.empty(w * h * 4, dtype=np.float32)
        img.pixels.foreach_get(px)
    finally:
        bpy.data.images.remove(img)
    return px.reshape(h, w, 4)[::-1, :, :3]


def still(bpy, ext, scene, folder, frame, size=None):
    """One frame of the scene's comparison set-up rendered by the job (the comparison's look), as RGB."""
    render = ext.sub("blender.render")
    r = scene.render
    options = render.RenderOptions(
        png_dir=folder, frame_start=frame, frame_end=frame, every=1, progress=False,
        resolution=size or (r.resolution_x, r.resolution_y),
    )  # fmt: skip
    render.render(scene, options)
    return load_rgb(bpy, Path(folder) / f"frame_{frame:04d}.png")


def figure_masks(bpy, ext, scene, proxies, frame, tmp_path, size=None):
    """Per proxy: the pixels that change when it is hidden (the figure, wherever it is drawn)."""
    full = still(bpy, ext, scene, tmp_path / f"all_{frame}", frame, size)
    masks = []
    for i, proxy in enumerate(proxies):
        proxy.hide_render = True
        try:
            without = still(bpy, ext, scene, tmp_path / f"without_{i}_{frame}", frame, size)
        finally:
            proxy.hide_render = False
        masks.append(np.abs(full - without).max(axis=-1) > 0.04)
    return full, masks


def assert_visible(masks, what=""):
    for i, m in enumerate(masks):
        assert m.sum() >= 25, f"figure {i} is not visible {what}"
        edge = np.concatenate([m[0], m[-1], m[:, 0], m[:, -1]])
        assert not edge.any(), f"figure {i} touches the frame edge {what}"


def hue_pixels(rgb, target, tol_deg=20.0, min_sat=0.2) -> np.ndarray:
    """Pixels whose hue is within ``tol_deg`` of the sRGB colour ``target`` (saturated enough)."""

    def hue_sat(c):
        c = np.asarray(c, dtype=np.float64)
        mx, mn = c.max(-1), c.min(-1)
        d = np.where(mx - mn == 0, 1e-9, mx - mn)
        r, g, b = c[..., 0], c[..., 1], c[..., 2]
        h = np.where(mx == r, (g - b) / d % 6, np.where(mx == g, (b - r) / d + 2, (r - g) / d + 4)) * 60
        return h, (mx - mn) / np.maximum(mx, 1e-9)

    h, s = hue_sat(rgb)
    th, _ = hue_sat(np.asarray(target)[None])
    dh = np.abs((h - th[0] + 180) % 360 - 180)
    return (dh <= tol_deg) & (s >= min_sat)


# --- placement, camera (hand-made performers) ------------------------------------------------


def _two_performers(bpy, ext, layout, frames=48):
    compat, figures, cmp = (
        ext.sub("blender.compat"),
        ext.sub("blender.figures"),
        ext.sub("blender.comparison"),
    )
    a = make_performer(bpy, compat, "Capture", frames=frames)
    b = make_performer(bpy, compat, "Method", frames=frames, phase=0.7)
    figs = [
        figures.Figure(a, "Input"),
        figures.Figure(b, "SLERP N=10", "SLERP", frozenset(range(0, frames, 11))),
    ]
    return cmp.arrange(figs, layout)


def test_arrange_side_by_side_and_superimposed(blender):
    bpy, ext = blender
    cmp = ext.sub("blender.comparison")
    figs = _two_performers(bpy, ext, "side")
    width = cmp.skeleton_width(figs[0].armature)
    assert width == pytest.approx(1.4, abs=0.01)  # hand span of the rest pose
    assert tuple(figs[1].armature.delta_location) == pytest.approx((1.5 * width, 0, 0))
    assert [f.alpha for f in figs] == [1.0, 1.0]
    found, layout = cmp.figures_from_scene(bpy.context.scene)
    assert layout == "SIDE" and [f.label for f in found] == ["Input", "SLERP N=10"]
    assert found[1].keys == frozenset(range(0, 48, 11)) and found[1].method == "SLERP"

    figs = cmp.arrange(figs, "superimposed")
    assert tuple(figs[1].armature.delta_location) == (0, 0, 0)
    assert 0 < figs[0].alpha < 1 and figs[1].alpha == 1.0  # a ghost of the input, the methods opaque
    with pytest.raises(ValueError, match="at most 6"):
        cmp.arrange(figs * 4, "side")
    with pytest.raises(ValueError, match="unknown layout"):
        cmp.arrange(figs, "diagonal")


def test_proxy_follows_the_pose(blender):
    bpy, ext = blender
    figures = ext.sub("blender.figures")
    (f, _) = _two_performers(bpy, ext, "side")
    proxy = figures.build_proxy(f)
    assert len(proxy.data.vertices) == 6 * len(f.armature.data.bones)
    assert {g.name for g in proxy.vertex_groups} == {b.name for b in f.armature.data.bones}
    scene = bpy.context.scene
    for frame in (0, 30):
        scene.frame_set(frame)
        deps = bpy.context.evaluated_depsgraph_get()
        mesh = proxy.evaluated_get(deps).to_mesh()
        tip = np.array(mesh.vertices[6 * 8 + 5].co)  # tail vertex of shin.L
        proxy.evaluated_get(deps).to_mesh_clear()
        world = np.array(proxy.matrix_world) @ np.append(tip, 1.0)
        expected = np.array(f.armature.matrix_world) @ np.append(
            np.array(f.armature.pose.bones["shin.L"].tail), 1
        )
        assert world[:3] == pytest.approx(expected[:3], abs=1e-4)


def _rendered_armatures(bpy, figs, layout):
    """The armatures the proxies follow: the figures' own (superimposed) or their cell copies (side)."""
    if layout == "side":
        return [bpy.data.objects[f.armature.name + ".cell"] for f in figs]
    return [f.armature for f in figs]


@pytest.mark.parametrize("layout", ["superimposed", "side"])
def test_camera_keeps_every_figure_in_frame(blender, layout):
    bpy, ext = blender
    cmp, cam_mod = ext.sub("blender.comparison"), ext.sub("blender.camera")
    figs = _two_performers(bpy, ext, layout, frames=96)
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 320, 180
    c = cmp.build_scene(scene, figs, layout, every=4)
    assert scene.camera is None  # the scene's own camera: the render job sets its own for its duration
    scene.camera = c.camera  # (world_to_camera_view looks through the scene camera)
    arms = _rendered_armatures(bpy, figs, layout)
    for frame in range(0, 96):  # every frame, not only the camera's samples
        scene.frame_set(frame)
        points = []
        for arm in arms:
            m = np.array(arm.matrix_world)
            for pb in arm.pose.bones:
                for p in (pb.head, pb.tail):
                    points.append((m @ np.append(np.array(p), 1.0))[:3])
        view = cam_mod.in_view(scene, c.camera, points)
        assert (view[:, 2] > 0).all()
        assert view[:, :2].min() > 0.02 and view[:, :2].max() < 0.98, (frame, view[:, :2].min(), view.max())
        if layout == "side":  # each figure inside its own cell
            per = len(points) // len(arms)
            for i, (x0, y0, x1, y1) in enumerate(c.cells):
                v = view[i * per : (i + 1) * per]
                assert v[:, 0].min() > x0 and v[:, 0].max() < x1, (frame, i)
                assert 1 - v[:, 1].max() > y0 and 1 - v[:, 1].min() < y1, (frame, i)


def test_key_marks_follow_the_kept_keys(blender):
    bpy, ext = blender
    cmp = ext.sub("blender.comparison")
    on = cmp.key_windows({10, 20}, 0, 30, hold=2)
    assert np.flatnonzero(on).tolist() == [8, 9, 10, 11, 12, 18, 19, 20, 21, 22]
    figs = _two_performers(bpy, ext, "side")
    c = cmp.build_scene(bpy.context.scene, figs, "side", every=4)
    assert len(c.marks) == 1  # the input has no keys
    dot = c.marks[0]
    scene = bpy.context.scene
    shown = []
    for frame in range(0, 48, 4):  # the rendered frames
        scene.frame_set(frame)
        shown.append(not dot.hide_render)
    keys, hold = range(0, 48, 11), cmp.key_hold(4, 120)
    assert hold == 6  # ±0.05 s at 120 fps
    assert shown == [any(abs(f - k) <= hold for k in keys) for f in range(0, 48, 4)]
    assert cmp.key_hold(16, 120) == 8  # never shorter than the render step


# --- rendering -----------------------------------------------------------------------------


def render_clip(bpy, ext, layout="superimposed", methods=("bezier_slerp",), *, video=None, png_dir=None,
                frames=None, every=4, size=(320, 180), reductions=(), asf=None, amc=None):  # fmt: skip
    """``cli.py render``'s two steps in this Blender: the set-up of a clip, then the render."""
    render = ext.sub("blender.render")
    setup = render.SetupOptions(
        asf or SAMPLES / "sample.asf", amc or SAMPLES / "sample.amc", n_skip=40, methods=list(methods),
        layout=layout, reductions=list(reductions), frames=frames, every=every, resolution=size,
    )  # fmt: skip
    _, every, _ = render.setup_files(setup)
    options = render.RenderOptions(video=video, png_dir=png_dir, every=every, resolution=size, progress=False)
    return render.render(bpy.context.scene, options)


def check_render(bpy, ext, result, *, frames, size, tmp_path, check_frames, covered_input=False):
    """The MP4 holds the PNG frames; each figure is in frame, in its own colour (``covered_input``: the
    superimposed input's ghost may lie wholly under a result that matches it)."""
    info = mp4_video_track(result.video)
    assert info["codec"] == "avc1", info
    assert (info["width"], info["height"]) == size and info["entry_size"] == size
    assert info["samples"] == frames
    assert not [p for p in result.video.parent.iterdir() if p.name.startswith(".")]
    cmp = ext.sub("blender.comparison")
    figs, _ = cmp.figures_from_scene(bpy.context.scene)
    proxies = [bpy.data.objects[f.armature.name + ".proxy"] for f in figs]
    scene = bpy.context.scene
    palette = ext.sub("view.palette")
    render = ext.sub("blender.render")
    for frame in check_frames:
        png = load_rgb(bpy, result.png_dir / f"frame_{frame:04d}.png")
        assert png.shape == (size[1], size[0], 3)
        decoded = tmp_path / f"decoded_{frame}.png"
        render.video_frame(result.video, result.frames.index(frame), decoded)
        assert np.abs(load_rgb(bpy, decoded) - png).mean() < 0.01  # the video is made of these frames
        full, masks = figure_masks(bpy, ext, scene, proxies, frame, tmp_path, size)
        assert np.abs(full - png).max() < 0.02  # the PNG frame is what the set-up renders
        shown = [m for f, m in zip(figs, masks, strict=True) if f.method is not None or not covered_input]
        assert_visible(shown, f"on frame {frame}")
        for f, m in zip(figs, masks, strict=True):
            if f.method is not None:  # its own colour is there, inside its figure
                assert (hue_pixels(png, palette.color(f.method)) & m).sum() >= 10, (frame, f.label)


@pytest.mark.parametrize("layout", ["superimposed", "side"])
def test_render_embedded_sample(blender, layout, tmp_path):
    bpy, ext = blender
    result = render_clip(
        bpy,
        ext,
        layout,
        video=tmp_path / "out" / f"{layout}.mp4",
        png_dir=tmp_path / "png",
        frames=(101, 196),
    )
    assert result.frames == list(range(101, 197, 4)) and len(result.frames) == 24
    assert result.video_fps == 30
    check_render(
        bpy, ext, result, frames=24, size=(320, 180), tmp_path=tmp_path, check_frames=(101, 145, 193)
    )


def _co(fcurve) -> np.ndarray:
    co = np.empty(2 * len(fcurve.keyframe_points), dtype=np.float32)
    fcurve.keyframe_points.foreach_get("co", co)
    return co


def _figure_state(bpy, ext):
    """What a comparison set-up is made of, per armature: action, tags, copy, place, colours, keys."""
    out = {}
    tagged = (o for o in bpy.context.scene.objects if o.type == "ARMATURE" and "mocap_comparison" in o)
    for obj in sorted(tagged, key=lambda o: o.name):
        action = obj.animation_data.action
        tags = {k: (v.to_dict() if hasattr(v, "to_dict") else v.to_list() if hasattr(v, "to_list") else v)
                for k, v in action.items() if k.startswith("mocap_")}  # fmt: skip
        pb = obj.pose.bones[-1]
        curves = ext.sub("blender.compat").fcurves(action)
        out[obj.name] = dict(
            action=action.name, tags=tags, keys=sorted(obj.get("mocap_keys", [])),
            source_object=obj.get("mocap_source_object"), data=obj.data.name,
            figure=obj["mocap_comparison"].to_dict(), delta=tuple(round(v, 6) for v in obj.delta_location),
            color=tuple(round(v, 6) for v in obj.color), in_front=obj.show_in_front,
            bone_color=(pb.color.palette, tuple(round(v, 6) for v in pb.color.custom.normal)),
            curves=sorted((c.data_path, c.array_index, _co(c).tobytes()) for c in curves),
        )  # fmt: skip
    return out


@pytest.mark.parametrize("layout", ["superimposed", "side"])
def test_setup_files_is_the_panel_set_up(blender, layout):
    """``cli.py render``'s set-up is what Import + Resample & Interpolate (panel) make, for the render."""
    bpy, ext = blender
    render, cmp = ext.sub("blender.render"), ext.sub("blender.comparison")
    asf, amc = SAMPLES / "sample.asf", SAMPLES / "sample.amc"
    methods = ["SLERP", "BEZIER_SLERP"]
    comparison, _, _ = render.setup_files(
        render.SetupOptions(
            asf,
            amc,
            n_skip=20,
            methods=[m.lower() for m in methods],
            layout=layout,
            frames=(101, 140),
            resolution=(160, 90),
            ground=False,
        )
    )
    cli = _figure_state(bpy, ext)
    cli_figures = [(f.armature.name, f.label, f.method, f.keys) for f in comparison.figures]
    source = comparison.figures[0].armature.animation_data.action.name
    assert [f.method for f in comparison.figures] == [None, *methods]
    assert [f.armature.name for f in comparison.figures[1:]] == [f"{source}.{m}.N20" for m in methods]
    for f in comparison.figures[1:]:
        assert f.armature.animation_data.action.name == f.armature.name
        assert f.keys and min(f.keys) == 1 and max(f.keys) > 140  # the whole clip's keys, tagged
    assert not any(a.name.endswith(".bezier_slerp.N20") for a in bpy.data.actions)  # one naming scheme

    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    assert bpy.ops.import_anim.asf(filepath=str(asf), files=[{"name": asf.name}, {"name": amc.name}],
                                   directory=str(SAMPLES), frame_start=1) == {"FINISHED"}  # fmt: skip
    capture = bpy.context.view_layer.objects.active
    compare = "SIDE_BY_SIDE" if layout == "side" else "SUPERIMPOSED"
    for method in methods:
        bpy.context.view_layer.objects.active = capture
        assert bpy.ops.anim.mocap_resample(n_skip=20, method=method, compare=compare) == {"FINISHED"}
    assert _figure_state(bpy, ext) == cli
    figs, found_layout = cmp.figures_from_scene(bpy.context.scene)
    assert found_layout == cmp.normalize_layout(layout)
    assert [(f.armature.name, f.label, f.method, f.keys) for f in figs] == cli_figures


def test_render_martial_arts(blender, martial_arts, tmp_path):
    bpy, ext = blender
    asf, amc = martial_arts
    result = render_clip(
        bpy, ext, "side", ["bezier_slerp", "slerp"], video=tmp_path / "ma.mp4", png_dir=tmp_path / "png",
        frames=(600, 648), every=2, asf=asf, amc=amc,
    )  # fmt: skip
    assert len(result.frames) == 25 and result.video_fps == 60
    check_render(
        bpy, ext, result, frames=25, size=(320, 180), tmp_path=tmp_path, check_frames=(600, 624, 648)
    )


def test_operator_renders_the_scene_set_up(blender, tmp_path):
    bpy, ext = blender
    _two_performers(bpy, ext, "superimposed", frames=16)
    out = tmp_path / "op.mp4"
    result = bpy.ops.anim.mocap_render_comparison(
        filepath=str(out), every=2, resolution_x=160, resolution_y=90, shadows=False
    )
    assert result == {"FINISHED"}
    info = mp4_video_track(out)
    assert info["codec"] == "avc1" and (info["width"], info["height"]) == (160, 90) and info["samples"] == 8
    assert bpy.context.scene.render.resolution_x != 160  # the scene's own settings are back


def test_bad_cases_fail_before_rendering(blender, tmp_path, monkeypatch):
    bpy, ext = blender
    render, cmp = ext.sub("blender.render"), ext.sub("blender.comparison")
    figs = _two_performers(bpy, ext, "side", frames=16)
    scene = bpy.context.scene
    cmp.build_scene(scene, figs, "side", every=2)
    rendered = []
    monkeypatch.setattr(render, "_render_frame", lambda s, path: rendered.append(path))
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "frame_0001.png").write_bytes(b"the user's frame")
    cases = {
        "cannot create the output folder": dict(video=blocker / "sub" / "v.mp4"),
        "not writable": dict(video=Path("/proc/v.mp4")),
        "must be an .mp4": dict(video=tmp_path / "v.avi"),
        "empty frame range": dict(video=tmp_path / "v.mp4", frame_start=10, frame_end=5),
        "nothing to render": dict(),
        "unknown render engine": dict(video=tmp_path / "v.mp4", engine="POVRAY"),
        "is the video file": dict(video=tmp_path / "v.mp4", png_dir=tmp_path / "v.mp4"),
        "is a file": dict(png_dir=blocker),
        r"frame_0001.png: exists": dict(png_dir=tmp_path / "old", overwrite=False),
        "is a directory": dict(video=tmp_path / "old.mp4"),
    }
    (tmp_path / "old.mp4").mkdir()
    for message, kwargs in cases.items():
        with pytest.raises(render.RenderError, match=message):
            render.render(scene, render.RenderOptions(resolution=(64, 36), progress=False, **kwargs))
    with pytest.raises(render.RenderError, match="unknown method"):
        render.setup_files(
            render.SetupOptions(SAMPLES / "sample.asf", SAMPLES / "sample.amc", methods=["cubic_euler"])
        )
    monkeypatch.setattr(ext.sub("blender.compat"), "has_ffmpeg", lambda: False)
    with pytest.raises(render.RenderError, match="no FFmpeg"):
        render.render(scene, render.RenderOptions(video=tmp_path / "v.mp4", resolution=(64, 36)))
    assert rendered == [] and (tmp_path / "old" / "frame_0001.png").read_bytes() == b"the user's frame"


def test_interrupted_render_leaves_no_file(blender, tmp_path, monkeypatch):
    bpy, ext = blender
    render, cmp = ext.sub("blender.render"), ext.sub("blender.comparison")
    figs = _two_performers(bpy, ext, "side", frames=16)
    scene = bpy.context.scene
    cmp.build_scene(scene, figs, "side", every=2)
    calls = []

    def interrupted(s, path):
        calls.append(path)
        if len(calls) == 3:
            Path(path).write_bytes(b"half a frame")
            raise KeyboardInterrupt
        real(s, path)

    real = render._render_frame
    monkeypatch.setattr(render, "_render_frame", interrupted)
    out = tmp_path / "v.mp4"
    out.write_bytes(b"the old video")
    (tmp_path / ".mocap_interp-partial-999999999").mkdir()  # left by a killed render
    with pytest.raises(KeyboardInterrupt):
        render.render(scene, render.RenderOptions(video=out, png_dir=tmp_path / "png", resolution=(64, 36)))
    assert out.read_bytes() == b"the old video"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"]  # (the PNG folder it made: gone too)
    assert scene.frame_step == 1 and scene.render.resolution_x == 1920 and scene.camera is None


def test_rebuilding_the_set_up_leaves_nothing_behind(blender):
    bpy, ext = blender
    cmp = ext.sub("blender.comparison")
    figs = _two_performers(bpy, ext, "side", frames=16)
    scene = bpy.context.scene
    cmp.build_scene(scene, figs, "side", every=2, title="clip  N = 10")
    counts = [len(c) for c in (bpy.data.objects, bpy.data.meshes, bpy.data.curves, bpy.data.actions)]
    cmp.build_scene(scene, figs, "side", every=2, title="clip  N = 10")
    assert [len(c) for c in (bpy.data.objects, bpy.data.meshes, bpy.data.curves, bpy.data.actions)] == counts
    helpers = {o.name for o in bpy.data.collections[ext.sub("blender.figures").COLLECTION].objects}
    expected = {"Capture.proxy", "Method.proxy", "Comparison camera", "Ground 0", "Key mark 1", "Title"}
    assert helpers >= expected


def test_operator_renders_the_resample_set_up(blender, tmp_path):
    """Import → Resample & Interpolate (side by side, two methods) → Render Comparison Video."""
    bpy, ext = blender
    asf, amc = SAMPLES / "sample.asf", SAMPLES / "sample.amc"
    assert bpy.ops.import_anim.asf(filepath=str(asf), files=[{"name": asf.name}, {"name": amc.name}],
                                   directory=str(SAMPLES)) == {"FINISHED"}  # fmt: skip
    source = bpy.context.view_layer.objects.active
    for method in ("SLERP", "BEZIER_SLERP"):
        bpy.context.view_layer.objects.active = source
        assert bpy.ops.anim.mocap_resample(n_skip=20, method=method, compare="SIDE_BY_SIDE") == {"FINISHED"}
    cmp = ext.sub("blender.comparison")
    figs, layout = cmp.figures_from_scene(bpy.context.scene)
    assert layout == "SIDE" and [f.method for f in figs] == [None, "SLERP", "BEZIER_SLERP"]
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 100, 115
    out = tmp_path / "resampled.mp4"
    assert bpy.ops.anim.mocap_render_comparison(
        filepath=str(out), every=4, resolution_x=160, resolution_y=90, png=True
    ) == {"FINISHED"}  # fmt: skip
    info = mp4_video_track(out)
    assert info["codec"] == "avc1" and info["samples"] == 4
    assert sorted(p.name for p in (tmp_path / "resampled").iterdir()) == [
        f"frame_{f:04d}.png" for f in (100, 104, 108, 112)
    ]


# --- side effects, legibility, the modal job ------------------------------------------------


def _settings(bpy, scene) -> dict:
    """What a render must leave as the user had it."""
    r, shading = scene.render, scene.display.shading
    return dict(
        camera=scene.camera.name if scene.camera else None, engine=r.engine,
        size=(r.resolution_x, r.resolution_y), pct=r.resolution_percentage,
        range=(scene.frame_start, scene.frame_end, scene.frame_step),
        current=scene.frame_current, fps=(r.fps, r.fps_base), filepath=r.filepath,
        fmt=r.image_settings.file_format, stamp=r.use_stamp, view=scene.view_settings.view_transform,
        world=(scene.world.name, tuple(scene.world.color)) if scene.world else None,
        shading=(shading.light, shading.color_type, shading.show_shadows, shading.show_object_outline),
        hidden=sorted(o.name for o in scene.objects if o.hide_render),
    )  # fmt: skip


def test_only_the_comparison_renders_and_the_scene_is_left_as_it_was(blender, tmp_path):
    """The default scene's Cube stands where the figure is: absent from the frame, back afterwards."""
    bpy, ext = blender
    render, cmp = ext.sub("blender.render"), ext.sub("blender.comparison")
    bpy.ops.wm.read_homefile(use_factory_startup=True)  # Cube, Light, Camera
    scene = bpy.context.scene
    scene.render.engine = "BLENDER_WORKBENCH"  # the user's own renders (factory EEVEE compiles for a minute)
    scene.render.resolution_x, scene.render.resolution_y = 160, 90
    cube = bpy.data.objects["Cube"]
    figs = _two_performers(bpy, ext, "superimposed", frames=16)
    cube.location = figs[0].armature.matrix_world @ figs[0].armature.pose.bones["spine"].head
    cmp.build_scene(scene, figs, "superimposed", every=2)
    before = _settings(bpy, scene)
    assert before["camera"] == "Camera" and not before["hidden"]

    with_cube = still(bpy, ext, scene, tmp_path / "with", 4, (160, 90))
    assert _settings(bpy, scene) == before and not cube.hide_render
    cube.hide_render = True
    without = still(bpy, ext, scene, tmp_path / "without", 4, (160, 90))
    cube.hide_render = False
    assert np.abs(with_cube - without).max() < 0.01  # the Cube is not in the comparison frame

    def users_render(name):  # F12 through the user's camera, with the user's settings
        scene.render.filepath = str(tmp_path / name)
        scene.render.image_settings.file_format = "PNG"
        bpy.ops.render.render(write_still=True)
        return load_rgb(bpy, tmp_path / f"{name}.png")

    shown = users_render("users")
    cube.hide_render = True
    assert np.abs(shown - users_render("users_no_cube")).max() > 0.2  # the Cube is back in the user's render
    cube.hide_render = False
    helpers = bpy.data.collections[ext.sub("blender.figures").COLLECTION]
    for obj in list(helpers.objects):
        obj.hide_render = True
    assert np.abs(users_render("users_no_helpers") - shown).max() < 0.01  # the helpers stay out of it
    for obj in list(helpers.objects):
        obj.hide_render = False
    assert "Camera" not in helpers.objects and cube.name not in helpers.objects
    render.render(scene, render.RenderOptions(png_dir=tmp_path / "gone", every=8, resolution=(64, 36),
                                              progress=False, keep_setup=False))  # fmt: skip
    assert fig_collection_gone(bpy, ext) and _settings(bpy, scene)["camera"] == "Camera"


def fig_collection_gone(bpy, ext) -> bool:
    name = ext.sub("blender.figures").COLLECTION
    coll = bpy.data.collections.get(name)
    return (coll is None or not coll.objects) and not [
        o for o in bpy.data.objects if o.name.endswith(".proxy")
    ]


def _mask_box(mask):
    """Bounding box of a mask's solid parts (eroded once: stray specks of a pixel or two are gone)."""
    mask = mask & np.roll(mask, 1, 0) & np.roll(mask, -1, 0) & np.roll(mask, 1, 1) & np.roll(mask, -1, 1)
    rows, cols = np.flatnonzero(mask.any(1)), np.flatnonzero(mask.any(0))
    return cols[0], rows[0], cols[-1], rows[-1]  # x0, y0, x1, y1 (pixels, y down)


def test_six_figures_side_by_side_are_legible(blender, tmp_path):
    """1280x720 / 960x540, six figures: each ≥ 35 % of the frame height, its label above it in its cell."""
    bpy, ext = blender
    methods = ["linear_euler", "bezier_euler", "slerp", "bezier_slerp", "cubic_quat"]
    size = (960, 540)
    render = ext.sub("blender.render")
    comparison, _, _ = render.setup_files(
        render.SetupOptions(
            SAMPLES / "sample.asf",
            SAMPLES / "sample.amc",
            n_skip=20,
            methods=methods,
            layout="side",
            frames=(200, 280),
            resolution=size,
        )  # fmt: skip
    )
    scene = bpy.context.scene
    assert len(comparison.figures) == 6 and len(comparison.cells) == 6
    full, masks = figure_masks(bpy, ext, scene, comparison.proxies, 238, tmp_path, size)
    _, label_masks = figure_masks(bpy, ext, scene, comparison.labels[:6], 238, tmp_path / "l", size)
    w, h = size
    for i, (fm, lm, cell) in enumerate(zip(masks, label_masks, comparison.cells, strict=True)):
        cx0, cy0, cx1, cy1 = (round(cell[0] * w), round(cell[1] * h), round(cell[2] * w), round(cell[3] * h))
        inside = np.zeros_like(fm)
        inside[cy0:cy1, cx0:cx1] = True
        for m in (fm, lm):  # (a speck of anti-aliasing elsewhere may differ between two renders)
            assert (m & ~inside).sum() <= 0.1 * m.sum(), (i, "leaves its cell")
        fx0, fy0, fx1, fy1 = _mask_box(fm & inside)
        lx0, ly0, lx1, ly1 = _mask_box(lm & inside)
        assert (fy1 - fy0) >= 0.35 * h, (i, fy1 - fy0)  # the figure is large
        assert ly1 < fy0, (i, "label not above its figure")
        assert ly1 - ly0 >= 16, (i, "label too small to read at 960x540")  # cap height + descender
        assert not (fm & lm).any()
    legend = bpy.data.objects["Key legend"]
    _, (legend_mask,) = figure_masks(bpy, ext, scene, [legend], 238, tmp_path / "k", size)
    assert legend_mask.sum() > 100  # the key dots are explained on screen


def test_superimposed_methods_keep_their_colours(blender, tmp_path):
    bpy, ext = blender
    render, palette = ext.sub("blender.render"), ext.sub("view.palette")
    methods = ["slerp", "bezier_euler", "catmull_rom_quat"]
    comparison, _, _ = render.setup_files(
        render.SetupOptions(
            SAMPLES / "sample.asf",
            SAMPLES / "sample.amc",
            n_skip=20,
            methods=methods,
            frames=(200, 280),
            resolution=(640, 360),
        )  # fmt: skip
    )
    scene = bpy.context.scene
    full, masks = figure_masks(bpy, ext, scene, comparison.proxies, 238, tmp_path, (640, 360))
    figures = np.any(masks, axis=0)
    for m in methods:  # each method's own hue shows inside the figures (not one blend of them all)
        assert (hue_pixels(full, palette.color(m), tol_deg=12) & figures).sum() >= 40, m
    _, labels = figure_masks(bpy, ext, scene, comparison.labels[:4], 238, tmp_path / "l", (640, 360))
    assert not (np.any(labels, axis=0) & figures).any()  # the legend stays clear of the figures


def test_the_job_steps_frame_by_frame_and_cancels(blender, tmp_path):
    """The operator's timer steps :class:`RenderJob`; Esc aborts it: old video intact, nothing left."""
    bpy, ext = blender
    render, cmp = ext.sub("blender.render"), ext.sub("blender.comparison")
    figs = _two_performers(bpy, ext, "side", frames=16)
    scene = bpy.context.scene
    cmp.build_scene(scene, figs, "side", every=2)
    out = tmp_path / "v.mp4"
    out.write_bytes(b"the old video")
    options = render.RenderOptions(video=out, every=2, resolution=(64, 36), progress=False)
    before = _settings(bpy, scene)
    job = render.RenderJob(scene, options)
    job.start()
    assert job.step() and job.step() and job.done == 2 and job.total == 8
    assert len(list(job.frames_dir.glob("frame_*.png"))) == 2
    assert scene.camera.name == "Comparison camera"  # the job's look, for its duration
    job.abort()
    assert out.read_bytes() == b"the old video" and sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"]
    assert _settings(bpy, scene) == before

    job = render.RenderJob(scene, options)
    job.start()
    steps = 1
    while job.step():
        steps += 1
    result = job.finish()
    assert steps == 8 and mp4_video_track(out)["samples"] == 8 and result.frames == list(range(0, 16, 2))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"] and _settings(bpy, scene) == before


# --- cli.py render -----------------------------------------------------------------------------

RENDER = ("render", "--asf", SAMPLES / "sample.asf", "--amc", SAMPLES / "sample.amc", "-N", 20)


def _interruptible() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # as a terminal delivers it (a background job ignores it)


def _partials(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".mocap_interp-partial-"))


def test_cli_render_refuses_before_the_work(tmp_path):
    frames = tmp_path / "frames"
    frames.mkdir()
    (frames / "frame_0001.png").write_bytes(b"the user's frame")
    video = tmp_path / "v.mp4"
    cases = [
        (["--png", frames], "frame_0001.png: exists"),
        (["--out", video, "--png", video], "is the video file"),
        ([], "nothing to render"),
        (["--out", video, "--reduce", "poses:2"], "expected MODE:RATIO"),
        (["--out", video, "--methods", "all", "--layout", "side"], "at most 6 figures"),
        (["--out", SAMPLES / "sample.amc"], "must be an .mp4"),
    ]
    for extra, message in cases:
        r = run_cli(*RENDER, *extra, check=False)
        assert r.returncode == 2, (extra, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("cli.py render: error: ") and message in lines[0], (
            lines
        )
    assert (frames / "frame_0001.png").read_bytes() == b"the user's frame" and not video.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frames"]


def test_cli_render_all_methods_one_pass_quiet_console(tmp_path):
    """``--methods all``; PNG + MP4 from one pass; the console: the progress bar, not Blender's chatter."""
    video, frames = tmp_path / "all.mp4", tmp_path / "frames"
    r = run_cli(*RENDER, "--methods", "all", "--frames", "101-116", "--every", 4, "--resolution", "64x36",
                "--out", video, "--png", frames)  # fmt: skip
    assert "8 figures" in r.stdout and "4 frames at 30 fps" in r.stdout
    assert mp4_video_track(video)["samples"] == 4
    assert [png_size(frames / f"frame_{f:04d}.png") for f in (101, 105, 109, 113)] == [(64, 36)] * 4
    noise = [line for line in (r.stdout + r.stderr).splitlines() if "EGL" in line or "Saved:" in line
             or "Video append" in line or "Fra:" in line]  # fmt: skip
    assert noise == [] and "render [##############################] 4/4 frames" in r.stderr
    r = run_cli(*RENDER, "--frames", "101-104", "--every", 4, "--resolution", "64x36", "--png", frames,
                "--overwrite")  # fmt: skip
    assert png_size(frames / "frame_0101.png") == (64, 36)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL], ids=["INT", "TERM", "KILL"])
def test_cli_render_signal_keeps_the_old_video(tmp_path, sig):
    """A signal mid-render: the old video intact; 130 / 143 and nothing left, or (SIGKILL) a hidden
    partial folder that the next render into the folder removes."""
    video = tmp_path / "v.mp4"
    video.write_bytes(b"the old video")
    command = [sys.executable, str(ROOT / "cli.py"), *map(str, RENDER), "--frames", "1-400", "--every", "2",
               "--resolution", "160x90", "--out", str(video)]  # fmt: skip
    p = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=_interruptible)  # fmt: skip
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and p.poll() is None:
        partial = _partials(tmp_path)
        if partial and len(list((tmp_path / partial[0]).glob("frame_*.png"))) >= 3:
            break
        time.sleep(0.1)
    assert p.poll() is None, p.communicate()
    os.kill(p.pid, sig)
    _, err = p.communicate(timeout=60)
    assert video.read_bytes() == b"the old video"
    if sig == signal.SIGKILL:
        assert _partials(tmp_path) == [f".mocap_interp-partial-{p.pid}"]
        run_cli(*RENDER, "--frames", "1-4", "--every", 4, "--resolution", "64x36", "--out", video)
        assert mp4_video_track(video)["samples"] == 1
    else:
        assert p.returncode == {signal.SIGINT: 130, signal.SIGTERM: 143}[sig], err
        assert "Traceback" not in err and "Error in bpy.app.handlers" not in err
    assert _partials(tmp_path) == []


def test_cli_render_full_disk_keeps_the_old_files(full_disk):
    video = full_disk / "v.mp4"
    video.write_bytes(b"the old video")
    for extra in (["--out", video], ["--png", full_disk / "png"]):
        r = run_cli(
            *RENDER, "--frames", "101-300", "--every", 2, "--resolution", "320x180", *extra, check=False
        )
        assert r.returncode == 1, r.stderr
        lines = r.stderr.strip().splitlines()
        assert lines[-1].startswith("cli.py render: error: ") and "not written completely" in lines[-1], lines
        assert video.read_bytes() == b"the old video" and sorted(p.name for p in full_disk.iterdir()) == [
            "v.mp4"
        ]


def test_operator_full_disk_keeps_the_old_video(blender, full_disk):
    bpy, ext = blender
    _two_performers(bpy, ext, "side", frames=48)
    video = full_disk / "v.mp4"
    video.write_bytes(b"the old video")
    with pytest.raises(RuntimeError, match="not written completely"):  # the operator's ERROR report
        bpy.ops.anim.mocap_render_comparison(filepath=str(video), every=1, resolution_x=320, resolution_y=180)
    assert video.read_bytes() == b"the old video" and sorted(p.name for p in full_disk.iterdir()) == ["v.mp4"]
    assert bpy.context.scene.camera is None and bpy.context.scene.render.resolution_x == 1920


def test_render_with_a_reduced_figure(blender, tmp_path):
    bpy, ext = blender
    result = render_clip(
        bpy, ext, "superimposed", [], reductions=[("POSES", 0.05)], video=tmp_path / "reduced.mp4",
        png_dir=tmp_path / "png", frames=(101, 149), every=8,
    )  # fmt: skip
    figs, _ = ext.sub("blender.comparison").figures_from_scene(bpy.context.scene)
    assert [f.method for f in figs] == [None, "reduce_poses"]
    assert figs[1].label.startswith("Reduced POSES ") and figs[1].label.endswith(" %")
    action = figs[1].armature.animation_data.action
    assert action.name.startswith("sample.reduced.POSES.") and action["mocap_reduce_mode"] == "POSES"
    check_render(
        bpy,
        ext,
        result,
        frames=7,
        size=(320, 180),
        tmp_path=tmp_path,
        check_frames=(101, 149),
        covered_input=True,
    )
