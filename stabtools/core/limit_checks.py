"""The per-area resource validators: rings, simulations, grids, attacks, sweeps, expressions and specs.

Owns the checks each area applies before any array is allocated (:func:`check_vehicles`,
:func:`check_dense_ring`, :func:`check_simulation` and its :func:`simulation_memory` estimate,
:func:`check_grid`, :func:`check_attacks`, :func:`check_sweep`, :func:`check_expression_text`,
:func:`check_spec_text`, :func:`check_nesting`) and the per-element byte sizes behind their memory estimates.
They apply a :class:`~stabtools.core.limit_values.Limits` value through the generic checks of
:mod:`stabtools.core.limit_values`; :mod:`stabtools.core.limits` re-exports them.

May import: :mod:`stabtools.core.errors`, :mod:`stabtools.core.limit_values` and the standard library only.
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Mapping

from stabtools.core.errors import ParameterError
from stabtools.core.limit_values import (
    Limits,
    _g,
    _limits,
    check_count,
    check_memory,
    check_positive_int,
    format_bytes,
)

__all__ = [
    "check_vehicles",
    "check_dense_ring",
    "check_simulation",
    "check_grid",
    "check_attacks",
    "check_sweep",
    "check_expression_text",
    "check_spec_text",
    "check_nesting",
    "simulation_memory",
    "simulation_seconds",
    "check_seconds",
]

#: Bytes per recorded sample of one vehicle: position, speed, gap and acceleration as float64.
_RECORD_BYTES = 4 * 8
#: Working arrays per vehicle of a simulation step (state, law inputs, temporaries, statistics) as float64.
_WORK_BYTES = 48 * 8
#: Bytes per decimated statistics sample of one ring (speed std, amplitude, mean speed, min gap).
_STATS_BYTES = 8 * 8
#: float64 arrays of size n × n a dense ring eigen-solve holds at once (Jacobian, basis, reduced, workspace).
_DENSE_ARRAYS = 5
#: Bytes per region grid point (the attacked λ2, the constraints, masks and coordinates).
_GRID_BYTES = 24 * 8


# -- rings and simulations ------------------------------------------------------------------------------------


def check_vehicles(vehicles, *, limits: Limits | None = None, command: str = "", field: str = "vehicles") -> int:
    """Vehicles of one ring: an integer ``>= 1`` and ``<= limits.max_vehicles``.

    Parameters
    ----------
    vehicles : int
        Vehicles of the ring.
    limits : Limits, optional
        Resource limits (default :data:`DEFAULT_LIMITS`).
    command : str
        Prefix of the message (the subcommand or ``"spec"``); empty for none.
    field : str
        Parameter or key path named in the message (default ``"vehicles"``).

    Returns
    -------
    int

    Raises
    ------
    ParameterError
        For a non-integer, ``< 1`` or ``> limits.max_vehicles``.
    """
    return check_count(field, vehicles, "max_vehicles", limits=limits, command=command)


def check_dense_ring(vehicles, *, limits: Limits | None = None, command: str = "ring", field: str = "vehicles",
                     batch: int = 1) -> dict:
    """A ring whose ``2m × 2m`` Jacobian is eigen-solved densely (``analyze_ring``, the Euler dt check).

    Parameters
    ----------
    vehicles : int
        Vehicles ``m`` of the ring.
    limits : Limits, optional
        Resource limits (default :data:`DEFAULT_LIMITS`).
    command : str
        Prefix of the message (the subcommand or ``"spec"``); empty for none.
    field : str
        Parameter or key path named in the message (default ``"vehicles"``).
    batch : int, default 1
        Rings solved in one call.

    Returns
    -------
    dict
        ``{"n": 2m, "bytes": ..., "seconds": ...}`` (rough: ``1e-9 n³`` s per ring).

    Raises
    ------
    ParameterError
        When ``vehicles > limits.max_dense_vehicles`` or the matrices exceed ``limits.max_memory``.
    ParameterError
        For ``m > limits.max_dense_vehicles`` or memory above ``limits.max_memory``.
    """
    lim = _limits(limits)
    m = check_vehicles(vehicles, limits=lim, command=command, field=field)
    n = 2 * m
    nbytes = float(_DENSE_ARRAYS * 8 * n * n) * max(1, int(batch))
    seconds = 1e-9 * n**3 * max(1, int(batch))
    if m > lim.max_dense_vehicles:
        raise ParameterError(
            f"{command}: {field} = {m} needs a dense {n}×{n} eigen-solve (~{_g(seconds)} s, "
            f"~{format_bytes(nbytes)}); limit {lim.max_dense_vehicles} vehicles (--limit max_dense_vehicles=...)")
    check_memory(field, nbytes, limits=lim, command=command,
                 detail=f"{field} = {m}: a dense {n}×{n} eigen-solve would need")
    return {"n": n, "bytes": nbytes, "seconds": seconds}


def simulation_memory(*, vehicles: int, steps: int, batch: int = 1, record_stride: int | None = None,
                      stats_stride: int | None = None) -> float:
    """Estimated peak memory [bytes] of a simulation.

    ``batch × vehicles × (48 working float64 + 4 float64 per recorded sample)`` plus ``8 float64`` per ring
    and statistics sample; recording every ``record_stride`` steps keeps ``steps / record_stride + 1`` samples.

    Parameters
    ----------
    vehicles : int
        Vehicles per ring.
    steps : int
        Time steps.
    batch : int, default 1
        Rings simulated together.
    record_stride : int, optional
        Steps between recorded samples (``None``: no trajectory recording).
    stats_stride : int, optional
        Steps between statistics samples.

    Returns
    -------
    float
        Estimated peak memory [bytes].
    """
    b, m = float(batch), float(vehicles)
    total = b * m * _WORK_BYTES
    if record_stride:
        total += b * m * _RECORD_BYTES * (float(steps) / record_stride + 1)
    if stats_stride:
        total += b * _STATS_BYTES * (float(steps) / stats_stride + 1)
    return total


#: CPU seconds the numpy engine pays per time step whatever the ring (ufunc call overhead; measured 70–210 µs
#: on the shared 2-core machine for 10–1,000 vehicles, IDM/OVM/OVRV, Type I and combined attacks).
NUMPY_STEP_SECONDS = 1.5e-4
#: ... and per vehicle-step on top (numpy does 2e5–1e7 vehicle-steps/s on large rings).
NUMPY_VEHICLE_STEP_SECONDS = 1e-7
#: CPU seconds per vehicle-step of the compiled kernel (measured ~2.5e-8 for 20 vehicles × 1e6 steps).
KERNEL_VEHICLE_STEP_SECONDS = 5e-8
#: ... per time step on top (the recording and statistics bookkeeping of the kernel's outer loop).
KERNEL_STEP_SECONDS = 1e-6
#: CPU seconds numba takes to compile a kernel for a new set of laws (12–30 s measured; once, cached on disk).
KERNEL_COMPILE_SECONDS = 30.0
#: CPU seconds per vehicle-step of the C kernel (:mod:`stabtools.sim.ckernel`; measured ~1e-8 whole call on
#: 256 attacked 40-vehicle rings; twice that as the upper estimate).
KERNEL_C_VEHICLE_STEP_SECONDS = 2e-8
#: ... per time step on top (the ring loop's bookkeeping; the same as numba's).
KERNEL_C_STEP_SECONDS = 1e-6
#: CPU seconds the C compiler takes to build a kernel for a new set of laws (gcc 12 with
#: :data:`stabtools.sim.ckernel.CFLAGS`: 0.6–1.9 s measured, including the compiler's start; once, cached on disk).
KERNEL_C_COMPILE_SECONDS = 3.0


def simulation_seconds(*, vehicle_steps: float, steps: float, engine: str = "numpy", compile: bool = False) -> float:
    """Estimated CPU time [s] of a simulation on one engine (rough, meant as an upper estimate).

    ``numpy``: ``steps × NUMPY_STEP_SECONDS + vehicle_steps × NUMPY_VEHICLE_STEP_SECONDS``;
    ``numba``: ``vehicle_steps × KERNEL_VEHICLE_STEP_SECONDS + steps × KERNEL_STEP_SECONDS``, plus
    ``KERNEL_COMPILE_SECONDS`` when the kernel must be compiled first; ``c``: the same with the
    ``KERNEL_C_*`` constants.

    Parameters
    ----------
    vehicle_steps : float
        ``batch × vehicles × steps``.
    steps : float
        Time steps ``duration / dt``.
    engine : {"numpy", "numba", "c"}
        The engine that would run it.
    compile : bool, default False
        Whether the compiled kernel is not built yet (``numba`` and ``c`` only).

    Returns
    -------
    float
        Seconds of CPU time.

    Raises
    ------
    ParameterError
        For an unknown ``engine``.
    """
    if engine == "numpy":
        return float(steps) * NUMPY_STEP_SECONDS + float(vehicle_steps) * NUMPY_VEHICLE_STEP_SECONDS
    if engine == "numba":
        return (float(vehicle_steps) * KERNEL_VEHICLE_STEP_SECONDS + float(steps) * KERNEL_STEP_SECONDS
                + (KERNEL_COMPILE_SECONDS if compile else 0.0))
    if engine == "c":
        return (float(vehicle_steps) * KERNEL_C_VEHICLE_STEP_SECONDS + float(steps) * KERNEL_C_STEP_SECONDS
                + (KERNEL_C_COMPILE_SECONDS if compile else 0.0))
    raise ParameterError(f"unknown engine '{str(engine)[:40]}' for a time estimate; choose from c, numba, numpy")


def check_seconds(seconds: float, *, what: str, limits: Limits | None = None, command: str = "simulate") -> float:
    """Refuse work whose estimated CPU time exceeds ``limits.max_seconds``.

    Parameters
    ----------
    seconds : float
        The estimate [s] (e.g. :func:`simulation_seconds`).
    what : str
        What the estimate is of, for the message (``"1e+06 steps × 10 vehicles on the numpy engine"``).
    limits : Limits, optional
        Default :data:`DEFAULT_LIMITS`.
    command : str
        Message prefix.

    Returns
    -------
    float
        ``seconds``, when accepted.

    Raises
    ------
    ParameterError
        ``simulate: 1e+06 steps × 10 vehicles on the numpy engine ≈ 150 s of CPU (estimate); limit 5 s
        (--limit max_seconds=...)``.
    """
    lim = _limits(limits)
    if not seconds <= lim.max_seconds:
        raise ParameterError(f"{command}: {what} ≈ {_g(seconds)} s of CPU (estimate); limit {lim.max_seconds} s "
                             "(--limit max_seconds=...)")
    return float(seconds)


def _finite_positive(field: str, value) -> float:
    ok = not isinstance(value, bool) and isinstance(value, int | float)
    if ok and math.isfinite(value) and value > 0:
        return float(value)
    raise ParameterError(f"The '{field}' parameter must be a finite number > 0. Got {value!r} instead.")


def _stride(field: str, period, dt: float) -> float:
    ratio = _finite_positive(field, period) / dt
    return max(1.0, float(round(ratio))) if math.isfinite(ratio) else math.inf


def check_simulation(*, vehicles, duration, dt, batch: int = 1, record_every=None, stats_every=1.0,
                     limits: Limits | None = None, command: str = "simulate") -> dict:
    """Validate the size of a simulation before anything is allocated.

    Parameters
    ----------
    vehicles : int
        Vehicles per ring ``m``.
    duration, dt : float
        Horizon and time step [s]; ``steps = duration / dt``.
    batch : int
        Rings in the batch.
    record_every, stats_every : float or None
        Trajectory and statistics sampling periods [s] (``None``: off).
    limits : Limits, optional
        Default :data:`DEFAULT_LIMITS`.
    command : str
        Message prefix.

    Returns
    -------
    dict
        ``{"steps", "vehicle_steps", "bytes"}`` — the estimate that was accepted.

    Raises
    ------
    ParameterError
        One line naming the field with the estimate, e.g. ``simulate: 1e+09 s / 0.1 s = 1e+10 steps × 40
        vehicles would need ~11.6 TiB with recording on; limit 4 GiB (--max-memory)``.
    """
    lim = _limits(limits)
    m = check_vehicles(vehicles, limits=lim, command=command)
    b = check_count("batch", batch, "max_batch", limits=lim, command=command)
    duration = _finite_positive("duration", duration)
    dt = _finite_positive("dt", dt)
    steps = duration / dt  # may be inf for dt = 5e-324: compared as a float, never converted first
    rec = None if record_every is None else _stride("record_every", record_every, dt)
    sta = None if stats_every is None else _stride("stats_every", stats_every, dt)
    head = f"{command}: {_g(duration)} s / {_g(dt)} s = {_g(steps)} steps"
    nbytes = simulation_memory(vehicles=m, steps=steps if math.isfinite(steps) else 1e308, batch=b,
                               record_stride=rec, stats_stride=sta)
    mem = lim.max_memory
    if not nbytes <= mem:
        rec_text = "with recording on" if rec else "with recording off"
        raise ParameterError(f"{head} × {m} vehicles{'' if b == 1 else f' × {b} rings'} would need "
                             f"~{format_bytes(nbytes)} {rec_text}; limit {format_bytes(mem)} (--max-memory)")
    if not steps <= lim.max_steps:
        raise ParameterError(f"{head}; limit {lim.max_steps} steps (--limit max_steps=...)")
    vsteps = steps * m * b
    if not vsteps <= lim.max_vehicle_steps:
        raise ParameterError(f"{head} × {m} vehicles{'' if b == 1 else f' × {b} rings'} = {_g(vsteps)} "
                             f"vehicle-steps; limit {_g(lim.max_vehicle_steps)} (--limit max_vehicle_steps=...)")
    return {"steps": int(round(steps)), "vehicle_steps": int(round(vsteps)), "bytes": nbytes}


# -- grids, attacks, sweeps ------------------------------------------------------------------------------------


def check_grid(field: str, n_grid, *, dimensions: int = 1, limits: Limits | None = None,
               command: str = "regions") -> int:
    """A region grid of ``n_grid`` points per axis in ``dimensions`` dimensions.

    Parameters
    ----------
    field : str
        Parameter named in the message (``"n_grid"``).
    n_grid : int
        Points per axis.
    dimensions : int, default 1
        Number of axes.
    limits : Limits, optional
        Resource limits (default :data:`DEFAULT_LIMITS`).
    command : str
        Prefix of the message (the subcommand or ``"spec"``); empty for none.

    Returns
    -------
    int
        ``n_grid``.

    Raises
    ------
    ParameterError
        ``regions: n_grid = 1000000 → 1e+06 grid points (1-D); limit 250000 (--limit max_grid_points=...)``.
    """
    lim = _limits(limits)
    n = check_positive_int(field, n_grid, minimum=2)
    points = float(n) ** dimensions
    head = f"{field} = {n} → {_g(points)} grid points ({dimensions}-D)"
    check_memory(field, points * _GRID_BYTES, limits=lim, command=command, detail=f"{head} would need")
    if points > lim.max_grid_points:
        prefix = f"{command}: " if command else ""
        raise ParameterError(f"{prefix}{head}; limit {lim.max_grid_points} (--limit max_grid_points=...)")
    return n


def check_attacks(n, *, limits: Limits | None = None, command: str = "spec", field: str = "attacks") -> int:
    """Number of attacks in one scenario (``<= limits.max_attacks``); zero is allowed.

    Parameters
    ----------
    n : int
        Number of attacks.
    limits : Limits, optional
        Resource limits (default :data:`DEFAULT_LIMITS`).
    command : str
        Prefix of the message (the subcommand or ``"spec"``); empty for none.
    field : str
        Parameter or key path named in the message (default ``"attacks"``).

    Returns
    -------
    int

    Raises
    ------
    ParameterError
        For a negative count or one above ``limits.max_attacks``.
    """
    return check_count(field, n, "max_attacks", limits=limits, command=command, minimum=0)


def check_sweep(field: str, n, *, limits: Limits | None = None, command: str = "") -> int:
    """Number of values of one sweep (``<= limits.max_sweep``).

    Parameters
    ----------
    field : str
        Key path named in the message.
    n : int
        Number of sweep values.
    limits : Limits, optional
        Resource limits (default :data:`DEFAULT_LIMITS`).
    command : str
        Prefix of the message (the subcommand or ``"spec"``); empty for none.

    Returns
    -------
    int

    Raises
    ------
    ParameterError
        Above ``limits.max_sweep``.
    """
    return check_count(field, n, "max_sweep", limits=limits, command=command)


# -- text: expressions and specs ------------------------------------------------------------------------------


def _bracket_depth(text: str, opening: str, closing: str, *, quotes: str = "") -> int:
    depth = best = 0
    quote = None
    for m in _special_chars(opening + closing + quotes).finditer(text):  # only brackets and quotes matter
        ch = m.group()
        if quote:
            if ch == quote:
                quote = None
            continue
        if ch in quotes:
            quote = ch
        elif ch in opening:
            depth += 1
            best = max(best, depth)
        elif ch in closing:
            depth = max(0, depth - 1)
    return best


@functools.lru_cache(maxsize=8)
def _special_chars(chars: str) -> re.Pattern:
    return re.compile("[" + re.escape(chars) + "]")


def check_expression_text(text: str, *, limits: Limits | None = None, field: str = "expression") -> str:
    """Length and bracket depth of an expression, checked on the text before it is parsed.

    Parameters
    ----------
    text : str
        The expression.
    limits : Limits, optional
        Resource limits (default :data:`DEFAULT_LIMITS`).
    field : str
        Parameter or key path named in the message (default ``"expression"``).

    Returns
    -------
    str
        ``text``.

    Raises
    ------
    ParameterError
        Callers that parse (``stabtools.models.expr``) re-raise it as a ``ParseError``.
    """
    lim = _limits(limits)
    if len(text) > lim.max_expression_length:
        raise ParameterError(f"{field} is longer than {lim.max_expression_length} characters ({len(text)}) "
                             f"(--limit max_expression_length=...)")
    depth = _bracket_depth(text, "([{", ")]}", quotes="'\"")
    if depth > lim.max_expression_depth:
        raise ParameterError(f"{field} nests brackets {depth} deep; limit {lim.max_expression_depth} "
                             f"(--limit max_expression_depth=...)")
    return text


def check_spec_text(text: str, *, limits: Limits | None = None, field: str = "spec") -> str:
    """Size and bracket nesting of a TOML spec, checked on the text before ``tomllib`` parses it.

    Deeply nested inline arrays/tables make a recursive TOML parser raise ``RecursionError``; this check runs
    first and names the file.

    Parameters
    ----------
    text : str
        The TOML text.
    limits : Limits, optional
        Resource limits (default :data:`DEFAULT_LIMITS`).
    field : str
        Parameter or key path named in the message (default ``"spec"``).

    Returns
    -------
    str
        ``text``.

    Raises
    ------
    ParameterError
        ``spec x.toml: 5000 nested arrays/inline tables; limit 16 (--limit max_spec_depth=...)``.
    """
    lim = _limits(limits)
    size = len(text.encode("utf-8", "surrogatepass")) if isinstance(text, str) else len(text)
    if size > lim.max_spec_bytes:
        raise ParameterError(f"{field}: {format_bytes(size)} exceeds the limit {format_bytes(lim.max_spec_bytes)} "
                             f"(--limit max_spec_bytes=...)")
    if isinstance(text, bytes):
        text = text.decode("utf-8", "replace")
    depth = _bracket_depth(_strip_toml_comments(text), "[{", "]}", quotes="'\"")
    if depth > lim.max_spec_depth:
        raise ParameterError(f"{field}: {depth} nested arrays/inline tables; limit {lim.max_spec_depth} "
                             f"(--limit max_spec_depth=...)")
    return text


def _strip_toml_comments(text: str) -> str:
    out = []
    for line in text.splitlines():
        if "#" not in line:
            out.append(line)
            continue
        quote = None
        for i, ch in enumerate(line):
            if quote:
                if ch == quote:
                    quote = None
            elif ch in "'\"":
                quote = ch
            elif ch == "#":
                line = line[:i]
                break
        out.append(line)
    return "\n".join(out)


def check_nesting(obj, *, limits: Limits | None = None, field: str = "spec") -> int:
    """Nesting depth of mappings and lists (walked iteratively: no recursion); returns the depth.

    Parameters
    ----------
    obj : object
        Parsed TOML (mappings, lists, scalars).
    limits : Limits, optional
        Resource limits (default :data:`DEFAULT_LIMITS`).
    field : str
        Parameter or key path named in the message (default ``"spec"``).

    Returns
    -------
    int
        The nesting depth.

    Raises
    ------
    ParameterError
        ``spec: nested 40 tables/arrays deep at a.b[0]...; limit 16 (--limit max_spec_depth=...)``.
    """
    lim = _limits(limits)
    best = 0
    # a node's path is kept as (parent's path, ".key" or "[i]") and written out only for the message
    stack: list[tuple[object, int, tuple]] = [(obj, 0, (None, field))]
    while stack:
        node, depth, where = stack.pop()
        if isinstance(node, Mapping):
            items = [(v, (where, f".{k}")) for k, v in node.items()]
        elif isinstance(node, list | tuple):
            items = [(v, (where, f"[{i}]")) for i, v in enumerate(node)]
        else:
            continue
        depth += 1
        best = max(best, depth)
        if depth > lim.max_spec_depth:
            path = _path_text(where)
            shown = path if len(path) <= 80 else path[:77] + "..."
            raise ParameterError(f"{field}: nested more than {lim.max_spec_depth} tables/arrays deep at {shown} "
                                 f"(--limit max_spec_depth=...)")
        stack.extend((v, depth, w) for v, w in items)
    return best


def _path_text(where: tuple) -> str:
    parts = []
    while where is not None:
        where, part = where
        parts.append(part)
    return "".join(reversed(parts))
