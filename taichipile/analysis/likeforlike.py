"""tan(phi) like for like with the paper (issue 22 section 2): the matrix of readings.

A *reading* is a choice the paper leaves open: the relaxation (``fire``, ``cg``), the
floor (``gripping``, ``fixed``) and the size order (``alternate``, ``alternate-large``).
A floor friction mu_f other than the paper's 2 mu is a different model, not a reading:
it makes its own *point* (:func:`points` takes one model at a time). For every (mu, N)
this module gathers each reading's
tan(phi) under two angle definitions (the triangle fit and the flank fit of
:mod:`taichipile.analysis.repose`), compares every reading with the paper's law carried
to that N (:func:`taichipile.paper.tan_phi`, its printed precision as its error), takes
the spread over readings as the systematic error (:mod:`.systematics`), and fits the
size exponent per reading (:func:`taichipile.analysis.size_law`).

It works on one row per pile (:func:`pile_row`, plain numbers) or on rows that are
already means (``PointRow``: what an earlier report printed), never on files.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .. import paper
from ..pile import Pile
from ..theory.lengths import PadeFit, fit_pade
from .fits import FitQuality, fit_quality
from .repose import fit_flanks, fit_triangle
from .roughness import GrowthExponent, SizeLaw, growth_exponent, size_law
from .smoothdip import PileDip, pile_dip
from .systematics import (
    LawComparison,
    Reading,
    Systematic,
    compare_readings,
    judged,
    systematic,
)
from .verdict import Verdict, verdict

#: the angle definitions, by the column that holds them
DEFINITIONS = {"tan_triangle": "triangle fit", "tan_flank": "flank fit (0.2-0.8 H)"}
DEFAULT_READING = ("fire", "gripping")
DEFAULT_SIZE_ORDER = "alternate"  # the paper's: small first, then alternating


#: the folded layout-free profile of every pile is kept on this grid of x / x_max
PROFILE_U = np.linspace(0.0, 1.0, 101)


def pile_row(pile: Pile, dip: PileDip | None = None) -> dict[str, float | int | str]:
    """One pile's row: its reading, point (``mu_floor`` None for the paper's 2 mu), seed,
    both angles, its layout-free dip (``dip_smooth``, :mod:`.smoothdip`) and its cost."""
    m, g = pile.params.model, pile.params.growth
    tri = fit_triangle(pile.x, pile.radius)
    try:
        flank = fit_flanks(pile.x, pile.radius).tan
    except ValueError:  # a pile too flat for a band of 0.2-0.8 H on each flank
        flank = math.nan
    dip = pile_dip(pile) if dip is None else dip
    seconds = np.asarray(pile.log["seconds"], dtype=float)
    return {
        "solver": relaxation(pile),
        "floor": m.floor,
        "size_order": g.size_order,
        "mu": float(m.mu),
        "mu_floor": model_mu_floor(m.mu, m.mu_floor),
        "n": int(pile.n),
        "seed": int(g.seed),
        "tan_triangle": float(tri.tan),
        "tan_flank": float(flank),
        "apex_height": float(tri.apex_height),
        "dip_smooth": float(dip.depth),
        "seconds": float(np.nansum(seconds)),
    }


def pile_profile(dip: PileDip) -> np.ndarray:
    """A pile's folded layout-free profile read at PROFILE_U x x_max."""
    return np.interp(PROFILE_U * dip.x_max, dip.x, dip.p)


@dataclass(frozen=True)
class PointRow:
    """A reading's mean at one point as printed elsewhere (no per-pile values)."""

    solver: str
    floor: str
    mu: float
    n: int
    definition: str
    mean: float
    err: float
    count: int
    source: str


RELAXATION_NAMES = {
    "fire": "FIRE",
    "cg": "CG",
    "cg-continued": "CG-continued",
    "cg-regula": "CG, regula falsi line search",
    "cg-jacobi": "CG-Jacobi",
    "cg-continued-jacobi": "CG-continued-Jacobi",
}

#: protocols grown only to check that another gives the same piles (issue 23's protocol
#: check): they are not readings of the paper, so no table of readings holds them
PROTOCOL_CHECKS: dict[str, str] = {"cg-regula": "cg"}


