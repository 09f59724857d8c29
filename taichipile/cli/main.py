"""The ``taichipile`` console script: ``taichipile SUBCOMMAND [OPTIONS]``.

Only the chosen subcommand's module is imported (``taichipile --help`` and each
``taichipile SUB --help`` stay fast, and an argument error comes before Taichi, dask or
matplotlib start). Each subcommand's ``main(argv, prog)`` does the rest.

A closed pipe (``taichipile theory | head -1``) ends every subcommand quietly, with exit
status 141 (128 + SIGPIPE) as a Unix tool killed by SIGPIPE has, never a traceback.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Sequence

from .common import EXIT_USAGE

PROG = "taichipile"
EXIT_PIPE = 128 + 13  # what a shell reports for a tool that SIGPIPE ended
# name -> (module, one line for --help)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "grow": ("taichipile.cli.grow", "grow one pile (live view), write its recording and log"),
    "render": ("taichipile.cli.render", "render a scene of recordings to PNG, SVG or PDF"),
    "theory": ("taichipile.cli.theory", "key numbers and figures of the continuum theory"),
    "ensemble": ("taichipile.cli.ensemble", "campaigns of piles on dask: run, status, aggregate"),
    "figures": ("taichipile.cli.figures", "the paper's figures and report from a campaign"),
    "bench": ("taichipile.cli.bench", "benchmarks: tolerance, scaling, memory, lammps"),
    "export": ("taichipile.cli.export", "a recording as GSD, LAMMPS dumps or extended XYZ"),
    "explore": ("taichipile.explore.cli", "the interactive explorer, a local web page"),
}


def usage() -> str:
    width = max(map(len, SUBCOMMANDS))
    rows = "\n".join(f"  {name:<{width}}  {doc}" for name, (_, doc) in SUBCOMMANDS.items())
    return (
        f"usage: {PROG} SUBCOMMAND [OPTIONS]   ({PROG} SUBCOMMAND --help for its options)\n\n"
        "Quasi-static growth, measurement and theory of 2-D frictional sandpiles.\n\n"
        f"subcommands:\n{rows}\n\noptions:\n  -h, --help  show this message and exit\n"
        "  --version   show the version and exit\n"
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``taichipile SUBCOMMAND ...``; its exit status (141 when the reader of its
    output went away)."""
    try:
        try:
            return _dispatch(argv)
        finally:  # what is still buffered, while a closed pipe can still be caught here
            sys.stdout.flush()
    except BrokenPipeError:
        _silence_closed_streams()
        return EXIT_PIPE


def _silence_closed_streams() -> None:
    """Point stdout at /dev/null, so that the interpreter's own flush at exit finds no
    closed pipe to complain about (the Python documentation's recipe)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout is no file (a test's capture): nothing to do
        pass


def _dispatch(argv: Sequence[str] | None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        (sys.stdout if args else sys.stderr).write(usage())
        return 0 if args else EXIT_USAGE
    if args[0] == "--version":
        from .. import __version__

        print(f"{PROG} {__version__}")
        return 0
    name = args[0]
    if name not in SUBCOMMANDS:
        sys.stderr.write(
            f"{PROG}: error: unknown subcommand {name!r}: expected one of "
            f"{', '.join(SUBCOMMANDS)}\n"
        )
        return EXIT_USAGE
    module = importlib.import_module(SUBCOMMANDS[name][0])
    return module.main(args[1:], prog=f"{PROG} {name}")


if __name__ == "__main__":
    sys.exit(main())
