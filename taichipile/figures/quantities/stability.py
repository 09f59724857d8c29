"""The stability claim phi* = phi: Y = R / (P sin phi) <= 1 inside the pile and = 1 at
its surface (marginal stability).

Reads the folded mean stress field of the largest N at the mu nearest 1
(``analysis.stability``). No figure of its own (``psidir`` colours the principal axes by
Y); two rows; no discussion.
"""

from __future__ import annotations

from ... import analysis as an
from .. import extract as ex
from ..extract import Data
from ..rows import FAILURES, Row, fmt, unavailable, verdict

NAME = "stability"
ROW_LABELS = ("stability Y",)
FIGURES: dict = {}


def rows(data: Data) -> list[Row]:
    try:
        pt_y = data.largest(data.nearest_mu(1.0))
        st = an.stability(ex.stress_field(pt_y, folded=True))
    except FAILURES as e:
        return [unavailable("stability Y", "Y <= 1 everywhere", str(e))]
    where = f"{pt_y.label()}, {pt_y.n_piles} piles, {st.n_plaquettes} bulk plaquettes"
    return [
        Row(
            f"stability Y = R/(P sin phi) over the pile, mu = {pt_y.mu:g}",
            "Y <= 1 everywhere (phi* = phi)",
            f"median {st.median:.2f}, 90th percentile {st.p90:.2f}; Y > 1 in "
            f"{100 * st.fraction_above:.0f}% "
            f"({100 * st.significant_above:.0f}% beyond 2\u03c3)",
            where + "; phi the pile's own angle of repose",
            "**differs**" if st.significant_above > 0.05 else "consistent",
            st.fraction_above,
        ),
        Row(
            f"stability Y at the surface (0.8 < S <= 1), mu = {pt_y.mu:g}",
            "Y = 1 (marginal stability)",
            fmt(st.surface, st.surface_err),
            where,
            verdict(st.surface, st.surface_err, 1.0, None),
            st.surface,
            st.surface_err,
            1.0,
        ),
    ]


def discussion(data: Data) -> list[str]:
    return []
