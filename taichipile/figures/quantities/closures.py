"""Closures of the stress equations against the measured piles: FPA, OSL and the paper's
tanh closure (eq. psifit) on the measured Psi(S), the base pressure and the stresses at the
axis, each at the measured angle of repose of every mu the campaign has.

Reads, per mu, the standard point that stands for it (``Data.largest``): the bulk Psi(S)
points (``extract.psi_analysis(...).points``: the folded field's rows z >= 2 plaquettes
without the floor row, ``Curves.bulk``), the folded base pressure (footprint, |F|, in
M g/(2 x_max), at S = x/x_max with x_max the mean reach of the piles) and the scaled
stresses s_zz, s_xx of the bulk rows at the axis column (S = 0).

The closures (:mod:`taichipile.theory.classic`, :mod:`taichipile.theory.scaling`):

* **FPA**: Psi = (pi - 2 phi)/4, no free parameter: chi^2 over all points;
* **OSL**: s_zz = eta s_xx + mu |s_xz| with incipient failure at the surface; eta fitted to
  the Psi(S) points (:func:`taichipile.analysis.closure_tests.fit_osl_eta`), n - 1 dof;
* **tanh** (the paper's): Psi = ((pi - 2 phi)/4) tanh(beta S)/tanh(beta), beta fitted to the
  same points, n - 1 dof, and its stresses from :func:`taichipile.theory.solve_from_surface`.

The base pressure and the axis stresses are predicted with the parameters fitted to Psi, so
no parameter is left for them: chi^2 over all their points. A model is rejected when
p < REJECT_P (:mod:`taichipile.analysis.fits`).

Calibration (issue 22 section 5). Plaquettes and rows of one pile are correlated, so the
chi^2 law of a diagonal chi^2 over them is not its distribution. Where the campaign's
per-pile fields exist (``PER_PILE_FILE`` beside the summary, or :func:`use_per_pile`;
written by ``apps/calibrated_fields.py`` with :mod:`taichipile.figures.perpile`) every
chi^2 of these rows is calibrated by a pile bootstrap
(:func:`taichipile.analysis.calibrated.bootstrap_chi2`), reported with its rms effect
size, and the verdict uses the calibrated p; without them the verdict says
"uncalibrated (per-pile fields not kept)". The axis values are quoted as a mean over the
rows only where the rows' constancy passes (:func:`~taichipile.analysis.calibrated.constant_mean`;
with per-pile fields its calibrated form :func:`~taichipile.analysis.calibrated.row_mean`,
whose error is the bootstrap spread of the mean).
FPA is labelled as the paper labels it (not in full agreement), and the base-pressure
closures, judged on the floor row, as the bottom boundary a bulk closure need not describe.

Figures: ``closures_psi`` (Psi(S) per mu), ``closures_basep`` (base pressure per mu),
``closures_stress`` (s_zz, s_xx, s_xz against S at mu ~ 1). Rows: per mu, one for Psi, one
for the base pressure, one each for s_zz(0) and s_xx(0).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ... import analysis as an
from ... import theory as th
from ...analysis import calibrated as cal
from ...analysis import closure_tests as ct
from ...analysis.fits import REJECT_P
from ...theory import classic
from .. import extract as ex
from .. import perpile
from ..extract import Data, Unavailable
from ..plots import _save

NAME = "closures"
MODELS = ("FPA", "OSL", "tanh")
COLOURS = {"FPA": "tab:orange", "OSL": "tab:green", "tanh": "tab:blue"}
#: the measured base pressure is |F| of the floor force (an.base_pressure's default)
FLOOR_COMPONENT = "magnitude"
#: the eta range of the OSL fit
ETA_RANGE = (0.05, 20.0)
#: a fitted tanh beta below this sits at an.fit_psi_tanh's lower bound (1e-6)
TANH_BETA_FLOOR = 1e-3
#: the per-pile fields of a campaign (:mod:`taichipile.figures.perpile`), looked for
#: beside its summary unless ``use_per_pile`` names another file
PER_PILE_FILE = "per_pile_fields.npz"
#: how the report labels the closures the paper itself qualifies
PAPER_LABEL = {"FPA": "FPA (the paper: not in full agreement)"}
FLOOR_ROW_LABEL = "bottom boundary; the paper: a bulk closure need not describe it"
UNCALIBRATED = "uncalibrated (per-pile fields not kept)"
OTHER_CELLS = "the per-pile fields are on other cells than the summary's"


@dataclass(eq=False)
class Case:
    """One mu: the measured points, the three closures and their tests."""

    point: ex.Point
    phi: float
    psi_points: tuple[np.ndarray, np.ndarray, np.ndarray]
    solutions: dict[str, object]  # name -> an object with at(S) (None: no solution)
    psi_of: dict[str, Callable[[np.ndarray], np.ndarray]]
    psi_tests: dict[str, ct.ModelTest]
    base: tuple[np.ndarray, np.ndarray, np.ndarray] | None  # S = x/x_max, p, err
    base_tests: dict[str, ct.ModelTest]
    axis: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]  # 'zz'/'xx' -> (z, v, err)
    axis_tests: dict[str, dict[str, ct.ModelTest]]
    why: dict[str, str] = field(default_factory=dict)
    calibrated: Calibrated | None = None  # set by cases() where per-pile fields exist
    calibration: str = UNCALIBRATED  # what the rows say about the calibration

    @property
    def mu(self) -> float:
        return self.point.mu


def _tanh(phi: float, S: np.ndarray, v: np.ndarray, e: np.ndarray):
    fit = an.fit_psi_tanh((S, v, e), phi=phi)
    psi = th.TanhPsi(phi, fit.beta)
    test = ct.model_chi2(psi(S), v, e, "tanh", 1, fit.beta, fit.err)
    sol = th.solve_from_surface(phi, psi)
    return psi, test, (sol if sol.reaches_axis else None)


def _base(point: ex.Point) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    bp = point.summary.base_pressure(folded=True)
    x_max = float(point.summary.mean("x_max"))
    S = np.asarray(bp["x"], dtype=float) / x_max
    keep = perpile.base_cells(bp["x"], bp["p"], bp["err"], x_max)
    return S[keep], np.asarray(bp["p"])[keep], np.asarray(bp["err"])[keep]


def _axis(point: ex.Point) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    pts = perpile.axis_points(ex.stress_field(point, folded=True))
    return {comp: (z, v, e) for comp, (z, v, e, _, _) in pts.items()}


def fit_models(phi: float, S: np.ndarray, v: np.ndarray, e: np.ndarray):
    """The three closures at ``phi`` with their parameters fitted to the Psi points
    (S, v, e): (solutions, Psi functions, tests on those points, reasons)."""
    why: dict[str, str] = {}
    sols: dict[str, object] = {"FPA": classic.fpa(phi)}
    psi_of: dict[str, Callable] = {"FPA": lambda s, p=phi: classic.fpa_psi(p, s)}
    tests = {"FPA": ct.model_chi2(classic.fpa_psi(phi, S), v, e, "FPA")}
    osl_test = ct.fit_osl_eta(S, v, e, phi, ETA_RANGE)
    tests["OSL"] = osl_test
    sols["OSL"] = classic.osl(phi, osl_test.param)
    psi_of["OSL"] = sols["OSL"].psi  # type: ignore[attr-defined]
    try:
        tanh_psi, tests["tanh"], sols["tanh"] = _tanh(phi, S, v, e)
        psi_of["tanh"] = tanh_psi
        if sols["tanh"] is None:
            why["tanh"] = "the tanh closure's solution does not reach the axis"
    except (ValueError, RuntimeError) as ex_:
        why["tanh"] = f"tanh fit failed: {ex_}"
        sols["tanh"] = None
    return sols, psi_of, tests, why


def case(point: ex.Point) -> Case:
    """The closures against one point (computed once per point)."""
    if "closures" not in point.cache:
        point.cache["closures"] = _case(point)
    return point.cache["closures"]


def _case(point: ex.Point) -> Case:
    pa = ex.psi_analysis(point)
    phi = pa.phi
    if not 0.0 < phi < math.pi / 4:
        raise Unavailable(f"{point.label()}: phi = {phi:.3f} is outside the theory's (0, pi/4)")
    S, v, e = pa.points
    good = np.isfinite(e) & (e > 0)
    if good.sum() < 3:
        raise Unavailable(f"{point.label()}: {int(good.sum())} bulk Psi points with errors")
    S, v, e = S[good], v[good], e[good]
    sols, psi_of, tests, why = fit_models(phi, S, v, e)
    base = None
    base_tests: dict[str, ct.ModelTest] = {}
    try:
        base = _base(point)
        for name, sol in sols.items():
            if sol is not None:
                pred = classic.floor_pressure(sol, base[0], FLOOR_COMPONENT)
                base_tests[name] = ct.model_chi2(pred, base[1], base[2], name)
    except KeyError as ex_:
        why["base"] = f"no base pressure in the summary ({ex_})"
    axis = _axis(point)
    axis_tests: dict[str, dict[str, ct.ModelTest]] = {}
    for comp, (_, av, ae) in axis.items():
        axis_tests[comp] = {
            name: ct.model_chi2(np.full(av.shape, sol.axis[f"s_{comp}"]), av, ae, name)  # type: ignore[attr-defined]
            for name, sol in sols.items()
            if sol is not None
        }
    return Case(point, phi, (S, v, e), sols, psi_of, tests, base, base_tests, axis, axis_tests, why)


@dataclass(frozen=True)
class Calibrated:
    """The closures' tests on per-pile fields (:mod:`taichipile.figures.perpile`): a pile
    bootstrap of the chi^2 over the Psi cells, the base-pressure cells and the axis rows
    per model (:func:`taichipile.analysis.calibrated.bootstrap_chi2`), and the mean of
    each axis component over its rows where their calibrated constancy passes
    (:func:`taichipile.analysis.calibrated.row_mean`)."""

    psi: dict[str, cal.CalibratedChi2]
    base: dict[str, cal.CalibratedChi2]
    axis: dict[str, dict[str, cal.CalibratedChi2]]
    axis_means: dict[str, cal.RowMean]
    n_piles: int
    psi_statistic: str = "the mean over piles of each pile's own Psi"


def calibrated_tests(
    sols: dict[str, object],
    psi_of: dict[str, Callable],
    fields: perpile.PileFields,
    resamples: int = cal.N_RESAMPLES,
    seed: int = 0,
) -> Calibrated:
    """Each closure (its parameters fitted as the report fits them) against the per-pile
    fields, calibrated by a pile bootstrap. On Psi: the report's own statistic (Psi of
    the mean tensor, its jackknife errors) where the fields keep the per-pile stress on
    the Psi cells, its null from the bootstrap ensembles' mean tensors
    (:func:`taichipile.analysis.calibrated.bootstrap_residual_chi2`); else the mean over
    piles of each pile's own Psi (:func:`~taichipile.analysis.calibrated.bootstrap_chi2`),
    which differs from the report's Psi where a cell's tensors turn from pile to pile."""
    statistic = Calibrated.psi_statistic
    if fields.psi_stress.size:
        reps = perpile.psi_replicates(fields, resamples, seed)
        v, e = fields.psi_of_mean, fields.psi_err
        psi = {
            name: cal.bootstrap_residual_chi2(
                v - f(fields.psi_S), e, reps, v, angle=True, reference=f(fields.psi_S)
            )
            for name, f in psi_of.items()
        }
        statistic = "the report's Psi (of the mean tensor)"
    else:
        psi = {
            name: cal.bootstrap_chi2(fields.psi, f(fields.psi_S), resamples, seed)
            for name, f in psi_of.items()
        }
    base = {
        name: cal.bootstrap_chi2(
            fields.base,
            classic.floor_pressure(sol, fields.base_S, FLOOR_COMPONENT),
            resamples,
            seed,
        )
        for name, sol in sols.items()
        if sol is not None and fields.base.shape[1]
    }
    axis: dict[str, dict[str, cal.CalibratedChi2]] = {}
    means: dict[str, cal.RowMean] = {}
    for comp, a in fields.axis.items():
        if a.shape[1] == 0:
            continue
        axis[comp] = {
            name: cal.bootstrap_chi2(a, np.full(a.shape[1], sol.axis[f"s_{comp}"]), resamples, seed)  # type: ignore[attr-defined]
            for name, sol in sols.items()
            if sol is not None
        }
        means[comp] = cal.row_mean(a, resamples, seed)[0]
    return Calibrated(psi, base, axis, means, len(fields.pile_phi), statistic)


def use_per_pile(data: Data, path: str | Path) -> None:
    """Read the campaign's per-pile fields from ``path`` (default: PER_PILE_FILE beside
    the summary)."""
    data.cache["per_pile_path"] = Path(path)
    data.cache.pop("per_pile", None)


def _per_pile(data: Data) -> dict[str, np.ndarray] | None:
    if "per_pile" not in data.cache:
        path = data.cache.get("per_pile_path") or Path(data.root) / PER_PILE_FILE
        data.cache["per_pile"] = dict(np.load(path)) if Path(path).is_file() else None
    return data.cache["per_pile"]


def pile_fields_for(data: Data, point: ex.Point) -> perpile.PileFields | str:
    """The point's per-pile fields (PER_PILE_FILE beside the summary, or
    :func:`use_per_pile`), or what the rows say about their absence."""
    arrays = _per_pile(data)
    if arrays is None:
        return UNCALIBRATED
    try:
        return perpile.PileFields.from_arrays(point.name, arrays)
    except KeyError:
        return f"{UNCALIBRATED}: none for this point"


def same_cells(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.allclose(a, b, rtol=1e-4, atol=1e-6))


def _calibrate(data: Data, c: Case) -> None:
    if c.calibrated is not None:
        return
    fields = pile_fields_for(data, c.point)
    if isinstance(fields, str):
        c.calibration = fields
        return
    base_ok = c.base is None or same_cells(fields.base_S, c.base[0])
    if not (same_cells(fields.psi_S, c.psi_points[0]) and base_ok):
        c.calibration = f"{UNCALIBRATED}: {OTHER_CELLS}"
        return
    c.calibrated = calibrated_tests(c.solutions, c.psi_of, fields)
    c.calibration = (
        f"calibrated by a pile bootstrap ({cal.N_RESAMPLES} resamples of {fields.n_piles} piles)"
    )


def cases(data: Data) -> dict[float, Case | str]:
    """Every mu of the campaign: its :class:`Case`, or the reason there is none; with
    per-pile fields (PER_PILE_FILE, :func:`use_per_pile`) each case's calibrated tests."""
    out: dict[float, Case | str] = {}
    for mu in data.mus():
        try:
            out[mu] = case(data.largest(mu))
            _calibrate(data, out[mu])  # type: ignore[arg-type]
        except Unavailable as u:
            out[mu] = str(u)
    if not any(isinstance(c, Case) for c in out.values()):
        raise Unavailable(
            "no mu has bulk Psi points to test the closures on: "
            + "; ".join(f"mu = {m:g}: {c}" for m, c in out.items())
        )
    return out


