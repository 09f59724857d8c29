"""The exports opened by the real readers (OVITO, freud, MDAnalysis: the ``[interop]``
extra), compared with the recording, and the snippets of docs/interop.md run as written.
Each test skips, saying which package is missing, where the extra is not installed."""

from __future__ import annotations

import dataclasses
import importlib.util
import os
import re
from pathlib import Path

import numpy as np
import pytest

import taichipile as tp
from taichipile import analysis as an
from taichipile.export import export, grain_forces

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "interop.md"
EXTRA = 'part of the [interop] extra: pip install "taichipile[interop]"'


def _installed(module: str) -> bool:
    return importlib.util.find_spec(module.split(".")[0]) is not None


def _need(module: str):
    if not _installed(module):
        pytest.skip(f"{module.split('.')[0]} is not installed ({EXTRA})")
    return importlib.import_module(module)


@pytest.fixture(scope="module")
def pile():
    return tp.load(tp.examples.reference())


@pytest.fixture(scope="module")
def forced(pile):
    """The reference pile with (made-up) forces at every snapshot, as the reader of a
    recording with snapshot forces provides them."""
    from test_export import _SnapshotsWithForces

    return dataclasses.replace(pile, snapshots=_SnapshotsWithForces(pile))


def _frames(pile):
    return [p for _, p in pile.snapshots]


def test_ovito_reads_gsd_frames_bonds_and_properties(forced, tmp_path):
    _need("gsd")
    io = _need("ovito.io")
    (path,) = export(forced, tmp_path / "p.gsd", "gsd")
    pipeline = io.import_file(str(path))
    assert pipeline.source.num_frames == len(forced.snapshots)
    for k, pos in enumerate(_frames(forced)):
        data = pipeline.compute(k)
        grains, bonds = data.particles, data.particles.bonds
        assert grains.count == len(pos) and data.attributes["Timestep"] == len(pos)
        np.testing.assert_allclose(grains.positions[:, :2], pos, atol=2e-5)
        np.testing.assert_allclose(grains["Radius"], forced.radius[: len(pos)], rtol=1e-6)
        c = forced.snapshots.contacts(k)
        np.testing.assert_array_equal(bonds.topology, c.pairs)
        np.testing.assert_allclose(bonds["force"][:, :2], c.force, rtol=1e-15)
        for name in ("force", "floor", "floor_force", "pressure"):
            assert name in grains, name
        assert set(np.flatnonzero(grains["floor"] == 1)) == set(c.floor)
    final = pipeline.compute(pipeline.source.num_frames - 1)
    np.testing.assert_allclose(final.particles["force"][:, :2], grain_forces(forced), atol=1e-15)
    np.testing.assert_allclose(final.particles["pressure"], an.grain_stress(forced)[1])


def test_ovito_puts_every_extxyz_grain_inside_its_cell(pile, tmp_path):
    io = _need("ovito.io")
    (path,) = export(pile, tmp_path / "p.xyz", "extxyz")
    pipeline = io.import_file(str(path))
    assert pipeline.source.num_frames == len(pile.snapshots)
    for k, pos in enumerate(_frames(pile)):
        data = pipeline.compute(k)
        cell = np.asarray(data.cell[...])
        assert cell[1, 3] == 0 and not any(data.cell.pbc)  # lower edge on the floor
        reduced = np.linalg.solve(cell[:, :3], (data.particles.positions - cell[:, 3]).T).T
        assert np.all((reduced > 0) & (reduced < 1)), f"frame {k}: grains outside the cell"
        np.testing.assert_allclose(data.particles.positions[:, :2], pos, rtol=1e-15, atol=1e-14)
    np.testing.assert_allclose(data.particles["Force"][:, :2], grain_forces(pile), atol=1e-15)


