"""interp.gaps, interp.pattern, interp.glitches: gaps refilled per bone, pattern fill, the glitch finder."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import MOCAP, need_shared

from mocap_interp.interp import gaps as G
from mocap_interp.interp import glitches, kinematics, pattern
from mocap_interp.interp import rotations as rot
from mocap_interp.interp.channels import Channels
from mocap_interp.interp.kinematics import cm_per_unit, forward_kinematics
from mocap_interp.io_asf_amc.amc import read_amc
from mocap_interp.io_asf_amc.asf import read_asf

REGISTRY = [m for m in G.FILL_METHODS if m not in (G.PATTERN, G.AUTO)]


def synthetic(n_frames=200, period=None, seed=0) -> Channels:
    """Three bones (root, a 3-dof and a 1-dof child) moving smoothly; ``period``: a repeating motion."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames, dtype=np.float64)
    euler = np.zeros((n_frames, 3, 3))
    w = 2 * np.pi / (period or 97.0)
    for b in range(3):
        for j in range(3):
            phase, amp = rng.uniform(0, 2 * np.pi), rng.uniform(10, 30)
            euler[:, b, j] = amp * np.sin(w * t * (1 if period else rng.uniform(0.5, 1.5)) + phase)
    euler[:, 2, 1:] = 0.0  # a 1-dof bone (rx)
    mask = np.array([[True] * 3, [True] * 3, [True, False, False]])
    translation = np.stack((0.5 * t, 2 * np.sin(w * t), np.cos(w * t)), -1)
    return Channels(["root", "a", "b"], euler, mask, ["XYZ", "ZYX", "XYZ"], translation)


def test_gaps_and_masks_round_trip():
    names = ["root", "a", "b"]
    gaps = [G.Gap("a", 5, 9), G.Gap("root", 20, 20), G.Gap("b", 5, 30)]
    mask = G.gaps_to_mask(gaps, names, 50)
    assert mask.sum() == 5 + 1 + 26
    back = G.mask_to_gaps(mask, names)
    assert sorted(back) == sorted(gaps)


@pytest.mark.parametrize(
    "text, message",
    [
        ("foo:1-5", "unknown bone 'foo'"),
        ("a:0-5", "outside the clip; expected frames 1-50"),
        ("a:45-51", "outside the clip"),
        ("a:9-5", "expected FROM <= TO"),
        ("a:1-5,a:5-9", "overlap"),
        ("all:1-5,b:3-4", "overlap"),
        ("a1-5", "expected BONE:FROM-TO"),
        ("a:1-5,", "expected BONE:FROM-TO"),
    ],
)
def test_parse_gaps_refuses_bad_input(text, message):
    with pytest.raises(ValueError, match=message):
        G.parse_gaps(text, ["root", "a", "b"], 50)


def test_parse_gaps_reads_amc_frames():
    gaps = G.parse_gaps("all:1-5, b:10-12", ["root", "a", "b"], 50)
    assert [(g.bone, g.first, g.last) for g in gaps] == [
        ("root", 0, 4), ("a", 0, 4), ("b", 0, 4), ("b", 9, 11),
    ]  # fmt: skip
    assert G.parse_gaps("a:1-5,a:6-9", ["root", "a"], 50)  # touching gaps are two gaps


@pytest.mark.parametrize("method", G.FILL_METHODS)
def test_known_frames_are_untouched_bit_for_bit(method):
    ch = synthetic()
    gaps = [G.Gap("a", 40, 59), G.Gap("b", 50, 52), G.Gap("root", 100, 139), G.Gap("a", 100, 139)]
    out = G.fill(ch, gaps, method)
    known = ~out.mask
    assert np.array_equal(out.channels.euler[known], ch.euler[known])
    root_known = known[:, 0]
    assert np.array_equal(out.channels.translation[root_known], ch.translation[root_known])
    assert np.array_equal(out.mask, G.gaps_to_mask(gaps, ch.names, ch.n_frames))
    assert not np.array_equal(out.channels.euler[~known], ch.euler[~known])
    # the absent dofs stay 0; the result's rotations are its Euler angles
    assert np.all(out.channels.euler[:, 2, 1:] == 0.0)
    q = Channels(ch.names, out.channels.euler, ch.dof_mask, ch.orders, ch.translation).quaternions()
    assert np.degrees(rot.quat_angle(q, out.rotations)).max() < 1e-6


@pytest.mark.parametrize("method", REGISTRY)
def test_a_gap_on_a_smooth_signal_is_refilled_within_tolerance(method):
    ch = synthetic()
    gaps = [G.Gap(n, 60, 67) for n in ch.names]
    out = G.fill(ch, gaps, method)
    truth = ch.quaternions()
    err = np.degrees(rot.quat_angle(truth[60:68], out.rotations[60:68])).max()
    linear = G.METHODS[method].curve.__name__ == "LinearCurve"
    assert err < (2.0 if linear else 0.5), err
    terr = np.abs(out.channels.translation[60:68] - ch.translation[60:68]).max()
    assert terr < (0.2 if linear else 0.02)


def test_the_c2_spline_beats_linear_on_a_long_gap():
    ch = synthetic()
    truth = ch.quaternions()
    gaps = [G.Gap(n, 60, 89) for n in ch.names]
    err = {m: np.degrees(rot.quat_angle(truth[60:90], G.fill(ch, gaps, m).rotations[60:90])).mean()
           for m in ("SLERP", "CUBIC_QUAT")}  # fmt: skip
    assert err["CUBIC_QUAT"] < 0.5 * err["SLERP"]


