"""The campaign's summary as the quantities read it: its points sorted into families, and
the summary adapters that several quantities share (the mean stress field, the Psi
analysis of a point, the mu_f study).

Everything here comes from ``DIR/summary.h5`` (:class:`taichipile.ensemble.Summary`).
The readers of one quantity live in its module (tan(phi) and the Pade fit in
:mod:`.quantities.angle`, W(L) in :mod:`.quantities.roughness`, the size laws of the
fluctuations in :mod:`.quantities.size_laws`, the dip, N_c and the floor cells in
:mod:`.quantities.dip`), the statistics themselves in :mod:`taichipile.analysis`.
Nothing is assumed about the campaign's grids: the points are sorted into families by
their parameters.

* **standard** points: the floor friction left at its default (mu_f = 2 mu) and every
  parameter other than mu and N at the campaign's most common values; keyed (mu, N).
* **mu_f study**: points that set ``mu_floor`` explicitly, with the other parameters of the
  standard family, grouped by (mu, N) together with the standard point of the same (mu, N)
  (whose mu_f is 2 mu).
* anything else (another floor stiffness, another solver, ...) is listed as *other* and
  not drawn.

Choices made where the figures need one size or one mu:

* the **mu sweep** (Pade fit) is at the N that has the most values of mu (the larger N on a
  tie);
* the **main N** (base pressure against mu) is the largest N with at least three values of
  mu (else the mu sweep's N);
* the **field** of a mu (Psi maps and lines, s_ij, the Psi fits, S_m) and its roughness come
  from the standard point of that mu with the largest N among those with at least
  min(4, its best count) piles (the most piles on a tie).

Measurements that cannot be made (too few points, a fit that fails) raise
:class:`Unavailable` with the reason; the figures and the report print it.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import analysis as an
from .. import paper
from ..ensemble.aggregate import PointSummary, Summary

#: a dip is "seen" when it is deeper than this many error bars: the verdict's threshold
DIP_THRESHOLD = an.VERDICT_THRESHOLD
#: the rows along the floor whose Psi maximum is read for S_m (0 = next to the floor)
S_M_ROWS = (0, 1, 2)
BOTTOM_ROWS = 1  # plaquette rows next to the floor kept out of the bulk's fits


class Unavailable(ValueError):
    """A measurement this summary cannot give (the message says why)."""


# --------------------------------------------------------------------------- points
@dataclass(frozen=True, eq=False)
class Point:
    """One parameter point of the summary and the keys the figures sort it by."""

    summary: PointSummary
    mu: float
    n: int
    mu_f: float  # effective floor friction
    explicit_mu_f: bool  # mu_floor given (not the default 2 mu)
    rest: str  # the other parameters (JSON), to tell families apart
    cache: dict = field(default_factory=dict, repr=False)  # fields and fits, computed once

    @property
    def n_piles(self) -> int:
        return self.summary.n_piles

    @property
    def name(self) -> str:
        return self.summary.name

    def label(self) -> str:
        f = f", \u03bc_f = {self.mu_f:g}" if self.explicit_mu_f else ""
        return f"\u03bc = {self.mu:g}, N = {self.n}{f}"


def _point(ps: PointSummary) -> Point:
    flat = ps.params.flat()
    rest = {k: v for k, v in flat.items() if k not in ("mu", "n", "mu_floor", "seed")}
    rest.pop("checkpoint_every", None)
    return Point(
        summary=ps,
        mu=float(flat["mu"]),
        n=int(flat["n"]),
        mu_f=float(ps.params.model.mu_f),
        explicit_mu_f=flat["mu_floor"] is not None,
        rest=json.dumps(rest, sort_keys=True),
    )


@dataclass(eq=False)
class Data:
    """A campaign summary sorted into the families the figures use."""

    root: Path
    summary: Summary
    label: str
    standard: dict[tuple[float, int], Point]
    muf: dict[tuple[float, int], dict[float, Point]]
    other: list[Point] = field(default_factory=list)
    cache: dict = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------ choices
    def mus(self) -> list[float]:
        return sorted({mu for mu, _ in self.standard})

    def sizes(self, mu: float) -> list[int]:
        return sorted(n for m, n in self.standard if m == mu)

    def largest(self, mu: float) -> Point:
        """The standard point of ``mu`` with the largest N among those with at least
        min(4, the most piles of any of its points) piles (a 2-pile side point does not
        stand for the mu), the most piles on a tie."""
        pts = [p for (m, _), p in self.standard.items() if m == mu]
        if not pts:
            raise Unavailable(f"no standard point at mu = {mu:g}")
        enough = min(4, max(p.n_piles for p in pts))
        return max((p for p in pts if p.n_piles >= enough), key=lambda p: (p.n, p.n_piles))

    def nearest_mu(self, target: float) -> float:
        """The standard mu nearest to ``target`` on a log scale."""
        mus = self.mus()
        if not mus:
            raise Unavailable("the summary has no standard points")
        return min(mus, key=lambda m: abs(math.log(m / target)) if m > 0 else math.inf)

    def three_mus(self, targets=(0.01, 0.1, 1.0)) -> list[float]:
        """The standard mu nearest to each target, without repeats, in order."""
        out: list[float] = []
        for t in targets:
            m = self.nearest_mu(t)
            if m not in out:
                out.append(m)
        return out

    def mus_at(self, n: int) -> list[float]:
        return sorted(m for m, k in self.standard if k == n)

    def sweep_n(self) -> int:
        """The N of the mu sweep: the most values of mu, the larger N on a tie."""
        ns = Counter(n for _, n in self.standard)
        if not ns:
            raise Unavailable("the summary has no standard points")
        return max(ns, key=lambda n: (ns[n], n))

    def main_n(self) -> int:
        """The N of the base pressure against mu: the largest with >= 3 values of mu."""
        ns = Counter(n for _, n in self.standard)
        good = [n for n, c in ns.items() if c >= 3]
        return max(good) if good else self.sweep_n()

    def n_piles(self) -> int:
        return sum(p.n_piles for p in self.all_points())

    def all_points(self) -> list[Point]:
        pts = list(self.standard.values()) + list(self.other)
        for group in self.muf.values():
            pts += [p for p in group.values() if p.explicit_mu_f]
        return pts


def load(root: str | Path, summary: str | Path | None = None, label: str | None = None) -> Data:
    """Read ``root/summary.h5`` (or ``summary``) and sort its points into families."""
    root = Path(root)
    path = Path(summary) if summary is not None else root / "summary.h5"
    if not path.exists():
        raise FileNotFoundError(f"{path}: no summary (run the aggregation first)")
    s = Summary(path)
    pts = [_point(ps) for ps in s.points if ps.n_piles > 0]
    if not pts:
        raise Unavailable(f"{path}: the summary holds no piles")
    rest = Counter(p.rest for p in pts).most_common(1)[0][0]
    standard: dict[tuple[float, int], Point] = {}
    muf: dict[tuple[float, int], dict[float, Point]] = {}
    other: list[Point] = []
    for p in pts:
        if p.rest != rest:
            other.append(p)
        elif p.explicit_mu_f:
            muf.setdefault((p.mu, p.n), {})[p.mu_f] = p
        else:
            standard[(p.mu, p.n)] = p
    for key, group in muf.items():
        if key in standard:
            std = standard[key]
            group.setdefault(std.mu_f, std)
    name = label or str(s.campaign.get("name") or root.name)
    return Data(root, s, name, standard, muf, other)


# --------------------------------------------------------------------------- values
@dataclass(frozen=True)
class Value:
    """A measured number with its standard error and where it comes from."""

    value: float
    err: float
    where: str
    piles: int = 0


def finite_positive(a) -> bool:
    """True for a non-empty array of finite positive numbers (usable error bars)."""
    a = np.asarray(a, dtype=float)
    return bool(len(a) and np.all(np.isfinite(a)) and np.all(a > 0))


def muf_group(data: Data) -> tuple[float, int, dict[float, Point]]:
    """The mu_f study with the most values of mu_f (the larger N on a tie)."""
    if not data.muf:
        raise Unavailable("the summary has no points with an explicit floor friction mu_floor")
    (mu, n), group = max(data.muf.items(), key=lambda kv: (len(kv[1]), kv[0][1]))
    return mu, n, dict(sorted(group.items()))


# --------------------------------------------------------------------------- stress fields
def _mirror(a: np.ndarray, odd: bool) -> np.ndarray:
    """(ny, nx+1) columns x >= 0 -> (ny, 2nx+1) columns -x..x, mirror image (odd or even)."""
    left = a[:, :0:-1]
    return np.concatenate([-left if odd else left, a], axis=1)


def stress_field(point: Point, folded: bool = False) -> an.StressField:
    """The point's mean stress as an ``an.StressField`` (the summary's delta-method errors
    in place of the jackknife; no per-pile samples, so ``.folded()`` is not available:
    ask for ``folded=True``, which mirrors the summary's folded half onto x < 0)."""
    key = ("stress_field", folded)
    if key not in point.cache:
        point.cache[key] = _stress_field(point, folded)
    return point.cache[key]


