"""A Blender user's first hour: motions never lost, real-speed playback, whole-motion export,
visible keys, Reduce Keys on what plays; on the installed extension."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from conftest import MOCAP, need_shared
from steps import FK_TOL, armature, fk_error, import_files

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
    bpy, ext = blender
    scene = bpy.context.scene
    assert (scene.render.fps, scene.frame_end) == (24, 250)
    assert import_files(bpy, shared(RUN_ASF), shared(RUN_AMC)) == {"FINISHED"}
    assert scene.render.fps / scene.render.fps_base == pytest.approx(120.0)
    assert (scene.frame_start, scene.frame_end) == (1, 141)
    # the render operator's timing is the scene's: every 4th frame, a 30 fps video, as `cli.py render`
    assert ext.sub("blender.render").default_every(scene) == 4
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

    from steps import PanelLayout

    log = []
    fake = SimpleNamespace(layout=PanelLayout(log), bitflag_filter_item=1 << 30)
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
    assert result.use_fake_user and slerp.use_fake_user  # results are kept on save too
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


# --- 4. results show which frames are keys ----------------------------------------------------


def curve_arrays(fc):
    points = fc.keyframe_points
    co = np.empty(2 * len(points), dtype=np.float32)
    points.foreach_get("co", co)
    return co[0::2], [p.interpolation for p in points], [p.type for p in points]


def evaluated_joint_rotations(ext, obj, action, frames):
    """Joint-space rotations ``(F, B, 4)`` and root locations ``(F, 3)`` from Blender's evaluation of the
    action's F-curves (``fcurve.evaluate``) at ``frames``."""
    rot = ext.sub("interp.rotations")
    jf = ext.sub("blender.armature").joint_frames(obj)
    curves = {(fc.data_path, fc.array_index): fc for fc in ext.sub("blender.compat").fcurves(action)}
    path = ext.sub("blender.fcurves").fcurve_path
    bone_q = np.zeros((len(frames), len(jf.names), 4))
    bone_q[..., 0] = 1.0
    for b, name in enumerate(jf.names):
        mode = obj.pose.bones[name].rotation_mode
        fcs = [curves.get((path(name, "rotation_euler"), i)) for i in range(3)]
        if mode != "QUATERNION" and any(fcs):
            angles = np.array([[fc.evaluate(float(f)) if fc else 0.0 for fc in fcs] for f in frames])
            bone_q[:, b] = rot.euler_to_quat(angles, mode)
    loc = np.array(
        [[curves[(path("root", "location"), i)].evaluate(float(f)) for i in range(3)] for f in frames]
    )
    return jf.to_joint(bone_q), loc, jf


@pytest.mark.parametrize("keep_last", [True, False])
def test_resample_results_show_their_keys_and_euler_methods_are_blender_curves(blender, keep_last):
    bpy, ext = blender
    from mocap_interp.interp import keyframes, methods
    from mocap_interp.interp.channels import Channels
    from mocap_interp.io_asf_amc.amc import read_amc
    from mocap_interp.io_asf_amc.asf import read_asf

    rot = ext.sub("interp.rotations")
    asf, amc = shared(RUN_ASF), shared(RUN_AMC)
    assert import_files(bpy, asf, amc, rotate_mode="NATIVE") == {"FINISHED"}
    obj = armature(bpy)
    frames = np.arange(1, 142)
    jf = ext.sub("blender.armature").joint_frames(obj)
    path = ext.sub("blender.fcurves").fcurve_path
    direct = {  # Euler bones whose bone angles are the ASF angles (signed, permuted): the method's own curves
        path(n, "rotation_euler")
        for n, m in zip(jf.names, jf.euler_maps(), strict=True)
        if m is not None and m.order == obj.pose.bones[n].rotation_mode
    }
    assert len(direct) >= 15
    indirect = {path(n, "rotation_euler") for n in jf.names} - direct
    for method in ("LINEAR_EULER", "BEZIER_EULER", "SLERP"):
        assert bpy.ops.anim.mocap_resample(
            n_skip=10, method=method, keep_last_key=keep_last, compare="NONE"
        ) == {"FINISHED"}  # fmt: skip
        action = obj.animation_data.action
        skeleton = read_asf(str(asf))  # the numpy method on the parsed files
        ch = Channels.from_motion(skeleton, read_amc(str(amc), skeleton))
        ref = methods.run(ch, keyframes.uniform(ch.n_frames, 10, keep_last=keep_last), method)
        q_ref, t_ref, names, schedule = ref.rotations, ref.translation, ch.names, ref.schedule
        keys = schedule.keys + 1  # scene frames of the kept keys
        tail = np.flatnonzero(schedule.copied) + 1  # copied frames (keep_last off)
        for fc in ext.sub("blender.compat").fcurves(action):
            t, interp, kinds = curve_arrays(fc)
            written = list(t)
            if fc.data_path.endswith("location") or (method != "SLERP" and fc.data_path in direct):
                # only the keys (and copied frames): Blender's own curve is the method
                assert written == sorted([*keys, *tail]), (method, fc.data_path)
                want = "LINEAR" if method in ("LINEAR_EULER", "SLERP") else "BEZIER"
                assert interp[: len(keys) - 1] == [want] * (len(keys) - 1)
            elif method == "SLERP" or fc.data_path not in indirect:  # quaternion curves, a SLERP: baked
                assert written == list(frames), (method, fc.data_path)
            else:  # other Euler bones: baked, unless the curve is the method's own curve anyway (a flat one)
                assert written in (list(frames), sorted([*keys, *tail])), (method, fc.data_path)
            is_key = np.isin(t, keys)
            assert [k == "KEYFRAME" for k in kinds] == list(is_key), (method, fc.data_path)
        got, loc, jf = evaluated_joint_rotations(ext, obj, action, frames)
        idx = [names.index(n) for n in jf.names]
        deg = np.degrees(rot.quat_angle(got, q_ref[:, idx]))
        print(f"{method} keep_last={keep_last}: {deg.max():.2e}° max vs the numpy method")
        assert deg.max() < 1e-4, (method, jf.names[np.unravel_index(deg.argmax(), deg.shape)[1]])
        assert np.abs(loc - jf.root_location(t_ref)).max() < 1e-6
