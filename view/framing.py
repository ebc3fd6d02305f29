"""Camera framing of moving figures, pure numpy: a fixed view direction, a dolly path.

The closed-form fit of a camera position that keeps sampled points inside a
frustum (with margins, more at the top where labels are), and the smoothing
that turns those positions into a path that never cuts anyone off
(Gaussian sideways and vertically, a running maximum on the distance).
``blender.camera`` samples the figures in Blender and keys the result.
"""

from __future__ import annotations

import math

import numpy as np


def view_rotation(azimuth_deg: float = 0.0, elevation_deg: float = 12.0) -> np.ndarray:
    """Camera-to-world rotation ``(3, 3)``: columns = camera right, up, backward (local x, y, z).

    Azimuth 0 looks along +Y (Blender's front view), the row of a
    side-by-side layout (along +X) runs left to right; the elevation tilts the
    view down onto the figures.
    """
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    forward = np.array([math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), -math.sin(el)])
    right = np.array([math.cos(az), -math.sin(az), 0.0])
    up = np.cross(right, forward)
    return np.stack([right, up, -forward], axis=1)


def _fit_axis(depth, coord, lo, hi):
    """Camera coordinate along one image axis and the depth it needs, per sample.

    Points with ``coord`` (along the axis) and ``depth`` (along the camera's
    backward axis) must satisfy ``-lo ≤ (coord - c) / (d - depth) ≤ hi``;
    returns the centre ``c`` and the smallest ``d`` (closed form of the
    two families of half-planes).
    """
    a1 = np.max(depth + coord / hi, axis=-1)
    a2 = np.max(depth - coord / lo, axis=-1)
    c = (a1 - a2) / (1.0 / hi + 1.0 / lo)
    return c, a1 - c / hi


def fit_positions(points, rotation, tan_x, tan_y, *, margin=0.1, top=0.2):
    """Camera positions ``(S, 3)`` that frame each sample's points ``(S, P, 3)``.

    ``tan_x``/``tan_y`` are the half-angle tangents of the frustum;
    ``margin`` the fraction of the half-frame kept free at the sides and
    bottom, ``top`` at the top (labels).
    """
    local = np.asarray(points, dtype=np.float64) @ rotation  # (S, P, 3) in camera axes
    sx = tan_x * (1 - margin)
    cx, dx = _fit_axis(local[..., 2], local[..., 0], sx, sx)
    cy, dy = _fit_axis(local[..., 2], local[..., 1], tan_y * (1 - margin), tan_y * (1 - top))
    d = np.maximum(dx, dy)
    # The binding axis fixed d; centre the other one in its (now wider) feasible interval.
    cx = _centre(local[..., 2], local[..., 0], sx, sx, d)
    cy = _centre(local[..., 2], local[..., 1], tan_y * (1 - margin), tan_y * (1 - top), d)
    return np.stack([cx, cy, d], axis=-1) @ rotation.T


def _centre(depth, coord, lo, hi, d):
    """The middle of the camera coordinates that keep every point in view at backward coordinate ``d``."""
    room = d[..., None] - depth
    return (np.max(coord - hi * room, axis=-1) + np.min(coord + lo * room, axis=-1)) / 2


def required_depth(points, centre_xy, rotation, tan_x, tan_y, *, margin=0.1, top=0.2):
    """Smallest backward coordinate per sample for cameras at fixed sideways/vertical centres."""
    local = np.asarray(points, dtype=np.float64) @ rotation
    sx, lo, hi = tan_x * (1 - margin), tan_y * (1 - margin), tan_y * (1 - top)
    du = np.abs(local[..., 0] - centre_xy[:, 0:1]) / sx
    dv = local[..., 1] - centre_xy[:, 1:2]
    dv = np.where(dv > 0, dv / hi, -dv / lo)
    return np.max(local[..., 2] + np.maximum(du, dv), axis=-1)


def gaussian_smooth(values, sigma: float) -> np.ndarray:
    """Gaussian smoothing along axis 0 (edges padded with the end values)."""
    values = np.asarray(values, dtype=np.float64)
    if sigma <= 0 or len(values) < 2:
        return values.copy()
    radius = max(1, int(math.ceil(3 * sigma)))
    kernel = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma) ** 2)
    kernel /= kernel.sum()
    pad = np.concatenate([np.repeat(values[:1], radius, 0), values, np.repeat(values[-1:], radius, 0)])
    out = np.empty_like(values)
    flat = pad.reshape(len(pad), -1)
    for j in range(flat.shape[1]):
        out.reshape(len(values), -1)[:, j] = np.convolve(flat[:, j], kernel, mode="valid")
    return out


def running_max(values, radius: int) -> np.ndarray:
    """The maximum over a window of ``2 radius + 1`` samples, along axis 0."""
    values = np.asarray(values, dtype=np.float64)
    if radius <= 0:
        return values.copy()
    pad = np.concatenate([np.repeat(values[:1], radius), values, np.repeat(values[-1:], radius)])
    windows = np.lib.stride_tricks.sliding_window_view(pad, 2 * radius + 1)
    return windows.max(axis=-1)


def dolly_track(points, rotation, tan_x, tan_y, *, sigma: float = 4.0, margin=0.1, top=0.2):
    """Smoothed camera positions ``(S, 3)`` framing every sample of ``points`` ``(S, P, 3)``."""
    fit = fit_positions(points, rotation, tan_x, tan_y, margin=margin, top=top) @ rotation
    centre = gaussian_smooth(fit[:, :2], sigma)
    need = required_depth(points, centre, rotation, tan_x, tan_y, margin=margin, top=top)
    radius = int(math.ceil(2 * sigma))
    depth = np.maximum(gaussian_smooth(running_max(need, radius), sigma), need)
    return np.column_stack([centre, depth]) @ rotation.T
