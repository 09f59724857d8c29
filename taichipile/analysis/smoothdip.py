"""A base-pressure dip that does not depend on a cell layout (issue 22 section 3).

Cells of 4 lambda read the floor row's layering: a small first grain alone in the centre
cell reads as a dip with cells centred on the axis and as a bump with a cell edge there
(:mod:`taichipile.analysis.artefact`). Here each floor grain's force is spread by a
Gaussian kernel of width ``KERNEL_SIGMA`` fixed in advance (about two floor grains each
side), so no boundary is placed anywhere.

Definitions
-----------
* **Smoothed pressure** of one pile, normalised as :mod:`.basepressure` does
  (``M g / (2 x_max)``, the pile proper's grains, the magnitude of each floor force):
  ``p(x) = sum_i F_i G_sigma(x - x_i) / (M g / (2 x_max))``; it integrates to the
  same total as the footprint profile.
* **Folded**: ``(p(x) + p(-x)) / 2`` on ``x >= 0``.
* **Dip** of one pile: the mean of its folded profile over the window
  ``DIP_WINDOW`` x ``x_max`` (as the cell dip) minus its value at the axis; the ensemble
  depth is the mean over piles with its standard error, and where no dip is seen
  (depth < 2 errors) the one-sided 95% upper bound ``max(depth, 0) + 1.645 err``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..pile import Pile
from .basepressure import CELL, DIP_WINDOW, _one

KERNEL_SIGMA = 4.0  # [lambda]: fixed before any pile was measured with it
GRID_STEP = 0.5  # [lambda]: the folded profile's sampling
UPPER_Z = 1.645  # one-sided 95%


def smoothed_profile(
    x_floor: np.ndarray, force: np.ndarray, norm: float, grid: np.ndarray, sigma: float
) -> np.ndarray:
    """sum_i force_i G_sigma(grid - x_i) / norm: the kernel estimate of the pressure.

    >>> g = np.arange(-50.0, 50.0, 0.05)
    >>> p = smoothed_profile(np.array([-3.0, 0.0, 4.0]), np.array([1.0, 2.0, 1.0]), 0.5, g, 2.0)
    >>> round(float(p.sum() * 0.05), 6)  # the total force over the norm
    8.0
    """
    if not sigma > 0:
        raise ValueError(f"sigma={sigma!r}: must be > 0")
    d = (np.asarray(grid, float)[:, None] - np.asarray(x_floor, float)[None, :]) / sigma
    kern = np.exp(-0.5 * d * d) / (sigma * math.sqrt(2 * math.pi))
    return kern @ np.asarray(force, float) / norm


@dataclass(frozen=True)
class PileDip:
    """One pile's folded smoothed profile (``x`` >= 0, ``p``), its ``x_max`` and dip."""

    x: np.ndarray
    p: np.ndarray
    x_max: float
    depth: float


def folded_dip(x: np.ndarray, p: np.ndarray, x_max: float) -> float:
    """Window mean of a folded profile (x >= 0 from the axis) minus its value at x = 0."""
    lo, hi = DIP_WINDOW
    inner = (x >= lo * x_max) & (x <= hi * x_max)
    if not inner.any():
        return math.nan
    return float(np.mean(p[inner]) - p[0])


def pile_dip(pile: Pile, sigma: float = KERNEL_SIGMA) -> PileDip:
    """The layout-free folded profile and dip of one pile."""
    _, force, _, norm, x_max, _, _, idx = _one(pile, "magnitude", CELL, "footprint")
    xf = pile.x[idx, 0]
    grid = np.arange(0.0, x_max + GRID_STEP, GRID_STEP)
    p = 0.5 * (
        smoothed_profile(xf, force, norm, grid, sigma)
        + smoothed_profile(xf, force, norm, -grid, sigma)
    )
    return PileDip(grid, p, x_max, folded_dip(grid, p, x_max))


@dataclass(frozen=True)
class SmoothDip:
    """The ensemble's layout-free dip: ``depth`` +- ``err`` over ``count`` piles; ``upper``
    the 95% upper bound where no dip is seen (NaN where one is); the mean folded profile
    ``p`` +- ``p_err`` on ``x / x_max`` (``u``), each pile's profile read at the same u."""

    depth: float
    err: float
    count: int
    upper: float
    u: np.ndarray
    p: np.ndarray
    p_err: np.ndarray
    sigma: float

    @property
    def significance(self) -> float:
        return self.depth / self.err if self.err > 0 else math.nan

    @property
    def seen(self) -> bool:
        return bool(self.significance > 2.0)


def ensemble_dip(dips: Sequence[PileDip], sigma: float = KERNEL_SIGMA) -> SmoothDip:
    """Mean and standard error over piles of their layout-free dips and profiles."""
    d = np.array([q.depth for q in dips if math.isfinite(q.depth)])
    if len(d) < 2:
        raise ValueError(f"an ensemble dip needs at least 2 measurable piles, got {len(d)}")
    depth = float(d.mean())
    err = float(d.std(ddof=1) / math.sqrt(len(d)))
    u = np.linspace(0.0, 1.0, 101)
    prof = np.array([np.interp(u * q.x_max, q.x, q.p) for q in dips])
    upper = math.nan if depth > 2 * err else max(depth, 0.0) + UPPER_Z * err
    return SmoothDip(
        depth=depth,
        err=err,
        count=len(d),
        upper=upper,
        u=u,
        p=prof.mean(axis=0),
        p_err=prof.std(axis=0, ddof=1) / math.sqrt(len(prof)),
        sigma=sigma,
    )
