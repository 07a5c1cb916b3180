"""The public ring simulator :func:`simulate`: batched, vectorised simulation of mixed rings of human
drivers and (attacked) ACC vehicles.

``m`` vehicles on a ring of length ``L`` [m]; vehicle ``i`` follows ``i − 1`` and vehicle 0 follows ``m − 1``
(§5.1, Fig. 4).  Positions ``x_i`` [m] are unwrapped (they grow without bound); the gap is

``s_i = x_{i−1} − x_i − l_{i−1}``  (``s_0 = x_{m−1} + L − x_0 − l_{m−1}``),  ``Δv_i = v_{i−1} − v_i``,

and every vehicle accelerates by its own law ``v̇_i = f_i(s_i, Δv_i, v_i)`` (eq. 2.1–2.5, 2.12), an attacked
ACC by its attacked law (eq. 2.8, 2.11).

One call simulates a *batch* of rings with the same number of vehicles ``m`` (they may differ in length,
laws, parameters and attack gains) as one array program over ``(batch, m)``: vehicles of the whole batch are
grouped by their law (the sympy expression; :attr:`CarFollowingModel.compiled` is shared by all models with
the same expression) and each law is evaluated once per step on all its vehicles, with per-vehicle parameter
arrays.  Each law is compiled once from its sympy expression into a short list of in-place numpy ufunc calls
on preallocated buffers (parameter-only sub-expressions are evaluated once, before the time loop); there is
no Python loop over scenarios or vehicles inside the time loop.  Per element the arithmetic does not depend on
the batch, so a batch reproduces running its scenarios one by one bit for bit.

Integration schemes (``dt`` [s], state at ``t_n = n·dt``):

* ``"euler"`` (reference, forward Euler): ``x ← x + v·dt``, ``v ← clip(v + a·dt, 0, v_max)``.  First-order;
  its linearised one-step map is ``I + dt·J``, stable for a mode ``λ`` iff ``|1 + dt·λ| ≤ 1``, i.e.
  ``dt ≤ −2 Re λ / |λ|²`` for every stable mode (checked, :class:`StabilityWarning`).  Explicit Euler adds
  numerical amplification ``|1 + dt λ| > e^{dt Re λ}``, so weakly damped oscillations decay more slowly (and
  growing ones grow faster) than in the exact ODE, by ``O(dt |λ|²)`` in the rate.
* ``"ballistic"`` (semi-implicit, used by traffic simulators): ``v_new = clip(v + a·dt, 0, v_max)``,
  ``x ← x + (v + v_new)/2·dt``.  Speeds are identical to Euler's given the same accelerations; positions
  (hence
  gaps) carry the extra ``a·dt²/2`` term, which damps the gap–speed oscillation slightly compared with Euler.
  Both converge to the ODE at first order in ``dt`` (the gap error of either scheme is ``O(dt)``), so their
  difference shrinks linearly with ``dt``.  The Euler ``dt`` bound above is not checked for this scheme.

Speeds are clamped to ``[0, v_max]`` (paper: 30 m/s) and accelerations optionally to ``accel_bounds``; every
clamp is counted in :class:`SimulationStats` (never silent).  A scenario whose gap becomes ``≤ 0`` is a
collision: it is reported (time, follower, leader), frozen at that state and excluded from all later
statistics.  A non-finite state raises :class:`~stabtools.core.errors.SimulationError` naming scenario and
step.

Module map (layer ``sim``): this module owns the public :func:`simulate` API, its argument checks and the
constants :data:`TTC_THRESHOLDS`, :data:`SCHEMES`; it may import every other ``sim`` module
(:mod:`~stabtools.sim.schedules`, :mod:`~stabtools.sim.initial`, :mod:`~stabtools.sim.results`,
:mod:`~stabtools.sim.engine`, :mod:`~stabtools.sim.energy`) plus ``core``, ``models`` and ``linear``.

Energy: ``simulate(..., energy="vt-cpem")`` accumulates battery energy (or, with ``"vt-cpfm"``, fuel) and
distance per vehicle inside the time loop of both engines (:mod:`stabtools.sim.energy`), reported as
:attr:`SimulationResult.energy` with :meth:`SimulationResult.energy_summary` (per ring and per class) and
:meth:`SimulationResult.energy_change` (relative to a reference run).

References
----------
.. [1] S. Wang et al., "Cyberattacks on Adaptive Cruise Control Vehicles: An Analytical Characterization"
   (the seed paper; §5, Table 1, Table 2, Figs 5–8).
.. [2] M. Treiber, A. Kesting, *Traffic Flow Dynamics*, Springer 2013, §10 (ballistic update).
   doi:10.1007/978-3-642-32460-4
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import warnings
from collections.abc import Callable, Sequence

import numpy as np

from stabtools.core.errors import ParameterError, StabilityWarning
from stabtools.core.limits import Limits, check_seconds, check_simulation, simulation_seconds
from stabtools.linear.ring import Ring
from stabtools.sim.ckernel import c_kernel_is_compiled, c_kernel_requested_before, c_loop
from stabtools.sim.clanes import LANES
from stabtools.sim.energy import VTCPEM, VTCPFM, resolve_energy_model
from stabtools.sim.engine import _Engine
from stabtools.sim.initial import (
    InitialCondition,
    _batch_table,
    _equilibria,
    _per_scenario,
    euler_dt_bound,
    initial_state,
    ring_equilibria,
    ring_modes,
)
from stabtools.sim.kernel import KernelUnavailable, kernel_is_compiled, numba_available, numba_loop, prepare_laws
from stabtools.sim.results import Collision, SimulationResult, SimulationStats
from stabtools.sim.schedules import (
    AttackSchedule,
    CallableSchedule,
    ConstantSchedule,
    PiecewiseUniformSchedule,
    _schedules,
)

__all__ = [
    "TTC_THRESHOLDS",
    "SCHEMES",
    "ENGINES",
    "InitialCondition",
    "AttackSchedule",
    "ConstantSchedule",
    "PiecewiseUniformSchedule",
    "CallableSchedule",
    "Collision",
    "SimulationStats",
    "SimulationResult",
    "simulate",
    "ring_equilibria",
    "euler_dt_bound",
    "initial_state",
]

#: TTC thresholds of Table 2 [s].
TTC_THRESHOLDS = (1.5, 2.0, 2.5, 3.0, 3.5, 4.0)
SCHEMES = ("euler", "ballistic")
#: Engines of :func:`simulate`.
ENGINES = ("auto", "c", "numba", "numpy", "eager")


def _stride(value: float, dt: float, name: str) -> int:
    """Steps between decimated samples: ``max(1, round(value/dt))`` (the actual period is stride × dt)."""
    if not (math.isfinite(value) and value > 0):
        raise ParameterError(f"The '{name}' parameter must be > 0. Got {value!r} instead.")
    # capped at 2**53 steps: a period beyond any run records only t = 0 either way (1e39 overflowed int64)
    ratio = value / dt  # inf when dt is subnormal (value / 5e-324): capped like any period beyond the run
    return int(max(1, round(ratio))) if ratio < 2**53 else 2**53


def _steps(value: float, dt: float, name: str) -> int:
    k = round(value / dt)
    if not math.isfinite(value) or value <= 0 or abs(k * dt - value) > 1e-9 * max(1.0, value):
        raise ParameterError(f"The '{name}' parameter must be a positive multiple of dt = {dt!r}. "
                             f"Got {value!r} instead.")
    return int(k)


def simulate(
    rings: Ring | Sequence[Ring],
    *,
    duration: float,
    dt: float = 0.1,
    scheme: str = "euler",
    v_max: float = 30.0,
    accel_bounds: tuple[float, float] | None = None,
    initial: InitialCondition | Sequence[InitialCondition] = InitialCondition(),
    schedule: AttackSchedule | Sequence[AttackSchedule] | Callable | None = None,
    record_every: float | None = None,
    stats_every: float | None = 1.0,
    warmup: float = 0.0,
    measure: tuple[float, float] | None = None,
    ttc_thresholds: Sequence[float] = TTC_THRESHOLDS,
    seed: int = 0,
    check_dt: bool = True,
    engine: str = "auto",
    record_dtype: type | str = "float64",
    record_to: str | os.PathLike | None = None,
    energy: VTCPFM | VTCPEM | str | None = None,
    limits: Limits | None = None,
) -> SimulationResult:
    """Simulate a batch of rings (one array program over ``(batch, m)``).

    Parameters
    ----------
    rings : Ring or sequence of Ring
        The batch; all rings must have the same number of vehicles ``m`` (lengths, laws, parameters and attack
        gains may differ).
    duration : float
        Horizon [s], a multiple of ``dt``.
    dt : float
        Time step [s] (default 0.1).
    scheme : {"euler", "ballistic"}
        Integration scheme (module docstring): forward Euler (reference) or the ballistic update.
    v_max : float
        Speed limit [m/s]; speeds are clamped to ``[0, v_max]`` (paper §5.1: 30 m/s).
    accel_bounds : (float, float) or None
        Optional ``(a_min, a_max)`` [m/s²] applied to every vehicle's acceleration.
    initial : InitialCondition or sequence of InitialCondition
        One for all scenarios or one per scenario (default: uniform gaps at the equilibrium speed, no
        perturbation).
    schedule : AttackSchedule, sequence of AttackSchedule (one per gain), callable or None
        Time-varying attack gains (a bare callable ``t -> δ`` schedules ``delta``).  ``None``: each vehicle's
        constant parameters.
    record_every : float or None
        Record trajectories every ``max(1, round(record_every/dt))`` steps [s]; ``None`` records none.
    stats_every : float or None
        Period [s] of the decimated statistics (speed std, amplitude), rounded like ``record_every``;
        ``None`` disables them.
    warmup : float
        States before ``warmup`` [s] are not TTC samples (default 0).
    measure : (float, float) or None
        Measurement window [s] of the mean speed (default ``(warmup, duration)``).
    ttc_thresholds : sequence of float
        Increasing TTC thresholds [s] (default Table 2).
    seed : int
        Seed of every random choice that has no seed of its own (initial gap noise, random schedules).
    check_dt : bool
        Warn (:class:`StabilityWarning`) when ``dt`` exceeds the forward-Euler bound of the linearised ring
        (:func:`euler_dt_bound`; ``scheme="euler"`` only).  The bound comes from the ring's eigenvalues,
        computed per Bloch wave number of the ring's periodic pattern (cost ``O(m p²)`` for a pattern of
        period ``p``; exact, see :func:`~stabtools.sim.initial.ring_modes`).
    engine : {"auto", "c", "numba", "numpy", "eager"}
        ``"numpy"``: the reference engine (in-place numpy ufuncs).  ``"c"``: the compiled C kernel generated
        from the laws' sympy expressions (:mod:`stabtools.sim.ckernel`; built with the system's C compiler in
        ~1.5 s once per set of laws, cached on disk; raises if it cannot run).  ``"numba"``: the same kernel
        compiled by numba (:mod:`stabtools.sim.kernel`; ~15–30 s to compile; raises if it cannot run).
        ``"auto"`` (default): the C kernel when a C compiler works, else the numba kernel when numba is
        importable, provided the laws compile and every law operation is correctly rounded (then either
        kernel is bit-identical to the numpy engine); otherwise numpy, with the reason in
        :attr:`SimulationResult.engine_note` (which also says why a preferred kernel did not run).  A
        :class:`CallableSchedule` always runs numpy under ``"auto"``, and so does a run too small to pay for
        compiling a kernel that is not compiled yet: fewer than :data:`AUTO_C_COMPILE_WORK` vehicle-steps and
        :data:`AUTO_C_COMPILE_STEPS` steps for the C kernel (:data:`AUTO_COMPILE_WORK`,
        :data:`AUTO_COMPILE_STEPS` for numba's), unless it is the second run of the same laws (the C kernel is
        then compiled: a repeated command pays the build once; :func:`~stabtools.sim.ckernel.c_kernel_requested_before`).  ``"eager"``: as ``"auto"``, but compiles a missing kernel
        whatever the run's size (for a caller that runs many small batches of the same laws, such as the
        report; the results are the same, the engines being bit-identical where ``"auto"`` compiles).
    record_dtype : {"float64", "float32"}
        dtype of the recorded trajectories (``float32`` halves their memory; the run itself is float64).
    record_to : str or os.PathLike or None
        Stream the recorded trajectories to this directory (created if missing) as four ``.npy`` files
        (``position.npy``, ``speed.npy``, ``gap.npy``, ``acceleration.npy``, each ``(batch, T, m)``) written in
        chunks of 64 MiB during the run; the result's arrays are then read-only memory maps of those files and
        the run's memory no longer grows with the number of recorded samples.  Needs ``record_every``.
        ``None`` (default): the trajectories are kept in memory.
    energy : {None, "vt-cpfm", "vt-cpem"} or VTCPFM or VTCPEM
        Energy model (:mod:`stabtools.sim.energy`; a name takes the default coefficients, a model object
        its own, e.g. ``get_energy_model("vt-cpem", mass=1600.0)``), applied to every vehicle.  Inside the
        time loop of either engine, every step ``[t_n, t_n + dt]`` of the measurement window (``measure``,
        default ``(warmup, duration)``) adds ``rate(v_n, a_n)·dt`` (fuel [L] or battery energy [J]) and
        ``v_n·dt`` (distance [m]) per vehicle, where ``v_n``, ``a_n`` are the speed and the (clamped)
        acceleration the update of that step uses; a collided scenario stops accumulating at the collision.
        No trajectory is stored.  ``None`` (default): no energy accounting, no effect on anything else.

    limits : Limits, optional
        Resource limits (:class:`~stabtools.core.limits.Limits`, default
        :data:`~stabtools.core.limits.DEFAULT_LIMITS`): steps = duration/dt, vehicles × steps × batch and the
        memory of the recording are checked before anything is allocated.

    Returns
    -------
    SimulationResult
        With :attr:`~SimulationResult.energy` set when ``energy`` is given.

    Raises
    ------
    ParameterError
        Invalid settings (message names the parameter).
    SimulationError
        Non-finite state (message names scenario and step).
    """
    if engine not in ENGINES:
        raise ParameterError(f"unknown engine '{engine}'; choose from {', '.join(ENGINES)}")
    record_dtype = np.dtype(record_dtype)
    if record_dtype not in (np.dtype(np.float64), np.dtype(np.float32)):
        raise ParameterError(f"The 'record_dtype' parameter must be float64 or float32. Got {record_dtype} "
                             "instead.")
    rings = (rings,) if isinstance(rings, Ring) else tuple(rings)
    if not rings or not all(isinstance(r, Ring) for r in rings):
        raise ParameterError("The 'rings' parameter must be a Ring or a non-empty sequence of Ring.")
    m = rings[0].size
    if any(r.size != m for r in rings):
        raise ParameterError(f"The 'rings' parameter must hold rings of equal size. Got sizes "
                             f"{sorted({r.size for r in rings})} instead.")
    if not (math.isfinite(dt) and dt > 0):
        raise ParameterError(f"The 'dt' parameter must be a finite number > 0. Got {dt!r} instead.")
    if scheme not in SCHEMES:
        raise ParameterError(f"unknown scheme '{scheme}'; choose from {', '.join(SCHEMES)}")
    if not (v_max > 0 and not math.isnan(v_max)):
        raise ParameterError(f"The 'v_max' parameter must be > 0. Got {v_max!r} instead.")
    if accel_bounds is not None:
        accel_bounds = (float(accel_bounds[0]), float(accel_bounds[1]))
        if not accel_bounds[0] < accel_bounds[1] or any(map(math.isnan, accel_bounds)):
            raise ParameterError(f"The 'accel_bounds' parameter must be (a_min, a_max) with a_min < a_max. "
                                 f"Got {accel_bounds!r} instead.")
    if record_to is not None and record_every is None:
        raise ParameterError("The 'record_to' parameter needs 'record_every' (nothing is recorded without it).")
    # a streamed recording lives on disk: the memory limit counts only the run itself
    check_simulation(vehicles=rings[0].size, duration=duration, dt=dt, batch=len(rings),
                     record_every=record_every if record_to is None else None,
                     stats_every=stats_every, limits=limits, command="simulate")
    n_steps = _steps(duration, dt, "duration")
    k_rec = None if record_every is None else _stride(record_every, dt, "record_every")
    k_stat = None if stats_every is None else _stride(stats_every, dt, "stats_every")
    if not (math.isfinite(warmup) and warmup >= 0):
        raise ParameterError(f"The 'warmup' parameter must be >= 0. Got {warmup!r} instead.")
    thr = np.asarray(ttc_thresholds, dtype=float)
    tl = thr.tolist() if thr.ndim == 1 else []
    # finite, positive and increasing (np.diff(thr) > 0), checked on the Python floats of a short array
    if (not tl or not all(math.isfinite(t) and t > 0 for t in tl)
            or not all(b - a > 0 for a, b in zip(tl, tl[1:]))):
        raise ParameterError(f"The 'ttc_thresholds' parameter must be increasing positive numbers. "
                             f"Got {ttc_thresholds!r} instead.")
    window = (warmup, duration) if measure is None else (float(measure[0]), float(measure[1]))
    if not (0 <= window[0] <= window[1]):
        raise ParameterError(f"The 'measure' parameter must be (t0, t1) with 0 <= t0 <= t1. Got {measure!r} "
                             "instead.")
    schedules = _schedules(schedule)
    energy_model = resolve_energy_model(energy)
    nb = len(rings)
    ics = _per_scenario(initial, nb, "initial")

    need_eq = (check_dt and scheme == "euler") or any(ic.kind == "equilibrium" or ic.speed is None
                                                       for ic in ics)
    table = _batch_table(rings)
    eq = _equilibria(rings, with_beta=check_dt and scheme == "euler", table=table) if need_eq else None
    x0, v0 = initial_state(rings, ics, seed=seed, equilibria=None if eq is None else eq[:2], table=table)
    dt_bound = np.full(nb, np.nan)
    if check_dt and scheme == "euler":
        modes = ring_modes(eq[2])
        bounds: dict[int, float] = {}  # rings with the same linearisation share one eigenvalue array
        for b, ev in enumerate(modes):
            if ev is not None:
                hit = bounds.get(id(ev))
                dt_bound[b] = hit if hit is not None else bounds.setdefault(id(ev), euler_dt_bound(ev))
        if nb == 1:  # np.nanargmin of one value
            worst = 0 if math.isfinite(dt_bound[0]) else None
        else:
            worst = int(np.nanargmin(dt_bound)) if np.any(np.isfinite(dt_bound)) else None
        if worst is not None and dt > dt_bound[worst]:
            ev = modes[worst]
            lam = ev[ev.real < 0][np.argmin(-2 * ev[ev.real < 0].real / np.abs(ev[ev.real < 0]) ** 2)]
            spurious = math.log(abs(1 + dt * lam)) / dt
            warnings.warn(f"dt = {dt:g} s exceeds the forward-Euler stability bound "
                          f"{dt_bound[worst]:.4g} s of the "
                          f"linearised ring dynamics (scenario {worst}: the stable mode {lam.real:.3g}"
                          f"{lam.imag:+.3g}j grows at {spurious:.3g} 1/s under Euler; need dt <= -2 "
                          f"Re(lambda)/"
                          "|lambda|^2)", StabilityWarning, stacklevel=2)
    eng = _Engine(rings, schedules, thr, seed, table=table)
    loop, used, note = _choose_engine(eng, engine, work=float(sum(r.size for r in rings)) * n_steps, steps=n_steps,
                                      limits=limits, what=f"{n_steps:.3g} steps × {rings[0].size} vehicles"
                                      + ("" if nb == 1 else f" × {nb} rings"))
    return eng.run(x0, v0, dt=dt, n_steps=n_steps, scheme=scheme, v_max=float(v_max),
                   accel_bounds=accel_bounds, k_rec=k_rec, k_stat=k_stat, warmup=warmup, window=window,
                   dt_bound=dt_bound, record_dtype=record_dtype, loop=loop, engine=used, engine_note=note,
                   energy=energy_model, record_to=record_to)


#: Under ``engine="auto"`` a numba kernel that is not compiled yet (about 15–30 s of numba compilation, once per
#: set of laws, cached on disk) is compiled only for runs of at least this many vehicle-steps; smaller runs take
#: the numpy engine (which does 2e5–1e7 vehicle-steps/s) and say so in ``engine_note``.
AUTO_COMPILE_WORK = 2e8
#: ... or of at least this many time steps, whatever the batch: numpy pays ~50–150 µs of call overhead per
#: step, so 3e5 steps cost it 15–45 s even for one small ring, about what compiling the kernel costs once
#: (e.g. ``duration=1, dt=1e-6``: 1e6 steps, ~50 s on numpy; found by the reliability bench).
AUTO_COMPILE_STEPS = 3e5
#: The same two thresholds for the C kernel (:mod:`stabtools.sim.ckernel`), from its compile time
#: ``KERNEL_C_COMPILE_SECONDS`` (:mod:`stabtools.core.limit_checks`; measured 0.6–1.9 s CPU with gcc 12):
#: compiling pays once the numpy engine would spend as long, at its best rate (1e7 vehicle-steps/s, so
#: 1.5 s × 1e7 ≈ 1.5e7 vehicle-steps) or on its per-step overhead alone (≥ 50 µs a step: 1.5 s / 50 µs = 3e4
#: steps).
AUTO_C_COMPILE_WORK = 1.5e7
AUTO_C_COMPILE_STEPS = 3e4


def _kernel_backend(eng: _Engine, name: str, laws):
    """``(compiled, make_loop)`` of the compiled engine ``name`` ("c" or "numba"); ``laws(lang)`` gives the
    engine's generated law statements; raises :class:`KernelUnavailable` when that engine cannot run here (no
    compiler, numba missing)."""
    if name == "c":
        claws = laws("c")
        if eng.nb >= LANES:  # a batch that can fill the kernel's lanes: the kernel with its lane section
            claws = dataclasses.replace(claws, lanes=True)
        return c_kernel_is_compiled(claws), lambda: c_loop(claws)
    if not numba_available():
        raise KernelUnavailable("numba is not installed")
    plaws = laws("python")
    return kernel_is_compiled(plaws), lambda: numba_loop(plaws)


def _choose_engine(eng: _Engine, engine: str, *, work: float = 0.0, steps: float = 0.0, limits=None, what=""):
    """``(loop, engine name, note)`` for the requested engine (see :func:`simulate`); the run's estimated CPU
    time on that engine is checked against ``limits.max_seconds`` before a kernel is compiled or a step run.

    ``"auto"``/``"eager"`` try the C kernel, then numba: the first that is compiled already, or (``"eager"``,
    or a run at least the size that pays for compiling it: :data:`AUTO_C_COMPILE_WORK`,
    :data:`AUTO_COMPILE_WORK`, …) that can be built; a kernel that fails to build falls through to the next,
    then to numpy, the reasons in the note."""

    def check(name: str, compile: bool = False, why: str = "") -> None:
        extra = " (after compiling its kernel)" if compile else (f" ({why})" if why else "")
        check_seconds(simulation_seconds(vehicle_steps=work, steps=steps, engine=name, compile=compile),
                      what=f"{what or 'the run'} on the {name} engine{extra}", limits=limits)

    def numpy(why: str):
        check("numpy", why=re.split(r"[;,(]", why)[0].strip()[:80])
        return None, "numpy", f"numpy engine ran: {why}"

    if engine == "numpy":
        check("numpy")
        return None, "numpy", ""
    explicit = engine in ("c", "numba")
    made: dict[str, object] = {}

    def laws(lang: str):
        if lang not in made:
            made[lang] = prepare_laws(eng, lang=lang)
        return made[lang]

    try:
        first = laws("c" if engine != "numba" else "python")  # same checks and exactness in either language
        if not explicit and not first.exact:
            raise KernelUnavailable(f"the law uses {', '.join(first.inexact_ops)}, which the compiled kernel "
                                    "evaluates with the C library (may differ from numpy in the last bit); "
                                    "pass engine='c' or engine='numba' to use it anyway")
    except KernelUnavailable as exc:
        if explicit:
            raise ParameterError(f"engine='{engine}' cannot run this simulation: {exc}") from None
        return numpy(str(exc))
    small = {"c": work < AUTO_C_COMPILE_WORK and steps < AUTO_C_COMPILE_STEPS,
             "numba": work < AUTO_COMPILE_WORK and steps < AUTO_COMPILE_STEPS}
    skipped: list[str] = []
    for name in [engine] if explicit else ["c", "numba"]:
        try:
            compiled, make = _kernel_backend(eng, name, laws)
            if engine == "auto" and small[name] and not compiled and not (
                    name == "c" and c_kernel_requested_before(laws("c"))):
                again = " (so does the next run of these laws)" if name == "c" else ""
                skipped.append(f"the {name} kernel for these laws is not compiled yet and this run ({work:.3g} "
                               f"vehicle-steps, {steps:.3g} steps) is too small to pay for compiling it; "
                               f"engine='{name}' compiles it (once, cached on disk){again}")
                continue
            check(name, compile=not compiled)
            loop = make()
        except KernelUnavailable as exc:
            if explicit:
                raise ParameterError(f"engine='{engine}' cannot run this simulation: {exc}") from None
            skipped.append(f"{name} kernel unavailable: {exc}")
            continue
        return loop, name, "; ".join(skipped)
    return numpy("; ".join(skipped))
