"""The paper's theory figures (matplotlib, imported only when called; Figure API only).

One ``draw_<name>(fig, ...)`` per figure draws on any Figure or SubFigure (a notebook's
too); :func:`theory_figures` writes numsol.png, stab.png, szzxxfig.png, half.png,
dip.png, fit.png and psifit2.png (named after the paper's figure labels) and returns
their paths; ``taichipile theory --plots DIR`` and the paper's figures call it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .. import paper
from .._io import atomic_output
from .bottom import bottom_closure
from .closures import QUARTIC_SM_MAX, SeriesPsi, TanhPsi
from .lengths import S_m as S_m_estimate
from .scaling import solve_from_surface
from .series import CentreSeries, alpha_c, series_recursion

PAPER_FIT = paper.psi_centre_fit()  # the paper's centre fit (alpha, beta, gamma)
DEFAULT_PHIS = (0.1, 0.2, 0.3, 0.36, 0.45)


def draw_numsol(fig, sols: dict, beta: float) -> None:
    """numsol: s_xx, s_xz, s_zz of the inward solutions for several phi."""
    from ..render import style

    axes = fig.subplots(3, 1, sharex=True)
    for phi, sol in sols.items():
        lab = f"phi={phi:.3g}" + ("" if sol.reaches_axis else f" (ends at S={sol.S_stop:.3f})")
        for ax, v in zip(axes, sol.at(_S)):
            ax.plot(_S, v, label=lab)
    for ax, name in zip(axes, ("s_xx", "s_xz", "s_zz")):
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=style.LEGEND_SIZE)
    style.title(axes[0], f"inward solutions, tanh closure beta={beta:g} (eq. psifit)")
    axes[-1].set_xlabel("S")


def draw_stab(fig, sols: dict) -> None:
    """stab: Y^2 of the scaling solutions (above 1: unstable)."""
    from ..render import style

    ax = fig.subplots()
    for phi, sol in sols.items():
        ax.plot(_S, sol.Y2(_S), label=f"phi={phi:.3g}")
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_xlabel("S")
    ax.set_ylabel("Y^2 = R^2/(P sin phi)^2")
    style.title(ax, "stability of the scaling solutions (Y^2 > 1: unstable)")
    ax.legend(fontsize=style.LEGEND_SIZE)
    ax.grid(alpha=0.3)


def draw_szzxx(fig, szz_phi: float, alphas: Sequence[float]) -> None:
    """szzxxfig: the centre series to S^6 for a range of alpha, per unit M."""
    from ..render import style

    t = math.tan(szz_phi)
    Ss = np.linspace(0.0, 0.3, 301)
    axes = fig.subplots(2, 1, sharex=True)
    P = np.polynomial.polynomial
    for a in alphas:
        c = series_recursion(t, SeriesPsi(a, PAPER_FIT["beta"], PAPER_FIT["gamma"]).taylor(7), 6)
        axes[0].plot(Ss, P.polyval(Ss, c["s_zz"][:7]) - c["s_zz"][0], label=f"alpha={a:.4g}")
        axes[1].plot(Ss, P.polyval(Ss, c["s_xx"][:7]) - c["s_xx"][0], label=f"alpha={a:.4g}")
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


def draw_half(fig, phi_values: Sequence[float], bottom_S_m: float, N: float) -> None:
    """half: the bottom models, Psi(0) = Psi(1) = 0 with a maximum at S_m."""
    from ..render import style

    ax = fig.subplots()
    for phi in phi_values:
        if bottom_S_m < QUARTIC_SM_MAX:
            cl = bottom_closure(phi, S_m=bottom_S_m)
            ax.plot(_S, cl(_S), label=f"quartic, phi={phi:.3g}, S_m={bottom_S_m:g}")
    phi_mid = phi_values[len(phi_values) // 2]
    sm = S_m_estimate(N, phi_mid)
    cl = bottom_closure(phi_mid, S_m=sm, model="power")
    ax.plot(_S, cl(_S), "k--", label=f"power, phi={phi_mid:.3g}, S_m={sm:.3f} (N={N:g})")
    ax.set_xlabel("S")
    ax.set_ylabel("Psi(S, z=h)")
    style.title(ax, "bottom model: Psi(0) = Psi(1) = 0, maximum at S_m")
    ax.legend(fontsize=style.LEGEND_SIZE)
    ax.grid(alpha=0.3)


def draw_dip(fig, phi_values: Sequence[float], bottom_S_m: float) -> None:
    """dip: the base pressure that the quartic bottom model gives."""
    from ..render import style

    ax = fig.subplots()
    for phi in phi_values:
        if bottom_S_m >= QUARTIC_SM_MAX:
            break
        bs = solve_from_surface(phi, bottom_closure(phi, S_m=bottom_S_m))
        ax.plot(_S, bs.base_pressure(_S), label=f"phi={phi:.3g}")
    ax.set_xlabel("S")
    ax.set_ylabel("p = s_xx + s_zz")
    style.title(ax, f"base pressure, quartic bottom model S_m={bottom_S_m:g}")
    ax.legend(fontsize=style.LEGEND_SIZE)
    ax.grid(alpha=0.3)


def draw_fit(fig, phi_values: Sequence[float], beta: float, psi_data=None) -> None:
    """fit: the tanh closure of eq. (psifit), with measured points if given."""
    from ..render import style

    ax = fig.subplots()
    for phi in phi_values:
        ax.plot(_S, TanhPsi(phi, beta)(_S), label=f"phi={phi:.3g}")
    if psi_data is not None:
        ax.plot(psi_data[0], psi_data[1], "o", ms=3, color="r", label="data")
    ax.set_xlabel("S")
    ax.set_ylabel("Psi_fit(S)")
    style.title(ax, f"eq. (psifit), beta={beta:g}: Psi(1) = (pi - 2 phi)/4")
    ax.legend(fontsize=style.LEGEND_SIZE)
    ax.grid(alpha=0.3)


def draw_psifit2(fig, szz_phi: float, beta: float, psi_data=None) -> None:
    """psifit2: the paper's centre fit against the tanh closure."""
    from ..render import style

    Sc = np.linspace(0.0, 0.6, 301)
    sp = SeriesPsi(**PAPER_FIT)
    ax = fig.subplots()
    ax.plot(Sc, sp(Sc), "b", label="alpha S - beta S^3 + gamma S^5 (paper's fit)")
    ax.plot(Sc, TanhPsi(szz_phi, beta)(Sc), "g--", label=f"tanh, phi=pi/9, beta={beta:g}")
    cs = CentreSeries(szz_phi, sp, M=1.0)
    ax.axvline(cs.radius, color="gray", ls=":", label=f"series radius ~{cs.radius:.2f}")
    if psi_data is not None:
        ax.plot(psi_data[0], psi_data[1], "o", ms=3, color="r", label="data")
    ax.set_xlabel("S")
    ax.set_ylabel("Psi(S)")
    printed = ", ".join(q.text for q in paper.PSI_CENTRE)
    style.title(ax, f"the paper's centre fit: alpha, beta, gamma = {printed}")
    ax.legend(fontsize=style.LEGEND_SIZE)
    ax.grid(alpha=0.3)


