"""The paper-scale driver: each point grows in batches until its error bar reaches the
target or its pile cap, every batch extending one campaign (no engine: the growth and the
statistic are stand-ins that count)."""

import math
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from taichipile.analysis import likeforlike as lfl
from taichipile.figures import cost, report
from taichipile.figures import paper_scale as ps
from taichipile.figures.likeforlike import dip_point_verdict
from taichipile.figures.quantities import angle, paper_points, paper_tanphi
from taichipile.figures.rows import fmt
from taichipile.figures.scales import SEED_STRIDE


def test_points_grow_until_their_error_or_their_cap(tmp_path):
    seen = []

    def run(campaign, root, **kw):
        seen.append({(t.params.model.mu, t.params.growth.n): 0 for t in campaign.tasks()})
        for t in campaign.tasks():
            key = (t.params.model.mu, t.params.growth.n)
            seen[-1][key] += 1
            assert t.params.growth.seed >= t.params.growth.n * SEED_STRIDE  # disjoint seeds
        return SimpleNamespace(ok=True)

    def statistic(root, point):  # an error bar that shrinks like 1/sqrt(piles)
        piles = seen[-1][(float(point.grid["mu"][0]), point.n)]
        return 0.3, (0.5 if point.name.startswith("a") else 5.0) / math.sqrt(piles)

    points = (
        ps.PaperPoint("a mu=1", {"mu": [1.0], "n": [400]}),  # 0.5/sqrt(k) < 0.07: k = 75
        ps.PaperPoint("b mu=0.1", {"mu": [0.1], "n": [400]}),  # never: the cap, 150
        ps.PaperPoint("c tan", {"mu": [0.2], "n": [300]}, None, 0.0, 8, 8),  # 8, once
    )
    out = []
    res = ps.run_points(
        tmp_path, points, run=run, aggregate=lambda root: None, statistic=statistic,
        on_point=out.append,
    )  # fmt: skip
    assert [o.piles for o in res.outcomes] == [75, 150, 8]
    assert "below the target" in res.outcomes[0].reason and "cap" in res.outcomes[1].reason
    assert out == res.outcomes
    # every batch extends the same campaign: the earlier points keep their piles
    assert len(seen) == 3 + 6 + 1 and seen[3] == {(1.0, 400): 75, (0.1, 400): 25}
    assert seen[-1] == {(1.0, 400): 75, (0.1, 400): 150, (0.2, 300): 8}


def test_the_issues_points_in_order():
    names = [p.name for p in ps.POINTS]
    assert names[:3] == ["dip mu=1 N=4000", "dip mu=0.1 N=4000", "dip mu=1 mu_f=4 N=4000"]
    tan = [p for p in ps.POINTS if p.statistic is None]
    assert [p.grid["mu"][0] for p in tan] == list(ps.TAN_MUS) and all(p.n == 3000 for p in tan)
    assert all(p.max_piles == 150 and p.target_err == 0.07 for p in ps.POINTS[:3])


# --------------------------------------------------------------------------- the report
# a paper-scale campaign in miniature: the same kinds of points at sizes that grow in
# milliseconds (lattice triangles with designed measures, tests/figures_fakes.py)
sys.path.insert(0, str(Path(__file__).resolve().parent))
import figures_fakes as ff  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

SMALL = (
    ps.PaperPoint("dip mu=1 N=80", {"mu": [1.0], "n": [80]}, batch=4),
    ps.PaperPoint("dip mu=0.1 N=80", {"mu": [0.1], "n": [80]}, batch=4),
    ps.PaperPoint("dip mu=1 mu_f=4 N=80", {"mu": [1.0], "mu_floor": [4.0], "n": [80]}, batch=4),
    *(ps.PaperPoint(f"tan mu={m:g} N=60", {"mu": [m], "n": [60]}, None, 0.0, 3, 3)
      for m in (0.05, 0.1, 0.3, 1.0)),
)  # fmt: skip
PER_GRAIN = {80: 0.002, 60: 0.001}  # designed relaxation seconds per grain
DEFAULT = lfl.DEFAULT_READING
DEFAULT_NAME = lfl.reading_name(*DEFAULT)


