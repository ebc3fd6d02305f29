"""Reduce Keys, the Blender side, on the installed extension and real bpy.

* ``interp.rig`` (bpy-free FK) equals Blender's own pose (``scene.frame_set``,
  ``pose_bone.head/tail``, ``matrix_world``) on CMU imports (Quaternion and
  Euler bones) and on a BVH import;
* the reduced action: Blender's evaluation of its F-curves equals the
  bpy-free ``interp.bezier`` evaluation of the stored keys within 1e-4°; the
  handles written are the ones stored (``fcurve.update()`` does not move
  them); it plays with the add-on absent (a fresh factory Blender in a
  subprocess opens the saved file) and gives the same poses; the source
  action is bit-identical before and after;
* refusals leave the file as it was; the Decimate baseline runs.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import MOCAP, SAMPLES, need_shared, repeated_amc
from steps import PanelLayout, action_hash, blender_points, import_clip, state

pytestmark = pytest.mark.blender

TOL_DEG = 1e-4
TOL_CM = 1e-5
F32 = 2.0**-23  # float32 relative spacing: Blender poses bones in float32


def run_clip(bpy, mode="QUATERNION"):
    asf, amc = need_shared(MOCAP / "09-run.asf"), need_shared(MOCAP / "09_06-run.amc")
    return import_clip(bpy, asf, amc, rotate_mode=mode)


def reduce(bpy, **props):
    props.setdefault("compare", "NONE")
    return bpy.ops.anim.mocap_reduce_keys(**props)


def model_of(ext, obj, action, scene):
    R = ext.sub("blender.reduce")
    fio = ext.sub("blender.fcurves")
    layout = R.channel_layout(fio.pose_curves(action))
    first, last = (int(round(x)) for x in action.frame_range)
    values = fio.bake_values(action, R.curve_paths(layout), first, last)
    return R.RigModel(R.rig_of(obj, scene), layout, values), values, first, last


def assert_fk_matches(bpy, ext, obj):
    model, values, first, last = model_of(ext, obj, obj.animation_data.action, bpy.context.scene)
    frames = np.unique(np.linspace(first, last, 7).round().astype(int))
    ours = model.positions(values[frames - first])
    theirs = blender_points(bpy, obj, model.rig.names, frames)
    # 1e-5 cm, or the float32 rounding of the coordinate where the figure is metres from the origin
    tol = TOL_CM + 16 * F32 * np.abs(theirs)
    assert np.all(np.abs(ours - theirs) <= tol), float(np.abs(ours - theirs).max())
    plain = model.pose_matrices(values[frames - first])  # the 4×4 reference of the component-wise FK
    pose = model.rig.world @ plain
    heads = pose[..., :3, 3]
    tails = heads + pose[..., :3, 1] * model.rig.lengths[None, :, None]
    ref = np.concatenate([heads, tails], axis=1) * model.rig.cm_per_unit
    np.testing.assert_allclose(ours, ref, atol=1e-9)
    return float(np.abs(ours - theirs).max())


@pytest.mark.parametrize("mode", ["QUATERNION", "NATIVE"])
def test_rig_fk_equals_blender_on_cmu_import(blender, mode):
    bpy, ext = blender
    obj = run_clip(bpy, mode)
    assert {pb.rotation_mode for pb in obj.pose.bones} >= (
        {"QUATERNION"} if mode == "QUATERNION" else {"XYZ"}
    )
    obj.location = (0.3, -0.2, 0.1)  # the object's world matrix is part of the pose
    obj.rotation_euler = (0.0, 0.0, 0.4)
    bpy.context.view_layer.update()
    assert_fk_matches(bpy, ext, obj)


@pytest.mark.parametrize("mode", ["NATIVE", "QUATERNION"])
def test_rig_fk_equals_blender_on_bvh_import(blender, tmp_path, mode):
    bpy, ext = blender
    run_clip(bpy)
    bvh = tmp_path / "run.bvh"
    assert bpy.ops.export_anim.bvh(filepath=str(bvh), frame_start=1, frame_end=141) == {"FINISHED"}
    assert bpy.ops.import_anim.bvh(filepath=str(bvh), frame_start=1, rotate_mode=mode) == {"FINISHED"}
    obj = bpy.context.active_object
    assert_fk_matches(bpy, ext, obj)
    # and Reduce Keys runs on it (bone space, Euler or quaternion curves)
    source = obj.animation_data.action
    before = action_hash(ext, source)
    assert reduce(bpy, mode="POSES", ratio=0.1) == {"FINISHED"}
    result = obj.animation_data.action
    assert result != source and result["mocap_mpjpe_cm"] < 2.0, result["mocap_summary"]
    assert action_hash(ext, source) == before


def stored_keys(fc):
    n = len(fc.keyframe_points)
    out = []
    for prop in ("co", "handle_left", "handle_right"):
        buf = np.empty(2 * n, dtype=np.float32)
        fc.keyframe_points.foreach_get(prop, buf)
        out.append(buf.reshape(n, 2).astype(np.float64))
    return out


def curve_degrees(ext, model, a, b) -> float:
    """The largest joint rotation difference (degrees) between channel values ``a`` and ``b``."""
    rot = ext.sub("interp.rotations")
    return float(np.degrees(rot.quat_angle(model.rotations(a), model.rotations(b))).max())


@pytest.mark.parametrize("handles", ["ALIGNED", "FREE"])
@pytest.mark.parametrize("rotate_mode", ["QUATERNION", "NATIVE"])
def test_reduced_action_blender_evaluation_and_handles(blender, handles, rotate_mode):
    bpy, ext = blender
    bezier = ext.sub("interp.bezier")
    fio = ext.sub("blender.fcurves")
    obj = run_clip(bpy, rotate_mode)
    source = obj.animation_data.action
    before = action_hash(ext, source)
    assert reduce(bpy, mode="POSES", ratio=0.06, handles=handles) == {"FINISHED"}
    action = obj.animation_data.action
    assert action.name.startswith(f"{source.name}.reduced.POSES.")
    assert action_hash(ext, source) == before
    assert source.use_fake_user
    model, _, first, last = model_of(ext, obj, source, bpy.context.scene)
    frames = np.arange(first, last + 1, dtype=np.float64)
    paths = ext.sub("blender.reduce").curve_paths(model.layout)
    bag = {(fc.data_path, fc.array_index): fc for fc in ext.sub("blender.compat").fcurves(action)}
    assert set(bag) == set(paths)
    ours = np.empty((len(frames), len(paths)))
    theirs = np.empty_like(ours)
    n_keys = []
    for c, path in enumerate(paths):
        fc = bag[path]
        kp = fc.keyframe_points
        assert {k.interpolation for k in kp} == {"BEZIER"}
        assert {k.handle_left_type for k in kp} == {k.handle_right_type for k in kp} == {handles}
        co, hl, hr = stored_keys(fc)
        n_keys.append(len(co))
        ours[:, c] = bezier.evaluate(co, hl, hr, frames)
        theirs[:, c] = [fc.evaluate(f) for f in frames]
        fc.update()  # an edit in Blender: the handles stay where they were written (to float32)
        co2, hl2, hr2 = stored_keys(fc)
        assert np.array_equal(co, co2)
        for before, after in ((hl, hl2), (hr, hr2)):  # ALIGNED: re-aligned in float32, to a few ulps
            ulps = 0.0 if handles == "FREE" else 8 * F32 * (np.abs(before).sum(axis=1, keepdims=True) + 1.0)
            assert np.all(np.abs(after - before) <= ulps), float(np.abs(after - before).max())
    # POSES: the same keys on every curve but the flat ones (constant: their two ends)
    n_keys = np.array(n_keys)
    flat = n_keys == 2
    assert len(set(n_keys[~flat])) == 1 and n_keys.max() > 2
    v = model.values
    assert np.all(np.ptp(v[:, flat], axis=0) <= 1e-6 * np.maximum(np.abs(v[:, flat]).max(axis=0), 1.0))
    if rotate_mode == "QUATERNION":  # 1-dof joints leave two quaternion components flat
        assert flat.sum() >= 10
    assert curve_degrees(ext, model, ours, theirs) <= TOL_DEG
    baked = fio.bake_values(action, paths, first, last)
    assert np.abs(baked - theirs).max() <= 1e-6  # the bake used for the summary is Blender's evaluation
    assert 0.0 < action["mocap_mpjpe_cm"] <= action["mocap_mpjpe_max_cm"] < 3.0


def test_handles_written_are_stored(blender):
    bpy, ext = blender
    fio = ext.sub("blender.fcurves")
    action = bpy.data.actions.new("handles")
    rng = np.random.default_rng(3)
    x = np.array([1.0, 7.0, 20.0, 33.0])
    co = np.c_[x, rng.normal(size=4)]
    third = np.diff(x) / 3
    hl = np.c_[x - np.r_[third[0], third], rng.normal(size=4)]
    hr = np.c_[x + np.r_[third, third[-1]], rng.normal(size=4)]
    fc = ext.sub("blender.compat").new_fcurve(action, 'pose.bones["b"].location', 0, "b")
    fio.set_bezier_keys(fc, co, hl, hr, handle_type="FREE")
    got = stored_keys(fc)
    for want, have in zip((co, hl, hr), got, strict=True):
        assert np.array_equal(have, want.astype(np.float32))


def run_subprocess_poses(blend, names, frames):
    """Pose matrices of object ``names`` at ``frames`` in a fresh factory Blender (no add-on installed)."""
    script = r"""
