"""Reading a recording back into a Pile, for both layouts: schema 2 (H5MD 1.1, see
docs/recording.md) and schema 1 (the layout before it). Reading checks every piece
against the file's own counts before using it (a RecordingError otherwise) and never
touches the snapshot positions until they are asked for (each is checked then)."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

import h5py
import numpy as np

from .._io import input_problem
from ..params import LEGACY, Params
from ..pile import (
    LOG_DEFAULTS,
    LOG_FIELDS,
    Contacts,
    FloorContacts,
    Pile,
    SnapshotContacts,
    Snapshots,
)
from .schema import (
    ABSENT,
    LARGE,
    SCHEMA,
    SCHEMA_1,
    SCHEMA_VERSION,
    SNAPSHOT_CONTACTS,
    SNAPSHOT_FLOOR,
    Checkpoint,
    RecordingError,
)


def _text(value: Any) -> Any:
    """A string attribute as str, whether stored fixed-length (bytes) or variable-length."""
    if isinstance(value, bytes | np.bytes_):
        return value.decode("utf-8", "replace")
    return value


def schema_version(h5: h5py.File, path: Path) -> int:
    """The recording's schema version (1 or 2); RecordingError for a foreign file or one
    newer than this taichipile reads."""
    schema = _text(h5.attrs.get("taichipile_schema"))
    if isinstance(schema, str) and schema == SCHEMA_1:
        return 1
    if not isinstance(schema, str) or schema != SCHEMA:
        raise RecordingError(f"{path}: not a taichipile recording (no '{SCHEMA}' schema tag)")
    version = h5.attrs.get("taichipile_schema_version")
    if isinstance(version, bool | np.bool_) or not isinstance(version, int | np.integer):
        raise RecordingError(
            f"{path}: attribute 'taichipile_schema_version' is {_shown(version)}, "
            "expected an integer"
        )
    if not 2 <= version <= SCHEMA_VERSION:
        raise RecordingError(
            f"{path}: schema version {int(version)} is not one this taichipile reads "
            f"(1 to {SCHEMA_VERSION}): a newer taichipile wrote it"
        )
    return int(version)


def _open(path: Path) -> tuple[h5py.File, int]:
    problem = input_problem(path)  # a FIFO would block the open until killed
    if problem is not None:
        raise RecordingError(f"{path}: {problem}")
    try:
        h5 = h5py.File(path, "r")
    except OSError as e:
        raise RecordingError(f"{path}: not a readable HDF5 file ({e.__class__.__name__})") from e
    try:
        return h5, schema_version(h5, path)
    except BaseException:
        h5.close()
        raise


def _shown(value: Any) -> str:
    """repr of an attribute's value as a user wrote it (300.0, not np.float64(300.0))."""
    return repr(value.item() if isinstance(value, np.generic) else value)


def _attr_bool(h5: h5py.File, path: Path, name: str) -> bool:
    value = h5.attrs.get(name)
    if not isinstance(value, bool | np.bool_):
        raise RecordingError(f"{path}: attribute {name!r} is {_shown(value)}, expected a boolean")
    return bool(value)


def _attr_count(h5: h5py.File, path: Path, name: str) -> int:
    value = h5.attrs.get(name)
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer) or value < 0:
        raise RecordingError(
            f"{path}: attribute {name!r} is {_shown(value)}, expected an integer >= 0"
        )
    return int(value)


def recording_progress(path: str | Path) -> tuple[bool, int] | None:
    """(complete, grains recorded) from a recording's attributes alone; None when there
    is no file (RecordingError for one that is not a readable recording)."""
    path = Path(path)
    if not path.exists():
        return None
    h5, _ = _open(path)
    try:
        return _attr_bool(h5, path, "complete"), _attr_count(h5, path, "n_done")
    finally:
        h5.close()


