"""The paper-scale report: for each point of :mod:`.paper_scale`, the piles reached, its
statistic with the error over piles, the verdict against the paper at the same N, the
figures it feeds, what it cost, and what is still short of the paper's scale.

Numbers come from the campaign's summary (``DIR/summary.h5``: the dip is the mean over
piles of each pile's window dip, :func:`.extract.dip`; tan(phi) the mean over piles);
the cost from the recordings themselves (each grain's relaxation seconds, summed per
pile, times the CPU threads the index says the pile ran on). A point without piles, a
campaign without a summary, one pile without an error bar: each is said as it is.

>>> piles_for(0.6, 0.07, cap=150)  # the issue's per-pile scatter at its target
74
>>> piles_for(2.0, 0.07, cap=150)  # more than the cap allows: the cap
150
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import paper
from . import extract as ex
from . import paper_roughness
from .paper_scale import POINTS, PaperPoint
from .quantities.angle import matched_tan_row
from .report import fit_note, fmt, verdict

#: the per-pile scatter of the size-matched dip the issue quotes [M g/(2 x_max)]; the
#: pile count of a point that has no scatter of its own yet is estimated from it
ISSUE_SCATTER = 0.6
WORKERS = 2  # piles per hour are quoted for this many single-threaded workers
COST_EXPONENT = 1.5  # a pile of N grains costs ~ N^1.5 (the ensemble runner's ETA model)
GPU_ARCHS = ("cuda", "vulkan", "metal", "opengl", "dx11", "gpu")  # Taichi's GPU backends
BASEP_FIGURE = "paper_basep"
TANPHI_FIGURE = "paper_tanphi"


def piles_for(scatter: float, target: float, cap: int) -> int:
    """Piles for a standard error ``scatter / sqrt(k)`` below ``target``, at most ``cap``."""
    if not (scatter > 0 and target > 0):
        raise ValueError(f"scatter={scatter!r}, target={target!r}: both must be > 0")
    return min(cap, math.ceil((scatter / target) ** 2))


def _piles(k: int) -> str:
    return f"{k} pile" if k == 1 else f"{k} piles"


# --------------------------------------------------------------------------- cost
@dataclass
class PointCost:
    """What a point's finished piles cost, from their recordings: ``seconds`` the summed
    per-grain relaxation seconds, ``core_seconds`` those times each pile's CPU threads
    (1 where the index does not say), ``wall_seconds`` the index's summed attempt times
    (engine start and writing included; an attempt killed mid-pile is not in it)."""

    piles: int = 0
    grains: int = 0
    seconds: float = 0.0
    core_seconds: float = 0.0
    wall_seconds: float = 0.0
    backends: set[str] = field(default_factory=set)
    unreadable: int = 0

    @property
    def core_hours(self) -> float:
        return self.core_seconds / 3600.0

    @property
    def core_seconds_per_pile(self) -> float:
        return self.core_seconds / self.piles if self.piles else float("nan")

    def piles_per_hour(self, workers: int = WORKERS) -> float:
        """Piles per hour on ``workers`` single-threaded workers kept busy."""
        per = self.core_seconds_per_pile
        return workers * 3600.0 / per if per > 0 else float("nan")


def _belongs(params, point: PaperPoint) -> bool:
    flat = params.flat()
    want = {k: v[0] for k, v in point.grid.items()}
    want.setdefault("mu_floor", None)
    return all(flat.get(k) == v for k, v in want.items())


def point_costs(root: str | Path, points: tuple[PaperPoint, ...] = POINTS) -> dict[str, PointCost]:
    """{point name: PointCost} from the finished piles of ``root``'s index (all zero
    without an index)."""
    from ..ensemble.index import CampaignDirError, Index
    from ..recording import RecordingError, growth_seconds

    out = {p.name: PointCost() for p in points}
    try:
        idx = Index.load(root)
    except CampaignDirError:
        return out
    for rec in idx.tasks.values():
        if rec.status != "done":
            continue
        params = rec.task.params
        point = next((p for p in points if _belongs(params, p)), None)
        if point is None:
            continue
        c = out[point.name]
        try:
            s = growth_seconds(idx.recording_path(rec.name))
        except RecordingError:
            c.unreadable += 1
            continue
        c.piles += 1
        c.grains += len(s)
        c.seconds += float(np.nansum(s))
        c.core_seconds += float(np.nansum(s)) * (rec.threads or 1)
        c.wall_seconds += float(rec.seconds_total or 0.0)
        c.backends.add(f"{rec.arch or 'cpu'} x{rec.threads or 1}")
    return out


# --------------------------------------------------------------------------- statistics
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


def _seen_text(k: float) -> str:
    if k > ex.DIP_THRESHOLD:
        return f"dip seen ({k:.1f}\u03c3)"
    if k < -ex.DIP_THRESHOLD:
        return f"no dip: the centre stands above the window ({-k:.1f}\u03c3)"
    return f"no significant dip ({k:.1f}\u03c3)"


def _dip_verdict(st: PointStatus, reference: PointStatus | None) -> str:
    d, pt = st.dip, st.point
    if st.piles < 2 or not np.isfinite(st.err):
        return f"{_piles(st.piles)}: no error bar, no verdict"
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
        kd = (st.value - reference.value) / math.hypot(st.err, reference.err)
        if kd > ex.DIP_THRESHOLD:
            what = f"deeper than at mu_f = 2 mu by {kd:.1f}\u03c3, as the paper"
        elif kd < -ex.DIP_THRESHOLD:
            what = f"**differs**: shallower than at mu_f = 2 mu by {-kd:.1f}\u03c3"
        else:
            what = f"not resolved from mu_f = 2 mu ({kd:.1f}\u03c3)"
        return f"{seen}; {what}" + short
    if float(pt.grid["mu"][0]) >= 0.5:
        if k > ex.DIP_THRESHOLD:
            return f"{seen}, as the paper" + short
        if below:
            return f"**differs**: {seen} at s.e. {st.err:.3g}"
        return seen + short
    return seen + short


def _tan_status(st: PointStatus) -> None:
    s = st.summary_point.summary
    st.value, st.err = float(s.mean("tan_phi")), float(s.sem("tan_phi"))
    st.scatter = float(np.sqrt(s.var("tan_phi"))) if st.piles >= 2 else float("nan")
    mu = float(st.point.grid["mu"][0])
    if st.piles < 2:
        st.err = float("nan")
        st.verdict = f"{_piles(st.piles)}: no error bar, no verdict"
        return
    phi, phi_err = float(s.mean("phi")), float(s.sem("phi"))
    row = matched_tan_row("tan", mu, st.point.n, phi, phi_err, "")
    st.verdict = row.verdict + ("" if st.reached else f"; {st.piles} of {st.point.max_piles} piles")


def statuses(
    data: ex.Data | None, points: tuple[PaperPoint, ...] = POINTS
) -> dict[str, PointStatus]:
    """{point name: PointStatus} for every point (``data`` None: no summary yet)."""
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
            _tan_status(st)
            continue
        st.dip = d = ex.dip(sp)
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


@dataclass
class PadeRows:
    """The Pade law fitted at the tan(phi) points' N: the fit (None with ``why``)."""

    n: int
    fit: object | None = None
    why: str = ""
    c1: str = ""
    phi_max: str = ""
    quality: str = ""


