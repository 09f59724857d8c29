"""N of the paper's stress ensembles from heights (analysis.pileheight) and their campaign
(figures.quantities.stress_ensembles, the scale 'stress'): analytic piles, the
inversion's error, the campaign's seeds, protocol and cost. Fast: nothing grows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taichipile import paper
from taichipile.analysis import pileheight as ph
from taichipile.figures import cost, scales
from taichipile.figures.quantities import stress_ensembles as se
from taichipile.params import PROTOCOLS


def test_triangle_pile_gives_back_its_n():
    """A triangle of N grains of area a at slope t is sqrt(N a t) tall, and back."""
    a = ph.area_per_grain(1.0, 1.4, 0.8)
    assert a == pytest.approx(math.pi * 1.48 / 0.8)
    for n, t in ((460, 0.4), (590, 0.2), (4000, 0.02)):
        h = ph.triangle_height(n, t, a)
        assert h**2 / t == pytest.approx(n * a)  # the triangle's area, H * H / tan
        assert ph.triangle_n(h, t, a) == pytest.approx(n)


def test_power_law_of_synthetic_triangle_piles_inverts_to_their_n():
    """Mean heights of triangle piles (H ~ N^(1/2)) with noise over piles: the law's b is
    1/2 within its error and the N of a given height comes back within its range."""
    rng = np.random.default_rng(7)
    a, t = 5.4, 0.45
    sizes = np.array([120, 240, 500, 1000])
    piles = 64
    h = np.array(
        [ph.triangle_height(n, t, a) * (1 + 0.02 * rng.standard_normal(piles)) for n in sizes]
    )
    law = ph.fit_height_law(sizes, h.mean(1), h.std(1, ddof=1) / math.sqrt(piles))
    assert abs(law.b - 0.5) < 4 * law.b_err
    assert not law.quality.rejected
    est = law.n_for(ph.triangle_height(700, t, a))
    assert est.lo < est.n < est.hi
    assert abs(math.log(est.n / 700)) < 4 * est.ln_err
    # a height known to 1 % adds 1 % / b = 2 % to ln N, in quadrature
    wide = law.n_for(est.height, 0.01 * est.height)
    assert wide.ln_err == pytest.approx(math.hypot(est.ln_err, 0.01 / law.b), rel=1e-9)


def test_inversion_error_matches_sampling_the_fit():
    """The first-order error of ln N against the spread of N over draws of the fit's
    parameters from its covariance."""
    law = ph.fit_height_law([100, 300, 900], [10.0, 17.0, 30.0], [0.3, 0.4, 0.6])
    target = 22.0
    est = law.n_for(target)
    rng = np.random.default_rng(1)
    lnc, b = rng.multivariate_normal([law.ln_c, law.b], law.cov, 20000).T
    ln_n = (math.log(target) - lnc) / b
    assert np.std(ln_n) == pytest.approx(est.ln_err, rel=0.05)
    assert law.height(est.n) == pytest.approx(target)


def test_law_with_a_kink_is_rejected():
    """Heights that follow two exponents fail the chi^2 test (never rescued)."""
    n = np.array([100, 200, 400, 800, 1600])
    h = np.where(n < 400, 5.0, 5.0 * (n / 400) ** 0.5)
    assert ph.fit_height_law(n, h, 0.01 * h).quality.rejected


def test_sized_slope_triangle_reduces_to_the_fixed_slope():
    """tan = tan_ref (N / n_ref)^-x: with x = 0 it is the plain triangle; with x > 0 the
    N it gives has the slope carried to that N."""
    a, t = 5.4, 0.3
    assert ph.triangle_n_sized_slope(20.0, a, t, 3000, 0.0) == pytest.approx(
        ph.triangle_n(20.0, t, a)
    )
    n = ph.triangle_n_sized_slope(20.0, a, t, 3000, 0.12)
    assert ph.triangle_n(20.0, t * (n / 3000) ** -0.12, a) == pytest.approx(n)


def test_deepest_row_to_height_follows_the_floor_anchored_grid():
    """Rows are [2.4 k, 2.4 (k + 1)) from the floor: the floor row's centre is 1.2 up."""
    h = 40.0
    centres = 2.4 * (np.arange(3) + 0.5)
    for k, c in enumerate(centres):
        assert ph.height_from_row(h - c, rows_below=k) == pytest.approx(h)
    # the paper's captions step by whole plaquettes (2.4 at mu = 0.01, 4.8 above)
    for mu, zs in paper.STRESS_ROW_Z.items():
        assert zs[0] == paper.STRESS_DEEPEST_Z[mu].value
        steps = np.diff(zs) / 2.4
        assert np.allclose(steps, np.round(steps), atol=1e-6)