def test_gaps_at_the_clip_ends_hold_the_nearest_known_pose():
    ch = synthetic()
    out = G.fill(ch, [G.Gap("a", 0, 9), G.Gap("a", 190, 199)], "cubic_quat")
    q = out.rotations[:, 1]
    assert np.degrees(rot.quat_angle(q[:10], q[10][None])).max() < 1e-6
    assert np.degrees(rot.quat_angle(q[190:], q[189][None])).max() < 1e-6


def test_euler_output_continues_across_a_wrap():
    ch = synthetic()
    ch.euler[:, 1, 2] = np.linspace(150.0, 250.0, ch.n_frames)  # past 180°, unwrapped in the file
    out = G.fill(ch, [G.Gap("a", 80, 119)], "bezier_slerp")
    e = out.channels.euler[:, 1, 2]
    assert np.abs(np.diff(e[78:122])).max() < 5.0


def test_a_mask_is_a_set_of_gaps():
    ch = synthetic()
    gaps = [G.Gap("a", 30, 49), G.Gap("root", 30, 49), G.Gap("b", 35, 40)]
    mask = G.gaps_to_mask(gaps, ch.names, ch.n_frames)
    a, b = G.fill(ch, gaps, "squad"), G.fill(ch, mask, "squad")
    assert np.array_equal(a.channels.euler, b.channels.euler)
    with pytest.raises(ValueError, match="shape"):
        G.fill(ch, mask[:-1], "squad")


def test_unknown_method_names_the_choices():
    with pytest.raises(KeyError, match="unknown method"):
        G.fill(synthetic(), [G.Gap("a", 3, 5)], "nope")


# --- pattern fill -------------------------------------------------------------------------


def test_pattern_fill_copies_a_repeating_motion_onto_the_gap():
    ch = synthetic(n_frames=600, period=50)
    ch.translation[:, 0] = 0.0  # in place: a treadmill
    truth = ch.quaternions()
    gaps = [G.Gap(n, 150, 229) for n in ch.names]
    found = pattern.match(truth, ~G.gaps_to_mask(gaps, ch.names, 600), 150, 229, [0, 1, 2])
    assert found is not None and found.accept and found.cost < 0.1
    assert (found.source - 150) % 50 == 0
    out = {m: G.fill(ch, gaps, m) for m in ("PATTERN", "CUBIC_QUAT", "AUTO")}
    err = {m: np.degrees(rot.quat_angle(truth[150:230], o.rotations[150:230])).max() for m, o in out.items()}
    assert err["PATTERN"] < 0.01 < err["CUBIC_QUAT"]
    assert out["AUTO"].filled[0].method == "PATTERN+CUBIC_QUAT"  # the two averaged
    assert err["AUTO"] < err["CUBIC_QUAT"]
    assert np.abs(out["PATTERN"].channels.translation - ch.translation).max() < 1e-6


def test_pattern_search_stays_near_the_gap():
    """``search`` bounds how far from the gap a source may start (the search's cost on a long clip)."""
    ch = synthetic(n_frames=1200, period=50)
    truth = ch.quaternions()
    known = ~G.gaps_to_mask([G.Gap(n, 900, 949) for n in ch.names], ch.names, 1200)
    anywhere = pattern.match(truth, known, 900, 949, [0, 1, 2])
    near = pattern.match(truth, known, 900, 949, [0, 1, 2], search=120)
    assert anywhere.accept and near.accept
    assert all(abs(s - 900) <= 120 for s in near.sources)
    assert any(abs(s - 900) > 120 for s in pattern.match(truth, known, 900, 949, [0, 1, 2], top=20).sources)


def test_pattern_fill_joins_the_boundaries_in_value_and_velocity():
    ch = synthetic(n_frames=600, period=50)
    ch.euler[:, 1, 0] += np.linspace(0, 30, 600)  # a drift the copy must be brought onto
    gaps = [G.Gap(n, 150, 229) for n in ch.names]
    out = G.fill(ch, gaps, "pattern")
    q = out.rotations[:, 1]

    def acc(q):  # angular acceleration, degrees per frame²
        return np.degrees(
            np.linalg.norm(np.diff(glitches.angular_velocity(q[:, None])[:, 0], axis=0), axis=-1)
        )

    natural = acc(ch.quaternions()[:, 1]).max()
    acc = acc(q)
    assert acc[145:155].max() < 2 * natural
    assert acc[225:235].max() < 2 * natural


def test_auto_falls_back_to_the_spline_without_a_match():
    ch = synthetic(n_frames=300)  # no repetition
    rng = np.random.default_rng(3)
    ch.euler += np.cumsum(rng.normal(0, 0.8, ch.euler.shape), axis=0)  # a random walk
    ch.euler[:, 2, 1:] = 0.0
    gaps = [G.Gap(n, 120, 169) for n in ch.names]
    out = G.fill(ch, gaps, "auto")
    assert out.filled[0].method == G.AUTO_SPLINE and out.filled[0].match is not None
    spline = G.fill(ch, gaps, G.AUTO_SPLINE)
    assert np.array_equal(out.channels.euler, spline.channels.euler)