def _grow_tasks(camp, root: Path) -> None:
    """Each task of ``camp`` grown by the lattice fake into ``root``, every grain's log
    saying it took PER_GRAIN[N] seconds."""
    import h5py

    for t in camp.tasks():
        path = root / t.recording
        path.parent.mkdir(parents=True, exist_ok=True)
        ff.triangle_grow(t.params, recording=path)
        with h5py.File(path, "r+") as h5:
            h5["observables/growth/seconds/value"][...] = PER_GRAIN[t.params.growth.n]


def grow_small(root: Path, done: dict[str, int], threads: dict[str, int] | None = None):
    """Recordings of ``done[name]`` piles per point, each grain's log saying it took
    PER_GRAIN[N] seconds, the index marking them done on ``threads[name]`` threads (1),
    aggregated with the designed measures."""

    from taichipile import ensemble as ens
    from taichipile.ensemble import Campaign
    from taichipile.ensemble.index import Index

    camp = Campaign.from_dict(ps.campaign_dict(SMALL, done))
    idx = Index.open(root, camp)
    _grow_tasks(camp, root)
    idx.refresh()
    for rec in idx.tasks.values():
        point = next(p for p in SMALL if cost._belongs(rec.task.params, p))
        rec.threads = (threads or {}).get(point.name, 1)
    idx.save()
    ens.aggregate(root, measures=ff.designed_measures, measures_id="figures-test")


def recorded_dips(root: Path, point) -> list[float]:
    """The layout-free dip of every finished pile of ``point`` in ``root``, from its
    recording."""
    from taichipile import pile as pile_io
    from taichipile.analysis.smoothdip import pile_dip
    from taichipile.ensemble.index import Index

    want = {k: v[0] for k, v in point.grid.items()}
    want = {"mu_floor": None, "floor": "gripping", "size_order": "alternate", **want}
    return [
        pile_dip(pile_io.load(root / t.recording)).depth
        for t in Index.load(root).tasks.values()
        if t.status == "done" and all(t.task.params.flat()[k] == v for k, v in want.items())
    ]


def table_row(text: str, name: str) -> str:
    return next(ln for ln in text.splitlines() if ln.startswith(f"| {name} |"))


