"""Rotation math against scipy's Rotation (an independent reference)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mocap_interp.interp import euler as E
from mocap_interp.interp import rotations as R

ORDERS = R.ORDERS
RNG = np.random.default_rng(520)


def scipy_euler(angles, order):
    """scipy's extrinsic lower-case order == ours (first letter applied first); angles in x y z slots."""
    ordered = np.stack([angles[..., "XYZ".index(c)] for c in order], axis=-1)
    return Rotation.from_euler(order.lower(), ordered)


def to_scipy(q):
    return Rotation.from_quat(np.concatenate([q[..., 1:], q[..., :1]], axis=-1))


def random_quats(n):
    return R.quat_normalize(RNG.normal(size=(n, 4)))


@pytest.mark.parametrize("order", ORDERS)
def test_euler_to_matrix_and_quat_match_scipy(order):
    a = RNG.uniform(-7, 7, size=(500, 3))
    ref = scipy_euler(a, order)
    np.testing.assert_allclose(R.euler_to_matrix(a, order), ref.as_matrix(), atol=1e-12)
    q = R.euler_to_quat(a, order)
    np.testing.assert_allclose(R.quat_to_matrix(q), ref.as_matrix(), atol=1e-12)
    assert np.all(np.abs(R.quat_dot(q, R.quat_align(ref.as_quat()[:, [3, 0, 1, 2]], q)) - 1) < 1e-12)


@pytest.mark.parametrize("order", ORDERS)
def test_quat_to_euler_round_trip(order):
    q = random_quats(500)
    e = R.quat_to_euler(q, order)
    np.testing.assert_allclose(R.euler_to_matrix(e, order), R.quat_to_matrix(q), atol=1e-12)
    mid = "XYZ".index(order[1])
    assert np.all(np.abs(e[:, mid]) <= np.pi / 2 + 1e-12)
    # scipy agrees on the principal angles
    ref = to_scipy(q).as_euler(order.lower())
    ours = np.stack([e[:, "XYZ".index(c)] for c in order], axis=-1)
    np.testing.assert_allclose(np.cos(ours - ref), 1.0, atol=1e-9)


@pytest.mark.parametrize("order", ORDERS)
def test_gimbal_lock(order):
    a = RNG.uniform(-3, 3, size=(50, 3))
    a[:, "XYZ".index(order[1])] = np.pi / 2 * RNG.choice([-1, 1], size=50)
    q = R.euler_to_quat(a, order)
    e = R.quat_to_euler(q, order)
    np.testing.assert_allclose(R.euler_to_matrix(e, order), R.euler_to_matrix(a, order), atol=1e-7)


@pytest.mark.parametrize("order", ORDERS)
def test_near_recovers_unwrapped_angles(order):
    a = RNG.uniform(-3, 3, size=(500, 3)) + RNG.integers(-3, 4, size=(500, 3)) * 2 * np.pi
    a[:, "XYZ".index(order[1])] = RNG.uniform(-1.4, 1.4, size=500) + np.pi * RNG.integers(0, 2, size=500)
    q = R.euler_to_quat(a, order)
    np.testing.assert_allclose(E.nearest(R.quat_to_euler(q, order), a + 0.01, order), a, atol=1e-9)


def test_matrix_to_quat_shepperd():
    q = random_quats(2000)
    q[:4] = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]  # every branch, incl. 180°
    back = R.matrix_to_quat(R.quat_to_matrix(q))
    np.testing.assert_allclose(np.abs(R.quat_dot(back, q)), 1.0, atol=1e-12)
    assert np.all(back[:, 0] >= 0)
    np.testing.assert_allclose(R.quat_to_matrix(back), to_scipy(q).as_matrix(), atol=1e-12)


def test_multiply_conjugate():
    a, b = random_quats(300), random_quats(300)
    ab = R.quat_multiply(a, b)
    np.testing.assert_allclose(R.quat_to_matrix(ab), (to_scipy(a) * to_scipy(b)).as_matrix(), atol=1e-12)
    ident = R.quat_multiply(a, R.quat_conjugate(a))
    np.testing.assert_allclose(np.abs(ident[:, 0]), 1.0, atol=1e-12)


def test_align_and_continuous():
    q = random_quats(100)
    ref = random_quats(100)
    assert np.all(R.quat_dot(R.quat_align(q, ref), ref) >= 0)
    path = R.euler_to_quat(np.stack([np.linspace(0, 20, 400)] * 3, -1), "XYZ")
    flipped = path * RNG.choice([-1.0, 1.0], size=(400, 1))
    cont = R.quat_continuous(flipped)
    assert np.all(np.sum(cont[1:] * cont[:-1], -1) >= 0)
    np.testing.assert_allclose(np.abs(R.quat_dot(cont, path)), 1.0, atol=1e-12)
    # along another axis
    stack = np.stack([flipped, flipped], axis=1)
    c1 = R.quat_continuous(stack, axis=0)
    assert np.all(np.sum(c1[1:] * c1[:-1], -1) >= 0)


