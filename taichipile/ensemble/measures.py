"""Per-pile measurements that the aggregation averages: ``pile_measures(pile) -> dict``.

PLACEHOLDER: simple numpy stand-ins, to be switched to ``taichipile.analysis``
(``an.angle_of_repose``, ``an.base_pressure``, ``an.stress_field``, ``an.roughness``)
once that module lands on main. The aggregation only relies on the contract below, so
the switch changes this file and :data:`MEASURES_ID` only (a summary built with another
id is rebuilt from scratch).

Contract of a measure function ``f(pile) -> dict[str, np.ndarray | float]``:

* every value is a float or an array whose shape depends only on the pile's parameter
  point (not on the pile): all piles of a point are on the same grids;
* a key ``"grid/<name>"`` is a coordinate array, the same for every pile of a point
  (stored once; the aggregation refuses a pile whose grid differs);
* NaN marks a missing element (a grid cell a pile does not reach); it is not averaged;
* a pile the function cannot measure raises (``MeasureError``): it is reported and
  skipped, never averaged in.

The placeholder's grids, sized from the parameters alone (N, the radii and an estimate
of the slope from the paper's Pade law, with a wide margin):

* ``base_pressure``: symmetric cells of width 4 (centre cell [-2, 2]); in each, the sum
  of the magnitudes of the floor forces on the grains in the cell divided by the width,
  normalised by M g / (2 x_max), x_max = max |x_i| + r_i (the spread from the insertion
  axis x = 0); ``grid/base_x``: cell centres;
* ``stress_xx, stress_xz, stress_zz``: contact stress on 2.4 x 2.4 plaquettes in apex
  coordinates (x from the axis, z = H - y down from the top of the pile, compression
  positive): sigma = -(1/A) sum f (x) b over contacts whose contact point lies in the
  plaquette (b the branch vector from the grain to its partner, or to the floor contact
  point); ``grid/stress_x``, ``grid/stress_z``: plaquette centres;
* ``roughness_W``: the rms height of the surface grains about a straight line fitted
  to each flank, over the growth snapshots, binned by the surface half-width L on a
  fixed logarithmic grid (``grid/roughness_L``, bin centres); NaN in bins no snapshot
  reached;
* ``tan_phi``: slope of one straight line fitted to the tops of the surface grains of
  both flanks (middle 70 % of each flank); ``x_max``, ``height``: scalars.
"""

from __future__ import annotations

import math

import numpy as np

from ..params import Params
from ..pile import Pile

MEASURES_ID = "taichipile.ensemble.measures:pile_measures/placeholder-1"
BASE_CELL = 4.0
PLAQUETTE = 2.4
ROUGHNESS_BINS = 12


class MeasureError(ValueError):
    """A pile that this measurement cannot be made on (too small, not finite, off-grid)."""


def _tan_estimate(mu: float) -> float:
    """Rough slope from the paper's Pade law (C1 = 2.5, phi_max = 24 deg), for grid sizes."""
    c1, tmax = 2.5, math.tan(math.radians(24.0))
    t = c1 * mu / (1.0 + c1 * mu / tmax)
    return max(t, 0.01)


def grid_extent(params: Params) -> tuple[float, float]:
    """(half-width, height) bounds of any pile at this point, with a wide margin."""
    m, n = params.model, params.growth.n
    r2 = 0.5 * (m.radius_small**2 + m.radius_large**2)
    area = n * math.pi * r2 / 0.8
    t = _tan_estimate(m.mu)
    half = 1.6 * math.sqrt(area / t) + 8.0 * m.radius_large
    height = 1.6 * math.sqrt(area * t) + 8.0 * m.radius_large
    return half, height


def grids(params: Params) -> dict[str, np.ndarray]:
    """The edges of the fixed grids of a parameter point (depend on params only)."""
    half, height = grid_extent(params)
    k = math.ceil(max(half - BASE_CELL / 2, 0) / BASE_CELL)
    base = BASE_CELL * (np.arange(-k - 1, k + 1) + 0.5)  # edges, centre cell [-2, 2]
    kx = math.ceil(max(half - PLAQUETTE / 2, 0) / PLAQUETTE)
    sx = PLAQUETTE * (np.arange(-kx - 1, kx + 1) + 0.5)
    sz = PLAQUETTE * np.arange(0, math.ceil(height / PLAQUETTE) + 1)
    lo = 2.0 * params.model.radius_large
    rl = np.geomspace(lo, max(half, 2 * lo), ROUGHNESS_BINS + 1)
    return {"base": base, "stress_x": sx, "stress_z": sz, "roughness_L": rl}


def _centres(edges: np.ndarray) -> np.ndarray:
    return 0.5 * (edges[1:] + edges[:-1])


def surface_grains(x: np.ndarray, r: np.ndarray, width: float) -> np.ndarray:
    """Indices of the grains whose top is highest in each column of ``width``."""
    top = x[:, 1] + r
    col = np.floor(x[:, 0] / width).astype(np.int64)
    order = np.lexsort((-top, col))
    first = np.ones(len(order), bool)
    first[1:] = col[order][1:] != col[order][:-1]
    return order[first]


def _flank_points(x: np.ndarray, r: np.ndarray, width: float):
    s = surface_grains(x, r, width)
    xs, top = x[s, 0], x[s, 1] + r[s]
    w = np.max(np.abs(xs)) if len(xs) else 0.0
    keep = (np.abs(xs) > 0.15 * w) & (np.abs(xs) < 0.85 * w)
    return xs[keep], top[keep], w


