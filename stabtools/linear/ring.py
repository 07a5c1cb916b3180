"""The finite mixed ring: common equilibrium, Jacobian of the (gap, speed) dynamics and its eigenvalues.

``m`` vehicles on a ring of length ``L`` [m]; vehicle ``i`` follows ``i − 1`` (vehicle 0 follows ``m − 1``).
State ``x = (s_0 … s_{m−1}, v_0 … v_{m−1})`` with

``ṡ_i = v_{i−1} − v_i``,  ``v̇_i = f_i(s_i, v_{i−1} − v_i, v_i)`` (eq. 2.1–2.5).

At the uniform-flow equilibrium every vehicle drives the common speed ``v*`` fixed by the ring constraint
``Σ_i s_e,i(v*) = L − Σ_i l_i``.  The Jacobian always has one zero eigenvalue (``Σ_i s_i`` is conserved);
it is removed exactly by restricting the Jacobian to the invariant subspace ``Σ_i δs_i = 0``.  Every other
eigenvalue ``λ`` satisfies ``∏_i G_i(λ) = 1``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from stabtools.core.display import html_table
from stabtools.core.errors import EquilibriumError, ParameterError
from stabtools.core.jsonio import jsonable
from stabtools.core.limits import Limits, check_dense_ring, check_vehicles
from stabtools.core.roots import bisect
from stabtools.linear.criteria import lambda2, long_wave_index, rational_driving
from stabtools.linear.equilibrium import _closed_gap, equilibrium_gap
from stabtools.linear.jacobian import ring_jacobian
from stabtools.linear.linearization import betas
from stabtools.models.attacks import attack_model
from stabtools.models.laws import CarFollowingModel, idm, ovrv

__all__ = [
    "Vehicle",
    "Ring",
    "mixed_ring",
    "RingEquilibrium",
    "ring_equilibrium",
    "ring_jacobian",
    "ring_eigenvalues",
    "RingAnalysis",
    "analyze_ring",
]

HDV, ACC, ATTACKED = "HDV", "ACC", "attacked ACC"


@dataclass(frozen=True)
class Vehicle:
    """One vehicle of a ring: its law, parameter values and class label (``HDV``, ``ACC``, ``attacked ACC``).

    Parameters
    ----------
    model : CarFollowingModel
        The vehicle's law (possibly attacked).
    params : mapping of str to float
        Parameter values overriding the model's defaults (e.g. attack gains).
    label : str, default "HDV"
        Class label used to group results.
    """

    model: CarFollowingModel
    params: Mapping[str, float] = field(default_factory=dict)
    label: str = HDV

    def __post_init__(self):
        object.__setattr__(self, "params", dict(self.model.resolve(self.params)))

    @property
    def length(self) -> float:
        return self.model.length

    @property
    def key(self) -> tuple:
        return (self.model, tuple(sorted(self.params.items())))


@dataclass(frozen=True)
class Ring:
    """Ordered vehicles (index 0 first; vehicle ``i`` follows ``i − 1``) on a ring of ``length`` [m].

    Parameters
    ----------
    vehicles : tuple of Vehicle
        The vehicles in driving order.
    length : float
        Ring circumference ``L`` [m].
    """

    vehicles: tuple[Vehicle, ...]
    length: float

    def __post_init__(self):
        object.__setattr__(self, "vehicles", tuple(self.vehicles))
        if len(self.vehicles) < 2:
            raise ParameterError("a ring needs at least 2 vehicles")
        if not (np.isfinite(self.length) and self.length > 0):
            raise ParameterError(f"The 'length' parameter of the ring must be > 0. Got {self.length!r} instead.")
        if self.free_length <= 0:
            raise EquilibriumError(
                f"impossible ring: {len(self.vehicles)} vehicles of total length {self.vehicle_length:g} m "
                f"do not fit in {self.length:g} m"
            )

    @property
    def size(self) -> int:
        return len(self.vehicles)

    @property
    def vehicle_length(self) -> float:
        return float(sum(v.length for v in self.vehicles))

    @property
    def free_length(self) -> float:
        """``L − Σ l_i`` [m]: the total of all gaps."""
        return float(self.length - self.vehicle_length)

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(v.label for v in self.vehicles)

    def classes(self) -> dict[tuple, list[int]]:
        """Vehicle indices grouped by identical (model, params).

        Returns
        -------
        dict
            ``(model name, sorted params) -> list of vehicle indices``.
        """
        groups: dict[tuple, list[int]] = {}
        for i, veh in enumerate(self.vehicles):
            groups.setdefault(veh.key, []).append(i)
        return groups


def mixed_ring(
    n_vehicles: int = 40,
    length: float = 1400.0,
    *,
    acc_every: int = 5,
    hdv: CarFollowingModel | None = None,
    acc: CarFollowingModel | None = None,
    hdv_params: Mapping[str, float] | None = None,
    acc_params: Mapping[str, float] | None = None,
    attack: str | None = None,
    attack_params: Mapping[str, float] | None = None,
    attacked_every: int = 2,
) -> Ring:
    """The paper's ring layout (§5.1): every ``acc_every``-th vehicle an ACC, the rest human drivers.

    The number of vehicles is checked against :data:`stabtools.core.limits.DEFAULT_LIMITS` ``max_vehicles``.

    Parameters
    ----------
    n_vehicles : int
        ``m`` (paper: 40).
    length : float
        ``L`` [m] (paper: 1400).
    acc_every : int
        Vehicles ``acc_every − 1, 2·acc_every − 1, …`` are ACCs (paper: 5, i.e. 20 %); 0 for an all-human ring.
    hdv, acc : CarFollowingModel
        Default IDM and OVRV with Table 1 parameters.
    hdv_params, acc_params : mapping, optional
        Parameter overrides of the human drivers and of the ACCs.
    attack : {"type1", "type2", "combined"} or None
        Attack applied to every ``attacked_every``-th ACC (ACC number 0, K, 2K, …); paper: half, K = 2.
    attack_params : mapping
        Attack gains (``delta`` [1/s]; ``delta1``, ``delta2`` [-]) and any ACC parameter overrides for attacked ACCs.
    attacked_every : int
        0 attacks no ACC.

    Returns
    -------
    Ring

    Raises
    ------
    ParameterError
        For a bad count, an unknown attack or parameter, or more vehicles than the limits allow.

    Examples
    --------
    >>> from stabtools import mixed_ring
    >>> ring = mixed_ring(40, 1400.0, acc_every=5, attack="type1", attack_params={"delta": 0.06})
    >>> len(ring.vehicles), sorted({v.label for v in ring.vehicles})
    (40, ['ACC', 'HDV', 'attacked ACC'])
    """
    if n_vehicles < 2:
        raise ParameterError(f"The 'vehicles' parameter of the ring must be >= 2. Got {n_vehicles} instead.")
    check_vehicles(n_vehicles, command="mixed_ring", field="n_vehicles")
    if acc_every < 0:
        raise ParameterError(f"The 'acc_every' parameter of the ring must be >= 0. Got {acc_every} instead.")
    if attacked_every < 0:
        raise ParameterError(
            f"The 'attacked_every' parameter of the ring must be >= 0. Got {attacked_every} instead.")
    hdv = hdv or idm()
    acc = acc or ovrv()
    attacked_model = attack_model(acc, attack) if attack else None
    # one (frozen) Vehicle per class, shared by its vehicles: its parameters are resolved once, not per vehicle
    human = Vehicle(hdv, dict(hdv_params or {}), HDV)
    plain = Vehicle(acc, dict(acc_params or {}), ACC) if acc_every else None
    attacked = Vehicle(attacked_model, {**(acc_params or {}), **(attack_params or {})}, ATTACKED) \
        if attacked_model is not None and acc_every and attacked_every else None
    vehicles = []
    n_acc = 0
    for i in range(n_vehicles):
        if acc_every and (i + 1) % acc_every == 0:
            vehicles.append(attacked if attacked is not None and n_acc % attacked_every == 0 else plain)
            n_acc += 1
        else:
            vehicles.append(human)
    return Ring(tuple(vehicles), float(length))


@dataclass(frozen=True)
class RingEquilibrium:
    """Uniform flow of a ring: common speed [m/s], per-vehicle gaps [m] and β's (shape ``(m, 3)``).

    Parameters
    ----------
    speed : float
        Common equilibrium speed [m/s].
    gaps : ndarray, shape (m,)
        Equilibrium gap of each vehicle [m].
    beta : ndarray, shape (m, 3)
        ``(β1 [1/s²], β2 [1/s], β3 [1/s])`` of each vehicle.
    """

    speed: float
    gaps: np.ndarray
    beta: np.ndarray


def _class_gap(veh: Vehicle):
    """``v -> s_e(v)`` [m] of one vehicle class, NaN where no equilibrium exists: the same floats as
    ``equilibrium_gap(veh.model, v, veh.params, strict=False)`` (its closed-form branch, evaluated the same
    way), with the parameters resolved and the closed form looked up once instead of at every call (the
    bisection of :func:`ring_equilibrium` evaluates it about 50 times)."""
    model, values = veh.model, veh.model.resolve(veh.params)
    func = _closed_gap(model).func
    if func is None:  # the numeric root finder: nothing to save per call
        return lambda v: equilibrium_gap(model, v, values, strict=False)
    args = tuple(values[n] for n in model.param_names)
    vmax = np.inf if model.max_speed_param is None else np.asarray(values[model.max_speed_param], dtype=float)

    def gap(v: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"):
            s = np.asarray(func(v, *args), dtype=float) * np.ones(np.broadcast(v, *args).shape)
            s = np.where(np.isfinite(s) & (s > 0), s, np.nan)
        return np.where(~np.isfinite(v) | (v < 0) | (v >= vmax), np.nan, s)

    return gap


#: Largest ``|Σ_i s_e,i(v*) − free length|`` accepted at a root ``v*``, relative to the free length: the sum is
#: continuous through a true equilibrium (a bracket of ~1e-13 m/s leaves a residual far below this), while a
#: sign change where some vehicle's equilibrium gap stops existing (counted as ``inf``) is a jump, not a root.
EQUILIBRIUM_RTOL = 1e-6


class _GapSum:
    """``Σ_i s_e,i(v)`` [m] of a ring (``inf`` where some vehicle has no equilibrium gap), its vehicle classes
    grouped once: one closed-form evaluation per class and call."""

    def __init__(self, ring: Ring):
        classes = list(ring.classes().values())
        self.reps = [ring.vehicles[idx[0]] for idx in classes]
        self.terms = [(len(idx), _class_gap(veh)) for idx, veh in zip(classes, self.reps, strict=True)]
        self.classes = classes

    def __call__(self, speed: np.ndarray) -> np.ndarray:
        total = np.zeros_like(speed)
        for count, gap in self.terms:
            g = gap(speed)
            total = total + count * np.where(np.isnan(g), np.inf, g)
        return total

    def speed_ceiling(self) -> float:
        """The smallest ``max_speed_param`` of the ring's vehicles [m/s], at most 1000."""
        ceil = 1.0e3
        for veh in self.reps:
            if veh.model.max_speed_param is not None:
                ceil = min(ceil, float(veh.params[veh.model.max_speed_param]))
        return ceil


