"""Start the explorer's Bokeh server on 127.0.0.1 in one of its three modes.

Owns the server's life: what is checked before it binds (recordings readable, growth
parameters valid, the port free), the documents each browser session gets, and a clean
stop (Ctrl-C or SIGTERM stops the growth after its checkpoint, then the server).
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

from bokeh.application import Application
from bokeh.application.handlers.function import FunctionHandler
from bokeh.document import Document
from bokeh.server.server import Server

from ..params import Params
from ..pile import Pile, load
from .growth_runner import GrowthRunner
from .live import live_document
from .recordings import recordings_document
from .watch import watch_document

DEFAULT_PORT = 5006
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


def make_server(make_document: Callable[[Document], None], port: int, address: str) -> Server:
    """A Bokeh server of one page at ``/``, bound to ``address:port`` only."""
    try:
        return Server(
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


def serve(
    recordings: Sequence[str | Path] = (),
    *,
    grow: Params | None = None,
    out: str | Path | None = None,
    resume: bool = False,
    arch: str = "cpu",
    delay: float = 0.0,
    watch: str | Path | None = None,
    port: int = DEFAULT_PORT,
    address: str = LOCAL,
    open_browser: bool = False,
    announce: Callable[[str], None] | None = None,
) -> None:
    """Serve the explorer until Ctrl-C (or SIGTERM); exactly one mode:

    * ``recordings``: paths of recordings, shown side by side;
    * ``grow=Params(...)``, ``out``: grow that pile beside the page into recording ``out``
      (``resume=True`` continues it), ``delay`` seconds after each grain;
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
        load(path)  # a missing or unreadable file is an error before the server starts

        def make_document(doc: Document) -> None:
            watch_document(doc, path)

        what = f"watching {path}"
    else:
        if out is None:
            raise ExploreError("growing needs a recording path (out=...)")
        out = Path(out)
        if out.exists() and not resume:
            raise ExploreError(f"{out} exists: pass --resume to continue it, or another --out")
        if resume and not out.exists():
            raise ExploreError(f"{out}: no such file to resume")
        runner = GrowthRunner(grow, out, resume=resume, arch=arch, delay=delay)

        def make_document(doc: Document) -> None:
            live_document(doc, runner)

        what = f"growing {grow.growth.n} grains into {out}"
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
            print(
                f"explore: growth stopped; every finished grain is in {runner.recording}",
                file=sys.stderr,
                flush=True,
            )
        server.stop()
