"""The spec's start checks: an attack setting a simulation analysis would start from an equilibrium that its
attacked ring does not have is a one-line SpecError naming the field, before any analysis runs; settings only the
analytic sections use keep the admissibility warning; an explicit ``simulation.initial_speed`` runs them.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import pytest

import stabtools
from stabtools.cli.main import main
from stabtools.core.errors import SpecError
from stabtools.report.build import build_report
from stabtools.report.spec import SpecWarning, load_spec
from tests.test_report_build import TINY

PAPER = Path(__file__).resolve().parents[1] / "reports" / "paper.toml"

# Type I on the paper's OVRV (Table 1): s_e = η + (τ − δ/k1) v (eq. 2.15 with f + δ·v), so for δ = 0.3 the
# attacked ACC has a positive equilibrium gap only below v_c = η k1 / (δ − τ k1) = 6.1457 m/s.
ETA, TAU, K1 = 21.51, 2.5, 0.05


def _idm_gap(v, s0=2.0, T=1.5, v0=30.0, exponent=4.0):
    return (s0 + v * T) / math.sqrt(1.0 - (v / v0) ** exponent)


def _paper_ring_gaps(v, delta):
    """Σ s_e,i(v) [m] of the §5.1 ring (32 HDVs, 4 ACCs, 4 attacked ACCs; independent closed forms)."""
    return 32 * _idm_gap(v) + 4 * (ETA + TAU * v) + 4 * (ETA + (TAU - delta / K1) * v)


def _paper_with(old: str, new: str) -> str:
    text = PAPER.read_text(encoding="utf-8")
    assert old in text
    return text.replace(old, new)


# the brief's reproduction: the Fig. 6 setting δ = 0.10 replaced by 0.30
BAD_FIG6 = ("delta = [-0.10, 0.0, 0.06, 0.10]", "delta = [-0.10, 0.0, 0.06, 0.30]")


def test_fig6_delta_without_ring_equilibrium_is_a_spec_error_naming_the_field():
    # Derivation: below v_c the ring's total equilibrium gap increases with v (slopes 32·~1.5 + 4·2.5 − 4·3.5 > 0),
    # so its supremum is at v_c, and it stays below the 1400 − 40·5 = 1200 m free: no equilibrium.
    v_c = ETA * K1 / (0.3 - TAU * K1)
    assert _paper_ring_gaps(v_c, 0.3) < 1200.0
    with pytest.raises(SpecError) as info:
        load_spec(_paper_with(*BAD_FIG6), size="reduced")
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith("attacks[3].delta: delta = 0.3: the attacked ring has no equilibrium, ")
    # what needs the equilibrium, and how to fix it
    assert 'simulation.initial_speed = "equilibrium" gives analyses.simulations' in msg
    assert "analyses.energy" in msg and "the long-run claims of analyses.mixed_ring" in msg
    assert msg.endswith("leave 'type1-fig6' out of analyses.simulations.attacks and give simulation.initial_speed "
                        "in m/s, or drop the setting")


def _error_of(text: str, **kw) -> str:
    with pytest.raises(SpecError) as info:
        load_spec(text, **kw)
    return str(info.value)


def test_start_only_error_text():
    # δ = 0.3 on the default ring (the paper's) used only by sections that start from simulation.initial_speed
    text = ("[[attacks]]\nattack = 'type1'\ndelta = [0.0, 0.3]\n"
            "[analyses]\nprediction_vs_simulation = false\nmixed_ring = false\n")
    assert _error_of(text) == (
        'attacks[0].delta: delta = 0.3: the attacked ring has no equilibrium, so simulation.initial_speed = '
        '"equilibrium" gives analyses.simulations, analyses.ttc_table and analyses.energy no start; give '
        'simulation.initial_speed in m/s or drop the setting')


def test_prediction_needs_the_equilibrium_whatever_the_initial_speed():
    # prediction vs simulation starts every ring at its equilibrium: an explicit initial speed does not help
    text = ("[simulation]\ninitial_speed = 10.0\n[[attacks]]\nname = 'a'\nattack = 'type1'\ndelta = 0.3\n"
            "[analyses]\nmixed_ring = false\n")
    assert _error_of(text) == (
        "attacks[0].delta: delta = 0.3: the attacked ring has no equilibrium, which is needed by "
        "analyses.prediction_vs_simulation; leave 'a' out of analyses.prediction_vs_simulation.attacks, or "
        "drop the setting")


def test_error_from_a_size_overlay_names_the_overlay_key():
    # the reduced size's Table 2 values: 0.12 → 0.3 (TTC table, prediction vs simulation and energy use them)
    text = _paper_with("[sizes.reduced.attacks.type1-table2]\ndelta = [0.0, 0.06, 0.12]",
                       "[sizes.reduced.attacks.type1-table2]\ndelta = [0.0, 0.06, 0.3]")
    load_spec(text)  # the paper size does not have the value
    with pytest.raises(SpecError, match=r"^sizes\.reduced\.attacks\.type1-table2\.delta: delta = 0\.3: the attacked "
                                        r"ring has no equilibrium, which is needed by "
                                        r"analyses\.prediction_vs_simulation, and simulation\.initial_speed"):
        load_spec(text, size="reduced")


def test_speed_dip_above_the_attacked_equilibrium_speed_is_an_error():
    # δ = −20: the attacked gap is η + (τ + 400) v; at v = 1 m/s the ring needs more than its 1200 m free
    # (independent arithmetic), so v* < 1 m/s, the default speed dip: the dipped vehicle would start below 0.
    assert _paper_ring_gaps(1.0, -20.0) > 1200.0
    text = ("[[attacks]]\nattack = 'type1'\ndelta = -20.0\n"
            "[analyses]\nprediction_vs_simulation = false\nmixed_ring = false\n")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SpecWarning)
        with pytest.raises(SpecError, match=r"^attacks\[0\]\.delta: delta = -20: the attacked ring's equilibrium "
                                            r"speed 0\.\d+ m/s is below the speed dip "
                                            r"simulation\.perturbation\.amplitude = 1 m/s"):
            load_spec(text)
        # a smaller dip starts
        load_spec(text + "[simulation]\nperturbation = {kind = 'speed_dip', amplitude = 0.1}\n")


def test_explicit_initial_speed_below_the_dip_is_an_error():
    assert _error_of("[simulation]\ninitial_speed = 0.5\n", check=False) == (
        "simulation.perturbation.amplitude: must be <= simulation.initial_speed (0.5 m/s) for a speed dip. "
        "Got 1 instead.")
    load_spec("[simulation]\ninitial_speed = 0.5\nperturbation = {kind = 'gap_noise', amplitude = 1.0}\n",
              check=False)


def test_cli_fails_before_any_analysis(tmp_path, capsys, monkeypatch):
    bad = tmp_path / "bad.toml"
    bad.write_text(_paper_with(*BAD_FIG6), encoding="utf-8")
    out = tmp_path / "out"

    def no_build(*args, **kwargs):
        raise AssertionError("an analysis ran")

    monkeypatch.setattr(stabtools, "build_report", no_build, raising=False)
    assert main(["report", str(bad), "--out", str(out), "--size", "reduced", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("stabtools: error: attacks[3].delta: delta = 0.3: the attacked ring has no equilibrium")
    assert err.count("\n") == 1 and "Traceback" not in err and "warning" not in err
    assert not out.exists()


def test_settings_only_analytic_sections_use_keep_the_reworded_warning():
    # the mixed-ring scan and the fundamental diagrams (which start a ring without equilibrium at rest) run it
    text = ("[[attacks]]\nattack = 'type1'\ndelta = [0.0, 0.3]\n"
            "[analyses]\nsimulations = false\nttc_table = false\nprediction_vs_simulation = false\n"
            "energy = false\n")
    with pytest.warns(SpecWarning) as record:
        spec = load_spec(text)
    assert [str(w.message) for w in record] == [
        "attacks[0].delta: delta = 0.3 is outside the admissible set: the attacked ACC has no equilibrium gap at "
        "the ring's equilibrium speed 13.92 m/s; analyses.mixed_ring and analyses.fundamental_diagrams still "
        "include it"]
    assert len(spec.attacks[0].settings) == 2
    with pytest.warns(SpecWarning, match=r"; analyses\.mixed_ring still includes it$"):
        load_spec(text.replace("energy = false", "energy = false\nfundamental_diagrams = false"))


# tests/test_report_build.py's 10-vehicle spec (simulations, TTC table, fundamental diagrams, energy), its Type I
# values 0, 0.1 → 0, 0.3, started at an explicit 10 m/s
EXPLICIT = TINY.replace("warmup = 20.0\n[[attacks]]", "warmup = 20.0\ninitial_speed = 10.0\n[[attacks]]", 1).replace(
    "delta = [0.0, 0.1]", "delta = [0.0, 0.3]")


def test_explicit_initial_speed_runs_the_setting_end_to_end():
    # Same ring arithmetic, 10 vehicles (5 HDVs, 3 attacked and 2 other ACCs) on 350 m: 300 m free, and below
    # v_c = 6.1457 m/s the gaps total at most 5·11.23 + 2·36.87 + 0 = 130 m: δ = 0.3 has no equilibrium.
    v_c = ETA * K1 / (0.3 - TAU * K1)
    assert 5 * _idm_gap(v_c) + 2 * (ETA + TAU * v_c) < 300.0
    with pytest.raises(SpecError, match=r"^attacks\[0\]\.delta: delta = 0\.3: the attacked ring has no equilibrium"):
        load_spec(EXPLICIT.replace("initial_speed = 10.0", 'initial_speed = "equilibrium"'))
    with pytest.warns(SpecWarning, match=r"analyses\.energy still include it$"):
        spec = load_spec(EXPLICIT)
    rep = build_report(spec, jobs=1, quiet=True)
    rows = rep.summary["simulations"]["t1"]["settings_rows"]
    assert [r["gains"] for r in rows] == [{"delta": 0.0}, {"delta": 0.3}]
    assert rep.summary["simulations"]["t1"]["settings"]["initial"]["speed"] == 10.0
    assert not rows[0]["collided"]
    assert rows[1]["collided"]  # the legitimate outcome: its attacked ACCs close their gaps
    assert len(rep.summary["ttc_table"]["t1"]["risk_ratio_percent"]) == 2
    assert rep.summary["fundamental_diagrams"]["t1"]["labels"] == ["δ = +0.00", "δ = +0.30"]
    # energy: the unattacked reference and δ = 0 have their equilibrium run, δ = 0.3 has none
    energy = next(s for s in rep.sections if s.title == "Energy")
    table = next(b for b in energy.blocks if getattr(b, "name", "") == "energy-t1")
    share = table.header.index("oscillation share [%]")
    assert isinstance(table.rows[0][share], float) and table.rows[1][share] is None
    assert "delta=0.3 has no equilibrium (the runs start at 10 m/s)" in " ".join(
        rep.summary["energy"]["t1"]["verdicts"])