def model_mu_floor(mu: float, mu_floor: float | str | None) -> float | None:
    """The floor friction as a point's key: None for the paper's mu_f = 2 mu (given or
    not), else mu_f. Rows read from a CSV give '' (or no column) for None.

    >>> model_mu_floor(1.0, None), model_mu_floor(1.0, 2.0), model_mu_floor(1.0, "4.0")
    (None, None, 4.0)
    """
    if mu_floor is None or mu_floor == "":
        return None
    mf = float(mu_floor)
    if math.isnan(mf) or mf == 2.0 * float(mu):
        return None
    return mf


def row_mu_floor(r: Mapping) -> float | None:
    """A row's mu_f key (None: the paper's 2 mu; rows without the column are 2 mu)."""
    return model_mu_floor(r["mu"], r.get("mu_floor"))


def row_size_order(r: Mapping) -> str:
    """A row's size order (rows without the column: the paper's alternate order)."""
    return r.get("size_order") or DEFAULT_SIZE_ORDER


def reading_key(solver: str, floor: str, size_order: str = DEFAULT_SIZE_ORDER) -> tuple:
    """A reading's key: (solver, floor), with the size order third only where it is not
    the paper's, so every key of the paper's order is what it was before size order was
    a reading.

    >>> reading_key("fire", "gripping"), reading_key("fire", "gripping", "alternate-large")
    (('fire', 'gripping'), ('fire', 'gripping', 'alternate-large'))
    """
    if size_order == DEFAULT_SIZE_ORDER:
        return (solver, floor)
    return (solver, floor, size_order)


def row_reading(r: Mapping) -> tuple:
    return reading_key(r["solver"], r["floor"], row_size_order(r))


def relaxation(pile: Pile) -> str:
    """'fire', 'cg' (steepest descent after every slip: the CG of every recording, with
    the Wolfe commit of issue 23), 'cg-continued' (the conjugate direction kept across
    slips, issue 23) or 'cg-regula' (that CG with the line search of every recording
    before issue 23: regula falsi and a commit evaluation); either CG with '-jacobi'
    when Jacobi-preconditioned."""
    return relaxation_of(pile.params)


def relaxation_of(params) -> str:
    """:func:`relaxation` from a pile's parameters (a campaign's planned piles too)."""
    r = params.relax
    if r.solver != "cg":
        return r.solver
    if r.cg_slip_restart == "never":
        name = "cg-continued"
    else:
        name = "cg-regula" if r.cg_line_search == "regula" else "cg"
    return name + ("-jacobi" if r.cg_precondition == "jacobi" else "")


def readings_only(rows: Iterable[Mapping]) -> list[Mapping]:
    """The rows of readings of the paper: the protocol checks' rows left out."""
    return [r for r in rows if r["solver"] not in PROTOCOL_CHECKS]


@dataclass(frozen=True)
class ProtocolCheck:
    """One statistic of a checked protocol against the protocol it should reproduce, at
    one (mu, N), floor: Welch's test of the means, Levene's of the spreads."""

    mu: float
    n: int
    floor: str
    statistic: str
    check: str
    reference: str
    check_values: tuple[float, ...]
    reference_values: tuple[float, ...]
    p_mean: float
    p_spread: float

    @property
    def same(self) -> bool:
        """Neither test rejects at p < 0.01 (several statistics are tested at once)."""
        return self.p_mean >= 0.01 and self.p_spread >= 0.01


