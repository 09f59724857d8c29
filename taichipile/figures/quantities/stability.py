"""The stability claim phi* = phi: Y = R / (P sin phi) <= 1 inside the pile and = 1 at
its surface (marginal stability).

Reads the folded mean stress field of the largest N at the mu nearest 1
(``analysis.stability``). No figure of its own (``psidir`` colours the principal axes by
Y); two rows; no discussion.

Calibration (issue 22 section 5): where the campaign's per-pile fields sit beside the
summary (:data:`.closures.PER_PILE_FILE`, with the per-pile stress on the bulk Psi
cells), both rows read Y on those cells (rows z >= 2 plaquettes without the floor row,
0 < S <= 1, one side of the axis) with its pile bootstrap
(:func:`taichipile.figures.perpile.y_replicates`): the mean Y at the surface carries the
bootstrap spread of the same mean as its error
(:func:`taichipile.figures.perpile.window_mean_bootstrap`, as Psi near the surface), and
the share of cells beyond 2 sigma of Y = 1 is calibrated by the same bootstrap
(:func:`taichipile.analysis.calibrated.bootstrap_exceedance`: the plaquettes of one pile
are correlated, so their per-cell tests fail together), which the row's verdict reads.
Without them the rows keep the plaquettes' own errors and say "uncalibrated (per-pile
fields not kept)".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ... import analysis as an
from ...analysis import calibrated as cal
from .. import extract as ex
from .. import perpile
from ..extract import Data
from ..rows import FAILURES, Row, fmt, unavailable, verdict
from . import closures as cq

NAME = "stability"
ROW_LABELS = ("stability Y",)
FIGURES: dict = {}
SURFACE = (0.8, 1.0)  # the surface window of S


@dataclass(frozen=True)
class Calibration:
    """Y on the per-pile fields' cells: ``share`` the calibrated share beyond 2 sigma of
    Y = 1, ``diagonal_share`` the same cells' share beyond 2 of their jackknife errors
    (the uncalibrated count), and the surface window's plain mean with its
    pile-bootstrap error over ``surface_cells`` cells."""

    share: cal.CalibratedShare
    diagonal_share: float
    surface: float
    surface_err: float
    surface_cells: int


def calibration(data: Data, pt: ex.Point, field: an.StressField) -> Calibration | str:
    """The point's calibrated stability readings, or why there are none."""
    key = "stability_calibrated"
    if key in pt.cache:
        return pt.cache[key]
    fields = cq.pile_fields_for(data, pt)
    if isinstance(fields, str):
        return fields
    if not fields.psi_stress.size or not len(fields.psi_cells):
        return f"{cq.UNCALIBRATED}: the per-pile fields keep no stress on the Psi cells"
    r, c = fields.psi_cells.T
    observed, reps = perpile.y_replicates(fields)
    same = cq.same_cells(fields.psi_S, np.abs(field.S[r, c])) and np.allclose(
        observed, field.Y[r, c], rtol=1e-4, atol=1e-6, equal_nan=True
    )
    if not same:
        return f"{cq.UNCALIBRATED}: {cq.OTHER_CELLS}"
    try:
        share = cal.bootstrap_exceedance(observed, reps)
        mean, err, cells = perpile.window_mean_bootstrap(
            fields, np.ones(len(observed)), SURFACE, quantity="Y"
        )
    except ValueError as e:
        return f"{cq.UNCALIBRATED}: {e}"
    with np.errstate(invalid="ignore"):
        diagonal = float(np.mean(field.Y[r, c] - 2 * field.Y_err[r, c] > 1))
    out = Calibration(share, diagonal, mean, err, cells)
    pt.cache[key] = out
    return out


def _pile_row(pt_y: ex.Point, st: an.Stability, where: str, cb: Calibration | str) -> Row:
    measured = (
        f"median {st.median:.2f}, 90th percentile {st.p90:.2f}; Y > 1 in "
        f"{100 * st.fraction_above:.0f}% ({100 * st.significant_above:.0f}% beyond 2\u03c3)"
    )
    source = where + "; phi the pile's own angle of repose"
    if isinstance(cb, str):
        return Row(
            f"stability Y = R/(P sin phi) over the pile, mu = {pt_y.mu:g}",
            "Y <= 1 everywhere (phi* = phi)",
            measured,
            source + f"; the share beyond 2\u03c3 counts per-plaquette tests ({cb})",
            "**differs**" if st.significant_above > 0.05 else "consistent",
            st.fraction_above,
        )
    s = cb.share
    p = s.p_text if s.p_text.startswith("<") else f"= {s.p_text}"
    how = (
        f"calibrated by a pile bootstrap on the {s.cells} bulk Psi cells (one side, z >= 2 "
        f"plaquettes): {s.text()}; effect size: {100 * s.excess:.1f}% of the cells beyond the "
        f"null's median; the jackknife errors would count {100 * cb.diagonal_share:.1f}%"
    )
    return Row(
        f"stability Y = R/(P sin phi) over the pile, mu = {pt_y.mu:g}",
        "Y <= 1 everywhere (phi* = phi)",
        measured + f"; calibrated: {100 * s.share:.1f}% of {s.cells} cells beyond 2\u03c3, p {p}",
        f"{source}; {how}",
        f"**differs** (calibrated p {p})" if s.rejected else f"not rejected (calibrated p {p})",
        st.fraction_above,
    )


def _surface_row(pt_y: ex.Point, st: an.Stability, where: str, cb: Calibration | str) -> Row:
    label = f"stability Y at the surface (0.8 < S <= 1), mu = {pt_y.mu:g}"
    if isinstance(cb, str):
        value, err = st.surface, st.surface_err
        source = where + f"; error: the plaquettes' scatter ({cb})"
    else:
        value, err = cb.surface, cb.surface_err
        source = (
            f"{pt_y.label()}, {pt_y.n_piles} piles; plain mean of Y over the {cb.surface_cells} "
            f"bulk Psi cells in the window (one side, z >= 2 plaquettes; over the summary's "
            f"plaquettes {st.surface:.3f} +- {st.surface_err:.2g}); error: the pile bootstrap "
            "of the same mean (each ensemble's own phi)"
        )
    return Row(
        label,
        "Y = 1 (marginal stability)",
        fmt(value, err),
        source,
        verdict(value, err, 1.0, None),
        value,
        err,
        1.0,
    )


def rows(data: Data) -> list[Row]:
    try:
        pt_y = data.largest(data.nearest_mu(1.0))
        field = ex.stress_field(pt_y, folded=True)
        st = an.stability(field)
    except FAILURES as e:
        return [unavailable("stability Y", "Y <= 1 everywhere", str(e))]
    where = f"{pt_y.label()}, {pt_y.n_piles} piles, {st.n_plaquettes} bulk plaquettes"
    cb = calibration(data, pt_y, field)
    return [_pile_row(pt_y, st, where, cb), _surface_row(pt_y, st, where, cb)]


def discussion(data: Data) -> list[str]:
    return []
