"""Tests of the paper's experiments (stabtools.studies.experiments): shapes, flags, Table 2, §5.2–5.3 claims.

Fast tests use a quarter-size ring (10 vehicles on 350 m: same 30 m gaps and layout as §5.1) and short
horizons; the paper-size checks are ``@pytest.mark.slow``.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stabtools import studies as ex
from stabtools.core.errors import ParameterError, StabilityWarning
from stabtools.sim.api import InitialCondition

SMALL = {"n_vehicles": 10, "length": 350.0}  # (350 − 10·5)/10 = 30 m gaps, as §5.1


@pytest.fixture(autouse=True)
def _quiet_dt_check():
    # The Euler dt check warns about near-neutral modes of long rings; not what these tests are about.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StabilityWarning)
        yield


# -- constants ----------------------------------------------------------------------------------------------


def test_table2_constant_matches_the_paper():
    # Transcribed from Table 2 of the paper (p_r in %, thresholds 1.5 … 4.0 s).
    assert ex.PAPER_TABLE2_DELTAS == (0.0, 0.02, 0.04, 0.06, 0.08, 0.10, 0.12)
    for d in (0.0, 0.02, 0.04):
        assert ex.PAPER_TABLE2[d] == (0, 0, 0, 0, 0, 0)
    assert ex.PAPER_TABLE2[0.06] == (0, 0, 0, 0, 0, 0.01)
    assert ex.PAPER_TABLE2[0.08] == (0.03, 0.04, 0.04, 0.05, 0.05, 0.06)
    assert ex.PAPER_TABLE2[0.10] == (0.05, 0.60, 0.80, 1.00, 2.00, 2.00)
    assert ex.PAPER_TABLE2[0.12] == (0.09, 1.00, 1.00, 2.00, 3.00, 4.00)
    # §5.2.1 text: "p_r … increase to 0.09 % and 4 % for a TTC threshold of 1.5 s and 4 s" at δ = 0.12.
    assert ex.PAPER_TABLE2[0.12][0] == 0.09 and ex.PAPER_TABLE2[0.12][-1] == 4.0


def test_paper_sweeps_and_layout():
    # §5.1 and Figs 6-9 / Table 2 of the paper.
    assert ex.TYPE1_FIG5_DELTAS == (-0.10, 0.0, 0.06, 0.10)
    np.testing.assert_allclose(ex.TYPE1_TABLE2_DELTAS, np.arange(0, 0.1201, 0.02), atol=1e-12)
    np.testing.assert_allclose(ex.TYPE1_FIG6_DELTAS, np.arange(-0.10, 0.0201, 0.02), atol=1e-12)
    assert len(ex.TYPE2_PAIRS) == 20 and ex.TYPE2_PAIRS[7] == (0.0, 0.0)  # Fig. 8(h): no attack
    ring = ex.paper_ring("type1", {"delta": 0.1})
    assert ring.size == 40 and ring.length == 1400.0
    assert ring.free_length / ring.size == pytest.approx(30.0)  # 30 m initial gaps
    assert ring.labels.count("ACC") + ring.labels.count("attacked ACC") == 8  # 20 % ACCs
    assert ring.labels.count("attacked ACC") == 4  # half of them attacked


# -- trajectories --------------------------------------------------------------------------------------------


def test_type1_trajectories_shapes_and_flags():
    out = ex.type1_trajectories((-0.1, 0.0, 0.1), duration=60.0, warmup=10.0, layout=SMALL, record_every=2.0)
    res = out.result
    assert res.batch == 3 and res.position.shape == (3, 31, 10)  # one batch, decimated every 2 s
    assert out.labels == ("δ = -0.10", "δ = +0.00", "δ = +0.10")
    assert out.collided.shape == out.collision_time.shape == out.max_speed_std.shape == (3,)
    assert len(out.collisions) == 3
    assert all(np.isnan(out.collision_time[k]) != out.collided[k] for k in range(3))
    np.testing.assert_array_equal(out.min_gap > 0, ~out.collided)
    js = json.loads(json.dumps(out.to_json()))
    assert js["settings"]["dt"] == 0.1 and js["settings"]["initial"]["dip"] == 1.0
    assert [r["gains"]["delta"] for r in js["settings_rows"]] == [-0.1, 0.0, 0.1]


def test_type2_trajectories_default_pairs_are_one_batch():
    out = ex.type2_trajectories(duration=5.0, warmup=0.0, layout=SMALL, record_every=1.0)
    assert out.result.batch == 20 and len(out.gains) == 20
    assert out.gains[7] == {"delta1": 0.0, "delta2": 0.0}
    assert out.result.rings[0].vehicles[4].params["delta1"] == -0.3  # first ACC is attacked


def test_collision_flag_and_vehicles_reported():
    # The quarter-size ring at δ = 0.10 collides within 400 s (as the paper's ring, Fig. 6d); the record
    # names a follower and its leader with gap ≤ 0, and the frozen state shows that gap.
    out = ex.type1_trajectories((0.1,), duration=400.0, layout=SMALL, record_every=5.0)
    assert out.collided[0] and len(out.collisions[0]) >= 1
    assert out.min_gap[0] <= 0 and out.result.gap[0, -1].min() <= 0
    for c in out.collisions[0]:
        assert c.leader == (c.follower - 1) % 10 and c.gap <= 0
    js = out.to_json()["settings_rows"][0]
    assert js["collided"] == bool(out.collided[0])
    assert all("follower_class" in c for c in js["collisions"])


def test_bad_arguments():
    with pytest.raises(ParameterError, match="unknown scheme"):
        ex.type1_trajectories(duration=1.0, scheme="rk4")
    with pytest.raises(ParameterError, match="'warmup' parameter must be <= duration"):
        ex.type1_trajectories(duration=10.0)
    with pytest.raises(ParameterError, match="'pairs' parameter"):
        ex.type2_trajectories(pairs=[(0.1, 0.2, 0.3)], duration=1.0)
    with pytest.raises(ParameterError, match="unknown samples"):
        ex.ttc_table(samples="leaders", duration=1.0)
    with pytest.raises(ParameterError, match="'warmup' parameter"):
        ex.type1_fundamental_diagrams(lengths=[350.0], duration=10.0, warmup=10.0, layout=SMALL)


# -- Table 2 ------------------------------------------------------------------------------------------------


def test_ttc_table_shapes_and_paper_side_by_side():
    tab = ex.ttc_table(duration=120.0, warmup=20.0, layout=SMALL)
    assert tab.risk_ratio.shape == tab.paper.shape == (7, 6)
    np.testing.assert_array_equal(tab.paper[-1], ex.PAPER_TABLE2[0.12])
    assert np.all((tab.risk_ratio[~tab.collided] >= 0) & (tab.risk_ratio[~tab.collided] <= 100))
    # samples "all": every vehicle at every state in [warmup, duration] of a non-collided run
    assert np.all(tab.n_samples[~tab.collided] == 10 * (1200 - 200 + 1))
    js = json.loads(json.dumps(tab.to_json()))
    assert js["paper_percent"][3][-1] == 0.01


def test_ttc_followers_counts_fewer_samples():
    # 10 vehicles: 2 ACCs, 1 attacked -> exactly one follower of an attacked vehicle (layout §5.1).
    tab = ex.ttc_table((0.0, 0.05), samples="followers", duration=50.0, warmup=10.0, layout=SMALL)
    assert np.all(tab.n_samples == 1 * (500 - 100 + 1))


@given(st.lists(st.floats(0.2, 8.0), min_size=2, max_size=5, unique=True))
@settings(max_examples=8, deadline=None)
def test_risk_ratio_non_decreasing_in_threshold(thresholds):
    # Identity: {TTC < T1} ⊆ {TTC < T2} for T1 < T2, so p_r is non-decreasing in the threshold.
    thr = sorted(thresholds)
    tab = ex.ttc_table((0.0, 0.12), thresholds=thr, duration=60.0, warmup=0.0, layout=SMALL,
                       initial=InitialCondition(dip=3.0))
    rr = tab.risk_ratio[~tab.collided]
    assert np.all(np.diff(rr, axis=1) >= 0)
    assert np.all(np.isnan(tab.paper))  # no paper values at non-Table-2 thresholds


# -- fundamental diagrams ------------------------------------------------------------------------------------


def test_fd_shapes_one_batch_and_jammed_start():
    # 10 vehicles: standstill gaps 8·2 m (IDM s0) + 2·21.51 m (OVRV η) = 59.02 m, so L ≤ 50 + 59 = 109 m is
    # jammed (no positive-speed equilibrium) and starts at standstill.
    fd = ex.type1_fundamental_diagrams((-0.1, 0.0), lengths=[100.0, 350.0, 700.0], duration=60.0, warmup=20.0,
                                       layout=SMALL)
    assert fd.diagram.flow.shape == (2, 3) and fd.capacity.shape == (2,)
    np.testing.assert_array_equal(fd.jammed_by_setting, [[True, False, False]] * 2)
    np.testing.assert_array_equal(fd.dip_applied[:, 0], 0.0)
    np.testing.assert_allclose(fd.diagram.density, 10 / np.array([100.0, 350.0, 700.0]) * 1000)
    # q = ρ v̄ in veh/h (§5.2.2)
    np.testing.assert_allclose(fd.diagram.flow, fd.diagram.density * fd.diagram.mean_speed * 3.6)
    assert np.all(fd.capacity == np.nanmax(np.where(fd.diagram.collided, np.nan, fd.diagram.flow), axis=1))
    assert fd.diagram.flow[0, 0] == pytest.approx(0.0, abs=1e-9)  # jammed ring stays at standstill
    json.dumps(fd.to_json())


def test_type2_fd_default_pairs():
    fd = ex.type2_fundamental_diagrams(lengths=[350.0, 700.0], duration=30.0, warmup=10.0, layout=SMALL)
    assert fd.diagram.flow.shape == (20, 2) and len(fd.labels) == 20


# -- sensitivity --------------------------------------------------------------------------------------------


def test_sensitivity_structure_and_reference():
    sens = ex.sensitivity((0.0, 0.1), (0.0, 0.1), horizons=((40.0, 10.0), (80.0, 20.0)), dts=(0.1, 0.05),
                          reference=(80.0, 0.1, "euler"), layout=SMALL)
    assert len(sens.cases) == 8 and sens.cases[sens.reference] == {"duration": 80.0, "warmup": 20.0,
                                                                    "dt": 0.1, "scheme": "euler",
                                                                    "perturbed_vehicle": 0}
    assert sens.collision_time.shape == (8, 2) and sens.risk_ratio.shape == (8, 2, 6)
    ref = sens.risk_ratio_shift[sens.reference]
    assert np.all((ref == 0) | np.isnan(ref))
    js = json.loads(json.dumps(sens.to_json()))
    assert len(js["max_abs_shift"]["risk_ratio_points"]) == 2
    with pytest.raises(ParameterError, match="'reference' parameter"):
        ex.sensitivity((0.0,), (0.0,), horizons=((10.0, 0.0),), dts=(0.1,), schemes=("euler",), layout=SMALL)


def test_alternative_vehicles_one_per_other_class():
    # The §5.1 layout: ACCs every 5th vehicle (4, 9, …), every 2nd ACC attacked (read from the ring itself).
    ring = ex.paper_ring("type1", {"delta": 0.0}, layout=SMALL)
    acc = [i for i, lab in enumerate(ring.labels) if lab != "HDV"]
    att = [i for i, lab in enumerate(ring.labels) if lab == "attacked ACC"]
    alt = ex.alternative_vehicles(0, acc, att, 10)
    assert len(alt) == 2 and {ring.labels[i] for i in alt} == {"ACC", "attacked ACC"}
    assert all(i == min(j for j in range(10) if ring.labels[j] == ring.labels[i]) for i in alt)  # first of each
    # from an ACC, the alternatives are the next HDV and the next attacked ACC
    back = ex.alternative_vehicles(alt[0], acc, att, 10)
    assert {ring.labels[i] for i in back} == {"HDV", ring.labels[alt[1]]}
    with pytest.raises(ParameterError, match="'vehicle' parameter"):
        ex.alternative_vehicles(10, acc, att, 10)


def test_sensitivity_moves_the_perturbation():
    ic = InitialCondition(kind="uniform", dip=1.0, dip_vehicle=0)
    sens = ex.sensitivity((0.0, 0.1), (0.0,), horizons=((40.0, 10.0),), dts=(0.1,), schemes=("euler",),
                          reference=(40.0, 0.1, "euler"), layout=SMALL, initial=ic, perturbed_vehicles=(4,))
    assert [c["perturbed_vehicle"] for c in sens.cases] == [0, 4] and sens.reference == 0
    assert sens.vehicle_pairs() == [(0, 1)]
    # an independent run with the dip on vehicle 4 gives the moved case's numbers
    from stabtools.sim.api import simulate

    rings = [ex.paper_ring("type1", {"delta": d}, layout=SMALL) for d in (0.0, 0.1)]
    alone = simulate(rings, duration=40.0, dt=0.1, initial=InitialCondition(kind="uniform", dip=1.0,
                                                                            dip_vehicle=4),
                     warmup=10.0, stats_every=None, check_dt=False)
    np.testing.assert_array_equal(sens.risk_ratio[1], alone.risk_ratio()[:1])
    np.testing.assert_array_equal(sens.collision_time[1], alone.collision_time)
    assert json.loads(json.dumps(sens.to_json()))["vehicle_pairs"] == [[0, 1]]
    with pytest.raises(ParameterError, match="'perturbed_vehicles' parameter"):
        ex.sensitivity((0.0,), (0.0,), horizons=((40.0, 10.0),), dts=(0.1,), schemes=("euler",),
                       reference=(40.0, 0.1, "euler"), layout=SMALL, initial=ic, perturbed_vehicles=(10,))
    with pytest.raises(ParameterError, match="'perturbed_vehicles' parameter needs"):
        ex.sensitivity((0.0,), (0.0,), horizons=((40.0, 10.0),), dts=(0.1,), schemes=("euler",),
                       reference=(40.0, 0.1, "euler"), layout=SMALL, initial=InitialCondition(kind="uniform"),
                       perturbed_vehicles=(4,))


# -- paper size (slow) ---------------------------------------------------------------------------------------


@pytest.mark.slow
def test_fig6_collision_at_delta_0_10_paper_size():
    # Paper §5.2.1 / Fig. 6: "increasing δ to 0.10 leads to rear-end collisions"; δ = 0 (Fig. 6b) and
    # δ = −0.10 (Fig. 6a) show none.
    out = ex.type1_trajectories(duration=300.0)
    collided = dict(zip(ex.TYPE1_FIG5_DELTAS, out.collided, strict=True))
    assert collided[0.10] and not collided[0.0] and not collided[-0.10]
    # Over our 1800 s horizon the unattacked ring collides too (documented paper-vs-ours difference), but
    # later than the attacked ones and δ = −0.10 never: collisions come earlier as δ grows.
    full = ex.type1_trajectories(record_every=10.0)
    t = dict(zip(ex.TYPE1_FIG5_DELTAS, full.collision_time, strict=True))
    assert full.collided[-1] and not full.collided[0]
    assert t[0.10] < t[0.06] < t[0.0]
    # §5.2.1: "more traffic oscillations arise as the value of δ increases".  The uniform 30 m start is not
    # the ACCs' equilibrium gap, so the first ~60 s are a transient (speed std up to 2 m/s for every δ);
    # after it, the speed std over 100–250 s (no run has collided yet) grows with δ.
    sstd = out.result.stats.speed_std[:, 100:251]
    assert np.all(np.diff(sstd.mean(axis=1)) > 0)


@pytest.mark.slow
def test_table2_paper_size():
    tab = ex.ttc_table()
    assert tab.risk_ratio.shape == (7, 6)
    finite = np.isfinite(tab.risk_ratio)
    rr = np.where(finite, tab.risk_ratio, 0.0)
    assert np.all(np.diff(rr, axis=1) >= 0)  # identity: non-decreasing in the threshold
    # Collided runs count only states before the collision; a collision before the warm-up leaves none.
    early = tab.collided & (tab.collision_time < 300.0)
    assert early.any()  # at 1800 s / warm-up 300 s, δ = 0.10 collides at ~280 s (see the report's Sensitivity)
    assert np.all(np.isnan(tab.risk_ratio[early])) and np.all(tab.n_samples[early] == 0)
    fol = ex.ttc_table(samples="followers")
    assert np.all(fol.n_samples <= tab.n_samples)


@pytest.mark.slow
def test_fig7_capacity_ordering_type1():
    # §5.2.2: "For a negative δ the resulting capacity is lower than that of the non-attack scenario …
    # the capacity increases to some extent when δ is positive."
    fd = ex.type1_fundamental_diagrams()
    cap = dict(zip(ex.TYPE1_FIG6_DELTAS, fd.capacity, strict=True))
    assert all(cap[d] < cap[0.0] for d in ex.TYPE1_FIG6_DELTAS if d < 0)
    assert cap[0.02] > cap[0.0]
    assert np.all(np.isfinite(fd.capacity))


@pytest.mark.slow
def test_fig9_capacity_type2():
    # §5.3.2: "traffic capacity increases with the increase of δ1 for a certain δ2 … when δ1 is fixed and δ2
    # increases from −0.7 to 0.8, traffic capacity remains almost unchanged".
    fd = ex.type2_fundamental_diagrams()
    cap = fd.capacity.reshape(4, 5)  # rows δ1 = −0.3, 0, 0.4, 0.8; columns δ2
    assert np.all(np.diff(cap, axis=0) > 0)
    spread_d2 = cap.max(axis=1) - cap.min(axis=1)
    step_d1 = np.diff(cap.mean(axis=1))
    assert spread_d2.max() < 0.1 * step_d1.min()


@pytest.mark.slow
def test_table2_pattern_at_the_paper_spec_choices():
    # reports/paper.toml: 300 s horizon, 100 s warm-up (our choice; the paper states none).  Table 2 prints
    # p_r = 0 at every threshold for δ ∈ {0, 0.02, 0.04}, and p_r(0.12) >= p_r(0.10) > 0 at every threshold.
    tab = ex.ttc_table(duration=300.0, warmup=100.0)
    rows = {round(float(d), 2): tab.risk_ratio[i] for i, d in enumerate(tab.deltas)}
    for d in (0.0, 0.02, 0.04):
        assert np.all(rows[d] == 0.0)
    assert np.all(rows[0.10] > 0) and np.all(rows[0.12] >= rows[0.10])
    paper = {d: np.array(v) for d, v in ex.PAPER_TABLE2.items()}
    assert np.all(paper[0.12] >= paper[0.10]) and np.all(paper[0.04] == 0)  # the same pattern in the paper
