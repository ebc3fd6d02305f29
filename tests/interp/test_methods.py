"""Properties of the interpolators on synthetic motion; Euler continuity on CMU clips."""

import functools

import continuity
import numpy as np
import pytest
from conftest import MOCAP, need_shared

from mocap_interp.interp import keyframes, methods
from mocap_interp.interp import rotations as R
from mocap_interp.interp.channels import Channels
from mocap_interp.io_asf_amc.amc import read_amc
from mocap_interp.io_asf_amc.asf import read_asf

ALL = list(methods.METHODS)
QUAT = [m for m in ALL if methods.METHODS[m].rotation == "quaternion"]


def synthetic(n_frames=121, seed=0, spin=False) -> Channels:
    """Root + bones with 3, 1, 2, 0 dofs and several orders; smooth, values past ±180°."""
    rng = np.random.default_rng(seed)
    names = ["root", "a", "b", "c", "d", "e"]
    mask = np.array([[1, 1, 1], [1, 1, 1], [0, 1, 0], [1, 0, 1], [0, 0, 0], [0, 1, 1]], bool)
    orders = ["XYZ", "YZX", "XYZ", "ZXY", "XYZ", "ZYX"]
    t = np.linspace(0, 1, n_frames)[:, None, None]
    freq = rng.uniform(0.5, 3, size=(1, 6, 3))
    phase = rng.uniform(0, 6, size=(1, 6, 3))
    amp = rng.uniform(20, 120, size=(1, 6, 3))
    euler = amp * np.sin(2 * np.pi * freq * t + phase) + rng.uniform(-400, 400, size=(1, 6, 3))
    if spin:
        euler[:, 0, 0] += np.linspace(0, 1500, n_frames)
    euler *= mask
    trans = np.cumsum(rng.normal(size=(n_frames, 3)), axis=0)
    return Channels(names, euler, mask, orders, trans)


@pytest.mark.parametrize("method", ALL)
@pytest.mark.parametrize("keep_last", [True, False])
def test_keys_and_copied_frames_bit_identical(method, keep_last):
    ch = synthetic()
    s = keyframes.uniform(ch.n_frames, 7, keep_last=keep_last)
    out = methods.interpolate(ch, s, method)
    kept = ~s.dropped
    assert np.array_equal(out.euler[kept], ch.euler[kept])
    assert np.array_equal(out.translation[kept], ch.translation[kept])
    full = methods.interpolate(ch, s, method, full_3dof=True)
    assert np.array_equal(full.euler[kept], ch.euler[kept])


@pytest.mark.parametrize("method", ALL)
def test_n0_returns_input(method):
    ch = synthetic()
    out = methods.interpolate(ch, keyframes.uniform(ch.n_frames, 0), method)
    assert np.array_equal(out.euler, ch.euler) and np.array_equal(out.translation, ch.translation)


@pytest.mark.parametrize("method", ALL)
@pytest.mark.parametrize("n", [3, 10, 40])
def test_unit_and_finite(method, n):
    ch = synthetic(spin=True)
    s = keyframes.uniform(ch.n_frames, n)
    r = methods.run(ch, s, method)
    q = r.rotations
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(r.translation))
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-12)
    e = r.channels().euler
    assert np.all(np.isfinite(e))
    assert np.all(e[:, ~ch.dof_mask] == 0)  # absent dofs stay 0


@pytest.mark.parametrize("method", ALL)
def test_constant_motion_stays_constant(method):
    ch = synthetic(n_frames=60)
    ch.euler[:] = ch.euler[0]
    ch.translation[:] = ch.translation[0]
    s = keyframes.uniform(60, 6)
    r = methods.run(ch, s, method)
    out = r.channels()
    np.testing.assert_allclose(out.euler, ch.euler, atol=1e-9)
    np.testing.assert_allclose(out.translation, ch.translation, atol=1e-12)
    assert np.degrees(R.quat_angle(r.rotations, ch.quaternions())).max() < 1e-9


