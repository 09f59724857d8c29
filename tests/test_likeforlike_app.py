"""apps/likeforlike.py end to end on recordings written here: collect gives one row per
pile equal to analysis.likeforlike.pile_row, is idempotent, and the report prints each
point against the paper's law carried to its N."""

from __future__ import annotations

import csv
import dataclasses
import shutil
from pathlib import Path

import pytest
from app_loader import load_app

from taichipile import paper
from taichipile.analysis import likeforlike as lfl
from taichipile.analysis import synthetic as syn
from taichipile.params import Params

APP = Path(__file__).parent.parent / "apps" / "likeforlike.py"


def _app():
    return load_app("likeforlike")


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    root = tmp_path_factory.mktemp("camp")
    (root / "piles").mkdir()
    piles = []
    for s, floor in [(0, "gripping"), (1, "gripping"), (2, "fixed"), (3, "fixed")]:
        p = syn.balanced_pile(rows=10, jitter=0.005, seed=s)
        p = dataclasses.replace(p, params=Params.from_kwargs(n=p.n, seed=s, mu=0.5, floor=floor))
        p.save(root / "piles" / f"p{s}.h5")
        piles.append(p)
    return root, piles


def test_collect_writes_each_piles_row_once(campaign, tmp_path):
    root, piles = campaign
    app = _app()
    out = tmp_path / "piles.csv"
    assert app.collect([root], out) == 0
    assert app.collect([root], out) == 0  # again: nothing added, nothing doubled
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == len(piles)
    by_seed = {int(r["seed"]): r for r in rows}
    for p in piles:
        want = lfl.pile_row(p)
        got = by_seed[p.params.growth.seed]
        assert got["floor"] == want["floor"]
        assert float(got["tan_triangle"]) == pytest.approx(want["tan_triangle"], rel=1e-12)
    assert out.with_suffix(".npz").exists()


def test_the_report_compares_with_the_law_at_the_piles_n(campaign, tmp_path):
    root, piles = campaign
    app = _app()
    out = tmp_path / "piles.csv"
    app.collect([root], out)
    assert app.report(out, None, tmp_path / "rep", ["campaigns/x"]) == 0
    text = (tmp_path / "rep" / "report.md").read_text()
    n = piles[0].n
    law = app._fmt(paper.tan_phi(0.5, n), paper.tan_phi_precision(0.5, n))
    assert f"| 0.5 | {n} | {law} |" in text
    assert "FIRE, fixed floor" in text and "FIRE, gripping floor" in text
    assert (tmp_path / "rep" / "tanphi_readings.png").stat().st_size > 10_000


def test_the_committed_report_rebuilds_from_its_committed_rows(tmp_path):
    app = _app()
    folder = APP.parent.parent / "docs" / "figures" / "likeforlike"
    committed = (folder / "report.md").read_text().splitlines()
    sources = [s.strip("`") for s in committed[2].split(" from ", 1)[1].split(" (")[0].split(", ")]
    shutil.copy(folder / "piles.csv", tmp_path / "piles.csv")
    shutil.copy(folder / "piles.npz", tmp_path / "piles.npz")
    plans = sorted(folder.glob("campaign_dip_*.toml"))  # the README's --plan
    app.report(tmp_path / "piles.csv", folder / "quoted.csv", tmp_path / "rep", sources, plans)
    rebuilt = (tmp_path / "rep" / "report.md").read_text().splitlines()
    # every line but the date of the generation line
    assert rebuilt[3:] == committed[3:]
    assert rebuilt[2].split(" by ", 1)[1] == committed[2].split(" by ", 1)[1]


def test_a_plan_grown_in_parts_counts_each_task_once(tmp_path):
    # a campaign that grows a subset of another's tasks first (same directory) must not
    # add its piles to the plan a second time
    full = tmp_path / "full.toml"
    full.write_text('name = "d"\nseed_start = 5\n[[grid]]\nmu = [0.1, 1.0]\nn = [40]\nseeds = 4\n')
    first = tmp_path / "first.toml"
    first.write_text('name = "d"\nseed_start = 5\n[[grid]]\nmu = [0.1]\nn = [40]\nseeds = 2\n')
    app = _app()
    both = app._plan([full, first])
    assert both == app._plan([full])
    assert sorted(both.values()) == [4, 4]
