"""The bifurcation length of the force chains against N, one curve per mu
(:func:`taichipile.analysis.chains.bifurcation_length`: a bifurcation is a grain where a
chain of above-local-mean contacts splits on its way down; xi_b = 1 / (n lambda)).

Reads the recordings of the standard points (the floor friction at its default). Figure
``xi_b`` (xi_b and the share of bifurcation grains against N); rows ``bifurcation
length xi_b (mu = ...)``: the exponent of xi_b ~ N^x against the paper's statement
that xi_b does not grow with the pile (x <= 0).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...analysis.chains import BifurcationLength, bifurcation_length
from ...render import style
from ..extract import Data, Unavailable
from ..plots import _save as save
from ..plots import plain_log
from ..rows import Row, fmt
from ._piles import point_piles

NAME = "bifurcations"
PAPER = (
    "xi_b ~ 1/(n lambda) 'is not growing with the system size' (section 'The effect of "
    "surface fluctuations')"
)


def curves(data: Data) -> tuple[BifurcationLength, ...]:
    if "xi_b" not in data.cache:
        piles = []
        for point in data.standard.values():
            try:
                piles += point_piles(data, point)
            except Unavailable:
                continue
        if not piles:
            raise Unavailable("no recording of a standard point: no force chains to read")
        data.cache["xi_b"] = bifurcation_length(piles)
    return data.cache["xi_b"]


def _grows(b: BifurcationLength) -> str:
    x, err = b.slope()
    if b.law is not None and b.law.quality.rejected:
        return "power law rejected; " + (
            "falls with N" if b.xi_b[-1] < b.xi_b[0] else "rises with N"
        )
    k = x / err if err > 0 else np.nan
    if k > 2:
        return f"**grows** with N ({k:.1f}\u03c3)"
    return f"does not grow ({k:+.1f}\u03c3 from 0)"


def rows(data: Data) -> list[Row]:
    out = []
    for b in curves(data):
        x, err = b.slope()
        if not np.isfinite(x):
            continue
        fit = b.law.quality.text() if b.law is not None else "two sizes: no goodness of fit"
        values = ", ".join(f"N = {n:g}: {fmt(x, e)}" for n, x, e in zip(b.n, b.xi_b, b.err))
        out.append(
            Row(
                label=f"bifurcation length xi_b (\u03bc = {b.mu:g})",
                paper=PAPER,
                measured=f"xi_b ~ N^{fmt(x, err)}; {values} \u03bb",
                source=f"{int(b.count.sum())} piles, {len(b.n)} sizes (disjoint seeds)",
                verdict=_grows(b),
                value=x,
                err=err,
                paper_value=None,
                notes=[
                    f"fit: {fit}; share of grains at a bifurcation "
                    + ", ".join(f"{f:.3f}" for f in b.fraction)
                ],
            )
        )
    if not out:
        raise Unavailable("no mu has piles at two sizes: no xi_b(N)")
    return out


def discussion(data: Data) -> list[str]:
    bs = [(b, *b.slope()) for b in curves(data)]
    bs = [q for q in bs if np.isfinite(q[1])]
    if not bs:
        return []
    laws = "; ".join(f"\u03bc = {b.mu:g}: N^{fmt(x, e)}" for b, x, e in bs)
    return [
        "**Bifurcation length.** A bifurcation is a grain where a chain of contacts "
        "carrying more than the mean force at their height splits going down (one chain "
        "contact above, two or more below). xi_b = 1/(n \u03bb) with n the bifurcations per "
        f"unit area of the pile: {laws}. xi_b does not grow with N at any \u03bc measured, "
        "as the paper assumes when it sets xi_b aside as the cause of the breaking of "
        "scaling."
        if all(x <= 2 * e for _, x, e in bs)
        else "**Bifurcation length.** xi_b grows with N at some mu: " + laws + "."
    ]


def draw(data: Data, path: Path, dpi: float) -> Path:
    bs = curves(data)
    fig = style.figure(9.0, 3.6, dpi)
    ax1, ax2 = fig.subplots(1, 2)
    for b, colour in zip(bs, style.sequence_colours(len(bs))):
        lab = f"\u03bc = {b.mu:g}"
        ax1.errorbar(b.n, b.xi_b, b.err, fmt="o-", ms=4, capsize=2, color=colour, label=lab)
        ax2.errorbar(b.n, b.fraction, b.fraction_err, fmt="o-", ms=4, capsize=2, color=colour)
    for ax in (ax1, ax2):
        ax.set_xscale("log")
        ax.set_xlabel("N")
    ax1.set_yscale("log")
    plain_log(ax1)
    plain_log(ax2, "x")
    ax1.set_ylabel("\u03be_b = 1/(n \u03bb) [\u03bb]")
    ax2.set_ylabel("share of grains at a bifurcation")
    style.title(ax1, "bifurcation length (mean \u00b1 s.e. over piles)")
    style.title(ax2, "bifurcation points per grain")
    ax1.legend(fontsize=style.LEGEND_SIZE, ncol=2)
    return save(fig, path, dpi)


FIGURES = {"xi_b": draw}