@pytest.mark.parametrize("method", QUAT)
def test_quaternion_sign_invariance(method):
    """q and -q keys give the same rotations."""
    ch = synthetic()
    s = keyframes.uniform(ch.n_frames, 9)
    Q = R.quat_continuous(ch.quaternions()[s.keys], axis=0)
    flipped = Q * np.random.default_rng(3).choice([-1.0, 1.0], size=Q.shape[:2] + (1,))
    frames = np.flatnonzero(s.dropped)
    curve = methods.METHODS[method].curve
    a = curve(s.keys, Q, methods.SPHERE)(frames)
    b = curve(s.keys, flipped, methods.SPHERE)(frames)
    assert np.degrees(R.quat_angle(a, b)).max() < 1e-9


@pytest.mark.parametrize("method", QUAT)
def test_180_degree_keys_finite(method):
    names = ["root"]
    euler = np.zeros((21, 1, 3))
    euler[10:, 0, 1] = 180.0  # keys 0, 10, 20: 180° apart
    ch = Channels(names, euler, np.ones((1, 3), bool), ["XYZ"], np.zeros((21, 3)))
    r = methods.run(ch, keyframes.uniform(21, 9), method)
    assert np.all(np.isfinite(r.rotations)) and np.all(np.isfinite(r.channels().euler))


@pytest.mark.parametrize("method", ALL)
@pytest.mark.parametrize("n_frames", [2, 3, 10])
def test_short_clips_fall_back(method, n_frames):
    ch = synthetic(n_frames=n_frames)
    s = keyframes.uniform(n_frames, 50)  # keys: first and last only
    out = methods.run(ch, s, method)
    twin = methods.METHODS[method].fallback or method
    ref = methods.run(ch, s, twin)
    np.testing.assert_allclose(out.channels().euler, ref.channels().euler)
    np.testing.assert_allclose(out.translation, ref.translation)


@pytest.mark.parametrize("method", ALL)
def test_n_beyond_clip_keeps_end_keys(method):
    ch = synthetic(n_frames=30)
    s = keyframes.uniform(30, 100)
    out = methods.interpolate(ch, s, method)
    assert np.array_equal(out.euler[[0, 29]], ch.euler[[0, 29]])
    m = keyframes.uniform(30, 100, keep_last=False)  # only frame 0 is a key: the rest copied
    assert np.array_equal(methods.interpolate(ch, m, method).euler, ch.euler)


def test_linear_euler_is_lerp_of_raw_values():
    ch = synthetic(spin=True)
    s = keyframes.uniform(ch.n_frames, 9)
    out = methods.interpolate(ch, s, "linear_euler")
    f = 15  # between keys 10 and 20
    np.testing.assert_allclose(out.euler[f], 0.5 * (ch.euler[10] + ch.euler[20]))
    np.testing.assert_allclose(out.translation[f], 0.5 * (ch.translation[10] + ch.translation[20]))


def test_bezier_euclid_is_catmull_rom():
    P = np.random.default_rng(1).normal(size=(6, 3))
    x = np.arange(6) * 10
    frames = np.array([13, 25, 37])
    seg = frames // 10
    t = (frames % 10) / 10
    got = methods.BezierCurve(x, P)(frames)
    for g, i, u in zip(got, seg, t, strict=True):
        m0, m1 = (P[i + 1] - P[i - 1]) / 2, (P[i + 2] - P[i]) / 2
        h = [2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2]
        np.testing.assert_allclose(g, h[0] * P[i] + h[1] * m0 + h[2] * P[i + 1] + h[3] * m1)


def test_natural_cubic_spline_is_c2_with_natural_ends():
    rng = np.random.default_rng(2)
    x = np.array([0, 7, 15, 20, 31, 40])
    P = rng.normal(size=(6, 2))
    frames = np.arange(0, 41)
    y = methods.NaturalCubicCurve(x, P)(frames)
    np.testing.assert_allclose(y[x], P, atol=1e-12)
    from scipy.interpolate import CubicSpline

    np.testing.assert_allclose(y, CubicSpline(x, P, bc_type="natural")(frames), atol=1e-12)


