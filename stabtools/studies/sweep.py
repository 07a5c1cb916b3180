"""Parameter sweeps over ring scenarios, run locally on a process pool or on a Dask cluster.

A sweep is a grid (cartesian product) or a list of scenarios over the fields of
:data:`~stabtools.studies.sweep_scenarios.FIELDS` — δ, δ1, δ2, ACC share (``acc_every`` or ``penetration``),
attacked share / pattern (``attacked_every`` or ``attacked_share``), ring length, vehicles, seed, initial
perturbation — and model parameters (``"hdv.T"``, ``"acc.k1"``, …).  :func:`run_sweep` returns a tidy
:class:`SweepResult`: one row per scenario with its inputs, the linear prediction
(:func:`~stabtools.linear.ring.analyze_ring`: equilibrium speed, max Re λ, stable) and the simulated metrics
(p_r per TTC threshold, mean speed, flow, speed-std oscillation, collisions, energy by
:func:`~stabtools.sim.energy.energy_from_trajectory`).

Execution
---------
Scenarios are grouped into batches (same number of vehicles, consecutive chunks of ``batch_size`` in grid
order; :func:`~stabtools.studies.sweep_scenarios.plan_batches`) and each batch is one call of the batched
simulator.  The plan never depends on the number of workers, and the simulator computes every scenario of a
batch exactly as if it ran alone, so the table is bit-identical for any executor and worker count.

* ``workers=0``: in this process; ``workers=N``: a :class:`concurrent.futures.ProcessPoolExecutor` of ``N``
  processes; ``None``: ``os.cpu_count()`` processes.
* ``executor=``: any :class:`concurrent.futures.Executor` (it is used, not shut down).
* Dask (``pip install "stabtools[dask]"``): ``scheduler="tcp://host:8786"`` connects a
  ``distributed.Client`` to a running cluster; ``dask_local=N`` starts a local cluster of ``N`` single-threaded
  worker processes.  Batches go through ``client.get_executor()``.

Pointing a sweep at a real cluster: start a scheduler (``dask scheduler`` prints ``tcp://host:8786``) and
workers on the machines (``dask worker tcp://host:8786 --nworkers 8 --nthreads 1``), with the same stabtools
version installed in every worker's environment (workers import :mod:`stabtools.studies.sweep_scenarios`);
then ``run_sweep(grid, scheduler="tcp://host:8786", results_path="sweep.jsonl")`` or ``stabtools sweep
grid.toml --out DIR --scheduler tcp://host:8786``.  Only the client writes the results file.  Use one thread
per worker (numpy inside a batch is single-threaded work; threads would only contend).

Results file and resume
-----------------------
With ``results_path`` every finished batch is appended to a JSON-lines file (first line a header with the
settings and a fingerprint of the scenario list, then one strict-JSON row per line, NaN/inf as ``null``) and
flushed, so an interrupted sweep (Ctrl-C, a lost worker) keeps its finished rows.  ``resume=True`` reads the
file, checks the header matches, skips finished scenarios and appends the rest; a truncated last line is
ignored.  Without ``resume`` an existing non-empty file is refused.

Limits: the number of scenarios (``max_scenarios``), values per axis (``max_sweep``), vehicles
(``max_vehicles``, ``max_dense_vehicles``), ``batch_size`` (``max_batch``), steps and memory of one batch
(:func:`~stabtools.core.limits.check_simulation`) and ``workers`` are checked before any work starts.

Owns :func:`run_sweep`, :class:`SweepResult`, :func:`read_results`.  May import ``stabtools.core``,
``stabtools.models``, ``stabtools.linear``, ``stabtools.sim`` and ``stabtools.studies.sweep_scenarios``.
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import hashlib
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from stabtools.core.errors import ParameterError
from stabtools.core.jsonio import dumps, from_jsonable
from stabtools.core.limits import DEFAULT_LIMITS, Limits, check_count, check_simulation
from stabtools.studies.sweep_scenarios import (
    FIELDS,
    check_scenarios,
    expand,
    metric_columns,
    plan_batches,
    run_batch,
    scenario_key,
)

__all__ = ["run_sweep", "SweepResult", "read_results", "FIELDS", "MAX_WORKERS"]

#: Largest accepted ``workers`` / ``dask_local``.
MAX_WORKERS = 256
_SCHEMES = ("euler", "ballistic")
_ENERGY = ("vt-cpfm", "vt-cpem")
_ENGINES = ("auto", "eager", "c", "numba", "numpy")


@dataclass(frozen=True)
class SweepResult:
    """The tidy table of a sweep: one row (a dict) per scenario, in scenario order.

    Attributes
    ----------
    rows : tuple of dict
        ``scenario`` (index), ``key`` (content hash), the inputs, then the linear prediction and simulated
        metrics (columns :attr:`columns`); undefined numbers are ``None``.
    columns : tuple of str
    settings : dict
        The run settings (``duration`` [s], ``dt`` [s], ``scheme``, ``warmup`` [s], …).
    n_batches, n_run : int
        Batches of the plan and batches run by this call (0 when everything was resumed).
    """

    rows: tuple[dict, ...]
    columns: tuple[str, ...]
    settings: dict = field(default_factory=dict)
    n_batches: int = 0
    n_run: int = 0

    def __len__(self) -> int:
        return len(self.rows)

    def column(self, name: str) -> list:
        """The values of one column, in scenario order.

        Parameters
        ----------
        name : str
            Column name.

        Returns
        -------
        list
        """
        if name not in self.columns:
            raise ParameterError(f"unknown column '{name}'; choose from {', '.join(self.columns)}")
        return [r.get(name) for r in self.rows]

    def to_csv(self, path) -> Path:
        """Write the table as CSV (empty cell for ``None``). Returns the path.

        Parameters
        ----------
        path : str or Path
            Output file.

        Returns
        -------
        Path
        """
        path = Path(path)
        with open(path, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(self.columns), extrasaction="ignore")
            w.writeheader()
            for r in self.rows:
                w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in self.columns})
        return path

    def to_json(self, path) -> Path:
        """Write ``{"settings", "columns", "rows"}`` as strict JSON (``null`` for NaN/inf). Returns the path.

        Parameters
        ----------
        path : str or Path
            Output file.

        Returns
        -------
        Path
        """
        path = Path(path)
        path.write_text(dumps({"settings": self.settings, "columns": list(self.columns),
                               "rows": list(self.rows)}, indent=1) + "\n")
        return path

    def to_parquet(self, path) -> Path:
        """Write the table as Parquet (needs ``pyarrow``). Returns the path.

        Parameters
        ----------
        path : str or Path
            Output file.

        Returns
        -------
        Path

        Raises
        ------
        ImportError
            Without ``pyarrow``.
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.table({c: [r.get(c) for r in self.rows] for c in self.columns})
        pq.write_table(table, str(path))
        return Path(path)


