"""The report's "All clips" table: max = the worst of the clips, p95 pooled over every sample."""

import numpy as np
from conftest import MOCAP, SAMPLES, need_shared

from mocap_interp.interp import keyframes, methods
from mocap_interp.interp.channels import Channels
from mocap_interp.interp.metrics import dropped_errors
from mocap_interp.io_asf_amc.amc import read_amc
from mocap_interp.io_asf_amc.asf import read_asf
from mocap_interp.report import document


def _clip(asf, amc):
    skeleton = read_asf(asf)
    return skeleton, Channels.from_motion(skeleton, read_amc(amc, skeleton))


def test_all_clips_max_and_p95_against_a_direct_computation():
    files = [
        (SAMPLES / "sample.asf", SAMPLES / "sample.amc"),
        (need_shared(MOCAP / "09-run.asf"), need_shared(MOCAP / "09_06-run.amc")),
    ]
    ns, ids = [5, 20], ["slerp", "linear_euler"]
    studies = []
    direct = {}
    for k, (asf, amc) in enumerate(files):
        skeleton, channels = _clip(asf, amc)
        options = document.ReportOptions(methods=ids, ns=ns, n_graph=20)
        studies.append(document.study_clip(f"c{k}", skeleton, channels, options))
        truth = channels.quaternions()
        for n in ns:
            schedule = keyframes.uniform(channels.n_frames, n)
            for m in ids:
                geo, per_frame = dropped_errors(skeleton, channels, truth, methods.run(channels, schedule, m))
                direct.setdefault((n, m), []).append((geo.ravel(), per_frame))
    rows = [r for s in studies for r in s.rows]
    summary = document.summary_rows(rows, [s.samples for s in studies])
    assert len(summary) == len(ns) * len(ids)
    for r in summary:
        parts = direct[(r["N"], r["method"])]
        geo = np.concatenate([g for g, _ in parts])
        mpjpe = np.concatenate([p for _, p in parts])
        assert np.isclose(r["geo_max_deg"], geo.max()) and np.isclose(r["mpjpe_max_cm"], mpjpe.max())
        assert np.isclose(r["geo_p95_deg"], np.percentile(geo, 95))
        assert np.isclose(r["mpjpe_p95_cm"], np.percentile(mpjpe, 95))
        assert np.isclose(
            r["mpjpe_mean_cm"], np.mean([p.mean() for _, p in parts])
        )  # each clip weighs the same
        per_clip_max = [g.max() for g, _ in parts]
        assert r["geo_max_deg"] > np.mean(per_clip_max)  # the old table's mean of maxima was below the worst


def test_default_graph_ranges_fit_short_clips():
    options, notes = document.graph_ranges({"joint": "lfemur"}, "run", 141)
    assert options["frames"] == (1, 141) and options["root_frames"] == (1, 141) and len(notes) == 2
    assert "600-800" in notes[0] and "141 frames" in notes[0] and "1-141" in notes[0]
    options, notes = document.graph_ranges({}, "walk", 700)
    assert options["frames"] == (250, 450) and options["root_frames"] == (200, 500) and len(notes) == 1
    options, notes = document.graph_ranges({"frames": (5, 9)}, "long", 3261)
    assert options["frames"] == (5, 9) and options["root_frames"] == (200, 500) and notes == []
