"""Initial conditions, batched ring equilibria and the forward-Euler time-step bound of the ring simulator.

Owns :class:`InitialCondition`, :func:`initial_state` (positions [m] and speeds [m/s] of a batch of rings),
:func:`ring_equilibria` (uniform-flow equilibria of many rings at once, by the one bisection of
:mod:`stabtools.core.roots`), :func:`euler_dt_bound` and the batched ring eigenvalues used by the dt check.

May import: ``stabtools.core``, ``stabtools.models``, ``stabtools.linear`` (layer ``sim``; nothing else of ``sim``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from stabtools.core.errors import EquilibriumError, ParameterError
from stabtools.core.roots import bisect_replayed, bisect_replayed_scalar
from stabtools.core.seeds import normal_rows
from stabtools.linear.equilibrium import numeric_gap
from stabtools.linear.numerics import law_numerics
from stabtools.linear.ring import EQUILIBRIUM_RTOL, Ring, ring_jacobian

__all__ = ["InitialCondition", "initial_state", "ring_equilibria", "euler_dt_bound", "ring_modes", "ring_period"]

_INITIAL_KINDS = ("uniform", "equilibrium")


@dataclass(frozen=True)
class InitialCondition:
    """Initial state of a ring: a base state plus a documented, seeded perturbation.

    Parameters
    ----------
    kind : {"uniform", "equilibrium"}
        ``"uniform"`` (default; the paper's §5.1 start): equal bumper-to-bumper gaps ``(L − Σ l_i)/m``
        (30 m at ``L = 1400``, ``m = 40``, ``l = 5``) and one common speed ``speed``.  ``"equilibrium"``: the
        ring's uniform-flow equilibrium (:func:`ring_equilibria`; each class its own gap ``s_e,i(v*)``, every
        vehicle the common speed ``v*``).
    speed : float or None
        Initial speed of every vehicle for ``"uniform"`` [m/s]; ``None`` (default) takes the ring's
        equilibrium speed ``v*`` (the paper does not state the initial speed).  Ignored by ``"equilibrium"``.
    dip : float
        Speed perturbation [m/s]: vehicle ``dip_vehicle`` starts ``dip`` slower (default 0: none).  Must not
        exceed that vehicle's speed (no silent clipping).
    dip_vehicle : int
        Index of the perturbed vehicle (default 0).
    gap_noise : float
        Standard deviation [m] of Gaussian noise added to every gap, with its mean removed so the total gap
        ``L − Σ l_i`` is preserved (default 0: none).  All gaps must stay positive.
    seed : int or None
        Seed of the gap noise; ``None`` uses the ``seed`` given to :func:`simulate`.  The noise of one ring is
        drawn from ``numpy.random.default_rng([seed, 0])`` (the same pattern for every scenario of a batch
        that
        shares this initial condition).
    """

    kind: str = "uniform"
    speed: float | None = None
    dip: float = 0.0
    dip_vehicle: int = 0
    gap_noise: float = 0.0
    seed: int | None = None

    def __post_init__(self):
        if self.kind not in _INITIAL_KINDS:
            raise ParameterError(
                f"unknown initial condition kind '{self.kind}'; choose from {', '.join(_INITIAL_KINDS)}")
        if self.speed is not None and not (math.isfinite(self.speed) and self.speed >= 0):
            raise ParameterError(f"The 'speed' parameter of the initial condition must be >= 0. "
                                 f"Got {self.speed!r} instead.")
        if not (math.isfinite(self.dip) and self.dip >= 0):
            raise ParameterError(f"The 'dip' parameter of the initial condition must be >= 0. Got "
                                 f"{self.dip!r} "
                                 "instead.")
        if not (math.isfinite(self.gap_noise) and self.gap_noise >= 0):
            raise ParameterError(f"The 'gap_noise' parameter of the initial condition must be >= 0. "
                                 f"Got {self.gap_noise!r} instead.")


def initial_state(rings: Sequence[Ring], initial: InitialCondition | Sequence[InitialCondition], *,
                  seed: int = 0, equilibria: tuple[np.ndarray, np.ndarray] | None = None,
                  table: _BatchTable | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Initial positions [m] and speeds [m/s], each of shape ``(batch, m)``, for ``rings``.

    Positions satisfy ``x_{m−1} = 0`` and ``x_{i−1} = x_i + s_i + l_{i−1}``, so every gap ``s_i`` is exact and
    ``s_0`` closes the ring (§5.1: the paper's uniform start is ``InitialCondition()``).  Vectorised over the
    batch: the gap noise is drawn once per distinct ``(seed, gap_noise)``.

    Parameters
    ----------
    rings : sequence of Ring
        The batch (all of ``m`` vehicles).
    initial : InitialCondition or sequence of InitialCondition
        One for all rings or one per ring.
    seed : int
        Seed of the gap noise of conditions without their own ``seed``.
    equilibria : (ndarray, ndarray) or None
        Precomputed :func:`ring_equilibria` ``(speeds (batch,) [m/s], gaps (batch, m) [m])``; computed here when
        needed and not given.
    table : _BatchTable or None
        Precomputed vehicle table of the batch (internal; built when not given).

    Returns
    -------
    positions : ndarray (batch, m)
        Unwrapped positions [m].
    speeds : ndarray (batch, m)
        Speeds [m/s].

    Raises
    ------
    ParameterError
        For a ``dip`` larger than the speed, a ``dip_vehicle`` out of range or noise making a gap ``≤ 0``
        (the first such ring is named).
    EquilibriumError
        If the equilibrium is needed (``"equilibrium"`` or ``speed=None``) and the ring has none.
    """
    rings = tuple(rings)
    nb, m = len(rings), rings[0].size
    ics = _per_scenario(initial, nb, "initial")
    tb = _batch_table(rings) if table is None else table
    if nb == 1:
        return _initial_one(rings[0], ics[0], seed, equilibria, tb)
    return _initial_batch(rings, ics, seed, equilibria, tb)


