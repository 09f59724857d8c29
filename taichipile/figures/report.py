"""The markdown report: every measured number of the campaign next to the paper's.

:func:`comparisons` computes the rows (plain data, tested on synthetic summaries);
:func:`write_report` renders them with the discussion, the points table and the figures.
Every number comes from the summary; the paper's are quoted from its text with the
precision it gives them (``2.5`` is read as 2.5 +- 0.05), and a row is *consistent* when
the two differ by less than twice the combined uncertainty.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import analysis as an
from .. import paper
from .. import theory as th
from . import extract as ex
from .extract import Data

FAILURES = (ValueError, RuntimeError, ArithmeticError, np.linalg.LinAlgError)

#: the labels of the comparison rows the report always has (one row or more each; a row
#: whose number the campaign cannot give says why)
ROW_LABELS = (
    "C1 of the Pade law",
    "phi_max of the Pade law",
    "N exponent of tan phi",
    "phi at mu = 1",
    "roughness exponent alpha",
    "S_m",
    "base-pressure dip",
    "N_c",
    "floor friction mu_f",
    "alpha of Psi near the centre",
    "beta of Psi near the centre",
    "gamma of Psi near the centre",
    "stability Y",
    "size law of",
)


def _precision(text: str) -> float:
    """Half a unit of the last digit of a quoted number ('2.5' -> 0.05, '24' -> 0.5)."""
    t = text.strip().lstrip("~\u2248")
    if "." in t:
        return 0.5 * 10 ** -(len(t.split(".")[1]))
    return 0.5


def fmt(v: float, e: float | None = None, unit: str = "") -> str:
    """``v +- e`` with e to 2 significant digits (v to the same decimal)."""
    if v is None or not np.isfinite(v):
        return "n/a"
    if e is None or not np.isfinite(e) or e <= 0:
        return f"{v:.4g}{unit}"
    d = max(0, 1 - int(math.floor(math.log10(e))))
    d = min(d, 8)
    return f"{v:.{d}f} \u00b1 {e:.{d}f}{unit}"


@dataclass
class Row:
    """One comparison: ``label`` (one of ROW_LABELS, possibly with a qualifier), the paper's
    text, the measured text, where it comes from, and the verdict."""

    label: str
    paper: str
    measured: str
    source: str
    verdict: str
    value: float = float("nan")
    err: float = float("nan")
    paper_value: float | None = None
    notes: list[str] = field(default_factory=list)


def _verdict(v: float, e: float, paper: float | None, paper_text: str | None) -> str:
    if paper is None or not np.isfinite(v):
        return "-"
    prec = _precision(paper_text) if paper_text else 0.0
    tot = math.hypot(e if np.isfinite(e) else 0.0, prec)
    if tot <= 0:
        return "no error bar"
    k = abs(v - paper) / tot
    if not np.isfinite(e):
        return f"{'close' if k <= 2 else 'differs'} (no error bar; {k:.1f}x the paper's precision)"
    return f"consistent ({k:.1f}\u03c3)" if k <= 2 else f"**differs** ({k:.1f}\u03c3)"


def _fit_note(verdict: str, quality: an.FitQuality) -> str:
    """A fitted parameter's verdict, unless its fit fails the chi^2 test: then the law does
    not describe the points and its parameters are compared with nothing."""
    if quality.rejected:
        return f"**fit rejected** ({quality.text()}): no verdict on its parameters"
    return verdict


def _matched_tan_row(label: str, mu: float, n: int, phi: float, phi_err: float, src: str) -> Row:
    """tan(phi) measured at (mu, n) against the paper's law carried to the same n: eq.
    (pade) at N = 3000 times (n / 3000)^-0.12, with the law's own printed precision."""
    tan, tan_err = math.tan(phi), phi_err / math.cos(phi) ** 2
    law, prec = paper.tan_phi(mu, n), paper.tan_phi_precision(mu, n)
    k = abs(tan - law) / math.hypot(tan_err if np.isfinite(tan_err) else 0.0, prec)
    verdict = f"consistent ({k:.1f}\u03c3)" if k <= 2 else f"**differs** ({k:.1f}\u03c3)"
    return Row(
        label,
        f"tan \u03c6 = {law:.3f} \u00b1 {prec:.3f} (eq. pade at N = {paper.PADE_N} carried to "
        f"N = {n} by N^-0.12; the bare 0.36 rad of the stress section gives no N)",
        f"tan \u03c6 = {fmt(tan, tan_err)} (\u03c6 = {fmt(phi, phi_err, ' rad')})",
        src,
        verdict,
        tan,
        tan_err,
        law,
    )


