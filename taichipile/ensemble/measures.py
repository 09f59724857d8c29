"""Per-pile measurements that the aggregation averages: ``pile_measures(pile) -> dict``.

Everything is measured by :mod:`taichipile.analysis` (definitions in docs/analysis.md);
this module only puts each pile's results on grids that are fixed per parameter point,
so that running means over piles are the ensemble means the analysis would compute
over all piles at once.

Contract of a measure function ``f(pile) -> dict[str, np.ndarray | float]`` (any
function can replace :func:`pile_measures`: ``aggregate(..., measures=f)``):

* every value is a float or an array whose shape depends only on the pile's parameter
  point (not on the pile): all piles of a point are on the same grids;
* a key ``"grid/<name>"`` is a coordinate array, the same for every pile of a point
  (stored once; the aggregation refuses a pile whose grid differs);
* NaN marks a missing element (a state too small for a fit): it is not averaged;
* ``f.covariant`` (optional): names whose last axis holds components whose covariances
  the accumulator keeps (for errors of non-linear functions of the mean);
* a pile that cannot be measured raises: it is reported and skipped, never averaged in.

Besides the running moments the summary keeps every scalar per pile, and the arrays named
in PER_PILE_ARRAYS where a measure function returns them (small tables a statistic over
piles needs whole, not only their mean and variance).

What :func:`pile_measures` returns (storage frame x, y up; paper frame z = H - y):

* scalars ``tan_phi``, ``phi`` [rad], ``apex_height`` (``an.angle_of_repose``: triangle
  fit), ``slope_left``, ``slope_right``, ``residual_rms``; ``x_max``, ``base_total``
  (sum F / M g), ``excluded`` (``an.base_pressure``); ``density`` = M / (H^2 / tan phi)
  (the 'triangle' density of ``an.stress_field``); ``n`` grains;
* ``base_pressure`` on cells of width 4 centred at x = 4k, k = -K..K (``grid/base_x``),
  the pile's normalised profile (``an.base_pressure(pile).per_pile[0]``, zero outside
  it); ``base_pressure_folded``: (p_k + p_-k)/2 for k >= 0 (``grid/base_x_folded``),
  averaged per pile so that its standard error is the analysis' folded error (both
  with ``an.base_pressure``'s default footprint pressure);
  ``base_pressure_cellsum_folded``: the same folded profile with ``method='cell_sum'``
  (for comparison: it reads the floor row's layering as a dip);
  ``base_pressure_small_folded``: the folded size-matched profile of the small floor
  grains (``grains='small'``; NaN where a pile has no small floor grain in either mirror
  cell), which compares a small centre grain like for like; ``floor_counts_folded``:
  floor grains of the pile proper per cell (mean of the two mirror cells); scalar
  ``centre_small``: the fraction of the centre cell's floor grains that are small (NaN
  when it holds none); ``floor_size_bias``: ``an.floor_size_bias`` (small floor grains'
  mean footprint pressure over the large ones', off the centre cell); ``floor_grains``:
  the grains touching the floor (overlap > 0); ``dip_window``,
  ``dip_window_cellsum``, ``dip_window_small``: the pile's own dip of each folded
  profile (``an.basepressure.window_dip``: the mean over the fixed window 0.05-0.25 x_max
  minus the centre), whose mean and standard error over piles are the ensemble dip of
  each cell reading; ``dip_smooth``: the pile's layout-free dip
  (``an.smoothdip.pile_dip``: no cell anywhere, the statistic the paper-scale and
  like-for-like reports judge the dip by);
* ``stress`` (ny, ncol, 4): ``an.plaquette_stress`` on the floor-anchored grid
  (``grid/stress_x`` column centres, ``grid/stress_y`` row centres above the floor), in
  the paper's frame, components (s_xx, s_xz, s_zx, s_zz), with covariances;
  ``stress_folded`` (ny, nx+1, 4): each pile averaged with its mirror image (s_xx, s_zz
  even, s_xz odd), columns x >= 0, with covariances; ``stress_coverage`` (ny, ncol): 1
  where the plaquette centre lies inside the pile's fitted triangle;
* ``roughness_W``, ``roughness_L`` on the growth states n = snapshot_every,
  2 snapshot_every, ..., N (``grid/roughness_n``): ``an.surface_width`` of each
  snapshot; NaN for states too small for a triangle fit. The summary keeps these two
  pile by pile (PER_PILE_ARRAYS): each pile's growth table, which the growth exponent
  (``analysis.roughness.growth_exponent``, a jackknife over piles) needs;

The grids are sized from the parameters alone (N, the radii and a slope estimate from
the paper's Pade law, at least 0.3 for the height, with a wide margin); a pile reaching
past them raises :class:`MeasureError` rather than losing part of its base or stress.
"""

