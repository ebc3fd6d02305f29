"""cli.py report --gaps: the Fill Gaps section on 09_06 (run, 141 frames), with and without Blender's refill.

* the figures (PNG decoded, their size; SVG) and the links of report.md;
* ``gaps.csv`` and the Markdown table against :func:`report.gap_bench.gap_rows` run here with the same
  seed (Blender's refill through the installed extension's :class:`blender.baseline.BlenderClip`);
* the gap graph's data against :func:`interp.gaps.fill` on the same whole-body gap.
"""

from __future__ import annotations

import csv
import re

import numpy as np
import pytest
from conftest import MOCAP, need_shared, run_cli
from test_report import read_png

from mocap_interp.interp import gaps as G
from mocap_interp.interp.channels import Channels
from mocap_interp.interp.kinematics import chain
from mocap_interp.io_asf_amc.amc import read_amc
from mocap_interp.io_asf_amc.asf import read_asf
from mocap_interp.report import gap_bench
from mocap_interp.report import gaps as gap_study

CLIP = "09_06-run"
LENGTHS, TRIALS, SEED = (5, 20), 3, 0
METHODS = ("slerp", "cubic_quat")  # the report's; the gap section adds pattern and auto
FILL = ["SLERP", "CUBIC_QUAT", "PATTERN", "AUTO"]
GAP_PX, CHANNEL_PX = (900, 500), (1000, 450)
FIRST, LAST = 50, 89  # the graph's 40-frame gap in the middle of 141 frames (0-based)
NUMBERS = ("mpjpe_cm", "mpjpe_p95_cm", "boundary_within_p99", "capture_within_p99", "boundary_vs_capture")


def files():
    return need_shared(MOCAP / "09-run.asf"), need_shared(MOCAP / "09_06-run.amc")


def report(out, *extra):
    asf, amc = files()
    args = ["report", asf, amc, "-N", 20, "--ns", 10, "--methods", *METHODS, "--out", out, "--no-progress"]
    r = run_cli(*args, "--gaps-bench", *LENGTHS, "--gap-trials", TRIALS, "--gap-seed", SEED, *extra)
    assert r.stdout.strip().endswith("report.md"), r.stdout + r.stderr
    return out


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    return report(tmp_path_factory.mktemp("gaps"), "--no-blender-baseline")


@pytest.fixture(scope="module")
def clip():
    asf, amc = files()
    skeleton = read_asf(asf)
    return skeleton, Channels.from_motion(skeleton, read_amc(amc, skeleton))


def csv_rows(out):
    with open(out / "gaps.csv", newline="") as f:
        return list(csv.DictReader(f))


def table(out) -> dict[str, list[str]]:
    """The clip's gap table: row label → its cells."""
    md = (out / "report.md").read_text()
    part = md.split(f"### {CLIP}: gaps", 1)[1].split("![", 1)[0]
    lines = [line for line in part.splitlines() if line.startswith("| ") and "---" not in line]
    assert lines[0] == "| method | " + " | ".join(f"{n} frames" for n in LENGTHS) + " |"
    return {c[0]: c[1:] for c in ([x.strip() for x in line.strip("|").split("|")] for line in lines[1:])}


def check_files(out):
    graphs = out / "graphs"
    for stem, size in ((f"{CLIP}_gaps", GAP_PX), (f"{CLIP}_lfemur_rx_gap40", CHANNEL_PX)):
        assert read_png(graphs / f"{stem}.png") == size, stem
        svg = (graphs / f"{stem}.svg").read_text()
        assert svg.lstrip().startswith("<?xml") and "</svg>" in svg[-100:]
    md = (out / "report.md").read_text()
    assert "## Fill Gaps: error against gap length" in md and f"frames {FIRST + 1}–{LAST + 1}" in md
    for link in re.findall(r"\]\(([^)]+)\)", md):
        assert (out / link).is_file(), link


def check_numbers(out, expected, labels):
    """gaps.csv exactly the rows of ``gap_rows``; the table their MPJPE (and ratio to Blender's)."""
    got = csv_rows(out)
    assert [(r["clip"], int(r["gap"]), r["method"]) for r in got] == [
        (e["clip"], e["gap"], e["method"]) for e in expected
    ]
    for g, e in zip(got, expected, strict=True):
        assert int(g["trials"]) == e["trials"] == TRIALS
        for c in NUMBERS:
            assert float(g[c]) == pytest.approx(e[c], rel=1e-9, abs=1e-12), (e["method"], e["gap"], c)
    cells = table(out)
    assert set(cells) == set(labels.values())
    for e in expected:
        cell = cells[labels[e["method"]]][LENGTHS.index(e["gap"])]
        number = re.match(r"\**([0-9.]+)\**(?: \(([0-9.]+)×\))?$", cell)
        assert number, cell
        assert number[1] == f"{e['mpjpe_cm']:.3f}", (e["method"], e["gap"])
        if np.isfinite(e["vs_blender"]) and e["method"] != "blender_fcurve":
            assert number[2] == f"{e['vs_blender']:.2f}"
        else:
            assert number[2] is None
    for n in LENGTHS:  # the best of each length in bold
        best = min((e for e in expected if e["gap"] == n), key=lambda e: e["mpjpe_cm"])
        assert cells[labels[best["method"]]][LENGTHS.index(n)].startswith("**")


