"""The markdown report: every measured number of the campaign next to the paper's.

The rows and the discussion come from the quantity modules of :mod:`.registry`, in its
order (:func:`comparisons`); :func:`write_report` renders them with the figures and the
points table. What the rows share (:class:`~.rows.Row`, :func:`~.rows.fmt`, the verdict)
is in :mod:`.rows`. Every number comes from the summary; the paper's are quoted from its
text (``taichipile.paper``) with the precision it gives them (``2.5`` is read as
2.5 +- 0.05), and a row is *consistent* when the two differ by less than twice the
combined uncertainty (:func:`taichipile.analysis.verdict`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from .. import paper
from ..analysis.smoothdip import KERNEL_SIGMA
from . import cost
from . import extract as ex
from .extract import Data, campaign_text
from .rows import FAILURES, Row, fmt, unavailable
from .scales import PAPER_PROTOCOL, POINTS, PaperPoint


@dataclass
class Comparison:
    rows: list[Row]
    discussion: list[str]


def comparisons(data: Data) -> Comparison:
    """All the rows and the discussion for one campaign: every quantity of the registry
    in its order (see ``registry.ROW_LABELS``)."""
    from .registry import QUANTITIES

    def why(e: BaseException) -> str:
        return str(e) if isinstance(e, ex.Unavailable) else f"{type(e).__name__}: {e}"

    rows: list[Row] = []
    disc: list[str] = []
    for q in QUANTITIES:
        try:
            rows += q.rows(data)
        except FAILURES as e:
            rows.append(unavailable(q.NAME, "-", why(e)))
        try:
            disc += q.discussion(data)
        except FAILURES as e:
            disc.append(f"({q.NAME}: no discussion, {why(e)})")
    return Comparison(rows, disc)


# --------------------------------------------------------------------------- writing
def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def render_markdown(
    data: Data,
    comp: Comparison,
    figures: dict[str, str],
    scale: str,
    timings: dict[str, float] | None = None,
) -> str:
    s = data.summary
    lines = [
        f"# taichipile against the paper: campaign `{data.label}` (scale `{scale}`)",
        "",
        f"Generated {time.strftime('%Y-%m-%d %H:%M', time.localtime())} by "
        f"`taichipile figures --scale {scale}` from `{campaign_text(data.root)}/summary.h5` "
        f"(updated {time.strftime('%Y-%m-%d %H:%M', time.localtime(s.updated))}): "
        f"{data.n_piles()} piles in {len(data.all_points())} parameter points"
        + (
            f", {len(s.skipped)} recordings skipped (not measurable: listed at the end)"
            if s.skipped
            else ""
        )
        + ". Every measured number below comes from that summary; the paper's are quoted from "
        "its text. Errors are one standard error over piles (fits: one standard deviation of "
        "the fitted parameter). A row is *consistent* when the two differ by less than twice "
        "the combined uncertainty, the paper's read as half a unit of its last quoted digit.",
        "",
    ]
    from .registry import caveats

    try:
        lines += [part for line in caveats(data) for part in (line, "")]  # paragraphs
    except FAILURES as e:
        lines += [f"(caveats: none drawn, {type(e).__name__}: {e})", ""]
    gt = cost.growth_time(data)
    if gt is not None:
        lines += [
            f"Growth (from the campaign index): {gt['piles']:.0f} piles, "
            f"{gt['pile_seconds'] / 3600:.2f} pile-hours, {gt['span'] / 60:.0f} min from the "
            "first start to the last finish.",
            "",
        ]
    if timings:
        lines += [
            "This run: " + ", ".join(f"{k} {v:.0f} s" for k, v in timings.items()) + ".",
            "",
        ]
    lines += [
        "## Measured against the paper",
        "",
        "| quantity | paper | measured | from | verdict |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in comp.rows:
        lines.append(
            f"| {_cell(r.label)} | {_cell(r.paper)} | {_cell(r.measured)} | {_cell(r.source)} | "
            f"{_cell(r.verdict)} |"
        )
    lines += ["", "## Where the numbers differ, and what the data say about why", ""]
    lines += [f"- {d}" for d in comp.discussion]
    lines += ["", "## Figures", ""]
    for name, status in figures.items():
        if status == "ok":
            lines += [f"### {name}", "", f"![{name}]({name}.png)", ""]
        else:
            lines += [f"### {name}", "", f"Not drawn: {status}", ""]
    lines += [
        "## Parameter points",
        "",
        "| family | mu | N | mu_f | piles | tan phi | point |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in ex.describe_points(data):
        lines.append(
            f"| {r['family']} | {r['mu']:g} | {r['n']} | {r['mu_f']:g} | {r['piles']} | "
            f"{fmt(r['tan_phi'], r['tan_phi_err'])} | `{r['point']}` |"
        )
    if s.skipped:
        lines += ["", "Skipped recordings:", ""]
        lines += [f"- `{k}`: {_cell(v)}" for k, v in sorted(s.skipped.items())]
    lines.append("")
    return "\n".join(lines)


def _write(path: Path, text: str) -> Path:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    tmp.replace(path)
    return path


def write_report(
    data: Data,
    out: Path,
    figures: dict[str, str],
    scale: str,
    timings: dict[str, float] | None = None,
) -> Path:
    comp = comparisons(data)
    return _write(Path(out) / "report.md", render_markdown(data, comp, figures, scale, timings))


# --------------------------------------------------------------------------- points layout
def _load(root: Path) -> tuple[Data | None, str]:
    try:
        return ex.load(root), ""
    except FileNotFoundError:
        return None, f"no summary in {campaign_text(root)} (nothing aggregated yet)"
    except ex.Unavailable as e:
        return None, str(e)


def _draw_points_figures(ctx, quantities, out: Path, dpi: float) -> None:
    from . import plots

    label = ctx.data.label if ctx.data is not None else "(no summary)"
    for q in quantities:
        for name, job in q.figures(ctx).items():
            try:
                job(out / f"{name}.png", dpi)
                ctx.status[name] = "ok"
            except (ex.Unavailable, ValueError, RuntimeError) as e:
                ctx.status[name] = str(e)
                plots.placeholder(out / f"{name}.png", name, str(e), label, dpi)


def render_points(ctx, quantities, costs: dict[str, cost.PointCost]) -> str:
    """The paper scale's report: its header, each quantity's section in the scale's
    order, then the cost of each point and what is still short (:mod:`.cost`)."""
    from .quantities import paper_points

    st, points = paper_points.of(ctx), ctx.points
    total = sum(s.piles for s in st.values())
    roots = ", ".join(f"`{campaign_text(src.root)}`" for src in ctx.sources)
    have = [src for src in ctx.sources if src.data is not None]
    lines = [
        "# The paper's scale (issue 11): base pressure at N = 4000, tan(phi) at N = 3000",
        "",
        f"Generated {time.strftime('%Y-%m-%d %H:%M', time.localtime())} by "
        f"`taichipile figures --scale paper` from {roots or 'no campaign'}: "
        + (
            f"{total} piles in the summaries over {sum(s.piles > 0 for s in st.values())} of "
            f"the {len(points)} points, each point from the first of these roots that holds "
            "it in the default reading (FIRE, gripping floor, the paper's size order, the "
            f"{PAPER_PROTOCOL} protocol; a campaign's controls are not taken for it)."
            if have
            else f"{ctx.why_none}; no point has piles in a summary."
        )
        + (f" Also: {ctx.why_none}." if have and len(have) < len(ctx.sources) else ""),
        "Errors are one standard error over piles. The dip is the layout-free dip: each "
        f"floor grain's force spread by a Gaussian of \u03c3 = {KERNEL_SIGMA:g} \u03bb (no "
        "cell edge anywhere), folded about the axis, the mean over 0.05-0.25 x_max minus "
        "the value at the axis, in M g/(2 x_max), averaged over piles; it is judged as the "
        "like-for-like report judges it: 'dip seen' only beyond 2 statistical and 2 "
        "systematic errors (the systematic the largest shift of another reading at the "
        "point, where --readings has one), else the one-sided 95% upper bound on its "
        "depth. tan(phi) is compared with the paper's law at the "
        f"same N (eq. pade at N = {paper.PADE_N} with its printed precision).",
        "",
    ]
    for q in quantities:
        lines += q.section(ctx)
    behind = {k: c.piles - st[k].piles for k, c in costs.items() if c.piles > st[k].piles}
    if behind:
        lines += [
            "The index holds finished piles that the summary does not ("
            + ", ".join(f"{k}: {v}" for k, v in behind.items())
            + "): aggregate the campaign and write the report again.",
            "",
        ]
    lines += cost.cost_lines(costs, points)
    lines += cost.short_lines(cost.shortfalls(st, costs, points))
    lines.append("")
    return "\n".join(lines)


def _readings(path: str | Path | None) -> tuple[dict | None, dict | None]:
    """From a CSV of per-pile rows (None: no file): tan(phi) per (mu, N) and reading (the
    paper's model), and the layout-free dip per model point (mu, mu_f, N) and reading."""
    if path is None:
        return None, None
    import csv

    from .._io import input_problem
    from ..analysis import likeforlike as lfl

    why = input_problem(path)
    if why is not None:
        raise ValueError(f"readings {path}: {why}")
    with open(path, newline="") as f:
        rows = lfl.readings_only(list(csv.DictReader(f)))
    dips = lfl.model_points(
        [r for r in rows if r.get("dip_smooth") not in (None, "")], "dip_smooth"
    )
    return lfl.points(rows), dips


def _roots(root) -> list[Path]:
    """One campaign root or several, in the order they are searched."""
    if isinstance(root, (str, Path)):
        return [Path(root)]
    roots = [Path(r) for r in root]
    if not roots:
        raise ValueError("campaign roots: need at least one")
    return roots


def _point_costs(ctx, roots: list[Path], points) -> dict[str, cost.PointCost]:
    """Each point's cost from the index of the root it came from (a point no root holds:
    the first root whose index has finished piles of it)."""
    from .quantities import paper_points

    st = paper_points.of(ctx)
    per_root = {r: cost.point_costs(r, points) for r in roots}
    out = {}
    for p in points:
        src = st[p.name].source
        if src is not None:
            out[p.name] = per_root[src.root][p.name]
        else:
            out[p.name] = next(
                (c[p.name] for c in per_root.values() if c[p.name].piles), cost.PointCost()
            )
    return out


def write_points_report(
    root: str | Path | Sequence[str | Path],
    out: str | Path,
    points: tuple[PaperPoint, ...] = POINTS,
    dpi: float = 110,
    scale: str = "paper",
    readings: str | Path | None = None,
) -> Path:
    """Write ``out/report.md`` and its figures for the points campaigns in ``root`` (one
    root or several: each point is read from the first whose summary holds it in the
    default reading, its cost from that root's index and recordings): the quantities of
    ``scale`` (:data:`.scales.QUANTITIES`), each point's statistic, verdict and root, its
    cost and what is still short. ``readings``: a CSV of per-pile rows under the readings
    the paper leaves open (``apps/likeforlike.py collect``), whose spread is each
    tan(phi) and dip verdict's systematic."""
    from .quantities.paper_points import PointsContext, Source
    from .registry import quantities

    roots, out = _roots(root), Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sources = [Source(r, *_load(r)) for r in roots]
    tan, dips = _readings(readings)
    ctx = PointsContext(sources, tuple(points), readings=tan, dip_readings=dips)
    qs = quantities(scale)
    _draw_points_figures(ctx, qs, out, dpi)
    text = render_points(ctx, qs, _point_costs(ctx, roots, points))
    return _write(out / "report.md", text)
