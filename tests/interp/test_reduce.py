"""interp.reduce: key reduction on real CMU clips, checked with the independent FK (tests/fk_reference.py)."""

from __future__ import annotations

import itertools
import math

import fk_reference as ref
import numpy as np
import pytest
from conftest import MOCAP, need_shared

from mocap_interp.interp import bezier
from mocap_interp.interp import key_placement as KP
from mocap_interp.interp import reduce as R
from mocap_interp.interp import segment_costs as SC
from mocap_interp.interp import sensitivity as S
from mocap_interp.interp.channels import Channels
from mocap_interp.interp.error_model import AmcErrorModel
from mocap_interp.io_asf_amc.amc import read_amc
from mocap_interp.io_asf_amc.asf import read_asf


def _load(asf_path, amc_path):
    skeleton = read_asf(asf_path)
    motion = read_amc(amc_path, skeleton)
    return skeleton, motion, Channels.from_motion(skeleton, motion)


@pytest.fixture(scope="module")
def run_clip():
    asf, amc = need_shared(MOCAP / "09-run.asf"), need_shared(MOCAP / "09_06-run.amc")
    skeleton, motion, channels = _load(asf, amc)
    return asf, amc, skeleton, motion, channels, AmcErrorModel(skeleton, channels)


def reference_mpjpe(asf_path, amc_path, skeleton, motion, model, values) -> np.ndarray:
    """Per-frame mean joint error (cm) of ``values`` vs the file, by the independent FK."""
    asf = ref.read_asf(asf_path)
    truth = ref.read_amc(amc_path, asf)
    rebuilt_motion = model.to_channels(values).to_motion(skeleton, motion)
    rebuilt = {name: rebuilt_motion.channels[name] for name in truth}
    _, ends_a = ref.joint_positions(asf, truth)
    _, ends_b = ref.joint_positions(asf, rebuilt)
    cm = ref.metres_per_unit(asf) * 100.0
    dist = np.stack([np.linalg.norm(ends_a[n] - ends_b[n], axis=-1) for n in ends_a], axis=1)
    return dist.mean(axis=1) * cm


# --- the cost table and the DP ------------------------------------------------------------


def test_segment_costs_are_the_least_squares_residuals():
    """Every (start, length) cost equals a direct FREE fit of that one segment (bezier.fit)."""
    rng = np.random.default_rng(5)
    values = np.cumsum(rng.normal(size=(70, 3)), axis=0) * [1.0, 30.0, 0.01] + [0.0, 900.0, 5.0]
    lengths = np.array([1, 2, 3, 4, 7, 13, 30, 69])
    by_end = SC.curve_costs(values, lengths)
    weights = np.array([1.0, 0.5, 3.0])
    weighted = SC.pose_costs(values, lengths, weights)
    for i, length in enumerate(lengths):
        for a in range(0, len(values) - length, 5):
            window = values[a : a + length + 1]
            keys = [np.array([0, length])] * 3
            fitted = bezier.fit(
                window, keys, handles="FREE", fit_values=False, ridge=0.0 if length > 3 else 1e-9
            )
            ss = ((bezier.evaluate_fit(keys, fitted, length + 1) - window) ** 2).sum(axis=0)
            scale = (window - window.mean(0)).var(axis=0) * (length + 1) + 1e-9
            np.testing.assert_allclose(by_end[a + length, i], ss, atol=1e-6 * scale.max(), rtol=1e-4)
            assert math.isclose(weighted[a, i], float(ss @ weights), rel_tol=1e-4, abs_tol=1e-6 * scale.max())
    assert np.isinf(by_end[0]).all() and np.isinf(weighted[len(values) - 1]).all()  # never outside the clip