def growth_seconds(path: str | Path) -> np.ndarray:
    """The wall-clock seconds of each recorded grain's relaxation (the per-grain log's
    ``seconds``, checked like the rest of the log), without reading the pile: what a
    recording says its growth cost. Summed over a resumed pile it counts the grains kept,
    not the work an interrupted attempt lost after its last checkpoint."""
    from .schema1 import Schema1Reader

    path = Path(path)
    h5, version = _open(path)
    try:
        reader = (Reader if version >= 2 else Schema1Reader)(h5, path)
        return reader.log_value("seconds", _attr_count(h5, path, "n_done"), "biuf").astype(float)
    except RecordingError:
        raise
    except (KeyError, ValueError, TypeError, OSError) as e:
        raise RecordingError(f"{path}: truncated or malformed recording ({e})") from e
    finally:
        h5.close()


def read_checkpoint(path: str | Path) -> Checkpoint:
    """Read a recording into a Pile plus the random state stored with it.

    Every piece is checked before it is used (see :class:`Reader`): a file that is
    not exactly what taichipile writes (schema 2) or wrote (schema 1) is a
    :class:`RecordingError` naming the file and the problem, never a half-read pile.
    """
    from .schema1 import Schema1Reader

    path = Path(path)
    h5, version = _open(path)
    try:
        return (Reader if version >= 2 else Schema1Reader)(h5, path).checkpoint()
    except RecordingError:
        raise
    except (KeyError, ValueError, TypeError, OSError, RecursionError) as e:
        raise RecordingError(f"{path}: truncated or malformed recording ({e})") from e
    finally:
        h5.close()


# dtype kinds allowed for each sort of dataset, and their words in errors
_FLOAT, _INT, _BOOL = "f", "iu", "b"
_TEXT_OR_NUMBER = "SUbiuf"
_KIND_WORDS = {
    _FLOAT: "floats",
    _INT: "integers",
    _BOOL: "booleans",
    "biuf": "numbers",
    _TEXT_OR_NUMBER: "text or numbers",
}
# no deflate stream expands more than about 1032:1, so a compressed dataset declaring
# more than this per stored byte holds fill values, not data
_MAX_RATIO = 1100
_INT_PARAMS = {
    (group, f.name)
    for group in ("model", "growth", "relax")
    for f in dataclasses.fields(getattr(Params(), group))
    if f.type in ("int", int)
}


_PARAM_NAMES = {
    group: {f.name for f in dataclasses.fields(getattr(Params(), group))}
    for group in ("model", "growth", "relax")
}


