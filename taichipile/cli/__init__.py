"""The command-line programs' shared machinery, once for every program in ``apps/``.

* :class:`Parser`: argparse whose errors are one line ``PROG: error: MESSAGE`` and exit 2;
* :func:`number`: argparse types for bounded, finite numbers (nan, inf and 1e308 refused
  before any work);
* :func:`output_file`, :func:`output_dir`: where results go, checked before any work;
* :class:`UserError`, :func:`run`: a program's ``main`` wrapped so that a user error is
  one line and exit 2, Ctrl-C or SIGTERM one line and exit 130, never a traceback.

Import cost is the standard library only, so that every argument check happens before
Taichi, dask or matplotlib start.
"""

from __future__ import annotations

from .common import (
    Parser,
    Terminated,
    UserError,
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
    "number",
    "on_sigterm_raise",
    "one_line",
    "output_dir",
    "output_file",
    "run",
]
