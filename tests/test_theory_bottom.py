"""The bottom model, the base pressure and its dip (taichipile.theory.bottom)."""

import math

import numpy as np
import pytest

from taichipile import theory as th


def test_edge_series_start():
    """Psi(1) = 0: the traction-free edge fixes s ~ (eps p1 eps^2, eps) with eps = 1 - S."""
    phi = 0.36
    psi = th.BottomPsi(phi, 0.7)
    sol = th.solve_from_surface(phi, psi)
    p1 = -float(psi.d(1.0))
    for eps in (1e-3, 2e-3):
        sxx, sxz, szz = sol.at(1 - eps)
        assert szz == pytest.approx(eps, rel=2 * p1 * math.tan(phi) * eps)
        assert sxz == pytest.approx(p1 * eps**2, rel=50 * eps)
        assert sxx == pytest.approx(p1 / math.tan(phi) * eps**2, rel=50 * eps)
    assert sol.Y2(1.0) == pytest.approx(1 / math.sin(phi) ** 2)  # 1/sin^2(2 Psi(1) + phi)


@pytest.mark.parametrize("S_m", [0.6, 0.7])
def test_dip_iff_psi_is_concave_at_the_axis(S_m):
    phi = 0.36
    pmax = th.psi_surface(phi)
    flat = th.BottomPsi.slope0_flat(S_m, pmax)
    for slope0, expect in ((0.6 * flat, False), (1.4 * flat, True)):
        psi = th.BottomPsi(phi, S_m, slope0=slope0)
        sol = th.solve_from_surface(phi, psi)
        d = th.dip(sol)
        assert d.has_dip is expect and (psi.a2 < 0) is expect
        # the slope at the axis is the centre series' -a2 M/(t alpha^2); the second local
        # solution S^m2 (m2 = 1.4 here) bends p away from it within S^(m2 - 1) of the axis
        h = 1e-8
        p = sol.base_pressure(np.array([h, 2 * h]))
        numeric = (-3 * float(sol.base_pressure(0.0)) + 4 * p[0] - p[1]) / (2 * h)
        assert numeric == pytest.approx(th.axis_slope(sol), rel=5e-3)


def test_dip_grows_with_angle_for_a_fixed_model():
    depths = [th.dip(th.solve_bottom(phi, S_m=0.75)).depth for phi in (0.2, 0.3, 0.36)]
    assert 0 < depths[0] < depths[1] < depths[2]


def test_power_model_from_eq_finsm():
    sol = th.solve_bottom(0.36, N=1000, model="power")
    assert sol.psi.S_m == pytest.approx(th.S_m(1000, 0.36))
    assert sol.reaches_axis and th.axis_slope(sol) == 0.0
    assert abs(sol.moments["s_zz"][0] - 0.5) < 1e-10
    d = th.dip(sol)
    assert d is not None and not d.has_dip


def test_bottom_bad_input_and_missing_answers():
    with pytest.raises(ValueError, match="S_m or N"):
        th.bottom_closure(0.36)
    with pytest.raises(ValueError, match="model"):
        th.bottom_closure(0.36, S_m=0.6, model="cubic")
    with pytest.raises(ValueError, match="S_m"):
        th.solve_bottom(0.36, N=1000)  # the quartic cannot have S_m = 0.865
    sol = th.solve_from_surface(0.36, th.BottomPsi(0.36, 0.6, slope0=3.5))  # alpha t > 1
    assert not sol.reaches_axis and th.dip(sol) is None and th.axis_slope(sol) is None
    with pytest.raises(ValueError, match="S = 0"):
        th.find_dip(np.array([0.1, 0.2, 0.3]), np.ones(3))
