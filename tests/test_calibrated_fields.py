"""Calibrated field tests (issue 22 section 5): the per-pile fields of
taichipile.figures.perpile are the summary's fields pile by pile (on a campaign of three
balanced lattice piles aggregated here), the closures rows use the calibrated p when
per-pile fields exist and say so when they do not, FPA and the floor row are labelled
as the paper labels them, and docs/figures/stress_bracket/calibrated/ rebuilds from its
committed npz."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from app_loader import load_app

from taichipile import ensemble as ens
from taichipile.analysis import synthetic as syn
from taichipile.analysis.fits import REJECT_P
from taichipile.ensemble.campaign import Campaign
from taichipile.ensemble.index import Index
from taichipile.ensemble.measures import PLAQUETTE, pile_measures
from taichipile.figures import extract as ex
from taichipile.figures import perpile
from taichipile.figures.quantities import closures as q
from taichipile.theory import classic

ROOT = Path(__file__).resolve().parents[1]
APP = ROOT / "apps" / "calibrated_fields.py"
FOLDER = ROOT / "docs" / "figures" / "stress_bracket" / "calibrated"
ROWS, SLOPE = 12, 0.5


def _pile(params, seed):
    p = syn.balanced_pile(rows=ROWS, slope=SLOPE, jitter=0.005, seed=seed)
    return dataclasses.replace(p, params=params)


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    """Three balanced piles (jittered lattices, exact forces) as a campaign, aggregated
    by the default pile_measures into root/summary.h5."""
    root = tmp_path_factory.mktemp("calibrated")
    n = syn.balanced_pile(rows=ROWS, slope=SLOPE).n
    camp = Campaign.from_cli(["mu=1", f"n={n}"], seeds=3, base=["snapshot_every=5"])
    Index.open(root, camp).save()
    piles = []
    for t in camp.tasks():
        path = root / t.recording
        path.parent.mkdir(parents=True, exist_ok=True)
        pile = _pile(t.params, t.params.growth.seed)
        pile.save(path)
        piles.append(pile)
    rep = ens.aggregate(root)
    assert len(rep.added) == 3 and not rep.skipped, rep.skipped
    return root, piles


def test_per_pile_fields_are_the_summarys_pile_by_pile(campaign):
    root, piles = campaign
    data = ex.load(root)
    point = data.largest(1.0)
    fields = perpile.pile_fields_of(piles, point.name)
    # the base pressure: the mean over piles is the aggregate's profile, cell by cell
    S, p, err = q._base(point)
    assert len(S) >= 3
    np.testing.assert_allclose(fields.base_S, S, rtol=1e-12)
    np.testing.assert_allclose(fields.base.mean(axis=0), p, rtol=1e-10, atol=1e-14)
    sem = fields.base.std(axis=0, ddof=1) / math.sqrt(3)
    np.testing.assert_allclose(sem, err, rtol=1e-8)
    # the stress field the per-pile stresses make is the summary's (Psi of the mean)
    mine = perpile.ensemble_field([pile_measures(p) for p in piles], piles[0].params.model.g)
    theirs = ex.stress_field(point, folded=True)
    np.testing.assert_allclose(mine.psi, theirs.psi, rtol=1e-9, atol=1e-12, equal_nan=True)
    np.testing.assert_allclose(mine.coverage, theirs.coverage, rtol=1e-12)
    # the Psi cells and their S are the report's
    Sr, vr, er = ex.psi_analysis(point).points
    good = np.isfinite(er) & (er > 0)
    assert good.sum() >= 3
    np.testing.assert_allclose(fields.psi_S, Sr[good], rtol=1e-10)
    np.testing.assert_allclose(fields.psi_of_mean, vr[good], rtol=1e-9, atol=1e-12)
    # the axis stresses are linear in the piles' values: the mean is the report's value
    for comp, (_z, v, _e) in q._axis(point).items():
        np.testing.assert_allclose(fields.axis[comp].mean(axis=0), v, rtol=1e-9)
    # and each pile's own Psi is the angle of its own tensor (mean of them != Psi of mean)
    own = perpile.psi_of_samples(mine.samples[0])  # (ny, ncol): pile 0's own angles
    _, _, e, r, c = ex.bulk_psi_points(mine)
    g = np.isfinite(e) & (e > 0)
    np.testing.assert_allclose(fields.psi[0], own[r[g], c[g]], rtol=1e-12)
    assert not np.allclose(fields.psi.mean(axis=0), fields.psi_of_mean, rtol=1e-9, atol=0)


def _correlated_fields(rng, piles=60, cells=40, phi=0.4):
    """Per-pile Psi = FPA + one offset per pile shared by every cell (a strongly
    correlated field) + a little noise; the offsets' mean set at 2 standard errors."""
    S = np.linspace(0.05, 0.95, cells)
    b = rng.normal(0.0, 0.05, piles)
    b = b - b.mean() + 2.0 * b.std(ddof=1) / math.sqrt(piles)
    psi = classic.fpa_psi(phi, S)[None, :] + b[:, None] + rng.normal(0, 1e-3, (piles, cells))
    z = np.zeros((piles, 0))
    return perpile.PileFields(
        point="p", mu=1.0, n=100, phi=phi, psi_S=S, psi=psi,
        psi_of_mean=psi.mean(axis=0), psi_err=psi.std(axis=0, ddof=1) / math.sqrt(piles),
        base_S=np.zeros(0), base=z, axis_z={}, axis={}, floor_stress=np.zeros((piles, 1, 4)),
        pile_phi=np.full(piles, phi), pile_apex=np.full(piles, 30.0),
        pile_density=np.full(piles, 0.25), floor_coverage=np.ones(1), g=0.001,
    )  # fmt: skip


