"""Goodness of fit: a weighted fit whose chi^2 its points do not allow is rejected.

A rejected fit's parameters are not compared with anything, and its errors are never
scaled up by sqrt(chi2/dof) to make it pass: the law does not describe the points, and
the report says so and compares model-free numbers instead.

>>> fit_quality(1.1, 10).rejected, fit_quality(160.0, 5).rejected
(False, True)
>>> fit_quality(160.0, 5).text()
'chi2/dof = 1.6e+02 over 5 dof, p = 1.2e-170'
"""

from __future__ import annotations

import math
from dataclasses import dataclass

REJECT_P = 1e-3  # a fit whose chi2 is this unlikely for its dof is rejected


@dataclass(frozen=True)
class FitQuality:
    chi2_dof: float
    dof: int
    p_value: float  # probability of a chi2 at least this large if the law were right

    @property
    def known(self) -> bool:
        return self.dof > 0 and math.isfinite(self.chi2_dof)

    @property
    def rejected(self) -> bool:
        return self.known and self.p_value < REJECT_P

    def text(self) -> str:
        if not self.known:
            return "no goodness of fit (no degrees of freedom or no error bars)"
        p = "p < 1e-300" if self.p_value < 1e-300 else f"p = {self.p_value:.2g}"  # underflow
        return f"chi2/dof = {self.chi2_dof:.2g} over {self.dof} dof, {p}"


def fit_quality(chi2_dof: float, dof: int) -> FitQuality:
    """The chi^2 test of a weighted fit with reduced chi^2 ``chi2_dof`` and ``dof``."""
    dof = int(dof)
    if dof <= 0 or not math.isfinite(chi2_dof):
        return FitQuality(float(chi2_dof), dof, float("nan"))
    from scipy.stats import chi2 as chi2_dist  # here: scipy.stats takes 0.8 s to import

    return FitQuality(float(chi2_dof), dof, float(chi2_dist.sf(chi2_dof * dof, dof)))
