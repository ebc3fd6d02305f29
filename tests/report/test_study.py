"""cli.py study: the database study on real clips copied into tmp_path (the four CMU clips, the embedded
sample, one corrupt clip), through the process pool, a real Dask LocalCluster, a SIGKILL and a worker crash.

Every row is checked against ``cli.py evaluate`` on the same clip (numbers, not text).
"""

from __future__ import annotations

import csv
import io
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import fk_reference as ref
import numpy as np
import pytest
from conftest import CMU_CLIPS, MOCAP, ROOT, SAMPLES, need_distributed, need_shared
from conftest import run_cli as cli

from mocap_interp.console import ProgressBar
from mocap_interp.interp.metrics import SUMMARY_COLUMNS
from mocap_interp.study import clips as clip_files
from mocap_interp.study import document as study_document
from mocap_interp.study.results import clip_key, read_rows
from mocap_interp.study.runner import run_study
from mocap_interp.study.task import StudyOptions, study_clip

METHODS = ("slerp", "cubic_quat")
NS = (10, 40)
OPTIONS = ["--methods", *METHODS, "-N", *map(str, NS)]
CORRUPT = "09_07-run"  # 09_06 with one number of line 100 made unreadable
GOOD = [amc[:-4] for _, amc, _ in CMU_CLIPS] + ["sample"]
FRAMES = {amc[:-4]: frames for _, amc, frames in CMU_CLIPS}
INDEX = "\n".join(
    [
        "CMU mocap index (made by the test)",
        "",
        "07_05\twalk",
        "09_06\trun/jog",
        "09_07\trun/jog",
        "131_04\tdance - Charleston",
        "135_06\tmartial arts - punches, kicks",
    ]
)


def make_database(folder: Path, *, with_martial_arts: bool = True) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for asf, amc, _ in CMU_CLIPS:
        if with_martial_arts or not amc.startswith("135"):
            shutil.copy(need_shared(MOCAP / asf), folder / asf)
            shutil.copy(need_shared(MOCAP / amc), folder / amc)
    shutil.copy(SAMPLES / "sample.asf", folder / "sample.asf")
    shutil.copy(SAMPLES / "sample.amc", folder / "sample.amc")
    lines = (MOCAP / "09_06-run.amc").read_text().splitlines(keepends=True)
    bone, *values = lines[99].split()
    lines[99] = " ".join([bone, "1.2.3x", *values[1:]]) + "\n"
    (folder / f"{CORRUPT}.amc").write_text("".join(lines))
    return folder


@pytest.fixture(scope="module")
def database(tmp_path_factory):
    return make_database(tmp_path_factory.mktemp("db"))


def numbers(rows) -> dict[tuple, tuple]:
    """(clip, N, method) → the six error figures; each key at most once."""
    out = {}
    for r in rows:
        key = (r["clip"], int(r["N"]), r["method"])
        assert key not in out, f"duplicate row {key}"
        out[key] = tuple(float(r[c]) for c in SUMMARY_COLUMNS)
    return out


@pytest.fixture(scope="module")
def evaluated(database):
    """``cli.py evaluate`` on every good clip: the reference figures."""
    pairs = []
    for name in GOOD:
        amc = database / f"{name}.amc"
        pairs += [clip_files.skeleton_for(amc), amc]
    out = database.parent / "evaluate.csv"
    cli("evaluate", *pairs, *OPTIONS, "--csv", out, "--no-progress")
    with open(out, newline="") as f:
        reference = numbers(csv.DictReader(f))
    assert len(reference) == len(GOOD) * len(METHODS) * len(NS)
    return reference


@pytest.fixture(scope="module")
def pool_run(database, tmp_path_factory):
    """The whole folder through the process pool (2 workers), with a CMU index."""
    out = tmp_path_factory.mktemp("pool") / "results"
    index = out.parent / "cmu-mocap-index.txt"
    index.write_text(INDEX)
    r = cli("study", database, *OPTIONS, "--out", out, "--workers", 2, "--index", index, "--no-progress")
    return out, r


