"""The car-following model type: state symbols, :class:`Param` records, :class:`CarFollowingModel` and its compilation.

A model is a sympy expression of the bumper-to-bumper gap ``s`` [m], the relative speed
``dv = v_leader - v`` [m/s] and the own speed ``v`` [m/s] (eq. 2.2–2.3), with one :class:`Param` record per
named parameter (default, unit, physical domain and source).  This module owns that type, the state symbols
``S``, ``DV``, ``V`` (made on first use, :func:`state_symbols`), :class:`LawRecipe` (a law built on first
use: no sympy import until then) and the compilation of a law to numeric callables (``f``, ``β1``, ``β2``, ``β3``, cached
per law, with guards against complex and undefined values).  The published laws are in
:mod:`stabtools.models.catalog`; dispatch by name and custom laws from text are in :mod:`stabtools.models.laws`.

May import: :mod:`stabtools.core.errors`, :mod:`stabtools.models.expr`, numpy, sympy.

References
----------
.. [1] S. Wang et al., "Cyberattacks on Adaptive Cruise Control Vehicles: An Analytical Characterization"
   (the seed paper; eq. numbers refer to it).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np

from stabtools.core.errors import ModelError, ParameterError
from stabtools.core.lazy import sympy as sp

__all__ = [
    "S",
    "DV",
    "V",
    "STATE_NAMES",
    "Param",
    "LawRecipe",
    "CarFollowingModel",
    "state_symbols",
]

STATE_NAMES = ("s", "dv", "v")


def state_symbols() -> tuple:
    """The state symbols ``(S, DV, V)``: bumper-to-bumper gap ``s`` [m] (positive), relative speed
    ``dv = v_leader - v`` [m/s] (real; eq. 2.3) and own speed ``v`` [m/s] (non-negative).

    Built on first use (importing sympy then) and bound as this module's globals ``S``, ``DV``, ``V``, which
    ``from stabtools.models.carfollowing import S`` also reaches (module ``__getattr__``).

    Returns
    -------
    tuple of sympy.Symbol
    """
    g = globals()
    if "S" not in g:
        g["S"], g["DV"], g["V"] = (sp.Symbol("s", positive=True), sp.Symbol("dv", real=True),
                                   sp.Symbol("v", nonnegative=True))
    return g["S"], g["DV"], g["V"]


def __getattr__(name: str):
    if name in ("S", "DV", "V"):
        return state_symbols()[("S", "DV", "V").index(name)]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass(frozen=True)
class Param:
    """One named model parameter: default, unit, physical domain and source.

    Parameters
    ----------
    name : str
        Name used in expressions, ``--set`` and TOML.
    default : float
        Default value, in ``unit``.
    unit : str
        Unit, e.g. ``"m"``, ``"s"``, ``"m/s^2"``; ``""`` for dimensionless.
    description : str
        One line.
    lower, upper : float or None
        Domain bounds; ``None`` for unbounded.
    lower_inclusive, upper_inclusive : bool
        Whether the bound itself is admissible.
    source : str
        Where the default comes from (e.g. ``"Table 1"``).
    """

    name: str
    default: float
    unit: str = ""
    description: str = ""
    lower: float | None = None
    upper: float | None = None
    lower_inclusive: bool = False
    upper_inclusive: bool = False
    source: str = ""

    @functools.cached_property
    def symbol(self) -> sp.Symbol:
        """The sympy symbol, with assumptions taken from the domain (built once per record)."""
        if self.lower is not None and self.lower >= 0:
            if self.lower > 0 or not self.lower_inclusive:
                return sp.Symbol(self.name, positive=True)
            return sp.Symbol(self.name, nonnegative=True)
        return sp.Symbol(self.name, real=True)

    def domain_text(self) -> str:
        """Human-readable domain, e.g. ``"> 0"`` or ``"> -1 and < 1"``.

        Returns
        -------
        str
            The domain as text, ``""`` when unbounded.
        """
        parts = []
        if self.lower is not None:
            parts.append(f"{'>=' if self.lower_inclusive else '>'} {_fmt(self.lower)}")
        if self.upper is not None:
            parts.append(f"{'<=' if self.upper_inclusive else '<'} {_fmt(self.upper)}")
        return " and ".join(parts) if parts else "finite"

    def check(self, value, owner: str = "model"):
        """Validate a value (scalar or array) against the domain; return it as float or ndarray.

        Parameters
        ----------
        value : float or array_like
            Candidate value, in ``unit``.
        owner : str, default "model"
            Name of the model the parameter belongs to, used in the error message.

        Returns
        -------
        float or ndarray
            ``value`` as a float (scalar input) or a float array.

        Raises
        ------
        ParameterError
            ``The 'k1' parameter of ovrv must be > 0. Got -0.1 instead.``
        """
        if type(value) is float:  # the common case, in Python floats: the same comparisons, no array
            ok = math.isfinite(value)
            if self.lower is not None:
                ok = ok and (value >= self.lower if self.lower_inclusive else value > self.lower)
            if self.upper is not None:
                ok = ok and (value <= self.upper if self.upper_inclusive else value < self.upper)
            if ok:
                return value
        arr = np.asarray(value, dtype=float) if not isinstance(value, bool) else None
        if arr is None or arr.dtype.kind not in "fiu":
            raise ParameterError(f"The '{self.name}' parameter of {owner} must be a number. Got {value!r} instead.")
        bad = ~np.isfinite(arr)
        if self.lower is not None:
            bad |= (arr < self.lower) if self.lower_inclusive else (arr <= self.lower)
        if self.upper is not None:
            bad |= (arr > self.upper) if self.upper_inclusive else (arr >= self.upper)
        if np.any(bad):
            got = arr[bad].flat[0] if arr.ndim else arr.item()
            raise ParameterError(
                f"The '{self.name}' parameter of {owner} must be {self.domain_text()}. Got {_fmt(got)} instead."
            )
        return arr.item() if arr.ndim == 0 else arr


def _fmt(x: float) -> str:
    x = float(x)
    return repr(int(x)) if x.is_integer() and abs(x) < 1e15 else repr(x)


@dataclass(frozen=True)
class LawRecipe:
    """A law given by how to build it: the sympy expression is made on first use, not at construction.

    The catalog's laws and the attack transforms of them are recipes, so a model can be built, compared,
    hashed, validated and simulated from its cached numeric artefacts (:mod:`stabtools.models.numerics`)
    without importing sympy.

    Parameters
    ----------
    key : tuple
        A sympy-free identity of the law: equal keys build equal expressions from equal parameter symbols
        (``("catalog", "idm")``, ``("type1", ("catalog", "ovrv"))``); the model's equality and hash use it.
    build : callable
        ``build(model) -> sympy.Expr`` in :data:`S`, :data:`DV`, :data:`V` and ``model``'s parameter symbols.
    """

    key: tuple
    build: Callable = field(compare=False, hash=False, repr=False)


#: Expressions built from recipes, by recipe key and parameter symbols (one build per law per process).
_BUILT_LAWS: dict[tuple, object] = {}


@dataclass(frozen=True)
class CarFollowingModel:
    """An acceleration law ``f(s, dv, v; params)`` with its parameters (eq. 2.2).

    Parameters
    ----------
    name : str
        Model name (``"idm"``, ``"ovrv"``, ...).
    law : sympy.Expr or LawRecipe
        Acceleration [m/s^2] in the symbols :data:`S`, :data:`DV`, :data:`V` and the parameter symbols, or a
        :class:`LawRecipe` that builds it on first use (read it as :attr:`expr`).
    params : tuple of Param
        Parameter records, in the order the compiled functions take them.
    length : float
        Vehicle length [m] (Table 1: 5 m).
    description, reference : str
        Documentation.
    max_speed_param : str or None
        Name of a parameter bounding the equilibrium speed from above (IDM: ``"v0"``), used for clear
        errors and root brackets.
    attack : str or None
        Attack class applied to the law (``"type1"``, ``"type2"``, ``"combined"``) or ``None`` for a clean law.
    """

    name: str
    law: object
    params: tuple[Param, ...]
    length: float = 5.0
    description: str = ""
    reference: str = ""
    max_speed_param: str | None = None
    attack: str | None = field(default=None, compare=True)

    def __post_init__(self):
        names = [p.name for p in self.params]
        if len(set(names)) != len(names):
            raise ParameterError(f"duplicate parameter names in model {self.name}: {names}")
        if not (math.isfinite(self.length) and self.length >= 0):
            raise ParameterError(
                f"The 'length' parameter of {self.name} must be >= 0. Got {self.length!r} instead."
            )
        for p in self.params:
            p.check(p.default, self.name)
        if not isinstance(self.law, LawRecipe):
            self._check_symbols(self.law)

    def _check_symbols(self, expr) -> None:
        allowed = {*state_symbols(), *self.symbols}
        extra = expr.free_symbols - allowed
        if extra:
            raise ParameterError(
                f"model {self.name} uses undeclared symbols: {', '.join(sorted(map(str, extra)))}"
            )

    @property
    def expr(self):
        """The law as a sympy expression (built from the :class:`LawRecipe` on first read)."""
        law = self.law
        if not isinstance(law, LawRecipe):
            return law
        built = self.__dict__.get("_expr")
        if built is None:
            memo = (law.key, tuple((p.name, p.symbol) for p in self.params))
            built = _BUILT_LAWS.get(memo)
            if built is None:
                built = law.build(self)
                self._check_symbols(built)
                _BUILT_LAWS[memo] = built
            object.__setattr__(self, "_expr", built)
        return built

    @property
    def law_key(self) -> tuple:
        """A hashable identity of the law that needs no sympy: the recipe's key, else the expression."""
        law = self.law
        return ("recipe", law.key) if isinstance(law, LawRecipe) else ("expr", law)

    # -- parameters -------------------------------------------------------------------------------
    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    @property
    def symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(p.symbol for p in self.params)

    @property
    def defaults(self) -> dict[str, float]:
        """Default parameter values, by name."""
        return {p.name: p.default for p in self.params}

    def param(self, name: str) -> Param:
        """The parameter record named ``name``.

        Parameters
        ----------
        name : str
            Parameter name.

        Returns
        -------
        Param

        Raises
        ------
        ParameterError
            If the model has no such parameter.
        """
        for p in self.params:
            if p.name == name:
                return p
        raise ParameterError(self._unknown(name))

    def _unknown(self, name: str) -> str:
        choices = ", ".join(self.param_names) or "(none)"
        return f"unknown parameter '{name}' for model {self.name}; choose from {choices}"

    def resolve(self, params: Mapping[str, object] | None = None) -> dict[str, object]:
        """Defaults overridden by ``params``, each validated against its domain.

        Values may be numpy arrays (they broadcast through every compiled function).

        Parameters
        ----------
        params : mapping of str to float or array_like, optional
            Overrides by parameter name.

        Returns
        -------
        dict
            Every parameter of the model by name, in model order.

        Raises
        ------
        ParameterError
            For an unknown name, a non-finite value or a value outside the domain.
        """
        values = self.defaults
        for key, value in (params or {}).items():
            if key not in values:
                raise ParameterError(self._unknown(key))
            values[key] = self.param(key).check(value, self.name)
        return values

    def with_defaults(self, **values: float) -> CarFollowingModel:
        """A copy whose defaults are replaced by ``values`` (validated).

        Parameters
        ----------
        **values : float
            New defaults by parameter name.

        Returns
        -------
        CarFollowingModel
        """
        resolved = self.resolve(values)
        new = tuple(replace(p, default=float(resolved[p.name])) for p in self.params)
        return replace(self, params=new)  # the law (a recipe stays a recipe) is shared

    def values(self, params: Mapping[str, object] | None = None) -> tuple:
        """Parameter values in model order (what the compiled functions take).

        Parameters
        ----------
        params : mapping, optional
            Overrides of the defaults (see :meth:`resolve`).

        Returns
        -------
        tuple
            One value (float or ndarray) per parameter.
        """
        resolved = self.resolve(params)
        return tuple(resolved[n] for n in self.param_names)

    # -- compiled numerics ------------------------------------------------------------------------
    @property
    def compiled(self) -> CompiledModel:
        """Symbolic derivatives and lambdified numpy functions, derived once per law (cached)."""
        return _compile(self.expr, self.symbols)

    def accel(self, gap, dv, speed, params: Mapping[str, object] | None = None) -> np.ndarray:
        """Acceleration ``f(s, dv, v)`` [m/s^2]; broadcasts over arrays (eq. 2.2).

        Parameters
        ----------
        gap : float or array_like
            Gap ``s`` to the leader [m].
        dv : float or array_like
            Relative speed ``Δv = v_leader − v`` [m/s] (eq. 2.3).
        speed : float or array_like
            Own speed ``v`` [m/s].
        params : mapping, optional
            Parameter overrides.

        Returns
        -------
        ndarray
            Acceleration [m/s^2].

        Examples
        --------
        >>> from stabtools import ovrv
        >>> round(float(ovrv().accel(60.0, 0.0, 15.0)), 4)
        0.0495
        """
        return self.compiled.f(gap, dv, speed, *self.values(params))

    def __repr__(self) -> str:
        return f"CarFollowingModel(name={self.name!r}, expr={sp.sstr(self.expr)!r})"

    def _repr_markdown_(self) -> str:
        rows = "\n".join(
            f"| `{p.name}` | {_fmt(p.default)} | {p.unit} | {p.domain_text()} | {p.description} |"
            for p in self.params
        )
        return (
            f"**{self.name}**: $\\dot v = {sp.latex(self.expr)}$ (length {self.length} m)\n\n"
            f"| parameter | default | unit | domain | description |\n|---|---|---|---|---|\n{rows}\n"
        )


