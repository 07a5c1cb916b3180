"""Readers of the scenario spec's sections: one TOML table in, one validated frozen dataclass out.

Owns the section readers (``[models.*]``, ``[ring]``, ``[simulation]``, ``[[attacks]]`` with their schedules,
``[analyses]``, ``[report]``) and the rules that tie keys together (``duration >= dt``, the ring fits its
vehicles, an analysis only takes attacks it can use).  Defaults, constraints and TOML key sets are read from
the field declarations in :mod:`stabtools.report.spec_types` (:meth:`_Table.read`); only derived defaults
(``fundamental_diagrams.duration = simulation.duration`` …) are computed here.

May import: :mod:`stabtools.core.errors`, :mod:`stabtools.models` (laws, attack parameter records), numpy,
:mod:`stabtools.report.spec_fields`, :mod:`stabtools.report.spec_read`, :mod:`stabtools.report.spec_types`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np

from stabtools.core.errors import ParameterError, ParseError
from stabtools.models.attacks import DELTA, DELTA1, DELTA2
from stabtools.models.laws import MODELS, Param, custom_model, get_model
from stabtools.report.spec_fields import REQUIRED, default, keys, toml_keys
from stabtools.report.spec_read import _ROUND, _check_float, _check_param, _error, _num, _show, _Table, _values
from stabtools.report.spec_types import (
    ANALYSES,
    ATTACK_PARAMS,
    ATTACK_VALUE_KEYS,
    MODEL_EXTRA_KEYS,
    SWEEP_ATTACKS,
    TOP_KEYS,
    VEHICLE_CLASSES,
    AnalysesSpec,
    AttackSpec,
    EnergySpec,
    FundamentalDiagramSpec,
    MixedRingSpec,
    ModelSpec,
    PerturbationSpec,
    PredictionSpec,
    RegionsSpec,
    ReportSpec,
    RingSpec,
    ScheduleSpec,
    SimulationSpec,
    SimulationsSpec,
    SingleVehicleSpec,
    SweepSpec,
    TTCTableSpec,
    WorstCaseSpec,
)

_ATTACK_PARAM_RECORDS: dict[str, Param] = {"delta": DELTA, "delta1": DELTA1, "delta2": DELTA2}

_TOP_KEYS = tuple(k.name for k in TOP_KEYS)
_MODEL_KEYS = toml_keys(ModelSpec, *MODEL_EXTRA_KEYS)
_RING_KEYS = toml_keys(RingSpec)
_ATTACK_KEYS = toml_keys(AttackSpec, *ATTACK_VALUE_KEYS)
_SCHEDULE_KEYS = toml_keys(ScheduleSpec)
_SIM_KEYS = toml_keys(SimulationSpec)
_PERTURBATION_KEYS = toml_keys(PerturbationSpec)
_REPORT_KEYS = toml_keys(ReportSpec)
_SWEEP_KEYS = toml_keys(SweepSpec)
#: Sweep fields whose values are names, with the names they take (the others are numbers).
_SWEEP_NAME_FIELDS = {"attack": SWEEP_ATTACKS, "initial": ("uniform", "equilibrium"), "hdv_model": tuple(MODELS),
                      "acc_model": tuple(MODELS)}
#: Largest ``report.jobs`` (the builder's ``MAX_JOBS``; a test checks they agree).
_MAX_JOBS = 256


def _models(top: _Table) -> dict[str, ModelSpec]:
    tables = top.mapping("models")
    out: dict[str, ModelSpec] = {}
    for key, data in tables.items():
        out[key] = _model(key, _Table(data, f"models.{key}", _MODEL_KEYS))
    for builtin in MODELS:
        if builtin not in out:
            out[builtin] = ModelSpec(builtin, get_model(builtin), builtin, None, {}, get_model(builtin).length)
    return out


def _model(name: str, t: _Table) -> ModelSpec:
    builtin = t.read(ModelSpec, "builtin")
    expression = t.read(ModelSpec, "expression")
    if builtin is not None and expression is not None:
        raise _error(t.path, "give either 'model' (a built-in) or 'expression' (a custom law), not both")
    if builtin is None and expression is None:
        raise _error(t.sub("model"), "missing required value (or give 'expression' for a custom law)")
    params = t.mapping("params")
    for k, v in params.items():
        _check_float(v, f"{t.sub('params')}.{k}")
    length = t.read(ModelSpec, "length", None)  # None: the built-in's own length
    description = t.read(ModelSpec, "description")
    if builtin is not None:
        for k in ("units", "domains", "max_speed_param"):
            if t.has(k):
                raise _error(t.sub(k), "only applies to a custom 'expression' model")
        if builtin.lower() not in MODELS:
            raise _error(
                t.sub("model"), f"unknown model '{builtin}'; choose from {', '.join(sorted(MODELS))}"
            )
        base = get_model(builtin)
        for k, v in params.items():
            if k not in base.param_names:
                raise _error(
                    f"{t.sub('params')}.{k}",
                    f"unknown parameter for model {base.name}; choose from {', '.join(base.param_names)}",
                )
            _check_param(base.param(k), v, f"{t.sub('params')}.{k}", base.name)
        model = base.with_defaults(**params)
    else:
        units = t.mapping("units")
        for k, v in units.items():
            if not isinstance(v, str):
                raise _error(f"{t.sub('units')}.{k}", f"must be a string. Got {_show(v)} instead.")
        domains = {}
        for k, v in t.mapping("domains").items():
            p = f"{t.sub('domains')}.{k}"
            if k not in params:
                raise _error(p, f"no parameter '{k}' in {t.sub('params')}")
            if not (isinstance(v, list) and len(v) == 2):
                raise _error(
                    p, f"must be [lower, upper] (use -inf/inf for no bound). Got {_show(v)} instead."
                )
            lo, hi = (_check_float(b, f"{p}[{i}]", allow_inf=True) for i, b in enumerate(v))
            if not lo < hi:
                raise _error(p, f"lower bound must be < upper bound. Got [{_num(lo)}, {_num(hi)}] instead.")
            domains[k] = (None if math.isinf(lo) else lo, None if math.isinf(hi) else hi)
            _check_param(
                Param(k, 0.0, lower=domains[k][0], upper=domains[k][1]),
                params[k],
                f"{t.sub('params')}.{k}",
                name,
            )
        max_speed = t.read(ModelSpec, "max_speed_param")
        if max_speed is not None and max_speed not in params:
            raise _error(t.sub("max_speed_param"), f"no parameter '{max_speed}' in {t.sub('params')}")
        try:
            model = custom_model(
                expression,
                params,
                name=name,
                length=default(ModelSpec, "length") if length is None else length,
                units=units,
                domains=domains,
                max_speed_param=max_speed,
            )
        except ParseError as exc:
            raise _error(t.sub("expression"), str(exc)) from None
        except ParameterError as exc:
            raise _error(t.sub("params"), str(exc)) from None
    if length is not None and builtin is not None:
        model = replace(model, length=length)
    if builtin is not None:
        units, domains, max_speed = {}, {}, None
    return ModelSpec(
        name, model, builtin, expression, dict(params), model.length, description, dict(units), domains, max_speed
    )


def _resolve_model(name: str, path: str, models: dict) -> str:
    if name not in models:
        raise _error(
            path,
            f"unknown model '{name}'; define [models.{name}] or use a built-in ({', '.join(sorted(MODELS))})",
        )
    return name


def _ring(t: _Table, models: dict) -> RingSpec:
    vehicles = t.read(RingSpec, "vehicles")
    from stabtools.core.limits import DEFAULT_LIMITS

    if vehicles > DEFAULT_LIMITS.max_vehicles:  # before the per-vehicle loops below (3e12 vehicles hung here)
        raise _error(t.sub("vehicles"), f"must be <= {DEFAULT_LIMITS.max_vehicles} (the max_vehicles limit). "
                                        f"Got {vehicles} instead.")
    length = t.read(RingSpec, "length")
    hdv = _resolve_model(t.read(RingSpec, "hdv"), t.sub("hdv"), models)
    acc = _resolve_model(t.read(RingSpec, "acc"), t.sub("acc"), models)
    if t.has("acc_every") and t.has("acc_share"):
        raise _error(t.sub("acc_share"), "give either acc_share or acc_every, not both")
    if t.has("acc_share"):
        share = t.read(RingSpec, "acc_share")
        n_acc = round(share * vehicles)
        if abs(share * vehicles - n_acc) > 1e-9:
            raise _error(
                t.sub("acc_share"), f"{_num(share)} x {vehicles} vehicles is not a whole number of ACCs"
            )
        every = None
        acc_idx = (
            tuple(int(math.floor((k + 1) * vehicles / n_acc)) - 1 for k in range(n_acc)) if n_acc else ()
        )
    else:
        share = None
        every = t.read(RingSpec, "acc_every")
        acc_idx = tuple(i for i in range(vehicles) if every and (i + 1) % every == 0)
    attacked_every = t.read(RingSpec, "attacked_every")
    attacked = tuple(i for n, i in enumerate(acc_idx) if attacked_every and n % attacked_every == 0)
    lengths = [models[acc].length if i in set(acc_idx) else models[hdv].length for i in range(vehicles)]
    total = float(sum(lengths))
    if total >= length:
        raise _error(
            t.sub("length"),
            f"{vehicles} vehicles of total length {_num(total)} m do not fit in {_num(length)} m",
        )
    uniform = (length - total) / vehicles
    gap = t.read(RingSpec, "initial_gap", None)  # None: fills the ring
    if gap is None:
        gap = float(np.round(uniform, _ROUND))
    elif not math.isclose(gap, uniform, rel_tol=1e-9, abs_tol=1e-9):
        raise _error(
            t.sub("initial_gap"),
            f"{vehicles} vehicles of total length {_num(total)} m with {_num(gap)} m gaps need "
            f"{_num(total + vehicles * gap)} m, but ring.length is {_num(length)} m",
        )
    speed_limit = t.read(RingSpec, "speed_limit")
    return RingSpec(
        vehicles, length, hdv, acc, every, share, attacked_every, gap, speed_limit, acc_idx, attacked
    )


def _simulation(t: _Table, ring: RingSpec) -> SimulationSpec:
    dt = t.read(SimulationSpec, "dt")
    duration = t.read(SimulationSpec, "duration")
    if duration < dt:
        raise _error(t.sub("duration"), f"must be >= dt ({_num(dt)} s). Got {_num(duration)} instead.")
    scheme = t.read(SimulationSpec, "scheme")
    warmup = t.read(SimulationSpec, "warmup")
    if warmup >= duration:
        raise _error(t.sub("warmup"), f"must be < duration ({_num(duration)} s). Got {_num(warmup)} instead.")
    record_every = t.read(SimulationSpec, "record_every")
    seed = t.read(SimulationSpec, "seed")
    initial = t.raw("initial_speed", default(SimulationSpec, "initial_speed"))
    if isinstance(initial, str):
        if initial != "equilibrium":
            raise _error(
                t.sub("initial_speed"), f"must be a speed [m/s] or 'equilibrium'. Got {initial!r} instead."
            )
    else:
        initial = _check_float(initial, t.sub("initial_speed"), ge=0.0, le=ring.speed_limit)
    p = t.table("perturbation", _PERTURBATION_KEYS)
    kind = p.read(PerturbationSpec, "kind")
    vehicle = p.read(PerturbationSpec, "vehicle")
    if vehicle >= ring.vehicles:
        raise _error(p.sub("vehicle"), f"must be < {ring.vehicles} (ring.vehicles). Got {vehicle} instead.")
    amplitude = p.read(PerturbationSpec, "amplitude")
    if kind == "gap_noise" and amplitude >= ring.initial_gap:
        raise _error(
            p.sub("amplitude"),
            f"must be < ring.initial_gap ({_num(ring.initial_gap)} m) for gap "
            f"noise. Got {_num(amplitude)} instead.",
        )
    if kind == "speed_dip" and not isinstance(initial, str) and amplitude > initial:
        # the dipped vehicle would start below 0 m/s (stabtools.sim.initial.initial_state rejects it); the
        # equilibrium start's own speeds are checked with the attacked rings (spec._start_checks)
        raise _error(
            p.sub("amplitude"),
            f"must be <= simulation.initial_speed ({_num(initial)} m/s) for a speed dip. Got {_num(amplitude)} "
            "instead.",
        )
    return SimulationSpec(
        dt, duration, scheme, warmup, record_every, seed, initial, PerturbationSpec(kind, vehicle, amplitude)
    )


def _attacks(data, simulation: SimulationSpec) -> tuple[AttackSpec, ...]:
    if not isinstance(data, list):
        raise _error("attacks", f"must be an array of tables ([[attacks]]). Got {_show(data)} instead.")
    out: list[AttackSpec] = []
    names: set[str] = set()
    for i, item in enumerate(data):
        a = _attack(_Table(item, f"attacks[{i}]", _ATTACK_KEYS), i, simulation)
        if a.name in names:
            raise _error(f"attacks[{i}].name", f"duplicate attack name '{a.name}'")
        names.add(a.name)
        out.append(a)
    return tuple(out)


def _attack(t: _Table, index: int, simulation: SimulationSpec) -> AttackSpec:
    kind = t.read(AttackSpec, "attack")
    params = ATTACK_PARAMS[kind]
    name = t.read(AttackSpec, "name", f"{kind}-{index}")
    if not name:
        raise _error(t.sub("name"), "must not be empty")
    description = t.read(AttackSpec, "description")
    for p in ("delta", "delta1", "delta2"):
        if t.has(p) and p not in params:
            raise _error(t.sub(p), f"does not apply to a {kind} attack (parameters: {', '.join(params)})")
    axes: dict[str, tuple[float, ...]] = {}
    for p in params:
        if t.has(p):
            values, is_list = _values(t.raw(p), t.sub(p))
            record = _ATTACK_PARAM_RECORDS[p]
            for j, v in enumerate(values):
                _check_param(record, v, f"{t.sub(p)}[{j}]" if is_list else t.sub(p), f"{kind} attack")
            axes[p] = values
    combine = t.read(AttackSpec, "combine")
    if axes:
        full = {p: axes.get(p, (0.0,)) for p in params}
        if combine == "zip":
            given = {p: len(v) for p, v in axes.items()}
            if len(set(given.values())) > 1:
                raise _error(
                    t.sub("combine"),
                    "'zip' needs equally many values per parameter. Got "
                    + ", ".join(f"{p}: {n}" for p, n in given.items())
                    + " instead.",
                )
            n = next(iter(given.values()))
            full = {p: v if len(v) == n else v * n for p, v in full.items()}
            settings = tuple(
                dict(zip(params, combo, strict=True)) for combo in zip(*full.values(), strict=True)
            )
        else:
            settings = tuple(
                dict(zip(params, combo, strict=True)) for combo in itertools.product(*full.values())
            )
    else:
        settings = ()
    bounds = {}
    for p, v in t.mapping("bounds").items():
        path = f"{t.sub('bounds')}.{p}"
        if p not in params:
            raise _error(path, f"does not apply to a {kind} attack (parameters: {', '.join(params)})")
        if not (isinstance(v, list) and len(v) == 2):
            raise _error(path, f"must be [lower, upper]. Got {_show(v)} instead.")
        record = _ATTACK_PARAM_RECORDS[p]
        lo, hi = (_check_float(b, f"{path}[{j}]", ge=record.lower) for j, b in enumerate(v))
        if not lo < hi:
            raise _error(path, f"lower bound must be < upper bound. Got [{_num(lo)}, {_num(hi)}] instead.")
        bounds[p] = (lo, hi)
    schedule = _schedule(t, kind, params, simulation)
    if schedule.kind != "constant" and axes:
        raise _error(
            t.sub(next(iter(axes))),
            f"constant values do not apply to a {schedule.kind} schedule (give schedule.lo and schedule.hi)",
        )
    return AttackSpec(name, kind, axes, combine, settings, bounds, schedule, description)


def _schedule(t: _Table, kind: str, params: tuple[str, ...], simulation: SimulationSpec) -> ScheduleSpec:
    s = t.table("schedule", _SCHEDULE_KEYS)
    skind = s.read(ScheduleSpec, "kind")
    start = s.read(ScheduleSpec, "start")
    stop = s.read(ScheduleSpec, "stop", gt=start)
    if skind == "constant":
        for k in ("lo", "hi", "hold", "seed"):
            if s.has(k):
                raise _error(s.sub(k), "does not apply to a constant schedule")
        return ScheduleSpec("constant", start, stop)
    lo = _per_param(s.raw("lo"), s.sub("lo"), params, kind)
    hi = _per_param(s.raw("hi"), s.sub("hi"), params, kind)
    for p in params:
        if not lo[p] < hi[p]:
            path = s.sub("hi") + (f".{p}" if isinstance(s.raw("hi"), dict) else "")
            raise _error(path, f"must be > schedule.lo ({_num(lo[p])}). Got {_num(hi[p])} instead.")
    hold = s.read(ScheduleSpec, "hold", REQUIRED)
    seed = s.read(ScheduleSpec, "seed", simulation.seed)
    return ScheduleSpec(skind, start, stop, lo, hi, hold, seed)


def _per_param(value, path: str, params: tuple[str, ...], kind: str) -> dict[str, float]:
    if isinstance(value, dict):
        extra = sorted(set(value) - set(params))
        if extra:
            raise _error(
                f"{path}.{extra[0]}", f"does not apply to a {kind} attack (parameters: {', '.join(params)})"
            )
        missing = [p for p in params if p not in value]
        if missing:
            raise _error(f"{path}.{missing[0]}", "missing required value")
        return {
            p: _check_param(_ATTACK_PARAM_RECORDS[p], value[p], f"{path}.{p}", f"{kind} attack")
            for p in params
        }
    return {p: _check_param(_ATTACK_PARAM_RECORDS[p], value, path, f"{kind} attack") for p in params}


# -- analyses ------------------------------------------------------------------------------------------------

# which attacks each analysis can use: "bounds", "constant" (settings), "any_sim" (settings or a schedule)
_NEEDS = {
    "attack_regions": "bounds",
    "worst_case": "bounds",
    "mixed_ring": "bounds_or_constant",
    "simulations": "simulable",
    "ttc_table": "simulable",
    "fundamental_diagrams": "simulable",
    "prediction_vs_simulation": "constant",
    "energy": "simulable",
}
_NEED_TEXT = {
    "bounds": "has no bounds",
    "constant": "has no constant values",
    "bounds_or_constant": "has neither bounds nor constant values",
    "simulable": "has neither constant values nor a piecewise_uniform schedule",
}


def _fits(attack: AttackSpec, need: str) -> bool:
    return {
        "bounds": bool(attack.bounds),
        "constant": bool(attack.settings),
        "bounds_or_constant": bool(attack.bounds or attack.settings),
        "simulable": bool(attack.settings) or attack.stochastic,
    }[need]


def _analysis_table(data: dict, key: str, cls) -> _Table:
    value = data.get(key, {})
    path = f"analyses.{key}"
    if isinstance(value, bool):
        value = {"enabled": value}
    return _Table(value, path, toml_keys(cls))


def _analysis(data: dict, name: str, cls, attacks: tuple[AttackSpec, ...], **given):
    """Read ``analyses.<name>`` into ``cls``: every declared key, except those computed by the caller.

    ``given`` maps a field name to a callable ``(t) -> value`` (read with cross-key rules) or to a value.
    """
    t = _analysis_table(data, name, cls)
    values = {}
    for k in keys(cls):
        if k.field in given:
            g = given[k.field]
            values[k.field] = g(t, values) if callable(g) else g
        elif k.field == "attacks":
            values[k.field] = _attack_names(t, name, attacks)
        else:
            values[k.field] = t.read(cls, k.field)
    return cls(**values)


def _attack_names(t: _Table, name: str, attacks: tuple[AttackSpec, ...]) -> tuple[str, ...]:
    need = _NEEDS[name]
    if not t.has("attacks"):
        return tuple(a.name for a in attacks if _fits(a, need))
    value = t.raw("attacks")
    if not isinstance(value, list):
        raise _error(t.sub("attacks"), f"must be an array of attack names. Got {_show(value)} instead.")
    by_name = {a.name: a for a in attacks}
    for j, n in enumerate(value):
        path = f"{t.sub('attacks')}[{j}]"
        if not isinstance(n, str):
            raise _error(path, f"must be a string. Got {_show(n)} instead.")
        if n not in by_name:
            raise _error(path, f"no attack named '{n}'; defined: {', '.join(by_name) or '(none)'}")
        if not _fits(by_name[n], need):
            raise _error(path, f"attack '{n}' {_NEED_TEXT[need]}")
    return tuple(value)


def _analyses(
    data, models: dict, ring: RingSpec, attacks: tuple[AttackSpec, ...], simulation: SimulationSpec
) -> AnalysesSpec:
    if not isinstance(data, dict):
        raise _error("analyses", f"must be a table. Got {_show(data)} instead.")
    unknown = sorted(set(data) - set(ANALYSES))
    if unknown:
        raise _error(f"analyses.{unknown[0]}", f"unknown analysis; expected one of {', '.join(ANALYSES)}")

    def model_names(t: _Table, _) -> tuple[str, ...]:
        names = t.raw("models", [ring.hdv, ring.acc])
        if not isinstance(names, list) or not names:
            raise _error(
                t.sub("models"), f"must be a non-empty array of model names. Got {_show(names)} instead."
            )
        for j, n in enumerate(names):
            if not isinstance(n, str):
                raise _error(f"{t.sub('models')}[{j}]", f"must be a string. Got {_show(n)} instead.")
            _resolve_model(n, f"{t.sub('models')}[{j}]", models)
        return tuple(dict.fromkeys(names))

    single = _analysis(
        data, "single_vehicle", SingleVehicleSpec, attacks, models=model_names,
        frequency_max=lambda t, v: t.read(SingleVehicleSpec, "frequency_max", gt=v["frequency_min"]),
    )

    def lengths(t: _Table, _) -> tuple[float, ...]:
        derived = tuple(float(x) for x in np.round(np.linspace(ring.length / 3.0, ring.length * 3.0, 9), 6))
        out = t.read(FundamentalDiagramSpec, "lengths", derived)
        total = ring.length - ring.vehicles * ring.initial_gap
        for j, L in enumerate(out):
            if L <= total + 1e-9:
                path = (
                    f"{t.sub('lengths')}[{j}]" if isinstance(t.raw("lengths", None), list) else t.sub("lengths")
                )
                raise _error(
                    path, f"{ring.vehicles} vehicles of total length {_num(total)} m do not fit in {_num(L)} m"
                )
        return tuple(out)

    fds = _analysis(
        data, "fundamental_diagrams", FundamentalDiagramSpec, attacks, lengths=lengths,
        duration=lambda t, v: t.read(FundamentalDiagramSpec, "duration", simulation.duration),
        warmup=lambda t, v: t.read(
            FundamentalDiagramSpec, "warmup", min(simulation.warmup, v["duration"] / 2), lt=v["duration"]
        ),
    )
    energy = _analysis(data, "energy", EnergySpec, attacks, classes=_energy_classes, params=_energy_params)
    return AnalysesSpec(
        single,
        _analysis(data, "attack_regions", RegionsSpec, attacks),
        _analysis(data, "worst_case", WorstCaseSpec, attacks),
        _analysis(data, "mixed_ring", MixedRingSpec, attacks, claims_warmup=lambda t, v: t.read(
            MixedRingSpec, "claims_warmup", lt=v["claims_duration"])),
        _analysis(data, "simulations", SimulationsSpec, attacks),
        _analysis(data, "ttc_table", TTCTableSpec, attacks),
        fds,
        _analysis(data, "prediction_vs_simulation", PredictionSpec, attacks),
        energy,
    )


def _energy_classes(t: _Table, _) -> tuple[str, ...]:
    value = t.raw("classes", list(default(EnergySpec, "classes")))
    if not isinstance(value, list) or not value:
        raise _error(t.sub("classes"), f"must be a non-empty array of vehicle classes "
                     f"({', '.join(VEHICLE_CLASSES)}). Got {_show(value)} instead.")
    for j, c in enumerate(value):
        if c not in VEHICLE_CLASSES:
            raise _error(f"{t.sub('classes')}[{j}]", f"must be one of {', '.join(VEHICLE_CLASSES)}. Got {_show(c)} "
                         "instead.")
    if len(set(value)) != len(value):
        raise _error(t.sub("classes"), "lists a class twice")
    return tuple(value)


def _energy_params(t: _Table, values: dict) -> dict[str, float]:
    from stabtools.sim.energy import ENERGY_MODELS, get_energy_model

    value = t.raw("params", {})
    if not isinstance(value, dict):
        raise _error(t.sub("params"), f"must be a table of coefficient = number. Got {_show(value)} instead.")
    model = values["model"]
    known = {f for f in ENERGY_MODELS[model].__dataclass_fields__}
    out = {}
    for k, v in value.items():
        path = f"{t.sub('params')}.{k}"
        if k not in known:
            raise _error(path, f"no coefficient '{k}' in energy model {model}; choose from {', '.join(sorted(known))}")
        out[k] = _check_float(v, path)
        try:
            get_energy_model(model, **{k: out[k]})
        except ParameterError as exc:
            raise _error(path, str(exc)) from None
    return out


def _report(t: _Table, size: str) -> ReportSpec:
    title = t.read(ReportSpec, "title")
    description = t.read(ReportSpec, "description")
    formats = t.raw("formats", list(default(ReportSpec, "formats")))
    if not isinstance(formats, list) or not formats:
        raise _error(
            t.sub("formats"), f"must be a non-empty array of 'md', 'html'. Got {_show(formats)} instead."
        )
    for j, f in enumerate(formats):
        if f not in ("md", "html"):
            raise _error(f"{t.sub('formats')}[{j}]", f"must be one of md, html. Got {f!r} instead.")
    if len(set(formats)) != len(formats):
        raise _error(t.sub("formats"), "lists a format twice")
    t.raw("size", default(ReportSpec, "size"))  # validated by _build
    jobs = t.read(ReportSpec, "jobs")
    if jobs is not None and jobs > _MAX_JOBS:
        raise _error(t.sub("jobs"), f"must be <= {_MAX_JOBS}. Got {jobs} instead.")
    return ReportSpec(title, description, tuple(formats), size, t.read(ReportSpec, "paper_comparison"), jobs)


# -- [sweep] ----------------------------------------------------------------------------------------------------


def _sweep_axes(t: _Table) -> dict[str, tuple]:
    """``sweep.axes`` flattened (``[sweep.axes.hdv] T = …`` → ``hdv.T``), each axis's values checked."""
    from stabtools.core.limits import check_sweep
    from stabtools.studies.sweep_scenarios import FIELDS

    raw = t.mapping("axes")
    if not raw:
        raise _error(t.sub("axes"), "missing required value: a table of swept fields and their values")
    flat = {}
    for name, value in raw.items():
        if name in ("hdv", "acc") and isinstance(value, dict):
            flat.update({f"{name}.{p}": v for p, v in value.items()})
        else:
            flat[name] = value
    out: dict[str, tuple] = {}
    for name, value in flat.items():
        path = f"{t.sub('axes')}.{name}"
        if name not in FIELDS and not (name.startswith(("hdv.", "acc.")) and name.count(".") == 1):
            raise _error(path, f"unknown sweep field; choose from {', '.join(FIELDS)}, hdv.<param>, acc.<param>")
        if name in _SWEEP_NAME_FIELDS:
            names = value if isinstance(value, list) else [value]
            for j, n in enumerate(names):
                if n not in _SWEEP_NAME_FIELDS[name]:
                    raise _error(f"{path}[{j}]" if isinstance(value, list) else path,
                                 f"must be one of {', '.join(_SWEEP_NAME_FIELDS[name])}. Got {_show(n)} instead.")
            values = tuple(names)
        else:
            values, _ = _values(value, path)
            if FIELDS.get(name, (None, ""))[1].startswith("int"):
                for j, v in enumerate(values):
                    if not float(v).is_integer():
                        raise _error(f"{path}[{j}]", f"must be an integer. Got {_num(v)} instead.")
                values = tuple(int(v) for v in values)
        if len(set(values)) != len(values):
            raise _error(path, "lists a value twice")
        try:
            check_sweep(path, len(values), command="spec")
        except ParameterError as exc:
            raise _error(path, str(exc).split(": ", 1)[-1]) from None
        out[name] = values
    return out


