"""The gap benchmark: random gaps refilled per method, scored against the capture; the glitch finder's recall.

Trials are seeded: per gap length, ``trials`` gaps (one per trial) at random
places, half on the whole body and half on one limb.  Each method fills the
gap (:func:`interp.gaps.fill`); the score is the MPJPE (cm, the mean over all
joints, :mod:`interp.metrics`) on the gap's frames and the joints' largest
acceleration on the gap's boundary frames against the capture's own 99th
percentile.  ``baseline(name, schedule) -> Interpolation`` (Blender's
F-curves on the frames left, as ``cli.py evaluate --blender-baseline``)
adds its row; a limb trial takes its rotations for the gap's bones only
(F-curves are per channel: thinning the other bones' curves does not change
the gap bones').

numpy only (no bpy): Blender comes in through ``baseline``.
"""

from __future__ import annotations

import time

import numpy as np

from ..interp import gaps as G
from ..interp import glitches
from ..interp import rotations as rot
from ..interp.euler import other_branch
from ..interp.keyframes import explicit
from ..interp.kinematics import chain, cm_per_unit, forward_kinematics

LENGTHS = (5, 10, 20, 40, 80)
#: The limbs of a one-limb trial (the bones a clip has of each).
LIMBS = {
    "left leg": ("lfemur", "ltibia", "lfoot", "ltoes"),
    "right leg": ("rfemur", "rtibia", "rfoot", "rtoes"),
    "left arm": ("lhumerus", "lradius", "lwrist", "lhand", "lfingers", "lthumb"),
    "right arm": ("rhumerus", "rradius", "rwrist", "rhand", "rfingers", "rthumb"),
}
BLENDER = "BLENDER_FCURVE"
#: Known frames kept on each side of a trial's gap (the boundary frames the score looks at).
MARGIN = 2


def gap_trials(names, n_frames: int, length: int, trials: int, rng) -> list[tuple[str, list[int], int]]:
    """``(kind, bones, first)`` of each trial: even trials the whole body, odd ones a random limb."""
    if n_frames < length + 2 * MARGIN:
        return []
    limbs = {k: [names.index(n) for n in v if n in names] for k, v in LIMBS.items()}
    limbs = {k: v for k, v in limbs.items() if v}
    out = []
    for i in range(trials):
        first = int(rng.integers(MARGIN, n_frames - length - MARGIN + 1))
        if i % 2 == 0 or not limbs:
            out.append(("body", list(range(len(names))), first))
        else:
            kind = list(limbs)[int(rng.integers(len(limbs)))]
            out.append((kind, limbs[kind], first))
    return out


class GapScorer:
    """The capture's joints once (FK, their acceleration's 99th percentile), then fills scored against it."""

    def __init__(self, skeleton, channels):
        self.skeleton, self.channels = skeleton, channels
        self.chain = chain(skeleton, channels.names)
        self.truth_q = channels.quaternions()
        self.truth = forward_kinematics(skeleton, channels, rotations_q=self.truth_q)
        self.cm = cm_per_unit(skeleton)
        acc = np.linalg.norm(np.diff(self.truth, 2, axis=0), axis=-1) * self.cm  # (F-2, J) cm/frame²
        self.acc_p99 = float(np.percentile(acc, 99))

    def score(self, rotations, translation, first: int, last: int) -> tuple[float, float]:
        """MPJPE (cm) on ``first..last`` and the largest joint acceleration (cm/frame²) on the frames
        ``first - 1, first, last, last + 1`` of a result (``rotations`` ``(F, B, 4)``, ``translation``)."""
        lo, hi = max(first - 2, 0), min(last + 3, len(rotations))
        pos = forward_kinematics(self.skeleton, self.channels, rotations_q=rotations[lo:hi],
                                 translation=translation[lo:hi])  # fmt: skip
        inside = slice(first - lo, last + 1 - lo)
        mpjpe = float(np.linalg.norm(pos[inside] - self.truth[first : last + 1], axis=-1).mean() * self.cm)
        acc = np.linalg.norm(np.diff(pos, 2, axis=0), axis=-1) * self.cm  # at frames lo + 1 .. hi - 2
        at = [f - lo - 1 for f in (first - 1, first, last, last + 1) if lo + 1 <= f <= hi - 2]
        return mpjpe, float(acc[at].max()) if at else 0.0


