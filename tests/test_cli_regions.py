"""``stabtools regions``: JSON content cross-checked with the closed forms, plots, bad bounds."""

from __future__ import annotations

import json
import math

import pytest

from stabtools.cli import main


def test_type1_json_matches_closed_form(capsys, tmp_path):
    png = tmp_path / "fig3.png"
    code = main(["regions", "--model", "ovrv", "--attack", "type1", "--speed", "15", "--bounds", "delta=-0.12:0.12",
                 "--json", "--plot", str(png)])
    d = json.loads(capsys.readouterr().out)
    assert code == 0 and png.stat().st_size > 0
    # eq. 3.8: delta* = tau k1 + k2 - sqrt(k2^2 + 2 k1) with Table 1.
    delta_star = 2.5 * 0.05 + 0.10 - math.sqrt(0.10**2 + 2 * 0.05)
    (lo, hi), = d["regions"]["destabilizing"]["intervals"]
    assert lo == pytest.approx(delta_star, abs=1e-9) and hi == pytest.approx(0.12)
    # lambda2 tilde increases on [delta*, tau k1): the worst admissible attack is the upper bound.
    assert d["worst_case"]["delta"]["delta"] == pytest.approx(0.12, abs=1e-6)
    assert d["stealthiest"]["delta"]["delta"] == pytest.approx(0.0, abs=1e-6)  # lambda2 = 0.76 > 0 unattacked
    for key in ("worst_case", "worst_case_hinf", "stealthiest"):
        assert "status" in d[key]


def test_type2_json_and_plot(capsys, tmp_path):
    png = tmp_path / "fig4.png"
    code = main(["regions", "--attack", "type2", "--bounds", "delta1=-0.3:0.8", "--bounds", "delta2=-0.7:0.8",
                 "--json", "--plot", str(png)])
    d = json.loads(capsys.readouterr().out)
    assert code == 0 and png.exists()
    # All of the paper's Type II box (§5.3) is destabilising: lambda2_hat > 0 there (eq. 4.5).
    assert d["regions"]["destabilizing"]["area_fraction"] == pytest.approx(1.0)
    assert d["worst_case"]["delta"] == pytest.approx({"delta1": 0.8, "delta2": -0.7}, abs=1e-6)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--attack", "type2", "--bounds", "delta1=-1.5:0.5"], "must be > -1"),
        (["--attack", "type2", "--bounds", "delta1=0.5:0.2"], "lo < hi"),
        (["--attack", "type1", "--bounds", "delta=0.2:0.2"], "The 'delta' bound of a region must have lo < hi"),
        (["--attack", "combined", "--bounds", "delta1=0.5:0.2"], "lo <= hi"),
        (["--attack", "type1", "--bounds", "delta1=0:1"], "does not apply"),
        (["--attack", "type1", "--bounds", "delta=0"], "malformed --bounds"),
        (["--attack", "type7"], "invalid choice: 'type7'"),  # argparse: the choices are enumerated
    ],
)
def test_bad_bounds(argv, message, capsys):
    code = main(["regions", *argv])
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.count("\n") == 1


def test_ovm_type1_is_fast_and_empty(capsys, monkeypatch):
    """Regression (issue 10): ``regions --model ovm --attack type1`` took minutes.

    OVM's law has no Δv term, so β2 = ∂f/∂Δv = 0 identically and the RDC (β2 > 0, eq. 3.1) fail everywhere:
    both regions are empty.  The identically-zero β2 once counted as a root at every one of the 2001 grid
    points, each refined by a scalar equilibrium solve; now a run of zeros gives no root.  Checked by counting
    constraint evaluations (independent of machine load) rather than by timing.
    """
    from stabtools.regions import lambda2grid

    calls = []
    original = lambda2grid._Constraints.__call__

    def counted(self, points):
        calls.append(1)
        return original(self, points)

    monkeypatch.setattr(lambda2grid._Constraints, "__call__", counted)
    code = main(["regions", "--model", "ovm", "--attack", "type1", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0
    for kind in ("destabilizing", "degrading"):
        reg = d["regions"][kind]
        assert reg["intervals"] == [] and reg["area_fraction"] == 0.0
        assert len(reg["rdc_breaks"]) <= 4  # -β3 changes sign once (δ = α for OVM, β3 = δ − α); β2 gives none
    assert len(calls) < 400, f"{len(calls)} constraint evaluations"
    # No attack meets the RDC margin (β2 = 0), so the casadi problems are infeasible and say so.
    for key in ("worst_case", "worst_case_hinf", "stealthiest"):
        assert d[key]["status"] == "infeasible" and d[key]["delta"] == {}


@pytest.mark.parametrize("expr, attack, needle", [
    # found by the reliability bench (regions target, seed 2): a law whose attacked form simplifies to an
    # accumulation bound, and a constant beyond the double range reaching the casadi translation
    ("atan(1 + 1e-320 - 9 / -(0.0) - cosh(dv))", "type1", "undefined"),
    ("cosh(-(1e308))", "combined", "non-finite number"),
])
def test_undefined_or_overflowing_laws_are_one_line_errors(expr, attack, needle, capsys):
    assert main(["regions", "--expr", expr, "--attack", attack]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err and len(err) < 300
