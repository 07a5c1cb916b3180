"""Figures of simulations: space-time diagrams (Figs 6, 8), fundamental diagrams (Figs 7, 9), speed std.

The functions only consume results (:class:`~stabtools.sim.results.SimulationResult`,
:class:`~stabtools.sim.metrics.FundamentalDiagram`); they take ``ax=None`` and return the Figure, never
``show()``.
New figures are plain :class:`matplotlib.figure.Figure` objects (no pyplot, hence no backend or global state):
save them with ``fig.savefig(path)``.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = ["CLASS_COLORS", "space_time_plot", "fundamental_diagram_plot", "speed_std_plot", "collision_plot"]

#: Colours of the paper's trajectory figures: green HDV, blue ACC, red attacked ACC.
CLASS_COLORS = {"HDV": "tab:green", "ACC": "tab:blue", "attacked ACC": "tab:red"}


def _axes(ax, figsize=(6.4, 4.0)):
    if ax is None:
        fig = Figure(figsize=figsize)
        return fig, fig.add_subplot(1, 1, 1)
    return ax.figure, ax


def space_time_plot(result, *, scenario: int = 0, ax=None, linewidth: float = 0.6) -> Figure:
    """Position along the ring (mod ``L``) against time, one line per vehicle, like Figs 6 and 8.

    Green HDV, blue ACC, red attacked ACC; a collision is marked with a black cross at its time and place and
    the
    trajectories stop there.  Needs trajectories (``simulate(..., record_every=...)``).

    Parameters
    ----------
    result : SimulationResult
        A simulation with trajectories.
    scenario : int, default 0
        Ring of the batch to draw.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new figure).
    linewidth : float, default 0.6
        Line width [pt].

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ValueError
        If the result holds no trajectories.
    """
    if result.position is None:
        raise ValueError("the result has no trajectories; simulate with record_every=...")
    fig, ax = _axes(ax)
    ring = result.rings[scenario]
    t = result.times
    pos = result.position[scenario]
    end = t.size
    if result.collided[scenario]:
        end = int(np.searchsorted(t, result.collision_time[scenario], side="right"))
    wrapped = np.mod(pos[:end], ring.length)
    for i, label in enumerate(ring.labels):
        y = wrapped[:, i].copy()
        y[1:][np.diff(y) < -0.5 * ring.length] = np.nan  # break the line where it wraps around
        ax.plot(t[:end], y, color=CLASS_COLORS.get(label, "0.4"), lw=linewidth)
    for c in result.collisions:
        if c.scenario == scenario:
            j = min(int(np.searchsorted(t, c.time)), t.size - 1)
            ax.plot([c.time], [np.mod(pos[j, c.follower], ring.length)], "kx", ms=9, mew=2)
    handles = [ax.plot([], [], color=col, label=lab)[0]
               for lab, col in CLASS_COLORS.items() if lab in ring.labels]
    if result.collided[scenario]:
        handles.append(ax.plot([], [], "kx", label="collision")[0])
    ax.legend(handles=handles, loc="upper right", fontsize="small")
    ax.set_xlim(t[0], t[-1])
    ax.set_ylim(0, ring.length)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position on the ring [m]")
    return fig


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
    for k in range(fd.flow.shape[0]):
        hit = fd.collided[k]
        line = ax.plot(fd.density, np.where(hit, np.nan, fd.flow[k]), "o-", ms=3, label=labels[k])[0]
        if np.any(hit):
            ax.plot(fd.density[hit], fd.flow[k][hit], "o", mfc="none", color=line.get_color())
    ax.set_xlabel("density [veh/km]")
    ax.set_ylabel("flow [veh/h]")
    ax.legend(fontsize="small")
    return fig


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
    scenarios = range(result.batch) if scenarios is None else scenarios
    for j, b in enumerate(scenarios):
        lab = labels[j] if labels is not None else f"scenario {b}"
        ax.plot(st.times, st.speed_std[b], label=lab)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("speed std [m/s]")
    ax.legend(fontsize="small")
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
