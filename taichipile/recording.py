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
killed at any moment leaves the previous checkpoint readable. Reading never touches
the snapshot positions until they are asked for.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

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
    from . import __version__

    out = {"taichipile": __version__, "numpy": np.__version__, "h5py": h5py.__version__}
    try:
        from importlib.metadata import version

        out["taichi"] = version("taichi")
    except Exception:  # pragma: no cover - taichi missing is not fatal for reading
        pass
    return out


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


def _attr_bool(h5: h5py.File, path: Path, name: str) -> bool:
    value = h5.attrs.get(name)
    if not isinstance(value, bool | np.bool_):
        raise RecordingError(f"{path}: attribute {name!r} is {value!r}, expected a boolean")
    return bool(value)


def _attr_count(h5: h5py.File, path: Path, name: str) -> int:
    value = h5.attrs.get(name)
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer) or value < 0:
        raise RecordingError(f"{path}: attribute {name!r} is {value!r}, expected an integer >= 0")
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
    """Read a recording into a Pile plus the random state stored with it."""
    path = Path(path)
    h5 = _open(path)
    try:
        params = Params.from_json(h5["parameters"].attrs["json"])
        versions = json.loads(h5["parameters"].attrs["versions"])
        g = h5["particles/grains"]
        st = h5["state"]
        c, f = st["contacts"], st["floor"]
        contacts = Contacts(
            c["i"][()], c["j"][()], c["overlap"][()], c["spring"][()], c["force"][()]
        )
        floor = FloorContacts(f["i"][()], f["overlap"][()], f["spring"][()], f["force"][()])
        log = {name: h5["observables/growth"][name][()] for name in LOG_FIELDS}
        if log["stop_reason"].dtype.kind == "S":
            log["stop_reason"] = np.char.decode(log["stop_reason"], "ascii")
        steps = g["position/step"][()]
        rng_json = st.attrs["rng_state"]
        pile = Pile(
            params=params,
            x=st["position"][()],
            theta=st["theta"][()],
            radius=g["radius"][()],
            mass=g["mass"][()],
            contacts=contacts,
            floor=floor,
            fixed=st["fixed"][()].astype(bool),
            log=log,
            snapshots=Snapshots(steps, _snapshot_loader(path, steps)),
            versions=versions,
            source=path,
        )
        complete = bool(h5.attrs["complete"])
    except (KeyError, ValueError, OSError) as e:
        raise RecordingError(f"{path}: truncated or malformed recording ({e})") from e
    finally:
        h5.close()
    return Checkpoint(
        pile=pile, rng_state=json.loads(rng_json) if rng_json else {}, complete=complete
    )


def _snapshot_loader(path: Path, steps: np.ndarray):
    def load(k: int) -> np.ndarray:
        with h5py.File(path, "r") as h5:
            return h5["particles/grains/position/value"][k, : steps[k]]

    return load


def load_pile(path: str | Path) -> Pile:
    """Read a recording (complete, or the last checkpoint of an interrupted run)."""
    return read_checkpoint(path).pile
