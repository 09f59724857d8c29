"""``python apps/calibrated_fields.py``: the closures' chi^2 tests calibrated on per-pile
fields (issue 22 section 5).

    collect CAMPAIGN_DIR ... --out fields.npz   each point's per-pile fields on the
                                                closures' cells (float32, compressed)
    report --fields fields.npz --out calibrated.md

The fields come from :mod:`taichipile.figures.perpile` (the aggregation's own per-pile
measurement), the fits and tests from :mod:`taichipile.figures.quantities.closures` and
:mod:`taichipile.analysis.calibrated`; this script reads recordings and writes.
"""

from __future__ import annotations

import argparse
import io
import math
import sys
from pathlib import Path

import numpy as np

import taichipile as tp
from taichipile import paper
from taichipile._io import write_atomically
from taichipile.analysis import calibrated as cal
from taichipile.analysis import closure_tests as ct
from taichipile.analysis.fits import REJECT_P
from taichipile.analysis.verdict import verdict
from taichipile.figures import perpile
from taichipile.figures.quantities import closures as cq
from taichipile.theory import classic

SPLIT_RESAMPLES = 2000


def measure(dirs: list[Path], only: list[str] | None = None) -> dict[str, list[tuple]]:
    """(seed, pile_measures dict, params) of every finished recording (those whose name
    starts with one of ``only``, when given), by point name."""
    from taichipile.ensemble.campaign import point_name
    from taichipile.ensemble.measures import pile_measures

    groups: dict[str, list] = {}
    for d in dirs:
        for rec in sorted((d / "piles").glob("*.h5")):
            if only and not any(rec.name.startswith(o) for o in only):
                continue
            try:
                pile = tp.load(rec)
            except Exception as e:  # a pile still growing (locked) or unreadable: say so
                print(f"skipped {rec.name}: {e}", file=sys.stderr)
                continue
            if not pile.complete:
                continue
            row = (pile.params.growth.seed, pile_measures(pile), pile.params)
            groups.setdefault(point_name(pile.params), []).append(row)
    return groups


def write_fields(groups: dict[str, list[tuple]], out: Path, sources: list[str]) -> int:
    """Each point's per-pile fields (piles in seed order) into one compressed npz."""
    arrays: dict[str, np.ndarray] = {"sources": np.array(sources)}
    for key, got in sorted(groups.items()):
        got = sorted(got, key=lambda t: t[0])
        params = got[0][2]
        m = params.model
        f = perpile.pile_fields(key, m.mu, params.growth.n, [x for _, x, _ in got], m.g, m.floor)
        arrays.update(f.arrays())
        arrays[f"{key}/seeds"] = np.array([s for s, _, _ in got], dtype=np.int64)
        print(f"{key}: {len(got)} piles, {f.psi.shape[1]} Psi cells, {f.base.shape[1]} base cells")
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    write_atomically(out, buf.getvalue(), label=f"per-pile fields {out}")
    return 0


def collect(
    dirs: list[Path], out: Path, sources: list[str] | None = None, only: list[str] | None = None
) -> int:
    names = sources or [d.name for d in dirs]  # never this machine's absolute paths
    return write_fields(measure(dirs, only), out, names)


def _g(v: float) -> str:
    return "nan" if not math.isfinite(v) else f"{v:.2g}"


def _row(quantity: str, name: str, naive: ct.ModelTest | None, t: cal.CalibratedChi2) -> str:
    before = "-" if naive is None else ("**rejected**" if naive.rejected else "not rejected")
    after = "**rejected**" if t.p < REJECT_P else "not rejected"
    report = "-" if naive is None else naive.quality.text()
    return (
        f"| {quantity} | {cq._name(name)} | {report} | {t.chi2:.4g} | {t.cells} | "
        f"{_g(t.p_naive)} | {t.p_text} | {t.rms:.3g} | {100 * t.relative:.1f}% | "
        f"{before} | {after} |"
    )


