"""The numba ring kernel (the fallback compiled engine) and the engine choice of ``simulate``.

Reference numbers come from ``simulate(..., engine="numpy")`` on the same input (the numpy engine is tested on
its own in tests/test_simulate.py) and from the C kernel (tested against numpy in tests/test_ckernel.py, which
holds the full set of bit-identity tests).  numba is tested on a representative subset that compiles one numba
kernel (the laws of ``exact_batch``, float64 recording; cold CI pays ~15 s per numba kernel): bit-identical to
numpy and to the C kernel with clamps, a collision, TTC, schedules-free chunks of a streamed recording and
energy.  The engine-choice tests monkeypatch whether a kernel "is compiled" and whether a compiler exists.
"""

from __future__ import annotations

import numpy as np
import pytest

from stabtools.core.errors import ParameterError
from stabtools.linear.ring import mixed_ring
from stabtools.sim.api import CallableSchedule, InitialCondition, simulate
from stabtools.sim.ckernel import c_available
from stabtools.sim.kernel import KernelUnavailable, numba_available
from tests.test_ckernel import EXACT_KW, N, assert_same, exact_batch, tanh_batch

needs_numba = pytest.mark.skipif(not numba_available(), reason="numba is not installed")
needs_c = pytest.mark.skipif(not c_available(), reason="no C compiler (cc, gcc or clang) on PATH")


@needs_numba
@pytest.mark.parametrize("scheme", ["euler", "ballistic"])
def test_numba_exact_laws_bit_identical_to_numpy_and_c(scheme):
    rings = exact_batch()
    ref = simulate(rings, engine="numpy", scheme=scheme, **EXACT_KW)
    res = simulate(rings, engine="numba", scheme=scheme, **EXACT_KW)  # correctly rounded: bit-identical
    assert ref.collided[4] and not ref.collided[0]
    assert ref.stats.speed_clamped.sum() > 0 and ref.stats.accel_clamped.sum() > 0
    assert_same(ref, res, engine="numba")
    if c_available():
        assert_same(res, simulate(rings, engine="c", scheme=scheme, **EXACT_KW), ref_engine="numba")


@needs_numba
def test_numba_streamed_recording_and_energy(tmp_path, monkeypatch):
    # the same kernel in chunks (a streamed recording flushed every 3 samples, one partial) with energy on:
    # equal to its in-memory run and to the numpy engine (energy through VT-CPEM's exp: within 1e-9 relative)
    import stabtools.sim.engine as engine_mod

    rings = exact_batch()
    kw = dict(duration=60.0, record_every=0.7, initial=InitialCondition(gap_noise=0.5), check_dt=False,
              energy="vt-cpem", warmup=5.0)
    ref = simulate(rings, engine="numpy", **kw)
    mem = simulate(rings, engine="numba", **kw)
    assert ref.collided.any()
    assert_same(ref, mem, engine="numba")
    np.testing.assert_allclose(mem.energy.total, ref.energy.total, rtol=1e-9, atol=0)
    np.testing.assert_array_equal(mem.energy.distance, ref.energy.distance)  # no exp: bit-identical
    monkeypatch.setattr(engine_mod, "STREAM_CHUNK_BYTES", 3 * 4 * len(rings) * N * 8)
    res = simulate(rings, engine="numba", record_to=tmp_path / "rec", **kw)
    for f in ("position", "speed", "gap", "acceleration"):
        assert isinstance(getattr(res, f), np.memmap)
        np.testing.assert_array_equal(getattr(res, f), getattr(mem, f), err_msg=f)
    np.testing.assert_array_equal(res.energy.total, mem.energy.total)


def test_callable_schedule_falls_back_and_says_so():

    ring = mixed_ring(N, 1000.0, attack="type1", attack_params={"delta": 0.0})
    sched = CallableSchedule(param="delta", func=lambda t: 0.01)
    res = simulate(ring, duration=5.0, schedule=sched)
    assert res.engine == "numpy" and "CallableSchedule" in res.engine_note
    with pytest.raises(ParameterError, match="engine='numba' cannot run"):
        simulate(ring, duration=5.0, schedule=sched, engine="numba")
    with pytest.raises(ParameterError, match="unknown engine 'fast'"):
        simulate(ring, duration=5.0, engine="fast")


def _no_compiler(laws):
    raise KernelUnavailable("no C compiler (stand-in)")


@needs_c
def test_auto_compiles_a_new_kernel_only_for_large_runs(monkeypatch):
    # engine="auto": an uncompiled C kernel (~1.5 s to build once per law set) is built only when the run has
    # at least AUTO_C_COMPILE_WORK vehicle-steps or AUTO_C_COMPILE_STEPS steps; smaller runs take numpy and say
    # why.  The thresholds are lowered to stand in for the real ones (10 s / 0.1 s = 100 steps × 120 vehicles).
    import stabtools.sim.api as api

    rings = exact_batch()
    kw = dict(duration=10.0, engine="auto", check_dt=False)
    monkeypatch.setattr(api, "c_kernel_is_compiled", lambda laws: False)
    monkeypatch.setattr(api, "c_kernel_requested_before", lambda laws: False)  # every call a first request
    monkeypatch.setattr(api, "kernel_is_compiled", lambda laws: False)
    small = simulate(rings, **kw)
    assert small.engine == "numpy" and "c kernel for these laws is not compiled yet" in small.engine_note
    assert "numba kernel for these laws is not compiled yet" in small.engine_note
    monkeypatch.setattr(api, "AUTO_C_COMPILE_WORK", 1.0)
    assert simulate(rings, **kw).engine == "c"
    monkeypatch.setattr(api, "AUTO_C_COMPILE_WORK", 1.5e7)
    monkeypatch.setattr(api, "AUTO_C_COMPILE_STEPS", 50)  # many steps of a small ring: numpy's per-step cost
    assert simulate(rings, **kw).engine == "c"
    monkeypatch.setattr(api, "AUTO_C_COMPILE_STEPS", 3e4)
    monkeypatch.setattr(api, "c_kernel_is_compiled", lambda laws: True)
    assert simulate(rings, **kw).engine == "c"


