"""Result records of the worst-case problems and their JSON form.

Owns: :class:`AttackSolution`, :class:`RingAttackSolution`, :class:`BoundaryTrace`, :class:`BudgetCurve`
(frozen dataclasses; ``to_dict()`` / ``to_json()`` through the one converter
:func:`stabtools.core.jsonio.jsonable`, non-finite numbers as ``null``).
May import: ``core`` only (no casadi, no other ``regions`` module); the ``plot`` methods load
:mod:`stabtools.plotting.regions` when called (the sanctioned display edge, see ``tests/test_layers.py``).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from stabtools.core.display import html_table
from stabtools.core.jsonio import jsonable

__all__ = ["AttackSolution", "RingAttackSolution", "BoundaryTrace", "BudgetCurve", "UNVERIFIED", "status_text"]

#: The word every text built from a solve that did not converge carries (``status == "failed"``): IPOPT ended
#: without an answer that passed the numpy check, so nothing about the problem was established.
UNVERIFIED = "unverified"


def status_text(status: str) -> str:
    """A result status as shown in tables and reports: ``"failed"`` becomes ``"failed (unverified)"``.

    Parameters
    ----------
    status : str
        ``"optimal"``, ``"acceptable"``, ``"infeasible"``, ``"unstable"``, ``"ok"``, ``"outside"``,
        ``"inadmissible"`` or ``"failed"`` (a solve that did not converge).

    Returns
    -------
    str
        The status, with ``" (unverified)"`` appended for ``"failed"``.
    """
    return f"{status} ({UNVERIFIED})" if status == "failed" else status


class _JsonMixin:
    def to_dict(self) -> dict:
        """The record as plain JSON types (:func:`~stabtools.core.jsonio.jsonable`; non-finite as ``None``).

        Returns
        -------
        dict
        """
        return jsonable(asdict(self))

    def to_json(self, **kwargs) -> str:
        """JSON text of :meth:`to_dict` (non-finite numbers become ``null``; strict, ``allow_nan=False``).

        ``to_dict()`` is the documented dict form; this is its text.

        Parameters
        ----------
        **kwargs
            Passed to :func:`json.dumps`.

        Returns
        -------
        str
        """
        kwargs["allow_nan"] = False
        return json.dumps(self.to_dict(), **kwargs)

    def _repr_html_(self) -> str:
        title = f"{type(self).__name__}: {getattr(self, 'attack', '')} on {getattr(self, 'model', 'a ring')}"
        return html_table(title, [(f.name, getattr(self, f.name)) for f in fields(self)], digits=6)


@dataclass(frozen=True)
class AttackSolution(_JsonMixin):
    """Answer of one worst-case / stealthiest problem.

    Attributes
    ----------
    attack : str
        ``type1``, ``type2`` or ``combined``.
    model : str
        Name of the (unattacked) model.
    speed : float
        Equilibrium speed [m/s].
    delta : dict
        The attack gains found (``delta`` [1/s]; ``delta1``, ``delta2`` [-]); empty when infeasible.
    gap : float
        Attacked equilibrium gap [m] (NaN when infeasible).
    value : float
        Objective value: ``λ2`` (``"lambda2"``), ``‖G‖∞`` (``"hinf"``), ``Σ w_j δ_j²`` (``"stealth"``).
    objective : str
    status : str
        ``"optimal"``, ``"acceptable"``, ``"infeasible"`` or ``"failed"`` (IPOPT did not converge from any
        start, or no answer passed the numpy check: a :class:`~stabtools.core.errors.ConvergenceWarning` is
        issued, :attr:`verified` is False and the message says "unverified").
    success : bool
        The solver converged and the answer passed an independent numpy check (for ``"infeasible"``:
        IPOPT reported infeasibility and no point of the coarse start grid is feasible).
    message : str
        Human-readable outcome; :data:`NO_ATTACK_MESSAGE` when no admissible attack destabilises.
    iterations : int
        IPOPT iterations of the best start.
    solve_time : float
        Wall time of all solves [s].
    solver_status : str
        IPOPT's ``return_status``.
    beta : tuple of float
        ``(β1 [1/s²], β2 [1/s], β3 [1/s])`` of the attacked vehicle at the answer (eq. 3.1).
    lambda2 : float
        ``λ2`` of the attacked vehicle at the answer (eq. 3.2).
    baseline_lambda2 : float
        ``λ2`` of the unattacked vehicle at the same speed.
    frequency : float or None
        ``ω`` [rad/s] of the peak gain (``"hinf"`` only).
    destabilising : bool
        ``λ2 > 0`` at the answer.
    """

    attack: str
    model: str
    speed: float
    delta: dict
    gap: float
    value: float
    objective: str
    status: str
    success: bool
    message: str
    iterations: int
    solve_time: float
    solver_status: str = ""
    beta: tuple = (math.nan, math.nan, math.nan)
    lambda2: float = math.nan
    baseline_lambda2: float = math.nan
    frequency: float | None = None
    destabilising: bool = False

    @property
    def verified(self) -> bool:
        """False when the solve did not converge (``status == "failed"``, a :class:`ConvergenceWarning` was
        issued and the message says :data:`UNVERIFIED`)."""
        return self.status != "failed"

    def plot(self, ax=None, *, region=None):
        """The answer's gains marked on ``region`` (a Region or Lambda2Grid), else λ2 unattacked vs attacked.

        Drawn by :func:`stabtools.plotting.regions.attack_point_plot`.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to mark the gains on (default: a new figure).
        region : Region or Lambda2Grid, optional
            Drawn first (one or two gains); the answer is marked on it.

        Returns
        -------
        matplotlib.axes.Axes
            The axes drawn on.
        """
        from stabtools.plotting.regions import attack_point_plot

        fig = attack_point_plot(self, region, ax=ax)
        return ax if ax is not None else fig.axes[0]

    def _repr_markdown_(self) -> str:
        gains = ", ".join(f"{k} = {v:.6g}" for k, v in self.delta.items()) or "none"
        return (f"**{self.objective} {self.attack} attack** on `{self.model}` at v = {self.speed:g} m/s: "
                f"{gains}; λ2 = {self.lambda2:.6g} (unattacked {self.baseline_lambda2:.6g}), "
                f"value = {self.value:.6g}; {self.status}: {self.message}")


@dataclass(frozen=True)
class RingAttackSolution(_JsonMixin):
    """Worst shared attack on the attacked ACCs of a ring (:func:`worst_ring_attack`).

    Attributes
    ----------
    attack : str
    delta : dict
        Shared attack gains.
    speed : float
        Ring equilibrium speed [m/s] at the answer.
    gaps : dict
        Equilibrium gap [m] per vehicle class (label and index of the first vehicle).
    value : float
        Growth rate ``σ`` [1/s] of the worst mode found: the continuous-wave-number relaxation of
        ``∏ G_i(σ + iω) = 1`` polished at the neighbouring integer wave numbers (see
        :func:`worst_ring_attack`); then ``σ + iω`` is a true eigenvalue of the attacked ring.
    frequency : float
        ``ω`` [rad/s] of that mode.
    max_real_eig : float
        The true largest real part [1/s] of the ring rebuilt with ``delta`` (``analyze_ring``).
    baseline_max_real_eig : float
        The same for the ring with zero attack gains.
    status, success, message, iterations, solve_time, solver_status
        As in :class:`AttackSolution`.
    relaxed_value : float
        ``σ`` [1/s] of the continuous-wave-number relaxation before polishing (an upper envelope).
    wave_number : int
        ``k`` of the polished mode (phase lag ``2πk`` over the ring); 0 if polishing failed.
    """

    attack: str
    delta: dict
    speed: float
    gaps: dict
    value: float
    frequency: float
    max_real_eig: float
    baseline_max_real_eig: float
    status: str
    success: bool
    message: str
    iterations: int
    solve_time: float
    solver_status: str = ""
    relaxed_value: float = math.nan
    wave_number: int = 0

    @property
    def verified(self) -> bool:
        """False when the solve did not converge (``status == "failed"``)."""
        return self.status != "failed"

    def plot(self, ax=None):
        """Largest real part of the ring's eigenvalues without and with the shared attack.

        Drawn by :func:`stabtools.plotting.regions.comparison_bar_plot`.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes for the bar chart (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
            The axes holding the two bars (unattacked and attacked ring).
        """
        from stabtools.plotting.regions import comparison_bar_plot

        gains = ", ".join(f"{k} = {v:.3g}" for k, v in self.delta.items()) or "none"
        fig = comparison_bar_plot({"unattacked ring": self.baseline_max_real_eig, "attacked ring": self.max_real_eig},
                                  ylabel="max Re λ [1/s]", title=f"{self.attack}: {gains}", ax=ax)
        return ax if ax is not None else fig.axes[0]


@dataclass(frozen=True)
class BoundaryTrace(_JsonMixin):
    """A level curve of the attacked ``λ̂2`` in the ``(δ1, δ2)`` plane (:func:`trace_boundary`).

    Attributes
    ----------
    model : str
        Name of the unattacked model.
    attack : str
        Always ``"type2"`` (a level curve needs two gains).
    speed : float
        Equilibrium speed [m/s].
    level : str
        ``"lambda2"`` (``λ̂2 = 0``) or ``"degrading"`` (``λ̂2 = λ2`` of the unattacked vehicle).
    level_value : float
        The λ2 value of the level set.
    delta1, delta2 : ndarray
        Traced points; ``delta2`` is NaN where the curve leaves the bound box or no admissible
        (RDC) point exists at that ``δ1``.
    inside : ndarray of bool
        Points on the curve inside the box.
    status : tuple of str
        Per point: ``"ok"``, ``"outside"`` (curve leaves the box), ``"inadmissible"`` (the RDC with margin
        fail at the curve's point) or ``"failed"`` (solver).
    bounds : dict
        The bound box ``{"delta1": (lo, hi), "delta2": (lo, hi)}``.
    solve_time : float
        Wall time of the sweep [s].
    """

    model: str
    attack: str
    speed: float
    level: str
    level_value: float
    delta1: np.ndarray
    delta2: np.ndarray
    inside: np.ndarray
    status: tuple
    bounds: dict
    solve_time: float

    @property
    def verified(self) -> bool:
        """False when any traced point's solve did not converge (a ``"failed"`` point status)."""
        return "failed" not in self.status

    @property
    def segments(self) -> list[np.ndarray]:
        """The curve inside the box as polylines, each of shape ``(n, 2)``."""
        out, cur = [], []
        for d1, d2, ok in zip(self.delta1, self.delta2, self.inside, strict=True):
            if ok:
                cur.append((d1, d2))
            elif cur:
                out.append(np.array(cur))
                cur = []
        if cur:
            out.append(np.array(cur))
        return out

    def to_dict(self) -> dict:
        """The trace as plain JSON types, with its ``segments`` (polylines inside the box) added.

        Returns
        -------
        dict
        """
        d = super().to_dict()
        d["segments"] = jsonable([s.tolist() for s in self.segments])
        return d

    def plot(self, ax=None):
        """The traced curve inside its bound box.

        Drawn by :func:`stabtools.plotting.regions.boundary_trace_plot`.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes for the traced curve (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
            The axes holding the traced boundary curve and its box.
        """
        from stabtools.plotting.regions import boundary_trace_plot

        fig = boundary_trace_plot(self, ax=ax)
        return ax if ax is not None else fig.axes[0]


@dataclass(frozen=True)
class BudgetCurve(_JsonMixin):
    """Minimal attack budget per speed (:func:`minimal_budget`).

    Attributes
    ----------
    model, attack : str
        Name of the unattacked model and the attack class.
    speeds : ndarray
        Equilibrium speeds [m/s].
    budget : ndarray
        Smallest ``r`` [1/s] (Type I) or ``z`` [-] (Type II; combined: one bound on every gain) for which an
        admissible attack with ``λ2 ≥ 0`` exists; 0 where the unattacked vehicle is already string unstable;
        NaN where none exists up to ``max_budget``.
    delta : dict of ndarray
        The attack attaining it, per gain.
    status : tuple of str
        Per speed: ``"optimal"``, ``"unstable"`` (budget 0), ``"infeasible"`` or ``"failed"``.
    message : str
    solve_time : float
        [s]
    """

    model: str
    attack: str
    speeds: np.ndarray
    budget: np.ndarray
    delta: dict
    status: tuple
    message: str
    solve_time: float

    @property
    def verified(self) -> bool:
        """False when the solve at any speed did not converge (a ``"failed"`` speed status)."""
        return "failed" not in self.status

    def plot(self, ax=None):
        """The minimal budget against the equilibrium speed.

        Drawn by :func:`stabtools.plotting.regions.budget_curve_plot`.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes for the budget curve (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
            The axes holding the budget-against-speed curve.
        """
        from stabtools.plotting.regions import budget_curve_plot

        fig = budget_curve_plot(self, ax=ax)
        return ax if ax is not None else fig.axes[0]
