"""The report model and its renderers: Markdown, self-contained HTML, CSV, JSON, and the atomic write."""

from __future__ import annotations

import base64
import csv
import importlib.resources
import io
import json
import math
import re
from html.parser import HTMLParser

import matplotlib.pyplot as plt
import numpy as np
import pytest

from stabtools.report import (
    Comparison,
    ComparisonRow,
    Figure,
    Report,
    ReportError,
    Section,
    Table,
    Text,
    format_value,
    from_jsonable,
    progress,
    render_html,
    render_markdown,
    render_summary,
    to_jsonable,
    write_report,
)
from stabtools.report import writer as render
from stabtools.report.blocks import load_css
from stabtools.report.writer import MARKER


def _png(color: str = "red") -> bytes:
    fig, ax = plt.subplots(figsize=(1, 1))
    ax.plot([0, 1], [0, 1], color=color)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=20)
    plt.close(fig)
    return buf.getvalue()


@pytest.fixture(scope="module")
def png():
    return _png()


@pytest.fixture
def report(png):
    table = Table(
        "ttc",
        ("δ [1/s]", "p_r at 1.5 s [%]", "collided"),
        [(0.0, 0.0, False), (0.12, 0.0912345, True), (np.float64(0.1), math.nan, None)],
        "Risk ratio | TTC < 1.5 s",
        formats=(".2f", ".3g", None),
    )
    cmp = Comparison(
        "table2",
        [
            ComparisonRow("p_r(δ=0.12, 1.5 s)", 0.09, 0.1, why="horizon 1800 s (unstated)", unit="%"),
            ComparisonRow("collision", "yes", "no", why="dt differs"),
        ],
        "Paper vs ours",
    )
    fig = Figure("space-time", png, "Space-time <diagram> & more", alt="positions")
    return Report(
        "Reproduction <of> the paper",
        (
            Section(
                "Parameters", (Text("Table 1 with **bold**, *italic* and `code<x>`.\n\n- one\n- two"), table)
            ),
            Section("Trajectories", (fig, Section("Comparison", (cmp,)))),
        ),
        summary={
            "lambda2": {"acc": 0.059375, "hdv": -np.float64(0.1)},
            "eig": np.array([1.0, math.inf]),
            "pole": complex(-1.0, 2.0),
        },
        description="Every number beside the paper's.",
        meta={"size": "reduced"},
    )


# -- values --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("value", "fmt", "text"),
    [
        (None, None, "—"),
        (True, None, "yes"),
        (np.bool_(False), None, "no"),
        (3, None, "3"),
        (np.int64(7), None, "7"),
        (0.123456789, None, "0.1235"),
        (-0.5, ".2f", "−0.50"),
        (math.nan, None, "NaN"),
        (math.inf, None, "∞"),
        (-math.inf, None, "−∞"),
        ("0.09 %", ".2f", "0.09 %"),
        (complex(-1.0, -2.0), ".3g", "−1 − 2i"),
    ],
)
def test_format_value(value, fmt, text):
    assert format_value(value, fmt) == text


def test_jsonable_round_trip():
    obj = {
        "a": [1.0, math.nan, math.inf, -math.inf],
        "b": np.array([[1, 2]]),
        "c": np.float32(0.5),
        "d": (True, None, "x"),
        3: complex(1.0, -1.0),
    }
    js = to_jsonable(obj)
    text = json.dumps(js, allow_nan=False)  # strictly valid JSON
    back = from_jsonable(json.loads(text))
    assert back["a"] == [1.0, None, None, None]  # strict JSON: an undefined number is null
    assert back["b"] == [[1, 2]] and back["c"] == 0.5 and back["d"] == [True, None, "x"]
    assert back["3"] == {"real": 1.0, "imag": -1.0}


def test_from_jsonable_reads_legacy_nonfinite_strings_as_null():
    # summary.json files written before the strict convention spelled NaN/inf as strings.
    old = {"x": [1.0, "nan", "inf", "-inf"], "y": {"z": "nan"}, "label": "δ = 0"}
    new = {"x": [1.0, None, None, None], "y": {"z": None}, "label": "δ = 0"}
    assert from_jsonable(old) == from_jsonable(new) == new


