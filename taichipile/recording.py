"""The HDF5 recording of one pile: layout, atomic checkpoints, reading back into a Pile.

Layout (shaped after H5MD 1.1 where it fits; ``taichipile_schema`` names the version)::

    /                       attrs: taichipile_schema, complete (bool), n_done
    /h5md                   attrs: version = [1, 1]; author/, creator/ (name, version)
    /parameters             attrs: json (Params.to_json()), versions (json)
    /particles/grains/box   attrs: dimension = 2, boundary = ["none", "none"]
    /particles/grains/radius, mass          (N,)   per grain, fixed for the whole growth
    /particles/grains/position/step         (S,)   grains present at each snapshot
    /particles/grains/position/value        (S, N, 2) snapshot positions, NaN past step[k]
    /observables/growth/<field>             (n_done,) per-grain log (taichipile.pile.LOG_FIELDS)
    /state/                                 the latest static state (final when complete):
        position (n, 2), theta (n,), fixed (n,)
        contacts/{i, j, overlap, spring, force (K, 2)}   touching pairs, force on i from j
        floor/{i, overlap, spring, force (F, 2)}         floor contacts, force on the grain
    /state attrs: rng_state (json of the numpy bit generator state after grain n_done)

Every write goes to a temporary file that replaces the recording atomically, so a run
killed at any moment leaves the previous checkpoint readable; a write that fails keeps
the pile in the temporary folder and says where. Reading checks every piece against the
file's own counts before using it (a RecordingError otherwise) and never touches the
snapshot positions until they are asked for (each is checked then).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import h5py
import numpy as np

from .params import Params
from .pile import LOG_FIELDS, Contacts, FloorContacts, Pile, Snapshots

SCHEMA = "taichipile-recording/1"


class RecordingError(ValueError):
    """A file that is missing, truncated or not a taichipile recording."""


class RecordingWriteError(RecordingError):
    """A recording that could not be written where asked; the text says where the pile
    was kept instead."""


@dataclass
class Checkpoint:
    """What a resumed growth needs: the pile so far and the random state after it."""

    pile: Pile
    rng_state: dict
    complete: bool


def _versions() -> dict[str, str]:
    from .engine.backend import arithmetic
    from .provenance import provenance

    return provenance(arithmetic())


def _write(
    h5: h5py.File, pile: Pile, frames: list[np.ndarray], rng_state: dict | None, complete: bool
) -> None:
    h5.attrs["taichipile_schema"] = SCHEMA
    h5.attrs["complete"] = bool(complete)
    h5.attrs["n_done"] = pile.n
    md = h5.create_group("h5md")
    md.attrs["version"] = np.array([1, 1], dtype=np.int32)
    md.create_group("author").attrs["name"] = "taichipile"
    cr = md.create_group("creator")
    cr.attrs["name"] = "taichipile"
    cr.attrs["version"] = _versions()["taichipile"]
    par = h5.create_group("parameters")
    par.attrs["json"] = pile.params.to_json()
    par.attrs["versions"] = json.dumps(pile.versions or _versions(), sort_keys=True)

    grains = h5.create_group("particles/grains")
    box = grains.create_group("box")
    box.attrs["dimension"] = 2
    box.attrs["boundary"] = np.array([b"none", b"none"])
    grains.create_dataset("radius", data=pile.radius)
    grains.create_dataset("mass", data=pile.mass)
    pos = grains.create_group("position")
    steps = np.array([len(f) for f in frames], dtype=np.int64)
    pos.create_dataset("step", data=steps)
    value = np.full((len(frames), pile.n, 2), np.nan)
    for k, f in enumerate(frames):
        value[k, : len(f)] = f
    pos.create_dataset(
        "value",
        data=value,
        chunks=(1, max(pile.n, 1), 2) if frames else None,
        compression="gzip",
        compression_opts=4,
    )

    obs = h5.create_group("observables/growth")
    for name in LOG_FIELDS:
        values = np.asarray(pile.log.get(name, np.zeros(pile.n)))
        if values.dtype.kind == "U":  # HDF5 stores text as bytes
            values = np.char.encode(values, "ascii")
        obs.create_dataset(name, data=values)

    st = h5.create_group("state")
    st.create_dataset("position", data=pile.x)
    st.create_dataset("theta", data=pile.theta)
    st.create_dataset("fixed", data=pile.fixed.astype(bool))
    c = st.create_group("contacts")
    for name in ("i", "j", "overlap", "spring", "force"):
        c.create_dataset(name, data=getattr(pile.contacts, name))
    f = st.create_group("floor")
    for name in ("i", "overlap", "spring", "force"):
        f.create_dataset(name, data=getattr(pile.floor, name))
    st.attrs["rng_state"] = json.dumps(rng_state) if rng_state is not None else ""


def write_recording(
    path: str | Path,
    pile: Pile,
    frames: list[np.ndarray] | None = None,
    rng_state: dict | None = None,
    complete: bool | None = None,
) -> Path:
    """Write (or atomically replace) the recording at ``path``.

    If it cannot be written there (the folder went read-only or away, the disk is full)
    the pile is written to a file in the system's temporary folder instead and
    :class:`RecordingWriteError` says where, so that the grains are never lost.
    """
    path = Path(path)
    if frames is None:
        frames = [pile.snapshots.positions(k) for k in range(len(pile.snapshots))]
    if complete is None:
        complete = pile.complete
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        _write_atomically(path, pile, frames, rng_state, complete)
    except OSError as e:
        kept = _rescue(path, pile, frames, rng_state, complete)
        raise RecordingWriteError(
            f"{path}: the recording could not be written ({_reason(e)}); {kept}"
        ) from e
    return path


def _write_atomically(path: Path, pile: Pile, frames, rng_state, complete) -> None:
    tmp = path.with_name(path.name + ".tmp")
    try:
        with h5py.File(tmp, "w") as h5:
            _write(h5, pile, frames, rng_state, complete)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _reason(e: OSError) -> str:
    return os.strerror(e.errno) if e.errno else str(e)


# recording path -> its rescue file in this process: a run whose checkpoints keep failing
# replaces one rescue file rather than leaving one per attempt
_RESCUED: dict[Path, Path] = {}


def _rescue(path: Path, pile: Pile, frames, rng_state, complete) -> str:
    """Write the pile to the temporary folder; the text says where (or that it failed)."""
    try:
        spare = _RESCUED.get(path.absolute())
        if spare is None or not spare.exists():
            fd, name = tempfile.mkstemp(prefix=f"taichipile-{path.stem}-", suffix=".h5")
            os.close(fd)
            spare = _RESCUED[path.absolute()] = Path(name)
        _write_atomically(spare, pile, frames, rng_state, complete)
    except OSError as e:
        return f"the pile ({pile.n} grains) could not be kept elsewhere either ({_reason(e)})"
    return f"the pile ({pile.n} grains) is kept in {spare}: move it to where it belongs"


def save_pile(pile: Pile, path: str | Path, overwrite: bool = False) -> Path:
    """Write a pile (complete or not) as a recording; an existing file is replaced only
    with ``overwrite=True``, and never while a run holds it."""
    from .outputs import RecordingLock

    path = Path(path)
    with RecordingLock(path, label=f"path={str(path)!r}"):
        if path.exists() and not overwrite:
            raise FileExistsError(
                f"path={str(path)!r} exists: pass overwrite=True to replace it, or another path"
            )
        return write_recording(path, pile)


def _open(path: Path) -> h5py.File:
    if not path.exists():
        raise RecordingError(f"{path}: no such file")
    try:
        h5 = h5py.File(path, "r")
    except OSError as e:
        raise RecordingError(f"{path}: not a readable HDF5 file ({e.__class__.__name__})") from e
    schema = h5.attrs.get("taichipile_schema")
    if not isinstance(schema, str) or schema != SCHEMA:
        h5.close()
        raise RecordingError(f"{path}: not a taichipile recording (no '{SCHEMA}' schema tag)")
    return h5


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
    h5 = _open(path)
    try:
        return _attr_bool(h5, path, "complete"), _attr_count(h5, path, "n_done")
    finally:
        h5.close()


def read_checkpoint(path: str | Path) -> Checkpoint:
    """Read a recording into a Pile plus the random state stored with it.

    Every piece is checked before it is used (see :class:`_Reader`): a file that is
    not exactly what :func:`write_recording` writes is a :class:`RecordingError`
    naming the file and the problem, never a half-read pile.
    """
    path = Path(path)
    h5 = _open(path)
    try:
        return _Reader(h5, path).checkpoint()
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


class _Reader:
    """Reads one open recording, checking each piece against the file's own counts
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
            snapshots=Snapshots(steps, _snapshot_loader(self.path, steps)),
            versions=self.versions(),
            source=self.path,
        )
        return Checkpoint(pile=pile, rng_state=self.rng_state(), complete=complete)

    # ----------------------------------------------------------------- attributes
    def json_attr(self, where: str, name: str) -> Any:
        text = self.h5[where].attrs.get(name)
        if isinstance(text, bytes):
            text = text.decode("utf-8", "replace")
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
        for group, name in _INT_PARAMS:
            value = data.get(group, {}).get(name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
                self.fail(f"parameter {name}={value!r} is stored as a non-integer")
        try:
            return Params.from_json(json.dumps(data))
        except (ValueError, TypeError) as e:
            self.fail(f"its parameters are invalid ({e})")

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

    def contacts(self, n: int) -> Contacts:
        c = "state/contacts"
        k = self.length(f"{c}/i")
        i, j = self.indices(f"{c}/i", k, n), self.indices(f"{c}/j", k, n)
        if not (i < j).all():
            self.fail(f"/{c} lists a pair with i >= j (each pair is stored once, i < j)")
        return Contacts(
            i,
            j,
            self.finite(f"{c}/overlap", (k,)),
            self.finite(f"{c}/spring", (k,)),
            self.finite(f"{c}/force", (k, 2)),
        )

    def floor(self, n: int) -> FloorContacts:
        f = "state/floor"
        k = self.length(f"{f}/i")
        return FloorContacts(
            self.indices(f"{f}/i", k, n),
            self.finite(f"{f}/overlap", (k,)),
            self.finite(f"{f}/spring", (k,)),
            self.finite(f"{f}/force", (k, 2)),
        )

    def log(self, n: int) -> dict[str, np.ndarray]:
        # diagnostics of each relaxation: NaN is a value a diverged relaxation may log
        kinds = {"converged": _BOOL, "stop_reason": _TEXT_OR_NUMBER}
        log = {
            name: self.dataset(f"observables/growth/{name}", (n,), kinds.get(name, "biuf"))
            for name in LOG_FIELDS
        }
        if log["stop_reason"].dtype.kind == "S":
            log["stop_reason"] = np.char.decode(log["stop_reason"], "ascii")
        return log

    def steps(self, n: int) -> np.ndarray:
        where = "particles/grains/position"
        s = self.length(f"{where}/step")
        steps = self.dataset(f"{where}/step", (s,), _INT).astype(np.int64)
        if s and (steps.min() < 0 or steps.max() > n):
            self.fail(f"/{where}/step holds grain counts outside 0..{n}")
        self.declared(f"{where}/value", (s, n, 2), _FLOAT)  # read one snapshot at a time
        return steps


def _snapshot_loader(path: Path, steps: np.ndarray):
    def load(k: int) -> np.ndarray:
        try:
            with h5py.File(path, "r") as h5:
                frame = h5["particles/grains/position/value"][k]
        except (OSError, KeyError, ValueError, IndexError) as e:
            raise RecordingError(f"{path}: snapshot {k} cannot be read ({e})") from e
        # the writer keeps the grains present finite and pads the rest with NaN
        present, padding = frame[: steps[k]], frame[steps[k] :]
        if not np.isfinite(present).all() or not np.isnan(padding).all():
            raise RecordingError(
                f"{path}: snapshot {k} is not a recorded one (its {steps[k]} grains must be "
                "finite and the rows after them NaN)"
            )
        return present

    return load


def load_pile(path: str | Path) -> Pile:
    """Read a recording (complete, or the last checkpoint of an interrupted run)."""
    return read_checkpoint(path).pile
