"""apps/likeforlike.py on piles grown here (issue 22 sections 3, 4): mu_f and the size order
keep their piles apart, each pile's growth W(L) table is what its recording's states give,
a short span of L reads "not measurable", the floored fit of pooled tables returns a known
alpha and sigma_0 with an honest error, an older CSV reads with the defaults and leaves
every table as it was, and the N = 4000 section lists the piles a campaign asks for."""

from __future__ import annotations

import csv
import importlib
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from app_loader import load_app

import taichipile as tp
from taichipile.analysis import likeforlike as lfl
from taichipile.analysis.repose import fit_triangle, surface_points

rough = importlib.import_module("taichipile.analysis.roughness")
APP = Path(__file__).parent.parent / "apps" / "likeforlike.py"
N, EVERY = 80, 10


def _app():
    return load_app("likeforlike")


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    """Three piles of the paper's model, and seed 0 again with mu_f = 4 and with the
    large grain first."""
    root = tmp_path_factory.mktemp("camp")
    (root / "piles").mkdir()
    variants = [dict(seed=s) for s in (0, 1, 2)]
    variants += [dict(seed=0, mu_floor=4.0), dict(seed=0, size_order="alternate-large")]
    for k, v in enumerate(variants):
        p = tp.grow(n=N, mu=1.0, snapshot_every=EVERY, **v)
        p.save(root / "piles" / f"p{k}.h5")
    return root


@pytest.fixture(scope="module")
def collected(campaign, tmp_path_factory):
    out = tmp_path_factory.mktemp("csv") / "piles.csv"
    assert _app().collect([campaign], out) == 0
    return out


def test_mu_floor_and_size_order_keep_their_piles_apart(collected):
    rows = list(csv.DictReader(collected.open()))
    assert len(rows) == 5 and sum(r["seed"] == "0" for r in rows) == 3
    by = {(r["mu_floor"], r["size_order"]) for r in rows if r["seed"] == "0"}
    assert by == {("", "alternate"), ("4.0", "alternate"), ("", "alternate-large")}
    app = _app()
    num = app._num_rows(app._read_rows(collected))
    # mu_f = 4 is its own point: not among the paper model's readings
    pts = lfl.points(num, (), "tan_triangle")
    assert set(pts[(1.0, N)]) == {("fire", "gripping"), ("fire", "gripping", "alternate-large")}
    assert pts[(1.0, N)][("fire", "gripping")].count == 3
    four = lfl.points(num, (), "tan_triangle", mu_floor=4.0)
    assert four[(1.0, N)][("fire", "gripping")].count == 1
    names = {lfl.pile_id(r) for r in num}
    assert len(names) == 5
    assert set(np.load(collected.with_suffix(".npz"))) >= names | {"growth/" + k for k in names}


def _independent_width(x, radius):
    """L and W of one state from the definitions: the triangle fit's flank length, and
    the rms perpendicular distance of the surface points from each flank's own line."""
    fit = fit_triangle(x, radius)
    _, pts = surface_points(x, radius)
    d = []
    for side in (pts[:, 0] < fit.apex_x, pts[:, 0] > fit.apex_x):
        u, h = pts[side, 0], pts[side, 1]
        A = np.column_stack([u, np.ones_like(u)])
        (b, a), *_ = np.linalg.lstsq(A, h, rcond=None)
        d.append((h - a - b * u) * math.cos(math.atan(b)))
    d = np.concatenate(d)
    return fit.apex_height / math.sin(fit.value), math.sqrt(np.mean(d * d))


def test_each_piles_growth_table_is_its_recordings_states(campaign, collected):
    tables = np.load(collected.with_suffix(".npz"))
    for rec in sorted((campaign / "piles").glob("*.h5")):
        pile = tp.load(rec)
        key = lfl.pile_id(_app()._pile_ident(pile))
        t = tables["growth/" + key]
        snaps = pile.snapshots
        want_n = [int(n) for n in snaps.n if n >= 1]
        got = {int(n): (L, W) for n, L, W in t}
        skipped = 0
        for k, n in enumerate(want_n):
            try:
                L, W = _independent_width(snaps.positions(k), pile.radius[:n])
            except ValueError:  # too small for a triangle: the table skips it too
                skipped += 1
                assert n not in got
                continue
            assert got[n] == pytest.approx((L, W), rel=1e-9)
        assert len(got) == len(want_n) - skipped and len(got) >= 5
        assert max(got) == N


