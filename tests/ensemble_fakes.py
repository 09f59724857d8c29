"""Stand-ins for the ensemble tests: a growth function with grow's contract (recordings,
checkpoints every checkpoint_every grains, bit-exact resume, callbacks) that needs no
engine, synthetic piles for the aggregation, and a wrapper that kills its worker
process once, mid-pile.

Importable by the dask workers (they get the test process's sys.path)."""

from __future__ import annotations

import functools
import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from taichipile import recording as rec
from taichipile.params import Params
from taichipile.pile import LOG_FIELDS, Contacts, FloorContacts, Pile, Snapshots


def _slot(k: int) -> tuple[float, float]:
    """Lattice slot of grain k in a triangular heap filled bottom row first (10 wide)."""
    row, width, left = 0, 10, k
    while left >= width:
        left -= width
        row += 1
        width = max(width - 1, 1)
    return 2.2 * (left - (width - 1) / 2), 1.0 + 1.9 * row


def synthetic_pile(params: Params, xs: np.ndarray, frames: list[np.ndarray]) -> Pile:
    """A heap-shaped Pile with the given positions, plausible contact and floor forces."""
    n = len(xs)
    m = params.model
    small = np.arange(n) % 2 == 0
    radius = np.where(small, m.radius_small, m.radius_large)
    mass = np.where(small, m.mass_small, m.mass_large)
    d = np.hypot(*(xs[:, None, :] - xs[None, :, :]).transpose(2, 0, 1))
    i, j = np.nonzero(np.triu(d < 2.6, 1))
    b = xs[j] - xs[i]
    load = 1.0 + 0.1 * np.cos(7.0 * xs[i, 0] + 3.0 * xs[j, 1])
    force = -b / np.linalg.norm(b, axis=1)[:, None] * (m.g * load)[:, None]
    fl = np.nonzero(xs[:, 1] < 1.5)[0]
    w = mass.sum() * m.g
    fy = np.full(len(fl), w / max(len(fl), 1)) * (1.0 + 0.2 * np.sin(xs[fl, 0]))
    ffl = np.column_stack([0.05 * fy * np.sign(xs[fl, 0]), fy])
    log = {k: np.zeros(n) for k in LOG_FIELDS}
    log["converged"] = np.ones(n, bool)
    return Pile(
        params=params,
        x=xs.copy(),
        theta=np.zeros(n),
        radius=radius,
        mass=mass,
        contacts=Contacts(i, j, np.full(len(i), 0.01), np.zeros(len(i)), force),
        floor=FloorContacts(fl, np.full(len(fl), 0.01), np.zeros(len(fl)), ffl),
        fixed=np.zeros(n, bool),
        log=log,
        snapshots=Snapshots.in_memory(frames),
    )


def fake_grow(
    params: Params,
    *,
    recording=None,
    resume: bool = False,
    callback=None,
    arch: str = "cpu",
    **_,
) -> Pile:
    """grow()'s contract without an engine: grain k at its heap slot plus seeded jitter."""
    gp = params.growth
    rng = np.random.default_rng(gp.seed)
    xs: list[np.ndarray] = []
    frames: list[np.ndarray] = []
    if resume:
        cp = rec.read_checkpoint(recording)
        if cp.pile.params != params:
            raise ValueError(f"{recording}: its parameters differ from the requested ones")
        if cp.complete:
            return cp.pile
        xs = list(cp.pile.x)
        frames = [cp.pile.snapshots.positions(k) for k in range(len(cp.pile.snapshots))]
        rng.bit_generator.state = cp.rng_state
    for k in range(len(xs), gp.n):
        sx, sy = _slot(k)
        xs.append(np.array([sx, sy]) + rng.uniform(-0.3, 0.3, 2) * [1.0, 0.2])
        n_done = k + 1
        if n_done % gp.snapshot_every == 0 or n_done == gp.n:
            frames.append(np.array(xs))
        if callback is not None:
            callback(SimpleNamespace(n_done=n_done, n_total=gp.n))
        if recording is not None and n_done < gp.n and n_done % gp.checkpoint_every == 0:
            pile = synthetic_pile(params, np.array(xs), frames)
            rec.write_recording(
                recording, pile, frames, rng_state=rng.bit_generator.state, complete=False
            )
    pile = synthetic_pile(params, np.array(xs), frames)
    if recording is not None:
        rec.write_recording(
            recording, pile, frames, rng_state=rng.bit_generator.state, complete=True
        )
        pile.source = Path(recording)
    return pile


fake_grow.uses_engine = False


def die_once(params, *, recording, resume=False, callback=None, arch="cpu", inner=None, seed=1):
    """Kill the worker process (os._exit) once for the pile with ``seed``, a few grains
    past its first checkpoint; the retried task resumes from that checkpoint."""
    inner = inner or fake_grow
    marker = Path(str(recording) + ".died")
    kill_at = params.growth.checkpoint_every + 2
    if params.growth.seed == seed and not marker.exists():

        def cb(ev):
            if ev.n_done == kill_at:
                marker.write_text(str(os.getpid()))
                os._exit(17)

        return inner(params, recording=recording, resume=resume, callback=cb, arch=arch)
    return inner(params, recording=recording, resume=resume, callback=callback, arch=arch)


def die_once_fake():
    f = functools.partial(die_once, inner=fake_grow)
    f.uses_engine = False
    return f


def die_once_real():
    from taichipile.growth import grow

    return functools.partial(die_once, inner=grow)


def fail_for_seed(params, *, recording, resume=False, callback=None, arch="cpu", seed=2):
    """A growth that raises for one seed (a failed task must be listed, never hidden)."""
    if params.growth.seed == seed:
        raise RuntimeError(f"engine exploded on seed {seed}")
    return fake_grow(params, recording=recording, resume=resume, callback=callback, arch=arch)


fail_for_seed.uses_engine = False


def slow_grow(params, *, recording=None, resume=False, callback=None, arch="cpu", **_):
    """fake_grow at 0.05 s per grain (for interrupting a campaign mid-pile)."""
    import time

    def cb(ev):
        time.sleep(0.05)
        if callback is not None:
            callback(ev)

    return fake_grow(params, recording=recording, resume=resume, callback=cb, arch=arch)


slow_grow.uses_engine = False


def status_on_disk(root: Path, recording: Path) -> str | None:
    """The status that ``root``'s index.json gives the task writing ``recording``."""
    import json

    tasks = json.loads((root / "index.json").read_text())["tasks"]
    mine = [t for t in tasks if Path(t["recording"]).name == Path(recording).name]
    return mine[0]["status"] if mine else None


def note_status_mid_pile(params, *, recording, resume=False, callback=None, arch="cpu", **_):
    """fake_grow that, a few grains in, waits (up to a minute) for the index on disk to
    call its task 'running' and writes the status it last saw next to the recording
    (``ensemble status`` reads the index from another process while a pile grows)."""
    import time

    root = Path(recording).parent.parent

    def cb(ev):
        if ev.n_done == 3:
            deadline = time.monotonic() + 60
            seen = status_on_disk(root, recording)
            while seen != "running" and time.monotonic() < deadline:
                time.sleep(0.1)
                seen = status_on_disk(root, recording)
            Path(str(recording) + ".seen").write_text(str(seen))
        if callback is not None:
            callback(ev)

    return fake_grow(params, recording=recording, resume=resume, callback=cb, arch=arch)


note_status_mid_pile.uses_engine = False
