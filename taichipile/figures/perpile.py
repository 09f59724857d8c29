"""Per-pile fields on the report's own cells, for the calibrated tests (issue 22 section 5).

A campaign summary keeps per-cell moments only, so a chi^2 over its plaquettes can use
diagonal errors and nothing else. This module keeps, for a list of piles, each pile's
values on exactly the cells the closures rows read (:mod:`.quantities.closures`):

* ``psi`` (piles, cells): the bulk Psi(S) points (:func:`.extract.bulk_psi_points`:
  folded rows z >= 2 plaquettes without the floor row, 0 < S <= 1), ``psi_S`` their S;
* ``base`` (piles, cells): the folded footprint base-pressure profile at S = x/x_max <= 1
  (x_max the mean reach), in M g / (2 x_max) of each pile, as the summary averages it;
* ``axis[comp]`` (piles, rows): s_zz and s_xx in the axis column of the bulk rows,
  ``axis_z[comp]`` their depths.

Every per-pile value comes from the one per-pile measurement the aggregation averages
(:func:`taichipile.ensemble.measures.pile_measures`: ``stress_folded``,
``base_pressure_folded``, ``apex_height``, ``phi``, ``density``, ``x_max``,
``stress_coverage``); the ensemble field those per-pile stresses make
(:func:`ensemble_field`) is the summary's field (same mean, same H, phi, density,
coverage; jackknife errors in place of the summary's delta-method ones, equal to first
order), so the cells and their S are the report's.

**Psi per pile.** ``psi`` is each pile's own Psi in the cell: the direction of the major
axis of *that pile's* stress tensor there (S from the ensemble's H and phi). The
calibrated statistic compares the mean over piles of these per-pile angles with a model;
the report's Psi is the angle of the *mean* tensor (the paper's order: stress first).
The two differ where a cell's tensors vary in direction from pile to pile (Psi is not
linear in the stress); ``psi_of_mean`` and ``psi_err`` keep the report's values beside
them, so the difference is measured (:func:`psi_order_difference`). The stresses at the
axis and the base pressure are linear in the piles' values: there the mean over piles is
the report's value exactly.

``floor_stress`` (piles, columns x >= 0, 4) and the per-pile ``phi``, ``apex_height``,
``density`` are kept too: the floor row's S_m (:func:`s_m_bootstrap`) is re-measured on
bootstrap ensembles, and the report's quartic fit of the floor row's Psi is judged with the
full covariance between its cells (:func:`bottom_fit_test`), over the cells every pile
fills (:func:`taichipile.analysis.calibrated.filled_in_every_pile`: a cell some pile leaves
empty is empty in some bootstrap ensembles, and its angle undefined there).

``psi_stress`` (piles, cells, 3) keeps each pile's folded stress (s_xx, the symmetric
s_xz, s_zz) on the bulk Psi cells: the report's Psi (of the mean tensor) of bootstrap
ensembles, :func:`psi_replicates`, calibrates the fits to it without the per-pile angle;
the stability ratio Y = R / (P sin phi) of the same mean tensors, :func:`y_replicates`,
calibrates the stability rows (:mod:`.quantities.stability`).

**The collapse** (:mod:`.quantities.collapse`: Psi(S, z) of the *unfolded* field, every
row z >= 2 plaquettes, folded row by row) is kept as each pile's stress (s_xx, the
symmetric s_xz, s_zz) on the cells its curves read, ``collapse_stress`` (piles, cells, 3)
at ``collapse_cells`` (row, column) with their ``collapse_S``, and the rows' indices and z
(``collapse_rows``, ``collapse_z``): :func:`collapse_test` rebuilds the report's curves
(Psi of the mean tensor, jackknife errors) and the same curves on bootstrap ensembles.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .. import analysis as an
from ..analysis.stress import field_from_samples
from ..ensemble.measures import PLAQUETTE
from . import extract as ex

#: components of the per-pile stress (the measures' last axis)
COMPONENT = {"xx": 0, "xz": 1, "zx": 2, "zz": 3}
MIRROR_SIGN = np.array([1.0, -1.0, -1.0, 1.0])  # s_xx, s_zz even, s_xz, s_zx odd in x
S_M_RESAMPLES = 500


def _stack(measured: Sequence[Mapping], key: str) -> np.ndarray:
    return np.stack([np.asarray(m[key], dtype=float) for m in measured])


def ensemble_field(measured: Sequence[Mapping], g: float) -> an.StressField:
    """The folded ensemble field of the piles' measures (``pile_measures`` dicts), as the
    summary builds it (:func:`.extract.stress_field` with ``folded=True``): the mean of
    the per-pile ``stress_folded`` mirrored onto x < 0, H, phi and the density the mean
    over piles, coverage the mirror-averaged mean coverage; its ``samples`` are the
    piles' mirrored folded stresses."""
    if len(measured) < 2:
        raise ValueError(f"an ensemble field needs at least 2 piles, got {len(measured)}")
    half = _stack(measured, "stress_folded")  # (piles, ny, nx + 1, 4)
    full = np.concatenate([half[:, :, :0:-1, :] * MIRROR_SIGN, half], axis=2)
    cov = _stack(measured, "stress_coverage").mean(axis=0)
    grid = an.Grid(PLAQUETTE, half.shape[2] - 1, half.shape[1])
    return field_from_samples(
        grid,
        full,
        apex_height=float(np.mean([m["apex_height"] for m in measured])),
        phi=float(np.mean([m["phi"] for m in measured])),
        density=float(np.mean([m["density"] for m in measured])),
        g=float(g),
        coverage=0.5 * (cov + cov[:, ::-1]),
        folded=True,
    )


