"""How robust the conclusions are to the model's ambiguities (issue 10, section 3): the
mu sweep under each reading of the floor (``gripping``, the default, ``rolling``,
``fixed``), and the same piles relaxed by FIRE and by CG.

Variants are found in the summary: the points that differ from the standard ones only in
``floor`` (the floor study: the N with the most readings) or only in ``solver`` (the
solver study: the N with both solvers). Each conclusion of :data:`CONCLUSIONS` is judged
per variant from per-pile moments (Welch's test, :mod:`taichipile.analysis.robustness`;
the dip of :func:`taichipile.figures.quantities.dip.dip`). Figure ``robustness``; rows
``robustness: ...`` (every variant's tan(phi) and dip against the default's); the table
of which conclusions hold under all variants, and the caveat the report puts at its top
(:func:`caveat`).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import stats

from ... import paper
from ...analysis.robustness import MeanDifference, welch
from ...params import CG_ONLY, Params
from ...render import style
from .. import extract as ex
from ..extract import Data, Point, Unavailable
from ..plots import _save, plain_log
from ..rows import Row, fmt
from . import dip
from .angle import law_pull

NAME = "robustness"
ROW_LABELS = ("robustness",)
DEFAULTS = Params()
#: a pile "forms" when fewer than this share of its grains end on the floor
FLOOR_SHARE_MAX = 0.5
SMALL_MU = 0.1  # "no dip" is claimed at mu <= this


@dataclass(frozen=True)
class Study:
    """One ambiguity: its parameter, the N it is studied at, and per value its points by mu
    (the default value first)."""

    what: str  # "floor" or "solver"
    n: int
    variants: dict[str, dict[float, Point]]
    #: value -> mu -> (piles, reason) of finished piles the measures could not take (a
    #: pile that never formed: every grain on the floor), from the summary's skipped list
    unmeasured: dict[str, dict[float, tuple[int, str]]] = field(default_factory=dict)

    @property
    def default(self) -> str:
        return default_of(self.what)


def default_of(what: str) -> str:
    """The default value of the parameter ``what`` ('floor' or 'solver')."""
    return str(getattr(DEFAULTS.model, what, None) or getattr(DEFAULTS.relax, what))


def _rest_without(p: Point, key: str) -> tuple[str, str]:
    return _split_rest(json.loads(p.rest), key)


def _split_rest(rest: dict, key: str) -> tuple[str, str]:
    rest = dict(rest)
    value = rest.pop(key, None)
    if value is None:
        value = default_of(key)
    if key == "solver":  # the CG-only settings are part of the solver's reading
        cg = {k: rest.pop(k, None) for k in CG_ONLY}
        if value == "cg" and cg.get("cg_slip_restart") == "never":
            value = "cg-continued"
        if value.startswith("cg") and cg.get("cg_precondition") == "jacobi":
            value += "-jacobi"
    return json.dumps(rest, sort_keys=True), str(value)


def _skipped(data: Data) -> list[tuple[dict, str]]:
    """(flat parameters, reason) of every pile the summary skipped, from the index."""
    skipped = getattr(getattr(data, "summary", None), "skipped", None) or {}
    if not skipped:
        return []
    from ...ensemble.index import Index

    try:
        tasks = Index.load(data.root).tasks
    except Exception:  # noqa: BLE001 - no readable index: nothing to add
        return []
    return [
        (Params.from_kwargs(**tasks[name].overrides).flat(), why)
        for name, why in skipped.items()
        if name in tasks
    ]


def _unmeasured(data: Data, what: str, n: int, std_rest: str):
    """value -> mu -> (piles, reason) of the skipped piles of the study at ``n``."""
    out: dict[str, dict[float, tuple[int, str]]] = {}
    for flat, why in _skipped(data):
        rest = {k: v for k, v in flat.items() if k not in ("mu", "n", "mu_floor", "seed")}
        rest.pop("checkpoint_every", None)
        rest_json, value = _split_rest(rest, what)
        if rest_json != std_rest or int(flat["n"]) != n or flat["mu_floor"] is not None:
            continue
        mu = float(flat["mu"])
        count = out.setdefault(value, {}).get(mu, (0, ""))[0]
        out[value][mu] = (count + 1, why.split(": ", 2)[-1])
    return out


def study(data: Data, what: str) -> Study:
    """The study of ``what`` ('floor' or 'solver'): the N with the most values of it (the
    most points on a tie), the default's points kept at the mu the other values were grown
    at; Unavailable with fewer than two values at any N."""
    key = ("robustness", what)
    if key in data.cache:
        return data.cache[key]
    std_rest = _rest_without(next(iter(data.standard.values())), what)[0] if data.standard else None
    by_n: dict[int, dict[str, dict[float, Point]]] = {}
    for p in list(data.standard.values()) + list(data.other):
        rest, value = _rest_without(p, what)
        if rest != std_rest or p.explicit_mu_f:
            continue
        by_n.setdefault(p.n, {}).setdefault(value, {})[p.mu] = p
    if not by_n or max(len(v) for v in by_n.values()) < 2:
        raise Unavailable(f"no N with two or more values of {what!r} (the {what} study)")
    n = max(by_n, key=lambda k: (len(by_n[k]), sum(map(len, by_n[k].values())), k))
    default = default_of(what)
    groups = by_n[n]
    lost = _unmeasured(data, what, n, std_rest)
    for value in lost:
        groups.setdefault(value, {})
    order = sorted(groups, key=lambda v: (v != default, v))
    # like for like: the default only at the mu the other variants were grown at
    mus = {mu for v in order[1:] for mu in (*groups[v], *lost.get(v, {}))}
    if default in groups:
        groups[default] = {mu: p for mu, p in groups[default].items() if mu in mus}
    out = Study(what, n, {v: dict(sorted(groups[v].items())) for v in order}, lost)
    data.cache[key] = out
    return out


def studies(data: Data) -> list[Study]:
    out = []
    for what in ("floor", "solver"):
        try:
            out.append(study(data, what))
        except Unavailable:
            pass
    if not out:
        raise Unavailable("no floor or solver study in the campaign (section 3 of issue 10)")
    return out


# --------------------------------------------------------------------------- moments
def moment(p: Point, name: str) -> tuple[float, float, int]:
    s = p.summary
    return float(s.mean(name)), float(s.sem(name)), int(s.count(name))


def floor_share(p: Point) -> float:
    return moment(p, "floor_grains")[0] / p.n


def against_default(s: Study, value: str, mu: float, name: str) -> MeanDifference | None:
    base = s.variants[next(iter(s.variants))].get(mu)
    p = s.variants[value].get(mu)
    if base is None or p is None:
        return None
    return welch(*moment(p, name), *moment(base, name))


# --------------------------------------------------------------------------- conclusions
Verdict = tuple[str, str]  # ("holds" | "fails" | "n/a", why)


def _pile_forms(pts: dict[float, Point]) -> Verdict:
    shares = {mu: floor_share(p) for mu, p in pts.items()}
    bad = [
        f"mu = {mu:g}: {100 * s:.0f}% on the floor"
        for mu, s in shares.items()
        if s >= FLOOR_SHARE_MAX
    ]
    if bad:
        return "fails", "; ".join(bad)
    return "holds", f"at most {100 * max(shares.values()):.0f}% of the grains on the floor"


def _formed(pts: dict[float, Point]) -> dict[float, Point]:
    return {mu: p for mu, p in pts.items() if floor_share(p) < FLOOR_SHARE_MAX}


def _tan_rises(pts: dict[float, Point]) -> Verdict:
    pts = _formed(pts)
    if len(pts) < 2:
        return "n/a", "fewer than two values of mu form a pile"
    mus = sorted(pts)
    steps = [
        welch(*moment(pts[b], "tan_phi"), *moment(pts[a], "tan_phi")) for a, b in zip(mus, mus[1:])
    ]
    falls = [
        f"{a:g} -> {b:g}" for (a, b), d in zip(zip(mus, mus[1:]), steps) if d.differs and d.diff < 0
    ]
    total = welch(*moment(pts[mus[-1]], "tan_phi"), *moment(pts[mus[0]], "tan_phi"))
    if falls or not (total.differs and total.diff > 0):
        return "fails", "falls at " + ", ".join(falls) if falls else "no significant rise"
    rise = fmt(total.diff, total.err)
    return "holds", f"tan phi rises by {rise} from mu = {mus[0]:g} to {mus[-1]:g}"


def _matched(n: int, which: str) -> Callable[[dict[float, Point]], Verdict]:
    def judge(pts: dict[float, Point]) -> Verdict:
        pts = _formed(pts)
        if not pts:
            return "n/a", "no pile forms"
        mu = min(pts) if which == "small" else max(pts)
        if (which == "small") != (mu <= SMALL_MU):
            return "n/a", f"no pile at mu {'<=' if which == 'small' else '>'} {SMALL_MU:g}"
        m, e, _ = moment(pts[mu], "tan_phi")
        law, _, k = law_pull(mu, n, m, e)
        text = f"mu = {mu:g}: {fmt(m, e)} against {law:.3f} ({k:.1f}\u03c3)"
        return ("holds" if k <= 2 else "fails"), text

    return judge


def _dip_at_large_mu(pts: dict[float, Point]) -> Verdict:
    mu = max(pts)
    if mu <= SMALL_MU or floor_share(pts[mu]) >= FLOOR_SHARE_MAX:
        return "n/a", "no pile at large mu"
    d = dip.dip(pts[mu])
    text = f"mu = {mu:g}: {fmt(d.depth, d.err)} ({d.significance:.1f}\u03c3)"
    return ("holds" if d.seen(ex.DIP_THRESHOLD) else "fails"), text


def _no_dip_at_small_mu(pts: dict[float, Point]) -> Verdict:
    small = {mu: p for mu, p in _formed(pts).items() if mu <= SMALL_MU}
    if not small:
        return "n/a", f"no pile at mu <= {SMALL_MU:g}"
    dips = {mu: dip.dip(p) for mu, p in small.items()}
    text = ", ".join(f"mu = {mu:g}: {d.significance:.1f}\u03c3" for mu, d in dips.items())
    seen = any(d.seen(ex.DIP_THRESHOLD) for d in dips.values())
    return ("fails" if seen else "holds"), text


def conclusions(n: int) -> dict[str, Callable[[dict[float, Point]], Verdict]]:
    """The conclusions judged under every variant (their wording is the table's)."""
    return {
        "a pile forms at every mu": _pile_forms,
        "tan phi rises with mu": _tan_rises,
        f"tan phi at the smallest mu matches the paper's law at N = {n}": _matched(n, "small"),
        f"tan phi at the largest mu matches the paper's law at N = {n}": _matched(n, "large"),
        "a base-pressure dip at the largest mu": _dip_at_large_mu,
        f"no dip at mu <= {SMALL_MU:g}": _no_dip_at_small_mu,
    }


def table(s: Study) -> dict[str, dict[str, Verdict]]:
    """conclusion -> variant -> (verdict, why); piles the measures could not take (no pile
    formed) fail 'a pile forms'."""
    out: dict[str, dict[str, Verdict]] = {}
    for c, judge in conclusions(s.n).items():
        row: dict[str, Verdict] = {}
        for v, pts in s.variants.items():
            lost = s.unmeasured.get(v, {})
            if judge is _pile_forms and lost:
                row[v] = (
                    "fails",
                    "; ".join(
                        f"mu = {mu:g}: {k} piles not measurable ({why})"
                        for mu, (k, why) in lost.items()
                    ),
                )
            elif not pts:
                row[v] = "n/a", "no pile measured"
            else:
                row[v] = judge(pts)
        out[c] = row
    return out


def _label(s: Study, value: str) -> str:
    return f"{s.what} {value}" + (" (default)" if value == s.default else "")


# --------------------------------------------------------------------------- report
def rows(data: Data) -> list[Row]:
    return [r for s in studies(data) for r in study_rows(s)]


def study_rows(s: Study) -> list[Row]:
    """Every variant's tan(phi) and dip against the default's at the same mu (Welch)."""
    out = []
    base = next(iter(s.variants))
    for value, pts in list(s.variants.items())[1:]:
        for mu, p in pts.items():
            for name, what in (("tan_phi", "tan phi"), ("dip_window", "dip")):
                d = against_default(s, value, mu, name)
                if d is None:
                    continue
                m, e, k = moment(p, name)
                ref = fmt(*moment(s.variants[base][mu], name)[:2])
                word = "**differs**" if d.differs else "same"
                out.append(
                    Row(
                        f"robustness: {what} with {s.what} = {value} (mu = {mu:g}, N = {s.n})",
                        f"- (default {s.what} = {base}: {ref})",
                        fmt(m, e),
                        f"{k} piles; Welch's test against the default",
                        f"{word} ({d.t:+.1f}\u03c3, p = {d.p:.2g})",
                        m,
                        e,
                    )
                )
    return out


def markdown_table(s: Study) -> list[str]:
    t = table(s)
    heads = [_label(s, v) for v in s.variants]
    lines = [
        f"| conclusion (N = {s.n}) | " + " | ".join(heads) + " | under all |",
        "|---" * (len(heads) + 2) + "|",
    ]
    for c, by_v in t.items():
        cells = [f"{v}: {why}" for v, why in by_v.values()]
        judged = [v for v, _ in by_v.values() if v != "n/a"]
        overall = (
            "holds"
            if judged and all(v == "holds" for v in judged)
            else ("n/a" if not judged else "**no**")
        )
        lines.append(f"| {c} | " + " | ".join(cells) + f" | {overall} |")
    return lines


def fragile(data: Data) -> list[tuple[Study, str, list[str]]]:
    """(study, conclusion, the variants it fails under) for every conclusion that holds
    under the default and fails under another variant."""
    out = []
    for s in studies(data):
        default = next(iter(s.variants))
        for c, by_v in table(s).items():
            bad = [v for v, (verdict, _) in by_v.items() if verdict == "fails"]
            if by_v[default][0] == "holds" and bad:
                out.append((s, c, bad))
    return out


def caveat(data: Data) -> list[str]:
    """The report's opening caveat: what depends on the floor reading and the solver."""
    try:
        weak = fragile(data)
        ss = studies(data)
    except Unavailable as e:
        return [
            f"**Caveat.** The model's ambiguities were not varied in this campaign ({e}); "
            "the laptop scale's robustness studies vary the floor reading and the solver "
            "(docs/figures/laptop/report.md)."
        ]
    text = "; ".join(f"*{c}* fails with {s.what} = {', '.join(bad)}" for s, c, bad in weak)
    varied = ", ".join(f"{s.what} ({', '.join(s.variants)}) at N = {s.n}" for s in ss)
    if not weak:
        return [
            f"**Caveat.** Varied: {varied}. Every conclusion tested holds under all of "
            "them (see *robustness*)."
        ]
    return [
        f"**Caveat: some conclusions rest on the model's choices.** Varied: {varied}. "
        f"Holding under the defaults but not under all: {text}. The default floor, "
        "`gripping`, is the reading closest to the paper's small-mu angles "
        "(docs/floor_study); *robustness* below has the whole table."
    ]


def discussion(data: Data) -> list[str]:
    out = []
    for s in studies(data):
        lines = [
            f"**Robustness to the {s.what}** (N = {s.n}; "
            + ", ".join(
                f"{v}: {sum(p.n_piles for p in pts.values())} piles"
                for v, pts in s.variants.items()
            )
            + "):",
            "",
        ]
        lines += markdown_table(s)
        lines += ["", chance_line(len(study_rows(s)), s.what)]
        out.append("\n".join(lines))
    return out


def chance_line(tests: int, what: str) -> str:
    """How many of ``tests`` independent comparisons would differ by chance alone.

    >>> print(chance_line(20, "floor"))  # doctest: +NORMALIZE_WHITESPACE
    The floor rows make 20 comparisons with the default: at 2σ about 0.9 of them would
    differ by chance if no variant moved anything, and one beyond 4σ with probability
    0.0013.
    """
    at2, at4 = 2 * stats.norm.sf(2.0), 2 * stats.norm.sf(4.0)
    return (
        f"The {what} rows make {tests} comparisons with the default: at 2\u03c3 about "
        f"{at2 * tests:.1f} of them would differ by chance if no variant moved anything, "
        f"and one beyond 4\u03c3 with probability {1 - (1 - at4) ** tests:.2g}."
    )


def draw(data: Data, path: Path, dpi: float) -> Path:
    ss = studies(data)
    fig = style.figure(6.2 * len(ss), 4.6)
    axes = fig.subplots(2, len(ss), squeeze=False, sharex="col")
    for col, s in enumerate(ss):
        top, bottom = axes[0][col], axes[1][col]
        colours = style.sequence_colours(len(s.variants))
        for k, (value, pts) in enumerate(s.variants.items()):
            if not pts:  # nothing measurable (no pile formed): in the table only
                continue
            mus = np.array(sorted(pts))
            shift = 1.0 + 0.04 * (k - (len(s.variants) - 1) / 2)  # side by side
            tan = np.array([moment(pts[m], "tan_phi")[:2] for m in mus])
            dips = [dip.dip(pts[m]) for m in mus]
            kw = dict(color=colours[k], marker="os^"[k % 3], capsize=3, ls="-", lw=1)
            top.errorbar(mus * shift, tan[:, 0], tan[:, 1], label=_label(s, value), **kw)
            bottom.errorbar(mus * shift, [d.depth for d in dips], [d.err for d in dips], **kw)
            flat = [m for m in mus if floor_share(pts[m]) >= FLOOR_SHARE_MAX]
            if flat:  # no pile: its "angle" is a monolayer's, marked by a cross
                t = np.array([moment(pts[m], "tan_phi")[0] for m in flat])
                top.plot(np.array(flat) * shift, t, "x", color="k", ms=11, mew=1.5, zorder=5)
                top.annotate(
                    "no pile",
                    (flat[0] * shift, t[0]),
                    xytext=(8, 4),
                    textcoords="offset points",
                    fontsize=style.NOTE_SIZE,
                )
        all_mu = [mu for pts in s.variants.values() for mu in pts]
        grid = np.geomspace(min(all_mu), 1.2 * max(all_mu), 60)
        top.plot(
            grid,
            [paper.tan_phi(m, s.n) for m in grid],
            "k--",
            lw=1,
            label=f"paper's law at N = {s.n}",
        )
        top.set_xscale("log")
        top.set_yscale("log")
        plain_log(top)
        top.set_ylabel("tan \u03c6")
        top.legend(fontsize=style.LEGEND_SIZE, loc="lower right")
        style.title(top, f"{s.what}: angle of repose, N = {s.n}")
        bottom.axhline(0, color="0.5", lw=0.8)
        bottom.set_xlabel("\u03bc")
        bottom.set_ylabel("dip [M g / (2 x_max)]")
        style.title(bottom, f"{s.what}: base-pressure dip (window)")
    style.suptitle(
        fig,
        "Robustness: the conclusions under each floor reading and solver "
        "(mean and standard error over piles)",
    )
    return _save(fig, path, dpi)


FIGURES = {"robustness": draw}