def test_jsonable_rejects_unknown_types_with_path():
    with pytest.raises(ReportError, match=r"^\$\.x\[1\]: cannot store a object in summary\.json$"):
        to_jsonable({"x": [1, object()]})


def test_comparison_difference_is_ours_minus_paper():
    assert ComparisonRow("q", 0.09, 0.1).difference == pytest.approx(0.01)
    assert ComparisonRow("q", "0.09 %", 0.1).difference is None
    assert ComparisonRow("q", math.nan, 0.1).difference is None
    assert ComparisonRow("q", 1.0, 2.0, difference=5.0).difference == 5.0


# -- validation of the model --------------------------------------------------------------------------------


def test_block_validation(png):
    with pytest.raises(ReportError, match=r"table name '\.\./x' must match"):
        Table("../x", ("a",), [])
    with pytest.raises(ReportError, match=r"^table t: row 1 has 1 cells, the header 2$"):
        Table("t", ("a", "b"), [(1, 2), (3,)])
    with pytest.raises(ReportError, match=r"^table t: 1 formats for 2 columns$"):
        Table("t", ("a", "b"), [], formats=(".2f",))
    with pytest.raises(ReportError, match=r"^figure f: not a PNG image$"):
        Figure("f", b"GIF89a").png()
    with pytest.raises(ReportError, match=r"^figure f: cannot read .*missing\.png"):
        Figure("f", "/nonexistent/missing.png").png()
    with pytest.raises(ReportError, match=r"^duplicate table name 't'$"):
        Report("r", (Section("a", (Table("t", ("a",), []),)), Section("b", (Comparison("t", []),))))
    with pytest.raises(ReportError, match=r"^duplicate figure name 'f'$"):
        Report("r", (Section("a", (Figure("f", png), Figure("f", png))),))
    with pytest.raises(ReportError, match=r"unknown block type int"):
        Section("a", (1,))
    with pytest.raises(ReportError, match=r"anchor 'a b' must match"):
        Section("a", (), anchor="a b")


# -- Markdown ------------------------------------------------------------------------------------------------


def test_markdown(report):
    md = render_markdown(report)
    assert md.startswith(
        "# Reproduction &lt;of&gt; the paper\n\nEvery number beside the paper's.\n\n## Contents"
    )
    assert "- [1. Parameters](#parameters)" in md and "  - [2.1. Comparison](#comparison)" in md
    assert '<a id="trajectories"></a>\n\n## 2. Trajectories' in md and "### 2.1. Comparison" in md
    # Formatted cells per column format; numeric columns right-aligned; NaN, None shown; pipes escaped.
    assert "| δ [1/s] | p_r at 1.5 s [%] | collided |\n|---:|---:|---|" in md
    assert "| 0.12 | 0.0912 | yes |" in md and "| 0.10 | NaN | — |" in md
    assert "*Table 1: Risk ratio | TTC < 1.5 s*".replace("<", "&lt;") in md
    assert "![positions](figures/space-time.png)\n\n*Figure 1: Space-time &lt;diagram&gt; &amp; more*" in md
    assert "| p_r(δ=0.12, 1.5 s) | % | 0.09 | 0.1 | 0.01 | horizon 1800 s (unstated) |" in md
    assert "*Table 2: Paper vs ours*" in md


def test_markdown_escapes_table_pipes():
    t = Table("t", ("a|b",), [("x|y",)])
    md = render_markdown(Report("r", (Section("s", (t,)),)))
    assert "| a\\|b |" in md and "| x\\|y |" in md


def test_repr_markdown_embeds_figures(report, png):
    md = report._repr_markdown_()
    m = re.search(r"!\[positions\]\(data:image/png;base64,([A-Za-z0-9+/=]+)\)", md)
    assert m and base64.b64decode(m.group(1)) == png


