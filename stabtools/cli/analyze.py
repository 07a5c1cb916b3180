"""``stabtools analyze``: one model linearised at one equilibrium."""

from __future__ import annotations

import math

from stabtools.cli._common import (
    add_model_arguments,
    finite_float,
    limits_from_args,
    model_from_args,
    print_json,
    print_table,
)
from stabtools.core.errors import ModelError

HELP = "linearise one car-following model at an equilibrium: β, RDC, λ2, ‖G‖∞"


def add_arguments(parser) -> None:
    add_model_arguments(parser)
    g = parser.add_mutually_exclusive_group()
    g.add_argument("--speed", type=finite_float, help="equilibrium speed [m/s] (default 15)")
    g.add_argument("--gap", type=finite_float, help="equilibrium gap [m] instead of --speed")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def analyze(model, speed=None, gap=None) -> dict:
    """The object ``stabtools analyze --json`` prints.

    Parameters
    ----------
    model : CarFollowingModel
    speed : float, optional
        Equilibrium speed [m/s] (default 15 when ``gap`` is not given).
    gap : float, optional
        Equilibrium gap [m].

    Returns
    -------
    dict
        Model, parameters, equilibrium, β, RDC, λ2, ‖G‖∞ and its frequency.

    Raises
    ------
    ModelError
        When the law is undefined at the equilibrium (a non-finite β).
    """
    from stabtools.linear.linearization import linearize
    from stabtools.linear.transfer import peak_gain

    if speed is None and gap is None:
        speed = 15.0
    lin = linearize(model, speed, gap=gap)
    beta = [float(b) for b in lin.beta]
    if not all(math.isfinite(b) for b in beta):
        where = f"speed {lin.speed:g} m/s, gap {lin.gap:g} m"
        raise ModelError(f"model {model.name} ({str(model.expr)[:80]}) is undefined at the equilibrium ({where}): "
                         f"beta = ({', '.join(f'{b:g}' for b in beta)})")
    pk = peak_gain(*lin.beta)
    return {
        "model": model.name,
        "expression": str(model.expr),
        "params": lin.params,
        "equilibrium": {"speed": lin.speed, "gap": lin.gap},
        "beta": beta,
        "rdc_ok": lin.rdc.ok,
        "rdc_failed": list(lin.rdc.failed),
        "lambda2": lin.lambda2,
        "string_stable": lin.string_stable,
        "hinf_norm": float(pk.hinf_norm),
        "hinf_frequency": float(pk.frequency),
    }


def run(args) -> int:
    limits = limits_from_args(args)
    # a negative --speed or a gap <= 0 is refused by the equilibrium solvers, with the API's message
    out = analyze(model_from_args(args, limits), args.speed, args.gap)
    if args.json:
        beta3 = out["beta"][2]
        print_json(out,
                   lambda2="beta3 = 0 at this equilibrium: eq. 3.2 divides by beta3**3" if beta3 == 0
                   else "not finite at this equilibrium",
                   hinf_norm="the string transfer function G(s) is unbounded (a pole on or right of the "
                             "imaginary axis, or beta1 = 0)",
                   hinf_frequency="no finite peak: the gain is unbounded")
        return 0
    rows = [("model", out["model"]), ("f(s, dv, v)", out["expression"])]
    rows += [(f"  {k}", v) for k, v in out["params"].items()]
    rows += [
        ("speed [m/s]", out["equilibrium"]["speed"]),
        ("gap [m]", out["equilibrium"]["gap"]),
        ("beta1 [1/s^2]", out["beta"][0]),
        ("beta2 [1/s]", out["beta"][1]),
        ("beta3 [1/s]", out["beta"][2]),
        ("RDC (eq. 3.1)", "ok" if out["rdc_ok"] else "violated: " + ", ".join(out["rdc_failed"])),
        ("lambda2 (eq. 3.2)", out["lambda2"]),
        ("string stable", out["string_stable"]),
        ("||G||inf", out["hinf_norm"]),
        ("peak frequency [rad/s]", out["hinf_frequency"]),
    ]
    print_table(rows)
    return 0
