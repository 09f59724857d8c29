"""Exports (taichipile.export) read back by their own readers, Pile.from_arrays, reprs."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import taichipile as tp
from taichipile import analysis as an
from taichipile.export import GSD_MARGIN, TYPES, export, grain_forces

REFERENCE = Path(__file__).resolve().parents[1] / "recordings" / "reference_n300_mu1.h5"


@pytest.fixture(scope="module")
def pile():
    return tp.load(REFERENCE)


def _frames(pile):
    return [p for _, p in pile.snapshots]


class _SnapshotsWithForces(tp.Snapshots):
    """Snapshots whose reader provides per-snapshot contacts (made-up forces: the final
    contacts among the snapshot's grains, times k + 1; the last snapshot, the final state,
    its own), as a recording with forces does."""

    def __init__(self, pile):
        frames = [p for _, p in pile.snapshots]
        super().__init__(pile.snapshots.n, lambda k: frames[k])
        self._pile = pile

    def contacts(self, k):
        from types import SimpleNamespace

        c, f, n = self._pile.contacts, self._pile.floor, self.n[k]
        keep, on = (c.j < n), f.i < n
        scale = 1 if n == self._pile.n else k + 1
        return SimpleNamespace(
            pairs=np.c_[c.i[keep], c.j[keep]],
            force=c.force[keep] * scale,
            floor=f.i[on],
            floor_force=f.force[on] * scale,
        )


@pytest.fixture(scope="module")
def forced(pile):
    """The reference pile with forces at every snapshot."""
    return dataclasses.replace(pile, snapshots=_SnapshotsWithForces(pile))


def _bond_pairs(pile, k):
    c = pile.snapshots.contacts(k)
    return np.asarray(c.pairs), np.asarray(c.force)


def test_gsd_frames_positions_and_contacts(pile, tmp_path):
    gsd_hoomd = pytest.importorskip("gsd.hoomd")
    (path,) = export(pile, tmp_path / "pile.gsd", "gsd")
    frames = _frames(pile)
    r_large = pile.radius.max()
    with gsd_hoomd.open(str(path), "r") as traj:
        assert len(traj) == len(frames)  # the last snapshot is the final state
        for k, (fr, pos) in enumerate(zip(traj, frames)):
            n = len(pos)
            if k < len(frames) - 1:  # no forces recorded with these snapshots
                assert fr.bonds.N == 0 and len(fr.log["bonds/force"]) == 0
                assert np.all(np.isnan(fr.log["particles/force"][:, :2]))
                assert np.all(fr.log["particles/floor"] == -1)
            assert fr.particles.N == n and fr.configuration.step == n
            assert fr.configuration.dimensions == 2
            np.testing.assert_allclose(fr.particles.position[:, :2], pos, rtol=0, atol=2e-5)
            np.testing.assert_array_equal(fr.particles.position[:, 2], 0)
            np.testing.assert_allclose(fr.particles.diameter, 2 * pile.radius[:n], rtol=1e-7)
            names = np.array(fr.particles.types)[fr.particles.typeid]
            assert np.all((names == "large") == (pile.radius[:n] > 1.2))
            # a periodic reader (freud) sees no pair closer than the margin across the box
            half = np.array(fr.configuration.box[:2]) / 2
            gap = 2 * (half - np.abs(fr.particles.position[:, :2]).max(axis=0))
            assert np.all(gap >= 2 * GSD_MARGIN * r_large - 1e-4)
        last = traj[-1]
    c = pile.contacts
    assert last.bonds.N == len(c)
    np.testing.assert_array_equal(last.bonds.group, np.c_[c.i, c.j])
    np.testing.assert_array_equal(last.log["bonds/force"][:, :2], c.force)
    np.testing.assert_array_equal(last.log["bonds/force"][:, 2], 0)
    np.testing.assert_array_equal(last.log["bonds/overlap"], c.overlap)
    np.testing.assert_array_equal(last.log["bonds/spring"], c.spring)
    _check_particle_fields(
        pile,
        last.log["particles/force"][:, :2],
        last.log["particles/floor"],
        last.log["particles/floor_force"][:, :2],
        last.log["particles/pressure"],
    )


def _check_particle_fields(pile, force, floor, floor_force, pressure):
    """Per-grain fields of the final state against independent computations."""
    np.testing.assert_allclose(force, grain_forces(pile), rtol=0, atol=1e-15)
    assert set(np.flatnonzero(floor == 1)) == set(pile.floor.i) and set(floor) <= {0, 1}
    assert np.all(floor_force[floor == 0] == 0)
    np.testing.assert_array_equal(floor_force[pile.floor.i], pile.floor.force)
    np.testing.assert_allclose(pressure, an.grain_stress(pile)[1], rtol=1e-15, atol=0)
    # each grain balanced: contacts and floor carry its weight, to the solver's tolerance
    g = pile.params.model.g
    np.testing.assert_allclose(force[:, 1], pile.mass * g, atol=pile.params.relax.tol * g * 2)


def test_gsd_writes_each_snapshots_own_contacts(forced, tmp_path):
    gsd_hoomd = pytest.importorskip("gsd.hoomd")
    (path,) = export(forced, tmp_path / "pile.gsd", "gsd")
    with gsd_hoomd.open(str(path), "r") as traj:
        assert len(traj) == len(forced.snapshots)
        for k, fr in enumerate(traj):
            pairs, force = _bond_pairs(forced, k)
            assert fr.bonds.N == len(pairs) > 0
            np.testing.assert_array_equal(fr.bonds.group, pairs)
            np.testing.assert_array_equal(fr.log["bonds/force"][:, :2], force)
            final = k == len(traj) - 1  # the final state, with its springs
            springs = fr.log["bonds/spring"]
            assert (
                np.array_equal(springs, forced.contacts.spring)
                if final
                else np.all(np.isnan(springs))
            )
            x = forced.snapshots.positions(k)
            d = np.hypot(*(x[pairs[:, 1]] - x[pairs[:, 0]]).T)
            overlap = forced.radius[pairs[:, 0]] + forced.radius[pairs[:, 1]] - d
            np.testing.assert_allclose(fr.log["bonds/overlap"], overlap, rtol=1e-12, atol=1e-15)
            summed = np.zeros((fr.particles.N, 2))
            np.add.at(summed, pairs[:, 0], force)
            np.add.at(summed, pairs[:, 1], -force)
            sc = forced.snapshots.contacts(k)
            np.add.at(summed, sc.floor, sc.floor_force)
            np.testing.assert_allclose(fr.log["particles/force"][:, :2], summed, atol=1e-15)


def test_frames_last_one_and_fixed_n(forced, tmp_path):
    gsd_hoomd = pytest.importorskip("gsd.hoomd")
    n_frames = len(forced.snapshots)
    (last,) = export(forced, tmp_path / "last.gsd", "gsd", frames="last")
    (one,) = export(forced, tmp_path / "one.gsd", "gsd", frames=1)
    (fixed,) = export(forced, tmp_path / "fixed.gsd", "gsd", fixed_n=True)
    with gsd_hoomd.open(str(last)) as a, gsd_hoomd.open(str(one)) as b:
        assert len(a) == len(b) == 1
        assert a[0].particles.N == forced.n and a[0].bonds.N == len(forced.contacts)
        assert b[0].particles.N == forced.snapshots.n[1]
        np.testing.assert_array_equal(b[0].bonds.group, _bond_pairs(forced, 1)[0])
    with gsd_hoomd.open(str(fixed)) as traj:
        assert len(traj) == n_frames
        for k, fr in enumerate(traj):
            n = forced.snapshots.n[k]
            assert fr.particles.N == forced.n and fr.configuration.step == n
            present = fr.log["particles/present"]
            np.testing.assert_array_equal(present, np.arange(forced.n) < n)
            pos = fr.particles.position[:, :2]
            np.testing.assert_allclose(pos[:n], forced.snapshots.positions(k), atol=2e-5)
            np.testing.assert_allclose(pos[n:], forced.x[n:], atol=2e-5)  # at their final place
            assert np.all(np.isnan(fr.log["particles/force"][n:, :2]))
            np.testing.assert_array_equal(fr.bonds.group, _bond_pairs(forced, k)[0])
    for bad in (n_frames, -n_frames - 1):
        with pytest.raises(ValueError, match=f"frames={bad} is out of range"):
            export(forced, tmp_path / "bad.gsd", "gsd", frames=bad)
    assert not (tmp_path / "bad.gsd").exists()


def _read_lammps(path: Path) -> list[tuple[int, str, list[str], np.ndarray]]:
    """A tiny dump reader: (timestep, what, columns, rows) per frame."""
    lines = path.read_text().splitlines()
    out, k = [], 0
    while k < len(lines):
        assert lines[k] == "ITEM: TIMESTEP"
        step, count = int(lines[k + 1]), int(lines[k + 3])
        what = lines[k + 2].split()[-1]
        assert lines[k + 4].startswith("ITEM: BOX BOUNDS")
        cols = lines[k + 8].split()[2:]
        rows = np.array([[float(v) for v in ln.split()] for ln in lines[k + 9 : k + 9 + count]])
        out.append((step, what, cols, rows.reshape(count, len(cols))))
        k += 9 + count
    return out


def test_lammps_dumps_read_back(pile, tmp_path):
    atoms, local = export(pile, tmp_path / "pile", "lammps")
    assert (atoms.name, local.name) == ("pile.dump", "pile.contacts.dump")
    frames = _frames(pile)
    dumped = _read_lammps(atoms)
    assert [d[0] for d in dumped] == [len(f) for f in frames]
    for (_, what, cols, rows), pos in zip(dumped, frames):
        assert what == "ATOMS" and cols == ["id", "type", "x", "y", "z", "radius", "mass"]
        n = len(pos)
        np.testing.assert_array_equal(rows[:, 0], np.arange(1, n + 1))
        np.testing.assert_array_equal(rows[:, 2:4], pos)  # %.17g round-trips
        np.testing.assert_array_equal(rows[:, 5], pile.radius[:n])
        np.testing.assert_array_equal(rows[:, 6], pile.mass[:n])
        np.testing.assert_array_equal(rows[:, 1], 1 + (pile.radius[:n] > 1.2))
    bonds = _read_lammps(local)
    # one contacts frame per grains frame, same timesteps (OVITO's Load trajectory pairs them)
    assert [b[0] for b in bonds] == [d[0] for d in dumped]
    assert all(b[1] == "BONDS" and len(b[3]) == 0 for b in bonds[:-1])  # none recorded
    step, _, cols, rows = bonds[-1]
    assert step == pile.n and cols == ["id1", "id2", "fx", "fy", "overlap", "spring"]
    c = pile.contacts
    np.testing.assert_array_equal(rows[:, 0:2] - 1, np.c_[c.i, c.j])
    np.testing.assert_array_equal(rows[:, 2:4], c.force)
    np.testing.assert_array_equal(rows[:, 4], c.overlap)


def test_lammps_per_snapshot_contacts_and_the_given_name(forced, tmp_path):
    atoms, local = export(forced, tmp_path / "x.lammps", "lammps")
    assert (atoms.name, local.name) == ("x.lammps", "x.contacts.lammps")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.contacts.lammps", "x.lammps"]
    for k, (_, _, _, rows) in enumerate(_read_lammps(local)):
        pairs, force = _bond_pairs(forced, k)
        np.testing.assert_array_equal(rows[:, 0:2] - 1, pairs)
        np.testing.assert_array_equal(rows[:, 2:4], force)


def _read_extxyz(path: Path) -> list[tuple[str, list[list[str]]]]:
    lines = path.read_text().splitlines()
    out, k = [], 0
    while k < len(lines):
        n = int(lines[k])
        out.append((lines[k + 1], [ln.split() for ln in lines[k + 2 : k + 2 + n]]))
        k += 2 + n
    return out


def _quoted(comment: str, key: str) -> np.ndarray:
    return np.array([float(v) for v in comment.split(f'{key}="')[1].split('"')[0].split()])


def test_extxyz_reads_back_with_forces_inside_its_cell(pile, tmp_path):
    (path,) = export(pile, tmp_path / "pile.xyz", "extxyz")
    frames = _frames(pile)
    read = _read_extxyz(path)
    assert len(read) == len(frames)
    for (comment, rows), pos in zip(read, frames):
        assert 'pbc="F F F"' in comment
        cell, origin = _quoted(comment, "Lattice").reshape(3, 3), _quoted(comment, "Origin")
        assert origin[1] == 0 and np.linalg.det(cell) > 0  # lower edge on the floor, 3-D
        n = len(pos)
        assert [r[0] for r in rows] == [TYPES[int(r > 1.2)] for r in pile.radius[:n]]
        vals = np.array([[float(v) for v in r[1:6]] for r in rows])
        np.testing.assert_array_equal(vals[:, 0:2], pos)
        np.testing.assert_array_equal(vals[:, 3], pile.radius[:n])
        reduced = np.linalg.solve(cell.T, (vals[:, 0:3] - origin).T).T
        assert np.all((reduced > 0) & (reduced < 1))  # every grain inside its cell
    comment, rows = read[-1]
    assert "force:R:3:floor:I:1:floor_force:R:3:pressure:R:1" in comment
    vals = np.array([[float(v) for v in r[6:]] for r in rows])
    _check_particle_fields(pile, vals[:, 0:2], vals[:, 3], vals[:, 4:6], vals[:, 7])
    # the grains' contact forces carry the weight (the pile is in balance)
    g, tol = pile.params.model.g, pile.params.relax.tol  # each grain balanced to tol m g
    weight = pile.total_mass * g
    assert vals[:, 1].sum() == pytest.approx(weight, abs=tol * g * pile.mass.sum())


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


def test_cli_frames_and_fixed_n(tmp_path, capsys):
    gsd_hoomd = pytest.importorskip("gsd.hoomd")
    from taichipile.cli.export import main

    out = tmp_path / "a.gsd"
    assert main([str(REFERENCE), "--format", "gsd", "--out", str(out), "--frames", "-2"]) == 0
    assert (
        main([str(REFERENCE), "--format", "gsd", "--out", str(tmp_path / "b.gsd"), "--fixed-n"])
        == 0
    )
    pile = tp.load(REFERENCE)
    with gsd_hoomd.open(str(out)) as a, gsd_hoomd.open(str(tmp_path / "b.gsd")) as b:
        assert len(a) == 1 and a[0].particles.N == pile.snapshots.n[-2]
        assert len(b) == len(pile.snapshots) and {fr.particles.N for fr in b} == {pile.n}
    capsys.readouterr()
    for bad, says in (("7", "frames=7 is out of range"), ("first", "expected all, last or")):
        with pytest.raises(SystemExit) as e:
            main(
                [
                    str(REFERENCE),
                    "--format",
                    "gsd",
                    "--out",
                    str(tmp_path / "c.gsd"),
                    "--frames",
                    bad,
                ]
            )
        err = capsys.readouterr().err
        assert e.value.code == 2 and err.count("\n") == 1 and says in err and "--frames" in err
    assert not (tmp_path / "c.gsd").exists()


def test_fixed_n_in_lammps_and_extxyz(pile, tmp_path):
    atoms, local = export(pile, tmp_path / "f.dump", "lammps", fixed_n=True)
    (xyz,) = export(pile, tmp_path / "f.xyz", "extxyz", fixed_n=True)
    steps = [len(f) for f in _frames(pile)]
    dumped, read = _read_lammps(atoms), _read_extxyz(xyz)
    assert [d[0] for d in dumped] == steps and len(read) == len(steps)
    for (_, _, cols, rows), (comment, xrows), n in zip(dumped, read, steps):
        assert cols[-1] == "present" and len(rows) == len(xrows) == pile.n
        np.testing.assert_array_equal(rows[:, -1], np.arange(pile.n) < n)
        np.testing.assert_array_equal(rows[n:, 2:4], pile.x[n:])  # at their final place
        assert f"grains={n}" in comment and ":present:I:1" in comment
        assert [int(r[6]) for r in xrows] == list((np.arange(pile.n) < n).astype(int))
