"""Every snapshot's forces in a recording: each snapshot of a grown pile is in balance
from its recorded forces alone, the last one is the final state's, a resumed growth
records the same forces as an uninterrupted one, recordings without them still load,
and a file whose snapshot forces are damaged is a RecordingError naming them."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from recording_helpers import assert_same_recording

import taichipile as tp
from taichipile.recording import RecordingError, read_snapshot_contacts
from taichipile.recording.schema import SNAPSHOT_CONTACTS, SNAPSHOT_FLOOR

GROWTH = dict(n=60, mu=0.5, snapshot_every=15, checkpoint_every=15)


@pytest.fixture(scope="module")
def grown(tmp_path_factory):
    path = tmp_path_factory.mktemp("snapshots") / "grown.h5"
    tp.grow(**GROWTH, recording=path)
    return path


def test_every_snapshot_is_in_balance_from_its_recorded_forces(grown):
    pile = tp.load(grown)
    assert pile.snapshots.has_contacts and list(pile.snapshots.n) == [15, 30, 45, 60]
    tol = pile.params.relax.tol
    for k, n in enumerate(pile.snapshots.n):
        snap = pile.at_snapshot(k)
        assert snap.n == n and len(snap.contacts) > 0 and len(snap.floor) > 0
        # contact + floor + weight on each grain: the relaxation's own stopping rule
        residual = np.hypot(*snap.net_forces().T) / (snap.mass * pile.params.model.g)
        assert residual.max() < 10 * tol, (k, residual.max())
        assert (snap.contacts.overlap > 0).all()  # only touching pairs are recorded
    last = read_snapshot_contacts(grown, -1)
    np.testing.assert_array_equal(last.pairs, np.column_stack([pile.contacts.i, pile.contacts.j]))
    np.testing.assert_array_equal(last.force, pile.contacts.force)
    np.testing.assert_array_equal(last.floor, pile.floor.i)
    np.testing.assert_array_equal(last.floor_force, pile.floor.force)
    with pytest.raises(IndexError):
        read_snapshot_contacts(grown, 4)


def test_a_resumed_growth_records_the_same_snapshot_forces(grown, tmp_path):
    path = tmp_path / "resumed.h5"

    def interrupt(event):
        if event.n_done == 37:  # between two snapshots and two checkpoints
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        tp.grow(**GROWTH, recording=path, callback=interrupt)
    assert tp.load(path).n == 37
    tp.grow(**GROWTH, recording=path, resume=True)
    assert_same_recording(path, grown)  # every dataset, the snapshots' forces included


def test_without_snapshot_forces_the_recording_is_positions_only(tmp_path):
    path = tmp_path / "bare.h5"
    tp.grow(**GROWTH, recording=path, snapshot_forces=False)
    pile = tp.load(path)
    assert not pile.snapshots.has_contacts and read_snapshot_contacts(path, 0) is None
    snap = pile.at_snapshot(1)  # positions only: no contact, no floor force
    assert snap.n == 30 and len(snap.contacts) == 0 and len(snap.floor) == 0
    with h5py.File(path, "r") as h5:
        assert SNAPSHOT_CONTACTS not in h5 and SNAPSHOT_FLOOR not in h5


def test_saving_a_loaded_pile_keeps_its_snapshot_forces(grown, tmp_path):
    copy = tmp_path / "copy.h5"
    tp.load(grown).save(copy)
    for k in range(4):
        a, b = read_snapshot_contacts(grown, k), read_snapshot_contacts(copy, k)
        np.testing.assert_array_equal(a.pairs, b.pairs)
        np.testing.assert_array_equal(a.floor_force, b.floor_force)


@pytest.mark.parametrize(
    "damage, words",
    [
        (lambda h5: h5[f"{SNAPSHOT_CONTACTS}/offset"].__setitem__(2, 10**6), "offset"),
        (lambda h5: h5[f"{SNAPSHOT_CONTACTS}/pairs"].__setitem__(0, [5, 2]), "pairs i < j"),
        (lambda h5: h5[f"{SNAPSHOT_FLOOR}/force"].__setitem__(0, [np.nan, 0]), "finite"),
    ],
)
def test_damaged_snapshot_forces_are_named(grown, tmp_path, damage, words):
    path = tmp_path / "damaged.h5"
    path.write_bytes(grown.read_bytes())
    with h5py.File(path, "r+") as h5:
        damage(h5)
    with pytest.raises(RecordingError, match=words):
        pile = tp.load(path)
        pile.snapshots.contacts(0)


def test_the_grow_command_leaves_them_out_on_request(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    out = tmp_path / "bare.h5"
    cmd = [sys.executable, "-m", "taichipile.cli.main", "grow", "--n", "20", "--out", str(out)]
    cmd += ["--snapshot-every", "10", "--no-snapshot-forces", "--quiet", "--no-render"]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=root, timeout=300)
    assert proc.returncode == 0, proc.stderr
    pile = tp.load(out)
    assert list(pile.snapshots.n) == [10, 20] and not pile.snapshots.has_contacts