# --------------------------------------------------------------------------- rows
def _test_text(t: ct.ModelTest, phi: float) -> str:
    q = t.quality
    par = ""
    if t.name == "tanh" and t.param < TANH_BETA_FLOOR:
        par = "beta at the fit's lower bound (Psi linear in S), "
    elif t.n_params and math.isfinite(t.param):
        sym = {"OSL": "eta", "tanh": "beta"}.get(t.name, "param")
        par = f"{sym} = {ex_fmt(t.param, t.param_err)}, "
        if t.name == "OSL":
            if not ETA_RANGE[0] * 1.001 < t.param < ETA_RANGE[1] / 1.001:
                par += "at the fit's bound, "
            lo, hi = classic.admissible_eta(phi)
            if not lo <= t.param <= hi:
                par += f"outside the Coulomb-admissible [{lo:.3f}, {hi:.3f}] (Y(0) > 1), "
    return f"{_name(t.name)}: {par}{q.text()}"


def ex_fmt(v: float, e: float) -> str:
    from ..rows import fmt

    return fmt(v, e)


def _name(n: str) -> str:
    return PAPER_LABEL.get(n, n)


def _verdict(
    tests: dict[str, ct.ModelTest],
    calibrated: dict[str, cal.CalibratedChi2] | None = None,
    floor_row: bool = False,
) -> str:
    """Rejected and not rejected models: by the calibrated p where there is one (p <
    REJECT_P), else by the chi2 law with diagonal errors, and then said so."""
    if calibrated:
        rej = [n for n, t in calibrated.items() if t.p < REJECT_P]
        ok = [n for n, t in calibrated.items() if t.p >= REJECT_P]
    else:
        rej = [n for n, t in tests.items() if t.rejected]
        ok = [n for n, t in tests.items() if t.quality.known and not t.rejected]
    parts = []
    if rej:
        parts.append("**rejected**: " + ", ".join(map(_name, rej)))
    if ok:
        parts.append("not rejected: " + ", ".join(map(_name, ok)))
    text = "; ".join(parts) or "no test"
    if not calibrated:
        text += f" ({UNCALIBRATED})"
    if floor_row:
        text += f"; {FLOOR_ROW_LABEL}"
    return text