def test_pattern_without_room_falls_back():
    ch = synthetic(n_frames=60)
    out = G.fill(ch, [G.Gap(n, 5, 50) for n in ch.names], "pattern")
    assert out.filled[0].method == G.AUTO_SPLINE


# --- on a real clip -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def walk():
    asf, amc = need_shared(MOCAP / "07-walk.asf"), need_shared(MOCAP / "07_05-walk.amc")
    skeleton = read_asf(asf)
    return skeleton, Channels.from_motion(skeleton, read_amc(amc, skeleton))


def _mpjpe(skeleton, ch, out, frames):
    truth = forward_kinematics(skeleton, ch)[frames]
    pos = forward_kinematics(skeleton, ch, rotations_q=out.rotations[frames],
                             translation=out.channels.translation[frames])  # fmt: skip
    return np.linalg.norm(pos - truth, axis=-1).mean() * cm_per_unit(skeleton)


def test_the_c2_spline_takes_the_layout_that_refills_the_clip_best(walk, monkeypatch):
    skeleton, ch = walk
    chain = kinematics.chain(skeleton, ch.names)
    bones = list(range(len(ch.names)))
    known = np.ones(ch.n_frames, dtype=bool)
    assert G.choose_layout(ch, known, 80, bones, chain=chain) == 0  # long gaps keep the first layout
    # gaps the probes never saw, scored by FK written here: the chosen layout is the best one of them
    starts = range(43, 470, 37)

    def mpjpe(layout, length):
        monkeypatch.setitem(G.KEY_LAYOUT, "CUBIC_QUAT", layout)
        return np.mean([
            _mpjpe(skeleton, ch, G.fill(ch, [G.Gap(n, f, f + length - 1) for n in ch.names], "cubic_quat",
                                        chain=chain), slice(f, f + length))
            for f in starts
        ])  # fmt: skip

    for length in (10, 20):
        chosen = G.CHOICE[G.choose_layout(ch, known, length, bones, chain=chain)]
        errors = {layout: mpjpe(layout, length) for layout in G.CHOICE}
        assert errors[chosen] <= 1.05 * min(errors.values()), (length, chosen, errors)
        assert errors[chosen] < 0.9 * max(errors.values()), (length, chosen, errors)
    # without a chain (an armature whose rest pose is unknown) the probes judge rotation angles
    assert G.CHOICE[G.choose_layout(ch, known, 10, bones)] in G.CHOICE


def test_world_rotation_curves_beat_local_ones_on_the_walk(walk):
    """The C2 spline on world rotations (a chain given) against the same on local rotations: lower MPJPE on
    whole-body and one-limb gaps of 20 frames, and a 1-dof bone (the knee) stays on its dof."""
    skeleton, ch = walk
    chain = kinematics.chain(skeleton, ch.names)
    limb = [ch.names.index(n) for n in ("lfemur", "ltibia", "lfoot", "ltoes")]
    for bones in (list(range(len(ch.names))), limb):
        e = {}
        for name, c in (("local", None), ("world", chain)):
            e[name] = np.mean([
                _mpjpe(skeleton, ch, G.fill(ch, [G.Gap(ch.names[b], f, f + 19) for b in bones], "cubic_quat",
                                            chain=c), slice(f, f + 20))
                for f in range(30, 480, 41)
            ])  # fmt: skip
        assert e["world"] < 0.9 * e["local"], (bones, e)
    out = G.fill(ch, [G.Gap(ch.names[b], 200, 219) for b in limb], "cubic_quat", chain=chain)
    knee = ch.names.index("ltibia")
    assert ch.dof_mask[knee].sum() == 1
    axis = ch.dof_mask[knee]
    e = rot.quat_to_euler(out.rotations[200:220, knee], ch.orders[knee])
    assert np.abs(e[:, ~axis]).max() < 1e-9  # on the knee's one dof
    assert np.array_equal(out.channels.euler[:200], ch.euler[:200])
    assert np.array_equal(out.channels.euler[220:], ch.euler[220:])


def test_whole_body_and_limb_gaps_on_the_walk(walk):
    skeleton, ch = walk
    limb = ["lfemur", "ltibia", "lfoot", "ltoes"]
    cases = {"body": ([G.Gap(n, 200, 219) for n in ch.names], 2.0),
             "limb": ([G.Gap(n, 300, 339) for n in limb], 1.5)}  # fmt: skip
    for gaps, bound in cases.values():
        frames = np.arange(gaps[0].first, gaps[0].last + 1)
        for method in ("CUBIC_QUAT", "AUTO"):
            out = G.fill(ch, gaps, method)
            assert _mpjpe(skeleton, ch, out, frames) < bound
    long = [G.Gap(n, 250, 329) for n in ch.names]
    frames = np.arange(250, 330)
    e = {m: _mpjpe(skeleton, ch, G.fill(ch, long, m), frames) for m in ("PATTERN", "CUBIC_QUAT", "SLERP")}
    assert e["PATTERN"] < e["CUBIC_QUAT"] < e["SLERP"]


