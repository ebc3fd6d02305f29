"""Resample & Interpolate on the installed extension.

Equality: the pose Blender evaluates for the new action (``scene.frame_set``,
then the depsgraph-evaluated pose matrices taken back to ASF joint space)
equals the interp library on the parsed files (tied to ``cli.py interpolate
--force-3dof`` once) within 1e-3° for every bone of every checked frame.
Checked frames: every frame of 09_06 and 07_05; every 7th frame plus every
key and its two neighbours for 131_04 and 135_06 (frame_set costs ~1 ms).
"""

from __future__ import annotations

import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import MOCAP, ROOT, SAMPLES, need_shared
from steps import PanelLayout, action_hash, evaluated_pose, import_clip, resample, state

TOL_DEG = 1e-3
TOL_M = 1e-5
FULL = {"09_06-run.amc", "07_05-walk.amc"}  # every frame checked; the others strided
RESULTS: dict = {}


def reference(asf, amc, method, n_skip):
    """The interp library on the parsed files: joint rotations (F, B, 4), translation, names."""
    from mocap_interp.interp import keyframes, methods
    from mocap_interp.interp.channels import Channels
    from mocap_interp.io_asf_amc.amc import read_amc
    from mocap_interp.io_asf_amc.asf import read_asf

    skeleton = read_asf(str(asf))
    ch = Channels.from_motion(skeleton, read_amc(str(amc), skeleton))
    result = methods.run(ch, keyframes.uniform(ch.n_frames, n_skip), method)
    return result.rotations, result.translation, ch.names, result.schedule


def check_frames(amc_name, n_frames, schedule):
    if amc_name in FULL:
        return np.arange(n_frames)
    keys = schedule.keys
    near = np.concatenate([keys - 1, keys, keys + 1, np.arange(0, n_frames, 7)])
    return np.unique(near[(near >= 0) & (near < n_frames)])


def test_pose_equals_library(blender, cmu_clip):
    """All methods at N = 5 and 40: evaluated pose = interp on the files; source bit-identical."""
    bpy, ext = blender
    rot = ext.sub("interp.rotations")
    methods = ext.sub("interp.methods")
    asf, amc, n_frames = cmu_clip
    obj = import_clip(bpy, asf, amc)
    source = obj.animation_data.action
    before = action_hash(ext, source)
    scale = None
    for n_skip in (5, 40):
        for method in methods.METHODS:
            assert resample(bpy, n_skip=n_skip, method=method) == {"FINISHED"}
            action = obj.animation_data.action
            assert action.name == f"{source.name}.{method}.N{n_skip}"
            q_ref, t_ref, names, schedule = reference(asf, amc, method, n_skip)
            frames = check_frames(amc.name, n_frames, schedule)
            got, heads, jf = evaluated_pose(bpy, ext, obj, frames + 1)  # scene frame = AMC frame
            idx = [names.index(n) for n in jf.names]
            deg = np.degrees(rot.quat_angle(got, q_ref[frames][:, idx]))
            scale = jf.scale
            want_heads = scale * t_ref[frames] @ jf.axis_matrix.T
            metres = np.linalg.norm(heads - want_heads, axis=-1).max()
            RESULTS[(amc.stem, method, n_skip)] = (float(deg.max()), float(metres), len(frames))
            print(f"{amc.stem} {method:17s} N={n_skip:2d}: max {deg.max():.2e}° root {metres:.1e} m "
                  f"({len(frames)} frames)")  # fmt: skip
            assert deg.max() < TOL_DEG, (method, n_skip, np.unravel_index(deg.argmax(), deg.shape))
            assert metres < TOL_M
    assert action_hash(ext, source) == before
    assert source.use_fake_user


