"""The robustness study (issue 10, section 3): Welch's test from moments against scipy on
the raw samples, and the conclusions table on ensembles of designed moments."""

import json
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import stats

from taichipile import paper
from taichipile.analysis.robustness import welch
from taichipile.figures.extract import Point, Unavailable
from taichipile.figures.quantities import robustness as rb
from taichipile.params import Params

# what extract's Point.rest holds: every parameter but mu, N, mu_f, the seed
REST = {
    k: v
    for k, v in Params().flat().items()
    if k not in ("mu", "n", "mu_floor", "seed", "checkpoint_every")
}


@pytest.mark.parametrize("seed", range(4))
def test_welch_from_moments_is_scipys_test_on_the_samples(seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(0.5, 0.04, 12 + seed)
    b = rng.normal(0.47, 0.09, 20)
    d = welch(a.mean(), stats.sem(a), a.size, b.mean(), stats.sem(b), b.size)
    ref = stats.ttest_ind(a, b, equal_var=False)
    assert d.t == pytest.approx(ref.statistic, rel=1e-12)
    assert d.p == pytest.approx(ref.pvalue, rel=1e-9)
    assert d.differs == (ref.pvalue < 0.05)


def test_welch_is_undefined_for_a_single_pile():
    d = welch(1.0, 0.1, 1, 0.0, 0.1, 16)
    assert np.isnan(d.p) and not d.differs


class FakeSummary:
    """The moments a summary point gives (mean, sem, count) and a flat folded profile."""

    def __init__(self, moments, n_piles=16):
        self.moments, self.n_piles, self.name = moments, n_piles, "fake"

    def mean(self, name):
        return self.moments[name][0]

    def sem(self, name):
        return self.moments[name][1]

    def count(self, name):
        return self.n_piles

    def base_pressure(self, folded=True, method="footprint"):
        return {"p": np.ones(8)}


def point(mu, n, tan, dip, floor_share=0.1, **rest):
    moments = {
        "tan_phi": (tan, 0.01 * tan),
        "dip_window": (dip, 0.05),
        "floor_grains": (floor_share * n, 1.0),
        "x_max": (50.0, 0.5),
    }
    r = json.dumps({**REST, **rest}, sort_keys=True)
    return Point(FakeSummary(moments), mu, n, 2 * mu, False, r)


def data(points_):
    std = [p for p in points_ if json.loads(p.rest) == REST]
    other = [p for p in points_ if json.loads(p.rest) != REST]
    return SimpleNamespace(standard={(p.mu, p.n): p for p in std}, other=other, cache={})


def law(mu, n=500):
    return paper.tan_phi(mu, n)


def campaign():
    """Default floor: the paper's law, a dip at mu = 1 only. 'fixed': piles too steep at
    small mu. 'rolling': no pile at mu = 0.01, no dip at mu = 1."""
    pts = []
    for mu in (0.01, 0.1, 1.0):
        pts.append(point(mu, 500, law(mu), 0.4 if mu == 1 else 0.0))
        pts.append(point(mu, 500, 10 * law(0.01) + law(mu), 0.4 if mu == 1 else 0.0, floor="fixed"))
    pts.append(point(0.01, 500, 0.001, 0.0, floor_share=0.95, floor="rolling"))
    pts.append(point(1.0, 500, law(1.0), 0.0, floor="rolling"))
    return data(pts)


def test_the_floor_study_is_found_with_the_default_first():
    s = rb.study(campaign(), "floor")
    assert s.n == 500 and list(s.variants) == ["gripping", "fixed", "rolling"]
    assert sorted(s.variants["rolling"]) == [0.01, 1.0]
    with pytest.raises(Unavailable):
        rb.study(campaign(), "solver")


def test_conclusions_follow_the_designed_moments():
    t = rb.table(rb.study(campaign(), "floor"))
    verdicts = {c: {v: r[0] for v, r in by.items()} for c, by in t.items()}
    forms, rises, small, large, dip, nodip = verdicts.values()
    assert forms == {"gripping": "holds", "fixed": "holds", "rolling": "fails"}
    assert rises["gripping"] == "holds" and rises["rolling"] == "n/a"  # one mu forms a pile
    assert small == {"gripping": "holds", "fixed": "fails", "rolling": "n/a"}
    assert dip == {"gripping": "holds", "fixed": "holds", "rolling": "fails"}
    assert nodip["gripping"] == "holds" and nodip["rolling"] == "n/a"


def test_the_caveat_names_what_fails_off_the_default():
    d = campaign()
    fragile = {(s.what, c): bad for s, c, bad in rb.fragile(d)}
    assert fragile[("floor", "a pile forms at every mu")] == ["rolling"]
    assert fragile[("floor", "a base-pressure dip at the largest mu")] == ["rolling"]
    assert not any("rises" in c for _, c in fragile)
    text = rb.caveat(d)[0]
    assert "rolling" in text and "fixed" in text


def test_rows_compare_each_variant_with_the_default_at_the_same_mu():
    rows = rb.rows(campaign())
    by = {r.label: r for r in rows}
    same = by["robustness: tan phi with floor = rolling (mu = 1, N = 500)"]
    steep = by["robustness: tan phi with floor = fixed (mu = 0.01, N = 500)"]
    assert same.verdict.startswith("same") and steep.verdict.startswith("**differs**")
    assert not any("mu = 0.1," in label and "rolling" in label for label in by)


def test_piles_the_measures_skipped_fail_the_pile_forms_conclusion(tmp_path):
    from taichipile.ensemble import Campaign
    from taichipile.ensemble.index import Index

    camp = Campaign.from_dict(
        {"name": "r", "seeds": 3, "grid": [{"mu": [0.01], "n": [500], "floor": ["rolling"]}]}
    )
    Index.open(tmp_path, camp).save()
    # the summary keeps no point of these piles, only why each was skipped
    why = "x.h5: MeasureError: too small for a triangle fit: 0 surface points off the floor"
    d = campaign()
    d.root, d.summary = tmp_path, SimpleNamespace(skipped={t.name: why for t in camp.tasks()})
    s = rb.study(d, "floor")
    assert s.unmeasured == {
        "rolling": {0.01: (3, "too small for a triangle fit: 0 surface points off the floor")}
    }
    forms = rb.table(s)["a pile forms at every mu"]["rolling"]
    assert forms[0] == "fails" and "3 piles not measurable" in forms[1]


def test_the_default_is_judged_at_the_other_variants_mu_only():
    d = campaign()
    d.standard[(0.35, 500)] = point(0.35, 500, 0.5, 0.0, floor_share=0.9)  # default only
    s = rb.study(d, "floor")
    assert sorted(s.variants["gripping"]) == [0.01, 0.1, 1.0]
    assert rb.table(s)["a pile forms at every mu"]["gripping"][0] == "holds"


def test_the_solver_reading_names_the_cg_protocol_and_its_preconditioner():
    from taichipile.figures.quantities.robustness import _split_rest

    def reading(**cg):
        rest, value = _split_rest({"n": 200, "solver": "cg", **cg}, "solver")
        assert "cg_precondition" not in rest  # part of the solver's reading, not the rest
        return value

    assert reading() == reading(cg_precondition="none") == "cg"
    assert reading(cg_slip_restart="never") == "cg-continued"
    assert reading(cg_precondition="jacobi") == "cg-jacobi"
    assert reading(cg_slip_restart="never", cg_precondition="jacobi") == "cg-continued-jacobi"


def test_the_discussion_counts_its_comparisons_and_their_chance_disagreements():
    # a table of K tests says how many would reach 2 sigma by chance (issue 22)
    d = campaign()
    for s, text in zip(rb.studies(d), rb.discussion(d)):
        k = len(rb.study_rows(s))
        assert k > 0
        assert f"make {k} comparisons" in text
        expected = k * 2 * stats.norm.sf(2.0)
        assert f"about {expected:.1f} of them" in text