def psi_of_samples(samples: np.ndarray) -> np.ndarray:
    """Each sample's own Psi (the symmetric part of its tensor), (..., 4) -> (...)."""
    sym = 0.5 * (samples[..., 1] + samples[..., 2])
    return an.invariants(samples[..., 0], sym, samples[..., 3])[2]


def unfolded_field(measured: Sequence[Mapping], g: float) -> an.StressField:
    """The unfolded ensemble field of the piles' measures, as the summary builds it
    (:func:`.extract.stress_field`): the mean of the per-pile ``stress``, coverage the
    mean coverage, H, phi and the density the means over piles."""
    full = _stack(measured, "stress")  # (piles, ny, ncol, 4)
    return field_from_samples(
        an.Grid(PLAQUETTE, (full.shape[2] - 1) // 2, full.shape[1]),
        full,
        apex_height=float(np.mean([m["apex_height"] for m in measured])),
        phi=float(np.mean([m["phi"] for m in measured])),
        density=float(np.mean([m["density"] for m in measured])),
        g=float(g),
        coverage=_stack(measured, "stress_coverage").mean(axis=0),
    )


def collapse_curves_of(field_: an.StressField) -> an.Curves:
    """The Psi(S, z) curves the report's collapse reads (:mod:`.quantities.collapse`)."""
    return an.psi_curves(field_)


def _symmetric(samples: np.ndarray) -> np.ndarray:
    """(..., 4) paper-frame stress -> (..., 3): s_xx, the symmetric s_xz, s_zz."""
    return np.stack(
        [samples[..., 0], 0.5 * (samples[..., 1] + samples[..., 2]), samples[..., 3]], axis=-1
    )


def collapse_fields(measured: Sequence[Mapping], g: float) -> dict[str, np.ndarray]:
    """The per-pile stress on the collapse's cells (module docstring), or nothing where
    fewer than two rows have two cells (no collapse to test)."""
    full = unfolded_field(measured, g)
    curves = collapse_curves_of(full)
    ok = np.isfinite(curves.S) & np.isfinite(curves.value)
    if np.sum(ok.sum(axis=1) >= 2) < 2:
        return {}
    k, cols = np.nonzero(ok)
    rows = curves.row[k]
    return {
        "collapse_cells": np.stack([rows, cols], axis=1).astype(np.int64),
        "collapse_S": curves.S[k, cols],
        "collapse_rows": curves.row.astype(np.int64),
        "collapse_z": curves.z,
        "collapse_stress": _symmetric(full.samples[:, rows, cols, :]),
    }


def axis_points(folded: an.StressField) -> dict[str, tuple]:
    """The axis column's bulk rows the closures read, per 'zz' / 'xx': (z, s, err, rows,
    column) with s the scaled stress of the field, only rows with an error bar."""
    j = int(np.argmin(np.abs(folded.x)))
    out = {}
    for comp in ("zz", "xx"):
        c = an.scaled_curves(folded, comp).bulk(ex.BOTTOM_ROWS)
        v, e = c.value[:, j], c.err[:, j]
        keep = np.isfinite(v) & np.isfinite(e) & (e > 0)
        out[comp] = (c.z[keep], v[keep], e[keep], c.row[keep], j)
    return out


def base_cells(x: np.ndarray, p: np.ndarray, err: np.ndarray, x_max: float) -> np.ndarray:
    """The folded base-pressure cells the closures read: S = x/x_max <= 1 with a finite
    value and a positive error."""
    S = np.asarray(x, dtype=float) / x_max
    return (S <= 1.0) & np.isfinite(p) & np.isfinite(err) & (err > 0)


@dataclass(eq=False)
class PileFields:
    """One parameter point's per-pile fields on the closures' cells (module docstring)."""

    point: str
    mu: float
    n: int
    phi: float  # the ensemble's (mean over piles)
    psi_S: np.ndarray
    psi: np.ndarray
    psi_of_mean: np.ndarray
    psi_err: np.ndarray
    base_S: np.ndarray
    base: np.ndarray
    axis_z: dict[str, np.ndarray]
    axis: dict[str, np.ndarray]
    floor_stress: np.ndarray  # (piles, nx + 1, 4), the floor row's folded stress
    pile_phi: np.ndarray
    pile_apex: np.ndarray
    pile_density: np.ndarray
    floor_coverage: np.ndarray  # (nx + 1,)
    g: float
    floor: str = ""  # the floor model of the piles (params.model.floor)
    base_x: np.ndarray = field(default_factory=lambda: np.zeros(0))  # the base cells' x
    psi_cells: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    collapse_cells: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    collapse_S: np.ndarray = field(default_factory=lambda: np.zeros(0))
    collapse_rows: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    collapse_z: np.ndarray = field(default_factory=lambda: np.zeros(0))
    collapse_stress: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))
    psi_stress: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))

    @property
    def n_piles(self) -> int:
        return int(self.psi.shape[0]) if self.psi.size else len(self.pile_phi)

    # ------------------------------------------------------------- npz
    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays to save (float32 for the per-pile ones), keys ``<point>/<name>``."""
        f4 = np.float32
        a = {
            "meta": np.array([self.mu, self.n, self.phi, self.g]),
            "psi_S": self.psi_S,
            "psi": self.psi.astype(f4),
            "psi_of_mean": self.psi_of_mean,
            "psi_err": self.psi_err,
            "base_S": self.base_S,
            "base": self.base.astype(f4),
            "floor_stress": self.floor_stress.astype(f4),
            "pile_phi": self.pile_phi,
            "pile_apex": self.pile_apex,
            "pile_density": self.pile_density,
            "floor_coverage": self.floor_coverage,
            "floor": np.array(self.floor),
            "base_x": self.base_x,
            "psi_cells": self.psi_cells,  # (row, column) of each Psi cell in the field
        }
        if self.psi_stress.size:
            a["psi_stress"] = self.psi_stress.astype(f4)
        if len(self.collapse_cells):
            a.update(
                collapse_cells=self.collapse_cells,
                collapse_S=self.collapse_S,
                collapse_rows=self.collapse_rows,
                collapse_z=self.collapse_z,
                collapse_stress=self.collapse_stress.astype(f4),
            )
        for comp in self.axis:
            a[f"axis_z_{comp}"] = self.axis_z[comp]
            a[f"axis_{comp}"] = self.axis[comp].astype(f4)
        return {f"{self.point}/{k}": v for k, v in a.items()}

    @classmethod
    def from_arrays(cls, point: str, arrays: Mapping[str, np.ndarray]) -> PileFields:
        a = {
            k.split("/", 1)[1]: np.asarray(v)
            for k, v in arrays.items()
            if k.startswith(point + "/")
        }
        if "meta" not in a:
            raise KeyError(f"{point!r}: no per-pile fields for this point")
        mu, n, phi, g = (float(v) for v in a["meta"])
        f8 = np.float64
        axis = {c: a[f"axis_{c}"].astype(f8) for c in ("zz", "xx") if f"axis_{c}" in a}
        return cls(
            point=point,
            mu=mu,
            n=int(n),
            phi=phi,
            psi_S=a["psi_S"].astype(f8),
            psi=a["psi"].astype(f8),
            psi_of_mean=a["psi_of_mean"].astype(f8),
            psi_err=a["psi_err"].astype(f8),
            base_S=a["base_S"].astype(f8),
            base=a["base"].astype(f8),
            axis_z={c: a[f"axis_z_{c}"].astype(f8) for c in axis},
            axis=axis,
            floor_stress=a["floor_stress"].astype(f8),
            pile_phi=a["pile_phi"].astype(f8),
            pile_apex=a["pile_apex"].astype(f8),
            pile_density=a["pile_density"].astype(f8),
            floor_coverage=a["floor_coverage"].astype(f8),
            g=g,
            floor=str(a["floor"]) if "floor" in a else "",
            base_x=a["base_x"].astype(f8) if "base_x" in a else np.zeros(0),
            psi_cells=a["psi_cells"] if "psi_cells" in a else np.zeros((0, 2), np.int64),
            psi_stress=a["psi_stress"].astype(f8) if "psi_stress" in a else np.zeros((0, 0, 3)),
            **(
                {
                    "collapse_cells": a["collapse_cells"].astype(np.int64),
                    "collapse_S": a["collapse_S"].astype(f8),
                    "collapse_rows": a["collapse_rows"].astype(np.int64),
                    "collapse_z": a["collapse_z"].astype(f8),
                    "collapse_stress": a["collapse_stress"].astype(f8),
                }
                if "collapse_cells" in a
                else {}
            ),
        )


def points_in(arrays: Mapping[str, np.ndarray]) -> list[str]:
    """The point names an npz of :meth:`PileFields.arrays` holds."""
    return sorted({k.split("/", 1)[0] for k in arrays if k.endswith("/meta")})


def pile_fields(
    point: str, mu: float, n: int, measured: Sequence[Mapping], g: float, floor: str = ""
) -> PileFields:
    """The per-pile fields of one point from its piles' ``pile_measures`` dicts."""
    folded = ensemble_field(measured, g)
    samples = folded.samples  # (piles, ny, ncol, 4), mirrored
    S, _, e, rows, cols = ex.bulk_psi_points(folded)
    good = np.isfinite(e) & (e > 0)
    rows, cols = rows[good], cols[good]
    psi = psi_of_samples(samples[:, rows, cols, :])
    base_all = _stack(measured, "base_pressure_folded")
    x = np.asarray(measured[0]["grid/base_x_folded"], dtype=float)
    x_max = float(np.mean([m["x_max"] for m in measured]))
    mean, sem = base_all.mean(axis=0), base_all.std(axis=0, ddof=1) / math.sqrt(len(base_all))
    keep = base_cells(x, mean, sem, x_max)
    axis_z, axis = {}, {}
    for comp, (z, _, _, arows, j) in axis_points(folded).items():
        scale = 1.0 / (folded.density * folded.g * z)
        axis_z[comp] = z
        axis[comp] = samples[:, arows, j, COMPONENT[comp]] * scale
    nx = folded.grid.nx
    coll = collapse_fields(measured, g)
    return PileFields(
        point=point,
        mu=float(mu),
        n=int(n),
        phi=folded.phi,
        psi_S=S[good],
        psi=psi,
        psi_of_mean=folded.psi[rows, cols],
        psi_err=folded.psi_err[rows, cols],
        base_S=x[keep] / x_max,
        base=base_all[:, keep],
        axis_z=axis_z,
        axis=axis,
        floor_stress=samples[:, 0, nx:, :],
        pile_phi=np.array([float(m["phi"]) for m in measured]),
        pile_apex=np.array([float(m["apex_height"]) for m in measured]),
        pile_density=np.array([float(m["density"]) for m in measured]),
        floor_coverage=folded.coverage[0, nx:],
        g=float(g),
        floor=floor,
        base_x=x[keep],
        psi_cells=np.stack([rows, cols], axis=1),
        psi_stress=_symmetric(samples[:, rows, cols, :]),
        **coll,
    )


