"""Linearisation of a car-following model about its equilibrium ``(s_e, 0, v_e)`` (eq. 3.1)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass

import numpy as np

from stabtools.core.display import html_table
from stabtools.core.errors import ParameterError
from stabtools.core.jsonio import jsonable
from stabtools.core.lazy import sympy as sp
from stabtools.linear.criteria import RDCResult, lambda2, rational_driving
from stabtools.linear.equilibrium import equilibrium_gap, equilibrium_speed
from stabtools.models.laws import CarFollowingModel

__all__ = ["betas", "beta_exprs", "Linearization", "linearize"]


def beta_exprs(model: CarFollowingModel) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """Symbolic ``(β1, β2, β3) = (∂f/∂s, ∂f/∂Δv, ∂f/∂v)`` at ``Δv = 0`` as functions of ``(s, v)`` (eq. 3.1).

    Parameters
    ----------
    model : CarFollowingModel
        The car-following law ``f(s, Δv, v)`` to differentiate symbolically.

    Returns
    -------
    tuple of sympy.Expr
        ``(β1, β2, β3)`` in the symbols ``s``, ``v`` and the parameters.

    Examples
    --------
    >>> from stabtools import ovrv
    >>> from stabtools.linear.linearization import beta_exprs
    >>> beta_exprs(ovrv())
    (k1, k2, -k1*tau)
    """
    return model.compiled.beta_exprs


def betas(model: CarFollowingModel, gap, speed, params: Mapping | None = None) -> np.ndarray:
    """Numeric ``(β1, β2, β3)`` at ``(gap, 0, speed)``, stacked on a new last axis; broadcasts (eq. 3.1).

    Parameters
    ----------
    model : CarFollowingModel
        The car-following law to linearise.
    gap : float or array_like
        Gap [m] (normally the equilibrium gap).
    speed : float or array_like
        Speed [m/s].
    params : mapping, optional
        Parameter values (scalars or arrays).

    Returns
    -------
    ndarray, shape ``broadcast(gap, speed, params) + (3,)``
        ``β1`` [1/s²], ``β2`` [1/s], ``β3`` [1/s].
    """
    vals = model.values(params)
    out = model.compiled.beta(gap, speed, *vals)
    shape = np.broadcast(np.asarray(gap), np.asarray(speed), *[np.asarray(v) for v in vals]).shape
    return np.stack([np.broadcast_to(np.asarray(b, dtype=float), shape) for b in out], axis=-1)


@dataclass(frozen=True)
class Linearization:
    """A model linearised at one equilibrium.

    Attributes
    ----------
    model : str
    params : dict
        Parameter values used.
    speed, gap : float
        Equilibrium speed [m/s] and gap [m].
    beta : tuple of float
        ``(β1 [1/s²], β2 [1/s], β3 [1/s])`` (eq. 3.1).
    rdc : RDCResult
    lambda2 : float
        Eq. 3.2.
    """

    model: str
    params: dict
    speed: float
    gap: float
    beta: tuple[float, float, float]
    rdc: RDCResult
    lambda2: float

    @property
    def string_stable(self) -> bool:
        return bool(self.lambda2 < 0)

    def _repr_markdown_(self) -> str:
        b1, b2, b3 = self.beta
        verdict = "string stable" if self.string_stable else "string unstable"
        return (f"**{self.model}** at v = {self.speed:.4g} m/s, s_e = {self.gap:.4g} m: "
                f"β = ({b1:.4g}, {b2:.4g}, {b3:.4g}), λ2 = {self.lambda2:.4g} → {verdict}; {self.rdc}")

    def transfer_function(self):
        """The follower's string transfer function ``G(s)`` at this equilibrium (python-control).

        Returns
        -------
        control.TransferFunction
            ``(β2 s + β1) / (s² + (β2 − β3) s + β1)`` from the leader's speed ``v_leader`` [m/s] to this
            vehicle's speed ``v`` [m/s], named after the model
            (:func:`~stabtools.linear.systems.string_transfer_function`).

        Examples
        --------
        >>> from stabtools import linearize, ovrv
        >>> g = linearize(ovrv(), 15.0).transfer_function()
        >>> g.input_labels, g.output_labels
        (['v_leader'], ['v'])
        """
        from stabtools.linear.systems import string_transfer_function

        return string_transfer_function(*self.beta, name=self.model)

    def to_dict(self) -> dict:
        """Strict-JSON-ready dict: the fields, the RDC verdict and ``string_stable``.

        Returns
        -------
        dict
            ``model, params, speed [m/s], gap [m], beta, rdc {ok, failed}, lambda2, string_stable``
            (through :func:`stabtools.core.jsonio.jsonable`: non-finite numbers are ``None``).
        """
        d = asdict(self)
        d["rdc"] = {"ok": self.rdc.ok, "failed": list(self.rdc.failed)}
        d["string_stable"] = self.string_stable
        return jsonable(d)

    def _repr_html_(self) -> str:
        b1, b2, b3 = self.beta
        return html_table(f"{self.model} linearised at v = {self.speed:.4g} m/s", [
            ("equilibrium gap s_e [m]", self.gap),
            ("β1 = ∂f/∂s [1/s²]", b1), ("β2 = ∂f/∂Δv [1/s]", b2), ("β3 = ∂f/∂v [1/s]", b3),
            ("rational driving constraints", "hold" if self.rdc.ok else "fail: " + ", ".join(self.rdc.failed)),
            ("λ2 (eq. 3.2)", self.lambda2),
            ("string stable", self.string_stable),
        ])

    def plot(self, ax=None, *, frequency=None):
        """Bode magnitude ``|G(iω)|`` of :meth:`transfer_function`, the exact peak marked.

        Drawn by :func:`stabtools.plotting.systems.frequency_response_plot` from python-control's
        ``frequency_response`` of G(s).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw the Bode magnitude on (default: a new figure).
        frequency : ndarray, optional
            Angular frequencies [rad/s]; default ``geomspace(1e-3, 3, 600)``.

        Returns
        -------
        matplotlib.axes.Axes
            The axes holding the magnitude response of the linearised follower.

        Examples
        --------
        >>> from stabtools import linearize, ovrv
        >>> ax = linearize(ovrv(), 15.0).plot()
        >>> ax.get_ylabel()
        '|G(iω)|'
        """
        from stabtools.linear.transfer import peak_gain
        from stabtools.plotting.systems import frequency_response_plot

        fig = frequency_response_plot({self.model: self.transfer_function()}, frequency=frequency,
                                      peaks={self.model: peak_gain(*self.beta)}, ax=ax)
        return ax if ax is not None else fig.axes[0]


def linearize(
    model: CarFollowingModel,
    speed: float | None = None,
    *,
    gap: float | None = None,
    params: Mapping | None = None,
) -> Linearization:
    """Linearise ``model`` at the equilibrium with the given speed [m/s] or gap [m] (exactly one).

    Computes the equilibrium, ``β = (∂f/∂s, ∂f/∂Δv, ∂f/∂v)`` (eq. 3.1, eq. 3.3–3.5 for Type I), the rational
    driving constraints and λ2 (eq. 3.2).

    Parameters
    ----------
    model : CarFollowingModel
        The (possibly attacked) law.
    speed : float, optional
        Equilibrium speed [m/s].
    gap : float, optional
        Equilibrium gap [m] (instead of ``speed``).
    params : mapping, optional
        Parameter values overriding the model's defaults (e.g. attack gains ``{"delta": 0.06}``).

    Returns
    -------
    Linearization

    Raises
    ------
    EquilibriumError
        If no equilibrium exists at that speed or gap.
    ParameterError
        If both or neither of ``speed`` and ``gap`` are given, or a parameter is invalid.

    Examples
    --------
    >>> from stabtools import linearize, ovrv
    >>> lin = linearize(ovrv(), 15.0)
    >>> lin.beta, round(lin.gap, 2), round(lin.lambda2, 4)
    ((0.05, 0.1, -0.125), 59.01, 0.76)
    >>> bool(lin.rdc), lin.to_dict()["string_stable"]
    (True, False)
    """
    if (speed is None) == (gap is None):
        raise ParameterError("give exactly one of speed or gap")
    resolved = model.resolve(params)
    if speed is None:
        speed = float(equilibrium_speed(model, gap, resolved))
        gap = float(gap)
    else:
        speed = float(speed)
        gap = float(equilibrium_gap(model, speed, resolved))
    b = tuple(float(x) for x in betas(model, gap, speed, resolved))
    return Linearization(
        model.name,
        {k: float(v) for k, v in resolved.items()},
        speed,
        gap,
        b,
        rational_driving(*b),
        float(lambda2(*b)),
    )
