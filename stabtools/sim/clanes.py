"""The lane section of the C ring kernel (:mod:`stabtools.sim.ctemplate`): runs of :data:`LANES` rings of one law
layout side by side in vector lanes.

In the kernel of a batch (:attr:`stabtools.sim.codegen.LawSource.lanes`), consecutive live rings whose vehicles
have the same law group at every ring position are gathered :data:`LANES` at a time, ring ``k`` of a chunk in lane
``k`` of each vehicle's row; each step is a pass of two vector loops (the laws with the gaps, min gaps, speed sums
and gap/TTC flags, one loop per law group; then the clamps and the update), the state double-buffered, and the
rare work of a ring (collisions, TTC histogram, clamp counts, errors, recording, energy) runs after the pass with
the ring loop's operations on the same values; the speed statistics of all lanes are numpy's pairwise sums lane
by lane.  Every result is bit-identical to the ring loop's and the numpy engine's (``tests/test_clanes.py``).

May import: ``stabtools.sim.codegen`` (layer ``sim``).
"""

from __future__ import annotations

import textwrap

from stabtools.sim.codegen import LawSource

__all__ = ["LANES", "lane_helpers", "lane_section"]

#: The lane section of ``stk_run`` (:func:`lane_section`): runs of ``{LR}`` live rings whose vehicles have the same law
#: group at every ring position, side by side, one vector lane per ring.
_LANES = r"""/* Lanes: {LR} rings with the same law group at every ring position run side by side, ring k of a chunk in
   lane k of each vehicle's row (the ring's values {LR} apart), so each vehicle's work is one vector loop over the
   rings.  A step is a pass in two halves: the laws of each law group's rows (one loop per group) into AR, with
   the min gaps, speed sums and the gap and TTC flags, then one branch-free loop for the clamps, the update and
   the speed flags (a flag of rare work per ring).  The
   state, min gaps and speed sums are double-buffered (the pass reads A and writes B), so a ring that must not
   move at a step (a collision, a non-finite gap or acceleration) keeps its A values; its rare work (freeze and
   park, TTC histogram, clamp counts, recording, energy, non-finite reporting) runs after the pass from A, the
   same operations on the same values as the ring loop below, and the speed statistics of all lanes at once in
   numpy's pairwise order.  Rings left over (fewer than {LR} alike, or frozen already) run in the ring loop. */
if (nb >= {LR} && v_max < INFINITY) { /* an infinite v_max: the ring loop (the flag below needs a finite one) */
    const int64_t mL = m * {LR};
    /* the chunk's rows on a 64-byte boundary (every row, 8 x {LR} bytes, then starts a cache line: no vector load
       splits one, whatever malloc returns) */
    void *lraw = malloc(sizeof(double) * (size_t)(({NBUF}) * mL) + 64);
    double *lbuf = lraw == NULL ? NULL : (double *)(((uintptr_t)lraw + 63) & ~(uintptr_t)63);
    int64_t *lidx = malloc(sizeof(int64_t) * (size_t)({NG} * m)), lcnt[{NG}];
    laned = calloc((size_t)nb, 1);
    if (lbuf == NULL || lidx == NULL || laned == NULL) {
        free(lraw);
        free(lidx);
        free(laned);
        free(scratch);
        free(gidx);
        err[0] = -1;
        return;
    }
    double *XA = lbuf, *VA = lbuf + mL, *XB = lbuf + 2 * mL, *VB = lbuf + 3 * mL, *MGA = lbuf + 4 * mL;
    double *MGB = lbuf + 5 * mL, *VSA = lbuf + 6 * mL, *VSB = lbuf + 7 * mL;
    double *restrict OFF = lbuf + 8 * mL, *restrict AR = lbuf + 9 * mL;
    double *restrict D2 = lbuf + 10 * mL; /* squared deviations of the speed statistics */
    double *restrict PL = lbuf + 11 * mL, *restrict DL = lbuf + {DL0} * mL;
    (void)PL; (void)DL;
    const int64_t pofs[{NPA}] = {{POFS}}, dofs[{NDA}] = {{DOFS}};
    const double lo = has_ab ? a_lo : -INFINITY, hi = has_ab ? a_hi : INFINITY; /* ±inf: the identity */
    const double v_ok = v_max < DBL_MAX ? v_max : DBL_MAX; /* a speed in [0, v_ok] is finite and not clamped */
    (void)pofs; (void)dofs;
    int64_t rb[{LR}];
    int64_t nr = 0;
    for (int64_t b = 0; b < nb; b++) {
        if (dead_scen[b])
            continue;
        if (nr > 0 && memcmp(grp + b * m, grp + rb[0] * m, sizeof(int64_t) * (size_t)m) != 0)
            nr = 0; /* another layout: the rings gathered so far run in the ring loop */
        rb[nr++] = b;
        if (nr < {LR})
            continue;
        nr = 0;
        /* gather the chunk */
        for (int64_t i = 0; i < m; i++)
            for (int64_t k = 0; k < {LR}; k++) {
                const int64_t q = rb[k] * m + i, l = i * {LR} + k;
                XA[l] = X[q];
                VA[l] = V[q];
                OFF[l] = off[q];
                MGA[l] = min_gap[q];
                VSA[l] = vsum[q];
                for (int64_t j = 0; j < {NP}; j++)
                    PL[j * mL + l] = P[pofs[j] + q];
                for (int64_t j = 0; j < {ND}; j++)
                    DL[j * mL + l] = D[dofs[j] + q];
            }
        /* the vehicle rows of each law group (the layout every ring of the chunk shares) */
        const int64_t *lg = grp + rb[0] * m;
        for (int64_t g = 0; g < {NG}; g++)
            lcnt[g] = 0;
        for (int64_t i = 0; i < m; i++)
            lidx[lg[i] * m + lcnt[lg[i]]++] = i;
        uint8_t ret[{LR}]; /* lanes whose ring collided (its results written out then) */
        int64_t n_ret = 0;
        for (int64_t k = 0; k < {LR}; k++)
            ret[k] = 0;
        step_clock clk = clock_at(step0, k_stat, k_rec);
        for (int64_t step = step0; step < step1; step++) {
            if (err[0] != 0 && step > err[1])
                break;
            const step_flags f = tick(&clk, step, n_warm, n_m0, n_m1, k_stat, k_rec, j0, n_steps, e_kind);
            const int warm = f.warm, in_win = f.in_win, do_stat = f.do_stat, do_rec = f.do_rec, last = f.last;
            const int do_e = f.do_e;
            const int64_t js = f.js, jr = f.jr;
            int64_t rare[{LR}];
            for (int64_t k = 0; k < {LR}; k++)
                rare[k] = 0;
            /* the pass: gaps, min gaps, speed sums and the laws, then clamps and the update (that half in one copy
               per integrator and bounds: a select of two updates or a clamp by ±inf costs the vector loop more
               than the copy), both flagging rare work */
{PASS}
            double lstd[{LR}], lamp[{LR}]; /* the speed statistics of every lane (speed_stats, lane by lane) */
            if (do_stat)
                speed_stats_lanes(VA, m, D2, lstd, lamp);
            /* per ring, from A (the same operations as the ring loop below, on the same values): collisions and
               non-finite gaps, the TTC histogram, the acceleration clamps and their errors, the speed statistics,
               the recording, energy, the speed clamps and non-finite speeds */
            /* most steps leave nothing to do for any ring of the chunk: no flag, no retired lane, no
               statistics, recording or energy */
            int64_t busy = n_ret > 0 || do_stat || do_rec || do_e;
            for (int64_t k = 0; k < {LR}; k++)
                busy |= rare[k];
            if (busy) {
                for (int64_t k = 0; k < {LR}; k++) {
                    const int64_t bk = rb[k], bq = bk * m;
                    int bad = 0;
                    if (!ret[k] && rare[k]) {
                        int64_t n_hit = 0;
                        int nan = 0;
                        for (int64_t i = 0; i < m; i++) {
                            const int64_t ip = i == 0 ? m - 1 : i - 1;
                            s[i] = (XA[ip * {LR} + k] - XA[i * {LR} + k]) + OFF[i * {LR} + k];
                            dv[i] = VA[ip * {LR} + k] - VA[i * {LR} + k];
                            n_hit += !(s[i] > 0.0);
                            nan |= s[i] != s[i];
                        }
                        if (n_hit > 0 && nan) {
                            for (int64_t i = 0; i < m; i++)
                                if (!finite_(s[i]))
                                    note(err, errval, step, 1, slot[bq + i], s[i]);
                            for (int64_t i = 0; i < m; i++) {
                                const int64_t l = i * {LR} + k;
                                XB[l] = XA[l];
                                VB[l] = VA[l];
                                MGB[l] = MGA[l];
                                VSB[l] = VSA[l];
                            }
                            continue;
                        }
                        if (n_hit > 0) {
                            /* collision: freeze the scenario and park it; the lane is retired */
                            for (int64_t i = 0; i < m; i++) {
                                const int64_t l = i * {LR} + k;
                                frozen[(0 * nb + bk) * m + i] = XA[l];
                                frozen[(1 * nb + bk) * m + i] = VA[l];
                                frozen[(2 * nb + bk) * m + i] = s[i];
                                X[bq + i] = park[bq + i];
                                V[bq + i] = 0.0;
                                min_gap[bq + i] = MGA[l];
                                vsum[bq + i] = VSA[l];
                            }
                            death_step[bk] = step;
                            dead_scen[bk] = 1;
                            ret[k] = 1;
                            n_ret++;
                        }
                    }
                    if (ret[k]) {
                        dead_step(bk, m, nb, ab_dead, do_stat, js, do_rec, jr, accel_clamped, sstd, samp, scols, frozen,
                                  rec_x, rec_v, rec_s, rec_a, (int)rec32, rrows);
                        continue;
                    }
                    if (rare[k]) {
                        if (warm)
                            ttc_hist(s, dv, m, t_sel, thr, n_thr, hist + bk * hcols, hist_f + bk * hcols, fol + bq);
                        if (has_ab) {
                            for (int64_t i = 0; i < m; i++) {
                                const double ak = AR[i * {LR} + k];
                                if (ak < a_lo) {
                                    if (ak == -INFINITY) {
                                        note(err, errval, step, 2, slot[bq + i], ak);
                                        bad = 1;
                                    }
                                    accel_clamped[bk] += 1;
                                } else if (ak > a_hi) {
                                    if (ak == INFINITY) {
                                        note(err, errval, step, 2, slot[bq + i], ak);
                                        bad = 1;
                                    }
                                    accel_clamped[bk] += 1;
                                } else if (ak != ak) {
                                    note(err, errval, step, 2, slot[bq + i], ak);
                                    bad = 1;
                                }
                            }
                            if (bad) {
                                for (int64_t i = 0; i < m; i++) {
                                    XB[i * {LR} + k] = XA[i * {LR} + k];
                                    VB[i * {LR} + k] = VA[i * {LR} + k];
                                }
                                continue;
                            }
                        }
                    }
                    if (do_stat) {
                        sstd[bk * scols + js] = lstd[k];
                        samp[bk * scols + js] = lamp[k];
                    }
                    if (do_rec) {
                        const int64_t r = (bk * rrows + jr) * m;
                        for (int64_t i = 0; i < m; i++) {
                            const int64_t ip = i == 0 ? m - 1 : i - 1, l = i * {LR} + k;
                            const double ak = AR[l];
                            put(rec_x, rec32, r + i, XA[l]);
                            put(rec_v, rec32, r + i, VA[l]);
                            put(rec_s, rec32, r + i, (XA[ip * {LR} + k] - XA[l]) + OFF[l]);
                            put(rec_a, rec32, r + i, ak < lo ? lo : (ak > hi ? hi : ak));
                        }
                    }
                    if (last)
                        continue;
                    if (do_e) {
                        for (int64_t i = 0; i < m; i++) {
                            const int64_t q = bq + i, l = i * {LR} + k;
                            const double vk = VA[l], ak = AR[l];
                            const double ac = ak < lo ? lo : (ak > hi ? hi : ak);
                            const double rt = e_kind == 1 ? rate_cpfm(vk, ac, ec) : rate_cpem(vk, ac, ec);
                            e_total[q] = e_total[q] + rt * dt;
                            e_dist[q] = e_dist[q] + vk * dt;
                        }
                    }
                    if (rare[k]) {
                        int64_t n_cl = 0;
                        for (int64_t i = 0; i < m; i++) {
                            const int64_t l = i * {LR} + k;
                            const double ak = AR[l];
                            const double w = VA[l] + (ak < lo ? lo : (ak > hi ? hi : ak)) * dt;
                            n_cl += (w < 0.0) | (w > v_max);
                            if (!finite_(w))
                                note(err, errval, step, 3, slot[bq + i], w);
                        }
                        speed_clamped[bk] += n_cl;
                    }
                }
            }
            double *tmp = MGA;
            MGA = MGB;
            MGB = tmp;
            if (in_win) {
                tmp = VSA;
                VSA = VSB;
                VSB = tmp;
            }
            if (!last) {
                tmp = XA;
                XA = XB;
                XB = tmp;
                tmp = VA;
                VA = VB;
                VB = tmp;
            }
        }
        /* scatter the chunk's rings that did not collide */
        for (int64_t k = 0; k < {LR}; k++) {
            laned[rb[k]] = 1;
            if (ret[k])
                continue;
            for (int64_t i = 0; i < m; i++) {
                const int64_t q = rb[k] * m + i, l = i * {LR} + k;
                X[q] = XA[l];
                V[q] = VA[l];
                min_gap[q] = MGA[l];
                vsum[q] = VSA[l];
            }
        }
    }
    free(lraw);
    free(lidx);
}
"""
#: The first half of the pass, one per law group ``{G}``: the gaps, min gaps, speed sums, gap and TTC flags and the
#: law of each of the group's vehicle rows (listed once per chunk in ``lidx``; the law into ``AR``), the rows of one
#: law in one loop without a branch between them (the rows are independent: each reads the state A and writes its
#: own rows of B and AR).
_LANE_LAWS = r"""for (int64_t gi = 0; gi < lcnt[{G}]; gi++) {
    const int64_t i = lidx[{G} * m + gi];
    const int64_t ip = i == 0 ? m - 1 : i - 1;
    const double *restrict xa = XA + i * {LR}, *restrict xp = XA + ip * {LR};
    const double *restrict va = VA + i * {LR}, *restrict vp = VA + ip * {LR};
    const double *restrict of = OFF + i * {LR}, *restrict mga = MGA + i * {LR};
    const double *restrict vsa = VSA + i * {LR};
    double *restrict ar = AR + i * {LR}, *restrict mgb = MGB + i * {LR}, *restrict vsb = VSB + i * {LR};
{CASES}
}
"""

