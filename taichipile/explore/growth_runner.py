"""A growth in a thread beside the page: pause, resume, step one grain, speed, stop.

Owns only the thread and the latest state. The page never waits on the growth and the
growth never waits on the page: after each grain the callback replaces one slot with the
newest positions (so updates coalesce; a slow page skips states, never falls behind) and
appends one row to the per-grain log. While the growth is held (paused), the whole pile
at that grain is read once, for the page to inspect, and checkpointed (so a pause always
leaves the recording on disk); the finished pile is published the same way. The
recording is written by :func:`taichipile.grow` itself; stopping raises from the
callback, which makes ``grow`` checkpoint every finished grain before it returns. A
resumed growth starts its log with the rows of the recording it continues.

No Bokeh here, and nothing of the engine beyond the public GrainEvent.
"""

from __future__ import annotations

import dataclasses
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis._util import is_large
from ..params import Params
from ..pile import Pile
from .data import tan_phi

LOG_COLUMNS = ("grain", "iterations", "residual", "slips", "tan_phi")


class StopGrowth(Exception):
    """Raised from the growth callback to end ``grow`` (after its checkpoint)."""


def _positions_pile(event: Any, params: Params) -> Pile:
    """A positions-only Pile (no forces) from ``event.positions()``, which every
    GrainEvent carries and which is cheap: what the page shows after every grain."""
    x, radius = event.positions()
    return Pile.from_arrays(np.array(x, dtype=float), np.array(radius, dtype=float), params=params)


def _pile_of(event: Any, params: Params) -> Pile:
    """The whole current pile of a GrainEvent, forces included, where the event has the
    public lazy accessor ``event.pile()`` (valid only during the callback, and costly:
    called once per pause, never per grain); otherwise the positions-only pile. The one
    place that knows how to get the full state out of an event."""
    accessor = getattr(event, "pile", None)
    if callable(accessor):
        try:
            return accessor()
        except RuntimeError:  # an event that carries no pile
            pass
    return _positions_pile(event, params)


def resumed_rows(pile: Pile) -> list[tuple[float, ...]]:
    """The log rows (LOG_COLUMNS) of the grains a resumed growth starts from: its
    recording's per-grain log; tan(phi) at the snapshots (NaN between them)."""
    tan = np.full(pile.n, np.nan)
    for k, n in enumerate(pile.snapshots.n):
        if n > 0:
            x = pile.snapshots.positions(k)
            tan[n - 1] = tan_phi(Pile.from_arrays(x, pile.radius[:n], params=pile.params))
    log = pile.log
    return [
        (
            float(g),
            float(log["iterations"][g]),
            float(log["max_force"][g]),
            float(log["slips"][g]),
            float(tan[g]),
        )
        for g in range(pile.n)
    ]


def _checkpoint(event: Any) -> None:
    """Write the event's grain to the recording, where the event can (GrainEvent)."""
    write = getattr(event, "checkpoint", None)
    if callable(write):
        try:
            write()
        except RuntimeError:  # an event that cannot checkpoint
            pass


@dataclass(frozen=True)
class LiveState:
    """The newest state the growth has published."""

    version: int = 0  # grows by one per published grain
    n_done: int = 0
    n_total: int = 0
    x: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    radius: np.ndarray = field(default_factory=lambda: np.zeros(0))
    large: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    phase: str = "starting"  # starting, running, pausing, paused, finished, stopped, failed
    error: str = ""
    held: Pile | None = None  # the whole pile where the growth is held (version held_at)
    held_at: int = -1
    resumed_at: int = 0  # grains of the recording a resumed growth started from


