"""Streaming aggregation of a campaign into an HDF5 summary, pile by pile.

:func:`aggregate` reads one recording at a time, measures it (``pile_measures`` or any
function with the same contract, see :mod:`.measures`) and folds the result into the
running mean and variance of its parameter point (:class:`.Accumulator`). Memory holds
one pile and one point's accumulator, whatever the number of piles. The summary
records which recordings it includes, so a rerun after more piles finish only reads
the new ones. A recording that cannot be read or measured is reported and skipped
(tried again next time), never averaged in; one not finished yet is counted as pending.

Summary layout (``DIR/summary.h5``, replaced atomically at the end of each run)::

    /                       attrs: schema, measures (the measure function's id),
                            campaign (json), updated (unix time)
    /points/<point>/        one parameter point (every seed of it)
        attrs: overrides (json: the campaign's flat values, seed excluded),
               params (json: the full Params with seed 0), keys (json: measure names)
        grid/<name>         coordinates ("grid/<name>" keys of the measures), stored once
        acc/<name>/count    per-element number of piles (NaN elements are not counted)
        acc/<name>/mean     running mean
        acc/<name>/m2       sum of squared deviations (var = m2 / (count - 1))
        piles/name          the recordings included (task names), in the order added
        piles/seed          their seeds
        piles/<scalar>      each scalar measure per pile (tan_phi, x_max, ...)
        piles/<array>       each pile's array of measures.PER_PILE_ARRAYS (piles x states:
                            the growth tables); absent in summaries made before them
    /skipped                attrs: json {task: reason} of the last run

Figures read it with :class:`Summary`: ``Summary(path).select(mu=1.0)`` lists points,
and each point gives ``mean``, ``sem``, ``var``, ``count``, ``grid``, ``per_pile`` and
``growth_tables`` (each pile's W(L) over growth, None in a summary that does not keep it).
The mean stress is stored (not Psi): Psi, P, R and Y are computed from the mean stress
tensor, as the paper does (stress first, then the principal axes).
"""

from __future__ import annotations

import fcntl
import json
import os
import secrets
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from .. import _io
from ..params import Params
from ..recording import load_pile
from .accumulate import Accumulator
from .campaign import point_name
from .index import Index, recording_state
from .measures import MEASURES_ID, PER_PILE_ARRAYS, MeasureError, pile_measures

SCHEMA = "taichipile-summary/1"
MeasureFn = Callable[[Any], dict[str, Any]]
# what reading a damaged summary can raise (h5py, json, missing groups, wrong types)
_READ_ERRORS = (OSError, KeyError, ValueError, TypeError, AttributeError, RecursionError)


class SummaryError(ValueError):
    """A summary file that is not a readable taichipile summary."""


def _malformed(path: Path, e: BaseException, hint: str = "") -> SummaryError:
    return SummaryError(f"{path}: malformed summary ({' '.join(str(e).split())}){hint}")


def _attr_is(h5: h5py.File, name: str, value: str) -> bool:
    found = h5.attrs.get(name)
    return isinstance(found, str) and found == value


def _json(text: Any, kind: type) -> Any:
    value = json.loads(text)
    if not isinstance(value, kind):
        raise ValueError(f"{kind.__name__} expected in JSON, found {type(value).__name__}")
    return value


@dataclass
class AggregateReport:
    summary: Path
    added: list[str] = field(default_factory=list)
    already: int = 0
    skipped: dict[str, str] = field(default_factory=dict)  # unreadable or unmeasurable
    pending: list[str] = field(default_factory=list)  # not finished (missing or partial)
    rebuilt: bool = False
    measures: str = MEASURES_ID

    @property
    def included(self) -> int:
        return self.already + len(self.added)


