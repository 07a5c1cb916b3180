"""The HTML report in a real browser: headless Chromium renders ``report.html`` to PNG and dumps its DOM.

Checked in the rendered page (not in our own HTML string): no raw Markdown table syntax is visible in the page
text (``document.body.innerText``), every ``<img>`` loaded (``complete`` and ``naturalWidth > 0``, read by a
small probe script injected into a copy of the page), the screenshot decodes, and the CSS click-to-enlarge
works: with ``#zoom-<name>`` as the target the image is ``position: fixed`` at its full resolution (or the
window's size) over a dark backdrop.  Pages: a small report built here (the errata section with its two
Markdown tables, a table and a Bode figure), the reduced paper report (the tests' shared session build) and
the committed ``reports/paper/report.html``.

Skipped when no Chromium is installed (``apt-get install -y chromium``; ``.ci/run`` installs it where apt is
available).
"""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

CHROMIUM = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
                 if shutil.which(n)), None)
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (apt-get install -y chromium): "
                                                         "the headless browser test needs it")

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "reports" / "paper" / "report.html"
WINDOW = (1280, 1600)  # px

# Runs at the load event (which waits for every image) and writes its findings into the page.
PROBE = """<script>
window.addEventListener("load", function () {
  var imgs = Array.prototype.slice.call(document.images);
  var out = {
    text: document.body.innerText,
    images: imgs.length,
    broken: imgs.filter(function (i) { return !i.complete || i.naturalWidth === 0; }).map(function (i) {
      return i.alt; }),
    fixed: imgs.filter(function (i) { return getComputedStyle(i.parentNode).position === "fixed"; }).map(
      function (i) { return [i.alt, i.naturalWidth, i.naturalHeight, i.width, i.height]; })
  };
  var pre = document.createElement("pre");
  pre.id = "stabtools-probe";
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>
"""


def _chromium(tmp_path: Path, url: str, *args: str) -> subprocess.CompletedProcess:
    cmd = [CHROMIUM, "--headless", "--disable-gpu", "--no-sandbox", "--hide-scrollbars",
           f"--user-data-dir={tmp_path / 'profile'}", f"--window-size={WINDOW[0]},{WINDOW[1]}",
           "--virtual-time-budget=10000", *args, url]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=180, check=False)


def _probe(tmp_path: Path, page: Path, fragment: str = "") -> dict:
    """Load a copy of ``page`` with the probe script and return what it found."""
    text = page.read_text(encoding="utf-8")
    assert text.count("</body>") == 1
    copy = tmp_path / f"probed-{page.name}"
    copy.write_text(text.replace("</body>", PROBE + "</body>"), encoding="utf-8")
    run = _chromium(tmp_path, copy.as_uri() + fragment, "--dump-dom")
    found = re.search(r'<pre id="stabtools-probe">(.*?)</pre>', run.stdout, re.S)
    assert found, f"the probe did not run (exit {run.returncode}): {run.stderr[-2000:]}"
    return json.loads(html.unescape(found.group(1)))


def _screenshot(tmp_path: Path, page: Path, fragment: str = "", name: str = "shot.png") -> np.ndarray:
    import matplotlib.image as mpimg

    out = tmp_path / name
    run = _chromium(tmp_path, page.as_uri() + fragment, f"--screenshot={out}")
    assert out.is_file(), f"no screenshot (exit {run.returncode}): {run.stderr[-2000:]}"
    img = mpimg.imread(out)  # decodes the PNG; floats in [0, 1]
    assert img.shape[:2] == (WINDOW[1], WINDOW[0])
    return img[..., :3]


def _assert_no_raw_markdown(text: str):
    lines = [ln.strip() for ln in text.splitlines()]
    assert not [ln for ln in lines if ln.startswith("|")], "a raw Markdown table row is visible"
    assert not re.search(r"\|\s*:?-{3,}:?\s*\|", text), "a raw Markdown table rule is visible"


def _wide_figure():
    import matplotlib.figure as mfigure

    from stabtools.report.context import report_figure

    wide = mfigure.Figure(figsize=(12.0, 3.0))  # wider than the page: shown scaled, enlarged on click
    wide.add_subplot(1, 1, 1).plot([0, 1], [0, 1])
    return report_figure(wide, "wide", "A wide figure.")


