"""The scenario schema as Markdown tables, generated from the spec dataclasses' field declarations.

Owns the rendering of the schema tables of ``reports/README.md`` (:func:`schema_tables`), the update of the
README's generated blocks (:func:`update_readme`, between ``<!-- schema:<section> -->`` and
``<!-- /schema:<section> -->`` marker comments) and the command that regenerates them::

    python -m stabtools.report.schema                      # print every table
    python -m stabtools.report.schema reports/README.md    # rewrite the README's generated blocks in place
    python -m stabtools.report.schema --check reports/README.md   # exit 1 when a block is stale

May import: :mod:`stabtools.report.spec_fields`, :mod:`stabtools.report.spec_types` (nothing that computes).
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from stabtools.report.spec_fields import DERIVED, Key, keys
from stabtools.report.spec_types import (
    ANALYSES,
    ATTACK_VALUE_KEYS,
    MODEL_EXTRA_KEYS,
    TOP_KEYS,
    AnalysesSpec,
    AttackSpec,
    ModelSpec,
    PerturbationSpec,
    ReportSpec,
    RingSpec,
    ScheduleSpec,
    SimulationSpec,
    SweepSpec,
)

__all__ = ["schema_tables", "update_readme", "main"]

_FULL = ("key", "type", "unit", "default", "meaning")
_SHORT = ("key", "type", "default", "meaning")
_BLOCK = re.compile(r"(<!-- schema:(?P<name>[a-z_]+) -->\n)(?P<body>.*?)(<!-- /schema:(?P=name) -->)", re.S)


def _cell(k: Key, column: str, prefix: str = "") -> str:
    if column == "key":
        return f"`{prefix}{k.name}`"
    if column == "type":
        return k.type or k.kind
    if column == "unit":
        return k.unit
    if column == "default":
        return k.shown_default()
    return k.doc


def _table(rows, columns=_FULL, lead: tuple[str, ...] = ()) -> str:
    out = ["| " + " | ".join((*lead, *columns)) + " |", "|" + "---|" * (len(lead) + len(columns))]
    for first, k, prefix in rows:
        cells = [_cell(k, c, prefix) for c in columns]
        out.append("| " + " | ".join((*first, *cells)) + " |")
    return "\n".join(out) + "\n"


def _rows(cls, *, expand: dict | None = None, nested: dict | None = None, skip=()) -> list:
    """``(lead cells, key, key prefix)`` per TOML key of ``cls``: derived fields dropped (or expanded), nested
    tables followed by their keys (``perturbation.kind``)."""
    expand, nested = expand or {}, nested or {}
    rows = []
    for k in keys(cls):
        if k.field in expand:
            rows += [((), x, "") for x in expand[k.field]]
            continue
        if k.kind == DERIVED or k.field in skip:
            continue
        rows.append(((), k, ""))
        if k.field in nested:
            rows += [((), x, f"{k.name}.") for x in keys(nested[k.field])]
    return rows


def schema_tables() -> dict[str, str]:
    """Every schema table of ``reports/README.md``, generated from the field declarations.

    Returns
    -------
    dict of str to str
        Section name (``top``, ``models``, ``ring``, ``attacks``, ``schedule``, ``simulation``, ``analyses``,
        ``report``, ``sweep``) to its Markdown table.
    """
    analyses = []
    for name in ANALYSES:
        spec_cls = AnalysesSpec.__dataclass_fields__[name].default_factory
        first = True
        for k in keys(spec_cls):
            if k.field == "enabled":
                continue
            analyses.append(((f"`{name}`" if first else "",), k, ""))
            first = False
    return {
        "top": _table([((), k, "") for k in TOP_KEYS], _SHORT),
        "models": _table(_rows(ModelSpec) + [((), k, "") for k in MODEL_EXTRA_KEYS]),
        "ring": _table(_rows(RingSpec)),
        "attacks": _table(_rows(AttackSpec, expand={"axes": ATTACK_VALUE_KEYS})),
        "schedule": _table(_rows(ScheduleSpec)),
        "simulation": _table(_rows(SimulationSpec, nested={"perturbation": PerturbationSpec})),
        "analyses": _table(analyses, lead=("analysis",)),
        "report": _table(_rows(ReportSpec), _SHORT),
        "sweep": _table(_rows(SweepSpec)),
    }


def update_readme(text: str) -> str:
    """``text`` with every generated block replaced by the current table.

    Parameters
    ----------
    text : str
        A Markdown document with ``<!-- schema:<section> -->`` … ``<!-- /schema:<section> -->`` blocks.

    Returns
    -------
    str
        The document with current tables (unchanged when they are current).

    Raises
    ------
    ValueError
        A block names an unknown section, or a section has no block.
    """
    tables = schema_tables()
    seen = set()

    def repl(m: re.Match) -> str:
        name = m.group("name")
        if name not in tables:
            raise ValueError(f"unknown schema section '{name}'; choose from {', '.join(tables)}")
        seen.add(name)
        return m.group(1) + tables[name] + m.group(4)

    out = _BLOCK.sub(repl, text)
    missing = [n for n in tables if n not in seen]
    if missing:
        raise ValueError(f"no generated block for schema section(s) {', '.join(missing)}")
    return out


def main(argv: list[str] | None = None) -> int:
    """Print the schema tables, or regenerate (``--check``: verify) a README's blocks.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success; 1 when ``--check`` finds a stale block.
    """
    parser = argparse.ArgumentParser(prog="python -m stabtools.report.schema", description=__doc__.splitlines()[0])
    parser.add_argument("readme", nargs="?", type=Path, help="a README whose generated blocks to rewrite")
    parser.add_argument("--check", action="store_true", help="only check the README's blocks are current")
    args = parser.parse_args(argv)
    if args.readme is None:
        for name, table in schema_tables().items():
            sys.stdout.write(f"<!-- schema:{name} -->\n{table}<!-- /schema:{name} -->\n\n")
        return 0
    text = args.readme.read_text(encoding="utf-8")
    new = update_readme(text)
    if args.check:
        if new != text:
            sys.stderr.write(f"{args.readme}: schema tables are stale; run python -m stabtools.report.schema "
                             f"{args.readme}\n")
            return 1
        return 0
    if new != text:
        args.readme.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
