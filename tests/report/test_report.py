"""cli.py report and Blender's F-curve baseline, on the embedded sample.

* the report's files (PNG headers and pixel data decoded with struct + zlib, no PIL);
* the table: one row per method and N, finite numbers;
* the ``blender_fcurve`` row against an independent computation: keys thinned
  with ``keyframe_points.insert`` (Blender's defaults for new keys), the pose
  evaluated by the depsgraph (``scene.frame_set``), Euler → quaternion
  by the rotation mode of each pose bone (no ``read_channels``);
* the graph data (:mod:`interp.study`) against the AMC ``cli.py interpolate`` writes.
"""

from __future__ import annotations

import csv
import importlib.util
import math
import re
import struct
import zlib

import numpy as np
import pytest
from conftest import SAMPLES, run_cli

from mocap_interp.interp import keyframes, methods, rotations
from mocap_interp.interp.channels import Channels
from mocap_interp.interp.kinematics import forward_kinematics
from mocap_interp.interp.metrics import SUMMARY_COLUMNS, Summary, geodesic_degrees, joint_errors_cm
from mocap_interp.io_asf_amc.amc import read_amc
from mocap_interp.io_asf_amc.asf import read_asf
from mocap_interp.report import graphs as study

ASF, AMC = SAMPLES / "sample.asf", SAMPLES / "sample.amc"
CLIP = "sample"
N_GRAPH = 20
NS = (5, 10, 20)
FRAMES, ROOT_FRAMES = (100, 300), (50, 400)
HAS_BPY = importlib.util.find_spec("bpy") is not None
ALL = [m.lower() for m in methods.METHODS] + (["blender_fcurve"] if HAS_BPY else [])
#: PNG sizes: the figure sizes of tools/report.py (inches) × 100 dpi.
CHANNEL_PX, ERROR_PX, JOINT_PX = (1000, 450), (800, 500), (1400, 500)


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    args = ["report", ASF, AMC, "-N", N_GRAPH, "--ns", *NS, "--out", out, "--no-progress"]
    args += ["--frames", "-".join(map(str, FRAMES)), "--root-frames", "-".join(map(str, ROOT_FRAMES))]
    r = run_cli(*args)
    assert r.stdout.strip().endswith("report.md"), r.stdout + r.stderr
    return out


