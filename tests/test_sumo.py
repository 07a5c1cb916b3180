"""SUMO cross-validation (stabtools.studies.sumo): export files and the all-IDM comparison at small size."""

from __future__ import annotations

import pytest

from stabtools.cli.main import main
from stabtools.core.errors import ParameterError
from stabtools.studies.sumo import crosscheck, export, sumo_available


@pytest.fixture
def _sumo():
    # checked when a test runs, not at collection: loading libsumo costs every xdist worker ~0.3 s
    ok, why = sumo_available()
    if not ok:
        pytest.skip(f"{why}; .ci/run installs the [sumo] extra")


needs_sumo = pytest.mark.usefixtures("_sumo")


@needs_sumo
def test_export_writes_scenario(tmp_path):
    ex = export(tmp_path, vehicles=10, length=300.0, dt=0.1, duration=30.0, hdv_params={"T": 1.2})
    routes = ex.routes.read_text()
    assert 'carFollowModel="IDM"' in routes and 'tau="1.2"' in routes and 'sigma="0"' in routes
    assert 'speedDev="0"' in routes and routes.count('insertionChecks="none"') == 10
    assert 'stepping="0.1"' in routes and 'minGap="2.0"' in routes
    cfg = ex.config.read_text()
    assert '<step-length value="0.1"/>' in cfg and '<step-method.ballistic value="false"/>' in cfg
    assert ex.network.exists() and ex.edge_length == pytest.approx(75.0)


def test_export_refuses_acc_rings(tmp_path):
    import stabtools as st
    from stabtools.studies.sumo_export import export_ring

    ring = st.mixed_ring(10, 300.0, acc_every=5)
    with pytest.raises(ParameterError, match="only all-IDM rings"):
        export_ring(ring, tmp_path, x0=[0.0] * 10, v0=[1.0] * 10, dt=0.1, duration=10.0)


@needs_sumo
def test_ballistic_agrees_to_roundoff():
    c = crosscheck(vehicles=10, length=300.0, duration=120.0, dt=0.1, scheme="ballistic", report_every=30.0)
    assert c.max_speed_deviation < 1e-9 and c.max_position_deviation < 1e-8
    assert c.final_mean_speed["sumo"] == pytest.approx(c.equilibrium_speed, abs=1e-2)
    assert c.onset_time["sumo"] == c.onset_time["stabtools"]


@needs_sumo
def test_sumo_euler_differs_at_order_dt():
    c = crosscheck(vehicles=10, length=300.0, duration=60.0, dt=0.1, scheme="euler", report_every=30.0)
    assert 1e-5 < c.max_speed_deviation < 0.1  # x += v_new dt (SUMO) vs x += v dt (stabtools)


@needs_sumo
def test_cli_crosscheck(capsys):
    assert main(["crosscheck-sumo", "--vehicles", "8", "--length", "240", "--duration", "20",
                 "--scheme", "ballistic", "--report-every", "10"]) == 0
    assert "ballistic (both)" in capsys.readouterr().out