def test_aligned_segment_costs_are_the_residuals_of_the_given_slopes():
    """With slopes, a segment's cost is the residual of the ALIGNED Bezier with those slopes at its keys."""
    rng = np.random.default_rng(6)
    values = np.cumsum(rng.normal(size=(50, 2)), axis=0) + [0.0, 400.0]
    slopes = np.gradient(values, axis=0)
    lengths = np.array([1, 3, 8, 21, 49])
    table = SC.curve_costs(values, lengths, segments=SC.Aligned(slopes))
    for i, length in enumerate(lengths):
        for a in range(0, len(values) - length, 3):
            b = a + length
            t = np.arange(length + 1) / length
            va, vb, ma, mb = values[a], values[b], slopes[a], slopes[b]
            y = (
                (1 - t[:, None]) ** 3 * va
                + 3 * (1 - t[:, None]) ** 2 * t[:, None] * (va + ma * length / 3)
                + 3 * (1 - t[:, None]) * t[:, None] ** 2 * (vb - mb * length / 3)
                + t[:, None] ** 3 * vb
            )
            ss = ((values[a : b + 1] - y) ** 2).sum(axis=0)
            np.testing.assert_allclose(table[b, i], ss, rtol=1e-4, atol=1e-6)


def test_poses_dp_is_optimal_against_exhaustive_search():
    """On a 26-frame cut, the DP's K keys cost exactly the best of all C(24, K-2) key sets."""
    rng = np.random.default_rng(7)
    values = np.cumsum(rng.normal(size=(26, 4)), axis=0)
    lengths = np.arange(1, 26)
    cost = SC.pose_costs(values, lengths, np.ones(4))
    dp = KP.PosesDP(cost, lengths)
    for n_keys in (3, 4, 5, 6):
        best = min(
            sum(cost[a, b - a - 1] for a, b in itertools.pairwise((0, *inner, 25)))
            for inner in itertools.combinations(range(1, 25), n_keys - 2)
        )
        keys = dp.keys(n_keys)
        assert len(keys) == n_keys and keys[0] == 0 and keys[-1] == 25
        assert math.isclose(dp.total(n_keys), best, rel_tol=1e-9, abs_tol=1e-12)


def test_curves_dp_is_optimal_against_exhaustive_search():
    """Per channel the Lagrangian DP finds the best of all 2^14 key sets of a 16-frame cut."""
    rng = np.random.default_rng(8)
    values = np.cumsum(rng.normal(size=(16, 3)), axis=0)
    lengths = np.arange(1, 16)
    cost = SC.curve_costs(values, lengths, np.ones(3)).astype(np.float64)
    lam = 0.5
    dp = KP.CurvesDP(cost, lengths)
    keys = dp.keys(lam)[0]
    counts = dp.counts(np.array([lam]))[0]
    for c in range(3):
        best, best_keys = np.inf, None
        for mask in range(1 << 14):
            k = [0, *[f for f in range(1, 15) if mask >> (f - 1) & 1], 15]
            total = sum(cost[b, b - a - 1, c] for a, b in itertools.pairwise(k)) + lam * (len(k) - 1)
            if total < best - 1e-12:
                best, best_keys = total, k
        assert list(keys[c]) == best_keys
        assert counts[c] == len(best_keys)


def test_dp_with_bounded_lengths_is_near_the_unbounded_optimum(run_clip):
    """09_06 (141 frames): reduce()'s length sets against every length 1..140.

    POSES: the cost of K keys at most 4 % over the unbounded optimum (2.5 / 4.8 / 9.1 / 14 / 21 %
    of the frames); CURVES: the Lagrangian objective at the λ of those budgets at most 4 % over.
    """
    *_, model = run_clip
    sens = S.sensitivities(model)
    full = np.arange(1, 141)
    exact = KP.PosesDP(SC.pose_costs(model.values, full, sens.weights), full)
    for k in (4, 7, 13, 20, 30):
        lengths = SC.default_lengths("POSES", 141, model.n_channels, k)
        bounded = KP.PosesDP(SC.pose_costs(model.values, lengths, sens.weights), lengths)
        assert 1.0 - 1e-9 <= bounded.total(k) / exact.total(k) <= 1.04, (k, bounded.total(k) / exact.total(k))
    exact = KP.CurvesDP(SC.curve_costs(model.values, full, sens.weights).astype(np.float64), full)
    lengths = SC.default_lengths("CURVES", 141, model.n_channels, 420)
    bounded = KP.CurvesDP(SC.curve_costs(model.values, lengths, sens.weights).astype(np.float64), lengths)
    lams = np.logspace(-3, 1, 5) * KP.lambda_scale(bounded.by_end)
    ratio = bounded.run(lams)[-1].sum(axis=1) / exact.run(lams)[-1].sum(axis=1)
    assert np.all((ratio >= 1.0 - 1e-6) & (ratio <= 1.04)), ratio


