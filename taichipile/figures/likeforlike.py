"""The like-for-like report's sections on the paper's base-pressure size and on roughness
(issue 22 sections 3 and 4), as markdown lines and figures.

* **The dip at N = 4000**: the layout-free dip (:mod:`taichipile.analysis.smoothdip`) of
  every model point (mu, mu_f) and reading at N = paper.BASE_PRESSURE_N, the points and
  readings a campaign asks for that have no piles yet, one verdict per point (the
  default reading against no dip, with the systematic over the point's readings), the
  cost, and the folded profiles with their bands.
* **Growth roughness**: the floored fit W^2 = sigma_0^2 + A^2 L^(2 alpha) of the pooled
  growth W(L) of every point and reading (:func:`taichipile.analysis.roughness.
  growth_exponent`), alpha against the paper's only over a decade of L, and the local
  slopes drawn.

The numbers come from :mod:`taichipile.analysis.likeforlike`; this module formats them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .. import paper
from .._io import atomic_output
from ..analysis import likeforlike as lfl
from ..analysis.basepressure import DIP_WINDOW
from ..analysis.roughness import (
    GROWTH_FIT_FROM,
    LOCAL_SLOPE_STEP,
    MIN_DECADES,
    MIN_GROWTH_PILES,
)
from ..analysis.smoothdip import KERNEL_SIGMA, UPPER_Z
from ..analysis.systematics import Reading, judged, systematic
from ..render import style
from .growth_text import growth_cells as roughness_cells

BIG_N = paper.BASE_PRESSURE_N  # figs. basep, Nc, muf of the paper

#: planned piles: (model point, reading key) -> piles a campaign asks for
Plan = Mapping[tuple[lfl.ModelPoint, tuple], int]


def fmt(v: float, e: float) -> str:
    """A value with its error, to the error's second significant digit.

    >>> fmt(0.12345, 0.0123), fmt(0.5, float("nan"))
    ('0.123 ± 0.012', '0.5000')
    """
    if not math.isfinite(e) or e <= 0:
        return f"{v:.4f}"
    digits = max(0, 1 - int(math.floor(math.log10(e))))
    return f"{v:.{digits}f} ± {e:.{digits}f}"


def dip_text(r: Reading) -> str:
    """One reading's layout-free dip in words: seen (beyond 2 errors), a peak at the axis,
    or not seen with the one-sided 95% upper bound on its depth."""
    sig = r.value / r.err if r.err > 0 else math.nan
    if not math.isfinite(sig):
        return "one pile: no error bar"
    if sig > 2:
        return f"dip seen ({sig:.1f}σ)"
    if sig < -2:
        return f"no dip: the pressure peaks at the axis ({sig:.1f}σ)"
    bound = max(r.value, 0) + UPPER_Z * r.err
    return f"no dip seen ({sig:+.1f}σ): depth < {bound:.3f} (95%)"


def _point_cell(pt: lfl.ModelPoint) -> str:
    return lfl.model_name(pt[0], pt[1])


def _plan_points(plan: Plan, n: int) -> set[lfl.ModelPoint]:
    return {pt for pt, _ in plan if pt[2] == n}


def dip_point_verdict(by: Mapping[tuple, Reading]) -> str:
    """The point's verdict: the default reading's dip against none (0), with the
    systematic over the point's other readings (the one verdict rule: 'seen' only
    beyond 2 statistical and 2 systematic errors)."""
    d = by.get(lfl.DEFAULT_READING)
    if d is None or not math.isfinite(d.err):
        return "no verdict yet: FIRE on the gripping floor has fewer than 2 piles"
    others = [by[k] for k in sorted(by) if k != lfl.DEFAULT_READING and math.isfinite(by[k].err)]
    s = systematic(d, others)
    v = judged(s, 0.0, 0.0)
    if v.above:
        word = "**dip seen**"
    elif v.below:
        word = "**no dip**: the pressure peaks at the axis"
    else:
        word = (
            f"**no dip beyond the errors** (depth < {max(d.value, 0) + UPPER_Z * d.err:.3f}, 95%)"
        )
    sysx = "no other reading measured: no systematic"
    if others:
        shift = s.largest.value - d.value
        sysx = f"systematic ± {s.error:.3f} ({s.largest.name}: {shift:+.3f})"
    seen = [r.name for r in [d, *others] if r.value > 2 * r.err]
    unseen = [r.name for r in [d, *others] if r.value <= 2 * r.err]
    if not seen:
        per = f"not seen under any reading measured ({', '.join(unseen)})"
    elif not unseen:
        per = f"seen under every reading ({', '.join(seen)})"
    else:
        per = f"seen under {', '.join(seen)}; not under {', '.join(unseen)}"
    return f"{word}: depth {fmt(d.value, d.err)} (against none: {v.text}); {sysx}; {per}"


def dip_lines(rows: list[dict], plan: Plan, plan_names: list[str], figure: Path | None):
    """The N = BIG_N dip section."""
    pts = lfl.model_points(rows, "dip_smooth", n=BIG_N)
    allpts = sorted(set(pts) | _plan_points(plan, BIG_N), key=lfl.point_order)
    asked = ", ".join(f"`{p}`" for p in plan_names) or "no campaign named (--plan)"
    out = [
        f"## The dip at N = {BIG_N} (issue 22 section 3)",
        "",
        f"The layout-free dip above at the paper's base-pressure size, for every point and "
        f"reading with piles or asked for ({asked}). A floor friction μ_f other than the "
        "paper's 2 μ is a different model: its own point (and no table above holds it). "
        "Per point the verdict is FIRE on the gripping floor against no dip (0), with the "
        "systematic over the point's other readings (their largest shift): 'dip seen' "
        "only beyond 2 statistical and 2 systematic errors.",
        "",
    ]
    if not allpts:
        return [*out, f"No pile at N = {BIG_N} yet, and no campaign asks for one.", ""]
    out += [
        "| point | reading | piles (asked) | layout-free dip | verdict |",
        "| --- | --- | --- | --- | --- |",
    ]
    verdicts = []
    for pt in allpts:
        by = pts.get(pt, {})
        keys = sorted(set(by) | {k for p, k in plan if p == pt})
        for k in keys:
            want = plan.get((pt, k))
            asked_cell = f" ({want})" if want else ""
            r = by.get(k)
            if r is None:
                out.append(
                    f"| {_point_cell(pt)} | {lfl.reading_name(*k)} | 0{asked_cell} | - | "
                    f"no piles yet ({want or 0} asked) |"
                )
                continue
            out.append(
                f"| {_point_cell(pt)} | {r.name} | {r.count}{asked_cell} | "
                f"{fmt(r.value, r.err)} | {dip_text(r)} |"
            )
        text = dip_point_verdict(by) if by else f"no piles yet ({sum_asked(plan, pt)} asked)"
        verdicts.append(f"- {_point_cell(pt)}, N = {pt[2]}: {text}.")
    out += ["", "Verdicts, one per point:", "", *verdicts, ""]
    if figure is not None:
        out += [
            f"![the folded layout-free base pressure at N = {BIG_N}, mean ± s.e. over piles]"
            f"({figure.name})",
            "",
        ]
    return out


def sum_asked(plan: Plan, pt: lfl.ModelPoint) -> int:
    return sum(v for (p, _), v in plan.items() if p == pt)


def cost_lines(rows: list[dict], plan: Plan) -> list[str]:
    """Core-hours per point and reading at N = BIG_N: spent, and the whole campaign's at
    the mean cost per pile so far."""
    spent: dict[tuple, list[float]] = {}
    for r in rows:
        if int(r["n"]) == BIG_N:
            spent.setdefault((lfl.model_point(r), lfl.row_reading(r)), []).append(r["seconds"])
    keys = sorted(set(spent) | {k for k in plan if k[0][2] == BIG_N}, key=_cost_order)
    if not keys:
        return []
    out = [
        f"Cost of the N = {BIG_N} points (relaxation seconds summed per pile, one thread per "
        "pile, on cores shared with other work: upper bounds), and of the piles asked for at "
        "the mean cost per pile so far:",
        "",
        "| point | reading | piles (asked) | core-hours | core-s per pile | "
        "core-hours for the piles asked |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    total = [0, 0, 0.0, 0.0, 0]  # piles, asked, seconds, projected seconds, unpriced asked
    for pt, k in keys:
        sec = spent.get((pt, k), [])
        want = plan.get((pt, k))
        per = sum(sec) / len(sec) if sec else math.nan
        whole = f"{want * per / 3600:.1f}" if want and sec else "-"
        out.append(
            f"| {_point_cell(pt)} | {lfl.reading_name(*k)} | {len(sec)}"
            f"{f' ({want})' if want else ''} | {sum(sec) / 3600:.2f} | "
            f"{'-' if not sec else f'{per:.0f}'} | {whole} |"
        )
        total[0] += len(sec)
        total[1] += want or 0
        total[2] += sum(sec)
        if want and sec:
            total[3] += want * per
        elif want:
            total[4] += want
    unpriced = f" + {total[4]} piles not priced yet" if total[4] else ""
    out.append(
        f"| all | | {total[0]} ({total[1]}) | {total[2] / 3600:.2f} | | "
        f"{total[3] / 3600:.1f}{unpriced} |"
    )
    return [*out, ""]


def _cost_order(key):
    pt, k = key
    return (lfl.point_order(pt), k)


def profile_figure(rows: list[dict], profiles: Mapping[str, np.ndarray], path: Path) -> Path | None:
    """The folded layout-free profiles at N = BIG_N: one panel per point, one curve per
    reading (mean ± s.e. over piles as a band), the dip window shaded."""
    groups: dict[lfl.ModelPoint, dict[tuple, list[np.ndarray]]] = {}
    for r in rows:
        prof = profiles.get(lfl.pile_id(r))
        if prof is not None and int(r["n"]) == BIG_N:
            groups.setdefault(lfl.model_point(r), {}).setdefault(lfl.row_reading(r), []).append(
                prof
            )
    if not groups:
        return None
    pts = sorted(groups, key=lfl.point_order)
    fig = style.figure(max(7.0, 4.6 * len(pts)), 4.0)
    axes = fig.subplots(1, len(pts), squeeze=False)[0]
    lo, hi = DIP_WINDOW
    for ax, pt in zip(axes, pts):
        ax.axvspan(lo, hi, color="0.92", label="dip window")
        for j, (k, profs) in enumerate(sorted(groups[pt].items())):
            a = np.array(profs)
            m = a.mean(axis=0)
            e = a.std(axis=0, ddof=1) / math.sqrt(len(a)) if len(a) > 1 else 0 * m
            colour = f"C{j}"
            ax.plot(
                lfl.PROFILE_U, m, lw=1.3, color=colour, label=f"{lfl.reading_name(*k)} ({len(a)})"
            )
            ax.fill_between(lfl.PROFILE_U, m - e, m + e, color=colour, alpha=0.3, lw=0)
        ax.set_xlim(0, 1)
        ax.set_xlabel("x / x_max (distance from the axis)")
        ax.set_ylabel("p / (M g / 2 x_max)")
        ax.grid(alpha=0.3)
        style.title(ax, f"{_point_cell(pt)}, N = {pt[2]}")
        ax.legend(loc="lower left", fontsize=style.LEGEND_SIZE)
    style.suptitle(
        fig,
        f"Folded base pressure, each floor force spread by a Gaussian of σ = {KERNEL_SIGMA:g} λ "
        "(band: ± s.e. over piles; piles in brackets)",
    )
    with atomic_output(path) as tmp:
        fig.savefig(tmp, dpi=130, format="png")
    return path


# ----------------------------------------------------------------- growth roughness


def _alpha_ref(mu: float) -> str:
    q = paper.roughness_alpha(mu)
    return q.text if q is not None else "none printed"


def growth_point_text(by, mu: float) -> str:
    """A point's roughness verdict in words (:func:`lfl.growth_point_verdict`)."""
    d = by.get(lfl.DEFAULT_READING)
    got = lfl.growth_point_verdict(by, mu)
    if got is None:
        if d is None:
            return "no verdict: no pile of FIRE on the gripping floor here"
        if d.span >= MIN_DECADES and d.piles < MIN_GROWTH_PILES:
            return (
                f"no verdict yet: L spans {d.span:.2f} decades, but {d.piles} of FIRE on the "
                f"gripping floor give no error over piles ({MIN_GROWTH_PILES} needed)"
            )
        return f"**not measurable at this N** (L spans {d.span:.2f} decades over {d.piles} piles)"
    v, s = got
    ref = paper.roughness_alpha(mu)
    alpha = fmt(d.alpha, d.err)
    if ref is None:
        return f"α = {alpha}; the paper prints no α at this μ"
    sysx = "no other reading spans a decade: no systematic"
    if s.others:
        sysx = f"systematic ± {s.error:.3f} ({s.largest.name}: {s.largest.value - d.alpha:+.3f})"
    return f"α = {alpha} against {ref.text}: {v.text}; {sysx}"