# -- HTML ----------------------------------------------------------------------------------------------------

_VOID = {"meta", "img", "br", "hr", "link", "input"}


class _Checker(HTMLParser):
    """Balanced tags, and every resource reference collected."""

    def __init__(self):
        super().__init__()
        self.stack: list[str] = []
        self.srcs: list[str] = []
        self.hrefs: list[str] = []
        self.tags: set[str] = set()

    def handle_starttag(self, tag, attrs):
        self.tags.add(tag)
        a = dict(attrs)
        if "src" in a:
            self.srcs.append(a["src"])
        if "href" in a:
            self.hrefs.append(a["href"])
        if tag not in _VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        assert self.stack and self.stack[-1] == tag, f"unbalanced </{tag}> after {self.stack[-3:]}"
        self.stack.pop()


def test_html_is_self_contained_and_escaped(report, png):
    doc = render_html(report)
    checker = _Checker()
    checker.feed(doc)
    checker.close()
    assert checker.stack == []
    assert checker.srcs and all(s.startswith("data:image/png;base64,") for s in checker.srcs)
    assert base64.b64decode(checker.srcs[0].split(",", 1)[1]) == png
    assert all(h.startswith("#") for h in checker.hrefs)  # only in-page links here
    assert not {"script", "link", "iframe", "object"} & checker.tags
    assert "url(" not in doc and "@import" not in doc
    assert "<title>Reproduction &lt;of&gt; the paper</title>" in doc
    assert "<caption>Table 1: Risk ratio | TTC &lt; 1.5 s</caption>" in doc
    assert "<strong>bold</strong>" in doc and "<em>italic</em>" in doc and "<code>code&lt;x&gt;</code>" in doc
    assert "<ul>\n<li>one</li>\n<li>two</li>\n</ul>" in doc  # markdown-it-py's layout
    assert '<td class="num">0.0912</td>' in doc and "<td>—</td>" in doc
    assert '<td class="why">horizon 1800 s (unstated)</td>' in doc


def test_html_figures_enlarge_on_click_without_scripts(report):
    # Each image links to its own #zoom-<name> target; the stylesheet's :target rules show it fixed over a
    # backdrop that links back to the figure.  (The rendering itself is checked in Chromium: test_browser.py.)
    doc = render_html(report)
    names = [f.name for f in report.figures()]
    assert names
    for name in names:
        block = doc[doc.index(f'<figure id="figure-{name}">'):]
        block = block[:block.index("</figure>")]
        assert f'<div class="zoom" id="zoom-{name}"><a class="zoom-open" href="#zoom-{name}"' in block
        assert block.index('class="zoom-open"') < block.index("<img ") < block.index('class="zoom-close"')
        assert f'<a class="zoom-close" href="#figure-{name}"' in block
    css = load_css()
    assert ".zoom:target .zoom-open" in css and ".zoom:target .zoom-close" in css and "position: fixed" in css
    assert "<script" not in doc


def test_html_neutralises_injection(png):
    evil = '<script>alert("x")</script>'
    r = Report(
        evil,
        (
            Section(
                evil,
                (
                    Text(f"{evil} [click](javascript:alert(1)) [ok](https://example.org)"),
                    Table("t", (evil,), [(evil,)], evil),
                    Figure("f", png, evil, alt=evil),
                ),
            ),
        ),
    )
    doc = render_html(r)
    assert "<script" not in doc
    assert 'href="javascript' not in doc
    assert '<a href="https://example.org">ok</a>' in doc
    checker = _Checker()
    checker.feed(doc)
    assert "script" not in checker.tags
    assert "<script" not in render_markdown(r)


