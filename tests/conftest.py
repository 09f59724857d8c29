"""Shared synthetic piles (taichipile.analysis.synthetic): built once per session."""

import pytest

from taichipile.analysis import synthetic as syn


@pytest.fixture(scope="session")
def stack():
    return syn.stack3()


@pytest.fixture(scope="session")
def lattice():
    return syn.column_lattice(n_cols=8, n_rows=12, load=10.0)


@pytest.fixture(scope="session")
def ensemble():
    """Four balanced lattice triangles (155 grains each), differently jittered."""
    return [syn.balanced_pile(rows=10, jitter=0.005, seed=s) for s in range(4)]


@pytest.fixture(scope="session")
def growing():
    return syn.growing_triangle(amplitude=0.05, alpha=0.4)