def protocol_checks(
    rows: Iterable[Mapping], statistics: Sequence[str] = ("tan_triangle", "tan_flank", "dip_smooth")
) -> list[ProtocolCheck]:
    """Every checked protocol (``PROTOCOL_CHECKS``) against its reference, wherever
    both have two or more piles at the same (mu, N, floor)."""
    from scipy import stats

    groups: dict[tuple, dict[str, list[float]]] = {}
    for r in rows:
        if row_mu_floor(r) is not None or row_size_order(r) != DEFAULT_SIZE_ORDER:
            continue  # the checks were grown in the paper's model and size order only
        key = (r["solver"], r["floor"], float(r["mu"]), int(r["n"]))
        for s in statistics:
            v = float(r[s])
            if math.isfinite(v):
                groups.setdefault(key, {}).setdefault(s, []).append(v)
    out = []
    for (solver, floor, mu, n), by in sorted(groups.items()):
        ref = PROTOCOL_CHECKS.get(solver)
        other = groups.get((ref, floor, mu, n))
        if ref is None or other is None:
            continue
        for s in statistics:
            a, b = by.get(s, []), other.get(s, [])
            if len(a) < 2 or len(b) < 2:
                continue
            p_mean = float(stats.ttest_ind(a, b, equal_var=False).pvalue)
            p_spread = float(stats.levene(a, b).pvalue)
            out.append(
                ProtocolCheck(mu, n, floor, s, solver, ref, tuple(a), tuple(b), p_mean, p_spread)
            )
    return out


SIZE_ORDER_NAMES = {"alternate-large": "large first"}


def reading_name(solver: str, floor: str, size_order: str = DEFAULT_SIZE_ORDER) -> str:
    """'FIRE, gripping floor'; a size order other than the paper's is named after it
    ('FIRE, gripping floor, large first')."""
    name = f"{RELAXATION_NAMES.get(solver, solver.upper())}, {floor} floor"
    if size_order != DEFAULT_SIZE_ORDER:
        name += f", {SIZE_ORDER_NAMES.get(size_order, size_order + ' size order')}"
    return name


def model_name(mu: float, mu_floor: float | None) -> str:
    """'μ = 1' for the paper's mu_f = 2 mu, 'μ = 1, μ_f = 4' otherwise."""
    base = f"\u03bc = {mu:g}"
    return base if mu_floor is None else f"{base}, \u03bc_f = {mu_floor:g}"


def points(
    rows: Iterable[Mapping],
    quoted: Sequence[PointRow] = (),
    definition: str = "tan_triangle",
    mu_floor: float | None = None,
) -> dict[tuple[float, int], dict[tuple, Reading]]:
    """Each (mu, N)'s readings (:func:`reading_key`) of ``definition``: mean and standard
    error over piles, for the piles of one model: floor friction ``mu_floor`` (None: the
    paper's 2 mu; the rows of other models are left out).

    ``quoted`` adds means printed elsewhere, for readings the rows do not hold (rows
    win: a reading measured here replaces a quoted one; quoted means are of the paper's
    model). Duplicate seeds of one reading at one point are an error: they would count
    one pile twice.
    """
    groups: dict[tuple[float, int], dict[tuple, list[float]]] = {}
    seen: set[tuple] = set()
    for r in rows:
        if row_mu_floor(r) != mu_floor:
            continue
        ident = (*row_reading(r), float(r["mu"]), int(r["n"]), int(r["seed"]))
        if ident in seen:
            raise ValueError(f"pile {ident} appears twice in the rows")
        seen.add(ident)
        v = float(r[definition])
        if math.isfinite(v):
            pt = groups.setdefault((float(r["mu"]), int(r["n"])), {})
            pt.setdefault(row_reading(r), []).append(v)
    out: dict[tuple[float, int], dict[tuple[str, str], Reading]] = {}
    for (mu, n), by in groups.items():
        out[(mu, n)] = {}
        for k, vals in by.items():
            a = np.array(vals)
            err = float(a.std(ddof=1) / math.sqrt(len(a))) if len(a) >= 2 else math.nan
            out[(mu, n)][k] = Reading(reading_name(*k), float(a.mean()), err, len(a))
    for q in quoted:
        if q.definition != definition or mu_floor is not None:
            continue
        pt = out.setdefault((float(q.mu), int(q.n)), {})
        pt.setdefault(
            reading_key(q.solver, q.floor),
            Reading(reading_name(q.solver, q.floor), q.mean, q.err, q.count),
        )
    return dict(sorted(out.items()))


@dataclass(frozen=True)
class MatrixRow:
    """One (mu, N): the law carried to N, every reading against it, the systematic."""

    mu: float
    n: int
    law: float
    law_err: float
    comparison: LawComparison
    systematic: Systematic | None

    @property
    def verdict(self) -> Verdict | None:
        """The default reading against the law, its systematic over the other readings."""
        if self.systematic is None:
            return None
        return judged(self.systematic, self.law, self.law_err)