def _model_free_pade_rows(pr) -> list[Row]:
    """What the Pade law's parameters stand for, read without the law: tan(phi) / mu at
    the smallest mu (-> C1) and tan(phi) at the largest (-> tan phi_max), each against the
    paper's law at the same mu and N."""
    t = pr.table
    out = []
    for k, what in ((int(np.argmin(t.mu)), "C1"), (int(np.argmax(t.mu)), "phi_max")):
        mu = float(t.mu[k])
        row = _matched_tan_row(
            f"{what} of the Pade law, model-free: tan phi at mu = {mu:g}, N = {pr.n}",
            mu,
            pr.n,
            float(t.phi[k]),
            float(t.phi_err[k]),
            f"{int(t.count[k])} piles; no fitted law",
        )
        out.append(row)
    return out


def _unavailable(label: str, paper: str, why: str) -> Row:
    return Row(label, paper, "not measured", why, "-")


@dataclass
class Comparison:
    rows: list[Row]
    discussion: list[str]
    facts: dict


def comparisons(data: Data) -> Comparison:
    """All the rows and the discussion for one campaign (see ROW_LABELS)."""
    rows: list[Row] = []
    disc: list[str] = []
    facts: dict = {}
    floor = None
    if data.standard:
        floor = next(iter(data.standard.values())).summary.params.model.floor

    # ---------------------------------------------------------------- Pade law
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
        rows.append(
            Row(
                "C1 of the Pade law",
                "2.5",
                fmt(f.C1, f.C1_err),
                src,
                _fit_note(_verdict(f.C1, f.C1_err, paper.C1.value, paper.C1.text), pr.quality),
                f.C1,
                f.C1_err,
                2.5,
            )
        )
        pm, pe = math.degrees(f.phi_max), math.degrees(f.phi_max_err)
        rows.append(
            Row(
                "phi_max of the Pade law",
                "24\u00b0",
                fmt(pm, pe, "\u00b0"),
                src,
                _fit_note(
                    _verdict(pm, pe, paper.PHI_MAX_DEG.value, paper.PHI_MAX_DEG.text), pr.quality
                ),
                pm,
                pe,
                24.0,
            )
        )
        facts["pade"] = pr
        rows += _model_free_pade_rows(pr)
    except FAILURES as e:
        rows.append(_unavailable("C1 of the Pade law", "2.5", str(e)))
        rows.append(_unavailable("phi_max of the Pade law", "24\u00b0", str(e)))

    # ---------------------------------------------------------------- N exponent
    se = None
    try:
        se = ex.size_exponents(data)
        rows.append(
            Row(
                "N exponent of tan phi (joint, one x for all mu)",
                "\u2248 0.12",
                fmt(se.x, se.err),
                f"tan phi ~ A_mu N^-x over mu = {', '.join(f'{m:g}' for m in se.mus)}, "
                f"N = {', '.join(str(n) for n in sorted({n for _, n in data.standard}))}; "
                f"chi2/dof = {se.chi2_dof:.2g}",
                _fit_note(
                    _verdict(se.x, se.err, paper.N_EXPONENT.value, paper.N_EXPONENT.text),
                    se.quality,
                ),
                se.x,
                se.err,
                0.12,
            )
        )
        for mu, (x, e, k) in sorted(se.per_mu.items()):
            rows.append(
                Row(
                    f"N exponent of tan phi at mu = {mu:g}",
                    "\u2248 0.12",
                    fmt(x, e),
                    f"{k} sizes",
                    _verdict(x, e, paper.N_EXPONENT.value, paper.N_EXPONENT.text),
                    x,
                    e,
                    0.12,
                )
            )
        facts["size"] = se
    except FAILURES as e:
        rows.append(_unavailable("N exponent of tan phi", "\u2248 0.12", str(e)))

    # ---------------------------------------------------------------- phi at mu = 1
    try:
        mu1 = data.nearest_mu(1.0)
        v = ex.phi_at(data, mu1)
        n1 = data.largest(mu1).n
        lab = f"phi at mu = 1, N = {n1}" + ("" if mu1 == 1.0 else f" (nearest: mu = {mu1:g})")
        rows.append(_matched_tan_row(lab, mu1, n1, v.value, v.err, f"{v.where}, {v.piles} piles"))
        facts["phi1"] = (mu1, v)
    except FAILURES as e:
        rows.append(_unavailable("phi at mu = 1", "\u2248 0.36 rad", str(e)))

    # ---------------------------------------------------------------- roughness
    try:
        fits = ex.roughness_by_mu(data)
        for mu, rf in sorted(fits.items()):
            pv, ptxt = (
                (paper.ROUGHNESS_ALPHA_MU1.value, paper.ROUGHNESS_ALPHA_MU1.text)
                if mu >= 0.5
                else (
                    (paper.ROUGHNESS_ALPHA_SMALL_MU.value, paper.ROUGHNESS_ALPHA_SMALL_MU.text)
                    if mu <= 0.05
                    else (None, None)
                )
            )
            states = (
                f"{len(rf.n)} growth states N = {int(rf.n.min())}..{int(rf.n.max())} "
                f"(L = {rf.L.min():.0f}..{rf.L.max():.0f})"
            )
            if np.isfinite(rf.alpha_piles_err):  # each pile's own alpha: independent samples
                a, e = rf.alpha_piles, rf.alpha_piles_err
                src = (
                    f"each pile's alpha over its {states}, mean \u00b1 standard error over "
                    f"{rf.n_alpha_piles} piles; pooled W(L) fit {fmt(rf.alpha, rf.err)} "
                    f"({rf.quality.text()})"
                )
                verdict = _verdict(a, e, pv, ptxt)
            else:
                a, e = rf.alpha, rf.err
                src = f"pooled W(L) over {states}, {rf.point.n_piles} piles; {rf.quality.text()}"
                verdict = _fit_note(_verdict(a, e, pv, ptxt), rf.quality)
            rows.append(
                Row(
                    f"roughness exponent alpha at mu = {mu:g}",
                    "\u2248 0.5 (small mu) ... 0.39 (mu = 1)" if pv is None else f"\u2248 {ptxt}",
                    fmt(a, e),
                    src,
                    verdict,
                    a,
                    e,
                    pv,
                )
            )
        facts["roughness"] = fits
    except FAILURES as e:
        rows.append(_unavailable("roughness exponent alpha", "0.5 ... 0.39", str(e)))

    # ---------------------------------------------------------------- Psi at mu ~ 1
    pa = None
    try:
        mu1 = data.nearest_mu(1.0)
        pt1 = data.largest(mu1)
        pa = ex.psi_analysis(pt1)
        facts["psi"] = pa
    except FAILURES as e:
        facts["psi_why"] = str(e)

    # S_m
    if pa is not None and pa.s_m:
        pt1 = pa.point
        # the statistical error over piles; half the S spacing only where there is none
        s_m = {
            r: m if np.isfinite(m.err) else dataclasses.replace(m, err=m.resolution)
            for r, m in pa.s_m.items()
        }
        pa = dataclasses.replace(pa, s_m=s_m)
        m0 = pa.s_m.get(0) or next(iter(pa.s_m.values()))
        row0 = 0 if 0 in pa.s_m else next(iter(pa.s_m))
        sm_th = th.S_m(pt1.n, pa.phi)
        rows.append(
            Row(
                f"S_m (maximum of Psi(S) along plaquette row {row0} at the floor, mu = {pt1.mu:g})",
                "\u2248 0.8 (N ~ 1000)",
                fmt(m0.S_m, m0.err),
                f"{pt1.label()}, {pt1.n_piles} piles; row z = {m0.z:.3g}; "
                + "; ".join(
                    f"row {r}: {fmt(m.S_m, m.err)}" for r, m in sorted(pa.s_m.items()) if r != row0
                ),
                _verdict(m0.S_m, m0.err, 0.8, "0.8"),
                m0.S_m,
                m0.err,
                0.8,
            )
        )
        rows.append(
            Row(
                f"S_m of eq. (finsm) at N = {pt1.n}, phi = {pa.phi:.3f} (theory)",
                "1 - (2N/sin 2phi)^(-1/4)",
                f"{sm_th:.3f}",
                "taichipile.theory.S_m (area lambda^2 per grain, alpha = 1/2)",
                _verdict(m0.S_m, m0.err, sm_th, None).replace("consistent", "measured consistent")
                if np.isfinite(m0.S_m)
                else "-",
                sm_th,
            )
        )
        try:
            rf = ex.roughness_fit(pt1)
            k = int(np.argmax(rf.n))
            sm_wl = 1 - rf.W[k] / rf.L[k]
            rows.append(
                Row(
                    "S_m = 1 - W/L from the measured roughness (eq. finsm's estimate)",
                    "1 - W/L",
                    f"{sm_wl:.3f}",
                    f"W = {rf.W[k]:.3g}, L = {rf.L[k]:.3g} at N = {int(rf.n[k])}",
                    "-",
                    sm_wl,
                )
            )
        except FAILURES:
            pass
    else:
        why = (pa.why.get("S_m row 0") if pa is not None else facts.get("psi_why")) or "no field"
        rows.append(_unavailable("S_m", "\u2248 0.8", why))

    # ---------------------------------------------------------------- base-pressure dip
    dips = {}
    try:
        cs = ex.critical_sizes(data)
        facts["critical"] = cs
        for mu in sorted(cs):
            for n in data.sizes(mu):
                d = ex.dip(data.standard[(mu, n)])
                dips[(mu, n)] = d
        n_main = data.main_n()
        mu1 = data.nearest_mu(1.0)
        chosen = [(m, n_main) for m in data.mus_at(n_main)]
        chosen += [(mu1, n) for n in data.sizes(mu1) if n != n_main]
        for mu, n in chosen:
            d = dips[(mu, n)]
            seen = d.seen(ex.DIP_THRESHOLD)
            meas = _dip_text(d)
            rows.append(
                Row(
                    f"base-pressure dip at mu = {mu:g}, N = {n}",
                    _paper_dip(mu, n),
                    meas,
                    f"per pile: mean of 0.05-0.25 x_max minus the centre [M g/(2 x_max)], "
                    f"window around x = {d.x_peak:.3g}; mean and standard error over "
                    f"{data.standard[(mu, n)].n_piles} piles",
                    ("dip seen" if seen else "no significant dip"),
                    d.depth,
                    d.err,
                )
            )
            _floor_row(rows, facts, data, data.standard[(mu, n)], f"mu = {mu:g}, N = {n}")
        try:
            matched = ex.critical_sizes(data, method="small")
        except FAILURES:
            matched = {}
        for mu, c in sorted(cs.items()):
            rows.append(_nc_row(f"N_c at mu = {mu:g}", _paper_nc(mu), c))
            if mu in matched:
                rows.append(_nc_row(f"N_c at mu = {mu:g} (size-matched dip)", "-", matched[mu]))
    except FAILURES as e:
        rows.append(_unavailable("base-pressure dip", "grows with mu and N", str(e)))
        rows.append(_unavailable("N_c", "fig. Nc", str(e)))

    # ---------------------------------------------------------------- mu_f
    try:
        mu, n, group = ex.muf_group(data)
        depths = {}
        for mf, p in group.items():
            d = ex.dip(p)
            depths[mf] = d
            meas = _dip_text(d)
            rows.append(
                Row(
                    f"floor friction mu_f = {mf:g}: dip at mu = {mu:g}, N = {n}",
                    "dip height increases with mu_f (mu_f = 1, 2, 4)",
                    meas,
                    f"{p.n_piles} piles"
                    + ("" if p.explicit_mu_f else " (the default mu_f = 2 mu)"),
                    "dip seen" if d.seen(ex.DIP_THRESHOLD) else "no significant dip",
                    d.depth,
                    d.err,
                )
            )
            _floor_row(rows, facts, data, p, f"mu = {mu:g}, N = {n}, mu_f = {mf:g}")
        facts["muf"] = (mu, n, depths)
    except FAILURES as e:
        rows.append(_unavailable("floor friction mu_f", "dip grows with mu_f", str(e)))

    # ---------------------------------------------------------------- alpha against mu
    # the paper's mechanism for the dip: alpha = Psi'(0) past alpha_c (theory.alpha_c)
    for mu in sorted({data.nearest_mu(m) for m in (0.1, 0.35, 1.0)} if data.standard else []):
        try:
            pam = ex.psi_analysis(data.largest(mu))
        except FAILURES:
            continue
        if pam.series is None:
            continue
        s = pam.series
        q = an.fit_quality(s.chi2_dof, s.n_points - 3)
        rows.append(
            Row(
                f"alpha of Psi near the centre against mu: mu = {mu:g}",
                "alpha grows with mu; a dip needs alpha past alpha_c",
                fmt(s.alpha, s.alpha_err),
                f"{pam.point.label()}, {pam.point.n_piles} piles, {s.n_points} plaquettes; "
                f"alpha_c = {th.alpha_c(paper.PSI_CENTRE[1].value):.3f} at the paper's beta; "
                + q.text(),
                "**fit rejected**" if q.rejected else "-",
                s.alpha,
                s.alpha_err,
            )
        )

    # ---------------------------------------------------------------- Psi fits
    names = ("alpha", "beta", "gamma")
    paper_fit = tuple((k, q.value, f"{q.value:.2f}") for k, q in zip(names, paper.PSI_CENTRE))
    if pa is not None and pa.series is not None:
        s = pa.series
        src = (
            f"{pa.point.label()}, {pa.point.n_piles} piles: eq. (psiex) on the folded Psi, "
            f"rows z >= 4.8, 0 < S <= {s.s_max:g}, {s.n_points} plaquettes, "
            f"chi2/dof = {s.chi2_dof:.2g}"
        )
        for name, pv, ptxt in paper_fit:
            v, e = getattr(s, name), getattr(s, name + "_err")
            rows.append(
                Row(
                    f"{name} of Psi near the centre",
                    ptxt,
                    fmt(v, e),
                    src,
                    _fit_note(_verdict(v, e, pv, ptxt), an.fit_quality(s.chi2_dof, s.n_points - 3)),
                    v,
                    e,
                    pv,
                )
            )
    else:
        why = (pa.why.get("series") if pa is not None else facts.get("psi_why")) or "no field"
        for name, _, ptxt in paper_fit:
            rows.append(_unavailable(f"{name} of Psi near the centre", ptxt, why))
    if pa is not None and pa.tanh is not None:
        t = pa.tanh
        rows.append(
            Row(
                "beta of eq. (psifit), tanh closure",
                "3",
                fmt(t.beta, t.err),
                f"phi = {t.phi:.3f} fixed, {t.n_points} plaquettes, chi2/dof = {t.chi2_dof:.2g}",
                _fit_note(
                    _verdict(t.beta, t.err, paper.TANH_BETA.value, paper.TANH_BETA.text),
                    an.fit_quality(t.chi2_dof, t.n_points - 1),
                ),
                t.beta,
                t.err,
                3.0,
            )
        )
    if pa is not None and pa.surface is not None:
        sv = pa.surface
        a = (math.pi - 2 * pa.phi) / 4
        rows.append(
            Row(
                "Psi near the surface (0.8 < S <= 1) against (pi - 2 phi)/4",
                "above (pi - 2phi)/4 = 0.61 (mu = 1, phi = 0.36)",
                fmt(sv.value, sv.err, " rad"),
                f"(pi - 2 phi)/4 = {a:.3f} at the measured phi = {pa.phi:.3f}; weighted mean "
                "of the folded Psi of rows z >= 4.8",
                _side(sv.value, sv.err, a),
                sv.value,
                sv.err,
            )
        )
    # delta phi(N) and R(N) against eqs. (finW) and (R)
    for mu in data.three_mus() if data.standard else []:
        try:
            laws = ex.fluctuation_laws(data, mu)
        except FAILURES as e:
            rows.append(_unavailable(f"size law of delta phi at mu = {mu:g}", "N^-1/4", str(e)))
            continue
        for name, law in laws.items():
            what = {"delta_phi": "delta phi (spread of phi over piles)", "R": "R = W / z_max"}
            eq = {"delta_phi": "eq. (finW)", "R": "eq. (R)"}[name]
            rows.append(
                Row(
                    f"size law of {what[name]} at mu = {mu:g}",
                    f"~ N^-1/4 ({eq}, alpha = 1/2)",
                    f"N^{fmt(law.x, law.err)}",
                    f"N = {', '.join(str(int(v)) for v in law.n)}, disjoint seeds; "
                    + law.quality.text(),
                    _fit_note(_verdict(law.x, law.err, law.predicted, None), law.quality),
                    law.x,
                    law.err,
                    law.predicted,
                )
            )

    # the stability claim phi* = phi: Y = R / (P sin phi) <= 1 inside, = 1 at the surface
    try:
        pt_y = pa.point if pa is not None else data.largest(data.nearest_mu(1.0))
        st = an.stability(ex.stress_field(pt_y, folded=True))
        where = f"{pt_y.label()}, {pt_y.n_piles} piles, {st.n_plaquettes} bulk plaquettes"
        rows.append(
            Row(
                f"stability Y = R/(P sin phi) over the pile, mu = {pt_y.mu:g}",
                "Y <= 1 everywhere (phi* = phi)",
                f"median {st.median:.2f}, 90th percentile {st.p90:.2f}; Y > 1 in "
                f"{100 * st.fraction_above:.0f}% "
                f"({100 * st.significant_above:.0f}% beyond 2\u03c3)",
                where + "; phi the pile's own angle of repose",
                "**differs**" if st.significant_above > 0.05 else "consistent",
                st.fraction_above,
            )
        )
        rows.append(
            Row(
                f"stability Y at the surface (0.8 < S <= 1), mu = {pt_y.mu:g}",
                "Y = 1 (marginal stability)",
                fmt(st.surface, st.surface_err),
                where,
                _verdict(st.surface, st.surface_err, 1.0, None),
                st.surface,
                st.surface_err,
                1.0,
            )
        )
        facts["stability"] = st
    except FAILURES as e:
        rows.append(_unavailable("stability Y", "Y <= 1 everywhere", str(e)))

    # collapse per mu
    for mu in data.three_mus() if data.standard else []:
        try:
            pam = pa if pa is not None and pa.point.mu == mu else ex.psi_analysis(data.largest(mu))
        except FAILURES:
            continue
        if pam.collapse is not None:
            c = pam.collapse
            rows.append(
                Row(
                    f"collapse of Psi(S, z) at mu = {mu:g} (rms spread across heights)",
                    "close to scaling at mu = 1, broken at mu = 0.01",
                    f"{c.rms:.3f} rad",
                    f"{c.n_curves} rows, N = {pam.point.n}; "
                    f"chi2/dof about the mean curve = {c.chi2_dof:.2g}",
                    "-",
                    c.rms,
                )
            )

    disc += _discussion(data, rows, facts, floor)
    return Comparison(rows, disc, facts)


