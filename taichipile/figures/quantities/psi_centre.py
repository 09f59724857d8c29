"""Psi(S), the direction of the principal stress across the pile: the centre series
alpha S - beta S^3 + gamma S^5 (eq. psiex), the tanh closure (eq. psifit), and Psi near
the surface against (pi - 2 phi)/4.

Reads ``extract.psi_analysis`` of the largest N at the mu nearest 1 (bulk rows, folded),
and at the mu nearest 0.1, 0.35 and 1 for alpha against mu (the paper's mechanism for
the dip: alpha past alpha_c). Figures ``fit`` and ``psifit2``; rows alpha against mu,
alpha, beta, gamma, beta of the tanh, Psi near the surface; discussion: how correlated
the three coefficients are, and alpha against alpha_c.

Calibration (issue 22 section 5): where the campaign's per-pile fields sit beside the
summary (:data:`.closures.PER_PILE_FILE`, with the per-pile stress on the Psi cells), the
series fit is judged by its diagonal chi^2 calibrated by a pile bootstrap and its
coefficients carry the bootstrap spread of refits as their errors
(:func:`taichipile.figures.perpile.series_test`); the tanh row quotes the closures'
calibrated test of the same fit (:mod:`.closures`). Without them the rows say
"uncalibrated (per-pile fields not kept)".
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ... import analysis as an
from ... import paper
from ... import theory as th
from ...render import style
from .. import extract as ex
from .. import perpile
from ..extract import Data
from ..plots import _save
from ..rows import FAILURES, Row, fmt, paragraphs, unavailable, verdict
from . import closures as cq
from .s_m import field_analysis

NAME = "psi_centre"
ROW_LABELS = tuple(f"{c} of Psi near the centre" for c in ("alpha", "beta", "gamma"))
COEFFICIENTS = ("alpha", "beta", "gamma")
ALPHA_MUS = (0.1, 0.35, 1.0)  # alpha of the centre series against mu (issue 10)
PAPER_CENTRE_TEXT = ", ".join(f"{q.value:.2f}" for q in paper.PSI_CENTRE)


def _side(v: float, e: float, ref: float) -> str:
    """'above' / 'below' ref by more than 2 errors, else 'at'."""
    if np.isfinite(e) and abs(v - ref) <= 2 * e:
        return f"at it ({abs(v - ref) / e:.1f}\u03c3)" if e > 0 else "at it"
    return "above" if v > ref else "below"


def calibrated_series(data: Data, pa: ex.PsiAnalysis) -> perpile.SeriesTest | str:
    """The point's series fit judged by a pile bootstrap, or why there is none."""
    key = "series_calibrated"
    if key in pa.point.cache:
        return pa.point.cache[key]
    fields = cq.pile_fields_for(data, pa.point)
    if isinstance(fields, str):
        return fields
    if not fields.psi_stress.size:
        return f"{cq.UNCALIBRATED}: the per-pile fields keep no stress on the Psi cells"
    S, _, e = pa.points
    good = np.isfinite(e) & (e > 0)
    if not cq.same_cells(fields.psi_S, S[good]):
        return f"{cq.UNCALIBRATED}: {cq.OTHER_CELLS}"
    s_max = pa.series.s_max if pa.series is not None else 0.6
    t = perpile.series_test(fields, s_max=s_max)
    pa.point.cache[key] = t
    return t


def _series_quality(data: Data, pa: ex.PsiAnalysis) -> tuple[an.FitQuality, str, object]:
    """(the fit quality a verdict uses, what the source says about it, the test or None)."""
    s = pa.series
    t = calibrated_series(data, pa)
    if isinstance(t, str):
        q = an.fit_quality(s.chi2_dof, s.n_points - 3)
        return q, f"{q.text()}; {t}", None
    return (
        t.quality,
        f"diagonal chi2/dof = {s.chi2_dof:.2g}; calibrated by a pile bootstrap: {t.test.text()}",
        t,
    )


