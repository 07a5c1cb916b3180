"""stabtools: string-stability analysis of cyberattacks on adaptive cruise control in mixed traffic.

Data flow (one direction, pure functions, small frozen results), one sub-package per step:
``core`` → ``models`` (laws, safe parser, attack transforms) → ``linear`` (equilibrium, linearisation β1, β2, β3,
criteria, transfer functions, ring eigenvalues, closed forms) → ``regions`` (attack sets, casadi worst cases) →
``sim`` (ring simulator, metrics) → ``studies`` (paper experiments, validation) → ``plotting`` → ``report``
(spec, build, render) → ``bench`` → ``cli``.  :data:`LAYERS` is that order; a module may import only from its
own layer or a lower one (``tests/test_layers.py`` checks it).

Public names are loaded on first use (``stabtools.simulate`` imports the simulator only when asked for), so
``import stabtools`` stays cheap.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

#: The package's layers, lowest first: a module may import from its own layer or a lower one only.
LAYERS = ("core", "models", "linear", "regions", "sim", "studies", "plotting", "report", "bench", "cli")

_EXPORTS = {
    "ConvergenceWarning": "stabtools.core.errors",
    "EquilibriumError": "stabtools.core.errors",
    "ModelError": "stabtools.core.errors",
    "ParameterError": "stabtools.core.errors",
    "PathError": "stabtools.core.errors",
    "ParseError": "stabtools.core.errors",
    "ReportError": "stabtools.core.errors",
    "SimulationError": "stabtools.core.errors",
    "SpecError": "stabtools.core.errors",
    "SpecWarning": "stabtools.core.errors",
    "StabilityWarning": "stabtools.core.errors",
    "StabtoolsError": "stabtools.core.errors",
    "lambda2": "stabtools.linear.criteria",
    "long_wave_index": "stabtools.linear.criteria",
    "rational_driving": "stabtools.linear.criteria",
    "string_stable": "stabtools.linear.criteria",
    "equilibrium_gap": "stabtools.linear.equilibrium",
    "equilibrium_speed": "stabtools.linear.equilibrium",
    "Linearization": "stabtools.linear.linearization",
    "betas": "stabtools.linear.linearization",
    "linearize": "stabtools.linear.linearization",
    "Ring": "stabtools.linear.ring",
    "RingAnalysis": "stabtools.linear.ring",
    "Vehicle": "stabtools.linear.ring",
    "analyze_ring": "stabtools.linear.ring",
    "mixed_ring": "stabtools.linear.ring",
    "ring_eigenvalues": "stabtools.linear.ring",
    "ring_equilibrium": "stabtools.linear.ring",
    "ring_jacobian": "stabtools.linear.ring",
    "PeakGain": "stabtools.linear.transfer",
    "peak_gain": "stabtools.linear.transfer",
    "platoon_peak_gain": "stabtools.linear.transfer",
    "platoon_transfer_function": "stabtools.linear.systems",
    "platoon_system": "stabtools.linear.systems",
    "ring_state_space": "stabtools.linear.systems",
    "string_transfer_function": "stabtools.linear.systems",
    "attack_model": "stabtools.models.attacks",
    "combined": "stabtools.models.attacks",
    "type1": "stabtools.models.attacks",
    "type2": "stabtools.models.attacks",
    "CarFollowingModel": "stabtools.models.carfollowing",
    "Param": "stabtools.models.carfollowing",
    "custom_model": "stabtools.models.laws",
    "fvdm": "stabtools.models.catalog",
    "get_model": "stabtools.models.laws",
    "idm": "stabtools.models.catalog",
    "ovm": "stabtools.models.catalog",
    "ovrv": "stabtools.models.catalog",
    "paper_ring_factory": "stabtools.regions.ringscan",
    "ring_attack_scan": "stabtools.regions.ringscan",
    "Lambda2Grid": "stabtools.regions.sets",
    "Region": "stabtools.regions.sets",
    "attacked_lambda2_grid": "stabtools.regions.sets",
    "type1_region": "stabtools.regions.sets",
    "type2_region": "stabtools.regions.sets",
    "AttackSolution": "stabtools.regions.worstcase",
    "BoundaryTrace": "stabtools.regions.worstcase",
    "BudgetCurve": "stabtools.regions.worstcase",
    "RingAttackSolution": "stabtools.regions.worstcase",
    "minimal_budget": "stabtools.regions.worstcase",
    "stealthiest_attack": "stabtools.regions.worstcase",
    "trace_boundary": "stabtools.regions.worstcase",
    "worst_attack": "stabtools.regions.worstcase",
    "worst_ring_attack": "stabtools.regions.worstcase",
    "build_report": "stabtools.report.build",
    "run_report": "stabtools.report.build",
    "write_report": "stabtools.report.writer",
    "load_spec": "stabtools.report.spec",
    "AttackSchedule": "stabtools.sim.schedules",
    "CallableSchedule": "stabtools.sim.schedules",
    "ConstantSchedule": "stabtools.sim.schedules",
    "InitialCondition": "stabtools.sim.initial",
    "PiecewiseUniformSchedule": "stabtools.sim.schedules",
    "Collision": "stabtools.sim.results",
    "SimulationResult": "stabtools.sim.results",
    "SimulationStats": "stabtools.sim.results",
    "simulate": "stabtools.sim.api",
    "fundamental_diagram": "stabtools.sim.metrics",
    "risk_ratio": "stabtools.sim.metrics",
    "ttc": "stabtools.sim.metrics",
    "GrowthValidation": "stabtools.studies.validation",
    "PaperSweepValidation": "stabtools.studies.validation",
    "validate_growth": "stabtools.studies.validation",
    "validate_paper_sweeps": "stabtools.studies.validation",
}

__all__ = sorted(_EXPORTS) + ["LAYERS", "__version__"]


def __getattr__(name: str):
    """Load a public name from its module on first access (PEP 562)."""
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'stabtools' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
