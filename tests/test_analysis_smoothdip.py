"""The layout-free dip (issue 22 section 3): the kernel estimate against a direct
convolution, a flat floor reads no dip, a planted dip is recovered, and a grown pile's
folded profile carries the floor's load that the cell profiles report."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import taichipile as tp
from taichipile.analysis import base_pressure
from taichipile.analysis.smoothdip import (
    PileDip,
    ensemble_dip,
    folded_dip,
    pile_dip,
    smoothed_profile,
)

REFERENCE = Path(__file__).parent.parent / "recordings" / "reference_n300_mu1.h5"


def _row(profile, spacing=0.25, half=60.0):
    """A dense floor row under a pressure profile: forces = p(x) * spacing."""
    x = np.arange(-half, half + 1e-9, spacing)
    return x, profile(x) * spacing


def test_the_kernel_estimate_is_the_convolution_of_a_dense_row():
    def shape(x):
        return np.maximum(1.0 - np.abs(x) / 60.0, 0.0) * (1 - 0.3 * np.exp(-((x / 6) ** 2)))

    x, f = _row(shape, spacing=0.05)
    grid = np.arange(-30.0, 30.0, 0.5)
    p = smoothed_profile(x, f, 1.0, grid, 4.0)
    # direct numerical convolution of the profile with the Gaussian
    s = np.arange(-40.0, 40.0, 0.01)
    g = np.exp(-0.5 * (s / 4.0) ** 2) / (4.0 * math.sqrt(2 * math.pi))
    direct = np.array([np.sum(shape(x0 - s) * g) * 0.01 for x0 in grid])
    assert np.max(np.abs(p - direct)) < 2e-3


def test_a_flat_floor_reads_no_dip_and_a_planted_one_is_recovered():
    x, f = _row(lambda x: np.ones_like(x))
    grid = np.arange(0.0, 60.0, 0.5)
    flat = 0.5 * (smoothed_profile(x, f, 1.0, grid, 4.0) + smoothed_profile(x, f, 1.0, -grid, 4.0))
    assert folded_dip(grid, flat, 60.0) == pytest.approx(0.0, abs=1e-6)
    # a Gaussian depression 0.4 deep, a = 6 lambda: smoothed by G_4 it is a Gaussian
    # of width sqrt(a^2 + 2 sigma^2) and depth 0.4 a / that width, exactly
    a, sig = 6.0, 4.0
    x, f = _row(lambda x: 1.0 - 0.4 * np.exp(-((x / a) ** 2)), spacing=0.05)
    p = 0.5 * (smoothed_profile(x, f, 1.0, grid, sig) + smoothed_profile(x, f, 1.0, -grid, sig))
    w = math.sqrt(a * a + 2 * sig * sig)
    exact = 1.0 - 0.4 * a / w * np.exp(-((grid / w) ** 2))
    assert folded_dip(grid, p, 60.0) == pytest.approx(folded_dip(grid, exact, 60.0), rel=1e-3)
    assert folded_dip(grid, exact, 60.0) > 0.1


def test_the_ensemble_gives_an_upper_bound_only_where_no_dip_is_seen():
    x = np.arange(0.0, 50.0, 0.5)
    rng = np.random.default_rng(1)
    seen = [PileDip(x, np.ones_like(x), 50.0, 0.3 + rng.normal(0, 0.05)) for _ in range(16)]
    e = ensemble_dip(seen)
    assert e.seen and math.isnan(e.upper)
    none = [PileDip(x, np.ones_like(x), 50.0, rng.normal(0, 0.2)) for _ in range(16)]
    e = ensemble_dip(none)
    assert not e.seen
    assert e.upper == pytest.approx(max(e.depth, 0) + 1.645 * e.err)
    with pytest.raises(ValueError, match="at least 2"):
        ensemble_dip(none[:1])


def test_a_grown_piles_folded_profile_carries_the_floors_load():
    pile = tp.load(REFERENCE)
    d = pile_dip(pile)
    bp = base_pressure(pile)
    # the folded half integrates to total * x_max, with total = sum F / (M g) from the
    # cell analysis (the kernel tail beyond x_max is below 1% for sigma = 4)
    half = np.sum(d.p) * (d.x[1] - d.x[0]) - 0.5 * d.p[0] * (d.x[1] - d.x[0])
    assert half == pytest.approx(bp.total[0] * d.x_max, rel=0.02)
    assert d.x_max == pytest.approx(bp.x_max[0])
