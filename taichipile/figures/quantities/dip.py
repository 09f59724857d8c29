"""The base-pressure dip and the critical size N_c(mu) below which there is none.

Reads the folded floor-force profiles of the standard points (:func:`dip`: per pile,
the mean of 0.05-0.25 x_max minus the centre, with the standard error over piles), the
size-matched reading (small floor grains only) and the cell-sum reading with the floor
grains per cell (:func:`floor_cells`). Figures ``basep`` and ``Nc``; rows: the dip at
the main N for each mu and at mu ~ 1 for each N, each with its size-matched and cell-sum
readings, and N_c per mu; discussion: the significance per size, and what the cells hold.
:func:`dip`, :func:`floor_rows` and :func:`profile` serve other quantities too
(:mod:`.floor_friction`, :mod:`.robustness`; :func:`profile` the paper scale's figure in
:mod:`.paper_points`, whose dip statistic is the layout-free one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ... import analysis as an
from ... import paper
from ...analysis.basepressure import DIP_WINDOW, critical_size_of
from ...render import style
from .. import extract as ex
from ..extract import DIP_THRESHOLD, Data, Point, Unavailable
from ..plots import _save, plain_log
from ..rows import FAILURES, Row, fmt, paragraphs, unavailable

NAME = "dip"
ROW_LABELS = ("base-pressure dip", "N_c")


# --------------------------------------------------------------------------- base pressure
def dip(point: Point, method: str = "footprint") -> an.Dip:
    """The ensemble dip, exactly as ``an.BasePressure.dip``: the mean over piles of each
    pile's window dip (0.05-0.25 x_max minus the centre) and its standard error over piles.
    ``method``: the pressure of ``an.base_pressure`` ('cell_sum' for the comparison,
    'small' for the size-matched profile of the small floor grains)."""
    key = ("dip", method)
    if key in point.cache:
        return point.cache[key]
    point.cache[key] = out = _dip(point, method)
    return out


def _dip(point: Point, method: str) -> an.Dip:
    try:
        bp = point.summary.base_pressure(folded=True, method=method)
    except KeyError:
        raise Unavailable(f"the summary of {point.label()} has no {method} profile") from None
    name = {"footprint": "dip_window", "cell_sum": "dip_window_cellsum"}.get(
        method, f"dip_window_{method}"
    )
    s = point.summary
    try:
        depth, err, count = float(s.mean(name)), float(s.sem(name)), int(s.count(name))
    except KeyError:
        raise Unavailable(f"the summary of {point.label()} has no {name}") from None
    if count < 2:
        err = float("nan")
    centre = float(bp["p"][0])
    x_mid = 0.5 * sum(DIP_WINDOW) * float(s.mean("x_max"))
    return an.Dip(
        depth, err, depth / err if err > 0 else float("nan"), centre, centre + depth, x_mid
    )


CriticalSize = an.CriticalSize  # one class: taichipile.analysis.basepressure


def critical_sizes(
    data: Data, threshold: float = DIP_THRESHOLD, method: str = "footprint"
) -> dict[float, an.CriticalSize]:
    """N_c per mu from the dips of ``method`` (see :func:`dip`), by the analysis' rule
    (:func:`taichipile.analysis.basepressure.critical_size_of`)."""
    out = {}
    for mu in data.mus():
        ns = data.sizes(mu)
        dips = [dip(data.standard[(mu, n)], method) for n in ns]
        out[mu] = critical_size_of(mu, ns, dips, threshold)
    return out


@dataclass(frozen=True, eq=False)
class FloorCells:
    """How the floor grains fill the base cells of a point, and the dip the cell-sum
    pressure reads from it (a diagnostic, from the summary).

    ``x`` cell centres (k >= 0, folded), ``counts`` the mean number of floor grains of the
    pile proper per cell (mean of the two mirror cells); ``cell_sum``: the dip of the
    cell-sum profile; ``centre_small``: the mean fraction of the centre cell's floor
    grains that are small ones; ``size_bias`` and ``size_bias_err``: the mean and
    standard error of ``an.floor_size_bias`` over the piles."""

    point: Point
    x: np.ndarray
    counts: np.ndarray
    cell_sum: an.Dip
    centre_small: float
    size_bias: float = math.nan
    size_bias_err: float = math.nan


def floor_cells(point: Point) -> FloorCells:
    s = point.summary
    try:
        counts = s.mean("floor_counts_folded")
        small = float(s.mean("centre_small"))
    except KeyError:
        raise Unavailable(f"the summary of {point.label()} has no floor-cell counts") from None
    try:
        bias, bias_err = float(s.mean("floor_size_bias")), float(s.sem("floor_size_bias"))
    except KeyError:
        bias = bias_err = math.nan
    return FloorCells(
        point, s.grid("base_x_folded"), counts, dip(point, "cell_sum"), small, bias, bias_err
    )


def dip_text(d: an.Dip) -> str:
    """A dip's depth with its error and significance (the bare depth without an error)."""
    if not np.isfinite(d.err):
        return fmt(d.depth)
    return f"{fmt(d.depth, d.err)} ({d.significance:.1f}\u03c3)"


