"""The Pile: one grown (or growing) pile as plain numpy arrays. No Taichi here.

Conventions (storage frame): x horizontal, y up from the floor (y = 0 is the floor).
Forces are full vectors (normal plus tangential) in that frame, so the balance of
every grain can be checked from a recording alone:

* ``contacts.force[k]`` is the force on grain ``contacts.i[k]`` from grain
  ``contacts.j[k]`` (grain j feels minus that); each touching pair is listed once, i < j;
* ``floor.force[k]`` is the force of the floor on grain ``floor.i[k]``.

Analyses that use the paper's frame (z down from the apex) convert from this one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .params import Params


@dataclass
class Contacts:
    """Grain-grain contacts of a static state (only pairs that overlap)."""

    i: np.ndarray  # (K,) int64, i < j
    j: np.ndarray  # (K,) int64
    overlap: np.ndarray  # (K,) r_i + r_j - |x_j - x_i|, > 0
    spring: np.ndarray  # (K,) tangential spring elongation t (signed, along t_hat = perp(n))
    force: np.ndarray  # (K, 2) full force on grain i from grain j

    @classmethod
    def empty(cls) -> Contacts:
        z = np.zeros(0)
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), z, z.copy(), np.zeros((0, 2)))

    def __len__(self) -> int:
        return len(self.i)


@dataclass
class FloorContacts:
    """Grains touching the floor, and the floor's force on each."""

    i: np.ndarray  # (F,) int64
    overlap: np.ndarray  # (F,) r_i - y_i (0 for a fixed grain that was lifted off)
    spring: np.ndarray  # (F,) tangential floor spring (0 for fixed grains)
    force: np.ndarray  # (F, 2) full force of the floor on grain i

    @classmethod
    def empty(cls) -> FloorContacts:
        z = np.zeros(0)
        return cls(np.zeros(0, np.int64), z, z.copy(), np.zeros((0, 2)))

    def __len__(self) -> int:
        return len(self.i)


class Snapshots:
    """Positions recorded during growth: ``n[k]`` grains at snapshot k.

    The grains' radii never change, so a snapshot is only positions; grain ``g`` of any
    snapshot has radius ``pile.radius[g]``. Loading from a recording is lazy: the final
    state's analyses never touch the snapshots.
    """

    def __init__(self, n: np.ndarray, loader: Callable[[int], np.ndarray]):
        self.n = np.asarray(n, dtype=np.int64)
        self._loader = loader

    def __len__(self) -> int:
        return len(self.n)

    def positions(self, k: int) -> np.ndarray:
        """(n[k], 2) positions of snapshot k."""
        if not -len(self) <= k < len(self):
            raise IndexError(f"snapshot {k} out of range: the pile has {len(self)} snapshots")
        return self._loader(k % len(self))

    def __iter__(self):
        for k in range(len(self)):
            yield int(self.n[k]), self.positions(k)

    @classmethod
    def in_memory(cls, frames: list[np.ndarray]) -> Snapshots:
        frames = [np.asarray(f, dtype=float) for f in frames]
        return cls(np.array([len(f) for f in frames], dtype=np.int64), lambda k: frames[k])


LOG_FIELDS = (
    "iterations",
    "max_force",
    "max_torque",
    "slips",
    "contacts_made",
    "contacts_broken",
    "energy",
    "seconds",
    "converged",
    "stop_reason",
)


@dataclass
class Pile:
    """A pile's parameters, its final static state and its growth history."""

    params: Params
    x: np.ndarray  # (N, 2) centres
    theta: np.ndarray  # (N,) rotation angles
    radius: np.ndarray  # (N,)
    mass: np.ndarray  # (N,)
    contacts: Contacts
    floor: FloorContacts
    fixed: np.ndarray  # (N,) bool: fixed to the floor (floor='fixed')
    log: dict[str, np.ndarray]  # per grain: LOG_FIELDS
    snapshots: Snapshots = field(default_factory=lambda: Snapshots.in_memory([]))
    versions: dict[str, str] = field(default_factory=dict)
    source: Path | None = None  # the recording it was read from, if any

    @property
    def n(self) -> int:
        return len(self.radius)

    @property
    def total_mass(self) -> float:
        return float(self.mass.sum())

    @property
    def complete(self) -> bool:
        """True when all params.growth.n grains were grown."""
        return self.n == self.params.growth.n

    def net_forces(self) -> np.ndarray:
        """(N, 2) sum of contact, floor and gravity forces on each grain, from the arrays."""
        g = self.params.model.g
        f = np.zeros((self.n, 2))
        f[:, 1] -= self.mass * g
        np.add.at(f, self.contacts.i, self.contacts.force)
        np.add.at(f, self.contacts.j, -self.contacts.force)
        np.add.at(f, self.floor.i, self.floor.force)
        return f

    def save(self, path: str | Path, overwrite: bool = False) -> Path:
        """Write the pile as an HDF5 recording (see taichipile.recording).

        An existing file is refused (FileExistsError) unless ``overwrite=True``, so that
        no recording is replaced by mistake.
        """
        from .recording import save_pile

        return save_pile(self, path, overwrite=overwrite)


def load(path: str | Path) -> Pile:
    """Read a pile from an HDF5 recording."""
    from .recording import load_pile

    return load_pile(path)
