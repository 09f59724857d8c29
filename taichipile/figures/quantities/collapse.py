"""The collapse of Psi(S, z) across heights: how far the pile is from scaling (close at
mu = 1, broken at mu = 0.01 in the paper).

Reads ``extract.psi_analysis`` of the largest N at the mu nearest 0.01, 0.1 and 1.
Figure ``psilines`` (Psi(S, z) on up to six rows); one row per mu (the rms spread across
heights); no discussion.

Calibration (issue 22 section 5). The rows' scatter about their mean curve is a chi^2
over correlated cells (a force chain crosses several rows), so its chi^2 law says
nothing; where the campaign's per-pile fields sit beside the summary
(:data:`.closures.PER_PILE_FILE`, with the collapse cells of
:mod:`taichipile.figures.perpile`) it is calibrated by a pile bootstrap
(:func:`taichipile.figures.perpile.collapse_test`), reported with the excess spread as its
effect size, and the verdict is by the calibrated p: "rows differ" (not one function of
S) where p < REJECT_P. Without them the row gives no verdict: "uncalibrated (per-pile
fields not kept)". The same test without the floor row (the bottom function) is quoted
beside it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ... import analysis as an
from ...analysis.fits import REJECT_P
from ...render import style
from .. import extract as ex
from .. import perpile
from ..extract import Data
from ..plots import _save, curves_against_s
from ..rows import FAILURES, Row
from . import closures as cq

NAME = "collapse"


def calibrated(data: Data, point: ex.Point) -> perpile.CollapseTest | str:
    """The point's calibrated collapse test, or why there is none (not kept: per-pile
    fields named later by :func:`.closures.use_per_pile` are read)."""
    key = "collapse_calibrated"
    if key not in point.cache:
        t = _calibrated(data, point)
        if isinstance(t, str):
            return t
        point.cache[key] = t
    return point.cache[key]


def _calibrated(data: Data, point: ex.Point) -> perpile.CollapseTest | str:
    fields = cq.pile_fields_for(data, point)
    if isinstance(fields, str):
        return fields
    if not len(fields.collapse_cells):
        return f"{cq.UNCALIBRATED}: the per-pile fields keep no collapse cells"
    curves = perpile.collapse_curves_of(ex.stress_field(point))
    ok = np.isfinite(curves.S) & np.isfinite(curves.value)
    k, cols = np.nonzero(ok)
    cells = np.stack([curves.row[k], cols], axis=1)
    if not (
        np.array_equal(cells, fields.collapse_cells)
        and cq.same_cells(curves.S[k, cols], fields.collapse_S)
    ):
        return f"{cq.UNCALIBRATED}: {cq.OTHER_CELLS}"
    return perpile.collapse_test(fields)


def _word(t) -> str:
    if t.test.p < REJECT_P:
        return f"**rows differ** (calibrated p = {t.test.p_text}): not one function of S"
    return f"collapse not rejected (calibrated p = {t.test.p_text})"


def rows(data: Data) -> list[Row]:
    out = []
    for mu in data.three_mus() if data.standard else []:
        try:
            pam = ex.psi_analysis(data.largest(mu))
        except FAILURES:
            continue
        if pam.collapse is None:
            continue
        c = pam.collapse
        t = calibrated(data, pam.point)
        if isinstance(t, str):
            measured = f"{c.rms:.3f} rad"
            extra = f"chi2/dof about the mean curve = {c.chi2_dof:.2g}; {t}"
            verdict = f"no verdict: {t}"
        else:
            measured = f"{c.rms:.3f} rad; {t.rows.text()}"
            if t.bulk is not None:
                measured += f"; without the floor row ({t.bulk.observed.n_curves} rows): "
                measured += f"{t.bulk.text()}, {_word(t.bulk)}"
            extra = (
                f"chi2/dof about the mean curve = {c.chi2_dof:.2g} (summary errors); "
                f"calibrated by a pile bootstrap ({t.rows.test.resamples} resamples of "
                f"{pam.point.n_piles} piles)"
            )
            verdict = _word(t.rows)
        out.append(
            Row(
                f"collapse of Psi(S, z) at mu = {mu:g} (rms spread across heights)",
                "close to scaling at mu = 1, broken at mu = 0.01",
                measured,
                f"{c.n_curves} rows, N = {pam.point.n}; {extra}",
                verdict,
                c.rms,
            )
        )
    return out


def discussion(data: Data) -> list[str]:
    return []


def fig_psilines(data: Data, path: Path, dpi: float) -> Path:
    mus = data.three_mus()
    fig = style.figure(6.4, 3.1 * len(mus) + 0.4)
    axes = np.atleast_1d(fig.subplots(len(mus), 1))
    for ax, mu in zip(axes, mus):
        pt = data.largest(mu)
        sf = ex.stress_field(pt)
        heights, chosen = ex.plotted_rows(pt, sf)
        curves = an.psi_curves(sf, heights)
        curves_against_s(ax, curves, "\u03a8 (rad)")
        a = (np.pi - 2 * sf.phi) / 4
        for s in (a, -a):
            ax.axhline(s, color="0.4", ls=":", lw=0.8)
        ax.text(1.28, a, "(\u03c0-2\u03c6)/4", fontsize=style.LEGEND_SIZE, va="bottom", ha="right")
        ax.set_ylim(-np.pi / 2 - 0.25, np.pi / 2 + 0.25)
        ax.legend(fontsize=style.LEGEND_SIZE, ncol=2, loc="lower right")
        style.title(
            ax,
            f"\u03bc = {mu:g}, N = {pt.n}: \u03a8(S, z) along plaquette rows, from the mean "
            f"stress of {pt.n_piles} piles; \u03c6 = {sf.phi:.3f}; z from the apex; {chosen}",
        )
    style.suptitle(fig, f"\u03a8(S, z) (fig. psilines) - campaign {data.label}")
    return _save(fig, path, dpi)


FIGURES = {"psilines": fig_psilines}
