"""The bottom of the pile (section "Consequences of breaking of scaling at the bottom").

At the floor Psi(S, z = h) vanishes at the edge (eq. psi2) and has a maximum near S_m (eq.
finsm). This module owns the integration of eqs. (final), (constit) from the edge with such a
bottom closure, the base pressure p(S) = s_xx + s_zz (the paper's "P = s_xx + s_yy": s_yy is
s_zz, and this is 2P in the notation of eq. inv), and the detection of a central dip.

The edge S = 1 is a singular point when Psi(1) = 0; :func:`taichipile.theory.solve_from_surface`
starts there from the edge series. Near the axis the base pressure of a closure with
Psi = alpha S + a2 S^2 + ... has the slope p'(0+) = -a2 (1 - s_zz(0)) / (t alpha^2)
(:func:`axis_slope`): a closure that is not odd-smooth at the axis makes a cusp, a dip when
a2 < 0 -- the quartic bottom model's free choice that decides the dip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _validate as V
from .closures import BottomPsi, PowerBottomPsi, Psi
from .lengths import S_m as S_m_estimate
from .scaling import ScalingSolution, solve_from_surface


def bottom_closure(
    phi: float,
    *,
    S_m: float | None = None,
    N: float | None = None,
    model: str = "quartic",
    slope0: float | None = None,
    psi_max: float | None = None,
) -> Psi:
    """The bottom closure: S_m given, or from eq. (finsm) with N grains. ``model`` 'quartic'
    (:class:`BottomPsi`, S_m < 0.7887) or 'power' (:class:`PowerBottomPsi`, S_m in (1/e, 1))."""
    if S_m is None:
        if N is None:
            raise ValueError("give S_m or N (S_m then follows from eq. finsm)")
        S_m = S_m_estimate(N, phi)
    if model == "quartic":
        return BottomPsi(phi, S_m, slope0=slope0, psi_max=psi_max)
    if model == "power":
        if slope0 is not None:
            raise ValueError("slope0 is fixed by S_m in the 'power' model: leave it None")
        return PowerBottomPsi(phi, S_m, psi_max=psi_max)
    raise ValueError(f"model={model!r} is invalid: allowed values are 'quartic', 'power'")


def solve_bottom(phi: float, **kwargs: float | str | None) -> ScalingSolution:
    """Integrate from the edge with :func:`bottom_closure` (same keywords)."""
    return solve_from_surface(phi, bottom_closure(phi, **kwargs))  # type: ignore[arg-type]


@dataclass(frozen=True)
class Dip:
    """A central dip of p(S): ``has_dip`` when p has its maximum away from the axis.
    ``depth`` = (p_peak - p_axis)/p_peak; ``S_peak`` where the maximum is."""

    has_dip: bool
    p_axis: float
    p_peak: float
    S_peak: float
    depth: float


def find_dip(S: np.ndarray, p: np.ndarray) -> Dip:
    """Dip of a sampled base pressure (S increasing from the axis; NaN entries ignored)."""
    S = np.asarray(S, dtype=float)
    p = np.asarray(p, dtype=float)
    ok = np.isfinite(p)
    if S.shape != p.shape or np.count_nonzero(ok) < 3 or S[0] != 0 or not ok[0]:
        raise ValueError("find_dip needs p(S) on a grid starting at S = 0 with p(0) finite")
    S, p = S[ok], p[ok]
    i = int(np.argmax(p))
    has = i > 0 and p[i] > p[0] * (1 + 1e-12)
    return Dip(
        has_dip=bool(has),
        p_axis=float(p[0]),
        p_peak=float(p[i]),
        S_peak=float(S[i]),
        depth=float((p[i] - p[0]) / p[i]) if has else 0.0,
    )


def dip(sol: ScalingSolution, n: int = 2001) -> Dip | None:
    """The dip of the solution's base pressure; None when the solution does not reach the axis."""
    if not sol.reaches_axis:
        return None
    S = np.linspace(0.0, 1.0, int(V.at_least("n", n, 3)))
    return find_dip(S, sol.base_pressure(S))


def axis_slope(sol: ScalingSolution) -> float | None:
    """p'(0+) = -a2 M / (t alpha^2) from the centre series (a2 = Psi''(0)/2, M = 1 - s_zz(0));
    None when the solution does not reach the axis."""
    if sol.M is None:
        return None
    der = sol.psi.derivatives(0.0, 2)
    alpha, a2 = der[1], der[2] / 2.0
    return -a2 * sol.M / (math.tan(sol.phi) * alpha * alpha)
