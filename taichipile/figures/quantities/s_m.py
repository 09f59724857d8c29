"""S_m, where Psi(S) has its maximum along the rows next to the floor (the paper's bottom
function), read three ways: measured on the plaquette rows, eq. (finsm) at the campaign's
N and phi, and 1 - W/L from the measured roughness.

Reads the stress field of the largest N at the mu nearest 1 (``extract.psi_analysis``).
No figure of its own (``psilines`` shows the rows); three rows; one discussion paragraph.

The floor row's S_m error: the parabola's propagated error is a fit's error over
correlated cells (a resample of the piles can move the maximum to another local one).
Where the campaign's per-pile fields sit beside the summary
(:data:`.closures.PER_PILE_FILE`) the verdict uses the pile-bootstrap error of
:func:`taichipile.figures.perpile.s_m_bootstrap` instead, and says so.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ... import paper
from ... import theory as th
from .. import extract as ex
from .. import perpile
from ..extract import Data
from ..rows import FAILURES, Row, fmt, paragraphs, unavailable, verdict
from . import closures as cq

NAME = "s_m"
ROW_LABELS = ("S_m",)
FIGURES: dict = {}
PAPER_TEXT = f"\u2248 {paper.S_M.text} (N ~ {paper.S_M.n})"


def field_analysis(data: Data) -> ex.PsiAnalysis:
    """The Psi analysis of the report's stress field: the largest N at the mu nearest 1."""
    return ex.psi_analysis(data.largest(data.nearest_mu(1.0)))


def _with_errors(pa: ex.PsiAnalysis) -> ex.PsiAnalysis:
    """S_m with its statistical error over piles; half the S spacing only where there is
    none."""
    s_m = {
        r: m if np.isfinite(m.err) else dataclasses.replace(m, err=m.resolution)
        for r, m in pa.s_m.items()
    }
    return dataclasses.replace(pa, s_m=s_m)


def bootstrap_error(data: Data, pa: ex.PsiAnalysis) -> perpile.SmBootstrap | str:
    """The floor row's S_m with its pile-bootstrap error, or why there is none (per-pile
    fields absent, or their floor row's S_m not the summary's)."""
    key = "s_m_bootstrap"
    if key in pa.point.cache:
        return pa.point.cache[key]
    fields = cq.pile_fields_for(data, pa.point)
    if isinstance(fields, str):
        return fields
    try:
        b = perpile.s_m_bootstrap(fields)
    except ValueError as e:
        return f"{cq.UNCALIBRATED}: {e}"
    m0 = pa.s_m.get(0)
    if m0 is None or not np.isclose(b.S_m, m0.S_m, rtol=1e-3, atol=1e-4):
        return f"{cq.UNCALIBRATED}: {cq.OTHER_CELLS}"
    pa.point.cache[key] = b
    return b


def rows(data: Data) -> list[Row]:
    try:
        pa = field_analysis(data)
    except FAILURES as e:
        return [unavailable("S_m", f"\u2248 {paper.S_M.text}", str(e) or "no field")]
    if not pa.s_m:
        why = pa.why.get("S_m row 0") or "no field"
        return [unavailable("S_m", f"\u2248 {paper.S_M.text}", why)]
    pa = _with_errors(pa)
    pt1 = pa.point
    m0 = pa.s_m.get(0) or next(iter(pa.s_m.values()))
    row0 = 0 if 0 in pa.s_m else next(iter(pa.s_m))
    sm_th = th.S_m(pt1.n, pa.phi)
    b = bootstrap_error(data, pa) if row0 == 0 else "no floor row"
    err = m0.err
    if isinstance(b, str):
        measured = fmt(m0.S_m, m0.err)
        how = f"error: the parabola's propagated error, {b}"
    else:
        err = b.err
        measured = f"{fmt(m0.S_m, b.err)} (pile bootstrap; the parabola's error {m0.err:.2g})"
        how = (
            f"error: the pile bootstrap of the floor row ({b.resamples} resamples; 68% "
            f"interval {b.interval[0]:.3f}-{b.interval[1]:.3f})"
        )
    out = [
        Row(
            f"S_m (maximum of Psi(S) along plaquette row {row0} at the floor, mu = {pt1.mu:g})",
            PAPER_TEXT,
            measured,
            f"{pt1.label()}, {pt1.n_piles} piles; row z = {m0.z:.3g}; "
            + "; ".join(
                f"row {r}: {fmt(m.S_m, m.err)}" for r, m in sorted(pa.s_m.items()) if r != row0
            )
            + f"; {how}",
            verdict(m0.S_m, err, paper.S_M.value, paper.S_M.text),
            m0.S_m,
            err,
            paper.S_M.value,
        ),
        Row(
            f"S_m of eq. (finsm) at N = {pt1.n}, phi = {pa.phi:.3f} (theory)",
            "1 - (2N/sin 2phi)^(-1/4)",
            f"{sm_th:.3f}",
            "taichipile.theory.S_m (area lambda^2 per grain, alpha = 1/2)",
            verdict(m0.S_m, err, sm_th, None).replace("consistent", "measured consistent")
            if np.isfinite(m0.S_m)
            else "-",
            sm_th,
        ),
    ]
    r = pt1.summary.roughness()  # W and L at the last growth state, means over piles
    ok = np.flatnonzero(np.isfinite(r["W"]) & np.isfinite(r["L"]) & (r["W"] > 0))
    if len(ok):
        k = ok[np.argmax(r["n"][ok])]
        sm_wl = 1 - r["W"][k] / r["L"][k]
        out.append(
            Row(
                "S_m = 1 - W/L from the measured roughness (eq. finsm's estimate)",
                "1 - W/L",
                f"{sm_wl:.3f}",
                f"W = {r['W'][k]:.3g}, L = {r['L'][k]:.3g} at N = {int(r['n'][k])}",
                "-",
                sm_wl,
            )
        )
    return out


def _d_s_m(data: Data) -> list[str]:
    try:
        pa = field_analysis(data)
    except FAILURES:
        return []
    if not pa.s_m:
        return []
    sm = {r: m.S_m for r, m in pa.s_m.items()}
    th_sm = th.S_m(pa.point.n, pa.phi)
    return [
        "S_m: the maximum of Psi(S) along the floor rows is at "
        + ", ".join(f"S = {v:.3f} (row {r})" for r, v in sorted(sm.items()))
        + f"; eq. (finsm) gives {th_sm:.3f} at N = {pa.point.n}, phi = {pa.phi:.3f} (paper: "
        f"about {paper.S_M.text} for N ~ {paper.S_M.n}). The bottom row holds the floor "
        "contacts and the grains fixed on the floor, so its reading depends on the floor "
        "model; the rows above show how fast the maximum moves away from it. The S "
        "resolution is one plaquette (2.4 lambda) over a half-base of "
        f"{pa.point.summary.mean('x_max'):.0f} lambda."
    ]


def discussion(data: Data) -> list[str]:
    return paragraphs(data, _d_s_m)
