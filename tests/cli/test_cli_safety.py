"""Every subcommand as safe as ``interpolate``: one argument-error path, one safe write, one input opener.

Each case runs ``cli.py`` as a user does (a subprocess, a timeout: a hang fails
instead of blocking the suite) and looks at the exit status, the one
``cli.py <command>: error: …`` line, and the files: the old ones intact, no
temporary file left, no special file replaced.
"""

from __future__ import annotations

import contextlib
import http.server
import json
import os
import re
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import MOCAP, ROOT, need_distributed, need_shared

from mocap_interp.io_asf_amc import files, text_file
from mocap_interp.io_asf_amc.amc import read_amc, write_amc
from mocap_interp.io_asf_amc.asf import read_asf
from mocap_interp.io_asf_amc.errors import AcclaimFormatError

TIMEOUT = 60  # s per command: a read that blocks or a connection that never answers fails here
OLD = b"the user's earlier result: must survive\n"


def _interruptible() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # as from a terminal (a background job ignores it)


def cli(*args, timeout=TIMEOUT, prefix=(), **kwargs) -> subprocess.CompletedProcess:
    command = [*prefix, sys.executable, str(ROOT / "cli.py"), *map(str, args)]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, cwd=ROOT.parent, **kwargs)


def popen(*args, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, str(ROOT / "cli.py"), *map(str, args)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_interruptible, **kwargs,
    )  # fmt: skip


def one_error(r, command: str, code: int = 2) -> str:
    """The one error line of a refused command (exit ``code``), without its prefix."""
    lines = r.stderr.strip().splitlines()
    assert r.returncode == code, r.stderr
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    prefix = f"cli.py {command}: error: "
    assert lines[0].startswith(prefix), r.stderr
    return lines[0][len(prefix) :]


def listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.fixture
def run_clip(tmp_path):
    """09_06 (141 frames) and its skeleton, copied into ``tmp_path/in``."""
    folder = tmp_path / "in"
    folder.mkdir()
    for name in ("09-run.asf", "09_06-run.amc"):
        (folder / name).write_bytes(need_shared(MOCAP / name).read_bytes())
    return folder / "09-run.asf", folder / "09_06-run.amc"


@pytest.fixture
def out_dir(tmp_path):
    folder = tmp_path / "out"
    folder.mkdir()
    return folder


# --- one argument-error path ----------------------------------------------------------------------------

REDUCE_REFUSALS = {
    "ratio 0": (["--ratio", "0"], r"--ratio must be in \(0, 1\)"),
    "ratio 2": (["--ratio", "2"], r"--ratio must be in \(0, 1\) \(the fraction of the frames kept as keys\)"),
    "ratio nan": (["--ratio", "nan"], r"--ratio must be in \(0, 1\)"),
    "ratio tiny": (["--ratio", "1e-300"], r"^--ratio 1e-300 keeps 0 of the 8742 keyframe points"),
    "count": (["--count", "10"], r"^--count must be in \[124, 8742\]"),
    "tolerance": (["--tolerance-cm", "-1"], r"^--tolerance-cm must be > 0, not -1$"),
    "tolerance inf": (["--tolerance-deg", "inf"], r"^--tolerance-deg must be > 0, not inf$"),
}


@pytest.mark.parametrize("case", REDUCE_REFUSALS, ids=list(REDUCE_REFUSALS))
def test_reduce_bad_arguments_exit_2_in_one_line(run_clip, out_dir, case):
    options, message = REDUCE_REFUSALS[case]
    r = cli("reduce", *run_clip, *options, "-o", out_dir / "o.amc")
    assert re.search(message, one_error(r, "reduce")), r.stderr
    assert "count must be" not in r.stderr or "--count" in options
    assert listing(out_dir) == []


def test_ratio_means_the_panels_ratio():
    r = cli("reduce", "--help")
    assert r.returncode == 0
    help_text = " ".join(r.stdout.split())
    assert "fraction of the frames kept as keys" in help_text  # the panel's Ratio, the same words


@pytest.fixture
def database(tmp_path):
    folder = tmp_path / "db"
    folder.mkdir()
    for name in ("09-run.asf", "09_06-run.amc"):
        (folder / name).write_bytes(need_shared(MOCAP / name).read_bytes())
    (tmp_path / "empty").mkdir()
    return folder


