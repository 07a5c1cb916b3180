"""The resource policy (stabtools.core.limits): documented defaults, one-line messages with estimates."""

from __future__ import annotations

import subprocess
import sys

import pytest

from stabtools.core.errors import ParameterError
from stabtools.core.limits import (
    DEFAULT_LIMITS,
    GIB,
    Limits,
    check_attacks,
    check_dense_ring,
    check_expression_text,
    check_grid,
    check_nesting,
    check_simulation,
    check_spec_text,
    check_sweep,
    limits_from_items,
    parse_size,
)


def test_simulation_estimate_names_fields_and_flag():
    with pytest.raises(ParameterError) as exc:
        check_simulation(vehicles=40, duration=1e9, dt=0.1, record_every=1.0)
    msg = str(exc.value)
    assert msg.startswith("simulate: 1e+09 s / 0.1 s = 1e+10 steps × 40 vehicles would need ~")
    assert "with recording on; limit 4 GiB (--max-memory)" in msg and "\n" not in msg


@pytest.mark.parametrize("kw, text", [
    ({"duration": 300, "dt": 5e-324}, "inf steps; limit 1000000 steps"),
    ({"duration": 30, "dt": 1e-6}, "3e+07 steps; limit 1000000 steps"),
    ({"duration": -5, "dt": 0.1}, "The 'duration' parameter must be a finite number > 0"),
    ({"duration": 5, "dt": float("nan")}, "The 'dt' parameter"),
])
def test_simulation_refusals(kw, text):
    with pytest.raises(ParameterError, match=text.replace("+", r"\+").replace("(", r"\(")):
        check_simulation(vehicles=40, **kw)


def test_simulation_accepts_the_paper_ring_and_limits_are_configurable():
    est = check_simulation(vehicles=40, duration=300.0, dt=0.1, record_every=1.0)
    assert est["steps"] == 3000 and est["bytes"] < 10 * 2**20
    with pytest.raises(ParameterError, match="limit 1 KiB"):
        check_simulation(vehicles=40, duration=300.0, dt=0.1, limits=Limits(max_memory=1024))
    big = limits_from_items(["max_steps=1e8", "max_vehicle_steps=1e10"], max_memory="64GiB")
    assert check_simulation(vehicles=40, duration=30, dt=1e-6, limits=big)["steps"] == 30_000_000


def test_vehicles_grid_attacks_sweep():
    with pytest.raises(ParameterError, match=r"ring: vehicles = 10000000 exceeds the limit 100000"):
        check_dense_ring(10_000_000)
    with pytest.raises(ParameterError, match=r"dense 8000×8000 eigen-solve .*limit 1000 vehicles"):
        check_dense_ring(4000)
    assert check_dense_ring(40)["n"] == 80
    with pytest.raises(ParameterError, match=r"n_grid = 99999999999 → 1e\+22 grid points \(2-D\) would need"):
        check_grid("n_grid", 99999999999, dimensions=2)
    with pytest.raises(ParameterError, match=r"1e\+06 grid points \(1-D\); limit 250000"):
        check_grid("n_grid", 1_000_000)
    assert check_grid("n_grid", 2001) == 2001
    with pytest.raises(ParameterError, match="must be an integer >= 2"):
        check_grid("n_grid", 1)
    with pytest.raises(ParameterError, match="attacks = 20000 exceeds the limit 1000"):
        check_attacks(20_000)
    assert check_attacks(0) == 0
    with pytest.raises(ParameterError, match="sweep.values = 100000 exceeds"):
        check_sweep("sweep.values", 100_000)


def test_text_limits():
    with pytest.raises(ParameterError, match="longer than 2000"):
        check_expression_text("s" * 2001)
    with pytest.raises(ParameterError, match="nests brackets 50 deep"):
        check_expression_text("(" * 50 + "s" + ")" * 50)
    with pytest.raises(ParameterError, match="5000 nested arrays/inline tables; limit 16"):
        check_spec_text("a = " + "[" * 5000 + "]" * 5000)
    assert check_spec_text("a = [[1, 2]] # [[[[[[[[[[[[[[[[[[[[[[[[\nb = '[[[[[[[[[[[[[[[[[[[[[[[['\n")
    with pytest.raises(ParameterError, match="exceeds the limit 1 MiB"):
        check_spec_text("a" * (2**20 + 1))
    deep: list = []
    node = deep
    for _ in range(10_000):  # deeper than the recursion limit: walked iteratively
        node.append([])
        node = node[0]
    with pytest.raises(ParameterError, match="nested more than 16 tables/arrays deep"):
        check_nesting({"a": deep})


@pytest.mark.parametrize("text, value", [("4GiB", 4 * GIB), ("512M", 512 * 2**20), ("1e9", 10**9), ("2k", 2048),
                                         (1024, 1024)])
def test_parse_size(text, value):
    assert parse_size(text) == value


