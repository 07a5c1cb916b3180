"""The analytic report sections: parameters, single vehicle, attack regions, worst case, mixed ring, errata.

Each ``_section_*`` function runs one analysis of the spec through the public library functions, and returns
a :class:`~stabtools.report.blocks.Section` plus the numbers it shows (in ``ctx.summary``, for
``summary.json``) and its paper-vs-ours comparison rows (``ctx.comparisons``).  Owns those functions, their
helpers and tolerances (:data:`ROOT_XTOL`, :data:`SNAP_TOL`, :data:`RING_XTOL`); the report builder
(:mod:`stabtools.report.build`) wires them into its ``SECTIONS`` and assembles the report, as it does for the
simulated sections of :mod:`stabtools.report.simsections`.

May import: :mod:`stabtools.linear`, :mod:`stabtools.regions`, :mod:`stabtools.core` and
:mod:`stabtools.plotting` (the last three inside the functions that need them), :mod:`stabtools.report.verdicts`,
:mod:`stabtools.report.blocks`, :mod:`stabtools.report.context`, the package data (``paper-errata.md``); never
:mod:`stabtools.report.build` (it imports this module).
"""

from __future__ import annotations

from importlib import resources

import numpy as np

from stabtools.linear.linearization import linearize
from stabtools.linear.ring import analyze_ring
from stabtools.linear.transfer import peak_gain
from stabtools.report import verdicts as V
from stabtools.report.blocks import ComparisonRow, Section, Table, Text
from stabtools.report.context import ReportContext, _is_paper_ovrv
from stabtools.report.context import report_figure as _fig

__all__: list[str] = []  # the sections are private to the builder: stabtools.report.build.SECTIONS wires them

def _section_parameters(ctx: ReportContext) -> Section:
    spec = ctx.spec
    rows, summary = [], {}
    for name, ms in spec.models.items():
        model = ms.model
        summary[name] = {"model": model.name, "length": model.length, "params": dict(model.defaults)}
        for p in model.params:
            rows.append((name, model.name, p.name, p.default, p.unit, p.description, p.source or "spec"))
        rows.append((name, model.name, "length", model.length, "m", "vehicle length", "Table 1"))
    r = spec.ring
    ring_rows = (
        ("vehicles m", r.vehicles, "", "§5.1"),
        ("ring length L", r.length, "m", "§5.1"),
        ("ACC vehicles", len(r.acc_indices), "", "§5.1: 20 %, evenly spread"),
        ("attacked ACCs", len(r.attacked_indices), "", "§5.1: half of the ACCs"),
        ("initial gap", r.initial_gap, "m", "§5.1"),
        ("speed limit", r.speed_limit, "m/s", "§5.1"),
        ("unattacked ring equilibrium speed v*", ctx.ring_speed, "m/s", "computed (ring constraint)"),
    )
    sim = spec.simulation
    pert = sim.perturbation
    who = V.perturbed_vehicle_text(pert.vehicle, r.acc_indices, r.attacked_indices)
    assumptions = (
        ("time step dt", sim.dt, "s"),
        ("horizon", sim.duration, "s"),
        ("integrator", sim.scheme, ""),
        ("warm-up excluded from statistics", sim.warmup, "s"),
        ("initial speed", sim.initial_speed if isinstance(sim.initial_speed, str) else float(sim.initial_speed),
         "m/s"),
        ("perturbation", f"{pert.kind} ({who}, amplitude {pert.amplitude:g})", ""),
        ("seed", sim.seed, ""),
    )
    summary_ring = {k: v for k, v, *_ in ring_rows}
    ctx.summary["parameters"] = {"models": summary, "ring": summary_ring}
    ctx.summary["assumptions"] = {k: v for k, v, _ in assumptions}
    return Section("Parameters", (
        Table("parameters", ("model", "law", "parameter", "value", "unit", "description", "source"),
              tuple(rows), "Model parameters (Table 1 layout)."),
        Table("ring", ("quantity", "value", "unit", "source"), ring_rows, "The ring road."),
        Text("**Assumptions.** The paper does not state the following; these values produced every simulated "
             "number in this report."),
        Table("assumptions", ("choice (unstated in the paper)", "value", "unit"), assumptions,
              "Simulation choices."),
    ), anchor="parameters")


