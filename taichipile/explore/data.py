"""What the explorer's plots hold, as plain columns (dicts of numpy arrays) from a Pile.

No Bokeh here, so that every number on the page can be checked without a browser. The
measurements themselves come from :mod:`taichipile.analysis`; this module only picks the
grains, contacts and cells a plot shows and puts them in the page's units: lengths in
lambda (the small radius), forces in m g (the small grain's weight), as the scenes of
:mod:`taichipile.render.scenes` do.

Recordings keep the contact and floor forces of every snapshot (``grow``'s default),
so pressure, chains, Psi, base pressure and a grain's contacts exist at every position
of the growth slider; older recordings (or ``snapshot_forces=False``) kept positions
only, and then only the final state has forces: :class:`Frame` says which.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import analysis as an
from ..analysis._util import is_large
from ..pile import Pile


@dataclass(frozen=True)
class Frame:
    """One position of the growth slider: ``n`` grains at positions ``x``; ``snapshot``
    its index in ``pile.snapshots`` (None for the final state); ``forces`` when its
    contact forces are known; ``final`` when it is the recorded final state."""

    n: int
    x: np.ndarray
    final: bool
    forces: bool = False
    snapshot: int | None = None


def has_forces(pile: Pile) -> bool:
    """False for a positions-only pile (no contact and no floor force, as
    ``Pile.from_arrays`` gives without them); a grown pile always has a floor contact."""
    return len(pile.contacts) > 0 or len(pile.floor) > 0


def frames(pile: Pile) -> list[Frame]:
    """The growth snapshots in order, ending with the final state (appended when the last
    snapshot is not it, e.g. an interrupted run); a snapshot's forces are known where
    the recording kept them, the final state's unless the pile holds positions only."""
    snaps = pile.snapshots
    kept = snaps.has_contacts
    out = [Frame(int(n), snaps.positions(k), False, kept, k) for k, n in enumerate(snaps.n)]
    final = Frame(pile.n, pile.x, True, has_forces(pile))
    if out and out[-1].n == pile.n and np.array_equal(out[-1].x, pile.x):
        out[-1] = final
    else:
        out.append(final)
    return out


def frame_pile(pile: Pile, frame: Frame) -> Pile:
    """The pile the frame shows: ``pile`` itself for the final state, else the pile at
    that snapshot (``Pile.at_snapshot``: with its forces where they were kept)."""
    return pile if frame.snapshot is None else pile.at_snapshot(frame.snapshot)


def tan_phi(pile: Pile) -> float:
    """tan of the angle of repose of the triangle fit (``an.fit_triangle``); NaN for a
    pile too small for it."""
    try:
        return float(an.fit_triangle(pile.x, pile.radius).tan)
    except ValueError:
        return float("nan")


def height(pile: Pile) -> float:
    """The top of the highest grain, in lambda (0 for an empty pile)."""
    return float(np.max(pile.x[:, 1] + pile.radius)) if pile.n else 0.0


def nearest_frame(frames_n: np.ndarray, n: int) -> int:
    """Index of the frame whose grain count is nearest ``n`` (the earlier on a tie):
    what links the snapshot sliders of piles side by side.

    >>> nearest_frame(np.array([50, 100, 150]), 120)
    1
    """
    return int(np.argmin(np.abs(np.asarray(frames_n) - n)))


def weight_unit(pile: Pile) -> float:
    """m g of a small grain, the page's force unit."""
    m = pile.params.model
    return m.mass_small * m.g


def pressure_unit(pile: Pile) -> float:
    m = pile.params.model
    return m.mass_small * m.g / m.radius_small


def grain_columns(pile: Pile, frame: Frame) -> dict[str, np.ndarray]:
    """One row per grain of the frame: id, centre, radius, size class and pressure
    (P / (m g / lambda); NaN where the frame's forces are not recorded, and then the
    hover text ``pressure_text`` says so). ``pile``: the frame's own (``frame_pile``)."""
    n = frame.n
    if frame.forces:
        pressure = an.grain_stress(pile)[1] / pressure_unit(pile)
        text = [f"{p:.3f} m g/\u03bb" for p in pressure]
    else:
        pressure = np.full(n, np.nan)
        text = ["not recorded at this snapshot"] * n
    large = is_large(pile)[:n]
    return {
        "id": np.arange(n),
        "x": frame.x[:, 0].copy(),
        "y": frame.x[:, 1].copy(),
        "radius": pile.radius[:n].copy(),
        "size": np.where(large, "large", "small"),
        "pressure": pressure,
        "pressure_text": np.array(text, dtype=object),
    }


