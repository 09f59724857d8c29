"""Constitutive relations Psi(S): the direction of the major principal stress axis, measured
from the z axis, as a function of the scaling variable S = x tan(phi) / z on 0 <= S <= 1.

This module owns the closures that eq. (constit), s_xx = s_zz - 2 cot(2 Psi) s_xz, needs:

* :class:`TanhPsi`        the global fit of eq. (psifit), Psi(1) = (pi - 2 phi)/4 by default;
* :class:`SeriesPsi`      the centre series of eq. (psiex), alpha S - beta S^3 + gamma S^5 - ...;
* :class:`BottomPsi`      the bottom model of section "Consequences of breaking of scaling at the
                          bottom": a quartic with Psi(0) = Psi(1) = 0 and one maximum at S_m
                          (the paper names the degree but not the polynomial; the constraints are
                          stated on the class);
* :class:`PowerBottomPsi` a bottom model that reaches the S_m a quartic cannot (S_m > 0.7887);
* :class:`FittedPsi`      an odd smooth fit through measured (S, Psi) points;
* :class:`CustomPsi`      any user function.

Every closure is a callable ``psi(S)`` (vectorised, radians) with the derivative ``psi.d(S)``,
the slope at the axis ``psi.slope0`` and, where it exists, the Taylor series at the axis
``psi.taylor(n)``. The ODE solver needs no more than these.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import _validate as V

#: The largest S_m a positive, single-humped quartic with Psi(0) = Psi(1) = 0 can have:
#: (3 + sqrt 3)/6, reached when Psi' has a double root at (3 - sqrt 3)/6 (tools/derive_theory.py,
#: section 7).
QUARTIC_SM_MAX = (3.0 + math.sqrt(3.0)) / 6.0


def psi_surface(phi: float) -> float:
    """Psi(1) = (pi - 2 phi)/4 of eq. (psi1): the value that makes the surface marginally stable
    (Y(1) = 1); any other Psi(1) gives Y(1) = 1/|sin(2 Psi(1) + phi)| > 1."""
    return (math.pi - 2.0 * V.phi(phi)) / 4.0


class Psi(ABC):
    """A closure Psi(S) on [0, 1]. Subclasses implement ``__call__`` and ``d``."""

    #: whether Psi is odd in S (then the centre series has s_zz even and s_xz odd)
    odd: bool = True
    #: points of (0, 1) where Psi is not smooth (spline knots); the solver integrates between
    breakpoints: tuple[float, ...] = ()

    @abstractmethod
    def __call__(self, S: ArrayLike) -> np.ndarray:
        """Psi(S) in radians."""

    @abstractmethod
    def d(self, S: ArrayLike) -> np.ndarray:
        """dPsi/dS."""

    @property
    def slope0(self) -> float:
        """Psi'(0), the alpha of eq. (psiex)."""
        return float(self.d(0.0))

    def taylor(self, n: int) -> np.ndarray:
        """Taylor coefficients c_0..c_n of Psi at S = 0 (c_0 = 0)."""
        raise NotImplementedError(f"{type(self).__name__} has no Taylor series at the axis")

    def derivatives(self, S0: float, n: int = 3) -> np.ndarray:
        """[Psi, Psi', ..., Psi^(n)] at the point S0 (default: Richardson differences of ``d``)."""
        out = [float(self(S0)), float(self.d(S0))]
        h = 1e-3
        for k in range(2, n + 1):
            out.append(float(_richardson_derivative(self.d, S0, k - 1, h)))
        return np.array(out)

    def check(self, S: np.ndarray | None = None) -> None:
        """Raise ValueError when Psi or Psi' is not finite on [0, 1]."""
        S = np.linspace(0.0, 1.0, 401) if S is None else S
        with np.errstate(all="ignore"):
            p, dp = np.asarray(self(S), float), np.asarray(self.d(S), float)
        bad = ~(np.isfinite(p) & np.isfinite(dp))
        if np.any(bad):
            s_bad = float(np.asarray(S)[np.argmax(bad)])
            raise ValueError(
                f"psi={self!r} is not finite at S={s_bad:g}: a closure must give finite Psi and "
                "Psi' everywhere on [0, 1]"
            )

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v:.6g}" for k, v in self._repr_args().items())
        return f"{type(self).__name__}({args})"

    def _repr_args(self) -> dict[str, float]:
        return {}


