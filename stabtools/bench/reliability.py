"""Reliability bench: generated bad and odd inputs for the safe parser, the spec loader and every CLI subcommand.

Each target of :data:`TARGETS` gets ``N`` generated cases (seeded, so a run is reproducible); a case *fails* when it

* ends in an exception other than the documented one (the parser: :class:`~stabtools.core.errors.ParseError`;
  the spec loader: :class:`~stabtools.core.errors.SpecError`, one line starting with the key path; the CLI:
  anything escaping ``main``, exit code other than 0 or 2, a ``Traceback`` on stderr),
* uses more than :data:`HANG_SECONDS` of CPU time (or ten times as much wall time; interrupted by
  ``SIGPROF``/``SIGALRM`` where available),
* exits 2 with anything but one line ``stabtools: error: ...`` on stderr (``report`` may print
  ``stabtools: warning: ...`` lines about the spec first), or
* exits 0 with ``--json`` and prints anything but strict JSON (``NaN``/``Infinity`` are refused).

Spec cases are mutated or byte-corrupted copies of the shipped specs (:func:`generate_spec`); ``report-spec``
writes one to a file and runs ``stabtools report FILE`` with ``stabtools.build_report`` replaced by a stop, so
the spec is read, checked and loaded (warnings printed) and nothing is analysed.

The CLI is called in process through the ``stabtools`` console-script entry point (the bench layer sits below
the CLI layer and does not import it).  Sizes are drawn so that accepted cases finish in milliseconds and
over-large ones must be refused by :mod:`stabtools.core.limits` before work starts.  Generated code payloads
would append to :data:`SENTINEL` if anything executed them; the bench checks it stays empty.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import random
import signal
import tempfile
import time
from collections.abc import Callable

from stabtools.bench.specfuzz import (  # noqa: F401 (re-exported: SHIPPED_SPECS, generate_spec, ...)
    SHIPPED_SPECS,
    _spec_texts,
    generate_spec,
    shipped_spec_texts,
    to_toml,
)

__all__ = ["TARGETS", "HANG_SECONDS", "SENTINEL", "SHIPPED_SPECS", "SIMULATE_MAX_SECONDS", "benchmark",
           "merge_stats", "generate_expression", "generate_argv", "generate_spec", "report_spec_argv", "run_case",
           "check_parser_case", "check_spec_case", "shipped_spec_texts", "to_toml"]

#: Targets: the parser, the spec loader (``load_spec`` on mutated shipped specs), each CLI subcommand, and
#: ``report-spec``: ``stabtools report`` on a mutated spec file, stopped right after the spec is loaded.
TARGETS = ("parser", "spec", "analyze", "ring", "regions", "simulate", "report", "report-spec", "bench")
#: A case using more CPU time than this [s] is a hang (ten times as much wall time too, see :func:`_time_limit`).
HANG_SECONDS = 10.0
#: ``--limit max_seconds=`` given to every ``simulate`` case [s]: the run's estimated CPU time
#: (:func:`stabtools.core.limits.simulation_seconds`) must be below half a hang for the case to run, and a
#: case accepted by the estimate that still takes more than :data:`HANG_SECONDS` is a hang (the estimate
#: was wrong).  Legitimately large runs (1e6 numpy steps, ~70 s) are generated and refused in one line.
SIMULATE_MAX_SECONDS = int(HANG_SECONDS // 2)
#: Appended to by code payloads if the parser ever executed one (it must stay empty).
SENTINEL: list = []

_SENTINEL_CODE = "__import__('stabtools.bench.reliability', fromlist=['x']).SENTINEL.append(1)"
_NAMES = ["s", "dv", "v", "k1", "k2", "tau", "eta", "pi", "x", "__class__", "exp", "open"]
_FUNCS = ["sqrt", "exp", "log", "tanh", "sinh", "cosh", "sin", "cos", "atan", "abs", "min", "max", "eval", "open"]
_NUMBERS = ["0", "1", "-1", "2.5", "1e308", "1e-320", "0.0", "9", "100", "1e999", "0x10", "1_000", "3j", "nan"]
_OPS = ["+", "-", "*", "/", "**", "%", "//", "<", "==", "@", " if s else ", ",", "."]
_ODD = ["", " ", "(", ")", "((", "s +", "lambda: 1", "[s]", "{s: 1}", "'abc'", "s;", "\x00", "é", "\\", "#", "`",
        _SENTINEL_CODE, f"exp({_SENTINEL_CODE})", "s.__class__.__mro__", "(lambda: s)()", "yield s", "await s"]


class _Hang(BaseException):
    pass


class _SpecLoaded(BaseException):
    """Raised instead of building the report in a report-spec case (a BaseException: the CLI lets it through)."""


@contextlib.contextmanager
def _stop_before_build():
    """``stabtools.build_report`` replaced by a stop: ``stabtools report`` reads, checks and loads the spec, then
    stops where the analyses would start (whatever order the CLI checks its options in)."""
    import stabtools

    def stop(*args, **kwargs):
        raise _SpecLoaded()

    missing = object()
    saved = stabtools.__dict__.get("build_report", missing)
    stabtools.build_report = stop
    try:
        yield
    finally:
        if saved is missing:
            del stabtools.build_report
        else:
            stabtools.build_report = saved


@contextlib.contextmanager
def _time_limit(seconds: float, wall_seconds: float | None = None):
    """Raise :class:`_Hang` after ``seconds`` of this process's CPU time (``ITIMER_PROF``) or ``wall_seconds`` of
    wall time (``ITIMER_REAL``, default ``10 × seconds``); main thread only, otherwise only measured.

    Yields a dict whose ``"fired"`` is set when the timer went off: a :class:`_Hang` raised inside code that
    swallows exceptions (a finaliser, a C callback: Python prints "Exception ignored ... Traceback" and the
    case carries on) still makes the case a hang.

    CPU time is what a case costs: on a shared machine (load average ≫ cores) wall time mostly measures the
    other processes, and a computation that never ends still accrues CPU time.  The wall-clock backstop
    catches a case that blocks without computing.
    """
    fired = {"fired": False}
    usable = hasattr(signal, "setitimer") and _main_thread()
    if not usable:
        yield fired
        return

    def on_timer(signum, frame):
        fired["fired"] = True  # kept even if the exception lands in code that swallows it (a finaliser)
        raise _Hang()

    old_prof = signal.signal(signal.SIGPROF, on_timer)
    old_alarm = signal.signal(signal.SIGALRM, on_timer)
    signal.setitimer(signal.ITIMER_PROF, seconds)
    signal.setitimer(signal.ITIMER_REAL, wall_seconds if wall_seconds is not None else 10 * seconds)
    try:
        yield fired
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGPROF, old_prof)
        signal.signal(signal.SIGALRM, old_alarm)


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


# -- generators ------------------------------------------------------------------------------------------------


def generate_expression(rng: random.Random, depth: int = 0) -> str:
    """A grammar-valid, mutated or arbitrary expression string (seeded by ``rng``).

    Parameters
    ----------
    rng : random.Random
        Seeded generator.
    depth : int, default 0
        Current nesting depth.

    Returns
    -------
    str
    """
    roll = rng.random()
    if roll < 0.08:
        return rng.choice(_ODD)
    if roll < 0.15:
        return "".join(chr(rng.randrange(32, 0x250)) for _ in range(rng.randrange(0, 30)))
    if roll < 0.22:  # pathological sizes: long chains, deep nesting, nested transcendental calls
        n = rng.choice([10, 50, 300, 1200, 3000])
        kind = rng.randrange(5)
        if kind == 0:
            return "*".join(["s"] * n)
        if kind == 1:
            return "-" * n + "s"
        if kind == 2:
            return "(" * n + "s" + ")" * n
        if kind == 3:
            f = rng.choice(_FUNCS[:9])
            k = rng.choice([3, 5, 25, 100])
            return f"{f}(" * k + "s" + ")" * k
        return "**".join(["s"] * min(n, 30))
    text = _grammar(rng, depth)
    if roll < 0.35 and text:  # byte-level mutation of a valid expression
        i = rng.randrange(len(text) + 1)
        text = text[:i] + rng.choice(_OPS + _ODD[:10] + list("()0123456789.e")) + text[i + rng.randrange(2):]
    return text


def _grammar(rng: random.Random, depth: int) -> str:
    roll = rng.random()
    if depth > 4 or roll < 0.3:
        return rng.choice(_NAMES[:7] + _NUMBERS[:9]) if rng.random() < 0.9 else rng.choice(_NAMES + _NUMBERS)
    if roll < 0.6:
        op = rng.choice(["+", "-", "*", "/", "**"] if rng.random() < 0.9 else _OPS)
        return f"{_grammar(rng, depth + 1)} {op} {_grammar(rng, depth + 1)}"
    if roll < 0.7:
        return f"-({_grammar(rng, depth + 1)})"
    if roll < 0.8:
        return f"({_grammar(rng, depth + 1)})"
    f = rng.choice(_FUNCS[:12] if rng.random() < 0.9 else _FUNCS)
    n = 2 if f in ("min", "max") else 1
    if rng.random() < 0.1:
        n = rng.choice([0, 1, 3])
    return f"{f}({', '.join(_grammar(rng, depth + 1) for _ in range(n))})"


def _num(rng: random.Random, good: list[str]) -> str:
    roll = rng.random()
    if roll < 0.7:
        return rng.choice(good)
    return rng.choice(["0", "-1", "-0.0", "nan", "inf", "-inf", "1e308", "5e-324", "1e9", "abc", "", "1e", "0x1",
                       "99999999999", "1" * 40, "-99999999999999999999"])


def _int(rng: random.Random, good: list[str]) -> str:
    roll = rng.random()
    if roll < 0.7:
        return rng.choice(good)
    return rng.choice(["0", "-1", "1", "2", "10000000", "99999999999", "1e3", "2.5", "x", "", "1" * 40])


def _model_args(rng: random.Random) -> list[str]:
    out: list[str] = []
    roll = rng.random()
    if roll < 0.5:
        out += ["--model", rng.choice(["ovrv", "idm", "ovm", "fvdm", "OVRV", "idn", "", "custom"])]
    elif roll < 0.8:
        out += ["--expr", generate_expression(rng)]
    if rng.random() < 0.4:
        key = rng.choice(["k1", "k2", "tau", "eta", "v0", "T", "a", "alpha", "x", "", "1k", "k1=2"])
        out += ["--set", f"{key}={_num(rng, ['0.05', '0.1', '2.5', '20', '1.5'])}" if rng.random() < 0.9 else key]
    return out


def _ring_args(rng: random.Random) -> list[str]:
    out: list[str] = []
    if rng.random() < 0.6:
        out += ["--vehicles", _int(rng, ["5", "8", "10", "20", "40"])]
    if rng.random() < 0.6:
        out += ["--length", _num(rng, ["200", "350", "700", "1400", "100"])]
    if rng.random() < 0.4:
        out += ["--acc-every", _int(rng, ["0", "1", "2", "5"])]
    if rng.random() < 0.4:
        attack = rng.choice(["type1", "type2", "combined", "type4"])
        out += ["--attack", attack]
        for gain in rng.sample(["delta", "delta1", "delta2"], rng.randrange(0, 3)):
            out += [f"--{gain}", _num(rng, ["0.06", "0.1", "-0.2", "0.5", "-0.9"])]
    elif rng.random() < 0.1:
        out += ["--delta", "0.1"]
    if rng.random() < 0.2:
        out += ["--attacked-every", _int(rng, ["1", "2", "3"])]
    if rng.random() < 0.1:
        out += [rng.choice(["--hdv-model", "--acc-model"]), rng.choice(["idm", "ovrv", "ovm", "nope"])]
    if rng.random() < 0.1:
        out += [rng.choice(["--hdv-set", "--acc-set"]), rng.choice(["T=1.2", "k1=0.06", "x=1", "T", "T=-1"])]
    return out


def _limit_args(rng: random.Random) -> list[str]:
    if rng.random() < 0.9:
        return []
    limit = rng.choice(["max_steps=10", "max_vehicles=3", "nope=1", "max_steps", "max_steps=0"])
    return rng.choice([["--max-memory", rng.choice(["1k", "8GiB", "x", "0", "1e30"])], ["--limit", limit]])


def generate_argv(target: str, rng: random.Random, workdir: str) -> list[str]:
    """A generated argument list for one CLI subcommand (``target``), sized to finish quickly when accepted.

    Parameters
    ----------
    target : str
        A subcommand name (one of :data:`TARGETS` except ``"parser"``).
    rng : random.Random
    workdir : str
        A scratch directory for output paths.

    Returns
    -------
    list of str
    """
    argv: list[str] = [target]
    if target == "analyze":
        argv += _model_args(rng)
        roll = rng.random()
        if roll < 0.4:
            argv += ["--speed", _num(rng, ["0", "5", "15", "25", "29.9"])]
        elif roll < 0.6:
            argv += ["--gap", _num(rng, ["1", "30", "59.01", "1e6", "5"])]
    elif target == "ring":
        argv += _ring_args(rng)
    elif target == "simulate":
        argv += _ring_args(rng)
        if "--vehicles" not in argv:
            argv += ["--vehicles", rng.choice(["5", "10"]), "--length", rng.choice(["200", "350"])]
        argv += ["--duration", _num(rng, ["1", "2", "5", "10"]) if rng.random() < 0.95
                 else rng.choice(["1e9", "1e7", "30"])]
        if rng.random() < 0.4:
            argv += ["--dt", _num(rng, ["0.1", "0.05", "0.5", "1e-6"])]
        for opt, good in (("--dip", ["0", "1", "3"]), ("--gap-noise", ["0", "0.5"]), ("--warmup", ["0", "1"]),
                          ("--v-max", ["30", "10"]), ("--speed", ["10", "15"]), ("--record-every", ["0.5", "1"])):
            if rng.random() < 0.15:
                argv += [opt, _num(rng, good)]
        if rng.random() < 0.15:
            argv += ["--dip-vehicle", _int(rng, ["0", "3", "9"])]
        if rng.random() < 0.15:
            argv += ["--seed", _int(rng, ["0", "1", "42"])]
        if rng.random() < 0.1:
            argv += ["--scheme", rng.choice(["euler", "ballistic", "rk4"])]
        if rng.random() < 0.1:
            argv += ["--initial", rng.choice(["uniform", "equilibrium", "x"])]
        if rng.random() < 0.1:
            opt = rng.choice(["--csv", "--npz", "--png"])
            argv += [opt, _path(rng, workdir, "out" + {"--csv": ".csv", "--npz": ".npz", "--png": ".png"}[opt])]
    elif target == "regions":
        argv += _model_args(rng)
        argv += ["--attack", rng.choice(["type1", "type1", "type2", "combined", "type7"])]
        if rng.random() < 0.3:
            argv += ["--speed", _num(rng, ["10", "15", "20"])]
        if rng.random() < 0.3:
            gain = rng.choice(["delta", "delta1", "delta2", "x"])
            argv += ["--bounds", f"{gain}={_num(rng, ['-0.1', '-0.3', '0'])}:{_num(rng, ['0.1', '0.5', '0.8'])}"
                     if rng.random() < 0.9 else rng.choice([gain, f"{gain}=1", f"{gain}=a:b"])]
        if rng.random() < 0.3:
            argv += ["--n-grid", _int(rng, ["21", "51", "101"])]
        if rng.random() < 0.05:
            argv += ["--rdc-margin", _num(rng, ["1e-6", "0"])]
    elif target == "report":
        if rng.random() < 0.8:
            argv.append(_spec_path(rng, workdir))
        if rng.random() < 0.5:
            argv += ["--format", rng.choice(["md", "md,md", "html,md,html", "pdf", "", ",", "md,,html", "HTML"])]
        if rng.random() < 0.5:
            argv += ["--out", _path(rng, workdir, "rep")]
        if rng.random() < 0.2:
            argv += ["--size", rng.choice(["paper", "reduced", "huge", ""])]
        if not _report_rejected_early(argv):
            argv += ["--format", "md,md"]  # keep every report case one that must be refused before work starts
    elif target == "bench":
        argv += rng.choice([["--only", "nope"], ["--only", ""], ["--only", "sim", "--only", "x"], ["--quick", "-x"],
                            ["--only"], ["--json", "--only", "SIM"], ["--unknown"]])
    argv += _limit_args(rng)
    if rng.random() < 0.5:
        argv.append("--json")
    if rng.random() < 0.05:
        argv.insert(rng.randrange(len(argv) + 1), rng.choice(["--nope", "-", "--", "--help", "--json=1"]))
    return argv


def _report_rejected_early(argv: list[str]) -> bool:
    """Whether a generated report case is refused before the (slow) analysis: a bad format, path or size."""
    fmt = argv[argv.index("--format") + 1] if "--format" in argv else None
    if fmt is not None and fmt not in ("md", "html", "md,html", "html,md"):
        return True
    # a bad spec path is refused before the analysis; a bad --out path may not be (the scratch directory itself
    # is a valid one), so it does not count
    return len(argv) > 1 and not argv[1].startswith("--") and not argv[1].endswith("good.toml")


def _path(rng: random.Random, workdir: str, name: str) -> str:
    return rng.choice([
        os.path.join(workdir, name),
        os.path.join(workdir, "missing", name),
        os.path.join(workdir, "file.txt", name),
        os.path.join(workdir, "x" * 300),
        "/proc/" + name,
        workdir,
        "",
        os.path.join(workdir, "dir") + os.sep,
    ])


def _spec_path(rng: random.Random, workdir: str) -> str:
    return rng.choice([
        os.path.join(workdir, "missing.toml"),
        os.path.join(workdir, "file.txt", "x.toml"),
        workdir,
        os.path.join(workdir, "deep.toml"),
        os.path.join(workdir, "garbage.toml"),
        os.path.join(workdir, "binary.toml"),
        os.path.join(workdir, "good.toml"),
        "x" * 300 + ".toml",
        "",
    ])


def make_workdir(path: str) -> str:
    """Populate a scratch directory with the files the generated paths refer to."""
    os.makedirs(os.path.join(path, "dir"), exist_ok=True)
    with open(os.path.join(path, "file.txt"), "w") as fh:
        fh.write("not a directory\n")
    with open(os.path.join(path, "deep.toml"), "w") as fh:
        fh.write("a = " + "[" * 5000 + "]" * 5000 + "\n")
    with open(os.path.join(path, "garbage.toml"), "w") as fh:
        fh.write("[[[ this is = not toml\n")
    with open(os.path.join(path, "binary.toml"), "wb") as fh:
        fh.write(b"\xff\xfe\x00name = 1\n")
    with open(os.path.join(path, "good.toml"), "w") as fh:
        fh.write("[report]\ntitle = 'x'\n")
    return path




def check_spec_case(text: str) -> str | None:
    """Load one spec text; ``None`` if the loader behaved (a Scenario, or one SpecError line naming the field).

    Parameters
    ----------
    text : str
        TOML text given to :func:`stabtools.report.spec.load_spec` (which takes a string holding a newline
        or ``=`` as text, anything else as a path).

    Returns
    -------
    str or None
        The failure: an exception other than :class:`~stabtools.core.errors.SpecError`, a message of more than
        one line or without a ``<field>:`` prefix, or a result that is not a Scenario.
    """
    import warnings

    from stabtools.core.errors import SpecError
    from stabtools.report.spec import Scenario, load_spec

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = load_spec(text)
    except SpecError as exc:
        msg = str(exc)
        if not msg or "\n" in msg:
            return f"SpecError message not one line: {msg[:80]!r}"
        head, sep, _ = msg.partition(": ")
        if not sep or not head.strip():
            return f"SpecError names no field: {msg[:80]!r}"
        return None
    except _Hang:
        raise
    except BaseException as exc:  # noqa: BLE001
        return f"{type(exc).__name__}: {str(exc)[:120]}"
    _OUTCOME["accepted"] = isinstance(out, Scenario)
    return None if isinstance(out, Scenario) else f"returned {type(out).__name__}"


def report_spec_argv(rng: random.Random, workdir: str, index: int) -> list[str]:
    """``stabtools report <mutated spec file> ...``: run by :func:`run_target` with ``build_report`` replaced by a
    stop, so the spec is read, checked and loaded and nothing is analysed or written.

    Parameters
    ----------
    rng : random.Random
        Seeded generator.
    workdir : str
        Scratch directory (the spec file is written there).
    index : int
        Case number (names the file).

    Returns
    -------
    argv : list of str
    what : str
        The spec's mutation (:func:`generate_spec`).
    """
    text, what = generate_spec(rng)
    data = text.encode("utf-8", "surrogatepass")
    if rng.random() < 0.05:  # bytes that are not UTF-8
        i = rng.randrange(len(data) + 1)
        data = data[:i] + rng.choice([b"\xff", b"\xc3", b"\xed\xa0\x80", b"\x00"]) + data[i:]
    path = os.path.join(workdir, f"spec-{index % 8}.toml")
    with open(path, "wb") as fh:
        fh.write(data)
    argv = ["report", path, "--out", os.path.join(workdir, "rep"), "--format", "md", "--quiet"]
    if rng.random() < 0.2:
        argv += ["--size", rng.choice(["paper", "reduced", "tiny", ""])]
    return argv, what


# -- running cases ---------------------------------------------------------------------------------------------


def check_parser_case(text: str) -> str | None:
    """Parse one expression; ``None`` if the parser behaved (a sympy result or a ParseError), else a failure.

    Parameters
    ----------
    text : str
        Expression text.

    Returns
    -------
    str or None
    """
    import sympy as sp

    from stabtools.core.errors import ParseError
    from stabtools.models.expr import parse_expression
    from stabtools.models.laws import DV, S, V

    symbols = {"s": S, "dv": DV, "v": V, "k1": sp.Symbol("k1", positive=True), "k2": sp.Symbol("k2", real=True)}
    try:
        out = parse_expression(text, symbols)
    except ParseError as exc:
        msg = str(exc)
        return None if msg and "\n" not in msg else f"ParseError message not one line: {msg[:80]!r}"
    except _Hang:
        raise
    except BaseException as exc:  # noqa: BLE001
        return f"{type(exc).__name__}: {str(exc)[:120]}"
    if not isinstance(out, sp.Expr):
        return f"returned {type(out).__name__}"
    if SENTINEL:
        return "a payload executed (sentinel set)"
    _OUTCOME["accepted"] = True
    return None


def run_case(main: Callable[[list[str]], int], argv: list[str], *, warnings_allowed: bool = False) -> str | None:
    """Run ``main(argv)`` in process; ``None`` if it behaved, else a short description of the failure.

    Parameters
    ----------
    main : callable
        The CLI entry point ``main(argv) -> exit code``.
    argv : list of str
        Arguments.
    warnings_allowed : bool, default False
        Accept ``stabtools: warning: ...`` lines before the one error line (``report`` prints the spec's
        warnings, e.g. an attack value outside the admissible set, before it stops).

    Returns
    -------
    str or None
    """
    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
    except _Hang:
        raise
    except _SpecLoaded:  # a report-spec case whose spec loaded: the report would be built now
        _OUTCOME["accepted"] = True
        return None if "Traceback" not in err.getvalue() else "traceback on stderr"
    except BaseException as exc:  # noqa: BLE001
        return f"escaped {type(exc).__name__}: {str(exc)[:120]}"
    stdout, stderr = out.getvalue(), err.getvalue()
    _OUTCOME["stderr"] = stderr
    if "Traceback" in stderr:
        return "traceback on stderr"
    if code not in (0, 2):
        return f"exit {code}: {stderr.strip()[:160]}"
    if code == 2:
        lines = stderr.splitlines()
        if warnings_allowed:
            lines = [ln for ln in lines if not ln.startswith("stabtools: warning: ")]
        if len(lines) != 1 or not lines[0].startswith("stabtools: error: "):
            return f"exit 2 with {len(lines)} stderr lines: {stderr[:160]!r}"
    else:
        _OUTCOME["accepted"] = True
    if code == 0 and "--json" in argv and "--help" not in argv:
        try:
            json.loads(stdout, parse_constant=_refuse_constant)
        except ValueError as exc:
            return f"invalid JSON: {exc}"
    return None


def _refuse_constant(name: str):
    raise ValueError(f"non-finite JSON constant {name}")


def _cli_main() -> Callable[[list[str]], int]:
    """The ``stabtools`` entry point, found through its console-script entry point (no upward import)."""
    from importlib.metadata import entry_points

    (ep,) = entry_points(group="console_scripts", name="stabtools")
    return ep.load()


def run_target(target: str, n: int, *, seed: int = 0, main: Callable | None = None, workdir: str | None = None,
               hang_seconds: float = HANG_SECONDS, budget_s: float | None = None, start: int = 0) -> dict:
    """Run ``n`` generated cases for one target (fewer if ``budget_s`` of wall time runs out first).

    Case ``i`` is the ``i``-th of the sequence seeded by ``(target, seed)`` whatever else runs: ``start``
    generates and skips the first ``start`` cases, so cases ``start .. n-1`` of one sequence can be split over
    worker processes (:func:`benchmark` with ``jobs``) and still be the same cases.

    Parameters
    ----------
    target : str
        One of :data:`TARGETS`.
    n : int
        Cases to run.
    seed : int, default 0
        Seed of the case generator (the same seed gives the same cases).
    main : callable, optional
        The CLI entry point (default: the ``stabtools`` console script).
    workdir : str, optional
        Scratch directory (default: a temporary one, removed afterwards).
    hang_seconds : float, default :data:`HANG_SECONDS`
        CPU seconds after which a case is a hang.
    budget_s : float, optional
        Stop starting new cases after this many wall seconds (the counts say how many ran).
    start : int, default 0
        Index of the first case run (the earlier ones are generated and skipped).

    Returns
    -------
    dict
        ``cases``, ``accepted`` (a Scenario, a parsed expression or exit 0), ``failures``, ``tracebacks``,
        ``hangs``, ``bad_json``, ``slowest_s`` (CPU seconds of the slowest case), ``slowest_wall_s`` (its wall
        time), ``slowest_case``, ``budget_exhausted`` and up to five ``examples`` of failures.
    """
    rng = random.Random(f"{target}:{seed}")
    stats = {"cases": 0, "accepted": 0, "failures": 0, "tracebacks": 0, "hangs": 0, "bad_json": 0,
             "slowest_s": 0.0, "slowest_wall_s": 0.0, "slowest_case": None, "budget_exhausted": False,
             "examples": []}
    in_process = target in ("parser", "spec")
    if not in_process and main is None:
        main = _cli_main()
    first, t_start = int(start), time.perf_counter()
    with contextlib.ExitStack() as stack:
        if workdir is None and not in_process:
            workdir = make_workdir(stack.enter_context(tempfile.TemporaryDirectory(prefix="stabtools-rel-")))
        for i in range(n):
            case, shown = _case(target, rng, workdir, i)
            if i < first:
                continue
            if budget_s is not None and time.perf_counter() - t_start > budget_s:
                stats["budget_exhausted"] = True
                break
            _OUTCOME.update(accepted=False, stderr="")
            t0, c0 = time.perf_counter(), time.process_time()
            fired = {"fired": False}
            try:
                with _time_limit(hang_seconds) as fired:
                    failure = _check(target, main, case)
            except _Hang:
                fired["fired"] = True
            if fired["fired"]:
                failure = f"hang > {hang_seconds:g} s"
                stats["hangs"] += 1
            cpu, wall = time.process_time() - c0, time.perf_counter() - t0
            stats["cases"] += 1
            stats["accepted"] += bool(_OUTCOME["accepted"] and failure is None)
            if cpu > stats["slowest_s"]:
                stats["slowest_s"], stats["slowest_wall_s"], stats["slowest_case"] = cpu, wall, shown[:200]
            if failure is not None:
                stats["failures"] += 1
                if "Traceback" in failure or "escaped" in failure or failure.startswith("exit 1") or \
                        (in_process and failure.split(":")[0].isidentifier() and "Error" in failure.split(":")[0]):
                    stats["tracebacks"] += 1
                if "JSON" in failure:
                    stats["bad_json"] += 1
                if len(stats["examples"]) < 5:
                    stats["examples"].append(f"{shown[:160]!r}: {failure}")
    return stats


#: Whether the last case was accepted (set by the checks; read by :func:`run_target`).
_OUTCOME: dict = {"accepted": False, "stderr": ""}


def _case(target: str, rng: random.Random, workdir: str | None, i: int) -> tuple:
    """One generated case of ``target`` and how to show it (a spec by its mutation, not its text)."""
    if target == "parser":
        case = generate_expression(rng)
        return case, case
    if target == "spec":
        text, what = generate_spec(rng)
        return text, what
    if target == "report-spec":
        argv, what = report_spec_argv(rng, workdir, i)
        return argv, f"{' '.join(argv)} [{what}]"
    argv = generate_argv(target, rng, workdir)
    if target == "simulate":  # a run the engine would take longer than half a hang for is refused by its estimate
        argv += ["--limit", f"max_seconds={SIMULATE_MAX_SECONDS}"]
    return argv, " ".join(argv)


def _check(target: str, main, case) -> str | None:
    if target == "parser":
        return check_parser_case(case)
    if target == "spec":
        return check_spec_case(case)
    if target != "report-spec":
        return run_case(main, case)
    with _stop_before_build():
        return run_case(main, case, warnings_allowed=True)


def benchmark(*, quick: bool = False, cases: int | None = None, targets=TARGETS, jobs: int = 1,
              seed: int = 0) -> dict:
    """Run the reliability cases and return flat ``reliability.<target>.*`` figures.

    Parameters
    ----------
    quick : bool
        20 cases per target instead of 10,000.
    cases : int, optional
        Cases per target (overrides ``quick``; the environment variable ``STABTOOLS_RELIABILITY_CASES`` too).
        ``STABTOOLS_RELIABILITY_SECONDS`` caps each target's wall time (the figures give the cases that ran).
    targets : sequence of str
        Subset of :data:`TARGETS`.
    jobs : int, default 1
        Worker processes (``STABTOOLS_RELIABILITY_JOBS`` too).  With ``jobs > 1`` each target's case sequence
        is cut into ``jobs`` consecutive slices run by a pool of fresh (spawned) processes: the same cases as
        with one process (:func:`run_target` ``start``), the counts summed, the slowest case the slowest of
        all; the wall-time budget then applies to each slice.
    seed : int, default 0
        Seed of every target's case sequence.

    Returns
    -------
    dict
        ``reliability.<target>.<figure>`` for each figure of :func:`run_target`, ``.wall_s`` (the wall time
        its cases took, summed over slices), ``reliability.jobs``, ``reliability.sentinel_ok`` and
        ``reliability.total_failures``.

    Raises
    ------
    ParameterError
        For ``jobs < 1`` or an unknown target.
    """
    from stabtools.core.errors import ParameterError

    n = cases or int(os.environ.get("STABTOOLS_RELIABILITY_CASES", "0")) or (20 if quick else 10_000)
    budget = float(os.environ.get("STABTOOLS_RELIABILITY_SECONDS", "0")) or None
    jobs = int(os.environ.get("STABTOOLS_RELIABILITY_JOBS", "0")) or jobs
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ParameterError(f"The 'jobs' parameter must be an integer >= 1. Got {jobs!r} instead.")
    unknown = [t for t in targets if t not in TARGETS]
    if unknown:
        raise ParameterError(f"unknown reliability target '{str(unknown[0])[:40]}'; choose from {', '.join(TARGETS)}")
    slices = [(t, lo, min(n, lo + -(-n // jobs))) for t in targets for lo in range(0, n, -(-n // jobs))]
    if jobs == 1:
        results = [_run_slice(*task, seed, budget) for task in slices]
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            results = list(pool.map(_run_slice, *zip(*slices, strict=True), [seed] * len(slices),
                                    [budget] * len(slices)))
    out: dict = {}
    for target in targets:
        parts = [r for (t, _, _), r in zip(slices, results, strict=True) if t == target]
        for key, value in merge_stats([p["stats"] for p in parts]).items():
            out[f"reliability.{target}.{key}"] = value
        out[f"reliability.{target}.wall_s"] = sum(p["wall_s"] for p in parts)
    out["reliability.jobs"] = jobs
    out["reliability.sentinel_ok"] = all(r["sentinel_ok"] for r in results)
    out["reliability.total_failures"] = sum(v for k, v in out.items() if k.endswith(".failures"))
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in out.items()}


def _run_slice(target: str, start: int, stop: int, seed: int, budget: float | None) -> dict:
    """Cases ``start .. stop-1`` of one target (a worker's task): its figures, wall time and sentinel."""
    t0 = time.perf_counter()
    stats = run_target(target, stop, seed=seed, budget_s=budget, start=start)
    return {"stats": stats, "wall_s": time.perf_counter() - t0, "sentinel_ok": not SENTINEL}


def merge_stats(parts: list[dict]) -> dict:
    """The figures of one target from the figures of its consecutive slices (:func:`run_target` results).

    Parameters
    ----------
    parts : list of dict
        In case order.

    Returns
    -------
    dict
        Counts summed; ``slowest_*`` of the slowest slice; ``budget_exhausted`` if any slice ran out; the
        first five ``examples`` in case order.
    """
    out = dict(parts[0])
    for key in ("cases", "accepted", "failures", "tracebacks", "hangs", "bad_json"):
        out[key] = sum(p[key] for p in parts)
    slow = max(parts, key=lambda p: p["slowest_s"])
    for key in ("slowest_s", "slowest_wall_s", "slowest_case"):
        out[key] = slow[key]
    out["budget_exhausted"] = any(p["budget_exhausted"] for p in parts)
    out["examples"] = [e for p in parts for e in p["examples"]][:5]
    return out
