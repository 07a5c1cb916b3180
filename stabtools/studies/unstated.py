"""How the Type I collision times (Fig. 6) and Table 2 move with the choices the paper does not state
(horizon, ``dt``, integration scheme, which vehicle gets the initial perturbation): :func:`sensitivity` →
:class:`Sensitivity`.

Layer ``studies``; may import ``core``, ``linear``, ``sim`` and :mod:`stabtools.studies.paper_ring`.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from stabtools.core.errors import ParameterError
from stabtools.core.jsonio import finite_or_none, floats
from stabtools.sim.api import TTC_THRESHOLDS, InitialCondition, simulate
from stabtools.studies.paper_ring import (
    DEFAULT_INITIAL,
    TYPE1_FIG5_DELTAS,
    TYPE1_TABLE2_DELTAS,
    check_common,
    paper_ring,
)

__all__ = ["Sensitivity", "alternative_vehicles", "sensitivity"]


@dataclass(frozen=True)
class Sensitivity:
    """Type I collision times and Table 2 under every combination of horizon, ``dt`` and scheme, and with
    the perturbation moved to other vehicles.

    Attributes
    ----------
    cases : tuple of dict
        ``{"duration", "warmup", "dt", "scheme", "perturbed_vehicle"}`` per case; case ``reference`` holds the
        defaults.  ``perturbed_vehicle`` is the vehicle of the initial speed dip (None without a dip).
    reference : int
        Index of the reference case (1800 s, warm-up 300 s, dt 0.1 s, Euler).
    collision_deltas : ndarray (n_c,)
        The δ of Fig. 5.
    collision_time : ndarray (n_cases, n_c)
        [s], NaN: no collision within that case's horizon.
    ttc_deltas : ndarray (n_t,)
    thresholds : ndarray (K,)
    risk_ratio : ndarray (n_cases, n_t, K)
        ``p_r`` [%] (samples ``"all"``; collided runs count states before the collision).
    ttc_collided : ndarray (n_cases, n_t) of bool
    """

    cases: tuple[dict, ...]
    reference: int
    collision_deltas: np.ndarray
    collision_time: np.ndarray
    ttc_deltas: np.ndarray
    thresholds: np.ndarray
    risk_ratio: np.ndarray
    ttc_collided: np.ndarray

    @property
    def collision_time_shift(self) -> np.ndarray:
        """Collision time of each case minus the reference [s] (NaN where either did not collide)."""
        return self.collision_time - self.collision_time[self.reference]

    @property
    def collision_flag_changes(self) -> np.ndarray:
        """Per Fig. 6 δ: True where some case collides and another does not."""
        c = np.isfinite(self.collision_time)
        return c.any(axis=0) & ~c.all(axis=0)

    @property
    def risk_ratio_shift(self) -> np.ndarray:
        """``p_r`` of each case minus the reference [percentage points]."""
        return self.risk_ratio - self.risk_ratio[self.reference]

    def vehicle_pairs(self) -> list[tuple[int, int]]:
        """``(base, moved)`` case indices: each case whose perturbation was moved to another vehicle, with the
        case of the same horizon, ``dt`` and scheme that perturbs the default vehicle.

        Returns
        -------
        list of (int, int)
        """
        default = self.cases[self.reference]["perturbed_vehicle"]
        pairs = []
        for k, c in enumerate(self.cases):
            if c["perturbed_vehicle"] == default:
                continue
            for j, b in enumerate(self.cases):
                if b["perturbed_vehicle"] == default and all(b[f] == c[f] for f in ("duration", "dt", "scheme")):
                    pairs.append((j, k))
                    break
        return pairs

    def max_abs_shift(self) -> dict:
        """How much each number moves: largest ``|case − reference|`` over the cases (NaN-aware).

        Returns
        -------
        dict
            Per quantity, the largest absolute shift (collision times [s], ``p_r`` [%]).
        """
        with np.errstate(all="ignore"):
            ct = np.abs(self.collision_time_shift)
            rr = np.abs(self.risk_ratio_shift)
            return {
                "collision_time_s": [finite_or_none(np.nanmax(c)) if np.any(np.isfinite(c)) else None for c in ct.T],
                "collision_flag_changes": [bool(x) for x in self.collision_flag_changes],
                "risk_ratio_points": [[finite_or_none(np.nanmax(rr[:, i, k])) if np.any(np.isfinite(rr[:, i, k]))
                                       else None for k in range(rr.shape[2])] for i in range(rr.shape[1])],
            }

    def to_json(self) -> dict:
        """JSON-ready summary (NaN/inf as ``None``).

        Returns
        -------
        dict
        """
        return {
            "cases": [dict(c) for c in self.cases],
            "reference": self.reference,
            "collision_deltas": floats(self.collision_deltas),
            "collision_time": floats(self.collision_time),
            "ttc_deltas": floats(self.ttc_deltas),
            "thresholds": floats(self.thresholds),
            "risk_ratio_percent": floats(self.risk_ratio),
            "ttc_collided": [[bool(x) for x in row] for row in self.ttc_collided],
            "max_abs_shift": self.max_abs_shift(),
            "vehicle_pairs": [list(p) for p in self.vehicle_pairs()],
        }


def sensitivity(
    collision_deltas: Sequence[float] = TYPE1_FIG5_DELTAS,
    ttc_deltas: Sequence[float] = TYPE1_TABLE2_DELTAS,
    *,
    horizons: Sequence[tuple[float, float]] = ((300.0, 100.0), (1800.0, 300.0)),
    dts: Sequence[float] = (0.1, 0.05),
    schemes: Sequence[str] = ("euler", "ballistic"),
    reference: tuple[float, float, str] = (1800.0, 0.1, "euler"),
    thresholds: Sequence[float] = TTC_THRESHOLDS,
    initial: InitialCondition = DEFAULT_INITIAL,
    seed: int = 0,
    layout: Mapping[str, object] | None = None,
    v_max: float = 30.0,
    accel_bounds: tuple[float, float] | None = None,
    perturbed_vehicles: Sequence[int] = (),
) -> Sensitivity:
    """How the Type I collision times (Fig. 6) and Table 2 move with the unstated horizon, ``dt`` and scheme.

    Parameters
    ----------
    collision_deltas, ttc_deltas : sequence of float
        δ of Fig. 6 and of Table 2; their union is simulated once per case.
    horizons : sequence of (duration, warmup)
        [s] (default 300 s with a 100 s warm-up, and the reference 1800 s with 300 s: a 300 s warm-up would
        leave no TTC sample in a 300 s run).
    dts : sequence of float
        [s] (default 0.1 and 0.05).
    schemes : sequence of str
        Default both (forward Euler, ballistic).
    reference : (duration, dt, scheme)
        The case the shifts are measured against (default our choice of ``reports/paper.toml``).
    thresholds, initial, seed, layout, v_max, accel_bounds
        As :func:`ttc_table`.
    perturbed_vehicles : sequence of int
        Further vehicles (ring indices) to give the initial speed dip of ``initial`` instead of its
        ``dip_vehicle``: one more case per vehicle and horizon, at the reference ``dt`` and scheme (default
        none).  :meth:`Sensitivity.vehicle_pairs` pairs each with its default-vehicle case.

    Returns
    -------
    Sensitivity
        Collision times and Table 2 per case, beside the reference case.

    Raises
    ------
    ParameterError
        For ``perturbed_vehicles`` without a speed dip in ``initial`` or outside the ring, for a reference
        that is not one of the cases, or a bad step, horizon, warm-up or scheme.

    Notes
    -----
    ``dt``, scheme and horizon are properties of a whole :func:`simulate` call, so this runs one batched call
    per case (``len(horizons) × len(dts) × len(schemes)``, 8 by default, plus ``len(horizons)`` per moved
    perturbation), each covering all δ.  The Euler ``dt`` check is off here (its warnings concern near-neutral
    modes and would repeat per case).
    """
    cd = tuple(float(d) for d in collision_deltas)
    td = tuple(float(d) for d in ttc_deltas)
    union = tuple(sorted(set(cd) | set(td)))
    rings = [paper_ring("type1", {"delta": d}, layout=layout) for d in union]
    ic_idx = [union.index(d) for d in cd]
    it_idx = [union.index(d) for d in td]
    moved = tuple(int(v) for v in perturbed_vehicles)
    if moved and not initial.dip:
        raise ParameterError("The 'perturbed_vehicles' parameter needs an initial speed dip (initial.dip > 0). "
                             f"Got dip = {initial.dip!r} instead.")
    m = len(rings[0].vehicles)
    if any(not 0 <= v < m for v in moved):
        raise ParameterError(f"The 'perturbed_vehicles' parameter must hold ring indices in [0, {m}). "
                             f"Got {list(moved)!r} instead.")
    runs = [(h, dt, scheme, initial) for h, dt, scheme in itertools.product(horizons, dts, schemes)]
    runs += [(h, reference[1], reference[2], dataclasses.replace(initial, dip_vehicle=v))
             for v in moved for h in horizons]
    cases, ctimes, rrs, tcol = [], [], [], []
    for (duration, warmup), dt, scheme, ic in runs:
        check_common(dt, duration, scheme, warmup)
        res = simulate(rings, duration=duration, dt=dt, scheme=scheme, v_max=v_max, accel_bounds=accel_bounds,
                       initial=ic, stats_every=None, warmup=warmup, ttc_thresholds=thresholds, seed=seed,
                       check_dt=False)
        cases.append({"duration": float(duration), "warmup": float(warmup), "dt": float(dt),
                      "scheme": scheme, "perturbed_vehicle": int(ic.dip_vehicle) if ic.dip else None})
        ctimes.append(res.collision_time[ic_idx])
        rrs.append(res.risk_ratio()[it_idx])
        tcol.append(res.collided[it_idx])
    default_vehicle = int(initial.dip_vehicle) if initial.dip else None
    ref = [k for k, c in enumerate(cases)
           if abs(c["duration"] - reference[0]) < 1e-9 and abs(c["dt"] - reference[1]) < 1e-12
           and c["scheme"] == reference[2] and c["perturbed_vehicle"] == default_vehicle]
    if not ref:
        raise ParameterError(f"The 'reference' parameter must be one of the cases. Got {reference!r} "
                             "instead.")
    return Sensitivity(tuple(cases), ref[0], np.array(cd), np.array(ctimes), np.array(td),
                       np.asarray(thresholds, dtype=float), np.array(rrs), np.array(tcol))


def alternative_vehicles(vehicle: int, acc_indices: Sequence[int], attacked_indices: Sequence[int],
                         n_vehicles: int) -> tuple[int, ...]:
    """The first vehicle (in ring order after ``vehicle``) of each class other than ``vehicle``'s own.

    The classes are HDV, unattacked ACC and attacked ACC; a class with no vehicle is skipped.  These are the
    vehicles :func:`sensitivity` moves the initial perturbation to (``perturbed_vehicles``).

    Parameters
    ----------
    vehicle : int
        The vehicle perturbed by default (ring index).
    acc_indices, attacked_indices : sequence of int
        Ring indices of the ACCs and of the attacked ACCs (a subset of ``acc_indices``).
    n_vehicles : int
        Vehicles on the ring.

    Returns
    -------
    tuple of int
        One vehicle per other class, in the order HDV, unattacked ACC, attacked ACC.

    Raises
    ------
    ParameterError
        If ``vehicle`` is not a ring index.
    """
    if not 0 <= int(vehicle) < int(n_vehicles):
        raise ParameterError(f"The 'vehicle' parameter must be in [0, {n_vehicles}). Got {vehicle!r} instead.")
    acc, att = set(acc_indices), set(attacked_indices)

    def cls(i: int) -> str:
        return "attacked" if i in att else ("acc" if i in acc else "hdv")

    own = cls(int(vehicle))
    out = {}
    for k in range(1, int(n_vehicles)):
        i = (int(vehicle) + k) % int(n_vehicles)
        c = cls(i)
        if c != own and c not in out:
            out[c] = i
    return tuple(out[c] for c in ("hdv", "acc", "attacked") if c in out)
