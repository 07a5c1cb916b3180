"""The frozen dataclasses of a spec's ``[analyses.*]`` and ``[report]`` tables, each field declaring its key once.

Owns the analysis records (:class:`SingleVehicleSpec` … :class:`PredictionSpec`, :class:`EnergySpec`),
:class:`AnalysesSpec`, :class:`ReportSpec` and their constants (:data:`ANALYSES`, :data:`ENERGY_MODEL_NAMES`,
:data:`VEHICLE_CLASSES`, :data:`BASE_SIZE`).  Every default, unit, constraint and description of these tables
is written here, in :func:`~stabtools.report.spec_fields.key`.  :mod:`stabtools.report.spec_types` (the model,
ring, attack and simulation sections) re-exports every public name of this module, and the
:class:`~stabtools.report.spec.Scenario` that holds the sections lives in :mod:`stabtools.report.spec`.

May import: :mod:`stabtools.linear.ring` (vehicle labels), :mod:`stabtools.report.spec_fields` (never
:mod:`stabtools.report.spec_types`: that module imports this one); :meth:`EnergySpec.energy_model` imports
:mod:`stabtools.sim.energy` when called.
"""

from __future__ import annotations

from dataclasses import dataclass

from stabtools.linear.ring import ACC, ATTACKED, HDV
from stabtools.report.spec_fields import key

__all__ = [
    "SingleVehicleSpec",
    "RegionsSpec",
    "WorstCaseSpec",
    "MixedRingSpec",
    "SimulationsSpec",
    "TTCTableSpec",
    "FundamentalDiagramSpec",
    "PredictionSpec",
    "EnergySpec",
    "AnalysesSpec",
    "ReportSpec",
    "ANALYSES",
    "BASE_SIZE",
    "ENERGY_MODEL_NAMES",
    "VEHICLE_CLASSES",
]

#: Analyses a spec can switch on, in report order.
ANALYSES = (
    "single_vehicle",
    "attack_regions",
    "worst_case",
    "mixed_ring",
    "simulations",
    "ttc_table",
    "fundamental_diagrams",
    "prediction_vs_simulation",
    "energy",
)

#: Energy models of ``[analyses.energy]`` (the names of :data:`stabtools.sim.energy.ENERGY_MODELS`; a test checks
#: they agree).
ENERGY_MODEL_NAMES = ("vt-cpem", "vt-cpfm")
#: Vehicle classes (the labels of :attr:`stabtools.linear.ring.Ring.labels`).
VEHICLE_CLASSES = (HDV, ACC, ATTACKED)

#: Name of the size that is the base spec itself (no ``[sizes.*]`` overlay).
BASE_SIZE = "paper"

_EXP = "stabtools.studies"
_TTC = f"{_EXP}.ttc_table"
_WC = "stabtools"
_VAL = "stabtools.studies.validation.validate_growth"


_ATTACKS_DOC = "names"


def _enabled():
    return key(True, kind="bool", doc="run this analysis")


@dataclass(frozen=True)
class SingleVehicleSpec:
    """β, λ2 (eq. 3.2), RDC and ‖G‖∞ with a Bode plot of each model at ``speed``.

    Parameters
    ----------
    enabled : bool, default True
        Run this analysis.
    models : tuple of str
        Model names (empty: all).
    speed : float or "ring"
        Equilibrium speed [m/s], or ``"ring"`` for the ring's equilibrium speed.
    n_grid : int, default 400
        Points of the log-spaced frequency grid (TOML ``frequencies`` before 0.2).
    frequency_min : float, default 0.001
        Lowest angular frequency [rad/s].
    frequency_max : float, default 10.0
        Highest angular frequency [rad/s].
    """

    enabled: bool = _enabled()
    models: tuple[str, ...] = key(
        (), kind="names", type="array of model names", default_text="`[ring.hdv, ring.acc]`",
        doc="β, λ2 (eq. 3.2), RDC, ‖G‖∞ and Bode magnitude of each model",
    )
    speed: float | str = key("ring", kind="speed", unit="m/s", gt=0.0,
                             doc="operating speed (`ring`: the unattacked ring's equilibrium speed)")
    n_grid: int = key(400, kind="int", ge=2, doc="Bode points, log-spaced over [frequency_min, frequency_max]")
    frequency_min: float = key(1e-3, kind="float", unit="rad/s", gt=0.0, doc="Bode range, lower end")
    frequency_max: float = key(10.0, kind="float", unit="rad/s", type="float > frequency_min",
                               doc="Bode range, upper end")


