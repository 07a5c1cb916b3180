"""Worst and stealthiest attacks on one attacked vehicle at an equilibrium speed (casadi / IPOPT).

Owns: :func:`worst_attack` (maximise ``λ2`` or ``‖G‖∞``) and :func:`stealthiest_attack` (least weighted
``Σ w_j δ_j²`` with ``λ2 ≥ target``).  Public single-shot calls start from deterministic points (the best point
of a coarse numpy grid and the box centre), so a result never depends on an earlier call.
May import: ``core``, ``models``, ``linear`` and :mod:`stabtools.regions.worstcase.problems`,
:mod:`~stabtools.regions.worstcase.results`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence

import numpy as np

from stabtools.core.errors import ParameterError
from stabtools.linear.criteria import rdc_mask
from stabtools.linear.transfer import peak_gain
from stabtools.models.laws import CarFollowingModel
from stabtools.regions.worstcase import problems as pb
from stabtools.regions.worstcase.results import UNVERIFIED, AttackSolution

__all__ = ["worst_attack", "stealthiest_attack"]


def worst_attack(
    model: CarFollowingModel,
    attack: str,
    speed: float,
    bounds: Mapping[str, Sequence[float]],
    *,
    objective: str = "lambda2",
    rdc_margin: float = 1e-6,
    params: Mapping[str, float] | None = None,
    frequency_max: float = 10.0,
) -> AttackSolution:
    """The admissible attack that maximises ``λ2`` (eq. 3.2) or the peak string gain ``‖G‖∞``.

    maximise ``λ2(β(s, v, δ))`` over ``(δ, s)`` subject to ``f_att(s, 0, v) = 0``, ``s > 0``, the RDC with
    margin ε (``β1 ≥ ε, β2 ≥ ε, β3 ≤ −ε``, eq. 3.1) and the bound box on ``δ``.  When a point of the start
    grid is admissible and ``ε > 0`` IPOPT solves the equivalent form with ``t = −ln(−β3)`` and objective
    ``asinh λ2``, which reaches the RDC edge ``β3 = −ε`` (where ``λ2 ≈ −β1²/β3³``, e.g. eq. 3.7 at
    ``δ = τk1 − ε``) in a few iterations; otherwise the form as written, whose infeasibility detection
    the result relies on.

    With ``objective="hinf"`` the objective is ``|G(iω)|²`` with ``G = (β2 s + β1)/(s² + (β2 − β3)s + β1)``,
    maximised jointly over ``(δ, s, x)`` with ``x = ω² ∈ [0, frequency_max²]``.  The trivial stationary
    point ``ω = 0`` of ``|G(iω)|`` is avoided by the choice of variable: ``∂|G|²/∂x = K/β1²`` at ``x = 0``,
    which is positive whenever the attack makes ``K > 0``, so ``x = 0`` is then not a KKT point of the
    maximisation; when no admissible attack gives ``K > 0``, ``sup |G| = |G(0)| = 1`` is the true answer.
    The start is moreover the exact peak frequency (:func:`~stabtools.linear.transfer.peak_gain`) of the best
    point of a coarse δ grid.

    Parameters
    ----------
    model : CarFollowingModel
        Unattacked model (or one already attacked by ``attack``).
    attack : {"type1", "type2", "combined"}
    speed : float
        Equilibrium speed [m/s].
    bounds : mapping
        Bound box of the gains, see :func:`parse_bounds`.
    objective : {"lambda2", "hinf"}
    rdc_margin : float
        ε of the RDC [1/s², 1/s].
    params : mapping, optional
        Model parameter overrides (not the attack gains).
    frequency_max : float
        Upper bound of ``ω`` [rad/s] for ``"hinf"``.

    Returns
    -------
    AttackSolution
        ``value`` is ``λ2`` or ``‖G‖∞``; when even the worst admissible attack has ``λ2 ≤ 0`` (or no
        admissible attack exists) the message is :data:`NO_ATTACK_MESSAGE`.

    Examples
    --------
    >>> from stabtools import ovrv, worst_attack
    >>> sol = worst_attack(ovrv(), "type2", 15.0, {"delta1": (-0.3, 0.8), "delta2": (-0.7, 0.8)})
    >>> sol.status, sol.delta, round(sol.lambda2, 4)
    ('optimal', {'delta1': 0.8, 'delta2': -0.7}, 3.6144)
    """
    if objective not in ("lambda2", "hinf"):
        raise ParameterError(f"unknown objective '{objective}'; choose from lambda2, hinf")
    su = pb._setup(model, attack, speed, bounds, rdc_margin, params)
    v, margin, lo, hi = su.speed, su.margin, su.lo, su.hi
    fmax = float(frequency_max)
    if not (math.isfinite(fmax) and fmax > 0):
        raise ParameterError(f"The 'frequency_max' parameter must be > 0. Got {frequency_max!r} instead.")
    t0 = time.perf_counter()
    base = su.baseline()

    # starts: best admissible point of a coarse grid, and the box centre
    grid = pb._grid(lo, hi)
    gaps, b, lam = su.evaluate(grid)
    feasible = np.isfinite(gaps) & rdc_mask(b[:, 0], b[:, 1], b[:, 2], margin)
    if objective == "hinf":
        with np.errstate(all="ignore"):
            pk = peak_gain(b[:, 0], b[:, 1], b[:, 2])
        score = np.where(feasible, np.nan_to_num(pk.linf_norm, nan=-np.inf), -np.inf)
    else:
        score = np.where(feasible, np.nan_to_num(lam, nan=-np.inf), -np.inf)
    starts = [0.5 * (lo + hi)]
    if np.any(feasible):
        starts.insert(0, grid[int(np.argmax(score))])
    # λ2 in the form conditioned for the RDC edge (see problems._single_problem) when a start is admissible
    # (ε > 0 bounds it); without one the plain form, whose infeasibility detection the result relies on
    conditioned = objective == "lambda2" and margin > 0 and bool(np.any(feasible))
    problem = pb._problem(su.attacked, "lambda2_log" if conditioned else objective)
    lbx = [*lo, pb._GAP_MIN]
    ubx = [*hi, np.inf]
    if objective == "hinf":
        lbx, ubx = [*lbx, 0.0], [*ubx, fmax**2]
    if conditioned:
        lbg, ubg, t_max = pb._log_bounds(margin)
        lbx, ubx = [*lbx, -np.inf], [*ubx, t_max]
        start_gaps, start_b, _ = su.evaluate(np.array(starts))  # gaps [m] and β of the starts at once
    else:
        lbg, ubg = pb._rdc_bounds(margin)

    def x0(j):
        d0 = starts[j]
        if conditioned:
            gap = float(start_gaps[j]) if np.isfinite(start_gaps[j]) else su.start_gap(d0)
            return [*d0, gap, pb._log_start(float(start_b[j, 2]), t_max)], None, None
        x = [*d0, su.start_gap(d0)]
        if objective == "hinf":
            _, b0, _ = su.evaluate(d0)
            with np.errstate(all="ignore"):
                w0 = float(peak_gain(*b0[0]).frequency)
            x.append(min(w0**2, fmax**2) if np.isfinite(w0) and w0 > 0 else 0.05 * fmax**2)
        return x, None, None

    def value(status, sol, xs, lam2):
        val = math.sinh(-float(sol["f"])) if conditioned else -float(sol["f"])
        if status in pb._STALLED and not (np.any(feasible) and val >= np.max(score if objective != "hinf"
                                                                        else score**2) - 1e-12):
            return None  # a stalled solve counts only when verified and no worse than the best grid point
        return val

    best, statuses, iters = pb._best_start(problem, map(x0, range(len(starts))), [v, *su.q],
                                        lbx, ubx, lbg, ubg, verify=su.verify, score=value,
                                        accepted=pb._OK | pb._STALLED)
    elapsed = time.perf_counter() - t0
    if best is None:
        infeasible = not np.any(feasible) and any(s in pb._INFEASIBLE for s in statuses)
        if not infeasible:
            pb._warn("worst_attack", statuses[-1])
        msg = (f"{pb.NO_ATTACK_MESSAGE} (no attack in the box satisfies the RDC with margin {margin:g})"
               if infeasible else f"{UNVERIFIED}: solver failed ({statuses[-1]})")
        return AttackSolution(attack, su.name, v, {}, math.nan, math.nan, objective,
                              "infeasible" if infeasible else "failed", infeasible, msg, iters, elapsed,
                              statuses[-1], baseline_lambda2=base)
    val, xs, lam2 = best.value, best.x, best.lambda2
    freq = None
    if objective == "hinf":
        freq = float(math.sqrt(max(xs[-1], 0.0)))
        val = math.sqrt(max(val, 0.0))
    destab = bool(lam2 > 0)
    msg = (f"worst admissible attack: lambda2 = {lam2:.6g}" if destab else pb.NO_ATTACK_MESSAGE)
    return AttackSolution(attack, su.name, v, pb._gain_dict(su.attacked, xs[: problem.nd]), best.gap, float(val),
                          objective, "optimal" if best.status in pb._OK else "acceptable", True, msg,
                          best.iterations, elapsed, best.status, best.beta, lam2, base, freq, destab)


def stealthiest_attack(
    model: CarFollowingModel,
    attack: str,
    speed: float,
    bounds: Mapping[str, Sequence[float]],
    *,
    weights: Mapping[str, float] | Sequence[float] | None = None,
    target: float = 0.0,
    rdc_margin: float = 1e-6,
    params: Mapping[str, float] | None = None,
) -> AttackSolution:
    """The admissible attack of least weighted size ``Σ w_j δ_j²`` with ``λ2 ≥ target``.

    minimise ``Σ w_j δ_j²`` over ``(δ, s)`` subject to ``f_att(s, 0, v) = 0``, ``s > 0``, the RDC with
    margin ε, the bound box and ``β1(β3²/2 − β2β3 − β1) − target·β3³ ≤ 0`` (``⇔ λ2 ≥ target`` as
    ``β3 < 0``; for ``target = 0`` it is ``K ≥ 0``).

    If even the worst admissible attack (:func:`worst_attack`) has ``λ2 < target`` the problem is infeasible
    and the result says :data:`NO_ATTACK_MESSAGE`.  Otherwise the solve starts at the cheapest feasible
    point of a coarse grid (or at the worst attack, which is feasible).

    Parameters
    ----------
    weights : mapping or sequence, optional
        ``w_j > 0`` per gain (default 1).
    target : float
        Required ``λ2`` of the attacked vehicle (0: destabilising).
    model, attack, speed, bounds, rdc_margin, params
        As for :func:`worst_attack`.

    Returns
    -------
    AttackSolution
        ``value = Σ w_j δ_j²``.  For the paper's OVRV (``λ2 = 0.76`` unattacked) and ``target = 0`` the
        answer is ``δ = 0``.

    Examples
    --------
    >>> from stabtools import idm, stealthiest_attack
    >>> sol = stealthiest_attack(idm(), "type1", 15.0, {"delta": (-0.5, 0.5)})
    >>> sol.status, round(sol.delta["delta"], 4)
    ('optimal', 0.0074)
    """
    su = pb._setup(model, attack, speed, bounds, rdc_margin, params)
    v, margin, lo, hi = su.speed, su.margin, su.lo, su.hi
    gains = pb.ATTACK_GAINS[attack]
    w = _weights(gains, weights)
    tgt = float(target)
    if not math.isfinite(tgt):
        raise ParameterError(f"The 'target' parameter must be finite. Got {target!r} instead.")
    t0 = time.perf_counter()
    problem = pb._problem(su.attacked, "stealth")
    base = su.baseline()
    name = su.name

    grid = pb._grid(lo, hi)
    if np.all(lo <= 0) and np.all(hi >= 0):
        grid = np.vstack([grid, np.zeros(len(gains))])
    gaps, b, lam = su.evaluate(grid)
    ok = np.isfinite(gaps) & rdc_mask(b[:, 0], b[:, 1], b[:, 2], margin) & (lam >= tgt)
    starts = []
    if np.any(ok):
        cost = np.where(ok, grid**2 @ w, np.inf)
        starts.append(grid[int(np.argmin(cost))])
    else:
        worst = worst_attack(su.attacked, attack, v, bounds, rdc_margin=margin, params=params)
        if worst.status == "optimal" and worst.lambda2 < tgt - 1e-9 * max(1.0, abs(tgt)):
            return AttackSolution(
                attack, name, v, {}, math.nan, math.nan, "stealth", "infeasible", True,
                f"{pb.NO_ATTACK_MESSAGE} (the worst admissible attack reaches lambda2 = {worst.lambda2:.6g} "
                f"< target {tgt:g})", worst.iterations, time.perf_counter() - t0, worst.solver_status,
                worst.beta, worst.lambda2, base)
        if worst.status == "infeasible":
            return AttackSolution(attack, name, v, {}, math.nan, math.nan, "stealth", "infeasible", True,
                                  worst.message, worst.iterations, time.perf_counter() - t0,
                                  worst.solver_status, baseline_lambda2=base)
        if worst.status == "optimal":
            starts.append(np.array([worst.delta[g] for g in gains]))
    starts.append(np.clip(np.zeros(len(gains)), lo, hi))
    lbx, ubx = [*lo, pb._GAP_MIN], [*hi, np.inf]
    lbg, ubg = pb._rdc_bounds(margin)
    lbg, ubg = [*lbg, -np.inf], [*ubg, 0.0]

    def value(status, sol, xs, lam2):
        return None if lam2 < tgt - 1e-6 * max(1.0, abs(tgt)) else float(sol["f"])

    best, statuses, iters = pb._best_start(problem, (([*d0, su.start_gap(d0)], None, None) for d0 in starts),
                                        [v, *su.q, *w, tgt], lbx, ubx, lbg, ubg, verify=su.verify,
                                        score=value, sense=-1.0)
    elapsed = time.perf_counter() - t0
    if best is None:
        pb._warn("stealthiest_attack", statuses[-1])
        return AttackSolution(attack, name, v, {}, math.nan, math.nan, "stealth", "failed", False,
                              f"{UNVERIFIED}: solver failed ({statuses[-1]})", iters, elapsed, statuses[-1],
                              baseline_lambda2=base)
    d = pb._gain_dict(su.attacked, best.x[: problem.nd])
    msg = f"stealthiest attack with lambda2 >= {tgt:g}: weighted size {best.value:.6g}"
    return AttackSolution(attack, name, v, d, best.gap, best.value, "stealth", "optimal", True, msg,
                          best.iterations, elapsed, best.status, best.beta, best.lambda2, base, None,
                          bool(best.lambda2 > 0))


def _weights(gains, weights) -> np.ndarray:
    if weights is None:
        return np.ones(len(gains))
    if isinstance(weights, Mapping):
        unknown = sorted(set(weights) - set(gains))
        if unknown:
            raise ParameterError(f"unknown weight '{unknown[0]}'; choose from {', '.join(gains)}")
        w = np.array([float(weights.get(g, 1.0)) for g in gains])
    else:
        w = np.asarray(weights, dtype=float).ravel()
        if w.size != len(gains):
            raise ParameterError(f"The 'weights' parameter needs {len(gains)} values. Got {w.size} instead.")
    if not np.all(np.isfinite(w) & (w > 0)):
        raise ParameterError(f"The 'weights' parameter must be > 0. Got {w.tolist()} instead.")
    return w

