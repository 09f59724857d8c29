"""Running means and variances of named arrays, one sample at a time (Welford), with the
parallel merge of two accumulators (Chan et al.), stored in an HDF5 group.

Each name holds arrays of one fixed shape (a scalar is a 0-d array). Statistics are per
element; a NaN element is a *missing* value (a grid cell a pile does not reach): it is
not counted, so each element has its own count. An infinite value is an error.

>>> acc = Accumulator()
>>> for x in ([1.0, 2.0], [3.0, float("nan")]):
...     acc.add("p", x)
>>> acc.mean("p").tolist(), acc.count("p").tolist()
([2.0, 2.0], [2, 1])
"""

from __future__ import annotations

from collections.abc import Mapping

import h5py
import numpy as np


class Accumulator:
    """Per-element count, mean and sum of squared deviations (M2) for named arrays."""

    def __init__(self) -> None:
        self._n: dict[str, np.ndarray] = {}
        self._mean: dict[str, np.ndarray] = {}
        self._m2: dict[str, np.ndarray] = {}

    # ------------------------------------------------------------------ updating
    def names(self) -> list[str]:
        return list(self._n)

    def __contains__(self, name: str) -> bool:
        return name in self._n

    def shape(self, name: str) -> tuple[int, ...]:
        return self._n[name].shape

    def _check(self, name: str, value) -> np.ndarray:
        if not isinstance(name, str) or not name or "/" in name:
            raise ValueError(f"{name!r}: an accumulator name is a non-empty string without '/'")
        x = np.asarray(value, dtype=np.float64)
        if np.isinf(x).any():
            raise ValueError(f"{name}: infinite value(s); use NaN for a missing element")
        if name in self._n and x.shape != self._n[name].shape:
            raise ValueError(
                f"{name}: shape {x.shape} differs from the accumulated {self._n[name].shape}; "
                "every sample must be on the same grid"
            )
        return x

    def add(self, name: str, value) -> None:
        """Add one sample of ``name`` (an array of the name's shape, or a scalar)."""
        x = self._check(name, value)
        if name not in self._n:
            self._n[name] = np.zeros(x.shape, np.int64)
            self._mean[name] = np.zeros(x.shape)
            self._m2[name] = np.zeros(x.shape)
        ok = ~np.isnan(x)
        n = self._n[name] + ok
        mean = self._mean[name]
        delta = np.where(ok, x - mean, 0.0)
        new_mean = mean + np.where(ok, delta / np.maximum(n, 1), 0.0)
        self._m2[name] = self._m2[name] + np.where(ok, delta * (x - new_mean), 0.0)
        self._mean[name] = new_mean
        self._n[name] = n

    def add_many(self, values: Mapping[str, object]) -> None:
        """Add one sample of several names, all or none (checked before any is added)."""
        checked = {k: self._check(k, v) for k, v in values.items()}
        for k, x in checked.items():
            self.add(k, x)

    def merge(self, other: Accumulator) -> Accumulator:
        """Fold ``other`` into this accumulator (Chan's parallel formula); returns self."""
        for name in other.names():
            nb, mb, m2b = other._n[name], other._mean[name], other._m2[name]
            if name not in self._n:
                self._n[name], self._mean[name], self._m2[name] = nb.copy(), mb.copy(), m2b.copy()
                continue
            self._check(name, mb)
            na, ma, m2a = self._n[name], self._mean[name], self._m2[name]
            n = na + nb
            safe = np.maximum(n, 1)
            delta = mb - ma
            self._mean[name] = np.where(n > 0, ma + delta * (nb / safe), 0.0)
            self._m2[name] = m2a + m2b + delta**2 * (na * nb / safe)
            self._n[name] = n
        return self

    # ------------------------------------------------------------------ statistics
    def count(self, name: str) -> np.ndarray:
        """Samples per element (int array of the name's shape)."""
        return self._n[name].copy()

    def mean(self, name: str) -> np.ndarray:
        """Per-element mean; NaN where no sample."""
        return np.where(self._n[name] > 0, self._mean[name], np.nan)

    def var(self, name: str, ddof: int = 1) -> np.ndarray:
        """Per-element variance (ddof=1: the unbiased sample variance); NaN where count <= ddof."""
        n = self._n[name]
        return np.where(n > ddof, self._m2[name] / np.maximum(n - ddof, 1), np.nan)

    def std(self, name: str, ddof: int = 1) -> np.ndarray:
        return np.sqrt(self.var(name, ddof))

    def sem(self, name: str) -> np.ndarray:
        """Standard error of the mean, sqrt(var / count); NaN where count < 2."""
        n = self._n[name]
        return np.sqrt(self.var(name, 1) / np.maximum(n, 1))

    # ------------------------------------------------------------------ storage
    def save(self, group: h5py.Group) -> None:
        """Write into ``group`` as ``<name>/count, mean, m2`` (replacing what was there)."""
        for name in self.names():
            if name in group:
                del group[name]
            g = group.create_group(name)
            g.create_dataset("count", data=self._n[name])
            g.create_dataset("mean", data=self._mean[name])
            g.create_dataset("m2", data=self._m2[name])

    @classmethod
    def load(cls, group: h5py.Group, names: list[str] | None = None) -> Accumulator:
        """Read what :meth:`save` wrote (only ``names`` if given)."""
        acc = cls()
        for name in names if names is not None else list(group):
            g = group[name]
            acc._n[name] = np.asarray(g["count"][()], np.int64)
            acc._mean[name] = np.asarray(g["mean"][()], np.float64)
            acc._m2[name] = np.asarray(g["m2"][()], np.float64)
        return acc
