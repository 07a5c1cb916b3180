"""Attack regions for any car-following model, at one equilibrium speed (no closed form needed).

Two sets are computed (eq. 3.16 / 4.14 and 3.18 / 4.15 generalised):

* ``"destabilizing"``: ``{λ2_att > 0} ∩ RDC ∩ bounds``;
* ``"degrading"``:     ``{λ2_att > λ2_baseline} ∩ RDC ∩ bounds`` (baseline: the unattacked vehicle at ``v``).

The attacked gap, β and the pole-free criteria are evaluated by :mod:`stabtools.regions.lambda2grid`.  1-D sets
are exact unions of intervals (:mod:`stabtools.regions.intervals`: sign changes bracketed on a dense grid,
refined by Brent's method; touching roots found at local extrema of ``|g|``); 2-D boundaries are zero level sets
projected onto the exact zero (:mod:`stabtools.regions.boundaries`).

Owns: :class:`Region` and the public region functions (:func:`type1_region`, :func:`type2_region`,
:func:`region`, :func:`region_over_speeds`); re-exports :func:`attacked_lambda2_grid`, :class:`Lambda2Grid`
and :class:`Boundary` so that this module stays the one place to import regions from.
May import: ``core``, ``models``, ``linear`` and :mod:`stabtools.regions.lambda2grid`,
:mod:`~stabtools.regions.intervals`, :mod:`~stabtools.regions.boundaries`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from stabtools.core.deprecation import renamed_keywords
from stabtools.core.display import html_table
from stabtools.core.errors import ParameterError
from stabtools.core.jsonio import jsonable
from stabtools.core.limits import Limits, check_grid
from stabtools.models.laws import CarFollowingModel
from stabtools.regions.boundaries import Boundary, _boundaries_2d
from stabtools.regions.intervals import _intervals_1d
from stabtools.regions.lambda2grid import (
    KINDS,
    VARIABLES,
    Lambda2Grid,
    _attacked,
    _base_params,
    _baseline,
    _Constraints,
    attacked_lambda2_grid,
)

__all__ = [
    "KINDS",
    "VARIABLES",
    "Lambda2Grid",
    "Boundary",
    "Region",
    "attacked_lambda2_grid",
    "type1_region",
    "type2_region",
    "region",
    "region_over_speeds",
]


@dataclass(frozen=True)
class Region:
    """An attack region of one attack class at one equilibrium speed.

    Parameters
    ----------
    params : dict
        Model parameters the region was computed with.
    _constraints : object, optional
        Private: the compiled constraint functions behind :meth:`contains` (not compared, not serialised).

    Attributes
    ----------
    attack : str
        ``"type1"`` or ``"type2"``.
    model : str
        Attacked model name.
    speed : float
        Equilibrium speed [m/s].
    kind : str
        ``"destabilizing"`` or ``"degrading"``.
    variables : tuple of str
        ``("delta",)`` or ``("delta1", "delta2")``.
    bounds : tuple of (lo, hi)
        The bound box (``Λ`` of eq. 2.7 / ``Υ1 × Υ2`` of eq. 2.11).
    baseline_lambda2, baseline_gap : float
        Unattacked λ2 and gap [m] at ``speed``.
    intervals : tuple of (lo, hi)
        1-D: the region as a union of intervals (closures; shared endpoints are touching roots).
    touch_points : tuple of float
        1-D: double roots of the criterion inside the region's closure (excluded points).
    roots : tuple of float
        1-D: every zero of the criterion in the bounds where it is defined, RDC or equilibrium or not
        (for OVRV both zeros of eq. 3.8, as marked in Fig. 3).
    rdc_breaks : tuple of float
        1-D: where an RDC constraint changes sign (e.g. ``δ = τk1``).
    boundaries : tuple of Boundary
        2-D: boundary polylines inside the box.
    area_fraction : float
        Fraction of the bound box in the region (1-D exact; 2-D from a cell-centred grid).
    n_grid : int
        Grid size used.
    """

    attack: str
    model: str
    speed: float
    kind: str
    variables: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    baseline_lambda2: float
    baseline_gap: float
    intervals: tuple[tuple[float, float], ...] = ()
    touch_points: tuple[float, ...] = ()
    roots: tuple[float, ...] = ()
    rdc_breaks: tuple[float, ...] = ()
    boundaries: tuple[Boundary, ...] = ()
    area_fraction: float = 0.0
    n_grid: int = 0
    params: dict = field(default_factory=dict)
    _constraints: _Constraints | None = field(default=None, repr=False, compare=False)

    @property
    def dimension(self) -> int:
        """Number of attack variables (1: Type I, 2: Type II)."""
        return len(self.variables)

    @property
    def empty(self) -> bool:
        """No attack of the bound box is in the region."""
        return self.area_fraction == 0.0 and not self.intervals

    def contains(self, points: ArrayLike) -> np.ndarray:
        """Membership of attack values, vectorised.

        Parameters
        ----------
        points : array_like
            1-D regions: any shape of δ values; 2-D regions: shape ``(..., 2)`` of ``(δ1, δ2)``.

        Returns
        -------
        ndarray of bool
        """
        pts = np.asarray(points, dtype=float)
        if self.dimension == 1:
            pts = pts[..., None]
        elif pts.shape[-1:] != (self.dimension,):
            raise ParameterError(f"points must have shape (..., {self.dimension}); got {pts.shape}")
        inside = np.ones(pts.shape[:-1], dtype=bool)
        for i, (lo, hi) in enumerate(self.bounds):
            inside &= (pts[..., i] >= lo) & (pts[..., i] <= hi)
        return inside & self._constraints.member(pts)

    def to_dict(self) -> dict:
        """Strict-JSON-ready dict of the region (lists and floats only).

        Returns
        -------
        dict
            ``attack, model, speed [m/s], kind, variables, bounds, baseline_lambda2, baseline_gap [m], intervals,
            touch_points, roots, rdc_breaks, boundaries, area_fraction, n_grid, params``, through
            :func:`stabtools.core.jsonio.jsonable` (non-finite numbers as ``None``).
        """
        return jsonable(self.to_json())

    def to_json(self) -> dict:
        """The same dict as :meth:`to_dict` (kept for earlier callers; ``to_dict`` is the documented name).

        Returns
        -------
        dict
            See :meth:`to_dict`.
        """
        return {
            "attack": self.attack,
            "model": self.model,
            "speed": self.speed,
            "kind": self.kind,
            "variables": list(self.variables),
            "bounds": [list(b) for b in self.bounds],
            "baseline_lambda2": self.baseline_lambda2,
            "baseline_gap": self.baseline_gap,
            "intervals": [list(i) for i in self.intervals],
            "touch_points": list(self.touch_points),
            "roots": list(self.roots),
            "rdc_breaks": list(self.rdc_breaks),
            "boundaries": [b.to_json() for b in self.boundaries],
            "area_fraction": self.area_fraction,
            "n_grid": self.n_grid,
            "params": {k: float(v) for k, v in self.params.items()},
        }

    def _repr_html_(self) -> str:
        rows = [("model", self.model), ("speed [m/s]", self.speed),
                ("bounds", " × ".join(f"[{lo:g}, {hi:g}]" for lo, hi in self.bounds)),
                ("unattacked λ2", self.baseline_lambda2), ("area fraction", self.area_fraction)]
        if self.dimension == 1:
            rows.append(("intervals", "; ".join(f"[{lo:.6g}, {hi:.6g}]" for lo, hi in self.intervals) or "empty"))
            rows.append(("zeros of the criterion", self.roots))
        else:
            rows.append(("boundary curves", len(self.boundaries)))
        return html_table(f"{self.kind} {self.attack} region ({', '.join(self.variables)})", rows, digits=6)

    @renamed_keywords(resolution="n_grid")
    def plot(self, ax=None, *, n_grid: int = 201):
        """The region over its bound box: shaded intervals (Type I) or a membership image with boundaries.

        Drawn by :func:`stabtools.plotting.regions.region_plot`.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw the region on (default: a new figure).
        n_grid : int, default 201
            Points per axis of the 2-D membership image (``resolution=`` before 0.2, deprecated).

        Returns
        -------
        matplotlib.axes.Axes
            The axes holding the membership image of the region.

        Examples
        --------
        >>> from stabtools import ovrv, type1_region
        >>> ax = type1_region(ovrv(), 15.0, (-0.5, 1.0)).plot()
        >>> tuple(float(x) for x in ax.get_xlim())
        (-0.5, 1.0)
        """
        from stabtools.plotting.regions import region_plot

        fig = region_plot(self, n_grid=n_grid, ax=ax)
        return ax if ax is not None else fig.axes[0]

    def _repr_markdown_(self) -> str:
        head = (f"**{self.kind} {self.attack} region** of `{self.model}` at v = {self.speed:g} m/s "
                f"(baseline λ2 = {self.baseline_lambda2:.6g}); bounds "
                + " × ".join(f"[{lo:g}, {hi:g}]" for lo, hi in self.bounds)
                + f"; area fraction {self.area_fraction:.4f}\n\n")
        if self.dimension == 1:
            rows = "\n".join(f"| {lo:.10g} | {hi:.10g} |" for lo, hi in self.intervals) or "| (empty) | |"
            return head + "| from δ | to δ |\n|---|---|\n" + rows + "\n"
        rows = "\n".join(f"| {b.constraint} | {len(b.points)} | ({b.points[0][0]:.4g}, {b.points[0][1]:.4g})"
                         f" → ({b.points[-1][0]:.4g}, {b.points[-1][1]:.4g}) |" for b in self.boundaries)
        table = "| boundary | vertices | from → to |\n|---|---|---|\n"
        return head + table + (rows or "| (none) | | |") + "\n"


# -- public region functions ------------------------------------------------------------------------


def _check_bounds(bounds, variables, attack) -> tuple[tuple[float, float], ...]:
    try:
        pairs = tuple((float(lo), float(hi)) for lo, hi in bounds)
    except (TypeError, ValueError):
        raise ParameterError(
            f"bounds for {attack} must be {len(variables)} (lo, hi) pair(s); got {bounds!r}") from None
    if len(pairs) != len(variables):
        raise ParameterError(
            f"bounds for {attack} must be {len(variables)} (lo, hi) pair(s); got {len(pairs)}")
    for name, (lo, hi) in zip(variables, pairs, strict=True):
        # the wording of :func:`stabtools.regions.worstcase.parse_bounds` (the CLI checks a region's box here)
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise ParameterError(f"The '{name}' bound must be finite. Got ({lo!r}, {hi!r}) instead.")
        if not lo < hi:
            raise ParameterError(f"The '{name}' bound of a region must have lo < hi. Got ({lo!r}, {hi!r}) instead.")
        if name in ("delta1", "delta2") and lo <= -1:
            raise ParameterError(f"The '{name}' bound of a {attack} attack must be > -1. Got {lo!r} instead.")
    return pairs


def _setup(model, attack, speed, kind, params):
    if kind not in KINDS:
        raise ParameterError(f"unknown region kind '{kind}'; choose from {', '.join(KINDS)}")
    attacked = _attacked(model, attack)
    values = _base_params(attacked, params)
    speed = float(speed)
    gap0, lam0 = _baseline(attacked, speed, values)
    cons = _Constraints(attacked, speed, values, kind, lam0)
    used = {k: v for k, v in values.items() if k not in VARIABLES[attacked.attack]}
    return attacked, cons, gap0, lam0, used


def type1_region(
    model: CarFollowingModel,
    speed: float,
    bounds: tuple[float, float] = (-0.5, 1.0),
    *,
    kind: str = "destabilizing",
    params: Mapping | None = None,
    n_grid: int = 2001,
    limits: Limits | None = None,
) -> Region:
    """The Type I attack set in ``δ`` [1/s] at speed ``speed`` [m/s] (eq. 3.16 / 3.21, any model).

    Parameters
    ----------
    model : CarFollowingModel
        Unattacked model (or its Type I transform).
    speed : float
        Equilibrium speed [m/s].
    bounds : (lo, hi)
        ``Λ`` (eq. 2.7 uses ``(−r, r)``).
    kind : {"destabilizing", "degrading"}
    params : mapping, optional
        Model parameters.
    n_grid : int
        Grid used to bracket roots (roots are then exact to ~1e-15).
    limits : Limits, optional
        Resource limits; ``n_grid`` is checked against ``max_grid_points`` before work starts.

    Returns
    -------
    Region
        With exact ``intervals``; for OVRV ``[max(δ*, lo), min(hi, τk1))`` (destabilising).

    Raises
    ------
    ParameterError
        For bad bounds, an unknown ``kind`` or ``n_grid`` above the limits.

    Examples
    --------
    >>> from stabtools import ovrv, type1_region
    >>> reg = type1_region(ovrv(), 15.0, (-0.5, 1.0))
    >>> [(round(lo, 4), round(hi, 4)) for lo, hi in reg.intervals]      # [δ*, τ k1)
    [(-0.1067, 0.125)]
    >>> reg.contains([0.0, 0.2]).tolist()
    [True, False]
    """
    n_grid = check_grid("n_grid", n_grid, dimensions=1, limits=limits, command="type1_region")
    attacked, cons, gap0, lam0, used = _setup(model, "type1", speed, kind, params)
    (lo, hi), = _check_bounds([bounds], ("delta",), "type1")
    intervals, touches, roots, rdc_breaks = _intervals_1d(cons, lo, hi, int(n_grid))
    frac = sum(b - a for a, b in intervals) / (hi - lo)
    return Region("type1", attacked.name, float(speed), kind, ("delta",), ((lo, hi),), lam0, gap0, intervals,
                  touches, roots, rdc_breaks, (), float(frac), int(n_grid), used, cons)


def type2_region(
    model: CarFollowingModel,
    speed: float,
    bounds: tuple[tuple[float, float], tuple[float, float]] = ((-0.99, 1.0), (-0.99, 1.0)),
    *,
    kind: str = "destabilizing",
    params: Mapping | None = None,
    n_grid: int = 201,
    limits: Limits | None = None,
) -> Region:
    """The Type II attack set in ``(δ1, δ2)`` at speed ``speed`` [m/s] (eq. 4.14 / 4.18, any model).

    Parameters
    ----------
    model : CarFollowingModel
        Unattacked model (or its Type II transform).
    speed : float
        Equilibrium speed [m/s].
    kind : {"destabilizing", "degrading"}
        ``λ̂2 > 0`` (eq. 4.14) or ``λ̂2 > λ2`` of the unattacked model (eq. 4.18).
    params : mapping, optional
        Model parameters.
    bounds : ((lo1, hi1), (lo2, hi2))
        ``Υ1 × Υ2`` (eq. 2.11); lower bounds must be > −1 (eq. 4.4).
    n_grid : int
        Grid points per axis for the contour and the area fraction.
    limits : Limits, optional
        Resource limits; ``n_grid²`` is checked against ``max_grid_points`` before work starts.

    Returns
    -------
    Region
        With ``boundaries`` (polylines on the exact zero sets), ``contains`` and ``area_fraction``.

    Raises
    ------
    ParameterError
        For bounds outside ``δj > −1``, an unknown ``kind`` or ``n_grid²`` above the limits.

    Examples
    --------
    >>> from stabtools import ovrv, type2_region
    >>> reg = type2_region(ovrv(), 15.0, ((-0.3, 0.8), (-0.7, 0.8)), kind="degrading", n_grid=41)
    >>> reg.variables, len(reg.boundaries) >= 1
    (('delta1', 'delta2'), True)
    >>> reg.contains([[0.5, -0.5], [0.0, 0.5]]).tolist()
    [True, False]
    """
    n_grid = check_grid("n_grid", n_grid, dimensions=2, limits=limits, command="type2_region")
    attacked, cons, gap0, lam0, used = _setup(model, "type2", speed, kind, params)
    box = _check_bounds(bounds, ("delta1", "delta2"), "type2")
    boundaries, frac = _boundaries_2d(cons, box, int(n_grid))
    return Region("type2", attacked.name, float(speed), kind, ("delta1", "delta2"), box, lam0, gap0,
                  boundaries=boundaries, area_fraction=frac, n_grid=int(n_grid), params=used,
                  _constraints=cons)


def region(model: CarFollowingModel, attack: str, speed: float, bounds=None, **kwargs) -> Region:
    """Dispatch to :func:`type1_region` or :func:`type2_region` by attack name.

    Parameters
    ----------
    model : CarFollowingModel
    attack : {"type1", "type2"}
    speed : float
        Equilibrium speed [m/s].
    bounds : tuple, optional
        ``(lo, hi)`` for Type I (default ``(-0.5, 1.0)``), ``((lo1, hi1), (lo2, hi2))`` for Type II (default
        ``((-0.99, 1.0), (-0.99, 1.0))``).
    **kwargs
        ``kind``, ``params``, ``n_grid`` of the function dispatched to.

    Returns
    -------
    Region
    """
    if attack == "type1":
        return type1_region(model, speed, bounds if bounds is not None else (-0.5, 1.0), **kwargs)
    if attack == "type2":
        box = bounds if bounds is not None else ((-0.99, 1.0), (-0.99, 1.0))
        return type2_region(model, speed, box, **kwargs)
    raise ParameterError(f"unknown attack '{attack}' for regions; choose from type1, type2")


def region_over_speeds(
    model: CarFollowingModel, attack: str, speeds: Sequence[float] | ArrayLike, bounds=None, **kwargs
) -> tuple[Region, ...]:
    """One :class:`Region` per equilibrium speed (e.g. to see how Ω moves with speed for IDM).

    Parameters
    ----------
    model, attack, bounds, **kwargs
        As for :func:`region`.
    speeds : array_like
        Equilibrium speeds [m/s].

    Returns
    -------
    tuple of Region
        One per speed, in order.
    """
    return tuple(region(model, attack, float(v), bounds, **kwargs) for v in np.atleast_1d(speeds))