@pytest.fixture(scope="module")
def small_report(tmp_path_factory) -> Path:
    from stabtools.linear.systems import string_transfer_function
    from stabtools.linear.transfer import peak_gain
    from stabtools.plotting.systems import bode_plot
    from stabtools.report import Report, Section, Table, Text, write_report
    from stabtools.report.build import _section_errata
    from stabtools.report.context import report_figure

    beta = (0.05, 0.10, -0.125)  # the paper's OVRV ACC (Table 1)
    bode = report_figure(bode_plot({"ACC": string_transfer_function(*beta)}, peaks={"ACC": peak_gain(*beta)}),
                         "bode", "Bode diagram of the paper's ACC.")
    blocks = (Text("A paragraph with a Markdown table:\n\n| a | b |\n| --- | ---: |\n| 1 | 2 |\n"),
              Table("t", ("x", "y"), ((1.0, 2.0),), "A table."), bode, _wide_figure())
    report = Report("browser check", (Section("Figures", blocks), _section_errata(SimpleNamespace(summary={}))))
    out = write_report(report, tmp_path_factory.mktemp("browser") / "small", formats=("html",))
    return out / "report.html"


@pytest.fixture(scope="module")
def zoom_report(tmp_path_factory) -> Path:
    # One figure, shorter than the window: headless screenshots of a page scrolled to its target come out
    # blank, so the page must not need to scroll for the screenshot check.
    from stabtools.report import Report, Section, write_report

    report = Report("zoom check", (Section("Figure", (_wide_figure(),)),))
    out = write_report(report, tmp_path_factory.mktemp("browser") / "zoom", formats=("html",))
    return out / "report.html"


def test_small_report_renders_tables_and_loads_every_image(small_report, tmp_path):
    found = _probe(tmp_path, small_report)
    assert found["images"] == 2 and found["broken"] == []
    assert "Paper errata" in found["text"] and "Figure 1" in found["text"]
    _assert_no_raw_markdown(found["text"])
    assert found["fixed"] == [], "no figure is enlarged before a click"
    shot = _screenshot(tmp_path, small_report)
    assert shot.std() > 0.01, "the screenshot is blank"


def test_reduced_paper_report_renders_tables_and_loads_every_image(reduced_report, tmp_path):
    # The report this code generates (the shared session build at size="reduced"): Bode, Nyquist, region,
    # speed-coloured space-time and the other figures, the errata tables, every comparison table.
    from stabtools.report import write_report

    page = write_report(reduced_report, tmp_path / "reduced", formats=("html",)) / "report.html"
    found = _probe(tmp_path, page)
    names = [f.name for f in reduced_report.figures()]
    assert {"bode", "nyquist"} <= set(names) and any(n.startswith("spacetime-") for n in names)
    assert found["images"] == len(names) and found["broken"] == []
    _assert_no_raw_markdown(found["text"])


@pytest.mark.skipif(not COMMITTED.is_file(), reason="reports/paper/report.html is not in this checkout")
def test_committed_paper_report_renders_tables_and_loads_every_image(tmp_path):
    found = _probe(tmp_path, COMMITTED)
    n_img = COMMITTED.read_text(encoding="utf-8").count("<img ")
    assert n_img > 0 and found["images"] == n_img and found["broken"] == []
    _assert_no_raw_markdown(found["text"])


def test_click_to_enlarge_shows_the_figure_fixed_over_a_dark_backdrop(zoom_report, tmp_path):
    found = _probe(tmp_path, zoom_report, "#zoom-wide")
    assert [f[0] for f in found["fixed"]] == ["A wide figure."]
    alt, natural_w, natural_h, shown_w, shown_h = found["fixed"][0]
    # 12 × 3 in at 150 dpi (tight box): about 1800 px wide, more than the 1280 px window; the lightbox
    # shows it at the window's width bound (98vw) instead of the page column's 60rem.
    assert natural_w > WINDOW[0] and shown_w == pytest.approx(0.98 * WINDOW[0], abs=2)
    assert shown_h == pytest.approx(shown_w * natural_h / natural_w, abs=2)
    normal = _screenshot(tmp_path, zoom_report, name="normal.png")
    zoomed = _screenshot(tmp_path, zoom_report, "#zoom-wide", name="zoomed.png")
    corner = (slice(0, 40), slice(0, 40))
    assert normal[corner].mean() > 0.9 and zoomed[corner].mean() < 0.3  # white page vs the backdrop
    # the enlarged figure is drawn in the middle of the window, on top of the backdrop
    middle = zoomed[WINDOW[1] // 2 - 20:WINDOW[1] // 2 + 20, WINDOW[0] // 2 - 200:WINDOW[0] // 2 + 200]
    assert middle.mean() > 0.7