def _initial_one(ring, ic, seed, equilibria, tb):
    """:func:`_initial_batch` for one ring: the same values and the same checks in the same order, with the
    condition's fields read directly instead of as per-scenario columns."""
    m = ring.size
    # the column casts of _initial_batch (np.array([...], dtype=...)): the same conversions and errors
    kind_eq = ic.kind == "equilibrium"
    need_eq = kind_eq or ic.speed is None
    if equilibria is None and need_eq:
        equilibria = _equilibria((ring,), with_beta=False, table=tb)[:2]
    if equilibria is None:
        eq_speed, eq_gaps = math.nan, None
    else:
        eq_speed, eq_gaps = float(np.asarray(equilibria[0], dtype=float)[0]), np.asarray(equilibria[1], dtype=float)
    given = math.nan if ic.speed is None else float(ic.speed)
    if kind_eq:
        gaps = np.array(eq_gaps[:1]) if eq_gaps is not None else np.full((1, m), math.nan)
    else:
        gaps = np.full((1, m), tb.free[0] / m)
    v = eq_speed if (kind_eq or given != given) else given
    speed = np.full((1, m), v)
    noise = float(ic.gap_noise)
    if noise > 0:
        eps = normal_rows([seed if ic.seed is None else ic.seed], [noise], m)[0][None]
        eps -= eps.mean(axis=1, keepdims=True)  # as _initial_batch: the same pairwise sum
        gaps += eps
    dip_vehicle = int(np.array([ic.dip_vehicle], dtype=np.int64)[0])
    dip = float(ic.dip)
    eq_bad = need_eq and not math.isfinite(eq_speed)
    noise_bad = noise > 0 and bool((gaps <= 0).any())
    dv_bad = dip_vehicle < 0 or dip_vehicle >= m
    dip_speed = float(speed[0, 0 if dv_bad else dip_vehicle])
    dip_bad = not dv_bad and dip > 0 and dip > dip_speed
    if eq_bad:
        raise EquilibriumError(f"scenario 0: the ring (L = {ring.length:g} m) has no equilibrium; give "
                               "InitialCondition(kind='uniform', speed=...) explicitly")
    if noise_bad:
        raise ParameterError(f"The 'gap_noise' parameter of the initial condition makes a gap <= 0 in "
                             f"scenario 0. Got {ic.gap_noise!r} instead.")
    if dv_bad:
        raise ParameterError(f"The 'dip_vehicle' parameter of the initial condition must be in [0, "
                             f"{m - 1}]. Got {ic.dip_vehicle!r} instead.")
    if dip_bad:
        raise ParameterError(f"The 'dip' parameter of the initial condition must be <= the initial speed "
                             f"{dip_speed:g} m/s. Got {ic.dip!r} instead.")
    if dip > 0:
        speed[0, dip_vehicle] -= dip
    step = gaps[:, 1:] + tb.veh_length[:, :-1]
    pos = np.zeros((1, m))
    pos[:, :-1] = np.cumsum(step[:, ::-1], axis=1)[:, ::-1]
    return pos, speed


