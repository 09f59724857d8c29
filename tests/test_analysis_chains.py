"""Chain threshold on hand-built networks: the bottleneck of the best floor-to-top path."""

import numpy as np
import pytest

from taichipile import analysis as an
from taichipile.analysis import synthetic as syn


def network(contact_forces, floor_forces, extra=()):
    """Grains A(0) B(1) on the floor, C(2) above A, D(3) above B, E(4) on top.

    contact_forces: magnitudes of A-C, C-E, B-D, D-E, C-D; floor_forces: A, B. The
    geometry is schematic (only the graph and the magnitudes matter here)."""
    x = np.array([[0.0, 1.0], [5.0, 1.0], [0.0, 3.0], [5.0, 3.0], [2.5, 5.0]] + list(extra))
    pairs = [(0, 2), (2, 4), (1, 3), (3, 4), (2, 3)]
    n = len(x)
    f = np.column_stack([np.zeros(5), -np.asarray(contact_forces, float)])
    contacts = syn._contacts(x, np.ones(n), pairs, f)
    ff = np.column_stack([np.zeros(2), floor_forces])
    floor = syn._floor(x, np.ones(n), [0, 1], ff)
    # g = 1 in these units needs a stiff K_N: params refuses a grain pressed a radius deep
    return syn.make_pile(x, 1.0, 1.0, contacts, floor, n=n, g=1.0, k_n=100.0)


def test_threshold_is_the_best_bottleneck():
    # path A: floor 4, A-C 5, C-E 3 -> 3; path B: floor 10, B-D 6, D-E 1 -> 1;
    # via the cross link: floor 10, B-D 6, D-C 2, C-E 3 -> 2
    pile = network([5, 3, 6, 1, 2], [4, 10])
    ct = an.chain_threshold(pile, top_depth=0.5)
    assert ct.value == pytest.approx(3.0) and ct.value_mg == pytest.approx(3.0)
    assert ct.top.tolist() == [False, False, False, False, True]
    assert ct.strong.tolist() == [True, True, True, False, False]
    assert ct.strong_floor.tolist() == [True, True]
    assert an.spans(pile, 3.0, ct.top) and not an.spans(pile, 3.0 + 1e-9, ct.top)


def test_a_weak_floor_contact_limits_the_chain():
    pile = network([5, 3, 6, 1, 2], [2.5, 10])  # path A now bottlenecked by its floor
    assert an.chain_threshold(pile, top_depth=0.5).value == pytest.approx(2.5)


def _split(branch_forces, trunk=4.0, background=0.5):
    """A chain T -> M that splits at M into M -> L and M -> R, in a weak background of
    grains W beside M (contacts M-W at the same heights carry ``background``)."""
    x = np.array(
        [[0, 7.0], [0, 5.0], [-1.2, 3.4], [1.2, 3.4], [-1.2, 1.0], [1.2, 1.0]]
        + [[-2.4, 5.0], [2.4, 5.0], [-2.4, 3.4], [2.4, 3.4]]
    )
    pairs = [(0, 1), (1, 2), (1, 3), (2, 4), (3, 5), (1, 6), (1, 7), (2, 8), (3, 9)]
    mags = [trunk, *branch_forces, *branch_forces, *[background] * 4]
    f = np.column_stack([np.zeros(len(pairs)), -np.asarray(mags, float)])
    n = len(x)
    contacts = syn._contacts(x, np.ones(n), pairs, f)
    floor = syn._floor(x, np.ones(n), [4, 5], np.array([[0, 2.0], [0, 2.0]]))
    return syn.make_pile(x, 1.0, 1.0, contacts, floor, n=n, g=1.0, k_n=100.0)


def test_a_bifurcation_is_a_chain_splitting():
    split = _split((2.0, 2.0))
    assert an.bifurcations(split).tolist() == [False, True] + [False] * 8  # M only
    # one branch as weak as the background: the chain bends, it does not split
    assert not an.bifurcations(_split((2.0, 0.5))).any()
    # the chain contacts are those above their band's mean (trunk and branches)
    assert an.chain_contacts(split)[:5].all() and not an.chain_contacts(split)[5:].any()


def test_bifurcations_are_rare_on_a_grown_pile():
    """Most grains of a grown pile have three contacts in the spanning network; few of
    them are chain splits (on a perfect lattice, by contrast, every grain splits its load
    in two: a lattice transmits along two directions, not in chains)."""
    from pathlib import Path

    import taichipile as tp

    pile = tp.load(Path(__file__).resolve().parents[1] / "recordings" / "reference_n300_mu1.h5")
    ct = an.chain_threshold(pile)
    degree = np.bincount(np.r_[pile.contacts.i[ct.strong], pile.contacts.j[ct.strong]])
    assert ct.n_bifurcations == an.bifurcations(pile).sum()
    assert 0 < ct.n_bifurcations < 0.5 * np.sum(degree >= 3)
    assert ct.density == pytest.approx(ct.n_bifurcations / ct.area)
    assert ct.xi_b == pytest.approx(1 / (ct.density * 1.0))


def test_a_network_that_does_not_span_is_an_error():
    pile = network([5, 0, 6, 0, 0], [4, 10])  # nothing loaded reaches E
    with pytest.raises(ValueError, match="does not span"):
        an.chain_threshold(pile, top_depth=0.5)


def test_threshold_is_maximal_on_a_balanced_pile(ensemble):
    pile = ensemble[0]
    ct = an.chain_threshold(pile)
    forces = np.unique(np.r_[ct.forces, np.linalg.norm(pile.floor.force, axis=1)])
    above = forces[forces > ct.value]
    assert an.spans(pile, ct.value) and not an.spans(pile, above[0])
    assert 0 < ct.n_strong < len(pile.contacts)
