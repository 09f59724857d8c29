"""Floor friction mu_f: the base-pressure dip for each mu_f of the campaign's mu_f study
(fig. muf; the paper's dip grows with mu_f = 1, 2, 4).

Reads the mu_f group (``extract.muf_group``: the points that set mu_floor with the
standard point of the same mu and N). Figure ``muf``; one row per mu_f with its
size-matched and cell-sum readings (:func:`.dip.floor_rows`); one discussion paragraph
(the trend).
"""

from __future__ import annotations

import math
from pathlib import Path

from ... import paper
from ...render import style
from .. import extract as ex
from ..extract import Data
from ..plots import _save
from ..rows import FAILURES, Row, fmt, paragraphs, unavailable
from . import dip
from .dip import dip_text, floor_rows, profile, profile_axes, seen_text

NAME = "floor_friction"
ROW_LABELS = ("floor friction mu_f",)
PAPER_VALUES = ", ".join(f"{m:g}" for m in paper.MU_FLOOR_VALUES)


def rows(data: Data) -> list[Row]:
    try:
        mu, n, group = ex.muf_group(data)
        out = []
        for mf, p in group.items():
            d = dip.dip(p)
            out.append(
                Row(
                    f"floor friction mu_f = {mf:g}: dip at mu = {mu:g}, N = {n}",
                    f"dip height increases with mu_f (mu_f = {PAPER_VALUES})",
                    dip_text(d),
                    f"{p.n_piles} piles"
                    + ("" if p.explicit_mu_f else " (the default mu_f = 2 mu)"),
                    seen_text(d),
                    d.depth,
                    d.err,
                )
            )
            out += floor_rows(p, f"mu = {mu:g}, N = {n}, mu_f = {mf:g}")
        return out
    except FAILURES as e:
        return [unavailable("floor friction mu_f", "dip grows with mu_f", str(e))]


def _d_muf(data: Data) -> list[str]:
    try:
        mu, n, group = ex.muf_group(data)
        depths = {mf: dip.dip(p) for mf, p in group.items()}
    except FAILURES:
        return []
    ks = sorted(depths)
    trend = [depths[k].depth for k in ks]
    inc = all(b > a for a, b in zip(trend, trend[1:]))
    d0, d1 = depths[ks[0]], depths[ks[-1]]
    err = math.hypot(d0.err, d1.err)
    return [
        f"Floor friction at mu = {mu:g}, N = {n}: dip depth "
        + ", ".join(f"{fmt(depths[k].depth, depths[k].err)} (mu_f = {k:g})" for k in ks)
        + f"; mu_f = {ks[-1]:g} minus mu_f = {ks[0]:g}: {fmt(d1.depth - d0.depth, err)}. "
        + (
            "It increases with mu_f, as in the paper."
            if inc
            else "It does not increase monotonically with mu_f here (the paper's does)."
        )
    ]


def discussion(data: Data) -> list[str]:
    return paragraphs(data, _d_muf)


def fig_muf(data: Data, path: Path, dpi: float) -> Path:
    mu, n, group = ex.muf_group(data)
    fig = style.figure(6.4, 4.6)
    ax = fig.add_subplot()
    keys = sorted(group)
    for mf, col in zip(keys, style.sequence_colours(len(keys))):
        profile(ax, group[mf], col, f"\u03bc_f = {mf:g}")
    profile_axes(ax)
    style.title(
        ax,
        f"base pressure for floor friction \u03bc_f = {', '.join(f'{k:g}' for k in keys)} at "
        f"\u03bc = {mu:g}, N = {n} (fig. muf; paper N = {paper.BASE_PRESSURE_N}): mean "
        f"\u00b1 standard error - campaign {data.label}",
    )
    return _save(fig, path, dpi)


FIGURES = {"muf": fig_muf}
