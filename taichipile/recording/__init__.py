"""The HDF5 recording of one pile: H5MD 1.1 layout (taichipile schema 2, documented in
docs/recording.md), atomic checkpoints, reading back into a Pile (schemas 1 and 2).

``writer`` writes schema 2; ``reader`` reads both schemas, checking every piece before
it is used; ``schema`` holds the tags, the errors and :class:`Checkpoint`; ``compare``
says whether two recordings hold the same pile, bit for bit.
"""

from .reader import (
    growth_seconds,
    load_pile,
    read_checkpoint,
    read_snapshot_contacts,
    recording_progress,
    schema_version,
)
from .schema import (
    SCHEMA,
    SCHEMA_1,
    SCHEMA_VERSION,
    Checkpoint,
    RecordingError,
    RecordingWriteError,
)
from .writer import author_name, grain_species, save_pile, write_recording

__all__ = [
    "SCHEMA",
    "SCHEMA_1",
    "SCHEMA_VERSION",
    "Checkpoint",
    "RecordingError",
    "RecordingWriteError",
    "author_name",
    "growth_seconds",
    "grain_species",
    "load_pile",
    "read_checkpoint",
    "read_snapshot_contacts",
    "recording_progress",
    "save_pile",
    "schema_version",
    "write_recording",
]
