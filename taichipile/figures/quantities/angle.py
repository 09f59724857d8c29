"""The angle of repose: tan(phi) against mu (eq. pade) and against N (tan phi ~ N^-x).

Reads the standard points' tan(phi). Figure ``tanphi``; rows C1 and phi_max of the Pade
law (fitted, and model-free at the smallest and largest mu), the N exponent (joint and
per mu), phi at mu = 1 against the paper's law carried to the same N.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ... import paper
from ... import theory as th
from ...render import style
from .. import extract as ex
from ..extract import Data, Unavailable
from ..plots import _save, piles_text, plain_log
from ..rows import FAILURES, Row, fmt, paragraphs, unavailable, verdict

NAME = "angle"
ROW_LABELS = (
    "C1 of the Pade law",
    "phi_max of the Pade law",
    "N exponent of tan phi",
    "phi at mu = 1",
)
PAPER_PADE = (paper.C1.value, math.radians(paper.PHI_MAX_DEG.value))  # C1, phi_max
PHI_MAX_TEXT = f"{paper.PHI_MAX_DEG.text}\u00b0"
N_EXPONENT_TEXT = f"\u2248 {paper.N_EXPONENT.text}"


def law_pull(mu: float, n: int, tan: float, tan_err: float) -> tuple[float, float, float]:
    """(the paper's tan phi at (mu, n), its printed precision, |tan - law| in combined
    uncertainties): eq. (pade) at N = 3000 carried to ``n`` by (n / 3000)^-0.12."""
    law, prec = paper.tan_phi(mu, n), paper.tan_phi_precision(mu, n)
    return law, prec, abs(tan - law) / math.hypot(tan_err if np.isfinite(tan_err) else 0.0, prec)


def matched_tan_row(label: str, mu: float, n: int, phi: float, phi_err: float, src: str) -> Row:
    """tan(phi) measured at (mu, n) against the paper's law carried to the same n
    (:func:`law_pull`)."""
    tan, tan_err = math.tan(phi), phi_err / math.cos(phi) ** 2
    law, prec, k = law_pull(mu, n, tan, tan_err)
    verdict_text = f"consistent ({k:.1f}\u03c3)" if k <= 2 else f"**differs** ({k:.1f}\u03c3)"
    return Row(
        label,
        f"tan \u03c6 = {law:.3f} \u00b1 {prec:.3f} (eq. pade at N = {paper.PADE_N} carried to "
        f"N = {n} by N^-{paper.N_EXPONENT.text}; the bare {paper.PHI_STRESS_MU1.text} rad of "
        "the stress section gives no N)",
        f"tan \u03c6 = {fmt(tan, tan_err)} (\u03c6 = {fmt(phi, phi_err, ' rad')})",
        src,
        verdict_text,
        tan,
        tan_err,
        law,
    )


def _model_free_pade_rows(pr: ex.PadeResult) -> list[Row]:
    """What the Pade law's parameters stand for, read without the law: tan(phi) / mu at
    the smallest mu (-> C1) and tan(phi) at the largest (-> tan phi_max), each against the
    paper's law at the same mu and N."""
    t = pr.table
    out = []
    for k, what in ((int(np.argmin(t.mu)), "C1"), (int(np.argmax(t.mu)), "phi_max")):
        mu = float(t.mu[k])
        row = matched_tan_row(
            f"{what} of the Pade law, model-free: tan phi at mu = {mu:g}, N = {pr.n}",
            mu,
            pr.n,
            float(t.phi[k]),
            float(t.phi_err[k]),
            f"{int(t.count[k])} piles; no fitted law",
        )
        out.append(row)
    return out


def _pade_rows(data: Data) -> list[Row]:
    try:
        pr = ex.pade(data)
        f = pr.fit
        src = (
            f"N = {pr.n}, mu = {', '.join(f'{m:g}' for m in pr.table.mu)} "
            f"({int(pr.table.count.min())}-{int(pr.table.count.max())} piles each); "
            f"chi2/dof = {f.chi2_dof:.2g}"
            if pr.weighted
            else f"N = {pr.n}, unweighted (a point with one pile)"
        )
        c1 = paper.C1
        rows = [
            Row(
                "C1 of the Pade law",
                c1.text,
                fmt(f.C1, f.C1_err),
                src,
                verdict(f.C1, f.C1_err, c1.value, c1.text, pr.quality),
                f.C1,
                f.C1_err,
                c1.value,
            )
        ]
        pm, pe = math.degrees(f.phi_max), math.degrees(f.phi_max_err)
        pmq = paper.PHI_MAX_DEG
        rows.append(
            Row(
                "phi_max of the Pade law",
                PHI_MAX_TEXT,
                fmt(pm, pe, "\u00b0"),
                src,
                verdict(pm, pe, pmq.value, pmq.text, pr.quality),
                pm,
                pe,
                pmq.value,
            )
        )
        return rows + _model_free_pade_rows(pr)
    except FAILURES as e:
        return [
            unavailable("C1 of the Pade law", paper.C1.text, str(e)),
            unavailable("phi_max of the Pade law", PHI_MAX_TEXT, str(e)),
        ]