@pytest.mark.parametrize("items, message", [
    (["nope=1"], "unknown limit 'nope'"), (["max_steps"], "malformed --limit"),
    (["max_steps=0"], "must be a positive integer"), (["max_steps=2.5"], "must be a positive integer"),
    (["max_memory=x"], "is not a size"),
])
def test_bad_limit_items(items, message):
    with pytest.raises(ParameterError, match=message):
        limits_from_items(items)


def test_defaults_documented_in_module_docstring():
    import stabtools.core.limits as lim

    for name in ("max_memory", "max_vehicles", "max_steps", "max_grid_points", "max_attacks", "max_spec_depth",
                 "max_expression_depth", "max_function_nesting"):
        assert f"``{name}``" in lim.__doc__
    assert DEFAULT_LIMITS.max_memory == 4 * GIB


@pytest.mark.parametrize("module", ["stabtools.core.limits", "stabtools.core.limit_values",
                                    "stabtools.core.limit_checks"])
def test_limits_module_imports_only_the_standard_library(module):
    code = f"import sys, {module}; print(any(m.split('.')[0] in ('numpy', 'sympy') for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_simulate_api_rejects_oversized_runs_before_work_starts():
    # The same validator as the CLI (issue 10: API and CLI reject the same inputs).
    import time

    from stabtools import mixed_ring, simulate

    t0 = time.perf_counter()
    with pytest.raises(ParameterError, match="simulate: .*steps"):
        simulate([mixed_ring()], duration=1e9, dt=0.1)
    with pytest.raises(ParameterError, match="simulate: "):
        simulate([mixed_ring()], duration=30.0, dt=1e-6)
    assert time.perf_counter() - t0 < 5.0


def test_simulation_seconds_follows_its_documented_formula():
    """The estimate is the docstring's formula: numpy 1e6 steps × 10 vehicles = 1e6 × 150 µs + 1e7 × 0.1 µs
    = 151 s; the numba kernel 1e6 × 20 vehicles = 2e7 × 50 ns + 1e6 × 1 µs = 2 s, + 30 s when it must compile;
    the C kernel 2e7 × 20 ns + 1e6 × 1 µs = 1.4 s, + 3 s when it must compile."""
    from stabtools.core.limits import simulation_seconds

    assert simulation_seconds(vehicle_steps=1e7, steps=1e6, engine="numpy") == pytest.approx(151.0)
    assert simulation_seconds(vehicle_steps=2e7, steps=1e6, engine="numba") == pytest.approx(2.0)
    assert simulation_seconds(vehicle_steps=2e7, steps=1e6, engine="numba", compile=True) == pytest.approx(32.0)
    assert simulation_seconds(vehicle_steps=2e7, steps=1e6, engine="c") == pytest.approx(1.4)
    assert simulation_seconds(vehicle_steps=2e7, steps=1e6, engine="c", compile=True) == pytest.approx(4.4)
    with pytest.raises(ParameterError, match="unknown engine 'gpu'"):
        simulation_seconds(vehicle_steps=1, steps=1, engine="gpu")


def test_time_limit_refuses_before_the_run_cli_and_api_alike(capsys):
    """OVM's tanh keeps the run on the numpy engine: 1 s / 1e-6 s = 1e6 steps is ~151 s estimated, over a
    5 s max_seconds; the CLI (exit 2, one line) and simulate(limits=...) refuse with the same message."""
    from stabtools import simulate
    from stabtools.cli.main import main
    from stabtools.linear.ring import mixed_ring
    from stabtools.models.laws import ovm

    argv = ["simulate", "--vehicles", "10", "--length", "300", "--acc-every", "0", "--hdv-model", "ovm",
            "--duration", "1", "--dt", "1e-6", "--initial", "uniform", "--speed", "10", "--limit", "max_seconds=5"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "1e+06 steps × 10 vehicles on the numpy engine" in err
    assert "≈ 151 s of CPU (estimate); limit 5 s (--limit max_seconds=...)" in err
    from stabtools import InitialCondition

    with pytest.raises(ParameterError) as exc:
        simulate([mixed_ring(10, 300.0, acc_every=0, hdv=ovm())], duration=1.0, dt=1e-6,
                 initial=InitialCondition(kind="uniform", speed=10.0),
                 limits=DEFAULT_LIMITS.replace(max_seconds=5))
    assert str(exc.value) == err.strip().removeprefix("stabtools: error: ")
    # the default (600 s) lets the same run through to the engine: the estimate alone is below it
    assert DEFAULT_LIMITS.max_seconds == 600


def test_spec_text_depth_skips_quotes_and_comments():
    """Brackets inside quoted strings and after a ``#`` comment do not count; 17 real nested arrays exceed the
    default max_spec_depth = 16 (counted by hand)."""
    assert check_spec_text("a = '[[[[#' # [[[[[[[[[[[[[[[[[[[[\nb = \"#[[[\"\n") is not None
    with pytest.raises(ParameterError, match="17 nested arrays/inline tables; limit 16"):
        check_spec_text("a = " + "[" * 17 + "1" + "]" * 17 + "  # ok\n")
    with pytest.raises(ParameterError, match=r"deep at spec\.a\[0\]\[0\]"):
        check_nesting({"a": [[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]})
