"""Bone-space tracks (``interp.tracks``): the curve families and refills equal ``interp.methods``."""

import numpy as np
import pytest
from conftest import SAMPLES

from mocap_interp.interp import keyframes, methods, tracks
from mocap_interp.interp import rotations as rot
from mocap_interp.interp.channels import Channels
from mocap_interp.io_asf_amc.amc import read_amc
from mocap_interp.io_asf_amc.asf import read_asf


@pytest.fixture(scope="module")
def sample():
    skeleton = read_asf(str(SAMPLES / "sample.asf"))
    return Channels.from_motion(skeleton, read_amc(str(SAMPLES / "sample.amc"), skeleton))


def test_bone_space_matches_joint_space_families(sample):
    """Bone-space refill with a method's curve = interp.methods on the same quaternions."""
    schedule = keyframes.uniform(sample.n_frames, 9)
    q_ref = methods.run(sample, schedule, "SQUAD").rotations
    got = tracks.refill(q_ref, schedule, methods.METHODS["SQUAD"].curve, methods.SPHERE)
    assert np.abs(rot.quat_angle(got, q_ref)).max() < 1e-9


@pytest.mark.parametrize(
    "method", [m for m, spec in methods.METHODS.items() if spec.rotation == "quaternion"]
)
def test_quaternion_tracks_equal_methods(sample, method):
    """Quaternion tracks of the joint rotations: the result = interp.methods, keys bit for bit."""
    schedule = keyframes.uniform(sample.n_frames, 9)
    q = sample.quaternions()
    rotating = sample.dof_mask.any(axis=1)
    src = [tracks.Track(n, "QUATERNION", q[:, b]) for b, n in enumerate(sample.names) if rotating[b]]
    src[0].location = sample.translation
    out, geo = tracks.interpolate_tracks(src, schedule, method)
    result = methods.run(sample, schedule, method)
    got = np.stack([t.rotation for t in out], axis=1)
    assert np.degrees(rot.quat_angle(got, result.rotations[:, rotating])).max() < 1e-9
    keep = ~schedule.dropped
    assert np.array_equal(got[keep], q[keep][:, rotating])
    assert np.abs(out[0].location - result.translation).max() < 1e-9
    assert geo.shape == (int(schedule.dropped.sum()), int(rotating.sum()))