def gap_rows(clips, method_ids, lengths=LENGTHS, *, trials: int = 100, seed: int = 0, baseline=None,
             progress=None) -> list[dict]:  # fmt: skip
    """One row per (clip, gap length, method): ``clips`` ``(name, skeleton, channels)``; ``method_ids`` of
    :data:`interp.gaps.FILL_METHODS`.  Columns: clip, gap, method, trials, mpjpe_cm (the mean over
    trials), mpjpe_p95_cm (over trials), boundary_acc_p99 (the fraction of trials whose boundary
    acceleration is within the capture's 99th percentile), capture_within (the same of the capture itself
    on those frames), boundary_vs_capture (the median over trials of the fill's largest boundary
    acceleration over the capture's on the same frames), vs_blender (mpjpe / Blender's), seconds (per
    fill)."""
    rows = []
    for name, skeleton, channels in clips:
        scorer = GapScorer(skeleton, channels)
        F = channels.n_frames
        for length in lengths:
            rng = np.random.default_rng([seed, length])
            cases = gap_trials(channels.names, F, length, trials, rng)
            if not cases:
                continue
            results: dict[str, list] = {}
            truth_acc = []
            for _kind, bones, first in cases:
                last = first + length - 1
                truth_acc.append(scorer.score(scorer.truth_q, channels.translation, first, last)[1])
                gaps = [G.Gap(channels.names[b], first, last) for b in bones]
                for method in method_ids:
                    t = time.perf_counter()
                    out = G.fill(channels, gaps, method, chain=scorer.chain)
                    seconds = time.perf_counter() - t
                    results.setdefault(method, []).append(
                        (*scorer.score(out.rotations, out.channels.translation, first, last), seconds)
                    )
                if baseline is not None:
                    t = time.perf_counter()
                    keys = np.r_[0:first, last + 1 : F]
                    r = baseline(name, explicit(keys, F))
                    q = scorer.truth_q.copy()
                    q[first : last + 1, bones] = rot.quat_continuous(
                        r.rotations[first : last + 1, bones], axis=0
                    )
                    trans = channels.translation
                    if 0 in bones:
                        trans = r.translation
                    seconds = time.perf_counter() - t
                    results.setdefault(BLENDER, []).append((*scorer.score(q, trans, first, last), seconds))
                if progress is not None:
                    progress.step(f"{name} gap {length}")
            truth_acc = np.asarray(truth_acc)
            within_truth = float(np.mean(truth_acc <= scorer.acc_p99))
            ref = np.mean([r[0] for r in results[BLENDER]]) if BLENDER in results else np.nan
            for method, values in results.items():
                v = np.asarray(values)
                rows.append(dict(
                    clip=name, gap=length, method=method.lower(), trials=len(v),
                    mpjpe_cm=float(v[:, 0].mean()), mpjpe_p95_cm=float(np.percentile(v[:, 0], 95)),
                    boundary_within_p99=float(np.mean(v[:, 1] <= scorer.acc_p99)),
                    capture_within_p99=within_truth, acc_p99_cm=scorer.acc_p99,
                    boundary_vs_capture=float(np.median(v[:, 1] / np.maximum(truth_acc, 1e-12))),
                    vs_blender=float(v[:, 0].mean() / ref), seconds=float(v[:, 2].mean()),
                ))  # fmt: skip
    return rows


GAP_COLUMNS = ("clip", "gap", "method", "trials", "mpjpe_cm", "mpjpe_p95_cm", "vs_blender",
               "boundary_within_p99", "capture_within_p99", "boundary_vs_capture", "seconds")  # fmt: skip


