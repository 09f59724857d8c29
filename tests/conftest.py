"""Shared fixtures. Taichi is started once per test session (never per test)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def ti_backend():
    """Start Taichi once (CPU) for every engine test; returns the arch that started."""
    from taichipile.engine import init

    return init(arch="cpu")
