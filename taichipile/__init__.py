"""taichipile: quasi-static growth and analysis of 2D frictional sandpiles.

Importing the package does not start Taichi: the engine starts it on first use.

>>> import taichipile as tp
>>> pile = tp.grow(n=50, mu=1.0, seed=0)          # doctest: +SKIP
>>> pile.save("demo.h5"); pile = tp.load("demo.h5")  # doctest: +SKIP
>>> tp.load(tp.examples.reference())                 # the shipped 300-grain pile
Pile(n=300, mu=1, floor='gripping', seed=0, complete, ... from reference_n300_mu1.h5)
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
from typing import Any

from . import examples
from .params import GrainModel, Growth, Params, Relaxation
from .pile import Contacts, FloorContacts, Pile, Snapshots, load

__version__ = "0.1.0"

__all__ = [
    "GrainModel",
    "Growth",
    "Params",
    "Relaxation",
    "Pile",
    "Contacts",
    "FloorContacts",
    "Snapshots",
    "grow",
    "load",
    "examples",
    "__version__",
]


def grow(params: Params | None = None, **kwargs: Any) -> Pile:
    """Grow one pile; any parameter by name, e.g. ``grow(n=200, mu=1.0, seed=0)``.

    See :func:`taichipile.growth.grow` for callbacks, recordings and resume. Taichi's
    start-up lines (its banner, "Starting on arch", "Graphical python shell detected")
    are left out: in a notebook they are noise above every first growth.
    """
    _start_taichi_quietly(kwargs.get("arch", "cpu"))
    from .growth import grow as _grow

    return _grow(params, **kwargs)


def _start_taichi_quietly(arch: str) -> None:
    """Start Taichi (once) without its start-up lines; anything else it says still shows.

    ``TI_ENABLE_PYBUF=0`` (read when taichi is imported) keeps it from wrapping a
    notebook's stdout and saying so ("Graphical python shell detected"): the engine's
    kernels print nothing. It and ``ENABLE_TAICHI_HEADER_PRINT`` are set only where unset
    (``TI_LOG_LEVEL`` would make ti.init warn that its own log level overrides it)."""
    os.environ.setdefault("TI_ENABLE_PYBUF", "0")
    os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")
    from .engine import backend

    if backend.started():
        return
    said = io.StringIO()
    try:
        with contextlib.redirect_stderr(said):
            backend.init(arch=arch)  # a bad arch raises here as the growth would
    finally:
        rest = [s for s in said.getvalue().splitlines(True) if not s.startswith("[Taichi] ")]
        sys.stderr.write("".join(rest))
