"""Whether an ensemble statistic changes with a choice of the model: two ensembles' means
compared by Welch's t test from their moments (mean, standard error over piles, number
of piles), as a campaign summary keeps them.

The two ensembles must be independent piles (different seeds, or the same seeds under
models whose piles part after a few grains, as two floor readings or two solvers do).

>>> d = welch(0.50, 0.010, 16, 0.46, 0.012, 16)
>>> round(d.diff, 3), round(d.err, 4), round(d.t, 2), d.differs
(0.04, 0.0156, 2.56, True)
>>> welch(0.50, 0.010, 16, 0.49, 0.012, 16).differs
False
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy import stats

#: two-sided p below which two means differ (about 2 standard errors for many piles)
DIFFER_P = 0.05


@dataclass(frozen=True)
class MeanDifference:
    """a - b with its standard error, Welch's t, its Welch-Satterthwaite degrees of freedom
    and the two-sided p value."""

    diff: float
    err: float
    t: float
    dof: float
    p: float

    @property
    def differs(self) -> bool:
        """p < :data:`DIFFER_P` (False where the test is undefined)."""
        return bool(math.isfinite(self.p) and self.p < DIFFER_P)


def welch(
    mean_a: float, sem_a: float, n_a: int, mean_b: float, sem_b: float, n_b: int
) -> MeanDifference:
    """Welch's unequal-variance t test of mean_a = mean_b from the standard errors of the
    means (sem = sd / sqrt(n)); NaN t and p when either ensemble has fewer than 2 piles or
    both errors are zero."""
    diff = float(mean_a) - float(mean_b)
    err = math.hypot(float(sem_a), float(sem_b))
    nan = float("nan")
    if min(n_a, n_b) < 2 or not err > 0 or not math.isfinite(diff):
        return MeanDifference(diff, err, nan, nan, nan)
    va, vb = float(sem_a) ** 2, float(sem_b) ** 2
    dof = err**4 / (va**2 / (n_a - 1) + vb**2 / (n_b - 1))
    t = diff / err
    return MeanDifference(diff, err, t, dof, float(2.0 * stats.t.sf(abs(t), dof)))