def _section_single_vehicle(ctx: ReportContext) -> Section:
    from stabtools.plotting.systems import bode_plot, nyquist_plot

    cfg = ctx.spec.analyses.single_vehicle
    speed = ctx.speed(cfg.speed)
    rows, systems, peaks, betas, summary = [], {}, {}, {}, {}
    for name in cfg.models:
        model = ctx.spec.model(name)
        lin = linearize(model, speed)
        pk = peak_gain(*lin.beta)
        systems[name], peaks[name], betas[name] = lin.transfer_function(), pk, lin.beta
        summary[name] = {"speed": speed, "gap": lin.gap, "beta": list(lin.beta), "rdc_ok": lin.rdc.ok,
                         "rdc_failed": list(lin.rdc.failed), "lambda2": lin.lambda2,
                         "string_stable": lin.string_stable, "hinf_norm": float(pk.hinf_norm),
                         "hinf_frequency": float(pk.frequency)}
        rows.append((name, model.name, speed, lin.gap, *lin.beta, "ok" if lin.rdc.ok else str(lin.rdc),
                     lin.lambda2, lin.string_stable, float(pk.hinf_norm), float(pk.frequency)))
    ctx.summary["single_vehicle"] = summary
    w = np.geomspace(cfg.frequency_min, cfg.frequency_max, cfg.n_grid)
    ring, platoon = ctx.spec.ring, ""
    if ring.acc_every and ring.hdv in betas and ring.acc in betas:  # one period of the ring's layout
        from stabtools.linear.systems import platoon_transfer_function

        n = ring.acc_every
        platoon = f"platoon {n - 1} × {ring.hdv} + {ring.acc} (v0 → v{n})"
        systems[platoon] = platoon_transfer_function([betas[ring.hdv]] * (n - 1) + [betas[ring.acc]])
        platoon = (f"; '{platoon}': the leader-to-tail ∏ G_i of one period of the ring's layout "
                   "(python-control series)")
    fig = _fig(bode_plot(systems, frequency=w, peaks=peaks), "bode",
               "Bode diagram of each model's G(s) at the operating speed (python-control's frequency response; "
               "dot and dotted line: the exact peak ‖G‖∞ at ω*; dashed: |G| = 1, the string-stability bound"
               f"{platoon}).", tight=False)  # fixed layouts (plotting.systems): drawn once
    nyquist = _fig(nyquist_plot(systems, peaks=peaks), "nyquist",
                   "Nyquist curves G(iω) of the same systems (python-control's Nyquist response; dotted: ω < 0). "
                   "A string-stable G stays inside the unit circle; the dot is the exact peak |G(iω*)| = ‖G‖∞.",
                   tight=False)
    blocks = [
        Text(f"Linearisation at the operating speed v = {speed:.6g} m/s (the unattacked ring's equilibrium). "
             "β1 = ∂f/∂s, β2 = ∂f/∂Δv, β3 = ∂f/∂v (eq. 3.1); λ2 from eq. 3.2; G(s) = (β2 s + β1)/(s² + "
             "(β2 − β3)s + β1) with its exact peak gain."),
        Table("linearization", ("model", "law", "speed [m/s]", "gap [m]", "β1 [1/s²]", "β2 [1/s]", "β3 [1/s]",
                                "RDC (eq. 3.1)", "λ2 (eq. 3.2)", "string stable", "‖G‖∞", "ω* [rad/s]"),
              tuple(rows), "Single-vehicle criteria."),
        fig,
        nyquist,
    ]
    acc = ctx.spec.acc_model
    if ctx.spec.report.paper_comparison and _is_paper_ovrv(acc):
        lin = linearize(acc, speed)
        p = acc.defaults
        sign = "> 0" if lin.lambda2 > 0 else ("< 0" if lin.lambda2 < 0 else "= 0")
        cmp_rows = [
            ComparisonRow("ACC λ2 without attack (Remark 5.1, eq. 3.17)", "> 0", lin.lambda2,
                          why=f"the paper states only the sign; ours is {V.exact_text(lin.lambda2)} ({sign}, "
                              f"{'agrees' if lin.lambda2 > 0 else 'differs'})"),
        ]
        for label, eq, formula, got, unit in (
                ("ACC β1 = k1", "3.3", p["k1"], lin.beta[0], "1/s²"),
                ("ACC β2 = k2", "3.4", p["k2"], lin.beta[1], "1/s"),
                ("ACC β3 = −τk1 (δ = 0)", "3.5", -p["tau"] * p["k1"], lin.beta[2], "1/s")):
            cmp_rows.append(ComparisonRow(
                f"{label} (eq. {eq})", V.formula_cell(eq, formula), got, unit=unit,
                why=f"ours: the sympy derivative of the law at v = {speed:.6g} m/s; it differs from the "
                    f"formula's value by {abs(got - formula):.1e}"))
        blocks.append(ctx.compare("single vehicle", cmp_rows))
    return Section("Linearisation and single-vehicle criteria", tuple(blocks), anchor="linearization")


def _open_box(bounds: dict, notes: list) -> dict:
    """Type II boxes that touch δj = −1 (outside eq. 4.4's domain) are opened to −0.999, with a note."""
    out = {}
    for k, (lo, hi) in bounds.items():
        if k in ("delta1", "delta2") and lo <= -1.0:
            notes.append(f"{k}: the lower bound {lo:g} is outside the domain δ > −1 (eq. 4.4); opened to −0.999")
            lo = -0.999
        out[k] = (float(lo), float(hi))
    return out


