"""What a recording is: its schema tags, the errors of reading and writing one, and the
checkpoint a resumed growth starts from. The layout itself is documented in
docs/recording.md."""

from __future__ import annotations

from dataclasses import dataclass

from ..pile import Pile

# the root attribute ``taichipile_schema`` names the format; ``taichipile_schema_version``
# (an integer) its version. Schema 1 put the version in the name and had no version
# attribute; it is still read.
SCHEMA = "taichipile-recording"
SCHEMA_VERSION = 2
SCHEMA_1 = "taichipile-recording/1"

# small grains are species 0, large grains species 1 (/particles/grains/species)
SMALL, LARGE = 0, 1
# every snapshot's forces (optional groups; a recording without them keeps positions only)
SNAPSHOT_CONTACTS = "observables/snapshot_contacts"
SNAPSHOT_FLOOR = "observables/snapshot_floor_contacts"
# the id of a grain not yet present in a snapshot (/particles/grains/id/value)
ABSENT = -1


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
