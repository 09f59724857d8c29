"""The growth protocol: where each grain goes, relaxing after it, the per-grain log,
progress callbacks, checkpoints and resume, and holding SIGINT/SIGTERM to grain
boundaries so that a checkpoint is always one whole grain.

Knows nothing of how progress is shown, nor of HDF5 details (``recording`` owns those).

Protocol (the paper's): the first grain (small) rests on the floor at x = 0; each next
grain goes at x drawn uniformly from [-noise, noise] by a seeded numpy Generator, at the
lowest height where it overlaps nothing (grains or floor) plus the clearance; then the
pile is relaxed until force and torque vanish on every grain to the tolerance.
"""

from __future__ import annotations

import logging
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import validity
from .outputs import holds_recording
from .params import Params
from .pile import LOG_FIELDS, Contacts, FloorContacts, Pile, SnapshotContacts, Snapshots


@dataclass(frozen=True)
class GrainEvent:
    """Sent to the progress callback after each grain's relaxation.

    ``positions()`` gives the centres (n, 2) and radii (n,) after this grain: cheap (the
    growth reads them back anyway) and valid at any time. ``pile()`` gives the whole
    :class:`Pile` so far (angles, contacts, floor, log, snapshots); it reads the full
    state back from the engine, which costs about as much as a short relaxation, so the
    growth builds it only when asked, and only during the callback for this grain (it
    raises ``RuntimeError`` once the growth has moved on). ``checkpoint()`` writes this
    grain to the recording now (e.g. when a page pauses the growth), under the same
    rule; it does nothing without a recording or when the grain is on disk already.
    """

    index: int  # 0-based index of the grain just relaxed
    n_done: int
    n_total: int
    report: Any  # the engine's RelaxReport
    contacts: int  # touching grain pairs after the relaxation
    elapsed: float  # seconds since this (possibly resumed) run started
    positions: Callable[[], tuple[np.ndarray, np.ndarray]]  # () -> (x (n,2), radius (n,))
    _pile: Callable[[], Pile] | None = field(default=None, repr=False, compare=False)
    _checkpoint: Callable[[], None] | None = field(default=None, repr=False, compare=False)

    def pile(self) -> Pile:
        """The whole pile after this grain (built on demand; see the class docstring)."""
        if self._pile is None:
            raise RuntimeError("this GrainEvent carries no pile")
        return self._pile()

    def checkpoint(self) -> None:
        """Write this grain to the recording now (see the class docstring)."""
        if self._checkpoint is None:
            raise RuntimeError("this GrainEvent cannot checkpoint")
        self._checkpoint()


def grain_sizes(params: Params, rng: np.random.Generator, k: int) -> tuple[float, float]:
    """Radius and mass of grain k (draws from rng only for size_order='random')."""
    m, order = params.model, params.growth.size_order
    if order == "alternate":
        small = k % 2 == 0
    elif order == "alternate-large":
        small = k % 2 == 1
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
        for k in ("iterations", "slips", "contacts_made", "contacts_broken", "seat_iterations"):
            out[k] = out[k].astype(np.int64)
        out["converged"] = out["converged"].astype(bool)
        return out


def snapshot_contacts(state: Any) -> SnapshotContacts:
    """The forces a snapshot keeps, from an engine state: pairs and floor grains with
    their forces (no overlaps, which follow from positions, and no springs)."""
    c, f = state.contacts, state.floor
    return SnapshotContacts(
        np.stack([np.asarray(c.i, np.int64), np.asarray(c.j, np.int64)], axis=1).reshape(-1, 2),
        np.asarray(c.force, float).reshape(-1, 2),
        np.asarray(f.i, np.int64).reshape(-1),
        np.asarray(f.force, float).reshape(-1, 2),
    )


def pile_from_state(
    params: Params,
    state: Any,
    log: dict[str, np.ndarray],
    frames: list[np.ndarray],
    frame_contacts: list[SnapshotContacts] | None = None,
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
        snapshots=Snapshots.in_memory(frames, frame_contacts),
    )