@dataclass(frozen=True)
class CompiledModel:
    """Derived expressions of one law (the same object for every model sharing the law)."""

    f_expr: sp.Expr
    beta_exprs: tuple[sp.Expr, sp.Expr, sp.Expr]
    f: Callable
    f0: Callable
    beta: Callable


@lru_cache(maxsize=256)
def _compile(expr: sp.Expr, symbols: tuple[sp.Symbol, ...]) -> CompiledModel:
    # β1 = ∂f/∂s, β2 = ∂f/∂Δv, β3 = ∂f/∂v evaluated at Δv = 0 (eq. 3.1); still functions of (s, v) so the
    # equilibrium gap can be supplied separately.
    S, DV, V = state_symbols()
    betas = tuple(sp.powsimp(sp.expand_power_base(sp.diff(expr, x).subs(DV, 0))) for x in (S, DV, V))
    args = (S, DV, V, *symbols)
    # the numpy module itself, not "numpy": sympy's "numpy" namespace runs `from numpy import *`, which loads
    # numpy.f2py, numpy.testing, ... (≈ 0.2 s of every process start); the generated code is the same
    mods = [{"Heaviside": _heaviside}, np]
    text = sp.sstr(expr)
    if expr.has(sp.AccumBounds):  # e.g. atan(zoo + ...) after simplification: a set of values, not a number
        raise ModelError(f"model law {_short(text)} is undefined (an accumulation bound, not a number): a model "
                         "law must be real and finite")
    f = _guarded(sp.lambdify(args, expr, modules=mods), text, broadcast=True)
    f0_expr = expr.subs(DV, 0)
    if _not_real(f0_expr):  # e.g. c/dv: zoo at dv = 0, which lambdify cannot even print
        f0 = _undefined_at_equilibrium(text, f0_expr)
    else:
        f0 = _guarded(sp.lambdify((S, V, *symbols), f0_expr, modules=mods), text, broadcast=True)
    undefined = [(x, b) for x, b in zip(("s", "dv", "v"), betas, strict=True) if _not_real(b)]
    if undefined:
        beta_vec = _undefined(text, *undefined[0])
    else:
        beta_vec = _guarded(sp.lambdify((S, V, *symbols), list(betas), modules=mods), text, broadcast=False)
    return CompiledModel(expr, betas, f, f0, beta_vec)