def pile_fields_of(piles: Sequence, point: str | None = None) -> PileFields:
    """:func:`pile_fields` of piles (``taichipile.Pile``) of one parameter point,
    measured by the aggregation's own ``pile_measures``."""
    from ..ensemble.campaign import point_name
    from ..ensemble.measures import pile_measures

    measured = [pile_measures(p) for p in piles]
    params = piles[0].params
    m = params.model
    return pile_fields(point or point_name(params), m.mu, params.growth.n, measured, m.g, m.floor)


# --------------------------------------------------------------------------- readings
def psi_order_difference(f: PileFields) -> tuple[float, float]:
    """(rms over cells of mean-of-per-pile-Psi minus Psi-of-the-mean-tensor, the same
    over the cells' standard errors): how much the calibrated statistic's Psi differs
    from the report's."""
    d = np.nanmean(f.psi, axis=0) - f.psi_of_mean
    ok = np.isfinite(d) & np.isfinite(f.psi_err) & (f.psi_err > 0)
    if not ok.any():
        return math.nan, math.nan
    return float(np.sqrt(np.mean(d[ok] ** 2))), float(
        np.sqrt(np.mean((d[ok] / f.psi_err[ok]) ** 2))
    )


def _floor_field(f: PileFields, idx: np.ndarray) -> an.StressField:
    half = f.floor_stress[idx][:, None, :, :]  # (piles, 1, nx + 1, 4)
    full = np.concatenate([half[:, :, :0:-1, :] * MIRROR_SIGN, half], axis=2)
    cov = np.concatenate([f.floor_coverage[:0:-1], f.floor_coverage])[None, :]
    return field_from_samples(
        an.Grid(PLAQUETTE, half.shape[2] - 1, 1),
        full,
        apex_height=float(f.pile_apex[idx].mean()),
        phi=float(f.pile_phi[idx].mean()),
        density=float(f.pile_density[idx].mean()),
        g=f.g,
        coverage=cov,
        folded=True,
    )


