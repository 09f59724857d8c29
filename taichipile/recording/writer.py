"""Writing a recording (schema 2, H5MD 1.1; see docs/recording.md): every write goes to a
temporary file that replaces the recording atomically (:mod:`taichipile._io`), so that a
run killed at any moment leaves the previous checkpoint readable; a write that fails
keeps the pile in the temporary folder and says where, and what the recording still holds.

The HDF5 file is built in memory and written to disk with plain writes: a full disk is
then an ``OSError`` of one ``write``, never an HDF5 file half-closed on a failing disk
(whose handles crash the interpreter at exit)."""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import tempfile
from pathlib import Path

import h5py
import numpy as np

from .. import _io
from ..params import protocol_name
from ..pile import LOG_FIELDS, Pile, SnapshotContacts
from .schema import (
    ABSENT,
    LARGE,
    SCHEMA,
    SCHEMA_VERSION,
    SMALL,
    SNAPSHOT_CONTACTS,
    SNAPSHOT_FLOOR,
    RecordingWriteError,
)

AUTHOR_VARIABLE = "TAICHIPILE_AUTHOR"


AUTHOR_MAX_BYTES = 1024  # a name, not a document (HDF5 keeps attributes small)


def author_name(author: str | None = None) -> str:
    """The person a recording names in ``h5md/author``: ``author`` if given, else the
    environment's ``TAICHIPILE_AUTHOR``, else "unknown"; ValueError (naming where it came
    from) for one that is not UTF-8 text of at most 1024 bytes on one line, so that a run
    is refused before it grows, not at its first write.

    >>> author_name("Ada")
    'Ada'
    >>> author_name("x" * 2000)
    Traceback (most recent call last):
    ...
    ValueError: author='xxxxxxxxxxxxxxxxxxxx'... is 2000 bytes long: at most 1024 are allowed
    """
    where = "author"
    if not author:
        author, where = os.environ.get(AUTHOR_VARIABLE), AUTHOR_VARIABLE
    if not author:
        return "unknown"
    shown = f"{where}={author[:20]!r}" + ("..." if len(author) > 20 else "")
    try:
        size = len(author.encode("utf-8"))
    except UnicodeEncodeError:
        raise ValueError(
            f"{shown} cannot be stored: it is not valid UTF-8 text (set it to a plain name)"
        ) from None
    if size > AUTHOR_MAX_BYTES:
        raise ValueError(f"{shown} is {size} bytes long: at most {AUTHOR_MAX_BYTES} are allowed")
    if any(not c.isprintable() for c in author):
        raise ValueError(f"{shown} holds control characters or line breaks: give one line")
    return author


def _versions() -> dict[str, str]:
    from ..engine.backend import arithmetic
    from ..provenance import provenance

    return provenance(arithmetic())


def _fixed_text(attrs: h5py.AttributeManager, name: str, text: str) -> None:
    """A scalar attribute of fixed-length string type (what H5MD asks for its strings)."""
    data = text.encode("utf-8")
    attrs.create(name, np.array(data), dtype=h5py.string_dtype("utf-8", max(len(data), 1)))


def grain_species(pile: Pile) -> np.ndarray:
    """0 for small grains, 1 for large ones: a grain is large when its radius is nearer the
    model's large radius than its small one (all small when the two are equal)."""
    m = pile.params.model
    large = pile.radius > (m.radius_small + m.radius_large) / 2
    return np.where(large & (m.radius_large > m.radius_small), LARGE, SMALL).astype(np.int32)


def _write_metadata(h5: h5py.File, pile: Pile, complete: bool, author: str) -> None:
    _fixed_text(h5.attrs, "taichipile_schema", SCHEMA)
    h5.attrs["taichipile_schema_version"] = np.int32(SCHEMA_VERSION)
    h5.attrs["complete"] = bool(complete)
    h5.attrs["n_done"] = pile.n
    md = h5.create_group("h5md")
    md.attrs["version"] = np.array([1, 1], dtype=np.int32)
    _fixed_text(md.create_group("author").attrs, "name", author)
    creator = md.create_group("creator")
    _fixed_text(creator.attrs, "name", "taichipile")
    _fixed_text(creator.attrs, "version", _versions()["taichipile"])
    par = h5.create_group("parameters")
    par.attrs["json"] = pile.params.to_json()
    _fixed_text(par.attrs, "protocol", protocol_name(pile.params.relax))
    par.attrs["versions"] = json.dumps(pile.versions or _versions(), sort_keys=True)