def _dip_text(d) -> str:
    """A dip's depth with its error and significance (the bare depth without an error)."""
    if not np.isfinite(d.err):
        return fmt(d.depth)
    return f"{fmt(d.depth, d.err)} ({d.significance:.1f}\u03c3)"


def _nc_row(what: str, paper: str, c: ex.CriticalSize) -> Row:
    if np.isfinite(c.n_c) and np.isfinite(c.n_below):
        meas = f"{c.n_below:g} < N_c \u2264 {c.n_c:g}"
    elif np.isfinite(c.n_c):
        meas = f"N_c \u2264 {c.n_c:g} (dip at every size)"
    else:
        meas = f"N_c > {c.n[-1]:g} (no dip up to the largest N)"
    sig = ", ".join(f"N={n:g}: {s:.1f}\u03c3" for n, s in zip(c.n, c.significance))
    return Row(what, paper, meas, f"dip significance {sig}", "-")


def _floor_row(rows: list[Row], facts: dict, data: Data, point: ex.Point, where: str) -> None:
    """The dip a cell-sum pressure reads at a point, and how the floor row fills the cells."""
    try:
        fc = ex.floor_cells(point)
    except FAILURES as e:
        rows.append(_unavailable(f"cell-sum dip at {where}", "-", str(e)))
        return
    facts.setdefault("floor_cells", {})[point.name] = fc
    d = fc.cell_sum
    meas = _dip_text(d)
    try:
        dm = ex.dip(point, "small")
    except FAILURES:
        dm = None
    if dm is not None and np.isfinite(dm.depth):
        rows.append(
            Row(
                f"size-matched dip at {where} (small floor grains only)",
                "-",
                _dip_text(dm),
                f"footprint pressure of the small floor grains; window around x = {dm.x_peak:.3g}; "
                f"the centre grain is small in {100 * fc.centre_small:.0f}% of the piles",
                "dip seen" if dm.seen(ex.DIP_THRESHOLD) else "no significant dip",
                dm.depth,
                dm.err,
            )
        )
    rows.append(
        Row(
            f"cell-sum dip at {where} (comparison)",
            "-",
            meas,
            "sum of the floor forces in each 4-lambda cell / 4 lambda; floor grains per "
            "cell x = 0, 4, 8: " + ", ".join(f"{c:.2f}" for c in fc.counts[:3]),
            "dip seen" if d.seen(ex.DIP_THRESHOLD) else "no significant dip",
            d.depth,
            d.err,
        )
    )


