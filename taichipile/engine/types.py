"""Plain-data results of the engine (numpy only, no Taichi)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..pile import Contacts, FloorContacts

STOP_REASONS = ("converged", "max_iter", "stalled", "dt_min")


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
