"""The O(m p²) Bloch-block dt check against the exact dense eigen-solve of the 2m × 2m ring Jacobian.

Reference: ``_ring_modes_dense`` (the former default: the Jacobian of stabtools.linear.ring.ring_jacobian restricted
to Σ δs = 0, numpy.linalg.eigvals), itself checked against stabtools.linear.ring.ring_eigenvalues in tests/test_ring.py.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from stabtools.linear.ring import Ring, Vehicle, mixed_ring
from stabtools.models.laws import idm, ovrv
from stabtools.sim.initial import _equilibria, _ring_modes_dense, euler_dt_bound, ring_modes, ring_period


def _rings():
    # period 10 (every 2nd ACC attacked)
    yield mixed_ring(40, 1400.0, attack="type1", attack_params={"delta": 0.06})
    yield mixed_ring(40, 900.0, attack="type2", attack_params={"delta1": 0.4, "delta2": -0.3})
    yield mixed_ring(30, 2000.0, acc_every=3)
    yield mixed_ring(12, 600.0, acc_every=0)                                            # homogeneous: period 1
    rng = np.random.default_rng(3)                                                      # aperiodic: p = m
    yield Ring(tuple(Vehicle(ovrv(), {"k1": float(k)}) if k else Vehicle(idm())
                     for k in rng.choice([0, 0.05, 0.08], 14)), 800.0)


@pytest.mark.parametrize("ring", list(_rings()), ids=lambda r: f"m{r.size}")
def test_bloch_spectrum_and_bound_equal_dense(ring):
    beta = _equilibria((ring,))[2]
    fast, dense = ring_modes(beta)[0], _ring_modes_dense(beta)[0]
    assert fast.size == dense.size == 2 * ring.size - 1
    # same spectrum: every dense eigenvalue has a Bloch eigenvalue within 1e-9 (and vice versa by count)
    dist = np.abs(dense[:, None] - fast[None, :]).min(axis=1)
    assert dist.max() < 1e-9
    # the dt bound is the exact one (a valid bound: equal to the dense solve's to 1e-9 relative)
    assert euler_dt_bound(fast) == pytest.approx(euler_dt_bound(dense), rel=1e-9)


def test_period_detection():
    beta = _equilibria((mixed_ring(40, 1400.0, attack="type1", attack_params={"delta": 0.06}),))[2][0]
    assert ring_period(beta) == 10
    assert ring_period(_equilibria((mixed_ring(40, 1400.0),))[2][0]) == 5


def test_large_ring_check_is_fast():
    # issue 14 item 5: one ring of 4,000 vehicles; the dense solve would take > 900 s
    ring = mixed_ring(4000, 140000.0)
    beta = _equilibria((ring,))[2]
    t0 = time.process_time()
    ev = ring_modes(beta)[0]
    assert time.process_time() - t0 < 5.0
    assert ev.size == 7999 and np.isfinite(euler_dt_bound(ev))


def _bloch_modes_reference(cell, n):
    # the former _bloch_modes, kept verbatim as the reference: np.add.at and the SVD of the constraint row
    p = cell.shape[0]
    j = np.arange(p)
    prev = (j - 1) % p
    ph = np.exp(-2j * np.pi * np.arange(n) / n)
    lead = np.ones((n, p), dtype=complex)
    lead[:, 0] = ph
    blocks = np.zeros((n, 2 * p, 2 * p), dtype=complex)
    np.add.at(blocks, (slice(None), j, p + prev), lead)
    blocks[:, j, p + j] -= 1.0
    blocks[:, p + j, j] = cell[:, 0]
    np.add.at(blocks, (slice(None), p + j, p + prev), lead * cell[:, 1])
    blocks[:, p + j, p + j] += cell[:, 2] - cell[:, 1]
    w = np.zeros((1, 2 * p))
    w[0, :p] = 1.0
    q = np.linalg.svd(w)[2][1:].T
    ev0 = np.linalg.eigvals(q.T @ blocks[0].real @ q)
    if n == 1:
        return ev0
    return np.concatenate([ev0, np.linalg.eigvals(blocks[1:]).ravel()])


def _period_reference(beta):
    # the former ring_period: the cyclic shift by each divisor compared with np.roll
    m = beta.shape[0]
    return next(p for p in range(1, m + 1) if m % p == 0 and np.array_equal(beta, np.roll(beta, p, axis=0)))


@pytest.mark.parametrize("ring", [*_rings(), mixed_ring(40, 1400.0), mixed_ring(2, 80.0), mixed_ring(7, 300.0)],
                         ids=lambda r: f"m{r.size}")
def test_modes_bit_identical_to_the_former_code(ring):
    # Reference: the former code path (above), and a ring solved alone equals the same ring in a batch (which
    # goes through the de-duplicating batch path of ring_modes)
    from stabtools.sim.initial import _bloch_modes

    beta = _equilibria((ring,))[2]
    p = ring_period(beta[0])
    assert p == _period_reference(beta[0])
    np.testing.assert_array_equal(_bloch_modes(beta[0, :p], ring.size // p),
                                  _bloch_modes_reference(beta[0, :p], ring.size // p))
    other = _equilibria((mixed_ring(ring.size, 35.0 * ring.size + 3.0),))[2]
    alone, batch = ring_modes(beta)[0], ring_modes(np.concatenate([other, beta, other]))[1]
    np.testing.assert_array_equal(alone, batch)
    assert ring_modes(np.full_like(beta, np.nan)) == [None]


def test_period_detection_equals_roll_reference():
    # Reference: the np.roll comparison, on patterns with every divisor of m as their period (and perturbed)
    rng = np.random.default_rng(7)
    for m in (1, 2, 6, 12, 30, 40):
        for p in (d for d in range(1, m + 1) if m % d == 0):
            beta = np.tile(rng.integers(0, 3, (p, 3)).astype(float), (m // p, 1))
            assert ring_period(beta) == _period_reference(beta)
            beta[-1, 2] += 0.5
            assert ring_period(beta) == _period_reference(beta)
