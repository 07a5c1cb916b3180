"""The one place a spec key is declared: :func:`key` builds a dataclass field carrying its TOML metadata.

Owns the field factory :func:`key`, the record :class:`Key` it stores (TOML name, value kind, unit, constraints,
description, the displayed default and the public API parameters the value feeds) and the look-ups over a
spec dataclass (:func:`keys`, :func:`toml_keys`, :func:`default`).  Every default, unit, constraint and
description of the scenario schema is written once, in a ``key(...)`` call in :mod:`stabtools.report.spec_types`;
the TOML reader (:mod:`stabtools.report.spec_read`, :mod:`stabtools.report.spec_sections`) and the Markdown
schema of ``reports/README.md`` (:mod:`stabtools.report.schema`) read it from there.

May import: the standard library only (it sits below every other spec module).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import MISSING, dataclass

__all__ = ["Key", "key", "keys", "toml_keys", "default", "REQUIRED", "DERIVED"]

#: Marker: the TOML value has no default (``missing required value`` when absent).
REQUIRED = "required"
#: Marker of a value kind: computed by the reader, not a TOML key.
DERIVED = "derived"

_KINDS = ("float", "int", "str", "bool", "values", "speed", "names", "table", "array", "any", DERIVED)
_CONSTRAINTS = ("gt", "ge", "lt", "le", "allow_inf", "choices")


@dataclass(frozen=True)
class Key:
    """One TOML key of the scenario schema.

    Attributes
    ----------
    name : str
        The TOML key (may differ from the dataclass field name).
    kind : str
        How the reader reads it: ``float``, ``int``, ``str``, ``bool``, ``values`` (number, array or range
        table), ``speed`` (a speed [m/s] or ``"ring"``), ``names`` (array of names), ``table``, ``array``,
        ``any`` (read by hand) or ``derived`` (not a TOML key).
    type : str
        The type as documented (``"float > 0"``); generated from ``kind`` and the constraints when not given.
    unit : str
        SI unit of the value (``"m/s"``), empty when dimensionless or not a number.
    doc : str
        One-line description (Markdown).
    default : object
        The default value (``REQUIRED`` when none).
    default_text : str or None
        How the default is shown when it is not a plain value (``"fills the ring"``).
    constraints : dict
        ``gt``, ``ge``, ``lt``, ``le`` (numbers), ``allow_inf`` (bool), ``choices`` (tuple of str), checked by
        the reader with the message ``<path>: must be > 0. Got -1 instead.``
    api : tuple of (str, str)
        ``("module.function", "parameter")`` pairs of the public API this value feeds; the parameter may be a
        dotted attribute path into the default (``"initial.dip"``).  A test checks the defaults agree.
    field : str
        The dataclass field name.
    """

    name: str
    kind: str
    type: str = ""
    unit: str = ""
    doc: str = ""
    default: object = REQUIRED
    default_text: str | None = None
    constraints: dict = dataclasses.field(default_factory=dict)
    api: tuple = ()
    field: str = ""

    def __post_init__(self):
        if self.kind not in _KINDS:
            raise ValueError(f"unknown key kind {self.kind!r}; choose from {', '.join(_KINDS)}")
        unknown = set(self.constraints) - set(_CONSTRAINTS)
        if unknown:
            raise ValueError(f"unknown constraint {sorted(unknown)[0]!r} of key {self.name!r}")
        if not self.type:
            object.__setattr__(self, "type", _type_text(self.kind, self.constraints))

    @property
    def required(self) -> bool:
        """True when the key has no default."""
        return isinstance(self.default, str) and self.default == REQUIRED

    def shown_default(self) -> str:
        """The default as the schema table shows it (Markdown).

        Returns
        -------
        str
        """
        if self.default_text is not None:
            return self.default_text
        if self.required:
            return "**required**"
        return show_value(self.default)


def show_value(value) -> str:
    """A default value in TOML spelling, for the schema table."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'`"{value}"`'
    if isinstance(value, int | float):
        return _num(value)
    if isinstance(value, tuple | list):
        if value and all(isinstance(v, str) for v in value):
            return "`[" + ", ".join(f'"{v}"' for v in value) + "]`"
        return ", ".join(_num(v) for v in value) if value else "`[]`"
    if isinstance(value, dict):
        return "`{}`" if not value else repr(value)
    if value is None:
        return "none"
    return repr(value)


def _num(x) -> str:
    x = float(x)
    if math.isinf(x):
        return "`inf`" if x > 0 else "`-inf`"
    if x.is_integer() and abs(x) < 1e15:
        return repr(int(x))
    return repr(x)


