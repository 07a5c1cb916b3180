"""The report's ``[sweep]`` table and its "Parameter sweep" section (stabtools.report.sweepsection), at tiny size.

Every number checked comes from an independent computation: the sweep rows against a direct
:func:`stabtools.studies.sweep.run_sweep` call and the spec ring's own :func:`stabtools.analyze_ring`; the
verdict sentences against hand-made rows whose counts are read off by eye.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import stabtools as st
from stabtools.core.errors import SpecError
from stabtools.plotting.sweep import sweep_grid, sweep_heatmap_plot
from stabtools.report.build import build_report, plan_units
from stabtools.report.spec import load_spec
from stabtools.report.sweepsection import sweep_verdicts
from stabtools.report.writer import write_report
from stabtools.studies.sweep import run_sweep
from stabtools.studies.sweep_scenarios import check_scenarios, scenario_ring

ROOT = Path(__file__).resolve().parents[1]
CALIBRATION = ROOT / "reports" / "calibration.toml"

# A 10-vehicle ring, 60 s horizon: the whole sweep is a few thousand vehicle-steps.
TINY = """
schema = 1
[ring]
vehicles = 10
length = 350.0
acc_every = 2
[simulation]
dt = 0.2
duration = 60.0
warmup = 20.0
[analyses]
single_vehicle = false
attack_regions = false
worst_case = false
mixed_ring = false
simulations = false
ttc_table = false
fundamental_diagrams = false
prediction_vs_simulation = false
energy = false
[sweep]
axes = { delta = [0.0, 0.1], penetration = [0.2, 0.5] }
"""


def _spec(extra: str = "", text: str = TINY):
    return load_spec(text + extra)


@pytest.fixture(scope="module")
def tiny_report():
    return build_report(_spec(), jobs=1)


def test_calibration_spec_declares_a_sweep():
    spec = load_spec(CALIBRATION)
    sw = spec.sweep
    assert sw.axes == {"penetration": (0.2, 0.5, 1.0), "delta": (0.0, 0.04, 0.08, 0.11)}
    assert (sw.attack, sw.x, sw.y, sw.threshold) == ("type1", "delta", "penetration", 4.0)
    assert plan_units(spec)[-1] == ("sweep", None)
    assert load_spec(CALIBRATION, size="reduced").sweep.axes == {"penetration": (0.2, 1.0), "delta": (0.0, 0.08)}
    assert load_spec().sweep is None  # the paper spec has none: no sweep unit
    assert ("sweep", None) not in plan_units(load_spec())


def test_sweep_base_is_the_spec_ring():
    # The sweep's base scenario rebuilds the spec's ring: its linear prediction is analyze_ring of spec.ring_at().
    spec = load_spec(CALIBRATION)
    base = check_scenarios([{"delta": 0.04}], spec.sweep.base)[0]
    ring = scenario_ring(base)
    ref = spec.ring_at(spec.attack("type1"), {"delta": 0.04})
    assert ring.labels == ref.labels and ring.length == ref.length
    assert st.analyze_ring(ring).max_real_eig == pytest.approx(st.analyze_ring(ref).max_real_eig, abs=1e-12)


@pytest.mark.parametrize(("extra", "match"), [
    ("bogus = 1\n", r"^sweep\.bogus: unknown key"),
    ("threshold = 2.2\n", r"^sweep\.threshold: must be one of sweep\.thresholds"),
    ("attack = \"type2\"\n", r"^sweep\.attack: 'type2' does not use the swept gain delta"),
    ("x = \"seed\"\n", r"^sweep\.x: must be one of delta, penetration"),
    ("warmup = 60.0\n", r"^sweep\.warmup: must be < 60"),
    ("batch_size = 0\n", r"^sweep\.batch_size: must be >= 1"),
])
def test_bad_sweep_keys_are_one_line_errors(extra, match):
    with pytest.raises(SpecError, match=match) as exc:
        _spec(extra)
    assert "\n" not in str(exc.value)


def test_sweep_axis_limits_and_fields():
    with pytest.raises(SpecError, match=r"^sweep\.axes\.delta: .*10001.*max_sweep"):
        load_spec(TINY.replace("delta = [0.0, 0.1]", "delta = { start = 0.0, stop = 0.1, num = 10001 }"))
    with pytest.raises(SpecError, match=r"^sweep\.axes\.hdv\.T: lists a value twice"):
        load_spec(TINY.replace("delta = [0.0, 0.1]", "delta = [0.0, 0.1], hdv = { T = [1.0, 1.0] }"))
    with pytest.raises(SpecError, match=r"^sweep\.axes\.colour: unknown sweep field"):
        load_spec(TINY.replace("delta = [0.0, 0.1]", "colour = [1, 2]"))
    with pytest.raises(SpecError, match=r"^sweep\.axes\.acc_every\[1\]: must be an integer"):
        load_spec(TINY.replace("delta = [0.0, 0.1]", "acc_every = [2, 2.5]"))
    with pytest.raises(SpecError, match=r"^sweep\.axes: .*delta1"):  # the sweep's own domain check (δ1 > −1)
        load_spec(TINY.replace("delta = [0.0, 0.1]", "delta1 = [0.0, -1.5]"))
    custom = TINY.replace("[ring]", '[models.mine]\nexpression = "k*(s - 10 - v)"\nparams = { k = 0.5 }\n'
                                    '[ring]\nacc = "mine"')
    with pytest.raises(SpecError, match=r"^sweep: needs built-in models"):
        load_spec(custom)


def test_section_rows_files_and_figure(tiny_report, tmp_path):
    spec = _spec()
    sec = next(s for s in tiny_report.sections if s.title == "Parameter sweep")
    direct = run_sweep(dict(spec.sweep.axes), base=dict(spec.sweep.base), duration=60.0, dt=0.2, warmup=20.0,
                       v_max=30.0, energy=None, workers=0, progress=False)
    out = write_report(tiny_report, tmp_path / "rep", ("md",))
    table = json.loads((out / "data" / "sweep.json").read_text())
    assert [r["key"] for r in table["rows"]] == [r["key"] for r in direct.rows]
    for got, want in zip(table["rows"], direct.rows, strict=True):
        assert got["max_real_eig"] == want["max_real_eig"] and got["p_r_ttc4"] == want["p_r_ttc4"]
    csv_lines = (out / "data" / "sweep.csv").read_text().splitlines()
    assert len(csv_lines) == 1 + 4 and csv_lines[0].startswith("scenario,key,")
    assert (out / "figures" / "sweep.png").stat().st_size > 0
    s = tiny_report.summary["sweep"]
    assert s["scenarios"] == 4 and s["predicted_unstable"] == sum(r["stable"] is False for r in direct.rows)
    assert s["verdicts"] == sweep_verdicts(direct.rows, threshold=4.0, x="delta", y="penetration")
    assert any(s["verdicts"][0] in b.markdown for b in sec.blocks if hasattr(b, "markdown"))
    assert "Parameter sweep" in (out / "report.md").read_text()


def test_disabled_sweep_adds_no_section():
    spec = _spec()
    off = dataclasses.replace(spec, sweep=dataclasses.replace(spec.sweep, enabled=False))
    assert ("sweep", None) not in plan_units(off)


def _row(i, stable, collided=False, pr=0.0, delta=0.0, pen=0.2, eig=-0.1, error=None):
    return {"scenario": i, "stable": stable, "collided": collided, "p_r_ttc4": pr, "delta": delta,
            "penetration": pen, "max_real_eig": eig, "error": error}


def test_verdicts_flip_with_the_numbers():
    rows = [_row(0, True, eig=-0.2), _row(1, False, pr=1.5, delta=0.1, eig=0.05),
            _row(2, True, pen=0.5, eig=-0.1), _row(3, False, collided=True, delta=0.1, pen=0.5, eig=0.02)]
    v = sweep_verdicts(rows, threshold=4.0, x="delta", y="penetration")
    assert v[0].startswith("The linear prediction calls 2 of the 4 scenarios unstable")
    assert "2 show simulated risk (1 collided, 1 more" in v[0]
    assert v[1].startswith("Prediction and simulation agree on every scenario")
    assert v[2] == "The predicted max Re λ increases strictly with delta at each of the 2 values of penetration."
    # a predicted-stable ring with risk breaks the agreement
    rows[2] = _row(2, True, pen=0.5, eig=-0.1, pr=0.3)
    v = sweep_verdicts(rows, threshold=4.0, x="delta", y="penetration")
    assert v[1].startswith("Prediction and simulation agree on 3 of 4 scenarios (2 of the 2 predicted unstable "
                           "show risk, 1 of the 2 predicted stable show none)")
    # a falling max Re λ at penetration 0.5 breaks the trend there
    rows[3] = _row(3, False, collided=True, delta=0.1, pen=0.5, eig=-0.3)
    v = sweep_verdicts(rows, threshold=4.0, x="delta", y="penetration")
    assert v[2].startswith("The predicted max Re λ increases strictly with delta at 1 of the 2 values of "
                           "penetration (not at penetration = 0.5)")
    rows.append(_row(4, None, error="no equilibrium"))
    assert sweep_verdicts(rows, threshold=4.0, x="delta", y="penetration")[-1] == \
        "1 scenario(s) could not run: #4: no equilibrium."


def test_sweep_grid_takes_the_largest_value_over_other_axes():
    rows = [{"a": 1, "b": "x", "c": 0, "v": 2.0}, {"a": 1, "b": "x", "c": 1, "v": 5.0},
            {"a": 2, "b": "x", "c": 0, "v": None}, {"a": 1, "b": "y", "c": 0, "v": -1.0}]
    xs, ys, z = sweep_grid(rows, "a", "b", "v")
    assert xs == [1, 2] and ys == ["x", "y"]
    np.testing.assert_array_equal(z, [[5.0, np.nan], [-1.0, np.nan]])
    xs, ys, z = sweep_grid(rows, "a", None, "v")
    assert ys == [None] and z.tolist() == [[5.0, pytest.approx(np.nan, nan_ok=True)]]
    fig = sweep_heatmap_plot(rows, "a", "b", [("v", "v [-]")], mark="c")
    assert len(fig.axes) == 2  # the panel and its colour bar
    cells = sorted(t.get_text() for t in fig.axes[0].texts)
    assert cells == ["-1", "5 ×", "—", "—"]  # (1, x) holds a row with c = 1; (2, x) has no value
    with pytest.raises(ValueError, match="ax must hold 1 Axes"):
        sweep_heatmap_plot(rows, "a", "b", [("v", "v")], ax=list(fig.axes))