# --- budgets ----------------------------------------------------------------------------


@pytest.mark.parametrize("handles", ["FREE", "ALIGNED"])
def test_poses_keys_are_identical_on_every_channel_and_the_ratio_is_hit(run_clip, handles):
    *_, model = run_clip
    red = R.reduce(model, mode="POSES", handles=handles, ratio=0.048)
    v = model.values
    flat = np.ptp(v, axis=0) <= 1e-6 * np.maximum(np.abs(v).max(axis=0), 1.0)  # constant channels
    assert flat.any() and not flat.all()
    for k, f in zip(red.keys, flat, strict=True):  # flat channels: their two ends only
        assert np.array_equal(k, [0, 140] if f else red.poses)
    np.testing.assert_allclose(red.evaluate()[:, flat], v[:, flat], atol=1e-5)  # and still exact
    budget = round(0.048 * 141 * model.n_channels)
    n_poses = len(red.poses)
    assert red.n_keys == n_poses * (~flat).sum() + 2 * flat.sum()
    per_pose = (~flat).sum()
    assert budget - per_pose < red.n_keys <= budget  # the most poses within the budget
    assert red.poses[0] == 0 and red.poses[-1] == 140
    curves = red.curves()
    assert all(c.handle_type == handles for c in curves)
    # Blender's evaluation of the keys (general x(t) solve) is the dense reconstruction
    np.testing.assert_allclose(red.evaluate(np.arange(141.0)), red.evaluate(), atol=1e-9)


@pytest.mark.parametrize("count", [200, 401, 777])
def test_curves_count_is_hit_exactly(run_clip, count):
    *_, model = run_clip
    red = R.reduce(model, mode="CURVES", count=count)
    assert red.n_keys == count
    assert all(k[0] == 0 and k[-1] == 140 and np.all(np.diff(k) > 0) for k in red.keys)


def test_curves_beat_poses_at_equal_count(run_clip):
    asf, amc, skeleton, motion, _, model = run_clip
    for ratio in (0.025, 0.048, 0.091):
        poses = R.reduce(model, mode="POSES", ratio=ratio)
        curves = R.reduce(model, mode="CURVES", count=poses.n_keys)
        assert curves.n_keys == poses.n_keys
        e_poses = reference_mpjpe(asf, amc, skeleton, motion, model, poses.evaluate()).mean()
        e_curves = reference_mpjpe(asf, amc, skeleton, motion, model, curves.evaluate()).mean()
        assert e_curves <= e_poses, (ratio, e_curves, e_poses)


def test_errors_reported_are_the_independent_fk_errors(run_clip):
    asf, amc, skeleton, motion, _, model = run_clip
    red = R.reduce(model, mode="CURVES", ratio=0.048)
    np.testing.assert_allclose(
        red.errors["mpjpe"], reference_mpjpe(asf, amc, skeleton, motion, model, red.evaluate()), atol=1e-6
    )


# --- tolerances -----------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["POSES", "CURVES"])
def test_tolerance_holds_on_every_frame_of_every_clip(cmu_clip, mode):
    asf, amc, _ = cmu_clip
    skeleton, motion, channels = _load(asf, amc)
    model = AmcErrorModel(skeleton, channels)
    red = R.reduce(model, mode=mode, tolerance=("max_cm", 0.8))
    errors = reference_mpjpe(asf, amc, skeleton, motion, model, red.evaluate())
    assert errors.max() <= 0.8 + 1e-6, errors.max()
    assert red.ratio < 0.25  # a real reduction, not every frame kept