def test_pool_rows_equal_evaluate(pool_run, evaluated):
    out, r = pool_run
    rows = read_rows(out / "study.csv")
    assert numbers(rows) == evaluated  # every (clip, N, method) once, the same numbers
    for row in rows:
        if row["clip"] in FRAMES:
            assert row["frames"] == FRAMES[row["clip"]]
            assert row["subject"] == row["clip"].split("_")[0]
        assert row["fps"] == 120.0
        assert row["seconds"] > 0
    assert f"{len(GOOD) + 1} clip(s): {len(GOOD)} studied, 0 already done, 1 failed" in r.stderr


def test_corrupt_clip_is_one_failure_row_with_file_and_line(pool_run, database):
    out, _ = pool_run
    with open(out / "failures.csv", newline="") as f:
        failures = list(csv.DictReader(f))
    assert [f["clip"] for f in failures] == [CORRUPT]
    error = failures[0]["error"]
    assert error.startswith(f"{database / CORRUPT}.amc, line 100: "), error
    assert "1.2.3x" in error and "\n" not in error
    assert failures[0]["asf"] == str(database / "09-run.asf")


def test_study_md_has_the_graphs_and_the_categories(pool_run):
    out, _ = pool_run
    md = (out / "study.md").read_text()
    for png in ("graphs/error_vs_N.png", "graphs/winners.png"):
        assert f"({png})" in md
        assert (out / png).stat().st_size > 10_000
    assert "## By category (CMU index)" in md
    for category in ("walk", "run/jog", "dance", "martial arts", "not in the index"):
        assert f"| {category} |" in md
    assert f"| {CORRUPT} | " in md  # the failure listed


def test_dask_local_cluster_gives_the_same_rows(pool_run, database, tmp_path):
    need_distributed()
    out = tmp_path / "results"
    files = [database / "07_*.amc", database / "09_*.amc", database / "131_*.amc", database / "sample.amc"]
    r = cli("study", *files, *OPTIONS, "--out", out, "--scheduler", "local", "--workers", 2, "--no-progress")
    assert "5 clip(s): 4 studied, 0 already done, 1 failed" in r.stderr
    pool = {
        k: v for k, v in numbers(read_rows(pool_run[0] / "study.csv")).items() if not k[0].startswith("135")
    }
    assert numbers(read_rows(out / "study.csv")) == pool
    assert (out / "failures.csv").read_text() == (pool_run[0] / "failures.csv").read_text()


def test_killed_run_resumes_with_every_row_once(database, evaluated, tmp_path):
    out = tmp_path / "results"
    command = [sys.executable, str(ROOT / "cli.py"), "study", str(database), *OPTIONS, "--out", str(out)]
    process = subprocess.Popen(
        [*command, "--workers", "1", "--no-progress"],
        cwd=ROOT.parent,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its pool's worker in the same process group, killed with it
    )
    rows_dir = out / "rows"
    deadline = time.monotonic() + 120
    try:
        while not (rows_dir.is_dir() and any(rows_dir.glob("*.csv"))):
            assert process.poll() is None, "the study ended before any clip's rows were written"
            assert time.monotonic() < deadline
            time.sleep(0.01)
    finally:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()
    done_before = len(list(rows_dir.glob("*.csv")))
    assert 1 <= done_before < len(GOOD)  # killed mid-run
    assert not (out / "study.csv").exists()
    r = cli(*command[2:], "--workers", 2, "--no-progress")
    assert f"{len(GOOD) - done_before} studied, {done_before} already done, 1 failed" in r.stderr
    assert numbers(read_rows(out / "study.csv")) == evaluated
    assert sorted(p.name for p in rows_dir.iterdir() if not p.name.endswith(".csv")) == []  # no temp files


def crash_on_09_06(task):
    """The study's task, except that the process studying 09_06 dies (a real crash: os._exit)."""
    if task.name.startswith("09_06"):
        os._exit(3)
    return study_clip(task)


