"""Figures of attack regions: λ̃2(δ) like the paper's Fig. 3, λ̂2 / θ heat maps like Fig. 4.

The functions only consume results computed elsewhere (:class:`~stabtools.regions.sets.Lambda2Grid`,
:class:`~stabtools.regions.sets.Region`); they take ``ax=None`` and return the Figure, never ``show()``.
New figures are plain :class:`matplotlib.figure.Figure` objects (no pyplot, hence no backend or global state):
save them with ``fig.savefig(path)``; they display in Jupyter as returned values.
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from stabtools.core.deprecation import renamed_keywords

__all__ = ["lambda2_type1_plot", "type2_heatmap_plot", "lambda2_heatmap_plot", "region_plot", "attack_point_plot",
           "comparison_bar_plot", "boundary_trace_plot", "budget_curve_plot"]


def _as_list(x):
    if x is None:
        return []
    return list(x) if isinstance(x, list | tuple) else [x]


def _axes(ax, n, figsize):
    if ax is None:
        fig = Figure(figsize=figsize)
        axes = fig.subplots(1, n, squeeze=False)
        return fig, list(axes[0])
    return _callers_axes(ax, n)


def _callers_axes(ax, n):
    axes = _as_list(ax) if not hasattr(ax, "plot") else [ax]
    if len(axes) != n:
        raise ValueError(f"ax must hold {n} Axes for {n} panel(s); got {len(axes)}")
    return axes[0].figure, axes


#: Fixed margins of the figures :func:`_panels` lays out [in]: left of each panel (its y tick labels and
#: label), right of the last one, below (x tick labels and label), above (the title), the legend row added
#: below when there is a legend, and each panel's colour bar (gap, width, then its tick labels and label).
#: Chosen from matplotlib's constrained layout of the same figures (0.59-0.77 in left, 0.25-0.32 in top,
#: 0.77-0.80 in below with a legend, colour bar 0.18 in wide at 0.18 in), with room for longer tick labels
#: (7 characters such as ``−0.0025`` left of a panel).
_MARGINS = {"left": 0.95, "right": 0.2, "bottom": 0.55, "top": 0.35, "legend": 0.28,
            "cbar_pad": 0.18, "cbar_width": 0.18, "cbar_labels": 0.8}

#: The figures laid out by :func:`_panels`: their legends go in the reserved row below the panels.
_FIXED: weakref.WeakSet = weakref.WeakSet()


def _panels(ax, n, figsize, *, colorbars: bool = False, legend: bool = False):
    """``n`` side-by-side panels on a new figure at the fixed :data:`_MARGINS` (and, with ``colorbars``, a
    colour-bar axes right of each), or the caller's ``ax``.

    A fixed layout draws the figure once when it is saved without ``bbox_inches="tight"``, and every label
    still lies inside it (tests/test_plotting_regions.py); matplotlib's constrained layout measured every tick
    label on every draw (most of a report figure's cost).  Returns ``(fig, axes, colour-bar axes or None)``.
    """
    if ax is not None:
        fig, axes = _callers_axes(ax, n)
        return fig, axes, None
    m = _MARGINS
    width, height = figsize
    fig = Figure(figsize=figsize)
    _FIXED.add(fig)
    cbar = m["cbar_pad"] + m["cbar_width"] + m["cbar_labels"] if colorbars else 0.0
    cell = (width - (0.0 if colorbars else m["right"])) / n
    panel_w = cell - m["left"] - cbar
    bottom = m["bottom"] + (m["legend"] if legend else 0.0)
    panel_h = height - bottom - m["top"]
    axes, caxes = [], []
    for i in range(n):
        x0 = i * cell + m["left"]
        axes.append(fig.add_axes((x0 / width, bottom / height, panel_w / width, panel_h / height)))
        if colorbars:
            xc = x0 + panel_w + m["cbar_pad"]
            caxes.append(fig.add_axes((xc / width, bottom / height, m["cbar_width"] / width, panel_h / height)))
    return fig, axes, caxes if colorbars else None


def lambda2_type1_plot(curves, regions=None, *, ax=None, ylim=None, clip: float | None = 5.0) -> Figure:
    """λ̃2 against δ (eq. 3.7), one panel per curve, like Fig. 3.

    Parameters
    ----------
    curves : Lambda2Grid or sequence of Lambda2Grid
        Type I grids over δ [1/s] (e.g. ``[-0.5, 1]`` and ``[-4, 5]``).
    regions : Region or sequence of Region, optional
        Matching Type I regions: their ``roots`` (zeros of λ̃2) are marked in red and their ``rdc_breaks``
        (``δ = τk1`` for OVRV) drawn as dashed vertical lines; the region's intervals are shaded.
    ax : Axes or sequence of Axes, optional
    ylim : (lo, hi), optional
        Y limits; by default from the finite values clipped to ``±clip`` around the pole at ``δ = τk1``.
    clip : float or None, default 5.0
        Half-width of the default y range; ``None`` for matplotlib's autoscaling.

    Returns
    -------
    Figure
    """
    curves = _as_list(curves)
    regions = _as_list(regions)
    if regions and len(regions) != len(curves):
        raise ValueError(f"regions must match curves: {len(regions)} regions for {len(curves)} curves")
    fig, axes, _ = _panels(ax, len(curves), (5.0 * len(curves), 3.8), legend=True)
    for i, (a, c) in enumerate(zip(axes, curves, strict=True)):
        d = np.asarray(c.deltas["delta"]).ravel()
        lam = np.asarray(c.lambda2, dtype=float).ravel()
        order = np.argsort(d)
        d, lam = d[order], lam[order]
        shown = lam.copy()
        if clip is not None:
            shown[np.abs(shown) > clip] = np.nan  # break the line at the pole rather than draw a spike
        a.plot(d, shown, color="C0", lw=1.5, label=r"$\tilde\lambda_2(\delta)$")
        a.axhline(0.0, color="0.5", lw=0.8)
        if regions:
            r = regions[i]
            for lo, hi in r.intervals:
                a.axvspan(lo, hi, color="C1", alpha=0.15, lw=0)
            for x in r.rdc_breaks:
                a.axvline(x, color="k", ls="--", lw=1.0)
            if r.roots:
                a.plot(r.roots, np.zeros(len(r.roots)), "o", color="red", ms=6, zorder=5,
                       label=r"$\tilde\lambda_2=0$")
        if ylim is not None:
            a.set_ylim(*ylim)
        a.set_xlim(d[0], d[-1])
        a.set_xlabel(r"$\delta$ [1/s]")
        a.set_ylabel(r"$\tilde\lambda_2$")
        a.set_title(f"{c.model} at v = {c.speed:g} m/s")
    _legend_outside(fig, axes, ncol=2)
    return fig


def type2_heatmap_plot(
    grid,
    regions=None,
    *,
    second=None,
    second_label: str = r"$\hat\lambda_2 - \lambda_2$",
    points: Mapping[str, Sequence[float]] | None = None,
    ax=None,
    cmap: str = "RdBu_r",
) -> Figure:
    """Heat maps of λ̂2 (eq. 4.5) and of the degradation (θ, eq. 4.16) over (δ1, δ2), like Fig. 4.

    Parameters
    ----------
    grid : Lambda2Grid
        A Type II grid with ``deltas["delta1"]`` varying along the last axis and ``deltas["delta2"]``
        along the first (e.g. built from ``delta1=d1[None, :], delta2=d2[:, None]`` with cell centres).
    regions : Region or sequence of Region, optional
        Boundaries drawn on both panels: destabilising (solid) and degrading (dashed) curves.
    second : ndarray, optional
        The second panel's values (default ``grid.degradation``; pass ``closedforms.theta`` for θ itself).
    points : mapping of label to (δ1, δ2), optional
        Points to mark, e.g. ``{"worst": (0.8, -0.7), "stealthiest": (...)}``.
    ax : sequence of two Axes, optional
    second_label : str
        Colour-bar label of the second panel.
    cmap : str, default "RdBu_r"
        Matplotlib colour map (centred on 0).

    Returns
    -------
    Figure
    """
    d1, d2 = np.broadcast_arrays(np.asarray(grid.deltas["delta1"]), np.asarray(grid.deltas["delta2"]))
    panels = [(np.asarray(grid.lambda2, dtype=float), r"$\hat\lambda_2$"),
              (np.asarray(grid.degradation if second is None else second, dtype=float), second_label)]
    fig, axes, caxes = _panels(ax, 2, (11.0, 4.6), colorbars=True, legend=bool(points))
    for k, (a, (z, label)) in enumerate(zip(axes, panels, strict=True)):
        finite = z[np.isfinite(z)]
        lim = float(np.max(np.abs(finite))) if finite.size else 1.0
        mesh = a.pcolormesh(d1, d2, z, cmap=cmap, vmin=-lim, vmax=lim, shading="nearest")
        _colorbar(fig, mesh, a, caxes[k] if caxes else None, label)
        _draw_boundaries(a, regions)
        _mark_points(a, points, legend=False)
        a.set_xlabel(r"$\delta_1$ [-]")
        a.set_ylabel(r"$\delta_2$ [-]")
        a.set_title(f"{label} ({grid.model}, v = {grid.speed:g} m/s)")
    if points:
        _legend_outside(fig, axes[0], ncol=len(points))
    return fig


def lambda2_heatmap_plot(grid, regions=None, *, points: Mapping[str, Sequence[float]] | None = None, ax=None,
                         cmap: str = "RdBu_r") -> Figure:
    """One heat map of λ̂2 over ``(δ1, δ2)`` (the first panel of :func:`type2_heatmap_plot`).

    Parameters
    ----------
    grid : Lambda2Grid
        A two-gain grid (``deltas["delta1"]``, ``deltas["delta2"]``, broadcastable to ``grid.lambda2``).
    regions : Region or sequence of Region, optional
        Boundaries to draw: destabilising (solid) and degrading (dashed).
    points : mapping of label to (δ1, δ2), optional
        Points to mark.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new figure).
    cmap : str, default "RdBu_r"
        Matplotlib colour map (centred on 0).

    Returns
    -------
    Figure
    """
    names = tuple(grid.deltas)
    if len(names) != 2:
        raise ValueError(f"a heat map needs two attack gains; this grid has {len(names)}: {', '.join(names)}")
    d1, d2 = np.broadcast_arrays(np.asarray(grid.deltas[names[0]]), np.asarray(grid.deltas[names[1]]))
    fig, (a,), caxes = _panels(ax, 1, (5.6, 4.6), colorbars=True, legend=bool(points))
    z = np.asarray(grid.lambda2, dtype=float)
    finite = z[np.isfinite(z)]
    lim = float(np.max(np.abs(finite))) if finite.size else 1.0
    mesh = a.pcolormesh(d1, d2, z, cmap=cmap, vmin=-lim, vmax=lim, shading="nearest")
    _colorbar(fig, mesh, a, caxes[0] if caxes else None, r"$\hat\lambda_2$")
    _draw_boundaries(a, regions)
    _mark_points(a, points)
    a.set_xlabel(r"$\delta_1$ [-]")
    a.set_ylabel(r"$\delta_2$ [-]")
    a.set_title(f"{grid.model}, v = {grid.speed:g} m/s")
    return fig


def _colorbar(fig, mesh, a, cax, label: str) -> None:
    """The colour bar of ``a``'s mesh: in the fixed layout's ``cax``, else taken from the caller's axes."""
    if cax is not None:
        fig.colorbar(mesh, cax=cax, label=label)
    else:
        fig.colorbar(mesh, ax=a, label=label)


