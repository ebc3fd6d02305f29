"""Fill Gaps and Find Glitches (issue 24) on the installed extension, as a user runs them.

The user deletes keys of some bones in the Graph Editor (keyframe points
removed from those bones' curves), runs Fill Gaps and looks at the pose:
Blender's own pose (``scene.frame_set``, pose-bone heads and tails) on the
refilled frames against the capture as imported, and the joint rotations
Blender evaluates against ``interp.gaps.fill`` on the AMC file (bpy-free).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import MOCAP, need_shared
from steps import PanelLayout, action_hash, blender_points, evaluated_pose, import_clip

from mocap_interp.interp import gaps as G
from mocap_interp.interp import glitches
from mocap_interp.interp.channels import Channels
from mocap_interp.interp.kinematics import chain, cm_per_unit, forward_kinematics
from mocap_interp.io_asf_amc.amc import read_amc
from mocap_interp.io_asf_amc.asf import read_asf

GAP_BONES = ("lfemur", "ltibia")
FIRST, LAST = 200, 239  # scene frames (= AMC frames: the import starts at frame 1)


def walk():
    return need_shared(MOCAP / "07-walk.asf"), need_shared(MOCAP / "07_05-walk.amc")


def fill_gaps(bpy, **props):
    return bpy.ops.anim.mocap_fill_gaps(**props)


def bone_curves(ext, action, bone):
    prefix = f'pose.bones["{bone}"].'
    return [fc for fc in ext.sub("blender.compat").fcurves(action) if fc.data_path.startswith(prefix)]


def delete_keys(ext, action, bones, first, last) -> int:
    """Remove the keys on frames ``first..last`` of ``bones``' curves (the Graph Editor's Delete)."""
    n = 0
    for bone in bones:
        for fc in bone_curves(ext, action, bone):
            points = fc.keyframe_points
            at = [i for i, p in enumerate(points) if first <= p.co[0] <= last]
            for i in reversed(at):  # from the end: a removal shifts the points after it
                points.remove(points[i], fast=True)
                n += 1
            fc.update()
    return n


def all_keys(ext, action) -> dict:
    """``{(data_path, index): (frames, values)}`` of every curve (float32, as stored)."""
    out = {}
    for fc in ext.sub("blender.compat").fcurves(action):
        co = np.empty(2 * len(fc.keyframe_points), dtype=np.float32)
        fc.keyframe_points.foreach_get("co", co)
        out[(fc.data_path, fc.array_index)] = (co[0::2].copy(), co[1::2].copy())
    return out


def core_fill(asf, amc, bones, first, last, method="AUTO"):
    """``interp.gaps.fill`` on the files (0-based AMC frames), its MPJPE on the gap frames (cm)."""
    skeleton = read_asf(str(asf))
    ch = Channels.from_motion(skeleton, read_amc(str(amc), skeleton))
    gaps = [G.Gap(b, first - 1, last - 1) for b in bones]
    # as Fill Gaps on an ASF armature: world-rotation curves, a bone's three Euler slots
    result = G.fill(ch, gaps, method, full_3dof=True, chain=chain(skeleton, ch.names))
    frames = np.arange(first - 1, last)
    truth = forward_kinematics(skeleton, ch)[frames]
    got = forward_kinematics(skeleton, result.channels, rotations_q=result.rotations)[frames]
    mpjpe = (np.linalg.norm(truth - got, axis=-1) * cm_per_unit(skeleton)).mean()
    return result, ch.names, float(mpjpe)


def pose_names(obj):
    return [b.name for b in obj.data.bones]


@pytest.mark.parametrize(
    "rotate_mode, bones",
    [("QUATERNION", GAP_BONES), ("NATIVE", (*GAP_BONES, "lfoot"))],  # lfoot: Euler angles by continuity
)
def test_deleted_keys_come_back(blender, rotate_mode, bones):
    """Keys of lfemur + ltibia (+ lfoot, whose bone frame is no axis permutation of its joint's) deleted
    over 200-239, Fill Gaps (Auto) in place: the pose on those frames within 2 cm of the capture, as the
    core fills the AMC; every other key as imported."""
    bpy, ext = blender
    asf, amc = walk()
    obj = import_clip(bpy, asf, amc, rotate_mode=rotate_mode)
    action = obj.animation_data.action
    names = pose_names(obj)
    frames = np.arange(FIRST, LAST + 1)
    truth = blender_points(bpy, obj, names, frames)
    before = all_keys(ext, action)
    assert delete_keys(ext, action, bones, FIRST, LAST) == 40 * sum(
        len(bone_curves(ext, action, b)) for b in bones
    )
    assert fill_gaps(bpy, source="MISSING", method="AUTO") == {"FINISHED"}
    assert obj.animation_data.action == action  # in place
    after = all_keys(ext, action)
    assert set(after) == set(before)
    for path, (t, v) in before.items():
        t2, v2 = after[path]
        assert np.array_equal(t2, t), path  # a key on every frame again, no duplicate
        gap_bone = any(f'["{b}"]' in path[0] for b in bones)
        keep = (t < FIRST) | (t > LAST) | (not gap_bone)
        bad = np.flatnonzero(v2[keep] != v[keep])
        assert not len(bad), (path, t[keep][bad][:10], v[keep][bad][:5], v2[keep][bad][:5])
        if gap_bone and "rotation_euler" in path[0]:  # no turn or branch change into or out of the gap
            near = (t >= FIRST - 1) & (t <= LAST + 1)
            steps = np.abs(np.diff(v2[near])).max()
            assert steps < max(2 * np.abs(np.diff(v[near])).max(), 0.02), (path, steps)
    got = blender_points(bpy, obj, names, frames)
    mpjpe = np.linalg.norm(got - truth, axis=-1).mean(axis=1)
    result, amc_names, core_mpjpe = core_fill(asf, amc, bones, FIRST, LAST)
    print(f"{rotate_mode}: Blender MPJPE {mpjpe.mean():.3f} cm (worst frame {mpjpe.max():.3f}), "
          f"core {core_mpjpe:.3f} cm, {result.filled[0].method}")  # fmt: skip
    assert mpjpe.mean() < 2.0
    assert mpjpe.mean() == pytest.approx(core_mpjpe, rel=0.25)  # heads and tails vs joints: near, not equal
    # the rotations Blender evaluates are the core's fill of the AMC (float32 keys apart)
    rot = ext.sub("interp.rotations")
    q, _, jf = evaluated_pose(bpy, ext, obj, frames)
    idx = [amc_names.index(n) for n in jf.names]
    deg = np.degrees(rot.quat_angle(q, result.rotations[frames - 1][:, idx]))
    assert deg.max() < 0.05, deg.max()
    lines = list(action["mocap_fill_gaps"])
    assert lines == [f"{', '.join(bones)} {FIRST}-{LAST} (40): {result.filled[0].method}"]
    assert action["mocap_fill_summary"].startswith(f"1 gap filled ({40 * len(bones)} bone frames, in place)")


def test_new_action_leaves_the_source(blender):
    """Option New Action: a new action ``<source>.filled`` on the armature, the source's keys unchanged
    (gaps included) and kept with a fake user; Euler methods too."""
    bpy, ext = blender
    asf, amc = walk()
    obj = import_clip(bpy, asf, amc)
    source = obj.animation_data.action
    delete_keys(ext, source, ("rhumerus",), 100, 119)
    delete_keys(ext, source, ("root",), 300, 304)
    digest = action_hash(ext, source)
    assert fill_gaps(bpy, source="MISSING", method="LINEAR_EULER", new_action=True) == {"FINISHED"}
    action = obj.animation_data.action
    assert action != source and action.name == f"{source.name}.filled"
    assert action["mocap_filled_from"] == source.name and source.use_fake_user
    assert action_hash(ext, source) == digest
    lines = list(action["mocap_fill_gaps"])
    assert lines == [
        "rhumerus 100-119 (20): LINEAR_EULER",
        "root 300-304 (5): LINEAR_EULER",
    ], lines
    keys = all_keys(ext, action)
    for path, (t, _v) in keys.items():
        assert np.array_equal(t, np.arange(1, 518, dtype=np.float32)), path
    # the root's location came back too: a straight line between the keys around (linear Euler)
    loc = [keys[('pose.bones["root"].location', i)][1][298:305] for i in range(3)]
    for v in loc:
        assert np.allclose(np.diff(v), (v[-1] - v[0]) / 6, atol=1e-5)
    # a second run from the source makes another action, it does not replace the first
    ext.sub("blender.compat").assign_action(obj, source)
    assert fill_gaps(bpy, method="SLERP", new_action=True) == {"FINISHED"}
    second = obj.animation_data.action
    assert second not in (source, action) and second.name.startswith(f"{source.name}.filled.")
    assert bpy.data.actions.get(action.name) == action and action_hash(ext, source) == digest


def test_selected_bones_over_a_range(blender):
    """Source Selected Bones: only the selected bones' keys on the range change; the range's ends kept."""
    bpy, ext = blender
    asf, amc = walk()
    obj = import_clip(bpy, asf, amc)
    action = obj.animation_data.action
    before = all_keys(ext, action)
    compat_select(bpy, obj, {"rradius"})
    assert fill_gaps(bpy, source="SELECTED", frame_start=50, frame_end=59, method="SLERP") == {"FINISHED"}
    after = all_keys(ext, action)
    changed = {p for p in before if not np.array_equal(before[p][1], after[p][1])}
    assert changed and all('["rradius"]' in p for p, _i in changed)
    for path in changed:
        diff = np.flatnonzero(before[path][1] != after[path][1])
        assert diff.min() >= 49 and diff.max() <= 58, path
    assert list(action["mocap_fill_gaps"]) == ["rradius 50-59 (10): SLERP"]
    # the progress the operator shows: rising with the gaps filled, done once keyed
    fill = ext.sub("blender.fill")
    delete_keys(ext, action, ("lhumerus", "lradius"), 100, 109)
    delete_keys(ext, action, ("rfemur",), 300, 329)
    seen = []
    fill.run(bpy.context, fill.plan(bpy.context, source="MISSING", method="CUBIC_QUAT"), progress=seen.append)
    assert len(seen) == 3 and seen == sorted(seen) and 0 < seen[0] < seen[1] < 1.0 == seen[-1], seen


def compat_select(bpy, obj, names) -> None:
    """Select exactly the pose bones ``names`` (``PoseBone.select`` on 5.0, ``Bone.select`` before)."""
    if "select" in bpy.types.PoseBone.bl_rna.properties:
        for pb in obj.pose.bones:
            pb.select = pb.name in names
    else:
        for b in obj.data.bones:
            b.select = b.name in names


def inject_pop(ext, action, bone, frames, degrees=60.0):
    """Turn ``bone`` by ``degrees`` about its bone's x axis on ``frames`` (its quaternion curves' values)."""
    rot = ext.sub("interp.rotations")
    curves = sorted(bone_curves(ext, action, bone), key=lambda fc: fc.array_index)
    co = [np.empty(2 * len(fc.keyframe_points), dtype=np.float32) for fc in curves]
    for fc, c in zip(curves, co, strict=True):
        fc.keyframe_points.foreach_get("co", c)
    q = np.stack([c[1::2] for c in co], -1).astype(np.float64)
    t = co[0][0::2]
    at = np.isin(t, np.asarray(frames, dtype=np.float32))
    a = np.radians(degrees) / 2
    turn = np.array([np.cos(a), np.sin(a), 0.0, 0.0])
    q[at] = rot.quat_multiply(q[at], turn)
    for i, (fc, c) in enumerate(zip(curves, co, strict=True)):
        c[1::2] = q[:, i]
        fc.keyframe_points.foreach_set("co", c)
        fc.update()


def selected_frames(ext, action, bone) -> set:
    out = set()
    for fc in bone_curves(ext, action, bone):
        sel = np.empty(len(fc.keyframe_points), dtype=bool)
        fc.keyframe_points.foreach_get("select_control_point", sel)
        co = np.empty(2 * len(sel), dtype=np.float32)
        fc.keyframe_points.foreach_get("co", co)
        out |= set(co[0::2][sel].astype(int).tolist())
    return out


def test_find_glitches_selects_a_pop_and_fill_repairs_it(blender):
    """Find Glitches on the clip as imported selects what ``interp.glitches.find`` finds in the AMC file
    (07_05 has a few: toes, a hand); a 60° pop on 3 frames of lfemur adds exactly those keys; Fill Gaps
    with source Glitches puts the bone back near the capture."""
    bpy, ext = blender
    asf, amc = walk()
    obj = import_clip(bpy, asf, amc)
    action = obj.animation_data.action
    names = pose_names(obj)
    skeleton = read_asf(str(asf))
    ch = Channels.from_motion(skeleton, read_amc(str(amc), skeleton))
    expected: dict = {}
    for g in glitches.find(ch, skeleton=skeleton):
        expected.setdefault(g.bone, set()).update(range(g.first + 1, g.last + 2))  # scene frames
    pop = [301, 302, 303]
    truth = blender_points(bpy, obj, names, pop)
    assert bpy.ops.anim.mocap_find_glitches() == {"FINISHED"}
    assert {n: selected_frames(ext, action, n) for n in names} == {n: expected.get(n, set()) for n in names}
    inject_pop(ext, action, "lfemur", pop)
    assert bpy.ops.anim.mocap_find_glitches() == {"FINISHED"}
    expected["lfemur"] = set(pop)
    assert {n: selected_frames(ext, action, n) for n in names} == {n: expected.get(n, set()) for n in names}
    n_pops = len(glitches.find(ch, skeleton=skeleton)) + 1
    assert action["mocap_glitch_summary"].startswith(f"{n_pops} glitches ("), action["mocap_glitch_summary"]
    broken = np.linalg.norm(blender_points(bpy, obj, names, pop) - truth, axis=-1).mean()
    assert fill_gaps(bpy, source="GLITCHES") == {"FINISHED"}
    fixed = np.linalg.norm(blender_points(bpy, obj, names, pop) - truth, axis=-1).mean()
    print(f"pop: {broken:.2f} cm broken, {fixed:.3f} cm filled")
    assert fixed < 0.5 and broken > 2.0
    assert f"lfemur 301-303 (3): {G.AUTO_SPLINE}" in list(action["mocap_fill_gaps"])


def test_reviewed_selection_fills_only_the_selected_keys(blender):
    """Find Glitches, then the user deselects all but the pop's keys (review) and fills Selected Keys:
    only lfemur 301-303 change, and the key types of the refilled keys are ordinary keyframes."""
    bpy, ext = blender
    asf, amc = walk()
    obj = import_clip(bpy, asf, amc)
    action = obj.animation_data.action
    inject_pop(ext, action, "lfemur", [301, 302, 303])
    before = all_keys(ext, action)
    assert bpy.ops.anim.mocap_find_glitches() == {"FINISHED"}
    for fc in ext.sub("blender.compat").fcurves(action):  # the review: the other finds are real moves
        if '["lfemur"]' not in fc.data_path:
            fc.keyframe_points.foreach_set("select_control_point", np.zeros(len(fc.keyframe_points), bool))
    assert fill_gaps(bpy, source="SELECTED_KEYS") == {"FINISHED"}
    after = all_keys(ext, action)
    for path, (t, v) in before.items():
        changed = set(t[after[path][1] != v].astype(int).tolist())
        assert changed <= ({301, 302, 303} if '["lfemur"]' in path[0] else set()), (path, changed)
        assert changed or '["lfemur"]' not in path[0], path
    assert list(action["mocap_fill_gaps"]) == [f"lfemur 301-303 (3): {G.AUTO_SPLINE}"]
    fc = bone_curves(ext, action, "lfemur")[0]
    assert {fc.keyframe_points[i].type for i in range(299, 304)} == {"KEYFRAME"}


@pytest.mark.parametrize("rotate_mode", ["NATIVE", "QUATERNION"])
def test_bvh_import_bone_space(blender, tmp_path, rotate_mode):
    """Blender's own BVH import of 07_05 (Euler or Quaternion bones, a location curve on every bone):
    keys of lfemur + ltibia (200-239) and of the root (300-309, rotation and location) deleted and
    filled in bone space come back within 2 cm; every other key as imported; a 60° pop is found."""
    bpy, ext = blender
    asf, amc = walk()
    import_clip(bpy, asf, amc)
    bvh = tmp_path / "walk.bvh"
    assert bpy.ops.export_anim.bvh(filepath=str(bvh), frame_start=1, frame_end=517) == {"FINISHED"}
    assert bpy.ops.import_anim.bvh(filepath=str(bvh), frame_start=1, rotate_mode=rotate_mode) == {"FINISHED"}
    obj = bpy.context.active_object
    action = obj.animation_data.action
    assert not ext.sub("blender.armature").is_acclaim_armature(obj)
    names = pose_names(obj)
    frames = np.r_[FIRST : LAST + 1, 300:310]
    truth = blender_points(bpy, obj, names, frames)
    # the fill's world rotations (its chain of the rest pose) turn each bone as Blender poses it
    c = ext.sub("blender.fill").read(bpy.context)
    at = frames - int(c.frames[0])
    world = c.chain.world(c.channels.quaternions()[at])
    ends = c.chain.positions(world, np.zeros((len(at), 3)))
    has_parent = [b for b in range(len(c.bones)) if c.chain.parents[b] >= 0]
    got = (ends[:, has_parent] - ends[:, c.chain.parents[has_parent]]) @ np.array(obj.matrix_world)[:3, :3].T
    index = {n: i for i, n in enumerate(names)}
    want = np.stack(
        [truth[:, len(names) + index[c.bones[b]]] - truth[:, index[c.bones[b]]] for b in has_parent], 1
    )
    cosine = np.sum(got * want, axis=-1) / np.linalg.norm(got, axis=-1) / np.linalg.norm(want, axis=-1)
    assert np.degrees(np.arccos(np.clip(cosine, -1, 1))).max() < 0.01
    before = all_keys(ext, action)
    delete_keys(ext, action, GAP_BONES, FIRST, LAST)
    delete_keys(ext, action, ("root",), 300, 309)
    assert fill_gaps(bpy, source="MISSING", method="AUTO") == {"FINISHED"}
    after = all_keys(ext, action)
    for path, (t, v) in before.items():
        t2, v2 = after[path]
        assert np.array_equal(t2, t), path
        if any(f'["{b}"]' in path[0] for b in GAP_BONES):
            keep = (t < FIRST) | (t > LAST)
        elif '["root"]' in path[0]:
            keep = (t < 300) | (t > 309)
        else:
            keep = np.ones(len(t), dtype=bool)
        assert np.array_equal(v2[keep], v[keep]), path
    got = blender_points(bpy, obj, names, frames)
    mpjpe = np.linalg.norm(got - truth, axis=-1).mean(axis=1)
    lines = list(action["mocap_fill_gaps"])
    print(f"BVH {rotate_mode}: MPJPE {mpjpe[:40].mean():.3f} cm (lfemur, ltibia), "
          f"{mpjpe[40:].mean():.3f} cm (root); {lines}")  # fmt: skip
    assert mpjpe[:40].mean() < 2.0 and mpjpe[40:].mean() < 2.0
    assert lines[0].startswith(f"lfemur, ltibia {FIRST}-{LAST} (40): ") and lines[1].startswith(
        "root 300-309"
    )
    if rotate_mode == "QUATERNION":
        inject_pop(ext, action, "rfemur", [101, 102, 103])
        assert bpy.ops.anim.mocap_find_glitches() == {"FINISHED"}
        assert selected_frames(ext, action, "rfemur") == {101, 102, 103}


def reports(bpy, op, **props):
    """The operator's result and its report line, as Blender shows it (the last info/error report)."""
    try:
        return op(**props), ""
    except RuntimeError as exc:  # an ERROR report raises from bpy.ops
        return {"CANCELLED"}, str(exc).strip()


