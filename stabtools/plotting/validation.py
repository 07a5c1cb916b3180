"""Figures of the prediction-vs-simulation tables (:mod:`stabtools.studies.validation`).

Consumes :class:`~stabtools.studies.validation.GrowthValidation` results (duck-typed: only their arrays are
read); takes ``ax=None`` and returns the Figure, never ``show()``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure

__all__ = ["growth_validation_plot"]


def growth_validation_plot(groups: Mapping[str, object], *, ax=None) -> Figure:
    """Each ring's rates minus the simulated scheme's map rate: the fit with its tolerance, and the others.

    For every ring (x: ring index, grouped by ``groups`` and labelled) the plot shows
    ``rate − predicted_discrete`` [1/s] of the simulated rate (black, error bar ± its tolerance), of the
    continuous ``max Re λ`` (red circle) and of the other scheme's map (blue triangle).  A simulator that follows
    its discrete map puts every black point's bar across 0; where the red circle lies outside the bar, the
    table tells the map from the continuous prediction.

    Parameters
    ----------
    groups : mapping of str to GrowthValidation
        Named tables drawn one after another (an empty name adds no prefix to the tick labels).
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new figure).

    Returns
    -------
    matplotlib.figure.Figure
        The figure holding ``ax``.

    Raises
    ------
    ValueError
        If ``groups`` holds no ring.
    """
    labels, fit, tol, cont, other = [], [], [], [], []
    scheme = None
    for name, val in groups.items():
        scheme = val.scheme
        base = np.asarray(val.predicted_discrete, dtype=float)
        other_rate = val.predicted_ballistic if val.scheme == "euler" else val.predicted_euler
        labels += [f"{name}: {lab}" if name else str(lab) for lab in val.labels]
        fit += list(np.asarray(val.fitted, dtype=float) - base)
        tol += list(np.asarray(val.tolerance, dtype=float))
        cont += list(np.asarray(val.predicted, dtype=float) - base)
        other += list(np.asarray(other_rate, dtype=float) - base)
    if not labels:
        raise ValueError("nothing to plot: the validation holds no ring")
    if ax is None:
        fig = Figure(figsize=(max(6.4, 0.28 * len(labels) + 2.0), 4.2))
        ax = fig.add_subplot(1, 1, 1)
    else:
        fig = ax.figure
    x = np.arange(len(labels))
    other_name = "ballistic" if scheme == "euler" else "euler"
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.errorbar(x, fit, yerr=tol, fmt="o", color="k", ms=4, capsize=2, lw=1.0,
                label="simulated (± tolerance)")
    ax.plot(x, cont, "o", mfc="none", color="tab:red", ms=5, label="continuous max Re λ")
    ax.plot(x, other, "^", mfc="none", color="tab:blue", ms=4, label=f"{other_name} map")
    ax.set_xticks(x, labels, rotation=75 if len(labels) > 6 else 0, fontsize=6 if len(labels) > 12 else 8,
                  ha="right" if len(labels) > 6 else "center")
    ax.set_ylabel(f"rate − {scheme} map rate [1/s]")
    ax.set_xlim(-0.7, len(labels) - 0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.tight_layout()
    return fig
