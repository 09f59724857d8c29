"""The explorer's command line, ``taichipile explore``: ``main(argv, prog) -> int``.

    taichipile explore recordings/a.h5 [recordings/b.h5 ...]   # recordings
    taichipile explore --grow --n 300 --mu 0.1 [--out rec.h5]   # live growth
    taichipile explore --watch recordings/a.h5                  # follow a grow run

Every growth parameter is an option (``--help``). Errors (a missing or corrupt
recording, a port in use, bad growth parameters, Bokeh not installed) are one line on
stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

from ..cli import Parser
from ..outputs import default_recording
from ..params import Params, describe

DEFAULT_PORT = 5006  # also server.DEFAULT_PORT; here so that --help needs no Bokeh
MAX_DELAY = 3600.0  # also server.MAX_DELAY


PROG = "taichipile explore"


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    p = Parser(prog=prog, description="The interactive explorer (a local web page).")
    p.add_argument("recordings", nargs="*", type=Path, metavar="RECORDING")
    p.add_argument("--grow", action="store_true", help="grow a pile beside the page")
    p.add_argument("--watch", type=Path, metavar="RECORDING", help="follow a grow run")
    p.add_argument("--out", type=Path, help="--grow: recording path (default recordings/...)")
    p.add_argument("--resume", action="store_true", help="--grow: continue the run in --out")
    p.add_argument("--delay", type=float, default=0.0, help="--grow: seconds after each grain")
    p.add_argument(
        "--start-paused",
        action="store_true",
        help="--grow: hold the growth after its first grain until the page resumes it",
    )
    p.add_argument("--arch", default="cpu", choices=("cpu", "cuda", "vulkan"))
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"default {DEFAULT_PORT}")
    p.add_argument(
        "--address",
        default="127.0.0.1",
        help="interface to bind (default 127.0.0.1 only; reach it through an SSH tunnel)",
    )
    p.add_argument("--show", action="store_true", help="open the page in a browser")
    growth = p.add_argument_group("growth parameters (with --grow)")
    for _group, name, default, doc in describe():
        kind = str if isinstance(default, str) else float
        if isinstance(default, int) and not isinstance(default, bool):
            kind = int
        growth.add_argument(
            "--" + name.replace("_", "-"), dest=name, type=kind, default=None, help=doc
        )
    return p


def growth_params(args: argparse.Namespace) -> dict:
    return {n: getattr(args, n) for _, n, _, _ in describe() if getattr(args, n) is not None}


def main(argv: Sequence[str] | None = None, prog: str = PROG) -> int:
    """``taichipile explore``: serves until Ctrl-C; exit 0, or 2 on bad input (one line)."""
    parser = build_parser(prog)
    args = parser.parse_args(argv)
    given = growth_params(args)
    modes = sum([bool(args.recordings), args.grow, args.watch is not None])
    if modes != 1:
        parser.error("give recordings, or --grow, or --watch RECORDING (exactly one)")
    if given and not args.grow:
        parser.error(f"growth parameters ({', '.join('--' + k for k in given)}) need --grow")
    if args.start_paused and not args.grow:
        parser.error("--start-paused needs --grow")
    if args.resume and (not args.grow or args.out is None):
        parser.error("--resume needs --grow and --out RECORDING, the run to continue")
    if not 0 < args.port < 65536:
        parser.error(f"--port {args.port}: must be in 1..65535")
    if not math.isfinite(args.delay) or not 0 <= args.delay <= MAX_DELAY:
        parser.error(f"--delay {args.delay}: must be a number of seconds in 0..{MAX_DELAY:g}")
    try:
        from . import require_bokeh

        require_bokeh()
        from ..recording import RecordingError, read_checkpoint
        from .server import ExploreError, serve
    except ImportError as e:
        parser.error(str(e))
    try:
        params = None
        if args.grow:
            base = read_checkpoint(args.out).pile.params if args.resume else None
            params = base.replace(**given) if base is not None else Params.from_kwargs(**given)
        serve(
            args.recordings,
            grow=params,
            out=args.out or (default_recording(params, "explore") if params is not None else None),
            resume=args.resume,
            arch=args.arch,
            delay=args.delay,
            start_paused=args.start_paused,
            watch=args.watch,
            port=args.port,
            address=args.address,
            open_browser=args.show,
        )
    except (ExploreError, RecordingError, ValueError) as e:
        parser.error(" ".join(str(e).split()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