@dataclass(frozen=True)
class SmBootstrap:
    """S_m of the floor row (``an.psi_maximum``, row 0) and its pile-bootstrap error: the
    standard deviation of S_m over ensembles drawn from the piles with replacement (H and
    phi of each drawn ensemble its own mean); ``quoted_err`` the parabola's propagated
    error the report quotes; ``failed``: draws with no maximum."""

    S_m: float
    err: float
    quoted_err: float
    resamples: int
    failed: int
    interval: tuple[float, float]


def s_m_bootstrap(f: PileFields, resamples: int = S_M_RESAMPLES, seed: int = 0) -> SmBootstrap:
    """The floor row's S_m and its error by a pile bootstrap."""
    n = len(f.pile_phi)
    m0 = an.psi_maximum(_floor_field(f, np.arange(n)), row=0)
    rng = np.random.default_rng(seed)
    vals, failed = [], 0
    for _ in range(resamples):
        try:
            vals.append(an.psi_maximum(_floor_field(f, rng.integers(0, n, n)), row=0).S_m)
        except ValueError:
            failed += 1
    v = np.asarray(vals)
    lo, hi = np.quantile(v, [0.16, 0.84]) if len(v) else (math.nan, math.nan)
    return SmBootstrap(
        S_m=m0.S_m,
        err=float(v.std(ddof=1)) if len(v) > 1 else math.nan,
        quoted_err=m0.err,
        resamples=resamples,
        failed=failed,
        interval=(float(lo), float(hi)),
    )