STUDY_REFUSALS = {
    "workers 0": (["{db}", "--workers", "0"], r"^--workers must be at least 1, not 0$"),
    "N 0": (["{db}", "-N", "0"], r"^-N must be at least 1"),
    "reduce 2": (["{db}", "--reduce", "2"], r"^--reduce 2: expected a fraction"),
    "bogus scheduler": (["{db}", "--scheduler", "bogus"], r"^--scheduler 'bogus': expected local or tcp://"),
    "no port": (["{db}", "--scheduler", "tcp://localhost"], r"expected tcp://HOST:PORT with a port"),
    "empty folder": (["{empty}"], r"empty: no \.amc file here$"),
    "glob": (["{db}/nothing-*.amc"], r"nothing-\*\.amc: no \.amc file here$"),
    "asf as motion": (["{db}/09-run.asf"], r"09-run\.asf: is a skeleton \(\.asf\), not a motion"),
    "methods": (["{db}", "--methods", "nope"], r"^unknown method 'nope'; choose from: all, "),
    "gap lengths 0": (["{db}", "--gaps-bench", "5", "0"],
                      r"^--gaps-bench 0: expected gap lengths of at least 1 frame$"),
    "gap lengths 0, the earlier spelling": (["{db}", "--gaps-bench", "--gap-lengths", "5", "0"],
                                            r"^--gaps-bench 0: expected gap lengths of at least 1 frame$"),
    "gap trials 0": (["{db}", "--gaps-bench", "--gap-trials", "0"],
                     r"^--gap-trials 0: expected at least 1 gap per length and clip$"),
    "gap lengths alone": (["{db}", "--gap-lengths", "5"], r"^--gap-lengths goes with --gaps-bench$"),
    "gap trials alone": (["{db}", "--gap-trials", "3"], r"^--gap-trials goes with --gaps-bench$"),
    "seed -1": (["{db}", "--gaps-bench", "--gap-seed", "-1"],
                r"^--gap-seed -1: expected a seed of 0 or more$"),
    "seed -1, the earlier spelling": (["{db}", "--gaps-bench", "--seed", "-1"],
                                      r"^--gap-seed -1: expected a seed of 0 or more$"),
}  # fmt: skip


@pytest.mark.parametrize("case", STUDY_REFUSALS, ids=list(STUDY_REFUSALS))
def test_study_bad_arguments_exit_2_in_one_line(tmp_path, database, case):
    args, message = STUDY_REFUSALS[case]
    args = [a.format(db=database, empty=tmp_path / "empty") for a in args]
    r = cli("study", *args, "--out", tmp_path / "results", "--no-progress")
    assert re.search(message, one_error(r, "study")), r.stderr
    assert not (tmp_path / "results" / "study.csv").exists()


def test_interpolate_and_evaluate_refusals_keep_exit_2(run_clip, out_dir):
    assert "N (frames dropped" in one_error(
        cli("interpolate", *run_clip, "-N", "-1", "-o", out_dir / "o"), "interpolate"
    )
    assert "unknown method" in one_error(cli("evaluate", *run_clip, "--methods", "nope"), "evaluate")


# --- one safe write ------------------------------------------------------------------------------------


