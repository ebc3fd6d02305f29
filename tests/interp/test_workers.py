"""parallel.workers: pieces in threads give what the calling thread alone gives, and errors come through."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import MOCAP, need_shared

from mocap_interp.interp import key_placement as KP
from mocap_interp.interp import segment_costs as SC
from mocap_interp.interp.channels import Channels
from mocap_interp.interp.error_model import AmcErrorModel
from mocap_interp.io_asf_amc.amc import read_amc
from mocap_interp.io_asf_amc.asf import read_asf
from mocap_interp.parallel import workers


def test_parts_cover_every_item_once(monkeypatch):
    monkeypatch.setenv("MOCAP_INTERP_THREADS", "3")
    assert workers.count() == 3
    parts = workers.interleaved(range(10))
    assert parts == [[0, 3, 6, 9], [1, 4, 7], [2, 5, 8]]
    assert workers.run(sum, parts) == [18, 12, 15]


def test_an_error_in_a_part_is_raised(monkeypatch):
    monkeypatch.setenv("MOCAP_INTERP_THREADS", "2")

    def fail_on_odd(part):
        if part[0] % 2:
            raise ValueError(f"part {part}")
        return part

    with pytest.raises(ValueError, match=r"part \[1, 3\]"):
        workers.run(fail_on_odd, workers.interleaved(range(4)))


def test_threads_give_the_single_thread_tables_and_keys(monkeypatch):
    """The cost tables (POSES, CURVES; FREE, ALIGNED) on 131_04 and the CURVES keys on them, exactly."""
    asf, amc = need_shared(MOCAP / "131-dance.asf"), need_shared(MOCAP / "131_04-dance.amc")
    skeleton = read_asf(asf)
    channels = Channels.from_motion(skeleton, read_amc(amc, skeleton))
    values = np.asarray(AmcErrorModel(skeleton, channels).values)[:400]
    lengths = SC.default_lengths("CURVES", *values.shape, target=int(0.048 * values.size))
    weights = np.linspace(0.5, 2.0, values.shape[1])
    slopes = np.gradient(values, axis=0)

    def everything():
        tables = [
            table(values, lengths, weights, segments=segments)
            for table in (SC.pose_costs, SC.curve_costs)
            for segments in (SC.FREE, SC.Aligned(slopes))
        ]
        dp = KP.CurvesDP(tables[-1], lengths)
        lams = np.array([1e-5, 1e-3]) * KP.lambda_scale(tables[-1])
        return tables, dp.counts(lams), dp.keys(lams)

    monkeypatch.setenv("MOCAP_INTERP_THREADS", "1")
    alone = everything()
    monkeypatch.setenv("MOCAP_INTERP_THREADS", "3")
    threaded = everything()
    for a, b in zip(alone[0], threaded[0], strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(alone[1], threaded[1])
    for ka, kb in zip(alone[2], threaded[2], strict=True):
        for a, b in zip(ka, kb, strict=True):
            np.testing.assert_array_equal(a, b)
