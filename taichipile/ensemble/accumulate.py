"""Running means and variances of named arrays, one sample at a time (Welford), with the
parallel merge of two accumulators (Chan et al.), stored in an HDF5 group.

Each name holds arrays of one fixed shape (a scalar is a 0-d array). Statistics are per
element; a NaN element is a *missing* value (a grid cell a pile does not reach): it is
not counted, so each element has its own count. An infinite value is an error.

A name added with ``cov=True`` treats its last axis as the components of a vector (the
four stress components of a plaquette, say) and also keeps their co-moments, so that
``cov(name)`` gives the (..., k, k) covariance between components, for propagating
errors to non-linear functions of the mean (Psi from the mean stress). Such a vector is
missing as a whole when any of its components is NaN; its count has shape ``(...)``.

>>> acc = Accumulator()
>>> for x in ([1.0, 2.0], [3.0, float("nan")]):
...     acc.add("p", x)
>>> acc.mean("p").tolist(), acc.count("p").tolist()
([2.0, 2.0], [2, 1])
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import h5py
import numpy as np


class Accumulator:
    """Per-element count, mean and sum of squared deviations (M2) for named arrays."""

    def __init__(self) -> None:
        self._n: dict[str, np.ndarray] = {}
        self._mean: dict[str, np.ndarray] = {}
        self._m2: dict[str, np.ndarray] = {}
        self._c2: dict[str, np.ndarray] = {}  # co-moments of the names added with cov=True

    # ------------------------------------------------------------------ updating
    def names(self) -> list[str]:
        return list(self._n)

    def __contains__(self, name: str) -> bool:
        return name in self._n

    def shape(self, name: str) -> tuple[int, ...]:
        return self._mean[name].shape

    def has_cov(self, name: str) -> bool:
        return name in self._c2

    def _check(self, name: str, value) -> np.ndarray:
        if not isinstance(name, str) or not name or "/" in name:
            raise ValueError(f"{name!r}: an accumulator name is a non-empty string without '/'")
        x = np.asarray(value, dtype=np.float64)
        if np.isinf(x).any():
            raise ValueError(f"{name}: infinite value(s); use NaN for a missing element")
        if name in self._mean and x.shape != self._mean[name].shape:
            raise ValueError(
                f"{name}: shape {x.shape} differs from the accumulated {self._mean[name].shape}; "
                "every sample must be on the same grid"
            )
        return x

    def add(self, name: str, value, cov: bool = False) -> None:
        """Add one sample of ``name`` (an array of the name's shape, or a scalar).

        ``cov=True`` (on the first sample of a name) also keeps the co-moments between the
        components along the last axis."""
        x = self._check(name, value)
        if name not in self._n:
            if cov and x.ndim == 0:
                raise ValueError(f"{name}: cov=True needs a component axis (the last one)")
            self._n[name] = np.zeros(x.shape[:-1] if cov else x.shape, np.int64)
            self._mean[name] = np.zeros(x.shape)
            self._m2[name] = np.zeros(x.shape)
            if cov:
                self._c2[name] = np.zeros(x.shape + x.shape[-1:])
        vec = name in self._c2
        ok = ~np.isnan(x).any(axis=-1) if vec else ~np.isnan(x)
        n = self._n[name] + ok
        okx = ok[..., None] if vec else ok
        nx = np.maximum(n, 1)[..., None] if vec else np.maximum(n, 1)
        mean = self._mean[name]
        delta = np.where(okx, x - mean, 0.0)
        new_mean = mean + delta / nx
        after = np.where(okx, x - new_mean, 0.0)
        self._m2[name] = self._m2[name] + delta * after
        if vec:
            self._c2[name] = self._c2[name] + delta[..., :, None] * after[..., None, :]
        self._mean[name] = new_mean
        self._n[name] = n

    def add_many(self, values: Mapping[str, object], cov: Iterable[str] = ()) -> None:
        """Add one sample of several names, all or none (checked before any is added);
        the names in ``cov`` keep component covariances (see :meth:`add`)."""
        checked = {k: self._check(k, v) for k, v in values.items()}
        cov = set(cov)
        for k, x in checked.items():
            if k in cov and x.ndim == 0:
                raise ValueError(f"{k}: cov=True needs a component axis (the last one)")
        for k, x in checked.items():
            self.add(k, x, cov=k in cov)

    def merge(self, other: Accumulator) -> Accumulator:
        """Fold ``other`` into this accumulator (Chan's parallel formula); returns self."""
        for name in other.names():
            nb, mb, m2b = other._n[name], other._mean[name], other._m2[name]
            c2b = other._c2.get(name)
            if name not in self._n:
                self._n[name], self._mean[name], self._m2[name] = nb.copy(), mb.copy(), m2b.copy()
                if c2b is not None:
                    self._c2[name] = c2b.copy()
                continue
            self._check(name, mb)
            if (c2b is not None) != (name in self._c2):
                raise ValueError(f"{name}: one accumulator keeps covariances, the other not")
            vec = c2b is not None
            na, ma, m2a = self._n[name], self._mean[name], self._m2[name]
            n = na + nb
            safe = np.maximum(n, 1)
            w = (nb / safe)[..., None] if vec else nb / safe
            f = (na * nb / safe)[..., None] if vec else na * nb / safe
            delta = mb - ma
            self._mean[name] = ma + delta * w
            self._m2[name] = m2a + m2b + delta**2 * f
            if vec:
                outer = delta[..., :, None] * delta[..., None, :]
                self._c2[name] = self._c2[name] + c2b + outer * f[..., None]
            self._n[name] = n
        return self

    # ------------------------------------------------------------------ statistics
    def count(self, name: str) -> np.ndarray:
        """Samples per element (int array; shape (...) without the component axis for a
        name kept with covariances)."""
        return self._n[name].copy()

    def _nb(self, name: str) -> np.ndarray:
        """The count broadcast against the mean."""
        n = self._n[name]
        return n[..., None] if name in self._c2 else n

    def mean(self, name: str) -> np.ndarray:
        """Per-element mean; NaN where no sample."""
        return np.where(self._nb(name) > 0, self._mean[name], np.nan)

    def var(self, name: str, ddof: int = 1) -> np.ndarray:
        """Per-element variance (ddof=1: the unbiased sample variance); NaN where count <= ddof."""
        n = self._nb(name)
        return np.where(n > ddof, self._m2[name] / np.maximum(n - ddof, 1), np.nan)

    def std(self, name: str, ddof: int = 1) -> np.ndarray:
        return np.sqrt(self.var(name, ddof))

    def sem(self, name: str) -> np.ndarray:
        """Standard error of the mean, sqrt(var / count); NaN where count < 2."""
        return np.sqrt(self.var(name, 1) / np.maximum(self._nb(name), 1))

    def cov(self, name: str, ddof: int = 1) -> np.ndarray:
        """(..., k, k) covariance between the components of a name added with cov=True
        (of one sample; divide by the count for the covariance of the mean)."""
        if name not in self._c2:
            raise KeyError(f"{name}: added without cov=True, no covariances kept")
        n = self._n[name][..., None, None]
        return np.where(n > ddof, self._c2[name] / np.maximum(n - ddof, 1), np.nan)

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
            if name in self._c2:
                g.create_dataset("c2", data=self._c2[name])

    @classmethod
    def load(cls, group: h5py.Group, names: list[str] | None = None) -> Accumulator:
        """Read what :meth:`save` wrote (only ``names`` if given)."""
        acc = cls()
        for name in names if names is not None else list(group):
            g = group[name]
            acc._n[name] = np.asarray(g["count"][()], np.int64)
            acc._mean[name] = np.asarray(g["mean"][()], np.float64)
            acc._m2[name] = np.asarray(g["m2"][()], np.float64)
            if "c2" in g:
                acc._c2[name] = np.asarray(g["c2"][()], np.float64)
        return acc