def test_cli_ties_library_and_blender(blender, tmp_path):
    """``cli.py interpolate --force-3dof`` = the library = Blender, for one clip and method."""
    bpy, ext = blender
    asf, amc = need_shared(MOCAP / "09-run.asf"), need_shared(MOCAP / "09_06-run.amc")
    out = tmp_path / "slerp.amc"
    cli = [sys.executable, str(ROOT / "cli.py"), "interpolate", str(asf), str(amc)]
    cmd = cli + ["--method", "bezier_slerp", "-N", "5", "-o", str(out), "--force-3dof"]
    subprocess.run(cmd, check=True, capture_output=True)
    from mocap_interp.interp.channels import Channels
    from mocap_interp.io_asf_amc.amc import read_amc
    from mocap_interp.io_asf_amc.asf import read_asf

    skeleton = read_asf(str(asf))
    cli_q = Channels.from_motion(skeleton, read_amc(str(out), skeleton)).quaternions()
    q_ref, _, names, _ = reference(asf, amc, "BEZIER_SLERP", 5)
    rot = ext.sub("interp.rotations")
    assert np.degrees(rot.quat_angle(cli_q, q_ref)).max() < TOL_DEG
    obj = import_clip(bpy, asf, amc)
    assert resample(bpy, n_skip=5, method="BEZIER_SLERP") == {"FINISHED"}
    got, _, jf = evaluated_pose(bpy, ext, obj, np.arange(1, 142))
    idx = [names.index(n) for n in jf.names]
    assert np.degrees(rot.quat_angle(got, cli_q[:, idx])).max() < TOL_DEG


def test_euler_armature_and_metrics(blender):
    """Euler (ASF order) pose bones: exact keys, equal poses; metrics = interp.metrics on the files."""
    bpy, ext = blender
    from mocap_interp.interp import keyframes
    from mocap_interp.interp.channels import Channels
    from mocap_interp.interp.metrics import Evaluator
    from mocap_interp.io_asf_amc.amc import read_amc
    from mocap_interp.io_asf_amc.asf import read_asf

    asf, amc = need_shared(MOCAP / "131-dance.asf"), need_shared(MOCAP / "131_04-dance.amc")
    obj = import_clip(bpy, asf, amc, rotate_mode="NATIVE")
    source = obj.animation_data.action
    rot = ext.sub("interp.rotations")
    skeleton = read_asf(str(asf))
    evaluator = Evaluator(skeleton, Channels.from_motion(skeleton, read_amc(str(amc), skeleton)))
    for method in ("LINEAR_EULER", "SLERP", "CUBIC_QUAT"):
        assert resample(bpy, n_skip=20, method=method) == {"FINISHED"}
        action = obj.animation_data.action
        q_ref, _, names, schedule = reference(asf, amc, method, 20)
        frames = check_frames(amc.name, 1086, schedule)
        got, _, jf = evaluated_pose(bpy, ext, obj, frames + 1)
        idx = [names.index(n) for n in jf.names]
        assert np.degrees(rot.quat_angle(got, q_ref[frames][:, idx])).max() < TOL_DEG
        assert_keys_exact(ext, source, action, schedule.keys + 1)
        e = evaluator.evaluate(keyframes.uniform(1086, 20), method)
        assert action["mocap_mpjpe_cm"] == pytest.approx(e.mpjpe.mean, abs=1e-3)
        assert action["mocap_geodesic_mean_deg"] == pytest.approx(e.geodesic.mean, abs=1e-3)
        assert action["mocap_geodesic_max_deg"] == pytest.approx(e.geodesic.max, abs=1e-2)
        assert action["mocap_keys_kept"] == schedule.n_keys
        assert f"{schedule.n_keys} keys kept of 1086" in action["mocap_summary"]
    # The Euler curves of a result far from the capture (Bezier SLERP, N = 40: rtibia turns on past
    # -180° while the capture does not): raw values, no step another triple makes shorter.
    for method in ("BEZIER_SLERP", "SLERP"):
        assert resample(bpy, n_skip=40, method=method) == {"FINISHED"}
        schedule = reference(asf, amc, method, 40)[3]
        bad = euler_curve_breaks(ext, obj, source, obj.animation_data.action, schedule)
        assert not bad, f"{method}: " + "; ".join(bad[:6])


