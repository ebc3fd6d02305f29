"""Fill Gaps: rebuild missing frames anywhere in a clip, per bone, from the capture around them.

A gap is a bone and a run of missing frames (:class:`Gap`, 0-based,
inclusive); a set of gaps is equally a mask ``(F, B)`` of missing frames
(:func:`gaps_to_mask`, :func:`mask_to_gaps`).  Every gap is refilled with a
method of the registry (:mod:`interp.methods`), whose curve is built on the
known frames around the gap (:func:`key_frames`), with ``PATTERN`` (the
best-matching stretch of the same clip, :mod:`interp.pattern`), or with
``AUTO``, which picks per gap.  The root's gaps cover its translation too.
Known frames keep their values bit for bit; Euler output continues from the
known frames on both sides (:func:`interp.euler.refill_runs`).

The gaps of one frame range are filled together for all their bones (one
curve over the bones' axis), so a whole-body gap costs one curve.  Given
the skeleton's chain, a quaternion method's curves run on the bones' world
rotations and on the joints' positions, and the pose nearest both is taken
(:func:`_curves`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from . import euler as euler_angles
from . import inverse_kinematics
from . import rotations as rot
from .channels import Channels, euler_to_quats
from .methods import EUCLID, METHODS, SPHERE, get_method

PATTERN, AUTO = "PATTERN", "AUTO"
#: Every method :func:`fill` accepts: the registry's, then pattern fill and the per-gap choice.
FILL_METHODS = (*METHODS, PATTERN, AUTO)

#: How each registry method takes its keys around a gap (:func:`key_frames`): ``"stride"`` keys one gap
#: length apart (the uniform schedule the method was designed for, the gap its middle segment);
#: ``"mixed"`` (the C2 spline, at its frame times) the two frames next to the gap on each side, which
#: carry the capture's velocity and acceleration into it, and two more a gap length and two out, which
#: carry the trend at the gap's own scale; ``"half"`` keys half a gap length and one out; ``"choose"``
#: (the C2 spline) whichever of :data:`CHOICE` refills known frames of the clip best (:func:`choose_layout`:
#: slow smooth moves such as a walk's favour ``"half"``, fast ones ``"mixed"``).
KEY_LAYOUT = {
    "LINEAR_EULER": "stride",
    "BEZIER_EULER": "stride",
    "SLERP": "stride",
    "BEZIER_SLERP": "stride",
    "SQUAD": "stride",
    "CATMULL_ROM_QUAT": "stride",
    "CUBIC_QUAT": "choose",
}
#: ``"choose"`` (:func:`choose_layout`): the layouts tried (the first by default), the probe gaps over the
#: clip that judge them (at most, at least), the longest gap judged (longer ones keep the first layout: the
#: probes misjudge them on the benchmark) and, without a chain (probes judged by rotation angles), how much
#: better another layout must do on the probes.
CHOICE = ("mixed", "half", "stride")
PROBES, MIN_PROBES = 40, 16
CHOICE_MAX = 30
CHOICE_MARGIN = 0.8
#: A quaternion method's fill on world rotations (:func:`_curves`) also draws its curves through the
#: joints' positions; the pose is fitted to the average of the two predictions' joints, this the weight of
#: the position curves' (their errors are largely independent: on the benchmark's 20-frame gaps 2-8 % less
#: error than the rotation curves alone).  The fit's angle changes are solved every ``IK_EVERY`` frames of
#: a gap (the changes are smooth along it).
JOINTS_WEIGHT = 0.5
IK_EVERY = 4
#: Gaps alike filled in one curve at most (:func:`_curves_of`).
BATCH = 256
#: Known frames on each side of a gap that a ``"dense"`` method takes as keys.
DENSE_CONTEXT = 6
#: ``AUTO``: the spline it uses, the shortest gap it tries pattern fill on, and the weight of an accepted
#: pattern fill averaged with the spline (the benchmark's best on the four clips).
AUTO_SPLINE = "CUBIC_QUAT"
AUTO_PATTERN_MIN = 40
AUTO_BLEND = 0.75


@dataclass(frozen=True, order=True)
class Gap:
    """Missing frames ``first..last`` (0-based, inclusive) of one bone (``"root"``: with its translation);
    ``score``: how sure a finder is (:mod:`interp.glitches`), 0 for gaps given by the user."""

    bone: str
    first: int
    last: int
    score: float = 0.0
    kind: str = ""

    @property
    def length(self) -> int:
        return self.last - self.first + 1


@dataclass(frozen=True)
class FilledGap:
    """What one fill did: the frames ``first..last`` of ``bones``, with ``method`` (a registry id,
    ``PATTERN``, or ``PATTERN+CUBIC_QUAT``: ``AUTO``'s average of the two); ``match``: pattern fill's
    source start frame and its match cost (RMS degrees), if it ran."""

    first: int
    last: int
    bones: tuple[str, ...]
    method: str
    match: tuple[int, float] | None = None


@dataclass
class GapFill:
    """The result of :func:`fill`: the clip with its gaps filled.

    ``channels``: Euler degrees (each bone's dofs, or all three slots with ``full_3dof``) and the root
    translation, known values the input's bits: what an AMC or an Euler F-curve takes.  ``rotations``:
    the local rotations ``(F, B, 4)`` as computed (no Euler round trip, not projected on a 2-dof bone's
    dofs): what a quaternion pose bone takes; built on first access.
    """

    channels: Channels
    mask: np.ndarray  # (F, B) bool: the frames filled
    filled: list[FilledGap] = field(default_factory=list)
    _source: Channels | None = field(default=None, repr=False)
    _parts: list = field(default_factory=list, repr=False)  # (first, last, bones, quats (L, n, 4))
    _rotations: np.ndarray | None = field(default=None, repr=False)

    @property
    def rotations(self) -> np.ndarray:
        if self._rotations is None:
            q = self._source.quaternions()
            for first, last, bones, part in self._parts:
                q[first : last + 1, bones] = part
            self._rotations = q
        return self._rotations


# --- gaps and masks ---------------------------------------------------------------------


def gaps_to_mask(gaps, names, n_frames: int) -> np.ndarray:
    """The missing frames ``(F, B)`` of ``gaps`` (a list of :class:`Gap`, bones by name)."""
    mask = np.zeros((int(n_frames), len(names)), dtype=bool)
    index = {n: b for b, n in enumerate(names)}
    for g in gaps:
        if g.bone not in index:
            raise ValueError(f"unknown bone {g.bone!r}")
        if not 0 <= g.first <= g.last < n_frames:
            raise ValueError(f"gap {g.first}-{g.last} of {g.bone} is outside the clip (0-{n_frames - 1})")
        mask[g.first : g.last + 1, index[g.bone]] = True
    return mask


def runs(column) -> tuple[np.ndarray, np.ndarray]:
    """First and last index ``(R,)`` of every run of True in a boolean vector."""
    x = np.concatenate(([False], np.asarray(column, dtype=bool), [False]))
    d = np.diff(x.astype(np.int8))
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1


def mask_to_gaps(mask, names) -> list[Gap]:
    """The runs of missing frames of ``mask`` ``(F, B)`` as gaps, by first frame then bone order."""
    mask = np.asarray(mask, dtype=bool)
    out = []
    for b, name in enumerate(names):
        firsts, lasts = runs(mask[:, b])
        out += [Gap(name, int(f), int(last)) for f, last in zip(firsts, lasts, strict=True)]
    order = {n: b for b, n in enumerate(names)}
    return sorted(out, key=lambda g: (g.first, order[g.bone], g.last))


def unkeyed_mask(names, keyed, first: int, last: int) -> np.ndarray:
    """The frames ``first..last`` ``(F, B)`` (``F = last - first + 1``) at which each bone has no key:
    ``keyed`` maps a bone name to its key frames (any numbers; a bone absent from it has none).  A
    Blender action's gaps: the frames where the user deleted a bone's keys inside the action's range."""
    mask = np.ones((last - first + 1, len(names)), dtype=bool)
    for b, name in enumerate(names):
        frames = np.round(np.asarray(keyed.get(name, ()), dtype=np.float64)).astype(np.int64) - first
        frames = frames[(frames >= 0) & (frames <= last - first)]
        mask[frames, b] = False
    return mask


def check_gaps(gaps, names, n_frames: int) -> None:
    """``ValueError`` naming the first gap that is on an unknown bone, outside the clip, or overlaps another
    on the same bone (gaps that merely touch are fine)."""
    gaps_to_mask(gaps, names, n_frames)
    by_bone: dict[str, list[Gap]] = {}
    for g in gaps:
        by_bone.setdefault(g.bone, []).append(g)
    for bone, gs in by_bone.items():
        gs = sorted(gs, key=lambda g: g.first)
        for a, b in zip(gs[:-1], gs[1:], strict=True):
            if b.first <= a.last:
                raise ValueError(
                    f"gaps {a.first + 1}-{a.last + 1} and {b.first + 1}-{b.last + 1} of {bone} overlap "
                    "(AMC frames); expected separate ranges"
                )


_SPEC = re.compile(r"^\s*([^:,\s]+)\s*:\s*(\d+)\s*-\s*(\d+)\s*$")


def parse_gaps(text: str, names, n_frames: int, *, first_frame: int = 1) -> list[Gap]:
    """``"BONE:FROM-TO[,…]"`` → gaps, ``FROM``/``TO`` frame numbers counted from ``first_frame`` (AMC: 1),
    both missing; ``BONE`` a bone name or ``all`` (every bone).  ``ValueError`` with the message to show
    on bad syntax, an unknown bone, a range outside the clip or overlapping gaps."""
    gaps = []
    last_frame = first_frame + int(n_frames) - 1
    for part in str(text).split(","):
        m = _SPEC.match(part)
        if not m:
            raise ValueError(
                f"bad gap {part.strip()!r}; expected BONE:FROM-TO (e.g. lfemur:120-160 or all:5-9)"
            )
        bone, a, b = m.group(1), int(m.group(2)), int(m.group(3))
        if bone != "all" and bone not in names:
            shown = ", ".join(list(names)[:6]) + ", …"
            raise ValueError(
                f"unknown bone {bone!r} in gap {part.strip()!r}; expected 'all' or a bone ({shown})"
            )
        if b < a:
            raise ValueError(f"empty gap {part.strip()!r}; expected FROM <= TO")
        if a < first_frame or b > last_frame:
            raise ValueError(
                f"gap {part.strip()!r} is outside the clip; expected frames {first_frame}-{last_frame}"
            )
        for name in names if bone == "all" else [bone]:
            gaps.append(Gap(name, a - first_frame, b - first_frame))
    check_gaps(gaps, names, n_frames)
    return gaps


# --- keys around a gap ------------------------------------------------------------------


def key_frames(
    known, first: int, last: int, layout: str = "stride", context: int | None = None
) -> np.ndarray:
    """The known frames a curve through the gap ``first..last`` takes as keys (increasing).

    ``known`` ``(F,)`` bool: the frames the bone (all the bones filled together) has.  ``"stride"``: the
    frames next to the gap and one gap length further out (keys of the uniform schedule with ``N`` the
    gap's length); ``"half"``: those and the frames half a gap length out; ``"mixed"``: the two frames
    next to the gap and those one and two gap lengths out on each side; ``"dense"``: up to ``context``
    (default :data:`DENSE_CONTEXT`) contiguous known frames on each side.
    """
    n = len(known)
    context = DENSE_CONTEXT if context is None else context
    before, after = first - 1, last + 1
    if layout == "stride":
        step = last - first + 2
        cand = [before - step, before, after, after + step]
    elif layout == "half":
        step = last - first + 2
        cand = [before - step, before - step // 2, before, after, after + step // 2, after + step]
    elif layout == "mixed":
        step = last - first + 2
        cand = [
            before - 2 * step,
            before - step,
            before - 1,
            before,
            after,
            after + 1,
            after + step,
            after + 2 * step,
        ]
    else:
        cand = list(range(before - context + 1, before + 1)) + list(range(after, after + context))
    out = []
    for side in (c for c in cand if c <= before), (c for c in cand if c >= after):
        side = sorted(side, key=lambda c: abs(c - (before if c <= before else after)))
        for c in side:  # nearest first: stop at the first frame that is missing or outside the clip
            if not 0 <= c < n or not known[c]:
                if layout == "dense":
                    break
                continue
            out.append(c)
    return np.array(sorted(out), dtype=np.int64)


def _spline(method_id: str, keys, values, frames, space):
    """``method_id``'s curve through ``keys`` at ``frames``: its rotation curve in ``space``, or its root
    translation curve (``space`` None)."""
    method = METHODS[method_id].resolved(len(keys))
    if len(keys) == 1:
        return np.broadcast_to(values[0], (len(frames),) + values.shape[1:]).copy()
    curve = method.curve if space is not None else method.root_curve
    held = np.clip(frames, keys[0], keys[-1])  # beyond the keys (a gap at a clip end): hold the last
    return curve(keys, values, SPHERE if space is SPHERE else EUCLID)(held)


def choose_layout(
    channels: Channels, known, length: int, bones, method_id: str = "CUBIC_QUAT", *, chain=None, dof_mask=None
) -> int:
    """The index in :data:`CHOICE` of the layout whose ``method_id`` curve best refills probe gaps of
    ``length`` frames of ``bones`` spread over the clip (up to :data:`PROBES`, on frames all the bones
    know; ``known`` ``(F,)`` the frames the bones have), for gaps up to :data:`CHOICE_MAX` frames.

    With a ``chain`` (:class:`interp.kinematics.Chain`) a probe is filled as :func:`fill` fills (its
    curves on world rotations) and scored by its joints' positions, what a fill is judged by: the layout
    with the smallest error wins.  Without one (an armature whose rest pose is unknown) the score is,
    per bone, the sum of its rotation angles off the capture against the first layout's, the median over
    the bones; another layout than the first only where it is clearly better (:data:`CHOICE_MARGIN`).
    Either way on :data:`MIN_PROBES` probes at least, else the first layout."""
    L, F = length, len(known)
    if L > CHOICE_MAX:
        return 0
    clear = np.concatenate(([0], np.cumsum(~known)))
    starts = np.arange(1, max(F - L, 1), max(L + 1, (F - L) // PROBES))
    probes = starts[clear[starts + L] - clear[starts] == 0]  # never a gap: it is not known
    if len(probes) < MIN_PROBES:
        return 0
    clip = _Clip(channels, np.zeros((F, channels.n_bones), dtype=bool), channels.dof_mask if dof_mask is None
                 else dof_mask, in_place=True, chain=chain)  # fmt: skip
    frames = probes[:, None] + np.arange(L)  # (P, L)
    truth = clip.key_quats(frames.ravel(), list(range(channels.n_bones))).reshape(len(probes), L, -1, 4)
    errors = np.zeros((len(CHOICE), len(bones)))
    fk = np.zeros(len(CHOICE))
    if chain is not None:
        want = chain.positions(chain.world(truth), channels.translation[frames])
    for i, layout in enumerate(CHOICE):
        together: dict[tuple, list] = {}  # the probes whose keys lie alike around them
        for j, s in enumerate(probes):
            held = known.copy()
            held[s : s + L] = False
            together.setdefault(tuple(key_frames(held, s, s + L - 1, layout) - s), []).append(j)
        offsets, js = max(together.items(), key=lambda item: len(item[1]))  # one curve: the most probes'
        if len(js) < MIN_PROBES or not offsets:
            errors[i] = fk[i] = np.inf
            continue
        q, _euler, t = _curves(clip, method_id, probes[js], L, bones, np.array(offsets), chain is not None)
        filled = truth[js].copy()
        filled[:, :, bones] = q
        if chain is not None:
            translation = channels.translation[frames[js]] if t is None else t
            got = chain.positions(chain.world(filled), translation)
            fk[i] = np.linalg.norm(got - want[js], axis=-1).mean()
        else:
            errors[i] = rot.quat_angle(q, truth[js][:, :, bones]).mean(axis=(0, 1))
    if chain is not None:
        return int(np.argmin(fk)) if np.isfinite(fk).any() else 0
    # the bones' median error ratio: the hands' and toes' large errors (their markers flip) do not outvote
    # the body's, and one layout for all the bones keeps their errors consistent along the chain
    if not np.isfinite(errors[0]).all():
        return 0
    ratio = np.median(errors / np.maximum(errors[0], 1e-12), axis=1)
    best = int(np.argmin(ratio))
    return best if ratio[best] < CHOICE_MARGIN else 0


# --- the fill ---------------------------------------------------------------------------


class _Clip:
    """The arrays a fill reads and writes: the source (its rotations computed once, when needed) and the
    result being built; the Euler angles of the filled rotations are decomposed at the end, all the gaps
    of a set of bones at once (:meth:`finish`)."""

    def __init__(self, channels: Channels, mask, dof_mask, in_place: bool = False, chain=None):
        self.source = channels
        self.chain = chain
        self.mask = np.asarray(mask, dtype=bool)
        self.dof_mask = dof_mask
        # in place, the source's missing frames are overwritten: a fill reads the source's known frames only
        self.euler = channels.euler if in_place else channels.euler.copy()
        self.translation = channels.translation if in_place else channels.translation.copy()
        self.root = channels.names.index("root") if "root" in channels.names else None
        self.parts: list = []  # (first, last, bones, quats): every filled rotation
        self.pending: list = []  # the same, for quaternion results: Euler angles still to decompose

    @cached_property
    def quats(self) -> np.ndarray:
        """The source's rotations ``(F, B, 4)``, sign-continuous along frames."""
        return self.source.quaternions()

    def key_quats(self, keys, bones) -> np.ndarray:
        """The source's rotations at ``keys`` of ``bones`` (the curves make them sign-continuous)."""
        if "quats" in self.__dict__:
            return self.quats[keys][:, bones]
        return euler_to_quats(self.source.euler[keys][:, bones], [self.source.orders[b] for b in bones])

    def composable(self, bones, lo: int, hi: int) -> bool:
        """Whether the world rotations of ``bones`` on frames ``lo..hi`` are known: a chain is given and
        every ancestor of theirs that is not among them has those frames."""
        if self.chain is None:
            return False
        inside, above = set(bones), set()
        for b in bones:
            p = self.chain.parents[b]
            while p >= 0:
                above.add(int(p))
                p = self.chain.parents[p]
        above -= inside
        return not above or not self.mask[lo : hi + 1, sorted(above)].any()

    def around(self, first: int, last: int, reach: int) -> tuple[int, np.ndarray]:
        """The first frame and the source's rotations ``(n, B, 4)`` of the frames within ``reach`` of the
        gap ``first..last``: the whole clip's (made once) where they cover it, else that stretch's (a
        long clip's rotations are never all made at once)."""
        lo, hi = max(first - reach, 0), min(last + reach + 1, self.source.n_frames)
        if lo == 0 and hi == self.source.n_frames:
            return 0, self.quats
        return lo, self.source.quaternions(slice(lo, hi))

    def put_quats(self, q, first: int, last: int, bones) -> None:
        self.parts.append((first, last, bones, q))
        self.pending.append((first, last, bones, q))

    def finish(self) -> None:
        """The Euler angles of every quaternion result, continuous with the known frames around it."""
        by_bones: dict[tuple, list] = {}
        for part in self.pending:
            by_bones.setdefault(tuple(part[2]), []).append(part)
        F = self.source.n_frames
        for bones, parts in by_bones.items():
            inner = [p for p in parts if p[0] > 0 and p[1] < F - 1]
            for first, last, _b, q in (p for p in parts if not (p[0] > 0 and p[1] < F - 1)):
                e = _euler_of(self, q, first, last, list(bones), self.dof_mask[list(bones)])
                self.euler[first : last + 1, list(bones)] = np.degrees(e)
            if not inner:
                continue
            # one decomposition for all the runs: run r between keys 2r (frame before) and 2r + 1 (after)
            idx = list(bones)
            quats = np.concatenate([q for *_x, q in inner])
            seg = np.repeat(2 * np.arange(len(inner)), [p[1] - p[0] + 1 for p in inner])
            ends = np.array([f for first, last, *_x in inner for f in (first - 1, last + 1)])
            keys = np.radians(self.source.euler[ends][:, idx])
            orders = [self.source.orders[b] for b in idx]
            e = np.degrees(euler_angles.refill_runs(quats, seg, keys, orders, self.dof_mask[idx]))
            frames = np.concatenate([np.arange(first, last + 1) for first, last, *_x in inner])
            self.euler[frames[:, None], np.asarray(idx)[None, :]] = e
        self.pending = []


def _euler_of(clip: _Clip, quats, first: int, last: int, bones, dof_mask) -> np.ndarray:
    """Euler radians ``(L, n, 3)`` of the filled rotations, continuous with the known frames around."""
    ch = clip.source
    orders = [ch.orders[b] for b in bones]
    F = ch.n_frames
    have = [f for f in (first - 1, last + 1) if 0 <= f < F]
    ends = np.radians(ch.euler[have][:, bones])
    if len(have) == 2:
        seg = np.zeros(len(quats), dtype=np.int64)
        return euler_angles.refill_runs(quats, seg, ends, orders, dof_mask)
    if not have:
        return euler_angles.continuous(quats, orders, dof_mask)
    if have[0] == first - 1:  # only a frame before: forwards from it
        return euler_angles.continuous(quats, orders, dof_mask, start=ends[0])
    return euler_angles.continuous(quats[::-1], orders, dof_mask, start=ends[0])[::-1]


def _curves(clip: _Clip, method_id: str, starts, length: int, bones, offsets, world: bool):
    """``method_id``'s curves on gaps of ``length`` frames of ``bones`` starting at ``starts`` ``(P,)``,
    each through keys at ``start + offsets`` (one layout for all of them: :func:`choose_layout`'s probes
    together), nothing written: the local rotations ``(P, L, n, 4)``, the Euler degrees ``(P, L, n, 3)``
    of an Euler method (else None) and the root translation ``(P, L, 3)`` (None without the root).

    ``world``: a quaternion method's curves run on the bones' world rotations (the clip's chain composes
    them: :meth:`_Clip.composable`), else on their local rotations.  A joint's position follows its
    bones' world rotations, so the curves of the bones of a limb or a body do not add their errors along
    it.  Each bone's local rotation is then taken under its parent as filled (:func:`_locals`), and the
    pose fitted on the bones' dofs (:func:`interp.inverse_kinematics.fit`) to its joints averaged with the
    method's curves through the joints' positions at the keys (:data:`JOINTS_WEIGHT`)."""
    ch = clip.source
    starts, offsets = np.asarray(starts), np.asarray(offsets)
    P, K, L = len(starts), len(offsets), length
    keys = (starts[:, None] + offsets).ravel()  # (P·K,) probe by probe
    frames = np.arange(L)

    def curve(values, space):  # values (P·K, ...) → (P, L, ...): every gap's curve in one
        v = values.reshape(P, K, -1).transpose(1, 0, 2).reshape((K, P) + values.shape[1:])
        out = _spline(method_id, offsets, v, frames, space)
        return np.moveaxis(out, 1, 0)

    translation = None
    if clip.root is not None and clip.root in bones:
        translation = curve(ch.translation[keys], None)
    if METHODS[method_id].rotation_space == "euler":
        e = curve(ch.euler[keys][:, bones], EUCLID)
        return euler_to_quats(e, [ch.orders[b] for b in bones]), e, translation
    if not world:
        return curve(clip.key_quats(keys, bones), SPHERE), None, translation
    inside = (starts[:, None] + frames).ravel()
    both = clip.key_quats(np.concatenate((keys, inside)), list(range(ch.n_bones)))
    turned = clip.chain.world(both)
    q = curve(turned[: P * K, bones], SPHERE)  # (P, L, n, 4)
    above = turned[P * K :].reshape(P, L, ch.n_bones, 4)  # the gap's frames: the bones above the gap's
    before = both[: P * K].reshape(P, K, -1, 4)[:, max(int(np.sum(offsets < 0)) - 1, 0)][:, bones]
    pose = both[P * K :].reshape(P, L, ch.n_bones, 4)
    pose[:, :, bones] = _locals(clip, q, above, bones, before)
    # the joints' positions predicted twice, by these rotations and by the method's curves through the
    # joints' own positions at the keys: the pose on the bones' dofs nearest the two averaged
    origin = ch.translation[inside].reshape(P, L, 3) if translation is None else translation
    at_keys = clip.chain.positions(turned[: P * K], ch.translation[keys])
    targets = (1.0 - JOINTS_WEIGHT) * clip.chain.positions(clip.chain.world(pose), origin)
    targets += JOINTS_WEIGHT * curve(at_keys, None)
    pose = inverse_kinematics.fit(
        clip.chain, pose, targets, origin, bones, ch.orders, clip.dof_mask, every=IK_EVERY
    )
    return pose[:, :, bones], None, translation


def _locals(clip: _Clip, world, above, bones, before) -> np.ndarray:
    """The local rotations ``(..., L, n, 4)`` of ``bones`` whose world rotations a fill made (``world``),
    each taken under its parent as filled, parents first, on its dofs (a 1- or 2-dof bone's nearest
    rotation: a child makes up for its parent's projection); ``above`` ``(..., L, B, 4)``: the world
    rotations of the bones above them (those filled are overwritten); sign-continuous along the gap, on
    the side of ``before`` ``(..., n, 4)`` (the frame before it: a quaternion F-curve's neighbour)."""
    chain, ch = clip.chain, clip.source
    out = np.empty_like(world)
    for i, b in enumerate(bones):  # parents before children
        p = chain.parents[b]
        parent = None if p < 0 else above[..., p, :]
        local = chain.local(world[..., i, :], parent, b)
        if not clip.dof_mask[b].all():
            order = ch.orders[b]
            local = rot.euler_to_quat(rot.quat_to_euler(local, order, dof_mask=clip.dof_mask[b]), order)
        out[..., i, :] = local
        above[..., b, :] = chain.compose(local, parent, b)
    out = rot.quat_continuous(out, axis=-3)
    out *= np.where(np.sum(out[..., :1, :, :] * before[..., None, :, :], axis=-1) < 0.0, -1.0, 1.0)[..., None]
    return out


def _pattern(clip: _Clip, around, lo: int, found, first: int, last: int, bones):
    """Pattern fill's rotations ``(L, n, 4)`` and root translation of the gap ``first..last``: the matched
    stretches of ``around`` (the source's rotations from frame ``lo``) brought onto the gap
    (:func:`interp.pattern.apply`), on the bones' world rotations under the root's (the pose as the body
    holds it, wherever it faces) where the clip's chain composes them on the gap's and the sources'
    frames (the local rotations then taken as :func:`_curves` takes them), else on their local
    rotations."""
    from . import pattern as patterns

    translation = clip.source.translation[lo:]
    sources = found.sources or (found.source,)
    lengths = found.lengths or (last - first + 1,) * len(sources)
    e = patterns.ENDS  # the frames apply reads around the gap and around each source stretch
    spans = [(first - e, last + e)] + [
        (lo + s - e, lo + s + n - 1 + e) for s, n in zip(sources, lengths, strict=True)
    ]
    if not all(clip.composable(bones, a, z) for a, z in spans):
        return patterns.apply(around, translation, found, first - lo, last - lo, bones)
    world = clip.chain.world(around)
    roots = np.flatnonzero(clip.chain.parents < 0)
    top = int(roots[0])
    # every other bone's world rotation as the body holds it (under the root's): a source stretch where
    # the body faces elsewhere brings its pose, not its heading
    body = rot.quat_multiply(rot.quat_conjugate(world[:, top : top + 1]), world)
    body[:, roots] = world[:, roots]
    q, t = patterns.apply(body, translation, found, first - lo, last - lo, bones)
    gap = slice(first - lo, last - lo + 1)
    above = world[gap].copy()
    root = q[:, bones.index(top)] if top in bones else above[:, top]
    inside = [i for i, b in enumerate(bones) if b not in roots]
    q[:, inside] = rot.quat_multiply(root[:, None], q[:, inside])
    return _locals(clip, q, above, bones, around[max(first - lo - 1, 0), bones]), t


def _put_curve(clip: _Clip, first: int, last: int, bones, curve):
    """Write a gap's curve (:func:`_curves`' arrays of one gap): its root translation, an Euler method's
    angles; returns the rotations ``(L, n, 4)`` of a quaternion method (not yet put:
    :meth:`_Clip.put_quats`) or None (an Euler method's, put)."""
    q, e, translation = curve
    if translation is not None:
        clip.translation[first : last + 1] = translation
    if e is None:
        return q
    clip.euler[first : last + 1, bones] = e
    clip.parts.append((first, last, bones, q))
    return None


def _curves_of(clip: _Clip, plans) -> dict[int, tuple]:
    """The curves of the planned gaps ``(first, last, bones, method_id, keys)``, by plan index; gaps alike
    (method, length, bones, keys around them, world or local) in one :func:`_curves` call."""
    alike: dict[tuple, list[int]] = {}
    for i, (first, last, bones, method_id, keys) in enumerate(plans):
        world = clip.composable(bones, int(keys[0]), int(keys[-1]))
        key = (method_id, last - first + 1, tuple(bones), tuple(keys - first), world)
        alike.setdefault(key, []).append(i)
    out = {}
    for (method_id, length, bones, offsets, world), same in alike.items():
        for at in range(0, len(same), BATCH):  # a batch's arrays only (a long clip's many glitches)
            idx = same[at : at + BATCH]
            starts = np.array([plans[i][0] for i in idx])
            arrays = _curves(clip, method_id, starts, length, list(bones), np.array(offsets), world)
            for j, i in enumerate(idx):
                out[i] = tuple(None if a is None else a[j] for a in arrays)
    return out


def _groups(mask) -> dict[tuple[int, int], list[int]]:
    """``(first, last) → bones`` of the runs of ``mask`` ``(F, B)``: the bones missing the same frames."""
    out: dict[tuple[int, int], list[int]] = {}
    for b in range(mask.shape[1]):
        for f, last in zip(*runs(mask[:, b]), strict=True):
            out.setdefault((int(f), int(last)), []).append(b)
    return dict(sorted(out.items()))


def fill(
    channels: Channels,
    gaps,
    method: str = AUTO,
    *,
    full_3dof: bool = False,
    pattern_options: dict | None = None,
    in_place: bool = False,
    progress=None,
    chain=None,
) -> GapFill:
    """The clip with its gaps refilled by ``method`` (a registry id, ``PATTERN`` or ``AUTO``; any case).

    ``gaps``: a list of :class:`Gap` or a mask ``(F, B)`` bool (True: missing).  Each run of missing
    frames is filled from the known frames around it; bones missing the same run are filled together,
    each bone's curve on the frames all of them know.  ``full_3dof``: a 2-dof bone's quaternion result
    may use all three Euler slots (else it is projected on the bone's dofs, as the AMC layout needs).
    ``pattern_options``: keyword arguments of :func:`interp.pattern.match`.  ``in_place``: the result's
    arrays are ``channels``' own, its missing frames overwritten (a caller that gives the source up: a
    long clip is not copied).  ``progress(done, total)``: called after each run of frames is filled.
    ``chain`` (:func:`interp.kinematics.chain`, or an armature's): the quaternion methods' curves run
    on world rotations and the C2 spline's keys are chosen by the joints' positions (:func:`_curves`,
    :func:`choose_layout`); without it, on the local rotations.
    """
    from . import pattern as patterns

    method_id = method.upper()
    if method_id not in FILL_METHODS:
        get_method(method)  # raises KeyError naming the registry's methods
    names, F = channels.names, channels.n_frames
    if isinstance(gaps, np.ndarray):
        mask = np.asarray(gaps, dtype=bool)
        if mask.shape != (F, len(names)):
            raise ValueError(f"gap mask of shape {mask.shape}; expected {(F, len(names))}")
    else:
        mask = gaps_to_mask(gaps, names, F)
    dof_mask = channels.dof_mask.copy()
    if full_3dof:
        dof_mask[dof_mask.sum(axis=1) > 1] = True
    clip = _Clip(channels, mask, dof_mask, in_place, chain)
    known_all = ~mask
    report = []
    layouts: dict[tuple, str] = {}
    groups = _groups(mask)

    def spline_keys(first: int, last: int, bones, known, spline: str):
        layout = KEY_LAYOUT[spline]
        if layout == "choose":  # the probes depend on the gap's length and bones only
            at = (last - first + 1, tuple(bones), spline)
            if at not in layouts:
                choice = choose_layout(channels, known, at[0], bones, spline, chain=chain, dof_mask=dof_mask)
                layouts[at] = CHOICE[choice]
            layout = layouts[at]
        keys = key_frames(known, first, last, layout)
        if len(keys) == 0:
            raise ValueError(f"frames {first}-{last}: nothing known to fill from")
        return keys

    spline = AUTO_SPLINE if method_id in (PATTERN, AUTO) else method_id
    plans = []  # every gap's spline first (gaps alike in one curve; pattern fill's fallback), then each gap
    for (first, last), bones in groups.items():
        known = known_all[:, bones].all(axis=1)
        plans.append((first, last, bones, spline, spline_keys(first, last, bones, known, spline)))
    curves = _curves_of(clip, plans)
    for done, (first, last, bones, chosen, _keys) in enumerate(plans, 1):
        length = last - first + 1
        found = None
        if method_id == PATTERN or (method_id == AUTO and length >= AUTO_PATTERN_MIN):
            # the search's stretch of the clip: sources start within ``search`` of the gap, with their
            # window on each side, up to the longest source length
            options = pattern_options or {}
            reach = (
                options.get("search", patterns.SEARCH) + options.get("window", patterns.WINDOW) + 2 * length
            )
            lo, around = clip.around(first, last, reach)
            found = patterns.match(
                around, known_all[lo : lo + len(around)], first - lo, last - lo, bones, **options
            )
        use_pattern = found is not None and (method_id == PATTERN or found.accept)
        q = None
        if method_id != PATTERN or not use_pattern:
            q = _put_curve(clip, first, last, bones, curves[done - 1])
        del curves[done - 1]
        if use_pattern:
            p, t = _pattern(clip, around, lo, found, first, last, bones)
            chosen = PATTERN
            if method_id == AUTO:  # the two predictions averaged: their errors are largely independent
                w = AUTO_BLEND
                p = rot.slerp(q, p, w)
                t = (1.0 - w) * clip.translation[first : last + 1] + w * t
                chosen = f"{PATTERN}+{AUTO_SPLINE}"
            q = p
            if clip.root is not None and clip.root in bones:
                clip.translation[first : last + 1] = t
        if q is not None:
            clip.put_quats(q, first, last, bones)
        match = None if found is None else (found.source + lo, found.cost)
        report.append(FilledGap(first, last, tuple(names[b] for b in bones), chosen, match))
        if progress is not None:
            progress(done, len(groups))
    clip.finish()
    out = replace(channels, euler=clip.euler, translation=clip.translation)
    return GapFill(out, mask, report, channels, clip.parts)
