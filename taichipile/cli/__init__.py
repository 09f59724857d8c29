"""The ``taichipile`` command: one module per subcommand (``grow``, ``render``, ``theory``,
``ensemble``, ``figures``, ``bench``, ``export``; ``explore`` is :mod:`taichipile.explore.cli`),
each with ``main(argv, prog) -> int`` and its parser; :mod:`.main` dispatches to them and
``apps/<name>.py`` are thin shims calling them. The shared machinery, here once:

* :class:`Parser`: argparse whose errors are one line ``PROG: error: MESSAGE`` and exit 2;
* :func:`number`: argparse types for bounded, finite numbers (nan, inf and 1e308 refused
  before any work);
* :func:`output_file`, :func:`output_dir`: where results go, checked before any work;
* :class:`UserError`, :func:`run`: a program's ``main`` wrapped so that a user error (or
  a missing optional dependency, :class:`taichipile.extras.MissingExtra`) is one line and
  exit 2, Ctrl-C or SIGTERM one line and exit 130, never a traceback.

Import cost is the standard library only, so that every argument check happens before
Taichi, dask or matplotlib start.
"""

from __future__ import annotations

from .common import (
    Parser,
    Terminated,
    UserError,
    default_output,
    in_checkout,
    number,
    on_sigterm_raise,
    one_line,
    output_dir,
    output_file,
    run,
)

__all__ = [
    "Parser",
    "Terminated",
    "UserError",
    "default_output",
    "in_checkout",
    "number",
    "on_sigterm_raise",
    "one_line",
    "output_dir",
    "output_file",
    "run",
]