def matrix(
    pts: Mapping[tuple[float, int], Mapping[tuple[str, str], Reading]],
    default: tuple[str, str] = DEFAULT_READING,
) -> list[MatrixRow]:
    """Every point's readings against the paper's law at the same mu and N."""
    out = []
    for (mu, n), by in pts.items():
        law, law_err = paper.tan_phi(mu, n), paper.tan_phi_precision(mu, n)
        readings = [by[k] for k in sorted(by)]
        comp = compare_readings([r for r in readings if math.isfinite(r.err)], law, law_err)
        sysx = None
        if default in by:  # a reading of one pile has no error bar: no systematic from it
            others = [by[k] for k in sorted(by) if k != default and math.isfinite(by[k].err)]
            sysx = systematic(by[default], others)
        out.append(MatrixRow(mu, n, law, law_err, comp, sysx))
    return out


@dataclass(frozen=True)
class CarriedSystematic:
    """The systematic of the default reading's tan(phi) at (mu, N), measured at
    ``measured_at`` (N itself where the readings were grown there, else the largest
    smaller N that has them, carried as a relative shift): ``error`` in tan(phi),
    ``largest`` the reading that gives it, ``readings`` every reading it spans."""

    mu: float
    n: int
    measured_at: int
    error: float
    relative: float
    largest: str
    readings: tuple[str, ...]

    def text(self) -> str:
        where = "" if self.measured_at == self.n else f", carried from N = {self.measured_at}"
        return f"systematic ± {self.error:.3f} ({self.largest}: {100 * self.relative:+.0f}%{where})"


def carried_systematic(
    pts: Mapping[tuple[float, int], Mapping[tuple[str, str], Reading]],
    mu: float,
    n: int,
    value: float,
    default: tuple[str, str] = DEFAULT_READING,
) -> CarriedSystematic | None:
    """The systematic of ``value`` (the default reading's tan(phi) at mu, N) from the
    readings of ``pts``: their largest shift from the default at N, or, where N has no
    other reading, at the largest smaller N that has, as a fraction of the default's
    value there. None where no N up to ``n`` has another reading at this mu.

    >>> g, f = ("fire", "gripping"), ("fire", "fixed")
    >>> pts = {(0.1, 500): {g: Reading("g", 0.20, 0.01, 16), f: Reading("f", 0.24, 0.01, 16)}}
    >>> c = carried_systematic(pts, 0.1, 3000, 0.15)
    >>> c.measured_at, round(c.relative, 2), round(c.error, 3)
    (500, 0.2, 0.03)
    """
    best = None
    for (m, nn), by in pts.items():
        if m != mu or nn > n or default not in by:
            continue
        others = [by[k] for k in sorted(by) if k != default and math.isfinite(by[k].err)]
        if others and (best is None or nn > best[0]):
            best = (nn, by[default], others)
    if best is None:
        return None
    nn, ref, others = best
    s = systematic(ref, others)
    rel = (s.largest.value - ref.value) / ref.value
    error = s.error if nn == n else abs(rel) * value
    return CarriedSystematic(mu, n, nn, error, rel, s.largest.name, s.readings)


def default_verdict(
    pts: Mapping[tuple[float, int], Mapping[tuple[str, str], Reading]],
    mu: float,
    n: int,
    value: float,
    err: float,
) -> tuple[Verdict, CarriedSystematic | None]:
    """The default reading's tan(phi) ``value`` +- ``err`` at (mu, N) against the paper's
    law at N, with the readings' systematic measured at N or carried from the largest
    smaller N (:func:`carried_systematic`): the one verdict of every tan(phi) row, in the
    like-for-like matrix and in the paper report alike. Without another reading up to N
    the verdict has no systematic (the second value is None).

    >>> g, f = ("fire", "gripping"), ("fire", "fixed")
    >>> pts = {(0.1, 500): {g: Reading("g", 0.20, 0.01, 16), f: Reading("f", 0.24, 0.01, 16)}}
    >>> v, c = default_verdict(pts, 0.1, 3000, 0.20, 0.005)
    >>> v.consistent, c.measured_at
    (True, 500)
    """
    law, law_err = paper.tan_phi(mu, n), paper.tan_phi_precision(mu, n)
    sysx = carried_systematic(pts, mu, n, value)
    if sysx is None:
        return verdict(value, err, law, law_err), None
    v = verdict(value, err, law, law_err, systematic=sysx.error, readings=sysx.readings)
    return v, sysx