def _draw_boundaries(a, regions):
    styles = {"destabilizing": "-", "degrading": "--"}
    for r in _as_list(regions):
        for b in r.boundaries:
            pts = np.asarray(b.points)
            a.plot(pts[:, 0], pts[:, 1], color="k", ls=styles.get(r.kind, "-"), lw=1.3)


#: Margin kept between a marked point and the axes' edge, as a fraction of the axis span (a marker of
#: ``ms=11`` on a 4-inch axis is about 2 % of it wide, so 5 % keeps the whole marker inside).
POINT_MARGIN = 0.05


def _pad_to_points(a, points, margin: float = POINT_MARGIN):
    """Widen the axes' limits so every point sits at least ``margin`` of the span inside them."""
    for get, set_, k in ((a.get_xlim, a.set_xlim, 0), (a.get_ylim, a.set_ylim, 1)):
        lo, hi = get()
        pad = margin * (hi - lo)
        vals = [float(xy[k]) for xy in points.values() if np.isfinite(xy[k])]
        if vals:
            set_(min(lo, min(vals) - pad), max(hi, max(vals) + pad))


def _legend_outside(fig, a, ncol: int):
    """The labelled artists of ``a`` (an Axes or a list of them, each label once) in a legend outside the data
    area: in the legend row of a figure :func:`_panels` laid out (or below the axes of a constrained layout),
    else below the (first) caller's axes."""
    seen = {}
    for ax in _as_list(a) if not hasattr(a, "plot") else [a]:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            seen.setdefault(lab, h)
    handles, labels = list(seen.values()), list(seen)
    if not handles:
        return
    a = a if hasattr(a, "plot") else _as_list(a)[0]
    if fig in _FIXED:
        fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 0.0), ncol=ncol, fontsize=8,
                   frameon=False, borderaxespad=0.2)
    elif fig.get_layout_engine() is not None:
        fig.legend(handles, labels, loc="outside lower center", ncol=ncol, fontsize=8, frameon=False)
    else:
        a.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=ncol, fontsize=8,
                 frameon=False)


