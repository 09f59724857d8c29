"""Shared fixtures. Taichi is started once per test session (never per test); synthetic
piles (taichipile.analysis.synthetic) are built once per session."""

from __future__ import annotations

import pytest

from taichipile.analysis import synthetic as syn


@pytest.fixture(scope="session")
def ti_backend():
    """Start Taichi once (CPU) for every engine test; returns the arch that started."""
    from taichipile.engine import init

    return init(arch="cpu")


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
