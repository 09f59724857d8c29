"""The words of a growth-roughness fit (:class:`taichipile.analysis.roughness.
GrowthExponent`: W^2 = sigma_0^2 + A^2 L^(2 alpha) over the growth W(L) pooled over piles,
alpha's error by a jackknife over piles), one text for every report that quotes the
growth alpha: the like-for-like report (:mod:`.likeforlike`) and the summary reports' row
(:mod:`.quantities.roughness`, :mod:`.quantities.paper_roughness`).

The rule (issue 22 section 4): a verdict against the paper's alpha only where the fit
spans at least ``MIN_DECADES`` of L over at least ``MIN_GROWTH_PILES`` piles; below a
decade the text reads 'not measurable at this N' with the span it had.

A leaf above :mod:`.rows`: it imports the analysis library and :mod:`.rows` only.
"""

from __future__ import annotations

import math

from .. import paper
from ..analysis import likeforlike as lfl
from ..analysis.roughness import (
    FLOORED_ALPHA_MAX,
    MIN_DECADES,
    MIN_GROWTH_PILES,
    GrowthExponent,
)
from .rows import fmt

NOT_MEASURABLE = "not measurable at this N"


def alpha_text(g: GrowthExponent) -> str:
    """The fit's alpha with its jackknife error (none where the jackknife has none);
    at the fit's bound, says so; in brackets where the fit gives no measurement.

    >>> from taichipile.analysis.roughness import growth_exponent
    >>> alpha_text(growth_exponent([]))
    '-'
    """
    f = g.fit
    if f is None:
        return "-"
    alpha = fmt(f.alpha, g.err) if math.isfinite(g.err) else f"{f.alpha:.3f}"
    if f.alpha >= FLOORED_ALPHA_MAX - 1e-6:  # at the bound: no error, no verdict
        alpha = f"{FLOORED_ALPHA_MAX:g}, the fit's bound"
    return alpha if g.measurable else f"({alpha})"  # a fit, but no measurement


def growth_cells(g: GrowthExponent, mu: float) -> tuple[str, str, str, str]:
    """(L range and decades, sigma_0, alpha, verdict) of one point's growth fit. Under a
    decade of L: 'not measurable at this N'; a decade but too few piles for an error over
    them: 'no verdict yet'."""
    span = f"{g.span:.2f}" if math.isfinite(g.span) else "-"
    short = not g.span >= MIN_DECADES - 1e-12
    few = f"{g.piles} pile{'s' if g.piles != 1 else ''}: no error over piles"
    if g.fit is None:
        if short:
            text = f"{NOT_MEASURABLE} (L spans {span} decades)"
        elif g.piles < MIN_GROWTH_PILES:
            text = f"no verdict yet ({few}; L spans {span} decades)"
        else:
            text = f"{NOT_MEASURABLE} (fewer than 4 states with error bars; {span} decades)"
        return (f"{span} decades", "-", "-", text)
    f = g.fit
    rng = f"{f.L_range[0]:.1f}-{f.L_range[1]:.1f} ({span} decades)"
    alpha = alpha_text(g)
    if not g.measurable:
        if short:
            text = f"{NOT_MEASURABLE} (L spans {span} decades; a verdict needs {MIN_DECADES:g})"
        else:
            text = f"no verdict yet ({few})"
        return (rng, f"{f.sigma0:.2f}", alpha, text)
    if f.alpha >= FLOORED_ALPHA_MAX - 1e-6:
        return (rng, f"{f.sigma0:.2f}", alpha, "no verdict: α at the fit's bound")
    v = lfl.growth_verdict(g, mu)
    text = v.text if paper.roughness_alpha(mu) is not None else "the paper prints no α at this μ"
    return (rng, f"{f.sigma0:.2f}", alpha, text)
