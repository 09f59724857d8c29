"""The growth protocol: where each grain goes, relaxing after it, the per-grain log,
progress callbacks, checkpoints and resume.

Knows nothing of how progress is shown, nor of HDF5 details (``recording`` owns those).

Protocol (the paper's): the first grain (small) rests on the floor at x = 0; each next
grain goes at x drawn uniformly from [-noise, noise] by a seeded numpy Generator, at the
lowest height where it overlaps nothing (grains or floor) plus the clearance; then the
pile is relaxed until force and torque vanish on every grain to the tolerance.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import validity
from .params import Params
from .pile import LOG_FIELDS, Contacts, FloorContacts, Pile, Snapshots


@dataclass(frozen=True)
class GrainEvent:
    """Sent to the progress callback after each grain's relaxation."""

    index: int  # 0-based index of the grain just relaxed
    n_done: int
    n_total: int
    report: Any  # the engine's RelaxReport
    contacts: int  # touching grain pairs after the relaxation
    elapsed: float  # seconds since this (possibly resumed) run started
    positions: Callable[[], tuple[np.ndarray, np.ndarray]]  # () -> (x (n,2), radius (n,))


def grain_sizes(params: Params, rng: np.random.Generator, k: int) -> tuple[float, float]:
    """Radius and mass of grain k (draws from rng only for size_order='random')."""
    m, order = params.model, params.growth.size_order
    if order == "alternate":
        small = k % 2 == 0
    elif order == "random":
        small = k == 0 or bool(rng.random() < 0.5)
    else:
        small = order == "small"
    return (m.radius_small, m.mass_small) if small else (m.radius_large, m.mass_large)


def insertion_height(x: float, r: float, xs: np.ndarray, rs: np.ndarray, clearance: float) -> float:
    """Lowest centre height at abscissa x with no overlap against grains or floor, plus
    the clearance."""
    y = r
    if len(rs):
        dx = np.abs(xs[:, 0] - x)
        reach = rs + r
        near = dx < reach
        if near.any():
            y = max(y, float(np.max(xs[near, 1] + np.sqrt(reach[near] ** 2 - dx[near] ** 2))))
    return y + clearance


class _Log:
    def __init__(self, initial: dict[str, np.ndarray] | None = None):
        self.rows: dict[str, list] = {k: [] for k in LOG_FIELDS}
        if initial:
            for k in LOG_FIELDS:
                self.rows[k] = np.asarray(initial[k]).tolist()

    def append(self, report: Any, seconds: float) -> None:
        for k in LOG_FIELDS:
            self.rows[k].append(seconds if k == "seconds" else getattr(report, k))

    def arrays(self) -> dict[str, np.ndarray]:
        out = {k: np.asarray(v, dtype=float) for k, v in self.rows.items() if k != "stop_reason"}
        out["stop_reason"] = np.asarray(self.rows["stop_reason"], dtype=str)
        for k in ("iterations", "slips", "contacts_made", "contacts_broken"):
            out[k] = out[k].astype(np.int64)
        out["converged"] = out["converged"].astype(bool)
        return out


def pile_from_state(
    params: Params, state: Any, log: dict[str, np.ndarray], frames: list[np.ndarray]
) -> Pile:
    """A Pile of plain arrays from an engine state."""
    c, f = state.contacts, state.floor
    return Pile(
        params=params,
        x=np.array(state.x, dtype=float),
        theta=np.array(state.theta, dtype=float),
        radius=np.array(state.radius, dtype=float),
        mass=np.array(state.mass, dtype=float),
        contacts=Contacts(
            np.asarray(c.i, np.int64),
            np.asarray(c.j, np.int64),
            np.asarray(c.overlap, float),
            np.asarray(c.spring, float),
            np.asarray(c.force, float).reshape(-1, 2),
        ),
        floor=FloorContacts(
            np.asarray(f.i, np.int64),
            np.asarray(f.overlap, float),
            np.asarray(f.spring, float),
            np.asarray(f.force, float).reshape(-1, 2),
        ),
        fixed=np.asarray(state.fixed, bool),
        log=log,
        snapshots=Snapshots.in_memory(frames),
    )


