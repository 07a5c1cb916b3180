"""Report sections that run simulations: space-time diagrams, the TTC table, fundamental diagrams,
prediction vs simulation and the sensitivity to the paper's unstated choices.

Every simulated number depends on the spec's ``[simulation]`` choices (the paper states none of dt, horizon,
integrator, warm-up, initial speed or perturbation); each section repeats the values it used.
"""

from __future__ import annotations

from collections.abc import Callable

import matplotlib.figure as mfigure
import numpy as np

from stabtools.plotting.simulation import fundamental_diagram_plot, space_time_grid_plot
from stabtools.regions.sets import attacked_lambda2_grid
from stabtools.report import verdicts as V
from stabtools.report.blocks import ComparisonRow, Section, Table, Text
from stabtools.report.context import report_figure as _fig
from stabtools.sim.api import InitialCondition, PiecewiseUniformSchedule, ring_equilibria, simulate
from stabtools.studies.fundamental import type1_fundamental_diagrams, type2_fundamental_diagrams
from stabtools.studies.trajectories import type1_trajectories, type2_trajectories
from stabtools.studies.ttc import PAPER_TABLE2, ttc_table
from stabtools.studies.unstated import alternative_vehicles, sensitivity
from stabtools.studies.validation import near_neutral_rings, stable_reference_rings, validate_growth

__all__ = ["SECTIONS", "initial_condition", "ring_factory"]


#: Engine of the report's own simulate calls: the compiled kernel wherever it is bit-identical to the numpy
#: reference, compiled once even for the small batches (energy, growth validation), which ``"auto"`` would run
#: on numpy while their kernel is not cached yet; the numbers are the same either way.
ENGINE = "eager"


def initial_condition(spec) -> InitialCondition:
    """The spec's initial condition: uniform gaps (``ring.initial_gap`` fills the ring) plus its perturbation.

    Parameters
    ----------
    spec : Scenario
        The report spec; reads ``simulation.initial_speed`` ("equilibrium" or a speed [m/s]),
        ``simulation.perturbation`` (``speed_dip`` amplitude [m/s] on one vehicle, ``gap_noise`` amplitude [m],
        or none) and ``simulation.seed``.

    Returns
    -------
    InitialCondition
        For :func:`~stabtools.sim.api.simulate`'s ``initial=``: :meth:`Scenario.initial_condition
        <stabtools.report.spec.Scenario.initial_condition>`, the start the spec's checks verified.
    """
    return spec.initial_condition()


def ring_factory(spec, attack) -> Callable:
    """``(kind, gains, length=None) -> Ring`` for the experiments module, from the spec's ring and attack.

    Parameters
    ----------
    spec : Scenario
        The report spec (its ``[ring]`` layout and models).
    attack : str or AttackSpec
        The attack applied to the ring's attacked ACCs (a name of the spec's ``[attacks.*]`` or the record).

    Returns
    -------
    callable
        ``factory(kind, gains, length=None)``: the ring with the attack's gains ``gains`` (mapping of gain
        name to value) and, optionally, another ring length [m] (``kind`` is accepted for the experiments'
        signature and not used).

    Raises
    ------
    SpecError
        If ``attack`` names no attack of the spec.
    """
    att = spec.attack(attack)

    def factory(kind, gains, length=None):
        return spec.ring_at(att, gains, length=length)

    factory.__name__ = f"spec ring under {att.name}"
    return factory


def _common(spec) -> dict:
    sim = spec.simulation
    return {"dt": sim.dt, "duration": sim.duration, "scheme": sim.scheme, "warmup": sim.warmup,
            "initial": initial_condition(spec), "seed": sim.seed, "v_max": spec.ring.speed_limit}


def _choices_text(spec, **extra) -> Text:
    sim = spec.simulation
    who = V.perturbed_vehicle_text(sim.perturbation.vehicle, spec.ring.acc_indices, spec.ring.attacked_indices)
    parts = [f"dt = {sim.dt:g} s", f"horizon {extra.pop('duration', sim.duration):g} s", f"{sim.scheme} scheme",
             f"warm-up {extra.pop('warmup', sim.warmup):g} s",
             f"initial speed {sim.initial_speed}", f"perturbation {sim.perturbation.kind} "
             f"(amplitude {sim.perturbation.amplitude:g}, "
             f"{who})",
             f"seed {sim.seed}"]
    parts += [f"{k} {v}" for k, v in extra.items()]
    return Text("Simulation choices (unstated in the paper): " + ", ".join(parts) + ".")


def _grid_figure(result, labels, title: str) -> mfigure.Figure:
    return space_time_grid_plot(result, labels, title=title)