def _richardson_derivative(f: Any, x0: ArrayLike, order: int, h: float) -> np.ndarray:
    """The ``order``-th derivative of f at x0 (order 1 or 2): central differences with one
    Richardson step (error O(h^4)); vectorised over x0."""
    x0 = np.asarray(x0, dtype=float)

    def cd(hh: float) -> np.ndarray:
        if order == 1:
            return (np.asarray(f(x0 + hh)) - np.asarray(f(x0 - hh))) / (2 * hh)
        return (np.asarray(f(x0 + hh)) - 2 * np.asarray(f(x0)) + np.asarray(f(x0 - hh))) / hh**2

    return (4 * cd(h / 2) - cd(h)) / 3


def _tanh_taylor(n: int) -> np.ndarray:
    """Taylor coefficients of tanh(x) to x^n, from y' = 1 - y^2."""
    y = np.zeros(n + 1)
    for k in range(n):
        conv = float(np.dot(y[: k + 1], y[k::-1]))
        y[k + 1] = ((1.0 if k == 0 else 0.0) - conv) / (k + 1)
    return y


class TanhPsi(Psi):
    """Eq. (psifit): Psi(S) = psi1 tanh(beta S)/tanh(beta), psi1 = (pi - 2 phi)/4 by default.

    ``psi1`` other than eq. (psi1) lets one study a surface that is not marginally stable.
    """

    def __init__(self, phi: float, beta: float = 3.0, psi1: float | None = None) -> None:
        self.phi = V.phi(phi)
        self.beta = V.positive("beta", beta)
        self.psi1 = (
            psi_surface(self.phi)
            if psi1 is None
            else V.in_open("psi1", psi1, 0.0, math.pi / 2, "(0, pi/2)")
        )
        self._amp = self.psi1 / math.tanh(self.beta)

    def __call__(self, S: ArrayLike) -> np.ndarray:
        return self._amp * np.tanh(self.beta * np.asarray(S, dtype=float))

    def d(self, S: ArrayLike) -> np.ndarray:
        return self._amp * self.beta / np.cosh(self.beta * np.asarray(S, dtype=float)) ** 2

    @property
    def slope0(self) -> float:
        return self._amp * self.beta

    def taylor(self, n: int) -> np.ndarray:
        """Converges for S < pi/(2 beta)."""
        return self._amp * _tanh_taylor(n) * self.beta ** np.arange(n + 1)

    def derivatives(self, S0: float, n: int = 3) -> np.ndarray:
        y = math.tanh(self.beta * S0)
        sech2 = 1.0 - y * y
        d = [y, sech2, -2.0 * y * sech2, sech2 * (6.0 * y * y - 2.0)]  # tanh and 3 derivatives
        return np.array([self._amp * d[k] * self.beta**k for k in range(min(n, 3) + 1)])

    def _repr_args(self) -> dict[str, float]:
        return {"phi": self.phi, "beta": self.beta, "psi1": self.psi1}


class SeriesPsi(Psi):
    """Eq. (psiex): Psi(S) = alpha S - beta S^3 + gamma S^5 - delta S^7 (signs as in the paper).

    Meant for the centre: the paper's fit (alpha, beta, gamma) = (1.64052, 2.77268, 3.872) gives
    Psi(1) = 2.74 rad, so it is not a closure for the whole pile.
    """

    def __init__(self, alpha: float, beta: float, gamma: float = 0.0, delta: float = 0.0) -> None:
        self.alpha = V.number("alpha", alpha)
        if self.alpha == 0.0:
            raise ValueError("alpha=0 is out of range: the axis slope Psi'(0) must be nonzero")
        self.beta = V.number("beta", beta)
        self.gamma = V.number("gamma", gamma)
        self.delta = V.number("delta", delta)
        c = np.zeros(8)
        c[1], c[3], c[5], c[7] = self.alpha, -self.beta, self.gamma, -self.delta
        self._poly = np.polynomial.Polynomial(c)
        self._dpoly = self._poly.deriv()

    def __call__(self, S: ArrayLike) -> np.ndarray:
        return self._poly(np.asarray(S, dtype=float))

    def d(self, S: ArrayLike) -> np.ndarray:
        return self._dpoly(np.asarray(S, dtype=float))

    @property
    def slope0(self) -> float:
        return self.alpha

    def taylor(self, n: int) -> np.ndarray:
        out = np.zeros(n + 1)
        m = min(n, 7) + 1
        out[:m] = self._poly.coef[:m]
        return out

    def derivatives(self, S0: float, n: int = 3) -> np.ndarray:
        return np.array([float(self._poly.deriv(k)(S0)) for k in range(n + 1)])

    def _repr_args(self) -> dict[str, float]:
        return {"alpha": self.alpha, "beta": self.beta, "gamma": self.gamma, "delta": self.delta}


