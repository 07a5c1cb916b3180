"""stabtools.linear.closedforms: numeric helpers against the printed formulas and hand-derived values."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from stabtools.core.errors import ParameterError
from stabtools.linear import closedforms as cf
from stabtools.linear.closedforms import DELTA, DELTA1, DELTA2, K1, K2, TAU

gain = st.floats(0.01, 2.0)
P1, P2 = cf.printed().type1, cf.printed().type2


@cache  # lambdified once per formula, not once per hypothesis example
def _printed(expr, *args):
    return sp.lambdify((*args, K1, K2, TAU), expr, "numpy")


@settings(max_examples=40, deadline=None)
@given(k1=gain, k2=gain, tau=st.floats(0.2, 4.0))
def test_scalar_helpers_match_printed_formulas(k1, k2, tau):
    # reference: the printed eq. 3.8 / 3.6 / 3.14 / 3.17, lambdified independently
    ref = _printed(P1.delta_star)(k1, k2, tau)
    assert cf.delta_star(k1, k2, tau) == pytest.approx(ref, rel=1e-12, abs=1e-14)
    assert cf.rdc_bound(k1, k2, tau) == pytest.approx(tau * k1, rel=1e-14)
    assert cf.parameter_condition(k1, k2, tau) == pytest.approx(2 * tau**2 * k1 + 2 * tau * k2 - 1, abs=1e-12)
    assert cf.lambda2_unattacked(k1, k2, tau) == pytest.approx(
        _printed(P1.lambda2_unattacked)(k1, k2, tau), rel=1e-10)


@settings(max_examples=40, deadline=None)
@given(k1=gain, k2=gain, tau=st.floats(0.2, 4.0), d=st.floats(-2.0, 2.0))
def test_lambda2_type1_and_p_match_printed(k1, k2, tau, d):
    if abs(d - tau * k1) < 1e-3:
        return  # pole of eq. 3.7
    lam = _printed(P1.lambda2, DELTA)(d, k1, k2, tau)
    assert cf.lambda2_type1(d, k1, k2, tau) == pytest.approx(lam, rel=1e-9)
    p = _printed(P1.p, DELTA)(d, k1, k2, tau)
    assert cf.p_poly(d, k1, k2, tau) == pytest.approx(p, rel=1e-9, abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(d1=st.floats(-0.95, 2.0), d2=st.floats(-0.95, 2.0), k1=gain, k2=gain, tau=st.floats(0.2, 4.0))
def test_type2_helpers_match_printed(d1, d2, k1, k2, tau):
    ref = _printed(P2.lambda2, DELTA1, DELTA2)(d1, d2, k1, k2, tau)
    assert cf.lambda2_type2(d1, d2, k1, k2, tau) == pytest.approx(ref, rel=1e-9, abs=1e-12)
    th = _printed(P2.theta, DELTA1, DELTA2)(d1, d2, k1, k2, tau)
    assert cf.theta(d1, d2, k1, k2, tau) == pytest.approx(th, rel=1e-9, abs=1e-12)
    # λ̂2 − λ2 = θ / (2τ³k1) (eq. 4.16 with the factor derived in test_paper)
    lam0 = cf.lambda2_unattacked(k1, k2, tau)
    assert ref - lam0 == pytest.approx(th * cf.theta_factor(k1, k2, tau), rel=1e-7, abs=1e-9)


def test_helpers_broadcast():
    d = np.linspace(-0.1, 0.1, 5)
    assert cf.lambda2_type1(d).shape == (5,)
    assert cf.theta(d[:, None], d[None, :]).shape == (5, 5)
    assert cf.lambda2_type2(0.0, d).shape == (5,)
    assert isinstance(cf.delta_star(), float)


def test_boundary_curves_lie_on_zero_sets():
    d2 = np.linspace(-0.9, 1.0, 50)
    d1 = cf.lambda2_type2_zero_delta1(d2)
    assert np.max(np.abs(cf.lambda2_type2(d1, d2))) < 1e-13
    d1 = np.linspace(-0.9, 1.0, 50)
    assert np.max(np.abs(cf.theta(d1, cf.theta_zero_delta2(d1)))) < 1e-13


def test_omega_interval_cases():
    ds = cf.delta_star()
    assert cf.omega_interval(r=0.12) == pytest.approx((ds, 0.12))
    assert cf.omega_interval(r=0.3) == pytest.approx((ds, 0.125))  # clipped by the RDC δ < τk1
    g = dict(k1=0.5, k2=0.5, tau=2.0)  # δ* ≈ 0.382 > 0: stable baseline
    assert cf.omega_interval(**g, r=0.2) is None
    assert cf.omega_interval_paper(**g, r=0.2) is None


def test_degrading_intervals_touching_root():
    # k1 = 0.8, k2 = 0.1, τ = 2.5: q(0) = k1³τ⁴ + 4k1²k2τ³ − 6k1²τ² = 0, so p = δ²(3.5δ − 11) (hand-derived):
    # p < 0 for δ < 22/7 except the double root δ = 0 → two intervals meeting at 0.
    assert cf.p_poly(0.5, k1=0.8) == pytest.approx(0.25 * (3.5 * 0.5 - 11))
    out = cf.degrading_intervals(k1=0.8, r=1.0)
    assert len(out) == 2
    assert out[0] == pytest.approx((-1.0, 0.0), abs=1e-12) and out[1] == pytest.approx((0.0, 1.0), abs=1e-12)
    assert cf.degrading_intervals(r=0.0) == ()


def test_split_positive_factor():
    rest, pos = cf.split_positive_factor(-6 * K1 * TAU**2 * (DELTA - 1))
    assert pos.is_positive and sp.simplify(rest * pos + 6 * K1 * TAU**2 * (DELTA - 1)) == 0
    assert sp.simplify(rest - (1 - DELTA)) == 0 or sp.simplify(rest + (DELTA - 1)) == 0


def test_errors_name_the_parameter():
    with pytest.raises(ParameterError, match="'k1' parameter of ovrv must be > 0"):
        cf.delta_star(-0.1)
    with pytest.raises(ParameterError, match="'r' parameter"):
        cf.omega_interval(r=-0.1)