def _heights(mu: float, t: float, a: float = 5.4) -> se.Heights:
    n = np.array([120, 240, 500, 1000])
    h = np.array([ph.triangle_height(k, t, a) for k in n])
    return se.Heights(mu, n, h, 0.01 * h, np.full(4, 16), np.full(4, a))


def test_infer_on_triangle_piles_gives_the_paper_heights_back():
    """Synthetic triangle piles at each mu: the inferred N is the triangle's N of
    z + 1.2, and the floor row left out (z + 3.6) asks for a larger pile."""
    slopes = {0.01: 0.02, 0.1: 0.22, 1.0: 0.46}
    heights = {mu: _heights(mu, t) for mu, t in slopes.items()}
    inferred = se.infer(heights)
    for mu, inf in inferred.items():
        h = paper.STRESS_DEEPEST_Z[mu].value + 1.2
        assert inf.nominal.n == pytest.approx(ph.triangle_n(h, slopes[mu], 5.4), rel=1e-6)
        assert inf.floor_row_left_out.n > inf.nominal.n
        assert inf.law.b == pytest.approx(0.5)
    assert len(se.table(inferred)) == 2 + len(inferred)


def test_rejected_law_falls_back_to_the_bracketing_sizes():
    """A law rejected over all sizes is replaced by the two sizes around the target."""
    n = np.array([120, 240, 500, 1000])
    h = np.array([6.0, 6.5, 8.0, 11.0])
    q = se.Heights(0.01, n, h, 0.01 * h, np.full(4, 16), np.full(4, 6.0))
    assert se.bracket(q, 9.48).tolist() == [2, 3]
    with pytest.raises(ValueError, match="brackets"):
        se.bracket(q, 20.0)


def test_campaign_has_the_paper_counts_protocol_and_own_seeds():
    d = scales.stress_campaign_dict()
    assert {g["mu"][0]: g["seeds"] for g in d["grid"]} == paper.STRESS_ENSEMBLES
    assert {g["mu"][0]: g["n"][0] for g in d["grid"]} == scales.STRESS_N
    for k, v in PROTOCOLS[scales.STRESS_PROTOCOL].items():
        assert d["base"][k] == v
    tasks = list(scales.campaign("stress").tasks())
    assert len(tasks) == sum(paper.STRESS_ENSEMBLES.values())
    assert all(t.params.growth.snapshot_every >= 100 for t in tasks)
    mine = {t.params.growth.seed for t in tasks}
    assert len(mine) == len(tasks)  # every pile its own seed
    for other in scales.scale_names():
        if other != "stress":
            theirs = {t.params.growth.seed for t in scales.campaign(other).tasks()}
            assert not mine & theirs, other


def test_cost_counts_pile_grains_and_scales_the_measured_speed():
    c = se.campaign_cost()
    assert c.piles == 718 + 1123 + 555
    assert c.pile_grains == sum(paper.STRESS_ENSEMBLES[mu] * n for mu, n in scales.STRESS_N.items())
    # the speed law goes through both measured points
    for n, t in cost.PILE_SECONDS.items():
        assert cost.pile_seconds(n) == pytest.approx(t)
    direct = sum(
        paper.STRESS_ENSEMBLES[mu] * cost.pile_seconds(n) for mu, n in scales.STRESS_N.items()
    )
    assert c.core_hours == pytest.approx(direct / 3600)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: ph.area_per_grain(packing=1.5), "packing"),
        (lambda: ph.triangle_n(-1.0, 0.3, 5.0), "height"),
        (lambda: ph.height_from_row(8.0, rows_below=-1), "rows_below"),
        (lambda: ph.fit_height_law([100, 100], [5.0, 5.0], [0.1, 0.1]), "two distinct"),
        (lambda: scales.stress_campaign_dict({0.1: 500}), "n_by_mu"),
    ],
)
def test_bad_input_names_the_parameter(call, match):
    with pytest.raises(ValueError, match=match):
        call()


A_TEST, TAN_TEST = 5.4, {0.01: 0.02, 0.1: 0.22, 1.0: 0.46}


def _designed_heights(pile):
    """A triangle pile's height with 2 % noise per pile (seeded), and its slope."""
    p = pile.params
    t = TAN_TEST[p.model.mu]
    noise = np.random.default_rng([p.growth.seed, p.growth.n]).normal()
    return {
        "apex_height": ph.triangle_height(p.growth.n, t, A_TEST) * (1 + 0.02 * noise),
        "tan_phi": t,
    }


