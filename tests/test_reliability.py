"""stabtools.bench.reliability: slicing a target over worker processes, swallowed hangs, simulate's time limit."""

from __future__ import annotations

import random

from stabtools.bench import reliability as rel


def test_slices_run_the_same_cases_as_one_sequence():
    """Cases 0..29 of the parser target, run whole or as 0..14 + 15..29 (``start``), give the same counts; the
    merge sums them (the single run is the independent reference)."""
    whole = rel.run_target("parser", 30, seed=3)
    parts = [rel.run_target("parser", 15, seed=3), rel.run_target("parser", 30, seed=3, start=15)]
    merged = rel.merge_stats(parts)
    for key in ("cases", "accepted", "failures", "tracebacks", "hangs", "bad_json"):
        assert merged[key] == whole[key], key
    assert [p["cases"] for p in parts] == [15, 15]
    assert merged["slowest_s"] == max(p["slowest_s"] for p in parts)


def test_swallowed_hang_is_still_a_hang():
    """An entry point that catches everything (as a finaliser or C callback would) and carries on after the
    timer fired is counted as a hang, not as a success."""

    def swallow(argv):
        try:
            while True:
                pass
        except BaseException:  # noqa: BLE001
            return 0

    stats = rel.run_target("analyze", 1, main=swallow, hang_seconds=0.2)
    assert (stats["cases"], stats["hangs"], stats["failures"], stats["accepted"]) == (1, 1, 1, 0)


def test_simulate_cases_carry_the_time_limit(tmp_path):
    """Every generated simulate case asks for ``--limit max_seconds=5`` (half of the 10 s hang)."""
    rng = random.Random("simulate:0")
    for i in range(20):
        argv, _ = rel._case("simulate", rng, str(tmp_path), i)
        assert argv[-2:] == ["--limit", f"max_seconds={rel.SIMULATE_MAX_SECONDS}"]
    assert rel.SIMULATE_MAX_SECONDS * 2 <= rel.HANG_SECONDS


def test_benchmark_with_two_jobs_counts_what_one_job_counts():
    """jobs=2 (spawned workers, each target cut in two slices) gives the counts of jobs=1."""
    one = rel.benchmark(cases=6, targets=("parser", "spec"), jobs=1)
    two = rel.benchmark(cases=6, targets=("parser", "spec"), jobs=2)
    same = [k for k in one if k.split(".")[-1] in ("cases", "accepted", "failures", "tracebacks", "hangs")]
    assert same and all(one[k] == two[k] for k in same)
    assert (one["reliability.jobs"], two["reliability.jobs"]) == (1, 2)
    assert two["reliability.sentinel_ok"] and two["reliability.parser.cases"] == 6


def test_bench_jobs_must_be_positive(capsys):
    from stabtools.cli.main import main

    assert main(["bench", "--only", "reliability", "--jobs", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--jobs must be >= 1" in err
