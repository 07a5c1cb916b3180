"""``stabtools bench``: speed and memory figures, measured in one run and printed as JSON.

Each area is one module ``stabtools/bench/<area>.py`` with a ``benchmark(*, quick=False) -> dict`` of flat,
self-describing keys (``linear.*``, ``regions.*``, ``worstcase.*``, ``sim.*``, ``experiments.*``, ``report.*``).
Timings are wall-clock seconds (best of a few repeats where cheap) on the current machine; nothing here is
asserted by the test suite.
"""

from __future__ import annotations

import importlib
import platform
import time

import numpy as np

from stabtools import __version__

__all__ = ["AREAS", "run_benchmarks"]

AREAS = ("linear", "regions", "worstcase", "sim", "experiments", "report", "reliability", "sweep", "sumo", "startup")


def run_benchmarks(areas=AREAS, *, quick: bool = False, jobs: int = 1) -> dict:
    """Run the benchmarks of ``areas`` and return one flat dict (plus ``meta``).

    Parameters
    ----------
    areas : sequence of str
        Benchmark areas (modules of :mod:`stabtools.bench`).
    quick : bool, default False
        Smaller problems (a smoke run).
    jobs : int, default 1
        Worker processes, for the areas whose ``benchmark`` takes ``jobs`` (``reliability``).

    Returns
    -------
    dict
    """
    out: dict = {
        "meta.stabtools": __version__,
        "meta.python": platform.python_version(),
        "meta.numpy": np.__version__,
        "meta.machine": platform.machine(),
    }
    for area in areas:
        t0 = time.perf_counter()
        mod = importlib.import_module(f"stabtools.bench.{area}")
        kwargs = {"quick": True} if quick and "quick" in mod.benchmark.__code__.co_varnames else {}
        if jobs != 1 and "jobs" in mod.benchmark.__code__.co_varnames:
            kwargs["jobs"] = jobs
        out.update(mod.benchmark(**kwargs))
        out[f"{area}.bench_wall_s"] = time.perf_counter() - t0
    return out