def test_correlated_cells_the_chi2_law_rejects_and_the_bootstrap_does_not():
    f = _correlated_fields(np.random.default_rng(3))
    phi = f.phi
    sols = {"FPA": classic.fpa(phi)}
    psi_of = {"FPA": lambda s: classic.fpa_psi(phi, s)}
    c = q.calibrated_tests(sols, psi_of, f, resamples=1000)
    t = c.psi["FPA"]
    assert t.p_naive < 1e-10 and t.p > 10 * REJECT_P  # about P(chi2_1 > 4) = 0.046
    naive = q.ct.model_chi2(classic.fpa_psi(phi, f.psi_S), f.psi_of_mean, f.psi_err, "FPA")
    assert naive.rejected
    assert q._verdict({"FPA": naive}).startswith("**rejected**: FPA")
    assert (
        q._verdict({"FPA": naive}, c.psi) == "not rejected: FPA (the paper: not in full agreement)"
    )


def test_rows_say_uncalibrated_without_per_pile_fields_and_label_as_the_paper(campaign):
    root, _ = campaign
    rows = {r.label: r for r in q.rows(ex.load(root))}
    psi = rows["closures against Psi(S), mu = 1"]
    assert (
        q.UNCALIBRATED in psi.verdict and "FPA (the paper: not in full agreement)" in psi.measured
    )
    base = rows["closures against the base pressure, mu = 1"]
    assert base.verdict.endswith(
        "; bottom boundary; the paper: a bulk closure need not describe it"
    )


def test_rows_use_the_calibrated_p_with_per_pile_fields(campaign, tmp_path):
    root, piles = campaign
    data = ex.load(root)
    point = data.largest(1.0)
    fields = perpile.pile_fields_of(piles, point.name)
    path = tmp_path / "fields.npz"
    np.savez_compressed(path, **fields.arrays())
    q.use_per_pile(data, path)
    c = q.cases(data)[1.0]
    assert c.calibrated is not None and "pile bootstrap" in c.calibration
    rows = {r.label: r for r in q.rows(data)}
    psi = rows["closures against Psi(S), mu = 1"]
    assert q.UNCALIBRATED not in psi.verdict and "calibrated p" in psi.measured
    for name, t in c.calibrated.psi.items():
        listed = "**rejected**" if t.p < REJECT_P else "not rejected"
        part = [s for s in psi.verdict.split("; ") if q._name(name) in s][0]
        assert part.startswith(listed)


def _app():
    return load_app("calibrated_fields")