def _section_regions(ctx: ReportContext) -> Section:
    from stabtools.linear.closedforms import (
        delta_star,
        omega_interval,
        omega_interval_paper,
        parameter_condition,
        rdc_bound,
    )
    from stabtools.plotting.regions import lambda2_type1_plot, type2_heatmap_plot
    from stabtools.regions.sets import attacked_lambda2_grid, region

    cfg = ctx.spec.analyses.attack_regions
    speed = ctx.speed(cfg.speed)
    acc = ctx.spec.acc_model
    blocks, summary = [], {}
    for name in cfg.attacks:
        att = ctx.spec.attack(name)
        notes: list[str] = []
        bounds = _open_box(att.bounds, notes)
        if att.attack == "type1":
            lo, hi = bounds["delta"]
            regs = [region(acc, "type1", speed, (lo, hi), kind=k) for k in ("destabilizing", "degrading")]
            grid = attacked_lambda2_grid(acc, "type1", speed, delta=np.linspace(lo, hi, max(cfg.n_grid, 201)))
            fig = lambda2_type1_plot([grid], regs[:1])
            blocks.append(_fig(fig, f"regions-{name}", f"λ2 of the Type I attacked ACC over δ ∈ [{lo:g}, {hi:g}] "
                                                         "(Fig. 3 equivalent; zeros in red, RDC break dashed).",
                               tight=False))  # a fixed layout: drawn once
            rows = [(r.kind, _type1_intervals_text(acc, speed, r, (lo, hi)), r.area_fraction,
                     "; ".join(_snap_text(x, r.kind) for x in r.roots)) for r in regs]
            blocks.append(Table(f"regions-{name}", ("set", "δ intervals [1/s]", "fraction of bounds",
                                                    "zeros of the criterion in bounds"), tuple(rows),
                                f"Type I sets for `{name}` at v = {speed:.4g} m/s (ends: Brent roots to "
                                f"{ROOT_XTOL:g}; '(' / ')' where the end is a root or violates the RDC, '[' / ']' "
                                "at an admissible bound inside the set; a degrading-set root within "
                                f"{SNAP_TOL:g} of 0 is shown as 0, since δ = 0 is the unattacked ACC)."))
            summary[name] = {r.kind: r.to_json() for r in regs}
        elif att.attack == "type2":
            b1, b2 = bounds["delta1"], bounds["delta2"]
            regs = [region(acc, "type2", speed, (b1, b2), kind=k, n_grid=cfg.n_grid)
                    for k in ("destabilizing", "degrading")]
            n = max(cfg.n_grid, 101)
            d1, d2 = np.linspace(*b1, n), np.linspace(*b2, n)
            grid = attacked_lambda2_grid(acc, "type2", speed, delta1=d1[None, :], delta2=d2[:, None])
            points = _worst_points(acc, speed, bounds)
            fig = type2_heatmap_plot(grid, regs, points=points)
            blocks.append(_fig(fig, f"regions-{name}", "λ̂2 and λ̂2 − λ2 of the Type II attacked ACC (Fig. 4 "
                                                         "equivalent) with the region boundaries (solid: "
                                                         "destabilising, dashed: degrading) and the casadi worst-"
                                                         "case and stealthiest attacks.", tight=False))
            rows = [(r.kind, len(r.boundaries), r.area_fraction) for r in regs]
            blocks.append(Table(f"regions-{name}", ("set", "boundary polylines", "fraction of bounds"),
                                tuple(rows), f"Type II sets for `{name}` at v = {speed:.4g} m/s."))
            summary[name] = {r.kind: r.to_json() for r in regs}
        else:
            notes.append("combined attacks are 3-D: see the worst-case section")
        if notes:
            blocks.append(Text("Note: " + "; ".join(notes) + "."))
    if ctx.spec.report.paper_comparison and _is_paper_ovrv(acc):
        p = acc.defaults
        k1, k2, tau = p["k1"], p["k2"], p["tau"]
        ds = float(delta_star(k1, k2, tau))
        ours_omega = omega_interval(k1, k2, tau, r=0.12)
        paper_omega = omega_interval_paper(k1, k2, tau, r=0.12)
        tk1 = float(rdc_bound(k1, k2, tau))
        pc = float(parameter_condition(k1, k2, tau))
        num = _numeric_type1_set(acc, speed, (-1.0, 1.0))
        paper_txt = (V.format_interval(*paper_omega, lo_closed=True, hi_closed=True) if paper_omega
                     else "empty")
        ours_txt, inside = "empty", False
        if ours_omega:
            lo_c = ours_omega[0] > ds  # −r is admissible and λ̃2(−r) > 0; δ* itself has λ̃2 = 0
            hi_c = ours_omega[1] < tk1  # r < τk1 is admissible; τk1 violates the RDC (eq. 3.6)
            ours_txt = V.format_interval(*ours_omega, lo_closed=lo_c, hi_closed=hi_c)
            inside = ((ours_omega[0] < -0.10 or (lo_c and ours_omega[0] == -0.10))
                      and (ours_omega[1] > 0.12 or (hi_c and ours_omega[1] == 0.12)))
        rdc_num = num[1] if num else None
        rows = [
            ComparisonRow("δ* = τk1 + k2 − √(k2² + 2k1) (eq. 3.8)", V.formula_cell("3.8", ds),
                          num[0] if num else None, unit="1/s",
                          why="ours: the lower end of the destabilising set found by the model-agnostic region "
                              f"code (Brent root); it differs from the formula's value by "
                              f"{abs(num[0] - ds) if num else float('nan'):.1e}"),
            ComparisonRow("τk1 (eq. 3.6: r < τk1)", V.formula_cell("3.6", tk1), rdc_num, unit="1/s",
                          why="ours: where the region code finds the RDC break; it differs from the formula's "
                              f"value by {abs(rdc_num - tk1) if rdc_num is not None else float('nan'):.1e}"),
            ComparisonRow("2τ²k1 + 2τk2 − 1 (eq. 3.14)", V.formula_cell("3.14", pc),
                          "> 0 (eq. 3.14 holds)" if pc > 0 else "≤ 0 (eq. 3.14 fails)",
                          why="the paper prints the condition, not its value; there is no independent value to "
                              "compare"),
            ComparisonRow("Ω for r = 0.12 (eq. 3.16)", V.formula_cell("3.16", "[δ*, r] = " + paper_txt),
                          ours_txt,
                          why="ours is the exact set {λ̃2 > 0} ∩ RDC ∩ Λ (open at δ*, where λ̃2 = 0; closed at an "
                              "admissible r); see errata E1-E3 for where the paper's conditions differ"),
            ComparisonRow("§5.2 range δ ∈ [−0.10, 0.12] inside Ω", "yes", "yes" if inside else "no",
                          why=f"ours: [−0.10, 0.12] {'⊂' if inside else '⊄'} {ours_txt}"),
        ]
        blocks.append(ctx.compare("attack regions", rows))
        summary["closed_form"] = {"delta_star": ds, "tau_k1": float(rdc_bound(k1, k2, tau)),
                                  "parameter_condition": float(parameter_condition(k1, k2, tau)),
                                  "omega_r012": list(ours_omega) if ours_omega else None}
    ctx.summary["attack_regions"] = summary
    intro = Text("Destabilising set: {λ2 of the attacked ACC > 0} ∩ RDC ∩ bounds; degrading set: {λ2 > λ2 "
                 "without attack} ∩ RDC ∩ bounds (eq. 3.16, 3.21, 4.14, 4.18 generalised to any model; "
                 "endpoints by root finding, 2-D boundaries refined onto the exact zero set).")
    return Section("Attack regions", (intro, *blocks), anchor="regions")


