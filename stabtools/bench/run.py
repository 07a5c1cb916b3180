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

__all__ = ["AREAS", "JOBS_AREAS", "area_kwargs", "run_benchmarks"]

AREAS = ("linear", "regions", "worstcase", "sim", "experiments", "report", "reliability", "sweep", "sumo", "startup")
#: The areas ``--jobs`` applies to (worker processes for the same cases).  The report area's own ``jobs`` is the
#: tuple of ``--jobs`` values it times (serial against parallel) and is not set from the command line.
JOBS_AREAS = ("reliability",)


def area_kwargs(area: str, benchmark, *, quick: bool = False, jobs: int = 1) -> dict:
    """The keywords ``run_benchmarks`` passes to ``benchmark``, the ``benchmark`` function of ``area``.

    Parameters
    ----------
    area : str
        Benchmark area (a name of :data:`AREAS`).
    benchmark : callable
        Its ``benchmark`` function.
    quick : bool, default False
        Smaller problems: ``quick=True`` where ``benchmark`` takes it.
    jobs : int, default 1
        Worker processes: ``jobs=`` for the areas of :data:`JOBS_AREAS` only.

    Returns
    -------
    dict
    """
    names = benchmark.__code__.co_varnames
    kwargs: dict = {"quick": True} if quick and "quick" in names else {}
    if jobs != 1 and area in JOBS_AREAS and "jobs" in names:
        kwargs["jobs"] = jobs
    return kwargs


def run_benchmarks(areas=AREAS, *, quick: bool = False, jobs: int = 1) -> dict:
    """Run the benchmarks of ``areas`` and return one flat dict (plus ``meta``).

    Parameters
    ----------
    areas : sequence of str
        Benchmark areas (modules of :mod:`stabtools.bench`).
    quick : bool, default False
        Smaller problems (a smoke run).
    jobs : int, default 1
        Worker processes, for the areas of :data:`JOBS_AREAS` (``reliability``).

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
        out.update(mod.benchmark(**area_kwargs(area, mod.benchmark, quick=quick, jobs=jobs)))
        out[f"{area}.bench_wall_s"] = time.perf_counter() - t0
    return out
