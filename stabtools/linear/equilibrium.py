"""Equilibrium (uniform flow) solutions ``f(s_e, 0, v_e) = 0``.

The equilibrium gap ``s_e(v)`` and speed ``v_e(s)`` are taken in closed form where sympy finds a unique
admissible branch (OVRV, IDM's ``s_e``), and otherwise by a vectorised bisection that brackets the root,
so arrays of speeds (and parameters) are solved in one call.  Where no root exists a clear
:class:`~stabtools.core.errors.EquilibriumError` is raised (scalar input) or NaN returned (``strict=False``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from stabtools.core.errors import EquilibriumError
from stabtools.core.lazy import sympy as sp
from stabtools.core.roots import bisect
from stabtools.models.laws import CarFollowingModel, state_symbols

__all__ = ["equilibrium_gap", "equilibrium_speed", "closed_form_gap", "closed_form_speed", "numeric_gap"]

#: Largest gap searched by the numeric root finder [m].
MAX_GAP = 1.0e5
#: Largest speed searched by the numeric root finder when the model declares no bound [m/s].
MAX_SPEED = 1.0e3
_BISECTION_STEPS = 200
_MAX_OPS = 400


@dataclass(frozen=True)
class _ClosedForm:
    expr: sp.Expr | None
    func: Callable | None


def _select_branch(model: CarFollowingModel, solutions, var: sp.Symbol, other: sp.Symbol, probes) -> _ClosedForm:
    """Keep the unique solution that is real and positive at the default parameters on ``probes``."""
    good = []
    defaults = {p.symbol: p.default for p in model.params}
    for sol in solutions:
        if sp.count_ops(sol) > _MAX_OPS:
            continue
        func = sp.lambdify((other, *model.symbols), sol, modules=np)  # module, not "numpy": no `from numpy import *`
        with np.errstate(all="ignore"):
            try:
                vals = np.array([complex(func(x, *defaults.values())) for x in probes])
            except (TypeError, ValueError, ZeroDivisionError, OverflowError):
                continue
        residual_ok = True
        for x, val in zip(probes, vals, strict=True):
            if not (np.isfinite(val) and abs(val.imag) < 1e-9 and val.real > 0):
                residual_ok = False
                break
            res = model.compiled.f0(val.real, x, *defaults.values()) if var is state_symbols()[0] else model.compiled.f0(
                x, val.real, *defaults.values())
            if not abs(res) < 1e-8:
                residual_ok = False
                break
        if residual_ok:
            good.append((sol, func))
    if len(good) == 1:
        return _ClosedForm(*good[0])
    return _ClosedForm(None, None)


@lru_cache(maxsize=256)
def _try_solve(f0: sp.Expr, var: sp.Symbol, max_degree: int = 4, simplify: bool = True) -> tuple:
    """Closed-form roots in ``var`` only when ``f0`` is a rational function of it of low degree.

    ``simplify=False`` skips ``sympy.solve``'s final ``simplify`` and ``checksol`` of each root (which import
    ``sympy.physics.units``, about 0.4 s of a command's start-up); the gap solve uses it — the root it selects
    for the shipped laws is the same expression either way (``tests/test_equilibrium.py``), and every root is
    checked by its residual at probe speeds (:func:`_select_branch`) before use.

    Transcendental laws (tanh, exp, ...) go straight to the numeric root finder: ``sympy.solve`` can take
    minutes on them and rarely returns a usable branch.  Cached by the law itself, so models that differ only
    in their default parameter values (``with_defaults``, ``--set``) share one (seconds-long) solve; the branch
    is then selected per model at its own defaults.
    """
    if sp.count_ops(f0) > _MAX_OPS or not f0.is_rational_function(var):
        return ()
    try:
        num = sp.numer(sp.together(f0))
        if sp.degree(num, var) > max_degree:
            return []
        return tuple(sp.solve(f0, var, simplify=simplify, check=simplify))
    except (NotImplementedError, ValueError, TypeError, sp.PolynomialError):
        return ()


@lru_cache(maxsize=256)
def _closed_gap(model: CarFollowingModel) -> _ClosedForm:
    S, DV, V = state_symbols()
    f0 = model.expr.subs(DV, 0)
    sols = _try_solve(f0, S, simplify=False)
    vmax = _speed_bound_default(model)
    probes = [0.0, 0.25 * vmax, 0.5 * vmax] if np.isfinite(vmax) else [0.0, 5.0, 15.0]
    return _select_branch(model, sols, S, V, probes)


@lru_cache(maxsize=256)
def _closed_speed(model: CarFollowingModel) -> _ClosedForm:
    S, DV, V = state_symbols()
    f0 = model.expr.subs(DV, 0)
    sols = _try_solve(f0, V, max_degree=2)
    # probe gaps where the closed-form gap says the equilibrium speed is moderate
    gaps = []
    for v in (1.0, 10.0):
        try:
            gaps.append(float(equilibrium_gap(model, v)))
        except EquilibriumError:
            pass
    return _select_branch(model, sols, V, S, gaps or [30.0, 50.0])


def closed_form_gap(model: CarFollowingModel) -> sp.Expr | None:
    """The closed-form equilibrium gap ``s_e(v; params)`` [m], or ``None`` if sympy finds no unique branch.

    Parameters
    ----------
    model : CarFollowingModel
        The car-following law whose equilibrium condition ``f(s, 0, v) = 0`` is solved for ``s``.

    Returns
    -------
    sympy.Expr or None

    Examples
    --------
    >>> from stabtools import ovrv
    >>> from stabtools.linear.equilibrium import closed_form_gap
    >>> closed_form_gap(ovrv())
    eta + tau*v
    """
    return _closed_gap(model).expr


def closed_form_speed(model: CarFollowingModel) -> sp.Expr | None:
    """The closed-form equilibrium speed ``v_e(s; params)`` [m/s], or ``None``.

    Parameters
    ----------
    model : CarFollowingModel
        The car-following law whose equilibrium condition ``f(s, 0, v) = 0`` is solved for ``v``.

    Returns
    -------
    sympy.Expr or None
    """
    return _closed_speed(model).expr


def _speed_bound_default(model: CarFollowingModel) -> float:
    if model.max_speed_param is None:
        return np.inf
    return float(model.param(model.max_speed_param).default)


def _speed_bound(model: CarFollowingModel, values: Mapping) -> np.ndarray | float:
    if model.max_speed_param is None:
        return np.inf
    return np.asarray(values[model.max_speed_param], dtype=float)


def equilibrium_gap(model: CarFollowingModel, speed, params: Mapping | None = None, *, strict: bool = True):
    """Equilibrium gap ``s_e(v)`` [m] at speed ``speed`` [m/s], i.e. the root of ``f(s, 0, v) = 0``.

    Parameters
    ----------
    model : CarFollowingModel
        The car-following law.
    speed : float or array_like
        Equilibrium speed [m/s].
    params : mapping, optional
        Parameter values (scalars or arrays broadcasting with ``speed``).
    strict : bool, default True
        Raise :class:`EquilibriumError` where no equilibrium exists; otherwise return NaN there.

    Returns
    -------
    float or ndarray
        Gap [m].

    Raises
    ------
    EquilibriumError
        If ``strict`` and no gap solves ``f(s, 0, v) = 0``.

    Examples
    --------
    >>> from stabtools import equilibrium_gap, ovrv
    >>> round(float(equilibrium_gap(ovrv(), 15.0)), 2)     # eta + tau v
    59.01
    """
    values = model.resolve(params)
    args = tuple(values[n] for n in model.param_names)
    v = np.asarray(speed, dtype=float)
    vmax = _speed_bound(model, values)
    bad_speed = ~np.isfinite(v) | (v < 0) | (v >= vmax)
    cf = _closed_gap(model)
    with np.errstate(all="ignore"):
        if cf.func is not None:
            s = np.asarray(cf.func(v, *args), dtype=complex if np.iscomplexobj(v) else float) * np.ones(
                np.broadcast(v, *args).shape)
            s = np.where(np.isfinite(s) & (s > 0), s, np.nan)
        else:
            s = numeric_gap(model.compiled.f0, v, args)
    s = np.where(bad_speed, np.nan, s)
    if strict and np.any(np.isnan(s)):
        bad = np.asarray(v * np.ones_like(s))[np.isnan(s)].flat[0]
        bound = " (speeds must be >= 0)" if bad < 0 else ""
        if model.max_speed_param is not None:
            vm = np.asarray(vmax * np.ones_like(s))[np.isnan(s)].flat[0]
            bound = f" (speeds must be >= 0 and below {model.max_speed_param} = {vm:g} m/s)"
        if not bound and cf.func is None:  # the numeric root finder: name the bracket it searched
            bound = f" (f(s, 0, v) has no sign change for gaps in the bracket [{1e-9:g}, {MAX_GAP:g}] m)"
        raise EquilibriumError(f"no equilibrium gap for model {model.name} at speed {bad:g} m/s{bound}")
    return s.item() if s.ndim == 0 else s


def numeric_gap(f0: Callable, speed, args: tuple) -> np.ndarray:
    """The root in ``s`` of ``f0(s, speed, *args) = 0`` by bisection on ``[1e-9, MAX_GAP]`` m (NaN where the
    bracket holds no sign change): the numeric branch of :func:`equilibrium_gap`.

    Parameters
    ----------
    f0 : callable
        ``f(s, 0, v; params)`` [m/s²] (e.g. :attr:`CompiledModel.f0`), broadcasting.
    speed : ndarray
        Speeds ``v`` [m/s].
    args : tuple
        Parameter values in model order (scalars or arrays broadcasting with ``speed``).

    Returns
    -------
    ndarray
        Gaps [m], shape ``broadcast(speed, *args)``.
    """
    shape = np.broadcast(speed, *[np.asarray(a) for a in args]).shape
    return bisect(lambda x: f0(x, speed, *args), np.full(shape, 1e-9), np.full(shape, MAX_GAP),
                  steps=_BISECTION_STEPS)


def equilibrium_speed(model: CarFollowingModel, gap, params: Mapping | None = None, *, strict: bool = True):
    """Equilibrium speed ``v_e(s)`` [m/s] for a gap ``gap`` [m], the root of ``f(s, 0, v) = 0`` in ``v >= 0``.

    Raises
    ------
    EquilibriumError
        If the gap is shorter than the model's jam gap (no ``v >= 0`` solves it) or no root exists.

    Parameters
    ----------
    model : CarFollowingModel
        The car-following law.
    gap : float or array_like
        Equilibrium gap [m].
    params : mapping, optional
        Parameter values (scalars or arrays broadcasting with ``gap``).
    strict : bool, default True
        Raise where no equilibrium exists; otherwise return NaN there.

    Returns
    -------
    float or ndarray
        Speed [m/s].

    Examples
    --------
    >>> from stabtools import equilibrium_speed, ovrv
    >>> round(float(equilibrium_speed(ovrv(), 59.01)), 6)
    15.0
    """
    values = model.resolve(params)
    args = tuple(values[n] for n in model.param_names)
    s = np.asarray(gap, dtype=float)
    vmax = _speed_bound(model, values)
    cf = _closed_speed(model)
    with np.errstate(all="ignore"):
        if cf.func is not None:
            v = np.asarray(cf.func(s, *args), dtype=float) * np.ones(np.broadcast(s, *args).shape)
            v = np.where(np.isfinite(v) & (v >= 0) & (v < vmax), v, np.nan)
        else:
            hi = np.where(np.isfinite(vmax), vmax, MAX_SPEED)

            f0 = model.compiled.f0

            def residual(x):
                return f0(s, x, *args)

            shape = np.broadcast(s, hi, *[np.asarray(a) for a in args]).shape
            v = bisect(residual, np.zeros(shape), np.broadcast_to(hi, shape).astype(float), increasing=False,
                       steps=_BISECTION_STEPS)
    v = np.where(~np.isfinite(s) | (s <= 0), np.nan, v)
    if strict and np.any(np.isnan(v)):
        bad = np.asarray(s * np.ones_like(v))[np.isnan(v)].flat[0]
        why = "gaps must be > 0" if not bad > 0 else \
            "the gap is shorter than the model's jam gap, or f(s, 0, v) has no root in v >= 0"
        if bad > 0 and cf.func is None:  # the numeric root finder: name the bracket it searched
            top = float(np.max(np.where(np.isfinite(vmax), vmax, MAX_SPEED)))
            why += f"; no sign change for speeds in the bracket [0, {top:g}] m/s"
        raise EquilibriumError(f"no equilibrium speed for model {model.name} at gap {bad:g} m ({why})")
    return v.item() if v.ndim == 0 else v
