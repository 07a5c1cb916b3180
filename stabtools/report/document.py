"""The report itself: :class:`Report`, a title, :class:`~stabtools.report.blocks.Section` s of blocks and a
``summary`` mapping of every number shown.  It computes nothing: the builder (:mod:`stabtools.report.build`)
assembles it, the renderers format it.

Layer ``report``; may import :mod:`stabtools.report.blocks`, :mod:`stabtools.report.markdown` and
:mod:`stabtools.report.html` (for the notebook hooks ``_repr_markdown_`` / ``_repr_html_``) and ``stabtools.core``.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field

from stabtools.report.blocks import Comparison, Figure, ReportError, Section, Table
from stabtools.report.html import render_html
from stabtools.report.markdown import render_markdown

__all__ = ["Report"]


@dataclass(frozen=True)
class Report:
    """A report: title, sections and a JSON-ready ``summary`` of the numbers it shows.

    Attributes
    ----------
    title : str
    sections : tuple of Section
    summary : mapping
        Every number shown (the builder's key paths); written to ``summary.json`` under ``"summary"``.
    description : str
        Markdown shown under the title.
    meta : mapping
        Provenance (spec, size, versions); ``summary.json`` key ``"meta"``.
    timings : mapping
        Wall-clock values [s] (per analysis, and every solver ``solve_time`` keyed by its ``summary`` path);
        written to ``timings.json``, never to ``summary.json``, so that the same spec and seed give a
        byte-identical ``summary.json``.
    data_files : mapping of str to str
        Extra files of ``DIR/data/`` (file name to text), written beside the tables' CSV files.
    """

    title: str
    sections: tuple[Section, ...]
    summary: Mapping = field(default_factory=dict)
    description: str = ""
    meta: Mapping = field(default_factory=dict)
    timings: Mapping = field(default_factory=dict)
    data_files: Mapping = field(default_factory=dict)

    def __post_init__(self):
        sections = tuple(self.sections)
        for s in sections:
            if not isinstance(s, Section):
                raise ReportError(f"report sections must be Section. Got {type(s).__name__} instead.")
        object.__setattr__(self, "sections", sections)
        seen: dict[str, str] = {}
        for block in self.blocks():
            if isinstance(block, Table | Comparison | Figure):
                kind = "figure" if isinstance(block, Figure) else "table"
                key = f"{kind}:{block.name}"
                if key in seen:
                    raise ReportError(f"duplicate {kind} name {block.name!r}")
                seen[key] = block.name

    def blocks(self) -> Iterator:
        """Every block, depth first, in document order.

        Returns
        -------
        Iterator
            Text, Table, Comparison and Figure blocks.
        """

        def walk(section):
            for b in section.blocks:
                yield b
                if isinstance(b, Section):
                    yield from walk(b)

        for s in self.sections:
            yield from walk(s)

    def tables(self) -> list[Table]:
        """Tables and comparisons (as tables), in document order.

        Returns
        -------
        list of Table
        """
        return [
            b.as_table() if isinstance(b, Comparison) else b
            for b in self.blocks()
            if isinstance(b, Table | Comparison)
        ]

    def figures(self) -> list[Figure]:
        """Figures, in document order.

        Returns
        -------
        list of Figure
        """
        return [b for b in self.blocks() if isinstance(b, Figure)]

    def _repr_markdown_(self) -> str:
        return render_markdown(self, embed_figures=True)

    def _repr_html_(self) -> str:
        return render_html(self, fragment=True)