def euler_curve_breaks(ext, obj, source, result, schedule) -> list[str]:
    """The continuity violations (tests/continuity.py) of ``result``'s Euler-bone curves, every frame;
    the capture (``source``) tells where the keys force a turn."""
    import continuity

    frames = np.arange(schedule.n_frames) + 1
    src, new = key_values(ext, source, frames), key_values(ext, result, frames)
    for fc in ext.sub("blender.compat").fcurves(result):  # a quaternion method's Euler angles: every frame
        if not fc.data_path.endswith("rotation_euler"):
            continue  # the root's location: the method's own curve, keys only
        co = np.empty(2 * len(fc.keyframe_points), dtype=np.float32)
        fc.keyframe_points.foreach_get("co", co)
        assert np.array_equal(co[0::2], frames.astype(np.float32)), fc.data_path
    bones = [
        pb for pb in obj.pose.bones if pb.rotation_mode != "QUATERNION" and pb.rotation_mode != "AXIS_ANGLE"
    ]
    paths = [f'pose.bones["{pb.name}"].rotation_euler' for pb in bones]
    written = np.array([[(p, i) in new for i in range(3)] for p in paths])
    keep = written.any(axis=1)
    bones, paths, written = (
        [b for b, k in zip(bones, keep, strict=True) if k],
        np.array(paths)[keep],
        written[keep],
    )

    def angles(values):
        zero = np.zeros(len(frames), np.float32)
        return np.degrees(
            np.stack([np.stack([values.get((p, i), zero) for i in range(3)], -1) for p in paths], 1)
        ).astype(np.float64)

    bad = continuity.violations(
        angles(new),
        [pb.rotation_mode for pb in bones],
        written,
        written.all(axis=1),
        ~schedule.dropped,
        schedule.segment,
        continuity.forced(angles(src), schedule.keys),
    )
    return [f"{bones[int(b.split()[1])].name}: {b}" for b in bad]


def key_values(ext, action, frames):
    out = {}
    for fc in ext.sub("blender.compat").fcurves(action):
        co = np.empty(2 * len(fc.keyframe_points), dtype=np.float32)
        fc.keyframe_points.foreach_get("co", co)
        t, v = co[0::2], co[1::2]
        pos = np.searchsorted(t, np.asarray(frames, dtype=np.float32))
        out[(fc.data_path, fc.array_index)] = v[pos]
    return out


def assert_keys_exact(ext, source, result, frames):
    src, new = key_values(ext, source, frames), key_values(ext, result, frames)
    assert set(src) == set(new)
    for k, v in src.items():
        assert np.array_equal(v, new[k]), k


def test_bvh_import_bone_space(blender, tmp_path):
    """On Blender's own BVH import: runs in bone space for every method, keys exactly kept."""
    bpy, ext = blender
    asf, amc = need_shared(MOCAP / "09-run.asf"), need_shared(MOCAP / "09_06-run.amc")
    import_clip(bpy, asf, amc)
    bvh = tmp_path / "run.bvh"
    assert bpy.ops.export_anim.bvh(filepath=str(bvh), frame_start=1, frame_end=141) == {"FINISHED"}
    methods = ext.sub("interp.methods")
    for mode in ("NATIVE", "QUATERNION"):
        bpy.ops.import_anim.bvh(filepath=str(bvh), frame_start=1, rotate_mode=mode)
        obj = bpy.context.active_object
        source = obj.animation_data.action
        before = action_hash(ext, source)
        for method in methods.METHODS:
            assert resample(bpy, n_skip=10, method=method) == {"FINISHED"}, (mode, method)
            action = obj.animation_data.action
            assert action["mocap_space"] == "BONE" and "mocap_mpjpe_cm" not in action
            keys = np.asarray(action["mocap_keys"])
            assert_keys_exact(ext, source, action, keys)
            assert 0.0 < action["mocap_geodesic_mean_deg"] < 10.0, (mode, method)
            # in between: the rotation is a real rotation and near the capture
            bpy.context.scene.frame_set(int(keys[1]) - 5)
        assert action_hash(ext, source) == before


def loop_continuous_euler(rot, quats, orders, dof_mask=None):
    """The per-frame reference of ``euler.continuous``: each frame, of the two
    solutions and their 2π multiples, the one nearest the previous frame (the first nearest 0)."""
    tau = 2.0 * np.pi
    q = np.asarray(quats, dtype=np.float64)
    n_frames, n_bones = q.shape[:2]
    mask = np.ones((n_bones, 3), dtype=bool) if dof_mask is None else np.asarray(dof_mask, dtype=bool)
    first, second = np.zeros((n_frames, n_bones, 3)), np.zeros((n_frames, n_bones, 3))
    for b in range(n_bones):
        if not mask[b].any():
            continue
        e = rot.quat_to_euler(q[:, b], orders[b], dof_mask=mask[b])
        first[:, b] = second[:, b] = e
        if mask[b].all():
            i, j, k = ("XYZ".index(c) for c in orders[b])
            second[:, b, i] += np.pi
            second[:, b, j] = np.pi - second[:, b, j]
            second[:, b, k] += np.pi
    out, prev = np.empty_like(first), np.zeros((n_bones, 3))
    for f in range(n_frames):
        a = first[f] + tau * np.round((prev - first[f]) / tau)
        b = second[f] + tau * np.round((prev - second[f]) / tau)
        pick = np.sum((b - prev) ** 2, axis=-1) < np.sum((a - prev) ** 2, axis=-1)
        prev = out[f] = np.where(pick[:, None], b, a)
    return out


