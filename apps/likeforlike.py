"""``python apps/likeforlike.py``: tan(phi) like for like with the paper (issue 22).

    collect CAMPAIGN_DIR ... --out piles.csv   one row per finished pile (merged, by seed),
                                               its folded base-pressure profile and its
                                               growth W(L) table in piles.npz
    report --piles piles.csv [--quoted quoted.csv] [--plan CAMPAIGN.toml] --out DIR
                                               report.md and its figures (--plan: the
                                               piles a campaign asks for at N = 4000)

The tables come from :mod:`taichipile.analysis.likeforlike`; this script only reads
recordings, writes the CSV and formats the report. (To be folded into the one report
pipeline of issue 21 as a scale.)
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

import taichipile as tp
from taichipile import paper
from taichipile._io import atomic_output, write_atomically
from taichipile.analysis import likeforlike as lfl
from taichipile.analysis.roughness import growth_table
from taichipile.analysis.smoothdip import KERNEL_SIGMA, pile_dip
from taichipile.figures import likeforlike as sections
from taichipile.render import style

COLUMNS = (
    "solver",
    "floor",
    "size_order",
    "mu",
    "mu_floor",
    "n",
    "seed",
    "tan_triangle",
    "tan_flank",
    "apex_height",
    "dip_smooth",
    "seconds",
)
FLOATS = ("mu", "tan_triangle", "tan_flank", "apex_height", "dip_smooth", "seconds")
#: columns an older piles.csv lacks, with the value every pile of it had
DEFAULTS = {"size_order": lfl.DEFAULT_SIZE_ORDER, "mu_floor": ""}
GROWTH = "growth/"  # the prefix of a pile's growth table in piles.npz (then its pile id)


def _bad(message: str):
    """A bad argument: one line on stderr, exit status 2, nothing written."""
    print(message, file=sys.stderr)
    raise SystemExit(2)


def _read_rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with path.open() as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k, v in DEFAULTS.items():
            if r.get(k) is None:
                r[k] = v
    return rows


def _profiles_path(piles: Path) -> Path:
    return piles.with_suffix(".npz")


def _csv_value(k: str, v) -> str:
    return "" if v is None else str(v)


def _sort_key(r: dict) -> tuple:
    mf = lfl.row_mu_floor(r)
    return (
        r["solver"],
        r["floor"],
        float(r["mu"]),
        int(r["n"]),
        int(r["seed"]),
        -1.0 if mf is None else mf,
        lfl.row_size_order(r),
    )


def _pile_ident(pile) -> dict:
    m, g = pile.params.model, pile.params.growth
    return {
        "solver": lfl.relaxation(pile),
        "floor": m.floor,
        "size_order": g.size_order,
        "mu": float(m.mu),
        "mu_floor": lfl.model_mu_floor(m.mu, m.mu_floor),
        "n": pile.n,
        "seed": g.seed,
    }


def collect(dirs: list[Path], out: Path) -> int:
    rows = {lfl.pile_id(r): r for r in _read_rows(out)}
    prof_path = _profiles_path(out)
    profiles = dict(np.load(prof_path)) if prof_path.exists() else {}
    added = 0
    for d in dirs:
        for rec in sorted((d / "piles").glob("*.h5")):
            try:
                pile = tp.load(rec)
            except Exception as e:  # a pile still growing (locked) or unreadable: say so
                print(f"skipped {rec.name}: {e}", file=sys.stderr)
                continue
            if not pile.complete:
                continue
            key = lfl.pile_id(_pile_ident(pile))
            if key in rows and key in profiles and GROWTH + key in profiles:
                continue  # measured before: recordings do not change
            dip = pile_dip(pile)
            row = {k: _csv_value(k, v) for k, v in lfl.pile_row(pile, dip).items()}
            assert lfl.pile_id(row) == key
            added += key not in rows
            rows[key] = row
            profiles[key] = lfl.pile_profile(dip)
            profiles[GROWTH + key] = growth_table(pile)
    with atomic_output(out) as tmp, tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        for r in sorted(rows.values(), key=_sort_key):
            w.writerow(r)
    with atomic_output(prof_path) as ptmp, ptmp.open("wb") as f:
        np.savez_compressed(f, **profiles)
    print(f"{out}: {len(rows)} piles ({added} new)")
    return 0


def _num_rows(rows: list[dict]) -> list[dict]:
    out = []
    for r in rows:
        d = dict(r)
        for k in FLOATS:
            d[k] = float(r[k])
        d["n"], d["seed"] = int(r["n"]), int(r["seed"])
        d["mu_floor"] = lfl.row_mu_floor(r)
        d["size_order"] = lfl.row_size_order(r)
        out.append(d)
    return out


def _quoted(path: Path | None) -> list[lfl.PointRow]:
    if path is None:
        return []
    if not path.is_file():
        _bad(f"--quoted {path}: no such file")
    out = []
    for r in _read_rows(path):
        out.append(
            lfl.PointRow(
                r["solver"],
                r["floor"],
                float(r["mu"]),
                int(r["n"]),
                r["definition"],
                float(r["mean"]),
                float(r["err"]),
                int(r["count"]),
                r["source"],
            )
        )
    return out


_fmt = sections.fmt


def _matrix_table(pts, readings: list[tuple[str, str]]) -> list[str]:
    head = ["mu", "N", "paper's law at N"] + [lfl.reading_name(*k) for k in readings]
    head += [
        "systematic (largest shift from FIRE, gripping)",
        "verdict over the readings",
        "FIRE, gripping ± its systematic",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for row in lfl.matrix(pts):
        by = pts[(row.mu, row.n)]
        cells = [f"{row.mu:g}", str(row.n), _fmt(row.law, row.law_err)]
        pull = dict(zip((r.name for r in row.comparison.readings), row.comparison.pulls))
        for k in readings:
            r = by.get(k)
            if r is None:
                cells.append("-")
            elif not math.isfinite(r.err):
                cells.append(f"{r.value:.4f} (1 pile; not compared)")
            else:
                p = pull.get(r.name, math.nan)
                cells.append(f"{_fmt(r.value, r.err)} ({r.count}; {p:.1f}σ)")
        s = row.systematic
        if s is None or not s.others:
            cells.append("one reading only")
        else:
            shift = s.largest.value - s.default.value
            cells.append(
                f"{s.error:.4f} ({s.largest.name}: {shift:+.4f}, {s.default.pull(s.largest):.1f}σ)"
            )
        cells.append(row.comparison.verdict)
        d = by.get(lfl.DEFAULT_READING)
        if d is None or not math.isfinite(d.err):
            cells.append("-")
        else:
            v, carried = lfl.default_verdict(pts, row.mu, row.n, d.value, d.err)
            where = (
                ""
                if carried is None or carried.measured_at == row.n
                else (f"; carried from N = {carried.measured_at} as {100 * carried.relative:+.0f}%")
            )
            cells.append(v.text + where if carried is not None else "-")
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _cost_table(rows: list[dict]) -> list[str]:
    """Piles and core-hours per reading and N (at N = 4000 per point too: mu, mu_f)."""
    by: dict = {}
    for r in rows:
        mf = lfl.row_mu_floor(r)
        n = int(r["n"])
        mu = float(r["mu"]) if n >= sections.BIG_N else -1.0
        k = (r["solver"], r["floor"], lfl.row_size_order(r), n, mu, -1.0 if mf is None else mf)
        c = by.setdefault(k, [0, 0.0])
        c[0] += 1
        c[1] += r["seconds"]
    lines = [
        "| reading | N | piles | core-hours | core-s per pile |",
        "| --- | --- | --- | --- | --- |",
    ]
    for (solver, floor, order, n, mu, mf), (count, sec) in sorted(by.items()):
        where = str(n)
        if mu >= 0:
            where += f", {lfl.model_name(mu, None if mf < 0 else mf)}"
        elif mf >= 0:
            where += f", μ_f = {mf:g}"
        lines.append(
            f"| {lfl.reading_name(solver, floor, order)} | {where} | {count} | "
            f"{sec / 3600:.2f} | {sec / count:.0f} |"
        )
    return lines


def _pade_table(pts) -> list[str]:
    lines = [
        "| reading | N | mu fitted | C1 (paper 2.5) | phi_max (paper 24°) | goodness of fit |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for p in lfl.pade_by_reading(pts):
        c1 = f"{_fmt(p.fit.C1, p.fit.C1_err)}: {p.c1_verdict.text}"
        deg, err = math.degrees(p.fit.phi_max), math.degrees(p.fit.phi_max_err)
        pm = f"{_fmt(deg, err)}°: {p.phi_max_verdict.text}"
        if p.quality.rejected:
            c1, pm = _fmt(p.fit.C1, p.fit.C1_err), f"{_fmt(deg, err)}°"
        mus = ", ".join(f"{m:g}" for m in p.mus)
        lines.append(
            f"| {lfl.reading_name(*p.reading)} | {p.n} | {mus} | {c1} | {pm} | "
            f"{'**fit rejected**: ' if p.quality.rejected else ''}{p.quality.text()} |"
        )
    return lines


def _exponent_table(pts) -> list[str]:
    lines = [
        "| reading | mu | sizes N | x in tan φ ~ N^-x | goodness of fit | against 0.12 |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for e in lfl.exponents(pts):
        q = e.law.quality
        fit = q.text() if q.known else "two sizes: untested"
        if q.known and q.p_value < 0.01:
            verdict = "**fit rejected**: no exponent verdict"
        else:
            verdict = f"{'consistent' if e.pull <= 2 else '**differs**'} ({e.pull:.1f}σ)"
        sizes = ", ".join(str(int(n)) for n in e.law.n)
        lines.append(
            f"| {lfl.reading_name(*e.reading)} | {e.mu:g} | {sizes} | "
            f"{_fmt(e.exponent, e.law.err)} | {fit} | {verdict} |"
        )
    return lines


#: one colour and marker per reading in every figure
READING_STYLE = {
    ("fire", "gripping"): ("C0", "o"),
    ("fire", "fixed"): ("C1", "s"),
    ("cg", "gripping"): ("C2", "^"),
    ("cg", "fixed"): ("C3", "D"),
    ("cg-continued", "gripping"): ("C4", "v"),
    ("fire", "gripping", "alternate-large"): ("C5", "P"),
    ("fire", "rolling"): ("C6", "X"),
}
N_TICKS = (300, 500, 1000, 3000, 5000)


def _dip_table(dips) -> list[str]:
    """The dip per (mu, N) and reading below the paper's base-pressure size (N = 4000
    has its own section)."""
    lines = [
        "| mu | N | reading | piles | layout-free dip | verdict |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for (mu, n), by in dips.items():
        if n >= sections.BIG_N:
            continue
        for k in sorted(by):
            r = by[k]
            lines.append(
                f"| {mu:g} | {n} | {r.name} | {r.count} | {_fmt(r.value, r.err)} | "
                f"{sections.dip_text(r)} |"
            )
    return lines


def _profile_figure(rows: list[dict], profiles: dict, out: Path) -> Path | None:
    """The folded profiles below N = 4000, the paper's model (mu_f = 2 mu) only."""
    groups: dict = {}
    for r in rows:
        key = lfl.pile_id(r)
        if key in profiles and int(r["n"]) < sections.BIG_N and lfl.row_mu_floor(r) is None:
            groups.setdefault((float(r["mu"]), int(r["n"])), {}).setdefault(
                lfl.row_reading(r), []
            ).append(profiles[key])
    if not groups:
        return None
    pts = sorted(groups)
    cols = min(4, len(pts))
    nrows = math.ceil(len(pts) / cols)
    fig = style.figure(3.0 * cols, 2.6 * nrows)
    axes = np.atleast_1d(fig.subplots(nrows, cols, squeeze=False)).ravel()
    for ax, pt in zip(axes, pts):
        for k, profs in sorted(groups[pt].items()):
            a = np.array(profs)
            m = a.mean(axis=0)
            e = a.std(axis=0, ddof=1) / math.sqrt(len(a)) if len(a) > 1 else 0 * m
            colour = READING_STYLE.get(k, ("k", "."))[0]
            label = f"{lfl.reading_name(*k)} ({len(a)})"
            ax.plot(lfl.PROFILE_U, m, lw=1.2, color=colour, label=label)
            ax.fill_between(lfl.PROFILE_U, m - e, m + e, color=colour, alpha=0.3)
        ax.set_xlabel("x / x_max")
        ax.set_ylabel("p / (M g / 2 x_max)")
        style.title(ax, f"μ = {pt[0]:g}, N = {pt[1]}")
    for ax in axes[len(pts) :]:
        ax.set_visible(False)
    axes[0].legend(loc="lower left")
    path = out / "basep_layoutfree.png"
    with atomic_output(path) as tmp:
        fig.savefig(tmp, dpi=130, format="png")
    return path


