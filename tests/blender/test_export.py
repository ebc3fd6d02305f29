"""AMC export: ASF + AMC → import → export AMC → parse gives back the input numbers."""

from __future__ import annotations

import continuity
import numpy as np
import pytest
from conftest import SAMPLES
from steps import armature, import_files

ANGLE_TOL = 1e-4  # degrees: what a round trip keeps
TRANSLATION_TOL = 1e-4  # ASF units (~6 µm on CMU)


def round_trip(bpy, ext, asf, amc, tmp_path, **options):
    """Worst exported − input: Euler angles (°, where), rotations (geodesic °), root (ASF units)."""
    assert import_files(bpy, asf, amc, **options) == {"FINISHED"}
    out = tmp_path / "out.amc"
    assert bpy.ops.export_anim.amc(filepath=str(out)) == {"FINISHED"}
    asf_mod, amc_mod = ext.sub("io_asf_amc.asf"), ext.sub("io_asf_amc.amc")
    skeleton = asf_mod.read_asf(str(asf))
    want = amc_mod.read_amc(str(amc), skeleton)
    got = amc_mod.read_amc(str(out), skeleton)
    assert got.n_frames == want.n_frames
    np.testing.assert_array_equal(got.frame_numbers, want.frame_numbers)
    assert got.bone_names == want.bone_names
    worst_angle, worst_t, where = 0.0, 0.0, None
    for name in want.bone_names:
        for j, dof in enumerate(want.dofs[name]):
            diff = np.abs(got.channel(name, dof) - want.channels[name][:, j]).max()
            if dof.startswith("t"):
                worst_t = max(worst_t, diff)
            elif diff > worst_angle:
                worst_angle, where = diff, f"{name}.{dof}"
    channels = ext.sub("interp.channels").Channels
    rot = ext.sub("interp.rotations")
    qa = channels.from_motion(skeleton, want).quaternions()
    qb = channels.from_motion(skeleton, got).quaternions()
    geodesic = np.degrees(rot.quat_angle(qa, qb)).max()
    out = channels.from_motion(skeleton, got)  # raw angles: no step another triple makes shorter
    no_keys = np.zeros(out.n_frames, bool)
    bad = continuity.violations(
        out.euler, out.orders, out.dof_mask, out.dof_mask.all(axis=1), no_keys, no_keys.astype(int), []
    )
    assert not bad, f"{amc.name}: " + "; ".join(bad[:6])
    return worst_angle, geodesic, worst_t, where


MODES = ["NATIVE", "QUATERNION"]


@pytest.mark.parametrize("mode", MODES)
def test_sample_round_trip(blender, tmp_path, mode):
    """Euler mode stores the ASF angles themselves: exact to float32, gimbal lock and 450° spin included.

    Quaternion mode: the root's middle angle crosses 90° and 270° and ends at
    exactly 450°, where a rotation does not tell how the first and third
    angles were split; the exporter follows their smooth path through the
    lock (``euler.smooth``): within 1e-4° too (2.5° before).
    """
    bpy, ext = blender
    a, g, t, where = round_trip(
        bpy, ext, SAMPLES / "sample.asf", SAMPLES / "sample.amc", tmp_path, rotate_mode=mode
    )
    print(f"round trip sample ({mode}): angles {a:.2e}° at {where}, rotation {g:.2e}°, root {t:.1e}")
    assert g < ANGLE_TOL and t < TRANSLATION_TOL
    assert a < ANGLE_TOL


#: Quaternion mode, float32 F-curves: 131_04-dance's root passes |cos β| = 0.0165 (β = 89.05°),
#: where the first/third split amplifies the float32 quaternion error ~60×: 1.6e-4° there.
QUATERNION_TOL = {"131_04-dance": 2e-4}


@pytest.mark.parametrize("mode", MODES)
def test_cmu_round_trip(blender, cmu_clip, tmp_path, mode):
    bpy, ext = blender
    asf, amc, _ = cmu_clip
    a, g, t, where = round_trip(bpy, ext, asf, amc, tmp_path, rotate_mode=mode)
    print(f"round trip {amc.stem} ({mode}): angles {a:.2e}° at {where}, rotation {g:.2e}°, root {t:.1e}")
    assert g < ANGLE_TOL and t < TRANSLATION_TOL
    assert a < (ANGLE_TOL if mode == "NATIVE" else QUATERNION_TOL.get(amc.stem, ANGLE_TOL))


def test_export_3dof_and_header(blender, tmp_path):
    bpy, ext = blender
    asf, amc = SAMPLES / "sample.asf", SAMPLES / "sample.amc"
    assert import_files(bpy, asf, amc) == {"FINISHED"}
    out = tmp_path / "out.amc"
    assert bpy.ops.export_anim.amc(filepath=str(out), joint_dofs="ALL") == {"FINISHED"}
    text = out.read_text()
    assert ":FORCE-ALL-JOINTS-BE-3DOF" in text and ":DEGREES" in text
    skeleton = ext.sub("io_asf_amc.asf").read_asf(str(asf))
    got = ext.sub("io_asf_amc.amc").read_amc(str(out), skeleton)
    assert got.force_3dof and got.dofs["ltibia"] == ("rx", "ry", "rz")
    assert np.abs(got.channel("ltibia", "ry")).max() < 1e-9  # absent dofs stay exactly 0


def test_export_needs_an_acclaim_armature(blender, tmp_path):
    bpy, _ = blender
    with pytest.raises(RuntimeError):
        bpy.ops.export_anim.amc(filepath=str(tmp_path / "x.amc"))
    bpy.ops.object.armature_add()
    assert not bpy.ops.export_anim.amc.poll()


def test_read_write_channels_api(blender):
    """read_channels → write_action into a new action reproduces the keys (the resampler's path)."""
    bpy, ext = blender
    action_mod = ext.sub("blender.fcurves")
    assert import_files(bpy, SAMPLES / "sample.asf", SAMPLES / "sample.amc") == {"FINISHED"}
    obj = armature(bpy)
    first = obj.animation_data.action
    channels = action_mod.read_channels(obj, first)
    assert channels.names[0] == "root" and channels.euler.shape == (480, len(channels.names), 3)
    copy = bpy.data.actions.new("copy")
    action_mod.write_action(obj, copy, channels, quaternions=channels.quaternions())
    assert obj.animation_data.action == copy
    again = action_mod.read_channels(obj, copy)
    assert np.abs(again.euler - channels.euler).max() < 1e-4
    assert np.abs(again.translation - channels.translation).max() < 1e-4
