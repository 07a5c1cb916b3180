"""Model records, validation, built-ins and custom models."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from stabtools.core.errors import ParameterError, ParseError
from stabtools.models.laws import DV, MODELS, S, V, custom_model, get_model, idm, ovrv


def test_table1_defaults():
    # Table 1 of the paper.
    assert idm().defaults == {"v0": 30.0, "T": 1.5, "s0": 2.0, "a": 1.4, "b": 2.0, "exponent": 4.0}
    assert ovrv().defaults == {"k1": 0.05, "k2": 0.10, "eta": 21.51, "tau": 2.5}
    assert idm().length == ovrv().length == 5.0


def test_ovrv_expression_is_eq_2_15():
    m = ovrv()
    k1, k2, eta, tau = m.symbols
    assert sp.simplify(m.expr - (k1 * (S - eta - tau * V) + k2 * DV)) == 0


def test_idm_expression_is_eq_2_13_with_max():
    m = idm()
    v0, T, s0, a, b, d = m.symbols
    s_star = s0 + sp.Max(0, V * T - V * DV / (2 * sp.sqrt(a * b)))
    assert sp.simplify(m.expr - a * (1 - (V / v0) ** d - (s_star / S) ** 2)) == 0
    # The max{0, .} is active: a fast-approaching vehicle with large positive dv has s* = s0.
    assert m.accel(30.0, 20.0, 10.0) == pytest.approx(1.4 * (1 - (10 / 30) ** 4 - (2 / 30) ** 2))


def test_accel_broadcasts():
    m = idm()
    out = m.accel(np.array([20.0, 30.0]), 0.0, np.array([[5.0], [10.0]]))
    assert out.shape == (2, 2)


@pytest.mark.parametrize(
    "factory, name, value, message",
    [
        (ovrv, "k1", -0.1, r"The 'k1' parameter of ovrv must be > 0. Got -0.1 instead."),
        (idm, "T", 0.0, r"The 'T' parameter of idm must be > 0. Got 0 instead."),
        (idm, "v0", -3.0, r"The 'v0' parameter of idm must be > 0. Got -3 instead."),
        (ovrv, "tau", math.inf, r"The 'tau' parameter of ovrv must be > 0. Got inf instead."),
        (ovrv, "k2", math.nan, r"The 'k2' parameter of ovrv must be > 0. Got nan instead."),
        (ovrv, "eta", -1.0, r"The 'eta' parameter of ovrv must be >= 0"),
    ],
)
def test_domain_errors_name_the_parameter(factory, name, value, message):
    with pytest.raises(ParameterError, match=message.replace("(", r"\(").replace(")", r"\)")):
        factory().resolve({name: value})
    with pytest.raises(ValueError):  # also catchable as a built-in
        factory(**{name: value})


def test_unknown_parameter_and_model():
    with pytest.raises(ParameterError, match="unknown parameter 'k3' for model ovrv; choose from k1, k2, eta, tau"):
        ovrv().resolve({"k3": 1.0})
    with pytest.raises(ParameterError, match="unknown model 'idn'; choose from fvdm, idm, ovm, ovrv"):
        get_model("idn")


def test_array_parameters_validated_elementwise():
    with pytest.raises(ParameterError, match="Got -1 instead"):
        ovrv().resolve({"k1": np.array([0.1, -1.0])})
    vals = ovrv().resolve({"k1": np.array([0.1, 0.2])})
    assert vals["k1"].shape == (2,)


def test_with_defaults_returns_validated_copy():
    m = ovrv().with_defaults(k1=0.08)
    assert m.defaults["k1"] == 0.08 and ovrv().defaults["k1"] == 0.05


def test_get_model_dispatches_every_builtin():
    for name in MODELS:
        assert get_model(name).name == name


def test_custom_model_equals_builtin_law():
    m = custom_model("k1*(s - eta - tau*v) + k2*dv", {"k1": 0.05, "k2": 0.1, "eta": 21.51, "tau": 2.5})
    ref = ovrv()
    for s, dv, v in [(30.0, 0.0, 5.0), (60.0, -1.0, 15.0)]:
        assert m.accel(s, dv, v) == pytest.approx(ref.accel(s, dv, v), rel=1e-14)


def test_custom_model_errors():
    with pytest.raises(ParseError, match="unknown name 'kk'"):
        custom_model("kk*s", {"k": 1.0})
    with pytest.raises(ParameterError, match="declared but not used"):
        custom_model("k*s", {"k": 1.0, "unused": 2.0})
    with pytest.raises(ParameterError, match="reserved"):
        custom_model("s", {"v": 1.0})
    with pytest.raises(ParameterError, match="must be finite"):
        custom_model("k*s", {"k": math.inf})
    with pytest.raises(ParameterError, match="must be a number"):
        custom_model("k*s", {"k": "1"})


def test_markdown_repr():
    assert "k1" in ovrv()._repr_markdown_()


def test_catalog_law_built_once_and_defaults_not_shared():
    """The catalog builds each law once per process; a replaced default gives a new model and leaves the shared
    one at Table 1's value (T = 1.5 s)."""
    from stabtools.models import catalog

    assert catalog.idm() is catalog.idm() and catalog.fvdm() is catalog.fvdm()
    assert catalog.idm(T=1.2).param("T").default == 1.2
    assert catalog.idm().param("T").default == 1.5