#: One law group's lane loop: vehicle ``i`` of every ring of the chunk (lane ``k``).
_LANE_LOOP = r"""{HEAD}_Pragma("GCC ivdep")
for (int64_t k = 0; k < {LR}; k++) {
    const double xk = xa[k], vk = va[k];
    const double sk = (xp[k] - xk) + of[k];
    const double dk = vp[k] - vk;
    (void)sk; (void)dk; (void)vk;
    /* min gap, speed sum and the flag of a TTC candidate or a gap <= 0 (or NaN) here, where the loop waits on
       the law's division anyway */
    const double mgk = mga[k];
    mgb[k] = sk < mgk ? sk : mgk;
    vsb[k] = vsa[k] + vk; /* the window's speed sum: kept only at a step in the window (the buffers swap) */
    rare[k] |= (dk * t_sel + sk < 0.0) | !(sk > 0.0);
{BODY}
    ar[k] = acc;
}
"""

#: The second half of the pass, the same for every law (one copy per integrator and bounds: ``{CLAMP}``,
#: ``{XN}``, ``{RARE_AB}``): clamps, the update and the speed's flag of rare work of every vehicle row, a loop
#: without branches whose flags stay in registers.
_LANE_UPDATE = r"""for (int64_t i = 0; i < m; i++) {
    const double *restrict xa = XA + i * {LR}, *restrict va = VA + i * {LR}, *restrict ar = AR + i * {LR};
    double *restrict xb = XB + i * {LR}, *restrict vb = VB + i * {LR};
    _Pragma("GCC ivdep")
    for (int64_t k = 0; k < {LR}; k++) {
        const double xk = xa[k], vk = va[k];
        const double acc = ar[k];
        {CLAMP}
        /* Euler: w = v + a dt, x += v dt; trapezoidal: w = a dt + v (the same sum), x += (v + clip(w)) dt / 2 */
        const double w = vk + ac * dt;
        /* clip(w, 0, v_max) as w < 0 ? 0 : (w > v_max ? v_max : w), written as the min and max it is (NaN and -0
           included): one instruction each */
        const double wv = v_max < w ? v_max : w;
        const double wc = 0.0 > wv ? 0.0 : wv;
        {XN}
        xb[k] = xn;
        vb[k] = wc;
        /* a speed clamped or not finite (wc != w: with a finite v_max an infinite w is clamped), an acceleration
           clamped (or NaN): the work itself runs after the pass */
        rare[k] |= (wc != w){RARE_AB};
    }
}
"""

