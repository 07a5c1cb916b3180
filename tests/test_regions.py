"""stabtools.regions.sets: generic regions against the OVRV closed forms, IDM dense grids and a custom law."""

from __future__ import annotations

import json

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from stabtools.core.errors import ParameterError
from stabtools.linear import closedforms as cf
from stabtools.linear.equilibrium import equilibrium_gap
from stabtools.linear.linearization import linearize
from stabtools.models.attacks import type1, type2
from stabtools.models.laws import custom_model, idm, ovrv
from stabtools.regions import sets as rg

OVRV_TEXT = "k1*(s - eta - tau*v) + k2*dv"
TABLE1 = dict(k1=0.05, k2=0.10, eta=21.51, tau=2.5)
IDM1, IDM2 = type1(idm()), type2(idm())  # one attacked model each: its compiled forms are cached


@pytest.fixture(scope="module")
def custom():
    return custom_model(OVRV_TEXT, TABLE1)


# -- Type I, OVRV: exact intervals vs closed forms -------------------------------------------------


@pytest.mark.parametrize("bounds", [(-0.5, 1.0), (-4.0, 5.0)])  # the two ranges of Fig. 3
def test_type1_ovrv_destabilizing_matches_closed_form(bounds):
    r = rg.type1_region(ovrv(), 15.0, bounds)
    (lo, hi), = r.intervals
    assert abs(lo - cf.delta_star()) < 1e-12 and abs(hi - cf.rdc_bound()) < 1e-12  # [δ*, τk1)
    # both zeros of eq. 3.8 (the second one outside the RDC), the τk1 line, exact area
    ref = sorted(float(z.subs(cf.TABLE1)) for z in cf.printed().type1.roots)
    assert np.allclose(r.roots, ref, atol=1e-12)
    assert np.allclose(r.rdc_breaks, [0.125], atol=1e-14)
    assert r.area_fraction == pytest.approx((hi - lo) / (bounds[1] - bounds[0]), abs=1e-14)


@pytest.mark.parametrize("bound", [0.05, 0.12, 0.124])
def test_type1_ovrv_symmetric_bounds_match_omega(bound):
    r = rg.type1_region(ovrv(), 10.0, (-bound, bound))
    (lo, hi), = r.intervals
    assert (lo, hi) == pytest.approx(cf.omega_interval(r=bound), abs=1e-12)


def test_type1_ovrv_degrading_matches_p():
    r = rg.type1_region(ovrv(), 15.0, (-0.12, 0.12), kind="degrading")
    (lo, hi), = r.intervals
    assert (lo, hi) == pytest.approx((0.0, 0.12), abs=1e-12)  # cf.degrading_intervals: (0, r]


def test_type1_touching_root_is_reported():
    # k1 = 0.8: p = δ²(3.5δ − 11) (test_closedforms) — the degrading set touches zero at δ = 0
    r = rg.type1_region(ovrv(k1=0.8), 15.0, (-1.0, 1.0), kind="degrading")
    assert len(r.intervals) == 2 and len(r.touch_points) == 1
    assert abs(r.touch_points[0]) < 1e-9
    assert r.intervals[0][0] == -1.0 and r.intervals[1][1] == 1.0
    # (at δ = 0 itself the sign is rounding noise)
    assert r.contains(np.array([-0.5, -1e-3, 1e-3, 0.5])).all()


def test_interval_finder_double_root_synthetic():
    # A synthetic constraint set: criterion (x − 0.3)² (double root), everything else positive.
    class Cons:
        def __call__(self, pts):
            x = np.asarray(pts, dtype=float)[..., 0]
            one = np.ones_like(x)
            vals = {"criterion": (x - 0.3) ** 2, "beta1": one, "beta2": one, "-beta3": one}
            return vals, np.ones(x.shape, bool)

        def member(self, pts):
            v, e = self(pts)
            return e & (v["criterion"] > 0)

    intervals, touches, roots, _ = rg._intervals_1d(Cons(), -1.0, 1.0, 1001)
    assert len(intervals) == 2 and touches == pytest.approx((0.3,), abs=1e-9)
    assert intervals[0][1] == pytest.approx(0.3, abs=1e-9)


