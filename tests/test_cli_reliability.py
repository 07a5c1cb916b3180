"""CLI reliability: the issue's examples, paths, limits, strict JSON, SIGINT, global state and startup cost."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import pytest

from stabtools.cli import main


def run(argv, capsys):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


def one_error_line(code, err):
    return code == 2 and err.count("\n") == 1 and err.startswith("stabtools: error: ") and "Traceback" not in err


@pytest.mark.parametrize("argv, message", [
    (["analyze", "--expr", "0**-1"], "is undefined ('zoo')"),
    (["analyze", "--expr", "s**sqrt(-1)"], "complex-valued"),
    (["analyze", "--expr", "sqrt(-s)"], "complex-valued"),
    (["analyze", "--expr", "sqrt(dv) + s - v"], "∂f/∂dv at dv = 0 is undefined"),
    (["analyze", "--expr", "*".join(["s"] * 900)], "syntax nodes"),
    (["analyze", "--expr=" + "-" * 1500 + "s"], "nests deeper than 40"),
    (["analyze", "--expr", "exp(" * 25 + "s" + ")" * 25], "transcendental functions deeper than 4"),
    (["analyze", "--expr", "(" * 300 + "s" + ")" * 300], "nests brackets 300 deep"),
    (["simulate", "--dt", "5e-324"], "inf steps; limit 1000000 steps"),
    (["simulate", "--duration", "1e9"], "1e+10 steps × 40 vehicles would need ~"),
    (["simulate", "--dt", "1e-6", "--duration", "30"], "3e+07 steps"),
    (["simulate", "--dt", "nan"], "is not a finite number"),
    (["simulate", "--vehicles", "10", "--dip-vehicle", "99"], "--dip-vehicle must be in [0, 9]"),
    (["ring", "--vehicles", "10000000"], "--vehicles = 10000000 exceeds the limit 100000"),
    (["ring", "--vehicles", "4000"], "dense 8000×8000 eigen-solve"),
    (["regions", "--attack", "type2", "--n-grid", "99999999999"], "1e+22 grid points (2-D) would need"),
    (["regions", "--attack", "type1", "--n-grid", "1000000"], "limit 250000"),
    (["report", "--format", "md,md"], "format 'md' given twice"),
    (["report", "--format", "pdf"], "unknown format 'pdf'"),
    (["report", "/etc/passwd/x.toml"], "cannot read spec '/etc/passwd/x.toml': Not a directory"),
    (["report", "/nonexistent/x.toml"], "No such file or directory"),
    (["report", "--out", "/etc/passwd/x"], "parent '/etc/passwd' is not a directory"),
    (["report", "--out", "x" * 300], "File name too long"),
    (["report", "--out", "/proc/stabtools-x"], "cannot write in '/proc'"),
    (["simulate", "--max-memory", "1k"], "limit 1 KiB (--max-memory)"),
    (["simulate", "--limit", "max_stepz=3"], "unknown limit 'max_stepz'"),
    (["bench", "--only", "nope"], "argument --only: invalid choice: 'nope'"),
    (["analyze", "--vehicles", "3"], "unrecognized arguments"),
])
def test_issue_examples_one_line_exit_2(argv, message, capsys):
    code, _, err = run(argv, capsys)
    assert one_error_line(code, err), err
    assert message in err


def test_spec_file_problems(tmp_path, capsys):
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
    code, _, err = run(["report", str(deep)], capsys)
    assert one_error_line(code, err) and "nested arrays/inline tables; limit 16" in err
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe name = 1\n")
    code, _, err = run(["report", str(binary)], capsys)
    assert one_error_line(code, err) and "not UTF-8" in err
    code, _, err = run(["report", str(tmp_path)], capsys)
    assert one_error_line(code, err) and "Is a directory" in err


def test_output_file_problems(tmp_path, capsys):
    (tmp_path / "f").write_text("x")
    for path, reason in ((tmp_path / "f" / "x.csv", "is not a directory"), (tmp_path, "Is a directory"),
                         (tmp_path / ("y" * 300), "File name too long"), (tmp_path / "no" / "x.csv", "does not exist")):
        code, _, err = run(["simulate", "--vehicles", "5", "--length", "200", "--duration", "1", "--csv", str(path)],
                           capsys)
        assert one_error_line(code, err) and reason in err, err


def test_no_arguments_one_line_with_hint(capsys):
    code, out, err = run([], capsys)
    assert one_error_line(code, err) and "no command given" in err and "--help" in err and out == ""


def test_help_and_version_exit_0(capsys):
    assert main(["--version"]) == 0
    assert "stabtools" in capsys.readouterr().out
    assert main(["--help"]) == 0


def test_strict_json_with_reasons(capsys):
    code, out, _ = run(["analyze", "--expr=0", "--json"], capsys)
    assert code == 0
    d = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-finite constant {c}"))
    # f = 0: every partial derivative is 0, and eq. 3.2 divides by beta3**3 (the reason names beta3)
    assert d["lambda2"] is None and "beta3 = 0" in d["lambda2_reason"]
    assert "nan" not in out.lower().replace("nan)", "")  # no "nan" strings
    code, out, _ = run(["analyze", "--model", "ovm", "--gap", "1e6", "--json"], capsys)
    d = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-finite constant {c}"))
    assert code == 0 and d["hinf_norm"] is None and d["hinf_norm_reason"]


def test_sigint_exit_130_one_line(monkeypatch, capsys):
    import stabtools.cli.analyze as analyze

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(analyze, "run", interrupted)
    code, _, err = run(["analyze"], capsys)
    assert code == 130 and err == "stabtools: interrupted\n"


def test_internal_error_is_one_line_exit_1(monkeypatch, capsys):
    import stabtools.cli.analyze as analyze

    def broken(args):
        raise TypeError("boom")

    monkeypatch.setattr(analyze, "run", broken)
    code, _, err = run(["analyze"], capsys)
    assert code == 1 and err == "stabtools: internal error: TypeError: boom\n"


def test_no_global_state_outlives_a_call(capsys):
    before = (warnings.formatwarning, warnings.showwarning, list(warnings.filters))
    run(["analyze", "--model", "ovrv", "--json"], capsys)
    run(["analyze", "--model", "idn"], capsys)
    assert (warnings.formatwarning, warnings.showwarning, list(warnings.filters)) == before


def test_warnings_do_not_break_the_one_line_error(monkeypatch, capsys):
    import stabtools.cli.analyze as analyze
    from stabtools.core.errors import ParameterError

    def warns_then_fails(args):
        warnings.warn("noise", RuntimeWarning, stacklevel=1)
        raise ParameterError("bad")

    monkeypatch.setattr(analyze, "run", warns_then_fails)
    code, _, err = run(["analyze"], capsys)
    assert err == "stabtools: error: bad\n" and code == 2


def test_cli_constants_agree_with_the_library():
    from stabtools.cli._common import ATTACK_CHOICES
    from stabtools.cli.report import FORMAT_NAMES
    from stabtools.cli.simulate import SCHEME_NAMES
    from stabtools.models.attacks import ATTACKS

    assert ATTACK_CHOICES == tuple(ATTACKS)
    writer = sys.modules[__import__("stabtools").write_report.__module__]
    assert FORMAT_NAMES == tuple(writer.FORMATS)
    api = sys.modules[__import__("stabtools").simulate.__module__]
    assert SCHEME_NAMES == tuple(api.SCHEMES)


HEAVY = ("matplotlib.pyplot", "control", "casadi", "sympy", "scipy", "numpy")


def test_import_and_parser_load_no_heavy_module():
    code = ("import sys, importlib, stabtools; importlib.import_module('stabtools.cli.main').build_parser(); "
            f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_help_is_fast():
    code = ("import time, contextlib, io; t = time.process_time(); from stabtools.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()): main(['--help'])\n"
            "print(time.process_time() - t)")
    cpu = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    assert cpu < 0.3  # CPU seconds (wall time on a loaded machine is noisy)