@dataclass(frozen=True)
class BottomFitTest:
    """The report's quartic fit of the floor row's Psi (diagonal errors, all ``S``) and
    its residuals tested over the ``tested`` cells every pile fills (``filled`` marks
    them in ``S``): ``calibrated`` the report's diagonal chi^2 calibrated by a pile
    bootstrap (the verdict's test, as the closures'), ``full`` the chi^2 with the full
    bootstrap covariance between the cells, whose ``condition`` number says how far
    its inverse can be trusted."""

    S: np.ndarray
    psi: np.ndarray
    diagonal: an.FitQuality
    full: an.FitQuality
    S_m: float
    resamples: int
    filled: np.ndarray | None = None
    calibrated: object | None = None  # analysis.calibrated.CalibratedChi2, the verdict's
    condition: float = math.nan  # of the bootstrap covariance over the tested cells
    closure: object | None = None  # the fitted quartic (theory.BottomPsi)

    @property
    def tested(self) -> int:
        return len(self.S) if self.filled is None else int(self.filled.sum())


def bottom_fit_test(f: PileFields, resamples: int | None = None, seed: int = 0) -> BottomFitTest:
    """The quartic bottom model fitted to the floor row's Psi as the report fits it
    (:func:`taichipile.analysis.closure_tests.fit_bottom_quartic`, Psi of the mean tensor,
    jackknife errors), then tested with the covariance of that Psi over bootstrap
    ensembles of piles (S held at the ensemble's), over the cells every pile fills
    (:func:`taichipile.analysis.calibrated.filled_in_every_pile`, declared before the
    residuals are seen; n - 3 dof). A cell some pile leaves empty is empty in a share of
    the bootstrap ensembles, where its angle is undefined; keeping only the resamples
    that fill it would bias its variance low, so such cells are left out of this test
    (at the toe of a flat pile: few piles reach it, and Psi there is ill measured)."""
    from ..analysis import calibrated as cal
    from ..analysis import closure_tests as ct

    resamples = cal.N_RESAMPLES if resamples is None else resamples
    n = len(f.pile_phi)
    field_ = _floor_field(f, np.arange(n))
    curves = an.psi_curves(field_).bottom(ex.BOTTOM_ROWS)
    S, v, e = curves.points(*ex.PSI_S_RANGE)
    _, cols = curves.cells(*ex.PSI_S_RANGE)
    good = np.isfinite(e) & (e > 0)
    S, v, e, cols = S[good], v[good], e[good], cols[good]
    fit = ct.fit_bottom_quartic(S, v, e, f.phi)
    nx = field_.grid.nx
    half = f.floor_stress[:, cols - nx, :]  # the kept columns (x >= 0) of every pile
    filled = cal.filled_in_every_pile(half)
    if filled.sum() <= 3:
        raise ValueError(f"{int(filled.sum())} floor cells are filled in every pile")
    reps = psi_of_samples(cal.bootstrap_means(half[:, filled], resamples, seed))
    r = (v - fit.psi(S))[filled]
    full = cal.covariance_chi2(r, reps, n_params=3)
    calibrated = cal.bootstrap_residual_chi2(r, e[filled], reps, v[filled], angle=True)
    condition = float(np.linalg.cond(np.cov(reps, rowvar=False)))
    return BottomFitTest(
        S, v, fit.test.quality, full, fit.S_m, resamples, filled, calibrated, condition, fit.psi
    )


