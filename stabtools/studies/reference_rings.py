"""Reference rings for the prediction-vs-simulation table: clearly stable ones and rings near neutral stability.

A validation that only shows strongly unstable rings cannot tell a simulator that follows the discrete map from
one that follows the ODE; these rings add negative rates and rates within :data:`NEAR_NEUTRAL` of zero (the
paper's Type I ring at the δ where max Re λ of its Jacobian hits each of :data:`NEAR_NEUTRAL_TARGETS`, found by
Brent's method; §3.1 and §5.2 of the seed paper).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from stabtools.core.errors import ParameterError
from stabtools.core.roots import brent
from stabtools.linear.ring import Ring, analyze_ring, mixed_ring
from stabtools.studies.paper_ring import PAPER_LAYOUT, paper_ring

__all__ = ["NEAR_NEUTRAL", "NEAR_NEUTRAL_TARGETS", "stable_reference_rings", "near_neutral_rings"]

#: A ring is *near neutral* when ``|max Re λ|`` is below this [1/s] (issue 9 item 5).
NEAR_NEUTRAL = 1e-3


def stable_reference_rings(layout: Mapping[str, object] | None = None) -> tuple[tuple[str, Ring], ...]:
    """Rings the linear analysis calls *clearly stable*, so the classification check can fail both ways.

    All-human ring (``acc_every=0``: IDM at 17.5 m/s), ACCs with a stronger speed gain (``k2 = 0.6`` 1/s),
    and the paper's ring at twice the length (2800 m: 25.7 m/s).  Same vehicle count as the paper's ring.

    Parameters
    ----------
    layout : mapping, optional
        Replacements of :data:`~stabtools.studies.paper_ring.PAPER_LAYOUT` (``n_vehicles``, ``length`` [m],
        ``acc_every``).

    Returns
    -------
    tuple of (str, Ring)
        Label and ring, three of them.
    """
    lay = {**PAPER_LAYOUT, **dict(layout or {})}
    n = lay["n_vehicles"]
    return (
        ("all-human ring", mixed_ring(n, lay["length"], acc_every=0)),
        ("ACC k2 = 0.6", mixed_ring(n, lay["length"], acc_every=lay["acc_every"], acc_params={"k2": 0.6})),
        ("L = 2800 m", mixed_ring(n, 2.0 * lay["length"], acc_every=lay["acc_every"])),
    )


#: Target ``max Re λ`` [1/s] of :func:`near_neutral_rings`: slightly stable, stable for the ODE but (at the
#: paper's dt = 0.1 s) unstable for the Euler map, and slightly unstable.
NEAR_NEUTRAL_TARGETS = (-5e-4, -1.25e-4, 5e-4)


def near_neutral_rings(targets: Sequence[float] = NEAR_NEUTRAL_TARGETS, *,
                       layout: Mapping[str, object] | None = None,
                       bracket: tuple[float, float] = (-0.3, -0.1),
                       xtol: float = 1e-9) -> tuple[tuple[str, Ring, float], ...]:
    """Rings near neutral stability: the paper's Type I ring at the gain δ where ``max Re λ`` equals a target.

    The ring's ``max Re λ`` crosses zero near δ = −0.19 1/s (report, "Mixed-ring prediction"); each δ here is
    the Brent root of ``max Re λ(δ) − target`` on ``bracket``.

    Parameters
    ----------
    targets : sequence of float, default :data:`NEAR_NEUTRAL_TARGETS`
        Wanted ``max Re λ`` [1/s]; each ``|target|`` must be below :data:`NEAR_NEUTRAL`.
    layout : mapping, optional
        Replacements of :data:`~stabtools.studies.paper_ring.PAPER_LAYOUT`.
    bracket : (float, float), default (-0.3, -0.1)
        δ interval [1/s] holding the crossing.
    xtol : float, default 1e-9
        Absolute tolerance of δ [1/s] (``d max Re λ / dδ ≈ 0.07``: the rate is met to ~1e-10 1/s).

    Returns
    -------
    tuple of (str, Ring, float)
        Label (δ and the target), ring and δ [1/s], one per target.

    Raises
    ------
    ParameterError
        For a target not near neutral, or one that ``bracket`` does not bracket.
    """
    lo, hi = (float(b) for b in bracket)

    def rate(d: float) -> float:
        return analyze_ring(paper_ring("type1", {"delta": d}, layout=layout)).max_real_eig

    out = []
    f_lo, f_hi = rate(lo), rate(hi)
    for tgt in targets:
        tgt = float(tgt)
        if not (math.isfinite(tgt) and abs(tgt) < NEAR_NEUTRAL):
            raise ParameterError(f"The 'targets' parameter must hold rates with |max Re λ| < {NEAR_NEUTRAL:g} "
                                 f"1/s. Got {tgt!r} instead.")
        if (f_lo - tgt) * (f_hi - tgt) > 0:
            raise ParameterError(f"The 'bracket' parameter [{lo:g}, {hi:g}] does not bracket max Re λ = {tgt:g} "
                                 f"1/s (the ends give {f_lo:.3g} and {f_hi:.3g}).")
        d = brent(lambda x, t=tgt: rate(x) - t, lo, hi, xtol=xtol)
        out.append((f"near neutral: δ = {d:.6f} (max Re λ = {tgt:+.3g} 1/s)",
                    paper_ring("type1", {"delta": d}, layout=layout), float(d)))
    return tuple(out)