def test_custom_expression_agrees_with_ovrv(custom):
    a = rg.type1_region(custom, 15.0, (-0.5, 1.0))
    b = rg.type1_region(ovrv(), 15.0, (-0.5, 1.0))
    assert np.allclose(a.intervals, b.intervals, atol=1e-12)
    c = rg.type2_region(custom, 15.0, n_grid=61)
    pts = np.concatenate([x.points for x in c.boundaries])
    assert np.max(np.abs(pts[:, 0] - cf.lambda2_type2_zero_delta1(pts[:, 1]))) < 1e-9


# -- Type II, OVRV: refined boundaries vs closed forms ------------------------------------------------


def test_type2_ovrv_destabilizing_boundary_on_closed_form_line():
    box = ((-0.99, 1.0), (-0.99, 1.0))
    r = rg.type2_region(ovrv(), 15.0, box, n_grid=201)
    assert [b.constraint for b in r.boundaries] == ["criterion"]
    pts = r.boundaries[0].points
    assert np.max(np.abs(pts[:, 0] - cf.lambda2_type2_zero_delta1(pts[:, 1]))) < 1e-9  # line of eq. 4.14
    assert pts[:, 1].min() == pytest.approx(-0.99, abs=1e-12)
    assert pts[:, 1].max() == pytest.approx(1.0, abs=1e-12)
    # area: region is δ1 > L(δ2), L linear, so the exact fraction is (1 − L(mid δ2)) / 1.99; the region's
    # area_fraction counts grid cells, so it agrees to the cell size
    line_mid = cf.lambda2_type2_zero_delta1(0.5 * (-0.99 + 1.0))
    assert r.area_fraction == pytest.approx((1.0 - line_mid) / 1.99, abs=1e-3)


def test_type2_ovrv_degrading_boundary_on_theta_zero():
    r = rg.type2_region(ovrv(), 15.0, kind="degrading", n_grid=151)
    pts = np.concatenate([b.points for b in r.boundaries])
    assert np.max(np.abs(cf.theta(pts[:, 0], pts[:, 1]))) < 1e-9  # eq. 4.16
    assert np.max(np.abs(pts[:, 1] - cf.theta_zero_delta2(pts[:, 0]))) < 1e-9


def test_type2_contains_matches_closed_form_sign():
    rng = np.random.default_rng(7)
    pts = rng.uniform(-0.95, 1.0, size=(2000, 2))
    r = rg.type2_region(ovrv(), 15.0, n_grid=41)
    ref = cf.lambda2_type2(pts[:, 0], pts[:, 1]) > 0  # RDC holds on the whole box (δj > −1)
    assert np.array_equal(r.contains(pts), ref)
    d = rg.type2_region(ovrv(), 15.0, kind="degrading", n_grid=41)
    assert np.array_equal(d.contains(pts), cf.theta(pts[:, 0], pts[:, 1]) > 0)


def test_sec5_3_box_inside_generic_theta():
    r = rg.type2_region(ovrv(), 15.0, ((-0.3, 0.8), (-0.7, 0.8)), n_grid=41)
    assert r.area_fraction == 1.0 and r.boundaries == ()


def test_lambda2_grid_matches_closed_form_and_equilibrium_identity():
    d1 = np.linspace(-0.9, 1.0, 7)[None, :]
    d2 = np.linspace(-0.9, 1.0, 5)[:, None]
    g = rg.attacked_lambda2_grid(ovrv(), "type2", 15.0, delta1=d1, delta2=d2)
    assert g.lambda2.shape == (5, 7)
    assert np.allclose(g.lambda2, cf.lambda2_type2(d1, d2), rtol=1e-12, atol=1e-14)
    assert g.baseline == pytest.approx(0.76, abs=1e-14)  # Remark 5.1
    # s_e = s_e,0 / (1 + δ1) against the attacked model's own equilibrium solver (IDM: nonlinear)
    gi = rg.attacked_lambda2_grid(idm(), "type2", 15.0, delta1=d1, delta2=d2)
    ref = equilibrium_gap(type2(idm()), 15.0, {"delta1": np.broadcast_to(d1, (5, 7)), "delta2": 0.0})
    assert np.allclose(gi.gap, ref, rtol=1e-12)
    # Type I OVRV: s_e = η + (τ − δ/k1) v (issue 3)
    t1 = rg.attacked_lambda2_grid(ovrv(), "type1", 15.0, delta=np.array([-0.1, 0.0, 0.1]))
    assert np.allclose(t1.gap, 21.51 + (2.5 - np.array([-0.1, 0.0, 0.1]) / 0.05) * 15.0)


