"""What the figures of every quantity share: a figure of the one style, saving a PNG
atomically, log axes with plain labels, stacked aspect-locked panels, a pile's first
recording, curves against S, and the placeholder PNG of a figure that cannot be drawn.

The figures themselves are drawn by the quantity modules (:mod:`.quantities`), each
``fig_<label>(data, path, dpi)`` one file from an :class:`.extract.Data`. Axes are in
the paper's units (lengths in lambda, base pressure in M g / (2 x_max), stresses scaled
as s_ij = sigma_ij / (rho g z)); titles say what was averaged, over how many piles, and
which campaign (scale) it came from. A figure that its data cannot give raises
:class:`.extract.Unavailable`; :func:`taichipile.figures.make_figures` reports it.
Matplotlib (Agg, ``Figure`` objects, never pyplot) is imported here and in the quantity
modules only.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .. import analysis as an
from ..render import style
from ..render.scenes import draw_curves, frame_pile, grains_by_size
from . import extract as ex
from .extract import Data, Unavailable


def wrap_text(text: str, width: int) -> str:
    """``text`` wrapped to ``width`` characters, line by line."""
    return "\n".join(textwrap.fill(line, width) for line in text.split("\n"))


def _save(fig: Figure, path: Path, dpi: float) -> Path:
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        fig.savefig(tmp, format="png", dpi=dpi)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def plain_log(ax, which: str = "both") -> None:
    """Log axes with plain tick labels (1, 2, 5 per decade: 0.01 0.02 0.05 0.1 ...), no
    minor labels (the rule of every figure)."""
    from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter

    axes = {"x": [ax.xaxis], "y": [ax.yaxis], "both": [ax.xaxis, ax.yaxis]}[which]
    for a in axes:
        a.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        a.set_major_formatter(FormatStrFormatter("%g"))
        a.set_minor_formatter(NullFormatter())


def piles_text(points) -> str:
    counts = sorted({p.n_piles for p in points})
    if len(counts) == 1:
        return f"{counts[0]} piles per point"
    return f"{counts[0]}-{counts[-1]} piles per point"


def pile_of(data: Data, point: ex.Point):
    """The first recording of a point (lowest seed), loaded."""
    import taichipile as tp
    from taichipile.ensemble.index import Index

    names = point.summary.per_pile("name")
    seeds = point.summary.per_pile("seed")
    k = int(np.argmin(seeds))
    name = str(names[k])
    rel = f"piles/{name}.h5"
    try:
        rel = Index.load(data.root).tasks[name].recording
    except Exception:
        pass
    path = data.root / rel
    if not path.exists():
        raise Unavailable(f"the recording {path} of {point.label()} is missing")
    return tp.load(path), int(seeds[k])


# --------------------------------------------------------------------------- sandpiles
def draw_grains(ax, p) -> None:
    grains_by_size(ax, p)
    frame_pile(ax, p, pad=0.02, long_labels=False)


def panel_aspect(height: float, width: float) -> float:
    """Height/width of an aspect-locked panel, within [0.12, 0.7]."""
    return float(np.clip(height / max(width, 1e-9), 0.12, 0.7))


def stacked_panels(width: float, aspects: list[float], extra: float = 0.75) -> tuple[Figure, list]:
    """A figure of aspect-locked panels stacked vertically, each as tall as its aspect
    needs (plus ``extra`` inches for its title and axis labels)."""
    inner = 0.82 * width
    heights = [inner * a + extra for a in aspects]
    fig = style.figure(width, sum(heights) + 0.5)
    axes = fig.subplots(len(aspects), 1, gridspec_kw={"height_ratios": heights})
    return fig, list(np.atleast_1d(axes))


def pile_aspect(p) -> float:
    w = float((p.x[:, 0] + p.radius).max() - (p.x[:, 0] - p.radius).min())
    return panel_aspect(float((p.x[:, 1] + p.radius).max()) + 1, w)


def curves_against_s(ax, curves: an.Curves, ylabel: str) -> None:
    draw_curves(ax, curves, ylabel, cmap="viridis")
    ax.set_xlim(-1.3, 1.3)
    ax.grid(alpha=0.3)


def placeholder(path: Path, name: str, why: str, label: str, dpi: float) -> Path:
    """A PNG saying that figure ``name`` could not be drawn, and why."""
    fig = style.figure(6.4, 2.4)
    ax = fig.add_subplot()
    ax.axis("off")
    ax.text(
        0.5,
        0.5,
        wrap_text(f"fig. {name} could not be drawn from campaign {label}:\n{why}", 80),
        ha="center",
        va="center",
        fontsize=9,
        color="darkred",
        transform=ax.transAxes,
    )
    return _save(fig, path, dpi)