def _section_simulations(ctx) -> Section:

    spec = ctx.spec
    blocks, summary = [_choices_text(spec)], {}
    for name in spec.analyses.simulations.attacks:
        att = spec.attack(name)
        kw = {**_common(spec), "layout": ring_factory(spec, att), "record_every": 2.0}
        if att.stochastic:
            blocks.extend(_stochastic_run(ctx, att, summary))
            continue
        if att.attack == "type1":
            exp = type1_trajectories([s["delta"] for s in att.settings], **kw)
        else:
            exp = type2_trajectories([(s["delta1"], s["delta2"]) for s in att.settings], **kw)
        js = exp.to_json()
        summary[name] = {k: v for k, v in js.items() if k != "result"}
        blocks.append(_fig(_grid_figure(exp.result, exp.labels, f"Space-time diagrams: {name}"),
                           f"spacetime-{name}", "Position along the ring vs time, coloured by speed (red "
                                                "slow, green fast; dashed: attacked ACCs, × collision).",
                           tight=False))
        rows = []
        for b, label in enumerate(exp.labels):
            col = exp.collisions[b]
            who = f"{col[0].follower} → {col[0].leader}" if col else "—"
            rows.append((label, bool(exp.collided[b]), exp.collision_time[b] if exp.collided[b] else None, who,
                         exp.max_speed_std[b], exp.min_gap[b], int(exp.result.stats.speed_clamped[b])))
        summary[name]["speed_clamped"] = [int(x) for x in exp.result.stats.speed_clamped]
        blocks.append(Table(f"simulations-{name}", ("setting", "collided", "collision time [s]",
                                                    "follower → leader", "max speed std [m/s]", "min gap [m]",
                                                    "speed clamps to [0, v_max]"),
                            tuple(rows), f"Outcome of each `{name}` simulation (clamps are counted, never "
                                         "silent)."))
        late = _late_speed_std(exp.result, spec.simulation.warmup)
        summary[name]["late_speed_std"] = late.tolist()
        rows_claims = _oscillation_claims(att.attack, exp.gains, late) if spec.report.paper_comparison else []
        if rows_claims:
            blocks.append(Text("Oscillation claims are judged by the speed spread averaged after the warm-up "
                               f"(t ≥ {spec.simulation.warmup:g} s, before any collision): the uniform 30 m start "
                               "is not the mixed equilibrium, so the first minute is a transient for every "
                               "setting."))
            blocks.append(ctx.compare(f"oscillations {name}", rows_claims))
        if spec.report.paper_comparison and att.attack == "type1":
            cmp = []
            for b, g in enumerate(exp.gains):
                d = g["delta"]
                paper = "collision" if d >= 0.10 - 1e-12 else "no collision"
                ours = (f"collision at {exp.collision_time[b]:.1f} s" if exp.collided[b] else "no collision")
                cmp.append(ComparisonRow(f"{V.paper_fig('trajectory_type_I')}, δ = {d:+.2f}", paper, ours,
                                         why=V.collision_why(paper == "collision", bool(exp.collided[b]),
                                                             float(exp.collision_time[b]) if exp.collided[b]
                                                             else None, spec.simulation.duration)))
            blocks.append(ctx.compare(f"trajectories {name}", cmp))
    ctx.summary["simulations"] = summary
    return Section("Space-time diagrams", tuple(blocks), anchor="simulations")


def _late_speed_std(result, warmup: float) -> np.ndarray:
    """Speed spread across vehicles [m/s] averaged over ``t ≥ warmup`` (NaN entries after a collision skipped)."""
    st = result.stats
    sel = st.times >= warmup
    if not np.any(sel):
        sel = np.ones_like(st.times, dtype=bool)
    vals = st.speed_std[:, sel].astype(float)
    for b in range(vals.shape[0]):
        if result.collided[b]:
            vals[b, st.times[sel] >= result.collision_time[b]] = np.nan
    with np.errstate(all="ignore"):
        return np.nanmean(vals, axis=1)