def _alpha_rows(data: Data) -> list[Row]:
    out = []
    for mu in sorted({data.nearest_mu(m) for m in ALPHA_MUS} if data.standard else []):
        try:
            pam = ex.psi_analysis(data.largest(mu))
        except FAILURES:
            continue
        if pam.series is None:
            continue
        s = pam.series
        q, how, t = _series_quality(data, pam)
        err = s.alpha_err if t is None else t.errors[0]  # type: ignore[attr-defined]
        out.append(
            Row(
                f"alpha of Psi near the centre against mu: mu = {mu:g}",
                "alpha grows with mu; a dip needs alpha past alpha_c",
                fmt(s.alpha, err),
                f"{pam.point.label()}, {pam.point.n_piles} piles, {s.n_points} plaquettes; "
                f"alpha_c = {th.alpha_c(paper.PSI_CENTRE[1].value):.3f} at the paper's beta; "
                + how,
                "**fit rejected**" if q.rejected else "-",
                s.alpha,
                err,
            )
        )
    return out


def _series_rows(data: Data, pa: ex.PsiAnalysis | None, why_failed: str | None) -> list[Row]:
    paper_fit = tuple(
        (k, q.value, f"{q.value:.2f}") for k, q in zip(COEFFICIENTS, paper.PSI_CENTRE)
    )
    if pa is None or pa.series is None:
        why = (pa.why.get("series") if pa is not None else why_failed) or "no field"
        return [
            unavailable(f"{name} of Psi near the centre", ptxt, why) for name, _, ptxt in paper_fit
        ]
    s = pa.series
    q, how, t = _series_quality(data, pa)
    src = (
        f"{pa.point.label()}, {pa.point.n_piles} piles: eq. (psiex) on the folded Psi, "
        f"rows z >= 4.8, 0 < S <= {s.s_max:g}, {s.n_points} plaquettes, {how}"
        + ("" if t is None else "; errors: the bootstrap spread of refits")
    )
    out = []
    for k, (name, pv, ptxt) in enumerate(paper_fit):
        v, e = getattr(s, name), getattr(s, name + "_err")
        if t is not None:
            e = t.errors[k]  # type: ignore[attr-defined]
        out.append(
            Row(
                f"{name} of Psi near the centre",
                ptxt,
                fmt(v, e),
                src,
                verdict(v, e, pv, ptxt, q),
                v,
                e,
                pv,
            )
        )
    return out


def _tanh_quality(data: Data, pa: ex.PsiAnalysis) -> tuple[an.FitQuality, str]:
    """The tanh fit's quality for its verdict: the closures' calibrated test of the same
    fit on the same cells where there is one, else the chi2 law (and said so)."""
    t = pa.tanh
    diag = an.fit_quality(t.chi2_dof, t.n_points - 1)
    try:
        c = cq.case(pa.point)
        cq._calibrate(data, c)
    except ex.Unavailable:
        return diag, f"chi2/dof = {t.chi2_dof:.2g} ({cq.UNCALIBRATED})"
    cb = c.calibrated.psi.get("tanh") if c.calibrated is not None else None
    if cb is None:
        return diag, f"chi2/dof = {t.chi2_dof:.2g} ({c.calibration})"
    return (
        cb.quality(1),
        f"chi2/dof = {t.chi2_dof:.2g}; calibrated by a pile bootstrap (the closures' tanh "
        f"test): p = {cb.p_text}, rms {cb.rms:.3g}",
    )


def _tanh_row(data: Data, pa: ex.PsiAnalysis) -> Row:
    t, q = pa.tanh, paper.TANH_BETA
    quality, how = _tanh_quality(data, pa)
    return Row(
        "beta of eq. (psifit), tanh closure",
        q.text,
        fmt(t.beta, t.err),
        f"phi = {t.phi:.3f} fixed, {t.n_points} plaquettes, {how}",
        verdict(t.beta, t.err, q.value, q.text, quality),
        t.beta,
        t.err,
        q.value,
    )


