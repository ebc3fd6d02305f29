import numpy as np
import pytest

from mocap_interp.interp import keyframes


def test_uniform_mocapplayer_rule():
    s = keyframes.uniform(100, 9, keep_last=False)
    assert list(s.keys) == list(range(0, 100, 10))  # 0..90; 91..99 copied
    assert s.copied.sum() == 9 and s.copied[91:].all()
    assert s.dropped.sum() == 9 * 9
    np.testing.assert_allclose(s.t[11:20], np.arange(1, 10) / 10)
    assert np.all(s.segment[11:20] == 1)


def test_uniform_keep_last():
    s = keyframes.uniform(100, 9)
    assert list(s.keys) == list(range(0, 100, 10)) + [99]
    assert not s.copied.any()
    np.testing.assert_allclose(s.t[91:99], np.arange(1, 9) / 9)  # own shorter segment
    assert np.all(s.segment[91:99] == 9)
    assert s.dropped.sum() == 100 - 11


def test_multiple_of_step_reads_no_past_end():
    s = keyframes.uniform(101, 9, keep_last=False)  # last key exactly at F-1
    assert s.keys[-1] == 100 and not s.copied.any()
    assert keyframes.uniform(101, 9).n_keys == 11


def test_n0_keeps_everything():
    s = keyframes.uniform(50, 0)
    assert s.n_keys == 50 and not s.dropped.any() and not s.copied.any()


@pytest.mark.parametrize("n", [49, 50, 500])
def test_n_beyond_clip(n):
    s = keyframes.uniform(50, n)
    assert list(s.keys) == [0, 49]
    assert s.dropped.sum() == 48
    m = keyframes.uniform(50, n, keep_last=False)
    assert list(m.keys) == [0] and m.copied.sum() == 49 and not m.dropped.any()


def test_single_frame():
    s = keyframes.uniform(1, 5)
    assert list(s.keys) == [0] and not s.dropped.any()


def test_explicit():
    s = keyframes.explicit([30, 5, 12, 12], 40)
    assert list(s.keys) == [5, 12, 30]
    assert s.copied[:5].all() and s.copied[31:].all() and s.copied.sum() == 5 + 9
    assert s.dropped.sum() == 6 + 17
    np.testing.assert_allclose(s.t[13], 1 / 18)
    assert s.segment[13] == 1 and s.segment[11] == 0
    assert list(s.segment_lengths) == [7, 18]
    assert s.is_key.sum() == 3
    with pytest.raises(ValueError):
        keyframes.explicit([0, 40], 40)
    with pytest.raises(ValueError):
        keyframes.explicit([], 40)
    with pytest.raises(ValueError):
        keyframes.uniform(10, -1)
