"""What a campaign cost and what it still needs, in one place for every scale.

* :func:`growth_time`: piles done, summed attempt seconds and the span of the campaign's
  index (the report's "Growth" line);
* :class:`PointCost` / :func:`point_costs`: each point's finished piles, from their
  recordings (per-grain relaxation seconds times the pile's CPU threads);
* :class:`Shortfall` / :func:`shortfalls`: what each point still needs by its rule, and
  what that costs at the measured speed; :func:`cost_lines` and :func:`short_lines` the
  report's two tables;
* :func:`pile_seconds` / :func:`planned_cost`: the planning estimate of a campaign before
  any pile is timed (the stress ensembles' :data:`PILE_SECONDS`).

>>> piles_for(0.6, 0.07, cap=150)  # the issue's per-pile scatter at its target
74
>>> piles_for(2.0, 0.07, cap=150)  # more than the cap allows: the cap
150
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import paper
from .scales import STRESS_N, PaperPoint

#: the per-pile scatter of the size-matched dip the issue quotes [M g/(2 x_max)]; the
#: pile count of a point that has no scatter of its own yet is estimated from it
ISSUE_SCATTER = 0.6
WORKERS = 2  # piles per hour are quoted for this many single-threaded workers
COST_EXPONENT = 1.5  # a pile of N grains costs ~ N^1.5 (the ensemble runner's ETA model)
GPU_ARCHS = ("cuda", "vulkan", "metal", "opengl", "dx11", "gpu")  # Taichi's GPU backends
#: CPU seconds of one pile at N = 500 and N = 1000 (classic protocol, this machine;
#: issue 10): cost(N) = T_500 (N / 500)^x with x from the two
PILE_SECONDS = {500: 4.2, 1000: 19.0}


def pile_count(k: int) -> str:
    """ "1 pile", "2 piles"."""
    return f"{k} pile" if k == 1 else f"{k} piles"


def piles_for(scatter: float, target: float, cap: int) -> int:
    """Piles for a standard error ``scatter / sqrt(k)`` below ``target``, at most ``cap``."""
    if not (scatter > 0 and target > 0):
        raise ValueError(f"scatter={scatter!r}, target={target!r}: both must be > 0")
    return min(cap, math.ceil((scatter / target) ** 2))


def _index(data: Any):
    from ..ensemble.index import Index

    if "index" not in data.cache:
        try:
            data.cache["index"] = Index.load(data.root)
        except Exception:  # noqa: BLE001 - no index: the standard layout, no timings
            data.cache["index"] = None
    return data.cache["index"]


def growth_time(data: Any) -> dict[str, float] | None:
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


def pile_seconds(n: float) -> float:
    """CPU seconds to grow one pile of ``n`` grains, from :data:`PILE_SECONDS`."""
    (n0, t0), (n1, t1) = sorted(PILE_SECONDS.items())
    return t0 * (n / n0) ** (math.log(t1 / t0) / math.log(n1 / n0))


@dataclass(frozen=True)
class Cost:
    piles: int
    pile_grains: int
    core_hours: float


def planned_cost(grids: list[dict[str, Any]]) -> Cost:
    """Piles, pile-grains (sum of N over piles) and CPU core-hours of a campaign's grids
    (one N each, ``seeds`` piles), at :func:`pile_seconds`."""
    piles = sum(g["seeds"] for g in grids)
    grains = sum(g["seeds"] * g["n"][0] for g in grids)
    sec = sum(g["seeds"] * pile_seconds(g["n"][0]) for g in grids)
    return Cost(piles, grains, sec / 3600.0)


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
    """A pile of ``params`` is one of the point's (its grid and the default reading:
    :meth:`.scales.PaperPoint.holds`; a campaign's controls are not)."""
    return point.holds(params)


def point_costs(root: str | Path, points: tuple[PaperPoint, ...]) -> dict[str, PointCost]:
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
        return own.core_seconds_per_pile, f"measured over its {pile_count(own.piles)}"
    timed = [(sizes[k], c) for k, c in costs.items() if c.piles]
    if not timed:
        return float("nan"), "nothing timed yet"
    per = sum(c.core_seconds * (n / m) ** COST_EXPONENT for m, c in timed)
    k = sum(c.piles for _, c in timed)
    ns = ", ".join(str(m) for m in sorted({m for m, _ in timed}))
    return per / k, f"estimated from {pile_count(k)} at N = {ns}, carried by N^{COST_EXPONENT:g}"


def shortfalls(
    st: dict[str, Any], costs: dict[str, PointCost], points: tuple[PaperPoint, ...]
) -> list[Shortfall]:
    """One Shortfall per point of the issue. (The paper's own 718 / 1123 / 555
    realizations are its stress-field piles, near N = 430-760 by its caption depths, not
    N = 4000: they are the 'stress' scale, :mod:`.quantities.stress_ensembles`.)"""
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


def _num(v: float, digits: str = ".3g") -> str:
    return "n/a" if v is None or not np.isfinite(v) else format(v, digits)


def cost_lines(costs: dict[str, PointCost], points) -> list[str]:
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


def short_lines(short: list[Shortfall]) -> list[str]:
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
    counts = [str(k) for k in paper.STRESS_ENSEMBLES.values()]
    mus = ", ".join(f"{m:g}" for m in paper.STRESS_ENSEMBLES)
    text += (
        f" The paper's own ensembles ({', '.join(counts[:-1])} and {counts[-1]} realizations"
        f" at mu = {mus}) are its stress-field piles, which its caption depths put near"
        f" N = {min(STRESS_N.values())}-{max(STRESS_N.values())} with this model, not at"
        f" N = {paper.BASE_PRESSURE_N}: `taichipile figures --scale stress` grows them"
        " (docs/figures/stress)."
    )
    return [*lines, "", text, ""]
