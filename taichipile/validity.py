"""Where the linear contact model stops describing grains, and what a growth may allocate.

Owns three checks, each on plain numbers or arrays (no engine, no Taichi):

* :func:`check_weight`: from the parameters alone, a grain's own weight must press it less
  than :data:`MAX_OVERLAP` of its radius into the floor or into a grain below it;
* :func:`check_positions` (every grain, from positions alone) and :func:`check_overlaps`
  (every checkpoint and at the end, from the contacts): no pair overlaps more than
  :data:`MAX_OVERLAP` of the smaller radius and no grain sinks that deep into the floor
  (at 1.0 the smaller centre lies inside the other grain, or the centre at or below the
  floor: the normal is then ill-defined and the linear law describes nothing physical,
  yet the solver still reports convergence);
* :func:`check_memory`: the engine's arrays for n grains against the memory available.

Each raises :class:`ModelValidityError` (a ``ValueError``) naming the parameters to change.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

MAX_OVERLAP = 1.0
"""Largest overlap accepted, as a fraction of the smaller radius of the contact.

The paper's piles stay far below it (measured: 0.26 at N = 300, 0.37 at N = 1000)."""

ENGINE_BYTES_PER_GRAIN = 1100
"""Peak memory of the engine per grain of capacity by the end of its first grain (grain,
pair and output buffers plus their numpy copies; measured: 1.08 kB per grain at N = 1e6,
and 10.5 GB for N = 1e7)."""

_CHANGE = "lower g or the masses, or raise k_n (and k_n_floor)"


class ModelValidityError(ValueError):
    """The parameters or a relaxed state lie outside what the linear contact law models."""


def check_weight(
    radius: float, mass: float, g: float, springs: dict[str, float], label: str
) -> None:
    """Refuse a grain whose own weight alone overlaps it beyond MAX_OVERLAP of its radius
    against any of ``springs`` (name -> normal stiffness: k_n, k_n_floor)."""
    for what, k in springs.items():
        depth = mass * g / k
        if depth >= MAX_OVERLAP * radius:
            raise ModelValidityError(
                f"{what}={k!r} with g={g!r}: a {label} grain's own weight presses it "
                f"{depth / radius:.3g} radii deep (m g / K = {depth:.3g} lambda; the linear "
                f"contact law needs less than {MAX_OVERLAP:g} radius): {_CHANGE}"
            )


def check_positions(y: np.ndarray, radius: np.ndarray) -> None:
    """The per-grain check, from positions alone (no contact read-back): no grain sinks
    into the floor beyond MAX_OVERLAP of its radius (at 1.0, its centre below y = 0)."""
    depth = (np.asarray(radius) - np.asarray(y)) / np.asarray(radius)
    if len(depth):
        k = int(np.argmax(depth))
        if depth[k] > MAX_OVERLAP:
            _refuse(f"grain {k} is pressed {depth[k]:.3g} radii into the floor", len(depth))


def check_state(state: Any) -> None:
    """:func:`check_overlaps` on an engine state (anything with radius, contacts, floor)."""
    c, f = state.contacts, state.floor
    check_overlaps(state.radius, c.i, c.j, c.overlap, f.i, f.overlap)


def check_overlaps(
    radius: np.ndarray,
    pair_i: np.ndarray,
    pair_j: np.ndarray,
    pair_overlap: np.ndarray,
    floor_i: np.ndarray,
    floor_overlap: np.ndarray,
    n_grains: int | None = None,
) -> None:
    """Refuse a state with an overlap beyond MAX_OVERLAP of the smaller radius.

    ``pair_*``: the touching pairs and their overlaps; ``floor_*``: grains touching the
    floor and theirs. Costs one pass over the contacts (no allocation per grain)."""
    n = len(radius) if n_grains is None else n_grains
    r = np.asarray(radius, dtype=float)
    if len(pair_overlap):
        frac = np.asarray(pair_overlap) / np.minimum(r[pair_i], r[pair_j])
        k = int(np.argmax(frac))
        if frac[k] > MAX_OVERLAP:
            _refuse(f"grains {pair_i[k]} and {pair_j[k]} overlap by {frac[k]:.3g} radii", n)
    if len(floor_overlap):
        frac = np.asarray(floor_overlap) / r[floor_i]
        k = int(np.argmax(frac))
        if frac[k] > MAX_OVERLAP:
            _refuse(f"grain {floor_i[k]} is pressed {frac[k]:.3g} radii into the floor", n)