@pytest.mark.skipif(os.geteuid() != 0, reason="mknod of a character device needs root")
@pytest.mark.parametrize("command", ["reduce", "interpolate"])
def test_a_device_is_never_replaced(run_clip, out_dir, command):
    device = out_dir / "X"
    os.mknod(device, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    target = ["--ratio", "0.05"] if command == "reduce" else []
    for out in (device, Path("/dev/null")):
        r = cli(command, *run_clip, *target, "-o", out)
        assert "is a character device" in one_error(r, command)
        assert stat.S_ISCHR(os.lstat(out).st_mode)
    assert listing(out_dir) == ["X"]


def test_reduce_writes_through_a_symlink(run_clip, out_dir):
    (out_dir / "real.amc").write_bytes(OLD)
    (out_dir / "link.amc").symlink_to("real.amc")
    r = cli("reduce", *run_clip, "--ratio", "0.05", "-o", out_dir / "link.amc")
    assert r.returncode == 0, r.stderr
    assert (out_dir / "link.amc").is_symlink() and os.readlink(out_dir / "link.amc") == "real.amc"
    skeleton = read_asf(run_clip[0])
    assert read_amc(out_dir / "real.amc", skeleton).n_frames == 141
    assert listing(out_dir) == ["link.amc", "real.amc"]


def test_reduce_two_outputs_one_file_refused_before_the_work(run_clip, out_dir):
    (out_dir / "k.x").write_bytes(OLD)
    (out_dir / "alias.x").symlink_to("k.x")
    for keys in ("k.x", "alias.x"):
        r = cli("reduce", *run_clip, "--ratio", "0.05", "-o", out_dir / "k.x", "--keys-out", out_dir / keys)
        assert "is also the output" in one_error(r, "reduce")
        assert "POSES" not in r.stderr  # refused before the work
    assert (out_dir / "k.x").read_bytes() == OLD
    r = cli("reduce", *run_clip, "--ratio", "0.05", "-o", run_clip[1], "--keys-out", out_dir / "k.json")
    assert "is the input" in one_error(r, "reduce")


def test_reduce_existing_keys_out_and_a_new_output(run_clip, out_dir):
    (out_dir / "keys.json").write_bytes(OLD)
    r = cli(
        "reduce", *run_clip, "--ratio", "0.05", "-o", out_dir / "new.amc", "--keys-out", out_dir / "keys.json"
    )
    assert r.returncode == 0, r.stderr
    assert json.loads((out_dir / "keys.json").read_text())["amc"] == "09_06-run.amc"
    assert listing(out_dir) == ["keys.json", "new.amc"]


@pytest.mark.parametrize("command", ["reduce", "interpolate"])
def test_outputs_checked_before_the_work(run_clip, out_dir, command):
    target = ["--ratio", "0.05"] if command == "reduce" else []
    (out_dir / "sub").mkdir()
    message = one_error(cli(command, *run_clip, *target, "-o", out_dir / "sub"), command)
    assert message == f"{out_dir / 'sub'}: is a directory; expected a file name"
    message = one_error(cli(command, *run_clip, *target, "-o", f"{out_dir / 'newdir'}/"), command)
    assert message == f"{out_dir / 'newdir'}/: ends in '/', a directory; expected a file name"
    assert listing(out_dir) == ["sub"] and listing(out_dir / "sub") == []


@pytest.fixture
def read_only_folder(tmp_path):
    """A folder on a read-only tmpfs (root bypasses permission bits, not a read-only mount)."""
    folder = tmp_path / "ro"
    folder.mkdir()
    if os.geteuid() != 0:
        folder.chmod(0o555)
        yield folder
        folder.chmod(0o755)
        return
    r = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(folder)], capture_output=True
    )
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.decode().strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], check=True)


@pytest.mark.parametrize("command", ["reduce", "interpolate"])
def test_a_read_only_folder_is_refused_before_the_work(run_clip, read_only_folder, command):
    target = ["--ratio", "0.05"] if command == "reduce" else []
    out = read_only_folder / "o.amc"
    r = cli(command, *run_clip, *target, "-o", out)
    message = one_error(r, command)
    assert message.startswith(f"{out}: cannot write in the folder {read_only_folder}"), message
    assert ".tmp" not in message and "POSES" not in r.stderr


def test_stale_temporary_files_of_a_dead_process_are_removed(run_clip, out_dir):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = out_dir / f".o.amc{files.TMP_MARK}{dead.pid}-0123abcd{files.TMP_SUFFIX}"
    live = out_dir / f".o.amc{files.TMP_MARK}{os.getpid()}-4567abcd{files.TMP_SUFFIX}"
    stale.write_bytes(b"half")
    live.write_bytes(b"being written")
    assert files.is_temporary(stale.name) and files.is_temporary(live.name)
    r = cli("interpolate", *run_clip, "-m", "slerp", "-o", out_dir / "o.amc")
    assert r.returncode == 0, r.stderr
    assert listing(out_dir) == sorted([live.name, "o.amc"])