def _side(v: float, e: float, ref: float) -> str:
    """'above' / 'below' ref by more than 2 errors, else 'at'."""
    if np.isfinite(e) and abs(v - ref) <= 2 * e:
        return f"at it ({abs(v - ref) / e:.1f}\u03c3)" if e > 0 else "at it"
    return "above" if v > ref else "below"


def _paper_dip(mu: float, n: int) -> str:
    if mu >= 0.5:
        return "dip (at mu = 1 even for N = 500)"
    return "no dip below N_c(mu), dip above"


def _paper_nc(mu: float) -> str:
    if mu >= 0.5:
        return "< 500 (dip seen at N = 500)"
    return "fig. Nc (grows as mu decreases)"


def _d_sizes(data: Data, facts: dict, floor) -> list[str]:
    ns = sorted({n for _, n in data.standard})
    counts = sorted({p.n_piles for p in data.standard.values()})
    if not counts:
        return ["The campaign has no standard points."]
    return [
        f"Sizes: the campaign's piles have N = {', '.join(map(str, ns))}; the paper's are up to "
        f"N = 4000 (3000 for tan phi against mu). Seeds: "
        + (f"{counts[0]}" if counts[0] == counts[-1] else f"{counts[0]}-{counts[-1]}")
        + " piles per point here, 555-1123 in the paper; error bars shrink like "
        "1/sqrt(piles), and with a handful of piles the error bars themselves are uncertain."
    ]