def test_the_report_of_a_campaign_with_no_piles_says_so(tmp_path):
    path = ps.write_report(tmp_path / "nothing", tmp_path / "out", SMALL)
    text = path.read_text()
    for p in SMALL:
        assert "| no piles yet |" in table_row(text.split("## Cost")[0], p.name)
    assert "no summary" in text and "Not drawn" in text
    for name in (paper_points.BASEP_FIGURE, paper_tanphi.TANPHI_FIGURE):  # a picture saying why
        assert (tmp_path / "out" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    # what is short: the dips by the issue's scatter, (0.6 / 0.07)^2 -> 74 piles each
    need = math.ceil((cost.ISSUE_SCATTER / 0.07) ** 2)
    short = text.split("## Still short")[1]
    assert table_row(short, SMALL[0].name).split(" | ")[3:6] == [
        str(need),
        str(need),
        str(need * 80),
    ]
    total = 3 * need * 80 + 4 * 3 * 60
    assert f"still need {3 * need + 12} piles ({total} pile-grains)" in text
    assert "unknown until a pile has been timed" in text


def test_the_report_gives_each_points_statistic_verdict_and_cost(tmp_path):
    from taichipile.ensemble import Summary

    root = tmp_path / "camp"
    done = {p.name: 4 for p in SMALL}
    done["tan mu=0.3 N=60"] = 1  # one pile: no error bar
    done["tan mu=1 N=60"] = 0  # none yet
    grow_small(root, done, threads={"dip mu=0.1 N=80": 2})
    text = ps.write_report(root, tmp_path / "out", SMALL, aggregate=False).read_text()
    points = {
        (p.params.flat()["mu"], p.params.flat()["n"], p.params.flat()["mu_floor"]): p
        for p in Summary(root / "summary.h5").points
    }
    data, _ = report._load(root)
    assert data is not None
    st = paper_points.statuses(data, SMALL)
    # the dip: the mean and standard error over piles of each pile's layout-free dip,
    # recomputed here from the recordings (analysis.smoothdip.pile_dip), judged by the
    # like-for-like report's own verdict (no other reading here: no systematic)
    own = recorded_dips(root, SMALL[0])
    s = st["dip mu=1 N=80"]
    assert s.piles == len(own) == 4 and math.isclose(s.value, np.mean(own), rel_tol=1e-9)
    assert math.isclose(s.err, np.std(own, ddof=1) / 2, rel_tol=1e-9)
    alone = {DEFAULT: lfl.Reading(DEFAULT_NAME, np.mean(own), np.std(own, ddof=1) / 2, 4)}
    assert s.verdict.startswith(dip_point_verdict(alone))
    assert "no other reading measured: no systematic" in s.verdict
    assert "| dip mu=1 N=80 | 80 | 4 | `" in text  # the root it came from
    # the mu_f = 4 piles lie where the mu_f = 2 mu ones do (the fakes ignore mu_f): the
    # same layout-free dip, so the comparison resolves nothing
    assert "not resolved from mu_f = 2 mu (0.0\u03c3)" in st["dip mu=1 mu_f=4 N=80"].verdict
    assert "no error bar, no verdict" in st["tan mu=0.3 N=60"].verdict
    assert st["tan mu=1 N=60"].piles == 0 and st["tan mu=1 N=60"].verdict == "no piles yet"
    t = points[(0.05, 60, None)].per_pile("tan_phi")
    assert math.isclose(st["tan mu=0.05 N=60"].value, t.mean(), rel_tol=1e-9)
    # the cost, from the recordings' per-grain seconds times the threads
    costs = cost.point_costs(root, SMALL)
    c, c2 = costs["dip mu=1 N=80"], costs["dip mu=0.1 N=80"]
    assert c.piles == 4 and c.grains == 320
    assert math.isclose(c.core_hours, 4 * 80 * 0.002 / 3600)
    assert math.isclose(c2.core_hours, 2 * c.core_hours)  # two threads per pile
    assert math.isclose(c.piles_per_hour(2), 2 * 3600 / (80 * 0.002))
    assert costs["tan mu=1 N=60"].piles == 0
    row = table_row(text.split("## Cost")[1], "dip mu=1 N=80").split(" | ")
    assert row[1:4] == ["4", "320", f"{c.core_hours:.3g}"] and row[6] == "4.5e+04"
    # what is short: 2 piles at the one-pile point (its own cost), 3 at the empty one
    # (the campaign's cost per pile carried to N = 60 by N^1.5)
    sf = {s.name: s for s in cost.shortfalls(st, costs, SMALL)}
    assert sf["tan mu=0.3 N=60"].short == 2
    assert math.isclose(sf["tan mu=0.3 N=60"].core_hours, 2 * 60 * 0.001 / 3600)
    timed = [(p.n, costs[p.name]) for p in SMALL if costs[p.name].piles]
    per = sum(c.core_seconds * (60 / n) ** 1.5 for n, c in timed) / sum(c.piles for _, c in timed)
    assert math.isclose(sf["tan mu=1 N=60"].core_hours, 3 * per / 3600)
    assert sf["dip mu=1 N=80"].short == 0  # its error is below the target
    assert (
        "Eq. (pade) fitted at N = 60" in text and "No pile of this campaign grew on a GPU" in text
    )
    assert (tmp_path / "out" / f"{paper_points.BASEP_FIGURE}.png").stat().st_size > 10_000
    # the readings table, from the recordings: its centred footprint dip is the mean of
    # the piles' own window dips as the aggregation's measures compute them
    from taichipile import pile as pile_io
    from taichipile.ensemble.index import Index
    from taichipile.ensemble.measures import pile_measures

    readings = text.split("The dip in every reading")[1].split("##")[0]
    idx = Index.load(root)
    own = [
        pile_measures(pile_io.load(root / t.recording))["dip_window"]
        for t in idx.tasks.values()
        if cost._belongs(t.task.params, SMALL[0]) and t.status == "done"
    ]
    centred = table_row(readings, SMALL[0].name)  # the first row: the centred layout
    assert "| centred |" in centred
    assert centred.split(" | ")[2].startswith(fmt(np.mean(own), np.std(own, ddof=1) / 2))
    assert sum(ln.startswith("| dip ") for ln in readings.splitlines()) == 2 * sum(
        p.statistic == "dip" for p in SMALL
    )


def test_a_pade_fit_that_fails_its_chi2_test_is_reported_failed(monkeypatch):
    import numpy as np

    from taichipile import theory as th

    mu = np.array([0.01, 0.03, 0.1, 0.3, 1.0, 2.0])
    fit = th.PadeFit(2.5, 0.01, 5.6, 0.1, np.eye(2), math.radians(24), 0.001, 40.0, 6)
    table = angle.TanTable(mu, mu, np.full(6, 3000.0), mu, mu, mu, mu, np.full(6, 8))
    monkeypatch.setattr(angle, "pade", lambda data, n: angle.PadeResult(fit, n, table, True))
    rows = paper_tanphi.pade_rows(object(), 3000)
    assert "fit rejected" in rows.c1 and "fit rejected" in rows.phi_max
    assert "consistent" not in rows.c1  # C1 = 2.5 exactly, but the law fails


def test_the_shortfall_of_a_point_below_its_target_comes_from_its_own_scatter():
    point = ps.PaperPoint("p", {"mu": [1.0], "n": [400]})
    st = paper_points.PointStatus(point, piles=12, err=0.1, scatter=0.35)
    other = ps.PaperPoint("q", {"mu": [0.1], "n": [100]})
    costs = {"p": cost.PointCost(), "q": cost.PointCost(piles=2, core_seconds=20.0)}
    sf = cost.shortfalls(
        {"p": st, "q": paper_points.PointStatus(other, piles=2)}, costs, (point, other)
    )
    assert sf[0].needed == math.ceil((0.35 / 0.07) ** 2) == 25 and sf[0].short == 13
    assert math.isclose(sf[0].core_seconds_per_pile, 10.0 * 4**1.5)  # carried by N^1.5
    assert "estimated" in sf[0].basis_cost and sf[0].pile_grains == 13 * 400


def test_figures_scale_paper_no_grow_writes_the_report(tmp_path):
    from taichipile.cli.figures import main
    from taichipile.ensemble import Campaign
    from taichipile.ensemble.index import Index

    root = tmp_path / "camp"
    # the index alone: the points' tasks, none finished
    Index.open(
        root, Campaign.from_dict(ps.campaign_dict(done={p.name: 1 for p in ps.POINTS}))
    ).save()
    out = tmp_path / "out"
    rc = main(["--scale", "paper", "--no-grow", "--campaign", str(root), "--out", str(out),
               "--quiet"])  # fmt: skip
    text = (out / "report.md").read_text()
    assert rc == 0
    for p in ps.POINTS:
        assert table_row(text, p.name).endswith("| no piles yet |"), p.name
    # the paper's own ensembles are its stress-field piles, not N = 4000 ones
    assert "not at N = 4000" in text and "--scale stress" in text
    assert "the paper's own ensemble at mu" not in text


def test_a_dip_verdict_is_the_like_for_like_one_with_the_state_of_its_target():
    point = ps.PaperPoint("p", {"mu": [1.0], "n": [400]}, max_piles=8)

    def verdict(depth, err, piles):
        st = paper_points.PointStatus(point, piles=piles, value=depth, err=err)
        st.dip = lfl.Reading(DEFAULT_NAME, depth, err, piles)
        return paper_points._dip_verdict(st, None)

    assert "undecided" in verdict(0.3, 0.3, 8) and "not final" in verdict(0.3, 0.3, 4)
    assert verdict(0.5, 0.05, 6).startswith("**dip seen**: depth 0.500 ± 0.050")
    assert "peaks at the axis" in verdict(-0.5, 0.05, 6)  # a peak, not a dip
    # none seen: the one-sided 95% bound, max(depth, 0) + 1.645 err
    assert "no dip beyond the errors** (depth < 0.132, 95%)" in verdict(0.05, 0.05, 8)
    assert "no error bar" in verdict(0.5, float("nan"), 1)


def test_growth_seconds_is_the_recordings_own_log(tmp_path):
    import numpy as np

    from taichipile import recording as rec

    for path in (
        ROOT / "recordings/reference_n300_mu1.h5",
        ROOT / "tests/data/recording_schema1.h5",
    ):
        seconds = rec.growth_seconds(path)
        pile = rec.load_pile(path)  # the whole recording, read and checked
        np.testing.assert_array_equal(seconds, pile.log["seconds"])
        assert len(seconds) == pile.n
    with pytest.raises(rec.RecordingError, match="no such file"):
        rec.growth_seconds(tmp_path / "none.h5")


def test_the_report_gives_the_roughness_of_the_dip_points_from_their_recordings(
    tmp_path, monkeypatch
):
    """The roughness section's growth alpha is the floored fit of the piles' growth tables
    (analysis.roughness.growth_exponent), recomputed here from each recording's measures
    (the designed W(L) of the fakes); under a decade of L it reads 'not measurable at
    this N' with the span of the fit's range."""
    from taichipile import pile as pile_io
    from taichipile.analysis import windowroughness as wr
    from taichipile.analysis.roughness import growth_exponent
    from taichipile.ensemble.index import Index
    from taichipile.figures.growth_text import alpha_text

    point = ps.PaperPoint("dip mu=1 N=400", {"mu": [1.0], "n": [400], "snapshot_every": [40]})
    monkeypatch.setattr(sys.modules[__name__], "SMALL", (point,))
    monkeypatch.setitem(PER_GRAIN, 400, 0.001)
    root = tmp_path / "camp"
    grow_small(root, {point.name: 3})
    text = ps.write_report(root, tmp_path / "out", (point,), aggregate=False).read_text()
    section = text.split("## Roughness of the base-pressure piles (N = 400)")[1].split("##")[0]
    piles = [
        pile_io.load(root / t.recording)
        for t in Index.load(root).tasks.values()
        if t.status == "done"
    ]
    tables = []
    for p in piles:
        m = ff.designed_measures(p)
        n, L, W = m["grid/roughness_n"], m["roughness_L"], m["roughness_W"]
        ok = np.isfinite(L) & np.isfinite(W)
        tables.append(np.column_stack([n[ok], L[ok], W[ok]]))
    g = growth_exponent(tables)
    cells = table_row(section, f"{point.name}: W(L) over growth").split(" | ")
    assert cells[2] == alpha_text(g)
    assert cells[3] == f"{g.span:.2f}" and g.span < 1
    assert "pooled over 3 piles" in cells[4] and "jackknife over piles" in cells[4]
    assert cells[5].startswith("not measurable at this N")
    window = table_row(section, f"{point.name}: window W(l), final surfaces").split(" | ")
    direct = wr.window_roughness(piles)
    assert window[2] == fmt(direct.alpha, direct.err) and "3 final surfaces" in window[4]
    assert (tmp_path / "out" / "paper_roughness.png").stat().st_size > 10_000


def test_the_report_has_no_roughness_section_below_two_piles_a_point(tmp_path):
    root = tmp_path / "camp"
    grow_small(root, {p.name: (1 if p.statistic == "dip" else 0) for p in SMALL})
    text = ps.write_report(root, tmp_path / "out", SMALL, aggregate=False).read_text()
    assert "## Roughness" not in text
    assert not (tmp_path / "out" / "paper_roughness.png").exists()


def test_the_pade_fit_leaves_out_a_point_without_an_error_bar_when_three_have_one(tmp_path):
    """Three tan(phi) points with 4 piles and one with a single pile: the fit is weighted
    over the three (the same as fitting their means and standard errors directly, with a
    chi^2 test), and the report names the point left out."""
    from taichipile import theory as th
    from taichipile.ensemble import Summary

    root = tmp_path / "camp"
    done = {p.name: 4 for p in SMALL}
    done["tan mu=0.3 N=60"] = 1
    grow_small(root, done)
    text = ps.write_report(root, tmp_path / "out", SMALL, aggregate=False).read_text()
    data, _ = report._load(root)
    fit = angle.pade(data, 60)
    assert fit.weighted and fit.left_out == (0.3,)
    tans = {
        p.params.flat()["mu"]: p.per_pile("tan_phi")
        for p in Summary(root / "summary.h5").points
        if p.params.flat()["n"] == 60
    }
    mus = [0.05, 0.1, 1.0]
    mean = [tans[m].mean() for m in mus]
    sem = [tans[m].std(ddof=1) / 2 for m in mus]
    direct = th.fit_pade(np.array(mus), np.array(mean), np.array(sem))
    assert math.isclose(fit.fit.C1, direct.C1, rel_tol=1e-6)
    assert math.isclose(fit.fit.phi_max, direct.phi_max, rel_tol=1e-6)
    assert "chi2/dof" in text.split("Eq. (pade) fitted at N = 60")[1].split("\n")[0]
    assert "left out, one pile and no error bar: mu = 0.3" in text


def test_make_figures_runs_the_paper_scale_through_the_same_entry(tmp_path):
    """``make_figures(scale="paper")`` writes the paper scale's report from its quantities
    (scales.QUANTITIES["paper"]): the same text as the paper-scale driver's report."""
    from taichipile.figures import make_figures, scales

    root = tmp_path / "camp"
    grow_small(root, {p.name: 2 for p in SMALL})
    a = make_figures(root, tmp_path / "a", scale="paper", points=SMALL, dpi=30)
    b = ps.write_report(root, tmp_path / "b", SMALL, dpi=30, aggregate=False)
    body = [ln for ln in a.report.read_text().splitlines() if not ln.startswith("Generated")]
    assert body == [ln for ln in b.read_text().splitlines() if not ln.startswith("Generated")]
    assert scales.QUANTITIES["paper"] == ("paper_points", "paper_tanphi", "paper_roughness")
    for name in ("paper_basep", "paper_tanphi", "paper_roughness"):
        assert (tmp_path / "a" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    # an absolute campaign path outside the working directory is named by its folder
    header = a.report.read_text().splitlines()[2]
    assert "from `camp`:" in header and str(tmp_path) not in header


def test_a_tan_verdict_carries_the_readings_systematic():
    from taichipile import paper
    from taichipile.analysis import likeforlike as lfl
    from taichipile.figures.quantities.angle import matched_tan_row

    mu, n = 1.0, 3000
    law = paper.tan_phi(mu, n)
    phi = math.atan(law * 1.1)  # 10% steep: many standard errors at this error bar
    row = matched_tan_row("tan", mu, n, phi, 0.002, "")
    assert "differs" in row.verdict
    g, f = ("fire", "gripping"), ("fire", "fixed")
    G, F = lfl.reading_name(*g), lfl.reading_name(*f)
    wide = {(mu, 1000): {g: lfl.Reading(G, 0.5, 0.01, 16), f: lfl.Reading(F, 0.6, 0.01, 16)}}
    text = paper_points._with_systematic(row, mu, n, wide)  # +20% carried: within it
    assert text.startswith("consistent") and "FIRE, fixed floor" in text and "N = 1000" in text
    narrow = {(mu, 1000): {g: lfl.Reading(G, 0.5, 0.01, 16), f: lfl.Reading(F, 0.51, 0.01, 16)}}
    assert "differs" in paper_points._with_systematic(row, mu, n, narrow)  # +2%: beyond it
    assert "no systematic measured" in paper_points._with_systematic(row, mu, n, None)


# ------------------------------------------------ like for like: roots, controls, readings
def grow_campaign(root: Path, grids: list[dict], measures=None) -> None:
    """A campaign of ``grids`` (the paper points' pinned protocol, snapshots every 40)
    grown with the lattice fakes, PER_GRAIN seconds per grain, aggregated with ``measures``
    (default: the designed measures, whose layout-free dip is pile_measures' own)."""

    from taichipile import ensemble as ens
    from taichipile.ensemble import Campaign
    from taichipile.ensemble.index import Index
    from taichipile.figures.scales import PAPER_PROTOCOL
    from taichipile.params import PROTOCOLS

    base = {"snapshot_every": 40, **PROTOCOLS[PAPER_PROTOCOL]}
    camp = Campaign.from_dict({"name": f"test-{root.name}", "base": base, "grid": grids})
    idx = Index.open(root, camp)
    _grow_tasks(camp, root)
    idx.refresh()
    idx.save()
    ens.aggregate(root, measures=measures or ff.designed_measures, measures_id="figures-test")


DIP1 = SMALL[0]  # dip mu=1 N=80
FIXED = {"mu": [1.0], "n": [80], "floor": ["fixed"], "seeds": 3, "seed_start": 500}
LARGE = {"mu": [1.0], "n": [80], "size_order": ["alternate-large"], "seeds": 3, "seed_start": 600}


def test_a_control_of_the_same_mu_and_n_is_never_taken_for_the_default_point(tmp_path):
    """A like-for-like root holds the point's controls (fixed floor, large first) at the
    same mu and N: alone they leave the point without piles; beside the default reading
    the point is the default's piles only, in its value and its cost."""
    only = tmp_path / "controls"
    grow_campaign(only, [FIXED, LARGE])
    text = ps.write_report(only, tmp_path / "a", (DIP1,), aggregate=False).read_text()
    assert table_row(text, DIP1.name).endswith("| no piles yet |")
    assert cost.point_costs(only, (DIP1,))[DIP1.name].piles == 0
    both = tmp_path / "both"
    grow_campaign(both, [FIXED, {"mu": [1.0], "n": [80], "seeds": 2, "seed_start": 700}, LARGE])
    data, _ = report._load(both)
    st = paper_points.statuses(data, (DIP1,))[DIP1.name]
    own = recorded_dips(both, DIP1)
    assert st.piles == len(own) == 2 and math.isclose(st.value, np.mean(own), rel_tol=1e-12)
    assert st.summary_point.summary.params.model.floor == "gripping"
    assert cost.point_costs(both, (DIP1,))[DIP1.name].piles == 2


def test_two_roots_give_the_union_of_their_points_each_named(tmp_path):
    """The dip points in one root, the tan(phi) points in another (snapshots every 40 and
    every 20): the report has every point, each from the root that holds it, with that
    root's cost."""
    dips, tans = tmp_path / "dips", tmp_path / "tans"
    grow_small(dips, {p.name: (3 if p.statistic == "dip" else 0) for p in SMALL})
    grow_campaign(tans, [{**p.grid, "seeds": 3, "seed_start": 60_000} for p in SMALL[3:]])
    out = tmp_path / "out"
    text = ps.write_report([dips, tans], out, SMALL, aggregate=False).read_text()
    points = text.split("## Cost")[0]
    for p in SMALL:
        cells = table_row(points, p.name).split(" | ")
        want = dips if p.statistic == "dip" else tans
        assert cells[2] == "3" and cells[3] == f"`{report.campaign_text(want)}`", p.name
    c = cost.point_costs(tans, SMALL)["tan mu=0.05 N=60"]
    row = table_row(text.split("## Cost")[1], "tan mu=0.05 N=60").split(" | ")
    assert row[1:4] == ["3", "180", f"{c.core_hours:.3g}"]
    assert "Eq. (pade) fitted at N = 60" in text  # the fit over the second root's points
    # the CLI takes the roots as --campaign, repeated
    from taichipile.cli.figures import main

    rc = main(["--scale", "paper", "--no-grow", "--campaign", str(dips), "--campaign",
               str(tans), "--out", str(tmp_path / "cli"), "--quiet"])  # fmt: skip
    assert rc == 0
    cli_text = (tmp_path / "cli" / "report.md").read_text()
    assert table_row(cli_text, "dip mu=1 N=4000").endswith("| no piles yet |")


def test_an_old_summary_without_the_layout_free_dip_says_so_and_gives_no_verdict(tmp_path):
    def old_measures(pile):  # what pile_measures returned before dip_smooth
        m = ff.designed_measures(pile)
        del m["dip_smooth"]
        return m

    old_measures.covariant = ff.designed_measures.covariant
    root = tmp_path / "old"
    grow_campaign(root, [{**DIP1.grid, "seeds": 3, "seed_start": 800}], measures=old_measures)
    text = ps.write_report(root, tmp_path / "out", (DIP1,), aggregate=False).read_text()
    cells = table_row(text, DIP1.name).split(" | ")
    assert cells[6] == "not kept"
    assert cells[-1] == paper_points.NOT_KEPT + " |"
    assert "dip seen" not in cells[-1] and "no dip" not in cells[-1]


def test_the_dip_verdict_names_the_readings_and_carries_their_systematic(tmp_path):
    """--readings holds the fixed floor and the large-first order at the point: the
    verdict is the like-for-like one over the default reading (this report's piles) and
    those two, naming them, with the largest shift as the systematic."""
    root = tmp_path / "camp"
    grow_small(root, {p.name: (4 if p.name == DIP1.name else 0) for p in SMALL})
    controls = (("fixed", "alternate", 0.4), ("gripping", "alternate-large", 0.0))
    rows = [
        {"solver": "fire", "floor": floor, "size_order": order, "mu": 1.0, "mu_floor": "",
         "n": 80, "seed": seed, "tan_triangle": 0.5, "tan_flank": 0.5, "apex_height": 1.0,
         "dip_smooth": depth + 0.01 * seed, "seconds": 1.0}
        for floor, order, depth in controls
        for seed in range(4)
    ]  # fmt: skip
    import csv

    path = tmp_path / "piles.csv"
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    text = ps.write_report(
        root, tmp_path / "out", (DIP1,), aggregate=False, readings=path
    ).read_text()
    verdict = table_row(text, DIP1.name).split(" | ")[-1]
    own = recorded_dips(root, DIP1)
    by = {
        DEFAULT: lfl.Reading(DEFAULT_NAME, np.mean(own), np.std(own, ddof=1) / 2, 4),
        **lfl.model_points(rows, "dip_smooth")[(1.0, None, 80)],
    }
    assert verdict.startswith(dip_point_verdict(by))
    assert "FIRE, fixed floor" in verdict and "FIRE, gripping floor, large first" in verdict
    assert "systematic ± " in verdict and "no systematic" not in verdict