def _oscillation_claims(kind: str, gains, late) -> list:
    """§5.2.1 / §5.3.1: which way the oscillations move with each attack gain (ours: late speed spread)."""
    rows = []
    if kind == "type1":
        d = np.array([g["delta"] for g in gains])
        order = np.argsort(d)
        inc, text = V.monotone(d[order], late[order], increasing=True, label="δ",
                               ylabel="the speed spread after the warm-up [m/s]", fmt=".3g")
        rows.append(ComparisonRow("§5.2.1: more oscillation as δ increases (speed spread)", "yes",
                                  {True: "yes", False: "no", None: "—"}[inc], why="ours: " + text))
        return rows
    d1 = np.array([g["delta1"] for g in gains])
    d2 = np.array([g["delta2"] for g in gains])

    for label, along, other, inc, claim in (
            ("δ1", d1, d2, True, "§5.3.1: increasing δ1 alone gives more oscillation (speed spread)"),
            ("δ2", d2, d1, False, "§5.3.1: increasing δ2 alone gives fewer oscillations (speed spread)")):
        res, text = V.grouped_monotone(along, other, late, increasing=inc, label=label,
                                       other_label="δ2" if label == "δ1" else "δ1",
                                       ylabel="the speed spread after the warm-up", fmt=".3g")
        if res is not None:
            rows.append(ComparisonRow(claim, "yes", "yes" if res else "no", why="ours: " + text))
    return rows


def _stochastic_run(ctx, att, summary) -> list:
    """A bounded, distribution-free attack process (§2.2): piecewise-uniform gains, seeded."""

    spec = ctx.spec
    sc = att.schedule
    schedules = [PiecewiseUniformSchedule(param=p, start=sc.start, stop=sc.stop, lo=sc.lo[p], hi=sc.hi[p],
                                          hold=sc.hold, seed=sc.seed if sc.seed is not None else spec.simulation.seed)
                 for p in att.params if p in sc.lo]
    c = _common(spec)
    res = simulate([spec.ring_at(att, {p: 0.0 for p in att.params})], duration=c["dt"] * round(
        c["duration"] / c["dt"]), dt=c["dt"], scheme=c["scheme"], v_max=c["v_max"], initial=c["initial"],
        schedule=schedules, record_every=2.0, warmup=c["warmup"], seed=c["seed"])
    s = res.summary(0)
    summary[att.name] = {"schedule": {"lo": sc.lo, "hi": sc.hi, "hold": sc.hold, "seed": sc.seed,
                                      "start": sc.start, "stop": sc.stop}, **s}
    label = ", ".join(f"{p} ∈ [{sc.lo[p]:g}, {sc.hi[p]:g}]" for p in sc.lo)
    fig = _grid_figure(res, [f"{att.name}: {label}, hold {sc.hold:g} s"], f"Space-time diagram: {att.name}")
    return [
        _fig(fig, f"spacetime-{att.name}", f"Unstructured attack `{att.name}`: gains redrawn uniformly every "
                                           f"{sc.hold:g} s from t = {sc.start:g} s (seed {sc.seed})."),
        Table(f"simulations-{att.name}", ("process", "collided", "collision time [s]", "min gap [m]",
                                          "max speed std [m/s]", *(f"p_r {t:g} s [%]" for t in s["ttc_thresholds"])),
              ((label, s["collided"], s["collision_time"], s["min_gap"], s["max_speed_std"],
                *s["risk_ratio_percent"]),), f"Outcome of the unstructured attack `{att.name}`.", formats=".4g"),
    ]


def _section_ttc(ctx) -> Section:
    spec = ctx.spec
    cfg = spec.analyses.ttc_table
    blocks, summary = [_choices_text(spec, samples=cfg.samples)], {}
    followers = cfg.samples != "all"
    for name in cfg.attacks:
        att = spec.attack(name)
        if att.stochastic or att.attack != "type1":
            blocks.append(_process_ttc(ctx, att, cfg, followers, summary))
            continue
        deltas = [s["delta"] for s in att.settings]
        tab = ttc_table(deltas, cfg.thresholds, "followers" if followers else "all",
                        **_common(spec), layout=ring_factory(spec, att))
        summary[name] = tab.to_json()
        header = ("δ [1/s]", *(f"{t:g} s" for t in tab.thresholds), "collided", "collision time [s]")
        rows = tuple((d, *tab.risk_ratio[i], bool(tab.collided[i]),
                      tab.collision_time[i] if tab.collided[i] else None) for i, d in enumerate(tab.deltas))
        blocks.append(Table(f"ttc-{name}", header, rows, "p_r [%]: share of vehicle-steps after the warm-up with "
                            "TTC below the threshold (Table 2 layout); a collided run counts its states before the "
                            "collision, NaN if it collided during the warm-up.", formats=".3g"))
        if spec.report.paper_comparison:
            mrows, cells, diffs = [], [], []
            for i, d in enumerate(tab.deltas):
                key = round(float(d), 2)
                if key not in PAPER_TABLE2:
                    continue
                row = []
                for j, _thr in enumerate(tab.thresholds):
                    ours = float(tab.risk_ratio[i, j])
                    row.append(f"{PAPER_TABLE2[key][j]:g} | {ours:.3g}")
                    cells.append({"delta": key, "threshold": float(tab.thresholds[j]),
                                  "paper": PAPER_TABLE2[key][j], "ours": ours})
                    if np.isfinite(ours):
                        diffs.append(abs(ours - PAPER_TABLE2[key][j]))
                mrows.append((f"{key:.2f}", *row, "yes" if tab.collided[i] else "no"))
            summary[name]["paper_vs_ours"] = cells
            blocks.append(Table(f"ttc-paper-vs-ours-{name}", ("δ [1/s]", *(f"{t:g} s" for t in tab.thresholds),
                                                               "our run collided"), tuple(mrows),
                                "Table 2, paper | ours, p_r [%] (rows δ, columns TTC threshold). Our horizon, dt "
                                "and perturbation are our choices (the paper states none); see Sensitivity."))
            ctx.compare(f"TTC table {name}", [ComparisonRow(
                "Table 2 p_r (all cells: see the side-by-side matrix in the TTC section)", "matrix",
                f"largest |ours − paper| {max(diffs):.3g}" if diffs else "—", unit="%",
                why=f"{sum(x == 0 for x in diffs)} of {len(diffs)} cells equal the paper's")])
    if spec.report.paper_comparison and spec.analyses.simulations.attacks:
        blocks.append(_sensitivity_block(ctx))
    ctx.summary["ttc_table"] = summary
    return Section("Time-to-collision risk (Table 2)", tuple(blocks), anchor="ttc")


