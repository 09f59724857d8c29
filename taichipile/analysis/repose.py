"""Angle of repose: the surface grains, the triangle fit, ensemble means, tan(phi)
against mu (the Pade law) and against N.

Frame: the storage frame (x horizontal, y up from the floor y = 0).

Definitions
-----------
* A grain is **exposed** when the vertical line through its centre meets no other grain
  above it: no grain j with ``|x_j - x_i| < r_j`` and ``y_j > y_i``.
* A grain is in the **floor layer** when ``y_i - r_i < FLOOR_TOL * r_i`` (it touches or
  nearly touches the floor). Floor-layer grains are the toe of the pile or grains that
  rolled off; they are not part of a flank.
* The **surface points** are the tops ``(x_i, y_i + r_i)`` of the exposed grains that
  are not in the floor layer.
* The **triangle fit** is the least-squares fit of ``h(x) = H - t |x - x0|`` to the
  surface points (vertical residuals): apex abscissa ``x0``, apex height ``H`` of the
  line through the grain tops, slope ``t = tan(phi)``. For fixed ``x0`` the model is
  linear in ``(H, t)``; ``x0`` is found by a scan and a bounded refinement. The
  uncertainties come from the covariance of the three parameters, with the residual
  variance as the noise; they assume independent residuals, which the roughness of a
  real surface is not, so the ensemble standard error is the honest one.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from ..pile import Pile
from ..theory.lengths import PadeFit, fit_pade  # noqa: F401 (the Pade law belongs to the theory)
from ._util import as_piles, group_by, sem, weighted_linear_fit

FLOOR_TOL = 0.1
MIN_FLANK = 3  # surface points needed on each side of the apex
#: the height band, as fractions of the triangle's apex height H, that the flank fit uses:
#: fixed in advance, it leaves out the toe (the floor layer and the rows just above it,
#: which the floor reading shapes) and the rounded apex
FLANK_BAND = (0.2, 0.8)


@dataclass(frozen=True)
class Repose:
    """Angle of repose of one surface, from the triangle fit.

    Attributes: ``value`` phi [rad] and its fit error ``err``; ``tan`` and ``tan_err``;
    ``apex_x``, ``apex_height`` (of the line through the grain tops) [lambda];
    ``slope_left``, ``slope_right``: tan of separate line fits of each flank
    (diagnostic of asymmetry); ``residual_rms``: vertical rms of the surface points
    about the triangle [lambda]; ``n_surface``: surface points used; ``n``: grains.
    """

    value: float
    err: float
    tan: float
    tan_err: float
    apex_x: float
    apex_height: float
    apex_height_err: float
    slope_left: float
    slope_right: float
    residual_rms: float
    n_surface: int
    n: int

    @property
    def degrees(self) -> float:
        return float(np.degrees(self.value))

    @property
    def half_base(self) -> float:
        """Half-width of the fitted triangle at the floor, H / tan(phi) [lambda]."""
        return self.apex_height / self.tan

    @property
    def area(self) -> float:
        """Area of the fitted triangle above the floor, H^2 / tan(phi) [lambda^2]."""
        return self.apex_height**2 / self.tan

    def height(self, x: np.ndarray) -> np.ndarray:
        """The fitted surface height at abscissa x (never below the floor)."""
        return np.maximum(self.apex_height - self.tan * np.abs(np.asarray(x) - self.apex_x), 0.0)


@dataclass(frozen=True, eq=False)
class ReposeEnsemble:
    """Angle of repose of an ensemble: the mean of the per-pile phi and its standard error.

    ``value``/``err``: mean phi and its standard error [rad] (the single pile's fit
    error when there is one pile); ``tan``/``tan_err``: the same for tan(phi); ``std``:
    the spread of phi between piles; ``per_pile``: each pile's :class:`Repose`.
    """

    value: float
    err: float
    tan: float
    tan_err: float
    std: float
    n_piles: int
    per_pile: tuple[Repose, ...]

    @property
    def degrees(self) -> float:
        return float(np.degrees(self.value))


def exposed(x: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """(N,) bool: grains whose centre's vertical line meets no grain above them."""
    x = np.asarray(x, dtype=float)
    r = np.asarray(radius, dtype=float)
    n = len(r)
    if n == 0:
        return np.zeros(0, bool)
    order = np.argsort(x[:, 0], kind="stable")
    xs, ys, rs = x[order, 0], x[order, 1], r[order]
    hidden = np.zeros(n, bool)
    rmax = rs.max()
    for s in range(1, n):
        dx = xs[s:] - xs[:-s]  # >= 0: pair (a, a + s)
        near = dx < rmax
        if not near.any():
            break
        a = np.nonzero(near)[0]
        b = a + s
        d = dx[near]
        hidden[a[(d < rs[b]) & (ys[b] > ys[a])]] = True
        hidden[b[(d < rs[a]) & (ys[a] > ys[b])]] = True
    out = np.empty(n, bool)
    out[order] = ~hidden
    return out