#: File-scope helpers of the lane section: numpy's pairwise summation (:c:func:`pairwise`) of ``{LR}`` rings at once,
#: each lane summed in exactly the scalar function's order.
_LANE_HELPERS = r"""/* pairwise() of {LR} rings side by side: a holds n rows of {LR} lanes, res[k] is pairwise() of
   lane k */
static void pairwise_lanes(const double *a, int64_t n, double *res)
{
    if (n < 8) {
        for (int64_t k = 0; k < {LR}; k++)
            res[k] = 0.0;
        for (int64_t i = 0; i < n; i++)
            for (int64_t k = 0; k < {LR}; k++)
                res[k] += a[i * {LR} + k];
        return;
    }
    if (n <= 128) {
        double r[8][{LR}];
        for (int64_t j = 0; j < 8; j++)
            for (int64_t k = 0; k < {LR}; k++)
                r[j][k] = a[j * {LR} + k];
        int64_t i = 8;
        const int64_t stop = n - (n % 8);
        for (; i < stop; i += 8)
            for (int64_t j = 0; j < 8; j++)
                for (int64_t k = 0; k < {LR}; k++)
                    r[j][k] += a[(i + j) * {LR} + k];
        for (int64_t k = 0; k < {LR}; k++)
            res[k] = ((r[0][k] + r[1][k]) + (r[2][k] + r[3][k])) + ((r[4][k] + r[5][k]) + (r[6][k] + r[7][k]));
        for (; i < n; i++)
            for (int64_t k = 0; k < {LR}; k++)
                res[k] += a[i * {LR} + k];
        return;
    }
    int64_t n2 = n / 2;
    n2 -= n2 % 8;
    double right[{LR}];
    pairwise_lanes(a, n2, res);
    pairwise_lanes(a + n2 * {LR}, n - n2, right);
    for (int64_t k = 0; k < {LR}; k++)
        res[k] = res[k] + right[k];
}

/* speed_stats() of {LR} rings side by side from their speed rows v (n rows of {LR}); d2: scratch rows */
static void speed_stats_lanes(const double *v, int64_t m, double *d2, double *std, double *amax)
{
    double mean[{LR}];
    pairwise_lanes(v, m, mean);
    for (int64_t k = 0; k < {LR}; k++) {
        mean[k] = (0.0 + mean[k]) / (double)m;
        amax[k] = 0.0;
    }
    for (int64_t i = 0; i < m; i++)
        for (int64_t k = 0; k < {LR}; k++) {
            const double dev = v[i * {LR} + k] - mean[k];
            d2[i * {LR} + k] = dev * dev;
            amax[k] = fabs(dev) > amax[k] ? fabs(dev) : amax[k];
        }
    pairwise_lanes(d2, m, std);
    for (int64_t k = 0; k < {LR}; k++)
        std[k] = sqrt((0.0 + std[k]) / (double)m);
}

"""