def _initial_batch(rings, ics, seed, equilibria, tb):
    """:func:`initial_state` of a batch, vectorised over its scenarios."""
    nb, m = len(rings), rings[0].size
    first: dict[int, int] = {}
    uniq: list[InitialCondition] = []
    idx = np.empty(nb, dtype=np.intp)
    for b, ic in enumerate(ics):
        k = first.get(id(ic))
        if k is None:
            k = first[id(ic)] = len(uniq)
            uniq.append(ic)
        idx[b] = k

    def col(f, dtype=float):
        return np.array([f(ic) for ic in uniq], dtype=dtype)[idx]

    kind_eq = col(lambda ic: ic.kind == "equilibrium", bool)
    need_eq = kind_eq | col(lambda ic: ic.speed is None, bool)
    if equilibria is None and need_eq.any():
        equilibria = _equilibria(rings, with_beta=False, table=tb)[:2]
    if equilibria is None:
        eq_speed, eq_gaps = np.full(nb, np.nan), np.full((nb, m), np.nan)
    else:
        eq_speed, eq_gaps = np.asarray(equilibria[0], dtype=float), np.asarray(equilibria[1], dtype=float)
    given = col(lambda ic: np.nan if ic.speed is None else ic.speed)
    gaps = np.where(kind_eq[:, None], eq_gaps, (tb.free / m)[:, None])
    speed = np.repeat(np.where(kind_eq | np.isnan(given), eq_speed, given)[:, None], m, axis=1)
    # gap noise: one draw per distinct (seed, gap_noise), mean removed
    noise = col(lambda ic: ic.gap_noise)
    noisy = np.flatnonzero(noise > 0)
    if noisy.size:
        seeds = col(lambda ic: seed if ic.seed is None else ic.seed, object)
        draws: dict[tuple, int] = {}
        use = np.empty(noisy.size, dtype=np.intp)
        for j, b in enumerate(noisy.tolist()):
            key = (seeds[b], noise[b])
            k = draws.get(key)
            if k is None:
                k = draws[key] = len(draws)
            use[j] = k
        # default_rng([seed, 0]).normal(0, noise, m) per distinct key, the batch's seeds hashed at once
        eps = np.array(normal_rows([s for s, _ in draws], [sc for _, sc in draws], m))
        eps -= eps.mean(axis=1, keepdims=True)  # row by row the same pairwise sum as eps_b.mean()
        gaps[noisy] += eps[use]
    dip_vehicle = col(lambda ic: ic.dip_vehicle, np.int64)
    dip = col(lambda ic: ic.dip)
    # the checks, in the order they apply to each ring; the first failing ring is reported
    eq_bad = need_eq & ~np.isfinite(eq_speed)
    noise_bad = (noise > 0) & np.any(gaps <= 0, axis=1)
    dv_bad = (dip_vehicle < 0) | (dip_vehicle >= m)
    safe_dv = np.where(dv_bad, 0, dip_vehicle)
    dip_speed = speed[np.arange(nb), safe_dv]
    dip_bad = ~dv_bad & (dip > 0) & (dip > dip_speed)
    bad = eq_bad | noise_bad | dv_bad | dip_bad
    if bad.any():
        b = int(np.argmax(bad))
        ic = ics[b]
        if eq_bad[b]:
            raise EquilibriumError(f"scenario {b}: the ring (L = {rings[b].length:g} m) has no equilibrium; give "
                                   "InitialCondition(kind='uniform', speed=...) explicitly")
        if noise_bad[b]:
            raise ParameterError(f"The 'gap_noise' parameter of the initial condition makes a gap <= 0 in "
                                 f"scenario {b}. Got {ic.gap_noise!r} instead.")
        if dv_bad[b]:
            raise ParameterError(f"The 'dip_vehicle' parameter of the initial condition must be in [0, "
                                 f"{m - 1}]. Got {ic.dip_vehicle!r} instead.")
        raise ParameterError(f"The 'dip' parameter of the initial condition must be <= the initial speed "
                             f"{dip_speed[b]:g} m/s. Got {ic.dip!r} instead.")
    dipped = np.flatnonzero(dip > 0)
    speed[dipped, dip_vehicle[dipped]] -= dip[dipped]
    # x_i = Σ_{j>i} (s_j + l_{j−1}); the residual of the ring closure goes into s_0.
    step = gaps[:, 1:] + tb.veh_length[:, :-1]
    pos = np.zeros((nb, m))
    pos[:, :-1] = np.cumsum(step[:, ::-1], axis=1)[:, ::-1]
    return pos, speed


