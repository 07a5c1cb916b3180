"""Build a stability report from Python: a scenario written as TOML text, run, inspected and written.

The scenario is a ring of 30 vehicles with every 3rd an OVRV ACC using a stiffer gap gain, attacked by Type I
(alternate ACCs).  It runs the single-vehicle, region, mixed-ring, simulation and prediction-vs-simulation
analyses, prints a few numbers from ``report.summary`` (the same object written to ``summary.json``) and writes
``report.md``, ``report.html``, ``figures/`` and ``data/`` to ``--out``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

SPEC = """
schema = 1

[report]
title = "Stiffer ACC gains under Type I attack"
formats = ["md", "html"]

[models.acc]
model = "ovrv"
params = { k1 = 0.08, k2 = 0.30, eta = 21.51, tau = 2.0 }

[ring]
vehicles = 30
length = 1100.0
hdv = "idm"
acc = "acc"
acc_every = 3
attacked_every = 2

[simulation]
dt = 0.1
duration = {duration}
warmup = {warmup}

[[attacks]]
name = "sweep"
attack = "type1"
delta = [-0.05, 0.0, 0.05, 0.1]
bounds = {{ delta = [-0.2, 0.15] }}

[analyses.single_vehicle]
models = ["idm", "acc"]

[analyses.attack_regions]
attacks = ["sweep"]
n_grid = 201

[analyses.worst_case]
enabled = false

[analyses.mixed_ring]
attacks = ["sweep"]
n_grid = {points}

[analyses.simulations]
attacks = ["sweep"]

[analyses.ttc_table]
attacks = ["sweep"]

[analyses.fundamental_diagrams]
enabled = false

[analyses.prediction_vs_simulation]
attacks = ["sweep"]
duration = {duration}
"""


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path("example-out") / "build_report"))
    parser.add_argument("--small", action="store_true", help="shorter simulations (for the test suite)")
    args = parser.parse_args(argv)

    from stabtools.report.build import build_report
    from stabtools.report.writer import write_report
    from stabtools.report.spec import load_spec

    small = args.small
    text = SPEC.replace("{duration}", "150.0" if small else "600.0").replace("{warmup}", "50.0" if small else "200.0")
    text = text.replace("{points}", "9" if small else "41").replace("{{", "{").replace("}}", "}")
    spec = load_spec(text)
    report = build_report(spec)
    out = write_report(report, args.out, spec.report.formats)

    s = report.summary
    ring = s["mixed_ring"]["baseline"]
    acc = s["single_vehicle"]["acc"]
    verdict = "stable" if ring["stable"] else "unstable"
    print(f"ACC lambda2 = {acc['lambda2']:.4g} at v = {acc['speed']:.4g} m/s")
    print(f"unattacked ring: max Re(eig) = {ring['max_real_eig']:.4g} 1/s ({verdict})")
    print("ring degraded for delta in", s["mixed_ring"]["sweep"]["degrading_intervals"])
    print(f"report written to {out}")
    return {"out": out, "summary": s, "spec": spec}


if __name__ == "__main__":
    import matplotlib

    matplotlib.use("Agg")
    main()
