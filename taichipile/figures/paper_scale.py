"""The paper's scale, point by point: each point grown in batches until its statistic's
error bar reaches a target (or a pile cap), in one campaign directory that every step
extends, so that the work spans as many runs (and machines) as it needs.

The points are issue 11's (:data:`.scales.POINTS`, in its order): the base-pressure dip
at N = 4000 (mu = 1, mu = 0.1, mu = 1 with mu_f = 4), until the dip's standard error is
below 0.07 or 150 piles; then tan(phi) at N = 3000 for eight mu, 8 piles each (the Pade
law at the paper's own N). Seeds follow :mod:`.scales` (disjoint between sizes).

The report (:func:`write_report`) may read several campaign roots (the like-for-like
campaigns that regrow these points, say): each point from the first root that holds it
in the default reading (:meth:`.scales.PaperPoint.holds`), its dip the layout-free one
(:mod:`.quantities.paper_points`).

>>> [p.name for p in POINTS][:3]
['dip mu=1 N=4000', 'dip mu=0.1 N=4000', 'dip mu=1 mu_f=4 N=4000']
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .scales import PAPER_CAMPAIGN_NAME as CAMPAIGN_NAME
from .scales import PAPER_PROTOCOL as PROTOCOL
from .scales import POINTS, TAN_MUS, PaperPoint
from .scales import points_campaign_dict as campaign_dict

__all__ = [
    "CAMPAIGN_NAME",
    "POINTS",
    "PROTOCOL",
    "TAN_MUS",
    "PaperPoint",
    "campaign_dict",
    "dip_of",
    "run_points",
    "write_report",
]


@dataclass
class PointOutcome:
    name: str
    piles: int
    value: float = float("nan")
    err: float = float("nan")
    reason: str = ""


@dataclass
class PaperScaleResult:
    outcomes: list[PointOutcome] = field(default_factory=list)


def _campaign(points: tuple[PaperPoint, ...], done: dict[str, int]):
    from ..ensemble import Campaign

    return Campaign.from_dict(campaign_dict(points, done))


def write_report(
    root: str | Path | Sequence[str | Path],
    out: str | Path,
    points: tuple[PaperPoint, ...] = POINTS,
    dpi: float = 110,
    aggregate: bool = True,
    readings: str | Path | None = None,
) -> Path:
    """``out/report.md`` and its figures from the campaign in ``root`` (or the campaigns
    of several roots: each point from the first that holds it in the default reading):
    every point's piles, root, statistic, verdict and cost, and what is still short (the
    scale's quantities, :func:`.report.write_points_report`). With ``aggregate`` each
    root's finished piles are first folded into its summary (incremental).
    ``readings``: see :func:`.report.write_points_report`."""
    from ..ensemble.index import Index
    from .report import _roots, write_points_report

    roots = _roots(root)
    if aggregate:
        from ..ensemble import aggregate as fold

        for r in roots:
            if Index.exists(r):
                fold(r)
    return write_points_report(roots, out, points, dpi, readings=readings)


def dip_of(root: Path, point: PaperPoint) -> tuple[float, float]:
    """The point's layout-free dip (depth, standard error over piles) from the campaign's
    summary, the report's statistic (:func:`.quantities.paper_points.dip_reading`)."""
    from . import extract as ex
    from .quantities.paper_points import NOT_KEPT, dip_reading, find_point

    sp = find_point(ex.load(root), point)
    if sp is None:
        raise ValueError(f"{point.name}: not in the summary of {root}")
    d = dip_reading(sp, point)
    if d is None:
        raise ValueError(f"{point.name}: {NOT_KEPT}")
    return d.value, d.err


def run_points(
    root: str | Path,
    points: tuple[PaperPoint, ...] = POINTS,
    *,
    run: Callable[..., Any] | None = None,
    aggregate: Callable[..., Any] | None = None,
    statistic: Callable[[Path, PaperPoint], tuple[float, float]] = dip_of,
    on_point: Callable[[PointOutcome], None] | None = None,
    **run_kwargs: Any,
) -> PaperScaleResult:
    """Grow the points in order, each in batches until its statistic's error bar is below
    its target or it reaches its pile cap; every batch extends one campaign in ``root``
    (rerunning resumes where the last run stopped: finished piles are kept)."""
    from .. import ensemble as ens

    run = run or ens.run_campaign
    aggregate = aggregate or ens.aggregate
    root = Path(root)
    done: dict[str, int] = {}
    result = PaperScaleResult()
    for point in points:
        done[point.name] = 0
        while True:
            done[point.name] = min(done[point.name] + point.batch, point.max_piles)
            res = run(_campaign(points, done), root, **run_kwargs)
            if not getattr(res, "ok", True):
                raise RuntimeError(f"{point.name}: some piles failed; see {root}/index.json")
            out = PointOutcome(point.name, done[point.name])
            if point.statistic is None:
                out.reason = f"{point.max_piles} piles, as planned"
                break
            aggregate(root)
            out.value, out.err = statistic(root, point)
            if out.err < point.target_err:
                out.reason = f"error {out.err:.3g} below the target {point.target_err:g}"
                break
            if done[point.name] >= point.max_piles:
                out.reason = f"pile cap {point.max_piles} reached, error {out.err:.3g}"
                break
        result.outcomes.append(out)
        if on_point is not None:
            on_point(out)
    return result
