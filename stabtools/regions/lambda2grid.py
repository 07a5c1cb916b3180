"""The attacked vehicle's equilibrium gap, β and λ2 over arrays of attack values, and the region constraints.

For an attack class (Type I: ``δ``; Type II: ``(δ1, δ2)``) and an equilibrium speed ``v`` [m/s] the
attacked vehicle's equilibrium gap moves with the attack — Type I: the root of ``f(s, 0, v) + δ v = 0``;
Type II: exactly ``s_e = s_e,0(v) / (1 + δ1)`` since ``F2(s, 0, v) = f(s(1 + δ1), 0, v)`` — and the
linearisation ``β(δ)`` (eq. 3.1) is evaluated there, vectorised over arrays of attack values.

On the RDC set (``β1 > 0, β2 > 0, β3 < 0``) the region criteria are replaced by pole-free functions with the
same sign: ``λ2 = −β1 K / (2β3³)`` with ``K = 2β1 + 2β2β3 − β3²`` (so ``sign λ2 = sign K``) and
``λ2 − λ2_b = D / (−2β3³)`` with ``D = β1 K + 2β3³ λ2_b`` (:class:`_Constraints`).

Owns: :data:`KINDS`, :data:`VARIABLES`, :data:`CONSTRAINTS`, :class:`Lambda2Grid`,
:func:`attacked_lambda2_grid`, the attack transform cached per (model, attack) (:func:`_attacked`, also used by the
worst cases) and the vectorised constraint functions used by :mod:`stabtools.regions.intervals`,
:mod:`stabtools.regions.boundaries` and :mod:`stabtools.regions.sets`.
May import: ``core``, ``models``, ``linear`` (layer ``regions``; no other ``regions`` module).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike

from stabtools.core.display import html_table
from stabtools.core.errors import EquilibriumError, ParameterError
from stabtools.core.jsonio import jsonable
from stabtools.linear.equilibrium import equilibrium_gap
from stabtools.linear.linearization import betas
from stabtools.models.attacks import ensure_attacked
from stabtools.models.laws import CarFollowingModel

__all__ = ["KINDS", "VARIABLES", "CONSTRAINTS", "Lambda2Grid", "attacked_lambda2_grid"]

#: Region kinds.
KINDS = ("destabilizing", "degrading")
#: Attack variables of each attack class.
VARIABLES = {"type1": ("delta",), "type2": ("delta1", "delta2"), "combined": ("delta", "delta1", "delta2")}
#: Names of the constraint functions whose positivity defines a region (criterion first).
CONSTRAINTS = ("criterion", "beta1", "beta2", "-beta3")


# -- evaluation -------------------------------------------------------------------------------------


@lru_cache(maxsize=64)
def _attacked_cached(model: CarFollowingModel, attack: str) -> CarFollowingModel:
    return ensure_attacked(model, attack, allowed=tuple(VARIABLES))


def _attacked(model: CarFollowingModel, attack: str) -> CarFollowingModel:
    """The attacked model, cached per (model, attack): models are frozen values and the transform is a sympy
    substitution; an unhashable model is transformed anew."""
    try:
        return _attacked_cached(model, attack)
    except TypeError:  # unhashable parameter values
        return ensure_attacked(model, attack, allowed=tuple(VARIABLES))


def _base_params(attacked: CarFollowingModel, params: Mapping | None) -> dict:
    variables = VARIABLES[attacked.attack]
    params = dict(params or {})
    for name in variables:
        if name in params:
            raise ParameterError(
                f"'{name}' is a region variable of the {attacked.attack} attack, not a parameter")
    resolved = attacked.resolve(params)
    for name in variables:
        resolved[name] = 0.0
    return resolved


def _gap(attacked: CarFollowingModel, speed: float, values: Mapping) -> np.ndarray:
    """Equilibrium gap [m] of the attacked model (NaN where none), vectorised over values."""
    with np.errstate(all="ignore"):
        if attacked.attack in ("type2", "combined"):
            # F2(s, 0, v) = F(s (1 + δ1), 0, v) with δ1 = 0: the gap the (falsified) controller sees is the
            # δ1-free equilibrium, so s_e = s_e,0 / (1 + δ1) exactly.
            seen = dict(values, delta1=0.0)
            return np.asarray(equilibrium_gap(attacked, speed, seen, strict=False)) / (1.0 + np.asarray(
                values["delta1"], dtype=float))
        return np.asarray(equilibrium_gap(attacked, speed, values, strict=False), dtype=float)


def _gap_and_beta(attacked: CarFollowingModel, speed: float, values: Mapping):
    """Equilibrium gap [m] (NaN where none) and β (…, 3) of the attacked model, vectorised over values."""
    gap = _gap(attacked, speed, values)
    with np.errstate(all="ignore"):
        beta = betas(attacked, gap, speed, values)
    shape = beta.shape[:-1]
    return np.broadcast_to(gap, shape), beta


def _lambda2(beta):
    b1, b2, b3 = beta[..., 0], beta[..., 1], beta[..., 2]
    with np.errstate(all="ignore"):
        return b1 / b3**3 * (0.5 * b3**2 - b2 * b3 - b1)


def _baseline(attacked: CarFollowingModel, speed: float, values: Mapping) -> tuple[float, float]:
    gap, beta = _gap_and_beta(attacked, speed, values)
    if not np.all(np.isfinite(gap)):
        raise EquilibriumError(
            f"no equilibrium gap for model {attacked.name} at speed {speed:g} m/s without attack")
    return float(np.asarray(gap).reshape(-1)[0]), float(np.asarray(_lambda2(beta)).reshape(-1)[0])


@dataclass(frozen=True)
class Lambda2Grid:
    """λ2 of an attacked model evaluated on arrays of attack values at one equilibrium speed.

    Attributes
    ----------
    model, attack : str
    speed : float
        Equilibrium speed [m/s].
    deltas : dict of ndarray
        The attack values, broadcast to a common shape.
    gap : ndarray
        Attacked equilibrium gap [m]; NaN where no equilibrium exists.
    beta : ndarray, shape (..., 3)
        ``β1`` [1/s²], ``β2`` [1/s], ``β3`` [1/s] (eq. 3.1).
    lambda2 : ndarray
        Eq. 3.2 (eq. 3.7 / 4.5 for OVRV).
    baseline, baseline_gap : float
        λ2 and gap [m] of the unattacked vehicle at ``speed``.
    """

    model: str
    attack: str
    speed: float
    deltas: dict
    gap: np.ndarray
    beta: np.ndarray
    lambda2: np.ndarray
    baseline: float
    baseline_gap: float

    @property
    def exists(self) -> np.ndarray:
        """Where the attacked equilibrium exists."""
        return np.isfinite(self.gap)

    @property
    def rdc(self) -> np.ndarray:
        """Where the RDC hold (eq. 3.1)."""
        b = self.beta
        return (b[..., 0] > 0) & (b[..., 1] > 0) & (b[..., 2] < 0)

    @property
    def degradation(self) -> np.ndarray:
        """``λ2_att − λ2_baseline`` (positive: degraded; for OVRV Type II ``= θ / (2τ³k1)``, eq. 4.16)."""
        return self.lambda2 - self.baseline

    @property
    def instability_index(self) -> np.ndarray:
        """``K = 2β1 + 2β2β3 − β3²`` [1/s²]; ``sign K = sign λ2`` under the RDC."""
        b = self.beta
        return 2 * b[..., 0] + 2 * b[..., 1] * b[..., 2] - b[..., 2] ** 2

    def to_dict(self) -> dict:
        """Strict-JSON-ready dict of the grid (arrays as nested lists).

        Returns
        -------
        dict
            ``model, attack, speed [m/s], deltas, gap [m], beta, lambda2, baseline, baseline_gap [m], rdc``
            through :func:`stabtools.core.jsonio.jsonable` (NaN where no equilibrium exists becomes ``None``).
        """
        return jsonable({"model": self.model, "attack": self.attack, "speed": self.speed,
                         "deltas": {k: np.asarray(v) for k, v in self.deltas.items()}, "gap": self.gap,
                         "beta": self.beta, "lambda2": self.lambda2, "baseline": self.baseline,
                         "baseline_gap": self.baseline_gap, "rdc": self.rdc})

    def _repr_html_(self) -> str:
        lam = np.asarray(self.lambda2, dtype=float)
        finite = lam[np.isfinite(lam)]
        rows = [("speed [m/s]", self.speed), ("points", int(lam.size)),
                *((f"{k} range", (float(np.min(v)), float(np.max(v)))) for k, v in self.deltas.items()),
                ("unattacked λ2", self.baseline),
                ("λ2 range", (float(finite.min()), float(finite.max())) if finite.size else None),
                ("share with λ2 > 0 and RDC", float(np.mean((lam > 0) & self.rdc & self.exists)))]
        return html_table(f"λ2 of {self.model} under a {self.attack} attack", rows)

    def plot(self, ax=None, *, points=None):
        """λ̃2 against δ (Type I, like Fig. 3) or a λ̂2 heat map over ``(δ1, δ2)`` (Type II, like Fig. 4).

        Drawn by :func:`stabtools.plotting.regions.lambda2_type1_plot` or
        :func:`~stabtools.plotting.regions.lambda2_heatmap_plot`.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw on (default: a new figure).
        points : mapping of label to (δ1, δ2), optional
            Points to mark on a heat map (e.g. a worst-case attack).

        Returns
        -------
        matplotlib.axes.Axes
            The axes drawn on.
        """
        from stabtools.plotting.regions import lambda2_heatmap_plot, lambda2_type1_plot

        if len(self.deltas) == 1:
            fig = lambda2_type1_plot(self, ax=ax)
        else:
            fig = lambda2_heatmap_plot(self, points=points, ax=ax)
        return ax if ax is not None else fig.axes[0]


def attacked_lambda2_grid(
    model: CarFollowingModel,
    attack: str,
    speed: float,
    *,
    params: Mapping | None = None,
    **deltas: ArrayLike,
) -> Lambda2Grid:
    """Vectorised λ2 of ``model`` under ``attack`` at equilibrium speed ``speed`` [m/s].

    Parameters
    ----------
    model : CarFollowingModel
        The unattacked model (or one already transformed by ``attack``).
    attack : {"type1", "type2", "combined"}
    speed : float
        Equilibrium speed [m/s].
    params : mapping, optional
        Model parameters (not the attack variables).
    **deltas : array_like
        The attack values by name (``delta`` [1/s]; ``delta1``, ``delta2`` [-], each > −1), broadcasting
        together (e.g. ``delta1=d1[:, None], delta2=d2[None, :]``); missing variables are 0.

    Returns
    -------
    Lambda2Grid
    """
    attacked = _attacked(model, attack)
    values = _base_params(attacked, params)
    speed = float(speed)
    baseline_gap, baseline = _baseline(attacked, speed, values)
    unknown = set(deltas) - set(VARIABLES[attacked.attack])
    if unknown:
        raise ParameterError(f"unknown attack variable(s) {', '.join(sorted(unknown))} for {attacked.attack}; "
                             f"choose from {', '.join(VARIABLES[attacked.attack])}")
    names = VARIABLES[attacked.attack]
    arrays = np.broadcast_arrays(*[np.asarray(deltas.get(n, 0.0), dtype=float) for n in names])
    named = dict(zip(VARIABLES[attacked.attack], arrays, strict=True))
    for name, arr in named.items():
        attacked.param(name).check(arr, attacked.name)
    gap, beta = _gap_and_beta(attacked, speed, {**values, **named})
    return Lambda2Grid(attacked.name, attacked.attack, speed, named, np.asarray(gap), beta, _lambda2(beta),
                       baseline, baseline_gap)


class _Constraints:
    """The functions whose positivity defines a region, vectorised over attack points (…, n_vars)."""

    def __init__(self, attacked, speed, values, kind, baseline):
        self.attacked, self.speed, self.values = attacked, speed, values
        self.kind, self.baseline = kind, baseline
        self.variables = VARIABLES[attacked.attack]

    def __call__(self, points) -> tuple[dict[str, np.ndarray], np.ndarray]:
        pts = np.asarray(points, dtype=float)
        named = {n: pts[..., i] for i, n in enumerate(self.variables)}
        if self.attacked.attack in ("type2", "combined"):
            # Type II domain δj > −1 (eq. 4.4): evaluate only there, NaN (no equilibrium) elsewhere.
            bad = np.zeros(pts.shape[:-1], dtype=bool)
            for n in ("delta1", "delta2"):
                bad |= ~(named[n] > -1.0)
                named[n] = np.where(named[n] > -1.0, named[n], 0.0)
        else:
            bad = np.zeros(pts.shape[:-1], dtype=bool)
        gap, beta = _gap_and_beta(self.attacked, self.speed, {**self.values, **named})
        b1, b2, b3 = beta[..., 0], beta[..., 1], beta[..., 2]
        with np.errstate(all="ignore"):
            k = 2 * b1 + 2 * b2 * b3 - b3**2
            crit = k if self.kind == "destabilizing" else b1 * k + 2 * b3**3 * self.baseline
        exists = np.isfinite(gap) & ~bad
        out = {"criterion": crit, "beta1": b1, "beta2": b2, "-beta3": -b3}
        if np.any(bad):
            out = {key: np.where(bad, np.nan, val) for key, val in out.items()}
        # Values are kept where the equilibrium does not exist but β is still defined (e.g. OVRV, whose β
        # does not depend on the gap): they give the λ2 zeros of Fig. 3; membership requires ``exists``.
        return out, exists

    def exists(self, points) -> np.ndarray:
        """Where the attacked equilibrium exists at ``points`` (…, n_vars): the gap solve of :meth:`__call__`
        without the β's."""
        pts = np.asarray(points, dtype=float)
        named = {n: pts[..., i] for i, n in enumerate(self.variables)}
        bad = np.zeros(pts.shape[:-1], dtype=bool)
        if self.attacked.attack in ("type2", "combined"):
            for n in ("delta1", "delta2"):
                bad |= ~(named[n] > -1.0)
                named[n] = np.where(named[n] > -1.0, named[n], 0.0)
        gap = _gap(self.attacked, self.speed, {**self.values, **named})
        return np.isfinite(np.broadcast_to(gap, pts.shape[:-1])) & ~bad

    def member(self, points) -> np.ndarray:
        vals, exists = self(points)
        ok = exists.copy()
        for v in vals.values():
            ok &= v > 0
        return ok


