"""The C ring kernel (stabtools.sim.ckernel) against the numpy engine, the independent reference.

Every reference number here comes from ``simulate(..., engine="numpy")`` on the same input (the numpy engine is
tested on its own in tests/test_simulate.py), or from the numba kernel (tests/test_kernel.py tests it against
numpy).  Laws built only from correctly rounded operations (+ − × ÷, sqrt, max/min) must agree bit for bit;
laws with tanh (OVM, FVDM, a saturating custom ACC) use the C library's tanh in the kernel and numpy's SIMD tanh
in the reference, so there the bound is the issue's (issue 14): speeds within 1e-9 m/s after 300 s on stable
rings, identical collision steps and clamp counts.  The build tests run in fresh processes with their own
cache directory (compiler start, concurrent builds, cache reuse, no numba import).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from stabtools.core.errors import ParameterError, SimulationError
from stabtools.linear.ring import Ring, Vehicle, mixed_ring
from stabtools.models.laws import custom_model, fvdm, idm, ovm, ovrv
from stabtools.sim.api import (
    CallableSchedule,
    ConstantSchedule,
    InitialCondition,
    PiecewiseUniformSchedule,
    simulate,
)
from stabtools.sim.ckernel import c_available

pytestmark = pytest.mark.skipif(not c_available(), reason="no C compiler (cc, gcc or clang) on PATH")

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


#: the exact-law run of the bit-identity tests: v_max = 14 m/s below the long rings' equilibrium speeds (the speed
#: clamp acts), accel_bounds clamp, recording, one collision
EXACT_KW = dict(duration=300.0, record_every=1.0, accel_bounds=(-3.0, 1.5), v_max=14.0,
                initial=InitialCondition(speed=10.0, gap_noise=0.5, dip=3.0), check_dt=False)


def assert_same(ref, res, *, atol=0.0, engine="c", ref_engine="numpy"):
    """``res`` (engine ``engine``) equals ``ref`` bit for bit (``atol=0``) or within ``atol`` [m/s] on speeds
    (``1e3 × atol`` [m] on positions and gaps), with identical collisions, clamp counts and sample counts."""
    assert res.engine == engine and ref.engine == ref_engine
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
    ref = simulate(rings, engine="numpy", scheme=scheme, **EXACT_KW)
    res = simulate(rings, engine="c", scheme=scheme, **EXACT_KW)  # correctly rounded operations: bit-identical
    assert ref.collided[4] and not ref.collided[0]
    assert ref.stats.speed_clamped.sum() > 0 and ref.stats.accel_clamped.sum() > 0
    assert ref.stats.ttc_below.sum() > 0  # the TTC histogram is exercised
    assert_same(ref, res)
    auto = simulate(rings, engine="auto", scheme=scheme, **EXACT_KW)  # the kernel is built now: auto runs it
    assert auto.engine == "c" and auto.engine_note == ""
    assert_same(ref, auto)


@pytest.mark.parametrize("m", [129, 1100])
def test_long_rings_speed_statistics_bit_identical(m):
    # rows over 128 vehicles take numpy's pairwise recursion (1100: three levels); the kernel recurses like
    # numpy and must give numpy's own sums (speed_std, amplitude) to the last bit (independent: numpy engine)
    ring = mixed_ring(m, 30.0 * m, attack="type1", attack_params={"delta": 0.05})
    kw = dict(duration=20.0, initial=InitialCondition(gap_noise=0.5, dip=2.0), check_dt=False)
    ref = simulate(ring, engine="numpy", **kw)
    assert np.all(np.isfinite(ref.stats.speed_std)) and np.all(ref.stats.speed_std > 0)
    assert_same(ref, simulate(ring, engine="c", **kw))


@pytest.mark.parametrize("scheme", ["euler", "ballistic"])
def test_tanh_laws_within_1e9(scheme):
    rings = tanh_batch()
    kw = dict(duration=300.0, scheme=scheme, record_every=5.0, accel_bounds=(-3.0, 1.5),
              initial=InitialCondition(speed=8.0, gap_noise=0.3), check_dt=False)
    ref = simulate(rings, engine="numpy", **kw)
    auto = simulate(rings, engine="auto", **kw)
    assert auto.engine == "numpy" and "tanh" in auto.engine_note  # auto keeps the reference for these laws
    assert_same(ref, simulate(rings, engine="c", **kw), atol=1e-9)


def test_piecewise_uniform_and_constant_schedules():
    # the kernel runs in chunks between schedule changes (the numpy engine's code sets each chunk's values)
    rings = [mixed_ring(N, 1000.0, attack="type1", attack_params={"delta": 0.0})] * 3
    ics = [InitialCondition(gap_noise=0.3, seed=k) for k in range(3)]
    for sched in (PiecewiseUniformSchedule(param="delta", lo=-0.1, hi=0.2, hold=5.0, start=10.0),
                  PiecewiseUniformSchedule(param="delta", lo=-0.1, hi=0.1, hold=2.5, per_scenario=True),
                  ConstantSchedule(param="delta", value=0.08, start=20.0, stop=150.0)):
        kw = dict(duration=200.0, schedule=sched, record_every=0.5, initial=ics, scheme="ballistic")
        assert_same(simulate(rings, engine="numpy", **kw), simulate(rings, engine="c", **kw))


def test_type2_schedule_on_two_gains():
    rings = [mixed_ring(N, 900.0, attack="type2", attack_params={"delta1": 0.0, "delta2": 0.0})] * 2
    sched = [PiecewiseUniformSchedule(param="delta1", lo=-0.2, hi=0.5, hold=4.0),
             ConstantSchedule(param="delta2", value=-0.3, start=30.0)]
    kw = dict(duration=150.0, schedule=sched, stats_every=0.5, initial=InitialCondition(gap_noise=0.2), check_dt=False)
    assert_same(simulate(rings, engine="numpy", **kw), simulate(rings, engine="c", **kw))


def test_callable_schedule_is_refused_by_the_c_engine():
    ring = mixed_ring(N, 1000.0, attack="type1", attack_params={"delta": 0.0})
    sched = CallableSchedule(param="delta", func=lambda t: 0.01)
    with pytest.raises(ParameterError, match="engine='c' cannot run this simulation: a CallableSchedule"):
        simulate(ring, duration=5.0, schedule=sched, engine="c")


def test_float32_recording_is_the_float64_run_rounded():
    # reference: the numpy engine's float64 recording, rounded to float32 by numpy (round to nearest)
    rings = exact_batch()
    kw = dict(duration=100.0, record_every=10.0, initial=InitialCondition(gap_noise=0.5), check_dt=False)
    res = simulate(rings, record_dtype="float32", engine="c", **kw)
    ref = simulate(rings, engine="numpy", **kw)
    assert res.speed.dtype == np.float32 and res.speed.shape == (len(rings), 11, N)
    for f in ("position", "speed", "gap", "acceleration"):
        np.testing.assert_array_equal(getattr(res, f), getattr(ref, f).astype(np.float32), err_msg=f)


def test_streamed_recording_equals_in_memory(tmp_path, monkeypatch):
    # Reference: the same run recorded in memory (the streamed files must hold exactly those samples).  A chunk
    # of 3 samples forces many flushes, one of them partial, with a collided scenario among the rings.
    import stabtools.sim.engine as engine_mod

    rings = exact_batch()
    kw = dict(duration=60.0, record_every=0.7, initial=InitialCondition(gap_noise=0.5), record_dtype="float32",
              check_dt=False, engine="c")
    ref = simulate(rings, **kw)
    assert ref.collided.any()
    monkeypatch.setattr(engine_mod, "STREAM_CHUNK_BYTES", 3 * 4 * len(rings) * N * 4)
    res = simulate(rings, record_to=tmp_path / "rec", **kw)
    for f, name in zip(("position", "speed", "gap", "acceleration"), engine_mod.RECORD_FILES, strict=True):
        arr = getattr(res, f)
        assert isinstance(arr, np.memmap) and arr.shape == ref.speed.shape and arr.dtype == np.float32
        np.testing.assert_array_equal(arr, getattr(ref, f), err_msg=f)
        np.testing.assert_array_equal(np.load(tmp_path / "rec" / name), getattr(ref, f), err_msg=name)
    np.testing.assert_array_equal(res.final_speed, ref.final_speed)


def test_frozen_scenarios_clamped_like_numpy_when_zero_is_outside_the_bounds():
    # accel_bounds = (0.05, 2): nobody can brake, the short rings collide; the numpy engine then clamps (and
    # counts) the frozen scenarios' zero acceleration every step.  The kernel skips frozen rings but must count
    # the same.
    rings = exact_batch()
    kw = dict(duration=60.0, accel_bounds=(0.05, 2.0), record_every=1.0, check_dt=False)
    ref = simulate(rings, engine="numpy", **kw)
    assert ref.collided.any() and ref.stats.accel_clamped[ref.collided].min() > 0
    assert_same(ref, simulate(rings, engine="c", **kw))


@pytest.mark.parametrize("bounds", [None, (-5.0, 5.0)])
def test_nonfinite_state_error_is_the_numpy_engines(bounds):
    # The kernel runs ring by ring; the error must still be the one the numpy engine raises (lowest phase,
    # then lowest slot).  With accel_bounds the NaN acceleration is caught as such, else as a NaN speed.
    bad = custom_model("k*log(s - 20)", {"k": 1.0})  # NaN once a gap drops below 20 m
    good = custom_model("0*s + c", {"c": 0.0})
    rings = [Ring((Vehicle(good), Vehicle(good)), 60.0), Ring((Vehicle(bad), Vehicle(good)), 60.0),
             Ring((Vehicle(good), Vehicle(bad)), 60.0)]
    ics = [InitialCondition(speed=5.0), InitialCondition(speed=5.0, dip=5.0, dip_vehicle=0),
           InitialCondition(speed=5.0, dip=5.0, dip_vehicle=1)]
    msgs = []
    for engine in ("numpy", "c"):
        with pytest.raises(SimulationError) as exc:
            simulate(rings, duration=10, initial=ics, check_dt=False, accel_bounds=bounds, engine=engine)
        msgs.append(str(exc.value))
    assert msgs[0] == msgs[1]
    assert ("acceleration" if bounds else "speed") in msgs[0]


def test_generated_c_source_is_the_op_list():
    # the C law loop prints the numpy engine's op list, op for op (no hand-copied model code): OVRV's
    # k1*(s - eta - tau*v) + k2*dv as the programme's ops in their order, and numpy's max NaN rule for IDM
    from stabtools.sim.engine import _Engine
    from stabtools.sim.kernel import prepare_laws

    eng = _Engine([mixed_ring(N, 1000.0)], (), np.array([1.5]), 0)
    c, py = prepare_laws(eng, lang="c"), prepare_laws(eng, lang="python")
    assert c.lang == "c" and len(c.bodies) == len(py.bodies) == len(eng.programs)
    for cb, pb, prog in zip(c.bodies, py.bodies, eng.programs, strict=True):
        c_ops = cb.strip().splitlines()[1:]  # after the declaration of the temporaries
        assert len(c_ops) == len(pb.strip().splitlines()) == len(prog.ops)
        for cl, pl in zip(c_ops, pb.strip().splitlines(), strict=True):
            assert cl.endswith(";") and cl.split(" = ")[0] == pl.split(" = ")[0]
    assert "? " in c.body and "!= " in c.body  # max(., .) with numpy's NaN propagation
    np.testing.assert_array_equal(c.C, py.C)
    np.testing.assert_array_equal(c.P, py.P)


# ----------------------------------------------------------------------------- build, cache, fallback

_CHILD = textwrap.dedent("""
    import json, sys, warnings
    from stabtools.linear.ring import mixed_ring
    from stabtools.sim.api import InitialCondition, simulate
    ring = mixed_ring(12, 600.0, acc_every=0)  # one law group: the smallest kernel to build
    out = []
    for engine in sys.argv[1:]:
        res = simulate(ring, duration=30.0, initial=InitialCondition(gap_noise=0.3), engine=engine, check_dt=False)
        out.append({"engine": res.engine, "note": res.engine_note, "v": res.final_speed.tolist(),
                    "numba": "numba" in sys.modules})
    print(json.dumps(out))