def test_worker_crash_is_one_failure_and_the_others_finish(tmp_path, evaluated):
    database = make_database(tmp_path / "db", with_martial_arts=False)
    options = StudyOptions(METHODS, NS)
    run = run_study(
        [database], options, tmp_path / "results", workers=2, task_fn=crash_on_09_06, progress=False
    )
    errors = {f["clip"]: f["error"] for f in run.failures}
    assert errors.keys() == {"09_06-run", CORRUPT}
    assert errors["09_06-run"] == "worker process died (exit code 3)"
    assert "line 100" in errors[CORRUPT]
    expected = {k: v for k, v in evaluated.items() if k[0] not in ("09_06-run", "135_06-martialArts")}
    assert numbers(run.rows) == expected
    assert numbers(read_rows(tmp_path / "results" / "study.csv")) == expected


def test_dask_worker_crash_is_one_failure_and_the_others_finish(tmp_path, evaluated):
    need_distributed()
    import cloudpickle
    import dask

    database = tmp_path / "db"
    database.mkdir()
    for name in ("07-walk.asf", "07_05-walk.amc", "09-run.asf", "09_06-run.amc"):
        shutil.copy(need_shared(MOCAP / name), database)
    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the crashing task, to the workers
    try:
        with dask.config.set({"distributed.scheduler.allowed-failures": 0}):  # the first death is final
            run = run_study(
                [database],
                StudyOptions(METHODS, NS),
                tmp_path / "results",
                scheduler="local",
                workers=2,
                task_fn=crash_on_09_06,
                progress=False,
            )
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert [f["clip"] for f in run.failures] == ["09_06-run"]
    assert run.failures[0]["error"].startswith("KilledWorker: ")
    assert numbers(run.rows) == {k: v for k, v in evaluated.items() if k[0] == "07_05-walk"}


def test_scheduler_without_dask_is_a_one_line_error(tmp_path, database):
    blocker = tmp_path / "no_dask" / "distributed"
    blocker.mkdir(parents=True)
    (blocker / "__init__.py").write_text("raise ImportError('distributed is not installed (test)')\n")
    env = {**os.environ, "PYTHONPATH": str(blocker.parent)}
    files = [database / "09_06-run.amc"]
    r = cli("study", *files, *OPTIONS, "--out", tmp_path / "r", "--scheduler", "local", check=False, env=env)
    assert r.returncode == 2
    assert r.stderr.strip() == (
        "cli.py study: error: --scheduler needs Dask distributed: pip install -r requirements/study.txt"
    )
    r = cli("study", *files, "--out", tmp_path / "r", "--scheduler", "http://x", check=False)
    assert r.returncode == 2 and r.stderr.strip().splitlines() == [
        "cli.py study: error: --scheduler 'http://x': expected local or tcp://HOST:PORT"
    ]
    r = cli("study", tmp_path / "nothing-*.amc", "--out", tmp_path / "r", check=False)
    assert r.returncode == 2
    assert r.stderr.strip() == f"cli.py study: error: {tmp_path / 'nothing-*.amc'}: no .amc file here"
    missing = tmp_path / "missing.txt"
    refusals = {"--asf": f"--asf {missing}: no such file",
                "--index": f"--index {missing}: cannot read file: No such file or directory"}  # fmt: skip
    for option, message in refusals.items():
        r = cli("study", *files, "--out", tmp_path / "r", option, missing, check=False)
        assert r.returncode == 2
        assert r.stderr.strip() == f"cli.py study: error: {message}"


def test_parquet_with_pyarrow_or_a_clear_error(tmp_path, database):
    files = [database / "09_06-run.amc"]
    r = cli(
        "study", *files, "--methods", "slerp", "-N", 10, "--out", tmp_path / "r", "--parquet", check=False
    )
    try:
        import pyarrow.parquet as pq
    except ImportError:
        assert r.returncode == 2
        assert r.stderr.strip().startswith("cli.py study: error: --parquet needs pyarrow")
        return
    assert r.returncode == 0
    table = pq.read_table(tmp_path / "r" / "study.parquet").to_pylist()
    assert numbers(table) == numbers(read_rows(tmp_path / "r" / "study.csv"))


