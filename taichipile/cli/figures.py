"""``taichipile figures``: the paper's figures and a report against its numbers, from a
campaign at one scale.

    taichipile figures --scale quick                     # grow, aggregate, draw (minutes)
    taichipile figures --scale laptop                    # about 1-2 hours on 2 cores
    taichipile figures --scale paper --scheduler tcp://HOST:8786 --campaign /shared/c
    taichipile figures --scale paper --no-grow           # the paper-scale report only
    taichipile figures --scale paper --no-grow --campaign A --campaign B   # from two roots
    taichipile figures --scale laptop --no-grow          # draw from what has finished
    taichipile figures --scale quick --show-campaign     # print the campaign (TOML)

Grows the scale's campaign with taichipile.ensemble into ``--campaign`` (default
campaigns/<scale>; rerunning resumes it), aggregates it into DIR/summary.h5, then writes
every figure file, named after the paper's figure labels, and report.md into ``--out``
(default docs/figures/<scale> in a checkout's root, figures_<scale> elsewhere). Exit
status: 0 everything drawn, 1 some piles failed or were skipped, or some figure could not
be drawn (each says why, in the report too), 2 bad arguments (one line), 130 interrupted
(resume by rerunning). See docs/figures.md.

``--scale paper`` grows issue 11's points (taichipile.figures.paper_scale: the dips at
N = 4000 until their error is below 0.07 or 150 piles, tan(phi) at N = 3000), in batches
that extend one campaign, and writes the paper-scale report (pile counts, errors,
verdicts, cost, what is still short) with its figures; see docs/cluster.md.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from .. import cli
from .._io import UnsafeOutputError, check_output, input_problem
from ..ensemble.address import SchedulerAddressError, probe
from ..ensemble.campaign import CampaignError
from ..ensemble.index import CampaignDirError, Index
from ..extras import require
from ..figures import scales
from .progress import counting_bar

PROG = "taichipile figures"


def _interrupted(root) -> int:
    """Ctrl-C or SIGTERM while growing: one line, exit status 130."""
    print(
        f"interrupted: finished piles and checkpoints are kept in {root}; rerun the "
        "same command to resume",
        file=sys.stderr,
    )
    return 130


def default_figures_dir(scale: str) -> Path:
    """``--out``'s default: the checkout's docs/figures/<scale>, else ./figures_<scale>."""
    return cli.default_output(Path("docs/figures") / scale, Path(f"figures_{scale}"))


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    p = cli.Parser(
        prog=prog, description="The paper's figures and a report, from a campaign at one scale."
    )
    p.add_argument("--scale", choices=scales.scale_names(), default="quick")
    p.add_argument(
        "--campaign",
        type=Path,
        action="append",
        help="campaign directory (default campaigns/<scale>); with --scale paper --no-grow "
        "it may be given several times: each point is read from the first that holds it",
    )
    p.add_argument(
        "--out",
        type=Path,
        help="figures and report (default docs/figures/<scale> when run from a taichipile "
        "checkout's root, else figures_<scale> in the current directory)",
    )
    p.add_argument("--no-grow", action="store_true", help="draw from the campaign as it is")
    p.add_argument("--scheduler", help="address of a running dask scheduler (tcp://HOST:8786)")
    p.add_argument(
        "--workers",
        type=cli.number(1, 4096, integer=True),
        help="LocalCluster workers (default: one per core)",
    )
    p.add_argument(
        "--connect-timeout",
        type=cli.number(0, 3600, lo_open=True),
        default=5.0,
        help="seconds (--scheduler), (0, 3600]",
    )
    p.add_argument(
        "--dpi",
        type=cli.number(0, 1200, lo_open=True),
        default=110.0,
        help="PNG resolution, (0, 1200] (default 110)",
    )
    p.add_argument(
        "--readings",
        type=Path,
        help="--scale paper: a CSV of per-pile rows under the readings the paper leaves "
        "open (apps/likeforlike.py collect), the systematic of each tan(phi) and dip verdict",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--show-campaign", action="store_true", help="print the campaign and exit")
    return p


def _toml(d: dict) -> str:
    """The campaign dict as TOML (what Campaign.from_toml reads)."""
    lines = []
    for k in ("name", "description", "seeds"):
        if k in d:
            lines.append(f"{k} = {json.dumps(d[k])}")
    if d.get("base"):
        lines += ["", "[base]"] + [f"{k} = {json.dumps(v)}" for k, v in d["base"].items()]
    for g in d.get("grid", []):
        lines += ["", "[[grid]]"] + [f"{k} = {json.dumps(v)}" for k, v in g.items()]
    return "\n".join(lines) + "\n"


def _progress_printer(quiet: bool):
    """An on_update callback: a rich progress line (or nothing when quiet)."""
    if quiet:
        return None, None
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    bar = Progress(
        TextColumn("growing"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[info]}"),
        console=Console(stderr=True),
        refresh_per_second=1,
    )
    task = bar.add_task("grow", total=1, info="")

    def update(p) -> None:
        rate = p.piles_per_hour
        eta = p.eta
        info = (
            f"running {len(p.running)} · failed {len(p.failed)}"
            + (f" · {rate:.0f} piles/h" if rate else "")
            + (f" · ETA {eta / 60:.1f} min" if eta else "")
        )
        bar.update(task, total=max(p.total, 1), completed=p.done, info=info)

    return bar, update


def main(argv: Sequence[str] | None = None, prog: str = PROG) -> int:
    """``taichipile figures``: exit 0 all drawn, 1 something failed, 2 bad input, 130
    interrupted."""
    return cli.run(prog, functools.partial(_main, prog=prog), argv)


def _main(argv: Sequence[str] | None, prog: str) -> int:
    parser = build_parser(prog)
    args = parser.parse_args(argv)
    if args.scheduler is not None and args.workers is not None:
        parser.error("--workers applies to the local cluster only, not with --scheduler")
    if args.show_campaign:
        if args.scale == "paper":  # what --scale paper grows: the points at their pile caps
            from ..figures import paper_scale

            print(_toml(paper_scale.campaign_dict()), end="")
        else:
            print(_toml(scales.campaign_dict(args.scale)), end="")
        return 0
    roots = args.campaign or [Path("campaigns") / args.scale]
    if len(roots) > 1 and not (args.scale == "paper" and args.no_grow):
        parser.error("--campaign: several campaigns need --scale paper --no-grow")
    root = roots[0]
    out = args.out or default_figures_dir(args.scale)
    for r in roots if args.no_grow else ():
        if not Index.exists(r):
            parser.error(f"--no-grow: {r} is not a campaign directory (no index.json)")
    if args.readings is not None:
        if args.scale != "paper":
            parser.error(f"--readings applies to --scale paper only, not {args.scale}")
        why = input_problem(args.readings)
        if why is not None:
            parser.error(f"--readings {args.readings}: {why}")
    try:  # where results go, the campaign's files, and the scheduler, before anything grows
        cli.output_dir(out)
        for r in roots:
            cli.output_dir(r, "--campaign")
            _campaign_files_readable(r)
        if args.scheduler is not None and not args.no_grow:
            probe(args.scheduler, args.connect_timeout)
    except (cli.UserError, SchedulerAddressError, CampaignDirError, UnsafeOutputError) as e:
        parser.error(str(e))
    try:
        scales.campaign(args.scale)
    except CampaignError as e:  # the scales are fixed; a broken one is a bug
        parser.error(str(e))

    from taichipile import figures as tf

    cli.on_sigterm_raise()
    if args.scale == "paper":
        return _paper(args, parser, roots, out)
    timings: dict[str, float] = {}
    status = 0
    if not args.no_grow:
        from ..ensemble.run import SchedulerUnreachable

        require("distributed", "ensemble")  # one line before the progress bar
        bar, update = _progress_printer(args.quiet)
        t0 = time.perf_counter()
        try:
            if bar is not None:
                with bar:
                    res = tf.grow(
                        args.scale,
                        root,
                        scheduler=args.scheduler,
                        workers=args.workers,
                        on_update=update,
                        connect_timeout=args.connect_timeout,
                    )
            else:
                res = tf.grow(
                    args.scale,
                    root,
                    scheduler=args.scheduler,
                    workers=args.workers,
                    connect_timeout=args.connect_timeout,
                )
        except (SchedulerUnreachable, CampaignError, CampaignDirError) as e:
            parser.error(str(e))
        except (KeyboardInterrupt, cli.Terminated):
            return _interrupted(root)
        timings["grow"] = time.perf_counter() - t0
        p = res.progress
        print(
            f"campaign {root}: {p.done}/{p.total} piles done ({p.done_before} before this run), "
            f"{len(res.failed)} failed, {timings['grow']:.0f} s"
        )
        for name, err in sorted(res.failed.items()):
            print(f"FAILED {name}: {err}", file=sys.stderr)
        if res.failed:
            status = 1
    t0 = time.perf_counter()
    rep = _aggregate(root, args.quiet, parser)
    timings["aggregate"] = time.perf_counter() - t0
    print(
        f"{rep.summary}: {len(rep.added)} piles added, {rep.already} already in, "
        f"{len(rep.pending)} not finished, {len(rep.skipped)} skipped, "
        f"{timings['aggregate']:.0f} s"
    )
    for name, why in sorted(rep.skipped.items()):
        print(f"SKIPPED {name}: {why}", file=sys.stderr)
    if rep.skipped:
        status = 1
    if not rep.summary.exists():
        print(f"{prog}: no finished pile in {root}: nothing to draw", file=sys.stderr)
        return 1
    try:
        with counting_bar("drawing", len(tf.figure_names()), args.quiet) as advance:
            res = tf.make_figures(
                root, out, scale=args.scale, dpi=args.dpi, timings=timings, on_figure=advance
            )
    except (tf.Unavailable, FileNotFoundError) as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return 1
    print(
        f"{out}: {sum(v == 'ok' for v in res.figures.values())}/{len(res.figures)} figures, "
        f"report {res.report} ({res.seconds:.0f} s)"
    )
    for name, why in res.failed.items():
        print(f"NOT DRAWN {name}: {why}", file=sys.stderr)
    if res.failed:
        status = 1
    return status


def _campaign_files_readable(root: Path) -> None:
    """CampaignDirError or UnsafeOutputError, now, for an index that cannot be read (a
    FIFO would block the read; a damaged one) or a summary that cannot be written there."""
    if Index.exists(root):
        Index.load(root)
    summary = root / "summary.h5"
    check_output(summary, label=f"summary {summary}")


def _aggregate(root: Path, quiet: bool, parser):
    """Fold the campaign's finished piles into its summary; a damaged index or summary
    is one line and exit status 2."""
    from ..ensemble import aggregate
    from ..ensemble.aggregate import SummaryError

    try:
        with counting_bar("aggregating", len(Index.load(root).tasks), quiet) as advance:
            return aggregate(root, on_pile=advance)
    except (CampaignDirError, SummaryError, UnsafeOutputError) as e:
        parser.error(str(e))


def _paper(args, parser, roots: list[Path], out: Path) -> int:
    """``--scale paper``: grow the points in order into the one root (unless --no-grow),
    aggregate every root, write the paper-scale report from them."""
    from ..figures import paper_scale

    root = roots[0]
    status = 0
    if not args.no_grow:
        from ..ensemble.run import SchedulerUnreachable

        require("distributed", "ensemble")
        bar, update = _progress_printer(args.quiet)

        def told(o) -> None:
            print(f"{o.name}: {o.piles} piles, {o.reason}", flush=True)

        kwargs = dict(
            scheduler=args.scheduler,
            workers=args.workers,
            on_update=update,
            connect_timeout=args.connect_timeout,
            on_point=told,
        )
        try:
            if bar is not None:
                with bar:
                    paper_scale.run_points(root, **kwargs)
            else:
                paper_scale.run_points(root, **kwargs)
        except (SchedulerUnreachable, CampaignError, CampaignDirError) as e:
            parser.error(str(e))
        except RuntimeError as e:  # some piles failed: the report says what there is
            print(f"{PROG}: {e}", file=sys.stderr)
            status = 1
        except (KeyboardInterrupt, cli.Terminated):
            return _interrupted(root)
    skipped = False
    for r in roots:
        rep = _aggregate(r, args.quiet, parser)
        for name, why in sorted(rep.skipped.items()):
            print(f"SKIPPED {name}: {why}", file=sys.stderr)
        skipped = skipped or bool(rep.skipped)
    report = paper_scale.write_report(
        roots, out, dpi=args.dpi, aggregate=False, readings=args.readings
    )
    print(f"{report}: the paper-scale report from {', '.join(map(str, roots))}")
    return 1 if skipped else status
