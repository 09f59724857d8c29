"""The recordings mode: one panel per recording, side by side with linked axes.

A panel (:class:`PilePanel`) holds a growth slider with play, a scene selector (pile by
size or by pressure, force chains with a threshold slider, Psi directions coloured by Y),
the base pressure in a plot linked to the pile's x axis, hover on a grain (id, radius,
pressure) and, on a click, that grain's contacts table with its floor and net force.
Watch mode reuses the panel and hands it each new version of the recording.

The numbers come from :mod:`taichipile.explore.data`; this module only lays them out.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from bokeh.document import Document
from bokeh.layouts import column, row
from bokeh.models import (
    Button,
    ColorBar,
    ColumnDataSource,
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
)
from bokeh.palettes import RdBu11, Viridis256
from bokeh.plotting import figure
from bokeh.transform import linear_cmap

from ..pile import Pile
from . import data

SCENES = ("pile: size", "pile: pressure", "force chains", "\u03a8 directions")
SIZE, PRESSURE, CHAINS, PSI = range(len(SCENES))
SMALL_COLOUR, LARGE_COLOUR = "#d9b370", "#8c592b"  # the scenes' SMALL/LARGE_COLOUR
BLUE_TO_RED = RdBu11  # diverging, Bokeh orders it dark blue to dark red: Y < 1 blue
PLAY_PERIOD_MS = 600
PANEL_WIDTH = 620
SCENE_NOTES = (
    "grains by size: small light, large dark",
    "grains coloured by pressure P = trace/2 of the grain's contact stress (an.grain_stress)",
    "strong contacts |f| \u2265 the threshold in black (width \u221d |f|, floor links "
    "included), weaker ones in grey",
    "\u03a8: the major principal axis in each plaquette (an.stress_field), coloured by "
    "Y = R/(P sin \u03c6): blue below 1, red above",
)
NO_FORCES = (
    "positions only here: forces, pressure, chains and \u03a8 are known for the final "
    "state of a recording (the slider's end), not for its snapshots"
)


def _empty(*names: str) -> dict[str, list]:
    return {k: [] for k in names}


def _viridis(values: np.ndarray, low: float, high: float) -> list[str]:
    """Hex colours of Viridis256 for values on [low, high] (grey where NaN)."""
    span = max(high - low, 1e-300)
    idx = np.clip(((values - low) / span * 255).astype(float), 0, 255)
    return [Viridis256[int(k)] if np.isfinite(v) else "#bbbbbb" for k, v in zip(idx, values)]


class PilePanel:
    """Everything shown for one recording; ``show_pile`` replaces the pile (watch mode)."""

    def __init__(
        self,
        pile: Pile,
        label: str,
        doc: Document | None = None,
        x_range: DataRange1d | None = None,
        y_range: DataRange1d | None = None,
    ):
        self.doc = doc
        self.label = label
        self._play_callback = None
        self.grains = ColumnDataSource(
            _empty("id", "x", "y", "radius", "size", "pressure", "colour")
        )
        self.strong = ColumnDataSource(_empty("x0", "y0", "x1", "y1", "i", "j", "force", "width"))
        self.weak = ColumnDataSource(_empty("x0", "y0", "x1", "y1", "i", "j", "force"))
        self.strong_floor = ColumnDataSource(_empty("x0", "y0", "x1", "y1", "i", "force", "width"))
        self.psi = ColumnDataSource(_empty("x0", "y0", "x1", "y1", "Y", "psi"))
        self.base = ColumnDataSource(_empty("x", "p"))
        self.contacts = ColumnDataSource(
            _empty("partner", "f_n", "f_t", "mobilisation", "overlap", "fx", "fy")
        )
        self.title = Div()
        self.slider = Slider(
            start=0, end=1, value=0, step=1, title="snapshot", width=420, show_value=False
        )
        self.play = Button(label="\u25b6 play", width=90)
        self.scene = RadioButtonGroup(labels=list(SCENES), active=SIZE)
        self.threshold = Slider(start=0, end=1, value=0, step=0.01, title="chain threshold")
        self.info = Div(width=PANEL_WIDTH)
        self.selection = Div(width=PANEL_WIDTH, text="click a grain for its forces")
        self.table = DataTable(
            source=self.contacts,
            columns=self._table_columns(),
            width=PANEL_WIDTH,
            height=160,
            index_position=None,
        )
        self.pressure_mapper = LinearColorMapper(palette=Viridis256, low=0, high=1)
        self.y_mapper = LinearColorMapper(palette=BLUE_TO_RED, low=0, high=2)
        self.pile_fig = self._pile_figure(x_range or DataRange1d(), y_range or DataRange1d())
        self.base_fig = self._base_figure()
        self.slider.on_change("value", lambda _a, _o, _n: self._show_frame())
        self.scene.on_change("active", lambda _a, _o, _n: self._show_scene())
        self.threshold.on_change("value", lambda _a, _o, _n: self._show_chains())
        self.grains.selected.on_change("indices", lambda _a, _o, _n: self._show_selection())
        self.play.on_click(self._toggle_play)
        self.layout = column(
            self.title,
            row(self.play, self.slider),
            self.scene,
            self.threshold,
            self.pile_fig,
            self.base_fig,
            self.info,
            self.selection,
            self.table,
        )
        self.show_pile(pile)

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

    def _pile_figure(self, x_range: DataRange1d, y_range: DataRange1d):
        fig = figure(
            width=PANEL_WIDTH,
            height=360,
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
            nonselection_fill_alpha=0.6,
        )
        self.weak_renderer = fig.segment(
            "x0", "y0", "x1", "y1", source=self.weak, line_color="#bfbfbf", line_width=0.6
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
            line_color=linear_cmap("Y", BLUE_TO_RED, 0, 2),
        )
        self.pressure_bar = ColorBar(color_mapper=self.pressure_mapper, title="P / (m g/\u03bb)")
        self.y_bar = ColorBar(color_mapper=self.y_mapper, title="Y = R/(P sin \u03c6)")
        fig.add_layout(self.pressure_bar, "right")
        fig.add_layout(self.y_bar, "right")
        fig.add_tools(
            HoverTool(
                renderers=[self.grain_renderer],
                tooltips=[
                    ("grain", "@id"),
                    ("radius", "@radius{0.00} \u03bb"),
                    ("pressure", "@pressure{0.000} m g/\u03bb"),
                ],
            ),
            TapTool(renderers=[self.grain_renderer]),
        )
        return fig

    def _base_figure(self):
        fig = figure(
            width=PANEL_WIDTH,
            height=170,
            x_range=self.pile_fig.x_range,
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
        """Show ``pile`` (at its final state); the scene and threshold carry over."""
        self.pile = pile
        self.frames = data.frames(pile)
        self.unit = data.weight_unit(pile)
        self.f_star = data.spanning_threshold_mg(pile)
        forces = data.contact_forces(pile) / self.unit
        self.fmax = float(forces.max()) if len(forces) else 1.0
        m, g = pile.params.model, pile.params.growth
        self.title.text = (
            f"<b>{self.label}</b>: N = {pile.n} of {g.n}, \u03bc = {m.mu:g}, "
            f"floor {m.floor}, seed {g.seed}"
        )
        self._final_columns = data.grain_columns(pile, self.frames[-1])
        P = self._final_columns["pressure"]
        finite = P[np.isfinite(P)]
        self.pressure_mapper.low = float(finite.min()) if len(finite) else 0.0
        self.pressure_mapper.high = float(finite.max()) if len(finite) else 1.0
        psi = data.psi_segments(pile)
        self._psi_columns = psi if psi is not None else _empty("x0", "y0", "x1", "y1", "Y", "psi")
        half = data.y_scale_half_width(np.asarray(self._psi_columns["Y"], dtype=float))
        self.y_mapper.update(low=1 - half, high=1 + half)
        self.psi_renderer.glyph.line_color = linear_cmap("Y", BLUE_TO_RED, 1 - half, 1 + half)
        self._base_columns = data.base_pressure_columns(pile)
        self.threshold.update(
            start=0.0,
            end=max(self.fmax, 1e-9),
            step=max(self.fmax, 1e-9) / 200,
            title=(
                "chain threshold |f| \u2265 (m g); spanning f* = "
                + (f"{self.f_star:.3g}" if self.f_star is not None else "none (does not span)")
            ),
        )
        self.threshold.value = self.f_star if self.f_star is not None else 0.0
        last = len(self.frames) - 1
        self.slider.update(start=0, end=max(last, 1), disabled=last == 0)
        if self.slider.value != last:
            self.slider.value = last  # triggers _show_frame
        else:
            self._show_frame()

    @property
    def frame(self) -> data.Frame:
        return self.frames[min(int(self.slider.value), len(self.frames) - 1)]

    def _show_frame(self) -> None:
        fr = self.frame
        cols = self._final_columns if fr.final else data.grain_columns(self.pile, fr)
        self.grains.selected.indices = []
        self.grains.data = {**cols, "colour": self._colours(cols)}
        self.slider.title = (
            f"snapshot {int(self.slider.value) + 1} of {len(self.frames)}: {fr.n} grains"
        )
        self.base.data = self._base_columns if fr.final and self._base_columns else _empty("x", "p")
        self._show_scene()

    def _colours(self, cols: dict) -> list[str]:
        if self.scene.active == PRESSURE:
            return _viridis(cols["pressure"], self.pressure_mapper.low, self.pressure_mapper.high)
        return [LARGE_COLOUR if s == "large" else SMALL_COLOUR for s in cols["size"]]

    def _show_scene(self) -> None:
        scene, final = self.scene.active, self.frame.final
        self.grains.data = {**self.grains.data, "colour": self._colours(self.grains.data)}
        self.grain_renderer.glyph.fill_alpha = {CHAINS: 0.3, PSI: 0.12}.get(scene, 1.0)
        self.pressure_bar.visible = scene == PRESSURE
        self.y_bar.visible = scene == PSI
        self.threshold.visible = scene == CHAINS
        self.psi.data = self._psi_columns if scene == PSI and final else _empty(*self.psi.data)
        self._show_chains()
        notes = [SCENE_NOTES[scene]]
        if not final:
            notes.append(NO_FORCES)
        elif scene == PSI and not len(self._psi_columns["Y"]):
            notes.append("the pile is too small for the stress field's triangle fit")
        elif scene == CHAINS and self.f_star is None:
            notes.append("the contact network does not span the pile")
        if final and self._base_columns is None:
            notes.append("no grain touches the floor: no base pressure")
        self.info.text = "<br>".join(notes)

    def _show_chains(self) -> None:
        if self.scene.active != CHAINS or not self.frame.final:
            for source in (self.strong, self.weak, self.strong_floor):
                source.data = _empty(*source.data)
            return
        threshold = float(self.threshold.value)
        strong, weak = data.chain_segments(self.pile, threshold)
        floor = data.floor_chain_segments(self.pile, threshold)
        self.strong.data = {**strong, "width": self._width(strong["force"])}
        self.strong_floor.data = {**floor, "width": self._width(floor["force"])}
        self.weak.data = weak

    def _width(self, force_mg: np.ndarray) -> np.ndarray:
        """Line width proportional to |f|, as in the chains scene."""
        return 0.5 + 3.0 * force_mg / max(self.fmax, 1e-300)

    def _show_selection(self) -> None:
        picked = self.grains.selected.indices
        if not picked:
            self.contacts.data = _empty(*self.contacts.data)
            self.selection.text = "click a grain for its forces"
            return
        grain = int(self.grains.data["id"][picked[0]])
        if not self.frame.final:
            self.contacts.data = _empty(*self.contacts.data)
            self.selection.text = f"grain {grain}: {NO_FORCES}"
            return
        gf = data.grain_forces(self.pile, grain)
        self.contacts.data = gf.contacts
        tol = self.pile.params.relax.tol
        self.selection.text = (
            f"<b>grain {grain}</b> (radius {self.pile.radius[grain]:.2f} \u03bb): "
            f"{len(gf.contacts['partner'])} contacts; floor force ({gf.floor[0]:.4f}, "
            f"{gf.floor[1]:.4f}) mg; weight ({gf.weight[0]:.4f}, {gf.weight[1]:.4f}) mg; "
            f"<b>net force</b> ({gf.net[0]:.2e}, {gf.net[1]:.2e}) mg, "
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
    )


class RecordingsView:
    """Panels side by side, x and y axes linked, and the parameters that differ."""

    def __init__(self, piles: Sequence[Pile], labels: Sequence[str], doc: Document | None = None):
        x_range, y_range = DataRange1d(), DataRange1d()
        self.panels = [
            PilePanel(p, label, doc, x_range, y_range) for p, label in zip(piles, labels)
        ]
        parts = [row(*[p.layout for p in self.panels])]
        if len(self.panels) > 1:
            self.params = params_table(piles, labels)
            parts.insert(0, self.params)
        self.layout = column(*parts)


def recordings_document(
    doc: Document, piles: Sequence[Pile], labels: Sequence[str]
) -> RecordingsView:
    """Fill ``doc`` with the recordings mode."""
    view = RecordingsView(piles, labels, doc)
    doc.title = "taichipile explore: " + ", ".join(labels)
    doc.add_root(view.layout)
    return view