def _mark_points(a, points, legend: bool = True):
    """Mark labelled ``(x, y)`` points (star, circle, …) inside the axes; their legend outside the data."""
    points = points or {}
    for i, (name, xy) in enumerate(points.items()):
        a.plot([xy[0]], [xy[1]], marker="*os^D"[i % 5], ms=11, color=f"C{(i + 2) % 10}", mec="k", ls="none",
               label=name, zorder=6)
    if points:
        _pad_to_points(a, points)
        if legend:
            _legend_outside(a.figure, a, ncol=len(points))


@renamed_keywords(resolution="n_grid")
def region_plot(region, *, n_grid: int = 201, ax=None) -> Figure:
    """An attack region over its bound box: intervals (1-D) or a membership image and boundaries (2-D).

    Parameters
    ----------
    region : Region
        A Type I (one gain) or Type II (two gains) region.
    n_grid : int, default 201
        Points per axis of the 2-D membership image (``resolution=`` before 0.2, deprecated).
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new figure).

    Returns
    -------
    Figure
    """
    fig, (a,) = _axes(ax, 1, (5.6, 4.0))
    (lo, hi), *rest = region.bounds
    title = f"{region.kind} {region.attack} region, {region.model}, v = {region.speed:g} m/s"
    if region.dimension == 1:
        for i, (a_lo, a_hi) in enumerate(region.intervals):
            a.axvspan(a_lo, a_hi, color="C3", alpha=0.25, lw=0, label="in the region" if i == 0 else None)
        for i, x in enumerate(region.rdc_breaks):
            a.axvline(x, color="k", ls="--", lw=1.0, label="RDC changes sign" if i == 0 else None)
        if region.roots:
            a.plot(region.roots, np.zeros(len(region.roots)), "o", color="red", ms=6, zorder=5, clip_on=False,
                   label="criterion = 0")
        a.axhline(0.0, color="0.5", lw=0.8)
        a.set_xlim(lo, hi)
        a.set_yticks([])
        a.set_xlabel(r"$\delta$ [1/s]")
        if a.get_legend_handles_labels()[0]:
            a.legend(loc="upper left", bbox_to_anchor=(0.0, -0.25), fontsize=8, ncol=3, frameon=False)
    else:
        (lo2, hi2), = rest[:1]
        if region._constraints is not None:
            x = np.linspace(lo, hi, n_grid)
            y = np.linspace(lo2, hi2, n_grid)
            xx, yy = np.meshgrid(x, y)
            inside = region.contains(np.stack([xx, yy], axis=-1))
            a.pcolormesh(xx, yy, inside.astype(float), cmap="Reds", vmin=0.0, vmax=2.5, shading="nearest")
        _draw_boundaries(a, [region])
        a.set_xlim(lo, hi)
        a.set_ylim(lo2, hi2)
        a.set_xlabel(r"$\delta_1$ [-]")
        a.set_ylabel(r"$\delta_2$ [-]")
    a.set_title(title, fontsize=9)
    return fig