def seen_text(d: an.Dip) -> str:
    return "dip seen" if d.seen(ex.DIP_THRESHOLD) else "no significant dip"


def _paper_dip(mu: float, n: int) -> str:
    if mu >= 0.5:
        return f"dip (at mu = 1 even for N = {paper.DIP_N_MU1})"
    return "no dip below N_c(mu), dip above"


def _paper_nc(mu: float) -> str:
    if mu >= 0.5:
        return f"< {paper.DIP_N_MU1} (dip seen at N = {paper.DIP_N_MU1})"
    return "fig. Nc (grows as mu decreases)"


def dip_points(data: Data) -> list[tuple[float, int]]:
    """The (mu, N) of the report's dip rows: every mu at the main N, then mu ~ 1 at the
    other sizes."""
    n_main = data.main_n()
    mu1 = data.nearest_mu(1.0)
    chosen = [(m, n_main) for m in data.mus_at(n_main)]
    return chosen + [(mu1, n) for n in data.sizes(mu1) if n != n_main]


def _nc_row(what: str, paper_text: str, c: ex.CriticalSize) -> Row:
    if np.isfinite(c.n_c) and np.isfinite(c.n_below):
        meas = f"{c.n_below:g} < N_c \u2264 {c.n_c:g}"
    elif np.isfinite(c.n_c):
        meas = f"N_c \u2264 {c.n_c:g} (dip at every size)"
    else:
        meas = f"N_c > {c.n[-1]:g} (no dip up to the largest N)"
    sig = ", ".join(f"N={n:g}: {s:.1f}\u03c3" for n, s in zip(c.n, c.significance))
    return Row(what, paper_text, meas, f"dip significance {sig}", "-")


def floor_rows(point: ex.Point, where: str) -> list[Row]:
    """The dip a point reads with small floor grains only and with a cell-sum pressure,
    and how the floor row fills the cells."""
    try:
        fc = floor_cells(point)
    except FAILURES as e:
        return [unavailable(f"cell-sum dip at {where}", "-", str(e))]
    out = []
    try:
        dm = dip(point, "small")
    except FAILURES:
        dm = None
    if dm is not None and np.isfinite(dm.depth):
        out.append(
            Row(
                f"size-matched dip at {where} (small floor grains only)",
                "-",
                dip_text(dm),
                f"footprint pressure of the small floor grains; window around x = {dm.x_peak:.3g}; "
                f"the centre grain is small in {100 * fc.centre_small:.0f}% of the piles",
                seen_text(dm),
                dm.depth,
                dm.err,
            )
        )
    d = fc.cell_sum
    out.append(
        Row(
            f"cell-sum dip at {where} (comparison)",
            "-",
            dip_text(d),
            "sum of the floor forces in each 4-lambda cell / 4 lambda; floor grains per "
            "cell x = 0, 4, 8: " + ", ".join(f"{c:.2f}" for c in fc.counts[:3]),
            seen_text(d),
            d.depth,
            d.err,
        )
    )
    return out


def rows(data: Data) -> list[Row]:
    out = []
    try:
        cs = critical_sizes(data)
        for mu, n in dip_points(data):
            pt = data.standard[(mu, n)]
            d = dip(pt)
            out.append(
                Row(
                    f"base-pressure dip at mu = {mu:g}, N = {n}",
                    _paper_dip(mu, n),
                    dip_text(d),
                    f"per pile: mean of 0.05-0.25 x_max minus the centre [M g/(2 x_max)], "
                    f"window around x = {d.x_peak:.3g}; mean and standard error over "
                    f"{pt.n_piles} piles",
                    seen_text(d),
                    d.depth,
                    d.err,
                )
            )
            out += floor_rows(pt, f"mu = {mu:g}, N = {n}")
        try:
            matched = critical_sizes(data, method="small")
        except FAILURES:
            matched = {}
        for mu, c in sorted(cs.items()):
            out.append(_nc_row(f"N_c at mu = {mu:g}", _paper_nc(mu), c))
            if mu in matched:
                out.append(_nc_row(f"N_c at mu = {mu:g} (size-matched dip)", "-", matched[mu]))
    except FAILURES as e:
        out.append(unavailable("base-pressure dip", "grows with mu and N", str(e)))
        out.append(unavailable("N_c", "fig. Nc", str(e)))
    return out


