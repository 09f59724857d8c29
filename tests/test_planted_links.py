"""Nothing is written through a link the program did not make: for every writer a symbolic
link planted under the name it would write (its temporary, lock, log, or the output itself)
points at a victim file, and after the write the victim is unchanged (issue 26, section 1).
Also: a hard link from the output to the input is refused, and a symlinked ``piles/``
cannot put a campaign's recordings outside its directory."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace as NS

import numpy as np
import pytest
from ensemble_fakes import fake_grow, synthetic_pile

import taichipile as tp
import taichipile.export
from taichipile import _io
from taichipile.ensemble.aggregate import aggregate
from taichipile.ensemble.campaign import Campaign
from taichipile.ensemble.index import CampaignDirError, CampaignLock, Index
from taichipile.outputs import OutputPathError, RecordingLock
from taichipile.params import Params
from taichipile.recording import load_pile, save_pile, write_recording
from taichipile.thermo import ThermoLog

ROOT = Path(__file__).resolve().parents[1]
REC = ROOT / "recordings" / "reference_n300_mu1.h5"
VICTIM_TEXT = "the victim's own words\n"


@pytest.fixture
def victim(tmp_path):
    """A file elsewhere that no writer may touch."""
    d = tmp_path / "elsewhere"
    d.mkdir()
    v = d / "victim.txt"
    v.write_text(VICTIM_TEXT)
    return v


def _untouched(victim: Path) -> None:
    assert victim.read_text() == VICTIM_TEXT
    assert victim.stat().st_nlink == 1


def _pile(n: int = 30) -> tp.Pile:
    params = Params.from_kwargs(n=n, snapshot_every=10)
    xs = np.column_stack([np.arange(n) * 2.2 - n, np.ones(n)])
    return synthetic_pile(params, xs, [xs[:10], xs[:20], xs])


def _plant(link: Path, victim: Path) -> Path:
    link.parent.mkdir(parents=True, exist_ok=True)
    link.symlink_to(victim)
    return link


def test_recording_temporary_is_never_a_planted_link(tmp_path, victim):
    out = tmp_path / "a.h5"
    _plant(tmp_path / "a.h5.tmp", victim)  # the old fixed temporary name
    write_recording(out, _pile())
    _untouched(victim)
    assert out.is_file() and not out.is_symlink()
    assert load_pile(out).n == 30
    leftovers = [p.name for p in tmp_path.iterdir() if p.name not in ("a.h5", "a.h5.tmp")]
    assert leftovers == ["elsewhere"]  # the unique temporary went away with the rename


def test_recording_that_is_a_link_is_refused(tmp_path, victim):
    link = _plant(tmp_path / "a.h5", victim)
    with pytest.raises(_io.UnsafeOutputError, match="is a symbolic link"):
        write_recording(link, _pile())
    with pytest.raises(OutputPathError, match="is a symbolic link"):
        save_pile(_pile(), link, overwrite=True)
    with pytest.raises(OutputPathError, match="is a symbolic link"):
        tp.grow(n=5, recording=link, overwrite=True)  # refused before Taichi starts
    _untouched(victim)
    assert link.is_symlink()


@pytest.mark.parametrize("kind", ["symlink", "hardlink"])
def test_recording_lock_is_never_a_planted_link(tmp_path, victim, kind):
    out = tmp_path / "a.h5"
    lock = tmp_path / "a.h5.lock"
    if kind == "symlink":
        _plant(lock, victim)
    else:
        os.link(victim, lock)
    with pytest.raises(OutputPathError, match="cannot be locked"):
        save_pile(_pile(), out)
    with pytest.raises(OutputPathError, match="cannot be locked"):
        RecordingLock(out).acquire()
    assert victim.read_text() == VICTIM_TEXT
    assert not out.exists()


def _event(k: int) -> NS:
    rep = NS(iterations=10, max_force=5e-5, slips=3, converged=True)
    return NS(
        n_done=k + 1, n_total=4, report=rep, contacts=k, elapsed=0.5, positions=lambda: (None, None)
    )


@pytest.mark.parametrize("append", [True, False])
def test_growth_log_is_never_a_planted_link(tmp_path, victim, append, caplog):
    log = _plant(tmp_path / "a.h5.log", victim)
    thermo = ThermoLog(log, every=1, append=append)
    for k in range(4):
        thermo(_event(k))  # the growth goes on: a log is not worth the pile
    _untouched(victim)
    assert "symbolic link" in caplog.text and caplog.text.count("cannot be written") == 1


def test_grow_refuses_a_planted_log_before_growing(tmp_path, victim):
    _plant(tmp_path / "g.h5.log", victim)
    p = subprocess.run(
        [sys.executable, str(ROOT / "apps" / "grow.py"), "--n", "5", "--quiet", "--no-render"]
        + ["--out", str(tmp_path / "g.h5")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 2 and "is a symbolic link" in p.stderr, p.stderr[-2000:]
    assert len(p.stderr.strip().splitlines()) == 1
    _untouched(victim)
    assert not (tmp_path / "g.h5").exists()


def test_render_temporary_is_never_a_planted_link(tmp_path, victim):
    from taichipile.render import render_scene

    out = tmp_path / "p.png"
    _plant(tmp_path / ".p.png.tmp", victim)  # the old fixed temporary name
    render_scene("pile", [load_pile(REC)], out, size=(2, 2), dpi=20)
    _untouched(victim)
    assert out.read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(_io.UnsafeOutputError, match="is a symbolic link"):
        render_scene("pile", [load_pile(REC)], _plant(tmp_path / "q.png", victim), dpi=20)
    _untouched(victim)


def _campaign(root: Path) -> Index:
    idx = Index.open(root, Campaign.from_cli(["mu=1", "n=40"], "1", base=["checkpoint_every=10"]))
    idx.save()
    return idx


def test_campaign_index_temporary_is_never_a_planted_link(tmp_path, victim):
    idx = _campaign(tmp_path / "c")
    _plant(tmp_path / "c" / "index.json.tmp", victim)
    idx.save()
    _untouched(victim)
    assert Index.load(tmp_path / "c").tasks.keys() == idx.tasks.keys()


@pytest.mark.parametrize("kind", ["symlink", "hardlink"])
def test_campaign_lock_is_never_a_planted_link(tmp_path, victim, kind):
    root = tmp_path / "c"
    _campaign(root)
    if kind == "symlink":
        _plant(root / ".lock", victim)
    else:
        os.link(victim, root / ".lock")
    with pytest.raises(CampaignDirError, match="cannot be locked"):
        CampaignLock(root).acquire()
    assert victim.read_text() == VICTIM_TEXT


def test_summary_temporary_and_lock_are_never_planted_links(tmp_path, victim):
    root = tmp_path / "c"
    idx = _campaign(root)
    (name,) = idx.tasks
    fake_grow(idx.tasks[name].task.params, recording=idx.recording_path(name))
    _plant(root / "summary.h5.tmp", victim)  # the old fixed temporary name
    rep = aggregate(root)
    _untouched(victim)
    assert rep.added == [name] and (root / "summary.h5").is_file(), rep.skipped
    (root / "summary.h5").unlink()
    link = _plant(root / "summary.h5", victim)
    with pytest.raises(_io.UnsafeOutputError, match="is a symbolic link"):
        aggregate(root)
    link.unlink()
    (root / "summary.h5.lock").unlink()  # left by the aggregation above (it is harmless)
    _plant(root / "summary.h5.lock", victim)
    with pytest.raises(ValueError, match="symbolic link"):
        aggregate(root)
    _untouched(victim)


def test_attempt_marker_is_never_a_planted_link(tmp_path, victim):
    from taichipile.ensemble.run import _count_attempt

    out = tmp_path / "p.h5"
    _plant(tmp_path / "p.h5.attempts", victim)
    with pytest.raises(OSError):
        _count_attempt(out, "token")
    _untouched(victim)


def test_symlinked_piles_folder_cannot_take_recordings_out(tmp_path):
    root = tmp_path / "c"
    idx = _campaign(root)
    outside = tmp_path / "outside"
    outside.mkdir()
    (root / "piles").symlink_to(outside)
    (name,) = idx.tasks
    with pytest.raises(CampaignDirError, match="outside the campaign directory"):
        idx.recording_path(name)
    with pytest.raises(CampaignDirError, match="outside the campaign directory"):
        aggregate(root)
    assert list(outside.iterdir()) == []


def _export(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(ROOT / "apps" / "export.py"), *args],
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_export_onto_a_hard_link_of_its_recording_is_refused(tmp_path):
    rec = tmp_path / "rec.h5"
    rec.write_bytes(REC.read_bytes())
    os.link(rec, tmp_path / "rec.xyz")
    p = _export(str(rec), "--format", "extxyz", "--out", str(tmp_path / "rec.xyz"), "--force")
    assert p.returncode == 2 and "is the input" in p.stderr, p.stderr[-2000:]
    assert rec.read_bytes() == REC.read_bytes()
    with pytest.raises(_io.UnsafeOutputError, match="is the input"):
        tp.export.export(load_pile(rec), tmp_path / "rec.xyz", "extxyz")
    assert rec.read_bytes() == REC.read_bytes()


def test_export_through_a_planted_link_is_refused(tmp_path, victim):
    link = _plant(tmp_path / "e.xyz", victim)
    p = _export(str(REC), "--format", "extxyz", "--out", str(link), "--force")
    assert p.returncode == 2 and "is a symbolic link" in p.stderr, p.stderr[-2000:]
    _untouched(victim)
    with pytest.raises(_io.UnsafeOutputError, match="is a symbolic link"):
        tp.export.export(load_pile(REC), link, "extxyz")
    _untouched(victim)
