"""``stabtools bench``: measure speed and memory targets and print them (JSON with ``--json``)."""

from __future__ import annotations

from stabtools.cli._common import integer, print_json, print_table
from stabtools.core.errors import ParameterError

HELP = "measure the toolbox's speed and memory figures (all in one run)"

#: The benchmark areas, enumerated for ``--only`` without importing the benchmarks (numpy); the same tuple as
#: :data:`stabtools.bench.run.AREAS` (tests/test_vocabulary.py checks).
AREA_CHOICES = ("linear", "regions", "worstcase", "sim", "experiments", "report", "reliability", "sweep", "sumo",
                "startup")


def add_arguments(parser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--only", action="append", choices=AREA_CHOICES, metavar="AREA",
                        help="restrict to an area (repeatable): " + ", ".join(AREA_CHOICES))
    parser.add_argument("--quick", action="store_true", help="smaller sizes (smoke run)")
    parser.add_argument("--jobs", type=integer, default=1,
                        help="worker processes for the reliability cases (default 1; same cases, same counts)")


def run(args) -> int:
    from stabtools.bench.run import AREAS, run_benchmarks

    if args.jobs < 1:
        raise ParameterError(f"--jobs must be >= 1. Got {args.jobs} instead.")
    only = tuple(dict.fromkeys(args.only)) if args.only else AREAS
    bad = [a for a in only if a not in AREAS]
    if bad:
        raise ParameterError(f"--only: unknown area '{bad[0][:40]}'; choose from {', '.join(AREAS)}")
    out = run_benchmarks(only, quick=args.quick, jobs=args.jobs)
    if args.json:
        print_json(out)
    else:
        print_table(list(out.items()))
    return 0
