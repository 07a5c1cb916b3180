"""``stabtools simulate``: simulate one mixed ring (optionally under attack); safety and efficiency."""

from __future__ import annotations

from stabtools.cli._common import (
    add_ring_arguments,
    check_output_file,
    finite_float,
    integer,
    limits_from_args,
    print_json,
    print_table,
    ring_from_args,
    write_atomically,
)
from stabtools.core.errors import ParameterError

HELP = "simulate a mixed ring of human drivers and (attacked) ACCs: collisions, TTC risk ratio, mean speed"

#: Integration schemes (``stabtools.sim`` checks the name; listed here so ``--help`` needs no import).
SCHEME_NAMES = ("euler", "ballistic")
#: Energy models (the keys of :data:`stabtools.sim.energy.ENERGY_MODELS`; a test checks they agree).
ENERGY_NAMES = ("vt-cpfm", "vt-cpem")


def add_arguments(parser) -> None:
    add_ring_arguments(parser)
    parser.add_argument("--duration", type=finite_float, default=300.0, help="simulated time [s] (default 300)")
    parser.add_argument("--dt", type=finite_float, default=0.1, help="time step [s] (default 0.1)")
    parser.add_argument("--scheme", choices=SCHEME_NAMES, default="euler", help="integrator (default euler)")
    parser.add_argument("--seed", type=integer, default=0, help="seed of the random perturbation (default 0)")
    parser.add_argument("--v-max", type=finite_float, default=30.0, help="speed limit [m/s] (default 30)")
    parser.add_argument("--initial", choices=("uniform", "equilibrium"), default="uniform",
                        help="uniform gaps at the equilibrium speed (default) or the ring equilibrium")
    parser.add_argument("--speed", type=finite_float, help="initial speed for --initial uniform [m/s]")
    parser.add_argument("--dip", type=finite_float, default=1.0,
                        help="initial speed dip of one vehicle [m/s] (default 1, as reports/paper.toml)")
    parser.add_argument("--dip-vehicle", type=integer, default=0, help="index of the dipped vehicle (default 0)")
    parser.add_argument("--gap-noise", type=finite_float, default=0.0, help="std of initial gap noise [m] (seeded)")
    parser.add_argument("--warmup", type=finite_float, default=0.0, help="TTC samples start at this time [s]")
    parser.add_argument("--record-every", type=finite_float, default=1.0,
                        help="trajectory sampling period [s] for --png/--csv/--npz (default 1)")
    parser.add_argument("--png", metavar="PATH", help="write the space-time diagram")
    parser.add_argument("--csv", metavar="PATH", help="write trajectories as CSV (time, vehicle, x, v, s, a)")
    parser.add_argument("--npz", metavar="PATH", help="write trajectories as NumPy .npz")
    parser.add_argument("--energy", choices=ENERGY_NAMES,
                        help="accumulate fuel (vt-cpfm, L) or battery energy (vt-cpem, kWh) per vehicle inside the "
                        "time loop, after --warmup; with --attack also the same ring unattacked (same batch) and "
                        "the relative change per 100 km")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def _write_csv(res, path) -> None:
    import numpy as np

    t = res.times
    m = res.n_vehicles
    tt = np.repeat(t, m)
    ii = np.tile(np.arange(m), t.size)
    table = np.column_stack([tt, ii, res.position[0].ravel(), res.speed[0].ravel(), res.gap[0].ravel(),
                             res.acceleration[0].ravel()])
    np.savetxt(path, table, delimiter=",", header="time_s,vehicle,position_m,speed_mps,gap_m,accel_mps2",
               comments="", fmt=["%.6g", "%d", "%.10g", "%.10g", "%.10g", "%.10g"])


def _write_npz(res, path) -> None:
    import numpy as np

    with open(path, "wb") as fh:
        np.savez_compressed(fh, time=res.times, position=res.position[0], speed=res.speed[0], gap=res.gap[0],
                            acceleration=res.acceleration[0], labels=np.array(res.rings[0].labels),
                            length=res.rings[0].length)


def _write_png(res, path) -> None:
    from stabtools.plotting.simulation import space_time_plot

    space_time_plot(res).savefig(path, format="png", dpi=120)


