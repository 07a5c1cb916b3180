"""One vocabulary (issue 11 item 4): the same concept has the same name in the API, the CLI and the TOML spec.

The inventory taken before the renames (``grep`` of ``stabtools/``, ``reports/*.toml`` and the CLI parsers), and
the name chosen for each shared concept:

============================  ====================================================  =========================
concept                       spellings found                                        chosen (everywhere)
============================  ====================================================  =========================
attack class                  API ``attack=`` (regions, worst cases, rings) and      ``attack``
                              ``kind=`` (``attack_model``, ``ensure_attacked``),
                              TOML ``[[attacks]] class``, CLI ``--attack``
region kind                   API ``kind=`` (``type1_region``, ``type2_region``)     ``kind``
grid resolution               ``n_grid`` (regions, ``platoon_peak_gain``, CLI        ``n_grid``
                              ``--n-grid``), ``n_points`` (``trace_boundary``),
                              ``resolution`` (``Region.plot``, ``region_plot``,
                              TOML ``attack_regions``), TOML ``boundary_points``,
                              ``points`` (``mixed_ring``), ``frequencies``
                              (``single_vehicle``), ``cells`` (the new
                              speed-coloured space-time image, never released)
frequency bounds [rad/s]      ``wmin``/``wmax`` (``platoon_peak_gain``),             ``frequency_min`` /
                              ``frequency_max`` (worst cases, TOML)                  ``frequency_max``
linearise / linearize         ``linearize``, ``Linearization``; report table and     ``linearize`` (-ize)
                              anchor ``linearisation``
============================  ====================================================  =========================

Left as they are, because they name something else: ``kind`` of :class:`~stabtools.sim.initial.InitialCondition`,
of a schedule (``[attacks.schedule] kind``) and of the perturbation (``[simulation.perturbation] kind``) is the
kind of *that* record; ``points`` of the heat-map plots are marked points, not a resolution.  A number of random
samples is ``n_samples`` (``stabtools.bench.linear.benchmark``, was ``n_points``), not a grid.  Prose may say
"linearisation".

The old spellings keep working for one release: an API keyword with a :class:`DeprecationWarning`
(:func:`stabtools.core.deprecation.renamed_keywords`), a TOML key with a one-line
:class:`~stabtools.core.errors.SpecWarning` (:data:`stabtools.report.spec_read.RENAMED_KEYS`).
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import pkgutil
import warnings

import numpy as np
import pytest

import stabtools
from stabtools.cli._common import ATTACK_CHOICES
from stabtools.cli.main import build_parser
from stabtools.core.errors import SpecWarning
from stabtools.models.attacks import ATTACKS
from stabtools.report import spec_analyses, spec_types
from stabtools.report.spec import load_spec
from stabtools.report.spec_fields import keys
from stabtools.report.spec_read import RENAMED_KEYS

#: Spellings retired by the vocabulary, in parameter names, CLI options and TOML keys.
RETIRED = {"n_points", "resolution", "wmin", "wmax", "w_min", "w_max", "boundary_points", "frequencies",
           "cells"}
#: Where ``kind`` is a parameter and means something other than the region kind (see the module docstring).
KIND_ELSEWHERE = {
    "stabtools.sim.initial.InitialCondition",       # kind of initial condition
    "stabtools.report.spec_types.ScheduleSpec",     # kind of schedule
    "stabtools.report.spec_types.PerturbationSpec",  # kind of perturbation
    "stabtools.report.spec_fields.Key",             # kind of TOML value
    "stabtools.report.spec_fields.key",
    "stabtools.regions.tocasadi.casadi_function",   # casadi symbol class (SX / MX)
}
#: Callables that take an attack class: its parameter is ``attack``.
TAKES_ATTACK = ("attack_model", "ensure_attacked", "attacked_lambda2_grid", "worst_attack", "stealthiest_attack",
                "minimal_budget", "trace_boundary", "mixed_ring", "paper_ring_factory",
                "stabtools.studies.claims.LongHorizonEvidence.select")


def _public_callables():
    out = {}
    for info in pkgutil.walk_packages(stabtools.__path__, "stabtools."):
        if ".__main__" in info.name:
            continue
        mod = importlib.import_module(info.name)
        for name in getattr(mod, "__all__", None) or ():
            obj = getattr(mod, name, None)
            if not callable(obj) or getattr(obj, "__module__", "") != mod.__name__:
                continue
            out[f"{obj.__module__}.{obj.__qualname__}"] = obj
            if inspect.isclass(obj):
                for attr, value in vars(obj).items():
                    if not attr.startswith("_") and inspect.isfunction(value):
                        out[f"{obj.__module__}.{obj.__qualname__}.{attr}"] = value
    return out


CALLABLES = _public_callables()


def _params(obj) -> tuple[str, ...]:
    try:
        return tuple(inspect.signature(obj).parameters)
    except (TypeError, ValueError):
        return ()


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub.choices)


def _options(sub: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    return {opt: a for a in sub._actions for opt in a.option_strings if opt.startswith("--")}


SUBCOMMANDS = _subcommands()


def _toml_keys() -> dict[str, set[str]]:
    """TOML key names declared by every spec dataclass, by class name."""
    classes = [getattr(m, n) for m in (spec_types, spec_analyses) for n in m.__all__]
    return {c.__name__: {k.name for k in keys(c)} for c in classes if isinstance(c, type) and keys(c)}


# -- the API -----------------------------------------------------------------------------------------------------


def test_walk_sees_the_api():
    assert len(CALLABLES) > 300 and "stabtools.linear.transfer.platoon_peak_gain" in CALLABLES


def test_no_public_parameter_uses_a_retired_spelling():
    bad = sorted(f"{name}({p})" for name, obj in CALLABLES.items() for p in _params(obj) if p in RETIRED)
    assert bad == []


def test_kind_means_the_region_kind():
    users = {name for name, obj in CALLABLES.items() if "kind" in _params(obj)}
    region = {"stabtools.regions.sets.type1_region", "stabtools.regions.sets.type2_region",
              "stabtools.regions.sets.Region"}
    assert users - KIND_ELSEWHERE == region
    for name in ("type1_region", "type2_region"):
        doc = inspect.getdoc(getattr(stabtools, name))
        assert "destabilizing" in doc and "degrading" in doc, name


@pytest.mark.parametrize("name", TAKES_ATTACK)
def test_attack_class_parameter_is_attack(name):
    from stabtools.models import attacks

    obj = CALLABLES[name] if name.startswith("stabtools.") else getattr(stabtools, name, None) or getattr(attacks,
                                                                                                        name)
    assert "attack" in _params(obj) and "kind" not in _params(obj)


def test_old_api_keywords_work_for_one_release_with_a_warning():
    # The same call under both spellings gives the same result; the old one warns, naming the new name.
    beta = np.array([[0.05, 0.1, -0.125], [0.6, 0.9, -0.1]])
    new = stabtools.platoon_peak_gain(beta, frequency_min=1e-4, frequency_max=5.0)
    with pytest.warns(DeprecationWarning) as caught:
        old = stabtools.platoon_peak_gain(beta, wmin=1e-4, wmax=5.0)
    assert sorted(str(w.message).split(";")[0] for w in caught) == [
        "platoon_peak_gain(wmax=...) is deprecated", "platoon_peak_gain(wmin=...) is deprecated"]
    assert (old.linf_norm, old.frequency) == (new.linf_norm, new.frequency)
    acc = stabtools.ovrv()
    with pytest.warns(DeprecationWarning, match=r"attack_model\(kind=\.\.\.\) is deprecated; use attack="):
        attacked = stabtools.attack_model(acc, kind="type1")
    assert attacked.attack == stabtools.attack_model(acc, attack="type1").attack == "type1"
    region = stabtools.type2_region(acc, 15.0, ((-0.3, 0.8), (-0.7, 0.8)), n_grid=21)
    with pytest.warns(DeprecationWarning, match=r"plot\(resolution=\.\.\.\)"):
        ax_old = region.plot(resolution=31)
    ax_new = region.plot(n_grid=31)
    np.testing.assert_array_equal(ax_old.collections[0].get_array(), ax_new.collections[0].get_array())
    with pytest.raises(TypeError, match="both 'wmax' .* and 'frequency_max'"):
        stabtools.platoon_peak_gain(beta, wmax=5.0, frequency_max=5.0)


# -- the CLI -----------------------------------------------------------------------------------------------------


def test_cli_options_use_the_vocabulary():
    for cmd, sub in SUBCOMMANDS.items():
        for opt in _options(sub):
            name = opt[2:].replace("-", "_")
            assert name not in RETIRED | {"class", "kind", "points"}, f"stabtools {cmd} {opt}"
            assert "linearis" not in name, f"stabtools {cmd} {opt}"


def test_cli_attack_choices_are_enumerated_everywhere():
    # Every subcommand with --attack offers exactly the API's attack classes (ring and simulate once had them,
    # regions took free text).
    with_attack = {cmd for cmd, sub in SUBCOMMANDS.items() if "--attack" in _options(sub)}
    assert {"ring", "simulate", "regions"} <= with_attack
    for cmd in with_attack:
        assert tuple(_options(SUBCOMMANDS[cmd])["--attack"].choices) == ATTACK_CHOICES == ATTACKS, cmd


def test_cli_fixed_sets_are_choices():
    # Options whose values come from a fixed set name them (argparse choices), so --help lists them and a typo
    # fails with the list.
    from stabtools.bench.run import AREAS
    from stabtools.cli.report import EXAMPLES
    from stabtools.sim.energy import ENERGY_MODELS

    expected = {("bench", "--only"): AREAS, ("report", "--example"): EXAMPLES,
                ("simulate", "--scheme"): ("euler", "ballistic"), ("simulate", "--energy"): tuple(ENERGY_MODELS),
                ("simulate", "--initial"): ("uniform", "equilibrium")}
    for (cmd, opt), values in expected.items():
        assert set(_options(SUBCOMMANDS[cmd])[opt].choices) == set(values), (cmd, opt)


def test_cli_grid_option_is_the_api_keyword():
    assert "--n-grid" in _options(SUBCOMMANDS["regions"])
    for fn in ("type1_region", "type2_region"):
        assert "n_grid" in _params(getattr(stabtools, fn))


# -- the TOML spec -------------------------------------------------------------------------------------------------


def test_toml_keys_use_the_vocabulary():
    for cls, names in _toml_keys().items():
        assert not names & (RETIRED | {"class", "points"}), cls
        assert not any("linearis" in n for n in names), cls
    assert "attack" in _toml_keys()["AttackSpec"]
    for cls in ("SingleVehicleSpec", "RegionsSpec", "WorstCaseSpec", "MixedRingSpec"):
        assert "n_grid" in _toml_keys()[cls], cls
    assert {"frequency_min", "frequency_max"} <= _toml_keys()["SingleVehicleSpec"]


def test_toml_keys_linked_to_the_api_have_the_api_name():
    # A key that feeds an API parameter of a shared concept is spelled like that parameter.
    shared = {"n_grid", "frequency_min", "frequency_max", "attack", "kind"}
    classes = [getattr(m, n) for m in (spec_types, spec_analyses) for n in m.__all__]
    links = [(c.__name__, k.name, target, param) for c in classes if isinstance(c, type)
             for k in keys(c) for target, param in k.api if param in shared]
    assert ("RegionsSpec", "n_grid", "stabtools.type2_region", "n_grid") in links
    assert ("WorstCaseSpec", "n_grid", "stabtools.trace_boundary", "n_grid") in links
    for cls, name, target, param in links:
        assert name == param, (cls, name, target, param)
        module, _, attr = target.rpartition(".")
        assert param in _params(getattr(importlib.import_module(module), attr)), target


def test_attack_choices_agree_across_api_cli_toml():
    (attack_key,) = [k for k in keys(spec_types.AttackSpec) if k.name == "attack"]
    assert tuple(attack_key.constraints["choices"]) == ATTACKS == ATTACK_CHOICES


def test_attack_spec_field_is_attack_with_the_old_name_as_alias():
    spec = load_spec("[[attacks]]\nattack = 'type2'\ndelta1 = 0.1", check=False)
    (att,) = spec.attacks
    assert att.attack == att.kind == "type2" and att.params == ("delta1", "delta2")
    assert "kind" not in _params(spec_types.AttackSpec)


SPEC_NEW = """
[[attacks]]
name = "a"
attack = "type2"
bounds = {{ delta1 = [-0.3, 0.8], delta2 = [-0.7, 0.8] }}
[analyses]
single_vehicle = {{ n_grid = 50 }}
attack_regions = {{ n_grid = 31 }}
worst_case = {{ n_grid = 11 }}
mixed_ring = {{ n_grid = 7 }}
[sizes.small.analyses]
attack_regions = {{ {regions} = 21 }}
"""


def test_old_toml_keys_are_read_for_one_release_with_a_note():
    new = load_spec(SPEC_NEW.format(regions="n_grid"), check=False, size="small")
    old_text = (SPEC_NEW.replace('attack = "type2"', 'class = "type2"')
                .replace("single_vehicle = {{ n_grid", "single_vehicle = {{ frequencies")
                .replace("attack_regions = {{ n_grid = 31", "attack_regions = {{ resolution = 31")
                .replace("worst_case = {{ n_grid", "worst_case = {{ boundary_points")
                .replace("mixed_ring = {{ n_grid", "mixed_ring = {{ points"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        old = load_spec(old_text.format(regions="resolution"), check=False, size="small")
    notes = sorted(str(w.message) for w in caught if w.category is SpecWarning)
    assert notes == [
        "analyses.attack_regions.resolution: renamed 'n_grid' (the old key is read until 0.3)",
        "analyses.mixed_ring.points: renamed 'n_grid' (the old key is read until 0.3)",
        "analyses.single_vehicle.frequencies: renamed 'n_grid' (the old key is read until 0.3)",
        "analyses.worst_case.boundary_points: renamed 'n_grid' (the old key is read until 0.3)",
        "attacks[0].class: renamed 'attack' (the old key is read until 0.3)",
        "sizes.small.analyses.attack_regions.resolution: renamed 'n_grid' (the old key is read until 0.3)",
    ]
    assert all("\n" not in n for n in notes)
    assert old.analyses == new.analyses and old.attacks == new.attacks
    assert new.analyses.attack_regions.n_grid == 21  # the size overlay wins, whichever spelling it uses
    assert set(RENAMED_KEYS) == {"attacks", "analyses.single_vehicle", "analyses.attack_regions",
                                 "analyses.worst_case", "analyses.mixed_ring"}


def test_old_and_new_toml_key_together_is_an_error():
    from stabtools.core.errors import SpecError

    with pytest.raises(SpecError, match=r"^attacks\[0\]\.class: renamed 'attack'; give only 'attack'$"):
        load_spec("[[attacks]]\nattack = 'type1'\nclass = 'type1'\ndelta = 0.1", check=False)


# -- linearize ---------------------------------------------------------------------------------------------------


def test_one_spelling_of_linearize_in_public_names():
    names = set()
    for info in pkgutil.walk_packages(stabtools.__path__, "stabtools."):
        if ".__main__" not in info.name:
            names |= set(getattr(importlib.import_module(info.name), "__all__", None) or ())
    names |= {p for obj in CALLABLES.values() for p in _params(obj)}
    assert "linearize" in names and "Linearization" in names
    assert sorted(n for n in names if "linearis" in n.lower()) == []
