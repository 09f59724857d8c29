"""Surface roughness W(L) over growth snapshots and realisations, the exponent alpha of
eq. (kpz), and the length-scale estimates of section "New Length Scales".

Definitions
-----------
* Each state (a growth snapshot, or the final state when it is not the last snapshot)
  is fitted by the triangle of :mod:`taichipile.analysis.repose` (surface points = tops
  of the exposed grains off the floor). States too small for the fit are skipped and
  counted.
* **Flank length** ``L = H / sin(phi)`` from the triangle fit: the length of a fitted
  flank from the apex to the floor [lambda].
* **Width** ``W``: each flank (surface points left and right of the apex x0) gets its own
  straight-line fit; W is the rms of the perpendicular distances of the surface points
  from their flank's line, both flanks pooled [lambda].
* **Ensemble**: states are grouped by their grain count n (snapshots are taken at the
  same n in every realisation); W(n) is the mean over realisations with its standard
  error, L(n) the mean.
* **alpha** (:func:`roughness`): the slope of log W against log L, weighted by the error
  bars when every size has one (two or more realisations), ordinary least squares
  otherwise; its error is the fit's standard error. At least 3 sizes are needed. It
  treats the states of one pile, which grow from each other, as independent: the
  reports' alpha is :func:`growth_exponent` instead (the grain-scale floor a fitted term,
  the error a jackknife over piles, a verdict only over a decade of L).
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..pile import Pile
from ._util import as_piles, sem, weighted_linear_fit
from .fits import FitQuality, fit_quality
from .repose import fit_triangle, surface_points

MIN_SIZES = 3


@dataclass(frozen=True)
class SurfaceWidth:
    """One state's flank length ``L``, width ``W`` [lambda], angle ``phi`` and grains ``n``."""

    n: int
    L: float
    W: float
    phi: float


def surface_width(x: np.ndarray, radius: np.ndarray) -> SurfaceWidth:
    """Flank length and rms width of the surface of grains at ``x`` with ``radius``."""
    x = np.asarray(x, dtype=float)
    r = np.asarray(radius, dtype=float)
    fit = fit_triangle(x, r)
    _, pts = surface_points(x, r)
    u, h = pts[:, 0], pts[:, 1]
    perp = []
    for side in (u < fit.apex_x, u > fit.apex_x):
        us, hs = u[side], h[side]
        b, a = np.polyfit(us, hs, 1)
        perp.append((hs - (a + b * us)) / np.sqrt(1 + b * b))
    d = np.concatenate(perp)
    return SurfaceWidth(
        n=len(r),
        L=fit.apex_height / np.sin(fit.value),
        W=float(np.sqrt(np.mean(d * d))),
        phi=fit.value,
    )


@dataclass(frozen=True, eq=False)
class Roughness:
    """W(L) table and the fitted exponent.

    ``n`` (k,) grain counts; ``L`` (k,) mean flank length; ``W`` (k,) mean width; ``W_err``
    (k,) its standard error (NaN for one realisation); ``count`` (k,) realisations;
    ``alpha`` with ``err``; ``amplitude`` A of W = A L^alpha with ``amplitude_err``;
    ``n_piles``; ``skipped``: states too small to fit.
    """

    n: np.ndarray
    L: np.ndarray
    W: np.ndarray
    W_err: np.ndarray
    count: np.ndarray
    alpha: float
    err: float
    amplitude: float
    amplitude_err: float
    n_piles: int
    skipped: int

    def __call__(self, L):
        return self.amplitude * np.asarray(L, dtype=float) ** self.alpha


def _states(pile: Pile):
    snaps = pile.snapshots
    seen = set()
    for k in range(len(snaps)):
        n = int(snaps.n[k])
        seen.add(n)
        yield n, lambda k=k: snaps.positions(k)
    if pile.n not in seen:
        yield pile.n, lambda: pile.x


def growth_widths(pile: Pile, min_n: int = 0) -> tuple[list[SurfaceWidth], int]:
    """One pile's surface width at every growth state (its snapshots, and the final state
    when it is not the last snapshot) with at least ``min_n`` grains, in growth order, and
    the number of states too small for a triangle fit (skipped)."""
    out, skipped = [], 0
    for n, pos in _states(pile):
        if n < max(min_n, 1):
            continue
        positions = pos()  # a corrupt snapshot raises here: an error, never a skip
        try:
            out.append(surface_width(positions, pile.radius[:n]))
        except ValueError:  # a surface too small for a triangle fit
            skipped += 1
    return out, skipped


