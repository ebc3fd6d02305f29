"""cli.py fill as a user runs it (subprocess, plain python): gap syntax, bad input, what is written."""

from __future__ import annotations

import fk_reference as ref
import numpy as np
import pytest
from conftest import MOCAP, need_shared, run_cli

from mocap_interp.interp import rotations as rot
from mocap_interp.interp.channels import Channels
from mocap_interp.io_asf_amc.amc import read_amc, write_amc
from mocap_interp.io_asf_amc.asf import read_asf


@pytest.fixture
def run_clip():
    return need_shared(MOCAP / "09-run.asf"), need_shared(MOCAP / "09_06-run.amc")


def test_fill_keeps_known_frames_and_refills_the_gaps(tmp_path, run_clip):
    asf, amc = run_clip
    out = tmp_path / "filled.amc"
    r = run_cli("fill", asf, amc, "--gaps", "all:41-60,lfemur:100-110", "-m", "cubic_quat", "--project-dofs",
                "-o", out)  # fmt: skip
    assert "filled frames 41-60 of all bones: cubic_quat" in r.stderr
    assert "filled frames 100-110 of lfemur: cubic_quat" in r.stderr
    skeleton = read_asf(asf)
    source, written = read_amc(amc, skeleton), read_amc(out, skeleton)
    assert np.array_equal(written.frame_numbers, source.frame_numbers)
    gap = np.zeros(source.n_frames, dtype=bool)
    gap[40:60] = True
    for bone, values in source.channels.items():
        known = ~gap
        if bone == "lfemur":
            known[99:110] = False
        assert np.array_equal(written.channels[bone][known], values[known]), bone  # bit for bit
    assert not np.array_equal(written.channels["lfemur"][99:110], source.channels["lfemur"][99:110])
    # the independent FK: the refilled joints are near the capture's
    asf_ref = ref.read_asf(asf)
    _, ends_a = ref.joint_positions(asf_ref, ref.read_amc(amc, asf_ref), np.arange(40, 60))
    _, ends_b = ref.joint_positions(asf_ref, ref.read_amc(out, asf_ref), np.arange(40, 60))
    cm = ref.metres_per_unit(asf_ref) * 100.0
    mpjpe = np.mean([np.linalg.norm(ends_a[n] - ends_b[n], axis=-1).mean() for n in ends_a]) * cm
    assert 0.0 < mpjpe < 3.0


@pytest.mark.parametrize("method", ["linear_euler", "squad", "pattern", "auto"])
def test_every_method_fills(tmp_path, run_clip, method):
    asf, amc = run_clip
    out = tmp_path / "filled.amc"
    r = run_cli("fill", asf, amc, "--gaps", "rtibia:30-45", "-m", method, "-o", out)
    assert r.returncode == 0 and out.exists()
    assert "rtibia" in r.stderr


def test_a_quaternion_fill_of_a_2dof_bone_writes_3dof_with_a_warning(tmp_path, run_clip):
    asf, amc = run_clip
    out = tmp_path / "filled.amc"
    r = run_cli("fill", asf, amc, "--gaps", "lfoot:30-45", "-m", "slerp", "-o", out)
    assert "warning: slerp leaves the dofs of the 2-dof bones (lfoot)" in r.stderr
    assert ":FORCE-ALL-JOINTS-BE-3DOF" in out.read_text()
    run_cli("fill", asf, amc, "--gaps", "lfoot:30-45", "-m", "slerp", "--project-dofs", "-o", out)
    assert ":FORCE-ALL-JOINTS-BE-3DOF" not in out.read_text()


def test_many_runs_to_fill_show_a_progress_bar(tmp_path):
    """135_06's glitches: more runs than FILL_PROGRESS_MIN, a bar on stderr (a pipe: drawn at the end);
    --no-progress: none."""
    asf = need_shared(MOCAP / "135-martialArts.asf")
    amc = need_shared(MOCAP / "135_06-martialArts.amc")
    shown = run_cli("fill", asf, amc, "--glitches", "-o", tmp_path / "a.amc")
    bar = [line for line in shown.stderr.splitlines() if "[####" in line]
    assert bar and bar[-1].split()[1].split("/")[0] == bar[-1].split()[1].split("/")[1]  # done/total
    quiet = run_cli("fill", asf, amc, "--glitches", "--no-progress", "-o", tmp_path / "b.amc")
    assert "[####" not in quiet.stderr
    assert (tmp_path / "a.amc").read_bytes() == (tmp_path / "b.amc").read_bytes()