def markdown(rows, columns=GAP_COLUMNS) -> str:
    """The rows as a Markdown table (numbers to 3 significant digits)."""

    def cell(v):
        if isinstance(v, float):
            return "–" if np.isnan(v) else f"{v:.3g}"
        return str(v)

    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(cell(r[c]) for c in columns) + " |" for r in rows]
    return "\n".join(lines)


# --- the glitch finder ------------------------------------------------------------------------

KINDS = ("pop", "flip", "frozen", "dropout")


def inject(channels, kind: str, bone: int, first: int, n: int, rng):
    """A copy of ``channels`` with a glitch of ``kind`` on frames ``first .. first + n - 1`` of ``bone``:
    ``pop`` a rotation of 15–90° about a random axis in the span of the bone's dof axes, ``flip`` the
    other Euler branch (3-dof bones), ``frozen`` the frame before held, ``dropout`` every dof 0 (the rest
    pose, as a capture writes a bone it lost)."""
    out = channels.copy()
    frames = slice(first, first + n)
    order = channels.orders[bone]
    if kind == "pop":  # about an axis the bone can turn about (its dofs' axes), so that it shows whole
        axis = rng.normal(size=3) * channels.dof_mask[bone]
        angle = np.radians(rng.uniform(15.0, 90.0))
        pop = rot.quat_exp(0.5 * angle * axis / np.linalg.norm(axis))
        q = rot.quat_multiply(channels.quaternions()[frames, bone], pop)
        e = rot.quat_to_euler(q, order, dof_mask=channels.dof_mask[bone])
        out.euler[frames, bone] = np.degrees(e)
    elif kind == "flip":
        out.euler[frames, bone] = np.degrees(other_branch(np.radians(channels.euler[frames, bone]), order))
    elif kind == "dropout":
        out.euler[frames, bone] = 0.0
    else:
        out.euler[frames, bone] = channels.euler[first - 1, bone]
    return out


#: The end bones that one or two CMU markers carry (hands, fingers, thumbs, wrists, toes): their markers
#: really swap and drop out, so the finder's flags there on a clip as it is are mostly true glitches.  The
#: flags on the other bones (the main bones, each tracked by several markers) are counted as false gaps
#: (an upper bound) unless the raw values show a dropout there (:func:`on_rest_pose`).
END_BONES = (
    *("lhand", "rhand", "lfingers", "rfingers", "lthumb", "rthumb"),
    *("lwrist", "rwrist", "ltoes", "rtoes"),
)
#: A bone next to a dropout is off its rest pose by more than this (degrees, on one of its dofs).
REST_OFF_DEG = 0.5


def on_rest_pose(channels, gap) -> bool:
    """Whether a flag is a dropout as the file wrote it, read off the raw values (``channels.euler``, not
    the finder's judgement): the bone has dofs, all of them exactly 0.0 on every frame of the flag, and
    one of them more than :data:`REST_OFF_DEG` off 0 on each frame next to it (those the clip has, one at
    least).  A flag only partly on such frames, or on a part of a longer run at 0, is not (counted false:
    its other frames are the finder's guess)."""
    b = channels.index(gap.bone)
    values = channels.euler[:, b][:, channels.dof_mask[b]]
    next_to = [f for f in (gap.first - 1, gap.last + 1) if 0 <= f < len(values)]
    if not values.shape[1] or not next_to:
        return False
    at_rest = bool(np.all(values[gap.first : gap.last + 1] == 0.0))
    return at_rest and all(np.abs(values[f]).max() > REST_OFF_DEG for f in next_to)


#: An injected glitch that moves the bone less than this (degrees) is no glitch (a freeze of a still bone).
NO_OP_DEG = 2.0


def _change_deg(a, b, bone: int, first: int, n: int) -> float:
    qa = a.quaternions(slice(first, first + n))[:, bone]
    qb = b.quaternions(slice(first, first + n))[:, bone]
    return float(np.degrees(rot.quat_angle(qa, qb)).max())


