"""casadi worst-case problems, each answer cross-checked by an independent computation.

Independent references: the paper's closed forms for OVRV (eq. 3.7, 3.8, 3.17, 4.5, 4.16, re-derived with
sympy here where the paper's form is in doubt), and dense numpy grids through ``stabtools.linear.linearization.betas``
and ``stabtools.linear.equilibrium`` (IDM used as an ACC model), and ``analyze_ring`` eigenvalues for the ring.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import minimize_scalar

import stabtools.regions.worstcase.problems as wc
from stabtools.core.errors import ConvergenceWarning, ParameterError
from stabtools.linear.criteria import lambda2, rdc_mask
from stabtools.linear.equilibrium import equilibrium_gap
from stabtools.linear.linearization import betas
from stabtools.linear.ring import analyze_ring, mixed_ring
from stabtools.linear.transfer import peak_gain
from stabtools.models.attacks import type1, type2
from stabtools.models.laws import idm, ovm, ovrv
from stabtools.regions.worstcase import (
    NO_ATTACK_MESSAGE,
    minimal_budget,
    stealthiest_attack,
    trace_boundary,
    worst_attack,
    worst_ring_attack,
)

K1, K2, TAU = 0.05, 0.10, 2.5  # Table 1


def lam_type1(delta, k1=K1, k2=K2, tau=TAU):
    """Eq. 3.7."""
    u = -tau * k1 + np.asarray(delta, dtype=float)
    return -(k1**2) / u**3 - k1 * k2 / u**2 + k1 / (2 * u)


def lam_type2(d1, d2, k1=K1, k2=K2, tau=TAU):
    """Eq. 4.5."""
    d1, d2 = np.asarray(d1, dtype=float), np.asarray(d2, dtype=float)
    return -k1 * (1 + d1) / (tau * k1) ** 3 * ((tau * k1) ** 2 / 2 + tau * k1 * k2 * (1 + d2) - k1 * (1 + d1))


def grid_eval(model, attack, speed, d1, d2=None):
    """Numpy λ2, RDC mask on a grid of gains (independent of casadi)."""
    m = type1(model) if attack == "type1" else type2(model)
    pr = {"delta": d1} if attack == "type1" else {"delta1": d1, "delta2": d2}
    gap = equilibrium_gap(m, speed, pr, strict=False)
    b = betas(m, np.where(np.isnan(gap), 1.0, gap), speed, pr)
    lam = np.where(np.isnan(gap), np.nan, lambda2(b[..., 0], b[..., 1], b[..., 2]))
    return lam, np.isfinite(gap) & rdc_mask(b[..., 0], b[..., 1], b[..., 2], 1e-6), b


# -- (a) worst attack --------------------------------------------------------------------------------


def test_worst_type1_ovrv_is_the_upper_bound_by_eq_3_7():
    # eq. 3.7 increases on δ < τk1 (paper, after eq. 3.14): the worst attack is the upper bound
    res = worst_attack(ovrv(), "type1", 15.0, {"delta": (-0.1, 0.1)})
    assert res.status == "optimal" and res.success and res.destabilising
    assert res.delta["delta"] == pytest.approx(0.1, abs=1e-9)
    assert res.value == pytest.approx(float(lam_type1(0.1)), rel=1e-9)  # 151 by eq. 3.7
    assert res.baseline_lambda2 == pytest.approx(0.76, rel=1e-12)  # eq. 3.17 with Table 1
    # attacked equilibrium gap η + (τ − δ/k1) v (issue 3, item 1)
    assert res.gap == pytest.approx(21.51 + (2.5 - 0.1 / 0.05) * 15.0, rel=1e-9)


def test_worst_type1_rdc_margin_binds_beyond_tau_k1():
    # with r > τk1 the RDC β3 = −τk1 + δ ≤ −ε binds (eq. 3.5–3.6): δ = τk1 − ε
    res = worst_attack(ovrv(), "type1", 10.0, {"delta": (-0.1, 0.3)}, rdc_margin=0.01)
    assert res.delta["delta"] == pytest.approx(TAU * K1 - 0.01, abs=1e-8)
    assert res.value == pytest.approx(float(lam_type1(TAU * K1 - 0.01)), rel=1e-8)


def test_lam2_of_w_is_eq_3_2_at_beta3_minus_one_over_w():
    # the conditioned λ2 form writes eq. 3.2 with β3 = −1/w (w = e^t); independent check: sympy
    b1, b2, w = sp.symbols("b1 b2 w", positive=True)
    assert sp.simplify(wc._lam2(b1, b2, -1 / w) - wc._lam2_of_w(b1, b2, w)) == 0


@pytest.mark.parametrize("margin", [1e-6, 1e-3])
def test_worst_type1_ovrv_reaches_the_steep_rdc_edge_exactly(margin):
    # the bench's case (issue 14): box [-0.5, 0.5] contains τk1 = 0.125, and eq. 3.7 increases up to the RDC
    # edge (λ2 ≈ −k1²/(δ − τk1)³ → ∞), so the supremum is at δ = τk1 − ε (eq. 3.5 with margin ε); the form as
    # written stalled short of it (at ε = 1e-6 up to 40 % below eq. 3.7, changing from speed to speed)
    for speed in (5.0, 15.3, 22.0):
        res = worst_attack(ovrv(), "type1", speed, {"delta": (-0.5, 0.5)}, rdc_margin=margin)
        assert (res.status, res.solver_status) == ("optimal", "Solve_Succeeded")
        assert res.delta["delta"] == pytest.approx(TAU * K1 - margin, abs=1e-12)
        assert res.value == pytest.approx(float(lam_type1(TAU * K1 - margin)), rel=1e-9)
        assert res.lambda2 == pytest.approx(res.value, rel=1e-9)


@pytest.mark.parametrize("model, attack, speed, bounds", [
    (idm(), "type1", 15.0, {"delta": (-0.1, 0.1)}),  # interior optimum
    (idm(), "type2", 15.3, {"delta1": (-0.3, 0.3), "delta2": (-0.3, 0.3)}),  # a corner (the bench's case)
    (idm(), "combined", 12.0, {"delta": (-0.5, 0.5), "delta1": (-0.3, 0.3), "delta2": (-0.3, 0.3)}),
    (ovrv(), "type2", 15.0, {"delta1": (-0.3, 0.8), "delta2": (-0.7, 0.8)}),
])
def test_conditioned_lambda2_form_has_the_optimum_of_the_form_as_written(model, attack, speed, bounds):
    # independent computation: eq. 3.2 maximised as written under eq. 3.1 (the "lambda2" problem), solved by
    # IPOPT from the best admissible point of a numpy grid, where it converges
    res = worst_attack(model, attack, speed, bounds)
    su = wc._setup(model, attack, speed, bounds, 1e-6, None)
    grid = wc._grid(su.lo, su.hi, 21)
    gaps, b, lam = su.evaluate(grid)
    ok = np.isfinite(gaps) & rdc_mask(b[:, 0], b[:, 1], b[:, 2], 1e-6)
    d0 = grid[int(np.argmax(np.where(ok, lam, -np.inf)))]
    lbg, ubg = wc._rdc_bounds(1e-6)
    sol, stats = wc._solve(wc._problem(su.attacked, "lambda2"), [*d0, su.start_gap(d0)], [speed, *su.q],
                           [*su.lo, wc._GAP_MIN], [*su.hi, np.inf], lbg, ubg)
    assert stats["return_status"] == "Solve_Succeeded" and res.status == "optimal"
    assert res.value == pytest.approx(-float(sol["f"]), rel=1e-9)
    x = np.asarray(sol["x"]).ravel()
    assert [res.delta[g] for g in wc.ATTACK_GAINS[attack]] == pytest.approx(x[:-1], abs=1e-7)
    assert res.gap == pytest.approx(x[-1], rel=1e-7)


def test_worst_type2_ovrv_against_dense_grid_of_eq_4_5():
    bounds = {"delta1": (-0.5, 0.5), "delta2": (-0.5, 0.5)}
    res = worst_attack(ovrv(), "type2", 15.0, bounds)
    d1, d2 = np.meshgrid(np.linspace(-0.5, 0.5, 201), np.linspace(-0.5, 0.5, 201))
    best = np.max(lam_type2(d1, d2))
    assert res.value == pytest.approx(best, rel=1e-9)
    assert res.value == pytest.approx(float(lam_type2(res.delta["delta1"], res.delta["delta2"])), rel=1e-10)


@pytest.mark.parametrize("attack, bounds", [
    ("type1", {"delta": (-0.05, 0.05)}),
    ("type2", {"delta1": (-0.3, 0.3), "delta2": (-0.3, 0.3)}),
])
def test_worst_idm_against_dense_grid(attack, bounds):
    # IDM used as an ACC model; reference: numpy grid of λ2 over the admissible gains
    speed = 15.0
    res = worst_attack(idm(), attack, speed, bounds)
    if attack == "type1":
        g = np.linspace(*bounds["delta"], 2001)
        lam, ok, _ = grid_eval(idm(), attack, speed, g)
    else:
        d1, d2 = np.meshgrid(np.linspace(-0.3, 0.3, 121), np.linspace(-0.3, 0.3, 121))
        lam, ok, _ = grid_eval(idm(), attack, speed, d1, d2)
    best = np.max(np.where(ok, lam, -np.inf))
    assert res.status == "optimal"
    assert res.value >= best - 1e-9  # no grid point beats the solver
    assert res.value == pytest.approx(best, rel=1e-3)  # and the grid comes close to it


def test_worst_hinf_against_exact_peak_gain_grid():
    # reference: the exact peak gain of stabtools.linear.transfer.peak_gain on a dense grid of eq. 4.1–4.3 β's
    box = {"delta1": (-0.5, 0.5), "delta2": (-0.5, 0.5)}
    res = worst_attack(ovrv(), "type2", 15.0, box, objective="hinf")
    d1, d2 = np.meshgrid(np.linspace(-0.5, 0.5, 201), np.linspace(-0.5, 0.5, 201))
    pk = peak_gain(K1 * (1 + d1), K2 * (1 + d2), -TAU * K1 + 0 * d1)
    assert res.value >= np.max(pk.linf_norm) - 1e-9
    assert res.value == pytest.approx(np.max(pk.linf_norm), rel=1e-9)
    at = peak_gain(*res.beta)
    assert res.frequency == pytest.approx(float(at.frequency), rel=1e-6)
    assert res.frequency > 0.1  # not the trivial ω = 0 point


def test_worst_hinf_is_one_when_no_attack_amplifies():
    # k2 = 0.6: K(δ) < 0 for δ < δ* = 0.0468 (eq. 3.8), so sup|G| = |G(0)| = 1 at ω = 0
    res = worst_attack(ovrv(k2=0.6), "type1", 10.0, {"delta": (-0.1, 0.04)}, objective="hinf")
    assert res.value == pytest.approx(1.0, abs=1e-9)
    assert res.frequency == pytest.approx(0.0, abs=1e-4)
    assert not res.destabilising and res.message == NO_ATTACK_MESSAGE


def test_worst_not_destabilising_reports_message():
    # k2 = 0.6, τk1 = 0.125: λ̃2 < 0 for δ < δ* (eq. 3.8); the worst in [−0.1, 0.04] is δ = 0.04 by eq. 3.7
    res = worst_attack(ovrv(k2=0.6), "type1", 10.0, {"delta": (-0.1, 0.04)})
    assert res.message == NO_ATTACK_MESSAGE and not res.destabilising
    assert res.value == pytest.approx(float(lam_type1(0.04, k2=0.6)), rel=1e-9) and res.value < 0


def test_infeasible_problems_return_a_result():
    # OVM has β2 = ∂f/∂Δv = 0, so the RDC β2 > ε can never hold
    res = worst_attack(ovm(), "type2", 15.0, {"delta1": (-0.5, 0.5), "delta2": (-0.5, 0.5)})
    assert res.status == "infeasible" and NO_ATTACK_MESSAGE in res.message and res.delta == {}
    # Type I beyond τk1 = 0.125 only: β3 = −τk1 + δ > 0 everywhere (eq. 3.6)
    res = worst_attack(ovrv(), "type1", 15.0, {"delta": (0.2, 0.3)})
    assert res.status == "infeasible" and NO_ATTACK_MESSAGE in res.message
    assert json.loads(res.to_json())["gap"] is None


def test_problem_is_built_once_and_reused():
    worst_attack(idm(), "type1", 12.0, {"delta": (-0.05, 0.05)})
    before = wc._single_problem.cache_info()
    worst_attack(idm(), "type1", 18.0, {"delta": (-0.02, 0.05)}, params={"T": 1.2}, rdc_margin=1e-4)
    after = wc._single_problem.cache_info()
    assert after.misses == before.misses and after.hits > before.hits


def test_solver_trouble_warns(monkeypatch):
    real = wc._solve

    def failing(*args, **kwargs):
        sol, stats = real(*args, **kwargs)
        return sol, {**stats, "return_status": "Maximum_Iterations_Exceeded"}

    monkeypatch.setattr(wc, "_solve", failing)
    with pytest.warns(ConvergenceWarning, match="Maximum_Iterations_Exceeded"):
        res = worst_attack(ovrv(), "type1", 15.0, {"delta": (-0.1, 0.1)})
    assert res.status == "failed" and not res.success


@pytest.mark.parametrize("kwargs, match", [
    ({"bounds": {"delta": (0.1, -0.1)}}, "lo <= hi"),
    ({"bounds": {"delta1": (-1.0, 0.1), "delta2": (0, 0.1)}, "attack": "type2"}, "must be > -1"),
    ({"bounds": {"delta1": (-0.1, 0.1)}, "attack": "type2"}, "missing delta2"),
    ({"bounds": {"delta": (-0.1, 0.1), "gamma": (0, 1)}}, "unknown bound 'gamma'"),
    ({"bounds": {"delta": (-0.1, np.inf)}}, "must be finite"),
    ({"bounds": {"delta": (-0.1, 0.1)}, "attack": "type3"}, "unknown attack 'type3'"),
    ({"bounds": {"delta": (-0.1, 0.1)}, "objective": "l2"}, "unknown objective 'l2'"),
    ({"bounds": {"delta": (-0.1, 0.1)}, "params": {"delta": 0.1}}, "decision variable"),
    ({"bounds": {"delta": (-0.1, 0.1)}, "speed": -1.0}, "'speed' parameter must be >= 0"),
    ({"bounds": {"delta": (-0.1, 0.1)}, "rdc_margin": -1.0}, "'rdc_margin'"),
])
def test_bad_arguments_are_one_line_errors(kwargs, match):
    args = {"attack": "type1", "speed": 15.0, **kwargs}
    with pytest.raises(ParameterError, match=match):
        worst_attack(ovrv(), args.pop("attack"), args.pop("speed"), args.pop("bounds"), **args)


def test_idm_speed_above_v0_is_rejected():
    with pytest.raises(ParameterError, match="must be < v0 = 30"):
        worst_attack(idm(), "type1", 31.0, {"delta": (-0.1, 0.1)})


# -- (b) stealthiest attack ----------------------------------------------------------------------------


def test_stealthiest_target_zero_is_no_attack_for_paper_ovrv():
    # Table 1 OVRV: λ2 = 0.76 > 0 unattacked (eq. 3.17), so δ = 0 already "destabilises"
    res = stealthiest_attack(ovrv(), "type1", 15.0, {"delta": (-0.1, 0.12)})
    assert res.delta["delta"] == pytest.approx(0.0, abs=1e-7) and res.lambda2 == pytest.approx(0.76, rel=1e-6)


def test_stealthiest_type1_target_above_baseline_matches_cubic_root():
    # λ̃2(δ) = t  ⇔  t u³ − k1 u²/2 + k1k2 u + k1² = 0 with u = δ − τk1 < 0 (eq. 3.7 times u³)
    t = 1.0
    res = stealthiest_attack(ovrv(), "type1", 15.0, {"delta": (-0.1, 0.12)}, target=t)
    roots = np.roots([t, -K1 / 2, K1 * K2, K1**2])
    u = roots[np.isreal(roots)].real
    cand = u[(u < 0)] + TAU * K1
    cand = cand[(cand >= -0.1) & (cand <= 0.12)]
    want = cand[np.argmin(np.abs(cand))]
    assert res.delta["delta"] == pytest.approx(want, abs=1e-8)
    assert res.lambda2 == pytest.approx(t, rel=1e-6)


def test_stealthiest_type1_stable_ovrv_is_delta_star():
    # k2 = 0.6 (λ2 < 0 unattacked): the smallest destabilising gain is δ* = τk1 + k2 − √(k2² + 2k1) (eq. 3.8)
    res = stealthiest_attack(ovrv(k2=0.6), "type1", 20.0, {"delta": (-0.1, 0.12)})
    assert res.delta["delta"] == pytest.approx(TAU * K1 + 0.6 - np.sqrt(0.36 + 2 * K1), abs=1e-8)


def test_stealthiest_type2_weighted_against_one_dimensional_reduction():
    # eq. 4.6: λ̂2 decreases in δ2, so λ̂2 ≥ t ⇔ δ2 ≤ g(δ1) (solved from eq. 4.5); the weighted optimum is
    # min over δ1 of w1 δ1² + w2 min(0, g(δ1))² — a 1-D problem solved by grid + bounded scalar search
    t, w1, w2 = 1.0, 1.0, 4.0
    a, b = (TAU * K1) ** 2 / 2, TAU * K1 * K2

    def cost(d1):
        u1 = 1 + d1
        g = (K1 * u1 - a - t * (TAU * K1) ** 3 / (K1 * u1)) / b - 1
        return w1 * d1**2 + w2 * min(0.0, g) ** 2

    grid = np.linspace(-0.5, 0.5, 2001)
    i = int(np.argmin([cost(x) for x in grid]))
    ref = minimize_scalar(cost, bounds=(grid[max(i - 1, 0)], grid[i + 1]), method="bounded",
                          options={"xatol": 1e-12})
    res = stealthiest_attack(ovrv(), "type2", 15.0, {"delta1": (-0.5, 0.5), "delta2": (-0.5, 0.5)},
                             weights={"delta1": w1, "delta2": w2}, target=t)
    assert res.value == pytest.approx(ref.fun, rel=1e-6)
    assert res.delta["delta1"] == pytest.approx(ref.x, abs=1e-5)
    assert res.lambda2 >= t - 1e-6


def test_stealthiest_unreachable_target_is_infeasible():
    # eq. 3.7 at δ = 0 is the maximum over [−0.1, 0]: 0.76 < 1
    res = stealthiest_attack(ovrv(), "type1", 15.0, {"delta": (-0.1, 0.0)}, target=1.0)
    assert res.status == "infeasible" and NO_ATTACK_MESSAGE in res.message


def test_stealthiest_bad_weights():
    with pytest.raises(ParameterError, match="'weights' parameter must be > 0"):
        stealthiest_attack(ovrv(), "type1", 15.0, {"delta": (-0.1, 0.1)}, weights=[-1.0])


# -- (c) boundary tracing ------------------------------------------------------------------------------


def test_theta_is_exactly_proportional_to_the_degrading_lambda2_difference():
    # the closed form used below: θ (eq. 4.16) = 2τ³k1 (λ̂2 − λ2) with λ̂2 of eq. 4.5 and λ2 of eq. 3.17
    k1, k2, tau = sp.symbols("k1 k2 tau", positive=True)
    d1, d2 = sp.symbols("delta1 delta2", real=True)
    bracket = (tau * k1) ** 2 / 2 + tau * k1 * k2 * (1 + d2) - k1 * (1 + d1)
    lam_hat = -k1 * (1 + d1) / (tau * k1) ** 3 * bracket
    lam0 = k1 / (-tau * k1) ** 3 * ((-tau * k1) ** 2 / 2 - k2 * (-tau * k1) - k1)
    theta = 2 * d1**2 - (tau**2 * k1 + 2 * tau * k2 - 4) * d1 - 2 * tau * k2 * d2 - 2 * tau * k2 * d1 * d2
    assert sp.simplify(theta - 2 * tau**3 * k1 * (lam_hat - lam0)) == 0


def test_trace_lambda2_zero_matches_eq_4_5():
    box = {"delta1": (-0.9, 1.0), "delta2": (-0.9, 1.0)}
    tr = trace_boundary(ovrv(), "type2", 15.0, box, n_grid=200)
    exact = (K1 * (1 + tr.delta1) - (TAU * K1) ** 2 / 2) / (TAU * K1 * K2) - 1  # λ̂2 = 0 from eq. 4.5
    inside = (exact >= -0.9) & (exact <= 1.0)
    np.testing.assert_array_equal(tr.inside, inside)
    assert np.max(np.abs(tr.delta2[inside] - exact[inside])) <= 1e-8
    assert {"ok", "outside"} == set(tr.status)
    assert len(tr.segments) == 1 and tr.segments[0].shape == (int(inside.sum()), 2)
    assert json.loads(tr.to_json())["level"] == "lambda2"


def test_trace_degrading_matches_theta_zero():
    tr = trace_boundary(ovrv(), "type2", 15.0, {"delta1": (-0.9, 1.0), "delta2": (-0.9, 1.0)},
                        level="degrading", n_grid=200)
    d1 = tr.delta1
    exact = (2 * d1**2 - (TAU**2 * K1 + 2 * TAU * K2 - 4) * d1) / (2 * TAU * K2 * (1 + d1))  # θ = 0, eq. 4.16
    inside = (exact >= -0.9) & (exact <= 1.0)
    np.testing.assert_array_equal(tr.inside, inside)
    assert np.max(np.abs(tr.delta2[inside] - exact[inside])) <= 1e-8
    assert tr.level_value == pytest.approx(0.76, rel=1e-12)


@pytest.mark.parametrize("level", ["lambda2", "degrading"])
def test_trace_idm_against_dense_grid_sign_changes(level):
    # reference: for each traced δ1, the sign change of λ̂2 − c along a fine δ2 grid (numpy via betas)
    speed, box = 15.0, {"delta1": (-0.3, 0.3), "delta2": (-0.95, 1.0)}
    tr = trace_boundary(idm(), "type2", speed, box, level=level, n_grid=40)
    assert tr.inside.sum() >= 10
    d2 = np.linspace(-0.95, 1.0, 3901)
    for d1, got in zip(tr.delta1[tr.inside], tr.delta2[tr.inside], strict=True):
        lam, ok, _ = grid_eval(idm(), "type2", speed, np.full_like(d2, d1), d2)
        h = lam - tr.level_value
        j = np.nonzero(np.sign(h[:-1]) != np.sign(h[1:]))[0]
        assert j.size == 1  # one crossing (eq. 4.6's monotonicity holds for any Type II model)
        j = j[0]
        ref = d2[j] - h[j] * (d2[j + 1] - d2[j]) / (h[j + 1] - h[j])
        assert got == pytest.approx(ref, abs=1e-6)


def test_trace_only_for_type2():
    with pytest.raises(ParameterError, match="two-gain attack"):
        trace_boundary(ovrv(), "type1", 15.0, {"delta": (-0.1, 0.1)})


# -- (d) minimal budget --------------------------------------------------------------------------------


def test_budget_ovrv_type1_is_delta_star():
    # k2 = 0.6: λ2 < 0 unattacked (K = 2k1 − 2k2τk1 − (τk1)² < 0); budget δ* (eq. 3.8), independent of speed
    model = ovrv(k2=0.6)
    assert 2 * K1 - 2 * 0.6 * TAU * K1 - (TAU * K1) ** 2 < 0
    bc = minimal_budget(model, "type1", [5.0, 10.0, 20.0, 28.0])
    np.testing.assert_allclose(bc.budget, TAU * K1 + 0.6 - np.sqrt(0.36 + 2 * K1), atol=1e-8)
    assert bc.status == ("optimal",) * 4


def test_budget_paper_ovrv_is_zero():
    # Table 1 OVRV is string unstable already (λ2 = 0.76, eq. 3.17)
    bc = minimal_budget(ovrv(), "type1", [10.0, 20.0])
    np.testing.assert_array_equal(bc.budget, [0.0, 0.0])
    assert bc.status == ("unstable", "unstable")


def test_budget_ovrv_type2_closed_form():
    # eq. 4.5: λ̂2 ≥ 0 ⇔ k1 δ1 − τk1k2 δ2 ≥ (τk1)²/2 + τk1k2 − k1 =: c; under |δj| ≤ z the best is
    # δ1 = z, δ2 = −z, so z* = c / (k1 + τk1k2)
    k2 = 0.6
    c = (TAU * K1) ** 2 / 2 + TAU * K1 * k2 - K1
    bc = minimal_budget(ovrv(k2=k2), "type2", [10.0, 15.0])
    np.testing.assert_allclose(bc.budget, c / (K1 + TAU * K1 * k2), atol=1e-8)
    np.testing.assert_allclose(bc.delta["delta2"], -bc.budget, atol=1e-7)


def test_budget_idm_type1_against_grid():
    # the speeds cover the three outcomes: attack needed, unstable unattacked, no destabilising attack
    speeds = [2.0, 8.0, 15.0, 22.0]
    bc = minimal_budget(idm(), "type1", speeds, max_budget=0.5)
    g = np.linspace(-0.5, 0.5, 20001)
    for v, got, status in zip(speeds, bc.budget, bc.status, strict=True):
        lam, ok, _ = grid_eval(idm(), "type1", v, g)
        destab = ok & (lam >= 0)
        if not destab.any():
            assert np.isnan(got) and status == "infeasible"
            continue
        want = np.min(np.abs(g[destab]))
        assert got == pytest.approx(want, abs=1e-4)  # grid spacing 5e-5
        assert (status == "unstable") == (want == 0.0)
    assert set(bc.status) == {"optimal", "unstable", "infeasible"}
    assert NO_ATTACK_MESSAGE in bc.message


# -- (a') ring -----------------------------------------------------------------------------------------


def test_worst_ring_attack_matches_grid_argmax_of_max_real_eig():
    # paper ring (40 vehicles, 1400 m, every 5th ACC, alternate ACCs attacked), Type II on the gap only
    ring = mixed_ring(attack="type2", attack_params={"delta1": 0.0, "delta2": 0.0})
    res = worst_ring_attack(ring, {"delta1": (-0.5, 0.5), "delta2": (0.0, 0.0)})
    assert res.status == "optimal"
    grid = np.linspace(-0.5, 0.5, 21)
    true = [analyze_ring(wc._with_delta(ring, {"delta1": d, "delta2": 0.0})).max_real_eig for d in grid]
    argmax = grid[int(np.argmax(true))]
    assert abs(res.delta["delta1"] - argmax) <= grid[1] - grid[0]
    assert res.max_real_eig >= max(true) - 1e-9  # the optimum beats every grid point
    # the polished mode is a true eigenvalue of the rebuilt ring; the relaxation is an upper envelope
    assert res.value == pytest.approx(res.max_real_eig, rel=1e-8)
    assert res.relaxed_value >= res.value - 1e-12 and res.wave_number >= 1
    assert res.max_real_eig > res.baseline_max_real_eig


@pytest.mark.slow
def test_worst_ring_attack_type2_box_against_2d_grid():
    ring = mixed_ring(attack="type2", attack_params={"delta1": 0.0, "delta2": 0.0})
    res = worst_ring_attack(ring, {"delta1": (-0.5, 0.5), "delta2": (-0.5, 0.5)})
    axis = np.linspace(-0.5, 0.5, 11)
    best = max(analyze_ring(wc._with_delta(ring, {"delta1": a, "delta2": b})).max_real_eig
               for a in axis for b in axis)
    assert res.max_real_eig >= best - 1e-9


def test_ring_without_attacked_vehicle_is_an_error():
    with pytest.raises(ParameterError, match="no vehicle labelled 'attacked ACC'"):
        worst_ring_attack(mixed_ring(), {"delta": (-0.1, 0.1)})


def test_steep_rdc_edge_is_reached_even_when_ipopt_stalls():
    # lambda2_tilde = O(1/beta3^3) explodes at the RDC edge delta -> tau k1 = 0.125 (eq. 3.5, 3.7); with margin
    # eps the supremum over [-0.5, 1] is at delta = tau k1 - eps (closed form: lambda2 increases on [delta*, tau k1)).
    res = worst_attack(ovrv(), "type1", 13.9, {"delta": (-0.5, 1.0)}, rdc_margin=1e-3)
    assert res.success and res.status in ("optimal", "acceptable")
    assert res.delta["delta"] == pytest.approx(0.125 - 1e-3, abs=1e-8)


@pytest.fixture
def one_iteration(monkeypatch):
    """IPOPT limited to one iteration: no problem here converges (tol 1e-12), so every solve really fails.

    The cached casadi problems are rebuilt with the option and dropped again afterwards.
    """
    monkeypatch.setitem(wc._IPOPT, "ipopt.max_iter", 1)
    for cached in (wc._single_problem, wc._ring_problem):
        cached.cache_clear()
    yield
    monkeypatch.undo()
    for cached in (wc._single_problem, wc._ring_problem):
        cached.cache_clear()


def test_non_converged_solves_are_flagged_unverified(one_iteration):
    from stabtools.regions.worstcase import UNVERIFIED, status_text

    with pytest.warns(ConvergenceWarning, match="Maximum_Iterations_Exceeded"):
        worst = worst_attack(ovrv(), "type1", 15.0, {"delta": (-0.1, 0.1)})
    assert (worst.status, worst.success, worst.verified) == ("failed", False, False)
    assert worst.solver_status == "Maximum_Iterations_Exceeded" and UNVERIFIED in worst.message
    assert status_text(worst.status) == "failed (unverified)" and status_text("optimal") == "optimal"
    d = json.loads(worst.to_json())
    assert d["status"] == "failed" and d["value"] is None and d["delta"] == {}
    with pytest.warns(ConvergenceWarning):
        stealth = stealthiest_attack(ovrv(), "type1", 15.0, {"delta": (-0.5, 0.5)}, target=1.0)
    assert not stealth.verified and UNVERIFIED in stealth.message
    with pytest.warns(ConvergenceWarning, match="unverified"):
        tr = trace_boundary(ovrv(), "type2", 15.0, {"delta1": (-0.3, 0.8), "delta2": (-0.7, 0.8)}, n_grid=5)
    assert not tr.verified and "failed" in tr.status
    with pytest.warns(ConvergenceWarning, match="unverified"):
        budget = minimal_budget(idm(), "type1", [15.0])
    assert not budget.verified and budget.status == ("failed",)


def test_regions_cli_text_says_unverified(one_iteration, capsys):
    from stabtools.cli import main

    code = main(["regions", "--model", "ovrv", "--attack", "type1", "--bounds", "delta=-0.1:0.1"])
    out = capsys.readouterr()
    assert code == 0
    rows = [line for line in out.out.splitlines() if line.startswith(("worst case", "stealthiest"))]
    assert len(rows) == 3 and all("[failed (unverified)]" in r for r in rows), out.out
    # the regions come from root finding, not casadi, and stay verified: by eq. 3.8 δ* = τk1 + k2 − √(k2² + 2k1)
    # = −0.1067 < −0.1 and τk1 = 0.125 > 0.1, so the whole box is destabilising
    assert "destabilizing region  [-0.1, 0.1] (area fraction 1.0000)" in out.out


REPORT_SPEC = """
schema = 1
[ring]
vehicles = 10
length = 350.0
acc_every = 2
[[attacks]]
name = "t1"
attack = "type1"
bounds = { delta = [-0.1, 0.1] }
[analyses]
single_vehicle = false
attack_regions = false
mixed_ring = false
prediction_vs_simulation = false
fundamental_diagrams = false
[analyses.worst_case]
budget_speeds = [15.0]
"""


def test_report_worst_case_section_says_unverified(one_iteration):
    """The report's worst-case table shows every non-converged solve as "failed (unverified)"."""
    import warnings

    from stabtools.report.context import ReportContext
    from stabtools.report.sections import _section_worst_case
    from stabtools.report.spec import load_spec

    ctx = ReportContext(load_spec(REPORT_SPEC))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        section = _section_worst_case(ctx)
    assert any(issubclass(w.category, ConvergenceWarning) for w in caught)
    table = next(b for b in section.blocks if getattr(b, "name", "") == "worst-case")
    statuses = [row[6] for row in table.rows]
    assert statuses and all(s == "failed (unverified)" for s in statuses), statuses
    budget = next(b for b in section.blocks if getattr(b, "name", "") == "budget-t1")
    # no solve behind this one: the unattacked paper OVRV already has λ2 = 0.76 > 0 (eq. 3.7 at δ = 0), so the
    # budget is 0 ("unstable") and stays verified
    assert [row[2] for row in budget.rows] == ["unstable"]
    assert ctx.summary["worst_case"]["t1"]["worst λ2"]["status"] == "failed"
