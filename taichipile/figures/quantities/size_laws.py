"""Size laws of the fluctuations: delta phi (the spread of phi over piles) and
R = W / z_max against N, against eqs. (finW) and (R) (both ~ N^-1/4 for alpha = 1/2).

Reads :func:`fluctuation_laws` at the mu nearest 0.01, 0.1 and 1 (disjoint seeds
across N). No figure; one row per law and mu; no discussion.
"""

from __future__ import annotations

import numpy as np

from ... import analysis as an
from ..extract import Data, Unavailable
from ..rows import FAILURES, Row, fmt, unavailable, verdict

NAME = "size_laws"
ROW_LABELS = ("size law of",)
FIGURES: dict = {}
LAWS = {  # name -> (what, the paper's equation)
    "delta_phi": ("delta phi (spread of phi over piles)", "eq. (finW)"),
    "R": ("R = W / z_max", "eq. (R)"),
}


# --------------------------------------------------------------------------- fluctuations
def fluctuation_laws(data: Data, mu: float) -> dict[str, an.SizeLaw]:
    """delta phi(N), the spread of phi over the piles of each size, against eq. (finW)
    (delta phi ~ (L/lambda)^(alpha - 1) ~ N^((alpha - 1)/2), -1/4 for alpha = 1/2), and
    R(N) = W / z_max at the final state against eq. (R) (the same exponent); sizes on
    disjoint seeds (figures.scales), so the points are independent."""
    ns, dphi, dphi_err, R, R_err = [], [], [], [], []
    for n in data.sizes(mu):
        s = data.standard[(mu, n)].summary
        k = int(s.count("phi"))
        if k < 3:
            continue
        sd = float(np.sqrt(s.var("phi")))
        ns.append(n)
        dphi.append(sd)
        dphi_err.append(an.spread_err(sd, k))
        r = s.roughness()
        last = int(np.argmax(r["n"]))
        z = float(s.mean("apex_height"))
        R.append(float(r["W"][last]) / z if r["n"][last] == n else float("nan"))
        R_err.append(float(r["W_err"][last]) / z if r["n"][last] == n else float("nan"))
    out = {}
    for name, y, e in (("delta_phi", dphi, dphi_err), ("R", R, R_err)):
        try:
            out[name] = an.size_law(ns, y, e, predicted=-0.25)
        except ValueError:
            continue
    if not out:
        raise Unavailable(f"mu = {mu:g}: fewer than 3 sizes with 3 piles or more")
    return out


def rows(data: Data) -> list[Row]:
    out = []
    for mu in data.three_mus() if data.standard else []:
        try:
            laws = fluctuation_laws(data, mu)
        except FAILURES as e:
            out.append(unavailable(f"size law of delta phi at mu = {mu:g}", "N^-1/4", str(e)))
            continue
        for name, law in laws.items():
            what, eq = LAWS[name]
            out.append(
                Row(
                    f"size law of {what} at mu = {mu:g}",
                    f"~ N^-1/4 ({eq}, alpha = 1/2)",
                    f"N^{fmt(law.x, law.err)}",
                    f"N = {', '.join(str(int(v)) for v in law.n)}, disjoint seeds; "
                    + law.quality.text(),
                    verdict(law.x, law.err, law.predicted, None, law.quality),
                    law.x,
                    law.err,
                    law.predicted,
                )
            )
    return out


def discussion(data: Data) -> list[str]:
    return []
