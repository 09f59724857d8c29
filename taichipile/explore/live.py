"""The live-growth mode: one plot of the growing pile, its controls and per-grain charts.

Every browser session gets its own document reading the one shared
:class:`~taichipile.explore.growth_runner.GrowthRunner`; a periodic callback takes the
newest state (coalesced: states published in between are skipped) and streams the new
log rows. The controls act on the shared growth, so every open page sees them. The pile
is one recordings panel: between held states it shows the grains only; where the growth
is paused, and once it has finished, the same plot shows the whole pile with its forces
(scenes, the growth slider, a clicked grain's forces), in place.
"""

from __future__ import annotations

import html

import numpy as np
from bokeh.document import Document
from bokeh.layouts import column, gridplot, row
from bokeh.models import Button, ColumnDataSource, Div, Range1d, Slider
from bokeh.plotting import figure

from . import data
from .growth_runner import LOG_COLUMNS, GrowthRunner, LiveState
from .recordings import PilePanel

REFRESH_MS = 500  # a refresh lays out part of the page again: twice a second is plenty
CHARTS = (
    ("iterations", "iterations per relaxation", "linear"),
    ("residual", "residual max |F|/(m g)", "log"),
    ("slips", "Coulomb slips", "linear"),
    ("tan_phi", "tan \u03c6 (triangle fit)", "linear"),
)
PHASE_WORDS = {
    "starting": "starting",
    "running": "running",
    "pausing": "pausing after the grain in progress",
    "paused": "paused",
    "finished": "finished",
    "stopped": "stopped (checkpointed)",
    "failed": "failed",
}
TITLE_WORDS = {"running": "growing", "pausing": "growing", "starting": "starting"}
ENDED = ("finished", "stopped", "failed")


def chart_range(values: np.ndarray, scale: str) -> tuple[float, float]:
    """(start, end) of a chart's y axis: the finite values (positive ones on a log
    axis) with a margin; (0, 1), or (1e-6, 1) on a log axis, while there are none.

    >>> chart_range(np.array([1.0, np.nan, 3.0]), "linear")
    (0.9, 3.1)
    """
    v = values[np.isfinite(values)]
    if scale == "log":
        v = v[v > 0]
        if not len(v):
            return (1e-6, 1.0)
        return (float(v.min()) / 1.5, float(v.max()) * 1.5)
    if not len(v):
        return (0.0, 1.0)
    pad = 0.05 * (float(v.max() - v.min()) or max(abs(float(v.max())), 1.0))
    return (round(float(v.min()) - pad, 12), round(float(v.max()) + pad, 12))


