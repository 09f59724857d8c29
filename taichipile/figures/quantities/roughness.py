"""Surface roughness: the growth W(L) of each mu's largest piles, and the exponent alpha of
W ~ L^alpha (eq. kpz) against mu, through the one code path of issue 22 section 4.

Each pile's growth table (n, L, W at every growth state, kept per pile by the summary:
``PointSummary.growth_tables``) goes to :func:`taichipile.analysis.roughness.
growth_exponent`: W^2 = sigma_0^2 + A^2 L^(2 alpha) fitted to W(L) pooled over piles (the
grain-scale noise floor sigma_0 a fitted term), over the range fixed in advance
(L >= ``GROWTH_FIT_FROM`` of the final L), alpha's error a jackknife over piles (the
states of one pile grow from each other: the fit's own chi^2 and error, which treat them as
independent, decide nothing). The row's words are the like-for-like report's
(:mod:`..growth_text`): a verdict only over at least a decade of L and 3 piles, else 'not
measurable at this N' with the span and the L range. A summary made before the per-pile
tables were kept says so, with no verdict. Figure ``WandL``; one row per mu; one
discussion paragraph.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ... import paper
from ...analysis.roughness import GROWTH_FIT_FROM, GrowthExponent, growth_exponent
from ...render import style
from ..extract import Data, Point, Unavailable
from ..growth_text import alpha_text, growth_cells
from ..plots import _save, plain_log
from ..rows import FAILURES, Row, paragraphs, unavailable

NAME = "roughness"
ROW_LABELS = ("roughness exponent alpha",)
SMALL, MU1 = paper.ROUGHNESS_ALPHA_SMALL_MU, paper.ROUGHNESS_ALPHA_MU1
PAPER_ALPHA = ((0.01, SMALL.value), (1.0, MU1.value))  # where the paper's two values stand
NOT_KEPT = (
    "per-pile growth tables not kept in this summary (made before they were): "
    "re-aggregate the campaign (taichipile ensemble aggregate)"
)


# --------------------------------------------------------------------------- roughness
def growth_of(point: Point) -> GrowthExponent | None:
    """The floored growth fit of one point's piles (:func:`growth_exponent` of the
    summary's per-pile tables, ``PointSummary.growth_tables``; computed once per point);
    None where the summary keeps no per-pile tables (made before them: the row says
    NOT_KEPT)."""
    if "growth" not in point.cache:
        tables = point.summary.growth_tables()
        point.cache["growth"] = growth_exponent(tables) if tables is not None else None
    return point.cache["growth"]


def growth_by_mu(data: Data) -> dict[float, tuple[Point, GrowthExponent | None]]:
    """(largest point, :func:`growth_of` it) per mu."""
    out = {}
    for mu in data.mus():
        try:
            pt = data.largest(mu)
        except Unavailable:
            continue
        out[mu] = (pt, growth_of(pt))
    if not out:
        raise Unavailable("no mu has a point with growth states")
    return out


def fit_range(g: GrowthExponent) -> tuple[float, float]:
    """The smallest and largest L of the states in the fit's range (the fit's own where
    there is one; the pooled table's from GROWTH_FIT_FROM of its final L otherwise)."""
    if g.fit is not None:
        return g.fit.L_range
    L = g.pooled.L[np.isfinite(g.pooled.L) & (g.pooled.L > 0)]
    L = L[L >= g.from_fraction * L.max()] if len(L) else L
    return (float(L.min()), float(L.max())) if len(L) else (math.nan, math.nan)


def paper_text(mu: float) -> str:
    q = paper.roughness_alpha(mu)
    if q is not None:
        return f"\u2248 {q.text}"
    return f"\u2248 {SMALL.text} (small mu) ... {MU1.text} (mu = 1)"


def growth_row(point: Point, g: GrowthExponent | None, label: str) -> Row:
    """The row of one point's growth alpha: the floored fit's alpha with its jackknife
    error, its verdict (:func:`taichipile.figures.growth_text.growth_cells`) only where
    ``g.measurable``; the NOT_KEPT row (no verdict) where ``g`` is None."""
    q = paper.roughness_alpha(point.mu)
    if g is None:
        return unavailable(label, paper_text(point.mu), NOT_KEPT)
    _, s0, alpha, text = growth_cells(g, point.mu)
    lo, hi = fit_range(g)
    span = f"{g.span:.2f}" if math.isfinite(g.span) else "-"
    states = len(g.pooled.n)
    src = (
        f"floored fit W\u00b2 = \u03c3_0\u00b2 + A\u00b2 L^(2\u03b1) of W(L) pooled over "
        f"{g.piles} piles ({states} growth states), over L = {lo:.1f}-{hi:.1f} \u03bb "
        f"({span} decades; L \u2265 {GROWTH_FIT_FROM:g} of the final L), "
        f"\u03c3_0 = {s0} \u03bb; error: jackknife over piles"
    )
    value = g.alpha if g.measurable else float("nan")
    return Row(
        label,
        paper_text(point.mu),
        alpha,
        src,
        text,
        value,
        g.err if g.measurable else float("nan"),
        q.value if q is not None else None,
    )


