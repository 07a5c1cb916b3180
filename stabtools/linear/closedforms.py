"""The paper's closed-form attack conditions for the OVRV ACC law (§3–§4), printed and derived.

Two sets of sympy expressions in the symbols ``k1``, ``k2``, ``tau`` (positive), ``delta``, ``delta1``,
``delta2`` (real) and the Type I bound ``r`` (non-negative):

* :func:`printed` — the formulas **as printed** in the paper, transcribed by hand (eq. 3.3–3.20 and
  4.1–4.17);
* :func:`derived` — the same quantities **derived by the toolbox**: ``attacks.type1(ovrv())`` /
  ``attacks.type2(ovrv())`` → ``model.compiled.beta_exprs`` → :func:`~stabtools.linear.criteria.lambda2_expr`, then
  ``solve`` / ``factor`` / ``diff``.

This module owns the numeric evaluations; the symbols, the result records, :func:`printed`,
:func:`derived` and :func:`split_positive_factor` live in :mod:`stabtools.linear.closedforms_sym` and are
re-exported here, so every name is imported from ``stabtools.linear.closedforms``.  May import:
``stabtools.core``, ``stabtools.models`` and ``stabtools.linear.closedforms_sym``.

``tests/test_paper.py`` proves, symbolically, where the two agree and where the paper's text is wrong (see
``reports/paper-errata.md``).  The numeric helpers below (:func:`delta_star`, :func:`omega_interval`,
:func:`p_poly`, :func:`theta`, ...) are lambdified once from the *derived* forms and implement the
**correct** statements where the paper's differ (:func:`omega_interval` versus :func:`omega_interval_paper`).

Conventions: Type I ``F1 = f + δ v`` (eq. 2.16), ``δ ∈ Λ = [−r, r]`` (eq. 2.7); Type II
``F2 = f(s(1+δ1), Δv(1+δ2), v)`` (eq. 2.17).  For OVRV, ``β`` does not depend on the equilibrium, so none
of these depends on the speed.  Units: ``k1`` [1/s²], ``k2`` [1/s], ``τ`` [s], ``δ`` [1/s], ``δ1, δ2`` [-].

References
----------
S. Wang et al., "Cyberattacks on Adaptive Cruise Control Vehicles: An Analytical Characterization" (seed
paper).  R. E. Wilson, J. A. Ward, Transportation Planning and Technology 34(1), 3–18 (2011),
doi:10.1080/03081060.2011.530826 (eq. 3.2).
"""

from __future__ import annotations

from functools import cache

import numpy as np
import sympy as sp

from stabtools.core.errors import ParameterError
from stabtools.linear import closedforms_sym
from stabtools.linear.closedforms_sym import (
    _MODEL,
    theta_factor_expr,
)
from stabtools.linear.closedforms_sym import DELTA as DELTA
from stabtools.linear.closedforms_sym import DELTA1 as DELTA1
from stabtools.linear.closedforms_sym import DELTA2 as DELTA2
from stabtools.linear.closedforms_sym import K1 as K1
from stabtools.linear.closedforms_sym import K2 as K2
from stabtools.linear.closedforms_sym import TABLE1 as TABLE1
from stabtools.linear.closedforms_sym import TAU as TAU
from stabtools.linear.closedforms_sym import OVRVForms as OVRVForms
from stabtools.linear.closedforms_sym import R as R
from stabtools.linear.closedforms_sym import TypeIForms as TypeIForms
from stabtools.linear.closedforms_sym import TypeIIForms as TypeIIForms
from stabtools.linear.closedforms_sym import derived as derived
from stabtools.linear.closedforms_sym import printed as printed
from stabtools.linear.closedforms_sym import split_positive_factor as split_positive_factor

__all__ = [
    *closedforms_sym.__all__, "delta_star", "r1", "rdc_bound", "parameter_condition", "lambda2_type1",
    "lambda2_unattacked", "p_poly", "omega_interval", "omega_interval_paper", "omega_r_interval_paper",
    "degrading_intervals", "lambda2_type2", "theta", "theta_factor", "theta_zero_delta2",
    "lambda2_type2_zero_delta1",
]


# -- numeric helpers (lambdified once from the derived forms) --------------------------------------


