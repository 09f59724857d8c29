"""Contact stress on square plaquettes, its invariants and principal axis, scaled stresses,
Psi(S, z) curves, a collapse measure and fits of Psi(S).

Frames. Input piles are in the storage frame (x right, y up from the floor). Results are
given in the paper's frame: ``x`` from the symmetry axis (the deposition line x = 0) and
``z = H - y`` down from the apex height H. Tensor components convert as
``s_xx = S_xx``, ``s_zz = S_yy``, ``s_xz = -S_xy`` (one index flips). Stress is positive
in compression.

The contact stress
------------------
Each grain-grain contact (i, j) with force F on i from j and branch vector
``l = x_i - x_j`` contributes the dyad ``F (x) l`` (compression positive: a pushing
contact has ``F . l > 0``), spread uniformly along the branch segment from x_j to x_i.
Each floor contact of grain i contributes ``F_floor (x) (x_i - c)`` with c = (x_i, 0) the
floor point below the centre, spread along the segment from c to x_i. A plaquette's stress
is the sum of the dyads weighted by the fraction of each segment's length inside it,
divided by the plaquette area ``side^2``. Because a segment crossing the horizontal line
y = Y contributes ``F sign(l_y)`` to ``integral sigma_{.y} dx`` along it, the vertical
force carried across any horizontal line equals the weight of the grains whose centres are
above it, exactly, for a balanced state (see :func:`load_across`, :func:`row_balance`).

Grid. Plaquettes of side ``side`` (2.4 lambda): columns centred on the axis at
``x = side * k``, rows anchored at the floor, row k covering ``[side k, side (k+1))``.
The floor-anchored rows are common to every pile of an ensemble (all piles stand on the
same floor); ``z`` of a row is measured from the ensemble's mean apex height.

Ensembles: the stress of each pile on the common grid, then the mean over piles (stress
first), then P, R, Psi, Y from the mean (eqs. inv, defpsi, stability2). Error bars on
everything derived come from the delete-one jackknife over piles (NaN for one pile).
Psi uses the symmetric part of the mean tensor; the antisymmetric part is reported.

Scaled stresses. ``s_ij(S, z) = sigma_ij / (rho g z)`` with ``S = x tan(phi) / z`` and
``rho`` the mass per unit area: by default ``density='triangle'``, rho = M / A with A the
area of the fitted triangle ``H^2 / tan(phi)`` (the mean over piles), so that the continuum
triangle carries exactly the pile's weight and s_zz -> 1 deep under a uniform column
(the normalisation of eq. final). ``density='grain'`` is the paper's literal m/lambda^2
with m the small grain's mass (params.model.mass_small / radius_small^2). Both grain sizes
have mass / area = 1 / pi, so a dense packing (fraction about 0.8) has rho of about 0.26:
with 'grain' the s_ij come out about 4 times smaller than with 'triangle'.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..pile import Pile
from ._util import as_piles, weighted_linear_fit
from .repose import Repose, fit_triangle

SIDE = 2.4


# --------------------------------------------------------------------------- grid


@dataclass(frozen=True)
class Grid:
    """Plaquette layout: ``ncol = 2 nx + 1`` columns centred at ``side * k`` for
    ``k = -nx..nx`` and ``ny`` rows from the floor, row k covering ``[side k, side (k+1))``."""

    side: float = SIDE
    nx: int = 0
    ny: int = 1

    @property
    def ncol(self) -> int:
        return 2 * self.nx + 1

    @property
    def shape(self) -> tuple[int, int]:
        return (self.ny, self.ncol)

    @property
    def x_centres(self) -> np.ndarray:
        return self.side * np.arange(-self.nx, self.nx + 1, dtype=float)

    @property
    def y_centres(self) -> np.ndarray:
        return self.side * (np.arange(self.ny) + 0.5)

    @property
    def x_edges(self) -> np.ndarray:
        return self.side * (np.arange(-self.nx, self.nx + 2) - 0.5)

    @property
    def y_edges(self) -> np.ndarray:
        return self.side * np.arange(self.ny + 1, dtype=float)

    @classmethod
    def covering(cls, piles: Pile | Iterable[Pile], side: float = SIDE) -> Grid:
        """The smallest grid of this layout that holds every grain of every pile."""
        if not side > 0:
            raise ValueError(f"side={side!r}: must be > 0")
        nx, ny = 0, 1
        for p in as_piles(piles):
            if p.n == 0:
                continue
            xr = np.abs(p.x[:, 0]) + p.radius
            nx = max(nx, int(np.floor(xr.max() / side + 0.5)))
            ny = max(ny, int(np.floor((p.x[:, 1] + p.radius).max() / side)) + 1)
        return cls(float(side), nx, ny)


# --------------------------------------------------------------------------- segments


def segments(pile: Pile) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The stress segments of a pile (storage frame).

    Returns ``start`` (S, 2), ``vec`` (S, 2) and ``dyad`` (S, 2, 2): segment k runs from
    start[k] to start[k] + vec[k] and carries ``dyad[k][a, b] = F_a l_b`` (compression
    positive). Contacts first (from x_j to x_i), then floor contacts (from the floor point
    (x_i, 0) up to x_i).
    """
    c, fl = pile.contacts, pile.floor
    start_c = pile.x[c.j]
    vec_c = pile.x[c.i] - pile.x[c.j]
    start_f = np.column_stack([pile.x[fl.i, 0], np.zeros(len(fl))])
    vec_f = np.column_stack([np.zeros(len(fl)), pile.x[fl.i, 1]])
    start = np.concatenate([start_c, start_f]).reshape(-1, 2)
    vec = np.concatenate([vec_c, vec_f]).reshape(-1, 2)
    force = np.concatenate([c.force, fl.force]).reshape(-1, 2)
    dyad = force[:, :, None] * vec[:, None, :]
    return start, vec, dyad


