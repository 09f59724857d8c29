"""``taichipile grow``: grow one pile with a live terminal view, write its recording and
its growth log, render its images.

    taichipile grow                           # the default pile (about a minute here)
    taichipile grow --n 2000 --mu 0.1 --floor fixed --out recordings/big.h5
    taichipile grow --out recordings/big.h5 --resume    # continue after Ctrl-C / a kill

Every model, growth and relaxation parameter is an option (``--help`` lists them).
Beside the recording goes ``<recording>.log``, a plain text table with one line every
``--log-every`` grains (:mod:`taichipile.thermo`); a resumed run appends to it.
Ctrl-C (or SIGTERM) checkpoints the last finished grain and exits with status 130.
"""

from __future__ import annotations

import argparse
import functools
import signal
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import cli
from ..params import PROTOCOLS, Params, describe

PROG = "taichipile grow"
DEFAULT_N = 1000
DEFAULT_LOG_EVERY = 50
SCENES = ("pile", "chains", "psi")


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    p = cli.Parser(
        prog=prog,
        description="Grow one pile with a live terminal view, write its recording "
        "and growth log, render its images.",
    )
    p.add_argument("--out", type=Path, help="recording path (default recordings/<name>.h5)")
    p.add_argument("--resume", action="store_true", help="continue the run stored in --out")
    p.add_argument("--quiet", action="store_true", help="no live view; one line at the end")
    p.add_argument("--no-render", action="store_true", help="do not render images")
    p.add_argument(
        "--arch",
        default="cpu",
        choices=("cpu", "cuda", "vulkan"),
        help="where Taichi runs the engine: cpu (default; bit-reproducible), cuda (an NVIDIA "
        "GPU) or vulkan (another GPU)",
    )
    p.add_argument(
        "--author",
        default=None,
        help="the person the recording names in h5md/author (default: the environment's "
        "TAICHIPILE_AUTHOR, else 'unknown')",
    )
    p.add_argument(
        "--no-snapshot-forces",
        action="store_true",
        help="keep positions only in the snapshots (smaller file; see docs/recording.md)",
    )
    p.add_argument(
        "--log-every",
        type=cli.number(1, 10**9, integer=True),
        default=DEFAULT_LOG_EVERY,
        metavar="K",
        help=f"one line of <recording>.log every K grains, [1, 1e9] (default {DEFAULT_LOG_EVERY})",
    )
    p.add_argument(
        "--protocol",
        choices=tuple(PROTOCOLS),
        default=None,
        help="a named growth protocol's relaxation settings (seat-iter, n-delay, f-alpha), "
        "under any of them given explicitly (default: the defaults below)",
    )
    for _group, name, default, doc in describe():
        flag = "--" + name.replace("_", "-")
        if name == "n":
            p.add_argument(flag, type=int, default=None, help=f"{doc} (default {DEFAULT_N})")
        elif isinstance(default, str):
            p.add_argument(flag, type=str, default=None, help=f"{doc} (default {default!r})")
        elif isinstance(default, int) and not isinstance(default, bool):
            p.add_argument(flag, type=int, default=None, help=f"{doc} (default {default})")
        else:
            p.add_argument(flag, type=float, default=None, help=f"{doc} (default {default})")
    return p


def params_from_args(args: argparse.Namespace, base: Params | None = None) -> Params:
    """The parameters given on the command line over ``base`` (a resumed run's own)."""
    names = [name for _, name, _, _ in describe()]
    given = {k: getattr(args, k) for k in names if getattr(args, k) is not None}
    if getattr(args, "protocol", None) is not None:
        given = {**PROTOCOLS[args.protocol], **given}
    if base is not None:
        return base.replace(**given)
    return Params.from_kwargs(**{"n": DEFAULT_N, **given})


def quick_repose(x: np.ndarray, r: np.ndarray) -> str:
    """Angle of repose from the current positions, for the live view only."""
    from taichipile.analysis.repose import fit_triangle

    try:
        return f"{np.degrees(fit_triangle(x, r).value):.1f}°"
    except ValueError:
        return "—"