def _d_dips(data: Data) -> list[str]:
    try:
        cs = critical_sizes(data)
    except FAILURES:
        return []
    if not cs:
        return []
    parts = [
        f"mu = {mu:g}: " + ", ".join(f"N={n:g} {s:.1f}\u03c3" for n, s in zip(c.n, c.significance))
        for mu, c in sorted(cs.items())
    ]
    sig = np.concatenate([c.significance for c in cs.values()])
    seen = np.array([an.verdict(k, 1.0, 0.0, threshold=ex.DIP_THRESHOLD).above for k in sig])
    if seen.all():
        tail = (
            ". Every point shows a 'dip', at every mu, where the paper sees none at small mu "
            "and small N: see the next item for what the cells hold."
        )
    else:
        tail = (
            ". A dip of a few percent of M g/(2 x_max) needs many piles to stand out of the "
            "noise of the floor forces; with few piles per point a missing dip can be a "
            "missing resolution rather than a missing dip."
        )
    return ["Dip significance (depth / error) per size: " + "; ".join(parts) + tail]


def _shown_points(data: Data) -> list[ex.Point]:
    """Every point whose dip the report shows: the dip rows', then the mu_f study's."""
    points = []
    try:
        critical_sizes(data)
        points += [data.standard[k] for k in dip_points(data)]
    except FAILURES:
        pass
    try:
        points += list(ex.muf_group(data)[2].values())
    except FAILURES:
        pass
    return points


def _floor_cells_of(points: list[ex.Point]) -> dict[str, FloorCells]:
    out = {}
    for p in points:
        if p.name in out:
            continue
        try:
            out[p.name] = floor_cells(p)
        except FAILURES:
            continue
    return out


def _d_floor_cells(data: Data) -> list[str]:
    fcs = _floor_cells_of(_shown_points(data))
    if not fcs:
        return []
    c0 = np.array([fc.counts[0] for fc in fcs.values()])
    c1 = np.array([fc.counts[1] for fc in fcs.values() if len(fc.counts) > 1])
    small = np.array([fc.centre_small for fc in fcs.values()])
    seen = sum(fc.cell_sum.seen(ex.DIP_THRESHOLD) for fc in fcs.values())
    line = (
        f"Cells and the floor row: at the {len(fcs)} points of the dip rows, the centre "
        f"cell [-2, 2) holds {c0.min():.2f}-{c0.max():.2f} floor grains and each of its "
        f"neighbours {c1.min():.2f}-{c1.max():.2f}; the centre grains are small ones in "
        f"{100 * np.nanmean(small):.0f}% of the piles (the first grain is deposited at "
        f"x = 0, its floor neighbours near x = +-2.2, on the centre cell's edges). "
        f"Summing a cell's floor forces over its width (the 'cell-sum' rows) reads a dip "
        f"at {seen} of these {len(fcs)} points: a centre cell with fewer grains reads low "
        f"whatever the pile does. The dip rows above use each floor grain's force over the "
        f"floor length it holds (its footprint: midpoint to midpoint with its floor "
        f"neighbours), averaged in the same symmetric cells, which is the paper's 'force "
        f"acting on each grain ... averaged in symmetric cells' as a pressure and does not "
        f"count grains (taichipile.analysis.base_pressure, docs/analysis.md)."
    )
    parts = []
    for fc in fcs.values():
        if not np.isfinite(fc.size_bias):
            continue
        d = dip(fc.point)
        # a size-blind pile with a small centre grain: the centre reads r x its pressure
        size_only = (1 - fc.size_bias) * fc.centre_small * d.peak
        parts.append(
            f"{fc.point.label()}: r = {fmt(fc.size_bias, fc.size_bias_err)}, dip "
            f"{fmt(d.depth, d.err)} against {size_only:.2f} from the size alone"
        )
    if parts:
        line += (
            " What footprints cannot remove is the grain's size: off the centre cell, a "
            "small floor grain carries r times a large one's pressure (an.floor_size_bias). "
            "The centre cell's grain is the first grain, small with the alternating sizes, "
            "so a pile whose floor load ignored the axis would still read a dip of about "
            "(1 - r) x (fraction of small centre grains) x peak: "
            + "; ".join(parts)
            + ". Where the two are alike the dip is the first grain's size, not the pile's; "
            "the 'size-matched' rows compare the small centre grain with the small grains "
            "of the neighbouring cells only, and are the ones to read for the pile's dip."
        )
    return [line]


def discussion(data: Data) -> list[str]:
    return paragraphs(data, _d_dips, _d_floor_cells)