def _process_ttc(ctx, att, cfg, followers: bool, summary) -> Table:
    """p_r for an attack that is not a Type I δ sweep: one simulation per setting (or the seeded process)."""
    spec = ctx.spec
    c = _common(spec)
    schedules = None
    if att.stochastic:
        sc = att.schedule
        schedules = [PiecewiseUniformSchedule(param=p, start=sc.start, stop=sc.stop, lo=sc.lo[p], hi=sc.hi[p],
                                              hold=sc.hold, seed=sc.seed if sc.seed is not None else c["seed"])
                     for p in att.params if p in sc.lo]
        settings = [{p: 0.0 for p in att.params}]
        labels = ["process " + ", ".join(f"{p} ∈ [{sc.lo[p]:g}, {sc.hi[p]:g}]" for p in sc.lo)]
    else:
        settings = [dict(s) for s in att.settings]
        labels = [", ".join(f"{k} = {v:g}" for k, v in s.items()) for s in settings]
    res = simulate([spec.ring_at(att, s) for s in settings], duration=c["dt"] * round(c["duration"] / c["dt"]),
                   dt=c["dt"], scheme=c["scheme"], v_max=c["v_max"], initial=c["initial"], schedule=schedules,
                   warmup=c["warmup"], seed=c["seed"], ttc_thresholds=tuple(cfg.thresholds))
    rr = res.risk_ratio(followers_only=followers)
    summary[att.name] = {"settings": labels, "risk_ratio_percent": rr.tolist(), "collided": res.collided.tolist(),
                         "samples": "followers of attacked vehicles" if followers else "all"}
    rows = tuple((labels[b], *rr[b], bool(res.collided[b])) for b in range(len(labels)))
    return Table(f"ttc-{att.name}", ("setting", *(f"{t:g} s" for t in cfg.thresholds), "collided"), rows,
                 f"p_r [%] for `{att.name}` ({summary[att.name]['samples']} after the warm-up).", formats=".3g")


