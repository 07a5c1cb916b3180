"""Every generated verdict flips when its data does (stabtools.report.verdicts), and the paper's figure
numbers used by the report follow the order of the figures in the paper's LaTeX."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from stabtools.report import verdicts as V

LATEX = Path("/work/shared/paper/000_13523a2a8f5ec9de.txt")
ROOT = Path(__file__).resolve().parents[1]


def test_interval_closure_flips():
    assert V.format_interval(-0.1, 0.12, lo_closed=False, hi_closed=True) == "(-0.1, 0.12]"
    assert V.format_interval(-0.1, 0.12, lo_closed=True, hi_closed=False) == "[-0.1, 0.12)"
    assert V.format_interval(0.0, 1.0, lo_closed=False, hi_closed=False) == "(0, 1)"
    assert V.format_intervals([], []) == "empty"
    assert V.format_intervals([(0, 1), (2, 3)], [(True, False), (False, True)]) == "[0, 1) ∪ (2, 3]"


def test_exact_text_flips():
    assert V.exact_text(0.7600000000000001) == "19/25 = 0.76"
    assert "/" not in V.exact_text(0.76 + 1e-6)
    assert "evaluated by us" in V.formula_cell("3.8", -0.1067)


@pytest.mark.parametrize("y, expected", [([1, 2, 3], True), ([1, 3, 2], False), ([3, 2, 1], False)])
def test_monotone_flips(y, expected):
    ok, text = V.monotone([0, 1, 2], y, increasing=True, label="δ", ylabel="g")
    assert ok is expected and (("does not" in text) is (not expected))
    ok2, _ = V.monotone([0, 1, 2], [-v for v in y], increasing=False)
    assert ok2 is expected


def test_monotone_undefined():
    assert V.monotone([0, 1], [1, float("nan")], increasing=True)[0] is None


def test_grouped_monotone_flips():
    along, other = [0, 1, 0, 1], [0, 0, 1, 1]
    assert V.grouped_monotone(along, other, [1, 2, 3, 4], increasing=True, label="a", other_label="b",
                              ylabel="g")[0] is True
    ok, text = V.grouped_monotone(along, other, [1, 2, 4, 3], increasing=True, label="a", other_label="b",
                                  ylabel="g")
    assert ok is False and "1 of 2" in text
    assert V.grouped_monotone([0, 1], [0, 1], [1, 2], increasing=True, label="a", other_label="b",
                              ylabel="g")[0] is None


def test_ring_lower_end_why_flips():
    # the known wrong sentence: a root inside the sweep is not "unstable over the entire sweep"
    inside = V.ring_lower_end_why(-0.1918, (-0.2, 0.12), -0.1067, 1e-10)
    assert "entire sweep" not in inside and "crosses zero at δ = -0.1918" in inside and "wider" in inside
    assert "entire sweep" in V.ring_lower_end_why(-0.2, (-0.2, 0.12), -0.1067, 1e-10)
    assert "narrower" in V.ring_lower_end_why(-0.05, (-0.2, 0.12), -0.1067, 1e-10)
    assert "stable over the whole sweep" in V.ring_lower_end_why(None, (-0.2, 0.12), -0.1067, 1e-10)


def test_degrading_lower_end_why_flips():
    assert "exactly 0" in V.degrading_lower_end_why(0.0, True, 0.0)
    t = V.degrading_lower_end_why(0.03, False, 0.0)
    assert "exactly" not in t and "starts at 0 instead" in t
    assert "no swept" in V.degrading_lower_end_why(None, False, 0.0)


def test_collision_why_flips():
    assert V.collision_why(True, True, 279.8, 300).startswith("agrees")
    assert V.collision_why(True, False, None, 200).startswith("differs")
    assert V.collision_why(False, True, 100.0, 300).startswith("differs")


def test_capacity_sign_verdict_flips():
    assert V.capacity_sign_verdict(1500, {-0.1: 1400, -0.05: 1450}, sign=-1)[0] is True
    assert V.capacity_sign_verdict(1500, {-0.1: 1400, -0.05: 1510}, sign=-1)[0] is False
    assert V.capacity_sign_verdict(1500, {0.02: 1530}, sign=+1)[0] is True
    assert V.capacity_sign_verdict(1500, {}, sign=+1)[0] is None


def test_rank_agreement_flips():
    assert V.rank_agreement([1, 2, 3], [10, 20, 30], label_a="a", label_b="b")[0] == 1.0
    share, text = V.rank_agreement([1, 2, 3], [10, 30, 20], label_a="a", label_b="b")
    assert share == pytest.approx(2 / 3) and "2 of 3" in text


def test_equilibrium_gain_effect_flips():
    assert V.equilibrium_gain_effect(0.48, 1500)[0] is False
    assert V.equilibrium_gain_effect(50.0, 1500)[0] is True


def test_perturbed_vehicle_text_flips():
    assert V.perturbed_vehicle_text(0, [4, 9], [9]).endswith("an HDV")
    assert V.perturbed_vehicle_text(4, [4, 9], [9]).endswith("an unattacked ACC")
    assert V.perturbed_vehicle_text(9, [4, 9], [9]).endswith("an attacked ACC")


def test_fit_agreement_text_flips():
    assert "every rate agrees" in V.fit_agreement_text(3, 3, 3)
    t = V.fit_agreement_text(2, 3, 1)
    assert "1 of 3 rates fall outside" in t and "2 of 3 stable/unstable classifications disagree" in t


def _latex_figure_labels() -> list[str]:
    text = LATEX.read_text(encoding="utf-8")
    out = []
    for block in re.findall(r"\\begin\{figure\}(.*?)\\end\{figure\}", text, flags=re.S):
        labels = [lab for lab in re.findall(r"\\label\{([^}]*)\}", block) if lab in V.PAPER_FIGURES]
        out.append(labels[-1] if labels else None)
    return out


@pytest.mark.skipif(not LATEX.exists(), reason="the paper's LaTeX is not available")
def test_paper_figure_numbers_follow_latex_order():
    labels = _latex_figure_labels()
    assert labels == sorted(V.PAPER_FIGURES, key=V.PAPER_FIGURES.get)


#: Words one of which must appear in a line that cites the paper's figure N.
TOPIC = {3: ("λ2", "λ̃2", "Type I"), 4: ("λ̂2", "θ", "Type II", "δ1", "heat"), 5: ("ring",),
         6: ("δ", "Type I", "trajector", "collision", "oscillation"),
         7: ("fundamental", "capacity", "δ", "0.02"),
         8: ("δ1", "δ2", "Type II", "trajector", "pairs", "oscillation"),
         9: ("fundamental", "capacity", "δ1", "δ2", "Type II")}


def _figure_refs(text: str):
    for line in text.splitlines():
        for m in re.finditer(r"Figs?\.?\s*((?:\d+[a-z]?(?:\s*(?:,|and|–|-|/)\s*)?)+)", line):
            for n in re.findall(r"\d+", m.group(1)):
                yield int(n), line


@pytest.mark.parametrize("path", ["stabtools/data/paper-errata.md", "stabtools/data/paper.toml",
                                  "stabtools/studies/trajectories.py", "stabtools/studies/fundamental.py",
                                  "stabtools/report/simsections.py"])
def test_figure_references_match_the_papers_figures(path):
    for n, line in _figure_refs((ROOT / path).read_text(encoding="utf-8")):
        assert 1 <= n <= 9, line
        if n in TOPIC:
            assert any(w.lower() in line.lower() for w in TOPIC[n]), (n, line)


def test_energy_change_verdict_flips_with_the_sign_of_the_changes():
    # Synthetic inputs: the sentence follows the signs and quotes the extreme settings.
    from stabtools.report.verdicts import energy_change_verdict as f

    up = f({"a": 0.01, "b": 0.2}, what="X", model="m")
    assert up.startswith("X raise") and "+1.00 % (a)" in up and "+20.00 % (b)" in up
    down = f({"a": -0.01, "b": -0.2}, what="X", model="m")
    assert down.startswith("X lower") and "-20.00 % (b)" in down
    mixed = f({"a": -0.01, "b": 0.2, "c": float("nan")}, what="X", model="m")
    assert "change" in mixed and "1 of 2 settings raise it" in mixed
    assert "unchanged" in f({"a": 0.0}, what="X", model="m")
    assert "no energy figure" in f({}, what="X", model="m")


# -- re-examined claims (issue 9 item 4) and the moved perturbation (item 6) --------------------------------


def test_ordered_claim_flips():
    shown = ["a", "b", "c"]
    ok, text = V.ordered_claim([0, 1, 2], [0, 1, 2], shown, increasing=True, label="δ", measure="m")
    assert ok is True and "rises strictly with δ" in text and "δ = +1.00: b" in text
    ok, text = V.ordered_claim([0, 1, 2], [0, 2, 1], shown, increasing=True, label="δ", measure="m")
    assert ok is False and "δ = +1.00 → +2.00 gives b → c" in text
    assert V.ordered_claim([0, 1, 2], [2, 1, 0], shown, increasing=False, label="δ", measure="m")[0] is True
    # a tie is not a strict rise
    assert V.ordered_claim([0, 1], [1, 1], shown[:2], increasing=True, label="δ", measure="m")[0] is False
    # grouped by a fixed other gain: one failing group of two
    ok, text = V.ordered_claim([0, 1, 0, 1], [0, 1, 1, 0], ["w", "x", "y", "z"], increasing=True, label="δ1",
                               measure="m", other=[0, 0, 1, 1], other_label="δ2")
    assert ok is False and "fails at 1 of 2" in text and "at δ2 = +1.00" in text
    assert V.ordered_claim([0, 1], [0, float("nan")], shown[:2], increasing=True, label="δ",
                           measure="m")[0] is None
    assert V.ordered_claim([0, 1], [0, 1], shown[:2], increasing=True, label="δ1", measure="m", other=[0, 1],
                           other_label="δ2")[0] is None


def test_rank_order_text_flips():
    from stabtools.studies.claims import kendall_tau

    ok, text = V.rank_order_text(kendall_tau([1, 2, 3], [10, 20, 30]), label_a="λ2", label_b="g")
    assert ok is True and "alike" in text and "τ = +1.000" in text
    ok, text = V.rank_order_text(kendall_tau([1, 2, 3], [10, 30, 20]), label_a="λ2", label_b="g")
    assert ok is False and "1 pairs oppositely" in text and "2 concordant, 1 discordant" in text
    assert V.rank_order_text(kendall_tau([1, 1], [2, 3]), label_a="λ2", label_b="g")[0] is None


def test_perturbed_vehicle_verdict_flips():
    nan = float("nan")
    changed, text = V.perturbed_vehicle_verdict("vehicle 0, an HDV", "vehicle 4, an unattacked ACC",
                                                [0.0, 0.1], [nan, 280.0], [300.0, 250.0], horizon=1800.0,
                                                base_pr=0.5, alt_pr=0.7)
    assert changed and "changes for δ = +0.00 (none → 300 s)" in text and "move by -30 s" in text
    assert "from 0.5 % to 0.7 %" in text
    same, text = V.perturbed_vehicle_verdict("vehicle 0, an HDV", "vehicle 4, an unattacked ACC",
                                             [0.0, 0.1], [nan, 280.0], [nan, 290.0], horizon=1800.0)
    assert not same and "every δ is the same" in text and "move by +10 s" in text


def test_sweep_monotone_flips():
    ok, text = V.sweep_monotone([0, 1, 2, 3], [1, 2, 3, 4], increasing=True, label="δ", ylabel="g")
    assert ok is True and "at all 4 sweep points, from 1 (δ = 0) to 4 (δ = 3)" in text
    ok, text = V.sweep_monotone([0, 1, 2, 3, 4], [1, 3, 2, 1, 5], increasing=True, label="δ", ylabel="g")
    assert ok is False and "δ = 1 → 3 gives 3 → 1" in text  # one maximal wrong-way stretch
    assert V.sweep_monotone([0, 1, 2], [3, 2, 1], increasing=False, label="δ", ylabel="g")[0] is True
    ok, text = V.sweep_monotone([0, 1, 2], [1, float("nan"), 2], increasing=True, label="δ", ylabel="g")
    assert ok is True and "1 sweep points without a value skipped" in text
    assert V.sweep_monotone([0, 1], [1, float("nan")], increasing=True, label="δ", ylabel="g")[0] is None