def ring_equilibrium(ring: Ring, *, xtol: float = 1e-13) -> RingEquilibrium:
    """Common equilibrium speed from ``Σ_i s_e,i(v) = L − Σ_i l_i``, by bracketing and bisection.

    The root is accepted only where the gaps add up to the free length (:data:`EQUILIBRIUM_RTOL`): a speed
    where the sum jumps past it because some vehicle's equilibrium gap stops existing (e.g. a Type I gain
    ``δ > τ k1`` shrinking an attacked ACC's gap to zero) is no equilibrium.

    Raises
    ------
    EquilibriumError
        If the vehicles' standstill gaps already exceed the free length, or no speed solves the constraint.

    Parameters
    ----------
    ring : Ring
        The ring.
    xtol : float, default 1e-13
        Absolute tolerance of the speed root [m/s].

    Returns
    -------
    RingEquilibrium
    """
    target = ring.free_length
    total_gap = _GapSum(ring)
    ceil = total_gap.speed_ceiling()
    grid = np.concatenate([[0.0], np.geomspace(1e-6, ceil, 400)[:-1], [ceil * (1 - 1e-12)]])
    total = total_gap(grid)
    if not np.isfinite(total[0]) and not np.isfinite(total_gap(grid[1:2])[0]):
        raise EquilibriumError("no equilibrium gap at standstill for some vehicle of the ring")
    lo_val = total[0] if np.isfinite(total[0]) else total_gap(grid[1:2])[0]
    if lo_val > target:
        raise EquilibriumError(
            f"impossible ring: at standstill the gaps need {lo_val:g} m but only {target:g} m are free"
        )
    above = np.nonzero(total >= target)[0]
    if above.size == 0:
        raise EquilibriumError(
            f"no equilibrium: even at {grid[-1]:g} m/s the gaps total {total[-1]:g} m < {target:g} m free")
    j = int(above[0])
    speed = float(bisect(lambda v: total_gap(v) - target, np.array([grid[max(j - 1, 0)]]),
                         np.array([grid[j]]), steps=200, atol=xtol, rtol=xtol, check_bracket=False)[0])
    with np.errstate(all="ignore"):
        at = float(total_gap(np.array([speed]))[0])
    if not abs(at - target) <= EQUILIBRIUM_RTOL * max(target, 1.0):
        below = float(np.max(total[:j], initial=lo_val))
        raise EquilibriumError(
            f"no equilibrium: up to {speed:.6g} m/s the gaps total at most {below:g} m < {target:g} m free, and "
            "above it some vehicle has no positive equilibrium gap")
    gaps = np.empty(ring.size)
    beta = np.empty((ring.size, 3))
    for idx, veh in zip(total_gap.classes, total_gap.reps, strict=True):
        g = float(equilibrium_gap(veh.model, speed, veh.params))
        gaps[idx] = g
        beta[idx] = betas(veh.model, g, speed, veh.params)
    return RingEquilibrium(float(speed), gaps, beta)


