"""Readings as a systematic error, the comparison of readings with a law, the size power
law, and the flank-fit angle (issue 22): against independent arithmetic and analytic
surfaces."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taichipile.analysis import fit_flanks, fit_triangle
from taichipile.analysis.systematics import (
    Reading,
    compare_readings,
    size_power_law,
    systematic,
)


def test_the_systematic_is_the_largest_shift_from_the_default():
    d = Reading("a", 1.0, 0.1, 8)
    others = [Reading("b", 1.3, 0.1, 8), Reading("c", 0.55, 0.1, 8), Reading("e", 1.1, 0.1, 8)]
    s = systematic(d, others)
    assert s.error == pytest.approx(max(abs(o.value - 1.0) for o in others))
    assert s.largest.name == "c"
    assert s.readings == ("a", "b", "c", "e")
    assert systematic(d, []).error == 0.0


@pytest.mark.parametrize(
    "values, verdict",
    [
        ((1.00, 1.01), "consistent under every reading"),
        ((1.5, 1.6), "differs under every reading"),
        ((1.01, 1.5), "depends on the reading: consistent under r0; differs under r1"),
    ],
)
def test_readings_against_a_law(values, verdict):
    rs = [Reading(f"r{k}", v, 0.03, 16) for k, v in enumerate(values)]
    c = compare_readings(rs, law=1.0, law_err=0.04)
    assert c.verdict == verdict
    for r, p in zip(rs, c.pulls):
        assert p == pytest.approx(abs(r.value - 1.0) / 0.05)


def test_the_boundary_is_k_combined_errors():
    # just inside 2 sigma agrees, just beyond does not
    law_err, err = 0.03, 0.04
    at = Reading("at", 1.0 + 2 * 0.05 * 0.999, err, 4)
    past = Reading("past", 1.0 + 2 * 0.05 * 1.001, err, 4)
    assert compare_readings([at], 1.0, law_err).agrees == (True,)
    assert compare_readings([past], 1.0, law_err).agrees == (False,)


def test_two_sizes_give_the_propagated_exponent_and_no_goodness_of_fit():
    y1, e1, y2, e2 = 0.30, 0.006, 0.27, 0.004
    law = size_power_law([500, 1000], [y1, y2], [e1, e2])
    assert law.x == pytest.approx(-math.log(y2 / y1) / math.log(2))
    assert law.err == pytest.approx(math.hypot(e1 / y1, e2 / y2) / math.log(2))
    assert law.dof == 0 and math.isnan(law.p)


def test_the_goodness_of_fit_is_calibrated_under_the_null():
    rng = np.random.default_rng(3)
    n = np.array([500.0, 1000.0, 3000.0])
    truth = 0.4 * n**-0.12
    err = 0.02 * truth
    ps = np.array([size_power_law(n, truth + rng.normal(0, err), err).p for _ in range(4000)])
    # under a true power law with Gaussian errors p is uniform: 5% below 0.05
    assert abs(np.mean(ps < 0.05) - 0.05) < 0.012
    xs = [size_power_law(n, truth + rng.normal(0, err), err).x for _ in range(2000)]
    assert np.mean(xs) == pytest.approx(0.12, abs=0.005)


def test_a_kinked_power_law_is_rejected():
    n = np.array([300.0, 1000.0, 3000.0, 10000.0])
    y = np.where(n < 2000, 0.3 * n**-0.0, 0.3 * (n / 2000) ** -0.4)
    law = size_power_law(n, y, 0.003 * y)
    assert law.p < 1e-6


def test_bad_sizes_are_refused():
    with pytest.raises(ValueError, match="2 distinct sizes"):
        size_power_law([500, 500], [0.3, 0.3], [0.01, 0.01])
    with pytest.raises(ValueError, match="positive"):
        size_power_law([500, 1000], [0.3, -0.3], [0.01, 0.01])


def _surface(tan_upper: float, tan_toe: float, toe_height: float, height: float = 40.0):
    """Grains of radius 1 whose tops trace a symmetric pile: slope ``tan_upper`` above
    ``toe_height`` and ``tan_toe`` below it."""
    half_upper = (height - toe_height) / tan_upper
    half = half_upper + toe_height / tan_toe
    u = np.arange(-half, half + 1e-9, 1.0)  # no grain hides its neighbour
    d = np.abs(u)
    tops = np.where(
        d <= half_upper, height - tan_upper * d, toe_height - tan_toe * (d - half_upper)
    )
    keep = tops > 1.5  # the floor layer carries no surface point
    return np.column_stack([u[keep], tops[keep] - 1.0]), np.ones(keep.sum())


def test_the_flank_fit_reads_an_exact_triangle():
    x, r = _surface(0.45, 0.45, 0.0)
    f = fit_flanks(x, r)
    assert f.left == pytest.approx(0.45) and f.right == pytest.approx(0.45)
    assert f.tan_err == pytest.approx(0.0, abs=1e-9)
    assert f.band[0] == pytest.approx(0.2 * fit_triangle(x, r).apex_height)


def test_the_flank_fit_does_not_see_the_toe():
    # a toe flattened over the bottom 15% of the height (a foot spreading on the
    # floor) moves the triangle fit, not the flank fit
    x, r = _surface(0.3, 0.1, 6.0)
    assert fit_flanks(x, r).tan == pytest.approx(0.3, rel=1e-6)
    assert fit_triangle(x, r).tan < 0.3 * 0.95


def test_the_flank_fit_averages_two_different_flanks():
    x, r = _surface(0.4, 0.4, 0.0)
    x = x.copy()
    right = x[:, 0] > 0
    x[right, 1] = 40.0 - 1.0 - 0.5 * x[right, 0]  # the right flank at 0.5
    keep = x[:, 1] > 0.5
    f = fit_flanks(x[keep], r[keep])
    assert f.left == pytest.approx(0.4, rel=1e-3)
    assert f.right == pytest.approx(0.5, rel=1e-3)
    assert f.tan == pytest.approx(0.45, rel=1e-3)
    assert f.tan_err >= 0.05 - 1e-3


def test_a_bad_band_is_refused():
    x, r = _surface(0.45, 0.45, 0.0)
    with pytest.raises(ValueError, match="band"):
        fit_flanks(x, r, band=(0.8, 0.2))
