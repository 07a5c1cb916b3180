"""The paper's qualitative claims re-examined with long-horizon evidence (issue 9, item 4).

§5.2.1 ("more oscillation as δ increases"), §5.3.1 ("more oscillation as δ1 increases", "fewer oscillations as
δ2 increases") and the use of λ2's magnitude as a measure of how strongly an attack destabilises (Figs 3–4)
are judged here by three measures of each attack setting, computed side by side:

* the ring's linear growth rate, the largest real part of the mixed ring's eigenvalues
  (:func:`stabtools.linear.ring.analyze_ring`);
* the collision time of a long simulation (default 3600 s) from the report's start;
* the speed spread after the transient: the RMS speed deviation across vehicles averaged over
  ``t ≥ warmup`` (and before the run's collision).

:func:`long_horizon_evidence` runs one batched, compiled simulation per attack class and returns
:class:`LongHorizonEvidence`; :func:`severity_rank` orders settings by how strongly they oscillate (an earlier
collision is stronger than a later one, any collision stronger than none, and among runs that did not collide
within the horizon, and so share the same window, a larger speed spread is stronger); :func:`kendall_tau`
measures whether two measures order the settings alike (:class:`RankAgreement`).  The sentences that state the
verdicts are in :mod:`stabtools.report.verdicts`.

Layer ``studies``; may import ``core``, ``linear`` and ``sim``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from stabtools.core.deprecation import renamed_keywords
from stabtools.core.errors import ParameterError
from stabtools.core.jsonio import finite_or_none, floats
from stabtools.linear.ring import Ring, analyze_ring
from stabtools.sim.api import InitialCondition, simulate
from stabtools.studies.paper_ring import DEFAULT_INITIAL, check_common

__all__ = ["LongHorizonEvidence", "RankAgreement", "compiled_engine", "kendall_tau", "long_horizon_evidence",
           "severity_rank"]

#: Default horizon of the long runs [s] (our choice; the paper states none).
LONG_DURATION = 3600.0
#: Default start of the post-transient window [s] (our choice).
LONG_WARMUP = 300.0


@dataclass(frozen=True)
class LongHorizonEvidence:
    """Growth rate, attacked-ACC λ2, collision time and post-transient speed spread of each attack setting.

    Attributes
    ----------
    labels : tuple of str
        One label per setting.
    kinds : tuple of str
        Attack class of each setting (``"type1"`` or ``"type2"``).
    gains : tuple of dict
        Attack gains of each setting (``delta`` [1/s]; ``delta1``, ``delta2`` [-]).
    growth_rate : ndarray (n,)
        Largest real part of the ring's eigenvalues (neutral mode removed) [1/s].
    attacked_lambda2 : ndarray (n,)
        λ2 of the attacked ACC at the ring equilibrium (λ̃2 for Type I, λ̂2 for Type II, eqs 3.7 and 4.5) [s²];
        NaN for a ring without an attacked ACC.
    collision_time : ndarray (n,)
        [s]; NaN: no collision within ``duration``.
    late_speed_std : ndarray (n,)
        Speed spread [m/s] averaged over ``warmup ≤ t < min(duration, collision_time)``; NaN if that window
        is empty.
    duration, warmup, dt : float
        Horizon, start of the post-transient window and time step [s].
    scheme, engine : str
        Integration scheme and the engine that ran (``"c"`` or ``"numba"``: a compiled kernel).
    """

    labels: tuple[str, ...]
    kinds: tuple[str, ...]
    gains: tuple[dict, ...]
    growth_rate: np.ndarray
    attacked_lambda2: np.ndarray
    collision_time: np.ndarray
    late_speed_std: np.ndarray
    duration: float
    warmup: float
    dt: float
    scheme: str
    engine: str

    @property
    def collided(self) -> np.ndarray:
        """True where the setting collided within the horizon (bool array)."""
        return np.isfinite(self.collision_time)

    @renamed_keywords(kind="attack")
    def select(self, attack: str) -> np.ndarray:
        """Indices of the settings of attack class ``attack``.

        Parameters
        ----------
        attack : {"type1", "type2"}
            Attack class (``kind=`` before 0.2, deprecated).

        Returns
        -------
        ndarray of int
        """
        return np.array([i for i, k in enumerate(self.kinds) if k == attack], dtype=int)

    def severity(self) -> np.ndarray:
        """:func:`severity_rank` of every setting (higher: stronger oscillation).

        Returns
        -------
        ndarray (n,)
        """
        return severity_rank(self.collision_time, self.late_speed_std)

    def to_dict(self) -> dict:
        """Strict-JSON-ready dict (NaN as ``None``).

        Returns
        -------
        dict
            The settings, the four measures per setting and the run's horizon, window, step, scheme and engine.
        """
        return {
            "labels": list(self.labels), "kinds": list(self.kinds), "gains": [dict(g) for g in self.gains],
            "growth_rate": floats(self.growth_rate), "attacked_lambda2": floats(self.attacked_lambda2),
            "collision_time": floats(self.collision_time), "late_speed_std": floats(self.late_speed_std),
            "severity_rank": floats(self.severity()), "duration": self.duration, "warmup": self.warmup,
            "dt": self.dt, "scheme": self.scheme, "engine": self.engine,
        }


@dataclass(frozen=True)
class RankAgreement:
    """How two measures order the same settings (Kendall's τ-b with its pair counts).

    Attributes
    ----------
    tau : float
        Kendall's τ-b in [−1, 1] (1: the same order; NaN when no pair is ordered by both measures).
    concordant, discordant : int
        Pairs the two measures order the same way / the opposite way.
    ties : int
        Pairs tied in at least one measure.
    pairs : int
        Pairs of settings with both measures finite.
    """

    tau: float
    concordant: int
    discordant: int
    ties: int
    pairs: int

    @property
    def agrees(self) -> bool | None:
        """True when no pair is discordant and at least one is concordant; None when nothing is ordered."""
        if self.concordant + self.discordant == 0:
            return None
        return self.discordant == 0

    def to_dict(self) -> dict:
        """Strict-JSON-ready dict.

        Returns
        -------
        dict
            τ (``None`` if undefined), the pair counts and :attr:`agrees`.
        """
        return {"tau": finite_or_none(self.tau), "concordant": self.concordant, "discordant": self.discordant,
                "ties": self.ties, "pairs": self.pairs, "agrees": self.agrees}


def kendall_tau(a: Sequence[float], b: Sequence[float]) -> RankAgreement:
    """Kendall's τ-b of two measures of the same settings, with the concordant / discordant pair counts.

    Parameters
    ----------
    a, b : sequence of float
        Two measures (same length); a pair with a non-finite value in either is left out.

    Returns
    -------
    RankAgreement
        τ-b = (C − D)/√((C + D + T_a)(C + D + T_b)), where T_a (T_b) counts pairs tied only in ``a`` (``b``).

    Raises
    ------
    ParameterError
        If ``a`` and ``b`` differ in length.
    """
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise ParameterError(f"The 'b' parameter must have the shape of 'a' {x.shape}. Got {y.shape} instead.")
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    i, j = np.triu_indices(len(x), k=1)
    sa, sb = np.sign(x[i] - x[j]), np.sign(y[i] - y[j])
    conc = int(np.sum(sa * sb > 0))
    disc = int(np.sum(sa * sb < 0))
    only_a = int(np.sum((sa == 0) & (sb != 0)))
    only_b = int(np.sum((sb == 0) & (sa != 0)))
    ties = int(np.sum((sa == 0) | (sb == 0)))
    den = np.sqrt(float(conc + disc + only_b) * float(conc + disc + only_a))
    tau = (conc - disc) / den if den > 0 else float("nan")
    return RankAgreement(float(tau), conc, disc, ties, len(i))


def severity_rank(collision_time: Sequence[float], late_speed_std: Sequence[float]) -> np.ndarray:
    """Rank settings by how strongly they oscillate (higher: stronger), from long-run outcomes.

    Order: a collision is stronger than no collision; of two collisions the earlier is stronger; of two runs
    that did not collide (both measured over the same window, to the horizon) the larger post-transient speed
    spread is stronger.  Equal outcomes share a rank.

    Parameters
    ----------
    collision_time : sequence of float
        [s]; NaN: no collision within the horizon.
    late_speed_std : sequence of float
        Post-transient speed spread [m/s] (used only for runs that did not collide).

    Returns
    -------
    ndarray
        Dense ranks 0, 1, …; NaN for a run that neither collided nor has a finite speed spread.
    """
    t = np.asarray(collision_time, dtype=float)
    s = np.asarray(late_speed_std, dtype=float)
    keys = [(1, -float(ti)) if np.isfinite(ti) else ((0, float(si)) if np.isfinite(si) else None)
            for ti, si in zip(t, s, strict=True)]
    levels = sorted({k for k in keys if k is not None})
    return np.array([float(levels.index(k)) if k is not None else np.nan for k in keys])


def compiled_engine() -> str:
    """The engine long runs use by default: ``"c"`` where a C compiler works, else ``"numba"`` where numba is
    installed, else ``"numpy"``.

    Unlike ``engine="auto"``, a compiled kernel runs even for laws with transcendental operations (its C-library
    ``exp``/``tanh``/``pow`` may differ from numpy's in the last bit): over a 3600 s horizon of many settings the
    numpy engine would cost minutes.

    Returns
    -------
    str
        An engine name of :func:`~stabtools.sim.api.simulate`.
    """
    from stabtools.sim.ckernel import c_available
    from stabtools.sim.kernel import numba_available

    return "c" if c_available() else ("numba" if numba_available() else "numpy")


def _run(rings, engine: str | None, **kw):
    """:func:`simulate` on ``engine``; ``None``: :func:`compiled_engine`, and where that kernel cannot be built
    after all (e.g. the compiler fails on this law), the next of C, numba, numpy."""
    if engine is not None:
        return simulate(rings, engine=engine, **kw)
    order = ("c", "numba", "numpy")
    for name in order[order.index(compiled_engine()):-1]:
        try:
            return simulate(rings, engine=name, **kw)
        except ParameterError as exc:
            if not str(exc).startswith(f"engine='{name}' cannot run"):
                raise
    return simulate(rings, engine="numpy", **kw)


def long_horizon_evidence(
    settings: Sequence[tuple[str, str, Mapping[str, float], Ring]],
    *,
    duration: float = LONG_DURATION,
    warmup: float = LONG_WARMUP,
    dt: float = 0.1,
    scheme: str = "euler",
    initial: InitialCondition = DEFAULT_INITIAL,
    seed: int = 0,
    v_max: float = 30.0,
    engine: str | None = None,
    analyses: Sequence | None = None,
) -> LongHorizonEvidence:
    """Run every setting over a long horizon and measure it four ways (growth rate, λ2, collision, spread).

    Parameters
    ----------
    settings : sequence of (label, kind, gains, ring)
        One attack setting each: its label, attack class (``"type1"``/``"type2"``), gains and ring.  The
        settings of one class run as one batched :func:`~stabtools.sim.api.simulate` call.
    duration : float
        Horizon [s] (default 3600 s; the paper states none).
    warmup : float
        Start of the post-transient window of the speed spread [s] (default 300 s).
    dt : float
        Time step [s].
    scheme : {"euler", "ballistic"}
    initial : InitialCondition
        Start of every run (default: uniform gaps at v*, vehicle 0 1 m/s slower).
    seed : int
    v_max : float
        Speed limit [m/s].
    engine : {"c", "numba", "auto", "eager", "numpy"} or None
        Simulation engine.  ``None`` (default): a compiled kernel whatever the law — the C kernel where a C
        compiler works, else numba, else numpy (:func:`compiled_engine`; a kernel that cannot be built falls
        through to the next); the engine that ran is recorded.
    analyses : sequence of RingAnalysis or None, optional
        :func:`~stabtools.linear.ring.analyze_ring` of each setting's ring where the caller has it already
        (one entry per setting; ``None`` entries, or no sequence, are computed here).

    Returns
    -------
    LongHorizonEvidence
        The four measures of every setting, in the order given.

    Raises
    ------
    ParameterError
        For no settings, an unknown attack class, ``analyses`` of another length, or a bad step, horizon,
        warm-up or scheme.
    """
    check_common(dt, duration, scheme, warmup)
    if not settings:
        raise ParameterError("The 'settings' parameter must hold at least one setting.")
    kinds = tuple(str(s[1]) for s in settings)
    bad = [k for k in kinds if k not in ("type1", "type2")]
    if bad:
        raise ParameterError(f"unknown attack class '{bad[0]}'; choose from type1, type2")
    n = len(settings)
    known = list(analyses) if analyses is not None else [None] * n
    if len(known) != n:
        raise ParameterError(f"The 'analyses' parameter must hold one entry per setting ({n}). Got {len(known)} "
                             "instead.")
    growth, lam = np.full(n, np.nan), np.full(n, np.nan)
    for i, (_, _, _, ring) in enumerate(settings):
        res = known[i] if known[i] is not None else analyze_ring(ring)
        growth[i] = res.max_real_eig
        lam[i] = res.summary()["per_vehicle_lambda2"].get("attacked ACC", np.nan)
    ctime, spread = np.full(n, np.nan), np.full(n, np.nan)
    engines = []
    steps = dt * round(duration / dt)
    for kind in dict.fromkeys(kinds):
        idx = [i for i, k in enumerate(kinds) if k == kind]
        sim = _run([settings[i][3] for i in idx], engine, duration=steps, dt=dt, scheme=scheme, v_max=v_max,
                   initial=initial, stats_every=1.0, warmup=warmup, seed=seed, check_dt=False)
        engines.append(sim.engine)
        st = sim.stats
        for b, i in enumerate(idx):
            ctime[i] = sim.collision_time[b]
            end = ctime[i] if np.isfinite(ctime[i]) else np.inf
            sel = (st.times >= warmup) & (st.times < end)
            vals = st.speed_std[b, sel].astype(float)
            vals = vals[np.isfinite(vals)]
            spread[i] = float(np.mean(vals)) if vals.size else np.nan
    return LongHorizonEvidence(
        tuple(str(s[0]) for s in settings), kinds, tuple(dict(s[2]) for s in settings), growth, lam, ctime,
        spread, float(steps), float(warmup), float(dt), scheme, "+".join(dict.fromkeys(engines)))