def _per_scenario(obj, nb: int, name: str) -> tuple:
    if isinstance(obj, InitialCondition):
        return (obj,) * nb
    items = tuple(obj)
    if len(items) != nb or not all(isinstance(x, InitialCondition) for x in items):
        raise ParameterError(f"The '{name}' parameter must be an InitialCondition or one per scenario "
                             f"({nb}). Got {len(items)} items instead.")
    return items


def ring_equilibria(rings: Sequence[Ring], *, iterations: int = 80) -> tuple[np.ndarray, np.ndarray]:
    """Uniform-flow equilibria of many rings at once: speeds ``(batch,)`` [m/s] and gaps ``(batch, m)`` [m].

    Solves ``Σ_i s_e,i(v*) = L − Σ_i l_i`` for each ring by a bisection vectorised over the batch on
    ``[0, v_cap)`` (``v_cap``: the smallest ``max_speed_param`` of the ring's vehicles, else 1000 m/s),
    assuming the total gap increases with the speed (as :func:`stabtools.linear.ring.ring_equilibrium`, which this
    matches to ``1e-9`` m/s).  Rings without a solution get NaN.  Rings with the same vehicle classes and free
    length are solved once.

    Parameters
    ----------
    rings : sequence of Ring
        The batch (all of ``m`` vehicles).
    iterations : int
        Bisection halvings (default 80: the bracket collapses to adjacent floats well before).

    Returns
    -------
    speeds : ndarray (batch,)
        Equilibrium speeds ``v*`` [m/s] (NaN: no equilibrium).
    gaps : ndarray (batch, m)
        Equilibrium gaps ``s_e,i(v*)`` [m] (NaN rows: no equilibrium).
    """
    speed, gaps, _ = _equilibria(tuple(rings), iterations=iterations, with_beta=False)
    return speed, gaps


@dataclass
class _BatchTable:
    """The vehicles of a batch as arrays: one class per distinct (law, label, parameter values).

    ``vclass[b, i]`` is the class of vehicle ``i`` of ring ``b`` (classes numbered by first appearance in ring
    order, ring by ring), ``reps[k]`` a vehicle of class ``k``; ``length`` and ``free`` are each ring's ``L``
    and ``L − Σ l_i`` [m], ``veh_length`` the vehicle lengths ``(batch, m)`` [m].  Built with one pass over the
    vehicles of each *distinct* ring object (a batch that repeats a ring costs one ring).
    """

    vclass: np.ndarray
    reps: list
    length: np.ndarray
    free: np.ndarray
    veh_length: np.ndarray


def _batch_table(rings) -> _BatchTable:
    nb, m = len(rings), rings[0].size
    by_ring: dict[int, int] = {}
    rows, length, free = [], np.empty(nb), np.empty(nb)
    which = np.empty(nb, dtype=np.intp)
    by_veh: dict[int, int] = {}
    by_model: dict[int, tuple] = {}
    by_key: dict[tuple, int] = {}
    reps: list = []
    for b, ring in enumerate(rings):
        u = by_ring.get(id(ring))
        if u is None:
            u = by_ring[id(ring)] = len(rows)
            ids = []
            for veh in ring.vehicles:
                k = by_veh.get(id(veh))
                if k is None:
                    mod = veh.model
                    mkey = by_model.get(id(mod))
                    if mkey is None:  # content, not identity: rings built one by one share classes
                        mkey = by_model[id(mod)] = (mod.law_key, mod.param_names, mod.max_speed_param, mod.length,
                                                    mod.attack is not None)
                    # Vehicle.params holds every parameter in model order (CarFollowingModel.resolve)
                    key = (mkey, veh.label, tuple(veh.params.values()))
                    k = by_key.get(key)
                    if k is None:
                        k = by_key[key] = len(reps)
                        reps.append(veh)
                    by_veh[id(veh)] = k
                ids.append(k)
            rows.append((ids, ring.length, ring.free_length))
        which[b] = u
    table = np.array([r[0] for r in rows], dtype=np.intp).reshape(len(rows), m)
    ulen = np.array([r[1] for r in rows], dtype=float)
    ufree = np.array([r[2] for r in rows], dtype=float)
    length[:], free[:] = ulen[which], ufree[which]
    vclass = table[which]
    cls_len = np.array([veh.length for veh in reps], dtype=float)
    return _BatchTable(vclass, reps, length, free, cls_len[vclass])


