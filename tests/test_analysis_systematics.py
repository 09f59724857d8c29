"""Readings as a systematic error, the comparison of readings with a law, the size power
law, and the flank-fit angle (issue 22): against independent arithmetic and analytic
surfaces."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taichipile.analysis import fit_flanks, fit_triangle, size_law
from taichipile.analysis.systematics import Reading, compare_readings, judged, systematic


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
        ((0.5, 1.6), "the readings bracket the law: r0 below, r1 above"),
        ((1.01, 1.5), "depends on the reading: consistent under r0; differs under r1"),
    ],
)
def test_readings_against_a_law(values, verdict):
    rs = [Reading(f"r{k}", v, 0.03, 16) for k, v in enumerate(values)]
    c = compare_readings(rs, law=1.0, law_err=0.04)
    assert c.verdict == verdict
    for r, p in zip(rs, c.pulls):
        assert p == pytest.approx(abs(r.value - 1.0) / 0.05)


@pytest.mark.parametrize("value, word", [(1.01, "consistent"), (1.5, "differs")])
def test_one_reading_is_named_never_every_reading(value, word):
    c = compare_readings([Reading("FIRE", value, 0.03, 8)], law=1.0, law_err=0.04)
    assert c.verdict == f"{word} under the one reading measured (FIRE)"


def test_the_boundary_is_k_combined_errors():
    # just inside 2 sigma agrees, just beyond does not
    law_err, err = 0.03, 0.04
    at = Reading("at", 1.0 + 2 * 0.05 * 0.999, err, 4)
    past = Reading("past", 1.0 + 2 * 0.05 * 1.001, err, 4)
    assert compare_readings([at], 1.0, law_err).agrees == (True,)
    assert compare_readings([past], 1.0, law_err).agrees == (False,)


def test_two_sizes_give_the_propagated_exponent_and_no_goodness_of_fit():
    y1, e1, y2, e2 = 0.30, 0.006, 0.27, 0.004
    law = size_law([500, 1000], [y1, y2], [e1, e2], predicted=-0.12, min_sizes=2)
    assert law.x == pytest.approx(math.log(y2 / y1) / math.log(2))
    assert law.err == pytest.approx(math.hypot(e1 / y1, e2 / y2) / math.log(2))
    assert not law.quality.known
    with pytest.raises(ValueError, match="2 sizes"):
        size_law([500, 500], [y1, y2], [e1, e2], predicted=-0.12, min_sizes=2)


def test_the_size_laws_goodness_of_fit_is_calibrated_under_the_null():
    rng = np.random.default_rng(3)
    n = np.array([500.0, 1000.0, 3000.0])
    truth = 0.4 * n**-0.12
    err = 0.02 * truth
    laws = [size_law(n, truth + rng.normal(0, err), err, predicted=-0.12) for _ in range(3000)]
    ps = np.array([law.quality.p_value for law in laws])
    # under a true power law with Gaussian errors p is uniform: 5% below 0.05
    assert abs(np.mean(ps < 0.05) - 0.05) < 0.013
    assert np.mean([law.x for law in laws]) == pytest.approx(-0.12, abs=0.005)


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


def _floored(L, s0=0.8, a=0.3, alpha=0.39):
    return np.sqrt(s0**2 + (a * L**alpha) ** 2)


def test_the_floored_fit_recovers_alpha_under_a_grain_scale_floor():
    from taichipile.analysis.roughness import fit_floored_width

    rng = np.random.default_rng(7)
    L = np.geomspace(20, 300, 25)
    W = _floored(L)
    e = 0.01 * W
    fits = [fit_floored_width(L, W + rng.normal(0, e), e) for _ in range(300)]
    alphas = np.array([f.alpha for f in fits])
    errs = np.array([f.err for f in fits])
    assert np.mean(alphas) == pytest.approx(0.39, abs=0.01)
    # the quoted error is the spread of the estimate (within 25%)
    assert np.std(alphas) == pytest.approx(np.median(errs), rel=0.25)
    # a plain log-log slope over the same points is biased low by the floor
    assert np.polyfit(np.log(L), np.log(W), 1)[0] < 0.39 - 0.03
    ps = np.array([f.quality.p_value for f in fits])
    assert 0.01 < np.mean(ps < 0.05) < 0.12


def test_less_than_a_decade_is_not_measurable():
    from taichipile.analysis.roughness import fit_floored_width

    L = np.geomspace(40, 300, 10)  # 0.87 decades
    f = fit_floored_width(L, _floored(L), 0.01 * _floored(L), from_fraction=0.0)
    assert f.decades == pytest.approx(np.log10(300 / 40)) and not f.measurable
    # the range is fixed in advance as a fraction of the largest L
    L = np.geomspace(5, 300, 20)
    f = fit_floored_width(L, _floored(L), 0.01 * _floored(L))
    assert f.L_range[0] >= 15.0 - 1e-9 and f.decades >= 1.0 and f.measurable


def test_local_slopes_approach_alpha_above_the_floor():
    from taichipile.analysis.roughness import local_slopes

    L = np.geomspace(0.1, 1e5, 40)
    Lm, s = local_slopes(L, _floored(L))
    assert s[0] < 0.05 and s[-1] == pytest.approx(0.39, abs=0.005)
    assert np.all(np.diff(s) > 0)  # the floor's share falls as L grows


def test_the_default_differs_only_beyond_its_systematic():
    grip = Reading("gripping", 1.15, 0.02, 16)  # 3 combined errors above the law
    small = systematic(grip, [Reading("fixed", 1.17, 0.02, 16)])
    large = systematic(grip, [Reading("fixed", 1.40, 0.02, 16)])
    assert judged(small, 1.0, 0.044).differs
    v = judged(large, 1.0, 0.044)
    assert v.consistent and v.readings == ("gripping", "fixed")
    assert "within 2 systematic errors over gripping, fixed" in v.text