def tan_phi(x: np.ndarray, r: np.ndarray, width: float = 2.0) -> float:
    """Slope of top = a - t |x| over the middle of both flanks (placeholder fit)."""
    xs, top, _ = _flank_points(x, r, width)
    if len(xs) < 4:
        raise MeasureError(f"tan_phi: only {len(xs)} surface grains on the flanks (need 4)")
    a = np.column_stack([np.ones_like(xs), -np.abs(xs)])
    coef, *_ = np.linalg.lstsq(a, top, rcond=None)
    return float(coef[1])


def _roughness(x: np.ndarray, r: np.ndarray, width: float) -> tuple[float, float] | None:
    """(L, W) of one surface: half-width and rms residual about a line on each flank."""
    xs, top, w = _flank_points(x, r, width)
    res = []
    for side in (xs > 0, xs < 0):
        if side.sum() < 3:
            return None
        c = np.polyfit(xs[side], top[side], 1)
        res.append(top[side] - np.polyval(c, xs[side]))
    return w, float(np.sqrt(np.mean(np.concatenate(res) ** 2)))


def _bin(values: np.ndarray, coords: np.ndarray, edges: np.ndarray, what: str) -> np.ndarray:
    k = np.searchsorted(edges, coords, side="right") - 1
    if len(k) and (k.min() < 0 or k.max() >= len(edges) - 1):
        bad = coords[(k < 0) | (k >= len(edges) - 1)][0]
        raise MeasureError(
            f"{what}: a contribution at {bad:.3g} lies outside the fixed grid "
            f"[{edges[0]:.3g}, {edges[-1]:.3g}] of this parameter point"
        )
    out = np.zeros(len(edges) - 1)
    np.add.at(out, k, values)
    return out


def pile_measures(pile: Pile) -> dict[str, np.ndarray | float]:
    """The per-pile quantities the ensemble averages (PLACEHOLDER; see the module doc)."""
    p = pile.params
    if pile.n < 8:
        raise MeasureError(f"pile of {pile.n} grains: too small to measure (need 8)")
    arrays = (pile.x, pile.radius, pile.mass, pile.contacts.force, pile.floor.force)
    if not all(np.isfinite(a).all() for a in arrays):
        raise MeasureError("the pile holds non-finite positions or forces")
    g = grids(p)
    x, r = pile.x, pile.radius
    mg = pile.total_mass * p.model.g
    x_max = float(np.max(np.abs(x[:, 0]) + r))
    height = float(np.max(x[:, 1] + r))
    width = 2.0 * p.model.radius_small

    # base pressure: |floor force| summed per cell / cell width, over M g / (2 x_max)
    fi = pile.floor.i
    amp = np.hypot(*pile.floor.force.T) if len(fi) else np.zeros(0)
    base = _bin(amp, x[fi, 0], g["base"], "base_pressure") / BASE_CELL / (mg / (2 * x_max))

    # contact stress on plaquettes, apex frame (z down), compression positive
    ci, cj, f = pile.contacts.i, pile.contacts.j, pile.contacts.force
    b = x[cj] - x[ci]
    point = x[ci] + b * (r[ci] / (r[ci] + r[cj]))[:, None]
    bf = np.column_stack([np.zeros(len(fi)), -x[fi, 1]])  # grain -> floor contact point
    fb = np.concatenate([f, pile.floor.force])
    bb = np.concatenate([b, bf])
    pts = np.concatenate([point, x[fi] + bf])
    # storage (x, y up) -> apex (x, z = H - y): b_z = -b_y, f_z = -f_y
    sxx = -fb[:, 0] * bb[:, 0]
    szz = -fb[:, 1] * bb[:, 1]
    sxz = 0.5 * (fb[:, 0] * bb[:, 1] + fb[:, 1] * bb[:, 0])
    ex, ez = g["stress_x"], g["stress_z"]
    zx = np.column_stack([height - pts[:, 1], pts[:, 0]])
    for coord, edges, what in ((zx[:, 1], ex, "stress x"), (zx[:, 0], ez, "stress z")):
        _bin(np.zeros(len(coord)), coord, edges, what)  # raises when off the grid
    area = PLAQUETTE**2
    stress = {}
    for name, v in (("stress_xx", sxx), ("stress_xz", sxz), ("stress_zz", szz)):
        h, _, _ = np.histogram2d(zx[:, 0], zx[:, 1], bins=(ez, ex), weights=v)
        stress[name] = h / area

    # roughness W(L) over the growth snapshots, binned on the fixed L grid
    el = g["roughness_L"]
    wsum = np.zeros(len(el) - 1)
    wcnt = np.zeros(len(el) - 1)
    for n_k, pos in pile.snapshots:
        if n_k < 16:
            continue
        lw = _roughness(pos, r[:n_k], width)
        if lw is None:
            continue
        k = np.searchsorted(el, lw[0], side="right") - 1
        if 0 <= k < len(wsum):
            wsum[k] += lw[1]
            wcnt[k] += 1
    with np.errstate(invalid="ignore", divide="ignore"):
        wl = np.where(wcnt > 0, wsum / np.maximum(wcnt, 1), np.nan)

    return {
        "tan_phi": tan_phi(x, r, width),
        "x_max": x_max,
        "height": height,
        "base_pressure": base,
        "grid/base_x": _centres(g["base"]),
        **stress,
        "grid/stress_x": _centres(ex),
        "grid/stress_z": _centres(ez),
        "roughness_W": wl,
        "grid/roughness_L": np.sqrt(el[1:] * el[:-1]),
    }
