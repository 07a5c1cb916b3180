"""Safety and efficiency metrics of simulated traffic (§5.2): TTC, risk ratio, oscillation, FD.

* Time-to-collision (§5.2): ``TTC_i = s_i / (−Δv_i)`` if ``Δv_i < 0`` else ``∞`` [s].
* Risk ratio (§5.2, Table 2): ``p_r = c_r / c_total × 100 %`` with ``c_r`` the samples whose TTC is strictly
  below the threshold.  For a simulation the samples are every vehicle at every state ``t_n`` with
  ``warmup ≤ t_n ≤ duration`` before any collision of its scenario
  (:class:`~stabtools.sim.results.SimulationStats`);
  with ``followers_only`` only the followers of attacked vehicles count (numerator and denominator).
* Oscillation: speed standard deviation across vehicles over time; amplitude growth along the string.
* Fundamental diagram (§5.2.2): vary the ring length ``L``; density ``ρ = m/L`` [veh/km], mean speed ``v̄``
  over a measurement window, flow ``q = ρ v̄`` [veh/h], capacity ``max q``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from stabtools.core.errors import ParameterError
from stabtools.linear.ring import Ring
from stabtools.sim.api import TTC_THRESHOLDS, InitialCondition, SimulationResult, simulate

__all__ = [
    "TTC_THRESHOLDS",
    "ttc",
    "risk_ratio",
    "speed_std",
    "StringOscillation",
    "oscillation_along_string",
    "GrowthFit",
    "fit_growth_rate",
    "FundamentalDiagram",
    "fundamental_diagram",
]


def ttc(gap, dv) -> np.ndarray:
    """Time-to-collision [s] (§5.2): ``gap / (−dv)`` where ``dv < 0`` (closing in), else ``inf``.

    Parameters
    ----------
    gap : array_like
        Bumper-to-bumper gap ``s_i`` [m].
    dv : array_like
        Relative speed ``Δv_i = v_{i−1} − v_i`` [m/s].

    Returns
    -------
    ndarray
        TTC [s], broadcast shape of ``gap`` and ``dv``; ``inf`` where the follower is not closing in.
    """
    gap = np.asarray(gap, dtype=float)
    dv = np.asarray(dv, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(dv < 0, gap / np.where(dv < 0, -dv, 1.0), np.inf)


def risk_ratio(data, thresholds: Sequence[float] = TTC_THRESHOLDS, *,
               followers_only: bool = False) -> np.ndarray:
    """Ratio of dangerous cases ``p_r`` [%] for each TTC threshold (§5.2, Table 2).

    Parameters
    ----------
    data : SimulationResult or array_like
        A simulation (its streaming TTC counts; result shape ``(batch, K)``), or TTC samples [s] (every entry
        is
        one sample; result shape ``(K,)``).
    thresholds : sequence of float
        For array input only (a simulation carries its own, default Table 2: 1.5 … 4.0 s step 0.5).
    followers_only : bool
        For a simulation: count only followers of attacked vehicles.

    Returns
    -------
    ndarray
        ``p_r`` [%] per threshold: shape ``(batch, K)`` for a simulation, ``(K,)`` for samples.

    Notes
    -----
    A sample counts as dangerous when ``TTC < threshold`` (strictly).  NaN where there are no samples.
    """
    if isinstance(data, SimulationResult):
        return data.risk_ratio(followers_only=followers_only)
    values = np.asarray(data, dtype=float).ravel()
    thr = np.asarray(thresholds, dtype=float)
    if values.size == 0:
        return np.full(thr.shape, np.nan)
    return 100.0 * np.count_nonzero(values[:, None] < thr[None, :], axis=0) / values.size


def speed_std(speed, axis: int = -1) -> np.ndarray:
    """Standard deviation of speeds across vehicles [m/s] (population, ``ddof=0``).

    Parameters
    ----------
    speed : array_like
        Speeds [m/s], vehicles along ``axis`` (e.g. trajectories ``(batch, T, m)``).
    axis : int, default -1
        The vehicle axis.

    Returns
    -------
    ndarray
        The spread [m/s], ``speed``'s shape without ``axis`` (``(batch, T)`` for trajectories).
    """
    return np.std(np.asarray(speed, dtype=float), axis=axis)


@dataclass(frozen=True)
class StringOscillation:
    """Oscillation amplitude per vehicle and its growth along the string.

    Attributes
    ----------
    amplitude : ndarray (..., m)
        Peak-to-peak speed ``max_t v_i − min_t v_i`` in the window [m/s].
    growth_per_vehicle : ndarray (...)
        ``exp(slope)`` of the least-squares line of ``log amplitude`` against the vehicle index (upstream
        order 0, 1, …): > 1 when oscillations grow from vehicle to vehicle.
    """

    amplitude: np.ndarray
    growth_per_vehicle: np.ndarray


def oscillation_along_string(speed, times=None,
                             window: tuple[float, float] | None = None) -> StringOscillation:
    """Amplitude of each vehicle's speed oscillation and its growth along the string.

    Parameters
    ----------
    speed : array_like (..., T, m)
        Speed trajectories [m/s] (e.g. :attr:`SimulationResult.speed`).
    times : array_like (T,), optional
        Times [s]; needed with ``window``.
    window : (float, float), optional
        Inclusive time window [s].

    Returns
    -------
    StringOscillation
        Peak-to-peak amplitude per vehicle [m/s] and the growth factor per vehicle [-].

    Raises
    ------
    ParameterError
        If ``window`` is given without ``times`` or selects no sample.
    """
    v = np.asarray(speed, dtype=float)
    if window is not None:
        if times is None:
            raise ParameterError("The 'times' parameter is needed with 'window'.")
        t = np.asarray(times, dtype=float)
        v = v[..., (t >= window[0]) & (t <= window[1]), :]
    if v.shape[-2] == 0:
        raise ParameterError("The 'window' parameter selects no sample.")
    amp = v.max(axis=-2) - v.min(axis=-2)
    m = amp.shape[-1]
    idx = np.arange(m) - (m - 1) / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.sum(np.log(amp) * idx, axis=-1) / np.sum(idx * idx)
    return StringOscillation(amp, np.exp(slope))


@dataclass(frozen=True)
class GrowthFit:
    """Least-squares fit ``log A(t) ≈ log A0 + rate·t``.

    Attributes
    ----------
    rate : ndarray
        Growth (> 0) or decay (< 0) rate [1/s]; compare with the largest real part of the ring eigenvalues.
    log_amplitude0 : ndarray
        Intercept ``log A0``.
    residual_std : ndarray
        RMS residual of ``log A`` (a linear phase gives small values).
    samples : int
        Points used.
    """

    rate: np.ndarray
    log_amplitude0: np.ndarray
    residual_std: np.ndarray
    samples: int


def fit_growth_rate(times, amplitude, window: tuple[float, float] | None = None) -> GrowthFit:
    """Fit the exponential growth rate of a perturbation amplitude over its linear phase.

    Parameters
    ----------
    times : array_like (T,)
        Times [s] (e.g. :attr:`SimulationStats.times`).
    amplitude : array_like (..., T)
        Positive amplitudes (e.g. :attr:`SimulationStats.amplitude_max` or ``speed_std``) [m/s].
    window : (float, float), optional
        Inclusive time window of the linear phase [s]: after the initial transient has settled onto the
        least stable mode, before nonlinear saturation (default: all samples).

    Returns
    -------
    GrowthFit
        Rate [1/s], intercept ``log A0``, RMS residual of ``log A`` and the number of samples, vectorised over
        the leading axes of ``amplitude``.

    Raises
    ------
    ParameterError
        Fewer than 2 samples in the window, or a non-positive / non-finite amplitude in it.
    """
    t = np.asarray(times, dtype=float)
    a = np.asarray(amplitude, dtype=float)
    sel = np.ones(t.shape, dtype=bool) if window is None else (t >= window[0]) & (t <= window[1])
    if np.count_nonzero(sel) < 2:
        raise ParameterError(f"The 'window' parameter must contain at least 2 samples. Got {window!r} "
                             f"instead.")
    t, a = t[sel], a[..., sel]
    if np.any(~np.isfinite(a)) or np.any(a <= 0):
        raise ParameterError("The 'amplitude' parameter must be positive and finite in the window.")
    y = np.log(a)
    tc = t - t.mean()
    rate = np.sum(y * tc, axis=-1) / np.sum(tc * tc)
    icpt = y.mean(axis=-1) - rate * t.mean()
    resid = y - (icpt[..., None] + rate[..., None] * t)
    return GrowthFit(rate, icpt, np.sqrt(np.mean(resid * resid, axis=-1)), int(t.size))


@dataclass(frozen=True)
class FundamentalDiagram:
    """Flow–density points of ``n_settings`` ring settings at ``n_lengths`` ring lengths (§5.2.2, Figs 6, 8).

    Attributes
    ----------
    lengths : ndarray (n_lengths,)
        Ring lengths [m].
    density : ndarray (n_lengths,)
        ``ρ = m / L`` [veh/km].
    mean_speed : ndarray (n_settings, n_lengths)
        Mean speed over vehicles and the measurement window [m/s].
    flow : ndarray (n_settings, n_lengths)
        ``q = ρ v̄`` [veh/h].
    collided : ndarray (n_settings, n_lengths) of bool
        Runs that ended in a collision (their mean speed covers the states before it).
    capacity : ndarray (n_settings,)
        ``max q`` over the non-collided points [veh/h] (NaN if none).
    critical_density : ndarray (n_settings,)
        Density at the capacity [veh/km].
    measure_window : (float, float)
        [s].
    labels : tuple of str
        One per setting.
    result : SimulationResult or None
        The underlying simulation (``keep_result=True``).
    """

    lengths: np.ndarray
    density: np.ndarray
    mean_speed: np.ndarray
    flow: np.ndarray
    collided: np.ndarray
    capacity: np.ndarray
    critical_density: np.ndarray
    measure_window: tuple[float, float]
    labels: tuple[str, ...]
    result: SimulationResult | None = None


def _settings(rings_or_factory) -> list:
    if isinstance(rings_or_factory, Ring) or callable(rings_or_factory):
        return [rings_or_factory]
    items = list(rings_or_factory)
    if not items or not all(isinstance(x, Ring) or callable(x) for x in items):
        raise ParameterError("The 'rings_or_factory' parameter must be a Ring, a callable length -> "
                             "Ring, or a "
                             "sequence of them.")
    return items


def _ring_at(setting, length: float) -> Ring:
    if isinstance(setting, Ring):
        return Ring(setting.vehicles, float(length))
    ring = setting(float(length))
    if not isinstance(ring, Ring):
        raise ParameterError(f"The ring factory must return a Ring. Got {type(ring).__name__} instead.")
    return ring


def fundamental_diagram(
    rings_or_factory: Ring | Callable[[float], Ring] | Sequence[Ring | Callable[[float], Ring]],
    lengths: Sequence[float],
    *,
    duration: float = 3000.0,
    dt: float = 0.1,
    warmup: float | None = None,
    measure: tuple[float, float] | None = None,
    initial: InitialCondition = InitialCondition(),
    labels: Sequence[str] | None = None,
    keep_result: bool = False,
    **simulate_kwargs,
) -> FundamentalDiagram:
    """Fundamental diagram by varying the ring length, all settings × lengths simulated as ONE batch.

    Parameters
    ----------
    rings_or_factory : Ring, callable, or sequence of them
        Each setting (e.g. one attack value) is a template ring (its vehicles are placed on each length) or a
        factory ``length -> Ring``.
    lengths : sequence of float
        Ring lengths [m].
    duration, dt : float
        Horizon and step [s] (the paper states neither; default 3000 s, 0.1 s).
    warmup : float, optional
        Default ``duration / 2``.
    measure : (float, float), optional
        Mean-speed window [s]; default ``(warmup, duration)``.
    initial : InitialCondition
        Default: uniform gaps at the equilibrium speed.
    labels : sequence of str, optional
        One per setting (default ``"setting k"``).
    keep_result : bool
        Keep the underlying :class:`SimulationResult` (its statistics) in the output.
    **simulate_kwargs
        Passed to :func:`stabtools.sim.api.simulate` (``scheme``, ``v_max``, ``schedule``, ``seed``, …).
        Trajectories and decimated statistics are off unless given (memory stays ``O(batch × m)``).

    Returns
    -------
    FundamentalDiagram
        Density [veh/km], mean speed [m/s], flow [veh/h], collisions, capacity and critical density per
        setting.

    Raises
    ------
    ParameterError
        For an invalid setting or non-positive lengths.
    """
    settings = _settings(rings_or_factory)
    lengths = np.asarray(lengths, dtype=float)
    if lengths.ndim != 1 or lengths.size == 0 or np.any(~np.isfinite(lengths)) or np.any(lengths <= 0):
        raise ParameterError(f"The 'lengths' parameter must be positive ring lengths [m]. Got "
                             f"{lengths!r} instead.")
    rings = [_ring_at(st, L) for st in settings for L in lengths]
    m = rings[0].size
    warmup = 0.5 * duration if warmup is None else warmup
    simulate_kwargs.setdefault("stats_every", None)
    res = simulate(rings, duration=duration, dt=dt, warmup=warmup, measure=measure, initial=initial,
                   **simulate_kwargs)
    shape = (len(settings), lengths.size)
    density = m / lengths * 1000.0
    vbar = res.stats.mean_speed.reshape(shape)
    flow = density[None, :] * vbar * 3.6  # veh/km × m/s × 3.6 = veh/h
    collided = res.collided.reshape(shape)
    usable = np.where(collided | ~np.isfinite(flow), -np.inf, flow)
    best = np.argmax(usable, axis=1)
    has = np.isfinite(usable[np.arange(shape[0]), best])
    capacity = np.where(has, flow[np.arange(shape[0]), best], np.nan)
    crit = np.where(has, density[best], np.nan)
    if labels is None:
        labels = tuple(f"setting {k}" for k in range(len(settings)))
    return FundamentalDiagram(lengths, density, vbar, flow, collided, capacity, crit,
                              res.stats.measure_window, tuple(labels), res if keep_result else None)
