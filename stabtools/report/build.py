"""The report builder: run a scenario's analyses and assemble a :class:`~stabtools.report.render.Report`.

Each ``_section_*`` function runs one analysis of the spec through the public library functions, and returns
a :class:`Section` plus the numbers it shows (for ``summary.json``) and its paper-vs-ours comparison rows; the
analytic ones live in :mod:`stabtools.report.sections`, the simulated ones in :mod:`stabtools.report.simsections`
and the parameter sweep in :mod:`stabtools.report.sweepsection`.
This module owns :func:`build_report`, :func:`run_report`, the ``SECTIONS`` wiring, the units of work a build
is split into (:func:`plan_units`, :func:`run_unit`, :class:`UnitResult`), their merge, the paper-vs-ours
section and the move of wall-clock values to ``timings.json``.  May import: :mod:`stabtools.report` modules
below it (``sections``, ``simsections`` and ``sweepsection`` inside :func:`_sim_sections`, ``context``,
``blocks``, ``document``, ``spec``, ``writer``), :mod:`stabtools.studies.sweep` (its executor factory) and numpy.
Rendering (:mod:`stabtools.report.render`) and plotting (:mod:`stabtools.plotting`) only consume these results.

Parallel builds
---------------
A build is a list of *units*: one per enabled analysis, except that the analyses whose attacks are
independent (space-time diagrams, fundamental diagrams, energy) get one unit per attack, and the TTC table's
sensitivity study is a unit of its own.  Each unit runs in a fresh :class:`ReportContext` (in this process or
in a worker) and returns a :class:`UnitResult` (its section, the ``summary`` keys it set, its comparison rows,
warnings and time); nothing is shared between units.  The results are merged in the fixed unit order, so
``summary.json`` is byte-identical for any ``jobs`` and executor.  ``jobs = 1`` runs the units here;
``jobs = N`` on ``N`` processes (default: all cores): this one and a
:class:`concurrent.futures.ProcessPoolExecutor` of ``N − 1`` workers, each taking the next unit when free;
``scheduler=`` / ``dask_local=`` on a Dask cluster (``stabtools[dask]``; see :mod:`stabtools.studies.sweep`).

``summary.json`` key paths (under ``"summary"``) are documented in ``reports/README.md``:
``parameters``, ``assumptions``, ``single_vehicle.<model>``, ``attack_regions.<attack>``,
``worst_case.<attack>``, ``mixed_ring.<attack>``, ``simulations.<attack>``, ``ttc_table.<attack>``,
``fundamental_diagrams.<attack>``, ``prediction_vs_simulation``, ``sweep``, ``paper_comparison`` (every row
of the comparison tables); wall-clock values (per-analysis times, solver ``solve_time``) go to ``timings.json``.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import importlib
import multiprocessing
import os
import threading
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stabtools import __version__
from stabtools.core.errors import ParameterError
from stabtools.report.blocks import Comparison, Section, Text
from stabtools.report.context import UNSTATED, ReportContext
from stabtools.report.document import Report
from stabtools.report.sections import (
    _section_errata,
    _section_mixed_ring,
    _section_parameters,
    _section_regions,
    _section_single_vehicle,
    _section_worst_case,
)
from stabtools.report.spec import Scenario, load_spec
from stabtools.report.writer import progress, write_report

__all__ = ["build_report", "run_report", "ReportContext", "UnitResult", "plan_units", "run_unit", "MAX_JOBS"]

#: Largest accepted ``jobs``.
MAX_JOBS = 256

# -- analytic sections: stabtools.report.sections; simulation-based: stabtools.report.simsections -------------

SECTIONS: dict[str, Callable[[ReportContext], Section]] = {
    "single_vehicle": _section_single_vehicle,
    "attack_regions": _section_regions,
    "worst_case": _section_worst_case,
    "mixed_ring": _section_mixed_ring,
}

#: Analyses whose attacks are simulated independently of each other: one unit of work per attack.
PER_ATTACK = ("simulations", "fundamental_diagrams", "energy")
#: The part name of the TTC table's sensitivity study (a unit of its own).
SENSITIVITY = "sensitivity"


@dataclass(frozen=True)
class UnitResult:
    """What one unit of a build returns (picklable: it may come back from a worker process).

    Attributes
    ----------
    name : str
        The analysis (``"fundamental_diagrams"``).
    part : str or None
        The attack of a per-attack unit, ``"sensitivity"``, or None for a whole analysis.
    section : Section
        The unit's section (its figures are PNG bytes).
    summary : dict
        The ``summary.json`` keys the unit set, in the order it set them.
    comparisons : tuple of (str, ComparisonRow)
        Its paper-vs-ours rows with their section labels.
    warnings : tuple of str
        ``"Category: message"`` of every warning it raised (RuntimeWarning of NaN arithmetic excluded).
    seconds : float
        Wall time of the unit [s].
    files : dict of str to str
        Extra data files it produced (``data/<name>`` → text).
    cpu_seconds : float
        CPU time of the process running the unit, spent on it [s] (:func:`time.process_time`).
    """

    name: str
    part: str | None
    section: Section
    summary: dict
    comparisons: tuple
    warnings: tuple[str, ...]
    seconds: float
    files: dict = dataclasses.field(default_factory=dict)
    cpu_seconds: float = 0.0


def _comparison_section(ctx: ReportContext) -> Section:
    rows = tuple(r for _, r in ctx.comparisons)
    ctx.summary["paper_comparison"] = [
        {"section": s, "quantity": r.quantity, "unit": r.unit, "paper": r.paper, "ours": r.ours,
         "difference": r.difference, "why": r.why} for s, r in ctx.comparisons]
    return Section("Paper vs ours", (
        Text("Every number the paper prints, beside ours. " + UNSTATED.capitalize() + "."),
        Comparison("paper-vs-ours", rows, "All comparisons of this report."),
    ), anchor="paper-vs-ours")


def plan_units(spec: Scenario) -> list[tuple[str, str | None]]:
    """The units of work of a build of ``spec``, in merge (report) order.

    Parameters
    ----------
    spec : Scenario
        The validated spec.

    Returns
    -------
    list of (str, str or None)
        ``(analysis, part)``: ``part`` is an attack name for the analyses of :data:`PER_ATTACK` with more than
        one attack, :data:`SENSITIVITY` for the TTC table's sensitivity study, otherwise None.
    """
    sims = _sim_sections()
    out: list[tuple[str, str | None]] = []
    for name in spec.analyses.enabled():
        if name not in SECTIONS and name not in sims:
            continue
        attacks = getattr(getattr(spec.analyses, name), "attacks", ())
        if name in PER_ATTACK and len(attacks) > 1:
            out.extend((name, a) for a in attacks)
        elif name == "ttc_table" and _has_sensitivity(spec):
            out.extend(((name, None), (name, SENSITIVITY)))
        else:
            out.append((name, None))
    if "sweep" in sims and getattr(spec, "sweep", None) is not None and spec.sweep.enabled:
        out.append(("sweep", None))
    return out


def _has_sensitivity(spec: Scenario) -> bool:
    return bool(spec.report.paper_comparison and spec.analyses.simulations.attacks)


def _with_attacks(spec: Scenario, name: str, attacks: tuple) -> Scenario:
    cfg = getattr(spec.analyses, name)
    analyses = dataclasses.replace(spec.analyses, **{name: dataclasses.replace(cfg, attacks=attacks)})
    return dataclasses.replace(spec, analyses=analyses)


def _unit_spec(spec: Scenario, name: str, part: str | None) -> Scenario:
    """The spec a unit runs: restricted to its attack (per-attack units); for the TTC table without its
    sensitivity study (a unit of its own), without the simulation attacks that study reads (the TTC table reads
    nothing else of ``analyses.simulations``)."""
    if name == "ttc_table" and part is None and _has_sensitivity(spec):
        return _with_attacks(spec, "simulations", ())
    if part is None or part == SENSITIVITY or name not in PER_ATTACK:
        return spec
    return _with_attacks(spec, name, (part,))


def run_unit(spec: Scenario, name: str, part: str | None = None) -> UnitResult:
    """Run one unit of a build in a fresh :class:`ReportContext` and return everything it produced.

    Parameters
    ----------
    spec : Scenario
        The validated spec.
    name : str
        The analysis (a key of ``SECTIONS``, of the simulated sections, or ``"sweep"``).
    part : str, optional
        An attack name (per-attack units) or :data:`SENSITIVITY`.

    Returns
    -------
    UnitResult

    Raises
    ------
    ParameterError
        An unknown analysis name.
    """
    sims = _sim_sections()
    if name not in SECTIONS and name not in sims:
        raise ParameterError(f"unknown analysis '{name}'; choose from {', '.join([*SECTIONS, *sims])}")
    ctx = ReportContext(_unit_spec(spec, name, part), quiet=True)
    t0, c0 = time.perf_counter(), time.process_time()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.simplefilter("ignore", category=RuntimeWarning)  # numpy NaN arithmetic on masked points
        if part == SENSITIVITY:
            from stabtools.report.simsections import _sensitivity_block

            section = _sensitivity_block(ctx)
        else:
            section = (SECTIONS.get(name) or sims[name])(ctx)
    notes = tuple(sorted({f"{w.category.__name__}: {w.message}" for w in caught}))
    return UnitResult(name, part, section, dict(ctx.summary), tuple(ctx.comparisons), notes,
                      time.perf_counter() - t0, dict(ctx.files), time.process_time() - c0)


def _run_payload(payload: tuple) -> UnitResult:
    return run_unit(*payload)


def _merge_group(results: list[UnitResult]) -> tuple[Section, dict, list, list[str]]:
    """One analysis from its units (in unit order): blocks concatenated, with the preamble every per-attack part
    repeats (the blocks before its first attack's, equal to the first part's leading blocks) kept once;
    summaries merged key by key, comparisons and warnings joined."""
    main = [r for r in results if r.part != SENSITIVITY]
    sens = [r for r in results if r.part == SENSITIVITY]
    first_blocks = main[0].section.blocks
    blocks: list = list(first_blocks)
    for r in main[1:]:
        own = r.section.blocks
        k = 0
        while k < min(len(own), len(first_blocks)) and own[k] == first_blocks[k]:
            k += 1
        blocks.extend(own[k:])
    blocks.extend(r.section for r in sens)
    first = main[0].section
    section = Section(first.title, tuple(blocks), anchor=first.anchor)
    summary: dict = {}
    for r in (*sens, *main):  # serial order: the sensitivity study wrote its key before the TTC table's
        for key, value in r.summary.items():
            if isinstance(value, dict) and isinstance(summary.get(key), dict):
                summary[key].update(value)
            else:
                summary[key] = value
    comparisons = [c for r in (*main, *sens) for c in r.comparisons]
    notes = sorted({w for r in results for w in r.warnings})
    return section, summary, comparisons, notes


def check_jobs(jobs, *, field: str = "jobs") -> int | None:
    """``jobs`` as an int in ``[1, MAX_JOBS]`` (None: all cores).

    Parameters
    ----------
    jobs : int or None
        Worker processes of a build.
    field : str
        Name in the message (``"--jobs"``, ``"report.jobs"``).

    Returns
    -------
    int or None

    Raises
    ------
    ParameterError
        Not an integer in ``[1, MAX_JOBS]``.
    """
    if jobs is None:
        return None
    if isinstance(jobs, bool) or not isinstance(jobs, int | np.integer) or not 1 <= jobs <= MAX_JOBS:
        raise ParameterError(f"The '{field}' parameter must be an integer in [1, {MAX_JOBS}]. Got {jobs!r} "
                             "instead.")
    return int(jobs)


def _executor(jobs: int, n_units: int, scheduler, dask_local):
    """``(executor or None, cleanup or None)`` for the build (None: run the units in this process).  A local
    build of ``jobs`` processes gets ``jobs − 1`` workers: this process runs units too (:func:`_run_local`)."""
    if scheduler is None and dask_local is None and (jobs <= 1 or n_units <= 1):
        return None, None
    from stabtools.studies.sweep import _make_executor

    workers = None if (scheduler is not None or dask_local is not None) else min(jobs - 1, n_units - 1)
    return _make_executor(workers, None, scheduler, dask_local)


def _run_units(spec: Scenario, units: list, *, jobs: int, scheduler, dask_local, quiet: bool) -> list[UnitResult]:
    """Every unit's result, in unit order; the slowest-looking units are started first."""
    pool, cleanup = _executor(jobs, len(units), scheduler, dask_local)
    bar = progress(total=len(units), desc="report", quiet=quiet)
    try:
        if pool is None:
            out = []
            for name, part in units:
                out.append(run_unit(spec, name, part))
                bar.update()
            return out
        order = sorted(range(len(units)), key=lambda i: -_COST.get(units[i][0], 1.0))
        local = scheduler is None and dask_local is None
        results = _run_local(spec, units, order, pool, jobs - 1, bar) if local else \
            _run_remote(spec, units, order, pool, bar)
        return [results[i] for i in range(len(units))]
    finally:
        bar.close()
        if cleanup is not None:
            cleanup()


