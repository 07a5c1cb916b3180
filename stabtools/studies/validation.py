"""Validation of the linear analysis by simulation: three predicted rates against the simulated one.

The linear analysis (:func:`stabtools.linear.ring.analyze_ring`) predicts that a small perturbation of a ring's
uniform flow grows (or decays) like ``exp(r t)`` with ``r = max Re λ`` over the Jacobian's eigenvalues
without the neutral mode [1/s] (§3.1 of [1]).  The simulator, however, advances a *discrete* map
``x_{n+1} = M x_n``; linearised, forward Euler has ``M = I + dt J`` (eigenvalues ``1 + dt λ``, [2]) and the
ballistic update ``M = I + dt J + dt²/2 · E J`` with ``E`` the rows that integrate the speeds into the gaps
(``ṡ_i = Δv_i`` picks up ``dt²/2 · Δa_i``).  Each map's per-second rate is ``max ln|μ| / dt`` over the
eigenvalues ``μ`` of ``M`` (neutral mode removed: ``Σ δs_i`` is conserved by both schemes).  Forward Euler
overestimates ``max Re λ`` by ``≈ dt (Im λ)²/2`` (``+0.001`` 1/s for the paper's ring at dt = 0.1 s, 10 % of
its rate).  For every ring three rates are therefore predicted — continuous ``max Re λ``, the Euler map's and
the ballistic map's — and one is fitted from the simulation.

The fit and its own bias.  Each ring is simulated from its mixed equilibrium
(:class:`~stabtools.sim.initial.InitialCondition` ``kind="equilibrium"``) plus a small perturbation; the
amplitude is the RMS over vehicles of ``v_i − v̄`` (:attr:`SimulationStats.speed_std`, every ``stats_every``
s) and its exponential rate is the least-squares slope of ``log`` amplitude over a window
(:func:`stabtools.sim.metrics.fit_growth_rate`).  Modes other than the least stable one and the oscillation
of a travelling wave's RMS bias that slope.  The bias is *measured*: the linearised map of the simulated
scheme is iterated, ``x_{k+1} = M x_k``, from the same initial perturbation, sampled at the same times,
reduced to the same amplitude and fitted over the same window by the same code; ``fit bias = (fit of the map's
trajectory) − (map rate)``.  No simulation enters it.

Tolerance rule (per row): ``tolerance = |fit bias| + max(tolerance·|map rate|, abs_tolerance)`` — the measured
bias plus an allowance for what the bias does not cover (the nonlinearity at the perturbation's amplitude,
rounding).  The simulated rate *agrees* with a prediction when ``|fitted − prediction| ≤ tolerance``.  A row
*resolves* the scheme–continuous difference when ``|map rate − max Re λ| > 2·tolerance``: there agreement with
the map's rate implies disagreement with ``max Re λ`` (by the triangle inequality), so the table shows which of
the two the simulator follows, not just "about the same number".

Window rule (automatic unless ``window`` is given), from the modal rates ``r_j`` of the simulated scheme's map,
``r_max = max r_j`` and the band ``b = max(mode_band·|r_max|, abs_tolerance)`` (``mode_band`` default 0.1):

* start ``t0 = settle / (r_max − r_sep)`` with ``r_sep`` the largest rate below ``r_max − b`` (modes within
  the band are not waited for: what they do to the fit is in the measured bias; the faster-decaying ones
  have lost ``settle`` e-folds, default 2, relative to the least stable mode), at least ``min_start``
  (default 10 s) and at least the first sample with positive amplitude (a gap-noise start has equal speeds);
* end ``t1``: the last sample before the amplitude first exceeds ``linear_limit`` (default 0.5 m/s,
  ≈ 4 % of the paper ring's 14 m/s), falls below ``floor`` (default 1e-9 m/s, far above float64 rounding of
  the speeds, ~1e-14 m/s) or the run collides, else the horizon;
* if that leaves less than ``min_window`` (default 60 s), ``t0`` moves back to ``max(first sample,
  t1 − min_window)``; the row is flagged ``window_shortened`` and its ``window_note`` says why.

References
----------
.. [1] S. Wang et al., "Cyberattacks on Adaptive Cruise Control Vehicles: An Analytical Characterization"
   (the seed paper; §3.1 linear stability, §5).
.. [2] E. Hairer, S. P. Nørsett, G. Wanner, *Solving Ordinary Differential Equations I*, Springer 1993,
   §II.7 (stability function ``1 + z`` of the explicit Euler method).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from stabtools.core.display import html_table
from stabtools.core.errors import ParameterError
from stabtools.core.jsonio import jsonable
from stabtools.linear.ring import Ring, analyze_ring
from stabtools.sim.api import SCHEMES, InitialCondition, SimulationResult, simulate
from stabtools.sim.initial import initial_state
from stabtools.sim.metrics import fit_growth_rate
from stabtools.studies.discrete_map import (  # noqa: F401 (re-exported)
    discrete_rates,
    map_amplitude,
    one_step_matrix,
)
from stabtools.studies.paper_ring import TYPE2_PAIRS, paper_ring
from stabtools.studies.reference_rings import (  # noqa: F401 (re-exported)
    NEAR_NEUTRAL,
    NEAR_NEUTRAL_TARGETS,
    near_neutral_rings,
    stable_reference_rings,
)

__all__ = [
    "PERTURBATIONS",
    "NEAR_NEUTRAL",
    "one_step_matrix",
    "discrete_rates",
    "map_amplitude",
    "GrowthValidation",
    "validate_growth",
    "PaperSweepValidation",
    "validate_paper_sweeps",
    "stable_reference_rings",
    "near_neutral_rings",
    "NEAR_NEUTRAL_TARGETS",
    "TYPE1_SWEEP_DELTAS",
]

PERTURBATIONS = ("dip", "gap_noise")


#: Type I gains of the Table 2 sweep (0 … 0.12) and the Fig. 7 sweep (−0.10 … 0.02), merged and sorted.
TYPE1_SWEEP_DELTAS = (-0.10, -0.08, -0.06, -0.04, -0.02, 0.0, 0.02, 0.04, 0.06, 0.08, 0.10, 0.12)


def _floats(x) -> np.ndarray:
    return np.asarray(x, dtype=float)


class _ValidationOutput:
    """``to_json`` (alias of ``to_dict``) and ``plot`` shared by the validation results."""

    def to_json(self) -> dict:
        """Alias of :meth:`to_dict` (kept for existing callers).

        Returns
        -------
        dict
            ``to_dict()``.
        """
        return self.to_dict()

    def plot(self, ax=None):
        """Each ring's rates minus the simulated scheme's map rate, with the simulated rate's tolerance.

        Drawn by :func:`stabtools.plotting.validation.growth_validation_plot` (one group per table).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes for the rate differences (default: a new figure, its width grown with the number of rings).

        Returns
        -------
        matplotlib.axes.Axes
            The axes holding one point per ring and rate.
        """
        from stabtools.plotting.validation import growth_validation_plot

        fig = growth_validation_plot(self._groups(), ax=ax)
        return ax if ax is not None else fig.axes[0]


@dataclass(frozen=True)
class GrowthValidation(_ValidationOutput):
    """Predicted vs simulated growth rates of a batch of rings (arrays of shape ``(n,)``).

    The stored fields are the measurements; every verdict (``agree``, ``resolvable``, the classifications, …)
    is a property computed from them, so a changed measurement changes every verdict consistently.

    Attributes
    ----------
    labels : tuple of str
        One per ring.
    scheme : {"euler", "ballistic"}
        The simulated scheme.
    dt : float
        The simulation step [s].
    predicted : ndarray
        ``max Re λ`` of the ring Jacobian (continuous time, neutral mode removed) [1/s].
    predicted_euler, predicted_ballistic : ndarray
        ``max ln|μ| / dt`` of the Euler map ``I + dt J`` and of the ballistic map (:func:`one_step_matrix`)
        [1/s].
    fitted : ndarray
        Least-squares rate of ``log`` RMS speed deviation of the simulation over the window [1/s].
    map_fitted : ndarray
        The same fit of the trajectory of the simulated scheme's linearised map (same start, times, window,
        code) [1/s]; ``map_fitted − predicted_discrete`` is the fit's own bias.
    residual_std : ndarray
        RMS residual of the simulation's log-linear fit (small: one clean exponential).
    window_start, window_end : ndarray
        The fit window actually used [s].
    window_note : tuple of str
        Empty where the automatic window rule was met; otherwise why the window was shortened (module
        docstring).
    allowance : ndarray
        ``max(tolerance·|predicted_discrete|, abs_tolerance)`` [1/s]: what the measured bias does not cover.
    collided : ndarray of bool
        The run collided (its window ends before the collision).
    settings : dict
        The keywords of :func:`validate_growth` that produced the table.
    result : SimulationResult or None
        The simulation (``keep_result=True``).

    Notes
    -----
    Derived (properties): ``predicted_discrete`` (the simulated scheme's map rate), ``fit_bias``,
    ``tolerance`` (``|fit_bias| + allowance``), ``scheme_gap`` (``predicted_discrete − predicted``),
    ``resolvable`` (``|scheme_gap| > 2·tolerance``), ``agree`` / ``agree_continuous``
    (``|fitted − prediction| ≤ tolerance``), ``predicted_stable`` / ``predicted_stable_discrete`` /
    ``fitted_stable`` (``rate < 0``), ``classification_agrees`` (simulation vs the map, the simulated system),
    ``classification_agrees_continuous``, ``marginal`` (``|predicted_discrete| ≤ tolerance``: a sign the fit
    cannot resolve), ``near_neutral`` (``|predicted| <`` :data:`NEAR_NEUTRAL`), ``window_shortened``.
    """

    labels: tuple[str, ...]
    scheme: str
    dt: float
    predicted: np.ndarray
    predicted_euler: np.ndarray
    predicted_ballistic: np.ndarray
    fitted: np.ndarray
    map_fitted: np.ndarray
    residual_std: np.ndarray
    window_start: np.ndarray
    window_end: np.ndarray
    window_note: tuple[str, ...]
    allowance: np.ndarray
    collided: np.ndarray
    settings: dict
    result: SimulationResult | None = field(default=None, repr=False)

    # -- derived ---------------------------------------------------------------------------------------------
    @property
    def predicted_discrete(self) -> np.ndarray:
        return _floats(self.predicted_euler if self.scheme == "euler" else self.predicted_ballistic)

    @property
    def fit_bias(self) -> np.ndarray:
        return _floats(self.map_fitted) - self.predicted_discrete

    @property
    def tolerance(self) -> np.ndarray:
        return np.abs(self.fit_bias) + _floats(self.allowance)

    @property
    def scheme_gap(self) -> np.ndarray:
        return self.predicted_discrete - _floats(self.predicted)

    @property
    def resolvable(self) -> np.ndarray:
        return np.abs(self.scheme_gap) > 2.0 * self.tolerance

    @property
    def agree(self) -> np.ndarray:
        return np.abs(_floats(self.fitted) - self.predicted_discrete) <= self.tolerance

    @property
    def agree_continuous(self) -> np.ndarray:
        return np.abs(_floats(self.fitted) - _floats(self.predicted)) <= self.tolerance

    @property
    def predicted_stable(self) -> np.ndarray:
        return _floats(self.predicted) < 0

    @property
    def predicted_stable_discrete(self) -> np.ndarray:
        return self.predicted_discrete < 0

    @property
    def fitted_stable(self) -> np.ndarray:
        return _floats(self.fitted) < 0

    @property
    def classification_agrees(self) -> np.ndarray:
        return self.fitted_stable == self.predicted_stable_discrete

    @property
    def classification_agrees_continuous(self) -> np.ndarray:
        return self.fitted_stable == self.predicted_stable

    @property
    def marginal(self) -> np.ndarray:
        return np.abs(self.predicted_discrete) <= self.tolerance

    @property
    def near_neutral(self) -> np.ndarray:
        return np.abs(_floats(self.predicted)) < NEAR_NEUTRAL

    @property
    def window_shortened(self) -> np.ndarray:
        return np.array([bool(n) for n in self.window_note], dtype=bool)

    @property
    def all_agree(self) -> bool:
        """Every simulated rate within its tolerance of the simulated scheme's map rate."""
        return bool(np.all(self.agree))

    @property
    def all_classifications_agree(self) -> bool:
        """Every non-marginal ring classified (stable/unstable) as the simulated scheme's map predicts."""
        return bool(np.all(self.classification_agrees | self.marginal))

    @property
    def follows_discrete_map(self) -> bool | None:
        """Every resolvable row agrees with the map and not with ``max Re λ``; ``None``: no row resolves."""
        res = self.resolvable
        if not np.any(res):
            return None
        return bool(np.all(self.agree[res] & ~self.agree_continuous[res]))

    def tolerance_rule(self) -> str:
        """The tolerance rule in words, with this table's numbers.

        Returns
        -------
        str
            One sentence: ``tolerance = |fit bias| + max(rel·|map rate|, abs)`` and the resolvability rule.
        """
        s = self.settings
        return (f"tolerance = |fit bias| + max({s['tolerance']:g}·|{self.scheme} map rate|, "
                f"{s['abs_tolerance']:g} 1/s), the fit bias measured by fitting the {self.scheme} map's own "
                f"trajectory (same start, sample times, window and fitting code); a row resolves the "
                f"{self.scheme}–continuous difference when |{self.scheme} rate − max Re λ| > 2 × tolerance")

    def verdicts(self) -> tuple[str, ...]:
        """The table's verdict sentences, each generated from the numbers.

        Returns
        -------
        tuple of str
            Rate agreement with the simulated scheme's map; whether the resolvable rows tell the map from the
            continuous prediction; the stable/unstable classifications (against the map and against
            ``max Re λ``); the fit windows (shortened ones named).
        """
        n = len(self.labels)
        sch = self.scheme
        bad = [lab for lab, ok in zip(self.labels, self.agree, strict=True) if not ok]
        out = [f"All {n} simulated rates agree with the {sch} map's rate within their tolerance." if not bad else
               f"{len(bad)} of {n} simulated rates fall outside their tolerance of the {sch} map's rate: "
               + "; ".join(bad) + "."]
        res = self.resolvable
        nres = int(np.sum(res))
        if nres == 0:
            out.append(f"No row resolves the {sch}–continuous difference (each is below 2 × its tolerance), so "
                       f"this table cannot tell the {sch} map from the continuous prediction.")
        else:
            follows = self.agree & ~self.agree_continuous
            wrong = [lab for lab, r, f in zip(self.labels, res, follows, strict=True) if r and not f]
            gaps = np.abs(self.scheme_gap[res])
            tols = self.tolerance[res]
            span = (f"|{sch} − continuous| {_g(gaps.min())} … {_g(gaps.max())} 1/s against tolerances "
                    f"{_g(tols.min())} … {_g(tols.max())} 1/s")
            if not wrong:
                out.append(f"In all {nres} rows that resolve the difference ({span}) the simulated rate matches the "
                           f"{sch} map and not the continuous max Re λ: the simulator follows the discrete map its "
                           "scheme defines.")
            else:
                out.append(f"In {len(wrong)} of the {nres} rows that resolve the difference ({span}) the simulated "
                           f"rate does not match the {sch} map alone: " + "; ".join(wrong) + ".")
        cls_bad = [lab for lab, ok, mg in zip(self.labels, self.classification_agrees, self.marginal, strict=True)
                   if not (ok or mg)]
        out.append(f"Every stable/unstable classification of the {sch} map is confirmed by the simulation."
                   if not cls_bad else
                   f"{len(cls_bad)} simulated ring(s) classified otherwise than the {sch} map predicts: "
                   + "; ".join(cls_bad) + ".")
        for k in np.flatnonzero(self.predicted_stable_discrete != self.predicted_stable):
            lab = self.labels[k]
            said = ("the fit cannot resolve its sign (|map rate| ≤ tolerance)" if self.marginal[k] else
                    f"the simulation {'decays' if self.fitted_stable[k] else 'grows'}, as the "
                    + ("map says" if self.classification_agrees[k] else "continuous prediction says"))
            cont = "stable" if self.predicted_stable[k] else "unstable"
            disc = "stable" if self.predicted_stable_discrete[k] else "unstable"
            out.append(f"{lab}: max Re λ = {_g(self.predicted[k])} 1/s calls it {cont}, the {sch} map's "
                       f"{_g(self.predicted_discrete[k])} 1/s {disc}; {said}.")
        short = [(lab, note) for lab, note in zip(self.labels, self.window_note, strict=True) if note]
        out.append("No fit window was shortened." if not short else
                   f"{len(short)} fit window(s) shortened: " + "; ".join(f"{lab} ({note})" for lab, note in short)
                   + ".")
        return tuple(out)

    # -- output ----------------------------------------------------------------------------------------------
    def rows(self) -> list[dict]:
        """One JSON-ready dict per ring.

        Returns
        -------
        list of dict
            The three predicted rates, the fitted rate, the map's fit, the bias, the tolerance, the window
            [s] and its note, and every verdict of the row (rates [1/s]; non-finite numbers are ``None``).
        """
        out = []
        for k, lab in enumerate(self.labels):
            out.append(jsonable({
                "label": lab,
                "predicted_rate": self.predicted[k],
                "predicted_rate_euler": self.predicted_euler[k],
                "predicted_rate_ballistic": self.predicted_ballistic[k],
                "predicted_rate_discrete": self.predicted_discrete[k],
                "fitted_rate": self.fitted[k],
                "map_fitted_rate": self.map_fitted[k],
                "fit_bias": self.fit_bias[k],
                "tolerance": self.tolerance[k],
                "resolvable": bool(self.resolvable[k]),
                "residual_std": self.residual_std[k],
                "window": [self.window_start[k], self.window_end[k]],
                "window_shortened": bool(self.window_shortened[k]),
                "window_note": self.window_note[k] or None,
                "agree": bool(self.agree[k]),
                "agree_continuous": bool(self.agree_continuous[k]),
                "predicted_class": "stable" if self.predicted_stable[k] else "unstable",
                "predicted_class_discrete": "stable" if self.predicted_stable_discrete[k] else "unstable",
                "fitted_class": "stable" if self.fitted_stable[k] else "unstable",
                "classification_agrees": bool(self.classification_agrees[k]),
                "classification_agrees_continuous": bool(self.classification_agrees_continuous[k]),
                "marginal": bool(self.marginal[k]),
                "near_neutral": bool(self.near_neutral[k]),
                "collided": bool(self.collided[k]),
            }))
        return out

    def table(self) -> tuple[tuple[str, ...], tuple[tuple, ...]]:
        """The three-rate table: header and one row per ring (the report's prediction-vs-simulation table).

        Returns
        -------
        header : tuple of str
            Column titles with units.
        rows : tuple of tuple
            Per ring: label, ``max Re λ``, the Euler and the ballistic map's rate, the simulated rate, the fit
            bias, the tolerance [1/s], the window actually used [s] and its note, whether the row resolves the
            scheme–continuous difference, agreement with the map and with ``max Re λ``, and the three
            stable/unstable classes (continuous, map, simulation).
        """
        sch = self.scheme
        header = ("ring", "max Re λ [1/s]", "Euler map [1/s]", "ballistic map [1/s]", f"simulated ({sch}) [1/s]",
                  "fit bias [1/s]", "tolerance [1/s]", "fit window [s]", "window note", "resolves",
                  f"agrees with {sch} map", "agrees with max Re λ", "class: max Re λ / map / simulated")

        def cls(stable) -> str:
            return "stable" if stable else "unstable"

        rows = tuple(
            (lab, self.predicted[k], self.predicted_euler[k], self.predicted_ballistic[k], self.fitted[k],
             self.fit_bias[k], self.tolerance[k], f"{self.window_start[k]:.0f}–{self.window_end[k]:.0f}",
             self.window_note[k] or "—", bool(self.resolvable[k]), bool(self.agree[k]),
             bool(self.agree_continuous[k]),
             f"{cls(self.predicted_stable[k])} / {cls(self.predicted_stable_discrete[k])} / "
             f"{cls(self.fitted_stable[k])}")
            for k, lab in enumerate(self.labels))
        return header, rows

    def to_dict(self) -> dict:
        """Strict-JSON-ready dict of the whole table.

        Returns
        -------
        dict
            ``settings``, ``tolerance_rule``, the overall verdicts (``all_agree``,
            ``all_classifications_agree``, ``follows_discrete_map``), ``verdicts`` (sentences) and ``rings``
            (:meth:`rows`).
        """
        return jsonable({"settings": self.settings, "tolerance_rule": self.tolerance_rule(),
                         "all_agree": self.all_agree, "all_classifications_agree": self.all_classifications_agree,
                         "follows_discrete_map": self.follows_discrete_map, "verdicts": list(self.verdicts()),
                         "rings": self.rows()})

    def _repr_html_(self) -> str:
        rows = [("scheme, dt [s]", f"{self.scheme}, {self.dt:g}")]
        for k, lab in enumerate(self.labels):
            rows.append((lab, f"max Re λ {_g(self.predicted[k])}, Euler {_g(self.predicted_euler[k])}, ballistic "
                              f"{_g(self.predicted_ballistic[k])}, fitted {_g(self.fitted[k])} ± "
                              f"{_g(self.tolerance[k])} (bias {_g(self.fit_bias[k])}) 1/s over "
                              f"{self.window_start[k]:.0f}–{self.window_end[k]:.0f} s"
                              + (" (shortened)" if self.window_note[k] else "")
                              + ("; agrees" if self.agree[k] else "; disagrees")))
        rows += [("verdict", v) for v in self.verdicts()]
        return html_table(f"growth rates of {len(self.labels)} rings: prediction vs simulation", rows)

    def _groups(self) -> dict:
        return {"": self}


def _g(x: float) -> str:
    return "—" if not np.isfinite(x) else f"{float(x):.3g}"


def _window(times, amp, rates, collided, coll_time, *, mode_band, abs_tolerance, settle, min_start,
            linear_limit, floor, min_window):
    r_max = rates[0]
    band = max(mode_band * abs(r_max), abs_tolerance)
    below = rates[rates < r_max - band]
    t0 = min_start
    if below.size and np.isfinite(below[0]):
        t0 = max(t0, settle / (r_max - below[0]))
    pos = np.flatnonzero(np.isfinite(amp) & (amp > 0))
    if pos.size < 2:
        raise ParameterError("the perturbation amplitude is zero or non-finite throughout; increase "
                             "'amplitude'")
    t_first = times[pos[0]]
    t0 = max(t0, t_first)
    over = np.flatnonzero(~np.isfinite(amp) | (amp > linear_limit) | (amp < floor))
    over = over[over > pos[0]]
    t1, why = float(times[-1]), f"the horizon {times[-1]:g} s"
    if over.size:
        t1 = float(times[over[0] - 1])
        a = amp[over[0]]
        why = (f"RMS speed deviation > {linear_limit:g} m/s at {times[over[0]]:g} s" if not a < floor else
               f"RMS speed deviation < {floor:g} m/s at {times[over[0]]:g} s")
    if collided and coll_time - (times[1] - times[0]) < t1:
        t1 = coll_time - (times[1] - times[0])
        why = f"collision at {coll_time:g} s"
    note = ""
    if t1 - t0 < min_window:
        t_auto = t0
        t0 = max(t_first, t1 - min_window)
        note = (f"shortened: the linear phase ends at {t1:g} s ({why}), less than {min_window:g} s after the "
                f"settled start {t_auto:.0f} s; start moved to {t0:.0f} s")
    if np.count_nonzero((times >= t0) & (times <= t1)) < 3:
        raise ParameterError(f"no linear phase to fit: the window [{t0:g}, {t1:g}] s holds fewer than 3 "
                             "samples; decrease 'amplitude' or 'stats_every', or raise 'linear_limit'")
    return float(t0), float(t1), note


def _initial_deviation(rings, analyses, ic, seed) -> np.ndarray:
    """``(δs, δv)`` of the simulator's initial state from each ring's equilibrium, shape ``(n, 2m)``."""
    pos, speed = initial_state(rings, ic, seed=seed)
    out = []
    for b, (ring, an) in enumerate(zip(rings, analyses, strict=True)):
        lengths = np.array([veh.length for veh in ring.vehicles])
        gaps = np.empty(ring.size)
        gaps[1:] = pos[b, :-1] - pos[b, 1:] - lengths[:-1]
        gaps[0] = pos[b, -1] + ring.length - pos[b, 0] - lengths[-1]
        out.append(np.concatenate([gaps - an.gaps, speed[b] - an.speed]))
    return np.array(out)


def validate_growth(
    ring_or_rings: Ring | Sequence[Ring],
    *,
    amplitude: float = 1e-3,
    perturbation: str = "dip",
    duration: float = 600.0,
    dt: float = 0.1,
    scheme: str = "euler",
    window: tuple[float, float] | None = None,
    tolerance: float = 0.01,
    abs_tolerance: float = 1e-5,
    stats_every: float = 1.0,
    settle: float = 2.0,
    mode_band: float = 0.1,
    min_start: float = 10.0,
    linear_limit: float = 0.5,
    floor: float = 1e-9,
    min_window: float = 60.0,
    seed: int = 0,
    labels: Sequence[str] | None = None,
    keep_result: bool = False,
    engine: str = "auto",
) -> GrowthValidation:
    """Simulate each ring from its equilibrium plus a small perturbation; fit and compare the growth rate.

    Three predictions per ring (continuous ``max Re λ``, the Euler and the ballistic map's rate), the rate
    fitted to the simulation, and the fit's own bias measured on the simulated scheme's linearised map (module
    docstring: tolerance and window rules).

    Parameters
    ----------
    ring_or_rings : Ring or sequence of Ring
        One batch (equal vehicle counts); each ring must have a uniform-flow equilibrium.
    amplitude : float, default 1e-3
        Perturbation size: the speed dip of vehicle 0 [m/s] (``perturbation="dip"``) or the standard deviation
        of the (mean-free, seeded) gap noise [m] (``"gap_noise"``).
    perturbation : {"dip", "gap_noise"}, default "dip"
        Kind of initial perturbation of the equilibrium.
    duration : float, default 600
        Horizon [s].
    dt : float, default 0.1
        Step [s].
    scheme : {"euler", "ballistic"}, default "euler"
        Simulated scheme (its map's rate is the discrete prediction the tolerance applies to).
    window : (float, float), optional
        Fit window [s]; default automatic (module docstring).
    tolerance : float, default 0.01
        Relative part of the allowance ``max(tolerance·|map rate|, abs_tolerance)`` added to the measured fit
        bias [-].
    abs_tolerance : float, default 1e-5
        Absolute part of that allowance [1/s].
    stats_every : float, default 1
        Amplitude sampling period [s].
    settle : float, default 2
        E-folds the faster modes must have lost before the window starts [-].
    mode_band : float, default 0.1
        Modes within ``max(mode_band·|r_max|, abs_tolerance)`` of the least stable one are not waited for
        (their effect on the fit is part of the measured bias) [-].
    min_start : float, default 10
        Earliest window start [s].
    linear_limit : float, default 0.5
        Largest RMS speed deviation still linear [m/s].
    floor : float, default 1e-9
        Smallest RMS speed deviation fitted (a decaying run's window ends above it) [m/s].
    min_window : float, default 60
        Shortest window [s]; a shorter linear phase moves the start back and the row says so.
    seed : int, default 0
        Seed of the gap noise.
    labels : sequence of str, optional
        One per ring (default ``"ring k"``).
    keep_result : bool, default False
        Keep the :class:`SimulationResult`.
    engine : {"auto", "eager", "numba", "numpy"}, default "auto"
        Simulation engine (:func:`~stabtools.sim.api.simulate`; the report passes ``"eager"``).

    Returns
    -------
    GrowthValidation
        The table (rates [1/s], windows [s], verdicts).

    Raises
    ------
    ParameterError
        For an empty batch, an unknown perturbation or scheme, a non-positive amplitude, negative tolerances,
        a label count that does not match, or a run without a linear phase to fit.
    """
    rings = (ring_or_rings,) if isinstance(ring_or_rings, Ring) else tuple(ring_or_rings)
    if not rings:
        raise ParameterError("The 'ring_or_rings' parameter must hold at least one Ring.")
    if perturbation not in PERTURBATIONS:
        raise ParameterError(f"unknown perturbation '{perturbation}'; choose from {', '.join(PERTURBATIONS)}")
    if scheme not in SCHEMES:
        raise ParameterError(f"unknown scheme '{scheme}'; choose from {', '.join(SCHEMES)}")
    if not (math.isfinite(amplitude) and amplitude > 0):
        raise ParameterError(f"The 'amplitude' parameter must be > 0. Got {amplitude!r} instead.")
    for name, val in (("tolerance", tolerance), ("abs_tolerance", abs_tolerance), ("floor", floor)):
        if not (math.isfinite(val) and val >= 0):
            raise ParameterError(f"The '{name}' parameter must be >= 0. Got {val!r} instead.")
    if labels is None:
        labels = tuple(f"ring {k}" for k in range(len(rings)))
    labels = tuple(labels)
    if len(labels) != len(rings):
        raise ParameterError(f"The 'labels' parameter must hold one label per ring ({len(rings)}). "
                             f"Got {len(labels)} instead.")
    analyses = [analyze_ring(r) for r in rings]
    pred = np.array([a.max_real_eig for a in analyses])
    rates = {s: [discrete_rates(a.beta, dt, s) for a in analyses] for s in SCHEMES}
    disc = rates[scheme]
    pred_d = np.array([d[0] for d in disc])
    if perturbation == "dip":
        ic = InitialCondition(kind="equilibrium", dip=amplitude)
    else:
        ic = InitialCondition(kind="equilibrium", gap_noise=amplitude, seed=seed)
    res = simulate(rings, duration=duration, dt=dt, scheme=scheme, initial=ic, stats_every=stats_every,
                   seed=seed, check_dt=False, engine=engine)
    times = res.stats.times
    amp = res.stats.speed_std
    steps = np.rint(times / dt).astype(int)
    maps = np.array([one_step_matrix(a.beta, dt, scheme) for a in analyses])
    amp_map = map_amplitude(maps, _initial_deviation(rings, analyses, ic, seed), steps)
    n = len(rings)
    fitted, map_fit, resid = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    w0, w1 = np.empty(n), np.empty(n)
    notes = [""] * n
    for k in range(n):
        if window is None:
            w0[k], w1[k], notes[k] = _window(times, amp[k], disc[k], bool(res.collided[k]),
                                             float(res.collision_time[k]), mode_band=mode_band,
                                             abs_tolerance=abs_tolerance, settle=settle, min_start=min_start,
                                             linear_limit=linear_limit, floor=floor, min_window=min_window)
        else:
            w0[k], w1[k] = float(window[0]), float(window[1])
        fit = fit_growth_rate(times, amp[k], (w0[k], w1[k]))
        fitted[k], resid[k] = float(fit.rate), float(fit.residual_std)
        map_fit[k] = float(fit_growth_rate(times, amp_map[k], (w0[k], w1[k])).rate)
    settings = {"amplitude": amplitude, "perturbation": perturbation, "duration": duration, "dt": dt,
                "scheme": scheme, "window": None if window is None else list(window), "tolerance": tolerance,
                "abs_tolerance": abs_tolerance, "stats_every": stats_every, "settle": settle,
                "mode_band": mode_band, "min_start": min_start, "linear_limit": linear_limit, "floor": floor,
                "min_window": min_window,
                "seed": seed, "amplitude_measure": "RMS over vehicles of v_i - mean speed [m/s]",
                "tolerance_applies_to": "predicted_discrete"}
    return GrowthValidation(
        labels=labels, scheme=scheme, dt=float(dt), predicted=pred,
        predicted_euler=np.array([d[0] for d in rates["euler"]]),
        predicted_ballistic=np.array([d[0] for d in rates["ballistic"]]),
        fitted=fitted, map_fitted=map_fit, residual_std=resid, window_start=w0, window_end=w1,
        window_note=tuple(notes), allowance=np.maximum(tolerance * np.abs(pred_d), abs_tolerance),
        collided=res.collided.copy(), settings=settings, result=res if keep_result else None)


@dataclass(frozen=True)
class PaperSweepValidation(_ValidationOutput):
    """:class:`GrowthValidation` of the Type I sweep, the 20 Type II pairs, stable and near-neutral rings.

    Attributes
    ----------
    type1 : GrowthValidation
        The Type I gains ``type1_deltas``.
    type2 : GrowthValidation
        The Type II pairs ``type2_pairs``.
    stable : GrowthValidation or None
        :func:`stable_reference_rings`.
    type1_deltas : tuple of float
        [1/s].
    type2_pairs : tuple of (float, float)
        ``(δ1, δ2)`` [-].
    neutral : GrowthValidation or None
        :func:`near_neutral_rings`.
    """

    type1: GrowthValidation
    type2: GrowthValidation
    stable: GrowthValidation | None
    type1_deltas: tuple[float, ...]
    type2_pairs: tuple[tuple[float, float], ...]
    neutral: GrowthValidation | None = None

    @property
    def all_agree(self) -> bool:
        """Every part's rates agree with the simulated scheme's map."""
        return all(v.all_agree for v in self._parts().values())

    @property
    def all_classifications_agree(self) -> bool:
        """Every part's classifications agree."""
        return all(v.all_classifications_agree for v in self._parts().values())

    def _groups(self) -> dict[str, GrowthValidation]:
        return self._parts()

    def _parts(self) -> dict[str, GrowthValidation]:
        parts = {"Type I": self.type1, "Type II": self.type2, "stable": self.stable, "near neutral": self.neutral}
        return {k: v for k, v in parts.items() if v is not None}

    def to_dict(self) -> dict:
        """Strict-JSON-ready dict of the four tables.

        Returns
        -------
        dict
            The overall verdicts, the swept gains and each part's :meth:`GrowthValidation.to_dict` (``None``
            for a part not run).
        """
        return jsonable({"all_agree": self.all_agree, "all_classifications_agree": self.all_classifications_agree,
                         "type1_deltas": list(self.type1_deltas), "type2_pairs": [list(p) for p in self.type2_pairs],
                         "type1": self.type1.to_dict(), "type2": self.type2.to_dict(),
                         "stable": None if self.stable is None else self.stable.to_dict(),
                         "neutral": None if self.neutral is None else self.neutral.to_dict()})

    def _repr_html_(self) -> str:
        rows = [("all rates agree", self.all_agree), ("all classifications agree", self.all_classifications_agree)]
        for name, part in self._parts().items():
            rows.append((f"{name}: rings", len(part.labels)))
            rows += [(f"{name}: verdict", v) for v in part.verdicts()]
        return html_table("prediction vs simulation of the paper's sweeps", rows)

def validate_paper_sweeps(
    type1_deltas: Sequence[float] = TYPE1_SWEEP_DELTAS,
    type2_pairs: Sequence[tuple[float, float]] = TYPE2_PAIRS,
    *,
    layout: Mapping[str, object] | None = None,
    include_stable: bool = True,
    include_neutral: bool = True,
    **kwargs,
) -> PaperSweepValidation:
    """Validate the paper's ring for every Type I δ and Type II pair, each sweep one batch.

    The paper's attacked rings are all ring-unstable at Table 1 parameters, so on their own the sign check
    could only fail one way: the :func:`stable_reference_rings` and :func:`near_neutral_rings` are validated
    too.

    Parameters
    ----------
    type1_deltas : sequence of float, default :data:`TYPE1_SWEEP_DELTAS`
        Type I gains δ [1/s].
    type2_pairs : sequence of (float, float), default the paper's 20 pairs
        Type II gains ``(δ1, δ2)`` [-].
    layout : mapping, optional
        Replacements of :data:`~stabtools.studies.paper_ring.PAPER_LAYOUT`.
    include_stable : bool, default True
        Validate the stable reference rings.
    include_neutral : bool, default True
        Validate the near-neutral rings.
    **kwargs
        Keywords of :func:`validate_growth` (``amplitude``, ``duration``, ``dt``, ``scheme``, …).

    Returns
    -------
    PaperSweepValidation
        One :class:`GrowthValidation` per part.
    """
    d1 = tuple(float(d) for d in type1_deltas)
    p2 = tuple((float(a), float(b)) for a, b in type2_pairs)
    t1 = validate_growth([paper_ring("type1", {"delta": d}, layout=layout) for d in d1],
                         labels=[f"δ = {d:+.2f}" for d in d1], **kwargs)
    t2 = validate_growth([paper_ring("type2", {"delta1": a, "delta2": b}, layout=layout) for a, b in p2],
                         labels=[f"(δ1, δ2) = ({a:+.1f}, {b:+.1f})" for a, b in p2], **kwargs)
    st = nt = None
    if include_stable:
        named = stable_reference_rings(layout)
        st = validate_growth([r for _, r in named], labels=[n for n, _ in named], **kwargs)
    if include_neutral:
        near = near_neutral_rings(layout=layout)
        nt = validate_growth([r for _, r, _ in near], labels=[n for n, _, _ in near], **kwargs)
    return PaperSweepValidation(t1, t2, st, d1, p2, nt)