#: Tolerance of every region end (``stabtools.regions.intervals``: Brent, absolute 1e-15, relative 4 ε).
ROOT_XTOL = 1e-15
#: A degrading-set root within this of 0 is the exact root δ = 0 (δ = 0 is the unattacked vehicle, where
#: λ2 − λ2(0) vanishes identically; ``tests/test_paper.py::test_eq3_21_degrading_set_table1_is_positive_delta``).
SNAP_TOL = 1e-12


def _snap(x: float, kind: str) -> float:
    return 0.0 if kind == "degrading" and abs(x) <= SNAP_TOL else float(x)


def _snap_text(x: float, kind: str) -> str:
    v = _snap(x, kind)
    return "0" if v == 0 else f"{v:.9g}"


def _type1_condition(acc, speed: float, x: float, kind: str) -> bool:
    """Whether δ = ``x`` is admissible (equilibrium, RDC) and satisfies the set's strict condition."""
    from stabtools.regions.sets import attacked_lambda2_grid

    g = attacked_lambda2_grid(acc, "type1", speed, delta=np.array([float(x)]))
    if not (bool(g.exists[0]) and bool(g.rdc[0])):
        return False
    return bool(g.lambda2[0] > 0) if kind == "destabilizing" else bool(g.lambda2[0] > g.baseline)


def _type1_intervals_text(acc, speed: float, reg, bounds: tuple) -> str:
    """A Type I region's intervals with each end closed iff it is a box bound in the set (roots are open)."""
    ivs, closed = [], []
    for a, b in reg.intervals:
        a, b = _snap(a, reg.kind), _snap(b, reg.kind)
        ca = a == bounds[0] and _type1_condition(acc, speed, a, reg.kind)
        cb = b == bounds[1] and _type1_condition(acc, speed, b, reg.kind)
        ivs.append((a, b))
        closed.append((ca, cb))
    return V.format_intervals(ivs, closed, digits=9)


def _numeric_type1_set(acc, speed: float, bounds: tuple):
    """(lower, upper) ends of the model-agnostic destabilising Type I set within ``bounds`` (None if empty)."""
    from stabtools.regions.sets import region

    reg = region(acc, "type1", speed, bounds, kind="destabilizing")
    return (float(reg.intervals[0][0]), float(reg.intervals[-1][1])) if reg.intervals else None


def _worst_points(acc, speed: float, bounds: dict) -> dict:
    """Worst-case and stealthiest Type II attacks to mark on the Fig. 4 heat maps (successful solves only)."""
    from stabtools.regions.worstcase import stealthiest_attack, worst_attack

    pts = {}
    for label, sol in (("worst λ2", worst_attack(acc, "type2", speed, bounds)),
                       ("stealthiest", stealthiest_attack(acc, "type2", speed, bounds))):
        if sol.success and sol.delta:
            pts[label] = (sol.delta["delta1"], sol.delta["delta2"])
    return pts