def test_bad_cases_refused_in_one_line(blender):
    bpy, ext = blender
    asf, amc = walk()
    bpy.ops.mesh.primitive_cube_add()
    result, message = reports(bpy, bpy.ops.anim.mocap_fill_gaps)
    assert result == {"CANCELLED"} and "Select an armature with an action" in message and "mesh" in message
    assert "\n" not in message.split("Error: ", 1)[-1]
    obj = import_clip(bpy, asf, amc)
    action = obj.animation_data.action
    digest = action_hash(ext, action)
    result, message = reports(bpy, bpy.ops.anim.mocap_fill_gaps, source="MISSING")
    assert result == {"CANCELLED"} and "No gaps in" in message
    result, message = reports(bpy, bpy.ops.anim.mocap_fill_gaps, source="SELECTED_KEYS")
    assert result == {"CANCELLED"} and "Every key of root is selected" in message  # as imported
    compat_select(bpy, obj, {"lfemur"})
    result, message = reports(bpy, bpy.ops.anim.mocap_fill_gaps, source="SELECTED", frame_start=1,
                              frame_end=517)  # fmt: skip
    assert result == {"CANCELLED"} and "lfemur has no known frame around frames 1-517" in message
    result, message = reports(bpy, bpy.ops.anim.mocap_fill_gaps, source="SELECTED", frame_start=500,
                              frame_end=600)  # fmt: skip
    assert result == {"CANCELLED"} and "outside" in message
    compat_select(bpy, obj, set())
    result, message = reports(bpy, bpy.ops.anim.mocap_fill_gaps, source="SELECTED", frame_start=5,
                              frame_end=9)  # fmt: skip
    assert result == {"CANCELLED"} and "No selected bone" in message
    assert action_hash(ext, action) == digest  # nothing changed by the refusals
    sparse = bpy.data.actions.new("hand-keyed")  # a few keys: no capture to fill
    for i, value in enumerate((1.0, 0.0, 0.0, 0.0)):
        ext.sub("blender.fcurves").key_curve(
            sparse, 'pose.bones["lfemur"].rotation_quaternion', i, "lfemur", [1, 50, 100], [value] * 3
        )
    ext.sub("blender.compat").assign_action(obj, sparse)
    result, message = reports(bpy, bpy.ops.anim.mocap_fill_gaps, source="MISSING")
    assert result == {"CANCELLED"} and "has keys on 3 of its 100 frames" in message


