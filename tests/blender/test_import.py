"""Blender import of ASF/AMC on the installed extension: FK, options, errors, BVH round trip."""

from __future__ import annotations

import re
import shutil

import fk_reference as fk
import numpy as np
import pytest
from conftest import MOCAP, SAMPLES, need_shared
from steps import FK_TOL, armature, fk_error, import_files


def data_counts(bpy):
    names = ("objects", "armatures", "actions", "meshes", "collections")
    return {n: len(getattr(bpy.data, n)) for n in names}


# --- registration ---------------------------------------------------------------


def test_operators_menus_and_file_handler(blender):
    bpy, _ = blender
    for op in (bpy.ops.import_anim.asf, bpy.ops.import_anim.amc, bpy.ops.export_anim.amc):
        assert op.get_rna_type() is not None
    handlers = [c for c in bpy.types.FileHandler.__subclasses__() if c.bl_idname == "IO_FH_acclaim_asf_amc"]
    assert handlers and handlers[0].bl_import_operator == "import_anim.asf"
    assert set(handlers[0].bl_file_extensions.split(";")) == {".asf", ".amc"}
    labels = []
    for menu, funcs in (("TOPBAR_MT_file_import", ()), ("TOPBAR_MT_file_export", ())):
        draw = getattr(bpy.types, menu).draw
        labels += [f.__module__ for f in getattr(draw, "_draw_funcs", funcs)]
    assert any("mocap_interp.operators.io" in m for m in labels), labels


# --- forward kinematics -----------------------------------------------------------


def test_sample_fk_quaternion(blender):
    bpy, _ = blender
    asf, amc = SAMPLES / "sample.asf", SAMPLES / "sample.amc"
    assert import_files(bpy, asf, amc) == {"FINISHED"}
    obj = armature(bpy)
    err = fk_error(bpy, obj, asf, amc)
    print(f"FK sample (quaternion): {err:.2e} m")
    assert err < FK_TOL


def test_sample_fk_euler(blender):
    bpy, _ = blender
    asf, amc = SAMPLES / "sample.asf", SAMPLES / "sample.amc"
    assert import_files(bpy, asf, amc, rotate_mode="NATIVE") == {"FINISHED"}
    obj = armature(bpy)
    assert obj.pose.bones["rhumerus"].rotation_mode == "ZYX"
    err = fk_error(bpy, obj, asf, amc)
    print(f"FK sample (euler): {err:.2e} m")
    assert err < FK_TOL


@pytest.mark.parametrize("mode", ["QUATERNION", "NATIVE"])
def test_cmu_fk(blender, cmu_clip, mode):
    bpy, _ = blender
    asf, amc, frames = cmu_clip
    assert import_files(bpy, asf, amc, rotate_mode=mode) == {"FINISHED"}
    obj = armature(bpy)
    err = fk_error(bpy, obj, asf, amc)
    print(f"FK {amc.stem} ({mode}): {err:.2e} m")
    assert err < FK_TOL


def test_axes_and_scale_options(blender):
    """Raw ASF units, Y-up kept (forward Y, up Z = identity axes): positions are the FK's own."""
    bpy, _ = blender
    asf, amc = SAMPLES / "sample.asf", SAMPLES / "sample.amc"
    assert import_files(bpy, asf, amc, use_metric=False, global_scale=2.0, axis_forward="Y", axis_up="Z")
    obj = armature(bpy)
    ref = fk.read_asf(asf)
    heads, tails = fk.joint_positions(ref, fk.read_amc(amc, ref), [0, 200])
    for i, f in enumerate((1, 201)):
        bpy.context.scene.frame_set(f)
        got = np.array(obj.matrix_world @ obj.pose.bones["lwrist"].tail)
        np.testing.assert_allclose(got, 2.0 * tails["lwrist"][i], atol=1e-4)


# --- armature, action, properties --------------------------------------------------