def _not_real(expr: sp.Expr) -> bool:
    return any(expr.has(a) for a in (sp.zoo, sp.nan, sp.oo, -sp.oo, sp.I))


def _short(text: str, n: int = 80) -> str:
    return repr(text if len(text) <= n else text[: n - 3] + "...")


def _undefined(text: str, var: str, beta: sp.Expr) -> Callable:
    """A stand-in for β whose derivative is undefined at Δv = 0 (``sqrt(dv)``): raises when evaluated."""

    def beta_vec(*_args):
        raise ModelError(f"model law {_short(text)}: the derivative ∂f/∂{var} at dv = 0 is undefined "
                         f"({_short(sp.sstr(beta), 40)}); the law cannot be linearised")

    return beta_vec


def _undefined_at_equilibrium(text: str, f0: sp.Expr) -> Callable:
    """A stand-in for ``f(s, 0, v)`` of a law undefined at Δv = 0 (``c/dv``): raises when evaluated."""

    def f0_vec(*_args):
        raise ModelError(f"model law {_short(text)} is undefined at dv = 0 ({_short(sp.sstr(f0), 40)}); "
                         "it has no equilibrium")

    return f0_vec


def _guarded(fn: Callable, text: str, *, broadcast: bool) -> Callable:
    """Wrap a lambdified law: complex values raise :class:`ModelError`; constants broadcast to the inputs;
    Python-float overflow or division by zero (scalar inputs) is a :class:`ModelError` too."""

    def call(*args):
        try:
            out = fn(*args)
        except (OverflowError, ZeroDivisionError) as exc:
            what = "overflows the float range" if isinstance(exc, OverflowError) else "divides by zero"
            raise ModelError(f"model law {_short(text)} {what} at the evaluated state") from None
        return _real_output(out, args, text, broadcast)

    call.__wrapped__ = fn
    return call


def _real_output(out, args, text: str, broadcast: bool):
    if isinstance(out, list):
        return [_real_output(o, args, text, False) for o in out]
    kind = getattr(out, "dtype", None)
    kind = kind.kind if kind is not None else ("c" if isinstance(out, complex) else None)
    if kind == "c":
        arr = np.asarray(out)
        with np.errstate(invalid="ignore"):
            complex_at = np.isfinite(arr.imag) & (arr.imag != 0)
        if np.any(complex_at):
            value = arr[complex_at].flat[0] if arr.ndim else arr.item()
            raise ModelError(f"model law {_short(text)} takes a complex value ({value:.6g}) at the evaluated "
                             "state; a model law must be real-valued")
        out = arr.real if arr.ndim else float(arr.real)
    if broadcast and np.ndim(out) == 0:
        shapes = [np.shape(a) for a in args if isinstance(a, np.ndarray)]
        if shapes and not isinstance(out, np.ndarray):  # a constant law (f = 0) still returns one value per input point
            return np.full(np.broadcast_shapes(*shapes), float(out))
    return out


def _heaviside(x, h0=0.5):
    return np.heaviside(x, h0)
