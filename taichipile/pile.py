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
from typing import Any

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

    def __repr__(self) -> str:  # the arrays' own repr runs to tens of kB in a notebook
        return f"Contacts({len(self)} pairs: i, j, overlap, spring, force)"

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

    def __repr__(self) -> str:
        return f"FloorContacts({len(self)} grains: i, overlap, spring, force)"

    @classmethod
    def empty(cls) -> FloorContacts:
        z = np.zeros(0)
        return cls(np.zeros(0, np.int64), z, z.copy(), np.zeros((0, 2)))

    def __len__(self) -> int:
        return len(self.i)


@dataclass(frozen=True)
class SnapshotContacts:
    """The forces of one growth snapshot, in the storage frame (as :class:`Pile`'s).

    ``pairs`` (K, 2) touching grains (i < j) and ``force`` (K, 2) the force on grain i
    from grain j; ``floor`` (F,) the grains on the floor and ``floor_force`` (F, 2) the
    floor's force on each. Overlaps follow from the snapshot's positions; the tangential
    springs are not kept (a snapshot is for looking at, not for resuming).
    """

    pairs: np.ndarray
    force: np.ndarray
    floor: np.ndarray
    floor_force: np.ndarray

    def __len__(self) -> int:
        return len(self.pairs)


class Snapshots:
    """Positions recorded during growth: ``n[k]`` grains at snapshot k, and, where the
    growth kept them (the default), the contact and floor forces of each snapshot.

    The grains' radii never change, so a snapshot is only positions (plus its forces);
    grain ``g`` of any snapshot has radius ``pile.radius[g]``. Loading from a recording
    is lazy: the final state's analyses never touch the snapshots.
    """

    def __init__(
        self,
        n: np.ndarray,
        loader: Callable[[int], np.ndarray],
        contacts_loader: Callable[[int], SnapshotContacts] | None = None,
    ):
        self.n = np.asarray(n, dtype=np.int64)
        self._loader = loader
        self._contacts_loader = contacts_loader

    def __len__(self) -> int:
        return len(self.n)

    def _index(self, k: int) -> int:
        if not -len(self) <= k < len(self):
            raise IndexError(f"snapshot {k} out of range: the pile has {len(self)} snapshots")
        return k % len(self)

    def positions(self, k: int) -> np.ndarray:
        """(n[k], 2) positions of snapshot k."""
        return self._loader(self._index(k))

    @property
    def has_contacts(self) -> bool:
        """True when every snapshot's forces are known (see :meth:`contacts`)."""
        return self._contacts_loader is not None and len(self) > 0

    def contacts(self, k: int) -> SnapshotContacts | None:
        """The forces of snapshot k; None for a recording that kept positions only."""
        k = self._index(k)
        return self._contacts_loader(k) if self._contacts_loader is not None else None

    def __iter__(self):
        for k in range(len(self)):
            yield int(self.n[k]), self.positions(k)

    def __repr__(self) -> str:
        if not len(self):
            return "Snapshots(0 frames)"
        forces = ", with forces" if self.has_contacts else ""
        return f"Snapshots({len(self)} frames, {self.n[0]} to {self.n[-1]} grains{forces})"

    @classmethod
    def in_memory(
        cls, frames: list[np.ndarray], contacts: list[SnapshotContacts] | None = None
    ) -> Snapshots:
        frames = [np.asarray(f, dtype=float) for f in frames]
        if contacts is not None and len(contacts) != len(frames):
            raise ValueError(f"{len(contacts)} snapshot contacts for {len(frames)} frames")
        loader = (lambda k: contacts[k]) if contacts is not None else None
        return cls(np.array([len(f) for f in frames], dtype=np.int64), lambda k: frames[k], loader)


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
    "seat_iterations",
)
#: log fields a recording may lack (written by an older taichipile): read as these values
LOG_DEFAULTS = {"seat_iterations": 0}


