"""Key reduction in the study's outputs: ``report --reduce``, ``evaluate --reduce``, ``render --reduce``.

Every number is checked against a direct computation: the reduction
(:func:`interp.reduce.reduce`) or the uniform keys' refill written as AMC
channels, their joints by the independent FK (tests/fk_reference.py), the
error against the file's own joints on every frame.
"""

from __future__ import annotations

import csv
import importlib.util
import math

import fk_reference as ref
import numpy as np
import pytest
from conftest import MOCAP, SAMPLES, need_shared, run_cli

from mocap_interp.interp import keyframes, methods
from mocap_interp.interp import reduce as R
from mocap_interp.interp.channels import Channels
from mocap_interp.interp.error_model import AmcErrorModel
from mocap_interp.io_asf_amc.amc import read_amc
from mocap_interp.io_asf_amc.asf import read_asf
from mocap_interp.report import reduction

ASF, AMC = SAMPLES / "sample.asf", SAMPLES / "sample.amc"
BUDGETS = (0.05, 0.1)
HAS_BPY = importlib.util.find_spec("bpy") is not None


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def reference_mpjpe(asf_path, amc_path, skeleton, motion, channels: Channels) -> np.ndarray:
    """Per-frame MPJPE (cm) of ``channels`` against the AMC file, by the independent FK."""
    asf = ref.read_asf(asf_path)
    truth = ref.read_amc(amc_path, asf)
    rebuilt_motion = channels.to_motion(skeleton, motion)
    rebuilt = {name: rebuilt_motion.channels[name] for name in truth}
    _, ends_a = ref.joint_positions(asf, truth)
    _, ends_b = ref.joint_positions(asf, rebuilt)
    dist = np.stack([np.linalg.norm(ends_a[n] - ends_b[n], axis=-1) for n in ends_a], axis=1)
    return dist.mean(axis=1) * ref.metres_per_unit(asf) * 100.0


def _load(asf, amc):
    skeleton = read_asf(asf)
    motion = read_amc(amc, skeleton)
    return skeleton, motion, Channels.from_motion(skeleton, motion)


# --- cli.py report --reduce (bpy-free) -------------------------------------------------------------


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("reduce_report")
    run_cli("report", ASF, AMC, "--methods", "linear_euler", "bezier_euler", "-N", 10, "--ns", 10,
            "--reduce", *BUDGETS, "--no-blender-baseline", "--out", out, "--no-progress")  # fmt: skip
    return out


