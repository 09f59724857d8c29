"""The paper's theory figures as PNG files (matplotlib, Agg, imported only when called).

:func:`theory_figures` writes numsol.png, stab.png, szzxxfig.png, half.png, dip.png, fit.png and
psifit2.png (named after the paper's figure labels) and returns their paths; ``apps/theory.py
--plots DIR`` and a figures app call it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .bottom import bottom_closure
from .closures import QUARTIC_SM_MAX, SeriesPsi, TanhPsi
from .lengths import S_m as S_m_estimate
from .report import PAPER_FIT
from .scaling import solve_from_surface
from .series import CentreSeries, alpha_c, series_recursion

DEFAULT_PHIS = (0.1, 0.2, 0.3, 0.36, 0.45)


def _subplots(*shape: int, figsize: tuple[float, float], **kw):
    """A pyplot-free figure and its axes (the Figure API: no backend is ever switched, so
    a notebook's inline plots keep working)."""
    from ..render import style

    fig = style.figure(*figsize)
    return fig, fig.subplots(*shape, **kw)


def theory_figures(
    outdir: str | Path,
    phi_values: Sequence[float] = DEFAULT_PHIS,
    beta: float = 3.0,
    *,
    N: float = 1000.0,
    bottom_S_m: float = 0.75,
    szz_phi: float = math.pi / 9,
    alphas: Sequence[float] = (1.0, 1.1, 1.2, 1.2764, 1.35, 1.45, 1.55),
    psi_data: tuple[np.ndarray, np.ndarray] | None = None,
    dpi: int = 120,
) -> list[Path]:
    """Write the theory figures into ``outdir``; returns the written paths.

    ``psi_data`` = (S, Psi) measured points to overlay on fit.png and psifit2.png."""
    from ..render import style

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    S = np.linspace(0.0, 1.0, 401)
    written: list[Path] = []
    sols = {phi: solve_from_surface(phi, TanhPsi(phi, beta)) for phi in phi_values}

    def save(fig, name: str) -> None:
        p = out / name
        fig.savefig(p, dpi=dpi)
        written.append(p)

    # numsol: s_xx, s_xz, s_zz for several phi
    fig, axes = _subplots(3, 1, figsize=(5.5, 9), sharex=True)
    for phi, sol in sols.items():
        vals = sol.at(S)
        lab = f"phi={phi:.3g}" + ("" if sol.reaches_axis else f" (ends at S={sol.S_stop:.3f})")
        for ax, v in zip(axes, vals):
            ax.plot(S, v, label=lab)
    for ax, name in zip(axes, ("s_xx", "s_xz", "s_zz")):
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=style.LEGEND_SIZE)
    style.title(axes[0], f"inward solutions, tanh closure beta={beta:g} (eq. psifit)")
    axes[-1].set_xlabel("S")
    save(fig, "numsol.png")

    # stab: Y^2
    fig, ax = _subplots(figsize=(5.5, 4))
    for phi, sol in sols.items():
        ax.plot(S, sol.Y2(S), label=f"phi={phi:.3g}")
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_xlabel("S")
    ax.set_ylabel("Y^2 = R^2/(P sin phi)^2")
    style.title(ax, "stability of the scaling solutions (Y^2 > 1: unstable)")
    ax.legend(fontsize=style.LEGEND_SIZE)
    ax.grid(alpha=0.3)
    save(fig, "stab.png")

    # szzxxfig: centre series for a range of alpha, per unit M
    t = math.tan(szz_phi)
    Ss = np.linspace(0.0, 0.3, 301)
    fig, axes = _subplots(2, 1, figsize=(5.5, 7), sharex=True)
    for a in alphas:
        c = series_recursion(t, SeriesPsi(a, PAPER_FIT["beta"], PAPER_FIT["gamma"]).taylor(7), 6)
        zz = np.polynomial.polynomial.polyval(Ss, c["s_zz"][:7]) - c["s_zz"][0]
        xx = np.polynomial.polynomial.polyval(Ss, c["s_xx"][:7]) - c["s_xx"][0]
        axes[0].plot(Ss, zz, label=f"alpha={a:.4g}")
        axes[1].plot(Ss, xx, label=f"alpha={a:.4g}")
    axes[0].set_ylabel("(s_zz - s_zz(0)) / M")
    axes[1].set_ylabel("(s_xx - s_xx(0)) / M")
    axes[1].set_xlabel("S")
    style.title(
        axes[0],
        f"centre series to S^6, phi=pi/9, beta={PAPER_FIT['beta']}, gamma={PAPER_FIT['gamma']}"
        f"\nalpha_c={alpha_c(PAPER_FIT['beta']):.4f}, alpha_sing={1 / (3 * t):.4f}",
    )
    axes[0].legend(fontsize=style.LEGEND_SIZE)
    for ax in axes:
        ax.grid(alpha=0.3)
    save(fig, "szzxxfig.png")

    # half: bottom models
    fig, ax = _subplots(figsize=(5.5, 4))
    for phi in phi_values:
        if bottom_S_m < QUARTIC_SM_MAX:
            cl = bottom_closure(phi, S_m=bottom_S_m)
            ax.plot(S, cl(S), label=f"quartic, phi={phi:.3g}, S_m={bottom_S_m:g}")
    sm = S_m_estimate(N, phi_values[len(phi_values) // 2])
    phi_mid = phi_values[len(phi_values) // 2]
    cl = bottom_closure(phi_mid, S_m=sm, model="power")
    ax.plot(S, cl(S), "k--", label=f"power, phi={phi_mid:.3g}, S_m={sm:.3f} (N={N:g})")
    ax.set_xlabel("S")
    ax.set_ylabel("Psi(S, z=h)")
    style.title(ax, "bottom model: Psi(0) = Psi(1) = 0, maximum at S_m")
    ax.legend(fontsize=style.LEGEND_SIZE)
    ax.grid(alpha=0.3)
    save(fig, "half.png")

    # dip: base pressure with the bottom model
    fig, ax = _subplots(figsize=(5.5, 4))
    for phi in phi_values:
        if bottom_S_m >= QUARTIC_SM_MAX:
            break
        bs = solve_from_surface(phi, bottom_closure(phi, S_m=bottom_S_m))
        ax.plot(S, bs.base_pressure(S), label=f"phi={phi:.3g}")
    ax.set_xlabel("S")
    ax.set_ylabel("p = s_xx + s_zz")
    style.title(ax, f"base pressure, quartic bottom model S_m={bottom_S_m:g}")
    ax.legend(fontsize=style.LEGEND_SIZE)
    ax.grid(alpha=0.3)
    save(fig, "dip.png")

    # fit: the tanh closure
    fig, ax = _subplots(figsize=(5.5, 4))
    for phi in phi_values:
        ax.plot(S, TanhPsi(phi, beta)(S), label=f"phi={phi:.3g}")
    if psi_data is not None:
        ax.plot(psi_data[0], psi_data[1], "o", ms=3, color="r", label="data")
    ax.set_xlabel("S")
    ax.set_ylabel("Psi_fit(S)")
    style.title(ax, f"eq. (psifit), beta={beta:g}: Psi(1) = (pi - 2 phi)/4")
    ax.legend(fontsize=style.LEGEND_SIZE)
    ax.grid(alpha=0.3)
    save(fig, "fit.png")

    # psifit2: the paper's centre fit
    Sc = np.linspace(0.0, 0.6, 301)
    sp = SeriesPsi(**PAPER_FIT)
    fig, ax = _subplots(figsize=(5.5, 4))
    ax.plot(Sc, sp(Sc), "b", label="alpha S - beta S^3 + gamma S^5 (paper's fit)")
    ax.plot(Sc, TanhPsi(szz_phi, beta)(Sc), "g--", label=f"tanh, phi=pi/9, beta={beta:g}")
    cs = CentreSeries(szz_phi, sp, M=1.0)
    ax.axvline(cs.radius, color="gray", ls=":", label=f"series radius ~{cs.radius:.2f}")
    if psi_data is not None:
        ax.plot(psi_data[0], psi_data[1], "o", ms=3, color="r", label="data")
    ax.set_xlabel("S")
    ax.set_ylabel("Psi(S)")
    style.title(ax, "the paper's centre fit: alpha, beta, gamma = 1.64052, 2.77268, 3.872")
    ax.legend(fontsize=style.LEGEND_SIZE)
    ax.grid(alpha=0.3)
    save(fig, "psifit2.png")
    return written
