"""Energy and fuel accumulated inside the simulator's time loop (``simulate(..., energy=...)``).

References are independent computations: :func:`~stabtools.sim.energy.energy_from_trajectory` on a
trajectory recorded at every step, the constant-speed closed forms written out by hand in
``tests/test_energy.py``, and the numpy engine for the compiled (C) kernel; the numba kernel's energy is
checked against numpy in tests/test_kernel.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from stabtools.core.errors import ParameterError
from stabtools.linear.ring import ACC, ATTACKED, HDV, mixed_ring
from stabtools.sim.api import ConstantSchedule, InitialCondition, PiecewiseUniformSchedule, simulate
from stabtools.sim.ckernel import c_available
from stabtools.sim.energy import energy_from_trajectory, get_energy_model
from stabtools.studies.paper_ring import paper_ring
from tests.test_energy import _cpem_constant, _cpfm_constant

MODELS = ("vt-cpem", "vt-cpfm")
N = 20
#: the paper report's perturbation (reports/paper.toml [simulation]): equilibrium start, 1 m/s dip of vehicle 0
PAPER_IC = InitialCondition(kind="equilibrium", dip=1.0)
needs_c = pytest.mark.skipif(not c_available(), reason="no C compiler (cc, gcc or clang) on PATH")


def small_batch():
    """Stable, oscillating and collided rings of 20 vehicles (the last one collides)."""
    return [
        mixed_ring(N, 700.0),
        mixed_ring(N, 700.0, attack="type1", attack_params={"delta": 0.1}),
        mixed_ring(N, 650.0, attack="type2", attack_params={"delta1": 0.4, "delta2": -0.3}),
        mixed_ring(N, 300.0, attack="type1", attack_params={"delta": 0.3}),  # collides
    ]


def _rel(a, b):
    return np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300))


# ----------------------------------------------------------------------------------- engines agree

@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("scheme", ["euler", "ballistic"])
@needs_c
def test_engines_agree(model, scheme):
    rings = small_batch()
    kw = dict(duration=150.0, dt=0.1, scheme=scheme, initial=InitialCondition(dip=2.0), energy=model,
              warmup=20.0, check_dt=False)
    ref, res = simulate(rings, engine="numpy", **kw), simulate(rings, engine="c", **kw)
    assert res.engine == "c" and res.collided[-1] and ref.collided[-1]
    assert _rel(res.energy.total, ref.energy.total) <= 1e-9
    assert _rel(res.energy.distance, ref.energy.distance) <= 1e-9
    np.testing.assert_array_equal(res.energy.time, ref.energy.time)


@needs_c
@pytest.mark.parametrize("model", MODELS)
def test_engines_agree_under_schedules(model):
    """The kernel runs in chunks between schedule changes; the energy sums continue across them."""
    rings = small_batch()[:3]
    for sched in (PiecewiseUniformSchedule(param="delta", lo=-0.1, hi=0.2, hold=5.0, start=10.0),
                  ConstantSchedule(param="delta", value=0.08, start=20.0, stop=80.0)):
        rr = [r for r in rings if any(v.model.attack is not None and "delta" in v.model.param_names
                                      for v in r.vehicles)]
        kw = dict(duration=100.0, schedule=sched, initial=InitialCondition(dip=1.0), energy=model)
        ref, res = simulate(rr, engine="numpy", **kw), simulate(rr, engine="c", **kw)
        assert _rel(res.energy.total, ref.energy.total) <= 1e-9


# -------------------------------------------------------------- independent trajectory computation

@pytest.mark.parametrize("engine", ["numpy", "c"])
@pytest.mark.parametrize("model", MODELS)
def test_in_loop_equals_trajectory(model, engine):
    if engine == "c" and not c_available():
        pytest.skip("no C compiler")
    rings = small_batch()
    dt, duration, warmup = 0.1, 120.0, 5.0
    res = simulate(rings, duration=duration, dt=dt, record_every=dt, initial=InitialCondition(dip=2.0),
                   warmup=warmup, energy=model, engine=engine, check_dt=False)
    assert res.collided.tolist() == [False, False, False, True]
    n_steps = res.n_steps
    t = res.times[:n_steps]  # left points of the steps
    active = (t >= warmup - 1e-9)[None, :, None] & (t[None, :, None] < np.where(
        res.collided, res.collision_time, np.inf)[:, None, None] - 1e-9)
    active = np.broadcast_to(active, res.speed[:, :n_steps].shape)
    ref = energy_from_trajectory(np.moveaxis(res.speed[:, :n_steps], 1, 0),
                                 np.moveaxis(res.acceleration[:, :n_steps], 1, 0), dt, model,
                                 active=np.moveaxis(active, 1, 0))
    np.testing.assert_allclose(res.energy.total, ref.total, rtol=1e-9)
    np.testing.assert_allclose(res.energy.distance, ref.distance, rtol=1e-9)
    np.testing.assert_allclose(res.energy.time, ref.time, rtol=1e-9)
    assert res.energy.time[0, 0] == pytest.approx(duration - warmup)
    assert res.energy.time[3, 0] == pytest.approx(max(0.0, res.collision_time[3] - warmup))


def test_measure_window_sets_the_energy_interval():
    ring = mixed_ring(N, 700.0)
    res = simulate(ring, duration=60.0, measure=(10.0, 40.0), energy="vt-cpem", initial=InitialCondition(dip=1.0))
    np.testing.assert_allclose(res.energy.time, 30.0)


# ---------------------------------------------------------------------------------- closed forms

@pytest.mark.parametrize("engine", ["numpy", "c"])
@pytest.mark.parametrize("model, closed", [("vt-cpem", _cpem_constant), ("vt-cpfm", _cpfm_constant)])
def test_equilibrium_ring_is_the_constant_speed_closed_form(model, closed, engine):
    if engine == "c" and not c_available():
        pytest.skip("no C compiler")
    ring = paper_ring()
    res = simulate(ring, duration=100.0, initial=InitialCondition(kind="equilibrium"), energy=model,
                   engine=engine, stats_every=None)
    v_star = res.final_speed[0, 0]
    np.testing.assert_allclose(res.final_speed, v_star, rtol=1e-12)  # it stays at equilibrium
    np.testing.assert_allclose(res.energy.total[0], closed(v_star) * 100.0, rtol=1e-9)
    np.testing.assert_allclose(res.energy.distance[0], v_star * 100.0, rtol=1e-9)
    summ = res.energy_summary()
    scale = 1.0 if model == "vt-cpfm" else 1 / 3.6e6
    assert summ["ring"]["per_100km"] == pytest.approx(closed(v_star) / v_star * 1e5 * scale, rel=1e-9)
    assert set(summ["classes"]) == {HDV, ACC}
    assert summ["classes"][HDV]["vehicles"] == 32 and summ["classes"][ACC]["vehicles"] == 8


# -------------------------------------------------------------------------- oscillation costs more

@pytest.mark.parametrize("model", MODELS)
def test_oscillating_paper_ring_uses_more_than_equilibrium_at_the_same_mean_speed(model):
    """The unstable Type I ring (δ = 0.10, the paper's degrading attack) oscillates; per km it costs more than
    the same vehicles driving at its own mean speed (the equilibrium ring at that speed: the closed form)."""
    dt, warmup = 0.1, 100.0
    res = simulate(paper_ring("type1", {"delta": 0.10}), duration=300.0, dt=dt, warmup=warmup,
                   initial=PAPER_IC, energy=model)
    assert not res.collided[0]
    assert res.stats.speed_std[0, -1] > 1.0  # oscillating (grown from the 1 m/s dip)
    e = res.energy_of(0)
    v_bar = e.distance.sum() / e.time.sum()  # mean speed over the window, every vehicle
    closed = _cpem_constant if model == "vt-cpem" else _cpfm_constant
    scale = 1.0 if model == "vt-cpfm" else 1 / 3.6e6
    const_per_100km = closed(v_bar) / v_bar * 1e5 * scale
    excess = res.energy_summary()["ring"]["per_100km"] / const_per_100km - 1.0
    assert excess > 0.03  # measured at v_bar = 15.47 m/s: +6.9 % (vt-cpem), +8.7 % (vt-cpfm)
    # (a simulated equilibrium ring reproduces the closed form exactly:
    # test_equilibrium_ring_is_the_constant_speed_closed_form)


def test_attack_raises_energy_on_the_paper_ring():
    """δ = 0.10 vs δ = 0 (same perturbation, one batch): more energy per km for the ring and every class."""
    rings = [paper_ring(), paper_ring("type1", {"delta": 0.10})]
    res = simulate(rings, duration=300.0, warmup=100.0, initial=PAPER_IC, energy="vt-cpem")
    change = res.energy_change(res, scenario=1, reference_scenario=0)
    assert set(change) == {"ring", HDV, ACC, ATTACKED}
    assert all(v > 0.05 for v in change.values())
    assert res.energy_change(res, 0, 0) == {"ring": 0.0, HDV: 0.0, ACC: 0.0}


# ------------------------------------------------------------------------------- no effect, errors

@pytest.mark.parametrize("engine", ["numpy", "c"])
def test_no_energy_no_effect(engine):
    if engine == "c" and not c_available():
        pytest.skip("no C compiler")
    rings = small_batch()
    kw = dict(duration=60.0, record_every=1.0, initial=InitialCondition(dip=2.0), engine=engine, check_dt=False)
    a, b = simulate(rings, **kw), simulate(rings, energy="vt-cpfm", **kw)
    assert a.energy is None and b.energy is not None
    for f in ("final_position", "final_speed", "position", "speed", "gap", "acceleration", "collision_time"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    for f in ("ttc_below", "min_gap", "speed_std", "mean_speed", "speed_clamped"):
        np.testing.assert_array_equal(getattr(a.stats, f), getattr(b.stats, f), err_msg=f)
    sa, sb = a.summary(0), b.summary(0)
    assert "energy" not in sa and sb.pop("energy")["model"] == "vt-cpfm"
    assert repr(sa) == repr(sb)  # NaN entries compare equal in their repr


def test_model_object_and_errors():
    ring = mixed_ring(N, 700.0)
    heavy = get_energy_model("vt-cpem", mass=3000.0)
    a = simulate(ring, duration=20.0, energy="vt-cpem")
    b = simulate(ring, duration=20.0, energy=heavy)
    assert (b.energy.total > a.energy.total).all()
    with pytest.raises(ParameterError, match="unknown energy model 'vt-cpx'"):
        simulate(ring, duration=10.0, energy="vt-cpx")
    with pytest.raises(ParameterError, match="The 'energy' parameter must be None, an energy model"):
        simulate(ring, duration=10.0, energy=3)
    plain = simulate(ring, duration=10.0)
    with pytest.raises(ParameterError, match="no energy figures"):
        plain.energy_summary()
    with pytest.raises(ParameterError, match="reference uses model"):
        a.energy_change(simulate(ring, duration=20.0, energy="vt-cpfm"))
