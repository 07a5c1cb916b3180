"""Attack schedules of the ring simulator: time-varying attack gains (δ, δ1, δ2) of the attacked vehicles.

Owns :class:`AttackSchedule` and its kinds :class:`ConstantSchedule`, :class:`PiecewiseUniformSchedule`,
:class:`CallableSchedule`, and the normalisation of the ``schedule`` argument of
:func:`stabtools.sim.api.simulate`.

May import: ``stabtools.core`` (layer ``sim``; nothing else of ``sim``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from stabtools.core.errors import ParameterError

__all__ = ["AttackSchedule", "ConstantSchedule", "PiecewiseUniformSchedule", "CallableSchedule"]


@dataclass(frozen=True)
class AttackSchedule:
    """Base class: time-varying value of one attack gain of every attacked vehicle.

    A schedule overrides the parameter ``param`` (``"delta"``, ``"delta1"`` or ``"delta2"``) of every vehicle
    whose (attacked) model has it, each step; outside ``[start, stop)`` [s] the gain is 0 (no attack).  Values
    are validated against the parameter's domain when they change (e.g. ``δ1 > −1``).  Use one of the
    subclasses (the base class draws no values).

    Parameters
    ----------
    param : {"delta", "delta1", "delta2"}, default "delta"
        The attack gain overridden: ``δ`` [1/s] of a Type I attack (eq. 2.7), ``δ1`` or ``δ2`` [-] of a Type II
        attack (eq. 2.11).
    start : float, default 0
        Time [s] the attack starts (``≥ 0``).
    stop : float, default inf
        Time [s] the attack stops (``> start``); the gain is 0 from then on.

    Raises
    ------
    ParameterError
        If ``start`` is negative or not finite, or ``stop ≤ start``.
    """

    param: str = "delta"
    start: float = 0.0
    stop: float = math.inf

    def __post_init__(self):
        if not (math.isfinite(self.start) and self.start >= 0):
            raise ParameterError(f"The 'start' parameter of the schedule must be >= 0. Got "
                                 f"{self.start!r} instead.")
        if not self.stop > self.start:
            raise ParameterError(f"The 'stop' parameter of the schedule must be > start = {self.start!r}. "
                                 f"Got {self.stop!r} instead.")

    def active(self, t: float) -> bool:
        """Whether the attack acts at time ``t``.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        bool
            ``start ≤ t < stop``.
        """
        return self.start <= t < self.stop

    def _key(self, t: float, step: int):
        """Values change only when this key changes."""
        return self.active(t)

    def _values(self, t: float, key, shape: tuple[int, int], base: np.ndarray, seed: int) -> np.ndarray:
        raise NotImplementedError


@dataclass(frozen=True)
class ConstantSchedule(AttackSchedule):
    """Constant gain while active.

    Parameters
    ----------
    param, start, stop
        The attack gain and the times [s] it acts, as in :class:`AttackSchedule`.
    value : float, array_like of shape ``(m,)`` or ``(batch, m)``, or None
        Gain (per vehicle index, entries of non-attacked vehicles ignored; [1/s] for ``δ``, [-] for ``δ1``,
        ``δ2``); ``None`` (default) keeps each vehicle's own parameter value (per-vehicle δ from the ring),
        i.e. only ``start``/``stop`` act.

    Raises
    ------
    ParameterError
        As :class:`AttackSchedule`; a ``value`` of another shape is refused when the run starts.

    Examples
    --------
    >>> ConstantSchedule(value=0.1, start=50.0).active(49.9), ConstantSchedule(value=0.1, start=50.0).active(50.0)
    (False, True)
    """

    value: object = None

    def _values(self, t, key, shape, base, seed):
        if not key:
            return np.zeros(shape)
        if self.value is None:
            return base
        return _broadcast_values(self.value, shape, "value")


@dataclass(frozen=True)
class PiecewiseUniformSchedule(AttackSchedule):
    """Bounded, distribution-free gain: piecewise constant, redrawn uniformly in ``[lo, hi]`` every ``hold``
    seconds.

    Segment ``k`` (``start + k·hold ≤ t < start + (k+1)·hold``) draws one value per vehicle index from
    ``numpy.random.default_rng([seed, 1, k])``: shape ``(m,)``, the same for every scenario of a batch
    (common random numbers), or ``(batch, m)`` with ``per_scenario=True``.  ``seed=None`` uses the seed given
    to :func:`simulate`.

    Parameters
    ----------
    param, start, stop
        The attack gain and the times [s] it acts, as in :class:`AttackSchedule`.
    lo, hi : float, default 0
        Bounds of the uniform draw (``lo ≤ hi``, finite), in the unit of ``param``.
    hold : float, default 1
        Seconds [s] each drawn value is held (``> 0``).
    seed : int or None, default None
        Seed of the draws; ``None`` uses the ``seed`` given to :func:`simulate`.
    per_scenario : bool, default False
        Draw a separate value for every scenario of the batch instead of one shared per vehicle index.

    Raises
    ------
    ParameterError
        As :class:`AttackSchedule`, or if ``hi < lo`` or ``hold ≤ 0``.
    """

    lo: float = 0.0
    hi: float = 0.0
    hold: float = 1.0
    seed: int | None = None
    per_scenario: bool = False

    def __post_init__(self):
        super().__post_init__()
        if not (math.isfinite(self.lo) and math.isfinite(self.hi) and self.lo <= self.hi):
            raise ParameterError(f"The 'hi' parameter of the schedule must be >= lo = {self.lo!r}. "
                                 f"Got {self.hi!r} instead.")
        if not (math.isfinite(self.hold) and self.hold > 0):
            raise ParameterError(f"The 'hold' parameter of the schedule must be > 0. Got {self.hold!r} "
                                 f"instead.")

    def _key(self, t, step):
        if not self.active(t):
            return None
        return int(math.floor((t - self.start) / self.hold + 1e-9))

    def _values(self, t, key, shape, base, seed):
        if key is None:
            return np.zeros(shape)
        rng = np.random.default_rng([seed if self.seed is None else self.seed, 1, key])
        if self.per_scenario:
            return rng.uniform(self.lo, self.hi, shape)
        return np.broadcast_to(rng.uniform(self.lo, self.hi, shape[1]), shape)


@dataclass(frozen=True)
class CallableSchedule(AttackSchedule):
    """Gain from a user function ``func(t) -> float | array (m,) | array (batch, m)``, called every step.

    Parameters
    ----------
    param, start, stop
        The attack gain and the times [s] it acts, as in :class:`AttackSchedule`.
    func : callable
        ``func(t)`` with ``t`` the time [s], returning the gain (scalar, per vehicle index ``(m,)`` or per
        scenario and vehicle ``(batch, m)``), in the unit of ``param``; called only while active.

    Raises
    ------
    ParameterError
        As :class:`AttackSchedule`, or if ``func`` is not callable.
    """

    func: Callable | None = None

    def __post_init__(self):
        super().__post_init__()
        if not callable(self.func):
            raise ParameterError(f"The 'func' parameter of the schedule must be callable. Got {self.func!r} "
                                 "instead.")

    def _key(self, t, step):
        return step if self.active(t) else None

    def _values(self, t, key, shape, base, seed):
        if key is None:
            return np.zeros(shape)
        return _broadcast_values(self.func(t), shape, "func(t)")


def _broadcast_values(value, shape, name):
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 1 and arr.shape[0] == shape[1]:
        arr = arr[None, :]
    try:
        return np.broadcast_to(arr, shape)
    except ValueError:
        raise ParameterError(f"The '{name}' of the schedule must be a scalar, shape ({shape[1]},) or "
                             f"{shape}. "
                             f"Got shape {np.shape(value)} instead.") from None


def _schedules(schedule) -> tuple[AttackSchedule, ...]:
    if schedule is None:
        return ()
    if isinstance(schedule, AttackSchedule):
        items = (schedule,)
    elif callable(schedule):
        items = (CallableSchedule(func=schedule),)
    else:
        items = tuple(CallableSchedule(func=s) if callable(s) and not isinstance(s, AttackSchedule) else s
                      for s in schedule)
    for s in items:
        if not isinstance(s, AttackSchedule):
            raise ParameterError(f"The 'schedule' parameter must hold AttackSchedule objects. Got {s!r} "
                                 f"instead.")
    names = [s.param for s in items]
    if len(set(names)) != len(names):
        raise ParameterError(f"The 'schedule' parameter has two schedules for the same gain: {names}")
    return items