class _PolyPsi(Psi):
    """A closure given by a polynomial in S (coefficients from S^0 up)."""

    def _set_poly(self, coef: np.ndarray) -> None:
        self._poly = np.polynomial.Polynomial(coef)
        self._dpoly = self._poly.deriv()

    def __call__(self, S: ArrayLike) -> np.ndarray:
        return self._poly(np.asarray(S, dtype=float))

    def d(self, S: ArrayLike) -> np.ndarray:
        return self._dpoly(np.asarray(S, dtype=float))

    @property
    def coef(self) -> np.ndarray:
        """Polynomial coefficients, S^0 first."""
        return self._poly.coef.copy()

    def taylor(self, n: int) -> np.ndarray:
        out = np.zeros(n + 1)
        m = min(n + 1, self._poly.coef.size)
        out[:m] = self._poly.coef[:m]
        return out

    def derivatives(self, S0: float, n: int = 3) -> np.ndarray:
        return np.array([float(self._poly.deriv(k)(S0)) for k in range(n + 1)])


def _quartic(S_m: float, psi_max: float, slope0: float) -> np.ndarray:
    """Coefficients of Psi = slope0 S + e2 S^2 + e3 S^3 + e4 S^4 with Psi(1) = 0,
    Psi(S_m) = psi_max, Psi'(S_m) = 0."""
    A = np.array([[1.0, 1.0, 1.0], [S_m**2, S_m**3, S_m**4], [2 * S_m, 3 * S_m**2, 4 * S_m**3]])
    b = np.array([-slope0, psi_max - slope0 * S_m, -slope0])
    e2, e3, e4 = np.linalg.solve(A, b)
    return np.array([0.0, slope0, e2, e3, e4])


def _quartic_q(S_m: float, coef: np.ndarray) -> np.ndarray:
    """Psi' = (S - S_m) Q(S): coefficients of Q (S^0 first)."""
    _, a1, e2, e3, e4 = coef
    q2 = 4 * e4
    q1 = 3 * e3 + S_m * q2
    q0 = 2 * e2 + S_m * q1
    return np.array([q0, q1, q2])


