"""The shared plumbing of the worst-case problems: validation, casadi problems, IPOPT solves, numpy checks.

Every casadi problem is built here once per (model law, attack kind, objective) — :func:`_single_problem` for one
attacked vehicle, :func:`_ring_problem` for a mixed ring — with the speed and the model parameters as casadi
parameters (bounds enter as ``lbx/ubx/lbg/ubg``), cached with :func:`functools.lru_cache`, and re-solved by
:func:`_solve`.  :func:`_best_start` runs the solves from a list of starts and keeps the best answer that passes
the independent numpy check (:func:`_verify`: the attacked equilibrium exists and the RDC hold with margin).
The ``λ2`` maximisation has two equivalent forms: ``"lambda2"`` as written (eq. 3.2 under eq. 3.1) and
``"lambda2_log"``, conditioned for the RDC edge where ``λ2`` grows like ``ε⁻³`` (see :func:`_single_problem`).

Owns: the constants (:data:`NO_ATTACK_MESSAGE`, :data:`ATTACK_GAINS`, IPOPT options and statuses),
:func:`parse_bounds` and the argument checks, the casadi law translation, problem construction, the solve and
the numpy evaluation / verification / start points, and the ring rebuilt with shared gains (:func:`_with_delta`).
May import: ``core``, ``models``, ``linear``, casadi, :mod:`stabtools.regions.tocasadi` and
:mod:`stabtools.regions.lambda2grid` (the cached attack transform).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from itertools import product
from typing import NamedTuple

import casadi as ca
import numpy as np
import sympy as sp

from stabtools.core.errors import ConvergenceWarning, EquilibriumError, ParameterError
from stabtools.linear.criteria import lambda2 as lambda2_np
from stabtools.linear.criteria import rdc_mask
from stabtools.linear.equilibrium import equilibrium_gap
from stabtools.linear.linearization import betas
from stabtools.linear.ring import ATTACKED, Ring, Vehicle
from stabtools.models.attacks import ATTACKS, DELTA, DELTA1, DELTA2
from stabtools.models.laws import DV, CarFollowingModel, S, V
from stabtools.regions.lambda2grid import _attacked  # the attack transform, cached per (model, attack)
from stabtools.regions.tocasadi import to_casadi

__all__ = ["NO_ATTACK_MESSAGE", "ATTACK_GAINS", "parse_bounds"]

#: The message of a problem with no admissible destabilising attack.
NO_ATTACK_MESSAGE = "no admissible attack destabilises this model within these bounds"
#: The attack gains (decision variables) of each attack class, in model order.
ATTACK_GAINS = {"type1": ("delta",), "type2": ("delta1", "delta2"), "combined": ("delta", "delta1", "delta2")}
_GAIN_PARAMS = {"delta": DELTA, "delta1": DELTA1, "delta2": DELTA2}

_OK = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}
_INFEASIBLE = {"Infeasible_Problem_Detected"}
#: IPOPT endings where the iterate may still be the optimum: λ2 ∝ 1/β3³ is so steep at the RDC edge that the
#: search direction underflows there (the plain ``"lambda2"`` form; the ``"lambda2_log"`` form is built not to).
#: Accepted only after the numpy check and when no worse than the grid.
_STALLED = {"Search_Direction_Becomes_Too_Small", "Error_In_Step_Computation"}
#: Default IPOPT options (silent; tight tolerances so the closed-form cross-checks hold to 1e-8).
_IPOPT = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.tol": 1e-12,
    "ipopt.acceptable_tol": 1e-9,
    "ipopt.constr_viol_tol": 1e-12,
    "ipopt.max_iter": 500,
    "ipopt.honor_original_bounds": "yes",
}
_GAP_MIN = 1e-6  # lower bound of the gap variable [m] (s > 0)
_FEAS_TOL = 1e-7  # feasibility tolerance of the numpy verification of a solver answer
_GRID = 11  # coarse start grid per attack gain

# -- validation -------------------------------------------------------------------------------------


def _base_name(model: CarFollowingModel) -> str:
    return model.name.split("+")[0] if model.attack else model.name


def parse_bounds(attack: str, bounds: Mapping[str, Sequence[float]]) -> tuple[np.ndarray, np.ndarray]:
    """Validated ``(lo, hi)`` arrays of the attack gains, in the order of :data:`ATTACK_GAINS`.

    Parameters
    ----------
    attack : str
    bounds : mapping
        ``{"delta": (lo, hi)}`` (Type I), ``{"delta1": (lo, hi), "delta2": (lo, hi)}`` (Type II), all three
        for ``combined``.

    Returns
    -------
    lo, hi : ndarray
        Lower and upper bounds per gain.

    Raises
    ------
    ParameterError
        Missing or unknown gain, non-finite value, ``lo > hi``, or a Type II bound ``≤ −1`` (eq. 4.4).
    """
    if attack not in ATTACK_GAINS:
        raise ParameterError(f"unknown attack '{attack}'; choose from {', '.join(ATTACKS)}")
    names = ATTACK_GAINS[attack]
    if not isinstance(bounds, Mapping):
        raise ParameterError(f"bounds must be a mapping like {{'{names[0]}': (lo, hi)}}")
    unknown = sorted(set(bounds) - set(names))
    if unknown:
        raise ParameterError(
            f"unknown bound '{unknown[0]}' for a {attack} attack; choose from {', '.join(names)}")
    missing = [n for n in names if n not in bounds]
    if missing:
        raise ParameterError(
            f"bounds for a {attack} attack must give {', '.join(names)}; missing {missing[0]}")
    lo, hi = np.empty(len(names)), np.empty(len(names))
    for j, n in enumerate(names):
        pair = bounds[n]
        try:
            a, b = (float(x) for x in pair)
        except (TypeError, ValueError):
            raise ParameterError(f"The '{n}' bound must be a pair (lo, hi). Got {pair!r} instead.") from None
        if not (math.isfinite(a) and math.isfinite(b)):
            raise ParameterError(f"The '{n}' bound must be finite. Got ({a!r}, {b!r}) instead.")
        if a > b:
            raise ParameterError(f"The '{n}' bound must have lo <= hi. Got ({a!r}, {b!r}) instead.")
        p = _GAIN_PARAMS[n]
        if p.lower is not None and a <= p.lower:
            raise ParameterError(
                f"The '{n}' bound of a {attack} attack must be > {p.lower:g}. Got {a!r} instead.")
        lo[j], hi[j] = a, b
    return lo, hi


def _check_params(attacked: CarFollowingModel, params: Mapping | None) -> dict:
    gains = set(ATTACK_GAINS[attacked.attack])
    given = set(params or {}) & gains
    if given:
        g = sorted(given)[0]
        raise ParameterError(
            f"'{g}' is a decision variable of the worst-case problem; give its range in bounds")
    resolved = attacked.resolve(params)
    return {k: float(v) for k, v in resolved.items()}


def _check_speed(model: CarFollowingModel, speed, params: Mapping) -> float:
    try:
        v = float(speed)
    except (TypeError, ValueError):
        raise ParameterError(f"The 'speed' parameter must be a number. Got {speed!r} instead.") from None
    if not (math.isfinite(v) and v >= 0):
        raise ParameterError(f"The 'speed' parameter must be >= 0. Got {speed!r} instead.")
    if model.max_speed_param is not None and v >= params[model.max_speed_param]:
        raise ParameterError(
            f"The 'speed' parameter must be < {model.max_speed_param} = "
            f"{params[model.max_speed_param]:g} m/s "
            f"for model {model.name}. Got {v:g} instead.")
    return v


def _check_margin(margin) -> float:
    m = float(margin)
    if not (math.isfinite(m) and m >= 0):
        raise ParameterError(f"The 'rdc_margin' parameter must be >= 0. Got {margin!r} instead.")
    return m


# -- casadi building blocks ------------------------------------------------------------------------


@dataclass(frozen=True)
class _Law:
    """Casadi expressions of one attacked law in the symbols (s, v, gains d, other params q)."""

    s: ca.SX
    v: ca.SX
    d: ca.SX
    q: ca.SX
    f0: ca.SX
    beta: tuple


@lru_cache(maxsize=64)
def _law_cached(expr: sp.Expr, symbols: tuple, gains: tuple, beta_exprs: tuple) -> _Law:
    names = [str(x) for x in symbols]
    gain_syms = [symbols[names.index(g)] for g in gains]
    other_syms = [x for x in symbols if str(x) not in gains]
    s, v = ca.SX.sym("s"), ca.SX.sym("v")
    d = ca.SX.sym("d", len(gains))
    q = ca.SX.sym("q", len(other_syms))
    mapping = {S: s, V: v, **{g: d[j] for j, g in enumerate(gain_syms)},
               **{x: q[j] for j, x in enumerate(other_syms)}}
    f0 = to_casadi(expr.subs(DV, 0), mapping)
    beta = tuple(to_casadi(b, mapping) for b in beta_exprs)
    return _Law(s, v, d, q, f0, beta)


def _other_values(attacked: CarFollowingModel, resolved: Mapping) -> np.ndarray:
    gains = ATTACK_GAINS[attacked.attack]
    return np.array([resolved[n] for n in attacked.param_names if n not in gains], dtype=float)


def _lam2(b1, b2, b3):
    return b1 / b3**3 * (b3**2 / 2 - b2 * b3 - b1)


def _lam2_of_w(b1, b2, w):
    """Eq. 3.2 at ``β3 = −1/w`` (``w > 0``): ``λ2 = −β1 (w/2 + β2 w² − β1 w³)``, a polynomial in ``w``."""
    return -b1 * (w / 2 + b2 * w**2 - b1 * w**3)


def _level(b1, b2, b3, c):
    """``β3³ (λ2 − c)``: zero on the level set ``λ2 = c``; ``≤ 0`` ⇔ ``λ2 ≥ c`` when ``β3 < 0``."""
    return b1 * (b3**2 / 2 - b2 * b3 - b1) - c * b3**3


@dataclass(frozen=True)
class _Problem:
    solver: ca.Function
    nx: int
    ng: int
    nd: int


def _nlp(x, p, f, g) -> ca.Function:
    return ca.nlpsol("worstcase", "ipopt", {"x": x, "p": p, "f": f, "g": g}, dict(_IPOPT))


@lru_cache(maxsize=64)
def _single_problem(expr: sp.Expr, symbols: tuple, gains: tuple, beta_exprs: tuple,
                    objective: str) -> _Problem:
    """One NLP per (law, attack, objective).

    ``x = [d, s, (x_w | r | t | ·)]``; ``p = [v, q, ...]``; ``g = [f0, β1, β2, β3, ...]``.

    ``"lambda2_log"`` is the ``"lambda2"`` problem (maximise eq. 3.2 under the RDC with margin ε) in a form
    IPOPT solves in a few iterations even when the optimum is the RDC edge ``β3 = −ε``, where
    ``λ2 ≈ −β1²/β3³`` grows without bound (OVRV Type I: eq. 3.7 at ``δ → τk1``): the variable
    ``t = −ln(−β3)`` with the equality ``β3 + e^{−t} = 0`` replaces the constraint ``β3 ≤ −ε`` by the bound
    ``t ≤ −ln ε`` (:func:`_log_bounds`), ``λ2`` is the polynomial :func:`_lam2_of_w` in ``w = e^t = −1/β3``,
    and the objective is ``−asinh(λ2)``.  ``t ↦ −e^{−t}`` and ``asinh`` are strictly increasing, so the
    feasible set and the maximisers are those of ``"lambda2"``; ``asinh(λ2) ≈ ln(2 β1² w³)`` grows like
    ``3t`` near the edge instead of like ``ε⁻³``.  The optimum ``λ2`` is ``sinh(−f)``.
    """
    law = _law_cached(expr, symbols, gains, beta_exprs)
    b1, b2, b3 = law.beta
    nd = law.d.numel()
    base_g = [law.f0, b1, b2, b3]
    if objective == "lambda2":
        x = ca.vertcat(law.d, law.s)
        p = ca.vertcat(law.v, law.q)
        f = -_lam2(b1, b2, b3)
        g = base_g
    elif objective == "lambda2_log":
        t = ca.SX.sym("t")  # t = −ln(−β3)
        x = ca.vertcat(law.d, law.s, t)
        p = ca.vertcat(law.v, law.q)
        f = -ca.asinh(_lam2_of_w(b1, b2, ca.exp(t)))
        g = [law.f0, b1, b2, b3 + ca.exp(-t)]
    elif objective == "hinf":
        xw = ca.SX.sym("xw")  # x = ω² ≥ 0
        x = ca.vertcat(law.d, law.s, xw)
        p = ca.vertcat(law.v, law.q)
        gain2 = (b1**2 + b2**2 * xw) / ((b1 - xw) ** 2 + (b2 - b3) ** 2 * xw)
        f = -gain2
        g = base_g
    elif objective == "stealth":
        w = ca.SX.sym("w", nd)
        target = ca.SX.sym("target")
        x = ca.vertcat(law.d, law.s)
        p = ca.vertcat(law.v, law.q, w, target)
        f = ca.dot(w, law.d**2)
        g = [*base_g, _level(b1, b2, b3, target)]
    elif objective == "budget":
        r = ca.SX.sym("r")
        x = ca.vertcat(law.d, law.s, r)
        p = ca.vertcat(law.v, law.q)
        f = r
        k = 2 * b1 + 2 * b2 * b3 - b3**2
        g = [*base_g, k, law.d - r, law.d + r]
    elif objective == "level":
        # δ2 free, δ1 a parameter; closest point of the level set to the previous one
        d1, d2prev, c = ca.SX.sym("d1"), ca.SX.sym("d2prev"), ca.SX.sym("c")
        lev = _level(b1, b2, b3, c)
        fun = ca.Function("sub", [law.d, law.s, law.v, law.q, c], [law.f0, b1, b2, b3, lev])
        d2, s = ca.SX.sym("d2"), ca.SX.sym("s2")
        v, q, c2 = ca.SX.sym("v2"), ca.SX.sym("q2", law.q.numel()), ca.SX.sym("c2")
        outs = fun(ca.vertcat(d1, d2), s, v, q, c2)
        x = ca.vertcat(d2, s)
        p = ca.vertcat(v, q, d1, d2prev, c2)
        f = (d2 - d2prev) ** 2
        g = list(outs)
    else:  # pragma: no cover - internal
        raise ParameterError(f"unknown objective '{objective}'")
    return _Problem(_nlp(x, p, f, ca.vertcat(*g)), x.numel(), ca.vertcat(*g).numel(), nd)


def _problem(attacked: CarFollowingModel, objective: str) -> _Problem:
    return _single_problem(attacked.expr, attacked.symbols, ATTACK_GAINS[attacked.attack],
                           attacked.compiled.beta_exprs, objective)


def _rdc_bounds(margin: float) -> tuple[list, list]:
    """lbg/ubg of ``[f0, β1, β2, β3]``."""
    return [0.0, margin, margin, -np.inf], [0.0, np.inf, np.inf, -margin]


def _log_bounds(margin: float) -> tuple[list, list, float]:
    """lbg/ubg of ``[f0, β1, β2, β3 + e^{−t}]`` and the upper bound ``−ln ε`` of ``t`` (``"lambda2_log"``).

    ``β3 = −e^{−t} ≤ −ε`` ⇔ ``t ≤ −ln ε``; needs ``ε > 0`` (with ``ε = 0`` the supremum may be infinite).
    """
    return [0.0, margin, margin, 0.0], [0.0, np.inf, np.inf, 0.0], -math.log(margin)


def _log_start(b3: float, t_max: float) -> float:
    """Start of ``t = −ln(−β3)`` from ``β3`` at the start gains (at most ``t_max``; 0 where ``β3 ≥ 0`` or NaN)."""
    t = -math.log(-b3) if math.isfinite(b3) and b3 < 0 else 0.0
    return min(t, t_max)


def _solve(problem: _Problem, x0, p, lbx, ubx, lbg, ubg, lam_x0=None, lam_g0=None) -> tuple[dict, dict]:
    args = {"x0": x0, "p": p, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
    if lam_x0 is not None:
        args["lam_x0"] = lam_x0
        args["lam_g0"] = lam_g0
    sol = problem.solver(**args)
    stats = problem.solver.stats()
    return sol, stats


# -- numpy side: starts and verification -----------------------------------------------------------


def _gain_dict(attacked: CarFollowingModel, d) -> dict:
    return {n: float(x) for n, x in zip(ATTACK_GAINS[attacked.attack], np.atleast_1d(d), strict=True)}


def _gains_params(attacked, resolved, deltas: np.ndarray) -> dict:
    pr = dict(resolved)
    for j, n in enumerate(ATTACK_GAINS[attacked.attack]):
        pr[n] = deltas[:, j]
    return pr


def _gaps(attacked, speed, pr: dict, n: int) -> np.ndarray:
    """Attacked equilibrium gaps [m] of ``n`` attack points (NaN without equilibrium); warnings silenced."""
    gaps = np.full(n, np.nan)
    try:
        gaps = np.asarray(equilibrium_gap(attacked, speed, pr, strict=False), dtype=float)
        gaps = gaps * np.ones(n)
    except (EquilibriumError, ParameterError):
        pass
    return gaps


def _evaluate(attacked, speed, resolved, deltas: np.ndarray):
    """Vectorised over rows of ``deltas`` (shape (n, nd)): gaps, β (n, 3), λ2; NaN without equilibrium."""
    pr = _gains_params(attacked, resolved, deltas)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        gaps = _gaps(attacked, speed, pr, len(deltas))
        b = betas(attacked, np.where(np.isnan(gaps), 1.0, gaps), speed, pr)
    b = np.where(np.isnan(gaps)[:, None], np.nan, b)
    with np.errstate(all="ignore"):
        lam = lambda2_np(b[:, 0], b[:, 1], b[:, 2])
    return gaps, b, lam


def _grid(lo, hi, n=_GRID) -> np.ndarray:
    axes = [np.linspace(a, b, n if b > a else 1) for a, b in zip(lo, hi, strict=True)]
    return np.array(list(product(*axes)), dtype=float)


def _baseline_lambda2(attacked, speed, resolved) -> float:
    zero = np.zeros((1, len(ATTACK_GAINS[attacked.attack])))
    return float(_evaluate(attacked, speed, resolved, zero)[2][0])


def _verify(attacked, speed, resolved, d, margin):
    """Independent numpy check of a solver point: (ok, gap, β, λ2)."""
    gaps, b, lam = _evaluate(attacked, speed, resolved, np.atleast_2d(d))
    gap, beta, lam2 = float(gaps[0]), b[0], float(lam[0])
    ok = bool(np.isfinite(gap) and rdc_mask(*beta, margin - _FEAS_TOL)[()])
    return ok, gap, tuple(float(x) for x in beta), lam2


def _start_gap(attacked, speed, resolved, d) -> float:
    """Attacked equilibrium gap [m] at the gains ``d`` (else without attack, else 10 m): a start for ``s``."""
    for dd in (np.atleast_2d(d), np.zeros((1, len(np.atleast_1d(d))))):
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            gap = _gaps(attacked, speed, _gains_params(attacked, resolved, dd), 1)[0]
        if np.isfinite(gap):
            return float(gap)
    return 10.0


def _warn(what: str, status: str) -> None:
    warnings.warn(f"{what}: IPOPT ended with '{status}'", ConvergenceWarning, stacklevel=3)



# -- one validated single-vehicle problem, and the multi-start solve -------------------------------------


@dataclass(frozen=True)
class _Setup:
    """Validated inputs of a single-vehicle problem at one speed (what every public call checks first)."""

    attacked: CarFollowingModel
    resolved: dict
    speed: float
    margin: float
    lo: np.ndarray
    hi: np.ndarray
    q: np.ndarray

    @property
    def name(self) -> str:
        return _base_name(self.attacked)

    def evaluate(self, deltas):
        """Gaps [m], β and λ2 at rows of attack gains (see :func:`_evaluate`)."""
        return _evaluate(self.attacked, self.speed, self.resolved, np.atleast_2d(deltas))

    def verify(self, d):
        """``(ok, gap, β, λ2)`` of the gains ``d`` (see :func:`_verify`)."""
        return _verify(self.attacked, self.speed, self.resolved, d, self.margin)

    def start_gap(self, d) -> float:
        return _start_gap(self.attacked, self.speed, self.resolved, d)

    def baseline(self) -> float:
        return _baseline_lambda2(self.attacked, self.speed, self.resolved)


def _setup(model: CarFollowingModel, attack: str, speed, bounds, rdc_margin, params) -> _Setup:
    """Check the arguments of a single-vehicle problem in the documented order (model, params, speed, margin,
    bounds) and collect them."""
    attacked = _attacked(model, attack)
    resolved = _check_params(attacked, params)
    v = _check_speed(attacked, speed, resolved)
    margin = _check_margin(rdc_margin)
    lo, hi = parse_bounds(attack, bounds)
    return _Setup(attacked, resolved, v, margin, lo, hi, _other_values(attacked, resolved))


class _Best(NamedTuple):
    """The best verified answer of :func:`_best_start`."""

    value: float
    x: np.ndarray
    gap: float
    beta: tuple
    lambda2: float
    status: str
    iterations: int
    sol: dict


def _best_start(problem: _Problem, starts: Iterable, p, lbx, ubx, lbg, ubg, *,
                verify: Callable | None, score: Callable, sense: float = 1.0,
                accepted: frozenset | set = _OK) -> tuple[_Best | None, list[str], int]:
    """Solve ``problem`` from each start and keep the best answer that passes the numpy check.

    Parameters
    ----------
    problem : _Problem
    starts : iterable of (x0, lam_x0, lam_g0)
        Primal start and optional dual warm start (``None``: cold).
    p, lbx, ubx, lbg, ubg
        Parameters and bounds of every solve.
    verify : callable or None
        ``verify(gains) -> (ok, gap, β, λ2)`` (:meth:`_Setup.verify`); ``None``: no check (gap, β, λ2 NaN).
    score : callable
        ``score(status, sol, x, λ2) -> float or None``; ``None`` rejects the answer.
    sense : float
        ``+1`` keeps the largest score, ``−1`` the smallest (ties keep the earlier start).
    accepted : set of str
        IPOPT statuses whose answers are considered.

    Returns
    -------
    best : _Best or None
    statuses : list of str
        IPOPT's ``return_status`` per start.
    iterations : int
        IPOPT iterations of all starts.
    """
    best, statuses, iters = None, [], 0
    nan3 = (math.nan, math.nan, math.nan)
    for x0, lam_x0, lam_g0 in starts:
        sol, stats = _solve(problem, x0, p, lbx, ubx, lbg, ubg, lam_x0, lam_g0)
        status = stats["return_status"]
        statuses.append(status)
        iters += int(stats["iter_count"])
        if status not in accepted:
            continue
        xs = np.asarray(sol["x"]).ravel()
        ok, gap, beta, lam2 = verify(xs[: problem.nd]) if verify is not None else (True, math.nan, nan3, math.nan)
        if not ok:
            continue
        val = score(status, sol, xs, lam2)
        if val is None:
            continue
        if best is None or sense * val > sense * best.value:
            best = _Best(val, xs, gap, beta, lam2, status, int(stats["iter_count"]), sol)
    return best, statuses, iters


# -- the ring problem --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _RingClass:
    model: CarFollowingModel
    params: dict
    indices: tuple
    attacked: bool


def _ring_classes(ring: Ring) -> tuple[list[_RingClass], str]:
    classes: dict[tuple, list[int]] = {}
    kinds = set()
    for i, veh in enumerate(ring.vehicles):
        att = veh.label == ATTACKED
        if att:
            if veh.model.attack is None:
                raise ParameterError(f"vehicle {i} is labelled '{ATTACKED}' but its model {veh.model.name} "
                                     "carries no attack")
            kinds.add(veh.model.attack)
            gains = ATTACK_GAINS[veh.model.attack]
            key_params = tuple(sorted((k, v) for k, v in veh.params.items() if k not in gains))
        else:
            key_params = tuple(sorted(veh.params.items()))
        classes.setdefault((veh.model, key_params, att), []).append(i)
    if not kinds:
        raise ParameterError(f"the ring has no vehicle labelled '{ATTACKED}'")
    if len(kinds) > 1:
        raise ParameterError(
            f"the attacked vehicles of the ring mix attack classes: {', '.join(sorted(kinds))}")
    out = [_RingClass(m, dict(p), tuple(idx), att) for (m, p, att), idx in classes.items()]
    return out, kinds.pop()


def _with_delta(ring: Ring, delta: Mapping[str, float]) -> Ring:
    vehicles = []
    for veh in ring.vehicles:
        if veh.label == ATTACKED:
            vehicles.append(Vehicle(veh.model, {**veh.params, **delta}, veh.label))
        else:
            vehicles.append(veh)
    return Ring(tuple(vehicles), ring.length)


@lru_cache(maxsize=32)
def _ring_problem(structure: tuple, gains: tuple) -> _Problem:
    """``x = [d, v, s_c, σ, ω]``, ``p = [free, n_c, q_c...]``."""
    nd = len(gains)
    nc = len(structure)
    d = ca.SX.sym("d", nd)
    v = ca.SX.sym("v")
    s = ca.SX.sym("s", nc)
    sigma, omega = ca.SX.sym("sigma"), ca.SX.sym("omega")
    free = ca.SX.sym("free")
    counts = ca.SX.sym("n", nc)
    qs, g_eq, g_rdc, g_branch = [], [], [], []
    logsum, phase = 0, 0
    for c, (expr, symbols, beta_exprs, att) in enumerate(structure):
        if att:
            law = _law_cached(expr, symbols, gains, beta_exprs)
            fun = ca.Function("c", [law.s, law.v, law.d, law.q], [law.f0, *law.beta])
            qc = ca.SX.sym(f"q{c}", law.q.numel())
            f0, b1, b2, b3 = fun(s[c], v, d, qc)
            g_rdc += [b1, b2, b3]
        else:
            law = _law_cached(expr, symbols, (), beta_exprs)
            fun = ca.Function("c", [law.s, law.v, law.d, law.q], [law.f0, *law.beta])
            qc = ca.SX.sym(f"q{c}", law.q.numel())
            f0, b1, b2, b3 = fun(s[c], v, ca.SX(0, 1), qc)
        qs.append(qc)
        g_eq.append(f0)
        g_branch.append(2 * sigma + b2 - b3)
        nr, ni = b1 + b2 * sigma, b2 * omega
        dr, di = sigma**2 - omega**2 + (b2 - b3) * sigma + b1, omega * (2 * sigma + b2 - b3)
        logsum += counts[c] * (ca.log(nr**2 + ni**2) - ca.log(dr**2 + di**2))
        phase += counts[c] * (ca.atan2(di, dr) - ca.atan2(ni, nr))  # phase lag of the product
    g = ca.vertcat(*g_eq, ca.dot(counts, s) - free, *g_rdc, *g_branch, logsum, phase)
    x = ca.vertcat(d, v, s, sigma, omega)
    p = ca.vertcat(free, counts, *qs)
    return _Problem(_nlp(x, p, -sigma, g), x.numel(), g.numel(), nd)