def test_a_short_span_of_L_is_not_measurable(collected, tmp_path):
    app = _app()
    app.report(collected, None, tmp_path / "rep", ["campaigns/x"])
    text = (tmp_path / "rep" / "report.md").read_text()
    tables = np.load(collected.with_suffix(".npz"))
    rows = [r for r in app._num_rows(app._read_rows(collected)) if lfl.row_mu_floor(r) is None]
    rows = [r for r in rows if lfl.row_size_order(r) == "alternate"]
    L = np.concatenate([tables["growth/" + lfl.pile_id(r)][:, 1] for r in rows])
    # pooled over the 3 piles, state by state; the range is fixed as a fraction of the top
    pooled = rough.pooled_growth([tables["growth/" + lfl.pile_id(r)] for r in rows])
    Lp = pooled.L[pooled.L >= rough.GROWTH_FIT_FROM * pooled.L.max()]
    span = math.log10(Lp.max() / Lp.min())
    assert span < 1 and L.max() / L.min() < 10
    line = next(
        s for s in text.splitlines() if s.startswith(f"| μ = 1, N = {N} | FIRE, gripping floor |")
    )
    assert "not measurable at this N" in line and f"{span:.2f} decades" in line
    assert "α" in text and (tmp_path / "rep" / "growth_roughness.png").stat().st_size > 10_000


def _tables(rng, alpha, s0=0.8, a=0.3, piles=8, noise=0.03):
    L = np.geomspace(4, 300, 60)
    W = np.sqrt(s0**2 + (a * L**alpha) ** 2)
    n = np.arange(1, 61) * 20
    return [
        np.column_stack([n, L, W * (1 + noise * rng.normal(size=L.size))]) for _ in range(piles)
    ]


def test_the_floored_fit_of_pooled_piles_returns_alpha_and_sigma0_with_a_fair_error():
    rng = np.random.default_rng(3)
    fits = [rough.growth_exponent(_tables(rng, 0.39)) for _ in range(40)]
    alphas = np.array([g.alpha for g in fits])
    errs = np.array([g.err for g in fits])
    assert all(g.measurable and g.span > 1 for g in fits)
    assert np.mean(alphas) == pytest.approx(0.39, abs=3 * np.std(alphas) / math.sqrt(40))
    assert np.median([g.fit.sigma0 for g in fits]) == pytest.approx(0.8, rel=0.1)
    # the jackknife over piles is the spread of the estimate (within 35%)
    assert np.median(errs) == pytest.approx(np.std(alphas), rel=0.35)
    assert lfl.growth_verdict(fits[0], 1.0).consistent
    steep = rough.growth_exponent(_tables(rng, 0.6))
    assert lfl.growth_verdict(steep, 1.0).differs
    # the local slopes follow the fitted law's, which climbs from the floor towards alpha
    model = steep.model_slope(steep.slope_L)
    assert np.all(np.diff(model) > 0) and model[-1] == pytest.approx(0.6, abs=0.01)
    assert len(steep.slope) >= 10
    assert np.mean(((steep.slope - model) / steep.slope_err) ** 2) < 2.5
    # under a decade: no verdict, whatever the fit gives
    short = rough.growth_exponent([t[t[:, 1] > 40] for t in _tables(rng, 0.39)])
    assert short.fit is not None and short.span < 1 and not short.measurable
    assert lfl.growth_verdict(short, 1.0) is None


def _sections(text: str) -> dict[str, list[str]]:
    out, name = {}, None
    for line in text.splitlines():
        if line.startswith("## "):
            name = line
            out[name] = []
        elif name:
            out[name].append(line)
    return out