def test_a_signal_while_the_temporary_file_gets_its_name_leaves_none(tmp_path, monkeypatch):
    """SIGINT right after the named temporary file is made: its name was recorded first, so it goes."""
    target = tmp_path / "o.amc"
    target.write_bytes(OLD)
    made = files._create_named

    def create_then_interrupt(*args, **kwargs):
        result = made(*args, **kwargs)
        os.kill(os.getpid(), signal.SIGINT)
        return result

    monkeypatch.setattr(files, "_open_unnamed", lambda folder: None)  # the named path (no O_TMPFILE)
    monkeypatch.setattr(files, "_create_named", create_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        with files.atomic_write(target) as f:
            f.write(b"new")
    assert target.read_bytes() == OLD and listing(tmp_path) == ["o.amc"]
    with pytest.raises(KeyboardInterrupt):
        with files.atomic_path(target) as path:
            Path(path).write_bytes(b"new")
    assert target.read_bytes() == OLD and listing(tmp_path) == ["o.amc"]


def test_atomic_path_replaces_only_when_complete(tmp_path):
    target = tmp_path / "v.mp4"
    target.write_bytes(OLD)
    with pytest.raises(RuntimeError):
        with files.atomic_path(target, suffix=".mp4") as path:
            assert path.endswith(".mp4") and files.is_temporary(path)
            Path(path).write_bytes(b"half")
            raise RuntimeError("the renderer failed")
    assert target.read_bytes() == OLD and listing(tmp_path) == ["v.mp4"]
    with files.atomic_path(target, suffix=".mp4") as path:
        Path(path).write_bytes(b"video")
    assert target.read_bytes() == b"video" and listing(tmp_path) == ["v.mp4"]


def test_one_rename_in_the_code():
    """Every write goes through the one safe write: ``os.replace``/``os.rename`` appear once."""
    hits = []
    for path in ROOT.rglob("*.py"):
        rel = path.relative_to(ROOT)
        if rel.parts[0] in ("tests", ".venv") or "site-packages" in rel.parts:
            continue
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if re.search(r"\bos\.(replace|rename)\(", line):
                hits.append(f"{rel}:{n}")
    hits = [h for h in hits if not h.startswith("blender/render.py")]  # the render engineer's, in flight
    assert hits == ["io_asf_amc/files.py:" + hits[0].split(":")[1]] and len(hits) == 1, hits


@pytest.fixture(scope="module")
def long_clip(tmp_path_factory):
    """135_06 three times over (~10 MB of AMC, 9783 frames): a write long enough to be caught."""
    asf = need_shared(MOCAP / "135-martialArts.asf")
    folder = tmp_path_factory.mktemp("long")
    skeleton = read_asf(asf)
    motion = read_amc(need_shared(MOCAP / "135_06-martialArts.amc"), skeleton)
    times = 3
    motion.channels = {k: np.tile(v, times) if v.ndim == 1 else np.tile(v, (times, 1))
                       for k, v in motion.channels.items()}  # fmt: skip
    motion.frame_numbers = np.arange(1, times * len(motion.frame_numbers) + 1)
    write_amc(folder / "long.amc", motion, skeleton, precision=6)
    (folder / "long.asf").write_bytes(asf.read_bytes())
    return folder / "long.asf", folder / "long.amc"


def _writing(pid: int, folder: Path) -> bool:
    """Whether process ``pid`` has a file open in ``folder`` (its temporary output)."""
    try:
        fds = os.listdir(f"/proc/{pid}/fd")
    except OSError:
        return False
    for fd in fds:
        try:
            if os.readlink(f"/proc/{pid}/fd/{fd}").startswith(str(folder) + "/"):
                return True
        except OSError:
            continue
    return False


@pytest.mark.parametrize("sig, code", [(signal.SIGKILL, -9), (signal.SIGINT, 130), (signal.SIGTERM, 143),
                                       (signal.SIGHUP, 129)])  # fmt: skip
def test_reduce_signal_during_the_write(long_clip, out_dir, sig, code):
    target = out_dir / "o.amc"
    target.write_bytes(OLD)
    p = popen("reduce", *long_clip, "--ratio", "0.05", "-o", target, "--keys-out", out_dir / "k.json")
    deadline = time.monotonic() + 300
    while not _writing(p.pid, out_dir):
        assert p.poll() is None, p.communicate()[1]
        assert time.monotonic() < deadline
        time.sleep(0.0005)
    p.send_signal(sig)
    _out, err = p.communicate(timeout=120)
    assert p.returncode == code, err
    if sig != signal.SIGKILL:
        assert "Traceback" not in err and err.strip().splitlines()[-1].startswith("cli.py reduce: ")
        assert signal.Signals(sig).name in err
    assert target.read_bytes() == OLD
    left = [n for n in listing(out_dir) if n != "o.amc"]
    assert all(files.is_temporary(n) for n in left), left  # SIGKILL between name and rename: marked …
    r = cli("interpolate", *long_clip, "-m", "slerp", "-N", 40, "-o", out_dir / "other.amc")
    assert r.returncode == 0, r.stderr
    assert listing(out_dir) == ["o.amc", "other.amc"]  # … and gone at the next write to the folder


# --- one input opener ----------------------------------------------------------------------------------


def test_a_kernel_file_is_refused_at_once(run_clip, out_dir):
    if not os.path.exists("/proc/kmsg"):
        pytest.skip("no /proc/kmsg here")
    r = cli("interpolate", run_clip[0], "/proc/kmsg", "-o", out_dir / "o.amc", timeout=20)
    assert "/proc/kmsg: is a file of the kernel" in one_error(r, "interpolate")


def test_fifos_are_refused_not_waited_on(tmp_path, database, run_clip, out_dir):
    fifo = database / "09_07.amc"
    os.mkfifo(fifo)
    r = cli("study", database, "--methods", "slerp", "-N", 10, "--out", tmp_path / "r1", "--no-progress")
    assert r.returncode == 0, r.stderr
    assert "2 clip(s): 1 studied, 0 already done, 1 failed" in r.stderr
    failures = (tmp_path / "r1" / "failures.csv").read_text()
    assert "09_07.amc: is not a regular file" in failures
    r = cli("study", fifo, "--methods", "slerp", "-N", 10, "--out", tmp_path / "r2", "--no-progress")
    assert "1 clip(s): 0 studied, 0 already done, 1 failed" in r.stderr
    index = tmp_path / "index.txt"
    os.mkfifo(index)
    r = cli("study", database / "09_06-run.amc", "--index", index, "--out", tmp_path / "r3", "--no-progress")
    assert (
        one_error(r, "study")
        == f"--index {index}: is not a regular file (a FIFO, device or socket); expected an index file"
    )
    r = cli("study", database / "09_06-run.amc", "--asf", index, "--out", tmp_path / "r4", "--no-progress")
    assert one_error(r, "study") == f"--asf {index}: not a regular file"
    r = cli("interpolate", run_clip[0], fifo, "-o", out_dir / "o.amc")
    assert "is not a regular file" in one_error(r, "interpolate")


def test_reading_stops_at_the_cap_when_the_file_grows(tmp_path):
    path = tmp_path / "growing.amc"
    path.write_bytes(b"x" * 100)
    with text_file.open_input(path, limit=150, kind="AMC") as f:
        with open(path, "ab") as writer:  # appended to while read
            writer.write(b"y" * 100)
        with pytest.raises(AcclaimFormatError, match="grew past 150 bytes while being read"):
            while f.read(64):
                pass
    with text_file.open_input(path, limit=1000, kind="AMC") as f:
        assert f.read() == b"x" * 100 + b"y" * 100


# --- hangs and orphans ---------------------------------------------------------------------------------


def _children(pid: int) -> list[int]:
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                fields = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                out.append(int(entry))
    return out


def _gone(pids, seconds: float = 10.0) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        alive = [
            p
            for p in pids
            if Path(f"/proc/{p}").exists()
            and Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
        ]
        if not alive:
            return True
        time.sleep(0.05)
    return False


@pytest.fixture
def slow_database(tmp_path):
    """Clips that keep two workers busy for a few seconds."""
    folder = tmp_path / "slow"
    folder.mkdir()
    for name in ("135-martialArts.asf", "135_06-martialArts.amc", "131-dance.asf", "131_04-dance.amc"):
        (folder / name).write_bytes(need_shared(MOCAP / name).read_bytes())
    return folder


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc and PR_SET_PDEATHSIG: Linux")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGHUP, signal.SIGTERM])
def test_study_workers_end_with_the_parent(tmp_path, slow_database, sig):
    p = popen("study", slow_database, "--methods", "all", "-N", 5, 10, 20, "--reduce", 0.05, "--workers", 2,
              "--out", tmp_path / "r", "--no-progress")  # fmt: skip
    deadline = time.monotonic() + 60
    while len(_children(p.pid)) < 2:
        assert p.poll() is None, p.communicate()[1]
        assert time.monotonic() < deadline
        time.sleep(0.05)
    workers = _children(p.pid)
    time.sleep(0.3)
    p.send_signal(sig)
    _out, err = p.communicate(timeout=60)
    assert p.returncode == (-9 if sig == signal.SIGKILL else 128 + sig), err
    assert _gone(workers), f"workers {workers} outlived their parent"
    if sig != signal.SIGKILL:
        assert "Traceback" not in err and err.strip().splitlines()[-1].startswith("cli.py study: terminated")


def _descendants(pid: int) -> list[int]:
    """Every process below ``pid`` (children, theirs, …), from /proc."""
    parents = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            parents[int(entry)] = int(stat.rsplit(")", 1)[1].split()[1])
    out, todo = [], [pid]
    while todo:
        above = todo.pop()
        below = [p for p, parent in parents.items() if parent == above]
        out += below
        todo += below
    return out


def _cmdline(pid: int) -> bytes:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return b""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc and PR_SET_PDEATHSIG: Linux")
@pytest.mark.parametrize(
    "sig, stop",
    [(signal.SIGKILL, True), (signal.SIGKILL, False), (signal.SIGHUP, False)],
    ids=["KILL-workers-stopped", "KILL", "HUP"],
)  # fmt: skip
def test_study_dask_local_cluster_ends_with_the_parent(tmp_path, slow_database, sig, stop):
    """Every process of a LocalCluster study ends with it; ``stop``: its workers stopped (SIGSTOP) when it
    dies, as a worker that cannot run Python code then (a C call holding the GIL): only the kernel's
    parent-death signal ends them, not Dask's own watch of the parent (a thread of the worker)."""
    need_distributed()
    out = tmp_path / "r"
    p = popen("study", slow_database, "--methods", "all", "-N", 5, 10, 20, "--reduce", 0.05, "--workers", 2,
              "--scheduler", "local", "--out", out, "--no-progress")  # fmt: skip
    deadline = time.monotonic() + 120
    while not (out / "rows").is_dir() or not any((out / "rows").glob("*.csv")):  # the workers run tasks
        assert p.poll() is None, p.communicate()[1]
        assert time.monotonic() < deadline
        time.sleep(0.05)
    tree = _descendants(p.pid)
    workers = [pid for pid in tree if b"spawn_main" in _cmdline(pid)]
    try:
        assert len(workers) == 2, [_cmdline(pid) for pid in tree]
        assert p.poll() is None, "the study ended before the signal"
        for pid in workers if stop else ():
            os.kill(pid, signal.SIGSTOP)
        p.send_signal(sig)
        p.wait(timeout=60)
        assert _gone(tree), f"processes {tree} of the study outlived it"
    finally:
        for pid in tree:  # whatever outlived the study (the test failed): not left to the machine
            with contextlib.suppress(OSError):
                if _cmdline(pid):
                    os.kill(pid, signal.SIGKILL)
        if p.poll() is None:
            p.kill()
    _out, err = p.communicate(timeout=60)  # its pipes: held by the workers too, until they end
    assert p.returncode == (-9 if sig == signal.SIGKILL else 128 + sig), err
    if sig != signal.SIGKILL:
        assert "Traceback" not in err and err.strip().splitlines()[-1].startswith("cli.py study: "), err


def test_workers_capped_at_the_clips_and_cores(tmp_path, database):
    p = popen("study", database, "--methods", "all", "-N", 5, 10, "--workers", 1000, "--out", tmp_path / "r",
              "--no-progress")  # fmt: skip
    most = 0
    while p.poll() is None:
        most = max(most, len(_children(p.pid)))
        time.sleep(0.02)
    assert p.returncode == 0, p.communicate()[1]
    assert 1 <= most <= 1 + 1  # one clip: one worker (and at most a resource tracker)


class _Http(http.server.BaseHTTPRequestHandler):
    def do_GET(self):
        self.send_response(200)
        self.end_headers()

    def log_message(self, *args):
        pass


def test_a_scheduler_address_that_is_not_dask_fails_in_one_line(tmp_path, database):
    need_distributed()
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Http)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        started = time.monotonic()
        address = f"tcp://127.0.0.1:{server.server_address[1]}"
        r = cli("study", database, "--methods", "slerp", "-N", 10, "--scheduler", address, "--out",
                tmp_path / "r", "--no-progress", timeout=60)  # fmt: skip
        seconds = time.monotonic() - started
    finally:
        server.shutdown()
    message = one_error(r, "study", code=1)
    assert message.startswith(f"--scheduler {address}: no Dask scheduler there"), message
    assert "memory" not in message and seconds < 40