def attack_point_plot(solution, region=None, *, ax=None) -> Figure:
    """An attack solution: its gains marked on a region (or grid) plot, else λ2 unattacked vs attacked.

    Parameters
    ----------
    solution : AttackSolution
        A worst-case or stealthiest answer.
    region : Region or Lambda2Grid, optional
        Drawn first (its ``.plot``); the solution's gains are marked on it (one or two gains).
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new figure).

    Returns
    -------
    Figure
    """
    gains = list(solution.delta.values())
    label = f"{solution.objective} ({solution.status})"
    if region is not None and len(gains) in (1, 2):
        fig, (a,) = _axes(ax, 1, (5.6, 4.0))
        region.plot(ax=a)
        xy = (gains[0], 0.0) if len(gains) == 1 else (gains[0], gains[1])
        _mark_points(a, {label: xy})
        return fig
    return comparison_bar_plot({"unattacked": solution.baseline_lambda2, "attacked": solution.lambda2},
                               ylabel=r"$\lambda_2$",
                               title=f"{solution.attack} on {solution.model}, v = {solution.speed:g} m/s: "
                                     + (", ".join(f"{k} = {v:.3g}" for k, v in solution.delta.items()) or "none"),
                               ax=ax)


def comparison_bar_plot(values: Mapping[str, float], *, ylabel: str = "", title: str = "", ax=None) -> Figure:
    """Labelled bars, red where positive (unstable), blue otherwise, with a zero line.

    Parameters
    ----------
    values : mapping of label to float
        Bar heights (non-finite values are drawn as empty bars).
    ylabel : str, optional
        Y-axis label.
    title : str, optional
        Axes title.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new figure).

    Returns
    -------
    Figure
    """
    fig, (a,) = _axes(ax, 1, (4.8, 3.6))
    names = list(values)
    heights = np.array([float(values[k]) if values[k] is not None else np.nan for k in names])
    shown = np.where(np.isfinite(heights), heights, 0.0)
    a.bar(names, shown, color=["C3" if h > 0 else "C0" for h in shown])
    a.axhline(0.0, color="k", lw=0.8)
    a.set_ylabel(ylabel)
    a.set_title(title, fontsize=9)
    a.grid(True, axis="y", alpha=0.3)
    return fig


