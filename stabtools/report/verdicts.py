"""Sentences that state a result, generated from the numbers they state.

Every function here is pure: numbers in, a verdict (``bool``/``str``) and its sentence out.  The report never
prints a hand-written verdict; each function has a test in ``tests/test_verdicts.py`` that feeds it data on both
sides of the verdict and checks that the sentence flips.  May import: nothing from ``stabtools`` above ``core``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from fractions import Fraction

import numpy as np

__all__ = [
    "energy_change_verdict",
    "PAPER_FIGURES", "paper_fig", "format_interval", "format_intervals", "exact_text", "formula_cell",
    "monotone", "grouped_monotone", "ring_lower_end_why", "degrading_lower_end_why", "collision_why",
    "capacity_sign_verdict", "rank_agreement", "equilibrium_gain_effect", "perturbed_vehicle_text",
    "fit_agreement_text", "ordered_claim", "rank_order_text", "perturbed_vehicle_verdict",
    "sweep_monotone",
]

#: The paper's figures, numbered by their order of ``\begin{figure}`` in the LaTeX (label → number).
PAPER_FIGURES = {
    "cyberattack_mixed_traffic": 1, "ACC_controller": 2, "lambda2": 3, "lambda2_hat": 4,
    "Simulation_setting": 5, "trajectory_type_I": 6, "FD_type_I": 7, "trajectory_type_II": 8, "FD_type_II": 9,
}


def paper_fig(label: str) -> str:
    """``"Fig. N"`` of the paper's figure with LaTeX label ``label`` (see :data:`PAPER_FIGURES`).

    Parameters
    ----------
    label : str
        LaTeX label (e.g. ``"lambda2_hat"``).

    Returns
    -------
    str
    """
    return f"Fig. {PAPER_FIGURES[label]}"


def _num(x: float, digits: int) -> str:
    return "0" if x == 0 else f"{x:.{digits}g}"


def format_interval(lo: float, hi: float, *, lo_closed: bool, hi_closed: bool, digits: int = 6) -> str:
    """An interval in the usual notation: ``[`` / ``]`` at an end that belongs to the set, ``(`` / ``)`` otherwise.

    Parameters
    ----------
    lo, hi : float
        Ends.
    lo_closed, hi_closed : bool
        Whether each end belongs to the set (admissible and satisfying the set's condition).
    digits : int
        Significant digits.

    Returns
    -------
    str
    """
    return f"{'[' if lo_closed else '('}{_num(lo, digits)}, {_num(hi, digits)}{']' if hi_closed else ')'}"


def format_intervals(intervals: Sequence, closed: Sequence, digits: int = 6) -> str:
    """Several intervals joined by ``∪`` (``"empty"`` if none); ``closed[i]`` is ``(lo_closed, hi_closed)``.

    Parameters
    ----------
    intervals : sequence of (float, float)
    closed : sequence of (bool, bool)
    digits : int

    Returns
    -------
    str
    """
    parts = [format_interval(a, b, lo_closed=c[0], hi_closed=c[1], digits=digits)
             for (a, b), c in zip(intervals, closed, strict=True)]
    return " ∪ ".join(parts) or "empty"


def exact_text(x: float, max_denominator: int = 1000, tol: float = 1e-12) -> str:
    """``"19/25 = 0.76"`` when ``x`` is a small-denominator fraction to ``tol``, else ``"0.7601"`` (4 digits).

    Parameters
    ----------
    x : float
    max_denominator : int
    tol : float
        Absolute tolerance of the fraction match.

    Returns
    -------
    str
    """
    f = Fraction(x).limit_denominator(max_denominator)
    if abs(float(f) - x) <= tol and f.denominator != 1:
        return f"{f.numerator}/{f.denominator} = {float(f):.6g}"
    if abs(float(f) - x) <= tol:
        return f"{f.numerator}"
    return f"{x:.4g}"


def formula_cell(eq: str, value, digits: int = 6) -> str:
    """The paper column for a value the paper gives only as a formula: ``"formula (eq. N), evaluated by us: v"``.

    Parameters
    ----------
    eq : str
        Equation number, e.g. ``"3.8"``.
    value : float or str
        Our evaluation of the paper's formula.
    digits : int

    Returns
    -------
    str
    """
    v = value if isinstance(value, str) else _num(float(value), digits)
    return f"formula (eq. {eq}), evaluated by us: {v}"


def monotone(x, y, *, increasing: bool, label: str = "x", ylabel: str = "y", fmt: str = ".4g") -> tuple:
    """Whether ``y`` is strictly monotone in ``x`` in the given direction, and the sentence that says so.

    Parameters
    ----------
    x, y : array_like
        Points (sorted by ``x`` here); NaN in ``y`` makes the verdict ``None``.
    increasing : bool
        Direction the claim asserts.
    label, ylabel : str
        Names in the sentence.
    fmt : str
        Number format.

    Returns
    -------
    (bool or None, str)
        The verdict and a sentence listing the values and, where it fails, the first violating pair.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    o = np.argsort(x)
    x, y = x[o], y[o]
    values = ", ".join(f"{label} = {a:+.2f}: {b:{fmt}}" for a, b in zip(x, y, strict=True))
    if len(x) < 2 or not np.all(np.isfinite(y)):
        return None, f"{ylabel} not defined at every point ({values})"
    d = np.diff(y) * (1 if increasing else -1)
    word = "increases" if increasing else "decreases"
    if np.all(d > 0):
        return True, f"{ylabel} {word} strictly with {label} ({values})"
    j = int(np.argmax(d <= 0))
    return False, (f"{ylabel} does not {word[:-1]} monotonically with {label}: {label} = {x[j]:+.2f} → "
                   f"{x[j + 1]:+.2f} gives {y[j]:{fmt}} → {y[j + 1]:{fmt}} ({values})")


def grouped_monotone(along, other, y, *, increasing: bool, label: str, other_label: str, ylabel: str,
                     fmt: str = ".4g") -> tuple:
    """:func:`monotone` along ``along`` at every fixed value of ``other``; the verdict holds if it holds for all.

    Parameters
    ----------
    along, other, y : array_like
        The swept gain, the gain held fixed, and the measured quantity (one entry per setting).
    increasing : bool
    label, other_label, ylabel : str
    fmt : str

    Returns
    -------
    (bool or None, str)
        ``None`` when no group has two points.
    """
    along, other, y = (np.asarray(a, float) for a in (along, other, y))
    results = []
    for v in np.unique(other):
        sel = other == v
        if sel.sum() < 2:
            continue
        ok, text = monotone(along[sel], y[sel], increasing=increasing, label=label, ylabel=ylabel, fmt=fmt)
        results.append((v, ok, text))
    if not results:
        return None, f"no two settings share a value of {other_label}"
    fails = [(v, t) for v, ok, t in results if ok is not True]
    word = "increases" if increasing else "decreases"
    if not fails:
        return True, f"{ylabel} {word} strictly with {label} at each of the {len(results)} fixed {other_label}"
    return False, (f"{ylabel} is not monotone in {label} at {len(fails)} of {len(results)} fixed {other_label}: "
                   + "; ".join(f"at {other_label} = {v:+.2f}, {t}" for v, t in fails))


def ring_lower_end_why(lower, sweep: tuple, per_vehicle_zero: float | None, xtol: float) -> str:
    """Why the ring's destabilising set starts where it does (the mixed-ring comparison row).

    Parameters
    ----------
    lower : float or None
        Lower end of the ring's ``max Re λ > 0`` set (None: stable over the whole sweep).
    sweep : (float, float)
        Swept range of δ.
    per_vehicle_zero : float or None
        δ* (the attacked ACC's own λ2 zero), for the comparison.
    xtol : float
        Root tolerance [1/s].

    Returns
    -------
    str
    """
    lo, hi = sweep
    if lower is None:
        return f"the ring is stable over the whole sweep [{lo:g}, {hi:g}]"
    if lower <= lo + xtol:
        return (f"the ring is unstable over the entire sweep [{lo:g}, {hi:g}]: the lower end is the sweep's, "
                "not a root")
    text = (f"the ring's max Re λ crosses zero at δ = {lower:.6g} (Brent root, |error| ≤ {xtol:g}), inside the "
            f"sweep [{lo:g}, {hi:g}]; the ring is stable below it")
    if per_vehicle_zero is not None:
        side = "below" if lower < per_vehicle_zero else "above"
        text += (f"; this is {side} the per-vehicle zero δ* = {per_vehicle_zero:.6g}, so the ring is unstable "
                 f"on a {'wider' if side == 'below' else 'narrower'} set than the paper's per-vehicle criterion")
    return text


def degrading_lower_end_why(lower, exact_zero: bool, per_vehicle_lower) -> str:
    """Why the ring's degrading set starts where it does.

    Parameters
    ----------
    lower : float or None
        Lower end of the ring's ``max Re λ > unattacked`` set.
    exact_zero : bool
        True when δ = 0 is proved to be the end (the attacked ring at δ = 0 *is* the unattacked ring, and the
        bracketed root lies within tolerance of 0).
    per_vehicle_lower : float or None
        Lower end of the per-vehicle degrading set.

    Returns
    -------
    str
    """
    if lower is None:
        return "no swept δ makes the ring less stable than unattacked"
    how = ("exactly 0 (the attacked ring at δ = 0 is the unattacked ring; the bracketed root is within "
           "tolerance of 0)" if exact_zero else f"{lower:.6g} (Brent root)")
    text = f"the ring's growth rate exceeds the unattacked value from δ = {how}"
    if per_vehicle_lower is not None:
        same = abs(lower - per_vehicle_lower) <= 1e-9
        text += ("; the same end as the per-vehicle degrading set (eq. 3.20)" if same else
                 f"; the per-vehicle degrading set (eq. 3.20) starts at {per_vehicle_lower:.6g} instead")
    return text


def collision_why(paper_collides: bool, ours_collided: bool, time: float | None, horizon: float) -> str:
    """Whether our run's collision outcome matches the paper's figure, with the time and horizon.

    Parameters
    ----------
    paper_collides : bool
    ours_collided : bool
    time : float or None
        Our collision time [s].
    horizon : float
        Our simulated horizon [s] (the paper states none).

    Returns
    -------
    str
    """
    ours = f"collision at {time:.1f} s" if ours_collided else f"no collision within {horizon:g} s"
    agree = paper_collides == ours_collided
    return f"{'agrees' if agree else 'differs'}: ours {ours} (horizon {horizon:g} s, chosen by us)"


def capacity_sign_verdict(base: float, caps: dict, *, sign: int, rel_tol: float = 0.0) -> tuple:
    """Whether every capacity in ``caps`` (gain → veh/h) is below (``sign=-1``) or above (``+1``) ``base``.

    Parameters
    ----------
    base : float
        Unattacked capacity [veh/h].
    caps : dict
        Gain value → capacity.
    sign : int
        −1: claim "lower"; +1: claim "higher".
    rel_tol : float
        A change smaller than ``rel_tol · base`` does not count.

    Returns
    -------
    (bool or None, str)
    """
    if not caps:
        return None, "no setting on that side"
    d = {g: c - base for g, c in caps.items()}
    ok = all(sign * v > rel_tol * base for v in d.values())
    values = ", ".join(f"δ = {g:+.2f}: {c:.0f} ({d[g]:+.0f})" for g, c in sorted(caps.items()))
    word = "lower" if sign < 0 else "higher"
    return ok, (f"{'every' if ok else 'not every'} setting gives a {word} capacity than δ = 0 ({base:.0f} veh/h): "
                f"{values} veh/h")


def rank_agreement(a, b, *, label_a: str, label_b: str) -> tuple:
    """Share of setting pairs that ``a`` and ``b`` order the same way (Kendall concordance), and the sentence.

    Parameters
    ----------
    a, b : array_like
        Two measures of the same settings.
    label_a, label_b : str

    Returns
    -------
    (float, str)
        The concordant share in [0, 1] (1: same ordering) and a sentence.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = conc = 0
    for i in range(len(a)):
        for j in range(i + 1, len(a)):
            if a[i] == a[j] or b[i] == b[j] or not (np.isfinite(a[i] + a[j] + b[i] + b[j])):
                continue
            n += 1
            conc += (a[i] - a[j]) * (b[i] - b[j]) > 0
    if n == 0:
        return math.nan, f"{label_a} and {label_b} order no pair of settings"
    share = conc / n
    verdict = "the same ordering" if conc == n else f"the same ordering for {conc} of {n} pairs"
    return share, f"{label_a} and {label_b} give {verdict} ({share:.0%} concordant)"


def equilibrium_gain_effect(spread: float, base: float, *, rel_tol: float = 0.01) -> tuple:
    """Whether a gain changes capacity "significantly": the spread at fixed other gains vs ``rel_tol · base``.

    Parameters
    ----------
    spread : float
        Largest capacity spread [veh/h] when only this gain varies.
    base : float
        Reference capacity [veh/h].
    rel_tol : float
        What counts as significant (stated in the sentence).

    Returns
    -------
    (bool, str)
        True when the gain changes capacity by more than ``rel_tol``.
    """
    sig = spread > rel_tol * base
    return sig, (f"capacity changes by at most {spread:.3g} veh/h ({spread / base:.2%} of {base:.0f} veh/h) — "
                 f"{'above' if sig else 'below'} the {rel_tol:.0%} we count as significant")


def perturbed_vehicle_text(vehicle: int, acc_indices: Sequence[int], attacked_indices: Sequence[int]) -> str:
    """``"vehicle 0, an HDV"`` / ``"vehicle 5, an attacked ACC"``: which kind of vehicle gets the perturbation.

    Parameters
    ----------
    vehicle : int
    acc_indices, attacked_indices : sequence of int

    Returns
    -------
    str
    """
    if vehicle in set(attacked_indices):
        kind = "an attacked ACC"
    elif vehicle in set(acc_indices):
        kind = "an unattacked ACC"
    else:
        kind = "an HDV"
    return f"vehicle {vehicle}, {kind}"


def fit_agreement_text(n_ok: int, n: int, n_cls: int) -> str:
    """The prediction-vs-simulation summary sentence from the counts.

    Parameters
    ----------
    n_ok, n, n_cls : int
        Rings whose rate agrees, rings, rings whose stable/unstable classification agrees.

    Returns
    -------
    str
    """
    rates = "every rate agrees" if n_ok == n else f"{n - n_ok} of {n} rates fall outside the tolerance"
    cls = ("every classification agrees" if n_cls == n else f"{n - n_cls} of {n} stable/unstable "
           "classifications disagree")
    return f"Agreement: {n_ok}/{n} rates, {n_cls}/{n} classifications — {rates}; {cls}."


def energy_change_verdict(changes: Mapping[str, float], *, what: str, model: str) -> str:
    """One sentence on how a set of attack settings changes the ring's energy use per distance.

    Parameters
    ----------
    changes : mapping
        Setting label → relative change of the ring's consumption per 100 km against the unattacked ring
        (0.05: 5 % more).  Non-finite values are ignored.
    what : str
        The settings' description, e.g. ``"The Type I gains δ > 0"``.
    model : str
        Energy model name, e.g. ``"vt-cpem"``.

    Returns
    -------
    str
        "… raise …", "… lower …", "… leave … unchanged" or "… change … (k of n raise it)", with the range in %.
    """
    vals = {k: float(v) for k, v in changes.items() if np.isfinite(v)}
    if not vals:
        return f"{what}: no energy figure (no setting ran)."
    lo_k, hi_k = min(vals, key=vals.get), max(vals, key=vals.get)
    lo, hi = 100 * vals[lo_k], 100 * vals[hi_k]
    rng = f"by {lo:+.2f} % ({lo_k}) to {hi:+.2f} % ({hi_k})" if len(vals) > 1 else f"by {hi:+.2f} % ({hi_k})"
    if all(v > 0 for v in vals.values()):
        return f"{what} raise the ring's energy use per 100 km ({model}) {rng}."
    if all(v < 0 for v in vals.values()):
        return f"{what} lower the ring's energy use per 100 km ({model}) {rng}."
    if all(v == 0 for v in vals.values()):
        return f"{what} leave the ring's energy use per 100 km ({model}) unchanged."
    up = sum(v > 0 for v in vals.values())
    return (f"{what} change the ring's energy use per 100 km ({model}) from {lo:+.2f} % ({lo_k}) to "
            f"{hi:+.2f} % ({hi_k}): {up} of {len(vals)} settings raise it.")


def ordered_claim(along, rank, shown: Sequence[str], *, increasing: bool, label: str, measure: str,
                  other=None, other_label: str = "") -> tuple:
    """Whether a rank (e.g. oscillation severity) rises (or falls) strictly along a gain, per fixed other gain.

    Parameters
    ----------
    along : array_like
        The swept gain of each setting.
    rank : array_like
        The ordinal measure the claim is judged by (higher: more of what the claim names); NaN: undefined.
    shown : sequence of str
        How each setting's measure is printed (e.g. ``"collision at 641 s"``).
    increasing : bool
        The claim's direction: ``rank`` rises with ``along``.
    label, measure : str
        Names of the gain and of the measure in the sentence.
    other : array_like, optional
        The gain held fixed (one group per value with two or more settings); None: one group.
    other_label : str

    Returns
    -------
    (bool or None, str)
        The verdict (None when no group has two settings or a rank is undefined) and a sentence that lists,
        for each group where the claim fails, the first violating pair and every value.
    """
    x = np.asarray(along, dtype=float)
    r = np.asarray(rank, dtype=float)
    o = np.zeros_like(x) if other is None else np.asarray(other, dtype=float)
    groups, fails, undefined = 0, [], []
    for v in np.unique(o):
        sel = np.flatnonzero(o == v)
        if len(sel) < 2:
            continue
        groups += 1
        sel = sel[np.argsort(x[sel])]
        values = ", ".join(f"{label} = {x[i]:+.2f}: {shown[i]}" for i in sel)
        where = "" if other is None else f"at {other_label} = {v:+.2f}, "
        if not np.all(np.isfinite(r[sel])):
            undefined.append(f"{where}{measure} is not defined at every setting ({values})")
            continue
        d = np.diff(r[sel]) * (1 if increasing else -1)
        if np.all(d > 0):
            continue
        j = int(np.argmax(d <= 0))
        a, b = sel[j], sel[j + 1]
        fails.append(f"{where}{label} = {x[a]:+.2f} → {x[b]:+.2f} gives {shown[a]} → {shown[b]} ({values})")
    word = "rises" if increasing else "falls"
    scope = "" if other is None else f" at {groups} fixed {other_label}"
    if groups == 0:
        return None, f"no two settings to compare along {label}"
    if fails:
        return False, (f"{measure} does not {word[:-1]} strictly with {label}{scope}: fails at {len(fails)} of "
                       f"{groups}: " + "; ".join(fails + undefined))
    if undefined:
        return None, "; ".join(undefined)
    return True, f"{measure} {word} strictly with {label}{scope if other is not None else ''}" + (
        "" if other is not None else " (" + ", ".join(f"{label} = {x[i]:+.2f}: {shown[i]}"
                                                      for i in np.argsort(x)) + ")")


def rank_order_text(agreement, *, label_a: str, label_b: str) -> tuple:
    """Whether two measures order the settings alike, from a Kendall τ-b and its pair counts.

    Parameters
    ----------
    agreement : RankAgreement-like
        Attributes ``tau``, ``concordant``, ``discordant``, ``ties``, ``pairs`` and ``agrees``
        (:class:`stabtools.studies.claims.RankAgreement`).
    label_a, label_b : str
        Names of the two measures.

    Returns
    -------
    (bool or None, str)
        True: the same order for every pair both measures order (no discordant pair); False: some pair is
        ordered the opposite way; None: no pair is ordered by both.
    """
    ag = agreement
    if ag.agrees is None:
        return None, f"{label_a} and {label_b} order no pair of settings ({ag.pairs} pairs, all tied)"
    tau = f"Kendall τ = {ag.tau:+.3f}"
    counts = (f"{ag.concordant} concordant, {ag.discordant} discordant, {ag.ties} tied of {ag.pairs} pairs")
    if ag.agrees:
        return True, f"{label_a} and {label_b} order the settings alike ({tau}; {counts})"
    return False, f"{label_a} and {label_b} order {ag.discordant} pairs oppositely ({tau}; {counts})"


def perturbed_vehicle_verdict(base_who: str, alt_who: str, deltas, base_times, alt_times, *, horizon: float,
                              base_pr: float | None = None, alt_pr: float | None = None) -> tuple:
    """What changes when another vehicle gets the initial perturbation: collision outcomes, times and p_r.

    Parameters
    ----------
    base_who, alt_who : str
        The two perturbed vehicles (e.g. ``"vehicle 0, an HDV"``).
    deltas : sequence of float
        Type I gains δ [1/s] of the runs.
    base_times, alt_times : sequence of float
        Collision times [s] with each perturbed vehicle (NaN: none within ``horizon``).
    horizon : float
        [s].
    base_pr, alt_pr : float or None
        Largest p_r [%] of the Table 2 sweep in each case.

    Returns
    -------
    (bool, str)
        True when some δ changes its collision outcome; the sentence with the outcomes and the time shifts.
    """
    b, a = np.asarray(base_times, dtype=float), np.asarray(alt_times, dtype=float)
    cb, ca = np.isfinite(b), np.isfinite(a)
    flips = [k for k in range(len(deltas)) if cb[k] != ca[k]]

    def out(t):
        return f"{t:.0f} s" if np.isfinite(t) else "none"

    text = f"Over {horizon:g} s, with the perturbation on {alt_who}, instead of {base_who}: "
    if flips:
        text += ("the collision outcome changes for " + ", ".join(
            f"δ = {deltas[k]:+.2f} ({out(b[k])} → {out(a[k])})" for k in flips))
    else:
        text += "the collision outcome of every δ is the same"
    both = cb & ca
    if np.any(both):
        sh = a[both] - b[both]
        text += (f"; collision times move by {sh.min():+.0f} to {sh.max():+.0f} s" if sh.min() != sh.max()
                 else f"; collision times move by {sh.min():+.0f} s")
    if base_pr is not None and alt_pr is not None:
        text += f"; the largest p_r of the Table 2 sweep goes from {base_pr:.3g} % to {alt_pr:.3g} %"
    return bool(flips), text + "."


def sweep_monotone(x, y, *, increasing: bool, label: str, ylabel: str, fmt: str = ".4g") -> tuple:
    """Whether ``y`` is strictly monotone along a dense sweep ``x``, naming each stretch where it is not.

    Parameters
    ----------
    x, y : array_like
        Sweep values and the measure (NaN points are skipped and counted).
    increasing : bool
        The claimed direction.
    label, ylabel : str
    fmt : str

    Returns
    -------
    (bool or None, str)
        None when fewer than two finite points; otherwise the verdict and a sentence with the end values, or
        every maximal stretch that goes the wrong way (its ends and values).
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ok = np.isfinite(y)
    skipped = int(np.sum(~ok))
    o = np.argsort(x[ok])
    x, y = x[ok][o], y[ok][o]
    note = f"; {skipped} sweep points without a value skipped" if skipped else ""
    if len(x) < 2:
        return None, f"{ylabel} is defined at fewer than two sweep points{note}"
    word = "increases" if increasing else "decreases"
    bad = (np.diff(y) * (1 if increasing else -1)) <= 0
    if not bad.any():
        return True, (f"{ylabel} {word} strictly with {label} at all {len(x)} sweep points, from {y[0]:{fmt}} "
                      f"({label} = {x[0]:.4g}) to {y[-1]:{fmt}} ({label} = {x[-1]:.4g}){note}")
    stretches, j = [], 0
    while j < len(bad):
        if bad[j]:
            k = j
            while k + 1 < len(bad) and bad[k + 1]:
                k += 1
            stretches.append(f"{label} = {x[j]:.4g} → {x[k + 1]:.4g} gives {y[j]:{fmt}} → {y[k + 1]:{fmt}}")
            j = k + 1
        else:
            j += 1
    return False, (f"{ylabel} does not {word[:-1]} monotonically with {label} over the {len(x)} sweep points: "
                   + "; ".join(stretches) + note)
