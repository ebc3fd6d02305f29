"""Pattern fill: a long gap refilled from the stretch of the same clip that moves the same way around it.

Where a clip repeats itself (walk and run cycles, repeated moves), the poses
around a gap recur elsewhere; the frames that followed them there are a far
better guess for the gap than any curve.  :func:`match` finds the stretch
whose surroundings best match the gap's (the gap's bones on the frames
before and after it, the other bones on every frame of the window: a limb's
gap is matched on the whole body's phase); :func:`apply` copies it and adds
a smooth correction, an offset in the tangent space of the rotations (and
in R³ for the root translation) that takes the copy onto the boundary poses
and their velocities, so that the fill joins the capture with continuous
position and velocity (:func:`_offset`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import rotations as rot

#: Frames on each side of a gap matched (and that the source stretch must have known too).
WINDOW = 24
#: Window frames compared at most (every k-th frame of a long window): the match is a sliding dot
#: product over the whole clip, this bounds its size.
SAMPLES = 24
#: The RMS angle (degrees) over the matched bones and frames below which ``AUTO`` takes the match.
ACCEPT_DEG = 6.0
#: Weight of the other bones' frames inside the gap against the gap bones' frames around it.
INSIDE_WEIGHT = 0.5
#: Source stretch lengths tried, as factors of the gap's (a repeated move is rarely exactly as fast: the
#: window after the gap is matched at the source's own end, so a faster or slower repetition is found).
SCALES = (0.95, 1.0, 1.05)
#: The vertical axis of the root translation (ASF: y), which the root turns about between repetitions.
UP = 1
#: How fast the velocity part of the offset fades into the gap (:func:`_offset`: the exponent ``p`` of its
#: slope basis ``τ (1 - τ)^p``) for a match costing at most ``FADE_DEG`` (RMS degrees); a poorer match keeps
#: the cubic Hermite's 2: its copy is off the capture anyway, and the boundary velocities carried deep
#: into the gap (as a spline does) are its better guess there (on the benchmark clips, the fade helps the
#: matches up to about 10° and hurts the poorer ones).
FADE = 6
FADE_DEG = 10.0
#: Stretches averaged (the best ones at least a gap length apart and at most 1.5× + 0.5° the best's RMS
#: cost, each brought onto the boundaries).
TOP = 3
#: Known frames on each side of a gap (and of a source stretch) that bring the stretch onto the gap
#: (:func:`_ends`: the boundary value and a centred slope).
ENDS = 3
#: Source stretches start at most this many frames before or after the gap (100 s at 120 fps): a move
#: repeats within a take, and the search's cost and memory per gap stay bounded on a long clip.
SEARCH = 12000
#: Source starts compared at once.
BLOCK = 4096


@dataclass(frozen=True)
class Match:
    """The best stretch for a gap: its first frame ``source`` (the gap's first frame's twin), its cost (RMS
    degrees over the matched rotations) and whether ``AUTO`` takes it; ``sources``: the stretches
    averaged (``source`` first)."""

    source: int
    cost: float
    accept: bool
    sources: tuple[int, ...] = ()
    lengths: tuple[int, ...] = ()  # the source stretches' lengths (time-scaled onto the gap)


def _valid_starts(known_bones, n_before: int, n_after: int, length: int) -> np.ndarray:
    """The source starts ``s`` whose frames ``s - n_before .. s + length - 1 + n_after`` are all known."""
    F = len(known_bones)
    span = n_before + length + n_after
    if span > F:
        return np.zeros(0, dtype=np.int64)
    c = np.concatenate(([0], np.cumsum(~known_bones)))
    lo = np.arange(F - span + 1)
    ok = c[lo + span] - c[lo] == 0
    return lo[ok] + n_before


def match(
    quats,
    known,
    first: int,
    last: int,
    bones,
    *,
    window: int = WINDOW,
    samples: int = SAMPLES,
    accept_deg: float = ACCEPT_DEG,
    inside_weight: float = INSIDE_WEIGHT,
    exclude=(0,),
    top: int = TOP,
    scales=SCALES,
    search: int = SEARCH,
) -> Match | None:
    """The best source stretch for the gap ``first..last`` of ``bones``, or None (no room, or no stretch).

    ``quats`` ``(F, B, 4)`` the clip's rotations, ``known`` ``(F, B)`` bool.  Needs ``window`` known frames
    on both sides of the gap; ``exclude``: bones left out of the cost (the root: its heading differs
    between repetitions of a move); ``search``: how far (frames) from the gap a source may start.
    """
    quats = np.asarray(quats)
    F, B = known.shape
    length = last - first + 1
    if first - window < 0 or last + window >= F:
        return None
    bones = np.asarray(bones)
    gap_known = known[:, bones].all(axis=1)
    if not gap_known[first - window : first].all() or not gap_known[last + 1 : last + 1 + window].all():
        return None
    t0 = first - window
    n_w = length + 2 * window
    offsets = np.arange(n_w)
    if n_w > samples:  # the window's frames evenly, always its two boundary frames' neighbourhoods
        offsets = np.unique(np.round(np.linspace(0, n_w - 1, samples)).astype(np.int64))
        offsets = np.union1d(offsets, [window - 1, window + length])
    weights = known[t0 + offsets].astype(np.float64)  # (n, B)
    inside = (offsets >= window) & (offsets < window + length)
    weights[inside] *= inside_weight
    weights[:, list(exclude)] = 0.0
    if weights.sum() == 0:  # nothing but excluded bones: match on them anyway
        weights = known[t0 + offsets].astype(np.float64)
    total = weights.sum()
    target = quats[t0 + offsets]  # (n, B, 4)
    cols = np.flatnonzero(weights.any(axis=0))
    found = []  # (cost, start, source length)
    for n_src in sorted({max(1, int(round(length * k))) for k in scales}):
        starts = _valid_starts(gap_known, window, window, n_src)
        starts = starts[np.abs(starts - first) <= search]
        if not len(starts):
            continue
        # The source frame of each window offset: 1:1 around the gap, time-scaled inside it.
        rel = np.where(offsets < window, offsets - window, 0)
        rel = np.where(inside, np.round((offsets - window + 1) * (n_src + 1) / (length + 1)) - 1, rel)
        rel = np.where(offsets >= window + length, n_src + offsets - window - length, rel).astype(np.int64)
        cost = np.zeros(len(starts))
        for c0 in range(0, len(starts), BLOCK):  # blocks of starts: the gathers' temporaries stay small
            src = starts[c0 : c0 + BLOCK, None] + rel[None, :]  # (S, n)
            for b in cols:  # a loop over bones (≤ 31); each an (S, n) array
                d = np.abs(rot.quat_dot(quats[src, b], target[None, :, b]))
                miss = np.where(known[src, b], 1.0 - np.minimum(d, 1.0), 1.0)  # a source frame in a gap: none
                cost[c0 : c0 + BLOCK] += miss @ weights[:, b]
        found += zip(cost.tolist(), starts.tolist(), [n_src] * len(starts), strict=True)
    if not found:
        return None
    found.sort()
    picked = [found[0]]
    worst = (1.5 * np.sqrt(found[0][0]) + np.sqrt(total / 8.0) * np.radians(0.5)) ** 2  # RMS 1.5× + 0.5°
    for c in found[1:]:
        if len(picked) >= top or c[0] > worst:
            break
        if all(abs(c[1] - p[1]) >= length for p in picked):
            picked.append(c)
    cost, start, n_src = picked[0]
    rms = float(np.degrees(np.sqrt(8.0 * cost / total)))  # 1 - cos(θ/2) ≈ θ² / 8
    return Match(start, rms, rms <= accept_deg, tuple(p[1] for p in picked), tuple(p[2] for p in picked))


def _offset(h0, h1, m0, m1, tau, fade: int = 2):
    """The offset ``(L, ...)`` at ``tau`` ``(L,)``: values ``h0, h1`` at τ = 0, 1, slopes ``m0, m1`` per
    unit τ there.  The values are blended by the cubic Hermite's (smoothstep) weights; the slopes by
    ``τ (1 - τ)^fade`` and ``-τ^fade (1 - τ)``, which have the unit slope at their own end and none at
    the other.  ``fade = 2`` is the cubic Hermite.  A larger ``fade`` confines the velocity correction
    to the gap's ends: the velocity mismatch between the copy and the capture at a boundary is local
    (a step's timing), and the cubic carries it deep into the gap (its slope basis peaks at τ = 1/3 at
    0.15 × the gap's length × the mismatch per frame, and is 0.125 × at the middle), where it pushes a
    copy that moves like the capture off it; with ``fade = 6`` it peaks at τ = 1/7, 40 % as high, and
    is gone by the middle (0.008 ×)."""
    t = tau.reshape((-1,) + (1,) * np.ndim(h0))
    s = t * t * (3.0 - 2.0 * t)
    return (1.0 - s) * h0 + s * h1 + t * (1.0 - t) ** fade * m0 - t**fade * (1.0 - t) * m1


def _ends(off, first: int, last: int, span: int):
    """:func:`_offset`'s ends from offsets at frames ``first - 3 .. first - 1`` (``off[0:3]``) and
    ``last + 1 .. last + 3`` (``off[3:6]``): values at the boundary frames, slopes per unit τ (centred on
    2 frames)."""
    h0, h1 = off[2], off[3]
    m0 = (off[2] - off[0]) * 0.5 * span
    m1 = (off[5] - off[3]) * 0.5 * span
    return h0, h1, m0, m1


def apply(quats, translation, found: Match, first: int, last: int, bones):
    """The stretches of ``found`` brought onto the gap and averaged: rotations ``(L, n, 4)`` of ``bones``
    and the root translation ``(L, 3)``, continuous in value and velocity with the frames around the gap."""
    sources = found.sources or (found.source,)
    lengths = found.lengths or (last - first + 1,) * len(sources)
    fade = FADE if found.cost <= FADE_DEG else 2
    parts = [
        _onto(quats, translation, s, n, first, last, bones, fade)
        for s, n in zip(sources, lengths, strict=True)
    ]
    if len(parts) == 1:
        return parts[0]
    q = parts[0][0].copy()
    for other, _t in parts[1:]:
        q += rot.quat_align(other, parts[0][0])
    return rot.quat_normalize(q), np.mean([t for _q, t in parts], axis=0)


def _onto(quats, translation, s: int, n_src: int, first: int, last: int, bones, fade: int = 2):
    """The stretch of ``n_src`` frames from ``s`` time-scaled and brought onto the gap ``first..last``
    (:func:`_offset` with ``fade``)."""
    L = last - first + 1
    target_frames = np.r_[first - ENDS : first, last + 1 : last + 1 + ENDS]
    source_frames = np.r_[s - ENDS : s, s + n_src : s + n_src + ENDS]
    # the source time of each gap frame: boundary frames onto boundary frames
    at = s - 1 + np.arange(1, L + 1) * (n_src + 1) / (L + 1)
    lo = np.floor(at).astype(np.int64)
    frac = (at - lo)[:, None]
    bones = np.asarray(bones)
    tgt = quats[target_frames][:, bones]
    src = quats[source_frames][:, bones]
    # Offsets applied on the left (world side of the joint): target = exp(h) · source.
    delta = rot.quat_multiply(tgt, rot.quat_conjugate(src))
    delta = rot.quat_align(delta, np.array([1.0, 0.0, 0.0, 0.0]))
    h = rot.quat_log(delta)  # (6, n, 3)
    span = L + 1
    tau = np.arange(1, L + 1) / span
    H = _offset(*_ends(h, first, last, span), tau, fade)  # (L, n, 3)
    a, b = quats[lo][:, bones], quats[np.minimum(lo + 1, len(quats) - 1)][:, bones]
    source = rot.slerp(a, b, frac)  # frac (L, 1) over the bones
    q = rot.quat_multiply(rot.quat_exp(H), source)
    translation = np.asarray(translation)
    # The source's path turned to the target's heading (the root's turn about the vertical, UP) around
    # its frame before the gap, then brought onto the boundaries like the rotations.
    turn = rot.quat_multiply(quats[first - 1, 0], rot.quat_conjugate(quats[s - 1, 0]))
    twist = np.zeros(4)
    twist[0], twist[1 + UP] = turn[0], turn[1 + UP]
    norm = np.linalg.norm(twist)
    turn = rot.quat_to_matrix(twist / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0, 0.0]))
    pivot = translation[s - 1]

    def turned(frames):
        return pivot + (translation[frames] - pivot) @ turn.T

    d = translation[target_frames] - turned(source_frames)
    path = turned(lo) * (1.0 - frac) + turned(np.minimum(lo + 1, len(translation) - 1)) * frac
    t = path + _offset(*_ends(d, first, last, span), tau, fade)
    return q, t
