"""``python apps/likeforlike.py``: tan(phi) like for like with the paper (issue 22).

    collect CAMPAIGN_DIR ... --out piles.csv   one row per finished pile (merged, by seed),
                                               its folded base-pressure profile in piles.npz
    report --piles piles.csv [--quoted quoted.csv] --out DIR   report.md and its figures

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
from taichipile.analysis.smoothdip import KERNEL_SIGMA, UPPER_Z, pile_dip
from taichipile.render import style

COLUMNS = (
    "solver",
    "floor",
    "mu",
    "n",
    "seed",
    "tan_triangle",
    "tan_flank",
    "apex_height",
    "dip_smooth",
    "seconds",
)
FLOATS = ("mu", "tan_triangle", "tan_flank", "apex_height", "dip_smooth", "seconds")


def _read_rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with path.open() as f:
        return list(csv.DictReader(f))


def _profiles_path(piles: Path) -> Path:
    return piles.with_suffix(".npz")


def _key_text(key) -> str:
    return "/".join(key)


def collect(dirs: list[Path], out: Path) -> int:
    rows = {(r["solver"], r["floor"], r["mu"], r["n"], r["seed"]): r for r in _read_rows(out)}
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
            key0 = (
                lfl.relaxation(pile),
                pile.params.model.floor,
                str(float(pile.params.model.mu)),
                str(pile.n),
                str(pile.params.growth.seed),
            )
            if key0 in rows and _key_text(key0) in profiles:
                continue  # measured before: recordings do not change
            dip = pile_dip(pile)
            row = {k: str(v) for k, v in lfl.pile_row(pile, dip).items()}
            key = (row["solver"], row["floor"], row["mu"], row["n"], row["seed"])
            added += key not in rows
            rows[key] = row
            profiles[_key_text(key)] = lfl.pile_profile(dip)
    with atomic_output(out) as tmp, tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        for k in sorted(rows, key=lambda k: (k[0], k[1], float(k[2]), int(k[3]), int(k[4]))):
            w.writerow(rows[k])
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
        out.append(d)
    return out


def _quoted(path: Path | None) -> list[lfl.PointRow]:
    if path is None:
        return []
    if not path.is_file():
        raise SystemExit(f"--quoted {path}: no such file")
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


def _fmt(v: float, e: float) -> str:
    if not math.isfinite(e) or e <= 0:
        return f"{v:.4f}"
    digits = max(0, 1 - int(math.floor(math.log10(e))))
    return f"{v:.{digits}f} ± {e:.{digits}f}"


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
    by: dict = {}
    for r in rows:
        k = (r["solver"], r["floor"], int(r["n"]))
        c = by.setdefault(k, [0, 0.0])
        c[0] += 1
        c[1] += r["seconds"]
    lines = [
        "| reading | N | piles | core-hours | core-s per pile |",
        "| --- | --- | --- | --- | --- |",
    ]
    for (solver, floor, n), (count, sec) in sorted(by.items()):
        lines.append(
            f"| {lfl.reading_name(solver, floor)} | {n} | {count} | {sec / 3600:.2f} | "
            f"{sec / count:.0f} |"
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
}
N_TICKS = (300, 500, 1000, 3000, 5000)


def _dip_table(dips) -> list[str]:
    lines = [
        "| mu | N | reading | piles | layout-free dip | verdict |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for (mu, n), by in dips.items():
        for k in sorted(by):
            r = by[k]
            sig = r.value / r.err if r.err > 0 else math.nan
            if not math.isfinite(sig):
                verdict = "one pile: no error bar"
            elif sig > 2:
                verdict = f"dip seen ({sig:.1f}σ)"
            elif sig < -2:
                verdict = f"no dip: the pressure peaks at the axis ({sig:.1f}σ)"
            else:
                bound = max(r.value, 0) + UPPER_Z * r.err
                verdict = f"no dip seen ({sig:+.1f}σ): depth < {bound:.3f} (95%)"
            lines.append(
                f"| {mu:g} | {n} | {r.name} | {r.count} | {_fmt(r.value, r.err)} | {verdict} |"
            )
    return lines


def _profile_figure(rows: list[dict], profiles: dict, out: Path) -> Path | None:
    groups: dict = {}
    for r in rows:
        key = _key_text((r["solver"], r["floor"], str(float(r["mu"])), str(r["n"]), str(r["seed"])))
        if key in profiles:
            groups.setdefault((float(r["mu"]), int(r["n"])), {}).setdefault(
                (r["solver"], r["floor"]), []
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


def report(piles: Path, quoted: Path | None, out: Path, sources: list[str]) -> int:
    all_rows = _num_rows(_read_rows(piles))
    rows = lfl.readings_only(all_rows)
    q = _quoted(quoted)
    out.mkdir(parents=True, exist_ok=True)
    tri = lfl.points(rows, q, "tan_triangle")
    flank = lfl.points(rows, q, "tan_flank")
    readings = sorted({k for by in tri.values() for k in by})
    hours = sum(r["seconds"] for r in all_rows) / 3600
    n_cmp = sum(len(by) for by in tri.values())
    fig = _figure(tri, out)
    dips = lfl.points(rows, (), "dip_smooth")
    prof_path = _profiles_path(piles)
    profiles = dict(np.load(prof_path)) if prof_path.exists() else {}
    pfig = _profile_figure(rows, profiles, out)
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
    a = ap.parse_args(argv)
    if a.cmd == "collect":
        return collect(a.dirs, a.out)
    return report(a.piles, a.quoted, a.out, a.source)


if __name__ == "__main__":
    sys.exit(main())
