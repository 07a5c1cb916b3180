"""Speed-coloured space-time images (stabtools.plotting.simulation).

References: the speed field is linear interpolation between consecutive vehicles along the ring, so on a
hand-made two-vehicle ring every value is worked out by hand below (the textbook formula
``v(x) = v_a + (x − x_a)(v_b − v_a)/(x_b − x_a)``, with the ring's wrap); the image of a real simulation must
hold exactly that field, and legends/colour bars must not overlap any axes' data area (pixel boxes after an Agg
draw).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgba

from stabtools import mixed_ring, simulate
from stabtools.plotting.simulation import (
    MIN_SPEED_RANGE,
    fundamental_diagram_plot,
    space_time_grid_plot,
    space_time_plot,
    speed_field,
)


def _two_vehicle_result(collision_time=None):
    # Ring of 100 m; vehicle 0 at 10 m (4 m/s), vehicle 1 at 60 m (8 m/s); at t = 1 s both moved by 50 m
    # (vehicle 1 is past the wrap: 110 m ≡ 10 m).
    ring = SimpleNamespace(length=100.0, labels=("HDV", "attacked ACC"))
    position = np.array([[[10.0, 60.0], [60.0, 110.0]]])
    speed = np.array([[[4.0, 8.0], [4.0, 8.0]]])
    collided = np.array([collision_time is not None])
    return SimpleNamespace(rings=(ring,), times=np.array([0.0, 1.0]), position=position, speed=speed,
                           collided=collided, collision_time=np.array([np.nan if collision_time is None
                                                                       else collision_time]),
                           collisions=(), batch=1)


def test_speed_field_interpolates_linearly_between_vehicles_across_the_wrap():
    t, x, field = speed_field(_two_vehicle_result(), n_grid=20)   # cell centres 2.5, 7.5, …, 97.5 m
    np.testing.assert_allclose(x, np.arange(20) * 5.0 + 2.5)
    # t = 0: 10 m → 4 m/s, 60 m → 8 m/s.  x = 37.5 (cell 7): 27.5/50 of the way from 4 to 8 → 6.2;
    # x = 87.5 (cell 17): 27.5/50 from 8 (at 60) to 4 (at 110) → 5.8; x = 2.5 (cell 0, ≡ 102.5 m): 42.5/50
    # from 8 to 4 → 4.6.
    assert field[0, 7] == pytest.approx(6.2)
    assert field[0, 17] == pytest.approx(5.8)
    assert field[0, 0] == pytest.approx(4.6)
    # t = 1: vehicle 0 at 60 m (4 m/s), vehicle 1 at 10 m (8 m/s): x = 37.5 → 8 − 27.5/50·4 = 5.8,
    # x = 12.5 (cell 2) → 8 − 2.5/50·4 = 7.8.
    assert field[1, 7] == pytest.approx(5.8)
    assert field[1, 2] == pytest.approx(7.8)


def test_speed_field_stops_at_the_collision():
    _, _, field = speed_field(_two_vehicle_result(collision_time=0.5), n_grid=10)
    assert np.isfinite(field[0]).all() and np.isnan(field[1]).all()


def test_speed_field_refuses_results_without_trajectories():
    res = _two_vehicle_result()
    with pytest.raises(ValueError, match="n_grid"):
        speed_field(res, n_grid=1)
    res.position = None
    with pytest.raises(ValueError, match="record_every"):
        speed_field(res)


@pytest.fixture(scope="module")
def batch():
    # Two rings of the paper's layout (every 5th vehicle an ACC), one short enough to form waves.
    return simulate([mixed_ring(20, 600.0, acc_every=5), mixed_ring(20, 800.0, acc_every=5)], duration=40.0,
                    record_every=1.0)


def _boxes_overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_space_time_plot_image_is_the_speed_field_with_a_colour_bar(batch):
    fig = space_time_plot(batch, scenario=1, n_grid=120)
    ax = fig.axes[0]
    (img,) = ax.images
    _, _, field = speed_field(batch, scenario=1, n_grid=120)
    np.testing.assert_array_equal(np.asarray(img.get_array()), field.T)
    lo, hi = img.get_clim()
    v = batch.speed[1]
    want_lo, want_hi = float(v.min()), float(v.max())
    if want_hi - want_lo < MIN_SPEED_RANGE:   # widened about the middle (documented)
        mid = 0.5 * (want_lo + want_hi)
        want_lo, want_hi = mid - 1.0, mid + 1.0
    assert (lo, hi) == pytest.approx((want_lo, want_hi))
    assert len(fig.axes) == 2 and fig.axes[1].get_ylabel() == "speed [m/s]"


def test_lines_style_draws_one_trajectory_per_vehicle(batch):
    fig = space_time_plot(batch, style="lines")
    ax = fig.axes[0]
    drawn = [ln for ln in ax.get_lines() if len(ln.get_xdata())]
    assert len(drawn) == batch.rings[0].size and not ax.images
    with pytest.raises(ValueError, match="style"):
        space_time_plot(batch, style="dots")


def test_grid_has_one_colour_scale_and_keeps_legend_and_colour_bar_off_the_data(batch):
    fig = space_time_grid_plot(batch, ["600 m", "800 m"], title="t", overlay=("ACC",))
    FigureCanvasAgg(fig).draw()
    panels = [a for a in fig.axes if a.images]
    assert len(panels) == 2
    assert panels[0].images[0].get_clim() == panels[1].images[0].get_clim()
    assert panels[0].get_ylim() == (0.0, 600.0) and panels[1].get_ylim() == (0.0, 800.0)
    boxes = [a.get_window_extent() for a in panels]
    others = [a.get_window_extent() for a in fig.axes if a not in panels]   # the colour bar
    assert len(others) == 1
    for leg in fig.legends:
        others.append(leg.get_window_extent())
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["ACC trajectory"]
    for box in boxes:
        assert not any(_boxes_overlap(box, o) for o in others)
    with pytest.raises(ValueError, match="labels"):
        space_time_grid_plot(batch, ["only one"])


def _drawn_texts(fig):
    """Every text an Agg draw of ``fig`` renders (once each), with its pixel box."""
    canvas = FigureCanvasAgg(fig)
    renderer = canvas.get_renderer()
    drawn = {}
    draw_text = renderer.draw_text

    def record(gc, x, y, s, prop, angle, ismath=False, mtext=None):
        if mtext is not None and s.strip():
            drawn[id(mtext)] = mtext
        return draw_text(gc, x, y, s, prop, angle, ismath=ismath, mtext=mtext)

    renderer.draw_text = record
    canvas.draw()
    return [(t, t.get_window_extent(renderer)) for t in drawn.values()]


def assert_texts_inside_and_apart(fig, *, at_least: int) -> None:
    """Every text an Agg draw of ``fig`` renders (more than ``at_least``) lies inside the figure, and no two
    texts of different axes (or of the figure itself) overlap: pixel boxes after the draw."""
    texts = _drawn_texts(fig)
    page = fig.bbox
    assert len(texts) > at_least
    for text, box in texts:
        assert page.x0 <= box.x0 and box.x1 <= page.x1 and page.y0 <= box.y0 and box.y1 <= page.y1, \
            text.get_text()
    for i, (ta, a) in enumerate(texts):
        for tb, b in texts[i + 1:]:
            if ta.axes is not tb.axes or ta.axes is None:
                assert not _boxes_overlap(a, b), (ta.get_text(), tb.get_text())


@pytest.mark.parametrize("lengths", [(600.0,) * 7, (600.0, 800.0) * 3 + (700.0,)])
def test_grid_fixed_layout_keeps_every_label_inside_the_figure_and_apart(lengths):
    # The report saves the space-time grid without bbox_inches="tight" (one draw instead of two): so every
    # text must lie inside the figure, and no two texts of different panels (titles, tick labels, axis labels,
    # colour bar, legend) may overlap.  7 rings: two rows of 5 with three hidden cells; one length (shared
    # position axis) and mixed lengths (each panel labels its own).
    res = simulate([mixed_ring(20, L, acc_every=5, attack="type1", attack_params={"delta": 0.05})
                    for L in lengths], duration=20.0, record_every=1.0)
    fig = space_time_grid_plot(res, [f"δ = {k:+.2f}, L = {L:g} m" for k, L in enumerate(lengths)], title="t")
    assert_texts_inside_and_apart(fig, at_least=20)
    panels = [a for a in fig.axes if a.images]
    assert len(panels) == len(lengths)
    assert [p.get_ylim()[1] for p in panels] == list(lengths)


def test_fundamental_diagram_with_twenty_settings_has_distinct_colours_and_the_legend_off_the_data():
    # The report's Type II figure has 20 settings (5 × 4 gain pairs): matplotlib's 10-colour cycle would
    # repeat, and an in-axes legend of 20 entries covered the curves.
    density = np.linspace(10.0, 80.0, 8)
    flow = np.array([1000.0 + 10 * k + 0 * density for k in range(20)])
    fd = SimpleNamespace(density=density, flow=flow, collided=np.zeros_like(flow, dtype=bool),
                         labels=[f"setting {k}" for k in range(20)])
    fig = fundamental_diagram_plot(fd)
    ax = fig.axes[0]
    FigureCanvasAgg(fig).draw()
    colors = {tuple(np.round(to_rgba(ln.get_color()), 6)) for ln in ax.get_lines()}
    assert len(colors) == 20
    legend = ax.get_legend()
    assert len(legend.get_texts()) == 20
    assert not _boxes_overlap(legend.get_window_extent(), ax.get_window_extent())
