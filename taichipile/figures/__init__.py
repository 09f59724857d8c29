"""The paper's figures and a report against its numbers, from an ensemble campaign.

>>> from taichipile import figures as tf
>>> camp = tf.campaign("quick")                                # doctest: +SKIP
>>> tf.grow("quick", "campaigns/quick")                        # doctest: +SKIP
>>> res = tf.make_figures("campaigns/quick", "docs/figures/quick", scale="quick")  # doctest: +SKIP
>>> res.report, res.figures["tanphi"]                          # doctest: +SKIP

The package is organised by quantity. Each module of :mod:`.quantities` owns one
quantity (the Pade law and tan phi against N, roughness, the dip and N_c, ...): what it
reads from the campaign's :class:`.extract.Data`, its figures (``FIGURES``: file stem ->
``drawer(data, path, dpi)``), its report rows (``rows(data)``) and its discussion
(``discussion(data)``). :mod:`.registry` lists them in the report's order;
:func:`make_figures`, :func:`figure_names` and :func:`.report.comparisons` iterate over
it, so a new quantity is one module and one line there (docs/figures.md, "Adding a
quantity"). Around them:

- :mod:`.scales`: each scale's points (its campaign) and quantities; :mod:`.paper_scale`:
  the paper scale's driver (its points grown in batches);
- :mod:`.extract`: numbers and curves from a summary, cached on its points (the
  statistics themselves are in :mod:`taichipile.analysis`);
- :mod:`.rows`: :class:`.rows.Row`, :func:`.rows.fmt` and the verdict (the analysis
  library's :func:`taichipile.analysis.verdict`); :mod:`.report`: report.md, in the table
  layout or, for the paper scale's points, the points layout; :mod:`.cost`: what a
  campaign cost and what it still needs; :mod:`.plots`: the drawing helpers;
- the paper's numbers are in :mod:`taichipile.paper`, never typed here.

``taichipile figures`` is the command line. Importing this package imports neither
Taichi, dask nor matplotlib (the quantity modules do, when the figures are drawn or the
report is made). See docs/figures.md.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .extract import Data, Unavailable, load
from .scales import SCALES, campaign, campaign_dict, scale_names

__all__ = [
    "SCALES",
    "Data",
    "FigureResult",
    "Unavailable",
    "campaign",
    "campaign_dict",
    "figure_names",
    "grow",
    "load",
    "make_figures",
    "scale_names",
]


def figure_names() -> tuple[str, ...]:
    """Every PNG the figures step writes (without .png), in the paper's order."""
    from .registry import figure_names as names

    return names()


@dataclass
class FigureResult:
    out: Path
    report: Path
    figures: dict[str, str] = field(default_factory=dict)  # name -> 'ok' or the reason
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return all(v == "ok" for v in self.figures.values())

    @property
    def failed(self) -> dict[str, str]:
        return {k: v for k, v in self.figures.items() if v != "ok"}


def grow(
    scale: str,
    root: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    on_update: Callable[[Any], None] | None = None,
    grow_fn: Callable[..., Any] | None = None,
    connect_timeout: float = 5.0,
):
    """Run (or resume) the campaign of ``scale`` in ``root``; returns the RunResult."""
    from ..ensemble import run_campaign

    return run_campaign(
        campaign(scale),
        root,
        scheduler=scheduler,
        workers=workers,
        grow=grow_fn,
        on_update=on_update,
        connect_timeout=connect_timeout,
    )


def make_figures(
    root: str | Path,
    out: str | Path,
    *,
    scale: str = "quick",
    dpi: float = 110,
    summary: str | Path | None = None,
    timings: dict[str, float] | None = None,
    only: tuple[str, ...] | None = None,
    on_figure: Callable[[str, str], None] | None = None,
    points: tuple[Any, ...] | None = None,
) -> FigureResult:
    """Draw every figure of the paper from ``root``'s summary into ``out`` and write
    ``out/report.md``, the quantities of ``scale`` (:data:`.scales.QUANTITIES`). A figure
    that the campaign cannot give is a PNG saying why (and listed in
    ``FigureResult.failed`` and in the report); the others are drawn anyway.
    ``on_figure(name, status)`` is called after each figure (for a progress bar). The
    ``paper`` scale reports on its ``points`` (default :data:`.scales.POINTS`)."""
    from . import plots
    from .registry import figures
    from .report import write_points_report, write_report

    t0 = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if scale == "paper":
        from .scales import POINTS

        report = write_points_report(root, out, points or POINTS, dpi, scale)
        return FigureResult(out, report, {}, time.perf_counter() - t0)
    data = load(root, summary)
    drawers = figures()
    status: dict[str, str] = {}
    names = only or tuple(drawers)

    def failed(name: str, e: BaseException) -> None:
        why = f"{type(e).__name__}: {e}" if not isinstance(e, Unavailable) else str(e)
        if not isinstance(e, Unavailable | ValueError):
            tb = traceback.extract_tb(e.__traceback__)
            if tb:
                why += f" [at {Path(tb[-1].filename).name}:{tb[-1].lineno}]"
        status[name] = why
        plots.placeholder(out / f"{name}.png", name, why, data.label, dpi)

    for name in names:
        try:
            drawers[name](data, out / f"{name}.png", dpi)
            status[name] = "ok"
        except Exception as e:  # noqa: BLE001 - reported, never hidden
            failed(name, e)
        if on_figure is not None:
            on_figure(name, status[name])
    ordered = {n: status[n] for n in names}
    tim = dict(timings or {})
    tim["figures"] = time.perf_counter() - t0
    report = write_report(data, out, ordered, scale, tim)
    return FigureResult(out, report, ordered, time.perf_counter() - t0)