@pytest.fixture(scope="module")
def rows(report_dir):
    with open(report_dir / "report.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def clip():
    skeleton = read_asf(ASF)
    motion = read_amc(AMC, skeleton)
    return skeleton, motion, Channels.from_motion(skeleton, motion)


# --- files ------------------------------------------------------------------------------------


def read_png(path):
    """``(width, height)`` from IHDR, after checking every chunk's CRC and inflating the pixel data."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, chunks = 8, {}
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length : pos + 12 + length])
        assert zlib.crc32(kind + body) == crc, f"{path.name}: bad CRC in {kind}"
        chunks.setdefault(kind, []).append(body)
        pos += 12 + length
    width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", chunks[b"IHDR"][0])
    channels = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}[colour]
    assert depth == 8 and interlace == 0
    pixels = zlib.decompress(b"".join(chunks[b"IDAT"]))
    assert len(pixels) == height * (1 + width * channels), path.name
    assert b"IEND" in chunks
    return width, height


def expected_graphs():
    jx, rz = "lfemur_rx", "root_rz"
    return {
        f"{CLIP}_{jx}_linear_euler_vs_bezier_euler_N{N_GRAPH}": CHANNEL_PX,
        f"{CLIP}_{jx}_slerp_vs_bezier_slerp_N{N_GRAPH}": CHANNEL_PX,
        f"{CLIP}_{rz}_linear_euler_vs_slerp_N{N_GRAPH}": CHANNEL_PX,
        f"{CLIP}_{rz}_bezier_euler_vs_bezier_slerp_N{N_GRAPH}": CHANNEL_PX,
        f"{CLIP}_mpjpe_vs_N": ERROR_PX,
        f"{CLIP}_joint_errors_N{N_GRAPH}": JOINT_PX,
    }


def test_report_files_exist_and_pngs_decode(report_dir):
    assert (report_dir / "report.md").stat().st_size > 0
    for stem, size in expected_graphs().items():
        png, svg = report_dir / "graphs" / f"{stem}.png", report_dir / "graphs" / f"{stem}.svg"
        assert read_png(png) == size, stem
        assert svg.read_text().lstrip().startswith("<?xml") and "</svg>" in svg.read_text()[-100:]


def test_report_links_resolve(report_dir):
    text = (report_dir / "report.md").read_text()
    links = re.findall(r"\]\(([^)]+)\)", text)
    assert len(links) >= 2 * len(expected_graphs()) + 1
    for link in links:
        assert (report_dir / link).is_file(), link


# --- the table --------------------------------------------------------------------------------


def test_table_has_one_row_per_method_and_n(rows, report_dir):
    assert sorted((r["method"], int(r["N"])) for r in rows) == sorted((m, n) for m in ALL for n in NS)
    for r in rows:
        assert r["clip"] == CLIP
        for col in SUMMARY_COLUMNS:
            assert math.isfinite(float(r[col])) and float(r[col]) >= 0, (r["method"], r["N"], col)
        assert float(r["geo_mean_deg"]) <= float(r["geo_p95_deg"]) + 1e-9 <= float(r["geo_max_deg"]) + 2e-9
    md = (report_dir / "report.md").read_text()
    table = [line for line in md.splitlines() if line.startswith(f"| {CLIP} |")]
    assert len(table) == len(ALL) * len(NS)
    for n in NS:  # exactly one method in bold per (clip, N)
        assert sum(line.split("|")[3].strip().startswith("**") for line in table if f"| {n} |" in line) == 1


def test_rows_match_the_library(rows, clip):
    from mocap_interp.interp.metrics import Evaluator

    skeleton, _motion, channels = clip
    evaluator = Evaluator(skeleton, channels)
    for r in rows:
        if r["method"] == "blender_fcurve" or int(r["N"]) != 10:
            continue
        e = evaluator.evaluate(keyframes.uniform(channels.n_frames, 10), r["method"])
        assert float(r["mpjpe_mean_cm"]) == pytest.approx(e.mpjpe.mean, rel=1e-12)
        assert float(r["geo_p95_deg"]) == pytest.approx(e.geodesic.p95, rel=1e-12)


# --- the graph data ---------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["linear_euler", "bezier_euler", "slerp", "bezier_slerp", "cubic_quat"])
def test_graph_data_is_what_cli_interpolate_writes(tmp_path, clip, method):
    skeleton, _motion, channels = clip
    out = tmp_path / f"{method}.amc"
    run_cli("interpolate", ASF, AMC, "--method", method, "-N", N_GRAPH, "-o", out, "--digits", "0")
    written = Channels.from_motion(skeleton, read_amc(out, skeleton))
    schedule = keyframes.uniform(channels.n_frames, N_GRAPH)  # cli interpolate's default: last frame a key
    result = methods.run(channels, schedule, method)
    for joint, axis, frames in (("lfemur", "x", FRAMES), ("root", "z", ROOT_FRAMES), ("rwrist", "y", None)):
        g = study.channel_graph(CLIP, channels, {method.upper(): result}, schedule, joint, axis, frames)
        b, c = channels.index(joint), study.AXES[axis]
        idx = g.frames - 1
        s = g.series(method)
        # what is plotted is the AMC cli.py interpolate writes, up to whole turns (and, for
        # quaternion methods, the other Euler triple of the same rotation)
        assert np.array_equal(s.raw, written.euler[idx, b, c])
        assert np.array_equal(g.capture.raw, channels.euler[idx, b, c])
        order = channels.orders[b]
        plotted = rotations.euler_to_quat(np.radians(s.euler), order)
        cli_rot = rotations.euler_to_quat(np.radians(written.euler[idx, b]), order)
        assert geodesic_degrees(plotted, cli_rot).max() < 1e-8
        if methods.get_method(method).rotation == "euler":
            turns = (s.values - s.raw) / 360.0
            assert np.allclose(turns, np.round(turns), atol=1e-9)
        # unwrapped: no false jumps; keys on the capture
        assert np.abs(np.diff(s.values)).max() < 90.0
        assert np.abs(np.diff(g.capture.values)).max() < 90.0
        at_keys = np.isin(g.frames, g.key_frames)
        assert np.allclose(s.values[at_keys], g.key_values, atol=1e-9)
        assert np.array_equal(g.key_frames - 1, schedule.keys[np.isin(schedule.keys, idx)])


def test_unwrap_and_track_euler_follow_the_capture():
    raw = np.array([170.0, 178.0, -176.0, -170.0, 190.0, 200.0])  # a wrapped file channel
    assert np.allclose(study.unwrap_degrees(raw), [170, 178, 184, 190, 190, 200])
    assert np.allclose(
        study.unwrap_degrees(raw, reference=[-190.0]), np.array([170, 178, 184, 190, 190, 200]) - 360
    )
    # a root spinning about z through ±180°, seen as quaternions: tracked along the capture, no jumps
    t = np.linspace(0.0, 1.0, 50)
    euler = np.stack([10 * np.sin(6 * t), 20 * np.cos(5 * t), 150 + 120 * t], axis=-1)
    q = rotations.euler_to_quat(np.radians(euler), "XYZ")
    got = study.track_euler(q, "XYZ", np.ones(3, bool), euler)
    assert np.allclose(got, euler, atol=1e-9)


def test_study_graphs_are_the_four_pairs(clip):
    _skeleton, _motion, channels = clip
    schedule = keyframes.uniform(channels.n_frames, N_GRAPH)
    results = {
        m: methods.run(channels, schedule, m)
        for m in ("LINEAR_EULER", "BEZIER_EULER", "SLERP", "BEZIER_SLERP")
    }
    graphs = study.study_graphs(CLIP, channels, results, schedule, frames=FRAMES, root_frames=ROOT_FRAMES)
    assert [(g.joint, g.axis, [s.method for s in g.results]) for g in graphs] == [
        ("lfemur", "x", ["LINEAR_EULER", "BEZIER_EULER"]),
        ("lfemur", "x", ["SLERP", "BEZIER_SLERP"]),
        ("root", "z", ["LINEAR_EULER", "SLERP"]),
        ("root", "z", ["BEZIER_EULER", "BEZIER_SLERP"]),
    ]
    assert graphs[0].frames[0] == FRAMES[0] and graphs[0].frames[-1] == FRAMES[1]
    # a range past the clip is clipped to it
    late = study.channel_graph(CLIP, channels, {}, schedule, "root", "z", (400, 9999))
    assert late.frames[0] == 400 and late.frames[-1] == channels.n_frames


# --- Blender's baseline -----------------------------------------------------------------------


def independent_baseline(bpy, ext, channels, schedule):
    """Errors of Blender's F-curves on ``schedule``'s keys, computed without the add-on's baseline code."""
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    files = [{"name": ASF.name}, {"name": AMC.name}]
    result = bpy.ops.import_anim.asf(
        filepath=str(ASF), files=files, directory=str(SAMPLES), rotate_mode="NATIVE"
    )
    assert result == {"FINISHED"}
    obj = bpy.context.view_layer.objects.active
    curves = ext.sub("blender.compat").fcurves(obj.animation_data.action)
    keys = schedule.keys + 1.0  # scene frame = AMC frame
    for fc in curves:
        values = [fc.evaluate(k) for k in keys]
        fc.keyframe_points.clear()
        for k, v in zip(keys, values, strict=True):
            fc.keyframe_points.insert(k, v)  # Blender's defaults for new keys
        point = fc.keyframe_points[1]
        assert (point.interpolation, point.handle_left_type, point.handle_right_type) == (
            "BEZIER",
            "AUTO_CLAMPED",
            "AUTO_CLAMPED",
        )
    frames_of = ext.sub("blender.armature").joint_frames(obj)
    names = frames_of.names
    assert names == channels.names
    bone_euler = np.zeros((channels.n_frames, len(names), 3))
    location = np.zeros((channels.n_frames, 3))
    scene = bpy.context.scene
    for f in range(channels.n_frames):
        scene.frame_set(f + 1)  # the depsgraph evaluates the action
        for b, name in enumerate(names):
            pb = obj.pose.bones[name]
            bone_euler[f, b] = pb.rotation_euler  # float32 as stored: convert in float64 below
        location[f] = obj.pose.bones["root"].location
    bone_q = np.zeros((channels.n_frames, len(names), 4))
    for b, name in enumerate(names):
        bone_q[:, b] = rotations.euler_to_quat(bone_euler[:, b], obj.pose.bones[name].rotation_mode)
    joint_q = frames_of.to_joint(bone_q)
    translation = frames_of.root_translation(location)
    d = schedule.dropped
    rotating = channels.dof_mask.any(axis=1)
    truth_q = channels.quaternions()[d][:, rotating]
    geodesic = Summary.of(geodesic_degrees(truth_q, joint_q[d][:, rotating]))
    skeleton = read_asf(ASF)
    truth_p = forward_kinematics(skeleton, channels)[d]
    got_p = forward_kinematics(skeleton, channels, rotations_q=joint_q[d], translation=translation[d])
    mpjpe = Summary.of(joint_errors_cm(truth_p, got_p, skeleton).mean(axis=1))
    return geodesic, mpjpe


@pytest.mark.parametrize("n", [5, 20])
def test_blender_row_equals_the_evaluated_fcurves(blender, rows, clip, n):
    bpy, ext = blender
    _skeleton, _motion, channels = clip
    schedule = keyframes.uniform(channels.n_frames, n)
    geodesic, mpjpe = independent_baseline(bpy, ext, channels, schedule)
    row = next(r for r in rows if r["method"] == "blender_fcurve" and int(r["N"]) == n)
    got = [float(row[c]) for c in ("geo_mean_deg", "geo_p95_deg", "geo_max_deg")]
    assert got == pytest.approx([geodesic.mean, geodesic.p95, geodesic.max], rel=1e-7, abs=1e-9)
    got = [float(row[c]) for c in ("mpjpe_mean_cm", "mpjpe_p95_cm", "mpjpe_max_cm")]
    assert got == pytest.approx([mpjpe.mean, mpjpe.p95, mpjpe.max], rel=1e-7, abs=1e-9)
    # a real baseline: not one of the numpy methods
    others = [float(r["mpjpe_mean_cm"]) for r in rows if int(r["N"]) == n and r["method"] != "blender_fcurve"]
    assert min(abs(v - mpjpe.mean) for v in others) > 1e-3


def test_installed_baseline_module(blender, clip):
    """The extension's own module (from the zip) gives the same curves; the clip leaves nothing behind."""
    bpy, ext = blender
    baseline = ext.sub("blender.baseline")
    _skeleton, _motion, channels = clip
    schedule = keyframes.uniform(channels.n_frames, N_GRAPH)
    with baseline.BlenderClip(ASF, AMC) as bc:
        result = bc.interpolate(channels, schedule)
        n_actions = len(bpy.data.actions)
        assert result.method == baseline.METHOD
        assert np.array_equal(result.channels().euler[~schedule.dropped], channels.euler[~schedule.dropped])
        again = bc.interpolate(channels, schedule)  # the source action is left whole
        assert np.array_equal(again.channels().euler, result.channels().euler)
        assert len(bpy.data.actions) == n_actions
    assert len(bpy.data.objects) == 0 and len(bpy.data.actions) == 0 and len(bpy.data.armatures) == 0


@pytest.mark.skipif(not HAS_BPY, reason="bpy not installed")
def test_evaluate_blender_baseline_row():
    r = run_cli("evaluate", ASF, AMC, "--methods", "slerp", "-N", 10, "--blender-baseline", "--no-progress")
    lines = [line for line in r.stdout.splitlines() if line.startswith(f"| {CLIP} |")]
    assert [line.split("|")[3].strip() for line in lines] == ["slerp", "blender_fcurve"]
