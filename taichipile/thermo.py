"""A plain-text growth log, one line every k grains, like a LAMMPS thermo table.

:class:`ThermoLog` is a growth callback (or part of one): after every ``every`` grains it
appends a line with the grains done, the iterations of the block's relaxations (median
and max), the last residual, the Coulomb slips of the block (slip events are summed over
iterations: one contact slipping for 100 iterations counts 100), the contacts and a quick
angle of repose from the current surface. The file is opened, appended and closed for
each line, so a killed run keeps every line written; a resumed run appends to it
(``append=True``), a fresh one (``append=False``) starts the file anew at its first line.
The file is never opened through a symbolic link (:func:`taichipile._io.open_plain`), and
a log that cannot be written (a full disk, its folder removed) is a warning, once: the
growth goes on without it, since the recording, not the log, holds the pile.

>>> import io
>>> from types import SimpleNamespace as NS
>>> out = io.StringIO()
>>> log = ThermoLog(out, every=2)
>>> rep = NS(iterations=10, max_force=5e-5, slips=3, converged=True)
>>> for k in range(4):
...     log(NS(n_done=k + 1, n_total=4, report=rep, contacts=k, elapsed=0.5 * k,
...            positions=lambda: (None, None)))
>>> print(out.getvalue().splitlines()[1].split()[:4])
['2', '10', '10', '5e-05']
"""

from __future__ import annotations

import io
import logging
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

COLUMNS = (
    ("grains", "{:>8d}"),
    ("iter_med", "{:>9.0f}"),
    ("iter_max", "{:>9d}"),
    ("residual", "{:>10.3g}"),
    ("slips", "{:>10d}"),
    ("unconv", "{:>7d}"),
    ("contacts", "{:>9d}"),
    ("tan_phi", "{:>8s}"),
    ("seconds", "{:>9.1f}"),
)


def header() -> str:
    """The column names, aligned with :func:`format_row`."""
    widths = [len(fmt.format(*_sample(fmt))) for _, fmt in COLUMNS]
    return "#" + " ".join(f"{name:>{w}}" for (name, _), w in zip(COLUMNS, widths))[1:]


def _sample(fmt: str) -> tuple[Any, ...]:
    return ("",) if fmt.endswith("s}") else (0,)


def format_row(values: tuple[Any, ...]) -> str:
    return " ".join(fmt.format(v) for (_, fmt), v in zip(COLUMNS, values))


def quick_tan_phi(x: np.ndarray | None, r: np.ndarray | None) -> str:
    """tan(phi) of the triangle fitted to the current surface, or '-' when none fits."""
    if x is None or r is None or len(r) < 10:
        return "-"
    from .analysis.repose import fit_triangle

    try:
        return f"{math.tan(fit_triangle(x, r).value):.4f}"
    except ValueError:
        return "-"


class ThermoLog:
    """Growth callback writing one line every ``every`` grains to ``target`` (a path,
    appended to, or an open text stream). With ``append=False`` a path is emptied when the
    first line is written (a fresh run), not before: a run refused at its start leaves
    the previous log alone."""

    def __init__(self, target: str | Path | io.TextIOBase, every: int = 50, *, append: bool = True):
        if isinstance(every, bool) or int(every) != every or every < 1:
            raise ValueError(f"every={every!r} is invalid: expected an integer >= 1")
        self.every = int(every)
        self.target = target
        self._block: list[Any] = []
        self._started = False
        self._mode = "a" if append else "w"
        self._broken = False

    def _write(self, line: str) -> None:
        if not isinstance(self.target, (str, Path)):
            self.target.write(line + "\n")
            return
        if self._broken:
            return
        from ._io import UnsafeOutputError, open_failure, open_plain

        try:
            fd = open_plain(self.target, os.O_WRONLY | os.O_CREAT | os.O_APPEND)
            with open(fd, "a", encoding="utf-8") as fh:
                if self._mode == "w":
                    fh.truncate(0)
                self._mode = "a"
                fh.write(line + "\n")
        except (OSError, UnsafeOutputError) as e:
            self._broken = True
            why = str(e) if isinstance(e, UnsafeOutputError) else open_failure(e)
            logging.getLogger("taichipile").warning(
                "the growth log %s cannot be written (%s): the growth goes on without it",
                self.target,
                why,
            )

    def __call__(self, event: Any) -> None:
        if not self._started:
            self._write(header())
            self._started = True
        self._block.append(event.report)
        if event.n_done % self.every and event.n_done != event.n_total:
            return
        its = np.array([r.iterations for r in self._block])
        row = (
            int(event.n_done),
            float(np.median(its)),
            int(its.max()),
            float(event.report.max_force),
            int(sum(r.slips for r in self._block)),
            int(sum(not r.converged for r in self._block)),
            int(event.contacts),
            quick_tan_phi(*event.positions()),
            float(event.elapsed),
        )
        self._write(format_row(row))
        self._block = []
