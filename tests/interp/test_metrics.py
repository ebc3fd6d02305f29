"""Forward kinematics, geodesic angle, MPJPE, and the quality targets on the CMU clips."""

import numpy as np
import pytest
from conftest import CMU_CLIPS, MOCAP, need_shared
from scipy.spatial.transform import Rotation

from mocap_interp.interp import keyframes, kinematics, methods, metrics
from mocap_interp.interp import rotations as R
from mocap_interp.interp.channels import Channels
from mocap_interp.io_asf_amc.amc import read_amc
from mocap_interp.io_asf_amc.asf import read_asf


def load(asf, amc):
    skeleton = read_asf(need_shared(MOCAP / asf))
    return skeleton, Channels.from_motion(skeleton, read_amc(need_shared(MOCAP / amc), skeleton))


@pytest.fixture(scope="module")
def martial():
    return load("135-martialArts.asf", "135_06-martialArts.amc")


def simple_fk(skeleton, channels, frame):
    """mocapPlayer's formulation, one frame, scipy rotations: G_b = G_parent · C_p⁻¹ · C_b · L_b,
    bone vector G_b · C_b⁻¹ · direction · length."""
    deg = skeleton.to_degrees
    C, G, end = {}, {}, {}
    for b, name in enumerate(channels.names):
        L = Rotation.from_euler("xyz", channels.euler[frame, b], degrees=True).as_matrix()
        if name == "root":
            C[name] = Rotation.from_euler("xyz", deg(skeleton.root.orientation), degrees=True).as_matrix()
            G[name] = C[name] @ L
            end[name] = np.asarray(skeleton.root.position) + channels.translation[frame]
            continue
        bone = skeleton.bones[name]
        C[name] = Rotation.from_euler("xyz", deg(bone.axis), degrees=True).as_matrix()
        p = bone.parent
        G[name] = G[p] @ C[p].T @ C[name] @ L
        end[name] = end[p] + G[name] @ C[name].T @ (np.asarray(bone.direction) * bone.length)
    return np.array([end[n] for n in channels.names])


def test_fk_matches_simple_per_frame_fk(martial):
    skeleton, channels = martial
    assert all(b.axis_order == "XYZ" for b in skeleton.bones.values())
    pos = kinematics.forward_kinematics(skeleton, channels)
    assert pos.shape == (channels.n_frames, channels.n_bones, 3)
    for f in (0, 1, 777, 1800, channels.n_frames - 1):
        np.testing.assert_allclose(pos[f], simple_fk(skeleton, channels, f), atol=1e-9)
    via_q = kinematics.forward_kinematics(skeleton, channels, rotations_q=channels.quaternions())
    np.testing.assert_allclose(via_q, pos, atol=1e-9)


def test_fk_rest_pose_is_directions_times_lengths(martial):
    skeleton, channels = martial
    rest = Channels(
        channels.names,
        np.zeros((1,) + channels.euler.shape[1:]),
        channels.dof_mask,
        channels.orders,
        np.zeros((1, 3)),
    )
    pos = kinematics.forward_kinematics(skeleton, rest)[0]
    b = channels.index("ltibia")
    parent = channels.index("lfemur")
    bone = skeleton.bones["ltibia"]
    np.testing.assert_allclose(pos[b] - pos[parent], np.asarray(bone.direction) * bone.length, atol=1e-12)
    assert kinematics.cm_per_unit(skeleton) == pytest.approx(2.54 / 0.45)


def test_geodesic_vs_scipy():
    rng = np.random.default_rng(7)
    a, b = R.quat_normalize(rng.normal(size=(500, 4))), R.quat_normalize(rng.normal(size=(500, 4)))
    sa = Rotation.from_quat(a[:, [1, 2, 3, 0]])
    sb = Rotation.from_quat(b[:, [1, 2, 3, 0]])
    ref = np.degrees((sa.inv() * sb).magnitude())
    np.testing.assert_allclose(metrics.geodesic_degrees(a, b), ref, atol=1e-9)
    np.testing.assert_allclose(metrics.geodesic_degrees(a, -b), ref, atol=1e-9)
    np.testing.assert_allclose(
        metrics.geodesic_degrees_matrix(sa.as_matrix(), sb.as_matrix()), ref, atol=1e-5
    )
    tiny = R.quat_multiply(a, R.euler_to_quat(np.array([1e-9, 0, 0]), "XYZ"))
    np.testing.assert_allclose(metrics.geodesic_degrees(a, tiny), np.degrees(1e-9), rtol=1e-5)


