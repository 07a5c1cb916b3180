"""Benchmark: whole-process start-up of the ``stabtools`` command (issue 14's CLI targets).

Each command is timed as a child process (wall, and CPU from its ``rusage``:
:func:`stabtools.bench.sumo.process_times`), medians of a few runs: ``stabtools --version``, ``stabtools --help``,
``stabtools analyze --model ovrv --json``, ``stabtools simulate --duration 300 --json`` (the paper's mixed ring,
warm: the compiled kernel and the law artefacts cached by an untimed first run) and ``python -c "import
stabtools"``; and which heavy modules a bare ``import stabtools`` loads (none of ``matplotlib.pyplot``,
``control``, ``casadi``, ``numba`` or ``sympy`` may) and which the warm ``simulate`` process loads (none: the laws'
artefacts come from the on-disk cache, :mod:`stabtools.linear.numerics`).

May import ``stabtools.bench`` only (layer ``bench``).
"""

from __future__ import annotations

import json
import statistics
import sys

from stabtools.bench.sumo import _stabtools_argv, process_times

__all__ = ["benchmark", "COMMANDS"]

#: The timed commands: key -> arguments after ``stabtools`` (``None``: ``python -c "import stabtools"``).
COMMANDS = {
    "version": ["--version"],
    "help": ["--help"],
    "analyze_ovrv": ["analyze", "--model", "ovrv", "--json"],
    "simulate_ring": ["simulate", "--duration", "300", "--json"],
    "import_stabtools": None,
}
#: Commands run once, untimed, before the timed runs (they fill the on-disk caches a user's second run finds).
WARM_UP = ("simulate_ring",)

_HEAVY = ("matplotlib.pyplot", "control", "casadi", "numba", "sympy")
_PROBE = ("import json, sys; import stabtools; "
          f"print(json.dumps([m for m in {_HEAVY!r} if m in sys.modules]))")
_SIMULATE_PROBE = ("import contextlib, io, json, sys\nfrom stabtools.cli.main import console\n"
                   "with contextlib.redirect_stdout(io.StringIO()): "
                   f"console({COMMANDS['simulate_ring']!r})\n"
                   f"print(json.dumps([m for m in {_HEAVY!r} if m in sys.modules]))")


def benchmark(*, quick: bool = False, repeats: int = 3) -> dict:
    """Start-up times of the ``stabtools`` command, whole processes.

    Parameters
    ----------
    quick : bool
        One run of each command instead of ``repeats``.
    repeats : int, default 3
        Runs of each command; the medians are reported.

    Returns
    -------
    dict
        ``startup.<command>.{wall,cpu}_s`` (medians) for each of :data:`COMMANDS`, ``startup.repeats`` and
        ``startup.import_stabtools.loads`` (the heavy modules ``import stabtools`` loaded: expected ``[]``) and
        ``startup.simulate_ring.loads`` (those the warm ``simulate`` process loaded: expected ``[]``).
    """
    reps = 1 if quick else max(1, int(repeats))
    out: dict = {"startup.repeats": reps}
    for key, args in COMMANDS.items():
        argv = [sys.executable, "-c", "import stabtools"] if args is None else [*_stabtools_argv(), *args]
        if key in WARM_UP:
            process_times(argv)
        rows = [process_times(argv)[:2] for _ in range(reps)]
        out[f"startup.{key}.wall_s"] = statistics.median(w for w, _ in rows)
        out[f"startup.{key}.cpu_s"] = statistics.median(c for _, c in rows)
    out["startup.import_stabtools.loads"] = json.loads(process_times([sys.executable, "-c", _PROBE])[2])
    out["startup.simulate_ring.loads"] = json.loads(process_times([sys.executable, "-c", _SIMULATE_PROBE])[2])
    return out