def test_pattern_fill_beats_the_spline_on_the_walk_at_80_frames(walk, monkeypatch):
    skeleton, ch = walk
    limbs = (
        list(ch.names),
        ["lfemur", "ltibia", "lfoot", "ltoes"],
        ["rhumerus", "rradius", "rwrist", "rhand"],
    )
    firsts = np.random.default_rng(24).integers(30, ch.n_frames - 80 - 30, 9)
    cases = [
        ([G.Gap(n, int(f), int(f) + 79) for n in limbs[i % 3]], slice(f, f + 80))
        for i, f in enumerate(firsts)
    ]

    def error(method):
        return np.mean([_mpjpe(skeleton, ch, G.fill(ch, gaps, method), frames) for gaps, frames in cases])

    e = {m: error(m) for m in ("PATTERN", "CUBIC_QUAT")}
    assert e["PATTERN"] < 0.75 * e["CUBIC_QUAT"], e
    monkeypatch.setattr(pattern, "FADE", 2)  # the cubic Hermite offset: the boundary velocities carried on
    assert e["PATTERN"] < 0.85 * error("PATTERN"), e


def test_the_offset_meets_the_ends_in_value_and_slope():
    rng = np.random.default_rng(1)
    h0, h1, m0, m1 = rng.normal(size=(4, 3))
    tau = np.array([0.0, 1e-6, 1.0 - 1e-6, 1.0])
    for fade in (2, pattern.FADE):
        v = pattern._offset(h0, h1, m0, m1, tau, fade)
        assert np.allclose(v[0], h0) and np.allclose(v[3], h1)
        assert np.allclose((v[1] - v[0]) / 1e-6, m0, atol=1e-4)
        assert np.allclose((v[3] - v[2]) / 1e-6, m1, atol=1e-4)
    cubic = pattern._offset(h0, h1, m0, m1, np.array([0.5]), 2)
    assert np.allclose(cubic, (h0 + h1) / 2 + (m0 - m1) / 8)  # the cubic Hermite's middle
    faded = pattern._offset(h0, h1, m0, m1, np.array([0.5]), pattern.FADE)
    assert np.abs(faded - (h0 + h1) / 2).max() < 0.1 * np.abs((m0 - m1) / 8).max()


# --- glitch finder ------------------------------------------------------------------------


def _found(gaps, bone, first, last):
    return any(g.bone == bone and g.first <= last and g.last >= first for g in gaps)


def test_a_fill_in_place_is_the_fill_of_a_copy(walk):
    """``in_place``: the source's arrays take the result (no copy of a long clip), the same values."""
    _skeleton, ch = walk
    gaps = [G.Gap(n, 200, 299) for n in ch.names] + [G.Gap("lfemur", 40, 60), G.Gap("ltibia", 40, 60)]
    copied = G.fill(ch, gaps, "auto")
    source = ch.copy()
    inplace = G.fill(source, gaps, "auto", in_place=True)
    assert inplace.channels.euler is source.euler and inplace.channels.translation is source.translation
    assert np.array_equal(inplace.channels.euler, copied.channels.euler)
    assert np.array_equal(inplace.channels.translation, copied.channels.translation)
    assert [f.method for f in inplace.filled] == [f.method for f in copied.filled]


def test_a_long_clip_is_searched_window_by_window(walk):
    """A clip longer than the window: the windows' gaps joined (one per glitch, in clip frames), the same
    as the whole clip's on the walk, and a pop across two windows' overlap found once."""
    skeleton, ch = walk
    whole = glitches.find(ch, skeleton=skeleton)
    windowed = glitches.find(ch, skeleton=skeleton, window=300)
    assert windowed == whole
    b, first = ch.index("lfemur"), 240  # frames 240-242: in the overlap of the windows 0-299 and 225-524
    bad = ch.copy()
    q = rot.quat_multiply(
        rot.quat_exp(np.radians(20.0) * np.array([1.0, 0.0, 0.0])), bad.quaternions()[240:243, b]
    )
    bad.euler[240:243, b] = np.degrees(rot.quat_to_euler(q, ch.orders[b]))
    hits = [g for g in glitches.find(bad, skeleton=skeleton, window=300) if g.bone == "lfemur"]
    assert [(g.first, g.last, g.kind) for g in hits] == [(first, first + 2, "pop")]


def test_the_glitch_finder_finds_injected_glitches(walk):
    skeleton, ch = walk
    near = glitches.neighbours(skeleton, ch.names)
    clean = glitches.find(ch, skeleton=skeleton, near=near)
    core = {"root", "lowerback", "upperback", "thorax", "lfemur", "rfemur", "ltibia", "rtibia", "lhumerus"}
    assert not [g for g in clean if g.bone in core], clean  # the walk's noisy ends (toes, hands) aside
    b = ch.index("lfemur")
    rng = np.random.default_rng(7)
    cases = []
    for first, n, deg in ((100, 1, 20.0), (200, 3, 45.0), (300, 5, 90.0)):  # pops
        bad = ch.copy()
        axis = rng.normal(size=3)
        pop = rot.quat_exp(np.radians(deg) / 2 * axis / np.linalg.norm(axis))
        q = rot.quat_multiply(pop, bad.quaternions()[first : first + n, b])
        bad.euler[first : first + n, b] = np.degrees(rot.quat_to_euler(q, ch.orders[b]))
        cases.append((bad, first, first + n - 1, "pop"))
    flipped = ch.copy()
    from mocap_interp.interp.euler import other_branch

    flipped.euler[400:410, b] = np.degrees(other_branch(np.radians(ch.euler[400:410, b]), ch.orders[b]))
    cases.append((flipped, 400, 409, "flip"))
    frozen = ch.copy()
    frozen.euler[150:170, b] = ch.euler[149, b]
    cases.append((frozen, 150, 169, "frozen"))
    for bad, first, last, kind in cases:
        found = glitches.find(bad, skeleton=skeleton, near=near)
        hits = [g for g in found if g.bone == "lfemur" and g.first <= last and g.last >= first]
        assert hits, (kind, first, found)
        assert kind in hits[0].kind and hits[0].score > 0
        assert hits[0].first >= first - 2 and hits[0].last <= last + 2
        if kind == "frozen":
            assert (hits[0].first, hits[0].last) == (first, last)
        fixed = G.fill(bad, found, "auto")
        err = np.degrees(
            rot.quat_angle(fixed.rotations[first : last + 1, b], ch.quaternions()[first : last + 1, b])
        )
        assert err.max() < 8.0, (kind, err.max())