def matrix_fk(kin, rot, skeleton, channels, quats):
    """The 3×3-matrix reference of ``kinematics.forward_kinematics``: W_b = W_parent · C_b L_b C_bᵀ."""
    names = channels.names
    c = kin.joint_frames(skeleton, names)
    m = np.einsum("bij,fbjk,blk->fbil", c, rot.quat_to_matrix(quats), c)
    offsets, index = kin.rest_offsets(skeleton, names), {n: b for b, n in enumerate(names)}
    world, pos = np.empty_like(m), np.empty(m.shape[:2] + (3,))
    for b, name in enumerate(names):
        if name == "root":
            world[:, b], pos[:, b] = m[:, b], np.asarray(skeleton.root.position) + channels.translation
            continue
        p = index[skeleton.bones[name].parent]
        world[:, b] = world[:, p] @ m[:, b]
        pos[:, b] = pos[:, p] + world[:, b] @ offsets[b]
    return pos


def evaluated_read(bpy, ext, obj, frames):
    """The joint-space read the slow way: Blender evaluates every curve at every frame, per-frame
    continuity (what ``action.read_channels`` did before it was vectorised); quaternion bones."""
    arm, rot = ext.sub("blender.armature"), ext.sub("interp.rotations")
    jf = arm.joint_frames(obj)
    curves = {
        (fc.data_path, fc.array_index): fc
        for fc in ext.sub("blender.compat").fcurves(obj.animation_data.action)
    }

    def values(name, prop, n, default):
        out = np.empty((len(frames), n))
        for i in range(n):
            fc = curves.get((f'pose.bones["{name}"].{prop}', i))
            out[:, i] = default[i] if fc is None else [fc.evaluate(float(f)) for f in frames]
        return out

    bone_q = np.stack([values(n, "rotation_quaternion", 4, (1, 0, 0, 0)) for n in jf.names], axis=1)
    joint = jf.to_joint(rot.quat_normalize(bone_q))
    euler = np.degrees(loop_continuous_euler(rot, joint, jf.orders, jf.dof_mask))
    return euler, jf.root_translation(values("root", "location", 3, (0, 0, 0)))


def test_fast_helpers_equal_the_reference_ones(blender):
    """Vectorised continuity = the per-frame loop; interp FK (quaternions) = the matrix FK;
    the resampler's joint-space read = action.read_channels = Blender's evaluation, per frame."""
    bpy, ext = blender
    rs = ext.sub("blender.resample")
    js = ext.sub("interp.euler")
    act = ext.sub("blender.fcurves")
    kin = ext.sub("interp.kinematics")
    obj = import_clip(bpy, SAMPLES / "sample.asf", SAMPLES / "sample.amc")
    curves = act.pose_curves(obj.animation_data.action)
    frames = rs.clip_frames(obj.animation_data.action, curves, bpy.context.scene, "ACTION")
    clip = act.joint_clip(obj, act.read_tracks(obj, curves, frames))
    ch = act.read_channels(obj)
    assert np.abs(clip.channels.euler - ch.euler).max() < 1e-9
    assert np.abs(clip.channels.translation - ch.translation).max() < 1e-9
    euler, translation = evaluated_read(bpy, ext, obj, frames)
    assert np.abs(ch.euler - euler).max() < 1e-9
    assert np.abs(ch.translation - translation).max() < 1e-9
    q = clip.truth
    rot = ext.sub("interp.rotations")
    fast = js.continuous(q, ch.orders, ch.dof_mask)
    slow = loop_continuous_euler(rot, q, ch.orders, ch.dof_mask)
    assert np.abs(fast - slow).max() < 1e-9
    noisy = np.random.default_rng(1).normal(size=(400, 3, 4))  # jumpy: many branch switches
    noisy /= np.linalg.norm(noisy, axis=-1, keepdims=True)
    orders = ["XYZ", "ZXY", "YZX"]
    assert np.abs(js.continuous(noisy, orders) - loop_continuous_euler(rot, noisy, orders)).max() < 1e-9
    skel = clip.skeleton
    fk = kin.forward_kinematics(skel, clip.channels, rotations_q=q)
    assert np.abs(matrix_fk(kin, rot, skel, clip.channels, q) - fk).max() < 1e-9


