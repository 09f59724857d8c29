"""The floor-row artefact: the base-pressure dip for each size order (which grain sits on
the axis) and each cell layout (a cell centred on the axis, or a cell edge there), in the
three readings (footprint, size-matched, cell sum); numbers from
:mod:`taichipile.analysis.artefact`.

Reads the campaign's recordings (per-pile dips; the summary keeps only their moments).
The point tested is the (mu, N) with the most size orders (the largest N, then the
larger mu, on a tie). Figure ``floor_artefact``; rows ``base-pressure dip (floor-row
artefact, ...)`` one per size order and layout.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np

from ...analysis import artefact as af
from ...analysis.basepressure import LAYOUTS
from ...pile import Pile
from ...render import style
from ..extract import DIP_THRESHOLD, Data, Unavailable
from ..plots import _save as save
from ..rows import Row, fmt
from ._piles import piles

NAME = "artefact"
ORDER = ("alternate", "alternate-large", "random", "small", "large")  # paper's first
LAYOUT_TEXT = {"centred": "cell centred on the axis", "edge": "cell edge at x = 0"}
TICK = {  # short: four size orders side by side in a third of the figure
    "alternate": "alternate\nsmall first",
    "alternate-large": "alternate\nlarge first",
    "random": "random\nsmall first",
}
#: the two alternating orders pooled: a first grain small or large with equal odds
POOLED = "either first"


def _key(p: Pile) -> tuple[float, int]:
    return float(p.params.model.mu), int(p.n)


def variants(data: Data) -> tuple[tuple[float, int], dict[str, list[Pile]]]:
    """((mu, N), size order -> its piles) at the point with the most size orders (only
    piles that differ in nothing but the size order and the seed)."""
    if "artefact_variants" in data.cache:
        return data.cache["artefact_variants"]
    groups: dict[tuple, dict[str, list[Pile]]] = defaultdict(lambda: defaultdict(list))
    for p in piles(data):
        flat = p.params.flat()
        rest = tuple(
            sorted((k, str(v)) for k, v in flat.items() if k not in ("seed", "size_order"))
        )
        groups[rest][flat["size_order"]].append(p)
    best = max(
        groups.values(),
        key=lambda g: (len(g), *_key(next(iter(g.values()))[0])[::-1], sum(map(len, g.values()))),
    )
    ordered = {o: best[o] for o in ORDER if len(best.get(o, ())) >= 2}
    if not ordered:
        raise Unavailable("no size order has two piles at one point: no dip with an error bar")
    if "alternate" in ordered and "alternate-large" in ordered:
        ordered[POOLED] = ordered["alternate"] + ordered["alternate-large"]
    out = (_key(next(iter(ordered.values()))[0]), ordered)
    data.cache["artefact_variants"] = out
    return out


def table(data: Data) -> list[af.ArtefactDip]:
    if "artefact_table" not in data.cache:
        data.cache["artefact_table"] = af.floor_row_artefact(variants(data)[1])
    return data.cache["artefact_table"]


def _seen(d) -> str:
    if not np.isfinite(d.significance):
        return "no error bar"
    return f"{'dip' if d.seen(DIP_THRESHOLD) else 'no dip'} ({d.significance:+.1f}\u03c3)"


def rows(data: Data) -> list[Row]:
    (mu, n), _ = variants(data)
    by = {(r.variant, r.layout, r.reading): r for r in table(data)}
    out = []
    for (variant, layout, reading), r in by.items():
        if reading != "footprint":
            continue
        others = "; ".join(
            f"{rd}: {fmt(by[variant, layout, rd].dip.depth, by[variant, layout, rd].dip.err)} "
            f"({_seen(by[variant, layout, rd].dip)})"
            for rd in af.READINGS
            if rd != "footprint"
        )
        out.append(
            Row(
                label=f"base-pressure dip (floor-row artefact, {variant}, {layout})",
                paper="a dip above N_c(mu) (fig. Nc; its base pressures are at N = 4000)",
                measured=f"{fmt(r.dip.depth, r.dip.err)} M g/(2 x_max); {others}",
                source=f"\u03bc = {mu:g}, N = {n}, {r.n_piles} piles, {LAYOUT_TEXT[layout]}",
                verdict=_seen(r.dip),
                value=r.dip.depth,
                err=r.dip.err,
            )
        )
    return out


def discussion(data: Data) -> list[str]:
    (mu, n), groups = variants(data)
    rs = [r for r in table(data) if r.reading == "footprint"]
    seen = {(r.variant, r.layout): r.seen(DIP_THRESHOLD) for r in rs}
    verdicts = set(seen.values())
    listing = ", ".join(f"{v} / {lay}: {'dip' if s else 'no dip'}" for (v, lay), s in seen.items())
    text = (
        f"**Floor-row artefact** (\u03bc = {mu:g}, N = {n}; {', '.join(groups)}). The footprint "
        f"dip reads {listing}. "
    )
    if len(verdicts) > 1:
        text += (
            "The verdict changes with the first grain or the cell layout, so a footprint "
            "dip read in one layout is a property of the floor row (which grain sits in "
            "the centre cell), not of the pile."
        )
    pooled = [r for r in rs if r.variant == POOLED]
    if pooled:
        text += " With the first grain small or large at equal odds (the two alternating "
        text += "orders pooled), the dip reads " + ", ".join(
            f"{fmt(r.dip.depth, r.dip.err)} ({_seen(r.dip)}) with the {LAYOUT_TEXT[r.layout]}"
            for r in pooled
        )
        text += "."
    else:
        text += "The verdict is the same in every layout: the floor row does not make it."
    return [text]


def draw(data: Data, path: Path, dpi: float) -> Path:
    (mu, n), groups = variants(data)
    by = {(r.variant, r.layout, r.reading): r for r in table(data)}
    names = list(groups)
    fig = style.figure(11.0, 3.8, dpi)
    axes = fig.subplots(1, len(af.READINGS), sharey=False)
    marks = {"centred": ("o", -0.12), "edge": ("s", 0.12)}
    for ax, reading in zip(axes, af.READINGS):
        for layout in LAYOUTS:
            m, dx = marks[layout]
            d = [by[v, layout, reading].dip for v in names]
            ax.errorbar(
                np.arange(len(names)) + dx,
                [q.depth for q in d],
                [q.err for q in d],
                fmt=m,
                capsize=3,
                label=LAYOUT_TEXT[layout],
            )
        ax.axhline(0, color="0.5", lw=0.8)
        ax.set_xticks(range(len(names)), [TICK.get(v, v.replace(" ", "\n")) for v in names])
        ax.tick_params(axis="x", labelsize=style.TICK_SIZE - 1)
        ax.set_xlim(-0.5, len(names) - 0.5)
        ax.set_ylabel("dip depth [M g / (2 x_max)]")
        style.title(ax, f"{reading} reading")
    axes[0].legend(fontsize=style.LEGEND_SIZE)
    style.suptitle(
        fig,
        f"Base-pressure dip by first grain and cell layout (\u03bc = {mu:g}, N = {n}; "
        "mean \u00b1 s.e. over piles)",
    )
    return save(fig, path, dpi)


FIGURES = {"floor_artefact": draw}
