"""The numeric artefacts of a law that the simulator needs, derived once and cached on disk: no sympy when warm.

A simulation's set-up evaluates three functions of each law: ``f(s, 0, v)`` (the equilibrium condition), the
linearisation ``(β1, β2, β3)`` at ``Δv = 0`` (eq. 3.1; the Euler dt check) and, where sympy finds one, the
closed-form equilibrium gap ``s_e(v)``; the engine also needs the parameters that appear in an exponent.  They
are derived from the sympy law exactly as the analysis derives them (:attr:`CarFollowingModel.compiled`,
:func:`stabtools.linear.equilibrium.closed_form_gap`), and each lambdified function is then turned into a
small expression tree: the syntax tree of the source ``sympy.lambdify`` generated (parsed with :mod:`ast`,
never executed), restricted to arithmetic, numbers, the arguments and a whitelist of numpy functions.  The tree
is evaluated by nested closures that perform the generated code's operations on the same operands in the same
order, so its values are bit-identical to the lambdified function's (``tests/test_numerics.py``).

For a law built from a :class:`~stabtools.models.carfollowing.LawRecipe` (the catalog's laws and the attacks
on them) the trees are stored as JSON under :func:`stabtools.core.diskcache.cache_dir` ``/laws``, keyed by the
recipe, the parameter records and a hash of the code that derives them (:data:`CODE_FILES`, the numpy and
sympy versions): a later process loads them and never imports sympy (``stabtools simulate`` on a warm cache).
The simulator always evaluates the trees, whether just derived or loaded, so a warm run reproduces a cold one
bit for bit.  Laws whose generated code leaves the whitelist (e.g. ``Piecewise``) keep the lambdified
functions and are not stored.

May import: ``stabtools.core``, ``stabtools.models``, :mod:`stabtools.linear.equilibrium` (layer ``linear``).
"""

from __future__ import annotations

import ast
import functools
import hashlib
import json
import operator
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from stabtools.core.diskcache import read_record, source_hash, write_record
from stabtools.core.errors import ModelError
from stabtools.models import carfollowing
from stabtools.models.carfollowing import CarFollowingModel, LawRecipe

__all__ = ["LawNumerics", "law_numerics", "FORMAT", "CODE_FILES"]

#: Version of the stored record layout.
FORMAT = 1
#: Package files whose code decides the derived artefacts (their bytes are part of the cache key).
CODE_FILES = ("models/carfollowing.py", "models/catalog.py", "models/attacks.py", "models/laws.py",
              "models/expr.py", "linear/equilibrium.py", "linear/numerics.py", "sim/compiler.py")

#: Functions the generated code may call or reference, by the name it uses.
_GLOBALS: dict[str, object] = {
    **{n: getattr(np, n) for n in ("sqrt", "exp", "log", "tanh", "sinh", "cosh", "sin", "cos", "tan", "arctan",
                                   "arcsin", "arccos", "absolute", "maximum", "minimum", "power")},
    "reduce": functools.reduce,
    "Heaviside": carfollowing._heaviside,
}
_BINARY = {ast.Add: ("+", operator.add), ast.Sub: ("-", operator.sub), ast.Mult: ("*", operator.mul),
           ast.Div: ("/", operator.truediv), ast.Pow: ("**", operator.pow)}
_BINARY_BY_TAG = {tag: fn for tag, fn in _BINARY.values()}
_UNARY = {ast.USub: ("neg", operator.neg), ast.UAdd: ("pos", operator.pos)}
_UNARY_BY_TAG = {tag: fn for tag, fn in _UNARY.values()}


class _Unsupported(Exception):
    """Generated code outside the whitelist: the law keeps its lambdified function."""


# -- lambdified source -> tree ------------------------------------------------------------------------
def _tree_of(fn: Callable) -> tuple[tuple[str, ...], list]:
    """``(argument names, tree)`` of a function made by ``sympy.lambdify`` (its source, parsed, not run)."""
    import inspect

    try:
        mod = ast.parse(inspect.getsource(fn))
    except (OSError, TypeError, SyntaxError) as exc:
        raise _Unsupported(str(exc)) from None
    if len(mod.body) != 1 or not isinstance(mod.body[0], ast.FunctionDef):
        raise _Unsupported("not one function")
    fdef = mod.body[0]
    if len(fdef.body) != 1 or not isinstance(fdef.body[0], ast.Return) or fdef.args.vararg or fdef.args.kwarg:
        raise _Unsupported("not a single return statement")
    names = tuple(a.arg for a in fdef.args.args)
    glob = getattr(fn, "__globals__", {})
    return names, _node(fdef.body[0].value, {n: i for i, n in enumerate(names)}, glob)


