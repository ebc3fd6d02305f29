"""The embedded sample: reproducible byte for byte, and as hard as promised."""

import subprocess
import sys

import numpy as np
from conftest import SAMPLES


def test_generator_reproduces_the_committed_files(tmp_path):
    subprocess.run(
        [sys.executable, str(SAMPLES / "make_sample.py"), str(tmp_path)], check=True, capture_output=True
    )
    for name in ("sample.asf", "sample.amc"):
        assert (tmp_path / name).read_bytes() == (SAMPLES / name).read_bytes(), name


def _channels(bone):
    """Values of one bone's lines in sample.amc, read independently of the parser."""
    rows = [
        line.split()[1:]
        for line in (SAMPLES / "sample.amc").read_text().splitlines()
        if line.startswith(bone + " ")
    ]
    return np.array(rows, dtype=float)


def test_sample_stresses_interpolation():
    frames = [ln for ln in (SAMPLES / "sample.amc").read_text().splitlines() if ln.isdigit()]
    assert len(frames) == 480  # 4 s at 120 fps
    root = _channels("root")
    assert np.ptp(root[:, 4]) > 360  # root spin past 360°
    assert np.abs(_channels("lhumerus")[:, 1]).max() > 85  # near gimbal lock (middle angle)
    wrist = _channels("rwrist")[:, 0]
    assert wrist.min() < -140 and wrist.max() > 180  # 1-dof swing past ±180°
    asf = (SAMPLES / "sample.asf").read_text()
    orders = {line.split()[-1] for line in asf.splitlines() if line.strip().startswith("axis ")}
    assert orders - {"XYZ"}  # a bone whose axis order is not XYZ
