"""The watch mode: follow a recording that another process replaces atomically.

``grow`` writes every checkpoint to a temporary file and renames it over the recording,
so a changed file is always whole: on a change (size, mtime or inode) the page re-reads
it and shows the new state. A file that cannot be read is named on the page and in the
terminal, and the last good state stays on show. A file not there yet (``grow`` was
just started and has not checkpointed) is waited for, with a line on the page.
"""

from __future__ import annotations

import html
import os
import sys
import time
from pathlib import Path

from bokeh.document import Document
from bokeh.layouts import column
from bokeh.models import Div

from ..pile import load
from .recordings import PilePanel

POLL_MS = 1000


def file_stamp(path: Path) -> tuple[int, int, int] | None:
    """What changes when the file is replaced or rewritten; None when it is absent."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_ino, st.st_size, st.st_mtime_ns)


class WatchView:
    """A recordings panel that re-reads its file on every change."""

    def __init__(self, path: Path, doc: Document | None = None):
        self.path = path
        self.doc = doc
        self.stamp: tuple[int, int, int] | None = None
        self.status = Div(sizing_mode="stretch_width")
        self.panel: PilePanel | None = None
        self.layout = column(self.status, sizing_mode="stretch_width")
        self.poll()

    def poll(self) -> None:
        """Re-read the recording if it changed since the last look."""
        stamp = file_stamp(self.path)
        if stamp == self.stamp and self.panel is not None:
            return
        self.stamp = stamp
        if stamp is None:
            kept = "; showing the last state read" if self.panel is not None else ""
            self.status.text = (
                f"waiting for <code>{html.escape(str(self.path))}</code> to appear (a grow "
                f"run writes it at its first checkpoint){kept}"
            )
            return
        try:
            pile = load(self.path)
        except (OSError, ValueError, KeyError) as e:
            self._say_unreadable(e)
            return
        if self.panel is None:
            self.panel = PilePanel(pile, self.path.name, self.doc)
            self.layout.children.append(self.panel.layout)
        else:
            self.panel.show_pile(pile)
        self.status.text = (
            f"following <code>{html.escape(str(self.path))}</code>: {pile.n} of "
            f"{pile.params.growth.n} grains, read at {time.strftime('%H:%M:%S')}"
        )

    def _say_unreadable(self, e: BaseException) -> None:
        msg = " ".join(str(e).split()) or type(e).__name__
        if not msg.startswith(str(self.path)):
            msg = f"{self.path}: {msg}"
        kept = "; showing the last state read" if self.panel is not None else ""
        self.status.text = (
            f"<b style='color:#b00'>cannot read the recording: {html.escape(msg)}</b>{kept}"
        )
        print(f"explore: cannot read the recording: {msg}", file=sys.stderr, flush=True)


def watch_document(doc: Document, path: Path) -> WatchView:
    """Fill ``doc`` with the watch page of ``path``."""
    view = WatchView(path, doc)
    doc.title = f"taichipile explore: watching {path.name}"
    doc.add_root(view.layout)
    doc.add_periodic_callback(view.poll, POLL_MS)
    return view