def _section_worst_case(ctx: ReportContext) -> Section:
    from stabtools.regions.worstcase import (
        minimal_budget,
        status_text,
        stealthiest_attack,
        trace_boundary,
        worst_attack,
        worst_ring_attack,
    )

    cfg = ctx.spec.analyses.worst_case
    speed = ctx.speed(cfg.speed)
    acc = ctx.spec.acc_model
    rows, summary, blocks = [], {}, []
    for name in cfg.attacks:
        att = ctx.spec.attack(name)
        notes: list[str] = []
        bounds = _open_box(att.bounds, notes)
        sols = {
            "worst λ2": worst_attack(acc, att.attack, speed, bounds, rdc_margin=cfg.rdc_margin),
            "worst ‖G‖∞": worst_attack(acc, att.attack, speed, bounds, objective="hinf", rdc_margin=cfg.rdc_margin),
            "stealthiest destabilising": stealthiest_attack(acc, att.attack, speed, bounds, rdc_margin=cfg.rdc_margin),
        }
        entry = {k: s.to_dict() for k, s in sols.items()}
        for label, s in sols.items():
            gains = ", ".join(f"{k} = {v:.6g}" for k, v in (s.delta or {}).items()) or "—"
            rows.append((name, label, gains, s.objective, s.value, s.lambda2, status_text(s.status), s.message))
        ring_sol = worst_ring_attack(ctx.spec.ring_at(att, {p: 0.0 for p in att.params}), bounds,
                                     rdc_margin=cfg.rdc_margin)
        entry["worst_ring"] = ring_sol.to_dict()
        gains = ", ".join(f"{k} = {v:.6g}" for k, v in (ring_sol.delta or {}).items()) or "—"
        rows.append((name, "worst for the ring (max Re λ)", gains, "ring max Re λ", ring_sol.max_real_eig,
                     None, status_text(ring_sol.status), f"{ring_sol.message} (unattacked ring: "
                                            f"{ring_sol.baseline_max_real_eig:.4g} 1/s)"))
        budget = minimal_budget(acc, att.attack, list(cfg.budget_speeds), rdc_margin=cfg.rdc_margin)
        entry["minimal_budget"] = budget.to_dict()
        blocks.append(Table(f"budget-{name}", ("speed [m/s]", "minimal budget", "status"),
                            tuple(zip(budget.speeds.tolist(), budget.budget.tolist(), map(status_text, budget.status),
                                      strict=True)),
                            f"Smallest bound for which an admissible destabilising `{name}` attack exists."))
        if att.attack == "type2":
            for level in ("lambda2", "degrading"):
                tr = trace_boundary(acc, "type2", speed, bounds, level=level, n_grid=cfg.n_grid,
                                    rdc_margin=cfg.rdc_margin)
                entry[f"boundary_{level}"] = {**tr.to_dict(), "rdc_margin": cfg.rdc_margin}
                if not tr.verified:
                    notes.append(f"{tr.status.count('failed')} of {len(tr.status)} points of the {level} boundary "
                                 "are unverified (the solver did not converge there)")
                if _is_paper_ovrv(acc):
                    from stabtools.linear.closedforms import lambda2_type2_zero_delta1, theta_zero_delta2

                    p = acc.defaults
                    ok = np.isfinite(tr.delta2)
                    if level == "lambda2":
                        # eq. 4.5: λ̂2 = 0 ⇔ 1 + δ1 = τ²k1/2 + τk2(1 + δ2), solved for δ1 given δ2
                        err = np.abs(lambda2_type2_zero_delta1(tr.delta2[ok], p["k1"], p["k2"], p["tau"])
                                     - tr.delta1[ok])
                    else:
                        err = np.abs(theta_zero_delta2(tr.delta1[ok], p["k1"], p["k2"], p["tau"]) - tr.delta2[ok])
                    entry[f"boundary_{level}_max_error_vs_closed_form"] = float(err.max()) if err.size else None
        if notes:
            blocks.append(Text("Note: " + "; ".join(notes) + "."))
        summary[name] = entry
    ctx.summary["worst_case"] = summary
    table = Table("worst-case", ("attack", "problem", "attack gains", "objective", "value", "λ2", "status",
                                 "message"), tuple(rows),
                  f"casadi/IPOPT solutions at v = {speed:.4g} m/s, RDC margin ε = {cfg.rdc_margin:g}.")
    trace_err = {k: v for name, e in summary.items() for k, v in e.items() if k.endswith("closed_form")}
    text = ("Worst admissible attack: maximise λ2 (or the peak string gain) of the attacked ACC over the bound "
            "box subject to the RDC with margin ε and the attacked equilibrium f(s, 0, v) = 0; stealthiest: "
            "minimise Σδ² subject to λ2 ≥ 0; worst for the ring: the shared gain of the attacked ACCs that "
            "maximises the ring's largest eigenvalue real part (a smooth surrogate polished to a true eigenvalue, "
            "ring equilibrium included). Boundary curves traced by warm-started NLPs")
    if trace_err:
        text += "; largest deviation from the closed form: " + ", ".join(f"{v:.2e}" for v in trace_err.values())
    return Section("Worst-case and stealthiest attacks", (Text(text + "."), table, *blocks), anchor="worst-case")