def _loading(pid: int, what: str) -> bool:
    try:
        return what in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc/PID/maps: Linux")
@pytest.mark.parametrize("when", ["numpy", "0.15", "0.25"])
def test_ctrl_c_while_starting_gives_no_traceback(run_clip, out_dir, when):
    """SIGINT once the numpy import has begun (its first library mapped), or a moment after the start."""
    p = popen("interpolate", *run_clip, "-o", out_dir / "o.amc")
    if when == "numpy":
        deadline = time.monotonic() + 30
        while not _loading(p.pid, "/numpy/") and p.poll() is None and time.monotonic() < deadline:
            time.sleep(0.001)
    else:
        time.sleep(float(when))
    p.send_signal(signal.SIGINT)
    _out, err = p.communicate(timeout=60)
    if p.returncode == 0:
        pytest.skip("finished before the signal")
    assert p.returncode == 130 and "Traceback" not in err, err
    lines = err.strip().splitlines()  # the run's own warnings, if it got that far, then one line
    assert "SIGINT" in lines[-1] and all(": warning: " in line for line in lines[:-1]), err
    assert listing(out_dir) == []


# --- wrong results -------------------------------------------------------------------------------------


def _sample_files(folder: Path, *, asf=None, amc=None) -> tuple[Path, Path]:
    from conftest import SAMPLES

    a, m = folder / "s.asf", folder / "s.amc"
    a.write_text(asf((SAMPLES / "sample.asf").read_text()) if asf else (SAMPLES / "sample.asf").read_text())
    m.write_text(amc((SAMPLES / "sample.amc").read_text()) if amc else (SAMPLES / "sample.amc").read_text())
    return a, m


