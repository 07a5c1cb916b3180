"""Figures of simulations: speed-coloured space-time diagrams (Figs 6, 8), fundamental diagrams (Figs 7, 9), speed std.

The functions only consume results (:class:`~stabtools.sim.results.SimulationResult`,
:class:`~stabtools.sim.metrics.FundamentalDiagram`); they take ``ax=None`` and return the Figure, never
``show()``.
New figures are plain :class:`matplotlib.figure.Figure` objects (no pyplot, hence no backend or global state):
save them with ``fig.savefig(path)``.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

__all__ = ["CLASS_COLORS", "space_time_plot", "fundamental_diagram_plot", "speed_std_plot", "collision_plot"]

#: Colours of the paper's trajectory figures: green HDV, blue ACC, red attacked ACC.
CLASS_COLORS = {"HDV": "tab:green", "ACC": "tab:blue", "attacked ACC": "tab:red"}


def _axes(ax, figsize=(6.4, 4.0)):
    if ax is None:
        fig = Figure(figsize=figsize)
        return fig, fig.add_subplot(1, 1, 1)
    return ax.figure, ax


#: Colour map of the speed-coloured space-time images: red slow (jams), green fast.
SPEED_CMAP = "RdYlGn"


def _shown_end(result, scenario: int) -> int:
    """Number of recorded states drawn for one ring: all, or up to and including its collision."""
    t = result.times
    if result.collided[scenario]:
        return int(np.searchsorted(t, result.collision_time[scenario], side="right"))
    return t.size


def speed_field(result, *, scenario: int = 0, n_grid: int = 240) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ring's speed as a time × position field: each recorded state's vehicle speeds, interpolated
    linearly (and periodically, across the wrap) between consecutive vehicles along the ring.

    Parameters
    ----------
    result : SimulationResult
        A simulation with trajectories (``simulate(..., record_every=...)``).
    scenario : int, default 0
        Ring of the batch.
    n_grid : int, default 240
        Number of position cells along the ring (cell centres ``(k + ½) L / n_grid``).

    Returns
    -------
    times : ndarray (T,)
        Recorded times [s].
    positions : ndarray (n_grid,)
        Cell centres along the ring [m], in ``[0, L)``.
    speed : ndarray (T, n_grid)
        Speed [m/s] at each cell and time; NaN after the ring's collision (the state is not physical).

    Raises
    ------
    ValueError
        If the result holds no trajectories or ``n_grid < 2``.
    """
    if result.position is None or result.speed is None:
        raise ValueError("the result has no trajectories; simulate with record_every=...")
    if int(n_grid) < 2:
        raise ValueError(f"n_grid: need at least 2 position cells, got {n_grid!r}")
    length = float(result.rings[scenario].length)
    x = (np.arange(int(n_grid)) + 0.5) * length / int(n_grid)
    t = np.asarray(result.times, dtype=float)
    field = np.full((t.size, x.size), np.nan)
    pos = np.mod(result.position[scenario], length)
    vel = result.speed[scenario]
    for k in range(_shown_end(result, scenario)):
        order = np.argsort(pos[k])
        field[k] = np.interp(x, pos[k][order], vel[k][order], period=length)
    return t, x, field


def _speed_image(ax, t, x, field, *, vmin, vmax, cmap):
    """Draw ``field`` (time × position) as an image on ``ax``: time along x, position along y."""
    dt = np.diff(t)
    if t.size > 1 and np.allclose(dt, dt[0], rtol=1e-6):
        half, dx = 0.5 * dt[0], x[1] - x[0]
        return ax.imshow(field.T, origin="lower", aspect="auto", interpolation="nearest", cmap=cmap, vmin=vmin,
                         vmax=vmax, extent=(t[0] - half, t[-1] + half, x[0] - 0.5 * dx, x[-1] + 0.5 * dx))
    return ax.pcolormesh(t, x, field.T, shading="nearest", cmap=cmap, vmin=vmin, vmax=vmax, rasterized=True)


#: Smallest colour range of the speed images [m/s]: narrower data ranges are widened about their middle, so
#: a nearly uniform flow stays one colour instead of showing round-off as contrast.
MIN_SPEED_RANGE = 2.0


def _speed_limits(result, scenarios) -> tuple[float, float]:
    """Colour range [m/s]: the smallest to the largest speed drawn (rings up to their collision), at least
    :data:`MIN_SPEED_RANGE` wide and never below 0."""
    lo, hi = np.inf, -np.inf
    for b in scenarios:
        v = result.speed[b][:_shown_end(result, b)]
        if v.size and np.isfinite(v).any():
            lo, hi = min(lo, float(np.nanmin(v))), max(hi, float(np.nanmax(v)))
    if not np.isfinite(lo):
        return 0.0, MIN_SPEED_RANGE
    if hi - lo < MIN_SPEED_RANGE:
        mid = 0.5 * (lo + hi)
        lo, hi = mid - 0.5 * MIN_SPEED_RANGE, mid + 0.5 * MIN_SPEED_RANGE
        if lo < 0:
            lo, hi = 0.0, MIN_SPEED_RANGE
    return lo, hi


