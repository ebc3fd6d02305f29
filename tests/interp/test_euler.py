"""interp.euler: the vectorised chains equal their plain per-frame loops, and every written AMC is
Euler-continuous (cli.py interpolate, read back) on the shared clips and on generated ones."""

import functools
import importlib.util
import itertools

import continuity
import numpy as np
import pytest
from conftest import CMU_CLIPS, MOCAP, ROOT, SAMPLES, need_shared

from mocap_interp.interp import euler as E
from mocap_interp.interp import keyframes, methods
from mocap_interp.interp import rotations as R
from mocap_interp.interp.channels import Channels, euler_to_quats
from mocap_interp.io_asf_amc.amc import read_amc, write_amc
from mocap_interp.io_asf_amc.asf import read_asf

QUAT = [m for m, spec in methods.METHODS.items() if spec.rotation_space == "quaternion"]
TOL = 1e-12  # radians: vectorised = loop


# --- generated clips: ASF + AMC written to a temporary folder ---------------------------------

#: (name, Euler order, dofs, kind) of the generated skeleton's bones (children of the root).
BONES = [
    ("a", "XYZ", "rx ry rz", "lock"),
    ("b", "ZXY", "rx ry rz", "spin"),
    ("c", "YZX", "rx ry rz", "random"),
    ("d", "XZY", "rx ry rz", "lock"),
    ("e", "ZYX", "rx rz", "spin"),
    ("f", "YXZ", "ry rz", "random"),
    ("g", "XYZ", "ry", "spin"),
    ("h", "ZXY", "rz rx", "random"),
]


def asf_text() -> str:
    lines = [":version 1.10", ":name generated", ":units", "  mass 1.0", "  length 0.45", "  angle deg"]
    lines += [":root", "  order TX TY TZ RX RY RZ", "  axis XYZ", "  position 0 0 0", "  orientation 0 0 0"]
    lines.append(":bonedata")
    for i, (name, order, dofs, _) in enumerate(BONES):
        lines += ["  begin", f"    id {i + 1}", f"    name {name}", "    direction 0 1 0", "    length 3"]
        lines += [f"    axis 0 0 0 {order}", f"    dof {dofs}", "  end"]
    lines += [":hierarchy", "  begin", "    root " + " ".join(n for n, *_ in BONES), "  end"]
    return "\n".join(lines) + "\n"


def smooth(rng, n, scale):
    """A smooth random curve (n,) of about ``scale``: a sum of slow sines."""
    t = np.linspace(0, 1, n)
    f = rng.uniform(0.3, 1.5, 4)
    return sum(scale / 4 * np.sin(2 * np.pi * fi * t + rng.uniform(0, 6)) for fi in f)


def generated_euler(seed: int, n: int) -> np.ndarray:
    """``(F, 1 + len(BONES), 3)`` degrees: the root and each bone by its kind."""
    rng = np.random.default_rng(seed)
    e = np.zeros((n, 1 + len(BONES), 3))
    t = np.linspace(0, 1, n)
    e[:, 0] = np.stack(
        [smooth(rng, n, 60), smooth(rng, n, 60) + 360 * t * (seed % 3), smooth(rng, n, 60)], -1
    )
    for b, (_, order, dofs, kind) in enumerate(BONES, start=1):
        present = ["xyz".index(d[1]) for d in dofs.split()]
        j = "XYZ".index(order[1])
        for c in present:
            e[:, b, c] = smooth(rng, n, 120)
        if kind == "lock" and j in present:  # the middle angle through ±90° (gimbal lock), twice
            e[:, b, j] = 90.0 + 60.0 * np.sin(2 * np.pi * (1.5 + seed % 2) * t + rng.uniform(0, 6))
        elif kind == "spin":  # a whole turn and more on the first dof
            e[:, b, present[0]] += 540.0 * t * (1 if seed % 2 else -1)
        elif kind == "random":  # a random smooth quaternion path, back to this bone's dofs
            q = R.quat_normalize(np.stack([smooth(rng, n, 1.0) + (c == 0) for c in range(4)], -1))
            mask = np.isin(np.arange(3), present)
            e[:, b] = np.degrees(E.continuous(q[:, None], [order], mask[None])[:, 0])
    return e


