"""The like-for-like matrix (issue 22): grouping per reading, the law carried to N, the
systematic over readings and the size exponent per reading, on rows made here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taichipile import paper
from taichipile.analysis import likeforlike as lfl


def _rows(solver, floor, mu, n, values, seed0=0):
    return [
        {
            "solver": solver,
            "floor": floor,
            "mu": mu,
            "n": n,
            "seed": seed0 + k,
            "tan_triangle": v,
            "tan_flank": v * 0.9,
        }
        for k, v in enumerate(values)
    ]


def test_points_are_means_and_standard_errors_per_reading():
    vals = [0.20, 0.22, 0.21, 0.25]
    pts = lfl.points(
        _rows("fire", "gripping", 0.1, 500, vals) + _rows("fire", "fixed", 0.1, 500, [0.3, 0.32])
    )
    r = pts[(0.1, 500)][("fire", "gripping")]
    assert r.value == pytest.approx(np.mean(vals))
    assert r.err == pytest.approx(np.std(vals, ddof=1) / 2)
    assert r.count == 4 and r.name == "FIRE, gripping floor"
    assert pts[(0.1, 500)][("fire", "fixed")].count == 2


def test_a_pile_counted_twice_is_an_error():
    rows = _rows("fire", "gripping", 0.1, 500, [0.2, 0.21]) * 2
    with pytest.raises(ValueError, match="twice"):
        lfl.points(rows)


def test_quoted_means_fill_only_readings_not_measured_here():
    q = [
        lfl.PointRow("fire", "gripping", 0.1, 3000, "tan_triangle", 0.2057, 0.0019, 8, "report"),
        lfl.PointRow("fire", "gripping", 0.1, 500, "tan_triangle", 9.0, 0.1, 8, "report"),
    ]
    pts = lfl.points(_rows("fire", "gripping", 0.1, 500, [0.2, 0.22]), q)
    assert pts[(0.1, 3000)][("fire", "gripping")].value == 0.2057
    assert pts[(0.1, 500)][("fire", "gripping")].value == pytest.approx(0.21)  # rows win


def test_the_matrix_compares_with_the_law_at_the_same_n():
    law = paper.tan_phi(1.0, 1000)
    rows = _rows("fire", "gripping", 1.0, 1000, [law - 0.002, law + 0.002, law])
    rows += _rows("fire", "fixed", 1.0, 1000, [law + 0.1, law + 0.11, law + 0.09])
    (row,) = lfl.matrix(lfl.points(rows))
    assert row.law == pytest.approx(law) and row.law_err == paper.tan_phi_precision(1.0, 1000)
    assert row.comparison.verdict.startswith("depends on the reading: consistent under FIRE, grip")
    assert row.systematic.error == pytest.approx(0.1)
    assert row.systematic.largest.name == "FIRE, fixed floor"
    assert row.verdict.consistent  # the default reading agrees, whatever the fixed floor does


def test_the_exponent_per_reading_recovers_the_papers_law():
    rows = []
    for k, n in enumerate((500, 1000, 3000)):
        t = paper.tan_phi(0.1, n)
        rows += _rows("fire", "gripping", 0.1, n, [t * 0.99, t, t * 1.01], seed0=10 * k)
    (e,) = lfl.exponents(lfl.points(rows))
    assert e.exponent == pytest.approx(0.12, abs=1e-6)
    assert e.law.quality.dof == 1 and e.pull < 1e-3
    assert math.isclose(e.law.quality.chi2_dof, 0.0, abs_tol=1e-9)


def test_the_pade_law_per_reading_and_its_verdicts():
    rows = []
    mus = (0.01, 0.1, 0.2, 1.0)
    for k, mu in enumerate(mus):
        t = paper.pade_tan(mu)  # the paper's law itself, N = 3000
        rows += _rows("fire", "gripping", mu, 3000, [t * 0.995, t, t * 1.005], seed0=10 * k)
        bent = 0.3 if mu < 0.5 else 0.6  # no Pade law: a step
        rows += _rows("fire", "fixed", mu, 3000, [bent * 0.995, bent, bent * 1.005], seed0=10 * k)
    (fixed, grip) = lfl.pade_by_reading(lfl.points(rows))
    assert grip.reading == ("fire", "gripping") and grip.mus == mus
    assert grip.fit.C1 == pytest.approx(2.5, rel=1e-3)
    assert grip.quality.dof == 2 and not grip.quality.rejected
    assert grip.c1_verdict.consistent and grip.phi_max_verdict.consistent
    assert fixed.quality.rejected and fixed.c1_verdict.kind == "fit rejected"


def test_protocol_checks_are_kept_out_of_the_readings():
    rows = _rows("cg", "gripping", 1.0, 500, [0.5, 0.52, 0.48]) + _rows(
        "cg-regula", "gripping", 1.0, 500, [0.5, 0.51, 0.49]
    )
    kept = lfl.readings_only(rows)
    assert {r["solver"] for r in kept} == {"cg"}
    assert set(lfl.points(kept)[(1.0, 500)]) == {("cg", "gripping")}


def test_protocol_check_tells_the_same_distribution_from_a_shifted_one():
    rng = np.random.default_rng(3)
    ref = rng.normal(0.5, 0.02, 16)
    same = rng.normal(0.5, 0.02, 16)
    shifted = rng.normal(0.56, 0.02, 16)
    for other, expect in ((same, True), (shifted, False)):
        rows = _rows("cg", "gripping", 1.0, 500, ref) + _rows(
            "cg-regula", "gripping", 1.0, 500, other, seed0=100
        )
        (check,) = lfl.protocol_checks(rows, statistics=("tan_triangle",))
        assert (check.check, check.reference) == ("cg-regula", "cg")
        assert check.same is expect
    # a wider spread with the same mean is caught by the spread test, not the means
    wide = rng.normal(0.5, 0.08, 16)
    rows = _rows("cg", "gripping", 1.0, 500, ref) + _rows(
        "cg-regula", "gripping", 1.0, 500, wide, seed0=100
    )
    (check,) = lfl.protocol_checks(rows, statistics=("tan_triangle",))
    assert check.p_spread < 0.01 and not check.same


def test_the_systematic_is_measured_at_n_or_carried_from_the_largest_smaller_n():
    g, f = ("fire", "gripping"), ("fire", "fixed")
    R = lfl.Reading
    pts = {
        (1.0, 500): {g: R("g", 0.50, 0.01, 16), f: R("f", 0.60, 0.01, 16)},
        (1.0, 1000): {g: R("g", 0.46, 0.01, 16), f: R("f", 0.552, 0.01, 16)},
        (1.0, 3000): {g: R("g", 0.40, 0.01, 8)},
        (0.1, 3000): {g: R("g", 0.20, 0.01, 8)},
    }
    here = lfl.carried_systematic(pts, 1.0, 1000, 0.46)
    assert here.measured_at == 1000 and math.isclose(here.error, 0.092)
    far = lfl.carried_systematic(pts, 1.0, 3000, 0.40)  # N = 1000's +20%, not N = 500's
    assert far.measured_at == 1000 and math.isclose(far.relative, 0.2)
    assert math.isclose(far.error, 0.08) and "carried from N = 1000" in far.text()
    assert lfl.carried_systematic(pts, 1.0, 300, 0.5) is None  # nothing at N <= 300
    assert lfl.carried_systematic(pts, 0.1, 3000, 0.2) is None  # the default reading alone


def test_a_reading_of_one_pile_lends_no_systematic():
    g, c = ("fire", "gripping"), ("cg-continued", "gripping")
    rows = _rows(*g, 1.0, 3000, [0.38, 0.40, 0.37, 0.39]) + _rows(*c, 1.0, 3000, [0.30])
    (row,) = lfl.matrix(lfl.points(rows))
    assert row.systematic is not None and row.systematic.others == ()
    assert lfl.carried_systematic(lfl.points(rows), 1.0, 3000, 0.385) is None


def test_the_default_verdict_differs_only_beyond_the_carried_systematic():
    g, f = ("fire", "gripping"), ("fire", "fixed")
    R = lfl.Reading
    law = paper.tan_phi(0.1, 3000)
    pts = {(0.1, 1000): {g: R("g", 0.20, 0.002, 16), f: R("f", 0.26, 0.002, 16)}}  # +30%
    off = law * 1.25  # 25% above the law: many sigma, but within two carried systematics
    bare, none = lfl.default_verdict({}, 0.1, 3000, off, 0.002)
    assert none is None and not bare.consistent  # no other reading: the bare verdict
    v, carried = lfl.default_verdict(pts, 0.1, 3000, off, 0.002)
    assert carried.measured_at == 1000 and math.isclose(carried.error, 0.3 * off)
    assert v.consistent and "over g, f" in v.text
    far, _ = lfl.default_verdict(pts, 0.1, 3000, law * 3.0, 0.002)  # 2 law > 2 x 0.3 x 3 law
    assert not far.consistent and "beyond 2 systematic errors" in far.text
