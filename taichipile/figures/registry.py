"""The report's quantities, in the order of its table: one module each under
:mod:`.quantities` (``NAME``, ``FIGURES``, ``rows(data)``, ``discussion(data)``, and
optionally ``ROW_LABELS``, the labels its rows always start with, and ``caveat(data)``,
lines the report puts at its top).

A new quantity is one new module and one line (its file name) in its scale's list,
:data:`.scales.QUANTITIES` (:data:`MODULES`: the table of every scale but ``paper``,
whose quantities have ``figures(ctx)`` and ``section(ctx)`` instead,
:mod:`.quantities.paper_points`). The report's rows and discussion follow this order;
its figures follow the paper's order of figures (``paper.FIGURE_ORDER``), then the
figures that the paper does not have, in this order.

>>> len(set(figure_names())) == len(figure_names())
True
>>> figure_names()[:3]
('sandpiles', 'tanphi', 'forcechains')
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from pathlib import Path
from types import ModuleType

from .. import paper
from .extract import Data
from .scales import QUANTITIES as SCALE_QUANTITIES
from .scales import TABLE_QUANTITIES

#: the quantity modules of :mod:`.quantities` by file name, in the report's order (the
#: table of every scale but ``paper``: :data:`.scales.TABLE_QUANTITIES`)
MODULES = TABLE_QUANTITIES
QUANTITIES: tuple[ModuleType, ...] = tuple(
    import_module(f"{__package__}.quantities.{name}") for name in MODULES
)

#: the labels of the comparison rows the report always has (one row or more each; a row
#: whose number the campaign cannot give says why): each module's ``ROW_LABELS``
ROW_LABELS: tuple[str, ...] = tuple(
    label for q in QUANTITIES for label in getattr(q, "ROW_LABELS", ())
)

Drawer = Callable[[Data, Path, float], Path]


def quantities(scale: str) -> tuple[ModuleType, ...]:
    """The quantity modules of ``scale``'s report, in its order (:data:`.scales.QUANTITIES`)."""
    if scale not in SCALE_QUANTITIES:
        raise ValueError(f"unknown scale {scale!r}; scales: {', '.join(SCALE_QUANTITIES)}")
    return tuple(import_module(f"{__package__}.quantities.{n}") for n in SCALE_QUANTITIES[scale])


def caveats(data: Data) -> list[str]:
    """The lines of every quantity's ``caveat(data)``, in the registry's order."""
    return [line for q in QUANTITIES if hasattr(q, "caveat") for line in q.caveat(data)]


def figures() -> dict[str, Drawer]:
    """Every figure's drawer by file stem, in the order of :func:`figure_names`."""
    drawers: dict[str, Drawer] = {}
    for q in QUANTITIES:
        for name, draw in q.FIGURES.items():
            if name in drawers:
                raise ValueError(f"figure {name!r} of quantity {q.NAME!r} is drawn twice")
            drawers[name] = draw
    return {n: drawers[n] for n in figure_names_of(drawers)}


def figure_names_of(names) -> tuple[str, ...]:
    """``names`` in the paper's order of figures, then the others in the given order."""
    names = list(names)
    known = [n for n in paper.FIGURE_ORDER if n in names]
    return tuple(known + [n for n in names if n not in paper.FIGURE_ORDER])


def figure_names() -> tuple[str, ...]:
    """Every PNG the figures step writes (without .png), in the paper's order."""
    return tuple(figures())
