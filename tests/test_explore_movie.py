"""``taichipile render REC --scene chains --movie out.mp4``: one frame per snapshot, each
drawn from that snapshot's own forces, all of one size and on the final pile's axes; an
MP4 through the system's ffmpeg, a PNG sequence and a one-line message without it."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import taichipile as tp
from taichipile.render.movie import movie_piles

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "recordings" / "reference_n300_mu1.h5"


@pytest.fixture(scope="module")
def grown(tmp_path_factory):
    path = tmp_path_factory.mktemp("movie") / "grown.h5"
    tp.grow(n=45, mu=0.5, snapshot_every=15, recording=path)
    return path


def _render(*args: str, path: str | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    if path is not None:
        env["PATH"] = path
    return subprocess.run(
        [sys.executable, "-m", "taichipile.cli.main", "render", *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=300,
    )


def test_each_frame_is_its_snapshots_pile(grown):
    pile = tp.load(grown)
    piles = movie_piles(pile, "chains")
    assert [p.n for p in piles] == [15, 30, 45] and piles[-1] is pile
    for k, p in enumerate(piles[:-1]):
        np.testing.assert_array_equal(p.x, pile.snapshots.positions(k))
        assert len(p.contacts) == len(pile.snapshots.contacts(k))


def test_without_ffmpeg_the_frames_are_a_png_sequence(grown, tmp_path):
    from PIL import Image

    movie = tmp_path / "growth.mp4"
    proc = _render(
        str(grown),
        "--scene",
        "chains",
        "--movie",
        str(movie),
        path=str(Path(sys.executable).parent),
    )
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1 and "ffmpeg is not installed" in lines[0] and "3 PNG frames" in lines[0]
    frames = sorted((tmp_path / "growth_frames").glob("frame_*.png"))
    assert len(frames) == 3 and not movie.exists()
    sizes = {Image.open(f).size for f in frames}
    assert len(sizes) == 1 and all(s % 2 == 0 for s in sizes.pop())  # one even size


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="no ffmpeg on this machine")
def test_with_ffmpeg_the_movie_has_one_frame_per_snapshot(grown, tmp_path):
    movie = tmp_path / "growth.mp4"
    proc = _render(str(grown), "--scene", "pile", "--movie", str(movie), "--fps", "2")
    assert proc.returncode == 0 and proc.stdout.startswith(f"wrote {movie} (3 frames)"), proc
    probe = subprocess.run(
        ["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0"]
        + ["-show_entries", "stream=nb_read_frames,codec_name", "-of", "csv=p=0", str(movie)],
        capture_output=True,
        text=True,
    )
    assert probe.stdout.strip() == "h264,3"
    assert not list(tmp_path.glob(".movie-*"))  # the frames' folder is gone


def test_a_force_scene_of_a_positions_only_recording_is_a_one_line_error(tmp_path):
    proc = _render(str(REFERENCE), "--scene", "chains", "--movie", str(tmp_path / "m.mp4"))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "positions only" in lines[0] and "--scene pile" in lines[0]
    assert not list(tmp_path.iterdir())