def test_an_older_csv_reads_with_the_defaults_and_changes_no_table(collected, tmp_path):
    app = _app()
    rows = list(csv.DictReader(collected.open()))
    paper_model = [r for r in rows if r["mu_floor"] == "" and r["size_order"] == "alternate"]
    old_cols = [c for c in rows[0] if c not in ("mu_floor", "size_order")]
    for name, cols, rs in (("new", list(rows[0]), paper_model), ("old", old_cols, paper_model)):
        (tmp_path / name).mkdir()
        with (tmp_path / name / "piles.csv").open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
            w.writeheader()
            w.writerows(rs)
        (tmp_path / name / "piles.npz").write_bytes(collected.with_suffix(".npz").read_bytes())
        app.report(tmp_path / name / "piles.csv", None, tmp_path / name / "rep", ["campaigns/x"])
    old = app._read_rows(tmp_path / "old" / "piles.csv")
    assert {(r["mu_floor"], r["size_order"]) for r in old} == {("", "alternate")}
    a = (tmp_path / "new" / "rep" / "report.md").read_text().splitlines()[3:]
    b = (tmp_path / "old" / "rep" / "report.md").read_text().splitlines()[3:]
    assert a == b
    # the mu_f = 4 pile adds no row to the tan(phi) tables; the large-first pile is a reading
    app.report(collected, None, tmp_path / "all", ["campaigns/x"])
    full = _sections((tmp_path / "all" / "report.md").read_text())
    base = _sections("\n".join(a))
    for s in (
        "## Eq. (pade) per reading and N (triangle fit)",
        "## The size exponent per reading (triangle fit)",
    ):
        assert full[s] == base[s]
    tri = full["## Triangle fit (the project's definition)"]
    assert "FIRE, gripping floor, large first" in tri[1] and len(tri) == len(
        base["## Triangle fit (the project's definition)"]
    )
    assert "(3; " in tri[3]  # the paper's model at mu = 1: three piles, not four


def _fake_4000(tmp_path, dips_by_reading):
    """A piles.csv of N = 4000 rows with given dips (the report reads nothing else)."""
    app = _app()
    rows = []
    for (floor, order), dips in dips_by_reading.items():
        for s, d in enumerate(dips):
            rows.append(
                dict(
                    solver="fire", floor=floor, size_order=order, mu="1.0", mu_floor="",
                    n="4000", seed=str(s), tan_triangle="0.4", tan_flank="0.4",
                    apex_height="50", dip_smooth=str(d), seconds="600",
                )
            )  # fmt: skip
    tmp_path.mkdir(parents=True, exist_ok=True)
    path = tmp_path / "piles.csv"
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=app.COLUMNS)
        w.writeheader()
        w.writerows(rows)
    plan = tmp_path / "plan.toml"
    plan.write_text(
        "seed_start = 0\n[[grid]]\nmu = [1.0]\nn = [4000]\nseeds = 6\n"
        '[[grid]]\nmu = [1.0]\nn = [4000]\nfloor = ["fixed"]\nseeds = 4\n'
        "[[grid]]\nmu = [1.0]\nmu_floor = [4.0]\nn = [4000]\nseeds = 5\n"
    )
    app.report(path, None, tmp_path / "rep", ["campaigns/x"], [plan])
    return (tmp_path / "rep" / "report.md").read_text()


def test_the_4000_section_lists_asked_piles_and_judges_with_the_readings_systematic(tmp_path):
    rng = np.random.default_rng(0)
    seen = list(0.3 + 0.02 * rng.normal(size=4))
    text = _fake_4000(tmp_path / "a", {("gripping", "alternate"): seen})
    sec = _sections(text)["## The dip at N = 4000 (issue 22 section 3)"]
    assert any("| μ = 1 | FIRE, gripping floor | 4 (6) |" in s and "dip seen" in s for s in sec)
    assert any(
        "| μ = 1 | FIRE, fixed floor | 0 (4) |" in s and "no piles yet (4 asked)" in s for s in sec
    )
    assert any(s.startswith("- μ = 1, μ_f = 4, N = 4000: no piles yet (5 asked)") for s in sec)
    assert any(s.startswith("- μ = 1, N = 4000: **dip seen**") for s in sec)
    # a second reading with no dip: the systematic (0.3) now holds the difference from 0
    flat = list(0.02 * rng.normal(size=4))
    text = _fake_4000(
        tmp_path / "b", {("gripping", "alternate"): seen, ("fixed", "alternate"): flat}
    )
    sec = _sections(text)["## The dip at N = 4000 (issue 22 section 3)"]
    line = next(s for s in sec if s.startswith("- μ = 1, N = 4000:"))
    assert "**no dip beyond the errors**" in line and "within 2 systematic errors" in line
    assert "seen under FIRE, gripping floor; not under FIRE, fixed floor" in line
    cost = next(s for s in sec if s.startswith("| μ = 1 | FIRE, gripping floor | 4 (6) | 0.67 |"))
    assert cost.endswith("| 600 | 1.0 |")  # 6 piles asked at 600 core-s each
    total = next(s for s in sec if s.startswith("| all |"))
    assert total == "| all | | 8 (15) | 1.33 | | 1.7 + 5 piles not priced yet |"