def test_glitches_are_found_and_refilled(tmp_path, run_clip):
    asf, amc = run_clip
    skeleton = read_asf(asf)
    motion = read_amc(amc, skeleton)
    ch = Channels.from_motion(skeleton, motion)
    b = ch.index("rfemur")
    bad = ch.copy()
    pop = rot.quat_exp(np.radians([0.0, 20.0, 0.0]))  # 40° about y
    q = rot.quat_multiply(ch.quaternions()[70:73, b], pop)
    bad.euler[70:73, b] = np.degrees(rot.quat_to_euler(q, ch.orders[b]))
    broken = tmp_path / "broken.amc"
    write_amc(broken, bad.to_motion(skeleton, motion), skeleton)
    out = tmp_path / "fixed.amc"
    r = run_cli("fill", asf, broken, "--glitches", "-o", out)
    assert "glitch: rfemur frames 71-73 (pop" in r.stderr, r.stderr
    fixed = Channels.from_motion(skeleton, read_amc(out, skeleton))
    err = np.degrees(rot.quat_angle(fixed.quaternions()[70:73, b], ch.quaternions()[70:73, b]))
    assert err.max() < 3.0


@pytest.mark.parametrize(
    "gaps, expected",
    [
        ("nosuchbone:1-5", "unknown bone 'nosuchbone' in gap 'nosuchbone:1-5'; expected 'all' or a bone"),
        ("lfemur:0-5", "gap 'lfemur:0-5' is outside the clip; expected frames 1-141"),
        ("all:130-142", "gap 'all:130-142' is outside the clip; expected frames 1-141"),
        (
            "lfemur:10-20,lfemur:20-30",
            "gaps 10-20 and 20-30 of lfemur overlap (AMC frames); expected separate",
        ),
        ("all:10-20,rtibia:15-16", "gaps 10-20 and 15-16 of rtibia overlap"),
        ("lfemur:20-10", "empty gap 'lfemur:20-10'; expected FROM <= TO"),
        ("lfemur=1-5", "bad gap 'lfemur=1-5'; expected BONE:FROM-TO"),
        ("lfemur:1-5,", "bad gap ''; expected BONE:FROM-TO"),
        ("lfemur:a-b", "bad gap 'lfemur:a-b'; expected BONE:FROM-TO"),
    ],
)
def test_bad_gaps_are_one_line_errors(tmp_path, run_clip, gaps, expected):
    asf, amc = run_clip
    out = tmp_path / "out.amc"
    r = run_cli("fill", asf, amc, "--gaps", gaps, "-o", out, check=False)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cli.py fill: error: --gaps: "), r.stderr
    assert expected in lines[0]
    assert not out.exists()


@pytest.mark.parametrize(
    "args, expected",
    [
        ([], "one of the arguments --gaps --glitches is required"),
        (["--gaps", "all:1-5", "--glitches"], "not allowed with argument"),
        (["--gaps", "all:1-5", "-m", "nope"], "invalid choice: 'nope'"),
        (["--gaps", "all:1-5", "--force-3dof", "--project-dofs"], "not allowed with argument"),
    ],
)
def test_bad_options_are_one_line_errors(tmp_path, run_clip, args, expected):
    asf, amc = run_clip
    r = run_cli("fill", asf, amc, *args, "-o", tmp_path / "out.amc", check=False)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cli.py fill: error: ") and expected in lines[0], r.stderr


def test_output_safety(tmp_path, run_clip):
    asf, amc = run_clip
    r = run_cli("fill", asf, amc, "--gaps", "all:1-5", "-o", amc, check=False)
    assert r.returncode == 2 and "expected a different output file" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    r = run_cli("fill", asf, amc, "--gaps", "all:1-5", "-o", tmp_path / "nofolder" / "x.amc", check=False)
    assert r.returncode == 2 and "does not exist" in r.stderr


def test_help_shows_the_syntax_defaults_and_examples():
    r = run_cli("fill", "--help")
    text = " ".join(r.stdout.split())
    assert "--gaps BONE:FROM-TO[,...]" in text and "default: auto" in text and "default: 10" in text
    assert text.count("cli.py fill ") >= 3 and "examples:" in text


def test_evaluate_runs_the_gap_benchmark(tmp_path, run_clip):
    asf, amc = run_clip
    csv_path = tmp_path / "gaps.csv"
    r = run_cli("evaluate", asf, amc, "--gaps-bench", 10, "--trials", 2, "--methods", "slerp", "auto",
                "--no-progress", "--csv", csv_path)  # fmt: skip
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("| 09_06-run")]
    assert [ln.split("|")[3].strip() for ln in lines] == ["slerp", "auto"]
    assert csv_path.read_text().startswith("clip,gap,method,trials,mpjpe_cm")
    r = run_cli("evaluate", asf, amc, "--gaps-bench", 10, "--frames", "1-50", check=False)
    assert r.returncode == 2 and "without --frames" in r.stderr
