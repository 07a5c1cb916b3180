"""Benchmark of the default report: the paper report (``stabtools report``) with 1 and 2 worker processes.

Wall time and CPU time (this process plus its finished worker processes, :func:`resource.getrusage`) of
:func:`~stabtools.report.build.build_report` + :func:`~stabtools.report.writer.write_report` per ``jobs``, the
per-analysis seconds of the parallel run, and the ratio serial / parallel.  Targets (issue 14): ≤ 30 s wall and
≤ 40 s CPU at paper size on a 2-core machine with the compiled kernel cached (the first run of a new set of
laws also pays numba's compilation, about 30 s per kernel, once).
"""

from __future__ import annotations

import resource
import tempfile
import time
from pathlib import Path

#: Targets of the paper-size report on a 2-core machine [s].
TARGET_WALL_S = 30.0
TARGET_CPU_S = 40.0


def _cpu() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def benchmark(*, quick: bool = False, jobs: tuple[int, ...] = (1, 2)) -> dict:
    """Build and write the packaged paper report (``quick``: the reduced size) once per ``jobs`` value.

    Parameters
    ----------
    quick : bool, default False
        The reduced size instead of the paper size.
    jobs : tuple of int, default (1, 2)
        Worker processes of each build.

    Returns
    -------
    dict
        ``report.<size>.jobs<N>.{wall_s, cpu_s, build_s, write_s}``, ``report.<size>.section.<name>_s`` (of the
        last build), ``report.<size>.serial_over_parallel`` (wall, first over last ``jobs``) and the targets.
    """
    from stabtools.report.build import build_report
    from stabtools.report.writer import write_report

    size = "reduced" if quick else "paper"
    out: dict = {"report.target_wall_s": TARGET_WALL_S, "report.target_cpu_s": TARGET_CPU_S}
    walls = []
    report = None
    for n in jobs:
        c0, t0 = _cpu(), time.perf_counter()
        report = build_report(size=size, jobs=n)
        t_build = time.perf_counter() - t0
        with tempfile.TemporaryDirectory() as tmp:
            t1 = time.perf_counter()
            write_report(report, Path(tmp) / "report")
            t_write = time.perf_counter() - t1
        wall = time.perf_counter() - t0
        walls.append(wall)
        key = f"report.{size}.jobs{n}"
        out.update({f"{key}.wall_s": wall, f"{key}.cpu_s": _cpu() - c0, f"{key}.build_s": t_build,
                    f"{key}.write_s": t_write})
    if report is not None:
        for k, v in report.timings.get("analyses_s", {}).items():
            out[f"report.{size}.section.{k}_s"] = v
    if len(walls) > 1 and walls[-1] > 0:
        out[f"report.{size}.serial_over_parallel"] = walls[0] / walls[-1]
    return out