def _run_remote(spec: Scenario, units: list, order: list[int], pool, bar) -> dict[int, UnitResult]:
    """All units on ``pool`` (a Dask cluster); this process only collects."""
    futures = {pool.submit(_run_payload, (spec, *units[i])): i for i in order}
    results: dict[int, UnitResult] = {}
    try:
        for fut in cf.as_completed(futures):
            results[futures[fut]] = fut.result()
            bar.update()
    except BaseException:
        for f in futures:
            f.cancel()
        raise
    return results


#: Modules the units import on first use (the kernel loaders, casadi, python-control, the plotting modules):
#: imported by :func:`_preload` before the workers fork, so each worker inherits them instead of importing its own
#: copy (numba too, when no C compiler works and the numba kernel is the one that runs).
_PRELOAD = ("stabtools.sim.ckernel", "stabtools.sim.kernel", "stabtools.regions.ringscan",
            "stabtools.regions.worstcase", "stabtools.linear.closedforms", "stabtools.linear.systems",
            "stabtools.studies.claims",
            "stabtools.plotting.linear", "stabtools.plotting.regions", "stabtools.plotting.systems",
            "stabtools.plotting.validation", "matplotlib.backends.backend_agg")


def _preload() -> None:
    """Import :data:`_PRELOAD` when workers start by ``fork`` (this process imports them anyway, for the units
    it runs itself); a module that fails to import is left to the unit that needs it."""
    if multiprocessing.get_start_method(allow_none=False) != "fork":
        return
    from stabtools.sim.ckernel import c_available

    for name in _PRELOAD if c_available() else ("numba", *_PRELOAD):
        try:
            importlib.import_module(name)
        except ImportError:  # pragma: no cover - optional dependency missing: the unit reports it
            continue


