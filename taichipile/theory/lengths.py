"""Length scales of the pile (section "New Length Scales") and the Pade law (eq. pade).

This module owns z_max and L of eq. (LN), the ratio R of eq. (R), phi_c of eq. (predict)
(small-angle law and exact root of R = 1), delta phi of eq. (finW), S_m of eq. (finsm) and its
inverse, and the Pade law tan(phi) = C1 mu / (1 + C2 mu) with C2 = C1 / tan(phi_max) and a
weighted fit of C1, C2.

Lengths are in units of the small grain radius lambda; the pile of N grains is a triangle of
area N lambda^2 (the paper's estimate: packing fraction and the size mixture are ignored).
``alpha`` here is the roughness exponent of eq. (kpz), W(L) ~ lambda (L/lambda)^alpha (the
paper reuses the letter of the Psi slope); the paper's closed forms take alpha = 1/2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from . import _validate as V


def _N(N: float) -> float:
    return V.at_least("N", N, 1.0)


def _alpha(alpha: float) -> float:
    return V.in_open("alpha", alpha, 0.0, 1.0, "(0, 1) (roughness exponent)")


def z_max(N: float, phi: float) -> float:
    """Eq. (LN): the height sqrt(N tan phi) of the triangular pile of N grains."""
    return math.sqrt(_N(N) * math.tan(V.phi(phi)))


def edge_length(N: float, phi: float) -> float:
    """Eq. (LN): the length L = z_max / sin(phi) = sqrt(2 N / sin 2phi) of a sloping side."""
    return math.sqrt(2.0 * _N(N) / math.sin(2.0 * V.phi(phi)))


def surface_ratio(N: float, phi: float, alpha: float = 0.5) -> float:
    """Eq. (R): R = W(L)/z_max = 2^(a/2) N^((a-1)/2) / ((sin 2phi)^(a/2) sqrt(tan phi)),
    a = alpha."""
    N, phi, alpha = _N(N), V.phi(phi), _alpha(alpha)
    return edge_length(N, phi) ** alpha / z_max(N, phi)


def phi_c(N: float, alpha: float = 0.5, method: str = "exact") -> float | None:
    """The critical angle where R = 1 (eq. predict).

    ``method="small-angle"``: R ~ N^((alpha-1)/2) phi^(-(alpha+1)/2), so phi_c = N^((alpha-1)/
    (alpha+1)) (N^(-1/3) at alpha = 1/2, eq. predict); ``"exact"``: the root of R(N, phi) = 1 in
    (0, pi/4). R decreases with phi, so the root exists iff R(pi/4) = 2^(alpha/2)
    N^((alpha-1)/2) < 1, i.e. N > 2^(alpha/(1-alpha)) (N > 2 at alpha = 1/2); None otherwise."""
    N, alpha = _N(N), _alpha(alpha)
    if method == "small-angle":
        return N ** ((alpha - 1.0) / (alpha + 1.0))
    if method != "exact":
        raise ValueError(f"method={method!r} is invalid: allowed values are 'exact', 'small-angle'")
    from scipy.optimize import brentq

    def f(lphi: float) -> float:  # in log phi, for roots at tiny phi
        phi = math.exp(lphi)
        return (
            0.5 * alpha * math.log(2.0)
            + 0.5 * (alpha - 1.0) * math.log(N)
            - 0.5 * alpha * math.log(math.sin(2 * phi))
            - 0.5 * math.log(math.tan(phi))
        )

    hi = math.log(math.pi / 4)
    if f(hi) >= 0:
        return None
    lo = math.log(N ** ((alpha - 1.0) / (alpha + 1.0))) - 5.0
    while f(lo) <= 0:
        lo -= 5.0
    return math.exp(brentq(f, lo, hi, xtol=1e-15, rtol=1e-15))


def delta_phi(N: float, phi: float, alpha: float = 0.5) -> float:
    """Eq. (finW): delta phi ~ W/L = (L/lambda)^(alpha-1) = (2N/sin 2phi)^((alpha-1)/2)."""
    return edge_length(N, phi) ** (_alpha(alpha) - 1.0)


def S_m(N: float, phi: float, alpha: float = 0.5) -> float:
    """Eq. (finsm): S_m = 1 - W/L = 1 - (2N/sin 2phi)^((alpha-1)/2) ((2N/sin 2phi)^(-1/4) at
    alpha = 1/2). The paper's derivation takes Delta x = W cos(phi) and h = L sin(phi)."""
    return 1.0 - delta_phi(N, phi, alpha)


