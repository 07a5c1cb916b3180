"""Tests of the batched ring simulator (stabtools.sim.api and the modules it drives)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stabtools.bench.sim import python_loop
from stabtools.core.errors import ParameterError, SimulationError, StabilityWarning
from stabtools.linear.ring import Ring, Vehicle, mixed_ring, ring_equilibrium
from stabtools.models.attacks import type1
from stabtools.models.laws import S, V, custom_model, idm, ovrv
from stabtools.sim.api import (
    CallableSchedule,
    ConstantSchedule,
    InitialCondition,
    PiecewiseUniformSchedule,
    euler_dt_bound,
    initial_state,
    ring_equilibria,
    simulate,
)
from stabtools.sim.ckernel import c_available
from stabtools.sim.compiler import _compile_law

#: the engines the independent checks below run on: the numpy reference and the C kernel (bit-identical to numpy
#: where the laws are exact, tests/test_ckernel.py; here checked against the same independent references)
ENGINES = ["numpy", pytest.param("c", marks=pytest.mark.skipif(not c_available(), reason="no C compiler"))]


def small_ring(n=10, length=350.0, **kw):
    # 10 vehicles: IDM with every 5th an OVRV ACC, as the paper's layout (§5.1) at a quarter of the size.
    return mixed_ring(n, length, **kw)


# -- initial state and equilibria -----------------------------------------------------------------------


def test_uniform_initial_gaps_are_the_papers_30_m():
    # §5.1: m = 40, L = 1400 m, l = 5 m -> (1400 - 200)/40 = 30 m bumper to bumper.
    ring = mixed_ring()
    res = simulate(ring, duration=0.1, record_every=0.1, initial=InitialCondition(speed=10.0))
    np.testing.assert_allclose(res.gap[0, 0], 30.0, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(res.speed[0, 0], 10.0)


def test_batched_equilibria_match_ring_equilibrium():
    # Independent computation: stabtools.linear.ring.ring_equilibrium (grid + bisection, one ring at a time).
    rings = [mixed_ring(length=L, attack="type1", attack_params={"delta": d})
             for L, d in [(1400, 0.0), (1800, 0.05), (900, -0.05)]]
    speeds, gaps = ring_equilibria(rings)
    for b, ring in enumerate(rings):
        eq = ring_equilibrium(ring)
        assert speeds[b] == pytest.approx(eq.speed, abs=1e-9)
        np.testing.assert_allclose(gaps[b], eq.gaps, atol=1e-8)


def test_equilibrium_solve_gives_the_full_bisections_result(monkeypatch):
    # Independent reference: the former solve, all 80 halvings of core.roots.bisect evaluating the ring's total
    # gap at every midpoint (patched in).  The regula-falsi search + replayed halvings must give the same
    # speeds and gaps bit for bit (the float sign of the total gap changes once at these roots).
    import stabtools.sim.initial as initial
    from stabtools.core.roots import bisect

    rings = [mixed_ring(m, L, attack=att, attack_params=prm)
             for m in (5, 40, 41) for L in (6.0 * m, 25.0 * m, 35.0 * m, 80.0 * m)
             for att, prm in ((None, None), ("type1", {"delta": 0.06}), ("type2", {"delta1": 0.4, "delta2": -0.3}))]
    rings += [mixed_ring(20, 20.0 * k, attack="combined", attack_params={"delta": 0.02, "delta1": 0.1, "delta2": 0.1})
              for k in range(8, 60, 7)]
    rings += [mixed_ring(10, 10 * 7.0 + e, acc_every=0, hdv=idm()) for e in (1e-3, 1e-7)]  # s_e(0) = 2 m: v* ≈ 0
    fast = {m: ring_equilibria([r for r in rings if r.size == m]) for m in {r.size for r in rings}}

    def reference(fun, lo, hi, *, steps, f_lo=None, f_hi=None):
        return bisect(fun, lo, hi, steps=steps, atol=0.0, rtol=0.0, check_bracket=False)

    monkeypatch.setattr(initial, "bisect_replayed", reference)
    for m, (speed, gaps) in fast.items():
        ref_speed, ref_gaps = ring_equilibria([r for r in rings if r.size == m])
        assert np.isfinite(ref_speed).sum() >= 2
        np.testing.assert_array_equal(speed, ref_speed)
        np.testing.assert_array_equal(gaps, ref_gaps)


def test_bisect_replayed_equals_bisect():
    # Reference: core.roots.bisect itself (same steps, atol = rtol = 0, trusted brackets), on monotone functions
    # with roots of very different magnitudes, a bracket whose lower end is the root, and one with no root
    # (fun(hi) < 0: every midpoint goes up); steps = 20 stops before float resolution.
    from stabtools.core.roots import bisect, bisect_replayed

    for fun in (lambda x: x**3 - 2.0, lambda x: np.exp(x) - 1e-6, lambda x: np.tanh(x - 0.3) * 1e-300):
        lo = np.array([0.0, -20.0, 0.3, -1.0, 1e-300])
        hi = np.array([10.0, 5.0, 1e6, 0.5, 2.0])
        for steps in (20, 80, 200):
            with np.errstate(over="ignore"):  # exp(1e6) = inf: still monotone, the sign is what both use
                ref = bisect(fun, lo, hi, steps=steps, atol=0.0, rtol=0.0, check_bracket=False)
                np.testing.assert_array_equal(bisect_replayed(fun, lo, hi, steps=steps), ref)
                big_lo, big_hi = np.tile(lo, 5), np.tile(hi, 5)  # > 16 brackets: the vectorised replay
                np.testing.assert_array_equal(bisect_replayed(fun, big_lo, big_hi, steps=steps), np.tile(ref, 5))


def test_bisect_replayed_scalar_equals_bisect_replayed():
    # Reference: bisect_replayed on one-element arrays (the array path, whose search bisect_replayed_scalar shares)
    # and, with max_evals too small for the search to converge, core.roots.bisect (the fallback both take).
    from stabtools.core.roots import bisect, bisect_replayed, bisect_replayed_scalar

    funs = [(lambda x: x**3 - 2.0, lambda x: x**3 - 2.0), (lambda x: np.exp(x) - 1e-6, lambda x: math.exp(x) - 1e-6),
            (lambda x: np.tanh(x - 0.3) * 1e-300, lambda x: math.tanh(x - 0.3) * 1e-300)]
    for vec, sca in funs:
        for lo, hi in ((0.0, 10.0), (-20.0, 5.0), (0.3, 600.0), (-1.0, 0.5), (1e-300, 2.0)):
            f_lo, f_hi = vec(np.array([lo]))[0], vec(np.array([hi]))[0]
            for steps in (20, 80, 200):
                ref = bisect_replayed(vec, np.array([lo]), np.array([hi]), steps=steps)[0]
                got = bisect_replayed_scalar(sca, lo, hi, steps=steps, f_lo=f_lo, f_hi=f_hi)
                assert got == ref or (math.isnan(got) and math.isnan(ref))
                ref = bisect(vec, np.array([lo]), np.array([hi]), steps=steps, atol=0.0, rtol=0.0,
                             check_bracket=False)[0]
                got = bisect_replayed_scalar(sca, lo, hi, steps=steps, f_lo=f_lo, f_hi=f_hi, max_evals=2)
                assert got == ref


def test_scalar_sign_change_search_follows_the_list_search():
    # Reference: _sign_change_lists (the search of bisect_replayed on a few brackets) on one bracket: the scalar
    # transliteration must visit the same points and return the same x*, also on functions whose float sign
    # flips back and forth (rounding noise near the root), where the path decides the result
    from stabtools.core.roots import _sign_change_lists, _sign_change_scalar

    rng = np.random.default_rng(5)
    for _ in range(300):
        root, scale, noise = rng.uniform(-5, 5), 10.0 ** rng.uniform(-3, 3), 10.0 ** rng.uniform(-18, -10)
        lo, hi = root - rng.uniform(0, 20), root + rng.uniform(0, 20)
        calls = [[], []]

        def fun(x, log):
            log.append(x)
            return scale * (x - root) + noise * math.sin(1e9 * x)  # not monotone within ~noise/scale of the root

        f_lo, f_hi = fun(lo, []), fun(hi, [])
        for max_evals in (200, 5):
            got = _sign_change_scalar(lambda x: fun(x, calls[0]), lo, hi, f_lo, f_hi, max_evals)
            ref = _sign_change_lists(lambda xs: [fun(xs[0], calls[1])], [lo], [hi], [f_lo], [f_hi], max_evals)
            assert calls[0] == calls[1]
            assert got == (None if ref is None else ref[0])


def _equilibrium_rings():
    rings = [mixed_ring(m, L, attack=att, attack_params=prm)
             for m in (5, 40, 41) for L in (6.0 * m, 25.0 * m, 35.0 * m, 80.0 * m, 400.0 * m)
             for att, prm in ((None, None), ("type1", {"delta": 0.06}), ("type2", {"delta1": 0.4, "delta2": -0.3}))]
    rings += [mixed_ring(20, 20.0 * k, attack="combined", attack_params={"delta": 0.02, "delta1": 0.1, "delta2": 0.1})
              for k in range(8, 60, 7)]
    rings += [mixed_ring(10, 10 * 7.0 + e, acc_every=0, hdv=idm()) for e in (1e-3, 1e-7, 0.0, -1.0)]
    rings += [mixed_ring(10, L, acc_every=1) for L in (100.0, 300.0, 2000.0)]  # all OVRV: no speed cap
    # a law without a closed-form gap (the numeric s_e(v) branch) beside IDM
    wavy = custom_model("k*(s - 10 - v) + 0.5*sin(s/3)", {"k": 0.3})
    rings += [Ring(tuple(Vehicle(wavy) if i % 3 == 0 else Vehicle(idm()) for i in range(9)), L) for L in (200.0, 400.0)]
    return rings


def test_one_ring_equilibrium_equals_the_batch_solve():
    # Reference: the batch solve (_equilibria_batch: numpy arrays, bisect_replayed), the former path of every
    # ring, run on a batch of one; the one-ring path (Python floats around the same law evaluations) must
    # give the same speeds, gaps and linearisations bit for bit, NaN where there is no equilibrium.
    from stabtools.sim.initial import _batch_table, _equilibria_batch, _equilibria_unique

    rings = _equilibrium_rings()
    for ring in rings:
        tb = _batch_table((ring,))
        for with_beta in (True, False):
            got = _equilibria_unique(tb.reps, tb.vclass, tb.free, 80, with_beta)
            ref = _equilibria_batch(tb.reps, tb.vclass, tb.free, 80, with_beta)
            for a, b in zip(got, ref, strict=True):
                if b is None:
                    assert a is None
                    continue
                assert a.shape == b.shape and a.dtype == b.dtype
                np.testing.assert_array_equal(a, b)
    solved = sum(np.isfinite(ring_equilibria([r])[0][0]) for r in rings)
    assert 10 <= solved < len(rings)  # both kinds of ring are covered


def test_one_ring_initial_state_equals_the_batch_code():
    # Reference: _initial_batch (the former initial_state, vectorised over scenarios) on a batch of one: the
    # one-ring path must give the same positions and speeds bit for bit and raise the same errors.
    from stabtools.sim.initial import _batch_table, _initial_batch, _initial_one

    ics = [InitialCondition(), InitialCondition(gap_noise=0.5), InitialCondition(gap_noise=0.5, seed=11),
           InitialCondition(kind="equilibrium"), InitialCondition(kind="equilibrium", gap_noise=1.0, dip=1.5),
           InitialCondition(speed=10.0, dip=2.0, dip_vehicle=3), InitialCondition(speed=0.0),
           InitialCondition(speed=4.0, dip=5.0), InitialCondition(dip_vehicle=40), InitialCondition(dip_vehicle=-1),
           InitialCondition(gap_noise=40.0), InitialCondition(speed=7.5, gap_noise=0.1, dip=7.5, dip_vehicle=39)]
    rings = [mixed_ring(40, 1400.0), mixed_ring(40, 210.0), mixed_ring(40, 900.0, attack="type1",
                                                                        attack_params={"delta": 0.06})]
    for ring in rings:
        tb = _batch_table((ring,))
        for ic in ics:
            for eq in (None, ring_equilibria([ring])):
                outs = []
                for fn in (_initial_one, lambda r, i, s, e, t: _initial_batch((r,), (i,), s, e, t)):
                    try:
                        outs.append(fn(ring, ic, 3, eq, tb))
                    except Exception as exc:  # noqa: BLE001 - the two paths must raise alike
                        outs.append((type(exc), str(exc)))
                got, ref = outs
                if isinstance(ref[0], type):
                    assert got == ref
                else:
                    for a, b in zip(got, ref, strict=True):
                        assert a.shape == b.shape == (1, 40)
                        np.testing.assert_array_equal(a, b)


@given(st.floats(0.0, 2.0), st.integers(0, 2**31 - 1))
@settings(max_examples=15, deadline=None)
def test_gap_noise_preserves_total_gap(noise, seed):
    # Ring closure: Σ s_i = L − Σ l_i for any perturbation (geometry).
    ring = small_ring()
    res = simulate(ring, duration=0.1, record_every=0.1, initial=InitialCondition(gap_noise=noise, seed=seed),
                   check_dt=False)
    assert res.gap[0, 0].sum() == pytest.approx(ring.free_length, abs=1e-9)


def test_total_gap_conserved_during_run():
    # Σ ṡ_i = Σ (v_{i−1} − v_i) = 0 on a ring: the total gap is invariant (eq. 2.1).
    ring = small_ring(attack="type1", attack_params={"delta": 0.05})
    res = simulate(ring, duration=60, record_every=1.0, initial=InitialCondition(gap_noise=1.0, dip=2.0))
    np.testing.assert_allclose(res.gap[0].sum(axis=1), ring.free_length, atol=1e-8)


def test_equilibrium_stays_at_equilibrium():
    # f_i(s_e,i, 0, v*) = 0 for every vehicle: the uniform flow is a fixed point (only rounding drifts).
    ring = small_ring()
    eq = ring_equilibrium(ring)
    res = simulate(ring, duration=50, record_every=5.0, initial=InitialCondition(kind="equilibrium"))
    np.testing.assert_allclose(res.speed[0], eq.speed, atol=1e-8)
    np.testing.assert_allclose(res.gap[0], np.broadcast_to(eq.gaps, res.gap[0].shape), atol=1e-7)
    np.testing.assert_allclose(res.acceleration[0], 0.0, atol=1e-9)


def test_initial_condition_errors():
    ring = small_ring()
    with pytest.raises(ParameterError, match="'dip' parameter"):
        simulate(ring, duration=1, initial=InitialCondition(speed=1.0, dip=2.0))
    with pytest.raises(ParameterError, match="'dip_vehicle'"):
        simulate(ring, duration=1, initial=InitialCondition(dip_vehicle=10))
    with pytest.raises(ParameterError, match="'gap_noise'"):
        simulate(ring, duration=1, initial=InitialCondition(gap_noise=100.0))
    with pytest.raises(ParameterError, match="unknown initial condition kind"):
        InitialCondition(kind="random")


def test_batched_initial_state_equals_ring_by_ring():
    # initial_state is vectorised over the batch; the reference is the same function called on each ring alone
    # (a ring's start never depends on the batch), over every kind of condition and shared/distinct objects.
    rings = [small_ring(length=L) for L in (300.0, 350.0, 400.0)] + [small_ring(length=350.0, attack="type1")]
    shared = InitialCondition(gap_noise=0.4)
    ics = [InitialCondition(kind="equilibrium", dip=1.0, dip_vehicle=3), shared,
           InitialCondition(speed=4.0, gap_noise=0.2, seed=7), shared]
    x, v = initial_state(rings, ics, seed=11)
    for b, (ring, ic) in enumerate(zip(rings, ics, strict=True)):
        xb, vb = initial_state([ring], ic, seed=11)
        np.testing.assert_array_equal(x[b], xb[0])
        np.testing.assert_array_equal(v[b], vb[0])


def test_initial_errors_name_the_first_failing_ring():
    # ring 1 fails on its dip, ring 2 (later) on its noise: the first ring in batch order is reported
    rings = [small_ring()] * 3
    ics = [InitialCondition(speed=3.0), InitialCondition(speed=1.0, dip=2.0), InitialCondition(gap_noise=100.0)]
    with pytest.raises(ParameterError, match="'dip' parameter .* initial speed 1 m/s"):
        initial_state(rings, ics)
    with pytest.raises(ParameterError, match="'gap_noise' .* scenario 1"):
        initial_state(rings, [ics[0], ics[2], ics[1]])


# -- the compiled law ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("model", [idm(), ovrv(), type1(ovrv()),
                                   custom_model("a*tanh((s - sc)/w) - b*v + c*max(dv, 0) - sqrt(s)/s**3",
                                                {"a": 2.0, "sc": 20.0, "w": 8.0, "b": 0.1, "c": 0.3})])
def test_compiled_law_equals_lambdified_law(model):
    # Independent evaluation: the model's own numpy lambdify of the same sympy expression.
    rng = np.random.default_rng(3)
    n = 64
    s, dv, v = rng.uniform(1, 60, n), rng.uniform(-5, 5, n), rng.uniform(0, 30, n)
    static = {p.name: np.full(n, p.default) * (1 + 0.05 * rng.random(n) * (p.name != "exponent"))
              for p in model.params}
    out = np.empty(n)
    _compile_law(model, {"s": s, "dv": dv, "v": v}, static, {}, out).run()
    ref = model.compiled.f(s, dv, v, *(static[p.name] for p in model.params))
    np.testing.assert_allclose(out, ref, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("engine", ENGINES)
def test_matches_plain_python_loop(engine):
    # Independent implementation: the per-vehicle math-module loop of the benchmark (same law, same scheme).
    ring = small_ring(attack="type1", attack_params={"delta": 0.04})
    ic = InitialCondition(gap_noise=0.5, dip=1.0)
    res = simulate(ring, duration=30, initial=ic, engine=engine)
    assert res.engine == engine
    x, v = python_loop(ring, duration=30, initial=ic)
    np.testing.assert_allclose(res.final_position[0], x, atol=1e-9)
    np.testing.assert_allclose(res.final_speed[0], v, atol=1e-9)


# -- batching --------------------------------------------------------------------------------------------


def test_batch_equals_one_by_one_exactly():
    # Elementwise arithmetic does not depend on the batch: bitwise equality, including a collided scenario.
    rings = [small_ring(length=L, attack="type1", attack_params={"delta": d})
             for L, d in [(350, 0.0), (400, 0.05), (350, 0.3), (300, -0.05)]]
    # delta = 0.3 > tau k1: the attacked ACCs' gap 21.51 - 3.5 v m vanishes at 6.1 m/s, below the speed the free
    # 300 m need, so that ring has no equilibrium: it starts from uniform gaps at 5 m/s (and collides)
    ics = [InitialCondition(gap_noise=0.5, dip=1.0)] * 4
    ics[2] = InitialCondition(kind="uniform", speed=5.0, gap_noise=0.5, dip=1.0)
    batch = simulate(rings, duration=120, initial=ics, record_every=2.0, warmup=10)
    assert batch.collided.any(), "the test needs one collided scenario"
    for b, ring in enumerate(rings):
        one = simulate(ring, duration=120, initial=ics[b], record_every=2.0, warmup=10)
        np.testing.assert_array_equal(one.position[0], batch.position[b])
        np.testing.assert_array_equal(one.speed[0], batch.speed[b])
        np.testing.assert_array_equal(one.stats.ttc_below[0], batch.stats.ttc_below[b])
        np.testing.assert_array_equal(one.stats.speed_std[0], batch.stats.speed_std[b])
        np.testing.assert_array_equal(one.stats.mean_speed[0], batch.stats.mean_speed[b])
        assert one.collided[0] == batch.collided[b]


def test_rings_must_have_equal_size():
    with pytest.raises(ParameterError, match="equal size"):
        simulate([small_ring(10), small_ring(12, 420.0)], duration=1)


# -- schemes and dt ----------------------------------------------------------------------------------------


def test_euler_ballistic_difference_shrinks_with_dt():
    # Both schemes are first order: their difference is O(dt) (halving dt roughly halves it).
    ring = small_ring()
    ic = InitialCondition(dip=2.0)
    diffs = []
    for dt in (0.2, 0.1, 0.05):
        e = simulate(ring, duration=20, dt=dt, initial=ic)
        b = simulate(ring, duration=20, dt=dt, initial=ic, scheme="ballistic")
        diffs.append(np.abs(e.final_position - b.final_position).max())
    assert diffs[0] > diffs[1] > diffs[2] > 0
    assert 1.6 < diffs[0] / diffs[1] < 2.5 and 1.6 < diffs[1] / diffs[2] < 2.5


def test_euler_dt_bound_formula():
    # |1 + dt λ| = 1 exactly at dt = −2 Re λ / |λ|² (textbook forward-Euler stability).
    lam = np.array([-0.3 + 0.4j, -1.0 + 0j, 0.1 + 2j])
    bound = euler_dt_bound(lam)
    assert bound == pytest.approx(min(2 * 0.3 / 0.25, 2.0))
    assert abs(1 + bound * lam[1]) == pytest.approx(1.0)  # the binding mode, λ = −1
    assert euler_dt_bound(lam[:2]) == bound  # the unstable mode 0.1 + 2j is ignored


def test_large_dt_warns_with_bound():
    ring = small_ring()
    with pytest.warns(StabilityWarning, match=r"exceeds the forward-Euler stability bound \d"):
        simulate(ring, duration=8, dt=2.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", StabilityWarning)
        simulate(ring, duration=1, dt=0.1)


# -- collisions, errors -------------------------------------------------------------------------------------


@pytest.mark.parametrize("engine", ENGINES)
def test_collision_detected_and_frozen(engine):
    # Two vehicles, the follower 10 m/s faster with a 5 m gap and zero acceleration (law f = 0): the gap
    # closes
    # at 10 m/s, so it is <= 0 at t = 0.5 s (kinematics; step 5 at dt = 0.1).
    zero = custom_model("0*s + c", {"c": 0.0})
    ring = Ring((Vehicle(zero), Vehicle(zero)), 20.0)  # gaps 5 m each
    ic = [InitialCondition(speed=10.0)]
    x0, v0 = initial_state([ring], ic)
    assert np.allclose(x0[0], [10.0, 0.0])
    res = simulate(ring, duration=2.0, initial=InitialCondition(speed=10.0, dip=10.0, dip_vehicle=0),
                   record_every=0.1, check_dt=False, engine=engine)
    assert res.collided[0] and res.engine == engine
    assert res.collision_time[0] == pytest.approx(0.5)
    (c,) = res.collisions
    assert (c.follower, c.leader) == (1, 0)
    assert c.gap <= 0
    after = res.times >= 0.5
    # frozen: the state no longer changes, and never continues with more negative gaps
    assert np.all(res.position[0, after] == res.position[0, after][0])
    assert res.gap[0, after].min() == pytest.approx(c.gap)
    assert res.stats.samples[0] == 2 * 5  # states t = 0 … 0.4 counted, not the collision state


def test_nan_raises_naming_scenario_and_step():
    bad = custom_model("k*log(s - 20)", {"k": 1.0})  # NaN once a gap drops below 20 m
    good = custom_model("0*s + c", {"c": 0.0})
    rings = [Ring((Vehicle(good), Vehicle(good)), 60.0), Ring((Vehicle(bad), Vehicle(good)), 60.0)]
    ics = [InitialCondition(speed=5.0), InitialCondition(speed=5.0, dip=5.0, dip_vehicle=0)]
    with pytest.raises(SimulationError, match=r"scenario 1 at step \d+"):
        simulate(rings, duration=10, initial=ics, check_dt=False)


def test_speed_clamp_is_counted():
    # OVRV with a huge gap accelerates beyond v_max: the clamp acts and is reported, not silent.
    ring = mixed_ring(10, 3000.0, acc_every=1)
    res = simulate(ring, duration=20, initial=InitialCondition(speed=29.0), check_dt=False)
    assert res.stats.speed_clamped[0] > 0
    assert res.final_speed.max() <= 30.0


def test_accel_bounds_applied():
    ring = small_ring()
    res = simulate(ring, duration=10, accel_bounds=(-0.1, 0.1), record_every=0.1,
                   initial=InitialCondition(dip=3.0))
    assert res.acceleration.min() >= -0.1 and res.acceleration.max() <= 0.1
    assert res.stats.accel_clamped[0] > 0


def test_bad_parameters():
    ring = small_ring()
    with pytest.raises(ParameterError, match="'duration'"):
        simulate(ring, duration=1.05, dt=0.1)
    with pytest.raises(ParameterError, match="unknown scheme"):
        simulate(ring, duration=1, scheme="rk4")
    with pytest.raises(ParameterError, match="'ttc_thresholds'"):
        simulate(ring, duration=1, ttc_thresholds=[2.0, 1.0])


# -- schedules
# -------------------------------------------------------------------------------------------------


def test_piecewise_uniform_schedule_deterministic_and_bounded():
    rings = [small_ring(attack="type1", attack_params={"delta": 0.0})] * 2
    sch = PiecewiseUniformSchedule(lo=-0.05, hi=0.05, hold=5.0, start=10.0, stop=40.0)
    a = simulate(rings, duration=60, schedule=sch, seed=7)
    b = simulate(rings, duration=60, schedule=sch, seed=7)
    c = simulate(rings, duration=60, schedule=sch, seed=8)
    np.testing.assert_array_equal(a.final_position, b.final_position)
    assert not np.array_equal(a.final_position, c.final_position)
    vals = sch._values(12.0, sch._key(12.0, 120), (2, 10), np.zeros((2, 10)), 7)
    assert vals.min() >= -0.05 and vals.max() <= 0.05
    assert sch._key(5.0, 50) is None and sch._key(40.0, 400) is None


def test_constant_schedule_equals_parameter_and_start_stop():
    # ConstantSchedule(value=d) reproduces a ring built with delta=d; before 'start' the gain is 0.
    # (explicit initial speed: the default, v*, is computed from the ring's own parameters)
    ic = InitialCondition(speed=12.0)
    base = small_ring(attack="type1", attack_params={"delta": 0.0})
    direct = simulate(small_ring(attack="type1", attack_params={"delta": 0.05}), duration=30, initial=ic)
    sched = simulate(base, duration=30, schedule=ConstantSchedule(value=0.05), initial=ic)
    np.testing.assert_array_equal(direct.final_position, sched.final_position)
    late = simulate(base, duration=30, schedule=ConstantSchedule(value=0.05, start=30.0), initial=ic)
    none = simulate(base, duration=30, initial=ic)
    np.testing.assert_array_equal(late.final_position, none.final_position)


def test_callable_schedule_and_domain_check():
    ring = small_ring(attack="type2", attack_params={"delta1": 0.0, "delta2": 0.0})
    res = simulate(ring, duration=5, schedule=CallableSchedule(param="delta1", func=lambda t: 0.1 * t))
    assert np.all(np.isfinite(res.final_position))
    # a constant callable acts exactly like building the ring with that gain
    ic = InitialCondition(speed=10.0, dip=0.5)
    direct = simulate(small_ring(attack="type2", attack_params={"delta1": 0.05, "delta2": 0.0}), duration=20,
                      initial=ic)
    called = simulate(ring, duration=20, schedule=CallableSchedule(param="delta1", func=lambda t: 0.05), initial=ic)
    np.testing.assert_array_equal(direct.final_position, called.final_position)
    with pytest.raises(ParameterError, match="'delta1' parameter"):
        simulate(ring, duration=5, schedule=CallableSchedule(param="delta1", func=lambda t: -1.5))
    with pytest.raises(ParameterError, match="no attacked vehicle"):
        simulate(small_ring(), duration=1, schedule=ConstantSchedule(value=0.1))


# -- streaming statistics ------------------------------------------------------------------------------------


@pytest.mark.parametrize("engine", ENGINES)
def test_streaming_ttc_counts_match_recorded_trajectories(engine):
    # Independent computation: TTC from the recorded gap and speed at every step (record_every = dt).
    from stabtools.sim.metrics import ttc

    ring = small_ring(attack="type1", attack_params={"delta": 0.1})
    res = simulate(ring, duration=80, record_every=0.1, warmup=20.0, initial=InitialCondition(dip=3.0),
                   engine=engine)
    assert not res.collided[0] and res.engine == engine
    v = res.speed[0]
    dv = np.roll(v, 1, axis=1) - v
    tt = ttc(res.gap[0], dv)[res.times >= 20.0 - 1e-9]
    expected = [(tt < thr).sum() for thr in res.stats.ttc_thresholds]
    np.testing.assert_array_equal(res.stats.ttc_below[0], expected)
    assert res.stats.samples[0] == tt.size
    followers = np.array([i for i in range(10) if ring.vehicles[i - 1].label == "attacked ACC"])
    ttf = tt[:, followers]
    np.testing.assert_array_equal(res.stats.ttc_below_followers[0],
                                  [(ttf < thr).sum() for thr in res.stats.ttc_thresholds])
    assert res.stats.samples_followers[0] == ttf.size
    # speed std and mean speed from the same records
    np.testing.assert_allclose(res.stats.speed_std[0], np.std(v[::10], axis=1), atol=1e-12)
    np.testing.assert_allclose(res.stats.mean_speed[0], v[res.times >= 20.0 - 1e-9].mean(), rtol=1e-12)
    assert res.stats.min_gap[0] == pytest.approx(res.gap[0].min())


def test_subnormal_dt_sampling_period_is_capped_not_an_overflow():
    # found by the reliability bench (seed 0): stats_every / 5e-324 s = inf raised OverflowError in round();
    # a period beyond any run is capped at 2**53 steps (only t = 0 sampled), as for huge periods
    from stabtools.sim.api import _stride

    assert _stride(1.0, 5e-324, "stats_every") == 2**53
    assert _stride(1e40, 0.1, "record_every") == 2**53
    assert _stride(1.0, 0.1, "stats_every") == 10