def _sensitivity_block(ctx) -> Section:
    spec = ctx.spec
    sim = spec.simulation
    # the study varies the Type I gain δ of the trajectories and of the TTC sweep: the first Type I attack of each
    att = next((spec.attack(n) for n in spec.analyses.simulations.attacks if spec.attack(n).attack == "type1"), None)
    ttc_att = next((spec.attack(n) for n in spec.analyses.ttc_table.attacks if spec.attack(n).attack == "type1"),
                   None)
    if att is None or ttc_att is None:
        missing = "Type I simulation" if att is None else "Type I TTC sweep (analyses.ttc_table)"
        return Section("Sensitivity to the unstated choices", (Text(f"No {missing} in this spec."),))
    short = min(300.0, sim.duration)
    horizons = ((short, min(100.0, 0.5 * short)), (max(1800.0, sim.duration), max(300.0, sim.warmup)))
    r = spec.ring
    pert = sim.perturbation
    moved = (alternative_vehicles(pert.vehicle, r.acc_indices, r.attacked_indices, r.vehicles)
             if pert.kind == "speed_dip" else ())
    sens = sensitivity([s["delta"] for s in att.settings], [s["delta"] for s in ttc_att.settings],
                       horizons=horizons, reference=(horizons[0][0] if sim.duration <= short else horizons[1][0],
                                                     0.1, "euler"),
                       initial=initial_condition(spec), seed=sim.seed, layout=ring_factory(spec, att),
                       v_max=spec.ring.speed_limit, perturbed_vehicles=moved)
    ctx.summary["sensitivity"] = sens.to_json()

    def who(v):
        return V.perturbed_vehicle_text(v, r.acc_indices, r.attacked_indices) if v is not None else "none"

    def max_pr(c):
        return float(np.nanmax(sens.risk_ratio[c])) if np.any(np.isfinite(sens.risk_ratio[c])) else None

    rows = []
    for c, case in enumerate(sens.cases):
        times = ", ".join(f"{d:+.2f}: {t:.0f} s" if np.isfinite(t) else f"{d:+.2f}: none"
                          for d, t in zip(sens.collision_deltas, sens.collision_time[c], strict=True))
        rows.append((case["duration"], case["dt"], case["scheme"], who(case["perturbed_vehicle"]), times,
                     max_pr(c)))
    vehicle_texts = []
    for j, k in sens.vehicle_pairs():
        _, text = V.perturbed_vehicle_verdict(
            who(sens.cases[j]["perturbed_vehicle"]), who(sens.cases[k]["perturbed_vehicle"]),
            list(sens.collision_deltas), sens.collision_time[j], sens.collision_time[k],
            horizon=sens.cases[k]["duration"], base_pr=max_pr(j), alt_pr=max_pr(k))
        vehicle_texts.append(text)
    ctx.summary["sensitivity"]["perturbed_vehicle_verdicts"] = vehicle_texts
    where = (f" The ACCs are vehicles {', '.join(map(str, r.acc_indices))} (attacked: "
             f"{', '.join(map(str, r.attacked_indices))}); the rows with another perturbed vehicle move the "
             f"{pert.amplitude:g} m/s speed dip from {who(pert.vehicle)}, to the first vehicle of each other "
             "class. "
             if moved else "")
    return Section("Sensitivity to the unstated choices", (
        Text("The same Type I runs at two horizons, two dt and both integration schemes: collision times ("
             f"{V.paper_fig('trajectory_type_I')} settings) and the largest p_r of the Table 2 sweep. The paper "
             "states none of these choices. " + _sensitivity_verdict(sens) + where + " ".join(vehicle_texts)),
        Table("sensitivity", ("horizon [s]", "dt [s]", "scheme", "perturbed vehicle", "collision time by δ",
                              "max p_r [%]"),
              tuple(rows), "Sensitivity of the simulated numbers."),
    ))


def _sensitivity_verdict(sens) -> str:
    """Which Fig. 6 δ change their collision outcome across the horizon / dt / scheme cases (default vehicle)."""
    default = sens.cases[sens.reference].get("perturbed_vehicle")
    keep = [c for c, case in enumerate(sens.cases) if case.get("perturbed_vehicle") == default]
    ct = np.asarray(sens.collision_time, dtype=float)[keep]
    col = np.isfinite(ct)
    changed = [d for k, d in enumerate(sens.collision_deltas) if col[:, k].any() and not col[:, k].all()]
    if not changed:
        return "The collision outcome of every δ is the same in every case."
    return ("The collision outcome changes with these choices for δ = " + ", ".join(f"{d:+.2f}" for d in changed)
            + ".")


def _section_fd(ctx) -> Section:

    spec = ctx.spec
    cfg = spec.analyses.fundamental_diagrams
    blocks = [_choices_text(spec, duration=cfg.duration, warmup=cfg.warmup,
                            lengths=f"{len(cfg.lengths)} ring lengths {min(cfg.lengths):g}–{max(cfg.lengths):g} m")]
    summary = {}
    for name in cfg.attacks:
        att = spec.attack(name)
        kw = {**_common(spec), "duration": cfg.duration, "warmup": cfg.warmup, "layout": ring_factory(spec, att)}
        if att.attack == "type1":
            exp = type1_fundamental_diagrams([s["delta"] for s in att.settings], cfg.lengths, **kw)
        else:
            exp = type2_fundamental_diagrams([(s["delta1"], s["delta2"]) for s in att.settings], cfg.lengths, **kw)
        js = exp.to_json()
        summary[name] = js
        blocks.append(_fig(fundamental_diagram_plot(exp.diagram), f"fd-{name}",
                           f"Fundamental diagrams for `{name}` (flow vs density; hollow markers: runs that "
                           "collided, their flow before the collision, excluded from the capacity)."))
        rows = tuple((label, exp.capacity[i], exp.critical_density[i]) for i, label in enumerate(exp.labels))
        blocks.append(Table(f"capacity-{name}", ("setting", "capacity [veh/h]", "at density [veh/km]"), rows,
                            f"Capacity per `{name}` setting."))
        if spec.report.paper_comparison:
            blocks.append(ctx.compare(f"fundamental diagrams {name}", _fd_claims(att.attack, exp)))
    ctx.summary["fundamental_diagrams"] = summary
    return Section(f"Fundamental diagrams (Figs {V.PAPER_FIGURES['FD_type_I']} and "
                   f"{V.PAPER_FIGURES['FD_type_II']})", tuple(blocks), anchor="fd")


