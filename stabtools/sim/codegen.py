"""Source code of the compiled ring kernel, generated from the laws' sympy expressions.

Each law of a batch is first compiled by :func:`stabtools.sim.compiler._compile_law` into the numpy engine's
list of ufunc calls (:class:`~stabtools.sim.compiler._Program`; the single source is the sympy expression of
:attr:`CarFollowingModel.expr`).  This module prints that *same* operation list, operation by operation, as
scalar Python statements in the body of a per-vehicle loop, so the compiled kernel performs exactly the
numpy engine's floating-point operations in the same order.  For the correctly rounded operations (``+ − × ÷``,
``sqrt``, ``abs``, ``max``/``min``, negation, Heaviside) this makes the two engines bit-identical; the
transcendental functions (``exp``, ``log``, ``tanh``, ``pow`` with a non-integer exponent, …) use the C
library in the kernel and numpy's own (SIMD) implementations in the numpy engine, which may differ in the last
bit (:attr:`LawSource.exact` is then ``False``).

Parameter values never appear in the source: per-vehicle and uniform constants are kernel inputs (arrays
``P`` and ``C``), scheduled gains the array ``D``; the source therefore depends only on the structure of the
laws, and one compiled kernel serves every parameter value (numba's on-disk cache is keyed by it).

May import: ``stabtools.sim.compiler`` (layer ``sim``), numpy.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np

from stabtools.sim.compiler import _copy, _Program

__all__ = ["LawSource", "UnsupportedLaw", "law_source"]

_BINARY = {
    np.add: "({0} + {1})", np.subtract: "({0} - {1})", np.multiply: "({0} * {1})", np.divide: "({0} / {1})",
    np.power: "({0} ** {1})", np.maximum: "({0} if (({0} >= {1}) | ({0} != {0})) else {1})",
    np.minimum: "({0} if (({0} <= {1}) | ({0} != {0})) else {1})",
    np.heaviside: "({0} if {0} != {0} else ({1} if {0} == 0.0 else (0.0 if {0} < 0.0 else 1.0)))",
}
# max/min/Heaviside as expressions, not calls (numpy's NaN rules: a NaN operand is the result; Heaviside's
# second argument at 0): inside the kernel's large function LLVM does not inline helper calls, and a call
# keeps a law loop from being vectorised
_UNARY = {
    np.negative: "(-{0})", np.sqrt: "math.sqrt({0})", np.absolute: "abs({0})", np.exp: "math.exp({0})",
    np.log: "math.log({0})", np.tanh: "math.tanh({0})", np.sinh: "math.sinh({0})", np.cosh: "math.cosh({0})",
    np.sin: "math.sin({0})", np.cos: "math.cos({0})", np.tan: "math.tan({0})", np.arctan: "math.atan({0})",
}
# the same operations as C expressions (:mod:`stabtools.sim.ckernel`): the same NaN rules, ``pow`` for ``**``
_C_BINARY = {
    np.add: "({0} + {1})", np.subtract: "({0} - {1})", np.multiply: "({0} * {1})", np.divide: "({0} / {1})",
    np.power: "pow({0}, {1})", np.maximum: "((({0} >= {1}) | ({0} != {0})) ? {0} : {1})",
    np.minimum: "((({0} <= {1}) | ({0} != {0})) ? {0} : {1})",
    np.heaviside: "({0} != {0} ? {0} : ({0} == 0.0 ? {1} : ({0} < 0.0 ? 0.0 : 1.0)))",
}
_C_UNARY = {
    np.negative: "(-{0})", np.sqrt: "sqrt({0})", np.absolute: "fabs({0})", np.exp: "exp({0})",
    np.log: "log({0})", np.tanh: "tanh({0})", np.sinh: "sinh({0})", np.cosh: "cosh({0})",
    np.sin: "sin({0})", np.cos: "cos({0})", np.tan: "tan({0})", np.arctan: "atan({0})",
}
#: Per language: binary and unary formats, a statement, a per-vehicle view, a per-vehicle index, and the
#: prelude's uniform constant and offset bindings.
_LANG = {
    "python": dict(binary=_BINARY, unary=_UNARY, stmt="{0} = {1}", view="{0} = {1}[{2} + base:{2} + base + m]",
                   item="{0}[k]", cst="cst{0} = C[{0}]", off="{1}of{0} = {1}o[{0}]"),
    "c": dict(binary=_C_BINARY, unary=_C_UNARY, stmt="{0} = {1};", view="const double *{0} = {1} + {2} + base;",
              item="{0}[k]", cst="const double cst{0} = C[{0}];", off="const int64_t {1}of{0} = {1}o_[{0}];"),
}
#: Operations whose numpy and C-library results are both correctly rounded (hence bit-identical).
_EXACT = {np.add, np.subtract, np.multiply, np.divide, np.maximum, np.minimum, np.heaviside, np.negative,
          np.sqrt, np.absolute, _copy}


class UnsupportedLaw(Exception):
    """A law operation the kernel generator cannot print (e.g. a lambdified fallback sub-expression)."""


@dataclass
class LawSource:
    """Generated source of the law loops of one batch, and the runtime inputs it reads.

    Attributes
    ----------
    bodies : tuple of str
        Per law group: unindented statements computing ``acc`` [m/s²] for the ``k``-th vehicle of the group in
        a ring from ``sk``, ``dk``, ``vk`` (its gap, relative speed and speed).  Uniform constants are local
        names (``cst<j>`` = ``C[j]``, bound once per kernel call by :attr:`prelude`), per-vehicle and
        scheduled values are read as ``par<j>[k]`` / ``dyn<j>[k]`` from views that :attr:`heads` cut for the
        ring (``k`` is the vehicle's position in its ring), so the vehicle loops hold no loop-invariant loads
        and only contiguous, non-negative indices.
    heads : tuple of str
        Per law group: unindented statements cutting those views (``par<j> = P[pof<j> + base:…]``) for the ring
        whose first vehicle is at ``base``; the kernel lays each per-vehicle or scheduled array out in ring
        order (:attr:`p_group`, :attr:`d_group`).
    prelude : str
        Unindented statements binding ``cst<j>``, ``pof<j>`` = ``po[j]`` and ``dof<j>`` = ``do[j]``.
    p_group, d_group : tuple of int
        The law group of each per-vehicle constant array (``P``'s parts) and of each scheduled buffer.
    P, C : ndarray
        Per-vehicle constants (flat, ``po`` offsets) and uniform constants (one value each).
    po : ndarray of intp
        Offset in ``P`` of each per-vehicle constant array.
    dynamic : list of ndarray
        The scheduled-parameter buffers (rewritten by the schedules), in the order of ``D``'s offsets.
    exact : bool
        Every operation is correctly rounded: the kernel is bit-identical to the numpy engine.
    inexact_ops : tuple of str
        Names of the operations that are not (``"tanh"``, ``"power"``, …).
    lang : str
        The language of the statements (``"python"`` or ``"c"``).
    lanes : bool
        The C kernel gets its lane section (:mod:`stabtools.sim.clanes`: runs of rings of one layout side by
        side), a separate shared object built only for batches that can use it (it takes about 1.7x as long to
        compile).
    """

    bodies: tuple
    heads: tuple
    prelude: str
    P: np.ndarray
    C: np.ndarray
    po: np.ndarray
    dynamic: list = field(default_factory=list)
    p_group: tuple = ()
    d_group: tuple = ()
    exact: bool = True
    inexact_ops: tuple = ()
    lang: str = "python"
    lanes: bool = False

    @property
    def body(self) -> str:
        """All groups' statements, one ``# group <g>`` section each (the text the kernel is keyed by)."""
        return "".join(f"# group {g}\n{h}{b}" for g, (h, b) in enumerate(zip(self.heads, self.bodies, strict=True)))

    @property
    def key(self) -> str:
        """Hash of the generated source (the kernel's cache key)."""
        return hashlib.sha256((self.prelude + self.body).encode()).hexdigest()[:20]


def law_source(programs: list[_Program], states: list[dict], outs: list[np.ndarray],
               dynamics: list[dict], lang: str = "python") -> LawSource:
    """Print the group programs as scalar statements for one vehicle, one block per group.

    Parameters
    ----------
    programs : list of _Program
        One compiled law per group (the numpy engine's, unchanged).
    states : list of dict
        Per group: ``{id(view): name}`` of the state views ``s``, ``dv``, ``v`` the program reads.
    outs : list of ndarray
        Per group: the acceleration view the program writes.
    dynamics : list of dict
        Per group: ``{sympy symbol: buffer}`` of its scheduled parameters.
    lang : {"python", "c"}
        ``"python"``: numba-compatible scalar Python (:mod:`stabtools.sim.kernel`); ``"c"``: C99 statements
        (:mod:`stabtools.sim.ckernel`; each body starts by declaring its ``double`` temporaries and ``acc``).
        Same operations in the same order either way.

    Returns
    -------
    LawSource

    Raises
    ------
    UnsupportedLaw
        If an operation has no scalar form (the numpy engine must then run).
    """
    fmt = _LANG[lang]
    p_parts: list[np.ndarray] = []
    c_vals: list[float] = []
    dyn_bufs: list[np.ndarray] = []
    inexact: set[str] = set()
    bodies: list[str] = []  # unindented; the kernel template indents each into its group's vehicle loop
    heads: list[str] = []
    p_group: list[int] = []
    d_group: list[int] = []
    for g, prog in enumerate(programs):
        names: dict[int, str] = dict(states[g])
        out = outs[g]
        names[id(out)] = "acc"
        head: list[str] = []
        for buf in dynamics[g].values():
            j = len(dyn_bufs)
            names[id(buf)] = fmt["item"].format(f"dyn{j}")
            head.append(fmt["view"].format(f"dyn{j}", "D", f"dof{j}"))
            dyn_bufs.append(buf)
            d_group.append(g)
        for j, buf in enumerate(prog._owned):
            names[id(buf)] = f"t{j}"
        body: list[str] = []

        def ref(arr, names=names, prog=prog, head=head, g=g):
            hit = names.get(id(arr))
            if hit is not None:
                return hit
            arr_ = np.asarray(arr, dtype=float)
            if arr_.ndim == 0:
                names[id(arr)] = f"cst{len(c_vals)}"
                c_vals.append(float(arr_))
            elif arr_.shape == (prog.n,):
                j = len(p_parts)
                names[id(arr)] = fmt["item"].format(f"par{j}")
                head.append(fmt["view"].format(f"par{j}", "P", f"pof{j}"))
                p_parts.append(np.ascontiguousarray(arr_))
                p_group.append(g)
            else:
                raise UnsupportedLaw(f"operand of shape {arr_.shape}")
            return names[id(arr)]

        binary, unary, stmt, get = fmt["binary"], fmt["unary"], fmt["stmt"], names.get
        for func, args, dst in prog.ops:
            # operands already named (state, temporaries, constants seen before) without the call of ref
            if func is _copy:
                expr = get(id(args[0])) or ref(args[0])
            elif len(args) == 2 and func in binary:
                a0, a1 = args
                expr = binary[func].format(get(id(a0)) or ref(a0), get(id(a1)) or ref(a1))
            elif len(args) == 1 and func in unary:
                expr = unary[func].format(get(id(args[0])) or ref(args[0]))
            else:
                raise UnsupportedLaw(f"operation {getattr(func, '__name__', func)!r} has no scalar form")
            if func not in _EXACT:
                inexact.add(getattr(func, "__name__", str(func)))
            body.append(stmt.format(get(id(dst)) or ref(dst), expr))
        if lang == "c":
            body.insert(0, "double " + ", ".join([*(f"t{j}" for j in range(len(prog._owned))), "acc"]) + ";")
        bodies.append("\n".join(body) + "\n")
        heads.append("".join(f"{h}\n" for h in head))
    prelude = "".join([*(fmt["cst"].format(j) + "\n" for j in range(len(c_vals))),
                       *(fmt["off"].format(j, "p") + "\n" for j in range(len(p_parts))),
                       *(fmt["off"].format(j, "d") + "\n" for j in range(len(dyn_bufs)))])
    po = np.cumsum([0] + [p.size for p in p_parts])[:-1].astype(np.intp)
    P = np.concatenate(p_parts) if p_parts else np.zeros(1)
    C = np.array(c_vals if c_vals else [0.0])
    if not p_parts:
        po = np.zeros(1, np.intp)
    return LawSource(bodies=tuple(bodies), heads=tuple(heads), prelude=prelude, P=P, C=C, po=po, dynamic=dyn_bufs,
                     exact=not inexact, inexact_ops=tuple(sorted(inexact)), p_group=tuple(p_group),
                     d_group=tuple(d_group), lang=lang)
