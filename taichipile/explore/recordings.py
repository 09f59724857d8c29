"""The recordings mode: one panel per recording, side by side, on shared scales.

A panel (:class:`PilePanel`) holds a growth slider with play, a scene selector (pile by
size or by pressure, force chains with a threshold slider, Psi directions coloured by Y),
the base pressure in a plot linked to the pile's x axis, hover on a grain (id, radius,
pressure) and, on a click, that grain's partners outlined, its forces drawn as arrows
and listed in a table with its floor and net force (both tables download as CSV). Every
snapshot has its forces where the recording kept them (see :mod:`.data`). Watch mode and
live growth reuse the panel: ``show_pile`` hands it a new version of the pile and keeps
what the user set (scene, threshold, the clicked grain, the slider where it was moved).

Side by side (:class:`RecordingsView`), the panels share their axes, their colour
scales and chain widths; their sliders move together by grain count; one chart overlays
the base pressure of every panel and another tan(phi) against the grain count.

The numbers come from :mod:`taichipile.explore.data`; this module only lays them out.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from bokeh.document import Document
from bokeh.layouts import column, row
from bokeh.models import (
    Arrow,
    Button,
    ColorBar,
    ColumnDataSource,
    CustomJS,
    DataRange1d,
    DataTable,
    Div,
    HoverTool,
    LinearColorMapper,
    NumberFormatter,
    RadioButtonGroup,
    Slider,
    TableColumn,
    TapTool,
    VeeHead,
)
from bokeh.palettes import Category10_10, RdBu11, Viridis256
from bokeh.plotting import figure
from bokeh.transform import transform

from ..pile import Pile
from . import data

SCENES = ("pile: size", "pile: pressure", "force chains", "\u03a8 directions")
SIZE, PRESSURE, CHAINS, PSI = range(len(SCENES))
SMALL_COLOUR, LARGE_COLOUR = "#d9b370", "#8c592b"  # the scenes' SMALL/LARGE_COLOUR
BLUE_TO_RED = RdBu11  # diverging, Bokeh orders it dark blue to dark red: Y < 1 blue
WEAK_COLOUR = "#8a8a8a"  # weak chain links: visible on the pale grains, below the strong
PLAY_PERIOD_MS = 600
LIVE_SIZE = (760, 380)  # px of a growing pile's plot
ASPECT_RANGE = (1.4, 4.0)  # the pile plot's width / height: it fills the window's width
SCENE_ALPHA = {CHAINS: 0.3, PSI: 0.12}  # grains fade where segments are drawn over them
SCENE_NOTES = (
    "grains by size: small light, large dark",
    "grains coloured by pressure P = trace/2 of the grain's contact stress (an.grain_stress)",
    "strong contacts |f| \u2265 the threshold in black (width \u221d |f|, floor links "
    "included), weaker ones in grey",
    "\u03a8: the major principal axis in each plaquette (an.stress_field), coloured by "
    "Y = R/(P sin \u03c6): blue below 1, red above",
)
NO_FORCES = (
    "positions only here: this recording kept no forces for its snapshots, so pressure, "
    "chains and \u03a8 are known for its final state (the slider's end) only"
)
DOWNLOAD_JS = """
const cols = source.columns();
const lines = [header, cols.join(',')];
const n = source.get_length() ?? 0;
for (let r = 0; r < n; r++) lines.push(cols.map((c) => String(source.data[c][r])).join(','));
const blob = new Blob([lines.join('\\n') + '\\n'], {type: 'text/csv'});
const a = document.createElement('a');
a.href = URL.createObjectURL(blob);
a.download = filename;
document.body.appendChild(a);
a.click();
a.remove();
"""


def _empty(*names: str) -> dict[str, list]:
    return {k: [] for k in names}


def _viridis(values: np.ndarray, low: float, high: float) -> list[str]:
    """Hex colours of Viridis256 for values on [low, high] (grey where NaN)."""
    span = max(high - low, 1e-300)
    idx = np.clip(np.nan_to_num((values - low) / span * 255), 0, 255)
    return [Viridis256[int(k)] if np.isfinite(v) else "#bbbbbb" for k, v in zip(idx, values)]


def pile_aspect(pile: Pile) -> float:
    """Width / height of the pile plot: the pile's own (its bounding box with a margin),
    within ASPECT_RANGE, so that the pile fills the plot rather than a corner of it
    (equal scales on x and y extend the shorter side to the plot's shape)."""
    if pile.n == 0:
        return 3.0
    width = float(np.ptp(pile.x[:, 0]) + 2 * pile.radius.max()) + 4.0
    top = float(np.max(pile.x[:, 1] + pile.radius)) + 3.0
    return float(np.clip(width / top, *ASPECT_RANGE))


def _set_text(div: Div, text: str) -> None:
    """Set a Div's text only when it changes (each change lays the page out again)."""
    if div.text != text:
        div.text = text


@dataclass
class Scales:
    """The colour scales and chain widths panels share (one per page side by side)."""

    pressure: LinearColorMapper = field(
        default_factory=lambda: LinearColorMapper(palette=Viridis256, low=0, high=1)
    )
    y: LinearColorMapper = field(
        default_factory=lambda: LinearColorMapper(palette=BLUE_TO_RED, low=0, high=2)
    )
    fmax: float = 1.0  # m g: the force drawn widest
    base_y: DataRange1d = field(default_factory=lambda: DataRange1d(start=0))
    fixed: bool = False  # set by the view from every pile: a panel does not change them


def scales_for(piles: Sequence[Pile]) -> Scales:
    """One set of scales wide enough for every pile's final state."""
    s = Scales(fixed=True)
    pressures, forces, ys = [], [], []
    for p in piles:
        fr = data.frames(p)[-1]
        if not fr.forces:
            continue
        P = data.grain_columns(p, fr)["pressure"]
        pressures.append(P[np.isfinite(P)])
        forces.append(data.contact_forces(p) / data.weight_unit(p))
        psi = data.psi_segments(p)
        if psi is not None:
            ys.append(np.asarray(psi["Y"], float))
    allp = np.concatenate(pressures) if pressures else np.zeros(0)
    s.pressure.update(
        low=float(allp.min()) if len(allp) else 0.0, high=float(allp.max()) if len(allp) else 1.0
    )
    allf = np.concatenate(forces) if forces else np.zeros(0)
    s.fmax = float(allf.max()) if len(allf) else 1.0
    half = data.y_scale_half_width(np.concatenate(ys) if ys else np.zeros(0))
    s.y.update(low=1 - half, high=1 + half)
    return s


@dataclass
class FrameView:
    """What one slider position shows, computed once: its pile, grain columns and base
    pressure; the spanning threshold and the Psi segments when first asked for (the
    costly ones: the page only computes what its scene shows)."""

    frame: data.Frame
    pile: Pile
    columns: dict
    base: dict | None
    _lazy: dict = field(default_factory=dict)

    @property
    def f_star(self) -> float | None:
        if "f_star" not in self._lazy:
            forces = self.frame.forces
            self._lazy["f_star"] = data.spanning_threshold_mg(self.pile) if forces else None
        return self._lazy["f_star"]

    @property
    def psi(self) -> dict | None:
        if "psi" not in self._lazy:
            self._lazy["psi"] = data.psi_segments(self.pile) if self.frame.forces else None
        return self._lazy["psi"]


def _frame_view(pile: Pile, frame: data.Frame) -> FrameView:
    fp = data.frame_pile(pile, frame)
    return FrameView(
        frame=frame,
        pile=fp,
        columns=data.grain_columns(fp, frame),
        base=data.base_pressure_columns(fp) if frame.forces else None,
    )


class PilePanel:
    """Everything shown for one recording; ``show_pile`` replaces the pile (watch mode,
    live growth) and keeps the user's settings; ``show_positions`` shows grains only
    (a growing pile between its held states)."""

    def __init__(
        self,
        pile: Pile | None,
        label: str,
        doc: Document | None = None,
        x_range: DataRange1d | None = None,
        y_range: DataRange1d | None = None,
        scales: Scales | None = None,
        on_frame: Callable[[PilePanel], None] | None = None,
    ):
        self.doc = doc
        self.label = label
        self.scales = scales or Scales()
        self.on_frame = on_frame  # called after the user moves the slider
        self._play_callback = None
        self._quiet = 0  # > 0 while the panel sets its own widgets
        self.user_threshold: float | None = None  # the threshold the user chose, if any
        self.selected_grain: int | None = None
        self.live = False  # showing positions only, from show_positions
        self.grains = ColumnDataSource(
            _empty("id", "x", "y", "radius", "size", "pressure", "pressure_text", "colour")
        )
        self.strong = ColumnDataSource(_empty("x0", "y0", "x1", "y1", "i", "j", "force", "width"))
        self.weak = ColumnDataSource(_empty("x0", "y0", "x1", "y1", "i", "j", "force"))
        self.strong_floor = ColumnDataSource(_empty("x0", "y0", "x1", "y1", "i", "force", "width"))
        self.psi = ColumnDataSource(_empty("x0", "y0", "x1", "y1", "Y", "psi"))
        self.base = ColumnDataSource(_empty("x", "p"))
        self.partners = ColumnDataSource(_empty("x", "y", "radius"))
        self.arrows = ColumnDataSource(_empty("x0", "y0", "x1", "y1", "force"))
        self.contacts = ColumnDataSource(
            _empty("partner", "f_n", "f_t", "mobilisation", "overlap", "fx", "fy")
        )
        self.per_grain = ColumnDataSource(_empty("id"))
        self.title = Div(sizing_mode="stretch_width")
        self.frame_label = Div(text="snapshot", width=260, height=20)  # fixed: no relayout
        self.slider = Slider(
            start=0, end=1, value=0, step=1, title=None, show_value=False, width=360
        )
        self.play = Button(label="\u25b6 play", width=90)
        self.scene = RadioButtonGroup(labels=list(SCENES), active=SIZE)
        self.threshold = Slider(
            start=0, end=1, value=0, step=0.01, title="chain threshold |f| / (m g)", width=360
        )
        self.info = Div(sizing_mode="stretch_width")
        self.selection = Div(sizing_mode="stretch_width", text="click a grain for its forces")
        self.table = DataTable(
            source=self.contacts,
            columns=self._table_columns(),
            sizing_mode="stretch_width",
            height=160,
            index_position=None,
            reorderable=False,
        )
        self.download_grain = self._download_button(
            "\u2913 clicked grain (CSV)", self.contacts, "grain.csv"
        )
        self.download_pile = self._download_button(
            "\u2913 every grain (CSV)", self.per_grain, "grains.csv"
        )
        self.pile_fig = self._pile_figure(x_range or DataRange1d(), y_range or DataRange1d())
        if pile is not None:
            self.pile_fig.aspect_ratio = pile_aspect(pile)
        else:  # a live pile: a fixed size (its changes then never lay the page out again)
            self.pile_fig.update(sizing_mode="fixed", width=LIVE_SIZE[0], height=LIVE_SIZE[1])
        self.base_fig = self._base_figure()
        self.slider.on_change("value", lambda _a, _o, _n: self._on_slider())
        self.scene.on_change("active", lambda _a, _o, _n: self._show_scene())
        self.threshold.on_change("value", lambda _a, _o, _n: self._on_threshold())
        self.grains.selected.on_change("indices", lambda _a, _o, _n: self._on_pick())
        self.play.on_click(self._toggle_play)
        self.layout = column(
            self.title,
            row(self.play, self.slider, self.frame_label),
            self.scene,
            self.threshold,
            self.pile_fig,
            self.info,
            self.base_fig,
            self.selection,
            self.table,
            row(self.download_grain, self.download_pile),
            sizing_mode="stretch_width",
        )
        if pile is not None:
            self.show_pile(pile)
        else:  # a growth not yet started: show_positions or show_pile comes next
            self.live = True
            # an invisible frame around the first grains, so that the plot's ranges are
            # set before there is a grain (else BokehJS warns on every redraw)
            self.pile_fig.scatter(x=[-8.0, 8.0], y=[0.0, 8.0], alpha=0, size=1)

    # ------------------------------------------------------------------ construction

    @staticmethod
    def _table_columns() -> list[TableColumn]:
        fmt = NumberFormatter(format="0.0000")
        names = (
            ("partner", "partner", None),
            ("f_n", "f_n / mg", fmt),
            ("f_t", "f_t / mg", fmt),
            ("mobilisation", "|f_t|/(\u03bc f_n)", fmt),
            ("overlap", "overlap / \u03bb", NumberFormatter(format="0.00000")),
            ("fx", "fx / mg", fmt),
            ("fy", "fy / mg", fmt),
        )
        return [
            TableColumn(field=f, title=t, **({"formatter": m} if m is not None else {}))
            for f, t, m in names
        ]

    def _download_button(self, label: str, source: ColumnDataSource, name: str) -> Button:
        button = Button(label=label, width=190)
        button.js_on_click(
            CustomJS(
                args={"source": source, "filename": name, "header": f"# {self.label}"},
                code=DOWNLOAD_JS,
            )
        )
        return button

    def _pile_figure(self, x_range: DataRange1d, y_range: DataRange1d):
        fig = figure(
            sizing_mode="scale_width",
            match_aspect=True,
            x_range=x_range,
            y_range=y_range,
            tools="pan,wheel_zoom,box_zoom,reset,save",
            x_axis_label="x / \u03bb",
            y_axis_label="y / \u03bb",
        )
        fig.hspan(y=[0], line_color="#4d4d4d", line_width=1)
        self.grain_renderer = fig.circle(
            x="x",
            y="y",
            radius="radius",
            source=self.grains,
            fill_color="colour",
            line_color="#404040",
            line_width=0.3,
            selection_line_color="red",
            selection_line_width=2,
        )
        self.weak_renderer = fig.segment(
            "x0", "y0", "x1", "y1", source=self.weak, line_color=WEAK_COLOUR, line_width=1.0
        )
        self.strong_renderer = fig.segment(
            "x0", "y0", "x1", "y1", source=self.strong, line_color="black", line_width="width"
        )
        fig.segment(
            "x0", "y0", "x1", "y1", source=self.strong_floor, line_color="black", line_width="width"
        )
        self.psi_renderer = fig.segment(
            "x0",
            "y0",
            "x1",
            "y1",
            source=self.psi,
            line_width=3,
            line_color=transform("Y", self.scales.y),
        )
        fig.circle(
            x="x",
            y="y",
            radius="radius",
            source=self.partners,
            fill_alpha=0,
            line_color="#d62728",
            line_width=2,
        )
        fig.add_layout(
            Arrow(
                end=VeeHead(size=8, fill_color="#1f4fd6", line_color="#1f4fd6"),
                x_start="x0",
                y_start="y0",
                x_end="x1",
                y_end="y1",
                source=self.arrows,
                line_color="#1f4fd6",
                line_width=2,
            )
        )
        self.pressure_bar = ColorBar(color_mapper=self.scales.pressure, title="P / (m g/\u03bb)")
        self.y_bar = ColorBar(color_mapper=self.scales.y, title="Y = R/(P sin \u03c6)")
        fig.add_layout(self.pressure_bar, "right")
        fig.add_layout(self.y_bar, "right")
        fig.add_tools(
            HoverTool(
                renderers=[self.grain_renderer],
                tooltips=[
                    ("grain", "@id"),
                    ("radius", "@radius{0.00} \u03bb"),
                    ("pressure", "@pressure_text"),
                ],
            ),
            TapTool(renderers=[self.grain_renderer]),
        )
        return fig

    def _base_figure(self):
        fig = figure(
            height=170,
            sizing_mode="stretch_width",
            x_range=self.pile_fig.x_range,
            y_range=self.scales.base_y,
            tools="pan,wheel_zoom,reset",
            x_axis_label="x / \u03bb",
            y_axis_label="p / (M g / 2 x_max)",
            title="base pressure (an.base_pressure, cells of 4 \u03bb)",
        )
        fig.line("x", "p", source=self.base)
        fig.scatter("x", "p", source=self.base, size=4)
        fig.hspan(y=[1.0], line_color="#999999", line_dash="dotted")
        return fig

    # ------------------------------------------------------------------ state

    def show_pile(self, pile: Pile) -> None:
        """Show ``pile``; the scene, the threshold the user chose, the clicked grain and
        a slider the user moved off the end carry over (watch mode, live growth)."""
        self._cleared = False
        old_frames = getattr(self, "frames", None)
        at_end = old_frames is None or self.live or int(self.slider.value) >= len(old_frames) - 1
        self.live = False
        self.pile = pile
        self.frames = data.frames(pile)
        self._views: dict[int, FrameView] = {}
        self.unit = data.weight_unit(pile)
        forces = data.contact_forces(pile) / self.unit
        if not self.scales.fixed:
            self.scales.fmax = float(forces.max()) if len(forces) else 1.0
            final = self.view_of(len(self.frames) - 1)
            P = final.columns["pressure"]
            finite = P[np.isfinite(P)]
            if len(finite):
                self.scales.pressure.update(low=float(finite.min()), high=float(finite.max()))
            self._y_scaled = False  # set from the final state's Psi when first shown
        m, g = pile.params.model, pile.params.growth
        self._head = (
            f"<b>{self.label}</b>: N = {pile.n} of {g.n}, \u03bc = {m.mu:g}, "
            f"floor {m.floor}, seed {g.seed}"
        )
        last = len(self.frames) - 1
        k = last if at_end else min(int(self.slider.value), last)
        self._quiet += 1
        try:
            self.slider.update(start=0, end=max(last, 1), disabled=last == 0, visible=True)
            self.slider.value = k
        finally:
            self._quiet -= 1
        self._show_frame()

    def show_positions(self, x: np.ndarray, radius: np.ndarray, large: np.ndarray, note: str):
        """Grains only, no forces (a growing pile): the overlays wait for ``show_pile``.
        Called several times a second: it sends only what changed (a text or an empty
        source sent again makes BokehJS lay the page out again)."""
        n = len(radius)
        self.grains.data = {
            "id": np.arange(n),
            "x": x[:, 0],
            "y": x[:, 1],
            "radius": radius,
            "size": np.where(large, "large", "small"),
            "pressure": np.full(n, np.nan),
            "pressure_text": np.array(["known once the growth is held"] * n, dtype=object),
            "colour": np.where(large, LARGE_COLOUR, SMALL_COLOUR),
        }
        if not self.live or not getattr(self, "_cleared", False):
            sources = (self.strong, self.weak, self.strong_floor, self.psi, self.base)
            for source in (*sources, self.partners, self.arrows, self.contacts):
                source.data = _empty(*source.data)
            self.selection.text = "a clicked grain's forces: pause the growth"
            self.slider.visible = False
            self.info.text = (
                "pressure, chains, \u03a8 and a clicked grain's forces: pause the growth"
            )
            self._cleared = True
        self.live = True
        _set_text(self.title, note)
        _set_text(self.frame_label, f"{n} grains")

    def view_of(self, k: int) -> FrameView:
        if k not in self._views:
            self._views[k] = _frame_view(self.pile, self.frames[k])
        return self._views[k]

    @property
    def frame(self) -> data.Frame:
        return self.frames[min(int(self.slider.value), len(self.frames) - 1)]

    @property
    def current(self) -> FrameView:
        return self.view_of(min(int(self.slider.value), len(self.frames) - 1))

    def _on_slider(self) -> None:
        if self._quiet or self.live:
            return
        self._show_frame()
        if self.on_frame is not None:
            self.on_frame(self)

    def go_to_grains(self, n: int) -> None:
        """Move the slider to the frame nearest ``n`` grains (linked sliders)."""
        if self.live:
            return
        k = data.nearest_frame(np.array([f.n for f in self.frames]), n)
        if k != int(self.slider.value):
            self._quiet += 1
            try:
                self.slider.value = k
            finally:
                self._quiet -= 1
            self._show_frame()

    def _show_frame(self) -> None:
        view = self.current
        fr, fp = view.frame, view.pile
        cols = view.columns
        self.grains.data = {**cols, "colour": self._colours(cols)}
        self.per_grain.data = data.per_grain_table(fp, fr)
        self.frame_label.text = (
            f"snapshot {int(self.slider.value) + 1} of {len(self.frames)}: {fr.n} grains"
        )
        tan, top = data.tan_phi(fp), data.height(fp)
        self.title.text = (
            f"{self._head}<br>at {fr.n} grains: tan \u03c6 = "
            + (f"{tan:.3f}" if np.isfinite(tan) else "\u2014 (too few grains)")
            + f", height {top:.1f} \u03bb"
        )
        self.base.data = view.base if view.base else _empty("x", "p")
        self._show_scene()
        self._reselect()

    def _set_threshold_range(self, view: FrameView) -> None:
        top = max(self.scales.fmax, 1e-9)
        self.threshold.update(start=0.0, end=top, step=top / 200)
        if self.user_threshold is not None:
            self.threshold.value = min(self.user_threshold, top)
        else:
            self.threshold.value = view.f_star if view.f_star is not None else 0.0

    def _on_threshold(self) -> None:
        if not self._quiet:
            self.user_threshold = float(self.threshold.value)
        self._show_chains()

    def _colours(self, cols: dict) -> list[str]:
        if self.scene.active == PRESSURE:
            p = self.scales.pressure
            return _viridis(np.asarray(cols["pressure"], float), p.low, p.high)
        return [LARGE_COLOUR if s == "large" else SMALL_COLOUR for s in cols["size"]]

    def _show_scene(self) -> None:
        if self.live:
            return
        scene = self.scene.active
        view = self.current
        forces = view.frame.forces
        self.grains.data = {**self.grains.data, "colour": self._colours(self.grains.data)}
        alpha = SCENE_ALPHA.get(scene, 1.0)
        # a click must not cover the overlays: unselected grains keep the scene's alpha
        self.grain_renderer.glyph.fill_alpha = alpha
        self.grain_renderer.nonselection_glyph.fill_alpha = alpha
        self.grain_renderer.nonselection_glyph.line_alpha = 1.0
        self.pressure_bar.visible = scene == PRESSURE
        self.y_bar.visible = scene == PSI
        self.threshold.visible = scene == CHAINS
        psi = view.psi if scene == PSI and forces else None
        if scene == PSI and not self.scales.fixed and not getattr(self, "_y_scaled", True):
            final = self.view_of(len(self.frames) - 1).psi
            y = np.asarray(final["Y"] if final else [], dtype=float)
            half = data.y_scale_half_width(y)
            self.scales.y.update(low=1 - half, high=1 + half)
            self._y_scaled = True
        self.psi.data = psi if psi is not None else _empty(*self.psi.data)
        if scene == CHAINS:
            self._quiet += 1
            try:
                self._set_threshold_range(view)
            finally:
                self._quiet -= 1
        self._show_chains()
        notes = [SCENE_NOTES[scene]]
        if not forces:
            notes.append(NO_FORCES)
        elif scene == PSI and psi is None:
            notes.append("the pile is too small for the stress field's triangle fit")
        elif scene == CHAINS:
            notes.append(
                f"spanning f* = {view.f_star:.3g} m g (the threshold's default)"
                if view.f_star is not None
                else "the contact network does not span the pile"
            )
        if forces and view.base is None:
            notes.append("no grain touches the floor: no base pressure")
        self.info.text = "<br>".join(notes)

    def _show_chains(self) -> None:
        view = self.current
        if self.live or self.scene.active != CHAINS or not view.frame.forces:
            for source in (self.strong, self.weak, self.strong_floor):
                source.data = _empty(*source.data)
            return
        threshold = float(self.threshold.value)
        strong, weak = data.chain_segments(view.pile, threshold)
        floor = data.floor_chain_segments(view.pile, threshold)
        self.strong.data = {**strong, "width": self._width(strong["force"])}
        self.strong_floor.data = {**floor, "width": self._width(floor["force"])}
        self.weak.data = weak

    def _width(self, force_mg: np.ndarray) -> np.ndarray:
        """Line width proportional to |f|, as in the chains scene."""
        return 0.5 + 3.0 * force_mg / max(self.scales.fmax, 1e-300)

    # ------------------------------------------------------------------ a clicked grain

    def _on_pick(self) -> None:
        if self._quiet:
            return
        picked = self.grains.selected.indices
        self.selected_grain = int(self.grains.data["id"][picked[0]]) if picked else None
        self._show_selection()

    def _reselect(self) -> None:
        """Select the clicked grain again in the frame now shown (if it is there)."""
        g = self.selected_grain
        indices = [g] if g is not None and g < len(self.grains.data["id"]) else []
        self._quiet += 1
        try:
            self.grains.selected.indices = indices
        finally:
            self._quiet -= 1
        self._show_selection()

    def _show_selection(self) -> None:
        grain = self.selected_grain
        clear = (self.contacts, self.partners, self.arrows)
        if self.live or grain is None or grain >= self.current.frame.n:
            for s in clear:
                s.data = _empty(*s.data)
            self.selection.text = "click a grain for its forces" if grain is None else ""
            if grain is not None and not self.live:
                self.selection.text = f"grain {grain} is not in this snapshot yet"
            return
        view = self.current
        fp = view.pile
        if not view.frame.forces:
            for s in clear:
                s.data = _empty(*s.data)
            self.selection.text = f"grain {grain}: {NO_FORCES}"
            return
        gf = data.grain_forces(fp, grain)
        self.contacts.data = gf.contacts
        partners = gf.contacts["partner"]
        self.partners.data = {
            "x": fp.x[partners, 0],
            "y": fp.x[partners, 1],
            "radius": fp.radius[partners],
        }
        self.arrows.data = data.partner_arrows(fp, grain)
        tol = fp.params.relax.tol
        self.selection.text = (
            f"<b>grain {grain}</b> (radius {fp.radius[grain]:.2f} \u03bb): "
            f"{len(partners)} contacts (outlined in red, forces on it as blue arrows); "
            f"floor force ({gf.floor[0]:.4f}, {gf.floor[1]:.4f}) mg; weight "
            f"({gf.weight[0]:.4f}, {gf.weight[1]:.4f}) mg; <b>net force</b> "
            f"({gf.net[0]:.2e}, {gf.net[1]:.2e}) mg, "
            f"|F|/(m_i g) = {gf.residual:.2e} (tolerance {tol:g})"
        )

    # ------------------------------------------------------------------ play

    def _toggle_play(self) -> None:
        if self.doc is None:
            return
        if self._play_callback is not None:
            self.doc.remove_periodic_callback(self._play_callback)
            self._play_callback = None
            self.play.label = "\u25b6 play"
            return
        if int(self.slider.value) >= len(self.frames) - 1:
            self.slider.value = 0
        self._play_callback = self.doc.add_periodic_callback(self._advance, PLAY_PERIOD_MS)
        self.play.label = "\u275a\u275a pause"

    def _advance(self) -> None:
        if int(self.slider.value) >= len(self.frames) - 1:
            self._toggle_play()
        else:
            self.slider.value = int(self.slider.value) + 1


def params_table(piles: Sequence[Pile], labels: Sequence[str]) -> DataTable | Div:
    """A table of the parameters that differ between the recordings."""
    diff = data.differing_params(list(piles))
    if not diff:
        return Div(text="the recordings have the same parameters")
    cols = {"parameter": list(diff)}
    for k in range(len(labels)):
        cols[f"pile{k}"] = [diff[name][k] for name in diff]
    columns = [TableColumn(field="parameter", title="parameter that differs")]
    columns += [TableColumn(field=f"pile{k}", title=label) for k, label in enumerate(labels)]
    return DataTable(
        source=ColumnDataSource(cols),
        columns=columns,
        width=min(1800, 200 * (len(labels) + 1)),
        height=30 + 26 * len(diff),
        index_position=None,
        reorderable=False,
    )


class ComparisonCharts:
    """The base pressure of every panel's current frame on one chart, and tan(phi)
    against the grain count at every frame of every pile on another."""

    def __init__(self, panels: Sequence[PilePanel]):
        self.panels = list(panels)
        colours = [Category10_10[k % 10] for k in range(len(panels))]
        self.base_sources = [ColumnDataSource(_empty("x", "p")) for _ in panels]
        self.marker_sources = [ColumnDataSource(_empty("n", "tan")) for _ in panels]
        self.base_fig = figure(
            height=220,
            sizing_mode="stretch_width",
            title="base pressure of every pile at its slider's snapshot",
            x_axis_label="x / \u03bb",
            y_axis_label="p / (M g / 2 x_max)",
            tools="pan,wheel_zoom,reset,save",
        )
        self.tan_fig = figure(
            height=220,
            sizing_mode="stretch_width",
            title="tan \u03c6 (triangle fit) against grains grown; dot: the slider's snapshot",
            x_axis_label="grains",
            y_axis_label="tan \u03c6",
            tools="pan,wheel_zoom,reset,save",
        )
        self.tan_sources = []
        for p, colour, bs, ms in zip(panels, colours, self.base_sources, self.marker_sources):
            self.base_fig.line("x", "p", source=bs, color=colour, legend_label=p.label)
            n = np.array([f.n for f in p.frames])
            tan = np.array([data.tan_phi(p.view_of(k).pile) for k in range(len(p.frames))])
            ok = np.isfinite(tan)
            src = ColumnDataSource({"n": n[ok], "tan": tan[ok]})
            self.tan_sources.append(src)
            self.tan_fig.line("n", "tan", source=src, color=colour, legend_label=p.label)
            self.tan_fig.scatter("n", "tan", source=ms, color=colour, size=9)
        for fig in (self.base_fig, self.tan_fig):
            fig.legend.location = "top_left"
            fig.legend.click_policy = "hide"
        self.layout = row(self.base_fig, self.tan_fig, sizing_mode="stretch_width")
        self.update()

    def update(self) -> None:
        for p, bs, ms in zip(self.panels, self.base_sources, self.marker_sources):
            view = p.current
            bs.data = view.base if view.base else _empty("x", "p")
            tan = data.tan_phi(view.pile)
            ms.data = (
                {"n": [view.frame.n], "tan": [tan]} if np.isfinite(tan) else _empty("n", "tan")
            )


class RecordingsView:
    """Panels side by side (axes, colour scales and chain widths shared; sliders
    linked by grain count), the overlaid charts and the parameters that differ."""

    def __init__(self, piles: Sequence[Pile], labels: Sequence[str], doc: Document | None = None):
        x_range, y_range = DataRange1d(), DataRange1d()
        scales = scales_for(piles) if len(piles) > 1 else None
        self.panels = [
            PilePanel(p, label, doc, x_range, y_range, scales, on_frame=self._linked)
            for p, label in zip(piles, labels)
        ]
        parts = [row(*[p.layout for p in self.panels], sizing_mode="stretch_width")]
        self.comparison: ComparisonCharts | None = None
        if len(self.panels) > 1:
            self.params = params_table(piles, labels)
            self.comparison = ComparisonCharts(self.panels)
            parts = [self.params, *parts, self.comparison.layout]
        self.layout = column(*parts, sizing_mode="stretch_width")

    def _linked(self, moved: PilePanel) -> None:
        """Every other panel to the frame nearest the moved one's grain count."""
        n = moved.frame.n
        for p in self.panels:
            if p is not moved:
                p.go_to_grains(n)
        if self.comparison is not None:
            self.comparison.update()


def recordings_document(
    doc: Document, piles: Sequence[Pile], labels: Sequence[str]
) -> RecordingsView:
    """Fill ``doc`` with the recordings mode."""
    view = RecordingsView(piles, labels, doc)
    doc.title = "taichipile explore: " + ", ".join(labels)
    doc.add_root(view.layout)
    return view