def _split(measured: dict[str, Any]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    values, grid = {}, {}
    for k, v in measured.items():
        if k.startswith("grid/"):
            grid[k[5:]] = np.asarray(v, dtype=np.float64)
        else:
            values[k] = np.asarray(v, dtype=np.float64)
    return values, grid


class _Point:
    """One point's state during an aggregation (loaded from the old summary if any)."""

    def __init__(self, name: str, old: h5py.Group | None, cov: tuple[str, ...] = ()):
        self.name = name
        self.cov = cov
        self.acc = Accumulator()
        self.grid: dict[str, np.ndarray] = {}
        self.keys: list[str] | None = None
        self.params: str | None = None  # JSON of the point's Params (seed 0), from its piles
        self.piles: dict[str, list] = {"name": [], "seed": []}
        if old is not None:
            self.params = str(old.attrs["params"])
            self.acc = Accumulator.load(old["acc"])
            self.grid = {k: v[()] for k, v in old["grid"].items()}
            self.keys = _json(old.attrs["keys"], list)
            for k, v in old["piles"].items():
                data = v[()]
                self.piles[k] = [x.decode() if isinstance(x, bytes) else x for x in data.tolist()]

    @property
    def included(self) -> set[str]:
        return set(self.piles["name"])

    def check_params(self, params: Params) -> str:
        """The pile's parameters (seed 0) must be the point's: its JSON, or raise."""
        text = params.replace(seed=0).identity_json()
        if self.params is not None and text != Params.from_json(self.params).identity_json():
            raise MeasureError(
                "the recording's parameters differ from those of the other piles of its "
                "point (a file from another campaign or another version?)"
            )
        return text

    def add(self, name: str, seed: int, measured: dict[str, Any], params: str) -> None:
        """Fold one pile in, or raise (nothing changed) when it does not fit."""
        keys = sorted(measured)
        if self.keys is not None and keys != self.keys:
            raise MeasureError(
                f"measures {keys} differ from the point's {self.keys}: same keys for every pile"
            )
        values, grid = _split(measured)
        for k, v in grid.items():
            if k in self.grid and not np.array_equal(v, self.grid[k]):
                raise MeasureError(f"grid/{k} differs from the other piles of this point")
        self.acc.add_many(values, cov=self.cov)  # checks everything before adding anything
        self.keys = keys
        self.params = params
        self.grid.update(grid)
        self.piles["name"].append(name)
        self.piles["seed"].append(int(seed))
        for k, v in values.items():
            if v.ndim == 0:
                self.piles.setdefault(k, []).append(float(v))
            elif k in PER_PILE_ARRAYS:
                self.piles.setdefault(k, []).append(v.tolist())

    def write(self, g: h5py.Group, overrides: dict[str, Any]) -> None:
        g.attrs["overrides"] = json.dumps(overrides, sort_keys=True)
        g.attrs["params"] = self.params
        g.attrs["keys"] = json.dumps(self.keys or [])
        gg = g.create_group("grid")
        for k, v in self.grid.items():
            gg.create_dataset(k, data=v)
        self.acc.save(g.create_group("acc"))
        pg = g.create_group("piles")
        pg.create_dataset("name", data=np.array(self.piles["name"], dtype=h5py.string_dtype()))
        pg.create_dataset("seed", data=np.array(self.piles["seed"], dtype=np.int64))
        for k, v in self.piles.items():
            # a per-pile value the old piles of an extended summary lack is left out whole
            # (a --rebuild measures them all), never stored for some piles only
            if k not in ("name", "seed") and len(v) == len(self.piles["name"]):
                pg.create_dataset(k, data=np.array(v, dtype=np.float64))


def _measure_id(fn: MeasureFn) -> str:
    return f"{getattr(fn, '__module__', '?')}:{getattr(fn, '__qualname__', repr(fn))}"


def aggregate(
    root: str | Path,
    *,
    summary: str | Path | None = None,
    measures: MeasureFn | None = None,
    measures_id: str | None = None,
    rebuild: bool = False,
    on_pile: Callable[[str, str], None] | None = None,
) -> AggregateReport:
    """Fold every finished, not yet included pile of campaign ``root`` into the summary.

    ``measures``: the per-pile function (default :func:`.measures.pile_measures`);
    ``measures_id`` names it in the summary (a summary made with another id is
    rebuilt); ``rebuild``: start from scratch; ``on_pile(name, outcome)`` is called
    for every pile ('added', 'included', 'pending' or 'skipped').
    """
    root = Path(root)
    out = Path(summary) if summary is not None else root / "summary.h5"
    _io.check_output(out, label=f"summary {out}")  # a planted link, a FIFO: before any work
    with _SummaryLock(out):  # one aggregation of a summary at a time (the others wait)
        return _aggregate(root, out, measures, measures_id, rebuild, on_pile)


class _SummaryLock:
    """A blocking flock on ``<summary>.lock``: concurrent aggregations of one summary run
    one after the other (each then reads the summary the previous one wrote)."""

    def __init__(self, summary: Path):
        self.path = summary.with_name(summary.name + ".lock")
        self._fd: int | None = None

    def __enter__(self) -> _SummaryLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            fd = _io.open_plain(self.path, os.O_RDWR | os.O_CREAT)
        except OSError as e:
            raise SummaryError(f"{self.path}: cannot be locked ({_io.open_failure(e)})") from None
        except _io.UnsafeOutputError as e:
            raise SummaryError(f"cannot be locked: {e}") from None
        fcntl.flock(fd, fcntl.LOCK_EX)
        self._fd = fd
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._fd is not None:
            os.close(self._fd)  # the file stays: removing it would race the next waiter
            self._fd = None


def _aggregate(
    root: Path,
    out: Path,
    measures: MeasureFn | None,
    measures_id: str | None,
    rebuild: bool,
    on_pile: Callable[[str, str], None] | None,
) -> AggregateReport:
    index = Index.load(root)
    fn = measures or pile_measures
    mid = measures_id or (MEASURES_ID if measures is None else _measure_id(fn))
    rep = AggregateReport(out, measures=mid)

    old = None
    if out.exists() and not rebuild:
        try:
            old = h5py.File(out, "r")
            if not (_attr_is(old, "schema", SCHEMA) and _attr_is(old, "measures", mid)):
                old.close()
                old = None
                rep.rebuilt = True
        except OSError:
            old = None
            rep.rebuilt = True
    cov = tuple(getattr(fn, "covariant", ()))
    old_points = _old_points(old, out, cov) if old is not None else {}
    by_point: dict[str, list[str]] = {}
    for name, t in index.tasks.items():
        by_point.setdefault(t.point, []).append(name)

    # built in memory, then written with one atomic rename (_io): a full disk is one
    # OSError of a plain write, never a half-closed HDF5 file
    try:
        memory = f"taichipile-summary-{secrets.token_hex(8)}.h5"  # a name only
        with h5py.File(memory, "w", driver="core", backing_store=False) as new:
            new.attrs["schema"] = SCHEMA
            new.attrs["measures"] = mid
            new.attrs["campaign"] = json.dumps(index.campaign, sort_keys=True)
            new.attrs["updated"] = time.time()
            pts = new.create_group("points")
            for point in sorted(by_point):
                names = sorted(by_point[point])
                pt = old_points.get(point) or _Point(point, None, cov)
                done = pt.included
                for name in names:
                    t = index.tasks[name]
                    if name in done:
                        rep.already += 1
                        outcome = "included"
                    else:
                        outcome = _one(index.recording_path(name), name, t.seed, pt, fn, rep)
                    if on_pile is not None:
                        on_pile(name, outcome)
                if pt.piles["name"]:
                    t0 = index.tasks[names[0]]
                    over = {k: v for k, v in t0.overrides.items() if k != "seed"}
                    pt.write(pts.create_group(point), over)
            if old is not None:  # points no longer in the index: keep what they had
                for point in old["points"]:
                    if point not in pts:
                        old.copy(old["points"][point], pts, name=point)
            new.attrs["skipped"] = json.dumps(rep.skipped, sort_keys=True)
            new.flush()
            image = new.id.get_file_image()
    finally:
        if old is not None:
            old.close()
    _io.write_atomically(out, image, label=f"summary {out}")
    return rep


def _old_points(old: h5py.File, out: Path, cov: tuple[str, ...]) -> dict[str, _Point]:
    """Every point of the summary being extended, read before anything is added: one of
    ours that is damaged is refused (closed), never half-merged."""
    try:
        return {name: _Point(name, g, cov) for name, g in old["points"].items()}
    except _READ_ERRORS as e:
        old.close()
        raise _malformed(
            out, e, "; build it again from the recordings with rebuild=True (--rebuild)"
        ) from e


def _one(path: Path, name: str, seed: int, pt: _Point, fn: MeasureFn, rep) -> str:
    state, _ = recording_state(path)
    if state in ("missing", "partial"):
        rep.pending.append(name)
        return "pending"
    try:
        pile = load_pile(path)  # RecordingError for a truncated or foreign file
        if not pile.complete:
            rep.pending.append(name)
            return "pending"
        if point_name(pile.params).rsplit("-", 1)[-1] != pt.name.rsplit("-", 1)[-1]:
            raise MeasureError(
                f"the recording's parameters are not those its name {name!r} stands for"
            )
        if pile.params.growth.seed != seed:  # another task's recording: never count it twice
            raise MeasureError(
                f"the recording was grown with seed {pile.params.growth.seed}, "
                f"task {name!r} stands for seed {seed}"
            )
        text = pt.check_params(pile.params)
        pt.add(name, seed, fn(pile), text)
    except Exception as e:  # reported and skipped, never averaged in
        rep.skipped[name] = f"{path.name}: {type(e).__name__}: {e}"
        return "skipped"
    rep.added.append(name)
    return "added"


# --------------------------------------------------------------------------- reading
class PointSummary:
    """One parameter point of a summary; arrays are read from the file when asked."""

    def __init__(self, path: Path, name: str, attrs: dict[str, Any], n_piles: int):
        self.path, self.name, self.n_piles = path, name, n_piles
        self.overrides: dict[str, Any] = _json(attrs["overrides"], dict)
        self.params = Params.from_json(attrs["params"])
        self.keys: list[str] = _json(attrs["keys"], list)

    def __repr__(self) -> str:
        return f"PointSummary({self.name!r}, {self.n_piles} piles)"

    def _read(self, where: str) -> np.ndarray:
        with h5py.File(self.path, "r") as h5:
            return h5[f"points/{self.name}/{where}"][()]

    def accumulator(self) -> Accumulator:
        with h5py.File(self.path, "r") as h5:
            return Accumulator.load(h5[f"points/{self.name}/acc"])

    def _acc(self, name: str) -> Accumulator:
        with h5py.File(self.path, "r") as h5:
            g = h5[f"points/{self.name}/acc"]
            if name not in g:
                raise KeyError(f"{name!r}: no such measure at {self.name} (have {self.keys})")
            return Accumulator.load(g, names=[name])

    def mean(self, name: str) -> np.ndarray:
        return self._acc(name).mean(name)

    def var(self, name: str) -> np.ndarray:
        return self._acc(name).var(name)

    def sem(self, name: str) -> np.ndarray:
        return self._acc(name).sem(name)

    def count(self, name: str) -> np.ndarray:
        return self._acc(name).count(name)

    def cov(self, name: str) -> np.ndarray:
        return self._acc(name).cov(name)

    def grid(self, name: str) -> np.ndarray:
        return self._read(f"grid/{name}")

    # ------------------------------------------------------------- for the figures
    def base_pressure(
        self, folded: bool = False, method: str = "footprint"
    ) -> dict[str, np.ndarray]:
        """x (cell centres), p (mean normalised pressure), err (standard error), count;
        ``folded``: the mirror-averaged profile on x >= 0 (the dip's input);
        ``method='cell_sum'``: the cell-sum pressure, ``'small'``: the size-matched
        footprint pressure of the small floor grains (both kept folded only)."""
        kept = {"cell_sum": "base_pressure_cellsum_folded", "small": "base_pressure_small_folded"}
        if method not in ("footprint", *kept):
            raise ValueError(
                f"method={method!r}: allowed values are ('footprint', 'cell_sum', 'small')"
            )
        if method in kept and not folded:
            raise ValueError(f"method={method!r} is kept folded only: pass folded=True")
        name = kept.get(method, "base_pressure_folded" if folded else "base_pressure")
        acc = self._acc(name)
        return {
            "x": self.grid("base_x_folded" if folded else "base_x"),
            "p": acc.mean(name),
            "err": acc.sem(name),
            "count": acc.count(name),
        }

    def roughness(self) -> dict[str, np.ndarray]:
        """W(L) per growth state n: n, L (mean), W (mean), W_err (standard error), count."""
        aw, al = self._acc("roughness_W"), self._acc("roughness_L")
        return {
            "n": self.grid("roughness_n"),
            "L": al.mean("roughness_L"),
            "W": aw.mean("roughness_W"),
            "W_err": aw.sem("roughness_W"),
            "count": aw.count("roughness_W"),
        }

    def stress(self, folded: bool = False) -> dict[str, Any]:
        """The mean stress field and what follows from it, as ``an.stress_field`` gives
        it for all the piles at once: x, y, z = H - y (H the mean apex height), sxx, sxz
        (symmetric part), szz, asym, P, R, psi, Y from the mean tensor, with phi the mean
        angle of repose; ``*_err``: standard errors, propagated linearly through the
        component covariances to P, R, psi and Y (the delta method; the analysis uses
        the jackknife, which agrees to first order); coverage; density (mean triangle
        density); n_piles. ``folded``: the mirror-averaged field on x >= 0."""
        from ..analysis import invariants

        name = "stress_folded" if folded else "stress"
        acc = self._acc(name)
        m = acc.mean(name)
        n = acc.count(name)[..., None, None]
        c = acc.cov(name) / np.maximum(n, 1)  # covariance of the mean
        phi = float(self.mean("phi"))
        sxx, sxz, szx, szz = (m[..., k] for k in range(4))
        sym = 0.5 * (sxz + szx)
        P, R, psi, Y = invariants(sxx, sym, szz, phi)
        a = 0.5 * (szz - sxx)
        with np.errstate(divide="ignore", invalid="ignore"):
            J = {
                "sxx": np.stack([np.ones_like(a), 0 * a, 0 * a, 0 * a], -1),
                "sxz": np.stack([0 * a, 0.5 + 0 * a, 0.5 + 0 * a, 0 * a], -1),
                "szz": np.stack([0 * a, 0 * a, 0 * a, np.ones_like(a)], -1),
                "P": np.stack([0.5 + 0 * a, 0 * a, 0 * a, 0.5 + 0 * a], -1),
                "R": np.stack([-a, sym, sym, a], -1) / (2 * R[..., None]),
                "psi": np.stack([sym, a, a, -sym], -1) / (4 * R[..., None] ** 2),
            }
            dR, dP = J["R"], J["P"]
            J["Y"] = (dR * P[..., None] - R[..., None] * dP) / (P[..., None] ** 2 * np.sin(phi))
            errs = {
                f"{k}_err": np.sqrt(np.einsum("...i,...ij,...j->...", v, c, v))
                for k, v in J.items()
            }
        x = self.grid("stress_x")
        if folded:
            x = x[len(x) // 2 :]
        y = self.grid("stress_y")
        cov_name = "stress_coverage"
        coverage = self.mean(cov_name)
        if folded:
            k = coverage.shape[1] // 2
            coverage = 0.5 * (coverage + coverage[:, ::-1])[:, k:]
        H = float(self.mean("apex_height"))
        return {
            "x": x,
            "y": y,
            "z": H - y,
            "apex_height": H,
            "phi": phi,
            "tan_phi": float(np.tan(phi)),
            "density": float(self.mean("density")),
            "g": self.params.model.g,
            "n_piles": self.n_piles,
            "sxx": sxx,
            "sxz": sym,
            "szz": szz,
            "asym": 0.5 * (sxz - szx),
            "P": P,
            "R": R,
            "psi": psi,
            "Y": Y,
            "coverage": coverage,
            **errs,
        }

    def per_pile(self, name: str) -> np.ndarray:
        """A scalar measure (or 'name', 'seed'), or an array of measures.PER_PILE_ARRAYS
        (piles x its shape), for every included pile, in order; KeyError where the
        summary does not keep it."""
        with h5py.File(self.path, "r") as h5:
            g = h5[f"points/{self.name}/piles"]
            if name not in g:
                raise KeyError(f"{name!r}: not kept per pile at {self.name} (have {list(g)})")
            v = g[name][()]
        if v.dtype.kind in "OS":
            return np.array([x.decode() if isinstance(x, bytes) else x for x in v], dtype=object)
        return v

    def growth_tables(self) -> list[np.ndarray] | None:
        """Each pile's W(L) over growth as ``analysis.roughness.growth_table`` gives it: a
        (states, 3) array of n, L, W per pile, the states too small for a triangle fit
        left out; None where the summary keeps no per-pile tables (made before them)."""
        try:
            L, W = self.per_pile("roughness_L"), self.per_pile("roughness_W")
        except KeyError:
            return None
        n = self.grid("roughness_n")
        out = []
        for Lp, Wp in zip(L, W):
            ok = np.isfinite(Lp) & np.isfinite(Wp)
            out.append(np.column_stack([n[ok], Lp[ok], Wp[ok]]))
        return out


class Summary:
    """A campaign summary file (see the module doc for its layout)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.exists():
            raise SummaryError(f"{self.path}: no such summary file")
        problem = _io.input_problem(self.path)  # a FIFO would block h5py until killed
        if problem is not None:
            raise SummaryError(f"{self.path}: {problem}; a summary is a regular file")
        try:
            self._read()
        except SummaryError:
            raise
        except _READ_ERRORS as e:
            raise _malformed(self.path, e) from e

    def _read(self) -> None:
        with h5py.File(self.path, "r") as h5:
            if h5.attrs.get("schema") != SCHEMA:
                raise SummaryError(f"{self.path}: not a taichipile summary ({SCHEMA})")
            self.measures = str(h5.attrs["measures"])
            self.campaign = _json(h5.attrs["campaign"], dict)
            self.updated = float(h5.attrs["updated"])
            self.skipped: dict[str, str] = _json(h5.attrs.get("skipped", "{}"), dict)
            self.points = [
                PointSummary(self.path, k, dict(g.attrs), len(g["piles/name"]))
                for k, g in h5["points"].items()
            ]

    def select(self, **values: Any) -> list[PointSummary]:
        """Points whose effective parameters match every given value (``mu=1.0, n=200``)."""
        out = []
        for p in self.points:
            flat = p.params.flat()
            if all(k in flat and flat[k] == v for k, v in values.items()):
                out.append(p)
        return out

    def included(self) -> list[str]:
        with h5py.File(self.path, "r") as h5:
            return [
                x.decode() if isinstance(x, bytes) else x
                for g in h5["points"].values()
                for x in g["piles/name"][()]
            ]
