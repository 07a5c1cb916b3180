"""λ2 (eq. 3.2), RDC (eq. 3.1) and the long-wave heterogeneous criterion."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from stabtools.linear.criteria import (
    instability_index,
    lambda2,
    lambda2_expr,
    long_wave_index,
    rational_driving,
    rdc_mask,
    string_stable,
)
from stabtools.linear.linearization import linearize
from stabtools.linear.transfer import platoon_gain
from stabtools.models.laws import fvdm, ovm, ovrv


def test_paper_ovrv_lambda2_is_exactly_19_over_25():
    # Remark 5.1 / eq. 3.17 with Table 1: derived exactly with sympy rationals.
    k1, k2, tau = sp.Rational(5, 100), sp.Rational(10, 100), sp.Rational(5, 2)
    exact = lambda2_expr(k1, k2, -tau * k1)
    assert exact == sp.Rational(19, 25)
    lin = linearize(ovrv(), 15.0)
    assert lin.lambda2 == pytest.approx(float(exact), rel=1e-14)
    assert not lin.string_stable


def test_lambda2_sign_equals_instability_index_sign():
    b1, b2, b3 = sp.symbols("b1 b2", positive=True) + (-sp.Symbol("c", positive=True),)
    lam = lambda2_expr(b1, b2, b3)
    k = 2 * b1 + 2 * b2 * b3 - b3**2
    # lambda2 = -beta1 K / (2 beta3^3): exact identity
    assert sp.simplify(lam - (-b1 * k / (2 * b3**3))) == 0
    assert instability_index(0.05, 0.1, -0.125) == pytest.approx(2 * 0.05 + 2 * 0.1 * -0.125 - 0.125**2)


def test_rdc_names_failures():
    r = rational_driving(0.1, -0.2, 0.3)
    assert not r.ok and r.failed == ("beta2 > 0", "beta3 < 0")
    assert str(r) == "RDC violated: beta2 > 0, beta3 < 0"
    assert rational_driving(0.1, 0.2, -0.3).ok
    assert rdc_mask([0.1, 0.1], [0.2, 0.2], [-0.3, 0.3]).tolist() == [True, False]


@pytest.mark.parametrize("alpha", [0.3, 0.6, 1.0, 2.0])
@pytest.mark.parametrize("speed", [5.0, 15.0, 25.0])
def test_ovm_matches_bando_criterion(alpha, speed):
    # Bando et al. (1995): linearly stable iff V'(h) < alpha/2.
    m = ovm(alpha=alpha)
    lin = linearize(m, speed)
    p = m.defaults
    dV = p["vmax"] / (2 * p["w"]) / np.cosh((lin.gap - p["sc"]) / p["w"]) ** 2
    assert lin.string_stable == (dV < alpha / 2)
    assert np.sign(lin.lambda2) == np.sign(dV - alpha / 2)


@pytest.mark.parametrize("kappa, lam", [(0.41, 0.2), (0.41, 0.5), (0.2, 0.1), (1.0, 0.05)])
@pytest.mark.parametrize("speed", [8.0, 15.0, 22.0])
def test_fvdm_matches_jiang_criterion(kappa, lam, speed):
    # Jiang, Wu & Zhu (2001): stable iff V'(h) < kappa/2 + lambda.
    m = fvdm(kappa=kappa, lam=lam)
    lin = linearize(m, speed)
    p = m.defaults
    dV = p["vmax"] / (2 * p["w"]) / np.cosh((lin.gap - p["sc"]) / p["w"]) ** 2
    assert lin.string_stable == (dV < kappa / 2 + lam)


rdc_betas = st.tuples(
    st.floats(1e-3, 2.0), st.floats(1e-3, 2.0), st.floats(-2.0, -1e-3)
)


@settings(max_examples=60, deadline=None)
@given(st.lists(rdc_betas, min_size=1, max_size=6))
def test_long_wave_index_is_small_frequency_slope(beta):
    # Independent check of the docstring's derivation: d ln prod|G_i|^2 / d(w^2) at w -> 0, by finite
    # differences of the exact platoon gain.
    beta = np.array(beta)
    w = 1e-4 * min(1.0, float(np.sqrt(beta[:, 0].min())))
    slope = 2 * np.log(platoon_gain(beta, w)) / w**2
    expected = len(beta) * long_wave_index(*beta.T)
    assert slope == pytest.approx(expected, rel=1e-3, abs=1e-6 * max(1.0, abs(expected)))


def test_long_wave_index_homogeneous_has_sign_of_lambda2():
    for b in [(0.05, 0.1, -0.125), (0.1, 0.6, -0.2)]:
        assert np.sign(long_wave_index(*np.array([b] * 3).T)) == np.sign(lambda2(*b))
    assert string_stable(0.1, 0.6, -0.2)


def _exact_lambda2(b1: float, b2: float, b3: float):
    """Eq. 3.2 in exact rational arithmetic on the given floats (an independent reference)."""
    from fractions import Fraction

    f1, f2, f3 = Fraction(b1), Fraction(b2), Fraction(b3)
    return f1 / f3**3 * (f3**2 / 2 - f2 * f3 - f1)


@pytest.mark.parametrize("eps", [1e-3, 1e-6, 1e-9, 1e-12, 1e-13, 1e-15, 1e-30, 1e-100])
def test_lambda2_approaching_the_rdc_boundary_beta3_to_0_minus(eps):
    """β3 = −ε → 0⁻ (the RDC's β3 < 0 about to fail): λ2 ≈ β1²/ε³ → +∞, finite and accurate to ulps."""
    b1, b2, b3 = 0.05, 0.10, -eps  # Table 1's k1, k2 with the attacked β3 pushed to the boundary
    got = float(lambda2(b1, b2, b3))
    exact = _exact_lambda2(b1, b2, b3)
    assert got > 0 and np.isfinite(got)
    assert abs(got - float(exact)) <= 8 * np.finfo(float).eps * abs(float(exact))
    assert string_stable(b1, b2, b3) == False  # noqa: E712 - numpy bool


def test_lambda2_beyond_the_float_range_and_at_the_pole():
    # 0.05² / (1e-110)³ = 2.5e327 exceeds the float range: +inf with the right sign, no warning
    with np.errstate(all="raise"):
        assert lambda2(0.05, 0.1, -1e-110) == np.inf
        # β3 = 0 exactly: the pole of eq. 3.2 (limits +∞ from β3 < 0, −∞ from β3 > 0): undefined, for either zero
        assert np.isnan(lambda2(0.05, 0.1, 0.0)) and np.isnan(lambda2(0.05, 0.1, -0.0))
    assert not string_stable(0.05, 0.1, 0.0)
    # vectorised: only the zero entry is NaN
    out = lambda2([0.05, 0.05, 0.05], [0.1, 0.1, 0.1], [-0.125, 0.0, 0.125])
    assert np.isnan(out[1]) and out[0] == pytest.approx(0.76, rel=1e-14) and np.isfinite(out[2])


@pytest.mark.parametrize("b1, b2, b3", [
    (1e6, 1e3, -1e-3), (1e-8, 1e4, -1e3), (1e6, 1e-6, -1e3), (1e-10, 1e-10, -1e-10), (3e8, 2e4, -5e2),
    (0.05, 0.1, -0.3162277660168379),  # close to λ2 = 0 (K = 2β1 + 2β2β3 − β3² ≈ 0): cancellation
])
def test_lambda2_stiff_parameters_within_the_forward_error_bound(b1, b2, b3):
    """Stiff β (many orders of magnitude apart): |λ2 − exact| ≤ 8 ε |β1/β3³| (β3²/2 + |β2β3| + |β1|), the
    rounding bound of eq. 3.2's three terms (derived from the standard model of float arithmetic)."""
    got = float(lambda2(b1, b2, b3))
    exact = float(_exact_lambda2(b1, b2, b3))
    bound = 8 * np.finfo(float).eps * abs(b1 / b3**3) * (b3**2 / 2 + abs(b2 * b3) + abs(b1))
    assert abs(got - exact) <= bound
    # the sign is that of K (λ2 = −β1 K / (2β3³)) whenever |K| is above its own rounding level
    k = float(instability_index(b1, b2, b3))
    if abs(k) > 8 * np.finfo(float).eps * (2 * abs(b1) + 2 * abs(b2 * b3) + b3**2):
        assert np.sign(got) == np.sign(k)