def _d_pade(data: Data, facts: dict, floor) -> list[str]:
    pr = facts.get("pade")
    if pr is None:
        return []
    f = pr.fit
    line = (
        f"Pade law at N = {pr.n}: C1 = {fmt(f.C1, f.C1_err)}, phi_max = "
        f"{fmt(math.degrees(f.phi_max), math.degrees(f.phi_max_err), ' deg')} (paper 2.5, 24 deg)."
    )
    t = pr.table
    c2p = th.pade_C2(paper.C1.value, math.radians(paper.PHI_MAX_DEG.value))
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


def _d_size(data: Data, facts: dict, floor) -> list[str]:
    se, pr = facts.get("size"), facts.get("pade")
    if se is None or pr is None:
        return []
    target = 3000
    k = int(np.argmax(pr.table.mu))
    tan = pr.table.tan[k]
    ext = tan * (target / pr.n) ** (-se.x)
    return [
        f"Size: with the measured exponent x = {fmt(se.x, se.err)}, tan phi at mu = "
        f"{pr.table.mu[k]:g} extrapolated from N = {pr.n} to the paper's N = {target} is "
        f"{ext:.3f} (phi = {math.atan(ext):.3f} rad); measured here {tan:.3f}."
    ]


def _d_phi1(data: Data, facts: dict, floor) -> list[str]:
    p1 = facts.get("phi1")
    if p1 is None:
        return []
    mu1, v = p1
    n = data.largest(mu1).n
    law = paper.tan_phi(mu1, n)
    return [
        f"phi at mu = {mu1:g}, N = {n}: tan phi = {math.tan(v.value):.3f} against the paper's "
        f"law carried to the same N, {law:.3f} (eq. pade at N = {paper.PADE_N}, "
        f"{paper.tan_phi(mu1, paper.PADE_N):.3f}, times (N / {paper.PADE_N})^-0.12). The "
        "0.36 rad the paper quotes with its stress fields names no N, so it is not compared."
    ]