class LiveView:
    """The rich live view: a progress bar (grains done of N, rate, elapsed, ETA) and, under
    it, the last relaxation (iterations, residuals, slips), contacts and the angle of
    repose (refreshed every couple of seconds)."""

    def __init__(self, params: Params, console):
        from rich.console import Group
        from rich.live import Live
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )
        from rich.text import Text

        self.progress = Progress(
            TextColumn("[bold]growing"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[rate]}"),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=console,
        )
        self.task = self.progress.add_task("grow", total=params.growth.n, rate="")
        self.info = Text("waiting for the first grain ...")
        self.live = Live(Group(self.progress, self.info), console=console, refresh_per_second=4)
        self.repose = "—"
        self.last_repose_time = 0.0
        self.unconverged = 0

    def __enter__(self):
        self.live.__enter__()
        return self

    def __exit__(self, *exc):
        result = self.live.__exit__(*exc)
        if not self.live.console.is_terminal:  # rich ends a terminal's view with a newline
            self.live.console.line()  # only; piped, the next line would run on from it
        return result

    def __call__(self, ev) -> None:
        rep = ev.report
        self.unconverged += 0 if rep.converged else 1
        now = time.perf_counter()
        if (now - self.last_repose_time > 2.0 and ev.n_done >= 20) or ev.n_done == ev.n_total:
            self.repose = quick_repose(*ev.positions())
            self.last_repose_time = now
        rate = ev.n_done / max(ev.elapsed, 1e-9)
        self.progress.update(self.task, completed=ev.n_done, rate=f"{rate:.1f} grains/s")
        state = "converged" if rep.converged else f"NOT converged ({rep.stop_reason})"
        self.info.plain = (
            f"last relaxation: {rep.iterations} iterations, |F|/mg {rep.max_force:.1e}, "
            f"|τ|/mgr {rep.max_torque:.1e}, {rep.slips} slips (summed over iterations), "
            f"{state}\n"
            f"contacts {ev.contacts}   angle of repose {self.repose}   "
            f"relaxations not converged so far: {self.unconverged}"
        )


def render_images(recording: Path, console) -> list[Path]:
    from taichipile import load
    from taichipile._io import UnsafeOutputError
    from taichipile.render import render_scene

    pile = load(recording)
    out = []
    for scene in SCENES:
        path = recording.with_name(f"{recording.stem}_{scene}.png")
        try:
            render_scene(scene, [pile], path, size=None, dpi=120)  # sized to the pile
        except UnsafeOutputError as e:  # a planted link, a folder: never written through
            console.print(f"could not write the {scene} image {path}: {e}")
            continue
        except ValueError as e:  # e.g. a pile too small for a triangle fit
            console.print(f"skipped the {scene} image: {e}")
            continue
        except OSError as e:  # the recording is written: an image is not worth a traceback
            console.print(f"could not write the {scene} image {path}: {e.strerror or e}")
            continue
        out.append(path)
    return out


def log_path(recording: Path) -> Path:
    """The growth log beside ``recording``: ``<recording>.log``."""
    return recording.with_name(recording.name + ".log")


def chain(*callbacks: Callable[[Any], None] | None) -> Callable[[Any], None]:
    """One growth callback calling each of ``callbacks`` (None ones left out) in turn."""
    given = [c for c in callbacks if c is not None]

    def call(event: Any) -> None:
        for c in given:
            c(event)

    return call


def interrupted_text(out: Path) -> str:
    """What an interrupted run left, as read back from the recording (only what is true)."""
    from taichipile.recording import RecordingError, recording_progress

    try:
        progress = recording_progress(out)
    except RecordingError as e:
        return f"interrupted; the recording cannot be read back: {e}"
    if progress is None:
        return f"interrupted before the first grain was kept: nothing was written ({out})"
    return (
        f"interrupted: the {progress[1]} finished grains are in {out}; "
        f"continue with: taichipile grow --out {out} --resume"
    )


def main(argv: Sequence[str] | None = None, prog: str = PROG) -> int:
    """``taichipile grow``: exit 0 grown, 1 the engine stopped, 2 bad input, 130 interrupted."""
    return cli.run(prog, functools.partial(_main, prog=prog), argv)