def test_reduce_rows_are_cli_reduce_measured_by_the_independent_fk(tmp_path):
    asf, amc = need_shared(MOCAP / "09-run.asf"), need_shared(MOCAP / "09_06-run.amc")
    folder = tmp_path / "db"
    folder.mkdir()
    shutil.copy(asf, folder)
    shutil.copy(amc, folder)
    cli(
        "study",
        folder,
        "--methods",
        "slerp",
        "-N",
        20,
        "--reduce",
        0.048,
        "--out",
        tmp_path / "r",
        "--no-progress",
    )
    rows = read_rows(tmp_path / "r" / "reduction.csv")
    assert [(r["clip"], r["mode"], r["budget"]) for r in rows] == [
        ("09_06-run", "poses", 0.048),
        ("09_06-run", "curves", 0.048),
    ]
    truth_asf = ref.read_asf(asf)
    _, truth = ref.joint_positions(truth_asf, ref.read_amc(amc, truth_asf))
    for row in rows:
        out = tmp_path / f"{row['mode']}.amc"
        r = cli("reduce", asf, amc, "--ratio", 0.048, "--mode", row["mode"], "-o", out)
        assert f"({100 * row['key_ratio']:.1f} %)" in r.stderr
        _, rebuilt = ref.joint_positions(truth_asf, ref.read_amc(out, truth_asf))
        cm = ref.metres_per_unit(truth_asf) * 100.0
        per_frame = np.stack([np.linalg.norm(truth[n] - rebuilt[n], axis=-1) for n in truth], 1).mean(1) * cm
        expected = [per_frame.mean(), np.percentile(per_frame, 95), per_frame.max()]
        got = [row["mpjpe_mean_cm"], row["mpjpe_p95_cm"], row["mpjpe_max_cm"]]
        np.testing.assert_allclose(got, expected, rtol=1e-6)  # the AMC holds 10 digits
        assert 0.04 < row["key_ratio"] < 0.056 and row["frames"] == 141
    md = (tmp_path / "r" / "study.md").read_text()
    assert "## Key reduction" in md and (tmp_path / "r" / "graphs" / "reduction.png").is_file()


GAP_SCORES = ("mpjpe_cm", "mpjpe_p95_cm", "boundary_within_p99", "capture_within_p99", "boundary_vs_capture")


def test_gap_bench_rows_are_evaluate_gaps_bench_per_clip(tmp_path):
    """``--gaps-bench`` on two clips: per clip the rows of ``cli.py evaluate --gaps-bench`` (the study's
    methods, pattern fill and auto; the same seed), finite; a rerun finds both done and keeps them."""
    folder = tmp_path / "db"
    folder.mkdir()
    clips = [("09-run.asf", "09_06-run.amc"), ("07-walk.asf", "07_05-walk.amc")]
    for asf, amc in clips:
        shutil.copy(need_shared(MOCAP / asf), folder)
        shutil.copy(need_shared(MOCAP / amc), folder)
    out = tmp_path / "r"
    bench = ["--gaps-bench", 5, 30, "--gap-trials", 3, "--gap-seed", 7]
    command = ["study", folder, "--methods", *METHODS, "-N", 10, *bench, "--out", out, "--no-progress"]
    r = cli(*command)
    assert "2 clip(s): 2 studied, 0 already done, 0 failed" in r.stderr
    rows = read_rows(out / "gaps.csv")
    methods = [*METHODS, "pattern", "auto"]
    assert [(r["clip"], r["gap"], r["method"]) for r in rows] == [
        (amc[:-4], gap, m) for _, amc in sorted(clips, key=lambda c: c[1]) for gap in (5, 30) for m in methods
    ]
    for row in rows:
        assert row["trials"] == 3 and row["fps"] == 120.0 and row["subject"] == row["clip"].split("_")[0]
        assert all(np.isfinite(row[c]) for c in (*GAP_SCORES, "seconds")) and row["mpjpe_cm"] > 0
    reference = tmp_path / "evaluate.csv"
    pairs = [folder / name for clip in clips for name in clip]
    # evaluate in its earlier spelling of --gap-trials and --gap-seed: the same gaps
    cli("evaluate", *pairs, "--methods", *methods, "--gaps-bench", 5, 30, "--trials", 3, "--seed", 7,
        "--csv", reference, "--no-progress")  # fmt: skip
    with open(reference, newline="") as f:
        expected = {(r["clip"], int(r["gap"]), r["method"]): r for r in csv.DictReader(f)}
    assert len(expected) == len(rows)
    for row in rows:
        key = (row["clip"], row["gap"], row["method"])
        for c in GAP_SCORES:
            assert row[c] == pytest.approx(float(expected[key][c]), rel=1e-12), (key, c)
    md = (out / "study.md").read_text()
    assert "## Fill Gaps: error against gap length" in md and "(graphs/gaps.png)" in md
    assert (out / "graphs" / "gaps.png").stat().st_size > 10_000
    again = cli(*command)
    assert "2 clip(s): 0 studied, 2 already done, 0 failed" in again.stderr
    assert read_rows(out / "gaps.csv") == rows


