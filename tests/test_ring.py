"""Finite mixed ring: equilibrium, Jacobian, eigenvalues, agreement with platoon criteria."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from stabtools.core.errors import EquilibriumError, ParameterError
from stabtools.linear.ring import (
    ACC,
    ATTACKED,
    HDV,
    Ring,
    Vehicle,
    analyze_ring,
    mixed_ring,
    ring_eigenvalues,
    ring_equilibrium,
    ring_jacobian,
)
from stabtools.linear.systems import string_transfer_function
from stabtools.linear.transfer import platoon_peak_gain
from stabtools.models.laws import idm, ovrv


def idm_gap(v, v0=30.0, T=1.5, s0=2.0):
    return (s0 + v * T) / np.sqrt(1 - (v / v0) ** 4)


def test_all_idm_ring_equilibrium_matches_independent_root():
    # 40 IDM vehicles on 1400 m: 40 s_e(v) = 1400 - 40*5 = 1200  ->  s_e = 30 m; brentq on the textbook s_e.
    ring = mixed_ring(40, 1400.0, acc_every=0)
    eq = ring_equilibrium(ring)
    ref = brentq(lambda v: idm_gap(v) - 30.0, 0.0, 29.999, xtol=1e-14)
    assert eq.speed == pytest.approx(ref, rel=1e-11)
    assert np.allclose(eq.gaps, 30.0, rtol=1e-11)


def test_paper_mixed_ring_equilibrium():
    # Independent: 32 IDM + 8 OVRV gaps sum to 1200 m.
    ring = mixed_ring()
    assert ring.labels.count(ACC) == 8 and ring.labels.count(HDV) == 32
    eq = ring_equilibrium(ring)
    ref = brentq(lambda v: 32 * idm_gap(v) + 8 * (21.51 + 2.5 * v) - 1200.0, 0.0, 29.9, xtol=1e-14)
    assert eq.speed == pytest.approx(ref, rel=1e-11)
    assert eq.gaps.sum() == pytest.approx(1200.0, rel=1e-12)


def test_layout_and_attacked_every():
    ring = mixed_ring(attack="type1", attack_params={"delta": 0.05}, attacked_every=2)
    acc_idx = [i for i, lab in enumerate(ring.labels) if lab != HDV]
    assert acc_idx == [4, 9, 14, 19, 24, 29, 34, 39]
    assert [ring.labels[i] for i in acc_idx] == [ATTACKED, ACC] * 4
    assert ring.vehicles[4].params["delta"] == 0.05


@pytest.mark.parametrize("beta", [(0.05, 0.1, -0.125), (0.1037, 0.4802, -0.184), (0.2, 0.3, -0.5)])
@pytest.mark.parametrize("m", [5, 12, 40])
def test_homogeneous_ring_eigenvalues_match_dispersion_relation(beta, m):
    # Analytic: lambda^2 + (b2 - b3) lambda + b1 = (b2 lambda + b1) e^{2 pi i k / m}, k = 0..m-1; k = 0 gives
    # lambda in {0, b3}; the neutral 0 is removed.
    b1, b2, b3 = beta
    roots = []
    for k in range(m):
        z = np.exp(2j * np.pi * k / m)
        roots.extend(np.roots([1.0, (b2 - b3) - b2 * z, b1 - b1 * z]))
    roots = np.array(roots)
    roots = np.delete(roots, np.argmin(np.abs(roots)))
    ev = ring_eigenvalues(np.array([beta] * m))
    assert ev.size == 2 * m - 1
    for r in roots:
        assert np.min(np.abs(ev - r)) < 1e-8


def test_jacobian_has_single_neutral_mode():
    beta = np.array([(0.05, 0.1, -0.125)] * 4 + [(0.1, 0.5, -0.2)] * 6)
    full = np.linalg.eigvals(ring_jacobian(beta))
    assert np.sum(np.abs(full) < 1e-10) == 1
    reduced = ring_eigenvalues(beta)
    assert reduced.size == 19 and np.min(np.abs(reduced)) > 1e-6


def test_mixed_ring_eigenvalues_satisfy_product_of_G_equal_one():
    res = analyze_ring(mixed_ring(attack="type2", attack_params={"delta1": 0.4, "delta2": -0.3}))
    tfs = [string_transfer_function(*b) for b in res.beta]
    for lam in res.eigenvalues[:10]:
        prod = np.prod([complex(g(lam)) for g in tfs])
        assert abs(prod - 1) < 1e-6


def periodic_ring(pattern_hdv: int, n_periods: int, gap_total_per_vehicle: float, **acc_params):
    vehicles = []
    for _ in range(n_periods):
        vehicles += [Vehicle(idm(), {}, HDV)] * pattern_hdv + [Vehicle(ovrv(), acc_params, ACC)]
    m = len(vehicles)
    return Ring(tuple(vehicles), m * (5.0 + gap_total_per_vehicle))


@pytest.mark.parametrize(
    "gap, acc_params",
    [
        (30.0, {}),  # unstable
        (18.0, {}),  # unstable
        (25.0, {"k2": 0.2}),  # unstable
        (30.0, {"tau": 1.5}),  # unstable
        (30.0, {"k2": 0.6}),  # stable
        (60.0, {}),  # stable although the ACC's own lambda2 = 0.76 > 0
        (45.0, {}),  # stable
        (100.0, {"k2": 0.6}),  # stable
    ],
)
def test_large_mixed_ring_sign_agrees_with_platoon_criterion(gap, acc_params):
    # For a long ring the modes fill the frequency axis: unstable iff one period of the pattern amplifies
    # some frequency (platoon peak gain > 1).
    ring = periodic_ring(4, 40, gap, **acc_params)  # m = 200
    res = analyze_ring(ring)
    period = res.beta[:5]
    amplifies = platoon_peak_gain(period).hinf_norm > 1 + 1e-9
    assert res.stable == (not amplifies)


def test_ring_summary_keys_and_unstable_paper_ring():
    s = analyze_ring(mixed_ring()).summary()
    for key in ("equilibrium_speed", "gaps", "max_real_eig", "stable", "per_vehicle_lambda2"):
        assert key in s
    assert s["stable"] is False  # the paper's unattacked mixed ring oscillates (ACC lambda2 = 0.76)
    assert analyze_ring(mixed_ring(acc_every=0)).stable  # all-IDM ring at 30 m gaps is stable


def test_ring_errors():
    with pytest.raises(EquilibriumError, match="impossible ring"):
        mixed_ring(40, 150.0)
    with pytest.raises(EquilibriumError, match="at standstill"):
        ring_equilibrium(mixed_ring(40, 250.0))  # 200 m of cars, 50 m of gaps < 40 * 2 m IDM jam gaps
    with pytest.raises(ParameterError, match="vehicles"):
        mixed_ring(1)
    with pytest.raises(ParameterError, match="acc_every"):
        mixed_ring(acc_every=-1)
    with pytest.raises(ParameterError, match="unknown attack"):
        mixed_ring(attack="type3")


def _shipped_laws():
    from stabtools.models.attacks import ATTACKS, attack_model
    from stabtools.models.catalog import MODELS

    base = [build() for build in MODELS.values()]
    return base + [attack_model(ovrv(), a) for a in ATTACKS]


@pytest.mark.parametrize("model", _shipped_laws(), ids=lambda m: m.name)
def test_ring_gap_sum_is_equilibrium_gap_to_the_bit(model):
    # Independent computation: equilibrium_gap(strict=False), the public function ring_equilibrium evaluated at
    # every bisection step before its classes were grouped once; the grouped sum must give the same floats
    # (ring_equilibrium then reproduces its earlier roots exactly), also outside the domain (v < 0, NaN, v >= v0).
    from stabtools.linear.equilibrium import equilibrium_gap
    from stabtools.linear.ring import _GapSum

    ring = Ring((Vehicle(idm(), label=HDV), Vehicle(model, label=ACC), Vehicle(model, label=ACC)), 1.0e5)

    def reference(v):
        out = np.zeros_like(v)
        for veh, count in ((ring.vehicles[0], 1), (ring.vehicles[1], 2)):
            g = equilibrium_gap(veh.model, v, veh.params, strict=False)
            out = out + count * np.where(np.isnan(g), np.inf, g)
        return out

    speeds = np.concatenate([[-1.0, np.nan, 0.0, 1e-6], np.linspace(0.01, 40.0, 97), [np.inf]])
    total = _GapSum(ring)
    np.testing.assert_array_equal(total(speeds), reference(speeds))
    for v in speeds:  # the bisection's one-element arrays (numpy's SIMD loops may round a longer array apart)
        np.testing.assert_array_equal(total(np.array([v])), reference(np.array([v])))


def test_mixed_ring_shares_one_vehicle_per_class_and_analyses_like_distinct_vehicles():
    # One frozen Vehicle per class (parameters resolved once); the independent reference is the same ring built
    # vehicle by vehicle with distinct Vehicle objects: the equilibrium and eigenvalues must be the same floats.
    ring = mixed_ring(40, 1400.0, attack="type2", attack_params={"delta1": 0.3, "delta2": -0.2})
    by_label = {}
    for veh in ring.vehicles:
        by_label.setdefault(veh.label, set()).add(id(veh))
    assert {k: len(v) for k, v in by_label.items()} == {HDV: 1, ACC: 1, ATTACKED: 1}
    distinct = Ring(tuple(Vehicle(v.model, dict(v.params), v.label) for v in ring.vehicles), ring.length)
    a, b = analyze_ring(ring), analyze_ring(distinct)
    assert a.speed == b.speed
    np.testing.assert_array_equal(a.eigenvalues, b.eigenvalues)


def _saturating_ring(delta):
    # a saturating ACC (|f| <= k1 e = 0.5 m/s^2 from the gap term) under a Type I gain delta: its equilibrium
    # gap s0 + h v - e atanh(delta v / (k1 e)) exists only below v = k1 e / delta and falls to 0 before that
    from stabtools.models.laws import custom_model

    acc = custom_model("k1*e*tanh((s - s0 - h*v)/e) + k2*dv", {"k1": 0.1, "e": 5, "s0": 5, "h": 1.5, "k2": 0.5})
    return mixed_ring(20, 700.0, acc=acc, acc_every=2, attack="type1", attack_params={"delta": delta})


def _gap_sums(ring, speeds):
    # Independent computation: each vehicle's equilibrium_gap(strict=False) at every speed (NaN: none)
    from stabtools.linear.equilibrium import equilibrium_gap

    return np.sum([equilibrium_gap(v.model, speeds, v.params, strict=False) for v in ring.vehicles], axis=0)


def test_ring_equilibrium_is_no_jump_where_a_gap_stops_existing():
    # delta = 0.08: the attacked ACCs' gaps exist only below 6.25 m/s; on a dense grid of the speeds where every
    # gap exists the gaps never add up to the 600 m free (the former result was a "root" at 6.21 m/s, where
    # the sum jumps from 203 m to "infinite" as the attacked gap reaches 0)
    ring = _saturating_ring(0.08)
    sums = _gap_sums(ring, np.linspace(0.0, 6.25, 20001))
    assert np.nanmax(sums) < ring.free_length - 100.0
    with pytest.raises(EquilibriumError, match="no positive equilibrium gap"):
        ring_equilibrium(ring)
    # delta = 0.02 (the attacked gap exists up to 25 m/s): a true equilibrium, gaps summing to the free length
    ok = _saturating_ring(0.02)
    eq = ring_equilibrium(ok)
    assert abs(_gap_sums(ok, np.array([eq.speed]))[0] - ok.free_length) < 1e-9
    assert eq.gaps.min() > 0


def test_batched_equilibria_agree_on_rings_without_equilibrium():
    from stabtools.sim.api import InitialCondition, simulate
    from stabtools.sim.initial import ring_equilibria

    speeds, gaps = ring_equilibria([_saturating_ring(0.08), _saturating_ring(0.02)])
    assert np.isnan(speeds[0]) and np.all(np.isnan(gaps[0]))
    assert abs(speeds[1] - ring_equilibrium(_saturating_ring(0.02)).speed) < 1e-12
    with pytest.raises(EquilibriumError, match="no equilibrium"):
        simulate(_saturating_ring(0.08), duration=1.0, initial=InitialCondition(), engine="numpy")
