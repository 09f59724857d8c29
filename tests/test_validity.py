"""States the linear contact law cannot represent are refused, from the parameters, from a
relaxed state, and before allocating more memory than the machine has."""

import numpy as np
import pytest

import taichipile as tp
from taichipile.validity import (
    MAX_OVERLAP,
    ModelValidityError,
    check_memory,
    check_overlaps,
    engine_bytes,
)

R = np.array([1.0, 1.4, 1.0])
NONE = np.array([], dtype=np.int64)


def _pairs(overlap: float):
    return np.array([0]), np.array([1]), np.array([overlap])


def test_pair_overlap_is_measured_against_the_smaller_radius():
    check_overlaps(R, *_pairs(0.99 * MAX_OVERLAP), NONE, np.array([]))
    with pytest.raises(ModelValidityError, match=r"grains 0 and 1 overlap by 1\.1 radii.*lower g"):
        check_overlaps(R, *_pairs(1.1), NONE, np.array([]))


def test_a_grain_through_the_floor_is_refused_and_the_worst_is_named():
    check_overlaps(R, NONE, NONE, np.array([]), np.array([0, 2]), np.array([0.2, 0.9]))
    with pytest.raises(ModelValidityError, match=r"grain 2 is pressed 1\.5 radii into the floor"):
        check_overlaps(R, NONE, NONE, np.array([]), np.array([0, 2]), np.array([1.2, 1.5]))


def test_memory_is_compared_with_what_is_available():
    check_memory(1000, available=engine_bytes(1000) + 1)
    with pytest.raises(ModelValidityError, match=r"^n=10000000 needs about 11\.0 GB.*lower n"):
        check_memory(10_000_000, available=4 * 10**9)


def test_growth_stops_when_the_pile_sinks_beyond_a_radius(tmp_path):
    # g x 50 passes the one-grain check (half a radius) but four grains sink the first
    # through the floor; before, every relaxation reported convergence.
    rec = tmp_path / "deep.h5"
    with pytest.raises(ModelValidityError, match=r"after grain \d+, grain \d+ is pressed"):
        tp.grow(n=40, g=0.05, seed=0, recording=rec)
    assert tp.load(rec).n < 40  # the grains up to the refusal are kept for inspection


def test_positions_alone_catch_a_grain_through_the_floor():
    from taichipile.validity import check_positions

    check_positions(np.array([0.5, 3.0]), np.array([1.0, 1.4]))  # half a radius deep
    with pytest.raises(ModelValidityError, match=r"grain 1 is pressed 1\.1 radii into the floor"):
        check_positions(np.array([0.5, -0.14]), np.array([1.0, 1.4]))


def test_a_pile_with_a_pair_beyond_a_radius_is_never_marked_complete(tmp_path, monkeypatch):
    # pair overlaps are read at checkpoints and at the end (the per-grain path reads
    # positions only): a limit below the pile's real overlaps must stop it before 'complete'
    import taichipile.validity as v

    monkeypatch.setattr(v, "MAX_OVERLAP", 0.02)  # the one-grain weight here: 0.010-0.014 r
    monkeypatch.setattr(v, "check_positions", lambda y, r: None)  # the end's check alone
    rec = tmp_path / "p.h5"
    with pytest.raises(ModelValidityError, match=r"^after grain 12, grain"):
        tp.grow(n=12, seed=0, recording=rec, checkpoint_every=50)
    from taichipile.recording import read_checkpoint

    assert not read_checkpoint(rec).complete
