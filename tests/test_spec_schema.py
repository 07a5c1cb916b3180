"""One source for every spec default: the field declarations feed the TOML reader, the README and the API check.

Mirrors :mod:`stabtools.report.spec_fields`, :mod:`stabtools.report.spec_types` and :mod:`stabtools.report.schema`.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import math
from pathlib import Path

import pytest

from stabtools.core.errors import SpecError
from stabtools.report import schema, spec_types
from stabtools.report.spec import load_spec
from stabtools.report.spec_fields import DERIVED, REQUIRED, Key, key, keys, toml_keys

README = Path(__file__).resolve().parents[1] / "reports" / "README.md"

CLASSES = (
    spec_types.ModelSpec,
    spec_types.RingSpec,
    spec_types.ScheduleSpec,
    spec_types.AttackSpec,
    spec_types.PerturbationSpec,
    spec_types.SimulationSpec,
    spec_types.SingleVehicleSpec,
    spec_types.RegionsSpec,
    spec_types.WorstCaseSpec,
    spec_types.MixedRingSpec,
    spec_types.SimulationsSpec,
    spec_types.TTCTableSpec,
    spec_types.FundamentalDiagramSpec,
    spec_types.PredictionSpec,
    spec_types.EnergySpec,
    spec_types.AnalysesSpec,
    spec_types.ReportSpec,
)
ANALYSIS_CLASSES = {
    name: spec_types.AnalysesSpec.__dataclass_fields__[name].default_factory for name in spec_types.ANALYSES
}


def _resolve(dotted: str):
    """``"stabtools.simulate"`` or ``"stabtools.studies.validation.validate_growth"`` -> the object."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(dotted)


def _api_default(target: str, parameter: str):
    name, *attrs = parameter.split(".")
    p = inspect.signature(_resolve(target)).parameters[name]
    assert p.default is not inspect.Parameter.empty, f"{target}({name}) has no default"
    value = p.default
    for a in attrs:
        value = getattr(value, a)
    return value


API_LINKS = [(cls, k, target, param) for cls in CLASSES for k in keys(cls) for target, param in k.api]


def test_api_links_exist():
    # Every shared concept is declared (a spec refactor that drops them should fail here).
    linked = {(cls.__name__, k.field) for cls, k, _, _ in API_LINKS}
    assert {("WorstCaseSpec", "rdc_margin"), ("RegionsSpec", "n_grid"), ("PredictionSpec", "duration"),
            ("SimulationSpec", "dt"), ("TTCTableSpec", "thresholds"), ("RingSpec", "speed_limit"),
            ("PerturbationSpec", "amplitude")} <= linked
    assert len(API_LINKS) >= 40


@pytest.mark.parametrize(("cls", "k", "target", "param"), API_LINKS,
                         ids=[f"{c.__name__}.{k.field}->{t.rsplit('.', 1)[-1]}.{p}" for c, k, t, p in API_LINKS])
def test_spec_default_equals_api_default(cls, k, target, param):
    api = _api_default(target, param)
    ours = k.default
    if isinstance(api, list | tuple):
        assert tuple(api) == tuple(ours)
    elif isinstance(api, float) and math.isinf(api):
        assert ours == api
    else:
        assert ours == api, f"{cls.__name__}.{k.field} = {ours!r} but {target}({param}) = {api!r}"


def test_record_every_steps_match_the_api_period():
    # simulation.record_every counts steps; the experiments take a period [s]: 10 x 0.1 s = 1.0 s.
    sim = spec_types.SimulationSpec()
    assert sim.record_every * sim.dt == pytest.approx(
        _api_default("stabtools.studies.type1_trajectories", "record_every")
    )


def test_initial_condition_defaults_match_the_api():
    # "equilibrium" is InitialCondition(speed=None); the default perturbation is the experiments' 1 m/s dip.
    initial = _api_default("stabtools.studies.ttc_table", "initial")
    sim = spec_types.SimulationSpec()
    assert sim.initial_speed == "equilibrium" and initial.speed is None
    assert sim.perturbation.kind == "speed_dip" and initial.dip == sim.perturbation.amplitude > 0


def test_every_field_is_declared_once():
    # Each spec field carries its key record (the model object is built, not read).
    for cls in CLASSES:
        declared = {k.field for k in keys(cls)}
        undeclared = {f.name for f in dataclasses.fields(cls)} - declared
        assert undeclared <= {"model"}, f"{cls.__name__}: {sorted(undeclared)} have no key(...) declaration"
        for k in keys(cls):
            assert k.doc, f"{cls.__name__}.{k.field} has no description"