#: Rings side by side in one chunk of the lanes: 16 (four AVX2 vectors).  On the AVX2 development machine (256
#: mixed 40-vehicle rings, whole simulate calls, the two-loop pass) 8 lanes took 1.9x and 32 lanes 1.25x as long.
LANES = 16


def lane_section(laws: LawSource) -> str:
    """The lane section of ``stk_run``: :data:`_LANES` with its pass in two halves, the laws
    (:data:`_LANE_LAWS`: one :data:`_LANE_LOOP` per law group, a ``switch`` on the vehicle's group when there are
    several, each group's per-vehicle and scheduled constants read from the chunk's lane copies ``PL``, ``DL`` at
    the vehicle's row) and the rest (:data:`_LANE_UPDATE`, one copy per integrator and bounds).

    Parameters
    ----------
    laws : LawSource
        Generated law loops (``lang="c"``).

    Returns
    -------
    str
        The C block of ``stk_run`` before its ring loop (it sets ``laned``, the rings it ran).
    """
    n_p, n_d = len(laws.p_group), len(laws.d_group)
    heads = ["".join([*(f"const double *restrict par{j} = PL + {j} * mL + i * {LANES};\n"
                        for j, pg in enumerate(laws.p_group) if pg == g),
                      *(f"const double *restrict dyn{j} = DL + {j} * mL + i * {LANES};\n"
                        for j, dg in enumerate(laws.d_group) if dg == g)]) for g in range(len(laws.bodies))]

    loops = [_LANE_LOOP.replace("{HEAD}", head).replace("{BODY}", textwrap.indent(body.rstrip("\n"), " " * 4))
             for head, body in zip(heads, laws.bodies, strict=True)]
    laws_pass = "".join(_LANE_LAWS.replace("{G}", str(g)).replace("{CASES}", textwrap.indent(lp.rstrip("\n"), " " * 4))
                        for g, lp in enumerate(loops))

    def update(xn: str, bounds: bool) -> str:
        clamp = ("const double ac = acc < a_lo ? a_lo : (acc > a_hi ? a_hi : acc); /* [a_lo, a_hi] */" if bounds
                 else "const double ac = acc;")
        return (_LANE_UPDATE.replace("{XN}", xn).replace("{CLAMP}", clamp)
                .replace("{RARE_AB}", " | (ac != acc)" if bounds else ""))

    euler, trap = "const double xn = xk + vk * dt;", "const double xn = xk + (vk + wc) * half;"
    copies = (("euler && has_ab", euler, True), ("euler", euler, False), ("has_ab", trap, True), ("", trap, False))
    branches = []
    for j, (cond, xn, bounds) in enumerate(copies):
        opener = f"if ({cond})" if j == 0 else (f"}} else if ({cond})" if cond else "} else")
        branches.append(f"{opener} {{\n" + textwrap.indent(update(xn, bounds), " " * 4))
    passes = laws_pass + "".join(branches) + "}"
    return (_LANES.replace("{PASS}", textwrap.indent(passes, " " * 12))
            .replace("{POFS}", ", ".join(f"pof{j}" for j in range(n_p)) or "0")
            .replace("{DOFS}", ", ".join(f"dof{j}" for j in range(n_d)) or "0")
            .replace("{NPA}", str(max(1, n_p))).replace("{NDA}", str(max(1, n_d)))
            .replace("{NP}", str(n_p)).replace("{ND}", str(n_d))
            .replace("{NBUF}", str(11 + n_p + n_d)).replace("{DL0}", str(11 + n_p)).replace("{LR}", str(LANES)))


def lane_helpers() -> str:
    """The file-scope C helpers of the lane section (:data:`_LANE_HELPERS` for :data:`LANES` lanes).

    Returns
    -------
    str
        C definitions, placed before ``stk_run``.
    """
    return _LANE_HELPERS.replace("{LR}", str(LANES))
