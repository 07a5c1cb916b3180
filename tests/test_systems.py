"""python-control systems of the linearised traffic (stabtools.linear.systems).

References: the closed-form gain |G(iω)| of eq. 3.1's transfer function (``stabtools.linear.transfer.gain``,
itself checked against the textbook formula in test_transfer.py), the ring Jacobian's eigenvalues computed by
numpy, and python-control's own frequency response as the independent numerical evaluation.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from stabtools.linear.linearization import linearize
from stabtools.linear.ring import analyze_ring, mixed_ring, ring_eigenvalues, ring_jacobian
from stabtools.linear.systems import (
    platoon_system,
    platoon_transfer_function,
    string_transfer_function,
)
from stabtools.linear.transfer import gain, peak_gain
from stabtools.models.laws import idm, ovrv

PAPER_ACC = (0.05, 0.10, -0.125)  # Table 1: k1, k2, -tau*k1 (eq. 4.1)
W = np.geomspace(1e-3, 10.0, 400)


def test_linearization_transfer_function_is_named_and_matches_the_closed_form_gain():
    lin = linearize(ovrv(), 15.0)
    g = lin.transfer_function()
    assert isinstance(g, control.TransferFunction)
    assert g.input_labels == ["v_leader"] and g.output_labels == ["v"] and g.name == "ovrv"
    mag = control.frequency_response(g, W).magnitude.ravel()
    np.testing.assert_allclose(mag, gain(*lin.beta, W), rtol=1e-12)


@pytest.mark.parametrize("beta", [PAPER_ACC, (0.2, 0.6, -0.3), (0.05, 0.5, -0.4)])
def test_exact_peak_gain_agrees_with_a_dense_python_control_sweep(beta):
    # Independent check of the closed-form peak (quadratic in ω²) against python-control's response on a
    # dense grid refined around the sampled maximum.
    g = string_transfer_function(*beta)
    w = np.geomspace(1e-8, 20.0, 200_001)
    mag = control.frequency_response(g, w).magnitude.ravel()
    pk = peak_gain(*beta)
    assert pk.stable_poles
    assert mag.max() <= pk.linf_norm * (1 + 1e-12)
    assert mag.max() == pytest.approx(pk.linf_norm, rel=1e-8)
    if pk.linf_norm > 1:
        assert w[np.argmax(mag)] == pytest.approx(pk.frequency, rel=1e-3)


def test_python_control_system_norm_misses_unstable_poles_while_peak_gain_reports_them():
    # DESIGN.md: python-control 0.10 returns the L-infinity value without a pole check.  beta2 - beta3 < 0:
    # an unstable pole pair; peak_gain's H-infinity norm is inf, the L-infinity value is finite.
    beta = (0.05, 0.1, 0.2)
    pk = peak_gain(*beta)
    assert not pk.stable_poles and pk.hinf_norm == np.inf
    poles = string_transfer_function(*beta).poles()
    assert np.any(poles.real > 0)


def test_platoon_series_equals_the_product_of_gains():
    beta = np.array([PAPER_ACC, (0.2, 0.6, -0.3), (0.1, 0.4, -0.2)])
    want = np.prod([gain(*b, W) for b in beta], axis=0)
    g = platoon_transfer_function(beta)
    assert g.input_labels == ["v0"] and g.output_labels == ["v3"]
    np.testing.assert_allclose(control.frequency_response(g, W).magnitude.ravel(), want, rtol=1e-9)
    sys = platoon_system(beta)
    assert sys.output_labels == ["v1", "v2", "v3"] and sys.nstates == 6
    resp = control.frequency_response(sys, W)
    np.testing.assert_allclose(resp.magnitude[2, 0], want, rtol=1e-9)   # tail vehicle
    np.testing.assert_allclose(resp.magnitude[0, 0], gain(*beta[0], W), rtol=1e-9)


def test_platoon_system_names_must_match():
    with pytest.raises(ValueError, match="names"):
        platoon_system([PAPER_ACC, PAPER_ACC], names=["only one"])


def test_ring_state_space_poles_are_the_jacobian_eigenvalues_plus_the_neutral_mode():
    ring = mixed_ring(10, 400.0, acc_every=5)
    res = analyze_ring(ring)
    ss = res.state_space()
    m = len(res.labels)
    assert ss.state_labels[:2] == ["s0", "s1"] and ss.state_labels[m] == "v0"
    assert ss.input_labels == ["a0"] and ss.nstates == 2 * m
    np.testing.assert_array_equal(ss.A, ring_jacobian(res.beta))
    poles = np.sort_complex(ss.poles())
    full = np.sort_complex(np.linalg.eigvals(ring_jacobian(res.beta)))
    np.testing.assert_allclose(poles, full, atol=1e-9)
    # exactly one pole at 0 (the neutral mode), the others are ring_eigenvalues(exclude_neutral=True)
    assert np.sum(np.abs(poles) < 1e-9) == 1
    rest = np.sort_complex(poles[np.abs(poles) >= 1e-9])
    np.testing.assert_allclose(rest, np.sort_complex(ring_eigenvalues(res.beta)), atol=1e-9)


def test_ring_state_space_impulse_grows_when_the_ring_is_unstable():
    # The paper's ring (40 vehicles, 1400 m, every 5th an OVRV ACC) is unstable; 4 IDM drivers per ACC at
    # 60 m gaps is stable (tests/test_ring.py).  The linear response to an acceleration pulse on vehicle 0
    # must grow in the first and decay in the second (its sign follows max Re(lambda)).
    unstable = analyze_ring(mixed_ring(40, 1400.0, acc_every=5))
    stable = analyze_ring(mixed_ring(40, 40 * 60.0, acc_every=5))
    assert unstable.max_real_eig > 0 > stable.max_real_eig
    for res, grows in ((unstable, True), (stable, False)):
        t = np.linspace(0, 1500, 1501)
        y = np.squeeze(control.impulse_response(res.state_space(), t).outputs)
        early, late = np.abs(y[:, 100:300]).max(), np.abs(y[:, -200:]).max()
        assert (late > early) == grows


def test_idm_transfer_function_from_linearize():
    lin = linearize(idm(), 20.0)
    g = lin.transfer_function()
    np.testing.assert_allclose(np.abs(g(1j * W)), gain(*lin.beta, W), rtol=1e-10)


# -- the report's Bode and Nyquist figures (stabtools.plotting.systems) ------------------------------------


def _closed_form_response(beta, w):
    # G(iω) of eq. 3.1's transfer function evaluated directly from its polynomials (numpy, no python-control)
    b1, b2, b3 = beta
    s = 1j * np.asarray(w)
    return (b2 * s + b1) / (s**2 + (b2 - b3) * s + b1)


def test_bode_plot_draws_python_controls_response_and_marks_the_exact_peak():
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from stabtools.plotting.systems import bode_plot

    w = np.geomspace(1e-3, 10.0, 500)
    pk = peak_gain(*PAPER_ACC)
    fig = bode_plot({"ACC": string_transfer_function(*PAPER_ACC)}, frequency=w, peaks={"ACC": pk})
    mag_ax, ph_ax = fig.axes
    want = _closed_form_response(PAPER_ACC, w)
    curve = mag_ax.get_lines()[0]
    np.testing.assert_allclose(curve.get_ydata(), np.abs(want), rtol=1e-12)
    np.testing.assert_allclose(ph_ax.get_lines()[0].get_ydata(), np.degrees(np.unwrap(np.angle(want))), atol=1e-9)
    (dot,) = [ln for ln in mag_ax.get_lines() if ln.get_marker() == "o"]
    assert dot.get_xdata()[0] == pk.frequency and dot.get_ydata()[0] == pk.linf_norm
    # the exact peak is at least the sampled maximum (it is the supremum) and within the grid's resolution
    assert pk.linf_norm >= np.abs(want).max() and pk.linf_norm == pytest.approx(np.abs(want).max(), rel=1e-4)
    FigureCanvasAgg(fig).draw()
    (legend,) = fig.legends
    box = legend.get_window_extent()
    assert all(box.y1 <= a.get_window_extent().y0 for a in fig.axes), "the legend is below the axes"


def test_nyquist_plot_curve_is_g_of_i_omega_and_its_farthest_point_is_the_exact_peak():
    from stabtools.plotting.systems import nyquist_plot

    w = np.geomspace(1e-4, 10.0, 4000)
    pk = peak_gain(*PAPER_ACC)
    fig = nyquist_plot({"ACC": string_transfer_function(*PAPER_ACC)}, frequency=w, peaks={"ACC": pk})
    ax = fig.axes[0]
    lines = ax.get_lines()
    circle, curve, mirror = lines[0], lines[2], lines[3]
    np.testing.assert_allclose(np.hypot(circle.get_xdata(), circle.get_ydata()), 1.0, rtol=1e-12)
    want = _closed_form_response(PAPER_ACC, w)
    np.testing.assert_allclose(curve.get_xdata() + 1j * curve.get_ydata(), want, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(mirror.get_ydata(), -want.imag, atol=1e-14)
    (dot,) = [ln for ln in lines if ln.get_marker() == "o"]
    z = complex(dot.get_xdata()[0], dot.get_ydata()[0])
    assert abs(z) == pytest.approx(pk.linf_norm, rel=1e-12)
    assert abs(z) >= np.abs(want).max() * (1 - 1e-12)


def test_exact_peak_gain_agrees_with_python_controls_linfnorm():
    # control.linfnorm needs slycot's ab13dd; where it is installed it is an independent numerical norm.
    pytest.importorskip("slycot", reason="control.linfnorm needs slycot (optional backend)")
    for beta in (PAPER_ACC, (0.2, 0.6, -0.3), (0.05, 0.5, -0.4)):
        norm, _ = control.linfnorm(string_transfer_function(*beta))
        assert norm == pytest.approx(peak_gain(*beta).linf_norm, rel=1e-6)


def test_bode_plot_labels_a_platoon_with_its_grid_maximum_and_keeps_the_floor():
    from stabtools.plotting.systems import MAGNITUDE_FLOOR, bode_plot

    w = np.geomspace(1e-3, 10.0, 400)
    beta = [(0.1, 0.48, -0.18)] * 4 + [PAPER_ACC]  # one period of the paper ring: 4 drivers then the ACC
    fig = bode_plot({"platoon": platoon_transfer_function(beta)}, frequency=w)
    want = np.prod([gain(*b, w) for b in beta], axis=0)  # the closed-form gains' product
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert texts[0] == f"platoon: max |G| on the grid = {want.max():.5g}"
    assert want.min() < MAGNITUDE_FLOOR and fig.axes[0].get_ylim()[0] == MAGNITUDE_FLOOR