@dataclass(frozen=True)
class RegionsSpec:
    """Attack regions (Figs 3–4 equivalents) over each attack's bounds.

    Parameters
    ----------
    enabled : bool, default True
        Run this analysis.
    attacks : tuple of str
        Names of the ``[[attacks]]`` it covers (empty: all that apply).
    speed : float or "ring"
        Equilibrium speed [m/s], or ``"ring"`` for the ring's equilibrium speed.
    n_grid : int, default 201
        Grid points per axis (TOML ``resolution`` before 0.2).
    """

    enabled: bool = _enabled()
    attacks: tuple[str, ...] = key((), kind="names", type=_ATTACKS_DOC, default_text="attacks with `bounds`",
                                   doc="destabilising / degrading sets over each attack's bounds (Figs 3–4)")
    speed: float | str = key("ring", kind="speed", unit="m/s", gt=0.0, doc="operating speed")
    n_grid: int = key(201, kind="int", unit="points per axis", ge=3,
                      api=(("stabtools.type2_region", "n_grid"),),
                      doc="grid of the Type II regions and of the plots")


@dataclass(frozen=True)
class WorstCaseSpec:
    """Worst admissible and stealthiest destabilising attacks (casadi), boundary tracing, minimal budget.

    Parameters
    ----------
    enabled : bool, default True
        Run this analysis.
    attacks : tuple of str
        Names of the ``[[attacks]]`` it covers (empty: all that apply).
    speed : float or "ring"
        Equilibrium speed [m/s], or ``"ring"`` for the ring's equilibrium speed.
    rdc_margin : float, default 1e-6
        Margin ε of the RDC [1/s², 1/s].
    n_grid : int, default 200
        Points of each traced boundary (TOML ``boundary_points`` before 0.2).
    budget_speeds : tuple of float
        Speeds [m/s] of the minimal-budget curve.
    """

    enabled: bool = _enabled()
    attacks: tuple[str, ...] = key((), kind="names", type=_ATTACKS_DOC, default_text="attacks with `bounds`",
                                   doc="worst admissible and stealthiest destabilising attacks (casadi)")
    speed: float | str = key("ring", kind="speed", unit="m/s", gt=0.0, doc="operating speed")
    rdc_margin: float = key(
        1e-6, kind="float", unit="1/s", ge=0.0, doc="ε of the RDC constraints",
        api=tuple((f"{_WC}.{f}", "rdc_margin") for f in (
            "worst_attack", "stealthiest_attack", "minimal_budget", "trace_boundary", "worst_ring_attack")),
    )
    n_grid: int = key(200, kind="int", ge=2, api=((f"{_WC}.trace_boundary", "n_grid"),),
                      doc="points of the traced λ2 = 0 boundary")
    budget_speeds: tuple[float, ...] = key((5.0, 10.0, 15.0, 20.0, 25.0), kind="values", unit="m/s",
                                           gt=0.0, doc="speeds of the minimal-budget curve")


