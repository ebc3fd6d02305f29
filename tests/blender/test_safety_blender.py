"""Refusals on the Blender side: Resample's N and frame range, an AMC on a skeleton not its own, a renamed
bone, a curve on a missing bone, a non-finite key, a range without keys — one line, nothing changed."""

from __future__ import annotations

from dataclasses import replace

import pytest
from conftest import SAMPLES
from steps import import_clip, resample, state

from mocap_interp.interp import keyframes, methods
from mocap_interp.interp.channels import Channels
from mocap_interp.interp.metrics import dropped_errors
from mocap_interp.io_asf_amc.amc import read_amc
from mocap_interp.io_asf_amc.asf import read_asf

ASF, AMC = SAMPLES / "sample.asf", SAMPLES / "sample.amc"  # 480 frames, scene frames 1-480


def assert_refused(bpy, ext, match, **props):
    before = state(bpy, ext)
    with pytest.raises(RuntimeError, match=match):
        resample(bpy, **props)
    assert state(bpy, ext) == before


def test_negative_n_is_refused_not_clamped(blender):
    bpy, ext = blender
    import_clip(bpy, ASF, AMC)
    assert_refused(bpy, ext, ">= 0", n_skip=-1)


def test_range_without_source_keys_is_refused(blender):
    bpy, ext = blender
    import_clip(bpy, ASF, AMC)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1000, 1100
    assert_refused(bpy, ext, "holds 0 of the source's keyed frames", frame_range="SCENE", n_skip=4)
    scene.frame_start, scene.frame_end = 480, 600  # one key inside
    assert_refused(bpy, ext, "holds 1 of", frame_range="SCENE", n_skip=0)


def test_range_partly_outside_is_clamped_and_measured_on_source_frames(blender):
    bpy, ext = blender
    obj = import_clip(bpy, ASF, AMC)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 400, 700
    assert resample(bpy, n_skip=9, method="SLERP", frame_range="SCENE") == {"FINISHED"}
    action = obj.animation_data.action
    assert list(action["mocap_frames"]) == [400, 480]  # clamped to the source's keys
    # the error of the same run on the AMC frames 400-480 alone, by the interp library
    skeleton = read_asf(ASF)
    ch = Channels.from_motion(skeleton, read_amc(AMC, skeleton))
    sub = replace(ch, euler=ch.euler[399:480].copy(), translation=ch.translation[399:480].copy())
    schedule = keyframes.uniform(sub.n_frames, 9)
    geo, per_frame = dropped_errors(skeleton, sub, sub.quaternions(), methods.run(sub, schedule, "SLERP"))
    assert action["mocap_measured_frames"] == int(schedule.dropped.sum())
    assert abs(action["mocap_mpjpe_cm"] - per_frame.mean()) < 1e-3
    assert f"{per_frame.mean():.1f} cm" in action["mocap_summary"]


def test_amc_on_another_skeleton_warns(blender, tmp_path):
    bpy, ext = blender
    import_clip(bpy, ASF, AMC)  # the active armature: the sample's own skeleton
    longer = ASF.read_text().replace("length 7\n", "length 9\n", 1)  # lfemur 7 -> 9
    (tmp_path / "sample.asf").write_text(longer)
    (tmp_path / "sample.amc").write_bytes(AMC.read_bytes())
    loader = ext.sub("blender.import_asf_amc")
    reports = []
    path = str(tmp_path / "sample.amc")
    assert loader.load(bpy.context, path, report=lambda k, m: reports.append((k, m))) == {"FINISHED"}
    warned = [m for k, m in reports if "WARNING" in k]
    assert len(warned) == 1 and "lfemur" in warned[0] and "sample.asf" in warned[0], reports
    reports.clear()
    (tmp_path / "sample.asf").write_text(ASF.read_text())  # the same skeleton beside it: no warning
    assert loader.load(bpy.context, path, report=lambda k, m: reports.append((k, m))) == {"FINISHED"}
    assert not [m for k, m in reports if "WARNING" in k], reports


def test_skeleton_differences_by_name(blender):
    _bpy, ext = blender
    from mocap_interp.io_asf_amc.asf import parse_asf

    differences = ext.sub("blender.import_asf_amc").skeleton_differences
    text = ASF.read_text()
    a = parse_asf(text)
    assert differences(a, parse_asf(text)) == []
    b = parse_asf(text.replace("length 7\n", "length 9\n", 1))
    (only,) = differences(a, b)
    assert only.startswith("lfemur ") and "instead of" in only
    c = parse_asf(text.replace("lwrist", "leftwrist"))
    assert differences(a, c) == ["bones lwrist, leftwrist in one only"]