""")


def _child(cache, *engines, **env):
    return subprocess.Popen([sys.executable, "-c", _CHILD, *(engines or ("c",))], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "STABTOOLS_CACHE_DIR": str(cache), **env})


def _out(proc):
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    return json.loads(out.strip().splitlines()[-1])


def test_concurrent_builds_then_cache_reuse_without_numba(tmp_path):
    # two processes build the same kernel at once in an empty cache: both succeed with the same floats and
    # leave one .so (temporary files moved into place); a third process loads it without recompiling (its
    # mtime is unchanged) and neither engine="c" nor engine="auto" imports numba
    cache = tmp_path / "cache"
    first = [_out(p)[0] for p in [_child(cache), _child(cache)]]
    assert first[0] == first[1] and first[0]["engine"] == "c" and not first[0]["numba"]
    sos = sorted((cache / "kernels").glob("stk_*.so"))
    assert len(sos) == 1 and not list((cache / "kernels").glob("*.tmp"))
    before = sos[0].stat().st_mtime_ns
    again, auto = _out(_child(cache, "c", "auto"))  # a small run: auto takes the compiled C kernel
    assert again == first[0] and auto == first[0]
    assert sos[0].stat().st_mtime_ns == before


def test_compiler_missing_or_failing_falls_back_and_says_so(tmp_path, monkeypatch):
    # a compiler that is not there: engine="c" refuses with the reason, "eager" falls through to numba (or
    # numpy without numba) and the note says why the C kernel did not run
    rings = exact_batch()[:1]
    kw = dict(duration=10.0, check_dt=False)
    monkeypatch.setenv("STABTOOLS_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with pytest.raises(ParameterError, match="engine='c' cannot run this simulation: no C compiler"):
        simulate(rings, engine="c", **kw)
    auto = simulate(rings, engine="auto", **kw)  # nothing compiled in this cache, a small run: numpy
    assert auto.engine == "numpy" and "c kernel unavailable: no C compiler" in auto.engine_note
    # a compiler that fails: its first error line is the reason
    fake = tmp_path / "fakecc"
    fake.write_text("#!/bin/sh\nif [ \"$1\" = --version ]; then echo 'fakecc 1.0'; exit 0; fi\n"
                    "echo 'fakecc: error: this compiler always fails' >&2\necho 'second line' >&2\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setenv("CC", str(fake))
    with pytest.raises(ParameterError, match="the C compiler failed: fakecc: error: this compiler always fails$"):
        simulate(rings, engine="c", **kw)
    assert not list((tmp_path / "cache" / "kernels").glob("*.so*"))  # no partial object left behind
    fake.write_text("#!/bin/sh\nif [ \"$1\" = --version ]; then echo 'fakecc 1.0'; exit 0; fi\n"
                    "echo 'fakecc: error: called again' >&2\nexit 1\n")
    with pytest.raises(ParameterError, match="this compiler always fails$"):  # the failure is not retried
        simulate(rings, engine="c", **kw)
    # with PATH emptied (no $CC) no compiler is found either
    monkeypatch.delenv("CC")
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(ParameterError, match=r"no C compiler \(cc, gcc, clang not found\)"):
        simulate(rings, engine="c", **kw)


def test_kernel_argument_checks():
    # the ctypes wrapper refuses arrays of the wrong dtype or layout (it never copies: the kernel writes in place)
    from stabtools.sim.ckernel import _array

    with pytest.raises(TypeError, match="'X' must have dtype f8"):
        _array("X", np.zeros(3, np.float32), "f8")
    with pytest.raises(TypeError, match="'V' must be a C-contiguous"):
        _array("V", np.zeros((3, 3))[:, 0], "f8")
    fol = np.zeros(2, bool)
    assert _array("fol", fol, "u1") == fol.ctypes.data  # bool passes as uint8, in place
    rec = np.zeros(2, np.float32)
    assert _array("rec_x", rec, "rec") == rec.ctypes.data
    with pytest.raises(TypeError, match="'rec_x' must have dtype rec"):
        _array("rec_x", np.zeros(2, np.int64), "rec")


def random_kinds(rng):
    """The laws of :func:`exact_batch` in its order, with random attack strengths (``mixed_ring`` keywords)."""
    return (dict(attack="type1", attack_params={"delta": float(rng.uniform(-0.1, 0.3))}),
            dict(attack="type2", attack_params={"delta1": float(rng.uniform(-0.3, 0.5)),
                                                "delta2": float(rng.uniform(-0.5, 0.5))}),
            dict(attack="combined", attack_params={"delta": 0.02, "delta1": 0.1, "delta2": 0.1}),
            dict(acc=LINEAR_ACC, acc_every=2), dict(acc_every=0, hdv=idm()))


def random_run(rng, initial, max_steps=400):
    """Random ``simulate`` keywords: step, horizon (50 to ``max_steps`` steps), scheme, speed limit, TTC
    thresholds, acceleration bounds, recording and statistics periods, warm-up; ``initial(speed=, gap_noise=,
    dip=)`` makes the initial condition(s) from random values."""
    dt = float(rng.choice([0.05, 0.1, 0.25]))
    duration = dt * int(rng.integers(50, max_steps))
    thr = np.sort(rng.choice(np.arange(1, 40) / 4.0, size=int(rng.integers(1, 7)), replace=False))
    return dict(duration=duration, dt=dt, scheme=str(rng.choice(["euler", "ballistic"])),
                v_max=float(rng.uniform(12.0, 35.0)), check_dt=False, ttc_thresholds=tuple(thr.tolist()),
                accel_bounds=(None if rng.random() < 0.4
                              else (-float(rng.uniform(1.0, 6.0)), float(rng.uniform(0.5, 3.0)))),
                record_every=None if rng.random() < 0.3 else dt * int(rng.integers(1, 30)),
                stats_every=None if rng.random() < 0.2 else dt * int(rng.integers(1, 30)),
                warmup=float(rng.uniform(0.0, duration / 2)),
                initial=initial(speed=float(rng.uniform(5.0, 12.0)), gap_noise=float(rng.uniform(0.0, 1.0)),
                                dip=float(rng.uniform(0.0, 4.0))))


@pytest.mark.parametrize("case", range(8))
def test_random_settings_bit_identical(case):
    # Randomised settings (fixed seeds) on the exact laws of exact_batch at other ring sizes (odd sizes, below
    # and above numpy's 8-wide and 128-block pairwise sums, two vehicles per ring), steps, schemes, clamps,
    # periods, thresholds and windows: the C kernel must equal the numpy engine bit for bit every time.
    rng = np.random.default_rng(1000 + case)
    m = int(rng.choice([2, 3, 7, 8, 9, 17, 40, 129]))
    rings = [mixed_ring(m, float(rng.uniform(12.0, 60.0)) * m, **kw) for kw in random_kinds(rng)]
    kw = random_run(rng, lambda **ic: InitialCondition(seed=case, **ic))
    ref = simulate(rings, engine="numpy", **kw)
    assert_same(ref, simulate(rings, engine="c", **kw))


def test_cc_may_be_a_command_with_arguments(tmp_path, monkeypatch):
    # $CC is split like a shell word list ("ccache gcc", "env gcc"); the kernel built with it runs (same floats
    # as the numpy engine) and its cache key covers the whole command
    import shutil

    from stabtools.sim.ckernel import _paths, c_compiler

    if shutil.which("env") is None or shutil.which("gcc") is None:
        pytest.skip("needs env and gcc on PATH")
    monkeypatch.setenv("STABTOOLS_CACHE_DIR", str(tmp_path))
    plain = _paths("int x;")[1]
    monkeypatch.setenv("CC", "env gcc")
    cmd, version = c_compiler()
    assert cmd == (shutil.which("env"), "gcc") and version
    assert _paths("int x;")[1] != plain
    ring = mixed_ring(N, 1000.0, acc_every=0)  # one law group: the smallest kernel to build
    kw = dict(duration=30.0, initial=InitialCondition(gap_noise=0.3), check_dt=False)
    assert_same(simulate(ring, engine="numpy", **kw), simulate(ring, engine="c", **kw))
    assert list(tmp_path.glob("kernels/stk_*.so"))


@pytest.mark.parametrize("bounds", [None, (-5.0, 5.0)])
def test_nonfinite_error_of_the_earliest_step_whatever_the_ring_order(bounds):
    # The C kernel runs each ring through all its steps before the next ring: the error it reports must still be
    # the numpy engine's, the earliest step first.  Ring 1 (54 m) alone turns non-finite at a later step than
    # ring 2 (60 m) alone (both computed below), so the error found first (ring 1's) must give way to ring 2's.
    bad = custom_model("k*log(s - 20)", {"k": 1.0})  # NaN once a gap drops below 20 m
    good = custom_model("0*s + c", {"c": 0.0})
    rings = [Ring((Vehicle(good), Vehicle(good)), 60.0), Ring((Vehicle(bad), Vehicle(good)), 54.0),
             Ring((Vehicle(bad), Vehicle(good)), 60.0)]
    ics = [InitialCondition(speed=5.0)] + [InitialCondition(speed=5.0, dip=1.0, dip_vehicle=0)] * 2
    kw = dict(duration=20, check_dt=False, accel_bounds=bounds)
    alone = []
    for ring, ic in zip(rings[1:], ics[1:], strict=True):
        with pytest.raises(SimulationError) as exc:
            simulate(ring, initial=ic, engine="numpy", **kw)
        alone.append(int(str(exc.value).split(" at step ")[1].split()[0]))
    assert alone[0] > alone[1]
    msgs = []
    for engine in ("numpy", "c"):
        with pytest.raises(SimulationError) as exc:
            simulate(rings, initial=ics, engine=engine, **kw)
        msgs.append(str(exc.value))
    assert msgs[0] == msgs[1]
    assert f"scenario 2 at step {alone[1]} " in msgs[0]


def test_argument_addresses_and_group_layout_equal_the_former_code():
    # Reference: the former conversions, kept here: arr.ctypes.data for every argument array (the fast path
    # reads the buffer's address; read-only and empty arrays keep ctypes.data) and the law group of each
    # ring-order slot by searchsorted over the groups' slot ranges (now the engine's vehicle ranks)
    from stabtools.sim.api import TTC_THRESHOLDS
    from stabtools.sim.ckernel import _array
    from stabtools.sim.engine import _Engine
    from stabtools.sim.kernel import _group_layout, prepare_laws

    ro = np.arange(5.0)
    ro.setflags(write=False)
    for arr, kind in ((np.zeros(7), "f8"), (np.zeros((3, 4), np.int64)[1:], "i8"), (np.zeros(3, bool), "u1"),
                      (np.zeros(4, np.uint8), "u1"), (np.zeros((2, 0, 3), np.float32), "rec"), (ro, "f8"),
                      (np.zeros((2, 3)), "rec")):
        assert _array("x", arr, kind) == arr.ctypes.data
    for bad, kind in ((np.zeros(4)[::2], "f8"), (np.zeros(3, np.int32), "i8"), ([0.0], "f8"), (np.zeros(2), "u1")):
        with pytest.raises(TypeError):
            _array("x", bad, kind)
    att = mixed_ring(N, 700.0, attack="type1", attack_params={"delta": 0.06})
    for rings in ((mixed_ring(N, 700.0),), (att, mixed_ring(N, 700.0), att),
                  (Ring(tuple(Vehicle(LINEAR_ACC, {"k1": 0.01 * (i % 3)}) for i in range(N)), 700.0),)):
        eng = _Engine(rings, (), np.asarray(TTC_THRESHOLDS), 0)
        starts = np.cumsum([0] + [p.n for p in eng.programs])
        grp = _group_layout(eng, prepare_laws(eng, lang="c"))[0]
        np.testing.assert_array_equal(grp, np.searchsorted(starts, eng.inv, side="right") - 1)
        assert grp.dtype == np.intp


def test_law_sources_by_layout_equal_a_fresh_generation():
    # Reference: law_source on the engine's own compiled programs (the former prepare_laws).  A second engine of
    # an equal batch (new ring objects) takes its source from the layout cache without compiling its programs;
    # every field must equal the fresh generation and the scheduled buffers must be the new engine's own.
    from stabtools.sim.api import TTC_THRESHOLDS
    from stabtools.sim.codegen import law_source
    from stabtools.sim.engine import _Engine
    from stabtools.sim.kernel import prepare_laws

    def batches():
        yield (mixed_ring(N, 700.0),), ()
        yield (mixed_ring(N, 700.0, attack="type1", attack_params={"delta": 0.06}),) * 2, (
            ConstantSchedule("delta", 0.03),)
        yield (mixed_ring(N, 900.0, attack="combined", attack_params={"delta": 0.02, "delta1": 0.1, "delta2": 0.1}),
               mixed_ring(N, 700.0)), (PiecewiseUniformSchedule("delta1", lo=0.0, hi=0.2, hold=5.0),)
        yield (Ring(tuple(Vehicle(TANH_ACC) if i % 2 else Vehicle(idm()) for i in range(N)), 700.0),), ()

    thr = np.asarray(TTC_THRESHOLDS)
    for lang in ("c", "python"):
        for (first, scheds), (again, scheds2) in zip(batches(), batches(), strict=True):
            prepare_laws(_Engine(first, scheds, thr, 0), lang=lang)
            eng = _Engine(again, scheds2, thr, 0)
            assert eng.layout_key is not None and eng._programs is None  # known layout: nothing compiled yet
            got = prepare_laws(eng, lang=lang)
            assert eng._programs is None
            progs = eng.programs
            states = [{id(view): {"s": "sk", "dv": "dk", "v": "vk"}[n] for n, view in p.state.items()} for p in progs]
            ref = law_source(progs, states, [p.out for p in progs], [p.dynamic for p in progs], lang=lang)
            for name in ("bodies", "heads", "prelude", "p_group", "d_group", "exact", "inexact_ops", "lang"):
                assert getattr(got, name) == getattr(ref, name)
            for name in ("P", "C", "po"):
                np.testing.assert_array_equal(getattr(got, name), getattr(ref, name))
                assert getattr(got, name).dtype == getattr(ref, name).dtype
            assert len(got.dynamic) == len(ref.dynamic) >= len(scheds2)
            assert all(a is b for a, b in zip(got.dynamic, ref.dynamic, strict=True))
    # a group of several classes (per-vehicle parameters) has no layout key: compiled as before
    mixed = Ring(tuple(Vehicle(LINEAR_ACC, {"k1": 0.01 * (i % 3)}) for i in range(N)), 700.0)
    eng = _Engine((mixed,), (), thr, 0)
    assert eng.layout_key is None and eng._programs is not None


def test_compile_flags_by_compiler():
    # gcc: -O2 with -O3's vectoriser cost model (same speed, faster builds); clang has no -fvect-cost-model: -O3.
    # Either way the flags that keep the results bit-identical (no contraction, no fast-math) are there.
    from stabtools.sim.ckernel import CFLAGS, CFLAGS_CLANG, c_flags

    assert c_flags("gcc (Debian 12.2.0-14) 12.2.0") == CFLAGS and "-fvect-cost-model=dynamic" in CFLAGS
    assert c_flags("Ubuntu clang version 16.0.6") == CFLAGS_CLANG and CFLAGS_CLANG[0] == "-O3"
    for flags in (CFLAGS, CFLAGS_CLANG):
        assert "-ffp-contract=off" in flags and not any("fast-math" in f for f in flags)
