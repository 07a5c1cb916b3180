"""The report's building blocks: :class:`Text`, :class:`Table`, :class:`Figure`, :class:`ComparisonRow`,
:class:`Comparison` and :class:`Section` (frozen dataclasses), the display text of one value
(:func:`format_value`), and what both renderers share: the document numbering (:class:`Numbering`) and the
template files (``templates/report.md``, ``templates/report.html``, ``templates/style.css``).

Layer ``report``; may import ``stabtools.core`` only (the leaf of the report's rendering modules:
:mod:`~stabtools.report.markdown`, :mod:`~stabtools.report.html`, :mod:`~stabtools.report.document`,
:mod:`~stabtools.report.data` and :mod:`~stabtools.report.writer` build on it).
"""

from __future__ import annotations

import importlib.resources
import io
import math
import numbers
import re
from dataclasses import dataclass, field
from pathlib import Path
from string import Template

import numpy as np

from stabtools.core.errors import ReportError

__all__ = [
    "ReportError",
    "Text",
    "Table",
    "Figure",
    "ComparisonRow",
    "Comparison",
    "Section",
    "format_value",
]

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,99}$")


# -- blocks --------------------------------------------------------------------------------------------------


def _check_name(name: str, what: str) -> str:
    if not isinstance(name, str) or not _NAME.match(name) or ".." in name:
        raise ReportError(
            f"{what} name {name!r} must match [A-Za-z0-9][A-Za-z0-9_.-]* (it becomes a file name)"
        )
    return name


@dataclass(frozen=True)
class Text:
    """A block of (a small subset of) Markdown.

    Parameters
    ----------
    markdown : str
        The text.
    """

    markdown: str

    def __post_init__(self):
        if not isinstance(self.markdown, str):
            raise ReportError(f"Text needs a string. Got {type(self.markdown).__name__} instead.")


@dataclass(frozen=True)
class Table:
    """A table: ``header`` (column titles, units in brackets), ``rows`` of cells, a caption.

    Parameters
    ----------
    name : str
        File stem of ``data/<name>.csv`` and key in ``summary.json``.
    header : sequence of str
    rows : sequence of sequences
        Cells: str, int, float (NaN and ±inf allowed), bool or None (shown as "—").
    caption : str
    formats : str or sequence of (str or None), optional
        Format spec per column (e.g. ``".3f"``), or one for all numeric columns; default ``".4g"``.
    """

    name: str
    header: tuple[str, ...]
    rows: tuple[tuple, ...]
    caption: str = ""
    formats: str | tuple | None = None

    def __post_init__(self):
        _check_name(self.name, "table")
        header = tuple(str(h) for h in self.header)
        rows = tuple(tuple(plain_cell(c) for c in row) for row in self.rows)
        for i, row in enumerate(rows):
            if len(row) != len(header):
                raise ReportError(
                    f"table {self.name}: row {i} has {len(row)} cells, the header {len(header)}"
                )
        fmts = self.formats
        if fmts is not None and not isinstance(fmts, str):
            fmts = tuple(fmts)
            if len(fmts) != len(header):
                raise ReportError(f"table {self.name}: {len(fmts)} formats for {len(header)} columns")
        object.__setattr__(self, "header", header)
        object.__setattr__(self, "rows", rows)
        object.__setattr__(self, "formats", fmts)

    def column_format(self, j: int) -> str | None:
        """Format of column ``j``.

        Parameters
        ----------
        j : int
            Column index.

        Returns
        -------
        str or None
            A format spec (``".4g"``) or ``None`` for the default.
        """
        if self.formats is None or isinstance(self.formats, str):
            return self.formats
        return self.formats[j]

    def formatted(self) -> list[list[str]]:
        """Rows as display strings.

        Returns
        -------
        list of list of str
        """
        return [[format_value(c, self.column_format(j)) for j, c in enumerate(row)] for row in self.rows]


@dataclass(frozen=True)
class Figure:
    """A PNG figure: the image as bytes or as a path to a PNG file.

    Use :meth:`from_matplotlib` for a matplotlib figure (no matplotlib import here: the figure saves itself).

    Parameters
    ----------
    name : str
        File stem of the PNG.
    image : bytes or str or Path
        PNG bytes or a path to a PNG file.
    caption : str
        Caption (Markdown).
    alt : str
        Alternative text.
    """

    name: str
    image: bytes | str | Path = field(repr=False)
    caption: str = ""
    alt: str = ""

    def __post_init__(self):
        _check_name(self.name, "figure")
        if not isinstance(self.image, bytes | str | Path):
            raise ReportError(
                f"figure {self.name}: image must be PNG bytes or a path. Got "
                f"{type(self.image).__name__} instead."
            )

    @classmethod
    def from_matplotlib(cls, fig, name: str, caption: str = "", *, alt: str = "", dpi: int = 100,
                        tight: bool = True) -> Figure:
        """Render a matplotlib figure to PNG bytes.

        Parameters
        ----------
        fig : matplotlib.figure.Figure
            The drawn figure.
        name, caption, alt : str
            As the class attributes.
        dpi : int, default 100
            Resolution [dots per inch].
        tight : bool, default True
            Crop to the drawn content (``bbox_inches="tight"``, which draws the figure twice); ``False`` for
            a figure whose fixed layout already keeps every label inside it.

        Returns
        -------
        Figure
        """
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight" if tight else None)
        return cls(name, buf.getvalue(), caption, alt)

    def png(self) -> bytes:
        """The PNG bytes (read from the path if one was given).

        Returns
        -------
        bytes
        """
        data = self.image
        if not isinstance(data, bytes):
            try:
                data = Path(data).read_bytes()
            except OSError as exc:
                raise ReportError(f"figure {self.name}: cannot read {data}: {exc.strerror or exc}") from None
        if not data.startswith(_PNG_SIGNATURE):
            raise ReportError(f"figure {self.name}: not a PNG image")
        return data