def _run_local(spec: Scenario, units: list, order: list[int], pool, workers: int, bar) -> dict[int, UnitResult]:
    """The units on ``workers`` processes of ``pool`` *and* this one, each taking the next unit of ``order``
    when it is free (a worker's finished future hands its process the next unit from its callback; this
    process runs one unit at a time between them).  A build of ``jobs`` processes so pays the imports and
    per-process caches of ``jobs − 1`` workers, not ``jobs``; the results are merged in unit order, so they
    are the same as in one process."""
    lock = threading.Lock()
    queue = list(order)
    futures: dict[cf.Future, int] = {}
    results: dict[int, UnitResult] = {}
    errors: list[BaseException] = []

    def take() -> int | None:
        with lock:
            return queue.pop(0) if queue else None

    def submit(_done=None) -> None:
        i = take()
        if i is None:
            return
        try:
            fut = pool.submit(_run_payload, (spec, *units[i]))
        except BaseException as exc:  # noqa: BLE001 - a broken or closed pool: re-raised by the main thread
            errors.append(exc)
            return
        with lock:
            futures[fut] = i
        fut.add_done_callback(submit)

    _preload()
    try:
        for _ in range(workers):
            submit()
        while (i := take()) is not None:
            results[i] = run_unit(spec, *units[i])
            bar.update()
        while len(results) < len(order):
            if errors:
                raise errors[0]
            with lock:
                running = [f for f, i in futures.items() if i not in results]
            if not running:  # a finished future's callback is submitting the last units
                time.sleep(0.01)
                continue
            done, _ = cf.wait(running, return_when=cf.FIRST_COMPLETED)
            for fut in done:
                results[futures[fut]] = fut.result()
                bar.update()
    except BaseException:
        with lock:
            queue.clear()
            for f in futures:
                f.cancel()
        raise
    return results


