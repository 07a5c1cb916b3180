"""``stabtools regions``: attack regions, worst-case and stealthiest attacks of one model at one speed."""

from __future__ import annotations

import math

from stabtools.cli._common import (
    ATTACK_CHOICES,
    add_model_arguments,
    check_output_file,
    finite_float,
    integer,
    limits_from_args,
    model_from_args,
    print_json,
    print_table,
    write_atomically,
)
from stabtools.core.errors import ParameterError

HELP = "destabilising/degrading attack regions, worst-case and stealthiest attacks (casadi)"

#: Default bound boxes (Fig. 3a for Type I; Fig. 4's box, kept inside δ > −1, for Type II).
DEFAULT_BOUNDS = {"delta": (-0.5, 1.0), "delta1": (-0.99, 1.0), "delta2": (-0.99, 1.0)}


def add_arguments(parser) -> None:
    add_model_arguments(parser)
    parser.add_argument("--attack", required=True, choices=ATTACK_CHOICES, help="attack class")
    parser.add_argument("--speed", type=finite_float, default=15.0, help="equilibrium speed [m/s] (default 15)")
    parser.add_argument("--bounds", action="append", metavar="GAIN=LO:HI",
                        help="bound box of one gain, e.g. delta1=-0.3:0.8 (repeatable; defaults: delta -0.5:1, "
                             "delta1 and delta2 -0.99:1)")
    parser.add_argument("--rdc-margin", type=finite_float, default=1e-6, help="RDC margin ε of the casadi problems")
    parser.add_argument("--n-grid", type=integer, default=None, help="grid size of the region computation")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--plot", metavar="PNG", help="write a Fig. 3 / Fig. 4 style figure")


def parse_bound_args(attack: str, items: list[str] | None) -> dict[str, tuple[float, float]]:
    """``["delta1=-0.3:0.8"]`` → ``{"delta1": (-0.3, 0.8), "delta2": default}`` (validated)."""
    if attack not in ATTACK_CHOICES:
        raise ParameterError(f"unknown attack '{attack[:40]}'; choose from {', '.join(ATTACK_CHOICES)}")
    from stabtools.regions.worstcase import ATTACK_GAINS, parse_bounds

    gains = ATTACK_GAINS[attack]
    out = {g: DEFAULT_BOUNDS[g] for g in gains}
    for item in items or []:
        name, sep, rng = item.partition("=")
        lo_s, sep2, hi_s = rng.partition(":")
        if not sep or not sep2:
            raise ParameterError(f"malformed --bounds '{item[:60]}': expected GAIN=LO:HI")
        name = name.strip()
        if name not in gains:
            raise ParameterError(f"--bounds gain '{name[:40]}' does not apply to a {attack} attack; "
                                 f"choose from {', '.join(gains)}")
        try:
            lo, hi = float(lo_s), float(hi_s)
        except ValueError:
            raise ParameterError(f"malformed --bounds '{item[:60]}': bounds must be numbers") from None
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ParameterError(f"malformed --bounds '{item[:60]}': bounds must be finite")
        out[name] = (lo, hi)
    if attack in ("type1", "type2"):  # the box of the regions: checked as type1_region/type2_region check it
        from stabtools.regions.sets import _check_bounds

        _check_bounds([out[g] for g in gains], gains, attack)
    parse_bounds(attack, out)  # one-line errors: lo > hi, Type II bound <= -1, non-finite
    return out


def regions_report(model, attack: str, speed: float, bounds: dict, *, rdc_margin: float = 1e-6,
                   n_grid: int | None = None) -> dict:
    """The object ``stabtools regions --json`` prints (regions only for type1/type2; combined is 3-D).

    Parameters
    ----------
    model : CarFollowingModel
    attack : {"type1", "type2", "combined"}
    speed : float
        Equilibrium speed [m/s].
    bounds : dict
        Bound box per gain (:func:`parse_bound_args`).
    rdc_margin : float
        RDC margin ε of the casadi problems.
    n_grid : int, optional
        Grid size of the region computation (the library default when ``None``).

    Returns
    -------
    dict
    """
    from stabtools.regions.sets import region
    from stabtools.regions.worstcase import stealthiest_attack, worst_attack

    out = {"model": model.name, "attack": attack, "speed": speed,
           "bounds": {k: list(v) for k, v in bounds.items()}, "regions": {}}
    if attack in ("type1", "type2"):
        box = bounds["delta"] if attack == "type1" else (bounds["delta1"], bounds["delta2"])
        kw = {"n_grid": n_grid} if n_grid else {}
        for kind in ("destabilizing", "degrading"):
            out["regions"][kind] = region(model, attack, speed, box, kind=kind, **kw)
    else:
        out["regions_note"] = "regions are computed for type1 (1-D) and type2 (2-D); combined has worst cases only"
    out["worst_case"] = worst_attack(model, attack, speed, bounds, rdc_margin=rdc_margin)
    out["worst_case_hinf"] = worst_attack(model, attack, speed, bounds, objective="hinf", rdc_margin=rdc_margin)
    out["stealthiest"] = stealthiest_attack(model, attack, speed, bounds, rdc_margin=rdc_margin)
    return out