def _calibrated_text(
    tests: dict[str, cal.CalibratedChi2] | None, statistic: str = "per-pile values"
) -> str:
    if not tests:
        return ""
    return f"; calibrated (pile bootstrap of {statistic}): " + "; ".join(
        f"{n}: calibrated p = {t.p_text} (chi2 law {t.p_naive:.2g}), rms {t.rms:.3g} "
        f"({100 * t.relative:.1f}%)"
        for n, t in tests.items()
    )


def axis_mean_text(m: cal.RowMean, rows: int) -> str:
    """The axis value over its rows: quoted only where their constancy passes."""
    if m.quotable:
        return (
            f"{ex_fmt(m.value, m.err)} (weighted mean of {rows} bulk rows; their "
            f"constancy: {m.quality.text()})"
        )
    return f"no mean quoted: the {rows} bulk rows are not constant ({m.quality.text()})"


def rows(data: Data) -> list:
    from ..rows import Row

    out = []
    for mu, c in cases(data).items():
        if not isinstance(c, Case):
            out.append(Row(f"closures against Psi(S), mu = {mu:g}", "-", "n/a", c, "-"))
            continue
        lab = c.point.label()
        cb = c.calibrated
        S, _, _ = c.psi_points
        out.append(
            Row(
                f"closures against Psi(S), mu = {mu:g}",
                "FPA 'quite plausible' (text; not in full agreement); tanh closure eq. (psifit)",
                "; ".join(_test_text(t, c.phi) for t in c.psi_tests.values())
                + _calibrated_text(cb.psi if cb else None, cb.psi_statistic if cb else ""),
                f"{lab}: {len(S)} bulk plaquettes (folded, rows z >= 4.8 without the floor row), "
                f"phi = {c.phi:.3f} measured; {c.calibration}",
                _verdict(c.psi_tests, cb.psi if cb else None),
            )
        )
        if c.base is not None:
            out.append(
                Row(
                    f"closures against the base pressure, mu = {mu:g}",
                    "FPA and OSL predict a central dip (96WCCB); the tanh closure none",
                    "; ".join(f"{n}: {t.quality.text()}" for n, t in c.base_tests.items())
                    + _calibrated_text(cb.base if cb else None),
                    f"{lab}: {len(c.base[0])} cells of the folded footprint |F| profile at "
                    "S = x/x_max, parameters from the Psi fits (none left free); " + c.calibration,
                    _verdict(c.base_tests, cb.base if cb else None, floor_row=True),
                )
            )
        for comp, (_z, v, e) in c.axis.items():
            if len(v) == 0:
                continue
            mean = cb.axis_means.get(comp) if cb else None
            mean = mean or cal.constant_mean(v, e)
            preds = ", ".join(
                f"{n} {s.axis[f's_{comp}']:.3f}" for n, s in c.solutions.items() if s is not None
            )
            out.append(
                Row(
                    f"s_{comp}(0) at the axis, mu = {mu:g}",
                    f"closures at the measured phi: {preds}",
                    axis_mean_text(mean, len(v))
                    + _calibrated_text(cb.axis.get(comp) if cb else None),
                    f"{lab}: scaled stress (triangle density) in the axis column; each "
                    f"closure tested by chi2 over the rows; {c.calibration}",
                    _verdict(c.axis_tests[comp], cb.axis.get(comp) if cb else None),
                    value=mean.value,
                    err=mean.err,
                )
            )
    return out


