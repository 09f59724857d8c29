"""The collapse of Psi(S, z) across heights: how far the pile is from scaling (close at
mu = 1, broken at mu = 0.01 in the paper).

Reads ``extract.psi_analysis`` of the largest N at the mu nearest 0.01, 0.1 and 1.
Figure ``psilines`` (Psi(S, z) on up to six rows); one row per mu (the rms spread across
heights); no discussion.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ... import analysis as an
from ...render import style
from .. import extract as ex
from ..extract import Data
from ..plots import _save, curves_against_s
from ..rows import FAILURES, Row

NAME = "collapse"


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
        out.append(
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