@cache
def _fn(name: str):
    f = derived()
    exprs = {
        "delta_star": (f.type1.delta_star, ()),
        "rdc_bound": (f.type1.rdc_bound, ()),
        "parameter_condition": (f.type1.parameter_condition, ()),
        "lambda2_type1": (f.type1.lambda2, (DELTA,)),
        "lambda2_unattacked": (f.type1.lambda2_unattacked, ()),
        "p": (f.type1.p, (DELTA,)),
        "lambda2_type2": (f.type2.lambda2, (DELTA1, DELTA2)),
        "theta": (f.type2.theta, (DELTA1, DELTA2)),
        "theta_factor": (theta_factor_expr(), ()),
    }
    expr, args = exprs[name]
    return sp.lambdify((*args, K1, K2, TAU), expr, modules=np)  # module, not "numpy": no `from numpy import *`


def _gains(k1, k2, tau):
    return tuple(_MODEL.param(n).check(x, "ovrv") for n, x in (("k1", k1), ("k2", k2), ("tau", tau)))


_DEF = (0.05, 0.10, 2.5)  # Table 1


def _out(x):
    x = np.asarray(x, dtype=float)
    return x.item() if x.ndim == 0 else x


def delta_star(k1=_DEF[0], k2=_DEF[1], tau=_DEF[2]):
    """``δ* = τk1 + k2 − √(k2² + 2k1)`` [1/s]: the zero of λ̃2 on the RDC side (eq. 3.8; Table 1: −0.1067).

    Parameters
    ----------
    k1 : float or sympy.Expr, default 0.05
        OVRV gap gain [1/s²] (Table 1).
    k2 : float or sympy.Expr, default 0.1
        OVRV relative-speed gain [1/s].
    tau : float or sympy.Expr, default 2.5
        OVRV time headway [s].

    Returns
    -------
    float or sympy.Expr
        δ* [1/s].

    Examples
    --------
    >>> from stabtools.linear.closedforms import delta_star
    >>> round(float(delta_star()), 4)
    -0.1067
    """
    return _out(_fn("delta_star")(*_gains(k1, k2, tau)))


def r1(k1=_DEF[0], k2=_DEF[1], tau=_DEF[2]):
    """``r1`` of eq. 3.10b (equal to ``δ*``) [1/s].

    Parameters
    ----------
    k1 : float or sympy.Expr, default 0.05
        OVRV gap gain [1/s²] (Table 1).
    k2 : float or sympy.Expr, default 0.1
        OVRV relative-speed gain [1/s].
    tau : float or sympy.Expr, default 2.5
        OVRV time headway [s].

    Returns
    -------
    float or sympy.Expr
    """
    return delta_star(k1, k2, tau)


def rdc_bound(k1=_DEF[0], k2=_DEF[1], tau=_DEF[2]):
    """``τ k1`` [1/s]: ``β̃3 < 0`` iff ``δ < τk1`` (eq. 3.5–3.6; Table 1: 0.125).

    Parameters
    ----------
    k1 : float or sympy.Expr, default 0.05
        OVRV gap gain [1/s²] (Table 1).
    k2 : float or sympy.Expr, default 0.1
        OVRV relative-speed gain [1/s].
    tau : float or sympy.Expr, default 2.5
        OVRV time headway [s].

    Returns
    -------
    float or sympy.Expr
    """
    return _out(_fn("rdc_bound")(*_gains(k1, k2, tau)))


def parameter_condition(k1=_DEF[0], k2=_DEF[1], tau=_DEF[2]):
    """``2τ²k1 + 2τk2 − 1`` (eq. 3.12 / 3.14; Table 1: 0.125).

    Parameters
    ----------
    k1 : float or sympy.Expr, default 0.05
        OVRV gap gain [1/s²] (Table 1).
    k2 : float or sympy.Expr, default 0.1
        OVRV relative-speed gain [1/s].
    tau : float or sympy.Expr, default 2.5
        OVRV time headway [s].

    Returns
    -------
    float or sympy.Expr
    """
    return _out(_fn("parameter_condition")(*_gains(k1, k2, tau)))