def _surface_error(data: Data, pa: ex.PsiAnalysis) -> tuple[float, str]:
    """The error of the mean Psi near the surface: its pile bootstrap where per-pile
    fields exist (the plaquettes' scatter-widened error takes them as independent)."""
    sv = pa.surface
    fields = cq.pile_fields_for(data, pa.point)
    if isinstance(fields, str) or not fields.psi_stress.size:
        why = fields if isinstance(fields, str) else cq.UNCALIBRATED
        return sv.err, f"error: the plaquettes' scatter ({why})"
    S, _, e = pa.points
    good = np.isfinite(e) & (e > 0)
    if not cq.same_cells(fields.psi_S, S[good]):
        return sv.err, f"error: the plaquettes' scatter ({cq.UNCALIBRATED}: {cq.OTHER_CELLS})"
    try:
        mean, err, cells = perpile.window_mean_bootstrap(fields, e[good])
    except ValueError as e:
        return sv.err, f"error: the plaquettes' scatter ({cq.UNCALIBRATED}: {e})"
    if not np.isclose(mean, sv.value, rtol=1e-6, atol=1e-9):
        return sv.err, f"error: the plaquettes' scatter ({cq.UNCALIBRATED}: {cq.OTHER_CELLS})"
    return err, (
        f"error: the pile bootstrap of the same mean over {cells} plaquettes (the "
        f"plaquettes' scatter would say {sv.err:.2g})"
    )


def _surface_row(data: Data, pa: ex.PsiAnalysis) -> Row:
    sv = pa.surface
    a = (math.pi - 2 * pa.phi) / 4
    phi_p = paper.PHI_STRESS_MU1
    err, how = _surface_error(data, pa)
    return Row(
        "Psi near the surface (0.8 < S <= 1) against (pi - 2 phi)/4",
        f"above (pi - 2phi)/4 = {(math.pi - 2 * phi_p.value) / 4:.2f} (mu = 1, phi = {phi_p.text})",
        fmt(sv.value, err, " rad"),
        f"(pi - 2 phi)/4 = {a:.3f} at the measured phi = {pa.phi:.3f}; weighted mean "
        f"of the folded Psi of rows z >= 4.8; {how}",
        _side(sv.value, err, a),
        sv.value,
        err,
    )


def rows(data: Data) -> list[Row]:
    pa, why = None, None
    try:
        pa = field_analysis(data)
    except FAILURES as e:
        why = str(e)
    out = _alpha_rows(data) + _series_rows(data, pa, why)
    if pa is not None and pa.tanh is not None:
        out.append(_tanh_row(data, pa))
    if pa is not None and pa.surface is not None:
        out.append(_surface_row(data, pa))
    return out


def _d_series(data: Data) -> list[str]:
    try:
        pa = field_analysis(data)
    except FAILURES:
        return []
    if pa.series is None:
        return []
    s = pa.series
    cov = s.cov
    with np.errstate(invalid="ignore", divide="ignore"):
        r_ab = cov[0, 1] / math.sqrt(cov[0, 0] * cov[1, 1])
        r_bg = cov[1, 2] / math.sqrt(cov[1, 1] * cov[2, 2])
    line = (
        f"Centre fit of Psi: alpha, beta, gamma = {s.alpha:.2f}, {s.beta:.2f}, {s.gamma:.2f} "
        f"(paper {PAPER_CENTRE_TEXT}). The three coefficients are strongly correlated "
        f"(r(alpha, beta) = {r_ab:.2f}, r(beta, gamma) = {r_bg:.2f}), so single coefficients "
        "move a lot for a small change of the data or of the S range; the paper does not say "
        "which rows or S range it fitted."
    )
    if s.beta > 0:
        ac = th.alpha_c(s.beta)
        line += f" alpha_c = (3 beta/4)^(1/3) = {ac:.3f} for the fitted beta: " + (
            "the fitted alpha is below it."
            if s.alpha < ac
            else "the fitted alpha is above it (for such a closure the centre series gives a "
            "peak, not a dip; docs/theory.md)."
        )
    return [line]


def discussion(data: Data) -> list[str]:
    return paragraphs(data, _d_series)