def _d_roughness(data: Data, facts: dict, floor) -> list[str]:
    rf = facts.get("roughness")
    if not rf:
        return []
    lo, hi = min(rf), max(rf)
    return [
        f"Roughness: alpha = {fmt(rf[lo].alpha, rf[lo].err)} at mu = {lo:g} and "
        f"{fmt(rf[hi].alpha, rf[hi].err)} at mu = {hi:g} (paper: about 0.5 -> 0.39). The fit "
        f"spans L = {rf[hi].L.min():.0f}..{rf[hi].L.max():.0f} lambda at mu = {hi:g} (one "
        "decade of L needs 100 times the grains); each pile's growth states are correlated, "
        "so the quoted errors are lower bounds."
    ]


def _d_s_m(data: Data, facts: dict, floor) -> list[str]:
    pa = facts.get("psi")
    if pa is None or not pa.s_m:
        return []
    sm = {r: m.S_m for r, m in pa.s_m.items()}
    th_sm = th.S_m(pa.point.n, pa.phi)
    return [
        "S_m: the maximum of Psi(S) along the floor rows is at "
        + ", ".join(f"S = {v:.3f} (row {r})" for r, v in sorted(sm.items()))
        + f"; eq. (finsm) gives {th_sm:.3f} at N = {pa.point.n}, phi = {pa.phi:.3f} (paper: "
        "about 0.8 for N ~ 1000). The bottom row holds the floor contacts and the grains "
        "fixed on the floor, so its reading depends on the floor model; the rows above show "
        "how fast the maximum moves away from it. The S resolution is one plaquette "
        f"(2.4 lambda) over a half-base of {pa.point.summary.mean('x_max'):.0f} lambda."
    ]


