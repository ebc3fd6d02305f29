"""cli.py reduce as a user runs it (subprocess, plain python)."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from conftest import MOCAP, need_shared, repeated_amc, run_cli

from mocap_interp.interp import bezier
from mocap_interp.interp.channels import Channels
from mocap_interp.interp.error_model import AmcErrorModel
from mocap_interp.io_asf_amc.amc import read_amc
from mocap_interp.io_asf_amc.asf import read_asf


@pytest.fixture
def run_clip():
    return need_shared(MOCAP / "09-run.asf"), need_shared(MOCAP / "09_06-run.amc")


@pytest.mark.parametrize("mode", ["poses", "curves"])
@pytest.mark.parametrize("handles", ["aligned", "free"])
def test_reduce_writes_the_dense_curves_and_their_keys(tmp_path, run_clip, mode, handles):
    asf, amc = run_clip
    out, keys_out = tmp_path / "out.amc", tmp_path / "keys.json"
    r = run_cli("reduce", asf, amc, "--ratio", 0.048, "--mode", mode, "--handles", handles, "-o", out,
                "--keys-out", keys_out)  # fmt: skip
    assert r.returncode == 0, r.stderr
    line = r.stderr.strip()
    assert re.fullmatch(
        rf"{mode.upper()}: \d+ keys .*\([\d.]+ %\); MPJPE [\d.]+ cm, max [\d.]+ cm vs source", line
    )
    skeleton = read_asf(asf)
    source = read_amc(amc, skeleton)
    written = read_amc(out, skeleton)
    assert np.array_equal(written.frame_numbers, source.frame_numbers)
    doc = json.loads(keys_out.read_text())
    assert doc["mode"] == mode.upper() and doc["handles"] == handles.upper()
    model = AmcErrorModel(skeleton, Channels.from_motion(skeleton, written))
    frames = np.asarray(source.frame_numbers, dtype=np.float64)  # keys carry AMC frame numbers
    assert [c["name"] for c in doc["channels"]] == model.names
    assert sum(len(c["co"]) for c in doc["channels"]) == doc["n_keys"]
    for c, channel in enumerate(doc["channels"]):
        assert channel["co"][0][0] == frames[0] and channel["co"][-1][0] == frames[-1]
        curve = bezier.evaluate(channel["co"], channel["handle_left"], channel["handle_right"], frames)
        np.testing.assert_allclose(model.values[:, c], curve, rtol=1e-8, atol=1e-7)
    if mode == "poses":  # one set of pose frames; a flat (constant) channel keyed at its two ends only
        sets = {tuple(k[0] for k in ch["co"]) for ch in doc["channels"]}
        poses = max(sets, key=len)
        assert sets <= {poses, (frames[0], frames[-1])} and len(poses) > 2
        for c, channel in enumerate(doc["channels"]):
            if len(channel["co"]) == 2:
                assert np.ptp(model.values[:, c]) <= 1e-6 * max(1.0, np.abs(model.values[:, c]).max())


def test_reduce_tolerance(tmp_path, run_clip):
    asf, amc = run_clip
    r = run_cli("reduce", asf, amc, "--tolerance-cm", 0.5, "--mode", "curves", "-o", tmp_path / "o.amc")
    assert r.returncode == 0, r.stderr
    worst = float(re.search(r"max ([\d.]+) cm", r.stderr).group(1))
    assert worst <= 0.5


@pytest.mark.parametrize(
    "options, message",
    [
        (["--ratio", "0"], "--ratio must be in (0, 1) (the fraction of the frames kept as keys), not 0"),
        (["--ratio", "1.5"], "--ratio must be in (0, 1) (the fraction of the frames kept as keys), not 1.5"),
        (["--ratio", "2"], "--ratio must be in (0, 1) (the fraction of the frames kept as keys), not 2"),
        (
            ["--ratio", "1e-300"],
            "--ratio 1e-300 keeps 0 of the 8742 keyframe points (62 channels × 141 frames), "
            "fewer than 2 keys per channel; expected at least 0.0142",
        ),
        (["--tolerance-cm", "-1"], "--tolerance-cm must be > 0, not -1"),
        (["--tolerance-deg", "0"], "--tolerance-deg must be > 0, not 0"),
        (["--count", "10"], "--count must be in [124, 8742] keyframe points"),
    ],
)
def test_bad_arguments_are_one_line(tmp_path, run_clip, options, message):
    asf, amc = run_clip
    out = tmp_path / "o.amc"
    r = run_cli("reduce", asf, amc, *options, "-o", out, check=False)
    assert r.returncode == 2
    assert r.stderr.strip().startswith(f"cli.py reduce: error: {message}")
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_refuses_to_write_over_an_input(tmp_path, run_clip):
    asf, amc = run_clip
    copy = tmp_path / "m.amc"
    copy.write_bytes(amc.read_bytes())
    before = copy.read_bytes()
    r = run_cli("reduce", asf, copy, "--ratio", 0.05, "-o", copy, check=False)
    assert r.returncode == 2 and "is the input" in r.stderr and "Traceback" not in r.stderr
    assert copy.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["m.amc"]  # no temporary left behind


def test_fewer_than_three_frames(tmp_path, run_clip):
    asf, amc = run_clip
    text = amc.read_text()
    short = tmp_path / "short.amc"
    short.write_text(text[: re.search(r"^3\s*$", text, re.M).start()])
    r = run_cli("reduce", asf, short, "--ratio", 0.5, "-o", tmp_path / "o.amc", check=False)
    assert r.returncode == 2
    assert r.stderr.strip() == f"cli.py reduce: error: {short}: key reduction needs at least 3 frames, not 2"


def test_missing_output_folder_is_one_line(tmp_path, run_clip):
    asf, amc = run_clip
    out = tmp_path / "no" / "such" / "o.amc"
    r = run_cli("reduce", asf, amc, "--ratio", 0.05, "-o", out, check=False)
    assert r.returncode == 2
    assert r.stderr.strip() == (
        f"cli.py reduce: error: {out}: the folder {out.parent} does not exist; expected an existing folder"
    )


def test_a_long_clip_is_reduced_window_by_window(tmp_path):
    """135_06 twice over (more frames than a window): every frame written, the budget kept, the keys
    the curves written, one key at the join of the two windows on the capture's values."""
    from mocap_interp.interp import reduce as reduction

    asf, amc = need_shared(MOCAP / "135-martialArts.asf"), need_shared(MOCAP / "135_06-martialArts.amc")
    long = repeated_amc(amc, tmp_path / "long.amc", 2)
    n = read_amc(amc, read_asf(asf)).n_frames
    out, keys_out = tmp_path / "out.amc", tmp_path / "keys.json"
    r = run_cli("reduce", asf, long, "--ratio", 0.048, "-o", out, "--keys-out", keys_out)
    assert r.returncode == 0, r.stderr
    skeleton = read_asf(asf)
    source = AmcErrorModel(skeleton, Channels.from_motion(skeleton, read_amc(long, skeleton)))
    written = AmcErrorModel(skeleton, Channels.from_motion(skeleton, read_amc(out, skeleton)))
    n_frames, n_ch = source.values.shape
    assert n_frames == 2 * n > reduction.WINDOW and written.values.shape == source.values.shape
    doc = json.loads(keys_out.read_text())
    assert doc["n_keys"] <= round(0.048 * n_frames * n_ch)
    frames = np.arange(1.0, n_frames + 1)
    join = reduction.window_bounds(n_frames, reduction.WINDOW)[1]
    for c, channel in enumerate(doc["channels"]):
        curve = bezier.evaluate(channel["co"], channel["handle_left"], channel["handle_right"], frames)
        np.testing.assert_allclose(written.values[:, c], curve, rtol=1e-8, atol=1e-7)
        co = np.asarray(channel["co"])
        if len(co) > 2:  # a moving channel: keyed at the join, on the capture's value
            assert co[np.searchsorted(co[:, 0], join + 1), 1] == source.values[join, c]