def _settings(duration, dt, scheme, warmup, v_max, stats_every, ttc_thresholds, energy, engine, limits,
              max_vehicles, batch_size) -> dict:
    if engine not in _ENGINES:
        raise ParameterError(f"unknown engine '{engine}'; choose from {', '.join(_ENGINES)}")
    if scheme not in _SCHEMES:
        raise ParameterError(f"unknown scheme '{scheme}'; choose from {', '.join(_SCHEMES)}")
    if energy is not None and energy not in _ENERGY:
        raise ParameterError(f"unknown energy model '{energy}'; choose from {', '.join(_ENERGY)} or None")
    thr = [float(t) for t in ttc_thresholds]
    increasing = all(b > a for a, b in zip(thr, thr[1:], strict=False))
    if not thr or any(not (math.isfinite(t) and t > 0) for t in thr) or not increasing:
        raise ParameterError(f"The 'ttc_thresholds' parameter must be increasing positive numbers. "
                             f"Got {ttc_thresholds!r} instead.")
    check_count("ttc_thresholds", len(thr), "max_attacks", limits=limits, command="sweep")
    check_simulation(vehicles=max_vehicles, duration=duration, dt=dt, batch=batch_size,
                     record_every=dt if energy else None, stats_every=stats_every, limits=limits,
                     command="sweep (one batch)")
    if not (math.isfinite(warmup) and 0 <= warmup <= duration):
        raise ParameterError(f"The 'warmup' parameter must be in [0, duration]. Got {warmup!r} instead.")
    if not (math.isfinite(v_max) and v_max > 0):
        raise ParameterError(f"The 'v_max' parameter must be > 0. Got {v_max!r} instead.")
    return {"duration": float(duration), "dt": float(dt), "scheme": scheme, "warmup": float(warmup),
            "v_max": float(v_max), "stats_every": None if stats_every is None else float(stats_every),
            "ttc_thresholds": thr, "energy": energy, "engine": engine}


def read_results(path) -> tuple[dict | None, list[dict]]:
    """The header and the rows of a results file (JSON lines); a truncated last line is ignored.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    (dict or None, list of dict)
    """
    header, rows = None, []
    with open(path) as fh:
        for line in fh:
            try:
                obj = from_jsonable(json.loads(line))
            except json.JSONDecodeError:
                continue  # an interrupted write
            if isinstance(obj, dict) and "_sweep" in obj:
                header = obj["_sweep"]
            elif isinstance(obj, dict):
                rows.append(obj)
    return header, rows


