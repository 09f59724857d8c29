"""The size collapse of the stress fields: Psi(S, z) and s_ij(S, z) of the standard points
of several N at one mu compared at the same relative depth z/H, and the breaking of
scaling (each point's spread of Psi across depth) against phi N^(1/3), the paper's
phi / phi_c (:mod:`taichipile.analysis.sizecollapse`).

Reads the summary's folded mean stress of the standard points with at least MIN_PILES
piles. Figure ``size_collapse``; rows ``size collapse of Psi (mu = ...)``, ``size
collapse of s_zz (mu = ...)`` and ``breaking of scaling against phi N^(1/3)``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...analysis import sizecollapse as sc
from ...analysis.stress import StressField
from ...render import style
from ..extract import Data, Unavailable, stress_field
from ..plots import _save as save
from ..rows import Row

NAME = "sizecollapse"
MIN_PILES = 4
SHOWN_ZETA = 0.5  # the relative depth drawn
PAPER_COLLAPSE = (
    "Psi(S, z), s_ij(S, z) are functions of S only where scaling holds (figs. psilines, "
    "simsol): nearly so at mu = 1, broken at mu = 0.01"
)
PAPER_PHI_C = "scaling breaks where phi ~ phi_c ~ N^(-1/3) (eqs. R, predict)"


def fields(data: Data, mu: float) -> dict[int, StressField]:
    out = {}
    for n in data.sizes(mu):
        p = data.standard[(mu, n)]
        if p.n_piles >= MIN_PILES:
            out[n] = stress_field(p, folded=True)
    return out


def families(data: Data) -> dict[float, dict[int, StressField]]:
    """mu -> {N: folded field} for the mus with two sizes or more."""
    if "size_families" not in data.cache:
        fam = {mu: fields(data, mu) for mu in data.mus()}
        data.cache["size_families"] = {mu: f for mu, f in fam.items() if len(f) >= 2}
    return data.cache["size_families"]


def collapses(data: Data, name: str) -> dict[float, sc.SizeCollapse]:
    key = ("size_collapse", name)
    if key not in data.cache:
        data.cache[key] = {mu: sc.size_collapse(f, name) for mu, f in families(data).items()}
    return data.cache[key]


def phi_c_test(data: Data) -> sc.PhiCTest:
    if "phi_c_test" not in data.cache:
        mus, ns, phis, br = [], [], [], []
        for mu in data.mus():
            for n, f in fields(data, mu).items():
                within = sc.size_collapse({n: f}, "psi").within[0]
                mus.append(mu)
                ns.append(n)
                phis.append(f.phi)
                br.append(sc.excess_spread(within))
        data.cache["phi_c_test"] = sc.breaking_against_phi_c(mus, ns, phis, br)
    return data.cache["phi_c_test"]


def _spreads(r: sc.SizeCollapse) -> tuple[float, float]:
    across = np.array([sc.excess_spread(c) for c in r.across], float)
    within = np.array([sc.excess_spread(w) for w in r.within], float)
    a = float(np.sqrt(np.nanmean(across**2))) if np.isfinite(across).any() else np.nan
    w = float(np.nanmax(within)) if np.isfinite(within).any() else np.nan
    return a, w


def rows(data: Data) -> list[Row]:
    out = []
    if not families(data):
        raise Unavailable(f"no mu has {MIN_PILES}-pile standard points at two sizes")
    for name in ("psi", "s_zz"):
        for mu, r in collapses(data, name).items():
            label = f"size collapse of {'Psi' if name == 'psi' else name} (\u03bc = {mu:g})"
            sizes = ", ".join(f"{n:g}" for n in r.sizes)
            if not r.across:
                out.append(Row(label, PAPER_COLLAPSE, "n/a", f"N = {sizes}", "too few bulk rows"))
                continue
            across, within = _spreads(r)
            verdict = (
                "sizes collapse (spread across N within that across depth)"
                if np.isfinite(within) and across <= within
                else "sizes differ beyond the spread across depth"
            )
            out.append(
                Row(
                    label=label,
                    paper=PAPER_COLLAPSE,
                    measured=(
                        f"excess spread across N {across:.3f} (chi2/dof {r.chi2_across:.2f}), "
                        f"largest across depth within one N {within:.3f}"
                    ),
                    source=f"N = {sizes} at z/H = {', '.join(f'{z:g}' for z in r.zetas)}",
                    verdict=verdict,
                    value=across,
                )
            )
    t = phi_c_test(data)
    ok = np.isfinite(t.breaking)
    verdict = "-"
    if np.isfinite(t.rho):
        verdict = (
            f"consistent (Spearman \u03c1 = {t.rho:.2f}, p = {t.p:.2g})"
            if t.rho < 0 and t.p < 0.05
            else f"not shown (Spearman \u03c1 = {t.rho:.2f}, p = {t.p:.2g})"
        )
    out.append(
        Row(
            label="breaking of scaling against phi N^(1/3)",
            paper=PAPER_PHI_C,
            measured="; ".join(
                f"\u03bc = {m:g}: x = {x:.2f}, {b:.3f}"
                for m, x, b in zip(t.mu[ok], t.x[ok], t.breaking[ok])
            ),
            source=f"{int(ok.sum())} standard points (excess spread of Psi across depth)",
            verdict=verdict,
            value=t.rho,
        )
    )
    return out


def discussion(data: Data) -> list[str]:
    t = phi_c_test(data)
    return [
        "**Size collapse of the stress fields.** Psi and the scaled stresses of piles of "
        "different N at one \u03bc are compared row by row at the same relative depth z/H "
        "(the floor row left out); the spread across N is set beside each size's own "
        "spread across depth (the paper's breaking of scaling), both beyond their error "
        "bars. The breaking of each point, against x = \u03c6 N^(1/3) (\u03c6/\u03c6_c up to "
        f"the paper's unknown prefactor), has a Spearman rank correlation {t.rho:.2f} "
        f"(p = {t.p:.2g}): negative means the breaking falls as \u03c6 grows past \u03c6_c, "
        "as the paper proposes. Across \u03bc this is mostly \u03c6 itself; within one \u03bc "
        "the sizes span too little of x to tell."
    ]


def _family(data: Data) -> tuple[float, dict[int, StressField]]:
    fam = families(data)
    if not fam:
        raise Unavailable(f"no mu has {MIN_PILES}-pile standard points at two sizes")
    mu = max(fam, key=lambda m: (len(fam[m]), m))
    return mu, fam[mu]


def draw(data: Data, path: Path, dpi: float) -> Path:
    mu, fam = _family(data)
    fig = style.figure(10.0, 7.0, dpi)
    axes = fig.subplots(2, 2).ravel()
    colours = style.sequence_colours(len(fam))
    for ax, name in zip(axes[:3], ("psi", "s_zz", "s_xx")):
        c = sc.across_sizes(fam, name, SHOWN_ZETA)
        mid = c.S.shape[1] // 2 if len(c.z) else 0
        for k, colour in zip(range(len(c.z)), colours):
            S, v, e = c.S[k, mid:], c.value[k, mid:], c.err[k, mid:]
            ok = np.isfinite(S) & np.isfinite(v)
            ax.errorbar(
                S[ok],
                v[ok],
                e[ok],
                fmt="o-",
                ms=3,
                capsize=2,
                color=colour,
                label=f"N = {c.z[k]:g}",
            )
        ax.set_xlabel("S = x tan\u03c6 / z")
        ax.set_ylabel("\u03a8 [rad]" if name == "psi" else name)
        style.title(
            ax, f"{'Ψ' if name == 'psi' else name} at z/H \u2248 {SHOWN_ZETA:g}, \u03bc = {mu:g}"
        )
    axes[0].legend(fontsize=style.LEGEND_SIZE)
    t = phi_c_test(data)
    ax = axes[3]
    ok = np.isfinite(t.breaking)
    mus = sorted(set(t.mu[ok]))
    for m, colour in zip(mus, style.sequence_colours(len(mus))):
        sel = ok & (t.mu == m)
        ax.plot(t.x[sel], t.breaking[sel], "o", color=colour, label=f"\u03bc = {m:g}")
    ax.set_xlabel("\u03c6 N^(1/3)  (\u221d \u03c6 / \u03c6_c)")
    ax.set_ylabel("excess spread of \u03a8 across depth [rad]")
    style.title(ax, f"breaking of scaling (Spearman \u03c1 = {t.rho:.2f}, p = {t.p:.2g})")
    ax.legend(fontsize=style.LEGEND_SIZE - 1, ncol=2)
    style.suptitle(fig, f"Size collapse of the stress fields - campaign {data.label}")
    return save(fig, path, dpi)


FIGURES = {"size_collapse": draw}
