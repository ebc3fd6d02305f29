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