def test_the_committed_report_rebuilds_from_its_committed_fields(tmp_path):
    fields, floors = FOLDER / "fields.npz", FOLDER / "floors.npz"
    assert fields.stat().st_size + floors.stat().st_size < 2_000_000
    out = tmp_path / "calibrated.md"
    assert _app().report(fields, out, floors) == 0
    assert out.read_text() == (FOLDER / "calibrated.md").read_text()


# ------------------------------------------------------------------ the collapse
def test_the_collapse_cells_are_the_summarys_and_its_curves_the_fields(campaign):
    """The per-pile collapse stress makes the report's curves: the cells and S of the
    summary's unfolded Psi(S, z), Psi of the mean tensor cell by cell, and errors equal
    to the jackknife of the ensemble field built from the same piles."""
    root, piles = campaign
    point = ex.load(root).largest(1.0)
    fields = perpile.pile_fields_of(piles, point.name)
    theirs = perpile.collapse_curves_of(ex.stress_field(point))
    ok = np.isfinite(theirs.S) & np.isfinite(theirs.value)
    k, cols = np.nonzero(ok)
    np.testing.assert_array_equal(fields.collapse_cells, np.stack([theirs.row[k], cols], 1))
    np.testing.assert_allclose(fields.collapse_S, theirs.S[k, cols], rtol=1e-12)
    mine = perpile.collapse_curves(fields)
    np.testing.assert_allclose(mine.value, theirs.value, rtol=1e-9, atol=1e-12, equal_nan=True)
    field_ = perpile.unfolded_field([pile_measures(p) for p in piles], piles[0].params.model.g)
    jack = perpile.collapse_curves_of(field_)
    np.testing.assert_allclose(mine.err, jack.err, rtol=1e-9, atol=1e-15, equal_nan=True)
    assert ex.psi_analysis(point).collapse.chi2_dof == pytest.approx(
        q.an.collapse(jack).chi2_dof, rel=0.5
    )  # the summary's delta-method errors against the jackknife: equal to first order


def test_the_collapse_row_uses_the_calibrated_p_with_per_pile_fields(campaign, tmp_path):
    from taichipile.figures.quantities import collapse

    root, piles = campaign
    data = ex.load(root)
    row = {r.label: r for r in collapse.rows(data)}
    label = "collapse of Psi(S, z) at mu = 1 (rms spread across heights)"
    assert row[label].verdict == f"no verdict: {q.UNCALIBRATED}"
    fields = perpile.pile_fields_of(piles, data.largest(1.0).name)
    path = tmp_path / "fields.npz"
    np.savez_compressed(path, **fields.arrays())
    q.use_per_pile(data, path)
    r = {r.label: r for r in collapse.rows(data)}[label]
    t = collapse.calibrated(data, data.largest(1.0))
    assert not isinstance(t, str) and "calibrated p" in r.measured
    word = "**rows differ**" if t.rows.test.p < REJECT_P else "collapse not rejected"
    assert r.verdict.startswith(word) and q.UNCALIBRATED not in r.verdict


# ------------------------------------------------------------------ the bottom function
def _floor_fields(rng, piles=40, cols=21, phi=0.46, sparse_col=None):
    """Per-pile floor-row tensors whose Psi follows a bottom quartic, each pile with one
    tilt of Psi shared by its cells (correlated cells); ``sparse_col`` filled in two
    piles only (the toe of a flat pile), where bootstrap ensembles leave it empty."""
    from taichipile.theory import BottomPsi

    x = PLAQUETTE * np.arange(cols)
    apex = 0.5 * PLAQUETTE + np.tan(phi) * x[-1] * 1.02
    S = x * np.tan(phi) / (apex - 0.5 * PLAQUETTE)
    psi = BottomPsi(phi, 0.5)(S)[None, :] * (1 + rng.normal(0, 0.1, (piles, 1)))
    psi = psi + rng.normal(0, 0.01, (piles, cols))
    P, R = 1.0 + rng.normal(0, 0.05, (piles, cols)), 0.3
    sxx, szz = P - R * np.cos(2 * psi), P + R * np.cos(2 * psi)
    sxz = R * np.sin(2 * psi)
    floor = np.stack([sxx, sxz, sxz, szz], axis=-1)
    if sparse_col is not None:
        floor[2:, sparse_col, :] = 0.0
    return perpile.PileFields(
        point="p", mu=1.0, n=500, phi=phi, psi_S=np.zeros(0), psi=np.zeros((piles, 0)),
        psi_of_mean=np.zeros(0), psi_err=np.zeros(0), base_S=np.zeros(0),
        base=np.zeros((piles, 0)), axis_z={}, axis={}, floor_stress=floor,
        pile_phi=np.full(piles, phi), pile_apex=np.full(piles, apex),
        pile_density=np.full(piles, 0.9), floor_coverage=np.ones(cols), g=0.001,
    )  # fmt: skip


