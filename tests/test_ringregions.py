"""Ring-level attack sets versus the paper's per-vehicle sets (issue 3, item 5)."""

from __future__ import annotations

import numpy as np
import pytest

from stabtools.linear.ring import analyze_ring, mixed_ring
from stabtools.regions.ringscan import paper_ring_factory, ring_attack_scan


@pytest.fixture(scope="module")
def type1_scan():
    return ring_attack_scan(paper_ring_factory("type1"), "delta", np.linspace(-0.12, 0.12, 13))


def test_baseline_is_unattacked_ring(type1_scan):
    assert type1_scan.baseline == pytest.approx(analyze_ring(mixed_ring()).max_real_eig, rel=1e-12)


def test_type1_ring_degrading_set_starts_at_zero(type1_scan):
    # max Re(eig) increases monotonically with delta on the paper's ring (checked on the grid), so the
    # ring-degrading set inside [-0.12, 0.12] is (0, 0.12]: its lower end is the unattacked point.
    assert np.all(np.diff(type1_scan.max_real_eig) > 0)
    (lo, hi), = type1_scan.degrading_intervals
    assert lo == pytest.approx(0.0, abs=1e-8) and hi == pytest.approx(0.12)


def test_ring_stays_unstable_where_the_attacked_acc_alone_is_stable(type1_scan):
    # Per-vehicle (eq. 3.8): the attacked ACC's lambda2 < 0 for delta < delta* = tau k1 + k2 - sqrt(k2^2 + 2 k1).
    k1, k2, tau = 0.05, 0.10, 2.5
    delta_star = tau * k1 + k2 - np.sqrt(k2**2 + 2 * k1)
    below = type1_scan.values < delta_star
    assert below.any()
    assert np.all(type1_scan.attacked_lambda2[below] < 0)
    # ... yet the ring (other ACCs unattacked, lambda2 = 0.76) stays unstable over the whole sweep.
    assert type1_scan.unstable_intervals == [(-0.12, 0.12)]


def test_type2_scan_along_delta2():
    scan = ring_attack_scan(paper_ring_factory("type2"), "delta2", np.linspace(-0.7, 0.8, 6), fixed={"delta1": 0.0})
    # eq. 4.6: d(lambda2_hat)/d(delta2) < 0 per vehicle; the ring's growth rate also falls with delta2.
    assert np.all(np.diff(scan.attacked_lambda2) < 0)
    assert np.all(np.diff(scan.max_real_eig) < 0)
    assert scan.to_json()["gain"] == "delta2"


def test_scan_records_gains_without_equilibrium():
    # A saturated ACC, f = k1 e tanh((s - s0 - h v)/e) + k2 dv + delta v, has no equilibrium once
    # delta v > k1 e (the tanh cannot cancel it) at the speed the ring constraint needs: such gains are
    # reported (NaN), not raised.
    from stabtools.linear.ring import mixed_ring
    from stabtools.models.laws import custom_model

    acc = custom_model("k1*e*tanh((s - s0 - h*v)/e) + k2*dv", {"k1": 0.1, "e": 5.0, "s0": 5.0, "h": 1.5, "k2": 0.5})

    def factory(gains):
        return mixed_ring(20, 700.0, acc_every=2, acc=acc, attack="type1", attack_params=gains)

    # Four gains suffice for the claim (each costs a ring equilibrium of a numerically solved law): the
    # attacked ACC's equilibrium gap is s0 + h v - e artanh(delta v / (k1 e)) (v < k1 e / delta), so at
    # delta = 0.06 and 0.10 the ring's free 600 m can no longer be filled (the gaps total at most ~260 m at
    # 0.06), at -0.02 and -0.01 they can.  (Both of those lie below the unattacked growth rate: no interval
    # end between them to refine.)
    scan = ring_attack_scan(factory, "delta", [-0.02, -0.01, 0.06, 0.10])
    assert scan.no_equilibrium and min(scan.no_equilibrium) > 0
    missing = np.isin(scan.values, scan.no_equilibrium)
    assert np.all(np.isnan(scan.max_real_eig[missing])) and np.all(np.isfinite(scan.max_real_eig[~missing]))
    assert scan.to_json()["no_equilibrium"] == scan.no_equilibrium