def _draw_trajectories(ax, result, scenario: int, colors, linewidth: float, dashed: bool) -> list:
    """Trajectories of the vehicle classes in ``colors`` (class label → colour) and the collision (×).

    Returns one legend handle per drawn class and one for the collision.
    """
    ring = result.rings[scenario]
    t, pos = result.times, result.position[scenario]
    end = _shown_end(result, scenario)
    wrapped = np.mod(pos[:end], ring.length)
    handles = {}
    for i, label in enumerate(ring.labels):
        if label not in colors:
            continue
        y = wrapped[:, i].copy()
        y[1:][np.diff(y) < -0.5 * ring.length] = np.nan  # break the line where it wraps around
        line, = ax.plot(t[:end], y, color=colors[label], lw=linewidth, ls=(0, (2, 1.5)) if dashed else "-")
        if label not in handles:
            line.set_label(f"{label} trajectory" if dashed else label)
            handles[label] = line
    out = [handles[lab] for lab in colors if lab in handles]
    for c in result.collisions:
        if c.scenario == scenario:
            j = min(int(np.searchsorted(t, c.time)), t.size - 1)
            mark, = ax.plot([c.time], [np.mod(pos[j, c.follower], ring.length)], "x", color="k", ms=9, mew=2,
                            clip_on=False, zorder=6)
            if len(out) == len(handles):
                mark.set_label("collision")
                out.append(mark)
    return out


def space_time_plot(result, *, scenario: int = 0, ax=None, style: str = "speed", n_grid: int = 240,
                    vmin: float | None = None, vmax: float | None = None, cmap: str = SPEED_CMAP,
                    overlay=("attacked ACC",), colorbar: bool = True, legend: bool = True,
                    linewidth: float = 0.6) -> Figure:
    """Space-time diagram of one ring (Figs 6, 8): position along the ring (mod ``L``) against time.

    ``style="speed"`` (default) draws the speed-coloured image of :func:`speed_field`, as in ring-road
    experiments: stop-and-go waves show as red bands travelling backwards; the trajectories of the ``overlay``
    vehicle classes are drawn on it as thin dashed black lines and a collision as a black × (the image stops
    there).  ``style="lines"`` draws one line per vehicle instead (green HDV, blue ACC, red attacked ACC).
    The legend sits above the axes, never on the data.  Needs trajectories (``simulate(..., record_every=...)``).

    Parameters
    ----------
    result : SimulationResult
        A simulation with trajectories.
    scenario : int, default 0
        Ring of the batch to draw.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new figure).
    style : {"speed", "lines"}, default "speed"
        Speed-coloured image or one trajectory line per vehicle.
    n_grid : int, default 240
        Position cells of the image (see :func:`speed_field`).
    vmin, vmax : float, optional
        Colour range [m/s]; default the smallest to the largest speed drawn, widened to at least
        :data:`MIN_SPEED_RANGE`.
    cmap : str, default SPEED_CMAP ("RdYlGn")
        Matplotlib colour map of the speed.
    overlay : sequence of str, default ("attacked ACC",)
        Vehicle classes (``Ring.labels``) whose trajectories are drawn on the image.
    colorbar : bool, default True
        Add a colour bar (speed [m/s]) beside the axes.
    legend : bool, default True
        Add the legend (above the axes).
    linewidth : float, default 0.6
        Line width [pt].

    Returns
    -------
    matplotlib.figure.Figure
        The figure holding the axes: the image (or lines), its colour bar, overlays and legend.

    Raises
    ------
    ValueError
        If the result holds no trajectories or ``style`` is unknown.

    Examples
    --------
    >>> from stabtools import mixed_ring, simulate
    >>> res = simulate(mixed_ring(10, 400.0, acc_every=5), duration=20.0, record_every=1.0)
    >>> fig = space_time_plot(res)
    >>> fig.axes[0].get_ylabel(), len(fig.axes[0].images)
    ('position on the ring [m]', 1)
    """
    if result.position is None:
        raise ValueError("the result has no trajectories; simulate with record_every=...")
    if style not in ("speed", "lines"):
        raise ValueError(f"style: must be 'speed' or 'lines', got {style!r}")
    fig, ax = _axes(ax)
    ring = result.rings[scenario]
    t = result.times
    if style == "speed":
        lo, hi = _speed_limits(result, [scenario])
        tt, x, field = speed_field(result, scenario=scenario, n_grid=n_grid)
        img = _speed_image(ax, tt, x, field, vmin=lo if vmin is None else vmin, vmax=hi if vmax is None else vmax,
                           cmap=cmap)
        if colorbar:
            fig.colorbar(img, ax=ax, label="speed [m/s]")
        handles = _draw_trajectories(ax, result, scenario, dict.fromkeys(overlay, "k"), linewidth, dashed=True)
    else:
        handles = _draw_trajectories(ax, result, scenario, CLASS_COLORS, linewidth, dashed=False)
    if legend and handles:
        ax.legend(handles=handles, loc="lower left", bbox_to_anchor=(0.0, 1.01), ncol=len(handles),
                  fontsize="small", frameon=False, borderaxespad=0.0)
    ax.set_xlim(t[0], t[-1])
    ax.set_ylim(0, ring.length)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position on the ring [m]")
    return fig


