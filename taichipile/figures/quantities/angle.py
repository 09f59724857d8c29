"""The angle of repose: tan(phi) against mu (eq. pade) and against N (tan phi ~ N^-x).

Reads the standard points' tan(phi) (:func:`tan_vs_mu`, :func:`tan_vs_n`, the Pade fit
:func:`pade`, the size exponents :func:`size_exponents`, :func:`phi_at`). Figure
``tanphi``; rows C1 and phi_max of the Pade law (fitted, and model-free at the smallest
and largest mu), the N exponent (joint and per mu), phi at mu = 1 against the paper's
law carried to the same N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from ... import analysis as an
from ... import paper
from ... import theory as th
from ...analysis._util import weighted_linear_fit
from ...render import style
from ..extract import Data, Point, Unavailable, Value, finite_positive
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


# --------------------------------------------------------------------------- angle of repose
@dataclass(frozen=True, eq=False)
class TanTable:
    """tan(phi) and phi per point: arrays over the points, sorted by ``key``."""

    key: np.ndarray
    mu: np.ndarray
    n: np.ndarray
    tan: np.ndarray
    tan_err: np.ndarray
    phi: np.ndarray
    phi_err: np.ndarray
    count: np.ndarray


def _tan_table(points: list[Point], by: str) -> TanTable:
    rows = []
    for p in points:
        s = p.summary
        rows.append(
            (
                p.mu if by == "mu" else p.n,
                p.mu,
                p.n,
                float(s.mean("tan_phi")),
                float(s.sem("tan_phi")),
                float(s.mean("phi")),
                float(s.sem("phi")),
                p.n_piles,
            )
        )
    rows.sort()
    a = np.array(rows, dtype=float).reshape(-1, 8)
    return TanTable(*(a[:, k] for k in range(7)), a[:, 7].astype(int))


def tan_vs_mu(data: Data, n: int) -> TanTable:
    return _tan_table([p for (m, k), p in data.standard.items() if k == n], "mu")


def tan_vs_n(data: Data, mu: float) -> TanTable:
    return _tan_table([p for (m, k), p in data.standard.items() if m == mu], "n")


@dataclass(frozen=True, eq=False)
class PadeResult:
    """The Pade fit at the mu sweep's N, with its errors as fitted (never scaled by
    sqrt(chi2/dof)): ``quality`` says whether the law describes the points at all."""

    fit: th.PadeFit
    n: int
    table: TanTable
    weighted: bool
    left_out: tuple[float, ...] = ()  # mu of points without an error bar, not fitted

    @property
    def quality(self) -> an.FitQuality:
        dof = len(self.table.mu) - 2 if self.weighted else 0
        return an.fit_quality(self.fit.chi2_dof, dof)


def pade(data: Data, n: int | None = None) -> PadeResult:
    """Eq. (pade) fitted to tan(phi) against mu at ``n`` (default: the mu sweep's N)
    (th.fit_pade): weighted by the errors over piles, over the points that have one when
    three or more do (the others are ``left_out``), else unweighted over every point."""
    n = data.sweep_n() if n is None else int(n)
    t = tan_vs_mu(data, n)
    if len(t.mu) < 3:
        raise Unavailable(f"a Pade fit needs >= 3 values of mu at one N; N = {n} has {len(t.mu)}")
    has_err = np.isfinite(t.tan_err) & (t.tan_err > 0)
    left_out: tuple[float, ...] = ()
    if has_err.sum() >= 3 and not has_err.all():
        left_out = tuple(float(m) for m in t.mu[~has_err])
        t = TanTable(*(getattr(t, f.name)[has_err] for f in fields(TanTable)))
    w = finite_positive(t.tan_err)
    try:
        fit = th.fit_pade(t.mu, t.tan, t.tan_err if w else None)
    except (RuntimeError, ValueError) as e:
        raise Unavailable(f"the Pade fit failed: {e}") from None
    if not (np.isfinite(fit.C1) and np.isfinite(fit.C2) and fit.C2 > 0):
        raise Unavailable(f"the Pade fit gave no saturation (C1 = {fit.C1:.3g}, C2 = {fit.C2:.3g})")
    return PadeResult(fit, n, t, w, left_out)


@dataclass(frozen=True, eq=False)
class SizeExponents:
    """tan(phi) ~ A_mu N^-x: ``per_mu`` {mu: (x, err, sizes)} for mu with >= 3 sizes, and
    the joint fit with one x for every mu with >= 2 sizes (its own amplitude per mu; its
    error as fitted, ``quality`` its chi^2 test)."""

    per_mu: dict[float, tuple[float, float, int]]
    x: float
    err: float
    chi2_dof: float
    mus: tuple[float, ...]
    amplitude: dict[float, float]
    weighted: bool
    dof: int = 0

    @property
    def quality(self) -> an.FitQuality:
        return an.fit_quality(self.chi2_dof, self.dof if self.weighted else 0)


def size_exponents(data: Data) -> SizeExponents:
    per_mu: dict[float, tuple[float, float, int]] = {}
    tables = {mu: tan_vs_n(data, mu) for mu in data.mus()}
    tables = {mu: t for mu, t in tables.items() if len(t.n) >= 2}
    if not tables:
        raise Unavailable("no mu has tan(phi) at two sizes N or more")
    for mu, t in tables.items():
        if len(t.n) >= 3:
            w = finite_positive(t.tan_err)
            x, e, _ = an.fit_size_exponent(t.n, t.tan, t.tan_err if w else None)
            per_mu[mu] = (x, e, len(t.n))
    mus = tuple(sorted(tables))
    rows, y, err = [], [], []
    for k, mu in enumerate(mus):
        t = tables[mu]
        for n, tan, te in zip(t.n, t.tan, t.tan_err):
            r = np.zeros(len(mus) + 1)
            r[k] = 1.0
            r[-1] = -math.log(n)
            rows.append(r)
            y.append(math.log(tan))
            err.append(te / tan)
    basis = np.array(rows)
    if len(y) < len(mus) + 2:
        raise Unavailable(
            f"a joint size exponent needs more sizes than mu values + 1 ({len(y)} points, "
            f"{len(mus)} mu)"
        )
    w = finite_positive(err)
    c, cov, chi2 = weighted_linear_fit(basis, np.array(y), np.array(err) if w else None)
    return SizeExponents(
        per_mu=per_mu,
        x=float(c[-1]),
        err=float(math.sqrt(cov[-1, -1])),
        chi2_dof=float(chi2),
        mus=mus,
        amplitude={mu: float(math.exp(c[k])) for k, mu in enumerate(mus)},
        weighted=w,
        dof=len(y) - len(mus) - 1,
    )


def phi_at(data: Data, mu: float) -> Value:
    p = data.largest(mu)
    s = p.summary
    return Value(float(s.mean("phi")), float(s.sem("phi")), p.label(), p.n_piles)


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


def _model_free_pade_rows(pr: PadeResult) -> list[Row]:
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
        pr = pade(data)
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
        se = size_exponents(data)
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
        v = phi_at(data, mu1)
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
        pr = pade(data)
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
        se, pr = size_exponents(data), pade(data)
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
        v = phi_at(data, mu1)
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
    pr = pade(data)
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
        se = size_exponents(data)
        x, xe = se.x, se.err
        mus_txt = ", ".join(f"{m:g}" for m in se.mus)
        xt = f"x = {x:.3f} \u00b1 {xe:.3f} (joint fit over \u03bc = {mus_txt})"
    except Unavailable as e:
        x = paper.N_EXPONENT.value
        xt = f"x = {paper.N_EXPONENT.text} (the paper's; ours unavailable: {e})"
    ns = sorted({n for _, n in data.standard})
    for n, col in zip(ns, style.sequence_colours(len(ns))):
        tt = tan_vs_mu(data, n)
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