def _d_series(data: Data, facts: dict, floor) -> list[str]:
    pa = facts.get("psi")
    if pa is None or pa.series is None:
        return []
    s = pa.series
    cov = s.cov
    with np.errstate(invalid="ignore", divide="ignore"):
        r_ab = cov[0, 1] / math.sqrt(cov[0, 0] * cov[1, 1])
        r_bg = cov[1, 2] / math.sqrt(cov[1, 1] * cov[2, 2])
    line = (
        f"Centre fit of Psi: alpha, beta, gamma = {s.alpha:.2f}, {s.beta:.2f}, {s.gamma:.2f} "
        f"(paper 1.64, 2.77, 3.87). The three coefficients are strongly correlated "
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


def _d_dips(data: Data, facts: dict, floor) -> list[str]:
    cs = facts.get("critical")
    if not cs:
        return []
    parts = [
        f"mu = {mu:g}: " + ", ".join(f"N={n:g} {s:.1f}\u03c3" for n, s in zip(c.n, c.significance))
        for mu, c in sorted(cs.items())
    ]
    sig = np.concatenate([c.significance for c in cs.values()])
    seen = np.isfinite(sig) & (sig > ex.DIP_THRESHOLD)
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


def _d_floor_cells(data: Data, facts: dict, floor) -> list[str]:
    fcs = facts.get("floor_cells")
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
        d = ex.dip(fc.point)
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


def _d_muf(data: Data, facts: dict, floor) -> list[str]:
    mf = facts.get("muf")
    if mf is None:
        return []
    mu, n, depths = mf
    ks = sorted(depths)
    trend = [depths[k].depth for k in ks]
    inc = all(b > a for a, b in zip(trend, trend[1:]))
    d0, d1 = depths[ks[0]], depths[ks[-1]]
    err = math.hypot(d0.err, d1.err)
    return [
        f"Floor friction at mu = {mu:g}, N = {n}: dip depth "
        + ", ".join(f"{fmt(depths[k].depth, depths[k].err)} (mu_f = {k:g})" for k in ks)
        + f"; mu_f = {ks[-1]:g} minus mu_f = {ks[0]:g}: {fmt(d1.depth - d0.depth, err)}. "
        + (
            "It increases with mu_f, as in the paper."
            if inc
            else "It does not increase monotonically with mu_f here (the paper's does)."
        )
    ]


DISCUSSION = (
    _d_sizes,
    _d_pade,
    _d_size,
    _d_phi1,
    _d_roughness,
    _d_s_m,
    _d_series,
    _d_dips,
    _d_floor_cells,
    _d_muf,
)


def _discussion(data: Data, rows: list[Row], facts: dict, floor) -> list[str]:
    out = []
    for item in DISCUSSION:
        try:
            out += item(data, facts, floor)
        except FAILURES as e:
            out.append(f"({item.__name__[3:]}: no discussion, {type(e).__name__}: {e})")
    return out


# --------------------------------------------------------------------------- writing
def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def render_markdown(
    data: Data,
    comp: Comparison,
    figures: dict[str, str],
    scale: str,
    timings: dict[str, float] | None = None,
) -> str:
    s = data.summary
    lines = [
        f"# taichipile against the paper: campaign `{data.label}` (scale `{scale}`)",
        "",
        f"Generated {time.strftime('%Y-%m-%d %H:%M', time.localtime())} by "
        f"`taichipile figures --scale {scale}` from `{data.root}/summary.h5` "
        f"(updated {time.strftime('%Y-%m-%d %H:%M', time.localtime(s.updated))}): "
        f"{data.n_piles()} piles in {len(data.all_points())} parameter points"
        + (f", {len(s.skipped)} recordings skipped (unreadable)" if s.skipped else "")
        + ". Every measured number below comes from that summary; the paper's are quoted from "
        "its text. Errors are one standard error over piles (fits: one standard deviation of "
        "the fitted parameter). A row is *consistent* when the two differ by less than twice "
        "the combined uncertainty, the paper's read as half a unit of its last quoted digit.",
        "",
    ]
    gt = ex.growth_time(data)
    if gt is not None:
        lines += [
            f"Growth (from the campaign index): {gt['piles']:.0f} piles, "
            f"{gt['pile_seconds'] / 3600:.2f} pile-hours, {gt['span'] / 60:.0f} min from the "
            "first start to the last finish.",
            "",
        ]
    if timings:
        lines += [
            "This run: " + ", ".join(f"{k} {v:.0f} s" for k, v in timings.items()) + ".",
            "",
        ]
    lines += [
        "## Measured against the paper",
        "",
        "| quantity | paper | measured | from | verdict |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in comp.rows:
        lines.append(
            f"| {_cell(r.label)} | {_cell(r.paper)} | {_cell(r.measured)} | {_cell(r.source)} | "
            f"{_cell(r.verdict)} |"
        )
    lines += ["", "## Where the numbers differ, and what the data say about why", ""]
    lines += [f"- {d}" for d in comp.discussion]
    lines += ["", "## Figures", ""]
    for name, status in figures.items():
        if status == "ok":
            lines += [f"### {name}", "", f"![{name}]({name}.png)", ""]
        else:
            lines += [f"### {name}", "", f"Not drawn: {status}", ""]
    lines += [
        "## Parameter points",
        "",
        "| family | mu | N | mu_f | piles | tan phi | point |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in ex.describe_points(data):
        lines.append(
            f"| {r['family']} | {r['mu']:g} | {r['n']} | {r['mu_f']:g} | {r['piles']} | "
            f"{fmt(r['tan_phi'], r['tan_phi_err'])} | `{r['point']}` |"
        )
    if s.skipped:
        lines += ["", "Skipped recordings:", ""]
        lines += [f"- `{k}`: {_cell(v)}" for k, v in sorted(s.skipped.items())]
    lines.append("")
    return "\n".join(lines)


def write_report(
    data: Data,
    out: Path,
    figures: dict[str, str],
    scale: str,
    timings: dict[str, float] | None = None,
) -> Path:
    comp = comparisons(data)
    text = render_markdown(data, comp, figures, scale, timings)
    path = Path(out) / "report.md"
    tmp = path.with_name(".report.md.tmp")
    tmp.write_text(text)
    tmp.replace(path)
    return path