def test_slerp_matches_scipy():
    from scipy.spatial.transform import Slerp

    a, b = random_quats(200), random_quats(200)
    t = RNG.uniform(0, 1, size=200)
    ours = R.slerp(a, b, t)
    for i in range(0, 200, 20):
        ref = Slerp([0, 1], to_scipy(np.stack([a[i], b[i]])))([t[i]])
        assert R.quat_angle(ours[i], ref.as_quat()[0, [3, 0, 1, 2]]) < 1e-10
    np.testing.assert_allclose(np.linalg.norm(ours, axis=-1), 1.0, atol=1e-12)


def test_slerp_shortest_arc_and_sign():
    a, b = random_quats(100), random_quats(100)
    np.testing.assert_allclose(R.quat_angle(R.slerp(a, b, 0.3), R.slerp(a, -b, 0.3)), 0, atol=1e-12)
    np.testing.assert_allclose(R.quat_angle(R.slerp(a, b, 0.0), a), 0, atol=1e-12)
    np.testing.assert_allclose(R.quat_angle(R.slerp(a, b, 1.0), b), 0, atol=1e-7)
    # angle to the start grows linearly along the shortest arc
    total = R.quat_angle(a, b)
    np.testing.assert_allclose(R.quat_angle(a, R.slerp(a, b, 0.25)), 0.25 * total, atol=1e-9)


def test_slerp_degenerate_cases_are_finite():
    q = random_quats(10)
    same = R.slerp(q, q, 0.5)
    np.testing.assert_allclose(same, q, atol=1e-15)
    opposite = R.slerp(q, -q, 0.5)  # same rotation
    assert np.all(np.isfinite(opposite))
    np.testing.assert_allclose(np.abs(R.quat_dot(opposite, q)), 1.0, atol=1e-12)
    # 180° apart as rotations (q0·q1 = 0)
    x = np.array([1.0, 0, 0, 0])
    y = np.array([0.0, 1.0, 0, 0])
    mid = R.slerp(x, y, 0.5)
    assert np.all(np.isfinite(mid))
    np.testing.assert_allclose(np.degrees(R.quat_angle(x, mid)), 90.0, atol=1e-9)
    tiny = R.quat_normalize(q + 1e-13)
    assert np.all(np.isfinite(R.slerp(q, tiny, 0.5)))


def test_slerp_extrapolation_is_double():
    p, q = random_quats(50), random_quats(50)
    q = R.quat_align(q, p)
    double = 2 * R.quat_dot(p, q)[:, None] * q - p
    np.testing.assert_allclose(R.slerp(p, q, 2.0), double, atol=1e-12)


def test_log_exp():
    q = random_quats(500)
    v = R.quat_log(q)
    np.testing.assert_allclose(R.quat_exp(v), q, atol=1e-12)
    np.testing.assert_allclose(2 * v[q[:, 0] >= 0], to_scipy(q[q[:, 0] >= 0]).as_rotvec(), atol=1e-12)
    np.testing.assert_allclose(R.quat_exp(np.zeros(3)), [1, 0, 0, 0])
    np.testing.assert_allclose(R.quat_log(np.array([1.0, 0, 0, 0])), 0)
    small = np.array([1e-10, -2e-10, 3e-10])
    np.testing.assert_allclose(R.quat_log(R.quat_exp(small)), small, rtol=1e-6)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_one_dof_keeps_absent_at_zero(axis):
    angle = np.radians(np.linspace(-350, 350, 141))
    a = np.zeros((141, 3))
    a[:, axis] = angle
    q = R.euler_to_quat(a, "XYZ")
    mask = np.zeros(3, bool)
    mask[axis] = True
    e = R.quat_to_euler(q, "XYZ", dof_mask=mask)
    assert np.all(e[:, [i for i in range(3) if i != axis]] == 0)
    np.testing.assert_allclose(np.cos(e[:, axis] - angle), 1, atol=1e-12)
    np.testing.assert_allclose(E.nearest(e, a + 0.1, None), a, atol=1e-12)
    # the unmasked 3-dof conversion of a wrist past 90° flips branch; near fixes it
    full = E.nearest(R.quat_to_euler(q, "XYZ"), a, "XYZ")
    np.testing.assert_allclose(full, a, atol=1e-9)


@pytest.mark.parametrize("order", ORDERS)
@pytest.mark.parametrize("present", [(0, 1), (0, 2), (1, 2)])
def test_two_dof_decomposition(order, present):
    a = np.zeros((300, 3))
    a[:, present[0]] = RNG.uniform(-3, 3, 300)
    a[:, present[1]] = RNG.uniform(-3, 3, 300)
    mask = np.zeros(3, bool)
    mask[list(present)] = True
    q = R.euler_to_quat(a, order)
    e = R.quat_to_euler(q, order, dof_mask=mask)
    assert np.all(e[:, ~mask] == 0)
    np.testing.assert_allclose(R.euler_to_matrix(e, order), R.quat_to_matrix(q), atol=1e-11)
    np.testing.assert_allclose(E.nearest(e, a, None), a, atol=1e-11)


def test_no_dof():
    q = random_quats(5)
    assert np.all(R.quat_to_euler(q, "XYZ", dof_mask=np.zeros(3, bool)) == 0)


def test_bad_order():
    with pytest.raises(ValueError):
        R.euler_to_matrix(np.zeros(3), "XXY")
