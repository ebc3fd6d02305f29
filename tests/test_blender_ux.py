"""A Blender user's first hour (issue 20): motions never lost, real-speed playback, whole-motion export,
visible keys, Reduce Keys on what plays; on the installed extension."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from conftest import MOCAP, need_shared
from test_import import FK_TOL, armature, fk_error, import_files

RUN_ASF, RUN_AMC = "09-run.asf", "09_06-run.amc"
WALK_AMC = "07_05-walk.amc"


def shared(name):
    return need_shared(MOCAP / name)


def heads(bpy, obj, frames) -> np.ndarray:
    """World positions ``(F, B, 3)`` of every pose bone's head and tail, as Blender poses them."""
    scene = bpy.context.scene
    mw = obj.matrix_world
    out = []
    for f in frames:
        scene.frame_set(int(f))
        out.append([[*(mw @ pb.head), *(mw @ pb.tail)] for pb in obj.pose.bones])
    return np.array(out).reshape(len(frames), -1, 3)


# --- 1. importing never loses a motion ------------------------------------------------------


def test_motions_survive_save_and_reopen_and_switch(blender, tmp_path):
    bpy, _ = blender
    assert import_files(bpy, shared(RUN_ASF), shared(RUN_AMC)) == {"FINISHED"}
    assert bpy.ops.import_anim.amc(filepath=str(shared(WALK_AMC))) == {"FINISHED"}
    obj = armature(bpy)
    assert obj.animation_data.action.name == "07_05-walk"
    blend = tmp_path / "two.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    obj = armature(bpy)
    assert {a.name for a in bpy.data.actions} == {"09_06-run", "07_05-walk"}
    bpy.context.view_layer.objects.active = obj
    scene = bpy.context.scene
    assert (scene.frame_start, scene.frame_end) == (1, 517)
    walk = heads(bpy, obj, [60])
    assert bpy.ops.anim.mocap_play_motion(action="09_06-run") == {"FINISHED"}
    assert obj.animation_data.action.name == "09_06-run"
    assert (scene.frame_start, scene.frame_end) == (1, 141)  # the range follows the motion
    assert np.abs(heads(bpy, obj, [60]) - walk).max() > 0.05  # another pose
    assert fk_error(bpy, obj, shared(RUN_ASF), shared(RUN_AMC), step=20) < FK_TOL  # the run's own
    # the list the panel shows: both motions; clicking a row (the list's index) switches back
    motions = ext_motions(bpy)
    assert [a.name for a in motions(obj)] == ["07_05-walk", "09_06-run"]
    obj.mocap_motion_index = bpy.data.actions.find("07_05-walk")
    assert obj.animation_data.action.name == "07_05-walk"
    assert obj.mocap_motion_index == bpy.data.actions.find("07_05-walk")
    assert np.abs(heads(bpy, obj, [60]) - walk).max() < 1e-6


def ext_motions(bpy):
    import importlib

    return importlib.import_module("bl_ext.user_default.mocap_interp.blender.import_asf_amc").motions


def test_several_files_and_a_folder_one_action_each(blender, tmp_path):
    bpy, _ = blender
    folder = tmp_path / "clips"
    folder.mkdir()
    for name in (RUN_ASF, RUN_AMC, WALK_AMC):
        shutil.copy(shared(name), folder / name)
    shutil.copy(shared(RUN_AMC), folder / "09_07-run.amc")
    assert import_files(bpy, folder / RUN_ASF) == {"FINISHED"}
    obj = armature(bpy)
    files = [{"name": n} for n in (RUN_AMC, WALK_AMC)]
    assert bpy.ops.import_anim.amc(filepath=str(folder / RUN_AMC), directory=str(folder), files=files) == {
        "FINISHED"
    }
    assert {a.name for a in bpy.data.actions} == {"09_06-run", "07_05-walk"}
    assert bpy.ops.import_anim.amc(filepath=str(folder) + "/", directory=str(folder)) == {"FINISHED"}
    names = sorted(a.name for a in bpy.data.actions)
    assert names == ["07_05-walk", "07_05-walk.001", "09_06-run", "09_06-run.001", "09_07-run"]
    assert all(a.use_fake_user for a in bpy.data.actions)
    assert [o for o in bpy.data.objects if o.type == "ARMATURE"] == [obj]
    blend = tmp_path / "five.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    assert sorted(a.name for a in bpy.data.actions) == names


