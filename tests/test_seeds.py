"""``stabtools.core.seeds``: the batch's gap-noise rows equal ``numpy.random.default_rng([seed, 0]).normal(...)``.

Reference: numpy itself (``default_rng`` per seed), bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stabtools.core.seeds as seeds_mod
from stabtools.core.seeds import MIN_BATCH, fast_path_available, normal_rows


def reference(seeds, scales, m):
    return [np.random.default_rng([s, 0]).normal(0.0, sc, m) for s, sc in zip(seeds, scales, strict=True)]


def test_fast_path_is_available_with_this_numpy():
    assert fast_path_available()


@settings(max_examples=25, deadline=None)
@given(st.lists(st.integers(0, 2**32 - 1), min_size=MIN_BATCH, max_size=40),
       st.floats(0.01, 5.0), st.integers(1, 50))
def test_rows_equal_default_rng(seeds, scale, m):
    scales = [scale * (1 + (k % 3)) for k in range(len(seeds))]
    for got, ref in zip(normal_rows(seeds, scales, m), reference(seeds, scales, m), strict=True):
        np.testing.assert_array_equal(got, ref)


def test_vectorised_path_runs_and_others_fall_back(monkeypatch):
    calls = []
    real = np.random.default_rng
    monkeypatch.setattr(seeds_mod.np.random, "default_rng", lambda *a: calls.append(a) or real(*a))
    batch = list(range(MIN_BATCH)) + [np.int64(7), np.uint32(2**32 - 1)]
    rows = normal_rows(batch, [0.5] * len(batch), 9)
    assert calls == []  # hashed at once: no generator built per seed
    monkeypatch.setattr(seeds_mod.np.random, "default_rng", real)
    for got, ref in zip(rows, reference([int(s) for s in batch], [0.5] * len(batch), 9), strict=True):
        np.testing.assert_array_equal(got, ref)
    # a seed outside [0, 2**32), a bool and a small batch take default_rng, with its numbers
    for batch in (list(range(MIN_BATCH)) + [2**40], list(range(MIN_BATCH)) + [True], [3, 4]):
        got = normal_rows(batch, [0.3] * len(batch), 5)
        for g, r in zip(got, reference(batch, [0.3] * len(batch), 5), strict=True):
            np.testing.assert_array_equal(g, r)


def test_a_numpy_that_seeds_otherwise_falls_back(monkeypatch):
    # a changed hash constant stands for a numpy whose seeding differs: the self-check fails, default_rng runs
    fast_path_available.cache_clear()
    monkeypatch.setattr(seeds_mod, "_INIT_B", seeds_mod._INIT_B ^ 1)
    try:
        assert not fast_path_available()
        batch = list(range(MIN_BATCH))
        for g, r in zip(normal_rows(batch, [1.0] * len(batch), 4), reference(batch, [1.0] * len(batch), 4),
                        strict=True):
            np.testing.assert_array_equal(g, r)
    finally:
        fast_path_available.cache_clear()


@pytest.mark.parametrize("n", [MIN_BATCH, 300])
def test_batch_initial_state_is_unchanged(n):
    # the simulator's batch set-up: the same initial gaps as one ring at a time (each ring's own default_rng draw)
    from stabtools.linear.ring import mixed_ring
    from stabtools.sim.initial import InitialCondition, initial_state

    rings = [mixed_ring(12, 600.0)] * n
    ics = [InitialCondition(gap_noise=0.4, seed=3 * k + 1) for k in range(n)]
    pos, speed = initial_state(rings, ics)
    for b in (0, n // 2, n - 1):
        p1, v1 = initial_state([rings[b]], [ics[b]])
        np.testing.assert_array_equal(pos[b], p1[0])
        np.testing.assert_array_equal(speed[b], v1[0])