def _exponent_rows(data: Data) -> list[Row]:
    q = paper.N_EXPONENT
    try:
        se = ex.size_exponents(data)
        rows = [
            Row(
                "N exponent of tan phi (joint, one x for all mu)",
                N_EXPONENT_TEXT,
                fmt(se.x, se.err),
                f"tan phi ~ A_mu N^-x over mu = {', '.join(f'{m:g}' for m in se.mus)}, "
                f"N = {', '.join(str(n) for n in sorted({n for _, n in data.standard}))}; "
                f"chi2/dof = {se.chi2_dof:.2g}",
                verdict(se.x, se.err, q.value, q.text, se.quality),
                se.x,
                se.err,
                q.value,
            )
        ]
        for mu, (x, e, k) in sorted(se.per_mu.items()):
            rows.append(
                Row(
                    f"N exponent of tan phi at mu = {mu:g}",
                    N_EXPONENT_TEXT,
                    fmt(x, e),
                    f"{k} sizes",
                    verdict(x, e, q.value, q.text),
                    x,
                    e,
                    q.value,
                )
            )
        return rows
    except FAILURES as e:
        return [unavailable("N exponent of tan phi", N_EXPONENT_TEXT, str(e))]


def _phi1_row(data: Data) -> Row:
    try:
        mu1 = data.nearest_mu(1.0)
        v = ex.phi_at(data, mu1)
        n1 = data.largest(mu1).n
        lab = f"phi at mu = 1, N = {n1}" + ("" if mu1 == 1.0 else f" (nearest: mu = {mu1:g})")
        return matched_tan_row(lab, mu1, n1, v.value, v.err, f"{v.where}, {v.piles} piles")
    except FAILURES as e:
        return unavailable("phi at mu = 1", f"\u2248 {paper.PHI_STRESS_MU1.text} rad", str(e))


def rows(data: Data) -> list[Row]:
    return _pade_rows(data) + _exponent_rows(data) + [_phi1_row(data)]


def _floor_model(data: Data) -> str | None:
    if not data.standard:
        return None
    return next(iter(data.standard.values())).summary.params.model.floor


def _d_pade(data: Data) -> list[str]:
    try:
        pr = ex.pade(data)
    except FAILURES:
        return []
    floor = _floor_model(data)
    f = pr.fit
    line = (
        f"Pade law at N = {pr.n}: C1 = {fmt(f.C1, f.C1_err)}, phi_max = "
        f"{fmt(math.degrees(f.phi_max), math.degrees(f.phi_max_err), ' deg')} (paper "
        f"{paper.C1.text}, {paper.PHI_MAX_DEG.text} deg)."
    )
    t = pr.table
    c2p = th.pade_C2(*PAPER_PADE)
    k = int(np.argmin(t.mu))
    law = paper.C1.value * t.mu[k] / (1 + c2p * t.mu[k])
    ratio = t.tan[k] / law
    line += (
        f" At the smallest mu = {t.mu[k]:g} the piles stand at tan phi = "
        f"{fmt(t.tan[k], t.tan_err[k])}, {ratio:.1f} times the paper's law ({law:.3g})"
    )
    if floor is not None and ratio > 1.5:
        line += (
            f"; these piles were grown with floor = {floor!r}"
            + (" (a grain touching the floor is held there)" if floor == "fixed" else "")
            + ". At small mu the floor, not the grain friction, holds the flanks up, which "
            "is where the paper's unstated floor model matters most (README, 'The floor, "
            "where the paper is ambiguous'); the size dependence (next item) is far too weak "
            "to explain a factor like this"
        )
    return [line + "."]


def _d_size(data: Data) -> list[str]:
    try:
        se, pr = ex.size_exponents(data), ex.pade(data)
    except FAILURES:
        return []
    target = paper.PADE_N
    k = int(np.argmax(pr.table.mu))
    tan = pr.table.tan[k]
    ext = tan * (target / pr.n) ** (-se.x)
    return [
        f"Size: with the measured exponent x = {fmt(se.x, se.err)}, tan phi at mu = "
        f"{pr.table.mu[k]:g} extrapolated from N = {pr.n} to the paper's N = {target} is "
        f"{ext:.3f} (phi = {math.atan(ext):.3f} rad); measured here {tan:.3f}."
    ]