def test_mean_and_angle_tolerances(run_clip):
    asf, amc, skeleton, motion, _, model = run_clip
    red = R.reduce(model, mode="POSES", tolerance=("mean_cm", 0.3))
    assert reference_mpjpe(asf, amc, skeleton, motion, model, red.evaluate()).mean() <= 0.3 + 1e-6
    red = R.reduce(model, mode="CURVES", tolerance=("max_deg", 2.0))
    truth = model.rotations(model.values)
    got = model.rotations(red.evaluate())
    angle = np.degrees(2 * np.arccos(np.abs((truth * got).sum(-1)).clip(0, 1)))
    assert angle.max() <= 2.0 + 1e-6


def test_tighter_tolerance_keeps_more_keys(run_clip):
    *_, model = run_clip
    loose = R.reduce(model, mode="CURVES", tolerance=("max_cm", 1.0))
    tight = R.reduce(model, mode="CURVES", tolerance=("max_cm", 0.25))
    assert tight.n_keys > loose.n_keys
    assert tight.errors["mpjpe"].max() <= 0.25 < loose.errors["mpjpe"].max() + 0.75


# --- quaternion channels --------------------------------------------------------------------


def test_quaternion_channels_are_normalised_when_posing(run_clip):
    *_, skeleton, _, channels, _ = run_clip
    model = AmcErrorModel(skeleton, channels, rotation="quaternion")
    assert model.n_channels == 3 + 4 * int(channels.dof_mask.any(axis=1).sum())
    scaled = model.values.copy()
    scaled[:, 3:] *= 1.7  # a longer quaternion is the same rotation once normalised
    np.testing.assert_allclose(model.positions(scaled), model.positions(model.values), atol=1e-9)
    euler = AmcErrorModel(skeleton, channels)
    np.testing.assert_allclose(model.positions(model.values), euler.positions(euler.values), atol=1e-6)


def test_quaternion_channels_go_back_to_the_source_angles(run_clip):
    """The quaternion model's channels written as AMC angles: the source's own (same frames), and a
    continuous decomposition of the same rotations (another frame count), checked by the independent FK."""
    asf, amc, skeleton, motion, channels, _ = run_clip
    model = AmcErrorModel(skeleton, channels, rotation="quaternion")
    back = model.to_channels(model.values)
    np.testing.assert_allclose(back.euler, channels.euler, atol=1e-9)
    part = model.to_channels(model.values[:60])
    assert np.abs(np.diff(part.euler, axis=0)).max() < 60.0
    full = np.concatenate([part.euler, channels.euler[60:]])
    values = AmcErrorModel(
        skeleton, Channels(back.names, full, back.dof_mask, back.orders, back.translation)
    ).values
    euler_model = AmcErrorModel(skeleton, channels)
    assert reference_mpjpe(asf, amc, skeleton, motion, euler_model, values).max() < 1e-6


@pytest.mark.parametrize("mode", ["POSES", "CURVES"])
def test_quaternion_channels_reduce_within_tolerance(run_clip, mode):
    *_, skeleton, _, channels, _ = run_clip
    model = AmcErrorModel(skeleton, channels, rotation="quaternion")
    red = R.reduce(model, mode=mode, tolerance=("max_cm", 0.6))
    exact = S.frame_errors(model, red.evaluate(), degrees=False)["mpjpe"]
    assert exact.max() <= 0.6 and red.ratio < 0.3
    budget = R.reduce(model, mode=mode, ratio=0.05)
    assert budget.errors["mpjpe"].mean() < 1.0


