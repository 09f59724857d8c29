"""The scenes. Each computes only what it draws, from one pile or an ensemble.

Axes are in the paper's units: lengths in lambda (the small radius), forces in m g (the
small grain's weight), stresses in m g / lambda, base pressure in M g / (2 x_max).
Pictures of a single configuration (pile, chains) show the first pile of an ensemble and
say so; averaged scenes say what was averaged over how many piles.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FormatStrFormatter

from .. import analysis as an
from .._io import atomic_output
from ..analysis._util import as_piles, is_large
from ..pile import Pile
from . import style

FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}
TITLE_SIZE = style.TITLE_SIZE


@dataclass(frozen=True)
class Scene:
    """A named scene: ``draw(fig, piles, **options)``; ``options`` lists its keywords."""

    name: str
    draw: Callable[..., None]
    doc: str
    options: tuple[str, ...] = ()


def _wrap(fig: Figure, text: str) -> str:
    return style.wrap(text, style.width_inches(fig))


def _title(ax, text: str) -> None:
    style.title(ax, text)


def _colorbar(fig: Figure, ax, mappable, label: str) -> None:
    """A colour bar as tall as the (aspect-locked) data box."""
    cax = ax.inset_axes([1.02, 0.0, 0.025, 1.0])
    fig.colorbar(mappable, cax=cax, label=label)


def _which(piles: list[Pile]) -> str:
    return "" if len(piles) == 1 else f" (pile 1 of {len(piles)})"


def _label(p: Pile) -> str:
    return f"N = {p.n}, \u03bc = {p.params.model.mu:g}"


def _ens(piles: list[Pile]) -> str:
    ns = sorted({p.n for p in piles})
    mus = sorted({p.params.model.mu for p in piles})
    n_txt = f"N = {ns[0]}" if len(ns) == 1 else f"N = {ns[0]}..{ns[-1]}"
    mu_txt = ", ".join(f"{m:g}" for m in mus)
    return f"{n_txt}, \u03bc = {mu_txt}"


def _mean_of(piles: list[Pile]) -> str:
    return "one pile" if len(piles) == 1 else f"mean of {len(piles)} piles"


SMALL_COLOUR = (0.85, 0.7, 0.44)
LARGE_COLOUR = (0.55, 0.35, 0.17)


def frame_pile(ax, p: Pile, pad: float = 0.03, long_labels: bool = True) -> None:
    """Equal-aspect limits around the pile (``pad``: fraction of its width), the floor
    line and the axis labels."""
    lo = float((p.x[:, 0] - p.radius).min())
    hi = float((p.x[:, 0] + p.radius).max())
    top = float((p.x[:, 1] + p.radius).max())
    margin = pad * (hi - lo) + 1
    ax.set_xlim(lo - margin, hi + margin)
    ax.set_ylim(-0.5, top + margin)
    ax.set_aspect("equal")
    ax.axhline(0, color="0.3", lw=0.8)
    tail = (" (from the deposition axis)", " (above the floor)") if long_labels else ("", "")
    ax.set_xlabel("x / \u03bb" + tail[0])
    ax.set_ylabel("y / \u03bb" + tail[1])


def grains_by_size(ax, p: Pile) -> EllipseCollection:
    """The grains as disks, small and large in two colours (added to ``ax``)."""
    d = 2 * p.radius
    large = is_large(p)
    colors = np.where(large[:, None], [[*LARGE_COLOUR, 1]], [[*SMALL_COLOUR, 1]])
    col = EllipseCollection(
        d,
        d,
        0,
        units="xy",
        offsets=p.x,
        offset_transform=ax.transData,
        facecolors=colors,
        edgecolors="0.25",
        linewidths=0.2,
    )
    ax.add_collection(col)
    return col


# --------------------------------------------------------------------------- scenes


def draw_pile(fig: Figure, piles: list[Pile], color: str = "size") -> None:
    """The grains as disks coloured by size (small/large) or by grain pressure."""
    p = piles[0]
    ax = fig.add_subplot()
    d = 2 * p.radius
    if color == "size":
        grains_by_size(ax, p)
        ax.legend(
            handles=[
                Line2D([], [], ls="", marker="o", color=SMALL_COLOUR, label="small"),
                Line2D([], [], ls="", marker="o", color=LARGE_COLOUR, label="large"),
            ],
            loc="upper right",
            fontsize=style.LEGEND_SIZE,
        )
        what = "coloured by size"
    elif color == "pressure":
        _, P = an.grain_stress(p)
        m = p.params.model
        unit = m.mass_small * m.g / m.radius_small
        col = EllipseCollection(
            d,
            d,
            0,
            units="xy",
            offsets=p.x,
            offset_transform=ax.transData,
            array=P / unit,
            cmap="viridis",
            edgecolors="none",
        )
        ax.add_collection(col)
        _colorbar(fig, ax, col, "grain pressure P / (m g / \u03bb)")
        what = "coloured by grain pressure (trace/2 of the grain's contact stress)"
    else:
        raise ValueError(f"color={color!r}: allowed values are 'size', 'pressure'")
    frame_pile(ax, p)
    _title(ax, f"pile: {_label(p)}{_which(piles)}, {what}")


def draw_chains(fig: Figure, piles: list[Pile], threshold: float | None = None) -> None:
    """Contacts as segments between centres, width proportional to force; the strong
    network at the spanning threshold (or at ``threshold`` in units of m g) in black."""
    p = piles[0]
    m = p.params.model
    mg = m.mass_small * m.g
    ax = fig.add_subplot()
    c = p.contacts
    f = np.linalg.norm(c.force, axis=1) if len(c) else np.zeros(0)
    if threshold is None:
        ct = an.chain_threshold(p)
        f_star = ct.value
        how = "largest at which the strong network spans floor to apex"
        extra = f"; {ct.n_bifurcations} bifurcations, \u03be_b = {ct.xi_b:.3g} \u03bb"
    else:
        f_star = float(threshold) * mg
        how = "given"
        extra = ""
    strong = f >= f_star
    seg = np.stack([p.x[c.i], p.x[c.j]], axis=1) if len(c) else np.zeros((0, 2, 2))
    fmax = float(f.max()) if len(f) else 1.0
    ax.add_collection(LineCollection(seg[~strong], colors="0.75", linewidths=0.4))
    ax.add_collection(
        LineCollection(seg[strong], colors="k", linewidths=0.4 + 3.0 * f[strong] / fmax)
    )
    fl = p.floor
    if len(fl):
        ff = np.linalg.norm(fl.force, axis=1)
        s = ff >= f_star
        fseg = np.stack([np.column_stack([p.x[fl.i, 0], np.zeros(len(fl))]), p.x[fl.i]], 1)
        ax.add_collection(
            LineCollection(fseg[s], colors="k", linewidths=0.4 + 3.0 * ff[s] / max(fmax, 1e-300))
        )
    frame_pile(ax, p)
    ax.legend(
        handles=[
            Line2D([], [], color="k", lw=2, label=f"|f| \u2265 f* = {f_star / mg:.3g} m g"),
            Line2D([], [], color="0.75", lw=1, label="weaker contacts"),
        ],
        loc="upper right",
        fontsize=style.LEGEND_SIZE,
    )
    _title(
        ax,
        f"force chains: {_label(p)}{_which(piles)}; width \u221d |f|;\n"
        f"threshold f* = {f_star / mg:.3g} m g ({how}){extra}",
    )


def _field_title(piles: list[Pile], what: str) -> str:
    if len(piles) == 1:
        return (
            f"{what}: single pile ({_label(piles[0])}) - noisy; average an ensemble "
            "(taichipile render A.h5 B.h5 ...)"
        )
    return f"{what}: from the mean stress of {len(piles)} piles ({_ens(piles)})"


def draw_psi(fig: Figure, piles: list[Pile], color: str = "Y", side: float = an.SIDE) -> None:
    """A short segment along the major principal axis in each plaquette, coloured by Y or P."""
    sf = an.stress_field(piles, side)
    ax = fig.add_subplot()
    X, Yc = np.meshgrid(sf.x, sf.y)
    ok = (sf.coverage >= 0.5) & np.isfinite(sf.psi)
    if color == "Y":
        val, label, cmap = sf.Y, "Y = R / (P sin \u03c6): > 1 unstable", style.Y_MAP
    elif color == "P":
        m = piles[0].params.model
        val = sf.P / (m.mass_small * m.g / m.radius_small)
        label, cmap = "P / (m g / \u03bb)", "viridis"
    else:
        raise ValueError(f"color={color!r}: allowed values are 'Y', 'P'")
    ok &= np.isfinite(val)
    h = 0.4 * sf.grid.side
    psi = sf.psi[ok]
    d = h * np.column_stack([np.sin(psi), -np.cos(psi)])  # axis at angle psi from z (down)
    ctr = np.column_stack([X[ok], Yc[ok]])
    lc = LineCollection(np.stack([ctr - d, ctr + d], axis=1), array=val[ok], cmap=cmap, lw=1.5)
    if color == "Y":
        lc.set_norm(style.y_norm(float(np.nanmax(val[ok])) if ok.any() else 1.0))
    ax.add_collection(lc)
    _colorbar(fig, ax, lc, label)
    xs = np.linspace(-sf.apex_height / sf.tan_phi, sf.apex_height / sf.tan_phi, 3)
    ax.plot(xs, sf.apex_height - sf.tan_phi * np.abs(xs), "--", color="0.5", lw=0.8)
    half = sf.apex_height / sf.tan_phi
    ax.set_xlim(-half - sf.grid.side, half + sf.grid.side)
    ax.set_ylim(-0.5, sf.apex_height + sf.grid.side)
    ax.set_aspect("equal")
    ax.axhline(0, color="0.3", lw=0.8)
    ax.set_xlabel("x / \u03bb (from the axis)")
    ax.set_ylabel("y / \u03bb (z = H - y from the apex)")
    _title(ax, _field_title(piles, f"principal axis \u03a8 on {sf.grid.side:g}\u03bb plaquettes"))


def draw_basepressure(
    fig: Figure,
    piles: list[Pile],
    component: str = "magnitude",
    method: str = "footprint",
    grains: str = "all",
) -> None:
    """Normalised base pressure in cells of 4 lambda with error bars, and the dip."""
    bp = an.base_pressure(piles, component=component, method=method, grains=grains)
    ax = fig.add_subplot()
    err = bp.err if bp.n_piles >= 2 else None
    ax.errorbar(bp.x, bp.p, yerr=err, fmt="o-", ms=3, lw=1, capsize=2)
    ax.axhline(1.0, color="0.6", lw=0.6, ls=":")
    dip = bp.dip()
    if np.isfinite(dip.depth):
        txt = f"dip depth {dip.depth:.3g}"
        if np.isfinite(dip.err):
            txt += f" \u00b1 {dip.err:.2g} ({dip.significance:.2g} \u03c3)"
        ax.text(0.02, 0.95, txt, transform=ax.transAxes, va="top", fontsize=style.LEGEND_SIZE)
    ax.set_xlabel(f"x / \u03bb (cells of {bp.cell:g}\u03bb centred on the axis)")
    ax.set_ylabel("p / (M g / 2 x_max)")
    bars = "\u00b1 standard error" if err is not None else "no error bars"
    how = "summed per cell" if method == "cell_sum" else "over each grain's footprint"
    which = "" if grains == "all" else f", {grains} floor grains only"
    _title(
        ax,
        f"base pressure ({component} of the floor force {how}{which}): {_mean_of(piles)}, "
        f"{_ens(piles)}, {bars}",
    )


def draw_curves(ax, curves: an.Curves, ylabel: str, cmap: str = "plasma") -> None:
    """One curve per height z against S, with error bars where every point has one."""
    colours = _cmap(cmap)
    for k, (z, S, v, e) in enumerate(zip(curves.z, curves.S, curves.value, curves.err)):
        ok = np.isfinite(S) & np.isfinite(v)
        if not ok.any():
            continue
        col = colours(style.SEQUENCE_END * k / max(len(curves.z) - 1, 1))
        yerr = e[ok] if np.isfinite(e[ok]).all() else None
        ax.errorbar(
            S[ok],
            v[ok],
            yerr=yerr,
            fmt="o-",
            ms=2,
            lw=0.8,
            color=col,
            capsize=1.5,
            label=f"z = {z:.3g}",
        )
    ax.set_xlabel("S = x tan \u03c6 / z")
    ax.set_ylabel(ylabel)
    ax.axhline(0, color="0.6", lw=0.5)


def _cmap(name: str):
    from matplotlib import colormaps

    return colormaps[name]


MAX_CURVES = 6


def _heights(sf: an.StressField, heights):
    """The requested heights, or up to MAX_CURVES rows evenly spread over z >= 2 side."""
    if heights is not None:
        return heights
    z = sf.z[sf.z >= 2 * sf.grid.side]
    if len(z) <= MAX_CURVES:
        return None
    pick = np.unique(np.round(np.linspace(0, len(z) - 1, MAX_CURVES)).astype(int))
    return z[pick]


def draw_psilines(fig: Figure, piles: list[Pile], heights=None, side: float = an.SIDE) -> None:
    """Psi(S, z) along plaquette rows at several heights z, and the surface value of eq. psi1."""
    sf = an.stress_field(piles, side)
    curves = an.psi_curves(sf, _heights(sf, heights))
    ax = fig.add_subplot()
    draw_curves(ax, curves, "\u03a8 (rad)")
    a = (np.pi - 2 * sf.phi) / 4
    ax.axhline(a, color="0.4", ls=":", lw=0.8)
    ax.axhline(-a, color="0.4", ls=":", lw=0.8)
    ax.text(1.0, a, " (\u03c0-2\u03c6)/4", fontsize=style.LEGEND_SIZE, va="bottom", ha="right")
    ax.set_xlim(-1.3, 1.3)
    ax.legend(fontsize=style.LEGEND_SIZE, ncol=2, loc="lower right")
    _title(ax, _field_title(piles, f"\u03a8(S, z), \u03c6 = {sf.phi:.3g}"))


def draw_sij(fig: Figure, piles: list[Pile], heights=None, side: float = an.SIDE) -> None:
    """s_xx, s_xz, s_zz (S, z) = sigma / (rho g z) along rows at several heights."""
    sf = an.stress_field(piles, side)
    axes = fig.subplots(1, 3, sharex=True)
    heights = _heights(sf, heights)
    for ax, name in zip(axes, ("zz", "xz", "xx")):
        draw_curves(ax, an.scaled_curves(sf, name, heights), f"s_{name}")
        ax.set_xlim(-1.3, 1.3)
    axes[0].legend(fontsize=style.LEGEND_SIZE, loc="lower center")
    fig.suptitle(
        _wrap(
            fig,
            _field_title(piles, "scaled stress s_ij = \u03c3_ij / (\u03c1 g z)")
            + f"; \u03c1 = M / triangle area = {sf.density:.3g} m/\u03bb\u00b2",
        ),
        fontsize=TITLE_SIZE,
    )


def draw_roughness(fig: Figure, piles: list[Pile], min_n: int = 0) -> None:
    """W(L) on log-log axes over the growth snapshots, with the fitted power law."""
    rg = an.roughness(piles, min_n=min_n)
    ax = fig.add_subplot()
    err = rg.W_err if np.isfinite(rg.W_err).all() else None
    ax.errorbar(rg.L, rg.W, yerr=err, fmt="o", ms=3, capsize=2, label="measured")
    Ls = np.geomspace(rg.L.min(), rg.L.max(), 50)
    ax.plot(
        Ls,
        rg(Ls),
        "-",
        lw=1,
        label=f"W = {rg.amplitude:.2g} L^\u03b1, \u03b1 = {rg.alpha:.3f} \u00b1 {rg.err:.3f}",
    )
    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_formatter(FormatStrFormatter("%g"))
        axis.set_minor_formatter(FormatStrFormatter("%g"))
    ax.set_xlabel("flank length L / \u03bb")
    ax.set_ylabel("surface width W / \u03bb")
    ax.legend(fontsize=style.LEGEND_SIZE)
    over = "growth snapshots of one pile" if len(piles) == 1 else f"{len(piles)} piles"
    _title(ax, f"surface roughness over the {over} ({_ens(piles)}), {len(rg.n)} sizes")


SCENES: dict[str, Scene] = {
    s.name: s
    for s in (
        Scene("pile", draw_pile, "the grains, coloured by size or pressure", ("color",)),
        Scene("chains", draw_chains, "force chains and the spanning threshold", ("threshold",)),
        Scene("psi", draw_psi, "principal-axis direction per plaquette", ("color", "side")),
        Scene(
            "basepressure",
            draw_basepressure,
            "normalised base pressure",
            ("component", "method", "grains"),
        ),
        Scene("psilines", draw_psilines, "Psi(S, z) curves", ("heights", "side")),
        Scene("sij", draw_sij, "scaled stresses s_ij(S, z)", ("heights", "side")),
        Scene("roughness", draw_roughness, "surface width W(L), log-log", ("min_n",)),
    )
}


def scene_names() -> tuple[str, ...]:
    return tuple(SCENES)


def draw_scene(name: str, piles: Pile | Iterable[Pile], fig: Figure, **options) -> Figure:
    """Draw scene ``name`` on ``fig`` (any matplotlib Figure, e.g. in a notebook)."""
    if name not in SCENES:
        raise ValueError(f"unknown scene {name!r}; scenes: {', '.join(SCENES)}")
    scene = SCENES[name]
    bad = set(options) - set(scene.options)
    if bad:
        raise ValueError(
            f"scene {name!r} has no option {sorted(bad)}; options: {list(scene.options)}"
        )
    scene.draw(fig, as_piles(piles), **options)
    return fig


PILE_SCENES = ("pile", "chains", "psi")  # drawn to the pile's own aspect


def fitted_size(name: str, piles: Pile | Iterable[Pile], width: float = 8.0) -> tuple[float, float]:
    """Default image size: a pile scene as tall as the pile's aspect needs at ``width``
    inches (plus room for the title and labels), other scenes 6.4 x 4.8 inches."""
    if name not in PILE_SCENES:
        return (6.4, 4.8)
    p = as_piles(piles)[0]
    if p.n == 0:
        return (width, 0.5 * width)
    span = float((p.x[:, 0] + p.radius).max() - (p.x[:, 0] - p.radius).min())
    top = float((p.x[:, 1] + p.radius).max())
    plot_w = width - (1.6 if name == "psi" else 0.9)  # the colour bar and the y label
    height = plot_w * top / max(span, 1e-9) + 1.5  # title, x label
    return (width, float(min(max(height, 2.5), 1.2 * width)))


def render_scene(
    name: str,
    piles: Pile | Iterable[Pile],
    path: str | os.PathLike,
    size: tuple[float, float] | None = None,
    dpi: float = 150,
    **options,
) -> Path:
    """Render scene ``name`` to ``path`` (format from the suffix: .png, .svg or .pdf).

    The image is ``size`` inches at ``dpi`` (a PNG is exactly round(w dpi) x round(h dpi)
    pixels); by default (``size=None``) the pile scenes fit the pile's aspect
    (:func:`fitted_size`). Everything is computed before the file is touched, and the file
    is replaced atomically, so a failing scene leaves an existing file as it was.
    """
    path = Path(path)
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise ValueError(f"{path}: unknown image format {path.suffix!r}; use .png, .svg or .pdf")
    piles = as_piles(piles)
    if size is None:
        size = fitted_size(name, piles)
    w, h = (float(v) for v in size)
    if not (w > 0 and h > 0 and dpi > 0):
        raise ValueError(f"size={size!r}, dpi={dpi!r}: must be positive")
    fig = Figure(figsize=(w, h), dpi=dpi, layout="constrained")
    draw_scene(name, piles, fig, **options)
    with atomic_output(path) as tmp:  # a unique name, never through a planted link
        fig.savefig(tmp, format=fmt, dpi=dpi)
    return path