from __future__ import annotations

import math

import numpy as np

from .. import analysis as an
from .. import paper
from ..analysis.basepressure import window_dip
from ..analysis.smoothdip import pile_dip
from ..analysis.stress import to_paper_frame
from ..params import Params
from ..pile import Pile

MEASURES_ID = "taichipile.ensemble.measures:pile_measures/analysis-9"
BASE_CELL = 4.0  # an.base_pressure's default cell
PLAQUETTE = an.SIDE  # 2.4
SCALARS = (
    "tan_phi",
    "phi",
    "apex_height",
    "slope_left",
    "slope_right",
    "residual_rms",
    "x_max",
    "base_total",
    "excluded",
    "density",
    "n",
    "centre_small",
    "floor_size_bias",
    "floor_grains",
)
#: arrays the summary keeps pile by pile (``piles/<name>``, piles x states): each pile's
#: growth table n (``grid/roughness_n``), L, W, read back by ``PointSummary.growth_tables``
PER_PILE_ARRAYS = ("roughness_L", "roughness_W")


class MeasureError(ValueError):
    """A pile that these measurements cannot be made on (too small, off the grids)."""


#: the height bound uses at least this slope: the floor holds small-mu piles far steeper
#: than the Pade law (tan phi = 0.22 at mu = 0.01, N = 1000 with floor = 'fixed', against
#: 0.024), and with the law's slope half of those piles were taller than the grid
HEIGHT_SLOPE_MIN = 0.3


def _tan_estimate(mu: float) -> float:
    """Rough slope from the paper's Pade law (``paper.pade_tan``), for grid sizes."""
    return max(paper.pade_tan(mu), 0.01)


def grid_extent(params: Params) -> tuple[float, float]:
    """(half-width, height) bounds of any pile at this point, with a wide margin."""
    m, n = params.model, params.growth.n
    r2 = 0.5 * (m.radius_small**2 + m.radius_large**2)
    area = n * math.pi * r2 / 0.8
    t = _tan_estimate(m.mu)
    half = 1.6 * math.sqrt(area / t) + 8.0 * m.radius_large
    height = 1.6 * math.sqrt(area * max(t, HEIGHT_SLOPE_MIN)) + 8.0 * m.radius_large
    return half, height


def base_cells(params: Params) -> int:
    """K: the base-pressure grid has cells k = -K..K."""
    return math.ceil(grid_extent(params)[0] / BASE_CELL)


def stress_grid(params: Params) -> an.Grid:
    half, height = grid_extent(params)
    return an.Grid(PLAQUETTE, math.ceil(half / PLAQUETTE), math.ceil(height / PLAQUETTE))


def growth_states(params: Params) -> np.ndarray:
    """Grain counts of the snapshots growth records (every snapshot_every, and N)."""
    g = params.growth
    ns = list(range(g.snapshot_every, g.n + 1, g.snapshot_every))
    if not ns or ns[-1] != g.n:
        ns.append(g.n)
    return np.array(ns, dtype=np.int64)