#: Relative cost of the analyses at paper size (submission order of a parallel build; not a timing claim).
_COST = {"fundamental_diagrams": 10.0, "energy": 6.0, "ttc_table": 5.0, "simulations": 4.0,
         "prediction_vs_simulation": 3.0, "attack_regions": 2.0, "mixed_ring": 2.0, "sweep": 3.0}


def build_report(spec: Scenario | str | Path | None = None, *, size: str | None = None, quiet: bool = True,
                 jobs: int | None = None, scheduler: str | None = None, dask_local: int | None = None) -> Report:
    """Run every enabled analysis of ``spec`` (default: the packaged paper spec) and assemble the report.

    Parameters
    ----------
    spec : Scenario, path, TOML text or None
        The scenario (None: ``reports/paper.toml``).
    size : str, optional
        ``"paper"`` or a ``[sizes.<name>]`` overlay such as ``"reduced"``.
    quiet : bool
        No progress bar.
    jobs : int, optional
        Processes running the units of the build, this one included (module docstring); default the spec's
        ``report.jobs``, else ``os.cpu_count()``.  ``1`` runs everything in this process.  The report is the
        same for any value.
    scheduler : str, optional
        Address of a Dask scheduler (``"tcp://host:8786"``) to run the units on.
    dask_local : int, optional
        Start a local Dask cluster of this many worker processes for the build.

    Returns
    -------
    Report
        Sections, ``summary`` (``summary.json``), ``meta`` and ``timings`` (``timings.json``: per-analysis
        wall and CPU seconds summed over its units, ``total`` the wall time, ``jobs``, and the solvers'
        ``solve_time`` values).

    Raises
    ------
    SpecError
        An invalid spec (message starts with the key path).
    ParameterError
        An invalid ``jobs`` / ``dask_local``, or both ``scheduler`` and ``dask_local``.
    """
    if not isinstance(spec, Scenario):
        spec = load_spec(spec, size=size)
    elif size is not None and size != spec.size:
        spec = spec.with_size(size)
    jobs = check_jobs(jobs)
    if jobs is None:
        jobs = check_jobs(getattr(spec.report, "jobs", None), field="report.jobs") or os.cpu_count() or 1
    if scheduler is not None and dask_local is not None:
        raise ParameterError("give at most one of scheduler= and dask_local=")
    ctx = ReportContext(spec, quiet=quiet)
    t_start = time.perf_counter()
    sections = [_section_parameters(ctx)]
    units = plan_units(spec)
    results = _run_units(spec, units, jobs=jobs, scheduler=scheduler, dask_local=dask_local, quiet=quiet)
    todo = list(dict.fromkeys(name for name, _ in units))
    cpu: dict[str, float] = {}
    for name in todo:
        group = [r for r in results if r.name == name]
        section, summary, comparisons, notes = _merge_group(group)
        sections.append(section)
        ctx.summary.update(summary)
        ctx.comparisons.extend(comparisons)
        if notes:
            ctx.summary.setdefault("warnings", {})[name] = notes
        ctx.timings[name] = sum(r.seconds for r in group)
        cpu[name] = sum(r.cpu_seconds for r in group)
        for r in group:
            ctx.files.update(r.files)
    if spec.report.paper_comparison:
        sections.append(_section_errata(ctx))
    if ctx.summary.get("warnings"):
        lines = [f"- **{k}**: {w}" for k, ws in ctx.summary["warnings"].items() for w in ws]
        sections.append(Section("Run notes", (Text("Warnings raised while computing this report (kept, never "
                                                   "silenced):\n\n" + "\n".join(lines)),), anchor="notes"))
    if ctx.comparisons:
        sections.insert(1, _comparison_section(ctx))
    ctx.timings["total"] = time.perf_counter() - t_start
    timings = {"analyses_s": dict(ctx.timings), "analyses_cpu_s": cpu, "solve_time_s": _pop_wall_clock(ctx.summary),
               "jobs": jobs}
    meta = {"stabtools": __version__, "spec": _source_label(spec.source), "size": spec.size,
            "numpy": np.__version__, "analyses": todo}
    return Report(spec.report.title, tuple(sections), ctx.summary, spec.report.description, meta, timings,
                  dict(ctx.files))


