"""Blender's side of issue #13: Resample's N and frame range, an AMC on a skeleton not its own."""

from __future__ import annotations

from dataclasses import replace

import pytest
from conftest import SAMPLES
from test_resample import import_clip, resample, state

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