def _figure(pts, out: Path) -> Path:
    mus = sorted({mu for mu, _ in pts})
    fig = style.figure(3.0 * len(mus), 3.4)
    axes = fig.subplots(1, len(mus), squeeze=False)[0]
    from matplotlib.ticker import NullFormatter

    for ax, mu in zip(axes, mus):
        ns = np.geomspace(300, 5000, 50)
        law = np.array([paper.tan_phi(mu, n) for n in ns])
        prec = np.array([paper.tan_phi_precision(mu, n) for n in ns])
        ax.fill_between(
            ns, law - prec, law + prec, color="0.8", label="paper's law ± printed precision"
        )
        ax.plot(ns, law, color="0.4", lw=1)
        for j, (k, (colour, m)) in enumerate(READING_STYLE.items()):
            got = [
                (n, r)
                for (mu_, n), by in pts.items()
                if mu_ == mu
                for kk, r in by.items()
                if kk == k
            ]
            if not got:
                continue
            got.sort(key=lambda t: t[0])
            n = np.array([g[0] for g in got], dtype=float)
            ax.errorbar(
                n * (1 + 0.03 * j),
                [g[1].value for g in got],
                yerr=[g[1].err for g in got],
                fmt=m + "-",
                color=colour,
                ms=4,
                capsize=2,
                label=lfl.reading_name(*k),
            )
        ax.set_xscale("log")
        ax.set_xticks(N_TICKS, [str(t) for t in N_TICKS])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("N (grains)")
        ax.set_ylabel("tan φ (triangle fit)")
        ax.set_xlim(300, 5000)
        style.title(ax, f"μ = {mu:g}")
    handles, labels = axes[0].get_legend_handles_labels()
    for ax in axes[1:]:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels))
    path = out / "tanphi_readings.png"
    with atomic_output(path) as tmp:
        fig.savefig(tmp, dpi=130, format="png")
    return path