def _section_mixed_ring(ctx: ReportContext) -> Section:
    from stabtools.regions.ringscan import ring_attack_scan

    cfg = ctx.spec.analyses.mixed_ring
    spec = ctx.spec
    base = analyze_ring(spec.ring_at())
    blocks = [Text(
        f"The unattacked ring: v* = {base.speed:.6g} m/s, largest eigenvalue real part "
        f"{base.max_real_eig:.4g} 1/s ({'stable' if base.stable else 'unstable'}), long-wave index "
        f"{base.long_wave_index:.4g} s². The paper judges each attacked ACC by its own λ2; here the ring's "
        "eigenvalues (2m × 2m Jacobian at the mixed equilibrium, neutral mode removed) decide.")]
    summary = {"baseline": base.summary()}
    analysed: dict = {}  # (attack, setting) -> analyze_ring result, reused by the long-horizon block
    from stabtools.plotting.linear import ring_attack_scan_plot

    for name in cfg.attacks:
        att = spec.attack(name)

        def factory(gains, att=att):
            return spec.ring_at(att, gains)

        if att.attack == "type1":
            if "delta" in att.bounds:
                lo, hi = att.bounds["delta"]
            else:
                lo, hi = min(s["delta"] for s in att.settings), max(s["delta"] for s in att.settings)
            scan = ring_attack_scan(factory, "delta", np.linspace(lo, hi, cfg.n_grid))
            summary[name] = scan.to_json()
            fig = ring_attack_scan_plot(scan)
            blocks.append(_fig(fig, f"ring-{name}", "Ring growth rate vs the Type I gain; shaded: the attacked "
                                                     "ACC's own λ2 > 0 (the paper's per-vehicle criterion).",
                               tight=False))
            sweep = (float(lo), float(hi))
            unstable = [tuple(iv) for iv in scan.unstable_intervals]
            exact_zero = _degrading_end_is_zero(scan, factory)
            degrading = [((0.0 if exact_zero and j == 0 else a), b) for j, (a, b) in
                         enumerate(scan.degrading_intervals)]
            per_vehicle = _lambda2_sign_intervals(factory, scan, RING_XTOL)
            summary[name]["degrading_lower_end_exact_zero"] = exact_zero
            summary[name]["attacked_lambda2_positive_intervals"] = [list(iv) for iv in per_vehicle]
            blocks.append(Table(f"ring-sets-{name}", ("set", "δ intervals [1/s]"), (
                ("ring unstable (max Re λ > 0)", _sweep_intervals_text(unstable, sweep)),
                ("ring degraded (max Re λ > unattacked)", _sweep_intervals_text(degrading, sweep)),
                ("attacked ACC λ2 > 0 (per vehicle, at the ring equilibrium)",
                 _sweep_intervals_text(per_vehicle, sweep)),
            ), f"Ring-level vs per-vehicle sets for `{name}` (ends: Brent roots to {RING_XTOL:g} 1/s, open; "
               "a sweep end inside the set is closed)."))
            if spec.report.paper_comparison and _is_paper_ovrv(spec.acc_model):
                from stabtools.linear.closedforms import delta_star

                p = spec.acc_model.defaults
                ds = float(delta_star(p["k1"], p["k2"], p["tau"]))
                lower = unstable[0][0] if unstable else None
                pv_lower = per_vehicle[0][0] if per_vehicle else None
                blocks.append(ctx.compare(f"mixed ring {name}", [
                    ComparisonRow("lower end of the destabilising set (ring vs the paper's δ*, eq. 3.8)",
                                  V.formula_cell("3.8", ds), lower, unit="1/s",
                                  why=V.ring_lower_end_why(lower, sweep, ds, RING_XTOL)),
                    ComparisonRow("lower end of the degrading set (eq. 3.20–3.21)", V.formula_cell("3.21", 0.0),
                                  degrading[0][0] if degrading else None, unit="1/s",
                                  why=V.degrading_lower_end_why(degrading[0][0] if degrading else None,
                                                                exact_zero, 0.0)),
                    ComparisonRow("lower end of the per-vehicle destabilising set (at the ring equilibrium)",
                                  V.formula_cell("3.8", ds), pv_lower, unit="1/s",
                                  why="ours: Brent root of the attacked ACC's λ2 along the sweep; differs from "
                                      f"the formula's value by {_gap(pv_lower, ds):.1e}"),
                ]))
            if spec.report.paper_comparison:
                ok, why = V.sweep_monotone(scan.values, scan.max_real_eig, increasing=True, label="δ",
                                           ylabel="the ring's max Re λ")
                summary[name]["growth_monotone_in_delta"] = {"holds": ok, "text": why}
                blocks.append(ctx.compare(f"mixed ring {name} growth", [ComparisonRow(
                    "§5.2.1: more oscillation as δ increases (ring growth rate over the sweep)", "yes", _YN[ok],
                    why="ours: " + why)]))
        else:
            rows = []
            for setting, ring in spec.rings(att):
                res = analyze_ring(ring)
                analysed[(name, tuple(sorted(setting.items())))] = res
                lam = res.summary()["per_vehicle_lambda2"].get("attacked ACC")
                rows.append((*[setting[k] for k in att.params], res.speed, lam, res.max_real_eig,
                             res.max_real_eig > base.max_real_eig, res.stable))
            summary[name] = [dict(zip((*att.params, "speed", "attacked_lambda2", "max_real_eig", "degraded",
                                       "stable"), r, strict=True)) for r in rows]
            blocks.append(Table(f"ring-{name}", (*att.params, "v* [m/s]", "attacked ACC λ2", "max Re λ [1/s]",
                                                 "degraded vs unattacked", "stable"), tuple(rows),
                                f"Ring prediction for each `{name}` setting."))
            if spec.report.paper_comparison and set(att.params) == {"delta1", "delta2"}:
                blocks.append(ctx.compare(f"mixed ring {name}", _type2_growth_claims(summary[name])))
    if spec.report.paper_comparison:
        sub = _long_horizon_claims(ctx, summary, analysed)
        if sub is not None:
            blocks.append(sub)
    ctx.summary["mixed_ring"] = summary
    return Section("Mixed-ring prediction", tuple(blocks), anchor="mixed-ring")