@functools.cache
def generated_clip(folder: str, seed: int):
    """``(asf, amc)`` paths of generated clip ``seed`` (10 clips: seeds 0-8 and the long one, 9)."""
    from pathlib import Path

    n = 2000 if seed == 9 else 400 + 40 * seed
    asf = Path(folder) / "generated.asf"
    if not asf.exists():
        asf.write_text(asf_text())
    skeleton = read_asf(str(asf))
    names = skeleton.bone_names
    mask = np.array([[d in skeleton.dofs_of(nm) for d in ("rx", "ry", "rz")] for nm in names])
    orders = ["XYZ"] + [o for _, o, *_ in BONES]
    euler = generated_euler(seed, n) * mask
    trans = np.cumsum(np.random.default_rng(seed).normal(size=(n, 3)), axis=0)
    ch = Channels(names, euler, mask, orders, trans)
    amc = Path(folder) / f"generated{seed}.amc"
    write_amc(str(amc), ch.to_motion(skeleton), skeleton, precision=None)
    return asf, amc


@pytest.fixture(scope="module")
def gen_folder(tmp_path_factory):
    return str(tmp_path_factory.mktemp("generated"))


def all_clips(folder):
    """Every clip of the continuity checks: the shared CMU clips, the sample, 10 generated."""
    clips = [(need_shared(MOCAP / a), need_shared(MOCAP / m)) for a, m, _ in CMU_CLIPS]
    clips.append((SAMPLES / "sample.asf", SAMPLES / "sample.amc"))
    return clips + [generated_clip(folder, s) for s in range(10)]


def channels_of(asf, amc) -> Channels:
    skeleton = read_asf(str(asf))
    return Channels.from_motion(skeleton, read_amc(str(amc), skeleton))


# --- the vectorised chains = the plain loops ---------------------------------------------------


def test_other_branch_is_the_same_rotation():
    e = np.random.default_rng(1).uniform(-7, 7, (200, 3))
    for order in R.ORDERS:
        a, b = R.euler_to_quat(e, order), R.euler_to_quat(E.other_branch(e, order), order)
        assert np.degrees(R.quat_angle(a, b)).max() < 1e-10


def test_continuous_equals_the_loop_on_generated_paths():
    rng = np.random.default_rng(5)
    noisy = R.quat_normalize(rng.normal(size=(400, 6, 4)))  # jumpy: many branch and turn changes
    orders = list(R.ORDERS)
    mask = np.array([[1, 1, 1], [1, 0, 1], [0, 1, 0], [1, 1, 0], [1, 1, 1], [0, 1, 1]], bool)
    for q in (noisy, euler_to_quats(generated_euler(3, 400)[:, 1:7], orders)):
        start = rng.uniform(-10, 10, (6, 3)) * mask
        fast = E.continuous(q, orders, mask, start=start)
        slow = E.continuous_loop(q, orders, mask, start=start)
        assert np.abs(fast - slow).max() < TOL


@pytest.mark.slow
@pytest.mark.parametrize("clip", range(len(CMU_CLIPS) + 1))
def test_continuous_and_refill_equal_the_loops_on_clips(gen_folder, clip):
    """On every shared clip and the sample: the capture's rotations, and SLERP / cubic results."""
    ch = channels_of(*all_clips(gen_folder)[clip])
    q = ch.quaternions()
    fast = E.continuous(q, ch.orders, ch.dof_mask)
    assert np.abs(fast - E.continuous_loop(q, ch.orders, ch.dof_mask)).max() < TOL
    for method, n, three in (("SLERP", 20, False), ("CUBIC_QUAT", 5, True)):
        s = keyframes.uniform(ch.n_frames, n)
        r = methods.run(ch, s, method)
        mask = ch.dof_mask | (three & (ch.dof_mask.sum(axis=1) > 1))[:, None]
        args = (r.dropped_quats, s, np.radians(ch.euler[s.keys]), ch.orders, mask)
        capture = np.radians(ch.euler[s.dropped])
        for cap in (None, capture):
            fast, slow = E.refill(*args, capture=cap), E.refill_loop(*args, capture=cap)
            assert np.abs(fast - slow).max() < TOL


@pytest.mark.slow
def test_refill_equals_the_loop_on_generated_clips(gen_folder):
    for seed in (0, 1, 9):
        ch = channels_of(*generated_clip(gen_folder, seed))
        for method, n in (("BEZIER_SLERP", 40), ("SQUAD", 5)):
            s = keyframes.uniform(ch.n_frames, n)
            args = (methods.run(ch, s, method).dropped_quats, s, np.radians(ch.euler[s.keys]), ch.orders)
            capture = np.radians(ch.euler[s.dropped])
            fast, slow = E.refill(*args, capture=capture), E.refill_loop(*args, capture=capture)
            assert np.abs(fast - slow).max() < TOL


