"""The theory's figures at the campaign's measured angles: numsol, stab, szzxxfig, half
and dip from ``theory.plots.theory_figures`` (fit and psifit2, which need the data, are
in :mod:`.psi_centre`).

Reads the angle of repose of each mu (largest N, up to five inside (0, pi/4)), N and S_m
at the mu nearest 1 (:func:`theory_inputs`). Five figures, rendered once per campaign
and resolution and copied into place; no rows; no discussion.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from ... import paper
from ... import theory as th
from .. import extract as ex
from ..extract import Data, Unavailable
from ..rows import Row

NAME = "theory"
THEORY_FILES = ("numsol", "stab", "szzxxfig", "half", "dip")


def rows(data: Data) -> list[Row]:
    return []


def discussion(data: Data) -> list[str]:
    return []


def theory_inputs(data: Data) -> dict:
    """The measured inputs of the theory figures: the angles of the campaign's mu (largest N
    each, up to five, within the theory's (0, pi/4)), N and S_m at mu ~ 1."""
    phis = []
    for mu in data.mus():
        phi = float(data.largest(mu).summary.mean("phi"))
        if 0.02 < phi < math.pi / 4 - 0.02:
            phis.append(phi)
    phis = sorted(set(round(p, 3) for p in phis))
    if len(phis) > 5:
        phis = [phis[int(round(k))] for k in np.linspace(0, len(phis) - 1, 5)]
    if not phis:
        raise Unavailable("no measured angle of repose inside (0, pi/4)")
    mu1 = data.nearest_mu(1.0)
    pt = data.largest(mu1)
    sm = 0.75
    note = "S_m = 0.75 (the theory's default)"
    try:
        pa = ex.psi_analysis(pt)
        m = pa.s_m.get(0)
        if m is not None and 0.3 < m.S_m < th.QUARTIC_SM_MAX - 0.01:
            sm, note = round(float(m.S_m), 3), f"S_m = {m.S_m:.3f} measured at \u03bc = {mu1:g}"
        elif m is not None:
            note += (
                f"; measured S_m = {m.S_m:.3f} is outside the quartic's admissible "
                f"(0.3, {th.QUARTIC_SM_MAX:.3f})"
            )
    except Unavailable:
        pass
    return {"phi_values": tuple(phis), "N": float(pt.n), "bottom_S_m": sm, "note": note}


def _rendered(data: Data, dpi: float) -> Path:
    """The directory holding the five theory PNGs for this campaign at ``dpi``, rendered on
    the first call (``theory_figures`` draws them together) and kept in ``data.cache``."""
    key = ("theory figures", dpi)
    if key not in data.cache:
        from ...theory.plots import theory_figures

        try:
            inp = theory_inputs(data)
            tmp = tempfile.TemporaryDirectory(prefix="taichipile-theory-")
            theory_figures(
                tmp.name,
                phi_values=inp["phi_values"],
                beta=paper.TANH_BETA.value,
                N=inp["N"],
                bottom_S_m=inp["bottom_S_m"],
                dpi=dpi,
            )
            data.cache[key] = tmp  # removed with the Data
        except Exception as e:  # the five figures fail for the one reason, found once
            data.cache[key] = e
            raise
    got = data.cache[key]
    if isinstance(got, Exception):
        raise got
    return Path(got.name)


def _drawer(name: str):
    def draw(data: Data, path: Path, dpi: float) -> Path:
        path = Path(path)
        tmp_dst = path.with_name(f".{path.name}.tmp")
        shutil.copyfile(_rendered(data, dpi) / f"{name}.png", tmp_dst)
        os.replace(tmp_dst, path)
        return path

    draw.__name__ = f"fig_{name}"
    draw.__doc__ = f"Fig. {name} of ``theory.plots.theory_figures`` at the measured angles."
    return draw


FIGURES = {name: _drawer(name) for name in THEORY_FILES}
