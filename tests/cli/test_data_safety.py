"""Never lose the user's data (issue #13), with real faults: a full disk, signals during the write.

* a real full disk: a 64 KiB tmpfs mounted by the test (root only; skipped
  otherwise, with the reason);
* SIGKILL, SIGINT and SIGTERM sent to ``cli.py interpolate`` while it writes
  a ~50 MB clip (135_06 repeated): the signal goes when the temporary output
  file is open (seen in ``/proc/PID/fd``);
* the safe-write helper itself (:mod:`io_asf_amc.files`);
* Blender's AMC export: full disk, and an output that is one of its inputs.

In every case the file that was there before is byte-identical afterwards
and no temporary file is left behind.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import MOCAP, ROOT, SAMPLES, need_shared

from mocap_interp.io_asf_amc import files
from mocap_interp.io_asf_amc.amc import read_amc, write_amc
from mocap_interp.io_asf_amc.asf import read_asf

OLD = b"the user's earlier result: must survive\n"


def _interruptible() -> None:
    """SIGINT as a terminal delivers it: a shell's background job (``make test &``) ignores it, and a
    child inherits that."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def cli(*args, **kwargs):
    return subprocess.Popen(
        [sys.executable, str(ROOT / "cli.py"), *map(str, args)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_interruptible, **kwargs,
    )  # fmt: skip


def _listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# --- the helper ---------------------------------------------------------------------------------------


def test_atomic_write_replaces_only_when_complete(tmp_path):
    target = tmp_path / "out.amc"
    target.write_bytes(OLD)
    os.chmod(target, 0o640)
    with pytest.raises(RuntimeError):
        with files.atomic_write(target) as f:
            f.write(b"half")
            raise RuntimeError("the writer failed")
    assert target.read_bytes() == OLD and _listing(tmp_path) == ["out.amc"]
    with pytest.raises(KeyboardInterrupt):
        with files.atomic_write(target, "w") as f:
            f.write("half")
            raise KeyboardInterrupt
    assert target.read_bytes() == OLD and _listing(tmp_path) == ["out.amc"]
    files.write_text(target, "new\n")
    assert target.read_text() == "new\n" and _listing(tmp_path) == ["out.amc"]
    assert target.stat().st_mode & 0o777 == 0o640  # the replaced file's permissions kept


def test_atomic_write_through_a_symlink_replaces_its_target(tmp_path):
    (tmp_path / "real.amc").write_bytes(OLD)
    (tmp_path / "link.amc").symlink_to("real.amc")
    files.write_bytes(tmp_path / "link.amc", b"new")
    assert (tmp_path / "link.amc").is_symlink() and (tmp_path / "real.amc").read_bytes() == b"new"


def test_check_output_refuses_inputs_through_links(tmp_path):
    src = tmp_path / "m.amc"
    src.write_bytes(OLD)
    (tmp_path / "sym.amc").symlink_to(src)
    os.link(src, tmp_path / "hard.amc")
    for out in (src, tmp_path / "sym.amc", tmp_path / "hard.amc", tmp_path / "." / "m.amc"):
        with pytest.raises(files.OutputError, match="input"):
            files.check_output(out, [src])
    for bad, message in ((tmp_path, "directory"), (tmp_path / "no" / "x.amc", "folder")):
        with pytest.raises(files.OutputError, match=message):
            files.check_output(bad, [src])
    assert files.check_output(tmp_path / "other.amc", [src]) == str(tmp_path / "other.amc")


def test_full_disk_keeps_the_old_file(full_disk):
    target = full_disk / "out.amc"
    target.write_bytes(OLD)
    with pytest.raises(OSError) as err:
        files.write_bytes(target, b"x" * (1 << 20))
    assert err.value.errno == 28  # ENOSPC
    assert target.read_bytes() == OLD and _listing(full_disk) == ["out.amc"]


# --- the command line ---------------------------------------------------------------------------------


@pytest.fixture
def run_clip():
    return need_shared(MOCAP / "09-run.asf"), need_shared(MOCAP / "09_06-run.amc")


def test_cli_full_disk(full_disk, run_clip):
    asf, amc = run_clip
    target = full_disk / "out.amc"
    target.write_bytes(OLD)
    p = cli("interpolate", asf, amc, "-m", "slerp", "-N", 5, "-o", target)
    _out, err = p.communicate(timeout=120)
    assert p.returncode == 1, err
    lines = err.strip().splitlines()
    assert lines[-1].startswith("cli.py interpolate: error: ") and "No space left" in lines[-1], err
    assert "Traceback" not in err and all(line.startswith("cli.py ") for line in lines)
    assert target.read_bytes() == OLD and _listing(full_disk) == ["out.amc"]


def test_cli_report_full_disk(full_disk):
    out = full_disk / "report"
    p = cli("report", SAMPLES / "sample.asf", SAMPLES / "sample.amc", "--methods", "slerp", "--ns", 10,
            "-N", 10, "--no-blender-baseline", "--no-progress", "--out", out)  # fmt: skip
    _out, err = p.communicate(timeout=300)
    assert p.returncode == 1 and "No space left" in err.strip().splitlines()[-1], err
    assert "Traceback" not in err
    leftovers = [p.name for p in out.rglob("*") if p.name.endswith(files.TMP_SUFFIX)]
    assert leftovers == []


@pytest.fixture(scope="module")
def big_clip(tmp_path_factory):
    """135_06 repeated 20 times (~50 MB of AMC) in a temporary folder, with its .asf."""
    asf = need_shared(MOCAP / "135-martialArts.asf")
    amc = need_shared(MOCAP / "135_06-martialArts.amc")
    folder = tmp_path_factory.mktemp("big")
    skeleton = read_asf(asf)
    motion = read_amc(amc, skeleton)
    times = 20
    motion.channels = {k: np.tile(v, times) if v.ndim == 1 else np.tile(v, (times, 1))
                       for k, v in motion.channels.items()}  # fmt: skip
    motion.frame_numbers = np.arange(1, times * len(motion.frame_numbers) + 1)
    big = folder / "big.amc"
    write_amc(big, motion, skeleton, precision=6)
    (folder / "big.asf").write_bytes(asf.read_bytes())
    assert big.stat().st_size > 40e6
    return folder / "big.asf", big


def _writing(pid: int, folder: Path) -> bool:
    """Whether process ``pid`` has a file open in ``folder`` other than an input (the temporary output)."""
    try:
        fds = os.listdir(f"/proc/{pid}/fd")
    except OSError:
        return False
    for fd in fds:
        try:
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if link.startswith(str(folder) + "/") and ("(deleted)" in link or link.endswith(files.TMP_SUFFIX)):
            return True
    return False


@pytest.mark.parametrize("sig, code", [(signal.SIGKILL, -9), (signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_during_the_write(tmp_path, big_clip, sig, code):
    asf, amc = big_clip
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    target = out_dir / "out.amc"
    target.write_bytes(OLD)
    before = amc.stat().st_size, amc.stat().st_mtime_ns
    p = cli("interpolate", asf, amc, "-m", "slerp", "-N", 10, "--digits", "0", "-o", target)
    deadline = time.monotonic() + 300
    while not _writing(p.pid, out_dir):
        assert p.poll() is None, p.communicate()[1]  # finished before the write was seen
        assert time.monotonic() < deadline
        time.sleep(0.001)
    p.send_signal(sig)
    _out, err = p.communicate(timeout=120)
    assert p.returncode == code, err
    if sig != signal.SIGKILL:
        lines = err.strip().splitlines()
        assert "Traceback" not in err and lines[-1].startswith("cli.py interpolate: "), err
        assert ("SIGINT" if sig == signal.SIGINT else "SIGTERM") in lines[-1]
    assert target.read_bytes() == OLD
    assert _listing(out_dir) == ["out.amc"]  # no temporary file, even after SIGKILL
    assert (amc.stat().st_size, amc.stat().st_mtime_ns) == before


@pytest.mark.parametrize("link", ["same", "symlink", "hardlink"])
@pytest.mark.parametrize("which", ["amc", "asf"])
def test_output_that_is_an_input_is_refused(tmp_path, run_clip, which, link):
    asf, amc = (tmp_path / "r.asf", tmp_path / "r.amc")
    for src, dst in zip(run_clip, (asf, amc), strict=True):
        dst.write_bytes(src.read_bytes())
    victim = amc if which == "amc" else asf
    original = victim.read_bytes()
    out = victim
    if link == "symlink":
        out = tmp_path / "sym.out"
        out.symlink_to(victim)
    elif link == "hardlink":
        out = tmp_path / "hard.out"
        os.link(victim, out)
    p = cli("interpolate", asf, amc, "-o", out)
    _out, err = p.communicate(timeout=120)
    assert p.returncode == 2 and "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("cli.py interpolate: error: ") and "input" in err
    assert victim.read_bytes() == original and asf.exists() and amc.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(files.TMP_SUFFIX)]


# --- Blender's export ---------------------------------------------------------------------------------


def _import_sample(bpy, folder: Path):
    for name in ("sample.asf", "sample.amc"):
        (folder / name).write_bytes((SAMPLES / name).read_bytes())
    bpy.ops.import_anim.asf(filepath=str(folder / "sample.asf"), directory=str(folder),
                            files=[{"name": "sample.asf"}, {"name": "sample.amc"}])  # fmt: skip
    return folder / "sample.asf", folder / "sample.amc"


def test_blender_export_full_disk_keeps_the_old_file(blender, full_disk, tmp_path):
    bpy, _ext = blender
    _import_sample(bpy, tmp_path)
    target = full_disk / "out.amc"
    target.write_bytes(OLD)
    with pytest.raises(RuntimeError, match="No space left"):
        bpy.ops.export_anim.amc(filepath=str(target))
    assert target.read_bytes() == OLD and _listing(full_disk) == ["out.amc"]


def test_blender_export_refuses_its_inputs(blender, tmp_path):
    bpy, _ext = blender
    asf, amc = _import_sample(bpy, tmp_path)
    originals = {p: p.read_bytes() for p in (asf, amc)}
    (tmp_path / "sym.amc").symlink_to(amc)
    os.link(asf, tmp_path / "hard.amc")
    for out in (amc, asf, tmp_path / "sym.amc", tmp_path / "hard.amc"):
        with pytest.raises(RuntimeError, match="input"):
            bpy.ops.export_anim.amc(filepath=str(out))
    assert {p: p.read_bytes() for p in originals} == originals
    ok = tmp_path / "new.amc"
    assert bpy.ops.export_anim.amc(filepath=str(ok)) == {"FINISHED"}
    assert read_amc(ok, read_asf(asf)).n_frames == read_amc(amc, read_asf(asf)).n_frames
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(files.TMP_SUFFIX)]