def _psi_of_mean(stress: np.ndarray) -> np.ndarray:
    """Psi of (..., 3) tensors (s_xx, s_xz, s_zz)."""
    return an.invariants(stress[..., 0], stress[..., 1], stress[..., 2])[2]


def _on_rows(f: PileFields, cell_values: np.ndarray) -> np.ndarray:
    """(..., cells) values onto the curves' (..., rows, ncol) layout, NaN elsewhere."""
    ncol = 2 * (f.floor_stress.shape[1] - 1) + 1
    where = {int(r): k for k, r in enumerate(f.collapse_rows)}
    out = np.full((*cell_values.shape[:-1], len(f.collapse_rows), ncol), np.nan)
    k = np.array([where[int(r)] for r in f.collapse_cells[:, 0]], dtype=np.int64)
    out[..., k, f.collapse_cells[:, 1]] = cell_values
    return out


def collapse_curves(f: PileFields) -> an.Curves:
    """The report's collapse curves from the per-pile stress: Psi of the mean tensor and
    its jackknife error (as :func:`taichipile.analysis.stress.field_from_samples`)."""
    if not len(f.collapse_cells):
        raise ValueError(f"{f.point}: no collapse cells kept")
    s = f.collapse_stress
    n = len(s)
    psi = _psi_of_mean(s.mean(axis=0))
    loo = _psi_of_mean((s.sum(axis=0) - s) / (n - 1))  # (piles, cells), leave one out
    d = (loo - psi + np.pi / 2) % np.pi - np.pi / 2
    err = np.sqrt((n - 1) / n * np.sum(d**2, axis=0))
    return an.Curves(
        "psi",
        f.collapse_z,
        f.collapse_rows,
        _on_rows(f, f.collapse_S),
        _on_rows(f, psi),
        _on_rows(f, err),
        n,
    )