def point_section(f: perpile.PileFields) -> tuple[list[str], list[str]]:
    """The section of one point, and the verdicts calibration moves."""
    lines = [f"## mu = {f.mu:g}, N = {f.n} ({f.n_piles} piles, phi = {f.phi:.3f})", ""]
    moved: list[str] = []
    if f.psi.shape[1] < 3:
        lines += [f"{f.psi.shape[1]} bulk Psi cells: the closures are not tested here.", ""]
    else:
        sols, psi_of, naive_psi, why = cq.fit_models(f.phi, f.psi_S, f.psi_of_mean, f.psi_err)
        c = cq.calibrated_tests(sols, psi_of, f)
        bm, bs = f.base.mean(axis=0), f.base.std(axis=0, ddof=1) / math.sqrt(f.n_piles)
        naive = {"Psi(S)": naive_psi, "base pressure (floor row)": {}}
        for n, sol in sols.items():
            if sol is not None:
                pred = classic.floor_pressure(sol, f.base_S, cq.FLOOR_COMPONENT)
                naive["base pressure (floor row)"][n] = ct.model_chi2(pred, bm, bs, n)
        for comp, a in f.axis.items():
            m, s = a.mean(axis=0), a.std(axis=0, ddof=1) / math.sqrt(f.n_piles)
            naive[f"s_{comp}(0), axis rows"] = {
                n: ct.model_chi2(np.full(m.shape, sol.axis[f"s_{comp}"]), m, s, n)
                for n, sol in sols.items()
                if sol is not None
            }
        lines += [
            "| quantity | closure | report's diagonal chi2 | calibrated chi2 | cells | "
            "chi2 law p | calibrated p | rms effect | relative | verdict, uncalibrated | "
            "verdict, calibrated |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        groups = {
            "Psi(S)": c.psi,
            "base pressure (floor row)": c.base,
            **{f"s_{comp}(0), axis rows": t for comp, t in c.axis.items()},
        }
        for q, tests in groups.items():
            for n, t in tests.items():
                nv = naive[q].get(n)
                lines.append(_row(q, n, nv, t))
                if nv is not None and nv.rejected != (t.p < REJECT_P):
                    moved.append(f"mu = {f.mu:g}, {q}, {n}: calibrated p = {t.p_text}")
        lines.append("")
        d_rms, d_sig = perpile.psi_order_difference(f)
        lines += [
            f"Fitted as the report fits them (to Psi of the mean tensor): eta = "
            f"{naive_psi['OSL'].param:.3f}"
            + (f", tanh beta = {naive_psi['tanh'].param:.3f}" if "tanh" in naive_psi else "")
            + (f" ({'; '.join(why.values())})" if why else "")
            + f". The calibrated Psi statistic is {c.psi_statistic}; the mean over piles of each "
            f"pile's own Psi differs from the Psi of the mean tensor by {d_rms:.3g} rad rms over "
            f"the cells ({d_sig:.2g} standard errors rms).",
            "",
            "Mean over the axis rows (quoted only where their constancy passes; the "
            "calibrated error is the bootstrap spread of the weighted mean):",
            "",
        ]
        for comp, a in f.axis.items():
            diag = cal.constant_mean(a.mean(axis=0), a.std(axis=0, ddof=1) / math.sqrt(len(a)))
            lines.append(
                f"- s_{comp}(0), diagonal constancy: {cq.axis_mean_text(diag, a.shape[1])}; "
                f"calibrated (pile bootstrap): {cq.axis_mean_text(c.axis_means[comp], a.shape[1])}"
            )
            if diag.quotable != c.axis_means[comp].quotable:
                moved.append(
                    f"mu = {f.mu:g}, s_{comp}(0) mean over the axis rows: "
                    + ("quoted" if c.axis_means[comp].quotable else "no longer quoted")
                )
        lines.append("")
    bottom, bottom_moved = _bottom_lines(f)
    lines += _series_lines(f) + _collapse_lines(f) + _s_m_lines(f) + bottom + _split_lines(f)
    return lines, moved + bottom_moved


