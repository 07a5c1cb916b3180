"""Benchmark of the default report: ``stabtools report`` at paper size with 1 and 2 processes, whole-process.

Each ``jobs`` value runs in a fresh child process (``stabtools report --out <tmp> --quiet --jobs N``), so the
figures include interpreter start-up, imports, spec loading, writing the report and every worker's own
imports, as a user's run does (an in-process build would inherit the warm caches of the build before it).
Wall time and CPU time (user + system of the child and its workers, from its ``rusage``) per ``jobs``, the
per-analysis seconds of the last run (its ``timings.json``), and the ratio serial / parallel.  Targets
(issue 14): ≤ 30 s wall and ≤ 40 s CPU at paper size on a 2-core machine with the compiled kernels cached (the
first run of a new set of laws also pays numba's compilation, about 10–30 s per kernel, once).
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

from stabtools.bench.sumo import _stabtools_argv, process_times

#: Targets of the paper-size report on a 2-core machine [s].
TARGET_WALL_S = 30.0
TARGET_CPU_S = 40.0


def benchmark(*, quick: bool = False, jobs: tuple[int, ...] = (1, 2)) -> dict:
    """Run ``stabtools report`` on the packaged paper spec (``quick``: the reduced size) once per ``jobs``.

    Parameters
    ----------
    quick : bool, default False
        The reduced size instead of the paper size.
    jobs : tuple of int, default (1, 2)
        Processes of each run (``--jobs``; this process included).

    Returns
    -------
    dict
        ``report.<size>.jobs<N>.{wall_s, cpu_s}`` (whole process [s]), ``report.<size>.section.<name>_s``
        (wall seconds per analysis of the last run, summed over its units), ``report.<size>.serial_over_parallel``
        (wall, first over last ``jobs``) and the targets.

    Raises
    ------
    RuntimeError
        If a run exits with a non-zero status.
    """
    size = "reduced" if quick else "paper"
    out: dict = {"report.target_wall_s": TARGET_WALL_S, "report.target_cpu_s": TARGET_CPU_S}
    walls = []
    timings: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in jobs:
            dest = Path(tmp) / f"jobs{n}"
            wall, cpu, _ = process_times([*_stabtools_argv(), "report", "--out", str(dest), "--quiet", "--size",
                                          size, "--jobs", str(n)])
            walls.append(wall)
            out.update({f"report.{size}.jobs{n}.wall_s": wall, f"report.{size}.jobs{n}.cpu_s": cpu})
            timings = json.loads((dest / "timings.json").read_text())
    for k, v in timings.get("analyses_s", {}).items():
        out[f"report.{size}.section.{k}_s"] = v
    if len(walls) > 1 and walls[-1] > 0:
        out[f"report.{size}.serial_over_parallel"] = walls[0] / walls[-1]
    return out