def discussion(data: Data) -> list[str]:
    cs = {mu: c for mu, c in cases(data).items() if isinstance(c, Case)}
    psi_rej = {mu: [n for n, t in c.psi_tests.items() if t.rejected] for mu, c in cs.items()}
    etas = ", ".join(
        f"{ex_fmt(c.psi_tests['OSL'].param, c.psi_tests['OSL'].param_err)} (mu = {mu:g})"
        for mu, c in cs.items()
    )
    lines = [
        "Closures: FPA (Psi = (pi - 2 phi)/4 everywhere), OSL (s_zz = eta s_xx + mu |s_xz|, "
        "surface at incipient failure, eta fitted) and the paper's tanh closure (beta fitted) "
        "are solved exactly or numerically at each mu's measured phi "
        "(taichipile.theory.classic, docs/theory.md). Rejected on Psi(S): "
        + "; ".join(f"mu = {mu:g}: {', '.join(r) or 'none'}" for mu, r in psi_rej.items())
        + f". Fitted eta: {etas}. All three closures put Psi = (pi - 2 phi)/4 at the "
        "surface, and FPA everywhere outside the axis; the measured Psi near the surface "
        "lies above it (the report's 'Psi near the surface' row), and every chi2 includes "
        "those points.",
    ]
    bp = {mu: [n for n, t in c.base_tests.items() if t.rejected] for mu, c in cs.items()}
    lines.append(
        "Base pressure: FPA and OSL predict a V-shaped dip with its rim on the characteristic "
        "S* from the apex (S* = t tan((pi - 2 phi)/4) for FPA), the tanh closure a maximum at "
        "the axis. Rejected on the base pressure: "
        + "; ".join(f"mu = {mu:g}: {', '.join(r) or 'none'}" for mu, r in bp.items())
        + ". The base is the floor row, where Psi follows the bottom function, not the bulk's "
        "closure (the paper's point): a bulk closure need not describe it."
    )
    return lines


