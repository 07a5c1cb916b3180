"""Tests of ``stabtools simulate``."""

from __future__ import annotations

import json

import numpy as np

from stabtools.cli import main


def _run(capsys, *argv):
    rc = main(["simulate", *argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_json_keys_no_collision(capsys):
    rc, out, _ = _run(capsys, "--vehicles", "10", "--length", "350", "--duration", "20", "--json")
    assert rc == 0
    obj = json.loads(out)
    assert obj["collided"] is False and obj["collisions"] == []
    assert len(obj["risk_ratio_percent"]) == 6 and obj["ttc_thresholds"][0] == 1.5
    assert obj["steps"] == 200


def test_json_collision_events(capsys):
    # delta = 0.3 > tau k1: the attacked ACCs' gap 21.51 - 3.5 v m vanishes at 6.1 m/s, before the 300 m free are
    # taken up, so the ring has no equilibrium (exit 2 with the reason) and starts from uniform gaps at 5 m/s
    args = ("--vehicles", "10", "--length", "350", "--attack", "type1", "--delta", "0.3", "--duration", "200",
            "--dip", "3", "--json")
    rc, _, err = _run(capsys, *args)
    assert rc == 2 and "has no equilibrium" in err
    rc, out, _ = _run(capsys, *args, "--initial", "uniform", "--speed", "5")
    assert rc == 0
    obj = json.loads(out)
    assert obj["collided"] is True
    ev = obj["collisions"][0]
    assert set(ev) >= {"time", "follower", "leader"}
    assert ev["leader"] == (ev["follower"] - 1) % 10


def test_all_human_ring_and_table(capsys):
    rc, out, _ = _run(capsys, "--vehicles", "10", "--length", "350", "--acc-every", "0", "--duration", "10")
    assert rc == 0
    assert "collided" in out and "p_r TTC<4s [%]" in out


def test_bad_input_exit_2(capsys, tmp_path):
    rc, _, err = _run(capsys, "--duration", "-5")
    assert rc == 2 and err.count("\n") == 1 and "'duration'" in err
    rc, _, err = _run(capsys, "--vehicles", "10", "--length", "350", "--dip", "500", "--duration", "5")
    assert rc == 2 and "'dip'" in err
    rc, _, err = _run(capsys, "--duration", "5", "--csv", str(tmp_path / "missing" / "x.csv"))
    assert rc == 2 and "does not exist" in err


def test_outputs_written(capsys, tmp_path):
    png, csv, npz = tmp_path / "st.png", tmp_path / "st.csv", tmp_path / "st.npz"
    rc, _, _ = _run(capsys, "--vehicles", "10", "--length", "350", "--duration", "10", "--record-every", "1",
                    "--png", str(png), "--csv", str(csv), "--npz", str(npz), "--json")
    assert rc == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert rows.shape == (11 * 10, 6)
    with np.load(npz) as z:
        assert z["position"].shape == (11, 10)
        assert list(z["labels"][:5]) == ["HDV", "HDV", "HDV", "HDV", "ACC"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["st.csv", "st.npz", "st.png"]  # no temporaries left


def test_energy_json_per_class_and_ring(capsys):
    rc, out, _ = _run(capsys, "--vehicles", "10", "--length", "350", "--duration", "20", "--energy", "vt-cpem",
                      "--json")
    assert rc == 0
    e = json.loads(out)["energy"]
    assert e["model"] == "vt-cpem" and e["per_100km_unit"] == "kWh/100km"
    assert set(e["classes"]) == {"HDV", "ACC"} and e["ring"]["vehicles"] == 10
    assert 5.0 < e["ring"]["per_100km"] < 30.0
    assert "relative_change" not in e  # no attack: no reference run


def test_energy_attack_relative_to_unattacked(capsys):
    argv = ("--vehicles", "20", "--length", "700", "--duration", "60", "--warmup", "10", "--energy", "vt-cpfm",
            "--json")
    rc, out, _ = _run(capsys, *argv, "--attack", "type1", "--delta", "0.1")
    assert rc == 0
    obj = json.loads(out)
    e = obj["energy"]
    assert e["per_100km_unit"] == "L/100km" and set(e["classes"]) == {"HDV", "ACC", "attacked ACC"}
    assert set(e["relative_change"]) == {"ring", "HDV", "ACC", "attacked ACC"}
    assert set(e["unattacked"]["classes"]) == {"HDV", "ACC"}
    # the reference equals a separate unattacked run, and scenario 0 is unchanged by the batch
    _, plain, _ = _run(capsys, *argv)
    ref = json.loads(plain)["energy"]
    assert e["unattacked"]["ring"] == ref["ring"]
    assert e["relative_change"]["ring"] == e["ring"]["per_100km"] / ref["ring"]["per_100km"] - 1.0
    _, alone, _ = _run(capsys, *argv[:-3], "--json", "--attack", "type1", "--delta", "0.1")
    how = {"energy", "engine", "engine_note"}  # engine_note quotes the batch's size: how it ran, not the result
    assert {k: v for k, v in json.loads(alone).items() if k not in how} == {k: v for k, v in obj.items()
                                                                          if k not in how}


def test_energy_table_and_names():
    from stabtools.cli.simulate import ENERGY_NAMES
    from stabtools.sim.energy import ENERGY_MODELS

    assert sorted(ENERGY_NAMES) == sorted(ENERGY_MODELS)


def test_energy_table_output(capsys):
    rc, out, _ = _run(capsys, "--vehicles", "10", "--length", "350", "--duration", "10", "--energy", "vt-cpfm",
                      "--attack", "type1", "--delta", "0.05")
    assert rc == 0
    assert "energy ring [L/100km]" in out and "energy change attacked ACC vs unattacked [%]" in out