def _write_grains(h5: h5py.File, pile: Pile, frames: list[np.ndarray]) -> None:
    grains = h5.create_group("particles/grains")
    box = grains.create_group("box")
    box.attrs["dimension"] = np.int32(2)
    box.attrs["boundary"] = np.array([b"none", b"none"], dtype="S4")
    grains.create_dataset("radius", data=pile.radius)
    grains.create_dataset("mass", data=pile.mass)
    grains.create_dataset("species", data=grain_species(pile))
    steps = np.array([len(f) for f in frames], dtype=np.int64)
    pos = grains.create_group("position")
    pos.create_dataset("step", data=steps)
    value = np.full((len(frames), pile.n, 2), np.nan)  # padding: id says who is there
    ids = np.full((len(frames), pile.n), ABSENT, dtype=np.int64)
    for k, f in enumerate(frames):
        value[k, : len(f)] = f
        ids[k, : len(f)] = np.arange(len(f))
    chunked = {"compression": "gzip", "compression_opts": 4}
    pos.create_dataset(
        "value", data=value, chunks=(1, max(pile.n, 1), 2) if frames else None, **chunked
    )
    ident = grains.create_group("id")
    ident["step"] = pos["step"]  # a hard link: id is sampled with position
    ident.create_dataset(
        "value",
        data=ids,
        chunks=(1, max(pile.n, 1)) if frames else None,
        fillvalue=ABSENT,
        **chunked,
    )


def _write_log(h5: h5py.File, pile: Pile) -> None:
    """The per-grain log as time-dependent elements; step = grains present after it."""
    obs = h5.create_group("observables/growth")
    step = None
    for name in LOG_FIELDS:
        values = np.asarray(pile.log.get(name, np.zeros(pile.n)))
        if values.dtype.kind == "U":  # HDF5 stores text as (fixed-length) bytes
            values = np.char.encode(values, "ascii")
        element = obs.create_group(name)
        if step is None:
            step = element.create_dataset("step", data=np.arange(1, pile.n + 1, dtype=np.int64))
        else:
            element["step"] = step  # hard links: every field is sampled at every grain
        element.create_dataset("value", data=values)


def _write_contacts(h5: h5py.File, pile: Pile) -> None:
    """The final state's contacts: pairs and floor grains in /connectivity, the numbers
    of each (row k of /connectivity/<name>) in /observables/<name>."""
    grains = h5["particles/grains"].ref
    c, f = pile.contacts, pile.floor
    pairs = np.stack([c.i, c.j], axis=1).astype(np.int64).reshape(-1, 2)
    conn = h5.create_group("connectivity")
    conn.create_dataset("contacts", data=pairs).attrs["particles_group"] = grains
    conn.create_dataset("floor_contacts", data=f.i.astype(np.int64))
    conn["floor_contacts"].attrs["particles_group"] = grains
    for name, contacts in (("contacts", c), ("floor_contacts", f)):
        group = h5.create_group(f"observables/{name}")
        for field in ("overlap", "spring", "force"):
            group.create_dataset(field, data=getattr(contacts, field))


def _compressed(group: h5py.Group, name: str, values: np.ndarray) -> None:
    """A gzip-compressed (byte-shuffled) dataset, chunked along its first axis."""
    values = np.asarray(values)
    chunks = (max(1, min(len(values), 16384)), *values.shape[1:]) if len(values) else None
    opts = {"compression": "gzip", "compression_opts": 4, "shuffle": True} if chunks else {}
    group.create_dataset(name, data=values, chunks=chunks, **opts)


def _write_snapshot_contacts(h5: h5py.File, contacts: list[SnapshotContacts]) -> None:
    """Every snapshot's forces, concatenated in snapshot order: rows offset[k] to
    offset[k + 1] of each dataset belong to snapshot k (see docs/recording.md)."""
    step = h5["particles/grains/position/step"]
    pairs = h5.create_group(SNAPSHOT_CONTACTS)
    pairs["step"] = step  # a hard link: sampled with the positions
    counts = np.array([len(c.pairs) for c in contacts], dtype=np.int64)
    pairs.create_dataset("offset", data=np.concatenate([[0], np.cumsum(counts)]))
    stack = [np.asarray(c.pairs, np.int32).reshape(-1, 2) for c in contacts]
    _compressed(pairs, "pairs", np.concatenate(stack) if stack else np.zeros((0, 2), np.int32))
    forces = [np.asarray(c.force, float).reshape(-1, 2) for c in contacts]
    _compressed(pairs, "force", np.concatenate(forces) if forces else np.zeros((0, 2)))
    floor = h5.create_group(SNAPSHOT_FLOOR)
    floor["step"] = step
    counts = np.array([len(c.floor) for c in contacts], dtype=np.int64)
    floor.create_dataset("offset", data=np.concatenate([[0], np.cumsum(counts)]))
    grains = [np.asarray(c.floor, np.int32).reshape(-1) for c in contacts]
    _compressed(floor, "grain", np.concatenate(grains) if grains else np.zeros(0, np.int32))
    ff = [np.asarray(c.floor_force, float).reshape(-1, 2) for c in contacts]
    _compressed(floor, "force", np.concatenate(ff) if ff else np.zeros((0, 2)))


def _write_state(h5: h5py.File, pile: Pile, rng_state: dict | None) -> None:
    st = h5.create_group("state")
    st.create_dataset("position", data=pile.x)
    st.create_dataset("theta", data=pile.theta)
    st.create_dataset("fixed", data=pile.fixed.astype(bool))
    st.attrs["rng_state"] = json.dumps(rng_state) if rng_state is not None else ""