def test_the_glitch_benchmark_counts_false_gaps_on_the_main_bones_but_the_dropouts(walk):
    """The walk's flags on the main bones: its right foot at the rest pose on frames 0-6 only (a main-bone
    flag), shown a dropout by the raw values (no false gap); a flag partly on those frames, or on a part
    of them, is not one."""
    from mocap_interp.report import gap_bench

    skeleton, ch = walk
    rows = {r["kind"]: r for r in gap_bench.glitch_rows([("07_05", skeleton, ch)], trials=1)}
    clean = glitches.find(ch, skeleton=skeleton)
    main = [g for g in clean if g.bone not in gap_bench.END_BONES]
    assert len(main) < len(clean)  # the walk's flags are mostly on toes and hands
    assert [(g.bone, g.first, g.last) for g in main] == [("rfoot", 0, 6)]
    assert rows["clean clip"]["found"] == len(clean)
    assert rows["main-bone flags"]["found"] == 1
    assert rows["main-bone flags"]["per_1000"] == pytest.approx(1000.0 / ch.n_frames)
    assert rows["false gaps"]["found"] == 0 and rows["false gaps"]["per_1000"] == 0.0
    assert gap_bench.on_rest_pose(ch, G.Gap("rfoot", 0, 6))
    for first, last in ((0, 7), (1, 6), (0, 5)):  # beyond the rest frames, or a part of them
        assert not gap_bench.on_rest_pose(ch, G.Gap("rfoot", first, last)), (first, last)
    assert not gap_bench.on_rest_pose(ch, G.Gap("lfemur", 100, 102))


def test_the_walks_right_foot_written_at_its_rest_pose_is_a_dropout(walk):
    """07_05 writes ``rfoot 0 0`` and ``rtoes 0`` on AMC frames 1-7 while the leg moves, then the foot
    jumps 21°: dropouts, surer than any pop of the walk, the same searched window by window or read back
    with rounding (1e-22°).  Its knees, exactly 0 on single frames as they straighten (the frames around
    them near 0 too), are not."""
    skeleton, ch = walk
    found = glitches.find(ch, skeleton=skeleton)
    drops = [(g.bone, g.first, g.last, g.kind) for g in found if "dropout" in g.kind]
    assert drops == [("rfoot", 0, 6, "dropout"), ("rtoes", 0, 6, "dropout")]
    pops = [g.score for g in found if "pop" in g.kind]
    assert pops and min(g.score for g in found if "dropout" in g.kind) > max(pops)
    assert glitches.find(ch, skeleton=skeleton, window=300) == found
    read_back = ch.copy()  # as Blender's curves give the foot back through its rest frame
    read_back.euler[:7, ch.index("rfoot")] = [4.5e-29, 0.0, 6.6e-22]
    dropouts = [g for g in found if "dropout" in g.kind]
    assert [g for g in glitches.find(read_back, skeleton=skeleton) if "dropout" in g.kind] == dropouts
    knees = [ch.index("ltibia"), ch.index("rtibia")]
    assert (ch.euler[:, knees, 0] == 0.0).sum() >= 2
    assert not [g for g in found if g.bone in ("ltibia", "rtibia")]


def _dropped(ch, bone, first, last):
    """``ch`` with ``bone``'s dofs 0 on frames ``first..last``, checked to be off 0 around them."""
    b = ch.index(bone)
    assert np.abs(ch.euler[[first - 1, last + 1], b]).max(axis=1).min() > 1.0, (bone, first, last)
    out = ch.copy()
    out.euler[first : last + 1, b] = 0.0
    return out


def test_dropouts_injected_in_a_clip_are_found_on_their_frames():
    """135_06 with bones set to their rest pose mid-clip: one frame, a few, a knee (0 is where it is
    straight, its joint limit) from a bend, and a long run across a window's overlap: each is a dropout
    on exactly its frames, window by window as on the whole clip; with the other kinds, one gap (the
    snaps to and from the rest pose a pop, a frame next to it at most taken in)."""
    skeleton, ch = _clip("135-martialArts.asf", "135_06-martialArts.amc")
    b = ch.index("rtibia")
    bent = int(np.flatnonzero(ch.euler[1000:1100, b, 0] > 40.0)[0]) + 1000 + 2
    for bone, first, last in (("rfemur", 2000, 2000), ("lhumerus", 1500, 1503), ("rtibia", bent, bent + 2),
                              ("lfemur", 800, 1300)):  # fmt: skip
        bad = _dropped(ch, bone, first, last)
        drops = glitches.find(bad, skeleton=skeleton, kinds=("dropout",))
        assert [(g.bone, g.first, g.last, g.kind) for g in drops if g.bone == bone] == [
            (bone, first, last, "dropout")
        ]
        for window in (glitches.WINDOW, 1000):
            found = glitches.find(bad, skeleton=skeleton, window=window)
            hits = [g for g in found if _found([g], bone, first, last)]
            assert len(hits) == 1 and "dropout" in hits[0].kind and "frozen" not in hits[0].kind, hits
            assert first - 1 <= hits[0].first <= first and last <= hits[0].last <= last + 1, hits


