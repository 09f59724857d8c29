"""The paper-scale driver: each point grows in batches until its error bar reaches the
target or its pile cap, every batch extending one campaign (no engine: the growth and the
statistic are stand-ins that count)."""

import math
from types import SimpleNamespace

from taichipile.figures import paper_scale as ps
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
