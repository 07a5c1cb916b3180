"""The start-up benchmark's bookkeeping (its timings are a benchmark, never a timed test)."""

from __future__ import annotations

import stabtools.bench.startup as su


def test_each_command_timed_as_a_child_and_medians_reported(monkeypatch):
    calls = []
    times = iter([(1.0, 0.5), (3.0, 0.7), (2.0, 0.6)] * len(su.COMMANDS))

    def fake(argv, env=None):
        calls.append(argv)
        if "-c" in argv and "json.dumps" in argv[-1]:
            return 0.1, 0.1, '["sympy"]\n' if "console" not in argv[-1] else "[]\n"
        if "simulate" in argv and len([a for a in calls if "simulate" in a]) == 1:
            return 9.0, 9.0, ""  # the untimed warm-up run (fills the caches)
        wall, cpu = next(times)
        return wall, cpu, ""

    monkeypatch.setattr(su, "process_times", fake)
    out = su.benchmark(repeats=3)
    for key in su.COMMANDS:
        assert out[f"startup.{key}.wall_s"] == 2.0 and out[f"startup.{key}.cpu_s"] == 0.6  # medians of 3
    assert out["startup.import_stabtools.loads"] == ["sympy"] and out["startup.repeats"] == 3
    assert out["startup.simulate_ring.loads"] == []
    assert sum(1 for a in calls if "analyze" in a) == 3
    assert sum(1 for a in calls if a[-1] == "--help") == 3
    assert sum(1 for a in calls if "simulate" in a) == 3 + len(su.WARM_UP)  # one untimed warm-up first
    assert len(calls) == 3 * len(su.COMMANDS) + len(su.WARM_UP) + 2