def _stress_field(point: Point, folded: bool) -> an.StressField:
    st = point.summary.stress(folded=folded)
    x = np.asarray(st["x"], dtype=float)
    y = np.asarray(st["y"], dtype=float)
    side = float(np.median(np.diff(y))) if len(y) > 1 else an.SIDE
    keys = ("sxx", "sxz", "szz", "asym", "coverage") + tuple(
        f"{k}_err" for k in ("sxx", "sxz", "szz", "P", "R", "psi", "Y")
    )
    arr = {k: np.asarray(st[k], dtype=float) for k in keys}
    if folded:
        odd = {"sxz", "asym"}
        arr = {k: _mirror(v, k in odd) for k, v in arr.items()}
        x = np.concatenate([-x[:0:-1], x])
    P, R, psi, Y = an.invariants(arr["sxx"], arr["sxz"], arr["szz"], st["phi"])
    nx = (len(x) - 1) // 2
    return an.StressField(
        grid=an.Grid(side, nx, len(y)),
        x=x,
        y=y,
        z=float(st["apex_height"]) - y,
        apex_height=float(st["apex_height"]),
        phi=float(st["phi"]),
        tan_phi=float(st["tan_phi"]),
        density=float(st["density"]),
        g=float(st["g"]),
        n_piles=int(st["n_piles"]),
        sxx=arr["sxx"],
        sxz=arr["sxz"],
        szz=arr["szz"],
        asym=arr["asym"],
        P=P,
        R=R,
        psi=psi,
        Y=Y,
        sxx_err=arr["sxx_err"],
        sxz_err=arr["sxz_err"],
        szz_err=arr["szz_err"],
        P_err=arr["P_err"],
        R_err=arr["R_err"],
        psi_err=arr["psi_err"],
        Y_err=arr["Y_err"],
        coverage=arr["coverage"],
        samples=np.zeros((0, len(y), len(x), 4)),
        folded_=folded,
    )


