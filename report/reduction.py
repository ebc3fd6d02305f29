"""Key reduction against uniform keys at the same key budget: the points of the report and ``evaluate``.

A *budget* is the fraction of keyframe points kept.  Keys are counted the
same way for every method: keyframe points summed over the rotation and
root-location channels — on the bpy-free path the AMC dof channels and the
root ``tx ty tz`` (:class:`interp.error_model.AmcErrorModel`'s channels);
for Blender's Decimate, its F-curves on the imported armature, as a fraction
of the source action's keyframe points.

* uniform keys: every interpolator with keys every ``N + 1`` frames, ``N``
  the nearest to the budget (:func:`uniform_n`);
* ``reduce_poses`` / ``reduce_curves``: :func:`interp.reduce.reduce` at the
  budget (FREE handles, as ``cli.py reduce``);
* ``blender_decimate`` (optional): a ``decimate(keep)`` callable that
  returns Blender's result as rotations (:class:`Decimated`); it is injected
  by the caller, so this module stays bpy-free.

Every error is over every frame of the clip against the capture (a reduced
key is refitted, so key frames count too): geodesic degrees of each bone
with rotation dofs, MPJPE in cm (the mean over joints of the world distance),
the same forward kinematics as :mod:`interp.metrics`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..interp import keyframes, methods
from ..interp import reduce as key_reduction
from ..interp.error_model import AmcErrorModel
from ..interp.kinematics import forward_kinematics
from ..interp.metrics import Evaluator, Summary, geodesic_degrees, joint_errors_cm

REDUCE_METHODS = ("reduce_poses", "reduce_curves")
DECIMATE = "blender_decimate"
LABELS = {
    "reduce_poses": "Reduce Keys, POSES",
    "reduce_curves": "Reduce Keys, CURVES",
    DECIMATE: "Blender Decimate (ratio)",
}
#: One point: a method at a budget on a clip; ``keys`` keyframe points, ``kept`` their fraction.
POINT_COLUMNS = (
    "clip", "budget", "method", "N", "keys", "kept", "geo_mean_deg", "geo_p95_deg", "geo_max_deg",
    "mpjpe_mean_cm", "mpjpe_p95_cm", "mpjpe_max_cm", "seconds",
)  # fmt: skip


@dataclass(frozen=True)
class Decimated:
    """Blender's Decimate of one clip at one budget, as the report needs it (bpy-free)."""

    keys: int  # keyframe points of the decimated F-curves
    kept: float  # keys / the source action's keyframe points on the same curves
    rotations: np.ndarray  # (F, B, 4) local rotations in ASF joint space, bones in the clip's order
    translation: np.ndarray  # (F, 3) root translation, AMC units
    seconds: float


def uniform_n(n_frames: int, budget: float) -> int:
    """``N`` (frames dropped between keys): uniform keys every ``N + 1`` frames, nearest ``budget``."""
    return int(min(max(round(1.0 / budget) - 1, 0), max(n_frames - 2, 0)))


class FrameErrors:
    """Errors of whole-clip rotations and translations against the capture, on every frame."""

    def __init__(self, skeleton, channels):
        self.evaluator = Evaluator(skeleton, channels)

    def __call__(self, rotations, translation) -> tuple[np.ndarray, np.ndarray]:
        """Geodesic degrees ``(F, B')`` and per-frame MPJPE ``(F,)`` cm."""
        ev = self.evaluator
        geo = geodesic_degrees(ev.truth_rotations[:, ev.rotating], np.asarray(rotations)[:, ev.rotating])
        pos = forward_kinematics(ev.skeleton, ev.channels, rotations_q=rotations, translation=translation)
        return geo, joint_errors_cm(ev.truth_positions, pos, ev.skeleton).mean(axis=1)


def _point(name, budget, method, n, keys, kept, errors, seconds) -> dict:
    geo, mpjpe = (Summary.of(e) for e in errors)
    return {
        "clip": name, "budget": budget, "method": method, "N": n, "keys": int(keys), "kept": float(kept),
        "geo_mean_deg": geo.mean, "geo_p95_deg": geo.p95, "geo_max_deg": geo.max,
        "mpjpe_mean_cm": mpjpe.mean, "mpjpe_p95_cm": mpjpe.p95, "mpjpe_max_cm": mpjpe.max,
        "seconds": seconds,
    }  # fmt: skip


def reduced_channels(model: AmcErrorModel, red: key_reduction.Reduction):
    """The reduction's curves at every frame as AMC channels (what ``cli.py reduce`` writes)."""
    return model.to_channels(red.evaluate())


def reduction_points(
    name, skeleton, channels, budgets, *, method_ids=(), decimate=None, keep_last=True, progress=None
) -> list[dict]:
    """:data:`POINT_COLUMNS` rows of one clip per budget: uniform keys per method, POSES, CURVES, Decimate."""
    model = AmcErrorModel(skeleton, channels)
    n_ch = model.n_channels
    errors_of = FrameErrors(skeleton, channels)
    out = []
    for budget in budgets:
        n = uniform_n(channels.n_frames, budget)
        schedule = keyframes.uniform(channels.n_frames, n, keep_last=keep_last)
        for m in method_ids:
            started = time.perf_counter()
            r = methods.run(channels, schedule, m)
            errors = errors_of(r.rotations, r.translation)
            kept = schedule.n_keys / channels.n_frames
            keys = schedule.n_keys * n_ch
            out.append(_point(name, budget, m.lower(), n, keys, kept, errors, time.perf_counter() - started))
            if progress is not None:
                progress.step(f"{name} {100 * budget:.1f}% {m.lower()}")
        for method in REDUCE_METHODS:
            started = time.perf_counter()
            red = key_reduction.reduce(model, mode=method[7:].upper(), ratio=budget)
            ch = reduced_channels(model, red)
            errors = errors_of(ch.quaternions(), ch.translation)
            out.append(
                _point(name, budget, method, "", red.n_keys, red.ratio, errors, time.perf_counter() - started)
            )
            if progress is not None:
                progress.step(f"{name} {100 * budget:.1f}% {method}")
        if decimate is not None:
            d = decimate(budget)
            errors = errors_of(d.rotations, d.translation)
            out.append(_point(name, budget, DECIMATE, "", d.keys, d.kept, errors, d.seconds))
            if progress is not None:
                progress.step(f"{name} {100 * budget:.1f}% decimate")
    return out


def steps(n_budgets: int, n_methods: int, decimate: bool) -> int:
    """Progress steps of :func:`reduction_points` for one clip."""
    return n_budgets * (n_methods + len(REDUCE_METHODS) + (1 if decimate else 0))