def ring_eigenvalues(beta: np.ndarray, *, exclude_neutral: bool = True) -> np.ndarray:
    """Eigenvalues [1/s] of the ring Jacobian, sorted by decreasing real part.

    With ``exclude_neutral`` the Jacobian is restricted to ``Σ δs_i = 0`` (an invariant subspace, since
    ``Σ ṡ_i = 0``), which removes exactly the one neutral (zero) eigenvalue.

    Parameters
    ----------
    beta : ndarray, shape (m, 3)
        ``(β1 [1/s²], β2 [1/s], β3 [1/s])`` of each vehicle, in ring order.
    exclude_neutral : bool, default True
        Remove the neutral translation eigenvalue exactly.

    Returns
    -------
    ndarray of complex
        ``2m − 1`` eigenvalues (``2m`` without ``exclude_neutral``) [1/s].
    """
    from scipy.linalg import eigvals, null_space  # noqa: PLC0415 - loaded on use (startup time)

    jac = ring_jacobian(beta)
    if exclude_neutral:
        m = jac.shape[0] // 2
        w = np.zeros((1, 2 * m))
        w[0, :m] = 1.0
        q = null_space(w)
        jac = q.T @ jac @ q
    ev = eigvals(jac)
    return ev[np.argsort(-ev.real, kind="stable")]


