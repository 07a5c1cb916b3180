"""String transfer function G(s), exact peak gain, platoon products."""

from __future__ import annotations

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from stabtools.linear.criteria import lambda2
from stabtools.linear.systems import platoon_transfer_function, string_transfer_function
from stabtools.linear.transfer import (
    gain,
    peak_gain,
    platoon_gain,
    platoon_peak_gain,
)


def brute_peak(b1, b2, b3):
    # Independent: dense sweep + bounded scalar optimisation of |G(iw)| evaluated by python-control.
    g = string_transfer_function(b1, b2, b3)
    w = np.geomspace(1e-5, 1e2, 20001)
    mag = np.abs(g(1j * w))
    i = int(np.argmax(mag))
    lo, hi = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
    res = minimize_scalar(lambda x: -abs(g(1j * x)), bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
    return max(-res.fun, mag[i], 1.0)


def test_tf_coefficients():
    g = string_transfer_function(0.05, 0.1, -0.125)
    num, den = g.num[0][0], g.den[0][0]
    assert np.allclose(num, [0.1, 0.05]) and np.allclose(den, [1.0, 0.225, 0.05])
    w = np.array([0.01, 0.1, 1.0])
    assert np.allclose(np.abs(g(1j * w)), gain(0.05, 0.1, -0.125, w), rtol=1e-13)


def test_paper_ovrv_peak():
    pk = peak_gain(0.05, 0.1, -0.125)
    assert pk.stable_poles
    assert pk.hinf_norm == pytest.approx(brute_peak(0.05, 0.1, -0.125), rel=1e-10)
    assert pk.hinf_norm > 1  # lambda2 = 0.76 > 0: amplification


rdc = st.tuples(st.floats(1e-3, 3.0), st.floats(1e-3, 3.0), st.floats(-3.0, -1e-3))


@settings(max_examples=200, deadline=None)
@given(rdc)
def test_lambda2_negative_iff_peak_gain_at_most_one(beta):
    # Issue property: under the RDC, lambda2 < 0  <=>  ||G||inf <= 1 (boundary lambda2 = 0 has gain 1).
    lam = lambda2(*beta)
    pk = peak_gain(*beta)
    if abs(lam) < 1e-9:
        return
    assert (lam < 0) == (pk.hinf_norm <= 1 + 1e-12)


@settings(max_examples=40, deadline=None)
@given(rdc)
def test_exact_peak_equals_brute_force(beta):
    assert peak_gain(*beta).hinf_norm == pytest.approx(brute_peak(*beta), rel=1e-8)


def test_unstable_poles_have_infinite_hinf():
    pk = peak_gain(0.05, 0.1, 0.3)  # beta2 - beta3 < 0: right-half-plane poles
    assert not pk.stable_poles and np.isinf(pk.hinf_norm)


def test_peak_gain_vectorised():
    pk = peak_gain(np.array([0.05, 0.1]), 0.1, -0.125)
    assert pk.hinf_norm.shape == (2,)


def test_platoon_product_and_peak():
    beta = np.array([[0.05, 0.1, -0.125], [0.1, 0.48, -0.18], [0.1, 0.48, -0.18]])
    g = platoon_transfer_function(beta)
    w = np.geomspace(1e-3, 3, 50)
    assert np.allclose(np.abs(g(1j * w)), platoon_gain(beta, w), rtol=1e-9)
    pk = platoon_peak_gain(beta)
    # Independent: dense sweep of the python-control product.
    ww = np.geomspace(1e-4, 10, 200001)
    assert pk.hinf_norm == pytest.approx(np.abs(g(1j * ww)).max(), rel=1e-7)
    assert pk.hinf_norm >= np.abs(g(1j * ww)).max() - 1e-12


def test_platoon_of_stable_vehicles_has_unit_peak():
    beta = np.array([[0.1, 0.6, -0.2]] * 4)
    assert lambda2(0.1, 0.6, -0.2) < 0
    assert platoon_peak_gain(beta).hinf_norm == 1.0


def test_homogeneous_platoon_peak_is_power_of_single():
    b = (0.05, 0.1, -0.125)
    assert platoon_peak_gain(np.array([b] * 5)).hinf_norm == pytest.approx(peak_gain(*b).hinf_norm ** 5, rel=1e-9)


def test_control_system_norm_agrees_for_stable_G():
    # python-control's L-infinity computation, for a G whose poles are stable.
    g = string_transfer_function(0.05, 0.1, -0.125)
    ref = control.system_norm(g, p="inf")
    assert peak_gain(0.05, 0.1, -0.125).hinf_norm == pytest.approx(ref, rel=1e-6)


@pytest.mark.parametrize("eps", [1e-3, 1e-6, 1e-9, 1e-12, 1e-15])
def test_peak_gain_is_continuous_through_the_rdc_boundary(eps):
    """β3 = −ε → 0⁻: G(s) = (β2 s + β1)/(s² + (β2 − β3)s + β1) has no pole at β3 = 0, so ‖G‖∞ tends to its
    β3 = 0 value (no blow-up like λ2's): checked against the brute-force sweep and the β3 = 0 value."""
    b1, b2 = 0.05, 0.10
    near, at = peak_gain(b1, b2, -eps), peak_gain(b1, b2, 0.0)
    assert near.hinf_norm == pytest.approx(brute_peak(b1, b2, -eps), rel=1e-8)
    # d‖G‖∞/dβ3 is bounded (here about 23 s): the change is O(ε)
    assert abs(near.hinf_norm - at.hinf_norm) <= 50 * eps + 1e-14
    assert near.stable_poles and np.isfinite(near.frequency)


@pytest.mark.parametrize("b1, b2, b3", [(1e4, 1e2, -1e-2), (1e-6, 1e-3, -1e-4), (1e2, 1e-3, -1e-6), (1.0, 30.0, -1e-3)])
def test_peak_gain_stiff_parameters(b1, b2, b3):
    """Stiff β: the closed-form peak agrees with an independent maximisation of the exact |G(iω)|², written
    with x = ω² as 1 + x (K − x) / ((β1 − x)² + (β2 − β3)² x) and maximised over log x (scipy)."""
    k = 2 * b1 + 2 * b2 * b3 - b3**2

    def g2(logx):
        x = np.exp(logx)
        return 1 + x * (k - x) / ((b1 - x) ** 2 + (b2 - b3) ** 2 * x)

    grid = np.linspace(-40, 40, 40001)
    for _ in range(3):  # zoom in: a lightly damped resonance is narrower than the coarse grid's spacing
        i = int(np.argmax(g2(grid)))
        grid = np.linspace(grid[max(i - 2, 0)], grid[min(i + 2, grid.size - 1)], 4001)
    i = int(np.argmax(g2(grid)))
    res = minimize_scalar(lambda t: -g2(t), bounds=(grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]),
                          method="bounded", options={"xatol": 1e-14})
    ref = np.sqrt(max(-res.fun, 1.0))
    pk = peak_gain(b1, b2, b3)
    assert pk.hinf_norm == pytest.approx(ref, rel=1e-9)
    if k > 0:
        assert pk.frequency**2 == pytest.approx(np.exp(res.x), rel=1e-4)
