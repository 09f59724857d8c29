"""How taichipile creates files: the one place every writer (recordings, their locks and
logs, images, a campaign's index, lock and summary, exports) goes through.

* An output is checked before it is written (:func:`check_output`): one that is a
  symbolic link is refused unless the caller says so (a link planted in a shared folder
  must never make a run overwrite the file it points to), one that is the input itself
  (same device and inode, a hard link included) is refused, and so is a FIFO, a device
  or a folder, and a name longer than the filesystem allows.
* Content goes first to a temporary file with a unique name, created with
  ``O_CREAT | O_EXCL | O_NOFOLLOW`` in the output's own folder (so that the rename is
  atomic and nothing planted under a fixed name is followed), then renamed over the
  output (:func:`atomic_output`, :func:`write_atomically`). A write that fails (a full
  disk) removes the temporary and leaves the output as it was.
* Locks and logs are opened without following links, and only when they are plain files
  with one name (:func:`open_plain`): truncating a planted hard link would empty another
  file.

>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> write_atomically(d / "a.txt", b"one").read_bytes()
b'one'
>>> (d / "b.txt").symlink_to(d / "a.txt")
>>> try:
...     write_atomically(d / "b.txt", b"two")
... except UnsafeOutputError as e:
...     print(str(e).split(": ")[1])
is a symbolic link (to ...a.txt)
>>> sorted(p.name for p in d.iterdir()), (d / "a.txt").read_bytes()
(['a.txt', 'b.txt'], b'one')
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets
import stat
from collections.abc import Iterable, Iterator
from pathlib import Path

# errno values that mean "no room": a full disk, a quota, a file-size limit (ulimit -f)
NO_SPACE = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG})
_H5_ERRNO = re.compile(r"errno = (\d+)")


class UnsafeOutputError(ValueError):
    """An output that must not be written: a symbolic link, the input itself, a FIFO or
    a device, or a name the filesystem cannot hold."""


def failure_errno(e: BaseException) -> int | None:
    """The errno behind a failed write: an OSError's own, or the one h5py puts in the
    text of the RuntimeError it raises for a full disk ("... errno = 28 ...")."""
    if isinstance(e, OSError) and e.errno:
        return e.errno
    found = _H5_ERRNO.search(str(e))
    return int(found.group(1)) if found else None


def is_write_failure(e: BaseException) -> bool:
    """True for what a write to a full or vanished disk raises: an OSError, or h5py's
    RuntimeError carrying an errno."""
    return isinstance(e, OSError) or (isinstance(e, RuntimeError) and failure_errno(e) is not None)


def reason(e: BaseException) -> str:
    """A failed write's cause in a few words ("No space left on device")."""
    code = failure_errno(e)
    return os.strerror(code) if code else " ".join(str(e).split()) or type(e).__name__


def _name_max(folder: Path) -> int:
    with contextlib.suppress(OSError, ValueError):
        return os.pathconf(folder if folder.is_dir() else "/", "PC_NAME_MAX")
    return 255


def _kind(mode: int) -> str | None:
    """What a non-regular file is, in words (None for a regular file)."""
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe), not a regular file"
    if stat.S_ISDIR(mode):
        return "a directory, not a file"
    if stat.S_ISSOCK(mode):
        return "a socket, not a regular file"
    return "a device, not a regular file"


