"""The sympy-free law artefacts (stabtools.linear.numerics) and the warm start they give ``stabtools simulate``."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import stabtools.linear.numerics as numerics
import stabtools.sim.compiler as compiler
from stabtools.linear.equilibrium import _closed_gap
from stabtools.linear.linearization import betas
from stabtools.models.attacks import combined, type1, type2
from stabtools.models.laws import custom_model, fvdm, idm, ovm, ovrv

LAWS = {
    "idm": idm, "ovrv": ovrv, "ovm": ovm, "fvdm": fvdm,
    "ovrv+type1": lambda: type1(ovrv()), "idm+type2": lambda: type2(idm()), "idm+combined": lambda: combined(idm()),
    "fvdm+type2": lambda: type2(fvdm()), "idm(v0=25)": lambda: idm(v0=25.0),
}


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("STABTOOLS_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(numerics, "_MEMO", {})
    return tmp_path


def _points(model, n=400, seed=0):
    rng = np.random.default_rng(seed)
    values = tuple(np.asarray(v) * (1 + 0.1 * rng.random(n) * (name != "exponent"))
                   for name, v in zip(model.param_names, model.values(), strict=True))
    return rng.uniform(0.5, 120.0, n), rng.uniform(0.0, 35.0, n), values


@pytest.mark.parametrize("name", LAWS)
def test_trees_are_bit_identical_to_the_lambdified_functions(name, fresh_cache):
    # Independent evaluation: sympy's own lambdify of the same expressions (CompiledModel, closed_form_gap).
    model = LAWS[name]()
    num = numerics.law_numerics(model)
    assert num.stored  # every shipped law stays inside the whitelist
    s, v, values = _points(model)
    with np.errstate(all="ignore"):
        np.testing.assert_array_equal(num.f0(s, v, *values), model.compiled.f0(s, v, *values))
        np.testing.assert_array_equal(num.betas(s, v, values), betas(model, s, v, dict(
            zip(model.param_names, values, strict=True))))
        cf = _closed_gap(model)
        assert (num.gap is None) == (cf.func is None)
        if cf.func is not None:
            np.testing.assert_array_equal(num.gap(v, *values), cf.func(v, *values))


@pytest.mark.parametrize("name", ["idm+type2", "fvdm"])
def test_a_stored_record_is_loaded_without_deriving(name, fresh_cache, monkeypatch):
    model = LAWS[name]()
    first = numerics.law_numerics(model)
    assert len(list((fresh_cache / "laws").glob("*.json"))) == 1
    numerics._MEMO.clear()
    monkeypatch.setattr(numerics, "_derive", lambda m: pytest.fail("derived again despite the stored record"))
    second = numerics.law_numerics(model)
    s, v, values = _points(model, seed=1)
    with np.errstate(all="ignore"):
        np.testing.assert_array_equal(second.f0(s, v, *values), first.f0(s, v, *values))
        np.testing.assert_array_equal(second.betas(s, v, values), first.betas(s, v, values))
    assert second.exponent_params == first.exponent_params


@pytest.mark.parametrize("damage", ['{"format": 1, "text": "x", "key": "%s", "f0": {"args": [], "tree": ["a", 9]}}',
                                    "not json", '{"key": "%s", "format": 99}'])
def test_a_damaged_record_is_derived_again_and_rewritten(damage, fresh_cache):
    model = type1(ovrv())
    numerics.law_numerics(model)
    (path,) = (fresh_cache / "laws").glob("*.json")
    path.write_text(damage % path.stem if "%s" in damage else damage)
    numerics._MEMO.clear()
    num = numerics.law_numerics(model)
    assert num.beta(60.0, 15.0, *model.values({"delta": 0.06}))[2] == pytest.approx(0.06 - 0.05 * 2.5)  # eq. 3.6
    assert json.loads(path.read_text())["format"] == numerics.FORMAT


def test_the_key_follows_the_parameter_records_and_the_code(fresh_cache, monkeypatch):
    base = numerics._disk_key(idm())
    assert numerics._disk_key(idm()) == base
    assert numerics._disk_key(idm(v0=25.0)) != base  # the closed-form branch is chosen at the defaults
    assert numerics._disk_key(type2(idm())) != base
    numerics._code_hash.cache_clear()
    monkeypatch.setattr(numerics, "CODE_FILES", numerics.CODE_FILES[:-1])
    try:
        assert numerics._disk_key(idm()) != base  # other derivation code, other key
    finally:
        numerics._code_hash.cache_clear()


def test_a_law_outside_the_whitelist_keeps_its_lambdified_functions(fresh_cache):
    model = custom_model("k*(s - 2*v) + c*abs(s - 40)", {"k": 0.1, "c": 0.2})  # abs: a builtin, not whitelisted
    num = numerics.law_numerics(model)
    assert not num.stored and num.f0 is model.compiled.f0
    assert not (fresh_cache / "laws").exists()  # an expression law is never stored


def test_programs_loaded_from_disk_equal_the_built_ones(fresh_cache, monkeypatch):
    # the numpy engine's program of a recipe law: built (and stored) once, then loaded as data, same results
    monkeypatch.setattr(compiler, "_BUILT", {})
    model = type2(idm(), delta1=-0.2, delta2=0.3)
    n = 9
    rng = np.random.default_rng(2)
    state = {"s": rng.uniform(5, 60, n), "dv": rng.uniform(-3, 3, n), "v": rng.uniform(0, 28, n)}
    static = {name: np.full(n, val) for name, val in model.resolve().items()}
    built = compiler._compile_law(model, state, static, {}, np.empty(n))
    assert len(list((fresh_cache / "programs").glob("*.json"))) == 1
    compiler._BUILT.clear()
    monkeypatch.setattr(compiler, "_build", lambda *a: pytest.fail("built again despite the stored program"))
    loaded = compiler._compile_law(model, state, static, {}, np.empty(n))
    built.run()
    loaded.run()
    np.testing.assert_array_equal(loaded.out, built.out)
    assert [f for f, _, _ in loaded.ops] == [f for f, _, _ in built.ops]
    # independent value: the lambdified law
    np.testing.assert_allclose(built.out, model.compiled.f(state["s"], state["dv"], state["v"], *model.values()),
                               rtol=1e-13)


def test_per_vehicle_values_are_not_stored(fresh_cache, monkeypatch):
    monkeypatch.setattr(compiler, "_BUILT", {})
    model = idm()
    n = 4
    state = {k: np.ones(n) for k in ("s", "dv", "v")}
    static = {name: np.full(n, val) for name, val in model.resolve().items()}
    static["T"] = np.array([1.0, 1.2, 1.4, 1.6])
    compiler._compile_law(model, state, static, {}, np.empty(n))
    assert not (fresh_cache / "programs").exists()


_WARM = ("import sys; from stabtools.cli.main import console; code = console({argv!r}); "
         "print('sympy' in sys.modules, code, file=sys.stderr)")


@pytest.mark.parametrize("argv", [
    ["simulate", "--acc-every", "0", "--duration", "60", "--json"],
    ["simulate", "--attack", "type2", "--delta1", "-0.2", "--duration", "60", "--initial", "equilibrium", "--json"],
])
def test_a_warm_simulate_process_never_imports_sympy_and_repeats_the_cold_numbers(argv, tmp_path):
    env = {**os.environ, "STABTOOLS_CACHE_DIR": str(tmp_path)}
    runs = [subprocess.run([sys.executable, "-c", _WARM.format(argv=argv)], capture_output=True, text=True,
                           env=env, check=True) for _ in range(2)]
    cold, warm = (r.stderr.strip().splitlines()[-1] for r in runs)
    assert cold == "True 0"  # the first process derives the artefacts (and stores them)
    assert warm == "False 0"  # the second loads them: no sympy
    a, b = (json.loads(r.stdout) for r in runs)
    # bit-identical figures, cold or warm (the second run may build and run the C kernel, bit-identical too)
    assert {k: v for k, v in a.items() if not k.startswith("engine")} == \
        {k: v for k, v in b.items() if not k.startswith("engine")}


_CUSTOM = ("import sys, json, stabtools as st; "
           "acc = st.custom_model('k1*(s - eta - tau*v) + k2*dv', dict(k1=0.05, k2=0.1, eta=21.51, tau=2.5)); "
           "ring = st.mixed_ring(20, 700.0, acc=acc, attack='type1', attack_params=dict(delta=0.05)); "
           "res = st.simulate(ring, duration=60.0, engine='numpy'); "
           "print(json.dumps(res.summary(0))); print('sympy' in sys.modules, file=sys.stderr)")


def test_a_custom_law_parsed_once_is_built_warm_without_sympy(tmp_path):
    env = {**os.environ, "STABTOOLS_CACHE_DIR": str(tmp_path)}
    runs = [subprocess.run([sys.executable, "-c", _CUSTOM], capture_output=True, text=True, env=env, check=True)
            for _ in range(2)]
    assert [r.stderr.strip().splitlines()[-1] for r in runs] == ["True", "False"]
    assert json.loads(runs[0].stdout) == json.loads(runs[1].stdout)


def test_an_invalid_custom_law_is_never_recorded(fresh_cache):
    from stabtools.core.errors import ParseError

    for _ in range(2):  # raises every time: only a successful parse is recorded
        with pytest.raises(ParseError, match="complex-valued"):
            custom_model("k*sqrt(-s)", {"k": 1.0})
    assert not (fresh_cache / "exprs").exists()
    ok = custom_model("k*(s - 2*v)", {"k": 1.0})
    assert len(list((fresh_cache / "exprs").glob("*.json"))) == 1
    again = custom_model("k*(s - 2*v)", {"k": 1.0})
    assert again == ok and hash(again) == hash(ok) and again.expr == ok.expr
    assert custom_model("k*(s - 2*v)", {"k": 2.0}).law == ok.law  # defaults are not part of the law
    assert custom_model("k*(s - 2*v)", {"k": 1.0}, domains={"k": (0.0, None)}).law != ok.law  # k positive: another symbol