def surface_points(x: np.ndarray, radius: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the surface grains and their tops (x_i, y_i + r_i), sorted by x."""
    x = np.asarray(x, dtype=float)
    r = np.asarray(radius, dtype=float)
    keep = exposed(x, r) & (x[:, 1] - r >= FLOOR_TOL * r)
    idx = np.nonzero(keep)[0]
    idx = idx[np.argsort(x[idx, 0], kind="stable")]
    return idx, np.column_stack([x[idx, 0], x[idx, 1] + r[idx]])


def _lin(u: np.ndarray, h: np.ndarray, x0: float) -> tuple[float, float, float]:
    a = np.column_stack([np.ones_like(u), -np.abs(u - x0)])
    c, *_ = np.linalg.lstsq(a, h, rcond=None)
    res = h - a @ c
    return float(c[0]), float(c[1]), float(res @ res)


def fit_triangle(x: np.ndarray, radius: np.ndarray) -> Repose:
    """Fit a triangle to the surface of grains at centres ``x`` (N, 2) with ``radius``.

    Works on any set of positions (a final state or a growth snapshot). Raises
    ValueError when fewer than MIN_FLANK surface points lie on either side of the apex.
    """
    x = np.asarray(x, dtype=float)
    r = np.asarray(radius, dtype=float)
    n = len(r)
    _, pts = surface_points(x, r)
    need = 2 * MIN_FLANK
    if len(pts) < need:
        raise ValueError(
            f"too small for a triangle fit: {n} grains give {len(pts)} surface points off "
            f"the floor, at least {need} are needed ({MIN_FLANK} on each flank)"
        )
    u, h = pts[:, 0], pts[:, 1]
    lo, hi = u[MIN_FLANK - 1], u[-MIN_FLANK]
    if not hi > lo:
        raise ValueError(
            f"too small for a triangle fit: the {len(u)} surface points do not give "
            f"{MIN_FLANK} points on each side of any apex"
        )
    scan = np.linspace(lo, hi, 201)
    sse = np.array([_lin(u, h, s)[2] for s in scan])
    k = int(np.argmin(sse))
    step = scan[1] - scan[0]
    opt = minimize_scalar(
        lambda s: _lin(u, h, s)[2],
        bounds=(max(lo, scan[k] - step), min(hi, scan[k] + step)),
        method="bounded",
        options={"xatol": 1e-9 * max(1.0, abs(hi - lo))},
    )
    x0 = float(opt.x) if opt.fun <= sse[k] else float(scan[k])
    H, t, ss = _lin(u, h, x0)
    if not t > 0:
        raise ValueError(f"the surface is not a pile: fitted slope tan(phi) = {t:.3g} <= 0")
    dof = len(u) - 3
    s2 = ss / dof if dof > 0 else np.nan
    jac = np.column_stack([np.ones_like(u), -np.abs(u - x0), t * np.sign(u - x0)])
    cov = np.linalg.pinv(jac.T @ jac) * s2
    t_err = float(np.sqrt(cov[1, 1]))
    left, right = u < x0, u > x0
    slopes = []
    for side, sgn in ((left, 1.0), (right, -1.0)):
        if side.sum() >= 2:
            slopes.append(sgn * float(np.polyfit(u[side], h[side], 1)[0]))
        else:
            slopes.append(np.nan)
    return Repose(
        value=float(np.arctan(t)),
        err=t_err / (1 + t * t),
        tan=t,
        tan_err=t_err,
        apex_x=x0,
        apex_height=H,
        apex_height_err=float(np.sqrt(cov[0, 0])),
        slope_left=slopes[0],
        slope_right=slopes[1],
        residual_rms=float(np.sqrt(ss / len(u))),
        n_surface=len(u),
        n=n,
    )


@dataclass(frozen=True)
class FlankFit:
    """tan(phi) from separate straight-line fits of the two flanks over a height band.

    ``tan`` is the mean of the two flanks' slopes and ``tan_err`` half their difference
    in quadrature with their fit errors (a single pile's two flanks are its own
    replicate); ``left``/``right`` the slopes, ``n_left``/``n_right`` the surface points
    each fit used, ``band`` the heights [lambda] the fits kept.
    """

    tan: float
    tan_err: float
    left: float
    right: float
    n_left: int
    n_right: int
    band: tuple[float, float]

    @property
    def value(self) -> float:
        """phi [rad]."""
        return float(np.arctan(self.tan))


def fit_flanks(
    x: np.ndarray, radius: np.ndarray, band: tuple[float, float] = FLANK_BAND
) -> FlankFit:
    """The flank-fit angle: each flank's surface points with heights within ``band`` (as
    fractions of the triangle fit's apex height) fitted by its own straight line.

    A second definition of the angle beside :func:`fit_triangle`: it does not see the
    toe, so a floor reading that steepens or flattens only the bottom rows moves the
    two definitions apart. Raises ValueError when either flank has fewer than
    MIN_FLANK points in the band.

    >>> u = np.arange(-40.0, 41.0, 2.0)
    >>> tops = 30.0 - 0.5 * np.abs(u)          # a perfect triangle of tan(phi) = 0.5
    >>> x = np.column_stack([u, tops - 1.0])   # grains of radius 1 under those tops
    >>> round(fit_flanks(x, np.ones(len(u))).tan, 6)
    0.5
    """
    lo, hi = band
    if not 0.0 <= lo < hi <= 1.0:
        raise ValueError(f"band={band!r}: allowed is 0 <= low < high <= 1")
    tri = fit_triangle(x, radius)
    _, pts = surface_points(np.asarray(x, dtype=float), np.asarray(radius, dtype=float))
    u, h = pts[:, 0], pts[:, 1]
    keep = (h >= lo * tri.apex_height) & (h <= hi * tri.apex_height)
    fits = []
    for side, sgn in ((u < tri.apex_x, 1.0), (u > tri.apex_x, -1.0)):
        sel = keep & side
        if sel.sum() < MIN_FLANK:
            raise ValueError(
                f"too few surface points for a flank fit: {int(sel.sum())} in the band "
                f"{lo:g}-{hi:g} H on one flank, at least {MIN_FLANK} are needed"
            )
        if sel.sum() > 3:  # polyfit's covariance needs more points than order + 2
            c, cov = np.polyfit(u[sel], h[sel], 1, cov=True)
            err = float(np.sqrt(cov[0, 0]))
        else:
            c, err = np.polyfit(u[sel], h[sel], 1), np.nan
        fits.append((sgn * float(c[0]), err, int(sel.sum())))
    (tl, el, nl), (tr, er, nr) = fits
    spread = 0.5 * abs(tl - tr)
    tan_err = float(np.sqrt(spread**2 + 0.25 * (np.nan_to_num(el) ** 2 + np.nan_to_num(er) ** 2)))
    return FlankFit(
        tan=0.5 * (tl + tr),
        tan_err=tan_err,
        left=tl,
        right=tr,
        n_left=nl,
        n_right=nr,
        band=(lo * tri.apex_height, hi * tri.apex_height),
    )


def angle_of_repose(piles: Pile | Iterable[Pile]) -> Repose | ReposeEnsemble:
    """The angle of repose of one pile (:class:`Repose`) or of a list (:class:`ReposeEnsemble`).

    >>> est = angle_of_repose(pile)        # doctest: +SKIP
    >>> est.value, est.err                 # radians # doctest: +SKIP
    """
    if isinstance(piles, Pile):
        return fit_triangle(piles.x, piles.radius)
    fits = tuple(fit_triangle(p.x, p.radius) for p in as_piles(piles))
    return ensemble_repose(fits)


def ensemble_repose(fits: Sequence[Repose]) -> ReposeEnsemble:
    """Mean and standard error of per-pile fits."""
    phi = np.array([f.value for f in fits])
    tan = np.array([f.tan for f in fits])
    if len(fits) >= 2:
        err, tan_err = float(sem(phi)), float(sem(tan))
        std = float(np.std(phi, ddof=1))
    else:
        err, tan_err, std = fits[0].err, fits[0].tan_err, np.nan
    return ReposeEnsemble(
        value=float(phi.mean()),
        err=err,
        tan=float(tan.mean()),
        tan_err=tan_err,
        std=std,
        n_piles=len(fits),
        per_pile=tuple(fits),
    )


@dataclass(frozen=True, eq=False)
class TanPhiTable:
    """tan(phi) grouped by a parameter: ``key`` values, mean ``tan``, its ``err`` (standard
    error over piles; the fit error for a single pile) and the pile ``count``."""

    key: np.ndarray
    tan: np.ndarray
    err: np.ndarray
    count: np.ndarray


def tanphi_by(piles: Iterable[Pile], key: str = "mu") -> TanPhiTable:
    """tan(phi) of an ensemble grouped by ``key``: 'mu' (params.model.mu) or 'n' (grains)."""
    getters = {"mu": lambda p: float(p.params.model.mu), "n": lambda p: int(p.n)}
    if key not in getters:
        raise ValueError(f"key={key!r}: allowed values are 'mu', 'n'")
    rows = []
    for k, group in group_by(as_piles(piles), getters[key]).items():
        e = ensemble_repose([fit_triangle(p.x, p.radius) for p in group])
        rows.append((k, e.tan, e.tan_err, e.n_piles))
    a = np.array(rows, dtype=float)
    return TanPhiTable(a[:, 0], a[:, 1], a[:, 2], a[:, 3].astype(int))


@dataclass(frozen=True, eq=False)
class SizeExponent:
    """tan(phi) ~ A N^-x fitted on log-log axes: ``x`` with ``err``, prefactor ``A``."""

    x: float
    err: float
    amplitude: float
    table: TanPhiTable


def fit_size_exponent(n, tan, err=None) -> tuple[float, float, float]:
    """Fit tan(phi) = A N^-x to (N, tan phi [, err]) points: returns (x, its error, A)."""
    n = np.asarray(n, dtype=float)
    tan = np.asarray(tan, dtype=float)
    if len(n) < 3:
        raise ValueError(f"a size exponent needs at least 3 sizes N, got {len(n)}")
    lerr = None
    if err is not None and np.all(np.isfinite(err)) and np.all(np.asarray(err) > 0):
        lerr = np.asarray(err, dtype=float) / tan
    basis = np.column_stack([np.ones(len(n)), -np.log(n)])
    c, cov, _ = weighted_linear_fit(basis, np.log(tan), lerr)
    return float(c[1]), float(np.sqrt(cov[1, 1])), float(np.exp(c[0]))


def size_exponent(piles: Iterable[Pile]) -> SizeExponent:
    """Fit tan(phi) ~ A N^-x over piles of several sizes N (at least 3 sizes); weighted
    by the standard errors when every size has two or more piles."""
    table = tanphi_by(piles, key="n")
    if len(table.key) < 3:
        raise ValueError(f"a size exponent needs piles of at least 3 sizes N, got {len(table.key)}")
    err = table.err if np.all(table.count >= 2) else None
    x, x_err, amp = fit_size_exponent(table.key, table.tan, err)
    return SizeExponent(x=x, err=x_err, amplitude=amp, table=table)
