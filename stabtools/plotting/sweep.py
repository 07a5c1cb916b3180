"""Figures of a parameter sweep: heat maps of sweep-table columns over two swept fields.

The functions only consume the tidy rows of :class:`stabtools.studies.sweep.SweepResult` (one dict per scenario);
they take ``ax=None`` and return the Figure, never ``show()``.  New figures are plain
:class:`matplotlib.figure.Figure` objects (no pyplot).

May import: numpy, matplotlib (no other stabtools module: the rows are plain dicts).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure

__all__ = ["sweep_grid", "sweep_heatmap_plot"]


def _value(v) -> float:
    if v is None or isinstance(v, str):
        return float("nan")
    return float(v)


def sweep_grid(rows: Sequence[Mapping], x: str, y: str | None, column: str):
    """A sweep column as a matrix over two swept fields; other swept fields reduced by their largest value.

    Parameters
    ----------
    rows : sequence of mapping
        Sweep-table rows (:attr:`stabtools.studies.sweep.SweepResult.rows`).
    x : str
        Field of the columns.
    y : str or None
        Field of the rows (None: one row).
    column : str
        The shown column (``"max_real_eig"``, ``"p_r_ttc4"`` …); ``None`` cells count as missing.

    Returns
    -------
    (list, list, numpy.ndarray)
        The sorted distinct ``x`` values, the ``y`` values (``[None]`` without ``y``) and the
        ``(len(y), len(x))`` matrix: per cell the largest finite value over the scenarios in it (NaN when none).

    Raises
    ------
    KeyError
        A row without ``x``, ``y`` or ``column``.
    """
    xs = sorted({r[x] for r in rows}, key=_sort_key)
    ys = [None] if y is None else sorted({r[y] for r in rows}, key=_sort_key)
    z = np.full((len(ys), len(xs)), np.nan)
    ix = {v: i for i, v in enumerate(xs)}
    iy = {v: i for i, v in enumerate(ys)}
    for r in rows:
        val = _value(r[column])
        if not np.isfinite(val):
            continue
        i, j = iy[None if y is None else r[y]], ix[r[x]]
        z[i, j] = val if not np.isfinite(z[i, j]) else max(z[i, j], val)
    return xs, ys, z


def _sort_key(v):
    return (0, float(v), "") if isinstance(v, int | float) and not isinstance(v, bool) else (1, 0.0, str(v))


def _label(v) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def sweep_heatmap_plot(rows: Sequence[Mapping], x: str, y: str | None, panels: Sequence[tuple[str, str]], *,
                       ax=None, diverging: Sequence[bool] | None = None, title: str | None = None,
                       mark: str | None = None) -> Figure:
    """Heat maps of sweep columns over ``x`` × ``y``, one panel per column, each cell annotated.

    Parameters
    ----------
    rows : sequence of mapping
        Sweep-table rows.
    x, y : str
        Swept fields of the columns and rows (``y`` None: one row).
    panels : sequence of (str, str)
        ``(column, colour-bar label with unit)`` per panel, e.g. ``("max_real_eig", "max Re λ [1/s]")``.
    ax : Axes or sequence of Axes, optional
        One per panel; default a new figure.
    diverging : sequence of bool, optional
        Per panel: a red/blue scale centred on 0 (for a signed quantity such as max Re λ); default: only
        ``max_real_eig``.
    title : str, optional
        Figure title.
    mark : str, optional
        A boolean column (e.g. ``"collided"``): cells where any scenario has it true get a "×" after the value.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ValueError
        ``ax`` does not hold one Axes per panel.
    """
    n = len(panels)
    if ax is None:
        fig = Figure(figsize=(4.2 * n, 3.4))
        axes = list(fig.subplots(1, n, squeeze=False)[0])
    else:
        axes = list(ax) if isinstance(ax, list | tuple) else [ax]
        if len(axes) != n:
            raise ValueError(f"ax must hold {n} Axes for {n} panel(s); got {len(axes)}")
        fig = axes[0].figure
    signed = list(diverging) if diverging is not None else [c == "max_real_eig" for c, _ in panels]
    marked = None
    if mark is not None:
        marked = sweep_grid([{**r, "_m": 1.0 if r.get(mark) else 0.0} for r in rows], x, y, "_m")[2] > 0
    for a, (column, label), div in zip(axes, panels, signed, strict=True):
        xs, ys, z = sweep_grid(rows, x, y, column)
        finite = z[np.isfinite(z)]
        kw = {"cmap": "viridis"}
        if div and finite.size:
            lim = float(np.max(np.abs(finite))) or 1.0
            kw = {"cmap": "RdBu_r", "norm": TwoSlopeNorm(0.0, -lim, lim)}
        im = a.imshow(np.ma.masked_invalid(z), origin="lower", aspect="auto", **kw)
        for i in range(z.shape[0]):
            for j in range(z.shape[1]):
                cell = "—" if not np.isfinite(z[i, j]) else f"{z[i, j]:.3g}"
                if marked is not None and marked[i, j]:
                    cell += " ×"
                a.text(j, i, cell, ha="center", va="center", fontsize=7, color="black")
        a.set_xticks(range(len(xs)), [_label(v) for v in xs], fontsize=7)
        a.set_yticks(range(len(ys)), ["" if v is None else _label(v) for v in ys], fontsize=7)
        a.set_xlabel(x)
        if y is not None:
            a.set_ylabel(y)
        fig.colorbar(im, ax=a, label=label)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig
