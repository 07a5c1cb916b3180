"""The frozen dataclasses of a scenario spec's sections, each field declaring its TOML key once.

Owns :class:`ModelSpec`, :class:`RingSpec`, :class:`ScheduleSpec`, :class:`AttackSpec`, :class:`PerturbationSpec`,
:class:`SimulationSpec`, the keys that are not fields (:data:`TOP_KEYS`, :data:`MODEL_EXTRA_KEYS`,
:data:`ATTACK_VALUE_KEYS`) and the schema constants (:data:`ATTACK_PARAMS`, :data:`SCHEMA_VERSION`).  Every
default, unit, constraint and description of these sections is written here, in
:func:`~stabtools.report.spec_fields.key`; ``api=`` names the public API parameter a value feeds (a test checks
that the defaults agree).  The ``[analyses.*]`` and ``[report]`` records (:class:`SingleVehicleSpec` …
:class:`PredictionSpec`, :class:`EnergySpec`, :class:`AnalysesSpec`, :class:`ReportSpec`) and their constants
(:data:`ANALYSES`, :data:`BASE_SIZE`, :data:`ENERGY_MODEL_NAMES`, :data:`VEHICLE_CLASSES`) live in
:mod:`stabtools.report.spec_analyses` and are re-exported here, so ``spec_types.__all__`` lists every section.
The :class:`~stabtools.report.spec.Scenario` that holds these sections lives in :mod:`stabtools.report.spec`.

May import: :mod:`stabtools.linear.ring` (vehicle labels), :mod:`stabtools.models.laws` (types),
:mod:`stabtools.report.spec_fields`, :mod:`stabtools.report.spec_analyses`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from stabtools.linear.ring import ACC, ATTACKED, HDV
from stabtools.models.laws import CarFollowingModel
from stabtools.report import spec_analyses
from stabtools.report.spec_analyses import (
    _EXP,
    _TTC,
    _VAL,
)
from stabtools.report.spec_analyses import ANALYSES as ANALYSES
from stabtools.report.spec_analyses import BASE_SIZE as BASE_SIZE
from stabtools.report.spec_analyses import ENERGY_MODEL_NAMES as ENERGY_MODEL_NAMES
from stabtools.report.spec_analyses import VEHICLE_CLASSES as VEHICLE_CLASSES
from stabtools.report.spec_analyses import AnalysesSpec as AnalysesSpec
from stabtools.report.spec_analyses import EnergySpec as EnergySpec
from stabtools.report.spec_analyses import FundamentalDiagramSpec as FundamentalDiagramSpec
from stabtools.report.spec_analyses import MixedRingSpec as MixedRingSpec
from stabtools.report.spec_analyses import PredictionSpec as PredictionSpec
from stabtools.report.spec_analyses import RegionsSpec as RegionsSpec
from stabtools.report.spec_analyses import ReportSpec as ReportSpec
from stabtools.report.spec_analyses import SimulationsSpec as SimulationsSpec
from stabtools.report.spec_analyses import SingleVehicleSpec as SingleVehicleSpec
from stabtools.report.spec_analyses import TTCTableSpec as TTCTableSpec
from stabtools.report.spec_analyses import WorstCaseSpec as WorstCaseSpec
from stabtools.report.spec_fields import DERIVED, Key, key

__all__ = [
    *spec_analyses.__all__, "ModelSpec", "RingSpec", "ScheduleSpec", "AttackSpec", "PerturbationSpec",
    "SimulationSpec", "SweepSpec", "SWEEP_ATTACKS", "SWEEP_ENERGY",
    "ATTACK_PARAMS", "SCHEMA_VERSION", "TOP_KEYS", "MODEL_EXTRA_KEYS", "ATTACK_VALUE_KEYS",
]

#: Attack parameters of each attack class (eq. 2.7, 2.11; Remark 4.1).
ATTACK_PARAMS: dict[str, tuple[str, ...]] = {
    "type1": ("delta",),
    "type2": ("delta1", "delta2"),
    "combined": ("delta", "delta1", "delta2"),
}

#: The only schema version.
SCHEMA_VERSION = 1

_TRAJ = f"{_EXP}.type1_trajectories"
_RING = "stabtools.mixed_ring"

#: The top-level keys of a spec.
TOP_KEYS: tuple[Key, ...] = (
    Key("schema", "int", "integer", doc="schema version; only 1 exists", default=SCHEMA_VERSION),
    Key("models", "table", "table of tables", doc="`[models.<name>]`, see below", default_text="built-ins"),
    Key("ring", "table", doc="the ring road", default_text="see below"),
    Key("attacks", "array", "array of tables", doc="`[[attacks]]`, see below", default=()),
    Key("simulation", "table", doc="integrator and initial condition", default_text="see below"),
    Key("analyses", "table", doc="which analyses to run, and their sizes", default_text="all enabled"),
    Key("report", "table", doc="title, formats, size", default_text="see below"),
    Key("sizes", "table", "table of tables", doc="`[sizes.<name>]`: partial specs merged over the base for "
        "that size", default_text="none"),
    Key("sweep", "table", doc="a parameter sweep of the spec's ring, see below", default_text="none"),
)


@dataclass(frozen=True)
class ModelSpec:
    """One ``[models.<name>]`` table, with the validated model built from it.

    Attributes
    ----------
    name : str
        The table name (what ``ring.hdv`` / ``ring.acc`` refer to).
    model : CarFollowingModel
        The built model; its defaults are the spec's parameter values.
    builtin : str or None
        Built-in model name (TOML ``model = "idm"``), or None for a custom ``expression``.
    expression : str or None
        The custom acceleration law [m/s²].
    params : dict
        Parameter values given in the spec (overrides of a built-in's defaults).
    length : float
        Vehicle length [m].
    description : str
        Shown in the report.
    units, domains : dict
        Custom only: parameter units, and exclusive bounds ``(lower, upper)`` (None: unbounded).
    max_speed_param : str or None
        Custom only: the parameter bounding the equilibrium speed.
    """

    name: str = key(kind=DERIVED, doc="the table name")
    model: CarFollowingModel = field(repr=False)
    builtin: str | None = key(
        None, kind="str", toml="model", default_text="—",
        doc="a built-in model (`idm`, `ovrv`, `ovm`, `fvdm`); exactly one of `model` / `expression`",
    )
    expression: str | None = key(
        None, kind="str", unit="m/s²", default_text="—",
        doc="a custom acceleration law in `s` (gap), `dv` (= v_leader − v), `v` and the names in `params`, "
        "parsed by the safe parser (`+ - * / **`, `sqrt exp log tanh sinh cosh sin cos atan abs min max`, `pi`)",
    )
    params: dict = key(
        kind="any", type="table name → float", unit="per parameter", default_factory=dict,
        doc="built-in: overrides of the defaults (checked against each parameter's domain); custom: every "
        "parameter the expression uses, with its value",
    )
    length: float = key(
        5.0, kind="float", unit="m", ge=0.0, api=(("stabtools.custom_model", "length"),),
        default_text="5.0 (built-in: the model's)", doc="vehicle length",
    )
    description: str = key("", kind="str", doc="shown in the report")
    units: dict = key(kind="any", type="table name → string", default_factory=dict,
                      doc="custom only: parameter units (documentation)")
    domains: dict = key(
        kind="any", type="table name → [lower, upper]", default_text="unbounded", default_factory=dict,
        doc="custom only: exclusive bounds, `-inf`/`inf` for none; the values in `params` are checked",
    )
    max_speed_param: str | None = key(
        None, kind="str", doc="custom only: a parameter bounding the equilibrium speed (like IDM's `v0`)"
    )


#: ``[models.<name>]`` keys that are not ModelSpec fields (none today; kept for symmetry with attacks).
MODEL_EXTRA_KEYS: tuple[Key, ...] = ()


@dataclass(frozen=True)
class RingSpec:
    """``[ring]``: the paper's ring road (§5.1).

    Attributes
    ----------
    vehicles : int
        ``m`` (paper: 40).
    length : float
        ``L`` [m] (paper: 1400).
    hdv, acc : str
        Model names (``[models.<name>]`` or built-ins).
    acc_every : int or None
        Every ``acc_every``-th vehicle is an ACC (paper: 5); 0: all human.  None when ``acc_share`` is given.
    acc_share : float or None
        Share of ACCs, evenly spread (alternative to ``acc_every``).
    attacked_every : int
        ACC number 0, K, 2K, … is attacked (paper: 2, i.e. half); 0 attacks none.
    initial_gap : float
        Uniform initial bumper-to-bumper gap [m] (paper: 30); the default fills the ring uniformly.
    speed_limit : float
        [m/s] (paper: 30).
    acc_indices, attacked_indices : tuple of int
        Vehicle indices (vehicle ``i`` follows ``i − 1``), derived.
    """

    vehicles: int = key(40, kind="int", ge=2, api=((_RING, "n_vehicles"),),
                        doc="number of vehicles m (vehicle i follows i − 1; vehicle 0 follows m − 1)")
    length: float = key(1400.0, kind="float", unit="m", gt=0.0, api=((_RING, "length"),),
                        doc="ring length L; the vehicles must fit (Σ lᵢ < L)")
    hdv: str = key("idm", kind="str", doc="model of the human drivers (a `[models]` name or a built-in)")
    acc: str = key("ovrv", kind="str", doc="model of the ACCs")
    acc_every: int | None = key(
        5, kind="int", ge=0, api=((_RING, "acc_every"),),
        doc="vehicles `acc_every − 1, 2·acc_every − 1, …` are ACCs; 0: all human. Not with `acc_share`",
    )
    acc_share: float | None = key(
        None, kind="float", ge=0.0, le=1.0, default_text="—",
        doc="share of ACCs, evenly spread (ACC k at index ⌊(k+1)m/n⌋ − 1); `acc_share × vehicles` must be whole",
    )
    attacked_every: int = key(
        2, kind="int", ge=0, api=((_RING, "attacked_every"),),
        doc="ACC number 0, K, 2K, … is attacked (2: alternate ACCs, half, as in the paper); 0: none",
    )
    initial_gap: float = key(
        30.0, kind="float", unit="m", gt=0.0, default_text="fills the ring",
        doc="uniform initial bumper-to-bumper gap; must satisfy Σ lᵢ + m·gap = L",
    )
    speed_limit: float = key(
        30.0, kind="float", unit="m/s", gt=0.0, allow_inf=True,
        api=(("stabtools.simulate", "v_max"), (_TTC, "v_max"), (_TRAJ, "v_max")),
        doc="speeds are clamped to [0, speed_limit] in simulations",
    )
    acc_indices: tuple[int, ...] = key((), kind=DERIVED, doc="ACC vehicle indices")
    attacked_indices: tuple[int, ...] = key((), kind=DERIVED, doc="attacked ACC vehicle indices")

    @property
    def labels(self) -> tuple[str, ...]:
        """``HDV`` / ``ACC`` / ``attacked ACC`` per vehicle."""
        acc, att = set(self.acc_indices), set(self.attacked_indices)
        return tuple(ATTACKED if i in att else ACC if i in acc else HDV for i in range(self.vehicles))


_SCHED = "stabtools.PiecewiseUniformSchedule"


@dataclass(frozen=True)
class ScheduleSpec:
    """When and how an attack acts (issue 4: constant or a bounded piecewise-uniform process).

    Attributes
    ----------
    kind : {"constant", "piecewise_uniform"}
    start, stop : float
        Attack active for ``start <= t < stop`` [s].
    lo, hi : dict
        Per attack parameter, the interval the piecewise-uniform process draws from.
    hold : float or None
        Hold period of each drawn value [s].
    seed : int or None
        Seed of the process (default: ``simulation.seed``).
    """

    kind: str = key(
        "constant", kind="str", choices=("constant", "piecewise_uniform"),
        doc="`constant` (the attack's values) or `piecewise_uniform` (a bounded, distribution-free δ(t): a "
        "value drawn uniformly in [lo, hi] every `hold` seconds)",
    )
    start: float = key(0.0, kind="float", unit="s", ge=0.0, api=((_SCHED, "start"),),
                       doc="attack active from `start`")
    stop: float = key(math.inf, kind="float", unit="s", type="float > start or `inf`", allow_inf=True,
                      api=((_SCHED, "stop"),), doc="… until `stop`")
    lo: dict = key(
        kind="any", toml="lo", type="float, or table param → float", unit="as the parameter",
        default_factory=dict, default_text="**required** (piecewise)",
        doc="lower bound of the process; a float applies to every parameter of the class",
    )
    hi: dict = key(kind="any", type="float, or table param → float", unit="as the parameter",
                   default_factory=dict, default_text="**required** (piecewise)", doc="upper bound of the process")
    hold: float | None = key(None, kind="float", unit="s", gt=0.0, default_text="**required** (piecewise)",
                             doc="hold period")
    seed: int | None = key(None, kind="int", ge=0, default_text="`simulation.seed`", doc="seed of the process")


@dataclass(frozen=True)
class AttackSpec:
    """One ``[[attacks]]`` table.

    Attributes
    ----------
    name : str
        Referenced by ``analyses.*.attacks``.
    attack : {"type1", "type2", "combined"}
        The attack class (TOML key ``attack``; ``class`` before 0.2).  ``kind`` is a read-only alias of this
        field, kept for one release (removed in 0.3).
    axes : dict
        Values per attack parameter as given (ranges expanded).
    combine : {"product", "zip"}
        How the axes combine into settings.
    settings : tuple of dict
        The constant attack settings, e.g. ``({"delta": -0.1}, {"delta": 0.0}, …)``; empty for a
        bounds-only or piecewise-uniform attack.
    bounds : dict
        Per parameter ``(lo, hi)`` box for regions and worst cases.
    schedule : ScheduleSpec
    description : str
    """

    name: str = key(kind="str", default_text='`"<attack>-<index>"`',
                    doc="unique; analyses refer to attacks by name")
    attack: str = key(
        kind="str", choices=tuple(ATTACK_PARAMS),
        doc="`type1` (f + δ·v, eq. 2.7), `type2` (f(s(1+δ1), dv(1+δ2), v), eq. 2.11) or `combined` (both, "
        "Remark 4.1)",
    )
    axes: dict = key(kind=DERIVED, default_factory=dict, doc="values per attack parameter")
    combine: str = key(
        "product", kind="str", choices=("product", "zip"),
        doc="how the parameters' values form settings: `product` (every combination) or `zip` (element-wise; "
        "equal lengths, a single value is repeated)",
    )
    settings: tuple = key((), kind=DERIVED, doc="the constant settings")
    bounds: dict = key(
        kind="any", type="table param → [lower, upper]", unit="as the parameter", default_factory=dict,
        default_text="none", doc="the box for attack regions and worst cases (lower ≥ −1 for δ1, δ2)",
    )
    schedule: ScheduleSpec = key(kind="table", default_factory=ScheduleSpec, default_text="constant",
                                 doc="see below")
    description: str = key("", kind="str", doc="shown in the report")

    @property
    def kind(self) -> str:
        """The attack class: the former name of :attr:`attack` (a read-only alias, removed in 0.3)."""
        return self.attack

    @property
    def params(self) -> tuple[str, ...]:
        """The attack parameters of this class."""
        return ATTACK_PARAMS[self.attack]

    @property
    def stochastic(self) -> bool:
        """True for a piecewise-uniform (non-constant) schedule."""
        return self.schedule.kind != "constant"


#: The value keys of ``[[attacks]]`` (they fill :attr:`AttackSpec.axes`).
ATTACK_VALUE_KEYS: tuple[Key, ...] = (
    Key("delta", "values", "values", "1/s", "Type I gain δ (type1, combined)", default_text="—"),
    Key("delta1", "values", "values > −1", "–", "Type II gap factor δ1 (type2, combined)", default_text="—"),
    Key("delta2", "values", "values > −1", "–", "Type II relative-speed factor δ2 (type2, combined)",
        default_text="—"),
)


@dataclass(frozen=True)
class PerturbationSpec:
    """``[simulation.perturbation]``: the seeded disturbance added to the initial condition.

    ``speed_dip``: vehicle ``vehicle`` starts ``amplitude`` [m/s] slower; ``gap_noise``: every gap gets
    Gaussian noise of standard deviation ``amplitude`` [m], mean removed (total kept); ``none``.

    Parameters
    ----------
    kind : {"speed_dip", "gap_noise"}
        The disturbance.
    vehicle : int, default 0
        Index of the perturbed vehicle (``speed_dip``).
    amplitude : float, default 1.0
        Speed dip [m/s] or gap-noise amplitude [m].
    """

    kind: str = key("speed_dip", kind="str", choices=("speed_dip", "gap_noise", "none"),
                    doc="`speed_dip`, `gap_noise` or `none`")
    vehicle: int = key(0, kind="int", ge=0, type="integer in [0, vehicles)", api=((_TTC, "initial.dip_vehicle"),),
                       doc="the dipping vehicle (`speed_dip`)")
    amplitude: float = key(
        1.0, kind="float", unit="m/s or m", ge=0.0, api=((_TTC, "initial.dip"), (_TRAJ, "initial.dip")),
        doc="speed dip [m/s], or the standard deviation [m] of Gaussian gap noise with its mean removed (total "
        "length kept; < `ring.initial_gap`)",
    )


_SIM_API = ("stabtools.simulate", _TTC, _TRAJ)


@dataclass(frozen=True)
class SimulationSpec:
    """``[simulation]``: integrator, horizon and initial condition (all unstated by the paper but the gaps).

    ``initial_speed`` is the common initial speed [m/s] of vehicles starting at the uniform gap
    ``ring.initial_gap`` (``"equilibrium"``: the ring's uniform-flow speed v*, as
    ``InitialCondition(kind="uniform", speed=None)``); ``warmup`` [s] is excluded from statistics.

    Parameters
    ----------
    dt : float, default 0.1
        Time step [s].
    duration : float, default 1800.0
        Horizon [s].
    scheme : {"euler", "ballistic"}
        Integrator.
    warmup : float, default 300.0
        Excluded start of the run [s].
    record_every : int, default 10
        Steps between recorded samples.
    seed : int, default 0
        Random seed of the perturbation and schedules.
    initial_speed : float or "equilibrium"
        Common initial speed [m/s].
    perturbation : PerturbationSpec
        The initial disturbance.
    """

    dt: float = key(0.1, kind="float", unit="s", gt=0.0, api=tuple((f, "dt") for f in (*_SIM_API, _VAL)),
                    doc="time step")
    duration: float = key(1800.0, kind="float", unit="s", type="float ≥ dt", gt=0.0,
                          api=((_TTC, "duration"), (_TRAJ, "duration")), doc="horizon")
    scheme: str = key("euler", kind="str", choices=("euler", "ballistic"),
                      api=tuple((f, "scheme") for f in (*_SIM_API, _VAL)),
                      doc="`euler` (forward Euler, the reference) or `ballistic` (semi-implicit)")
    warmup: float = key(300.0, kind="float", unit="s", type="float in [0, duration)", ge=0.0,
                        api=((_TTC, "warmup"), (_TRAJ, "warmup")),
                        doc="excluded from TTC and oscillation statistics")
    record_every: int = key(10, kind="int", unit="steps", ge=1,
                            doc="trajectory decimation (10 steps of 0.1 s: the API's `record_every = 1.0` s)")
    seed: int = key(0, kind="int", ge=0, api=tuple((f, "seed") for f in (*_SIM_API, _VAL)),
                    doc="seed of every random draw")
    initial_speed: float | str = key(
        "equilibrium", kind="any", unit="m/s", type='float in [0, speed_limit] or `"equilibrium"`',
        doc="initial speed of every vehicle, all starting at the uniform gap `ring.initial_gap` (`equilibrium`: "
        "the ring's uniform-flow speed v*, not its equilibrium gaps)",
    )
    perturbation: PerturbationSpec = key(kind="table", default_factory=PerturbationSpec,
                                         default_text="a 1 m/s speed dip of vehicle 0",
                                         doc="the seeded disturbance of the initial condition:")


#: ``sweep.attack`` values (:data:`stabtools.studies.sweep_scenarios.ATTACK_GAINS` plus ``none``).
SWEEP_ATTACKS = ("none", "type1", "type2", "combined")
#: ``sweep.energy`` values.
SWEEP_ENERGY = ("none", "vt-cpfm", "vt-cpem")
_SWEEP = "stabtools.studies.sweep.run_sweep"


@dataclass(frozen=True)
class SweepSpec:
    """``[sweep]``: a grid of ring scenarios around the spec's ring, run by :func:`stabtools.studies.sweep.run_sweep`
    (the report section "Parameter sweep").

    Every scenario starts from the spec's ring (vehicles, length, ACC and attacked pattern, built-in models and
    their parameters) with the ``[simulation]`` perturbation and seed, and changes the fields of ``axes``.

    Parameters
    ----------
    enabled : bool
        Run the sweep section.
    axes : dict
        Field → values (a sweep field of :data:`stabtools.studies.sweep_scenarios.FIELDS`, or ``hdv.<param>`` /
        ``acc.<param>``); the scenarios are their cartesian product, last axis fastest.
    attack : str
        The attack of the attacked ACCs (default: from the axes' gains).
    duration, warmup : float
        Horizon and excluded start [s].
    thresholds : tuple of float
        TTC thresholds [s] of the p_r columns.
    threshold : float
        The TTC threshold [s] of the p_r heat map.
    energy : str
        Energy model of the energy columns, or ``"none"``.
    batch_size : int
        Scenarios per simulator call.
    x, y : str
        The axes of the heat maps.
    base : dict
        The sweep fields of the spec's ring (derived).
    """

    enabled: bool = key(True, kind="bool", doc="run the sweep section")
    axes: dict = key(kind="any", type="table field → values", unit="as the field", default_factory=dict,
                     default_text="**required**",
                     doc="the swept fields (`delta`, `delta1`, `delta2`, `penetration`, `acc_every`, "
                     "`attacked_share`, `length`, `seed`, `dip`, `gap_noise`, … or `hdv.<param>` / `acc.<param>`) "
                     "and their values (number, array or range table; names for `attack`, `initial`); the "
                     "scenarios are the cartesian product, last axis fastest")
    attack: str = key("none", kind="str", choices=SWEEP_ATTACKS, default_text="from the axes' gains",
                      doc="attack of the attacked ACCs: `type1` when `delta` is swept, `type2` for `delta1`/"
                      "`delta2`, `combined` for both")
    duration: float | None = key(None, kind="float", unit="s", gt=0.0, default_text="`simulation.duration`",
                                 doc="horizon of every scenario")
    warmup: float | None = key(None, kind="float", unit="s", ge=0.0, type="float in [0, duration)",
                               default_text="`simulation.warmup` (at most duration / 2)",
                               doc="excluded from the TTC samples, mean speed and energy")
    thresholds: tuple = key((1.5, 2.0, 2.5, 3.0, 3.5, 4.0), kind="values", unit="s", gt=0.0,
                            api=((_SWEEP, "ttc_thresholds"),), doc="increasing TTC thresholds of the p_r columns")
    threshold: float | None = key(None, kind="float", unit="s", gt=0.0, default_text="the largest threshold",
                                  doc="the TTC threshold of the p_r heat map (one of `thresholds`)")
    energy: str = key("none", kind="str", choices=SWEEP_ENERGY,
                      doc="energy model of the energy columns (`none`: skipped, cheaper)")
    batch_size: int = key(64, kind="int", ge=1, api=((_SWEEP, "batch_size"),),
                          doc="scenarios per simulator call")
    x: str | None = key(None, kind="str", default_text="the first axis", doc="axis of the heat maps' columns")
    y: str | None = key(None, kind="str", default_text="the second axis",
                        doc="axis of the heat maps' rows (none with one axis); other axes: their largest value "
                        "per cell")
    base: dict = key(kind=DERIVED, default_factory=dict, doc="the sweep fields of the spec's ring")
