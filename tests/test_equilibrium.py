"""Equilibrium gap and speed: closed forms, numeric roots, clear errors."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import brentq

from stabtools.core.errors import EquilibriumError
from stabtools.linear.equilibrium import closed_form_gap, closed_form_speed, equilibrium_gap, equilibrium_speed
from stabtools.models.laws import V, custom_model, fvdm, idm, ovm, ovrv


def idm_gap(v, v0=30.0, T=1.5, s0=2.0, d=4.0):
    # Textbook IDM equilibrium (Treiber & Kesting 2013, eq. 11.20): s_e = (s0 + vT) / sqrt(1 - (v/v0)^d).
    return (s0 + v * T) / np.sqrt(1 - (v / v0) ** d)


def test_ovrv_closed_forms():
    m = ovrv()
    k1, k2, eta, tau = m.symbols
    assert sp.simplify(closed_form_gap(m) - (eta + tau * V)) == 0
    assert closed_form_speed(m) is not None
    assert equilibrium_gap(m, 15.0) == pytest.approx(21.51 + 2.5 * 15.0, rel=1e-15)
    assert equilibrium_speed(m, 59.01) == pytest.approx(15.0, rel=1e-14)


@pytest.mark.parametrize("v", [0.0, 1.0, 10.0, 20.0, 29.0])
def test_idm_gap_matches_textbook(v):
    assert equilibrium_gap(idm(), v) == pytest.approx(idm_gap(v), rel=1e-13)


def test_idm_speed_is_inverse_of_gap():
    v = np.array([0.5, 5.0, 15.0, 25.0, 29.5])
    assert np.allclose(equilibrium_speed(idm(), idm_gap(v)), v, rtol=1e-10, atol=1e-10)


def test_vectorised_over_params():
    out = equilibrium_gap(idm(), np.array([10.0, 20.0]), {"T": np.array([[1.0], [2.0]])})
    assert out.shape == (2, 2)
    assert out[1, 0] == pytest.approx(idm_gap(10.0, T=2.0))


@pytest.mark.parametrize("model", [ovm(), fvdm()])
def test_numeric_root_for_tanh_models(model):
    # ovm/fvdm have no closed-form s_e picked by sympy; the bisection must agree with brentq.
    pars = model.defaults
    for v in (5.0, 15.0, 25.0):
        def residual(s, v=v):
            return float(model.compiled.f0(s, v, *pars.values()))
        ref = brentq(residual, 1e-6, 1e4, xtol=1e-14)
        assert equilibrium_gap(model, v) == pytest.approx(ref, rel=1e-10)


def test_custom_model_numeric_speed():
    m = custom_model("a*(1 - (v/v0)**2) - c/s", {"a": 1.0, "v0": 30.0, "c": 10.0})
    # Independent: 1 - (v/30)^2 = 10/s  =>  s = 10 / (1 - (v/30)^2).
    assert equilibrium_gap(m, 15.0) == pytest.approx(10 / (1 - 0.25), rel=1e-10)


def test_errors():
    with pytest.raises(EquilibriumError, match=r"at speed 31 m/s \(speeds must be >= 0 and below v0 = 30"):
        equilibrium_gap(idm(), 31.0)
    with pytest.raises(EquilibriumError, match="at gap 1.5 m"):
        equilibrium_speed(idm(), 1.5)  # shorter than s0 = 2 m
    with pytest.raises(EquilibriumError, match="at speed -1 m/s"):
        equilibrium_gap(ovrv(), -1.0)
    assert np.isnan(equilibrium_gap(idm(), [10.0, 35.0], strict=False)[1])


def test_failed_numeric_equilibria_name_the_bracket():
    """A transcendental law goes to the bisection; when it finds no sign change the message says where it looked.

    ``f(s, 0, v) = tanh(s) − 2 − v`` < 0 for every gap and speed >= 0 (|tanh| < 1), so no equilibrium exists.
    """
    from stabtools.core.errors import EquilibriumError
    from stabtools.linear.equilibrium import MAX_GAP, MAX_SPEED, equilibrium_speed

    m = custom_model("tanh(s) - 2 - v", {})
    with pytest.raises(EquilibriumError, match=rf"at speed 10 m/s \(.*bracket \[1e-09, {MAX_GAP:g}\] m\)$"):
        equilibrium_gap(m, 10.0)
    with pytest.raises(EquilibriumError, match=rf"at gap 30 m \(.*bracket \[0, {MAX_SPEED:g}\] m/s\)$"):
        equilibrium_speed(m, 30.0)
    with pytest.raises(EquilibriumError, match=r"at speed -1 m/s \(speeds must be >= 0\)$"):
        equilibrium_gap(m, -1.0)
    with pytest.raises(EquilibriumError, match=r"at gap 0 m \(gaps must be > 0\)$"):
        equilibrium_speed(m, 0.0)


@pytest.mark.parametrize("model", [idm(), ovrv(), custom_model("k1*(s - eta - tau*v) + k2*dv",
                                                            {"k1": 0.05, "k2": 0.1, "eta": 21.51, "tau": 2.5})])
def test_gap_closed_form_is_sympys_simplified_root(model):
    # the gap solve skips sympy.solve's final simplify (start-up time); the selected root must be the very
    # expression the simplified solve selects (independent: sympy.solve with its default simplify=True)
    from stabtools.linear.equilibrium import _select_branch, _try_solve
    from stabtools.models.carfollowing import DV, S

    f0 = model.expr.subs(DV, 0)
    simplified = _select_branch(model, tuple(sp.solve(f0, S)), S, V, [0.0, 5.0, 15.0]).expr
    assert simplified is not None
    assert closed_form_gap(model) == simplified
    assert _try_solve(f0, S, simplify=False) != () and _try_solve(f0, S, simplify=False) is not None


def test_analyze_start_up_does_not_import_sympy_physics():
    # sympy.physics.units (~0.4 s) is imported only by sympy's simplify; the gap solve of `analyze` must not need it
    import subprocess
    import sys

    code = ("import sys; from stabtools.linear.linearization import linearize; from stabtools.models.laws import "
            "idm, ovrv; linearize(ovrv(), 20.0); linearize(idm(), 20.0); "
            "print(any(m.startswith('sympy.physics') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
