"""The Taichi engine: the only package of taichipile that imports Taichi.

Importing it does not start (or even import) Taichi; the first :class:`Engine` does,
through :func:`init` with the default CPU backend unless :func:`init` was called first.

>>> from taichipile.engine import Engine            # doctest: +SKIP
>>> from taichipile.params import GrainModel, Relaxation
>>> eng = Engine(GrainModel(), Relaxation(), capacity=256)  # doctest: +SKIP
>>> eng.add_grain(0.0, 1.0, 1.0, 1.0)                # doctest: +SKIP
>>> eng.relax().converged                             # doctest: +SKIP
True
"""

from __future__ import annotations

from .backend import BackendError, active_arch, init
from .types import STOP_REASONS, CGStats, EngineState, RelaxReport

__all__ = [
    "BackendError",
    "CGStats",
    "Engine",
    "EngineError",
    "EngineState",
    "RelaxReport",
    "STOP_REASONS",
    "active_arch",
    "init",
]


def __getattr__(name):
    if name in ("Engine", "EngineError"):
        from . import core

        return getattr(core, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
