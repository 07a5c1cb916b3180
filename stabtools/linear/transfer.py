"""String transfer functions ``G(s)`` and their peak gains (single vehicle and heterogeneous platoon).

The linearised follower responds to its leader's speed through

``G(s) = (β2 s + β1) / (s² + (β2 − β3) s + β1)``,

and a platoon's leader-to-tail response is the product of its vehicles' ``G_i``.  This module is numpy only
(closed-form gains); the python-control systems are built in :mod:`stabtools.linear.systems`.

May import: ``stabtools.core``, ``stabtools.linear.criteria``, numpy, scipy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from stabtools.core.deprecation import renamed_keywords
from stabtools.core.display import html_table
from stabtools.core.jsonio import jsonable
from stabtools.linear.criteria import instability_index

__all__ = [
    "gain",
    "PeakGain",
    "peak_gain",
    "platoon_gain",
    "platoon_peak_gain",
]


def gain(beta1: ArrayLike, beta2: ArrayLike, beta3: ArrayLike, frequency: ArrayLike) -> np.ndarray:
    """``|G(iω)|`` for angular frequency ``ω`` [rad/s]; broadcasts over all arguments.

    ``|G(iω)|`` of ``G(s) = (β2 s + β1) / (s² + (β2 − β3) s + β1)``.

    Parameters
    ----------
    beta1 : array_like
        ``β1`` [1/s²].
    beta2 : array_like
        ``β2`` [1/s].
    beta3 : array_like
        ``β3`` [1/s].
    frequency : array_like
        Angular frequency ``ω`` [rad/s].

    Returns
    -------
    ndarray
        Gain [-].

    Examples
    --------
    >>> from stabtools.linear.transfer import gain
    >>> round(float(gain(0.05, 0.1, -0.125, 0.0)), 6)
    1.0
    """
    b1, b2, b3, w = (np.asarray(x, dtype=float) for x in (beta1, beta2, beta3, frequency))
    x = w**2
    num = b1**2 + b2**2 * x
    den = (b1 - x) ** 2 + (b2 - b3) ** 2 * x
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.sqrt(num / den)


@dataclass(frozen=True)
class PeakGain:
    """Peak of ``|G(iω)|`` over ``ω ≥ 0``.

    Attributes
    ----------
    linf_norm : float or ndarray
        ``sup_ω |G(iω)|`` (the L∞ norm).
    frequency : float or ndarray
        ``ω`` [rad/s] where the supremum is attained (0 when the peak is the static gain).
    stable_poles : bool or ndarray
        Both poles in the open left half-plane (``β1 > 0`` and ``β2 − β3 > 0``).
    hinf_norm : float or ndarray
        The H∞ norm: ``linf_norm`` when the poles are stable, ``inf`` otherwise (python-control's
        ``system_norm`` would return the L∞ value without this check).
    beta : ndarray or None
        The ``(β1, β2, β3)`` the peak was computed from (shape ``(..., 3)``; ``(m, 3)`` for a platoon), kept
        for :meth:`plot`; not compared.
    """

    linf_norm: np.ndarray
    frequency: np.ndarray
    stable_poles: np.ndarray
    hinf_norm: np.ndarray
    beta: np.ndarray | None = field(default=None, compare=False, repr=False)

    def to_dict(self) -> dict:
        """Strict-JSON-ready dict of the peak (arrays as nested lists).

        Returns
        -------
        dict
            ``linf_norm, frequency [rad/s], stable_poles, hinf_norm, beta``; non-finite numbers (the
            ``inf`` H∞ norm of an unstable pole pair, NaN peaks) are ``None``.
        """
        return jsonable({"linf_norm": self.linf_norm, "frequency": self.frequency,
                         "stable_poles": self.stable_poles, "hinf_norm": self.hinf_norm,
                         "beta": None if self.beta is None else np.asarray(self.beta, dtype=float)})

    def _repr_html_(self) -> str:
        platoon = self.beta is not None and np.ndim(self.beta) == 2 and np.ndim(self.linf_norm) == 0
        title = f"peak gain of a platoon of {len(self.beta)}" if platoon else "peak gain of G(s)"
        return html_table(title, [("‖G‖∞ (H∞ norm)", self.hinf_norm), ("sup |G(iω)| (L∞ norm)", self.linf_norm),
                                  ("at ω [rad/s]", self.frequency), ("stable poles", self.stable_poles)])

    def plot(self, ax=None):
        """``|G(iω)|`` with its peak marked (for a platoon: the per-vehicle mean gain ``(∏|G_i|)^(1/m)``).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw on (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
            The axes holding ``|G(iω)|`` and its marked peak.

        Raises
        ------
        ValueError
            For an array-valued peak (from arrays of β: index them first) or one built without its β.
        """
        if self.beta is None or np.ndim(self.linf_norm) != 0:
            raise ValueError("plot needs a single peak gain with its beta: call peak_gain with scalar betas")
        from stabtools.linear.systems import platoon_transfer_function, string_transfer_function
        from stabtools.plotting.systems import frequency_response_plot

        beta = np.asarray(self.beta, dtype=float)
        if beta.ndim == 1:
            label, system = "G", string_transfer_function(*beta)
        else:
            label, system = f"platoon of {len(beta)}", platoon_transfer_function(beta)
        fig = frequency_response_plot({label: system}, peaks={label: self}, ax=ax)
        return ax if ax is not None else fig.axes[0]


def peak_gain(beta1: ArrayLike, beta2: ArrayLike, beta3: ArrayLike) -> PeakGain:
    """Exact peak gain of ``G`` (vectorised).

    With ``x = ω²``, ``d|G|²/dx = 0`` reduces to the quadratic ``β2² x² + 2β1² x − β1² K = 0``
    (``K`` from :func:`~stabtools.linear.criteria.instability_index`), whose positive root
    ``x* = β1 K / (β1 + sqrt(β1² + β2² K))`` exists iff ``K > 0``; otherwise the supremum is the static
    gain ``|G(0)| = 1``.  Hence ``‖G‖∞ ≤ 1 ⇔ K ≤ 0 ⇔ λ2 ≤ 0`` under the RDC.

    Parameters
    ----------
    beta1 : array_like
        ``β1`` [1/s²].
    beta2 : array_like
        ``β2`` [1/s].
    beta3 : array_like
        ``β3`` [1/s].

    Returns
    -------
    PeakGain
        ``linf_norm``, the peak ``frequency`` [rad/s], ``stable_poles`` and ``hinf_norm`` (``inf`` for an
        unstable pole pair; python-control's ``system_norm`` lacks this pole check).

    Examples
    --------
    >>> from stabtools import peak_gain
    >>> pk = peak_gain(0.05, 0.1, -0.125)
    >>> round(float(pk.hinf_norm), 3), round(float(pk.frequency), 3)
    (1.209, 0.168)
    >>> float(peak_gain(0.05, 0.5, -0.125).hinf_norm)          # lambda2 < 0: static gain
    1.0
    """
    b1, b2, b3 = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (beta1, beta2, beta3)))
    k = instability_index(b1, b2, b3)
    stable = (b1 > 0) & (b2 - b3 > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        xstar = np.where(k > 0, b1 * k / (b1 + np.sqrt(b1**2 + b2**2 * np.maximum(k, 0))), 0.0)
        w = np.sqrt(np.maximum(xstar, 0.0))
        peak = np.where(k > 0, gain(b1, b2, b3, w), 1.0)
    peak = np.where(stable, peak, np.nan)
    w = np.where(stable, w, np.nan)
    hinf = np.where(stable, peak, np.inf)

    def out(a):
        return a.item() if a.ndim == 0 else a

    return PeakGain(out(peak), out(w), out(stable), out(hinf), np.stack([b1, b2, b3], axis=-1))


def platoon_gain(beta: ArrayLike, frequency: ArrayLike) -> np.ndarray:
    """``∏_i |G_i(iω)|`` for ``beta`` of shape ``(m, 3)``; vectorised over ``frequency``.

    Parameters
    ----------
    beta : array_like, shape (m, 3)
        ``(β1 [1/s²], β2 [1/s], β3 [1/s])`` of each vehicle.
    frequency : array_like
        Angular frequency ``ω`` [rad/s].

    Returns
    -------
    ndarray
        Product of the gains [-], shaped like ``frequency``.
    """
    beta = np.atleast_2d(np.asarray(beta, dtype=float))
    w = np.asarray(frequency, dtype=float)[..., None]
    with np.errstate(divide="ignore"):
        return np.exp(np.sum(np.log(gain(beta[:, 0], beta[:, 1], beta[:, 2], w)), axis=-1))


@renamed_keywords(wmin="frequency_min", wmax="frequency_max")
def platoon_peak_gain(beta: ArrayLike, *, n_grid: int = 4000, frequency_min: float = 1e-5,
                      frequency_max: float | None = None) -> PeakGain:
    """Peak of ``∏|G_i(iω)|``: a dense log-spaced sweep refined by a bounded local optimiser.

    Parameters
    ----------
    beta : array_like, shape (m, 3)
    n_grid : int
        Points of the log-spaced sweep over ``[frequency_min, frequency_max]`` [rad/s].
    frequency_min : float, default 1e-5
        Lower sweep frequency [rad/s] (``wmin=`` before 0.2, deprecated).
    frequency_max : float, optional
        Upper sweep frequency [rad/s]; default ``10 · max(sqrt(β1), β2 − β3)`` (``wmax=`` before 0.2,
        deprecated).

    Returns
    -------
    PeakGain
        Scalar fields for the platoon ``∏ G_i``.
    """
    beta = np.atleast_2d(np.asarray(beta, dtype=float))
    b1, b2, b3 = beta.T
    stable = bool(np.all((b1 > 0) & (b2 - b3 > 0)))
    if not stable:
        return PeakGain(np.nan, np.nan, False, np.inf, beta)
    if frequency_max is None:
        frequency_max = 10.0 * float(max(np.sqrt(b1).max(), (b2 - b3).max(), 1.0))
    grid = np.geomspace(frequency_min, frequency_max, n_grid)
    logg = np.log(platoon_gain(beta, grid))
    i = int(np.argmax(logg))
    if logg[i] <= 0.0:
        return PeakGain(1.0, 0.0, True, 1.0, beta)
    lo, hi = np.log(grid[max(i - 1, 0)]), np.log(grid[min(i + 1, n_grid - 1)])
    from scipy.optimize import minimize_scalar  # noqa: PLC0415 - loaded on use (startup time)

    res = minimize_scalar(lambda u: -np.log(platoon_gain(beta, np.exp(u))), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-12})
    w = float(np.exp(res.x)) if -res.fun >= logg[i] else float(grid[i])
    peak = float(platoon_gain(beta, w))
    return PeakGain(peak, w, True, peak, beta)


def homogeneous_platoon(beta: Sequence[float], m: int) -> np.ndarray:
    """``beta`` repeated for ``m`` vehicles, shape ``(m, 3)``."""
    return np.tile(np.asarray(beta, dtype=float), (m, 1))
