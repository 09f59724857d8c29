"""apps/figures.py and taichipile.figures: the scales' campaigns, the numbers the report
extracts (on a synthetic campaign with known answers, and against taichipile.analysis on
the same piles), every figure file and report row, and the quick scale end to end with
the real engine (the CI smoke run of the figures)."""

from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import taichipile as tp
from taichipile import analysis as an
from taichipile import ensemble as ens
from taichipile import figures as tf
from taichipile.ensemble.index import Index
from taichipile.figures import extract as ex
from taichipile.figures.registry import ROW_LABELS
from taichipile.figures.report import comparisons

sys.path.insert(0, str(Path(__file__).resolve().parent))
import figures_fakes as ff  # noqa: E402

from taichipile.figures.quantities import angle, dip, roughness

ROOT = Path(__file__).resolve().parents[1]
APP = ROOT / "apps" / "figures.py"


def not_blank(path: Path) -> bool:
    from matplotlib.image import imread

    img = imread(path)[..., :3].reshape(-1, 3)
    colours = np.unique(np.round(img * 255).astype(np.uint8), axis=0)
    return len(colours) > 20 and float(img.std()) > 0.02


def check_output(out: Path, statuses: dict[str, str] | None = None) -> str:
    """Every figure file is a non-blank PNG; the report has every comparison row."""
    for name in tf.figure_names():
        png = out / f"{name}.png"
        assert png.exists(), name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert not_blank(png), name
    text = (out / "report.md").read_text()
    table = [ln for ln in text.splitlines() if ln.startswith("| ")]
    for label in ROW_LABELS:
        assert any(ln.startswith(f"| {label}") for ln in table), label
    if statuses is not None:
        assert statuses == {n: "ok" for n in tf.figure_names()}, statuses
        assert "Not drawn" not in text
    return text


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    root = tmp_path_factory.mktemp("syn") / "camp"
    ff.synthetic_campaign(root)
    return root


# --------------------------------------------------------------------------- scales
def test_scales_are_valid_campaigns_with_the_stated_sizes():
    quick, laptop, paper = (tf.campaign(s) for s in ("quick", "laptop", "paper"))
    qn = [t.params.growth.n for t in quick.tasks()]
    assert max(qn) <= 300 and len(qn) <= 80  # a smoke run: CI grows it
    assert max(t.params.growth.n for t in laptop.tasks()) == 1000
    counts: dict[tuple, int] = {}  # (mu, N, mu_floor) -> seeds, from the grids
    for g in paper.grids:
        for pt in g.points():
            key = (pt["mu"], pt["n"], pt.get("mu_floor"))
            counts[key] = max(counts.get(key, 0), len(g.seeds))
    assert {k[0]: v for k, v in counts.items() if k[1] == 4000 and k[2] is None} == {
        0.01: 718,
        0.1: 1123,
        1.0: 555,
    }
    pts = set(counts)
    assert (0.35, 600, None) in pts and (1.0, 4000, 1.0) in pts and (1.0, 4000, 4.0) in pts
    assert {n for mu, n, f in pts if mu == 1.0 and f is None} >= {500, 1000, 2000, 3000, 4000}
    with pytest.raises(ValueError, match="unknown scale"):
        tf.campaign("huge")


def test_grids_hold_small_mu_piles_as_steep_as_the_floor_makes_them():
    """On floor = 'fixed' the mu = 0.01, N = 1000 piles stood at tan phi = 0.15-0.27 (the
    floor holds them), not at the Pade law's 0.024; on the default 'gripping' floor they
    stand at 0.02 and spread 840 wide: the grids must be tall and wide enough for both."""
    from taichipile.ensemble.measures import grid_extent
    from taichipile.params import Params

    for n in (250, 1000, 4000):
        half, height = grid_extent(Params.from_kwargs(mu=0.01, n=n))
        area = n * 4.2  # lambda^2 per grain of these packings, generously
        assert height >= 1.2 * math.sqrt(area * 0.3), n
        assert half >= 1.2 * math.sqrt(area / 0.024), n