#: columns of a pile's growth table (:func:`growth_table`)
GROWTH_COLUMNS = ("n", "L", "W")


def growth_table(pile: Pile, min_n: int = 0) -> np.ndarray:
    """One pile's W(L) over growth as plain numbers: a (k, 3) array of the columns
    GROWTH_COLUMNS (grains, flank length, width), one row per state of
    :func:`growth_widths`."""
    widths, _ = growth_widths(pile, min_n)
    return np.array([(w.n, w.L, w.W) for w in widths], dtype=float).reshape(-1, 3)


@dataclass(frozen=True, eq=False)
class PooledGrowth:
    """W(L) pooled over piles by grain count: ``n`` (k,), mean ``L``, mean ``W`` with its
    standard error ``W_err`` (NaN where one pile has the state) and ``count`` piles."""

    n: np.ndarray
    L: np.ndarray
    W: np.ndarray
    W_err: np.ndarray
    count: np.ndarray


def pooled_growth(tables: Iterable[np.ndarray]) -> PooledGrowth:
    """Mean and standard error over piles of the growth tables (:func:`growth_table`),
    state by state (snapshots are taken at the same n in every pile).

    >>> a = np.array([[100, 10.0, 1.0], [200, 14.0, 1.2]])
    >>> b = np.array([[100, 12.0, 1.4], [200, 16.0, 1.6]])
    >>> p = pooled_growth([a, b])
    >>> p.L.tolist(), p.W.tolist(), p.count.tolist()
    ([11.0, 15.0], [1.2, 1.4], [2, 2])
    """
    by_n: dict[int, list[tuple[float, float]]] = {}
    for t in tables:
        for n, L, W in np.asarray(t, dtype=float).reshape(-1, 3):
            by_n.setdefault(int(n), []).append((L, W))
    ns = np.array(sorted(by_n), dtype=int)
    L = np.array([np.mean([v[0] for v in by_n[n]]) for n in ns])
    W = np.array([np.mean([v[1] for v in by_n[n]]) for n in ns])
    W_err = np.array([float(sem(np.array([v[1] for v in by_n[n]]))) for n in ns])
    count = np.array([len(by_n[n]) for n in ns], dtype=int)
    return PooledGrowth(ns, L, W, W_err, count)


def roughness(piles: Pile | Iterable[Pile], min_n: int = 0) -> Roughness:
    """W(L) over the growth snapshots (and final states) of one pile or a list of piles,
    and the exponent alpha of W ~ L^alpha (eq. kpz). States with fewer than ``min_n``
    grains are left out."""
    plist = as_piles(piles)
    tables, skipped = [], 0
    for p in plist:
        widths, s = growth_widths(p, min_n)
        skipped += s
        tables.append(np.array([(w.n, w.L, w.W) for w in widths], dtype=float).reshape(-1, 3))
    pooled = pooled_growth(tables)
    if len(pooled.n) < MIN_SIZES:
        raise ValueError(
            f"a roughness exponent needs surfaces of at least {MIN_SIZES} sizes, got "
            f"{len(pooled.n)} ({skipped} states too small for a triangle fit)"
        )
    ns, L, W, W_err, count = pooled.n, pooled.L, pooled.W, pooled.W_err, pooled.count
    lerr = W_err / W if np.all(np.isfinite(W_err) & (W_err > 0)) else None
    basis = np.column_stack([np.ones(len(ns)), np.log(L)])
    c, cov, _ = weighted_linear_fit(basis, np.log(W), lerr)
    amp = float(np.exp(c[0]))
    return Roughness(
        n=ns,
        L=L,
        W=W,
        W_err=W_err,
        count=count,
        alpha=float(c[1]),
        err=float(np.sqrt(cov[1, 1])),
        amplitude=amp,
        amplitude_err=amp * float(np.sqrt(cov[0, 0])),
        n_piles=len(plist),
        skipped=skipped,
    )


# ------------------------------------------------------------ the grain-scale floor