def test_undo_restores_the_action(blender):
    """In place with undo: the operator is registered with UNDO (the UI pushes an undo step after it);
    Edit > Undo after a fill brings back the action with its deleted keys, a second undo the deletion's.

    Headless, ``ed.undo`` polls false but runs in the window's context; ``bpy.ops`` called from a
    script pushes no undo step for any operator (``object.location_clear`` neither), so the test
    pushes the steps the UI pushes."""
    bpy, ext = blender
    fill_op = ext.sub("operators.fill")
    assert {"REGISTER", "UNDO"} <= fill_op.ANIM_OT_mocap_fill_gaps.bl_options
    assert {"REGISTER", "UNDO"} <= fill_op.ANIM_OT_mocap_find_glitches.bl_options
    bpy.ops.wm.read_homefile(use_factory_startup=True)  # a window: what undo runs in
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)
    asf, amc = walk()
    obj = import_clip(bpy, asf, amc)
    name = obj.name
    imported = action_hash(ext, obj.animation_data.action)
    bpy.ops.ed.undo_push(message="Import")
    delete_keys(ext, obj.animation_data.action, GAP_BONES, FIRST, LAST)
    bpy.ops.ed.undo_push(message="Delete Keyframes")
    deleted = action_hash(ext, obj.animation_data.action)
    assert fill_gaps(bpy) == {"FINISHED"}
    bpy.ops.ed.undo_push(message="Fill Gaps")  # what the UI does after an UNDO operator
    filled = action_hash(ext, bpy.data.objects[name].animation_data.action)
    assert filled not in (deleted, imported)
    win = bpy.context.window_manager.windows[0]

    def undo():
        with bpy.context.temp_override(window=win, area=win.screen.areas[0]):
            assert bpy.ops.ed.undo() == {"FINISHED"}
        return action_hash(ext, bpy.data.objects[name].animation_data.action)  # undo reloads the data

    assert undo() == deleted
    assert undo() == imported


