"""Command-line interface: ``stabtools <command> ...``.

Each subcommand lives in ``stabtools/cli/<name>.py`` and defines ``HELP``, ``add_arguments(parser)`` and
``run(args) -> int``; it calls public library functions only, imported inside ``run`` so that ``--help`` and
``--version`` answer without loading numpy, sympy, python-control, casadi or matplotlib.

Exit codes and output (what :func:`main` guarantees for every argument list):

* ``0``: success; ``--json`` prints one strict JSON object (no NaN/Infinity: an undefined number is ``null``
  and its JSON path is listed under ``"null_reasons"``).  Warnings go to stderr, one line each.
* ``2``: bad input — usage errors, invalid values, sizes over the limits (:mod:`stabtools.core.limits`),
  unreadable or unwritable paths: exactly one line ``stabtools: error: ...`` on stderr naming the field or path.
* ``1``: an internal error (a bug): one line ``stabtools: internal error: ...``; ``STABTOOLS_TRACEBACK=1``
  shows the traceback.
* ``130``: interrupted (SIGINT): one line ``stabtools: interrupted``.

No call of :func:`main` changes global state that outlives it: warning filters are restored on return.  The
process entry point :func:`console` (the ``stabtools`` command, ``python -m stabtools.cli``) also defaults the
BLAS thread count to one before numpy loads (an explicit setting is kept).
"""

from __future__ import annotations

import argparse
import functools
import importlib
import os
import sys
import warnings

COMMANDS = ("analyze", "ring", "regions", "simulate", "report", "bench", "sweep", "export-sumo", "crosscheck-sumo")

#: Warnings printed after a successful run, at most (the rest are counted).
MAX_WARNINGS = 5


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2) instead of a usage block."""

    def error(self, message: str):
        hint = f" (see '{self.prog} --help')"
        self.exit(2, f"stabtools: error: {' '.join(message.split())}{hint}\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``stabtools`` argument parser with every subcommand (imports no numerical library).

    Returns
    -------
    argparse.ArgumentParser
    """
    from stabtools import __version__
    from stabtools.cli._common import add_limit_arguments

    parser = _Parser(prog="stabtools", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"stabtools {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        module = f"stabtools.cli.{name.replace('-', '_')}"
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:  # a subcommand still being written is left out, nothing else
            if exc.name == module:
                continue
            raise
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        add_limit_arguments(p)
        p.set_defaults(_run=module)  # looked up per call: the parser is cached, a module's run may change
    return parser


@functools.lru_cache(maxsize=1)
def _parser() -> argparse.ArgumentParser:
    """:func:`build_parser`, built once per process (about 40 ms of argparse set-up per call otherwise; parsing
    does not change the parser, so every call sees the same one)."""
    return build_parser()


#: Environment variables that set the BLAS/OpenMP thread count; :func:`console` sets the first to 1 when none is set.
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def console(argv: list[str] | None = None) -> int:
    """The ``stabtools`` command and ``python -m stabtools.cli``: :func:`main` in a fresh process.

    Before numpy loads, the BLAS thread count defaults to one (``OPENBLAS_NUM_THREADS=1``, unless one of
    :data:`BLAS_THREAD_VARIABLES` is already set: an explicit setting is kept).  stabtools' matrices are small
    (the ring Jacobian is ``2m × 2m`` and solved in ``O(m)``; eigen-solves of platoons are tens of rows), and
    its parallelism is across processes (``--jobs``), so BLAS threads only add start-up work: OpenBLAS's thread
    pool costs about 0.15 s of CPU when numpy loads and more at each LAPACK call, about 0.5 s of a
    ``stabtools simulate`` process on a 2-core machine.  Results do not depend on the thread count.

    Parameters
    ----------
    argv : list of str, optional
        Arguments after the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code of :func:`main`.
    """
    if "numpy" not in sys.modules and not any(os.environ.get(k) for k in BLAS_THREAD_VARIABLES):
        os.environ["OPENBLAS_NUM_THREADS"] = "1"  # this process (and its workers) only: it exits after main
    return main(argv)


def main(argv: list[str] | None = None) -> int:
    """Run ``stabtools`` with ``argv`` (default ``sys.argv[1:]``) and return the exit code.

    Parameters
    ----------
    argv : list of str, optional
        Arguments after the program name.

    Returns
    -------
    int
        0 success, 2 bad input (one line on stderr), 1 internal error, 130 interrupted.
    """
    try:
        return _main(argv)
    except KeyboardInterrupt:
        print("stabtools: interrupted", file=sys.stderr)
        return 130


def _main(argv: list[str] | None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv == ["--version"]:  # instant: no parser, no subcommand module
        from stabtools import __version__

        print(f"stabtools {__version__}")
        return 0
    parser = _parser()
    if not argv:
        print(f"stabtools: error: no command given; choose from {', '.join(_available(parser))} "
              "(see 'stabtools --help')", file=sys.stderr)
        return 2
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # usage errors (exit 2), --help and --version (exit 0)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    if not getattr(args, "_run", None):
        print(f"stabtools: error: no command given; choose from {', '.join(_available(parser))} "
              "(see 'stabtools --help')", file=sys.stderr)
        return 2
    with warnings.catch_warnings(record=True) as caught:  # restores filters and showwarning on exit
        warnings.simplefilter("always")
        try:
            code = int(importlib.import_module(args._run).run(args) or 0)
        except KeyboardInterrupt:
            raise
        except Exception as exc:  # noqa: BLE001 - every failure becomes one line
            return _report_error(exc)
    _print_warnings(caught)
    return code


def _available(parser: argparse.ArgumentParser) -> list[str]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return list(action.choices)
    return list(COMMANDS)  # pragma: no cover


def error_line(exc: BaseException) -> tuple[int, str]:
    """The exit code and the one stderr line for an exception raised by a subcommand.

    Parameters
    ----------
    exc : BaseException

    Returns
    -------
    (int, str)
        ``(2, "stabtools: error: ...")`` for bad input, ``(1, "stabtools: internal error: ...")`` otherwise.
    """
    from stabtools.core.errors import StabtoolsError

    if isinstance(exc, StabtoolsError | ValueError):
        return 2, f"stabtools: error: {_one_line(str(exc))}"
    if isinstance(exc, OSError):
        where = " -> ".join(repr(str(f)) for f in (exc.filename, exc.filename2) if f is not None)
        reason = exc.strerror or str(exc)
        return 2, f"stabtools: error: {where + ': ' if where else ''}{_one_line(reason)}"
    if isinstance(exc, MemoryError):
        return 2, ("stabtools: error: out of memory; lower the sizes or --max-memory so the limits refuse "
                   "the work before it starts")
    return 1, f"stabtools: internal error: {type(exc).__name__}: {_one_line(str(exc))}"


def _report_error(exc: BaseException) -> int:
    code, line = error_line(exc)
    if code == 1 and os.environ.get("STABTOOLS_TRACEBACK"):
        import traceback

        traceback.print_exception(exc, file=sys.stderr)
    print(line, file=sys.stderr)
    return code


def _one_line(text: str, limit: int = 400) -> str:
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _print_warnings(caught) -> None:
    seen: list[str] = []
    for w in caught:
        msg = _one_line(str(w.message), 200)
        if msg not in seen:
            seen.append(msg)
    for msg in seen[:MAX_WARNINGS]:
        print(f"stabtools: warning: {msg}", file=sys.stderr)
    if len(seen) > MAX_WARNINGS:
        print(f"stabtools: warning: ... and {len(seen) - MAX_WARNINGS} more", file=sys.stderr)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