def _fd_claims(kind: str, exp) -> list:
    cap = {tuple(sorted(g.items())): c for g, c in zip(exp.gains, exp.capacity, strict=True)}
    rows = []
    if kind == "type1":
        base = cap.get((("delta", 0.0),))
        if base is not None:
            neg = [c for g, c in cap.items() if g[0][1] < 0]
            pos = [c for g, c in cap.items() if g[0][1] > 0]
            neg = {g[0][1]: c for g, c in cap.items() if g[0][1] < 0}
            pos = {g[0][1]: c for g, c in cap.items() if g[0][1] > 0}
            if neg:
                ok, text = V.capacity_sign_verdict(base, neg, sign=-1)
                rows.append(ComparisonRow("§5.2.2: negative δ lowers capacity", "yes", "yes" if ok else "no",
                                          why="ours: " + text))
            if pos:
                ok, text = V.capacity_sign_verdict(base, pos, sign=+1)
                rows.append(ComparisonRow("§5.2.2: positive δ raises capacity somewhat", "yes",
                                          "yes" if ok else "no", why="ours: " + text))
    else:
        by_d1: dict[float, list] = {}
        for g, c in cap.items():
            d = dict(g)
            by_d1.setdefault(d["delta1"], []).append(c)
        d1s = sorted(by_d1)
        means = [float(np.nanmean(by_d1[d])) for d in d1s]
        spread = max((float(np.nanmax(v) - np.nanmin(v)) for v in by_d1.values() if len(v) > 1), default=0.0)
        ok, text = V.monotone(d1s, means, increasing=True, label="δ1", ylabel="the mean capacity [veh/h]",
                              fmt=".0f")
        rows.append(ComparisonRow("§5.3.2: capacity increases with δ1", "yes",
                                  {True: "yes", False: "no", None: "—"}[ok], why="ours: " + text))
        base = cap.get((("delta1", 0.0), ("delta2", 0.0)), float(np.nanmean(means)))
        sig, text = V.equilibrium_gain_effect(spread, base)
        rows.append(ComparisonRow("§5.3.2: δ2 leaves capacity almost unchanged (max spread at fixed δ1)",
                                  "almost unchanged", spread, unit="veh/h",
                                  why="ours: " + text + "; at equilibrium Δv = 0, so a gain on Δv cannot move "
                                      "the equilibrium relation"))
        neg2 = {dict(g)["delta2"]: c for g, c in cap.items() if dict(g)["delta1"] == 0.0 and dict(g)["delta2"] < 0}
        if neg2 and (("delta1", 0.0), ("delta2", 0.0)) in cap:
            worst = min(neg2.values())
            sig2, text2 = V.equilibrium_gain_effect(abs(base - worst), base)
            rows.append(ComparisonRow("§6: negative δ2 significantly degrades efficiency", "yes",
                                      "yes" if sig2 and worst < base else "no", why="ours (δ1 = 0): " + text2))
    return rows


