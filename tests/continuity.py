"""The continuity criterion of written Euler angles, checked on the raw values (test helper).

Independent of ``interp.euler``: it does not ask the code under test which
representation it would choose, it only lists every equivalent triple of a
written frame and measures.  A step ``f-1 → f`` (Euclidean length of the raw
difference over the written angles, degrees) *violates* when another triple
of the rotation of frame ``f`` (both Euler branches when all three angles are
written, any whole turns per angle) is more than :data:`SLACK` degrees nearer
frame ``f-1``.  Frames whose text is fixed (keys, copied frames) are not
chosen, so the steps into them are not checked.  In a segment whose keys force
a turn on a channel (the capture's own angle moves more than 180° between the
two keys, where no shortest arc winds) that channel may take one whole turn
more than its nearest continuation, once.
"""

from __future__ import annotations

import numpy as np

from mocap_interp.interp import rotations as R

#: Degrees by which another triple must be nearer for a step to count as a violation.
SLACK = 1.0


def _other_branch_deg(e, order):
    """``(α + 180, 180 − β, γ + 180)`` in the application order of ``order`` (degrees, ``(..., 3)``)."""
    i, j, k = R.axes(order)
    out = np.array(e, dtype=np.float64)
    out[..., i] += 180.0
    out[..., j] = 180.0 - out[..., j]
    out[..., k] += 180.0
    return out


def _nearest_turns(x, prev):
    """``x`` by whole turns per angle nearest ``prev`` (degrees)."""
    return x - 360.0 * np.round((x - prev) / 360.0)


def forced(capture, keys) -> np.ndarray:
    """``(S, B, 3)``: the channels whose capture angle (degrees ``(F, B, 3)``) moves more than 180°
    from key ``s`` to key ``s + 1``."""
    c = np.asarray(capture, dtype=np.float64)[np.asarray(keys)]
    return np.abs(np.diff(c, axis=0)) > 180.0


def violations(euler, orders, written, three, kept, segment, forced_turns) -> list[str]:
    """The steps of ``euler`` (degrees ``(F, B, 3)``) that break the criterion (module notes).

    ``written`` ``(B, 3)``: the angles a bone writes; ``three`` ``(B,)``: all three written (both
    branches count); ``kept`` ``(F,)``: frames whose text is fixed; ``segment`` ``(F,)``: each
    frame's segment (key before); ``forced_turns``: :func:`forced`.
    """
    e = np.asarray(euler, dtype=np.float64)
    w = np.asarray(written, dtype=bool)[None]
    prev, cur = e[:-1], e[1:]
    raw = np.sqrt(np.sum(np.where(w, cur - prev, 0.0) ** 2, axis=-1))  # (F-1, B)
    best = _nearest_turns(cur, prev)
    best_len = np.sqrt(np.sum(np.where(w, best - prev, 0.0) ** 2, axis=-1))
    for b in np.flatnonzero(three):
        o = _nearest_turns(_other_branch_deg(cur[:, b], orders[b]), prev[:, b])
        o_len = np.sqrt(np.sum((o - prev[:, b]) ** 2, axis=-1))
        won = o_len < best_len[:, b]
        best[won, b] = o[won]
        best_len[won, b] = o_len[won]
    bad_steps = (raw > best_len + SLACK) & ~np.asarray(kept, dtype=bool)[1:, None]
    seg = np.asarray(segment)[1:]
    out, turns = [], {}
    for f, b in zip(*np.nonzero(bad_steps), strict=True):
        s = seg[f]
        extra = (cur[f, b] - best[f, b]) / 360.0
        k = np.round(extra)
        allowed = (
            s < len(forced_turns)
            and np.allclose(extra, k, atol=1e-6)
            and (np.abs(k) <= 1).all()
            and not (k[~forced_turns[s, b]] != 0).any()
        )
        for c in np.flatnonzero(k) if allowed else ():
            turns[(s, b, c)] = turns.get((s, b, c), 0) + 1
            allowed = allowed and turns[(s, b, c)] == 1
        if not allowed:
            out.append(
                f"bone {b} frame {f}->{f + 1}: {np.round(prev[f, b], 2).tolist()} -> "
                f"{np.round(cur[f, b], 2).tolist()} (nearer: {np.round(best[f, b], 2).tolist()})"
            )
    return out
