"""Shared test plumbing: non-interactive matplotlib, figures closed after each test, and results that several
tests only read built once per test session (across pytest-xdist workers too)."""

from __future__ import annotations

import fcntl
import os
import pickle

# One BLAS/OpenMP thread per process, set before numpy loads: pytest-xdist already runs one worker per core, and
# a multi-threaded OpenBLAS on a busy machine spins (a 400 x 400 eigvals: 5x the CPU time).  Children (report
# process pools, subprocess tests) inherit it.  An explicit setting in the environment wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import matplotlib  # noqa: E402

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

# Property tests draw the same examples every run: a failure always reproduces.
settings.register_profile("stabtools", derandomize=True, deadline=None)
settings.load_profile("stabtools")


@pytest.fixture(autouse=True)
def _close_figures():
    yield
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
    """The default (paper) report at ``size="reduced"``, its units run on 2 processes; tests only read it."""
    from stabtools.report.build import build_report

    return session_once(tmp_path_factory, "reduced-report", lambda: build_report(size="reduced", jobs=2))
