"""How much each channel moves the joints: the weights that turn channel errors into joint errors.

Key reduction measures a segment's error per channel; the joints it moves
weigh it: :func:`sensitivities` gives, per channel, the squared cm of mean
joint displacement per squared unit (finite differences of an error model,
:mod:`interp.error_model` or :mod:`interp.rig`, on a subsample of frames), and
:func:`frame_errors` the exact errors of a result against the capture.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Sensitivity:
    """Squared cm of mean joint displacement per squared unit of each channel (``(C,)``)."""

    weights: np.ndarray  # (C,) (1/J) Σ_j |∂p_j/∂v_c|², averaged over the sampled frames
    degrees: np.ndarray | None  # (C, B) joint angle (degrees) per unit of channel c, per bone


def sensitivities(model, *, samples: int = 24, degrees: bool = False, channels=None) -> Sensitivity:
    """Forward finite differences of ``model.positions`` (and ``rotations``) on ``samples`` frames.

    The step is far inside the linear regime (a relative error of the order of
    the step, 1e-4 of a channel's range) and far above rounding.  ``channels``
    ``(C,)`` bool: the channels to probe (default all); the others get zero (a
    flat channel, keyed exactly, never needs its weight).
    """
    values = np.asarray(model.values, dtype=np.float64)
    n_frames, n_ch = values.shape
    probed = np.ones(n_ch, dtype=bool) if channels is None else np.asarray(channels, dtype=bool)
    frames = np.unique(np.linspace(0, n_frames - 1, min(samples, n_frames)).round().astype(int))
    base = values[frames]
    span = values.max(axis=0) - values.min(axis=0)
    step = 1e-4 * np.maximum(span, 1.0)
    moves = np.eye(n_ch)[probed] * step  # (P, C): one probed channel stepped per row
    probe = np.concatenate([base, (base[:, None, :] + moves).reshape(-1, n_ch)])  # S + S·P frames
    n, p = len(frames), len(moves)
    at = step[probed][None, :, None, None]
    pos = model.positions(probe)
    d = (pos[n:].reshape(n, p, *pos.shape[1:]) - pos[:n, None]) / at  # (S, P, J, 3) cm/unit
    weights = np.zeros(n_ch)
    weights[probed] = (d**2).sum(-1).mean(-1).mean(0)
    angle = None
    if degrees:
        rot = model.rotations(probe)
        moved, still = rot[n:].reshape(n, p, *rot.shape[1:]), rot[:n, None]
        dot = np.abs((moved * still).sum(-1)).clip(0.0, 1.0)
        angle = np.zeros((n_ch, rot.shape[1]))
        angle[probed] = (np.degrees(2.0 * np.arccos(dot)) / at[..., 0]).mean(0)  # (C, B)
    return Sensitivity(weights, angle)


def frame_errors(model, values: np.ndarray, *, truth_positions=None, truth_rotations=None,
                 degrees: bool = True, block: int = 4096) -> dict:  # fmt: skip
    """Exact errors of ``values`` against ``model.values``, per frame.

    ``mpjpe`` ``(F,)``: mean over joints of the joint distance (cm);
    ``deg`` ``(F,)`` (with ``degrees``): the largest joint angle error of the frame (degrees).
    Computed ``block`` frames at a time (each frame's numbers are its own; the angle ignores a
    quaternion's sign): the model's temporaries stay a block's.
    """
    n = len(values)
    out = {"mpjpe": np.empty(n)}
    if degrees:
        out["deg"] = np.empty(n)
    for start in range(0, n, block):
        part = slice(start, start + block)
        truth = model.positions(model.values[part]) if truth_positions is None else truth_positions[part]
        out["mpjpe"][part] = np.linalg.norm(model.positions(values[part]) - truth, axis=-1).mean(-1)
        if degrees:
            qa = model.rotations(model.values[part]) if truth_rotations is None else truth_rotations[part]
            dot = np.abs((qa * model.rotations(values[part])).sum(-1)).clip(0.0, 1.0)
            out["deg"][part] = np.degrees(2.0 * np.arccos(dot)).max(-1)
    return out