def boundary_trace_plot(trace, *, ax=None) -> Figure:
    """A traced level curve of λ̂2 in its ``(δ1, δ2)`` bound box.

    Parameters
    ----------
    trace : BoundaryTrace
        From :func:`~stabtools.regions.worstcase.trace_boundary`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new figure).

    Returns
    -------
    Figure
    """
    fig, (a,) = _axes(ax, 1, (5.0, 4.0))
    for i, seg in enumerate(trace.segments):
        a.plot(seg[:, 0], seg[:, 1], color="k", lw=1.5, label=f"{trace.level} level" if i == 0 else None)
    (lo1, hi1), (lo2, hi2) = trace.bounds["delta1"], trace.bounds["delta2"]
    a.set_xlim(lo1, hi1)
    a.set_ylim(lo2, hi2)
    a.set_xlabel(r"$\delta_1$ [-]")
    a.set_ylabel(r"$\delta_2$ [-]")
    a.set_title(f"{trace.model}, v = {trace.speed:g} m/s: λ̂2 = {trace.level_value:.4g}", fontsize=9)
    if trace.segments:
        a.legend(loc="best", fontsize=8)
    a.grid(True, alpha=0.3)
    return fig


def budget_curve_plot(curve, *, ax=None) -> Figure:
    """The minimal destabilising attack budget against the equilibrium speed.

    Parameters
    ----------
    curve : BudgetCurve
        From :func:`~stabtools.regions.worstcase.minimal_budget`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new figure).

    Returns
    -------
    Figure
    """
    fig, (a,) = _axes(ax, 1, (5.0, 3.6))
    a.plot(curve.speeds, curve.budget, "o-", color="C0", ms=4, clip_on=False)
    a.set_xlabel("equilibrium speed v [m/s]")
    a.set_ylabel("minimal budget " + ("r [1/s]" if curve.attack == "type1" else "z [-]"))
    a.set_title(f"{curve.attack} on {curve.model}", fontsize=9)
    a.grid(True, alpha=0.3)
    return fig