def lambda2_type1(delta, k1=_DEF[0], k2=_DEF[1], tau=_DEF[2]):
    """``λ̃2(δ)`` of the Type I attacked OVRV (eq. 3.7); broadcasts over ``delta`` [1/s].

    Parameters
    ----------
    delta : float or array_like
        Type I gain δ [1/s] (eq. 2.8).
    k1 : float or sympy.Expr, default 0.05
        OVRV gap gain [1/s²] (Table 1).
    k2 : float or sympy.Expr, default 0.1
        OVRV relative-speed gain [1/s].
    tau : float or sympy.Expr, default 2.5
        OVRV time headway [s].

    Returns
    -------
    float or ndarray or sympy.Expr

    Examples
    --------
    >>> from stabtools.linear.closedforms import lambda2_type1
    >>> round(float(lambda2_type1(0.0)), 4)
    0.76
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        return _out(_fn("lambda2_type1")(np.asarray(delta, dtype=float), *_gains(k1, k2, tau)))


def lambda2_unattacked(k1=_DEF[0], k2=_DEF[1], tau=_DEF[2]):
    """``λ2`` of the unattacked OVRV (eq. 3.17; Table 1: 19/25 = 0.76).

    Parameters
    ----------
    k1 : float or sympy.Expr, default 0.05
        OVRV gap gain [1/s²] (Table 1).
    k2 : float or sympy.Expr, default 0.1
        OVRV relative-speed gain [1/s].
    tau : float or sympy.Expr, default 2.5
        OVRV time headway [s].

    Returns
    -------
    float or sympy.Expr
    """
    return _out(_fn("lambda2_unattacked")(*_gains(k1, k2, tau)))


def p_poly(delta, k1=_DEF[0], k2=_DEF[1], tau=_DEF[2]):
    """``p(δ)`` of eq. 3.20; on the RDC domain ``δ < τk1``, ``p(δ) < 0`` iff ``λ̃2 > λ2``.

    Exactly ``λ̃2 − λ2 = p(δ) / (2 k1 τ³ (δ − τk1)³)``; the factor is negative for ``δ < τk1``.

    Parameters
    ----------
    delta : float or array_like
        Type I gain δ [1/s] (eq. 2.8).
    k1 : float or sympy.Expr, default 0.05
        OVRV gap gain [1/s²] (Table 1).
    k2 : float or sympy.Expr, default 0.1
        OVRV relative-speed gain [1/s].
    tau : float or sympy.Expr, default 2.5
        OVRV time headway [s].

    Returns
    -------
    float or ndarray or sympy.Expr
    """
    return _out(_fn("p")(np.asarray(delta, dtype=float), *_gains(k1, k2, tau)))


def _bound(r) -> float:
    r = float(r)
    if not (np.isfinite(r) and r >= 0):
        raise ParameterError(f"The 'r' parameter (Type I bound) must be >= 0. Got {r!r} instead.")
    return r


def omega_interval(k1=_DEF[0], k2=_DEF[1], tau=_DEF[2], r=0.12):
    """The **correct** destabilising Type I set within ``Λ = [−r, r]`` and the RDC (cf. eq. 3.16).

    ``{δ : |δ| <= r, δ < τk1, λ̃2(δ) >= 0} = [max(δ*, −r), min(r, τk1))`` — non-empty iff ``r >= δ*``.
    Unlike the paper's (3.16) it needs neither ``r >= −r1`` (eq. 3.10a) nor ``2τ²k1 + 2τk2 − 1 > 0``
    (eq. 3.14): those only place the zero ``δ*`` inside ``Λ``.  When ``δ* < −r`` every admissible δ
    destabilises (the unattacked ACC is then already unstable).  The upper end is excluded when it is
    ``τk1`` (the RDC boundary); ``δ*`` itself is marginal (``λ̃2 = 0``).

    Parameters
    ----------
    k1 : float or sympy.Expr, default 0.05
        OVRV gap gain [1/s²] (Table 1).
    k2 : float or sympy.Expr, default 0.1
        OVRV relative-speed gain [1/s].
    tau : float or sympy.Expr, default 2.5
        OVRV time headway [s].
    r : float, default 0.12
        Attack bound ``|δ| <= r`` [1/s] (eq. 2.7).

    Returns
    -------
    tuple (lo, hi) of float [1/s], or None if empty
    """
    r = _bound(r)
    ds, b = delta_star(k1, k2, tau), rdc_bound(k1, k2, tau)
    lo, hi = max(ds, -r), min(r, b)
    return (lo, hi) if lo <= hi and lo < b else None


def omega_r_interval_paper(k1=_DEF[0], k2=_DEF[1], tau=_DEF[2]):
    """The admissible bounds ``r`` of the paper's Ω: ``[max{−r1, r1, 0}, τk1)`` if eq. 3.14 holds, else None.

    Table 1: ``[0.10666, 0.125)``.

    Parameters
    ----------
    k1 : float or sympy.Expr, default 0.05
        OVRV gap gain [1/s²] (Table 1).
    k2 : float or sympy.Expr, default 0.1
        OVRV relative-speed gain [1/s].
    tau : float or sympy.Expr, default 2.5
        OVRV time headway [s].

    Returns
    -------
    tuple (lo, hi) of float [1/s], or None
    """
    if parameter_condition(k1, k2, tau) <= 0:
        return None
    ds = delta_star(k1, k2, tau)
    return (max(-ds, ds, 0.0), rdc_bound(k1, k2, tau))


def omega_interval_paper(k1=_DEF[0], k2=_DEF[1], tau=_DEF[2], r=0.12):
    """Ω **as printed** (eq. 3.16): ``[δ*, r]`` if ``τk1 > r >= max{−r1, r1, 0}`` and eq. 3.14 hold.

    Returns None otherwise.

    Parameters
    ----------
    k1 : float or sympy.Expr, default 0.05
        OVRV gap gain [1/s²] (Table 1).
    k2 : float or sympy.Expr, default 0.1
        OVRV relative-speed gain [1/s].
    tau : float or sympy.Expr, default 2.5
        OVRV time headway [s].
    r : float, default 0.12
        Attack bound ``|δ| <= r`` [1/s] (eq. 2.7).

    Returns
    -------
    tuple (lo, hi) of float [1/s], or None
    """
    r = _bound(r)
    rr = omega_r_interval_paper(k1, k2, tau)
    if rr is None or not (rr[0] <= r < rr[1]):
        return None
    return (delta_star(k1, k2, tau), r)


def degrading_intervals(k1=_DEF[0], k2=_DEF[1], tau=_DEF[2], r=0.12):
    """The degrading Type I set ``{δ : |δ| <= r, δ < τk1, λ̃2 > λ2}`` as sorted intervals (eq. 3.21–3.23).

    Computed from the real roots of the cubic ``p`` (eq. 3.20), with the RDC end ``τk1`` (excluded).
    Table 1: ``(0, r]`` — the degrading attacks are exactly the positive δ.

    Parameters
    ----------
    k1 : float or sympy.Expr, default 0.05
        OVRV gap gain [1/s²] (Table 1).
    k2 : float or sympy.Expr, default 0.1
        OVRV relative-speed gain [1/s].
    tau : float or sympy.Expr, default 2.5
        OVRV time headway [s].
    r : float, default 0.12
        Attack bound ``|δ| <= r`` [1/s] (eq. 2.7).

    Returns
    -------
    tuple of (lo, hi) tuples [1/s]
    """
    r = _bound(r)
    g = _gains(k1, k2, tau)
    b = rdc_bound(*g)
    lo, hi = -r, min(r, b)
    if lo >= hi:
        return ()
    poly = sp.Poly(derived().type1.p.subs(dict(zip((K1, K2, TAU), g, strict=True))), DELTA)
    roots = np.roots([float(c) for c in poly.all_coeffs()])
    cuts = sorted({float(z.real) for z in roots if abs(z.imag) < 1e-12 and lo < z.real < hi})
    edges = [lo, *cuts, hi]
    out: list[tuple[float, float]] = []
    for a, c in zip(edges[:-1], edges[1:], strict=True):
        if p_poly(0.5 * (a + c), *g) < 0:  # adjacent members meet only at a double (touching) root of p
            out.append((a, c))
    return tuple(out)


def lambda2_type2(delta1, delta2, k1=_DEF[0], k2=_DEF[1], tau=_DEF[2]):
    """``λ̂2(δ1, δ2)`` of the Type II attacked OVRV (eq. 4.5); broadcasts.

    Parameters
    ----------
    delta1 : float or array_like
        Type II gap gain δ1 [-] (eq. 2.11).
    delta2 : float or array_like
        Type II relative-speed gain δ2 [-].
    k1 : float or sympy.Expr, default 0.05
        OVRV gap gain [1/s²] (Table 1).
    k2 : float or sympy.Expr, default 0.1
        OVRV relative-speed gain [1/s].
    tau : float or sympy.Expr, default 2.5
        OVRV time headway [s].

    Returns
    -------
    float or ndarray or sympy.Expr
    """
    d1, d2 = np.asarray(delta1, dtype=float), np.asarray(delta2, dtype=float)
    return _out(_fn("lambda2_type2")(d1, d2, *_gains(k1, k2, tau)) * np.ones(np.broadcast(d1, d2).shape))


def theta(delta1, delta2, k1=_DEF[0], k2=_DEF[1], tau=_DEF[2]):
    """``θ(δ1, δ2)`` (eq. 4.16): ``λ̂2 − λ2 = θ / (2τ³k1)``, so ``θ > 0`` iff ``λ̂2 > λ2``; broadcasts.

    Parameters
    ----------
    delta1 : float or array_like
        Type II gap gain δ1 [-] (eq. 2.11).
    delta2 : float or array_like
        Type II relative-speed gain δ2 [-].
    k1 : float or sympy.Expr, default 0.05
        OVRV gap gain [1/s²] (Table 1).
    k2 : float or sympy.Expr, default 0.1
        OVRV relative-speed gain [1/s].
    tau : float or sympy.Expr, default 2.5
        OVRV time headway [s].

    Returns
    -------
    float or ndarray or sympy.Expr
    """
    d1, d2 = np.asarray(delta1, dtype=float), np.asarray(delta2, dtype=float)
    return _out(_fn("theta")(d1, d2, *_gains(k1, k2, tau)) * np.ones(np.broadcast(d1, d2).shape))


def theta_factor(k1=_DEF[0], k2=_DEF[1], tau=_DEF[2]):
    """``1 / (2 τ³ k1)`` [s⁻¹·…]: the positive constant with ``λ̂2 − λ2 = theta_factor · θ``.

    Parameters
    ----------
    k1 : float or sympy.Expr, default 0.05
        OVRV gap gain [1/s²] (Table 1).
    k2 : float or sympy.Expr, default 0.1
        OVRV relative-speed gain [1/s].
    tau : float or sympy.Expr, default 2.5
        OVRV time headway [s].

    Returns
    -------
    float or sympy.Expr
    """
    return _out(_fn("theta_factor")(*_gains(k1, k2, tau)))


def lambda2_type2_zero_delta1(delta2, k1=_DEF[0], k2=_DEF[1], tau=_DEF[2]):
    """The boundary of Θ (eq. 4.14): ``λ̂2 = 0`` on ``1 + δ1 > 0`` is the line
    ``δ1 = τ²k1/2 + τk2 (1 + δ2) − 1``; returns that δ1 for each ``delta2``.

    Parameters
    ----------
    delta2 : float or array_like
        Type II relative-speed gain δ2 [-].
    k1 : float or sympy.Expr, default 0.05
        OVRV gap gain [1/s²] (Table 1).
    k2 : float or sympy.Expr, default 0.1
        OVRV relative-speed gain [1/s].
    tau : float or sympy.Expr, default 2.5
        OVRV time headway [s].

    Returns
    -------
    float or ndarray
        δ1 [-] on the boundary.
    """
    k1, k2, tau = _gains(k1, k2, tau)
    return _out(tau**2 * k1 / 2 + tau * k2 * (1 + np.asarray(delta2, dtype=float)) - 1)


def theta_zero_delta2(delta1, k1=_DEF[0], k2=_DEF[1], tau=_DEF[2]):
    """The curve ``θ = 0`` (eq. 4.16), solved for δ2: ``δ2 = δ1 (2δ1 − B) / (2τk2 (1 + δ1))``,
    ``B = τ²k1 + 2τk2 − 4``; returns that δ2 for each ``delta1 > −1``.

    Parameters
    ----------
    delta1 : float or array_like
        Type II gap gain δ1 [-], ``> -1``.
    k1 : float or sympy.Expr, default 0.05
        OVRV gap gain [1/s²] (Table 1).
    k2 : float or sympy.Expr, default 0.1
        OVRV relative-speed gain [1/s].
    tau : float or sympy.Expr, default 2.5
        OVRV time headway [s].

    Returns
    -------
    float or ndarray
        δ2 [-] on the curve.
    """
    k1, k2, tau = _gains(k1, k2, tau)
    d1 = np.asarray(delta1, dtype=float)
    bb = tau**2 * k1 + 2 * tau * k2 - 4
    return _out(d1 * (2 * d1 - bb) / (2 * tau * k2 * (1 + d1)))
