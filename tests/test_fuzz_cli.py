"""Fuzzing every CLI subcommand in process with generated argument lists (``stabtools.cli.main(argv)``).

Every case must exit 0 or 2 within :data:`CASE_SECONDS`, print exactly one ``stabtools: error:`` line for 2, strict
JSON for 0 with ``--json`` and never a traceback.  Sizes are generated so that accepted cases finish quickly and
over-large ones must be refused by the limits before work starts.  Bounded by default (derandomized, small
``max_examples``); set ``STABTOOLS_FUZZ_EXAMPLES`` for more.
"""

from __future__ import annotations

import os
import random
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stabtools.bench.reliability import generate_argv, make_workdir, run_case
from stabtools.cli import main

N = int(os.environ.get("STABTOOLS_FUZZ_EXAMPLES", "0"))
#: Per-case time limit [s]: generous for a loaded 2-core machine; regions runs three casadi solves.
CASE_SECONDS = {"analyze": 10.0, "ring": 10.0, "regions": 20.0, "simulate": 10.0, "report": 5.0, "bench": 5.0}
EXAMPLES = {"analyze": 25, "ring": 20, "regions": 8, "simulate": 20, "report": 40, "bench": 20}


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return make_workdir(str(tmp_path_factory.mktemp("fuzz")))


@pytest.mark.parametrize("target", sorted(CASE_SECONDS))
def test_subcommand(target, workdir, capsys):
    if target == "simulate":  # a compiled kernel's one-off compilation is not a per-case cost
        main(["simulate", "--vehicles", "5", "--length", "200", "--duration", "1"])
        capsys.readouterr()

    @settings(max_examples=N or EXAMPLES[target], derandomize=True, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(st.integers(min_value=0, max_value=2**32))
    def case(seed):
        argv = generate_argv(target, random.Random(seed), workdir)
        t0 = time.process_time()  # CPU time: on a shared machine wall time mostly measures the other processes
        failure = run_case(main, argv)
        elapsed = time.process_time() - t0
        assert failure is None, f"stabtools {' '.join(argv)}: {failure}"
        assert elapsed < CASE_SECONDS[target], f"stabtools {' '.join(argv)} took {elapsed:.1f} s"

    case()


@pytest.mark.parametrize("argv", [
    ["simulate", "--duration", "1e9"], ["simulate", "--dt", "1e-6", "--duration", "30"],
    ["ring", "--vehicles", "10000000"], ["regions", "--attack", "type1", "--n-grid", "1000000"],
    ["regions", "--attack", "type2", "--n-grid", "99999999999"], ["report", "--format", "md,md"],
])
def test_too_large_is_refused_fast(argv):
    """Refused before work starts: a second of CPU time at most (CPU, not wall time: the machine may be shared)."""
    t0 = time.process_time()
    assert run_case(main, argv) is None
    assert time.process_time() - t0 < 2.0


def test_bench_counts_hangs_tracebacks_and_bad_json():
    """The reliability bench's own checks can fail: a spinning, a raising and a NaN-printing entry point."""
    from stabtools.bench.reliability import run_target

    def spin(argv):
        while True:
            pass

    stats = run_target("analyze", 1, main=spin, hang_seconds=0.3)
    assert (stats["cases"], stats["hangs"], stats["failures"]) == (1, 1, 1)

    def boom(argv):
        raise KeyError("ComplexInfinity")

    stats = run_target("ring", 3, main=boom)
    assert (stats["tracebacks"], stats["failures"], stats["accepted"]) == (3, 3, 0)

    def nan_json(argv):
        print('{"risk": NaN}')
        return 0

    assert "non-finite" in run_case(nan_json, ["simulate", "--json"])
    assert run_case(lambda argv: print("two\nlines", file=__import__("sys").stderr) or 2, ["x"]).startswith("exit 2")


def test_report_spec_cases_load_the_spec_and_stop_before_the_build(tmp_path):
    """The bench's report-spec target: a valid shipped spec is loaded (accepted, nothing written), a corrupted one
    is refused with its one SpecError line, and the stop is removed afterwards."""
    import stabtools
    from stabtools.bench.reliability import _OUTCOME, _check, shipped_spec_texts

    good, bad = tmp_path / "paper.toml", tmp_path / "bad.toml"
    good.write_text(shipped_spec_texts()["paper"], encoding="utf-8")
    bad.write_text("[ring]\nvehicles = 'forty'\n", encoding="utf-8")
    argv = ["report", str(good), "--out", str(tmp_path / "rep"), "--format", "md", "--quiet"]
    _OUTCOME.update(accepted=False, stderr="")
    assert _check("report-spec", main, argv) is None and _OUTCOME["accepted"]
    assert not (tmp_path / "rep").exists()
    _OUTCOME.update(accepted=False, stderr="")
    assert _check("report-spec", main, [argv[0], str(bad), *argv[2:]]) is None and not _OUTCOME["accepted"]
    assert "ring.vehicles: must be an integer" in _OUTCOME["stderr"]
    assert stabtools.build_report.__module__ == "stabtools.report.build"


@pytest.mark.parametrize("argv, message", [
    # found by the reliability bench (seed 1): Python-float overflow and a law undefined at dv = 0 were exit-1
    # internal errors (OverflowError, KeyError 'ComplexInfinity' from lambdify)
    (["analyze", "--model", "idm", "--gap", "1e308"], "overflows the float range"),
    (["analyze", "--model", "idm", "--set", "v0=1e308", "--gap", "30"], "overflows the float range"),
    (["analyze", "--expr", "((cos((1e-320))) / dv)"], "is undefined at dv = 0"),
    (["analyze", "--expr", "log(log(1) + (tanh((dv))))", "--gap", "5"], "is undefined at dv = 0"),
    (["regions", "--expr", "(sin(9) ** 1 / dv)", "--attack", "type1", "--n-grid", "51"], "is undefined at dv = 0"),
])
def test_bench_findings_are_one_line_errors(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


def test_record_period_beyond_any_run_records_only_the_start(capsys):
    """Found by the reliability bench: --record-every 1e39 overflowed int64 (an internal error, exit 1)."""
    argv = ["simulate", "--vehicles", "5", "--length", "200", "--duration", "2", "--dt", "0.5", "--record-every",
            "1" * 40, "--json"]
    assert run_case(main, argv) is None
