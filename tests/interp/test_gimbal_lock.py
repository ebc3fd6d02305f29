"""euler.smooth / through_gimbal_lock: Euler angles back from float32 quaternions on
their smooth path through gimbal lock (what the AMC exporter reads), bpy-free."""

import numpy as np
import pytest

from mocap_interp.interp import euler as js
from mocap_interp.interp import rotations as R

ORDERS = R.ORDERS


def float32_quats(euler, order):
    """Quaternions of ``euler`` ``(F, 3)`` radians, stored as F-curves store them (float32)."""
    q = R.euler_to_quat(euler, order).astype(np.float32).astype(np.float64)
    return R.quat_normalize(q)[:, None]


def worst_deg(got, want):
    return float(np.degrees(np.abs(got - want)).max())


def spin(order, frames=480):
    """A smooth path whose middle angle spins 0 → 450° (through both locks, the last frame exactly
    at 90° + 360°) while the outer angles swing: the embedded sample's root."""
    i, j, k = (R.axes(order)[n] for n in range(3))
    t = np.arange(frames) / 120.0
    e = np.zeros((frames, 3))
    e[:, i] = np.radians(6 * np.sin(2 * np.pi * 1.1 * t + 0.3))
    e[:, j] = np.radians(450 * (t / t[-1]) ** 1.5)
    e[:, k] = np.radians(4 * np.sin(2 * np.pi * 1.1 * t))
    return e


@pytest.mark.parametrize("order", ORDERS)
def test_spin_through_gimbal_lock(order):
    """Nearest-previous alone loses the first/third split at the lock (degrees off); the smooth path
    comes back within 1e-4° (float32 quaternions)."""
    e = spin(order)
    q = float32_quats(e, order)
    before = worst_deg(js.continuous(q, [order])[:, 0], e)
    got = js.smooth(q, [order])[:, 0]
    assert before > 0.1  # the failure this fixes
    assert worst_deg(got, e) < 1e-4
    # the same rotations
    same = R.quat_angle(R.euler_to_quat(got, order), q[:, 0])
    assert np.degrees(same).max() < 1e-5


@pytest.mark.parametrize("order", ["XYZ", "ZYX"])
def test_touch_and_turn_back_keeps_the_branch(order):
    """The middle angle comes within 1° of 90° and turns back while the outer angles swing fast
    (131_04-dance's root): no pass-through, no branch or turn jump."""
    i, j, k = R.axes(order)
    f = np.arange(200)
    e = np.zeros((200, 3))
    e[:, j] = np.radians(89.0 - 0.01 * (f - 100.0) ** 2)
    e[:, i] = np.radians(-200 / (1 + np.exp(-(f - 100) / 2.0)))  # −100° in ~4 frames at the peak
    e[:, k] = e[:, i] - np.radians(6.0)
    q = float32_quats(e, order)
    got = js.smooth(q, [order])[:, 0]
    assert worst_deg(got, e) < 1e-3  # |cos β| ≥ 0.017: float32 split error only


def test_unchanged_away_from_gimbal_lock():
    rng = np.random.default_rng(7)
    steps = rng.normal(scale=0.05, size=(300, 4, 3))
    e = np.cumsum(steps, axis=0)
    orders = ["XYZ", "ZXY", "YZX", "XZY"]
    for b, o in enumerate(orders):
        j = R.axes(o)[1]
        e[:, b, j] = np.clip(e[:, b, j], -1.2, 1.2)  # |β| < 69°: far from lock
    q = np.stack([R.euler_to_quat(e[:, b], o) for b, o in enumerate(orders)], axis=1)
    np.testing.assert_array_equal(js.smooth(q, orders), js.continuous(q, orders))


def test_through_gimbal_lock_on_angles_alone():
    """The general form: any continuous representation in, e.g. interp's (frames last, transposed)."""
    order = "XYZ"
    e = spin(order)
    q = float32_quats(e, order)
    cont = js.continuous_loop(q, [order])  # the plain loop's angles
    got = js.through_gimbal_lock(cont, order)
    assert worst_deg(got[:, 0], e) < 1e-4