def _write(
    h5: h5py.File,
    pile: Pile,
    frames: list[np.ndarray],
    rng_state: dict | None,
    complete: bool,
    author: str,
    frame_contacts: list[SnapshotContacts] | None = None,
) -> None:
    _write_metadata(h5, pile, complete, author)
    _write_grains(h5, pile, frames)
    if frame_contacts is not None:
        _write_snapshot_contacts(h5, frame_contacts)
    _write_log(h5, pile)
    _write_contacts(h5, pile)
    _write_state(h5, pile, rng_state)


def write_recording(
    path: str | Path,
    pile: Pile,
    frames: list[np.ndarray] | None = None,
    rng_state: dict | None = None,
    complete: bool | None = None,
    author: str | None = None,
    frame_contacts: list[SnapshotContacts] | None = None,
) -> Path:
    """Write (or atomically replace) the recording at ``path``; ``author``: the person
    named in ``h5md/author`` (default: see :func:`author_name`); ``frame_contacts``: the
    forces of each of ``frames`` (None: positions only). With ``frames`` left out, the
    pile's own snapshots are written, with their forces where it has them.

    If it cannot be written there (the folder went read-only or away, the disk is full)
    the pile is written to a file in the system's temporary folder instead and
    :class:`RecordingWriteError` says where, so that the grains are never lost.
    """
    path = Path(path)
    if frames is None:
        snaps = pile.snapshots
        frames = [snaps.positions(k) for k in range(len(snaps))]
        if snaps.has_contacts:
            frame_contacts = [snaps.contacts(k) for k in range(len(snaps))]
    if frame_contacts is not None and len(frame_contacts) != len(frames):
        raise ValueError(f"{len(frame_contacts)} snapshot contacts for {len(frames)} frames")
    if complete is None:
        complete = pile.complete
    _io.check_output(path, label=f"recording={str(path)!r}")  # a link, a FIFO, too long
    image = recording_image(pile, frames, rng_state, complete, author_name(author), frame_contacts)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        _io.write_atomically(path, image)
    except OSError as e:
        kept = _rescue(path, pile.n, image)
        raise RecordingWriteError(
            f"{path}: the recording could not be written ({_io.reason(e)}); {kept}; "
            f"{_still_there(path)}"
        ) from e
    return path


def recording_image(
    pile: Pile,
    frames: list[np.ndarray],
    rng_state: dict | None,
    complete: bool,
    author: str,
    frame_contacts: list[SnapshotContacts] | None = None,
) -> bytes:
    """The bytes of the recording file, built in memory (no disk touched)."""
    name = f"taichipile-memory-{secrets.token_hex(8)}.h5"  # a name only: nothing on disk
    with h5py.File(name, "w", driver="core", backing_store=False) as h5:
        _write(h5, pile, frames, rng_state, complete, author, frame_contacts)
        h5.flush()
        return h5.id.get_file_image()


def _still_there(path: Path) -> str:
    """What the recording on disk holds now (the last checkpoint that was written)."""
    from .reader import recording_progress
    from .schema import RecordingError

    try:
        progress = recording_progress(path)
    except (RecordingError, OSError):
        return f"{path} cannot be read back"
    if progress is None:
        return f"nothing is at {path}"
    return f"{path} still holds the checkpoint of {progress[1]} grains"


# recording path -> its rescue file in this process: a run whose checkpoints keep failing
# replaces one rescue file rather than leaving one per attempt
_RESCUED: dict[Path, Path] = {}


def _rescue(path: Path, n: int, image: bytes) -> str:
    """Write the recording's bytes to the temporary folder; the text says where (or that
    it failed)."""
    spare = _RESCUED.get(path.absolute())
    try:
        if spare is None or not spare.exists():
            fd, name = tempfile.mkstemp(prefix=f"taichipile-{path.stem[:64]}-", suffix=".h5")
            os.close(fd)
            spare = _RESCUED[path.absolute()] = Path(name)
        _io.write_atomically(spare, image)
    except OSError as e:
        if spare is not None:  # an empty file there would look like a rescue
            with contextlib.suppress(OSError):
                if spare.stat().st_size == 0:
                    spare.unlink()
                    _RESCUED.pop(path.absolute(), None)
        return f"the pile ({n} grains) could not be kept elsewhere either ({_io.reason(e)})"
    return f"the pile ({n} grains) is kept in {spare}: move it to where it belongs"


def save_pile(
    pile: Pile, path: str | Path, overwrite: bool = False, author: str | None = None
) -> Path:
    """Write a pile (complete or not) as a recording; an existing file is replaced only
    with ``overwrite=True``, and never while a run holds it."""
    from ..outputs import RecordingLock

    path = Path(path)
    with RecordingLock(path, label=f"path={str(path)!r}"):
        if path.exists() and not overwrite:
            raise FileExistsError(
                f"path={str(path)!r} exists: pass overwrite=True to replace it, or another path"
            )
        return write_recording(path, pile, author=author)