def test_armature_and_action_layout(blender):
    bpy, ext = blender
    compat = ext.sub("blender.compat")
    asf, amc = SAMPLES / "sample.asf", SAMPLES / "sample.amc"
    assert import_files(bpy, asf, amc) == {"FINISHED"}
    obj = armature(bpy)
    arm = obj.data
    skeleton = ext.sub("io_asf_amc.asf").read_asf(str(asf))
    assert sorted(b.name for b in arm.bones) == sorted(skeleton.bone_names)
    assert arm.bones["lfemur"].parent.name == "lhipjoint" and arm.bones["lfemur"].use_connect
    assert not arm.bones["lhipjoint"].use_connect  # starts at the root joint
    assert arm["asf_scale"] == pytest.approx(0.0254 / 0.45)
    np.testing.assert_allclose(np.reshape(arm["asf_axis_matrix"], (3, 3)), [[1, 0, 0], [0, 0, -1], [0, 1, 0]])
    assert arm.bones["rhumerus"]["asf_axis_order"] == "ZYX"
    assert arm.bones["lfoot"]["asf_dofs"] == "rz rx"
    assert len(arm.bones["lfemur"]["asf_axis_quat"]) == 4
    action = obj.animation_data.action
    assert action.name == "sample"
    curves = compat.fcurves(action)
    keyed = [n for n in skeleton.bone_names if skeleton.dofs_of(n)]
    assert len(curves) == 3 + 4 * len(keyed)
    assert {fc.group.name for fc in curves} == set(keyed)
    assert "lhipjoint" not in {fc.group.name for fc in curves}
    n = 480
    for fc in curves:
        assert len(fc.keyframe_points) == n
        assert fc.keyframe_points[0].co[0] == 1.0 and fc.keyframe_points[-1].co[0] == n
        assert {fc.keyframe_points[i].interpolation for i in range(0, n, 97)} == {"LINEAR"}
    # sign-continuous quaternions
    q = np.array(
        [
            [fc.keyframe_points[f].co[1] for f in range(n)]
            for fc in sorted(curves, key=lambda c: c.array_index)
            if fc.data_path.endswith('["root"].rotation_quaternion')
        ]
    ).T
    assert np.all(np.sum(q[1:] * q[:-1], axis=1) > 0)


def test_frame_step_and_scene_options(blender):
    bpy, ext = blender
    asf, amc = SAMPLES / "sample.asf", SAMPLES / "sample.amc"
    scene = bpy.context.scene
    scene.frame_end = 10
    assert import_files(
        bpy, asf, amc, frame_step=4, frame_start=5, update_scene_fps=True, update_scene_duration=True
    ) == {"FINISHED"}
    obj = armature(bpy)
    fc = ext.sub("blender.compat").fcurves(obj.animation_data.action)[0]
    assert len(fc.keyframe_points) == 120
    assert fc.keyframe_points[0].co[0] == 5.0
    assert scene.render.fps / scene.render.fps_base == pytest.approx(30.0)
    assert scene.frame_end == 5 + 119
    err = fk_error(bpy, obj, asf, amc, frame_start=5, frame_step=4)
    assert err < FK_TOL


def test_joint_limits(blender):
    bpy, _ = blender
    asf = need_shared(MOCAP / "135-martialArts.asf")
    assert import_files(bpy, asf, use_limits=True) == {"FINISHED"}
    obj = armature(bpy)
    con = obj.pose.bones["ltibia"].constraints[0]
    assert con.type == "LIMIT_ROTATION" and con.owner_space == "LOCAL"
    limited = [pb.name for pb in obj.pose.bones if pb.constraints]
    assert "lfemur" in limited and "lhipjoint" not in limited
    # knee: rx in (-10, 170) on the bone's X (rest frame = joint frame up to signs)
    lo, hi = np.degrees(con.min_x), np.degrees(con.max_x)
    assert con.use_limit_x and not con.use_limit_y or con.max_y == con.min_y == 0
    assert np.allclose((lo, hi), (-10, 170), atol=1e-4) or np.allclose((lo, hi), (-170, 10), atol=1e-4)


