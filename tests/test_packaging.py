"""Packaging: the shipped specs are package data and work from a wheel installed outside the repository.

The wheel test is ``slow``: it builds the wheel (``pip wheel . --no-deps``), installs it into a fresh venv
(``--system-site-packages`` for the dependencies, ``--no-deps --force-reinstall`` for stabtools itself) outside
the repository and runs the CLI from a directory outside the repository.  A reduced calibration report takes
about 100 s here, so the wheel test loads every ``--example`` spec from the installed package (fully validated,
the ring equilibrium included), runs ``stabtools analyze`` and checks the ``--example`` flag's errors, instead
of building a report.
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys
import sysconfig
import venv

import pytest

from stabtools.cli import main
from stabtools.cli.report import EXAMPLES, example_spec_path
from stabtools.report.spec import load_spec

ROOT = pathlib.Path(__file__).resolve().parents[1]
REPORTS = ROOT / "reports"


@pytest.mark.parametrize("name", EXAMPLES)
def test_packaged_spec_is_a_byte_copy_of_reports(name):
    assert example_spec_path(name).read_bytes() == (REPORTS / f"{name}.toml").read_bytes()


def test_every_shipped_report_spec_is_packaged():
    assert {p.stem for p in REPORTS.glob("*.toml")} == set(EXAMPLES)


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_specs_load(name):
    assert load_spec(example_spec_path(name), size="reduced").size == "reduced"


def test_example_and_spec_are_exclusive(tmp_path, capsys):
    assert main(["report", str(REPORTS / "paper.toml"), "--example", "paper", "--out", str(tmp_path / "o")]) == 2
    assert "give either a SPEC file or --example, not both" in capsys.readouterr().err
    try:
        code = main(["report", "--example", "nope"])
    except SystemExit as exc:  # argparse's own exit
        code = exc.code
    assert code == 2
    assert "invalid choice: 'nope'" in capsys.readouterr().err


def test_pyproject_ships_the_data_and_metadata():
    import tomllib

    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    data = meta["tool"]["setuptools"]["package-data"]["stabtools"]
    assert "py.typed" in data and "data/*.toml" in data
    assert any(c.startswith("Programming Language :: Python :: 3.11") for c in meta["project"]["classifiers"])
    assert any(d.startswith("markdown-it-py") for d in meta["project"]["dependencies"])


def test_classifiers_are_valid_and_urls_are_real():
    # Every classifier must be one PyPI accepts (the trove-classifiers package is PyPI's own list); the Python
    # versions listed include the one running these tests (CI's) and respect requires-python; project URLs, if
    # any, must be web addresses (the project has none: no public repository or documentation site; see pyproject.toml).
    import tomllib

    trove = pytest.importorskip("trove_classifiers", reason="trove-classifiers (test extra) is not installed")
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    unknown = [c for c in project["classifiers"] if c not in trove.classifiers]
    assert unknown == []
    versions = {c.rsplit(" :: ", 1)[1] for c in project["classifiers"]
                if c.startswith("Programming Language :: Python :: 3.")}
    assert f"{sys.version_info.major}.{sys.version_info.minor}" in versions
    low = tuple(int(x) for x in project["requires-python"].removeprefix(">=").split("."))
    assert all(tuple(int(x) for x in v.split(".")) >= low for v in versions)
    for name, url in project.get("urls", {}).items():
        assert url.startswith("https://"), (name, url)
    assert "include CHANGELOG.md" in (ROOT / "MANIFEST.in").read_text() and (ROOT / "CHANGELOG.md").is_file()


def _run(cmd, cwd, env=None, timeout=300):
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"{cmd}: exit {proc.returncode}\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
    return proc


@pytest.mark.slow
def test_wheel_installs_and_runs_outside_the_repository(tmp_path):
    wheels = tmp_path / "wheels"
    _run([sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "-q",
          "-w", str(wheels)], cwd=tmp_path)
    (wheel,) = wheels.glob("stabtools-*.whl")
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(system_site_packages=True, with_pip=True).create(env_dir)
    python = str(env_dir / "bin" / "python")
    stabtools = str(env_dir / "bin" / "stabtools")
    # ``--system-site-packages`` sees the base interpreter's packages; when the tests run in a venv its
    # dependencies (numpy, control, ...) live in that venv, so its site-packages are appended too (a plain
    # path line: the editable install's finder there is not activated, the wheel below is what is imported).
    site = _run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=tmp_path)
    parent = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (pathlib.Path(site.stdout.strip()) / "stabtools-test-parent.pth").write_text("\n".join(sorted(parent)) + "\n")
    _run([python, "-m", "pip", "install", "-q", "--no-deps", "--force-reinstall", str(wheel)], cwd=tmp_path)
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["MPLBACKEND"] = "Agg"
    # The installed copy, not the editable checkout, is the one imported.
    where = _run([python, "-c", "import stabtools, pathlib; print(pathlib.Path(stabtools.__file__).parent)"],
                 cwd=work, env=env).stdout.strip()
    assert str(ROOT) not in where and str(env_dir) in where
    assert (pathlib.Path(where) / "py.typed").is_file()
    check = ("from stabtools.cli.report import EXAMPLES, example_spec_path\n"
             "from stabtools import load_spec\n"
             "for name in EXAMPLES:\n"
             "    print(name, load_spec(example_spec_path(name), size='reduced').size)\n")
    out = _run([python, "-c", check], cwd=work, env=env).stdout.split()
    assert out == [w for name in EXAMPLES for w in (name, "reduced")]
    proc = _run([stabtools, "analyze", "--model", "ovrv", "--speed", "15", "--json"], cwd=work, env=env)
    assert json.loads(proc.stdout)["lambda2"] == pytest.approx(0.76)
    bad = subprocess.run([stabtools, "report", "x.toml", "--example", "calibration", "--out", str(work / "o")],
                         cwd=work, env=env, capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "not both" in bad.stderr
