"""The mean stress field drawn: the principal axis per plaquette coloured by Y (fig.
psidir) and the scaled stresses s_ij(S, z) = sigma_ij / (rho g z) (fig. simsol).

Reads ``extract.stress_field`` of the largest N at the mu nearest 0.1 and 1. Figures
``psidir`` and ``simsol``; the numbers read from these fields are in :mod:`.s_m`,
:mod:`.psi_centre`, :mod:`.stability` and :mod:`.collapse`, so no rows here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection

from ... import analysis as an
from ...render import style
from .. import extract as ex
from ..extract import Data
from ..plots import _save, curves_against_s, panel_aspect, stacked_panels
from ..rows import Row

NAME = "stress_fields"


def rows(data: Data) -> list[Row]:
    return []


def discussion(data: Data) -> list[str]:
    return []


def _psi_map(fig, ax, sf: an.StressField) -> None:
    X, Yc = np.meshgrid(sf.x, sf.y)
    ok = (sf.coverage >= 0.5) & np.isfinite(sf.psi) & np.isfinite(sf.Y)
    h = 0.4 * sf.grid.side
    psi = sf.psi[ok]
    d = h * np.column_stack([np.sin(psi), -np.cos(psi)])
    ctr = np.column_stack([X[ok], Yc[ok]])
    lc = LineCollection(
        np.stack([ctr - d, ctr + d], axis=1), array=sf.Y[ok], cmap=style.Y_MAP, lw=1.4
    )
    lc.set_norm(style.y_norm(float(np.nanmax(sf.Y[ok])) if ok.any() else 1.0))
    ax.add_collection(lc)
    cax = ax.inset_axes([1.02, 0.0, 0.025, 1.0])
    fig.colorbar(lc, cax=cax, label="Y = R/(P sin \u03c6): > 1 unstable")
    half = sf.apex_height / sf.tan_phi
    xs = np.linspace(-half, half, 3)
    ax.plot(xs, sf.apex_height - sf.tan_phi * np.abs(xs), "--", color="0.5", lw=0.8)
    ax.set_xlim(-half - sf.grid.side, half + sf.grid.side)
    ax.set_ylim(-0.5, sf.apex_height + sf.grid.side)
    ax.set_aspect("equal")
    ax.axhline(0, color="0.3", lw=0.8)
    ax.set_xlabel("x / \u03bb")
    ax.set_ylabel("y / \u03bb (z = H - y from the apex)")


def fig_psidir(data: Data, path: Path, dpi: float) -> Path:
    mus = []
    for t in (0.1, 1.0):
        m = data.nearest_mu(t)
        if m not in mus:
            mus.append(m)
    fields = [(mu, data.largest(mu)) for mu in mus]
    fields = [(mu, pt, ex.stress_field(pt)) for mu, pt in fields]
    fig, axes = stacked_panels(
        10, [panel_aspect(sf.apex_height, 2 * sf.apex_height / sf.tan_phi) for _, _, sf in fields]
    )
    for ax, (mu, pt, sf) in zip(axes, fields):
        _psi_map(fig, ax, sf)
        style.title(
            ax,
            f"\u03bc = {mu:g}, N = {pt.n}: major principal axis of the mean stress of "
            f"{pt.n_piles} piles on 2.4\u03bb plaquettes (coverage \u2265 1/2), "
            f"\u03c6 = {sf.phi:.3f}",
        )
    style.suptitle(
        fig, f"direction \u03a8(x, z) of the principal stress (fig. psidir) - campaign {data.label}"
    )
    return _save(fig, path, dpi)


def fig_simsol(data: Data, path: Path, dpi: float) -> Path:
    mu = data.nearest_mu(1.0)
    pt = data.largest(mu)
    sf = ex.stress_field(pt)
    heights, chosen = ex.plotted_rows(pt, sf)
    fig = style.figure(6.4, 9.0)
    axes = fig.subplots(3, 1, sharex=True)
    for ax, name in zip(axes, ("zz", "xz", "xx")):
        curves_against_s(ax, an.scaled_curves(sf, name, heights), f"s_{name}")
    axes[0].legend(fontsize=style.LEGEND_SIZE, ncol=2)
    style.suptitle(
        fig,
        f"scaled stresses s_ij(S, z) = \u03c3_ij/(\u03c1 g z) (fig. simsol) at \u03bc = {mu:g}, "
        f"N = {pt.n}: mean stress of {pt.n_piles} piles, \u03c6 = {sf.phi:.3f}, "
        f"\u03c1 = M / triangle area = {sf.density:.3f} m/\u03bb\u00b2; {chosen} - campaign "
        f"{data.label}",
    )
    return _save(fig, path, dpi)


FIGURES = {"psidir": fig_psidir, "simsol": fig_simsol}