@dataclass(frozen=True)
class ComparisonRow:
    """One quantity: the paper's value, ours, the difference and why they differ.

    ``difference`` defaults to ``ours − paper`` when both are finite numbers.

    Parameters
    ----------
    quantity : str
        What is compared.
    why : str
        Why the values differ.
    unit : str
        Unit of the values.
    """

    quantity: str
    paper: object = None
    ours: object = None
    difference: object = None
    why: str = ""
    unit: str = ""

    def __post_init__(self):
        object.__setattr__(self, "paper", plain_cell(self.paper))
        object.__setattr__(self, "ours", plain_cell(self.ours))
        diff = plain_cell(self.difference)
        if diff is None and finite_number(self.paper) and finite_number(self.ours):
            diff = float(self.ours) - float(self.paper)
        object.__setattr__(self, "difference", diff)


@dataclass(frozen=True)
class Comparison:
    """A "paper vs ours vs difference vs why" table.

    Parameters
    ----------
    name : str
        File stem of the table's CSV.
    rows : tuple of ComparisonRow
        The rows.
    caption : str
        Caption (Markdown).
    """

    name: str
    rows: tuple[ComparisonRow, ...]
    caption: str = ""
    formats: str | None = None

    HEADER = ("quantity", "unit", "paper", "ours", "difference", "why")

    def __post_init__(self):
        _check_name(self.name, "comparison")
        rows = tuple(self.rows)
        for r in rows:
            if not isinstance(r, ComparisonRow):
                raise ReportError(
                    f"comparison {self.name}: rows must be ComparisonRow. Got {type(r).__name__}."
                )
        object.__setattr__(self, "rows", rows)

    def as_table(self) -> Table:
        """The comparison as a :class:`Table`.

        Returns
        -------
        Table
        """
        return Table(
            self.name,
            self.HEADER,
            tuple((r.quantity, r.unit, r.paper, r.ours, r.difference, r.why) for r in self.rows),
            self.caption,
            self.formats,
        )


@dataclass(frozen=True)
class Section:
    """A titled section: blocks and nested sections, in order.

    Parameters
    ----------
    title : str
        Heading.
    blocks : tuple
        Blocks and nested sections, in order.
    """

    title: str
    blocks: tuple = ()
    anchor: str | None = None

    def __post_init__(self):
        if self.anchor is not None and not re.match(r"^[A-Za-z][A-Za-z0-9_-]*$", self.anchor):
            raise ReportError(
                f"section {self.title!r}: anchor {self.anchor!r} must match [A-Za-z][A-Za-z0-9_-]*"
            )
        blocks = tuple(self.blocks)
        for b in blocks:
            if not isinstance(b, Text | Table | Figure | Comparison | Section):
                raise ReportError(f"section {self.title!r}: unknown block type {type(b).__name__}")
        object.__setattr__(self, "blocks", blocks)


# -- values --------------------------------------------------------------------------------------------------


def plain_cell(x):
    if isinstance(x, np.generic):
        return x.item()
    return x


def finite_number(x) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool | np.bool_) and math.isfinite(float(x))


def format_value(x, fmt: str | None = None) -> str:
    """Display text of one cell: ``None`` → "—", NaN → "NaN", ±inf → "∞"/"−∞", floats with ``fmt`` (".4g").

    Parameters
    ----------
    x : object
        The cell value.
    fmt : str, optional
        Format spec for floats (default ``".4g"``).

    Returns
    -------
    str
    """
    x = plain_cell(x)
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, str):
        return x
    if isinstance(x, numbers.Integral):
        return format(int(x), fmt) if fmt else str(int(x))
    if isinstance(x, numbers.Real):
        v = float(x)
        if math.isnan(v):
            return "NaN"
        if math.isinf(v):
            return "∞" if v > 0 else "−∞"
        out = format(v, fmt or ".4g")
        return out.replace("-", "−") if out.startswith("-") else out
    if isinstance(x, numbers.Complex):
        return f"{format_value(x.real, fmt)} {'+' if x.imag >= 0 else '−'} {format_value(abs(x.imag), fmt)}i"
    return str(x)


def numeric_column(table: Table, j: int) -> bool:
    values = [row[j] for row in table.rows if row[j] is not None]
    return bool(values) and all(isinstance(v, numbers.Number) and not isinstance(v, bool) for v in values)


# -- shared by the renderers ---------------------------------------------------------------------------------


def load_template(name: str) -> Template:
    text = (importlib.resources.files("stabtools.report") / "templates" / name).read_text(encoding="utf-8")
    return Template(text)


def load_css() -> str:
    return (importlib.resources.files("stabtools.report") / "templates" / "style.css").read_text(
        encoding="utf-8"
    )


def _slug(text: str, used: set[str]) -> str:
    base = re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"
    slug, n = base, 2
    while slug in used:
        slug, n = f"{base}-{n}", n + 1
    used.add(slug)
    return slug


class Numbering:
    """Anchors, and table/figure numbers, assigned once in document order (shared by both renderers)."""

    def __init__(self, report):
        self.anchor: dict[int, str] = {}
        self.number: dict[int, int] = {}
        used: set[str] = set()
        tables = figures = 0

        def walk(section):
            nonlocal tables, figures
            self.anchor[id(section)] = section.anchor or _slug(section.title, used)
            for b in section.blocks:
                if isinstance(b, Section):
                    walk(b)
                elif isinstance(b, Table | Comparison):
                    tables += 1
                    self.number[id(b)] = tables
                elif isinstance(b, Figure):
                    figures += 1
                    self.number[id(b)] = figures

        for s in report.sections:
            walk(s)