def test_principal_angles_do_not_depend_on_where_the_arrays_lie():
    """The same quaternions give the same bits, call after call, wherever numpy places the arrays
    (numpy's arctan2 on strided views takes its SIMD or its scalar loop by where its output lies, an
    ulp apart: the refill's shortcut and its two-way reference would then differ by an ulp)."""
    rng = np.random.default_rng(7)
    q = R.quat_normalize(rng.normal(size=(1000, 8, 4)))
    orders = list(R.ORDERS) + ["XYZ", "ZYX"]
    mask = np.array(
        [[0, 1, 0], [1, 0, 0], [0, 0, 1], [1, 1, 0], [0, 1, 1], [1, 1, 1], [0, 1, 0], [1, 0, 0]], bool
    )
    first = E.principal(q, orders, mask)
    held = []
    for k in range(300):
        held.append(np.empty(int(rng.integers(1, 4000))))  # the heap, moved between the calls
        assert np.array_equal(E.principal(q, orders, mask), first), f"call {k}"


def test_blocks_of_runs_give_the_whole_clip(gen_folder):
    """Interpolation.channels a block of whole runs at a time: the same angles as one block, any size."""
    ch = channels_of(*all_clips(gen_folder)[-1])
    for method in ("BEZIER_EULER", "SLERP", "SQUAD"):
        s = keyframes.uniform(ch.n_frames, 7)
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(methods, "BLOCK", 10**9)
            whole = methods.interpolate(ch, s, method, full_3dof=True).euler
        for size in (1, 5, 64):
            with pytest.MonkeyPatch.context() as mp:
                mp.setattr(methods, "BLOCK", size)
                np.testing.assert_allclose(
                    methods.interpolate(ch, s, method, full_3dof=True).euler, whole, 0, 1e-12
                )


# --- continuity of what cli.py interpolate writes ------------------------------------------------


def breaks(ch: Channels, out: Channels, s, three) -> list[str]:
    """The steps of ``out`` (raw angles) that another equivalent triple of the later frame would make
    more than 1° shorter (:mod:`continuity`), outside one whole turn where the keys force it."""
    three = three & ch.dof_mask.any(axis=1)
    written = ch.dof_mask | three[:, None]
    bad = continuity.violations(
        out.euler, ch.orders, written, three, ~s.dropped, s.segment, continuity.forced(ch.euler, s.keys)
    )
    return [f"{ch.names[int(b.split()[1])]}: {b}" for b in bad]