def _refuse(what: str, n: int) -> None:
    raise ModelValidityError(
        f"after grain {n}, {what} (more than {MAX_OVERLAP:g}: the linear "
        f"contact law no longer describes the pile, although the relaxation converged): "
        f"{_CHANGE}, or grow fewer grains (n)"
    )


def engine_bytes(n: int) -> int:
    """Memory the engine takes for n grains by the end of the first one."""
    return ENGINE_BYTES_PER_GRAIN * int(n)


def available_bytes() -> int | None:
    """MemAvailable from /proc/meminfo (Linux), else free pages by sysconf, else None."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


# address space Taichi's CPU runtime reserves when it starts (a 1 GiB memory pool, LLVM):
# measured as the growth of VmSize over ti.init(arch="cpu") with Taichi 1.7
TAICHI_START_BYTES = 1_500_000_000


def _address_space_left() -> int | None:
    """What the process's address-space limit (RLIMIT_AS, ``ulimit -v``) leaves: the soft
    limit minus the VmSize in use now; None when there is no limit (or it is unknown)."""
    import resource

    try:
        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    except (OSError, ValueError):
        return None
    if soft == resource.RLIM_INFINITY:
        return None
    try:
        with open("/proc/self/status") as f:
            used = next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmSize:"))
    except (OSError, ValueError, StopIteration):
        used = 0
    return max(soft - used, 0)


def _taichi_started() -> bool:
    import sys

    if "taichi" not in sys.modules:
        return False
    try:
        return sys.modules["taichi"].lang.impl.get_runtime().prog is not None
    except Exception:
        return False


def check_memory(
    n: int, available: int | None = None, address_space: int | None | bool = True
) -> None:
    """Refuse n grains whose engine arrays would not fit in the memory available now, or
    in what the process's own limit (``ulimit -v``) leaves of its address space: Taichi's
    runtime (when not started yet) plus the arrays. ``address_space``: the bytes the limit
    leaves (default: read from the process; None: no limit)."""
    free = available_bytes() if available is None else available
    need = engine_bytes(n)
    if free is not None and need > free:
        raise ModelValidityError(
            f"n={n!r} needs about {need / 1e9:.1f} GB for the engine's arrays from the "
            f"first grain on; this machine has {free / 1e9:.1f} GB available: lower n"
        )
    left = _address_space_left() if address_space is True else address_space
    start = 0 if _taichi_started() else TAICHI_START_BYTES
    if left is not None and need + start > left:
        runtime = f"Taichi's runtime about {start / 1e9:.1f} GB and " if start else ""
        raise ModelValidityError(
            f"n={n!r} needs about {(need + start) / 1e9:.1f} GB of address space "
            f"({runtime}the engine's arrays {need / 1e9:.1f} GB); this process's limit "
            f"(ulimit -v) leaves {left / 1e9:.1f} GB: raise the limit or lower n"
        )


# backends Taichi offers that the growth is not known to be right on: a pile grown there
# would not be the pile the CPU grows (issue 26: on Vulkan a pile of 30 grains stops with
# "neighbour-list rebuild lost -33 touching contacts"; the CPU and CUDA agree)
UNTESTED_ARCHS = {
    "vulkan": "its neighbour list loses touching contacts from about 30 grains on "
    "(the CPU grows the same pile without a fault)",
}


def check_arch(arch: str) -> None:
    """ValueError for a backend the growth is not known to be right on (see UNTESTED_ARCHS)."""
    if arch in UNTESTED_ARCHS:
        raise ValueError(
            f"arch={arch!r} is not supported for growth: {UNTESTED_ARCHS[arch]}; "
            "use 'cpu' or 'cuda'"
        )