def _huge_root(text: str) -> str:
    """Root tx ±1.79e308 on frames 1 and 3 (both keys at N = 1)."""
    out, frame = [], 0
    for line in text.split("\n"):
        if line.strip().isdigit():
            frame = int(line)
        if line.startswith("root ") and frame in (1, 3):
            parts = line.split()
            parts[1] = "1.79e308" if frame == 1 else "-1.79e308"
            line = " ".join(parts)
        out.append(line)
    return "\n".join(out)


def test_a_non_finite_result_is_never_written(tmp_path, out_dir):
    asf, amc = _sample_files(tmp_path, amc=_huge_root)
    out = out_dir / "o.amc"
    r = cli("interpolate", asf, amc, "-m", "bezier_euler", "-N", 1, "-o", out)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert re.fullmatch(
        r"cli\.py interpolate: error: root tx at frame 2 is nan, not a finite number .*", lines[-1]
    )
    assert listing(out_dir) == []
    message = one_error(cli("evaluate", asf, amc, "--methods", "bezier_euler", "-N", 1, "--no-progress"),
                        "evaluate")  # fmt: skip
    assert "not a finite number" in message and "frame" in message


ASF_EDITS = {
    "length 1e308": (("length 7.4", "length 1e308"), False),
    "units length 1e-308": (("  length 0.45", "  length 1e-308"), False),
    "direction 1e308": (("direction 0.340136 -0.940376 0\n    length 7.4",
                         "direction 1e308 1e308 0\n    length 7.4"), True),
}  # fmt: skip