class BottomPsi(_PolyPsi):
    """The bottom model: a quartic Psi(S) = a1 S + a2 S^2 + a3 S^3 + a4 S^4 fixed by five
    linear constraints

        Psi(0) = 0,  Psi(1) = 0,  Psi(S_m) = psi_max,  Psi'(S_m) = 0,  Psi'(0) = slope0,

    with psi_max = (pi - 2 phi)/4 (the scaling value of eq. psi1) and, by default, slope0 in
    the middle of the admissible interval cut at 1/tan(phi) (alpha t < 1, so that the solution
    reaches the axis; without that cut det A vanishes inside). It is admissible (Psi > 0 on
    (0, 1) with its only stationary point, a maximum, at S_m) when Psi' = (S - S_m) Q(S) with
    Q < 0 on [0, 1]; for each S_m that is an open interval of slope0 (``slope0_range``), and
    the interval is empty for S_m >= (3 + sqrt 3)/6 = 0.7887: a quartic cannot put its maximum
    nearer the edge. Use :class:`PowerBottomPsi` for S_m from eq. (finsm) at N ~ 1000 (0.87).

    Psi''(0) = 2 a2 is the free shape the dip depends on: the base pressure has the slope
    p'(0+) = -a2 (1 - s_zz(0)) / (t alpha^2) at the axis (a cusp unless a2 = 0), so a2 < 0,
    i.e. slope0 > ``slope0_flat(S_m, psi_max)``, makes a central dip.
    """

    odd = False

    def __init__(
        self,
        phi: float,
        S_m: float,
        slope0: float | None = None,
        psi_max: float | None = None,
    ) -> None:
        self.phi = V.phi(phi)
        self.S_m = V.in_open(
            "S_m", S_m, 0.0, QUARTIC_SM_MAX, f"(0, (3 + sqrt 3)/6 = {QUARTIC_SM_MAX:.6f})"
        )
        self.psi_max = psi_surface(self.phi) if psi_max is None else V.positive("psi_max", psi_max)
        lo, hi = self.slope0_range(self.S_m, self.psi_max)
        if slope0 is None:  # the middle of the admissible slopes that keep alpha t < 1
            top = min(hi, 1.0 / math.tan(self.phi))
            a = 0.5 * (lo + (top if top > lo else hi))
        else:
            a = V.positive("slope0", slope0)
        if not lo < a < hi:
            raise ValueError(
                f"slope0={a!r} is out of range for S_m={self.S_m:g}, psi_max={self.psi_max:g}: "
                f"allowed range is ({lo:.6g}, {hi:.6g}) (Psi must stay positive with one maximum)"
            )
        self._set_poly(_quartic(self.S_m, self.psi_max, a))

    @staticmethod
    def slope0_range(S_m: float, psi_max: float = 1.0) -> tuple[float, float]:
        """The open interval of Psi'(0) for which the quartic is admissible (empty: (nan, nan))."""
        S_m = V.in_open("S_m", S_m, 0.0, 1.0)
        psi_max = V.positive("psi_max", psi_max)
        # Q(S; a) is affine in a: Q = Q0 + a Q1; require Q < 0 on [0, 1]
        q0 = _quartic_q(S_m, _quartic(S_m, psi_max, 0.0))
        q1 = _quartic_q(S_m, _quartic(S_m, psi_max, 1.0)) - q0
        grid = np.linspace(0.0, 1.0, 20001)
        Q0 = np.polynomial.polynomial.polyval(grid, q0)
        Q1 = np.polynomial.polynomial.polyval(grid, q1)
        lo, hi = 0.0, math.inf
        pos, neg = Q1 > 0, Q1 < 0
        if np.any(pos):
            hi = min(hi, float(np.min(-Q0[pos] / Q1[pos])))
        if np.any(neg):
            lo = max(lo, float(np.max(-Q0[neg] / Q1[neg])))
        if np.any((Q1 == 0) & (Q0 >= 0)) or not lo < hi:
            return (math.nan, math.nan)
        return (lo, hi)

    @staticmethod
    def slope0_flat(S_m: float, psi_max: float = 1.0) -> float:
        """The slope0 at which a2 = Psi''(0)/2 vanishes (a2 is affine in slope0, decreasing)."""
        S_m = V.in_open("S_m", S_m, 0.0, 1.0)
        psi_max = V.positive("psi_max", psi_max)
        e0 = _quartic(S_m, psi_max, 0.0)[2]
        e1 = _quartic(S_m, psi_max, 1.0)[2] - e0
        return -e0 / e1

    @property
    def a2(self) -> float:
        """The S^2 coefficient, Psi''(0)/2."""
        return float(self._poly.coef[2])

    def _repr_args(self) -> dict[str, float]:
        return {"phi": self.phi, "S_m": self.S_m, "slope0": self.slope0, "psi_max": self.psi_max}


def _power(S0: float, p: float) -> float:
    """S0**p, with its limit at S0 = 0 for a negative p (the derivative diverges at the axis
    for nu < 2, i.e. S_m < 3^(-1/2)) instead of a ZeroDivisionError."""
    if S0 == 0.0 and p < 0:
        return math.inf
    return S0**p