def test_the_bottom_test_leaves_out_a_cell_some_piles_leave_empty():
    """A cell filled in two piles of forty is empty in about 13% of the bootstrap
    ensembles (its mean tensor zero, its angle undefined): the test keeps the cells every
    pile fills, and the true quartic is not rejected by the calibrated chi2."""
    rng = np.random.default_rng(6)
    sparse = 18
    f = _floor_fields(rng, sparse_col=sparse)
    t = perpile.bottom_fit_test(f, resamples=600)
    assert t.tested == len(t.S) - 1 and not t.filled[sparse - 1]  # S > 0 drops x = 0
    assert t.calibrated.p > REJECT_P and t.calibrated.cells == t.tested
    assert np.isfinite(t.full.chi2_dof)  # the covariance over those cells is defined too
    # the same ensemble without the sparse cell gives the same test on the same cells
    full = perpile.bottom_fit_test(_floor_fields(np.random.default_rng(6)), resamples=600)
    assert full.tested == len(full.S)


def test_the_bottom_rows_use_the_calibrated_p_with_per_pile_fields(campaign, tmp_path):
    from taichipile.figures.quantities import bottom_closure as bc

    root, piles = campaign
    data = ex.load(root)
    fit_label = "bottom function from the floor row, mu = 1"
    base_label = "base pressure from the bottom closure, mu = 1"
    rows = {r.label: r for r in bc.rows(data)}
    assert rows[fit_label].verdict.endswith(f"({q.UNCALIBRATED})")
    assert rows[base_label].verdict.endswith(f"({q.UNCALIBRATED})")
    fields = perpile.pile_fields_of(piles, data.largest(1.0).name)
    path = tmp_path / "fields.npz"
    np.savez_compressed(path, **fields.arrays())
    q.use_per_pile(data, path)
    rows = {r.label: r for r in bc.rows(data)}
    c = bc.cases(data)[1.0]
    t, b = c.fit_calibrated, c.base_calibrated
    assert t is not None and b is not None
    assert rows[fit_label].verdict == (
        "**fit rejected**" if t.calibrated.p < REJECT_P else "fit not rejected"
    )
    assert rows[base_label].verdict == ("**rejected**" if b.p < REJECT_P else "not rejected")
    assert all("calibrated p" in rows[k].measured for k in (fit_label, base_label))


def test_the_floor_s_m_row_uses_the_pile_bootstrap_error_with_per_pile_fields(campaign, tmp_path):
    from taichipile.figures.quantities import s_m

    root, piles = campaign
    data = ex.load(root)
    label = "S_m (maximum of Psi(S) along plaquette row 0 at the floor, mu = 1)"
    before = {r.label: r for r in s_m.rows(data)}[label]
    assert q.UNCALIBRATED in before.source and "pile bootstrap" not in before.measured
    fields = perpile.pile_fields_of(piles, data.largest(1.0).name)
    path = tmp_path / "fields.npz"
    np.savez_compressed(path, **fields.arrays())
    q.use_per_pile(data, path)
    after = {r.label: r for r in s_m.rows(data)}[label]
    b = perpile.s_m_bootstrap(perpile.PileFields.from_arrays(fields.point, dict(np.load(path))))
    assert after.value == pytest.approx(b.S_m, rel=1e-3) and after.err == pytest.approx(b.err)
    assert "pile bootstrap" in after.measured and q.UNCALIBRATED not in after.source


