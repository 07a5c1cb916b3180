"""Options shared by several subcommands: model selection, ``--set``, ring layout, attacks, limits, output.

Only the standard library and :mod:`stabtools.core` (errors, limits) are imported at module level; the
numerical layers are imported inside the functions, so building the parser stays instant.

``--json`` output is strict JSON (``allow_nan=False``, :mod:`stabtools.core.jsonio`): a number that is undefined
(NaN) or infinite is written as ``null``, with a sibling ``<key>_reason`` where the subcommand knows why, e.g.
``{"lambda2": null, "lambda2_reason": "beta1 = 0: eq. 3.2 is undefined", ...}``.
"""

from __future__ import annotations

import argparse
import errno
import math
import os
import sys
import tempfile
from pathlib import Path

from stabtools.core.errors import ParameterError, PathError
from stabtools.core.limits import Limits, limit_names, limits_from_items

#: Attack kinds (the same tuple as :data:`stabtools.models.attacks.ATTACKS`; a test checks they agree).
ATTACK_CHOICES = ("type1", "type2", "combined")
#: Longest file name written (the atomic writer adds a prefix and a random suffix to a temporary name).
MAX_NAME = 200


# -- argument types ------------------------------------------------------------------------------------------


def finite_float(text: str) -> float:
    """argparse type: a finite float (``nan``, ``inf`` and overflowing literals are refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text[:40]}' is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"'{text[:40]}' is not a finite number")
    return value


def integer(text: str) -> int:
    """argparse type: an integer written in decimal (at most 30 digits)."""
    s = text.strip()
    if len(s) > 30 or not s.lstrip("+-").isdigit():
        raise argparse.ArgumentTypeError(f"'{text[:40]}' is not an integer")
    return int(s)


def parse_sets(items: list[str] | None, option: str = "--set") -> dict[str, float]:
    """``["k1=0.05", "tau=2.5"]`` → ``{"k1": 0.05, "tau": 2.5}`` with one-line errors."""
    out: dict[str, float] = {}
    for item in items or []:
        if "=" not in item:
            raise ParameterError(f"malformed {option} '{item[:60]}': expected NAME=VALUE")
        key, _, raw = item.partition("=")
        key = key.strip()
        if not key.isidentifier():
            raise ParameterError(f"malformed {option} '{item[:60]}': '{key[:40]}' is not a parameter name")
        try:
            value = float(raw)
        except ValueError:
            raise ParameterError(f"malformed {option} '{item[:60]}': '{raw[:40]}' is not a number") from None
        if not math.isfinite(value):
            raise ParameterError(f"The '{key}' parameter must be finite. Got {raw[:40]} instead.")
        out[key] = value
    return out


# -- limits --------------------------------------------------------------------------------------------------


def add_limit_arguments(parser: argparse.ArgumentParser) -> None:
    """``--max-memory SIZE`` and ``--limit NAME=VALUE`` (every subcommand)."""
    g = parser.add_argument_group("resource limits (checked before work starts)")
    g.add_argument("--max-memory", metavar="SIZE", help="largest estimated memory, e.g. 8GiB (default 4GiB)")
    g.add_argument("--limit", action="append", metavar="NAME=VALUE",
                   help=f"change one limit (repeatable); names: {', '.join(n for n in limit_names())}")


def limits_from_args(args) -> Limits:
    """The :class:`~stabtools.core.limits.Limits` given by ``--max-memory`` and ``--limit``."""
    return limits_from_items(getattr(args, "limit", None), max_memory=getattr(args, "max_memory", None))


# -- models and rings ----------------------------------------------------------------------------------------


def add_model_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_mutually_exclusive_group()
    g.add_argument("--model", default="ovrv", help="built-in model name (idm, ovrv, ovm, fvdm); default ovrv")
    g.add_argument("--expr", help='custom acceleration law, e.g. "k1*(s - eta - tau*v) + k2*dv" (use --set)')
    parser.add_argument("--set", action="append", metavar="NAME=VALUE", help="parameter value (repeatable)")


def model_from_args(args, limits: Limits | None = None):
    """The model named by ``--model``/``--expr`` with ``--set`` values as its defaults."""
    from stabtools.core.limits import check_expression_text
    from stabtools.models.laws import custom_model, get_model

    values = parse_sets(args.set)
    if args.expr is not None:
        check_expression_text(args.expr, limits=limits, field="--expr")
        return custom_model(args.expr, values)
    return get_model(args.model, **values)


def add_ring_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--vehicles", type=integer, default=40, help="number of vehicles m (default 40)")
    parser.add_argument("--length", type=finite_float, default=1400.0, help="ring length L [m] (default 1400)")
    parser.add_argument("--acc-every", type=integer, default=5,
                        help="every K-th vehicle is an OVRV ACC; 0 for an all-human ring (default 5)")
    parser.add_argument("--hdv-model", default="idm", help="human-driver model (default idm)")
    parser.add_argument("--acc-model", default="ovrv", help="ACC model (default ovrv)")
    parser.add_argument("--hdv-set", action="append", metavar="NAME=VALUE", help="HDV parameter (repeatable)")
    parser.add_argument("--acc-set", action="append", metavar="NAME=VALUE", help="ACC parameter (repeatable)")
    parser.add_argument("--attack", choices=ATTACK_CHOICES, help="attack applied to the attacked ACCs")
    parser.add_argument("--delta", type=finite_float, help="Type I gain δ [1/s]")
    parser.add_argument("--delta1", type=finite_float, help="Type II gap factor δ1 (> -1)")
    parser.add_argument("--delta2", type=finite_float, help="Type II relative-speed factor δ2 (> -1)")
    parser.add_argument("--attacked-every", type=integer, default=2,
                        help="every K-th ACC is attacked (default 2: alternate ACCs, as in the paper)")


def attack_params_from_args(args) -> dict[str, float]:
    kind = args.attack
    given = {k: getattr(args, k) for k in ("delta", "delta1", "delta2") if getattr(args, k) is not None}
    if kind is None:
        if given:
            raise ParameterError(f"--{next(iter(given))} needs --attack type1|type2|combined")
        return {}
    allowed = {"type1": {"delta"}, "type2": {"delta1", "delta2"}, "combined": {"delta", "delta1", "delta2"}}[kind]
    extra = set(given) - allowed
    if extra:
        raise ParameterError(f"--{sorted(extra)[0]} does not apply to a {kind} attack")
    return given


def ring_from_args(args, limits: Limits | None = None):
    """The ring of ``--vehicles``, ``--length``, ``--acc-every``, … (sizes checked against the limits first)."""
    from stabtools.core.limits import check_vehicles

    check_vehicles(args.vehicles, limits=limits, command=args.command, field="--vehicles")
    from stabtools.linear.ring import mixed_ring  # it checks acc_every/attacked_every >= 0 (the API's message)
    from stabtools.models.laws import get_model

    return mixed_ring(
        args.vehicles,
        args.length,
        acc_every=args.acc_every,
        hdv=get_model(args.hdv_model),
        acc=get_model(args.acc_model),
        hdv_params=parse_sets(args.hdv_set, "--hdv-set"),
        acc_params=parse_sets(args.acc_set, "--acc-set"),
        attack=args.attack,
        attack_params=attack_params_from_args(args),
        attacked_every=args.attacked_every,
    )


# -- output --------------------------------------------------------------------------------------------------

def print_json(obj, **reasons: str) -> None:
    """Print ``obj`` as one strict JSON document (:func:`stabtools.core.jsonio.dumps`, ``allow_nan=False``).

    Parameters
    ----------
    obj : mapping or object
        The result; NaN and ±inf become ``null``.
    **reasons : str
        ``key="why it is undefined"``: a ``<key>_reason`` sibling is added where that top-level value is ``null``
        (:func:`stabtools.core.jsonio.with_reasons`).
    """
    from stabtools.core.jsonio import dumps, with_reasons

    doc = with_reasons(obj, **reasons) if reasons else obj
    sys.stdout.write(dumps(doc, indent=2) + "\n")


def print_table(rows: list[tuple[str, object]]) -> None:
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        if isinstance(value, float):
            value = f"{value:.6g}"
        print(f"{key:<{width}}  {value}")


def _os_reason(code: int) -> str:
    return os.strerror(code)


def check_output_file(path: str, option: str) -> Path:
    """Fail before any work if ``path`` cannot be written (missing or non-directory parent, no permission,
    over-long name, an existing directory).

    Raises
    ------
    PathError
        ``--csv '/etc/passwd/x.csv': parent '/etc/passwd' is not a directory``.
    """
    target = Path(path)
    shown = repr(path if len(path) <= 120 else path[:117] + "...")
    if not path or path.endswith(os.sep):
        raise PathError(f"{option} {shown}: not a file name")
    if len(target.name.encode("utf-8", "surrogatepass")) > MAX_NAME or len(os.fsencode(path)) > 4000:
        raise PathError(f"{option} {shown}: {_os_reason(errno.ENAMETOOLONG)}")
    parent = target.parent
    try:
        if not parent.exists():
            raise PathError(f"{option} {shown}: output directory does not exist: {str(parent)[:120]}")
        if not parent.is_dir():
            raise PathError(f"{option} {shown}: parent {str(parent)[:120]!r} is not a directory")
        if target.is_dir():
            raise PathError(f"{option} {shown}: {_os_reason(errno.EISDIR)}")
    except PathError:
        raise
    except OSError as exc:
        raise PathError(f"{option} {shown}: {exc.strerror or exc}") from None
    _probe(parent, option, shown)
    return target


def _probe(parent: Path, option: str, shown: str) -> None:
    """Create and remove a temporary file in ``parent``: the one honest test that it is writable."""
    try:
        fd, tmp = tempfile.mkstemp(dir=parent, prefix=".stabtools-probe-")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise PathError(f"{option} {shown}: cannot write in {str(parent)[:120]!r}: "
                        f"{exc.strerror or exc}") from None


def check_output_dir(path: str, option: str = "--out") -> Path:
    """Fail before any work if the output directory ``path`` cannot be created or replaced.

    Raises
    ------
    PathError
        ``--out 'x': exists and is not a directory``.
    """
    shown = repr(path if len(path) <= 120 else path[:117] + "...")
    if not path:
        raise PathError(f"{option} {shown}: not a directory name")
    target = Path(path)
    if any(len(p.encode("utf-8", "surrogatepass")) > MAX_NAME for p in target.parts) or len(os.fsencode(path)) > 4000:
        raise PathError(f"{option} {shown}: {_os_reason(errno.ENAMETOOLONG)}")
    absolute = Path(os.path.abspath(path))
    try:
        if absolute.exists() and not absolute.is_dir():
            raise PathError(f"{option} {shown}: exists and is not a directory")
        parent = absolute.parent
        if not parent.exists():
            raise PathError(f"{option} {shown}: parent directory does not exist: {str(parent)[:120]}")
        if not parent.is_dir():
            raise PathError(f"{option} {shown}: parent {str(parent)[:120]!r} is not a directory")
    except PathError:
        raise
    except OSError as exc:
        raise PathError(f"{option} {shown}: {exc.strerror or exc}") from None
    _probe(parent, option, shown)
    return target


def read_input_file(path: str, what: str = "spec") -> bytes:
    """The bytes of a user-named input file; one-line :class:`PathError` naming the path and the OS reason."""
    shown = repr(path if len(path) <= 120 else path[:117] + "...")
    try:
        with open(path, "rb") as fh:
            return fh.read()
    except OSError as exc:
        raise PathError(f"cannot read {what} {shown}: {exc.strerror or exc}") from None
    except ValueError as exc:  # embedded NUL byte
        raise PathError(f"cannot read {what} {shown}: {exc}") from None


def write_atomically(path: str, write) -> None:
    """Write through a temporary file in the target directory, moved into place only on success."""
    target = check_output_file(path, "output")
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=target.suffix or ".tmp")
    os.close(fd)
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the file the usual permissions
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
