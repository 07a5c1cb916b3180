"""Car-following models as symbolic acceleration laws ``f(s, dv, v; params)``: by name or from text.

A model is a sympy expression of the bumper-to-bumper gap ``s`` [m], the relative speed
``dv = v_leader - v`` [m/s] and the own speed ``v`` [m/s] (eq. 2.2–2.3), with one :class:`Param` record per
named parameter (default, unit, physical domain and source).  Built-ins are dispatched by name
(:func:`get_model`); custom laws are parsed from text by the safe parser (:func:`custom_model`).  This module
owns those two entry points and re-exports the model type (:mod:`stabtools.models.carfollowing`) and the
published laws (:mod:`stabtools.models.catalog`), so ``from stabtools.models.laws import idm, Param`` works.

May import: :mod:`stabtools.core.errors`, :mod:`stabtools.models.expr`, :mod:`stabtools.models.carfollowing`,
:mod:`stabtools.models.catalog`.

References
----------
.. [1] S. Wang et al., "Cyberattacks on Adaptive Cruise Control Vehicles: An Analytical Characterization"
   (the seed paper; eq. numbers refer to it).  The published laws' references are in
   :mod:`stabtools.models.catalog`.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from collections.abc import Mapping

from stabtools.core.diskcache import read_record, source_hash, write_record
from stabtools.core.errors import ParameterError
from stabtools.models import carfollowing, catalog
from stabtools.models.carfollowing import STATE_NAMES as STATE_NAMES
from stabtools.models.carfollowing import CarFollowingModel as CarFollowingModel
from stabtools.models.carfollowing import LawRecipe as LawRecipe
from stabtools.models.carfollowing import Param as Param
from stabtools.models.carfollowing import state_symbols as state_symbols
from stabtools.models.catalog import MODELS as MODELS
from stabtools.models.catalog import fvdm as fvdm
from stabtools.models.catalog import idm as idm
from stabtools.models.catalog import ovm as ovm
from stabtools.models.catalog import ovrv as ovrv

# the state symbols S, DV, V, made (with sympy) on first use: carfollowing.state_symbols
def __getattr__(name: str):
    if name in ("S", "DV", "V"):
        return getattr(carfollowing, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = [*carfollowing.__all__, *catalog.__all__, "custom_model", "get_model"]


def custom_model(
    expression: str,
    params: Mapping[str, float],
    *,
    name: str = "custom",
    length: float = 5.0,
    units: Mapping[str, str] | None = None,
    domains: Mapping[str, tuple[float | None, float | None]] | None = None,
    max_speed_param: str | None = None,
) -> CarFollowingModel:
    """A model from an expression string, through the safe parser.

    Parameters
    ----------
    expression : str
        Acceleration [m/s^2] in ``s`` [m], ``dv`` [m/s], ``v`` [m/s] and the names in ``params``, e.g.
        ``"k1*(s - eta - tau*v) + k2*dv"``.
    params : mapping
        Parameter defaults by name.  Every name the expression uses must be declared here.
    name : str, default "custom"
        Model name used in messages and reports.
    length : float, default 5.0
        Vehicle length [m].
    units : mapping of name to str, optional
        Unit of each parameter (documentation only).
    domains : mapping of name to (lower, upper), optional
        Exclusive bounds; parameters without an entry are only required to be finite.
    max_speed_param : str, optional
        Parameter bounding the equilibrium speed from above (as IDM's ``v0``), used for root brackets.

    Returns
    -------
    CarFollowingModel
        Its law is a :class:`~stabtools.models.carfollowing.LawRecipe` keyed by the text and the parameter
        symbols; the text is parsed (and validated) here, unless this code has already parsed the same text
        with the same symbols successfully (a record in the on-disk cache), in which case the expression is
        built on first use and no sympy is imported until then.

    Raises
    ------
    ParseError
        If the expression uses a construct or a name outside the whitelist.
    ParameterError
        If a parameter name collides with a state variable or a function, or a value is invalid.

    Examples
    --------
    >>> from stabtools import custom_model, linearize
    >>> acc = custom_model("k1*(s - eta - tau*v) + k2*dv",
    ...                    {"k1": 0.05, "k2": 0.1, "eta": 21.51, "tau": 2.5})
    >>> acc.expr
    dv*k2 + k1*(-eta + s - tau*v)
    >>> round(linearize(acc, 15.0).lambda2, 4)
    0.76
    """
    from stabtools.models.expr import FUNCTION_NAMES, names_in

    domains = dict(domains or {})
    units = dict(units or {})
    records = []
    for key, value in params.items():
        if not isinstance(key, str) or not key.isidentifier():
            raise ParameterError(f"invalid parameter name {key!r} for model {name}")
        if key in STATE_NAMES or key in FUNCTION_NAMES or key == "pi":
            raise ParameterError(f"parameter name '{key}' of model {name} is reserved")
        lo, hi = domains.pop(key, (None, None))
        records.append(Param(key, float(_number(key, value, name)), units.get(key, ""), "", lo, hi))
    if domains:
        raise ParameterError(f"domains given for undeclared parameters of {name}: {', '.join(domains)}")
    records = tuple(records)
    law = _custom_law(expression, records)
    used = set(names_in(expression)) - set(FUNCTION_NAMES)
    unused = [p.name for p in records if p.name not in used]
    if unused:
        raise ParameterError(f"parameters declared but not used by model {name}: {', '.join(unused)}")
    return CarFollowingModel(name, law, records, float(length), f"custom: {expression}", "", max_speed_param)


#: Files whose code decides whether a text parses (part of the key of a parsed-text record).
_PARSE_CODE = ("models/expr.py", "models/laws.py", "models/carfollowing.py", "core/limit_values.py",
               "core/limit_checks.py")


def _parse_law(text: str, params: tuple[Param, ...]):
    """The safe parser's sympy expression of ``text`` in the state symbols and those of ``params``."""
    from stabtools.models.expr import parse_expression

    S, DV, V = state_symbols()
    return parse_expression(text, {"s": S, "dv": DV, "v": V, **{p.name: p.symbol for p in params}})


def _build_custom(text: str, model: CarFollowingModel):
    return _parse_law(text, model.params)


def _custom_law(expression, records: tuple[Param, ...]) -> LawRecipe:
    """A recipe for the text ``expression``, parsed (and so validated) now unless this code has parsed the
    same text with the same parameter symbols before (a record in the on-disk cache ``exprs/``, written only
    after a successful parse): a warm process builds the model without sympy."""
    if not isinstance(expression, str):
        from stabtools.models.expr import parse_expression

        parse_expression(expression, {})  # raises the parser's ParseError ("expression must be a string")
    recipe_key = ("expr", expression, tuple((p.name, p.lower, p.lower_inclusive) for p in records))
    law = LawRecipe(recipe_key, functools.partial(_build_custom, expression))
    text = json.dumps([1, source_hash(_PARSE_CODE, ("sympy",)), recipe_key], allow_nan=False)
    disk = hashlib.sha256(text.encode()).hexdigest()[:32]
    if read_record("exprs", disk) is None:
        expr = _parse_law(expression, records)  # ParseError for an invalid text: nothing is recorded
        carfollowing._BUILT_LAWS[(recipe_key, tuple((p.name, p.symbol) for p in records))] = expr
        write_record("exprs", disk, {"parsed": True})
    return law


def _number(key, value, owner):
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(f"The '{key}' parameter of {owner} must be a number. Got {value!r} instead.")
    if not math.isfinite(value):
        raise ParameterError(f"The '{key}' parameter of {owner} must be finite. Got {value!r} instead.")
    return value


def get_model(name: str, **defaults: float) -> CarFollowingModel:
    """A built-in model by name, optionally with other defaults.

    Parameters
    ----------
    name : str
        ``"idm"``, ``"ovrv"``, ``"ovm"`` or ``"fvdm"``.
    **defaults : float
        Replacements of the model's defaults (units as in the model's ``Param`` records).

    Returns
    -------
    CarFollowingModel

    Raises
    ------
    ParameterError
        ``unknown model 'idn'; choose from fvdm, idm, ovm, ovrv``.

    Examples
    --------
    >>> from stabtools import get_model
    >>> get_model("ovrv", tau=2.0).param("tau").default
    2.0
    >>> get_model("idn")
    Traceback (most recent call last):
    ...
    stabtools.core.errors.ParameterError: unknown model 'idn'; choose from fvdm, idm, ovm, ovrv
    """
    try:
        factory = MODELS[name.lower()]
    except (KeyError, AttributeError):
        raise ParameterError(f"unknown model '{name}'; choose from {', '.join(sorted(MODELS))}") from None
    return factory(**defaults)