def _crossings(a0: np.ndarray, a1: np.ndarray) -> np.ndarray:
    """Parameters s in (0, 1) where a0 + s (a1 - a0) crosses an integer (NaN padded)."""
    lo, hi = np.minimum(a0, a1), np.maximum(a0, a1)
    first = np.floor(lo) + 1
    count = np.maximum(np.ceil(hi) - first, 0).astype(np.int64)
    kmax = int(count.max()) if len(count) else 0
    if kmax == 0:
        return np.zeros((len(a0), 0))
    m = first[:, None] + np.arange(kmax)[None, :]
    valid = np.arange(kmax)[None, :] < count[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (m - a0[:, None]) / (a1 - a0)[:, None]
    return np.where(valid, s, np.nan)


def share(start: np.ndarray, vec: np.ndarray, grid: Grid):
    """Split segments among plaquettes by the fraction of their length in each.

    Returns (segment index, row, column, fraction) of every non-empty piece. Raises
    ValueError when a segment leaves the grid.
    """
    u0 = (start[:, 0] - grid.x_edges[0]) / grid.side
    u1 = u0 + vec[:, 0] / grid.side
    v0 = start[:, 1] / grid.side
    v1 = v0 + vec[:, 1] / grid.side
    s = np.concatenate(
        [np.zeros((len(u0), 1)), _crossings(u0, u1), _crossings(v0, v1), np.ones((len(u0), 1))],
        axis=1,
    )
    s = np.sort(np.where(np.isnan(s), 1.0, s), axis=1)
    frac = np.diff(s, axis=1)
    mid = 0.5 * (s[:, 1:] + s[:, :-1])
    col = np.floor(u0[:, None] + mid * (u1 - u0)[:, None]).astype(np.int64)
    row = np.floor(v0[:, None] + mid * (v1 - v0)[:, None]).astype(np.int64)
    seg = np.broadcast_to(np.arange(len(u0))[:, None], frac.shape)
    keep = frac > 0
    seg, row, col, frac = seg[keep], row[keep], col[keep], frac[keep]
    bad = (row < 0) | (row >= grid.ny) | (col < 0) | (col >= grid.ncol)
    if bad.any():
        raise ValueError(
            f"{int(bad.sum())} stress segment pieces fall outside the grid "
            f"({grid.ny} rows x {grid.ncol} columns of side {grid.side}); use Grid.covering"
        )
    return seg, row, col, frac


def plaquette_stress(pile: Pile, grid: Grid | None = None) -> np.ndarray:
    """(ny, ncol, 2, 2) contact stress of one pile on ``grid``, **storage frame**
    (index 0 = x, 1 = y; ``[..., a, b]`` = sum of F_a l_b * fraction / side^2).

    This is the per-pile quantity an ensemble aggregator accumulates.
    """
    grid = grid or Grid.covering(pile)
    start, vec, dyad = segments(pile)
    out = np.zeros((grid.ny * grid.ncol, 2, 2))
    if len(start):
        seg, row, col, frac = share(start, vec, grid)
        np.add.at(out, row * grid.ncol + col, dyad[seg] * frac[:, None, None])
    return out.reshape(grid.ny, grid.ncol, 2, 2) / grid.side**2


def to_paper_frame(sigma: np.ndarray) -> tuple[np.ndarray, ...]:
    """Storage-frame tensors (..., 2, 2) -> (s_xx, s_xz, s_zx, s_zz) in the paper's frame."""
    return sigma[..., 0, 0], -sigma[..., 0, 1], -sigma[..., 1, 0], sigma[..., 1, 1]


# --------------------------------------------------------------------------- balance


def load_across(pile: Pile, y: float) -> np.ndarray:
    """(2,) force carried across the horizontal line at height ``y``: the sum over stress
    segments crossing it of F sign(l_y), i.e. the force the grains below exert on the
    grains above (``integral sigma_{a y} dx`` along the line, storage frame)."""
    start, vec, _ = segments(pile)
    c, fl = pile.contacts, pile.floor
    force = np.concatenate([c.force, fl.force]).reshape(-1, 2)
    y0, y1 = start[:, 1], start[:, 1] + vec[:, 1]
    cross = (np.minimum(y0, y1) < y) & (np.maximum(y0, y1) > y)
    return (force[cross] * np.sign(vec[cross, 1])[:, None]).sum(axis=0)


def weight_above(pile: Pile, y: float) -> float:
    """Weight of the grains whose centres are above height ``y``."""
    return float(pile.params.model.g * pile.mass[pile.x[:, 1] > y].sum())


def row_balance(pile: Pile, grid: Grid | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per plaquette row: (sum over columns of sigma_yy * side^2, integral of the weight
    above over the row's height). Equal for a balanced state (the plaquette form of the
    conservation law)."""
    grid = grid or Grid.covering(pile)
    carried = plaquette_stress(pile, grid)[..., 1, 1].sum(axis=1) * grid.side**2
    lo = grid.y_edges[:-1]
    h = np.clip(pile.x[:, 1][None, :] - lo[:, None], 0.0, grid.side)
    weight = pile.params.model.g * (h * pile.mass[None, :]).sum(axis=1)
    return carried, weight


# --------------------------------------------------------------------------- invariants


def invariants(sxx, sxz, szz, phi: float | None = None):
    """P, R, Psi (eqs. inv, defpsi) and, with ``phi``, Y = R / (P sin phi) (eq. stability2).

    Psi is the angle from the z axis (towards +x) of the major principal axis, in
    (-pi/2, pi/2]: ``Psi = atan2(2 s_xz, s_zz - s_xx) / 2``. Psi and Y are NaN where the
    tensor vanishes; Y is NaN where P <= 0.
    """
    sxx, sxz, szz = (np.asarray(a, dtype=float) for a in (sxx, sxz, szz))
    P = 0.5 * (sxx + szz)
    R = np.sqrt(0.25 * (szz - sxx) ** 2 + sxz**2)
    zero = (R == 0) & (P == 0)
    psi = np.where(zero, np.nan, 0.5 * np.arctan2(2 * sxz, szz - sxx))
    if phi is None:
        return P, R, psi
    with np.errstate(divide="ignore", invalid="ignore"):
        Y = np.where(P > 0, R / (P * np.sin(phi)), np.nan)
    return P, R, psi, Y


def grain_stress(pile: Pile) -> tuple[np.ndarray, np.ndarray]:
    """Per-grain stress (N, 2, 2) (storage frame, compression positive) and pressure (N,).

    ``sigma_i = -(1 / (pi r_i^2)) sum_c F_c (x) (p_c - x_i)`` over the grain's contacts c
    (contact point p_c at distance r_i - overlap/2 from the centre towards the partner)
    and its floor contact (p_c = (x_i, 0)); pressure = trace / 2.
    """
    n = pile.n
    sig = np.zeros((n, 2, 2))
    c = pile.contacts
    if len(c):
        d = pile.x[c.j] - pile.x[c.i]
        nhat = d / np.linalg.norm(d, axis=1)[:, None]
        arm_i = (pile.radius[c.i] - 0.5 * c.overlap)[:, None] * nhat
        arm_j = -(pile.radius[c.j] - 0.5 * c.overlap)[:, None] * nhat
        np.add.at(sig, c.i, -c.force[:, :, None] * arm_i[:, None, :])
        np.add.at(sig, c.j, c.force[:, :, None] * arm_j[:, None, :])
    fl = pile.floor
    if len(fl):
        arm = np.column_stack([np.zeros(len(fl)), -pile.x[fl.i, 1]])
        np.add.at(sig, fl.i, -fl.force[:, :, None] * arm[:, None, :])
    sig /= (np.pi * pile.radius**2)[:, None, None]
    return sig, 0.5 * (sig[:, 0, 0] + sig[:, 1, 1])


# --------------------------------------------------------------------------- the field


@dataclass(frozen=True, eq=False)
class StressField:
    """Mean contact stress of an ensemble on a plaquette grid, and what follows from it.

    Arrays are (ny, ncol): rows from the floor up, columns from -x to +x. Paper frame:
    ``x`` (ncol,) from the axis, ``y`` (ny,) row centres above the floor, ``z = H - y``.
    ``sxx, sxz, szz``: mean stress (sxz the symmetric part), ``asym``: mean
    (s_xz - s_zx) / 2; ``P, R, psi, Y`` from the mean; ``*_err``: jackknife errors (NaN
    for one pile); ``coverage``: fraction of piles whose fitted triangle contains the
    plaquette centre (of piles with any stress in it when no fit was made).
    ``samples`` (n, ny, ncol, 4): each pile's (s_xx, s_xz, s_zx, s_zz).
    """

    grid: Grid
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    apex_height: float
    phi: float
    tan_phi: float
    density: float
    g: float
    n_piles: int
    sxx: np.ndarray
    sxz: np.ndarray
    szz: np.ndarray
    asym: np.ndarray
    P: np.ndarray
    R: np.ndarray
    psi: np.ndarray
    Y: np.ndarray
    sxx_err: np.ndarray
    sxz_err: np.ndarray
    szz_err: np.ndarray
    P_err: np.ndarray
    R_err: np.ndarray
    psi_err: np.ndarray
    Y_err: np.ndarray
    coverage: np.ndarray
    samples: np.ndarray = field(repr=False)
    fits: tuple[Repose, ...] = field(default=(), repr=False)
    folded_: bool = False

    @property
    def S(self) -> np.ndarray:
        """(ny, ncol) S = x tan(phi) / z; NaN where z <= 0 (at or above the apex)."""
        z = self.z[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(z > 0, self.x[None, :] * self.tan_phi / z, np.nan)

    def scaled(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """s_ij = sigma_ij / (rho g z) for name in 'xx', 'xz', 'zz', with its error."""
        if name not in ("xx", "xz", "zz"):
            raise ValueError(f"name={name!r}: allowed values are 'xx', 'xz', 'zz'")
        z = self.z[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.where(z > 0, 1.0 / (self.density * self.g * z), np.nan)
        return getattr(self, "s" + name) * scale, getattr(self, f"s{name}_err") * scale

    def folded(self) -> StressField:
        """The mirror-symmetrised field: each pile averaged with its mirror image
        (s_xx, s_zz even and s_xz odd in x). Use it for fits of Psi(S) on S >= 0."""
        m = self.samples[:, :, ::-1, :]
        sgn = np.array([1.0, -1.0, -1.0, 1.0])
        sym = 0.5 * (self.samples + sgn * m)
        cov = 0.5 * (self.coverage + self.coverage[:, ::-1])
        return _build(
            self.grid, sym, self.fits, self.apex_height, self.phi, self.density, self.g, cov, True
        )


def _derived(mean: np.ndarray, phi: float):
    sxx, sxz, szx, szz = (mean[..., k] for k in range(4))
    s = 0.5 * (sxz + szx)
    P, R, psi, Y = invariants(sxx, s, szz, phi)
    return {"sxx": sxx, "sxz": s, "szz": szz, "P": P, "R": R, "psi": psi, "Y": Y}


def _jackknife(samples: np.ndarray, phi: float, full: dict) -> dict:
    n = len(samples)
    names = ("sxx", "sxz", "szz", "P", "R", "psi", "Y")
    if n < 2:
        return {k + "_err": np.full(samples.shape[1:3], np.nan) for k in names}
    total = samples.sum(axis=0)
    acc = {k: np.zeros(samples.shape[1:3]) for k in names}
    for k in range(n):
        d = _derived((total - samples[k]) / (n - 1), phi)
        for name in names:
            diff = d[name] - full[name]
            if name == "psi":
                diff = (diff + np.pi / 2) % np.pi - np.pi / 2
            acc[name] += diff**2
    return {k + "_err": np.sqrt((n - 1) / n * acc[k]) for k in names}


def _build(grid, samples, fits, apex_height, phi, density, g, coverage, folded=False):
    mean = samples.mean(axis=0)
    full = _derived(mean, phi)
    errs = _jackknife(samples, phi, full)
    y = grid.y_centres
    return StressField(
        grid=grid,
        x=grid.x_centres,
        y=y,
        z=apex_height - y,
        apex_height=float(apex_height),
        phi=float(phi),
        tan_phi=float(np.tan(phi)),
        density=float(density),
        g=float(g),
        n_piles=len(samples),
        asym=0.5 * (mean[..., 1] - mean[..., 2]),
        coverage=coverage,
        samples=samples,
        fits=tuple(fits),
        folded_=folded,
        **full,
        **errs,
    )


def field_from_samples(
    grid: Grid,
    samples: np.ndarray,
    *,
    apex_height: float,
    phi: float,
    density: float,
    g: float,
    coverage: np.ndarray,
    folded: bool = False,
) -> StressField:
    """The ensemble field of per-pile plaquette stresses already measured on ``grid``
    (``samples`` (piles, ny, ncol, 4) in the paper's frame): the mean, P, R, Psi, Y from
    it and jackknife errors, as :func:`stress_field` builds it from piles. ``folded``: the
    samples are already mirror-averaged (the ensemble's per-pile ``stress_folded``)."""
    samples = np.asarray(samples, dtype=float)
    if samples.ndim != 4 or samples.shape[1:] != (*grid.shape, 4):
        raise ValueError(f"samples {samples.shape} do not match grid {grid.shape} x 4")
    return _build(grid, samples, (), apex_height, phi, density, g, coverage, folded)


def stress_field(
    piles: Pile | Iterable[Pile],
    side: float = SIDE,
    *,
    apex: str | float = "fit",
    phi: float | None = None,
    density: str | float = "triangle",
    grid: Grid | None = None,
) -> StressField:
    """The ensemble-mean contact stress on plaquettes and P, R, Psi, Y from it.

    ``apex``: 'fit' (the mean apex height H of the per-pile triangle fits), 'top' (the
    mean height of the top of the highest grain) or a number [lambda]. ``phi``: the angle
    of repose used in S and Y (default: mean of the per-pile fits). ``density``:
    'triangle', 'grain' or a number (mass per lambda^2), see the module docstring.
    Configurations too small for a triangle fit need ``apex`` other than 'fit', an
    explicit ``phi`` and ``density`` other than 'triangle'.
    """
    plist = as_piles(piles)
    grid = grid or Grid.covering(plist, side)
    need_fit = apex == "fit" or phi is None or density == "triangle"
    fits: list[Repose] = []
    if need_fit:
        try:
            fits = [fit_triangle(p.x, p.radius) for p in plist]
        except ValueError as e:
            raise ValueError(
                f"{e}; for such configurations pass apex='top' (or a height), phi=... and "
                "density='grain' (or a number)"
            ) from None
    if apex == "fit":
        H = float(np.mean([f.apex_height for f in fits]))
    elif apex == "top":
        H = float(np.mean([(p.x[:, 1] + p.radius).max() for p in plist]))
    elif isinstance(apex, int | float) and not isinstance(apex, bool):
        H = float(apex)
    else:
        raise ValueError(f"apex={apex!r}: allowed values are 'fit', 'top' or a number")
    if phi is None:
        phi = float(np.mean([f.value for f in fits]))
    if not 0 < phi < np.pi / 2:
        raise ValueError(f"phi={phi!r}: must be in (0, pi/2)")
    model = plist[0].params.model
    if density == "triangle":
        rho = float(np.mean([p.mass.sum() / f.area for p, f in zip(plist, fits)]))
    elif density == "grain":
        rho = model.mass_small / model.radius_small**2
    elif isinstance(density, int | float) and not isinstance(density, bool) and density > 0:
        rho = float(density)
    else:
        raise ValueError(f"density={density!r}: allowed values are 'triangle', 'grain', or > 0")
    gs = {p.params.model.g for p in plist}
    if len(gs) > 1:
        raise ValueError(f"the piles were grown with different g {sorted(gs)}: not one ensemble")
    samples = np.stack(
        [np.stack(to_paper_frame(plaquette_stress(p, grid)), axis=-1) for p in plist]
    )
    if fits:
        xc, yc = grid.x_centres[None, :], grid.y_centres[:, None]
        coverage = np.mean([yc < f.height(xc) for f in fits], axis=0)
    else:
        coverage = np.mean(np.any(samples != 0, axis=-1), axis=0)
    return _build(grid, samples, fits, H, phi, rho, model.g, coverage)


# --------------------------------------------------------------------------- curves


@dataclass(frozen=True, eq=False)
class Curves:
    """Values along plaquette rows: ``z`` (k,) heights from the apex, ``row`` (k,) row
    indices, ``S`` (k, ncol), ``value`` and ``err`` (k, ncol); NaN where masked
    (coverage below the minimum, or z <= 0). ``name`` says what ``value`` is."""

    name: str
    z: np.ndarray
    row: np.ndarray
    S: np.ndarray
    value: np.ndarray
    err: np.ndarray
    n_piles: int

    def bulk(self, bottom_rows: int = 1) -> Curves:
        """These curves without the ``bottom_rows`` plaquette rows next to the floor (row
        indices below it): the floor row carries the bottom function (Psi ~ 0.2-0.3), not
        the bulk's, and its small error bars would dominate any pooled fit."""
        return self._rows(self.row >= bottom_rows)

    def bottom(self, bottom_rows: int = 1) -> Curves:
        """Only the ``bottom_rows`` rows next to the floor (the bottom function)."""
        return self._rows(self.row < bottom_rows)

    def _rows(self, keep: np.ndarray) -> Curves:
        return Curves(
            self.name,
            self.z[keep],
            self.row[keep],
            self.S[keep],
            self.value[keep],
            self.err[keep],
            self.n_piles,
        )

    def _kept(self, s_min: float, s_max: float) -> np.ndarray:
        S, v = self.S.ravel(), self.value.ravel()
        return np.isfinite(S) & np.isfinite(v) & (S >= s_min) & (S <= s_max)

    def points(self, s_min: float = 0.0, s_max: float = np.inf):
        """Pooled finite (S, value, err) with s_min <= S <= s_max."""
        keep = self._kept(s_min, s_max)
        return self.S.ravel()[keep], self.value.ravel()[keep], self.err.ravel()[keep]

    def cells(self, s_min: float = 0.0, s_max: float = np.inf) -> tuple[np.ndarray, np.ndarray]:
        """(field row, column) of each of :meth:`points`' points, in the same order."""
        keep = self._kept(s_min, s_max)
        rows = np.broadcast_to(self.row[:, None], self.S.shape).ravel()[keep]
        cols = np.broadcast_to(np.arange(self.S.shape[1]), self.S.shape).ravel()[keep]
        return rows.astype(np.int64), cols.astype(np.int64)


def _rows(field: StressField, heights: Sequence[float] | None, min_z: float) -> np.ndarray:
    if heights is None:
        return np.nonzero(field.z >= min_z)[0][::-1]
    z = np.asarray(heights, dtype=float)
    return np.array([int(np.argmin(np.abs(field.z - h))) for h in z], dtype=np.int64)


def _curves(name, field, value, err, heights, min_coverage, min_z):
    rows = _rows(field, heights, min_z)
    mask = field.coverage[rows] >= min_coverage
    S = field.S[rows]
    ok = mask & np.isfinite(S)
    return Curves(
        name=name,
        z=field.z[rows],
        row=rows,
        S=np.where(ok, S, np.nan),
        value=np.where(ok, value[rows], np.nan),
        err=np.where(ok, err[rows], np.nan),
        n_piles=field.n_piles,
    )


def psi_curves(
    field: StressField,
    heights: Sequence[float] | None = None,
    min_coverage: float = 0.5,
    min_z: float | None = None,
) -> Curves:
    """Psi(S, z) along plaquette rows at ``heights`` z (nearest rows; default every row
    with z >= 2 side, deepest first)."""
    min_z = 2 * field.grid.side if min_z is None else min_z
    return _curves("psi", field, field.psi, field.psi_err, heights, min_coverage, min_z)


def scaled_curves(
    field: StressField,
    name: str,
    heights: Sequence[float] | None = None,
    min_coverage: float = 0.5,
    min_z: float | None = None,
) -> Curves:
    """s_ij(S, z) = sigma_ij / (rho g z) along rows (name 'xx', 'xz' or 'zz')."""
    v, e = field.scaled(name)
    min_z = 2 * field.grid.side if min_z is None else min_z
    return _curves("s_" + name, field, v, e, heights, min_coverage, min_z)


@dataclass(frozen=True, eq=False)
class Collapse:
    """How far curves at different z are from one function of S.

    Each curve is folded (odd part, S >= 0) and interpolated to ``s`` (no extrapolation);
    ``spread`` (len(s),) is the standard deviation across heights at each S, ``rms`` the
    root mean square of the spread [units of the curves], ``chi2_dof`` the scatter about
    the weighted mean curve in units of the error bars (NaN without errors; about 1 for
    curves that collapse within their errors), ``n_curves`` the curves used, ``dof`` the
    degrees of freedom of that scatter (the sum over S of the curves there, less one) and
    ``mean`` the weighted mean curve at ``s``.
    """

    rms: float
    chi2_dof: float
    s: np.ndarray
    spread: np.ndarray
    n_curves: int
    dof: float = np.nan
    mean: np.ndarray | None = None

    @property
    def chi2(self) -> float:
        """The scatter about the weighted mean curve, in units of the error bars (summed)."""
        return float(self.chi2_dof * self.dof)


def _fold_rows(curves: Curves, odd: bool):
    """Per row: S >= 0 of the columns right of the axis, values folded with the mirror."""
    ncol = curves.S.shape[1]
    c = ncol // 2
    sgn = -1.0 if odd else 1.0
    S = curves.S[:, c:]
    v = 0.5 * (curves.value[:, c:] + sgn * curves.value[:, c::-1])
    e = 0.5 * np.hypot(curves.err[:, c:], curves.err[:, c::-1])
    return S, v, e


def collapse(curves: Curves, s: np.ndarray | None = None, odd: bool | None = None) -> Collapse:
    """The collapse measure of :class:`Collapse` (Psi and s_xz are odd in S, s_xx, s_zz even)."""
    s = np.linspace(0.05, 0.95, 10) if s is None else np.asarray(s, dtype=float)
    odd = curves.name in ("psi", "s_xz") if odd is None else odd
    S, v, e = _fold_rows(curves, odd)
    vals, errs = [], []
    for Sr, vr, er in zip(S, v, e):
        ok = np.isfinite(Sr) & np.isfinite(vr)
        if ok.sum() < 2:
            continue
        xs, ys, es = Sr[ok], vr[ok], er[ok]
        inside = (s >= xs.min()) & (s <= xs.max())
        vals.append(np.where(inside, np.interp(s, xs, ys), np.nan))
        errs.append(np.where(inside, np.interp(s, xs, es), np.nan))
    if len(vals) < 2:
        raise ValueError(f"a collapse measure needs at least 2 curves with data, got {len(vals)}")
    V, E = np.array(vals), np.array(errs)
    count = np.sum(np.isfinite(V), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        spread = np.where(count >= 2, np.nanstd(V, axis=0, ddof=1), np.nan)
        w = 1.0 / E**2
        wm = np.nansum(w * V, axis=0) / np.nansum(np.where(np.isfinite(V), w, 0), axis=0)
        r2 = (V - wm) ** 2 * w
    ok = count >= 2
    rms = float(np.sqrt(np.nanmean(spread[ok] ** 2))) if ok.any() else np.nan
    chi2 = dof = np.nan
    if np.isfinite(E[np.isfinite(V)]).all() and ok.any():
        dof = float(np.sum(count[ok] - 1))
        chi2 = float(np.nansum(r2[:, ok]) / dof)
    return Collapse(rms, chi2, s, spread, len(vals), dof, np.where(ok, wm, np.nan))


# --------------------------------------------------------------------------- fits


@dataclass(frozen=True)
class TanhFit:
    """Psi(S) = ((pi - 2 phi) / 4) tanh(beta S) / tanh(beta) (eq. psifit), phi fixed."""

    beta: float
    err: float
    phi: float
    chi2_dof: float
    n_points: int

    def __call__(self, S):
        a = (np.pi - 2 * self.phi) / 4
        return a * np.tanh(self.beta * np.asarray(S)) / np.tanh(self.beta)


@dataclass(frozen=True, eq=False)
class SeriesFit:
    """Psi(S) = alpha S - beta S^3 + gamma S^5 (eq. psiex) on 0 <= S <= s_max."""

    alpha: float
    alpha_err: float
    beta: float
    beta_err: float
    gamma: float
    gamma_err: float
    cov: np.ndarray
    s_max: float
    chi2_dof: float
    n_points: int

    def __call__(self, S):
        S = np.asarray(S, dtype=float)
        return self.alpha * S - self.beta * S**3 + self.gamma * S**5


def _fit_points(data, s_max):
    if isinstance(data, StressField):
        f = data if data.folded_ else data.folded()
        data = psi_curves(f)
    if isinstance(data, Curves):
        S, v, e = data.points(s_min=1e-12, s_max=s_max)
    else:
        S, v, e = (np.asarray(a, dtype=float) for a in data)
        keep = np.isfinite(S) & np.isfinite(v) & (S > 0) & (S <= s_max)
        S, v, e = S[keep], v[keep], e[keep]
    weighted = len(e) and np.all(np.isfinite(e)) and np.all(e > 0)
    return S, v, (e if weighted else None)


def fit_psi_tanh(data, phi: float | None = None, s_max: float = 1.0) -> TanhFit:
    """Fit beta of eq. (psifit) to measured Psi(S).

    ``data``: a StressField (folded internally; its phi is used), a Curves of Psi, or a
    tuple (S, psi, err) of arrays (err may be NaN: unweighted). Points with 0 < S <= s_max.
    """
    from scipy.optimize import curve_fit

    if phi is None:
        if not isinstance(data, StressField):
            raise ValueError("phi is needed unless data is a StressField")
        phi = data.phi
    S, v, e = _fit_points(data, s_max)
    if len(S) < 2:
        raise ValueError(f"a tanh fit needs at least 2 points with 0 < S <= {s_max}, got {len(S)}")
    a = (np.pi - 2 * phi) / 4

    def f(s, b):
        return a * np.tanh(b * s) / np.tanh(b)

    p, cov = curve_fit(
        f, S, v, p0=(2.0,), sigma=e, absolute_sigma=e is not None, bounds=(1e-6, 100.0)
    )
    res = (v - f(S, *p)) / (e if e is not None else 1.0)
    chi2 = float(res @ res / (len(S) - 1)) if e is not None and len(S) > 1 else np.nan
    return TanhFit(float(p[0]), float(np.sqrt(cov[0, 0])), float(phi), chi2, len(S))


def fit_psi_series(data, s_max: float = 0.6) -> SeriesFit:
    """Fit alpha, beta, gamma of eq. (psiex) to measured Psi(S) on 0 < S <= s_max (linear
    least squares; weighted by the error bars when every point has one)."""
    S, v, e = _fit_points(data, s_max)
    if len(S) < 4:
        raise ValueError(
            f"a series fit of 3 coefficients needs at least 4 points with 0 < S <= {s_max}, "
            f"got {len(S)}"
        )
    basis = np.column_stack([S, -(S**3), S**5])
    c, cov, chi2 = weighted_linear_fit(basis, v, e)
    err = np.sqrt(np.diag(cov))
    return SeriesFit(
        alpha=float(c[0]),
        alpha_err=float(err[0]),
        beta=float(c[1]),
        beta_err=float(err[1]),
        gamma=float(c[2]),
        gamma_err=float(err[2]),
        cov=cov,
        s_max=float(s_max),
        chi2_dof=chi2,
        n_points=len(S),
    )


@dataclass(frozen=True)
class PsiMaximum:
    """Where Psi(S, z) peaks along one row: ``S_m``; ``err`` its statistical error (the
    error bars of the three points the parabola goes through, over independent piles,
    propagated to its vertex; NaN without error bars or without a parabola);
    ``resolution`` half the S spacing; ``psi_max`` the peak value; ``z``."""

    S_m: float
    err: float
    psi_max: float
    z: float
    resolution: float = float("nan")


def psi_maximum(field: StressField, row: int = 0, min_coverage: float = 0.5) -> PsiMaximum:
    """S_m measured: the maximum of the folded Psi(S) along ``row`` (0 = next to the floor),
    refined by a parabola through the three points around it."""
    f = field if field.folded_ else field.folded()
    c = f.grid.nx
    S = f.S[row, c:]
    v = np.where(f.coverage[row, c:] >= min_coverage, f.psi[row, c:], np.nan)
    ok = np.isfinite(S) & np.isfinite(v) & (S > 0)
    if ok.sum() < 3:
        raise ValueError(f"row {row} has {int(ok.sum())} points with S > 0: too few for S_m")
    idx = np.nonzero(ok)[0]
    k = idx[int(np.argmax(v[idx]))]
    dS = float(np.median(np.diff(S[idx])))
    Sm, pm, err = float(S[k]), float(v[k]), float("nan")
    if k - 1 in idx and k + 1 in idx:
        y = v[k - 1 : k + 2]
        if y[0] - 2 * y[1] + y[2] < 0:
            Sm = float(S[k] + _vertex_shift(y) * dS)
            pm = float(y[1] - 0.25 * (y[0] - y[2]) * _vertex_shift(y))
            e = f.psi_err[row, c:][k - 1 : k + 2]
            if np.all(np.isfinite(e)):
                err = _vertex_error(y, e) * dS
    return PsiMaximum(S_m=Sm, err=err, psi_max=pm, z=float(f.z[row]), resolution=0.5 * dS)


def _vertex_shift(y: np.ndarray) -> float:
    """Vertex of the parabola through (-1, y0), (0, y1), (1, y2), in units of the step."""
    return float(0.5 * (y[0] - y[2]) / (y[0] - 2 * y[1] + y[2]))


def _vertex_error(y: np.ndarray, e: np.ndarray) -> float:
    """The vertex's standard error from independent errors ``e`` of the three values
    (first-order propagation, derivatives by central differences)."""
    grad = np.empty(3)
    for q in range(3):
        h = 1e-6 * max(abs(y[q]), 1e-3)
        up, dn = y.copy(), y.copy()
        up[q] += h
        dn[q] -= h
        grad[q] = (_vertex_shift(up) - _vertex_shift(dn)) / (2 * h)
    return float(np.sqrt(np.sum((grad * e) ** 2)))


__all__ = [
    "SIDE",
    "Grid",
    "StressField",
    "Curves",
    "Collapse",
    "TanhFit",
    "SeriesFit",
    "PsiMaximum",
    "segments",
    "share",
    "plaquette_stress",
    "to_paper_frame",
    "load_across",
    "weight_above",
    "row_balance",
    "invariants",
    "grain_stress",
    "stress_field",
    "field_from_samples",
    "psi_curves",
    "scaled_curves",
    "collapse",
    "fit_psi_tanh",
    "fit_psi_series",
    "psi_maximum",
]


@dataclass(frozen=True, eq=False)
class Stability:
    """The paper's stability claim, eq. (stability2): Y = R / (P sin phi) <= 1 everywhere,
    saturated (Y = 1) at the surface. Over the covered bulk plaquettes (rows above the
    ``bottom_rows`` next to the floor): ``Y`` their values, ``median``, ``p90``,
    ``fraction_above`` the fraction with Y > 1, ``significant_above`` the fraction with
    Y - 2 Y_err > 1 (NaN without error bars); ``surface`` and ``surface_err``: the mean Y
    of the plaquettes with 0.8 < |S| <= 1 and its error (standard error over those
    plaquettes, or their jackknife errors combined when larger)."""

    Y: np.ndarray
    median: float
    p90: float
    fraction_above: float
    significant_above: float
    surface: float
    surface_err: float
    n_plaquettes: int


def stability(field: StressField, bottom_rows: int = 1, min_coverage: float = 0.5) -> Stability:
    """Y over the pile and at its surface (see :class:`Stability`)."""
    S = np.abs(field.S)
    rows = np.arange(len(field.y))[:, None] >= bottom_rows
    ok = rows & (field.coverage >= min_coverage) & np.isfinite(field.Y) & np.isfinite(S)
    ok &= S <= 1.0
    if ok.sum() < 3:
        raise ValueError(f"{int(ok.sum())} covered bulk plaquettes with a Y: too few")
    Y, E = field.Y[ok], field.Y_err[ok]
    with np.errstate(invalid="ignore"):
        sig = float(np.mean(Y - 2 * E > 1)) if np.isfinite(E).all() else float("nan")
    near = ok & (S > 0.8)
    ys, es = field.Y[near], field.Y_err[near]
    surface = float(ys.mean()) if len(ys) else float("nan")
    err = float("nan")
    if len(ys) >= 2:
        err = float(ys.std(ddof=1) / np.sqrt(len(ys)))
        if np.isfinite(es).all():
            err = max(err, float(np.sqrt(np.sum(es**2)) / len(ys)))
    return Stability(
        Y=Y,
        median=float(np.median(Y)),
        p90=float(np.percentile(Y, 90)),
        fraction_above=float(np.mean(Y > 1)),
        significant_above=sig,
        surface=surface,
        surface_err=err,
        n_plaquettes=int(ok.sum()),
    )
