"""The paper scale's points (:data:`taichipile.figures.scales.POINTS`): for each, the
piles reached, the campaign root it came from, its statistic with the error over piles
and the verdict against the paper at the same N; the base-pressure profiles of the dip
points (figure ``paper_basep``) and their cell dips in every reading and cell layout.

A point is read from the first of the context's campaign roots whose summary holds it
in the default reading (:meth:`.scales.PaperPoint.holds`: FIRE, the gripping floor, the
paper's size order, the pinned protocol): a like-for-like campaign's controls (another
floor or size order at the same mu and N) are never taken for it.

The dip is the layout-free dip (:func:`taichipile.analysis.smoothdip.pile_dip`, kept per
pile by the summary as ``dip_smooth``), mean and standard error over piles, judged as
the like-for-like report judges it (:func:`taichipile.figures.likeforlike.
dip_point_verdict`: against no dip, with the systematic over the readings of
``PointsContext.dip_readings`` at the point, a 95% upper bound where none is seen); the
mu_f = 4 point is also compared with the mu_f = 2 mu point on the same statistic. A
summary made before that measure says so and gives no verdict; the cell dips stay in
their own table, labelled the layout's. tan(phi) is the mean over piles against the
paper's law at the same N (:func:`.angle.matched_tan_row`), with the systematic over the
readings the paper leaves open where the context has them (``PointsContext.readings``:
:func:`taichipile.analysis.likeforlike.carried_systematic`; "differs" only beyond both
errors). A point without piles, one pile without an error bar: each is said as it is.

Interface of the paper scale's quantities (:mod:`taichipile.figures.report`,
``write_points_report``): ``NAME``, ``figures(ctx)`` ({file stem: draw(path, dpi)}) and
``section(ctx)`` (its markdown lines, its figures' included), ``ctx`` a
:class:`PointsContext`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ... import analysis as an
from ... import paper
from ...render import style
from .. import extract as ex
from ..cost import pile_count
from ..extract import Unavailable, campaign_text
from ..plots import _save
from ..rows import fmt
from ..scales import POINTS, PaperPoint
from .angle import matched_tan_row
from .dip import profile as _profile
from .dip import profile_axes as _bp_axes

NAME = "paper_points"
BASEP_FIGURE = "paper_basep"


@dataclass(eq=False)
class Source:
    """One campaign root: its summary ``data`` (None with ``why_none``)."""

    root: Path
    data: ex.Data | None
    why_none: str = ""


@dataclass(eq=False)
class PointsContext:
    """What the paper scale's quantities read: the campaign roots (``sources``, in the
    order they are searched), the ``points``, the figures' ``status`` once drawn, and a
    cache (the points' statuses, the Pade fit)."""

    sources: list[Source]
    points: tuple[PaperPoint, ...]
    status: dict[str, str] = field(default_factory=dict)
    cache: dict = field(default_factory=dict)
    #: tan(phi) per (mu, N) and reading (:func:`taichipile.analysis.likeforlike.points`)
    #: for the systematic column; None: no readings measured beside the default
    readings: dict | None = None
    #: the layout-free dip per model point (mu, mu_f, N) and reading
    #: (:func:`taichipile.analysis.likeforlike.model_points` of ``dip_smooth``)
    dip_readings: dict | None = None

    @property
    def data(self) -> ex.Data | None:
        """The first root's summary (the one-root reports' data)."""
        return next((s.data for s in self.sources if s.data is not None), None)

    @property
    def why_none(self) -> str:
        return "; ".join(s.why_none for s in self.sources if s.data is None)


def figure_lines(name: str, figures: dict[str, str]) -> list[str]:
    """A figure's markdown, or why it was not drawn."""
    if figures.get(name) == "ok":
        return [f"![{name}]({name}.png)", ""]
    return [f"Not drawn: {figures.get(name, 'not asked for')}", ""]


@dataclass
class PointStatus:
    """One point as the summary has it: ``piles`` in the summary, ``value`` and ``err``
    its statistic (the dip, or tan(phi) for a fixed-count point) with the standard error
    over piles, ``scatter`` the per-pile standard deviation, ``verdict`` by the rules."""

    point: PaperPoint
    piles: int = 0
    value: float = float("nan")
    err: float = float("nan")
    scatter: float = float("nan")
    verdict: str = "no piles yet"
    paper: str = ""
    summary_point: ex.Point | None = None
    #: the campaign root the point was read from (None: no root holds it)
    source: Source | None = None
    #: the layout-free dip's Reading of the default reading (None: not measured)
    dip: object | None = None

    @property
    def data(self) -> ex.Data | None:
        return self.source.data if self.source is not None else None

    @property
    def statistic(self) -> str:
        return "layout-free dip" if self.point.statistic == "dip" else "tan phi"

    @property
    def reached(self) -> bool:
        """Its rule met: error below the target, or the pile cap reached."""
        if self.point.statistic is None:
            return self.piles >= self.point.max_piles
        return self.piles >= self.point.max_piles or (
            np.isfinite(self.err) and self.err < self.point.target_err
        )


def find_point(data: ex.Data | None, point: PaperPoint) -> ex.Point | None:
    """The summary's point of ``point`` (its mu, N and floor friction in the default
    reading: :meth:`.scales.PaperPoint.holds`), or None."""
    if data is None:
        return None
    for p in data.all_points():
        if point.holds(p.summary.params):
            return p
    return None


def locate(sources: list[Source], point: PaperPoint) -> tuple[Source | None, ex.Point | None]:
    """The first root whose summary holds ``point`` with piles, and its summary point."""
    for src in sources:
        sp = find_point(src.data, point)
        if sp is not None and sp.n_piles > 0:
            return src, sp
    return None, None


def _expected_dip(point: PaperPoint) -> str:
    mu = float(point.grid["mu"][0])
    if "mu_floor" in point.grid:
        return f"a dip deeper than at mu_f = 2 mu (the dip grows with mu_f; N = {point.n})"
    if mu >= 0.5:
        return f"a dip (at mu = 1 even for N = 500; fig. basep at N = {paper.BASE_PRESSURE_N})"
    return (
        f"no dip at small mu, a dip at large mu (N = {paper.BASE_PRESSURE_N}); the text does "
        f"not say on which side mu = {mu:g} lies (fig. Nc)"
    )


NOT_KEPT = (
    "layout-free dip not kept: this summary was aggregated before the measure "
    "`dip_smooth` (aggregate the campaign again for it); no verdict"
)


def pile_dips(sp: ex.Point) -> np.ndarray | None:
    """Each pile's layout-free dip as the summary keeps it; None where it does not."""
    try:
        return np.asarray(sp.summary.per_pile("dip_smooth"), dtype=float)
    except KeyError:
        return None


def dip_reading(sp: ex.Point, point: PaperPoint):
    """The point's layout-free dip as a reading (mean and standard error over piles, by
    :func:`taichipile.analysis.likeforlike.points`, the like-for-like report's own code),
    or None where the summary does not keep it."""
    from ...analysis import likeforlike as lfl

    dips = pile_dips(sp)
    if dips is None:
        return None
    mu, mu_f = float(point.grid["mu"][0]), point.grid.get("mu_floor", [None])[0]
    seeds = sp.summary.per_pile("seed")
    solver, floor = lfl.DEFAULT_READING
    rows = [
        {"solver": solver, "floor": floor, "mu": mu, "mu_floor": mu_f, "n": point.n,
         "seed": int(seed), "dip_smooth": float(d)}
        for seed, d in zip(seeds, dips)
    ]  # fmt: skip
    pts = lfl.points(rows, (), "dip_smooth", mu_floor=lfl.model_mu_floor(mu, mu_f))
    return pts.get((mu, point.n), {}).get(lfl.DEFAULT_READING)


def _point_readings(st: PointStatus, dip_readings: dict | None) -> dict:
    """The default reading's dip (this report's) with the other readings at the point."""
    from ...analysis import likeforlike as lfl

    pt = st.point
    mu, mu_f = float(pt.grid["mu"][0]), pt.grid.get("mu_floor", [None])[0]
    key = (mu, lfl.model_mu_floor(mu, mu_f), pt.n)
    others = (dip_readings or {}).get(key, {})
    by = {k: r for k, r in others.items() if k != lfl.DEFAULT_READING}
    return {lfl.DEFAULT_READING: st.dip, **by}


def _target_text(st: PointStatus) -> str:
    pt = st.point
    if st.err < pt.target_err:
        return ""
    if st.reached:
        return f"; pile cap reached with the error above the target {pt.target_err:g}: undecided"
    return f"; error above the target {pt.target_err:g}: not final"


def _dip_verdict(
    st: PointStatus, reference: PointStatus | None, dip_readings: dict | None = None
) -> str:
    """The like-for-like verdict on the layout-free dip (the same function), then, for a
    mu_f point, the comparison with the mu_f = 2 mu point, then the target's state."""
    from ..likeforlike import dip_point_verdict

    if st.dip is None:
        return NOT_KEPT
    if st.piles < 2 or not np.isfinite(st.err):
        return f"{pile_count(st.piles)}: no error bar, no verdict"
    text = dip_point_verdict(_point_readings(st, dip_readings))
    if "mu_floor" in st.point.grid:
        if reference is None or reference.dip is None or not np.isfinite(reference.err):
            text += "; no mu_f = 2 mu point with a layout-free dip and an error bar to compare with"
        else:
            v = an.verdict(
                st.value, st.err, reference.value, reference.err, threshold=ex.DIP_THRESHOLD
            )
            kd = v.sigma
            if v.above:
                text += f"; deeper than at mu_f = 2 mu by {kd:.1f}\u03c3, as the paper"
            elif v.below:
                text += f"; **differs**: shallower than at mu_f = 2 mu by {-kd:.1f}\u03c3"
            else:
                text += f"; not resolved from mu_f = 2 mu ({kd:.1f}\u03c3)"
    return text + _target_text(st)


def _tan_status(st: PointStatus, readings: dict | None = None) -> None:
    s = st.summary_point.summary
    st.value, st.err = float(s.mean("tan_phi")), float(s.sem("tan_phi"))
    st.scatter = float(np.sqrt(s.var("tan_phi"))) if st.piles >= 2 else float("nan")
    mu = float(st.point.grid["mu"][0])
    if st.piles < 2:
        st.err = float("nan")
        st.verdict = f"{pile_count(st.piles)}: no error bar, no verdict"
        return
    phi, phi_err = float(s.mean("phi")), float(s.sem("phi"))
    row = matched_tan_row("tan", mu, st.point.n, phi, phi_err, "")
    st.verdict = _with_systematic(row, mu, st.point.n, readings)
    st.verdict += "" if st.reached else f"; {st.piles} of {st.point.max_piles} piles"


def _with_systematic(row, mu: float, n: int, readings: dict | None) -> str:
    """The row's verdict judged again with the readings' systematic, naming them."""
    from ...analysis.likeforlike import default_verdict

    if readings is None:
        return row.verdict + "; one reading (FIRE, gripping floor): no systematic measured"
    v, sysx = default_verdict(readings, mu, n, row.value, row.err)
    if sysx is None:
        return row.verdict + "; one reading (FIRE, gripping floor): no systematic measured"
    return f"{v.text}; {sysx.text()}"


def _sources(data) -> list[Source]:
    """Sources from a list of them, one summary (ex.Data) or None."""
    if data is None:
        return []
    if isinstance(data, ex.Data):
        return [Source(data.root, data)]
    return list(data)


def statuses(
    data,
    points: tuple[PaperPoint, ...] = POINTS,
    readings: dict | None = None,
    dip_readings: dict | None = None,
) -> dict[str, PointStatus]:
    """{point name: PointStatus} for every point, each from the first root that holds it
    (``data``: a list of :class:`Source`, one summary, or None: no summary yet;
    ``readings``, ``dip_readings``: see :class:`PointsContext`)."""
    sources = _sources(data)
    out: dict[str, PointStatus] = {}
    for pt in points:
        st = out[pt.name] = PointStatus(pt)
        st.source, st.summary_point = locate(sources, pt)
        sp = st.summary_point
        mu = float(pt.grid["mu"][0])
        st.paper = (
            _expected_dip(pt)
            if pt.statistic == "dip"
            else fmt(paper.tan_phi(mu, pt.n), paper.tan_phi_precision(mu, pt.n))
        )
        if sp is None:
            continue
        st.piles = sp.n_piles
        if pt.statistic is None:
            _tan_status(st, readings)
            continue
        st.dip = d = dip_reading(sp, pt)
        if d is not None:
            st.value, st.err = d.value, d.err
            st.scatter = d.err * math.sqrt(d.count) if np.isfinite(d.err) else float("nan")
    for pt in points:
        st = out[pt.name]
        if pt.statistic == "dip" and st.piles:
            ref = None
            if "mu_floor" in pt.grid:
                ref = next(
                    (
                        o
                        for o in out.values()
                        if o.point.statistic == "dip"
                        and "mu_floor" not in o.point.grid
                        and o.point.grid["mu"] == pt.grid["mu"]
                        and o.point.n == pt.n
                    ),
                    None,
                )
            st.verdict = _dip_verdict(st, ref, dip_readings)
    return out


def reading_lines(st: dict[str, PointStatus], points) -> list[str]:
    """Every dip point's cell dip in the three readings (footprint, size-matched, cell
    sum) and both cell layouts (a cell centred on the axis; a cell edge at x = 0), from
    the recordings of the root it came from (:func:`taichipile.analysis.layout_dip`): at
    N <= 1000 the footprint dip follows the floor row's layout (docs/figures/laptop)."""
    from ...analysis.artefact import READINGS, layout_dip
    from ...analysis.basepressure import LAYOUTS
    from ._piles import point_piles

    done = [p for p in points if p.statistic == "dip" and st[p.name].piles >= 2]
    if not done:
        return []
    lines = [
        "The dip in every reading and cell layout: the cell readings, not the statistic "
        "of the points table (each pile's window dip of its 4\u03bb-cell profile against "
        "its own centre cell, mean and standard error over piles, from the recordings; "
        "they follow the floor row's layout, which the layout-free dip does not):",
        "",
        "| point | layout | " + " | ".join(READINGS) + " |",
        "|---" * (len(READINGS) + 2) + "|",
    ]
    for p in done:
        piles = point_piles(st[p.name].data, st[p.name].summary_point)
        for layout in LAYOUTS:
            cells = []
            for reading in READINGS:
                d = layout_dip(piles, layout, reading)
                cells.append(f"{fmt(d.depth, d.err)} ({d.significance:+.1f}\u03c3)")
            lines.append(f"| {p.name} | {layout} | " + " | ".join(cells) + " |")
    return lines + [""]


def fig_paper_basep(points: list[tuple[str, ex.Point | None]], path: Path, dpi: float) -> Path:
    """The base-pressure profiles of the paper-scale points (name, summary point or None:
    no piles yet, said in the title)."""
    have = [(name, p) for name, p in points if p is not None and p.n_piles > 0]
    missing = [name for name, p in points if p is None or p.n_piles == 0]
    if not have:
        raise Unavailable("no base-pressure point has piles yet: " + ", ".join(missing))
    fig = style.figure(6.4, 4.8)
    ax = fig.add_subplot()
    for (_name, p), col in zip(have, style.sequence_colours(len(have))):
        _profile(ax, p, col, p.label())
    _bp_axes(ax)
    text = "mean \u00b1 standard error over piles (paper: N = 4000)"
    if missing:
        text += "; no piles yet: " + ", ".join(missing)
    style.title(ax, text)
    style.suptitle(
        fig,
        "base pressure at the paper's scale (figs. basep, muf): |F| of each floor grain over "
        "its share of the floor, 4\u03bb cells, in M g/(2 x_max)",
    )
    return _save(fig, path, dpi)


def of(ctx: PointsContext) -> dict[str, PointStatus]:
    """The points' statuses (computed once per report)."""
    if "statuses" not in ctx.cache:
        ctx.cache["statuses"] = statuses(ctx.sources, ctx.points, ctx.readings, ctx.dip_readings)
    return ctx.cache["statuses"]


def figures(ctx: PointsContext) -> dict:
    st = of(ctx)
    dip_pts = [(p.name, st[p.name].summary_point) for p in ctx.points if p.statistic == "dip"]
    return {BASEP_FIGURE: lambda path, dpi: fig_paper_basep(dip_pts, path, dpi)}


def section(ctx: PointsContext) -> list[str]:
    """The points table, then the base-pressure section (figure and readings)."""
    st, points = of(ctx), ctx.points
    lines = [
        "## Points",
        "",
        "| point | N | piles | from | rule | statistic | measured | paper | verdict |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for pt in points:
        s = st[pt.name]
        rule = (
            f"s.e. < {pt.target_err:g} or {pt.max_piles} piles"
            if pt.statistic
            else f"{pt.max_piles} piles"
        )
        if not s.piles:
            meas = "no piles yet"
        elif pt.statistic == "dip" and s.dip is None:
            meas = "not kept"
        else:
            meas = fmt(s.value, s.err)
        where = f"`{campaign_text(s.source.root)}`" if s.source is not None else "-"
        lines.append(
            f"| {pt.name} | {pt.n} | {s.piles} | {where} | {rule} | {s.statistic} | {meas} | "
            f"{s.paper or '-'} | {s.verdict} |"
        )
    n_dip = sorted({p.n for p in points if p.statistic == "dip"})
    lines += ["", f"## Base pressure at N = {', '.join(map(str, n_dip))}", ""]
    lines += figure_lines(BASEP_FIGURE, ctx.status)
    lines += reading_lines(st, points)
    return lines