@dataclass(frozen=True)
class RingAnalysis:
    """Linear stability of a ring at its uniform flow.

    Attributes
    ----------
    speed : float
        Common equilibrium speed [m/s].
    gaps : ndarray
        Equilibrium gaps [m], per vehicle.
    labels : tuple of str
    beta : ndarray, shape (m, 3)
    lambda2 : ndarray
        Each vehicle's own λ2 (eq. 3.2).
    eigenvalues : ndarray
        Without the neutral mode, by decreasing real part [1/s].
    max_real_eig : float
        Largest real part [1/s]: the predicted growth (> 0) or decay rate of the least stable mode.
    long_wave_index : float
        Mean ``K_i/β1,i²`` (positive: long-wave unstable platoon; see
        :func:`~stabtools.linear.criteria.long_wave_index`).
    rdc_ok : ndarray of bool
    """

    speed: float
    gaps: np.ndarray
    labels: tuple[str, ...]
    beta: np.ndarray
    lambda2: np.ndarray
    eigenvalues: np.ndarray
    max_real_eig: float
    long_wave_index: float
    rdc_ok: np.ndarray

    @property
    def stable(self) -> bool:
        """All non-neutral eigenvalues in the open left half-plane."""
        return bool(self.max_real_eig < 0)

    @property
    def dominant_frequency(self) -> float:
        """``|Im λ|`` [rad/s] of the least stable mode."""
        return float(abs(self.eigenvalues[0].imag))

    def by_class(self, values: Sequence) -> dict[str, list]:
        """Group per-vehicle ``values`` by class label (first occurrence order).

        Parameters
        ----------
        values : sequence
            One value per vehicle.

        Returns
        -------
        dict of str to list
        """
        out: dict[str, list] = {}
        for lab, val in zip(self.labels, values, strict=True):
            out.setdefault(lab, []).append(val)
        return out

    def state_space(self):
        """The ring's linearisation as a python-control ``StateSpace`` (states ``s0 …``, ``v0 …``).

        Returns
        -------
        control.StateSpace
            See :func:`~stabtools.linear.systems.ring_state_space`; its poles are :attr:`eigenvalues` plus the
            neutral eigenvalue 0 (ring length conservation).
        """
        from stabtools.linear.systems import ring_state_space

        return ring_state_space(self.beta)

    def summary(self) -> dict:
        """JSON-ready summary; per-class quantities keyed by label.

        Returns
        -------
        dict
            Speed [m/s], stability, the growth rate [1/s], the long-wave index and per-class gaps, β and λ2.
        """
        gaps = {k: float(np.mean(v)) for k, v in self.by_class(self.gaps).items()}
        lam = {k: float(np.mean(v)) for k, v in self.by_class(self.lambda2).items()}
        counts = {k: len(v) for k, v in self.by_class(self.gaps).items()}
        return {
            "vehicles": len(self.labels),
            "counts": counts,
            "equilibrium_speed": self.speed,
            "gaps": gaps,
            "per_vehicle_lambda2": lam,
            "max_real_eig": float(self.max_real_eig),
            "dominant_frequency": self.dominant_frequency,
            "long_wave_index": float(self.long_wave_index),
            "rdc_ok": bool(np.all(self.rdc_ok)),
            "stable": self.stable,
        }

    def _repr_markdown_(self) -> str:
        counts = ", ".join(f"{n} {k}" for k, n in self.summary()["counts"].items())
        return (f"**Ring of {len(self.labels)} vehicles** ({counts}): v* = {self.speed:.4g} m/s, "
                f"max Re λ = {self.max_real_eig:.4g} 1/s → {'stable' if self.stable else 'unstable'}")

    def to_dict(self) -> dict:
        """Strict-JSON-ready dict: :meth:`summary` (per class) plus the per-vehicle arrays and the eigenvalues.

        :meth:`summary` stays the compact per-class view that ``stabtools ring --json`` prints.

        Returns
        -------
        dict
            The :meth:`summary` keys, then ``per_vehicle`` (``labels``, ``gap`` [m], ``beta``, ``lambda2``,
            ``rdc_ok``) and ``eigenvalues`` [1/s] as ``{"real", "imag"}`` pairs (neutral mode excluded); through
            :func:`stabtools.core.jsonio.jsonable` (non-finite numbers are ``None``).
        """
        per_vehicle = {"labels": list(self.labels), "gap": self.gaps, "beta": self.beta, "lambda2": self.lambda2,
                       "rdc_ok": self.rdc_ok}
        return jsonable({**self.summary(), "per_vehicle": per_vehicle,
                         "eigenvalues": [complex(e) for e in self.eigenvalues]})

    def _repr_html_(self) -> str:
        d = self.summary()
        rows = [("vehicles", ", ".join(f"{n} {k}" for k, n in d["counts"].items())),
                ("equilibrium speed v* [m/s]", self.speed)]
        rows += [(f"gap of {k} [m]", v) for k, v in d["gaps"].items()]
        rows += [(f"λ2 of {k}", v) for k, v in d["per_vehicle_lambda2"].items()]
        rows += [("max Re λ [1/s]", self.max_real_eig), ("dominant frequency [rad/s]", self.dominant_frequency),
                 ("long-wave index", self.long_wave_index), ("stable", self.stable)]
        return html_table(f"ring of {len(self.labels)} vehicles", rows)

    def plot(self, ax=None, *, label: str = "ring"):
        """The eigenvalues in the complex plane (neutral translation mode removed).

        Drawn by :func:`stabtools.plotting.systems.ring_eigenvalue_plot`.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw on (default: a new figure); draw several rings on one axes to compare them.
        label : str, default "ring"
            Legend label.

        Returns
        -------
        matplotlib.axes.Axes
            The axes drawn on.
        """
        from stabtools.plotting.systems import ring_eigenvalue_plot

        fig = ring_eigenvalue_plot({label: self.eigenvalues}, ax=ax)
        return ax if ax is not None else fig.axes[0]


