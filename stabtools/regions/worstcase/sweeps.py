"""Sweeps of warm-started worst-case problems: level curves of ``λ̂2`` and the minimal attack budget per speed.

Owns: :func:`trace_boundary` (``λ̂2 = 0`` or ``λ̂2 = λ2`` of a Type II attack in the ``(δ1, δ2)`` plane) and
:func:`minimal_budget` (smallest bound admitting ``λ2 ≥ 0``, per speed).  Each solve of a sweep is warm-started
(primal and dual) from the previous one.
May import: ``core``, ``models``, ``linear`` and :mod:`stabtools.regions.worstcase.problems`,
:mod:`~stabtools.regions.worstcase.results`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence

import numpy as np

from stabtools.core.deprecation import renamed_keywords
from stabtools.core.errors import EquilibriumError, ParameterError
from stabtools.linear.criteria import rdc_mask
from stabtools.models.laws import CarFollowingModel
from stabtools.regions.worstcase import problems as pb
from stabtools.regions.worstcase.results import UNVERIFIED, BoundaryTrace, BudgetCurve

__all__ = ["trace_boundary", "minimal_budget"]


@renamed_keywords(n_points="n_grid")
def trace_boundary(
    model: CarFollowingModel,
    attack: str = "type2",
    speed: float = 15.0,
    bounds: Mapping[str, Sequence[float]] | None = None,
    *,
    level: str = "lambda2",
    n_grid: int = 200,
    rdc_margin: float = 1e-6,
    params: Mapping[str, float] | None = None,
) -> BoundaryTrace:
    """Trace ``λ̂2 = 0`` (``level="lambda2"``) or ``λ̂2 = λ2`` (``"degrading"``) of a Type II attack.

    ``δ1`` is swept over its bounds as a casadi parameter; at each ``δ1`` a small NLP finds the point of the
    level set closest to the previous one: minimise ``(δ2 − δ2_prev)²`` over ``(δ2, s)`` subject to
    ``β1(β3²/2 − β2β3 − β1) − c β3³ = 0`` (``λ2 = c``), ``f_att(s, 0, v) = 0`` and the RDC, warm-started
    from the previous solution.  For every model a Type II level set is a graph over ``δ1``: the
    equilibrium gap depends on ``δ1`` only and ``β̂2 = (1 + δ2) ∂f/∂Δv`` enters ``λ2`` affinely with slope
    ``−β1/β3² ≠ 0``, so this parametrisation never folds.  ``δ2`` is not bounded in the NLP; a solution
    outside ``[lo2, hi2]`` marks the curve leaving the box (status ``"outside"``, ``delta2`` NaN), and a
    point where the RDC with margin fail (e.g. ``1 + δ2 ≤ 0``) is ``"inadmissible"``; the RDC are checked
    on each traced point rather than imposed, so the root-finding NLP is always feasible and the sweep
    passes through inadmissible stretches without losing its warm start.

    For OVRV the curves are ``k1(1+δ1) = (τk1)²/2 + τk1k2(1+δ2)`` (eq. 4.5) and ``θ(δ1, δ2) = 0`` (eq. 4.16;
    ``θ = 2τ³k1 (λ̂2 − λ2)`` exactly).

    Parameters
    ----------
    bounds : mapping
        ``{"delta1": (lo, hi), "delta2": (lo, hi)}``; default ``(-0.5, 0.5)`` each.
    level : {"lambda2", "degrading"}
    n_grid : int
        Number of ``δ1`` values (≥ 2) of the sweep grid (``n_points=`` before 0.2, deprecated).
    model, attack, speed, rdc_margin, params
        As for :func:`~stabtools.regions.worstcase.worst_attack` (``attack`` must be ``"type2"``).

    Returns
    -------
    BoundaryTrace
        The traced points, per-point status and the polylines inside the box (``segments``).
    """
    if attack != "type2":
        raise ParameterError(f"trace_boundary needs a two-gain attack (type2). Got '{attack}' instead.")
    if level not in ("lambda2", "degrading"):
        raise ParameterError(f"unknown level '{level}'; choose from lambda2, degrading")
    n = int(n_grid)
    if n < 2:
        raise ParameterError(f"The 'n_grid' parameter must be >= 2. Got {n_grid!r} instead.")
    bounds = bounds if bounds is not None else {"delta1": (-0.5, 0.5), "delta2": (-0.5, 0.5)}
    su = pb._setup(model, attack, speed, bounds, rdc_margin, params)
    v, lo, hi, q = su.speed, su.lo, su.hi, su.q
    t0 = time.perf_counter()
    base = su.baseline()
    c = 0.0 if level == "lambda2" else base
    if not math.isfinite(c):
        raise EquilibriumError(f"no unattacked equilibrium of {su.attacked.name} at speed {v:g} m/s")
    problem = pb._problem(su.attacked, "level")
    d1s = np.linspace(lo[0], hi[0], n)
    d2s = np.full(n, np.nan)
    status = []
    # δ2 is free and the RDC are not constraints of the root-finding NLP (the level set always exists);
    # each traced point is checked afterwards (status "inadmissible" where the RDC fail there).
    lbx, ubx = [-np.inf, pb._GAP_MIN], [np.inf, np.inf]
    lbg = [0.0, -np.inf, -np.inf, -np.inf, 0.0]
    ubg = [0.0, np.inf, np.inf, np.inf, 0.0]
    prev = None
    d2_guess = 0.5 * (lo[1] + hi[1])
    for i, d1 in enumerate(d1s):
        if prev is None:
            x0 = [d2_guess, su.start_gap([d1, d2_guess])]
            sol, stats = pb._solve(problem, x0, [v, *q, d1, d2_guess, c], lbx, ubx, lbg, ubg)
        else:
            xs, lam_x, lam_g = prev
            sol, stats = pb._solve(problem, xs, [v, *q, d1, float(xs[0]), c], lbx, ubx, lbg, ubg, lam_x, lam_g)
        st = stats["return_status"]
        if st not in pb._OK:
            prev = None
            status.append("failed")
            continue
        xs = np.asarray(sol["x"]).ravel()
        prev = (xs, sol["lam_x"], sol["lam_g"])
        if not lo[1] <= xs[0] <= hi[1]:
            status.append("outside")
        elif not su.verify([d1, xs[0]])[0]:
            status.append("inadmissible")
        else:
            d2s[i] = xs[0]
            status.append("ok")
    elapsed = time.perf_counter() - t0
    inside = np.isfinite(d2s)
    if "failed" in status:
        pb._warn("trace_boundary", f"{status.count('failed')} of {n} points did not converge ({UNVERIFIED})")
    return BoundaryTrace(su.name, attack, v, level, float(c), d1s, d2s, inside, tuple(status),
                         {"delta1": (float(lo[0]), float(hi[0])), "delta2": (float(lo[1]), float(hi[1]))},
                         elapsed)


def minimal_budget(
    model: CarFollowingModel,
    attack: str,
    speeds,
    *,
    max_budget: float = 1.0,
    rdc_margin: float = 1e-6,
    params: Mapping[str, float] | None = None,
) -> BudgetCurve:
    """Smallest bound ``r`` (Type I, ``|δ| ≤ r``) or ``z`` (Type II, ``|δ_j| ≤ z``) admitting ``λ2 ≥ 0``.

    minimise ``r`` over ``(δ, s, r)`` subject to ``−r ≤ δ_j ≤ r``, ``0 ≤ r ≤ max_budget``, ``K ≥ 0``
    (``⇔ λ2 ≥ 0`` under the RDC), the RDC with margin ε and ``f_att(s, 0, v) = 0``.  One problem; the speed
    is a parameter and each solve is warm-started from the previous speed's answer.  Where the unattacked
    vehicle already has ``λ2 > 0`` the budget is 0 (status ``"unstable"``).  The budget is the infimum of
    the destabilising budgets: at ``r`` itself the attack reaches ``λ2 = 0`` exactly.

    For OVRV Type I the answer is speed-independent: ``r = δ* = τk1 + k2 − √(k2² + 2k1)`` (eq. 3.8) when
    ``0 < δ* < τk1``.  Type II gains have ``δ_j > −1`` (eq. 4.4), so ``max_budget`` must be < 1 for them
    to stay admissible — the RDC ``β1, β2 ≥ ε`` enforce it anyway.

    Parameters
    ----------
    speeds : array_like
        Equilibrium speeds [m/s].
    max_budget : float
        Largest budget searched [1/s or -].
    model, attack, rdc_margin, params
        As for :func:`~stabtools.regions.worstcase.worst_attack`.

    Returns
    -------
    BudgetCurve
        Budget, attaining gains and status per speed.
    """
    attacked = pb._attacked(model, attack)
    resolved = pb._check_params(attacked, params)
    margin = pb._check_margin(rdc_margin)
    vs = np.atleast_1d(np.asarray(speeds, dtype=float))
    for sp_ in vs:
        pb._check_speed(attacked, sp_, resolved)
    rmax = float(max_budget)
    if not (math.isfinite(rmax) and rmax > 0):
        raise ParameterError(f"The 'max_budget' parameter must be > 0. Got {max_budget!r} instead.")
    gains = pb.ATTACK_GAINS[attack]
    nd = len(gains)
    lo_g = np.array([-rmax if pb._GAIN_PARAMS[g].lower is None else max(-rmax, -1 + 1e-9) for g in gains])
    t0 = time.perf_counter()
    q = pb._other_values(attacked, resolved)
    problem = pb._problem(attacked, "budget")
    lbx, ubx = [*lo_g, pb._GAP_MIN, 0.0], [*([rmax] * nd), np.inf, rmax]
    lbg, ubg = pb._rdc_bounds(margin)
    lbg = [*lbg, 0.0, *([-np.inf] * nd), *([0.0] * nd)]
    ubg = [*ubg, np.inf, *([0.0] * nd), *([np.inf] * nd)]
    budget = np.full(vs.size, np.nan)
    delta = np.full((vs.size, nd), np.nan)
    status = []
    prev = None
    grid = pb._grid(lo_g, np.full(nd, rmax), 21 if nd == 1 else pb._GRID)
    for i, v in enumerate(vs):
        base_gap, base_b, base_lam = pb._evaluate(attacked, v, resolved, np.zeros((1, nd)))
        if np.isfinite(base_lam[0]) and base_lam[0] > 0 and rdc_mask(*base_b[0], margin)[()]:
            budget[i] = 0.0
            delta[i] = 0.0
            status.append("unstable")
            continue
        gaps, b, lam = pb._evaluate(attacked, v, resolved, grid)
        ok = np.isfinite(gaps) & rdc_mask(b[:, 0], b[:, 1], b[:, 2], margin) & (lam >= 0)
        starts = []
        if prev is not None:
            starts.append(prev)
        if np.any(ok):
            cost = np.where(ok, np.max(np.abs(grid), axis=1), np.inf)
            d0 = grid[int(np.argmin(cost))]
            x0 = np.array([*d0, pb._start_gap(attacked, v, resolved, d0), np.max(np.abs(d0))])
            starts.append((x0, None, None))
        elif prev is None:
            d0 = np.zeros(nd)
            starts.append((np.array([*d0, pb._start_gap(attacked, v, resolved, d0), rmax]), None, None))

        def verify(d, v=v):
            return pb._verify(attacked, v, resolved, d, margin)

        def value(status, sol, xs, lam2):
            return xs[-1] if lam2 >= -1e-7 else None

        best, _, _ = pb._best_start(problem, starts, [v, *q], lbx, ubx, lbg, ubg, verify=verify, score=value,
                                 sense=-1.0)
        if best is None:
            prev = None
            if not np.any(ok):
                status.append("infeasible")
            else:
                status.append("failed")
                pb._warn(f"minimal_budget at speed {v:g} m/s", f"no start converged ({UNVERIFIED})")
            continue
        prev = (best.x, best.sol["lam_x"], best.sol["lam_g"])
        budget[i] = best.x[-1]
        delta[i] = best.x[:nd]
        status.append("optimal")
    elapsed = time.perf_counter() - t0
    msg = "ok" if "infeasible" not in status else (
        f"{pb.NO_ATTACK_MESSAGE} at {status.count('infeasible')} speed(s) (budget <= {rmax:g})")
    per_gain = {g: delta[:, j] for j, g in enumerate(gains)}
    return BudgetCurve(pb._base_name(attacked), attack, vs, budget, per_gain, tuple(status), msg, elapsed)
