"""The process entry point :func:`stabtools.cli.main.console` (``stabtools`` / ``python -m stabtools.cli``)."""

import os
import subprocess
import sys

import pytest

from stabtools.cli.main import BLAS_THREAD_VARIABLES

_PROBE = ("import os, sys; sys.argv = ['stabtools', '--version']{pre}; from stabtools.cli.main import console; "
          "code = console(); print(repr(os.environ.get('OPENBLAS_NUM_THREADS')), code)")


def _run(env_extra: dict, pre: str = "") -> str:
    env = {k: v for k, v in os.environ.items() if k not in BLAS_THREAD_VARIABLES}
    env.update(env_extra)
    out = subprocess.run([sys.executable, "-c", _PROBE.format(pre=pre)], capture_output=True, text=True, env=env,
                         check=True)
    return out.stdout.strip().splitlines()[-1]


def test_console_defaults_blas_to_one_thread():
    assert _run({}) == "'1' 0"


@pytest.mark.parametrize("var", BLAS_THREAD_VARIABLES)
def test_console_keeps_an_explicit_thread_setting(var):
    # the user's choice wins: OPENBLAS_NUM_THREADS is left as given (or unset when another variable is set)
    expected = "'3' 0" if var == "OPENBLAS_NUM_THREADS" else "None 0"
    assert _run({var: "3"}) == expected


def test_console_does_not_touch_an_already_loaded_numpy():
    # numpy's BLAS reads the variable when it loads: setting it afterwards would only mislead child processes
    assert _run({}, pre="; import numpy") == "None 0"


def test_main_leaves_the_environment_alone():
    from stabtools.cli.main import main

    before = dict(os.environ)
    assert main(["--version"]) == 0
    assert dict(os.environ) == before


def test_the_console_script_entry_point_takes_an_argument_list(capsys):
    # the reliability bench calls the installed entry point in-process with each generated argv
    from stabtools.bench.reliability import _cli_main

    entry = _cli_main()
    assert entry(["--version"]) == 0
    assert capsys.readouterr().out.startswith("stabtools ")
    assert entry(["simulate", "--vehicles", "-1"]) == 2
