"""Calibrated chi^2 over correlated cells (issue 22 section 5): under a true model the
calibrated p is uniform where the naive chi^2 law rejects far too often; a wrong model
and two different ensembles are rejected; a mean over rows only where they agree."""

from __future__ import annotations

import numpy as np
import pytest

from taichipile.analysis.calibrated import (
    bootstrap_chi2,
    bootstrap_means,
    bootstrap_residual_chi2,
    collapse_chi2,
    constant_mean,
    covariance_chi2,
    filled_in_every_pile,
    row_mean,
    shuffle_chi2,
)
from taichipile.analysis.stress import Curves

CELLS = 24


def _ensemble(rng, piles, shift=0.0, common=1.0):
    """Per-pile fields whose cells share a common mode (like a force chain crossing
    several plaquettes) besides their own noise."""
    truth = np.linspace(1.0, 2.0, CELLS) + shift
    mode = rng.normal(0, common, (piles, 1)) * np.sin(np.linspace(0, 3, CELLS))
    return truth, truth + mode + rng.normal(0, 0.3, (piles, CELLS))


def test_the_bootstrap_is_calibrated_where_the_chi2_law_is_not():
    rng = np.random.default_rng(11)
    cal, naive = [], []
    for k in range(120):
        truth, a = _ensemble(rng, 40)
        r = bootstrap_chi2(a, truth, resamples=300, seed=k)
        cal.append(r.p)
        naive.append(r.p_naive)
    cal, naive = np.array(cal), np.array(naive)
    assert np.mean(naive < 0.05) > 0.12  # the diagonal chi2 law rejects a true model
    assert np.mean(cal < 0.05) < 0.15  # the calibrated test does so about 5% of the time
    assert np.mean(cal < 0.5) == pytest.approx(0.5, abs=0.15)


def test_a_wrong_model_is_rejected_with_its_effect_size():
    rng = np.random.default_rng(2)
    truth, a = _ensemble(rng, 60, common=0.2)
    r = bootstrap_chi2(a, truth + 0.5, resamples=500)
    assert r.p < 0.01
    assert r.rms == pytest.approx(0.5, abs=0.1)
    assert r.relative == pytest.approx(r.rms / np.sqrt(np.mean((truth + 0.5) ** 2)))


def test_label_shuffles_call_equal_ensembles_equal_and_different_ones_different():
    rng = np.random.default_rng(5)
    ps = []
    for k in range(60):
        _, a = _ensemble(rng, 20)
        _, b = _ensemble(rng, 20)
        ps.append(shuffle_chi2(a, b, resamples=200, seed=k).p)
    assert np.mean(np.array(ps) < 0.05) < 0.15
    _, a = _ensemble(rng, 30, common=0.2)
    _, b = _ensemble(rng, 30, shift=0.4, common=0.2)
    assert shuffle_chi2(a, b, resamples=500).p < 0.01


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError, match="do not match"):
        bootstrap_chi2(np.ones((5, 3)), np.ones(4))
    with pytest.raises(ValueError, match="at least 3 piles"):
        bootstrap_chi2(np.ones((2, 3)), np.ones(3))
    with pytest.raises(ValueError, match="share their cells"):
        shuffle_chi2(np.ones((5, 3)), np.ones((5, 4)))


def test_a_mean_over_rows_only_where_they_are_constant():
    m = constant_mean([1.0, 1.02, 0.98, 1.01], [0.02] * 4)
    w = 1 / 0.02**2
    assert m.quotable and m.value == pytest.approx(1.0025)
    assert m.err == pytest.approx(1 / np.sqrt(4 * w))
    bad = constant_mean([1.0, 1.3, 0.7], [0.02] * 3)
    assert not bad.quotable and np.isnan(bad.value) and bad.quality.rejected


def test_rows_sharing_one_offset_per_pile_are_constant_once_calibrated():
    """Constant rows whose piles each carry one offset shared by every row (a strongly
    correlated column), its mean over piles set at 2 standard errors: the diagonal
    constancy test is fine here, but the weighted mean's error 1/sqrt(sum w) ignores the
    shared offset; the bootstrap error sees it (about sqrt(rows) times larger). A tilt
    across rows, beyond the shared offset, is rejected by both."""
    rng = np.random.default_rng(11)
    piles, rows = 80, 12
    b = rng.normal(0, 0.1, piles)
    flat = 0.8 + b[:, None] + rng.normal(0, 0.01, (piles, rows))
    m, t = row_mean(flat, resamples=500)
    assert m.quotable and t.p > 0.01
    mean, sem = flat.mean(0), flat.std(0, ddof=1) / np.sqrt(piles)
    naive = constant_mean(mean, sem)
    assert m.value == pytest.approx(naive.value, rel=1e-12)
    assert m.err > 2.5 * naive.err  # the shared offset counted once, not 12 times
    assert m.err == pytest.approx(b.std(ddof=1) / np.sqrt(piles), rel=0.25)
    tilted = flat + np.linspace(-0.1, 0.1, rows)[None, :]
    mt, tt = row_mean(tilted)  # 2000 resamples: p can reach below REJECT_P
    assert not mt.quotable and np.isnan(mt.value) and tt.p < 1e-3