@dataclass(frozen=True)
class MixedRingSpec:
    """Ring eigenvalues vs attack value (prediction for the mixed ring).

    Parameters
    ----------
    enabled : bool, default True
        Run this analysis.
    attacks : tuple of str
        Names of the ``[[attacks]]`` it covers (empty: all that apply).
    n_grid : int, default 61
        Sweep points per attack gain (TOML ``points`` before 0.2).
    claims_duration : float, default 3600.0
        Horizon [s] of the long runs that re-examine the paper's oscillation claims (§5.2.1, §5.3.1).
    claims_warmup : float, default 300.0
        Start [s] of their post-transient speed-spread window.
    """

    enabled: bool = _enabled()
    attacks: tuple[str, ...] = key((), kind="names", type=_ATTACKS_DOC,
                                   default_text="attacks with bounds or values",
                                   doc="ring eigenvalues vs the attack (largest real part)")
    n_grid: int = key(61, kind="int", ge=2, doc="sweep points over the bounds")
    claims_duration: float = key(
        3600.0, kind="float", unit="s", gt=0.0, api=(("stabtools.studies.claims.long_horizon_evidence", "duration"),),
        doc="horizon of the long runs (the `simulations` settings) that re-examine the §5.2.1/§5.3.1 claims")
    claims_warmup: float = key(
        300.0, kind="float", unit="s", ge=0.0, type="float in [0, claims_duration)",
        api=(("stabtools.studies.claims.long_horizon_evidence", "warmup"),),
        doc="start of their post-transient speed-spread window")


@dataclass(frozen=True)
class SimulationsSpec:
    """Space-time diagrams (Figs 6 and 8).

    Parameters
    ----------
    enabled : bool, default True
        Run this analysis.
    attacks : tuple of str
        Names of the ``[[attacks]]`` it covers (empty: all that apply).
    """

    enabled: bool = _enabled()
    attacks: tuple[str, ...] = key((), kind="names", type=_ATTACKS_DOC,
                                   default_text="attacks with values or a schedule",
                                   doc="space-time diagrams (Figs 6, 8)")


@dataclass(frozen=True)
class TTCTableSpec:
    """Risk ratio p_r at TTC thresholds (Table 2).

    Parameters
    ----------
    enabled : bool, default True
        Run this analysis.
    attacks : tuple of str
        Names of the ``[[attacks]]`` it covers (empty: all that apply).
    thresholds : tuple of float
        TTC thresholds [s].
    samples : {"all", "followers"}
        Which vehicle-steps count.
    """

    enabled: bool = _enabled()
    attacks: tuple[str, ...] = key((), kind="names", type=_ATTACKS_DOC,
                                   default_text="attacks with values or a schedule",
                                   doc="p_r at TTC thresholds (Table 2)")
    thresholds: tuple[float, ...] = key(
        (1.5, 2.0, 2.5, 3.0, 3.5, 4.0), kind="values", unit="s", gt=0.0,
        api=((_TTC, "thresholds"), ("stabtools.simulate", "ttc_thresholds")), doc="TTC thresholds",
    )
    samples: str = key("all", kind="str", choices=("all", "followers_of_attacked"), api=((_TTC, "samples"),),
                       doc="`all` vehicle-steps after the warm-up, or `followers_of_attacked`")


@dataclass(frozen=True)
class FundamentalDiagramSpec:
    """Flow-density diagrams by varying the ring length (Figs 7 and 9).

    Parameters
    ----------
    enabled : bool, default True
        Run this analysis.
    attacks : tuple of str
        Names of the ``[[attacks]]`` it covers (empty: all that apply).
    lengths : tuple of float
        Ring lengths [m] (empty: the default grid).
    duration : float, default 1800.0
        Horizon [s].
    warmup : float, default 300.0
        Excluded start [s].
    """

    enabled: bool = _enabled()
    attacks: tuple[str, ...] = key((), kind="names", type=_ATTACKS_DOC,
                                   default_text="attacks with values or a schedule",
                                   doc="flow vs density by varying L (Figs 7, 9)")
    lengths: tuple[float, ...] = key((), kind="values", unit="m", gt=0.0, default_text="9 lengths from L/3 to 3L",
                                     doc="ring lengths; the vehicles must fit in each")
    duration: float = key(1800.0, kind="float", unit="s", gt=0.0, default_text="`simulation.duration`",
                          doc="horizon of each run")
    warmup: float = key(300.0, kind="float", unit="s", type="float in [0, duration)", ge=0.0,
                        default_text="`simulation.warmup` (≤ duration/2)", doc="excluded from the mean speed")


