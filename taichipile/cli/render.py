"""``taichipile render``: render a scene of one recording or of an ensemble of recordings, headless.

    taichipile render recordings/pile.h5 --scene chains
    taichipile render runs/*.h5 --scene psi --out psi.svg --size 10 5 --dpi 200
    taichipile render recordings/pile.h5 --scene chains --movie growth.mp4 [--fps 4]

``--movie`` draws the scene (pile, chains or psi) at every snapshot of one recording
and joins the frames with the system's ffmpeg; where there is no ffmpeg it writes the
PNG frames to ``<movie>_frames/`` and says so in one line.

Several recordings make an ensemble (averaged scenes average over them; single-pile scenes
show the first). The default output is ``<first recording>_<scene>.png`` next to the first
recording; an existing image is refused unless ``--force``. A missing, truncated or
foreign recording, or a pile too small for the scene, gives a one-line error naming the
file, exit status 2, and no file written.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from pathlib import Path

from .. import cli

PROG = "taichipile render"

LOAD_ERRORS = (FileNotFoundError, OSError, ValueError, KeyError)
MAX_PIXELS = 2**16 - 1  # matplotlib's Agg canvas limit per side (1e9 dpi was a TypeError)
MAX_AREA = 2**28  # 1 GB of RGBA canvas: beyond it the machine runs out before the image


def build_parser(scenes: tuple[str, ...], prog: str = PROG) -> cli.Parser:
    p = cli.Parser(prog=prog, description="Render a scene of one recording or of an ensemble.")
    p.add_argument("recordings", nargs="+", type=Path, metavar="RECORDING")
    p.add_argument("--scene", required=True, choices=scenes, help="what to draw")
    p.add_argument("--out", type=Path, help="image path: .png (default), .svg or .pdf")
    p.add_argument(
        "--size",
        nargs=2,
        type=cli.number(0, 200, lo_open=True),
        metavar=("W", "H"),
        default=None,
        help="image size in inches (default: pile scenes fit the pile, 8 wide; others 6.4 4.8)",
    )
    p.add_argument(
        "--dpi",
        type=cli.number(0, 2400, lo_open=True),
        default=150,
        help="dots per inch (default 150)",
    )
    p.add_argument("--force", action="store_true", help="replace an existing image")
    p.add_argument("--color", help="colouring: pile 'size'|'pressure', psi 'Y'|'P'")
    p.add_argument(
        "--movie", type=Path, metavar="OUT.mp4", help="the growth, one frame per snapshot"
    )
    p.add_argument(
        "--fps",
        type=cli.number(0, 120, lo_open=True),
        default=4.0,
        help="--movie: frames per second (default 4)",
    )
    p.add_argument(
        "--option",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a scene option, e.g. basepressure method=cell_sum, grains=small, "
        "component=normal (repeatable)",
    )
    return p


def load_error_text(path: Path, e: BaseException) -> str:
    """A load error of ``path`` as one line naming the file."""
    msg = " ".join(str(e).split()) or e.__class__.__name__
    if isinstance(e, KeyError):
        msg = f"malformed recording (missing {msg})"
    return msg if msg.startswith(str(path)) else f"{path}: {msg}"


def main(argv: Sequence[str] | None = None, prog: str = PROG) -> int:
    """``taichipile render``: exit 0 written, 2 bad input, 130 interrupted."""
    return cli.run(prog, functools.partial(_main, prog=prog), argv)


def _main(argv: Sequence[str] | None, prog: str) -> int:
    import taichipile
    from taichipile.render import FORMATS, SCENES, render_scene

    parser = build_parser(tuple(SCENES), prog)
    args = parser.parse_args(argv)
    out = args.out or args.recordings[0].with_name(f"{args.recordings[0].stem}_{args.scene}.png")
    if out.suffix.lower() not in FORMATS:
        parser.error(f"{out}: unknown image format {out.suffix!r}; use .png, .svg or .pdf")
    size = args.size or (8.0, 9.6)  # the largest a fitted pile scene gets
    w, h = (s * args.dpi for s in size)
    if max(w, h) > MAX_PIXELS or w * h > MAX_AREA:
        parser.error(
            f"--size {size[0]:g} {size[1]:g} at --dpi {args.dpi:g} is {w:.0f} x "
            f"{h:.0f} pixels: at most {MAX_PIXELS} a side and {MAX_AREA:.3g} in all"
        )
    from taichipile._io import UnsafeOutputError, check_output, input_problem

    try:
        cli.output_file(out)
        check_output(out, inputs=args.recordings, label=f"--out {out}")
        if out.exists() and not args.force:
            raise cli.UserError(f"--out {out}: exists; pass --force to replace it")
    except (cli.UserError, UnsafeOutputError) as e:
        parser.error(str(e))
    options = {}
    if args.color is not None:
        if "color" not in SCENES[args.scene].options:
            parser.error(f"scene {args.scene!r} takes no --color")
        options["color"] = args.color
    allowed = SCENES[args.scene].options
    for item in args.option:
        name, eq, value = item.partition("=")
        if not eq or not name:
            parser.error(f"--option {item!r}: expected NAME=VALUE")
        if name not in allowed:
            parser.error(
                f"--option {name!r}: scene {args.scene!r} takes {', '.join(allowed) or 'none'}"
            )
        options[name] = value
    if args.movie is not None:
        return _movie(parser, args, options)
    piles = []
    for path in args.recordings:
        problem = input_problem(path)  # a FIFO is not "no such file"
        if problem is not None:
            parser.error(f"{path}: {problem}")
        try:
            piles.append(taichipile.load(path))
        except LOAD_ERRORS as e:
            parser.error(load_error_text(path, e))
    try:
        render_scene(
            args.scene,
            piles,
            out,
            size=tuple(args.size) if args.size else None,
            dpi=args.dpi,
            **options,
        )
    except (ValueError, OSError, KeyError) as e:
        where = ", ".join(str(p) for p in args.recordings)
        parser.error(f"scene {args.scene!r} of {where}: {' '.join(str(e).split())}")
    print(f"wrote {out}")
    return 0


def _movie(parser, args, options: dict) -> int:
    """``--movie``: one recording's growth as an MP4, or PNG frames without ffmpeg."""
    import taichipile
    from taichipile.render.movie import render_movie

    if len(args.recordings) != 1 or args.out is not None:
        parser.error("--movie takes one recording and no --out")
    path, movie = args.recordings[0], args.movie
    if movie.suffix.lower() != ".mp4":
        parser.error(f"--movie {movie}: give a .mp4 path")
    try:
        cli.output_file(movie, "--movie")
        if movie.exists() and not args.force:
            raise cli.UserError(f"--movie {movie}: exists; pass --force to replace it")
    except cli.UserError as e:
        parser.error(str(e))
    if not path.is_file():
        parser.error(f"{path}: no such file")
    try:
        pile = taichipile.load(path)
    except LOAD_ERRORS as e:
        parser.error(load_error_text(path, e))
    movie.parent.mkdir(parents=True, exist_ok=True)
    try:
        done = render_movie(args.scene, pile, movie, fps=args.fps, **options)
    except (ValueError, OSError, KeyError) as e:
        parser.error(f"--movie of {path}: {' '.join(str(e).split())}")
    if done.ffmpeg:
        print(f"wrote {movie} ({done.frames} frames)")
    else:
        print(
            f"ffmpeg is not installed: wrote {done.frames} PNG frames to {done.folder}/ "
            f"instead of {movie} (apt-get install ffmpeg, or join them with any tool)"
        )
    return 0