STATISTIC_NAMES = {
    "tan_triangle": "tan φ, triangle fit",
    "tan_flank": "tan φ, flank fit",
    "dip_smooth": "layout-free dip",
}


def _check_table(all_rows: list[dict]) -> list[str]:
    checks = lfl.protocol_checks(all_rows)
    if not checks:
        return ["No protocol check has piles yet."]
    lines = [
        "| mu | N | floor | statistic | checked (piles) | reference (piles) | "
        "p (means, Welch) | p (spreads, Levene) | same? |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c in checks:
        a, b = np.array(c.check_values), np.array(c.reference_values)
        ea, eb = a.std(ddof=1) / math.sqrt(len(a)), b.std(ddof=1) / math.sqrt(len(b))
        lines.append(
            f"| {c.mu:g} | {c.n} | {c.floor} | {STATISTIC_NAMES.get(c.statistic, c.statistic)} | "
            f"{lfl.RELAXATION_NAMES[c.check]}: {_fmt(a.mean(), ea)} ({len(a)}) | "
            f"{lfl.RELAXATION_NAMES[c.reference]}: {_fmt(b.mean(), eb)} ({len(b)}) | "
            f"{c.p_mean:.2g} | {c.p_spread:.2g} | {'yes' if c.same else '**no**'} |"
        )
    return lines


def _plan(paths: list[Path]) -> dict:
    """(model point, reading key) -> piles the campaigns ask for, each task once (one
    campaign may grow a subset of another's tasks first, into the same directory)."""
    from taichipile.ensemble.campaign import Campaign, CampaignError

    plan: dict = {}
    seen: set[str] = set()
    for path in paths:
        if not path.is_file():
            _bad(f"--plan {path}: no such file")
        try:
            tasks = Campaign.from_toml(path).tasks()
        except CampaignError as e:
            _bad(f"--plan {path}: {e}")
        for t in tasks:
            if t.name in seen:
                continue
            seen.add(t.name)
            p = t.params
            ident = {
                "solver": lfl.relaxation_of(p),
                "floor": p.model.floor,
                "size_order": p.growth.size_order,
                "mu": p.model.mu,
                "mu_floor": lfl.model_mu_floor(p.model.mu, p.model.mu_floor),
                "n": p.growth.n,
            }
            key = (lfl.model_point(ident), lfl.row_reading(ident))
            plan[key] = plan.get(key, 0) + 1
    return plan


def report(
    piles: Path, quoted: Path | None, out: Path, sources: list[str], plans: list[Path] = ()
) -> int:
    all_rows = _num_rows(_read_rows(piles))
    plan = _plan(list(plans))
    rows = lfl.readings_only(all_rows)
    q = _quoted(quoted)
    out.mkdir(parents=True, exist_ok=True)
    tri = lfl.points(rows, q, "tan_triangle")  # the paper's model: mu_f = 2 mu
    flank = lfl.points(rows, q, "tan_flank")
    readings = sorted({k for by in tri.values() for k in by})
    hours = sum(r["seconds"] for r in all_rows) / 3600
    n_cmp = sum(len(by) for by in tri.values())
    fig = _figure(tri, out)
    dips = lfl.points(rows, (), "dip_smooth")
    prof_path = _profiles_path(piles)
    profiles = dict(np.load(prof_path)) if prof_path.exists() else {}
    pfig = _profile_figure(rows, profiles, out)
    big = sections.profile_figure(rows, profiles, out / f"basep_layoutfree_{sections.BIG_N}.png")
    tables = {k[len(GROWTH) :]: v for k, v in profiles.items() if k.startswith(GROWTH)}
    growth = lfl.growth_points(rows, tables)
    gfig = sections.roughness_figure(growth, out / "growth_roughness.png")
    when = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M")
    text = [
        "# tan(phi) like for like with the paper: readings as a measured systematic (issue 22)",
        "",
        f"Generated {when} by `python apps/likeforlike.py report` from "
        + (", ".join(f"`{s}`" for s in sources) or "its campaigns")
        + f" (collected into `{piles.name}`: {len(all_rows)} piles grown here, {hours:.2f} "
        "core-hours of relaxation)"
        + (f" and `{quoted.name}` (means printed by earlier reports)" if quoted else "")
        + ".",
        "",
        "Each cell is the mean tan(phi) over piles ± its standard error (piles; pull against "
        "the paper's law). The law is eq. (pade) at N = 3000 carried to N by N^-0.12, its "
        "error the printed precision of C1 = 2.5 (± 0.05), phi_max = 24° (± 0.5°) and the "
        "exponent 0.12 (± 0.005) in quadrature. A reading agrees within 2 combined errors. "
        "The systematic is the largest shift of another reading from the project's default "
        "(FIRE, gripping floor) at the same point, with that shift's own significance. "
        f"The triangle table makes {n_cmp} comparisons with the law: at 2σ about "
        f"{0.0455 * n_cmp:.1f} of them would disagree by chance if the law held exactly.",
        "",
        "## Triangle fit (the project's definition)",
        "",
        *_matrix_table(tri, readings),
        "",
        "## Flank fit (0.2-0.8 of the apex height on each flank: no toe, no apex)",
        "",
        *_matrix_table(flank, readings),
        "",
        "## Eq. (pade) per reading and N (triangle fit)",
        "",
        "A rejected fit (chi2 p < 1e-3) gives no verdict on C1 or phi_max.",
        "",
        *_pade_table(tri),
        "",
        "## The size exponent per reading (triangle fit)",
        "",
        *_exponent_table(tri),
        "",
        f"![tan(phi) against N per reading]({fig.name})",
        "",
        "## Cost",
        "",
        "Each grain's relaxation seconds summed per pile (one thread per pile). The "
        "campaigns shared two cores with other work, so these are upper bounds.",
        "",
        *_cost_table(all_rows),
        "",
        "## Protocol checks (issue 23)",
        "",
        "A protocol grown only to check that another gives the same piles; it is no "
        "reading of the paper and no table above holds it. The old CG line search "
        "(regula falsi, then a commit evaluation) against today's CG (the accepted trial "
        "committed from the springs it kept): the same algorithm up to rounding, so its "
        "piles should be the same in distribution. Each statistic's means by Welch's test "
        "and spreads by Levene's; 'same' where neither p is below 0.01.",
        "",
        *_check_table(all_rows),
        "",
        "## The base-pressure dip without cells",
        "",
        "Each floor grain's force spread by a Gaussian of σ = "
        f"{KERNEL_SIGMA:g} λ (fixed in advance; no cell edge anywhere), folded about the axis; "
        "a pile's dip is the mean of that profile over 0.05-0.25 x_max minus its value at "
        "the axis. Mean ± standard error over piles; where no dip is seen, the one-sided "
        "95% upper bound on its depth.",
        "",
        *_dip_table(dips),
        "",
        *(
            [f"![the folded layout-free base pressure, mean ± s.e. over piles]({pfig.name})", ""]
            if pfig
            else []
        ),
        *sections.dip_lines(rows, plan, [p.name for p in plans], big),
        *sections.cost_lines(rows, plan),
        *sections.roughness_lines(growth, gfig),
    ]
    write_atomically(out / "report.md", "\n".join(text))
    print(f"wrote {out / 'report.md'} and {fig}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="likeforlike.py", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("collect", help="one CSV row per finished pile of the campaigns")
    c.add_argument("dirs", nargs="+", type=Path)
    c.add_argument("--out", type=Path, required=True)
    r = sub.add_parser("report", help="the report from the CSV rows")
    r.add_argument("--piles", type=Path, required=True)
    r.add_argument("--quoted", type=Path)
    r.add_argument("--out", type=Path, required=True)
    r.add_argument("--source", action="append", default=[], help="campaign argument to name")
    r.add_argument(
        "--plan", action="append", default=[], type=Path, help="campaign TOML: piles asked for"
    )
    a = ap.parse_args(argv)
    if a.cmd == "collect":
        return collect(a.dirs, a.out)
    return report(a.piles, a.quoted, a.out, a.source, a.plan)


if __name__ == "__main__":
    sys.exit(main())
