"""The key numbers of the theory for one angle of repose, closure and pile size, as a plain
dict (what ``taichipile theory`` prints and docs/theory.md quotes).

This module owns no physics: it calls the others and collects their answers, including the
ones that say a quantity does not exist.
"""

from __future__ import annotations

import math
from typing import Any

from .. import paper
from . import _validate as V
from .bottom import axis_slope, bottom_closure, dip
from .closures import QUARTIC_SM_MAX, SeriesPsi, TanhPsi
from .lengths import (
    N_for_S_m,
    S_m,
    delta_phi,
    edge_length,
    pade_C2,
    phi_c,
    surface_ratio,
    z_max,
)
from .scaling import (
    Y2_surface,
    naive_exponential,
    propagator,
    solve_from_surface,
    surface_slopes,
)
from .series import CentreSeries, alpha_c, alpha_sing, resonant_alphas, series_coefficients

#: the paper's fit of eq. (psiex) near the centre (caption of fig. psifit2), used at phi = pi/9
PAPER_FIT = paper.psi_centre_fit()
PAPER_FIT_PHI = paper.PSI_CENTRE_PHI
#: the paper's Pade numbers: C1 ~ 2.5, phi_max ~ 24 degrees
PAPER_PADE = {"C1": paper.C1.value, "phi_max": math.radians(paper.PHI_MAX_DEG.value)}
PHI_MIN = 1e-6  # below it sin^2 phi vanishes against 1 in the scaling terms (1e-10 divided by 0)
BETA_MAX = 1e3  # tanh(beta S) is a step at S = 1e-3 already; 1e308 overflowed cosh
N_MAX = 1e15  # far past any pile; the lengths grow as sqrt(N)


def critical_phi(beta: float, lo: float = 0.02, hi: float = 0.6, tol: float = 1e-4) -> float | None:
    """The angle below which the tanh closure's scaling solution has Y^2 > 1 somewhere in
    [0, 1) (bisection); None if the answer is the same at both ends of [lo, hi]."""
    beta = V.positive("beta", beta)

    def unstable(phi: float) -> bool:
        sol = solve_from_surface(phi, TanhPsi(phi, beta))
        return bool(sol.unstable_intervals())

    a, b = V.phi(lo, "lo"), V.phi(hi, "hi")
    ua, ub = unstable(a), unstable(b)
    if ua == ub:
        return None
    while b - a > tol:
        m = 0.5 * (a + b)
        if unstable(m) == ua:
            a = m
        else:
            b = m
    return 0.5 * (a + b)


def _taylor_abg(psi: TanhPsi) -> tuple[float, float, float, float]:
    c = psi.taylor(7)
    return float(c[1]), float(-c[3]), float(c[5]), float(-c[7])