def test_registry():
    assert ALL[:4] == ["LINEAR_EULER", "BEZIER_EULER", "SLERP", "BEZIER_SLERP"]
    assert {"SQUAD", "CATMULL_ROM_QUAT", "CUBIC_QUAT"} <= set(ALL)
    assert methods.get_method("bezier_slerp").label == "Bezier SLERP"
    with pytest.raises(KeyError):
        methods.get_method("nope")
    for m in methods.METHODS.values():
        assert m.id and m.label and m.description
        assert issubclass(m.curve, methods.Curve) and issubclass(m.root_curve, methods.Curve)
        assert m.rotation_space in ("euler", "quaternion")
        assert m.fallback is None or methods.METHODS[m.fallback].fallback is None


# --- Euler continuity of quaternion results (AMC output) ------------------------------------


@functools.cache
def _cmu_channels(name: str) -> Channels:
    asf = {"131_04-dance": "131-dance.asf", "135_06-martialArts": "135-martialArts.asf"}[name]
    skeleton = read_asf(need_shared(MOCAP / asf))
    return Channels.from_motion(skeleton, read_amc(need_shared(MOCAP / f"{name}.amc"), skeleton))


@pytest.fixture(scope="module", params=["131_04-dance", "135_06-martialArts"])
def clip_channels(request):
    return request.param, _cmu_channels(request.param)


def euler_jump_violations(ch: Channels, s, out: Channels, *, full_3dof: bool) -> list[str]:
    """The raw steps of ``out`` that another triple of the later frame makes more than 1° shorter,
    outside one whole turn where the keys force it (:mod:`continuity`); keys and copied frames are
    the capture's text, the steps into them not chosen."""
    three = (ch.dof_mask.all(axis=1) | (full_3dof & (ch.dof_mask.sum(axis=1) > 1))) & ch.dof_mask.any(axis=1)
    written = ch.dof_mask | three[:, None]
    forced = continuity.forced(ch.euler, s.keys)
    bad = continuity.violations(out.euler, ch.orders, written, three, ~s.dropped, s.segment, forced)
    return [f"{ch.names[int(b.split()[1])]}: {b}" for b in bad]


@pytest.mark.parametrize("full_3dof", [False, True])
@pytest.mark.parametrize("n", [20, 40])
@pytest.mark.parametrize("method", QUAT)
def test_quaternion_results_are_euler_continuous(clip_channels, method, n, full_3dof):
    """Every channel continuous: no false branch or turn jumps (131_04 root at frame 499)."""
    name, ch = clip_channels
    s = keyframes.uniform(ch.n_frames, n, keep_last=not full_3dof)
    r = methods.run(ch, s, method)
    out = r.channels(full_3dof=full_3dof)
    bad = euler_jump_violations(ch, s, out, full_3dof=full_3dof)
    assert not bad, f"{name} N={n}: " + "; ".join(bad[:6])
    kept = ~s.dropped
    assert np.array_equal(out.euler[kept], ch.euler[kept])
    # The same rotations as computed (3-dof bones; all but 1-dof ones in full 3-dof output).
    full = ch.dof_mask.all(axis=1) | (full_3dof & (ch.dof_mask.sum(axis=1) > 1))
    err = np.degrees(R.quat_angle(out.quaternions()[:, full], r.rotations[:, full]))
    assert err.max() < 1e-8


def test_gimbal_lock_example_131_04():
    """SLERP N = 20, 131_04 root at AMC frame 499 near (-10, 88, -17), not (-202, 92, -209)."""
    ch = _cmu_channels("131_04-dance")
    out = methods.interpolate(ch, keyframes.uniform(ch.n_frames, 20), "slerp")
    assert np.abs(out.euler[498, 0] - ch.euler[498, 0]).max() < 30.0
