"""Worst-case attack problems solved with casadi/IPOPT, for any car-following model.

Four problems on one attacked vehicle at an equilibrium speed ``v`` [m/s] (issue 3, item 4):

* :func:`worst_attack` — the admissible attack that maximises ``λ2`` (eq. 3.2) or the peak string gain
  ``‖G‖∞``; :func:`worst_ring_attack` does the same for a mixed ring (largest eigenvalue real part);
* :func:`stealthiest_attack` — the smallest weighted ``Σ w_j δ_j²`` with ``λ2 ≥ target``;
* :func:`trace_boundary` — the curve ``λ̂2 = 0`` (or the degrading boundary ``λ̂2 = λ2``, the paper's
  ``θ = 0``, eq. 4.16) of a Type II attack in the ``(δ1, δ2)`` plane;
* :func:`minimal_budget` — the smallest bound ``r`` (Type I, ``|δ| ≤ r``) or ``z`` (Type II,
  ``|δ_j| ≤ z``) admitting a destabilising attack, as a function of the speed.

Modelling
---------
The attacked vehicle's equilibrium gap depends on the attack (Type I on OVRV: ``s_e = η + (τ − δ/k1) v``),
so the gap ``s`` [m] is a decision variable with the equality constraint ``f_att(s, 0, v) = 0`` and
``s > 0``; this needs no closed-form ``s_e`` and works for every model.  The β's are the model's symbolic
derivatives (``model.compiled.beta_exprs``) translated to casadi by :mod:`stabtools.regions.tocasadi`.  The rational
driving constraints with a margin ε are constraints ``β1 ≥ ε, β2 ≥ ε, β3 ≤ −ε`` (eq. 3.1).  Where a sign
test of λ2 is needed the division-free ``K = 2β1 + 2β2β3 − β3²`` is used (``λ2 = −β1 K/(2β3³)``, so
``sign λ2 = sign K`` under the RDC); a level ``λ2 = c`` is written ``β1(β3²/2 − β2β3 − β1) − c β3³ = 0``
(eq. 3.2 multiplied by ``β3³ ≠ 0``).  The largest ``λ2`` is often at the RDC edge ``β3 = −ε``, where
``λ2 ≈ −β1²/β3³`` grows without bound (OVRV Type I, eq. 3.7 at ``δ → τk1``) and IPOPT stalls on the form
as written; the maximisation is therefore solved in an equivalent, conditioned form: ``t = −ln(−β3)`` is a
variable (the edge is the bound ``t ≤ −ln ε``) and the objective is ``asinh λ2``, strictly increasing in
``λ2``, so the maximisers are the same (:func:`~stabtools.regions.worstcase.problems._single_problem`,
``"lambda2_log"``).

Each casadi problem is built once per (model law, attack kind, objective) with the speed and the model
parameters as casadi parameters (bounds enter as ``lbx/ubx/lbg/ubg``), cached, and re-solved; sweeps
(:func:`trace_boundary`, :func:`minimal_budget`) warm-start each solve from the previous one.  Public
single-shot calls start from deterministic points (the best point of a coarse numpy grid and the box
centre), so a result never depends on an earlier call.  IPOPT is silent (``print_level 0``, ``sb yes``,
``print_time False``); the PyPI wheel's linear solver is MUMPS.

Layout (one concept a module):

* :mod:`~stabtools.regions.worstcase.results` — the result records and their JSON form;
* :mod:`~stabtools.regions.worstcase.problems` — validation, casadi problem construction (single vehicle and
  ring), IPOPT solves, the numpy verification and the multi-start loop shared by every problem;
* :mod:`~stabtools.regions.worstcase.single` — :func:`worst_attack`, :func:`stealthiest_attack`;
* :mod:`~stabtools.regions.worstcase.sweeps` — :func:`trace_boundary`, :func:`minimal_budget`;
* :mod:`~stabtools.regions.worstcase.ring` — :func:`worst_ring_attack`.

This package re-exports the public names, so ``stabtools.regions.worstcase.<name>`` (and ``stabtools.<name>``)
is where users import them from.  May import: ``core``, ``models``, ``linear``, casadi and
:mod:`stabtools.regions.tocasadi` (layer ``regions``).
"""

from stabtools.regions.worstcase.problems import ATTACK_GAINS, NO_ATTACK_MESSAGE, parse_bounds
from stabtools.regions.worstcase.results import (
    UNVERIFIED,
    AttackSolution,
    BoundaryTrace,
    BudgetCurve,
    RingAttackSolution,
    status_text,
)
from stabtools.regions.worstcase.ring import worst_ring_attack
from stabtools.regions.worstcase.single import stealthiest_attack, worst_attack
from stabtools.regions.worstcase.sweeps import minimal_budget, trace_boundary

__all__ = [
    "AttackSolution",
    "RingAttackSolution",
    "BoundaryTrace",
    "BudgetCurve",
    "NO_ATTACK_MESSAGE",
    "ATTACK_GAINS",
    "worst_attack",
    "worst_ring_attack",
    "stealthiest_attack",
    "trace_boundary",
    "minimal_budget",
    "parse_bounds",
    "UNVERIFIED",
    "status_text",
]
