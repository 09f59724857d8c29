"""``taichipile export``: a recording in a format other tools open (GSD, LAMMPS, XYZ).

    taichipile export recordings/pile.h5 --format gsd            # -> recordings/pile.gsd
    taichipile export recordings/pile.h5 --format lammps --out /tmp/pile
    taichipile export recordings/pile.h5 --format extxyz --force # replace pile.xyz

The formats and what each holds are :mod:`taichipile.export`'s. An existing output is
refused (one line, exit 2) unless ``--force``; GSD needs the ``[export]`` extra.
"""

from __future__ import annotations

import argparse
import functools
from collections.abc import Sequence
from pathlib import Path

from .. import cli

PROG = "taichipile export"
FORMATS = ("gsd", "lammps", "extxyz")  # taichipile.export.FORMATS, without importing numpy


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    p = cli.Parser(prog=prog, description="Export a recording for OVITO, freud, LAMMPS tools.")
    p.add_argument("recording", type=Path, metavar="RECORDING", help="an .h5 recording")
    p.add_argument("--format", required=True, choices=FORMATS, help="what to write")
    p.add_argument(
        "--out",
        type=Path,
        help="output path (default RECORDING with .gsd, .dump (and .contacts.dump) or .xyz)",
    )
    p.add_argument("--force", action="store_true", help="replace existing output files")
    return p


def main(argv: Sequence[str] | None = None, prog: str = PROG) -> int:
    """``taichipile export``: exit 0 written, 2 bad input (or a missing extra)."""
    return cli.run(prog, functools.partial(_main, prog=prog), argv)


def _main(argv: Sequence[str] | None, prog: str) -> int:
    parser = build_parser(prog)
    args = parser.parse_args(argv)
    from .._io import UnsafeOutputError, check_output, input_problem, reason
    from ..export import SUFFIXES, export, export_paths
    from ..extras import require
    from .render import LOAD_ERRORS, load_error_text

    out = args.out or args.recording.with_suffix(SUFFIXES[args.format])
    paths = export_paths(out, args.format)
    try:
        for path in paths:
            cli.output_file(path)
            # a symbolic link, a FIFO, the recording itself (a hard link to it included)
            check_output(path, inputs=[args.recording], label=f"--out {path}")
            if path.exists() and not args.force:
                raise cli.UserError(f"--out {path}: exists; pass --force to replace it")
    except (cli.UserError, UnsafeOutputError) as e:
        parser.error(str(e))
    if args.format == "gsd":
        require("gsd.hoomd", "export")  # before the recording is read
    problem = input_problem(args.recording)
    if problem is not None:
        parser.error(f"{args.recording}: {problem}")
    import taichipile
    from taichipile.recording import RecordingError

    try:
        pile = taichipile.load(args.recording)
        written = export(pile, out, args.format)
    except RecordingError as e:  # a corrupt snapshot is found when the frames are read
        parser.error(load_error_text(args.recording, e))
    except LOAD_ERRORS as e:
        if isinstance(e, OSError):  # a full disk: written whole or not at all
            parser.error(f"--out {out}: could not be written ({reason(e)}); nothing was replaced")
        parser.error(load_error_text(args.recording, e))
    for path in written:
        print(f"wrote {path}")
    return 0
