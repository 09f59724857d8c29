"""Plain-data results of the engine (numpy only, no Taichi)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from ..pile import Contacts, FloorContacts


class Status(IntEnum):
    """Where a relaxation kernel stands when it returns: the one source of the kernels'
    status ints (``laws.ST_*``) and of the names in ``RelaxReport.stop_reason``.

    RUNNING: the batch ended, call again. CONVERGED .. DT_MIN: the relaxation stopped
    (see :class:`RelaxReport`). NEED_CELLS / NEED_PAIRS: a capacity must grow (Python
    reallocates and calls again). LOST: a rebuild lost touching contacts. NAN: non-finite
    or runaway positions or forces.
    """

    RUNNING = 0
    CONVERGED = 1
    MAX_ITER = 2
    STALLED = 3
    DT_MIN = 4
    NEED_CELLS = 5
    NEED_PAIRS = 6
    LOST = 7
    NAN = 8

    @property
    def stop_reason(self) -> str:
        """The name a stopped relaxation reports (``"converged"``, ``"max_iter"``, ...)."""
        return self.name.lower()


STOPPED = (Status.CONVERGED, Status.MAX_ITER, Status.STALLED, Status.DT_MIN)
STOP_REASONS = tuple(s.stop_reason for s in STOPPED)


@dataclass(frozen=True)
class CGStats:
    """Where one CG relaxation's force evaluations went (``RelaxReport.cg``).

    Attributes:
        iterations: CG iterations (accepted points, each committed).
        line_search_evals: trial evaluations of the line searches.
        commit_evals: evaluations that committed a point (springs and slips written):
            one per iteration and the first one.
        restarts_slip: directions reset to the force because the accepted point slipped.
        restarts_period: ... because ``cg_restart`` iterations had passed.
        restarts_descent: ... because the conjugate direction was no descent direction.
        steepest: iterations along the plain force (every restart, the first iteration,
            and PR+ clipping beta to 0).
        line_search_capped: line searches stopped by ``cg_ls_max`` trials.
        kept_commits: accepted points committed from the springs their trial kept, with
            no evaluation of their own (``cg_line_search='wolfe'``).
        runs: runs of conjugate directions (each starts at a steepest-descent iteration).
        decades_per_run: mean of log10 |F|^2 (start) / |F|^2 (end) over the runs that
            ended (nan when none did).
    """

    iterations: int
    line_search_evals: int
    commit_evals: int
    restarts_slip: int
    restarts_period: int
    restarts_descent: int
    steepest: int
    line_search_capped: int
    kept_commits: int
    runs: int
    decades_per_run: float

    @property
    def evals(self) -> int:
        """All force evaluations of the relaxation (``RelaxReport.iterations`` for CG)."""
        return self.line_search_evals + self.commit_evals


@dataclass(frozen=True)
class RelaxReport:
    """The outcome of one :meth:`Engine.relax`.

    Attributes:
        iterations: solver iterations (moves) taken.
        max_force: max over free grains of |F_i| / (m_i g) at the final evaluation.
        max_torque: max over free grains of |tau_i| / (m_i g r_i).
        slips: Coulomb slip events (grain-grain and floor, one per contact per iteration).
        contacts_made: contacts (grain-grain and floor) that closed during the relaxation.
        contacts_broken: contacts that opened.
        energy: springs (normal, tangential, floor) plus sum m g y, final state.
        converged: True only when both residuals are below tol.
        stop_reason: "converged", "max_iter", "stalled" (FIRE: n_neg_max consecutive
            uphill steps) or "dt_min" (FIRE: n_neg_max uphill steps at dt_min).
        seconds: wall time of the call.
        rebuilds: neighbour-list rebuilds (>= 1: always one at the start).
        touching: touching grain pairs at the end (the pairs :meth:`Engine.state` lists).
        seat_iterations: iterations of the new grain alone on the frozen pile before the
            whole-pile relaxation (``Relaxation.seat_iter``; 0: not seated). Each costs
            the new grain's few pairs, not the pile's.
        cg: the CG solver's counters (:class:`CGStats`); None for FIRE. For CG,
            ``iterations`` counts force evaluations (the cost).
    """

    iterations: int
    max_force: float
    max_torque: float
    slips: int
    contacts_made: int
    contacts_broken: int
    energy: float
    converged: bool
    stop_reason: str
    seconds: float
    rebuilds: int
    touching: int = 0
    seat_iterations: int = 0
    cg: CGStats | None = None


@dataclass
class EngineState:
    """A complete, restorable engine state as numpy arrays.

    Frame: x horizontal, y up, floor at y = 0. ``contacts`` holds touching pairs only
    (i < j, sorted by (i, j)); ``contacts.force[k]`` is the full force (normal plus
    tangential) on grain i from grain j. ``floor`` lists grains touching the floor
    and every fixed grain; ``floor.force`` is the floor's force on the grain, for a
    fixed grain the reaction that balances it: -(sum of contact forces + weight).
    """

    x: np.ndarray  # (n, 2)
    theta: np.ndarray  # (n,)
    radius: np.ndarray  # (n,)
    mass: np.ndarray  # (n,)
    fixed: np.ndarray  # (n,) bool
    contacts: Contacts
    floor: FloorContacts

    @property
    def n(self) -> int:
        return len(self.radius)
