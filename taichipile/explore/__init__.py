"""The interactive explorer: a Bokeh server application on 127.0.0.1 (issue 12).

Three modes, each a Bokeh document: recordings (``recordings``), live growth (``live``)
and watch (``watch``); ``data`` holds the numbers every plot shows (no Bokeh), ``server``
starts the server, ``cli`` is the command line. Bokeh is an optional extra
(``pip install -e ".[explore]"``); importing this package does not need it.

>>> from taichipile import explore
>>> explore.serve(["recordings/reference_n300_mu1.h5"], port=5006)  # doctest: +SKIP
"""

from __future__ import annotations

MISSING_BOKEH = 'the explorer needs Bokeh >= 3.4: pip install -e ".[explore]"'


def require_bokeh() -> None:
    """Raise ImportError with a one-line install hint when Bokeh is missing."""
    try:
        import bokeh  # noqa: F401
    except ImportError:
        raise ImportError(MISSING_BOKEH) from None


def serve(*args, **kwargs):
    """Serve the explorer and block until Ctrl-C; see :func:`taichipile.explore.server.serve`."""
    require_bokeh()
    from .server import serve as _serve

    return _serve(*args, **kwargs)


__all__ = ["serve", "require_bokeh", "MISSING_BOKEH"]
