"""Compute and plot attack regions: OVRV (the paper's Figs 3 and 4) and IDM used as an ACC.

What it shows
-------------
1. OVRV, Table 1 gains, Type I (``f + δ v``): λ̃2(δ) over two ranges like Fig. 3, with the exact zeros
   (eq. 3.8) and the RDC break ``δ = τk1`` (eq. 3.6); the destabilising set within ``Λ = [−r, r]`` compared
   with the closed form of :mod:`stabtools.linear.closedforms` (the corrected eq. 3.16) and with the set as printed.
2. OVRV Type II (``f(s(1+δ1), Δv(1+δ2), v)``): λ̂2 and θ heat maps like Fig. 4 with the destabilising
   (λ̂2 > 0, eq. 4.14) and degrading (θ > 0, eq. 4.15–4.16) boundaries, the casadi worst-case and stealthiest
   attacks overlaid; the boundary λ̂2 = 0 traced with casadi (:func:`stabtools.regions.worstcase.trace_boundary`)
   compared with the closed-form line of eq. 4.5.
3. The same machinery for IDM used as an ACC, which has no closed form: the Type I set moves with the speed,
   the Type II boundary is curved, and the trace is compared with the grid-based region.
4. The minimal attack budget (smallest ``r`` with ``|δ| ≤ r``, or ``z`` with ``|δj| ≤ z``, that admits a
   destabilising attack) against the speed, for IDM and for a string-stable OVRV (``k2 = 0.6``), where it is
   the speed-independent ``δ* = τk1 + k2 − √(k2² + 2k1)`` of eq. 3.8.

Run ``python examples/attack_regions.py [--out DIR] [--small]``; figures go to ``DIR`` (default
``./example-out/attack_regions``).  ``main`` returns the numbers it prints, as a dict.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import stabtools as st
from stabtools.linear import closedforms as cf
from stabtools.regions import sets as regions
from stabtools.regions import worstcase

NAME = "attack_regions"
SPEED = 15.0  # equilibrium speed of the OVRV figures [m/s] (OVRV's β do not depend on it)
R_PAPER = 0.12  # the paper's Type I bound r [1/s] (τk1 = 0.125 > r, eq. 3.6)
OVRV_BOX = {"delta1": (-0.9, 1.0), "delta2": (-0.9, 1.0)}  # Fig. 4's box (δj > −1, eq. 4.4)
#: Table 1 OVRV is string unstable without attack (λ2 = 0.76), so "destabilising" is already true at δ = 0:
#: the stealthiest attack asked for here is the smallest one that doubles λ2.
OVRV_STEALTH_TARGET = 2 * cf.lambda2_unattacked()
IDM_SPEED = 20.0  # IDM is string stable at 20 m/s (λ2 < 0), unstable at 10 m/s [m/s]
IDM_BOX = {"delta1": (-0.5, 0.5), "delta2": (-0.9, 1.0)}
STABLE_OVRV = {"k2": 0.6}  # 2k1 − 2k1k2τ − (k1τ)² < 0: string stable OVRV


def _parser(argv):
    p = argparse.ArgumentParser(prog=NAME, description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("example-out") / NAME, help="directory for the figures")
    p.add_argument("--small", action="store_true", help="reduced sizes (runs in a few seconds)")
    return p.parse_args(argv)


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=90, bbox_inches="tight")
    return path


def _fmt_intervals(intervals) -> str:
    return " U ".join(f"[{a:.6g}, {b:.6g}]" for a, b in intervals) or "empty"


def _centres(lo: float, hi: float, n: int) -> np.ndarray:
    edges = np.linspace(lo, hi, n + 1)
    return 0.5 * (edges[:-1] + edges[1:])


def _overlay_trace(fig, trace, label: str, color: str = "gold") -> None:
    """Draw a traced boundary on both panels of a Type II heat map."""
    for ax in fig.axes[:2]:  # the two panels (the colour bars come after them)
        for k, seg in enumerate(trace.segments):
            ax.plot(seg[:, 0], seg[:, 1], ".", ms=3, color=color, label=label if k == 0 else None)
        ax.legend(loc="best", fontsize=7)


def main(argv=None) -> dict:
    """Run the example; print a summary; write figures to ``--out``; return the numbers as a dict."""
    args = _parser(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from matplotlib.figure import Figure

    from stabtools.plotting.regions import lambda2_type1_plot, type2_heatmap_plot

    small = args.small
    n1 = 801 if small else 4001  # Type I grid (roots are refined by brentq to ~1e-15 anyway)
    n2 = 41 if small else 161  # Type II grid per axis
    n_trace = 40 if small else 200
    figures: dict[str, Path] = {}
    result: dict = {}
    ovrv = st.ovrv()

    # -- 1. OVRV Type I (Fig. 3) -------------------------------------------------------------------
    ranges = [(-0.5, 1.0), (-4.0, 5.0)]
    curves = [regions.attacked_lambda2_grid(ovrv, "type1", SPEED, delta=np.linspace(lo, hi, n1))
              for lo, hi in ranges]
    regs = [regions.type1_region(ovrv, SPEED, b, n_grid=n1) for b in ranges]
    figures["fig3_type1"] = _save(lambda2_type1_plot(curves, regs), out / "fig3_type1.png")
    omega = regions.type1_region(ovrv, SPEED, (-R_PAPER, R_PAPER), n_grid=n1)
    closed, printed = cf.omega_interval(r=R_PAPER), cf.omega_interval_paper(r=R_PAPER)
    result["ovrv_type1"] = {
        "roots": list(regs[0].roots),
        "rdc_breaks": list(regs[0].rdc_breaks),
        "delta_star": cf.delta_star(),
        "omega": [list(i) for i in omega.intervals],
        "omega_closed_form": list(closed) if closed else None,
        "omega_printed": list(printed) if printed else None,
    }
    print(f"OVRV (Table 1), Type I at v = {SPEED:g} m/s; unattacked lambda2 = {omega.baseline_lambda2:.6g}")
    print(f"  zeros of lambda2~ (eq. 3.8): {', '.join(f'{x:.6g}' for x in regs[0].roots)}; "
          f"RDC break tau*k1 = {regs[0].rdc_breaks[0]:.6g}")
    print(f"  destabilising set in [-{R_PAPER:g}, {R_PAPER:g}]:  computed {_fmt_intervals(omega.intervals)}; "
          f"closed form {_fmt_intervals([closed] if closed else [])}; as printed (eq. 3.16) "
          f"{_fmt_intervals([printed] if printed else [])}")

    # -- 2. OVRV Type II (Fig. 4), worst / stealthiest, traced boundary ------------------------------
    box = (OVRV_BOX["delta1"], OVRV_BOX["delta2"])
    destab = regions.type2_region(ovrv, SPEED, box, n_grid=n2)
    degrad = regions.type2_region(ovrv, SPEED, box, n_grid=n2, kind="degrading")
    worst = worstcase.worst_attack(ovrv, "type2", SPEED, OVRV_BOX)
    stealth = worstcase.stealthiest_attack(ovrv, "type2", SPEED, OVRV_BOX, target=OVRV_STEALTH_TARGET)
    c1, c2 = _centres(*OVRV_BOX["delta1"], n2), _centres(*OVRV_BOX["delta2"], n2)
    grid = regions.attacked_lambda2_grid(ovrv, "type2", SPEED, delta1=c1[None, :], delta2=c2[:, None])
    trace = worstcase.trace_boundary(ovrv, "type2", SPEED, OVRV_BOX, n_grid=n_trace)
    trace_theta = worstcase.trace_boundary(ovrv, "type2", SPEED, OVRV_BOX, level="degrading",
                                           n_grid=n_trace)
    # closed forms: λ̂2 = 0 is the line δ1 = τ²k1/2 + τk2(1 + δ2) − 1 (eq. 4.5 / 4.14); θ = 0 is eq. 4.16
    ok, okt = trace.inside, trace_theta.inside
    dev = float(np.max(np.abs(trace.delta1[ok] - cf.lambda2_type2_zero_delta1(trace.delta2[ok]))))
    dev_theta = float(np.max(np.abs(trace_theta.delta2[okt] - cf.theta_zero_delta2(trace_theta.delta1[okt]))))
    marks = {"worst": tuple(worst.delta.values()),
             f"stealthiest (λ̂2 ≥ {OVRV_STEALTH_TARGET:.3g})": tuple(stealth.delta.values())}
    fig = type2_heatmap_plot(grid, [destab, degrad], second=cf.theta(c1[None, :], c2[:, None]),
                             second_label=r"$\theta$", points=marks)
    _overlay_trace(fig, trace, "casadi trace λ̂2 = 0")
    figures["fig4_type2"] = _save(fig, out / "fig4_type2.png")
    result["ovrv_type2"] = {
        "area_fraction": destab.area_fraction,
        "degrading_area_fraction": degrad.area_fraction,
        "worst": {"delta": worst.delta, "lambda2": worst.lambda2},
        "stealthiest": {"delta": stealth.delta, "lambda2": stealth.lambda2, "target": OVRV_STEALTH_TARGET},
        "trace_points": int(ok.sum()),
        "trace_max_deviation": dev,
        "trace_theta_max_deviation": dev_theta,
    }
    print(f"OVRV Type II at v = {SPEED:g} m/s in [-0.9, 1]^2: destabilising "
          f"{100 * destab.area_fraction:.1f} %, degrading {100 * degrad.area_fraction:.1f} % of the box")
    print(f"  worst attack: (delta1, delta2) = ({worst.delta['delta1']:.4g}, {worst.delta['delta2']:.4g}), "
          f"lambda2^ = {worst.lambda2:.6g}")
    print(f"  stealthiest attack with lambda2^ >= {OVRV_STEALTH_TARGET:.4g} (twice the unattacked value): "
          f"({stealth.delta['delta1']:.4g}, {stealth.delta['delta2']:.4g})")
    print(f"  casadi trace of lambda2^ = 0 ({int(ok.sum())} points in the box) vs the line of eq. 4.5: "
          f"max |delta1 error| = {dev:.2e}; theta = 0 vs eq. 4.16: max |delta2 error| = {dev_theta:.2e}\n")

    # -- 3. IDM used as an ACC --------------------------------------------------------------------------
    idm = st.idm()
    speeds = np.array([2.0, 6.0, 10.0, 15.0, 20.0, 25.0]) if small else np.linspace(1.0, 28.0, 28)
    by_speed = regions.region_over_speeds(idm, "type1", speeds, (-0.5, 0.5), n_grid=n1 // 2 + 1)
    lam_idm = [st.linearize(idm, float(v)).lambda2 for v in speeds]
    budget1 = worstcase.minimal_budget(idm, "type1", speeds, max_budget=0.5)
    budget2 = worstcase.minimal_budget(idm, "type2", speeds, max_budget=0.9)
    print("IDM as an ACC, Type I destabilising set in [-0.5, 0.5] by speed, and the minimal budgets:")
    print(f"  {'v [m/s]':>8} {'lambda2':>9} {'destabilising delta set':>34} {'r* (type1)':>11} "
          f"{'z* (type2)':>11}")
    for v, lam, r, b1, b2 in zip(speeds, lam_idm, by_speed, budget1.budget, budget2.budget, strict=True):
        print(f"  {v:8.3g} {lam:9.4g} {_fmt_intervals(r.intervals):>34} {b1:11.4g} {b2:11.4g}")

    box_i = (IDM_BOX["delta1"], IDM_BOX["delta2"])
    destab_i = regions.type2_region(idm, IDM_SPEED, box_i, n_grid=n2)
    degrad_i = regions.type2_region(idm, IDM_SPEED, box_i, n_grid=n2, kind="degrading")
    worst_i = worstcase.worst_attack(idm, "type2", IDM_SPEED, IDM_BOX)
    stealth_i = worstcase.stealthiest_attack(idm, "type2", IDM_SPEED, IDM_BOX)
    trace_i = worstcase.trace_boundary(idm, "type2", IDM_SPEED, IDM_BOX, n_grid=n_trace)
    c1, c2 = _centres(*IDM_BOX["delta1"], n2), _centres(*IDM_BOX["delta2"], n2)
    grid_i = regions.attacked_lambda2_grid(idm, "type2", IDM_SPEED, delta1=c1[None, :], delta2=c2[:, None])
    fig = type2_heatmap_plot(grid_i, [destab_i, degrad_i],
                             points={"worst": tuple(worst_i.delta.values()),
                                     "stealthiest": tuple(stealth_i.delta.values())})
    _overlay_trace(fig, trace_i, "casadi trace λ̂2 = 0")
    figures["idm_type2"] = _save(fig, out / "idm_type2.png")
    # the traced points must lie on the region's boundary: λ̂2 there is 0 to solver tolerance
    on = trace_i.inside
    lam_on = regions.attacked_lambda2_grid(idm, "type2", IDM_SPEED, delta1=trace_i.delta1[on],
                                           delta2=trace_i.delta2[on]).lambda2
    result["idm"] = {
        "speeds": speeds.tolist(),
        "lambda2": lam_idm,
        "type1_intervals": [[list(i) for i in r.intervals] for r in by_speed],
        "budget_type1": budget1.budget.tolist(),
        "budget_type2": budget2.budget.tolist(),
        "budget_status_type1": list(budget1.status),
        "type2": {"area_fraction": destab_i.area_fraction, "worst": {"delta": worst_i.delta,
                                                                     "lambda2": worst_i.lambda2},
                  "stealthiest": {"delta": stealth_i.delta, "lambda2": stealth_i.lambda2},
                  "trace_max_abs_lambda2": float(np.max(np.abs(lam_on))) if on.any() else float("nan")},
    }
    print(f"IDM Type II at v = {IDM_SPEED:g} m/s (unattacked lambda2 = {destab_i.baseline_lambda2:.4g}): "
          f"destabilising {100 * destab_i.area_fraction:.1f} % of the box; worst "
          f"({worst_i.delta['delta1']:.3g}, {worst_i.delta['delta2']:.3g}) with lambda2^ = "
          f"{worst_i.lambda2:.4g}; "
          f"stealthiest "
          f"({stealth_i.delta['delta1']:.4g}, {stealth_i.delta['delta2']:.4g}); |lambda2^| on the trace <= "
          f"{result['idm']['type2']['trace_max_abs_lambda2']:.1e}\n")

    # Type I set against speed with the ±budget
    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.add_subplot(1, 1, 1)
    width = 0.8 * float(np.min(np.diff(speeds))) if speeds.size > 1 else 1.0
    for k, (v, r) in enumerate(zip(speeds, by_speed, strict=True)):
        for a, b in r.intervals:
            ax.bar(v, b - a, bottom=a, width=width, color="C1", alpha=0.5,
                   label="destabilising δ (λ̃2 > 0, RDC)" if k == 0 else None)
    ax.plot(speeds, budget1.budget, "k.-", label="minimal budget r*")
    ax.plot(speeds, -budget1.budget, "k.-")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("equilibrium speed v [m/s]")
    ax.set_ylabel(r"$\delta$ [1/s]")
    ax.set_title("IDM as an ACC: Type I destabilising set")
    ax.legend(fontsize=8)
    figures["idm_type1_speed"] = _save(fig, out / "idm_type1_speed.png")

    # -- 4. minimal budget against speed ------------------------------------------------------------
    stable_ovrv = st.ovrv(**STABLE_OVRV)
    b_ovrv1 = worstcase.minimal_budget(stable_ovrv, "type1", speeds)
    b_ovrv2 = worstcase.minimal_budget(stable_ovrv, "type2", speeds, max_budget=0.9)
    ds = cf.delta_star(k2=STABLE_OVRV["k2"])
    result["budget"] = {"ovrv_type1": b_ovrv1.budget.tolist(), "ovrv_type2": b_ovrv2.budget.tolist(),
                        "ovrv_delta_star": ds}
    print(f"Minimal budget, OVRV with k2 = {STABLE_OVRV['k2']:g} (string stable): Type I r* = "
          f"{np.nanmin(b_ovrv1.budget):.6g} .. {np.nanmax(b_ovrv1.budget):.6g} 1/s over the speeds "
          f"(closed form delta* = {ds:.6g}); Type II z* = {np.nanmean(b_ovrv2.budget):.6g}")
    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(speeds, budget1.budget, "o-", label="IDM, Type I  r* [1/s]")
    ax.plot(speeds, budget2.budget, "s-", label="IDM, Type II  z* [-]")
    ax.plot(speeds, b_ovrv1.budget, "^--", label=f"OVRV k2={STABLE_OVRV['k2']:g}, Type I  r* [1/s]")
    ax.plot(speeds, b_ovrv2.budget, "v--", label=f"OVRV k2={STABLE_OVRV['k2']:g}, Type II  z* [-]")
    ax.set_xlabel("equilibrium speed v [m/s]")
    ax.set_ylabel("minimal destabilising budget")
    ax.set_title("0: unstable without attack; gap: no destabilising attack")
    ax.legend(fontsize=8)
    figures["budget"] = _save(fig, out / "budget.png")

    print(f"\nFigures written to {out}/: {', '.join(p.name for p in figures.values())}")
    result["figures"] = {k: str(v) for k, v in figures.items()}
    return result


if __name__ == "__main__":
    import matplotlib

    matplotlib.use("Agg")
    main()