def grow(
    params: Params | None = None,
    *,
    recording: str | Path | None = None,
    resume: bool = False,
    callback: Callable[[GrainEvent], None] | None = None,
    arch: str = "cpu",
    checkpoint_seconds: float = 30.0,
    overwrite: bool = False,
    **kwargs: Any,
) -> Pile:
    """Grow one pile grain by grain.

    Parameters
    ----------
    params, **kwargs
        A full :class:`Params`, and/or flat overrides by name (``n=500, mu=0.1``).
    recording
        HDF5 path. Written atomically every ``checkpoint_every`` grains (or
        ``checkpoint_seconds``), on Ctrl-C or an error (keeping every finished grain),
        and at the end.
    resume
        Continue from the checkpoint in ``recording``; the result is bit-identical to an
        uninterrupted run. The stored parameters must match the requested ones.
    callback
        Called with a :class:`GrainEvent` after each grain.
    arch
        Taichi backend: "cpu" (default), "cuda" or "vulkan".
    overwrite
        Allow a fresh run to replace an existing recording (refused otherwise, so that a
        finished or interrupted pile is never lost by mistake).
    """
    from . import recording as rec
    from .engine import Engine, init

    params = params.replace(**kwargs) if params is not None else Params.from_kwargs(**kwargs)
    gp = params.growth
    validity.check_memory(gp.n)  # before Taichi allocates what the machine does not have
    if recording is not None and not resume and not overwrite and Path(recording).exists():
        raise ValueError(
            f"recording={str(recording)!r} exists: pass resume=True to continue "
            "it or overwrite=True to replace it"
        )
    rng = np.random.default_rng(gp.seed)
    log = _Log()
    frames: list[np.ndarray] = []
    init(arch=arch)
    engine = Engine(params.model, params.relax, capacity=gp.n)

    if resume:
        if recording is None:
            raise ValueError("resume=True needs a recording path to resume from")
        cp = rec.read_checkpoint(recording)
        if cp.pile.params != params:
            raise ValueError(
                f"{recording}: its parameters differ from the requested ones; "
                "resume with the same parameters (or none beyond the path)"
            )
        if cp.complete:
            return cp.pile
        engine.load_state(cp.pile)
        rng.bit_generator.state = cp.rng_state
        log = _Log(cp.pile.log)
        frames = [cp.pile.snapshots.positions(k) for k in range(len(cp.pile.snapshots))]

    state = engine.state()  # the last finished (static) state
    rng_done = rng.bit_generator.state  # the random state right after it

    def snapshot_pile() -> Pile:
        return pile_from_state(params, state, log.arrays(), frames)

    def checkpoint() -> None:
        if recording is not None:
            rec.write_recording(
                recording, snapshot_pile(), frames, rng_state=rng_done, complete=False
            )

    start = time.perf_counter()
    last_checkpoint = start
    try:
        for k in range(len(state.radius), gp.n):
            radius, mass = grain_sizes(params, rng, k)
            if k == 0:
                x, y = 0.0, radius
            else:
                x = float(rng.uniform(-gp.noise, gp.noise))
                y = insertion_height(x, radius, state.x, state.radius, gp.clearance)
            engine.add_grain(x, y, radius, mass)
            t0 = time.perf_counter()
            report = engine.relax()
            log.append(report, time.perf_counter() - t0)
            state = engine.state()
            validity.check_positions(state.x[:, 1], state.radius)  # through the floor?
            rng_done = rng.bit_generator.state
            n_done = k + 1
            if n_done % gp.snapshot_every == 0 or n_done == gp.n:
                frames.append(np.array(state.x, dtype=float))
            if callback is not None:
                callback(
                    GrainEvent(
                        k,
                        n_done,
                        gp.n,
                        report,
                        len(state.contacts.i),
                        time.perf_counter() - start,
                        lambda st=state: (st.x, st.radius),
                    )
                )
            now = time.perf_counter()
            if n_done < gp.n and (
                n_done % gp.checkpoint_every == 0 or now - last_checkpoint > checkpoint_seconds
            ):
                validity.check_state(state)  # every overlap, as often as checkpoints
                checkpoint()
                last_checkpoint = now
        validity.check_state(state)  # never marked complete outside the contact law
    except BaseException:
        # Ctrl-C, SIGTERM (the app turns it into an exception) or an engine error: keep
        # every grain that had finished relaxing (a grain added but not yet relaxed is
        # dropped: the checkpoint is the last finished state and the random state after it).
        if len(state.radius) > 0:
            checkpoint()
        raise
    pile = snapshot_pile()
    if recording is not None:
        rec.write_recording(recording, pile, frames, rng_state=rng_done, complete=True)
        pile.source = Path(recording)
    return pile
