"""Plots that take python-control systems or eigenvalues only: the figures the linear results' ``.plot()``
methods draw.

Imports nothing of :mod:`stabtools.linear`, so a result in ``linear`` can call it without an import cycle (the
one exception the layer test allows is a ``.plot`` method importing ``stabtools.plotting``).  May import: numpy,
matplotlib, python-control (on use).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Mapping

import numpy as np

__all__ = ["frequency_response_plot", "bode_plot", "nyquist_plot", "ring_eigenvalue_plot"]


#: Fixed margins of this module's new figures [in]: left of the axes (y tick labels and label), right, below
#: the lowest axes (x tick labels and label), above, between stacked axes, and the legend below them (per row
#: of 8-point entries, plus a pad).  Chosen from matplotlib's constrained layout of the same figures, with
#: room for 7-character tick labels such as ``−0.0125`` (a ring's growth rate); :func:`_place` positions the
#: axes once the legend's row count is known.
_MARGINS = {"left": 1.0, "right": 0.3, "bottom": 0.55, "top": 0.15, "gap": 0.12, "legend_row": 0.19,
            "legend_pad": 0.12}

#: The figures made by :func:`_figure` (fixed layout): their axes are placed by :func:`_place`.
_FIXED: weakref.WeakSet = weakref.WeakSet()


def _figure(figsize):
    """A new pyplot figure (pyplot, so that a notebook's inline backend shows it) with a fixed layout.

    Fixed margins (:data:`_MARGINS`, applied by :func:`_place`): the figure is drawn once when saved without
    ``bbox_inches="tight"``, and its labels stay inside it (tests/test_plotting_linear.py); matplotlib's
    constrained layout measured every tick label of the log axes on every draw.
    """
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=figsize)
    _FIXED.add(fig)
    return fig


def _place(fig, axes, heights, legend_rows: int) -> None:
    """Stack ``axes`` (top to bottom, relative ``heights``) in a :func:`_figure` at the fixed margins, leaving
    ``legend_rows`` rows for the legend below them."""
    m = _MARGINS
    width, height = fig.get_size_inches()
    bottom = m["bottom"] + (legend_rows * m["legend_row"] + m["legend_pad"] if legend_rows else 0.0)
    free = height - bottom - m["top"] - m["gap"] * (len(axes) - 1)
    top = height - m["top"]
    for a, h in zip(axes, heights, strict=True):
        span = free * h / sum(heights)
        a.set_position(((m["left"]) / width, (top - span) / height, (width - m["left"] - m["right"]) / width,
                        span / height))
        top -= span + m["gap"]


def _axes(ax, figsize=(6.4, 4.0)):
    """A new figure and axes (:func:`_figure`), or the caller's axes."""
    if ax is None:
        fig = _figure(figsize)
        return fig, fig.add_subplot(1, 1, 1)
    return ax.figure, ax


def frequency_response_plot(systems: Mapping, *, frequency: np.ndarray | None = None, peaks: Mapping | None = None,
                            ax=None, legend: bool = True):
    """Bode magnitude ``|G(iω)|`` of python-control SISO systems, from ``control.frequency_response``.

    Parameters
    ----------
    systems : mapping of label to control.LTI
        E.g. ``{"OVRV": linearize(ovrv(), 15.0).transfer_function()}``.
    frequency : ndarray, optional
        Angular frequencies [rad/s]; default ``geomspace(1e-3, 3, 600)``.
    peaks : mapping of label to PeakGain, optional
        Exact peaks (:func:`~stabtools.linear.transfer.peak_gain`) to mark on the matching curves.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new figure).
    legend : bool, default True
        Add the legend outside the axes (below a new figure's axes, right of a caller's).

    Returns
    -------
    matplotlib.figure.Figure
        The figure holding the axes: one magnitude curve per system, the peaks and ``|G| = 1``.

    Examples
    --------
    >>> from stabtools import linearize, ovrv
    >>> from stabtools.plotting.systems import frequency_response_plot
    >>> fig = frequency_response_plot({"OVRV": linearize(ovrv(), 15.0).transfer_function()})
    >>> len(fig.axes[0].lines) >= 1
    True
    """
    import control as ct

    fig, ax = _axes(ax)
    w = np.geomspace(1e-3, 3.0, 600) if frequency is None else np.asarray(frequency, dtype=float)
    peaks = peaks or {}
    for label, sys in systems.items():
        mag = np.asarray(ct.frequency_response(sys, w).magnitude, dtype=float).reshape(-1)
        pk = peaks.get(label)
        text = label if pk is None else f"{label} (‖G‖∞ = {float(pk.hinf_norm):.4g})"
        line, = ax.semilogx(w, mag, label=text)
        if _marks_peak(pk):
            ax.plot([pk.frequency], [pk.linf_norm], "o", color=line.get_color(), mec="k", ms=5, zorder=5)
    ax.axhline(1.0, color="0.5", lw=0.8)
    ax.set_xlim(w[0], w[-1])
    ax.margins(y=0.08)
    ax.set_xlabel("angular frequency ω [rad/s]")
    ax.set_ylabel("|G(iω)|")
    ax.grid(True, which="both", alpha=0.3)
    if legend:
        _legend_below(fig, ax, 1)
    elif fig in _FIXED:
        _place(fig, [ax], (1,), 0)
    return fig


def _marks_peak(pk) -> bool:
    """Whether a PeakGain has a finite peak at ω > 0 to mark (stable poles, gain above the DC value)."""
    return pk is not None and bool(pk.stable_poles) and float(pk.frequency) > 0 and np.isfinite(pk.linf_norm)


def _legend_below(fig, ax, ncol: int, axes=None, heights=(1,)):
    """The axes' legend outside the axes (below them, or beside a caller's axes), so it never covers a curve.

    On a :func:`_figure`, ``axes`` (default ``[ax]``, stacked with relative ``heights``) are placed by
    :func:`_place` above the legend's rows."""
    handles, labels = ax.get_legend_handles_labels()
    if fig in _FIXED:
        ncol = max(1, min(ncol, len(handles)))
        _place(fig, axes or [ax], heights, math.ceil(len(handles) / ncol))
        if handles:
            fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 0.0), ncol=ncol, fontsize=8,
                       frameon=False, borderaxespad=0.3)
        return
    if not handles:
        return
    if fig.get_layout_engine() is not None:  # constrained layout: room is made below the axes
        fig.legend(handles, labels, loc="outside lower center", ncol=max(1, min(ncol, len(handles))),
                   fontsize=8, frameon=False)
    else:  # the caller's axes: right of them
        ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False)


