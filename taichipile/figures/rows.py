"""What every quantity's report rows share: :class:`Row`, :func:`fmt`, :func:`verdict`
(the analysis library's one rule, :func:`taichipile.analysis.verdict`, with the paper's
printed precision), :func:`unavailable` and :func:`paragraphs`.

A leaf of :mod:`taichipile.figures`: it imports no other module of the package, so that
the quantity modules, the scales and the report can all import it without a cycle.

>>> fmt(0.4251, 0.0043)
'0.4251 \u00b1 0.0043'
>>> verdict(2.6, 0.02, 2.5, "2.5")  # 0.1 against hypot(0.02, 0.05): within 2 sigma
'consistent (1.9\u03c3)'
>>> verdict(2.7, 0.02, 2.5, "2.5")
'**differs** (3.7\u03c3)'
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import analysis as an
from .. import paper

FAILURES = (ValueError, RuntimeError, ArithmeticError, np.linalg.LinAlgError)


def fmt(v: float, e: float | None = None, unit: str = "") -> str:
    """``v +- e`` with e to 2 significant digits (v to the same decimal)."""
    if v is None or not np.isfinite(v):
        return "n/a"
    if e is None or not np.isfinite(e) or e <= 0:
        return f"{v:.4g}{unit}"
    d = max(0, 1 - int(math.floor(math.log10(e))))
    d = min(d, 8)
    return f"{v:.{d}f} \u00b1 {e:.{d}f}{unit}"


@dataclass
class Row:
    """One comparison: ``label`` (starting with one of the registry's ROW_LABELS where it
    is one of those), the paper's text, the measured text, where it comes from, and the
    verdict."""

    label: str
    paper: str
    measured: str
    source: str
    verdict: str
    value: float = float("nan")
    err: float = float("nan")
    paper_value: float | None = None
    notes: list[str] = field(default_factory=list)


def judge(
    v: float,
    e: float,
    paper_value: float | None,
    paper_text: str | None,
    fit: an.FitQuality | None = None,
    **kwargs: Any,
) -> an.Verdict:
    """The analysis library's verdict of ``v +- e`` against the paper's ``paper_value``
    read with the precision of ``paper_text`` as printed (none without a text); ``fit``
    the goodness of the fit ``v`` comes from; ``kwargs``: ``systematic``, ``readings``."""
    prec = paper.printed_precision(paper_text) if paper_text else 0.0
    return an.verdict(v, e, paper_value, prec, fit=fit, **kwargs)


def verdict(
    v: float,
    e: float,
    paper_value: float | None,
    paper_text: str | None,
    fit: an.FitQuality | None = None,
) -> str:
    """The text of :func:`judge`: 'consistent (k sigma)', '**differs** (k sigma)',
    '**fit rejected** (...)', or '-' with nothing to compare."""
    return judge(v, e, paper_value, paper_text, fit).text


def unavailable(label: str, paper: str, why: str) -> Row:
    """The row of a quantity that the campaign cannot give, saying why."""
    return Row(label, paper, "not measured", why, "-")


def paragraphs(data: Any, *items: Callable[[Any], list[str]]) -> list[str]:
    """The discussion paragraphs of ``items`` (``_d_<what>(data)`` each); one that fails
    says so in one line instead."""
    out = []
    for item in items:
        try:
            out += item(data)
        except FAILURES as e:
            out.append(f"({item.__name__[3:]}: no discussion, {type(e).__name__}: {e})")
    return out
