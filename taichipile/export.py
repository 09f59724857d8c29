"""Exports of a pile to the formats other tools open: GSD, LAMMPS dumps, extended XYZ.

OVITO has no H5MD reader and MDAnalysis refuses 2-D boxes, so a recording is written out:

* ``gsd``: one frame per growth snapshot (the particle count grows from frame to frame),
  the last frame the final static state with its contacts as bonds; diameter = 2 r,
  types ``small`` / ``large``, the contact forces in the frame's log
  (``log/contacts/force``, the force on ``bonds.group[:, 0]`` from ``group[:, 1]``) and
  the floor's in ``log/floor/{grain,force}``. Positions are float32, as GSD stores them.
  Needs the ``gsd`` package (the ``[export]`` extra).
* ``lammps``: ``dump custom`` text of every snapshot (``id type x y z radius mass``; ids
  from 1, as LAMMPS counts) and a ``dump local`` of the final contacts
  (``id1 id2 fx fy overlap spring``), as ``NAME.dump`` and ``NAME.contacts.dump``.
* ``extxyz``: every snapshot, with ``species``, ``pos``, ``radius`` and ``mass``; the last
  frame adds ``force``, the summed contact and floor force on each grain (the weight is
  not in it).

Storage frame as in the recording: x horizontal from the axis, y up from the floor, z = 0.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._io import staged
from .extras import require
from .pile import Contacts, FloorContacts, Pile

FORMATS = ("gsd", "lammps", "extxyz")
TYPES = ("small", "large")


def _types(pile: Pile) -> np.ndarray:
    """0 for small grains, 1 for large ones (by the model's radii)."""
    m = pile.params.model
    return (pile.radius > 0.5 * (m.radius_small + m.radius_large)).astype(np.int64)


def _frames(pile: Pile) -> list[np.ndarray]:
    """Snapshot positions, then the final state unless the last snapshot already is it."""
    frames = [np.asarray(p, float) for _, p in pile.snapshots]
    if not frames or len(frames[-1]) != pile.n or not np.array_equal(frames[-1], pile.x):
        frames.append(np.asarray(pile.x, float))
    return frames


def _box(pile: Pile) -> tuple[float, float]:
    """Half-widths enclosing every grain of every frame: x in [-hx, hx], y in [-hy, hy]."""
    r = float(pile.radius.max()) if pile.n else 1.0
    hx = float(np.abs(pile.x[:, 0]).max()) + 2 * r if pile.n else 2 * r
    hy = float(pile.x[:, 1].max()) + 2 * r if pile.n else 2 * r
    for p in _frames(pile):
        if len(p):
            hx = max(hx, float(np.abs(p[:, 0]).max()) + 2 * r)
            hy = max(hy, float(np.abs(p[:, 1]).max()) + 2 * r)
    return hx, hy


def grain_forces(pile: Pile) -> np.ndarray:
    """(N, 2) summed contact and floor force on each grain (net force minus gravity)."""
    f = pile.net_forces()
    f[:, 1] += pile.mass * pile.params.model.g
    return f


SUFFIXES = {"gsd": ".gsd", "lammps": ".dump", "extxyz": ".xyz"}


def export_paths(path: str | Path, fmt: str) -> list[Path]:
    """The files :func:`export` writes for ``path`` in ``fmt`` (lammps: two dumps).

    >>> [p.name for p in export_paths("run/pile.h5", "lammps")]
    ['pile.dump', 'pile.contacts.dump']
    """
    path = Path(path)
    if fmt == "lammps":
        return [path.with_suffix(".dump"), path.with_suffix(".contacts.dump")]
    return [path]


def export(pile: Pile, path: str | Path, fmt: str) -> list[Path]:
    """Write ``pile`` in format ``fmt`` (one of FORMATS); returns the files written.

    Each file is written whole, then renamed into place (:func:`taichipile._io.staged`):
    a full disk leaves no truncated output; an output that is a symbolic link or the
    pile's own recording (``pile.source``, hard links included) is refused."""
    if fmt not in FORMATS:
        raise ValueError(f"fmt={fmt!r} is invalid: allowed values are {', '.join(FORMATS)}")
    path = Path(path)
    writer = {"gsd": to_gsd, "lammps": to_lammps, "extxyz": to_extxyz}[fmt]
    inputs = [pile.source] if getattr(pile, "source", None) is not None else []
    with staged(export_paths(path, fmt), inputs=inputs) as folder:
        writer(pile, folder / path.name)
    return export_paths(path, fmt)


def to_gsd(pile: Pile, path: str | Path) -> list[Path]:
    """GSD (HOOMD schema) file, one frame per snapshot plus the final state."""
    gsd_hoomd = require("gsd.hoomd", "export")
    path = Path(path)
    hx, hy = _box(pile)
    types = _types(pile)
    frames = _frames(pile)
    none, floor0 = Contacts.empty(), FloorContacts.empty()
    with gsd_hoomd.open(str(path), mode="w") as out:
        for k, pos in enumerate(frames):
            n = len(pos)
            fr = gsd_hoomd.Frame()
            fr.configuration.step = n
            fr.configuration.dimensions = 2
            fr.configuration.box = [2 * hx, 2 * hy, 0.0, 0.0, 0.0, 0.0]
            fr.particles.N = n
            fr.particles.types = list(TYPES)
            fr.particles.typeid = types[:n].astype(np.uint32)
            fr.particles.position = np.c_[pos, np.zeros(n)].astype(np.float32)
            fr.particles.diameter = (2 * pile.radius[:n]).astype(np.float32)
            fr.particles.mass = pile.mass[:n].astype(np.float32)
            # GSD readers take a frame's missing log entries from frame 0, so every frame
            # carries them: empty for snapshots, whose contacts were not recorded
            c, f = (pile.contacts, pile.floor) if k == len(frames) - 1 else (none, floor0)
            fr.bonds.N = len(c)
            fr.bonds.types = ["contact"]
            fr.bonds.typeid = np.zeros(len(c), np.uint32)
            fr.bonds.group = np.c_[c.i, c.j].astype(np.uint32).reshape(-1, 2)
            fr.log["contacts/force"] = np.asarray(c.force, np.float64).reshape(-1, 2)
            fr.log["contacts/overlap"] = np.asarray(c.overlap, np.float64)
            fr.log["floor/grain"] = np.asarray(f.i, np.int64)
            fr.log["floor/force"] = np.asarray(f.force, np.float64).reshape(-1, 2)
            out.append(fr)
    return [path]


def _lammps_header(step: int, what: str, count: int, hx: float, hy: float) -> list[str]:
    return [
        "ITEM: TIMESTEP",
        str(step),
        f"ITEM: NUMBER OF {what}",
        str(count),
        "ITEM: BOX BOUNDS ff ff pp",
        f"{-hx:.17g} {hx:.17g}",
        f"{-hy:.17g} {hy:.17g}",
        "-0.5 0.5",
    ]


def to_lammps(pile: Pile, path: str | Path) -> list[Path]:
    """LAMMPS ``dump custom`` (snapshots) and ``dump local`` (final contacts) text files."""
    atoms, local = export_paths(path, "lammps")
    hx, hy = _box(pile)
    types = _types(pile) + 1
    lines: list[str] = []
    for pos in _frames(pile):
        n = len(pos)
        lines += _lammps_header(n, "ATOMS", n, hx, hy)
        lines.append("ITEM: ATOMS id type x y z radius mass")
        r, m = pile.radius, pile.mass
        lines += [
            f"{i + 1} {types[i]} {pos[i, 0]:.17g} {pos[i, 1]:.17g} 0 {r[i]:.17g} {m[i]:.17g}"
            for i in range(n)
        ]
    atoms.write_text("\n".join(lines) + "\n")
    c = pile.contacts
    rows = _lammps_header(pile.n, "ENTRIES", len(c), hx, hy)
    rows.append("ITEM: ENTRIES id1 id2 fx fy overlap spring")
    rows += [
        f"{c.i[k] + 1} {c.j[k] + 1} {c.force[k, 0]:.17g} {c.force[k, 1]:.17g} "
        f"{c.overlap[k]:.17g} {c.spring[k]:.17g}"
        for k in range(len(c))
    ]
    local.write_text("\n".join(rows) + "\n")
    return [atoms, local]


def to_extxyz(pile: Pile, path: str | Path) -> list[Path]:
    """Extended XYZ, every snapshot; the last frame with the grains' contact forces."""
    path = Path(path)
    hx, hy = _box(pile)
    types = _types(pile)
    frames = _frames(pile)
    force = grain_forces(pile)
    lattice = f'Lattice="{2 * hx:.17g} 0 0 0 {2 * hy:.17g} 0 0 0 0"'
    out: list[str] = []
    for k, pos in enumerate(frames):
        n = len(pos)
        last = k == len(frames) - 1
        props = "species:S:1:pos:R:3:radius:R:1:mass:R:1" + (":force:R:3" if last else "")
        out += [str(n), f'{lattice} Properties={props} pbc="F F F" grains={n}']
        for i in range(n):
            row = (
                f"{TYPES[types[i]]} {pos[i, 0]:.17g} {pos[i, 1]:.17g} 0 {pile.radius[i]:.17g} "
                f"{pile.mass[i]:.17g}"
            )
            if last:
                row += f" {force[i, 0]:.17g} {force[i, 1]:.17g} 0"
            out.append(row)
    path.write_text("\n".join(out) + "\n")
    return [path]