#: Lowest magnitude the Bode diagram shows (its roll-off below is cut, so the peaks near 1 stay readable).
MAGNITUDE_FLOOR = 1e-3


def bode_plot(systems: Mapping, *, frequency: np.ndarray | None = None, peaks: Mapping | None = None):
    """Bode diagram (magnitude and phase) of python-control SISO systems, from ``control.frequency_response``.

    The exact peak gain of each system (:func:`~stabtools.linear.transfer.peak_gain`, the closed form of
    ``‖G‖∞`` over ω, eq. 3.1's transfer function) is marked on its magnitude curve with a dot and a dotted
    drop line at ω*; a system without one is labelled with its largest magnitude on the grid.  The magnitude
    axis shows the string-stability bound ``|G| = 1`` and stops at :data:`MAGNITUDE_FLOOR`.  The legend is
    below the axes.

    Parameters
    ----------
    systems : mapping of label to control.LTI
        E.g. ``{"OVRV": linearize(ovrv(), 15.0).transfer_function()}``.
    frequency : ndarray, optional
        Angular frequencies [rad/s]; default ``geomspace(1e-3, 3, 600)``.
    peaks : mapping of label to PeakGain, optional
        Exact peaks to mark on the matching curves (and to name in the legend).

    Returns
    -------
    matplotlib.figure.Figure
        Two axes: magnitude ``|G(iω)|`` (log-log) and phase [deg] (semi-log), sharing ω.

    Examples
    --------
    >>> from stabtools import linearize, ovrv
    >>> from stabtools.plotting.systems import bode_plot
    >>> fig = bode_plot({"OVRV": linearize(ovrv(), 15.0).transfer_function()})
    >>> [a.get_ylabel() for a in fig.axes]
    ['|G(iω)|', 'phase [deg]']
    """
    import control as ct

    w = np.geomspace(1e-3, 3.0, 600) if frequency is None else np.asarray(frequency, dtype=float)
    peaks = peaks or {}
    fig = _figure((6.4, 5.2))
    mag_ax = fig.add_subplot(2, 1, 1)
    ph_ax = fig.add_subplot(2, 1, 2, sharex=mag_ax)
    mag_ax.tick_params(labelbottom=False)
    lowest = np.inf
    for k, (label, sys) in enumerate(systems.items()):
        resp = ct.frequency_response(sys, w)
        mag = np.asarray(resp.magnitude, dtype=float).reshape(-1)
        phase = np.degrees(np.unwrap(np.asarray(resp.phase, dtype=float).reshape(-1)))
        pk = peaks.get(label)
        text = (f"{label}: max |G| on the grid = {mag.max():.5g}" if pk is None
                else f"{label}: ‖G‖∞ = {float(pk.hinf_norm):.5g}")
        lowest = min(lowest, float(np.min(mag)))
        if _marks_peak(pk):
            text += f" at ω* = {float(pk.frequency):.3g} rad/s"
        color = f"C{k % 10}"
        mag_ax.loglog(w, mag, color=color, label=text)
        ph_ax.semilogx(w, phase, color=color)
        if _marks_peak(pk):
            mag_ax.plot([pk.frequency], [pk.linf_norm], "o", color=color, mec="k", ms=5, zorder=5)
            mag_ax.axvline(float(pk.frequency), color=color, ls=":", lw=0.8)
    mag_ax.axhline(1.0, color="0.4", lw=0.8, ls="--", label="|G| = 1 (string-stability bound)")
    mag_ax.set_xlim(w[0], w[-1])
    mag_ax.margins(y=0.08)
    if lowest < MAGNITUDE_FLOOR:  # keep the peaks readable: a platoon's roll-off would squeeze them
        mag_ax.set_ylim(bottom=MAGNITUDE_FLOOR)
    mag_ax.set_ylabel("|G(iω)|")
    ph_ax.set_ylabel("phase [deg]")
    ph_ax.set_xlabel("angular frequency ω [rad/s]")
    for a in (mag_ax, ph_ax):
        a.grid(True, which="both", alpha=0.3)
    _legend_below(fig, mag_ax, 1, axes=[mag_ax, ph_ax], heights=(3, 2))
    return fig