@pytest.mark.parametrize("case", ASF_EDITS, ids=list(ASF_EDITS))
def test_evaluate_never_prints_inf_or_nan(tmp_path, case):
    (old, new), finite = ASF_EDITS[case]
    asf, amc = _sample_files(tmp_path, asf=lambda text: text.replace(old, new, 1))
    r = cli("evaluate", asf, amc, "--methods", "slerp", "-N", 10, "--no-progress")
    if finite:  # a direction is a direction, whatever its length
        assert r.returncode == 0, r.stderr
        assert not re.search(r"\b(inf|nan)\b", r.stdout) and "| 1.000 |" in r.stdout
    else:
        message = one_error(r, "evaluate")
        assert re.search(r"the position of \w+ at frame \d+ is not a finite number", message), message
        assert r.stdout == ""


def test_vs_slerp_at_n_0(tmp_path):
    asf, amc = _sample_files(tmp_path)
    r = cli("evaluate", asf, amc, "--methods", "slerp", "linear_euler", "-N", 0, "--no-progress")
    assert r.returncode == 0, r.stderr
    rows = [line for line in r.stdout.splitlines() if line.startswith("| s | 0 |")]
    assert len(rows) == 2 and all(row.endswith("| 1.000 |") for row in rows)  # every method exact, as SLERP
    assert "nan" not in r.stdout