_S = np.linspace(0.0, 1.0, 401)
SIZES = {"numsol": (5.5, 9), "szzxxfig": (5.5, 7)}  # the others are 5.5 x 4 inches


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
    """Write the theory figures into ``outdir`` (one ``draw_*`` function each, on a
    pyplot-free Figure); returns the written paths.

    ``psi_data`` = (S, Psi) measured points to overlay on fit.png and psifit2.png."""
    from ..render import style

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    sols = {phi: solve_from_surface(phi, TanhPsi(phi, beta)) for phi in phi_values}
    drawings = {
        "numsol": lambda f: draw_numsol(f, sols, beta),
        "stab": lambda f: draw_stab(f, sols),
        "szzxxfig": lambda f: draw_szzxx(f, szz_phi, alphas),
        "half": lambda f: draw_half(f, phi_values, bottom_S_m, N),
        "dip": lambda f: draw_dip(f, phi_values, bottom_S_m),
        "fit": lambda f: draw_fit(f, phi_values, beta, psi_data),
        "psifit2": lambda f: draw_psifit2(f, szz_phi, beta, psi_data),
    }
    written: list[Path] = []
    for name, draw in drawings.items():
        fig = style.figure(*SIZES.get(name, (5.5, 4)))
        draw(fig)
        path = out / f"{name}.png"
        with atomic_output(path) as tmp:  # whole or not at all, never through a link
            fig.savefig(tmp, dpi=dpi, format="png")
        written.append(path)
    return written
