"""Why tan(phi) changes with the floor friction mu_f: the floor measurements of
:mod:`taichipile.analysis.floorfriction` (mobilised friction, thrust, base, sliding, the
upper and lower flank slopes) at each mu_f of the campaign's mu_f study
(:func:`taichipile.figures.extract.muf_group`).

Reads the recordings of the study's points. Figure ``floor_friction`` (each measurement
against mu_f); rows ``floor friction mu_f: <measurement>`` with the change from the
smallest to the largest mu_f in error bars.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...analysis import floorfriction as ffa
from ...render import style
from ..extract import Data, muf_group
from ..plots import _save as save
from ..plots import plain_log
from ..rows import Row, fmt
from ._piles import point_piles

NAME = "muf_mechanism"
TEXT = {
    "tan_phi": "tan phi (triangle fit)",
    "tan_upper": "slope of the upper half of the flanks",
    "tan_lower": "slope of the lower half of the flanks",
    "mobilised": "mobilised floor friction |F_x|/(mu_f F_y)",
    "demand": "tangential demand on the floor |F_x|/F_y",
    "at_limit": "share of floor grains at the Coulomb limit",
    "outward": "floor's horizontal force sum F_x sign(x) / M g",
    "base_ratio": "x_max / (H / tan phi)",
    "floor_share": "share of grains on the floor",
    "sliding": "share of floor grains sliding between snapshots",
}


def measure(data: Data) -> tuple[float, int, ffa.FloorFriction]:
    if "floor_friction" not in data.cache:
        mu, n, group = muf_group(data)
        piles = [p for point in group.values() for p in point_piles(data, point)]
        data.cache["floor_friction"] = (mu, n, ffa.floor_friction(piles))
    return data.cache["floor_friction"]


def change(r: ffa.FloorFriction, name: str) -> tuple[float, float]:
    """(largest-mu_f value - smallest-mu_f value, its error)."""
    m, e = r.mean[name], r.err[name]
    return float(m[-1] - m[0]), float(np.hypot(e[-1], e[0]))


def _sigma(d: float, e: float) -> str:
    if not (np.isfinite(e) and e > 0):
        return "no error bar"
    k = d / e
    return f"{'**changes**' if abs(k) > 2 else 'no change'} ({k:+.1f}\u03c3)"


def rows(data: Data) -> list[Row]:
    mu, n, r = measure(data)
    out = []
    for name in ffa.FIELDS:
        d, e = change(r, name)
        values = ", ".join(
            f"\u03bc_f = {m:g}: {fmt(v, s)}" for m, v, s in zip(r.mu_f, r.mean[name], r.err[name])
        )
        out.append(
            Row(
                label=f"floor friction mu_f: {TEXT[name]}",
                paper="- (the paper varies mu_f for the dip only, fig. muf)",
                measured=values,
                source=f"\u03bc = {mu:g}, N = {n}, {', '.join(str(c) for c in r.count)} piles",
                verdict=_sigma(d, e),
                value=d,
                err=e,
            )
        )
    return out


def discussion(data: Data) -> list[str]:
    mu, n, r = measure(data)
    moved = [
        ffa.FIELDS[k]
        for k in range(len(ffa.FIELDS))
        if abs(np.divide(*change(r, ffa.FIELDS[k]))) > 2
    ]
    parts = ", ".join(TEXT[f] for f in moved) if moved else "none of the measurements"
    d_lo, e_lo = change(r, "tan_lower")
    d_up, e_up = change(r, "tan_upper")

    def listing(name: str, digits: int = 3) -> str:
        return ", ".join(f"{v:.{digits}f}" for v in r.mean[name])

    return [
        f"**Floor friction** (\u03bc = {mu:g}, N = {n}, \u03bc_f = "
        f"{', '.join(f'{m:g}' for m in r.mu_f)}). From the smallest to the largest \u03bc_f, "
        f"{parts} change by more than two error bars (tan phi by "
        f"{fmt(*change(r, 'tan_phi'))}: {listing('tan_phi')}). The upper half of the flanks "
        f"changes by {fmt(d_up, e_up)}, the lower half by {fmt(d_lo, e_lo)} (the change is "
        "not confined to the half next to the floor). The tangential force the pile asks "
        f"of its floor, |F_x|/F_y = {listing('demand')}, "
        f"{'does not change' if abs(np.divide(*change(r, 'demand'))) <= 2 else 'changes'} "
        f"with \u03bc_f; the friction in use is {listing('mobilised', 2)} of the limit, the "
        f"share of floor grains at their Coulomb limit is "
        f"{listing('at_limit')} and the share sliding between snapshots "
        f"{listing('sliding')}. A floor whose friction equals the grains' lets a few "
        "percent of its grains slip; where that share vanishes the angle stops depending "
        "on \u03bc_f."
    ]


def draw(data: Data, path: Path, dpi: float) -> Path:
    mu, n, r = measure(data)
    fig = style.figure(10.0, 6.2, dpi)
    axes = fig.subplots(2, 3).ravel()
    panels = (
        ("flank slopes", ("tan_phi", "tan_upper", "tan_lower")),
        ("floor friction in use", ("mobilised", "demand", "at_limit")),
        ("horizontal floor force", ("outward",)),
        ("reach of the base", ("base_ratio",)),
        ("floor grains", ("floor_share",)),
        ("floor grains sliding", ("sliding",)),
    )
    for ax, (title, names) in zip(axes, panels):
        for name in names:
            ax.errorbar(
                r.mu_f, r.mean[name], r.err[name], fmt="o-", ms=4, capsize=2, label=TEXT[name]
            )
        ax.set_xscale("log")
        plain_log(ax, "x")
        ax.set_xticks(r.mu_f, [f"{m:g}" for m in r.mu_f])
        ax.set_xlabel("\u03bc_f")
        if len(names) > 1:
            ax.legend(fontsize=style.LEGEND_SIZE - 1)
        else:
            ax.set_ylabel(TEXT[names[0]], fontsize=style.TICK_SIZE)
        style.title(ax, title)
    style.suptitle(
        fig,
        f"Floor friction: what changes with \u03bc_f (\u03bc = {mu:g}, N = {n}; mean \u00b1 "
        "s.e. over piles)",
    )
    return save(fig, path, dpi)


FIGURES = {"floor_friction": draw}