@dataclass(frozen=True)
class CollapseTest:
    """The collapse of every row (the report's) and of the bulk rows (the floor row,
    which carries the bottom function, left out), each calibrated by a pile bootstrap."""

    rows: object  # analysis.calibrated.CalibratedCollapse
    bulk: object | None


def collapse_test(f: PileFields, resamples: int | None = None, seed: int = 0) -> CollapseTest:
    """:func:`taichipile.analysis.calibrated.collapse_chi2` of the report's collapse
    curves, with the curves of bootstrap ensembles (Psi of each ensemble's mean tensor;
    S held at the ensemble's)."""
    from ..analysis import calibrated as cal

    resamples = cal.N_RESAMPLES if resamples is None else resamples
    curves = collapse_curves(f)
    reps = _on_rows(f, _psi_of_mean(cal.bootstrap_means(f.collapse_stress, resamples, seed)))
    full = cal.collapse_chi2(curves, reps)
    keep = curves.row >= ex.BOTTOM_ROWS
    bulk = None
    if np.sum(keep) >= 2 and np.sum(keep) < len(keep):
        try:
            bulk = cal.collapse_chi2(curves.bulk(ex.BOTTOM_ROWS), reps[:, keep])
        except ValueError:
            bulk = None
    return CollapseTest(full, bulk)


def psi_replicates(f: PileFields, resamples: int | None = None, seed: int = 0) -> np.ndarray:
    """The report's Psi on the bulk cells (the angle of the mean folded tensor) of
    bootstrap ensembles of the piles, (resamples, cells); S held at the ensemble's."""
    from ..analysis import calibrated as cal

    if not f.psi_stress.size:
        raise ValueError(f"{f.point}: no per-pile stress on the Psi cells kept")
    resamples = cal.N_RESAMPLES if resamples is None else resamples
    return _psi_of_mean(cal.bootstrap_means(f.psi_stress, resamples, seed))


@dataclass(frozen=True)
class SeriesTest:
    """The centre series of eq. (psiex) fitted to the report's bulk Psi at 0 < S <= s_max
    (:func:`taichipile.analysis.fit_psi_series`) and judged by a pile bootstrap: ``test``
    the diagonal chi^2 calibrated, ``quality`` the same as a fit quality (n - 3 dof, the
    calibrated p), ``errors`` the bootstrap spread of alpha, beta, gamma (each ensemble's
    Psi refitted; the fit's own errors take the cells as independent)."""

    fit: an.SeriesFit
    test: object  # analysis.calibrated.CalibratedChi2
    quality: an.FitQuality
    errors: tuple[float, float, float]
    resamples: int


