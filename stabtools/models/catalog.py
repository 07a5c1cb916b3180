"""The published car-following laws: IDM, OVRV, Bando's OVM and the FVDM, with their default parameters.

Each function returns a :class:`~stabtools.models.carfollowing.CarFollowingModel` (a sympy law and its
``Param`` records, defaults from Table 1 of the seed paper or the model's source); :data:`MODELS` maps their
names to them.  The laws are :class:`~stabtools.models.carfollowing.LawRecipe` s: the sympy expression is built
on first use of :attr:`~stabtools.models.carfollowing.CarFollowingModel.expr`, so building a model (and
simulating it from cached artefacts, :mod:`stabtools.linear.numerics`) needs no sympy.  Dispatch by name (:func:`~stabtools.models.laws.get_model`) is in :mod:`stabtools.models.laws`.

May import: :mod:`stabtools.models.carfollowing`, sympy.

References
----------
.. [1] S. Wang et al., "Cyberattacks on Adaptive Cruise Control Vehicles: An Analytical Characterization"
   (the seed paper; eq. numbers refer to it).
.. [2] M. Treiber, A. Hennecke, D. Helbing, "Congested traffic states in empirical observations and
   microscopic simulations", Phys. Rev. E 62, 1805 (2000). doi:10.1103/PhysRevE.62.1805
.. [3] M. Bando et al., "Dynamical model of traffic congestion and numerical simulation", Phys. Rev. E 51,
   1035 (1995). doi:10.1103/PhysRevE.51.1035
.. [4] R. Jiang, Q. Wu, Z. Zhu, "Full velocity difference model for a car-following theory", Phys. Rev. E 64,
   017101 (2001). doi:10.1103/PhysRevE.64.017101
.. [5] G. Gunter et al., "Model-based string stability of adaptive cruise control systems using field data",
   IEEE T-IV 5(1), 2019. doi:10.1109/TIV.2019.2955368
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping

from stabtools.core.lazy import sympy as sp
from stabtools.models.carfollowing import CarFollowingModel, LawRecipe, Param, state_symbols

__all__ = ["idm", "ovrv", "ovm", "fvdm", "MODELS"]


def _built_once(build: Callable[..., CarFollowingModel]) -> Callable[..., CarFollowingModel]:
    """``build(**defaults)`` with the law built once per process (a model is immutable; building IDM's sympy
    ``Max`` costs ~20 ms) and the replaced defaults applied to that one model (``with_defaults``)."""
    base = functools.lru_cache(maxsize=1)(build)

    @functools.wraps(build)
    def model(**defaults: float) -> CarFollowingModel:
        return _with(base(), defaults)

    return model


def _positive(name, default, unit, description, source="") -> Param:
    return Param(name, default, unit, description, lower=0.0, source=source)


@_built_once
def idm(**defaults: float) -> CarFollowingModel:
    """Intelligent Driver Model (eq. 2.13–2.14), defaults from Table 1 [2].

    ``f = a [1 - (v/v0)^exponent - (s*/s)^2]`` with
    ``s* = s0 + max(0, v T - v dv / (2 sqrt(a b)))`` (``dv = v_leader - v``).

    Parameters
    ----------
    **defaults : float
        Replacements of the Table 1 defaults: ``v0`` [m/s], ``T`` [s], ``s0`` [m], ``a`` [m/s^2],
        ``b`` [m/s^2], ``exponent`` [-].

    Returns
    -------
    CarFollowingModel

    Examples
    --------
    >>> from stabtools import idm
    >>> hdv = idm()
    >>> [p.name for p in hdv.params]
    ['v0', 'T', 's0', 'a', 'b', 'exponent']
    >>> round(float(hdv.accel(30.0, 0.0, 15.0)), 4)
    0.3788
    """
    p = (
        _positive("v0", 30.0, "m/s", "desired speed", "Table 1"),
        _positive("T", 1.5, "s", "time gap", "Table 1"),
        _positive("s0", 2.0, "m", "minimum spacing", "Table 1"),
        _positive("a", 1.4, "m/s^2", "maximum acceleration", "Table 1"),
        _positive("b", 2.0, "m/s^2", "comfortable deceleration", "Table 1"),
        _positive("exponent", 4.0, "", "acceleration exponent", "eq. 2.13"),
    )
    model = CarFollowingModel(
        "idm", LawRecipe(("catalog", "idm"), _idm_law), p, 5.0, "Intelligent Driver Model (human driver)",
        "Treiber et al. 2000", "v0"
    )
    return model.with_defaults(**defaults) if defaults else model


@_built_once
def ovrv(**defaults: float) -> CarFollowingModel:
    """Optimal-velocity-relative-velocity ACC law (eq. 2.15), defaults from Table 1 [5].

    ``f = k1 (s - eta - tau v) + k2 dv``.

    Parameters
    ----------
    **defaults : float
        Replacements of the Table 1 defaults: ``k1`` [1/s^2], ``k2`` [1/s], ``eta`` [m], ``tau`` [s].

    Returns
    -------
    CarFollowingModel

    Examples
    --------
    >>> from stabtools import ovrv
    >>> acc = ovrv()
    >>> {p.name: p.default for p in acc.params}
    {'k1': 0.05, 'k2': 0.1, 'eta': 21.51, 'tau': 2.5}
    >>> ovrv(tau=2.0).param("tau").default
    2.0
    """
    p = (
        _positive("k1", 0.05, "1/s^2", "ACC gap gain", "Table 1"),
        _positive("k2", 0.10, "1/s", "ACC relative-speed gain", "Table 1"),
        Param("eta", 21.51, "m", "jam distance", lower=0.0, lower_inclusive=True, source="Table 1"),
        _positive("tau", 2.5, "s", "desired time gap", "Table 1"),
    )
    return _with(CarFollowingModel("ovrv", LawRecipe(("catalog", "ovrv"), _ovrv_law), p, 5.0, "OVRV adaptive cruise control", "Gunter et al. 2019"),
                 defaults)


def _symbols(model: CarFollowingModel) -> dict:
    return {p.name: p.symbol for p in model.params}


def _idm_law(model: CarFollowingModel):
    """``a [1 - (v/v0)^exponent - (s*/s)^2]``, ``s* = s0 + max(0, v T - v dv / (2 sqrt(a b)))`` (eq. 2.13–2.14)."""
    S, DV, V = state_symbols()
    q = _symbols(model)
    v0, T, s0, a, b, d = (q[n] for n in ("v0", "T", "s0", "a", "b", "exponent"))
    s_star = s0 + sp.Max(0, V * T - V * DV / (2 * sp.sqrt(a * b)))
    return a * (1 - (V / v0) ** d - (s_star / S) ** 2)


def _ovrv_law(model: CarFollowingModel):
    """``k1 (s - eta - tau v) + k2 dv`` (eq. 2.15)."""
    S, DV, V = state_symbols()
    q = _symbols(model)
    return q["k1"] * (S - q["eta"] - q["tau"] * V) + q["k2"] * DV


def _optimal_velocity(model: CarFollowingModel):
    S, _, _ = state_symbols()
    q = _symbols(model)
    vmax, sc, w = q["vmax"], q["sc"], q["w"]
    return vmax / 2 * (sp.tanh((S - sc) / w) + sp.tanh(sc / w))


def _ovm_law(model: CarFollowingModel):
    """``alpha (V(s) - v)`` (Bando et al. 1995)."""
    _, _, V = state_symbols()
    return _symbols(model)["alpha"] * (_optimal_velocity(model) - V)


def _fvdm_law(model: CarFollowingModel):
    """``kappa (V(s) - v) + lam dv`` (Jiang et al. 2001)."""
    _, DV, V = state_symbols()
    q = _symbols(model)
    return q["kappa"] * (_optimal_velocity(model) - V) + q["lam"] * DV


def _ov_params():
    return (
        _positive("vmax", 33.0, "m/s", "optimal-velocity plateau (2x half-height)"),
        _positive("sc", 20.0, "m", "inflection gap of the optimal-velocity function"),
        _positive("w", 10.0, "m", "width of the optimal-velocity function"),
    )


@_built_once
def ovm(**defaults: float) -> CarFollowingModel:
    """Bando's optimal-velocity model [3] with a tanh optimal-velocity function of the gap.

    ``f = alpha (V(s) - v)``, ``V(s) = vmax/2 [tanh((s - sc)/w) + tanh(sc/w)]``.  Published linear
    criterion: string stable iff ``V'(s_e) < alpha/2``.

    Parameters
    ----------
    **defaults : float
        Replacements of the defaults: ``alpha`` [1/s], ``vmax`` [m/s], ``sc`` [m], ``w`` [m].

    Returns
    -------
    CarFollowingModel
    """
    ov = _ov_params()
    p = (_positive("alpha", 0.6, "1/s", "sensitivity"), *ov)
    return _with(CarFollowingModel("ovm", LawRecipe(("catalog", "ovm"), _ovm_law), p, 5.0, "Bando optimal-velocity model", "Bando et al. 1995",
                                   "vmax"), defaults)


@_built_once
def fvdm(**defaults: float) -> CarFollowingModel:
    """Full velocity difference model [4]: ``f = kappa (V(s) - v) + lam dv``.

    Published linear criterion: string stable iff ``V'(s_e) < kappa/2 + lam``.

    Parameters
    ----------
    **defaults : float
        Replacements of the defaults: ``kappa`` [1/s], ``lam`` [1/s], ``vmax`` [m/s], ``sc`` [m], ``w`` [m].

    Returns
    -------
    CarFollowingModel
    """
    ov = _ov_params()
    p = (_positive("kappa", 0.41, "1/s", "sensitivity"), _positive("lam", 0.2, "1/s", "relative-speed gain"), *ov)
    return _with(CarFollowingModel("fvdm", LawRecipe(("catalog", "fvdm"), _fvdm_law), p, 5.0, "Full velocity difference model", "Jiang et al. 2001",
                                   "vmax"), defaults)


def _with(model: CarFollowingModel, defaults: Mapping[str, float]) -> CarFollowingModel:
    return model.with_defaults(**defaults) if defaults else model


#: Built-in models by name.
MODELS: dict[str, Callable[..., CarFollowingModel]] = {"idm": idm, "ovrv": ovrv, "ovm": ovm, "fvdm": fvdm}