_YN = {True: "yes", False: "no", None: "—"}


def _setting_label(setting: dict) -> str:
    names = {"delta": "δ", "delta1": "δ1", "delta2": "δ2"}
    return ", ".join(f"{names.get(k, k)} = {v:+.2f}" for k, v in setting.items())


def _long_horizon_claims(ctx: ReportContext, summary: dict, analysed: dict) -> Section | None:
    """§5.2.1 / §5.3.1 and λ2's magnitude re-examined on the `simulations` settings: growth rate, long runs."""
    from stabtools.report.simsections import initial_condition
    from stabtools.studies.claims import kendall_tau, long_horizon_evidence

    spec = ctx.spec
    cfg, sim = spec.analyses.mixed_ring, spec.simulation
    settings, known = [], []
    for name in spec.analyses.simulations.attacks:
        att = spec.attack(name)
        if att.stochastic or set(att.params) not in ({"delta"}, {"delta1", "delta2"}):
            continue
        for g, ring in spec.rings(att):
            settings.append((_setting_label(g), "type1" if "delta" in g else "type2", g, ring))
            known.append(analysed.get((name, tuple(sorted(g.items())))))
    if not settings:
        return None
    H, W = cfg.claims_duration, cfg.claims_warmup
    ev = long_horizon_evidence(settings, duration=H, warmup=W, dt=sim.dt, scheme=sim.scheme,
                               initial=initial_condition(spec), seed=sim.seed, v_max=spec.ring.speed_limit,
                               analyses=known)
    sev = ev.severity()
    long_txt = [f"collision at {t:.0f} s" if np.isfinite(t) else f"no collision, spread {s:.3g} m/s"
                for t, s in zip(ev.collision_time, ev.late_speed_std, strict=True)]
    grow_txt = [f"{g:.4g} 1/s" for g in ev.growth_rate]
    outcome = f"the {H:g} s outcome"
    rows, verdicts = [], {}

    def claim(key, text, idx, along, other, increasing, label, other_label=""):
        x = [ev.gains[i][along] for i in idx]
        o = None if other is None else [ev.gains[i][other] for i in idx]
        for measure, y, shown, what in (("growth rate", ev.growth_rate, grow_txt, "the ring's max Re λ"),
                                        ("long run", sev, long_txt, outcome)):
            ok, why = V.ordered_claim(x, y[idx], [shown[i] for i in idx], increasing=increasing, label=label,
                                      measure=what, other=o, other_label=other_label)
            verdicts[f"{key} ({measure})"] = {"holds": ok, "text": why}
            rows.append(ComparisonRow(f"{text} ({'ring growth rate' if measure == 'growth rate' else outcome})",
                                      "yes", _YN[ok], why="ours: " + why))

    i1, i2 = ev.select("type1"), ev.select("type2")
    if len(i1) > 1:
        claim("§5.2.1 δ", "§5.2.1: more oscillation as δ increases", i1, "delta", None, True, "δ")
    if len(i2) > 1:
        claim("§5.3.1 δ1", "§5.3.1: increasing δ1 alone gives more oscillation", i2, "delta1", "delta2", True,
              "δ1", "δ2")
        claim("§5.3.1 δ2", "§5.3.1: increasing δ2 alone gives fewer oscillations", i2, "delta2", "delta1", False,
              "δ2", "δ1")
    ranks, texts = {}, []
    for key, idx, sym in (("type1", i1, "λ̃2"), ("type2", i2, "λ̂2"), ("all", np.arange(len(ev.labels)), "λ2")):
        if len(idx) < 2 or (key == "all" and not (len(i1) and len(i2))):
            continue
        where = {"type1": "Type I settings", "type2": "Type II settings", "all": "Type I and II settings"}[key]
        entry = {}
        for measure, y, what in (("growth rate", ev.growth_rate, "the ring's max Re λ"),
                                 ("long run", sev, outcome)):
            ag = kendall_tau(ev.attacked_lambda2[idx], y[idx])
            ok, why = V.rank_order_text(ag, label_a=f"{sym} of the attacked ACC", label_b=what)
            entry[measure] = {**ag.to_dict(), "text": why}
            rows.append(ComparisonRow(
                f"Figs {V.PAPER_FIGURES['lambda2']}–{V.PAPER_FIGURES['lambda2_hat']}: a larger {sym} means a "
                f"stronger destabilisation ({where}; vs {what})", "yes", _YN[ok], why="ours: " + why))
        ag = kendall_tau(ev.growth_rate[idx], sev[idx])
        entry["growth rate vs long run"] = {**ag.to_dict(), "text": V.rank_order_text(
            ag, label_a="the ring's max Re λ", label_b=outcome)[1]}
        texts.append(f"{where}: {entry['growth rate vs long run']['text']}.")
        ranks[key] = entry
    table = Table("long-horizon-claims", ("setting", "attacked ACC λ2", "ring max Re λ [1/s]",
                                          "collision time [s]", f"speed spread after {W:g} s [m/s]",
                                          "severity rank"),
                  tuple((ev.labels[i], ev.attacked_lambda2[i], ev.growth_rate[i],
                         ev.collision_time[i] if np.isfinite(ev.collision_time[i]) else None,
                         ev.late_speed_std[i] if np.isfinite(ev.late_speed_std[i]) else None,
                         None if np.isnan(sev[i]) else int(sev[i])) for i in range(len(ev.labels))),
                  f"The `simulations` settings over {H:g} s (severity rank: higher is stronger oscillation).",
                  formats=".4g")
    summary["long_horizon"] = {"evidence": ev.to_dict(), "verdicts": verdicts, "rank_agreement": ranks}
    intro = Text(
        f"The paper's oscillation claims judged by the ring's linear growth rate and by long runs: every setting "
        f"of the `simulations` attacks simulated for {H:g} s (`[analyses.mixed_ring] claims_duration`; dt = "
        f"{sim.dt:g} s, {sim.scheme}, the start of [simulation]; one batched run per attack class, engine "
        f"{ev.engine}). Speed spread: the RMS speed deviation across vehicles averaged over t ≥ {W:g} s "
        "(`claims_warmup`) and before the run's collision. Oscillation severity orders the runs: a collision is "
        "stronger than none, an earlier collision stronger than a later one, and of two runs without a "
        "collision (the same window) the larger speed spread is stronger. Does the linear growth rate predict "
        "the long-run order? " + " ".join(texts))
    return Section("Re-examined claims: growth rate and long runs", (
        intro, table, ctx.compare("re-examined claims", rows)), anchor="long-horizon-claims")


