"""The examples run at small size and agree with the library; result objects render readably in notebooks.

Issue 5, items 5 (examples a researcher would copy) and 6 (notebook friendliness).  Each example is imported
by path and its ``main(["--small", "--out", DIR])`` run once per module (with ``show()`` forbidden); the tests
then check the figures it wrote and that the numbers it returns agree with an independent computation: a hand
derivation, a closed form of :mod:`stabtools.linear.closedforms`, or a second method of the library (casadi
vs. the brentq-refined regions, recorded accelerations vs. the documented attack draw).
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import stabtools as st
from stabtools.linear import closedforms as cf
from stabtools.linear.ring import ATTACKED
from stabtools.regions import sets as regions
from stabtools.regions import worstcase

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
PNG = b"\x89PNG\r\n\x1a\n"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"stabtools_example_{name}", EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _forbid_show(*args, **kwargs):
    raise AssertionError("an example called show()")


def _run(name: str, tmp_path_factory, extra=()):
    module = _load(name)
    out = tmp_path_factory.mktemp(name)
    buf = io.StringIO()
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(buf):
        mp.setattr(plt, "show", _forbid_show)
        mp.setattr(Figure, "show", _forbid_show)
        result = module.main(["--small", "--out", str(out), *extra])
    plt.close("all")
    return module, result, buf.getvalue(), out


def _check_figures(result: dict, out: Path, names: set[str]) -> None:
    assert set(result["figures"]) == names
    for path in map(Path, result["figures"].values()):
        assert path.parent == out and path.is_file()
        assert path.read_bytes()[:8] == PNG and path.stat().st_size > 5000  # a drawn PNG, not an empty one


def _lambda2(b1, b2, b3):
    # eq. 3.2 written out by hand (Wilson & Ward 2011)
    return b1 / b3**3 * (b3**2 / 2 - b2 * b3 - b1)


# ==================================================================================================
# examples/custom_acc_model.py
# ==================================================================================================


@pytest.fixture(scope="module")
def custom(tmp_path_factory):
    return _run("custom_acc_model", tmp_path_factory)


def _cth_type1_lambda2(delta, speed, p):
    # Hand derivation for f = k1 e tanh(x/e) + k2 dv + δ v with x = s − s0 − h v (e = e_max): the equilibrium
    # has tanh(x/e) = −δ v/(k1 e), so sech² = 1 − (δ v/(k1 e))² and β = (k1 sech², k2, −k1 h sech² + δ).
    sech2 = 1.0 - (delta * speed / (p["k1"] * p["e_max"])) ** 2
    return _lambda2(p["k1"] * sech2, p["k2"], -p["k1"] * p["h"] * sech2 + delta)


def test_custom_figures_and_summary(custom):
    module, result, text, out = custom
    _check_figures(result, out, {"bode", "ring_eigenvalues", "type1_lambda2", "type2_heatmap"})
    assert "Custom ACC 'cth_sat'" in text and "Mixed ring" in text and "stealthiest" in text
    assert result["expression"] == module.EXPRESSION


def test_custom_linearization_matches_library_and_hand_derivation(custom):
    module, result, _, _ = custom
    acc, p = module.cth_acc(), module.PARAMS
    # unattacked: zero gap error at equilibrium, tanh' = 1, β = (k1, k2, −k1 h): λ2 = −5/27 for these gains
    hand = _lambda2(p["k1"], p["k2"], -p["k1"] * p["h"])
    assert hand == pytest.approx(-5 / 27, rel=1e-12)
    assert len(result["linearization"]) >= 3
    for row in result["linearization"]:
        lin = st.linearize(acc, row["speed"])
        assert row["lambda2"] == lin.lambda2
        assert row["lambda2"] == pytest.approx(hand, rel=1e-12)
        assert row["gap"] == pytest.approx(p["s0"] + p["h"] * row["speed"], rel=1e-12)  # s_e = s0 + h v
        assert row["hinf_norm"] == pytest.approx(1.0)  # K < 0: the peak is the static gain |G(0)| = 1
        delta = module.TYPE1_EXAMPLE["delta"]
        assert row["lambda2_type1"] == pytest.approx(_cth_type1_lambda2(delta, row["speed"], p), rel=1e-9)


def test_custom_ring_verdicts_match_analyze_ring(custom):
    module, result, _, _ = custom
    acc = module.cth_acc()
    for row in result["ring"]:
        kw = {} if row["attack"] == "none" else {"attack": "type1", "attack_params": module.TYPE1_EXAMPLE}
        an = st.analyze_ring(st.mixed_ring(40, row["length"], acc_every=5, acc=acc, **kw))
        assert row["max_real_eig"] == pytest.approx(an.max_real_eig, rel=1e-9, abs=1e-12)
        assert row["stable"] == an.stable
    # the point of the section: an ACC whose own λ2 > 0 in a ring that is stable as a whole
    assert any(r["acc_lambda2"] > 0 and r["stable"] for r in result["ring"])


def test_custom_type1_stealthiest_is_region_edge(custom):
    module, result, _, _ = custom
    t1 = result["type1"]
    lo = t1["intervals"][0][0]
    # two methods agree: casadi's stealthiest destabilising δ and the brentq-refined region edge
    assert t1["stealthiest"]["delta"]["delta"] == pytest.approx(lo, abs=1e-7)
    # and both are the zero of the hand-derived attacked λ2 at the example speed
    from scipy.optimize import brentq

    root = brentq(lambda d: _cth_type1_lambda2(d, result["speed"], module.PARAMS), 0.0, 0.06, xtol=1e-14)
    assert lo == pytest.approx(root, abs=1e-10)
    assert t1["worst"]["delta"]["delta"] == pytest.approx(module.TYPE1_BOUNDS["delta"][1])
    assert t1["worst_hinf"]["hinf_norm"] > 1.0  # destabilising: the peak gain exceeds 1


def test_custom_type2_worst_matches_linearize(custom):
    module, result, _, _ = custom
    w = result["type2"]["worst"]
    assert w["delta"] == pytest.approx({"delta1": 0.5, "delta2": -0.5}, abs=1e-7)  # box corner (eq. 4.6)
    p = module.PARAMS
    # hand: Type II on a zero-error equilibrium gives β = (k1(1+δ1), k2(1+δ2), −k1 h)
    assert w["lambda2"] == pytest.approx(_lambda2(p["k1"] * 1.5, p["k2"] * 0.5, -p["k1"] * p["h"]), rel=1e-9)
    lin = st.linearize(st.type2(module.cth_acc()), result["speed"], params=w["delta"])
    assert w["lambda2"] == pytest.approx(lin.lambda2, rel=1e-9)
    s = result["type2"]["stealthiest"]
    assert s["lambda2"] == pytest.approx(0.0, abs=1e-8)
    assert st.linearize(st.type2(module.cth_acc()), result["speed"], params=s["delta"]).lambda2 == \
        pytest.approx(0.0, abs=1e-8)


# ==================================================================================================
# examples/attack_regions.py
# ==================================================================================================


@pytest.fixture(scope="module")
def attack(tmp_path_factory):
    return _run("attack_regions", tmp_path_factory)


def test_regions_figures_and_summary(attack):
    _, result, text, out = attack
    _check_figures(result, out, {"fig3_type1", "fig4_type2", "idm_type2", "idm_type1_speed", "budget"})
    assert "OVRV (Table 1)" in text and "IDM as an ACC" in text and "Minimal budget" in text


def test_regions_ovrv_type1_matches_closed_form(attack):
    _, result, _, _ = attack
    t1 = result["ovrv_type1"]
    k1, k2, tau = 0.05, 0.10, 2.5  # Table 1
    # eq. 3.8: the zeros τk1 + k2 ∓ √(k2² + 2k1); eq. 3.6: the RDC break τk1
    zeros = [tau * k1 + k2 - math.sqrt(k2**2 + 2 * k1), tau * k1 + k2 + math.sqrt(k2**2 + 2 * k1)]
    assert t1["roots"] == pytest.approx(zeros, abs=1e-12)
    assert t1["rdc_breaks"] == pytest.approx([tau * k1], abs=1e-12)
    assert t1["omega"] == [pytest.approx(t1["omega_closed_form"], abs=1e-12)]


def test_regions_ovrv_type2_worst_stealthiest_and_trace(attack):
    module, result, _, _ = attack
    t2 = result["ovrv_type2"]
    assert t2["worst"]["delta"] == pytest.approx({"delta1": 1.0, "delta2": -0.9}, abs=1e-7)
    assert t2["worst"]["lambda2"] == pytest.approx(cf.lambda2_type2(1.0, -0.9), rel=1e-9)  # eq. 4.5
    s = t2["stealthiest"]
    assert s["target"] == pytest.approx(2 * 0.76)  # twice eq. 3.17's λ2 = 19/25
    # the constraint λ̂2 >= target is active at the stealthiest point (closed form eq. 4.5)
    lam = cf.lambda2_type2(s["delta"]["delta1"], s["delta"]["delta2"])
    assert lam == pytest.approx(s["target"], abs=1e-7)
    assert t2["trace_points"] >= 5
    assert t2["trace_max_deviation"] < 1e-8 and t2["trace_theta_max_deviation"] < 1e-8


def test_regions_budget_matches_closed_forms(attack):
    module, result, _, _ = attack
    k1, k2, tau = 0.05, module.STABLE_OVRV["k2"], 2.5
    b = result["budget"]
    # eq. 3.8: δ* = τk1 + k2 − √(k2² + 2k1) at every speed
    np.testing.assert_allclose(b["ovrv_type1"], tau * k1 + k2 - math.sqrt(k2**2 + 2 * k1), atol=1e-8)
    # eq. 4.5 with |δj| <= z: best at δ1 = z, δ2 = −z, so z* = ((τk1)²/2 + τk1k2 − k1)/(k1 + τk1k2)
    z = ((tau * k1) ** 2 / 2 + tau * k1 * k2 - k1) / (k1 + tau * k1 * k2)
    np.testing.assert_allclose(b["ovrv_type2"], z, atol=1e-8)


def test_regions_idm_budget_is_distance_to_region(attack):
    _, result, _, _ = attack
    idm = result["idm"]
    statuses = set()
    rows = zip(idm["speeds"], idm["lambda2"], idm["type1_intervals"], idm["budget_type1"],
               idm["budget_status_type1"], strict=True)
    for v, lam, intervals, budget, status in rows:
        assert lam == st.linearize(st.idm(), v).lambda2
        statuses.add(status)
        if lam > 0:
            assert status == "unstable" and budget == 0.0
        elif not intervals:
            assert status == "infeasible" and np.isnan(budget)
        else:
            # two methods: casadi's budget vs the distance from 0 to the brentq-refined region
            dist = min(0.0 if a <= 0 <= b else min(abs(a), abs(b)) for a, b in intervals)
            assert budget == pytest.approx(dist, abs=1e-6)
    assert statuses == {"optimal", "unstable", "infeasible"}  # the small speeds cover all three outcomes
    assert idm["type2"]["trace_max_abs_lambda2"] < 1e-8  # casadi trace lies on λ̂2 = 0
    w = idm["type2"]["worst"]
    lin = st.linearize(st.type2(st.idm()), 20.0, params=w["delta"])
    assert w["lambda2"] == pytest.approx(lin.lambda2, rel=1e-8)


# ==================================================================================================
# examples/unstructured_attack_ring.py
# ==================================================================================================


@pytest.fixture(scope="module")
def unstructured(tmp_path_factory):
    return _run("unstructured_attack_ring", tmp_path_factory)


def test_unstructured_figures_and_summary(unstructured):
    _, result, text, out = unstructured
    _check_figures(result, out, {"space_time_attacked", "space_time_unattacked", "speed_std"})
    assert "Ratio of dangerous cases" in text and "Oscillation growth rate" in text
    res = result["result"]
    assert res.n_vehicles == 40 and res.rings[0].length == 1400.0  # §5.1
    assert res.rings[0].labels.count(ATTACKED) == 4  # half of the 8 ACCs


def test_unstructured_gains_match_recorded_accelerations(unstructured):
    module, result, _, _ = unstructured
    res, sch = result["result"], result["schedule"]
    gains = module.drawn_gains(sch, res.n_vehicles, int(math.ceil(result["duration"] / sch.hold)))
    assert np.all((gains >= sch.lo) & (gains <= sch.hi))
    ovrv = st.ovrv()
    att = [i for i, lab in enumerate(res.rings[0].labels) if lab == ATTACKED]
    end = res.collision_time[0] if res.collided[0] else np.inf
    rows = np.flatnonzero(res.times < min(end, result["duration"]))
    checked = 0
    for j in rows[::7]:
        k = int(np.floor(res.times[j] / sch.hold + 1e-9))
        for i in att:
            v, s = res.speed[0, j, i], res.gap[0, j, i]
            dv = res.speed[0, j, i - 1] - v
            # recorded a = f_OVRV(s, dv, v) + δ v (eq. 2.8): recover δ and compare with the documented draw
            delta = (res.acceleration[0, j, i] - ovrv.accel(s, dv, v)) / v
            assert delta == pytest.approx(gains[k, i], abs=1e-9)
            checked += 1
    assert checked > 50


def test_unstructured_risk_ratios_and_growth(unstructured):
    module, result, _, _ = unstructured
    pr = np.asarray(result["risk_ratio"])
    assert pr.shape == (2, 6) and result["ttc_thresholds"] == [1.5, 2.0, 2.5, 3.0, 3.5, 4.0]  # Table 2
    assert np.all((pr >= 0) & (pr <= 100)) and np.all(np.diff(pr, axis=1) >= 0)  # nested events
    g = result["growth"]
    frozen = g["attacked"]["frozen"]
    for d, sigma in frozen.items():
        ring = st.mixed_ring(40, 1400.0, attack="type1", attack_params={"delta": d})
        assert sigma == pytest.approx(st.analyze_ring(ring).max_real_eig, rel=1e-9)
    lo, hi = min(frozen), max(frozen)
    assert frozen[lo] <= g["attacked"]["quasi_static"] <= frozen[hi]  # σ increases with every δ_i
    # linear theory checks the method: the unattacked ring grows at its eigenvalue's rate (within 15 %)
    assert g["unattacked"]["observed"] == pytest.approx(g["unattacked"]["predicted"], rel=0.15)
    # the switching attack also forces the ring; its fitted rate stays of the predicted order
    assert 0.5 < g["attacked"]["observed"] / g["attacked"]["quasi_static"] < 1.5


@pytest.mark.slow  # the example's second run (the `unstructured` fixture runs its main()); CI runs it with -m slow
def test_unstructured_runs_as_a_script(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / "unstructured_attack_ring.py"), "--small", "--duration", "120",
         "--out", str(tmp_path)], capture_output=True, text=True, env=env, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr
    assert "Oscillation growth rate" in proc.stdout
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["space_time_attacked.png", "space_time_unattacked.png", "speed_std.png"]


def test_example_bad_option_is_one_line_error(capsys):
    module = _load("unstructured_attack_ring")
    with pytest.raises(st.ParameterError, match="'hi' parameter must be >= lo"):
        module.main(["--lo", "0.1", "--hi", "0.0", "--small"])


def test_readme_lists_every_example():
    text = (EXAMPLES / "README.md").read_text(encoding="utf-8")
    for path in EXAMPLES.glob("*.py"):
        assert f"examples/{path.name}" in text


# ==================================================================================================
# Notebook friendliness (issue 5, item 6): readable _repr_markdown_ / _repr_html_
# ==================================================================================================


def _rich(obj) -> str:
    for name in ("_repr_markdown_", "_repr_html_"):
        method = getattr(type(obj), name, None)
        if method is not None:
            text = method(obj)
            assert isinstance(text, str) and text.strip()
            assert " object at 0x" not in text and not text.startswith(type(obj).__name__ + "(")
            return text
    raise AssertionError(
        f"{type(obj).__name__} has neither _repr_markdown_ nor _repr_html_ (issue 5, item 6)")


def _shows(text: str, x: float) -> bool:
    """``x`` appears in ``text`` in one of the usual short formats (ASCII or Unicode minus)."""
    text = text.replace("\u2212", "-")
    return any(format(x, f) in text for f in (".3g", ".4g", ".5g", ".6g", ".3f", ".4f"))


def test_repr_linearization():
    lin = st.linearize(st.ovrv(), 15.0)
    text = _rich(lin)
    assert "ovrv" in text and _shows(text, lin.lambda2)  # λ2 = 0.76 (eq. 3.17)
    assert _shows(text, lin.gap)  # 21.51 + 2.5 · 15 = 59.01 m


def test_repr_ring_analysis():
    an = st.analyze_ring(st.mixed_ring())
    text = _rich(an)
    assert "40" in text and _shows(text, an.max_real_eig)
    assert ("unstable" if not an.stable else "stable") in text


def test_repr_region():
    r = regions.type1_region(st.ovrv(), 15.0, (-0.5, 1.0), n_grid=401)
    text = _rich(r)
    assert "type1" in text and _shows(text, r.intervals[0][0])  # δ* = −0.1067 (eq. 3.8)


def test_repr_attack_solution():
    sol = worstcase.worst_attack(st.ovrv(), "type2", 15.0, {"delta1": (-0.9, 1.0), "delta2": (-0.9, 1.0)})
    text = _rich(sol)
    assert "type2" in text and "ovrv" in text
    assert _shows(text, sol.lambda2) and _shows(text, sol.delta["delta2"])


def test_repr_simulation_result():
    from stabtools.sim.api import InitialCondition, simulate

    res = simulate(st.mixed_ring(10, 350.0, acc_every=5), duration=20.0, initial=InitialCondition(dip=0.5))
    text = _rich(res)
    assert "10" in text and _shows(text, res.duration)


def test_repr_scenario():
    from stabtools.report.spec import load_spec

    sc = load_spec()
    text = _rich(sc)
    assert sc.size in text and str(sc.ring.vehicles) in text


def test_repr_report():
    from stabtools.report import Report, Section, Table, Text

    rep = Report("Example report", (Section("Numbers", (Text("Some *text*."),
                                                        Table("t", ("x [m]",), ((1.25,),)))),))
    text = _rich(rep)
    assert "Example report" in text and "1.25" in text


def test_build_report_example(tmp_path, monkeypatch):
    mod = _load("build_report")
    # built in this process (report.jobs = 1): the claims below do not depend on the worker count, and a report
    # worker process beside the xdist workers only repeats imports (the jobs split: tests/test_report_build.py)
    assert "\n[report]\n" in mod.SPEC
    monkeypatch.setattr(mod, "SPEC", mod.SPEC.replace("\n[report]\n", "\n[report]\njobs = 1\n", 1))
    out = mod.main(["--small", "--out", str(tmp_path / "rep")])
    assert out["spec"].report.jobs == 1
    root = Path(out["out"])
    assert (root / "report.md").exists() and (root / "report.html").exists()
    assert list((root / "figures").glob("*.png"))
    # the printed numbers come from the library: ACC lambda2 equals linearize() at the reported speed
    from stabtools.linear.linearization import linearize

    acc = out["summary"]["single_vehicle"]["acc"]
    assert acc["lambda2"] == pytest.approx(linearize(out["spec"].model("acc"), acc["speed"]).lambda2, rel=1e-12)