def roughness_lines(growth, figure: Path | None) -> list[str]:
    """The growth roughness section: one row per point and reading with growth states."""
    out = [
        "## Growth roughness with a fitted grain-scale floor (issue 22 section 4)",
        "",
        "W is the rms distance of the surface grains from their flank's straight line and L "
        "the flank length, at every growth state of each pile (`analysis.roughness."
        "growth_table`); W(L) is pooled over piles state by state (mean ± s.e.). The fit "
        "W² = σ_0² + A² L^(2α) takes the grain-scale noise floor σ_0 as a fitted term, "
        "weighted by each state's spread over piles averaged over 0.1 decade of L, over "
        f"the range fixed in advance for every N: the states with L ≥ {GROWTH_FIT_FROM:g} of "
        "the final pile's flank length. α's error is a jackknife over piles (the states of "
        "one pile grow from each other, so the fit's own error and χ², which treat them as "
        f"independent, are not used). A verdict against the paper's α needs at least "
        f"{MIN_DECADES:g} decade of L in that range and 3 piles; below that the row reads "
        "'not measurable at this N' with the span it had.",
        "",
    ]
    if not growth:
        return [*out, "No pile has growth states.", ""]
    out += [
        "| point | reading | piles | L range used [λ] | σ_0 [λ] | α (jackknife) | paper's α | "
        "verdict |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for pt, by in growth.items():
        for k, g in by.items():
            rng, s0, alpha, text = roughness_cells(g, pt[0])
            out.append(
                f"| {_point_cell(pt)}, N = {pt[2]} | {lfl.reading_name(*k)} | {g.piles} | {rng} | "
                f"{s0} | {alpha} | {_alpha_ref(pt[0])} | {text} |"
            )
    out += [
        "",
        "Verdicts, one per point: FIRE on the gripping floor against the paper's α, with "
        "the systematic over the point's other readings whose fits span a decade:",
        "",
        *(
            f"- {_point_cell(pt)}, N = {pt[2]}: {growth_point_text(by, pt[0])}."
            for pt, by in growth.items()
        ),
        "",
    ]
    if figure is not None:
        out += [
            f"![growth W(L) with the floored fit, and the local slopes d ln W / d ln L between "
            f"bins of {LOCAL_SLOPE_STEP:g} decades (mean ± s.e. over piles)]({figure.name})",
            "",
        ]
    return out


def figure_points(growth) -> dict:
    """The points the roughness figure draws: those at N = BIG_N, else at the largest N,
    among the readings with an error bar over piles (MIN_GROWTH_PILES piles or more)."""
    kept = {
        pt: {k: g for k, g in by.items() if g.piles >= MIN_GROWTH_PILES}
        for pt, by in growth.items()
    }
    kept = {pt: by for pt, by in kept.items() if by}
    if not kept:
        return {}
    ns = {pt[2] for pt in kept}
    n = BIG_N if BIG_N in ns else max(ns)
    return {pt: by for pt, by in kept.items() if pt[2] == n}


def roughness_figure(growth, path: Path) -> Path | None:
    """W(L) over growth (top) and its local slopes (bottom), one column per point, one
    colour per reading; the floored fit over its range, the model's local slope and the
    paper's alpha dashed."""
    pts = figure_points(growth)
    if not pts:
        return None
    fig = style.figure(max(7.0, 4.6 * len(pts)), 7.0)
    axes = fig.subplots(2, len(pts), squeeze=False)
    from matplotlib.ticker import MaxNLocator

    from .plots import plain_log

    for col, (pt, by) in enumerate(pts.items()):
        top, bottom = axes[0, col], axes[1, col]
        for j, (k, g) in enumerate(by.items()):
            c = f"C{j}"
            p = g.pooled
            ok = np.isfinite(p.W_err)
            name = f"{lfl.reading_name(*k)} ({g.piles})"
            top.plot(p.L, p.W, ".", ms=2.5, color=c, label=name)
            top.fill_between(
                p.L[ok], (p.W - p.W_err)[ok], (p.W + p.W_err)[ok], color=c, alpha=0.25, lw=0
            )
            if g.fit is not None:
                Ls = np.geomspace(*g.fit.L_range, 60)
                alpha = fmt(g.fit.alpha, g.err) if math.isfinite(g.err) else f"{g.fit.alpha:.3f}"
                top.plot(Ls, g.fit(Ls), "-", lw=1.0, color=c, label=f"floored fit: α = {alpha}")
                bottom.plot(Ls, g.model_slope(Ls), "-", lw=1.0, color=c)
                top.axvline(g.fit.L_range[0], color=c, lw=0.6, ls=":")
            if len(g.slope):
                bottom.errorbar(
                    g.slope_L, g.slope, g.slope_err, fmt="o", ms=3, capsize=2, color=c, label=name
                )
        ref = paper.roughness_alpha(pt[0])
        if ref is not None:
            bottom.axhline(ref.value, color="0.3", ls="--", lw=1, label=f"paper's α = {ref.text}")
        top.set_xscale("log")
        top.set_yscale("log")
        plain_log(top)
        top.yaxis.set_major_locator(MaxNLocator(nbins=6))  # W spans less than a decade
        top.set_xlabel("flank length L [λ]")
        top.set_ylabel("surface width W [λ]")
        top.grid(alpha=0.3, which="both")
        style.title(top, f"{_point_cell(pt)}, N = {pt[2]}: W(L) over growth")
        top.legend(fontsize=style.LEGEND_SIZE - 1, loc="upper left")
        bottom.set_xscale("log")
        plain_log(bottom, "x")
        bottom.set_xlim(top.get_xlim())
        bottom.set_xlabel("flank length L [λ]")
        bottom.set_ylabel("local slope d ln W / d ln L")
        bottom.grid(alpha=0.3, which="both")
        style.title(bottom, f"local slopes, {LOCAL_SLOPE_STEP:g}-decade bins (fit's: line)")
        bottom.legend(fontsize=style.LEGEND_SIZE - 1, loc="best")
    style.suptitle(fig, "Growth W(L): W² = σ_0² + A² L^(2α) fitted right of the dotted line")
    with atomic_output(path) as tmp:
        fig.savefig(tmp, dpi=130, format="png")
    return path