@dataclass(frozen=True)
class _Record:
    """The last finished grain: what a checkpoint of it holds besides the engine's state.

    The loop publishes a new one with a single assignment once every part of the grain
    is in place (log row, snapshot frame, random state), so a checkpoint never mixes two
    grains: it writes the first ``n_done`` log rows and ``n_frames`` frames.
    """

    n_done: int
    x: np.ndarray  # (n_done, 2) centres, read back after the relaxation
    rng_state: dict  # the random state right after this grain
    n_frames: int


class _HeldSignals:
    """Holds SIGINT and SIGTERM from the start of the growth loop to its end.

    A signal only sets ``pending``; the loop acts on it at the next grain boundary, where
    the engine holds a finished grain: it checkpoints that grain, then runs the handler
    that was installed before (SIGINT's default raises KeyboardInterrupt; taichipile grow
    turns SIGTERM into an exception). So no signal lands between the parts of a grain's
    record, and a second one (a double Ctrl-C) cannot interrupt the checkpoint's write.
    Only the main thread receives signals and may install handlers: elsewhere this
    does nothing.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.pending: int | None = None
        self._old: dict[int, Any] = {}

    def __enter__(self) -> _HeldSignals:
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                old = signal.getsignal(sig)
                if old is not None:  # None: a handler not set from Python, left alone
                    self._old[sig] = signal.signal(sig, self._hold)
        return self

    def _hold(self, signum: int, frame: Any) -> None:
        if self.pending is None:  # one stop asked; a repeat while it is served is dropped
            self.pending = signum

    def __exit__(self, *exc: Any) -> None:
        self._restore()

    def _restore(self) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old = {}

    def deliver(self) -> None:
        """Restore the previous handlers and run the one of the held signal, if any."""
        if self.pending is None:
            return
        sig, self.pending = self.pending, None
        old = self._old.get(sig)
        self._restore()
        if old == signal.SIG_IGN:
            return
        if callable(old):
            old(sig, None)  # signal.default_int_handler raises KeyboardInterrupt
        elif sig == signal.SIGINT:
            raise KeyboardInterrupt
        else:
            signal.raise_signal(sig)  # SIG_DFL: the default action, now that it is back


class _Run:
    """One growth's state on the Python side: the engine, the random generator, the log,
    the snapshot frames, the radii, and the record of the last finished grain."""

    def __init__(
        self,
        params: Params,
        engine: Any,
        recording: str | Path | None,
        author: str | None,
        snapshot_forces: bool = True,
    ):
        self.params = params
        self.engine = engine
        self.recording = recording
        self.author = author
        self.rng = np.random.default_rng(params.growth.seed)
        self.log = _Log()
        self.frames: list[np.ndarray] = []
        # each frame's forces; None when this growth keeps positions only
        self.frame_contacts: list[SnapshotContacts] | None = [] if snapshot_forces else None
        self.radii = np.zeros(params.growth.n)  # every grain's radius, set at its insertion
        self.done = _Record(0, np.zeros((0, 2)), self.rng.bit_generator.state, 0)
        self.written = -1  # n_done of the checkpoint on disk

    def resume_from(self, cp: Any) -> None:
        """Continue from a checkpoint (a :class:`recording.Checkpoint`)."""
        p = cp.pile
        self.engine.load_state(p)
        self.rng.bit_generator.state = cp.rng_state
        self.log = _Log(p.log)
        self.frames = [p.snapshots.positions(k) for k in range(len(p.snapshots))]
        if self.frame_contacts is not None and (p.snapshots.has_contacts or not self.frames):
            self.frame_contacts = [p.snapshots.contacts(k) for k in range(len(self.frames))]
        else:  # a recording of positions only goes on as one
            self.frame_contacts = None
        self.radii[: p.n] = p.radius
        self.done = _Record(p.n, self.engine.positions(), cp.rng_state, len(self.frames))
        self.written = p.n

    def step(self, k: int) -> Any:
        """Insert grain k, relax, and publish its record; returns the RelaxReport."""
        gp = self.params.growth
        radius, mass = grain_sizes(self.params, self.rng, k)
        if k == 0:
            x, y = 0.0, radius
        else:
            x = float(self.rng.uniform(-gp.noise, gp.noise))
            y = insertion_height(x, radius, self.done.x, self.radii[:k], gp.clearance)
        self.radii[k] = radius
        self.engine.add_grain(x, y, radius, mass)
        t0 = time.perf_counter()
        report = self.engine.relax()
        self.log.append(report, time.perf_counter() - t0)
        positions = self.engine.positions()  # all the next insertion needs
        if (k + 1) % gp.snapshot_every == 0 or k + 1 == gp.n:
            self.frames.append(positions)
            if self.frame_contacts is not None:
                self.frame_contacts.append(snapshot_contacts(self.engine.state()))
        # one assignment publishes the whole grain (see _Record)
        self.done = _Record(k + 1, positions, self.rng.bit_generator.state, len(self.frames))
        return report

    def pile(self, r: _Record | None = None) -> Pile:
        """The full pile at record r (default: the last); the engine must still hold it."""
        r = self.done if r is None else r
        if self.engine.n != r.n_done:
            raise RuntimeError(f"the engine has moved on from grain {r.n_done}")
        log_rows = {k: v[: r.n_done] for k, v in self.log.arrays().items()}
        state = self.engine.state()
        return pile_from_state(
            self.params, state, log_rows, self.frames[: r.n_frames], self._contacts_of(r)
        )

    def _contacts_of(self, r: _Record) -> list[SnapshotContacts] | None:
        fc = self.frame_contacts
        return fc[: r.n_frames] if fc is not None else None

    def checkpoint(self, complete: bool = False, pile: Pile | None = None) -> Pile | None:
        """Write the last finished grain to the recording (unless already there); ``pile``:
        that grain's pile when the caller has built it already."""
        from . import recording as rec

        r = self.done
        if self.recording is None or (r.n_done == self.written and not complete):
            return None
        pile = self.pile(r) if pile is None else pile
        frames = self.frames[: r.n_frames]
        rec.write_recording(
            self.recording,
            pile,
            frames,
            rng_state=r.rng_state,
            complete=complete,
            author=self.author,
            frame_contacts=self._contacts_of(r),
        )
        self.written = r.n_done
        return pile

    def event(self, k: int, report: Any, elapsed: float) -> GrainEvent:
        """The callback's event for the grain just recorded; its pile() is lazy."""
        r = self.done
        cache: list[Pile] = []

        def pile() -> Pile:
            if self.done is not r:
                raise RuntimeError("GrainEvent.pile() is only available during its callback")
            if not cache:
                cache.append(self.pile(r))
            return cache[0]

        def positions() -> tuple[np.ndarray, np.ndarray]:
            return r.x.copy(), self.radii[: r.n_done].copy()

        def checkpoint() -> None:
            if self.done is not r:
                raise RuntimeError("GrainEvent.checkpoint() is only available during its callback")
            if self.recording is not None and self.written != r.n_done:
                self.checkpoint(pile=pile())

        return GrainEvent(
            k,
            r.n_done,
            self.params.growth.n,
            report,
            report.touching,
            elapsed,
            positions,
            pile,
            checkpoint,
        )