def input_problem(path: str | os.PathLike) -> str | None:
    """Why ``path`` cannot be read as an input file ("no such file", "is a FIFO ..."), or
    None when it is a regular file (links followed). A FIFO is refused before it is
    opened: opening one blocks until someone writes to it."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return "no such file"
    except OSError as e:
        return f"cannot be read ({reason(e)})"
    kind = _kind(st.st_mode)
    return None if kind is None else f"is {kind}"


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """True when ``a`` and ``b`` are one file (same device and inode; links followed)."""
    try:
        sa, sb = os.stat(a), os.stat(b)
    except OSError:
        return False
    return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)


def check_output(
    path: str | os.PathLike,
    *,
    inputs: Iterable[str | os.PathLike] = (),
    follow_symlink: bool = False,
    label: str | None = None,
    suffixes: Iterable[str] = (),
) -> Path:
    """The file to write for output ``path``, or UnsafeOutputError saying why not.

    A symbolic link is refused unless ``follow_symlink`` (then its target is returned);
    an output that is one of ``inputs`` (same device and inode), a FIFO, a socket, a
    device or a folder is refused, and so is a name longer than the filesystem allows
    (with any of ``suffixes`` added: the files a writer puts beside it, ".lock", ".log").
    ``label`` names the path in the messages (default: the path)."""
    path = Path(path)
    label = label or str(path)
    check_lengths(path, label, suffixes)
    try:
        st = os.lstat(path)
    except OSError as e:  # missing, or under a file: the folder checks say which
        if e.errno == errno.ENAMETOOLONG:
            raise UnsafeOutputError(f"{label}: {reason(e)}") from None
        return path
    if stat.S_ISLNK(st.st_mode):
        if not follow_symlink:
            raise UnsafeOutputError(
                f"{label}: is a symbolic link (to {os.readlink(path)}): refusing to write "
                "through it; give the path of the file itself"
            )
        path = Path(os.path.realpath(path))
        with contextlib.suppress(OSError):
            st = os.stat(path)
    kind = _kind(st.st_mode)
    if kind is not None and path.exists():
        raise UnsafeOutputError(f"{label}: is {kind}")
    for source in inputs:
        if same_file(path, source):
            raise UnsafeOutputError(
                f"{label}: is the input {source} itself (the same file): writing it would "
                "destroy what is read; choose another output"
            )
    return path


PATH_MAX = 4096  # Linux's limit on a path given to a system call


def _existing_parent(path: Path) -> Path:
    p = path.absolute().parent
    while True:
        try:
            if p.is_dir() or p == p.parent:
                return p
        except OSError:
            pass
        p = p.parent


def check_lengths(path: str | os.PathLike, label: str | None = None, suffixes=()) -> None:
    """UnsafeOutputError when a part of ``path`` (or its name with one of ``suffixes``)
    is longer than the filesystem allows, or the whole path longer than PATH_MAX: one
    line, before the system says "File name too long" somewhere in the middle of a run."""
    path = Path(path)
    label = label or f"{str(path)[:80]}..."
    whole = len(os.fsencode(str(path.absolute())))
    if whole >= PATH_MAX:
        raise UnsafeOutputError(
            f"{label}: the path is {whole} bytes long; the system allows at most {PATH_MAX - 1}"
        )
    limit = _name_max(_existing_parent(path))
    for part in path.parts:
        if len(os.fsencode(part)) > limit:
            raise UnsafeOutputError(
                f"{label}: a part of the path is {len(os.fsencode(part))} bytes long "
                f"({part[:20]}...); the filesystem allows at most {limit}"
            )
    extra = max((len(os.fsencode(s)) for s in suffixes), default=0)
    if len(os.fsencode(path.name)) + extra > limit:
        raise UnsafeOutputError(
            f"{label}: the file name is {len(os.fsencode(path.name))} bytes long; with the "
            f"files written beside it ({', '.join(suffixes)}) at most {limit - extra} "
            f"are allowed (the filesystem's limit is {limit})"
        )


def create_temporary(path: str | os.PathLike, mode: int = 0o644) -> tuple[int, Path]:
    """A new, empty file beside ``path`` with a unique name (``.NAME.XXXXXXXX.tmp``),
    created with O_EXCL | O_NOFOLLOW: (an open descriptor, its path)."""
    path = Path(path)
    token = secrets.token_hex(4)
    room = _name_max(path.parent) - len(token) - 6  # ".", ".", ".tmp"
    stem = os.fsdecode(os.fsencode(path.name)[: max(room, 1)])
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC
    for _ in range(100):
        tmp = path.with_name(f".{stem}.{token}.tmp")
        try:
            return os.open(tmp, flags, mode), tmp
        except FileExistsError:
            token = secrets.token_hex(4)
    raise FileExistsError(errno.EEXIST, "no unique temporary name found", str(path))


@contextlib.contextmanager
def atomic_output(
    path: str | os.PathLike,
    *,
    inputs: Iterable[str | os.PathLike] = (),
    follow_symlink: bool = False,
    label: str | None = None,
) -> Iterator[Path]:
    """Yield a new temporary file beside ``path`` (checked by :func:`check_output`) for the
    caller to fill; it replaces ``path`` atomically when the block ends without an
    error and is removed otherwise, leaving ``path`` as it was."""
    target = check_output(path, inputs=inputs, follow_symlink=follow_symlink, label=label)
    fd, tmp = create_temporary(target)
    os.close(fd)
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_atomically(
    path: str | os.PathLike,
    data: bytes | str,
    *,
    inputs: Iterable[str | os.PathLike] = (),
    follow_symlink: bool = False,
    label: str | None = None,
) -> Path:
    """Write ``data`` (text is UTF-8) to ``path`` through a temporary file and a rename;
    on a failure (a full disk) the output is as it was and the OSError is raised."""
    blob = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    target = check_output(path, inputs=inputs, follow_symlink=follow_symlink, label=label)
    fd, tmp = create_temporary(target)
    try:
        try:
            view = memoryview(blob)
            while view:
                view = view[os.write(fd, view) :]
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return Path(path)


@contextlib.contextmanager
def staged(
    paths: Iterable[str | os.PathLike],
    *,
    inputs: Iterable[str | os.PathLike] = (),
    follow_symlink: bool = False,
) -> Iterator[Path]:
    """Yield a new private folder beside the outputs ``paths`` (all in one folder) for a
    writer that makes several files, or opens them itself: it writes each output under
    its own name there; when the block ends without an error each is renamed over its
    output, and the folder is removed. On an error nothing replaces any output."""
    import shutil
    import tempfile

    paths = [Path(p) for p in paths]
    inputs = list(inputs)
    targets = [check_output(p, inputs=inputs, follow_symlink=follow_symlink) for p in paths]
    folder = Path(tempfile.mkdtemp(prefix=".taichipile-", dir=targets[0].parent))
    try:
        yield folder
        for path, target in zip(paths, targets):
            os.replace(folder / path.name, target)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def open_plain(path: str | os.PathLike, flags: int, mode: int = 0o644) -> int:
    """``os.open`` for a lock or a log: never through a symbolic link (O_NOFOLLOW), never
    blocking on a FIFO, and only a regular file with a single name (a planted hard link
    is refused before anything is written to it). OSError (ELOOP for a link) or
    UnsafeOutputError."""
    fd = os.open(path, flags | os.O_NOFOLLOW | os.O_CLOEXEC | os.O_NONBLOCK, mode)
    try:
        st = os.fstat(fd)
        kind = _kind(st.st_mode)
        if kind is not None:
            raise UnsafeOutputError(f"{path}: is {kind}")
        if st.st_nlink > 1:
            raise UnsafeOutputError(
                f"{path}: has {st.st_nlink} names (a hard link to another file): "
                "refusing to write to it; remove it"
            )
        os.set_blocking(fd, True)
    except BaseException:
        os.close(fd)
        raise
    return fd


def open_failure(e: OSError) -> str:
    """The words for an ``open_plain`` failure: a planted link says so."""
    if e.errno == errno.ELOOP:
        return "it is a symbolic link: refusing to follow it; remove it"
    return reason(e)


def inside(root: str | os.PathLike, path: str | os.PathLike) -> bool:
    """True when ``path`` resolved (links followed) lies inside ``root`` resolved."""
    base = Path(os.path.realpath(root))
    found = Path(os.path.realpath(path))
    return found == base or base in found.parents
