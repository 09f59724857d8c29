"""Exports of a pile to the formats other tools open: GSD, LAMMPS dumps, extended XYZ.

OVITO has no H5MD reader and MDAnalysis refuses 2-D boxes, so a recording is written out.
The frames are the growth snapshots, then the final static state unless the last snapshot
already is it; ``frames`` picks ``"all"``, ``"last"`` or one frame ``K`` (0 the first,
-1 the last). A frame has the first ``n`` grains of the pile; with ``fixed_n`` every frame
has all N grains instead, those not yet grown at their final position and flagged
``present = 0`` (what MDAnalysis needs to iterate a trajectory). Each frame carries its
own contacts where the recording has them (:func:`frame_forces`); a frame without them
has no bonds and NaN forces. Per format (docs/interop.md says which tool reads which):

* ``gsd`` (HOOMD schema; the ``[export]`` extra): diameter = 2 r, mass, types
  ``small`` / ``large``; the contacts as bonds with ``log/bonds/{force,overlap,spring}``
  (the force on ``bonds.group[:, 0]`` from ``group[:, 1]``); per grain
  ``log/particles/{force,floor,floor_force,pressure}`` (and ``present`` with
  ``fixed_n``). OVITO imports those as bond and particle properties. Positions are
  float32, as GSD stores them; the box is centred on the origin (GSD cannot place it)
  with a margin of :data:`GSD_MARGIN` large radii, so no pair of grains closer than
  twice that wraps.
* ``lammps``: ``dump custom`` text of every frame (``id type x y z radius mass``; ids
  from 1, as LAMMPS counts) and a ``dump local`` of the same frames' contacts
  (``ITEM: NUMBER OF BONDS``, columns ``id1 id2 fx fy overlap spring``) with matching
  timesteps, for OVITO's Load trajectory modifier. ``path`` names the atoms dump (``.dump``
  added when it has no suffix); the contacts go to ``NAME.contacts<suffix>``.
* ``extxyz``: ``species pos radius mass`` and, where known, ``force floor floor_force
  pressure``; ``Lattice`` and ``Origin`` put the cell's lower edge on the floor (y = 0)
  with a non-zero third vector, ``pbc="F F F"``.

Per-grain quantities: ``force`` the summed contact and floor force on the grain (its
weight not included), ``floor`` 1 on the floor, 0 off it, -1 where unknown,
``floor_force`` the floor's force on it, ``pressure`` the trace / 2 of its contact stress
(:func:`taichipile.analysis.grain_stress`). Storage frame as in the recording: x
horizontal from the axis, y up from the floor, z = 0.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._io import staged
from .extras import require
from .pile import Contacts, FloorContacts, Pile

FORMATS = ("gsd", "lammps", "extxyz")
TYPES = ("small", "large")
SUFFIXES = {"gsd": ".gsd", "lammps": ".dump", "extxyz": ".xyz"}
#: the GSD box's margin beyond the grains, in large radii (see the module docstring)
GSD_MARGIN = 4.0


@dataclass(frozen=True)
class Frame:
    """One exported frame: ``n`` grains present (the pile's first n), positions ``x``
    of every grain written (n of them, or all N with ``fixed_n``), and the contacts and
    floor contacts among the present grains (None where the recording has none)."""

    n: int
    x: np.ndarray
    contacts: Contacts | None
    floor: FloorContacts | None

    @property
    def step(self) -> int:
        """The frame's timestep in every format: the number of grains grown."""
        return self.n

    @property
    def present(self) -> np.ndarray:
        """1 for the grains already grown, 0 for those written at their final place."""
        return (np.arange(len(self.x)) < self.n).astype(np.uint8)


def frame_forces(pile: Pile, k: int) -> tuple[Contacts, FloorContacts] | None:
    """The contacts and floor contacts of snapshot ``k``, or None when the recording
    kept positions only: the one place the exports read a snapshot's forces.

    Overlaps follow from the snapshot's positions; tangential springs are not kept with
    snapshots (NaN)."""
    reader = getattr(pile.snapshots, "contacts", None)
    recorded = reader(k) if callable(reader) else None
    if recorded is None:
        return None
    x, r = pile.snapshots.positions(k), pile.radius
    pairs = np.asarray(recorded.pairs, np.int64).reshape(-1, 2)
    i, j = pairs[:, 0], pairs[:, 1]
    overlap = r[i] + r[j] - np.hypot(*(x[j] - x[i]).T)
    force = np.asarray(recorded.force, float).reshape(-1, 2)
    contacts = Contacts(i, j, overlap, np.full(len(i), np.nan), force)
    fi = np.asarray(recorded.floor, np.int64).reshape(-1)
    ff = np.asarray(recorded.floor_force, float).reshape(-1, 2)
    return contacts, FloorContacts(fi, r[fi] - x[fi, 1], np.full(len(fi), np.nan), ff)


def _all_frames(pile: Pile) -> list[tuple[np.ndarray, int | None]]:
    """(positions, snapshot index or None for the final state) of every frame."""
    frames: list[tuple[np.ndarray, int | None]] = [
        (np.asarray(pile.snapshots.positions(k), float), k) for k in range(len(pile.snapshots))
    ]
    last = frames[-1][0] if frames else None
    if last is None or len(last) != pile.n or not np.array_equal(last, pile.x):
        frames.append((np.asarray(pile.x, float), None))
    return frames


def frame_indices(count: int, frames: str | int = "all") -> list[int]:
    """Which of ``count`` frames ``frames`` picks: ``"all"``, ``"last"`` or one index K
    (negative from the end).

    >>> frame_indices(4, "last"), frame_indices(4, 1), frame_indices(4, -2)
    ([3], [1], [2])
    >>> frame_indices(4, 7)
    Traceback (most recent call last):
    ...
    ValueError: frames=7 is out of range: this pile has 4 frames (0 to 3, or -4 to -1)
    """
    if frames == "all":
        return list(range(count))
    if frames == "last":
        return [count - 1]
    if isinstance(frames, str):
        try:
            frames = int(frames)
        except ValueError:
            raise ValueError(
                f"frames={frames!r} is invalid: expected all, last or an integer"
            ) from None
    if not -count <= frames < count:
        raise ValueError(
            f"frames={frames} is out of range: this pile has {count} frames "
            f"(0 to {count - 1}, or {-count} to -1)"
        )
    return [frames % count]


def export_frames(pile: Pile, frames: str | int = "all", fixed_n: bool = False) -> list[Frame]:
    """The frames an export writes (see the module docstring for ``frames``, ``fixed_n``)."""
    every = _all_frames(pile)
    out = []
    for k in frame_indices(len(every), frames):
        pos, snapshot = every[k]
        n = len(pos)
        final = snapshot is None or (n == pile.n and np.array_equal(pos, pile.x))
        # the final state's own contacts (with their springs), else the snapshot's
        forces = (pile.contacts, pile.floor) if final else frame_forces(pile, snapshot)
        contacts, floor = forces if forces is not None else (None, None)
        x = np.concatenate([pos, pile.x[n:]]) if fixed_n else pos
        out.append(Frame(n=n, x=x, contacts=contacts, floor=floor))
    return out


def _types(pile: Pile) -> np.ndarray:
    """0 for small grains, 1 for large ones (by the model's radii)."""
    m = pile.params.model
    return (pile.radius > 0.5 * (m.radius_small + m.radius_large)).astype(np.int64)


def _bounds(pile: Pile, frames: list[Frame]) -> tuple[float, float, float, float]:
    """(hx, ylo, yhi, r): every grain of every frame lies in [-hx, hx] x [ylo, yhi] with a
    margin of two largest radii (r); ylo is the floor (0) unless a centre lies below it."""
    r = float(pile.radius.max()) if pile.n else 1.0
    xs = [f.x for f in frames if len(f.x)] or [np.zeros((1, 2))]
    hx = max(float(np.abs(x[:, 0]).max()) for x in xs) + 2 * r
    yhi = max(float(x[:, 1].max()) for x in xs) + 2 * r
    ymin = min(float(x[:, 1].min()) for x in xs)
    ylo = 0.0 if ymin >= 0 else ymin - 2 * r
    return hx, ylo, yhi, r


@dataclass(frozen=True)
class ParticleFields:
    """Per-grain quantities of one frame (NaN, floor -1, where its forces are unknown)."""

    force: np.ndarray  # (M, 2) summed contact and floor force
    floor: np.ndarray  # (M,) int8: 1 on the floor, 0 off it, -1 unknown
    floor_force: np.ndarray  # (M, 2)
    pressure: np.ndarray  # (M,)


def particle_fields(pile: Pile, frame: Frame) -> ParticleFields:
    """The per-grain quantities of ``frame`` for its M = len(frame.x) grains."""
    m = len(frame.x)
    if frame.contacts is None or frame.floor is None:
        nan2 = np.full((m, 2), np.nan)
        return ParticleFields(nan2, np.full(m, -1, np.int8), nan2.copy(), np.full(m, np.nan))
    from .analysis import grain_stress

    n = frame.n
    state = dataclasses.replace(
        pile,
        x=frame.x[:n],
        radius=pile.radius[:n],
        mass=pile.mass[:n],
        contacts=frame.contacts,
        floor=frame.floor,
    )
    _, p = grain_stress(state)
    force, floor_force = np.zeros((m, 2)), np.zeros((m, 2))
    c, fl = frame.contacts, frame.floor
    np.add.at(force, c.i, c.force)
    np.add.at(force, c.j, -c.force)
    np.add.at(force, fl.i, fl.force)
    np.add.at(floor_force, fl.i, fl.force)
    on_floor = np.zeros(m, np.int8)
    on_floor[fl.i] = 1
    pressure = np.full(m, np.nan)
    pressure[:n] = p
    force[n:] = floor_force[n:] = np.nan
    on_floor[n:] = -1
    return ParticleFields(force, on_floor, floor_force, pressure)


def grain_forces(pile: Pile) -> np.ndarray:
    """(N, 2) summed contact and floor force on each grain (net force minus gravity)."""
    f = pile.net_forces()
    f[:, 1] += pile.mass * pile.params.model.g
    return f


@contextlib.contextmanager
def _created(path: Path) -> Iterator[Path]:
    """The one place the exports create a file: yields the path to write ``path``'s
    content to (``path`` itself; an atomic writer would yield a temporary beside it)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    yield path


def export_paths(path: str | Path, fmt: str) -> list[Path]:
    """The files :func:`export` writes for ``path`` in ``fmt`` (lammps: two dumps).

    >>> [p.name for p in export_paths("run/pile", "lammps")]
    ['pile.dump', 'pile.contacts.dump']
    >>> [p.name for p in export_paths("run/pile.lammps", "lammps")]
    ['pile.lammps', 'pile.contacts.lammps']
    """
    path = Path(path)
    if fmt == "lammps":
        atoms = path if path.suffix else path.with_suffix(".dump")
        return [atoms, atoms.with_suffix(".contacts" + atoms.suffix)]
    return [path]


def export(
    pile: Pile, path: str | Path, fmt: str, frames: str | int = "all", fixed_n: bool = False
) -> list[Path]:
    """Write ``pile`` in format ``fmt`` (one of FORMATS); returns the files written.

    ``frames``: ``"all"``, ``"last"`` or one frame index; ``fixed_n``: every frame with
    all N grains (see the module docstring). Each file is written whole, then renamed
    into place (:func:`taichipile._io.staged`): a full disk leaves no truncated output;
    an output that is a symbolic link or the pile's own recording (``pile.source``, hard
    links included) is refused."""
    if fmt not in FORMATS:
        raise ValueError(f"fmt={fmt!r} is invalid: allowed values are {', '.join(FORMATS)}")
    path = Path(path)
    writer = {"gsd": to_gsd, "lammps": to_lammps, "extxyz": to_extxyz}[fmt]
    inputs = [pile.source] if getattr(pile, "source", None) is not None else []
    with staged(export_paths(path, fmt), inputs=inputs) as folder:
        writer(pile, folder / path.name, frames=frames, fixed_n=fixed_n)
    return export_paths(path, fmt)


def _xyz0(a: np.ndarray) -> np.ndarray:
    """(M, 2) vectors as (M, 3) with z = 0."""
    return np.c_[a, np.zeros(len(a))]


def _gsd_frame(gsd_hoomd, pile: Pile, frame: Frame, box: list[float], fixed_n: bool):
    types = _types(pile)
    m = len(frame.x)
    c = frame.contacts if frame.contacts is not None else Contacts.empty()
    fields = particle_fields(pile, frame)
    fr = gsd_hoomd.Frame()
    fr.configuration.step = frame.step
    fr.configuration.dimensions = 2
    fr.configuration.box = box
    fr.particles.N = m
    fr.particles.types = list(TYPES)
    fr.particles.typeid = types[:m].astype(np.uint32)
    fr.particles.position = _xyz0(frame.x).astype(np.float32)
    fr.particles.diameter = (2 * pile.radius[:m]).astype(np.float32)
    fr.particles.mass = pile.mass[:m].astype(np.float32)
    fr.bonds.N = len(c)
    fr.bonds.types = ["contact"]
    fr.bonds.typeid = np.zeros(len(c), np.uint32)
    fr.bonds.group = np.c_[c.i, c.j].astype(np.uint32).reshape(-1, 2)
    # GSD readers take a frame's missing log entries from frame 0: every frame has all
    fr.log["bonds/force"] = _xyz0(np.asarray(c.force, float).reshape(-1, 2))
    fr.log["bonds/overlap"] = np.asarray(c.overlap, np.float64)
    fr.log["bonds/spring"] = np.asarray(c.spring, np.float64)
    fr.log["particles/force"] = _xyz0(fields.force)
    fr.log["particles/floor"] = fields.floor
    fr.log["particles/floor_force"] = _xyz0(fields.floor_force)
    fr.log["particles/pressure"] = fields.pressure
    if fixed_n:
        fr.log["particles/present"] = frame.present
    return fr


def to_gsd(pile: Pile, path: Path, frames: str | int = "all", fixed_n: bool = False) -> list[Path]:
    """GSD (HOOMD schema) file of the chosen frames."""
    gsd_hoomd = require("gsd.hoomd", "export")
    chosen = export_frames(pile, frames, fixed_n)
    hx, ylo, yhi, r = _bounds(pile, chosen)
    margin = (GSD_MARGIN - 2) * r
    hy = max(yhi, -ylo)
    box = [2 * (hx + margin), 2 * (hy + margin), 0.0, 0.0, 0.0, 0.0]
    with _created(Path(path)) as target, gsd_hoomd.open(str(target), mode="w") as out:
        for frame in chosen:
            out.append(_gsd_frame(gsd_hoomd, pile, frame, box, fixed_n))
    return [Path(path)]


def _lammps_header(step: int, what: str, count: int, bounds: tuple) -> list[str]:
    hx, ylo, yhi, _ = bounds
    return [
        "ITEM: TIMESTEP",
        str(step),
        f"ITEM: NUMBER OF {what}",
        str(count),
        "ITEM: BOX BOUNDS ff ff pp",
        f"{-hx:.17g} {hx:.17g}",
        f"{ylo:.17g} {yhi:.17g}",
        "-0.5 0.5",
    ]


def to_lammps(
    pile: Pile, path: Path, frames: str | int = "all", fixed_n: bool = False
) -> list[Path]:
    """LAMMPS ``dump custom`` (grains) and ``dump local`` (contacts) of the same frames."""
    atoms, local = export_paths(path, "lammps")
    chosen = export_frames(pile, frames, fixed_n)
    bounds = _bounds(pile, chosen)
    types = _types(pile) + 1
    r, m = pile.radius, pile.mass
    lines: list[str] = []
    rows: list[str] = []
    for frame in chosen:
        pos, count = frame.x, len(frame.x)
        lines += _lammps_header(frame.step, "ATOMS", count, bounds)
        lines.append("ITEM: ATOMS id type x y z radius mass" + (" present" if fixed_n else ""))
        present = frame.present
        lines += [
            f"{i + 1} {types[i]} {pos[i, 0]:.17g} {pos[i, 1]:.17g} 0 {r[i]:.17g} {m[i]:.17g}"
            + (f" {present[i]}" if fixed_n else "")
            for i in range(count)
        ]
        c = frame.contacts if frame.contacts is not None else Contacts.empty()
        rows += _lammps_header(frame.step, "BONDS", len(c), bounds)
        rows.append("ITEM: BONDS id1 id2 fx fy overlap spring")
        rows += [
            f"{c.i[k] + 1} {c.j[k] + 1} {c.force[k, 0]:.17g} {c.force[k, 1]:.17g} "
            f"{c.overlap[k]:.17g} {c.spring[k]:.17g}"
            for k in range(len(c))
        ]
    with _created(atoms) as target:
        target.write_text("\n".join(lines) + "\n")
    with _created(local) as target:
        target.write_text("\n".join(rows) + "\n")
    return [atoms, local]


def _xyz_cell(hx: float, ylo: float, yhi: float, r: float) -> str:
    """The cell [-hx, hx] x [ylo, yhi] x [-r, r]: lower edge on the floor, z non-zero."""
    return (
        f'Lattice="{2 * hx:.17g} 0 0 0 {yhi - ylo:.17g} 0 0 0 {2 * r:.17g}" '
        f'Origin="{-hx:.17g} {ylo:.17g} {-r:.17g}"'
    )


def to_extxyz(
    pile: Pile, path: Path, frames: str | int = "all", fixed_n: bool = False
) -> list[Path]:
    """Extended XYZ of the chosen frames, with per-grain forces where known."""
    chosen = export_frames(pile, frames, fixed_n)
    cell = _xyz_cell(*_bounds(pile, chosen))
    types = _types(pile)
    out: list[str] = []
    for frame in chosen:
        pos, count = frame.x, len(frame.x)
        known = frame.contacts is not None
        props = "species:S:1:pos:R:3:radius:R:1:mass:R:1" + (":present:I:1" if fixed_n else "")
        if known:
            props += ":force:R:3:floor:I:1:floor_force:R:3:pressure:R:1"
            fields = particle_fields(pile, frame)
        out += [str(count), f'{cell} Properties={props} pbc="F F F" grains={frame.n}']
        for i in range(count):
            row = (
                f"{TYPES[types[i]]} {pos[i, 0]:.17g} {pos[i, 1]:.17g} 0 {pile.radius[i]:.17g} "
                f"{pile.mass[i]:.17g}"
            )
            if fixed_n:
                row += f" {frame.present[i]}"
            if known:
                f, ff = fields.force[i], fields.floor_force[i]
                row += (
                    f" {f[0]:.17g} {f[1]:.17g} 0 {fields.floor[i]} {ff[0]:.17g} {ff[1]:.17g} 0"
                    f" {fields.pressure[i]:.17g}"
                )
            out.append(row)
    with _created(Path(path)) as target:
        target.write_text("\n".join(out) + "\n")
    return [Path(path)]
