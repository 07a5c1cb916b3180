"""The report benchmark (stabtools.bench.report): whole-process runs of ``stabtools report``."""

from __future__ import annotations

import pytest

from stabtools.bench import report as bench_report


@pytest.mark.slow
def test_benchmark_times_a_whole_process_run_and_reads_its_sections():
    # One reduced-size run in a child process: its wall and CPU are positive, CPU counts the child's own work
    # (at least the ~1 s of importing stabtools and numpy, far more than this process spends waiting), and the
    # per-analysis keys are those of the run's timings.json (the reduced spec's analyses).
    out = bench_report.benchmark(quick=True, jobs=(1,))
    assert out["report.reduced.jobs1.wall_s"] > 0
    assert out["report.reduced.jobs1.cpu_s"] > 1.0
    sections = {k for k in out if k.startswith("report.reduced.section.")}
    assert "report.reduced.section.total_s" in sections and len(sections) > 3
    assert out["report.target_wall_s"] == 30.0 and out["report.target_cpu_s"] == 40.0