def pade_rows(data: ex.Data | None, n: int) -> PadeRows:
    """C1 and phi_max of eq. (pade) at ``n`` with their verdicts (a fit that fails the
    chi^2 test is reported as failed: no verdict on its parameters)."""
    out = PadeRows(n)
    if data is None:
        out.why = "no summary yet"
        return out
    try:
        pr = ex.pade(data, n)
    except ex.Unavailable as e:
        out.why = str(e)
        return out
    f, q = pr.fit, pr.quality
    out.fit = pr
    out.quality = q.text() if pr.weighted else "unweighted (a point with one pile): no chi^2 test"
    if pr.left_out:
        out.quality += "; left out, one pile and no error bar: mu = " + ", ".join(
            f"{m:g}" for m in pr.left_out
        )
    out.c1 = f"C1 = {fmt(f.C1, f.C1_err)} (paper 2.5): " + fit_note(
        verdict(f.C1, f.C1_err, paper.C1.value, paper.C1.text), q
    )
    pm, pe = math.degrees(f.phi_max), math.degrees(f.phi_max_err)
    deg = "\u00b0"
    out.phi_max = f"phi_max = {fmt(pm, pe, deg)} (paper 24{deg}): " + fit_note(
        verdict(pm, pe, paper.PHI_MAX_DEG.value, paper.PHI_MAX_DEG.text), q
    )
    if not pr.weighted:
        out.c1 += " (unweighted fit: no error bar from independent piles)"
    return out