# --- 3. it plays at the capture's speed ------------------------------------------------------


def test_import_plays_at_capture_speed_over_the_motion(blender):
    bpy, _ = blender
    scene = bpy.context.scene
    assert (scene.render.fps, scene.frame_end) == (24, 250)
    assert import_files(bpy, shared(RUN_ASF), shared(RUN_AMC)) == {"FINISHED"}
    assert scene.render.fps / scene.render.fps_base == pytest.approx(120.0)
    assert (scene.frame_start, scene.frame_end) == (1, 141)
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    scene = bpy.context.scene
    assert import_files(bpy, shared(RUN_ASF), shared(RUN_AMC), frame_step=4) == {"FINISHED"}
    assert scene.render.fps / scene.render.fps_base == pytest.approx(30.0)
    assert (scene.frame_start, scene.frame_end) == (1, 36)
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    scene = bpy.context.scene
    opts = {"update_scene_fps": False, "update_scene_duration": False}
    assert import_files(bpy, shared(RUN_ASF), shared(RUN_AMC), **opts) == {"FINISHED"}
    assert (scene.render.fps, scene.frame_start, scene.frame_end) == (24, 1, 250)  # left alone


# --- 2. export writes a whole motion, whatever the action holds -------------------------------

WALK_ASF = "07-walk.asf"
MM = 1e-5  # 0.01 mm in metres


def export_and_reimport(bpy, ext, obj, path, asf, **options):
    """Export ``obj``'s action to ``path``, parse it, and import it on a new armature; returns that one."""
    bpy.context.view_layer.objects.active = obj
    assert bpy.ops.export_anim.amc(filepath=str(path), **options) == {"FINISHED"}
    skeleton = ext.sub("io_asf_amc.asf").read_asf(str(asf))
    motion = ext.sub("io_asf_amc.amc").read_amc(str(path), skeleton)  # the parser reads it back
    before = set(bpy.data.objects)
    local = shutil.copy(asf, path.parent / asf.name)
    assert import_files(bpy, local, path) == {"FINISHED"}
    (again,) = set(bpy.data.objects) - before
    return again, motion


def test_export_of_a_reduced_action_is_the_whole_motion(blender, tmp_path):
    bpy, ext = blender
    asf = shared(WALK_ASF)
    assert import_files(bpy, asf, shared(WALK_AMC)) == {"FINISHED"}
    obj = armature(bpy)
    assert bpy.ops.anim.mocap_reduce_keys(mode="POSES", ratio=0.048, compare="NONE") == {"FINISHED"}
    reduced = obj.animation_data.action
    assert ".reduced.POSES." in reduced.name
    frames = np.arange(1, 518)
    want = heads(bpy, obj, frames)  # Blender's evaluation of the reduced action
    again, motion = export_and_reimport(bpy, ext, obj, tmp_path / "reduced.amc", asf)
    assert motion.n_frames == 517 and list(motion.frame_numbers[:3]) == [1, 2, 3]
    assert motion.force_3dof  # Reduce Keys turns 2-dof feet and hands about their third axis a little
    got = heads(bpy, again, frames)
    assert np.abs(got - want).max() < MM


def test_export_of_hand_keyed_and_one_key_actions(blender, tmp_path):
    bpy, ext = blender
    asf = shared(RUN_ASF)
    assert import_files(bpy, asf) == {"FINISHED"}
    obj = armature(bpy)
    obj.animation_data_create()
    hand = bpy.data.actions.new("hand")
    ext.sub("blender.compat").assign_action(obj, hand)
    for frame, angle in ((1, 0.0), (11, 0.6), (30, -0.3)):
        for name in ("lfemur", "rhumerus"):
            pb = obj.pose.bones[name]
            pb.rotation_quaternion = (np.cos(angle), np.sin(angle), 0.0, 0.0)
            pb.keyframe_insert("rotation_quaternion", frame=frame)
    pb = obj.pose.bones["root"]
    pb.location = (0.0, 0.2, 0.0)
    pb.keyframe_insert("location", frame=5)
    frames = np.arange(1, 31)
    want = heads(bpy, obj, frames)
    again, motion = export_and_reimport(bpy, ext, obj, tmp_path / "hand.amc", asf)
    assert motion.n_frames == 30
    assert np.abs(heads(bpy, again, frames) - want).max() < MM
    # one key: one frame (channels without curves at rest, as in the file)
    for pb in obj.pose.bones:
        pb.location, pb.rotation_quaternion = (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)
    one = bpy.data.actions.new("one")
    ext.sub("blender.compat").assign_action(obj, one)
    obj.pose.bones["ltibia"].rotation_quaternion = (np.cos(0.4), np.sin(0.4), 0.0, 0.0)
    obj.pose.bones["ltibia"].keyframe_insert("rotation_quaternion", frame=7)
    want = heads(bpy, obj, [7])
    again, motion = export_and_reimport(bpy, ext, obj, tmp_path / "one.amc", asf)
    assert motion.n_frames == 1
    assert np.abs(heads(bpy, again, [1]) - want).max() < MM


