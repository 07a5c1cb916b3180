"""The one root finder: bracketing bisection vectorised over arrays, and scalar Brent refinement.

Every equilibrium (``s_e(v)``, ``v_e(s)``), ring equilibrium (``Σ s_e,i(v) = L − Σ l_i``), initial state and
region boundary in stabtools is a root of a function that changes sign on a known bracket.  This module owns
how such roots are found, the stopping rule, and the one error message used when a bracket holds no sign
change (:func:`bracket_error`).

Conventions
-----------
``fun(x)`` is *increasing through the root*: ``fun(lo) <= 0 <= fun(hi)``.  For a decreasing function pass
``increasing=False`` (the sign is flipped internally).  Bisection keeps ``fun(lo) < 0 <= fun(hi)``: a midpoint
with ``fun(mid) < 0`` becomes the new ``lo``, otherwise the new ``hi``.

May import: numpy, scipy, the standard library (layer ``core``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from stabtools.core.errors import EquilibriumError

__all__ = ["EPS", "bisect", "bisect_ends", "bisect_replayed", "bisect_replayed_scalar", "brent", "bracket_error"]

#: Machine epsilon of float64.
EPS = float(np.finfo(float).eps)


def bracket_error(what: str, lo, hi, unit: str = "") -> EquilibriumError:
    """The one message for a bracket without a sign change.

    Parameters
    ----------
    what : str
        What was solved for, e.g. ``"equilibrium speed of the ring"``.
    lo, hi : float
        The bracket tried, in the unit ``unit``.
    unit : str, optional
        Unit of the bracket (``"m"``, ``"m/s"``).

    Returns
    -------
    EquilibriumError
        To be raised by the caller: ``no root for <what> in the bracket [lo, hi] <unit> (no sign change)``.
    """
    u = f" {unit}" if unit else ""
    return EquilibriumError(f"no root for {what} in the bracket [{float(lo):g}, {float(hi):g}]{u} (no sign change)")


def _halve(fun, lo, hi, increasing, steps, atol, rtol, check_bracket, freeze_at_resolution):
    lo, hi = np.broadcast_arrays(np.asarray(lo, dtype=float), np.asarray(hi, dtype=float))
    lo, hi = lo.copy(), hi.copy()
    sign = 1.0 if increasing else -1.0
    if check_bracket:
        ok = (sign * fun(lo) <= 0) & (sign * fun(hi) >= 0)
        lo = np.where(ok, lo, np.nan)
        hi = np.where(ok, hi, np.nan)
    else:
        ok = np.ones(lo.shape, dtype=bool)
    active = ok.copy()
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if freeze_at_resolution:
            active &= (mid != lo) & (mid != hi)
            if not np.any(active):
                break
        go_up = sign * fun(mid) < 0
        lo = np.where(active & go_up, mid, lo)
        hi = np.where(active & ~go_up, mid, hi)
        if np.all(~ok | (hi - lo <= np.maximum(atol, rtol * np.abs(hi)))):
            break
    return lo, hi


def bisect(fun: Callable[[np.ndarray], np.ndarray], lo, hi, *, increasing: bool = True, steps: int = 200,
           atol: float = 0.0, rtol: float = 4 * EPS, check_bracket: bool = True,
           freeze_at_resolution: bool = False) -> np.ndarray:
    """Vectorised bisection of ``fun`` on ``[lo, hi]`` (one bracket per element).

    Parameters
    ----------
    fun : callable
        ``fun(x) -> ndarray`` evaluated on an array of the brackets' shape; changes sign on each bracket.
    lo, hi : array_like
        Bracket ends (broadcast together), in the unit of ``x``.
    increasing : bool, default True
        ``True`` if ``fun(lo) <= 0 <= fun(hi)``; ``False`` for ``fun(lo) >= 0 >= fun(hi)``.
    steps : int, default 200
        Maximum number of halvings.
    atol, rtol : float, default 0 and 4 ε
        Stop when every bracket satisfies ``hi - lo <= max(atol, rtol * |hi|)``.  With ``atol = rtol = 0``
        all ``steps`` halvings are done (a bracket of zero width no longer changes).
    check_bracket : bool, default True
        Evaluate ``fun`` at both ends first and return NaN where the bracket holds no sign change.  With
        ``False`` the brackets are trusted (the caller checked them, e.g. to raise :func:`bracket_error`).
    freeze_at_resolution : bool, default False
        Stop a bracket once its midpoint rounds to one of its ends (float resolution) instead of letting
        the next halving collapse it onto one float.

    Returns
    -------
    ndarray
        Midpoints ``(lo + hi) / 2`` of the final brackets; NaN where the bracket check failed.

    Examples
    --------
    >>> import numpy as np
    >>> bisect(lambda x: x**2 - 2.0, np.array([0.0, 1.0]), np.array([2.0, 1.2]))
    array([1.41421356,        nan])
    """
    lo, hi = _halve(fun, lo, hi, increasing, steps, atol, rtol, check_bracket, freeze_at_resolution)
    return 0.5 * (lo + hi)


def bisect_ends(fun: Callable[[np.ndarray], np.ndarray], lo, hi, *, increasing: bool = True, steps: int = 200,
                atol: float = 0.0, rtol: float = 4 * EPS, check_bracket: bool = True,
                freeze_at_resolution: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """:func:`bisect`, returning the final bracket ``(lo, hi)`` instead of its midpoint.

    Parameters
    ----------
    fun, lo, hi, increasing, steps, atol, rtol, check_bracket, freeze_at_resolution
        As for :func:`bisect`.

    Returns
    -------
    lo, hi : ndarray
        Final bracket ends (``fun(lo) < 0 <= fun(hi)`` for an increasing ``fun``); NaN where the bracket check
        failed.
    """
    return _halve(fun, lo, hi, increasing, steps, atol, rtol, check_bracket, freeze_at_resolution)


def _sign_change(fun, lo, hi, f_lo, f_hi, max_evals):
    """Adjacent-float brackets ``a < b`` (``fun(a) < 0 <= fun(b)``) by Illinois regula falsi, vectorised.

    Returns ``x*`` (``b``, the smallest float where ``fun`` is non-negative, if its float sign changes once;
    ``lo`` where ``fun(lo) >= 0``, ``+inf`` where ``fun(hi) < 0``) and whether every bracket converged."""
    a, b = lo.copy(), hi.copy()
    fa, fb = f_lo.copy(), f_hi.copy()
    xstar = np.where(fa >= 0, lo, np.where(fb < 0, np.inf, hi))
    proper = (fa < 0) & ~(fb < 0)  # fun(hi) NaN acts as non-negative there (bisection's "not < 0")
    fb = np.where(np.isnan(fb), np.inf, fb)
    done = ~proper
    side = np.zeros(a.shape, dtype=np.int8)  # -1: a moved last, +1: b moved last
    with np.errstate(all="ignore"):
        for it in range(max_evals):
            done |= b <= np.nextafter(a, np.inf)  # adjacent (or equal) floats: the sign change is found
            if done.all():
                return np.where(proper, b, xstar), True
            x = a - fa * (b - a) / (fb - fa)
            bis = ~((x > a) & (x < b)) | (it % 3 == 2)  # the secant point must lie inside; every 3rd: halve
            x = np.where(bis, 0.5 * (a + b), x)
            x = np.where(done, a, x)
            fx = fun(x)
            neg = fx < 0
            up_a, up_b = ~done & neg, ~done & ~neg
            fb = np.where(up_a & (side == -1), 0.5 * fb, fb)  # Illinois: the end kept twice counts half
            fa = np.where(up_b & (side == 1), 0.5 * fa, fa)
            a, fa = np.where(up_a, x, a), np.where(up_a, fx, fa)
            b, fb = np.where(up_b, x, b), np.where(up_b, np.where(np.isnan(fx), np.inf, fx), fb)
            side = np.where(up_a, -1, np.where(up_b, 1, side)).astype(np.int8)
    return np.where(proper, b, xstar), bool(done.all())


def _sign_change_small(fun, lo, hi, f_lo, f_hi, max_evals):
    """:func:`_sign_change` for a few brackets: the same search with its bookkeeping in Python floats (numpy
    calls on tiny arrays cost more than the arithmetic); ``fun`` still sees one array per evaluation."""

    def evaluate(xs):
        with np.errstate(all="ignore"):
            return np.asarray(fun(np.array(xs).reshape(lo.shape)), dtype=float).ravel().tolist()

    xstar = _sign_change_lists(evaluate, lo.ravel().tolist(), hi.ravel().tolist(), f_lo.ravel().tolist(),
                               f_hi.ravel().tolist(), max_evals)
    return (None, False) if xstar is None else (np.array(xstar).reshape(lo.shape), True)


def _sign_change_lists(evaluate, a, b, fa, fb, max_evals):
    """The search of :func:`_sign_change` on lists of Python floats (``a``, ``b``, ``fa``, ``fb`` are consumed):
    ``evaluate(xs) -> list of float`` gives ``fun`` at one point per bracket.  Returns the list of ``x*`` or
    ``None`` if some bracket has not reached adjacent floats after ``max_evals`` evaluations."""
    import math  # noqa: PLC0415

    n = len(a)
    proper = [fa[k] < 0 and not fb[k] < 0 for k in range(n)]
    xstar = [a[k] if fa[k] >= 0 else (math.inf if fb[k] < 0 else b[k]) for k in range(n)]
    fb = [math.inf if math.isnan(f) else f for f in fb]
    done = [not p for p in proper]
    side = [0] * n
    for it in range(max_evals):
        for k in range(n):
            done[k] = done[k] or b[k] <= math.nextafter(a[k], math.inf)
        if all(done):
            return [b[k] if proper[k] else xstar[k] for k in range(n)]
        xs = []
        for k in range(n):
            den = fb[k] - fa[k]
            x = a[k] - fa[k] * (b[k] - a[k]) / den if den > 0 and math.isfinite(den) else math.nan
            if not (a[k] < x < b[k]) or it % 3 == 2:
                x = 0.5 * (a[k] + b[k])
            xs.append(a[k] if done[k] else x)
        fx = evaluate(xs)
        for k in range(n):
            if done[k]:
                continue
            if fx[k] < 0:
                if side[k] == -1:
                    fb[k] *= 0.5
                a[k], fa[k], side[k] = xs[k], fx[k], -1
            else:
                if side[k] == 1:
                    fa[k] *= 0.5
                b[k], fb[k], side[k] = xs[k], (math.inf if math.isnan(fx[k]) else fx[k]), 1
    return None


def _sign_change_scalar(fun, a, b, fa, fb, max_evals):
    """:func:`_sign_change_lists` for one bracket, written out on Python floats (the same points and the same
    Illinois bookkeeping, without the per-bracket lists): ``x*`` or ``None`` if not converged."""
    import math  # noqa: PLC0415

    inf, nan, nextafter, isfinite, isnan = math.inf, math.nan, math.nextafter, math.isfinite, math.isnan
    proper = fa < 0 and not fb < 0
    xstar = a if fa >= 0 else (inf if fb < 0 else b)
    if isnan(fb):
        fb = inf
    done = not proper
    side = 0
    for it in range(max_evals):
        if done or b <= nextafter(a, inf):
            return b if proper else xstar
        den = fb - fa
        x = a - fa * (b - a) / den if den > 0 and isfinite(den) else nan
        if not (a < x < b) or it % 3 == 2:
            x = 0.5 * (a + b)
        fx = float(fun(x))
        if fx < 0:
            if side == -1:
                fb *= 0.5
            a, fa, side = x, fx, -1
        else:
            if side == 1:
                fa *= 0.5
            b, fb, side = x, (inf if isnan(fx) else fx), 1
    return None


def _replay(a: float, b: float, xs: float, steps: int) -> float:
    """:func:`bisect`'s ``steps`` halvings of ``[a, b]`` with the sign ``mid < xs`` (Python floats)."""
    for _ in range(steps):
        mid = 0.5 * (a + b)
        if mid < xs:
            a = mid
        else:
            b = mid
        if b - a <= 0:
            break
    return 0.5 * (a + b)