@needs_c
def test_auto_compiles_a_small_run_s_kernel_when_the_same_laws_come_back(tmp_path, monkeypatch):
    # a command repeated by a user: the first small run takes numpy (not worth a build), the second request of
    # the same laws builds the C kernel, later ones find it compiled; the floats are the same throughout
    import stabtools.sim.ckernel as ck

    monkeypatch.setenv("STABTOOLS_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(ck, "_LOADED", {})
    monkeypatch.setattr(ck, "_PATHS", {})
    ring = mixed_ring(10, 350.0, acc_every=0)  # one law: a one-group kernel (the quickest build)
    kw = dict(duration=20.0, engine="auto", check_dt=False, initial=InitialCondition(dip=1.0))
    first = simulate(ring, **kw)
    assert first.engine == "numpy" and "so does the next run of these laws" in first.engine_note
    assert not list((tmp_path / "kernels").glob("*.so"))
    second = simulate(ring, **kw)
    assert second.engine == "c" and list((tmp_path / "kernels").glob("*.so"))
    third = simulate(ring, **kw)
    assert third.engine == "c"
    for res in (second, third):
        np.testing.assert_array_equal(res.final_speed, first.final_speed)
        np.testing.assert_array_equal(res.final_position, first.final_position)


@needs_numba
def test_auto_without_a_compiler_takes_numba_then_numpy(monkeypatch):
    # no C compiler: auto runs the numba kernel when it is compiled (or the run pays for compiling it), else
    # numpy; the note says why the C kernel did not run; the numba thresholds are those of numba's compile
    import stabtools.sim.api as api

    rings = exact_batch()
    kw = dict(duration=10.0, engine="auto", check_dt=False)
    monkeypatch.setattr(api, "c_kernel_is_compiled", _no_compiler)
    monkeypatch.setattr(api, "kernel_is_compiled", lambda laws: True)
    res = simulate(rings, **kw)
    assert res.engine == "numba" and res.engine_note == "c kernel unavailable: no C compiler (stand-in)"
    assert_same(simulate(rings, engine="numpy", check_dt=False, duration=10.0), res, engine="numba")
    monkeypatch.setattr(api, "kernel_is_compiled", lambda laws: False)
    small = simulate(rings, **kw)
    assert small.engine == "numpy" and "no C compiler" in small.engine_note and "numba kernel" in small.engine_note
    monkeypatch.setattr(api, "AUTO_COMPILE_WORK", 1.0)
    assert simulate(rings, **kw).engine == "numba"
    monkeypatch.setattr(api, "numba_available", lambda: False)
    none = simulate(rings, **kw)
    assert none.engine == "numpy" and "numba is not installed" in none.engine_note


@needs_c
def test_eager_compiles_whatever_the_size_and_keeps_auto_s_exactness_rule(monkeypatch):
    # engine="eager" (the report's runs): the kernel even for a small run whose kernel "is not compiled yet"
    # (auto takes numpy there, test above), the same floats as numpy; laws with inexact operations still run
    # the numpy reference, as under auto.
    import stabtools.sim.api as api

    rings = exact_batch()
    monkeypatch.setattr(api, "c_kernel_is_compiled", lambda laws: False)
    eager = simulate(rings, duration=10.0, engine="eager", check_dt=False)
    assert eager.engine == "c"
    assert_same(simulate(rings, duration=10.0, engine="numpy", check_dt=False), eager)
    tanh = simulate(tanh_batch()[:1], duration=5.0, engine="eager", check_dt=False,
                    initial=InitialCondition(speed=8.0, gap_noise=0.3))
    assert tanh.engine == "numpy" and "tanh" in tanh.engine_note


def test_record_to_needs_record_every(tmp_path):
    with pytest.raises(ParameterError, match="'record_to'"):
        simulate(exact_batch()[:1], duration=1.0, record_to=tmp_path)


def test_max_seconds_refuses_before_compiling(monkeypatch):
    # the run's estimate on the engine that would run (here C, including its compile time) is checked against
    # limits.max_seconds before any kernel is built: 1e6 steps × 120 vehicles at 2e-8 s + 1e-6 s per step
    # (stabtools.core.limit_checks) is ~3.4 s, over a 1 s limit
    import stabtools.sim.api as api
    from stabtools.core.limits import DEFAULT_LIMITS

    built = []
    monkeypatch.setattr(api, "c_loop", lambda laws: built.append(laws))
    monkeypatch.setattr(api, "c_kernel_is_compiled", lambda laws: True)
    with pytest.raises(ParameterError, match="on the c engine"):
        simulate(exact_batch(), duration=1e5, engine="c", check_dt=False,
                 limits=DEFAULT_LIMITS.replace(max_seconds=1, max_vehicle_steps=10**12, max_steps=10**12))
    assert built == []