class Reader:
    """Reads one open recording of schema 2, checking each piece against the file's own counts
    (n_done, the contact and snapshot counts) before reading it, so that a hostile
    file costs no more memory than a real one of its size. Vectorised numpy only."""

    def __init__(self, h5: h5py.File, path: Path):
        self.h5, self.path = h5, path
        self._ids: dict[str, h5py.h5d.DatasetID] = {}

    def fail(self, what: str) -> NoReturn:
        raise RecordingError(f"{self.path}: {what}")

    def checkpoint(self) -> Checkpoint:
        complete = _attr_bool(self.h5, self.path, "complete")
        n = _attr_count(self.h5, self.path, "n_done")
        params = self.params()
        if n > params.growth.n or (complete and n != params.growth.n):
            self.fail(
                f"n_done={n} (complete={complete}) does not fit its parameters' n={params.growth.n}"
            )
        g = "particles/grains"
        radius = self.positive(f"{g}/radius", n)
        mass = self.positive(f"{g}/mass", n)
        self.species(n)
        steps = self.steps(n)
        pile = Pile(
            params=params,
            x=self.finite("state/position", (n, 2)),
            theta=self.finite("state/theta", (n,)),
            radius=radius,
            mass=mass,
            contacts=self.contacts(n),
            floor=self.floor(n),
            fixed=self.dataset("state/fixed", (n,), _BOOL),
            log=self.log(n),
            snapshots=Snapshots(
                steps, self.snapshot_loader(steps), self.snapshot_contacts_loader(steps)
            ),
            versions=self.versions(),
            source=self.path,
        )
        return Checkpoint(pile=pile, rng_state=self.rng_state(), complete=complete)

    # ----------------------------------------------------------------- attributes
    def json_attr(self, where: str, name: str) -> Any:
        text = _text(self.h5[where].attrs.get(name))
        if not isinstance(text, str):
            self.fail(f"/{where} attribute {name!r} is {type(text).__name__}, not JSON text")
        try:
            return json.loads(text)
        except RecursionError:
            self.fail(f"/{where} attribute {name!r} is JSON nested too deeply")
        except ValueError as e:
            self.fail(f"/{where} attribute {name!r} is not valid JSON ({e})")

    def params(self) -> Params:
        data = self.json_attr("parameters", "json")
        if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
            self.fail("its parameters are not a JSON object of parameter groups")
        self.every_parameter_named(data)
        for group, name in _INT_PARAMS:
            value = data.get(group, {}).get(name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
                self.fail(f"parameter {name}={value!r} is stored as a non-integer")
        try:
            return Params.from_json(json.dumps(data))
        except (ValueError, TypeError) as e:
            self.fail(f"its parameters are invalid ({e})")

    def every_parameter_named(self, data: dict[str, Any]) -> None:
        """A recording names every parameter it was grown with (today's defaults are not
        its values): a group or a parameter missing is an error, except the parameters
        added since recordings were made (:data:`taichipile.params.LEGACY`, whose value
        is the one those recordings were grown with)."""
        for group, names in _PARAM_NAMES.items():
            if group not in data:
                self.fail(
                    f"its parameters have no {group!r} group (edited or damaged): the pile "
                    "cannot be reproduced, resumed or aggregated with guessed values"
                )
            missing = sorted(names - set(data[group]) - set(LEGACY.get(group, {})))
            if missing:
                self.fail(f"its {group!r} parameters lack {', '.join(missing)} (edited or damaged)")

    def versions(self) -> dict[str, str]:
        data = self.json_attr("parameters", "versions")
        if not isinstance(data, dict) or not all(isinstance(v, str) for v in data.values()):
            self.fail("/parameters attribute 'versions' is not a JSON object of strings")
        return data

    def rng_state(self) -> dict:
        if not self.h5["state"].attrs.get("rng_state"):
            return {}  # a pile saved outside a growth carries none
        state = self.json_attr("state", "rng_state")
        try:
            np.random.PCG64().state = state  # the generator growth uses
        except (TypeError, ValueError, KeyError, OverflowError):
            self.fail("/state attribute 'rng_state' is not a numpy PCG64 state")
        return state

    # ----------------------------------------------------------------- datasets
    def _id(self, name: str) -> h5py.h5d.DatasetID:
        # h5py's low-level handles: the high-level wrappers cost more than the checks
        if name not in self._ids:
            try:
                self._ids[name] = h5py.h5d.open(self.h5.id, name.encode())
            except (KeyError, ValueError, TypeError):
                self.fail(f"/{name} is missing or not a dataset")
        return self._ids[name]

    def declared(self, name: str, shape: tuple[int, ...], kinds: str) -> h5py.h5d.DatasetID:
        """The dataset, its shape, dtype and stored size checked, nothing read."""
        ds = self._id(name)
        if ds.shape != shape:
            self.fail(f"/{name} has shape {ds.shape}, expected {shape}")
        if ds.dtype.kind not in kinds:
            words = _KIND_WORDS.get(kinds, f"dtype kinds {kinds!r}")
            self.fail(f"/{name} holds {ds.dtype}, expected {words}")
        declared, stored = math.prod(shape) * ds.dtype.itemsize, ds.get_storage_size()
        filtered = ds.get_create_plist().get_nfilters() > 0
        if (stored * _MAX_RATIO + 4096 if filtered else stored) < declared:
            self.fail(f"/{name} declares {declared} bytes but the file stores {stored}")
        return ds

    def dataset(self, name: str, shape: tuple[int, ...], kinds: str) -> np.ndarray:
        ds = self.declared(name, shape, kinds)
        values = np.empty(shape, dtype=ds.dtype)
        if values.size:
            ds.read(h5py.h5s.ALL, h5py.h5s.ALL, values)
        return values

    def length(self, name: str) -> int:
        shape = self._id(name).shape
        if len(shape) != 1:
            self.fail(f"/{name} has shape {shape}, expected one dimension")
        return shape[0]

    def finite(self, name: str, shape: tuple[int, ...]) -> np.ndarray:
        values = self.dataset(name, shape, _FLOAT)
        if not np.isfinite(values).all():
            self.fail(f"/{name} holds NaN or infinite values")
        return values

    def positive(self, name: str, n: int) -> np.ndarray:
        values = self.finite(name, (n,))
        if n and values.min() <= 0:
            self.fail(f"/{name} holds values <= 0 (the smallest is {float(values.min())!r})")
        return values

    def indices(self, name: str, k: int, n: int) -> np.ndarray:
        i = self.dataset(name, (k,), _INT)
        if k and (i.min() < 0 or i.max() >= n):
            self.fail(f"/{name} holds grain indices outside 0..{n - 1}")
        return i.astype(np.int64)

    def pairs(self, name: str, n: int) -> tuple[np.ndarray, np.ndarray]:
        """(i, j) of a pair list stored as (K, 2) grain indices, each pair once, i < j."""
        shape = self._id(name).shape
        if len(shape) != 2 or shape[1] != 2:
            self.fail(f"/{name} has shape {shape}, expected (pairs, 2)")
        ij = self.dataset(name, shape, _INT)
        if shape[0] and (ij.min() < 0 or ij.max() >= n):
            self.fail(f"/{name} holds grain indices outside 0..{n - 1}")
        i, j = ij[:, 0].astype(np.int64), ij[:, 1].astype(np.int64)
        if not (i < j).all():
            self.fail(f"/{name} lists a pair with i >= j (each pair is stored once, i < j)")
        return i, j

    def contact_numbers(self, where: str, k: int) -> tuple[np.ndarray, ...]:
        """overlap (K,), spring (K,) and force (K, 2) of K contacts, all finite."""
        return (
            self.finite(f"{where}/overlap", (k,)),
            self.finite(f"{where}/spring", (k,)),
            self.finite(f"{where}/force", (k, 2)),
        )

    def contacts(self, n: int) -> Contacts:
        i, j = self.pairs("connectivity/contacts", n)
        return Contacts(i, j, *self.contact_numbers("observables/contacts", len(i)))

    def floor(self, n: int) -> FloorContacts:
        name = "connectivity/floor_contacts"
        i = self.indices(name, self.length(name), n)
        return FloorContacts(i, *self.contact_numbers("observables/floor_contacts", len(i)))

    def log_value(self, name: str, n: int, kinds: str) -> np.ndarray:
        where = f"observables/growth/{name}"
        step = self.dataset(f"{where}/step", (n,), _INT)
        if not np.array_equal(step, np.arange(1, n + 1)):
            self.fail(f"/{where}/step is not the grain counts 1..{n} (one row per grain)")
        return self.dataset(f"{where}/value", (n,), kinds)

    def log(self, n: int) -> dict[str, np.ndarray]:
        # diagnostics of each relaxation: NaN is a value a diverged relaxation may log
        kinds = {"converged": _BOOL, "stop_reason": _TEXT_OR_NUMBER}
        log = {
            name: self.log_value(name, n, kinds.get(name, "biuf"))
            if name not in LOG_DEFAULTS or f"observables/growth/{name}" in self.h5
            else np.full(n, LOG_DEFAULTS[name], dtype=np.int64)
            for name in LOG_FIELDS
        }
        if log["stop_reason"].dtype.kind == "S":
            log["stop_reason"] = np.char.decode(log["stop_reason"], "ascii")
        return log

    def species(self, n: int) -> None:
        name = "particles/grains/species"
        values = self.dataset(name, (n,), _INT)
        if n and (values.min() < 0 or values.max() > LARGE):
            self.fail(f"/{name} holds values outside 0..{LARGE} (0 small, 1 large)")

    def position_steps(self, n: int) -> np.ndarray:
        """The snapshots' grain counts, checked, and their positions' declared shape (both
        schemas store them alike)."""
        where = "particles/grains/position"
        s = self.length(f"{where}/step")
        steps = self.dataset(f"{where}/step", (s,), _INT).astype(np.int64)
        if s and (steps.min() < 0 or steps.max() > n):
            self.fail(f"/{where}/step holds grain counts outside 0..{n}")
        self.declared(f"{where}/value", (s, n, 2), _FLOAT)  # read one snapshot at a time
        return steps

    def steps(self, n: int) -> np.ndarray:
        steps = self.position_steps(n)
        s = len(steps)
        self.declared("particles/grains/id/value", (s, n), _INT)
        if not np.array_equal(self.dataset("particles/grains/id/step", (s,), _INT), steps):
            self.fail("/particles/grains/id/step differs from /particles/grains/position/step")
        return steps

    def snapshot_loader(self, steps: np.ndarray) -> Callable[[int], np.ndarray]:
        return _snapshot_loader(self.path, steps)

    def offsets(self, where: str, steps: np.ndarray, rows: str) -> np.ndarray:
        """offset (S + 1,) of a snapshot-forces group: 0, non-decreasing, ending at the
        length of its ``rows`` dataset; its step the snapshots' grain counts."""
        s = len(steps)
        if not np.array_equal(self.dataset(f"{where}/step", (s,), _INT), steps):
            self.fail(f"/{where}/step differs from /particles/grains/position/step")
        offset = self.dataset(f"{where}/offset", (s + 1,), _INT).astype(np.int64)
        total = self._id(f"{where}/{rows}").shape[:1]
        if offset[0] != 0 or (np.diff(offset) < 0).any() or (offset[-1],) != total:
            self.fail(f"/{where}/offset is not 0, non-decreasing, to the length of {rows}")
        return offset

    def snapshot_contacts_loader(
        self, steps: np.ndarray
    ) -> Callable[[int], SnapshotContacts] | None:
        """The loader of each snapshot's forces (shapes checked now, values when read);
        None for a recording that kept positions only."""
        if SNAPSHOT_CONTACTS not in self.h5 and SNAPSHOT_FLOOR not in self.h5:
            return None
        pairs = self.offsets(SNAPSHOT_CONTACTS, steps, "pairs")
        floor = self.offsets(SNAPSHOT_FLOOR, steps, "grain")
        k, f = int(pairs[-1]), int(floor[-1])
        self.declared(f"{SNAPSHOT_CONTACTS}/pairs", (k, 2), _INT)
        self.declared(f"{SNAPSHOT_CONTACTS}/force", (k, 2), _FLOAT)
        self.declared(f"{SNAPSHOT_FLOOR}/grain", (f,), _INT)
        self.declared(f"{SNAPSHOT_FLOOR}/force", (f, 2), _FLOAT)
        return _snapshot_contacts_loader(self.path, steps, pairs, floor)


def read_rows(path: Path, k: int, *names: str) -> list[np.ndarray]:
    try:
        with h5py.File(path, "r") as h5:
            return [h5[name][k] for name in names]
    except (OSError, KeyError, ValueError, IndexError) as e:
        raise RecordingError(f"{path}: snapshot {k} cannot be read ({e})") from e


def _snapshot_loader(path: Path, steps: np.ndarray) -> Callable[[int], np.ndarray]:
    """Snapshot k of a schema-2 recording: its id row names the grains present (0..n-1,
    then ABSENT), and their positions must be finite; the padding is not looked at."""

    def load(k: int) -> np.ndarray:
        g = "particles/grains"
        frame, ids = read_rows(path, k, f"{g}/position/value", f"{g}/id/value")
        n = steps[k]
        present = np.array_equal(ids[:n], np.arange(n)) and (ids[n:] == ABSENT).all()
        if not present or not np.isfinite(frame[:n]).all():
            raise RecordingError(
                f"{path}: snapshot {k} is not a recorded one (its ids must be 0..{n - 1} "
                f"then {ABSENT}, and the positions of those {n} grains finite)"
            )
        return frame[:n]

    return load


def _snapshot_contacts_loader(
    path: Path, steps: np.ndarray, pairs: np.ndarray, floor: np.ndarray
) -> Callable[[int], SnapshotContacts]:
    """The forces of snapshot k: its rows of the concatenated datasets, checked (grain
    indices among that snapshot's grains, pairs i < j, forces finite)."""

    def load(k: int) -> SnapshotContacts:
        n = int(steps[k])
        try:
            with h5py.File(path, "r") as h5:
                c, fl = h5[SNAPSHOT_CONTACTS], h5[SNAPSHOT_FLOOR]
                ij = c["pairs"][pairs[k] : pairs[k + 1]].astype(np.int64)
                force = c["force"][pairs[k] : pairs[k + 1]]
                grain = fl["grain"][floor[k] : floor[k + 1]].astype(np.int64)
                floor_force = fl["force"][floor[k] : floor[k + 1]]
        except (OSError, KeyError, ValueError) as e:
            raise RecordingError(f"{path}: the forces of snapshot {k} cannot be read ({e})") from e
        ok = len(ij) == 0 or (ij.min() >= 0 and ij.max() < n and (ij[:, 0] < ij[:, 1]).all())
        ok = ok and (len(grain) == 0 or (grain.min() >= 0 and grain.max() < n))
        if not ok or not (np.isfinite(force).all() and np.isfinite(floor_force).all()):
            raise RecordingError(
                f"{path}: the forces of snapshot {k} are not recorded ones (grain indices "
                f"must be in 0..{n - 1}, pairs i < j, forces finite)"
            )
        return SnapshotContacts(ij, force, grain, floor_force)

    return load


def read_snapshot_contacts(path: str | Path, k: int) -> SnapshotContacts | None:
    """The contact and floor forces of growth snapshot ``k`` of the recording at
    ``path`` (negative ``k`` counts from the end), as a
    :class:`taichipile.pile.SnapshotContacts`; None when the recording kept positions
    only (recordings from before the forces were kept, or grown with
    ``snapshot_forces=False``). Reads only that snapshot's rows (and the counts that
    check them), not the pile. IndexError for a snapshot it does not have;
    RecordingError for a file that is not a readable recording.

    >>> sc = read_snapshot_contacts("recordings/reference_n300_mu1.h5", 0)  # doctest: +SKIP
    >>> sc.pairs.shape, sc.force.shape  # doctest: +SKIP
    ((72, 2), (72, 2))
    """
    path = Path(path)
    h5, version = _open(path)
    try:
        if version < 2:  # schema 1 kept positions only
            return None
        reader = Reader(h5, path)
        steps = reader.steps(_attr_count(h5, path, "n_done"))
        loader = reader.snapshot_contacts_loader(steps)
    except RecordingError:
        raise
    except (KeyError, ValueError, TypeError, OSError) as e:
        raise RecordingError(f"{path}: truncated or malformed recording ({e})") from e
    finally:
        h5.close()
    if not -len(steps) <= k < len(steps):
        raise IndexError(f"snapshot {k} out of range: {path} has {len(steps)} snapshots")
    return loader(k % len(steps)) if loader is not None else None


def load_pile(path: str | Path) -> Pile:
    """Read a recording (complete, or the last checkpoint of an interrupted run)."""
    return read_checkpoint(path).pile