def key_numbers(phi: float, beta: float = 3.0, N: float = 1000.0) -> dict[str, Any]:
    """Everything ``taichipile theory`` prints, for the tanh closure at (phi, beta) and N grains."""
    phi, beta, N = V.phi(phi), V.positive("beta", beta), V.at_least("N", N, 1.0)
    if phi < PHI_MIN:
        raise ValueError(f"phi={phi!r} is out of range: allowed range is [{PHI_MIN:g}, pi/4)")
    if beta > BETA_MAX:
        raise ValueError(f"beta={beta!r} is out of range: allowed range is (0, {BETA_MAX:g}]")
    if N > N_MAX:
        raise ValueError(f"N={N!r} is out of range: allowed range is [1, {N_MAX:g}]")
    t = math.tan(phi)
    psi = TanhPsi(phi, beta)
    sol = solve_from_surface(phi, psi)
    out: dict[str, Any] = {"phi": phi, "t": t, "beta": beta, "N": N}
    out["closure"] = {
        "Psi(1)": float(psi(1.0)),
        "alpha=Psi'(0)": psi.slope0,
        "alpha t": psi.slope0 * t,
        "m2": sol.m2,
    }
    out["solution"] = {
        "reaches_axis": sol.reaches_axis,
        "message": sol.message,
        "singular_points": [(p.S, p.kind, p.exponent) for p in sol.singular],
        "axis": sol.axis,
        "M": sol.M,
    }
    if sol.reaches_axis:
        prop = propagator(phi, psi)
        out["solution"]["s_zz(0) propagator"] = prop.s()[1]
        out["solution"]["naive exp, s_zz(0.5)"] = naive_exponential(phi, psi, 0.5)["s_zz"]
        out["solution"]["true s_zz(0.5)"] = sol.at(0.5)[2]
        out["solution"]["naive exp, s_zz(0.02)"] = naive_exponential(phi, psi, 0.02)["s_zz"]
    out["stability"] = {
        "Y2 extremes": sol.Y2_extremes(),
        "Y2 > 1 on": sol.unstable_intervals(),
        "Y2(1)": Y2_surface(phi, float(psi(1.0))),
    }
    out["surface slopes"] = surface_slopes(phi, psi)
    a, b, g, d = _taylor_abg(psi)
    out["series (tanh closure)"] = {
        "alpha, beta, gamma, delta": (a, b, g, d),
        "coefficients": dict(series_coefficients(t, a, b, g, delta=d, M=sol.M or 1.0)),
        "note": series_coefficients(t, a, b, g, delta=d).note,
        "alpha_c(beta_eff)": alpha_c(b) if b > 0 else None,
    }
    pf = PAPER_FIT
    t9 = math.tan(PAPER_FIT_PHI)
    sc = series_coefficients(t9, pf["alpha"], pf["beta"], pf["gamma"], M=1.0)
    spsi = SeriesPsi(pf["alpha"], pf["beta"], pf["gamma"])
    out["series (paper fit at phi = pi/9, per unit M)"] = {
        "coefficients": dict(sc),
        "note": sc.note,
        "denominators": sc.denominators,
        "alpha_c": alpha_c(pf["beta"]),
        "alpha_sing": alpha_sing(t9),
        "alpha_sing as printed (t = phi)": 1.0 / (3.0 * PAPER_FIT_PHI),
        "resonant alphas": resonant_alphas(t9, 8),
        "radius of convergence": CentreSeries(PAPER_FIT_PHI, spsi, M=1.0).radius,
        "Psi(1) of the fit": float(spsi(1.0)),
        "solution from the surface": solve_from_surface(PAPER_FIT_PHI, spsi).message,
    }
    out["alpha_sing"] = alpha_sing(t)
    out["resonant alphas"] = resonant_alphas(t, 8)
    out["lengths"] = {
        "z_max": z_max(N, phi),
        "L": edge_length(N, phi),
        "R (alpha=1/2)": surface_ratio(N, phi),
        "phi_c small-angle": phi_c(N, method="small-angle"),
        "phi_c exact": phi_c(N),
        "delta phi": delta_phi(N, phi),
        "S_m": S_m(N, phi),
        "N for S_m = 0.8": N_for_S_m(0.8, phi),
        f"Pade C2 (C1={paper.C1.text}, phi_max={paper.PHI_MAX_DEG.text} deg)": pade_C2(
            PAPER_PADE["C1"], PAPER_PADE["phi_max"]
        ),
    }
    bottom: dict[str, Any] = {}
    sm = S_m(N, phi)
    for label, kw in (
        ("quartic S_m=0.75", {"S_m": 0.75, "model": "quartic"}),
        (f"power S_m={sm:.4f} (eq. finsm)", {"S_m": sm, "model": "power"}),
    ):
        if kw["model"] == "quartic" and kw["S_m"] >= QUARTIC_SM_MAX:
            continue
        if kw["model"] == "power" and not math.exp(-1.0) < kw["S_m"] < 1.0:
            # eq. (finsm) at small N (N = 1, 2) gives S_m <= 1/e, where the power model has
            # no maximum: say so rather than refusing a valid N
            bottom[label] = {"closure": "none: the power model needs S_m in (1/e, 1)"}
            continue
        cl = bottom_closure(phi, **kw)
        bs = solve_from_surface(phi, cl)
        dd = dip(bs)
        bottom[label] = {
            "closure": repr(cl),
            "reaches_axis": bs.reaches_axis,
            "p(0)": None if not bs.reaches_axis else float(bs.base_pressure(0.0)),
            "dip": None if dd is None else dd.__dict__,
            "p'(0+)": axis_slope(bs),
        }
    out["bottom"] = bottom
    out["critical phi (tanh, this beta)"] = critical_phi(beta)
    return out