def _sweep_base(models: dict, ring: RingSpec, simulation: SimulationSpec) -> dict:
    """The sweep fields of the spec's ring: every scenario starts from it."""
    hdv, acc = models[ring.hdv], models[ring.acc]
    for role, ms in (("hdv", hdv), ("acc", acc)):
        if ms.builtin is None:
            raise _error("sweep", f"needs built-in models; ring.{role} = '{ms.name}' is a custom expression")
        if ms.length != get_model(ms.builtin).length:
            raise _error("sweep", f"models.{ms.name}.length = {_num(ms.length)} m differs from the built-in's "
                         f"{_num(get_model(ms.builtin).length)} m, which the sweep's vehicles have")
    if simulation.initial_speed != "equilibrium":
        raise _error("sweep", "needs simulation.initial_speed = 'equilibrium' (the sweep's scenarios start at "
                     "uniform gaps at the ring's equilibrium speed)")
    pert = simulation.perturbation
    base = {"vehicles": ring.vehicles, "length": ring.length, "attacked_every": ring.attacked_every,
            "hdv_model": hdv.builtin.lower(), "acc_model": acc.builtin.lower(), "seed": simulation.seed,
            "initial": "uniform", "dip": pert.amplitude if pert.kind == "speed_dip" else 0.0,
            "dip_vehicle": pert.vehicle, "gap_noise": pert.amplitude if pert.kind == "gap_noise" else 0.0}
    if ring.acc_share is not None:
        base["penetration"] = ring.acc_share
    else:
        base["acc_every"] = ring.acc_every
    base.update({f"hdv.{p}": float(v) for p, v in hdv.params.items()})
    base.update({f"acc.{p}": float(v) for p, v in acc.params.items()})
    return base


