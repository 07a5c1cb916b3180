"""Benchmark: SUMO and stabtools on the same all-IDM ring, in the same run — whole processes and stepping only.

Two comparisons (issue 14's yardstick is the first):

* **whole process**: ``sumo -c ring.sumocfg`` (the scenario ``stabtools export-sumo`` writes: 40 IDM vehicles,
  1400 m, dt 0.1 s, Euler, 1800 s) against ``stabtools simulate --acc-every 0 --duration 1800`` (the same ring
  and start: uniform equilibrium gaps, vehicle 0 1 m/s slower), each timed as a child process (wall, and CPU
  from the child's ``rusage``), so the figures include interpreter start-up, imports and, for stabtools, loading
  the compiled kernel from the on-disk cache (compiled once beforehand: a first run compiles it);
* **stepping only**: libsumo's ``simulationStep`` loop (no per-step reads) against one public
  :func:`~stabtools.sim.api.simulate` call on the compiled kernel and on the numpy engine.

May import ``stabtools.studies`` and ``stabtools.sim`` (layer ``bench``).  Skipped (a ``sumo.skipped`` reason)
without SUMO.
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import subprocess
import sys
import time

__all__ = ["benchmark", "process_times"]


def process_times(argv: list[str], *, env: dict | None = None) -> tuple[float, float, str]:
    """Wall and CPU time of one child process (CPU: user + system from its ``rusage``) and its stdout.

    Parameters
    ----------
    argv : list of str
        The command.
    env : dict, optional
        Its environment (default: this process's).

    Returns
    -------
    tuple
        ``(wall_s, cpu_s, stdout)``.

    Raises
    ------
    RuntimeError
        If the command exits with a non-zero status (its last stderr line is the message).
    """
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, text=True, env=env, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"{argv[0]} exited with {proc.returncode}: {last}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, proc.stdout


def _stabtools_argv() -> list[str]:
    exe = shutil.which("stabtools")
    return [exe] if exe else [sys.executable, "-m", "stabtools.cli"]


def benchmark(*, quick: bool = False, repeats: int = 3) -> dict:
    """SUMO vs stabtools on 40 IDM vehicles, 1400 m, dt 0.1 s: whole processes and stepping only.

    Parameters
    ----------
    quick : bool
        300 s instead of 1800 s simulated, one repeat.
    repeats : int, default 3
        Whole-process runs of each program; the medians are reported.

    Returns
    -------
    dict
        ``sumo.process.{sumo,stabtools}_{wall,cpu}_s`` (medians), ``sumo.process.ratio_cpu`` /
        ``sumo.process.ratio_wall`` (SUMO time / stabtools time: > 1 means stabtools is faster),
        ``sumo.process.stabtools_engine``, the start-up floors ``sumo.process.floor_{python,numpy,numpy_sympy}_
        {wall,cpu}_s`` (child processes that only start Python / import numpy / import numpy and sympy) and
        ``sumo.process.needed_for_3x_cpu_s`` (a third of SUMO's CPU time); stepping only: ``sumo.wall_s``
        (libsumo), ``sumo.stabtools_wall_s``
        (compiled kernel), ``sumo.stabtools_numpy_wall_s``, their vehicle-steps per second and
        ``sumo.ratio_stabtools_over_sumo`` (kernel) / ``sumo.ratio_numpy_over_sumo``.
    """
    import statistics
    import tempfile

    from stabtools.sim.api import simulate
    from stabtools.studies.sumo import _initial, _ring, export_ring, run_sumo, sumo_available

    ok, why = sumo_available()
    if not ok:
        return {"sumo.skipped": why}
    m, L, dt, dur = 40, 1400.0, 0.1, 300.0 if quick else 1800.0
    reps = 1 if quick else max(1, int(repeats))
    n = round(dur / dt)
    vs = m * n
    ring = _ring(m, L, None)
    ic, x0, v0 = _initial(ring, 1.0, 0)
    out: dict = {"sumo.vehicles": m, "sumo.steps": n, "sumo.duration_s": dur}
    kw = dict(duration=dur, dt=dt, scheme="euler", initial=ic, check_dt=False)
    # compile / load the compiled kernel the CLI's engine="auto" then picks (C, else numba; not timed)
    compiled = simulate(ring, **{**kw, "duration": 10.0}, engine="eager").engine
    with tempfile.TemporaryDirectory() as tmp:
        ex = export_ring(ring, tmp, x0=x0, v0=v0, dt=dt, duration=dur, scheme="euler")
        # stepping only
        sumo_s = run_sumo(ex, n, record=False)["wall_s"]
        times, ran = {}, {}
        for eng in (compiled, "numpy"):
            t0 = time.perf_counter()
            ran[eng] = simulate(ring, **kw, engine=eng).engine
            times[eng] = time.perf_counter() - t0
        out.update({"sumo.wall_s": sumo_s, "sumo.stabtools_wall_s": times[compiled],
                    "sumo.stabtools_numpy_wall_s": times["numpy"], "sumo.vehicle_steps_per_s": vs / sumo_s,
                    "sumo.stabtools_vehicle_steps_per_s": vs / times[compiled],
                    "sumo.ratio_stabtools_over_sumo": sumo_s / times[compiled],
                    "sumo.ratio_numpy_over_sumo": sumo_s / times["numpy"], "sumo.stabtools_engine": ran[compiled]})
        # whole processes
        sumo_exe = shutil.which("sumo")
        if sumo_exe is None:
            out["sumo.process.skipped"] = "the sumo binary is not on PATH (libsumo only)"
            return out
        sumo_argv = [sumo_exe, "-c", os.fspath(ex.config), "--no-step-log", "--no-warnings", "--duration-log.disable"]
        st_argv = [*_stabtools_argv(), "simulate", "--acc-every", "0", "--vehicles", str(m), "--length", str(L),
                   "--dt", str(dt), "--duration", str(dur), "--scheme", "euler", "--json"]
        # the start-up floor of any Python process that simulates a sympy-defined law, in the environment
        # the stabtools command gives itself (one BLAS thread, stabtools.cli.main.console)
        floor_env = {**os.environ, "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "1")}
        floors = {"python": "pass", "numpy": "import numpy", "numpy_sympy": "import numpy, sympy"}
        rows = {"sumo": [], "stabtools": [], **{f"floor_{k}": [] for k in floors}}
        engine = None
        for _ in range(reps):
            rows["sumo"].append(process_times(sumo_argv)[:2])
            wall, cpu, text = process_times(st_argv)
            rows["stabtools"].append((wall, cpu))
            engine = json.loads(text).get("engine", engine)
            for k, code in floors.items():
                rows[f"floor_{k}"].append(process_times([sys.executable, "-c", code], env=floor_env)[:2])
    for who, r in rows.items():
        out[f"sumo.process.{who}_wall_s"] = statistics.median(w for w, _ in r)
        out[f"sumo.process.{who}_cpu_s"] = statistics.median(c for _, c in r)
    out["sumo.process.ratio_wall"] = out["sumo.process.sumo_wall_s"] / out["sumo.process.stabtools_wall_s"]
    out["sumo.process.ratio_cpu"] = out["sumo.process.sumo_cpu_s"] / out["sumo.process.stabtools_cpu_s"]
    out["sumo.process.stabtools_engine"] = engine
    out["sumo.process.needed_for_3x_cpu_s"] = out["sumo.process.sumo_cpu_s"] / 3.0
    out["sumo.process.repeats"] = reps
    return out
