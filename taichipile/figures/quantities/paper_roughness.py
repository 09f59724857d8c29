"""The roughness exponent from the paper-scale base-pressure piles (issue 11, point 5):
alpha of eq. (kpz) at each base-pressure point (N = 4000) with two piles or more, in the
two readings the other reports make, with the decades of length each spans.

* **Growth**: W against the flank length L over each pile's growth states (the paper's
  own measurement), the summary reports' row (:func:`.roughness.growth_row`): the floored
  fit W^2 = sigma_0^2 + A^2 L^(2 alpha) of W(L) pooled over piles, alpha's error a
  jackknife over piles, a verdict only over a decade of L (else 'not measurable at this
  N'; ``decades`` is the fit range's).
* **Window**: the window width W(l) of the final surfaces with the grain-scale noise
  removed (:func:`.window_roughness.point_row`), jackknifed over piles.

Both rows are judged against :func:`taichipile.paper.roughness_alpha` at the point's mu.
Figure ``paper_roughness``: W(L) over growth and W_c(l), one curve per point.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.ticker import LogLocator

from ...render import style
from .. import extract as ex
from ..growth_text import alpha_text
from ..plots import _save, plain_log
from ..rows import Row
from . import paper_points
from . import roughness as growth
from . import window_roughness as window
from .paper_points import PointsContext, figure_lines

NAME = "paper_roughness"
FIGURE = "paper_roughness"
MIN_PILES = 2  # an error over piles needs two


def roughness_points(st: dict, points) -> list[tuple[str, ex.Point]]:
    """(point name, summary point) of every base-pressure point with MIN_PILES piles."""
    return [
        (p.name, st[p.name].summary_point)
        for p in points
        if p.statistic == "dip" and st[p.name].piles >= MIN_PILES
    ]


def decades(lo: float, hi: float) -> float:
    """Decades of length between ``lo`` and ``hi`` (NaN where either is not positive).

    >>> round(decades(8.0, 90.5), 2)
    1.05
    """
    return float(np.log10(hi / lo)) if lo > 0 and hi > 0 else float("nan")


def rows(st: dict, points) -> list[tuple[Row, float]]:
    """(row, decades of length it spans) for both readings of every roughness point (the
    window's from the recordings of the root the point came from)."""
    out = []
    for name, sp in roughness_points(st, points):
        data = st[name].data
        g = growth.growth_of(sp)
        span = g.span if g is not None else float("nan")
        out.append((growth.growth_row(sp, g, f"{name}: W(L) over growth"), span))
        r = window.measure(data, sp)
        used = window.used_widths(r)
        span = decades(r.l[used].min(), r.l[used].max()) if used.any() else float("nan")
        out.append((window.point_row(data, sp, f"{name}: window W(l), final surfaces"), span))
    return out


def lines(st: dict, points) -> list[str]:
    """The report's roughness section, its figure apart (nothing without a point of
    MIN_PILES piles)."""
    if not roughness_points(st, points):
        return []
    table = rows(st, points)
    sizes = ", ".join(str(n) for n in sorted({sp.n for _, sp in roughness_points(st, points)}))
    out = [
        f"## Roughness of the base-pressure piles (N = {sizes})",
        "",
        "The exponent alpha of W ~ L^alpha (eq. kpz) from the base-pressure piles: W against "
        "the flank length L over each pile's growth states (the paper's measurement; the "
        "floored fit W\u00b2 = \u03c3_0\u00b2 + A\u00b2 L^(2\u03b1) of W(L) pooled over "
        "piles, alpha's error a jackknife over piles, a verdict only over a decade of L), "
        "and the window width W(l) of the final surfaces with the grain-scale noise floor "
        "removed (jackknife over piles). 'decades' is log10 of the largest over the "
        "smallest length the fit uses.",
        "",
        "| reading | paper | measured | decades | from | verdict |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for row, span in table:
        out.append(
            f"| {row.label} | {row.paper} | {row.measured} | {span:.2f} | {row.source} | "
            f"{row.verdict} |"
        )
    return [*out, ""]


def draw(st: dict, points, path: Path, dpi: float) -> Path:
    """W(L) over growth (left) and the window W_c(l) (right) of every roughness point, one
    colour per point (its window noise floor dashed in the same colour)."""
    pts = roughness_points(st, points)
    if not pts:
        raise ex.Unavailable(f"no base-pressure point has {MIN_PILES} piles")
    fig = style.figure(11.0, 4.4, dpi)
    ax1, ax2 = fig.subplots(1, 2)
    drawn = {ax1: 0, ax2: 0}
    for k, (name, sp) in enumerate(pts):
        col = f"C{k}"
        g = growth.growth_of(sp)
        if g is not None and len(g.pooled.L):
            p = g.pooled
            yerr = np.where(np.isfinite(p.W_err), p.W_err, 0.0)
            label = f"{name}: \u03b1 = {alpha_text(g)}" if g.fit is not None else name
            ax1.errorbar(p.L, p.W, yerr, fmt="o", ms=2.5, capsize=1, color=col, label=label)
            if g.fit is not None:
                Ls = np.geomspace(*g.fit.L_range, 40)
                ax1.plot(Ls, g.fit(Ls), "-", lw=0.8, color=col)
            drawn[ax1] += 1
        r = window.measure(st[name].data, sp)
        ok = (r.count >= max(1, r.n_piles / 2)) & np.isfinite(r.Wc) & (r.Wc > 0)
        if ok.any():
            label = f"{name}: \u03b1 = {r.alpha:.3f} \u00b1 {r.err:.3f}"
            ax2.errorbar(
                r.l[ok], r.Wc[ok], r.Wc_err[ok], fmt="s", ms=3, capsize=2, color=col, label=label
            )
            ax2.plot(r.l[ok], r.W0[ok], "--", lw=0.8, color=col)
            drawn[ax2] += 1
    if not any(drawn.values()):
        raise ex.Unavailable("no point has a growth fit or a positive window width W_c")
    for ax, xl, yl, title in (
        (
            ax1,
            "flank length L [\u03bb]",
            "surface width W [\u03bb]",
            "W(L), floored fit",
        ),
        (ax2, "window width l [\u03bb]", "W_c(l) [\u03bb]", "window W_c(l), noise floor dashed"),
    ):
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        style.title(ax, title)
        if not drawn[ax]:
            ax.text(0.5, 0.5, "nothing to draw", ha="center", transform=ax.transAxes)
            continue
        ax.set_xscale("log")
        ax.set_yscale("log")
        plain_log(ax)
        ax.yaxis.set_major_locator(LogLocator(base=10, subs=np.arange(1.0, 10.0)))  # < 1 decade
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=style.LEGEND_SIZE - 1)
    sizes = ", ".join(str(n) for n in sorted({sp.n for _, sp in pts}))
    style.suptitle(fig, f"Surface roughness of the base-pressure piles, N = {sizes} (eq. kpz)")
    return _save(fig, path, dpi)


def figures(ctx: PointsContext) -> dict:
    st = paper_points.of(ctx)
    if not roughness_points(st, ctx.points):
        return {}
    return {FIGURE: lambda path, dpi: draw(st, ctx.points, path, dpi)}


def section(ctx: PointsContext) -> list[str]:
    rough = lines(paper_points.of(ctx), ctx.points)
    return rough + figure_lines(FIGURE, ctx.status) if rough else []