def pile_measures(pile: Pile) -> dict[str, np.ndarray | float]:
    """The per-pile quantities the ensemble averages (see the module docstring)."""
    p = pile.params
    try:
        rep = an.angle_of_repose(pile)
        bp = an.base_pressure(pile)
        bp_sum = an.base_pressure(pile, method="cell_sum")
    except ValueError as e:
        raise MeasureError(str(e)) from None

    # base pressure on the fixed cells k = -K..K
    K = base_cells(p)
    k = np.rint(bp.x / bp.cell).astype(np.int64)
    if np.abs(k).max() > K:
        raise MeasureError(
            f"base pressure reaches x = {bp.x[np.abs(k).argmax()]:.4g}, past the fixed "
            f"grid of this point (|x| <= {K * BASE_CELL:g})"
        )

    def on_grid(values: np.ndarray) -> np.ndarray:
        full = np.zeros(2 * K + 1)
        full[k + K] = values
        return full

    def fold(full: np.ndarray) -> np.ndarray:
        return 0.5 * (full[K:] + full[K::-1])

    base = on_grid(bp.per_pile[0])
    base_folded = fold(base)
    small_folded = np.full(K + 1, np.nan)
    try:
        bs = an.base_pressure(pile, grains="small")
    except ValueError:  # no small floor grain: the size-matched profile is missing
        bs = None
    counts = on_grid(bp.counts[0])
    centre_small = math.nan  # the centre cell holds no floor grain
    if bs is not None:
        xs, ps, _ = bs.folded()
        small_folded[np.rint(xs / BASE_CELL).astype(np.int64)] = ps
    if counts[K] > 0:
        centre_small = float(bs.counts[0, len(bs.x) // 2] / counts[K]) if bs is not None else 0.0

    x_folded = BASE_CELL * np.arange(0, K + 1, dtype=float)
    cellsum_folded = fold(on_grid(bp_sum.per_pile[0]))
    x_max = float(bp.x_max[0])

    # plaquette stress on the fixed floor-anchored grid, paper frame
    grid = stress_grid(p)
    need = an.Grid.covering(pile, PLAQUETTE)
    if need.nx > grid.nx or need.ny > grid.ny:
        raise MeasureError(
            f"the pile needs a {need.ny} x {need.ncol} plaquette grid, past the fixed "
            f"{grid.ny} x {grid.ncol} of this point"
        )
    sigma = np.stack(to_paper_frame(an.plaquette_stress(pile, grid)), axis=-1)
    mirror = sigma[:, ::-1, :] * np.array([1.0, -1.0, -1.0, 1.0])
    stress_folded = 0.5 * (sigma + mirror)[:, grid.nx :, :]
    xc, yc = grid.x_centres[None, :], grid.y_centres[:, None]
    coverage = (yc < rep.height(xc)).astype(float)

    # roughness over the growth states
    states = growth_states(p)
    W = np.full(len(states), np.nan)
    L = np.full(len(states), np.nan)
    where = {int(n): i for i, n in enumerate(states)}
    snaps = pile.snapshots
    for s in range(len(snaps)):
        n = int(snaps.n[s])
        if n not in where:
            continue
        frame = snaps.positions(s)  # outside the try: a bad snapshot skips the pile
        try:
            sw = an.surface_width(frame, pile.radius[:n])
        except ValueError:  # a state too small for a triangle fit
            continue
        W[where[n]], L[where[n]] = sw.W, sw.L

    return {
        "tan_phi": float(rep.tan),
        "phi": float(rep.value),
        "apex_height": float(rep.apex_height),
        "slope_left": float(rep.slope_left),
        "slope_right": float(rep.slope_right),
        "residual_rms": float(rep.residual_rms),
        "x_max": float(bp.x_max[0]),
        "base_total": float(bp.total[0]),
        "excluded": float(bp.excluded[0]),
        "density": float(pile.mass.sum() / rep.area),
        "n": float(pile.n),
        "centre_small": centre_small,
        "floor_size_bias": an.floor_size_bias(pile),
        "floor_grains": float(np.count_nonzero(pile.floor.overlap > 0)),
        "dip_window": window_dip(x_folded, base_folded, x_max),
        "dip_window_cellsum": window_dip(x_folded, cellsum_folded, x_max),
        "dip_window_small": window_dip(x_folded, small_folded, x_max),
        "dip_smooth": float(pile_dip(pile).depth),
        "base_pressure": base,
        "grid/base_x": BASE_CELL * np.arange(-K, K + 1, dtype=float),
        "base_pressure_folded": base_folded,
        "grid/base_x_folded": x_folded,
        "base_pressure_cellsum_folded": cellsum_folded,
        "floor_counts_folded": fold(counts),
        "base_pressure_small_folded": small_folded,
        "stress": sigma,
        "stress_folded": stress_folded,
        "stress_coverage": coverage,
        "grid/stress_x": grid.x_centres,
        "grid/stress_y": grid.y_centres,
        "roughness_W": W,
        "roughness_L": L,
        "grid/roughness_n": states.astype(float),
    }


pile_measures.covariant = ("stress", "stress_folded")