def _jsonable(out: dict) -> dict:
    d = dict(out)
    d["regions"] = {k: r.to_json() for k, r in out["regions"].items()}
    for key in ("worst_case", "worst_case_hinf", "stealthiest"):
        d[key] = out[key].to_dict()
    return d


def _plot(out: dict, model, path: str) -> None:
    import numpy as np

    from stabtools.plotting.regions import lambda2_type1_plot, type2_heatmap_plot
    from stabtools.regions.sets import attacked_lambda2_grid

    attack, speed = out["attack"], out["speed"]
    regs = list(out["regions"].values())
    if attack == "type1":
        lo, hi = out["bounds"]["delta"]
        grid = attacked_lambda2_grid(model, "type1", speed, delta=np.linspace(lo, hi, 1501))
        fig = lambda2_type1_plot([grid], regs[:1])
    elif attack == "type2":
        (lo1, hi1), (lo2, hi2) = out["bounds"]["delta1"], out["bounds"]["delta2"]
        d1, d2 = np.linspace(lo1, hi1, 301), np.linspace(lo2, hi2, 301)
        grid = attacked_lambda2_grid(model, "type2", speed, delta1=d1[None, :], delta2=d2[:, None])
        pts = {}
        for key, label in (("worst_case", "worst"), ("stealthiest", "stealthiest")):
            sol = out[key]
            if sol.success:
                pts[label] = (sol.delta["delta1"], sol.delta["delta2"])
        fig = type2_heatmap_plot(grid, regs, points=pts)
    else:
        raise ParameterError("--plot needs --attack type1 or type2")
    write_atomically(path, lambda tmp: fig.savefig(tmp, dpi=120, format="png"))


def run(args) -> int:
    from stabtools.core.limits import check_grid
    from stabtools.regions.worstcase import status_text

    limits = limits_from_args(args)
    if args.n_grid is not None and args.attack in ("type1", "type2"):
        check_grid("--n-grid", args.n_grid, dimensions=1 if args.attack == "type1" else 2, limits=limits)
    if not (args.rdc_margin >= 0):
        raise ParameterError(f"--rdc-margin must be >= 0. Got {args.rdc_margin} instead.")
    if args.plot:
        if args.attack == "combined":
            raise ParameterError("--plot needs --attack type1 or type2")
        check_output_file(args.plot, "--plot")
    model = model_from_args(args, limits)
    bounds = parse_bound_args(args.attack, args.bounds)
    out = regions_report(model, args.attack, args.speed, bounds, rdc_margin=args.rdc_margin, n_grid=args.n_grid)
    if args.plot:
        _plot(out, model, args.plot)
    if args.json:
        print_json(_jsonable(out))
        return 0
    rows = [("model", out["model"]), ("attack", out["attack"]), ("speed [m/s]", out["speed"])]
    rows += [(f"bounds {k}", f"[{lo:g}, {hi:g}]") for k, (lo, hi) in bounds.items()]
    for kind, reg in out["regions"].items():
        if reg.dimension == 1:
            text = ", ".join(f"[{a:.6g}, {b:.6g}]" for a, b in reg.intervals) or "empty"
        else:
            text = f"{len(reg.boundaries)} boundary polylines"
        rows.append((f"{kind} region", f"{text} (area fraction {reg.area_fraction:.4f})"))
    for key in ("worst_case", "worst_case_hinf", "stealthiest"):
        sol = out[key]
        gains = ", ".join(f"{k}={v:.6g}" for k, v in sol.delta.items()) if sol.delta else "-"
        rows.append((key.replace("_", " "), f"{gains}; {sol.objective} = {sol.value:.6g} [{status_text(sol.status)}]"))
    print_table(rows)
    return 0
