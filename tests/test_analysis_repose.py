"""Angle of repose: surface grains, the triangle fit with its error, ensembles, the Pade
law and the size exponent."""

import numpy as np
import pytest

from taichipile import analysis as an
from taichipile.analysis import synthetic as syn


def test_exposed_grains():
    x = np.array([[0.0, 1.0], [0.5, 3.0], [5.0, 1.0], [6.5, 1.2]])
    r = np.ones(4)
    # grain 1 is above grain 0 within its radius: 0 is hidden; 2 and 3 are 1.5 apart
    assert an.exposed(x, r).tolist() == [False, True, True, True]


@pytest.mark.parametrize("seed", [None, 1, 2])
def test_triangle_with_known_slope_and_roughness(seed):
    slope, height, w = 0.45, 30.0, 0.3
    x, r, offsets = syn.triangle_surface(height, slope, w, seed=seed)
    est = an.angle_of_repose(syn.triangle_pile(height, slope, w, seed=seed))
    assert est.n_surface == len(offsets)  # exactly the displaced surface grains
    assert abs(est.tan - slope) < 3 * est.tan_err
    assert est.value == pytest.approx(np.arctan(est.tan))
    assert est.err == pytest.approx(est.tan_err / (1 + est.tan**2))
    assert abs(est.apex_height - (height + 1.0)) < 3 * est.apex_height_err
    assert est.apex_x == pytest.approx(0, abs=0.5)
    width = an.surface_width(x, r)
    assert width.W == pytest.approx(np.sqrt(np.mean(offsets**2)), rel=0.02)
    assert width.L == pytest.approx(est.apex_height / np.sin(est.value))


def test_smooth_triangle_is_exact():
    est = an.angle_of_repose(syn.triangle_pile(25.0, 0.6, 0.0))
    assert est.tan == pytest.approx(0.6, rel=1e-12) and est.tan_err < 1e-12
    assert est.apex_height == pytest.approx(26.0)
    assert est.slope_left == pytest.approx(0.6) and est.slope_right == pytest.approx(0.6)


def test_too_small_for_a_triangle_fit(stack):
    with pytest.raises(ValueError, match="too small for a triangle fit"):
        an.angle_of_repose(stack)
    with pytest.raises(ValueError, match="too small"):
        an.fit_triangle(np.array([[0.0, 1.0], [2.0, 1.0], [1.0, 2.7], [1.0, 4.5]]), np.ones(4))


def test_ensemble_mean_and_standard_error():
    piles = [syn.triangle_pile(20.0, 0.45, 0.3, seed=s) for s in range(5)]
    ens = an.angle_of_repose(piles)
    phis = np.array([an.angle_of_repose(p).value for p in piles])
    assert ens.value == pytest.approx(phis.mean())
    assert ens.err == pytest.approx(phis.std(ddof=1) / np.sqrt(5))
    assert ens.n_piles == 5 and len(ens.per_pile) == 5
    one = an.angle_of_repose(piles[:1])
    assert one.err == pytest.approx(one.per_pile[0].err)


def test_pade_fit_recovers_the_law():
    c1, phi_max = 2.5, np.radians(24)
    c2 = c1 / np.tan(phi_max)
    mu = np.array([0.01, 0.03, 0.1, 0.3, 1.0, 3.0])
    tan = c1 * mu / (1 + c2 * mu)
    fit = an.fit_pade(mu, tan, err=np.full(6, 1e-3))
    assert (fit.C1, fit.C2, fit.phi_max) == pytest.approx((c1, c2, phi_max), rel=1e-6)
    assert fit.chi2_dof < 1e-6 and fit.C1_err > 0
    with pytest.raises(ValueError):
        an.fit_pade(mu[:2], tan[:2])


def test_size_exponent():
    n = np.array([500.0, 1000, 2000, 4000])
    x, err, amp = an.fit_size_exponent(n, 0.8 * n**-0.12, err=0.01 * 0.8 * n**-0.12)
    assert (x, amp) == pytest.approx((0.12, 0.8), rel=1e-9)
    assert err == pytest.approx(0.01 / np.sqrt(np.sum((np.log(n) - np.log(n).mean()) ** 2)))
    # smooth piles of one slope at several sizes: no size dependence
    piles = [syn.triangle_pile(h, 0.45) for h in (12.0, 18.0, 26.0)]
    se = an.size_exponent(piles)
    assert se.x == pytest.approx(0, abs=1e-9) and se.amplitude == pytest.approx(0.45)
    assert se.table.key.tolist() == sorted(p.n for p in piles)
    with pytest.raises(ValueError, match="at least 3 sizes"):
        an.size_exponent(piles[:2])


def test_tanphi_by_mu():
    piles = [
        syn.make_pile(*syn.triangle_surface(15.0, t)[:2], 1.0, mu=mu)
        for t, mu in ((0.2, 0.1), (0.3, 0.1), (0.5, 1.0))
    ]
    table = an.tanphi_by(piles, "mu")
    assert table.key.tolist() == [0.1, 1.0] and table.count.tolist() == [2, 1]
    assert table.tan == pytest.approx([0.25, 0.5], rel=1e-9)