def series_test(
    f: PileFields, s_max: float = 0.6, resamples: int | None = None, seed: int = 0
) -> SeriesTest:
    """:class:`SeriesTest` of the per-pile fields' bulk Psi cells."""
    from ..analysis import calibrated as cal

    S, v, e = f.psi_S, f.psi_of_mean, f.psi_err
    keep = (S > 0) & (S <= s_max)
    S, v, e = S[keep], v[keep], e[keep]
    fit = an.fit_psi_series((S, v, e), s_max=s_max)
    basis = np.column_stack([S, -(S**3), S**5])
    model = basis @ np.array([fit.alpha, fit.beta, fit.gamma])
    reps = psi_replicates(f, resamples, seed)[:, keep]
    test = cal.bootstrap_residual_chi2(v - model, e, reps, v, angle=True, reference=model)
    coef, *_ = np.linalg.lstsq(basis / e[:, None], (reps / e).T, rcond=None)  # (3, resamples)
    errors = tuple(float(x) for x in np.std(coef, axis=1, ddof=1))
    return SeriesTest(fit, test, test.quality(3), errors, test.resamples)


def y_replicates(
    f: PileFields, resamples: int | None = None, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """The report's stability ratio Y = R / (P sin phi) on the bulk Psi cells (of the mean
    folded tensor, phi the ensemble's) and the same of bootstrap ensembles of the piles,
    ((cells,), (resamples, cells)): each ensemble's mean tensor and its own mean phi (a
    steeper pile carries a larger R / P, so holding phi would overstate the spread); S
    held at the ensemble's."""
    from ..analysis import calibrated as cal

    if not f.psi_stress.size:
        raise ValueError(f"{f.point}: no per-pile stress on the Psi cells kept")
    resamples = cal.N_RESAMPLES if resamples is None else resamples
    n, cells = f.psi_stress.shape[:2]
    # one draw of piles for the stress and phi: both columns of one array
    joint = np.concatenate([f.psi_stress.reshape(n, -1), f.pile_phi[:, None]], axis=1)
    means = cal.bootstrap_means(joint, resamples, seed)
    stress, phi = means[:, :-1].reshape(resamples, cells, 3), means[:, -1]
    P, R, _ = an.invariants(stress[..., 0], stress[..., 1], stress[..., 2])
    with np.errstate(divide="ignore", invalid="ignore"):
        reps = np.where(P > 0, R / (P * np.sin(phi)[:, None]), np.nan)
    s = f.psi_stress.mean(axis=0)
    observed = an.invariants(s[:, 0], s[:, 1], s[:, 2], phi=f.phi)[3]
    return observed, reps


def window_mean_bootstrap(
    f: PileFields,
    err: np.ndarray | None = None,
    window: tuple[float, float] = (0.8, 1.0),
    resamples: int | None = None,
    seed: int = 0,
    quantity: str = "psi",
) -> tuple[float, float, int]:
    """The weighted mean of the report's ``quantity`` ('psi': Psi; 'Y': the stability
    ratio, :func:`y_replicates`) over the bulk cells lo < S <= hi of ``window`` (weights
    1/err^2, ``err`` aligned with ``psi_S``; default the fields' Psi errors; ones for a
    plain mean) and its pile-bootstrap error (the spread of the same mean over bootstrap
    ensembles, weights held), with the cell count."""
    lo, hi = window
    keep = (f.psi_S > lo) & (f.psi_S <= hi)
    if keep.sum() < 2:
        raise ValueError(f"{int(keep.sum())} Psi cells with {lo} < S <= {hi}")
    e = (f.psi_err if err is None else np.asarray(err, dtype=float))[keep]
    w = 1.0 / e**2
    if quantity == "psi":
        values, reps = f.psi_of_mean, psi_replicates(f, resamples, seed)
    elif quantity == "Y":
        values, reps = y_replicates(f, resamples, seed)
    else:
        raise ValueError(f"quantity must be 'psi' or 'Y', got {quantity!r}")
    reps = reps[:, keep]
    if not np.all(np.isfinite(reps)):
        raise ValueError(f"a cell with {lo} < S <= {hi} has no {quantity} in some ensembles")
    mean = float(np.sum(w * values[keep]) / w.sum())
    return mean, float(np.std(reps @ w / w.sum(), ddof=1)), int(keep.sum())