@dataclass(frozen=True)
class ReadingExponent:
    """tan(phi) ~ N^-x for one reading at one mu (x = -law.x)."""

    reading: tuple[str, str]
    mu: float
    law: SizeLaw

    @property
    def exponent(self) -> float:
        return -self.law.x

    @property
    def pull(self) -> float:
        """|x - 0.12| in the combined error of x and the printed 0.12's precision."""
        e = math.hypot(self.law.err, paper.N_EXPONENT.precision)
        return abs(self.exponent - paper.N_EXPONENT.value) / e


def exponents(
    pts: Mapping[tuple[float, int], Mapping[tuple[str, str], Reading]],
) -> list[ReadingExponent]:
    """The size exponent of every reading at every mu with two or more sizes measured
    (two sizes: a two-point exponent that nothing tests; three: a goodness of fit)."""
    by: dict[tuple[tuple[str, str], float], list[tuple[int, Reading]]] = {}
    for (mu, n), readings in pts.items():
        for k, r in readings.items():
            if math.isfinite(r.err) and r.err > 0 and r.value > 0:
                by.setdefault((k, mu), []).append((n, r))
    out = []
    for (k, mu), items in sorted(by.items()):
        if len({n for n, _ in items}) < 2:
            continue
        items.sort()
        law = size_law(
            [n for n, _ in items],
            [r.value for _, r in items],
            [r.err for _, r in items],
            predicted=-paper.N_EXPONENT.value,
            min_sizes=2,
        )
        out.append(ReadingExponent(k, mu, law))
    return out


@dataclass(frozen=True)
class ReadingPade:
    """Eq. (pade) fitted to one reading's tan(phi) against mu at one N: the fit, its
    chi^2 test, and the verdicts on C1 and phi_max against the paper's (none where the
    fit is rejected)."""

    reading: tuple[str, str]
    n: int
    mus: tuple[float, ...]
    fit: PadeFit
    quality: FitQuality

    @property
    def c1_verdict(self) -> Verdict:
        return verdict(self.fit.C1, self.fit.C1_err, paper.C1, fit=self.quality)

    @property
    def phi_max_verdict(self) -> Verdict:
        deg, err = math.degrees(self.fit.phi_max), math.degrees(self.fit.phi_max_err)
        return verdict(deg, err, paper.PHI_MAX_DEG, fit=self.quality)


def pade_by_reading(
    pts: Mapping[tuple[float, int], Mapping[tuple[str, str], Reading]],
) -> list[ReadingPade]:
    """Eq. (pade) per reading and N, wherever three or more mu have an error bar."""
    by: dict[tuple[tuple[str, str], int], list[tuple[float, Reading]]] = {}
    for (mu, n), readings in pts.items():
        for k, r in readings.items():
            if math.isfinite(r.err) and r.err > 0:
                by.setdefault((k, n), []).append((mu, r))
    out = []
    for (k, n), items in sorted(by.items()):
        if len(items) < 3:
            continue
        items.sort(key=lambda t: t[0])
        fit = fit_pade(
            [m for m, _ in items], [r.value for _, r in items], [r.err for _, r in items]
        )
        out.append(
            ReadingPade(
                k, n, tuple(m for m, _ in items), fit, fit_quality(fit.chi2_dof, len(items) - 2)
            )
        )
    return out


# ------------------------------------------------ the model's points beyond the readings