def _s_m_lines(f: perpile.PileFields) -> list[str]:
    try:
        b = perpile.s_m_bootstrap(f)
    except ValueError as e:
        return [f"S_m of the floor row: not measured ({e}).", ""]
    boot = verdict(b.S_m, b.err, paper.S_M).text
    quoted = verdict(b.S_m, b.quoted_err, paper.S_M).text
    return [
        f"S_m of the floor row (row 0): {b.S_m:.3f}; pile-bootstrap error {b.err:.3f} "
        f"(68% interval {b.interval[0]:.3f}-{b.interval[1]:.3f}, {b.resamples} resamples, "
        f"{b.failed} without a maximum); the parabola's propagated error the report quotes: "
        f"{b.quoted_err:.3f}. Against the paper's {paper.S_M.text} (N ~ {paper.S_M.n}, its "
        f"printed precision): {boot} with the bootstrap error ({quoted} with the quoted one).",
        "",
    ]


def _bottom_lines(f: perpile.PileFields) -> tuple[list[str], list[str]]:
    """The bottom function's lines, and its verdict where calibration moves it."""
    try:
        t = perpile.bottom_fit_test(f)
    except ValueError as e:
        return [f"Bottom function (floor row): not tested ({e}).", ""], []
    word = "**fit rejected**" if t.calibrated.p < REJECT_P else "fit not rejected"
    moved = []
    if t.diagonal.rejected != (t.calibrated.p < REJECT_P):
        moved.append(
            f"mu = {f.mu:g}, bottom function (floor row): {word.strip('*')} "
            f"(calibrated p = {t.calibrated.p_text}; the chi2 law, diagonal: {t.diagonal.text()})"
        )
    return [
        f"Bottom function (the floor row's Psi, {len(t.S)} cells; the quartic fitted as the "
        f"report fits it, S_m = {t.S_m:.3f}): diagonal errors {t.diagonal.text()}. Tested "
        f"over the {t.tested} cells every pile fills (a cell some pile leaves empty is "
        "empty in some bootstrap ensembles): the diagonal chi2 calibrated by a pile "
        f"bootstrap, {t.calibrated.text()}: {word}; with the full covariance between the "
        f"cells ({t.resamples} bootstrap ensembles, condition number {t.condition:.2g}; a "
        f"check, not the verdict's test) {t.full.text()}." + _bottom_base_text(f, t),
        "",
    ], moved


def _bottom_base_text(f: perpile.PileFields, t: perpile.BottomFitTest) -> str:
    """The base pressure the fitted quartic predicts, against the per-pile profiles."""
    from taichipile import theory as th

    if t.closure is None or not f.base.shape[1]:
        return ""
    sol = th.solve_from_surface(f.phi, t.closure)
    if not sol.reaches_axis:
        return f" Its base pressure: not solved ({sol.message})."
    b = cal.bootstrap_chi2(f.base, classic.floor_pressure(sol, f.base_S, cq.FLOOR_COMPONENT))
    word = "**rejected**" if b.p < REJECT_P else "not rejected"
    return f" The base pressure it predicts (no parameter left): {b.text()}: {word}."


def _series_lines(f: perpile.PileFields) -> list[str]:
    """The centre series of eq. (psiex), as the report's psi_centre rows judge it."""
    if not f.psi_stress.size or np.sum((f.psi_S > 0) & (f.psi_S <= 0.6)) < 4:
        return []
    t = perpile.series_test(f)
    s = t.fit
    coef = ", ".join(
        f"{n} = {v:.3f} +- {e:.3f} (fit's {fe:.3f})"
        for n, v, e, fe in zip(
            ("alpha", "beta", "gamma"),
            (s.alpha, s.beta, s.gamma),
            t.errors,
            (s.alpha_err, s.beta_err, s.gamma_err),
        )
    )
    word = "**fit rejected**" if t.quality.rejected else "fit not rejected"
    return [
        f"Centre series of eq. (psiex) (0 < S <= {s.s_max:g}, {s.n_points} cells, fitted to "
        f"the report's Psi with its errors): diagonal chi2/dof = {s.chi2_dof:.2g}; calibrated "
        f"by a pile bootstrap, {t.test.text()}: {word}. {coef}; the errors are the "
        "bootstrap spread of refits.",
        "",
    ]


