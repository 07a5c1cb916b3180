"""Benchmark of the region code (collected by ``stabtools bench``): wall-clock seconds, best of a few runs."""

from __future__ import annotations

import numpy as np

from stabtools.bench.timing import best_of as _best

__all__ = ["benchmark"]


def benchmark() -> dict:
    """Timings [s] of the region computations.

    Returns
    -------
    dict
        Flat ``regions.*`` timings [s].

    Notes
    -----
    Keys of the returned dict:
    ``regions.lambda2_grid_1000x1000_s``: a 1000×1000 λ̂2 grid of the Type II attacked OVRV (target ≤ 1 s);
    ``regions.lambda2_grid_1000x1000_idm_s``: the same for IDM used as the ACC law;
    ``regions.type1_region_ovrv_s`` / ``regions.type2_region_ovrv_s``: one exact Type I interval set
    (2001-point bracketing grid) / one refined Type II boundary (201² grid), destabilising, at 15 m/s.
    """
    from stabtools.models.laws import idm, ovrv
    from stabtools.regions.sets import attacked_lambda2_grid, type1_region, type2_region

    d1 = np.linspace(-0.99, 1.0, 1000)[None, :]
    d2 = np.linspace(-0.99, 1.0, 1000)[:, None]
    acc, hdv = ovrv(), idm()
    attacked_lambda2_grid(acc, "type2", 15.0, delta1=d1[:, :10], delta2=d2[:10])  # warm the caches
    attacked_lambda2_grid(hdv, "type2", 15.0, delta1=d1[:, :10], delta2=d2[:10])
    type1_region(acc, 15.0)
    return {
        "regions.lambda2_grid_1000x1000_s": _best(
            lambda: attacked_lambda2_grid(acc, "type2", 15.0, delta1=d1, delta2=d2)),
        "regions.lambda2_grid_1000x1000_idm_s": _best(
            lambda: attacked_lambda2_grid(hdv, "type2", 15.0, delta1=d1, delta2=d2)),
        "regions.type1_region_ovrv_s": _best(lambda: type1_region(acc, 15.0)),
        "regions.type2_region_ovrv_s": _best(lambda: type2_region(acc, 15.0)),
    }
