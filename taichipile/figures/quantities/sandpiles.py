"""The piles themselves: one pile drawn at each of three mu, and the campaign's sizes and
seeds against the paper's.

Reads the largest N at the mu nearest 0.01, 0.1 and 1 (its lowest-seed recording) and
the pile counts of the standard points. Figure ``sandpiles``; no rows; the discussion's
first paragraph (sizes and seeds).
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.lines import Line2D

from ... import paper
from ...render import style
from ..extract import Data
from ..plots import _save, draw_grains, pile_aspect, pile_of, stacked_panels
from ..rows import Row, paragraphs

NAME = "sandpiles"


def rows(data: Data) -> list[Row]:
    return []


def _d_sizes(data: Data) -> list[str]:
    ns = sorted({n for _, n in data.standard})
    counts = sorted({p.n_piles for p in data.standard.values()})
    if not counts:
        return ["The campaign has no standard points."]
    realizations = sorted(paper.STRESS_ENSEMBLES.values())
    return [
        f"Sizes: the campaign's piles have N = {', '.join(map(str, ns))}; the paper's are up to "
        f"N = {paper.BASE_PRESSURE_N} ({paper.PADE_N} for tan phi against mu). Seeds: "
        + (f"{counts[0]}" if counts[0] == counts[-1] else f"{counts[0]}-{counts[-1]}")
        + f" piles per point here, {realizations[0]}-{realizations[-1]} in the paper; error "
        "bars shrink like 1/sqrt(piles), and with a handful of piles the error bars "
        "themselves are uncertain."
    ]


def discussion(data: Data) -> list[str]:
    return paragraphs(data, _d_sizes)


def fig_sandpiles(data: Data, path: Path, dpi: float) -> Path:
    mus = data.three_mus()
    loaded = []
    for mu in mus:
        pt = data.largest(mu)
        loaded.append((mu, pt, *pile_of(data, pt)))
    fig, axes = stacked_panels(9, [pile_aspect(p) for _, _, p, _ in loaded])
    for ax, (mu, pt, pile, seed) in zip(axes, loaded):
        draw_grains(ax, pile)
        s = pt.summary
        style.title(
            ax,
            f"\u03bc = {mu:g}, N = {pile.n}: one pile (seed {seed}) of the {pt.n_piles} at this "
            f"point; ensemble tan \u03c6 = {s.mean('tan_phi'):.3g} \u00b1 {s.sem('tan_phi'):.2g}",
        )
    axes[0].legend(
        handles=[
            Line2D([], [], ls="", marker="o", color=(0.85, 0.7, 0.44), label="small (\u03bb)"),
            Line2D([], [], ls="", marker="o", color=(0.55, 0.35, 0.17), label="large (1.4\u03bb)"),
        ],
        loc="upper right",
        fontsize=style.LEGEND_SIZE,
    )
    style.suptitle(fig, f"sandpiles (fig. sandpiles) - campaign {data.label}")
    return _save(fig, path, dpi)


FIGURES = {"sandpiles": fig_sandpiles}