def _fingerprint(keys: Sequence[str]) -> str:
    return hashlib.sha256("\n".join(keys).encode()).hexdigest()[:20]


def _make_executor(workers, executor, scheduler, dask_local):
    """(executor, cleanup callable or None); ``(None, None)`` runs in process."""
    chosen = sum(x is not None for x in (executor, scheduler, dask_local))
    if chosen > 1:
        raise ParameterError("give at most one of executor=, scheduler=, dask_local=")
    if executor is not None:
        if not isinstance(executor, cf.Executor):
            raise ParameterError(f"The 'executor' parameter must be a concurrent.futures.Executor. Got "
                                 f"{type(executor).__name__} instead.")
        return executor, None
    if scheduler is not None or dask_local is not None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ParameterError('Dask execution needs the optional extra: pip install "stabtools[dask]"') from None
        if scheduler is not None:
            client = Client(scheduler)
            return client.get_executor(), client.close
        n = check_count("dask_local", dask_local, "max_batch", command="sweep")
        if n > MAX_WORKERS:
            raise ParameterError(f"sweep: dask_local = {n} exceeds the limit {MAX_WORKERS}")
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)

        def close():
            client.close()
            cluster.close()

        return client.get_executor(), close
    n = (os.cpu_count() or 1) if workers is None else workers
    if n == 0:
        return None, None
    check_count("workers", n, "max_batch", command="sweep")
    if n > MAX_WORKERS:
        raise ParameterError(f"sweep: workers = {n} exceeds the limit {MAX_WORKERS}")
    pool = cf.ProcessPoolExecutor(max_workers=n)
    return pool, lambda: pool.shutdown(wait=True, cancel_futures=True)