def test_errata_tables_render_as_html_tables():
    # The errata section holds two Markdown tables inside its text; the HTML must show them as <table>s and no
    # raw table syntax may remain visible.
    from types import SimpleNamespace

    from stabtools.report.build import _section_errata

    section = _section_errata(SimpleNamespace(summary={}))
    doc = render_html(Report("errata", (section,)))
    body = doc[doc.index('<section id="errata">'):]
    assert body.count("<table>") == 2 and body.count("</table>") == 2
    assert "| --- |" not in doc and "|---|" not in doc and "| ---" not in doc
    text = re.sub(r"<[^>]+>", "", body)
    assert not re.search(r"^\s*\|.*\|\s*$", text, re.M), "raw Markdown table row visible"
    checker = _Checker()
    checker.feed(doc)
    checker.close()
    assert checker.stack == []


def test_text_markdown_is_commonmark_with_tables_and_no_raw_html():
    from stabtools.report.html import _html_text

    out = _html_text("# Title\n\n| a | b |\n| --- | --- |\n| 1 | `x<y` |\n\n<b>raw</b> ![img](https://e.org/i.png)")
    assert "<h3>Title</h3>" in out and "<td>1</td>" in out and "<code>x&lt;y</code>" in out
    assert "<b>" not in out and "&lt;b&gt;raw&lt;/b&gt;" in out and "<img" not in out


def test_repr_html_is_a_fragment(report):
    frag = report._repr_html_()
    assert "<html" not in frag and frag.startswith('<div class="stabtools-report">')
    checker = _Checker()
    checker.feed(frag)
    assert checker.stack == []


def test_templates_are_package_files():
    base = importlib.resources.files("stabtools.report") / "templates"
    for name in ("report.md", "report.html", "style.css"):
        assert (base / name).is_file()


# -- writing -------------------------------------------------------------------------------------------------


def test_write_report_round_trip(tmp_path, report, png):
    out = write_report(report, tmp_path / "paper")
    assert out == (tmp_path / "paper").absolute()
    names = sorted(p.relative_to(out).as_posix() for p in out.rglob("*"))
    assert names == [
        MARKER,
        "data",
        "data/table2.csv",
        "data/ttc.csv",
        "figures",
        "figures/space-time.png",
        "report.html",
        "report.md",
        "summary.json",
    ]
    assert (out / "report.md").read_text(encoding="utf-8") == render_markdown(report)
    assert (out / "report.html").read_text(encoding="utf-8") == render_html(report)
    assert (out / "figures" / "space-time.png").read_bytes() == png
    # summary.json: strict JSON, every number shown, NaN/inf as null.
    text = (out / "summary.json").read_text(encoding="utf-8")
    summary = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))
    assert summary == render_summary(report)
    back = from_jsonable(summary)
    assert back["summary"]["lambda2"] == {"acc": 0.059375, "hdv": -0.1}
    assert back["summary"]["eig"] == [1.0, None] and back["summary"]["pole"] == {
        "real": -1.0,
        "imag": 2.0,
    }
    rows = back["tables"]["ttc"]["rows"]
    assert rows[:2] == [[0.0, 0.0, False], [0.12, 0.0912345, True]]
    assert rows[2] == [0.1, None, None]
    assert back["comparisons"]["table2"]["rows"][0]["difference"] == pytest.approx(0.01)
    assert back["figures"]["space-time"] == {
        "file": "figures/space-time.png",
        "caption": "Space-time <diagram> & more",
    }
    assert back["meta"] == {"size": "reduced"}
    # CSV at full precision.
    with (out / "data" / "ttc.csv").open(encoding="utf-8") as fh:
        table = list(csv.reader(fh))
    assert table == [
        ["δ [1/s]", "p_r at 1.5 s [%]", "collided"],
        ["0.0", "0.0", "false"],
        ["0.12", "0.0912345", "true"],
        ["0.1", "nan", ""],
    ]


def test_write_report_formats(tmp_path, report):
    out = write_report(report, tmp_path / "r", formats=("md",))
    assert (out / "report.md").exists() and not (out / "report.html").exists()
    with pytest.raises(ReportError, match=r"^unknown report format 'pdf'; choose from md, html$"):
        write_report(report, tmp_path / "r", formats=("pdf",))


