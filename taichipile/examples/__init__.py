"""Example data shipped with the package, so that the quick-start and the docs run
from any directory after ``pip install taichipile``.

>>> import taichipile as tp
>>> tp.load(tp.examples.reference()).n
300
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

#: the reference recording's file name (a copy of the checkout's recordings/ one)
REFERENCE = "reference_n300_mu1.h5"


def reference() -> Path:
    """The path of the reference recording, a complete 300-grain pile at mu = 1, seed 0,
    with its growth snapshots (read it with :func:`taichipile.load`)."""
    return Path(str(resources.files(__name__).joinpath(REFERENCE)))


__all__ = ["reference", "REFERENCE"]
