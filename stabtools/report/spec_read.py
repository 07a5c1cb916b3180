"""TOML reading primitives of the scenario spec: key-path errors, a typed table reader, values and ranges.

Owns the one-line error format (``attacks[1].delta1: must be > -1. Got -1.5 instead.``), the typed getters
of one TOML table (:class:`_Table`, which also reads a declared field's default and constraints from its
:func:`~stabtools.report.spec_fields.key` metadata), and the value forms (number, array, range table).

May import: :mod:`stabtools.core.errors`, :mod:`stabtools.models.laws` (``Param``), numpy,
:mod:`stabtools.report.spec_fields`.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from stabtools.core.deprecation import REMOVAL_VERSION
from stabtools.core.errors import ParameterError, SpecError, SpecWarning
from stabtools.models.laws import Param
from stabtools.report import spec_fields as _fields

_REQUIRED = object()
_ROUND = 12  # decimals kept when expanding ranges (0.1 + 2*0.02 -> 0.14, not 0.14000000000000001)
_UNSET = object()


#: TOML keys renamed to the one vocabulary (CHANGELOG "One vocabulary"): table → {old key: new key}.  The old key
#: is read for one release, with a one-line :class:`~stabtools.core.errors.SpecWarning`; giving both is an error.
RENAMED_KEYS = {
    "attacks": {"class": "attack"},
    "analyses.single_vehicle": {"frequencies": "n_grid"},
    "analyses.attack_regions": {"resolution": "n_grid"},
    "analyses.worst_case": {"boundary_points": "n_grid"},
    "analyses.mixed_ring": {"points": "n_grid"},
}


def _renamed_keys(data: dict) -> dict:
    """``data`` (a whole spec) with the old keys of :data:`RENAMED_KEYS` renamed, in the base spec and in every
    ``[sizes.*]`` overlay (whose ``attacks`` table is keyed by attack name); one SpecWarning per old key."""

    def fix(table, path: str, renames: dict):
        if not isinstance(table, dict) or not any(old in table for old in renames):
            return table
        out = dict(table)
        for old, new in renames.items():
            if old in out:
                if new in out:
                    raise _error(f"{path}.{old}", f"renamed '{new}'; give only '{new}'")
                warnings.warn(f"{path}.{old}: renamed '{new}' (the old key is read until {REMOVAL_VERSION})",
                              SpecWarning, stacklevel=2)
                out[new] = out.pop(old)
        return out

    def fix_spec(spec, prefix: str):
        if not isinstance(spec, dict):
            return spec
        out = dict(spec)
        attacks = out.get("attacks")
        if isinstance(attacks, list):
            out["attacks"] = [fix(a, f"{prefix}attacks[{i}]", RENAMED_KEYS["attacks"]) for i, a in enumerate(attacks)]
        elif isinstance(attacks, dict):
            out["attacks"] = {n: fix(a, f"{prefix}attacks.{n}", RENAMED_KEYS["attacks"]) for n, a in attacks.items()}
        analyses = out.get("analyses")
        if isinstance(analyses, dict):
            out["analyses"] = {n: fix(a, f"{prefix}analyses.{n}", RENAMED_KEYS.get(f"analyses.{n}", {}))
                               for n, a in analyses.items()}
        return out

    out = fix_spec(data, "")
    sizes = out.get("sizes")
    if isinstance(sizes, dict):
        out["sizes"] = {n: fix_spec(o, f"sizes.{n}.") for n, o in sizes.items()}
    return out


def _error(path: str, message: str) -> SpecError:
    exc = SpecError(f"{path}: {message}" if path else message)
    exc.path = path
    exc.detail = message
    return exc


def _num(x) -> str:
    x = float(x)
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(int(x)) if x.is_integer() and abs(x) < 1e15 else repr(x)


def _show(value) -> str:
    kind = {bool: "boolean", int: "integer", float: "float", str: "string", list: "array", dict: "table"}.get(
        type(value), type(value).__name__
    )
    text = repr(value)
    if len(text) > 40:
        text = text[:37] + "..."
    return f"{text} ({kind})"


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


class _Table:
    """One TOML table being read: typed getters that record the key path, and an unknown-key check."""

    def __init__(self, data, path: str, keys: tuple[str, ...]):
        if not isinstance(data, dict):
            raise _error(path, f"must be a table. Got {_show(data)} instead.")
        self.data = data
        self.path = path
        self.keys = keys
        unknown = sorted(set(data) - set(keys))
        if unknown:
            raise _error(self.sub(unknown[0]), f"unknown key; expected one of {', '.join(sorted(keys))}")

    def sub(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default=_REQUIRED):
        if key in self.data:
            return self.data[key]
        if default is _REQUIRED:
            raise _error(self.sub(key), "missing required value")
        return default

    def float(self, key, default=_REQUIRED, **bounds) -> float | None:
        value = self.raw(key, default)
        if key not in self.data:
            return value
        return _check_float(value, self.sub(key), **bounds)

    def int(self, key, default=_REQUIRED, *, ge: int | None = None) -> int | None:
        value = self.raw(key, default)
        if key not in self.data:
            return value
        if isinstance(value, bool) or not isinstance(value, int):
            raise _error(self.sub(key), f"must be an integer. Got {_show(value)} instead.")
        if ge is not None and value < ge:
            raise _error(self.sub(key), f"must be >= {ge}. Got {value} instead.")
        return value

    def str(self, key, default=_REQUIRED, *, choices: tuple[str, ...] | None = None) -> str | None:
        value = self.raw(key, default)
        if key not in self.data:
            return value
        if not isinstance(value, str):
            raise _error(self.sub(key), f"must be a string. Got {_show(value)} instead.")
        if choices is not None and value not in choices:
            raise _error(self.sub(key), f"must be one of {', '.join(choices)}. Got {value!r} instead.")
        return value

    def bool(self, key, default=_REQUIRED) -> bool:
        value = self.raw(key, default)
        if key in self.data and not isinstance(value, bool):
            raise _error(self.sub(key), f"must be true or false. Got {_show(value)} instead.")
        return value

    def table(self, key, keys: tuple[str, ...]) -> _Table:
        return _Table(self.raw(key, {}), self.sub(key), keys)

    def read(self, cls, name: str, default=_UNSET, **constraints):
        """The declared field ``name`` of ``cls`` read from this table.

        Parameters
        ----------
        cls : type
            A spec dataclass whose field ``name`` was declared with :func:`~stabtools.report.spec_fields.key`.
        name : str
            The field name (its TOML key may differ).
        default : object, optional
            A derived default replacing the declared one (e.g. ``simulation.duration``).
        **constraints
            Constraints added to (or replacing) the declared ones, e.g. ``gt=start``.

        Returns
        -------
        object
            The checked value, or the default when the key is absent.

        Raises
        ------
        SpecError
            Missing required value, wrong type or violated constraint, with the key path.
        """
        k = _declared(cls, name)
        d = k.default if default is _UNSET else default
        if isinstance(d, str) and d == _fields.REQUIRED:
            d = _REQUIRED
        c = {**k.constraints, **constraints}
        if k.kind == "float":
            return self.float(k.name, d, **c)
        if k.kind == "int":
            return self.int(k.name, d, ge=c.get("ge"))
        if k.kind == "str":
            return self.str(k.name, d, choices=c.get("choices"))
        if k.kind == "bool":
            return self.bool(k.name, d)
        if k.kind == "speed":
            return self.speed(k.name, d, **c)
        if k.kind == "values":
            return self.values(k.name, d, **c)
        raise TypeError(f"{cls.__name__}.{name} ({k.kind}) is read by hand")

    def speed(self, key, default=_REQUIRED, **bounds) -> float | str:
        """A speed [m/s] or the string ``"ring"`` (the unattacked ring's equilibrium speed)."""
        value = self.raw(key, default)
        if isinstance(value, str):
            if value != "ring":
                raise _error(self.sub(key), f"must be a speed [m/s] or 'ring'. Got {value!r} instead.")
            return value
        return _check_float(value, self.sub(key), **bounds)

    def values(self, key, default=_REQUIRED, **bounds) -> tuple[float, ...]:
        """A number, an array of numbers or a range table, each value checked against ``bounds``."""
        if not self.has(key):
            return self.raw(key, default)
        values, is_list = _values(self.raw(key), self.sub(key))
        for j, v in enumerate(values):
            _check_float(v, f"{self.sub(key)}[{j}]" if is_list else self.sub(key), **bounds)
        return values

    def mapping(self, key) -> dict:
        value = self.raw(key, {})
        if not isinstance(value, dict):
            raise _error(self.sub(key), f"must be a table. Got {_show(value)} instead.")
        return value


def _declared(cls, name: str) -> _fields.Key:
    for k in _fields.keys(cls):
        if k.field == name:
            return k
    raise KeyError(f"{cls.__name__} declares no key {name!r}")


def _check_float(value, path: str, *, gt=None, ge=None, lt=None, le=None, allow_inf: bool = False) -> float:
    if not _is_number(value):
        raise _error(path, f"must be a number. Got {_show(value)} instead.")
    x = float(value)
    if math.isnan(x) or (math.isinf(x) and not allow_inf):
        raise _error(path, f"must be finite. Got {_num(x) if not math.isnan(x) else 'nan'} instead.")
    for op, bound, ok in (
        (">", gt, lambda b: x > b),
        (">=", ge, lambda b: x >= b),
        ("<", lt, lambda b: x < b),
        ("<=", le, lambda b: x <= b),
    ):
        if bound is not None and not ok(bound):
            raise _error(path, f"must be {op} {_num(bound)}. Got {_num(x)} instead.")
    return x


def _check_param(param: Param, value, path: str, owner: str) -> float:
    """A parameter value against its declared domain, with the message format ``path: must be > 0. Got …``."""
    x = _check_float(value, path)
    try:
        param.check(x, owner)
    except ParameterError:
        raise _error(path, f"must be {param.domain_text()}. Got {_num(x)} instead.") from None
    return x


def _values(value, path: str) -> tuple[tuple[float, ...], bool]:
    """A number, an array of numbers or a range table -> (values, is_list)."""
    if _is_number(value):
        return (_check_float(value, path),), False
    if isinstance(value, list):
        if not value:
            raise _error(path, "must not be empty")
        return tuple(_check_float(v, f"{path}[{i}]") for i, v in enumerate(value)), True
    if isinstance(value, dict):
        return _range(value, path), False
    raise _error(
        path,
        f"must be a number, an array of numbers or a range table {{start, stop, step|num}}. "
        f"Got {_show(value)} instead.",
    )


def _range(data, path: str) -> tuple[float, ...]:
    t = _Table(data, path, ("start", "stop", "step", "num"))
    start = t.float("start")
    stop = t.float("stop")
    if t.has("step") == t.has("num"):
        raise _error(path, "give exactly one of 'step' or 'num'")
    if t.has("num"):
        num = t.int("num", ge=1)
        if num > 100_000:  # as for step ranges below: refused before anything is expanded
            raise _error(path, f"expands to {num} values; at most 100000")
        if num > 1 and not stop > start:
            raise _error(t.sub("stop"), f"must be > {_num(start)} (start). Got {_num(stop)} instead.")
        return tuple(float(x) for x in np.round(np.linspace(start, stop, num), _ROUND))
    step = t.float("step", gt=0.0)
    if stop < start:
        raise _error(t.sub("stop"), f"must be >= {_num(start)} (start). Got {_num(stop)} instead.")
    count = (stop - start) / step
    if not math.isfinite(count):  # the span (stop - start) / step overflows: far beyond any limit
        raise _error(path, "expands to more than 1e308 values ((stop - start) / step overflows); at most 100000")
    n = math.floor(count + 1e-9)
    if n + 1 > 100_000:
        raise _error(path, f"expands to {n + 1} values; at most 100000")
    return tuple(float(x) for x in np.round(start + step * np.arange(n + 1), _ROUND))