def _node(node, args: dict, glob: dict) -> list:
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        return ["c", node.value]
    if isinstance(node, ast.Name):
        if node.id in args:
            return ["a", args[node.id]]
        if node.id in _GLOBALS and glob.get(node.id) is _GLOBALS[node.id]:
            return ["g", node.id]
        raise _Unsupported(f"name {node.id}")
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        return [_BINARY[type(node.op)][0], _node(node.left, args, glob), _node(node.right, args, glob)]
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
        return [_UNARY[type(node.op)][0], _node(node.operand, args, glob)]
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and not node.keywords:
        head = _node(node.func, args, glob)
        if head[0] != "g":
            raise _Unsupported("call of an argument")
        return ["f", head[1], [_node(a, args, glob) for a in node.args]]
    if isinstance(node, ast.List | ast.Tuple):
        return ["list" if isinstance(node, ast.List) else "tuple", [_node(e, args, glob) for e in node.elts]]
    raise _Unsupported(type(node).__name__)


# -- tree -> closures -----------------------------------------------------------------------------------
def _closure(tree, n_args: int) -> Callable:
    """The tree as ``fn(args_tuple)``; raises ``_Unsupported`` for a malformed tree (a damaged record)."""
    if not isinstance(tree, list) or not tree:
        raise _Unsupported("malformed tree")
    tag = tree[0]
    if tag == "c" and len(tree) == 2 and type(tree[1]) in (int, float):
        value = tree[1]
        return lambda a: value
    if tag == "a" and len(tree) == 2 and type(tree[1]) is int and 0 <= tree[1] < n_args:
        return operator.itemgetter(tree[1])
    if tag == "g" and len(tree) == 2 and tree[1] in _GLOBALS:
        obj = _GLOBALS[tree[1]]
        return lambda a: obj
    if tag in _BINARY_BY_TAG and len(tree) == 3:
        op, left, right = _BINARY_BY_TAG[tag], _closure(tree[1], n_args), _closure(tree[2], n_args)
        return lambda a: op(left(a), right(a))
    if tag in _UNARY_BY_TAG and len(tree) == 2:
        op, inner = _UNARY_BY_TAG[tag], _closure(tree[1], n_args)
        return lambda a: op(inner(a))
    if tag == "f" and len(tree) == 3 and tree[1] in _GLOBALS and isinstance(tree[2], list):
        func, parts = _GLOBALS[tree[1]], [_closure(t, n_args) for t in tree[2]]
        if len(parts) == 1:
            only = parts[0]
            return lambda a: func(only(a))
        return lambda a: func(*[p(a) for p in parts])
    if tag in ("list", "tuple") and len(tree) == 2 and isinstance(tree[1], list):
        parts = [_closure(t, n_args) for t in tree[1]]
        if tag == "list":
            return lambda a: [p(a) for p in parts]
        return lambda a: tuple(p(a) for p in parts)
    raise _Unsupported("malformed tree")


def _function(entry: dict) -> Callable:
    """A callable of positional arguments from a stored ``{"args": [...], "tree": ...}`` entry."""
    n = len(entry["args"])
    body = _closure(entry["tree"], n)

    def fn(*args):
        return body(args)

    fn.argument_names = tuple(entry["args"])
    return fn


def _raiser(message: str) -> Callable:
    def fn(*_args):
        raise ModelError(message)

    return fn


# -- the artefacts --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LawNumerics:
    """The numeric artefacts of one law (one model's law at its parameter records), sympy-free.

    Attributes
    ----------
    f0 : callable
        ``f0(s, v, *params)``: ``f(s, 0, v)`` [m/s²], guarded as :attr:`CompiledModel.f0` (complex values and
        overflow raise :class:`ModelError`).
    beta : callable
        ``beta(s, v, *params)``: ``[β1, β2, β3]`` [1/s², 1/s, 1/s] at ``Δv = 0`` (eq. 3.1), guarded.
    gap : callable or None
        ``gap(v, *params)``: the closed-form equilibrium gap [m] (unchecked, as
        :func:`~stabtools.linear.equilibrium.closed_form_gap` evaluates it), or ``None`` without one.
    exponent_params : tuple of str
        Parameters appearing in an exponent of the law (the simulator groups vehicles by their values).
    stored : bool
        Whether the functions are expression trees (storable; a recipe law's are kept on disk), not the
        lambdified functions of a law outside the whitelist.
    """

    f0: Callable
    beta: Callable
    gap: Callable | None
    exponent_params: tuple[str, ...]
    stored: bool

    def betas(self, gap, speed, values: tuple) -> np.ndarray:
        """``(β1, β2, β3)`` stacked on a new last axis, as :func:`stabtools.linear.linearization.betas`.

        Parameters
        ----------
        gap, speed : float or array_like
            Gap [m] and speed [m/s].
        values : tuple
            Parameter values in model order.

        Returns
        -------
        ndarray, shape ``broadcast(gap, speed, values) + (3,)``
        """
        out = self.beta(gap, speed, *values)
        shape = np.broadcast(np.asarray(gap), np.asarray(speed), *[np.asarray(v) for v in values]).shape
        return np.stack([np.broadcast_to(np.asarray(b, dtype=float), shape) for b in out], axis=-1)