import json, sys, numpy as np, bpy
blend, out, names, frames = sys.argv[1], sys.argv[2], json.loads(sys.argv[3]), json.loads(sys.argv[4])
import addon_utils
assert not any("mocap_interp" in m.__name__ for m in addon_utils.modules()), "the add-on is installed"
bpy.ops.wm.open_mainfile(filepath=blend)
res = {}
for name in names:
    obj = bpy.data.objects[name]
    mats = []
    for f in frames:
        bpy.context.scene.frame_set(f)
        mats.append([[list(r) for r in pb.matrix] for pb in obj.pose.bones])
    res[name] = mats
json.dump(res, open(out, "w"))
"""
    out = blend + ".json"
    env = dict(os.environ, BLENDER_USER_RESOURCES=tempfile.mkdtemp(prefix="mocap_interp_fresh_"))
    proc = subprocess.run(
        [sys.executable, "-c", script, blend, out, json.dumps(names), json.dumps(frames)],
        env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    with open(out) as fh:
        return {k: np.array(v) for k, v in json.load(fh).items()}


def test_plays_without_the_addon(blender, tmp_path):
    bpy, ext = blender
    obj = run_clip(bpy)
    source = obj.animation_data.action
    before = action_hash(ext, source)
    assert reduce(bpy, mode="POSES", ratio=0.05, compare="SIDE_BY_SIDE") == {"FINISHED"}
    copy = next(o for o in bpy.data.objects if o.type == "ARMATURE" and o != obj)
    assert copy.data == obj.data and copy.animation_data.action.get("mocap_source") == source.name
    assert obj.animation_data.action == source
    assert reduce(bpy, mode="CURVES", target="ERROR", tolerance_cm=1.0, compare="SUPERIMPOSED") == {
        "FINISHED"
    }
    copies = [o for o in bpy.data.objects if o.type == "ARMATURE" and o != obj]
    assert len(copies) == 2
    assert action_hash(ext, source) == before
    frames = list(range(1, 142, 10)) + [141]
    names = [o.name for o in copies]
    here = {}
    for o in copies:
        mats = []
        for f in frames:
            bpy.context.scene.frame_set(f)
            mats.append([np.array(pb.matrix) for pb in o.pose.bones])
        here[o.name] = np.array(mats)
    blend = str(tmp_path / "reduced.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend, copy=True)
    fresh = run_subprocess_poses(blend, names, frames)
    for name in names:
        assert np.abs(fresh[name] - here[name]).max() <= 1e-6, name


def test_tolerance_holds_on_every_frame(blender):
    bpy, ext = blender
    obj = run_clip(bpy)
    source = obj.animation_data.action
    for mode in ("POSES", "CURVES"):
        bpy.context.view_layer.objects.active = obj
        ext.sub("blender.compat").assign_action(obj, source)
        assert reduce(bpy, mode=mode, target="ERROR", tolerance_cm=0.4) == {"FINISHED"}
        action = obj.animation_data.action
        model, values, first, last = model_of(ext, obj, source, bpy.context.scene)
        new = ext.sub("blender.fcurves").bake_values(action, ext.sub("blender.reduce").curve_paths(
            model.layout), first, last)  # fmt: skip
        per_frame = ext.sub("blender.reduce").frame_mpjpe(model, model.positions(values), new)
        assert per_frame.max() <= 0.4 * (1 + 1e-6), (mode, per_frame.max())
        assert abs(per_frame.max() - action["mocap_mpjpe_max_cm"]) < 1e-9


@pytest.mark.slow
def test_a_long_action_is_reduced_window_by_window(blender, tmp_path):
    """135_06 twice over (more frames than a window): Poses keys shared by the moving curves, within the
    budget, the reduced action close to its source."""
    bpy, ext = blender
    asf = need_shared(MOCAP / "135-martialArts.asf")
    shutil.copy(asf, tmp_path / asf.name)
    amc = repeated_amc(need_shared(MOCAP / "135_06-martialArts.amc"), tmp_path / "long.amc", 2)
    obj = import_clip(bpy, tmp_path / asf.name, amc)
    source = obj.animation_data.action
    first, last = (int(round(x)) for x in source.frame_range)
    assert last - first + 1 > ext.sub("interp.reduce").WINDOW
    assert reduce(bpy, mode="POSES", ratio=0.048) == {"FINISHED"}
    action = obj.animation_data.action
    n_keys = np.array([len(fc.keyframe_points) for fc in ext.sub("blender.compat").fcurves(action)])
    assert len(set(n_keys[n_keys > 2])) == 1 and n_keys.max() > 2
    assert n_keys.sum() <= round(0.048 * (last - first + 1) * len(n_keys))
    assert 0.0 < action["mocap_mpjpe_cm"] <= action["mocap_mpjpe_max_cm"] < 3.0


def assert_refused(bpy, ext, match, **props):
    before = state(bpy, ext)
    with pytest.raises(RuntimeError, match=match):
        reduce(bpy, **props)
    assert state(bpy, ext) == before


def test_refusals_leave_no_data_block(blender):
    bpy, ext = blender
    assert_refused(bpy, ext, "Select an armature")
    bpy.ops.object.armature_add()
    assert_refused(bpy, ext, "has no action to reduce")
    import_clip(bpy, SAMPLES / "sample.asf", SAMPLES / "sample.amc")
    assert_refused(bpy, ext, "Ratio must be between 0 and 1", ratio=0.0)
    assert_refused(bpy, ext, "Ratio must be between 0 and 1", ratio=1.0)
    assert_refused(bpy, ext, "Ratio must be between 0 and 1", ratio=-0.5)
    assert_refused(bpy, ext, "Tolerance must be more than 0", target="ERROR", tolerance_cm=0.0)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 5, 6
    assert_refused(bpy, ext, "at least 3 are needed", frame_range="SCENE")


def test_panel_draws_reduce_settings_and_summary(blender):
    bpy, ext = blender
    panel = ext.sub("operators.panel")
    obj = import_clip(bpy, SAMPLES / "sample.asf", SAMPLES / "sample.amc")
    source = obj.animation_data.action
    assert reduce(bpy, mode="POSES", ratio=0.1) == {"FINISHED"}
    for action in (obj.animation_data.action, source):
        ext.sub("blender.compat").assign_action(obj, action)
        log = []
        panel.VIEW3D_PT_mocap_reduce.draw(
            SimpleNamespace(layout=PanelLayout(log)),
            SimpleNamespace(scene=bpy.context.scene, active_object=obj),
        )
        labels = [kw.get("text", "") for name, _, kw in log if name == "label"]
        summary = [a for a in bpy.data.actions if a.get("mocap_source")][0]["mocap_summary"]
        assert summary.startswith("POSES: ") and " keys of " in summary and "MPJPE" in summary
        assert summary in labels, labels
        ops = [args[0] for name, args, _ in log if name == "operator"]
        assert ops == ["anim.mocap_reduce_keys"]


def test_decimate_baseline_runs(blender):
    bpy, ext = blender
    dec = ext.sub("blender.decimate")
    R = ext.sub("blender.reduce")
    bpy.ops.wm.read_homefile(use_factory_startup=True)  # a screen with areas
    obj = run_clip(bpy)
    source = obj.animation_data.action
    before = action_hash(ext, source)
    win = bpy.context.window_manager.windows[0]
    area_type, scene = win.screen.areas[0].type, win.scene
    counts = {n: len(getattr(bpy.data, n)) for n in ("objects", "scenes", "actions")}
    layout = R.channel_layout(ext.sub("blender.fcurves").pose_curves(source))
    copy, seconds = dec.decimate(obj, source, keep=0.2)
    assert seconds > 0.0
    n_source, n_copy = R.keyframe_points(source, layout), R.keyframe_points(copy, layout)
    assert 0.1 * n_source < n_copy < 0.3 * n_source, (n_copy, n_source)
    assert action_hash(ext, source) == before
    assert (win.screen.areas[0].type, win.scene) == (area_type, scene)
    assert {n: len(getattr(bpy.data, n)) for n in ("objects", "scenes")} == {
        n: counts[n] for n in ("objects", "scenes")
    }
    assert len(bpy.data.actions) == counts["actions"] + 1
    bpy.data.actions.remove(copy)
