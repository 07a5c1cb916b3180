"""CLI: analyze and ring subcommands, JSON keys, one-line errors with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from stabtools.cli import main


def run(argv, capsys):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_analyze_json_keys_and_values(capsys):
    code, out, err = run(
        "analyze --model ovrv --set k1=0.05 --set k2=0.10 --set tau=2.5 --set eta=21.51 --speed 15 --json".split(),
        capsys,
    )
    assert code == 0 and err == ""
    d = json.loads(out)
    for key in ("model", "params", "equilibrium", "beta", "rdc_ok", "lambda2", "string_stable", "hinf_norm",
                "hinf_frequency"):
        assert key in d
    assert d["equilibrium"]["gap"] == pytest.approx(21.51 + 2.5 * 15)
    assert d["beta"] == pytest.approx([0.05, 0.10, -0.125])
    assert d["lambda2"] == pytest.approx(0.76)  # eq. 3.17 with Table 1 (19/25)
    assert d["string_stable"] is False and d["rdc_ok"] is True


def test_analyze_custom_expression_and_gap(capsys):
    code, out, _ = run(["analyze", "--expr", "k1*(s - eta - tau*v) + k2*dv", "--set", "k1=0.05", "--set", "k2=0.1",
                        "--set", "eta=21.51", "--set", "tau=2.5", "--gap", "59.01", "--json"], capsys)
    assert code == 0
    d = json.loads(out)
    assert d["equilibrium"]["speed"] == pytest.approx(15.0) and d["lambda2"] == pytest.approx(0.76)


def test_analyze_table(capsys):
    code, out, _ = run(["analyze", "--model", "idm", "--speed", "10"], capsys)
    assert code == 0 and "lambda2" in out and "RDC" in out


def test_ring_json(capsys):
    code, out, _ = run("ring --vehicles 40 --length 1400 --acc-every 5 --json".split(), capsys)
    assert code == 0
    d = json.loads(out)
    for key in ("equilibrium_speed", "gaps", "max_real_eig", "stable", "per_vehicle_lambda2"):
        assert key in d
    assert set(d["gaps"]) == {"HDV", "ACC"}
    code, out, _ = run("ring --acc-every 0 --json".split(), capsys)
    assert json.loads(out)["stable"] is True and set(json.loads(out)["gaps"]) == {"HDV"}


def test_ring_attack_json(capsys):
    code, out, _ = run("ring --attack type1 --delta 0.06 --json".split(), capsys)
    d = json.loads(out)
    assert code == 0 and set(d["per_vehicle_lambda2"]) == {"HDV", "ACC", "attacked ACC"}


@pytest.mark.parametrize(
    "argv, message",
    [
        ("analyze --model idn", "unknown model 'idn'"),
        ("analyze --set k3=1", "unknown parameter 'k3'"),
        ("analyze --set k1", "malformed --set 'k1'"),
        ("analyze --set k1=abc", "is not a number"),
        ("analyze --set k1=-0.1", "The 'k1' parameter of ovrv must be > 0. Got -0.1 instead."),
        ("analyze --model idm --speed 40", "no equilibrium gap"),
        ("analyze --model idm --gap 1", "no equilibrium speed"),
        ("analyze --speed -1", "at speed -1 m/s (speeds must be >= 0)"),
        ("analyze --gap 0", "at gap 0 m (gaps must be > 0)"),
        ("ring --length 150", "impossible ring"),
        ("ring --delta 0.1", "needs --attack"),
        ("ring --attack type1 --delta1 0.1", "does not apply"),
        ("ring --attack type2 --delta1 -1.5", "The 'delta1' parameter"),
        ("ring --attack type4", "invalid choice"),
    ],
)
def test_bad_input_one_line_exit_2(argv, message, capsys):
    code, out, err = run(argv.split(), capsys)
    assert code == 2
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_bad_expression(capsys):
    code, _, err = run(["analyze", "--expr", "__import__('os').system('true')"], capsys)
    assert code == 2 and "not allowed" in err and err.count("\n") == 1


def test_console_script_exit_code_and_no_traceback():
    proc = subprocess.run([sys.executable, "-m", "stabtools.cli", "analyze", "--model", "nope"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip() == "stabtools: error: unknown model 'nope'; choose from fvdm, idm, ovm, ovrv"


def test_analyze_loads_only_what_it_uses():
    # Startup (issue 14 item 3): `stabtools analyze` needs sympy and numpy, not the plotting, control or
    # optimisation stacks, nor numpy's lazily loaded f2py/testing (sympy's "numpy" lambdify namespace would run
    # `from numpy import *` and load them: ~0.2 s of every process start).
    code = ("import contextlib, io, json, sys\nfrom stabtools.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()) as out:\n"
            "    code = main(['analyze', '--model', 'ovrv', '--json'])\n"
            "heavy = ('numpy.f2py', 'numpy.testing', 'matplotlib', 'control', 'casadi', 'scipy', 'numba')\n"
            "print(json.dumps([code, json.loads(out.getvalue())['lambda2'], [m for m in heavy if m in sys.modules]]))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    code, lambda2, loaded = json.loads(proc.stdout)
    # λ2 of OVRV at Table 1 parameters, v = 15 m/s: eq. 3.17 gives 19/25 (as in the first test)
    assert code == 0 and lambda2 == pytest.approx(0.76) and loaded == []


def test_analyze_json_names_beta3_when_lambda2_is_undefined(capsys):
    # f = s - 10 + dv has f_v = beta3 = 0 (hand derivative), so eq. 3.2's 1/beta3**3 is undefined: lambda2 is null
    # and its reason names beta3 (a model with beta1 = 0 but beta3 != 0 has the finite lambda2 = 0 instead).
    assert main(["analyze", "--expr", "s - 10 + dv", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["beta"] == [1.0, 1.0, 0.0]
    assert out["lambda2"] is None
    assert "beta3 = 0" in out["lambda2_reason"]
