"""chi^2 tests over correlated cells, calibrated by resampling piles (issue 22 section 5).

Plaquettes and rows of one pile are correlated (a force chain crosses several), so
the sum of squared pulls over cells with diagonal errors does not follow the chi^2
law of its cell count: it rejects a right model far too often. Here the null
distribution of that same statistic comes from the piles themselves: a **pile
bootstrap** (for a measured field against a model: resampled ensembles about their own
mean) or a **label shuffle** (for two ensembles: the piles' labels permuted). Every
test reports an effect size beside its p-value: the rms difference over cells, and
that relative to the rms of the reference field.

The collapse of curves across heights (:func:`taichipile.analysis.stress.collapse`: the
scatter of the rows about their weighted mean curve) is calibrated the same way
(:func:`collapse_chi2`): its null is the same scatter of bootstrap ensembles' deviations
from the measured curves. A covariance between cells needs every cell in every bootstrap
ensemble: :func:`filled_in_every_pile` names the cells that guarantees it. A count of
per-cell tests (the share of cells beyond 2 sigma of a bound) is calibrated by the same
bootstrap (:func:`bootstrap_exceedance`).

It works on plain arrays ``(piles, cells)`` (NaN: a cell a pile does not cover).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .fits import REJECT_P, FitQuality, fit_quality
from .stress import Collapse, Curves, collapse

N_RESAMPLES = 2000


@dataclass(frozen=True)
class CalibratedChi2:
    """A diagonal chi^2 over ``cells`` and its calibrated ``p`` (the share of resampled
    statistics at least as large, counting the observed one); ``p_naive`` is what the
    chi^2 law of ``cells`` degrees of freedom would say; ``rms`` the rms difference over
    cells and ``relative`` that over the rms of the reference."""

    chi2: float
    cells: int
    p: float
    p_naive: float
    rms: float
    relative: float
    resamples: int

    @property
    def p_text(self) -> str:
        """The calibrated p, or its bound where no resample reached the statistic (two
        digits, more where two would round it up to the rejection threshold).

        >>> CalibratedChi2(9.0, 3, 2 / 2001, 0.03, 0.1, 0.1, 2000).p_text
        '0.0009995'
        """
        return _p_text(self.p, self.resamples)

    def quality(self, n_params: int = 0) -> CalibratedQuality:
        """This test as a fit quality over cells - ``n_params`` dof, its p the calibrated
        one (what a verdict reads)."""
        dof = self.cells - n_params
        return CalibratedQuality(self.chi2 / dof if dof > 0 else math.nan, dof, self.p, self.p_text)

    def text(self) -> str:
        return (
            f"chi2 = {self.chi2:.3g} over {self.cells} cells, calibrated p = {self.p_text} "
            f"({self.resamples} resamples; the chi2 law would say {self.p_naive:.2g}); "
            f"rms difference {self.rms:.3g} ({100 * self.relative:.1f}% of the field)"
        )


def _p_text(p: float, resamples: int) -> str:
    floor = 1 / (1 + resamples)
    if p <= floor * (1 + 1e-9):
        return f"< {2 * floor:.1g}"
    digits = 2
    while p < REJECT_P <= float(f"{p:.{digits}g}") and digits < 6:
        digits += 1
    return f"{p:.{digits}g}"


@dataclass(frozen=True)
class CalibratedQuality(FitQuality):
    """A fit quality whose p is a calibrated one (``p_text``: its value or its bound)."""

    p_text: str = ""

    def text(self) -> str:
        if not self.known:
            return super().text()
        p = self.p_text if self.p_text.startswith("<") else f"= {self.p_text}"
        return f"chi2/dof = {self.chi2_dof:.2g} over {self.dof} dof, calibrated p {p}"


def _mean_sem(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    count = np.sum(np.isfinite(a), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.nanmean(a, axis=0)
        sem = np.nanstd(a, axis=0, ddof=1) / np.sqrt(count)
    return mean, sem


def _naive_p(chi2: float, dof: int) -> float:
    from scipy.stats import chi2 as chi2_dist

    return float(chi2_dist.sf(chi2, dof))


def bootstrap_chi2(
    per_pile: np.ndarray,
    model: np.ndarray,
    resamples: int = N_RESAMPLES,
    seed: int = 0,
) -> CalibratedChi2:
    """A measured field (``per_pile``: (piles, cells)) against ``model`` (cells,).

    The statistic is sum over cells of ((mean - model) / sem)^2; its null distribution
    is that of the same sum for bootstrap ensembles (piles drawn with replacement)
    about the measured mean, which keeps every correlation between cells.
    """
    a = np.asarray(per_pile, dtype=float)
    m = np.asarray(model, dtype=float)
    if a.ndim != 2 or a.shape[1] != m.shape[0]:
        raise ValueError(f"per_pile {a.shape} and model {m.shape} do not match (piles, cells)")
    if a.shape[0] < 3:
        raise ValueError(f"a calibrated test needs at least 3 piles, got {a.shape[0]}")
    mean, sem = _mean_sem(a)
    use = np.isfinite(mean) & np.isfinite(sem) & (sem > 0) & np.isfinite(m)
    if not use.any():
        raise ValueError("no cell has a model value and an error bar")
    a, mean, sem, m = a[:, use], mean[use], sem[use], m[use]
    chi2 = float(np.sum(((mean - m) / sem) ** 2))
    rng = np.random.default_rng(seed)
    n = a.shape[0]
    null = np.empty(resamples)
    for k in range(resamples):
        b = a[rng.integers(0, n, n)]
        mb, sb = _mean_sem(b)
        ok = np.isfinite(mb) & np.isfinite(sb) & (sb > 0)
        null[k] = np.sum(((mb[ok] - mean[ok]) / sb[ok]) ** 2)
    return _result(chi2, null, mean - m, m)


def shuffle_chi2(
    first: np.ndarray, second: np.ndarray, resamples: int = N_RESAMPLES, seed: int = 0
) -> CalibratedChi2:
    """Two ensembles (piles, cells) of the same cells: sum of squared differences of
    their means over the combined standard errors, calibrated by permuting labels."""
    a, b = np.asarray(first, dtype=float), np.asarray(second, dtype=float)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
        raise ValueError(f"ensembles {a.shape} and {b.shape} do not share their cells")
    if min(a.shape[0], b.shape[0]) < 2:
        raise ValueError("a shuffle test needs at least 2 piles in each ensemble")

    def stat(x: np.ndarray, y: np.ndarray) -> tuple[float, np.ndarray]:
        mx, sx = _mean_sem(x)
        my, sy = _mean_sem(y)
        e = np.hypot(sx, sy)
        ok = np.isfinite(mx) & np.isfinite(my) & np.isfinite(e) & (e > 0)
        return float(np.sum(((mx[ok] - my[ok]) / e[ok]) ** 2)), ok

    chi2, ok = stat(a, b)
    pooled = np.concatenate([a, b])
    rng = np.random.default_rng(seed)
    null = np.empty(resamples)
    for k in range(resamples):
        idx = rng.permutation(len(pooled))
        null[k] = stat(pooled[idx[: len(a)]], pooled[idx[len(a) :]])[0]
    mean_a, _ = _mean_sem(a)
    mean_b, _ = _mean_sem(b)
    return _result(chi2, null, (mean_a - mean_b)[ok], mean_b[ok], cells=int(ok.sum()))


def _result(chi2, null, diff, ref, cells: int | None = None) -> CalibratedChi2:
    cells = len(diff) if cells is None else cells
    rms = float(np.sqrt(np.mean(np.square(diff))))
    ref_rms = float(np.sqrt(np.mean(np.square(ref))))
    return CalibratedChi2(
        chi2=chi2,
        cells=cells,
        p=float((1 + np.sum(null >= chi2)) / (1 + len(null))),
        p_naive=_naive_p(chi2, cells),
        rms=rms,
        relative=rms / ref_rms if ref_rms > 0 else math.nan,
        resamples=len(null),
    )


@dataclass(frozen=True)
class RowMean:
    """A weighted mean over rows, quoted only where the rows agree with a constant:
    ``value`` +- ``err`` (NaN when ``quality`` rejects constancy)."""

    value: float
    err: float
    quality: FitQuality

    @property
    def quotable(self) -> bool:
        return self.quality.known and not self.quality.rejected


def constant_mean(values, errors) -> RowMean:
    """The weighted mean of per-row values, or NaN where their constancy is rejected.

    >>> constant_mean([1.0, 1.02, 0.99], [0.02, 0.02, 0.02]).quotable
    True
    >>> constant_mean([1.0, 1.5, 0.5], [0.02, 0.02, 0.02]).value
    nan
    """
    v, e = np.asarray(values, dtype=float), np.asarray(errors, dtype=float)
    ok = np.isfinite(v) & np.isfinite(e) & (e > 0)
    v, e = v[ok], e[ok]
    if len(v) < 2:
        return RowMean(math.nan, math.nan, fit_quality(math.nan, 0))
    w = 1 / e**2
    mean = float(np.sum(w * v) / np.sum(w))
    q = fit_quality(float(np.sum(w * (v - mean) ** 2)) / (len(v) - 1), len(v) - 1)
    if q.rejected:
        return RowMean(math.nan, math.nan, q)
    return RowMean(mean, float(1 / math.sqrt(np.sum(w))), q)


def row_mean(
    per_pile, resamples: int = N_RESAMPLES, seed: int = 0
) -> tuple[RowMean, CalibratedChi2]:
    """The weighted mean over rows of per-pile values ``per_pile`` (piles, rows), with
    its constancy calibrated by a pile bootstrap (:func:`bootstrap_chi2` of the rows
    against their weighted mean, rows - 1 degrees of freedom quoted) and its error the
    bootstrap spread of the same weighted mean (the rows of one pile are correlated, so
    1/sqrt(sum w) would understate it). ``value`` and ``err`` are NaN where the
    calibrated constancy is rejected (p < REJECT_P)."""
    a = np.asarray(per_pile, dtype=float)
    mean, sem = _mean_sem(a)
    ok = np.isfinite(mean) & np.isfinite(sem) & (sem > 0)
    a, mean, sem = a[:, ok], mean[ok], sem[ok]
    if a.shape[1] < 2:
        raise ValueError(f"a mean over rows needs at least 2 rows with errors, got {a.shape[1]}")
    w = 1 / sem**2
    value = float(np.sum(w * mean) / np.sum(w))
    flat = bootstrap_chi2(a, np.full(a.shape[1], value), resamples, seed)
    rng = np.random.default_rng(seed)
    n = a.shape[0]
    boot = [
        np.sum(w * np.nanmean(a[rng.integers(0, n, n)], axis=0)) / np.sum(w)
        for _ in range(resamples)
    ]
    dof = a.shape[1] - 1
    quality = FitQuality(flat.chi2 / dof, dof, flat.p)
    if quality.rejected:
        return RowMean(math.nan, math.nan, quality), flat
    return RowMean(value, float(np.std(boot, ddof=1)), quality), flat


def covariance_chi2(residual, replicates, n_params: int = 0) -> FitQuality:
    """A chi^2 test with the full covariance between cells: ``residual`` (cells,) of the
    measured statistic against a model, ``replicates`` (resamples, cells) the same
    statistic on bootstrap ensembles (their covariance is the statistic's); chi^2 =
    r C^-1 r over cells - ``n_params`` degrees of freedom (the pseudo-inverse where C is
    singular)."""
    r = np.asarray(residual, dtype=float)
    b = np.asarray(replicates, dtype=float)
    if b.ndim != 2 or b.shape[1] != r.shape[0]:
        raise ValueError(f"replicates {b.shape} and residual {r.shape} do not share cells")
    if b.shape[0] <= b.shape[1]:
        raise ValueError(f"{b.shape[0]} replicates cannot estimate a {b.shape[1]}-cell covariance")
    if not (np.all(np.isfinite(b)) and np.all(np.isfinite(r))):
        raise ValueError("a cell has no value in some bootstrap ensembles or no residual")
    cov = np.cov(b, rowvar=False)
    chi2 = float(r @ np.linalg.pinv(cov) @ r)
    dof = len(r) - n_params
    return fit_quality(chi2 / dof if dof > 0 else math.nan, dof)


def bootstrap_means(per_pile, resamples: int = N_RESAMPLES, seed: int = 0) -> np.ndarray:
    """The means over piles of ``resamples`` bootstrap ensembles (piles drawn with
    replacement) of ``per_pile`` (piles, ...): (resamples, ...).

    >>> bootstrap_means(np.ones((5, 2)), resamples=3).shape
    (3, 2)
    """
    a = np.asarray(per_pile, dtype=float)
    n = a.shape[0]
    rng = np.random.default_rng(seed)
    weights = np.stack([np.bincount(rng.integers(0, n, n), minlength=n) for _ in range(resamples)])
    return (weights @ a.reshape(n, -1) / n).reshape((resamples, *a.shape[1:]))


def filled_in_every_pile(per_pile) -> np.ndarray:
    """Cells (the axes after the first and before the last of ``per_pile`` (piles, ...,
    components)) where every pile has a non-zero value: only there is a bootstrap
    ensemble's mean defined in every resample (an angle of a zero tensor is not), so a
    covariance between cells is estimated over these cells and no others.

    >>> filled_in_every_pile(np.array([[[1.0], [0.0]], [[2.0], [3.0]]])).tolist()
    [True, False]
    """
    a = np.asarray(per_pile, dtype=float)
    return np.all(np.any(np.isfinite(a) & (a != 0), axis=-1), axis=0)


@dataclass(frozen=True)
class CalibratedCollapse:
    """The collapse of curves across heights (``observed``) and its calibrated test:
    ``test.chi2`` the scatter about the mean curve over ``test.cells`` degrees of
    freedom, ``test.p`` its calibrated p; ``excess`` the spread across heights beyond
    the error bars [the curves' unit], ``relative`` that over the rms of the mean curve;
    ``incomplete`` the bootstrap ensembles with a cell left empty (their curves lose it)."""

    observed: Collapse
    test: CalibratedChi2
    excess: float
    relative: float
    incomplete: int

    def text(self) -> str:
        return (
            f"scatter about the mean curve chi2 = {self.test.chi2:.4g} over {self.test.cells:g} "
            f"dof, calibrated p = {self.test.p_text} ({self.test.resamples} pile-bootstrap "
            f"ensembles; the chi2 law would say {self.test.p_naive:.2g}); excess spread "
            f"{self.excess:.3g} ({100 * self.relative:.0f}% of the mean curve's rms)"
        )


def collapse_chi2(curves: Curves, replicates, angle: bool | None = None) -> CalibratedCollapse:
    """The collapse of ``curves`` (:func:`~taichipile.analysis.stress.collapse`; values
    and errors from the whole ensemble) calibrated by ``replicates`` (resamples, rows,
    columns): the same curves' values on bootstrap ensembles of piles.

    Under the hypothesis that the rows are one function f(S), the measured curves are
    f plus noise, and f drops out of the scatter about the weighted mean curve; the null
    is that scatter of each ensemble's deviations from the measured curves, with the
    measured errors (fixed: the statistic is the report's quadratic form), which keeps
    every correlation between rows and cells. ``angle`` (default: Psi curves): the
    deviations are wrapped to (-pi/2, pi/2]. Resampling the error bars is left out, so
    the test is of the chi2 the report quotes; the interpolation of a curved f onto the
    common S grid adds to the measured scatter what the null does not hold (small where
    the rows' S spacing is fine).
    """
    reps = np.asarray(replicates, dtype=float)
    if reps.ndim != 3 or reps.shape[1:] != curves.value.shape:
        raise ValueError(f"replicates {reps.shape} do not match the curves {curves.value.shape}")
    angle = curves.name == "psi" if angle is None else angle
    obs = collapse(curves)
    if not np.isfinite(obs.chi2_dof):
        raise ValueError("the curves have no error bars: no collapse chi2 to calibrate")
    dev = reps - curves.value
    if angle:
        dev = (dev + np.pi / 2) % np.pi - np.pi / 2
    null = np.empty(len(reps))
    incomplete = 0
    for k, d in enumerate(dev):
        incomplete += bool(np.any(np.isfinite(curves.value) & ~np.isfinite(d)))
        c = collapse(Curves(curves.name, curves.z, curves.row, curves.S, d, curves.err, 0))
        null[k] = c.chi2
    chi2 = obs.chi2
    excess = float(obs.rms * math.sqrt(max(0.0, 1.0 - 1.0 / obs.chi2_dof)))
    mean = obs.mean if obs.mean is not None else np.full(1, np.nan)
    ref = float(np.sqrt(np.nanmean(np.square(mean))))
    test = CalibratedChi2(
        chi2=chi2,
        cells=int(obs.dof),
        p=float((1 + np.sum(null >= chi2)) / (1 + len(null))),
        p_naive=_naive_p(chi2, int(obs.dof)),
        rms=excess,
        relative=excess / ref if ref > 0 else math.nan,
        resamples=len(null),
    )
    return CalibratedCollapse(obs, test, excess, test.relative, incomplete)


def bootstrap_residual_chi2(
    residual, err, replicates, observed, angle: bool = False, reference=None
) -> CalibratedChi2:
    """A fitted model's diagonal chi^2, sum over cells of (``residual`` / ``err``)^2 with
    the measured errors, calibrated by a pile bootstrap: its null is the same sum of the
    bootstrap ensembles' deviations from the measured values (``replicates`` (resamples,
    cells) against ``observed`` (cells,)), errors held fixed, which keeps every
    correlation between cells and needs no inverse of their covariance. The fitted
    parameters absorb part of the residual and none of the deviations, so the test is
    conservative by about their number of cells. ``angle``: deviations wrapped to
    (-pi/2, pi/2]. Effect size: the rms residual, relative to the rms of ``reference``
    (default ``observed``)."""
    r, e = np.asarray(residual, dtype=float), np.asarray(err, dtype=float)
    reps, obs = np.asarray(replicates, dtype=float), np.asarray(observed, dtype=float)
    if reps.ndim != 2 or reps.shape[1] != r.shape[0] or obs.shape != r.shape or e.shape != r.shape:
        raise ValueError(
            f"residual {r.shape}, err {e.shape}, observed {obs.shape} and replicates "
            f"{reps.shape} do not share their cells"
        )
    if not (np.all(np.isfinite(reps)) and np.all(np.isfinite(r)) and np.all(e > 0)):
        raise ValueError("a cell has no value in some bootstrap ensembles, or no error bar")
    dev = reps - obs
    if angle:
        dev = (dev + np.pi / 2) % np.pi - np.pi / 2
    null = np.sum((dev / e) ** 2, axis=1)
    ref = obs if reference is None else np.asarray(reference, dtype=float)
    return _result(float(np.sum((r / e) ** 2)), null, r, ref)


@dataclass(frozen=True)
class CalibratedShare:
    """The share of ``cells`` whose value exceeds a bound by more than ``sigmas`` of their
    own bootstrap errors (per-cell tests), and its calibrated ``p``: the share of
    bootstrap ensembles whose deviations from the measured values exceed ``sigmas`` errors
    in at least as many cells, counting the observed one. That is the share's
    distribution were every cell at the bound (the least favourable case of "value <=
    bound everywhere"), with the correlations between cells of the piles themselves; the
    per-cell tests of correlated cells fail together, so their count is far wider than a
    binomial one. ``null_median``, ``null_p95``: that distribution's median and 95th
    percentile; effect sizes: ``excess`` the share beyond the null's median, and
    ``mean_excess`` the mean over cells of max(value - bound, 0)."""

    share: float
    cells: int
    p: float
    null_median: float
    null_p95: float
    mean_excess: float
    sigmas: float
    resamples: int
    bound: float = 1.0

    @property
    def p_text(self) -> str:
        return _p_text(self.p, self.resamples)

    @property
    def excess(self) -> float:
        return self.share - self.null_median

    @property
    def rejected(self) -> bool:
        return self.p < REJECT_P

    def text(self) -> str:
        p = self.p_text if self.p_text.startswith("<") else f"= {self.p_text}"
        return (
            f"{100 * self.share:.1f}% of {self.cells} cells beyond {self.sigmas:g}\u03c3 of "
            f"their bootstrap errors, calibrated p {p} (were every cell at {self.bound:g}: median "
            f"{100 * self.null_median:.1f}%, 95th percentile {100 * self.null_p95:.1f}%; "
            f"{self.resamples} resamples); mean excess over {self.bound:g}: "
            f"{self.mean_excess:.3g}"
        )


def bootstrap_exceedance(
    observed, replicates, bound: float = 1.0, sigmas: float = 2.0
) -> CalibratedShare:
    """:class:`CalibratedShare` of measured values ``observed`` (cells,) against ``bound``,
    with ``replicates`` (resamples, cells) the same values of bootstrap ensembles (their
    spread the cells' errors).

    >>> reps = 1.0 + np.random.default_rng(0).normal(0, 0.1, (400, 5))
    >>> t = bootstrap_exceedance(np.ones(5), reps)
    >>> t.share, t.p
    (0.0, 1.0)
    """
    obs, reps = np.asarray(observed, dtype=float), np.asarray(replicates, dtype=float)
    if reps.ndim != 2 or reps.shape[1:] != obs.shape:
        raise ValueError(f"replicates {reps.shape} and observed {obs.shape} do not share cells")
    if reps.shape[0] < 2:
        raise ValueError(f"a calibrated share needs at least 2 replicates, got {reps.shape[0]}")
    err = np.std(reps, axis=0, ddof=1)
    if not (np.all(np.isfinite(reps)) and np.all(np.isfinite(obs)) and np.all(err > 0)):
        raise ValueError("a cell has no value in some bootstrap ensembles, or no spread")
    share = float(np.mean((obs - bound) / err > sigmas))
    null = np.mean((reps - obs) / err > sigmas, axis=1)
    return CalibratedShare(
        share=share,
        cells=len(obs),
        p=float((1 + np.sum(null >= share)) / (1 + len(null))),
        null_median=float(np.median(null)),
        null_p95=float(np.quantile(null, 0.95)),
        mean_excess=float(np.mean(np.maximum(obs - bound, 0.0))),
        sigmas=float(sigmas),
        resamples=len(null),
        bound=float(bound),
    )
