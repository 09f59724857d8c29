"""Base pressure: the floor's force on the grains touching it, in symmetric cells.

Frame: storage frame, x from the deposition (symmetry) axis x = 0.

Definitions
-----------
* **The pile proper** is the contact-connected cluster holding the most mass
  (:func:`taichipile.analysis._util.pile_cluster`); grains that rolled away alone are
  left out of everything below (their number is reported).
* **Force per floor grain**: ``component='magnitude'`` (default, the paper's
  "amplitude of the force"): ``|F|`` of the floor force on the grain;
  ``component='normal'``: its vertical (normal) part ``F_y``.
* **Cells**: width ``cell`` = 4 lambda, centred at ``x = cell * k`` (k integer), so
  cell k covers ``[cell (k - 1/2), cell (k + 1/2))`` and the layout is mirror
  symmetric about the axis. Cells run over every k that holds a floor grain of any pile
  of the ensemble (all piles share one layout; a cell outside a pile has pressure 0).
  ``layout='edge'``: the cells are shifted by half a cell, so that a cell *edge* sits on
  the axis: cell k covers ``[cell k, cell (k + 1))`` (centre ``cell (k + 1/2)``), still
  mirror symmetric (cell k mirrors cell -1 - k). There is no centre cell: the first
  grain's floor row is split between the two innermost cells, so a dip that follows the
  centre cell's layout (one small grain in the centre cell) changes with it, and a dip
  of the pile does not (the floor-row artefact tested directly, issue 10).
* **Pressure** in a cell, ``method='footprint'`` (default): the floor forces of its
  grains over the length of floor they hold, ``sum_i F_i / sum_i w_i``. A floor grain's
  footprint ``w_i`` runs from the midpoint with its left floor neighbour to the midpoint
  with its right one (the outermost grains end at their outer edge), so the footprints
  tile the floor row and ``sum_k p_k L_k = sum F`` with ``L_k = sum_{i in k} w_i``.
  This is the paper's "force acting on each grain ... averaged in symmetric cells" made
  a pressure, and it does not depend on how many grains a cell happens to hold.
  ``method='cell_sum'``: the sum of the cell's floor forces over the cell width. The
  first grain sits at x = 0 and its floor neighbours near x = +-2.2, on the centre
  cell's edges, so in grown piles the centre cell [-2, 2) holds one floor grain and its
  neighbours two: the cell sum reads a dip under the apex in every pile whatever the
  pile does (see docs/analysis.md). Kept for comparison.
* **Size-matched profiles**, ``grains='small'`` or ``'large'``: the footprint pressure
  of one size class only (footprints still tile the whole floor row); a cell holding no
  grain of that class is NaN (missing, not zero). Small and large floor grains carry
  different pressures (:func:`floor_size_bias`), and the centre cell's grain is the
  first grain, a small one with the alternating sizes, so only a size-matched profile
  compares the centre with its neighbours like for like.
* **Normalisation**: ``M g / (2 x_max)`` with M the mass of the pile proper and
  ``x_max = max_i (|x_i| + r_i)`` over its grains: the largest horizontal reach of the
  pile from the axis (outer edge of the outermost grain).
  Hence, for ``cell_sum``, ``sum_k p_k * cell / (2 x_max) = sum F / (M g)``, which is
  exactly 1 for the normal component at static equilibrium (the floor carries the
  weight); for ``footprint``, ``sum_k p_k L_k / (2 x_max)`` is that same number.
* **Ensemble**: the mean of the per-pile normalised profiles, error bar = standard
  error over piles.
* **Folded profile** (for the dip): each pile's profile mirror-averaged,
  ``(p_k + p_-k) / 2`` (``(p_k + p_-1-k) / 2`` for the edge layout); error bar = standard
  error over piles, and for a single pile the two-sample error ``|p_k - p_-k| / 2`` (NaN
  at the centre cell, which is its own mirror).
* **Dip**: per pile, the mean of its folded profile over the cells centred in a window
  fixed in advance, ``DIP_WINDOW`` = 0.05 to 0.25 x_max (the inner quarter of the
  half-base, where the paper's dipped profiles have their maxima; at least the first
  cell beside the centre),
  minus its centre cell (the innermost pair of cells, ``|x| < cell``, for the edge
  layout); depth = the mean of that over piles, error = its standard error
  over piles (the centre and the window of one pile move together: the pairing keeps
  their covariance), significance = depth / error. A fixed window has no maximum to bias
  the depth upwards. One pile has no error bar (NaN).
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from ..pile import Pile
from ._util import as_piles, group_by, is_large, pile_cluster, sem
from .verdict import THRESHOLD, verdict

CELL = 4.0
COMPONENTS = ("magnitude", "normal")
METHODS = ("footprint", "cell_sum")
GRAINS = ("all", "small", "large")
LAYOUTS = ("centred", "edge")  # a cell centred on the axis / a cell edge on the axis


@dataclass(frozen=True)
class Dip:
    """The base-pressure dip: ``depth`` = window mean - centre of the folded profile, per
    pile, averaged over piles (in units of M g / (2 x_max)); ``err`` its standard error
    over piles, ``significance`` = depth / err; ``centre`` and ``peak`` the mean centre
    and window values; ``x_peak`` the window's middle [lambda]."""

    depth: float
    err: float
    significance: float
    centre: float
    peak: float
    x_peak: float

    def seen(self, threshold: float = THRESHOLD) -> bool:
        """True when the dip is deeper than ``threshold`` error bars: its significance
        stands above zero by the one verdict rule (:func:`taichipile.analysis.verdict`)."""
        return verdict(self.significance, 1.0, 0.0, threshold=threshold).above


