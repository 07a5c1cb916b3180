"""The seed paper's numbers and claims, one test per equation / table / remark, organised by paper section.

Each test says where its reference comes from: the printed formula (transcribed by hand in
``stabtools.linear.closedforms.printed``), Table 1, or an independent derivation written out in the test.
Findings where the paper is wrong are listed in ``reports/paper-errata.md`` with the test that shows them.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from stabtools.linear import closedforms as cf
from stabtools.linear.closedforms import DELTA, DELTA1, DELTA2, K1, K2, TABLE1, TAU

# =====================================================================================================
# §3–§4 analytic claims (OVRV, eq. 3.3–3.23 and 4.1–4.20)
# =====================================================================================================


class _OnFirstUse:
    """Attribute access to ``make()``'s result, computed when a test first reads it, not at collection: the
    toolbox's derivation (``cf.derived()``, ~1.5 s of sympy) then runs only on the xdist worker that runs these
    tests (``cf.printed``/``cf.derived`` are cached, so every read sees the same objects)."""

    def __init__(self, make):
        self._make = make

    def __getattr__(self, name):
        return getattr(self._make(), name)


# one xdist worker derives them (not both: ``--dist loadgroup``)
pytestmark = pytest.mark.xdist_group("test_paper::closed_forms")
P1, D1 = _OnFirstUse(lambda: cf.printed().type1), _OnFirstUse(lambda: cf.derived().type1)
P2, D2 = _OnFirstUse(lambda: cf.printed().type2), _OnFirstUse(lambda: cf.derived().type2)
SQ = sp.sqrt(K2**2 + 2 * K1)
X = DELTA - TAU * K1  # β̃3
EPS = sp.Symbol("epsilon", positive=True)


def same(a, b) -> bool:
    return sp.simplify(sp.expand(a - b)) == 0


def lam1_numeric(delta, k1=0.05, k2=0.10, tau=2.5):
    """λ̃2 from the *printed* eq. 3.7 (an independent lambdification of the hand transcription)."""
    f = sp.lambdify((DELTA, K1, K2, TAU), P1.lambda2, "numpy")
    return f(np.asarray(delta, dtype=float), k1, k2, tau)


# -- §3.2 Type I: RDC and λ̃2 ----------------------------------------------------------------------


def test_eq3_3_to_3_5_beta_tilde():
    # printed (3.3)–(3.5) vs the toolbox's ∂F1/∂(s, Δv, v) of attacks.type1(ovrv())
    assert all(same(a, b) for a, b in zip(D1.beta, P1.beta, strict=True))


def test_eq3_6_rdc_bound_tau_k1():
    # β̃3 = δ − τk1 is increasing in δ, so β̃3 < 0 for all |δ| <= r iff r < τk1 (3.6)
    assert same(D1.rdc_bound, P1.rdc_bound)
    assert sp.diff(D1.beta[2], DELTA) == 1


def test_eq3_7_lambda2_tilde_first_form():
    assert same(D1.lambda2, P1.lambda2)


def test_eq3_7_second_printed_form_equals_first():
    assert same(P1.lambda2_partial, P1.lambda2)
    assert same(D1.lambda2_partial, P1.lambda2_partial)


def test_eq3_8_two_roots():
    assert {sp.simplify(r) for r in D1.roots} == {sp.simplify(r) for r in P1.roots}
    for root in P1.roots:  # each printed root is a zero of the printed numerator
        assert same(sp.numer(sp.together(P1.lambda2)).subs(DELTA, root), 0)
    # the larger root exceeds τk1 (RDC violated, "not feasible"): root − τk1 = k2 + √(k2²+2k1) > 0
    assert (P1.roots[0] - TAU * K1).is_positive


def test_fig3_sign_of_lambda2_tilde_on_rdc_side():
    # Independent factorisation: λ̃2 = k1 (x − x₋)(x − x₊) / (2x³), x = δ − τk1, x± = k2 ± √(k2²+2k1).
    xm, xp = K2 - SQ, K2 + SQ
    assert same(P1.lambda2, K1 * (X - xm) * (X - xp) / (2 * X**3))
    # For x < 0: (x − x₊) < 0 and x³ < 0, so sign λ̃2 = sign(x − x₋) = sign(δ − δ*):
    # λ̃2 >= 0 iff δ >= δ* (Fig. 3 caption)
    assert (xp > 0) == sp.true and same(P1.delta_star, TAU * K1 + xm)


def test_eq3_10_r1_and_minus_r1():
    assert same(D1.r1, P1.r1) and same(D1.minus_r1, P1.minus_r1)
    assert same(P1.r1, P1.delta_star)  # r1 := δ*


def test_eq3_11_equivalent_to_eq3_12():
    # τk1 − (−r1) = A − √B with A = 2τk1 + k2 > 0; (A − √B)(A + √B) = A² − B = 2k1 (2τ²k1 + 2τk2 − 1).
    a = 2 * TAU * K1 + K2
    lhs = P1.condition_3_11.lhs - P1.condition_3_11.rhs
    assert same(lhs, a - SQ)
    assert same(lhs * (a + SQ), 2 * K1 * P1.parameter_condition)
    assert (a + SQ).is_positive and K1.is_positive  # so (3.11) ⇔ (3.12) exactly, for any positive gains
    assert same(D1.parameter_condition, P1.parameter_condition)


def test_eq3_6_and_eq3_10b_always_compatible():
    # "(3.6) and (3.10b) can always be satisfied simultaneously": need some r >= max(r1, 0) with r < τk1.
    # τk1 − r1 = √(k2²+2k1) − k2 = 2k1 / (√(k2²+2k1) + k2) > 0, and τk1 > 0.
    gap = TAU * K1 - P1.r1
    assert same(gap * (SQ + K2), 2 * K1) and (SQ + K2).is_positive
    assert (TAU * K1).is_positive


def test_eq3_13_r_lower_is_abs_r1():
    assert same(D1.r_lower, P1.r_lower)
    # max{−r1, r1, 0} = |r1|: the 0 is redundant
    for vals in ({K1: 0.05, K2: 0.1, TAU: 2.5}, {K1: 0.5, K2: 0.5, TAU: 2.0}):
        assert float(P1.r_lower.subs(vals)) == pytest.approx(abs(float(P1.r1.subs(vals))), abs=1e-15)


def test_table1_delta_star_tau_k1_and_eq3_14():
    # Table 1 (k1 = 0.05, k2 = 0.10, τ = 2.5) as exact rationals
    assert sp.nsimplify(P1.rdc_bound.subs(TABLE1)) == sp.Rational(1, 8)  # τk1 = 0.125
    assert sp.simplify(P1.parameter_condition.subs(TABLE1)) == sp.Rational(1, 8)  # 2τ²k1 + 2τk2 − 1 = 0.125
    ds = sp.simplify(P1.delta_star.subs(TABLE1))
    assert same(ds, sp.Rational(9, 40) - sp.sqrt(11) / 10)  # τk1 + k2 − √(k2² + 2k1)
    assert cf.delta_star() == pytest.approx(float(ds), abs=1e-15)
    assert cf.rdc_bound() == pytest.approx(0.125, abs=1e-15)
    assert cf.parameter_condition() == pytest.approx(0.125, abs=1e-15)


def test_eq3_13_admissible_r_interval_table1():
    # Ω's admissible r-interval [max{−r1, r1, 0}, τk1) = [√11/10 − 9/40, 1/8) ≈ [0.10666, 0.125)
    lo, hi = cf.omega_r_interval_paper()
    assert lo == pytest.approx(float(sp.sqrt(11) / 10 - sp.Rational(9, 40)), abs=1e-15)
    assert hi == pytest.approx(0.125, abs=1e-15)


def test_text_after_eq3_14_lambda2_increases_beyond_delta_star():
    # dλ̃2/dδ = k1 h(x) / (2x⁴) with h(x) = 6k1 + 4k2 x − x² (derived here by hand, checked by sympy)
    h = 6 * K1 + 4 * K2 * X - X**2
    assert same(D1.dlambda2_ddelta, K1 * h / (2 * X**4))
    # h is concave (h'' = −2); h(0) = 6k1 > 0; h(x₋) = 2√B(√B − k2) > 0 (x₋ = δ* − τk1): h > 0 on [x₋, 0),
    # so λ̃2 increases on [δ*, τk1) — the claim holds on the RDC domain.
    xm = K2 - SQ
    assert sp.diff(h, DELTA, 2) == -2
    assert same(h.subs(DELTA, TAU * K1 + xm), 2 * SQ * (SQ - K2))
    assert ((SQ - K2) * (SQ + K2)).expand() == 2 * K1
    # ... but not globally: λ̃2 has a minimum at x = 2k2 − √(4k2² + 6k1) < x₋ (Table 1: δ ≈ −0.258)
    xmin = 2 * K2 - sp.sqrt(4 * K2**2 + 6 * K1)
    assert same(h.subs(DELTA, TAU * K1 + xmin), 0)
    assert float((xmin - xm).subs(TABLE1)) < 0


def test_eq3_15_delta_star_is_marginal_not_destabilising():
    # λ̃2(δ*) = 0 exactly: δ* itself is neutral, so the destabilising set is (δ*, r], not [δ*, r]
    assert same(P1.lambda2.subs(DELTA, P1.delta_star), 0)


def test_eq3_16_omega_matches_correct_set_for_table1_r_012():
    # §5.2 uses r = 0.12: paper's Ω = [δ*, 0.12]; correct set = [max(δ*, −r), min(r, τk1)) — the same here
    paper = cf.omega_interval_paper(r=0.12)
    correct = cf.omega_interval(r=0.12)
    assert paper == pytest.approx(correct, abs=1e-15)
    assert paper[0] == pytest.approx(cf.delta_star(), abs=0)


def test_eq3_10a_and_eq3_16_too_restrictive_when_baseline_unstable():
    # Erratum: r >= −r1 (3.10a) only puts the zero δ* inside Λ. Table 1, r = 0.05 < −r1 = 0.1067:
    # the paper's Ω is empty, yet λ̃2 > 0 on all of Λ = [−0.05, 0.05] (δ* = −0.1067 < −r).
    r = 0.05
    assert cf.omega_interval_paper(r=r) is None
    assert cf.omega_interval(r=r) == pytest.approx((-r, r))
    d = np.linspace(-r, r, 1001)
    assert np.all(lam1_numeric(d) > 0)  # printed eq. 3.7


def test_eq3_14_not_necessary_for_destabilising_attacks():
    # Erratum: with τ = 1 s (k1 = 0.05, k2 = 0.10) 2τ²k1 + 2τk2 − 1 = −0.7 < 0, so (3.16) gives no Ω,
    # yet every admissible δ (|δ| <= r < τk1 = 0.05) has λ̃2 > 0: the set is all of Λ.
    g = dict(k1=0.05, k2=0.10, tau=1.0)
    assert cf.parameter_condition(**g) == pytest.approx(-0.7)
    assert cf.omega_r_interval_paper(**g) is None
    assert cf.omega_interval_paper(**g, r=0.04) is None
    assert cf.omega_interval(**g, r=0.04) == pytest.approx((-0.04, 0.04))
    assert np.all(lam1_numeric(np.linspace(-0.04, 0.04, 801), 0.05, 0.10, 1.0) > 0)


def test_eq3_16_agrees_when_baseline_stable():
    # When the unattacked ACC is stable (δ* > 0), (3.14) holds automatically and the paper's Ω is right.
    g = dict(k1=0.5, k2=0.5, tau=2.0)  # δ* = 1 + 0.5 − √1.25 > 0, τk1 = 1
    assert cf.delta_star(**g) > 0 and cf.parameter_condition(**g) > 0
    assert cf.omega_interval_paper(**g, r=0.6) == pytest.approx(cf.omega_interval(**g, r=0.6))


# -- §3.3 degrading Type I attacks --------------------------------------------------------------------


def test_eq3_17_lambda2_unattacked():
    assert same(D1.lambda2_unattacked, P1.lambda2_unattacked)
    # independent simplification: λ2 = (2 − τ²k1 − 2τk2) / (2 k1 τ³): unstable iff τ²k1 + 2τk2 < 2
    assert same(P1.lambda2_unattacked, (2 - TAU**2 * K1 - 2 * TAU * K2) / (2 * K1 * TAU**3))


def test_remark5_1_lambda2_is_19_over_25():
    # Remark 5.1: λ2 > 0 without attack; exactly 19/25 = 0.76 for Table 1 (and speed-independent for OVRV)
    assert sp.simplify(P1.lambda2_unattacked.subs(TABLE1)) == sp.Rational(19, 25)
    assert cf.lambda2_unattacked() == pytest.approx(0.76, abs=1e-15)


def test_eq3_20_p_as_printed_equals_derived():
    assert same(D1.p, P1.p)


def test_eq3_19_to_3_20_p_negative_iff_degrading_on_rdc_domain():
    # λ̃2 − λ2 = p(δ) / (2 k1 τ³ (δ − τk1)³): exact identity; the factor is < 0 for δ < τk1 (δ = τk1 − ε),
    # so p < 0 ⇔ λ̃2 > λ2 exactly on the RDC domain (and the reverse for δ > τk1).
    factor = 1 / (2 * K1 * TAU**3 * X**3)
    assert same(P1.lambda2 - P1.lambda2_unattacked, factor * P1.p)
    assert factor.subs(DELTA, TAU * K1 - EPS).is_negative
    assert factor.subs(DELTA, TAU * K1 + EPS).is_positive


def test_eq3_21_degrading_set_table1_is_positive_delta():
    # p(δ) = δ q(δ) with q a quadratic whose discriminant is negative at Table 1 and leading coefficient
    # τ²k1 + 2τk2 − 2 = −19/16 < 0: q < 0, hence p < 0 ⇔ δ > 0: degrading attacks are exactly δ ∈ (0, r].
    q = sp.cancel(P1.p / DELTA)
    assert sp.Poly(q, DELTA).degree() == 2
    qt = sp.Poly(q.subs(TABLE1), DELTA)
    a, b, c = qt.all_coeffs()
    assert a == sp.Rational(-19, 16) and b**2 - 4 * a * c < 0
    (lo, hi), = cf.degrading_intervals(r=0.12)
    assert (lo, hi) == pytest.approx((0.0, 0.12), abs=1e-15)


def test_remark3_3_degrading_stronger_than_omega_when_unstable():
    # λ2 > 0: degrading (0, r] ⊂ Ω = [δ*, r] (Remark 3.3)
    (lo, hi), = cf.degrading_intervals(r=0.12)
    olo, ohi = cf.omega_interval(r=0.12)
    assert olo <= lo and hi <= ohi


def test_sec5_2_delta_range_inside_omega():
    # §5.2: δ ∈ [−0.10, 0.12] "ensuring (3.16)" with r = 0.12
    lo_r, hi_r = cf.omega_r_interval_paper()
    assert lo_r <= 0.12 < hi_r
    olo, ohi = cf.omega_interval_paper(r=0.12)
    assert olo <= -0.10 and 0.12 <= ohi
    assert np.all(lam1_numeric(np.linspace(-0.10, 0.12, 221)) > 0)


def test_remark5_1_omega_contains_stabilising_attacks():
    # Note: with λ2 > 0 unattacked, Ω ∩ {δ < 0} lowers λ2 (δ = −0.10 of Fig. 6a: λ̃2 ≈ 0.0096 < 0.76)
    assert 0 < lam1_numeric(-0.10) < cf.lambda2_unattacked()


# -- §4.1 Type II ---------------------------------------------------------------------------------------


def test_eq4_1_to_4_3_beta_hat():
    assert all(same(a, b) for a, b in zip(D2.beta, P2.beta, strict=True))
    assert (-P2.beta[2]).is_positive  # β̂3 = −τk1 < 0 always


def test_eq4_4_rdc():
    assert all(same(a, b) for a, b in zip(D2.rdc, P2.rdc, strict=True))


def test_eq4_5_lambda2_hat():
    assert same(D2.lambda2, P2.lambda2)


def test_eq4_6_dlambda2_ddelta2_negative():
    assert same(D2.dlambda2_ddelta2, P2.dlambda2_ddelta2)
    assert P2.dlambda2_ddelta2.subs(DELTA1, -1 + EPS).is_negative  # under (4.4)


def test_text_before_eq4_6_dlambda2_ddelta1_indefinite():
    # ∂λ̂2/∂δ1 = (4(1+δ1) − τ²k1 − 2τk2(1+δ2)) / (2k1τ³) (hand derivation): both signs inside the RDC domain
    hand = (4 * (1 + DELTA1) - TAU**2 * K1 - 2 * TAU * K2 * (1 + DELTA2)) / (2 * K1 * TAU**3)
    assert same(D2.dlambda2_ddelta1, hand)
    g = D2.dlambda2_ddelta1.subs(TABLE1)
    assert g.subs({DELTA1: sp.Rational(-9, 10), DELTA2: 0}) < 0 < g.subs({DELTA1: 0, DELTA2: 0})


def test_eq4_14_theta_is_half_plane_and_sec5_3_box_inside():
    # λ̂2 = (1+δ1)/(τ³k1) · [(1+δ1) − τ²k1/2 − τk2(1+δ2)]: under (4.4), λ̂2 > 0 ⇔ δ1 > τ²k1/2 + τk2(1+δ2) − 1
    lin = (1 + DELTA1) - TAU**2 * K1 / 2 - TAU * K2 * (1 + DELTA2)
    assert same(P2.lambda2, (1 + DELTA1) / (TAU**3 * K1) * lin)
    # §5.3 box δ1 ∈ [−0.3, 0.8], δ2 ∈ [−0.7, 0.8]: lin is linear, so its minimum is at a corner
    q = sp.Rational
    corners = [(a, b) for a in (q(-3, 10), q(4, 5)) for b in (q(-7, 10), q(4, 5))]
    vals = [lin.subs(TABLE1).subs({DELTA1: a, DELTA2: b}) for a, b in corners]
    assert min(vals) == sp.Rational(3, 32)  # at (−0.3, 0.8): 0.7 − 0.15625 − 0.45 = 0.09375 > 0
    assert all(1 + a > 0 and 1 + b > 0 for a, b in corners)  # (4.4)


def test_sec5_3_larger_delta1_smaller_delta2_increase_lambda2_hat_on_box():
    # §5.3: "a larger positive δ1 and a smaller negative δ2 tend to result in a greater λ̂2": on the box,
    # ∂λ̂2/∂δ1 > 0 (linear, check corners) and ∂λ̂2/∂δ2 < 0.
    g = D2.dlambda2_ddelta1.subs(TABLE1)
    for a in (-0.3, 0.8):
        for b in (-0.7, 0.8):
            assert g.subs({DELTA1: a, DELTA2: b}) > 0
            assert P2.dlambda2_ddelta2.subs(TABLE1).subs(DELTA1, a) < 0


def test_fig4_domain_includes_rdc_violations():
    # Fig. 4 plots −1 <= δj <= 1; at δ1 = −1 (or δ2 = −1), β̂1 (β̂2) = 0 violates (4.4)
    assert P2.beta[0].subs(DELTA1, -1) == 0 and P2.beta[1].subs(DELTA2, -1) == 0


# -- §4.2 degrading Type II attacks ---------------------------------------------------------------------


def test_eq4_16_theta_as_printed_equals_derived():
    assert same(D2.theta, P2.theta)


def test_eq4_15_to_4_16_theta_positive_iff_degrading():
    # λ̂2 − λ2 = θ / (2τ³k1) exactly; the factor is a positive constant (its sign is fixed, δ-free),
    # so θ > 0 ⇔ λ̂2 > λ2 everywhere, not only on the RDC domain.
    assert same(P2.lambda2 - P2.lambda2_unattacked, P2.theta / (2 * TAU**3 * K1))
    assert same(cf.theta_factor_expr(), 1 / (2 * TAU**3 * K1))
    assert cf.theta_factor_expr().is_positive


def test_eq4_17_dtheta_ddelta2():
    assert same(D2.dtheta_ddelta2, P2.dtheta_ddelta2)
    assert same(sp.diff(P2.theta, DELTA2), P2.dtheta_ddelta2)


def test_text_after_eq4_17_sign_is_not_indefinite():
    # Erratum: "the sign of ∂θ/∂δ2 is indefinite" right after (4.17) shows −2τk2(1+δ1) < 0; on (4.4) it is
    # always negative. The indefinite one is ∂θ/∂δ1 = 4δ1 − 2τk2δ2 − (τ²k1 + 2τk2 − 4).
    assert P2.dtheta_ddelta2.subs(DELTA1, -1 + EPS).is_negative
    assert same(D2.dtheta_ddelta1, 4 * DELTA1 - 2 * TAU * K2 * DELTA2 - (TAU**2 * K1 + 2 * TAU * K2 - 4))
    g = D2.dtheta_ddelta1.subs(TABLE1)
    assert g.subs({DELTA1: sp.Rational(-9, 10), DELTA2: 0}) < 0 < g.subs({DELTA1: 0, DELTA2: 0})


# -- §5.3.1 / §6 re-examined with the ring's linear growth rate (errata E8-E10) ----------------------------------


def test_sec5_3_1_delta1_growth_rate_not_monotone():
    import numpy as np

    from stabtools.linear.ring import analyze_ring
    from stabtools.regions.ringscan import paper_ring_factory

    fac = paper_ring_factory("type2")
    d1s = np.array([-0.3, 0.0, 0.4, 0.8])
    d2s = np.array([-0.7, -0.3, 0.0, 0.4, 0.8])
    g = np.array([[analyze_ring(fac({"delta1": a, "delta2": b})).max_real_eig for b in d2s] for a in d1s])
    # E8: not monotone in δ1 (at δ2 = −0.7 it falls from δ1 = 0 to 0.8) ...
    assert g[1, 0] > g[3, 0]
    assert not np.all(np.diff(g, axis=0) > 0)
    # ... while it decreases with δ2 at every δ1 (the δ2 claim holds)
    assert np.all(np.diff(g, axis=1) < 0)
    # E9: λ̂2 rises with δ1 at fixed δ2 (eq. 4.5 on the box), the ring growth rate does not: orderings differ
    from stabtools.report.verdicts import rank_agreement

    k1, k2, tau = 0.05, 0.10, 2.5
    lam = np.array([[(2 * (1 + a) ** 2 - tau**2 * k1 * (1 + a) - 2 * tau * k2 * (1 + a) * (1 + b))
                     / (2 * k1 * tau**3) for b in d2s] for a in d1s])
    assert rank_agreement(lam.ravel(), g.ravel(), label_a="a", label_b="b")[0] < 1


def test_sec6_delta2_cannot_change_equilibrium():
    from stabtools.linear.ring import analyze_ring
    from stabtools.regions.ringscan import paper_ring_factory

    fac = paper_ring_factory("type2")
    for d1 in (-0.3, 0.0, 0.8):
        speeds = {analyze_ring(fac({"delta1": d1, "delta2": d2})).speed for d2 in (-0.7, 0.0, 0.8)}
        assert max(speeds) - min(speeds) < 1e-9  # E10: δ2 multiplies Δv = 0 at equilibrium


# -- §5.2.1 / §5.3.1 / Figs 3–4 with long-horizon evidence (issue 9 item 4) --------------------------------------


def test_sec5_2_1_growth_rate_increases_with_delta_over_the_sweep():
    # §5.2.1 "more oscillation as δ increases", judged by the ring's linear growth rate (max Re λ of the mixed
    # ring's Jacobian; our computation) over the report's Type I sweep [-0.20, 0.12]: it holds.
    from stabtools.linear.ring import analyze_ring
    from stabtools.regions.ringscan import paper_ring_factory

    fac = paper_ring_factory("type1")
    deltas = np.linspace(-0.20, 0.12, 9)
    g = np.array([analyze_ring(fac({"delta": d})).max_real_eig for d in deltas])
    assert np.all(np.diff(g) > 0)


@pytest.fixture(scope="module")
def long_runs():
    """The Figs 6 and 8 settings over 3600 s (studies.claims.long_horizon_evidence, run once per module)."""
    from stabtools.studies.claims import long_horizon_evidence
    from stabtools.studies.paper_ring import TYPE1_FIG5_DELTAS, TYPE2_PAIRS, paper_ring

    sets = [(f"{d}", "type1", {"delta": d}, paper_ring("type1", {"delta": d})) for d in TYPE1_FIG5_DELTAS]
    sets += [(f"{a},{b}", "type2", {"delta1": a, "delta2": b}, paper_ring("type2", {"delta1": a, "delta2": b}))
             for a, b in TYPE2_PAIRS]
    return long_horizon_evidence(sets, duration=3600.0, warmup=300.0)


@pytest.mark.slow
def test_sec5_long_horizon_oscillation_claims(long_runs):
    # The paper's Figs 6 and 8 settings over 3600 s from the report's start (uniform 30 m gaps at v*, vehicle 0,
    # an HDV, 1 m/s slower).  Our simulation; the claims are the paper's (§5.2.1, §5.3.1).
    ev = long_runs
    i1, i2 = ev.select("type1"), ev.select("type2")
    t = ev.collision_time
    # §5.2.1 holds: collisions come earlier as δ grows (δ = -0.10, 0, 0.06, 0.10 in that order)
    sev1 = ev.severity()[i1]
    assert np.all(np.diff(sev1) > 0)
    grid = {(ev.gains[i]["delta1"], ev.gains[i]["delta2"]): t[i] for i in i2}
    d1s, d2s = (-0.3, 0.0, 0.4, 0.8), (-0.7, -0.3, 0.0, 0.4, 0.8)
    # every Type II setting collides within 3600 s (all 20 rings are linearly unstable, E8's table)
    assert all(np.isfinite(v) for v in grid.values())
    # §5.3.1 δ2 claim holds: a larger δ2 collides later at every δ1
    assert all(grid[(a, d2s[k])] < grid[(a, d2s[k + 1])] for a in d1s for k in range(4))
    # §5.3.1 δ1 claim fails (E8): at δ2 = -0.7 the ring collides later at δ1 = 0.8 than at δ1 = 0
    assert grid[(0.0, -0.7)] < grid[(0.8, -0.7)]
    # ... in the order of the growth rates there (E8): δ1 = 0 fastest
    g = {(ev.gains[i]["delta1"], ev.gains[i]["delta2"]): ev.growth_rate[i] for i in i2}
    assert max(d1s, key=lambda a: g[(a, -0.7)]) == min(d1s, key=lambda a: grid[(a, -0.7)]) == 0.0


@pytest.mark.slow
def test_figs3_4_lambda2_magnitude_does_not_order_destabilisation(long_runs):
    # E9: λ̂2 of the attacked ACC (eq. 4.5, rising with δ1 on the §5.3 box) orders neither the ring's growth rates
    # nor the 3600 s collision times of the Type II settings; τ-b and pair counts from studies.claims.kendall_tau
    # (checked against scipy in tests/test_claims.py).
    from stabtools.studies.claims import kendall_tau

    ev = long_runs
    i2 = ev.select("type2")
    k1, k2, tau = 0.05, 0.10, 2.5
    lam = np.array([(2 * (1 + g["delta1"]) ** 2 - tau**2 * k1 * (1 + g["delta1"])
                     - 2 * tau * k2 * (1 + g["delta1"]) * (1 + g["delta2"])) / (2 * k1 * tau**3)
                    for g in (ev.gains[i] for i in i2)])
    np.testing.assert_allclose(ev.attacked_lambda2[i2], lam, rtol=1e-9)  # eq. 4.5 at every setting
    by_growth = kendall_tau(lam, ev.growth_rate[i2])
    by_collision = kendall_tau(lam, ev.severity()[i2])
    assert by_growth.discordant > 0 and by_collision.discordant > 0
    # the ring's growth rate orders the collisions better than λ̂2 does
    assert kendall_tau(ev.growth_rate[i2], ev.severity()[i2]).tau > by_collision.tau
