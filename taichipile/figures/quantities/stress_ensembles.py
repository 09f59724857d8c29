"""The paper's stress-field ensembles (issue 10, section 4) as grown: how many piles each
reached against the paper's 718, 1123 and 555, and whether the piles are as tall as the
paper's caption depths say (the inference of :mod:`taichipile.figures.stress_scale`,
checked on the grown piles).

A point is one of these ensembles when its N is :data:`~..stress_scale.STRESS_N` at its
mu and its seeds come from that point's own range (``stress_scale.seed_start``); a
campaign without them has no rows and no caveat. No figure: the Psi and s_ij curves at
the paper's rows are drawn by ``psilines`` and ``simsol`` (``extract.plotted_rows``).
"""

from __future__ import annotations

import numpy as np

from ... import paper
from ...analysis.pileheight import height_from_row
from .. import stress_scale as ss
from ..extract import Data, Point
from ..report import Row, fmt, verdict

NAME = "stress_ensembles"
ROW_LABELS = ()


def ensembles(data: Data) -> dict[float, Point]:
    """mu -> the campaign's point of the paper's stress ensemble at that mu."""
    out = {}
    for mu, n in ss.STRESS_N.items():
        p = data.standard.get((mu, n))
        if p is None:
            continue
        seeds = np.asarray(p.summary.per_pile("seed"), dtype=np.int64)
        lo = ss.seed_start(n)
        if seeds.size and np.all((seeds >= lo) & (seeds < lo + ss.STRESS_SEED_STRIDE)):
            out[mu] = p
    return out


def rows(data: Data) -> list[Row]:
    out = []
    for mu, p in ensembles(data).items():
        want = paper.STRESS_ENSEMBLES[mu]
        z = paper.STRESS_DEEPEST_Z[mu].value
        h_paper = height_from_row(z)
        h, h_err = float(p.summary.mean("apex_height")), float(p.summary.sem("apex_height"))
        # H ~ N^b with b ~ 0.4-0.5: rounding N to 10 moves H by up to b H 5 / N
        rounding = 0.5 * h * 5 / p.n
        out.append(
            Row(
                f"stress ensemble at mu = {mu:g}: piles grown (N = {p.n})",
                f"{want} realizations",
                f"{p.n_piles}",
                "the campaign's finished piles",
                "complete" if p.n_piles >= want else f"**short**: {p.n_piles} of {want}",
                float(p.n_piles),
            )
        )
        out.append(
            Row(
                f"stress ensemble at mu = {mu:g}: apex height H (N = {p.n})",
                f"H = {h_paper:.2f} (deepest row z = {z:.2f} + half a plaquette)",
                fmt(h, h_err),
                f"{p.n_piles} piles; N rounded to 10 moves H by up to {rounding:.2f}",
                verdict(h, float(np.hypot(h_err, rounding)), h_paper, f"{h_paper:.2f}"),
                h,
                h_err,
                h_paper,
            )
        )
    return out


def caveat(data: Data) -> list[str]:
    found = ensembles(data)
    if not found:
        return []
    reached = ", ".join(
        f"mu = {mu:g}, N = {p.n}: {p.n_piles} of {paper.STRESS_ENSEMBLES[mu]}"
        for mu, p in found.items()
    )
    nominal = ", ".join(str(n) for n in ss.STRESS_N.values())
    return [
        "**The paper's stress-field ensembles** (issue 10, section 4). The paper does not give "
        "their N; it is inferred from its captions' row depths with this model's heights "
        f"(docs/figures/stress/README.md: N = {nominal} nominal; 1230, 610, 510 if the "
        f"paper left its floor row out). Piles reached: {reached}. Figures that need a mu "
        "sweep or an N sweep cannot be drawn from these three points."
    ]


def discussion(data: Data) -> list[str]:
    return []


FIGURES: dict = {}
