"""Where a recording goes: checked before any work starts, held by one run at a time.

A run that writes a recording first makes sure its folder exists (or can be made) and
takes a file there: ``<recording>.lock``, with an exclusive ``flock`` held for the
whole run. Creating that file is the proof that the folder is writable, and the lock
refuses a second run on the same recording. The kernel drops a flock when its process
dies, so a run killed with ``kill -9`` never leaves the recording stuck; the lock file
is removed when the run ends (a stale one left by a killed run is simply reused).

:func:`holds_recording` wraps ``growth.grow`` so that every caller (the API, the
programs, the ensemble's workers) gets the check and the lock.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import functools
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from . import _io


class OutputPathError(ValueError):
    """An output path where nothing can be written (a read-only folder, a path under a
    file, a folder where a file should go)."""


class RecordingBusyError(OutputPathError):
    """A recording that another live run is writing."""


def _reason(e: OSError) -> str:
    # h5py's OSErrors carry a long text; the errno's own words are the useful part
    return os.strerror(e.errno) if e.errno else str(e)


def _blocking_file(path: Path) -> Path | None:
    """The first ancestor of ``path`` that exists and is not a folder, if any."""
    for p in reversed(path.parents):
        if p.exists() and not p.is_dir():
            return p
    return None


def _make_folder(path: Path, label: str) -> None:
    if path.is_dir():
        raise OutputPathError(f"{label} is a folder: give a file path")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        blocker = _blocking_file(path)
        if blocker is not None:
            raise OutputPathError(
                f"{label} cannot be written: {blocker} is a file, not a directory"
            ) from None
        raise OutputPathError(
            f"{label} cannot be written: its folder {path.parent} cannot be created ({_reason(e)})"
        ) from None


class RecordingLock:
    """An exclusive flock on ``<recording>.lock`` for as long as a run writes there.

    ``label`` names the path in errors (a program passes its option, e.g. "--out X").
    """

    def __init__(self, recording: str | Path, label: str | None = None):
        self.recording = Path(recording)
        self.label = label or f"recording={str(self.recording)!r}"
        self.path = self.recording.with_name(self.recording.name + ".lock")
        self._fd: int | None = None

    def acquire(self) -> None:
        """Check the folder, create the lock file and lock it, or raise OutputPathError."""
        _make_folder(self.recording, self.label)
        try:  # a symbolic link, a FIFO or a name too long for the filesystem
            _io.check_output(self.recording, label=self.label)
        except _io.UnsafeOutputError as e:
            raise OutputPathError(str(e)) from None
        while self._fd is None:
            fd = self._open()
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = self._holder(fd)
                os.close(fd)
                raise RecordingBusyError(
                    f"{self.label} is in use by another run{holder} "
                    f"(it holds {self.path}); wait for it to end or choose another path"
                ) from None
            # the file may have been removed by a run that ended between our open and
            # our lock: then this lock guards nothing, so open the new one
            if self._same_file(fd):
                self._fd = fd
                self._write_pid(fd)
            else:
                os.close(fd)

    def _open(self) -> int:
        try:  # never through a planted link: it would truncate the file it points to
            return _io.open_plain(self.path, os.O_RDWR | os.O_CREAT)
        except _io.UnsafeOutputError as e:
            raise OutputPathError(f"{self.label} cannot be locked: {e}") from None
        except OSError as e:
            if e.errno == errno.ELOOP:
                raise OutputPathError(
                    f"{self.label} cannot be locked: {self.path}: {_io.open_failure(e)}"
                ) from None
            raise OutputPathError(
                f"{self.label} cannot be written: no file can be "
                f"created in {self.recording.parent} ({_reason(e)})"
            ) from None

    def _write_pid(self, fd: int) -> None:
        """The holder's pid in the file (for the busy message); the lock itself is the
        flock, so a disk too full for these bytes costs only the pid in that message."""
        with contextlib.suppress(OSError):
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())

    def _same_file(self, fd: int) -> bool:
        try:
            return os.stat(self.path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            return False

    @staticmethod
    def _holder(fd: int) -> str:
        with contextlib.suppress(OSError, ValueError):
            pid = int(os.pread(fd, 32, 0).split()[0])
            return f" (pid {pid})"
        return ""

    def release(self) -> None:
        if self._fd is None:
            return
        # remove the file while still holding the lock, so that no other run can be
        # holding a lock on a file that is about to disappear
        with contextlib.suppress(OSError):
            if self._same_file(self._fd):
                os.unlink(self.path)
        os.close(self._fd)  # closing drops the flock
        self._fd = None

    def __enter__(self) -> RecordingLock:
        self.acquire()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.release()


def default_recording(params: Any, prefix: str = "pile") -> Path:
    """Where a run of ``params`` (a :class:`taichipile.Params`) records by default:
    ``recordings/<prefix>_n<N>_mu<mu>_<floor>_s<seed>.h5`` under the current directory.

    >>> from taichipile import Params
    >>> str(default_recording(Params.from_kwargs(n=300, mu=0.1), "explore"))
    'recordings/explore_n300_mu0.1_gripping_s0.h5'
    """
    m, g = params.model, params.growth
    return Path("recordings") / f"{prefix}_n{g.n}_mu{m.mu:g}_{m.floor}_s{g.seed}.h5"


def check_recording(recording: str | Path, label: str | None = None) -> None:
    """Raise OutputPathError now if ``recording`` cannot be written or another run holds
    it (for programs that want the error before they start anything slow)."""
    with RecordingLock(recording, label):
        pass


F = TypeVar("F", bound=Callable[..., Any])


def holds_recording(fn: F) -> F:
    """Decorate a function taking ``recording=`` so that it runs holding that
    recording's lock (checked and taken before the function does any work)."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        recording = kwargs.get("recording")
        if recording is None:
            return fn(*args, **kwargs)
        with RecordingLock(recording):
            return fn(*args, **kwargs)

    return wrapper  # type: ignore[return-value]