def test_a_bone_at_its_rest_pose_all_through_the_clip_is_no_dropout():
    skeleton, ch = _clip("09-run.asf", "09_06-run.amc")
    still = ch.copy()
    still.euler[:, ch.index("lhumerus")] = 0.0
    assert not [g for g in glitches.find(still, skeleton=skeleton) if g.bone == "lhumerus"]
    assert not glitches.find(still, skeleton=skeleton, kinds=("dropout",))
    with pytest.raises(ValueError, match="unknown glitch kinds"):
        glitches.find(still, kinds=("dropouts",))


def test_a_bone_frozen_at_its_joint_limit_is_found_when_it_leaves_it_at_a_leap(walk):
    skeleton, ch = walk
    near = glitches.neighbours(skeleton, ch.names)
    b = ch.index("rtibia")
    frozen = ch.copy()
    frozen.euler[40:47, b] = ch.euler[39, b]  # the knee straight at frame 39 (its limit), held 7 frames
    assert glitches._at_limit(frozen, b, 39, 46)
    hits = [
        g
        for g in glitches.find(frozen, skeleton=skeleton, near=near)
        if g.bone == "rtibia" and g.first <= 46 and g.last >= 40
    ]
    assert hits and "frozen" in hits[0].kind, hits
    # the walk's own knees, straight at every step and leaving it at their usual speed, are not frozen
    assert not [g for g in glitches.find(ch, skeleton=skeleton, near=near) if g.bone in ("ltibia", "rtibia")]


def test_a_bone_frozen_long_is_found_without_a_catch_up_step():
    asf, amc = need_shared(MOCAP / "09-run.asf"), need_shared(MOCAP / "09_06-run.amc")
    skeleton = read_asf(asf)
    ch = Channels.from_motion(skeleton, read_amc(amc, skeleton))
    near = glitches.neighbours(skeleton, ch.names)
    b = ch.index("rtibia")
    frozen = ch.copy()
    frozen.euler[50:65, b] = ch.euler[49, b]  # half a stride held: the knee comes back near it by frame 65
    assert abs(ch.euler[65, b, 0] - ch.euler[49, b, 0]) < 5.0
    hits = [
        g
        for g in glitches.find(frozen, skeleton=skeleton, near=near)
        if g.bone == "rtibia" and g.first <= 64 and g.last >= 50
    ]
    assert hits and "frozen" in hits[0].kind, hits
    assert not [
        g for g in glitches.find(ch, skeleton=skeleton, near=near) if "frozen" in g.kind
    ]  # the run as it is


def _clip(asf, amc):
    skeleton = read_asf(need_shared(MOCAP / asf))
    return skeleton, Channels.from_motion(skeleton, read_amc(need_shared(MOCAP / amc), skeleton))


#: 135_06's punches locking the elbow: the upper arm's twist spins for a few frames (frames 0-based).
ELBOW_LOCKS = {
    "lhumerus": ((693, 711), (758, 773), (1818, 1830), (1903, 1914), (2126, 2131)),
    "rhumerus": ((1580, 1582), (2049, 2052)),
}


def test_the_upper_arms_twist_at_a_punchs_locked_elbow_is_no_pop():
    """135_06's punches: the elbow locks straight and the upper arm's twist spins for a few frames while
    the elbow and wrist stay on their paths and the wrist turns it back: no pop with the skeleton (the
    pose below the arm), a spike of the arm's own rotation without it."""
    skeleton, ch = _clip("135-martialArts.asf", "135_06-martialArts.amc")
    found = glitches.find(ch, skeleton=skeleton)
    alone = glitches.find(ch, near=glitches.neighbours(skeleton, ch.names))
    for bone, spans in ELBOW_LOCKS.items():
        for a, z in spans:
            assert not _found(found, bone, a, z), (bone, a, z, [g for g in found if g.bone == bone])
            assert _found(alone, bone, a, z), (bone, a, z)


def test_pops_next_to_a_punchs_locked_elbow_are_found():
    """Pops injected (the benchmark's: 15-90° about a random axis the bone turns about) on the upper arm
    as the punch straightens it, on the forearm's twist (lwrist, about its own axis: it moves no joint
    of a straight hand, but the hand turns with it whole) and on the elbow, at the twist spikes' frames."""
    from mocap_interp.report import gap_bench

    skeleton, ch = _clip("135-martialArts.asf", "135_06-martialArts.amc")
    rng = np.random.default_rng(24)
    cases = [("rhumerus", 1576, 3), ("rhumerus", 2046, 2), ("lhumerus", 1815, 3), ("lhumerus", 1900, 1)]
    cases += [("lwrist", 1825, 3), ("lwrist", 760, 2), ("rradius", 1580, 2), ("lradius", 2127, 4)]
    for bone, first, n in cases:
        for _ in range(3):
            bad = gap_bench.inject(ch, "pop", ch.index(bone), first, n, rng)
            found = glitches.find(bad, skeleton=skeleton)
            assert _found(found, bone, first, first + n - 1), (bone, first, n)