# --- bad arguments --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"ratio": 0.0}, "ratio must be in"),
        ({"ratio": 1.0}, "ratio must be in"),
        ({"count": 5}, "count must be in"),
        ({"tolerance": ("max_cm", 0.0)}, "tolerance must be > 0"),
        ({"tolerance": ("max_mm", 1.0)}, "tolerance kind"),
        ({}, "exactly one of"),
        ({"ratio": 0.1, "count": 100}, "exactly one of"),
        ({"ratio": 0.1, "mode": "BONES"}, "mode must be"),
    ],
)
def test_bad_arguments(run_clip, kwargs, message):
    *_, model = run_clip
    with pytest.raises(ValueError, match=message):
        R.reduce(model, **kwargs)


def test_fewer_than_three_frames(run_clip):
    *_, skeleton, _, channels, _ = run_clip
    short = Channels(
        channels.names, channels.euler[:2], channels.dof_mask, channels.orders, channels.translation[:2]
    )
    with pytest.raises(ValueError, match="at least 3 frames"):
        R.reduce(AmcErrorModel(skeleton, short), ratio=0.5)


@pytest.mark.parametrize("mode", R.MODES)
def test_a_still_clip_keeps_two_exact_keys_per_channel(run_clip, mode):
    """Every channel flat (the clip's first pose held): its two ends on every curve, exact, at any budget."""
    *_, skeleton, _, _, model = run_clip
    held = np.repeat(model.values[:1], len(model.values), axis=0)
    still = AmcErrorModel(skeleton, model.to_channels(held))
    for handles in ("FREE", "ALIGNED"):
        red = R.reduce(still, mode=mode, handles=handles, ratio=0.048)
        assert all(np.array_equal(k, [0, 140]) for k in red.keys)
        np.testing.assert_allclose(red.evaluate(), still.values, atol=1e-9)
        assert red.errors["mpjpe"].max() <= 1e-6


@pytest.mark.parametrize("handles", ["FREE", "ALIGNED"])
def test_curves_key_flat_channels_at_their_ends_and_hit_the_budget(run_clip, handles):
    """CURVES keys a constant curve at its two ends (exact), and the rest of the budget exactly elsewhere."""
    *_, skeleton, _, channels, _ = run_clip
    model = AmcErrorModel(skeleton, channels, rotation="quaternion")
    v = model.values
    flat = np.ptp(v, axis=0) <= 1e-6 * np.maximum(np.abs(v).max(axis=0), 1.0)
    assert flat.sum() >= 10 and not flat.all()
    red = R.reduce(model, mode="CURVES", handles=handles, ratio=0.048, max_length=40)  # not one segment
    assert all(np.array_equal(k, [0, 140]) for k, f in zip(red.keys, flat, strict=True) if f)
    assert any(len(k) > 2 for k, f in zip(red.keys, flat, strict=True) if not f)
    assert red.n_keys == round(0.048 * v.size)
    np.testing.assert_allclose(red.evaluate()[:, flat], v[:, flat], atol=1e-5)


def test_poses_budget_goes_to_the_moving_channels(run_clip):
    """At equal keyframe points, keying the flat channels at their ends buys poses: the error is lower."""
    *_, skeleton, _, channels, _ = run_clip
    model = AmcErrorModel(skeleton, channels, rotation="quaternion")  # 1-dof joints: two flat components
    v = model.values
    flat = np.ptp(v, axis=0) <= 1e-6 * np.maximum(np.abs(v).max(axis=0), 1.0)
    for ratio in (0.025, 0.048, 0.091):
        red = R.reduce(model, mode="POSES", handles="ALIGNED", ratio=ratio)
        every = round(red.n_keys / model.n_channels)  # the poses the same points buy on every channel
        assert len(red.poses) > every
        lengths = SC.default_lengths("POSES", len(v), model.n_channels, every)
        slopes = np.gradient(v, axis=0)
        cost = SC.pose_costs(v, lengths, S.sensitivities(model).weights, segments=SC.Aligned(slopes))
        keys = KP.PosesDP(cost, lengths).keys(every)
        fitted = bezier.fit(v, [keys] * model.n_channels, handles="ALIGNED")
        same_everywhere = bezier.evaluate_fit([keys] * model.n_channels, fitted, len(v))
        e_flat = red.errors["mpjpe"].mean()  # the model's FK: both key sets measured alike
        e_every = S.frame_errors(model, same_everywhere, degrees=False)["mpjpe"].mean()
        assert flat.sum() >= 10 and e_flat < e_every, (ratio, e_flat, e_every)