def run_sweep(
    grid_or_rows,
    *,
    base: Mapping | None = None,
    duration: float = 300.0,
    dt: float = 0.1,
    scheme: str = "euler",
    warmup: float = 0.0,
    v_max: float = 30.0,
    stats_every: float | None = 1.0,
    ttc_thresholds: Sequence[float] = (1.5, 2.0, 2.5, 3.0, 3.5, 4.0),
    energy: str | None = "vt-cpfm",
    engine: str = "auto",
    batch_size: int = 64,
    workers: int | None = None,
    executor: cf.Executor | None = None,
    scheduler: str | None = None,
    dask_local: int | None = None,
    results_path=None,
    resume: bool = False,
    progress: bool = True,
    limits: Limits | None = None,
    max_scenarios: int = 1_000_000,
) -> SweepResult:
    """Run a sweep of ring scenarios and return its tidy table.

    Parameters
    ----------
    grid_or_rows : mapping or sequence of mapping
        Axes ``{"delta": [...], "penetration": [...], "hdv": {"T": [...]}}`` (cartesian product, last axis
        fastest) or explicit rows; fields in :data:`FIELDS` plus ``"hdv.<param>"`` / ``"acc.<param>"``.
    base : mapping, optional
        Fields shared by all scenarios (defaults: the paper's 40-vehicle, 1400 m ring, 20 % OVRV ACCs).
    duration : float
        Simulated horizon [s], a multiple of ``dt``.
    dt : float
        Time step [s].
    scheme : {"euler", "ballistic"}
        Integration scheme of :func:`~stabtools.sim.api.simulate`.
    warmup : float
        TTC samples, mean speed and energy start at this time [s].
    v_max : float
        Speed limit [m/s].
    stats_every : float or None
        Period of the speed-std series [s].
    ttc_thresholds : sequence of float
        TTC thresholds [s] of the p_r columns.
    energy : {"vt-cpfm", "vt-cpem"} or None
        Energy model (records every step: memory grows with ``batch_size × vehicles × steps``); ``None``
        skips energy.
    engine : {"auto", "eager", "c", "numba", "numpy"}
        Simulator engine (where :func:`~stabtools.sim.api.simulate` offers the choice; results are
        bit-identical between engines where the simulator says so).
    batch_size : int
        Scenarios per simulator call (the unit of work of one worker).
    workers : int or None
        Worker processes (``0``: in this process; ``None``: ``os.cpu_count()``).
    executor : concurrent.futures.Executor, optional
        Run batches on this executor instead (not shut down here).
    scheduler : str, optional
        Address of a Dask scheduler, e.g. ``"tcp://host:8786"``.
    dask_local : int, optional
        Start a local Dask cluster with this many worker processes.
    results_path : str or Path, optional
        Append-only JSON-lines results file (see the module docstring).
    resume : bool
        Continue from ``results_path``, skipping finished scenarios.
    progress : bool
        Show a tqdm progress bar over batches (on stderr).
    limits : Limits, optional
        Size limits (default :data:`~stabtools.core.limits.DEFAULT_LIMITS`).
    max_scenarios : int
        Largest accepted number of scenarios.

    Returns
    -------
    SweepResult

    Raises
    ------
    ParameterError
        Any invalid field or setting, a size above its limit, a results file that exists (without
        ``resume``) or belongs to another sweep (message names the field).
    """
    lim = limits or DEFAULT_LIMITS
    scenarios = check_scenarios(expand(grid_or_rows, limits=lim, max_scenarios=max_scenarios), base, limits=lim)
    batch_size = check_count("batch_size", batch_size, "max_batch", limits=lim, command="sweep")
    if workers is not None:
        check_count("workers", workers, "max_batch", limits=lim, command="sweep", minimum=0)
    settings = _settings(duration, dt, scheme, warmup, v_max, stats_every, ttc_thresholds, energy, engine, lim,
                         max(sc["vehicles"] for sc in scenarios), batch_size)
    keys = [scenario_key(sc, settings) for sc in scenarios]
    header = {"settings": settings, "n_scenarios": len(scenarios), "fingerprint": _fingerprint(keys)}
    inputs = list(dict.fromkeys(k for sc in scenarios for k in sc))
    columns = ("scenario", "key", *inputs, *metric_columns(settings["ttc_thresholds"]))

    done: dict[int, dict] = {}
    fh = None
    if results_path is not None:
        path = Path(results_path)
        exists = path.exists() and path.stat().st_size > 0
        if exists and not resume:
            raise ParameterError(f"sweep: results file {path} exists; pass resume=True (--resume) or remove it")
        if exists:
            old_header, old_rows = read_results(path)
            if old_header is not None and old_header.get("fingerprint") != header["fingerprint"]:
                raise ParameterError(f"sweep: results file {path} belongs to another sweep (different scenarios "
                                     "or settings); use another path")
            for r in old_rows:
                i = r.get("scenario")
                if isinstance(i, int) and 0 <= i < len(keys) and r.get("key") == keys[i]:
                    done[i] = r
        path.parent.mkdir(parents=True, exist_ok=True)
        if exists:
            with open(path, "rb") as old:
                old.seek(-1, os.SEEK_END)
                cut = old.read(1) != b"\n"
        fh = open(path, "a")
        if exists and cut:
            fh.write("\n")  # end the line an interruption cut, so the next row starts on its own line
        if not exists:
            fh.write(dumps({"_sweep": header}) + "\n")
            fh.flush()

    plan = plan_batches(scenarios, batch_size)
    todo = [[i for i in b if i not in done] for b in plan]
    todo = [b for b in todo if b]
    payloads = [(b, [scenarios[i] for i in b], [keys[i] for i in b], settings) for b in todo]

    def record(rows):
        rows = [json.loads(dumps(r)) for r in rows]  # the same values a resumed row has (strict JSON)
        for r in rows:
            done[r["scenario"]] = r
        if fh is not None:
            fh.write("".join(dumps(r) + "\n" for r in rows))
            fh.flush()

    from tqdm.auto import tqdm

    bar = tqdm(total=len(payloads), unit="batch", desc="sweep", disable=not progress or not payloads)
    try:
        pool, cleanup = (None, None) if not payloads else _make_executor(workers, executor, scheduler, dask_local)
        try:
            if pool is None:
                for p in payloads:
                    record(run_batch(p))
                    bar.update()
            else:
                futures = [pool.submit(run_batch, p) for p in payloads]
                recorded: set = set()
                try:
                    for fut in cf.as_completed(futures):
                        record(fut.result())
                        recorded.add(fut)
                        bar.update()
                except BaseException:
                    for f in futures:
                        f.cancel()
                    # keep every batch that did finish (a lost worker or Ctrl-C loses only the rest)
                    for f in futures:
                        if f not in recorded and f.done() and not f.cancelled() and f.exception() is None:
                            record(f.result())
                    raise
        finally:
            if cleanup is not None:
                cleanup()
    finally:
        bar.close()
        if fh is not None:
            fh.close()
    rows = tuple(done[i] for i in range(len(scenarios)))
    return SweepResult(rows=rows, columns=columns, settings=settings, n_batches=len(plan), n_run=len(payloads))