def test_a_knee_held_straight_once_in_a_clip_is_at_its_limit():
    """131_04's right knee straightens (0°, which it passes nowhere else in the clip) for 7 frames and
    bends again at the speed it came in at: a joint limit, not frozen, nor a dropout written exactly 0
    there; the same knee frozen mid-bend is."""
    skeleton, ch = _clip("131-dance.asf", "131_04-dance.amc")
    b = ch.index("rtibia")
    assert np.all(np.abs(ch.euler[694:701, b, 0]) < 1e-6) and ch.euler[:694, b, 0].min() > 1.0
    assert glitches._at_limit(ch, b, 694, 700)
    assert not [g for g in glitches.find(ch, skeleton=skeleton) if g.bone == "rtibia"]
    clamped = ch.copy()
    clamped.euler[694:701, b] = 0.0
    assert min(ch.euler[693, b, 0], ch.euler[701, b, 0]) > 5.0  # off 0 around it, come at its usual speed
    assert not [g for g in glitches.find(clamped, skeleton=skeleton) if g.bone == "rtibia"]
    frozen = ch.copy()
    frozen.euler[710:720, b] = ch.euler[709, b]
    hits = [g for g in glitches.find(frozen, skeleton=skeleton) if g.bone == "rtibia"]
    assert hits and "frozen" in hits[0].kind and hits[0].first == 710 and 719 <= hits[0].last <= 721, hits


def test_a_bone_frozen_from_the_clips_first_frame_is_refilled_from_the_frame_after(walk):
    """07_05's right foot is at its rest pose (0°, 0°) on frames 0-6 while the leg moves, then jumps 21°:
    a dropout, and a freeze when dropouts are not searched for; the freeze takes in frame 0 (nothing
    before it shows the held value is a capture), and the fill holds the first frame after it instead of
    easing out of the rest pose."""
    skeleton, ch = walk
    b = ch.index("rfoot")
    assert np.all(ch.euler[:7, b] == 0.0) and np.abs(ch.euler[7, b]).max() > 20.0
    no_dropouts = glitches.find(ch, skeleton=skeleton, kinds=("pop", "flip", "frozen"))
    frozen = [g for g in no_dropouts if g.bone == "rfoot"]
    assert [(g.first, g.last, g.kind) for g in frozen] == [(0, 6, "frozen")]
    hits = [g for g in glitches.find(ch, skeleton=skeleton) if g.bone == "rfoot"]
    assert [(g.first, g.last, g.kind) for g in hits] == [(0, 6, "dropout")]
    fixed = G.fill(ch, hits, "auto")
    q = fixed.rotations[:, b]
    err = np.degrees(rot.quat_angle(q[:7], ch.quaternions()[7:8, b]))
    assert err.max() < 2.0, err


def test_robust_z_ignores_the_outliers_it_finds():
    x = np.r_[np.zeros(50), 1.0, np.zeros(49)] + np.linspace(0, 0.01, 100)
    z = glitches.robust_z(x)
    assert np.argmax(z) == 50 and z[50] > 100


@pytest.mark.parametrize("method", ["SLERP", "CUBIC_QUAT", "BEZIER_EULER"])
def test_gaps_far_apart_fill_as_they_would_alone(method):
    ch = synthetic()
    ch.euler[:, 1, 2] = np.linspace(150.0, 250.0, ch.n_frames)
    one = [G.Gap(n, 30, 44) for n in ch.names]
    two = [G.Gap(n, 120, 139) for n in ch.names] + [G.Gap("a", 170, 175)]
    both = G.fill(ch, one + two, method)
    for alone in (G.fill(ch, one, method), G.fill(ch, two, method)):
        m = alone.mask
        assert np.allclose(both.channels.euler[m], alone.channels.euler[m], atol=1e-9)
        q = np.where(m[..., None], alone.rotations, both.rotations)
        assert np.allclose(both.rotations, q, atol=1e-12)


def test_unkeyed_frames_are_the_gaps():
    mask = G.unkeyed_mask(["root", "a", "b"], {"root": range(1, 11), "a": [1, 2, 3, 9, 10, 11.0]}, 1, 10)
    assert mask.shape == (10, 3)
    assert not mask[:, 0].any() and mask[:, 2].all()
    assert [(g.bone, g.first, g.last) for g in G.mask_to_gaps(mask, ["root", "a", "b"])] == [
        ("b", 0, 9), ("a", 3, 7),
    ]  # fmt: skip


def test_a_source_stretch_inside_another_gap_is_no_match():
    ch = synthetic(n_frames=600, period=50)
    mask = G.gaps_to_mask([G.Gap(n, 150, 229) for n in ("root", "a")], ch.names, 600)
    clean = pattern.match(ch.quaternions(), ~mask, 150, 229, [0, 1])
    mask[clean.source : clean.source + 20, 2] = True  # the other bone, matched inside the gap, lost there
    other = pattern.match(ch.quaternions(), ~mask, 150, 229, [0, 1])
    assert other.source != clean.source and other.cost < 0.1


