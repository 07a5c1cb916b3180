"""Shared test plumbing: non-interactive matplotlib, figures closed after each test, results that several
tests only read built once per test session (across pytest-xdist workers too), and the tests that share an
expensive fixture kept on one xdist worker."""

from __future__ import annotations

import fcntl
import inspect
import os
import pickle
import sys
from pathlib import Path

# One BLAS/OpenMP thread per process, set before numpy loads: pytest-xdist already runs one worker per core, and
# a multi-threaded OpenBLAS on a busy machine spins (a 400 x 400 eigvals: 5x the CPU time).  Children (report
# process pools, subprocess tests) inherit it.  An explicit setting in the environment wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

# Bytecode of the test modules (pytest's assert-rewritten copies) and of the package is cached in the gitignored
# __pycache__ directories even where PYTHONDONTWRITEBYTECODE=1 is set in the environment: otherwise every xdist
# worker rewrites and compiles all of them again at each run (~3.5 CPU-s per worker on a 2-core machine).
sys.dont_write_bytecode = False

import pytest  # noqa: E402


def pytest_configure(config):
    """Non-interactive matplotlib, and property tests that draw the same examples every run (a failure always
    reproduces), in each process that runs tests: not in the pytest-xdist controller, which runs none (their
    imports cost 0.6 s of its start-up, before it starts the workers)."""
    if os.environ.get("PYTEST_XDIST_WORKER") is None and config.getoption("numprocesses", None):
        return
    import matplotlib
    from hypothesis import settings

    matplotlib.use("Agg")
    settings.register_profile("stabtools", derandomize=True, deadline=None)
    settings.load_profile("stabtools")


TESTS = Path(__file__).resolve().parent


def _shared_fixtures(item) -> list[str]:
    """The module- and session-scoped fixtures of this test suite (not pytest's own) that ``item`` uses."""
    out = []
    for name in item.fixturenames:
        defs = item._fixtureinfo.name2fixturedefs.get(name)
        if not defs or defs[-1].scope not in ("module", "package", "session"):
            continue
        try:
            here = Path(inspect.getfile(defs[-1].func)).resolve().parent == TESTS
        except TypeError:  # a fixture without a Python source file
            here = False
        if here:
            out.append(f"{Path(inspect.getfile(defs[-1].func)).stem}::{name}")
    return out


def pytest_collection_modifyitems(config, items):
    """Put the tests that share a module- or session-scoped fixture into one ``xdist_group``.

    With ``--dist loadgroup`` (pyproject addopts) each group runs on one xdist worker, so the fixture is built
    once (``load`` would hand a module's tests to both workers, each building it) and no worker sits waiting
    on :func:`session_once`'s lock while another builds.  Tests linked through any shared fixture form one
    group (union-find over the fixtures); pytest-xdist schedules the larger groups first.  Without xdist the
    marks do nothing.
    """
    parent: dict[str, str] = {}

    def find(x: str) -> str:
        while parent.setdefault(x, x) != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    shared = [(item, _shared_fixtures(item)) for item in items]
    for _, names in shared:
        for a, b in zip(names, names[1:], strict=False):
            parent[find(a)] = find(b)
    for item, names in shared:
        if names:
            item.add_marker(pytest.mark.xdist_group(find(names[0])))


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    # pyplot is not imported here (0.5 s, on the xdist controller's start-up path too): if no test imported
    # it, no pyplot figure is open
    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None:
        plt.close("all")


def session_once(tmp_path_factory, name: str, build):
    """``build()`` run once per test session, whichever xdist worker asks first; the others load its result.

    The result is pickled into the session's shared temporary directory (the parent of every worker's
    ``basetemp``, new for each session, so nothing from an earlier run or another checkout is ever read) under
    an exclusive file lock: the first worker builds, the others wait for it and unpickle.
    """
    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent
    path = root / f"session-{name}.pickle"
    with open(root / f"session-{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if path.exists():
            return pickle.loads(path.read_bytes())
        value = build()
        tmp = path.with_suffix(".tmp")
        tmp.write_bytes(pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL))
        tmp.replace(path)
        return value


@pytest.fixture(scope="session")
def reduced_report(tmp_path_factory):
    """The default (paper) report at ``size="reduced"``, built in this process (``jobs=1``); tests only read it.

    One process: a worker process for the build would pay its own imports and caches (~8 CPU-s) while the
    other xdist worker already keeps the second core busy.  The multi-process build is checked against the
    serial one by tests/test_report_build.py (``jobs`` 1, 2 and 3 on a small spec; the reduced paper report
    at ``jobs=2`` in the slow suite).
    """
    from stabtools.report.build import build_report

    return session_once(tmp_path_factory, "reduced-report", lambda: build_report(size="reduced", jobs=1))