def _section_prediction(ctx) -> Section:
    spec = ctx.spec
    cfg = spec.analyses.prediction_vs_simulation
    rings, labels = [], []
    for name in cfg.attacks:
        att = spec.attack(name)
        for setting, ring in spec.rings(att):
            rings.append(ring)
            labels.append(f"{name}: " + ", ".join(f"{k}={v:g}" for k, v in setting.items()))
    if spec.report.paper_comparison:
        for label, ring in stable_reference_rings():
            rings.append(ring)
            labels.append(f"reference (stable): {label}")
        for label, ring, _ in near_neutral_rings():
            rings.append(ring)
            labels.append(f"reference ({label})")
    sim = spec.simulation
    val = validate_growth(rings, amplitude=cfg.amplitude, duration=cfg.duration, dt=sim.dt, scheme=sim.scheme,
                          tolerance=cfg.tolerance, abs_tolerance=cfg.abs_tolerance, seed=sim.seed, labels=labels,
                          engine=ENGINE)
    ctx.summary["prediction_vs_simulation"] = val.to_dict()
    header, rows = val.table()
    text = Text(
        f"Each ring starts at its mixed equilibrium with a {cfg.amplitude:g} m/s speed dip of vehicle 0 and is "
        f"simulated for {cfg.duration:g} s ({sim.scheme} scheme, dt = {sim.dt:g} s). Three rates are predicted: the "
        "continuous max Re λ of the ring Jacobian and the per-second rate max ln|μ|/dt of the linearised Euler map "
        "I + dt·J and of the ballistic map; the simulated rate is the least-squares slope of log RMS speed spread "
        "over the fit window shown. The fit's own bias is measured by fitting the linearised map's trajectory "
        "x_{k+1} = M x_k from the same start at the same sample times over the same window with the same code. "
        f"Tolerance rule: {val.tolerance_rule()}. " + " ".join(val.verdicts()))
    table = Table("prediction-vs-simulation", header, rows,
                  "Three predicted rates vs the simulated rate, the fit's measured bias and the window used.",
                  formats=".4g")
    ax = val.plot()
    figure = _fig(ax.figure, "prediction-vs-simulation",
                  f"Each ring's rates minus the {sim.scheme} map's rate: simulated (black, bar ± its tolerance), "
                  "continuous max Re λ (red circle), the other scheme's map (blue triangle).")
    return Section("Prediction vs simulation", (text, table, figure), anchor="prediction")


#: Most settings the energy figure labels horizontally (more are rotated by 60°).
ENERGY_FLAT_LABELS = 8


def _energy_figure(labels, changes: dict, title: str) -> mfigure.Figure:
    fig = mfigure.Figure(figsize=(7.5, 3.4))
    ax = fig.subplots()
    x = np.arange(len(labels))
    for cls, ys in changes.items():
        ax.plot(x, 100 * np.asarray(ys, dtype=float), marker="o", ms=3, lw=1.2 if cls != "ring" else 2.2,
                label=cls)
    ax.axhline(0.0, color="0.5", lw=0.8)
    many = len(labels) > ENERGY_FLAT_LABELS
    ax.set_xticks(x, labels, rotation=60 if many else 0, fontsize=7, ha="right" if many else "center")
    ax.set_ylabel("energy per 100 km vs unattacked [%]")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.tight_layout()
    return fig


