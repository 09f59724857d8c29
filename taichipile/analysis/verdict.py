"""The one verdict rule: a measured value against a reference (the paper's number with its
printed precision, or another measurement with its error).

:func:`verdict` gives one of

* ``consistent``: the difference is within ``THRESHOLD`` combined standard errors
  (the value's and the reference's, in quadrature);
* ``differs``: beyond them (and beyond ``THRESHOLD`` systematic errors, when one is given);
* ``fit rejected``: the value comes from a fit whose chi^2 test fails
  (:class:`~taichipile.analysis.fits.FitQuality`): no verdict on its parameters, even
  where another estimate of the same number (a mean over piles) is quoted beside it;
* ``not measurable``: no finite value;
* ``no reference``: nothing to compare with (the paper prints no number there);
* ``no error bar``: neither side has an uncertainty.

``systematic`` is the spread of the statistic over the readings the paper leaves open
(``readings`` names them): a verdict says *differs* only when the difference exceeds
``THRESHOLD`` times both the statistical and the systematic error. It is off (None) until
a row measures one.

>>> verdict(2.6, 0.02, 2.5, 0.05).text   # 0.1 against hypot(0.02, 0.05)
'consistent (1.9\u03c3)'
>>> verdict(2.7, 0.02, 2.5, 0.05).text
'**differs** (3.7\u03c3)'
>>> v = verdict(2.7, 0.02, 2.5, 0.05, systematic=0.15, readings=("floor", "relaxation"))
>>> v.kind, v.text
('consistent', 'consistent (3.7\u03c3; within 2 systematic errors over floor, relaxation)')
>>> from taichipile.analysis.fits import fit_quality
>>> verdict(0.4, 0.1, 0.39, 0.005, fit=fit_quality(4.0, 18)).kind
'fit rejected'
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from .fits import FitQuality

THRESHOLD = 2.0  # standard errors within which two numbers are called consistent

CONSISTENT = "consistent"
DIFFERS = "differs"
FIT_REJECTED = "fit rejected"
NOT_MEASURABLE = "not measurable"
NO_REFERENCE = "no reference"
NO_ERROR = "no error bar"
KINDS = (CONSISTENT, DIFFERS, FIT_REJECTED, NOT_MEASURABLE, NO_REFERENCE, NO_ERROR)


class Quoted(Protocol):  # taichipile.paper.Quoted: a number with its printed precision
    value: float

    @property
    def precision(self) -> float: ...


@dataclass(frozen=True)
class Verdict:
    """``kind`` (one of :data:`KINDS`), ``sigma`` the signed difference over the combined
    statistical error (value - reference; NaN without one), ``ratio`` the difference over
    the reference's precision where the value has no error bar, ``systematic_sigma`` the
    difference over the systematic error (NaN without one), and what the text needs."""

    kind: str
    sigma: float = math.nan
    ratio: float = math.nan
    systematic_sigma: float = math.nan
    readings: tuple[str, ...] = ()
    fit: FitQuality | None = None
    threshold: float = THRESHOLD

    @property
    def consistent(self) -> bool:
        return self.kind == CONSISTENT

    @property
    def differs(self) -> bool:
        return self.kind == DIFFERS

    @property
    def above(self) -> bool:
        """The value stands significantly above the reference (a one-sided reading)."""
        return self.kind == DIFFERS and self.sigma > 0

    @property
    def below(self) -> bool:
        return self.kind == DIFFERS and self.sigma < 0

    @property
    def text(self) -> str:
        """The verdict as the report prints it."""
        k = abs(self.sigma)
        if self.kind == FIT_REJECTED:
            return f"**fit rejected** ({self.fit.text()}): no verdict on its parameters"
        if self.kind in (NOT_MEASURABLE, NO_REFERENCE):
            return "-"
        if self.kind == NO_ERROR:
            return "no error bar"
        if not math.isfinite(self.sigma):  # the value has no error bar: the paper's precision
            word = "close" if self.kind == CONSISTENT else "differs"
            return f"{word} (no error bar; {self.ratio:.1f}x the paper's precision)"
        sys = ""
        if math.isfinite(self.systematic_sigma):
            over = ", ".join(self.readings) or "the readings"
            rel = "within" if abs(self.systematic_sigma) <= self.threshold else "beyond"
            sys = f"; {rel} {self.threshold:g} systematic errors over {over}"
        if self.kind == CONSISTENT:
            return f"consistent ({k:.1f}\u03c3{sys})"
        return f"**differs** ({k:.1f}\u03c3{sys})"


def verdict(
    value: float,
    err: float,
    reference: float | Quoted | None,
    reference_err: float | None = None,
    *,
    fit: FitQuality | None = None,
    systematic: float | None = None,
    readings: tuple[str, ...] = (),
    threshold: float = THRESHOLD,
) -> Verdict:
    """``value`` +- ``err`` against ``reference`` (a number, or a quoted number whose
    ``precision`` is its error) +- ``reference_err`` (default: the quoted precision, else
    0). ``fit``: the goodness of the fit the value comes from (a rejected fit gives no
    verdict). ``systematic`` (with the ``readings`` it spans): see the module docstring."""
    if fit is not None and fit.rejected:
        return Verdict(FIT_REJECTED, fit=fit, threshold=threshold)
    if value is None or not math.isfinite(value):
        return Verdict(NOT_MEASURABLE, threshold=threshold)
    if reference is None:
        return Verdict(NO_REFERENCE, threshold=threshold)
    ref = float(getattr(reference, "value", reference))
    if reference_err is None:
        reference_err = float(getattr(reference, "precision", 0.0))
    stat = err if err is not None and math.isfinite(err) else math.nan
    total = math.hypot(0.0 if math.isnan(stat) else stat, reference_err)
    if total <= 0:
        return Verdict(NO_ERROR, threshold=threshold)
    diff = value - ref
    k = diff / total
    if math.isnan(stat):  # the reference's precision alone: a ratio, not a significance
        kind = CONSISTENT if abs(k) <= threshold else DIFFERS
        return Verdict(kind, ratio=abs(k), threshold=threshold)
    ks = math.nan
    beyond = abs(k) > threshold
    if systematic is not None:
        if not (math.isfinite(systematic) and systematic >= 0):
            raise ValueError(f"systematic={systematic!r}: must be a finite error >= 0")
        ks = diff / systematic if systematic > 0 else math.copysign(math.inf, diff)
        beyond = beyond and abs(ks) > threshold
    return Verdict(
        DIFFERS if beyond else CONSISTENT,
        sigma=k,
        systematic_sigma=ks,
        readings=tuple(readings),
        fit=fit,
        threshold=threshold,
    )
