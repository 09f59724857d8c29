"""Start the explorer's Bokeh server on 127.0.0.1 in one of its three modes.

Owns the server's life: what is checked before it binds (recordings readable, growth
parameters valid, the port free), the documents each browser session gets, and a clean
stop (Ctrl-C or SIGTERM stops the growth after its checkpoint, then the server).
"""

from __future__ import annotations

import math
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

from bokeh.application import Application
from bokeh.application.handlers.function import FunctionHandler
from bokeh.document import Document
from bokeh.server.server import Server

from ..outputs import check_recording
from ..params import Params
from ..pile import Pile, load
from .growth_runner import GrowthRunner
from .live import live_document
from .recordings import recordings_document
from .watch import watch_document

DEFAULT_PORT = 5006
MAX_DELAY = 3600.0  # seconds per grain: beyond an hour a grain is not "slowed down"
LOCAL = "127.0.0.1"


class ExploreError(ValueError):
    """A user error the command reports in one line (exit status 2)."""


def read_recordings(paths: Sequence[str | Path]) -> list[Pile]:
    """Every recording read once, before the server starts (RecordingError names the file)."""
    return [load(p) for p in paths]


def unique_labels(paths: Sequence[Path]) -> list[str]:
    """File names, or the full paths where two names are the same."""
    names = [p.name for p in paths]
    return names if len(set(names)) == len(names) else [str(p) for p in paths]


# BokehJS bundles the pages never use (no TeX anywhere, no WebGL output): left out of
# every page, 2 MB of the 4 MB of JavaScript a first load would fetch
UNUSED_BUNDLES = ("bokeh-mathjax", "bokeh-gl")


def _lean_resources(server: Server) -> None:
    """Serve pages without UNUSED_BUNDLES (Bokeh's server page would load them all)."""
    tornado = server._tornado
    full = tornado.resources

    def resources(absolute_url=None):
        r = full(absolute_url)
        return r.clone(components=[c for c in r.components if c not in UNUSED_BUNDLES])

    tornado.resources = resources


def make_server(make_document: Callable[[Document], None], port: int, address: str) -> Server:
    """A Bokeh server of one page at ``/``, bound to ``address:port`` only."""
    try:
        server = Server(
            {"/": Application(FunctionHandler(make_document))},
            address=address,
            port=port,
            allow_websocket_origin=[f"{address}:{port}", f"localhost:{port}"],
            num_procs=1,
        )
    except OSError as e:
        raise ExploreError(
            f"cannot listen on {address}:{port} ({e.strerror or e}): "
            "is another server using it? pass --port"
        ) from None
    _lean_resources(server)
    return server


def serve(
    recordings: Sequence[str | Path] = (),
    *,
    grow: Params | None = None,
    out: str | Path | None = None,
    resume: bool = False,
    arch: str = "cpu",
    delay: float = 0.0,
    start_paused: bool = False,
    watch: str | Path | None = None,
    port: int = DEFAULT_PORT,
    address: str = LOCAL,
    open_browser: bool = False,
    announce: Callable[[str], None] | None = None,
) -> None:
    """Serve the explorer until Ctrl-C (or SIGTERM); exactly one mode:

    * ``recordings``: paths of recordings, shown side by side;
    * ``grow=Params(...)``, ``out``: grow that pile beside the page into recording ``out``
      (``resume=True`` continues it), ``delay`` seconds after each grain,
      ``start_paused`` to hold it after its first grain until the page resumes it;
    * ``watch``: a recording that another process replaces, followed as it changes.

    ``announce`` gets the line with the address (default: printed to stdout).
    """
    modes = [bool(recordings), grow is not None, watch is not None]
    if sum(modes) != 1:
        raise ExploreError("give exactly one of: recordings, grow=Params(...), watch=PATH")
    runner = None
    if recordings:
        paths = [Path(p) for p in recordings]
        piles = read_recordings(paths)
        labels = unique_labels(paths)

        def make_document(doc: Document) -> None:
            recordings_document(doc, piles, labels)

        what = "recordings " + ", ".join(labels)
    elif watch is not None:
        path = Path(watch)
        if path.exists():  # an unreadable file is an error before the server starts
            load(path)  # (a missing one is waited for: grow creates it at its checkpoint)

        def make_document(doc: Document) -> None:
            watch_document(doc, path)

        what = f"watching {path}"
    else:
        if out is None:
            raise ExploreError("growing needs a recording path (out=...)")
        out = Path(out)
        if not math.isfinite(delay) or not 0 <= delay <= MAX_DELAY:
            raise ExploreError(f"--delay {delay}: must be a number of seconds in 0..{MAX_DELAY:g}")
        if out.exists() and not resume:
            raise ExploreError(f"{out} exists: pass --resume to continue it, or another --out")
        if resume and not out.exists():
            raise ExploreError(f"{out}: no such file to resume")
        check_recording(out, f"--out {out}")  # writable and not in use, as grow checks
        runner = GrowthRunner(grow, out, resume=resume, arch=arch, delay=delay, paused=start_paused)

        def make_document(doc: Document) -> None:
            live_document(doc, runner)

        start = runner.latest().n_done
        what = (
            f"resuming {out} at grain {start} of {grow.growth.n}"
            if resume
            else f"growing {grow.growth.n} grains into {out}"
        )
    server = make_server(make_document, port, address)
    url = f"http://{address}:{port}/"
    (announce or (lambda line: print(line, flush=True)))(
        f"taichipile explore: {what} on {url} (Ctrl-C to stop)"
    )
    _serve_until_stopped(server, runner, url if open_browser else None)


def _serve_until_stopped(server: Server, runner: GrowthRunner | None, show: str | None) -> None:
    loop = server.io_loop

    def on_term(signum, frame):
        loop.add_callback_from_signal(loop.stop)

    main = threading.current_thread() is threading.main_thread()  # signals need it
    previous = signal.signal(signal.SIGTERM, on_term) if main else None
    server.start()
    if runner is not None:
        runner.start()
    if show is not None:
        loop.add_callback(lambda: server.show("/"))
    try:
        loop.start()
    except KeyboardInterrupt:
        pass
    finally:
        if main:
            signal.signal(signal.SIGTERM, previous)
        if runner is not None:
            runner.stop()
            state = runner.latest()
            line = (
                f"explore: the growth had failed ({state.error})"
                if state.phase == "failed"
                else f"explore: growth stopped; every finished grain is in {runner.recording}"
            )
            print(line, file=sys.stderr, flush=True)
        server.stop()
