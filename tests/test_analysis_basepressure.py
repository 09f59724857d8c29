"""Base pressure: the normalisation identity, hand values, x_max, the dip and N_c."""

import numpy as np
import pytest

from taichipile import analysis as an
from taichipile.analysis import synthetic as syn
from taichipile.analysis._util import pile_cluster
from taichipile.analysis.basepressure import BasePressure

MG = 0.001


@pytest.mark.parametrize("which", ["stack", "lattice", "ensemble"])
def test_normalised_pressure_integrates_to_its_definition(which, request):
    piles = request.getfixturevalue(which)
    piles = piles if isinstance(piles, list) else [piles]
    for comp, method in [(c, m) for c in ("normal", "magnitude") for m in an.BP_METHODS]:
        bp = an.base_pressure(piles, component=comp, method=method)
        # sum_k p_k L_k / (2 x_max) = sum F / (M g): exactly 1 for the normal component
        # (L_k = the cell width for cell_sum, the footprints' length for footprint)
        integral = (bp.per_pile * bp.length).sum(axis=1) / (2 * bp.x_max)
        np.testing.assert_allclose(integral, bp.total, rtol=1e-12)
        held = [np.unique(p.floor.i[pile_cluster(p)[p.floor.i]]) for p in piles]
        assert bp.counts.sum() == sum(len(h) for h in held)
        for p, tot in zip(piles, bp.total):
            f = p.floor.force
            want = f[:, 1].sum() if comp == "normal" else np.hypot(*f.T).sum()
            assert tot == pytest.approx(want / (p.mass.sum() * p.params.model.g), rel=1e-12)
        if comp == "normal":
            np.testing.assert_allclose(bp.total, 1.0, rtol=1e-12)


def test_stack3_by_hand(stack):
    bp = an.base_pressure(stack, component="normal", method="cell_sum")
    assert bp.x.tolist() == [0.0]  # both floor grains (x = -1.2, 1.2) in the centre cell
    assert bp.x_max[0] == pytest.approx(2.21)  # 1.2 + 1.01
    norm = 3 * MG / (2 * 2.21)
    assert bp.norm[0] == pytest.approx(norm)
    assert bp.p[0] == pytest.approx(2 * 1.5 * MG / 4 / norm)
    mag = an.base_pressure(stack, method="cell_sum")
    assert mag.p[0] == pytest.approx(2 * MG * np.hypot(1 / 6, 1.5) / 4 / norm)
    # footprints: [-2.21, 0) and [0, 2.21): the two grains hold 4.42 of floor
    fp = an.base_pressure(stack, component="normal")
    assert fp.length[0].tolist() == pytest.approx([4.42])
    assert fp.p[0] == pytest.approx(2 * 1.5 * MG / 4.42 / norm) == pytest.approx(1.0)


def test_footprints_tile_the_row():
    from taichipile.analysis.basepressure import footprints

    x = np.array([2.2, -2.4, 0.0, 5.0])
    r = np.array([1.0, 1.4, 1.0, 1.4])
    w = footprints(x, r)
    # sorted -2.4, 0, 2.2, 5.0: edges -3.8, -1.2, 1.1, 3.6, 6.4
    assert w.tolist() == pytest.approx([2.5, 2.6, 2.3, 2.8])
    assert w.sum() == pytest.approx((5.0 + 1.4) - (-2.4 - 1.4))


def _row_pile(spacing, n_floor, load, seed=0):
    """A floor row x = spacing * j, j = -n..n (the first grain on the axis, like a grown
    pile), each floor grain carrying `load` (+ 1% noise), one column stacked on top."""
    rng = np.random.default_rng(seed)
    js = np.arange(-n_floor, n_floor + 1)
    fx = spacing * js.astype(float)
    f = load * (1 + 0.01 * rng.normal(size=len(fx)))
    n = len(fx) + 3
    x = np.vstack([np.column_stack([fx, np.ones_like(fx)]), [[0, 3.0], [0, 5.0], [0, 7.0]]])
    pairs = [(q, q + 1) for q in range(n - 1)]
    contacts = syn._contacts(x, np.ones(n), pairs, np.zeros((n - 1, 2)))
    floor = syn._floor(x, np.ones(n), np.arange(len(fx)), np.column_stack([0 * f, f]))
    return syn.make_pile(x, 1.0, 1.0, contacts, floor, n=n)


def test_uniform_floor_has_no_dip_with_footprints_but_a_cell_sum_one():
    # floor grains 2.2 apart from x = 0: the centre cell [-2, 2) holds 1 grain, the
    # next [2, 6) holds 2 (2.2 and 4.4): the cell sum reads a dip that is not there
    pile = _row_pile(2.2, 40, 1.0)
    fp = an.base_pressure(pile, component="normal")
    cs = an.base_pressure(pile, component="normal", method="cell_sum")
    inner = np.abs(fp.x) <= 60
    flat = fp.p[inner]
    np.testing.assert_allclose(flat, flat.mean(), rtol=0.04)
    c = len(cs.x) // 2
    assert cs.counts[0, c] == 1 and cs.counts[0, c + 1] == 2
    assert cs.p[c] < 0.6 * cs.p[c + 1]
    assert fp.dip().depth < 0.05 * flat.mean() < cs.dip().depth