def bisect_replayed_scalar(fun: Callable[[float], float], lo: float, hi: float, *, steps: int, f_lo: float,
                           f_hi: float, max_evals: int = 200) -> float:
    """:func:`bisect_replayed` for one bracket and a function of Python floats (no numpy call of its own).

    The same search (the same points, the same Illinois bookkeeping) and the same replayed halvings as
    :func:`bisect_replayed` on a one-element bracket, so given ``fun(x) == f(np.array([x]))[0]`` the result is
    ``bisect_replayed(f, [lo], [hi], ...)[0]`` bit for bit; if the search does not converge, plain bisection
    (:func:`bisect`'s loop with ``atol = rtol = 0``) evaluates ``fun`` at every midpoint.

    Parameters
    ----------
    fun : callable
        ``fun(x: float) -> float``, increasing through the root.
    lo, hi : float
        Bracket ends, in the unit of ``x``.
    steps : int
        Halvings of the replayed bisection.
    f_lo, f_hi : float
        ``fun(lo)`` and ``fun(hi)``.
    max_evals : int, default 200
        Evaluations allowed to the search.

    Returns
    -------
    float
        What ``bisect(fun, lo, hi, steps=steps, atol=0.0, rtol=0.0, check_bracket=False)`` returns for a
        function whose float sign changes once on the bracket (see :func:`bisect_replayed`).

    Examples
    --------
    >>> import numpy as np
    >>> f = lambda x: x**2 - 2.0
    >>> x = bisect_replayed_scalar(f, 0.0, 2.0, steps=80, f_lo=-2.0, f_hi=2.0)
    >>> bool(x == bisect_replayed(f, np.array([0.0]), np.array([2.0]), steps=80)[0])
    True
    """
    import math  # noqa: PLC0415

    lo, hi, f_lo, f_hi = float(lo), float(hi), float(f_lo), float(f_hi)
    xstar = _sign_change_scalar(fun, lo, hi, f_lo, f_hi, max_evals)
    if xstar is not None:
        return _replay(lo, hi, xstar, steps)
    for _ in range(steps):  # _halve's loop (atol = rtol = 0, trusted bracket) on one bracket
        mid = 0.5 * (lo + hi)
        if fun(mid) < 0:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 0 and math.isfinite(hi):  # np.maximum(0, 0 * |hi|) is NaN for an infinite hi
            break
    return 0.5 * (lo + hi)