def test_a_bad_plan_is_one_line_exit_2_and_writes_nothing(collected, tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[[grid]]\nmu = [1.0]\nbogus = [3]\n")
    for plan in (bad, tmp_path / "missing.toml"):
        with pytest.raises(SystemExit) as e:
            _app().main(
                [
                    "report",
                    "--piles",
                    str(collected),
                    "--plan",
                    str(plan),
                    "--out",
                    str(tmp_path / "rep"),
                ]
            )
        assert e.value.code == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"--plan {plan}:") and "\n" not in err
    assert not (tmp_path / "rep").exists()


def test_a_points_alpha_verdict_carries_the_readings_systematic():
    from taichipile.figures import likeforlike as sections

    rng = np.random.default_rng(5)
    g, f = ("fire", "gripping"), ("fire", "fixed")
    steep = rough.growth_exponent(_tables(rng, 0.55, noise=0.01))
    v, s = lfl.growth_point_verdict({g: steep}, 1.0)
    assert v.differs and not s.others
    # a second reading at the paper's alpha: the systematic now holds the difference
    by = {g: steep, f: rough.growth_exponent(_tables(rng, 0.39, noise=0.01))}
    v, s = lfl.growth_point_verdict(by, 1.0)
    assert v.consistent and s.error == pytest.approx(abs(by[f].alpha - steep.alpha))
    text = sections.growth_point_text(by, 1.0)
    assert "within 2 systematic errors over FIRE, gripping floor, FIRE, fixed floor" in text
    # the default reading under a decade: no verdict, whatever the other readings give
    short = rough.growth_exponent([t[t[:, 1] > 40] for t in _tables(rng, 0.39)])
    assert lfl.growth_point_verdict({g: short, f: by[f]}, 1.0) is None
    L = np.geomspace(4, 300, 60)  # the tables' L
    span = math.log10(300 / L[L > 40].min())
    text = sections.growth_point_text({g: short}, 1.0)
    assert f"**not measurable at this N** (L spans {span:.2f} decades over 8 piles)" in text


def test_a_state_where_few_piles_happen_to_agree_does_not_decide_the_fit():
    rng = np.random.default_rng(11)
    tables = _tables(rng, 0.39, piles=3)
    clean = rough.growth_exponent(tables)
    odd = [t.copy() for t in tables]
    for k, t in enumerate(odd):  # one state 15% high in every pile, its s.e. a millionth
        t[30, 2] = 1.15 * tables[0][30, 2] * (1 + 1e-6 * k)
    fit = rough.growth_exponent(odd)
    # weighted by that state's own s.e., the fit goes through it and alpha moves
    p = rough.pooled_growth(odd)
    raw = rough.fit_floored_width(p.L, p.W, p.W_err)
    assert abs(raw(p.L[30]) - p.W[30]) < 1e-3 * p.W[30]
    assert abs(raw.alpha - clean.alpha) > clean.err
    # weighted by the piles' spread over 0.1 decade of L, it is one state among many
    assert abs(fit.alpha - clean.alpha) < 0.25 * abs(raw.alpha - clean.alpha)


@pytest.mark.parametrize("decades", [0.4, 1.2])
def test_an_alpha_pinned_at_the_fits_bound_prints_no_error_and_gets_no_verdict(decades):
    from taichipile.analysis.fits import fit_quality
    from taichipile.figures.likeforlike import roughness_cells

    L = np.geomspace(20.0, 20.0 * 10**decades, 8)
    pinned = rough.FlooredFit(
        alpha=rough.FLOORED_ALPHA_MAX, err=1e-10, sigma0=1.0, sigma0_err=0.1, amplitude=1e-3,
        quality=fit_quality(1.0, 5), L_range=(L[0], L[-1]), decades=decades, used=8,
    )  # fmt: skip
    g = rough.GrowthExponent(
        pooled=None, fit=pinned, err=1e-10, span=decades, piles=16, from_fraction=0.05,
        slope_L=L[:-1], slope=np.zeros(7), slope_err=np.ones(7),
    )  # fmt: skip
    _, _, alpha, text = roughness_cells(g, 1.0)
    assert "2, the fit's bound" in alpha and "0.0000" not in alpha
    assert "differs" not in text and "consistent" not in text
