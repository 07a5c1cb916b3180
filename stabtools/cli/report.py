"""``stabtools report``: run a scenario spec (default: the seed paper) and write the stability report.

Before any analysis runs, the spec file is read here (a missing, unreadable or non-file path is one line
naming the path and the OS reason), its size and nesting are checked against the limits
(:func:`stabtools.core.limits.check_spec_text`), ``--format`` is parsed (unknown or repeated formats are
refused) and ``--out`` is checked to be a creatable directory.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

from stabtools.cli._common import check_output_dir, integer, limits_from_args, read_input_file
from stabtools.core.errors import ParameterError

HELP = "run a TOML scenario (default: reproduce the seed paper) and write report.md/.html, figures, summary.json"

#: Output formats (the library's ``FORMATS``; a test checks they agree) — listed here so ``--help`` is instant.
FORMAT_NAMES = ("md", "html")

#: Largest ``--jobs`` (the builder's ``MAX_JOBS``; a test checks they agree) — here so ``--help`` is instant.
MAX_JOBS = 256

#: The specs shipped as package data (``stabtools/data/<name>.toml``, copies of ``reports/<name>.toml``).
EXAMPLES = ("paper", "calibration", "custom_acc")


def example_spec_path(name: str) -> Path:
    """The packaged copy of ``reports/<name>.toml`` (works from an installed wheel).

    Parameters
    ----------
    name : {"paper", "calibration", "custom_acc"}
        The shipped spec.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ParameterError
        For a name not in :data:`EXAMPLES`.
    """
    import importlib.resources

    if name not in EXAMPLES:
        raise ParameterError(f"--example: unknown example '{name[:40]}'; choose from {', '.join(EXAMPLES)}")
    return Path(str(importlib.resources.files("stabtools") / "data" / f"{name}.toml"))


def add_arguments(parser) -> None:
    parser.add_argument("spec", nargs="?", help="scenario TOML file (default: the packaged reports/paper.toml)")
    parser.add_argument("--example", choices=EXAMPLES, default=None,
                        help="run a shipped spec instead of SPEC: " + ", ".join(EXAMPLES)
                        + " (the packaged copies of reports/<name>.toml)")
    parser.add_argument("--out", default="report-out", help="output directory (default ./report-out)")
    parser.add_argument("--format", default=None,
                        help=f"comma-separated formats among {','.join(FORMAT_NAMES)} (default: the spec's)")
    parser.add_argument("--size", default=None, help="spec size: 'paper' (default) or e.g. 'reduced'")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--jobs", type=integer, default=None, metavar="N",
                        help="processes for the analyses: this one and N-1 workers (default: the spec's report.jobs, "
                        "else all cores; 1: this process only); the report is the same for any N")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--scheduler", metavar="URL", default=None,
                       help='run the analyses on a Dask cluster, e.g. tcp://host:8786 (pip install "stabtools[dask]")')
    group.add_argument("--dask-local", type=integer, default=None, metavar="N",
                       help="run the analyses on a local Dask cluster of N worker processes")


def parse_formats(text: str | None, default=None) -> tuple[str, ...] | None:
    """``"md,html"`` → ``("md", "html")``; ``None`` → ``default``.

    Raises
    ------
    ParameterError
        For an empty list, an unknown format or a format given twice (``--format md,md``).
    """
    if text is None:
        return None if default is None else tuple(default)
    out = tuple(f.strip() for f in text.split(","))
    if not out or any(not f for f in out):
        raise ParameterError(f"--format: empty format in '{text[:40]}'; choose from {', '.join(FORMAT_NAMES)}")
    bad = [f for f in out if f not in FORMAT_NAMES]
    if bad:
        raise ParameterError(f"--format: unknown format '{bad[0][:40]}'; choose from {', '.join(FORMAT_NAMES)}")
    dup = [f for i, f in enumerate(out) if f in out[:i]]
    if dup:
        raise ParameterError(f"--format: format '{dup[0]}' given twice")
    return out


def check_spec_file(path: str, limits) -> None:
    """Read the spec file and check its size, encoding and nesting before the spec loader parses it."""
    from stabtools.core.limits import check_spec_text

    data = read_input_file(path, "spec")
    shown = repr(path if len(path) <= 120 else path[:117] + "...")
    check_spec_text(data, limits=limits, field=f"spec {shown}")
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ParameterError(f"spec {shown}: not UTF-8 text (byte {data[exc.start]:#04x} at offset "
                             f"{exc.start})") from None


def run(args) -> int:
    limits = limits_from_args(args)
    jobs = getattr(args, "jobs", None)
    if jobs is not None and not 1 <= jobs <= MAX_JOBS:
        raise ParameterError(f"--jobs: must be in [1, {MAX_JOBS}]. Got {jobs} instead.")
    formats = parse_formats(args.format)
    check_output_dir(args.out, "--out")
    example = getattr(args, "example", None)
    if example is not None:
        if args.spec is not None:
            raise ParameterError("give either a SPEC file or --example, not both")
        args.spec = str(example_spec_path(example))
    if args.spec is not None:
        check_spec_file(args.spec, limits)
    from stabtools import build_report, load_spec, write_report

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec = load_spec(Path(args.spec) if args.spec is not None else None, size=args.size)
    for w in caught:
        print(f"stabtools: warning: {' '.join(str(w.message).split())}", file=sys.stderr)
    if formats is None:
        formats = parse_formats(",".join(spec.report.formats))
    report = build_report(spec, quiet=args.quiet, jobs=jobs,
                          scheduler=getattr(args, "scheduler", None), dask_local=getattr(args, "dask_local", None))
    out = write_report(report, args.out, formats)
    if not args.quiet:
        print(f"report written to {out}", file=sys.stderr)
    print(out)
    return 0