def bisect_replayed(fun: Callable[[np.ndarray], np.ndarray], lo, hi, *, steps: int, f_lo=None, f_hi=None,
                    max_evals: int = 200) -> np.ndarray:
    """:func:`bisect` with ``atol = rtol = 0`` and ``check_bracket=False``, at a fraction of the evaluations.

    Bisection's result depends on ``fun`` only through the signs it sees at its midpoints.  This finds, per
    bracket, the point ``x*`` where the float sign of ``fun`` changes (adjacent floats ``a < b`` with
    ``fun(a) < 0 <= fun(b)``, by Illinois regula falsi with a halving every third step: about a dozen
    evaluations instead of ``steps``) and then replays the ``steps`` halvings of :func:`bisect` with the sign
    ``mid < x*`` — arithmetic only.  When the float sign of ``fun`` changes once on the bracket (``fun``
    increasing and evaluated to within its rounding), the result is bit for bit :func:`bisect`'s; where
    rounding noise makes the sign flip back and forth within a few ulps of the root, it may differ from it by
    those few ulps.

    Parameters
    ----------
    fun : callable
        ``fun(x) -> ndarray`` on an array of the brackets' shape, increasing through the root.
    lo, hi : array_like
        Bracket ends (broadcast together), in the unit of ``x``.
    steps : int
        Halvings of the replayed bisection (as :func:`bisect`'s ``steps``).
    f_lo, f_hi : array_like, optional
        ``fun(lo)`` and ``fun(hi)`` when the caller has them (saves two evaluations).
    max_evals : int, default 200
        Evaluations allowed to the search; if a bracket has not reached adjacent floats by then, the plain
        bisection runs instead.

    Returns
    -------
    ndarray
        What ``bisect(fun, lo, hi, steps=steps, atol=0.0, rtol=0.0, check_bracket=False)`` returns (see above).

    Examples
    --------
    >>> import numpy as np
    >>> f = lambda x: x**2 - 2.0
    >>> lo, hi = np.array([0.0, 1.0]), np.array([2.0, 1.5])
    >>> bool(np.array_equal(bisect_replayed(f, lo, hi, steps=80),
    ...                     bisect(f, lo, hi, steps=80, atol=0.0, rtol=0.0, check_bracket=False)))
    True
    """
    lo, hi = np.broadcast_arrays(np.asarray(lo, dtype=float), np.asarray(hi, dtype=float))
    lo, hi = lo.copy(), hi.copy()
    with np.errstate(all="ignore"):
        f_lo = fun(lo) if f_lo is None else np.broadcast_to(np.asarray(f_lo, dtype=float), lo.shape)
        f_hi = fun(hi) if f_hi is None else np.broadcast_to(np.asarray(f_hi, dtype=float), lo.shape)
    search = _sign_change_small if lo.size <= 16 else _sign_change
    xstar, converged = search(fun, lo, hi, f_lo, f_hi, max_evals)
    if not converged:
        return bisect(fun, lo, hi, steps=steps, atol=0.0, rtol=0.0, check_bracket=False)
    if lo.size <= 16:  # Python floats: cheaper than numpy calls on tiny arrays, the same IEEE operations
        out = np.empty(lo.shape)
        for idx, (a, b, xs) in enumerate(zip(lo.ravel().tolist(), hi.ravel().tolist(), xstar.ravel().tolist(),
                                             strict=True)):
            out.flat[idx] = _replay(a, b, xs, steps)
        return out
    for _ in range(steps):  # _halve's loop with the replayed signs
        mid = 0.5 * (lo + hi)
        up = mid < xstar
        lo = np.where(up, mid, lo)
        hi = np.where(up, hi, mid)
        if np.all(hi - lo <= 0):
            break
    return 0.5 * (lo + hi)


