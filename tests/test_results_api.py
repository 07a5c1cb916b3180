"""Every result a user receives has ``to_dict()`` (strict JSON), ``_repr_html_`` (a table) and ``.plot(ax=None)``.

The worst-case records are built from real solver answers where that is quick (one IPOPT solve) and directly
from field values otherwise (their methods only read fields).
"""

from __future__ import annotations

import json
import math

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

import stabtools as st  # noqa: E402
from stabtools.regions.worstcase.results import BoundaryTrace, BudgetCurve, RingAttackSolution  # noqa: E402

RESULT_TYPES = ("Linearization", "PeakGain", "RingAnalysis", "Region", "Lambda2Grid", "AttackSolution",
                "RingAttackSolution", "BoundaryTrace", "BudgetCurve", "SimulationResult", "Collision",
                "GrowthValidation", "PaperSweepValidation")

# The results _results() builds, by name: the tests are parametrized over these names at collection, and the
# results themselves are built once, by the module fixture below, on the xdist worker that runs them (not at
# import on every worker).  _results() checks that it builds exactly these.
KEYS = ("Linearization", "Linearization (RDC fails)", "PeakGain", "PeakGain (unstable poles)", "PeakGain (platoon)",
        "RingAnalysis", "Region (type1)", "Region (type2)", "Lambda2Grid (type1)", "Lambda2Grid (type2)",
        "AttackSolution", "RingAttackSolution", "BoundaryTrace", "BudgetCurve", "SimulationResult (trajectories)",
        "SimulationResult (statistics only)", "SimulationResult (collision)", "Collision", "GrowthValidation",
        "PaperSweepValidation")


def _collision_run():
    # Two vehicles with zero acceleration (law f = 0), the follower 10 m/s faster over a 5 m gap: the gap closes at
    # 10 m/s and is <= 0 at t = 0.5 s (kinematics, as tests/test_simulate.py); batched with a calm 10-vehicle ring
    # would need equal sizes, so the collision run is its own result.
    zero = st.custom_model("0*s + c", {"c": 0.0})
    ring = st.Ring((st.Vehicle(zero), st.Vehicle(zero)), 20.0)
    return st.simulate(ring, duration=2.0, initial=st.InitialCondition(speed=10.0, dip=10.0, dip_vehicle=0),
                       record_every=0.1, check_dt=False, engine="numpy")


def _results():
    acc = st.ovrv()
    lin = st.linearize(acc, 15.0)
    d1 = np.linspace(-0.3, 0.8, 12)
    d2 = np.linspace(-0.7, 0.8, 10)
    out = {
        "Linearization": lin,
        "Linearization (RDC fails)": st.linearize(st.type1(acc), 15.0, params={"delta": 0.13}),
        "PeakGain": st.peak_gain(*lin.beta),
        "PeakGain (unstable poles)": st.peak_gain(-0.05, 0.1, -0.125),
        "PeakGain (platoon)": st.platoon_peak_gain(np.array([lin.beta, (0.6, 0.9, -0.1)])),
        "RingAnalysis": st.analyze_ring(st.mixed_ring(10, 400.0, acc_every=5)),
        "Region (type1)": st.type1_region(acc, 15.0, (-0.5, 1.0)),
        "Region (type2)": st.type2_region(acc, 15.0, ((-0.3, 0.8), (-0.7, 0.8)), n_grid=41),
        "Lambda2Grid (type1)": st.attacked_lambda2_grid(acc, "type1", 15.0, delta=np.linspace(-0.5, 1.0, 50)),
        "Lambda2Grid (type2)": st.attacked_lambda2_grid(acc, "type2", 15.0, delta1=d1[None, :], delta2=d2[:, None]),
        "AttackSolution": st.worst_attack(acc, "type1", 15.0, {"delta": (-0.5, 0.5)}),
        "RingAttackSolution": RingAttackSolution(
            "type1", {"delta": 0.06}, 15.0, {"HDV": 30.0}, 0.01, 0.2, 0.011, -0.02, "optimal", True, "ok", 12,
            0.1, relaxed_value=0.012, wave_number=1),
        "BoundaryTrace": BoundaryTrace(
            "ovrv", "type2", 15.0, "lambda2", 0.0, np.linspace(-0.3, 0.8, 5),
            np.array([0.1, 0.2, math.nan, 0.3, 0.4]), np.array([True, True, False, True, True]),
            ("ok", "ok", "outside", "ok", "ok"), {"delta1": (-0.3, 0.8), "delta2": (-0.7, 0.8)}, 0.5),
        "BudgetCurve": BudgetCurve("ovrv", "type1", np.array([5.0, 10.0, 20.0]), np.array([0.1, math.nan, 0.0]),
                                   {"delta": np.array([0.1, math.nan, 0.0])}, ("optimal", "infeasible", "unstable"),
                                   "", 1.0),
    }
    calm = st.mixed_ring(10, 400.0, acc_every=5)
    out["SimulationResult (trajectories)"] = st.simulate(calm, duration=20.0, record_every=1.0, engine="numpy")
    out["SimulationResult (statistics only)"] = st.simulate(
        [calm, st.mixed_ring(10, 350.0, acc_every=5)], duration=20.0, engine="numpy")
    crash = _collision_run()
    out["SimulationResult (collision)"] = crash
    out["Collision"] = crash.collisions[0]
    growth = st.validate_growth([calm, st.mixed_ring(10, 400.0, acc_every=0)], labels=["mixed", "all-human"],
                                duration=300.0)
    out["GrowthValidation"] = growth
    out["PaperSweepValidation"] = st.PaperSweepValidation(growth, growth, None, (0.0,), ((0.0, 0.0),), growth)
    assert tuple(out) == KEYS, "KEYS must list the results _results() builds, in order"
    return out