def _collapse_lines(f: perpile.PileFields) -> list[str]:
    if not len(f.collapse_cells):
        return ["Collapse of Psi(S, z): fewer than two rows with cells, not tested.", ""]
    t = perpile.collapse_test(f)
    c = t.rows.observed
    out = [
        f"Collapse of Psi(S, z) across heights (the report's: {c.n_curves} rows of the "
        f"unfolded field, Psi of the mean tensor; rms spread {c.rms:.3f} rad, chi2/dof "
        f"{c.chi2_dof:.3g} with jackknife errors): {t.rows.text()}: "
        + ("**rows differ**" if t.rows.test.p < REJECT_P else "collapse not rejected")
        + "."
    ]
    if t.bulk is not None:
        out.append(
            f"Without the floor row ({t.bulk.observed.n_curves} bulk rows): {t.bulk.text()}: "
            + ("**rows differ**" if t.bulk.test.p < REJECT_P else "collapse not rejected")
            + "."
        )
    return [" ".join(out), ""]


def _split_lines(f: perpile.PileFields) -> list[str]:
    """A label shuffle of the two halves of one ensemble (odd and even piles): the null
    case, where the chi2 law's p and the calibrated p should both be unremarkable."""
    out = []
    for what, a in (("Psi(S) cells", f.psi), ("base-pressure cells", f.base)):
        if a.shape[1] < 2 or a.shape[0] < 4:
            continue
        t = cal.shuffle_chi2(a[0::2], a[1::2], SPLIT_RESAMPLES)
        out.append(
            f"- {what}, odd against even piles: chi2 = {t.chi2:.4g} over {t.cells} cells, "
            f"chi2 law p = {_g(t.p_naive)}, calibrated p = {t.p_text}, rms {t.rms:.3g} "
            f"({100 * t.relative:.1f}%)"
        )
    if not out:
        return []
    return (
        ["Label shuffle within the ensemble (the same piles split in two, a null check):", ""]
        + out
        + [""]
    )