def space_time_grid_plot(result, labels, *, title: str = "", cols: int | None = None, n_grid: int = 240,
                         cmap: str = SPEED_CMAP, overlay=("attacked ACC",)) -> Figure:
    """Speed-coloured space-time images of every ring of a batch, one panel each, one shared colour scale.

    The colour bar (speed [m/s]; one range over all rings, so panels compare) sits right of the panels and the
    legend below them, outside every axes.  Panels share the time axis; each keeps its ring's length (rings of
    one length share the position axis too).  The layout is fixed (margins in inches), so the figure is drawn
    once when saved, without ``bbox_inches="tight"``; every label lies inside the figure.

    Parameters
    ----------
    result : SimulationResult
        A batch simulation with trajectories.
    labels : sequence of str
        Panel title per ring (one per scenario of the batch, in order).
    title : str, optional
        Figure title.
    cols : int, optional
        Panels per row (default 2 for up to 4 rings, else 5).
    n_grid : int, default 240
        Position cells of each image.
    cmap : str, default SPEED_CMAP ("RdYlGn")
        Matplotlib colour map of the speed.
    overlay : sequence of str, default ("attacked ACC",)
        Vehicle classes whose trajectories are drawn on the images.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per ring (unused grid cells hidden), the shared colour bar and the figure legend.

    Raises
    ------
    ValueError
        If ``labels`` does not match the batch or the result has no trajectories.

    Examples
    --------
    >>> from stabtools import mixed_ring, simulate
    >>> res = simulate([mixed_ring(10, 400.0, acc_every=5)] * 2, duration=20.0, record_every=1.0)
    >>> fig = space_time_grid_plot(res, ["a", "b"])
    >>> sum(len(a.images) for a in fig.axes)
    2
    """
    n = len(labels)
    if n != result.batch:
        raise ValueError(f"labels: need one per ring ({result.batch}), got {n}")
    if result.position is None:
        raise ValueError("the result has no trajectories; simulate with record_every=...")
    cols = int(cols) if cols else min(n, 5 if n > 4 else 2)
    rows = int(np.ceil(n / cols))
    same_length = len({float(result.rings[b].length) for b in range(n)}) == 1
    fig = Figure(figsize=(_GRID_PANEL[0] * cols + 1.2, _GRID_PANEL[1] * rows + 0.9))
    _grid_margins(fig, rows, cols, inner_y_labels=not same_length)
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False, sharex=True, sharey=same_length))
    lo, hi = _speed_limits(result, range(n))
    handles, image = [], None
    for b, ax in enumerate(axes.ravel()):
        if b >= n:
            ax.set_visible(False)
            continue
        space_time_plot(result, scenario=b, ax=ax, n_grid=n_grid, vmin=lo, vmax=hi, cmap=cmap, overlay=overlay,
                        colorbar=False, legend=False, linewidth=0.4)
        image = ax.images[0] if ax.images else ax.collections[0]
        for h in ax.get_lines():
            if h.get_label() and not h.get_label().startswith("_") and \
                    all(g.get_label() != h.get_label() for g in handles):
                handles.append(h)
        ax.set_title(labels[b], fontsize=8, y=1.0, pad=3.0)  # a fixed y: no per-draw search for a free place
        ax.tick_params(labelsize=7)
        for axis in (ax.xaxis, ax.yaxis):  # few ticks: each is drawn (and measured) once per panel
            axis.set_major_locator(MaxNLocator(nbins=4, steps=(1, 2, 2.5, 5, 10)))
        ax.set_xlabel("time [s]" if b // cols == rows - 1 else "", fontsize=8)
        ax.set_ylabel("position [m]" if b % cols == 0 else "", fontsize=8)
        if b // cols < rows - 1 and b + cols < n:  # the panel below shows the (shared) time axis
            ax.tick_params(labelbottom=False)
    width, height = fig.get_size_inches()
    fig.colorbar(image, cax=fig.add_axes((1.0 - 0.95 / width, 0.6 / height, 0.12 / width,
                                          1.0 - (0.6 + 0.45) / height)), label="speed [m/s]")
    if handles:
        fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.0), ncol=len(handles),
                   fontsize="small", frameon=False, borderaxespad=0.1)
    if title:
        fig.suptitle(title, fontsize=10, y=1.0 - 0.05 / height, va="top")
    return fig