#: the growth fit's range, fixed in advance for every N: the states whose flank length is
#: at least this fraction of the final pile's (1.3 decades of L where the snapshots reach
#: it; the grain-scale floor is a fitted term, so small states need not be cut away)
GROWTH_FIT_FROM = 0.05
MIN_DECADES = 1.0  # a roughness exponent gets a verdict only over at least a decade of L
FLOORED_ALPHA_MAX = 2.0  # the floored fit's bound on alpha (a fit there measured nothing)


@dataclass(frozen=True)
class FlooredFit:
    """W^2 = sigma_0^2 + A^2 L^(2 alpha) fitted to a W(L) table: the grain-scale noise
    floor ``sigma_0`` as a fitted term instead of part of the power law.

    ``alpha`` +- ``err``, ``sigma0`` +- ``sigma0_err``, ``amplitude`` A; ``quality`` the
    chi^2 test; ``L_range`` the smallest and largest L used, ``decades`` log10 of their
    ratio, ``used`` the points. ``measurable``: a decade or more and a degree of freedom.
    """

    alpha: float
    err: float
    sigma0: float
    sigma0_err: float
    amplitude: float
    quality: FitQuality
    L_range: tuple[float, float]
    decades: float
    used: int

    @property
    def measurable(self) -> bool:
        return self.decades >= MIN_DECADES - 1e-12 and self.quality.dof > 0

    def __call__(self, L):
        L = np.asarray(L, dtype=float)
        return np.sqrt(self.sigma0**2 + self.amplitude**2 * L ** (2 * self.alpha))


def fit_floored_width(L, W, W_err, from_fraction: float = GROWTH_FIT_FROM) -> FlooredFit:
    """Fit W^2 = sigma_0^2 + A^2 L^(2 alpha) (errors ``W_err``, from independent piles) to
    the points with L >= ``from_fraction`` max(L). Raises ValueError with fewer than 4
    usable points (three parameters and one degree of freedom).

    >>> L = np.geomspace(5, 300, 12)
    >>> W = np.sqrt(0.8**2 + (0.3 * L**0.4) ** 2)
    >>> f = fit_floored_width(L, W, 0.01 * W, from_fraction=0.0)
    >>> round(f.alpha, 4), round(f.sigma0, 4), f.measurable
    (0.4, 0.8, True)
    """
    from scipy.optimize import curve_fit

    L, W, e = (np.asarray(a, dtype=float) for a in (L, W, W_err))
    if not 0.0 <= from_fraction < 1.0:
        raise ValueError(f"from_fraction={from_fraction!r}: allowed range is [0, 1)")
    ok = np.isfinite(L) & np.isfinite(W) & np.isfinite(e) & (L > 0) & (W > 0) & (e > 0)
    if ok.any():
        ok &= L >= from_fraction * L[ok].max()
    if ok.sum() < 4:
        raise ValueError(
            f"a floored roughness fit needs at least 4 states with error bars, got {ok.sum()}"
        )
    L, W, e = L[ok], W[ok], e[ok]
    slope, icpt = np.polyfit(np.log(L), np.log(W), 1)
    p0 = (0.5 * W.min(), float(np.exp(icpt)), float(np.clip(slope, 0.05, 1.0)))

    def model(x, s0, a, alpha):
        return np.sqrt(s0**2 + a**2 * x ** (2 * alpha))

    par, cov = curve_fit(
        model,
        L,
        W,
        p0=p0,
        sigma=e,
        absolute_sigma=True,
        bounds=([0.0, 1e-12, 0.0], [np.inf, np.inf, FLOORED_ALPHA_MAX]),
        maxfev=20000,
    )
    res = (W - model(L, *par)) / e
    dof = len(L) - 3
    return FlooredFit(
        alpha=float(par[2]),
        err=float(np.sqrt(cov[2, 2])),
        sigma0=float(par[0]),
        sigma0_err=float(np.sqrt(cov[0, 0])),
        amplitude=float(par[1]),
        quality=fit_quality(float(res @ res) / dof, dof),
        L_range=(float(L.min()), float(L.max())),
        decades=float(np.log10(L.max() / L.min())),
        used=len(L),
    )


