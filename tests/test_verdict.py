"""The one verdict rule (taichipile.analysis.verdict): consistent / differs / fit rejected /
not measurable, the paper's printed precision, the optional systematic error, and the rows
that go through it (the dip rule; the growth roughness rule: tests/test_growth_row.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taichipile import analysis as an
from taichipile import paper
from taichipile.analysis.basepressure import Dip, n_c_bounds
from taichipile.analysis.verdict import (
    CONSISTENT,
    DIFFERS,
    FIT_REJECTED,
    NO_ERROR,
    NO_REFERENCE,
    NOT_MEASURABLE,
)


def test_the_threshold_is_two_combined_standard_errors():
    # 0.625 against hypot(0.1875, 0.25) = 0.3125 (exact in binary): 2 sigma is consistent
    at = an.verdict(3.125, 0.1875, 2.5, 0.25)
    assert at.kind == CONSISTENT and at.sigma == 2.0
    beyond = an.verdict(3.126, 0.1875, 2.5, 0.25)
    assert beyond.kind == DIFFERS and beyond.above and not beyond.below
    assert an.verdict(1.875, 0.1875, 2.5, 0.25).sigma == -2.0
    assert an.verdict(1.874, 0.1875, 2.5, 0.25).below


def test_a_quoted_number_brings_its_printed_precision():
    """C1 = 2.5 is read as 2.5 +- 0.05 (half a unit of its last digit), phi_max = 24 deg
    as 24 +- 0.5 deg: the reference's error when none is given."""
    assert paper.C1.precision == paper.printed_precision("2.5") == 0.05
    assert paper.PHI_MAX_DEG.precision == 0.5
    v = an.verdict(2.6, 0.02, paper.C1)
    assert v.sigma == pytest.approx(0.1 / math.hypot(0.02, 0.05))
    assert v.text == "consistent (1.9\u03c3)"
    # an explicit reference error (another measurement) replaces the precision
    assert an.verdict(2.6, 0.02, paper.C1, 0.0).sigma == pytest.approx(5.0)


def test_a_rejected_fit_gives_no_verdict_whatever_the_numbers():
    bad, good = an.fit_quality(4.0, 18), an.fit_quality(1.0, 18)
    assert bad.rejected and not good.rejected
    for value in (0.39, 0.5, float("nan")):
        v = an.verdict(value, 0.1, 0.39, 0.005, fit=bad)
        assert v.kind == FIT_REJECTED and not v.consistent and not v.differs
        assert v.text.startswith("**fit rejected** (chi2/dof = 4 over 18 dof")
    assert an.verdict(0.4, 0.1, 0.39, 0.005, fit=good).consistent
    # a fit without degrees of freedom cannot be rejected: the value is judged
    assert an.verdict(0.4, 0.1, 0.39, 0.005, fit=an.fit_quality(9.0, 0)).consistent


def test_nothing_to_measure_or_compare_is_said_so():
    assert an.verdict(float("nan"), 0.1, 0.39).kind == NOT_MEASURABLE
    assert an.verdict(None, 0.1, 0.39).kind == NOT_MEASURABLE
    assert an.verdict(0.4, 0.1, None).kind == NO_REFERENCE
    assert an.verdict(0.4, float("nan"), 0.39, 0.0).kind == NO_ERROR
    assert an.verdict(0.4, 0.1, None).text == "-"
    # no error bar on the value: judged by the paper's precision alone, said so
    v = an.verdict(0.41, float("nan"), 0.39, 0.005)
    assert v.kind == DIFFERS and math.isnan(v.sigma)
    assert v.text == "differs (no error bar; 4.0x the paper's precision)"


def test_differs_needs_both_the_statistical_and_the_systematic_error_exceeded():
    """Issue 22's column: the difference 0.2 is 10 statistical errors; with a systematic
    error of 0.15 over the readings it is within 2 of them (consistent), with 0.05
    beyond (differs); without one the statistics alone decide."""
    readings = ("relaxation", "floor")
    plain = an.verdict(2.7, 0.02, 2.5, 0.0)
    assert plain.differs and math.isnan(plain.systematic_sigma) and plain.readings == ()
    wide = an.verdict(2.7, 0.02, 2.5, 0.0, systematic=0.15, readings=readings)
    assert wide.consistent and wide.systematic_sigma == pytest.approx(0.2 / 0.15)
    assert "within 2 systematic errors over relaxation, floor" in wide.text
    narrow = an.verdict(2.7, 0.02, 2.5, 0.0, systematic=0.05, readings=readings)
    assert narrow.differs and "beyond 2 systematic errors over relaxation, floor" in narrow.text
    # within the statistical error: consistent, however small the systematic
    assert an.verdict(2.51, 0.02, 2.5, 0.0, systematic=0.0).consistent
    assert an.verdict(2.7, 0.02, 2.5, 0.0, systematic=0.0).differs
    with pytest.raises(ValueError, match="systematic"):
        an.verdict(2.7, 0.02, 2.5, 0.0, systematic=-0.1)
    with pytest.raises(ValueError, match="systematic"):
        an.verdict(2.7, 0.02, 2.5, 0.0, systematic=float("nan"))


def test_the_dip_rule_is_the_verdict_against_zero():
    """Dip.seen and n_c_bounds ask the verdict whether the significance stands above
    zero: the same answers as 'finite and > 2' on every kind of value."""
    rng = np.random.default_rng(3)
    sig = np.concatenate([rng.normal(0, 3, 200), [2.0, -2.0, 2.0000001, np.nan, np.inf]])
    for k in sig:
        dip = Dip(k, 1.0, k, 0.0, k, 1.0)
        assert dip.seen() == bool(np.isfinite(k) and k > 2.0)
        assert dip.seen(3.0) == bool(np.isfinite(k) and k > 3.0)
    sizes = np.array([100.0, 200.0, 400.0, 800.0])
    assert n_c_bounds(sizes, np.array([0.5, 1.0, 2.5, 3.0]), 2.0) == (400.0, 200.0)
    assert n_c_bounds(sizes, np.array([2.5, np.nan, 2.5, 3.0]), 2.0) == (400.0, 200.0)
