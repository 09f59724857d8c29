"""Roughness W(L) over growth snapshots, the exponent alpha, and the length scales."""

import numpy as np
import pytest

from taichipile import analysis as an
from taichipile.analysis import synthetic as syn


def test_known_width_of_one_surface():
    for w in (0.0, 0.15, 0.4):
        x, r, off = syn.triangle_surface(30.0, 0.45, w)
        sw = an.surface_width(x, r)
        assert sw.W == pytest.approx(w, rel=0.01, abs=1e-12)
        assert sw.phi == pytest.approx(np.arctan(0.45), rel=5e-3)


def test_exponent_from_growth_snapshots(growing):
    rg = an.roughness(growing)
    assert rg.n.tolist() == list(growing.snapshots.n) and rg.n_piles == 1
    np.testing.assert_allclose(rg.W, 0.05 * rg.L**0.4, rtol=0.01)
    assert rg.alpha == pytest.approx(0.4, abs=0.01) and 0 < rg.err < 0.01
    assert rg.amplitude == pytest.approx(0.05, rel=0.05)
    assert np.isnan(rg.W_err).all() and rg.count.tolist() == [1] * 5


def test_exponent_over_realisations():
    piles = [syn.growing_triangle(amplitude=0.05, alpha=0.3, seed=s) for s in range(4)]
    rg = an.roughness(piles)
    assert rg.count.tolist() == [4] * 5 and np.all(rg.W_err > 0)
    each = np.array([an.roughness(p).W for p in piles])
    np.testing.assert_allclose(rg.W, each.mean(axis=0))
    np.testing.assert_allclose(rg.W_err, each.std(axis=0, ddof=1) / 2)
    assert abs(rg.alpha - 0.3) < 3 * rg.err + 0.01


def test_one_size_is_an_error(growing):
    final_only = syn.triangle_pile(30.0, 0.45, 0.2)
    with pytest.raises(ValueError, match="at least 3 sizes"):
        an.roughness(final_only)
    with pytest.raises(ValueError, match="at least 3 sizes"):
        an.roughness(growing, min_n=int(growing.snapshots.n[-2]))


def test_length_scales_formulas():
    N, phi = 1000, 0.36
    ls = an.length_scales(N, phi, 0.5)
    assert ls.z_max == pytest.approx(np.sqrt(N * np.tan(phi)))
    assert ls.L == pytest.approx(np.sqrt(2 * N / np.sin(2 * phi)))
    # eq. (R) and eq. (finsm) at alpha = 1/2
    R = 2**0.25 * N**-0.25 / (np.sin(2 * phi) ** 0.25 * np.sqrt(np.tan(phi)))
    assert ls.R == pytest.approx(R)
    assert ls.S_m == pytest.approx(1 - (2 * N / np.sin(2 * phi)) ** -0.25)
    assert ls.delta_phi == pytest.approx(1 - ls.S_m)
    assert ls.phi_c_small == pytest.approx(N ** (-1 / 3))
    at_c = an.length_scales(N, ls.phi_c, 0.5)
    assert at_c.R == pytest.approx(1.0, rel=1e-9)
    assert an.length_scales(N, phi, 0.39).S_m > ls.S_m
    for bad in ({"N": 0}, {"phi": 0.0}, {"phi": 1.0}, {"alpha": 1.5}):
        with pytest.raises(ValueError):
            an.length_scales(**{"N": N, "phi": phi, "alpha": 0.5, **bad})


def test_size_law_recovers_an_exponent_and_tests_its_fit():
    rng = np.random.default_rng(2)
    n = np.array([125, 250, 500, 1000, 2000])
    y = 0.8 * n**-0.25
    e = 0.02 * y
    law = an.size_law(n, y * (1 + 0.02 * rng.normal(size=5)), e, predicted=-0.25)
    assert abs(law.x + 0.25) < 3 * law.err and not law.quality.rejected
    bent = an.size_law(n, y * np.array([1, 1.3, 1, 0.7, 1]), e, predicted=-0.25)
    assert bent.quality.rejected  # 30% kinks at 2% error bars: not a power law
    assert an.spread_err(0.1, 51) == pytest.approx(0.01)
    with pytest.raises(ValueError, match="3 sizes or more"):
        an.size_law(n[:2], y[:2], e[:2], predicted=-0.25)
