"""Force chains: one pile drawn with its strong contacts, at the mu and N nearest the
paper's (fig. forcechains: N = 600, mu = 0.35).

Reads one recording (lowest seed) of that point. Figure ``forcechains``; no rows yet.
"""

from __future__ import annotations

import math
from pathlib import Path

from ... import paper
from ...render import style
from ..extract import Data
from ..plots import _save, pile_aspect, pile_of
from ..rows import Row

NAME = "forcechains"


def rows(data: Data) -> list[Row]:
    return []


def discussion(data: Data) -> list[str]:
    return []


def fig_forcechains(data: Data, path: Path, dpi: float) -> Path:
    from ...render.scenes import draw_chains

    mu = data.nearest_mu(paper.FORCECHAINS_MU)
    n = min(data.sizes(mu), key=lambda k: (abs(math.log(k / paper.FORCECHAINS_N)), -k))
    pt = data.standard[(mu, n)]
    pile, seed = pile_of(data, pt)
    fig = style.figure(9, 0.82 * 9 * pile_aspect(pile) + 1.6)
    draw_chains(fig, [pile])
    style.suptitle(
        fig,
        f"force chains (fig. forcechains; paper: N = {paper.FORCECHAINS_N}, \u03bc = "
        f"{paper.FORCECHAINS_MU:g}): one pile, seed {seed}, of the {pt.n_piles} at "
        f"\u03bc = {mu:g}, N = {n} - campaign {data.label}",
    )
    return _save(fig, path, dpi)


FIGURES = {"forcechains": fig_forcechains}
