"""Small shared helpers of the analysis layer (numpy and scipy only)."""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Sequence

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ..pile import Pile


def as_piles(piles: Pile | Iterable[Pile]) -> list[Pile]:
    """One pile or an iterable of piles, as a non-empty list."""
    if isinstance(piles, Pile):
        return [piles]
    out = list(piles)
    if not out:
        raise ValueError("no piles given: pass a Pile or a non-empty list of piles")
    for p in out:
        if not isinstance(p, Pile):
            raise ValueError(f"expected Pile objects, got {type(p).__name__}")
    return out


def sem(values: np.ndarray, axis: int = 0) -> np.ndarray:
    """Standard error of the mean along ``axis`` (NaN with fewer than two samples)."""
    v = np.asarray(values, dtype=float)
    n = np.sum(np.isfinite(v), axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        s = np.nanstd(v, axis=axis, ddof=1) / np.sqrt(n)
    return np.where(n >= 2, s, np.nan)


def is_large(pile: Pile) -> np.ndarray:
    """(N,) bool: the large grains (radius above the mean of the two radii)."""
    m = pile.params.model
    return pile.radius > 0.5 * (m.radius_small + m.radius_large)


def pile_cluster(pile: Pile) -> np.ndarray:
    """(N,) bool: the grains of the pile proper.

    The pile proper is the connected component of the grain-grain contact graph that
    holds the most mass. Grains that rolled off and lie alone on the floor (no contact
    with the pile) are not part of it. A pile without contacts is one cluster when it
    has a single grain; otherwise the heaviest grain alone.
    """
    n = pile.n
    if n == 0:
        return np.zeros(0, bool)
    c = pile.contacts
    graph = coo_matrix((np.ones(len(c)), (c.i, c.j)), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    mass = np.bincount(labels, weights=pile.mass, minlength=labels.max() + 1)
    return labels == int(np.argmax(mass))


def group_by(piles: Sequence[Pile], key) -> dict:
    """Piles grouped by ``key(pile)``, keys in sorted order."""
    groups: dict = {}
    for p in piles:
        groups.setdefault(key(p), []).append(p)
    return dict(sorted(groups.items()))


def weighted_linear_fit(
    basis: np.ndarray, y: np.ndarray, err: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, float]:
    """Least squares y ~ basis @ c. Returns (c, cov, chi2 per degree of freedom).

    With ``err`` (all finite and > 0) the fit is weighted and ``cov`` is the absolute
    covariance; otherwise the residual variance scales it (ordinary least squares).
    """
    basis = np.asarray(basis, dtype=float)
    y = np.asarray(y, dtype=float)
    n, k = basis.shape
    if n < k:
        raise ValueError(f"a fit of {k} parameters needs at least {k} points, got {n}")
    weighted = err is not None and np.all(np.isfinite(err)) and np.all(np.asarray(err) > 0)
    w = 1.0 / np.asarray(err, dtype=float) if weighted else np.ones(n)
    a = basis * w[:, None]
    b = y * w
    c, *_ = np.linalg.lstsq(a, b, rcond=None)
    res = b - a @ c
    dof = n - k
    chi2 = float(res @ res / dof) if dof > 0 else np.nan
    cov = np.linalg.pinv(a.T @ a)
    if not weighted:
        cov = cov * (chi2 if dof > 0 else np.nan)
    return c, cov, chi2 if weighted else np.nan