# --- a renamed bone, a curve on a missing bone, a NaN key, a range without keys -----------------


def assert_op_refused(bpy, ext, op, match, **props):
    """``op(**props)`` refuses in one line matching ``match`` (no traceback) and changes nothing."""
    before = state(bpy, ext)
    with pytest.raises(RuntimeError, match=match) as info:
        op(**props)
    assert "Traceback" not in str(info.value) and len(str(info.value).strip().splitlines()) == 1
    assert state(bpy, ext) == before


def test_renamed_bone_is_named_by_resample_and_export(blender, tmp_path):
    bpy, ext = blender
    obj = import_clip(bpy, ASF, AMC)
    obj.data.bones["lfemur"].name = "thigh.L"
    out = tmp_path / "x.amc"
    assert_op_refused(
        bpy, ext, bpy.ops.anim.mocap_resample, r"bone lfemur of its ASF skeleton is missing", n_skip=4
    )
    assert_op_refused(bpy, ext, bpy.ops.export_anim.amc, r"bone lfemur .* missing", filepath=str(out))
    assert not out.exists()
    obj.data.bones["thigh.L"].name = "lfemur"  # named back: both work again
    assert bpy.ops.export_anim.amc(filepath=str(out)) == {"FINISHED"}
    assert resample(bpy, n_skip=4) == {"FINISHED"}


def ghost_curve(bpy, ext, action):
    fc = ext.sub("blender.compat").new_fcurve(action, 'pose.bones["ghost"].rotation_quaternion', 0, "ghost")
    ext.sub("blender.fcurves").set_keys(fc, [1.0, 50.0], [1.0, 0.5])


def test_curve_on_a_missing_bone_is_left_out_of_reduce_keys_with_a_warning(blender):
    bpy, ext = blender
    obj = import_clip(bpy, ASF, AMC)
    source = obj.animation_data.action
    ghost_curve(bpy, ext, source)
    assert bpy.ops.anim.mocap_reduce_keys(ratio=0.05, compare="NONE") == {"FINISHED"}
    result = obj.animation_data.action
    assert result != source
    paths = {fc.data_path for fc in ext.sub("blender.compat").fcurves(result)}
    assert 'pose.bones["ghost"].rotation_quaternion' not in paths and len(paths) > 10
    plan = ext.sub("blender.reduce").plan
    bpy.context.view_layer.objects.active = obj
    ext.sub("blender.compat").assign_action(obj, source)
    p = plan(bpy.context, mode="POSES", target="RATIO", ratio=0.05, tolerance_cm=0.5, handles="ALIGNED",
             frame_range="ACTION", compare="NONE")  # fmt: skip
    assert any("ghost" in w for w in p.warnings)


def nan_key(ext, action, path, frame):
    for fc in ext.sub("blender.compat").fcurves(action):
        if fc.data_path == path and fc.array_index == 1:
            fc.keyframe_points[frame - 1].co[1] = float("nan")
            return fc
    raise AssertionError(path)


def test_nan_key_is_refused_by_resample_reduce_and_export(blender, tmp_path):
    bpy, ext = blender
    obj = import_clip(bpy, ASF, AMC)
    nan_key(ext, obj.animation_data.action, 'pose.bones["rtibia"].rotation_quaternion', 77)
    where = r'pose\.bones\["rtibia"\]\.rotation_quaternion\[1\] has a non-finite key \(nan\) at frame 77'
    out = tmp_path / "x.amc"
    assert_op_refused(bpy, ext, bpy.ops.anim.mocap_resample, where, n_skip=4)
    assert_op_refused(bpy, ext, bpy.ops.anim.mocap_reduce_keys, where, ratio=0.05, compare="NONE")
    assert_op_refused(bpy, ext, bpy.ops.export_anim.amc, where, filepath=str(out))
    assert not out.exists()


def test_reduce_keys_refuses_a_scene_range_without_keys(blender):
    bpy, ext = blender
    import_clip(bpy, ASF, AMC)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 5000, 6000
    assert_op_refused(
        bpy, ext, bpy.ops.anim.mocap_reduce_keys, "holds 0 of the source's keyed frames",
        ratio=0.05, frame_range="SCENE", compare="NONE",
    )  # fmt: skip