# --- long clips: window by window -----------------------------------------------------------

WINDOW = 600  # frames: the tests' window, a few of them in a tiled walk


@pytest.fixture(scope="module")
def walk_clip():
    asf, amc = need_shared(MOCAP / "07-walk.asf"), need_shared(MOCAP / "07_05-walk.amc")
    skeleton, _, channels = _load(asf, amc)
    return skeleton, channels


def _tiled(skeleton, channels: Channels, n_frames: int) -> AmcErrorModel:
    """The walk forwards, backwards, forwards … to ``n_frames`` frames: a longer clip without jumps."""
    forth = np.arange(channels.n_frames)
    there_and_back = np.concatenate([forth, forth[-2:0:-1]])
    rows = np.resize(there_and_back, n_frames)
    tiled = Channels(
        list(channels.names), channels.euler[rows], channels.dof_mask.copy(), list(channels.orders),
        channels.translation[rows],
    )  # fmt: skip
    return AmcErrorModel(skeleton, tiled)


def _assert_joined(red: R.Reduction, model, joins, handles: str) -> None:
    """Every join a key of every moving channel on the capture's value, the curves continuous through it
    (and ALIGNED: one tangent on both sides)."""
    flat = R.flat_channels(model.values)
    for c, curve in enumerate(red.curves()):
        if flat[c]:
            continue
        at = np.searchsorted(curve.frames, joins)
        assert np.array_equal(curve.frames[at], joins), red.names[c]
        np.testing.assert_array_equal(curve.co[at, 1], model.values[joins, c])
        third = np.diff(curve.frames) / 3.0
        left = (curve.co[at, 1] - curve.handle_left[at, 1]) / third[at - 1]  # slopes either side
        right = (curve.handle_right[at, 1] - curve.co[at, 1]) / third[at]
        step = 2e-4  # beyond Blender's key threshold: the segments' own values
        jump = np.abs(curve.evaluate(joins + step) - curve.evaluate(joins - step))
        assert np.all(jump <= 1.01 * step * (np.abs(left) + np.abs(right)) + 1e-9), red.names[c]
        if handles == "ALIGNED":
            np.testing.assert_allclose(left, right, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize(
    "mode, handles, target",
    [
        ("POSES", "FREE", {"ratio": 0.048}),
        ("POSES", "ALIGNED", {"count": 2000}),
        ("CURVES", "FREE", {"ratio": 0.048}),
        ("CURVES", "ALIGNED", {"count": 2000}),
    ],
)
def test_a_long_clip_holds_the_budget_window_by_window(walk_clip, mode, handles, target):
    """A clip of three windows: the clip's budget (CURVES: exactly; POSES: the same poses as in one
    piece, on every moving channel), the windows joined on the capture's keys, continuous."""
    skeleton, channels = walk_clip
    model = _tiled(skeleton, channels, 3 * WINDOW - 100)
    n_frames, n_ch = model.values.shape
    bounds = R.window_bounds(n_frames, WINDOW)
    assert len(bounds) == 4 and np.diff(bounds).max() < WINDOW
    red = R.reduce(model, mode=mode, handles=handles, window=WINDOW, **target)
    whole = R.reduce(model, mode=mode, handles=handles, window=None, **target)
    count = target.get("count") or round(target["ratio"] * n_frames * n_ch)
    if mode == "CURVES":
        assert red.n_keys == whole.n_keys == count
    else:
        assert red.n_keys == whole.n_keys <= count and len(red.poses) == len(whole.poses)
        flat = R.flat_channels(model.values)
        for k, f in zip(red.keys, flat, strict=True):
            assert np.array_equal(k, [0, n_frames - 1] if f else red.poses)
    assert all(k[0] == 0 and k[-1] == n_frames - 1 and np.all(np.diff(k) > 0) for k in red.keys)
    _assert_joined(red, model, bounds[1:-1], handles)
    # Blender's evaluation is the dense reconstruction (but where a segment is flat within FLT_EPSILON)
    np.testing.assert_allclose(red.evaluate(np.arange(float(n_frames))), red.evaluate(), atol=1e-6)


@pytest.mark.parametrize(
    "mode, tolerance",
    [
        ("POSES", ("max_cm", 0.5)),
        ("CURVES", ("max_cm", 0.5)),
        pytest.param("CURVES", ("mean_cm", 0.3), marks=pytest.mark.slow),
        pytest.param("POSES", ("max_deg", 3.0), marks=pytest.mark.slow),
    ],
)
def test_a_long_clip_holds_the_tolerance_window_by_window(walk_clip, mode, tolerance):
    """Each window within the tolerance: the clip too, measured on the whole clip."""
    skeleton, channels = walk_clip
    model = _tiled(skeleton, channels, 3 * WINDOW - 100)
    red = R.reduce(model, mode=mode, tolerance=tolerance, window=WINDOW)
    kind, value = tolerance
    errors = S.frame_errors(model, red.evaluate(), degrees=True)
    np.testing.assert_array_equal(errors["mpjpe"], red.errors["mpjpe"])
    worst = {
        "max_cm": errors["mpjpe"].max(),
        "mean_cm": errors["mpjpe"].mean(),
        "max_deg": errors["deg"].max(),
    }
    assert worst[kind] <= value
    assert red.ratio < 0.25
    _assert_joined(red, model, R.window_bounds(len(model.values), WINDOW)[1:-1], "FREE")


def test_poses_tolerance_where_the_fewest_keys_cannot_cover_the_clip(walk_clip):
    """1700 frames: 12 keys are the fewest segments of 160 frames allow, but no 11 of the DP's lengths
    add up to the clip; the search goes on from there."""
    skeleton, channels = walk_clip
    model = _tiled(skeleton, channels, 1700)
    lengths = SC.default_lengths("POSES", 1700, model.n_channels, None)
    assert not np.isfinite(KP.PosesDP(np.zeros((1700, len(lengths))), lengths).total(12))
    red = R.reduce(model, mode="POSES", tolerance=("max_cm", 0.5), window=None)
    assert red.errors["mpjpe"].max() <= 0.5


@pytest.mark.parametrize("mode", ["POSES", "CURVES"])
def test_windows_cost_little_against_one_piece(walk_clip, mode):
    """On a clip of two windows the windowed reduction's mean error is within 10 % of the one piece's."""
    skeleton, channels = walk_clip
    model = _tiled(skeleton, channels, 2 * WINDOW - 100)
    assert len(R.window_bounds(len(model.values), WINDOW)) == 3
    windowed = R.reduce(model, mode=mode, ratio=0.048, window=WINDOW)
    whole = R.reduce(model, mode=mode, ratio=0.048, window=None)
    assert windowed.n_keys == whole.n_keys
    e_windowed, e_whole = windowed.errors["mpjpe"].mean(), whole.errors["mpjpe"].mean()
    assert e_windowed <= 1.1 * e_whole, (e_windowed, e_whole)


def test_window_bounds(run_clip):
    with pytest.raises(ValueError, match="at least 3 frames"):
        R.reduce(run_clip[-1], ratio=0.048, window=2)
    assert R.window_bounds(100, 200).tolist() == [0, 99]
    assert R.window_bounds(201, 101).tolist() == [0, 100, 200]
    assert R.window_bounds(202, 101).tolist() == [0, 67, 134, 201]
    assert R.window_bounds(10_000, 101, most=3).tolist() == [0, 3333, 6666, 9999]
