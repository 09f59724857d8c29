"""A movie of a pile's growth: one pile scene drawn at every recorded snapshot.

Every frame has the same size and the same axes (the final pile's), so the pile grows
in place. The frames are PNG files; ``ffmpeg`` from the system, where it is on the
PATH, joins them into an MP4 (H.264); without it the PNG sequence is the result, and
:class:`Movie` says so. Snapshots carry their forces in recordings made since they were
kept (``grow(snapshot_forces=True)``, the default), which the chains and Psi scenes need;
a recording of positions only makes a movie of the ``pile`` scene.

>>> from taichipile.render.movie import render_movie
>>> render_movie("chains", pile, "growth.mp4")  # doctest: +SKIP
Movie(path=PosixPath('growth.mp4'), frames=6, ffmpeg=True, folder=None)
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from matplotlib.figure import Figure

from ..pile import Pile
from .scenes import PILE_SCENES, draw_scene, fitted_size

FORCE_SCENES = ("chains", "psi")  # scenes drawn from forces: snapshots must have them


@dataclass(frozen=True)
class Movie:
    """What was written: the MP4 at ``path`` (``ffmpeg`` True), or, without ffmpeg,
    the PNG frames ``frame_0000.png``, ... in ``folder``."""

    path: Path | None
    frames: int
    ffmpeg: bool
    folder: Path | None = None


def movie_piles(pile: Pile, scene: str) -> list[Pile]:
    """The pile at each snapshot, ending with its final state (once)."""
    if scene not in PILE_SCENES:
        raise ValueError(f"scene {scene!r}: a movie draws one of {', '.join(PILE_SCENES)}")
    snaps = pile.snapshots
    if scene in FORCE_SCENES and len(snaps) and not snaps.has_contacts:
        raise ValueError(
            f"scene {scene!r} needs the forces of every snapshot and this recording kept "
            "positions only: make a movie of --scene pile, or grow it again"
        )
    out = [pile.at_snapshot(k) for k in range(len(snaps))]
    if not out or out[-1].n != pile.n:
        out.append(pile)
    else:
        out[-1] = pile  # the final state itself (its springs and log)
    return out


def _even(pixels: float) -> int:
    """H.264 in yuv420p needs even frame sides."""
    return max(2, int(round(pixels)) // 2 * 2)


def write_frames(
    scene: str, pile: Pile, folder: Path, width: float = 8.0, dpi: float = 120, **options
) -> int:
    """Draw the frames into ``folder`` as frame_0000.png, ...; returns how many."""
    piles = movie_piles(pile, scene)
    w, h = fitted_size(scene, [pile], width)
    px_w, px_h = _even(w * dpi), _even(h * dpi)
    limits = None
    for k, p in reversed(list(enumerate(piles))):  # the final pile first: its axes for all
        fig = Figure(figsize=(px_w / dpi, px_h / dpi), dpi=dpi, layout="constrained")
        draw_scene(scene, [p], fig, **options)
        ax = fig.axes[0]
        if limits is None:
            limits = (ax.get_xlim(), ax.get_ylim())
        ax.set_xlim(*limits[0])
        ax.set_ylim(*limits[1])
        ax.set_title(f"{ax.get_title()}\n{p.n} of {pile.params.growth.n} grains", fontsize=9)
        fig.savefig(folder / f"frame_{k:04d}.png", dpi=dpi)
    return len(piles)


def render_movie(
    scene: str,
    pile: Pile,
    out: str | os.PathLike,
    fps: float = 4.0,
    width: float = 8.0,
    dpi: float = 120,
    **options,
) -> Movie:
    """The growth of ``pile`` as a movie of ``scene`` at ``fps`` frames per second:
    ``out`` (.mp4) through the system's ffmpeg, or, where there is none, the PNG
    frames in the folder ``<out without suffix>_frames`` (see :class:`Movie`)."""
    out = Path(out)
    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg is None:
        folder = out.with_name(out.stem + "_frames")
        folder.mkdir(parents=True, exist_ok=True)
        n = write_frames(scene, pile, folder, width, dpi, **options)
        return Movie(None, n, False, folder)
    with tempfile.TemporaryDirectory(prefix=".movie-", dir=out.parent) as tmp:
        n = write_frames(scene, pile, Path(tmp), width, dpi, **options)
        part = Path(tmp) / ("movie" + out.suffix)
        cmd = [ffmpeg, "-loglevel", "error", "-y", "-framerate", f"{fps:g}"]
        cmd += ["-i", str(Path(tmp) / "frame_%04d.png"), "-c:v", "libx264"]
        cmd += ["-pix_fmt", "yuv420p", str(part)]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            tail = (done.stderr.strip().splitlines() or ["no message"])[-1]
            raise OSError(f"ffmpeg failed ({tail})")
        os.replace(part, out)
    return Movie(out, n, True)
