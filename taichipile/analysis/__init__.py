"""Measurements of a pile as the paper makes them (numpy and scipy; no Taichi, no matplotlib).

Every analysis takes one :class:`~taichipile.pile.Pile` or a list of piles (an ensemble)
and returns small frozen dataclasses of plain numbers and arrays, with ``.err`` where an
uncertainty makes sense. Definitions are in each module's docstring and in
``docs/analysis.md``.

>>> from taichipile import analysis as an
>>> est = an.angle_of_repose(pile)        # .value [rad], .err       # doctest: +SKIP
>>> bp = an.base_pressure(piles)          # .x, .p, .err, .dip()     # doctest: +SKIP
>>> sf = an.stress_field(piles)           # .x, .z, .sxx .. .Y       # doctest: +SKIP
>>> ct = an.chain_threshold(pile)         # .value, .xi_b            # doctest: +SKIP
>>> rg = an.roughness(piles)              # .L, .W, .alpha, .err     # doctest: +SKIP
>>> wr = an.window_roughness(piles)       # .l, .Wc, .alpha, .err    # doctest: +SKIP
>>> fa = an.floor_row_artefact({"alternate": piles})  # dips by layout  # doctest: +SKIP
>>> law = an.fit_height_law(n, h, h_err)  # H = c N^b; law.n_for(H)  # doctest: +SKIP
"""

from .artefact import ArtefactDip, floor_row_artefact, layout_dip
from .basepressure import METHODS as BP_METHODS
from .basepressure import (
    BasePressure,
    CriticalSize,
    Dip,
    base_pressure,
    critical_size,
    floor_size_bias,
)
from .chains import ChainThreshold, bifurcations, chain_contacts, chain_threshold, spans
from .fits import REJECT_P, FitQuality, fit_quality
from .pileheight import HeightLaw, SizeEstimate, fit_height_law, height_from_row
from .repose import (
    PadeFit,
    Repose,
    ReposeEnsemble,
    SizeExponent,
    TanPhiTable,
    angle_of_repose,
    exposed,
    fit_flanks,
    fit_pade,
    fit_size_exponent,
    fit_triangle,
    size_exponent,
    surface_points,
    tanphi_by,
)
from .roughness import (
    LengthScales,
    Roughness,
    SizeLaw,
    SurfaceWidth,
    length_scales,
    roughness,
    size_law,
    spread_err,
    surface_width,
)
from .stress import (
    SIDE,
    Collapse,
    Curves,
    Grid,
    PsiMaximum,
    SeriesFit,
    Stability,
    StressField,
    TanhFit,
    collapse,
    fit_psi_series,
    fit_psi_tanh,
    grain_stress,
    invariants,
    load_across,
    plaquette_stress,
    psi_curves,
    psi_maximum,
    row_balance,
    scaled_curves,
    stability,
    stress_field,
    weight_above,
)
from .verdict import THRESHOLD as VERDICT_THRESHOLD
from .verdict import Verdict, verdict
from .windowroughness import WindowRoughness, window_roughness

__all__ = [
    "HeightLaw",
    "SizeEstimate",
    "fit_height_law",
    "height_from_row",
    "ArtefactDip",
    "floor_row_artefact",
    "layout_dip",
    "WindowRoughness",
    "window_roughness",
    "SizeLaw",
    "size_law",
    "spread_err",
    "Stability",
    "stability",
    "bifurcations",
    "chain_contacts",
    "FitQuality",
    "REJECT_P",
    "VERDICT_THRESHOLD",
    "Verdict",
    "fit_quality",
    "angle_of_repose",
    "fit_flanks",
    "fit_triangle",
    "exposed",
    "surface_points",
    "tanphi_by",
    "fit_pade",
    "fit_size_exponent",
    "size_exponent",
    "Repose",
    "ReposeEnsemble",
    "TanPhiTable",
    "PadeFit",
    "SizeExponent",
    "base_pressure",
    "floor_size_bias",
    "BP_METHODS",
    "critical_size",
    "BasePressure",
    "Dip",
    "CriticalSize",
    "SIDE",
    "Grid",
    "StressField",
    "Curves",
    "Collapse",
    "TanhFit",
    "SeriesFit",
    "PsiMaximum",
    "stress_field",
    "plaquette_stress",
    "invariants",
    "grain_stress",
    "load_across",
    "weight_above",
    "row_balance",
    "psi_curves",
    "scaled_curves",
    "collapse",
    "fit_psi_tanh",
    "fit_psi_series",
    "psi_maximum",
    "chain_threshold",
    "spans",
    "ChainThreshold",
    "roughness",
    "surface_width",
    "length_scales",
    "Roughness",
    "SurfaceWidth",
    "LengthScales",
    "verdict",
]