class PowerBottomPsi(Psi):
    """A bottom model for any S_m in (1/e, 1): Psi(S) = c S (1 - S^nu), with nu fixed by the
    maximum at S_m, (1 + nu)^(-1/nu) = S_m, and c by Psi(S_m) = psi_max (default (pi-2 phi)/4).

    Psi(0) = Psi(1) = 0, Psi'(0) = c, Psi''(0) = 0 (no cusp in the base pressure at the axis).
    Not analytic at the axis unless nu is an integer (no Taylor series).
    """

    odd = False

    def __init__(self, phi: float, S_m: float, psi_max: float | None = None) -> None:
        from scipy.optimize import brentq

        self.phi = V.phi(phi)
        self.S_m = V.in_open("S_m", S_m, math.exp(-1.0), 1.0, "(1/e, 1)")
        self.psi_max = psi_surface(self.phi) if psi_max is None else V.positive("psi_max", psi_max)
        target = math.log(self.S_m)
        self.nu = brentq(lambda nu: -math.log1p(nu) / nu - target, 1e-9, 1e9, xtol=1e-14)
        self.c = self.psi_max * (1 + self.nu) / (self.nu * self.S_m)

    def __call__(self, S: ArrayLike) -> np.ndarray:
        S = np.asarray(S, dtype=float)
        return self.c * S * (1.0 - S**self.nu)

    def d(self, S: ArrayLike) -> np.ndarray:
        S = np.asarray(S, dtype=float)
        return self.c * (1.0 - (1.0 + self.nu) * S**self.nu)

    def derivatives(self, S0: float, n: int = 3) -> np.ndarray:
        c, nu = self.c, self.nu
        out = [float(self(S0)), float(self.d(S0))]
        if n >= 2:
            out.append(-c * (1 + nu) * nu * _power(S0, nu - 1))
        if n >= 3:
            out.append(-c * (1 + nu) * nu * (nu - 1) * _power(S0, nu - 2))
        return np.array(out[: n + 1])

    def _repr_args(self) -> dict[str, float]:
        return {"phi": self.phi, "S_m": self.S_m, "psi_max": self.psi_max, "nu": self.nu}