def pile_id(r: Mapping) -> str:
    """A pile's name in the per-pile arrays (``piles.npz``): solver/floor/mu/n/seed, with
    mu_f and the size order appended only where they are not the paper's, so the names
    of every pile of the paper's model and order are what they were before.

    >>> pile_id({"solver": "fire", "floor": "gripping", "mu": 1.0, "n": 500, "seed": 3})
    'fire/gripping/1.0/500/3'
    >>> r = {"solver": "fire", "floor": "gripping", "mu": 1, "n": 500, "seed": 3, "mu_floor": 4}
    >>> pile_id(r)
    'fire/gripping/1.0/500/3/mu_floor=4.0'
    """
    parts = [r["solver"], r["floor"], str(float(r["mu"])), str(int(r["n"])), str(int(r["seed"]))]
    mf = row_mu_floor(r)
    if mf is not None:
        parts.append(f"mu_floor={mf!r}")
    if row_size_order(r) != DEFAULT_SIZE_ORDER:
        parts.append(f"size_order={row_size_order(r)}")
    return "/".join(parts)


#: a model point: (mu, mu_f or None for 2 mu, N)
ModelPoint = tuple[float, float | None, int]


def model_point(r: Mapping) -> ModelPoint:
    return (float(r["mu"]), row_mu_floor(r), int(r["n"]))


def point_order(p: ModelPoint) -> tuple:
    """Sort key of model points: N, mu, then the paper's mu_f before the others."""
    mu, mf, n = p
    return (n, mu, -1.0 if mf is None else mf)


def model_points(
    rows: Iterable[Mapping], definition: str, n: int | None = None
) -> dict[ModelPoint, dict[tuple, Reading]]:
    """:func:`points` of every model (each mu_f its own point), keyed (mu, mu_f, N);
    only size ``n`` where given."""
    rows = list(rows)
    out: dict[ModelPoint, dict[tuple, Reading]] = {}
    for mf in sorted({row_mu_floor(r) for r in rows}, key=lambda m: -1.0 if m is None else m):
        for (mu, nn), by in points(rows, (), definition, mu_floor=mf).items():
            if n is None or nn == n:
                out[(mu, mf, nn)] = by
    return dict(sorted(out.items(), key=lambda kv: point_order(kv[0])))


def growth_points(
    rows: Iterable[Mapping], tables: Mapping[str, np.ndarray]
) -> dict[ModelPoint, dict[tuple, GrowthExponent]]:
    """The growth roughness (:func:`.roughness.growth_exponent`) of every model point and
    reading whose piles have a growth table in ``tables`` (by :func:`pile_id`)."""
    groups: dict[ModelPoint, dict[tuple, list[np.ndarray]]] = {}
    for r in rows:
        t = tables.get(pile_id(r))
        if t is not None and len(t):
            groups.setdefault(model_point(r), {}).setdefault(row_reading(r), []).append(t)
    out = {}
    for pt in sorted(groups, key=point_order):
        out[pt] = {k: growth_exponent(v) for k, v in sorted(groups[pt].items())}
    return out


def growth_verdict(g: GrowthExponent, mu: float) -> Verdict | None:
    """alpha against the paper's (:func:`taichipile.paper.roughness_alpha`) where the
    growth fit spans a decade of L; None where it does not (not measurable)."""
    if not g.measurable:
        return None
    return verdict(g.alpha, g.err, paper.roughness_alpha(mu))


def growth_point_verdict(
    by: Mapping[tuple, GrowthExponent], mu: float
) -> tuple[Verdict, Systematic] | None:
    """One point's verdict on alpha: the default reading's against the paper's, with the
    systematic over the point's other readings whose fits span a decade (the one verdict
    rule: 'differs' only beyond both errors). None where the default reading's fit does
    not span a decade (not measurable)."""
    d = by.get(DEFAULT_READING)
    if d is None or not d.measurable:
        return None
    others = [
        Reading(reading_name(*k), g.alpha, g.err, g.piles)
        for k, g in sorted(by.items())
        if k != DEFAULT_READING and g.measurable
    ]
    s = systematic(Reading(reading_name(*DEFAULT_READING), d.alpha, d.err, d.piles), others)
    ref = paper.roughness_alpha(mu)
    if ref is None:
        return verdict(d.alpha, d.err, None), s
    return judged(s, ref.value, ref.precision), s