def _source_label(source):
    """A packaged spec as ``stabtools/data/<name>`` (the same wherever stabtools is installed, so
    ``summary.json`` does not depend on the install path); any other source unchanged."""
    if not isinstance(source, str | Path):
        return source
    package = Path(__file__).resolve().parents[1]
    try:
        return "stabtools/" + Path(source).resolve().relative_to(package).as_posix()
    except (ValueError, OSError):
        return str(source)


#: Keys of wall-clock values inside result summaries (moved to ``timings.json``).
WALL_CLOCK_KEYS = ("solve_time",)


def _pop_wall_clock(obj, path: str = "summary") -> dict:
    """Remove every wall-clock value (:data:`WALL_CLOCK_KEYS`) from ``obj`` in place; return them by path."""
    out: dict = {}
    if isinstance(obj, dict):
        for key in list(obj):
            sub = f"{path}.{key}"
            if key in WALL_CLOCK_KEYS and not isinstance(obj[key], dict | list):
                out[sub] = obj.pop(key)
            else:
                out.update(_pop_wall_clock(obj[key], sub))
    elif isinstance(obj, list):
        for i, item in enumerate(obj):
            out.update(_pop_wall_clock(item, f"{path}[{i}]"))
    return out


def _sim_sections() -> dict[str, Callable[[ReportContext], Section]]:
    try:
        from stabtools.report import simsections
    except ImportError:  # pragma: no cover - the simulation sections ship with the package
        return {}
    out = dict(simsections.SECTIONS)
    try:
        from stabtools.report.sweepsection import section_sweep
    except ImportError:  # pragma: no cover - ships with the package
        return out
    out["sweep"] = section_sweep
    return out


def run_report(spec=None, out_dir: str | Path = "report-out", *, formats=None, size: str | None = None,
               quiet: bool = True, jobs: int | None = None, scheduler: str | None = None,
               dask_local: int | None = None) -> Path:
    """Build the report of ``spec`` and write it atomically to ``out_dir``; return the directory.

    Parameters
    ----------
    spec : Scenario, path, TOML text or None
        As :func:`build_report`.
    out_dir : str or Path
        Output directory (replaced atomically).
    formats : sequence of {"md", "html"}, optional
        Documents to write (default: the spec's).
    size, quiet, jobs, scheduler, dask_local
        As :func:`build_report`.

    Returns
    -------
    Path
    """
    report = build_report(spec, size=size, quiet=quiet, jobs=jobs, scheduler=scheduler, dask_local=dask_local)
    fmts = tuple(formats) if formats else None
    if fmts is None:
        sp = spec if isinstance(spec, Scenario) else None
        fmts = sp.report.formats if sp else ("md", "html")
    return write_report(report, out_dir, fmts)