class FittedPsi(Psi):
    """An odd smooth fit through measured points (S_i, Psi_i), for the analysis module.

    ``method="poly"``: weighted least squares in the odd powers S, S^3, ..., S^degree;
    ``method="spline"``: an odd weighted least-squares quintic spline with ``knots`` equally
    spaced interior knots on (0, 1) (the data mirrored to -S, knots symmetric, the odd part of
    the coefficients kept; the solver integrates between the knots).

    ``weights`` multiply the residuals (use 1/sigma), as in :func:`numpy.polyfit`. Points with
    S < 0 are folded by oddness. Psi(0) = 0 exactly; Psi(1) is whatever the data say (compare
    it with eq. psi1: ``Y2_surface`` of the solution tells what it implies). For
    ``method="poly"``, ``powers`` and ``cov`` are the fitted odd powers and the covariance of
    their coefficients (scaled by the residual variance).
    """

    def __init__(
        self,
        S: ArrayLike,
        psi: ArrayLike,
        weights: ArrayLike | None = None,
        *,
        method: str = "poly",
        degree: int = 7,
        knots: int = 6,
    ) -> None:
        S = V.finite_array("S", S, min_len=2)
        psi = V.finite_array("psi", psi, min_len=2)
        if S.shape != psi.shape:
            raise ValueError(f"S and psi must have the same length, got {S.size} and {psi.size}")
        w = np.ones_like(S) if weights is None else V.finite_array("weights", weights)
        if w.shape != S.shape or np.any(w < 0) or not np.any(w > 0):
            raise ValueError("weights must be >= 0, not all zero, one per point")
        sign = np.where(S < 0, -1.0, 1.0)
        S, psi = np.abs(S), psi * sign
        self.method = method
        if method == "poly":
            deg = int(V.at_least("degree", degree, 1))
            if deg % 2 == 0:
                raise ValueError(f"degree={degree!r} is invalid: the fit is odd, use an odd degree")
            powers = np.arange(1, deg + 1, 2)
            if powers.size > np.count_nonzero(w > 0):
                raise ValueError(
                    f"degree={degree!r} needs at least {powers.size} weighted points, got "
                    f"{np.count_nonzero(w > 0)}"
                )
            X = S[:, None] ** powers[None, :]
            coef_odd, *_ = np.linalg.lstsq(X * w[:, None], psi * w, rcond=None)
            c = np.zeros(deg + 1)
            c[powers] = coef_odd
            self._poly = np.polynomial.Polynomial(c)
            self._dpoly = self._poly.deriv()
            resid = (psi - self._poly(S)) * w
            dof = max(np.count_nonzero(w > 0) - powers.size, 1)
            s2 = float(resid @ resid) / dof
            Xw = X * w[:, None]
            self.cov = s2 * np.linalg.pinv(Xw.T @ Xw)  # of the odd coefficients
            self.powers = powers
        elif method == "spline":
            from scipy.interpolate import BSpline, make_lsq_spline

            nk = int(V.at_least("knots", knots, 0))
            x = np.concatenate([-S[::-1], S])
            y = np.concatenate([-psi[::-1], psi])
            ww = np.concatenate([w[::-1], w])
            order = np.argsort(x, kind="stable")
            x, y, ww = x[order], y[order], ww[order]
            edge = max(1.0, float(np.max(S))) * (1 + 1e-12)
            inner = np.linspace(0.0, 1.0, nk + 2)[1:-1]
            k = 5
            tk = np.concatenate([[-edge] * (k + 1), -inner[::-1], [0.0], inner, [edge] * (k + 1)])
            try:
                spl = make_lsq_spline(x, y, tk, k=k, w=ww)
            except (ValueError, np.linalg.LinAlgError) as exc:
                raise ValueError(
                    f"knots={knots!r}: the spline cannot be fitted to these points ({exc}); "
                    "use fewer knots or more points"
                ) from None
            c = 0.5 * (spl.c - spl.c[::-1])  # symmetric knots: f(-S) has reversed coefficients
            self._spl = BSpline(tk, c, k)
            self._dspl = self._spl.derivative()
            self.breakpoints = tuple(float(b) for b in inner)
            # on the first knot interval the spline is an odd quintic: evaluate it there in
            # Horner form, so that Psi(S)/S keeps full relative accuracy as S -> 0
            self._s0 = float(inner[0]) if nk else edge
            a = [float(self._spl.derivative(j)(0.0)) / math.factorial(j) for j in (1, 3, 5)]
            self._near = np.polynomial.Polynomial([0.0, a[0], 0.0, a[1], 0.0, a[2]])
            self._dnear = self._near.deriv()
        else:
            raise ValueError(f"method={method!r} is invalid: allowed values are 'poly', 'spline'")
        self.S_data, self.psi_data, self.w_data = S, psi, w
        self.check()

    def __call__(self, S: ArrayLike) -> np.ndarray:
        S = np.asarray(S, dtype=float)
        if self.method == "poly":
            return self._poly(S)
        return np.where(np.abs(S) < self._s0, self._near(S), self._spl(S))

    def d(self, S: ArrayLike) -> np.ndarray:
        S = np.asarray(S, dtype=float)
        if self.method == "poly":
            return self._dpoly(S)
        return np.where(np.abs(S) < self._s0, self._dnear(S), self._dspl(S))

    def taylor(self, n: int) -> np.ndarray:
        out = np.zeros(n + 1)
        if self.method == "poly":
            m = min(n + 1, self._poly.coef.size)
            out[:m] = self._poly.coef[:m]
        else:  # a quintic on the first knot interval: its Taylor series there is exact
            m = min(n + 1, 6)
            out[:m] = self._near.coef[:m]
        return out

    def derivatives(self, S0: float, n: int = 3) -> np.ndarray:
        if self.method == "poly":
            return np.array([float(self._poly.deriv(k)(S0)) for k in range(n + 1)])
        return np.array(
            [float(self._spl.derivative(j)(S0)) if j else float(self(S0)) for j in range(n + 1)]
        )

    @property
    def residual_rms(self) -> float:
        r = (self.psi_data - self(self.S_data)) * self.w_data
        return float(np.sqrt(np.mean(r * r)))

    def _repr_args(self) -> dict[str, float]:
        return {"points": float(self.S_data.size), "slope0": self.slope0}


class CustomPsi(Psi):
    """Any closure: ``func(S)`` (vectorised) and optionally its derivative ``dfunc(S)``
    (Richardson differences otherwise). ``odd`` says whether ``func`` is odd in S."""

    def __init__(
        self,
        func: Any,
        dfunc: Any | None = None,
        *,
        odd: bool = True,
        name: str = "custom",
        check: bool = True,
    ) -> None:
        if not callable(func) or (dfunc is not None and not callable(dfunc)):
            raise ValueError("func and dfunc must be callables of S")
        self._f, self._df, self.odd, self.name = func, dfunc, odd, name
        if check:  # the solver checks again before it integrates
            self.check()

    def __call__(self, S: ArrayLike) -> np.ndarray:
        return np.asarray(self._f(np.asarray(S, dtype=float)), dtype=float)

    def d(self, S: ArrayLike) -> np.ndarray:
        S = np.asarray(S, dtype=float)
        if self._df is not None:
            return np.asarray(self._df(S), dtype=float)
        return _richardson_derivative(self, S, 1, 1e-4)

    def __repr__(self) -> str:
        return f"CustomPsi({self.name})"
