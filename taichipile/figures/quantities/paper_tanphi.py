"""tan(phi) against mu at the paper's N (the paper scale's tan(phi) points): eq. (pade)
fitted there with its chi^2 test (a rejected fit gives no verdict on C1 and phi_max), and
figure ``paper_tanphi`` with the paper's law at the same N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ... import paper
from ...render import style
from .. import extract as ex
from ..extract import Data, Unavailable
from ..plots import _save, plain_log
from ..rows import fmt, verdict
from . import angle
from .paper_points import PointsContext, figure_lines

NAME = "paper_tanphi"
TANPHI_FIGURE = "paper_tanphi"


def tan_n(ctx: PointsContext) -> int:
    """The N of the tan(phi) points (the paper's N = 3000 when there are none)."""
    return next((p.n for p in ctx.points if p.statistic is None), paper.PADE_N)


@dataclass
class PadeRows:
    """The Pade law fitted at the tan(phi) points' N: the fit (None with ``why``)."""

    n: int
    fit: object | None = None
    why: str = ""
    c1: str = ""
    phi_max: str = ""
    quality: str = ""


def pade_rows(data: ex.Data | None, n: int) -> PadeRows:
    """C1 and phi_max of eq. (pade) at ``n`` with their verdicts (a fit that fails the
    chi^2 test is reported as failed: no verdict on its parameters)."""
    out = PadeRows(n)
    if data is None:
        out.why = "no summary yet"
        return out
    try:
        pr = angle.pade(data, n)
    except ex.Unavailable as e:
        out.why = str(e)
        return out
    f, q = pr.fit, pr.quality
    out.fit = pr
    out.quality = q.text() if pr.weighted else "unweighted (a point with one pile): no chi^2 test"
    if pr.left_out:
        out.quality += "; left out, one pile and no error bar: mu = " + ", ".join(
            f"{m:g}" for m in pr.left_out
        )
    out.c1 = f"C1 = {fmt(f.C1, f.C1_err)} (paper {paper.C1.text}): " + verdict(
        f.C1, f.C1_err, paper.C1.value, paper.C1.text, q
    )
    pm, pe = math.degrees(f.phi_max), math.degrees(f.phi_max_err)
    deg = "\u00b0"
    out.phi_max = f"phi_max = {fmt(pm, pe, deg)} (paper {paper.PHI_MAX_DEG.text}{deg}): " + verdict(
        pm, pe, paper.PHI_MAX_DEG.value, paper.PHI_MAX_DEG.text, q
    )
    if not pr.weighted:
        out.c1 += " (unweighted fit: no error bar from independent piles)"
    return out


def fig_paper_tanphi(data: Data | None, n: int, pade, path: Path, dpi: float) -> Path:
    """tan(phi) against mu at N = ``n`` with the Pade law fitted there (``pade``: an
    extract.PadeResult, or None) and the paper's law at the same N."""
    if data is None:
        raise Unavailable("no summary yet")
    t = angle.tan_vs_mu(data, n)
    if not len(t.mu):
        raise Unavailable(f"no tan(phi) point at N = {n} has piles yet")
    fig = style.figure(6.4, 4.8)
    ax = fig.add_subplot()
    err = np.where(t.count >= 2, t.tan_err, np.nan)
    ax.errorbar(t.mu, t.tan, yerr=err, fmt="o", ms=4, capsize=2, label="measured (piles: "
                + ", ".join(str(int(k)) for k in t.count) + ")")  # fmt: skip
    mus = np.geomspace(min(t.mu.min(), 0.005), max(t.mu.max(), 1.0) * 1.2, 200)
    if pade is not None:
        f, q = pade.fit, pade.quality
        tag = " (fit rejected)" if q.rejected else ""
        ax.plot(mus, f(mus), "b-", lw=1.2, label=f"C1 \u03bc/(1 + C2 \u03bc): C1 = {f.C1:.3g}, "
                f"\u03c6_max = {math.degrees(f.phi_max):.1f}\u00b0{tag}")  # fmt: skip
    law = np.array([paper.tan_phi(m, n) for m in mus])
    ax.plot(mus, law, "k--", lw=0.8, label=f"paper's law at N = {n}")
    ax.set_xscale("log")
    plain_log(ax, "x")
    ax.set_xlabel("\u03bc (grain-grain friction)")
    ax.set_ylabel("tan \u03c6")
    ax.legend(fontsize=style.LEGEND_SIZE)
    ax.grid(alpha=0.3)
    style.title(ax, f"tan \u03c6 against \u03bc at N = {n}: triangle fit per pile, mean \u00b1 "
           "standard error over piles (none for one pile)")  # fmt: skip
    style.suptitle(fig, f"angle of repose at the paper's N (fig. tanphi) - campaign {data.label}")
    return _save(fig, path, dpi)


def tan_data(ctx: PointsContext) -> Data | None:
    """The tan(phi) points as the statuses found them (each from the root that holds it
    in the default reading), as one summary's standard family: what the Pade fit and the
    figure read. None where no tan(phi) point has piles."""
    from . import paper_points

    st = paper_points.of(ctx)
    found = [st[p.name] for p in ctx.points if p.statistic is None and st[p.name].piles]
    if not found:
        return None
    first = found[0].data
    labels = list(dict.fromkeys(s.data.label for s in found))
    standard = {(s.summary_point.mu, s.summary_point.n): s.summary_point for s in found}
    return Data(first.root, first.summary, " + ".join(labels), standard, {})


def of(ctx: PointsContext) -> PadeRows:
    if "pade" not in ctx.cache:
        data = tan_data(ctx)
        if data is None and ctx.data is not None:
            out = PadeRows(tan_n(ctx), why=f"no tan(phi) point at N = {tan_n(ctx)} has piles yet")
            ctx.cache["pade"] = out
        else:
            ctx.cache["pade"] = pade_rows(data, tan_n(ctx))
    return ctx.cache["pade"]


def figures(ctx: PointsContext) -> dict:
    def draw(path, dpi):
        data = tan_data(ctx)
        if data is None and ctx.data is not None:
            raise Unavailable(f"no tan(phi) point at N = {tan_n(ctx)} has piles yet")
        return fig_paper_tanphi(data, tan_n(ctx), of(ctx).fit, path, dpi)

    return {TANPHI_FIGURE: draw}


def section(ctx: PointsContext) -> list[str]:
    pade, n_tan = of(ctx), tan_n(ctx)
    lines = [f"## tan(phi) against mu at N = {n_tan} and the Pade law", ""]
    if pade.fit is not None:
        lines += [
            f"Eq. (pade) fitted at N = {n_tan}, {pade.quality}:",
            "",
            f"- {pade.c1}",
            f"- {pade.phi_max}",
            "",
        ]
    else:
        lines += [f"No Pade fit at N = {n_tan}: {pade.why}.", ""]
    return lines + figure_lines(TANPHI_FIGURE, ctx.status)