def _gap_function(veh):
    """``v -> s_e(v)`` [m] of one vehicle class (NaN where none): :func:`equilibrium_gap` with ``strict=False``,
    its parameters resolved once, from the law's sympy-free artefacts (:func:`law_numerics`; the same values)."""
    model = veh.model
    num = law_numerics(model)
    values = model.resolve(veh.params)
    args = tuple(values[n] for n in model.param_names)
    vmax = np.inf if model.max_speed_param is None else float(values[model.max_speed_param])
    if num.gap is None:
        def root(speed):  # equilibrium_gap's numeric branch on the same f(s, 0, v)
            v = np.asarray(speed, dtype=float)
            with np.errstate(all="ignore"):
                s = numeric_gap(num.f0, v, args)
            s = np.where(~np.isfinite(v) | (v < 0) | (v >= vmax), np.nan, s)
            return s.item() if s.ndim == 0 else s

        return root
    func = num.gap

    def gap(speed):  # equilibrium_gap's closed-form branch: the same values, fewer numpy calls
        v = np.asarray(speed, dtype=float)
        s = np.asarray(func(v, *args), dtype=float)
        if s.shape != v.shape:
            s = s * np.ones(np.broadcast(v, *args).shape)
        # isfinite(s) & (s > 0) & isfinite(v) & (v >= 0) & (v < vmax); NaN fails every comparison
        ok = (s > 0) & (s < np.inf) & (v >= 0) & (v < vmax)
        return np.where(ok, s, np.nan)

    return gap


def _equilibria(rings, *, iterations=80, with_beta=True, table: _BatchTable | None = None):
    """Ring equilibria of a batch: speeds ``(batch,)`` [m/s], gaps ``(batch, m)`` [m] and, with ``with_beta``,
    the per-vehicle linearisations ``(batch, m, 3)`` (NaN for rings without an equilibrium).

    Rings with the same vehicle classes in the same order and the same free length are solved once (a ring's
    result never depends on the batch, so this changes no value)."""
    tb = _batch_table(rings) if table is None else table
    nb, m = tb.vclass.shape
    if nb == 1:  # one ring: nothing to share (np.unique over rows costs more than the rest of the set-up)
        first = where = np.zeros(1, np.intp)
    else:
        key = np.concatenate([tb.vclass, tb.free.view(np.int64)[:, None]], axis=1)
        if (key == key[0]).all():  # one distinct ring (np.unique's answer, without its sort)
            first, where = np.zeros(1, np.intp), np.zeros(nb, np.intp)
        else:
            _, first, where = np.unique(key, axis=0, return_index=True, return_inverse=True)
            where = where.reshape(-1)
    vclass, target = tb.vclass[first], tb.free[first]
    speed, gaps, beta = _equilibria_unique(tb.reps, vclass, target, iterations, with_beta)
    return speed[where], gaps[where], None if beta is None else beta[where]


def _equilibria_unique(reps, vclass, target, iterations, with_beta):
    if vclass.shape[0] == 1:  # one ring to solve: the same arithmetic in Python floats (_equilibrium_one)
        return _equilibrium_one(reps, vclass[0], float(target[0]), iterations, with_beta)
    return _equilibria_batch(reps, vclass, target, iterations, with_beta)


def _scalar_gap(veh, num, args):
    """``(v, [v]) -> s_e(v)`` [m] of one vehicle class for a Python float ``v`` and the one-element array
    ``[v]``: ``_gap_function(veh)`` on that array (the same law evaluation), its validity mask in Python.
    ``num`` is the class's :func:`law_numerics`, ``args`` its parameter values in model order."""
    model = veh.model
    if num.gap is None:
        root = _gap_function(veh)
        return lambda speed, v: float(root(v)[0])
    func = num.gap
    vmax = math.inf if model.max_speed_param is None else float(args[model.param_names.index(model.max_speed_param)])
    f8, nan, inf = np.dtype(np.float64), math.nan, math.inf

    def gap(speed, v):
        s = func(v, *args)
        if type(s) is np.ndarray and s.shape == (1,) and s.dtype == f8:
            x = s.item()
        else:  # a scalar or another dtype: _gap_function's cast and broadcast (the same value)
            x = float((np.asarray(s, dtype=float) * np.ones(np.broadcast(v, *args).shape))[0])
        # isfinite(s) & (s > 0) & isfinite(v) & (v >= 0) & (v < vmax), as _gap_function
        return x if (x > 0 and x < inf and speed >= 0 and speed < vmax) else nan

    return gap


