"""stabtools.studies.claims: rank agreement, the oscillation-severity order and the long-horizon evidence.

References: Kendall's τ-b is checked against scipy.stats.kendalltau (an independent implementation); the
long-horizon numbers against separate runs of :func:`stabtools.simulate` and :func:`analyze_ring`.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from stabtools.core.errors import ParameterError
from stabtools.linear.ring import analyze_ring
from stabtools.sim.api import InitialCondition, simulate
from stabtools.studies import claims as C
from stabtools.studies.paper_ring import paper_ring

SMALL = {"n_vehicles": 10, "length": 350.0}  # (350 − 10·5)/10 = 30 m gaps, as §5.1


@pytest.mark.parametrize("a, b", [
    ([1, 2, 3, 4], [1, 2, 3, 4]),
    ([1, 2, 3, 4], [4, 3, 2, 1]),
    ([1, 2, 2, 4, 5], [3, 1, 4, 4, 2]),
    ([0.3, 0.1, 0.7, 0.7, 0.2, 0.9], [1.0, 2.0, 2.0, 0.5, 0.1, 3.0]),
])
def test_kendall_tau_matches_scipy(a, b):
    from scipy import stats  # here, not at collection: scipy.stats costs ~1.5 s to import

    got = C.kendall_tau(a, b)
    ref = stats.kendalltau(a, b, variant="b")
    assert got.tau == pytest.approx(ref.statistic, abs=1e-12)
    # pair counts by brute force over all pairs
    n = len(a)
    conc = sum((a[i] - a[j]) * (b[i] - b[j]) > 0 for i in range(n) for j in range(i + 1, n))
    disc = sum((a[i] - a[j]) * (b[i] - b[j]) < 0 for i in range(n) for j in range(i + 1, n))
    assert (got.concordant, got.discordant, got.pairs) == (conc, disc, n * (n - 1) // 2)
    assert got.ties == got.pairs - conc - disc
    assert got.agrees is (disc == 0)


def test_kendall_tau_drops_nan_and_checks_shape():
    got = C.kendall_tau([1, 2, np.nan, 4], [1, 2, 3, np.nan])
    assert got.pairs == 1 and got.concordant == 1
    assert json.loads(json.dumps(got.to_dict()))["tau"] == 1.0
    assert C.kendall_tau([1, 1], [1, 2]).agrees is None and C.kendall_tau([1, 1], [1, 2]).to_dict()["tau"] is None
    with pytest.raises(ParameterError, match="'b' parameter"):
        C.kendall_tau([1, 2], [1, 2, 3])


def test_severity_rank_order():
    nan = np.nan
    # earlier collision > later collision > no collision with larger spread > no collision, smaller spread
    r = C.severity_rank([300.0, 600.0, nan, nan, 300.0, nan], [9.0, 1.0, 2.0, 0.5, 0.0, nan])
    assert r[0] == r[4] > r[1] > r[2] > r[3]  # the spread of a collided run does not count
    assert np.isnan(r[5])
    assert list(r[:4]) == [3.0, 2.0, 1.0, 0.0]


def _settings():
    out = []
    for d in (0.0, 0.1):
        out.append((f"δ = {d:+.2f}", "type1", {"delta": d}, paper_ring("type1", {"delta": d}, layout=SMALL)))
    for d1, d2 in ((0.0, -0.5), (0.0, 0.5)):
        g = {"delta1": d1, "delta2": d2}
        out.append((f"{d1}, {d2}", "type2", g, paper_ring("type2", g, layout=SMALL)))
    return out


def test_long_horizon_evidence_matches_separate_runs():
    sets = _settings()
    ic = InitialCondition(kind="uniform", dip=1.0, dip_vehicle=0)
    ev = C.long_horizon_evidence(sets, duration=120.0, warmup=30.0, initial=ic, engine="numpy")
    assert ev.kinds == ("type1", "type1", "type2", "type2") and list(ev.select("type2")) == [2, 3]
    for i, (_, _, _, ring) in enumerate(sets):
        res = analyze_ring(ring)
        assert ev.growth_rate[i] == res.max_real_eig
        lam = [l2 for l2, lab in zip(res.lambda2, res.labels, strict=True) if lab == "attacked ACC"]
        assert ev.attacked_lambda2[i] == pytest.approx(np.mean(lam), rel=1e-12)
        # an independent single-ring run: the same collision time and post-transient spread
        sim = simulate([ring], duration=120.0, dt=0.1, initial=ic, stats_every=1.0, warmup=30.0, check_dt=False,
                       engine="numpy")
        assert np.array_equal(np.isnan(ev.collision_time[i:i + 1]), np.isnan(sim.collision_time))
        sel = sim.stats.times >= 30.0
        if sim.collided[0]:
            sel &= sim.stats.times < sim.collision_time[0]
        assert ev.late_speed_std[i] == pytest.approx(float(np.mean(sim.stats.speed_std[0, sel])), rel=1e-12)
    js = json.loads(json.dumps(ev.to_dict(), allow_nan=False))
    assert js["duration"] == 120.0 and len(js["severity_rank"]) == 4
    # analyses given by the caller are used as they are (None entries are computed)
    given = [analyze_ring(sets[0][3]), None, None, None]
    again = C.long_horizon_evidence(sets, duration=120.0, warmup=30.0, initial=ic, engine="numpy", analyses=given)
    np.testing.assert_array_equal(again.growth_rate, ev.growth_rate)
    swapped = [analyze_ring(sets[1][3]), None, None, None]  # deliberately the wrong ring for setting 0
    other = C.long_horizon_evidence(sets, duration=120.0, warmup=30.0, initial=ic, engine="numpy",
                                    analyses=swapped)
    assert other.growth_rate[0] == ev.growth_rate[1]


def test_long_horizon_evidence_errors():
    with pytest.raises(ParameterError, match="'settings' parameter"):
        C.long_horizon_evidence([], duration=10.0, warmup=1.0)
    ring = paper_ring(layout=SMALL)
    with pytest.raises(ParameterError, match="unknown attack class 'type3'"):
        C.long_horizon_evidence([("x", "type3", {}, ring)], duration=10.0, warmup=1.0)
    with pytest.raises(ParameterError, match="'analyses' parameter"):
        C.long_horizon_evidence([("x", "type1", {"delta": 0.0}, ring)], duration=10.0, warmup=1.0,
                                analyses=[None, None])
    with pytest.raises(ParameterError, match="'warmup' parameter"):
        C.long_horizon_evidence([("x", "type1", {"delta": 0.0}, ring)], duration=10.0, warmup=20.0)


# -- report wiring: the worst-case section passes the spec's RDC margin to trace_boundary (issue 9) -------------


def _paper_spec(**replace):
    from stabtools.report.spec import default_spec_path, load_spec

    text = default_spec_path().read_text(encoding="utf-8")
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    return load_spec(text, size="reduced")


@pytest.mark.parametrize("margin, inadmissible", [("0.001", False), ("0.02", True)])
def test_worst_case_boundaries_use_the_spec_rdc_margin(margin, inadmissible):
    # λ̂2 = 0 is 1 + δ1 = τ²k1/2 + τk2(1 + δ2) (eq. 4.5): inside the Fig. 4 box 1 + δ1 runs from 0.156 to 0.656,
    # so β̂1 = k1(1 + δ1) ranges over [0.0078, 0.033] 1/s² (Table 1 k1 = 0.05).  With ε = 0.02 the RDC
    # β̂1 > ε fails on part of the traced curve; with ε = 0.001 nowhere.
    from stabtools.report.context import ReportContext
    from stabtools.report.sections import _section_worst_case

    spec = _paper_spec(**{"rdc_margin = 0.001": f"rdc_margin = {margin}"})
    ctx = ReportContext(spec, quiet=True)
    _section_worst_case(ctx)
    entry = ctx.summary["worst_case"]["type2-fig4"]["boundary_lambda2"]
    assert entry["rdc_margin"] == float(margin)
    assert ("inadmissible" in entry["status"]) is inadmissible


def test_compiled_engine_prefers_c_then_numba_then_numpy(monkeypatch):
    # long runs default to a compiled kernel: the C one where a compiler works, numba otherwise, numpy last
    import stabtools.sim.ckernel as ck
    import stabtools.sim.kernel as nk

    monkeypatch.setattr(ck, "c_available", lambda: True)
    assert C.compiled_engine() == "c"
    monkeypatch.setattr(ck, "c_available", lambda: False)
    monkeypatch.setattr(nk, "numba_available", lambda: True)
    assert C.compiled_engine() == "numba"
    monkeypatch.setattr(nk, "numba_available", lambda: False)
    assert C.compiled_engine() == "numpy"


def test_default_engine_falls_through_when_a_kernel_cannot_be_built(monkeypatch):
    from stabtools.core.errors import ParameterError

    tried = []

    def fake(rings, *, engine, **kw):
        tried.append(engine)
        if engine == "c":
            raise ParameterError("engine='c' cannot run this simulation: the compiler failed")
        return engine

    monkeypatch.setattr(C, "simulate", fake)
    monkeypatch.setattr(C, "compiled_engine", lambda: "c")
    assert C._run([], None) == "numba" and tried == ["c", "numba"]
    tried.clear()
    assert C._run([], "numpy") == "numpy" and tried == ["numpy"]  # an explicit engine: no fallback

    def bad(rings, *, engine, **kw):  # bad input is raised as it is, not retried on another engine
        raise ParameterError("The 'dt' parameter must be > 0. Got -1 instead.")

    monkeypatch.setattr(C, "simulate", bad)
    with pytest.raises(ParameterError, match="'dt'"):
        C._run([], None)