# --------------------------------------------------------------------------- shortfall
@dataclass
class Shortfall:
    """What a point still needs: ``needed`` piles by its rule (an estimate for a dip
    point that has not met its target), ``short`` of them not grown, their pile-grains,
    core-hours at ``core_seconds_per_pile`` (``basis`` says where that comes from; NaN
    when nothing has been timed)."""

    name: str
    n: int
    have: int
    needed: int
    basis_piles: str
    core_seconds_per_pile: float
    basis_cost: str

    @property
    def short(self) -> int:
        return max(self.needed - self.have, 0)

    @property
    def pile_grains(self) -> int:
        return self.short * self.n

    @property
    def core_hours(self) -> float:
        return self.short * self.core_seconds_per_pile / 3600.0 if self.short else 0.0


def _cost_per_pile(n: int, own: PointCost, costs: dict[str, PointCost], sizes: dict[str, int]):
    """Core-seconds per pile of N = ``n``: the point's own, else the campaign's timed piles
    carried to ``n`` by N^1.5 (an estimate, said so)."""
    if own.piles:
        return own.core_seconds_per_pile, f"measured over its {_piles(own.piles)}"
    timed = [(sizes[k], c) for k, c in costs.items() if c.piles]
    if not timed:
        return float("nan"), "nothing timed yet"
    per = sum(c.core_seconds * (n / m) ** COST_EXPONENT for m, c in timed)
    k = sum(c.piles for _, c in timed)
    ns = ", ".join(str(m) for m in sorted({m for m, _ in timed}))
    return per / k, f"estimated from {_piles(k)} at N = {ns}, carried by N^{COST_EXPONENT:g}"


def shortfalls(
    st: dict[str, PointStatus], costs: dict[str, PointCost], points: tuple[PaperPoint, ...]
) -> list[Shortfall]:
    """One Shortfall per point of the issue. (The paper's own 718 / 1123 / 555
    realizations are its stress-field piles, near N = 430-760 by its caption depths, not
    N = 4000: they are the 'stress' scale, :mod:`.stress_scale`.)"""
    sizes = {p.name: p.n for p in points}
    out = []
    for pt in points:
        s, c = st[pt.name], costs[pt.name]
        have = s.piles
        if pt.statistic is None:
            needed, why = pt.max_piles, "as planned"
        elif s.reached:
            needed = have
            why = (
                "met"
                if s.err < pt.target_err
                else f"pile cap met, s.e. {s.err:.3g} still above {pt.target_err:g}"
            )
        elif np.isfinite(s.scatter) and s.scatter > 0:
            needed = max(piles_for(s.scatter, pt.target_err, pt.max_piles), have)
            why = f"its per-pile scatter {s.scatter:.2f} for s.e. < {pt.target_err:g}"
        else:
            needed = max(piles_for(ISSUE_SCATTER, pt.target_err, pt.max_piles), have)
            why = f"the issue's per-pile scatter {ISSUE_SCATTER:g} for s.e. < {pt.target_err:g}"
        per, basis = _cost_per_pile(pt.n, c, costs, sizes)
        out.append(Shortfall(pt.name, pt.n, have, needed, why, per, basis))
    return out


# --------------------------------------------------------------------------- writing
def _num(v: float, digits: str = ".3g") -> str:
    return "n/a" if v is None or not np.isfinite(v) else format(v, digits)


def _load(root: Path) -> tuple[ex.Data | None, str]:
    try:
        return ex.load(root), ""
    except FileNotFoundError:
        return None, f"no summary in {root} (nothing aggregated yet)"
    except ex.Unavailable as e:
        return None, str(e)


