"""The numpy engine's law programs (stabtools.sim.compiler): reuse of a built program on new buffers."""

from __future__ import annotations

import numpy as np

import stabtools.sim.compiler as compiler
from stabtools.linear.ring import mixed_ring
from stabtools.models.laws import DV, S, V, idm
from stabtools.sim.api import InitialCondition, simulate


def _build(model, params, n):
    state = {"s": np.empty(n), "dv": np.empty(n), "v": np.empty(n)}
    static = {str(sym): np.full(n, val) for sym, val in params.items()}
    out = np.empty(n)
    return compiler._compile_law(model, state, static, {}, out), state, out


def test_rebound_program_computes_on_its_own_buffers(monkeypatch):
    built = []
    init = compiler._Program.__init__
    monkeypatch.setattr(compiler._Program, "__init__", lambda self, *a: (built.append(1), init(self, *a))[1])
    load = compiler._from_data  # a program loaded from the on-disk cache counts as built too
    monkeypatch.setattr(compiler, "_from_data", lambda *a: (built.append(1), load(*a))[1])
    model = idm()
    params = {sym: model.resolve()[str(sym)] for sym in model.expr.free_symbols if str(sym) in model.param_names}
    compiler._BUILT.clear()
    first, st1, out1 = _build(model, params, 7)
    n_built = len(built)
    assert n_built >= 1 and len(compiler._BUILT) == 1
    second, st2, out2 = _build(model, params, 7)
    assert len(built) == n_built  # the second program was rebound, not built
    assert second is not first and len(second.ops) == len(first.ops)
    assert not any(b1 is b2 for b1, b2 in zip(first._owned, second._owned, strict=True))
    rng = np.random.default_rng(0)
    for st in (st1, st2):
        st["s"][:] = rng.uniform(5.0, 40.0, 7)
        st["dv"][:] = rng.uniform(-2.0, 2.0, 7)
        st["v"][:] = rng.uniform(0.0, 25.0, 7)
    first.run()
    second.run()
    # independent reference: the law itself, lambdified by sympy, at each program's own state
    import sympy as sp

    f = sp.lambdify((S, DV, V), model.expr.subs(params), "numpy")
    np.testing.assert_allclose(out1, f(st1["s"], st1["dv"], st1["v"]), rtol=1e-13)
    np.testing.assert_allclose(out2, f(st2["s"], st2["dv"], st2["v"]), rtol=1e-13)
    assert not np.array_equal(out1, out2)  # different states, different answers: no shared buffer


def test_second_simulation_with_reused_programs_is_bit_identical():
    ring = mixed_ring(20, 600.0, attack="type1", attack_params={"delta": 0.05})
    kw = dict(duration=60.0, initial=InitialCondition(gap_noise=0.5, seed=3), engine="numpy", record_every=1.0)
    compiler._BUILT.clear()
    a = simulate(ring, **kw)  # builds the programs
    assert compiler._BUILT
    b = simulate(ring, **kw)  # rebinds them
    compiler._BUILT.clear()
    c = simulate(ring, **kw)  # builds again
    for r in (b, c):
        np.testing.assert_array_equal(r.speed, a.speed)
        np.testing.assert_array_equal(r.final_position, a.final_position)
