"""Attack transforms: a car-following model in, an attacked model (attack gains as symbols) out.

* Type I, on the control command (eq. 2.6–2.8): ``F1 = f(s, dv, v) + δ v``.
* Type II, false data on the measurements (eq. 2.10–2.11): ``F2 = f(s (1 + δ1), dv (1 + δ2), v)``.
* Combined (Remark 4.1, omitted by the paper): ``F = f(s (1 + δ1), dv (1 + δ2), v) + δ v``.

The attacked model is an ordinary :class:`~stabtools.models.laws.CarFollowingModel`, so equilibrium,
linearisation, λ2, ``G(s)`` and the ring work on it unchanged.
"""

from __future__ import annotations

import functools
from dataclasses import replace

from stabtools.core.deprecation import renamed_keywords
from stabtools.core.errors import ParameterError
from stabtools.models.laws import CarFollowingModel, LawRecipe, Param, state_symbols

__all__ = ["ATTACKS", "type1", "type2", "combined", "attack_model", "ensure_attacked", "DELTA", "DELTA1", "DELTA2"]

#: Type I attack gain δ [1/s] (eq. 2.7).
DELTA = Param("delta", 0.0, "1/s", "Type I attack gain (eq. 2.7)", source="eq. 2.7")
#: Type II false-data factor on the gap, δ1 > −1 [-] (eq. 2.11, 4.4).
DELTA1 = Param("delta1", 0.0, "", "Type II gap falsification factor (eq. 2.11)", lower=-1.0, source="eq. 4.4")
#: Type II false-data factor on the relative speed, δ2 > −1 [-] (eq. 2.11, 4.4).
DELTA2 = Param("delta2", 0.0, "", "Type II relative-speed falsification factor (eq. 2.11)", lower=-1.0,
               source="eq. 4.4")

ATTACKS = ("type1", "type2", "combined")


def _attacked(kind: str, f):
    """The law ``f`` (a sympy expression) under the attack ``kind`` (eq. 2.8, 2.10, Remark 4.1)."""
    S, DV, V = state_symbols()
    if kind != "type1":
        f = f.subs({S: S * (1 + DELTA1.symbol), DV: DV * (1 + DELTA2.symbol)}, simultaneous=True)
    return f + DELTA.symbol * V if kind in ("type1", "combined") else f


def _attacked_recipe(base: LawRecipe, kind: str, model: CarFollowingModel):
    # the clean law from the attacked model's own records (the clean parameters come first, same symbols)
    return _attacked(kind, base.build(model))


def _extend(model: CarFollowingModel, extra: tuple[Param, ...], kind: str, defaults) -> CarFollowingModel:
    if model.attack is not None:
        raise ParameterError(f"model {model.name} is already attacked ({model.attack})")
    clash = {p.name for p in extra} & set(model.param_names)
    if clash:
        raise ParameterError(f"model {model.name} already has parameter(s) {', '.join(sorted(clash))}")
    if isinstance(model.law, LawRecipe):  # stays a recipe: built (and sympy imported) on first use
        law = LawRecipe((kind, model.law.key), functools.partial(_attacked_recipe, model.law, kind))
    else:
        law = _attacked(kind, model.expr)
    attacked = replace(model, name=f"{model.name}+{kind}", law=law, params=model.params + extra, attack=kind,
                       description=f"{model.description} under {kind} attack")
    return attacked.with_defaults(**defaults) if defaults else attacked


def type1(model: CarFollowingModel, **defaults: float) -> CarFollowingModel:
    """Type I attack ``f + δ·v`` (eq. 2.8; eq. 2.16 for OVRV).

    Parameters
    ----------
    model : CarFollowingModel
        The clean ACC law ``f``.
    **defaults : float
        Default of the attack gain ``delta`` [1/s] (0 unless given).

    Returns
    -------
    CarFollowingModel
        The attacked law ``F1 = f + δ v`` with the parameter ``delta`` appended.

    Examples
    --------
    >>> from stabtools import ovrv, type1, linearize
    >>> attacked = type1(ovrv())
    >>> attacked.expr
    delta*v + dv*k2 + k1*(-eta + s - tau*v)
    >>> [round(b, 3) for b in linearize(attacked, 15.0, params={"delta": 0.06}).beta]
    [0.05, 0.1, -0.065]
    """
    return _extend(model, (DELTA,), "type1", defaults)