def _main(argv: Sequence[str] | None, prog: str) -> int:
    parser = build_parser(prog)
    args = parser.parse_args(argv)
    import taichipile as tp
    from taichipile._io import check_output
    from taichipile.outputs import OutputPathError, check_recording, default_recording
    from taichipile.recording import (
        RecordingError,
        RecordingWriteError,
        author_name,
        read_checkpoint,
    )

    if args.resume and args.out is None:
        parser.error("--resume needs --out RECORDING, the run to continue")
    try:
        base = read_checkpoint(args.out).pile.params if args.resume else None
        params = params_from_args(args, base)
    except (ValueError, RecordingError) as e:
        parser.error(str(e))
    from rich.console import Console

    from taichipile.thermo import ThermoLog
    from taichipile.validity import check_arch, check_memory

    console = Console(stderr=True)
    out = args.out or default_recording(params)
    try:  # before anything slow: can the recording be written, is no run on it, and
        # does the machine have the memory?
        cli.output_file(out)
        cli.output_file(log_path(out), "--out's log")
        check_output(out, label=f"--out {out}", suffixes=(".lock", ".log"))
        check_output(log_path(out), label=f"--out's log {log_path(out)}")  # a planted link
        check_recording(out, label=f"--out {out}")
        check_memory(params.growth.n)
        check_arch(args.arch)
        author_name()  # TAICHIPILE_AUTHOR, checked before the growth, not at its first write
    except (cli.UserError, OutputPathError, ValueError) as e:
        parser.error(str(e))
    if out.exists() and not args.resume:
        parser.error(f"{out} exists: pass --resume to continue it, or another --out")
    cli.on_sigterm_raise()
    from taichipile.engine import BackendError, EngineError, init

    try:
        init(arch=args.arch)  # before the live view: Taichi prints its banner here
    except BackendError as e:
        parser.error(str(e))
    view = None if args.quiet else LiveView(params, console)
    thermo = ThermoLog(log_path(out), every=args.log_every, append=args.resume)
    grow = functools.partial(
        tp.grow,
        params,
        recording=out,
        resume=args.resume,
        arch=args.arch,
        author=args.author,
        snapshot_forces=not args.no_snapshot_forces,
    )
    t0 = time.perf_counter()
    try:
        if view is None:
            pile = grow(callback=thermo)
        else:
            with view:
                pile = grow(callback=chain(thermo, view))
    except (KeyboardInterrupt, cli.Terminated):
        # the checkpoint is on disk; a repeated Ctrl-C must not cut the message short
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        console.print(interrupted_text(out), soft_wrap=True)  # one line, any terminal width
        return 130
    except RecordingWriteError as e:  # a full disk: every finished grain is accounted for
        parser.error(f"{e}; once there is room, continue with: {PROG} --out {out} --resume")
    except RecordingError as e:
        parser.error(str(e))
    except ValueError as e:  # parameters, or a state the contact law cannot represent
        parser.error(f"{e} (the grains before it are in {out})" if out.exists() else str(e))
    except EngineError as e:
        print(
            f"{prog}: the engine stopped: {cli.one_line(e)}; grains before it: {out}",
            file=sys.stderr,
        )
        return 1
    seconds = time.perf_counter() - t0
    bad = int((~pile.log["converged"]).sum())
    say = Stdout()
    say(
        f"grew {pile.n} grains in {seconds:.1f} s; {bad} relaxations not converged; "
        f"recording {out}; log {log_path(out)}"
    )
    if not args.no_render:
        try:
            for path in render_images(out, console):
                say(f"wrote {path}")
        except (KeyboardInterrupt, cli.Terminated):  # the pile is safe: say so, in one line
            print(f"{prog}: interrupted while rendering; {out} is complete", file=sys.stderr)
            return 130
    say.flush()
    # everything is done and said: a SIGTERM now (or while the interpreter and Taichi shut
    # down, when Python has put the default action back) must not turn it into 143
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if say.failure is not None:
        print(
            f"{prog}: error: the standard output could not be written ({say.failure}); "
            f"the recording {out} is complete",
            file=sys.stderr,
        )
        return 2
    return 0


class Stdout:
    """print() for the closing report: a standard output that cannot take it (``> /dev/full``)
    is noted once and then set to /dev/null, so that the interpreter's own flush at exit
    does not fail again; a closed pipe (BrokenPipeError) is left to the caller."""

    def __init__(self) -> None:
        self.failure: str | None = None

    def __call__(self, text: str) -> None:
        if self.failure is None:
            self._guarded(lambda: print(text))

    def flush(self) -> None:
        if self.failure is None:
            self._guarded(sys.stdout.flush)

    def _guarded(self, write: Callable[[], Any]) -> None:
        import os

        try:
            write()
        except BrokenPipeError:
            raise
        except OSError as e:
            self.failure = os.strerror(e.errno) if e.errno else str(e)
            with open(os.devnull, "w") as null:
                os.dup2(null.fileno(), sys.stdout.fileno())
