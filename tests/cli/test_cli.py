"""cli.py as a user runs it (subprocess, plain python)."""

import numpy as np
import pytest
from conftest import MOCAP, need_shared, run_cli

from mocap_interp.interp import keyframes, methods
from mocap_interp.interp import rotations as R
from mocap_interp.interp.channels import Channels
from mocap_interp.io_asf_amc.amc import read_amc
from mocap_interp.io_asf_amc.asf import read_asf


@pytest.fixture
def run_clip():
    return need_shared(MOCAP / "09-run.asf"), need_shared(MOCAP / "09_06-run.amc")


@pytest.mark.parametrize(
    "method, options, three",
    [
        ("bezier_slerp", ["--mocapplayer"], True),
        ("linear_euler", ["--mocapplayer"], True),
        ("cubic_quat", [], True),  # a quaternion method on 2-dof bones: the 3-dof layout by default
        ("cubic_quat", ["--project-dofs"], False),
        ("linear_euler", [], False),  # Euler methods never leave the dofs
        ("linear_euler", ["--force-3dof"], True),
        ("cubic_quat", ["--digits", "0"], True),  # the shortest exact text
    ],
)
def test_interpolate_writes_the_library_result(tmp_path, run_clip, method, options, three):
    asf, amc = run_clip
    out = tmp_path / "out.amc"
    mocapplayer = "--mocapplayer" in options
    r = run_cli("interpolate", asf, amc, "--method", method, "-N", 9, "-o", out, *options)
    told = ":FORCE-ALL-JOINTS-BE-3DOF" in r.stderr
    assert told == (
        three and not options or options == ["--digits", "0"]
    )  # one line, only when the layout is chosen for the user
    assert len(r.stderr.strip().splitlines()) == told
    skeleton = read_asf(asf)
    motion = read_amc(amc, skeleton)
    written = read_amc(out, skeleton)
    assert written.force_3dof == three
    assert np.array_equal(written.frame_numbers, motion.frame_numbers)
    channels = Channels.from_motion(skeleton, motion)
    schedule = keyframes.uniform(channels.n_frames, 9, keep_last=not mocapplayer)
    expected = methods.interpolate(channels, schedule, method, full_3dof=three)
    got = Channels.from_motion(skeleton, written)
    if mocapplayer:  # mocapPlayer's %g: 6 significant digits
        np.testing.assert_allclose(got.euler, expected.euler, rtol=5e-6, atol=1e-12)
        np.testing.assert_allclose(got.translation, expected.translation, rtol=5e-6, atol=1e-12)
    elif "--digits" not in options:  # the default: 10 significant digits
        np.testing.assert_allclose(got.euler, expected.euler, rtol=5e-10, atol=1e-12)
        np.testing.assert_allclose(got.translation, expected.translation, rtol=5e-10, atol=1e-12)
        assert not np.array_equal(got.euler, expected.euler)  # (the test would not tell otherwise)
    else:
        assert np.array_equal(got.euler, expected.euler)  # exact round trip
        assert np.array_equal(got.translation, expected.translation)
    kept = ~schedule.dropped  # keys (and the copied tail): exact copies of the input either way
    assert np.array_equal(got.euler[kept], channels.euler[kept])
    assert np.array_equal(got.translation[kept], channels.translation[kept])


@pytest.mark.parametrize("options", [[], ["--project-dofs"]])
def test_interpolate_quaternion_layout_holds_the_computed_rotations(tmp_path, run_clip, options):
    """By default the AMC of a quaternion method is what the method computed; projected only on request."""
    asf, amc = run_clip
    out = tmp_path / "q.amc"
    run_cli("interpolate", asf, amc, "--method", "slerp", "-N", 20, "-o", out, *options)
    skeleton = read_asf(asf)
    channels = Channels.from_motion(skeleton, read_amc(amc, skeleton))
    schedule = keyframes.uniform(channels.n_frames, 20)
    computed = methods.run(channels, schedule, "slerp").rotations
    got = Channels.from_motion(skeleton, read_amc(out, skeleton)).quaternions()
    two = channels.dof_mask.sum(axis=1) == 2
    assert two.any()
    err = np.degrees(R.quat_angle(got, computed))
    if options:
        assert err[:, ~two].max() < 1e-6 and err[:, two].max() > 0.5  # the 2-dof bones projected
    else:
        assert err.max() < 1e-6


def test_interpolate_layout_options_conflict(tmp_path, run_clip):
    asf, amc = run_clip
    base = ["interpolate", asf, amc, "-m", "slerp", "-o", tmp_path / "x.amc", "--project-dofs"]
    assert run_cli(*base, "--force-3dof", check=False).returncode != 0
    assert run_cli(*base, "--mocapplayer", check=False).returncode != 0


def test_evaluate_prints_a_table(tmp_path, run_clip):
    asf, amc = run_clip
    csv = tmp_path / "e.csv"
    r = run_cli("evaluate", asf, amc, "--methods", "slerp", "cubic_quat", "-N", 5, 10, "--csv", csv)
    lines = r.stdout.strip().splitlines()
    assert lines[0].startswith("| clip | N | method")
    assert len(lines) == 2 + 4
    assert any("| 09_06-run | 10 | cubic_quat |" in line for line in lines)
    rows = csv.read_text().strip().splitlines()
    assert rows[0].startswith("clip,N,method,") and len(rows) == 5


def test_bad_usage(run_clip):
    asf, amc = run_clip
    assert run_cli("evaluate", asf, check=False).returncode != 0
    assert run_cli("interpolate", asf, amc, "--method", "nope", "-o", "x", check=False).returncode != 0
    assert run_cli(check=False).returncode != 0


def test_blender_style_arguments(tmp_path, run_clip):
    """Arguments after "--" are the CLI's (blender -b --python cli.py -- ...)."""
    asf, amc = run_clip
    out = tmp_path / "b.amc"
    run_cli("--", "interpolate", asf, amc, "-N", "20", "-o", out)
    assert out.exists()
