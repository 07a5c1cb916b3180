"""The C kernel's lane section (:mod:`stabtools.sim.clanes`): runs of ``LANES`` rings with the same law layout,
side by side in vector lanes, double-buffered, with their rare work after the pass.

Reference throughout: the numpy engine (``engine="numpy"``), bit for bit (every law here is correctly rounded),
on batches large enough that the lanes run (``LANES`` or more rings of one layout), with leftover rings, other
layouts between them and collisions, so both the lanes and the ring loop run in the same call.  The second
parametrisation of each test (another scheme, bounds, energy model, ring size or random case) is marked slow:
CI runs it (``-m slow``), the default suite keeps one of each.
"""

from __future__ import annotations

import numpy as np
import pytest

from stabtools.core.errors import SimulationError
from stabtools.linear.ring import Ring, Vehicle, mixed_ring
from stabtools.models.laws import custom_model, idm
from stabtools.sim.api import ConstantSchedule, InitialCondition, PiecewiseUniformSchedule, simulate
from stabtools.sim.ckernel import c_available
from stabtools.sim.clanes import LANES

pytestmark = pytest.mark.skipif(not c_available(), reason="no C compiler (cc, gcc or clang)")

from tests.test_ckernel import (  # noqa: E402
    EXACT_KW, LINEAR_ACC, N, assert_same, exact_batch, random_kinds, random_run)


def lane_batch(reps: int = LANES + 2):
    """Each ring of :func:`exact_batch` ``reps`` times in a row (one run of lanes and a few leftover rings per
    layout), then the first ``LANES - 1`` of each interleaved (no run long enough: the ring loop)."""
    rings = exact_batch()
    return [r for r in rings for _ in range(reps)] + [r for _ in range(LANES - 1) for r in rings[:2]]


def ics_for(rings, **kw):
    return [InitialCondition(seed=k, **kw) for k in range(len(rings))]


@pytest.mark.parametrize("scheme", ["euler", pytest.param("ballistic", marks=pytest.mark.slow)])
def test_lanes_bit_identical_with_clamps_collisions_ttc_and_recording(scheme):
    rings = lane_batch()
    kw = dict(EXACT_KW, initial=ics_for(rings, speed=10.0, gap_noise=0.5, dip=3.0))
    ref = simulate(rings, engine="numpy", scheme=scheme, **kw)
    res = simulate(rings, engine="c", scheme=scheme, **kw)
    reps = LANES + 2
    collided = ref.collided[4 * reps:5 * reps]
    assert collided.all() and not ref.collided[:reps].any()  # a whole run of lanes collides, one does not
    assert ref.stats.speed_clamped.sum() > 0 and ref.stats.accel_clamped.sum() > 0
    assert ref.stats.ttc_below.sum() > 0
    assert_same(ref, res)


@pytest.mark.parametrize("bounds", [pytest.param(None, marks=pytest.mark.slow), (-3.0, 1.5), (0.05, 2.0)])
def test_lanes_without_recording_and_frozen_rings_clamped(bounds):
    # (0.05, 2): nobody can brake, the short rings collide and their zero acceleration is clamped and counted
    rings = lane_batch()
    kw = dict(duration=60.0, accel_bounds=bounds, stats_every=0.5, check_dt=False,
              initial=ics_for(rings, gap_noise=0.4))
    assert_same(simulate(rings, engine="numpy", **kw), simulate(rings, engine="c", **kw))


@pytest.mark.parametrize("case", [0, 1, *(pytest.param(c, marks=pytest.mark.slow) for c in (2, 3))])
def test_lanes_random_settings_bit_identical(case):
    # randomised ring sizes, steps, schemes, clamps, periods, thresholds and windows, as the ring loop's test
    rng = np.random.default_rng(2000 + case)
    m = int(rng.choice([2, 3, 7, 9, 17, 40]))
    # the laws of exact_batch in its order: the same kernel as the tests above
    rings = [mixed_ring(m, float(rng.uniform(12.0, 60.0)) * m, **kw) for kw in random_kinds(rng)
             for _ in range(LANES + 1)]
    kw = random_run(rng, lambda **ic: ics_for(rings, **ic), max_steps=200)
    assert_same(simulate(rings, engine="numpy", **kw), simulate(rings, engine="c", **kw))