@dataclass(frozen=True, eq=False)
class BasePressure:
    """Normalised base pressure on symmetric cells.

    ``x`` (C,) cell centres [lambda]; ``p`` (C,) mean normalised pressure; ``err`` (C,)
    its standard error (NaN for one pile); ``per_pile`` (n, C); ``x_max`` (n,) [lambda];
    ``norm`` (n,) M g / (2 x_max) [force / lambda]; ``total`` (n,) sum of the floor
    forces / (M g); ``excluded`` (n,) grains outside the pile proper; ``length`` (n, C)
    the floor length each cell's footprints cover [lambda] (the cell width for
    ``cell_sum``); ``counts`` (n, C) floor grains per cell.
    """

    x: np.ndarray
    p: np.ndarray
    err: np.ndarray
    per_pile: np.ndarray
    x_max: np.ndarray
    norm: np.ndarray
    total: np.ndarray
    excluded: np.ndarray
    component: str
    cell: float
    method: str = "footprint"
    grains: str = "all"
    length: np.ndarray | None = None
    counts: np.ndarray | None = None
    layout: str = "centred"

    @property
    def n_piles(self) -> int:
        return len(self.x_max)

    def _halves(self) -> tuple[np.ndarray, np.ndarray]:
        """(cells x >= 0, their mirror images) of every pile, innermost first."""
        c = len(self.x) // 2
        mirror = c if self.layout == "centred" else c - 1  # edge: cell k mirrors -1 - k
        return self.per_pile[:, c:], self.per_pile[:, mirror::-1]

    def folded(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(|x| centres, mirror-averaged profile, its error bars) for k >= 0."""
        c = len(self.x) // 2
        right, left = self._halves()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a cell missing on both sides
            sym = np.nanmean(np.stack([right, left]), axis=0)
        if self.n_piles >= 2:
            err = sem(sym)
        else:
            err = 0.5 * np.abs(right[0] - left[0])
            if self.layout == "centred":
                err[0] = np.nan  # the centre cell is its own mirror
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return self.x[c:], np.nanmean(sym, axis=0), err

    def folded_per_pile(self) -> np.ndarray:
        """(n, K + 1) each pile's mirror-averaged profile on the cells x >= 0."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a cell missing on both sides
            return np.nanmean(np.stack(self._halves()), axis=0)

    def pile_dips(self) -> tuple[np.ndarray, np.ndarray]:
        """(n,) each pile's window dip and (n,) its centre value (see the module
        docstring)."""
        xf = self.x[len(self.x) // 2 :]
        sym = self.folded_per_pile()
        depths = np.array([window_dip(xf, row, xm) for row, xm in zip(sym, self.x_max)])
        return depths, sym[:, 0]

    def dip(self) -> Dip:
        """The dip under the apex against its error bar (see the module docstring)."""
        return paired_dip(*self.pile_dips(), float(np.mean(self.x_max)))


DIP_WINDOW = (0.05, 0.25)  # fractions of x_max, fixed in advance


def window_dip(x: np.ndarray, p: np.ndarray, x_max: float) -> float:
    """One folded profile's dip (``x`` >= 0 increasing cell centres, ``x[0]`` the centre
    cell (0) or the innermost cell (``cell / 2``, edge layout), ``p`` its pressure; NaN
    cells are missing): the mean over the other cells centred in DIP_WINDOW x ``x_max``
    (on a pile too narrow for that, the first cell beside the centre) minus ``p[0]``."""
    lo, hi = DIP_WINDOW
    x = np.asarray(x, float)
    first = x[1] if len(x) > 1 else np.inf
    beyond = np.arange(len(x)) >= 1
    inner = beyond & (x >= min(lo * x_max, first)) & (x <= max(hi * x_max, first))
    inner &= np.isfinite(p)
    if not inner.any() or not np.isfinite(p[0]):
        return float("nan")
    return float(np.mean(p[inner]) - p[0])


def paired_dip(depths: np.ndarray, centres: np.ndarray, x_max: float) -> Dip:
    """The ensemble dip from per-pile window dips and centre values: their means, and the
    depth's standard error over piles (NaN for fewer than two)."""
    d = np.asarray(depths, float)
    d = d[np.isfinite(d)]
    centre = float(np.nanmean(centres)) if np.isfinite(centres).any() else float("nan")
    if len(d) == 0:
        return Dip(np.nan, np.nan, np.nan, centre, np.nan, np.nan)
    depth = float(d.mean())
    err = float(d.std(ddof=1) / np.sqrt(len(d))) if len(d) >= 2 else float("nan")
    return Dip(
        depth=depth,
        err=err,
        significance=depth / err if err > 0 else float("nan"),
        centre=centre,
        peak=centre + depth,
        x_peak=0.5 * sum(DIP_WINDOW) * x_max,
    )


def footprints(x: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Each floor grain's share of the floor row: from the midpoint with its left floor
    neighbour to the midpoint with its right one; the outermost grains end at their
    outer edge. ``x`` (n,) floor-grain centres, any order; the footprints sum to the
    row's span."""
    x = np.asarray(x, float)
    order = np.argsort(x, kind="stable")
    xs, rs = x[order], np.asarray(radius, float)[order]
    mid = 0.5 * (xs[1:] + xs[:-1])
    edges = np.concatenate([[xs[0] - rs[0]], mid, [xs[-1] + rs[-1]]]) if len(xs) else []
    w = np.empty_like(x)
    w[order] = np.diff(edges)
    return w


def cell_index(x: np.ndarray, cell: float, layout: str = "centred") -> np.ndarray:
    """The cell k of each abscissa ``x`` [lambda]: ``round(x / cell)`` for cells centred on
    k cell (``layout='centred'``), ``floor(x / cell)`` for cells [k cell, (k + 1) cell)
    (``'edge'``); the one binning of the floor row.

    >>> cell_index(np.array([-2.1, -0.1, 0.0, 1.9, 2.0]), 4.0).tolist()
    [-1, 0, 0, 0, 1]
    >>> cell_index(np.array([-2.1, -0.1, 0.0, 1.9, 4.0]), 4.0, "edge").tolist()
    [-1, -1, 0, 0, 1]
    """
    x = np.asarray(x, float) / cell
    return np.floor(x + 0.5 if layout == "centred" else x).astype(np.int64)


def cell_range(k: Iterable[np.ndarray], cell: float, layout: str) -> tuple[int, np.ndarray]:
    """(offset, cell centres) of the mirror-symmetric layout covering every cell index in
    ``k`` (one array per pile): cell k sits at column ``k + offset``."""
    ks = [np.asarray(a) for a in k if len(a)]
    if layout == "centred":
        half = max(int(np.abs(a).max()) for a in ks)
        return half, cell * np.arange(-half, half + 1, dtype=float)
    half = max(max(int(-a.min()), int(a.max()) + 1) for a in ks)
    return half, cell * (np.arange(-half, half, dtype=float) + 0.5)


def _one(
    pile: Pile,
    component: str,
    cell: float,
    method: str,
    grains: str = "all",
    layout: str = "centred",
):
    g = pile.params.model.g
    keep = pile_cluster(pile)
    fl = pile.floor
    on = keep[fl.i] if len(fl) else np.zeros(0, bool)
    f = fl.force[on]
    # one entry per floor grain (a grain's floor contacts add up)
    idx, inv = np.unique(fl.i[on], return_inverse=True)
    mag = np.hypot(f[:, 0], f[:, 1]) if component == "magnitude" else f[:, 1]
    force = np.bincount(inv.ravel(), weights=mag, minlength=len(idx))
    mass = float(pile.mass[keep].sum())
    x_max = float(np.max(np.abs(pile.x[keep, 0]) + pile.radius[keep]))
    k = cell_index(pile.x[idx, 0], cell, layout)
    if method == "footprint":
        width = footprints(pile.x[idx, 0], pile.radius[idx])
    else:
        width = np.zeros(len(idx))
    norm = mass * g / (2 * x_max)
    total = float(force.sum() / (mass * g))
    if grains != "all":
        large = is_large(pile)[idx]
        sel = large if grains == "large" else ~large
        k, force, width, idx = k[sel], force[sel], width[sel], idx[sel]
    return k, force, width, norm, x_max, total, int((~keep).sum()), idx


def base_pressure(
    piles: Pile | Iterable[Pile],
    component: str = "magnitude",
    cell: float = CELL,
    method: str = "footprint",
    grains: str = "all",
    layout: str = "centred",
) -> BasePressure:
    """Normalised base pressure of one pile or the ensemble mean of several; ``grains``:
    'small' or 'large' for a size-matched footprint profile; ``layout``: 'centred' (a
    cell centred on the axis) or 'edge' (a cell edge on it); see the module docstring."""
    if component not in COMPONENTS:
        raise ValueError(f"component={component!r}: allowed values are {COMPONENTS}")
    if method not in METHODS:
        raise ValueError(f"method={method!r}: allowed values are {METHODS}")
    if grains not in GRAINS:
        raise ValueError(f"grains={grains!r}: allowed values are {GRAINS}")
    if grains != "all" and method != "footprint":
        raise ValueError(f"grains={grains!r} needs method='footprint' (got {method!r})")
    if layout not in LAYOUTS:
        raise ValueError(f"layout={layout!r}: allowed values are {LAYOUTS}")
    if not cell > 0:
        raise ValueError(f"cell={cell!r}: must be > 0")
    plist = as_piles(piles)
    parts = [_one(p, component, cell, method, grains, layout) for p in plist]
    if all(len(k) == 0 for k, *_ in parts):
        which = "" if grains == "all" else f"{grains} "
        raise ValueError(f"no {which}grain of the pile touches the floor: no base pressure")
    kmax, centres = cell_range([k for k, *_ in parts], cell, layout)
    ncell = len(centres)
    prof = (
        np.zeros((len(plist), ncell)) if grains == "all" else np.full((len(plist), ncell), np.nan)
    )
    length = np.zeros((len(plist), ncell))
    counts = np.zeros((len(plist), ncell))
    for r, (k, force, width, norm, *_rest) in enumerate(parts):
        counts[r] = np.bincount(k + kmax, minlength=ncell)
        summed = np.bincount(k + kmax, weights=force, minlength=ncell)
        if method == "footprint":
            length[r] = np.bincount(k + kmax, weights=width, minlength=ncell)
            held = length[r] > 0
            prof[r, held] = summed[held] / length[r, held] / norm
        else:
            length[r] = cell
            prof[r] = summed / cell / norm
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN cells of a size class
        mean = np.nanmean(prof, axis=0)
    return BasePressure(
        x=centres,
        p=mean,
        err=sem(prof),
        per_pile=prof,
        x_max=np.array([q[4] for q in parts]),
        norm=np.array([q[3] for q in parts]),
        total=np.array([q[5] for q in parts]),
        excluded=np.array([q[6] for q in parts]),
        component=component,
        cell=float(cell),
        method=method,
        grains=grains,
        length=length,
        counts=counts,
        layout=layout,
    )


def floor_size_bias(pile: Pile, component: str = "magnitude", reach: float = 0.5) -> float:
    """Mean footprint pressure of the small floor grains over that of the large ones, for
    the floor grains of the pile proper with ``cell/2 <= |x| <= reach * x_max`` (off the
    centre cell, under the pile's core). Under a grain-size-blind load it is 1; the
    centre cell's floor grain is the first grain, a small one with the paper's
    alternating sizes, so a ratio below 1 reads as a dip there. NaN when either size is
    missing."""
    if component not in COMPONENTS:
        raise ValueError(f"component={component!r}: allowed values are {COMPONENTS}")
    if not 0 < reach <= 1:
        raise ValueError(f"reach={reach!r}: must be in (0, 1]")
    _k, force, width, _norm, x_max, _total, _excl, idx = _one(pile, component, CELL, "footprint")
    small = ~is_large(pile)[idx]
    ax = np.abs(pile.x[idx, 0])
    core = (ax >= 0.5 * CELL) & (ax <= reach * x_max)
    pressure = force / np.where(width > 0, width, np.nan)
    ps, pl = pressure[core & small], pressure[core & ~small]
    if not len(ps) or not len(pl):
        return float("nan")
    return float(np.mean(ps) / np.mean(pl))


@dataclass(frozen=True, eq=False)
class CriticalSize:
    """N_c at one mu: the smallest N from which on every larger N shows a significant dip.

    ``n`` (k,) sizes, ``significance`` (k,) dip depth / error at each, ``n_c`` (NaN when no
    size qualifies: N_c > the largest size), ``n_below``: the largest size below N_c
    without a dip (NaN when the smallest size already shows one: N_c <= min(n)), so that
    N_c lies in (n_below, n_c]; :func:`n_c_bounds` is the one rule. ``depth`` and ``err``
    (k,) the dip and its standard error at each size, ``threshold`` the significance
    above which a dip is seen. One class for the ensemble's piles (:func:`critical_size`)
    and for a campaign summary (``taichipile.figures.quantities.dip.critical_sizes``).
    """

    mu: float
    n: np.ndarray
    significance: np.ndarray
    n_c: float
    n_below: float
    depth: np.ndarray | None = None
    err: np.ndarray | None = None
    threshold: float = THRESHOLD


def critical_size(
    piles: Iterable[Pile],
    threshold: float = THRESHOLD,
    component: str = "magnitude",
    method: str = "footprint",
    layout: str = "centred",
) -> tuple[CriticalSize, ...]:
    """N_c(mu), the size below which no dip is seen, from an ensemble at several mu and N.

    A dip is 'seen' at (mu, N) when the ensemble's dip significance exceeds ``threshold``.
    """
    out = []
    for mu, group in group_by(as_piles(piles), lambda p: float(p.params.model.mu)).items():
        sizes, dips = [], []
        for n, sub in group_by(group, lambda p: int(p.n)).items():
            sizes.append(n)
            bp = base_pressure(sub, component=component, method=method, layout=layout)
            dips.append(bp.dip())
        out.append(critical_size_of(mu, sizes, dips, threshold))
    return tuple(out)


def critical_size_of(
    mu: float, sizes: Iterable[float], dips: Iterable[Dip], threshold: float = THRESHOLD
) -> CriticalSize:
    """The CriticalSize at ``mu`` from the dip measured at each of ``sizes``."""
    dips = list(dips)
    n = np.array(list(sizes), dtype=float)
    sig = np.array([d.significance for d in dips], dtype=float)
    n_c, n_below = n_c_bounds(n, sig, threshold)
    depth = np.array([d.depth for d in dips], dtype=float)
    err = np.array([d.err for d in dips], dtype=float)
    return CriticalSize(mu, n, sig, n_c, n_below, depth, err, threshold)


def n_c_bounds(sizes: np.ndarray, significance: np.ndarray, threshold: float) -> tuple:
    """(n_c, n_below) from dip significances at increasing sizes: n_c the smallest size
    from which every larger one shows a dip (> threshold), n_below the size before it.
    No size qualifies: (NaN, the largest size), N_c lies beyond the sizes; the smallest
    already qualifies: (its size, NaN)."""
    sizes = np.asarray(sizes, float)
    sig = np.asarray(significance, float)
    seen = np.array([verdict(k, 1.0, 0.0, threshold=threshold).above for k in sig], bool)
    for k in range(len(seen)):
        if seen[k:].all():
            return float(sizes[k]), float(sizes[k - 1]) if k > 0 else float("nan")
    return float("nan"), float(sizes[-1]) if len(sizes) else float("nan")