def test_rolled_off_grain_is_not_the_pile(stack):
    x = np.vstack([stack.x, [[30.0, 1.0]]])
    floor = syn._floor(x, np.full(4, 1.01), [0, 1, 3], np.vstack([stack.floor.force, [0, MG]]))
    p = syn.make_pile(x, 1.01, 1.0, stack.contacts, floor, n=4)
    bp = an.base_pressure(p, component="normal")
    assert bp.excluded[0] == 1 and bp.x_max[0] == pytest.approx(2.21)
    assert bp.total[0] == pytest.approx(1.0) and bp.x.tolist() == [0.0]


def _sized_row(small_share):
    """_row_pile with alternating sizes, the axis grain small; small ones carry
    `small_share` of a large one's floor force."""
    pile = _row_pile(2.2, 40, 1.0)
    j = np.arange(-40, 41)
    small = j % 2 == 0  # the axis grain is small, as with alternating sizes
    radius = pile.radius.copy()
    radius[: len(j)] = np.where(small, 1.0, 1.4)
    f = pile.floor.force.copy()
    f[:, 1] *= np.where(small, 0.7, 1.0)
    floor = syn._floor(pile.x, radius, pile.floor.i, f)
    return pile, syn.make_pile(pile.x, radius, pile.mass, pile.contacts, floor, n=pile.n)


def test_floor_size_bias_reads_the_load_of_small_against_large_floor_grains():
    pile, biased = _sized_row(0.7)
    assert an.floor_size_bias(biased, component="normal") == pytest.approx(0.7, rel=0.02)
    assert an.floor_size_bias(pile, component="normal") != an.floor_size_bias(biased)
    with pytest.raises(ValueError, match="reach=2"):
        an.floor_size_bias(pile, reach=2)


def test_size_matched_profiles_remove_the_small_first_grain():
    # a size-blind pile (no dip) whose small floor grains carry 70%: the all-grain
    # footprint profile dips at the small axis grain, the size-matched ones do not
    _, biased = _sized_row(0.7)
    every = an.base_pressure(biased, component="normal")
    small = an.base_pressure(biased, component="normal", grains="small")
    large = an.base_pressure(biased, component="normal", grains="large")
    assert every.dip().depth > 0.1 * every.dip().peak
    c, cl = len(small.x) // 2, len(large.x) // 2
    assert small.counts[0, c] == 1 and large.counts[0, cl] == 0 and np.isnan(large.p[cl])
    inner = np.abs(small.x) <= 60
    big = np.nanmean(large.p[np.abs(large.x) <= 60])
    held = inner & np.isfinite(small.p)  # small grains every 4.4: some cells hold none
    assert held.sum() > 0.8 * inner.sum()
    np.testing.assert_allclose(small.p[held], 0.7 * big, rtol=0.05)
    assert abs(small.dip().depth) < 0.05 * small.dip().peak
    assert np.isnan(large.dip().depth)  # no large grain at the centre: no dip to read
    with pytest.raises(ValueError, match="grains='small' needs method='footprint'"):
        an.base_pressure(biased, grains="small", method="cell_sum")
    with pytest.raises(ValueError, match="grains='medium'"):
        an.base_pressure(biased, grains="medium")


def test_bad_method_names_the_parameter(stack):
    with pytest.raises(ValueError, match="method='voronoi'.*footprint"):
        an.base_pressure(stack, method="voronoi")