def test_ovito_loads_the_lammps_contacts_frame_by_frame(forced, tmp_path):
    io = _need("ovito.io")
    modifiers = _need("ovito.modifiers")
    atoms, local = export(forced, tmp_path / "p.lammps", "lammps")
    pipeline = io.import_file(str(atoms))
    contacts = modifiers.LoadTrajectoryModifier()
    pipeline.modifiers.append(contacts)
    columns = ["Particle Identifiers.1", "Particle Identifiers.2", "Force.1", "Force.2"]
    contacts.source.load(str(local), columns=columns + ["Overlap", "Spring"])
    assert pipeline.source.num_frames == len(forced.snapshots)
    for k, pos in enumerate(_frames(forced)):
        data = pipeline.compute(k)
        c = forced.snapshots.contacts(k)
        assert data.particles.count == len(pos)
        np.testing.assert_array_equal(data.particles.bonds.topology, c.pairs)
        np.testing.assert_allclose(data.particles.bonds["Force"], c.force, rtol=1e-15, atol=0)


def test_freud_finds_exactly_the_contacts(pile, tmp_path):
    gsd_hoomd = _need("gsd.hoomd")
    freud = _need("freud")
    (path,) = export(pile, tmp_path / "p.gsd", "gsd", frames="last")
    with gsd_hoomd.open(str(path)) as frames:
        frame = frames[0]
    box = freud.box.Box.from_box(frame.configuration.box, dimensions=2)
    points = frame.particles.position
    radius = frame.particles.diameter / 2
    # a query range far wider than a contact still joins no pair across the periodic box
    query = freud.locality.AABBQuery(box, points)
    nl = query.query(points, {"r_max": 11.0, "exclude_ii": True}).toNeighborList()
    i, j = nl.query_point_indices, nl.point_indices
    direct = np.hypot(*(points[j] - points[i])[:, :2].astype(float).T)  # never wrapped
    np.testing.assert_allclose(nl.distances, direct, rtol=1e-6)
    touching = (nl.distances < radius[i] + radius[j]) & (i < j)
    found = set(zip(i[touching].tolist(), j[touching].tolist()))
    assert found == set(zip(pile.contacts.i.tolist(), pile.contacts.j.tolist()))


def test_mdanalysis_iterates_fixed_n_and_reads_final_bonds(pile, tmp_path):
    _need("gsd")
    mda = _need("MDAnalysis")
    (growth,) = export(pile, tmp_path / "g.gsd", "gsd", fixed_n=True)
    (final,) = export(pile, tmp_path / "f.gsd", "gsd", frames="last")
    u = mda.Universe(str(growth))
    assert len(u.trajectory) == len(pile.snapshots) and len(u.atoms) == pile.n
    for ts, pos in zip(u.trajectory, _frames(pile)):
        n = ts.data["step"]
        assert n == len(pos)
        np.testing.assert_allclose(u.atoms.positions[:n, :2], pos, atol=2e-5)
        np.testing.assert_allclose(u.atoms.positions[n:, :2], pile.x[n:], atol=2e-5)
    v = mda.Universe(str(final))
    assert len(v.trajectory) == 1 and len(v.atoms) == pile.n
    np.testing.assert_array_equal(v.bonds.indices, np.c_[pile.contacts.i, pile.contacts.j])
    np.testing.assert_allclose(v.atoms.masses, pile.mass, rtol=1e-6)
    assert list(v.atoms.types[:4]) == ["small" if r < 1.2 else "large" for r in pile.radius[:4]]


def _snippets() -> list[tuple[str | None, str]]:
    """(the module a snippet needs or None, its code) of every python block of the page."""
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    out = []
    for code in blocks:
        need = re.match(r"# needs: (\S+)", code)
        out.append((need.group(1) if need else None, code))
    return out


def test_the_interop_page_snippets_run(tmp_path, monkeypatch):
    snippets = _snippets()
    assert len(snippets) >= 5 and {n for n, _ in snippets} >= {None, "ovito", "freud"}
    missing = sorted({n for n, _ in snippets if n and not _installed(n)})
    if not _installed("gsd"):
        pytest.skip(f"gsd is not installed ({EXTRA})")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for need, code in snippets:
        if need in missing:
            continue
        exec(compile(code, f"{DOC.name} ({need or 'setup'})", "exec"), namespace)
    assert sorted(os.listdir(tmp_path)) == sorted(
        ["pile.gsd", "final.gsd", "growth.gsd", "pile.dump", "pile.contacts.dump", "pile.xyz"]
    )
    if missing:
        pytest.skip(f"ran the snippets but those for {', '.join(missing)} ({EXTRA})")