def test_panel_draws_fill_settings_and_summary(blender):
    bpy, ext = blender
    panel = ext.sub("operators.panel")
    asf, amc = walk()
    obj = import_clip(bpy, asf, amc)
    delete_keys(ext, obj.animation_data.action, ("lhand",), 10, 14)
    assert bpy.ops.anim.mocap_find_glitches() == {"FINISHED"}
    assert fill_gaps(bpy) == {"FINISHED"}
    log = []
    fake = SimpleNamespaceLayout(log)
    panel.VIEW3D_PT_mocap_fill.draw(fake, _context(bpy, obj))
    labels = [kw.get("text", "") for name, _, kw in log if name == "label"]
    assert "lhand 10-14 (5): CUBIC_QUAT" in labels, labels
    assert obj.animation_data.action["mocap_fill_summary"] in labels
    assert any(t.startswith("7 glitches (2 dropout, 5 pop) on ") for t in labels), labels
    ops = [args[0] for name, args, _ in log if name == "operator"]
    assert ops == ["anim.mocap_find_glitches", "anim.mocap_fill_gaps"]
    props = [args[1] for name, args, _ in log if name == "prop"]
    assert "frame_start" not in props and "source" in props and "new_action" in props


class SimpleNamespaceLayout:
    def __init__(self, log):
        self.layout = PanelLayout(log)


def _context(bpy, obj):
    from types import SimpleNamespace

    return SimpleNamespace(scene=bpy.context.scene, active_object=obj)