def _common(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices into a and b of the rows (cells) both hold."""
    ka = {tuple(np.atleast_1d(r).tolist()): i for i, r in enumerate(a)}
    pairs = [(ka[k], j) for j, r in enumerate(b) if (k := tuple(np.atleast_1d(r).tolist())) in ka]
    ia, ib = (np.array(x, dtype=np.int64) for x in zip(*pairs)) if pairs else ([], [])
    return np.asarray(ia, dtype=np.int64), np.asarray(ib, dtype=np.int64)


def floors_section(path: Path) -> list[str]:
    """A label shuffle between the floors at each (mu, N) both hold: the folded base
    pressure on the x cells both profiles have, Psi on the plaquettes both keep."""
    arrays = dict(np.load(path))
    fs = [perpile.PileFields.from_arrays(p, arrays) for p in perpile.points_in(arrays)]
    sources = ", ".join(f"`{s}`" for s in arrays.get("sources", []))
    lines = [
        "## The two floors, label shuffle",
        "",
        f"From {sources} ({path.name}). The piles' floor labels permuted "
        f"({SPLIT_RESAMPLES} permutations, `analysis.calibrated.shuffle_chi2`); the floors "
        f"differ where p < {REJECT_P:g}. Base pressure on the same x cells (each pile's "
        "profile in its own M g / (2 x_max)), Psi on the same plaquettes (absolute "
        "positions: the floors' piles differ in height and slope).",
        "",
        "| mu | N | piles | field | cells | chi2 | chi2 law p | calibrated p | rms | relative "
        "| floors |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    by = {}
    for f in fs:
        by.setdefault((f.mu, f.n), {})[f.floor] = f
    for (mu, n), group in sorted(by.items()):
        if not {"gripping", "fixed"} <= set(group):
            continue
        g, x = group["gripping"], group["fixed"]
        piles = f"{g.n_piles} gripping, {x.n_piles} fixed"
        for what, ia_ib, a, b in (
            ("base pressure", _common(g.base_x, x.base_x), g.base, x.base),
            ("Psi", _common(g.psi_cells, x.psi_cells), g.psi, x.psi),
        ):
            ia, ib = ia_ib
            if len(ia) < 2:
                continue
            t = cal.shuffle_chi2(a[:, ia], b[:, ib], SPLIT_RESAMPLES)
            word = "**differ**" if t.p < REJECT_P else "not told apart"
            lines.append(
                f"| {mu:g} | {n} | {piles} | {what} | {t.cells} | {t.chi2:.4g} | "
                f"{_g(t.p_naive)} | {t.p_text} | {t.rms:.3g} | {100 * t.relative:.1f}% | {word} |"
            )
    return lines + [""]


def report(fields: Path, out: Path, floors: Path | None = None) -> int:
    arrays = dict(np.load(fields))
    sources = ", ".join(f"`{s}`" for s in arrays.get("sources", []))
    lines = [
        "# Calibrated field tests (issue 22 section 5)",
        "",
        f"From {sources} ({fields.name}: per-pile fields on the closures' cells, "
        "`taichipile.figures.perpile`). Every chi2 is the diagonal one over the cells of the "
        "mean over piles, calibrated by a pile bootstrap "
        f"({cal.N_RESAMPLES} resamples, `analysis.calibrated.bootstrap_chi2`); on Psi the "
        "report's own (Psi of the mean tensor, its errors fixed), its null the bootstrap "
        "ensembles' deviations (`analysis.calibrated.bootstrap_residual_chi2`); a closure is "
        f"rejected where p < {REJECT_P:g} (`analysis.fits.REJECT_P`). 'chi2 law p' is what the "
        "chi2 law of the cell count would say of the same statistic; 'report's diagonal chi2' is "
        "the report's test (Psi of the mean tensor, jackknife errors; parameters fitted to it). "
        f"FPA: the paper: not in full agreement. Base pressure: {cq.FLOOR_ROW_LABEL}.",
        "",
    ]
    moved: list[str] = []
    for point in perpile.points_in(arrays):
        sec, mv = point_section(perpile.PileFields.from_arrays(point, arrays))
        lines += sec
        moved += mv
    lines += [
        "## Verdicts that calibration moves",
        "",
        *(f"- {m}" for m in moved),
        *(["- none"] if not moved else []),
        "",
        "No label shuffle between the two floor-row readings: the other reading's piles "
        "(N = 760, 430) are not among these recordings"
        + (" (the two floors: below)." if floors else "; nor is the other floor."),
        "",
    ]
    if floors is not None:
        lines += floors_section(floors)
    write_atomically(out, "\n".join(lines), label=f"report {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="calibrated_fields.py", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("collect", help="per-pile fields of the campaigns' recordings")
    c.add_argument("dirs", nargs="+", type=Path)
    c.add_argument("--out", type=Path, required=True)
    c.add_argument("--source", action="append", default=[], help="campaign argument to name")
    c.add_argument("--only", action="append", default=[], help="recording name prefix")
    r = sub.add_parser("report", help="calibrated.md from the per-pile fields")
    r.add_argument("--fields", type=Path, required=True)
    r.add_argument("--floors", type=Path, help="per-pile fields of both floors")
    r.add_argument("--out", type=Path, required=True)
    a = ap.parse_args(argv)
    if a.cmd == "collect":
        return collect(a.dirs, a.out, a.source, a.only)
    return report(a.fields, a.out, a.floors)


if __name__ == "__main__":
    sys.exit(main())