def check_arguments(args, limits) -> dict:
    """Validate sizes, indices and output paths before the simulation starts; returns the size estimate."""
    from stabtools.core.limits import check_dense_ring, check_simulation

    want_traj = bool(args.png or args.csv or args.npz)
    est = check_simulation(vehicles=args.vehicles, duration=args.duration, dt=args.dt,
                           record_every=args.record_every if want_traj else None, limits=limits)
    if args.scheme == "euler":  # the Euler dt check eigen-solves the 2m x 2m ring Jacobian
        check_dense_ring(args.vehicles, limits=limits, command="simulate", field="--vehicles")
    if not 0 <= args.dip_vehicle < args.vehicles:
        raise ParameterError(f"--dip-vehicle must be in [0, {args.vehicles - 1}]. Got {args.dip_vehicle} instead.")
    if not 0 <= args.seed < 2**63:
        raise ParameterError(f"--seed must be in [0, 2**63). Got {args.seed} instead.")
    for option, path in (("--png", args.png), ("--csv", args.csv), ("--npz", args.npz)):
        if path is not None:
            check_output_file(path, option)
    return est


def _energy_json(res) -> dict:
    """The energy figures of scenario 0 (and, when the batch holds the unattacked ring, the change against it).

    Parameters
    ----------
    res : SimulationResult
        A run with energy accounting; scenario 1, if present, is the same ring unattacked.

    Returns
    -------
    dict
        :meth:`SimulationResult.energy_summary` of scenario 0, plus ``"unattacked"`` (the reference's
        summary) and ``"relative_change"`` (per 100 km, per class and ring; 0.05 = 5 % more) when there is a
        reference.
    """
    out = res.energy_summary(0)
    if res.batch > 1:
        out["unattacked"] = res.energy_summary(1)
        out["relative_change"] = res.energy_change(res, scenario=0, reference_scenario=1)
    return out


def run(args) -> int:
    from stabtools import InitialCondition, simulate

    limits = limits_from_args(args)
    check_arguments(args, limits)
    ring = ring_from_args(args, limits)
    initial = InitialCondition(kind=args.initial, speed=args.speed, dip=args.dip,
                               dip_vehicle=args.dip_vehicle, gap_noise=args.gap_noise)
    want_traj = bool(args.png or args.csv or args.npz)
    energy = getattr(args, "energy", None)
    rings = [ring]
    if energy is not None and args.attack is not None:  # the unattacked reference, in the same batch
        from argparse import Namespace

        plain = vars(args) | {"attack": None}
        plain.update({k: None for k in ("delta", "delta1", "delta2") if k in plain})
        rings.append(ring_from_args(Namespace(**plain), limits))
    res = simulate(rings, duration=args.duration, dt=args.dt, scheme=args.scheme, v_max=args.v_max,
                   initial=initial, record_every=args.record_every if want_traj else None, warmup=args.warmup,
                   seed=args.seed, energy=energy, limits=limits)
    for path, writer in ((args.png, _write_png), (args.csv, _write_csv), (args.npz, _write_npz)):
        if path:
            write_atomically(path, lambda tmp, w=writer: w(res, tmp))
    out = res.summary(0)
    out["attack"] = args.attack
    out["seed"] = args.seed
    out["engine"] = res.engine  # which engine ran (numba kernel or numpy reference) and why
    out["engine_note"] = res.engine_note
    if energy is not None:
        out["energy"] = _energy_json(res)
    if args.json:
        print_json(out)
        return 0
    rows = [("vehicles", out["vehicles"]), ("ring length [m]", out["length"]),
            ("duration [s]", out["duration"]), ("dt [s]", out["dt"]), ("scheme", out["scheme"]),
            ("collided", out["collided"])]
    for c in out["collisions"]:
        rows.append(("collision", f"t = {c['time']:g} s, vehicle {c['follower']} hit {c['leader']}"))
    rows += [("min gap [m]", out["min_gap"]), ("mean speed [m/s]", out["mean_speed"]),
             ("max speed std [m/s]", out["max_speed_std"])]
    rows += [(f"p_r TTC<{thr:g}s [%]", p) for thr, p in zip(out["ttc_thresholds"], out["risk_ratio_percent"],
                                                          strict=True)]
    rows += [("speed clamped [veh-steps]", out["speed_clamped"])]
    if energy is not None:
        e = out["energy"]
        unit = e["per_100km_unit"]
        rows.append((f"energy ring [{unit}]", e["ring"]["per_100km"]))
        rows += [(f"energy {label} [{unit}]", c["per_100km"]) for label, c in e["classes"].items()]
        for label, r in e.get("relative_change", {}).items():
            rows.append((f"energy change {label} vs unattacked [%]", 100.0 * r))
    print_table(rows)
    return 0
