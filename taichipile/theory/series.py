"""The series at the centre of the pile (eqs. psiex, st, st1, st2, st3, st0, crit, sing).

This module owns

* :func:`series_coefficients`: the coefficients of s_xz to S^7, s_zz to S^6 and s_xx to S^8
  for Psi = alpha S - beta S^3 + gamma S^5 - delta S^7, from the closed forms derived with
  sympy in tools/derive_theory.py (generated into ``_closed_forms.py``);
* :func:`series_recursion`: the same coefficients to any order for any odd or non-odd Taylor
  series of Psi, by the order-by-order linear recursion (an independent route);
* :class:`CentreSeries`: the analytic (series) solution for a closure and M = 1 - s_zz(0),
  with an estimate of its radius of convergence, and its comparison with the ODE solution;
* :func:`alpha_c` (eq. crit), :func:`alpha_sing` (eq. sing) and the whole ladder of
  resonances :func:`resonant_alphas`.

Why the series stops. The homogeneous system has, at S = 0, a regular solution and a second
one s_zz ~ S^m2, m2 = (1 + alpha t)/(1 - alpha t). The solution from the surface contains the
second one with some amplitude c2, so it is analytic only up to order m2: the series (which
is the analytic part alone) matches it through the even orders n < m2 and then the S^m2 term
takes over. The denominators of the series are (n + 1) alpha t - (n - 1), which vanish exactly
when m2 = n: alpha_sing = 1/(3t) is the first of the resonances alpha_n = (n-1)/((n+1) t),
n = 2, 4, 6, ..., which accumulate at alpha t = 1 (det A(0) = 0). At a resonance the series
coefficient does not exist but the solution does (it acquires S^n ln S): a resonance is not a
singularity of the stresses.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import _validate as V
from ._closed_forms import closed_forms
from .closures import Psi

#: |(n + 1) alpha t - (n - 1)| below this is a vanishing denominator (a resonance)
RESONANCE_TOL = 1e-12

_ORDER = {
    "s_zz": (0, 2, 4, 6),
    "s_xz": (1, 3, 5, 7),
    "s_xx": (0, 2, 4, 6, 8),
}


def _t(t: Any) -> float:
    return V.in_open("t", t, 0.0, 1.0, "(0, 1) (t = tan(phi), 0 < phi < pi/4)")


def alpha_c(beta: float) -> float:
    """Eq. (crit): alpha_c = (3 beta / 4)^(1/3), where s_zz2 changes sign (beta > 0)."""
    beta = V.positive("beta", beta)
    return (0.75 * beta) ** (1.0 / 3.0)


def alpha_sing(t: float) -> float:
    """Eq. (sing): alpha_sing = 1/(3 t), t = tan(phi): the first resonance (s_zz2 diverges)."""
    return 1.0 / (3.0 * _t(t))


def resonant_alphas(t: float, n_max: int = 8) -> dict[int, float]:
    """alpha_n = (n - 1)/((n + 1) t) for even n <= n_max: the coefficient of S^n in s_zz has
    the denominator (n + 1) alpha t - (n - 1) (m2 = n there)."""
    t = _t(t)
    n_max = int(V.at_least("n_max", n_max, 2))
    return {n: (n - 1) / ((n + 1) * t) for n in range(2, n_max + 1, 2)}


def second_exponent(t: float, alpha: float) -> float:
    """m2 = (1 + alpha t)/(1 - alpha t) (inf at alpha t = 1)."""
    at = _t(t) * V.number("alpha", alpha)
    return math.inf if at == 1 else (1 + at) / (1 - at)


class SeriesCoefficients(dict):
    """A dict name -> coefficient ('s_zz0', 's_xz1', ..., 's_xx8'); a coefficient that does not
    exist (a vanishing denominator: a resonance) is None. Attributes:

    ``m2``           the second local exponent (1 + alpha t)/(1 - alpha t);
    ``resonances``   the orders n whose denominator vanishes;
    ``denominators`` {n: (n + 1) alpha t - (n - 1)} for n = 2, 4, 6;
    ``matches_solution_through``  the highest even order n < m2: the series describes the
                     solution from the surface only through this order of s_zz (through
                     n + 1 in s_xz and n + 2 in s_xx), whatever its coefficients beyond;
    ``note``         a sentence saying the above.
    """

    m2: float
    resonances: list[int]
    denominators: dict[int, float]
    matches_solution_through: int
    note: str


def series_coefficients(
    t: float,
    alpha: float,
    beta: float,
    gamma: float = 0.0,
    *,
    delta: float = 0.0,
    M: float = 1.0,
) -> SeriesCoefficients:
    """The centre coefficients of eq. (st) for Psi = alpha S - beta S^3 + gamma S^5 - delta S^7,
    t = tan(phi) and M = 1 - s_zz(0) (every coefficient but the 1 in s_zz0 and s_xx0 is
    proportional to M; M must come from a global solution, e.g. ``sol.M``).

    The paper's eq. (st0) truncates Psi at gamma; delta matters from s_zz6 / s_xz7 / s_xx8 on.
    """
    t = _t(t)
    alpha = V.number("alpha", alpha)
    if alpha == 0:
        raise ValueError("alpha=0 is out of range: the axis slope Psi'(0) must be nonzero")
    beta, gamma = V.number("beta", beta), V.number("gamma", gamma)
    delta, M = V.number("delta", delta), V.number("M", M)
    dens = {n: (n + 1) * alpha * t - (n - 1) for n in (2, 4, 6)}
    resonant = [n for n, d in dens.items() if abs(d) < RESONANCE_TOL]
    with np.errstate(all="ignore"):
        f = closed_forms(
            np.float64(t),
            np.float64(alpha),
            np.float64(beta),
            np.float64(gamma),
            np.float64(delta),
            np.float64(M),
        )
    out = SeriesCoefficients()
    first_bad = min(resonant) if resonant else math.inf
    for name, orders in _ORDER.items():
        shift = {"s_zz": 0, "s_xz": 1, "s_xx": 2}[name]
        for k in orders:
            zz_order = k - shift  # the s_zz order this coefficient follows from
            val = float(f[f"{name}{k}"])
            out[f"{name}{k}"] = None if zz_order >= first_bad else val
    m2 = second_exponent(t, alpha)
    out.m2 = m2
    out.resonances = resonant
    out.denominators = dens
    through = 0
    for n in range(0, 40, 2):
        if n < m2:
            through = n
    out.matches_solution_through = through if m2 > 0 else -1
    out.note = (
        f"m2 = {m2:.6g}: the solution from the surface contains S^m2, so the series describes "
        f"it through S^{through} in s_zz"
        + (f"; resonant (no coefficient) at n = {resonant}" if resonant else "")
    )
    return out


# ------------------------------------------------------------------------------------------------
# the recursion (any order, any Taylor series of Psi)
# ------------------------------------------------------------------------------------------------
def _sin_cos_series(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Taylor coefficients of sin(u), cos(u) for a series u with u[0] = 0."""
    n = u.size
    s, c = np.zeros(n), np.zeros(n)
    c[0] = 1.0
    ju = np.arange(n) * u
    for k in range(1, n):
        s[k] = np.dot(ju[1 : k + 1], c[k - 1 :: -1][:k]) / k
        c[k] = -np.dot(ju[1 : k + 1], s[k - 1 :: -1][:k]) / k
    return s, c