def _d_phi1(data: Data) -> list[str]:
    try:
        mu1 = data.nearest_mu(1.0)
        v = ex.phi_at(data, mu1)
    except FAILURES:
        return []
    n = data.largest(mu1).n
    law = paper.tan_phi(mu1, n)
    return [
        f"phi at mu = {mu1:g}, N = {n}: tan phi = {math.tan(v.value):.3f} against the paper's "
        f"law carried to the same N, {law:.3f} (eq. pade at N = {paper.PADE_N}, "
        f"{paper.tan_phi(mu1, paper.PADE_N):.3f}, times (N / {paper.PADE_N})"
        f"^-{paper.N_EXPONENT.text}). The {paper.PHI_STRESS_MU1.text} rad the paper quotes "
        "with its stress fields names no N, so it is not compared."
    ]


def discussion(data: Data) -> list[str]:
    return paragraphs(data, _d_pade, _d_size, _d_phi1)


def fig_tanphi(data: Data, path: Path, dpi: float) -> Path:
    pr = ex.pade(data)
    fig = style.figure(6.4, 7.6)
    ax1, ax2 = fig.subplots(2, 1)
    t = pr.table
    ax1.errorbar(t.mu, t.tan, yerr=t.tan_err, fmt="o", ms=4, capsize=2, label="measured")
    mus = np.geomspace(min(t.mu.min(), 0.005), max(t.mu.max(), 1.0) * 1.2, 200)
    f = pr.fit
    ax1.plot(
        mus,
        f(mus),
        "b-",
        lw=1.2,
        label=f"C1 \u03bc/(1 + C2 \u03bc): C1 = {f.C1:.3g} \u00b1 {f.C1_err:.2g}, "
        f"\u03c6_max = {math.degrees(f.phi_max):.1f}\u00b0 "
        f"\u00b1 {math.degrees(f.phi_max_err):.1f}",
    )
    c1, pm = PAPER_PADE
    c2 = th.pade_C2(c1, pm)
    ax1.plot(
        mus,
        c1 * mus / (1 + c2 * mus),
        "k--",
        lw=0.8,
        label=f"paper: C1 = {paper.C1.text}, \u03c6_max = {PHI_MAX_TEXT}",
    )
    ax1.set_xscale("log")
    plain_log(ax1, "x")
    ax1.set_xlabel("\u03bc (grain-grain friction)")
    ax1.set_ylabel("tan \u03c6")
    ax1.legend(fontsize=style.LEGEND_SIZE)
    ax1.grid(alpha=0.3)
    style.title(
        ax1,
        f"tan \u03c6 against \u03bc at N = {pr.n} (triangle fit per pile, mean \u00b1 standard "
        f"error; {piles_text([data.standard[(m, pr.n)] for m in t.mu])})",
    )
    try:
        se = ex.size_exponents(data)
        x, xe = se.x, se.err
        mus_txt = ", ".join(f"{m:g}" for m in se.mus)
        xt = f"x = {x:.3f} \u00b1 {xe:.3f} (joint fit over \u03bc = {mus_txt})"
    except Unavailable as e:
        x = paper.N_EXPONENT.value
        xt = f"x = {paper.N_EXPONENT.text} (the paper's; ours unavailable: {e})"
    ns = sorted({n for _, n in data.standard})
    for n, col in zip(ns, style.sequence_colours(len(ns))):
        tt = ex.tan_vs_mu(data, n)
        sc = tt.n**x
        ax2.errorbar(
            tt.mu,
            tt.tan * sc,
            yerr=tt.tan_err * sc,
            fmt="o-",
            ms=3,
            lw=0.8,
            capsize=2,
            color=col,
            label=f"N = {n}",
        )
    ax2.set_xscale("log")
    plain_log(ax2, "x")
    ax2.set_xlabel("\u03bc")
    ax2.set_ylabel(f"tan \u03c6 \u00b7 N^{x:.3f}")
    ax2.legend(fontsize=style.LEGEND_SIZE, ncol=2)
    ax2.grid(alpha=0.3)
    style.title(ax2, f"data collapse tan \u03c6 \u00b7 N^x (paper: x {N_EXPONENT_TEXT}); {xt}")
    style.suptitle(fig, f"angle of repose (fig. tanphi) - campaign {data.label}")
    return _save(fig, path, dpi)


FIGURES = {"tanphi": fig_tanphi}