def _equilibrium_one(reps, vclass, target, iterations, with_beta):
    """:func:`_equilibria_batch` for one ring (``vclass`` ``(m,)``, ``target`` its free length [m]): the same
    values bit for bit (the same law evaluations on one-element arrays, the same sums, the same search and
    replayed halvings by :func:`~stabtools.core.roots.bisect_replayed_scalar`), without the per-call numpy
    bookkeeping of a batch (a dozen numpy calls per evaluation of the total gap on an array of one)."""
    nk, m = len(reps), vclass.size
    present = sorted(set(vclass.tolist()))
    cap = 1.0e3
    for k in present:
        veh = reps[k]
        if veh.model.max_speed_param is not None:
            vm = float(veh.params[veh.model.max_speed_param])
            cap = vm if (vm != vm or vm < cap) else cap  # np.minimum: a NaN operand is the result
    laws = {k: (law_numerics(reps[k].model), reps[k].model.values(reps[k].params)) for k in present}
    gap_fns = [(k, _scalar_gap(reps[k], *laws[k])) for k in present]
    cls = np.full(nk, np.nan)
    nan, inf, copysign = math.nan, math.inf, math.copysign
    seen: dict[tuple, list] = {}  # the class gaps at each speed evaluated (the root is usually one of them)

    def class_gaps(speed):
        key = (speed, copysign(1.0, speed))
        hit = seen.get(key)
        if hit is None:
            v = np.array([speed])  # the array every class's law sees (as the batch path's speed array)
            hit = seen[key] = [fn(speed, v) for _, fn in gap_fns]
        return hit

    def total(speed):
        # as _equilibria_batch: NaN gaps count as inf, summed over the ring's vehicles in ring order
        for (k, _), x in zip(gap_fns, class_gaps(speed)):
            cls[k] = inf if x != x else x
        return cls.take(vclass).sum().item()

    lo, hi = 0.0, cap * (1 - 1e-12)
    with np.errstate(all="ignore"):
        t_lo, t_hi = total(lo), total(hi)
        ok = t_lo <= target and t_hi >= target
        root = bisect_replayed_scalar(lambda speed: total(speed) - target, lo, hi, steps=iterations,
                                      f_lo=t_lo - target, f_hi=t_hi - target)
        speed = root if ok else nan
        safe = speed if ok else 0.0
        for (k, _), x in zip(gap_fns, class_gaps(safe)):
            cls[k] = x
        gaps = cls.take(vclass)
        resid = abs(gaps.sum().item() - target)
    scale = target if (target != target or target > 1.0) else 1.0  # np.maximum(target, 1.0)
    ok = ok and resid <= EQUILIBRIUM_RTOL * scale
    if not ok:
        speed = nan
        gaps[:] = nan
    beta = None
    if with_beta:
        cb = np.empty((nk, 3))
        sv = np.array([safe])
        with np.errstate(all="ignore"):
            for k, _ in gap_fns:
                num, args = laws[k]
                g = cls[k]
                # LawNumerics.betas on one-element arrays: (β1, β2, β3), each broadcast to shape (1,)
                out = num.beta(np.array([1.0 if g != g else g]), sv, *args)
                cb[k] = [b if type(b) is float else float(np.asarray(b, dtype=float).reshape(-1)[0]) for b in out]
        beta = cb[vclass][None]
        if not ok:
            beta[:] = nan
    return np.array([speed]), gaps[None], beta


