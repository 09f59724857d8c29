"""``taichipile export``: a recording in a format other tools open (GSD, LAMMPS, XYZ).

    taichipile export recordings/pile.h5 --format gsd            # -> recordings/pile.gsd
    taichipile export recordings/pile.h5 --format lammps --out /tmp/pile
    taichipile export recordings/pile.h5 --format extxyz --force # replace pile.xyz
    taichipile export recordings/pile.h5 --format gsd --frames last  # the final state only
    taichipile export recordings/pile.h5 --format gsd --fixed-n      # for MDAnalysis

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
        help="output path (default RECORDING with .gsd, .dump or .xyz; lammps also writes "
        "the contacts to NAME.contacts.SUFFIX)",
    )
    p.add_argument(
        "--frames",
        type=_frames,
        default="all",
        metavar="all|last|K",
        help="which frames: all (default; the snapshots and the final state), last (the "
        "final state), or frame K alone (0 the first, -1 the last)",
    )
    p.add_argument(
        "--fixed-n",
        action="store_true",
        help="every frame with all N grains, those not yet grown at their final place "
        "and flagged present = 0 (MDAnalysis iterates only such a trajectory)",
    )
    p.add_argument("--force", action="store_true", help="replace existing output files")
    return p


def _frames(text: str) -> str | int:
    if text in ("all", "last"):
        return text
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected all, last or a frame index (an integer), got {text!r}"
        ) from None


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
    except LOAD_ERRORS as e:
        parser.error(load_error_text(args.recording, e))
    try:
        written = export(pile, out, args.format, frames=args.frames, fixed_n=args.fixed_n)
    except RecordingError as e:  # a corrupt snapshot is found when the frames are read
        parser.error(load_error_text(args.recording, e))
    except UnsafeOutputError as e:  # the output turned into a link since the check
        parser.error(str(e))
    except ValueError as e:  # a frame index out of range: known only once the pile is read
        parser.error(f"--frames: {e}")
    except OSError as e:  # a full disk: written whole or not at all
        parser.error(f"--out {out}: could not be written ({reason(e)}); nothing was replaced")
    for path in written:
        print(f"wrote {path}")
    return 0