def _section_energy(ctx) -> Section:
    """Energy per 100 km under each attack setting, per vehicle class, relative to the unattacked ring."""
    spec = ctx.spec
    cfg = spec.analyses.energy
    model = cfg.energy_model()
    sim = spec.simulation
    common = {k: v for k, v in _common(spec).items() if k != "initial"}
    blocks = [Text(
        f"Energy model `{cfg.model}` ({type(model).__name__}, `stabtools.sim.energy`; coefficients and their "
        "sources in its documentation), accumulated inside the simulation loop at the simulation's own dt over "
        f"the measurement window t ≥ {sim.warmup:g} s, for every vehicle that has not collided. Changes are per "
        "100 km against the unattacked ring run in the same batch from the same start; they include the change "
        "of the equilibrium speed an attack causes. The column 'oscillation share' compares each attacked ring "
        "with the same ring started exactly at equilibrium (no perturbation): the part of the cost caused by the "
        "oscillation alone."), _choices_text(spec)]
    summary: dict = {"model": cfg.model, "classes": list(cfg.classes)}
    for name in cfg.attacks:
        att = spec.attack(name)
        pairs = list(spec.rings(att))
        if not pairs:
            continue
        labels = [", ".join(f"{k}={v:g}" for k, v in setting.items()) for setting, _ in pairs]
        rings = [spec.ring_at()] + [ring for _, ring in pairs]
        res = simulate(rings, initial=initial_condition(spec), energy=model, engine=ENGINE, **common)
        # The calm runs start at each ring's equilibrium: a setting whose attacked ring has none (simulated from
        # an explicit simulation.initial_speed) has no oscillation share.
        settled = np.isfinite(ring_equilibria(rings)[0])
        calm_of = np.cumsum(settled) - 1  # scenario b's index in the calm batch
        calm = simulate(rings if settled.all() else [r for r, ok in zip(rings, settled, strict=True) if ok],
                        initial=InitialCondition(kind="equilibrium"), energy=model, check_dt=False,
                        engine=ENGINE, **common)
        unit = res.energy_summary(0)["per_100km_unit"]
        base = res.energy_summary(0)["ring"]["per_100km"]
        rows, changes, ring_change = [], {"ring": []}, {}
        for c in cfg.classes:
            changes[c] = []
        for b, label in enumerate(labels, start=1):
            es = res.energy_summary(b)
            ch = res.energy_change(res, scenario=b, reference_scenario=0)
            osc = (res.energy_change(calm, scenario=b, reference_scenario=int(calm_of[b]))["ring"] if settled[b]
                   else None)
            collided = bool(res.collided[b])
            if not collided:  # a collided ring froze at its collision: its figures cover less time
                ring_change[label] = ch["ring"]
            changes["ring"].append(ch["ring"])
            for c in cfg.classes:
                changes[c].append(ch.get(c, float("nan")))
            rows.append((label, es["ring"]["per_100km"], 100 * ch["ring"],
                         *[100 * ch.get(c, float("nan")) for c in cfg.classes], None if osc is None else 100 * osc,
                         "yes" if collided else "no"))
        header = ("setting", f"ring [{unit}]", "ring Δ [%]", *[f"{c} Δ [%]" for c in cfg.classes],
                  "oscillation share [%]", "collided")
        summary[name] = {"unattacked_per_100km": base, "unit": unit, "settings": labels,
                         "ring_change": changes["ring"],
                         "class_change": {c: changes[c] for c in cfg.classes},
                         "collided": [bool(c) for c in res.collided[1:]]}
        crashed = [lbl for lbl, c in zip(labels, res.collided[1:], strict=True) if c]
        what = f"The `{name}` settings" + (" that did not collide" if crashed else "")
        verdicts = [V.energy_change_verdict(ring_change, what=what, model=cfg.model)]
        if crashed:
            verdicts.append(f"{', '.join(crashed)} collided before the horizon; their figures (table) cover only the "
                            "time before the collision and are left out of the ranges.")
        unsettled = [lbl for lbl, ok in zip(labels, settled[1:], strict=True) if not ok]
        if unsettled:
            verdicts.append(f"{', '.join(unsettled)} {'has' if len(unsettled) == 1 else 'have'} no equilibrium (the "
                            f"runs start at {sim.initial_speed:g} m/s): no oscillation share (—).")
        if att.attack == "type1":
            delta_of = {lbl: s_["delta"] for lbl, (s_, _) in zip(labels, pairs, strict=True)}
            positive = {k: v for k, v in ring_change.items() if delta_of[k] > 0}
            if positive and len(positive) < len(ring_change):
                verdicts.append(V.energy_change_verdict(
                    positive, what="The gains δ > 0 (the paper's degrading Type I attacks, eq. 3.21)",
                    model=cfg.model))
        if att.attack == "type2":
            # the paper's degrading Type II set: λ̂2 > λ2 of the attacked ACC at the ring's speed (eq. 4.18)
            d1 = np.array([s_["delta1"] for s_, _ in pairs])
            d2 = np.array([s_["delta2"] for s_, _ in pairs])
            grid = attacked_lambda2_grid(spec.acc_model, "type2", ctx.ring_speed, delta1=d1, delta2=d2)
            degrading = {lbl for lbl, d in zip(labels, np.asarray(grid.lambda2) - grid.baseline, strict=True) if d > 0}
            sub = {k: v for k, v in ring_change.items() if k in degrading}
            if sub:
                verdicts.append(V.energy_change_verdict(
                    sub, what="The pairs in the paper's degrading set (λ̂2 > λ2 of the attacked ACC, eq. 4.18)",
                    model=cfg.model))
        summary[name]["verdicts"] = verdicts
        blocks.append(Text(f"**{name}** (unattacked ring: {base:.4g} {unit}). " + " ".join(verdicts)))
        blocks.append(Table(f"energy-{name}", header, tuple(rows),
                            f"Energy per 100 km under `{name}`, relative to the unattacked ring.", formats=".4g"))
        # Up to 8 settings (horizontal tick labels) tight_layout() fits every label inside the figure, which is
        # then saved as laid out (one draw); rotated labels can need more room: cropped to the drawn content.
        blocks.append(_fig(_energy_figure(labels, changes, f"Energy per 100 km under {name} ({cfg.model})"),
                           f"energy-{name}", f"Change of the energy use per 100 km under `{name}`, per vehicle class "
                           "and for the whole ring, relative to the unattacked ring.",
                           tight=len(labels) > ENERGY_FLAT_LABELS))
    ctx.summary["energy"] = summary
    return Section("Energy", tuple(blocks), anchor="energy")


SECTIONS = {
    "simulations": _section_simulations,
    "ttc_table": _section_ttc,
    "fundamental_diagrams": _section_fd,
    "prediction_vs_simulation": _section_prediction,
    "energy": _section_energy,
}


