"""Reading recordings of schema 1, the layout before H5MD's elements: contacts under
/state, the per-grain log as plain (N,) datasets, snapshots marked only by NaN padding,
no species. The checks are those of schema 2 wherever the two layouts agree."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..pile import Contacts, FloorContacts
from .reader import Reader, read_rows
from .schema import RecordingError


class Schema1Reader(Reader):
    """Reads a recording of schema 1: contacts under /state, the per-grain log as plain
    datasets, snapshots padded with NaN (no id, no species)."""

    def contacts(self, n: int) -> Contacts:
        c = "state/contacts"
        k = self.length(f"{c}/i")
        i, j = self.indices(f"{c}/i", k, n), self.indices(f"{c}/j", k, n)
        if not (i < j).all():
            self.fail(f"/{c} lists a pair with i >= j (each pair is stored once, i < j)")
        return Contacts(i, j, *self.contact_numbers(c, k))

    def floor(self, n: int) -> FloorContacts:
        f = "state/floor"
        k = self.length(f"{f}/i")
        return FloorContacts(self.indices(f"{f}/i", k, n), *self.contact_numbers(f, k))

    def log_value(self, name: str, n: int, kinds: str) -> np.ndarray:
        return self.dataset(f"observables/growth/{name}", (n,), kinds)

    def species(self, n: int) -> None:
        pass  # schema 1 has none

    def steps(self, n: int) -> np.ndarray:
        return self.position_steps(n)  # schema 1 has no id element

    def snapshot_loader(self, steps: np.ndarray) -> Callable[[int], np.ndarray]:
        return nan_padded_snapshot_loader(self.path, steps)


def nan_padded_snapshot_loader(path: Path, steps: np.ndarray) -> Callable[[int], np.ndarray]:
    """Snapshot k of a schema-1 recording: the grains present are finite, the rest NaN."""

    def load(k: int) -> np.ndarray:
        (frame,) = read_rows(path, k, "particles/grains/position/value")
        present, padding = frame[: steps[k]], frame[steps[k] :]
        if not np.isfinite(present).all() or not np.isnan(padding).all():
            raise RecordingError(
                f"{path}: snapshot {k} is not a recorded one (its {steps[k]} grains must be "
                "finite and the rows after them NaN)"
            )
        return present

    return load