#: Size of one panel of :func:`space_time_grid_plot` [in] (width, height), margins excluded.
_GRID_PANEL = (3.0, 2.5)


def _grid_margins(fig, rows: int, cols: int, *, inner_y_labels: bool):
    """Fixed margins of the space-time grid, in inches converted to figure fractions: title 0.45 in on top,
    time labels and the legend 0.6 in below, position labels 0.65 in left, the colour bar 1.05 in right.

    A fixed layout draws the figure once; matplotlib's constrained layout measured every tick label of the
    20 panels on every draw (most of the report's figure time)."""
    width, height = fig.get_size_inches()
    fig.subplots_adjust(left=0.65 / width, right=1.0 - 1.05 / width, bottom=0.6 / height,
                        top=1.0 - 0.45 / height, wspace=0.16 if inner_y_labels else 0.06, hspace=0.14)


def fundamental_diagram_plot(fd, *, ax=None, labels=None) -> Figure:
    """Flow [veh/h] against density [veh/km], one curve per setting (Figs 7, 9); collided points hollow.

    Parameters
    ----------
    fd : FDExperiment
        Fundamental-diagram experiment (:func:`~stabtools.studies.fundamental.type1_fundamental_diagrams`).
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new figure).
    labels : sequence of str, optional
        Legend label per setting.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _axes(ax)
    labels = fd.labels if labels is None else labels
    n = fd.flow.shape[0]
    colors = _setting_colors(n)
    for k in range(n):
        hit = fd.collided[k]
        line = ax.plot(fd.density, np.where(hit, np.nan, fd.flow[k]), "o-", ms=3, color=colors[k],
                       label=labels[k])[0]
        if np.any(hit):
            ax.plot(fd.density[hit], fd.flow[k][hit], "o", mfc="none", color=line.get_color())
    ax.set_xlabel("density [veh/km]")
    ax.set_ylabel("flow [veh/h]")
    _legend_right(ax, n)
    return fig


def _setting_colors(n: int) -> list:
    """``n`` distinguishable colours: matplotlib's cycle up to 10 settings, ``tab20`` up to 20, else viridis."""
    from matplotlib import colormaps

    if n <= 10:
        return [f"C{k}" for k in range(n)]
    if n <= 20:
        return [colormaps["tab20"](k) for k in range(n)]
    return [colormaps["viridis"](k / (n - 1)) for k in range(n)]


def _legend_right(ax, n: int):
    """The legend right of the axes (outside the data), in two columns beyond 10 entries."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize="small", frameon=False,
              ncol=1 if n <= 10 else 2)


def speed_std_plot(result, *, scenarios=None, ax=None, labels=None) -> Figure:
    """Speed standard deviation across vehicles [m/s] against time, one line per scenario.

    Parameters
    ----------
    result : SimulationResult
        A simulation with statistics.
    scenarios : sequence of int, optional
        Rings of the batch to draw (default all).
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new figure).
    labels : sequence of str, optional
        Legend label per scenario.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _axes(ax)
    st = result.stats
    if st.times.size == 0:
        raise ValueError("the result has no decimated statistics; simulate with stats_every=...")
    scenarios = list(range(result.batch) if scenarios is None else scenarios)
    colors = _setting_colors(len(scenarios))
    for j, b in enumerate(scenarios):
        lab = labels[j] if labels is not None else f"scenario {b}"
        ax.plot(st.times, st.speed_std[b], label=lab, color=colors[j])
    ax.set_xlabel("time [s]")
    ax.set_ylabel("speed std [m/s]")
    _legend_right(ax, len(colors))
    return fig


def collision_plot(collisions, *, ax=None) -> Figure:
    """Collisions as points (time [s], index of the colliding follower), one colour per scenario.

    Parameters
    ----------
    collisions : sequence of Collision
        E.g. ``result.collisions`` of a :class:`~stabtools.sim.results.SimulationResult`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new figure).

    Returns
    -------
    matplotlib.figure.Figure
        The figure holding the axes.

    Raises
    ------
    ValueError
        If ``collisions`` is empty.
    """
    collisions = list(collisions)
    if not collisions:
        raise ValueError("no collisions to draw")
    fig, ax = _axes(ax)
    for b in sorted({c.scenario for c in collisions}):
        mine = [c for c in collisions if c.scenario == b]
        ax.plot([c.time for c in mine], [c.follower for c in mine], "x", ms=9, mew=2, label=f"scenario {b}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("colliding vehicle (follower index)")
    ax.legend(fontsize="small")
    return fig
