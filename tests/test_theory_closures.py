"""Constitutive relations Psi(S) (taichipile.theory.closures)."""

import math

import numpy as np
import pytest

from taichipile import theory as th

S = np.linspace(0.0, 1.0, 101)


def _fd(f, x, h=1e-6):
    return (f(x + h) - f(x - h)) / (2 * h)


def test_tanh_closure():
    psi = th.TanhPsi(0.36, 3.0)
    assert float(psi(0.0)) == 0.0
    assert float(psi(1.0)) == pytest.approx((math.pi - 0.72) / 4, rel=1e-15)
    x = np.linspace(0.05, 0.95, 19)
    assert np.allclose(psi.d(x), _fd(psi, x), rtol=1e-8)
    # Taylor series (converges for S < pi/6) and higher derivatives
    c = psi.taylor(15)
    assert np.polynomial.polynomial.polyval(0.1, c) == pytest.approx(float(psi(0.1)), rel=1e-12)
    assert np.all(c[::2] == 0)
    d = psi.derivatives(0.4, 3)
    assert d[2] == pytest.approx(_fd(psi.d, 0.4), rel=1e-7)
    assert d[3] == pytest.approx(_fd(lambda s: psi.derivatives(s, 2)[2], 0.4), rel=1e-6)
    assert psi.slope0 == pytest.approx(float(psi.d(0.0)))


def test_series_closure():
    psi = th.SeriesPsi(1.64052, 2.77268, 3.872)
    assert float(psi(0.3)) == pytest.approx(1.64052 * 0.3 - 2.77268 * 0.027 + 3.872 * 0.3**5)
    assert float(psi.d(0.0)) == 1.64052 and psi.odd
    with pytest.raises(ValueError, match="alpha"):
        th.SeriesPsi(0.0, 1.0)


@pytest.mark.parametrize("S_m", [0.4, 0.6, 0.7, 0.75, 0.78])
def test_bottom_quartic_constraints(S_m):
    phi = 0.36
    psi = th.BottomPsi(phi, S_m)
    pmax = th.psi_surface(phi)
    assert float(psi(0.0)) == 0.0
    assert abs(float(psi(1.0))) < 1e-14
    assert float(psi(S_m)) == pytest.approx(pmax, rel=1e-12)
    assert abs(float(psi.d(S_m))) < 1e-12
    assert len(psi.coef) == 5  # a fourth-order polynomial
    x = np.linspace(0, 1, 2001)[1:-1]
    assert np.all(psi(x) > 0) and np.argmax(psi(x)) == np.argmin(np.abs(x - S_m))
    lo, hi = th.BottomPsi.slope0_range(S_m, pmax)
    assert lo <= psi.slope0 < hi
    flat = th.BottomPsi.slope0_flat(S_m, pmax)
    if lo < flat < hi:
        assert abs(th.BottomPsi(phi, S_m, slope0=flat).a2) < 1e-10


def test_quartic_cannot_reach_large_S_m():
    assert th.QUARTIC_SM_MAX == pytest.approx((3 + math.sqrt(3)) / 6)
    lo, hi = th.BottomPsi.slope0_range(th.QUARTIC_SM_MAX - 1e-6)
    assert 0 < hi - lo < 0.1  # the admissible slopes shrink to a point
    for bad in (0.79, 0.8, 0.865):
        with pytest.raises(ValueError, match="S_m"):
            th.BottomPsi(0.36, bad)
    with pytest.raises(ValueError, match="slope0"):
        th.BottomPsi(0.36, 0.7, slope0=20.0)
    # the power model does reach them, with its maximum where asked
    p = th.PowerBottomPsi(0.36, 0.865)
    x = np.linspace(0, 1, 200001)
    assert x[np.argmax(p(x))] == pytest.approx(0.865, abs=1e-5)
    assert float(p(0.865)) == pytest.approx(th.psi_surface(0.36), rel=1e-12)
    assert abs(float(p(1.0))) < 1e-15 and p.derivatives(0.0, 2)[2] == 0.0


def test_fitted_closure():
    rng = np.random.default_rng(1)
    true = th.SeriesPsi(1.2, 0.8, 0.3)
    x = np.linspace(0.02, 1.0, 60)
    poly = th.FittedPsi(x, true(x), degree=5)
    assert np.allclose(poly.taylor(5), true.taylor(5), atol=1e-10)
    assert poly.slope0 == pytest.approx(1.2, rel=1e-10)
    # odd: negative S are folded; weights are honoured (a point with weight 0 is ignored)
    y = true(x)
    y_bad = y.copy()
    y_bad[10] += 5.0
    w = np.ones_like(x)
    w[10] = 0.0
    assert np.allclose(th.FittedPsi(np.r_[x, -x], np.r_[y, -y])(x), y, atol=1e-12)
    assert np.allclose(th.FittedPsi(x, y_bad, w, degree=5)(x), y, atol=1e-10)
    # spline through noisy tanh data: close, odd, Psi(0) = 0 exactly
    tanh = th.TanhPsi(0.36, 3.0)
    noisy = tanh(x) + 0.005 * rng.standard_normal(x.size)
    spl = th.FittedPsi(x, noisy, method="spline")
    assert float(spl(0.0)) == 0.0
    assert np.max(np.abs(spl(x) - tanh(x))) < 0.02
    assert np.allclose(spl(-x), -spl(x))
    sol = th.solve_from_surface(0.36, spl)
    assert sol.reaches_axis and abs(sol.moments["s_zz"][0] - 0.5) < 1e-10


def test_fitted_closure_bad_input():
    x = np.linspace(0.1, 1, 10)
    with pytest.raises(ValueError, match="psi"):
        th.FittedPsi(x, np.r_[np.ones(9), np.nan])
    with pytest.raises(ValueError, match="same length"):
        th.FittedPsi(x, x[:-1])
    with pytest.raises(ValueError, match="degree"):
        th.FittedPsi(x, x, degree=4)
    with pytest.raises(ValueError, match="method"):
        th.FittedPsi(x, x, method="magic")


def test_closure_bad_input():
    for bad in (0.0, math.pi / 4, -1.0, math.inf):
        with pytest.raises(ValueError, match=r"phi=.*\(0, pi/4\)"):
            th.TanhPsi(bad, 3.0)
    for bad in (0.0, -2.0, math.nan):
        with pytest.raises(ValueError, match=r"beta=.*\(0, inf\)"):
            th.TanhPsi(0.3, bad)
    with pytest.raises(ValueError, match="not finite"):
        th.CustomPsi(lambda s: np.log(s - 0.5))
