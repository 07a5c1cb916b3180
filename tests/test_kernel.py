"""The compiled (numba) ring kernel against the numpy engine, the independent reference.

Every reference number here comes from ``simulate(..., engine="numpy")`` on the same input (the numpy engine is
tested on its own in tests/test_simulate.py).  Laws built only from correctly rounded operations (+ − × ÷, sqrt,
max/min) must agree bit for bit; laws with tanh (OVM, FVDM, a saturating custom ACC) use the C library's tanh in
the kernel and numpy's SIMD tanh in the reference, so there the bound is the issue's: speeds within 1e-9 m/s
after 300 s on stable rings, identical collision steps and clamp counts.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("numba")

from stabtools.core.errors import ParameterError  # noqa: E402
from stabtools.linear.ring import mixed_ring  # noqa: E402
from stabtools.models.laws import custom_model, fvdm, idm, ovm, ovrv  # noqa: E402
from stabtools.sim.api import (  # noqa: E402
    CallableSchedule,
    ConstantSchedule,
    InitialCondition,
    PiecewiseUniformSchedule,
    simulate,
)

N = 20
LINEAR_ACC = custom_model("k1*(s - eta - tau*v) + k2*dv", {"k1": 0.05, "k2": 0.1, "eta": 21.51, "tau": 2.5})
TANH_ACC = custom_model("a_max*tanh((k1*(s - s0 - h*v) + k2*dv)/a_max)",
                        {"a_max": 2.0, "k1": 0.2, "k2": 0.4, "s0": 2.0, "h": 1.5})


def exact_batch():
    """Correctly rounded laws only: IDM, OVRV, Type I/II/combined attacks, a linear custom ACC; one collides."""
    return [
        mixed_ring(N, 1300.0, attack="type1", attack_params={"delta": 0.05}),
        mixed_ring(N, 900.0, attack="type2", attack_params={"delta1": 0.4, "delta2": -0.3}),
        mixed_ring(N, 1100.0, attack="combined", attack_params={"delta": 0.02, "delta1": 0.1, "delta2": 0.1}),
        mixed_ring(N, 1000.0, acc=LINEAR_ACC, acc_every=2),
        mixed_ring(N, 300.0, attack="type1", attack_params={"delta": 0.3}),  # collides
        mixed_ring(N, 1300.0, acc_every=0, hdv=idm()),
    ]


def tanh_batch():
    return [
        mixed_ring(N, 1000.0, hdv=ovm(), acc=ovrv()),
        mixed_ring(N, 1000.0, hdv=fvdm(), attack="type1", attack_params={"delta": 0.02}),
        mixed_ring(N, 1000.0, hdv=idm(), acc=TANH_ACC, acc_every=2),
        mixed_ring(N, 600.0, hdv=ovm(), attack="type2", attack_params={"delta1": 0.3, "delta2": 0.2}),
    ]


def assert_same(ref, res, *, atol=0.0):
    assert res.engine == "numba" and ref.engine == "numpy"
    for f in ("final_position", "final_speed", "position", "speed", "gap", "acceleration"):
        a, b = getattr(ref, f), getattr(res, f)
        if a is None:
            assert b is None
        elif atol == 0:
            np.testing.assert_array_equal(b, a, err_msg=f)
        else:
            scale = 1e3 if f in ("final_position", "position", "gap") else 1.0  # positions: 1e-6 m
            np.testing.assert_allclose(b, a, rtol=0, atol=atol * scale, err_msg=f)
    np.testing.assert_array_equal(res.collided, ref.collided)
    np.testing.assert_array_equal(res.collision_time, ref.collision_time)  # identical collision steps
    for f in ("speed_clamped", "accel_clamped", "samples", "samples_followers", "window_samples"):
        np.testing.assert_array_equal(getattr(res.stats, f), getattr(ref.stats, f), err_msg=f)
    if atol == 0:
        assert res.collisions == ref.collisions
        for f in ("ttc_below", "ttc_below_followers", "min_gap", "speed_std", "amplitude_max", "mean_speed"):
            np.testing.assert_array_equal(getattr(res.stats, f), getattr(ref.stats, f), err_msg=f)


@pytest.mark.parametrize("scheme", ["euler", "ballistic"])
def test_exact_laws_bit_identical(scheme):
    rings = exact_batch()
    # v_max = 14 m/s below the long rings' equilibrium speeds: the speed clamp acts
    kw = dict(duration=300.0, scheme=scheme, record_every=1.0, accel_bounds=(-3.0, 1.5), v_max=14.0,
              initial=InitialCondition(speed=10.0, gap_noise=0.5, dip=3.0), check_dt=False)
    ref = simulate(rings, engine="numpy", **kw)
    res = simulate(rings, engine="numba", **kw)  # every operation is correctly rounded: bit-identical
    assert ref.collided[4] and not ref.collided[0]
    assert ref.stats.speed_clamped.sum() > 0 and ref.stats.accel_clamped.sum() > 0
    assert_same(ref, res)


@pytest.mark.parametrize("m", [129, 300, 1100])
def test_long_rings_speed_statistics_bit_identical(m):
    # rows over 128 vehicles take numpy's pairwise recursion (1100: three levels); the kernel walks it with a
    # stack and must give numpy's own sums (speed_std, amplitude) to the last bit (independent: numpy engine)
    ring = mixed_ring(m, 30.0 * m, attack="type1", attack_params={"delta": 0.05})
    kw = dict(duration=20.0, initial=InitialCondition(gap_noise=0.5, dip=2.0), check_dt=False)
    ref = simulate(ring, engine="numpy", **kw)
    res = simulate(ring, engine="numba", **kw)
    assert np.all(np.isfinite(ref.stats.speed_std)) and np.all(ref.stats.speed_std > 0)
    assert_same(ref, res)


@pytest.mark.parametrize("scheme", ["euler", "ballistic"])
def test_tanh_laws_within_1e9(scheme):
    rings = tanh_batch()
    kw = dict(duration=300.0, scheme=scheme, record_every=5.0, accel_bounds=(-3.0, 1.5),
              initial=InitialCondition(speed=8.0, gap_noise=0.3), check_dt=False)
    ref = simulate(rings, engine="numpy", **kw)
    auto = simulate(rings, engine="auto", **kw)
    assert auto.engine == "numpy" and "tanh" in auto.engine_note  # auto keeps the reference for these laws
    res = simulate(rings, engine="numba", **kw)
    assert_same(ref, res, atol=1e-9)


def test_piecewise_uniform_and_constant_schedules():
    rings = [mixed_ring(N, 1000.0, attack="type1", attack_params={"delta": 0.0})] * 3
    ics = [InitialCondition(gap_noise=0.3, seed=k) for k in range(3)]
    for sched in (PiecewiseUniformSchedule(param="delta", lo=-0.1, hi=0.2, hold=5.0, start=10.0),
                  PiecewiseUniformSchedule(param="delta", lo=-0.1, hi=0.1, hold=2.5, per_scenario=True),
                  ConstantSchedule(param="delta", value=0.08, start=20.0, stop=150.0)):
        kw = dict(duration=200.0, schedule=sched, record_every=0.5, initial=ics, scheme="ballistic")
        assert_same(simulate(rings, engine="numpy", **kw), simulate(rings, engine="numba", **kw))


def test_type2_schedule_on_two_gains():
    rings = [mixed_ring(N, 900.0, attack="type2", attack_params={"delta1": 0.0, "delta2": 0.0})] * 2
    sched = [PiecewiseUniformSchedule(param="delta1", lo=-0.2, hi=0.5, hold=4.0),
             ConstantSchedule(param="delta2", value=-0.3, start=30.0)]
    kw = dict(duration=150.0, schedule=sched, stats_every=0.5, initial=InitialCondition(gap_noise=0.2), check_dt=False)
    assert_same(simulate(rings, engine="numpy", **kw), simulate(rings, engine="numba", **kw))


def test_callable_schedule_falls_back_and_says_so():
    ring = mixed_ring(N, 1000.0, attack="type1", attack_params={"delta": 0.0})
    sched = CallableSchedule(param="delta", func=lambda t: 0.01)
    res = simulate(ring, duration=5.0, schedule=sched)
    assert res.engine == "numpy" and "CallableSchedule" in res.engine_note
    with pytest.raises(ParameterError, match="engine='numba' cannot run"):
        simulate(ring, duration=5.0, schedule=sched, engine="numba")
    with pytest.raises(ParameterError, match="unknown engine 'fast'"):
        simulate(ring, duration=5.0, engine="fast")


def test_float32_recording_and_memory_is_per_recorded_sample():
    ring = mixed_ring(N, 1000.0)
    res = simulate([ring] * 2, duration=100.0, record_every=10.0, record_dtype="float32")
    assert res.speed.dtype == np.float32 and res.speed.shape == (2, 11, N)  # O(batch × m × samples)
    ref = simulate([ring] * 2, duration=100.0, record_every=10.0, engine="numpy")
    np.testing.assert_array_equal(res.speed, ref.speed.astype(np.float32))


def test_auto_compiles_a_new_kernel_only_for_large_runs(monkeypatch):
    # engine="auto": an uncompiled kernel (numba compilation takes ~30 s once per law set) is built only when
    # the run has at least AUTO_COMPILE_WORK vehicle-steps; smaller runs take numpy and say why.
    import stabtools.sim.api as api

    rings = exact_batch()[:1]
    monkeypatch.setattr(api, "kernel_is_compiled", lambda laws: False)
    small = simulate(rings, duration=10.0, engine="auto", check_dt=False)
    assert small.engine == "numpy" and "not compiled yet" in small.engine_note
    monkeypatch.setattr(api, "AUTO_COMPILE_WORK", 1.0)
    big = simulate(rings, duration=10.0, engine="auto", check_dt=False)
    assert big.engine == "numba"
    monkeypatch.setattr(api, "AUTO_COMPILE_WORK", 2e8)
    # many steps of a small ring: numpy's per-step overhead, not the vehicle-steps, decides (10 s / 0.1 s = 100
    # steps here; the threshold lowered to 50 steps stands in for 3e5)
    monkeypatch.setattr(api, "AUTO_COMPILE_STEPS", 50)
    assert simulate(rings, duration=10.0, engine="auto", check_dt=False).engine == "numba"
    monkeypatch.setattr(api, "AUTO_COMPILE_STEPS", 3e5)
    monkeypatch.setattr(api, "kernel_is_compiled", lambda laws: True)
    assert simulate(rings, duration=10.0, engine="auto", check_dt=False).engine == "numba"


@pytest.mark.parametrize("engine", ["numpy", "numba"])
def test_streamed_recording_equals_in_memory(engine, tmp_path, monkeypatch):
    # Reference: the same run recorded in memory (the streamed files must hold exactly those samples).  A chunk
    # of 3 samples forces many flushes, one of them partial, with a collided scenario among the rings.
    import stabtools.sim.engine as engine_mod

    rings = exact_batch()
    kw = dict(duration=60.0, record_every=0.7, initial=InitialCondition(gap_noise=0.5), record_dtype="float32",
              check_dt=False, engine=engine)
    ref = simulate(rings, **kw)
    assert ref.collided.any()
    per_sample = 4 * len(rings) * N * 4
    monkeypatch.setattr(engine_mod, "STREAM_CHUNK_BYTES", 3 * per_sample)
    res = simulate(rings, record_to=tmp_path / "rec", **kw)
    for f, name in zip(("position", "speed", "gap", "acceleration"), engine_mod.RECORD_FILES, strict=True):
        arr = getattr(res, f)
        assert isinstance(arr, np.memmap) and arr.shape == ref.speed.shape and arr.dtype == np.float32
        np.testing.assert_array_equal(arr, getattr(ref, f), err_msg=f)
        np.testing.assert_array_equal(np.load(tmp_path / "rec" / name), getattr(ref, f), err_msg=name)
    np.testing.assert_array_equal(res.final_speed, ref.final_speed)


def test_record_to_needs_record_every(tmp_path):
    with pytest.raises(ParameterError, match="'record_to'"):
        simulate(exact_batch()[:1], duration=1.0, record_to=tmp_path)


def test_frozen_scenarios_clamped_like_numpy_when_zero_is_outside_the_bounds():
    # accel_bounds = (0.05, 2): nobody can brake, the short rings collide; the numpy engine then clamps (and
    # counts) the frozen scenarios' zero acceleration every step.  The kernel skips frozen rings but must count
    # the same.
    rings = exact_batch()
    kw = dict(duration=60.0, accel_bounds=(0.05, 2.0), record_every=1.0, check_dt=False)
    ref = simulate(rings, engine="numpy", **kw)
    assert ref.collided.any() and ref.stats.accel_clamped[ref.collided].min() > 0
    assert_same(ref, simulate(rings, engine="numba", **kw))


@pytest.mark.parametrize("bounds", [None, (-5.0, 5.0)])
def test_nonfinite_state_error_is_the_numpy_engines(bounds):
    # The kernel runs ring by ring; the error must still be the one the numpy engine raises (lowest phase,
    # then lowest slot).  With accel_bounds the NaN acceleration is caught as such, else as a NaN speed.
    from stabtools.core.errors import SimulationError
    from stabtools.linear.ring import Ring, Vehicle

    bad = custom_model("k*log(s - 20)", {"k": 1.0})  # NaN once a gap drops below 20 m
    good = custom_model("0*s + c", {"c": 0.0})
    rings = [Ring((Vehicle(good), Vehicle(good)), 60.0), Ring((Vehicle(bad), Vehicle(good)), 60.0),
             Ring((Vehicle(good), Vehicle(bad)), 60.0)]
    ics = [InitialCondition(speed=5.0), InitialCondition(speed=5.0, dip=5.0, dip_vehicle=0),
           InitialCondition(speed=5.0, dip=5.0, dip_vehicle=1)]
    msgs = []
    for engine in ("numpy", "numba"):
        with pytest.raises(SimulationError) as exc:
            simulate(rings, duration=10, initial=ics, check_dt=False, accel_bounds=bounds, engine=engine)
        msgs.append(str(exc.value))
    assert msgs[0] == msgs[1]
    assert ("acceleration" if bounds else "speed") in msgs[0]


def test_eager_compiles_whatever_the_size_and_keeps_auto_s_exactness_rule(monkeypatch):
    # engine="eager" (the report's runs): the kernel even for a small run whose kernel "is not compiled yet"
    # (auto takes numpy there, test above), the same floats as numpy; laws with inexact operations still run
    # the numpy reference, as under auto.
    import stabtools.sim.api as api

    rings = exact_batch()[:1]
    monkeypatch.setattr(api, "kernel_is_compiled", lambda laws: False)
    eager = simulate(rings, duration=10.0, engine="eager", check_dt=False)
    assert eager.engine == "numba"
    assert_same(simulate(rings, duration=10.0, engine="numpy", check_dt=False), eager)
    tanh = simulate(tanh_batch()[:1], duration=5.0, engine="eager", check_dt=False,
                    initial=InitialCondition(speed=8.0, gap_noise=0.3))
    assert tanh.engine == "numpy" and "tanh" in tanh.engine_note