#: Tolerance of the ring-scan roots [1/s] (``ring_attack_scan``'s ``xtol``).
RING_XTOL = 1e-10


def _gap(a, b) -> float:
    return abs(a - b) if a is not None else float("nan")


def _sweep_intervals_text(intervals, sweep) -> str:
    """Ring-scan intervals: an end at the sweep's bound is closed (the set's condition holds there), a root open."""
    closed = [(a == sweep[0], b == sweep[1]) for a, b in intervals]
    return V.format_intervals(intervals, closed, digits=6)


def _degrading_end_is_zero(scan, factory) -> bool:
    """The ring's degrading set starts exactly at δ = 0: the bracketed root is within tolerance of 0 and the
    ring at δ = 0 has exactly the unattacked growth rate (it is the unattacked ring)."""
    if not scan.degrading_intervals:
        return False
    a = scan.degrading_intervals[0][0]
    if abs(a) > max(RING_XTOL, SNAP_TOL) or a == scan.values[0]:
        return False
    return analyze_ring(factory({scan.gain: 0.0})).max_real_eig == scan.baseline


def _lambda2_sign_intervals(factory, scan, xtol: float) -> list:
    """Where the attacked ACC's own λ2 (at the ring equilibrium) is > 0 along the scan, ends by Brent roots."""
    from stabtools.core.roots import brent

    def lam(x):
        res = analyze_ring(factory({scan.gain: float(x)}))
        vals = [l2 for l2, lab in zip(res.lambda2, res.labels, strict=True) if lab == "attacked ACC"]
        return float(np.mean(vals)) if vals else float("nan")

    x, y = scan.values, scan.attacked_lambda2
    pos = y > 0
    out, start = [], (float(x[0]) if pos[0] else None)
    for j in range(1, len(x)):
        if pos[j] != pos[j - 1] and np.isfinite(y[j]) and np.isfinite(y[j - 1]):
            root = brent(lam, float(x[j - 1]), float(x[j]), xtol=xtol)
            if pos[j]:
                start = root
            else:
                out.append((start, root))
                start = None
    if start is not None:
        out.append((start, float(x[-1])))
    return out


def _type2_growth_claims(rows: list) -> list:
    """§5.3.1 judged by the ring's linear growth rate over the settings grid (λ̂2's ordering: the long-horizon
    block, :func:`_long_horizon_claims`)."""
    d1 = [r["delta1"] for r in rows]
    d2 = [r["delta2"] for r in rows]
    g = [r["max_real_eig"] for r in rows]
    ok1, t1 = V.grouped_monotone(d1, d2, g, increasing=True, label="δ1", other_label="δ2",
                                 ylabel="the ring's max Re λ")
    ok2, t2 = V.grouped_monotone(d2, d1, g, increasing=False, label="δ2", other_label="δ1",
                                 ylabel="the ring's max Re λ")
    return [
        ComparisonRow("§5.3.1: increasing δ1 alone gives more oscillation (ring growth rate)", "yes", _YN[ok1],
                      why=t1),
        ComparisonRow("§5.3.1: increasing δ2 alone gives fewer oscillations (ring growth rate)", "yes", _YN[ok2],
                      why=t2),
    ]


def _section_errata(ctx: ReportContext) -> Section:
    text = resources.files("stabtools.data").joinpath("paper-errata.md").read_text(encoding="utf-8")
    lines = text.splitlines()
    if lines and lines[0].startswith("# "):
        lines = lines[1:]
    # the errata file's own headings become bold paragraphs inside this section
    lines = [f"**{ln.lstrip('#').strip()}**" if ln.startswith("#") else ln for ln in lines]
    ctx.summary["errata"] = {"source": "reports/paper-errata.md"}
    return Section("Paper errata", (Text("\n".join(lines).strip()),), anchor="errata")
