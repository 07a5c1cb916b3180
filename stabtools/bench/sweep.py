"""Benchmark: sweep throughput (scenarios per second) with 1 and 2 worker processes and the scaling ratio, and
the large metrics-only sweep of :func:`large` (``python -m stabtools.bench.sweep --scenarios 100000``).

May import ``stabtools.studies`` (layer ``bench``).
"""

from __future__ import annotations

import math
import sys
import time

__all__ = ["benchmark", "large"]

#: The sweep's fixed fields: the paper's 40-vehicle, 1400 m ring, 20 % ACCs under a Type I attack, noisy start.
BASE = {"vehicles": 40, "length": 1400.0, "attack": "type1", "gap_noise": 0.5}


def _grid(n_delta: int, n_seed: int) -> dict:
    import numpy as np

    return {"delta": [float(d) for d in np.linspace(-0.1, 0.1, n_delta)], "seed": list(range(n_seed))}


def benchmark(*, quick: bool = False) -> dict:
    """Run the same sweep (40-vehicle rings, 20 % ACC, Type I δ grid, seeds) with 1 and 2 processes.

    Parameters
    ----------
    quick : bool
        Fewer scenarios and a shorter horizon.

    Returns
    -------
    dict
        ``sweep.scenarios``, ``sweep.scenarios_per_s_1``, ``sweep.scenarios_per_s_2``, ``sweep.scaling_2_over_1``
        (pool start-up included; both runs produce identical rows, checked).
    """
    from stabtools.studies.sweep import run_sweep

    n_seed = 8 if quick else 32
    grid = _grid(8, n_seed)
    kw = {"duration": 60.0 if quick else 300.0, "dt": 0.1, "energy": None, "batch_size": 16, "progress": False}
    out: dict = {"sweep.scenarios": 8 * n_seed, "sweep.duration_s": kw["duration"], "sweep.dt_s": kw["dt"]}
    rows = {}
    for w in (1, 2):
        print(f"[bench sweep] {8 * n_seed} scenarios, {w} worker(s)", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        rows[w] = run_sweep(grid, base=BASE, workers=w, **kw).rows
        out[f"sweep.wall_s_{w}"] = time.perf_counter() - t0
        out[f"sweep.scenarios_per_s_{w}"] = out["sweep.scenarios"] / out[f"sweep.wall_s_{w}"]
    out["sweep.scaling_2_over_1"] = out["sweep.scenarios_per_s_2"] / out["sweep.scenarios_per_s_1"]
    out["sweep.identical_rows"] = rows[1] == rows[2]
    return out


def large(*, scenarios: int = 100_000, duration: float = 1800.0, workers: int = 2, batch_size: int = 256,
          engine: str = "numba", progress: bool = True) -> dict:
    """A large metrics-only sweep: ``scenarios`` 40-vehicle rings (δ grid × seeds), ``duration`` s, no energy.

    Parameters
    ----------
    scenarios : int
        Number of scenarios (rounded up to a δ grid of 100 values times a number of seeds).
    duration : float
        Simulated horizon of every scenario [s] (``dt`` = 0.1 s).
    workers : int
        Worker processes of :func:`~stabtools.studies.sweep.run_sweep`.
    batch_size : int
        Scenarios per simulator call.
    engine : {"numba", "numpy", "auto"}
        Simulator engine.
    progress : bool
        Show the sweep's progress bar (stderr).

    Returns
    -------
    dict
        ``sweep_large.scenarios``, ``.wall_s``, ``.cpu_s`` (this process and its finished workers),
        ``.scenarios_per_s``, ``.vehicle_steps_per_s`` (wall, the full horizon of every scenario),
        ``.live_vehicle_steps_per_s`` (only the steps before a collision), ``.collided`` (rows whose ring collided) and
        ``.extrapolated_100k_wall_s`` (the wall time of 100,000 scenarios at the measured rate).
    """
    import resource

    from stabtools.studies.sweep import run_sweep

    n_delta = 100 if scenarios >= 100 else scenarios
    n_seed = math.ceil(scenarios / n_delta)
    grid = _grid(n_delta, n_seed)
    n = n_delta * n_seed

    def cpu():
        return sum(resource.getrusage(who).ru_utime + resource.getrusage(who).ru_stime
                   for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))

    t0, c0 = time.perf_counter(), cpu()
    res = run_sweep(grid, base=BASE, duration=duration, dt=0.1, energy=None, engine=engine, workers=workers,
                    batch_size=batch_size, progress=progress)
    wall, cpu_s = time.perf_counter() - t0, cpu() - c0
    steps = n * BASE["vehicles"] * (round(duration / 0.1) + 1)
    collided = sum(1 for r in res.rows if r.get("collided"))
    # steps actually simulated: a collided ring is frozen (and skipped) after its collision step
    live = sum(BASE["vehicles"] * (round((r["collision_time"] if r.get("collided") else duration) / 0.1) + 1)
               for r in res.rows)
    return {"sweep_large.scenarios": n, "sweep_large.duration_s": duration, "sweep_large.workers": workers,
            "sweep_large.batch_size": batch_size, "sweep_large.wall_s": wall, "sweep_large.cpu_s": cpu_s,
            "sweep_large.scenarios_per_s": n / wall, "sweep_large.vehicle_steps_per_s": steps / wall,
            "sweep_large.collided": collided, "sweep_large.live_vehicle_steps_per_s": live / wall,
            "sweep_large.extrapolated_100k_wall_s": 100_000 * wall / n}


if __name__ == "__main__":  # pragma: no cover
    import argparse
    import json

    ap = argparse.ArgumentParser(description="the large metrics-only sweep benchmark")
    ap.add_argument("--scenarios", type=int, default=100_000)
    ap.add_argument("--duration", type=float, default=1800.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--batch-size", type=int, default=256)
    ap.add_argument("--engine", default="numba", choices=("numba", "numpy", "auto"))
    a = ap.parse_args()
    print(json.dumps(large(scenarios=a.scenarios, duration=a.duration, workers=a.workers, batch_size=a.batch_size,
                           engine=a.engine), indent=2))