def per_grain_table(pile: Pile, frame: Frame) -> dict[str, np.ndarray]:
    """The per-grain data of a frame for a CSV: id, x, y, radius, mass, size,
    pressure, and the number of contacts (floor included) where the forces are known."""
    cols = grain_columns(pile, frame)
    contacts = np.zeros(frame.n, np.int64)
    if frame.forces:
        np.add.at(contacts, pile.contacts.i, 1)
        np.add.at(contacts, pile.contacts.j, 1)
        np.add.at(contacts, pile.floor.i, 1)
    return {
        "id": cols["id"],
        "x": cols["x"],
        "y": cols["y"],
        "radius": cols["radius"],
        "mass": pile.mass[: frame.n],
        "size": cols["size"],
        "pressure": cols["pressure"],
        "contacts": contacts,
    }


def partner_arrows(pile: Pile, grain: int, length: float = 4.0) -> dict[str, np.ndarray]:
    """Arrows of the forces on ``grain`` (from each partner and from the floor) drawn
    from its centre, their lengths in proportion to |f| (the largest ``length`` lambda);
    ``force`` in m g. What the page draws for a clicked grain."""
    gf = grain_forces(pile, grain)
    fx = np.concatenate([gf.contacts["fx"], [gf.floor[0]] if gf.floor.any() else []])
    fy = np.concatenate([gf.contacts["fy"], [gf.floor[1]] if gf.floor.any() else []])
    mag = np.hypot(fx, fy)
    scale = length / max(float(mag.max()) if len(mag) else 1.0, 1e-300)
    x0, y0 = pile.x[grain]
    return {
        "x0": np.full(len(fx), x0),
        "y0": np.full(len(fx), y0),
        "x1": x0 + fx * scale,
        "y1": y0 + fy * scale,
        "force": mag,
    }


def contact_forces(pile: Pile) -> np.ndarray:
    """(K,) |F| of each grain-grain contact, the magnitude the chains analysis uses."""
    c = pile.contacts
    return np.linalg.norm(c.force, axis=1) if len(c) else np.zeros(0)


def chain_segments(pile: Pile, threshold_mg: float) -> tuple[dict, dict]:
    """(strong, weak) segments between the centres of touching grains, split at
    |F| >= threshold (in m g); ``force`` in m g on each segment."""
    c = pile.contacts
    f = contact_forces(pile) / weight_unit(pile)
    strong = f >= threshold_mg

    def cols(keep: np.ndarray) -> dict[str, np.ndarray]:
        return {
            "x0": pile.x[c.i[keep], 0],
            "y0": pile.x[c.i[keep], 1],
            "x1": pile.x[c.j[keep], 0],
            "y1": pile.x[c.j[keep], 1],
            "i": c.i[keep],
            "j": c.j[keep],
            "force": f[keep],
        }

    return cols(strong), cols(~strong)


def floor_chain_segments(pile: Pile, threshold_mg: float) -> dict[str, np.ndarray]:
    """The floor contacts with |F| >= threshold (in m g), as vertical segments from the
    floor to the grain's centre (the chains scene's floor links)."""
    fl = pile.floor
    f = (np.linalg.norm(fl.force, axis=1) if len(fl) else np.zeros(0)) / weight_unit(pile)
    keep = f >= threshold_mg
    return {
        "x0": pile.x[fl.i[keep], 0],
        "y0": np.zeros(int(keep.sum())),
        "x1": pile.x[fl.i[keep], 0],
        "y1": pile.x[fl.i[keep], 1],
        "i": fl.i[keep],
        "force": f[keep],
    }


def spanning_threshold_mg(pile: Pile) -> float | None:
    """The chain threshold f* / (m g) (``an.chain_threshold``), None where the contact
    network does not span the pile."""
    try:
        return an.chain_threshold(pile).value_mg
    except ValueError:
        return None


@dataclass(frozen=True)
class GrainForces:
    """The forces on one grain of the final state, in m g.

    ``contacts``: one row per contact (partner, normal force f_n (compression positive),
    tangential force f_t (signed along perp(n)), mobilisation |f_t| / (mu f_n), overlap
    [lambda], and the force vector fx, fy on this grain); ``floor``: the floor's force
    (0, 0 off the floor); ``weight`` (0, -m_i g); ``net``: their sum, which is
    ``pile.net_forces()[grain]``; ``residual`` = |net| / (m_i g), the quantity the
    relaxation brings below its tolerance.
    """

    grain: int
    contacts: dict[str, np.ndarray]
    floor: np.ndarray
    weight: np.ndarray
    net: np.ndarray
    residual: float


