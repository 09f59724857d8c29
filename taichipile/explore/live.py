"""The live-growth mode: the growing pile, its controls and its per-grain charts.

Every browser session gets its own document reading the one shared
:class:`~taichipile.explore.growth_runner.GrowthRunner`; a periodic callback takes the
newest state (coalesced: states published in between are skipped) and streams the new
log rows. The controls act on the shared growth, so every open page sees them. Where the
growth is paused, the whole pile at that grain is shown below in a recordings panel
(chains, Psi, a clicked grain's forces), as far as the growth's events give forces.
"""

from __future__ import annotations

import numpy as np
from bokeh.document import Document
from bokeh.layouts import column, gridplot, row
from bokeh.models import Button, ColumnDataSource, DataRange1d, Div, Slider
from bokeh.plotting import figure

from . import data
from .growth_runner import LOG_COLUMNS, GrowthRunner, LiveState
from .recordings import LARGE_COLOUR, SMALL_COLOUR, PilePanel

REFRESH_MS = 250
CHARTS = (
    ("iterations", "iterations per relaxation", "linear"),
    ("residual", "residual max |F|/(m g)", "log"),
    ("slips", "Coulomb slips", "linear"),
    ("tan_phi", "tan \u03c6 (triangle fit)", "linear"),
)


class LiveView:
    """The page of one session; ``refresh`` pulls the newest state from the runner."""

    def __init__(self, runner: GrowthRunner, doc: Document | None = None):
        self.runner = runner
        self.doc = doc
        self.seen_version = -1
        self.held: PilePanel | None = None
        self.held_shown_at = -1
        self.grains = ColumnDataSource({"x": [], "y": [], "radius": [], "colour": []})
        self.log = ColumnDataSource({k: [] for k in LOG_COLUMNS})
        self.status = Div(text="grains done: 0", width=700)
        self.pause = Button(label="\u275a\u275a pause", width=100)
        self.resume = Button(label="\u25b6 resume", width=100)
        self.step = Button(label="step one grain", width=130)
        self.delay = Slider(
            start=0.0, end=2.0, step=0.05, value=runner.delay, title="delay per grain (s)"
        )
        self.pause.on_click(self._on_pause)
        self.resume.on_click(self._on_resume)
        self.step.on_click(self._on_step)
        self.delay.on_change("value", lambda _a, _o, new: runner.set_delay(new))
        self.held_note = Div(width=900)
        m = runner.params
        self.title = Div(
            text=(
                f"<b>growing</b> N = {m.growth.n}, \u03bc = {m.model.mu:g}, floor "
                f"{m.model.floor}, seed {m.growth.seed}; recording <code>{runner.recording}"
                f"</code> (checkpointed every {m.growth.checkpoint_every} grains)"
            ),
            width=900,
        )
        self.pile_fig = figure(
            width=620,
            height=420,
            match_aspect=True,
            x_range=DataRange1d(),
            y_range=DataRange1d(),
            tools="pan,wheel_zoom,box_zoom,reset,save",
            x_axis_label="x / \u03bb",
            y_axis_label="y / \u03bb",
        )
        self.pile_fig.hspan(y=[0], line_color="#4d4d4d")
        self.pile_fig.circle(
            x="x",
            y="y",
            radius="radius",
            source=self.grains,
            fill_color="colour",
            line_color="#404040",
            line_width=0.3,
        )
        charts = []
        for name, label, scale in CHARTS:
            fig = figure(
                width=300, height=170, y_axis_type=scale, title=label, x_axis_label="grain"
            )
            fig.line("grain", name, source=self.log)
            charts.append(fig)
        self.charts = charts
        self.layout = column(
            self.title,
            row(self.pause, self.resume, self.step, self.delay),
            self.status,
            row(self.pile_fig, gridplot(charts, ncols=2, toolbar_location=None)),
            self.held_note,
        )
        self.refresh()

    def _on_pause(self) -> None:
        self.runner.pause()
        self.refresh()

    def _on_resume(self) -> None:
        self.runner.resume_growth()
        self.refresh()

    def _on_step(self) -> None:
        self.runner.step()
        self.refresh()

    def refresh(self) -> None:
        state = self.runner.latest()
        if state.version != self.seen_version:
            self.seen_version = state.version
            self.grains.data = {
                "x": state.x[:, 0],
                "y": state.x[:, 1],
                "radius": state.radius,
                "colour": np.where(state.large, LARGE_COLOUR, SMALL_COLOUR),
            }
        new = self.runner.rows_since(len(self.log.data["grain"]))
        if len(new["grain"]):
            self.log.stream(new)
        words = {
            "starting": "starting",
            "running": "running",
            "pausing": "pausing after the grain in progress",
            "paused": "paused",
            "finished": "finished",
            "stopped": "stopped (checkpointed)",
            "failed": f"failed: {state.error}",
        }
        self.status.text = f"grains done: {state.n_done} of {state.n_total}; {words[state.phase]}"
        self.step.disabled = state.phase not in ("paused", "pausing")
        self._show_held(state)

    def _show_held(self, state: LiveState) -> None:
        """The whole pile where the growth is held, in a panel under the charts."""
        held_now = state.phase == "paused" and state.held is not None
        held_now = held_now and state.held_at == state.version
        if self.held is not None:
            self.held.layout.visible = held_now
        if not held_now:
            self.held_note.text = ""
            return
        if state.held_at != self.held_shown_at:
            self.held_shown_at = state.held_at
            label = f"held after grain {state.n_done}"
            if self.held is None:
                self.held = PilePanel(state.held, label, self.doc)
                self.layout.children.append(self.held.layout)
            else:
                self.held.label = label
                self.held.show_pile(state.held)
        self.held_note.text = (
            f"<b>the pile where the growth is held</b> ({state.n_done} grains): "
            + (
                "click a grain for its forces"
                if data.has_forces(state.held)
                else "positions only (this growth's events give no pile with forces)"
            )
        )


def live_document(doc: Document, runner: GrowthRunner) -> LiveView:
    """Fill ``doc`` with the live-growth page of ``runner``."""
    view = LiveView(runner, doc)
    doc.title = "taichipile explore: growing"
    doc.add_root(view.layout)
    doc.add_periodic_callback(view.refresh, REFRESH_MS)
    return view
