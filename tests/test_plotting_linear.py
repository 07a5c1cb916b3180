"""Linear-analysis plots (stabtools.plotting.linear and the system plots they share).

References: the closed-form gain ``|G(iω)|`` of eq. 3.1 (:func:`stabtools.linear.transfer.gain`, checked
against the textbook formula in test_transfer.py) and its product over a platoon
(:func:`~stabtools.linear.transfer.platoon_gain`) for the curves drawn from python-control's responses; numpy's
eigenvalues for the ring plot; pixel boxes after an Agg draw for "the legend covers no data".
"""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from stabtools.linear.ring import analyze_ring, mixed_ring
from stabtools.linear.transfer import gain, peak_gain, platoon_gain
from stabtools.plotting.linear import bode_magnitude_plot, ring_eigenvalue_plot

ACC, HDV = (0.05, 0.1, -0.125), (0.1, 0.48, -0.18)  # Table 1's OVRV ACC (eq. 4.1) and an IDM-like driver


def _legend_off_the_axes(fig) -> bool:
    FigureCanvasAgg(fig).draw()
    boxes = [a.get_window_extent() for a in fig.axes]
    legends = list(fig.legends) + [a.get_legend() for a in fig.axes if a.get_legend() is not None]
    assert legends
    return all(not (lg.get_window_extent().x0 < b.x1 and b.x0 < lg.get_window_extent().x1
                    and lg.get_window_extent().y0 < b.y1 and b.y0 < lg.get_window_extent().y1)
               for lg in legends for b in boxes)


def test_bode_magnitude_plot_draws_python_control_responses_equal_to_the_closed_form_gain():
    w = np.geomspace(1e-3, 3.0, 300)
    platoon = np.array([ACC, HDV])
    fig = bode_magnitude_plot({"ACC": ACC, "HDV": HDV}, platoon=platoon, frequency=w)
    ax = fig.axes[0]
    curves = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == w.size]
    np.testing.assert_allclose(curves[0].get_ydata(), gain(*ACC, w), rtol=1e-10)
    np.testing.assert_allclose(curves[1].get_ydata(), gain(*HDV, w), rtol=1e-10)
    np.testing.assert_allclose(curves[2].get_ydata(), platoon_gain(platoon, w) ** 0.5, rtol=1e-10)
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert texts[0] == f"ACC (‖G‖∞ = {float(peak_gain(*ACC).hinf_norm):.4g})"
    assert texts[-1] == "platoon of 2, per vehicle"
    assert _legend_off_the_axes(fig)


def test_ring_eigenvalue_plot():
    res = analyze_ring(mixed_ring())
    fig = ring_eigenvalue_plot({"paper ring": res.eigenvalues})
    x = fig.axes[0].get_lines()[0].get_xdata()
    assert np.isclose(x.max(), res.max_real_eig)
    assert _legend_off_the_axes(fig)


@pytest.mark.parametrize("which", ["bode", "nyquist", "response", "response-no-legend", "magnitude", "eigenvalues",
                                   "ring-scan"])
def test_fixed_layout_keeps_every_text_inside_the_figure_and_apart(which):
    # The system figures are laid out at fixed margins (no constrained layout; the legend's rows reserved
    # below the axes) and the report saves them without bbox_inches="tight" (one draw): so every text must lie
    # inside the figure and no two texts of different axes (or the legend) overlap.
    from stabtools.linear.systems import platoon_transfer_function, string_transfer_function
    from stabtools.plotting.linear import ring_attack_scan_plot
    from stabtools.plotting.systems import bode_plot, frequency_response_plot, nyquist_plot
    from stabtools.regions.ringscan import paper_ring_factory, ring_attack_scan

    systems = {"ACC": string_transfer_function(*ACC), "HDV": string_transfer_function(*HDV),
               "platoon 2 × HDV + ACC": platoon_transfer_function(np.array([HDV, HDV, ACC]))}
    peaks = {"ACC": peak_gain(*ACC), "HDV": peak_gain(*HDV)}
    make = {
        "bode": lambda: bode_plot(systems, peaks=peaks),
        "nyquist": lambda: nyquist_plot(systems, peaks=peaks),
        "response": lambda: frequency_response_plot(systems, peaks=peaks),
        "response-no-legend": lambda: frequency_response_plot(systems, legend=False),
        "magnitude": lambda: bode_magnitude_plot({"ACC": ACC, "HDV": HDV}, platoon=np.array([ACC, HDV])),
        "eigenvalues": lambda: ring_eigenvalue_plot({"paper ring": analyze_ring(mixed_ring()).eigenvalues}),
        "ring-scan": lambda: ring_attack_scan_plot(ring_attack_scan(
            paper_ring_factory("type1", n_vehicles=10, length=350.0), "delta", [-0.05, 0.0, 0.05])),
    }
    fig = make[which]()
    assert fig.get_layout_engine() is None
    from test_plotting_simulation import assert_texts_inside_and_apart  # pixel boxes after an Agg draw

    assert_texts_inside_and_apart(fig, at_least=8)