def glitch_rows(clips, *, trials: int = 100, seed: int = 0, progress=None) -> list[dict]:
    """Per clip and glitch kind: recall of :func:`interp.glitches.find` on ``trials`` injected glitches
    (one per trial on a random bone that moves, away from what the finder flags on the clean clip; a glitch
    that moves the bone less than :data:`NO_OP_DEG` is skipped), and the gaps it flags on the clip as it
    is (per 1000 frames): all of them (``clean clip``), those on the main bones (``main-bone flags``, not
    on :data:`END_BONES`) and those of them not a dropout in the raw values (``false gaps``,
    :func:`on_rest_pose`)."""
    rows = []
    for name, skeleton, channels in clips:
        near = glitches.neighbours(skeleton, channels.names)
        t = time.perf_counter()
        clean = glitches.find(channels, skeleton=skeleton, near=near)
        seconds = time.perf_counter() - t
        F = channels.n_frames
        speed = np.degrees(np.linalg.norm(glitches.angular_velocity(channels.quaternions()), axis=-1))
        moving = np.flatnonzero(channels.dof_mask.any(axis=1) & (np.median(speed, axis=0) > 0.05))
        three = [b for b in moving if channels.dof_mask[b].all()]
        busy = G.gaps_to_mask(clean, channels.names, F)
        rows.append(dict(clip=name, kind="clean clip", trials=F, found=len(clean),
                         per_1000=1000.0 * len(clean) / F, seconds=seconds))  # fmt: skip
        main = [g for g in clean if g.bone not in END_BONES]
        false = [g for g in main if not on_rest_pose(channels, g)]
        for kind, flags in (("main-bone flags", main), ("false gaps", false)):
            rows.append(dict(clip=name, kind=kind, trials=F, found=len(flags),
                             per_1000=1000.0 * len(flags) / F, seconds=np.nan))  # fmt: skip
        for kind in KINDS:
            rng = np.random.default_rng([seed, KINDS.index(kind)])
            hits = done = 0
            for _ in range(trials):
                low, high = {"pop": (1, 6), "dropout": (1, 31)}.get(kind, (5, 31))
                n = int(rng.integers(low, high))
                pool = three if kind == "flip" else moving
                bone = int(pool[rng.integers(len(pool))])
                first = int(rng.integers(2, F - n - 2))
                if busy[max(first - 10, 0) : first + n + 10, bone].any():
                    continue  # the clean clip's own glitch there: not a clean test
                bad = inject(channels, kind, bone, first, n, rng)
                if kind != "flip" and _change_deg(channels, bad, bone, first, n) < NO_OP_DEG:
                    continue  # a freeze of a bone at rest changes nothing: not a glitch
                found = glitches.find(bad, skeleton=skeleton, near=near)
                done += 1
                bone_name = channels.names[bone]
                hits += any(
                    g.bone == bone_name and g.first <= first + n - 1 and g.last >= first for g in found
                )
                if progress is not None:
                    progress.step(f"{name} {kind}")
            rows.append(dict(clip=name, kind=kind, trials=done, found=hits,
                             per_1000=100.0 * hits / max(done, 1), seconds=np.nan))  # fmt: skip
    return rows


def fill_speed(channels, method: str, *, n_gaps: int = 40, length: int = 40, repeat: int = 3,
               chain=None) -> float:  # fmt: skip
    """Seconds (best of ``repeat``) to fill ``n_gaps`` whole-body gaps of ``length`` frames at once, spread
    evenly over the clip (``chain``: as :func:`interp.gaps.fill`)."""
    F = channels.n_frames
    step = (F - 4) // n_gaps
    gaps = [G.Gap(n, 2 + i * step, 2 + i * step + length - 1) for i in range(n_gaps) for n in channels.names]
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        G.fill(channels, gaps, method, chain=chain)
        best = min(best, time.perf_counter() - t)
    return best