@dataclass(frozen=True)
class PredictionSpec:
    """Linear prediction (largest ring eigenvalue) vs the growth rate fitted to a simulation.

    Parameters
    ----------
    enabled : bool, default True
        Run this analysis.
    attacks : tuple of str
        Names of the ``[[attacks]]`` it covers (empty: all that apply).
    amplitude : float, default 0.001
        Initial perturbation [m/s].
    duration : float, default 600.0
        Horizon [s].
    tolerance : float, default 0.01
        Relative part of the allowance added to the measured fit bias (the row's tolerance is
        ``|fit bias| + max(tolerance·|map rate|, abs_tolerance)``).
    abs_tolerance : float, default 1e-5
        Absolute part of that allowance [1/s].
    """

    enabled: bool = _enabled()
    attacks: tuple[str, ...] = key((), kind="names", type=_ATTACKS_DOC, default_text="attacks with values",
                                   doc="fitted growth rate vs the largest ring eigenvalue")
    amplitude: float = key(1e-3, kind="float", unit="m/s", gt=0.0, api=((_VAL, "amplitude"),),
                           doc="perturbation of the equilibrium")
    duration: float = key(600.0, kind="float", unit="s", gt=0.0, api=((_VAL, "duration"),),
                          doc="horizon of the fit")
    tolerance: float = key(0.01, kind="float", unit="–", gt=0.0, api=((_VAL, "tolerance"),),
                           doc="relative allowance added to the measured fit bias")
    abs_tolerance: float = key(1e-5, kind="float", unit="1/s", ge=0.0, api=((_VAL, "abs_tolerance"),),
                               doc="absolute allowance added to the measured fit bias")


@dataclass(frozen=True)
class EnergySpec:
    """Energy and fuel per vehicle class and ring, relative to the unattacked ring (issue 13).

    The energy model is applied to every vehicle inside the simulation loop
    (``stabtools.simulate(..., energy=...)``, :mod:`stabtools.sim.energy`), over the measurement window after
    ``simulation.warmup``.  The default model is ``"vt-cpem"`` (battery-electric car, VT-CPEM): a
    physics-based road-load model whose coefficients are cross-checked across public sources and which
    credits regenerative braking, so an oscillation costs what it really loses; ``"vt-cpfm"`` (VT-CPFM-1
    fuel) rests on vehicle-specific fuel coefficients not verified against their table (see
    :mod:`stabtools.sim.energy`).

    Parameters
    ----------
    enabled : bool, default True
        Run this analysis.
    attacks : tuple of str
        Names of the ``[[attacks]]`` it covers (empty: all that apply).
    model : {"vt-cpem", "vt-cpfm"}, default "vt-cpem"
        Energy model.
    classes : tuple of str, default ("HDV", "ACC", "attacked ACC")
        Vehicle classes reported (labels of :attr:`~stabtools.linear.ring.Ring.labels`); the whole ring is
        always reported.
    params : dict
        Coefficient overrides of the model (keywords of :func:`stabtools.sim.energy.get_energy_model`, in
        each coefficient's unit), checked against the coefficients' domains.
    """

    enabled: bool = _enabled()
    attacks: tuple[str, ...] = key((), kind="names", type=_ATTACKS_DOC,
                                   default_text="attacks with values or a schedule",
                                   doc="energy per 100 km vs the attack gains, relative to the unattacked ring")
    model: str = key("vt-cpem", kind="str", choices=ENERGY_MODEL_NAMES,
                     doc="`vt-cpem` (electric car, battery energy, kWh/100 km) or `vt-cpfm` (combustion car, "
                     "fuel, L/100 km)")
    classes: tuple[str, ...] = key(
        VEHICLE_CLASSES, kind="any", type='array of `"HDV"`, `"ACC"`, `"attacked ACC"`',
        doc="vehicle classes reported (the whole ring always is)",
    )
    params: dict = key(
        kind="any", type="table name → float", unit="per coefficient", default_factory=dict,
        doc="overrides of the model's coefficients (`mass`, `drag_coefficient`, …; see `stabtools.sim.energy`), "
        "checked against their domains",
    )

    def energy_model(self):
        """The energy model this table describes, for ``stabtools.simulate(..., energy=...)``.

        Returns
        -------
        VTCPEM or VTCPFM
            :func:`stabtools.sim.energy.get_energy_model` of :attr:`model` with :attr:`params`.

        Raises
        ------
        ParameterError
            An unknown coefficient or a value outside its domain (the spec reader checks this first).
        """
        from stabtools.sim.energy import get_energy_model

        return get_energy_model(self.model, **self.params)