def test_skeleton_only(blender):
    bpy, _ = blender
    assert import_files(bpy, SAMPLES / "sample.asf") == {"FINISHED"}
    obj = armature(bpy)
    assert obj.animation_data is None or obj.animation_data.action is None


def test_report_line(blender):
    bpy, ext = blender
    load = ext.sub("blender.import_asf_amc").load
    reports = []
    result = load(
        bpy.context,
        "",
        files=["sample.asf", "sample.amc"],
        directory=str(SAMPLES),
        report=lambda kind, msg: reports.append((kind, msg)),
    )
    assert result == {"FINISHED"}
    ((kind, msg),) = reports
    assert kind == {"INFO"}
    assert re.fullmatch(r"Imported sample: 480 frames, 21 bones, \d+\.\d s", msg), msg


# --- .amc alone ------------------------------------------------------------------


def test_amc_onto_active_armature(blender):
    bpy, ext = blender
    asf, amc = SAMPLES / "sample.asf", SAMPLES / "sample.amc"
    assert import_files(bpy, asf) == {"FINISHED"}
    obj = armature(bpy)
    assert bpy.ops.import_anim.amc(filepath=str(amc)) == {"FINISHED"}
    assert armature(bpy) == obj
    assert obj.animation_data.action.name == "sample"
    assert fk_error(bpy, obj, asf, amc, step=40) < FK_TOL


def test_amc_finds_skeleton_beside_it(blender, tmp_path):
    bpy, _ = blender
    asf = need_shared(MOCAP / "135-martialArts.asf")
    amc = need_shared(MOCAP / "135_06-martialArts.amc")
    shutil.copy(asf, tmp_path / asf.name)
    shutil.copy(amc, tmp_path / amc.name)
    assert bpy.ops.import_anim.amc(filepath=str(tmp_path / amc.name)) == {"FINISHED"}
    obj = armature(bpy)
    assert obj.name == "135-martialArts"
    assert obj.animation_data.action.name == "135_06-martialArts"


def test_amc_alone_without_skeleton(blender, tmp_path):
    bpy, _ = blender
    shutil.copy(SAMPLES / "sample.amc", tmp_path / "77_01-x.amc")
    before = data_counts(bpy)
    with pytest.raises(RuntimeError, match="select its .asf"):
        bpy.ops.import_anim.amc(filepath=str(tmp_path / "77_01-x.amc"))
    assert data_counts(bpy) == before


def test_several_motions_one_skeleton(blender, tmp_path):
    bpy, _ = blender
    asf, amc = SAMPLES / "sample.asf", SAMPLES / "sample.amc"
    for name in ("a.amc", "b.amc"):
        shutil.copy(amc, tmp_path / name)
    shutil.copy(asf, tmp_path / "sample.asf")
    assert import_files(bpy, tmp_path / "sample.asf", tmp_path / "a.amc", tmp_path / "b.amc") == {"FINISHED"}
    assert len([o for o in bpy.data.objects if o.type == "ARMATURE"]) == 1
    assert {a.name for a in bpy.data.actions} == {"a", "b"}
    assert armature(bpy).animation_data.action.name == "a"
    assert bpy.data.actions["b"].use_fake_user


# --- bad input: error, nothing left behind ----------------------------------------


def _assert_fails_cleanly(bpy, match, *paths, op=None):
    before = data_counts(bpy)
    with pytest.raises(RuntimeError, match=match):
        if op is None:
            import_files(bpy, *paths)
        else:
            op(filepath=str(paths[0]))
    assert data_counts(bpy) == before
    assert not [o for o in bpy.data.objects if o.type == "ARMATURE"]