@pytest.fixture(scope="module")
def results():
    return _results()


def test_result_types_are_exported(results):
    for name in RESULT_TYPES:
        assert name in st.__all__, name
        assert isinstance(getattr(st, name), type)
    assert {type(r).__name__ for r in results.values()} == set(RESULT_TYPES)


@pytest.mark.parametrize("key", sorted(KEYS))
def test_to_dict_is_strict_json(key, results):
    d = results[key].to_dict()
    assert isinstance(d, dict) and d
    json.loads(json.dumps(d, allow_nan=False))


def test_unstable_peak_gain_is_null_not_infinity(results):
    d = results["PeakGain (unstable poles)"].to_dict()
    assert d["hinf_norm"] is None and d["stable_poles"] is False


def test_legacy_serialisers_still_work(results):
    region = results["Region (type1)"]
    assert region.to_json() == region.to_dict()
    sol = results["AttackSolution"]
    assert json.loads(sol.to_json()) == sol.to_dict()
    ring = results["RingAnalysis"]
    assert all(ring.to_dict()[k] == v for k, v in ring.summary().items())


@pytest.mark.parametrize("key", sorted(KEYS))
def test_repr_html_is_a_table(key, results):
    text = results[key]._repr_html_()
    assert isinstance(text, str) and "<table" in text and "</table>" in text
    assert "<script" not in text


def test_repr_html_escapes_user_text():
    model = st.custom_model("k1*(s - eta - tau*v) + k2*dv", {"k1": 0.05, "k2": 0.1, "eta": 21.51, "tau": 2.5},
                            name="a<b>")
    text = st.linearize(model, 15.0)._repr_html_()
    assert "a<b>" not in text and "a&lt;b&gt;" in text


def _drawn(ax):
    return len(ax.lines) + len(ax.collections) + len(ax.patches) + len(ax.images)


PLOTTABLE = sorted(k for k in KEYS if k not in ("PeakGain (unstable poles)",))


@pytest.mark.parametrize("key", PLOTTABLE)
def test_plot_returns_axes_with_artists(key, results):
    ax = results[key].plot()
    assert isinstance(ax, Axes)
    assert _drawn(ax) > 0


@pytest.mark.parametrize("key", PLOTTABLE)
def test_plot_draws_on_the_given_axes(key, results):
    fig = Figure()
    ax = fig.add_subplot()
    assert results[key].plot(ax=ax) is ax
    assert _drawn(ax) > 0


def test_linearization_plot_is_the_python_control_response(results):
    import control as ct

    lin = results["Linearization"]
    w = np.geomspace(1e-3, 3.0, 50)
    ax = lin.plot(frequency=w)
    x, y = ax.lines[0].get_data()
    expected = ct.frequency_response(lin.transfer_function(), w).magnitude
    np.testing.assert_allclose(y, expected, rtol=1e-12)
    peak = st.peak_gain(*lin.beta)
    marker = ax.lines[1].get_data()
    assert marker[0][0] == pytest.approx(peak.frequency) and marker[1][0] == pytest.approx(peak.linf_norm)


def test_attack_solution_marks_its_point_on_a_region(results):
    sol = results["AttackSolution"]
    region = results["Region (type1)"]
    ax = sol.plot(region=region)
    xs = [x for line in ax.lines for x in np.atleast_1d(line.get_xdata())]
    assert any(x == pytest.approx(sol.delta["delta"]) for x in xs)