@holds_recording  # checks where the recording goes and locks it for the run
def grow(
    params: Params | None = None,
    *,
    recording: str | Path | None = None,
    resume: bool = False,
    callback: Callable[[GrainEvent], None] | None = None,
    arch: str = "cpu",
    checkpoint_seconds: float = 30.0,
    overwrite: bool = False,
    author: str | None = None,
    snapshot_forces: bool = True,
    **kwargs: Any,
) -> Pile:
    """Grow one pile grain by grain.

    Parameters
    ----------
    params, **kwargs
        A full :class:`Params`, and/or flat overrides by name (``n=500, mu=0.1``).
    recording
        HDF5 path. Written atomically every ``checkpoint_every`` grains (or
        ``checkpoint_seconds``), at the end, and on the way out of an interruption:
        SIGINT (Ctrl-C) or SIGTERM, when grow runs on the main thread, are held until the
        grain being relaxed is finished, which is then checkpointed before the signal's
        previous handler runs (KeyboardInterrupt by default); an exception of the
        callback keeps every finished grain; an error inside a relaxation keeps the last
        checkpoint.
    resume
        Continue from the checkpoint in ``recording``; the result is bit-identical to an
        uninterrupted run. The stored parameters must match the requested ones.
    callback
        Called with a :class:`GrainEvent` after each grain.
    arch
        Taichi backend: "cpu" (default) or "cuda" ("vulkan" is refused:
        :data:`taichipile.validity.UNTESTED_ARCHS`).
    overwrite
        Allow a fresh run to replace an existing recording (refused otherwise, so that a
        finished or interrupted pile is never lost by mistake).
    author
        The person the recording names in ``h5md/author`` (default: the environment's
        ``TAICHIPILE_AUTHOR``, else "unknown").
    snapshot_forces
        Keep the contact and floor forces of every snapshot (the default; see
        docs/recording.md for the size); False keeps positions only, as recordings made
        before did. A resumed recording of positions only goes on as one.

    Before any work the recording's folder is checked (made if needed) and
    ``<recording>.lock`` is locked for the run: a second run on the same recording is
    refused with :class:`taichipile.outputs.RecordingBusyError`.
    """
    from . import recording as rec
    from .engine import Engine, init

    params = params.replace(**kwargs) if params is not None else Params.from_kwargs(**kwargs)
    gp = params.growth
    validity.check_arch(arch)  # a backend the growth is not right on: refused, not tried
    validity.check_memory(gp.n)  # before Taichi allocates what the machine does not have
    if recording is not None:
        author = rec.author_name(author)  # refused now, not at the first checkpoint
    if recording is not None and not resume and not overwrite and Path(recording).exists():
        raise ValueError(
            f"recording={str(recording)!r} exists: pass resume=True to continue "
            "it or overwrite=True to replace it"
        )
    init(arch=arch)
    engine = Engine(params.model, params.relax, capacity=gp.n)
    run = _Run(params, engine, recording, author, snapshot_forces)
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
        run.resume_from(cp)

    start = time.perf_counter()
    last_checkpoint = start
    with _HeldSignals() as held:
        try:
            for k in range(run.done.n_done, gp.n):
                report = run.step(k)
                validity.check_positions(run.done.x[:, 1], run.radii[: k + 1])  # the floor
                if callback is not None:
                    callback(run.event(k, report, time.perf_counter() - start))
                now = time.perf_counter()
                if k + 1 < gp.n:
                    if (
                        (k + 1) % gp.checkpoint_every == 0
                        or now - last_checkpoint > checkpoint_seconds
                        or held.pending is not None
                    ):
                        written = run.checkpoint()
                        if written is not None:  # every overlap, as often as checkpoints
                            validity.check_state(written)
                        last_checkpoint = now
                    held.deliver()  # a held SIGINT/SIGTERM stops here, its grain on disk
            final = run.pile()
            validity.check_state(final)  # never marked complete outside the contact law
            pile = run.checkpoint(complete=True, pile=final) if recording is not None else final
        except BaseException:
            # Ctrl-C, SIGTERM, an error of the callback or of the engine: keep every grain
            # that had finished, when the engine still holds it (an error inside a
            # relaxation leaves the last checkpoint: the grains since are regrown on
            # resume, bit for bit).
            if run.done.n_done > 0 and run.engine.n == run.done.n_done:
                run.checkpoint()
            raise
        held.deliver()  # held during the final write: the caller still asked to stop
    if recording is not None:
        pile.source = Path(recording)
    _warn_unconverged(pile)
    return pile


def _warn_unconverged(pile: Pile) -> None:
    """A logging warning (logger "taichipile") when some relaxation hit its cap or stalled:
    the pile is kept, but those grains are not in balance to the tolerance."""
    bad = ~np.asarray(pile.log["converged"], bool)
    if bad.any():
        first = int(np.argmax(bad))
        reasons = sorted(set(np.asarray(pile.log["stop_reason"])[bad].tolist()))
        logging.getLogger("taichipile").warning(
            "%d of %d relaxations did not converge (first at grain %d: %s); raise max_iter "
            "or loosen tol",
            int(bad.sum()),
            len(bad),
            first,
            ", ".join(reasons),
        )
