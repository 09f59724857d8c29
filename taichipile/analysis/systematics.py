"""Readings the paper leaves open, as a measured systematic error.

The paper fixes neither how the floor's tangential spring is loaded nor which solver
grows the pile beyond "conjugate gradient minimization"; each such choice is a
*reading* of the paper. A statistic measured under several readings (same N, same
definition, independent piles) has a statistical error per reading and a systematic
error: the largest shift from the default reading. This module owns that arithmetic
and the comparison of a set of readings with one of the paper's laws; it works on
plain numbers (means and standard errors over piles), never on piles or files. (A size
exponent per reading is :func:`taichipile.analysis.size_law` of that reading's means.)

>>> grip = Reading("floor=gripping", 0.206, 0.002, 16)
>>> fixed = Reading("floor=fixed", 0.254, 0.004, 16)
>>> s = systematic(grip, [fixed])
>>> round(s.error, 3), s.largest.name
(0.048, 'floor=fixed')
>>> c = compare_readings([grip, fixed], law=0.160, law_err=0.002)
>>> c.verdict
'differs under every reading'
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .verdict import THRESHOLD as K_SIGMA
from .verdict import Verdict, verdict


@dataclass(frozen=True)
class Reading:
    """One reading's measurement of a statistic: ``name`` (e.g. 'floor=fixed'),
    ``value`` (mean over piles), ``err`` (its standard error), ``count`` (piles)."""

    name: str
    value: float
    err: float
    count: int

    def pull(self, other: Reading) -> float:
        """|self - other| in their combined standard errors (NaN without errors)."""
        e = math.hypot(self.err, other.err)
        return abs(self.value - other.value) / e if e > 0 else math.nan


@dataclass(frozen=True)
class Systematic:
    """The systematic error of a statistic over the readings measured.

    ``default`` is the reading every other is compared with; ``others`` the readings
    that moved away from it. ``error`` is the largest |shift| (0 with no other reading),
    ``largest`` the reading that gives it.
    """

    default: Reading
    others: tuple[Reading, ...]

    @property
    def shifts(self) -> tuple[float, ...]:
        return tuple(o.value - self.default.value for o in self.others)

    @property
    def error(self) -> float:
        return max((abs(s) for s in self.shifts), default=0.0)

    @property
    def largest(self) -> Reading:
        if not self.others:
            return self.default
        return self.others[int(np.argmax(np.abs(self.shifts)))]

    @property
    def readings(self) -> tuple[str, ...]:
        """The names of every reading the systematic spans, the default first."""
        return (self.default.name, *(o.name for o in self.others))


def systematic(default: Reading, others: Sequence[Reading]) -> Systematic:
    """The systematic error of ``default`` over the alternative readings ``others``."""
    return Systematic(default, tuple(others))


@dataclass(frozen=True)
class LawComparison:
    """A set of readings against one law: each reading's pull (|value - law| in the
    combined error of the reading and the law's quoted precision) and the verdict
    over all of them: 'consistent under every reading', 'differs under every reading'
    (all on one side of the law; with one reading, '... under the one reading measured
    (R)'), 'the readings bracket the law: A below, B above' (each differs, but the law
    lies within their systematic spread), or 'depends on the reading: consistent under
    A; differs under B'."""

    law: float
    law_err: float
    readings: tuple[Reading, ...]
    verdicts: tuple[Verdict, ...]  # each reading's, from the one verdict rule
    k: float

    @property
    def pulls(self) -> tuple[float, ...]:
        return tuple(abs(v.sigma) for v in self.verdicts)

    @property
    def agrees(self) -> tuple[bool, ...]:
        return tuple(v.consistent for v in self.verdicts)

    @property
    def verdict(self) -> str:
        if not self.readings:
            return "not measurable"
        if len(self.readings) == 1:  # "every reading" would claim readings never grown
            word = "consistent" if self.agrees[0] else "differs"
            return f"{word} under the one reading measured ({self.readings[0].name})"
        if all(self.agrees):
            return "consistent under every reading"
        if not any(self.agrees):
            below = [r.name for r in self.readings if r.value < self.law]
            above = [r.name for r in self.readings if r.value > self.law]
            if below and above:
                return (
                    f"the readings bracket the law: {', '.join(below)} below, "
                    f"{', '.join(above)} above"
                )
            return "differs under every reading"
        ok = ", ".join(r.name for r, a in zip(self.readings, self.agrees) if a)
        bad = ", ".join(r.name for r, a in zip(self.readings, self.agrees) if not a)
        return f"depends on the reading: consistent under {ok}; differs under {bad}"


def compare_readings(
    readings: Sequence[Reading], law: float, law_err: float, k: float = K_SIGMA
) -> LawComparison:
    """Compare every reading with ``law`` +- ``law_err`` (the paper's printed precision),
    each through :func:`taichipile.analysis.verdict.verdict`."""
    vs = tuple(verdict(r.value, r.err, law, law_err, threshold=k) for r in readings)
    return LawComparison(law, law_err, tuple(readings), vs, k)


def judged(s: Systematic, law: float, law_err: float, k: float = K_SIGMA) -> Verdict:
    """The default reading against the law with the systematic over every reading: the
    one verdict rule's 'differs' only beyond both errors."""
    return verdict(
        s.default.value,
        s.default.err,
        law,
        law_err,
        systematic=s.error if s.others else None,
        readings=s.readings if s.others else (),
        threshold=k,
    )
