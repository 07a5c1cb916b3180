"""Translate sympy expression trees into casadi (SX or MX) expressions.

The translation walks the tree node by node (no strings are ever parsed or evaluated): ``Add``, ``Mul``,
``Pow`` (``sqrt``, negative, rational and symbolic exponents), numbers and ``pi``/``E``, symbols through a
caller-supplied mapping, the elementary functions the safe parser admits (``exp``, ``log``, ``tanh``,
``sinh``, ``cosh``, ``sin``, ``cos``, ``atan``, ``Abs`` → ``fabs``, ``Max`` → ``fmax``, ``Min`` → ``fmin``),
the nodes that appear in derivatives of those (``Heaviside`` → ``if_else`` with value ``H0`` (default 1/2)
at 0, ``sign``) and ``Piecewise`` with relational conditions.  Any other node raises
:class:`~stabtools.core.errors.ParameterError` naming it.

Shared subtrees are translated once (memoised on the sympy node), so expression DAGs do not blow up.

Owns: :func:`to_casadi`, :func:`casadi_function`.  May import: ``core``, sympy and casadi (no other
``regions`` module).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import casadi as ca
import sympy as sp

from stabtools.core.errors import ParameterError

__all__ = ["to_casadi", "casadi_function"]

_UNARY = {
    sp.exp: ca.exp,
    sp.log: ca.log,
    sp.tanh: ca.tanh,
    sp.sinh: ca.sinh,
    sp.cosh: ca.cosh,
    sp.sin: ca.sin,
    sp.cos: ca.cos,
    sp.tan: ca.tan,
    sp.atan: ca.atan,
    sp.asin: ca.asin,
    sp.acos: ca.acos,
    sp.Abs: ca.fabs,
    sp.sign: ca.sign,
}

_RELATIONALS = {
    sp.StrictGreaterThan: lambda a, b: a > b,
    sp.GreaterThan: lambda a, b: a >= b,
    sp.StrictLessThan: lambda a, b: a < b,
    sp.LessThan: lambda a, b: a <= b,
    sp.Equality: lambda a, b: a == b,
    sp.Unequality: lambda a, b: a != b,
}


def _number(expr: sp.Basic) -> float:
    try:
        value = float(expr)
    except TypeError:
        value = math.nan
    if not math.isfinite(value):
        try:
            shown = sp.sstr(expr)
            shown = shown if len(shown) <= 40 else shown[:24] + "..." + shown[-12:]
        except (ArithmeticError, ValueError):  # a Float beyond the double range cannot even be printed
            shown = "(beyond the double range)"
        raise ParameterError(f"cannot translate the non-finite number {shown} to casadi")
    return value


def _fold(fun, args):
    out = args[0]
    for a in args[1:]:
        out = fun(out, a)
    return out


def _heaviside(x, h0):
    return ca.if_else(x > 0, 1.0, ca.if_else(x < 0, 0.0, h0))


class _Translator:
    def __init__(self, mapping: Mapping[sp.Symbol, object]):
        self.mapping = mapping
        self.memo: dict[sp.Basic, object] = {}

    def __call__(self, expr: sp.Basic):
        try:
            return self.memo[expr]
        except KeyError:
            pass
        out = self._visit(expr)
        self.memo[expr] = out
        return out

    def _visit(self, e: sp.Basic):  # noqa: C901 - one dispatch table
        if e.is_Number or isinstance(e, sp.NumberSymbol):
            if e.is_real is False or isinstance(e, sp.core.numbers.ImaginaryUnit):
                raise ParameterError(f"cannot translate the complex number {e} to casadi")
            return ca.pi if e is sp.pi else _number(e)
        if e is sp.true or e is sp.false:
            return 1.0 if e is sp.true else 0.0
        if isinstance(e, sp.Symbol):
            if e in self.mapping:
                return self.mapping[e]
            known = ", ".join(sorted(str(k) for k in self.mapping)) or "(none)"
            raise ParameterError(f"symbol '{e}' has no casadi counterpart; mapped symbols: {known}")
        if e is sp.I:
            raise ParameterError("cannot translate the imaginary unit to casadi")
        if isinstance(e, sp.Add):
            return _fold(lambda a, b: a + b, [self(a) for a in e.args])
        if isinstance(e, sp.Mul):
            return _fold(lambda a, b: a * b, [self(a) for a in e.args])
        if isinstance(e, sp.Pow):
            return self._pow(e)
        func = e.func
        if func in _UNARY:
            if len(e.args) != 1:
                raise ParameterError(
                    f"cannot translate {func.__name__} with {len(e.args)} arguments to casadi")
            return _UNARY[func](self(e.args[0]))
        if func is sp.atan2:
            return ca.atan2(self(e.args[0]), self(e.args[1]))
        if func is sp.Max:
            return _fold(ca.fmax, [self(a) for a in e.args])
        if func is sp.Min:
            return _fold(ca.fmin, [self(a) for a in e.args])
        if func is sp.Heaviside:
            h0 = self(e.args[1]) if len(e.args) > 1 else 0.5
            return _heaviside(self(e.args[0]), h0)
        if isinstance(e, sp.Piecewise):
            return self._piecewise(e)
        if type(e) in _RELATIONALS:
            return _RELATIONALS[type(e)](self(e.lhs), self(e.rhs))
        if isinstance(e, sp.And):
            return _fold(ca.logic_and, [self(a) for a in e.args])
        if isinstance(e, sp.Or):
            return _fold(ca.logic_or, [self(a) for a in e.args])
        if isinstance(e, sp.Not):
            return ca.logic_not(self(e.args[0]))
        name = getattr(func, "__name__", type(e).__name__)
        raise ParameterError(f"cannot translate the sympy node '{name}' ({sp.sstr(e)}) to casadi")

    def _pow(self, e: sp.Pow):
        base, exponent = e.args
        b = self(base)
        if exponent.is_Number:
            if exponent == sp.S.Half:
                return ca.sqrt(b)
            if exponent == -sp.S.Half:
                return 1.0 / ca.sqrt(b)
            if exponent == -1:
                return 1.0 / b
            if exponent.is_Integer and 0 <= int(exponent) <= 4:
                n = int(exponent)
                return 1.0 if n == 0 else _fold(lambda x, y: x * y, [b] * n)
            return ca.power(b, _number(exponent))
        return ca.power(b, self(exponent))

    def _piecewise(self, e: sp.Piecewise):
        out = None
        for value, cond in reversed(e.args):
            v = self(value)
            if cond is sp.true:
                out = v
                continue
            if out is None:
                raise ParameterError(f"Piecewise without a default branch cannot be translated: {sp.sstr(e)}")
            out = ca.if_else(self(cond), v, out)
        return out


def to_casadi(expr, mapping: Mapping[sp.Symbol, object]):
    """Translate a sympy expression into a casadi expression.

    Parameters
    ----------
    expr : sympy.Basic
        The expression (a sympy object, never a string).
    mapping : mapping of sympy.Symbol to casadi SX/MX
        The casadi counterpart of every free symbol of ``expr``.

    Returns
    -------
    casadi.SX or casadi.MX
        Of the type of the mapped symbols (a constant result is wrapped in that type; ``SX`` when the
        mapping is empty).

    Raises
    ------
    ParameterError
        For a string argument, an unmapped symbol or a node with no casadi counterpart.
    """
    if isinstance(expr, str):
        raise ParameterError("to_casadi takes a sympy expression, not a string")
    if isinstance(expr, int | float):
        expr = sp.Float(expr)
    if not isinstance(expr, sp.Basic):
        raise ParameterError(f"to_casadi takes a sympy expression, got {type(expr).__name__}")
    out = _Translator(mapping)(expr)
    if isinstance(out, int | float):
        kinds = {type(v) for v in mapping.values()}
        kind = ca.MX if ca.MX in kinds else ca.SX
        out = kind(float(out))
    return out


def casadi_function(name: str, inputs, exprs, *, kind=ca.SX) -> ca.Function:
    """A casadi ``Function`` of the sympy ``inputs`` (symbols) returning the translated ``exprs``.

    Parameters
    ----------
    name : str
        Function name.
    inputs : sequence of sympy.Symbol
        Scalar inputs, in order.
    exprs : sequence of sympy.Basic
        Outputs (each a scalar).
    kind : casadi.SX or casadi.MX
        Symbolic type of the inputs.

    Returns
    -------
    casadi.Function
        ``name(inputs...) -> exprs``.

    Raises
    ------
    ParameterError
        As :func:`to_casadi`.
    """
    syms = [kind.sym(str(s)) for s in inputs]
    mapping = dict(zip(inputs, syms, strict=True))
    translator = _Translator(mapping)
    outs = []
    for e in exprs:
        if isinstance(e, str):
            raise ParameterError("casadi_function takes sympy expressions, not strings")
        o = translator(sp.Float(e) if isinstance(e, int | float) else e)
        outs.append(kind(float(o)) if isinstance(o, int | float) else o)
    return ca.Function(name, syms, outs)