def fig_fit(data: Data, path: Path, dpi: float) -> Path:
    mu = data.nearest_mu(1.0)
    pa = ex.psi_analysis(data.largest(mu))
    S, v, e = pa.points
    fig = style.figure(6.4, 4.6)
    ax = fig.add_subplot()
    yerr = e if np.isfinite(e).all() else None
    ax.errorbar(
        S,
        v,
        yerr=yerr,
        fmt="o",
        ms=2.5,
        color="r",
        alpha=0.6,
        capsize=1,
        label=f"data: folded \u03a8, rows z \u2265 4.8, {pa.point.n_piles} piles",
    )
    Ss = np.linspace(0, 1, 201)
    if pa.tanh is not None:
        ax.plot(
            Ss,
            pa.tanh(Ss),
            "b-",
            label=f"fit: \u03b2 = {pa.tanh.beta:.2f} \u00b1 {pa.tanh.err:.2f}",
        )
    beta = paper.TANH_BETA
    ax.plot(
        Ss, th.TanhPsi(pa.phi, beta.value)(Ss), "k--", lw=0.8, label=f"paper's \u03b2 = {beta.text}"
    )
    ax.axhline((np.pi - 2 * pa.phi) / 4, color="0.5", ls=":", lw=0.8)
    ax.set_xlabel("S")
    ax.set_ylabel("\u03a8 (rad)")
    ax.legend(fontsize=style.LEGEND_SIZE)
    ax.grid(alpha=0.3)
    style.title(
        ax,
        f"\u03a8_fit(S) = ((\u03c0-2\u03c6)/4) tanh(\u03b2S)/tanh \u03b2 (eq. psifit, fig. fit) "
        f"against the data at \u03bc = {mu:g}, N = {pa.point.n}, \u03c6 = {pa.phi:.3f} fixed to "
        f"the measured angle - campaign {data.label}",
    )
    return _save(fig, path, dpi)


def fig_psifit2(data: Data, path: Path, dpi: float) -> Path:
    mu = data.nearest_mu(1.0)
    pa = ex.psi_analysis(data.largest(mu))
    S, v, e = pa.points
    near = S <= 0.6
    fig = style.figure(6.4, 4.6)
    ax = fig.add_subplot()
    yerr = e[near] if np.isfinite(e[near]).all() else None
    ax.errorbar(
        S[near],
        v[near],
        yerr=yerr,
        fmt="o",
        ms=3,
        color="r",
        capsize=1,
        alpha=0.7,
        label=f"data (S \u2264 0.6), {pa.point.n_piles} piles",
    )
    Ss = np.linspace(0, 0.6, 201)
    if pa.series is not None:
        f = pa.series
        ax.plot(
            Ss,
            f(Ss),
            "b-",
            label=f"fit: \u03b1 = {f.alpha:.2f}\u00b1{f.alpha_err:.2f}, "
            f"\u03b2 = {f.beta:.2f}\u00b1{f.beta_err:.2f}, "
            f"\u03b3 = {f.gamma:.2f}\u00b1{f.gamma_err:.2f}",
        )
    ax.plot(
        Ss,
        th.SeriesPsi(*(q.value for q in paper.PSI_CENTRE))(Ss),
        "k--",
        lw=0.8,
        label=f"paper: \u03b1, \u03b2, \u03b3 = {PAPER_CENTRE_TEXT}",
    )
    ax.set_xlabel("S")
    ax.set_ylabel("\u03a8 (rad)")
    ax.legend(fontsize=style.LEGEND_SIZE)
    ax.grid(alpha=0.3)
    style.title(
        ax,
        f"\u03a8(S) near the centre, \u03b1S - \u03b2S\u00b3 + \u03b3S\u2075 (eq. psiex, fig. "
        f"psifit2) at \u03bc = {mu:g}, N = {pa.point.n} - campaign {data.label}",
    )
    return _save(fig, path, dpi)


FIGURES = {"fit": fig_fit, "psifit2": fig_psifit2}