_MEMO: dict = {}


def law_numerics(model: CarFollowingModel) -> LawNumerics:
    """The :class:`LawNumerics` of ``model``'s law: from memory, else the disk cache, else derived (sympy).

    Parameters
    ----------
    model : CarFollowingModel
        The law; its recipe (if any), parameter records and speed bound decide the artefacts.

    Returns
    -------
    LawNumerics

    Raises
    ------
    ModelError
        If the law is undefined as a number (as :attr:`CarFollowingModel.compiled` raises).
    """
    memo = (model.law_key, model.params, model.max_speed_param)
    hit = _MEMO.get(memo)
    if hit is not None:
        return hit
    key = _disk_key(model) if isinstance(model.law, LawRecipe) else None
    numerics = None
    if key is not None:
        record = read_record("laws", key)
        if record is not None:
            try:
                numerics = _from_record(record, model)
            except (_Unsupported, KeyError, TypeError, ValueError, IndexError):
                numerics = None  # a damaged record: derive again (and overwrite it)
    if numerics is None:
        numerics, record = _derive(model)
        if key is not None and record is not None:
            write_record("laws", key, record)
    if len(_MEMO) >= 1024:
        _MEMO.pop(next(iter(_MEMO)))
    _MEMO[memo] = numerics
    return numerics


def _derive(model: CarFollowingModel) -> tuple[LawNumerics, dict | None]:
    """Derive from sympy; the record to store (``None`` if some function is outside the whitelist)."""
    from stabtools.core.lazy import sympy as sp
    from stabtools.linear.equilibrium import _closed_gap

    compiled = model.compiled
    text = sp.sstr(model.expr)
    names = set()
    for node in sp.preorder_traversal(model.expr):
        if isinstance(node, sp.Pow):
            names |= {str(s) for s in node.exp.free_symbols}
    expo = [n for n in model.param_names if n in names]
    record = {"format": FORMAT, "text": text, "exponent_params": expo}
    cf = _closed_gap(model)
    try:
        for field_name, fn in (("f0", compiled.f0), ("beta", compiled.beta)):
            inner = getattr(fn, "__wrapped__", None)
            if inner is None:  # a stand-in that raises (undefined at Δv = 0): keep its message
                try:
                    fn()
                except ModelError as exc:
                    record[field_name] = {"error": str(exc)}
                    continue
                raise _Unsupported("stand-in did not raise")  # pragma: no cover
            args, tree = _tree_of(inner)
            record[field_name] = {"args": list(args), "tree": tree}
        if cf.func is None:
            record["gap"] = None
        else:
            args, tree = _tree_of(cf.func)
            record["gap"] = {"args": list(args), "tree": tree}
        return _from_record(record, model), record
    except (_Unsupported, ValueError, TypeError):
        gap = cf.func
        return LawNumerics(compiled.f0, compiled.beta, gap, tuple(expo), False), None


def _from_record(record: dict, model: CarFollowingModel) -> LawNumerics:
    if record.get("format") != FORMAT:
        raise _Unsupported("format")
    text = record["text"]
    guarded = carfollowing._guarded
    out = {}
    for name, broadcast in (("f0", True), ("beta", False)):
        entry = record[name]
        if "error" in entry:
            out[name] = _raiser(str(entry["error"]))
        else:
            out[name] = guarded(_function(entry), text, broadcast=broadcast)
    gap = None if record["gap"] is None else _function(record["gap"])
    expo = tuple(str(n) for n in record["exponent_params"])
    if not set(expo) <= set(model.param_names):
        raise _Unsupported("exponent parameters")
    return LawNumerics(out["f0"], out["beta"], gap, expo, True)


@functools.lru_cache(maxsize=1)
def _code_hash() -> str:
    return source_hash(CODE_FILES, ("sympy",)) + np.__version__


def _disk_key(model: CarFollowingModel) -> str:
    params = [[p.name, p.default, p.lower, p.upper, p.lower_inclusive, p.upper_inclusive] for p in model.params]
    text = json.dumps([FORMAT, _code_hash(), model.law.key, params, model.max_speed_param], allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:32]