def nyquist_plot(systems: Mapping, *, frequency: np.ndarray | None = None, peaks: Mapping | None = None, ax=None):
    """Nyquist curves ``G(iω)`` of python-control SISO systems, from ``control.nyquist_response``.

    Solid for ω > 0, dashed for the mirror image ω < 0; the unit circle ``|G| = 1`` (a string-stable system's
    curve stays inside it, eq. 3.1's criterion ``‖G‖∞ ≤ 1``) and the critical point −1 are drawn; the exact peak
    (the curve's point farthest from the origin, ``|G(iω*)| = ‖G‖∞``) is marked.  The legend is below the axes.

    Parameters
    ----------
    systems : mapping of label to control.LTI
        SISO systems.
    frequency : ndarray, optional
        Angular frequencies [rad/s] of the contour; default ``geomspace(1e-4, 10, 2000)``.
    peaks : mapping of label to PeakGain, optional
        Exact peaks (:func:`~stabtools.linear.transfer.peak_gain`) to mark, at ``G(iω*)``.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new figure).

    Returns
    -------
    matplotlib.figure.Figure
        The figure holding the axes: the curves, the unit circle, the critical point and the peaks.

    Examples
    --------
    >>> from stabtools import linearize, ovrv
    >>> from stabtools.plotting.systems import nyquist_plot
    >>> fig = nyquist_plot({"OVRV": linearize(ovrv(), 15.0).transfer_function()})
    >>> fig.axes[0].get_xlabel()
    'Re G(iω)'
    """
    import control as ct

    w = np.geomspace(1e-4, 10.0, 2000) if frequency is None else np.asarray(frequency, dtype=float)
    peaks = peaks or {}
    fig, ax = _axes(ax, (5.6, 5.6))
    circle = np.exp(1j * np.linspace(0.0, 2.0 * np.pi, 361))
    ax.plot(circle.real, circle.imag, color="0.4", lw=0.8, ls="--", label="|G| = 1")
    ax.plot([-1.0], [0.0], "+", color="k", ms=9, mew=1.5, label="critical point −1")
    for k, (label, sys) in enumerate(systems.items()):
        g = np.asarray(ct.nyquist_response(sys, w).response, dtype=complex).reshape(-1)
        color = f"C{k % 10}"
        ax.plot(g.real, g.imag, color=color, label=f"{label} (ω > 0)")
        ax.plot(g.real, -g.imag, color=color, ls=":", lw=0.8)
        pk = peaks.get(label)
        if _marks_peak(pk):
            z = complex(sys(1j * float(pk.frequency)))
            ax.plot([z.real], [z.imag], "o", color=color, mec="k", ms=5, zorder=5,
                    label=f"{label}: |G(iω*)| = {float(pk.linf_norm):.5g}")
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.06)
    ax.set_xlabel("Re G(iω)")
    ax.set_ylabel("Im G(iω)")
    ax.grid(True, alpha=0.3)
    _legend_below(fig, ax, 2)
    return fig


def ring_eigenvalue_plot(eigenvalues: Mapping[str, np.ndarray], *, ax=None):
    """Eigenvalues in the complex plane for each labelled ring (neutral mode already removed).

    Parameters
    ----------
    eigenvalues : mapping of label to ndarray
        Complex eigenvalues [1/s] of each ring (e.g. :attr:`RingAnalysis.eigenvalues`).
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new figure).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _axes(ax)
    for label, ev in eigenvalues.items():
        ev = np.asarray(ev)
        ax.plot(ev.real, ev.imag, ".", label=f"{label} (max Re = {ev.real.max():.3g} 1/s)")
    ax.axvline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("Re λ [1/s]")
    ax.set_ylabel("Im λ [rad/s]")
    _legend_below(fig, ax, 2)
    ax.grid(True, alpha=0.3)
    return fig
