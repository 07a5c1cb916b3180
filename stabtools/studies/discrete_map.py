"""The linearised discrete map a ring simulation advances: ``x_{n+1} = M x_n`` and its per-second rates.

Forward Euler has ``M = I + dt J`` (eigenvalues ``1 + dt λ``); the ballistic update adds ``dt²/2 · E J`` with ``E``
the rows that integrate the speeds into the gaps.  Each map's rate is ``max ln|μ| / dt`` [1/s] over the
eigenvalues ``μ`` of ``M`` (neutral mode removed).  Used by :mod:`stabtools.studies.validation` to predict what the
simulator (not the ODE) does; ``J`` is :func:`stabtools.linear.ring.ring_jacobian` (§3.1 of the seed paper).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.linalg import eigvals, null_space

from stabtools.core.errors import ParameterError
from stabtools.linear.ring import ring_jacobian
from stabtools.sim.api import SCHEMES

__all__ = ["one_step_matrix", "discrete_rates", "map_amplitude"]


def one_step_matrix(beta: np.ndarray, dt: float, scheme: str = "euler") -> np.ndarray:
    """The linearised one-step map ``M`` (``2m × 2m``, state ``(δs, δv)``) of the simulator's scheme.

    ``"euler"``: ``M = I + dt J``.  ``"ballistic"``: ``δv' = δv + dt δa`` and ``δs' = δs + dt D δv +
    dt²/2 · D δa`` (``D``: the ``ṡ = Δv`` rows of ``J``, ``δa`` the speed rows of ``J x``), i.e.
    ``M = I + dt J + dt²/2 · E J`` with ``E J`` holding ``D`` times the speed rows of ``J`` in the gap rows.
    Speed clamping is ignored (it does not act near a positive-speed equilibrium).

    Parameters
    ----------
    beta : ndarray (m, 3)
        Per-vehicle partial derivatives ``(β1, β2, β3)`` (eq. 3.1) at the ring equilibrium [1/s², 1/s, 1/s].
    dt : float
        Step [s].
    scheme : {"euler", "ballistic"}, default "euler"
        The simulator's update.

    Returns
    -------
    ndarray (2m, 2m)
        ``M``, acting on ``(δs_0 … δs_{m−1}, δv_0 … δv_{m−1})`` [m, m/s].

    Raises
    ------
    ParameterError
        For an unknown scheme or a non-positive ``dt``.
    """
    if scheme not in SCHEMES:
        raise ParameterError(f"unknown scheme '{scheme}'; choose from {', '.join(SCHEMES)}")
    if not (math.isfinite(dt) and dt > 0):
        raise ParameterError(f"The 'dt' parameter must be > 0. Got {dt!r} instead.")
    jac = ring_jacobian(beta)
    m = jac.shape[0] // 2
    step = np.eye(2 * m) + dt * jac
    if scheme == "ballistic":
        ej = np.zeros_like(jac)
        ej[:m] = jac[:m, m:] @ jac[m:]
        step += 0.5 * dt * dt * ej
    return step


def discrete_rates(beta: np.ndarray, dt: float, scheme: str = "euler") -> np.ndarray:
    """Per-second growth rates ``ln|μ_j| / dt`` [1/s] of the linearised one-step map of a ring.

    Parameters
    ----------
    beta : ndarray (m, 3)
        Per-vehicle ``(β1, β2, β3)`` (eq. 3.1) at the ring equilibrium.
    dt : float
        Step [s].
    scheme : {"euler", "ballistic"}, default "euler"
        See :func:`one_step_matrix`.

    Returns
    -------
    ndarray (2m − 1,)
        Sorted decreasing; the neutral mode (``Σ δs_i``) is removed by restricting ``M`` to the invariant
        subspace ``Σ δs_i = 0`` (both schemes conserve ``Σ s_i``).  For Euler this equals
        ``ln|1 + dt λ| / dt`` over the ring eigenvalues ``λ``.

    Raises
    ------
    ParameterError
        For an unknown scheme or a non-positive ``dt``.
    """
    step = one_step_matrix(beta, dt, scheme)
    m = step.shape[0] // 2
    w = np.zeros((1, 2 * m))
    w[0, :m] = 1.0
    q = null_space(w)
    mu = eigvals(q.T @ step @ q)
    with np.errstate(divide="ignore"):
        rates = np.log(np.abs(mu)) / dt
    return np.sort(rates)[::-1]


def map_amplitude(step: np.ndarray, x0: np.ndarray, steps: Sequence[int]) -> np.ndarray:
    """Iterate ``x_{k+1} = M x_k`` and return the RMS speed deviation ``sqrt(mean_i (δv_i − mean δv)²)``.

    Between two samples ``g`` steps apart the ``g`` one-step maps are applied as their product ``M^g`` (the
    same map; only the rounding order differs).  The same amplitude the simulation's
    :attr:`SimulationStats.speed_std` measures, on the linearised map's trajectory: the reference that
    measures the growth-rate fit's own bias.

    Parameters
    ----------
    step : ndarray (2m, 2m) or (n, 2m, 2m)
        One-step map(s) ``M`` (:func:`one_step_matrix`).
    x0 : ndarray (2m,) or (n, 2m)
        Initial deviation ``(δs, δv)`` from the equilibrium [m, m/s].
    steps : sequence of int
        Non-decreasing step indices ``k`` at which to sample (``t_k = k·dt``).

    Returns
    -------
    ndarray (len(steps),) or (n, len(steps))
        The amplitude [m/s] at each sampled step.

    Raises
    ------
    ParameterError
        For mismatched shapes or negative / decreasing ``steps``.
    """
    step = np.asarray(step, dtype=float)
    x = np.array(x0, dtype=float)
    single = step.ndim == 2
    if single:
        step, x = step[None], x[None]
    if step.ndim != 3 or step.shape[1] != step.shape[2] or x.shape != step.shape[:2] or step.shape[1] % 2:
        raise ParameterError(f"The 'x0' parameter must have shape {step.shape[:2]} to match 'step'. Got "
                             f"{x.shape} instead.")
    k = np.asarray(steps, dtype=int)
    if k.ndim != 1 or (k.size and (k[0] < 0 or np.any(np.diff(k) < 0))):
        raise ParameterError("The 'steps' parameter must be non-negative and non-decreasing.")
    m = step.shape[1] // 2
    out = np.empty((step.shape[0], k.size))
    powers: dict[int, np.ndarray] = {}
    n = 0
    for j, target in enumerate(k):
        gap = int(target - n)
        if gap:  # the product of ``gap`` one-step maps, formed once per distinct gap
            if gap not in powers:
                powers[gap] = np.linalg.matrix_power(step, gap)
            x = np.matmul(powers[gap], x[:, :, None])[:, :, 0]
            n = int(target)
        dv = x[:, m:] - x[:, m:].mean(axis=1, keepdims=True)
        out[:, j] = np.sqrt(np.mean(dv * dv, axis=1))
    return out[0] if single else out
