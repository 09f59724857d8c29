"""The stability rows' calibration (issue 22 section 5) on synthetic per-pile fields whose
cells share one offset per pile (strongly correlated plaquettes): the pile-bootstrap
error of the surface mean of Y is the true scatter of that mean over independent
ensembles (the plaquettes' own errors are far smaller), and the share of cells beyond
2 sigma of Y = 1 is calibrated: a null with correlated cells that the per-cell count
calls "differs" is not rejected, a real excess is."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taichipile.analysis import calibrated as cal
from taichipile.analysis.fits import REJECT_P
from taichipile.figures import perpile

PHI = 0.45


def _y_fields(y, offsets, noise, rng) -> perpile.PileFields:
    """Per-pile fields whose stress gives each pile Y = y + its offset + noise in every
    cell (P = 1, principal axes along x and z: Y of the mean tensor is the mean Y)."""
    piles, cells = len(offsets), len(y)
    Y = y[None, :] + offsets[:, None] + rng.normal(0.0, noise, (piles, cells))
    R = Y * math.sin(PHI)
    stress = np.stack([1.0 - R, np.zeros_like(R), 1.0 + R], axis=-1)
    z = np.zeros((piles, 0))
    return perpile.PileFields(
        point="p", mu=1.0, n=100, phi=PHI, psi_S=np.linspace(0.3, 1.0, cells),
        psi=np.zeros((piles, cells)), psi_of_mean=np.zeros(cells),
        psi_err=np.full(cells, 0.01), base_S=np.zeros(0), base=z, axis_z={}, axis={},
        floor_stress=np.zeros((piles, 1, 4)), pile_phi=np.full(piles, PHI),
        pile_apex=np.full(piles, 30.0), pile_density=np.full(piles, 0.25),
        floor_coverage=np.ones(1), g=0.001, psi_stress=stress,
    )  # fmt: skip


def _per_cell_sem(f: perpile.PileFields) -> np.ndarray:
    s = f.psi_stress
    Y = np.sqrt(0.25 * (s[..., 2] - s[..., 0]) ** 2 + s[..., 1] ** 2) / math.sin(PHI)
    return Y.std(axis=0, ddof=1) / math.sqrt(len(Y))


def test_y_of_the_fields_is_the_mean_y_and_its_replicates_scatter_about_it():
    rng = np.random.default_rng(1)
    f = _y_fields(np.full(12, 1.0), rng.normal(0, 0.05, 40), 0.01, rng)
    observed, reps = perpile.y_replicates(f, resamples=400)
    s = f.psi_stress
    by_hand = (s[..., 2] - s[..., 0]).mean(axis=0) / 2 / math.sin(PHI)  # P = 1
    np.testing.assert_allclose(observed, by_hand, rtol=1e-12)
    assert reps.shape == (400, 12)
    np.testing.assert_allclose(reps.std(axis=0, ddof=1), _per_cell_sem(f), rtol=0.15)


def test_the_surface_mean_of_y_carries_the_true_scatter_of_the_window_mean():
    y = np.full(40, 1.05)
    means, boot, diagonal = [], [], []
    for seed in range(30):
        rng = np.random.default_rng(100 + seed)
        f = _y_fields(y, rng.normal(0, 0.05, 60), 0.005, rng)
        mean, err, cells = perpile.window_mean_bootstrap(
            f, np.ones(40), quantity="Y", resamples=300, seed=seed
        )
        means.append(mean)
        boot.append(err)
        e = _per_cell_sem(f)[f.psi_S > 0.8]
        diagonal.append(math.sqrt(np.sum(e**2)) / len(e))  # the plaquettes' error
    assert cells == int(np.sum(f.psi_S > 0.8)) >= 10
    true = float(np.std(means, ddof=1))
    assert np.mean(boot) == pytest.approx(true, rel=0.35)
    assert np.mean(diagonal) < 0.4 * true  # the cells taken as independent


def test_a_null_with_correlated_cells_is_not_rejected_by_the_calibrated_share():
    rng = np.random.default_rng(7)
    piles = 60
    b = rng.normal(0.0, 0.05, piles)
    b = b - b.mean() + 2.3 * b.std(ddof=1) / math.sqrt(piles)  # the mean 2.3 errors up
    f = _y_fields(np.ones(40), b, 0.003, rng)
    observed, reps = perpile.y_replicates(f, resamples=2000)
    diagonal = float(np.mean((observed - 1) / _per_cell_sem(f) > 2))
    assert diagonal > 0.5  # the per-cell count: "differs" (beyond 5%) by far
    t = cal.bootstrap_exceedance(observed, reps)
    assert t.share > 0.5 and t.p > 3 * REJECT_P and not t.rejected
    assert t.null_median < 0.05  # most ensembles put no cell beyond 2 sigma


def test_a_real_excess_over_y_1_is_rejected_by_the_calibrated_share():
    rng = np.random.default_rng(8)
    y = np.where(np.arange(40) % 4 == 0, 1.1, 0.9)  # a quarter of the cells above 1
    f = _y_fields(y, np.zeros(60), 0.05, rng)
    observed, reps = perpile.y_replicates(f, resamples=2000)
    t = cal.bootstrap_exceedance(observed, reps)
    assert t.rejected and t.share >= 0.2
    assert t.mean_excess == pytest.approx(np.mean(np.maximum(observed - 1, 0)))
    assert t.excess == pytest.approx(t.share - t.null_median)