def _divide(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Series a/b, b[0] != 0."""
    n = a.size
    q = np.zeros(n)
    for k in range(n):
        q[k] = (a[k] - np.dot(q[:k], b[k:0:-1])) / b[0]
    return q


def cot_laurent(psi_taylor: ArrayLike, n: int) -> np.ndarray:
    """q_0..q_n with 2 cot(2 Psi(S)) = sum_j q_j S^(j-1), from Psi's Taylor coefficients."""
    p = np.zeros(n + 2)
    pt = np.asarray(psi_taylor, dtype=float)
    m = min(pt.size, n + 2)
    p[:m] = pt[:m]
    s, c = _sin_cos_series(2.0 * p)
    sigma = s[1:]  # sin(2 Psi) = S sigma(S)
    return _divide(2.0 * c[: n + 1], sigma[: n + 1])


def series_recursion(
    t: float, psi_taylor: ArrayLike, order: int, M: float = 1.0
) -> dict[str, np.ndarray | list[int]]:
    """Coefficients a_k (s_xz), b_k (s_zz), c_k (s_xx), k = 0..order, of the analytic solution
    at the axis, from

        eq. (final b), order k:  t (k+1) a_{k+1} + (1 - k) b_k = delta_k0
        eq. (final a), order k:  t (k+1) c_{k+1} + (1 - k) a_k = 0
        eq. (constit), order k:  b_k - c_k = sum_j q_j a_{k+1-j},   2 cot 2Psi = sum q_j S^(j-1)

    with b_0 = 1 - M. Where (k+1) alpha t = k - 1 the order-k coefficient does not exist
    (``resonant`` lists such k; the coefficients from there on are NaN)."""
    t = _t(t)
    order = int(V.at_least("order", order, 1))
    pt = np.asarray(psi_taylor, dtype=float)
    if pt.size < 2 or pt[1] == 0 or not np.all(np.isfinite(pt)):
        raise ValueError("psi_taylor must be finite with a nonzero S^1 coefficient")
    alpha = pt[1]
    q = cot_laurent(pt, order + 1)
    a = np.zeros(order + 2)
    b = np.zeros(order + 1)
    c = np.zeros(order + 2)
    b[0] = 1.0 - M
    a[1] = M / t
    c[0] = b[0] - q[0] * a[1]
    resonant: list[int] = []
    for k in range(1, order + 1):
        c[k] = (k - 2) * a[k - 1] / (t * k)
        rest = c[k] + sum(q[j] * a[k + 1 - j] for j in range(1, k + 1))
        den = 1.0 - q[0] * (k - 1) / (t * (k + 1))
        if abs(den) * abs(alpha) * t * (k + 1) < RESONANCE_TOL:
            resonant.append(k)
            b[k:] = np.nan
            a[k + 1 :] = np.nan
            c[k + 1 :] = np.nan
            break
        b[k] = rest / den
        a[k + 1] = (k - 1) * b[k] / (t * (k + 1))
    return {"s_xz": a[: order + 1], "s_zz": b, "s_xx": c[: order + 1], "resonant": resonant}


class CentreSeries:
    """The analytic solution at the axis for a closure with a Taylor series, t = tan(phi) and
    M = 1 - s_zz(0) (take it from :func:`solve_from_surface`: ``sol.M``).

    ``radius`` estimates the radius of convergence from the coefficients (root test on orders
    order/2..order); :meth:`at` returns NaN beyond it (the series diverges there)."""

    def __init__(self, phi: float, psi: Psi, M: float, order: int = 40) -> None:
        self.phi = V.phi(phi)
        self.t = math.tan(self.phi)
        self.psi = psi
        self.M = V.number("M", M)
        self.order = int(V.at_least("order", order, 4))
        self.coef = series_recursion(self.t, psi.taylor(self.order + 1), self.order, self.M)
        self.m2 = second_exponent(self.t, psi.slope0)
        b = np.abs(self.coef["s_zz"][1:])
        k = np.arange(1, self.order + 1)
        use = (k >= self.order // 2) & np.isfinite(b) & (b > 0)
        if np.any(use):
            root = np.max(b[use] ** (1.0 / k[use]))
            self.radius = math.inf if root == 0 else float(1.0 / root)
        else:
            self.radius = math.nan

    def at(self, S: ArrayLike, order: int | None = None) -> tuple[np.ndarray, ...]:
        """(s_xx, s_xz, s_zz) summed through S^order (default all); NaN where S >= radius."""
        S = np.atleast_1d(np.asarray(S, dtype=float))
        n = self.order if order is None else int(order)
        P = np.polynomial.polynomial
        out = []
        for name in ("s_xx", "s_xz", "s_zz"):
            val = P.polyval(S, self.coef[name][: n + 1])
            out.append(np.where(S < self.radius, val, np.nan))
        return tuple(out)

    def compare(self, sol: Any, S: ArrayLike, orders: tuple[int, ...] = (0, 2, 4, 6)) -> dict:
        """|s_zz^ODE - s_zz^series(n)| on S for each truncation order n, and the log-log slope
        of each over S: it is n + 2 while n + 2 < m2 and m2 beyond (the second solution)."""
        S = np.asarray(S, dtype=float)
        ode = np.asarray(sol.at(S)[2])
        out: dict[str, Any] = {"S": S, "m2": self.m2, "diff": {}, "slope": {}}
        for n in orders:
            d = np.abs(ode - self.at(S, order=n)[2])
            out["diff"][n] = d
            ok = d > 0
            out["slope"][n] = float(np.polyfit(np.log(S[ok]), np.log(d[ok]), 1)[0])
        full = np.abs(ode - self.at(S)[2])
        out["diff"]["all"] = full
        ok = full > 0
        out["slope"]["all"] = float(np.polyfit(np.log(S[ok]), np.log(full[ok]), 1)[0])
        return out
