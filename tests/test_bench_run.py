"""``stabtools.bench.run``: which keywords each benchmark area gets from the command line."""

from __future__ import annotations

import importlib

from stabtools.bench.run import AREAS, JOBS_AREAS, area_kwargs


def test_jobs_goes_to_the_reliability_area_only():
    # `stabtools bench --jobs 2` once passed jobs=2 to the report area, whose own `jobs` is a tuple of --jobs
    # values to time ("'int' object is not iterable"): --jobs is the reliability cases' worker count only
    assert JOBS_AREAS == ("reliability",)
    for area in AREAS:
        bench = importlib.import_module(f"stabtools.bench.{area}").benchmark
        kw = area_kwargs(area, bench, quick=True, jobs=2)
        assert ("jobs" in kw) == (area == "reliability"), area
        assert kw.get("jobs", 2) == 2
        assert kw.get("quick", True) is True
        assert area_kwargs(area, bench) == {}