@functools.cache
def cli():
    """cli.py loaded in this process (the same code as the command; no interpreter start per run)."""
    spec = importlib.util.spec_from_file_location("mocap_interp_cli", ROOT / "cli.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run_cli(*args):
    assert cli().main([str(a) for a in args]) == 0


@pytest.mark.slow
@pytest.mark.parametrize("method", QUAT)
def test_cli_output_is_euler_continuous(gen_folder, tmp_path, method):
    """The written AMC read back: keys exact, rotations kept, no step another triple makes shorter.

    The shared clips at N ∈ {5, 10, 20, 40}, both layouts (``--project-dofs``);
    the sample and the generated clips (gimbal lock, spins) at N ∈ {5, 20, 40}.
    """
    bad = []
    for c, (asf, amc) in enumerate(all_clips(gen_folder)):
        skeleton = read_asf(str(asf))
        ch = Channels.from_motion(skeleton, read_amc(str(amc), skeleton))
        shared = c < len(CMU_CLIPS)
        grid = itertools.product((5, 10, 20, 40), ((), ("--project-dofs",))) if shared else []
        for n, layout in grid or [(n, ()) for n in (5, 20, 40)]:
            out_path = tmp_path / "out.amc"
            args = ("--method", method, "-N", n, "-o", out_path, "--digits", "0", *layout)
            run_cli("interpolate", asf, amc, *args)
            out_motion = read_amc(str(out_path), skeleton)
            out = Channels.from_motion(skeleton, out_motion)
            s = keyframes.uniform(ch.n_frames, n)
            three = np.full(ch.n_bones, out_motion.force_3dof)
            bad += [f"{amc.name} N={n} {layout}: {b}" for b in breaks(ch, out, s, three)]
            assert np.array_equal(out.euler[~s.dropped], ch.euler[~s.dropped])
            if not layout:
                want = methods.run(ch, s, method).rotations
                err = np.degrees(R.quat_angle(euler_to_quats(out.euler, ch.orders), want))
                assert err[:, ch.dof_mask.any(axis=1)].max() < 1e-6, amc.name
    assert not bad, "; ".join(bad[:8])


def test_the_continuity_checker():
    """tests/continuity.py on hand-made curves: a needless turn and a needless branch change are
    found, a turn the keys force is allowed once, not twice; the steps into keys are not checked."""
    x = np.zeros((6, 2, 3))
    x[:, 0, 0] = [0.0, -10.0, -20.0, 330.0, 320.0, 400.0]  # 1-dof: 330 where -30 continues
    x[:, 1] = [10.0, 20.0, 30.0]
    x[3:5, 1] = np.degrees(E.other_branch(np.radians(x[3:5, 1]), "XYZ"))  # the same rotations
    written = np.array([[True, False, False], [True, True, True]])
    kept = np.array([True, False, False, False, False, True])
    seg = np.zeros(6, int)
    none = np.zeros((1, 2, 3), bool)
    bad = continuity.violations(x, ["XYZ", "XYZ"], written, np.array([False, True]), kept, seg, none)
    assert [b.split()[:4] for b in bad] == [["bone", "0", "frame", "2->3:"], ["bone", "1", "frame", "2->3:"]]
    forced = none.copy()
    forced[0, 0, 0] = True  # the keys force a turn on bone 0's x: one allowed, not two
    bad = continuity.violations(x, ["XYZ", "XYZ"], written, np.array([False, True]), kept, seg, forced)
    assert [b.split()[1] for b in bad] == ["1"]
    x[4, 0, 0] = 680.0
    bad = continuity.violations(x, ["XYZ", "XYZ"], written, np.array([False, True]), kept, seg, forced)
    assert sorted(b.split()[1] for b in bad) == ["0", "1"]


def test_a_refilled_knee_takes_no_turn_it_does_not_need(tmp_path):
    """131_04 Bezier SLERP, N = 40: rtibia rx runs -89.08 … -116.36 over frames 714–718 and continues
    at -123.24 on frame 719 (not 236.76, a 346° step): the rotation turns on past -180° while the
    capture goes 0 → 120.6°, so the run arrives at its key after a turn away and the turn is the
    step into the key.  Raw steps: every step of the run is the rotation's own (< 10°)."""
    asf, amc = need_shared(MOCAP / "131-dance.asf"), need_shared(MOCAP / "131_04-dance.amc")
    out_path = tmp_path / "out.amc"
    run_cli("interpolate", asf, amc, "--method", "bezier_slerp", "-N", 40, "-o", out_path)
    skeleton = read_asf(str(asf))
    motion = read_amc(str(out_path), skeleton)
    rx = motion.channel("rtibia", "rx")
    frame = {int(f): i for i, f in enumerate(motion.frame_numbers)}
    np.testing.assert_allclose(
        rx[[frame[f] for f in range(714, 720)]],
        [-89.08, -95.84, -102.65, -109.49, -116.36, -123.24],
        atol=0.01,
    )
    run = [frame[f] for f in range(698, 739)]  # key 698 (0°), then the dropped frames to 738
    assert np.abs(np.diff(rx[run])).max() < 10.0
    assert rx[frame[739]] == pytest.approx(120.587)  # the key after: the capture's text


def test_ties_go_to_the_capture():
    """Equally short continuations (a 1-dof step of exactly 180°; both branches as near) take the
    capture's angle, the loop and the vectorised chain alike; the first frame of a clip is the
    representation nearest the capture's first frame."""
    theta = np.radians([90.0, 270.0, 300.0])  # from 90°, 270° is 180° either way
    q = R.euler_to_quat(np.stack([theta, 0 * theta, 0 * theta], -1), "XYZ")[:, None]
    mask = np.array([[True, False, False]])
    for side in (-1.0, 1.0):
        capture = np.zeros((3, 1, 3))
        capture[:, 0, 0] = np.radians([90.0, 90.0 + side * 180.0, 0.0])
        want = [90.0, 90.0 + side * 180.0, 120.0 + side * 180.0]
        for continuous in (E.continuous, E.continuous_loop):
            got = continuous(q, ["XYZ"], mask, start=np.zeros((1, 3)), capture=capture)
            np.testing.assert_allclose(np.degrees(got[:, 0, 0]), want, atol=1e-9)
    # the first frame: nearest the capture's (400° rather than 40°), then continuous
    e = np.radians(np.stack([[40.0, 50.0], [0.0, 0.0], [0.0, 0.0]], -1))
    capture = np.radians(np.array([[400.0, 0, 0], [410.0, 0, 0]]))[:, None]
    for continuous in (E.continuous, E.continuous_loop):
        got = continuous(R.euler_to_quat(e, "XYZ")[:, None], ["XYZ"], mask, capture=capture)
        np.testing.assert_allclose(np.degrees(got[:, 0, 0]), [400.0, 410.0], atol=1e-9)
    # a 3-dof tie: both branches of frame 1 as far from frame 0 (α + β + γ = 270°)
    order = "XYZ"
    a = np.radians([100.0, 70.0, 100.0])
    b = np.radians([-80.0, 110.0, -80.0])  # the other branch, nearest turns
    q = R.euler_to_quat(np.stack([np.zeros(3), a]), order)[:, None]
    for want in (a, b):
        capture = np.stack([np.zeros(3), want])[:, None]
        for continuous in (E.continuous, E.continuous_loop):
            got = continuous(q, [order], capture=capture)[:, 0]
            np.testing.assert_allclose(got[1], want, atol=1e-9)


def test_ties_vectorised_equal_the_loop(gen_folder):
    """With a wide tie (60°) there are many: the vectorised chain breaks them as the loop does."""
    rng = np.random.default_rng(11)
    q = R.quat_normalize(rng.normal(size=(300, 6, 4)))
    orders = list(R.ORDERS)
    mask = np.array([[1, 1, 1], [1, 0, 1], [0, 1, 0], [1, 1, 0], [1, 1, 1], [1, 1, 1]], bool)
    capture = rng.uniform(-9, 9, (300, 6, 3)) * mask
    ch = channels_of(*generated_clip(gen_folder, 0))
    s = keyframes.uniform(ch.n_frames, 7)
    args = (methods.run(ch, s, "SQUAD").dropped_quats, s, np.radians(ch.euler[s.keys]), ch.orders)
    cap = np.radians(ch.euler[s.dropped]) + rng.uniform(-4, 4, (int(s.dropped.sum()), ch.n_bones, 3))
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(E, "TIE", np.radians(60.0))
        fast = E.continuous(q, orders, mask, capture=capture)
        assert np.abs(fast - E.continuous_loop(q, orders, mask, capture=capture)).max() < TOL
        assert np.abs(E.refill(*args, capture=cap) - E.refill_loop(*args, capture=cap)).max() < TOL
    assert np.abs(fast - E.continuous(q, orders, mask, capture=capture)).max() > 1.0  # ties were broken


def test_exported_angles_follow_the_capture(gen_folder):
    """What the AMC exporter reads from a Quaternion-mode import (``euler.smooth`` of float32
    quaternions), on every clip: the capture's own angles back, no step beyond the capture's own,
    every rotation within 1e-4° of the stored quaternions."""
    for asf, amc in all_clips(gen_folder):
        ch = channels_of(asf, amc)
        q = R.quat_normalize(ch.quaternions().astype(np.float32).astype(np.float64))  # as F-curves hold them
        e = np.degrees(E.smooth(q, ch.orders, ch.dof_mask))
        rotating = ch.dof_mask.any(axis=1)
        assert np.degrees(R.quat_angle(euler_to_quats(e, ch.orders), q))[:, rotating].max() < 1e-4, amc.name
        assert np.abs(e - ch.euler).max() < 0.01, amc.name  # float32 split error at gimbal lock only
        step, own = (np.abs(np.diff(x, axis=0)).max(axis=(0, 2)) for x in (e, ch.euler))
        assert (step <= own + 0.01).all(), amc.name


@pytest.mark.parametrize("method", ["SLERP", "CUBIC_QUAT"])
def test_bone_space_euler_tracks_are_continuous(gen_folder, method):
    """Resample in bone space (interp.tracks, what the Blender operator runs on a non-ASF armature):
    Euler-mode bones of every clip, N ∈ {5, 20, 40}, continuous as the AMC output is, keys exact."""
    from mocap_interp.interp import tracks

    bad = []
    for asf, amc in all_clips(gen_folder):
        ch = channels_of(asf, amc)
        rotating = np.flatnonzero(ch.dof_mask.any(axis=1))
        src = [tracks.Track(ch.names[b], ch.orders[b], np.radians(ch.euler[:, b])) for b in rotating]
        full = Channels(
            [ch.names[b] for b in rotating],
            ch.euler[:, rotating],
            np.ones((len(rotating), 3), bool),
            [ch.orders[b] for b in rotating],
            ch.translation,
        )
        for n in (5, 20, 40):
            s = keyframes.uniform(ch.n_frames, n)
            out, _ = tracks.interpolate_tracks(src, s, method)
            got = np.degrees(np.stack([t.rotation for t in out], axis=1))
            assert np.abs(got[~s.dropped] - full.euler[~s.dropped]).max() < 1e-9  # (degrees ↔ radians)
            result = Channels(full.names, got, full.dof_mask, full.orders, ch.translation)
            three = np.ones(len(rotating), bool)
            bad += [f"{amc.name} N={n}: {b}" for b in breaks(full, result, s, three)]
    assert not bad, "; ".join(bad[:8])