def unknown_log(n: int, reason: str) -> dict[str, np.ndarray]:
    """A per-grain log for ``n`` grains that taichipile did not relax (from another code):
    no iterations, NaN diagnostics, not converged here, ``stop_reason`` = ``reason``."""
    ints = ("iterations", "slips", "contacts_made", "contacts_broken", "seat_iterations")
    log = {k: np.zeros(n, np.int64) if k in ints else np.full(n, np.nan) for k in LOG_FIELDS}
    log["converged"] = np.zeros(n, bool)
    log["stop_reason"] = np.full(n, reason)
    return log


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

    def __repr__(self) -> str:
        m, g = self.params.model, self.params.growth
        state = "complete" if self.complete else f"{self.n} of {g.n} grains"
        where = f", from {self.source.name}" if self.source is not None else ""
        return (
            f"Pile(n={self.n}, mu={m.mu:g}, floor={m.floor!r}, seed={g.seed}, {state}, "
            f"{len(self.contacts)} contacts, {len(self.floor)} on the floor, "
            f"{len(self.snapshots)} snapshots{where})"
        )

    def _repr_html_(self) -> str:
        import html

        m, g, r = self.params.model, self.params.growth, self.params.relax
        rows = [
            ("grains", f"{self.n} of {g.n}" + (" (complete)" if self.complete else "")),
            ("mu, mu_floor", f"{m.mu:g}, {m.mu_f:g}"),
            ("floor", m.floor),
            ("seed", str(g.seed)),
            ("solver, tol", f"{r.solver}, {r.tol:g}"),
            ("contacts", f"{len(self.contacts)} (+{len(self.floor)} on the floor)"),
            ("snapshots", repr(self.snapshots)),
            ("recording", str(self.source) if self.source is not None else "not saved"),
        ]
        body = "".join(
            f"<tr><th style='text-align:left'>{html.escape(k)}</th>"
            f"<td style='text-align:left'>{html.escape(v)}</td></tr>"
            for k, v in rows
        )
        return f"<table><caption>taichipile Pile</caption>{body}</table>"

    @classmethod
    def from_arrays(
        cls,
        x: np.ndarray,
        radius: np.ndarray,
        mass: np.ndarray | None = None,
        *,
        contacts: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
        floor: tuple[np.ndarray, np.ndarray] | None = None,
        params: Params | None = None,
        theta: np.ndarray | None = None,
    ) -> Pile:
        """A pile from another code's arrays, for every analysis of taichipile.

        ``x`` (N, 2) centres in the storage frame (y up from the floor at y = 0);
        ``radius`` (N,); ``mass`` (N,) (default: the model's small mass times (r / r_small)^2);
        ``contacts`` = (i, j, force): force (K, 2) on grain i from grain j (pairs are
        reordered so that i < j, with the force's sign flipped where swapped);
        ``floor`` = (i, force): the floor's force (F, 2) on grain i. Overlaps are computed
        from the positions; tangential springs are unknown (zero). ``params`` default to
        ``Params`` with n = N.

        >>> import numpy as np
        >>> p = Pile.from_arrays(np.array([[0.0, 1.0], [0.0, 3.0]]), np.array([1.0, 1.0]),
        ...                      contacts=([1], [0], [[0.002, -0.001]]))
        >>> p.contacts.i, p.contacts.force
        (array([0]), array([[-0.002,  0.001]]))
        """
        x = np.asarray(x, dtype=float).reshape(-1, 2)
        radius = np.asarray(radius, dtype=float).reshape(-1)
        n = len(x)
        if len(radius) != n:
            raise ValueError(f"radius has {len(radius)} values for {n} grains")
        if params is None:
            params = Params.from_kwargs(n=max(n, 1))
        model = params.model
        if mass is None:
            mass = model.mass_small * (radius / model.radius_small) ** 2
        mass = np.asarray(mass, dtype=float).reshape(-1)
        if len(mass) != n:
            raise ValueError(f"mass has {len(mass)} values for {n} grains")
        cc = Contacts.empty()
        if contacts is not None:
            i, j, f = (np.asarray(a) for a in contacts)
            i, j = i.astype(np.int64).reshape(-1), j.astype(np.int64).reshape(-1)
            f = np.asarray(f, dtype=float).reshape(-1, 2)
            swap = i > j
            i, j = np.where(swap, j, i), np.where(swap, i, j)
            f = np.where(swap[:, None], -f, f)
            overlap = radius[i] + radius[j] - np.hypot(*(x[j] - x[i]).T)
            cc = Contacts(i, j, overlap, np.zeros(len(i)), f)
        fc = FloorContacts.empty()
        if floor is not None:
            fi = np.asarray(floor[0]).astype(np.int64).reshape(-1)
            ff = np.asarray(floor[1], dtype=float).reshape(-1, 2)
            fc = FloorContacts(fi, radius[fi] - x[fi, 1], np.zeros(len(fi)), ff)
        return cls(
            params=params,
            x=x,
            theta=np.zeros(n) if theta is None else np.asarray(theta, float).reshape(-1),
            radius=radius,
            mass=mass,
            contacts=cc,
            floor=fc,
            fixed=np.zeros(n, bool),
            log=unknown_log(n, "imported"),
        )

    def at_snapshot(self, k: int) -> Pile:
        """The pile as it stood at growth snapshot ``k``: its ``n[k]`` grains, and the
        contact and floor forces where the recording kept them (positions only
        otherwise: no contact and no floor force). Overlaps come from the positions,
        tangential springs are zero, the per-grain log is the first ``n[k]`` rows."""
        n = int(self.snapshots.n[k])
        x = self.snapshots.positions(k)
        sc = self.snapshots.contacts(k)
        forces = {}
        if sc is not None:
            forces = {
                "contacts": (sc.pairs[:, 0], sc.pairs[:, 1], sc.force),
                "floor": (sc.floor, sc.floor_force),
            }
        pile = Pile.from_arrays(x, self.radius[:n], self.mass[:n], params=self.params, **forces)
        pile.log = {name: np.asarray(v)[:n] for name, v in self.log.items()}
        pile.fixed = self.fixed[:n].copy()
        pile.versions = self.versions
        return pile

    def plot(self, scene: str = "pile", fig: Any = None, **options: Any) -> Any:
        """Draw a render scene of this pile and return the figure (shown inline in a
        notebook). ``fig``: a matplotlib Figure or SubFigure to draw on (e.g. one of
        ``fig.subfigures(1, 2)`` to put two scenes side by side); default a new Figure
        sized to the pile. Scenes and their options: ``taichipile.render.SCENES``."""
        from .render import draw_scene, style
        from .render.scenes import fitted_size

        style.display_in_notebooks()  # so that the returned figure shows in a fresh kernel
        if fig is None:
            fig = style.figure(*fitted_size(scene, [self]))
        return draw_scene(scene, [self], fig, **options)

    def save(self, path: str | Path, overwrite: bool = False, author: str | None = None) -> Path:
        """Write the pile as an HDF5 recording (see taichipile.recording, docs/recording.md).

        An existing file is refused (FileExistsError) unless ``overwrite=True``, so that
        no recording is replaced by mistake. ``author``: the person the recording names in
        ``h5md/author`` (default: the environment's ``TAICHIPILE_AUTHOR``, else "unknown").
        """
        from .recording import save_pile

        return save_pile(self, path, overwrite=overwrite, author=author)


def load(path: str | Path) -> Pile:
    """Read a pile from an HDF5 recording."""
    from .recording import load_pile

    return load_pile(path)
