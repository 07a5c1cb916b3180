"""Plots of the linear analysis: Bode magnitude of G(s) (python-control responses), ring attack scans."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from stabtools.linear.transfer import peak_gain
from stabtools.plotting.systems import _axes, _legend_below
from stabtools.plotting.systems import frequency_response_plot as frequency_response_plot  # noqa: F401 - old path
from stabtools.plotting.systems import ring_eigenvalue_plot as ring_eigenvalue_plot  # noqa: F401 - old path

__all__ = ["bode_magnitude_plot", "ring_attack_scan_plot"]  # (the system plots live in plotting.systems)


def bode_magnitude_plot(betas: Mapping[str, Sequence[float]], *, platoon: np.ndarray | None = None,
                        frequency: np.ndarray | None = None, ax=None):
    """``|G(iω)|`` of each labelled ``(β1, β2, β3)`` (and optionally a platoon's per-vehicle mean gain).

    The curves are python-control frequency responses of
    :func:`~stabtools.linear.systems.string_transfer_function` (eq. 3.1's G(s)) and, for the platoon, of
    :func:`~stabtools.linear.systems.platoon_transfer_function`; each exact peak
    (:func:`~stabtools.linear.transfer.peak_gain`) is marked.  The legend is outside the axes.

    Parameters
    ----------
    betas : mapping of label to (β1, β2, β3)
        Linearisation coefficients ``(β1 [1/s²], β2 [1/s], β3 [1/s])``.
    platoon : ndarray, shape (m, 3), optional
        Plotted as the per-vehicle geometric-mean gain ``(∏|G_i|)^(1/m)``.
    frequency : ndarray, optional
        Angular frequencies [rad/s]; default ``geomspace(1e-3, 3, 600)``.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new figure).

    Returns
    -------
    matplotlib.figure.Figure
        The figure holding the axes: one curve per label (legend: its ‖G‖∞), the platoon dashed.

    Examples
    --------
    >>> from stabtools.plotting.linear import bode_magnitude_plot
    >>> fig = bode_magnitude_plot({"OVRV": (0.05, 0.1, -0.125)})
    >>> len(fig.axes[0].lines) >= 1
    True
    """
    import control as ct

    from stabtools.linear.systems import platoon_transfer_function, string_transfer_function

    w = np.geomspace(1e-3, 3.0, 600) if frequency is None else np.asarray(frequency, dtype=float)
    systems = {label: string_transfer_function(*b) for label, b in betas.items()}
    peaks = {label: peak_gain(*b) for label, b in betas.items()}
    fig, ax = _axes(ax)
    frequency_response_plot(systems, frequency=w, peaks=peaks, ax=ax, legend=False)
    if platoon is not None:
        m = len(platoon)
        mag = np.asarray(ct.frequency_response(platoon_transfer_function(platoon), w).magnitude, dtype=float)
        ax.semilogx(w, mag.reshape(-1) ** (1.0 / m), "k--", label=f"platoon of {m}, per vehicle")
    _legend_below(fig, ax, 1)
    return fig


def ring_attack_scan_plot(scan, *, ax=None):
    """Ring growth rate against one attack gain (a :class:`~stabtools.regions.ringscan.RingAttackScan`).

    The band where the attacked ACC's own λ2 > 0 (the paper's per-vehicle destabilising set) is shaded, so the
    ring-level and per-vehicle verdicts can be read together.

    Parameters
    ----------
    scan : RingAttackScan
        From :func:`~stabtools.regions.ringscan.ring_attack_scan`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new figure).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _axes(ax)
    x, y = scan.values, scan.max_real_eig
    ax.plot(x, y, color="C0", label="ring: max Re λ")
    ax.axhline(scan.baseline, color="0.4", ls="--", lw=0.8, label="unattacked ring")
    ax.axhline(0.0, color="k", lw=0.6)
    pos = np.asarray(scan.attacked_lambda2) > 0
    ax.fill_between(x, 0, 1, where=pos, transform=ax.get_xaxis_transform(), color="C3", alpha=0.12,
                    label="attacked ACC's own λ2 > 0")
    ax.set_xlabel(f"{scan.gain}")
    ax.set_ylabel("max Re λ [1/s]")
    _legend_below(fig, ax, 2)
    ax.grid(True, alpha=0.3)
    return fig