LABELS = {"slerp": "SLERP", "cubic_quat": "Natural cubic quaternion", "pattern": "Pattern fill",
          "auto": "Auto (per gap)"}  # fmt: skip


def test_gap_section_files(plain):
    check_files(plain)
    assert "*Blender's refill*: not included" in (plain / "report.md").read_text()


def test_gap_numbers_are_gap_rows(plain, clip):
    skeleton, channels = clip
    expected = gap_bench.gap_rows([(CLIP, skeleton, channels)], FILL, LENGTHS, trials=TRIALS, seed=SEED)
    check_numbers(plain, expected, LABELS)


def check_graph(graph, channels, expected: dict):
    """The graph: lfemur rx of the capture and of each fill (``expected``: method → filled Euler channels)
    around the gap, the gap's frames marked."""
    b, c = channels.index("lfemur"), 0
    assert graph.gap == (FIRST + 1, LAST + 1) and (graph.joint, graph.axis) == ("lfemur", "x")
    assert graph.frames[0] == FIRST + 1 - 40 and graph.frames[-1] == LAST + 1 + 40
    idx = graph.frames - 1
    assert np.array_equal(graph.capture.raw, channels.euler[idx, b, c])
    assert [s.method for s in graph.results] == list(expected)
    inside = (idx >= FIRST) & (idx <= LAST)
    for s in graph.results:
        want = expected[s.method].euler[idx, b, c]
        assert np.array_equal(s.raw, want), s.method
        turns = (s.values - s.raw) / 360.0
        assert np.allclose(turns, np.round(turns), atol=1e-9)
        # a refill: the capture outside the gap, its own curve inside, joined without a jump
        assert np.abs(s.raw[~inside] - channels.euler[idx[~inside], b, c]).max() < 1e-3, s.method
        assert np.abs(s.raw[inside] - channels.euler[idx[inside], b, c]).max() > 0.5, s.method
        assert np.abs(np.diff(s.values)).max() < 10.0


def test_gap_graph_is_the_fill(clip):
    skeleton, channels = clip
    assert gap_study.graph_gap(channels.n_frames) == (FIRST, LAST)
    one = gap_study.study(CLIP, skeleton, channels, FILL, LENGTHS, trials=1, seed=SEED)
    whole = [G.Gap(n, FIRST, LAST) for n in channels.names]
    body = chain(skeleton, channels.names)
    expected = {m: G.fill(channels, whole, m, chain=body).channels for m in ("CUBIC_QUAT", "AUTO")}
    check_graph(one.graph, channels, expected)
    assert [f.method for f in one.filled["AUTO"]] == [
        f.method for f in G.fill(channels, whole, "AUTO", chain=body).filled
    ]


def test_gap_arguments_are_checked(tmp_path):
    asf, amc = files()
    cases = {
        ("--gaps-bench", "0"): "--gaps-bench 0: expected gap lengths of at least 1 frame",
        ("--gaps", "0"): "--gaps-bench 0: expected gap lengths of at least 1 frame",  # the earlier spelling
        ("--gaps-bench", "5", "--gap-trials", "0"): "--gap-trials 0: expected at least 1 gap per length",
        ("--gap-trials", "5"): "--gap-trials goes with --gaps-bench",
    }
    for bad, message in cases.items():
        r = run_cli("report", asf, amc, *bad, "--out", tmp_path, "--no-progress", check=False)
        assert r.returncode == 2 and message in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "report.md").exists()


# --- with Blender's refill ----------------------------------------------------------------------


def test_gap_section_with_blender(blender, tmp_path, clip):
    bpy, ext = blender
    out = report(tmp_path, "--blender-baseline")
    check_files(out)
    skeleton, channels = clip
    asf, amc = files()
    with ext.sub("blender.baseline").BlenderClip(asf, amc) as bc:

        def baseline(schedule):
            return bc.interpolate(channels, schedule)

        expected = gap_bench.gap_rows([(CLIP, skeleton, channels)], FILL, LENGTHS, trials=TRIALS, seed=SEED,
                                      baseline=lambda _name, s: baseline(s))  # fmt: skip
        one = gap_study.study(CLIP, skeleton, channels, FILL, LENGTHS, trials=1, seed=SEED, baseline=baseline)
        F = channels.n_frames
        keys = np.r_[0:FIRST, LAST + 1 : F]
        blender_refill = baseline(gap_bench.explicit(keys, F)).channels()
    check_numbers(out, expected, {**LABELS, "blender_fcurve": "Blender's refill (F-curves)"})
    assert "Blender's refill (dashed)" in (out / "report.md").read_text()
    whole = [G.Gap(n, FIRST, LAST) for n in channels.names]
    fills = {
        m: G.fill(channels, whole, m, chain=chain(skeleton, channels.names)).channels
        for m in ("CUBIC_QUAT", "AUTO")
    }
    check_graph(one.graph, channels, {"BLENDER_FCURVE": blender_refill, **fills})
    assert len(bpy.data.objects) == 0 and len(bpy.data.actions) == 0