def local_slopes(L, W) -> tuple[np.ndarray, np.ndarray]:
    """d ln W / d ln L between neighbouring states: (geometric mid-points of L, slopes).

    >>> Lm, s = local_slopes([1.0, 10.0, 100.0], [2.0, 2.0 * 10**0.5, 20.0])
    >>> np.round(s, 6).tolist()
    [0.5, 0.5]
    """
    L, W = np.asarray(L, dtype=float), np.asarray(W, dtype=float)
    ok = np.isfinite(L) & np.isfinite(W) & (L > 0) & (W > 0)
    L, W = L[ok], W[ok]
    order = np.argsort(L)
    lL, lW = np.log(L[order]), np.log(W[order])
    return np.exp(0.5 * (lL[1:] + lL[:-1])), np.diff(lW) / np.diff(lL)


#: the local slopes of the growth W(L) are taken between bins of this width in log10 L
#: (fixed in advance, like the fit range, from GROWTH_FIT_FROM of the final L upwards)
LOCAL_SLOPE_STEP = 0.1
MIN_GROWTH_PILES = 3  # a jackknife over piles needs three


@dataclass(frozen=True, eq=False)
class GrowthExponent:
    """alpha of the growth W(L) of one ensemble with the grain-scale floor fitted.

    ``pooled`` the W(L) table over piles; ``fit`` the floored fit of it over the states
    with L >= ``from_fraction`` of the final L, weighted by :func:`smoothed_errors`
    (None where fewer than 4 states there have error bars); ``err`` alpha's error by a
    jackknife over piles (the states of one pile grow from each other, so the fit's own
    error and chi^2, which treat them as independent, are not used); ``span`` decades
    of L of the states in the range (the whole table's where none is); ``piles``; the
    local slopes d ln W / d ln L between bins of LOCAL_SLOPE_STEP decades (``slope_L``
    their geometric mid-points, ``slope`` the mean over piles, ``slope_err`` its
    standard error)."""

    pooled: PooledGrowth
    fit: FlooredFit | None
    err: float
    span: float
    piles: int
    from_fraction: float
    slope_L: np.ndarray
    slope: np.ndarray
    slope_err: np.ndarray

    @property
    def alpha(self) -> float:
        return self.fit.alpha if self.fit is not None else float("nan")

    @property
    def measurable(self) -> bool:
        """A fit over at least MIN_DECADES of L with an error over independent piles."""
        return (
            self.fit is not None
            and self.span >= MIN_DECADES - 1e-12
            and self.piles >= MIN_GROWTH_PILES
            and bool(np.isfinite(self.err))
        )

    def model_slope(self, L) -> np.ndarray:
        """d ln W / d ln L of the fitted floored law at L."""
        f = self.fit
        L = np.asarray(L, dtype=float)
        rise = f.amplitude**2 * L ** (2 * f.alpha)
        return f.alpha * rise / (f.sigma0**2 + rise)


def smoothed_errors(pooled: PooledGrowth, window: float = LOCAL_SLOPE_STEP) -> np.ndarray:
    """Each state's standard error with the piles' variance averaged over the states
    within ``window`` decades of L of it: the standard error of a few piles scatters
    widely from state to state (where the piles happen to agree it is tiny), and as a
    fit's weights it would let such a state decide the fit.

    >>> p = PooledGrowth(np.arange(3), np.array([10.0, 10.1, 50.0]), np.ones(3),
    ...                  np.array([0.1, 0.3, 0.2]), np.array([4, 4, 4]))
    >>> np.round(smoothed_errors(p), 4).tolist()
    [0.2236, 0.2236, 0.2]
    """
    var = pooled.W_err**2 * pooled.count  # each state's variance over piles
    with np.errstate(invalid="ignore", divide="ignore"):
        lL = np.log10(pooled.L)
    ok = np.isfinite(var) & np.isfinite(lL)
    out = np.full(len(var), np.nan)
    for i in np.flatnonzero(ok):
        near = ok & (np.abs(lL - lL[i]) <= window / 2)
        out[i] = np.sqrt(np.mean(var[near]) / pooled.count[i])
    return out


def _try_fit(pooled: PooledGrowth, from_fraction: float) -> FlooredFit | None:
    try:
        return fit_floored_width(pooled.L, pooled.W, smoothed_errors(pooled), from_fraction)
    except (ValueError, RuntimeError):  # too few states with error bars; no convergence
        return None


