"""Window roughness W(l) of the final surfaces, the grain-scale noise floor removed
(:mod:`taichipile.analysis.windowroughness`), at the field point of each mu (the largest
N with enough piles, :meth:`Data.largest`).

Reads the recordings of those points. Figure ``window_roughness`` (raw W, noise floor and
corrected W_c against l, one panel per mu); rows ``roughness exponent alpha (window
W(l), mu = ...)`` compared with the paper's alpha (its W against the flank length over
growth, a different measurement of the same exponent for a self-affine surface).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ... import paper
from ...analysis import windowroughness as wr
from ...analysis.verdict import FIT_REJECTED, NOT_MEASURABLE
from ...render import style
from ..extract import Data, Point, Unavailable
from ..plots import _save as save
from ..plots import plain_log
from ..rows import Row, fmt, judge
from ._piles import point_piles

NAME = "window_roughness"
MIN_PILES = 2  # an error over piles needs two


def points(data: Data) -> list[Point]:
    out = []
    for mu in data.mus():
        p = data.largest(mu)
        if p.n_piles >= MIN_PILES:
            out.append(p)
    if not out:
        raise Unavailable(f"no point has {MIN_PILES} piles: no error over piles")
    return out


def measure(data: Data, point: Point) -> wr.WindowRoughness:
    key = ("window_roughness", point.name)
    if key not in data.cache:
        data.cache[key] = wr.window_roughness(point_piles(data, point))
    return data.cache[key]


def rows(data: Data) -> list[Row]:
    return [
        point_row(data, p, f"roughness exponent alpha (window W(l), \u03bc = {p.mu:g})")
        for p in points(data)
    ]


def point_row(data: Data, p: Point, label: str) -> Row:
    """The row of one point's window roughness, judged against the paper's alpha at its mu
    (:func:`taichipile.paper.roughness_alpha`); a rejected power law is said as such."""
    r = measure(data, p)
    q = paper.roughness_alpha(p.mu)
    fit = r.quality
    usable = np.isfinite(r.alpha) and np.isfinite(r.err)
    notes = [
        f"raw W (noise floor kept): alpha = {fmt(r.alpha_raw, r.raw_err)}; noise floor "
        f"sigma_0 = {r.sigma0:.2f} lambda; power law through W_c: {fit.text()}"
    ]
    v = judge(
        r.alpha if usable else float("nan"),
        r.err,
        q.value if q else None,
        q.text if q else None,
        fit,
    )
    said = {
        FIT_REJECTED: "power law rejected",
        NOT_MEASURABLE: "W_c undefined at some widths (the surface is at its noise floor)",
    }.get(v.kind, v.text)
    return Row(
        label=label,
        paper=f"{q.text} ({q.source})" if q else "- (no number between small mu and 1)",
        measured=fmt(r.alpha, r.err),
        source=f"{p.label()}, {r.n_piles} final surfaces, l = {_range(r)} \u03bb",
        verdict=said,
        value=r.alpha,
        err=r.err,
        paper_value=q.value if q else None,
        notes=notes,
    )


def used_widths(r: wr.WindowRoughness) -> np.ndarray:
    """The widths the exponent is fitted over: in the fit range and reached by at least
    half the piles."""
    lo, hi = r.fit_range
    return (r.count >= max(1, r.n_piles / 2)) & (r.l >= lo) & (r.l <= hi)


def _range(r: wr.WindowRoughness) -> str:
    used = used_widths(r)
    return f"{r.l[used].min():.0f}-{r.l[used].max():.0f}" if used.any() else "none"


def discussion(data: Data) -> list[str]:
    parts = []
    for p in points(data):
        r = measure(data, p)
        parts.append(
            f"\u03bc = {p.mu:g} (N = {p.n}): alpha = {fmt(r.alpha, r.err)} after removing a "
            f"grain-scale noise floor sigma_0 = {r.sigma0:.2f} \u03bb "
            f"({fmt(r.alpha_raw, r.raw_err)} before)"
        )
    return [
        "**Window roughness W(l)** of the final surfaces: the rms deviation of the surface "
        "points from their mean in windows of width l along each flank, averaged over "
        "windows and piles. The surface points are grain tops, so every surface carries a "
        "white grain-scale noise (sizes, grains sitting in gaps); its variance is the lag-0 "
        "intercept of the structure function and is removed in quadrature, with the "
        "(1 - 1/m) share a window of m points holds. Exponents are slopes of log W_c "
        "against log l, errors jackknifed over piles: " + "; ".join(parts) + "."
    ]


def draw(data: Data, path: Path, dpi: float) -> Path:
    pts = points(data)
    cols = min(len(pts), 4)
    rows_ = int(np.ceil(len(pts) / cols))
    fig = style.figure(2.9 * cols + 0.6, 2.7 * rows_ + 0.5, dpi)
    axes = np.atleast_1d(fig.subplots(rows_, cols, squeeze=False)).ravel()
    for ax, p in zip(axes, pts):
        r = measure(data, p)
        ok = r.count >= max(1, r.n_piles / 2)
        ax.errorbar(r.l[ok], r.W[ok], r.W_err[ok], fmt="o", ms=3, capsize=2, label="W (raw)")
        ax.plot(r.l[ok], r.W0[ok], "--", color="0.5", label="noise floor W_0")
        ax.errorbar(
            r.l[ok],
            r.Wc[ok],
            r.Wc_err[ok],
            fmt="s",
            ms=3,
            capsize=2,
            label="W_c = (W\u00b2-W_0\u00b2)^\u00bd",
        )
        fin = ok & np.isfinite(r.Wc)
        if np.isfinite(r.alpha) and fin.any():
            l0 = r.l[fin]
            a0 = np.exp(np.mean(np.log(r.Wc[fin]) - r.alpha * np.log(l0)))
            ax.plot(l0, a0 * l0**r.alpha, "k-", lw=0.8, label=f"l^{r.alpha:.2f}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        plain_log(ax)
        ax.set_xlabel("window width l [\u03bb]")
        ax.set_ylabel("W(l) [\u03bb]")
        style.title(ax, f"{p.label()}, {r.n_piles} piles")
    for ax in axes[len(pts) :]:
        ax.set_visible(False)
    axes[0].legend(fontsize=style.LEGEND_SIZE - 1)
    style.suptitle(fig, "Window roughness of the final surfaces (grain-scale noise removed)")
    return save(fig, path, dpi)


FIGURES = {"window_roughness": draw}