class LiveView:
    """The page of one session; ``refresh`` pulls the newest state from the runner."""

    def __init__(self, runner: GrowthRunner, doc: Document | None = None):
        self.runner = runner
        self.doc = doc
        self.seen_version = -1
        self.held_shown_at = -1
        self._ranged: dict[str, bool] = {}  # charts whose y range has been set from data
        self.log = ColumnDataSource({k: [] for k in LOG_COLUMNS})
        # tan(phi) is NaN for the first grains: its chart gets the finite rows only
        self.tan_log = ColumnDataSource({"grain": [], "tan_phi": []})
        self.status = Div(text="grains done: 0", width=700, height=20)
        self.pause = Button(label="\u275a\u275a pause", width=100)
        self.resume = Button(label="\u25b6 resume", width=100)
        self.step = Button(label="step one grain", width=130)
        self.delay = Slider(
            start=0.0, end=2.0, step=0.05, value=min(runner.delay, 2.0), title="delay per grain (s)"
        )
        self.pause.on_click(self._on_pause)
        self.resume.on_click(self._on_resume)
        self.step.on_click(self._on_step)
        self.delay.on_change("value", lambda _a, _o, new: runner.set_delay(new))
        self.title = Div(sizing_mode="stretch_width")
        self.panel = PilePanel(None, self._label(), doc)
        charts = []
        n_total = runner.params.growth.n
        for name, label, scale in CHARTS:
            # ranges set from here (chart_range), never NaN: an empty or all-NaN chart
            # made BokehJS warn "could not set initial ranges" on every redraw
            fig = figure(
                width=300,
                height=170,
                y_axis_type=scale,
                title=label,
                x_axis_label="grain",
                x_range=Range1d(0, max(n_total - 1, 1)),
                y_range=Range1d(*chart_range(np.zeros(0), scale)),
            )
            fig.line("grain", name, source=self.tan_log if name == "tan_phi" else self.log)
            charts.append(fig)
        self.charts = charts
        self.layout = column(
            self.title,
            row(self.pause, self.resume, self.step, self.delay),
            self.status,
            row(
                self.panel.layout,
                gridplot(charts, ncols=1, toolbar_location=None),
                sizing_mode="stretch_width",
            ),
            sizing_mode="stretch_width",
        )
        self.refresh()

    def _label(self) -> str:
        return self.runner.recording.name

    def _on_pause(self) -> None:
        self.runner.pause()
        self.refresh()

    def _on_resume(self) -> None:
        self.runner.resume_growth()
        self.refresh()

    def _on_step(self) -> None:
        self.runner.step()
        self.refresh()

    @property
    def held(self) -> PilePanel | None:
        """The panel while it shows the whole pile (held or finished), else None."""
        return None if self.panel.live else self.panel

    def refresh(self) -> None:
        state = self.runner.latest()
        new = self.runner.rows_since(len(self.log.data["grain"]))
        if len(new["grain"]):
            self.log.stream(new)
            ok = np.isfinite(new["tan_phi"])
            if ok.any():
                self.tan_log.stream({"grain": new["grain"][ok], "tan_phi": new["tan_phi"][ok]})
            for fig, (name, _, scale) in zip(self.charts, CHARTS):
                low, high = chart_range(np.asarray(self.log.data[name], float), scale)
                r = fig.y_range
                if low < r.start or high > r.end or not self._ranged.get(name):
                    # with room ahead, so that a growing curve rarely moves its axis
                    if scale == "log":
                        f = max((high / low) ** 0.1, 1.2)
                        r.update(start=low / f, end=high * f)
                    else:
                        pad = 0.1 * (high - low) or 1.0
                        r.update(start=low - pad, end=high + pad)
                    self._ranged[name] = True
        self._show_title(state)
        words = PHASE_WORDS[state.phase]
        if state.phase == "failed":
            words += f": {state.error}"
        status = f"grains done: {state.n_done} of {state.n_total}; {words}"
        if self.status.text != status:
            self.status.text = status
        ended = state.phase in ENDED
        held = state.phase in ("paused", "pausing")
        for widget, off in (
            (self.step, not held),
            (self.pause, ended or held),
            (self.resume, ended or not held),
            (self.delay, ended),
        ):
            if widget.disabled != off:
                widget.disabled = off
        self._show_pile(state)

    def _show_title(self, state: LiveState) -> None:
        m = self.runner.params
        word = TITLE_WORDS.get(state.phase, state.phase)
        resumed = f", resumed at grain {state.resumed_at}" if state.resumed_at else ""
        title = (
            f"<b>{word}</b> N = {m.growth.n}, \u03bc = {m.model.mu:g}, floor "
            f"{m.model.floor}, seed {m.growth.seed}{resumed}; recording <code>"
            f"{html.escape(str(self.runner.recording))}</code> (checkpointed every "
            f"{m.growth.checkpoint_every} grains and on pause)"
        )
        if self.title.text != title:
            self.title.text = title

    def _show_pile(self, state: LiveState) -> None:
        """The whole pile where the growth is held or finished; the grains otherwise."""
        held_now = state.held is not None and state.held_at == state.version
        held_now = held_now and state.phase in ("paused", "finished")
        if held_now:
            if state.held_at != self.held_shown_at:
                self.held_shown_at = state.held_at
                self.seen_version = state.version
                where = "finished" if state.phase == "finished" else "held"
                self.panel.label = f"{self._label()}, {where} at {state.n_done} grains"
                self.panel.show_pile(state.held)
                if not data.has_forces(state.held):
                    self.panel.info.text += "<br>positions only (the growth gave no forces)"
            return
        if state.version != self.seen_version or not self.panel.live:
            self.seen_version = state.version
            self.held_shown_at = -1
            self.panel.show_positions(
                state.x,
                state.radius,
                state.large,
                f"<b>{html.escape(self._label())}</b>: growing",
            )


def live_document(doc: Document, runner: GrowthRunner) -> LiveView:
    """Fill ``doc`` with the live-growth page of ``runner``."""
    view = LiveView(runner, doc)
    doc.title = "taichipile explore: live growth"
    doc.add_root(view.layout)
    doc.add_periodic_callback(view.refresh, REFRESH_MS)
    return view
