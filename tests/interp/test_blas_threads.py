"""parallel.blas_threads: one OpenBLAS thread inside the block, the count restored after (also on error)."""

from __future__ import annotations

import numpy as np
import pytest

from mocap_interp.parallel import blas_threads


def test_single_thread_inside_and_restored_after():
    before = blas_threads.threads()
    if before is None:
        pytest.skip("numpy's BLAS is not a bundled OpenBLAS here")
    with blas_threads.single_thread():
        assert blas_threads.threads() == 1
        a = np.arange(64.0).reshape(8, 8)
        np.testing.assert_allclose(a @ np.eye(8), a)
    assert blas_threads.threads() == before
    with pytest.raises(RuntimeError), blas_threads.single_thread():
        raise RuntimeError("inside")
    assert blas_threads.threads() == before
