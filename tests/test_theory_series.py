"""The centre series, its resonances and its comparison with the ODE (taichipile.theory)."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from taichipile import theory as th

T9 = math.tan(math.pi / 9)
PAPER = (1.64052, 2.77268, 3.872)


@pytest.mark.parametrize(
    "t, a, b, g, d",
    [(T9, *PAPER, 0.0), (0.3764, 1.8252, 5.4757, 19.712, 71.809), (0.2, 0.7, -0.4, 1.1, 0.3)],
)
def test_closed_forms_equal_the_recursion(t, a, b, g, d):
    cf = th.series_coefficients(t, a, b, g, delta=d, M=0.37)
    rec = th.series_recursion(t, th.SeriesPsi(a, b, g, d).taylor(9), 8, M=0.37)
    for name, key in (("s_zz", "s_zz"), ("s_xz", "s_xz"), ("s_xx", "s_xx")):
        for k, v in enumerate(rec[key]):
            if f"{name}{k}" in cf:
                assert cf[f"{name}{k}"] == pytest.approx(v, rel=1e-9, abs=1e-12), (name, k)
            elif (k % 2 == 1) == (name != "s_xz"):  # parity: s_zz, s_xx even, s_xz odd
                assert abs(v) < 1e-12


def test_relations_of_st1_st2():
    t = T9
    c = th.series_coefficients(t, *PAPER, M=0.2)
    assert c["s_xz1"] == pytest.approx((1 - c["s_zz0"]) / t)
    assert c["s_xz3"] == pytest.approx(c["s_zz2"] / (3 * t))
    assert c["s_xz5"] == pytest.approx(3 * c["s_zz4"] / (5 * t))
    assert c["s_xz7"] == pytest.approx(5 * c["s_zz6"] / (7 * t))
    assert c["s_xx2"] == 0.0
    assert c["s_xx4"] == pytest.approx(c["s_xz3"] / (2 * t))
    assert c["s_xx6"] == pytest.approx(2 * c["s_xz5"] / (3 * t))
    # the fourth line of eq. (st2), "s_xz7 = 0", is wrong: it is s_xx8 = 3 s_xz7/(4t)
    assert c["s_xx8"] == pytest.approx(3 * c["s_xz7"] / (4 * t))
    assert abs(c["s_xz7"]) > 1.0


def test_printed_st0_forms():
    t, (a, b, g), M = T9, PAPER, 0.2
    c = th.series_coefficients(t, a, b, g, M=M)
    assert c["s_zz2"] == pytest.approx(M * (4 * a**3 - 3 * b) / (a * (1 - 3 * t * a)))
    assert c["s_xx0"] == pytest.approx(1 - M * (1 + 1 / (a * t)))
    K = (
        -4 * a**4 * (5 + 8 * t * a * (-2 + t * a))
        + 15 * a * (1 + 8 * t * a * (-1 + t * a)) * b
        + 90 * t**2 * b**2
        + 30 * t * g * (1 - 3 * t * a)
    )
    assert c["s_zz4"] == pytest.approx(M * K / (6 * t * a * (-1 + 3 * t * a) * (-3 + 5 * t * a)))
    # the printed s_zz6 = 0 is wrong
    assert abs(c["s_zz6"]) > 100 * M


def test_alpha_c_and_alpha_sing():
    assert th.alpha_c(2.77268) == pytest.approx(1.2764006, rel=1e-7)
    assert th.alpha_c(4 / 3) == pytest.approx(1.0)
    # eq. (sing) with t = tan(pi/9): 0.9158; the paper's 0.955 is 1/(3 pi/9), i.e. t = phi
    assert th.alpha_sing(T9) == pytest.approx(0.91582581, rel=1e-8)
    assert abs(1 / (3 * math.pi / 9) - 0.955) < 1e-3
    r = th.resonant_alphas(T9, 6)
    assert r[2] == th.alpha_sing(T9) and r[4] == pytest.approx(3 / (5 * T9))
    # the paper's fitted alpha sits 0.5 % below the second resonance
    c = th.series_coefficients(T9, *PAPER)
    assert abs(c.denominators[4]) < 0.015 and c.m2 == pytest.approx(3.964, abs=1e-3)
    assert c.matches_solution_through == 2
    # s_zz2 changes sign at alpha_c
    lo = th.series_coefficients(T9, 0.99 * th.alpha_c(2.77268), 2.77268, 3.872)["s_zz2"]
    hi = th.series_coefficients(T9, 1.01 * th.alpha_c(2.77268), 2.77268, 3.872)["s_zz2"]
    assert lo > 0 > hi  # dip below alpha_c (for alpha t > 1/3), peak above


def test_resonance_has_no_coefficient_but_the_solution_is_smooth():
    phi = 0.36
    t = math.tan(phi)
    amp = th.psi_surface(phi)
    beta_r = brentq(lambda b: amp * b / math.tanh(b) * t - 1 / 3, 0.5, 3.0, xtol=1e-15)
    psi = th.TanhPsi(phi, beta_r)
    a, b, g, d = psi.taylor(7)[[1, 3, 5, 7]] * [1, -1, 1, -1]
    c = th.series_coefficients(t, a, b, g, delta=d)
    assert c.resonances == [2] and c["s_zz2"] is None and c["s_zz4"] is None
    assert c["s_zz0"] is not None and c["s_xz1"] is not None
    near = th.series_coefficients(t, a * (1 + 1e-6), b, g, delta=d)
    assert abs(near["s_zz2"]) > 1e5  # the coefficient runs away ...
    vals = [
        th.solve_from_surface(phi, th.TanhPsi(phi, beta_r * f)).axis["s_zz"]
        for f in (1 - 1e-6, 1.0, 1 + 1e-6)
    ]
    assert max(vals) - min(vals) < 1e-6  # ... the stresses do not


@pytest.fixture(scope="module")
def tanh_case():
    phi = 0.36
    psi = th.TanhPsi(phi, 3.0)
    sol = th.solve_from_surface(phi, psi)
    return phi, psi, sol, th.CentreSeries(phi, psi, sol.M, order=40)


def test_series_matches_the_ode_to_the_orders_below_m2(tanh_case):
    phi, psi, sol, cs = tanh_case
    assert cs.m2 == pytest.approx(5.3901, abs=1e-4)
    b = cs.coef["s_zz"]
    assert b[0] == pytest.approx(sol.axis["s_zz"], abs=1e-15)
    S = np.array([0.004, 0.008])
    szz = np.asarray(sol.at(S)[2])
    # through S^0 the error is b2 S^2, through S^2 it is b4 S^4
    r0 = (szz - cs.at(S, order=0)[2]) / (b[2] * S**2)
    r2 = (szz - cs.at(S, order=2)[2]) / (b[4] * S**4)
    assert np.all(np.abs(r0 - 1) < 5e-3) and np.all(np.abs(r2 - 1) < 5e-3)


def _power_law_misfit(S, d, powers):
    """Largest relative residual of d ~ c S^p (1 + e S^2), fitted with relative weights."""
    A = np.c_[S**powers, S ** (powers + 2)] / d[:, None]
    coef, *_ = np.linalg.lstsq(A, np.ones_like(d), rcond=None)
    return float(np.max(np.abs(A @ coef - 1))), coef


def test_series_stops_at_m2(tanh_case):
    """Beyond S^4 the ODE solution is not analytic: the second local solution c2 S^m2,
    m2 = 5.39, is there and no even power describes it.

    The remainder is a difference of nearly equal numbers (1e-11 of s_zz at S = 0.005), so
    every bound here is derived from the integrator's own error, estimated as the change in
    the ODE solution when its tolerance is loosened tenfold, not from one machine's rounding.
    """
    phi, psi, sol, cs = tanh_case
    S = np.geomspace(0.005, 0.03, 8)
    cmp = cs.compare(sol, S, orders=(0, 2, 4, 6))
    assert cmp["slope"][0] == pytest.approx(2, abs=0.03)
    assert cmp["slope"][2] == pytest.approx(4, abs=0.05)
    assert cmp["slope"]["all"] == pytest.approx(cs.m2, abs=0.02)  # not 6, not 8
    # a clean c2 S^m2 law (with its own S^(m2+2) correction) where the ODE is trusted
    coarse = th.solve_from_surface(phi, psi, rtol=10 * th.scaling.RTOL)
    S_fit = np.geomspace(0.005, 0.04, 12)
    ode = np.asarray(sol.at(S_fit)[2])
    d = np.abs(ode - cs.at(S_fit)[2])
    ode_error = np.abs(ode - np.asarray(coarse.at(S_fit)[2])) / d
    trusted = ode_error < 1e-3
    assert trusted.sum() >= 6, ode_error
    S_fit, d = S_fit[trusted], d[trusted]
    misfit, (c2, c2e) = _power_law_misfit(S_fit, d, cs.m2)
    omitted = (c2e / c2) ** 2 * S_fit[-1] ** 4  # size of the next correction, S^(m2+4)
    assert misfit < 3 * ode_error[trusted].max() + omitted + 1e-4, misfit
    assert c2 > 0 and abs(c2e / c2) * S_fit[-1] ** 2 < 0.1  # the correction stays small
    for p in (6.0, 8.0):  # an even power with its own correction does not fit
        assert _power_law_misfit(S_fit, d, p)[0] > 0.1
    # adding S^6 (and S^8, ...) does not help: the error through S^6 is already the whole
    # non-analytic remainder, far above the b8 S^8 it would be if the series went on
    d6, d_all = cmp["diff"][6], cmp["diff"]["all"]
    assert abs(d6[0] / d_all[0] - 1) < 1e-3
    assert d_all[0] > 1e3 * abs(cs.coef["s_zz"][8]) * S[0] ** 8
    abg = psi.taylor(7)[[1, 3, 5, 7]] * [1, -1, 1, -1]
    sc = th.series_coefficients(math.tan(phi), *abg[:3], delta=abg[3])
    assert sc.m2 == pytest.approx(cs.m2) and sc.matches_solution_through == 4


def test_radius_and_divergence():
    cs = th.CentreSeries(math.pi / 9, th.SeriesPsi(*PAPER), M=1.0)
    assert 0.2 < cs.radius < 1.0
    s_in = cs.at(0.5 * cs.radius)[2][0]
    s_out = cs.at(1.2 * cs.radius)[2][0]
    assert np.isfinite(s_in) and np.isnan(s_out)


def test_bad_inputs():
    with pytest.raises(ValueError, match=r"t=.*\(0, 1\)"):
        th.series_coefficients(1.5, 1.0, 1.0)
    with pytest.raises(ValueError, match="alpha"):
        th.series_coefficients(0.3, 0.0, 1.0)
    with pytest.raises(ValueError, match=r"beta=.*\(0, inf\)"):
        th.alpha_c(0.0)
    with pytest.raises(ValueError, match="beta"):
        th.alpha_c(-1.0)
    with pytest.raises(ValueError, match="t="):
        th.alpha_sing(0.0)
    with pytest.raises(ValueError, match="gamma"):
        th.series_coefficients(0.3, 1.0, 1.0, math.inf)