def analyze_ring(ring: Ring, *, limits: Limits | None = None) -> RingAnalysis:
    """Equilibrium, per-vehicle λ2, Jacobian eigenvalues and the long-wave index of ``ring``.

    Parameters
    ----------
    ring : Ring
        The ring (vehicles in order, length [m]).
    limits : Limits, optional
        Resource limits (:class:`~stabtools.core.limits.Limits`); the dense ``2m × 2m`` eigen-solve is refused
        before it starts when ``m > limits.max_dense_vehicles`` (default 1,000).

    Returns
    -------
    RingAnalysis
        Equilibrium speed [m/s] and gaps [m], β per vehicle, λ2 per vehicle (eq. 3.2), the eigenvalues
        without the neutral mode [1/s], the long-wave index and the RDC verdicts.

    Raises
    ------
    EquilibriumError
        If the ring has no uniform-flow equilibrium.
    ParameterError
        If the ring is too large for a dense eigen-solve under ``limits``.

    Examples
    --------
    >>> from stabtools import analyze_ring, mixed_ring
    >>> res = analyze_ring(mixed_ring(40, 1400.0, acc_every=5))   # the paper's ring (§5.1)
    >>> res.stable, round(res.speed, 3)
    (False, 13.917)
    """
    check_dense_ring(ring.size, limits=limits, command="analyze_ring", field="ring.size")
    eq = ring_equilibrium(ring)
    ev = ring_eigenvalues(eq.beta)
    b1, b2, b3 = eq.beta.T
    rdc = np.array([rational_driving(*b).ok for b in eq.beta])
    return RingAnalysis(
        eq.speed,
        eq.gaps,
        ring.labels,
        eq.beta,
        lambda2(b1, b2, b3),
        ev,
        float(ev[0].real),
        float(long_wave_index(b1, b2, b3)),
        rdc,
    )