def test_lanes_per_vehicle_parameters_schedules_and_chunks():
    # per-vehicle constants (P) differ within and between the rings of a run; a schedule of the attacked rings'
    # delta (D, per scenario) changes every 5 s, so the kernel runs in chunks and the lanes gather and scatter at
    # each; both kinds of ring in one batch (one kernel)
    pv = [Ring(tuple(Vehicle(LINEAR_ACC, {"k1": 0.04 + 0.01 * ((i + b) % 3)}) if i % 2 else Vehicle(idm())
                     for i in range(N)), 700.0 + 10.0 * b) for b in range(LANES + 2)]
    att = [mixed_ring(N, 1000.0, attack="type1", attack_params={"delta": 0.0})] * (LANES + 1)
    rings = pv + att
    for sched, scheme in ((PiecewiseUniformSchedule(param="delta", lo=-0.1, hi=0.1, hold=5.0, per_scenario=True),
                           "euler"),
                          (ConstantSchedule(param="delta", value=0.08, start=20.0, stop=40.0), "ballistic")):
        kw = dict(duration=60.0, schedule=sched, initial=ics_for(rings, gap_noise=0.3), scheme=scheme,
                  check_dt=False, record_every=0.5)
        assert_same(simulate(rings, engine="numpy", **kw), simulate(rings, engine="c", **kw))


@pytest.mark.parametrize("model", ["vt-cpfm", pytest.param("vt-cpem", marks=pytest.mark.slow)])
def test_lanes_energy_bit_identical(model):
    rings = [mixed_ring(N, 900.0, attack="type1", attack_params={"delta": 0.04})] * (LANES + 2)
    kw = dict(duration=60.0, energy=model, measure=(10.0, 50.0), initial=ics_for(rings, dip=2.0, gap_noise=0.2),
              check_dt=False)
    ref, res = simulate(rings, engine="numpy", **kw), simulate(rings, engine="c", **kw)
    assert_same(ref, res)
    assert ref.energy.total.sum() > 0
    for f in ("total", "distance", "time"):
        np.testing.assert_array_equal(getattr(res.energy, f), getattr(ref.energy, f), err_msg=f)


@pytest.mark.parametrize("bounds", [None, (-5.0, 5.0)])
def test_lanes_nonfinite_error_is_the_numpy_engines(bounds):
    # a run of LANES rings whose law turns NaN (ring 3 first: its leader slows most): the same error, step,
    # scenario and vehicle
    bad = custom_model("k*log(s - 20)", {"k": 1.0})  # NaN once a gap drops below 20 m
    good = custom_model("0*s + c", {"c": 0.0})
    rings = [Ring((Vehicle(bad), Vehicle(good)), 60.0)] * (LANES + 1)
    ics = [InitialCondition(speed=5.0, dip=1.0 + 2.0 * (b == 3), dip_vehicle=1) for b in range(LANES + 1)]
    msgs = []
    for engine in ("numpy", "c"):
        with pytest.raises(SimulationError) as exc:
            simulate(rings, duration=20, initial=ics, check_dt=False, accel_bounds=bounds, engine=engine)
        msgs.append(str(exc.value))
    assert msgs[0] == msgs[1]
    assert "scenario 3 " in msgs[0]


def test_lane_section_only_in_the_kernel_of_batches_that_can_fill_it(monkeypatch):
    # the lane section doubles the compile time: a batch of fewer than LANES rings gets the kernel without it
    import stabtools.sim.api as api
    from stabtools.sim.ctemplate import c_text

    seen = []
    real = api.c_loop
    monkeypatch.setattr(api, "c_loop", lambda laws: seen.append(laws) or real(laws))
    ring = mixed_ring(N, 900.0, attack="type1", attack_params={"delta": 0.04})
    for nb in (1, LANES - 1, LANES, 3 * LANES):
        simulate([ring] * nb, duration=2.0, engine="c", check_dt=False)
    assert [laws.lanes for laws in seen] == [False, False, True, True]
    assert "Lanes:" not in c_text(seen[0]) and "Lanes:" in c_text(seen[2])


@pytest.mark.parametrize("m", [129, pytest.param(300, marks=pytest.mark.slow)])
def test_lanes_long_rings_speed_statistics(m):
    # numpy's pairwise sum switches to blocks above 128 values: the lanes' statistics (pairwise_lanes) must
    # follow it lane by lane
    rings = [mixed_ring(m, 35.0 * m, attack="type1", attack_params={"delta": 0.05})] * LANES
    kw = dict(duration=20.0, stats_every=0.3, initial=ics_for(rings, gap_noise=0.5), check_dt=False)
    assert_same(simulate(rings, engine="numpy", **kw), simulate(rings, engine="c", **kw))


def test_infinite_speed_limit_runs_in_the_ring_loop():
    # the lanes flag a clamped or non-finite speed by clip(w) != w, which needs a finite v_max: an infinite one
    # leaves the batch to the ring loop, with the same numbers
    rings = [mixed_ring(N, 900.0, attack="type1", attack_params={"delta": 0.04})] * LANES
    kw = dict(duration=30.0, v_max=float("inf"), initial=ics_for(rings, gap_noise=0.5), check_dt=False)
    assert_same(simulate(rings, engine="numpy", **kw), simulate(rings, engine="c", **kw))