def test_reader_defaults_are_the_declared_defaults():
    spec = load_spec("schema = 1", check=False)
    sections = {
        spec_types.SimulationSpec: spec.simulation,
        spec_types.PerturbationSpec: spec.simulation.perturbation,
        spec_types.ReportSpec: spec.report,
        spec_types.RingSpec: spec.ring,
        **{cls: getattr(spec.analyses, name) for name, cls in ANALYSIS_CLASSES.items()},
    }
    for cls, value in sections.items():
        for k in keys(cls):
            if k.kind in (DERIVED, "names") or k.default_text is not None or k.required:
                continue
            assert getattr(value, k.field) == k.default, f"{cls.__name__}.{k.field}"
    # the three defaults that used to disagree with the API
    assert spec.analyses.worst_case.rdc_margin == 1e-6
    assert spec.analyses.attack_regions.n_grid == 201
    assert spec.analyses.prediction_vs_simulation.duration == 600.0


def test_accepted_keys_are_the_declared_keys():
    with pytest.raises(SpecError) as exc:
        load_spec("[ring]\nnope = 1", check=False)
    listed = str(exc.value).split("expected one of ", 1)[1].split(", ")
    assert sorted(listed) == sorted(toml_keys(spec_types.RingSpec))
    with pytest.raises(SpecError, match=r"^attacks\[0\]\.nope: unknown key; expected one of attack, bounds, combine, "
                                        r"delta, delta1, delta2, description, name, schedule$"):
        load_spec("[[attacks]]\nattack = 'type1'\nnope = 1", check=False)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[analyses.worst_case]\nrdc_margin = -1",
         r"^analyses\.worst_case\.rdc_margin: must be >= 0\. Got -1 instead\.$"),
        ("[analyses.attack_regions]\nn_grid = 2", r"^analyses\.attack_regions\.n_grid: must be >= 3\. Got 2"),
        ("[analyses.single_vehicle]\nfrequency_min = 1.0\nfrequency_max = 0.5",
         r"^analyses\.single_vehicle\.frequency_max: must be > 1\. Got 0\.5 instead\.$"),
        ("[simulation]\nscheme = 'rk4'",
         r"^simulation\.scheme: must be one of euler, ballistic\. Got 'rk4' instead\.$"),
        ("[[attacks]]\nattack = 'type1'\nschedule = { kind = 'piecewise_uniform', lo = 0.0, hi = 0.1 }",
         r"^attacks\[0\]\.schedule\.hold: missing required value$"),
    ],
)
def test_declared_constraints_give_key_path_errors(text, message):
    with pytest.raises(SpecError, match=message):
        load_spec(text, check=False)


def test_key_rejects_unknown_kinds_and_constraints():
    with pytest.raises(ValueError, match="unknown key kind"):
        key(1, kind="complex", doc="x")
    with pytest.raises(ValueError, match="unknown constraint 'gte'"):
        key(1, kind="int", doc="x", gte=0)
    assert Key("x", "float", constraints={"gt": 0.0}).type == "float > 0"
    assert Key("x", "int", constraints={"ge": 0, "le": 3}).type == "integer in [0, 3]"
    assert Key("x", "str").required and Key("x", "str").shown_default() == "**required**"
    assert REQUIRED == "required"


# -- the README's schema tables are generated ----------------------------------------------------------------


def test_readme_schema_tables_are_current():
    text = README.read_text(encoding="utf-8")
    assert schema.update_readme(text) == text, "run: python -m stabtools.report.schema reports/README.md"


def test_readme_tables_show_every_declared_key():
    tables = schema.schema_tables()
    for name, cls in ANALYSIS_CLASSES.items():
        assert f"| `{name}` |" in tables["analyses"]
        for k in keys(cls):
            if k.field != "enabled":
                assert f"`{k.name}`" in tables["analyses"]
    assert "| `rdc_margin` | float ≥ 0 | 1/s | 1e-06 |" in tables["analyses"]
    assert "| `attack` | string |  | **required** |" in tables["attacks"]
    assert "`perturbation.amplitude`" in tables["simulation"]


def test_schema_cli_check_and_rewrite(tmp_path, capsys):
    stale = README.read_text(encoding="utf-8").replace("| `vehicles` | integer ≥ 2 |", "| `vehicles` | integer |")
    path = tmp_path / "README.md"
    path.write_text(stale, encoding="utf-8")
    assert schema.main(["--check", str(path)]) == 1
    assert "stale" in capsys.readouterr().err
    assert schema.main([str(path)]) == 0
    assert path.read_text(encoding="utf-8") == README.read_text(encoding="utf-8")
    assert schema.main([]) == 0
    assert "<!-- schema:ring -->" in capsys.readouterr().out


def test_update_readme_needs_every_block():
    with pytest.raises(ValueError, match="no generated block for schema section"):
        schema.update_readme("nothing here")
    with pytest.raises(ValueError, match="unknown schema section 'nope'"):
        schema.update_readme("<!-- schema:nope -->\nx\n<!-- /schema:nope -->\n")