def test_array_valued_peak_gain_refuses_to_plot():
    with pytest.raises(ValueError, match="single peak gain"):
        st.peak_gain(np.array([0.05, 0.06]), 0.1, -0.125).plot()


def test_py_typed_ships():
    from importlib.resources import files

    assert (files("stabtools") / "py.typed").is_file()


# -- simulations ---------------------------------------------------------------------------------------------


def test_collision_to_dict_is_the_kinematic_crash(results):
    # Kinematics (see _collision_run): the 5 m gap closes at 10 m/s, first <= 0 at t = 0.5 s, vehicle 1 into 0.
    d = results["Collision"].to_dict()
    assert (d["scenario"], d["follower"], d["leader"]) == (0, 1, 0)
    assert d["time"] == pytest.approx(0.5) and d["gap"] <= 0


def test_simulation_to_dict_says_why_a_value_is_null(results):
    crash = results["SimulationResult (collision)"].to_dict()["scenarios"][0]
    assert crash["collided"] is True and crash["collision_time"] == pytest.approx(0.5)
    assert "collision_time_reason" not in crash
    calm = results["SimulationResult (trajectories)"].to_dict()["scenarios"][0]
    assert calm["collision_time"] is None and calm["collision_time_reason"] == "no collision"
    # the plain ring has no attacked vehicle, hence no follower of one: undefined, with its reason
    assert calm["risk_ratio_followers_percent_reason"]
    assert calm["classes"] == {"HDV": 8, "ACC": 2}  # mixed_ring(10, acc_every=5): vehicles 4 and 9 are ACCs


def test_simulation_to_dict_summarises_arrays_unless_asked(results):
    res = results["SimulationResult (trajectories)"]
    small = res.to_dict()
    assert "arrays" not in small
    assert small["shapes"]["speed"] == list(res.speed.shape)
    assert small["shapes"]["acceleration"] == [1, res.times.size, 10]
    stats_only = results["SimulationResult (statistics only)"].to_dict()
    assert stats_only["shapes"]["position"] is None and len(stats_only["scenarios"]) == 2
    full = res.to_dict(arrays=True)
    json.loads(json.dumps(full, allow_nan=False))
    np.testing.assert_array_equal(np.array(full["arrays"]["speed"]), res.speed)
    np.testing.assert_array_equal(np.array(full["arrays"]["times"]), res.times)
    assert full["arrays"]["labels"] == [list(res.rings[0].labels)]
    assert "times" not in results["SimulationResult (statistics only)"].to_dict(arrays=True)["arrays"]


def test_simulation_plot_views(results):
    res = results["SimulationResult (trajectories)"]
    ax = res.plot()  # trajectories recorded: the speed-coloured space-time image
    assert ax.get_ylabel() == "position on the ring [m]" and ax.get_ylim() == (0.0, 400.0)
    assert len(ax.images) == 1
    ax = res.plot(view="trajectories")  # one line per vehicle (the 10 of the ring), no image
    assert len(ax.images) == 0 and sum(len(line.get_xdata()) > 1 for line in ax.lines) == 10
    ax = res.plot(view="speed-std")
    np.testing.assert_array_equal(ax.lines[0].get_ydata(), res.stats.speed_std[0])
    only = results["SimulationResult (statistics only)"]
    ax = only.plot(scenario=1)  # no trajectories: "auto" draws the speed std of the chosen scenario
    np.testing.assert_array_equal(ax.lines[0].get_ydata(), only.stats.speed_std[1])
    with pytest.raises(st.ParameterError, match="'view'"):
        res.plot(view="spacetime")
    with pytest.raises(st.ParameterError, match="'view'.*record_every"):
        only.plot(view="space-time")
    with pytest.raises(st.ParameterError, match="'scenario'"):
        only.plot(scenario=2)


def test_collision_plot_marks_the_crash(results):
    crash = results["SimulationResult (collision)"]
    col = results["Collision"]
    ax = col.plot()
    assert ax.lines[0].get_xdata()[0] == pytest.approx(0.5) and ax.lines[0].get_ydata()[0] == 1
    ax = col.plot(result=crash)  # the run's space-time diagram with the black cross at the crash time
    crosses = [line for line in ax.lines if line.get_marker() == "x" and len(line.get_xdata())]
    assert [float(line.get_xdata()[0]) for line in crosses] == [pytest.approx(0.5)]
