"""The one plotting style of taichipile: sizes, colours, titles, legends, the Y norm.

Used by the scenes (:mod:`taichipile.render.scenes`), the paper's figures (the quantity
modules of :mod:`taichipile.figures.quantities`, with :mod:`taichipile.figures.plots`) and
the theory plots (:mod:`taichipile.theory.plots`).
Everything draws on ``matplotlib.figure.Figure`` objects (no pyplot, no backend switch).
Titles are short and at least as large as the tick labels; detail goes in captions.

>>> y_norm(0.7).vcenter, y_norm(0.7).vmax > 1
(1.0, True)
"""

from __future__ import annotations

import functools
import sys
import textwrap

from matplotlib import colormaps
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure


def display_in_notebooks() -> None:
    """Let IPython show a ``Figure`` as a PNG where nothing has told it how yet.

    A Figure made without pyplot shows only as ``<Figure size ...>`` in a fresh kernel:
    IPython learns to draw figures when pyplot's inline backend starts. This registers
    the same PNG formatter then, never over one already there (pyplot's, or the user's
    ``%config InlineBackend.figure_formats``), and never selects a backend. Outside
    IPython it does nothing (and imports nothing)."""
    if "IPython" not in sys.modules:
        return
    from IPython import get_ipython

    shell = get_ipython()
    formatters = getattr(getattr(shell, "display_formatter", None), "formatters", None)
    if not formatters or "image/png" not in formatters:
        return
    for formatter in formatters.values():
        try:
            formatter.lookup_by_type(Figure)
            return  # figures already have a display
        except KeyError:
            pass
    from IPython.core.pylabtools import print_figure

    png = functools.partial(print_figure, fmt="png", base64=True, bbox_inches="tight")
    formatters["image/png"].for_type(Figure, png)


TICK_SIZE = 8
LABEL_SIZE = 9
TITLE_SIZE = 9  # never smaller than the tick labels
LEGEND_SIZE = 8
NOTE_SIZE = 8
SEQUENCE_MAP = "viridis"
SEQUENCE_END = 0.8  # viridis past ~0.8 is yellow, with little contrast on white
Y_MAP = "coolwarm"  # diverging: blue stable (Y < 1), white at Y = 1, red unstable

RC = {
    "font.size": LABEL_SIZE,
    "axes.labelsize": LABEL_SIZE,
    "axes.titlesize": TITLE_SIZE,
    "xtick.labelsize": TICK_SIZE,
    "ytick.labelsize": TICK_SIZE,
    "legend.fontsize": LEGEND_SIZE,
    "figure.titlesize": TITLE_SIZE + 1,
}


def figure(w: float, h: float, dpi: float | None = None) -> Figure:
    """A constrained-layout figure of ``w`` x ``h`` inches."""
    return Figure(figsize=(w, h), dpi=dpi, layout="constrained")


def width_inches(fig) -> float:
    """Width of a Figure or SubFigure in inches."""
    root = getattr(fig, "figure", None) or fig
    return float(fig.bbox.width / root.dpi)


def wrap(text: str, width_inches: float, size: float = TITLE_SIZE) -> str:
    """Wrap ``text`` to a width in inches (about 0.55 em per character)."""
    width = max(20, int(width_inches * 72 / (0.55 * size)))
    return "\n".join(textwrap.fill(line, width) for line in text.split("\n"))


def title(ax, text: str) -> None:
    """An axes title wrapped to the axes' width."""
    width = width_inches(ax.figure) * ax.get_position().width
    ax.set_title(wrap(text, max(width, 2.5)), fontsize=TITLE_SIZE)


def suptitle(fig: Figure, text: str) -> None:
    fig.suptitle(wrap(text, width_inches(fig), TITLE_SIZE + 1), fontsize=TITLE_SIZE + 1)


def sequence_colours(k: int) -> list[tuple[float, float, float, float]]:
    """``k`` colours for an ordered series (mu, N, z), dark to light, all readable."""
    cmap = colormaps[SEQUENCE_MAP]
    return [cmap(SEQUENCE_END * i / max(k - 1, 1)) for i in range(k)]


def sequence_colour(fraction: float, name: str = SEQUENCE_MAP):
    """One colour at ``fraction`` (0..1) of a sequence map, kept off its faint end."""
    return colormaps[name](SEQUENCE_END * min(max(fraction, 0.0), 1.0))


def y_norm(y_max: float) -> TwoSlopeNorm:
    """Colour norm for the stability ratio Y: 0 to max, centred at Y = 1 (the paper's
    stability limit), so that 1 < Y < 1.3 reads as unstable, not as stable."""
    return TwoSlopeNorm(vmin=0.0, vcenter=1.0, vmax=max(float(y_max), 1.05))