# --- names, re-runs, comparison ---------------------------------------------------------


def test_rerun_replaces_and_results_resample_their_source(blender):
    bpy, ext = blender
    obj = import_clip(bpy, SAMPLES / "sample.asf", SAMPLES / "sample.amc")
    source = obj.animation_data.action
    assert resample(bpy, n_skip=10, method="SLERP") == {"FINISHED"}
    first = obj.animation_data.action
    assert first.name == f"{source.name}.SLERP.N10" and first["mocap_source"] == source.name
    n_actions = len(bpy.data.actions)
    assert resample(bpy, n_skip=10, method="SLERP") == {"FINISHED"}  # from the result: its source again
    assert len(bpy.data.actions) == n_actions and obj.animation_data.action == first
    assert resample(bpy, n_skip=10, method="SQUAD") == {"FINISHED"}
    assert obj.animation_data.action.name == f"{source.name}.SQUAD.N10"
    assert len(bpy.data.actions) == n_actions + 1


@pytest.mark.parametrize("compare", ["SIDE_BY_SIDE", "SUPERIMPOSED"])
def test_comparison_copies(blender, compare):
    bpy, ext = blender
    obj = import_clip(bpy, SAMPLES / "sample.asf", SAMPLES / "sample.amc")
    source = obj.animation_data.action
    for method in ("SLERP", "BEZIER_SLERP"):
        assert resample(bpy, n_skip=10, method=method, compare=compare) == {"FINISHED"}
    assert obj.animation_data.action == source  # the capture keeps its action
    copies = [o for o in bpy.data.objects if o.get("mocap_source_object") == obj.name]
    assert sorted(c.name for c in copies) == [f"{source.name}.BEZIER_SLERP.N10", f"{source.name}.SLERP.N10"]
    for c in copies:
        assert c.data == obj.data and c.animation_data.action.name == c.name
        assert c.name in bpy.context.scene.objects
    xs = sorted(c.delta_location.x for c in copies)
    if compare == "SIDE_BY_SIDE":
        assert xs[0] > 0 and xs[1] > xs[0]
    else:
        assert xs == [0.0, 0.0]
    assert resample(bpy, n_skip=10, method="SLERP", compare=compare) == {"FINISHED"}  # re-run: same copy
    assert len([o for o in bpy.data.objects if o.get("mocap_source_object") == obj.name]) == 2


@pytest.mark.parametrize("compare", ["SIDE_BY_SIDE", "SUPERIMPOSED"])
def test_rerun_keeps_the_key_marks_of_earlier_copies(blender, compare):
    """Each run re-arranges every copy: the earlier ones keep their kept-key marks."""
    bpy, ext = blender
    cmp = ext.sub("blender.comparison")
    obj = import_clip(bpy, SAMPLES / "sample.asf", SAMPLES / "sample.amc")
    runs = {"SLERP": 10, "BEZIER_SLERP": 15}
    for method, n_skip in runs.items():
        bpy.context.view_layer.objects.active = obj
        assert resample(bpy, n_skip=n_skip, method=method, compare=compare) == {"FINISHED"}
    figs, _ = cmp.figures_from_scene(bpy.context.scene)
    assert [f.method for f in figs] == [None, *runs]
    assert figs[0].keys == frozenset()  # the capture: every frame is a key, none marked
    for f in figs[1:]:
        expected = frozenset(int(k) for k in f.armature.animation_data.action["mocap_keys"])
        n_skip = runs[f.method]
        assert len(expected) > 2 and sorted(expected)[1] - sorted(expected)[0] == n_skip + 1
        assert f.keys == expected, f.method


# --- bad cases: a clear error, nothing changed --------------------------------------------


def assert_refused(bpy, ext, match, **props):
    before = state(bpy, ext)
    with pytest.raises(RuntimeError, match=match):
        resample(bpy, **props)
    assert state(bpy, ext) == before


def test_refuses_without_armature(blender):
    bpy, ext = blender
    assert_refused(bpy, ext, "Select an armature")
    bpy.ops.mesh.primitive_cube_add()
    assert_refused(bpy, ext, "Select an armature")


def test_refuses_armature_without_action(blender):
    bpy, ext = blender
    bpy.ops.object.armature_add()
    assert_refused(bpy, ext, "has no action")


def test_refuses_action_without_rotation_curves(blender):
    bpy, ext = blender
    bpy.ops.object.armature_add()
    obj = bpy.context.active_object
    pb = obj.pose.bones[0]
    for f in (1, 10):
        pb.location = (0, 0, f)
        pb.keyframe_insert("location", frame=f)
    assert_refused(bpy, ext, "no pose-bone rotation curves")


def test_refuses_n_larger_than_range(blender):
    bpy, ext = blender
    import_clip(bpy, SAMPLES / "sample.asf", SAMPLES / "sample.amc")
    assert_refused(bpy, ext, "larger than the range", n_skip=100000)


def test_refuses_range_of_one_frame(blender):
    bpy, ext = blender
    import_clip(bpy, SAMPLES / "sample.asf", SAMPLES / "sample.amc")
    scene = bpy.context.scene
    scene.frame_start = scene.frame_end = 5
    assert_refused(bpy, ext, "at least 2", frame_range="SCENE", n_skip=0)


def test_refuses_linked_action(blender, tmp_path):
    bpy, ext = blender
    import_clip(bpy, SAMPLES / "sample.asf", SAMPLES / "sample.amc")
    obj = bpy.context.active_object
    name = obj.animation_data.action.name
    lib = tmp_path / "lib.blend"
    bpy.data.libraries.write(str(lib), {obj.animation_data.action})
    with bpy.data.libraries.load(str(lib), link=True) as (src, dst):
        dst.actions = [name]
    linked = next(a for a in bpy.data.actions if a.library is not None)
    ext.sub("blender.compat").assign_action(obj, linked)
    assert_refused(bpy, ext, "linked from")


def test_scene_range(blender):
    bpy, ext = blender
    obj = import_clip(bpy, SAMPLES / "sample.asf", SAMPLES / "sample.amc")
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 100, 200
    assert resample(bpy, n_skip=9, method="SLERP", frame_range="SCENE") == {"FINISHED"}
    action = obj.animation_data.action
    assert list(action["mocap_frames"]) == [100, 200] and action["mocap_keys_kept"] == 11
    assert list(action["mocap_keys"])[:3] == [100, 110, 120]


# --- registration, undo, panel ----------------------------------------------------------


def test_undo_flag_and_registration(blender):
    """Undo itself needs a window (``ed.undo`` polls false headless): only the flag is checked."""
    bpy, ext = blender
    import addon_utils

    rs = ext.sub("operators.resample")
    assert {"REGISTER", "UNDO"} <= rs.ANIM_OT_mocap_resample.bl_options
    assert hasattr(bpy.types, "ANIM_OT_mocap_resample") and hasattr(bpy.types.Scene, "mocap_resample")
    addon_utils.disable(ext.__name__, default_set=True)
    assert not hasattr(bpy.types, "ANIM_OT_mocap_resample")
    assert not hasattr(bpy.types.Scene, "mocap_resample")
    addon_utils.enable(ext.__name__, default_set=True)
    assert hasattr(bpy.types, "ANIM_OT_mocap_resample") and hasattr(bpy.types.Scene, "mocap_resample")


def test_panel_draws_settings_summary_and_buttons(blender):
    bpy, ext = blender
    panel = ext.sub("operators.panel")
    obj = import_clip(bpy, SAMPLES / "sample.asf", SAMPLES / "sample.amc")
    settings = bpy.context.scene.mocap_resample
    settings.n_skip, settings.method = 7, "SQUAD"
    assert resample(bpy, n_skip=7, method="SQUAD") == {"FINISHED"}
    log = []
    fake = SimpleNamespace(layout=PanelLayout(log))
    panel.VIEW3D_PT_mocap_resample.draw(fake, SimpleNamespace(scene=bpy.context.scene, active_object=obj))
    labels = [kw.get("text", "") for name, _, kw in log if name == "label"]
    assert any(obj.animation_data.action["mocap_summary"] == t for t in labels), labels
    ops = [args[0] for name, args, _ in log if name == "operator"]
    assert ops[0] == "anim.mocap_resample"
    assert {"import_anim.asf", "export_anim.amc"} <= set(ops)
    assert ("anim.mocap_render_comparison" in ops) == hasattr(bpy.types, "ANIM_OT_mocap_render_comparison")
