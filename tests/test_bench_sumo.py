"""The SUMO benchmark's whole-process timer (the comparison itself is a benchmark, never a timed test)."""

from __future__ import annotations

import sys

import pytest

from stabtools.bench.sumo import process_times


def test_process_times_returns_the_childs_output_and_its_own_cpu_time():
    # a child that burns CPU: its rusage CPU time must be counted, not this process's
    code = "import time; t = time.process_time()\nwhile time.process_time() - t < 0.2: pass\nprint('done')"
    wall, cpu, out = process_times([sys.executable, "-c", code])
    assert out.strip() == "done"
    assert cpu >= 0.2 and wall >= cpu * 0.5


def test_process_times_failure_names_the_last_stderr_line():
    with pytest.raises(RuntimeError, match="exited with 3: boom"):
        process_times([sys.executable, "-c", "import sys; print('x', file=sys.stderr); sys.exit('boom') if 0 else "
                                             "(print('boom', file=sys.stderr), sys.exit(3))"])