# --------------------------------------------------------------------------- figures
def profile(ax, point: ex.Point, color, label: str) -> an.Dip:
    """One base-pressure profile with its error bars and its dip in the legend."""
    bp = point.summary.base_pressure()
    x_max = float(point.summary.mean("x_max"))
    keep = np.abs(bp["x"]) <= x_max + 4
    d = dip(point)
    err = bp["err"][keep] if point.n_piles >= 2 else None
    if np.isfinite(d.significance):
        dtxt = f"dip {d.depth:.3f} \u00b1 {d.err:.3f} ({d.significance:.1f}\u03c3)"
    else:
        dtxt = "dip: no error bar"
    ax.errorbar(
        bp["x"][keep],
        bp["p"][keep],
        yerr=err,
        fmt="o-",
        ms=2.5,
        lw=0.9,
        capsize=1.5,
        color=color,
        label=f"{label} [{point.n_piles} piles]: {dtxt}",
    )
    return d


def profile_axes(ax) -> None:
    ax.set_xlabel("x / \u03bb (cells of 4\u03bb centred on the axis)")
    ax.set_ylabel("p / (M g / 2 x_max)")
    ax.axhline(1.0, color="0.6", lw=0.6, ls=":")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=style.LEGEND_SIZE)


def fig_basep(data: Data, path: Path, dpi: float) -> Path:
    fig = style.figure(6.4, 8.0)
    ax1, ax2 = fig.subplots(2, 1)
    n = data.main_n()
    mus = data.mus_at(n)
    for mu, col in zip(mus, style.sequence_colours(len(mus))):
        profile(ax1, data.standard[(mu, n)], col, f"\u03bc = {mu:g}")
    profile_axes(ax1)
    style.title(
        ax1,
        f"N = {n}, several \u03bc (paper: N = {paper.BASE_PRESSURE_N}): mean \u00b1 standard "
        "error over piles",
    )
    mu1 = data.nearest_mu(1.0)
    ns = data.sizes(mu1)
    for k, col in zip(ns, style.sequence_colours(len(ns))):
        profile(ax2, data.standard[(mu1, k)], col, f"N = {k}")
    profile_axes(ax2)
    style.title(ax2, f"\u03bc = {mu1:g}, several N: mean \u00b1 standard error over piles")
    style.suptitle(
        fig,
        "base pressure (fig. basep): each floor grain's |F| over its share of the floor, "
        f"averaged in 4\u03bb cells, normalised by M g/(2 x_max) - campaign {data.label}",
    )
    return _save(fig, path, dpi)


def fig_Nc(data: Data, path: Path, dpi: float) -> Path:
    cs = critical_sizes(data)
    try:
        matched = critical_sizes(data, method="small")
    except Unavailable:
        matched = {}
    fig = style.figure(6.4, 7.6)
    ax1, ax2 = fig.subplots(2, 1)
    mus = sorted(cs)
    for mu, col in zip(mus, style.sequence_colours(len(mus))):
        c = cs[mu]
        if np.isfinite(c.n_c):
            lo = c.n_below if np.isfinite(c.n_below) else 0.5 * c.n_c
            ax1.plot([mu, mu], [lo, c.n_c], "-", color=col, lw=3, alpha=0.6)
            ax1.plot(mu, c.n_c, "v" if not np.isfinite(c.n_below) else "o", color=col, ms=6)
        else:
            ax1.annotate(
                "",
                xy=(mu, c.n[-1] * 1.6),
                xytext=(mu, c.n[-1]),
                arrowprops={"arrowstyle": "->", "color": col},
            )
            ax1.plot(mu, c.n[-1], "^", color=col, ms=6)
        ax2.plot(c.n, c.significance, "o-", color=col, ms=3, label=f"\u03bc = {mu:g}")
        if mu in matched:
            m = matched[mu]
            ax2.plot(m.n, m.significance, "s--", color=col, ms=3, lw=0.8, alpha=0.8)
    ax1.set_xscale("log")
    ax1.set_yscale("log")
    plain_log(ax1)
    ax1.set_xlabel("\u03bc")
    ax1.set_ylabel("N_c")
    ax1.grid(alpha=0.3)
    style.title(
        ax1,
        f"N_c(\u03bc): the smallest N from which every larger N shows a dip > "
        f"{ex.DIP_THRESHOLD:g} error bars; bar = (largest N without, N_c]; \u25bc: dip already "
        "at the smallest N; \u25b2\u2191: no dip up to the largest N",
    )
    ax2.axhline(ex.DIP_THRESHOLD, color="k", ls="--", lw=0.8)
    ax2.set_xscale("log")
    plain_log(ax2, "x")
    ax2.set_xlabel("N")
    ax2.set_ylabel("dip depth / its error")
    ax2.legend(fontsize=style.LEGEND_SIZE)
    ax2.grid(alpha=0.3)
    style.title(
        ax2,
        "significance of the base-pressure dip (folded profiles, mean over piles); "
        "dashed: size-matched (small floor grains only)",
    )
    style.suptitle(fig, f"critical size (fig. Nc) - campaign {data.label}")
    return _save(fig, path, dpi)


FIGURES = {"basep": fig_basep, "Nc": fig_Nc}