# -- IDM used as the ACC law: cross-check with an independent dense grid --------------------------------


def _idm_direct_type1(delta, speed):
    """λ2 and RDC by the foundation's ``linearize`` of the attacked model, one point at a time."""
    try:
        lin = linearize(IDM1, speed, params={"delta": float(delta)})
    except ValueError:
        return False
    return lin.rdc.ok and lin.lambda2 > 0


@pytest.mark.parametrize("speed", [5.0, 15.0, 25.0])
def test_type1_idm_intervals_match_dense_grid(speed):
    r = rg.type1_region(idm(), speed, (-0.5, 1.0))
    deltas = np.linspace(-0.5, 1.0, 301)
    direct = np.array([_idm_direct_type1(d, speed) for d in deltas])
    in_intervals = np.zeros_like(direct)
    for lo, hi in r.intervals:
        in_intervals |= (deltas > lo) & (deltas < hi)
    near = np.zeros_like(direct)
    for e in [x for iv in r.intervals for x in iv]:
        near |= np.abs(deltas - e) < 1e-9
    assert np.array_equal(in_intervals[~near], direct[~near])
    assert np.array_equal(r.contains(deltas)[~near], direct[~near])


def test_type2_idm_boundary_on_zero_and_grid_sign():
    speed = 15.0
    r = rg.type2_region(idm(), speed, ((-0.5, 1.0), (-0.5, 1.0)), n_grid=81)
    assert r.boundaries
    for b in r.boundaries:  # each refined vertex: independent linearisation says λ2 = 0 (criterion K = 0)
        for d1, d2 in b.points[:: max(1, len(b.points) // 8)]:
            lin = linearize(IDM2, speed, params={"delta1": float(d1), "delta2": float(d2)})
            assert abs(lin.lambda2) < 1e-9
    rng = np.random.default_rng(3)
    pts = rng.uniform(-0.5, 1.0, size=(60, 2))
    direct = []
    for d1, d2 in pts:
        lin = linearize(IDM2, speed, params={"delta1": float(d1), "delta2": float(d2)})
        direct.append(lin.rdc.ok and lin.lambda2 > 0)
    assert np.array_equal(r.contains(pts), np.array(direct))


def test_region_over_speeds():
    out = rg.region_over_speeds(idm(), "type1", [5.0, 15.0], (-0.5, 1.0))
    assert [r.speed for r in out] == [5.0, 15.0] and all(r.attack == "type1" for r in out)


# -- results, errors, figures -----------------------------------------------------------------------


def test_to_json_and_markdown():
    r1 = rg.type1_region(ovrv(), 15.0)
    r2 = rg.type2_region(ovrv(), 15.0, n_grid=31)
    for r in (r1, r2):
        d = json.loads(json.dumps(r.to_json()))
        assert d["model"].startswith("ovrv") and d["kind"] == "destabilizing"
        assert "region" in r._repr_markdown_()
    assert json.loads(json.dumps(r1.to_json()))["intervals"] == [list(i) for i in r1.intervals]


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: rg.type1_region(ovrv(), 15.0, (0.5, -0.5)), "lo < hi"),
        (lambda: rg.type2_region(ovrv(), 15.0, ((-1.0, 1.0), (-0.5, 0.5))), "must be > -1"),
        (lambda: rg.type1_region(ovrv(), 15.0, kind="worst"), "unknown region kind"),
        (lambda: rg.region(ovrv(), "type3", 15.0), "unknown attack"),
        (lambda: rg.type1_region(ovrv(), 15.0, params={"delta": 0.1}), "region variable"),
        (lambda: rg.type1_region(type2(ovrv()), 15.0), "is attacked by type2, not type1"),
        (lambda: rg.attacked_lambda2_grid(ovrv(), "type2", 15.0, delta=0.1), "unknown attack variable"),
        (lambda: rg.attacked_lambda2_grid(ovrv(), "type2", 15.0, delta1=-1.0), "'delta1' parameter"),
        (lambda: rg.type2_region(ovrv(), 15.0, ((-0.5, 0.5),)), "2 \\(lo, hi\\) pair"),
    ],
)
def test_errors(call, match):
    with pytest.raises(ParameterError, match=match):
        call()


