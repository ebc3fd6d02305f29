"""Keyframe schedules: which frames are kept, and where every other frame sits.

A schedule lists the key frames (0-based, increasing) and, for every frame,
the segment it falls in (``keys[s] <= frame <= keys[s + 1]``) and its
parameter ``t`` inside it.  Frames strictly between two keys are *dropped*
(rebuilt by an interpolator, the only frames metrics look at); frames before
the first or after the last key are *copied* from the input unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class KeySchedule:
    """Keys of a clip of ``n_frames`` frames, with per-frame segment and ``t``."""

    n_frames: int
    keys: np.ndarray  # (K,) int, increasing
    segment: np.ndarray  # (F,) int in [0, K-2] (0 when K < 2)
    t: np.ndarray  # (F,) float in [0, 1]
    dropped: np.ndarray  # (F,) bool: strictly between two keys
    copied: np.ndarray  # (F,) bool: outside [first key, last key]

    @property
    def n_keys(self) -> int:
        return int(len(self.keys))

    @property
    def is_key(self) -> np.ndarray:
        """(F,) bool."""
        mask = np.zeros(self.n_frames, dtype=bool)
        mask[self.keys] = True
        return mask

    @property
    def segment_lengths(self) -> np.ndarray:
        """(K-1,) frames from each key to the next."""
        return np.diff(self.keys)


def explicit(keys, n_frames: int) -> KeySchedule:
    """A schedule from any key list (sorted and deduplicated here)."""
    n_frames = int(n_frames)
    keys = np.unique(np.asarray(keys, dtype=np.int64))
    if n_frames < 1:
        raise ValueError("a schedule needs at least one frame")
    if len(keys) == 0:
        raise ValueError("a schedule needs at least one key")
    if keys[0] < 0 or keys[-1] >= n_frames:
        raise ValueError(f"keys must lie in [0, {n_frames - 1}]")
    frames = np.arange(n_frames)
    if len(keys) < 2:
        segment = np.zeros(n_frames, dtype=np.int64)
        t = np.zeros(n_frames)
    else:
        segment = np.clip(np.searchsorted(keys, frames, side="right") - 1, 0, len(keys) - 2)
        start = keys[segment]
        t = np.clip((frames - start) / (keys[segment + 1] - start), 0.0, 1.0)
    inside = (frames >= keys[0]) & (frames <= keys[-1])
    is_key = np.zeros(n_frames, dtype=bool)
    is_key[keys] = True
    return KeySchedule(n_frames, keys, segment, t, inside & ~is_key, ~inside)


def uniform(n_frames: int, n_skip: int, *, keep_last: bool = True) -> KeySchedule:
    """Keys every ``n_skip + 1`` frames from frame 0 (``n_skip`` frames dropped between keys).

    ``keep_last`` makes the last frame a key too (its shorter final segment
    gets its own ``t``); without it the frames after the last whole segment
    are copied from the input, as mocapPlayer does.
    """
    if n_skip < 0:
        raise ValueError("N (frames dropped between keys) must be >= 0")
    keys = np.arange(0, int(n_frames), int(n_skip) + 1)
    if keep_last and keys[-1] != n_frames - 1:
        keys = np.append(keys, n_frames - 1)
    return explicit(keys, n_frames)


def check_n_skip(n_skip, n_frames: int, *, what: str = "the clip") -> int:
    """``n_skip`` as an int if it is a usable N for a clip of ``n_frames`` frames, else ``ValueError``.

    The one rule of the command line and Blender: N >= 0, and at most
    ``n_frames - 2`` so that two keys hold at least one dropped frame between
    them (no silent clamping anywhere).  ``what`` names the frames in messages.
    """
    try:
        n = int(n_skip)
    except (TypeError, ValueError):
        raise ValueError(f"N (frames dropped between keys) must be a whole number, not {n_skip!r}") from None
    if n != n_skip and not isinstance(n_skip, str):
        raise ValueError(f"N (frames dropped between keys) must be a whole number, not {n_skip!r}")
    if n < 0:
        raise ValueError(f"N (frames dropped between keys) must be >= 0, not {n}")
    n_frames = int(n_frames)
    if n_frames < 2:
        raise ValueError(f"{what} has {n_frames} frame(s): at least 2 are needed")
    if n > n_frames - 2:
        raise ValueError(f"N = {n} is larger than {what}: {n_frames} frames allow N <= {n_frames - 2}")
    return n
