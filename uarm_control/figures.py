"""Figure layout without a layout engine: each figure kind places its axes with margins in inches.

Measured (docs/performance.md): ``tight_layout`` took about 40 % of a figure's time, since it draws
every text once to measure it and ``savefig`` then draws the figure again. The figures here have
known contents (their labels, legends and titles are ours), so their margins are fixed per kind and
given in inches, which keeps them right at any figure size; :func:`text_width` estimates a label's
width where the margin must hold labels of varying length (feature names).
"""
from __future__ import annotations

from collections.abc import Iterable
from typing import Any

__all__ = ["fixed_margins", "text_width"]

#: Average glyph width of matplotlib's default font (DejaVu Sans), in ems (font sizes): measured with
#: ``Text.get_window_extent`` on labels of lowercase words, digits, brackets and underscores (feature
#: and parameter names) at 6–10 pt, 0.43–0.65 em; above the largest, so a label is never clipped.
#: (Capitals reach 0.8–1.0 em: not for them.)
GLYPH_EM = 0.66


def text_width(texts: Iterable[str], fontsize: float) -> float:
    """Width (inches) of the longest of ``texts`` at ``fontsize`` points (an upper estimate)."""
    longest = max((len(t) for t in texts), default=0)
    return longest * GLYPH_EM * fontsize / 72.0


def fixed_margins(figure: Any, *, left: float, right: float, bottom: float, top: float,
                  wspace: float = 0.0, hspace: float = 0.0) -> None:
    """Place ``figure``'s grid of subplots: ``left``, ``right``, ``bottom``, ``top`` from the figure's
    edges to the grid, ``wspace`` and ``hspace`` between neighbouring axes, all in inches.

    Raises
    ------
    ValueError
        The figure has no subplot grid, or the margins leave its axes no room.
    """
    spec = next((axis.get_subplotspec() for axis in figure.axes if axis.get_subplotspec() is not None), None)
    if spec is None:
        raise ValueError("the figure has no subplot grid to place")
    rows, columns = spec.get_gridspec().get_geometry()
    width, height = figure.get_size_inches()
    axis_width = (width - left - right - (columns - 1) * wspace) / columns
    axis_height = (height - bottom - top - (rows - 1) * hspace) / rows
    if axis_width <= 0.0 or axis_height <= 0.0:
        raise ValueError(f"margins of {left + right:g} x {bottom + top:g} in leave no room for {rows} x {columns} "
                         f"axes in a {width:g} x {height:g} in figure")
    figure.subplots_adjust(left=left / width, right=1.0 - right / width, bottom=bottom / height,
                           top=1.0 - top / height, wspace=wspace / axis_width, hspace=hspace / axis_height)
