"""Safe parser for car-following model expressions.

User text is parsed with :mod:`ast` and translated node by node into sympy; only a whitelist of nodes is
accepted (numbers, the state variables, declared parameter names, ``+ - * / **``, unary minus and a few
elementary functions).  Nothing is ever passed to ``eval``, ``exec`` or ``sympify``.
"""

from __future__ import annotations

import ast
import math
import warnings
from collections.abc import Iterable, Mapping

import functools

from stabtools.core.errors import ParameterError, ParseError
from stabtools.core.lazy import sympy as sp
from stabtools.core.limits import DEFAULT_LIMITS, Limits, check_expression_text

__all__ = ["parse_expression", "ALLOWED_FUNCTIONS", "FUNCTION_NAMES", "MAX_EXPRESSION_LENGTH", "TRANSCENDENTAL",
           "check_real"]

#: Names of the functions a model expression may call (no sympy needed to read them).
FUNCTION_NAMES = ("sqrt", "exp", "log", "tanh", "sinh", "cosh", "sin", "cos", "atan", "abs", "min", "max")


@functools.lru_cache(maxsize=1)
def _functions() -> dict[str, object]:
    """The sympy function of each name in :data:`FUNCTION_NAMES` (imports sympy)."""
    return {"sqrt": sp.sqrt, "exp": sp.exp, "log": sp.log, "tanh": sp.tanh, "sinh": sp.sinh, "cosh": sp.cosh,
            "sin": sp.sin, "cos": sp.cos, "atan": sp.atan, "abs": sp.Abs, "min": sp.Min, "max": sp.Max}


def __getattr__(name: str):
    if name == "ALLOWED_FUNCTIONS":  # functions a model expression may call, by name (built with sympy)
        return _functions()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

_FUNCTION_ARITY = {"min": (2, None), "max": (2, None)}

#: Calls whose nesting is limited (``Limits.max_function_nesting``): nested transcendental functions make
#: sympy's derivatives and simplifications grow without bound (25 nested ``exp`` never finish).  A power with
#: a non-constant exponent counts as one, too (``x**y = exp(y log x)``).
TRANSCENDENTAL = frozenset({"exp", "log", "tanh", "sinh", "cosh", "sin", "cos", "atan"})

#: Longest expression accepted (characters); the default of ``Limits.max_expression_length``.
MAX_EXPRESSION_LENGTH = DEFAULT_LIMITS.max_expression_length
#: Largest magnitude of a constant exponent (guards against ``9**9**9``).
MAX_CONSTANT_EXPONENT = 100
#: Largest magnitude of a constant, as a power of ten (``(9**99)**99`` would be a 9,000-digit integer).
MAX_CONSTANT_DIGITS = 300

_BINOPS = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}
#: Operators that chain without nesting in the depth count (``s + s + ... + s`` is flat).
_CHAIN = {ast.Add: "add", ast.Sub: "add", ast.Mult: "mul", ast.Div: "mul"}


def parse_expression(text: str, symbols: Mapping[str, sp.Symbol], *, limits: Limits | None = None) -> sp.Expr:
    """Translate a model expression into sympy without evaluating any code.

    The parser bounds its own work: the text length and bracket depth are checked before :func:`ast.parse`
    runs, the syntax tree's size, nesting depth and transcendental-call nesting are checked before it is
    translated (iteratively, so no input can raise ``RecursionError``), and the result must be real-valued.

    Parameters
    ----------
    text : str
        Expression such as ``"k1*(s - eta - tau*v) + k2*dv"``.
    symbols : mapping of str to sympy.Symbol
        Every name the expression may use (state variables and declared parameters).
    limits : Limits, optional
        ``max_expression_length``, ``max_expression_depth``, ``max_expression_nodes`` and
        ``max_function_nesting`` (default :data:`stabtools.core.limits.DEFAULT_LIMITS`).

    Returns
    -------
    sympy.Expr

    Raises
    ------
    ParseError
        On a syntax error, a disallowed construct, an unknown name, an expression over the size limits, or a
        complex or undefined value (``0**-1``, ``sqrt(-s)``, ``log(0)``); the message names the token or the
        expression.
    """
    if not isinstance(text, str):
        raise ParseError(f"expression must be a string, got {type(text).__name__}")
    lim = DEFAULT_LIMITS if limits is None else limits
    try:
        check_expression_text(text, limits=lim)
    except ParameterError as exc:
        raise ParseError(str(exc)) from None
    if not text.strip():
        raise ParseError("expression is empty")
    try:
        with warnings.catch_warnings():  # '1if s else 0' warns "invalid decimal literal" before the error
            warnings.simplefilter("ignore", SyntaxWarning)
            tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        reason = exc.msg if exc.msg and "nest" in exc.msg else f"at column {exc.offset}"
        raise ParseError(f"invalid syntax in expression {reason}: {_short(text)}") from None
    except (RecursionError, MemoryError, ValueError, OverflowError) as exc:
        raise ParseError(f"expression {_short(text)} is too deeply nested or too large to parse "
                         f"({type(exc).__name__})") from None
    _check_shape(tree.body, text, lim)
    try:
        expr = _Translator(symbols).visit(tree.body)
    except ParseError:
        raise
    except (RecursionError, MemoryError, OverflowError) as exc:  # pragma: no cover - _check_shape bounds it
        raise ParseError(f"expression {_short(text)} is too large to translate ({type(exc).__name__})") from None
    except (ValueError, TypeError, ArithmeticError) as exc:  # sympy on undefined parts: max(zoo, s), exp(1/0.0)
        raise ParseError(f"expression {_short(text)} is undefined ({type(exc).__name__}: "
                         f"{_short(str(exc) or 'division by zero', 60)[1:-1]})") from None
    return check_real(expr, text)


def check_real(expr: sp.Expr, text: str | None = None) -> sp.Expr:
    """``expr`` if it is free of complex and undefined atoms (``I``, ``zoo``, ``nan``, ``oo``).

    Parameters
    ----------
    expr : sympy.Expr
        Translated expression.
    text : str, optional
        The source text, quoted in the error message.

    Returns
    -------
    sympy.Expr
        ``expr`` unchanged.

    Raises
    ------
    ParseError
        ``expression 'sqrt(-s)' is complex-valued (I*sqrt(s)): a model law must be real``.
    """
    name = _short(text if text is not None else sp.sstr(expr))
    bad = [a for a in (sp.zoo, sp.nan, sp.oo, -sp.oo, sp.I) if expr.has(a)]  # complex-valued or undefined
    if bad:
        kind = "complex-valued" if bad == [sp.I] else "undefined"
        raise ParseError(f"expression {name} is {kind} ({_short(sp.sstr(expr), 60)}): a model law must be "
                         "real and finite")
    return expr


def _short(text: str, n: int = 80) -> str:
    text = " ".join(str(text).split())
    return repr(text if len(text) <= n else text[: n - 3] + "...")


def _check_shape(root: ast.AST, text: str, lim: Limits) -> None:
    """Size, depth and transcendental nesting of the syntax tree (iterative walk)."""
    nodes = 0
    stack: list[tuple[ast.AST, int, int, str | None]] = [(root, 1, 0, None)]
    while stack:
        node, depth, trans, chain = stack.pop()
        if chain is not None and not (isinstance(node, ast.BinOp) and _CHAIN.get(type(node.op)) == chain):
            depth += 1  # an operand of a chain is one level below it; a continued chain is not
        nodes += 1
        if nodes > lim.max_expression_nodes:
            raise ParseError(f"expression {_short(text)} has more than {lim.max_expression_nodes} syntax nodes "
                             f"(--limit max_expression_nodes=...)")
        if depth > lim.max_expression_depth:
            raise ParseError(f"expression {_short(text)} nests deeper than {lim.max_expression_depth} levels "
                             f"(--limit max_expression_depth=...)")
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in TRANSCENDENTAL:
            trans += 1
        elif isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow) and not _is_constant(node.right):
            trans += 1
        if trans > lim.max_function_nesting:
            raise ParseError(f"expression {_short(text)} nests transcendental functions deeper than "
                             f"{lim.max_function_nesting} (--limit max_function_nesting=...)")
        if isinstance(node, ast.BinOp) and type(node.op) in _CHAIN:
            # the left operand of a chain of the same kind stays at this depth: 's+s+...+s' is flat
            stack.append((node.left, depth, trans, _CHAIN[type(node.op)]))
            stack.append((node.right, depth + 1, trans, None))
            continue
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.expr_context | ast.operator | ast.unaryop):
                continue
            stack.append((child, depth + 1, trans, None))


def _magnitude(x: sp.Expr) -> float:
    """``|x|`` of a sympy number as a float (``inf`` when it overflows, ``nan`` when undefined)."""
    try:
        return abs(complex(x))
    except (TypeError, ValueError):
        return math.nan  # zoo, nan: rejected by check_real afterwards
    except OverflowError:
        return math.inf


def _is_constant(node: ast.AST) -> bool:
    while isinstance(node, ast.UnaryOp):
        node = node.operand
    return isinstance(node, ast.Constant)