def _sweep(data, models: dict, ring: RingSpec, simulation: SimulationSpec) -> SweepSpec | None:
    """``[sweep]`` (None when absent): axes, run settings and heat-map axes, checked against the size limits
    and the sweep's own field checks before any work starts."""
    if data is None:
        return None
    from stabtools.core.limits import check_count, check_simulation
    from stabtools.studies.sweep_scenarios import ATTACK_GAINS, check_scenarios, expand, scenario_ring

    t = _Table(data, "sweep", _SWEEP_KEYS)
    enabled = t.read(SweepSpec, "enabled")
    axes = _sweep_axes(t)
    gains = [g for g in ("delta", "delta1", "delta2") if g in axes]
    derived = ("combined" if "delta" in gains and len(gains) > 1 else "type1" if "delta" in gains
               else "type2" if gains else "none")
    attack = t.read(SweepSpec, "attack", derived)
    unused = [g for g in gains if g not in ATTACK_GAINS.get(attack, ())]
    if unused and "attack" not in axes:
        raise _error(t.sub("attack"), f"'{attack}' does not use the swept gain {unused[0]}")
    duration = t.read(SweepSpec, "duration", simulation.duration, ge=simulation.dt)
    warmup = t.read(SweepSpec, "warmup", min(simulation.warmup, duration / 2), lt=duration)
    thresholds = t.read(SweepSpec, "thresholds")
    if any(b <= a for a, b in itertools.pairwise(thresholds)):
        raise _error(t.sub("thresholds"), "must be increasing")
    threshold = t.read(SweepSpec, "threshold", thresholds[-1])
    if not any(math.isclose(threshold, x) for x in thresholds):
        raise _error(t.sub("threshold"), f"must be one of sweep.thresholds ({', '.join(map(_num, thresholds))}). "
                     f"Got {_num(threshold)} instead.")
    energy = t.read(SweepSpec, "energy")
    batch_size = t.read(SweepSpec, "batch_size")
    names = list(axes)
    x = t.str("x", names[0], choices=tuple(names))
    y = t.str("y", next((n for n in names if n != x), None), choices=tuple(n for n in names if n != x))
    if len(names) > 1 and y is None:
        raise _error(t.sub("y"), "missing required value")
    base = _sweep_base(models, ring, simulation)
    base["attack"] = attack
    n = math.prod(len(v) for v in axes.values())
    try:
        check_count(t.sub("axes"), n, "max_sweep", command="spec")
        scenarios = check_scenarios(expand(axes), base)
        check_count(t.sub("batch_size"), batch_size, "max_batch", command="spec")
        check_simulation(vehicles=max(sc["vehicles"] for sc in scenarios), duration=duration, dt=simulation.dt,
                         batch=min(batch_size, n), record_every=simulation.dt if energy != "none" else None,
                         command="sweep (one batch)")
    except ParameterError as exc:
        raise _error(t.sub("axes"), str(exc)) from None
    from stabtools.linear.ring import HDV

    is_acc = [lab != HDV for lab in scenario_ring(check_scenarios([{}], base)[0]).labels]
    if is_acc != [lab != HDV for lab in ring.labels]:
        raise _error("sweep", "the sweep spreads the ring's ACCs differently from ring.acc_share; give "
                     "ring.acc_every, or sweep penetration explicitly")
    return SweepSpec(enabled, axes, attack, duration, warmup, tuple(thresholds), threshold, energy, batch_size, x,
                     y, base)
