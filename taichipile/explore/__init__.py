"""The interactive explorer: a Bokeh server application on 127.0.0.1 (issue 12).

Three modes, each a Bokeh document: recordings (``recordings``), live growth (``live``)
and watch (``watch``); ``data`` holds the numbers every plot shows (no Bokeh), ``server``
starts the server, ``cli`` is the command line. Bokeh is an optional extra
(``pip install "taichipile[explore]"``); importing this package does not need it.

>>> from taichipile import explore
>>> explore.serve(["recordings/reference_n300_mu1.h5"], port=5006)  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..params import Params

MISSING_BOKEH = (
    'the explorer needs Bokeh >= 3.4: pip install "taichipile[explore]" '
    '(or pip install -e ".[explore]" in a checkout)'
)


def require_bokeh() -> None:
    """Raise ImportError with a one-line install hint when Bokeh is missing."""
    try:
        import bokeh  # noqa: F401
    except ImportError:
        raise ImportError(MISSING_BOKEH) from None


def serve(
    recordings: Sequence[str | Path] = (),
    *,
    grow: Params | None = None,
    out: str | Path | None = None,
    resume: bool = False,
    arch: str = "cpu",
    delay: float = 0.0,
    start_paused: bool = False,
    watch: str | Path | None = None,
    port: int = 5006,
    address: str = "127.0.0.1",
    open_browser: bool = False,
) -> None:
    """Serve the explorer on ``address:port`` until Ctrl-C, in exactly one mode:
    ``recordings`` (paths, side by side), ``grow=Params(...)`` into recording ``out``
    (``resume`` to continue it, ``delay`` seconds per grain, ``start_paused`` to hold it
    after its first grain) or ``watch=PATH``.

    Raises ``ValueError`` (one line) for a bad recording, parameters or a port in use.
    """
    require_bokeh()
    from .server import serve as _serve

    _serve(
        recordings,
        grow=grow,
        out=out,
        resume=resume,
        arch=arch,
        delay=delay,
        start_paused=start_paused,
        watch=watch,
        port=port,
        address=address,
        open_browser=open_browser,
    )


__all__ = ["serve", "require_bokeh", "MISSING_BOKEH"]