def _token(node: ast.AST) -> str:
    try:
        return ast.unparse(node)
    except Exception:  # pragma: no cover - unparse handles every node we see
        return type(node).__name__


class _Translator:
    def __init__(self, symbols: Mapping[str, sp.Symbol]):
        self.symbols = dict(symbols)

    def visit(self, node: ast.AST) -> sp.Expr:
        method = getattr(self, "visit_" + type(node).__name__, None)
        if method is None:
            raise ParseError(
                f"'{_token(node)}' is not allowed in a model expression "
                f"({type(node).__name__} at column {getattr(node, 'col_offset', 0) + 1})"
            )
        return method(node)

    def visit_Constant(self, node: ast.Constant) -> sp.Expr:
        value = node.value
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParseError(f"constant {value!r} is not allowed in a model expression")
        if isinstance(value, int):
            if value.bit_length() > 1000:
                raise ParseError(f"constant in '{_token(node)[:40]}' exceeds 1e{MAX_CONSTANT_DIGITS} in magnitude")
            return sp.Integer(value)
        if value != value or value in (float("inf"), float("-inf")):
            raise ParseError(f"constant '{_token(node)[:40]}' is not a finite number")
        return sp.Float(value)

    def visit_Name(self, node: ast.Name) -> sp.Expr:
        if node.id in self.symbols:
            return self.symbols[node.id]
        if node.id == "pi":
            return sp.pi
        allowed = ", ".join(sorted(self.symbols))
        raise ParseError(f"unknown name '{node.id}' in model expression; allowed names: {allowed}")

    def visit_BinOp(self, node: ast.BinOp) -> sp.Expr:
        op = _BINOPS.get(type(node.op))
        if op is None:
            raise ParseError(f"operator '{type(node.op).__name__}' is not allowed in '{_token(node)}'")
        kind = _CHAIN.get(type(node.op))
        if kind is not None:  # walk a left-associative chain iteratively: no recursion along 's+s+...+s'
            spine = []
            while isinstance(node, ast.BinOp) and _CHAIN.get(type(node.op)) == kind:
                spine.append((_BINOPS[type(node.op)], node.right))
                node = node.left
            acc = self.visit(node)
            for fn, right in reversed(spine):
                acc = fn(acc, self.visit(right))
            return acc
        left = self.visit(node.left)
        right = self.visit(node.right)
        if right.is_number and _magnitude(right) > MAX_CONSTANT_EXPONENT:
            raise ParseError(f"exponent in '{_short(_token(node), 40)[1:-1]}' exceeds {MAX_CONSTANT_EXPONENT} "
                             "in magnitude")
        if left.is_number and right.is_number:
            mag = _magnitude(left)
            if 0 < mag < math.inf:
                digits = math.log10(mag) * _magnitude(right)
            else:
                digits = math.inf if mag == math.inf else 0.0
            if abs(digits) > MAX_CONSTANT_DIGITS:
                raise ParseError(f"constant '{_short(_token(node), 40)[1:-1]}' exceeds 1e{MAX_CONSTANT_DIGITS} "
                                 "in magnitude")
        return op(left, right)

    def visit_UnaryOp(self, node: ast.UnaryOp) -> sp.Expr:
        operand = self.visit(node.operand)
        if isinstance(node.op, ast.USub):
            return -operand
        if isinstance(node.op, ast.UAdd):
            return operand
        raise ParseError(f"operator '{type(node.op).__name__}' is not allowed in '{_token(node)}'")

    def visit_Call(self, node: ast.Call) -> sp.Expr:
        if not isinstance(node.func, ast.Name):
            raise ParseError(f"call '{_token(node.func)}' is not allowed; only plain function names")
        name = node.func.id
        if name not in FUNCTION_NAMES:
            allowed = ", ".join(sorted(FUNCTION_NAMES))
            raise ParseError(f"function '{name}' is not allowed; choose from {allowed}")
        if node.keywords:
            raise ParseError(f"keyword arguments are not allowed in '{_token(node)}'")
        lo, hi = _FUNCTION_ARITY.get(name, (1, 1))
        n = len(node.args)
        if n < lo or (hi is not None and n > hi):
            raise ParseError(f"function '{name}' takes {lo}{'' if hi == lo else '+'} argument(s), got {n}")
        args = [self.visit(a) for a in node.args]
        return _functions()[name](*args)


def names_in(text: str) -> Iterable[str]:
    """Names used in an expression (a syntactic scan; nothing is evaluated)."""
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError:
        return []
    return sorted({n.id for n in ast.walk(tree) if isinstance(n, ast.Name)} - {"pi"})
