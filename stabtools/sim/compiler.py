"""A sympy car-following law compiled into in-place numpy ufunc calls on preallocated buffers.

Owns :class:`_Program` (the law as a list of ``(ufunc, args, out)`` calls, parameter-only sub-expressions
folded before the time loop) and :func:`_compile_law`.  This is the numpy engine's
law evaluation (the reference); the compiled numba kernel is generated separately (:mod:`stabtools.sim.kernel`).

Programs of the catalog's laws (recipes) with uniform parameters are also kept on disk as data (ops by ufunc
name, operands by reference; :func:`_to_data`), so a warm process builds them without sympy.

May import: ``stabtools.core``, ``stabtools.models``, ``stabtools.linear.numerics`` (layer ``sim``; nothing
else of ``sim``).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np

from stabtools.core.diskcache import read_record, write_record
from stabtools.core.lazy import sympy as sp
from stabtools.linear.numerics import _disk_key as _law_disk_key
from stabtools.models.laws import CarFollowingModel, LawRecipe, state_symbols


@lru_cache(maxsize=1)
def _unary() -> dict:
    """sympy function -> numpy ufunc of the one-argument functions with a dedicated ufunc path."""
    return {sp.exp: np.exp, sp.log: np.log, sp.tanh: np.tanh, sp.sinh: np.sinh, sp.cosh: np.cosh,
            sp.sin: np.sin, sp.cos: np.cos, sp.tan: np.tan, sp.atan: np.arctan, sp.Abs: np.absolute}


@lru_cache(maxsize=1024)
def _lambdified(expr: sp.Expr, symbols: tuple[sp.Symbol, ...]) -> Callable:
    # the numpy module, not "numpy" (which runs `from numpy import *`, loading numpy.f2py, numpy.testing, ...)
    mods = [{"Heaviside": lambda x, h0=0.5: np.heaviside(x, h0)}, np]
    return sp.lambdify(symbols, expr, modules=mods)


@lru_cache(maxsize=8192)
def _free_symbols(expr: sp.Expr) -> frozenset:
    """``expr.free_symbols``, once per sub-expression (sympy walks the tree on every access)."""
    return frozenset(expr.free_symbols)


class _Fallback:
    """Sub-expression without a dedicated ufunc path: lambdified once, result copied into the buffer."""

    def __init__(self, func):
        self.func = func

    def __call__(self, *args, out):
        np.copyto(out, self.func(*args))


def _copy(src, out):
    np.copyto(out, src)


class _Program:
    """The law ``expr`` as a list of ``(ufunc, args, out)`` calls on preallocated group-sized buffers.

    ``state`` maps :data:`S`, :data:`DV`, :data:`V` to views of the flat state buffers; ``static`` maps
    parameter symbols to per-vehicle values (evaluated once: constant sub-expressions are folded before the
    time loop); ``dynamic`` maps scheduled parameter symbols to buffers rewritten during the run.  The final
    operation writes into ``out``.
    """

    def __init__(self, expr, state, static, dynamic, out):
        self.n = out.shape[0]
        self.out = out
        self.state = state
        self.static = static
        self.dynamic = dynamic
        self.varying = set(state) | set(dynamic)
        self.ops: list[tuple] = []
        self._memo: dict = {}
        self._owned: list[np.ndarray] = []
        ref = self._node(expr)
        if ref[0] == "c" or not any(ref[1] is b for b in self._owned):
            self.ops.append((_copy, (ref[1],), out))
        else:
            buf = ref[1]
            self.ops = [(f, tuple(out if a is buf else a for a in args), out if o is buf else o)
                        for f, args, o in self.ops]

    def run(self):
        for f, args, out in self.ops:
            f(*args, out=out)

    def _rebound(self, state, static, dynamic, out) -> _Program:
        """The same operations on other buffers: ``state``/``dynamic`` views and ``out`` of the same symbols
        and size, fresh intermediate buffers; the folded constants (read-only) are shared."""
        sub = {id(arr): state[sym] for sym, arr in self.state.items()}
        sub.update({id(arr): dynamic[sym] for sym, arr in self.dynamic.items()})
        sub[id(self.out)] = out
        owned = []
        for b in self._owned:
            nb = np.empty(self.n)
            sub[id(b)] = nb
            owned.append(nb)
        ops = [(f, tuple(sub.get(id(a), a) for a in args), sub.get(id(o), o)) for f, args, o in self.ops]
        return _Program._of(ops, owned, state, static, dynamic, out)

    @classmethod
    def _of(cls, ops, owned, state, static, dynamic, out) -> _Program:
        """A program of given operations on given buffers (no sympy walk): a rebound copy or a stored one."""
        new = object.__new__(cls)
        new.n, new.out, new.state, new.static, new.dynamic = out.shape[0], out, state, static, dynamic
        new.varying = set(state) | set(dynamic)
        new.ops, new._memo, new._owned = ops, {}, owned
        return new

    # -- helpers -----------------------------------------------------------------------------------
    def _buf(self):
        b = np.empty(self.n)
        self._owned.append(b)
        return b

    def _emit(self, func, args):
        out = self._buf()
        self.ops.append((func, tuple(a[1] for a in args), out))
        return ("d", out)

    def _const(self, expr):
        syms = tuple(sorted(expr.free_symbols, key=str))
        if not syms:
            return ("c", np.array(float(expr)))
        val = _lambdified(expr, syms)(*(self.static[s] for s in syms))
        val = np.broadcast_to(np.asarray(val, dtype=float), (self.n,))
        if np.all(val == val[0]):  # uniform: a 0-d array (cheaper than a Python float in a ufunc call)
            return ("c", np.array(val[0]))
        return ("c", np.ascontiguousarray(val))

    def _node(self, expr):
        hit = self._memo.get(expr)
        if hit is None:
            hit = self._memo[expr] = self._make(expr)
        return hit

    def _is_const(self, expr) -> bool:
        return not (_free_symbols(expr) & self.varying)

    def _make(self, expr):
        if self._is_const(expr):
            return self._const(expr)
        if expr in self.state:
            return ("d", self.state[expr])
        if expr in self.dynamic:
            return ("d", self.dynamic[expr])
        if expr.is_Add:
            return self._add(expr)
        if expr.is_Mul:
            return self._mul(expr)
        if expr.is_Pow:
            return self._pow(expr)
        if isinstance(expr, sp.Max | sp.Min):
            func = np.maximum if isinstance(expr, sp.Max) else np.minimum
            consts = [a for a in expr.args if self._is_const(a)]
            refs = [self._node(a) for a in expr.args if not self._is_const(a)]
            if consts:
                refs.append(self._const(expr.func(*consts)))
            acc = self._emit(func, refs[:2])
            for r in refs[2:]:
                self.ops.append((func, (acc[1], r[1]), acc[1]))
            return acc
        unary = _unary()
        if expr.func in unary:
            return self._emit(unary[expr.func], [self._node(expr.args[0])])
        if isinstance(expr, sp.Heaviside):
            h0 = self._const(expr.args[1]) if len(expr.args) > 1 else ("c", np.array(0.5))
            return self._emit(np.heaviside, [self._node(expr.args[0]), h0])
        syms = tuple(sorted(expr.free_symbols, key=str))
        refs = [self._node(s) for s in syms]
        return self._emit(_Fallback(_lambdified(expr, syms)), refs)

    def _add(self, expr):
        const, pos, neg = [], [], []
        for term in expr.args:
            if self._is_const(term):
                const.append(term)
                continue
            coeff, _ = term.as_coeff_Mul()
            if coeff.is_Number and coeff < 0:
                neg.append(self._node(-term))
            else:
                pos.append(self._node(term))
        c = self._const(sp.Add(*const)) if const else None
        if c is not None and _is_scalar(c) and float(c[1]) == 0.0:
            c = None
        if pos:
            acc, rest_pos = pos[0], pos[1:]
        elif c is not None:
            acc, rest_pos, c = c, [], None
        else:
            acc = self._emit(np.negative, [neg[0]])
            rest_pos, neg = [], neg[1:]
        items = [(np.add, r) for r in rest_pos] + [(np.subtract, r) for r in neg]
        if c is not None:
            items.append((np.add, c))
        return self._fold(acc, items)

    def _fold(self, acc, items):
        """Apply ``(ufunc, operand)`` items left to right: one new buffer, then in place."""
        if not items:
            return acc
        func, r = items[0]
        out = self._emit(func, [acc, r])
        for func, r in items[1:]:
            self.ops.append((func, (out[1], r[1]), out[1]))
        return out

    def _mul(self, expr):
        const, num, den = [], [], []
        num_pow: dict[float, list] = {}
        den_pow: dict[float, list] = {}
        for f in expr.args:
            if self._is_const(f):
                const.append(f)
            elif f.is_Pow and f.exp.is_Integer and f.exp > 1:
                num_pow.setdefault(int(f.exp), []).append(f.base)
            elif f.is_Pow and f.exp.is_Integer and f.exp < -1:
                den_pow.setdefault(int(-f.exp), []).append(f.base)
            elif f.is_Pow and f.exp.is_Number and f.exp < 0:
                den.append(self._node(f.base if f.exp == -1 else sp.Pow(f.base, -f.exp)))
            else:
                num.append(self._node(f))
        # x**e * y**-e  ->  (x/y)**e: one power instead of two
        for e in sorted(set(num_pow) | set(den_pow)):
            top, bottom = num_pow.get(e, []), den_pow.get(e, [])
            while top and bottom:
                ratio = self._emit(np.divide, [self._node(top.pop(0)), self._node(bottom.pop(0))])
                num.append(self._int_pow(ratio, e))
            num.extend(self._node(sp.Pow(b, e)) for b in top)
            den.extend(self._node(sp.Pow(b, e)) for b in bottom)
        c = self._const(sp.Mul(*const)) if const else None
        if c is not None and _is_scalar(c) and float(c[1]) == 1.0:
            c = None
        if num:
            acc, rest = num[0], num[1:]
        elif c is not None:
            acc, rest, c = c, [], None
        else:
            acc, rest = ("c", _ONE), []
        items = [(np.multiply, r) for r in rest]
        if c is not None:
            items.append((np.multiply, c))
        items += [(np.divide, r) for r in den]
        return self._fold(acc, items)

    def _pow(self, expr):
        base, ex = expr.args
        if not self._is_const(ex):
            return self._emit(np.power, [self._node(base), self._node(ex)])
        e = self._const(ex)
        b = self._node(base)
        if not _is_scalar(e):
            return self._emit(np.power, [b, e])
        ev = float(e[1])
        if ev == 1.0:
            return b
        if ev == 0.5:
            return self._emit(np.sqrt, [b])
        if ev == -0.5:
            return self._emit(np.divide, [("c", _ONE), self._emit(np.sqrt, [b])])
        if ev.is_integer() and 1 < abs(ev) <= 16:
            r = self._int_pow(b, int(abs(ev)))
            return self._emit(np.divide, [("c", _ONE), r]) if ev < 0 else r
        if ev == -1.0:
            return self._emit(np.divide, [("c", _ONE), b])
        return self._emit(np.power, [b, e])

    def _int_pow(self, b, n):
        """``b**n`` by binary exponentiation (exact structure, decided by the exponent value)."""
        result = None
        sq = b
        while True:
            if n & 1:
                result = sq if result is None else self._emit(np.multiply, [result, sq])
            n >>= 1
            if not n:
                return result
            sq = self._emit(np.multiply, [sq, sq])


_ONE = np.array(1.0)


def _is_scalar(ref) -> bool:
    return ref[0] == "c" and np.ndim(ref[1]) == 0


@lru_cache(maxsize=1024)
def _factored(expr: sp.Expr) -> sp.Expr:
    """``sympy.factor_terms(expr)``, once per law (it costs milliseconds per call)."""
    return sp.factor_terms(expr)


#: Which candidate of :func:`_compile_law` won, by law and everything the choice depends on (the parameter
#: values, which parameters are scheduled): building the loser again is skipped.
_WINNER: dict[tuple, int] = {}

#: Programs already built, by the same key and the group size: a later batch with the same law, parameter values
#: and size gets a copy rebound to its own buffers (:meth:`_Program._rebound`) instead of walking the sympy
#: expression again (~3 ms of a small ``simulate`` call).  Only groups of at most ``_REUSE_MAX_VEHICLES``
#: vehicles are kept (a key holds a non-uniform parameter's values; larger runs amortise the build anyway).
_BUILT: dict[tuple, _Program] = {}
_REUSE_MAX_VEHICLES = 4096

#: Version of the stored program layout (:func:`_to_data`).
PROGRAM_FORMAT = 1
#: ufuncs a stored program may call, by name (``copy``: :func:`_copy`).
_FUNCS: dict[str, object] = {
    **{n: getattr(np, n) for n in ("add", "subtract", "multiply", "divide", "power", "maximum", "minimum",
                                   "heaviside", "negative", "sqrt", "absolute", "exp", "log", "tanh", "sinh",
                                   "cosh", "sin", "cos", "tan", "arctan")},
    "copy": _copy,
}
_FUNC_NAMES = {id(f): n for n, f in _FUNCS.items()}


def _to_data(prog: _Program) -> dict | None:
    """The program as JSON-ready data: ops by ufunc name, operands as references (state, scheduled parameter,
    own buffer, output, constant table); ``None`` if it holds a lambdified fallback or a per-vehicle constant."""
    ref: dict[int, list] = {id(arr): ["s", name] for name, arr in prog.state.items()}
    ref.update({id(arr): ["y", name] for name, arr in prog.dynamic.items()})
    ref.update({id(b): ["b", j] for j, b in enumerate(prog._owned)})
    ref[id(prog.out)] = ["o"]
    consts: list[float] = []
    ops = []
    for func, args, dst in prog.ops:
        name = _FUNC_NAMES.get(id(func))
        if name is None or id(dst) not in ref:
            return None
        enc = []
        for a in args:
            r = ref.get(id(a))
            if r is None:
                if not (isinstance(a, np.ndarray) and a.ndim == 0 and np.isfinite(a)):
                    return None
                r = ref[id(a)] = ["k", len(consts)]
                consts.append(float(a))
            enc.append(r)
        ops.append([name, enc, ref[id(dst)]])
    return {"format": PROGRAM_FORMAT, "owned": len(prog._owned), "consts": consts, "ops": ops}


def _from_data(data: dict, state, static, dynamic, out) -> _Program:
    """A :class:`_Program` from :func:`_to_data`'s output on the given buffers (``KeyError``/``ValueError``/
    ``TypeError``/``IndexError`` for a damaged record)."""
    if data["format"] != PROGRAM_FORMAT:
        raise ValueError("program format")
    n = out.shape[0]
    owned = [np.empty(n) for _ in range(int(data["owned"]))]
    consts = [np.array(float(c)) for c in data["consts"]]

    def deref(r):
        tag = r[0]
        if tag == "s":
            return state[r[1]]
        if tag == "y":
            return dynamic[r[1]]
        if tag == "b":
            return owned[r[1]]
        if tag == "k":
            return consts[r[1]]
        if tag == "o" and len(r) == 1:
            return out
        raise ValueError(f"operand {r!r}")

    ops = [(_FUNCS[f], tuple(deref(a) for a in args), deref(dst)) for f, args, dst in data["ops"]]
    return _Program._of(ops, owned, state, static, dynamic, out)


def program_key(model: CarFollowingModel, state, static, dynamic, *, uniform: bool = False) -> tuple:
    """What a group's program depends on: the law, its parameter records, each parameter's value (a float when
    uniform over the group, else the values' bytes), the scheduled and the state names.  Equal keys give the
    same operations (:func:`_compile_law` reuses programs by it, the engine its layouts' kernel sources).

    Parameters
    ----------
    model : CarFollowingModel
        The group's law.
    state, static, dynamic : dict
        The group's state views, parameter values and scheduled buffers by name (as :func:`_compile_law`).
    uniform : bool, default False
        The caller knows every parameter is uniform over the group (one vehicle class): the first values are
        taken without the check.

    Returns
    -------
    tuple
        Hashable.
    """
    if uniform:
        values = [(name, float(vals[0])) for name, vals in static.items()]
    else:
        values = []
        for name, vals in static.items():
            flat = np.asarray(vals, dtype=float).reshape(-1)
            same = flat.size and np.all(flat == flat[0])
            values.append((name, float(flat[0]) if same else np.ascontiguousarray(flat).tobytes()))
    values.sort(key=lambda u: u[0])
    return model.law_key, model.params, tuple(values), tuple(sorted(dynamic)), tuple(sorted(state))


def _compile_law(model: CarFollowingModel, state, static, dynamic, out) -> _Program:
    """The law of ``model`` as a program on the group's buffers, by name: ``state`` ``{"s", "dv", "v"}`` views,
    ``static`` per-vehicle parameter values, ``dynamic`` scheduled parameter buffers, ``out`` the accelerations.

    The cheaper (fewer per-step operations) of ``expr`` and ``factor_terms(expr)``; same law.  Reused from
    memory (same law, values and size), else, for a recipe law whose parameters are uniform over the group,
    loaded from the on-disk cache (``programs/``, keyed as :mod:`stabtools.linear.numerics` keys a law, plus
    the values), else built from sympy (and stored).
    """
    key = program_key(model, state, static, dynamic)
    uniform = key[2]
    small = out.shape[0] <= _REUSE_MAX_VEHICLES
    built = _BUILT.get((key, out.shape[0])) if small else None
    if built is not None and built.state.keys() == state.keys() and built.dynamic.keys() == dynamic.keys():
        return built._rebound(state, static, dynamic, out)
    best = None
    disk = _disk_key(model, key) if all(type(u[1]) is float for u in uniform) else None
    if disk is not None:
        record = read_record("programs", disk)
        if record is not None:
            try:
                best = _from_data(record, state, static, dynamic, out)
            except (KeyError, ValueError, TypeError, IndexError):
                best = None
    if best is None:
        best = _build(model, key, state, static, dynamic, out)
        data = _to_data(best) if disk is not None else None
        if data is not None:
            write_record("programs", disk, data)
    if small:
        if len(_BUILT) >= 512:
            _BUILT.pop(next(iter(_BUILT)))
        _BUILT[(key, out.shape[0])] = best
    return best


def _disk_key(model: CarFollowingModel, key: tuple) -> str | None:
    """The on-disk key of a program of a recipe law (``None`` for a law given as an expression)."""
    if not isinstance(model.law, LawRecipe):
        return None
    import hashlib
    import json

    law = _law_disk_key(model)
    text = json.dumps([PROGRAM_FORMAT, law, list(key[2]), list(key[3]), list(key[4])], allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _build(model, key, state, static, dynamic, out) -> _Program:
    """Walk the sympy law (both candidates the first time) on symbol-keyed buffers; the program keyed by name."""
    S, DV, V = state_symbols()
    sym = {"s": S, "dv": DV, "v": V}
    psym = {p.name: p.symbol for p in model.params}
    expr = model.expr
    candidates = tuple(dict.fromkeys((expr, _factored(expr))))
    args = ({sym[n]: a for n, a in state.items()}, {psym[n]: a for n, a in static.items()},
            {psym[n]: a for n, a in dynamic.items()}, out)
    hit = _WINNER.get(key)
    if hit is not None:
        best = _Program(candidates[hit], *args)
    else:
        best, won = None, 0
        for j, candidate in enumerate(candidates):
            prog = _Program(candidate, *args)
            if best is None or len(prog.ops) < len(best.ops):
                best, won = prog, j
        if len(_WINNER) < 4096:
            _WINNER[key] = won
    best.state, best.static, best.dynamic = state, static, dynamic  # by name from here on
    best.varying = set(state) | set(dynamic)
    return best
