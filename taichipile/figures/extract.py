"""Numbers and curves for the figures and the report, read from a campaign summary.

Everything here comes from ``DIR/summary.h5`` (:class:`taichipile.ensemble.Summary`) and,
for the single-pile pictures, from the recordings it lists. Nothing is assumed about the
campaign's grids: the points are sorted into families by their parameters.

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
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from .. import analysis as an
from .. import paper
from .. import theory as th
from ..analysis._util import weighted_linear_fit
from ..analysis.basepressure import DIP_WINDOW, critical_size_of
from ..analysis.roughness import ALPHA_MIN_N
from ..ensemble.aggregate import PointSummary, Summary

#: growth states with fewer grains are left out of the roughness fits (too few surface
#: points for a meaningful width)
ROUGHNESS_MIN_N = ALPHA_MIN_N  # one rule for the pooled fit and the per-pile exponents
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


def _finite_pos(a) -> bool:
    a = np.asarray(a, dtype=float)
    return bool(len(a) and np.all(np.isfinite(a)) and np.all(a > 0))


# --------------------------------------------------------------------------- angle of repose
@dataclass(frozen=True, eq=False)
class TanTable:
    """tan(phi) and phi per point: arrays over the points, sorted by ``key``."""

    key: np.ndarray
    mu: np.ndarray
    n: np.ndarray
    tan: np.ndarray
    tan_err: np.ndarray
    phi: np.ndarray
    phi_err: np.ndarray
    count: np.ndarray


def _tan_table(points: list[Point], by: str) -> TanTable:
    rows = []
    for p in points:
        s = p.summary
        rows.append(
            (
                p.mu if by == "mu" else p.n,
                p.mu,
                p.n,
                float(s.mean("tan_phi")),
                float(s.sem("tan_phi")),
                float(s.mean("phi")),
                float(s.sem("phi")),
                p.n_piles,
            )
        )
    rows.sort()
    a = np.array(rows, dtype=float).reshape(-1, 8)
    return TanTable(*(a[:, k] for k in range(7)), a[:, 7].astype(int))


def tan_vs_mu(data: Data, n: int) -> TanTable:
    return _tan_table([p for (m, k), p in data.standard.items() if k == n], "mu")


def tan_vs_n(data: Data, mu: float) -> TanTable:
    return _tan_table([p for (m, k), p in data.standard.items() if m == mu], "n")


@dataclass(frozen=True, eq=False)
class PadeResult:
    """The Pade fit at the mu sweep's N, with its errors as fitted (never scaled by
    sqrt(chi2/dof)): ``quality`` says whether the law describes the points at all."""

    fit: th.PadeFit
    n: int
    table: TanTable
    weighted: bool
    left_out: tuple[float, ...] = ()  # mu of points without an error bar, not fitted

    @property
    def quality(self) -> an.FitQuality:
        dof = len(self.table.mu) - 2 if self.weighted else 0
        return an.fit_quality(self.fit.chi2_dof, dof)


def pade(data: Data, n: int | None = None) -> PadeResult:
    """Eq. (pade) fitted to tan(phi) against mu at ``n`` (default: the mu sweep's N)
    (th.fit_pade): weighted by the errors over piles, over the points that have one when
    three or more do (the others are ``left_out``), else unweighted over every point."""
    n = data.sweep_n() if n is None else int(n)
    t = tan_vs_mu(data, n)
    if len(t.mu) < 3:
        raise Unavailable(f"a Pade fit needs >= 3 values of mu at one N; N = {n} has {len(t.mu)}")
    has_err = np.isfinite(t.tan_err) & (t.tan_err > 0)
    left_out: tuple[float, ...] = ()
    if has_err.sum() >= 3 and not has_err.all():
        left_out = tuple(float(m) for m in t.mu[~has_err])
        t = TanTable(*(getattr(t, f.name)[has_err] for f in fields(TanTable)))
    w = _finite_pos(t.tan_err)
    try:
        fit = th.fit_pade(t.mu, t.tan, t.tan_err if w else None)
    except (RuntimeError, ValueError) as e:
        raise Unavailable(f"the Pade fit failed: {e}") from None
    if not (np.isfinite(fit.C1) and np.isfinite(fit.C2) and fit.C2 > 0):
        raise Unavailable(f"the Pade fit gave no saturation (C1 = {fit.C1:.3g}, C2 = {fit.C2:.3g})")
    return PadeResult(fit, n, t, w, left_out)


@dataclass(frozen=True, eq=False)
class SizeExponents:
    """tan(phi) ~ A_mu N^-x: ``per_mu`` {mu: (x, err, sizes)} for mu with >= 3 sizes, and
    the joint fit with one x for every mu with >= 2 sizes (its own amplitude per mu; its
    error as fitted, ``quality`` its chi^2 test)."""

    per_mu: dict[float, tuple[float, float, int]]
    x: float
    err: float
    chi2_dof: float
    mus: tuple[float, ...]
    amplitude: dict[float, float]
    weighted: bool
    dof: int = 0

    @property
    def quality(self) -> an.FitQuality:
        return an.fit_quality(self.chi2_dof, self.dof if self.weighted else 0)


def size_exponents(data: Data) -> SizeExponents:
    per_mu: dict[float, tuple[float, float, int]] = {}
    tables = {mu: tan_vs_n(data, mu) for mu in data.mus()}
    tables = {mu: t for mu, t in tables.items() if len(t.n) >= 2}
    if not tables:
        raise Unavailable("no mu has tan(phi) at two sizes N or more")
    for mu, t in tables.items():
        if len(t.n) >= 3:
            w = _finite_pos(t.tan_err)
            x, e, _ = an.fit_size_exponent(t.n, t.tan, t.tan_err if w else None)
            per_mu[mu] = (x, e, len(t.n))
    mus = tuple(sorted(tables))
    rows, y, err = [], [], []
    for k, mu in enumerate(mus):
        t = tables[mu]
        for n, tan, te in zip(t.n, t.tan, t.tan_err):
            r = np.zeros(len(mus) + 1)
            r[k] = 1.0
            r[-1] = -math.log(n)
            rows.append(r)
            y.append(math.log(tan))
            err.append(te / tan)
    basis = np.array(rows)
    if len(y) < len(mus) + 2:
        raise Unavailable(
            f"a joint size exponent needs more sizes than mu values + 1 ({len(y)} points, "
            f"{len(mus)} mu)"
        )
    w = _finite_pos(err)
    c, cov, chi2 = weighted_linear_fit(basis, np.array(y), np.array(err) if w else None)
    return SizeExponents(
        per_mu=per_mu,
        x=float(c[-1]),
        err=float(math.sqrt(cov[-1, -1])),
        chi2_dof=float(chi2),
        mus=mus,
        amplitude={mu: float(math.exp(c[k])) for k, mu in enumerate(mus)},
        weighted=w,
        dof=len(y) - len(mus) - 1,
    )


def phi_at(data: Data, mu: float) -> Value:
    p = data.largest(mu)
    s = p.summary
    return Value(float(s.mean("phi")), float(s.sem("phi")), p.label(), p.n_piles)


# --------------------------------------------------------------------------- roughness
@dataclass(frozen=True, eq=False)
class RoughnessFit:
    """W(L) of one point over its growth states and W = A L^alpha fitted on log-log axes.

    ``err`` is the fit's error as fitted; ``quality`` its chi^2 test. The states of one
    pile are correlated (each grows from the last), so the error understates the scatter
    of alpha over piles; compare alphas of different mu with that in mind."""

    point: Point
    n: np.ndarray
    L: np.ndarray
    W: np.ndarray
    W_err: np.ndarray
    alpha: float
    err: float
    amplitude: float
    chi2_dof: float
    min_n: int
    alpha_piles: float = float("nan")  # mean over piles of each pile's own alpha
    alpha_piles_err: float = float("nan")  # its standard error over piles
    n_alpha_piles: int = 0

    @property
    def quality(self) -> an.FitQuality:
        return an.fit_quality(self.chi2_dof, len(self.L) - 2)


def roughness_fit(point: Point, min_n: int = ROUGHNESS_MIN_N) -> RoughnessFit:
    r = point.summary.roughness()
    ok = np.isfinite(r["W"]) & np.isfinite(r["L"]) & (r["W"] > 0) & (r["n"] >= min_n)
    if ok.sum() < 3:
        raise Unavailable(
            f"{point.label()}: {int(ok.sum())} growth states with N >= {min_n}, need 3 for alpha"
        )
    n, L, W, We = r["n"][ok], r["L"][ok], r["W"][ok], r["W_err"][ok]
    lerr = We / W if _finite_pos(We) and np.all(r["count"][ok] >= 2) else None
    basis = np.column_stack([np.ones(len(L)), np.log(L)])
    c, cov, chi2 = weighted_linear_fit(basis, np.log(W), lerr)
    err = float(math.sqrt(cov[1, 1]))
    s = point.summary
    try:
        per = (float(s.mean("roughness_alpha")), float(s.sem("roughness_alpha")))
        k = int(s.count("roughness_alpha"))
    except KeyError:  # a summary made before the per-pile exponent was measured
        per, k = (float("nan"), float("nan")), 0
    return RoughnessFit(
        point, n, L, W, We, float(c[1]), err, float(math.exp(c[0])), float(chi2), min_n,
        per[0], per[1] if k >= 2 else float("nan"), k,
    )  # fmt: skip


def roughness_by_mu(data: Data) -> dict[float, RoughnessFit]:
    out = {}
    for mu in data.mus():
        try:
            out[mu] = roughness_fit(data.largest(mu))
        except Unavailable:
            continue
    if not out:
        raise Unavailable("no mu has enough growth states for a roughness exponent")
    return out


# --------------------------------------------------------------------------- fluctuations
def fluctuation_laws(data: Data, mu: float) -> dict[str, an.SizeLaw]:
    """delta phi(N), the spread of phi over the piles of each size, against eq. (finW)
    (delta phi ~ (L/lambda)^(alpha - 1) ~ N^((alpha - 1)/2), -1/4 for alpha = 1/2), and
    R(N) = W / z_max at the final state against eq. (R) (the same exponent); sizes on
    disjoint seeds (figures.scales), so the points are independent."""
    ns, dphi, dphi_err, R, R_err = [], [], [], [], []
    for n in data.sizes(mu):
        s = data.standard[(mu, n)].summary
        k = int(s.count("phi"))
        if k < 3:
            continue
        sd = float(np.sqrt(s.var("phi")))
        ns.append(n)
        dphi.append(sd)
        dphi_err.append(an.spread_err(sd, k))
        r = s.roughness()
        last = int(np.argmax(r["n"]))
        z = float(s.mean("apex_height"))
        R.append(float(r["W"][last]) / z if r["n"][last] == n else float("nan"))
        R_err.append(float(r["W_err"][last]) / z if r["n"][last] == n else float("nan"))
    out = {}
    for name, y, e in (("delta_phi", dphi, dphi_err), ("R", R, R_err)):
        try:
            out[name] = an.size_law(ns, y, e, predicted=-0.25)
        except ValueError:
            continue
    if not out:
        raise Unavailable(f"mu = {mu:g}: fewer than 3 sizes with 3 piles or more")
    return out


# --------------------------------------------------------------------------- base pressure
def dip(point: Point, method: str = "footprint") -> an.Dip:
    """The ensemble dip, exactly as ``an.BasePressure.dip``: the mean over piles of each
    pile's window dip (0.05-0.25 x_max minus the centre) and its standard error over piles.
    ``method``: the pressure of ``an.base_pressure`` ('cell_sum' for the comparison,
    'small' for the size-matched profile of the small floor grains)."""
    key = ("dip", method)
    if key in point.cache:
        return point.cache[key]
    point.cache[key] = out = _dip(point, method)
    return out


def _dip(point: Point, method: str) -> an.Dip:
    try:
        bp = point.summary.base_pressure(folded=True, method=method)
    except KeyError:
        raise Unavailable(f"the summary of {point.label()} has no {method} profile") from None
    name = {"footprint": "dip_window", "cell_sum": "dip_window_cellsum"}.get(
        method, f"dip_window_{method}"
    )
    s = point.summary
    try:
        depth, err, count = float(s.mean(name)), float(s.sem(name)), int(s.count(name))
    except KeyError:
        raise Unavailable(f"the summary of {point.label()} has no {name}") from None
    if count < 2:
        err = float("nan")
    centre = float(bp["p"][0])
    x_mid = 0.5 * sum(DIP_WINDOW) * float(s.mean("x_max"))
    return an.Dip(
        depth, err, depth / err if err > 0 else float("nan"), centre, centre + depth, x_mid
    )


CriticalSize = an.CriticalSize  # one class: taichipile.analysis.basepressure


def critical_sizes(
    data: Data, threshold: float = DIP_THRESHOLD, method: str = "footprint"
) -> dict[float, an.CriticalSize]:
    """N_c per mu from the dips of ``method`` (see :func:`dip`), by the analysis' rule
    (:func:`taichipile.analysis.basepressure.critical_size_of`)."""
    out = {}
    for mu in data.mus():
        ns = data.sizes(mu)
        dips = [dip(data.standard[(mu, n)], method) for n in ns]
        out[mu] = critical_size_of(mu, ns, dips, threshold)
    return out


def _index(data: Data):
    from ..ensemble.index import Index

    if "index" not in data.cache:
        try:
            data.cache["index"] = Index.load(data.root)
        except Exception:  # noqa: BLE001 - no index: the standard layout, no timings
            data.cache["index"] = None
    return data.cache["index"]


def growth_time(data: Data) -> dict[str, float] | None:
    """From the campaign index: piles done, their summed growth seconds (all attempts)
    and the span from the first start to the last finish [s]; None without an index."""
    idx = _index(data)
    if idx is None:
        return None
    done = [t for t in idx.tasks.values() if t.status == "done"]
    if not done:
        return None
    starts = [t.started for t in done if t.started]
    ends = [t.finished for t in done if t.finished]
    return {
        "piles": float(len(done)),
        "pile_seconds": float(sum(t.seconds_total or 0.0 for t in done)),
        "span": float(max(ends) - min(starts)) if starts and ends else float("nan"),
    }


@dataclass(frozen=True, eq=False)
class FloorCells:
    """How the floor grains fill the base cells of a point, and the dip the cell-sum
    pressure reads from it (a diagnostic, from the summary).

    ``x`` cell centres (k >= 0, folded), ``counts`` the mean number of floor grains of the
    pile proper per cell (mean of the two mirror cells); ``cell_sum``: the dip of the
    cell-sum profile; ``centre_small``: the mean fraction of the centre cell's floor
    grains that are small ones; ``size_bias`` and ``size_bias_err``: the mean and
    standard error of ``an.floor_size_bias`` over the piles."""

    point: Point
    x: np.ndarray
    counts: np.ndarray
    cell_sum: an.Dip
    centre_small: float
    size_bias: float = math.nan
    size_bias_err: float = math.nan


def floor_cells(point: Point) -> FloorCells:
    s = point.summary
    try:
        counts = s.mean("floor_counts_folded")
        small = float(s.mean("centre_small"))
    except KeyError:
        raise Unavailable(f"the summary of {point.label()} has no floor-cell counts") from None
    try:
        bias, bias_err = float(s.mean("floor_size_bias")), float(s.sem("floor_size_bias"))
    except KeyError:
        bias = bias_err = math.nan
    return FloorCells(
        point, s.grid("base_x_folded"), counts, dip(point, "cell_sum"), small, bias, bias_err
    )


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
    all_rows = an.psi_curves(folded)
    curves = all_rows.bulk(BOTTOM_ROWS)
    bottom = all_rows.bottom(BOTTOM_ROWS).points(s_min=1e-12, s_max=1.0)
    S, v, e = curves.points(s_min=1e-12, s_max=1.0)
    good = np.isfinite(e) & (e > 0)
    if good.sum() >= 4:  # fit the plaquettes with an error bar (weighted)
        S, v, e = S[good], v[good], e[good]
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
        if _finite_pos(en):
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


def area_per_grain(point: Point) -> float:
    """The pile's triangle area per grain [lambda^2]: M / (density N) with M = N <m>."""
    s = point.summary
    m = point.summary.params.model
    mass_per_grain = 0.5 * (m.mass_small + m.mass_large)
    return float(mass_per_grain / s.mean("density"))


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