def test_study_copy_under_another_name_is_its_own_row(tmp_path, database):
    (database / "09_07-copy.amc").write_bytes((database / "09_06-run.amc").read_bytes())
    r = cli("study", database, "--methods", "slerp", "-N", 10, "--out", tmp_path / "r", "--no-progress")
    assert r.returncode == 0, r.stderr
    assert "2 clip(s): 2 studied, 0 already done, 0 failed" in r.stderr
    clips = {row.split(",")[0] for row in (tmp_path / "r" / "study.csv").read_text().splitlines()[1:]}
    assert clips == {"09_06-run", "09_07-copy"}
    twin = tmp_path / "twin"
    twin.mkdir()
    (twin / "09_06-run.amc").write_bytes((database / "09_06-run.amc").read_bytes())
    (twin / "09-run.asf").write_bytes((database / "09-run.asf").read_bytes())
    r = cli(
        "study", database, twin, "--methods", "slerp", "-N", 10, "--out", tmp_path / "r2", "--no-progress"
    )
    assert r.returncode == 0, r.stderr
    assert "the same clip as" in r.stderr and "1 duplicate(s) of another clip" in r.stderr


def test_study_reports_an_unreadable_folder(tmp_path, database):
    locked = database / "locked"
    locked.mkdir()
    (locked / "09_08.amc").write_bytes((database / "09_06-run.amc").read_bytes())
    locked.chmod(0)
    prefix = ()
    if os.geteuid() == 0:  # root reads any folder: without the capabilities that allow it
        dropped = "-dac_override,-dac_read_search"
        prefix = ("setpriv", "--bounding-set", dropped, "--inh-caps", dropped)
        if subprocess.run([*prefix, "ls", locked], capture_output=True).returncode == 0:
            pytest.skip("cannot drop root's reading of any folder here")
    try:
        r = cli("study", database, "--methods", "slerp", "-N", 10, "--out", tmp_path / "r", "--no-progress",
                prefix=prefix)  # fmt: skip
    finally:
        locked.chmod(0o755)
    out = tmp_path
    assert r.returncode == 0, r.stderr
    assert "2 clip(s)" not in r.stderr and "1 failed" in r.stderr, r.stderr
    failures = (out / "r" / "failures.csv").read_text()
    assert f"{locked}: cannot read the folder: Permission denied" in failures


# --- the command line reads like the add-on ------------------------------------------------------------


def test_swapped_arguments_are_one_line_at_once(out_dir):
    asf, amc = need_shared(MOCAP / "07-walk.asf"), need_shared(MOCAP / "07_05-walk.amc")
    started = time.monotonic()
    message = one_error(cli("interpolate", amc, asf, "-o", out_dir / "o.amc"), "interpolate")
    assert "this is a motion, not a skeleton" in message and "swapped" in message
    assert time.monotonic() - started < 20
    message = one_error(cli("interpolate", asf, asf, "-o", out_dir / "o.amc"), "interpolate")
    assert "this is a skeleton, not a motion" in message and "swapped" in message
    message = one_error(cli("reduce", amc, asf, "--ratio", 0.05, "-o", out_dir / "o.amc"), "reduce")
    assert "swapped" in message


def test_repeated_warnings_are_capped(tmp_path, out_dir):
    def odd_header(text: str) -> str:
        return "".join(f":UNKNOWN-{k}\n" for k in range(40)) + text

    asf, amc = _sample_files(tmp_path, amc=odd_header)
    r = cli("interpolate", asf, amc, "-m", "slerp", "-o", out_dir / "o.amc")
    assert r.returncode == 0, r.stderr
    warnings = [line for line in r.stderr.splitlines() if "unknown keyword" in line]
    assert (
        len(warnings) == 5
        and r.stderr.strip().splitlines()[-1] == "cli.py interpolate: warning: … and 35 more warnings"
    )


SUBCOMMANDS = ["interpolate", "evaluate", "report", "reduce", "study"]


@pytest.mark.parametrize("command", SUBCOMMANDS)
def test_help_gives_every_default_and_examples(command):
    r = cli(command, "--help")
    assert r.returncode == 0, r.stderr
    text = r.stdout
    options = text.split("options:", 1)[1].split("examples:", 1)[0]
    entries = re.split(r"\n  (?=-)", "\n" + options.strip("\n"))
    for entry in entries[1:]:
        flat = " ".join(entry.split())
        if flat.startswith("-h, --help"):
            continue
        assert "default" in flat or "required" in flat, f"{command}: {flat}"
    examples = [line for line in text.split("examples:", 1)[1].splitlines() if line.strip()]
    assert 2 <= len(examples) <= 3 and all(line.strip().startswith("cli.py " + command) for line in examples)


@pytest.mark.parametrize("command", ["evaluate", "report", "study"])
def test_methods_all_everywhere(command):
    r = cli(command, "--help")
    assert "'all'" in r.stdout or "all" in r.stdout.split("--methods", 1)[1].split("\n  -", 1)[0]
