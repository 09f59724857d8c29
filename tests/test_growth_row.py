"""The summary reports' growth-roughness row (figures.quantities.roughness) is the floored
fit of analysis.roughness.growth_exponent on each pile's growth table (issue 22 section 4):
alpha's error a jackknife over piles, a verdict only over a decade of L, 'not measurable at
this N' below, and a plain 'not kept' row for a summary without per-pile tables."""

from __future__ import annotations

import math
import shutil
from types import SimpleNamespace

import h5py
import numpy as np
import pytest

from taichipile.analysis.roughness import growth_exponent
from taichipile.figures import extract as ex
from taichipile.figures import growth_text
from taichipile.figures.quantities import roughness


def _tables(rng, alpha, L_lo, L_hi, s0=0.8, a=0.3, piles=10, states=50, noise=0.03):
    """W^2 = s0^2 + a^2 L^(2 alpha) at ``states`` states from L_lo to L_hi, per pile."""
    L = np.geomspace(L_lo, L_hi, states)
    W = np.sqrt(s0**2 + (a * L**alpha) ** 2)
    n = np.arange(1, states + 1) * 20
    return [
        np.column_stack([n, L, W * (1 + noise * rng.normal(size=states))]) for _ in range(piles)
    ]


def _point(tables, mu=1.0):
    """A stand-in for a summary point whose summary keeps ``tables`` (None: not kept)."""
    return SimpleNamespace(
        mu=mu, n=1000, cache={}, summary=SimpleNamespace(growth_tables=lambda: tables)
    )


def test_a_known_alpha_over_more_than_a_decade_comes_back_through_the_row():
    rng = np.random.default_rng(7)
    hits = 0
    for _ in range(10):
        tables = _tables(rng, 0.39, 4.0, 400.0)  # 2 decades; the fit's range from 20: 1.3
        pt = _point(tables)
        row = roughness.growth_row(pt, roughness.growth_of(pt), "alpha")
        assert math.isfinite(row.value) and 0 < row.err < 0.1
        hits += abs(row.value - 0.39) < 2 * row.err
        assert row.verdict.startswith(("consistent", "**differs**"))
    assert hits >= 8  # within 2 jackknife errors in most ensembles
    assert "jackknife over piles" in row.source and "10 piles" in row.source


def test_the_row_and_the_analysis_give_the_identical_alpha():
    rng = np.random.default_rng(11)
    tables = _tables(rng, 0.5, 4.0, 400.0, piles=6)
    pt = _point(tables, mu=0.01)
    row = roughness.growth_row(pt, roughness.growth_of(pt), "alpha")
    direct = growth_exponent(tables)
    assert direct.measurable
    assert row.value == direct.alpha and row.err == direct.err
    assert row.measured == growth_text.alpha_text(direct)
    assert row.verdict == growth_text.growth_cells(direct, 0.01)[3]
    lo, hi = direct.fit.L_range
    assert f"L = {lo:.1f}-{hi:.1f}" in row.source and f"{direct.span:.2f} decades" in row.source


def test_under_a_decade_the_row_reads_not_measurable_with_its_span_and_no_verdict():
    rng = np.random.default_rng(5)
    tables = _tables(rng, 0.39, 40.0, 300.0)  # 0.88 decades
    pt = _point(tables)
    g = roughness.growth_of(pt)
    row = roughness.growth_row(pt, g, "alpha")
    assert g.fit is not None and g.span < 1
    assert row.verdict.startswith("not measurable at this N")
    assert f"L spans {g.span:.2f} decades" in row.verdict
    assert "consistent" not in row.verdict and "differs" not in row.verdict
    assert math.isnan(row.value) and row.measured.startswith("(")
    lo, hi = g.fit.L_range
    assert f"L = {lo:.1f}-{hi:.1f}" in row.source


def test_a_summary_without_per_pile_tables_says_so_and_gives_no_verdict():
    pt = _point(None)
    g = roughness.growth_of(pt)
    row = roughness.growth_row(pt, g, "alpha")
    assert g is None
    assert row.measured == "not measured" and row.verdict == "-"
    assert row.source == roughness.NOT_KEPT and "re-aggregate" in row.source
    assert math.isnan(row.value)


@pytest.fixture(scope="module")
def old_and_new(tmp_path_factory):
    """A small synthetic campaign's summary, and a copy of it as a summary made before the
    per-pile growth tables were kept (their datasets removed)."""
    from figures_fakes import synthetic_campaign

    root = tmp_path_factory.mktemp("growth") / "camp"
    synthetic_campaign(root)
    old = root.parent / "old" / "summary.h5"
    old.parent.mkdir()
    shutil.copy(root / "summary.h5", old)
    with h5py.File(old, "r+") as h5:
        for g in h5["points"].values():
            del g["piles/roughness_L"], g["piles/roughness_W"]
    return root, old


def test_an_old_summary_loads_and_its_rows_say_the_tables_are_not_kept(old_and_new):
    root, old = old_and_new
    new_rows = roughness.rows(ex.load(root))
    data = ex.load(root, old)
    rows = roughness.rows(data)
    assert len(rows) == len(new_rows) >= 4
    for r, n in zip(rows, new_rows):
        assert r.label == n.label and r.paper == n.paper
        assert r.source == roughness.NOT_KEPT and r.verdict == "-"
        assert n.source != roughness.NOT_KEPT and n.measured != "not measured"
    assert roughness.NOT_KEPT in " ".join(roughness.discussion(data))
    with pytest.raises(ex.Unavailable, match="not kept"):
        roughness.fig_WandL(data, old.parent / "WandL.png", 60)
    # the window W(l) and the other quantities still read the old summary
    s = data.largest(1.0).summary
    assert s.growth_tables() is None and np.isfinite(s.roughness()["W"]).any()
