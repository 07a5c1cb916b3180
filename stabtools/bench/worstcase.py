"""Benchmark of the casadi worst-case problems (issue 3, Speed; issue 14): build, public calls, 200-point trace.

Targets: the public :func:`~stabtools.regions.worstcase.worst_attack` call ≤ 20 ms warm (issue 14; the model is
built once, as a user does; every call is at a new speed so nothing but the per-model setup is reused); a
200-point boundary trace ≤ 2 s.  Public calls are timed in CPU time and wall time (medians): on a shared machine
the wall time mostly measures the neighbours.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from stabtools.models.attacks import type2
from stabtools.models.laws import idm, ovrv
from stabtools.regions import worstcase as wc
from stabtools.regions.worstcase import problems as wcp

__all__ = ["benchmark"]


def _medians(call, n: int) -> tuple[float, float]:
    """Median wall and CPU time [s] of ``call(i)`` for ``i = 0 … n − 1``."""
    wall, cpu = [], []
    for i in range(n):
        w0, c0 = time.perf_counter(), time.process_time()
        call(i)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return statistics.median(wall), statistics.median(cpu)


def benchmark(repeats: int = 30) -> dict:
    """Measure the worst-case problems.

    Parameters
    ----------
    repeats : int
        Number of timed inner re-solves; the public calls are timed ``max(5, repeats // 3)`` times each.

    Returns
    -------
    dict
        ``worstcase.build_s``: first build of the IDM Type II ``λ2`` problem (sympy → casadi → IPOPT) [s];
        ``worstcase.single_solve_s``: median of ``repeats`` warm re-solves of that cached problem at varying
        speed (the inner IPOPT call only) [s];
        ``worstcase.worst_attack_call_s`` / ``..._cpu_s``: median wall / CPU time of the public
        ``worst_attack(idm_model, "type2", v, box)`` call, warm (model built once, a new speed each call:
        validation, coarse start grid, two IPOPT starts, numpy verification) [s];
        ``worstcase.worst_attack_call_ovrv_type1_s`` / ``..._cpu_s``: the same for OVRV Type I, whose optimum
        is the steep RDC edge ``δ = τk1 − ε`` (eq. 3.5, 3.7; the conditioned ``λ2`` form reaches it in ~5 IPOPT
        iterations a start, the form as written stalled after ~20) [s];
        ``worstcase.boundary_trace_200_s``: a 200-point :func:`trace_boundary` of OVRV ``λ̂2 = 0`` after its
        build [s]; ``worstcase.boundary_trace_200_idm_s``: the same for IDM [s].
    """
    wcp._single_problem.cache_clear()
    wcp._law_cached.cache_clear()
    model = type2(idm())
    resolved = model.resolve()
    q = wcp._other_values(model, resolved)
    t0 = time.perf_counter()
    problem = wcp._problem(model, "lambda2")
    build = time.perf_counter() - t0

    lbg, ubg = wcp._rdc_bounds(1e-6)
    lbx, ubx = [-0.3, -0.3, wcp._GAP_MIN], [0.3, 0.3, np.inf]
    speed = 15.0
    x0 = [0.0, 0.0, wcp._start_gap(model, speed, resolved, [0.0, 0.0])]
    sol, _ = wcp._solve(problem, x0, [speed, *q], lbx, ubx, lbg, ubg)
    times = []
    for i in range(repeats):
        v = speed + 0.1 * (i % 7)
        t0 = time.perf_counter()
        sol, _ = wcp._solve(problem, sol["x"], [v, *q], lbx, ubx, lbg, ubg, sol["lam_x"], sol["lam_g"])
        times.append(time.perf_counter() - t0)

    n_calls = max(5, repeats // 3)
    hdv, acc = idm(), ovrv()
    bounds = {"delta1": (-0.3, 0.3), "delta2": (-0.3, 0.3)}
    box1 = {"delta": (-0.5, 0.5)}
    wc.worst_attack(hdv, "type2", speed, bounds)
    wc.worst_attack(acc, "type1", speed, box1)
    call_wall, call_cpu = _medians(lambda i: wc.worst_attack(hdv, "type2", speed + 0.1 * (i + 1), bounds), n_calls)
    ovrv_wall, ovrv_cpu = _medians(lambda i: wc.worst_attack(acc, "type1", speed + 0.1 * (i + 1), box1), n_calls)

    box = {"delta1": (-0.9, 1.0), "delta2": (-0.9, 1.0)}
    wc.trace_boundary(acc, "type2", 15.0, box, n_grid=5)
    t0 = time.perf_counter()
    wc.trace_boundary(acc, "type2", 15.0, box, n_grid=200)
    trace = time.perf_counter() - t0
    wc.trace_boundary(hdv, "type2", 15.0, bounds, n_grid=5)
    t0 = time.perf_counter()
    wc.trace_boundary(hdv, "type2", 15.0, bounds, n_grid=200)
    trace_idm = time.perf_counter() - t0
    return {
        "worstcase.build_s": build,
        "worstcase.single_solve_s": statistics.median(times),
        "worstcase.worst_attack_call_s": call_wall,
        "worstcase.worst_attack_call_cpu_s": call_cpu,
        "worstcase.worst_attack_call_ovrv_type1_s": ovrv_wall,
        "worstcase.worst_attack_call_ovrv_type1_cpu_s": ovrv_cpu,
        "worstcase.boundary_trace_200_s": trace,
        "worstcase.boundary_trace_200_idm_s": trace_idm,
    }


if __name__ == "__main__":  # pragma: no cover
    for key, value in benchmark().items():
        print(f"{key}: {value:.4g}")
