"""The worst shared attack on a mixed ring's attacked ACCs (casadi ring surrogate, polished to an eigenvalue).

Owns: :func:`worst_ring_attack`.  The casadi problem itself is built by
:func:`stabtools.regions.worstcase.problems._ring_problem`; the answer is checked against the ring's true
eigenvalues (:func:`~stabtools.linear.ring.analyze_ring`).
May import: ``core``, ``models``, ``linear`` and :mod:`stabtools.regions.worstcase.problems`,
:mod:`~stabtools.regions.worstcase.results`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from itertools import product

import numpy as np

from stabtools.core.errors import EquilibriumError, ParameterError
from stabtools.linear.ring import Ring, analyze_ring
from stabtools.regions.worstcase import problems as pb
from stabtools.regions.worstcase.results import UNVERIFIED, RingAttackSolution

__all__ = ["worst_ring_attack"]


def _wave_start(analysis, m: int):
    """(σ, ω) of the rightmost eigenvalue with Im > 0 (a wave mode with phase lag ≥ 2π)."""
    ev = analysis.eigenvalues
    waves = ev[ev.imag > 1e-9]
    if waves.size == 0:
        return -0.01, 2 * np.pi / m
    lam = waves[np.argmax(waves.real)]
    return float(lam.real), float(lam.imag)


def worst_ring_attack(
    ring: Ring,
    bounds: Mapping[str, Sequence[float]],
    *,
    rdc_margin: float = 1e-6,
    frequency_max: float = 10.0,
) -> RingAttackSolution:
    r"""The shared attack on a ring's attacked ACCs that maximises the ring's least stable mode.

    Every vehicle labelled ``"attacked ACC"`` (its model attacked by one attack class) gets the same gains
    ``δ`` (decision variables).  The common ring speed ``v`` and one equilibrium gap ``s_c`` per vehicle
    class are decision variables with ``f_c(s_c, 0, v) = 0`` and the ring constraint
    ``Σ_c n_c s_c = L − Σ l_i`` (vehicles grouped by class, ``n_c`` vehicles each).  The RDC with margin ε
    hold for the attacked class.

    Surrogate objective (smooth, documented).  The ring's non-neutral eigenvalues are the roots of
    ``∏_i G_i(λ) = 1`` (independent of the vehicle order), i.e. with ``λ = σ + iω``

    .. math:: \sum_c n_c \ln|G_c(σ+iω)|^2 = 0, \qquad -\sum_c n_c \arg G_c(σ+iω) = 2πk,\ k ∈ \mathbb{Z}.

    Relaxing the wave number ``k`` to a continuous ``k ≥ 1`` (at least one wave on the ring: phase lag
    ``≥ 2π``) gives a smooth problem: maximise ``σ`` over ``(δ, v, s, σ, ω)`` subject to the modulus
    equation and the phase inequality.  Its value is an upper envelope of the wave eigenvalues' real parts,
    exact at integer ``k`` and within the spacing of adjacent wave numbers otherwise (for ``m = 40`` the
    difference is small).  The phases use ``atan2`` with ``Im`` parts kept positive (``ω ≥ 0`` and
    ``2σ + β2,c − β3,c ≥ 0``) so they are continuous.  The start is the true rightmost wave eigenvalue of
    the ring at each start ``δ`` (the box centre and its corners).  The relaxed optimum sits at a
    non-integer ``k``; it is then polished by two more solves with the phase lag fixed to ``2πk`` for the
    neighbouring integers (an equality, so ``σ + iω`` is an exact eigenvalue) and the better is kept.  The
    answer is a local optimum: each integer mode's ``σ_k(δ)`` is maximised from the relaxed optimum.

    The answer is cross-checked by rebuilding the ring with the optimal ``δ`` and computing the true
    :func:`~stabtools.linear.ring.analyze_ring` ``max_real_eig``.

    Parameters
    ----------
    ring : Ring
    bounds : mapping
        Bound box of the shared gains (:func:`parse_bounds`).
    rdc_margin : float
        ε of the RDC of the attacked class [1/s², 1/s].
    frequency_max : float
        Upper bound of ``ω`` [rad/s].

    Returns
    -------
    RingAttackSolution
        The shared gains, the polished growth rate and the true ``max_real_eig`` of the rebuilt ring.
    """
    classes, kind = pb._ring_classes(ring)
    margin = pb._check_margin(rdc_margin)
    lo, hi = pb.parse_bounds(kind, bounds)
    gains = pb.ATTACK_GAINS[kind]
    nd = len(gains)
    t0 = time.perf_counter()
    structure = tuple((c.model.expr, c.model.symbols, c.model.compiled.beta_exprs, c.attacked)
                      for c in classes)
    problem = pb._ring_problem(structure, gains)
    counts = [len(c.indices) for c in classes]
    qvals = []
    for c in classes:
        names = [n for n in c.model.param_names if not (c.attacked and n in gains)]
        resolved = c.model.resolve({k: v for k, v in c.params.items() if not (c.attacked and k in gains)})
        qvals += [float(resolved[n]) for n in names]
    p = [ring.free_length, *counts, *qvals]
    ceil = min([1e3] + [float(c.params[c.model.max_speed_param]) for c in classes if c.model.max_speed_param])
    lbx = [*lo, 0.0, *([pb._GAP_MIN] * len(classes)), -np.inf, 1e-6]
    ubx = [*hi, ceil, *([np.inf] * len(classes)), np.inf, float(frequency_max)]
    n_att = sum(3 for c in classes if c.attacked)
    att_lb = [margin, margin, -np.inf] * (n_att // 3)
    att_ub = [np.inf, np.inf, -margin] * (n_att // 3)
    lbg = [*([0.0] * len(classes)), 0.0, *att_lb, *([1e-9] * len(classes)), 0.0, 2 * np.pi]
    ubg = [*([0.0] * len(classes)), 0.0, *att_ub, *([np.inf] * len(classes)), 0.0, np.inf]
    m = ring.size
    centre = 0.5 * (lo + hi)
    starts = np.unique(np.array([centre, *product(*zip(lo, hi, strict=True))]), axis=0)

    def start(d0):
        try:
            an = analyze_ring(pb._with_delta(ring, dict(zip(gains, map(float, d0), strict=True))))
        except (EquilibriumError, ParameterError):
            return None
        sig0, om0 = _wave_start(an, m)
        gaps0 = [an.gaps[c.indices[0]] for c in classes]
        return [*d0, an.speed, *gaps0, sig0, min(om0, float(frequency_max))], None, None

    best, statuses, iters = pb._best_start(problem, filter(None, map(start, starts)), p, lbx, ubx, lbg, ubg,
                                        verify=None, score=lambda status, sol, xs, lam2: xs[-2])
    if best is not None:
        best = (best.x, best.status, best.iterations, float(np.asarray(best.sol["g"]).ravel()[-1]))
    relaxed = best[0][-2] if best is not None else math.nan
    wave = 0
    if best is not None:
        # polish: the neighbouring integer wave numbers k (phase lag exactly 2πk makes σ + iω a true
        # eigenvalue, ∏ G_i = 1); keep the better one
        xs_r, _, _, lag = best
        polished = None
        for k in sorted({max(1, math.floor(lag / (2 * np.pi))), max(1, math.ceil(lag / (2 * np.pi)))}):
            lbk, ubk = list(lbg), list(ubg)
            lbk[-1] = ubk[-1] = 2 * np.pi * k
            sol, stats = pb._solve(problem, xs_r, p, lbx, ubx, lbk, ubk)
            iters += int(stats["iter_count"])
            if stats["return_status"] in pb._OK:
                xs = np.asarray(sol["x"]).ravel()
                if polished is None or xs[-2] > polished[0][-2]:
                    polished = (xs, stats["return_status"], int(stats["iter_count"]), k)
        if polished is not None:
            best = polished[:3] + (None,)
            wave = polished[3]
    elapsed = time.perf_counter() - t0
    base = analyze_ring(pb._with_delta(ring, dict.fromkeys(gains, 0.0))).max_real_eig
    if best is None:
        last = statuses[-1] if statuses else "no start had a ring equilibrium"
        infeasible = bool(statuses) and all(s in pb._INFEASIBLE for s in statuses)
        if not infeasible:
            pb._warn("worst_ring_attack", last)
        msg = (pb.NO_ATTACK_MESSAGE + " (no admissible shared attack)") if infeasible else \
            f"{UNVERIFIED}: solver failed ({last})"
        return RingAttackSolution(kind, {}, math.nan, {}, math.nan, math.nan, math.nan, float(base),
                                  "infeasible" if infeasible else "failed", infeasible, msg, iters, elapsed,
                                  last)
    xs, st, it, _ = best
    delta = dict(zip(gains, map(float, xs[:nd]), strict=True))
    true = analyze_ring(pb._with_delta(ring, delta))
    gaps = {f"{ring.vehicles[c.indices[0]].label} #{c.indices[0]}": float(xs[nd + 1 + j])
            for j, c in enumerate(classes)}
    value = float(xs[-2])
    msg = (f"worst shared attack: ring growth rate {true.max_real_eig:.6g} 1/s (surrogate {value:.6g})"
           if true.max_real_eig > 0 else pb.NO_ATTACK_MESSAGE)
    return RingAttackSolution(kind, delta, float(xs[nd]), gaps, value, float(xs[-1]),
                              float(true.max_real_eig), float(base), "optimal", True, msg, it, elapsed, st,
                              float(relaxed), int(wave))
