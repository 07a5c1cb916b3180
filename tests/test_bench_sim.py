"""The simulator benchmark's hand-written yardsticks compute the paper ring (their speed is a benchmark only)."""

from __future__ import annotations

import numpy as np
import pytest

from stabtools.bench import sim as B
from stabtools.sim.ckernel import c_available

pytestmark = pytest.mark.skipif(not c_available(), reason="no C compiler: the C yardsticks are not built")


def _state(rings=3, n=10, length=350.0):
    gap = (length - 5.0 * n) / n
    x = np.tile((n - 1 - np.arange(n)) * (gap + 5.0), rings)
    v = 10.0 + np.random.default_rng(1).normal(0.0, 0.3, rings * n)
    return x, v, np.array([i % 5 == 0 for i in range(n)])


@pytest.mark.parametrize("source", ["_YARD_C", "_YARD_CVEC", "_YARD_CLANE"])
def test_c_yardsticks_follow_the_plain_python_loop(source):
    # Independent computation: _paper_ring_euler in Python floats (the plain-loop baseline, IDM/OVRV written out
    # by hand). The C loop is the same statements (bit for bit); the vectorised and the lane ones multiply by
    # reciprocals (the lane one on 16 rings side by side), so they agree to rounding over 300 steps
    rings, n = (16 if source == "_YARD_CLANE" else 3), 10
    x0, v0, acc = _state(rings=rings)
    ref_x, ref_v = x0.tolist(), v0.tolist()
    B._paper_ring_euler(ref_x, ref_v, acc.tolist(), [0.0] * n, rings, n, 350.0, 5.0, 300, 0.1, 30.0)
    x, v = x0.copy(), v0.copy()
    B._c_yard(getattr(B, source))(x, v, acc, np.empty(n), rings, n, 350.0, 5.0, 300, 0.1, 30.0)
    if source == "_YARD_C":
        assert x.tolist() == ref_x and v.tolist() == ref_v
    else:
        np.testing.assert_allclose(v, ref_v, rtol=0, atol=1e-9)
        np.testing.assert_allclose(x, ref_x, rtol=1e-12, atol=1e-9)
    assert np.ptp(v) > 1e-3  # the ring moved (not a trivially equal standstill)
