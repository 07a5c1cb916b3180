"""Region figures (stabtools.plotting.regions): marked points stay inside the axes, legends stay off the data.

References: pixel geometry after an Agg draw — a marker of size ``ms`` points is ``ms·dpi/72`` pixels wide, so
its whole disc is inside the axes when its centre is at least half that from every edge; a legend covers no
data when its box does not intersect any data axes' box.
"""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from stabtools.models.laws import ovrv
from stabtools.plotting.regions import lambda2_heatmap_plot, type2_heatmap_plot
from stabtools.regions.sets import attacked_lambda2_grid

SPEED = 13.9  # m/s, about the paper ring's equilibrium speed
CORNER = (1.0, -0.999)  # the report's worst-case Type II attack sits at this corner of the bounds


@pytest.fixture(scope="module")
def grid():
    d = np.linspace(-0.999, 1.0, 101)  # the report's resolution: half a cell is 0.5 % of the span
    return attacked_lambda2_grid(ovrv(), "type2", SPEED, delta1=d[None, :], delta2=d[:, None])


def _inside(ax, line) -> bool:
    fig = ax.figure
    x, y = ax.transData.transform((line.get_xdata()[0], line.get_ydata()[0]))
    r = 0.5 * line.get_markersize() * fig.dpi / 72.0
    box = ax.get_window_extent()
    return box.x0 + r <= x <= box.x1 - r and box.y0 + r <= y <= box.y1 - r


def _overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def _marker_lines(ax):
    return [ln for ln in ax.get_lines() if ln.get_marker() in ("*", "o") and len(ln.get_xdata()) == 1]


def test_type2_heatmap_keeps_the_corner_star_inside_and_the_legend_off_the_panels(grid):
    fig = type2_heatmap_plot(grid, points={"worst": CORNER, "stealthiest": (0.0, 0.0)})
    FigureCanvasAgg(fig).draw()
    panels = [a for a in fig.axes if a.collections]
    panels = [a for a in panels if a.get_xlabel()]  # the two heat maps, not the colour bars
    assert len(panels) == 2
    for a in panels:
        marks = _marker_lines(a)
        assert len(marks) == 2 and all(_inside(a, m) for m in marks)
    assert len(fig.legends) == 1
    legend = fig.legends[0].get_window_extent()
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["worst", "stealthiest"]
    assert not any(_overlap(legend, a.get_window_extent()) for a in fig.axes)


def test_lambda2_heatmap_on_a_callers_axes_puts_the_legend_below_them(grid):
    fig = Figure(figsize=(5.0, 5.0))
    ax = fig.add_subplot(1, 1, 1)
    lambda2_heatmap_plot(grid, points={"worst": CORNER}, ax=ax)
    FigureCanvasAgg(fig).draw()
    (mark,) = _marker_lines(ax)
    assert _inside(ax, mark)
    legend = ax.get_legend().get_window_extent()
    assert legend.y1 <= ax.get_window_extent().y0


def test_type1_plot_legend_sits_below_the_panel():
    from stabtools.plotting.regions import lambda2_type1_plot
    from stabtools.regions.sets import region

    acc = ovrv()
    curve = attacked_lambda2_grid(acc, "type1", SPEED, delta=np.linspace(-4.0, 5.0, 301))
    reg = region(acc, "type1", SPEED, (-4.0, 5.0), kind="destabilizing")
    fig = lambda2_type1_plot([curve], [reg])
    FigureCanvasAgg(fig).draw()
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == [r"$\tilde\lambda_2(\delta)$", r"$\tilde\lambda_2=0$"]
    assert legend.get_window_extent().y1 <= fig.axes[0].get_window_extent().y0



@pytest.mark.parametrize("which", ["type1", "type1-two-panels", "type2", "type2-no-points", "heatmap"])
def test_fixed_layout_keeps_every_text_inside_the_figure_and_apart(grid, which):
    # The figures are laid out at fixed margins (no constrained layout) and the report saves them without
    # bbox_inches="tight" (one draw): so every text must lie inside the figure, and no two texts of different
    # axes (titles, tick and axis labels, colour-bar labels, the legend) may overlap.  The Type I curve runs
    # over the wide range [-4, 5] (tick labels with a minus sign) as well as the report's [-0.5, 1].
    from stabtools.plotting.regions import lambda2_type1_plot
    from stabtools.regions.sets import region

    acc = ovrv()
    wide = attacked_lambda2_grid(acc, "type1", SPEED, delta=np.linspace(-4.0, 5.0, 301))
    narrow = attacked_lambda2_grid(acc, "type1", SPEED, delta=np.linspace(-0.5, 1.0, 201))
    fig = {
        "type1": lambda: lambda2_type1_plot([narrow], [region(acc, "type1", SPEED, (-0.5, 1.0))]),
        "type1-two-panels": lambda: lambda2_type1_plot([narrow, wide]),
        "type2": lambda: type2_heatmap_plot(grid, points={"worst": CORNER, "stealthiest": (0.0, 0.0)}),
        "type2-no-points": lambda: type2_heatmap_plot(grid),
        "heatmap": lambda: lambda2_heatmap_plot(grid, points={"worst": CORNER}),
    }[which]()
    assert fig.get_layout_engine() is None
    from test_plotting_simulation import assert_texts_inside_and_apart  # pixel boxes after an Agg draw

    assert_texts_inside_and_apart(fig, at_least=10)