def test_write_report_replaces_a_previous_report(tmp_path, report):
    out = tmp_path / "r"
    write_report(report, out)
    (out / "figures" / "stale.png").write_bytes(b"old")
    small = Report("small", (Section("s", (Text("hi"),)),))
    write_report(small, out)
    assert not (out / "figures").exists()
    assert "small" in (out / "report.md").read_text(encoding="utf-8")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]  # no temporary or backup directory left


def test_atomic_write_keeps_the_old_report_when_rendering_fails(tmp_path, report, monkeypatch):
    out = tmp_path / "r"
    write_report(report, out)
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}

    def boom(*args, **kwargs):
        raise RuntimeError("renderer failed midway")

    # render_html runs after the figures, CSVs, summary.json and report.md were written to the temporary dir.
    monkeypatch.setattr(render, "render_html", boom)
    changed = Report("changed", report.sections, {"x": 1})
    with pytest.raises(RuntimeError, match="renderer failed midway"):
        write_report(changed, out)
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_atomic_write_fails_cleanly_on_a_bad_figure(tmp_path):
    out = tmp_path / "new"
    bad = Report("r", (Section("s", (Table("t", ("a",), [(1,)]), Figure("f", tmp_path / "missing.png"))),))
    with pytest.raises(ReportError, match=r"^figure f: cannot read"):
        write_report(bad, out)
    assert list(tmp_path.iterdir()) == []


def test_write_report_refuses_to_replace_other_directories(tmp_path, report):
    precious = tmp_path / "home"
    precious.mkdir()
    (precious / "thesis.tex").write_text("years of work", encoding="utf-8")
    with pytest.raises(
        ReportError, match=r"^refusing to replace .*home: it is not empty and holds no stabtools"
    ):
        write_report(report, precious)
    assert (precious / "thesis.tex").read_text(encoding="utf-8") == "years of work"
    a_file = tmp_path / "file"
    a_file.write_text("x", encoding="utf-8")
    with pytest.raises(ReportError, match=r"it exists and is not a directory$"):
        write_report(report, a_file)
    empty = tmp_path / "empty"
    empty.mkdir()
    assert (write_report(report, empty) / "report.md").exists()


# -- figures and progress ------------------------------------------------------------------------------------


def test_figure_from_matplotlib():
    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    f = Figure.from_matplotlib(fig, "line", "a line")
    assert f.png().startswith(b"\x89PNG\r\n\x1a\n")


class _TTY(io.StringIO):
    def isatty(self):
        return True


def test_progress_is_silent_off_a_tty_and_when_quiet():
    stream = io.StringIO()
    assert list(progress(range(3), desc="x", file=stream)) == [0, 1, 2]
    assert stream.getvalue() == ""
    tty = _TTY()
    assert list(progress(range(3), desc="x", file=tty, quiet=True)) == [0, 1, 2]
    assert tty.getvalue() == ""
    bar = progress(range(3), desc="steps", file=tty)
    assert not bar.disable
    list(bar)
    bar.close()
    assert "steps" in tty.getvalue()


def test_report_figure_is_at_least_150_dpi_and_releases_pyplot_figures():
    import struct

    from stabtools.report.context import FIGURE_DPI, report_figure

    fig = plt.figure(figsize=(4.0, 3.0))
    fig.add_subplot(1, 1, 1).plot([0, 1], [0, 1])
    number = fig.number
    out = report_figure(fig, "f", "A figure.")
    assert number not in plt.get_fignums()  # closed, not only cleared
    width, height = struct.unpack(">II", out.png()[16:24])  # the PNG header's IHDR size [px]
    # 4 × 3 in at 150 dpi is 600 × 450 px; the tight bounding box trims only the white margin (90 dpi, the
    # old setting, could not exceed 360 × 270)
    assert FIGURE_DPI == 150 and 0.85 * 600 < width <= 600 and 0.85 * 450 < height <= 450
    with pytest.raises(ValueError, match="dpi"):
        report_figure(plt.figure(), "g", "", dpi=90)
    plt.close("all")