def test_report_has_the_reduction_figure_and_table(report_dir):
    for ext in ("png", "svg"):
        assert (report_dir / "graphs" / f"sample_reduction.{ext}").stat().st_size > 1000
    assert (report_dir / "graphs" / "sample_reduction.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (report_dir / "report.md").read_text()
    assert "## Key reduction against uniform keys" in md
    assert "keyframe points summed over the rotation and root location channels" in md
    assert "![MPJPE against keys kept](graphs/sample_reduction.png)" in md
    assert "*Blender Decimate*: not included" in md
    rows = read_csv(report_dir / "reduction.csv")
    methods_seen = {(float(r["budget"]), r["method"]) for r in rows}
    assert methods_seen == {
        (b, m) for b in BUDGETS for m in ("linear_euler", "bezier_euler", "reduce_poses", "reduce_curves")
    }
    for r in rows:  # every figure of the table is in report.md as printed
        assert f"| {100 * float(r['kept']):.2f} | " in md
        assert f"{float(r['mpjpe_mean_cm']):.3f}" in md


def test_report_numbers_equal_a_direct_computation(report_dir):
    skeleton, motion, channels = _load(ASF, AMC)
    model = AmcErrorModel(skeleton, channels)
    rows = {(float(r["budget"]), r["method"]): r for r in read_csv(report_dir / "reduction.csv")}
    for budget in BUDGETS:
        for mode in ("POSES", "CURVES"):
            red = R.reduce(model, mode=mode, ratio=budget)
            mpjpe = reference_mpjpe(ASF, AMC, skeleton, motion, model.to_channels(red.evaluate()))
            row = rows[(budget, f"reduce_{mode.lower()}")]
            assert int(row["keys"]) == red.n_keys
            assert float(row["kept"]) == pytest.approx(red.n_keys / (channels.n_frames * model.n_channels))
            assert abs(float(row["kept"]) - budget) < 0.01
            assert float(row["mpjpe_mean_cm"]) == pytest.approx(mpjpe.mean(), rel=1e-6)
            assert float(row["mpjpe_max_cm"]) == pytest.approx(mpjpe.max(), rel=1e-6)
        n = round(1 / budget) - 1  # keys every N + 1 frames
        schedule = keyframes.uniform(channels.n_frames, n)
        for m in ("linear_euler", "bezier_euler"):
            refill = methods.run(channels, schedule, m).channels()
            mpjpe = reference_mpjpe(ASF, AMC, skeleton, motion, refill)
            row = rows[(budget, m)]
            assert int(row["N"]) == n
            assert int(row["keys"]) == schedule.n_keys * model.n_channels
            assert float(row["mpjpe_mean_cm"]) == pytest.approx(mpjpe.mean(), rel=1e-6)
            assert float(row["mpjpe_max_cm"]) == pytest.approx(mpjpe.max(), rel=1e-6)


def test_uniform_n_matches_the_budget():
    assert [reduction.uniform_n(3000, b) for b in (0.025, 0.048, 0.091, 0.5)] == [39, 20, 10, 1]
    assert reduction.uniform_n(10, 0.01) == 8  # at most the clip's frames - 2


def test_report_refuses_a_bad_budget(tmp_path):
    r = run_cli("report", ASF, AMC, "--reduce", "1.5", "--out", tmp_path, check=False)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--reduce 1.5" in r.stderr


# --- cli.py evaluate --reduce ----------------------------------------------------------------------


def test_evaluate_reduce_rows_equal_cli_reduce_measured_independently(tmp_path):
    asf, amc = need_shared(MOCAP / "09-run.asf"), need_shared(MOCAP / "09_06-run.amc")
    table = tmp_path / "t.csv"
    r = run_cli("evaluate", asf, amc, "--methods", "slerp", "-N", 10, "--reduce", 0.048, "--csv", table,
                "--no-progress")  # fmt: skip
    rows = {(r["method"], r["N"]): r for r in read_csv(table)}
    assert set(rows) == {("slerp", "10"), ("reduce_poses", "0.048"), ("reduce_curves", "0.048")}
    assert "| reduce_poses |" in r.stdout and "| reduce_curves |" in r.stdout
    skeleton, motion, _ = _load(asf, amc)
    for mode in ("poses", "curves"):
        out = tmp_path / f"{mode}.amc"
        run_cli("reduce", asf, amc, "--ratio", 0.048, "--mode", mode, "-o", out)
        written = Channels.from_motion(skeleton, read_amc(out, skeleton))
        mpjpe = reference_mpjpe(asf, amc, skeleton, motion, written)
        row = rows[(f"reduce_{mode}", "0.048")]
        assert float(row["mpjpe_mean_cm"]) == pytest.approx(mpjpe.mean(), rel=1e-6)
        assert float(row["mpjpe_max_cm"]) == pytest.approx(mpjpe.max(), rel=1e-6)
        assert float(row["mpjpe_p95_cm"]) == pytest.approx(np.percentile(mpjpe, 95), rel=1e-6)
        assert math.isfinite(float(row["geo_mean_deg"])) and float(row["geo_max_deg"]) > 0


# --- Blender: Decimate in the report, the reduced video ---------------------------------------------


@pytest.mark.blender
@pytest.mark.skipif(not HAS_BPY, reason="needs bpy")
def test_report_runs_decimate_in_blender(tmp_path):
    run_cli("report", ASF, AMC, "--methods", "slerp", "-N", 10, "--ns", 10, "--reduce", 0.05,
            "--out", tmp_path, "--no-progress")  # fmt: skip
    rows = {r["method"]: r for r in read_csv(tmp_path / "reduction.csv")}
    dec = rows[reduction.DECIMATE]
    assert 0 < int(dec["keys"]) and abs(float(dec["kept"]) - 0.05) < 0.02
    assert 0 < float(dec["mpjpe_mean_cm"]) <= float(dec["mpjpe_max_cm"])
    md = (tmp_path / "report.md").read_text()
    assert "*Blender Decimate*: Blender" in md and "| Blender Decimate (ratio) |" in md
    ratio = float(rows["reduce_curves"]["mpjpe_mean_cm"]) / float(dec["mpjpe_mean_cm"])
    assert f"| {ratio:.3f} |" in md  # ours / Decimate in the table