def _analysis(cls):
    return key(kind="table", default_factory=cls, doc=(cls.__doc__ or "").strip().splitlines()[0])


@dataclass(frozen=True)
class AnalysesSpec:
    """``[analyses]``: one entry per analysis (``enabled`` false switches it off).

    Parameters
    ----------
    single_vehicle : SingleVehicleSpec
        β, λ2, RDC and Bode plots.
    attack_regions : RegionsSpec
        Attack regions.
    worst_case : WorstCaseSpec
        Worst and stealthiest attacks.
    mixed_ring : MixedRingSpec
        Ring eigenvalues vs attack gain.
    simulations : SimulationsSpec
        Space-time diagrams.
    ttc_table : TTCTableSpec
        Table 2.
    fundamental_diagrams : FundamentalDiagramSpec
        Figs 7 and 9.
    prediction_vs_simulation : PredictionSpec
        Linear prediction vs simulation.
    energy : EnergySpec
        Energy and fuel per vehicle class and ring.
    """

    single_vehicle: SingleVehicleSpec = _analysis(SingleVehicleSpec)
    attack_regions: RegionsSpec = _analysis(RegionsSpec)
    worst_case: WorstCaseSpec = _analysis(WorstCaseSpec)
    mixed_ring: MixedRingSpec = _analysis(MixedRingSpec)
    simulations: SimulationsSpec = _analysis(SimulationsSpec)
    ttc_table: TTCTableSpec = _analysis(TTCTableSpec)
    fundamental_diagrams: FundamentalDiagramSpec = _analysis(FundamentalDiagramSpec)
    prediction_vs_simulation: PredictionSpec = _analysis(PredictionSpec)
    energy: EnergySpec = _analysis(EnergySpec)

    def enabled(self) -> tuple[str, ...]:
        """Names of the enabled analyses, in report order.

        Returns
        -------
        tuple of str
        """
        return tuple(n for n in ANALYSES if getattr(self, n).enabled)


@dataclass(frozen=True)
class ReportSpec:
    """``[report]``: title, output formats and size.

    Parameters
    ----------
    title : str
        Report title.
    description : str
        Introductory paragraph (Markdown).
    formats : tuple of {"md", "html"}
        Output formats.
    size : {"paper", "reduced"}
        Scale of the experiments.
    paper_comparison : bool, default False
        Show the paper's printed values beside ours.
    jobs : int or None
        Worker processes of the build (None: all cores).
    """

    title: str = key("stabtools report", kind="str", doc="report title")
    description: str = key("", kind="str", doc="Markdown under the title")
    formats: tuple[str, ...] = key(
        ("md", "html"), kind="any", type='array of `"md"`, `"html"`',
        doc="documents to write (figures, CSV and `summary.json` are always written)",
    )
    size: str = key(BASE_SIZE, kind="str", doc="`paper` (the base spec) or a `[sizes.<name>]`; `stabtools "
                    "report --size` / `load_spec(size=…)` override it")
    paper_comparison: bool = key(False, kind="bool", doc="put the paper's printed numbers beside ours (only "
                                 "meaningful for `paper.toml`)")
    jobs: int | None = key(None, kind="int", ge=1, type="integer in [1, 256]", default_text="all cores",
                           doc="worker processes of the build (`stabtools report --jobs` overrides it); the "
                           "report is the same for any value")