class GrowthRunner:
    """One growth in a daemon thread, controlled from any thread."""

    def __init__(
        self,
        params: Params,
        recording: str | Path,
        *,
        resume: bool = False,
        arch: str = "cpu",
        delay: float = 0.0,
        paused: bool = False,
    ):
        self.params = params
        self.recording = Path(recording)
        self.resume = resume
        self.arch = arch
        self._cond = threading.Condition()
        self._delay = max(0.0, float(delay))
        self._paused = paused
        self._steps = 0
        self._stop = False
        self._waiting = False
        self._state = LiveState(n_total=params.growth.n)
        self._rows: list[tuple[float, ...]] = []
        if resume:
            from ..recording import load_pile

            start = load_pile(self.recording)
            self._rows = resumed_rows(start)
            self._state = LiveState(
                n_done=start.n,
                n_total=params.growth.n,
                x=start.x,
                radius=start.radius,
                large=is_large(start),
                resumed_at=start.n,
            )
        self._thread = threading.Thread(target=self._run, name="taichipile-growth", daemon=True)

    # ------------------------------------------------------------------ controls

    def start(self) -> None:
        self._thread.start()

    def pause(self) -> None:
        with self._cond:
            self._paused = True
            self._cond.notify_all()

    def resume_growth(self) -> None:
        with self._cond:
            self._paused, self._steps = False, 0
            self._cond.notify_all()

    def step(self) -> None:
        """Let exactly one more grain grow, then hold (only while paused)."""
        with self._cond:
            if self._paused:
                self._steps += 1
                self._cond.notify_all()

    @property
    def delay(self) -> float:
        """Seconds the growth waits after each grain (0: full speed)."""
        return self._delay

    def set_delay(self, seconds: float) -> None:
        with self._cond:
            self._delay = max(0.0, float(seconds))
            self._cond.notify_all()

    def stop(self, timeout: float = 60.0) -> None:
        """End the growth after the grain in progress (checkpointed) and wait for it."""
        with self._cond:
            self._stop = True
            self._cond.notify_all()
        if self._thread.is_alive():
            self._thread.join(timeout)

    # ------------------------------------------------------------------ reading

    def latest(self) -> LiveState:
        with self._cond:
            phase = self._state.phase
            if phase == "running" and self._paused:
                phase = "paused" if self._waiting else "pausing"
            return dataclasses.replace(self._state, phase=phase)

    def rows_since(self, k: int) -> dict[str, np.ndarray]:
        """The per-grain log rows from row k on, as columns of LOG_COLUMNS."""
        with self._cond:
            rows = self._rows[k:]
        arr = np.array(rows, dtype=float).reshape(-1, len(LOG_COLUMNS))
        return {name: arr[:, c] for c, name in enumerate(LOG_COLUMNS)}

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    # ------------------------------------------------------------------ the thread

    def _set(self, **changes: Any) -> None:
        self._state = dataclasses.replace(self._state, **changes)

    def _run(self) -> None:
        import taichipile as tp

        with self._cond:
            self._set(phase="running")
        try:
            final = tp.grow(
                self.params,
                recording=self.recording,
                resume=self.resume,
                callback=self._on_grain,
                arch=self.arch,
            )
        except StopGrowth:
            with self._cond:
                self._set(phase="stopped")
        except Exception as e:  # on the page and in the terminal; never a silent death
            msg = " ".join(str(e).split()) or type(e).__name__
            with self._cond:
                self._set(phase="failed", error=msg)
            print(f"explore: the growth failed: {msg}", file=sys.stderr, flush=True)
        else:
            with self._cond:  # the finished pile, forces and all, for the page to inspect
                self._set(
                    phase="finished",
                    version=self._state.version + 1,
                    n_done=final.n,
                    x=final.x,
                    radius=final.radius,
                    large=is_large(final),
                    held=final,
                    held_at=self._state.version + 1,
                )

    def _on_grain(self, event: Any) -> None:
        pile = _positions_pile(event, self.params)
        report = event.report
        row = (event.index, report.iterations, report.max_force, report.slips, tan_phi(pile))
        with self._cond:
            self._rows.append(row)
            self._set(
                version=self._state.version + 1,
                n_done=event.n_done,
                x=pile.x,
                radius=pile.radius,
                large=is_large(pile),
            )
            self._hold(event)
            if self._stop:
                raise StopGrowth()

    def _hold(self, event: Any) -> None:
        """Wait (the caller holds the lock) for the delay, while paused, or for a step;
        read the whole pile once where the growth is held."""
        deadline = time.monotonic() + self._delay
        while not self._stop:
            if self._paused:
                if self._steps > 0:
                    self._steps -= 1
                    break
                if self._state.held_at != self._state.version:
                    self._cond.release()  # the page keeps reading while the pile is read
                    try:
                        held = _pile_of(event, self.params)
                        _checkpoint(event)  # a paused growth is on disk
                    finally:
                        self._cond.acquire()
                    self._set(held=held, held_at=self._state.version)
                    continue  # a step or resume may have come meanwhile
                self._waiting = True
                self._cond.wait(0.5)
                continue
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            self._cond.wait(remaining)
        self._waiting = False
