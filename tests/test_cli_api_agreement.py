"""The CLI and the Python API refuse the same inputs with the same message (issue 10).

For each subcommand and its API entry point (analyze/linearize, ring/analyze_ring, regions/type1_region and
type2_region, simulate/simulate, report/load_spec) a bad input is given to both: the CLI must exit 2 with one line
``stabtools: error: <message>`` and the API must raise a ``ValueError`` subclass (ParameterError, SpecError,
EquilibriumError) whose text is ``<message>``.  Where a message names the field or the caller, the CLI spells it as
its flag and command (``ring: --vehicles``) and the API as its keyword and function (``mixed_ring: n_vehicles``);
``spelled`` maps one to the other, nothing else may differ.
"""

from __future__ import annotations

import pytest

from stabtools import (
    analyze_ring,
    linearize,
    load_spec,
    mixed_ring,
    ovrv,
    simulate,
    type1_region,
    type2_region,
)
from stabtools.cli import main
from stabtools.models.laws import get_model


def _api_message(call) -> str:
    with pytest.raises(ValueError) as info:
        call()
    return str(info.value)


def _cli_message(argv, capsys) -> str:
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, f"{argv}: exit {code}"
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("stabtools: error: "), err
    return lines[0][len("stabtools: error: "):]


def _idm():
    return get_model("idm")


CASES = [
    # analyze / linearize
    (["analyze", "--speed", "-1"], lambda: linearize(ovrv(), -1.0), {}),
    (["analyze", "--gap", "0"], lambda: linearize(ovrv(), gap=0.0), {}),
    (["analyze", "--model", "idm", "--speed", "40"], lambda: linearize(_idm(), 40.0), {}),
    (["analyze", "--set", "k1=-0.1"], lambda: linearize(ovrv(), 15.0, params={"k1": -0.1}), {}),
    (["analyze", "--set", "k3=1"], lambda: linearize(ovrv(), 15.0, params={"k3": 1.0}), {}),
    # ring / analyze_ring (mixed_ring builds the ring the CLI analyses)
    (["ring", "--vehicles", "1"], lambda: analyze_ring(mixed_ring(1)), {}),
    (["ring", "--vehicles", "200000"], lambda: analyze_ring(mixed_ring(200000, 1e7)),
     {"ring: --vehicles": "mixed_ring: n_vehicles"}),
    (["ring", "--length", "-5"], lambda: analyze_ring(mixed_ring(40, -5.0)), {}),
    (["ring", "--length", "150"], lambda: analyze_ring(mixed_ring(40, 150.0)), {}),
    (["ring", "--acc-every", "-1"], lambda: analyze_ring(mixed_ring(acc_every=-1)), {}),
    (["ring", "--attacked-every", "-1"], lambda: analyze_ring(mixed_ring(attacked_every=-1)), {}),
    # regions / type1_region, type2_region
    (["regions", "--attack", "type1", "--bounds", "delta=0.5:0.2"], lambda: type1_region(ovrv(), 15.0, (0.5, 0.2)),
     {}),
    (["regions", "--attack", "type1", "--bounds", "delta=0.2:0.2"], lambda: type1_region(ovrv(), 15.0, (0.2, 0.2)),
     {}),
    (["regions", "--attack", "type2", "--bounds", "delta1=-1.5:0.5"],
     lambda: type2_region(ovrv(), 15.0, ((-1.5, 0.5), (-0.99, 1.0))), {}),
    (["regions", "--attack", "type1", "--n-grid", "1000000"], lambda: type1_region(ovrv(), 15.0, n_grid=1_000_000),
     {"regions: --n-grid": "type1_region: n_grid"}),
    (["regions", "--attack", "type2", "--n-grid", "99999999999"],
     lambda: type2_region(ovrv(), 15.0, n_grid=99_999_999_999), {"regions: --n-grid": "type2_region: n_grid"}),
    (["regions", "--attack", "type1", "--n-grid", "1"], lambda: type1_region(ovrv(), 15.0, n_grid=1),
     {"'--n-grid'": "'n_grid'"}),
    (["regions", "--attack", "type1", "--speed", "-3"], lambda: type1_region(ovrv(), -3.0), {}),
    (["regions", "--model", "idm", "--attack", "type2", "--speed", "31"], lambda: type2_region(_idm(), 31.0), {}),
    # simulate / simulate (the CLI's ring is mixed_ring's)
    (["simulate", "--duration", "1e9"], lambda: simulate([mixed_ring()], duration=1e9, dt=0.1), {}),
    (["simulate", "--dt", "1e-6", "--duration", "30"], lambda: simulate([mixed_ring()], duration=30.0, dt=1e-6),
     {}),
    (["simulate", "--dt", "-1"], lambda: simulate([mixed_ring()], duration=10.0, dt=-1.0), {}),
    (["simulate", "--duration", "-1"], lambda: simulate([mixed_ring()], duration=-1.0, dt=0.1), {}),
    (["simulate", "--vehicles", "1"], lambda: simulate([mixed_ring(1)], duration=1.0, dt=0.1), {}),
]


@pytest.mark.parametrize("argv, call, spelled", CASES, ids=[" ".join(c[0]) for c in CASES])
def test_same_input_same_message(argv, call, spelled, capsys):
    cli = _cli_message(argv, capsys)
    api = _api_message(call)
    for cli_name, api_name in spelled.items():
        assert cli_name in cli, f"{cli!r} does not spell {cli_name!r}"
        cli = cli.replace(cli_name, api_name)
    assert cli == api


def _spec_cases(tmp_path):
    """report / load_spec: bad files and bad TOML contents (the CLI checks the file before loading it)."""
    missing = tmp_path / "missing.toml"
    not_dir = tmp_path / "file.txt"
    not_dir.write_text("x\n")
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"schema = 1\n\xff\xfe\n")
    bad_type = tmp_path / "bad_type.toml"
    bad_type.write_text("[ring]\nvehicles = 'forty'\n")
    bad_value = tmp_path / "bad_value.toml"
    bad_value.write_text("[ring]\nlength = nan\n")
    unknown = tmp_path / "unknown.toml"
    unknown.write_text("[ring]\nvehicle = 40\n")
    impossible = tmp_path / "impossible.toml"
    impossible.write_text("[ring]\nvehicles = 40\nlength = 150.0\n")
    return [missing, not_dir / "x.toml", tmp_path, binary, bad_type, bad_value, unknown, impossible]


def test_report_and_load_spec_agree(tmp_path, capsys):
    out = tmp_path / "out"
    for path in _spec_cases(tmp_path):
        cli = _cli_message(["report", str(path), "--out", str(out), "--quiet"], capsys)
        api = _api_message(lambda p=path: load_spec(p))
        assert cli == api, path.name
