"""Results of the ring simulator: :class:`Collision`, :class:`SimulationStats`, :class:`SimulationResult`.

Plain frozen records (what a run returns); they compute only small derived views (``risk_ratio``,
``summary``) and, like every result a user receives, offer ``to_dict()`` (strict JSON), ``_repr_html_`` (a
notebook table) and ``.plot(ax=None)`` (matplotlib axes, drawn by :mod:`stabtools.plotting.simulation`, imported
only when a figure is asked for).

May import: ``stabtools.core``, ``stabtools.linear`` (for :class:`~stabtools.linear.ring.Ring`), and of ``sim``
only :mod:`~stabtools.sim.energy` (for :class:`~stabtools.sim.energy.EnergyResult`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stabtools.core.display import html_table
from stabtools.core.errors import ParameterError
from stabtools.core.jsonio import jsonable, with_reasons
from stabtools.linear.ring import ATTACKED, Ring
from stabtools.sim.energy import EnergyResult

__all__ = ["Collision", "SimulationStats", "SimulationResult"]


@dataclass(frozen=True)
class Collision:
    """A gap ``≤ 0`` (vehicle ``follower`` reached vehicle ``leader = follower − 1`` on its ring).

    Parameters
    ----------
    scenario : int
        Index of the ring in the batch.
    time : float
        Time [s] of the state in which the gap was first ``≤ 0``.
    follower : int
        Index of the colliding (following) vehicle.
    leader : int
        Index of the vehicle it hit (``follower − 1``, modulo the ring size).
    gap : float
        The gap [m] in that state (``≤ 0``: the overlap, negated).
    """

    scenario: int
    time: float
    follower: int
    leader: int
    gap: float

    def to_dict(self) -> dict:
        """Strict-JSON-ready dict of the collision.

        Returns
        -------
        dict
            ``{"scenario", "time" [s], "follower", "leader", "gap" [m]}``.
        """
        return jsonable({"scenario": self.scenario, "time": self.time, "follower": self.follower,
                         "leader": self.leader, "gap": self.gap})

    def _repr_html_(self) -> str:
        rows = [("scenario", self.scenario), ("time [s]", self.time), ("follower", self.follower),
                ("leader", self.leader), ("gap [m]", self.gap)]
        return html_table(f"collision: vehicle {self.follower} hit vehicle {self.leader}", rows)

    def plot(self, ax=None, *, result: SimulationResult | None = None):
        """Mark the collision: on its run's space-time diagram, or as a point (time, vehicle index).

        Drawn by :func:`stabtools.plotting.simulation.space_time_plot` (with ``result``) or
        :func:`~stabtools.plotting.simulation.collision_plot`.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw on (default: a new figure).
        result : SimulationResult, optional
            The run the collision belongs to, recorded with trajectories (``simulate(..., record_every=...)``):
            its scenario's space-time diagram is drawn with the collision marked.

        Returns
        -------
        matplotlib.axes.Axes
            The axes holding the collision marker (a black cross on the space-time diagram with ``result``).

        Raises
        ------
        ParameterError
            If ``result`` holds no trajectories or has no scenario ``self.scenario``.
        """
        from stabtools.plotting.simulation import collision_plot

        if result is not None:
            if not 0 <= self.scenario < result.batch:
                raise ParameterError(f"The 'result' parameter has {result.batch} scenario(s); the collision "
                                     f"belongs to scenario {self.scenario}.")
            return result.plot(ax, scenario=self.scenario, view="space-time")
        fig = collision_plot([self], ax=ax)
        return ax if ax is not None else fig.axes[0]


@dataclass(frozen=True)
class SimulationStats:
    """Summary statistics accumulated during the run (memory ``O(batch × m)`` plus decimated series).

    Counted samples: every vehicle at every state ``t_n = n·dt`` with ``warmup ≤ t_n ≤ duration`` (including
    the final state) of a scenario that has not collided; the state in which a collision is detected and all
    later states are not counted (collisions are reported separately).

    Attributes
    ----------
    ttc_thresholds : ndarray (K,)
        TTC thresholds [s] (default Table 2: 1.5 … 4.0 step 0.5).
    ttc_below : ndarray (batch, K) of int
        Counted vehicle-steps with ``TTC < threshold`` (TTC of §5.2, strictly below).
    samples : ndarray (batch,) of int
        Counted vehicle-steps.
    ttc_below_followers, samples_followers : ndarray
        The same restricted to followers of attacked vehicles (vehicle ``i`` whose leader ``i − 1`` has an
        attacked model).
    min_gap : ndarray (batch,)
        Smallest gap [m] over all states up to and including the collision state.
    times : ndarray (T,)
        Times [s] of the decimated series (every ``stats_every`` s).
    speed_std : ndarray (batch, T)
        Standard deviation of the speeds across vehicles (population, ``ddof=0``) [m/s]; NaN after a
        collision.
        It is also the RMS perturbation amplitude ``sqrt(mean (v_i − v̄)²)`` (:attr:`amplitude_rms`).
    amplitude_max : ndarray (batch, T)
        ``max_i |v_i − v̄|`` [m/s].
    mean_speed : ndarray (batch,)
        Mean speed over all vehicles and states in the measurement window [m/s] (NaN without samples).
    window_samples : ndarray (batch,) of int
        States counted in the window (each covering all ``m`` vehicles).
    measure_window : tuple of float
        ``(t0, t1)`` [s], inclusive.
    speed_clamped, accel_clamped : ndarray (batch,) of int
        Vehicle-steps whose new speed was clamped to ``[0, v_max]`` / whose acceleration was clamped to the
        bounds.
    """

    ttc_thresholds: np.ndarray
    ttc_below: np.ndarray
    samples: np.ndarray
    ttc_below_followers: np.ndarray
    samples_followers: np.ndarray
    min_gap: np.ndarray
    times: np.ndarray
    speed_std: np.ndarray
    amplitude_max: np.ndarray
    mean_speed: np.ndarray
    window_samples: np.ndarray
    measure_window: tuple[float, float]
    speed_clamped: np.ndarray
    accel_clamped: np.ndarray

    @property
    def amplitude_rms(self) -> np.ndarray:
        """RMS of ``v_i − v̄`` across vehicles [m/s] (identical to :attr:`speed_std`)."""
        return self.speed_std


@dataclass(frozen=True)
class SimulationResult:
    """Output of :func:`simulate` for a batch of ``batch`` rings of ``m`` vehicles.

    Attributes
    ----------
    rings : tuple of Ring
    dt, duration : float
        Time step and horizon [s]; ``n_steps = duration/dt``.
    n_steps : int
        Number of time steps.
    scheme : str
    v_max : float
        Speed limit [m/s].
    accel_bounds : tuple or None
        ``(a_min, a_max)`` [m/s²].
    warmup : float
        States before ``warmup`` [s] were not TTC samples.
    seed : int
        Seed of the run's random choices.
    times : ndarray (T,) or None
        Times [s] of the recorded trajectories (every ``record_every`` s), or None when not recorded.
    position, speed, gap, acceleration : ndarray (batch, T, m) or None
        Unwrapped positions [m], speeds [m/s], gaps [m], accelerations [m/s²].  After a collision the
        scenario's frozen state is repeated (acceleration 0).
    final_position, final_speed : ndarray (batch, m)
        State at ``duration`` (or the frozen collision state).
    collided : ndarray (batch,) of bool
    collision_time : ndarray (batch,)
        [s]; NaN without collision.
    collisions : tuple of Collision
        Every pair with gap ``≤ 0`` at the step its scenario collided.
    stats : SimulationStats
    dt_bound : ndarray (batch,)
        Forward-Euler ``dt`` bound [s] of each ring's linearisation (NaN where not checked).
    engine : {"numpy", "c", "numba"}
        The engine that ran.
    engine_note : str
        Why the engine that ran is not the preferred one (e.g. why ``engine="auto"`` ran numpy, or numba
        instead of the C kernel); empty when it ran the preferred kernel or numpy was asked for.
    energy : EnergyResult or None
        Energy or fuel accumulated inside the time loop (``simulate(..., energy=...)``): arrays
        ``(batch, m)`` of per-vehicle totals (fuel [L] or battery energy [J]), distance [m] and time [s]
        over the measurement window; ``None`` without energy accounting.  See :meth:`energy_summary` and
        :meth:`energy_change`.
    """

    rings: tuple[Ring, ...]
    dt: float
    duration: float
    n_steps: int
    scheme: str
    v_max: float
    accel_bounds: tuple[float, float] | None
    warmup: float
    seed: int
    times: np.ndarray | None
    position: np.ndarray | None
    speed: np.ndarray | None
    gap: np.ndarray | None
    acceleration: np.ndarray | None
    final_position: np.ndarray
    final_speed: np.ndarray
    collided: np.ndarray
    collision_time: np.ndarray
    collisions: tuple[Collision, ...]
    stats: SimulationStats
    dt_bound: np.ndarray = field(default_factory=lambda: np.array([]))
    engine: str = "numpy"
    engine_note: str = ""
    energy: EnergyResult | None = None

    @property
    def batch(self) -> int:
        return len(self.rings)

    @property
    def n_vehicles(self) -> int:
        return self.rings[0].size

    @property
    def labels(self) -> tuple[tuple[str, ...], ...]:
        return tuple(r.labels for r in self.rings)

    @property
    def vehicle_steps(self) -> int:
        """``batch × m × n_steps``: the work done (for throughput figures)."""
        return self.batch * self.n_vehicles * self.n_steps

    def risk_ratio(self, *, followers_only: bool = False) -> np.ndarray:
        """``p_r`` per scenario and threshold (§5.2, Table 2); see :func:`~stabtools.sim.metrics.risk_ratio`.

        Parameters
        ----------
        followers_only : bool
            Count only the followers of attacked vehicles.

        Returns
        -------
        numpy.ndarray, shape (batch, K)
            Share of counted vehicle-steps with TTC below each threshold (NaN without samples). [%]
        """
        st = self.stats
        if followers_only:
            below, n = st.ttc_below_followers, st.samples_followers
        else:
            below, n = st.ttc_below, st.samples
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(n[:, None] > 0, 100.0 * below / np.maximum(n, 1)[:, None], np.nan)

    def _energy(self) -> EnergyResult:
        if self.energy is None:
            raise ParameterError("this result has no energy figures; run simulate(..., energy='vt-cpem') "
                                 "or energy='vt-cpfm'")
        return self.energy

    def energy_of(self, scenario: int = 0) -> EnergyResult:
        """The :class:`~stabtools.sim.energy.EnergyResult` of one scenario (arrays of shape ``(m,)``).

        Parameters
        ----------
        scenario : int
            Index of the ring in the batch.

        Returns
        -------
        EnergyResult
            Per-vehicle fuel [L] or energy [J], distance [m] and time [s] of that ring.

        Raises
        ------
        ParameterError
            If the run had no energy accounting.
        """
        e = self._energy()
        b = int(scenario)
        return EnergyResult(e.model, e.quantity, e.unit, e.total[b].copy(), e.distance[b].copy(),
                            e.time[b].copy())

    def energy_summary(self, scenario: int = 0) -> dict:
        """JSON-ready energy figures of one scenario: the whole ring and each vehicle class.

        Parameters
        ----------
        scenario : int
            Index of the ring in the batch.

        Returns
        -------
        dict
            ``{"model", "quantity", "unit", "per_100km_unit", "ring": {...}, "classes": {label: {...}}}``;
            each entry holds ``total`` (in ``unit``: L or J), ``distance`` [m], ``time`` [s, summed over its
            vehicles], ``per_100km`` (L/100 km or kWh/100 km: the entry's total over its distance) and
            ``vehicles``.  Class labels are those of :attr:`Ring.labels` (``"HDV"``, ``"ACC"``,
            ``"attacked ACC"``).

        Raises
        ------
        ParameterError
            If the run had no energy accounting.
        """
        e = self.energy_of(scenario)
        out = e.as_dict(np.array(self.rings[scenario].labels))
        return {"model": out["model"], "quantity": out["quantity"], "unit": out["unit"],
                "per_100km_unit": out["per_100km_unit"], "ring": out["all"], "classes": out["by_label"]}

    def energy_change(self, reference: SimulationResult, scenario: int = 0, reference_scenario: int = 0) -> dict:
        """Relative change of consumption per distance against a reference run (e.g. the unattacked ring).

        Parameters
        ----------
        reference : SimulationResult
            The reference run (same energy model; may be this result, another scenario of the batch).
        scenario : int
            Scenario of this result.
        reference_scenario : int
            Scenario of ``reference``.

        Returns
        -------
        dict
            ``{"ring": r, label: r, ...}`` with ``r = per_100km / per_100km_ref - 1`` (0.05: 5 % more per
            km) for the whole ring and every vehicle class present in both rings (an ``"attacked ACC"`` class
            is compared with the same vehicle slots of the reference when the reference has no attacked vehicles
            and the same size, i.e. the attacked ACCs with themselves unattacked, the other ACCs with
            themselves). []

        Raises
        ------
        ParameterError
            If either run had no energy accounting or the models differ.
        """
        mine, ref = self.energy_of(scenario), reference.energy_of(reference_scenario)
        out = mine.relative_change(ref)
        labels = np.array(self.rings[scenario].labels)
        ref_labels = np.array(reference.rings[reference_scenario].labels)
        if ATTACKED in labels and ATTACKED not in ref_labels and ref_labels.shape == labels.shape:
            # the attacked vehicles' unattacked counterparts: the same slots of the reference ring
            ref_labels = np.where(labels == ATTACKED, ATTACKED, ref_labels)
        classes = mine.relative_change(ref, labels, ref_labels)
        return {"ring": out["all"], **classes}

    def _repr_markdown_(self) -> str:
        rows = []
        for b in range(self.batch):
            s = self.summary(b)
            outcome = f"collision at {s['collision_time']:.1f} s" if s["collided"] else "no collision"
            rows.append(f"| {b} | {s['length']:g} | {outcome} | {s['min_gap']:.3g} | {s['mean_speed']:.4g} | "
                        f"{s['max_speed_std']:.3g} |")
        return (f"**Simulation** of {self.batch} ring(s) of {self.n_vehicles} vehicles, {self.duration:g} s, "
                f"dt = {self.dt:g} s ({self.scheme})\n\n"
                "| scenario | L [m] | outcome | min gap [m] | mean speed [m/s] | max speed std [m/s] |\n"
                "|---|---|---|---|---|---|\n" + "\n".join(rows) + "\n")

    def summary(self, scenario: int = 0) -> dict:
        """JSON-ready summary of one scenario.

        Parameters
        ----------
        scenario : int
            Index of the ring in the batch.

        Returns
        -------
        dict
            Ring size and length [m], settings, collisions, min gap [m], mean speed [m/s], speed statistics
            [m/s], TTC risk ratios [%], clamp counts and, with energy accounting, ``"energy"``
            (:meth:`energy_summary`).
        """
        st = self.stats
        b = scenario
        ring = self.rings[b]
        cols = [c.to_dict() for c in self.collisions if c.scenario == b]
        return {
            "vehicles": ring.size,
            "length": ring.length,
            "duration": self.duration,
            "dt": self.dt,
            "scheme": self.scheme,
            "steps": self.n_steps,
            "v_max": self.v_max,
            "collided": bool(self.collided[b]),
            "collision_time": float(self.collision_time[b]) if self.collided[b] else None,
            "collisions": cols,
            "min_gap": float(st.min_gap[b]),
            "mean_speed": float(st.mean_speed[b]),
            "measure_window": list(st.measure_window),
            "final_speed_std": float(np.std(self.final_speed[b])),
            "max_speed_std": float(np.nanmax(st.speed_std[b])) if st.speed_std.shape[1] else float("nan"),
            "samples": int(st.samples[b]),
            "ttc_thresholds": [float(x) for x in st.ttc_thresholds],
            "risk_ratio_percent": [float(x) for x in self.risk_ratio()[b]],
            "risk_ratio_followers_percent": [float(x) for x in self.risk_ratio(followers_only=True)[b]],
            "speed_clamped": int(st.speed_clamped[b]),
            "accel_clamped": int(st.accel_clamped[b]),
            "euler_dt_bound": float(self.dt_bound[b]) if self.dt_bound.size else None,
            **({} if self.energy is None else {"energy": self.energy_summary(b)}),
        }

    def to_dict(self, *, arrays: bool = False) -> dict:
        """Strict-JSON-ready dict of the run: settings, one :meth:`summary` per scenario, collisions, array shapes.

        Without ``arrays`` the document stays small whatever the run's size (``O(batch × K)``: no per-step or
        per-vehicle series); the large arrays are described by their shapes only.  ``arrays=True`` adds them
        in full as nested lists (memory and text ``O(batch × T × m)``: use it for small runs, or write the
        trajectories with ``stabtools simulate --npz`` instead).

        Parameters
        ----------
        arrays : bool, default False
            Include the arrays: ``"arrays": {"labels", "final_position" [m], "final_speed" [m/s],
            "dt_bound" [s], "stats": {"times" [s], "speed_std" [m/s], "amplitude_max" [m/s]}}`` and, when
            recorded, ``"times" [s], "position" [m], "speed" [m/s], "gap" [m], "acceleration" [m/s²]`` of
            shape ``(batch, T, m)``.

        Returns
        -------
        dict
            ``batch, vehicles, dt [s], duration [s], steps, scheme, v_max [m/s], accel_bounds [m/s²], warmup [s],
            seed, engine, engine_note``, ``scenarios`` (one :meth:`summary` each, plus ``classes``: vehicles
            per class), ``collisions`` (:meth:`Collision.to_dict`), ``shapes`` (of every array, ``None`` for a
            series not recorded) and, with ``arrays``, ``arrays``.  Non-finite numbers are ``None``; an undefined
            summary value has a ``<key>_reason`` sibling (e.g. ``"mean_speed_reason"``).
        """
        scenarios = []
        for b in range(self.batch):
            labels = self.rings[b].labels
            entry = with_reasons(
                self.summary(b),
                collision_time="no collision",
                mean_speed="no counted state in the measurement window",
                max_speed_std="no decimated statistics (stats_every=None) or none before the collision",
                risk_ratio_percent="no counted vehicle-step",
                risk_ratio_followers_percent="no follower of an attacked vehicle was counted",
                euler_dt_bound="the dt bound was not checked (check_dt=False)")
            entry["classes"] = {k: labels.count(k) for k in dict.fromkeys(labels)}
            scenarios.append(entry)
        st = self.stats
        named = {"position": self.position, "speed": self.speed, "gap": self.gap, "acceleration": self.acceleration,
                 "final_position": self.final_position, "final_speed": self.final_speed,
                 "stats_speed_std": st.speed_std, "stats_amplitude_max": st.amplitude_max}
        out = {"batch": self.batch, "vehicles": self.n_vehicles, "dt": self.dt, "duration": self.duration,
               "steps": self.n_steps, "scheme": self.scheme, "v_max": self.v_max, "accel_bounds": self.accel_bounds,
               "warmup": self.warmup, "seed": self.seed, "engine": self.engine, "engine_note": self.engine_note,
               "scenarios": scenarios, "collisions": [c.to_dict() for c in self.collisions],
               "shapes": {k: None if v is None else list(np.shape(v)) for k, v in named.items()}}
        if arrays:
            data = {"labels": [list(r.labels) for r in self.rings], "final_position": self.final_position,
                    "final_speed": self.final_speed, "dt_bound": self.dt_bound,
                    "stats": {"times": st.times, "speed_std": st.speed_std, "amplitude_max": st.amplitude_max}}
            if self.times is not None:
                data.update(times=self.times, position=self.position, speed=self.speed, gap=self.gap,
                            acceleration=self.acceleration)
            out["arrays"] = data
        return jsonable(out)

    def _repr_html_(self) -> str:
        st = self.stats
        rows = [("rings × vehicles", f"{self.batch} × {self.n_vehicles}"),
                ("ring length [m]", [r.length for r in self.rings]),
                ("duration [s]", self.duration), ("dt [s]", self.dt), ("scheme", self.scheme),
                ("engine", self.engine), ("collided", self.collided),
                ("min gap [m]", st.min_gap), ("mean speed [m/s]", st.mean_speed)]
        if st.speed_std.shape[1]:
            with np.errstate(invalid="ignore"):
                peak = [float(np.nanmax(row)) if np.any(np.isfinite(row)) else None for row in st.speed_std]
            rows.append(("max speed std [m/s]", peak))
        rows += [(f"p_r TTC < {thr:g} s [%]", p) for thr, p in zip(st.ttc_thresholds, self.risk_ratio().T,
                                                                  strict=True)]
        rows.append(("trajectories", "recorded" if self.times is not None else "not recorded"))
        return html_table(f"simulation of {self.batch} ring(s), {self.duration:g} s", rows)

    def plot(self, ax=None, *, scenario: int = 0, view: str = "auto"):
        """A figure of one scenario: its space-time diagram (Figs 6, 8) or its speed standard deviation.

        Drawn by :func:`stabtools.plotting.simulation.space_time_plot` or
        :func:`~stabtools.plotting.simulation.speed_std_plot`.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw on (default: a new figure).
        scenario : int, default 0
            Ring of the batch to draw.
        view : {"auto", "space-time", "trajectories", "speed-std"}, default "auto"
            ``"space-time"``: the speed-coloured image over (time, position on the ring), attacked ACCs' paths
            dashed; ``"trajectories"``: the same axes with one line per vehicle (both need trajectories,
            ``simulate(..., record_every=...)``); ``"speed-std"``: standard deviation of the speeds across
            vehicles [m/s] against time (needs ``stats_every``); ``"auto"``: the space-time image when
            trajectories were recorded, else the speed standard deviation.

        Returns
        -------
        matplotlib.axes.Axes
            The axes holding the chosen view of scenario ``scenario``.

        Raises
        ------
        ParameterError
            If ``view`` or ``scenario`` is unknown, or the run did not record what the view needs.

        Examples
        --------
        >>> from stabtools import mixed_ring, simulate
        >>> res = simulate(mixed_ring(10, 400.0, acc_every=5), duration=20.0, record_every=1.0)
        >>> res.plot().get_xlabel()
        'time [s]'
        """
        from stabtools.plotting.simulation import space_time_plot, speed_std_plot

        views = ("auto", "space-time", "trajectories", "speed-std")
        if view not in views:
            raise ParameterError(f"The 'view' parameter must be one of {', '.join(map(repr, views))}. "
                                 f"Got {view!r} instead.")
        if not 0 <= int(scenario) < self.batch:
            raise ParameterError(f"The 'scenario' parameter must be in [0, {self.batch - 1}]. Got {scenario!r} "
                                 "instead.")
        if view == "auto":
            view = "space-time" if self.times is not None else "speed-std"
        if view in ("space-time", "trajectories"):
            if self.times is None:
                raise ParameterError(f"The 'view' parameter {view!r} needs trajectories; simulate with "
                                     "record_every=...")
            fig = space_time_plot(self, scenario=int(scenario), ax=ax,
                                  style="speed" if view == "space-time" else "lines")
        else:
            if self.stats.times.size == 0:
                raise ParameterError("The 'view' parameter 'speed-std' needs decimated statistics; simulate with "
                                     "stats_every=...")
            fig = speed_std_plot(self, scenarios=[int(scenario)], ax=ax)
        return ax if ax is not None else fig.axes[0]