def _figures(data, st, pade: PadeRows, points, out: Path, dpi: float) -> dict[str, str]:
    from . import paper_plots, plots

    status = {}
    dip_pts = [(p.name, st[p.name].summary_point) for p in points if p.statistic == "dip"]
    tan_pts = [p for p in points if p.statistic is None]
    jobs = {
        BASEP_FIGURE: lambda path: paper_plots.fig_paper_basep(dip_pts, path, dpi),
        TANPHI_FIGURE: lambda path: paper_plots.fig_paper_tanphi(
            data, tan_pts[0].n if tan_pts else paper.PADE_N, pade.fit, path, dpi
        ),
    }
    if data is not None and paper_roughness.roughness_points(st, points):
        jobs[paper_roughness.FIGURE] = lambda path: paper_roughness.draw(
            data, st, points, path, dpi
        )
    label = data.label if data is not None else "(no summary)"
    for name, job in jobs.items():
        try:
            job(out / f"{name}.png")
            status[name] = "ok"
        except (ex.Unavailable, ValueError, RuntimeError) as e:
            status[name] = str(e)
            plots.placeholder(out / f"{name}.png", name, str(e), label, dpi)
    return status


def render(
    root: Path,
    data: ex.Data | None,
    why_none: str,
    st: dict[str, PointStatus],
    costs: dict[str, PointCost],
    pade: PadeRows,
    figures: dict[str, str],
    points: tuple[PaperPoint, ...],
) -> str:
    """The report's markdown (see the module docstring)."""
    total = sum(s.piles for s in st.values())
    lines = [
        "# The paper's scale (issue 11): base pressure at N = 4000, tan(phi) at N = 3000",
        "",
        f"Generated {time.strftime('%Y-%m-%d %H:%M', time.localtime())} by "
        f"`taichipile figures --scale paper` from `{root}`: "
        + (
            f"{total} piles in the summary over {sum(s.piles > 0 for s in st.values())} of the "
            f"{len(points)} points."
            if data is not None
            else f"{why_none}; no point has piles in a summary."
        ),
        "Errors are one standard error over piles. The dip is each pile's window dip "
        "(the mean of its folded base pressure over 0.05-0.25 x_max minus its centre cell, "
        "in M g/(2 x_max)), averaged over piles; it is *seen* beyond "
        f"{ex.DIP_THRESHOLD:g} error bars. tan(phi) is compared with the paper's law at the "
        "same N (eq. pade at N = 3000 with its printed precision).",
        "",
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
    lines += _figure_lines(BASEP_FIGURE, figures)
    lines += reading_lines(data, st, points)
    n_tan = next((p.n for p in points if p.statistic is None), paper.PADE_N)
    lines += [f"## tan(phi) against mu at N = {n_tan} and the Pade law", ""]
    if pade.fit is not None:
        lines += [
            f"Eq. (pade) fitted at N = {n_tan}, {pade.quality}:",
            "",
            f"- {pade.c1}",
            f"- {pade.phi_max}",
            "",
        ]
    else:
        lines += [f"No Pade fit at N = {n_tan}: {pade.why}.", ""]
    lines += _figure_lines(TANPHI_FIGURE, figures)
    rough = paper_roughness.lines(data, st, points)
    if rough:
        lines += rough + _figure_lines(paper_roughness.FIGURE, figures)
    behind = {k: c.piles - st[k].piles for k, c in costs.items() if c.piles > st[k].piles}
    if behind:
        lines += [
            "The index holds finished piles that the summary does not ("
            + ", ".join(f"{k}: {v}" for k, v in behind.items())
            + "): aggregate the campaign and write the report again.",
            "",
        ]
    lines += _cost_lines(costs, points)
    lines += _short_lines(shortfalls(st, costs, points))
    lines.append("")
    return "\n".join(lines)


def reading_lines(data: ex.Data | None, st: dict[str, PointStatus], points) -> list[str]:
    """Every dip point's dip in the three readings (footprint, size-matched, cell sum) and
    both cell layouts (a cell centred on the axis, as the statistic above; a cell edge at
    x = 0), from its recordings (:func:`taichipile.analysis.layout_dip`): at N <= 1000
    the footprint dip follows the floor row's layout (docs/figures/laptop)."""
    from ..analysis.artefact import READINGS, layout_dip
    from ..analysis.basepressure import LAYOUTS
    from .quantities._piles import point_piles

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


def _figure_lines(name: str, figures: dict[str, str]) -> list[str]:
    if figures.get(name) == "ok":
        return [f"![{name}]({name}.png)", ""]
    return [f"Not drawn: {figures.get(name, 'not asked for')}", ""]


def _cost_lines(costs: dict[str, PointCost], points) -> list[str]:
    lines = [
        "## Cost of each point",
        "",
        "From the recordings: each grain's relaxation seconds summed per pile, times its "
        "CPU threads (core-seconds); the index's attempt wall time beside it (engine start "
        "and writing included, an attempt killed mid-pile not). Piles per hour are for "
        f"{WORKERS} single-threaded workers kept busy.",
        "",
        "| point | piles timed | grains | core-hours | core-s per pile | ms per grain | "
        f"piles/h on {WORKERS} workers | attempts' wall hours | backend x threads |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for pt in points:
        c = costs[pt.name]
        if not c.piles:
            lines.append(f"| {pt.name} | 0 | - | - | - | - | - | - | - |")
            continue
        lines.append(
            f"| {pt.name} | {c.piles} | {c.grains} | {c.core_hours:.3g} | "
            f"{c.core_seconds_per_pile:.4g} | {1e3 * c.seconds / c.grains:.3g} | "
            f"{_num(c.piles_per_hour())} | {c.wall_seconds / 3600:.3g} | "
            f"{', '.join(sorted(c.backends))} |"
        )
    bad = sum(c.unreadable for c in costs.values())
    total = sum(c.core_hours for c in costs.values())
    lines += ["", f"In all: {total:.3g} core-hours of growth."]
    gpu = sorted({b for c in costs.values() for b in c.backends if b.split()[0] in GPU_ARCHS})
    if gpu:
        lines.append(
            f"Piles grown on a GPU ({', '.join(gpu)}): their seconds count as one core each."
        )
    elif any(c.piles for c in costs.values()):
        lines.append("No pile of this campaign grew on a GPU.")
    if bad:
        lines.append(f"{bad} finished piles had an unreadable log and are not counted.")
    return [*lines, ""]


def _short_lines(short: list[Shortfall]) -> list[str]:
    lines = [
        "## Still short of the paper's scale",
        "",
        "| what | N | piles | needed | short | pile-grains short | core-hours | "
        f"hours on {WORKERS} workers | needed from | cost from |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for s in short:
        lines.append(
            f"| {s.name} | {s.n} | {s.have} | {s.needed} | {s.short} | {s.pile_grains} | "
            f"{_num(s.core_hours)} | {_num(s.core_hours / WORKERS)} | {s.basis_piles} | "
            f"{s.basis_cost} |"
        )
    issue = [s for s in short if not s.name.startswith("the paper's own")]
    piles = sum(s.short for s in issue)
    grains = sum(s.pile_grains for s in issue)
    hours = sum(s.core_hours for s in issue if s.short)
    unknown = [s.name for s in issue if s.short and not np.isfinite(s.core_hours)]
    capped = [s.name for s in issue if s.basis_piles.startswith("pile cap met")]
    if piles == 0:
        text = "Every point of the issue has met its rule."
        if capped:
            text += (
                " At the pile cap with the error still above the target (no verdict "
                "without more piles than the cap): " + ", ".join(capped) + "."
            )
    else:
        text = (
            f"The issue's points still need {piles} piles ({grains} pile-grains)"
            + (
                f", about {hours:.3g} core-hours ({hours / WORKERS:.3g} hours on {WORKERS} "
                "workers) at the measured speed"
                if np.isfinite(hours) and not unknown
                else "; their cost is unknown until a pile has been timed"
            )
            + "."
        )
    text += (
        " The paper's own ensembles (718, 1123 and 555 realizations at mu = 0.01, 0.1, 1) are"
        " its stress-field piles, which its caption depths put near N = 430-760 with this"
        " model, not at N = 4000: `taichipile figures --scale stress` grows them"
        " (docs/figures/stress)."
    )
    return [*lines, "", text, ""]


def write_report(
    root: str | Path,
    out: str | Path,
    points: tuple[PaperPoint, ...] = POINTS,
    dpi: float = 110,
) -> Path:
    """Write ``out/report.md`` and its figures for the paper-scale campaign in ``root``
    (its summary as aggregated last, its index and recordings for the cost)."""
    root, out = Path(root), Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data, why = _load(root)
    st = statuses(data, points)
    n_tan = next((p.n for p in points if p.statistic is None), paper.PADE_N)
    pade = pade_rows(data, n_tan)
    figures = _figures(data, st, pade, points, out, dpi)
    text = render(root, data, why, st, point_costs(root, points), pade, figures, points)
    path = out / "report.md"
    tmp = path.with_name(".report.md.tmp")
    tmp.write_text(text)
    tmp.replace(path)
    return path