# --------------------------------------------------------------------------- figures
def _panels(data: Data, height: float = 3.0):
    from ...render import style

    cs = [c for c in cases(data).values() if isinstance(c, Case)]
    ncol = min(3, len(cs))
    nrow = math.ceil(len(cs) / ncol)
    fig = style.figure(4.4 * ncol, height * nrow + 0.6)
    axes = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False)).ravel()
    for ax in axes[len(cs) :]:
        ax.set_visible(False)
    return fig, cs, axes


def fig_psi(data: Data, path: Path, dpi: float) -> Path:
    from ...render import style

    fig, cs, axes = _panels(data)
    Ss = np.linspace(0.0, 1.0, 401)
    for c, ax in zip(cs, axes):
        S, v, e = c.psi_points
        ax.errorbar(S, v, yerr=e, fmt="o", ms=2.5, color="0.4", alpha=0.6, capsize=1,
                    label=f"data, {c.point.n_piles} piles")  # fmt: skip
        for name in MODELS:
            f = c.psi_of.get(name)
            if f is None:
                continue
            t = c.psi_tests[name]
            ax.plot(Ss[1:], f(Ss[1:]), color=COLOURS[name], lw=1.5,
                    label=f"{name}: \u03c7\u00b2/dof = {t.quality.chi2_dof:.2g}")  # fmt: skip
        ax.set_ylim(-0.3, 1.7)
        ax.set_xlabel("S")
        ax.set_ylabel("\u03a8 (rad)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=style.LEGEND_SIZE, loc="upper left")
        style.title(ax, f"\u03bc = {c.mu:g}, N = {c.point.n}, \u03c6 = {c.phi:.3f}")
    style.suptitle(
        fig,
        f"\u03a8(S) of the bulk against FPA, OSL (\u03b7 fitted) and the tanh closure "
        f"(\u03b2 fitted) at the measured \u03c6 - campaign {data.label}",
    )
    return _save(fig, path, dpi)


def fig_basep(data: Data, path: Path, dpi: float) -> Path:
    from ...render import style

    fig, cs, axes = _panels(data)
    Ss = np.linspace(0.0, 1.0, 401)
    for c, ax in zip(cs, axes):
        if c.base is not None:
            S, p, e = c.base
            ax.errorbar(S, p, yerr=e, fmt="o", ms=3, color="0.3", capsize=1.5,
                        label=f"data (folded, |F|), {c.point.n_piles} piles")  # fmt: skip
        for name in MODELS:
            sol = c.solutions.get(name)
            if sol is None:
                continue
            t = c.base_tests.get(name)
            lab = name + (f": \u03c7\u00b2/dof = {t.quality.chi2_dof:.2g}" if t else "")
            ax.plot(Ss, classic.floor_pressure(sol, Ss, FLOOR_COMPONENT), color=COLOURS[name],
                    lw=1.5, label=lab)  # fmt: skip
        ax.set_xlabel("S = x / x_max")
        ax.set_ylabel("p / (M g / 2 x_max)")
        ax.set_xlim(0, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=style.LEGEND_SIZE, loc="lower left")
        style.title(ax, f"\u03bc = {c.mu:g}, N = {c.point.n}, \u03c6 = {c.phi:.3f}")
    style.suptitle(
        fig,
        "Base pressure against the closures' floor traction 2(s_zz\u00b2 + s_xz\u00b2)^\u00bd, "
        f"parameters from the \u03a8 fits - campaign {data.label}",
    )
    return _save(fig, path, dpi)


def fig_stress(data: Data, path: Path, dpi: float) -> Path:
    from ...render import style

    mu = data.nearest_mu(1.0)
    c = case(data.largest(mu))
    field_ = ex.stress_field(c.point, folded=True)
    fig = style.figure(13.0, 4.2)
    axes = fig.subplots(1, 3)
    Ss = np.linspace(0.0, 1.0, 401)
    for ax, comp in zip(axes, ("zz", "xx", "xz")):
        cur = an.scaled_curves(field_, comp).bulk(ex.BOTTOM_ROWS)
        cols = style.sequence_colours(len(cur.z))
        for k, (z, col) in enumerate(zip(cur.z, cols)):
            keep = np.isfinite(cur.S[k]) & (cur.S[k] >= 0) & (cur.S[k] <= 1.2)
            ax.errorbar(cur.S[k][keep], cur.value[k][keep], yerr=cur.err[k][keep], fmt="o",
                        ms=2.5, color=col, alpha=0.7, capsize=1, lw=0.7,
                        label=f"z = {z:.1f}" if k % 2 == 0 else None)  # fmt: skip
        for name in MODELS:
            sol = c.solutions.get(name)
            if sol is not None:
                vals = sol.at(Ss)  # type: ignore[attr-defined]
                idx = {"xx": 0, "xz": 1, "zz": 2}[comp]
                ax.plot(Ss, vals[idx], color=COLOURS[name], lw=1.8, label=name)
        ax.set_xlabel("S")
        ax.set_ylabel(f"s_{comp}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=style.LEGEND_SIZE - 1, ncol=2)
        style.title(ax, f"s_{comp}(S, z), bulk rows")
    style.suptitle(
        fig,
        f"Scaled stresses at \u03bc = {mu:g}, N = {c.point.n} (\u03c6 = {c.phi:.3f}) against "
        "FPA, OSL (\u03b7 fitted to \u03a8) and the tanh closure (\u03b2 fitted to \u03a8) "
        f"- campaign {data.label}",
    )
    return _save(fig, path, dpi)


FIGURES: dict[str, Callable[[Data, Path, float], Path]] = {
    "closures_psi": fig_psi,
    "closures_basep": fig_basep,
    "closures_stress": fig_stress,
}