def N_for_S_m(S_m_value: float, phi: float, alpha: float = 0.5) -> float:
    """The N at which eq. (finsm) gives S_m (inverse of :func:`S_m`)."""
    s = V.in_open("S_m_value", S_m_value, 0.0, 1.0)
    phi, alpha = V.phi(phi), _alpha(alpha)
    L = (1.0 - s) ** (1.0 / (alpha - 1.0))
    return L * L * math.sin(2 * phi) / 2.0


# ------------------------------------------------------------------------------------------------
# Pade law
# ------------------------------------------------------------------------------------------------
def pade_tanphi(mu: ArrayLike, C1: float, C2: float) -> np.ndarray:
    """Eq. (pade): tan(phi) = C1 mu / (1 + C2 mu)."""
    C1, C2 = V.positive("C1", C1), V.positive("C2", C2)
    mu = np.asarray(mu, dtype=float)
    if np.any(mu < 0) or not np.all(np.isfinite(mu)):
        raise ValueError("mu must be finite and >= 0")
    return C1 * mu / (1.0 + C2 * mu)


def pade_C2(C1: float, phi_max: float) -> float:
    """Eq. (pade): C1/C2 = tan(phi_max), so C2 = C1 / tan(phi_max)."""
    return V.positive("C1", C1) / math.tan(V.phi(phi_max, "phi_max"))


@dataclass(frozen=True)
class PadeFit:
    """tan(phi) = C1 mu / (1 + C2 mu) fitted; errors are 1-sigma; ``cov`` of (C1, C2);
    phi_max = arctan(C1 / C2) with its propagated error; ``chi2_dof`` (NaN without errors)."""

    C1: float
    C1_err: float
    C2: float
    C2_err: float
    cov: np.ndarray
    phi_max: float
    phi_max_err: float
    chi2_dof: float
    n: int

    def __call__(self, mu: ArrayLike) -> np.ndarray:
        return pade_tanphi(mu, self.C1, self.C2)


def fit_pade(mu: ArrayLike, tanphi: ArrayLike, err: ArrayLike | None = None) -> PadeFit:
    """Weighted least squares of eq. (pade) through (mu, tan phi [, err]) (>= 3 points).

    With ``err`` the covariance is absolute (chi^2 reported); without, it is scaled by the
    residual variance."""
    from scipy.optimize import curve_fit

    mu = V.finite_array("mu", mu, min_len=3)
    y = V.finite_array("tanphi", tanphi, min_len=3)
    if mu.shape != y.shape:
        raise ValueError("mu and tanphi must have the same length")
    if np.any(mu <= 0):
        raise ValueError("mu must be > 0 for the fit")
    sigma = None
    if err is not None:
        sigma = V.finite_array("err", err, min_len=3)
        if sigma.shape != mu.shape or np.any(sigma <= 0):
            raise ValueError("err must be > 0, one per point")

    def f(m: np.ndarray, c1: float, c2: float) -> np.ndarray:
        return c1 * m / (1.0 + c2 * m)

    # start from the linearised law 1/tan = 1/(C1 mu) + C2/C1
    A = np.vstack([1.0 / mu, np.ones_like(mu)]).T
    (a, b), *_ = np.linalg.lstsq(A, 1.0 / y, rcond=None)
    c1_0 = 1.0 / a if a > 0 else float(np.max(y / mu))
    c2_0 = max(b * c1_0, 1e-6)
    p, cov = curve_fit(f, mu, y, p0=(c1_0, c2_0), sigma=sigma, absolute_sigma=sigma is not None)
    c1, c2 = (float(v) for v in p)
    res = (y - f(mu, c1, c2)) / (sigma if sigma is not None else 1.0)
    dof = mu.size - 2
    chi2 = float(res @ res / dof) if (sigma is not None and dof > 0) else math.nan
    q = c1 / c2
    grad = np.array([1.0 / c2, -c1 / c2**2]) / (1.0 + q * q)
    return PadeFit(
        C1=c1,
        C1_err=float(math.sqrt(cov[0, 0])),
        C2=c2,
        C2_err=float(math.sqrt(cov[1, 1])),
        cov=cov,
        phi_max=float(math.atan(q)),
        phi_max_err=float(math.sqrt(grad @ cov @ grad)),
        chi2_dof=chi2,
        n=int(mu.size),
    )