def rows(data: Data) -> list[Row]:
    try:
        by_mu = growth_by_mu(data)
    except FAILURES as e:
        return [unavailable("roughness exponent alpha", f"{SMALL.text} ... {MU1.text}", str(e))]
    return [
        growth_row(pt, g, f"roughness exponent alpha at mu = {mu:g}")
        for mu, (pt, g) in sorted(by_mu.items())
    ]


def _d_roughness(data: Data) -> list[str]:
    try:
        by_mu = growth_by_mu(data)
    except FAILURES:
        return []
    kept = {mu: g for mu, (_, g) in by_mu.items() if g is not None}
    if not kept:
        return [f"Roughness: {NOT_KEPT}."]
    parts = []
    for mu, g in sorted(kept.items()):
        lo, hi = fit_range(g)
        word = "" if g.measurable else ", not measurable at this N"
        parts.append(
            f"alpha = {alpha_text(g)} at mu = {mu:g} (L = {lo:.0f}..{hi:.0f} \u03bb, "
            f"{g.span:.2f} decades{word})"
        )
    return [
        f"Roughness: {'; '.join(parts)} (paper: about {SMALL.text} -> {MU1.text}). Each is "
        "the floored fit W\u00b2 = \u03c3_0\u00b2 + A\u00b2 L^(2\u03b1) of the growth W(L) "
        "pooled over piles, alpha's error a jackknife over piles; a verdict needs a decade "
        "of L (100 times the grains) and 3 piles."
    ]


def discussion(data: Data) -> list[str]:
    return paragraphs(data, _d_roughness)


def fig_WandL(data: Data, path: Path, dpi: float) -> Path:
    fits = {mu: (pt, g) for mu, (pt, g) in growth_by_mu(data).items() if g is not None}
    if not fits:
        raise Unavailable(NOT_KEPT)
    fig = style.figure(6.4, 8.0)
    ax1, ax2 = fig.subplots(2, 1)
    mus = sorted(fits)
    for mu, col in zip(mus, style.sequence_colours(len(mus))):
        pt, g = fits[mu]
        p = g.pooled
        yerr = np.where(np.isfinite(p.W_err), p.W_err, 0.0)
        label = f"\u03bc = {mu:g} (N \u2264 {pt.n}, {g.piles} piles)"
        if g.fit is not None:
            label += f": \u03b1 = {alpha_text(g)}"
        ax1.errorbar(p.L, p.W, yerr=yerr, fmt="o", ms=2.5, color=col, capsize=1, label=label)
        if g.fit is not None:
            Ls = np.geomspace(*g.fit.L_range, 40)
            ax1.plot(Ls, g.fit(Ls), "-", color=col, lw=1)
    ax1.set_xscale("log")
    ax1.set_yscale("log")
    plain_log(ax1)
    ax1.set_xlabel("flank length L / \u03bb")
    ax1.set_ylabel("surface width W / \u03bb")
    ax1.legend(fontsize=style.LEGEND_SIZE)
    ax1.grid(alpha=0.3, which="both")
    style.title(
        ax1,
        "W(L) over the growth states of each \u03bc's largest piles: mean \u00b1 standard "
        f"error over piles, W\u00b2 = \u03c3_0\u00b2 + A\u00b2 L^(2\u03b1) fitted from "
        f"{GROWTH_FIT_FROM:g} of the final L",
    )
    for measurable, marker in ((True, "o"), (False, "D")):
        sel = [m for m in mus if fits[m][1].fit is not None and fits[m][1].measurable == measurable]
        if not sel:
            continue
        a = [fits[m][1].alpha for m in sel]
        e = [fits[m][1].err if math.isfinite(fits[m][1].err) else 0.0 for m in sel]
        what = "a decade of L or more" if measurable else "under a decade of L: not measurable"
        mfc = "C0" if measurable else "none"
        ax2.errorbar(sel, a, yerr=e, fmt=marker, ms=4, capsize=2, mfc=mfc, color="C0", label=what)
    ax2.plot(
        *zip(*PAPER_ALPHA),
        "ks",
        mfc="none",
        ms=7,
        label=f"paper: \u2248 {SMALL.text} (small \u03bc), {MU1.text} (\u03bc = 1)",
    )
    ax2.axhline(0.5, color="0.6", ls=":", lw=0.8)  # alpha = 1/2, a random walk
    ax2.set_xscale("log")
    plain_log(ax2, "x")
    ax2.set_xlabel("\u03bc")
    ax2.set_ylabel("\u03b1")
    ax2.legend(fontsize=style.LEGEND_SIZE)
    ax2.grid(alpha=0.3)
    style.title(
        ax2,
        "roughness exponent \u03b1(\u03bc) (eq. kpz): the floored fit's \u03b1, error a "
        "jackknife over piles",
    )
    style.suptitle(fig, f"surface roughness (fig. WandL) - campaign {data.label}")
    return _save(fig, path, dpi)


FIGURES = {"WandL": fig_WandL}