def test_fits_to_the_reports_psi_are_calibrated_on_the_reports_psi(campaign, tmp_path):
    """With the per-pile stress on the Psi cells the closures' Psi test is the report's
    statistic, sum ((Psi of the mean - model) / err)^2 (checked by hand), and the centre
    series rows carry the calibrated p and the refits' bootstrap errors."""
    from taichipile.figures.quantities import psi_centre

    root, piles = campaign
    data = ex.load(root)
    fields = perpile.pile_fields_of(piles, data.largest(1.0).name)
    assert fields.psi_stress.shape == (3, len(fields.psi_S), 3)
    path = tmp_path / "fields.npz"
    np.savez_compressed(path, **fields.arrays())
    q.use_per_pile(data, path)
    c = q.cases(data)[1.0]
    assert c.calibrated.psi_statistic.startswith("the report's Psi")
    model = c.psi_of["FPA"](fields.psi_S)
    by_hand = np.sum(((fields.psi_of_mean - model) / fields.psi_err) ** 2)
    assert c.calibrated.psi["FPA"].chi2 == pytest.approx(by_hand, rel=1e-9)
    pa = ex.psi_analysis(data.largest(1.0))
    t = psi_centre.calibrated_series(data, pa)
    assert not isinstance(t, str)
    rows = {r.label: r for r in psi_centre.rows(data)}
    alpha = rows["alpha of Psi near the centre"]
    assert alpha.err == pytest.approx(t.errors[0]) and "calibrated" in alpha.source
    assert ("fit rejected" in alpha.verdict) == t.quality.rejected


def test_psi_near_the_surface_carries_its_pile_bootstrap_error(campaign, tmp_path):
    from taichipile.figures.quantities import psi_centre

    root, piles = campaign
    data = ex.load(root)
    label = "Psi near the surface (0.8 < S <= 1) against (pi - 2 phi)/4"
    before = {r.label: r for r in psi_centre.rows(data)}[label]
    assert q.UNCALIBRATED in before.source
    fields = perpile.pile_fields_of(piles, data.largest(1.0).name)
    path = tmp_path / "fields.npz"
    np.savez_compressed(path, **fields.arrays())
    q.use_per_pile(data, path)
    after = {r.label: r for r in psi_centre.rows(data)}[label]
    S, _, e = ex.psi_analysis(data.largest(1.0)).points
    good = np.isfinite(e) & (e > 0)
    saved = perpile.PileFields.from_arrays(fields.point, dict(np.load(path)))  # float32
    mean, err, _ = perpile.window_mean_bootstrap(saved, e[good])
    assert after.value == pytest.approx(mean) == pytest.approx(before.value)
    assert after.err == pytest.approx(err) and "pile bootstrap" in after.source


def test_the_stability_rows_use_the_pile_bootstrap_with_per_pile_fields(campaign, tmp_path):
    from taichipile.figures.quantities import stability

    root, piles = campaign
    data = ex.load(root)
    before = stability.rows(data)
    assert all(q.UNCALIBRATED in r.source for r in before)
    fields = perpile.pile_fields_of(piles, data.largest(1.0).name)
    path = tmp_path / "fields.npz"
    np.savez_compressed(path, **fields.arrays())
    q.use_per_pile(data, path)
    pile, surface = stability.rows(data)
    saved = perpile.PileFields.from_arrays(fields.point, dict(np.load(path)))  # float32
    observed, reps = perpile.y_replicates(saved)
    r, c = saved.psi_cells.T
    field = ex.stress_field(data.largest(1.0), folded=True)
    np.testing.assert_allclose(observed, field.Y[r, c], rtol=1e-5)  # the report's Y
    share = stability.cal.bootstrap_exceedance(observed, reps)
    assert "calibrated by a pile bootstrap" in pile.source and share.text() in pile.source
    assert pile.verdict.startswith("**differs**" if share.rejected else "not rejected")
    mean, err, _ = perpile.window_mean_bootstrap(saved, np.ones(len(observed)), quantity="Y")
    assert surface.value == pytest.approx(mean) and surface.err == pytest.approx(err)
    assert "pile bootstrap" in surface.source and q.UNCALIBRATED not in surface.source