def grain_forces(pile: Pile, grain: int) -> GrainForces:
    """Every force on ``grain`` (final state), split into its contacts, floor and weight."""
    if not 0 <= grain < pile.n:
        raise IndexError(f"grain {grain} out of range: the pile has {pile.n} grains")
    unit = weight_unit(pile)
    c = pile.contacts
    as_i, as_j = c.i == grain, c.j == grain
    rows = np.nonzero(as_i | as_j)[0]
    sign = np.where(as_i[rows], 1.0, -1.0)  # the stored force acts on i; j feels minus it
    partner = np.where(as_i[rows], c.j[rows], c.i[rows])
    force = sign[:, None] * c.force[rows] / unit
    towards = pile.x[partner] - pile.x[grain]
    nhat = towards / np.linalg.norm(towards, axis=1)[:, None]
    that = np.column_stack([-nhat[:, 1], nhat[:, 0]])
    f_n = -np.einsum("kd,kd->k", force, nhat)  # a repulsion pushes away from the partner
    f_t = np.einsum("kd,kd->k", force, that)
    mu = pile.params.model.mu
    with np.errstate(divide="ignore", invalid="ignore"):
        mobilisation = np.where(f_n > 0, np.abs(f_t) / (mu * f_n), np.nan)
    floor = np.zeros(2)
    on_floor = np.nonzero(pile.floor.i == grain)[0]
    if len(on_floor):
        floor = pile.floor.force[on_floor].sum(axis=0) / unit
    weight = np.array([0.0, -pile.mass[grain] * pile.params.model.g / unit])
    net = force.sum(axis=0) + floor + weight
    own_weight = pile.mass[grain] * pile.params.model.g / unit
    return GrainForces(
        grain=grain,
        contacts={
            "partner": partner,
            "f_n": f_n,
            "f_t": f_t,
            "mobilisation": mobilisation,
            "overlap": c.overlap[rows],
            "fx": force[:, 0],
            "fy": force[:, 1],
        },
        floor=floor,
        weight=weight,
        net=net,
        residual=float(np.hypot(*net) / own_weight),
    )


def psi_segments(pile: Pile) -> dict[str, np.ndarray] | None:
    """The major principal axis Psi in each covered plaquette of ``an.stress_field`` as a
    short segment (as the psi scene draws it), with Y; None for a pile too small for
    the field's triangle fit."""
    try:
        sf = an.stress_field([pile])
    except ValueError:
        return None
    X, Yc = np.meshgrid(sf.x, sf.y)
    ok = (sf.coverage >= 0.5) & np.isfinite(sf.psi) & np.isfinite(sf.Y)
    half = 0.4 * sf.grid.side
    psi = sf.psi[ok]
    d = half * np.column_stack([np.sin(psi), -np.cos(psi)])  # angle psi from z (down)
    ctr = np.column_stack([X[ok], Yc[ok]])
    return {
        "x0": ctr[:, 0] - d[:, 0],
        "y0": ctr[:, 1] - d[:, 1],
        "x1": ctr[:, 0] + d[:, 0],
        "y1": ctr[:, 1] + d[:, 1],
        "Y": sf.Y[ok],
        "psi": psi,
    }


def y_scale_half_width(y: np.ndarray) -> float:
    """Half-width of the diverging colour scale centred at Y = 1: at least 1 (so that
    Y = 0 is the end of the scale) and wide enough for every value shown."""
    finite = y[np.isfinite(y)]
    return max(1.0, float(np.max(np.abs(finite - 1.0)))) if len(finite) else 1.0


def base_pressure_columns(pile: Pile) -> dict[str, np.ndarray] | None:
    """``an.base_pressure`` of the pile (x [lambda], p normalised); None off the floor."""
    try:
        bp = an.base_pressure(pile)
    except ValueError:
        return None
    return {"x": bp.x, "p": bp.p}


def differing_params(piles: list[Pile]) -> dict[str, list[str]]:
    """The parameters whose values differ between the piles, name -> one text per pile."""
    flats = [p.params.flat() for p in piles]
    names = [k for k in flats[0] if len({repr(f[k]) for f in flats}) > 1]
    return {k: [f"{f[k]}" for f in flats] for k in names}
