"""Against the public C++ implementations (../shared/reference, 135_06, N = 40, mocapPlayer mode)."""

import numpy as np
import pytest
from conftest import MOCAP, REFERENCE, need_shared

from mocap_interp.interp import keyframes, methods, metrics
from mocap_interp.interp.channels import Channels
from mocap_interp.io_asf_amc.amc import read_amc
from mocap_interp.io_asf_amc.asf import read_asf

FOUR = ["linear_euler", "bezier_euler", "slerp", "bezier_slerp"]


@pytest.fixture(scope="module")
def clip():
    skeleton = read_asf(need_shared(MOCAP / "135-martialArts.asf"))
    motion = read_amc(need_shared(MOCAP / "135_06-martialArts.amc"), skeleton)
    channels = Channels.from_motion(skeleton, motion)
    return skeleton, channels, keyframes.uniform(channels.n_frames, 40, keep_last=False)


@pytest.mark.parametrize("method", FOUR)
def test_matches_reference(clip, method):
    skeleton, channels, schedule = clip
    ref_path = need_shared(REFERENCE / f"135_06-martialArts.{method}.N40.amc")
    ref = Channels.from_motion(skeleton, read_amc(ref_path, skeleton))
    assert ref.n_frames == channels.n_frames
    result = methods.run(channels, schedule, method)
    rotating = channels.dof_mask.any(axis=1)
    truth = ref.quaternions()[:, rotating]
    euler_out = result.channels(full_3dof=True)  # what the mocapPlayer-mode AMC holds
    for rotations in (result.rotations, euler_out.quaternions()):
        err = metrics.geodesic_degrees(rotations[:, rotating], truth)
        within = (err < 0.01).mean()
        required = 1.0 if "euler" in method else 0.997
        assert within >= required, f"{method}: {within:.4%} within 0.01°, max {err.max():.4f}°"
    np.testing.assert_allclose(result.translation, ref.translation, atol=1e-4, rtol=0)
    # Euler methods: the numbers themselves agree (raw unwrapped values, file precision).
    if "euler" in method:
        mask = np.broadcast_to(channels.dof_mask, ref.euler.shape)
        np.testing.assert_allclose(euler_out.euler[mask], ref.euler[mask], atol=1e-3, rtol=1e-5)