# --- the parts -----------------------------------------------------------------------------------


def test_skeletons_are_found_in_every_cmu_layout(tmp_path):
    asf_text = (SAMPLES / "sample.asf").read_text()
    (tmp_path / "subjects" / "07").mkdir(parents=True)
    (tmp_path / "subjects" / "07" / "07.asf").write_text(asf_text)
    (tmp_path / "subjects" / "07" / "07_05.amc").write_text("")
    (tmp_path / "mocap" / "135").mkdir(parents=True)
    (tmp_path / "mocap" / "135-martialArts.asf").write_text(asf_text)
    (tmp_path / "mocap" / "135_06-martialArts.amc").write_text("")
    (tmp_path / "mocap" / "135" / "135_07.amc").write_text("")  # a folder below: not beside, no subjects/
    (tmp_path / "mocap" / "22_01.amc").write_text("")
    clips = {c.name: c for c in clip_files.find_clips([tmp_path])}
    assert clips["07_05"].asf == str(tmp_path / "subjects" / "07" / "07.asf")
    assert clips["135_06-martialArts"].asf == str(tmp_path / "mocap" / "135-martialArts.asf")
    assert (clips["135_06-martialArts"].clip_id, clips["135_06-martialArts"].subject) == ("135_06", "135")
    assert clips["135_07"].asf is None and clips["22_01"].asf is None
    forced = clip_files.find_clips([tmp_path / "mocap" / "*.amc"], asf=str(tmp_path / "subjects/07/07.asf"))
    assert {c.name for c in forced} == {"135_06-martialArts", "22_01"}
    assert {c.asf for c in forced} == {str(tmp_path / "subjects/07/07.asf")}
    twice = clip_files.find_clips([tmp_path / "mocap", tmp_path / "mocap" / "22_01.amc"])
    assert [c.name for c in twice].count("22_01") == 1
    with pytest.raises(FileNotFoundError, match="no .amc file here"):
        clip_files.find_clips([tmp_path / "missing"])


def test_subjects_folder_of_an_enclosing_database(tmp_path):
    (tmp_path / "subjects" / "86").mkdir(parents=True)
    (tmp_path / "subjects" / "86" / "86.asf").write_text("")
    (tmp_path / "subjects" / "86" / "takes").mkdir()
    amc = tmp_path / "subjects" / "86" / "takes" / "86_02.amc"
    amc.write_text("")
    assert clip_files.skeleton_for(amc) == tmp_path / "subjects" / "86" / "86.asf"


def test_a_clip_without_skeleton_fails_with_a_hint(tmp_path):
    shutil.copy(need_shared(MOCAP / "09_06-run.amc"), tmp_path / "44_01.amc")
    run = run_study([tmp_path], StudyOptions(("slerp",), (10,)), tmp_path / "r", progress=False)
    assert run.rows == [] and len(run.failures) == 1
    assert run.failures[0]["error"].startswith(f"{tmp_path / '44_01.amc'}: no skeleton found")
    assert "--asf" in run.failures[0]["error"]