def _type_text(kind: str, c: dict) -> str:
    base = {"int": "integer", "str": "string", "bool": "boolean", "speed": "float", "names": "array of names",
            "any": "", DERIVED: ""}.get(kind, kind)
    if kind in ("float", "int", "values", "speed"):
        lo = ("> " + _plain(c["gt"])) if "gt" in c else ("≥ " + _plain(c["ge"])) if "ge" in c else None
        hi = ("< " + _plain(c["lt"])) if "lt" in c else ("≤ " + _plain(c["le"])) if "le" in c else None
        if "ge" in c and "le" in c:
            base += f" in [{_plain(c['ge'])}, {_plain(c['le'])}]"
        elif lo and hi:
            base += f" {lo}, {hi}"
        elif lo or hi:
            base += f" {lo or hi}"
        if c.get("allow_inf"):
            base += " or `inf`"
        if kind == "speed":
            base += ' or `"ring"`'
    return base


def _plain(x) -> str:
    x = float(x)
    return repr(int(x)) if x.is_integer() else repr(x)


def key(
    default=REQUIRED,
    *,
    kind: str,
    doc: str,
    unit: str = "",
    type: str = "",  # noqa: A002 - the documented column's name
    toml: str | None = None,
    default_text: str | None = None,
    default_factory=None,
    api: tuple = (),
    **constraints,
) -> dataclasses.Field:
    """A dataclass field that declares one TOML key: its default, unit, constraints and description.

    Parameters
    ----------
    default : object, optional
        The default; a tuple, str, number, bool or None (use ``default_factory`` for a dict or a dataclass).
        Omitted: the key is required (the dataclass field then has no default either).
    kind : str
        Value kind read by the TOML reader (see :class:`Key`).
    doc : str
        One-line description (Markdown), shown in the schema table.
    unit : str, optional
        SI unit of the value.
    type : str, optional
        Documented type; generated from ``kind`` and the constraints when empty.
    toml : str, optional
        The TOML key name when it differs from the field name.
    default_text : str, optional
        How a derived default is shown (``"fills the ring"``).
    default_factory : callable, optional
        Factory of a mutable default.
    api : tuple of (str, str), optional
        Public API parameters this value feeds (see :class:`Key`).
    **constraints
        ``gt``, ``ge``, ``lt``, ``le``, ``allow_inf``, ``choices``.

    Returns
    -------
    dataclasses.Field
        With ``metadata["key"]`` the :class:`Key` (its ``name`` is filled in by :func:`keys`).

    Raises
    ------
    ValueError
        An unknown kind or constraint.
    """
    if default_factory is not None:
        shown = default_factory()
    else:
        shown = default
    record = Key(toml or "", kind, type, unit, doc, shown, default_text, dict(constraints), tuple(api))
    kw = {"metadata": {"key": record}}
    if default_factory is not None:
        return dataclasses.field(default_factory=default_factory, **kw)
    if isinstance(default, str) and default == REQUIRED:
        return dataclasses.field(**kw)
    return dataclasses.field(default=default, **kw)


@functools.cache
def keys(cls) -> tuple[Key, ...]:
    """The :class:`Key` of every declared field of the dataclass ``cls``, in field order (cached per class: the
    spec loader asks for them once per key it reads).

    Parameters
    ----------
    cls : type
        A spec dataclass.

    Returns
    -------
    tuple of Key
        Derived fields included (``kind == "derived"``); fields declared without :func:`key` are skipped.
    """
    out = []
    for f in dataclasses.fields(cls):
        record = f.metadata.get("key")
        if record is None:
            continue
        out.append(dataclasses.replace(record, name=record.name or f.name, field=f.name))
    return tuple(out)


def toml_keys(cls, *extra: Key) -> tuple[str, ...]:
    """The TOML key names ``cls`` accepts (derived fields excluded), followed by ``extra`` keys.

    Parameters
    ----------
    *extra : Key
        Additional keys.

    Returns
    -------
    tuple of str
    """
    return tuple(k.name for k in (*keys(cls), *extra) if k.kind != DERIVED)


def default(cls, name: str):
    """The declared default of field ``name`` of ``cls`` (``REQUIRED`` when none).

    Parameters
    ----------
    name : str
        Field name.

    Returns
    -------
    object

    Raises
    ------
    KeyError
        ``cls`` has no declared field ``name``.
    """
    for f in dataclasses.fields(cls):
        if f.name == name:
            if f.default is not MISSING:
                return f.default
            if f.default_factory is not MISSING:
                return f.default_factory()
            return REQUIRED
    raise KeyError(name)