def test_show_campaign_prints_toml_that_reads_back(tmp_path):
    out = subprocess.run(
        [sys.executable, str(APP), "--scale", "laptop", "--show-campaign"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0, out.stderr
    f = tmp_path / "laptop.toml"
    f.write_text(out.stdout)
    back = ens.Campaign.from_toml(f)
    assert [t.name for t in back.tasks()] == [t.name for t in tf.campaign("laptop").tasks()]


def test_app_bad_arguments_one_line_exit_2(tmp_path):
    for args in (
        ["--scale", "quick", "--no-grow", "--campaign", str(tmp_path / "none")],
        ["--scale", "nope"],
        ["--workers", "0"],
        ["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
    ):
        r = subprocess.run(
            [sys.executable, str(APP), *args], capture_output=True, text=True, timeout=60
        )
        assert r.returncode == 2, (args, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "none").exists()


# --------------------------------------------------------------------------- numbers
def test_extraction_recovers_the_designed_laws(synthetic):
    data = ex.load(synthetic)
    assert sorted(data.mus()) == [0.05, 0.1, 0.3, 1.0]
    assert data.sweep_n() == 160 and data.main_n() == 160
    assert sorted(data.muf) == [(1.0, 160)] and sorted(data.muf[(1.0, 160)]) == [1.0, 2.0, 4.0]
    # Pade law at N = 160: C1 (N/100)^-X, C2
    pr = angle.pade(data)
    c1 = ff.C1 * 1.6 ** (-ff.X)
    assert abs(pr.fit.C1 - c1) < 4 * pr.fit.C1_err + 0.02 * c1
    assert abs(pr.fit.phi_max - math.atan(c1 / ff.C2)) < 4 * pr.fit.phi_max_err + 0.01
    se = angle.size_exponents(data)
    assert abs(se.x - ff.X) < 4 * se.err + 0.01
    assert set(se.per_mu) == {0.05, 0.1, 0.3, 1.0}
    for mu, (_, g) in roughness.growth_by_mu(data).items():
        assert g.fit is not None and g.piles == 4, mu
        assert abs(g.alpha - ff.alpha_of(mu)) < 4 * g.err + 0.02, mu
    v = angle.phi_at(data, 1.0)
    assert v.value == pytest.approx(data.largest(1.0).summary.mean("phi"))
    # dips: seen at mu = 1 at every size, never at mu = 0.05 (its depth is 0.0075 at most)
    cs = dip.critical_sizes(data)
    assert cs[1.0].n_c == 40 and math.isnan(cs[1.0].n_below)
    assert math.isnan(cs[0.05].n_c) and cs[0.05].n_below == 160
    mu, n, group = ex.muf_group(data)
    depths = [dip.dip(group[k]).depth for k in sorted(group)]
    assert depths == sorted(depths) and depths[-1] > depths[0] + 0.05


def test_report_rows_carry_the_extracted_numbers(synthetic):
    data = ex.load(synthetic)
    comp = comparisons(data)
    by = {r.label: r for r in comp.rows}
    pr = angle.pade(data)
    assert by["C1 of the Pade law"].value == pytest.approx(pr.fit.C1)
    assert by["C1 of the Pade law"].paper_value == 2.5
    assert by["phi_max of the Pade law"].value == pytest.approx(math.degrees(pr.fit.phi_max))
    assert by["N exponent of tan phi (joint, one x for all mu)"].value == pytest.approx(
        angle.size_exponents(data).x
    )
    assert by["roughness exponent alpha at mu = 1"].paper_value == 0.39
    assert by["roughness exponent alpha at mu = 0.05"].paper_value == 0.5
    for mf in (1, 2, 4):
        assert f"floor friction mu_f = {mf}: dip at mu = 1, N = 160" in by
    assert by["base-pressure dip at mu = 1, N = 40"].verdict == "dip seen"
    for label in ROW_LABELS:
        assert any(r.label.startswith(label) for r in comp.rows), label
    # a verdict: consistent within two combined uncertainties, else differs
    r = by["C1 of the Pade law"]
    k = abs(r.value - 2.5) / math.hypot(r.err, 0.05)
    assert r.verdict.startswith("consistent" if k <= 2 else "**differs**")


def test_summary_adapters_equal_the_analysis_on_the_same_piles(tmp_path):
    """quantities.dip.dip and extract.stress_field read the summary as taichipile.analysis
    reads all the piles at once (default measures, no designed numbers)."""
    from taichipile.ensemble.measures import stress_grid

    camp = ens.Campaign.from_dict({"name": "adapt", "seeds": 4, "grid": [{"mu": [1.0], "n": [80]}]})
    root = tmp_path / "a"
    Index.open(root, camp).save()
    for t in camp.tasks():
        (root / "piles").mkdir(parents=True, exist_ok=True)
        ff.triangle_grow(t.params, recording=root / t.recording)
    ens.aggregate(root)
    data = ex.load(root)
    (pt,) = data.standard.values()
    piles = [tp.load(root / t.recording) for t in camp.tasks()]
    want = an.base_pressure(piles).dip()
    got = dip.dip(pt)
    for k in ("depth", "err", "significance", "centre", "peak", "x_peak"):
        assert getattr(got, k) == pytest.approx(getattr(want, k), rel=1e-9, abs=1e-12), k
    sf = an.stress_field(piles, grid=stress_grid(piles[0].params))
    mine = ex.stress_field(pt)
    np.testing.assert_allclose(mine.psi, sf.psi, rtol=1e-9, atol=1e-12)
    a, b = an.psi_curves(mine), an.psi_curves(sf)
    np.testing.assert_allclose(a.value, b.value, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.S, b.S, rtol=1e-12)
    fold, sff = ex.stress_field(pt, folded=True), sf.folded()
    for k in ("sxx", "sxz", "szz", "psi", "coverage"):
        np.testing.assert_allclose(getattr(fold, k), getattr(sff, k), rtol=1e-9, atol=1e-12)
    m1, m2 = an.psi_maximum(fold, row=1), an.psi_maximum(sff, row=1)
    assert m1.S_m == pytest.approx(m2.S_m, rel=1e-9)
    z1, z2 = an.scaled_curves(mine, "zz"), an.scaled_curves(sf, "zz")
    np.testing.assert_allclose(z1.value, z2.value, rtol=1e-9, atol=1e-12)


# --------------------------------------------------------------------------- figures
def test_every_figure_and_report_row_from_a_synthetic_campaign(synthetic, tmp_path):
    told = []
    res = tf.make_figures(
        synthetic, tmp_path / "out", scale="synthetic", dpi=60, on_figure=lambda *a: told.append(a)
    )
    assert sorted(told) == sorted(res.figures.items())  # progress: each figure once
    text = check_output(tmp_path / "out", res.figures)
    n_piles = len(ens.Campaign.from_dict(ff.CAMPAIGN).tasks())
    assert "figures-synthetic" in text and f"{n_piles} piles" in text
    # the robustness caveat opens the report, before the table (the floor study is there)
    caveat = text.index("**Caveat")
    assert caveat < text.index("## Measured against the paper")
    assert "floor (gripping, fixed) at N = 80" in text[caveat:]


def test_a_figure_the_campaign_cannot_give_says_why(tmp_path):
    camp = ens.Campaign.from_dict(
        {
            "name": "small",
            "seeds": 3,
            "base": {"snapshot_every": 20},
            "grid": [{"mu": [0.1, 0.3, 1.0], "n": [120]}],
        }
    )
    root = tmp_path / "s"
    Index.open(root, camp).save()
    for t in camp.tasks():
        (root / "piles").mkdir(parents=True, exist_ok=True)
        ff.triangle_grow(t.params, recording=root / t.recording)
    ens.aggregate(root, measures=ff.designed_measures, measures_id="figures-test")
    res = tf.make_figures(root, tmp_path / "o", scale="small", dpi=50)
    assert "mu_floor" in res.failed["muf"]
    assert "mu_floor" in res.failed["floor_friction"]  # the mu_f mechanism's figure
    assert "two sizes" in res.failed["size_collapse"]  # one N only
    assert "no floor or solver study" in res.failed["robustness"]
    assert set(res.failed) == {"muf", "floor_friction", "size_collapse", "robustness"}
    text = check_output(tmp_path / "o")
    assert "**Caveat.** The model's ambiguities were not varied in this campaign" in text
    assert "Not drawn: the summary has no points with an explicit floor friction" in text
    row = next(ln for ln in text.splitlines() if ln.startswith("| floor friction mu_f"))
    assert "not measured" in row
    row = next(ln for ln in text.splitlines() if ln.startswith("| N exponent of tan phi"))
    assert "not measured" in row and "two sizes" in row


# --------------------------------------------------------------------------- quick scale
@pytest.mark.slow
def test_quick_scale_end_to_end(tmp_path):
    """The CI smoke run: grow the quick campaign with the engine on a LocalCluster,
    aggregate, draw every figure and write the report (a few minutes on 2 cores)."""
    camp, out = tmp_path / "campaign", tmp_path / "figures"
    t0 = time.time()
    r = subprocess.run(
        [
            sys.executable,
            str(APP),
            "--scale",
            "quick",
            "--campaign",
            str(camp),
            "--out",
            str(out),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=3600,  # a hang guard: minutes when idle, several times that on a loaded laptop
        cwd=ROOT,
    )
    wall = time.time() - t0
    assert r.returncode == 0, r.stdout + r.stderr
    text = check_output(out)
    assert "Not drawn" not in text
    n = len(tf.campaign("quick").tasks())
    assert "scale `quick`" in text and f"{n} piles" in text
    print(f"quick scale: {wall:.0f} s wall\n{r.stdout}")
    # drawing again from the finished campaign regrows nothing
    r = subprocess.run(
        [
            sys.executable,
            str(APP),
            "--scale",
            "quick",
            "--campaign",
            str(camp),
            "--out",
            str(out),
            "--quiet",
            "--no-grow",
        ],
        capture_output=True,
        text=True,
        timeout=1800,  # drawing every figure again, on a loaded machine
        cwd=ROOT,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"0 piles added, {n} already in" in r.stdout


def test_verdicts_compare_at_the_measured_n_and_reject_failed_fits(synthetic):
    """The paper's tan(phi) law is carried to the measured N before any comparison, and
    a law that fails its chi^2 test gets no verdict on its parameters."""
    from taichipile import paper
    from taichipile.figures.rows import verdict

    data = ex.load(synthetic)
    comp = comparisons(data)
    (row,) = [r for r in comp.rows if r.label.startswith("phi at mu = 1")]
    mu1 = data.nearest_mu(1.0)
    n1 = data.largest(mu1).n
    assert row.paper_value == pytest.approx(paper.tan_phi(mu1, n1))
    assert row.paper_value != pytest.approx(paper.tan_phi(mu1, paper.PADE_N))  # carried
    assert row.value == pytest.approx(math.tan(angle.phi_at(data, mu1).value))
    free = [r for r in comp.rows if "model-free" in r.label]
    assert len(free) == 2
    assert all(r.verdict.split()[0] in ("consistent", "**differs**") for r in free)
    # law carried by N^-0.12: from N = 3000 to 1000 the paper's tan at mu = 1 is 0.431
    assert paper.tan_phi(1.0, 1000) == pytest.approx(0.431, abs=5e-4)
    bad, good = an.fit_quality(160.0, 5), an.fit_quality(1.2, 5)
    assert verdict(2.51, 0.02, 2.5, "2.5", bad).startswith("**fit rejected** (chi2/dof = 1.6e+02")
    assert verdict(2.51, 0.02, 2.5, "2.5", good) == "consistent (0.2σ)"
    pr = angle.pade(data)  # errors as fitted: not scaled by sqrt(chi2/dof)
    from taichipile import theory as th

    direct = th.fit_pade(pr.table.mu, pr.table.tan, pr.table.tan_err)
    assert pr.fit.C1_err == pytest.approx(direct.C1_err)


@pytest.mark.parametrize("scale", tf.scale_names())
def test_sizes_never_share_seeds(scale):
    """A pile of N with seed s is the first part of the pile of 2N with seed s: an N sweep
    on shared seeds would be correlated, so every scale gives each N its own seeds."""
    seeds_of: dict[int, set[int]] = {}
    for t in tf.campaign(scale).tasks():
        seeds_of.setdefault(t.params.growth.n, set()).add(t.params.growth.seed)
    sizes = sorted(seeds_of)
    for a in sizes:
        for b in sizes:
            if a < b:
                assert not seeds_of[a] & seeds_of[b], (scale, a, b)