def test_plots_smoke():
    from matplotlib.figure import Figure

    from stabtools.plotting.regions import lambda2_type1_plot, type2_heatmap_plot

    curves, regions = [], []
    for bounds in ((-0.5, 1.0), (-4.0, 5.0)):
        curves.append(rg.attacked_lambda2_grid(ovrv(), "type1", 15.0, delta=np.linspace(*bounds, 400)))
        regions.append(rg.type1_region(ovrv(), 15.0, bounds, n_grid=401))
    fig = lambda2_type1_plot(curves, regions)
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    reds = [ln for ln in fig.axes[0].lines if ln.get_color() == "red"]
    assert len(reds) == 1 and len(reds[0].get_xdata()) == 2  # both zeros of eq. 3.8 marked
    c = np.linspace(-1, 1, 41)
    cc = 0.5 * (c[:-1] + c[1:])  # cell centres over [-1, 1]² (δ = −1 excluded, eq. 4.4)
    g = rg.attacked_lambda2_grid(ovrv(), "type2", 15.0, delta1=cc[None, :], delta2=cc[:, None])
    regs = [rg.type2_region(ovrv(), 15.0, n_grid=41, kind=k) for k in ("destabilizing", "degrading")]
    fig2 = type2_heatmap_plot(g, regs, second=cf.theta(cc[None, :], cc[:, None]), second_label=r"$\theta$",
                              points={"worst": (0.8, -0.7), "stealthiest": (-0.3, 0.8)})
    assert isinstance(fig2, Figure) and len(fig2.axes) == 4  # two panels + colour bars
    with pytest.raises(ValueError, match="regions must match"):
        lambda2_type1_plot(curves, regions[:1])


# -- existence breaks and root refinement (found by the reliability bench) ------------------------


def test_existence_break_is_at_float_resolution():
    """FVDM at 15 m/s stops having an attacked equilibrium inside [-0.5, 1]; the region's end there is the last
    float where the gap solve still succeeds: its float neighbour beyond has none (checked directly)."""
    from stabtools.models.laws import fvdm
    from stabtools.regions.intervals import _exist_breaks

    r = rg.type1_region(fvdm(), 15.0, (-0.5, 1.0), n_grid=201)
    x = np.linspace(-0.5, 1.0, 201)
    cons = r._constraints
    exists = cons.exists(x[:, None])
    breaks = _exist_breaks(cons, x, exists)
    assert breaks, "FVDM's attacked equilibrium should stop existing in [-0.5, 1]"
    for e in breaks:
        i = int(np.searchsorted(x, e)) - 1
        toward = x[i + 1] if exists[i] else x[i]  # the side without an equilibrium
        other = np.nextafter(e, toward)
        assert cons.exists(np.array([[e]]))[0] and not cons.exists(np.array([[other]]))[0]
    # the vectorised existence agrees with the full constraint evaluation point by point
    assert np.array_equal(exists, cons(x[:, None])[1])


def test_wide_bracket_root_converges():
    """IDM Type I on [0, 1.1e39]: Brent needs 269 iterations on the first grid cell [0, 5.6e37] (scipy's
    default 100 raised 'Failed to converge'); the degrading interval ends at the same δ as on [-0.5, 1]."""
    wide = rg.type1_region(idm(), 15.0, (0.0, 1.1e39), n_grid=21, kind="degrading")
    narrow = rg.type1_region(idm(), 15.0, (-0.5, 1.0), kind="degrading")
    assert abs(wide.intervals[0][1] - narrow.intervals[-1][1]) < 1e-12


def test_brent_falls_back_to_bisection(monkeypatch):
    """With too few Brent iterations the root of x**3 - 2 on [0, 1e30] still comes back as 2**(1/3)."""
    from stabtools.core import roots

    monkeypatch.setattr(roots, "BRENT_MAXITER", 3)
    r = roots.brent(lambda t: t**3 - 2.0, 0.0, 1e30)
    assert abs(r - 2 ** (1 / 3)) < 1e-14