# --- 6. Reduce Keys reduces what the user sees -----------------------------------------------


def draw(bpy, panel_class, obj):
    from types import SimpleNamespace

    from test_resample import _Layout

    log = []
    fake = SimpleNamespace(layout=_Layout(log), bitflag_filter_item=1 << 30)
    panel_class.draw(fake, SimpleNamespace(scene=bpy.context.scene, active_object=obj))
    return [kw.get("text", "") for name, _, kw in log if name == "label"], log


def test_reduce_keys_reduces_the_comparison_copy_it_is_run_on(blender):
    bpy, ext = blender
    panel = ext.sub("operators.panel")
    assert import_files(bpy, shared(RUN_ASF), shared(RUN_AMC)) == {"FINISHED"}
    source = armature(bpy)
    capture = source.animation_data.action
    ops = bpy.ops.anim
    assert ops.mocap_resample(n_skip=10, method="SLERP", compare="SUPERIMPOSED") == {"FINISHED"}
    (copy,) = [o for o in bpy.data.objects if o.type == "ARMATURE" and o != source]
    slerp = copy.animation_data.action
    bpy.context.view_layer.objects.active = copy
    labels, _ = draw(bpy, panel.VIEW3D_PT_mocap_reduce, copy)
    assert f"Reduces {slerp.name}" in labels  # the panel names what a run works on
    assert ops.mocap_reduce_keys(mode="POSES", ratio=0.048, compare="NONE") == {"FINISHED"}
    result = copy.animation_data.action
    assert result["mocap_source"] == slerp.name  # the SLERP result, not the capture
    assert source.animation_data.action == capture
    percent = f"{result['mocap_keys_percent']:.1f}"
    assert result.name == f"{slerp.name}.reduced.POSES.{percent}"
    assert f"({percent} %)" in result["mocap_summary"]
    # it is the SLERP motion that was reduced: frame by frame closer to it than to the capture
    frames = np.arange(1, 142, 5)
    got = heads(bpy, copy, frames)
    ext.sub("blender.compat").assign_action(copy, slerp)
    near = np.abs(heads(bpy, copy, frames) - got).mean()
    ext.sub("blender.compat").assign_action(copy, capture)
    far = np.abs(heads(bpy, copy, frames) - got).mean()
    assert near < far


def test_motions_panel_lists_this_armatures_motions(blender):
    bpy, ext = blender
    panel = ext.sub("operators.panel")
    assert import_files(bpy, shared(RUN_ASF), shared(RUN_AMC)) == {"FINISHED"}
    assert bpy.ops.import_anim.amc(filepath=str(shared(WALK_AMC))) == {"FINISHED"}
    obj = armature(bpy)
    other = bpy.data.actions.new("unrelated")
    other.use_fake_user = True
    _, log = draw(bpy, panel.VIEW3D_PT_mocap_motions, obj)
    (lists,) = [args for name, args, _ in log if name == "template_list"]
    assert lists[0] == "MOCAP_UL_motions" and lists[-1] == "mocap_motion_index"
    from types import SimpleNamespace

    fake = SimpleNamespace(bitflag_filter_item=1 << 30)
    context = SimpleNamespace(active_object=obj)
    flags, _ = panel.MOCAP_UL_motions.filter_items(fake, context, bpy.data, "actions")
    shown = {a.name for a, f in zip(bpy.data.actions, flags, strict=True) if f}
    assert shown == {"09_06-run", "07_05-walk"}
