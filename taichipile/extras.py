"""Optional dependencies: import one or say, in one line, which extra installs it.

A single pile needs only the core (taichi, numpy, scipy, matplotlib, h5py, rich);
ensembles need dask.distributed (``[ensemble]``), GSD exports the gsd package
(``[export]``), the explorer Bokeh (``[explore]``).

>>> require("json", "core").__name__
'json'
>>> require("no_such_module_here", "ensemble")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
taichipile.extras.MissingExtra: no_such_module_here is not installed: pip install ...
"""

from __future__ import annotations

import importlib
from types import ModuleType


class MissingExtra(ImportError):
    """An optional dependency is missing; the message says which extra installs it."""


def require(module: str, extra: str) -> ModuleType:
    """Import ``module`` or raise :class:`MissingExtra` naming the extra that brings it."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        top = module.split(".")[0]
        if e.name is not None and e.name != top and not e.name.startswith(top + "."):
            raise  # the module is there but one of its own imports failed: show that
        raise MissingExtra(
            f'{top} is not installed: pip install "taichipile[{extra}]" '
            f'(or pip install -e ".[{extra}]" in a checkout)'
        ) from None
