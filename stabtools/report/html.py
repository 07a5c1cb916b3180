"""HTML rendering of a :class:`~stabtools.report.document.Report` (:func:`render_html`): one self-contained
document (figures as base64 data URIs that enlarge on click through CSS ``:target`` rules, inline CSS from
``templates/style.css``, no scripts); every text is escaped, links are kept only for safe schemes.  Markdown
text blocks (tables included) are rendered by markdown-it-py (CommonMark + tables, raw HTML off).

Layer ``report``.  Its only stabtools import is the block model and its templates (:mod:`stabtools.report.blocks`);
the CSS comes from ``report/templates/style.css`` through :func:`~stabtools.report.blocks.load_css`.
"""

from __future__ import annotations

import base64
import html
import re
from functools import lru_cache

from stabtools.report.blocks import (
    Comparison,
    Figure,
    Numbering,
    Section,
    Table,
    Text,
    load_css,
    load_template,
    numeric_column,
)

__all__ = ["render_html"]

_SAFE_URL = re.compile(r"^(https?://|mailto:|#|[A-Za-z0-9_./-]+$)")


@lru_cache(maxsize=1)
def _markdown():
    """The one Markdown renderer: CommonMark + tables (markdown-it-py), raw HTML escaped, safe links only."""
    from markdown_it import MarkdownIt

    md = MarkdownIt("commonmark", {"html": False}).enable("table").disable("image")
    md.validateLink = lambda url: bool(_SAFE_URL.match(url.strip()))
    return md


def _html_text(markdown: str) -> str:
    """A :class:`Text` block's Markdown as HTML (markdown-it-py: CommonMark with tables).

    Raw HTML is escaped, never passed through; links are kept only for the safe schemes of ``_SAFE_URL``
    (other ``[label](url)`` stay as text); images are not rendered (the page stays self-contained); headings
    are demoted by two levels so they sit below the section titles (``#`` → ``<h3>``).
    """
    md = _markdown()
    tokens = md.parse(markdown.replace("\r\n", "\n"))
    for tok in tokens:
        if tok.type in ("heading_open", "heading_close"):
            tok.tag = f"h{min(int(tok.tag[1]) + 2, 6)}"
    return md.renderer.render(tokens, md.options, {}).strip()


def _html_table(table: Table, number: int, css_class: str = "") -> str:
    numeric = [numeric_column(table, j) for j in range(len(table.header))]
    head = "".join(f"<th>{html.escape(h)}</th>" for h in table.header)
    rows = []
    for row in table.formatted():
        cells = []
        for j, c in enumerate(row):
            cls = (
                ' class="num"' if numeric[j] else (' class="why"' if css_class and j == len(row) - 1 else "")
            )
            cells.append(f"<td{cls}>{html.escape(c)}</td>")
        rows.append("<tr>" + "".join(cells) + "</tr>")
    caption = f"Table {number}" + (f": {table.caption}" if table.caption else "")
    cls = f' class="{css_class}"' if css_class else ""
    return (
        f'<table id="table-{html.escape(table.name)}"{cls}>\n<caption>{html.escape(caption)}</caption>\n'
        f"<thead><tr>{head}</tr></thead>\n<tbody>\n" + "\n".join(rows) + "\n</tbody>\n</table>"
    )


def _html_figure(fig: Figure, number: int) -> str:
    """One figure with a CSS-only click-to-enlarge (no script, the image is embedded once).

    The image is a link to ``#zoom-<name>``; while that fragment is the page's target the stylesheet shows
    the image fixed over a dark backdrop at up to the window's size (its full resolution when it fits), and
    the backdrop, a link back to ``#figure-<name>``, closes it (a click on the enlarged image falls through to
    it).  Without the stylesheet (a notebook fragment) the links are inert.
    """
    data = base64.b64encode(fig.png()).decode("ascii")
    name = html.escape(fig.name, quote=True)
    alt = html.escape(fig.alt or fig.caption or fig.name, quote=True)
    caption = f"Figure {number}" + (f": {fig.caption}" if fig.caption else "")
    return (
        f'<figure id="figure-{name}">\n'
        f'<div class="zoom" id="zoom-{name}">'
        f'<a class="zoom-open" href="#zoom-{name}" title="Click to enlarge">'
        f'<img src="data:image/png;base64,{data}" alt="{alt}"></a>'
        f'<a class="zoom-close" href="#figure-{name}" title="Close" aria-label="Close the enlarged figure"></a>'
        f"</div>\n"
        f"<figcaption>{html.escape(caption)}</figcaption>\n</figure>"
    )


def render_html(report, *, fragment: bool = False) -> str:
    """The report as one self-contained HTML document (figures as base64 data URIs, inline CSS, no scripts).

    With ``fragment`` only the body (for a notebook's ``_repr_html_``).

    Parameters
    ----------
    report : Report
        The report.
    fragment : bool, default False
        Return only the body.

    Returns
    -------
    str
        HTML text.
    """
    num = Numbering(report)
    toc: list[str] = []
    parts: list[str] = []

    def walk(section: Section, level: int, prefix: str):
        anchor = html.escape(num.anchor[id(section)], quote=True)
        title = html.escape(f"{prefix} {section.title}".strip())
        toc.append(f'<li><a href="#{anchor}">{title}</a>')
        parts.append(f'<section id="{anchor}">\n<h{min(level, 6)}>{title}</h{min(level, 6)}>')
        sub = 0
        children = []
        for b in section.blocks:
            if isinstance(b, Section):
                sub += 1
                children.append(b)
                if sub == 1:
                    toc.append("<ul>")
                walk(b, level + 1, f"{prefix}{sub}.")
            elif isinstance(b, Text):
                parts.append(_html_text(b.markdown))
            elif isinstance(b, Comparison):
                parts.append(_html_table(b.as_table(), num.number[id(b)], "comparison"))
            elif isinstance(b, Table):
                parts.append(_html_table(b, num.number[id(b)]))
            elif isinstance(b, Figure):
                parts.append(_html_figure(b, num.number[id(b)]))
        if children:
            toc.append("</ul>")
        toc.append("</li>")
        parts.append("</section>")

    for i, s in enumerate(report.sections, 1):
        walk(s, 2, f"{i}.")
    toc_html = "<ul>\n" + "\n".join(toc) + "\n</ul>" if toc else ""
    description = _html_text(report.description) if report.description else ""
    body = "\n".join(parts)
    if fragment:
        return (
            f'<div class="stabtools-report">\n<h1>{html.escape(report.title)}</h1>\n{description}\n'
            f"{body}\n</div>\n"
        )
    return load_template("report.html").substitute(
        title=html.escape(report.title), css=load_css(), description=description, toc=toc_html, body=body
    )
