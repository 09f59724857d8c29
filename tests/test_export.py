"""Exports (taichipile.export) read back by their own readers, Pile.from_arrays, reprs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import taichipile as tp
from taichipile import analysis as an
from taichipile.export import TYPES, export, grain_forces

REFERENCE = Path(__file__).resolve().parents[1] / "recordings" / "reference_n300_mu1.h5"


@pytest.fixture(scope="module")
def pile():
    return tp.load(REFERENCE)


def _frames(pile):
    return [p for _, p in pile.snapshots]


def test_gsd_frames_positions_and_contacts(pile, tmp_path):
    gsd_hoomd = pytest.importorskip("gsd.hoomd")
    (path,) = export(pile, tmp_path / "pile.gsd", "gsd")
    frames = _frames(pile)
    with gsd_hoomd.open(str(path), "r") as traj:
        assert len(traj) == len(frames)  # the last snapshot is the final state
        for k, (fr, pos) in enumerate(zip(traj, frames)):
            if k < len(frames) - 1:
                assert len(fr.log["contacts/force"]) == 0 and fr.bonds.N == 0
            n = len(pos)
            assert fr.particles.N == n and fr.configuration.step == n
            assert fr.configuration.dimensions == 2
            np.testing.assert_allclose(fr.particles.position[:, :2], pos, rtol=0, atol=2e-5)
            np.testing.assert_array_equal(fr.particles.position[:, 2], 0)
            np.testing.assert_allclose(fr.particles.diameter, 2 * pile.radius[:n], rtol=1e-7)
            names = np.array(fr.particles.types)[fr.particles.typeid]
            assert np.all((names == "large") == (pile.radius[:n] > 1.2))
            half = np.array(fr.configuration.box[:2]) / 2
            assert np.all(np.abs(fr.particles.position[:, :2]) < half)
        last = traj[-1]
    c = pile.contacts
    assert last.bonds.N == len(c)
    np.testing.assert_array_equal(last.bonds.group, np.c_[c.i, c.j])
    np.testing.assert_array_equal(last.log["contacts/force"], c.force)
    np.testing.assert_array_equal(last.log["floor/grain"], pile.floor.i)
    np.testing.assert_array_equal(last.log["floor/force"], pile.floor.force)


def _read_lammps(path: Path) -> list[tuple[int, list[str], np.ndarray]]:
    """A tiny dump reader: (timestep, columns, rows) per frame."""
    lines = path.read_text().splitlines()
    out, k = [], 0
    while k < len(lines):
        assert lines[k] == "ITEM: TIMESTEP"
        step, count = int(lines[k + 1]), int(lines[k + 3])
        assert lines[k + 4].startswith("ITEM: BOX BOUNDS")
        cols = lines[k + 8].split()[2:]
        rows = np.array([[float(v) for v in ln.split()] for ln in lines[k + 9 : k + 9 + count]])
        out.append((step, cols, rows.reshape(count, len(cols))))
        k += 9 + count
    return out


def test_lammps_dumps_read_back(pile, tmp_path):
    atoms, local = export(pile, tmp_path / "pile", "lammps")
    frames = _frames(pile)
    dumped = _read_lammps(atoms)
    assert [d[0] for d in dumped] == [len(f) for f in frames]
    for (_, cols, rows), pos in zip(dumped, frames):
        assert cols == ["id", "type", "x", "y", "z", "radius", "mass"]
        n = len(pos)
        np.testing.assert_array_equal(rows[:, 0], np.arange(1, n + 1))
        np.testing.assert_array_equal(rows[:, 2:4], pos)  # %.17g round-trips
        np.testing.assert_array_equal(rows[:, 5], pile.radius[:n])
        np.testing.assert_array_equal(rows[:, 6], pile.mass[:n])
        np.testing.assert_array_equal(rows[:, 1], 1 + (pile.radius[:n] > 1.2))
    ((step, cols, rows),) = _read_lammps(local)
    assert step == pile.n and cols == ["id1", "id2", "fx", "fy", "overlap", "spring"]
    c = pile.contacts
    np.testing.assert_array_equal(rows[:, 0:2] - 1, np.c_[c.i, c.j])
    np.testing.assert_array_equal(rows[:, 2:4], c.force)
    np.testing.assert_array_equal(rows[:, 4], c.overlap)


def _read_extxyz(path: Path) -> list[tuple[str, list[list[str]]]]:
    lines = path.read_text().splitlines()
    out, k = [], 0
    while k < len(lines):
        n = int(lines[k])
        out.append((lines[k + 1], [ln.split() for ln in lines[k + 2 : k + 2 + n]]))
        k += 2 + n
    return out


def test_extxyz_reads_back_with_forces(pile, tmp_path):
    (path,) = export(pile, tmp_path / "pile.xyz", "extxyz")
    frames = _frames(pile)
    read = _read_extxyz(path)
    assert len(read) == len(frames)
    for (comment, rows), pos in zip(read, frames):
        assert 'pbc="F F F"' in comment and "Lattice=" in comment
        n = len(pos)
        assert [r[0] for r in rows] == [TYPES[int(r > 1.2)] for r in pile.radius[:n]]
        vals = np.array([[float(v) for v in r[1:]] for r in rows])
        np.testing.assert_array_equal(vals[:, 0:2], pos)
        np.testing.assert_array_equal(vals[:, 3], pile.radius[:n])
    comment, rows = read[-1]
    assert "force:R:3" in comment
    force = np.array([[float(v) for v in r[6:8]] for r in rows])
    np.testing.assert_array_equal(force, grain_forces(pile))
    # the grains' contact forces carry the weight (the pile is in balance)
    g, tol = pile.params.model.g, pile.params.relax.tol  # each grain balanced to tol m g
    weight = pile.total_mass * g
    assert force[:, 1].sum() == pytest.approx(weight, abs=tol * g * pile.mass.sum())


def test_unknown_format_is_refused(pile, tmp_path):
    with pytest.raises(ValueError, match="fmt='vtk' is invalid: allowed values are gsd"):
        export(pile, tmp_path / "p", "vtk")


def test_from_arrays_gives_the_same_analyses(pile):
    c, f = pile.contacts, pile.floor
    # another code's convention: each pair as (j, i) with the force on j
    other = tp.Pile.from_arrays(
        pile.x, pile.radius, pile.mass, contacts=(c.j, c.i, -c.force), floor=(f.i, f.force),
        params=pile.params,
    )  # fmt: skip
    np.testing.assert_array_equal(other.contacts.i, c.i)
    np.testing.assert_array_equal(other.contacts.force, c.force)
    np.testing.assert_allclose(other.contacts.overlap, c.overlap, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(other.net_forces(), pile.net_forces(), atol=1e-15)
    assert an.angle_of_repose(other).value == an.angle_of_repose(pile).value
    np.testing.assert_array_equal(an.base_pressure(other).p, an.base_pressure(pile).p)
    default = tp.Pile.from_arrays(pile.x, pile.radius)
    np.testing.assert_allclose(default.mass, pile.mass)  # m proportional to r^2
    with pytest.raises(ValueError, match="radius has 3 values for 300 grains"):
        tp.Pile.from_arrays(pile.x, pile.radius[:3])


def test_reprs_are_short(pile):
    text = repr(pile)
    assert len(text) < 200 and "n=300" in text and "mu=1" in text and "complete" in text
    assert repr(pile.snapshots) == f"Snapshots({len(pile.snapshots)} frames, 50 to 300 grains)"
    html = pile._repr_html_()
    assert html.startswith("<table>") and "300 of 300" in html
