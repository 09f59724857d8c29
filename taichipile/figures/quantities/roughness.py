"""Surface roughness: W(L) over the growth states of each mu's largest piles, and the
exponent alpha of W ~ L^alpha (eq. kpz) against mu.

Reads the snapshots' surface widths (N >= ``extract.ROUGHNESS_MIN_N``; :func:`roughness_fit`,
:func:`roughness_by_mu`). Figure ``WandL``;
one row per mu (each pile's alpha with the standard error over piles, else the pooled
fit); one discussion paragraph (the range of L the fit spans).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ... import analysis as an
from ... import paper
from ...analysis._util import weighted_linear_fit
from ...render import style
from .. import extract as ex
from ..extract import ROUGHNESS_MIN_N, Data, Point, Unavailable, finite_positive
from ..plots import _save, plain_log
from ..rows import FAILURES, Row, fmt, paragraphs, unavailable, verdict

NAME = "roughness"
ROW_LABELS = ("roughness exponent alpha",)
SMALL, MU1 = paper.ROUGHNESS_ALPHA_SMALL_MU, paper.ROUGHNESS_ALPHA_MU1
PAPER_ALPHA = ((0.01, SMALL.value), (1.0, MU1.value))  # where the paper's two values stand


# --------------------------------------------------------------------------- roughness
@dataclass(frozen=True, eq=False)
class RoughnessFit:
    """W(L) of one point over its growth states and W = A L^alpha fitted on log-log axes.

    ``err`` is the fit's error as fitted; ``quality`` its chi^2 test. The states of one
    pile are correlated (each grows from the last), so the error understates the scatter
    of alpha over piles; compare alphas of different mu with that in mind."""

    point: Point
    n: np.ndarray
    L: np.ndarray
    W: np.ndarray
    W_err: np.ndarray
    alpha: float
    err: float
    amplitude: float
    chi2_dof: float
    min_n: int
    alpha_piles: float = float("nan")  # mean over piles of each pile's own alpha
    alpha_piles_err: float = float("nan")  # its standard error over piles
    n_alpha_piles: int = 0

    @property
    def quality(self) -> an.FitQuality:
        return an.fit_quality(self.chi2_dof, len(self.L) - 2)


def roughness_fit(point: Point, min_n: int = ROUGHNESS_MIN_N) -> RoughnessFit:
    r = point.summary.roughness()
    ok = np.isfinite(r["W"]) & np.isfinite(r["L"]) & (r["W"] > 0) & (r["n"] >= min_n)
    if ok.sum() < 3:
        raise Unavailable(
            f"{point.label()}: {int(ok.sum())} growth states with N >= {min_n}, need 3 for alpha"
        )
    n, L, W, We = r["n"][ok], r["L"][ok], r["W"][ok], r["W_err"][ok]
    lerr = We / W if finite_positive(We) and np.all(r["count"][ok] >= 2) else None
    basis = np.column_stack([np.ones(len(L)), np.log(L)])
    c, cov, chi2 = weighted_linear_fit(basis, np.log(W), lerr)
    err = float(math.sqrt(cov[1, 1]))
    s = point.summary
    try:
        per = (float(s.mean("roughness_alpha")), float(s.sem("roughness_alpha")))
        k = int(s.count("roughness_alpha"))
    except KeyError:  # a summary made before the per-pile exponent was measured
        per, k = (float("nan"), float("nan")), 0
    return RoughnessFit(
        point, n, L, W, We, float(c[1]), err, float(math.exp(c[0])), float(chi2), min_n,
        per[0], per[1] if k >= 2 else float("nan"), k,
    )  # fmt: skip


def roughness_by_mu(data: Data) -> dict[float, RoughnessFit]:
    out = {}
    for mu in data.mus():
        try:
            out[mu] = roughness_fit(data.largest(mu))
        except Unavailable:
            continue
    if not out:
        raise Unavailable("no mu has enough growth states for a roughness exponent")
    return out


def rows(data: Data) -> list[Row]:
    try:
        fits = roughness_by_mu(data)
    except FAILURES as e:
        return [unavailable("roughness exponent alpha", f"{SMALL.text} ... {MU1.text}", str(e))]
    return [
        fit_row(rf, f"roughness exponent alpha at mu = {mu:g}") for mu, rf in sorted(fits.items())
    ]


def row_value(rf: RoughnessFit) -> tuple[float, float]:
    """The alpha a point reports: each pile's own alpha, mean and standard error over
    piles (independent samples) where two piles have one, else the pooled W(L) fit."""
    if np.isfinite(rf.alpha_piles_err):
        return rf.alpha_piles, rf.alpha_piles_err
    return rf.alpha, rf.err


def fit_row(rf: RoughnessFit, label: str) -> Row:
    """The row of one point's W(L) over growth (:func:`row_value`), judged against
    :func:`taichipile.paper.roughness_alpha` at its mu; the pooled fit's chi^2 test decides
    whether W(L) is a power law at all (no verdict where it is rejected)."""
    q = paper.roughness_alpha(rf.point.mu)
    pv, ptxt = (q.value, q.text) if q is not None else (None, None)
    states = (
        f"{len(rf.n)} growth states N = {int(rf.n.min())}..{int(rf.n.max())} "
        f"(L = {rf.L.min():.0f}..{rf.L.max():.0f})"
    )
    a, e = row_value(rf)
    if np.isfinite(rf.alpha_piles_err):  # each pile's own alpha: independent samples
        src = (
            f"each pile's alpha over its {states}, mean \u00b1 standard error over "
            f"{rf.n_alpha_piles} piles; pooled W(L) fit {fmt(rf.alpha, rf.err)} "
            f"({rf.quality.text()})"
        )
    else:
        src = f"pooled W(L) over {states}, {rf.point.n_piles} piles; {rf.quality.text()}"
    # a power law that its W(L) rejects has no exponent to compare, whichever estimate of
    # it the row quotes (the per-pile mean included)
    verdict_text = verdict(a, e, pv, ptxt, rf.quality)
    between = f"\u2248 {SMALL.text} (small mu) ... {MU1.text} (mu = 1)"
    return Row(
        label,
        between if pv is None else f"\u2248 {ptxt}",
        fmt(a, e),
        src,
        verdict_text,
        a,
        e,
        pv,
    )


def _d_roughness(data: Data) -> list[str]:
    try:
        rf = roughness_by_mu(data)
    except FAILURES:
        return []
    if not rf:
        return []
    lo, hi = min(rf), max(rf)
    decades = np.log10(rf[hi].L.max() / rf[hi].L.min())
    return [
        f"Roughness: alpha = {fmt(*row_value(rf[lo]))} at mu = {lo:g} and "
        f"{fmt(*row_value(rf[hi]))} at mu = {hi:g} (paper: about {SMALL.text} -> "
        f"{MU1.text}), each pile's exponent with the standard error over piles. The fit "
        f"spans L = {rf[hi].L.min():.0f}..{rf[hi].L.max():.0f} lambda at mu = {hi:g} "
        f"({decades:.2f} decades; one decade of L needs 100 times the grains)."
    ]


def discussion(data: Data) -> list[str]:
    return paragraphs(data, _d_roughness)


def fig_WandL(data: Data, path: Path, dpi: float) -> Path:
    fits = roughness_by_mu(data)
    fig = style.figure(6.4, 8.0)
    ax1, ax2 = fig.subplots(2, 1)
    mus = sorted(fits)
    for mu, col in zip(mus, style.sequence_colours(len(mus))):
        f = fits[mu]
        yerr = f.W_err if np.isfinite(f.W_err).all() else None
        ax1.errorbar(f.L, f.W, yerr=yerr, fmt="o", ms=2.5, color=col, capsize=1)
        Ls = np.geomspace(f.L.min(), f.L.max(), 30)
        ax1.plot(
            Ls,
            f.amplitude * Ls**f.alpha,
            "-",
            color=col,
            lw=1,
            label=f"\u03bc = {mu:g} (N \u2264 {f.point.n}, {f.point.n_piles} piles): "
            f"pooled fit \u03b1 = {f.alpha:.3f} \u00b1 {f.err:.3f}",
        )
    ax1.set_xscale("log")
    ax1.set_yscale("log")
    plain_log(ax1)
    ax1.set_xlabel("flank length L / \u03bb")
    ax1.set_ylabel("surface width W / \u03bb")
    ax1.legend(fontsize=style.LEGEND_SIZE)
    ax1.grid(alpha=0.3, which="both")
    style.title(
        ax1,
        f"W(L) over the growth states (N \u2265 {ex.ROUGHNESS_MIN_N}) of each \u03bc's largest "
        "piles: mean \u00b1 standard error over piles, fit W = A L^\u03b1",
    )
    a, e = np.array([row_value(fits[m]) for m in mus]).T
    ax2.errorbar(mus, a, yerr=e, fmt="o-", ms=4, capsize=2, label="measured")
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
        "roughness exponent \u03b1(\u03bc) (eq. kpz): each pile's \u03b1, mean \u00b1 "
        "standard error over piles (the pooled fit where one pile)",
    )
    style.suptitle(fig, f"surface roughness (fig. WandL) - campaign {data.label}")
    return _save(fig, path, dpi)


FIGURES = {"WandL": fig_WandL}
