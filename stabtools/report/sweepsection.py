"""The report section "Parameter sweep": the spec's ``[sweep]`` run through :func:`stabtools.studies.sweep.run_sweep`.

Every scenario starts from the spec's ring (``sweep.base``, derived by the spec reader) and changes the swept
fields; the section puts the tidy table (one row per scenario: inputs, linear prediction, simulated metrics) into
the report's data folder as ``data/sweep.csv`` and ``data/sweep.json``, shows a compact table of the main columns
and heat maps of the predicted max Re λ and the simulated p_r over the two heat-map axes, and states its results
in sentences generated from the rows (:func:`sweep_verdicts`).

Owns :func:`section_sweep` and :func:`sweep_verdicts`.  May import: :mod:`stabtools.studies.sweep`,
:mod:`stabtools.plotting.sweep`, :mod:`stabtools.report.verdicts`, :mod:`stabtools.report.blocks`,
:mod:`stabtools.report.context`.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

from stabtools.plotting.sweep import sweep_grid, sweep_heatmap_plot
from stabtools.report import verdicts as V
from stabtools.report.blocks import Section, Table, Text
from stabtools.report.context import report_figure
from stabtools.studies.sweep import run_sweep

__all__ = ["section_sweep", "sweep_verdicts"]


def _pr_column(threshold: float) -> str:
    return f"p_r_ttc{threshold:g}"


def _risky(row: Mapping, column: str) -> bool:
    """A simulated risk: the scenario collided or its p_r at the threshold is positive."""
    pr = row.get(column)
    return bool(row.get("collided")) or (pr is not None and pr > 0)


def sweep_verdicts(rows: Sequence[Mapping], *, threshold: float, x: str, y: str | None) -> list[str]:
    """The sentences of the sweep section, each generated from the rows it summarises.

    Parameters
    ----------
    rows : sequence of mapping
        Sweep-table rows (``stable``, ``max_real_eig``, ``collided``, ``p_r_ttc<threshold>``, ``error``).
    threshold : float
        TTC threshold [s] of the p_r column judged.
    x, y : str
        The heat-map axes (``y`` None: one axis); the trend sentence is along ``x`` at each ``y``.

    Returns
    -------
    list of str
        (1) how many scenarios the linear prediction calls unstable (max Re λ > 0) and how many show simulated
        risk (a collision or p_r > 0 at ``threshold``); (2) how far the two agree; (3) whether the predicted
        max Re λ increases with ``x`` at every ``y`` (cells: largest value over the other axes); (4) the
        scenarios that failed, if any.
    """
    column = _pr_column(threshold)
    ok = [r for r in rows if not r.get("error")]
    unstable = [r for r in ok if r.get("stable") is False]
    stable = [r for r in ok if r.get("stable") is True]
    n_risk = sum(_risky(r, column) for r in ok)
    n_col = sum(bool(r.get("collided")) for r in ok)
    out = [f"The linear prediction calls {len(unstable)} of the {len(ok)} scenarios unstable (max Re λ > 0); "
           f"{n_risk} show simulated risk ({n_col} collided, {n_risk - n_col} more have p_r > 0 at TTC "
           f"{threshold:g} s)."]
    hit = sum(_risky(r, column) for r in unstable)
    calm = sum(not _risky(r, column) for r in stable)
    agree = hit + calm
    if agree == len(unstable) + len(stable):
        out.append("Prediction and simulation agree on every scenario: each predicted unstable ring shows risk "
                   "and no predicted stable ring does.")
    else:
        parts = [f"{hit} of the {len(unstable)} predicted unstable show risk" if unstable else "",
                 f"{calm} of the {len(stable)} predicted stable show none" if stable else ""]
        out.append(f"Prediction and simulation agree on {agree} of {len(unstable) + len(stable)} scenarios ("
                   + ", ".join(p for p in parts if p) + "): a growing linear mode need not reach a small TTC "
                   "within the horizon, and the speed clamps and collisions are outside the linear model.")
    out.append(_trend_sentence(ok, x, y))
    failed = [r for r in rows if r.get("error")]
    if failed:
        out.append(f"{len(failed)} scenario(s) could not run: " + "; ".join(
            f"#{r.get('scenario')}: {r['error']}" for r in failed[:3]) + ("; …" if len(failed) > 3 else "") + ".")
    return [s for s in out if s]


def _trend_sentence(rows: Sequence[Mapping], x: str, y: str | None) -> str:
    if not rows or not all(isinstance(r.get(x), int | float) and not isinstance(r.get(x), bool) for r in rows):
        return ""
    xs, ys, z = sweep_grid(rows, x, y, "max_real_eig")
    if len(xs) < 2:
        return ""
    verdicts = [V.monotone(xs, z[i], increasing=True, label=x, ylabel="max Re λ")[0] for i in range(len(ys))]
    n_inc = sum(v is True for v in verdicts)
    if y is None:
        word = "increases" if n_inc else "does not increase"
        return f"The predicted max Re λ {word} strictly with {x}."
    if n_inc == len(ys):
        return f"The predicted max Re λ increases strictly with {x} at each of the {len(ys)} values of {y}."
    at = ", ".join(f"{y} = {v:g}" if isinstance(v, int | float) else f"{y} = {v}" for v, ok in zip(ys, verdicts,
                                                                                                  strict=True)
                   if ok is not True)
    return (f"The predicted max Re λ increases strictly with {x} at {n_inc} of the {len(ys)} values of {y} "
            f"(not at {at}).")


def _run(spec):
    sw = spec.sweep
    sim = spec.simulation
    return run_sweep(dict(sw.axes), base=dict(sw.base), duration=sw.duration, dt=sim.dt, scheme=sim.scheme,
                     warmup=sw.warmup, v_max=spec.ring.speed_limit, ttc_thresholds=sw.thresholds,
                     energy=None if sw.energy == "none" else sw.energy, batch_size=sw.batch_size, workers=0,
                     progress=False)


def _files(result) -> dict[str, str]:
    """``data/sweep.csv`` and ``data/sweep.json`` as text (the sweep's own writers)."""
    with tempfile.TemporaryDirectory() as tmp:
        csv_path = result.to_csv(Path(tmp) / "sweep.csv")
        json_path = result.to_json(Path(tmp) / "sweep.json")
        return {"sweep.csv": csv_path.read_text(encoding="utf-8"),
                "sweep.json": json_path.read_text(encoding="utf-8")}


def section_sweep(ctx) -> Section:
    """The "Parameter sweep" section of ``ctx.spec.sweep``; sets ``ctx.summary["sweep"]`` and the data files.

    Parameters
    ----------
    ctx : ReportContext
        The build's context (its spec has a ``[sweep]`` table).

    Returns
    -------
    Section
    """
    spec = ctx.spec
    sw = spec.sweep
    res = _run(spec)
    rows = list(res.rows)
    column = _pr_column(sw.threshold)
    verdicts = sweep_verdicts(rows, threshold=sw.threshold, x=sw.x, y=sw.y)
    axes = list(sw.axes)
    n_unstable = sum(r.get("stable") is False for r in rows)
    ctx.summary["sweep"] = {
        "axes": {k: list(v) for k, v in sw.axes.items()}, "attack": sw.attack, "settings": res.settings,
        "scenarios": len(rows), "predicted_unstable": n_unstable,
        "collided": sum(bool(r.get("collided")) for r in rows),
        "risky": sum(_risky(r, column) for r in rows if not r.get("error")),
        "errors": sum(bool(r.get("error")) for r in rows), "verdicts": verdicts,
        "files": ["data/sweep.csv", "data/sweep.json"],
    }
    ctx.files.update(_files(res))
    shown = [*axes, "eq_speed", "max_real_eig", "stable", "collided", column, "speed_std_max"]
    units = {"eq_speed": "eq_speed [m/s]", "max_real_eig": "max Re λ [1/s]", column: f"p_r {sw.threshold:g} s [%]",
             "speed_std_max": "max speed std [m/s]"}
    table = Table("sweep-summary", tuple(units.get(c, c) for c in shown),
                  tuple(tuple(r.get(c) for c in shown) for r in rows),
                  f"The main columns of the {len(rows)} scenarios (all columns: `data/sweep.csv`, `data/sweep.json`).",
                  formats=".4g")
    fig = sweep_heatmap_plot(rows, sw.x, sw.y, [("max_real_eig", "predicted max Re λ [1/s]"),
                                                (column, f"simulated p_r, TTC {sw.threshold:g} s [%]")],
                             title=f"Sweep over {sw.x}" + (f" × {sw.y}" if sw.y else ""), mark="collided")
    others = [a for a in axes if a not in (sw.x, sw.y)]
    caption = ("Left: the linear prediction (largest real part of the ring's eigenvalues; red unstable). Right: "
               f"the simulated p_r at TTC {sw.threshold:g} s (—: undefined: a collision during the warm-up or a "
               "failed scenario). ×: a scenario of the cell collided.")
    if others:
        caption += f" Each cell shows the largest value over {', '.join(others)}."
    text = Text(f"{len(rows)} scenarios: the spec's ring with " + ", ".join(
        f"{k} ∈ {{{', '.join(_show(v) for v in vals)}}}" for k, vals in sw.axes.items())
        + f" (attack `{sw.attack}`), horizon {sw.duration:g} s, dt {spec.simulation.dt:g} s, warm-up "
        f"{sw.warmup:g} s, {spec.simulation.scheme} scheme. " + " ".join(verdicts))
    return Section("Parameter sweep", (text, report_figure(fig, "sweep", caption), table), anchor="sweep")


def _show(v) -> str:
    if isinstance(v, float):
        return f"{v:g}" if math.isfinite(v) else str(v)
    return str(v)
