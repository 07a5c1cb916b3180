"""The numpy engine of the ring simulator (the reference engine): :class:`_Engine`.

The batch is laid out flat, vehicles of the whole batch grouped by their law (the sympy expression;
:attr:`CarFollowingModel.compiled` is shared by all models with the same expression) and each law is
evaluated once per step on all its vehicles, with per-vehicle parameter arrays
(:mod:`stabtools.sim.compiler`).  There is no Python loop over scenarios or vehicles inside the time loop.
Per element the arithmetic does not depend on the batch, so a batch reproduces running its scenarios one by
one bit for bit.

May import: ``stabtools.core``, ``stabtools.models``, ``stabtools.linear``, and of ``sim``:
``compiler``, ``energy``, ``initial`` (the batch's vehicle table), ``results`` (not ``api``, which drives it).

Energy accounting (``simulate(..., energy=...)``): every step ``n`` of the measurement window
(``n_m0 <= n < n_m1``) adds ``rate(v_n, a_n)·dt`` and ``v_n·dt`` to per-slot sums for every vehicle of a
non-collided scenario, where ``v_n`` and ``a_n`` are the speed and the (clamped) acceleration the update of
step ``n`` uses; nothing is recorded (memory ``O(batch × m)``).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from stabtools.core.errors import ParameterError, SimulationError
from stabtools.linear.ring import ATTACKED
from stabtools.linear.numerics import law_numerics
from stabtools.models.laws import Param
from stabtools.sim.compiler import _compile_law, _Program, program_key
from stabtools.sim.energy import EnergyResult
from stabtools.sim.initial import _batch_table
from stabtools.sim.results import Collision, SimulationResult, SimulationStats

#: Bytes of the four chunk buffers of a streamed recording (``simulate(..., record_to=...)``).
STREAM_CHUNK_BYTES = 64 * 2**20
#: File names of the streamed recording, in the order position, speed, gap, acceleration.
RECORD_FILES = ("position.npy", "speed.npy", "gap.npy", "acceleration.npy")
#: Layout keys (:attr:`_Engine.layout_key`) whose programs this process has compiled (so they compile).
_COMPILED_LAYOUTS: dict[tuple, bool] = {}


class _Recorder:
    """The recorded samples of a run: position, speed, gap, acceleration, each ``(batch, n_rec, m)``.

    In memory (``path=None``): four arrays of all ``n_rec`` samples, memory ``O(batch × m × n_rec)``.  Streamed
    (``path`` a directory): four ``.npy`` files of that shape (:data:`RECORD_FILES`) filled from chunk buffers
    of ``K`` samples (:data:`STREAM_CHUNK_BYTES` in all), so memory is ``O(batch × m × K)`` whatever the
    horizon; the result then holds read-only memory maps of the files.  Sample ``j`` (step ``j·k_rec``) sits in
    row ``j − j0`` of the buffers.
    """

    def __init__(self, nb, m, n_rec, k_rec, dtype, path=None):
        self.nb, self.m, self.n_rec, self.k_rec, self.dtype = nb, m, n_rec, k_rec, np.dtype(dtype)
        self.j0 = 0
        self.files = None
        if k_rec is None:
            self.K = 0
            self.bufs = [np.empty((nb, 0, m)) for _ in range(4)]
            return
        if path is None:
            self.K = n_rec
        else:
            per_sample = 4 * nb * m * self.dtype.itemsize
            self.K = max(1, min(n_rec, STREAM_CHUNK_BYTES // per_sample))
            import os
            import pathlib

            root = pathlib.Path(path)
            try:
                root.mkdir(parents=True, exist_ok=True)
                self.files = []
                for name in RECORD_FILES:
                    mm = np.lib.format.open_memmap(root / name, mode="w+", dtype=self.dtype, shape=(nb, n_rec, m))
                    offset = mm.offset
                    del mm
                    self.files.append((root / name, os.open(root / name, os.O_WRONLY), offset))
            except OSError as exc:
                raise ParameterError(f"The 'record_to' parameter names a directory that cannot be written: "
                                     f"{exc}") from None
        self.bufs = [np.empty((nb, self.K, m), dtype=self.dtype) for _ in range(4)]

    @property
    def active(self) -> bool:
        return self.k_rec is not None

    def bounds(self, n_steps):
        """Steps at which a streamed chunk buffer is full (the compiled loop flushes there)."""
        if self.files is None:
            return []
        span = self.K * self.k_rec
        return list(range(span, n_steps + 1, span))

    def buffers(self, step0):
        """The four chunk buffers (sample ``j`` in row ``j − j0``)."""
        return self.bufs

    def row(self, j):
        """Buffer row of sample ``j``, flushing a full buffer first (the numpy loop)."""
        if j - self.j0 == self.K:
            self._flush(self.K)
        return j - self.j0

    def chunk_done(self, step1):
        """After the steps ``< step1``: flush a full buffer (streamed recording)."""
        if self.files is None:
            return
        filled = min(-(-step1 // self.k_rec), self.n_rec) - self.j0
        if filled == self.K:
            self._flush(filled)

    def _flush(self, filled):
        import os

        isz, m = self.dtype.itemsize, self.m
        for buf, (_, fd, offset) in zip(self.bufs, self.files, strict=True):
            for b in range(self.nb):
                os.pwrite(fd, buf[b, :filled].tobytes(), offset + (b * self.n_rec + self.j0) * m * isz)
        self.j0 += filled

    def finish(self):
        """The four recorded arrays (``None`` each when nothing is recorded); closes a streamed recording."""
        if self.k_rec is None:
            return [None] * 4
        if self.files is None:
            return self.bufs
        import os

        if self.n_rec > self.j0:
            self._flush(self.n_rec - self.j0)
        for _, fd, _ in self.files:
            os.close(fd)
        return [np.load(p, mmap_mode="r") for p, _, _ in self.files]


class _Engine:
    """Flat, group-sorted layout of the batch and the compiled laws."""

    def __init__(self, rings, schedules, thresholds, seed, table=None):
        self.rings = rings
        self.nb = nb = len(rings)
        self.m = m = rings[0].size
        self.n = nb * m
        self.thresholds = thresholds
        self.seed = seed
        self.schedules = schedules
        scheduled = {s.param for s in schedules}
        tb = _batch_table(rings) if table is None else table
        # group of each vehicle class: (law, exponent-parameter values, scheduled parameters)
        laws: dict[tuple, tuple] = {}  # per law: (law key, exponent params, scheduled params), computed once
        gkeys: dict[tuple, int] = {}
        cls_group = np.empty(len(tb.reps), dtype=np.intp)
        for k, veh in enumerate(tb.reps):
            mod = veh.model
            lkey = (mod.law_key, mod.param_names, mod.attack is not None)
            hit = laws.get(lkey)
            if hit is None:
                dyn = tuple(sorted(p for p in scheduled if p in mod.param_names and mod.attack is not None))
                expo_names = law_numerics(mod).exponent_params
                if set(dyn) & set(expo_names):
                    raise ParameterError(f"cannot schedule '{dyn[0]}': it is an exponent of model {mod.name}")
                hit = laws[lkey] = (lkey[:2], expo_names, dyn)
            law, expo_names, dyn = hit
            key = (law, tuple(float(veh.params[p]) for p in expo_names), dyn)
            cls_group[k] = gkeys.setdefault(key, len(gkeys))
        keys = list(gkeys)
        for p in scheduled:
            if not any(p in key[2] for key in keys):
                raise ParameterError(f"schedule for '{p}' but no attacked vehicle has that parameter")
        # groups ordered by their first vehicle (ring by ring), members in (ring, vehicle) order
        vgroup = cls_group[tb.vclass.ravel()]
        first = np.full(len(keys), self.n, dtype=np.intp)
        np.minimum.at(first, vgroup, np.arange(self.n))
        rank = np.empty(len(keys), dtype=np.intp)
        rank[np.argsort(first, kind="stable")] = np.arange(len(keys))
        vrank = rank[vgroup]
        self.ring_group = vrank  # the law group of each vehicle, ring order (the compiled kernels' layout)
        order = np.argsort(vrank, kind="stable").astype(np.intp)
        sizes = np.bincount(vrank, minlength=len(keys))
        gstart = np.concatenate([[0], np.cumsum(sizes)])
        key_of_rank = [None] * len(keys)
        for g, key in enumerate(keys):
            key_of_rank[rank[g]] = key
        inv = np.empty(self.n, dtype=np.intp)
        inv[order] = np.arange(self.n)
        self.order, self.inv = order, inv
        bb, ii = np.divmod(order, m)
        self.scen = bb
        lead_bm = bb * m + (ii - 1) % m
        self.lead = inv[lead_bm]
        self.lengths = lengths = tb.veh_length
        ring_len = tb.length
        self.offset = -lengths.ravel()[lead_bm] + np.where(ii == 0, ring_len[bb], 0.0)
        cls_att = np.array([veh.model.attack is not None or veh.label == ATTACKED for veh in tb.reps], dtype=bool)
        attacked = cls_att[tb.vclass]
        self.follower = attacked.ravel()[lead_bm]  # leader is attacked
        self.n_followers = np.bincount(bb[self.follower], minlength=nb)
        self.free = tb.free
        # state buffers (flat)
        n = self.n
        self.x, self.v, self.s, self.dv, self.a = (np.empty(n) for _ in range(5))
        self.tmp, self.tmp2 = np.empty(n), np.empty(n)
        self.targets: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray, Param]]] = {
            p: [] for p in scheduled}
        self.group_sizes = sizes.tolist()  # vehicles of each law group (group g: slots gstart[g]:gstart[g + 1])
        self._specs: list[tuple] = []  # per group: _compile_law's arguments
        layout: list[tuple | None] = []
        vcls = tb.vclass.ravel()
        for g in range(len(keys)):
            key = key_of_rank[g]
            sl = slice(int(gstart[g]), int(gstart[g + 1]))
            mem_cls = vcls[order[sl]]  # class of each member, in slot order
            c0 = int(mem_cls[0])
            mod = tb.reps[c0].model  # the model of the group's first vehicle
            if (mem_cls == c0).all():  # one class (np.unique's [c0] and all-zero inverse, without the sort)
                ucls, which, size = [c0], None, sl.stop - sl.start
            else:
                ucls, which = np.unique(mem_cls, return_inverse=True)
                ucls = ucls.tolist()
            state = {"s": self.s[sl], "dv": self.dv[sl], "v": self.v[sl]}
            static, dynamic = {}, {}
            for p in mod.params:
                vals = np.array([tb.reps[c].params[p.name] for c in ucls], dtype=float)
                vals = vals.repeat(size) if which is None else vals[which]
                if p.name in key[2]:
                    buf = vals.copy()
                    dynamic[p.name] = buf
                    self.targets[p.name].append((buf, order[sl], vals, p))
                else:
                    static[p.name] = vals
            self._specs.append((mod, state, static, dynamic, self.a[sl]))
            # the key _compile_law builds the group's program by, and its size; only for one-class groups
            layout.append(None if which is not None else (program_key(mod, state, static, dynamic, uniform=True), size))
        #: The batch's law layout (None unless every group is one class): equal keys mean equal law programs,
        #: hence equal generated kernel sources (:func:`stabtools.sim.kernel.prepare_laws` keeps those by it).
        self.layout_key = None if any(k is None for k in layout) else tuple(layout)
        self._programs: list[_Program] | None = None
        if self.layout_key is None or self.layout_key not in _COMPILED_LAYOUTS:
            self.programs  # noqa: B018 - compiled now: a law that cannot be compiled fails here, as always
            if self.layout_key is not None:
                if len(_COMPILED_LAYOUTS) >= 1024:
                    _COMPILED_LAYOUTS.pop(next(iter(_COMPILED_LAYOUTS)))
                _COMPILED_LAYOUTS[self.layout_key] = True

    @property
    def programs(self) -> list[_Program]:
        """The compiled law program of each group (:func:`_compile_law`), built on first use for a layout this
        process has compiled before (a run of the compiled kernels whose sources are known never needs them)."""
        if self._programs is None:
            with np.errstate(all="ignore"):
                self._programs = [_compile_law(*spec) for spec in self._specs]
        return self._programs

    def dynamic_buffers(self) -> list[np.ndarray]:
        """The scheduled-parameter buffers, group by group in parameter order (``LawSource.dynamic``'s order).

        Returns
        -------
        list of ndarray
        """
        return [buf for spec in self._specs for buf in spec[3].values()]

    # ---------------------------------------------------------------------------------------------
    def _apply_schedules(self, t, step, keys):
        shape = (self.nb, self.m)
        for j, sched in enumerate(self.schedules):
            key = sched._key(t, step)
            if step > 0 and key == keys[j]:
                continue
            keys[j] = key
            for buf, bm_idx, base, prm in self.targets[sched.param]:
                base_bm = np.zeros(self.nb * self.m)
                base_bm[bm_idx] = base
                vals = np.asarray(sched._values(t, key, shape, base_bm.reshape(shape), self.seed),
                                  dtype=float)
                sel = vals.reshape(-1)[bm_idx]
                prm.check(sel, f"schedule '{sched.param}' at t = {t:g} s")
                buf[:] = sel

    def _bm(self, flat):
        return flat[self.inv].reshape(self.nb, self.m)

    def run(self, x0, v0, *, dt, n_steps, scheme, v_max, accel_bounds, k_rec, k_stat, warmup, window,
            dt_bound, record_dtype=np.float64, loop=None, engine="numpy", engine_note="", energy=None,
            record_to=None):
        """Run the time loop (``loop(self, st)``; default: the numpy loop) and assemble the result."""
        st = self.prepare(x0, v0, dt=dt, n_steps=n_steps, scheme=scheme, v_max=v_max,
                          accel_bounds=accel_bounds, k_rec=k_rec, k_stat=k_stat, warmup=warmup, window=window,
                          record_dtype=record_dtype, energy=energy, record_to=record_to)
        (loop or _numpy_loop)(self, st)
        return self.assemble(st, dt_bound=dt_bound, engine=engine, engine_note=engine_note)

    def prepare(self, x0, v0, *, dt, n_steps, scheme, v_max, accel_bounds, k_rec, k_stat, warmup, window,
                record_dtype=np.float64, energy=None, record_to=None):
        """Initial state in the flat layout and every output buffer of a run (shared by both engines)."""
        nb, m, n = self.nb, self.m, self.n
        x, v = self.x, self.v
        x[:] = x0.ravel()[self.order]
        v[:] = v0.ravel()[self.order]
        if not (np.isfinite(x).all() and np.isfinite(v).all()):
            raise SimulationError("non-finite initial state")
        if v.min() < 0 or v.max() > v_max:  # finite here: the same test as np.any((v < 0) | (v > v_max))
            raise ParameterError(f"The initial speeds must lie in [0, v_max = {v_max:g}] m/s.")
        st = SimpleNamespace()
        st.dt, st.n_steps, st.scheme, st.v_max, st.accel_bounds = dt, n_steps, scheme, v_max, accel_bounds
        st.k_rec, st.k_stat, st.warmup, st.window = k_rec, k_stat, warmup, window
        thr = self.thresholds
        # TTC candidates: s + T_max·dv < 0 (a superset of TTC < T_max, refined exactly in _count_ttc)
        st.t_sel = float(thr[-1]) * (1 + 1e-9)
        st.hist = np.zeros((nb, thr.size + 1), dtype=np.int64)
        st.hist_f = np.zeros((nb, thr.size + 1), dtype=np.int64)
        st.min_gap = np.full(n, np.inf)
        st.vsum = np.zeros(n)
        st.speed_clamped = np.zeros(nb, dtype=np.int64)
        st.accel_clamped = np.zeros(nb, dtype=np.int64)
        st.n_warm = max(0, math.ceil(warmup / dt - 1e-9))
        st.n_m0 = max(0, math.ceil(window[0] / dt - 1e-9))
        st.n_m1 = min(n_steps, math.floor(window[1] / dt + 1e-9))
        st.n_rec = 0 if k_rec is None else n_steps // k_rec + 1
        # recorded samples only: memory O(batch × m × n_rec), never O(steps); streamed: O(batch × m × chunk)
        st.recorder = _Recorder(nb, m, st.n_rec, k_rec, record_dtype, record_to)
        st.n_st = 0 if k_stat is None else n_steps // k_stat + 1
        st.sstd = np.full((nb, st.n_st), np.nan)
        st.samp = np.full((nb, st.n_st), np.nan)
        st.dead = np.zeros(n, dtype=bool)
        st.dead_scen = np.zeros(nb, dtype=bool)
        st.death_step = np.full(nb, n_steps + 1)
        st.frozen = np.zeros((3, nb, m))  # x, v, s of each collided scenario at its collision, ring order
        # parking state of a collided scenario (equal gaps, standstill), all scenarios at once
        free = self.free / m
        park = np.zeros((nb, m))
        park[:, :-1] = np.cumsum((free[:, None] + self.lengths[:, :-1])[:, ::-1], axis=1)[:, ::-1]
        st.park = park
        # energy accounting (sim.energy): per flat slot, steps n_m0 <= n < n_m1 (the measurement window)
        st.energy = energy
        st.e_total = np.zeros(n if energy is not None else 0)
        st.e_dist = np.zeros(n if energy is not None else 0)
        return st

    def assemble(self, st, *, dt_bound, engine="numpy", engine_note=""):
        """The :class:`SimulationResult` of a finished run (shared by both engines)."""
        nb, m = self.nb, self.m
        dt, n_steps, thr = st.dt, st.n_steps, self.thresholds
        death_step, dead_scen = st.death_step, st.dead_scen
        # integer counts: np.maximum(., 0) is np.clip(., 0, None)
        counted = np.maximum(np.minimum(death_step, n_steps + 1) - st.n_warm, 0)
        win = np.maximum(np.minimum(death_step - 1, st.n_m1) - st.n_m0 + 1, 0)
        vs = np.bincount(self.scen, weights=st.vsum, minlength=nb)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean_speed = np.where(win > 0, vs / (np.maximum(win, 1) * m), np.nan)
        mg = np.full(nb, np.inf)
        np.minimum.at(mg, self.scen, st.min_gap)
        fx, fv = self._bm(self.x), self._bm(self.v)
        dead = np.flatnonzero(dead_scen).tolist()
        if dead:
            fx[dead_scen], fv[dead_scen] = st.frozen[0][dead_scen], st.frozen[1][dead_scen]
            mg[dead_scen] = np.minimum(mg[dead_scen], st.frozen[2][dead_scen].min(axis=1))
        coll_time = np.full(nb, np.nan)
        collisions = []
        for b in sorted(dead, key=lambda b: (int(death_step[b]), b)):
            t = int(death_step[b]) * dt
            coll_time[b] = t
            sb = st.frozen[2][b]
            collisions.extend(Collision(b, float(t), int(i), int((i - 1) % m), float(sb[i]))
                              for i in np.flatnonzero(sb <= 0))
        k_thr = thr.size
        stats = SimulationStats(
            ttc_thresholds=thr.copy(),
            ttc_below=np.cumsum(st.hist, axis=1)[:, :k_thr],
            samples=counted * m,
            ttc_below_followers=np.cumsum(st.hist_f, axis=1)[:, :k_thr],
            samples_followers=counted * self.n_followers,
            min_gap=mg,
            times=np.arange(st.n_st) * (st.k_stat or 0) * dt,
            speed_std=st.sstd,
            amplitude_max=st.samp,
            mean_speed=mean_speed,
            window_samples=win,
            measure_window=st.window,
            speed_clamped=st.speed_clamped,
            accel_clamped=st.accel_clamped,
        )
        rec = st.recorder.finish() if st.k_rec is not None else None
        times = None if st.k_rec is None else np.arange(st.n_rec) * st.k_rec * dt
        return SimulationResult(
            rings=self.rings, dt=dt, duration=n_steps * dt, n_steps=n_steps, scheme=st.scheme, v_max=st.v_max,
            accel_bounds=st.accel_bounds, warmup=st.warmup, seed=self.seed, times=times,
            position=None if rec is None else rec[0], speed=None if rec is None else rec[1],
            gap=None if rec is None else rec[2], acceleration=None if rec is None else rec[3],
            final_position=fx, final_speed=fv, collided=dead_scen.copy(), collision_time=coll_time,
            collisions=tuple(collisions), stats=stats, dt_bound=dt_bound, engine=engine, engine_note=engine_note,
            energy=self._energy_result(st),
        )

    def _energy_result(self, st):
        """The :class:`~stabtools.sim.energy.EnergyResult` of a run (arrays ``(batch, m)``), or None."""
        if st.energy is None:
            return None
        # steps accumulated per scenario: n_m0 <= n < n_m1, and n < death step (the collision state is not)
        steps = np.clip(np.minimum(st.death_step, st.n_m1) - st.n_m0, 0, None)
        time = np.repeat((steps * st.dt)[:, None], self.m, axis=1).astype(float)
        mdl = st.energy
        return EnergyResult(mdl.name, mdl.quantity, mdl.unit, self._bm(st.e_total), self._bm(st.e_dist), time)

    # -- rare paths ---------------------------------------------------------------------------------
    def _nonfinite(self, arr, what, step, t):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            slot = bad[0]
            b, i = divmod(int(self.order[slot]), self.m)
            raise SimulationError(f"non-finite {what} in scenario {b} at step {step} (t = {t:g} s), "
                                  f"vehicle {i}: "
                                  f"{arr[slot]!r}")

    def _count_ttc(self, idx, hist, hist_f):
        ttc = self.s[idx] / -self.dv[idx]
        j = np.searchsorted(self.thresholds, ttc, side="right")  # TTC < thr_k  <=>  k >= j
        keep = j < self.thresholds.size
        idx, j = idx[keep], j[keep]
        sc = self.scen[idx]
        np.add.at(hist, (sc, j), 1)
        f = self.follower[idx]
        np.add.at(hist_f, (sc[f], j[f]), 1)

    def _freeze(self, b, step, st):
        m = self.m
        sl = self.inv[b * m:(b + 1) * m]  # flat slots of scenario b in ring order
        st.frozen[0, b], st.frozen[1, b], st.frozen[2, b] = self.x[sl], self.v[sl], self.s[sl]
        st.death_step[b] = step
        st.dead[sl] = True
        st.dead_scen[b] = True
        # Park the frozen scenario on a harmless state (equal gaps, standstill) so it triggers no further
        # collision or TTC checks; its reported state is the frozen copy.
        self.x[sl] = st.park[b]
        self.v[sl] = 0.0


def _numpy_loop(eng: _Engine, st) -> None:
    """The reference time loop: one short list of in-place numpy ufunc calls per step."""
    nb = eng.nb
    x, v, s, dv, a, tmp, tmp2 = eng.x, eng.v, eng.s, eng.dv, eng.a, eng.tmp, eng.tmp2
    lead, offset, scen = eng.lead, eng.offset, eng.scen
    dt, n_steps, v_max, k_stat, k_rec = st.dt, st.n_steps, st.v_max, st.k_stat, st.k_rec
    n_warm, n_m0, n_m1 = st.n_warm, st.n_m0, st.n_m1
    hist, hist_f, min_gap, vsum = st.hist, st.hist_f, st.min_gap, st.vsum
    speed_clamped, accel_clamped, sstd, samp, rec = st.speed_clamped, st.accel_clamped, st.sstd, st.samp, st.recorder
    dead, dead_scen = st.dead, st.dead_scen
    t_sel = np.array(st.t_sel)
    dtv = np.array(dt)  # 0-d arrays: cheaper than Python floats in ufunc calls, same values
    half_dtv = np.array(0.5 * dt)
    keys = [None] * len(eng.schedules)
    a_lo, a_hi = st.accel_bounds if st.accel_bounds is not None else (None, None)
    euler = st.scheme == "euler"
    programs = eng.programs
    any_dead = False
    e_model, e_total, e_dist = st.energy, st.e_total, st.e_dist
    e_rate = None if e_model is None else e_model.rate
    n_e0, n_e1 = n_m0, n_m1  # energy steps: n_e0 <= step < n_e1

    with np.errstate(all="ignore"):
        for step in range(n_steps + 1):
            t = step * dt
            # gaps s_i = x_{i-1} - x_i - l_{i-1} (+ L for vehicle 0) and relative speeds
            x.take(lead, out=s)
            np.subtract(s, x, out=s)
            np.add(s, offset, out=s)
            smin = s.min()
            if not smin > 0:
                if math.isnan(smin):
                    eng._nonfinite(s, "gap", step, t)
                for b in np.unique(scen[s <= 0]):
                    any_dead = True
                    eng._freeze(int(b), step, st)
                dtv = np.where(dead, 0.0, dt)  # frozen scenarios do not move
                half_dtv = 0.5 * dtv
                x.take(lead, out=s)
                np.subtract(s, x, out=s)
                np.add(s, offset, out=s)
            np.minimum(min_gap, s, out=min_gap)
            v.take(lead, out=dv)
            np.subtract(dv, v, out=dv)
            if step >= n_warm:
                np.multiply(dv, t_sel, out=tmp)
                np.add(tmp, s, out=tmp)
                if tmp.min() < 0:
                    eng._count_ttc(np.flatnonzero(tmp < 0), hist, hist_f)
            if n_m0 <= step <= n_m1:
                np.add(vsum, v, out=vsum)
            # accelerations
            if eng.schedules:
                eng._apply_schedules(t, step, keys)
            for prog in programs:
                prog.run()
            if any_dead:
                np.copyto(a, 0.0, where=dead)
            if a_lo is not None:
                if not (a.min() >= a_lo and a.max() <= a_hi):
                    eng._nonfinite(a, "acceleration", step, t)
                    bad = (a < a_lo) | (a > a_hi)
                    accel_clamped += np.bincount(scen[bad], minlength=nb)
                    np.clip(a, a_lo, a_hi, out=a)
            # outputs
            if k_stat is not None and step % k_stat == 0:
                vb = eng._bm(v)
                dev = vb - vb.mean(axis=1, keepdims=True)
                j = step // k_stat
                sstd[:, j] = np.sqrt(np.mean(dev * dev, axis=1))
                samp[:, j] = np.abs(dev).max(axis=1)
                sstd[dead_scen, j] = np.nan
                samp[dead_scen, j] = np.nan
            if k_rec is not None and step % k_rec == 0:
                j = rec.row(step // k_rec)
                for arr, src in zip(rec.bufs, (x, v, s, a), strict=True):
                    arr[:, j] = eng._bm(src)
                if any_dead:  # frozen scenarios repeat their collision state (vectorised over them)
                    for q in range(3):
                        rec.bufs[q][dead_scen, j] = st.frozen[q][dead_scen]
                    rec.bufs[3][dead_scen, j] = 0.0
            if step == n_steps:
                break
            # energy and fuel of the step [t, t + dt] from the speed and acceleration the update uses
            if e_rate is not None and n_e0 <= step < n_e1:
                rate = e_rate(v, a)
                np.multiply(rate, dt, out=rate)
                np.multiply(v, dt, out=tmp)
                if any_dead:
                    np.copyto(rate, 0.0, where=dead)
                    np.copyto(tmp, 0.0, where=dead)
                np.add(e_total, rate, out=e_total)
                np.add(e_dist, tmp, out=e_dist)
            # update
            if euler:
                np.multiply(v, dtv, out=tmp)
                np.add(x, tmp, out=x)
                np.multiply(a, dtv, out=tmp)
                np.add(v, tmp, out=v)
                newv = v
            else:
                np.multiply(a, dtv, out=tmp2)
                np.add(tmp2, v, out=tmp2)
                newv = tmp2
            lo, hi = newv.min(), newv.max()
            if not (lo >= 0 and hi <= v_max):
                eng._nonfinite(newv, "speed", step, t)
                bad = (newv < 0) | (newv > v_max)
                speed_clamped += np.bincount(scen[bad], minlength=nb)
                np.clip(newv, 0.0, v_max, out=newv)
            if not euler:
                np.add(v, tmp2, out=tmp)
                np.multiply(tmp, half_dtv, out=tmp)
                np.add(x, tmp, out=x)
                np.copyto(v, tmp2)