def test_ensemble_mean_and_error_bars(ensemble):
    bp = an.base_pressure(ensemble)
    assert bp.n_piles == 4 and len(bp.x) % 2 == 1 and bp.x[len(bp.x) // 2] == 0
    np.testing.assert_allclose(bp.x, 4.0 * np.arange(-(len(bp.x) // 2), len(bp.x) // 2 + 1))
    np.testing.assert_allclose(bp.p, bp.per_pile.mean(axis=0))
    np.testing.assert_allclose(bp.err, bp.per_pile.std(axis=0, ddof=1) / 2)
    assert np.isnan(an.base_pressure(ensemble[0]).err).all()


def _bp(per_pile, x_max=20.0):
    per_pile = np.asarray(per_pile, dtype=float)
    k = per_pile.shape[1] // 2
    n = len(per_pile)
    return BasePressure(
        x=4.0 * np.arange(-k, k + 1),
        p=per_pile.mean(0),
        err=np.zeros(per_pile.shape[1]),
        per_pile=per_pile,
        x_max=np.full(n, x_max),
        norm=np.ones(n),
        total=np.ones(n),
        excluded=np.zeros(n),
        component="normal",
        cell=4.0,
    )


def test_dip_is_paired_per_pile_at_a_window_fixed_in_advance():
    # folded profiles (centre, 4, 8, 12) of three piles; x_max = 40: window 2..10
    piles = [
        p[:0:-1] + p for p in ([1.0, 1.2, 1.0, 0.5], [1.2, 1.1, 1.2, 0.5], [0.8, 1.0, 0.8, 3.0])
    ]
    dip = _bp(piles, x_max=40.0).dip()
    per_pile = np.array([1.1 - 1.0, 1.15 - 1.2, 0.9 - 0.8])  # the x = 12 cell is outside
    assert dip.depth == pytest.approx(per_pile.mean())
    assert dip.err == pytest.approx(per_pile.std(ddof=1) / np.sqrt(3))
    assert dip.significance == pytest.approx(dip.depth / dip.err)
    assert dip.centre == pytest.approx(1.0) and dip.peak == pytest.approx(1.0 + dip.depth)
    assert dip.x_peak == pytest.approx(0.15 * 40) and not dip.seen()
    # one pile: a depth, but no error bar (one pile is one sample)
    one = _bp([[0.9, 1.3, 1.0, 1.1, 0.9]], x_max=40.0).dip()
    assert one.depth == pytest.approx((1.2 + 0.9) / 2 - 1.0) and np.isnan(one.err)
    assert not one.seen()
    _, pf, ef = _bp([[0.9, 1.3, 1.0, 1.1, 0.9]]).folded()
    assert pf.tolist() == pytest.approx([1.0, 1.2, 0.9]) and ef[1] == pytest.approx(0.1)


def test_dip_of_flat_noisy_profiles_is_unbiased():
    """Flat profiles plus independent noise have no dip: over many small ensembles the
    fixed window reads none on average, while the largest-cell statistic it replaced
    reads a positive one (the maximum of noisy cells)."""
    rng = np.random.default_rng(5)
    fixed, largest = [], []
    for _ in range(300):  # ensembles of 8 piles, cells -24..24, x_max = 40
        bp = _bp(1.0 + rng.normal(scale=0.1, size=(8, 13)), x_max=40.0)
        fixed.append(bp.dip().depth)
        xf, pf, _ = bp.folded()
        largest.append(pf[(xf > 0) & (xf <= 20)].max() - pf[0])
    fixed, largest = np.array(fixed), np.array(largest)
    se = lambda v: v.std(ddof=1) / np.sqrt(len(v))  # noqa: E731
    assert abs(fixed.mean()) < 3 * se(fixed)
    assert largest.mean() > 5 * se(largest)


def _floor_pile(profile, n, mu, seed):
    """n grains: floor grains at x = 4k carrying `profile` (+ noise), the rest stacked
    above them, all chained by zero-force contacts (one cluster)."""
    rng = np.random.default_rng(seed)
    prof = np.asarray(profile) + rng.normal(scale=0.02, size=len(profile))
    k = len(prof) // 2
    xs = [(4.0 * (q - k), 1.0) for q in range(len(prof))]
    xs += [(0.0, 3.0 + 2 * q) for q in range(n - len(prof))]
    x = np.array(xs)
    pairs = [(q, q + 1) for q in range(n - 1)]
    contacts = syn._contacts(x, np.ones(n), pairs, np.zeros((n - 1, 2)))
    floor = syn._floor(x, np.ones(n), np.arange(len(prof)), np.column_stack([0 * prof, prof]))
    return syn.make_pile(x, 1.0, 1.0, contacts, floor, n=n, mu=mu)


def test_critical_size():
    flat = [0.5, 1.0, 1.2, 1.5, 1.2, 1.0, 0.5]  # a peak under the apex: no dip
    dipped = [0.5, 1.0, 1.3, 1.0, 1.3, 1.0, 0.5]
    piles = []
    for n, prof in ((60, flat), (100, dipped), (200, dipped)):
        piles += [_floor_pile(prof, n, 1.0, seed) for seed in range(3)]
    piles += [_floor_pile(flat, n, 0.1, s) for n in (60, 100) for s in range(3)]
    (low, high) = an.critical_size(piles)
    assert low.mu == 0.1 and np.isnan(low.n_c) and low.n_below == 100  # N_c > 100
    assert high.n.tolist() == [60, 100, 200] and high.n_c == 100 and high.n_below == 60
    assert high.significance[1] > 5 and high.significance[0] < 0


def test_one_n_c_rule_for_piles_and_summaries():
    """The N_c bounds: a dip from some size on, from the smallest, at none, or one that
    comes and goes (only an unbroken run up to the largest size counts)."""
    from taichipile.analysis.basepressure import n_c_bounds

    n = np.array([100.0, 200.0, 400.0])
    assert n_c_bounds(n, [0.5, 3.0, 4.0], 2.0) == (200.0, 100.0)
    c, below = n_c_bounds(n, [3.0, 3.0, 4.0], 2.0)
    assert c == 100.0 and np.isnan(below)
    c, below = n_c_bounds(n, [0.5, 1.0, 1.5], 2.0)
    assert np.isnan(c) and below == 400.0
    assert n_c_bounds(n, [3.0, 1.0, 4.0], 2.0) == (400.0, 200.0)