def type2(model: CarFollowingModel, **defaults: float) -> CarFollowingModel:
    """Type II attack ``f(s(1+δ1), Δv(1+δ2), v)`` (eq. 2.10–2.11; eq. 2.17 for OVRV).

    Parameters
    ----------
    model : CarFollowingModel
        The clean ACC law ``f``.
    **defaults : float
        Defaults of the false-data gains ``delta1`` and ``delta2`` [-] (0 unless given).

    Returns
    -------
    CarFollowingModel
        The attacked law ``F2`` with the parameters ``delta1`` and ``delta2`` appended.

    Examples
    --------
    >>> from stabtools import ovrv, type2
    >>> type2(ovrv()).expr
    dv*k2*(delta2 + 1) + k1*(-eta + s*(delta1 + 1) - tau*v)
    """
    return _extend(model, (DELTA1, DELTA2), "type2", defaults)


def combined(model: CarFollowingModel, **defaults: float) -> CarFollowingModel:
    """Type I and Type II together (Remark 4.1): ``f(s(1+δ1), Δv(1+δ2), v) + δ v``.

    Parameters
    ----------
    model : CarFollowingModel
        The clean ACC law ``f``.
    **defaults : float
        Defaults of ``delta`` [1/s], ``delta1`` and ``delta2`` [-].

    Returns
    -------
    CarFollowingModel
    """
    return _extend(model, (DELTA, DELTA1, DELTA2), "combined", defaults)


_TRANSFORMS = {"type1": type1, "type2": type2, "combined": combined}


@renamed_keywords(kind="attack")
def attack_model(model: CarFollowingModel, attack: str, **defaults: float) -> CarFollowingModel:
    """Apply the attack named ``attack`` (``type1``, ``type2`` or ``combined``).

    Parameters
    ----------
    model : CarFollowingModel
        The clean law.
    attack : str
        Attack class: ``"type1"`` (eq. 2.8), ``"type2"`` (eq. 2.10) or ``"combined"`` (``kind=`` before 0.2,
        deprecated).
    **defaults : float
        Defaults of the attack gains.

    Returns
    -------
    CarFollowingModel
        The attacked law: ``model`` with the attack class's gains as extra parameters.

    Raises
    ------
    ParameterError
        For an attack name other than ``"type1"``, ``"type2"`` or ``"combined"``.
    """
    try:
        transform = _TRANSFORMS[attack]
    except KeyError:
        raise ParameterError(f"unknown attack '{attack}'; choose from {', '.join(ATTACKS)}") from None
    return transform(model, **defaults)


@renamed_keywords(kind="attack")
def ensure_attacked(model: CarFollowingModel, attack: str, *, allowed: tuple[str, ...] = ATTACKS
                    ) -> CarFollowingModel:
    """``model`` under ``attack``: a clean model is transformed, an attacked one must match ``attack``.

    Parameters
    ----------
    model : CarFollowingModel
        Clean or already attacked law.
    attack : str
        Attack class: ``"type1"``, ``"type2"`` or ``"combined"`` (``kind=`` before 0.2, deprecated).
    allowed : tuple of str
        Attack names accepted by the caller.

    Returns
    -------
    CarFollowingModel
        The model under ``attack``.

    Raises
    ------
    ParameterError
        For an attack name outside ``allowed``, or a model already attacked by another class.
    """
    if attack not in allowed:
        raise ParameterError(f"unknown attack '{attack}'; choose from {', '.join(allowed)}")
    if model.attack is None:
        return attack_model(model, attack)
    if model.attack != attack:
        raise ParameterError(f"model {model.name} is attacked by {model.attack}, not {attack}")
    return model