def test_summary():
    s = metrics.Summary.of(np.arange(101.0))
    assert (s.mean, s.p95, s.max) == (50.0, 95.0, 100.0)
    assert metrics.Summary.of([]).max == 0.0


def test_evaluation_counts_dropped_frames_only(martial):
    skeleton, channels = martial
    ev = metrics.Evaluator(skeleton, channels)
    s = keyframes.uniform(channels.n_frames, 40, keep_last=False)
    e = ev.evaluate(s, "slerp")
    assert e.n_dropped == s.dropped.sum() and e.method == "SLERP"
    assert 0 < e.mpjpe.mean <= e.mpjpe.p95 <= e.mpjpe.max
    assert 0 < e.geodesic.mean <= e.geodesic.p95 <= e.geodesic.max
    zero = ev.evaluate(keyframes.uniform(channels.n_frames, 0), "cubic_quat")
    assert zero.n_dropped == 0 and zero.mpjpe.max == 0.0
    # same figures as a per-frame computation of the definition
    result = methods.run(channels, s, "slerp")
    d = s.dropped
    fk = kinematics.forward_kinematics(skeleton, result.channels(full_3dof=True))
    truth = kinematics.forward_kinematics(skeleton, channels)
    per_frame = np.linalg.norm(fk[d] - truth[d], axis=-1).mean(axis=1) * 2.54 / 0.45
    assert e.mpjpe.mean == pytest.approx(per_frame.mean(), rel=1e-6)


@pytest.fixture(scope="module")
def quality():
    """MPJPE mean (cm) per (clip, N, method) on the four CMU clips, last frame kept as a key."""
    out = {}
    for asf, amc, _ in CMU_CLIPS:
        skeleton, channels = load(asf, amc)
        ev = metrics.Evaluator(skeleton, channels)
        for n in (10, 20):
            s = keyframes.uniform(channels.n_frames, n)
            for m in ("SLERP", "BEZIER_SLERP", "CUBIC_QUAT"):
                out[amc, n, m] = ev.evaluate(s, m).mpjpe.mean
    return out


@pytest.mark.slow
@pytest.mark.parametrize("n", [10, 20])
def test_quality_cubic_quat_beats_slerp_and_bezier_slerp(quality, n):
    """A measurement on real data: CUBIC_QUAT ≤ 0.70 × SLERP on average, below BEZIER_SLERP on every clip."""
    clips = [amc for _, amc, _ in CMU_CLIPS]
    ratio = np.mean([quality[c, n, "CUBIC_QUAT"] / quality[c, n, "SLERP"] for c in clips])
    assert ratio <= 0.70, f"N={n}: CUBIC_QUAT / SLERP = {ratio:.3f}"
    for c in clips:
        assert quality[c, n, "CUBIC_QUAT"] < quality[c, n, "BEZIER_SLERP"], (c, n)


def test_truth_cache_reuses_fk_of_equal_content(martial):
    sk, ch = martial[0], martial[1]
    truth = ch.quaternions()
    cache = metrics.TruthCache()
    first = cache.positions(sk, ch, truth)
    assert np.array_equal(first, kinematics.forward_kinematics(sk, ch, rotations_q=truth))
    assert cache.positions(sk, ch, truth.copy()) is first  # same content, new arrays: reused
    moved = ch.copy()
    moved.translation = ch.translation + 1.0
    second = cache.positions(sk, moved, truth)
    assert second is not first
    assert np.allclose(second[:, 0], first[:, 0] + 1.0)
    schedule = keyframes.uniform(ch.n_frames, 40)
    result = methods.run(ch, schedule, "SLERP")
    cached = metrics.dropped_errors(sk, ch, truth, result, truth_positions=cache.positions(sk, ch, truth))
    plain = metrics.dropped_errors(sk, ch, truth, result)
    assert np.array_equal(cached[0], plain[0]) and np.allclose(cached[1], plain[1], rtol=0, atol=1e-12)