def test_the_full_covariance_passes_a_right_model_the_diagonal_rejects():
    """One offset per pile shared by 30 cells, its mean at 2 standard errors: the
    diagonal chi^2 (30 x 4) rejects the true model, the full covariance (about 4 over
    30 dof) does not; a model off by a tilt is rejected by both."""
    rng = np.random.default_rng(2)
    piles, cells = 100, 30
    b = rng.normal(0, 0.1, piles)
    b = b - b.mean() + 2.0 * b.std(ddof=1) / np.sqrt(piles)
    a = 1.0 + b[:, None] + rng.normal(0, 0.01, (piles, cells))
    mean = a.mean(0)
    reps = np.array([a[rng.integers(0, piles, piles)].mean(0) for _ in range(600)])
    sem = a.std(0, ddof=1) / np.sqrt(piles)
    diag = np.sum(((mean - 1.0) / sem) ** 2)
    assert diag > 100
    full = covariance_chi2(mean - 1.0, reps)
    assert not full.rejected and full.chi2_dof < 2
    tilt = np.linspace(-0.05, 0.05, cells)
    assert covariance_chi2(mean - 1.0 - tilt, reps).rejected
    with pytest.raises(ValueError, match="cannot estimate"):
        covariance_chi2(mean - 1.0, reps[:10])


# ------------------------------------------------------------------ the collapse
def _rows_of_curves(rng, piles, tilt=0.0, common=0.05, rows=6, cols=9):
    """Per-pile curves on ``rows`` rows, each row its own S spacing (as rows at different
    depths have), the truth one linear f(S) = 0.6 S for every row (it interpolates
    exactly) plus ``tilt`` times the row index; each pile carries one offset per row
    shared by the row's cells (a force chain along the row), besides its own noise: a
    common offset of all rows would drop out of the scatter about the mean curve, one per
    row does not, and makes the cells of a row move together."""
    S = np.stack([np.linspace(0.0, 1.0 - 0.05 * k, cols) for k in range(rows)])
    truth = 0.6 * S + tilt * np.arange(rows)[:, None]
    shared = rng.normal(0, common, (piles, rows, 1)) * (0.5 + S)[None]
    return S, truth[None] + shared + rng.normal(0, 0.02, (piles, rows, cols))


def _curves_of(S, per_pile):
    n = len(per_pile)
    value = per_pile.mean(axis=0)
    err = per_pile.std(axis=0, ddof=1) / np.sqrt(n)
    # the rows' curves on both sides of the axis, as collapse() folds them (even here)
    S2 = np.concatenate([-S[:, :0:-1], S], axis=1)
    v2 = np.concatenate([value[:, :0:-1], value], axis=1)
    e2 = np.concatenate([err[:, :0:-1], err], axis=1)
    rows = len(S)
    return Curves("s_zz", np.arange(1.0, rows + 1), np.arange(rows), S2, v2, e2, n), (
        lambda reps: np.concatenate([reps[:, :, :0:-1], reps], axis=2)
    )


def test_the_collapse_chi2_is_calibrated_where_its_chi2_law_is_not():
    """Rows that are one function of S, correlated through a per-pile offset: the chi2
    law of the scatter about the mean curve rejects far too often, the pile bootstrap
    about 5% of the time; rows that differ by a tilt are rejected, with their excess
    spread about the tilt's spread across rows."""
    rng = np.random.default_rng(4)
    cal_p, naive = [], []
    for k in range(40):
        S, a = _rows_of_curves(rng, 60)
        curves, mirror = _curves_of(S, a)
        reps = mirror(bootstrap_means(a, resamples=200, seed=k))
        t = collapse_chi2(curves, reps)
        cal_p.append(t.test.p)
        naive.append(t.test.p_naive)
    cal_p, naive = np.array(cal_p), np.array(naive)
    assert np.mean(naive < 0.05) > 0.12
    assert np.mean(cal_p < 0.05) < 0.15
    assert np.mean(cal_p < 0.5) == pytest.approx(0.5, abs=0.2)
    S, a = _rows_of_curves(rng, 60, tilt=0.05)
    curves, mirror = _curves_of(S, a)
    t = collapse_chi2(curves, mirror(bootstrap_means(a, resamples=500)))
    assert t.test.p < 0.01 and t.incomplete == 0
    spread = np.std(0.05 * np.arange(6), ddof=1)  # the tilt's spread across rows
    assert t.excess == pytest.approx(spread, rel=0.3)


def test_the_fitted_residual_chi2_is_calibrated_and_its_null_is_the_deviations():
    """A true model over correlated cells: the chi2 law rejects, the calibrated p does
    not; the null is the sum over cells of the deviations' squares (checked by hand)."""
    rng = np.random.default_rng(8)
    piles, cells = 80, 20
    b = rng.normal(0, 0.1, piles)
    b = b - b.mean() + 2.0 * b.std(ddof=1) / np.sqrt(piles)
    a = 1.0 + b[:, None] + rng.normal(0, 0.01, (piles, cells))
    mean, sem = a.mean(0), a.std(0, ddof=1) / np.sqrt(piles)
    reps = bootstrap_means(a, resamples=400, seed=1)
    t = bootstrap_residual_chi2(mean - 1.0, sem, reps, mean)
    assert t.p_naive < 1e-6 and t.p > 0.01
    null = np.sum(((reps - mean) / sem) ** 2, axis=1)
    assert t.p == pytest.approx((1 + np.sum(null >= t.chi2)) / 401)
    off = bootstrap_residual_chi2(mean - 1.0 + np.linspace(-0.1, 0.1, cells), sem, reps, mean)
    assert off.p < 0.01
    with pytest.raises(ValueError, match="no value in some bootstrap"):
        bootstrap_residual_chi2(mean - 1.0, sem, np.where(reps > 2, np.nan, reps) * np.nan, mean)


def test_cells_filled_in_every_pile():
    a = np.ones((4, 3, 2))
    a[2, 1] = 0.0  # one pile leaves cell 1 empty
    a[:, 2, 0] = 0.0  # cell 2 has one component zero everywhere, the other not
    assert filled_in_every_pile(a).tolist() == [True, False, True]
