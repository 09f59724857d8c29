"""Progress bars on stderr for the programs' long steps (rich, imported when used).

:func:`counting_bar` counts the steps of one job (piles aggregated, figures drawn, runs
of a benchmark); its ``advance`` fits the library's hooks (``aggregate(on_pile=...)``,
``make_figures(on_figure=...)``), which pass arguments it ignores.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import Any


@contextlib.contextmanager
def counting_bar(label: str, total: int, quiet: bool = False) -> Iterator[Callable[..., None]]:
    """A bar ``label [####    ] k/total elapsed`` on stderr while the block runs; yields
    ``advance(*ignored)``, one step per call (a no-op when ``quiet``)."""
    if quiet:
        yield lambda *_: None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
    )

    with Progress(
        TextColumn(label),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=Console(stderr=True),
    ) as bar:
        task = bar.add_task(label, total=max(total, 1))

        def advance(*_: Any) -> None:
            bar.advance(task)

        yield advance