def _equilibria_batch(reps, vclass, target, iterations, with_beta):
    nb, m = vclass.shape
    nk = len(reps)
    counts = np.zeros((nb, nk))
    np.add.at(counts, (np.repeat(np.arange(nb), m), vclass.ravel()), 1.0)
    cap = np.full(nb, 1.0e3)
    for k, veh in enumerate(reps):
        if veh.model.max_speed_param is not None:
            vm = float(veh.params[veh.model.max_speed_param])
            cap = np.where(counts[:, k] > 0, np.minimum(cap, vm), cap)
    present = np.flatnonzero(counts.any(axis=0))  # classes of the solved rings
    gap_fns = {int(k): _gap_function(reps[k]) for k in present}

    def class_gaps(speed):
        out = np.full((nb, nk), np.nan)
        for k, fn in gap_fns.items():
            out[:, k] = fn(speed)
        return out

    rows = np.arange(nb)[:, None]

    def total(speed):
        # summed over the ring's own vehicles in ring order, so a ring's result never depends on the batch
        g = class_gaps(speed)
        np.copyto(g, np.inf, where=np.isnan(g))
        return g[rows, vclass].sum(axis=1)

    lo = np.zeros(nb)
    hi = cap * (1 - 1e-12)
    with np.errstate(all="ignore"):
        t_lo, t_hi = total(lo), total(hi)
        ok = (t_lo <= target) & (t_hi >= target)
        # the result of all `iterations` halvings (atol = rtol = 0; brackets checked above, the `ok` mask),
        # from about a dozen evaluations: the sign change found by regula falsi, the halvings replayed
        root = bisect_replayed(lambda speed: total(speed) - target, lo, hi, steps=iterations,
                               f_lo=t_lo - target, f_hi=t_hi - target)
        speed = np.where(ok, root, np.nan)
        safe = np.where(ok, speed, 0.0)
        g = class_gaps(safe)
    gaps = np.take_along_axis(g, vclass, axis=1)
    # a root only where the gaps add up to the free length: where some class's gap stops existing (NaN, inf in
    # the sum) the sign change is a jump, not an equilibrium (linear.ring.EQUILIBRIUM_RTOL)
    with np.errstate(all="ignore"):
        resid = np.abs(gaps.sum(axis=1) - target)
    ok &= resid <= EQUILIBRIUM_RTOL * np.maximum(target, 1.0)
    speed = np.where(ok, speed, np.nan)
    gaps[~ok] = np.nan
    beta = None
    if with_beta:
        bk = np.empty((nb, nk, 3))
        for k in gap_fns:
            veh = reps[k]
            with np.errstate(all="ignore"):
                bk[:, k] = law_numerics(veh.model).betas(np.where(np.isnan(g[:, k]), 1.0, g[:, k]), safe,
                                                         veh.model.values(veh.params))
        beta = bk[np.arange(nb)[:, None], vclass]
        beta[~ok] = np.nan
    return speed, gaps, beta


def _ring_modes_dense(beta: np.ndarray) -> list[np.ndarray | None]:
    """Jacobian eigenvalues without the neutral mode by the dense ``2m × 2m`` eigen-solve (the former default;
    kept as the independent check of :func:`ring_modes`)."""
    nb, m, _ = beta.shape
    out: list[np.ndarray | None] = [None] * nb
    unique: dict[bytes, int] = {}
    idx, first = [], []
    for b in range(nb):
        if np.all(np.isfinite(beta[b])):
            key = beta[b].tobytes()
            if key not in unique:
                unique[key] = len(first)
                first.append(b)
            idx.append((b, unique[key]))
    if not idx:
        return out
    jacs = np.array([ring_jacobian(beta[b]) for b in first])
    # Orthonormal basis of {Σ δs_i = 0}: removes exactly the neutral eigenvalue (see stabtools.linear.ring).
    w = np.zeros((1, 2 * m))
    w[0, :m] = 1.0
    q = np.linalg.svd(w)[2][1:].T
    reduced = np.einsum("ji,bjk,kl->bil", q, jacs, q, optimize=True)
    ev = np.linalg.eigvals(reduced)
    for b, j in idx:
        out[b] = ev[j]
    return out


def ring_period(beta: np.ndarray) -> int:
    """Smallest period ``p`` (a divisor of ``m``) of a ring's linearisation: ``β_{i+p} = β_i`` for all ``i``.

    Parameters
    ----------
    beta : ndarray (m, 3)
        Per-vehicle ``(β1, β2, β3)`` [1/s², 1/s, 1/s].

    Returns
    -------
    int
        ``p``; ``m`` for an aperiodic ring.
    """
    m = beta.shape[0]
    for p in range(1, m):
        # for a divisor p of m, β_{i+p} = β_i for i < m − p is the cyclic condition (np.roll by p)
        if m % p == 0 and (beta[p:] == beta[:-p]).all():
            return p
    return m


def _neutral_basis(p: int) -> np.ndarray:
    """Orthonormal basis ``(2p, 2p − 1)`` of ``{Σ_{j<p} δs_j = 0}`` (the SVD of the constraint row; a constant
    of ``p``, computed once per ``p`` and kept read-only)."""
    q = _BASES.get(p)
    if q is None:
        w = np.zeros((1, 2 * p))
        w[0, :p] = 1.0
        q = np.linalg.svd(w)[2][1:].T
        q.setflags(write=False)
        if len(_BASES) < 256:
            _BASES[p] = q
    return q


_BASES: dict[int, np.ndarray] = {}


