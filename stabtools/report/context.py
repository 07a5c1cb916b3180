"""The state shared by the report's sections: :class:`ReportContext` (spec, collected numbers, comparison rows,
timings) and the figure helper every section uses.

Owns nothing that computes; sections (``stabtools.report.build`` for the analytic ones,
``stabtools.report.simsections`` for the simulated ones) import it, so neither imports the other.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field

from stabtools.linear.ring import analyze_ring
from stabtools.report.blocks import Comparison, ComparisonRow, Figure
from stabtools.report.spec import Scenario

__all__ = ["FIGURE_DPI", "ReportContext", "UNSTATED", "report_figure"]


#: Why our numbers can differ from the paper's wherever a simulation is involved.
UNSTATED = ("the paper does not state its perturbation, horizon, integrator or dt; ours are listed under "
            "'Assumptions' and every simulated number depends on them")


@dataclass
class ReportContext:
    """Mutable state of one build: the spec, the unattacked ring, collected numbers and timings.

    Parameters
    ----------
    spec : Scenario
        The report's validated spec (:func:`~stabtools.report.spec.load_spec`).
    quiet : bool, default True
        Suppress progress lines.
    summary : dict
        Numbers collected for ``summary.json``, one key per section (filled by the sections).
    comparisons : list of (str, ComparisonRow)
        Every paper-vs-ours row with the section it came from (filled by :meth:`compare`).
    timings : dict
        Wall-clock seconds per section [s].
    files : dict of str to str
        Extra files of the report's data folder (``data/<name>``), name to text (e.g. a sweep's tidy table).

    Examples
    --------
    >>> from stabtools.report.spec import load_spec
    >>> ctx = ReportContext(load_spec(check=False))
    >>> ctx.speed(12.5)
    12.5
    """

    spec: Scenario
    quiet: bool = True
    summary: dict = field(default_factory=dict)
    comparisons: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)
    files: dict = field(default_factory=dict)
    _ring_speed: float | None = field(default=None, init=False, repr=False)

    @property
    def ring_speed(self) -> float:
        """Equilibrium speed [m/s] of the spec's unattacked ring (the default operating speed)."""
        if self._ring_speed is None:
            self._ring_speed = float(analyze_ring(self.spec.ring_at()).speed)
        return self._ring_speed

    def speed(self, value) -> float:
        """A spec speed field as a number: ``"ring"`` means :attr:`ring_speed`.

        Parameters
        ----------
        value : float or "ring"
            The field's value, a speed [m/s] or ``"ring"``.

        Returns
        -------
        float
            The speed [m/s].
        """
        return self.ring_speed if value == "ring" else float(value)

    def compare(self, section: str, rows: list[ComparisonRow]) -> Comparison:
        """Record paper-vs-ours rows of one section and return them as a report block.

        Parameters
        ----------
        section : str
            The section's name (the comparison block's caption and the key of the collected rows).
        rows : list of ComparisonRow
            The rows; also appended to :attr:`comparisons` for the report's closing comparison table.

        Returns
        -------
        Comparison
            Named ``paper-vs-ours-<slug of section>``.
        """
        self.comparisons.extend((section, r) for r in rows)
        return Comparison(f"paper-vs-ours-{_slug(section)}", tuple(rows), f"Paper vs ours: {section}")


def _slug(text: str) -> str:
    out = "".join(c if c.isalnum() else "-" for c in text.lower())
    while "--" in out:
        out = out.replace("--", "-")
    return out.strip("-")


#: Resolution of every report figure [dots per inch] (≥ 150 so labels stay readable when enlarged).
FIGURE_DPI = 150


def report_figure(fig, name: str, caption: str, *, dpi: int = FIGURE_DPI, tight: bool = True) -> Figure:
    """A report :class:`Figure` (PNG at ``dpi``) from a matplotlib figure, which is cleared afterwards.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The drawn figure; saved with a tight bounding box, then cleared and, if pyplot made it, closed (its
        memory is released).
    name : str
        The figure's name: its file is ``figures/<name>.png`` and its HTML anchor ``figure-<name>``.
    caption : str
        Caption, also used as the image's alt text.
    dpi : int, default FIGURE_DPI (150)
        Resolution [dots per inch].
    tight : bool, default True
        Crop to the drawn content (see :meth:`Figure.from_matplotlib`); ``False`` saves a fixed-layout figure
        (:func:`~stabtools.plotting.simulation.space_time_grid_plot`) as laid out, drawing it once.

    Returns
    -------
    Figure
        The report block holding the PNG bytes.

    Raises
    ------
    ValueError
        If ``dpi`` is below 150 (the report's readability floor).
    """
    if dpi < FIGURE_DPI:
        raise ValueError(f"dpi: report figures need at least {FIGURE_DPI} dpi, got {dpi}")
    out = Figure.from_matplotlib(fig, name, caption, alt=caption, dpi=dpi, tight=tight)
    fig.clf()
    pyplot = sys.modules.get("matplotlib.pyplot")
    if pyplot is not None:  # a pyplot figure (python-control's plots): release it from pyplot's registry
        pyplot.close(fig)
    return out


def _is_paper_ovrv(model) -> bool:
    return model.name.split("+")[0] == "ovrv"
