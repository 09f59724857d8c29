"""The paper's bottom mechanism against the piles: the bottom function Psi(S) read from the
floor row (``Curves.bottom``), fitted by the quartic bottom model and fed into the theory
(:func:`taichipile.theory.solve_from_surface`), its floor traction against the measured base
pressure, and the dip every closure predicts against the measured one.

Reads, per mu (the point ``Data.largest`` picks): the floor row's Psi points
(``extract.psi_analysis(...).bottom``), the folded base pressure and its dip
(``dip.dip``: mean of the DIP_WINDOW cells minus the centre, per pile, over piles), and
the bulk closures of :mod:`.closures` for comparison.

* **bottom quartic**: :func:`taichipile.analysis.closure_tests.fit_bottom_quartic` (S_m,
  psi_max, axis slope; n - 3 dof), solved at the measured phi; its floor traction has no
  parameter left for the base pressure (chi^2 over all cells).
* **the paper's S_m**: the bottom model at S_m = 0.8 (the paper's "S_m ~ 0.8 for N ~ 1000"),
  which a quartic cannot reach (S_m < 0.7887, docs/theory.md), so the power model
  ``PowerBottomPsi`` with psi_max = (pi - 2 phi)/4, drawn beside the measured case.
* **dips**: each closure's floor traction read exactly as the measurement
  (``an.basepressure.window_dip`` on the same cells), against the measured dip.

Figure ``bottom_closure``; rows per mu: the bottom fit, the base pressure it predicts, the
predicted dips. A mu without bulk Psi points (a pile a few plaquettes high) still has its
bottom fit and the base pressure it predicts; the bulk closures' dips are left out there.

Calibration (issue 22 section 5): where the campaign's per-pile fields sit beside the
summary (:data:`.closures.PER_PILE_FILE`), the bottom fit's verdict is by its diagonal
chi^2 calibrated by a pile bootstrap over the floor cells every pile fills
(:func:`taichipile.figures.perpile.bottom_fit_test`, the full-covariance chi^2 beside it),
and the base pressure it predicts by a pile bootstrap of the chi^2 over the base cells
(:func:`taichipile.analysis.calibrated.bootstrap_chi2`), each with its effect size; without
them the verdict says "uncalibrated (per-pile fields not kept)".
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ... import analysis as an
from ... import paper
from ... import theory as th
from ...analysis import calibrated as cal
from ...analysis import closure_tests as ct
from ...analysis.basepressure import window_dip
from ...analysis.fits import REJECT_P
from ...theory import classic
from .. import extract as ex
from .. import perpile
from ..extract import Data, Unavailable
from . import closures as cq
from . import dip

NAME = "bottom_closure"
#: the paper's S_m ~ 0.8 (N ~ 1000), quoted in taichipile.paper
PAPER_S_M = paper.S_M.value
DIP_SIGMAS = 2.0  # a predicted dip within this many error bars of the measured one agrees


@dataclass(eq=False)
class BottomCase:
    point: ex.Point
    phi: float
    floor: tuple[np.ndarray, np.ndarray, np.ndarray]
    fit: ct.BottomFit | None
    solutions: dict[str, object]  # 'bottom quartic', 'S_m = 0.8' and the bulk closures
    base_test: ct.ModelTest | None
    predicted_dips: dict[str, float]
    measured_dip: an.Dip | None
    why: dict[str, str] = field(default_factory=dict)
    base: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # S, p, err (folded)
    fit_calibrated: perpile.BottomFitTest | None = None
    base_calibrated: cal.CalibratedChi2 | None = None
    calibration: str = cq.UNCALIBRATED

    @property
    def mu(self) -> float:
        return self.point.mu


def case(point: ex.Point) -> BottomCase:
    if "bottom_closure" not in point.cache:
        point.cache["bottom_closure"] = _case(point)
    return point.cache["bottom_closure"]


def _bulk(point: ex.Point, why: dict[str, str]):
    """(phi, the bulk closures' solutions, the base pressure): from the closures where
    the point has bulk Psi points, else phi from the Psi analysis and no closures."""
    try:
        bulk = cq.case(point)
        return bulk.phi, bulk.solutions, bulk.base
    except Unavailable as u:
        why["bulk closures"] = str(u)
    phi = ex.psi_analysis(point).phi
    if not 0.0 < phi < np.pi / 4:
        raise Unavailable(f"{point.label()}: phi = {phi:.3f} is outside the theory's (0, pi/4)")
    try:
        base = cq._base(point)
    except KeyError as e:
        why["base"] = f"no base pressure in the summary ({e})"
        base = None
    return phi, {}, base


def _case(point: ex.Point) -> BottomCase:
    why: dict[str, str] = {}
    phi, bulk_solutions, base = _bulk(point, why)
    pa = ex.psi_analysis(point)
    floor = pa.bottom if pa.bottom is not None else (np.zeros(0),) * 3
    fit = None
    sols: dict[str, object] = {}
    try:
        fit = ct.fit_bottom_quartic(*floor, phi)
        sol = th.solve_from_surface(phi, fit.psi)  # type: ignore[arg-type]
        if sol.reaches_axis:
            sols["bottom quartic"] = sol
        else:
            why["bottom quartic"] = sol.message
    except ValueError as e:
        why["bottom quartic"] = str(e)
    at_paper_s_m = th.solve_from_surface(phi, th.PowerBottomPsi(phi, PAPER_S_M))
    if at_paper_s_m.reaches_axis:
        sols[f"S_m = {PAPER_S_M:g}"] = at_paper_s_m
    for name, s in bulk_solutions.items():
        if s is not None:
            sols[name] = s
    base_test = None
    dips: dict[str, float] = {}
    measured = None
    if base is not None:
        S, p, e = base
        if "bottom quartic" in sols:
            pred = classic.floor_pressure(sols["bottom quartic"], S, cq.FLOOR_COMPONENT)
            base_test = ct.model_chi2(pred, p, e, "bottom quartic", 0)
        x_max = float(point.summary.mean("x_max"))
        for name, s in sols.items():
            prof = classic.floor_pressure(s, S, cq.FLOOR_COMPONENT)
            dips[name] = window_dip(S * x_max, prof, x_max)
        try:
            measured = dip.dip(point)
        except Unavailable as u:
            why["dip"] = str(u)
    return BottomCase(point, phi, floor, fit, sols, base_test, dips, measured, why, base)


def _calibrate(data: Data, c: BottomCase) -> None:
    """The calibrated tests of the case from the per-pile fields, where they exist and
    are on the summary's cells."""
    if c.fit_calibrated is not None or c.fit is None:
        return
    fields = cq.pile_fields_for(data, c.point)
    if isinstance(fields, str):
        c.calibration = fields
        return
    try:
        t = perpile.bottom_fit_test(fields)
    except ValueError as e:
        c.calibration = f"{cq.UNCALIBRATED}: {e}"
        return
    if not cq.same_cells(t.S, c.floor[0]):
        c.calibration = f"{cq.UNCALIBRATED}: {cq.OTHER_CELLS}"
        return
    c.fit_calibrated = t
    c.calibration = (
        f"calibrated by a pile bootstrap ({t.resamples} resamples of {fields.n_piles} piles) "
        f"over the {t.tested} floor cells every pile fills"
    )
    sol = c.solutions.get("bottom quartic")
    if sol is not None and c.base is not None and cq.same_cells(fields.base_S, c.base[0]):
        pred = classic.floor_pressure(sol, fields.base_S, cq.FLOOR_COMPONENT)
        c.base_calibrated = cal.bootstrap_chi2(fields.base, pred)


def cases(data: Data) -> dict[float, BottomCase | str]:
    out: dict[float, BottomCase | str] = {}
    for mu in data.mus():
        try:
            out[mu] = case(data.largest(mu))
            _calibrate(data, out[mu])  # type: ignore[arg-type]
        except Unavailable as u:
            out[mu] = str(u)
    if not any(isinstance(c, BottomCase) for c in out.values()):
        raise Unavailable("no mu has the bulk and floor Psi the bottom closure needs")
    return out


# --------------------------------------------------------------------------- rows
def _dip_verdict(c: BottomCase) -> str:
    d = c.measured_dip
    if d is None or not np.isfinite(d.err) or d.err <= 0:
        return "no error bar"
    agree = [n for n, v in c.predicted_dips.items() if abs(v - d.depth) <= DIP_SIGMAS * d.err]
    differ = [n for n in c.predicted_dips if n not in agree]
    parts = []
    if differ:
        parts.append("**differs**: " + ", ".join(differ))
    if agree:
        parts.append("consistent: " + ", ".join(agree))
    return "; ".join(parts)


def _rejected(rejected: bool) -> str:
    return "**rejected**" if rejected else "not rejected"


def _fit_verdict(c: BottomCase) -> str:
    t = c.fit_calibrated
    if t is None:
        word = "**fit rejected**" if c.fit.test.quality.rejected else "fit not rejected"  # type: ignore[union-attr]
        return f"{word} ({c.calibration})"
    return "**fit rejected**" if t.calibrated.p < REJECT_P else "fit not rejected"  # type: ignore[attr-defined]


def _fit_calibrated_text(c: BottomCase) -> str:
    t = c.fit_calibrated
    if t is None:
        return ""
    return (
        f"; over the {t.tested} cells every pile fills, calibrated: {t.calibrated.text()}; "  # type: ignore[attr-defined]
        f"full covariance (a check): {t.full.text()} (condition number {t.condition:.2g})"
    )


def rows(data: Data) -> list:
    from ..rows import Row, fmt

    out = []
    for mu, c in cases(data).items():
        if not isinstance(c, BottomCase):
            out.append(Row(f"bottom function from the floor row, mu = {mu:g}", "-", "n/a", c, "-"))
            continue
        lab = c.point.label()
        if c.fit is None:
            out.append(
                Row(
                    f"bottom function from the floor row, mu = {mu:g}",
                    "-",
                    "n/a",
                    f"{lab}: {c.why.get('bottom quartic', '')}",
                    "-",
                )  # fmt: skip
            )
        else:
            f = c.fit
            q = f.test.quality
            out.append(
                Row(
                    f"bottom function from the floor row, mu = {mu:g}",
                    f"a quartic with one maximum at S_m ~ {PAPER_S_M:g} (N ~ 1000)",
                    f"S_m = {fmt(f.S_m, f.S_m_err)}, psi_max = {fmt(f.psi_max, f.psi_max_err)} "
                    f"rad, Psi'(0) = {f.slope0:.3g}; {q.text()}" + _fit_calibrated_text(c),
                    f"{lab}: {len(c.floor[0])} plaquettes of the floor row (folded), quartic "
                    f"bottom model fitted (3 parameters); {c.calibration}",
                    _fit_verdict(c),
                    value=f.S_m,
                    err=f.S_m_err,
                    paper_value=PAPER_S_M,
                )
            )
        if c.base_test is not None:
            b = c.base_calibrated
            out.append(
                Row(
                    f"base pressure from the bottom closure, mu = {mu:g}",
                    "the bottom function makes the dip (section 'Consequences of breaking of "
                    "scaling at the bottom')",
                    c.base_test.quality.text() + ("" if b is None else f"; calibrated: {b.text()}"),
                    f"{lab}: floor traction 2(s_zz^2 + s_xz^2)^(1/2) of the fitted quartic at "
                    f"phi = {c.phi:.3f}, no parameter left; "
                    + (
                        f"calibrated by a pile bootstrap ({b.resamples} resamples of "
                        f"{c.point.n_piles} piles)"
                        if b is not None
                        else cq.UNCALIBRATED
                    ),
                    _rejected(b.p < REJECT_P)
                    if b is not None
                    else f"{_rejected(c.base_test.rejected)} ({cq.UNCALIBRATED})",
                )
            )
        if c.measured_dip is not None and c.predicted_dips:
            d = c.measured_dip
            preds = ", ".join(f"{n} {v:+.3f}" for n, v in c.predicted_dips.items())
            out.append(
                Row(
                    f"dip predicted by the closures, mu = {mu:g}",
                    "FPA/OSL: V-shaped dip; the paper: dip from the bottom function",
                    f"measured {fmt(d.depth, d.err)}; predicted: {preds}",
                    f"{lab}: window {an.basepressure.DIP_WINDOW} x_max minus the centre, on "
                    "the measured cells, in M g/(2 x_max)",
                    _dip_verdict(c),
                    value=d.depth,
                    err=d.err,
                )
            )
    return out


def discussion(data: Data) -> list[str]:
    cs = [c for c in cases(data).values() if isinstance(c, BottomCase)]
    fits = "; ".join(
        f"mu = {c.mu:g}: S_m = {c.fit.S_m:.3f}, {c.fit.test.quality.text()}, "
        + (
            f"calibrated p = {c.fit_calibrated.calibrated.p_text}: {_fit_verdict(c)}"  # type: ignore[attr-defined]
            if c.fit_calibrated is not None
            else _fit_verdict(c)
        )
        for c in cs
        if c.fit is not None
    )
    return [
        "Bottom function: the quartic bottom model fitted to the floor row's Psi(S) "
        f"({fits}) and solved at the measured phi gives the floor traction the paper's "
        "mechanism predicts; the power model at the paper's S_m = 0.8 (beyond any quartic) is "
        "drawn beside it. The dip rows read every closure's profile with the measurement's "
        "own window rule."
    ]


# --------------------------------------------------------------------------- figure
def fig_bottom(data: Data, path: Path, dpi: float) -> Path:
    from ...render import style

    cs = [c for c in cases(data).values() if isinstance(c, BottomCase)]
    fig = style.figure(4.0 * len(cs), 6.6)
    axes = np.array(fig.subplots(2, len(cs), squeeze=False))
    Ss = np.linspace(0.0, 1.0, 401)
    colours = {"bottom quartic": "tab:red", f"S_m = {PAPER_S_M:g}": "tab:purple"}
    colours.update(cq.COLOURS)
    for k, c in enumerate(cs):
        top, bot = axes[0, k], axes[1, k]
        S, v, e = c.floor
        if len(S):
            top.errorbar(S, v, yerr=e, fmt="o", ms=2.5, color="0.4", capsize=1,
                         label="floor row")  # fmt: skip
        for name in ("bottom quartic", f"S_m = {PAPER_S_M:g}"):
            s = c.solutions.get(name)
            if s is not None:
                top.plot(Ss, s.psi(Ss), color=colours[name], lw=1.5, label=name)  # type: ignore[attr-defined]
        top.set_xlabel("S")
        top.set_ylabel("\u03a8 at the floor (rad)")
        top.set_ylim(-0.3, 1.0)
        top.grid(alpha=0.3)
        top.legend(fontsize=style.LEGEND_SIZE)
        style.title(top, f"\u03bc = {c.mu:g}, N = {c.point.n}, \u03c6 = {c.phi:.3f}")
        if c.base is not None:
            bS, bp, be = c.base
            bot.errorbar(bS, bp, yerr=be, fmt="o", ms=3, color="0.3", capsize=1.5, label="data")
        for name in ("bottom quartic", f"S_m = {PAPER_S_M:g}", "tanh"):
            s = c.solutions.get(name)
            if s is not None:
                lab = name + ("" if name != "tanh" else " (bulk closure)")
                bot.plot(Ss, classic.floor_pressure(s, Ss, cq.FLOOR_COMPONENT),
                         color=colours[name], lw=1.5, label=lab)  # fmt: skip
        bot.set_xlabel("S = x / x_max")
        bot.set_ylabel("p / (M g / 2 x_max)")
        bot.set_xlim(0, 1.02)
        bot.grid(alpha=0.3)
        bot.legend(fontsize=style.LEGEND_SIZE, loc="lower left")
    style.suptitle(
        fig,
        "The bottom function (floor row) fitted by the quartic bottom model and its base "
        f"pressure, beside the bottom model at the paper's S_m = {PAPER_S_M:g} - campaign "
        f"{data.label}",
    )
    return cq._save(fig, path, dpi)


FIGURES: dict[str, Callable[[Data, Path, float], Path]] = {"bottom_closure": fig_bottom}
