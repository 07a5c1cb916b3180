"""Prediction vs simulation (stabtools.studies.validation): ring eigenvalues against fitted growth rates."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from stabtools.core.errors import ParameterError
from stabtools.linear.ring import analyze_ring, mixed_ring, ring_equilibrium
from stabtools.sim.api import InitialCondition, simulate
from stabtools.sim.metrics import fit_growth_rate
from stabtools.studies.paper_ring import TYPE2_PAIRS, paper_ring
from stabtools.studies.validation import (
    NEAR_NEUTRAL,
    TYPE1_SWEEP_DELTAS,
    discrete_rates,
    map_amplitude,
    near_neutral_rings,
    one_step_matrix,
    stable_reference_rings,
    validate_growth,
    validate_paper_sweeps,
)

# -- the linearised one-step maps ----------------------------------------------------------------------------


@pytest.mark.parametrize("scheme", ["euler", "ballistic"])
def test_one_step_matrix_is_the_simulators_linear_map(scheme):
    # An all-OVRV ring is exactly linear (eq. 2.15 is affine in s, Δv, v), so one simulated step from a
    # perturbed equilibrium must equal M·x0 to rounding (independent: the simulator's own update).
    ring = mixed_ring(10, 400.0, acc_every=1)
    eq = ring_equilibrium(ring)
    res = simulate(ring, duration=0.1, dt=0.1, scheme=scheme, record_every=0.1,
                   initial=InitialCondition(kind="equilibrium", dip=0.5, gap_noise=0.3, seed=2))
    x0 = np.concatenate([res.gap[0, 0] - eq.gaps, res.speed[0, 0] - eq.speed])
    x1 = np.concatenate([res.gap[0, 1] - eq.gaps, res.speed[0, 1] - eq.speed])
    np.testing.assert_allclose(one_step_matrix(eq.beta, 0.1, scheme) @ x0, x1, atol=1e-12)


def test_euler_rates_are_log_abs_one_plus_dt_lambda():
    # Forward Euler's stability function is 1 + z (Hairer-Nørsett-Wanner §II.7): rates ln|1 + dt λ|/dt.
    an = analyze_ring(paper_ring("type1", {"delta": 0.06}))
    for dt in (0.1, 0.05):
        expected = np.sort(np.log(np.abs(1 + dt * an.eigenvalues)) / dt)[::-1]
        np.testing.assert_allclose(discrete_rates(an.beta, dt, "euler"), expected, atol=1e-10)


def test_discrete_rates_converge_to_continuous_at_first_order():
    # Both schemes are first order: |rate(dt) − max Re λ| shrinks ~linearly with dt.
    an = analyze_ring(paper_ring())
    for scheme in ("euler", "ballistic"):
        err = [abs(discrete_rates(an.beta, dt, scheme)[0] - an.max_real_eig) for dt in (0.1, 0.05, 0.025)]
        assert err[0] > err[1] > err[2]
        assert err[1] / err[2] == pytest.approx(2.0, rel=0.15)


def test_discrete_rates_errors():
    beta = analyze_ring(paper_ring()).beta
    with pytest.raises(ParameterError, match="unknown scheme"):
        discrete_rates(beta, 0.1, "rk4")
    with pytest.raises(ParameterError, match="'dt' parameter"):
        discrete_rates(beta, -0.1)


def test_discrete_rate_matches_an_independent_eigensolve():
    # Independent: numpy's dense eigenvalues of the full 2m x 2m map I + dt*J (built here from the Jacobian),
    # the neutral mode (mu = 1 exactly: J has one zero eigenvalue) dropped as the eigenvalue nearest 1.
    from stabtools.linear.ring import ring_jacobian

    for ring in (paper_ring(), stable_reference_rings()[0][1], near_neutral_rings((-1.25e-4,))[0][1]):
        beta = analyze_ring(ring).beta
        for dt in (0.1, 0.25):
            mu = np.linalg.eigvals(np.eye(2 * ring.size) + dt * ring_jacobian(beta))
            mu = np.delete(mu, np.argmin(np.abs(mu - 1.0)))
            assert discrete_rates(beta, dt, "euler")[0] == pytest.approx(np.max(np.log(np.abs(mu))) / dt,
                                                                          abs=1e-12)


def test_fit_recovers_the_rate_of_a_synthetic_exponential():
    # A(t) = 0.01 exp(r t) with r of both signs (textbook: log A is linear in t, least squares is exact).
    t = np.arange(0.0, 500.0, 1.0)
    for r in (0.0123, -0.0045, 1.2e-4):
        assert float(fit_growth_rate(t, 0.01 * np.exp(r * t), (50.0, 450.0)).rate) == pytest.approx(r, rel=1e-9)


def test_map_amplitude_of_a_diagonal_map():
    # M = diag(mu): each speed deviation is mu_i^k x_i; with two speeds of opposite sign and equal |mu| the RMS
    # about the mean is |mu|^k |x| (hand derivation), so the fitted rate is ln|mu|/dt exactly.
    mu, dt = 0.999, 0.1
    step = np.diag([1.0, 1.0, mu, mu])
    steps = np.arange(0, 2000, 10)
    amp = map_amplitude(step, np.array([0.0, 0.0, 0.5, -0.5]), steps)
    np.testing.assert_allclose(amp, 0.5 * mu ** steps, rtol=1e-12)
    assert float(fit_growth_rate(steps * dt, amp).rate) == pytest.approx(np.log(mu) / dt, rel=1e-10)
    with pytest.raises(ParameterError, match="'x0' parameter"):
        map_amplitude(step, np.zeros(3), steps)
    with pytest.raises(ParameterError, match="'steps' parameter"):
        map_amplitude(step, np.zeros(4), [5, 3])


def test_map_amplitude_equals_the_simulation_of_a_linear_ring():
    # An all-OVRV ring is exactly linear (eq. 2.15 is affine), so the simulator's RMS speed spread must equal
    # the iterated Euler map's to rounding (independent: the simulator's own loop).
    ring = mixed_ring(10, 400.0, acc_every=1)
    eq = ring_equilibrium(ring)
    res = simulate(ring, duration=100.0, dt=0.1, stats_every=1.0,
                   initial=InitialCondition(kind="equilibrium", dip=0.05))
    x0 = np.zeros(20)
    x0[10] = -0.05
    steps = np.rint(res.stats.times / 0.1).astype(int)
    amp = map_amplitude(one_step_matrix(eq.beta, 0.1), x0, steps)
    np.testing.assert_allclose(amp, res.stats.speed_std[0], rtol=1e-8, atol=1e-13)


# -- the three-rate table ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def three_rate():
    # Unstable (the paper's ring), clearly stable (all-human ring) and near neutral (continuous max Re λ =
    # -1.25e-4 1/s but Euler map +1.3e-4 1/s at dt = 0.1 s): Euler adds ~dt (Im λ)^2 / 2 to each rate.
    near = near_neutral_rings((-1.25e-4,))[0]
    labels = ["δ = 0", "all-human", "near neutral"]
    rings = [paper_ring(), stable_reference_rings()[0][1], near[1]]
    return validate_growth(rings, labels=labels, duration=1500.0, keep_result=True)


def test_near_neutral_rings_hit_their_targets():
    for label, ring, delta in near_neutral_rings():
        rate = analyze_ring(ring).max_real_eig
        assert abs(rate) < NEAR_NEUTRAL and -0.3 < delta < -0.1
        assert f"{delta:.6f}" in label
    (_, ring, _), = near_neutral_rings((2e-4,))
    assert analyze_ring(ring).max_real_eig == pytest.approx(2e-4, abs=1e-10)
    with pytest.raises(ParameterError, match="'targets' parameter"):
        near_neutral_rings((0.01,))
    with pytest.raises(ParameterError, match="'bracket' parameter"):
        near_neutral_rings((5e-4,), bracket=(-0.1, 0.0))


def test_simulation_follows_the_euler_map_not_the_continuous_rate(three_rate):
    val = three_rate
    assert list(val.predicted_stable) == [False, True, True]
    assert list(val.predicted_stable_discrete) == [False, True, False]  # the near-neutral ring flips
    # the tolerance is below the Euler-continuous difference in every row (so each row resolves it) ...
    assert np.all(val.tolerance < 0.5 * np.abs(val.predicted_euler - val.predicted))
    assert np.all(val.resolvable)
    # ... and the simulated rate matches the Euler map within it and fails to match max Re λ
    assert np.all(val.agree), val.rows()
    assert not np.any(val.agree_continuous), val.rows()
    assert val.follows_discrete_map is True
    # the near-neutral ring grows as the Euler map says, although max Re λ < 0
    assert not val.fitted_stable[2] and val.classification_agrees[2] and not val.classification_agrees_continuous[2]
    # the fit's own bias is measured and small against the difference it must resolve
    assert np.all(np.abs(val.fit_bias) < 0.25 * np.abs(val.predicted_euler - val.predicted))
    assert np.all(val.window_end - val.window_start >= 60.0) and not np.any(val.window_shortened)
    js = json.loads(json.dumps(val.to_dict(), allow_nan=False))
    assert js["follows_discrete_map"] is True
    assert js["rings"][2]["predicted_class"] == "stable" and js["rings"][2]["fitted_class"] == "unstable"


def test_verdict_sentences_flip(three_rate):
    val = three_rate
    ok = val.verdicts()
    assert ok[0] == "All 3 simulated rates agree with the euler map's rate within their tolerance."
    assert "follows the discrete map" in ok[1]
    assert ok[2].startswith("Every stable/unstable classification of the euler map is confirmed")
    assert "near neutral: max Re λ = -0.000125 1/s calls it stable" in ok[3] and "as the map says" in ok[3]
    assert ok[-1] == "No fit window was shortened."
    # a simulator that followed the continuous ODE instead: every verdict must flip
    ode = dataclasses.replace(val, fitted=np.array(val.predicted))
    bad = ode.verdicts()
    assert bad[0].startswith("3 of 3 simulated rates fall outside their tolerance")
    assert bad[1].startswith("In 3 of the 3 rows that resolve the difference") and "does not match" in bad[1]
    assert bad[2].startswith("1 simulated ring(s) classified otherwise") and "near neutral" in bad[2]
    assert "as the continuous prediction says" in bad[3]
    assert ode.follows_discrete_map is False and not ode.all_agree
    # a fit too biased to resolve the difference: the table says it cannot tell the two apart
    blunt = dataclasses.replace(val, map_fitted=np.array(val.predicted_discrete) + 0.01)
    assert blunt.verdicts()[1].startswith("No row resolves the euler–continuous difference")
    assert blunt.follows_discrete_map is None
    # a shortened window is named with its reason
    short = dataclasses.replace(val, window_note=("", "shortened: because", ""))
    assert short.verdicts()[-1] == "1 fit window(s) shortened: all-human (shortened: because)."


def test_short_horizon_shortens_the_window_and_says_why():
    val = validate_growth(paper_ring(), duration=120.0)
    assert val.window_shortened[0]
    note = val.window_note[0]
    assert note.startswith("shortened: the linear phase ends at 120 s (the horizon 120 s)")
    assert val.window_end[0] - val.window_start[0] == pytest.approx(60.0)
    header, rows = val.table()
    assert rows[0][header.index("window note")] == note
    assert rows[0][header.index("fit window [s]")] == "60–120"


def test_decaying_run_window_ends_above_the_floor():
    # A strongly damped ring (all-ACC, k2 = 0.6 1/s) decays by many e-folds; the fit stops at 1e-9 m/s.
    ring = mixed_ring(10, 400.0, acc_every=1, acc_params={"k2": 0.6})
    val = validate_growth(ring, duration=3000.0, keep_result=True)
    st = val.result.stats
    inside = (st.times >= val.window_start[0]) & (st.times <= val.window_end[0])
    assert np.all(st.speed_std[0][inside] >= 1e-9)
    assert val.window_end[0] < 3000.0 and val.agree[0]


@pytest.mark.parametrize("kw", [{}, {"perturbation": "gap_noise"}, {"scheme": "ballistic"}])
def test_growth_agrees_for_stable_and_unstable_rings(kw):
    named = [("δ = 0", paper_ring()), ("δ = 0.10", paper_ring("type1", {"delta": 0.10})),
             ("(0.8, -0.7)", paper_ring("type2", {"delta1": 0.8, "delta2": -0.7}))]
    named += list(stable_reference_rings())
    val = validate_growth([r for _, r in named], labels=[n for n, _ in named], duration=800.0, keep_result=True,
                          **kw)
    # the check can fail both ways: three ring-unstable and three ring-stable predictions
    assert list(val.predicted_stable) == [False] * 3 + [True] * 3
    assert val.all_agree, val.rows()
    assert val.all_classifications_agree
    assert np.all(val.window_end > val.window_start)
    # a run may collide after its linear phase; the window ends first
    assert np.all(~val.collided | (val.window_end < val.result.collision_time))
    js = json.loads(json.dumps(val.to_dict(), allow_nan=False))
    assert js["settings"]["tolerance_applies_to"] == "predicted_discrete"
    assert js["rings"][3]["predicted_class"] == "stable"


def test_explicit_window_and_errors():
    ring = paper_ring()
    val = validate_growth(ring, window=(100.0, 200.0), duration=200.0)
    assert val.window_start[0] == 100.0 and val.window_end[0] == 200.0
    with pytest.raises(ParameterError, match="unknown perturbation"):
        validate_growth(ring, perturbation="kick")
    with pytest.raises(ParameterError, match="unknown scheme"):
        validate_growth(ring, scheme="rk4")
    with pytest.raises(ParameterError, match="'amplitude' parameter"):
        validate_growth(ring, amplitude=0.0)
    with pytest.raises(ParameterError, match="'labels' parameter"):
        validate_growth(ring, labels=["a", "b"])
    with pytest.raises(ParameterError, match="no linear phase"):
        validate_growth(ring, amplitude=5.0, duration=100.0, linear_limit=0.01)


# -- the paper's sweeps (slow) -------------------------------------------------------------------------------


@pytest.mark.slow
def test_paper_rings_are_all_ring_unstable():
    # Our ring analysis (cf. Remark 5.1, λ2 > 0 unattacked): every δ of the Type I sweeps and every Type II
    # pair gives a ring-unstable uniform flow at Table 1 parameters — hence the stable reference rings.
    for d in TYPE1_SWEEP_DELTAS:
        assert analyze_ring(paper_ring("type1", {"delta": d})).max_real_eig > 0
    for a, b in TYPE2_PAIRS:
        assert analyze_ring(paper_ring("type2", {"delta1": a, "delta2": b})).max_real_eig > 0
    for _, ring in stable_reference_rings():
        assert analyze_ring(ring).max_real_eig < 0


@pytest.mark.slow
@pytest.mark.parametrize("kw", [{"duration": 2000.0}, {"duration": 2000.0, "perturbation": "gap_noise"},
                                {"scheme": "ballistic", "dt": 0.05, "duration": 2000.0}])
def test_paper_sweeps_prediction_vs_simulation(kw):
    # Issue 4 item 4 / issue 9 item 5: every rate within its tolerance of the simulated scheme's map rate and
    # every classification agrees, for the 12 Type I gains, the 20 pairs, the stable and near-neutral rings.
    val = validate_paper_sweeps(**kw)
    assert len(val.type1.labels) == 12 and len(val.type2.labels) == 20 and len(val.stable.labels) == 3
    assert len(val.neutral.labels) == 3
    assert val.all_classifications_agree
    parts = (val.type1, val.type2, val.stable, val.neutral)
    assert val.all_agree, [r for v in parts for r in v.rows() if not r["agree"]]
    json.dumps(val.to_dict(), allow_nan=False)