def test_result_key_follows_content_and_options(tmp_path):
    amc, asf = tmp_path / "09_06.amc", tmp_path / "09.asf"
    shutil.copy(need_shared(MOCAP / "09_06-run.amc"), amc)
    shutil.copy(MOCAP / "09-run.asf", asf)
    a = StudyOptions(METHODS, NS).as_key()
    key = clip_key(str(amc), str(asf), a)
    assert clip_key(str(amc), str(asf), dict(a)) == key
    assert clip_key(str(amc), str(asf), StudyOptions(METHODS, (10,)).as_key()) != key
    assert clip_key(str(amc), str(asf), StudyOptions(METHODS, NS, keep_last=False).as_key()) != key
    benches = [{"gaps": (5,)}, {"gaps": (5, 10)}, {"gaps": (5,), "gap_trials": 3}]
    benches.append({"gaps": (5,), "gap_seed": 1})
    gap_keys = {clip_key(str(amc), str(asf), StudyOptions(METHODS, NS, **g).as_key()) for g in benches}
    assert len(gap_keys) == 4 and key not in gap_keys  # the gap benchmark's options are the clip's too
    assert clip_key(str(amc), str(asf), StudyOptions(METHODS, NS, gap_trials=3).as_key()) == key  # no bench
    moved = tmp_path / "moved.amc"
    shutil.copy(amc, moved)
    assert clip_key(str(moved), str(asf), a) == key  # the content, not the path
    assert clip_key(str(moved), str(asf), a, "09_06") != clip_key(str(moved), str(asf), a, "09_07")
    with open(moved, "a") as f:
        f.write("\n")
    assert clip_key(str(moved), str(asf), a) != key


def test_index_categories():
    assert clip_files.category("playground - forward jumps, turn around") == "playground"
    assert clip_files.category("Walk") == "walk"
    assert clip_files.category("martial arts - punches") == "martial arts"
    assert clip_files.category("run/jog, sudden stop") == "run/jog"
    assert clip_files.category("  ") == "uncategorised"


def test_category_table_and_winners():
    def row(clip, n, method, mpjpe):
        return {"clip": clip, "N": n, "method": method, "mpjpe_mean_cm": mpjpe}

    rows = [
        row("01_01", 10, "slerp", 1.0), row("01_01", 10, "squad", 0.5),
        row("01_02", 10, "slerp", 2.0), row("01_02", 10, "squad", 3.0),
        row("01_03", 10, "slerp", 1.5), row("01_03", 10, "squad", 1.0),
        row("02_01", 10, "slerp", 4.0), row("02_01", 10, "squad", 1.0),
    ]  # fmt: skip
    assert study_document.win_counts(rows) == {10: {"slerp": 1, "squad": 3}}
    index = {"01_01": "jump - up", "01_02": "jump - far", "01_03": "jump", "02_01": "walk - slow"}
    table = study_document.category_table(rows, index)
    assert [(e["category"], e["clips"]) for e in table] == [("jump", 3), ("walk", 1)]
    assert table[0]["best"][10] == ("squad", 1.0)  # medians: slerp 1.5, squad 1.0
    assert table[1]["best"][10] == ("squad", 1.0)
    ns, q = study_document.quartiles(rows)["slerp"]
    assert list(ns) == [10] and list(q[:, 0]) == [1.375, 1.75, 2.5]


def test_progress_line_counts_rate_eta_and_failures():
    stream = io.StringIO()
    bar = ProgressBar(4, unit="clip", failures=True, stream=stream)
    bar.start -= 2.0  # two seconds ago
    bar.step()
    bar.step(failed=True)
    line = bar.line()
    assert "2/4 clips" in line and "1 failed" in line
    assert "1.00 clip/s" in line and "ETA 00:02" in line
    assert stream.getvalue() == ""  # not a terminal: a line every 5 s, and the last
    bar.step()
    bar.step()
    assert stream.getvalue().count("\n") == 1 and "4/4 clips" in stream.getvalue()
    silent = io.StringIO()
    ProgressBar(1, unit="clip", enabled=False, stream=silent).step()
    assert silent.getvalue() == ""