def test_bad_asf(blender, tmp_path):
    bpy, _ = blender
    bad = tmp_path / "bad.asf"
    bad.write_text(SAMPLES.joinpath("sample.asf").read_text().replace("length 7.4", "length seven"))
    _assert_fails_cleanly(bpy, "bad.asf", bad)


def test_bad_amc_after_good_asf(blender, tmp_path):
    """The .asf parses, the .amc does not: no armature is left either."""
    bpy, _ = blender
    shutil.copy(SAMPLES / "sample.asf", tmp_path / "sample.asf")
    text = SAMPLES.joinpath("sample.amc").read_text().splitlines()
    text[40] = "ltibia abc"
    (tmp_path / "broken.amc").write_text("\n".join(text) + "\n")
    _assert_fails_cleanly(bpy, "broken.amc", tmp_path / "sample.asf", tmp_path / "broken.amc")


def test_binary_file(blender, tmp_path):
    bpy, _ = blender
    bad = tmp_path / "noise.amc"
    bad.write_bytes(bytes(range(256)) * 10)
    shutil.copy(SAMPLES / "sample.asf", tmp_path / "sample.asf")
    _assert_fails_cleanly(bpy, "noise.amc", tmp_path / "sample.asf", bad)


def test_motion_skeleton_mismatch_names_bones(blender, tmp_path):
    bpy, _ = blender
    asf = need_shared(MOCAP / "135-martialArts.asf")
    text = SAMPLES.joinpath("sample.amc").read_text()
    (tmp_path / "odd.amc").write_text(text)
    shutil.copy(asf, tmp_path / asf.name)
    before = data_counts(bpy)
    with pytest.raises(RuntimeError) as err:
        import_files(bpy, tmp_path / asf.name, tmp_path / "odd.amc")
    msg = str(err.value)
    assert "odd.amc" in msg and "upperback" in msg, msg
    assert data_counts(bpy) == before


def test_failure_cleans_up_after_building(blender, tmp_path, monkeypatch):
    """A failure after the armature and action exist (here: while keying) removes them."""
    bpy, ext = blender
    mod = ext.sub("blender.import_asf_amc")

    def boom(*args, **kwargs):
        raise ext.sub("blender.fcurves").BoneMismatchError("injected failure")

    monkeypatch.setattr(mod, "write_action", boom)
    _assert_fails_cleanly(bpy, "injected failure", SAMPLES / "sample.asf", SAMPLES / "sample.amc")


# --- Blender's own BVH exporter / importer as the client ----------------------------


def test_bvh_round_trip(blender, tmp_path):
    bpy, _ = blender
    asf = need_shared(MOCAP / "09-run.asf")
    amc = need_shared(MOCAP / "09_06-run.amc")
    assert import_files(bpy, asf, amc) == {"FINISHED"}
    ours = armature(bpy)
    n = 141
    bvh = tmp_path / "run.bvh"
    assert bpy.ops.export_anim.bvh(filepath=str(bvh), frame_start=1, frame_end=n) == {"FINISHED"}
    names = [b.name for b in ours.data.bones]
    # Blender's BVH importer drops the file's first frame and keys the next one at frame_start:
    # with frame_start=1 its frame f is our frame f.
    bpy.ops.import_anim.bvh(
        filepath=str(bvh), axis_forward="Y", axis_up="Z", frame_start=1, rotate_mode="NATIVE"
    )
    theirs = bpy.context.active_object
    assert theirs is not ours and theirs.type == "ARMATURE"
    scene = bpy.context.scene
    worst = 0.0
    for f in range(1, n, 7):
        scene.frame_set(f)
        for name in names:
            a = np.array(ours.matrix_world @ ours.pose.bones[name].head)
            b = np.array(theirs.matrix_world @ theirs.pose.bones[name].head)
            worst = max(worst, np.linalg.norm(a - b))
    print(f"BVH round trip: {worst:.2e} m")
    assert worst < 1e-4  # the BVH file has 6 decimals
