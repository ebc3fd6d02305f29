"""interp.bezier: Blender's Bezier F-curve evaluation and the least-squares handle fits."""

from __future__ import annotations

import numpy as np
import pytest

from mocap_interp.interp import bezier


def _sampled_reference(p0, p1, p2, p3, x, samples=200_001):
    """y at x of the 2-D cubic Bezier, from a dense sampling of t (x(t) monotone) — no root solving."""
    t = np.linspace(0.0, 1.0, samples)[:, None]
    pts = (1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * p1 + 3 * (1 - t) * t**2 * p2 + t**3 * p3
    return np.interp(x, pts[:, 0], pts[:, 1])


def test_evaluation_matches_a_sampled_cubic_with_general_handles():
    rng = np.random.default_rng(3)
    for _ in range(20):
        x0, x3 = 10.0, 10.0 + rng.uniform(2, 40)
        length = x3 - x0
        p0 = np.array([x0, rng.normal()])
        p3 = np.array([x3, rng.normal()])
        p1 = np.array([x0 + rng.uniform(0, 1) * length, rng.normal()])
        p2 = np.array([x3 - rng.uniform(0, 1) * length, rng.normal()])
        co = np.array([p0, p3])
        hl = np.array([2 * p0 - p1, p2])
        hr = np.array([p1, 2 * p3 - p2])
        x = np.linspace(x0 + 0.01, x3 - 0.01, 97)
        got = bezier.evaluate(co, hl, hr, x)
        np.testing.assert_allclose(got, _sampled_reference(p0, p1, p2, p3, x), atol=2e-5)


def test_overlong_handles_are_shrunk_like_blender():
    """A right handle reaching past the next key in x: Blender shrinks it along itself to the segment."""
    p0, p3 = np.array([0.0, 0.0]), np.array([10.0, 1.0])
    p1 = np.array([25.0, 5.0])  # 2.5 segment lengths: shrunk to (10, 2)
    p2 = np.array([7.0, 1.0])
    shrunk = p0 + (p1 - p0) * (10.0 / 25.0)
    x = np.linspace(0.5, 9.5, 19)
    got = bezier.evaluate([p0, p3], [p0, p2], [p1, p3], x)
    np.testing.assert_allclose(got, _sampled_reference(p0, shrunk, p2, p3, x), atol=2e-5)


def test_outside_on_keys_and_flat():
    co = np.array([[0.0, 1.0], [10.0, 3.0], [20.0, 3.0]])
    hl = np.array([[-3.0, 0.0], [7.0, 5.0], [17.0, 3.0]])
    hr = np.array([[3.0, 2.0], [13.0, 3.0], [23.0, 3.0]])
    got = bezier.evaluate(co, hl, hr, [-5.0, 0.0, 10.0, 10.00005, 15.0, 20.0, 30.0])
    np.testing.assert_array_equal(got, [1.0, 1.0, 3.0, 3.0, 3.0, 3.0, 3.0])


def test_thirds_are_linear_in_t():
    """Handles at 1/3, 2/3: y(frame) is the Bernstein polynomial at t = (frame - x0) / length."""
    co = np.array([[0.0, 0.0], [9.0, 2.0]])
    hr = np.array([[3.0, 4.0], [12.0, 2.0]])
    hl = np.array([[-3.0, -4.0], [6.0, -1.0]])
    x = np.arange(10.0)
    t = x / 9.0
    want = 3 * (1 - t) ** 2 * t * 4.0 + 3 * (1 - t) * t**2 * -1.0 + t**3 * 2.0
    np.testing.assert_allclose(bezier.evaluate(co, hl, hr, x), want, atol=1e-12)


@pytest.mark.parametrize("handles", ["FREE", "ALIGNED"])
@pytest.mark.parametrize("fit_values", [True, False])
def test_fit_recovers_an_exact_cubic(handles, fit_values):
    """One cubic polynomial over the clip: any key set reproduces it exactly (it is C1 at every key)."""
    f = np.arange(120.0)
    data = np.stack([0.002 * (f - 40) ** 3 / 30 - 0.3 * f + 5, 1e-4 * f**3 - 0.01 * f**2], -1)
    keys = [np.array([0, 17, 60, 119]), np.array([0, 50, 51, 119])]
    fitted = bezier.fit(data, keys, handles=handles, fit_values=fit_values)
    curves = bezier.curves_from_fit(keys, fitted, handles)
    for c, curve in enumerate(curves):
        np.testing.assert_allclose(curve.evaluate(f), data[:, c], atol=1e-6)
    np.testing.assert_allclose(bezier.evaluate_fit(keys, fitted, len(f)), data, atol=1e-6)


def test_aligned_handles_are_collinear_with_their_key():
    rng = np.random.default_rng(0)
    data = np.cumsum(rng.normal(size=(200, 2)), axis=0)
    keys = [np.array([0, 30, 90, 150, 199])] * 2
    curves = bezier.curves_from_fit(keys, bezier.fit(data, keys, handles="ALIGNED"), "ALIGNED")
    for curve in curves:
        d_left = curve.co - curve.handle_left
        d_right = curve.handle_right - curve.co
        cross = d_left[:, 0] * d_right[:, 1] - d_left[:, 1] * d_right[:, 0]
        np.testing.assert_allclose(cross, 0.0, atol=1e-9)


def test_free_fit_is_the_least_squares_optimum():
    """No perturbation of the fitted unknowns lowers the squared error (dense lstsq on one segment)."""
    rng = np.random.default_rng(1)
    data = np.cumsum(rng.normal(size=(41, 1)), axis=0)
    keys = [np.array([0, 40])]
    fitted = bezier.fit(data, keys, handles="FREE", fit_values=False)
    t = np.arange(41) / 40.0
    b = bezier.basis(t)
    y = data[:, 0] - b[:, 0] * data[0, 0] - b[:, 3] * data[40, 0]
    want, *_ = np.linalg.lstsq(b[:, 1:3], y, rcond=None)
    np.testing.assert_allclose([fitted.right[0][0], fitted.left[0][0]], want, rtol=1e-7)


@pytest.mark.parametrize(
    ("n", "w", "columns"), [(30, 3, 0), (31, 3, 2), (29, 2, 0), (7, 1, 1), (5, 0, 0), (2, 3, 0)]
)
def test_banded_solver_matches_dense(n, w, columns):
    rng = np.random.default_rng(2)
    band_mask = np.abs(np.subtract.outer(np.arange(n), np.arange(n))) <= w
    a = np.where(band_mask, rng.normal(size=(2, n, n)), 0.0)
    a = a + a.transpose(0, 2, 1)
    a[:, np.arange(n), np.arange(n)] = np.abs(a).sum(axis=2) + 1.0  # diagonally dominant: SPD
    band = np.zeros((2, n, w + 1))
    for d in range(min(w, n - 1) + 1):
        band[:, d:, d] = np.diagonal(a, offset=-d, axis1=1, axis2=2)
    rhs = rng.normal(size=(2, n, columns) if columns else (2, n))
    got = bezier.solve_banded_spd(band, rhs)
    want = np.linalg.solve(a, rhs if columns else rhs[..., None])
    np.testing.assert_allclose(got, want if columns else want[..., 0], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("handles", bezier.HANDLE_TYPES)
def test_channels_sharing_key_frames_fit_as_each_alone(handles):
    rng = np.random.default_rng(5)
    frames = np.arange(61)
    data = np.stack([np.sin(frames / (7.0 + c)) + 0.01 * rng.normal(size=61) for c in range(4)], axis=-1)
    shared, other = np.array([0, 9, 25, 41, 60]), np.array([0, 14, 30, 60])
    keys = [shared, shared, other, shared]
    together = bezier.fit(data, keys, handles=handles)
    values = bezier.evaluate_fit(keys, together, 61)
    for c in range(4):
        alone = bezier.fit(data[:, c : c + 1], [keys[c]], handles=handles)
        for part in ("values", "right", "left"):
            np.testing.assert_allclose(
                getattr(together, part)[c], getattr(alone, part)[0], rtol=1e-10, atol=1e-12
            )
        np.testing.assert_allclose(values[:, c], bezier.evaluate_fit([keys[c]], alone, 61)[:, 0], atol=1e-12)


def test_pinned_ends_are_the_least_squares_given_the_data_at_the_ends():
    """FREE, key values fitted, both ends pinned: the ends the data's, the rest a dense lstsq given them."""
    rng = np.random.default_rng(6)
    data = np.cumsum(rng.normal(size=(61, 1)), axis=0)
    keys = np.array([0, 12, 30, 47, 60])
    fitted = bezier.fit(data, [keys], fit_values=True, ridge=0.0, pinned_ends=(np.zeros(1), np.zeros(1)))
    assert fitted.values[0][0] == data[0, 0] and fitted.values[0][-1] == data[60, 0]
    design = np.zeros((61, 3 * len(keys) - 2))  # unknowns v0 r0 l1 v1 r1 l2 …
    for s, (a, b) in enumerate(zip(keys[:-1], keys[1:], strict=True)):
        f = np.arange(a, b + 1)
        design[f, 3 * s : 3 * s + 4] = bezier.basis((f - a) / (b - a))
    y = data[:, 0] - design[:, 0] * data[0, 0] - design[:, -1] * data[60, 0]
    want, *_ = np.linalg.lstsq(design[:, 1:-1], y, rcond=None)
    got = np.stack([fitted.right[0], fitted.left[0], np.append(fitted.values[0][1:-1], np.nan)], -1).ravel()
    np.testing.assert_allclose(got[:-1], want, rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("handles", bezier.HANDLE_TYPES)
@pytest.mark.parametrize("fit_values", [True, False])
def test_two_fits_pinned_at_their_join_meet_on_the_data(handles, fit_values):
    """Two halves fitted apart, pinned where they meet: one key value there (the data's) and, ALIGNED, one
    slope (the given one) on both sides."""
    rng = np.random.default_rng(7)
    data = np.cumsum(rng.normal(size=(81, 3)), axis=0)
    slope = rng.normal(size=3)
    first = bezier.fit(data[:41], [np.array([0, 15, 40])] * 3, handles=handles, fit_values=fit_values,
                       pinned_ends=(None, slope))  # fmt: skip
    second = bezier.fit(data[40:], [np.array([0, 22, 40])] * 3, handles=handles, fit_values=fit_values,
                        pinned_ends=(slope, None))  # fmt: skip
    for c in range(3):
        assert first.values[c][-1] == second.values[c][0] == data[40, c]
        if handles == "ALIGNED":  # the handles at thirds of segments of 25 and 22 frames
            np.testing.assert_allclose((data[40, c] - first.left[c][-1]) / (25 / 3), slope[c], rtol=1e-12)
            np.testing.assert_allclose((second.right[c][0] - data[40, c]) / (22 / 3), slope[c], rtol=1e-12)
    whole = bezier.fit(data[:41], [np.array([0, 15, 40])] * 3, handles=handles, fit_values=fit_values)
    assert whole.values[0][0] != data[0, 0] or not fit_values  # unpinned: the end values fitted
