"""Simulator benchmark: the compiled kernels (C and numba) against the numpy engine, measured in the same run.

See :func:`benchmark` for the figures.  :func:`python_loop` is the reference plain-Python loop of the tests
(laws lambdified with ``math`` from the same sympy expressions); :func:`plain_loop` is the honest speed
baseline (Python floats, IDM and OVRV arithmetic written out inline); :func:`yardstick` and
:func:`yardstick_c` are the same small hand-written ring loop compiled by numba and by the C compiler (the C
kernel's compiler and flags), yardsticks of what the hardware does with compiled code.
"""

from __future__ import annotations

import math
import resource
import sys
import time
import tracemalloc
import warnings

import numpy as np
import sympy as sp

from stabtools.core.errors import StabilityWarning
from stabtools.linear.ring import Ring, mixed_ring
from stabtools.models.laws import DV, S, V
from stabtools.sim.api import InitialCondition, initial_state, simulate

__all__ = ["benchmark", "python_loop", "plain_loop", "record_memory", "yardstick", "yardstick_c"]


def _math_law(model):
    return sp.lambdify((S, DV, V, *model.symbols), model.expr, modules="math")


def python_loop(ring: Ring, *, duration: float, dt: float = 0.1, v_max: float = 30.0,
                initial: InitialCondition = InitialCondition(),
                seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Reference plain-Python forward-Euler loop (one vehicle at a time): the tests' independent simulator.

    Same scheme as ``simulate(..., scheme="euler")``: ``x += v dt``, ``v = min(max(v + a dt, 0), v_max)``
    (eq. 2.1 with each vehicle's own law, lambdified with ``math`` from its sympy expression).

    Parameters
    ----------
    ring : Ring
        The ring.
    duration : float
        Horizon [s].
    dt : float
        Time step [s].
    v_max : float
        Speed limit [m/s].
    initial : InitialCondition
        Initial condition (:func:`~stabtools.sim.initial.initial_state`).
    seed : int
        Seed of the initial gap noise.

    Returns
    -------
    positions, speeds : ndarray (m,)
        Final positions [m] and speeds [m/s].

    Raises
    ------
    RuntimeError
        On a collision (gap ≤ 0).
    """
    x0, v0 = initial_state([ring], initial, seed=seed)
    x, v = x0[0].tolist(), v0[0].tolist()
    m = ring.size
    cache: dict[int, object] = {}
    laws, params = [], []
    for veh in ring.vehicles:
        f = cache.get(id(veh.model))
        if f is None:
            f = cache[id(veh.model)] = _math_law(veh.model)
        laws.append(f)
        params.append(tuple(float(p) for p in veh.model.values(veh.params)))
    lead_len = [ring.vehicles[(i - 1) % m].length for i in range(m)]
    length = ring.length
    n_steps = round(duration / dt)
    a = [0.0] * m
    rng = range(m)
    for _ in range(n_steps):
        for i in rng:
            j = i - 1  # vehicle 0 follows m - 1 (Python's x[-1])
            s = x[j] - x[i] - lead_len[i] + (length if i == 0 else 0.0)
            if s <= 0:
                raise RuntimeError("collision")
            a[i] = laws[i](s, v[j] - v[i], v[i], *params[i])
        for i in rng:
            x[i] += v[i] * dt
            w = v[i] + a[i] * dt
            v[i] = 0.0 if w < 0 else (v_max if w > v_max else w)
    return np.array(x), np.array(v)


#: Table 1 of the paper: IDM (v0, T, s0, a, b) and OVRV (k1, k2, eta, tau), for the hand-written baselines.
_PAPER = (30.0, 1.5, 2.0, 1.4, 2.0, 0.05, 0.10, 21.51, 2.5)


def _paper_ring_euler(X, V, acc, a, nb, m, length, lv, steps, dt, v_max):
    """The hand-written ring loop of :func:`plain_loop` (Python floats) and :func:`yardstick` (numba; in C:
    :data:`_YARD_C`): IDM, OVRV where ``acc[i]`` (Table 1, :data:`_PAPER`), forward Euler with the speed
    clamp; ``a`` is scratch."""
    v0, T, s0, a_max, b_max, k1, k2, eta, tau = _PAPER
    sq = 2.0 * math.sqrt(a_max * b_max)
    for _ in range(steps):
        for b in range(nb):
            base = b * m
            for i in range(m):
                j = i - 1 if i > 0 else m - 1
                s = X[base + j] - X[base + i] - lv + (length if i == 0 else 0.0)
                vi = V[base + i]
                dv = V[base + j] - vi
                if acc[i]:
                    a[i] = k1 * (s - eta - tau * vi) + k2 * dv
                else:
                    ss = s0 + max(0.0, vi * T - vi * dv / sq)
                    r = vi / v0
                    r2 = r * r
                    q = ss / s
                    a[i] = a_max * (1.0 - r2 * r2 - q * q)
            for i in range(m):
                q = base + i
                X[q] += V[q] * dt
                w = V[q] + a[i] * dt
                V[q] = 0.0 if w < 0.0 else (v_max if w > v_max else w)


def yardstick(*, rings: int = 256, n: int = 40, length: float = 1400.0, acc_every: int = 5,
              duration: float = 300.0, dt: float = 0.1, v_max: float = 30.0) -> dict:
    """Yardstick of the hardware: a small hand-written numba kernel of the paper ring, timed (never for results).

    IDM with every ``acc_every``-th vehicle an OVRV ACC (Table 1 parameters, written out by hand), forward
    Euler with the speed clamp, ``rings`` rings of ``n`` vehicles (uniform start at 10 m/s with 1 cm/s
    noise), one scalar loop per ring and step: no statistics, collision check, TTC or attack.  It shows
    what compiled code of that shape does on this machine, beside the generated kernel in the same run.

    Parameters
    ----------
    rings, n : int
        Rings and vehicles per ring.
    length : float
        Ring length [m].
    acc_every : int
        Every ``acc_every``-th vehicle is an ACC.
    duration, dt : float
        Horizon and time step [s].
    v_max : float
        Speed limit [m/s].

    Returns
    -------
    dict
        ``sim.yardstick.cpu_vehicle_steps_per_s`` and ``sim.yardstick.vehicle_steps_per_s`` (wall), best of 3.
    """
    from numba import njit  # noqa: PLC0415 - numba only for this figure

    yard = njit(cache=False, error_model="numpy", boundscheck=False)(_paper_ring_euler)
    return _time_yardstick("sim.yardstick", yard, rings, n, length, acc_every, duration, dt, v_max)


def _time_yardstick(name, yard, rings, n, length, acc_every, duration, dt, v_max) -> dict:
    """Best of 3 (CPU and wall) of ``yard(X, V, acc, a, nb, m, length, lv, steps, dt, v_max)`` on the paper ring
    (after a 2-step call that compiles or loads it)."""
    gap = (length - 5.0 * n) / n
    acc = np.array([i % acc_every == 0 for i in range(n)])
    steps = round(duration / dt)

    def state():
        x = np.tile((n - 1 - np.arange(n)) * (gap + 5.0), rings)
        return x, 10.0 + np.random.default_rng(0).normal(0.0, 0.01, rings * n)

    scratch = np.empty(n)
    yard(*state(), acc, scratch, rings, n, length, 5.0, 2, dt, v_max)  # compile (not part of the figure)
    cpu = wall = math.inf
    for _ in range(3):
        x, v = state()
        _, w, c = _timed(lambda x=x, v=v: yard(x, v, acc, scratch, rings, n, length, 5.0, steps, dt, v_max))
        cpu, wall = min(cpu, c), min(wall, w)
    work = rings * n * steps
    return {f"{name}.cpu_vehicle_steps_per_s": work / cpu, f"{name}.vehicle_steps_per_s": work / wall}


#: :func:`_paper_ring_euler` in C, statement for statement (the C yardstick); the Table 1 values are arguments.
_YARD_C = r"""
#include <math.h>
#include <stdint.h>
void yard(double *X, double *V, const uint8_t *acc, double *a, int64_t nb, int64_t m, double length, double lv,
          int64_t steps, double dt, double v_max, const double *par)
{
    const double v0 = par[0], T = par[1], s0 = par[2], a_max = par[3], b_max = par[4], k1 = par[5], k2 = par[6],
                 eta = par[7], tau = par[8];
    const double sq = 2.0 * sqrt(a_max * b_max);
    for (int64_t step = 0; step < steps; step++) {
        for (int64_t b = 0; b < nb; b++) {
            const int64_t base = b * m;
            for (int64_t i = 0; i < m; i++) {
                const int64_t j = i > 0 ? i - 1 : m - 1;
                const double s = X[base + j] - X[base + i] - lv + (i == 0 ? length : 0.0);
                const double vi = V[base + i];
                const double dv = V[base + j] - vi;
                if (acc[i]) {
                    a[i] = k1 * (s - eta - tau * vi) + k2 * dv;
                } else {
                    const double x = vi * T - vi * dv / sq;
                    const double ss = s0 + (x > 0.0 ? x : 0.0);
                    const double r = vi / v0;
                    const double r2 = r * r;
                    const double q = ss / s;
                    a[i] = a_max * (1.0 - r2 * r2 - q * q);
                }
            }
            for (int64_t i = 0; i < m; i++) {
                const int64_t q = base + i;
                X[q] += V[q] * dt;
                const double w = V[q] + a[i] * dt;
                V[q] = w < 0.0 ? 0.0 : (w > v_max ? v_max : w);
            }
        }
    }
}
"""


#: The same ring, laws and update as :data:`_YARD_C`, written for the vectoriser and the cache: vehicle 0 peeled
#: off the gap loop, both laws computed for every vehicle and one kept by a select, no branch in any loop, the
#: constant divisions as multiplications by reciprocals (one division per vehicle-step), each ring through all
#: its steps before the next (the shape of the generated kernel, without its statistics,
#: collision, TTC, clamp counts and recording).
_YARD_CVEC = r"""
#include <math.h>
#include <stdint.h>
void yard(double *X, double *V, const uint8_t *acc, double *a, int64_t nb, int64_t m, double length, double lv,
          int64_t steps, double dt, double v_max, const double *par)
{
    const double v0 = par[0], T = par[1], s0 = par[2], a_max = par[3], b_max = par[4], k1 = par[5], k2 = par[6],
                 eta = par[7], tau = par[8];
    const double inv_sq = 1.0 / (2.0 * sqrt(a_max * b_max)), inv_v0 = 1.0 / v0;  /* one division left */
    double s[m], dv[m];
    for (int64_t b = 0; b < nb; b++) {  /* rings are independent: each runs all its steps while in cache */
        double *restrict Xb = X + b * m, *restrict Vb = V + b * m;
        for (int64_t step = 0; step < steps; step++) {
            s[0] = Xb[m - 1] - Xb[0] - lv + length;
            dv[0] = Vb[m - 1] - Vb[0];
            for (int64_t i = 1; i < m; i++) {
                s[i] = Xb[i - 1] - Xb[i] - lv;
                dv[i] = Vb[i - 1] - Vb[i];
            }
            for (int64_t i = 0; i < m; i++) {
                const double vi = Vb[i];
                const double x = vi * T - vi * dv[i] * inv_sq;
                const double ss = s0 + (x > 0.0 ? x : 0.0);
                const double r = vi * inv_v0;
                const double r2 = r * r;
                const double q = ss / s[i];
                const double idm = a_max * (1.0 - r2 * r2 - q * q);
                const double ovrv = k1 * (s[i] - eta - tau * vi) + k2 * dv[i];
                a[i] = acc[i] ? ovrv : idm;
            }
            for (int64_t i = 0; i < m; i++) {
                Xb[i] += Vb[i] * dt;
                const double w = Vb[i] + a[i] * dt;
                Vb[i] = w < 0.0 ? 0.0 : (w > v_max ? v_max : w);
            }
        }
    }
}
"""


#: The same ring, laws and update once more, in the C kernel's lane layout (:mod:`stabtools.sim.ctemplate`):
#: 16 rings side by side, ring k of a chunk in lane k of each vehicle's row, one fused vector loop per vehicle
#: over the rings, the state double-buffered; the constant divisions as multiplications by reciprocals and no
#: statistics, collision, TTC, clamp counts or recording.  The tightest hand-written bound on this ring.
_YARD_CLANE = r"""
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#define LR 16
void yard(double *X, double *V, const uint8_t *acc, double *a, int64_t nb, int64_t m, double length, double lv,
          int64_t steps, double dt, double v_max, const double *par)
{
    const double v0 = par[0], T = par[1], s0 = par[2], a_max = par[3], b_max = par[4], k1 = par[5], k2 = par[6],
                 eta = par[7], tau = par[8];
    const double inv_sq = 1.0 / (2.0 * sqrt(a_max * b_max)), inv_v0 = 1.0 / v0;  /* one division left */
    void *raw = malloc(sizeof(double) * (size_t)(5 * m * LR) + 64); /* rows on a 64-byte boundary, as the kernel's */
    if (raw == NULL)
        return;
    double *buf = (double *)(((uintptr_t)raw + 63) & ~(uintptr_t)63);
    (void)a;
    for (int64_t c = 0; c + LR <= nb; c += LR) {
        double *XA = buf, *VA = buf + m * LR, *XB = buf + 2 * m * LR, *VB = buf + 3 * m * LR, *OF = buf + 4 * m * LR;
        for (int64_t i = 0; i < m; i++)
            for (int64_t k = 0; k < LR; k++) {
                XA[i * LR + k] = X[(c + k) * m + i];
                VA[i * LR + k] = V[(c + k) * m + i];
                OF[i * LR + k] = (i == 0 ? length : 0.0) - lv;
            }
        for (int64_t step = 0; step < steps; step++) {
            for (int64_t i = 0; i < m; i++) {
                const int64_t ip = i == 0 ? m - 1 : i - 1;
                const double *restrict xa = XA + i * LR, *restrict xp = XA + ip * LR, *restrict va = VA + i * LR;
                const double *restrict vp = VA + ip * LR, *restrict of = OF + i * LR;
                double *restrict xb = XB + i * LR, *restrict vb = VB + i * LR;
                if (acc[i]) {
                    _Pragma("GCC ivdep")
                    for (int64_t k = 0; k < LR; k++) {
                        const double s = (xp[k] - xa[k]) + of[k], vi = va[k], dv = vp[k] - vi;
                        const double ak = k1 * (s - eta - tau * vi) + k2 * dv;
                        xb[k] = xa[k] + vi * dt;
                        const double w = vi + ak * dt;
                        vb[k] = w < 0.0 ? 0.0 : (w > v_max ? v_max : w);
                    }
                } else {
                    _Pragma("GCC ivdep")
                    for (int64_t k = 0; k < LR; k++) {
                        const double s = (xp[k] - xa[k]) + of[k], vi = va[k], dv = vp[k] - vi;
                        const double x = vi * T - vi * dv * inv_sq;
                        const double ss = s0 + (x > 0.0 ? x : 0.0);
                        const double r = vi * inv_v0;
                        const double r2 = r * r;
                        const double q = ss / s;
                        const double ak = a_max * (1.0 - r2 * r2 - q * q);
                        xb[k] = xa[k] + vi * dt;
                        const double w = vi + ak * dt;
                        vb[k] = w < 0.0 ? 0.0 : (w > v_max ? v_max : w);
                    }
                }
            }
            double *t = XA; XA = XB; XB = t;
            t = VA; VA = VB; VB = t;
        }
        for (int64_t i = 0; i < m; i++)
            for (int64_t k = 0; k < LR; k++) {
                X[(c + k) * m + i] = XA[i * LR + k];
                V[(c + k) * m + i] = VA[i * LR + k];
            }
    }
    free(raw);
}
"""


def yardstick_c(*, rings: int = 256, n: int = 40, length: float = 1400.0, acc_every: int = 5,
                duration: float = 300.0, dt: float = 0.1, v_max: float = 30.0, vectorised: bool = False,
                lanes: bool = False) -> dict:
    """The :func:`yardstick` ring loop written in C, compiled like the C kernel.

    Same compiler, flags and cache as :mod:`stabtools.sim.ckernel` (:func:`~stabtools.sim.ckernel.c_library`),
    called through :mod:`ctypes`; same state, horizon and best-of-3 timing as :func:`yardstick`.

    Parameters
    ----------
    rings, n : int
        Rings and vehicles per ring.
    length : float
        Ring length [m].
    acc_every : int
        Every ``acc_every``-th vehicle is an ACC.
    duration, dt : float
        Horizon and time step [s].
    v_max : float
        Speed limit [m/s].
    vectorised : bool, default False
        ``False``: :data:`_YARD_C`, :func:`yardstick`'s loop statement for statement.  ``True``:
        :data:`_YARD_CVEC`, the ring written for the vectoriser and the cache (no branch in any loop).
    lanes : bool, default False
        ``True``: :data:`_YARD_CLANE`, the ring in the C kernel's lane layout (16 rings side by side in vector
        lanes, the rings of a batch that is not a multiple of 16 left out), the tightest hand-written bound of
        the four on what this machine does with this ring.

    Returns
    -------
    dict
        ``sim.yardstick_c.*`` (``sim.yardstick_cvec.*`` when vectorised, ``sim.yardstick_clane.*`` with lanes):
        ``cpu_vehicle_steps_per_s`` and ``vehicle_steps_per_s`` (wall), best of 3.

    Raises
    ------
    stabtools.sim.kernel.KernelUnavailable
        If no C compiler is available or the compile fails.
    """
    source, name = ((_YARD_CLANE, "sim.yardstick_clane") if lanes else
                    (_YARD_CVEC, "sim.yardstick_cvec") if vectorised else (_YARD_C, "sim.yardstick_c"))
    return _time_yardstick(name, _c_yard(source), rings, n, length, acc_every, duration, dt, v_max)


def _c_yard(source):
    """``yard(X, V, acc, a, nb, m, length, lv, steps, dt, v_max)`` of a C yardstick source (built and loaded with
    the C kernel's compiler, flags and cache)."""
    import ctypes

    from stabtools.sim.ckernel import c_library

    fn = c_library(source, prefix="yard").yard
    fn.restype = None
    i64, dbl, ptr = ctypes.c_int64, ctypes.c_double, ctypes.c_void_p
    fn.argtypes = [ptr, ptr, ptr, ptr, i64, i64, dbl, dbl, i64, dbl, dbl, ptr]
    par = np.array(_PAPER)

    def yard(X, V, acc, a, nb, m, length, lv, steps, dt, v_max):
        acc8 = np.ascontiguousarray(acc, dtype=np.uint8)
        fn(X.ctypes.data, V.ctypes.data, acc8.ctypes.data, a.ctypes.data, nb, m, length, lv, steps, dt, v_max,
           par.ctypes.data)

    return yard


def plain_loop(*, n: int = 40, length: float = 1400.0, acc_every: int = 5, duration: float = 60.0,
               dt: float = 0.1, v_max: float = 30.0) -> float:
    """Honest plain-Python baseline: forward Euler over Python floats, IDM and OVRV written out by hand.

    The paper ring (Table 1 parameters, every ``acc_every``-th vehicle an OVRV ACC), uniform start at 10 m/s.
    A yardstick only (the laws are hand-copied here, the same loop :func:`yardstick` compiles; stabtools never
    uses this code for results).

    Parameters
    ----------
    n : int
        Vehicles.
    length : float
        Ring length [m].
    acc_every : int
        Every ``acc_every``-th vehicle is an ACC.
    duration, dt : float
        Horizon and time step [s].
    v_max : float
        Speed limit [m/s].

    Returns
    -------
    float
        Vehicle-steps per second (wall).
    """
    acc = [i % acc_every == 0 for i in range(n)]
    gap = (length - 5.0 * n) / n
    x = [(n - 1 - i) * (gap + 5.0) for i in range(n)]
    v = [10.0] * n
    steps = round(duration / dt)
    t0 = time.perf_counter()
    _paper_ring_euler(x, v, acc, [0.0] * n, 1, n, length, 5.0, steps, dt, v_max)
    return n * steps / (time.perf_counter() - t0)


def _timed(fn):
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0


def _say(msg: str) -> None:
    print(f"[bench sim] {msg}", file=sys.stderr, flush=True)


def _compiled_engines() -> tuple[str, ...]:
    """The compiled engines this machine runs (C needs a compiler, numba the package)."""
    from stabtools.sim.ckernel import c_available
    from stabtools.sim.kernel import numba_available

    return tuple(e for e, ok in (("c", c_available()), ("numba", numba_available())) if ok)


def _engines(out: dict, name: str, call, engines) -> None:
    """Time ``call(engine)`` on each engine; figures and the ratios side by side: ``<name>.<compiled>_vs_numpy_*``
    for each compiled engine and ``<name>.c_vs_numba_*`` (CPU and wall).  A call under 2 s CPU is timed 3 times
    and the best CPU and wall times kept (the shared machine's noise is one-sided)."""
    rate = {}
    for eng in engines:
        res, wall, cpu = _timed(lambda eng=eng: call(eng))
        for _ in range(2 if cpu < 2.0 else 0):
            _, w, c = _timed(lambda eng=eng: call(eng))
            wall, cpu = min(wall, w), min(cpu, c)
        rate[eng] = (res.vehicle_steps / cpu, res.vehicle_steps / wall)
        out[f"{name}.{eng}.cpu_vehicle_steps_per_s"] = rate[eng][0]
        out[f"{name}.{eng}.vehicle_steps_per_s"] = rate[eng][1]
        out[f"{name}.{eng}.cpu_s"] = cpu
        out[f"{name}.{eng}.wall_s"] = wall
    pairs = [(e, "numpy") for e in engines if e != "numpy"] + ([("c", "numba")] if {"c", "numba"} <= set(rate) else [])
    for a, b in pairs:
        out[f"{name}.{a}_vs_{b}_cpu"] = rate[a][0] / rate[b][0]
        out[f"{name}.{a}_vs_{b}_wall"] = rate[a][1] / rate[b][1]
    _say(f"{name}: " + ", ".join(f"{e} {rate[e][0]:.3g}" for e in engines) + " veh-steps/s CPU"
         + "".join(f"; {a}/{b} {rate[a][0] / rate[b][0]:.2f}x" for a, b in pairs))


_RECORD_CHILD = """
import json, resource, sys, tempfile, time, tracemalloc, warnings
from stabtools.core.errors import StabilityWarning
from stabtools.linear.ring import mixed_ring
from stabtools.core.limits import DEFAULT_LIMITS
from stabtools.sim.api import InitialCondition, simulate
warnings.simplefilter("ignore", StabilityWarning)
batch, duration, every = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
ring = mixed_ring(attack="type1", attack_params={"delta": 0.06})
ics = [InitialCondition(gap_noise=0.5, seed=k) for k in range(batch)]
def hwm_mb():  # this process's own peak RSS (VmHWM restarts at exec; ru_maxrss keeps the parent's)
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
simulate(ring, duration=1.0, engine="eager")  # build / load the kernel (not part of the figure)
base = hwm_mb()
with tempfile.TemporaryDirectory() as tmp:
    tracemalloc.start()
    t0 = time.perf_counter()
    res = simulate([ring] * batch, duration=duration, initial=ics, record_every=every, record_dtype="float32",
                   record_to=tmp, engine="eager", limits=DEFAULT_LIMITS.replace(max_vehicle_steps=10**10))
    wall = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    shape = list(res.speed.shape)
    res_engine = res.engine
    del res
print(json.dumps({"wall_s": wall, "traced_peak_mb": peak / 2**20, "shape": shape, "max_rss_mb": hwm_mb(),
                  "rss_before_mb": base, "engine": res_engine}))
"""


def record_memory(*, batch: int = 1024, duration: float = 3000.0, every: float = 1.0) -> dict:
    """Peak memory of a recorded batch run (``batch`` attacked 40-vehicle rings, float32, streamed to disk).

    Runs in a fresh Python process so its peak resident set is the run's own (the default limit of 1e9
    vehicle-steps is raised for it: 1024 × 40 × 30,000 = 1.2e9).

    Parameters
    ----------
    batch : int
        Rings.
    duration : float
        Horizon [s].
    every : float
        Recording period [s].

    Returns
    -------
    dict
        ``sim.record.*``: peak RSS of the process (``VmHWM``; ``rss_before_run_mb`` once the kernel is loaded)
        and traced peak [MB], wall [s], the size the same samples take in memory [MB] and the engine that ran
        (``engine="eager"``: the C kernel where a compiler works).
    """
    import json
    import subprocess

    proc = subprocess.run([sys.executable, "-c", _RECORD_CHILD, str(batch), str(duration), str(every)],
                          capture_output=True, text=True, check=True)
    fig = json.loads(proc.stdout.strip().splitlines()[-1])
    samples = math.prod(fig["shape"])
    return {"sim.record.batch": batch, "sim.record.duration_s": duration, "sim.record.every_s": every,
            "sim.record.wall_s": fig["wall_s"], "sim.record.peak_rss_mb": fig["max_rss_mb"],
            "sim.record.rss_before_run_mb": fig["rss_before_mb"], "sim.record.traced_peak_mb": fig["traced_peak_mb"],
            "sim.record.in_memory_float32_mb": 4 * samples * 4 / 2**20,
            "sim.record.in_memory_float64_mb": 4 * samples * 8 / 2**20, "sim.record.engine": fig["engine"]}


def benchmark(*, quick: bool = False, fd_settings: int = 20, fd_lengths: int = 30, fd_duration: float = 3000.0,
              record: bool = True) -> dict:
    """Measure the simulator: the compiled kernels (C, numba) vs the numpy engine in the same run; a flat dict.

    Every figure is one whole public :func:`simulate` call (setup, dt check, run, result), CPU and wall, on each
    engine this machine runs (``c`` with a C compiler, ``numba`` when installed, ``numpy``), with the ratios
    beside it (``<name>.c_vs_numpy_cpu`` / ``_wall``, ``<name>.numba_vs_numpy_*``, ``<name>.c_vs_numba_*``):

    * ``sim.batch<B>``: ``B`` = 1, 256, 4096 attacked paper rings (40 vehicles, Type I δ = 0.06, per-ring gap
      noise seeds); ``sim.ring<m>``: one ring of ``m`` = 40, 400, 4000 vehicles (35 m per vehicle).
    * ``sim.yardstick.*`` (:func:`yardstick`, numba) and ``sim.yardstick_c.*`` (:func:`yardstick_c`, the same
      hand-written loop in C with the C kernel's flags) and ``sim.yardstick_cvec.*`` (:func:`yardstick_c` with
      ``vectorised=True``, the ring written for the vectoriser) and ``sim.yardstick_clane.*`` (``lanes=True``, the
      same in the C kernel's lane layout), 256 paper rings, same horizon;
      ``sim.yardstick_best.cpu_vehicle_steps_per_s`` is the fastest of them (the machine's limit for this ring),
      and ``sim.batch256.<engine>_vs_yardstick`` (CPU) the whole public call against it.
    * ``sim.python_loop.vehicle_steps_per_s``: :func:`plain_loop`, the honest plain-Python float loop, with
      ``sim.batch256.<engine>_vs_python`` and ``sim.ring40.<engine>_vs_python`` (wall).
    * ``sim.setup.ring4000_s`` / ``sim.setup.batch4096_s``: one-step runs (setup incl. the default dt check).
    * ``sim.record.*``: :func:`record_memory` (1024 rings × 3000 s recorded every 1 s, float32, streamed).
    * ``sim.fd_sweep_*``: a fundamental-diagram sweep (Type II pairs × ring lengths) on the default engine.

    Parameters
    ----------
    quick : bool
        Shorter horizons, no fundamental-diagram sweep, a small recording run.
    fd_settings, fd_lengths : int
        Type II settings and ring lengths of the fundamental-diagram sweep (0 settings: skipped).
    fd_duration : float
        Its horizon [s].
    record : bool
        Run the recording-memory figure.

    Returns
    -------
    dict
        Flat figures (vehicle-steps per second, seconds, MB, ratios).
    """
    from stabtools.sim.metrics import fundamental_diagram

    out: dict[str, float] = {}
    scale = 0.1 if quick else 1.0
    attacked = mixed_ring(attack="type1", attack_params={"delta": 0.06})
    compiled = _compiled_engines()
    engines = (*compiled, "numpy")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StabilityWarning)
        _say("loading / compiling the kernels")
        for eng in engines:
            simulate(attacked, duration=1.0, engine=eng)  # compile / load once (not the simulator's speed)
            simulate(mixed_ring(), duration=1.0, engine=eng)
        for batch, duration in ((1, 600.0), (256, 300.0), (4096, 30.0)):
            ics = [InitialCondition(gap_noise=0.5, seed=k) for k in range(batch)]
            _engines(out, f"sim.batch{batch}",
                     lambda eng, batch=batch, duration=duration, ics=ics: simulate(
                         [attacked] * batch, duration=duration * scale, initial=ics, engine=eng), engines)
        for m, duration in ((40, 600.0), (400, 300.0), (4000, 60.0)):
            ring = mixed_ring(m, 35.0 * m)
            _engines(out, f"sim.ring{m}", lambda eng, ring=ring, duration=duration: simulate(
                ring, duration=duration * scale, initial=InitialCondition(gap_noise=0.5), engine=eng), engines)
        yards = []
        if "numba" in compiled:
            _say("yardstick (hand-written numba ring kernel)")
            out.update(yardstick(duration=300.0 * scale))
            yards.append(out["sim.yardstick.cpu_vehicle_steps_per_s"])
        if "c" in compiled:
            _say("yardstick (the same loop in C)")
            out.update(yardstick_c(duration=300.0 * scale))
            yards.append(out["sim.yardstick_c.cpu_vehicle_steps_per_s"])
            _say("yardstick (the ring in C written for the vectoriser)")
            out.update(yardstick_c(duration=300.0 * scale, vectorised=True))
            yards.append(out["sim.yardstick_cvec.cpu_vehicle_steps_per_s"])
            _say("yardstick (the ring in C in the kernel's lane layout)")
            out.update(yardstick_c(duration=300.0 * scale, lanes=True))
            yards.append(out["sim.yardstick_clane.cpu_vehicle_steps_per_s"])
        if yards:
            best = out["sim.yardstick_best.cpu_vehicle_steps_per_s"] = max(yards)
            for eng in compiled:
                out[f"sim.batch256.{eng}_vs_yardstick"] = out[f"sim.batch256.{eng}.cpu_vehicle_steps_per_s"] / best
            _say(f"yardstick (fastest hand-written loop) {best:.3g} veh-steps/s CPU; the kernels (whole simulate "
                 "call): " + ", ".join(f"{e} {out[f'sim.batch256.{e}_vs_yardstick']:.2f}x it" for e in compiled))
        _say("plain Python loop")
        py = plain_loop(n=40, duration=60.0 * scale)
        out["sim.python_loop.vehicle_steps_per_s"] = py
        for eng in compiled:
            out[f"sim.batch256.{eng}_vs_python"] = out[f"sim.batch256.{eng}.vehicle_steps_per_s"] / py
            out[f"sim.ring40.{eng}_vs_python"] = out[f"sim.ring40.{eng}.vehicle_steps_per_s"] / py
        _say("setup")
        big = mixed_ring(4000, 35.0 * 4000)
        _, wall, cpu = _timed(lambda: simulate(big, duration=0.1))
        out["sim.setup.ring4000_s"], out["sim.setup.ring4000_cpu_s"] = wall, cpu
        _, wall, cpu = _timed(lambda: simulate([attacked] * 4096, duration=0.1))
        out["sim.setup.batch4096_s"], out["sim.setup.batch4096_cpu_s"] = wall, cpu
    if record:
        _say("recording memory")
        out.update(record_memory(batch=128 if quick else 1024, duration=300.0 if quick else 3000.0))
    if fd_settings and not quick:
        _say("fundamental-diagram sweep")
        pairs = [(d1, d2) for d1 in (-0.3, 0.0, 0.4, 0.8) for d2 in (-0.7, -0.3, 0.0, 0.4, 0.8)][:fd_settings]
        settings = [mixed_ring(attack="type2", attack_params={"delta1": d1, "delta2": d2}) for d1, d2 in pairs]
        lengths = np.linspace(600.0, 4000.0, fd_lengths)
        tracemalloc.start()
        t0 = time.perf_counter()
        with warnings.catch_warnings():  # weakly damped modes of some settings trip the Euler dt warning
            warnings.simplefilter("ignore", StabilityWarning)
            fd = fundamental_diagram(settings, lengths, duration=fd_duration)
        wall = time.perf_counter() - t0
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        steps = len(settings) * fd_lengths * 40 * round(fd_duration / 0.1)
        out["sim.fd_sweep.scenarios"] = len(settings) * fd_lengths
        out["sim.fd_sweep_peak_mb"] = peak / 2**20
        out["sim.fd_sweep_wall_s"] = wall
        out["sim.fd_sweep.vehicle_steps_per_s"] = steps / wall
        out["sim.fd_sweep.collided"] = int(np.count_nonzero(fd.collided))
    out["sim.process_max_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {k: (float(v) if isinstance(v, float) and math.isfinite(v) else v) for k, v in out.items()}


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(benchmark(quick="--quick" in sys.argv), indent=2))
