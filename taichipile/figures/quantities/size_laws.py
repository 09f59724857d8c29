"""Size laws of the fluctuations: delta phi (the spread of phi over piles) and
R = W / z_max against N, against eqs. (finW) and (R) (both ~ N^-1/4 for alpha = 1/2).

Reads ``extract.fluctuation_laws`` at the mu nearest 0.01, 0.1 and 1 (disjoint seeds
across N). No figure; one row per law and mu; no discussion.
"""

from __future__ import annotations

from .. import extract as ex
from ..extract import Data
from ..rows import FAILURES, Row, fmt, unavailable, verdict

NAME = "size_laws"
ROW_LABELS = ("size law of",)
FIGURES: dict = {}
LAWS = {  # name -> (what, the paper's equation)
    "delta_phi": ("delta phi (spread of phi over piles)", "eq. (finW)"),
    "R": ("R = W / z_max", "eq. (R)"),
}


def rows(data: Data) -> list[Row]:
    out = []
    for mu in data.three_mus() if data.standard else []:
        try:
            laws = ex.fluctuation_laws(data, mu)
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
