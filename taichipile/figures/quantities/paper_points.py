"""The paper scale's points (:data:`taichipile.figures.scales.POINTS`): for each, the
piles reached, its statistic with the error over piles and the verdict against the paper
at the same N; the base-pressure profiles of the dip points (figure ``paper_basep``) and
their dip in every reading and cell layout.

The dip is the mean over piles of each pile's window dip (:func:`.dip.dip`), *seen*
when its significance stands above zero by the one verdict rule
(:func:`taichipile.analysis.verdict`); tan(phi) the mean over piles against the paper's
law at the same N (:func:`.angle.matched_tan_row`), with the systematic over the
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
from ..extract import Unavailable
from ..plots import _save
from ..rows import fmt
from ..scales import POINTS, PaperPoint
from . import dip
from .angle import matched_tan_row
from .dip import profile as _profile
from .dip import profile_axes as _bp_axes

NAME = "paper_points"
BASEP_FIGURE = "paper_basep"


@dataclass(eq=False)
class PointsContext:
    """What the paper scale's quantities read: the campaign ``root``, its summary ``data``
    (None with ``why_none``), the ``points``, the figures' ``status`` once drawn, and a
    cache (the points' statuses, the Pade fit)."""

    root: Path
    data: ex.Data | None
    why_none: str
    points: tuple[PaperPoint, ...]
    status: dict[str, str] = field(default_factory=dict)
    cache: dict = field(default_factory=dict)
    #: tan(phi) per (mu, N) and reading (:func:`taichipile.analysis.likeforlike.points`)
    #: for the systematic column; None: no readings measured beside the default
    readings: dict | None = None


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
    dip: object | None = None

    @property
    def statistic(self) -> str:
        return "dip" if self.point.statistic == "dip" else "tan phi"

    @property
    def reached(self) -> bool:
        """Its rule met: error below the target, or the pile cap reached."""
        if self.point.statistic is None:
            return self.piles >= self.point.max_piles
        return self.piles >= self.point.max_piles or (
            np.isfinite(self.err) and self.err < self.point.target_err
        )


def find_point(data: ex.Data | None, point: PaperPoint) -> ex.Point | None:
    """The summary's point of ``point`` (same mu, N and floor friction), or None."""
    if data is None:
        return None
    mu = float(point.grid["mu"][0])
    mu_f = point.grid.get("mu_floor", [None])[0]
    for p in data.all_points():
        same_floor = (not p.explicit_mu_f) if mu_f is None else p.mu_f == float(mu_f)
        if p.n == point.n and p.mu == mu and same_floor:
            return p
    return None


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


def _against_zero(k: float) -> an.Verdict:
    """A dip's significance ``k`` against no dip, by the one verdict rule."""
    return an.verdict(k, 1.0, 0.0, threshold=ex.DIP_THRESHOLD)


def _seen_text(k: float) -> str:
    v = _against_zero(k)
    if v.above:
        return f"dip seen ({k:.1f}\u03c3)"
    if v.below:
        return f"no dip: the centre stands above the window ({-k:.1f}\u03c3)"
    return f"no significant dip ({k:.1f}\u03c3)"


def _dip_verdict(st: PointStatus, reference: PointStatus | None) -> str:
    d, pt = st.dip, st.point
    if st.piles < 2 or not np.isfinite(st.err):
        return f"{pile_count(st.piles)}: no error bar, no verdict"
    k = d.significance
    seen = _seen_text(k)
    below = st.err < pt.target_err
    if below:
        short = ""
    elif st.reached:
        short = f"; pile cap reached with the error above the target {pt.target_err:g}: undecided"
    else:
        short = f"; error above the target {pt.target_err:g}: not final"
    if "mu_floor" in pt.grid:
        if reference is None or reference.piles < 2 or not np.isfinite(reference.err):
            return f"{seen}; no mu_f = 2 mu point with an error bar to compare with" + short
        v = an.verdict(st.value, st.err, reference.value, reference.err, threshold=ex.DIP_THRESHOLD)
        kd = v.sigma
        if v.above:
            what = f"deeper than at mu_f = 2 mu by {kd:.1f}\u03c3, as the paper"
        elif v.below:
            what = f"**differs**: shallower than at mu_f = 2 mu by {-kd:.1f}\u03c3"
        else:
            what = f"not resolved from mu_f = 2 mu ({kd:.1f}\u03c3)"
        return f"{seen}; {what}" + short
    if float(pt.grid["mu"][0]) >= 0.5:
        if _against_zero(k).above:
            return f"{seen}, as the paper" + short
        if below:
            return f"**differs**: {seen} at s.e. {st.err:.3g}"
        return seen + short
    return seen + short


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


def statuses(
    data: ex.Data | None, points: tuple[PaperPoint, ...] = POINTS, readings: dict | None = None
) -> dict[str, PointStatus]:
    """{point name: PointStatus} for every point (``data`` None: no summary yet;
    ``readings``: see :class:`PointsContext`)."""
    out: dict[str, PointStatus] = {}
    for pt in points:
        st = out[pt.name] = PointStatus(pt)
        st.summary_point = sp = find_point(data, pt)
        mu = float(pt.grid["mu"][0])
        st.paper = (
            _expected_dip(pt)
            if pt.statistic == "dip"
            else fmt(paper.tan_phi(mu, pt.n), paper.tan_phi_precision(mu, pt.n))
        )
        if sp is None or sp.n_piles == 0:
            continue
        st.piles = sp.n_piles
        if pt.statistic is None:
            _tan_status(st, readings)
            continue
        st.dip = d = dip.dip(sp)
        st.value, st.err = d.depth, d.err
        st.scatter = d.err * math.sqrt(st.piles) if np.isfinite(d.err) else float("nan")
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
            st.verdict = _dip_verdict(st, ref)
    return out


def reading_lines(data: ex.Data | None, st: dict[str, PointStatus], points) -> list[str]:
    """Every dip point's dip in the three readings (footprint, size-matched, cell sum) and
    both cell layouts (a cell centred on the axis, as the statistic above; a cell edge at
    x = 0), from its recordings (:func:`taichipile.analysis.layout_dip`): at N <= 1000
    the footprint dip follows the floor row's layout (docs/figures/laptop)."""
    from ...analysis.artefact import READINGS, layout_dip
    from ...analysis.basepressure import LAYOUTS
    from ._piles import point_piles

    done = [p for p in points if p.statistic == "dip" and st[p.name].piles >= 2]
    if data is None or not done:
        return []
    lines = [
        "The dip in every reading and cell layout (each pile's window dip against its own "
        "centre, mean and standard error over piles, from the recordings):",
        "",
        "| point | layout | " + " | ".join(READINGS) + " |",
        "|---" * (len(READINGS) + 2) + "|",
    ]
    for p in done:
        piles = point_piles(data, st[p.name].summary_point)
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
        ctx.cache["statuses"] = statuses(ctx.data, ctx.points, ctx.readings)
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
        "| point | N | piles | rule | statistic | measured | paper | verdict |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for pt in points:
        s = st[pt.name]
        rule = (
            f"s.e. < {pt.target_err:g} or {pt.max_piles} piles"
            if pt.statistic
            else f"{pt.max_piles} piles"
        )
        meas = "no piles yet" if not s.piles else fmt(s.value, s.err)
        lines.append(
            f"| {pt.name} | {pt.n} | {s.piles} | {rule} | {s.statistic} | {meas} | "
            f"{s.paper or '-'} | {s.verdict} |"
        )
    n_dip = sorted({p.n for p in points if p.statistic == "dip"})
    lines += ["", f"## Base pressure at N = {', '.join(map(str, n_dip))}", ""]
    lines += figure_lines(BASEP_FIGURE, ctx.status)
    lines += reading_lines(ctx.data, st, points)
    return lines