def test_heights_from_summaries_pool_piles_once(tmp_path):
    """Summaries of designed triangle piles: per-(mu, N) mean and standard error of the
    piles' heights, a pile in two summaries counted once, the floor-friction points and
    other protocols left out, and the area per grain H^2 / (N tan) of the designed triangles."""
    from figures_fakes import triangle_grow

    from taichipile import ensemble as ens
    from taichipile.ensemble.campaign import Campaign
    from taichipile.ensemble.index import Index

    camp = Campaign.from_dict(
        {
            "name": "stress-heights",
            "seeds": 3,
            "base": {"snapshot_every": 40},
            "grid": [
                {"mu": [0.01, 0.1, 1.0], "n": [40, 80]},
                {"mu": [1.0], "mu_floor": [4.0], "n": [80]},
                {"mu": [0.1], "n": [40], "seat_iter": [20000]},  # another protocol
            ],
        }
    )
    Index.open(tmp_path, camp).save()
    for t in camp.tasks():
        path = tmp_path / t.recording
        path.parent.mkdir(parents=True, exist_ok=True)
        triangle_grow(t.params, recording=path)
    ens.aggregate(tmp_path, measures=_designed_heights, measures_id="stress-test")
    summary = tmp_path / "summary.h5"
    heights = se.heights_from_summaries([summary, summary])
    assert set(heights) == set(paper.STRESS_ENSEMBLES)
    for mu, h in heights.items():
        assert h.n.tolist() == [40, 80] and h.count.tolist() == [3, 3]
        for k, n in enumerate(h.n):
            seeds = [
                t.params.growth.seed
                for t in camp.tasks()
                if t.params.growth.n == n
                and t.params.model.mu == mu
                and t.params.model.mu_floor is None
                and t.params.relax.seat_iter == 0
            ]
            want = [
                ph.triangle_height(n, TAN_TEST[mu], A_TEST)
                * (1 + 0.02 * np.random.default_rng([s, n]).normal())
                for s in seeds
            ]
            assert h.height[k] == pytest.approx(np.mean(want))
            assert h.err[k] == pytest.approx(np.std(want, ddof=1) / math.sqrt(3))
            assert h.area[k] == pytest.approx(np.mean(np.square(want)) / (n * TAN_TEST[mu]))


def test_show_campaign_prints_the_stress_campaign(tmp_path, capsys):
    """``taichipile figures --scale stress --show-campaign`` reads back as the campaign."""
    from taichipile.cli.figures import main
    from taichipile.ensemble.campaign import Campaign

    assert main(["--scale", "stress", "--show-campaign"]) == 0
    f = tmp_path / "stress.toml"
    f.write_text(capsys.readouterr().out)
    back = [t.name for t in Campaign.from_toml(f).tasks()]
    assert back == [t.name for t in scales.campaign("stress").tasks()]


def test_the_papers_rows_are_drawn_where_the_pile_is_the_papers_height():
    from types import SimpleNamespace

    from taichipile.figures import extract as ex

    side = 2.4
    y = side * (np.arange(16) + 0.5)  # row centres above the floor

    def field(h):
        return SimpleNamespace(grid=SimpleNamespace(side=side), z=h - y, apex_height=h)

    want = np.array(paper.STRESS_ROW_Z[1.0])
    rows = ex.paper_rows(field(want[0] + side / 2), 1.0)
    assert rows is not None and len(rows) == len(want)
    assert np.max(np.abs(rows - want)) <= side / 2 + 1e-9
    assert rows[0] == pytest.approx(want[0])  # the deepest is the floor row
    assert ex.paper_rows(field(want[0] + 6 * side), 1.0) is None  # a taller pile
    assert ex.paper_rows(field(want[0] + side / 2), 0.35) is None  # no rows at this mu


def test_the_stress_ensembles_are_found_by_their_seeds_and_checked_for_height():
    from types import SimpleNamespace

    from taichipile.figures.quantities import stress_ensembles as se

    class Summary:
        def __init__(self, seeds, h):
            self.seeds, self.h, self.n_piles = np.asarray(seeds), h, len(seeds)

        def per_pile(self, name):
            return self.seeds

        def mean(self, name):
            return self.h

        def sem(self, name):
            return 0.01

    def data(seeds, h):
        n = scales.STRESS_N[1.0]
        pt = SimpleNamespace(summary=Summary(seeds, h), n=n, n_piles=len(seeds))
        return SimpleNamespace(standard={(1.0, n): pt})

    start = scales.stress_seed_start(scales.STRESS_N[1.0])
    h_paper = paper.STRESS_DEEPEST_Z[1.0].value + ph.SIDE / 2
    count, height = se.rows(data(range(start, start + 10), h_paper + 0.05))
    assert count.verdict == f"**short**: 10 of {paper.STRESS_ENSEMBLES[1.0]}"
    assert height.verdict.startswith("consistent")
    (_, tall) = se.rows(data(range(start, start + 10), h_paper + 3.0))
    assert tall.verdict.startswith("**differs**")
    assert "10 of 555" in se.caveat(data(range(start, start + 10), h_paper))[0]
    # the laptop's mu = 1 point at this N (other seeds) is not the paper's ensemble
    assert se.rows(data(range(430_000, 430_016), h_paper)) == []
    assert se.caveat(data(range(430_000, 430_016), h_paper)) == []
