"""The scaled equilibrium equations (eqs. final, constit) closed by a Psi(S), solved inward
from the free surface S = 1 to the axis S = 0.

This module owns

* the coefficient matrices A, D of eq. (odemat) and B = A^-1 D of eq. (ode2), det A;
* the singular points on the path: det A = 0, sin(2 Psi) = 0 (:func:`singular_points`);
* the inward integration (:func:`solve_from_surface` -> :class:`ScalingSolution`): s_ij(S),
  their derivatives, Y^2(S) of eq. (stability2), the intervals where Y^2 > 1, exact moments;
* the global form of eqs. (hom, ss, M, M22) done right: the propagator (ordered exponential)
  of the homogeneous system (:func:`propagator`), and the paper's naive exponential of the
  integral of B for comparison (:func:`naive_exponential`);
* the linear surface solution (:func:`surface_slopes`) and Y at the surface
  (:func:`Y2_surface`).

Formulation at the axis. The coefficients of eq. (ode1) blow up at S = 0 (B ~ 1/S and 1/S^2).
With sigma = ln S and y = (w, v) = (s_xz / S, s_zz) the system becomes

    dw/dsigma = -(h w + t r) / det A,     dv/dsigma = -(t h w + e r) / det A,
    r = 1 - v - t w,  e = S (2 t cot 2Psi + S),  h = e - S^2 D11,  det A = e - t^2,

whose coefficients are bounded and smooth down to S = 0 (e -> t/alpha, h -> 0, alpha = Psi'(0)).
Its matrix at the axis has eigenvalues 0 and m2 = (1 + alpha t)/(1 - alpha t): the solution
tends to its axis value like S^min(2, m2), so integrating to S = 10^(-16/min(2, m2)) gives the
axis values to rounding. Nothing is extrapolated and nothing is divided by a small S.

Everything is in the paper's units: s_ij = sigma_ij lambda^2 / (m g z), z down from the apex,
stress positive in compression, t = tan(phi).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from . import _validate as V
from ._closed_forms import edge_forms
from .closures import Psi

#: |Psi(1)| below this is an edge with Psi(1) = 0 (the bottom model), handled by the edge series
EDGE_ZERO = 1e-12
#: moments int_0^1 S^k s_ij dS computed alongside the solution, k = 0..N_MOMENTS-1
N_MOMENTS = 3
RTOL, ATOL = 1e-13, 1e-16


# ------------------------------------------------------------------------------------------------
# coefficients
# ------------------------------------------------------------------------------------------------
def _check_psi(psi: Psi) -> None:
    if not isinstance(psi, Psi):
        raise ValueError(f"psi={psi!r} is invalid: expected a closure from taichipile.theory")
    psi.check()


def _parts(t: float, psi: Psi, S: np.ndarray) -> dict[str, np.ndarray]:
    """e = S (2 t cot 2Psi + S), h = e - S^2 D11, det A = e - t^2 and S cot 2Psi, stable at
    S = 0 (limits) and wherever S cot 2Psi is bounded."""
    S = np.asarray(S, dtype=float)
    P = np.asarray(psi(S), dtype=float)
    dP = np.asarray(psi.d(S), dtype=float)
    a0 = psi.slope0
    with np.errstate(divide="ignore", invalid="ignore"):
        s2 = np.sin(2 * P)
        scot = np.where(S == 0, 0.5 / a0, S * np.cos(2 * P) / s2)
        s_over_sin2 = np.where(S == 0, 0.25 / a0**2, (S / s2) ** 2)
    e = 2 * t * scot + S * S
    h = 2 * t * scot - 4 * t * dP * s_over_sin2
    return {"S": S, "psi": P, "dpsi": dP, "scot": scot, "e": e, "h": h, "detA": e - t * t}


def _parts_scalar(t: float, psi: Psi, S: float) -> tuple[float, float, float]:
    """(e, h, det A) at one S > 0, as :func:`_parts` (the ODE right-hand side's fast path)."""
    P = float(psi(S))
    dP = float(psi.d(S))
    s2 = math.sin(2 * P)
    if s2 == 0.0:  # Psi(S) underflowed (S ~ 1e-300, a huge N at a tiny phi): the S -> 0
        # limits of _parts, Psi ~ slope0 S
        scot, s_over_sin2 = 0.5 / psi.slope0, 0.25 / psi.slope0**2
    else:
        scot, s_over_sin2 = S * math.cos(2 * P) / s2, (S / s2) ** 2
    e = 2 * t * scot + S * S
    h = 2 * t * scot - 4 * t * dP * s_over_sin2
    return e, h, e - t * t


def matrices(phi: float, psi: Psi, S: float) -> dict[str, np.ndarray]:
    """A, D of eq. (odemat) and B = A^-1 D of eq. (ode2) at one S in (0, 1]."""
    phi = V.phi(phi)
    S = float(V.s_values("S", S))
    if S == 0:
        raise ValueError("S=0 is out of range for A, D, B (they diverge there): use (0, 1]")
    t = math.tan(phi)
    p = float(psi(S))
    c = 1.0 / math.tan(2 * p)
    d11 = 1.0 + 4.0 * t * float(psi.d(S)) / math.sin(2 * p) ** 2
    A = np.array([[-(2 * t * c + S), t], [t, -S]])
    D = np.array([[d11, 0.0], [0.0, 1.0]])
    return {"A": A, "D": D, "B": np.linalg.solve(A, D), "detA": float(np.linalg.det(A))}


def det_A(phi: float, psi: Psi, S: ArrayLike) -> np.ndarray:
    """det A(S) = S (2 t cot 2Psi + S) - t^2 (eq. ode2), with its limit t/alpha - t^2 at S = 0."""
    t = math.tan(V.phi(phi))
    return _parts(t, psi, V.s_values("S", S))["detA"]


def B_matrix(phi: float, psi: Psi, S: ArrayLike) -> np.ndarray:
    """B(S) = A^-1 D in the paper's variables (s_xz, s_zz), shape S.shape + (2, 2); S > 0."""
    t = math.tan(V.phi(phi))
    q = _parts(t, psi, np.atleast_1d(V.s_values("S", S)))
    S_, e, h, det = q["S"], q["e"], q["h"], q["detA"]
    B = np.empty(S_.shape + (2, 2))
    B[..., 0, 0] = -(e - h) / S_ / det
    B[..., 0, 1] = -t / det
    B[..., 1, 0] = -t * (e - h) / S_**2 / det
    B[..., 1, 1] = -e / S_ / det
    return B.reshape(np.shape(S) + (2, 2))


def _C_matrix(t: float, psi: Psi, S: np.ndarray) -> np.ndarray:
    """d y_h / d sigma = C y_h for y_h = (w, v - 1), sigma = ln S (regular at S = 0)."""
    q = _parts(t, psi, S)
    e, h, det = q["e"], q["h"], q["detA"]
    C = np.empty(np.shape(S) + (2, 2))
    C[..., 0, 0] = (t * t - h) / det
    C[..., 0, 1] = t / det
    C[..., 1, 0] = t * (e - h) / det
    C[..., 1, 1] = e / det
    return C


def B_commutator(phi: float, psi: Psi, S1: float, S2: float) -> np.ndarray:
    """[B(S1), B(S2)]: nonzero, so the exponential of the integral of B is not the propagator."""
    B1, B2 = B_matrix(phi, psi, S1), B_matrix(phi, psi, S2)
    return B1 @ B2 - B2 @ B1


def _regular_order(psi: Psi) -> float:
    """The regular solution approaches its axis value like S^2 for an odd Psi, like S otherwise."""
    return 2.0 if psi.odd else 1.0


def axis_exponent(phi: float, psi: Psi) -> float:
    """m2 = (1 + alpha t)/(1 - alpha t): the exponent of the second local solution at the axis
    (s_zz ~ S^m2, s_xz ~ S^(m2 + 1)); the first is the regular one (exponent 0). inf at
    alpha t = 1 (det A(0) = 0)."""
    at = psi.slope0 * math.tan(V.phi(phi))
    return math.inf if at == 1.0 else (1 + at) / (1 - at)


# ------------------------------------------------------------------------------------------------
# singular points
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SingularPoint:
    """A point of (0, 1] where the ODE is singular.

    ``kind``: 'det A = 0' or 'sin(2 Psi) = 0' (interior), or 'surface: det A(1) = 0'.
    ``exponent``: mu of the singular local solution |S - S*|^mu at a det A zero (the solution
    from the surface stays finite there when mu > 0 but its continuation below S* is not
    fixed by the surface data; it diverges when mu < 0); None where not computed.
    """

    S: float
    kind: str
    exponent: float | None = None


def singular_points(phi: float, psi: Psi, n_grid: int = 4001) -> list[SingularPoint]:
    """All sign changes of det A and zeros of sin(2 Psi) in (0, 1), largest S first.

    A double zero of det A (a tangency without sign change) between grid points is reported
    only if det A comes within 1e-10 of zero on the grid."""
    phi = V.phi(phi)
    _check_psi(psi)
    t = math.tan(phi)
    S = np.linspace(0.0, 1.0, n_grid)
    q = _parts(t, psi, S)
    P, det = q["psi"], q["detA"]
    out: list[SingularPoint] = []
    # sin(2 Psi) = 0: Psi crosses a multiple of pi/2 (not the axis, not an edge zero)
    branch = np.floor(P / (math.pi / 2))
    poles = []
    for i in np.flatnonzero(branch[1:] != branch[:-1]) + 1:
        a, b = S[i - 1], S[i]
        target = max(branch[i], branch[i - 1]) * math.pi / 2
        if (a == 0.0 and target == 0.0) or (b == 1.0 and abs(P[-1]) <= EDGE_ZERO):
            continue
        root = brentq(lambda s, tg=target: float(psi(s)) - tg, a, b, xtol=1e-15)
        poles.append(root)
        out.append(SingularPoint(root, "sin(2 Psi) = 0"))
    finite = np.isfinite(det)
    if abs(P[-1]) <= EDGE_ZERO:
        finite[-1] = False  # the edge zero of the bottom model: det A -> +inf there
    for i in range(1, n_grid):
        if not (finite[i] and finite[i - 1]):
            continue
        if np.sign(det[i]) != np.sign(det[i - 1]) and det[i] != 0:
            a, b = S[i - 1], S[i]
            if any(a <= p <= b for p in poles):
                continue  # a pole of det A, not a zero

            def f(s: float) -> float:
                return float(_parts(t, psi, np.array([s]))["detA"][0])

            root = brentq(f, a, b, xtol=1e-15) if det[i - 1] != 0 else a
            if root == 0.0:
                continue
            out.append(SingularPoint(root, "det A = 0", _det_zero_exponent(t, psi, root)))
    if finite[-1] and det[-1] == 0.0:
        out.append(SingularPoint(1.0, "surface: det A(1) = 0"))
    near = np.abs(det) < 1e-10
    near[0] = False
    for i in np.flatnonzero(near):
        if not any(abs(p.S - S[i]) < 2.0 / n_grid for p in out):
            out.append(SingularPoint(float(S[i]), "det A = 0", None))
    return sorted(out, key=lambda p: -p.S)


def _det_zero_exponent(t: float, psi: Psi, S0: float) -> float | None:
    """mu of the singular local solution |S - S0|^mu at a zero of det A.

    Near S0, B = adj(A) D / det A ~ B0/(S - S0) with B0 = adj(A) D / det A'(S0) of rank one;
    s' = -B s gives |S - S0|^mu with mu = -tr B0 = (S D11 + 2 t cot 2Psi + S)/det A'(S0)
    = (2e - h)/(S det A'(S0))."""
    hstep = 1e-6 * max(S0, 1e-3)
    q = _parts(t, psi, np.array([S0 - hstep, S0, S0 + hstep]))
    ddet = (q["detA"][2] - q["detA"][0]) / (2 * hstep)
    if ddet == 0 or not np.isfinite(ddet):
        return None
    return float((2 * q["e"][1] - q["h"][1]) / (S0 * ddet))


# ------------------------------------------------------------------------------------------------
# surface
# ------------------------------------------------------------------------------------------------
def surface_slopes(phi: float, psi: Psi) -> dict[str, float]:
    """ds/dS at S = 1 from the linear surface solution s = (1 - S) (r, p, q) (derived by hand):

        p = t / Delta,  q = (1 + 2 t c1) / Delta,  r = 1 / Delta,
        c1 = cot 2Psi(1), Delta = det A(1) = 1 + 2 t c1 - t^2,

    for (s_xx, s_xz, s_zz) = (1 - S)(r, p, q); Psi(1) = 0 gives (0, 0, 1). Returns the
    derivatives d s_ij / dS = -(r, p, q)."""
    t = math.tan(V.phi(phi))
    p1 = float(psi(1.0))
    if abs(p1) <= EDGE_ZERO:
        r, p, q = 0.0, 0.0, 1.0
    else:
        c1 = 1.0 / math.tan(2 * p1)
        delta = 1 + 2 * t * c1 - t * t
        r, p, q = 1 / delta, t / delta, (1 + 2 * t * c1) / delta
    return {"s_xx": -r, "s_xz": -p, "s_zz": -q}


def Y2_surface(phi: float, psi1: float) -> float:
    """Y^2 at S = 1 for Psi(1) = psi1: 1/sin^2(2 psi1 + phi) (>= 1; = 1 only for eq. psi1)."""
    phi = V.phi(phi)
    s = math.sin(2 * V.number("psi1", psi1) + phi)
    return math.inf if s == 0 else 1.0 / (s * s)


# ------------------------------------------------------------------------------------------------
# inward integration
# ------------------------------------------------------------------------------------------------
@dataclass
class ScalingSolution:
    """The scaling solution from the free surface inward (see :func:`solve_from_surface`).

    ``reaches_axis``: whether the solution is determined down to S = 0; if not, ``S_stop`` is
    where it ends, ``message`` says why, :meth:`at` gives NaN below ``S_stop`` and ``axis`` is
    None. ``moments[name][k]`` = int_0^1 S^k s_name dS (only when the axis is reached).
    """

    phi: float
    psi: Psi
    reaches_axis: bool
    message: str
    S_stop: float
    singular: list[SingularPoint]
    m2: float
    axis: dict[str, float] | None
    moments: dict[str, np.ndarray] | None
    _ode: object = field(repr=False, default=None)
    _sigma_end: float = field(repr=False, default=0.0)
    _sigma_start: float = field(repr=False, default=0.0)
    _edge: dict[str, np.ndarray] | None = field(repr=False, default=None)
    _y_end: np.ndarray | None = field(repr=False, default=None)

    @property
    def t(self) -> float:
        return math.tan(self.phi)

    @property
    def M(self) -> float | None:
        """M = 1 - s_zz(0) (eq. M22 computed right); None when the axis is not reached."""
        return None if self.axis is None else 1.0 - self.axis["s_zz"]

    # -- state ------------------------------------------------------------------------------
    def _state(self, S: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(w, v, valid) at S (array)."""
        w = np.full(S.shape, np.nan)
        v = np.full(S.shape, np.nan)
        ok = S >= (self.S_stop if not self.reaches_axis else 0.0)
        eps0 = 1.0 - math.exp(self._sigma_start)
        if self._edge is not None:
            m = ok & (S > 1.0 - eps0)
            eps = 1.0 - S[m]
            sxz = np.polynomial.polynomial.polyval(eps, self._edge["s_xz"])
            w[m] = sxz / S[m]
            v[m] = np.polynomial.polynomial.polyval(eps, self._edge["s_zz"])
        else:
            m = ok & (S == 1.0)
            w[m], v[m] = 0.0, 0.0
        ode_m = ok & ~m & (S > 0)
        sig = np.log(np.where(ode_m, S, 1.0))
        inside = ode_m & (sig >= self._sigma_end)
        if np.any(inside):
            y = self._ode(sig[inside])
            w[inside], v[inside] = y[0], y[1]
        deep = ok & ~m & ~inside
        if np.any(deep) and self._y_end is not None:
            w[deep], v[deep] = self._y_end[0], self._y_end[1]
        return w, v, ok

    def at(self, S: ArrayLike) -> tuple:
        """(s_xx, s_xz, s_zz) at S in [0, 1] (floats for a scalar S, arrays otherwise); NaN
        where the solution is not determined (below ``S_stop``)."""
        scalar = np.ndim(S) == 0
        S = np.atleast_1d(V.s_values("S", S)).astype(float)
        w, v, _ = self._state(S)
        q = _parts(self.t, self.psi, S)
        with np.errstate(invalid="ignore"):
            sxx = v - 2 * q["scot"] * w
        if self._edge is not None:
            eps0 = 1.0 - math.exp(self._sigma_start)
            m = S > 1.0 - eps0
            sxx[m] = np.polynomial.polynomial.polyval(1.0 - S[m], self._edge["s_xx"])
        out = (sxx, S * w, v)
        return tuple(float(a[0]) for a in out) if scalar else out

    def derivatives(self, S: ArrayLike) -> tuple:
        """(s_xx', s_xz', s_zz') at S in (0, 1] from the ODE right-hand side; s_xx' by
        differentiating eq. (constit), not from eq. (final a)."""
        scalar = np.ndim(S) == 0
        S = np.atleast_1d(V.s_values("S", S)).astype(float)
        if np.any(S == 0):
            raise ValueError("S=0 is out of range for derivatives: use (0, 1]")
        w, v, _ = self._state(S)
        q = _parts(self.t, self.psi, S)
        t, e, h, det = self.t, q["e"], q["h"], q["detA"]
        r = 1 - v - t * w
        dw = -(h * w + t * r) / det
        dv = -(t * h * w + e * r) / det
        sxz_p = w + dw
        szz_p = dv / S
        with np.errstate(divide="ignore", invalid="ignore"):
            c = np.cos(2 * q["psi"]) / np.sin(2 * q["psi"])
            sxx_p = szz_p - 2 * c * sxz_p + 4 * q["dpsi"] / np.sin(2 * q["psi"]) ** 2 * (S * w)
        out = (sxx_p, sxz_p, szz_p)
        return tuple(float(a[0]) for a in out) if scalar else out

    def base_pressure(self, S: ArrayLike) -> np.ndarray:
        """p(S) = s_xx + s_zz (the paper's 'P = s_xx + s_yy' of the bottom section: 2 P)."""
        sxx, _, szz = self.at(S)
        return np.asarray(sxx) + np.asarray(szz)

    # -- stability ---------------------------------------------------------------------------
    def Y2(self, S: ArrayLike) -> np.ndarray | float:
        """Y^2 = R^2 / (P^2 sin^2 phi) of eq. (stability2); at S = 1 its limit
        1/sin^2(2 Psi(1) + phi)."""
        scalar = np.ndim(S) == 0
        S = np.atleast_1d(V.s_values("S", S)).astype(float)
        sxx, sxz, szz = self.at(S)
        with np.errstate(invalid="ignore", divide="ignore"):
            P = 0.5 * (sxx + szz)
            R2 = 0.25 * (szz - sxx) ** 2 + sxz**2
            y2 = R2 / (P * P * math.sin(self.phi) ** 2)
        y2 = np.where(S >= 1.0 - 1e-12, Y2_surface(self.phi, float(self.psi(1.0))), y2)
        return float(y2[0]) if scalar else y2

    def unstable_intervals(self, n_grid: int = 2001) -> list[tuple[float, float]]:
        """The intervals of [0, 1] where Y^2 > 1 (ends refined to 1e-12)."""
        lo = 0.0 if self.reaches_axis else self.S_stop
        S = np.linspace(lo, 1.0, n_grid)
        y = self.Y2(S) - 1.0
        out: list[tuple[float, float]] = []
        start = S[0] if y[0] > 0 else None

        def f(s: float) -> float:
            return float(self.Y2(s)) - 1.0

        for i in range(1, n_grid - 1):
            if (y[i - 1] > 0) != (y[i] > 0):
                root = brentq(f, S[i - 1], S[i], xtol=1e-12)
                if y[i] > 0:
                    start = root
                else:
                    out.append((float(start), float(root)))
                    start = None
        if start is not None:
            out.append((float(start), 1.0))
        return out

    def Y2_extremes(self, n_grid: int = 2001) -> dict[str, float]:
        """min and max of Y^2 on the solution's range and where they are."""
        lo = 0.0 if self.reaches_axis else self.S_stop
        S = np.linspace(lo, 1.0, n_grid)
        y = self.Y2(S)
        i, j = int(np.nanargmin(y)), int(np.nanargmax(y))
        return {"min": float(y[i]), "S_min": float(S[i]), "max": float(y[j]), "S_max": float(S[j])}


def _edge_start(t: float, psi: Psi) -> tuple[float, dict[str, np.ndarray]]:
    """The edge series (Psi(1) = 0) and the eps0 = 1 - S where the ODE takes over."""
    der = psi.derivatives(1.0, 3)
    p1, p2, p3 = -der[1], der[2] / 2.0, -der[3] / 6.0
    if not p1 > 0:
        raise ValueError(
            f"psi={psi!r} has Psi(1) = 0 with Psi'(1) = {der[1]:.6g}: the edge model needs "
            "Psi'(1) < 0 (Psi decreasing to zero at the edge)"
        )
    forms = edge_forms(t, p1, p2, p3)
    coef = {k: np.concatenate([[0.0], np.asarray(v, dtype=float)]) for k, v in forms.items()}
    # eps0: the last kept terms below 1e-9 of the leading ones (the omitted ones are a power of
    # eps0 smaller still); the solution's error is checked by the exact moments
    eps0 = 1e-3
    for _ in range(60):
        small = (
            abs(coef["s_zz"][4]) * eps0**3 <= 1e-9
            and abs(coef["s_xz"][4] / coef["s_xz"][2]) * eps0**2 <= 1e-9
            and abs(coef["s_xx"][4] / coef["s_xx"][2]) * eps0**2 <= 1e-9
        )
        if small:
            break
        eps0 *= 0.5
    return eps0, coef


def _edge_moments(eps0: float, coef: dict[str, np.ndarray]) -> np.ndarray:
    """int_{1-eps0}^1 S^k s dS for the edge series (k < N_MOMENTS), in the state's order."""
    P = np.polynomial.polynomial
    out = []
    for name in ("s_zz", "s_xz", "s_xx"):
        for k in range(N_MOMENTS):
            sk = P.polypow([1.0, -1.0], k)  # S^k = (1 - eps)^k
            integrand = P.polymul(sk, coef[name])
            anti = P.polyint(integrand)
            out.append(float(P.polyval(eps0, anti)))
    return np.array(out)


def solve_from_surface(
    phi: float,
    psi: Psi,
    *,
    rtol: float = RTOL,
    atol: float = ATOL,
) -> ScalingSolution:
    """Integrate eqs. (final) + (constit) inward from S = 1, where s_xz = s_zz = 0 (and
    s_xx = 0: traction-free), to S = 0.

    Psi(1) = 0 (the bottom model) makes the edge a singular point: the solution starts from
    the edge series (tools/derive_theory.py, section 6). A singular point on the path (det A = 0
    or sin 2Psi = 0 inside (0, 1), see :func:`singular_points`) ends the solution there, and
    the result says so (``reaches_axis`` False, ``message``).
    """
    phi = V.phi(phi)
    _check_psi(psi)
    t = math.tan(phi)
    sing = singular_points(phi, psi)
    at = psi.slope0 * t
    m2 = axis_exponent(phi, psi)
    edge = None
    sigma0 = 0.0
    y0 = np.zeros(2 + 3 * N_MOMENTS)
    p_surface = float(psi(1.0))
    if abs(p_surface) <= EDGE_ZERO:
        eps0, edge = _edge_start(t, psi)
        sigma0 = math.log1p(-eps0)
        S0 = 1.0 - eps0
        y0[0] = np.polynomial.polynomial.polyval(eps0, edge["s_xz"]) / S0
        y0[1] = np.polynomial.polynomial.polyval(eps0, edge["s_zz"])
        y0[2:] = -_edge_moments(eps0, edge)  # Q = -int_S^1 ...
    barrier = next((p for p in sing if p.S < 1.0 or p.kind.startswith("surface")), None)
    reaches = True
    message = "integrated from the surface to the axis"
    if barrier is not None and barrier.kind.startswith("surface"):
        return ScalingSolution(
            phi,
            psi,
            False,
            "det A(1) = 0: the surface itself is singular",
            1.0,
            sing,
            m2,
            None,
            None,
        )
    if barrier is not None:
        reaches = False
        expo = "" if barrier.exponent is None else f", local exponent mu = {barrier.exponent:.4g}"
        message = (
            f"{barrier.kind} at S = {barrier.S:.10g}{expo}: the surface data do not determine "
            "the solution below it"
        )
        sigma_end = math.log(barrier.S) + 1e-9
    elif at >= 1.0:
        reaches = False
        message = (
            f"alpha t = {at:.6g} >= 1: det A(0) <= 0 and the second local solution at the axis "
            f"(exponent m2 = {m2:.4g}) diverges; s_ij(0) does not exist"
        )
        sigma_end = math.log(1e-3)
    else:
        sigma_end = max(-16.0 * math.log(10.0) / min(_regular_order(psi), m2), -700.0)

    def rhs(sig: float, y: np.ndarray) -> np.ndarray:
        S = math.exp(sig)
        e, h, det = _parts_scalar(t, psi, S)
        w, v = y[0], y[1]
        r = 1.0 - v - t * w
        out = np.empty_like(y)
        out[0] = -(h * w + t * r) / det
        out[1] = -(t * h * w + e * r) / det
        sxx = v - (e - S * S) / t * w
        Sk = S ** np.arange(1, N_MOMENTS + 1)  # S^(k+1): dS = S dsigma
        out[2 : 2 + N_MOMENTS] = Sk * v
        out[2 + N_MOMENTS : 2 + 2 * N_MOMENTS] = Sk * S * w
        out[2 + 2 * N_MOMENTS :] = Sk * sxx
        return out

    # integrate piece by piece between the closure's breakpoints (spline knots): the
    # right-hand side is smooth inside each piece
    cuts = [math.log(b) for b in psi.breakpoints if 0 < b < 1]
    cuts = sorted((c for c in cuts if sigma_end < c < sigma0), reverse=True)
    pieces = []
    y_start, a = y0, sigma0
    for b in [*cuts, sigma_end]:
        res = solve_ivp(
            rhs, (a, b), y_start, method="DOP853", rtol=rtol, atol=atol, dense_output=True
        )
        pieces.append((b, res.sol))
        if res.status != 0:
            reaches = False
            message = f"integration failed at S = {math.exp(res.t[-1]):.6g}: {res.message}"
            sigma_end = float(res.t[-1])
            break
        y_start, a = res.y[:, -1], b
    y_end = res.y[:, -1]
    lows = np.array([p[0] for p in pieces])  # decreasing sigma at each piece's inner end
    S_stop = 0.0 if reaches else math.exp(sigma_end)
    axis = moments = None
    if reaches:
        w0, v0 = y_end[0], y_end[1]
        axis = {
            "s_xx": float(v0 - w0 / psi.slope0),
            "s_xz": 0.0,
            "s_zz": float(v0),
            "ds_xz": float(w0),
        }
        # the piece [0, S_end] from the axis values (error O(S_end^3))
        S_e = math.exp(sigma_end)
        k = np.arange(N_MOMENTS)
        tail_zz = v0 * S_e ** (k + 1) / (k + 1)
        tail_xz = w0 * S_e ** (k + 2) / (k + 2)
        tail_xx = axis["s_xx"] * S_e ** (k + 1) / (k + 1)
        Q = -y_end[2:] + np.concatenate([tail_zz, tail_xz, tail_xx])
        moments = {
            "s_zz": Q[:N_MOMENTS],
            "s_xz": Q[N_MOMENTS : 2 * N_MOMENTS],
            "s_xx": Q[2 * N_MOMENTS :],
        }

    def dense(sig: np.ndarray) -> np.ndarray:
        idx = np.minimum(np.searchsorted(-lows, -sig, side="left"), len(pieces) - 1)
        out = np.empty((2, sig.size))
        for i in np.unique(idx):
            m = idx == i
            out[:, m] = pieces[i][1](sig[m])[:2]
        return out

    return ScalingSolution(
        phi=phi,
        psi=psi,
        reaches_axis=reaches,
        message=message,
        S_stop=S_stop,
        singular=sing,
        m2=m2,
        axis=axis,
        moments=moments,
        _ode=dense,
        _sigma_end=sigma_end,
        _sigma_start=sigma0,
        _edge=edge,
        _y_end=y_end[:2] if reaches else None,
    )


# ------------------------------------------------------------------------------------------------
# the global form: propagator and the naive exponential
# ------------------------------------------------------------------------------------------------
def _expm2(X: np.ndarray) -> np.ndarray:
    """exp of a stack of real 2x2 matrices (Cayley-Hamilton)."""
    tr = X[..., 0, 0] + X[..., 1, 1]
    X0 = X.copy()
    X0[..., 0, 0] -= tr / 2
    X0[..., 1, 1] -= tr / 2
    d2 = X0[..., 0, 0] ** 2 + X0[..., 0, 1] * X0[..., 1, 0]  # delta^2 = -det(X0)
    dl = np.sqrt(d2.astype(complex))
    small = np.abs(d2) < 1e-8
    shc = np.where(small, 1 + d2 / 6 + d2 * d2 / 120, np.sinh(dl) / np.where(small, 1, dl))
    ch = np.cosh(dl)
    out = shc.real[..., None, None] * X0
    out[..., 0, 0] += ch.real
    out[..., 1, 1] += ch.real
    return np.exp(tr / 2)[..., None, None] * out


@dataclass
class Propagator:
    """Phi(S) = the ordered exponential taking y_h = (s_xz/S, s_zz - 1) from the start S0 (the
    surface, or the edge-series start) to S, by 4th-order Magnus steps on a grid in sigma = ln S.

    The paper's M(S)^-1 M(1) of eq. (ss) is this object, in the variables (s_xz, s_zz):
    diag(S, 1) Phi(S) diag(S0, 1)^-1; M(t) of eq. (M22) is Phi_22 at the axis."""

    S: np.ndarray
    Phi: np.ndarray
    y0: np.ndarray

    def s(self, i: int = -1) -> tuple[float, float]:
        """(s_xz, s_zz) at grid point i (default: the last, nearest the axis)."""
        y = self.Phi[i] @ self.y0
        return float(self.S[i] * y[0]), float(1.0 + y[1])

    @property
    def M(self) -> float:
        """1 - s_zz at the end of the grid (the axis by default): Phi_22 when the start is the
        surface, y0 = (0, -1)."""
        return 1.0 - self.s()[1]


def _magnus_grid(S0: float, S_end: float, n: int, edge: bool) -> np.ndarray:
    """sigma = ln S from S0 down to S_end: uniform in ln(1 - S) near an edge start (n/4 steps),
    uniform in S down to 0.05 and uniform in ln S below (n/2 steps)."""
    parts = []
    S_top = S0
    if edge:
        eps = np.geomspace(1.0 - S0, 0.05, n // 4 + 1)
        parts.append(np.log1p(-eps))
        S_top = 0.95
    S_mid = max(min(0.05, S_top / 2), S_end)
    n_mid = n // 2 - (n // 4 if edge else 0)
    parts.append(np.log(np.linspace(S_top, S_mid, n_mid + 1)))
    if S_mid > S_end:
        parts.append(np.linspace(math.log(S_mid), math.log(S_end), n - n // 2 + 1))
    sig = np.concatenate(parts)
    return sig[np.concatenate([[True], np.diff(sig) != 0])]


def propagator(phi: float, psi: Psi, *, S_end: float | None = None, n: int = 4000) -> Propagator:
    """The propagator route to the axis (or to ``S_end``): a product of 4th-order Magnus
    exponentials, n steps uniform in S on [0.05, 1] (n/2) and uniform in ln S below (n/2)."""
    phi = V.phi(phi)
    _check_psi(psi)
    n = int(V.at_least("n", n, 8))
    t = math.tan(phi)
    if abs(float(psi(1.0))) <= EDGE_ZERO:
        eps0, edge = _edge_start(t, psi)
        S0 = 1.0 - eps0
        w0 = np.polynomial.polynomial.polyval(eps0, edge["s_xz"]) / S0
        v0 = np.polynomial.polynomial.polyval(eps0, edge["s_zz"])
        y0 = np.array([w0, v0 - 1.0])
    else:
        S0, y0 = 1.0, np.array([0.0, -1.0])
    if S_end is None:
        m2 = axis_exponent(phi, psi)
        if not 0 < m2 < math.inf:
            raise ValueError("the axis is singular for this closure (alpha t >= 1)")
        S_end = 10.0 ** (-16.0 / min(_regular_order(psi), m2))
    S_end = V.in_open("S_end", S_end, 0.0, S0)
    sig = _magnus_grid(S0, S_end, n, edge=S0 < 1.0)
    h = np.diff(sig)
    c1, c2 = 0.5 - math.sqrt(3) / 6, 0.5 + math.sqrt(3) / 6
    C1 = _C_matrix(t, psi, np.exp(sig[:-1] + c1 * h))
    C2 = _C_matrix(t, psi, np.exp(sig[:-1] + c2 * h))
    comm = C2 @ C1 - C1 @ C2
    Om = (h / 2)[:, None, None] * (C1 + C2) + (math.sqrt(3) / 12 * h * h)[:, None, None] * comm
    E = _expm2(Om)
    Phi = np.empty((sig.size, 2, 2))
    Phi[0] = np.eye(2)
    for i in range(h.size):
        Phi[i + 1] = E[i] @ Phi[i]
    return Propagator(S=np.exp(sig), Phi=Phi, y0=y0)


def naive_exponential(phi: float, psi: Psi, S: float) -> dict[str, object]:
    """The paper's eq. (ss) with eq. (M) taken literally: s(S) = (0, 1) - exp(int_S^1 B) (0, 1),
    which would be right only if B(S) commuted with B(S'). Returns the matrix exp(int_S^1 B)
    and s = (s_xz, s_zz) it gives. At S -> 0 the integral diverges (B21 ~ 1/S^2)."""
    from scipy.integrate import quad

    phi = V.phi(phi)
    S = V.in_open("S", S, 0.0, 1.0, "(0, 1)")
    IB = np.zeros((2, 2))
    for i in range(2):
        for j in range(2):
            IB[i, j] = quad(
                lambda s, i=i, j=j: float(B_matrix(phi, psi, s)[i, j]),
                S,
                1.0,
                limit=400,
                epsabs=1e-13,
                epsrel=1e-12,
            )[0]
    E = _expm2(IB[None])[0]
    s = np.array([0.0, 1.0]) - E @ np.array([0.0, 1.0])
    return {"integral": IB, "exp": E, "s_xz": float(s[0]), "s_zz": float(s[1])}
