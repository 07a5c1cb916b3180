"""1-D attack sets as exact unions of intervals (Type I, ``δ`` [1/s]).

Each constraint function of :class:`~stabtools.regions.lambda2grid._Constraints` is sampled on a dense grid;
sign changes are bracketed there and refined with :func:`stabtools.core.roots.brent` (``xtol = 1e-15``,
``rtol = 4 ε``); touching (double) roots are found at local extrema of ``|g|``; where the attacked equilibrium
stops existing the break is narrowed to float resolution by vectorised multisection (:func:`_exist_breaks`).

Owns: :func:`_intervals_1d` and its root helpers.
May import: ``core``, ``models``, ``linear`` and :mod:`stabtools.regions.lambda2grid`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.optimize import minimize_scalar

from stabtools.core.roots import EPS, brent
from stabtools.regions.lambda2grid import CONSTRAINTS, _Constraints

__all__: list[str] = []

_XTOL, _RTOL = 1e-15, 4 * EPS  # tolerances of every refined root


def _scalar(fun: Callable, name: str) -> Callable[[float], float]:
    def f(x: float) -> float:
        return float(fun(np.array([[x]]))[0][name][0])

    return f


def _touching_root(f: Callable[[float], float], a: float, b: float, scale: float):
    """A double root of ``f`` in ``[a, b]`` (local extremum with |f| at rounding level), or None."""
    h = 1e-6 * max(1.0, abs(a), abs(b))

    def df(t):
        return (f(t + h) - f(t - h)) / (2 * h)

    da, db = df(a), df(b)
    if not (np.isfinite(da) and np.isfinite(db)) or da * db > 0:
        return None
    c = brent(df, a, b, xtol=_XTOL, rtol=_RTOL) if da * db < 0 else (a if da == 0 else b)
    return c if abs(f(c)) <= 1e-11 * max(scale, 1e-300) else None


def _roots_1d(f, x, y, scale):
    """Sign changes (Brent) and touching roots of one sampled function."""
    roots, touches = [], []
    finite = np.isfinite(y)
    nonzero = finite & (y != 0)
    before = np.concatenate([[False], nonzero[:-1]])
    after = np.concatenate([nonzero[1:], [False]])
    # An exact zero is a root where it borders a non-zero value: a run of zeros (a constraint identically 0,
    # e.g. OVM's β2 = ∂f/∂Δv) contributes only its ends, not one root per grid point.
    for i in np.flatnonzero(finite & (y == 0) & (before | after)):
        roots.append(float(x[i]))
    both = finite[:-1] & finite[1:]
    for i in np.flatnonzero(both & (y[:-1] * y[1:] < 0)):
        roots.append(brent(f, x[i], x[i + 1], xtol=_XTOL, rtol=_RTOL))
    ay = np.abs(y)
    inner = np.flatnonzero(finite[1:-1] & finite[:-2] & finite[2:]) + 1
    for i in inner:
        if y[i] == 0 or y[i - 1] * y[i] <= 0 or y[i] * y[i + 1] <= 0:
            continue
        if not (ay[i] <= ay[i - 1] and ay[i] <= ay[i + 1]):
            continue
        curv = y[i + 1] - 2 * y[i] + y[i - 1]
        vertex = y[i] - (y[i + 1] - y[i - 1]) ** 2 / (8 * curv) if curv != 0 else y[i]
        if np.sign(vertex) == np.sign(y[i]) and abs(vertex) > 1e-6 * scale:
            continue
        c = _touching_root(f, x[i - 1], x[i + 1], scale)
        if c is not None:
            touches.append(c)
            continue
        e = _extremum(f, x[i - 1], x[i + 1])  # two close simple roots between grid points?
        if np.sign(f(e)) != np.sign(y[i]):
            roots += [brent(f, x[i - 1], e, xtol=_XTOL, rtol=_RTOL),
                      brent(f, e, x[i + 1], xtol=_XTOL, rtol=_RTOL)]
    return roots, touches


def _extremum(f, a, b):
    sa = np.sign(f(0.5 * (a + b)))
    res = minimize_scalar(lambda t: sa * f(t), bounds=(a, b), method="bounded", options={"xatol": 1e-14})
    return float(res.x)


def _exist_breaks(cons, x, exists):
    """Where the attacked equilibrium starts or stops existing between grid points.

    Each change is narrowed to float resolution by multisection: every round evaluates the existence at
    :data:`_SECTIONS` − 1 interior points of the bracket at once (one vectorised equilibrium solve) and keeps
    the sub-interval holding the first change, i.e. ``log2(_SECTIONS)`` halvings per solve; at most
    :data:`_BREAK_HALVINGS` halvings' worth of rounds.  The returned end is the last point where the
    equilibrium exists.
    """
    out = []
    for i in np.flatnonzero(exists[:-1] != exists[1:]):
        ea = bool(exists[i])
        a, b = float(x[i]), float(x[i + 1])
        for _ in range(-(-_BREAK_HALVINGS // _SECTION_BITS)):
            inner = np.unique(a + (b - a) * (np.arange(1, _SECTIONS) / _SECTIONS))
            inner = inner[(inner > a) & (inner < b)]
            if inner.size == 0:  # a and b are adjacent floats
                break
            other = np.asarray(cons.exists(inner[:, None]), dtype=bool) != ea
            j = int(np.argmax(other)) if np.any(other) else inner.size
            a, b = (float(inner[j - 1]) if j > 0 else a), (float(inner[j]) if j < inner.size else b)
        out.append(a if ea else b)
    return out


#: Sub-intervals per multisection round of :func:`_exist_breaks` (``2 ** _SECTION_BITS``).
_SECTION_BITS = 6
_SECTIONS = 2 ** _SECTION_BITS
#: Halvings' worth of multisection per existence break (the bracket shrinks by ``2 ** -80`` or to resolution).
_BREAK_HALVINGS = 80


def _cluster_noise(f, roots, touches, width, scale):
    """Pairs of criterion roots that are rounding noise around a double root become one touching root."""
    roots = sorted(roots)
    keep, i = [], 0
    while i < len(roots):
        if i + 1 < len(roots) and roots[i + 1] - roots[i] < 1e-6 * width and \
                abs(f(0.5 * (roots[i] + roots[i + 1]))) <= 1e-11 * scale:
            touches.append(0.5 * (roots[i] + roots[i + 1]))
            i += 2
            continue
        keep.append(roots[i])
        i += 1
    return keep, touches


def _intervals_1d(cons: _Constraints, lo: float, hi: float, n_grid: int):
    x = np.linspace(lo, hi, n_grid)
    vals, exists = cons(x[:, None])
    width = hi - lo
    breaks, roots, rdc_breaks, touches = [], [], [], []
    for name in CONSTRAINTS:
        y = vals[name]
        scale = float(np.nanmax(np.abs(y))) if np.any(np.isfinite(y)) else 1.0
        f = _scalar(cons, name)
        r, t = _roots_1d(f, x, y, scale)
        if name == "criterion":
            r, t = _cluster_noise(f, r, t, width, scale)
            roots += r
            touches += t
        else:
            rdc_breaks += r + t
        breaks += r + t
    breaks += _exist_breaks(cons, x, exists)
    edges = sorted({lo, hi, *[b for b in breaks if lo < b < hi]})
    intervals: list[tuple[float, float]] = []
    touch_set = set(touches)
    pieces = [(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True) if b > a]
    inside = cons.member(np.array([[0.5 * (a + b)] for a, b in pieces])) if pieces else []
    for (a, b), member in zip(pieces, inside, strict=True):
        if bool(member):
            if intervals and intervals[-1][1] == a and a not in touch_set:
                intervals[-1] = (intervals[-1][0], b)
            else:
                intervals.append((a, b))
    in_region = tuple(sorted(t for t in touches if any(i0 <= t <= i1 for i0, i1 in intervals)))
    return (tuple(intervals), in_region, tuple(sorted(roots + touches)), tuple(sorted(rdc_breaks)))