def brent(fun: Callable[[float], float], lo: float, hi: float, *, xtol: float = 1e-15, rtol: float = 4 * EPS) -> float:
    """Scalar root of ``fun`` on ``[lo, hi]`` by Brent's method (scipy ``brentq``), tolerances stated.

    Parameters
    ----------
    fun : callable
        ``fun(x: float) -> float`` with a sign change on ``[lo, hi]``.
    lo, hi : float
        Bracket.
    xtol, rtol : float
        Absolute and relative tolerance of the root (default ``1e-15`` and ``4 ε``).

    Returns
    -------
    float
        The root, within ``xtol + rtol * |root|``.

    Raises
    ------
    EquilibriumError
        If ``fun(lo)`` and ``fun(hi)`` have the same sign (:func:`bracket_error`).

    Notes
    -----
    Brent's method may take up to the square of the bisection count on a wide bracket of a steep function
    (``[0, 5.6e37]`` around a root near ``0.2`` takes 269 iterations); it is given :data:`BRENT_MAXITER`
    iterations, and if it still has not converged the bracket is halved to float resolution (plain
    bisection, which always converges on a sign change: at most about 2,100 halvings of a float64 bracket).
    """
    from scipy.optimize import brentq  # noqa: PLC0415 - scipy.optimize is slow to import; loaded on use

    try:
        return float(brentq(fun, lo, hi, xtol=xtol, rtol=rtol, maxiter=BRENT_MAXITER))
    except ValueError as exc:  # brentq: "f(a) and f(b) must have different signs"
        raise bracket_error("the function", lo, hi) from exc
    except RuntimeError:  # brentq: "Failed to converge after maxiter iterations"
        return _bisect_scalar(fun, float(lo), float(hi), xtol, rtol)


#: Iterations given to Brent's method before :func:`brent` falls back to bisection.
BRENT_MAXITER = 1000


def _bisect_scalar(fun, lo: float, hi: float, xtol: float, rtol: float) -> float:
    """Halve ``[lo, hi]`` (a sign change of ``fun``) until ``hi - lo <= xtol + rtol * |mid|`` or float resolution."""
    flo = fun(lo)
    while True:
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi) or hi - lo <= xtol + rtol * abs(mid):
            return mid
        fmid = fun(mid)
        if fmid == 0:
            return mid
        if (fmid < 0) == (flo < 0):
            lo, flo = mid, fmid
        else:
            hi = mid