@pytest.mark.parametrize("force_3dof", [False, True])
def test_a_motion_template_builds_the_same_motion(walk, force_3dof):
    """:func:`motion_template` (the motion without the channels' columns, as ``cli.py fill`` keeps it):
    ``to_motion`` gives the same motion as from the whole one, a non-rotation column (a bone's length
    channel) kept."""
    from dataclasses import replace

    from mocap_interp.interp.channels import motion_template

    skeleton, ch = walk
    motion = read_amc(MOCAP / "07_05-walk.amc", skeleton)
    lengths = np.linspace(1.0, 2.0, motion.n_frames)[:, None]
    extra = dict(motion.channels, lfemur=np.hstack((motion.channels["lfemur"], lengths)))
    motion = replace(motion, channels=extra, dofs=dict(motion.dofs, lfemur=(*motion.dofs["lfemur"], "l")))
    template = motion_template(motion)
    assert template.dofs["lfemur"] == ("l",) and template.channels["root"].shape == (motion.n_frames, 0)
    skeleton.bones["lfemur"].dofs = (*skeleton.dofs_of("lfemur"), "l")
    try:
        a = ch.to_motion(skeleton, motion, force_3dof=force_3dof)
        b = ch.to_motion(skeleton, template, force_3dof=force_3dof)
    finally:
        skeleton.bones["lfemur"].dofs = skeleton.dofs_of("lfemur")[:-1]
    assert a.dofs == b.dofs and "l" in a.dofs["lfemur"]
    assert all(np.array_equal(a.channels[n], b.channels[n]) for n in a.channels)
    assert np.array_equal(a.channels["lfemur"][:, a.dofs["lfemur"].index("l")], lengths[:, 0])
    assert (a.header, a.frame_rate, list(a.frame_numbers)) == (b.header, b.frame_rate, list(b.frame_numbers))


def test_gaps_alike_filled_together_as_one_by_one(walk, monkeypatch):
    """Gaps of the same bones and length are one curve call (:func:`interp.gaps._curves_of`): each comes
    out as it does filled alone, with and without a chain, for quaternion and Euler methods (the C2
    spline on one layout: its probes avoid every gap, so with more gaps they may choose another)."""
    skeleton, ch = walk
    monkeypatch.setitem(G.KEY_LAYOUT, "CUBIC_QUAT", "mixed")
    chain = kinematics.chain(skeleton, ch.names)
    limb = ["rhumerus", "rradius", "rwrist"]
    starts = (60, 160, 260, 360)
    for method in ("CUBIC_QUAT", "SLERP", "SQUAD", "BEZIER_EULER"):
        for c in (None, chain):
            together = G.fill(ch, [G.Gap(n, f, f + 14) for f in starts for n in limb], method, chain=c)
            for f in starts:
                alone = G.fill(ch, [G.Gap(n, f, f + 14) for n in limb], method, chain=c)
                frames = slice(f, f + 15)
                assert np.array_equal(together.channels.euler[frames], alone.channels.euler[frames])
                assert np.array_equal(together.rotations[frames], alone.rotations[frames])


def test_the_joints_position_curves_lower_the_world_fills_error(walk, monkeypatch):
    """The world fill's pose fitted to the average of its joints and the joints' own position curves
    (:data:`interp.gaps.JOINTS_WEIGHT`) against the rotation curves alone: lower MPJPE on whole-body and
    one-limb gaps of 20 frames of the walk (FK written apart scores both), the known frames untouched."""
    skeleton, ch = walk
    chain = kinematics.chain(skeleton, ch.names)
    limb = [ch.names.index(n) for n in ("rfemur", "rtibia", "rfoot", "rtoes")]
    for bones in (list(range(len(ch.names))), limb):
        e = {}
        for weight in (0.0, G.JOINTS_WEIGHT):
            monkeypatch.setattr(G, "JOINTS_WEIGHT", weight)
            e[weight] = np.mean([
                _mpjpe(skeleton, ch, G.fill(ch, [G.Gap(ch.names[b], f, f + 19) for b in bones], "cubic_quat",
                                            chain=chain), slice(f, f + 20))
                for f in range(30, 480, 41)
            ])  # fmt: skip
        assert e[G.JOINTS_WEIGHT] < 0.98 * e[0.0], (bones, e)


def test_a_fill_never_reads_its_gaps_frames(walk):
    """A bone's gap under bones that are known (the thigh of a glitch, the knee and foot kept): the fill of
    frames holding garbage is the fill of the capture's own frames, bit for bit."""
    skeleton, ch = walk
    chain = kinematics.chain(skeleton, ch.names)
    thigh = ch.names.index("rfemur")
    bad = ch.copy()
    bad.euler[70:73, thigh] += [0.0, 40.0, 25.0]
    for method in ("CUBIC_QUAT", "SLERP", "AUTO"):
        clean = G.fill(ch, [G.Gap("rfemur", 70, 72)], method, chain=chain)
        fixed = G.fill(bad, [G.Gap("rfemur", 70, 72)], method, chain=chain)
        assert np.array_equal(fixed.channels.euler, clean.channels.euler), method
        assert np.array_equal(fixed.rotations[70:73], clean.rotations[70:73]), method