def _bloch_modes(cell: np.ndarray, n: int) -> np.ndarray:
    """Eigenvalues (neutral removed) of a ring of ``n`` copies of ``cell`` (``(p, 3)`` betas): ``2pn − 1``.

    The Jacobian of a ring that repeats a pattern of ``p`` vehicles is block circulant; with the Bloch ansatz
    ``z_{c,j} = ω^c u_j``, ``ω = e^{2πik/n}``, each wave number ``k`` gives the ``2p × 2p`` block ``B(ω)``: the
    ring's ``2p`` equations with the leader of the cell's first vehicle (the previous cell's last) weighted by
    ``ω^{-1}``.  The union of their spectra is the ring's spectrum; the neutral (translation) eigenvalue lies
    in ``k = 0`` and is removed there exactly as in :func:`stabtools.linear.ring.ring_eigenvalues`
    (restriction to ``Σ δs_j = 0``).  Cost ``O(n p³) = O(m p²)`` instead of ``O(m³)``.
    """
    p = cell.shape[0]
    j = np.arange(p)
    prev = (j - 1) % p
    ph = np.exp(-2j * np.pi * np.arange(n) / n)  # ω^{-1}
    lead = np.ones((n, p), dtype=complex)
    lead[:, 0] = ph
    blocks = np.zeros((n, 2 * p, 2 * p), dtype=complex)
    blocks[:, j, p + prev] += lead  # the (j, p + prev_j) are distinct: the same sums as np.add.at
    blocks[:, j, p + j] -= 1.0
    blocks[:, p + j, j] = cell[:, 0]
    blocks[:, p + j, p + prev] += lead * cell[:, 1]
    blocks[:, p + j, p + j] += cell[:, 2] - cell[:, 1]
    q = _neutral_basis(p)
    ev0 = np.linalg.eigvals(q.T @ blocks[0].real @ q)
    if n == 1:
        return ev0
    return np.concatenate([ev0, np.linalg.eigvals(blocks[1:]).ravel()])


def ring_modes(beta: np.ndarray) -> list[np.ndarray | None]:
    """Ring Jacobian eigenvalues [1/s] without the neutral mode, batched, by Bloch blocks of the ring's period.

    Exact (the same spectrum as :func:`stabtools.linear.ring.ring_eigenvalues`, to rounding), at cost
    ``O(m p²)`` for a ring whose linearisation repeats every ``p`` vehicles (``p = 5`` for the paper's ring of
    one ACC per four human drivers, whatever ``m``); an aperiodic ring (``p = m``) costs the dense ``O(m³)``
    solve.  Rings with the same betas are solved once.

    Parameters
    ----------
    beta : ndarray (batch, m, 3)
        Per-vehicle linearisations; a ring with a non-finite entry gets ``None``.

    Returns
    -------
    list of ndarray or None
        ``2m − 1`` eigenvalues per ring.
    """
    nb, m, _ = beta.shape
    if nb == 1:  # nothing to share
        if not np.isfinite(beta).all():
            return [None]
        p = ring_period(beta[0])
        return [_bloch_modes(beta[0, :p], m // p)]
    out: list[np.ndarray | None] = [None] * nb
    finite = np.flatnonzero(np.all(np.isfinite(beta.reshape(nb, -1)), axis=1))
    if finite.size == 0:
        return out
    rows = np.ascontiguousarray(beta[finite].reshape(finite.size, -1))
    bits = rows.view(np.int64)
    if (bits == bits[0]).all():  # one distinct linearisation, bit for bit (np.unique's answer, without its sort)
        first, where = np.zeros(1, np.intp), np.zeros(finite.size, np.intp)
    else:
        _, first, where = np.unique(rows.view(np.dtype((np.void, rows.shape[1] * 8))).ravel(), return_index=True,
                                    return_inverse=True)
    solved = []
    for b in finite[first].tolist():
        p = ring_period(beta[b])
        solved.append(_bloch_modes(beta[b, :p], m // p))
    for b, u in zip(finite.tolist(), where.reshape(-1).tolist(), strict=True):
        out[b] = solved[u]
    return out


def euler_dt_bound(eigenvalues: np.ndarray) -> float:
    """Largest ``dt`` [s] for which forward Euler is stable on every stable mode: ``min −2 Re λ/|λ|²``.

    ``|1 + dt λ| ≤ 1  ⇔  dt ≤ −2 Re λ / |λ|²`` for ``Re λ < 0``; modes with ``Re λ ≥ 0`` are unstable in the
    ODE itself and impose no bound.

    Parameters
    ----------
    eigenvalues : array_like of complex
        Eigenvalues ``λ`` [1/s] of the linearised ring (e.g. one entry of :func:`ring_modes`).

    Returns
    -------
    float
        The bound [s]; ``inf`` if no mode is stable.
    """
    lam = np.asarray(eigenvalues, dtype=complex)
    stable = lam.real < 0
    if not stable.any():
        return math.inf
    lam = lam[stable]
    return float((-2.0 * lam.real / np.abs(lam) ** 2).min())