MAX_CURVES = 6


def curve_heights(field: an.StressField, max_curves: int = MAX_CURVES) -> np.ndarray:
    """Up to ``max_curves`` rows evenly spread over z >= 2 plaquettes, deepest first."""
    z = np.sort(field.z[field.z >= 2 * field.grid.side])[::-1]  # deepest first
    if len(z) <= max_curves:
        return z
    pick = np.unique(np.round(np.linspace(0, len(z) - 1, max_curves)).astype(int))
    return z[pick]


def paper_rows(field: an.StressField, mu: float) -> np.ndarray | None:
    """The field's rows nearest the depths the paper plots at ``mu`` (its captions,
    ``paper.STRESS_ROW_Z``), deepest first, where the pile is the paper's height: its apex
    within two plaquettes of the paper's deepest row plus half a plaquette (the floor
    row's centre, :func:`taichipile.analysis.height_from_row`). None otherwise (another mu,
    another size)."""
    z_paper = paper.STRESS_ROW_Z.get(float(mu))
    if z_paper is None:
        return None
    side = field.grid.side
    if abs(field.apex_height - (max(z_paper) + side / 2)) > 2 * side:
        return None
    nearest = [float(field.z[np.argmin(np.abs(field.z - z))]) for z in z_paper]
    return np.array(sorted(set(nearest), reverse=True))


def plotted_rows(point: Point, field: an.StressField) -> tuple[np.ndarray, str]:
    """(rows, how they were chosen) for the Psi and s_ij curves: the paper's rows where
    the pile is the paper's height (:func:`paper_rows`), else :func:`curve_heights`."""
    rows = paper_rows(field, point.mu)
    if rows is not None:
        return rows, "the rows nearest the paper's (its captions' z)"
    return curve_heights(field), "rows spread evenly in z"


@dataclass(frozen=True, eq=False)
class PsiAnalysis:
    """What the Psi(S, z) of one point gives (each entry None with ``why`` when unavailable)."""

    point: Point
    phi: float
    tanh: an.TanhFit | None
    series: an.SeriesFit | None
    s_m: dict[int, an.PsiMaximum]
    collapse: an.Collapse | None
    surface: Value | None  # mean folded Psi over 0.8 < S <= 1 (bulk rows, z >= 2 plaquettes)
    points: tuple[np.ndarray, np.ndarray, np.ndarray]  # bulk folded (S, Psi, err), S > 0
    why: dict[str, str]
    bottom: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # the floor row's


