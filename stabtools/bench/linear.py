"""Linear-analysis benchmark: λ2 and ‖G‖∞ over many (parameter, speed) points, and the derivation cost."""

from __future__ import annotations

import time

import numpy as np

from stabtools.bench.timing import best_of
from stabtools.core.deprecation import renamed_keywords

__all__ = ["benchmark"]


@renamed_keywords(n_points="n_samples")
def benchmark(n_samples: int = 1_000_000, seed: int = 0, *, quick: bool = False) -> dict:
    """λ2 and ‖G‖∞ for ``n_samples`` (parameter, speed) pairs of the IDM, and the one-off derivation cost.

    Parameters
    ----------
    n_samples : int, default 1000000
        Random (parameter, speed) pairs (a sample count, not a grid; ``n_points=`` before 0.2, deprecated).
    seed : int, default 0
        Random seed.
    quick : bool, default False
        A smaller problem (a smoke run).

    Returns
    -------
    dict
        Flat ``linear.*`` figures (times [s], rates [1/s]).
    """
    from stabtools.linear.criteria import lambda2
    from stabtools.linear.equilibrium import equilibrium_gap
    from stabtools.linear.linearization import betas
    from stabtools.linear.transfer import peak_gain
    from stabtools.models.carfollowing import _compile
    from stabtools.models.catalog import idm

    model = idm()
    _compile.cache_clear()
    t0 = time.perf_counter()
    model.compiled  # noqa: B018 - symbolic differentiation + lambdify, paid once per law
    derive = time.perf_counter() - t0
    t0 = time.perf_counter()
    model.compiled  # noqa: B018 - cached
    cached = time.perf_counter() - t0

    if quick:
        n_samples = min(n_samples, 100_000)
    rng = np.random.default_rng(seed)
    speed = rng.uniform(1.0, 29.0, n_samples)
    headway = rng.uniform(0.8, 2.5, n_samples)
    params = {"T": headway}
    equilibrium_gap(model, speed[:10], {"T": headway[:10]})  # warm the closed-form branch selection

    state = {}

    def eq_and_beta():
        gap = equilibrium_gap(model, speed, params)
        state["beta"] = betas(model, gap, speed, params)

    t_beta = best_of(eq_and_beta)
    b = state["beta"]
    t_l2 = best_of(lambda: lambda2(b[:, 0], b[:, 1], b[:, 2]))
    t_hinf = best_of(lambda: peak_gain(b[:, 0], b[:, 1], b[:, 2]))
    return {
        "linear.points": n_samples,
        "linear.derive_once_s": derive,
        "linear.derive_cached_s": cached,
        "linear.equilibrium_and_beta_s": t_beta,
        "linear.lambda2_s": t_l2,
        "linear.lambda2_target_s": 0.5,
        "linear.hinf_s": t_hinf,
        "linear.lambda2_total_with_beta_s": t_beta + t_l2,
    }
