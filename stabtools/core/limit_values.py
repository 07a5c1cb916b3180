"""The resource limits as values: the :class:`Limits` record, its defaults, size parsing and the generic checks.

Owns :class:`Limits` (one field per documented limit, see :mod:`stabtools.core.limits` for the table),
:data:`DEFAULT_LIMITS`, parsing (:func:`parse_size`, :func:`limits_from_items`) and formatting
(:func:`format_bytes`) of the command line's ``--max-memory`` / ``--limit NAME=VALUE``, and the generic
validators every area uses (:func:`check_positive_int`, :func:`check_count`, :func:`check_memory`).  The
per-area validators are in :mod:`stabtools.core.limit_checks`; :mod:`stabtools.core.limits` re-exports both.

May import: :mod:`stabtools.core.errors` and the standard library only (the command line validates before it
loads numpy).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass, fields, replace

from stabtools.core.errors import ParameterError

__all__ = [
    "KIB",
    "MIB",
    "GIB",
    "Limits",
    "DEFAULT_LIMITS",
    "parse_size",
    "format_bytes",
    "limits_from_items",
    "check_positive_int",
    "check_count",
    "check_memory",
]

KIB = 1024
MIB = 1024**2
GIB = 1024**3


@dataclass(frozen=True)
class Limits:
    """Resource limits of one call; the defaults fit a laptop (see the module docstring for the table).

    Parameters
    ----------
    max_memory : int
        Estimated peak memory of one call [bytes] (``--max-memory``).
    max_vehicles : int
        Vehicles of one ring.
    max_dense_vehicles : int
        Vehicles of a ring whose ``2m × 2m`` Jacobian is eigen-solved densely (``O(m³)`` time, ``O(m²)`` memory).
    max_batch : int
        Rings in one simulated batch.
    max_steps : int
        Time steps ``duration / dt`` of one simulation.
    max_vehicle_steps : int
        ``batch × vehicles × steps`` of one simulation.
    max_seconds : int
        Estimated CPU time of one simulation [s], on the engine that would run it
        (:func:`~stabtools.core.limit_checks.simulation_seconds`).
    max_grid_points : int
        Points of one region grid.
    max_attacks : int
        Attacks of one scenario spec.
    max_sweep : int
        Values of one sweep.
    max_expression_length, max_expression_depth, max_expression_nodes, max_function_nesting : int
        Characters, nesting depth, syntax-tree nodes and nested transcendental calls of a model expression.
    max_spec_bytes, max_spec_depth : int
        Size [bytes] and table/array nesting depth of a scenario spec.
    """

    max_memory: int = 4 * GIB
    max_vehicles: int = 100_000
    max_dense_vehicles: int = 1_000
    max_batch: int = 10_000
    max_steps: int = 1_000_000
    max_vehicle_steps: int = 1_000_000_000
    max_seconds: int = 600
    max_grid_points: int = 250_000
    max_attacks: int = 1_000
    max_sweep: int = 10_000
    max_expression_length: int = 2_000
    max_expression_depth: int = 40
    max_expression_nodes: int = 500
    max_function_nesting: int = 4
    max_spec_bytes: int = 1 * MIB
    max_spec_depth: int = 16

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ParameterError(f"The '{f.name}' limit must be a positive integer. Got {value!r} instead.")

    def replace(self, **changes) -> Limits:
        """A copy with some limits changed (``max_memory`` also accepts ``"8GiB"``-style strings).

        Parameters
        ----------
        **changes : int or str
            New values by field name.

        Returns
        -------
        Limits

        Examples
        --------
        >>> from stabtools.core.limits import DEFAULT_LIMITS
        >>> DEFAULT_LIMITS.replace(max_memory="8GiB").max_memory
        8589934592
        """
        unknown = sorted(set(changes) - {f.name for f in fields(self)})
        if unknown:
            raise ParameterError(f"unknown limit '{unknown[0]}'; choose from {', '.join(limit_names())}")
        return replace(self, **{k: _limit_value(k, v) for k, v in changes.items()})


#: The limits used when a caller passes none.
DEFAULT_LIMITS = Limits()


def limit_names() -> tuple[str, ...]:
    """Names of the configurable limits, in declaration order."""
    return tuple(f.name for f in fields(Limits))


_SIZE = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*([kKmMgGtT]?)(i?)([bB]?)\s*$")


def parse_size(text, *, field: str = "--max-memory") -> int:
    """A memory size in bytes from ``4GiB``, ``512M``, ``1.5G``, ``1e9`` or an int.

    Suffixes are binary (``K``/``KiB`` = 1024 bytes, ``M``, ``G``, ``T``); a bare number is bytes.

    Parameters
    ----------
    text : str or int or float
        The size.
    field : str
        Parameter or key path named in the message (default ``"--max-memory"``).

    Returns
    -------
    int
        Bytes.

    Raises
    ------
    ParameterError
        ``--max-memory: '4 GB!' is not a size; use e.g. 4GiB, 512M or 1e9``.

    Examples
    --------
    >>> from stabtools.core.limits import parse_size
    >>> parse_size("4GiB"), parse_size("512M"), parse_size(1e9)
    (4294967296, 536870912, 1000000000)
    """
    if isinstance(text, bool):
        raise ParameterError(f"{field}: {text!r} is not a size; use e.g. 4GiB, 512M or 1e9")
    if isinstance(text, int):
        value = float(text)
    else:
        m = _SIZE.match(str(text))
        if not m:
            raise ParameterError(f"{field}: {str(text)[:40]!r} is not a size; use e.g. 4GiB, 512M or 1e9")
        value = float(m.group(1)) * 1024 ** " KMGT".index((m.group(2) or " ").upper())
    if not (math.isfinite(value) and value >= 1):
        raise ParameterError(f"{field}: size must be at least 1 byte. Got {str(text)[:40]!r} instead.")
    return int(min(value, 2**62))


def _limit_value(name: str, value) -> int:
    if name == "max_memory":
        return parse_size(value, field="max_memory")
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise ParameterError(f"The '{name}' limit must be a positive integer. Got {value!r} instead.") from None
    if isinstance(value, float):
        if not (math.isfinite(value) and value >= 1 and value == int(value)):
            raise ParameterError(f"The '{name}' limit must be a positive integer. Got {value!r} instead.")
        value = int(value)
    return value


def limits_from_items(items: Iterable[str] | None = None, *, max_memory=None, base: Limits = DEFAULT_LIMITS
                      ) -> Limits:
    """Limits from ``NAME=VALUE`` strings (the CLI's ``--limit``) and an optional ``max_memory``.

    Parameters
    ----------
    items : iterable of str, optional
        E.g. ``["max_steps=1e7", "max_grid_points=1000000"]``.
    max_memory : str or int, optional
        ``--max-memory`` (e.g. ``"8GiB"``).
    base : Limits
        The limits the items change.

    Returns
    -------
    Limits

    Raises
    ------
    ParameterError
        For a malformed item, an unknown name or a value that is not a positive integer.
    """
    changes: dict[str, object] = {}
    for item in items or ():
        name, sep, raw = str(item).partition("=")
        name = name.strip().replace("-", "_")
        if not sep:
            raise ParameterError(f"malformed --limit '{item}': expected NAME=VALUE")
        if name not in limit_names():
            raise ParameterError(f"--limit: unknown limit '{name}'; choose from {', '.join(limit_names())}")
        changes[name] = raw.strip()
    if max_memory is not None:
        changes["max_memory"] = max_memory
    return base.replace(**changes) if changes else base


def format_bytes(n: float) -> str:
    """``4294967296`` → ``"4 GiB"``; three significant digits.

    Parameters
    ----------
    n : float
        Size [bytes].

    Returns
    -------
    str

    Examples
    --------
    >>> from stabtools.core.limits import format_bytes
    >>> format_bytes(4294967296)
    '4 GiB'
    """
    n = float(n)
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if abs(n) < 1024 or unit == "EiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{n:.0f} B"
        n /= 1024
    return f"{n:.3g} EiB"  # pragma: no cover


def _g(x: float) -> str:
    """Compact number: ``1e+10``, ``0.1``, ``40``."""
    x = float(x)
    if x.is_integer() and abs(x) < 1e6:
        return str(int(x))
    return f"{x:.3g}"


def _flag(name: str) -> str:
    return "--max-memory" if name == "max_memory" else f"--limit {name}=..."


def _limits(limits: Limits | None) -> Limits:
    if limits is None:
        return DEFAULT_LIMITS
    if not isinstance(limits, Limits):
        raise ParameterError(f"The 'limits' parameter must be a Limits. Got {type(limits).__name__} instead.")
    return limits


# -- generic validators --------------------------------------------------------------------------------------


def check_positive_int(field: str, value, *, minimum: int = 1) -> int:
    """``value`` as an int ``>= minimum`` (bools, non-integral floats and non-numbers are refused).

    Parameters
    ----------
    field : str
        Parameter name used in the message.
    value : object
        Candidate value.
    minimum : int, default 1
        Smallest admissible value.

    Returns
    -------
    int
        The checked value, as an ``int``.

    Raises
    ------
    ParameterError
        ``The 'vehicles' parameter must be an integer >= 1. Got 0 instead.``
    """
    ok = not isinstance(value, bool) and isinstance(value, int | float) and math.isfinite(value)
    if ok and value == int(value) and int(value) >= minimum:
        return int(value)
    raise ParameterError(f"The '{field}' parameter must be an integer >= {minimum}. Got {value!r} instead.")


def check_count(field: str, value, limit_name: str, *, limits: Limits | None = None, command: str = "",
                minimum: int = 1, what: str = "") -> int:
    """A count (vehicles, attacks, sweep values, …) within ``limits.<limit_name>``.

    Parameters
    ----------
    field : str
        The parameter or key path, as the user wrote it (``"vehicles"``, ``"attacks"``, ``"sweep.values"``).
    value : int
        The count.
    limit_name : str
        A :class:`Limits` field.
    command : str
        Prefix of the message (``"ring"``, ``"spec"``); empty for none.
    what : str
        Extra text after the count (e.g. an estimate).
    limits : Limits, optional
        Resource limits (default :data:`DEFAULT_LIMITS`).
    minimum : int, default 1
        Smallest admissible count.

    Returns
    -------
    int
        The checked value, as an ``int``.

    Raises
    ------
    ParameterError
        ``ring: vehicles = 10000000 exceeds the limit 100000 (--limit max_vehicles=...)``.
    """
    n = check_positive_int(field, value, minimum=minimum)
    limit = getattr(_limits(limits), limit_name)
    if n > limit:
        prefix = f"{command}: " if command else ""
        raise ParameterError(f"{prefix}{field} = {n}{what} exceeds the limit {limit} ({_flag(limit_name)})")
    return n


def check_memory(field: str, estimate: float, *, limits: Limits | None = None, command: str = "",
                 detail: str = "") -> float:
    """Refuse work whose estimated peak memory ``estimate`` [bytes] exceeds ``limits.max_memory``.

    Parameters
    ----------
    field : str
        Parameter named in the message.
    estimate : float
        Estimated peak memory [bytes].
    limits : Limits, optional
        Resource limits (default :data:`DEFAULT_LIMITS`).
    command : str
        Prefix of the message (the subcommand or ``"spec"``); empty for none.
    detail : str
        Extra text in the message (what the estimate counts).

    Returns
    -------
    float
        ``estimate``.

    Raises
    ------
    ParameterError
        ``regions: n_grid = 99999999999 → 1e+22 grid points would need ~1.7e+12 EiB; limit 4 GiB (--max-memory)``.
    """
    lim = _limits(limits)
    if not estimate <= lim.max_memory:  # also refuses NaN
        prefix = f"{command}: " if command else ""
        body = detail or f"{field} would need"
        raise ParameterError(f"{prefix}{body} ~{format_bytes(estimate)}; limit {format_bytes(lim.max_memory)} "
                             f"(--max-memory)")
    return estimate