#: the S range of the folded Psi(S) points the fits read (S = 0, the axis, left out)
PSI_S_RANGE = (1e-12, 1.0)


def bulk_psi_points(folded: an.StressField):
    """The bulk Psi(S) points every Psi fit reads, (S, Psi, err, row, column): the folded
    field's rows z >= 2 plaquettes without the ``BOTTOM_ROWS`` next to the floor, at
    0 < S <= 1, only those with an error bar when at least 4 have one (a weighted fit);
    ``row``, ``column`` index each point's plaquette in the field (the per-pile fields of
    :mod:`.perpile` are read on the same cells)."""
    curves = an.psi_curves(folded).bulk(BOTTOM_ROWS)
    S, v, e = curves.points(*PSI_S_RANGE)
    rows, cols = curves.cells(*PSI_S_RANGE)
    good = np.isfinite(e) & (e > 0)
    if good.sum() >= 4:
        return S[good], v[good], e[good], rows[good], cols[good]
    return S, v, e, rows, cols


def psi_analysis(point: Point, s_max_series: float = 0.6) -> PsiAnalysis:
    """Fits and readings of the point's Psi(S, z) (computed once per point)."""
    key = ("psi_analysis", s_max_series)
    if key not in point.cache:
        point.cache[key] = _psi_analysis(point, s_max_series)
    return point.cache[key]


def _psi_analysis(point: Point, s_max_series: float) -> PsiAnalysis:
    folded = stress_field(point, folded=True)
    why: dict[str, str] = {}
    tanh = series = coll = surface = None
    # the bulk without the floor row (the bottom function, read on its own below)
    bottom = an.psi_curves(folded).bottom(BOTTOM_ROWS).points(*PSI_S_RANGE)
    S, v, e, _, _ = bulk_psi_points(folded)
    try:
        tanh = an.fit_psi_tanh((S, v, e), phi=folded.phi)
    except (ValueError, RuntimeError) as ex:
        why["tanh"] = str(ex)
    try:
        series = an.fit_psi_series((S, v, e), s_max=s_max_series)
    except (ValueError, np.linalg.LinAlgError) as ex:
        why["series"] = str(ex)
    s_m = {}
    for row in S_M_ROWS:
        try:
            s_m[row] = an.psi_maximum(folded, row=row)
        except ValueError as ex:
            why[f"S_m row {row}"] = str(ex)
    try:
        coll = an.collapse(an.psi_curves(stress_field(point)))
    except ValueError as ex:
        why["collapse"] = str(ex)
    near = (S > 0.8) & (S <= 1.0)
    if near.sum() >= 2:
        vn, en = v[near], e[near]
        if finite_positive(en):
            w = 1 / en**2
            mean = float(np.sum(w * vn) / w.sum())
            # a mean over plaquettes, not a law: its error allows for their scatter
            chi2 = float(np.sum(w * (vn - mean) ** 2) / (len(vn) - 1))
            err = float(math.sqrt(max(chi2, 1.0) / w.sum()))
        else:
            mean, err = float(vn.mean()), float(vn.std(ddof=1) / math.sqrt(len(vn)))
        surface = Value(mean, err, point.label(), point.n_piles)
    else:
        why["surface"] = f"{int(near.sum())} plaquettes with 0.8 < S <= 1"
    return PsiAnalysis(point, folded.phi, tanh, series, s_m, coll, surface, (S, v, e), why, bottom)


def describe_points(data: Data) -> list[dict[str, Any]]:
    """One row per point: its family, parameters, piles, tan(phi), dip."""
    rows = []
    for fam, pts in (
        ("standard", list(data.standard.values())),
        ("mu_f", [p for g in data.muf.values() for p in g.values() if p.explicit_mu_f]),
        ("other", data.other),
    ):
        for p in sorted(pts, key=lambda p: (p.mu, p.n, p.mu_f)):
            s = p.summary
            rows.append(
                {
                    "family": fam,
                    "point": p.name,
                    "mu": p.mu,
                    "n": p.n,
                    "mu_f": p.mu_f,
                    "piles": p.n_piles,
                    "tan_phi": float(s.mean("tan_phi")),
                    "tan_phi_err": float(s.sem("tan_phi")),
                }
            )
    return rows


def campaign_text(root: str | Path) -> str:
    """The campaign as the command named it: a relative path as given (relative to the
    working directory where it lies inside it), else its directory's name, never an
    absolute path of the machine that grew it."""
    root = Path(root)
    if not root.is_absolute():
        return str(root)
    try:
        return str(root.relative_to(Path.cwd()))
    except ValueError:
        return root.name