def binned_slopes(
    tables: list[np.ndarray], L_from: float, step: float = LOCAL_SLOPE_STEP
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each pile's local slope d ln W / d ln L between neighbouring bins of ``step``
    decades of L from ``L_from`` up (its states' mean ln L and ln W per bin), then the
    mean and standard error over piles per pair of bins that at least half the piles
    (and two) reach: (mid-points of L, mean, s.e.).

    >>> L = np.geomspace(10, 1000, 41)
    >>> t = np.column_stack([np.arange(41), L, 2 * L**0.4])
    >>> Lm, s, e = binned_slopes([t, t], 10.0, 0.5)
    >>> np.round(s, 6).tolist()
    [0.4, 0.4, 0.4, 0.4]
    """
    per_pile = []
    nbins = 0
    for t in tables:
        t = np.asarray(t, dtype=float).reshape(-1, 3)
        ok = (t[:, 1] >= L_from) & (t[:, 1] > 0) & (t[:, 2] > 0)
        b = np.floor(np.log10(t[ok, 1] / L_from) / step + 1e-9).astype(int)
        nbins = max(nbins, int(b.max()) + 1 if len(b) else 0)
        per_pile.append((b, np.log(t[ok, 1]), np.log(t[ok, 2])))
    mids = np.full((len(tables), max(nbins - 1, 0)), np.nan)
    slopes = np.full_like(mids, np.nan)
    for i, (b, lL, lW) in enumerate(per_pile):
        mL = np.array([lL[b == k].mean() if (b == k).any() else np.nan for k in range(nbins)])
        mW = np.array([lW[b == k].mean() if (b == k).any() else np.nan for k in range(nbins)])
        with np.errstate(invalid="ignore"):
            slopes[i] = np.diff(mW) / np.diff(mL)
        mids[i] = 0.5 * (mL[1:] + mL[:-1])
    # a pair of bins only some piles reach (the smallest states' L differ from pile to
    # pile) gives a mean over few piles: kept only where half of them have it
    keep = np.sum(np.isfinite(slopes), axis=0) >= max(2, len(tables) / 2)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        Lm = np.exp(np.nanmean(mids[:, keep], axis=0))
        s = np.nanmean(slopes[:, keep], axis=0)
    return Lm, s, sem(slopes[:, keep], axis=0)


def growth_exponent(
    tables: Iterable[np.ndarray], from_fraction: float = GROWTH_FIT_FROM
) -> GrowthExponent:
    """The floored fit of the pooled growth W(L) of several piles (their
    :func:`growth_table`), over the range fixed in advance (L >= ``from_fraction`` x the
    final L), with alpha's error by a jackknife over piles, the span in decades and the
    local slopes. Never raises for a short table: ``measurable`` says whether it gives a
    verdict."""
    tables = [np.asarray(t, dtype=float).reshape(-1, 3) for t in tables]
    tables = [t for t in tables if len(t)]
    pooled = pooled_growth(tables)
    fit = _try_fit(pooled, from_fraction) if len(tables) >= 2 else None
    if fit is not None:
        span = fit.decades
    else:
        ok = (pooled.L > 0) & np.isfinite(pooled.L)
        L = pooled.L[ok]
        L = L[L >= from_fraction * L.max()] if len(L) else L
        span = float(np.log10(L.max() / L.min())) if len(L) else float("nan")
    err = float("nan")
    if fit is not None and len(tables) >= MIN_GROWTH_PILES:
        loo = []
        for i in range(len(tables)):
            f = _try_fit(pooled_growth(tables[:i] + tables[i + 1 :]), from_fraction)
            loo.append(f.alpha if f is not None else np.nan)
        loo = np.array(loo)
        if np.all(np.isfinite(loo)):
            m = len(loo)
            err = float(np.sqrt((m - 1) / m * np.sum((loo - loo.mean()) ** 2)))
    L_top = pooled.L.max() if len(pooled.L) else float("nan")
    Lm, s, e = binned_slopes(tables, from_fraction * L_top) if len(tables) else (np.array([]),) * 3
    return GrowthExponent(pooled, fit, err, span, len(tables), from_fraction, Lm, s, e)


# --------------------------------------------------------------------------- lengths


@dataclass(frozen=True)
class LengthScales:
    """The estimates of section "New Length Scales" for N grains at angle phi with
    W = A L^alpha (A = 1 and unit area per grain are the paper's choices).

    ``z_max`` (eq. LN), ``L`` (eq. LN), ``W``, ``R = W / z_max`` (eq. R),
    ``delta_phi = W / L`` (eq. finW), ``S_m = 1 - W / L`` (eq. finsm), ``phi_c``: the
    angle at which R = 1 for this N (solved exactly; NaN when R < 1 at every angle up to
    pi/4), ``phi_c_small``: the small-angle law (eq. predict; N^-1/3 for alpha = 1/2).
    """

    z_max: float
    L: float
    W: float
    R: float
    delta_phi: float
    S_m: float
    phi_c: float
    phi_c_small: float


def _zl(N, phi, a):
    return np.sqrt(N * a * np.tan(phi)), np.sqrt(2 * N * a / np.sin(2 * phi))


def length_scales(
    N: float, phi: float, alpha: float, amplitude: float = 1.0, area_per_grain: float = 1.0
) -> LengthScales:
    """z_max, L, R, delta phi, S_m and phi_c from eqs. (LN), (R), (finW), (finsm), (predict),
    for general alpha.

    With alpha = 1/2 and A = 1, ``S_m = 1 - (2N / sin 2phi)^(-1/4)`` as eq. (finsm).
    ``area_per_grain`` [lambda^2] is 1 in the paper's estimates; the measured area of a
    pile per grain (triangle area / N) is several lambda^2 for these disks.
    """
    if not N >= 1:
        raise ValueError(f"N={N!r}: must be >= 1")
    if not 0 < phi < np.pi / 4 + 1e-12:
        raise ValueError(f"phi={phi!r}: allowed range is (0, pi/4]")
    if not 0 < alpha < 1:
        raise ValueError(f"alpha={alpha!r}: allowed range is (0, 1)")
    z, L = _zl(N, phi, area_per_grain)
    W = amplitude * L**alpha

    def r_minus_1(p):
        zz, ll = _zl(N, p, area_per_grain)
        return amplitude * ll**alpha / zz - 1.0

    hi = np.pi / 4
    phi_c = np.nan
    if r_minus_1(hi) < 0:
        phi_c = float(brentq(r_minus_1, 1e-12, hi, xtol=1e-14))
    small = (amplitude * (N * area_per_grain) ** ((alpha - 1) / 2)) ** (2 / (alpha + 1))
    return LengthScales(
        z_max=float(z),
        L=float(L),
        W=float(W),
        R=float(W / z),
        delta_phi=float(W / L),
        S_m=float(1 - W / L),
        phi_c=phi_c,
        phi_c_small=float(small),
    )


@dataclass(frozen=True, eq=False)
class SizeLaw:
    """A power law y ~ N^x fitted on log-log axes to one value per size (weighted by
    its error bars): ``x`` with ``err``, ``quality`` (the fit's chi^2 test), the
    ``predicted`` exponent of the paper's law it is compared with."""

    n: np.ndarray
    y: np.ndarray
    y_err: np.ndarray
    x: float
    err: float
    quality: FitQuality
    predicted: float


def size_law(n, y, y_err, predicted: float, min_sizes: int = MIN_SIZES) -> SizeLaw:
    """Fit y ~ N^x to per-size values with standard errors (sizes from disjoint seeds:
    independent points). ``min_sizes`` = 2 allows a two-point exponent, which nothing
    tests (its ``quality`` has no degrees of freedom)."""
    n, y, e = (np.asarray(a, float) for a in (n, y, y_err))
    ok = np.isfinite(y) & (y > 0) & np.isfinite(n) & (n > 0)
    n, y, e = n[ok], y[ok], e[ok]
    if len(set(n.tolist())) < max(min_sizes, 2):
        raise ValueError(
            f"a size law needs values at {max(min_sizes, 2)} sizes or more, got {len(set(n))}"
        )
    lerr = e / y if np.all(np.isfinite(e) & (e > 0)) else None
    basis = np.column_stack([np.ones(len(n)), np.log(n)])
    c, cov, chi2 = weighted_linear_fit(basis, np.log(y), lerr)
    dof = len(n) - 2 if lerr is not None else 0
    x, err = float(c[1]), float(np.sqrt(cov[1, 1]))
    return SizeLaw(n, y, e, x, err, fit_quality(chi2, dof), predicted)


def spread_err(std: float, count: int) -> float:
    """Standard error of a sample standard deviation of ``count`` normal values."""
    return float(std / np.sqrt(2 * (count - 1))) if count >= 2 else float("nan")
