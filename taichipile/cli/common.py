"""One-line user errors, bounded number options, output-path checks and signals."""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

from ..extras import MissingExtra

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class UserError(Exception):
    """A mistake in what the user asked for: reported as one line, exit status 2."""


class Terminated(BaseException):
    """SIGTERM as an exception, so that the program cleans up (checkpoints) on the way out."""


def one_line(message: object) -> str:
    """The message on one line (paths and library messages may hold newlines)."""
    return " ".join(str(message).split()) or "unknown error"


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``PROG: error: MESSAGE``, exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {one_line(message)}\n")


def _interval(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    left = "(" if lo is None or lo_open else "["
    right = ")" if hi is None or hi_open else "]"
    return (
        f"{left}{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}{right}"
    )


def number(
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    integer: bool = False,
) -> Callable[[str], float | int]:
    """An argparse ``type``: a finite number (an integer when ``integer``) in the range.

    The error names the range; argparse prefixes it with the option's name."""
    rng = _interval(lo, hi, lo_open, hi_open)
    kind = "an integer" if integer else "a number"

    def parse(text: str) -> float | int:
        try:
            value: float | int = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {kind} in {rng}, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"expected a finite {kind[2:]} in {rng}, got {text}")
        bad = False
        if lo is not None:
            bad = bad or (value <= lo if lo_open else value < lo)
        if hi is not None:
            bad = bad or (value >= hi if hi_open else value > hi)
        if bad:
            raise argparse.ArgumentTypeError(f"{text} is out of range: allowed range is {rng}")
        return value

    parse.__name__ = kind.split()[-1]
    return parse


def _first_existing(path: Path) -> Path:
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _probe_writable(directory: Path, what: str, path: Path) -> None:
    """Create and remove a file in ``directory``: the only test that holds for root and
    for read-only mounts alike (os.access says yes to root on a read-only directory)."""
    try:
        fd, name = tempfile.mkstemp(prefix=".taichipile-probe-", dir=directory)
        os.close(fd)
        os.unlink(name)
    except OSError as e:
        raise UserError(f"{what} {path}: cannot write in {directory} ({e.strerror})") from None


def _check_lengths(path: Path, what: str) -> None:
    """A path too long for the system: one line now, not ENAMETOOLONG later."""
    from .._io import UnsafeOutputError, check_lengths

    try:
        check_lengths(path, f"{what} {str(path)[:60]}...")
    except UnsafeOutputError as e:
        raise UserError(str(e)) from None


def output_file(path: Path, what: str = "--out") -> Path:
    """Refuse an output file that is a directory, lies under a file, or cannot be written,
    before any work starts. Missing parent directories are fine (they are created)."""
    _check_lengths(path, what)
    if path.is_dir():
        raise UserError(f"{what} {path}: is a directory, expected a file path")
    base = _first_existing(path.parent)
    if not base.is_dir():
        raise UserError(f"{what} {path}: {base} is a file, not a directory")
    _probe_writable(base, what, path)
    return path


def output_dir(path: Path, what: str = "--out") -> Path:
    """Refuse an output directory that is a file, lies under a file, or cannot be written."""
    _check_lengths(path / "x", what)
    if path.exists() and not path.is_dir():
        raise UserError(f"{what} {path}: is a file, expected a directory")
    base = _first_existing(path)
    if not base.is_dir():
        raise UserError(f"{what} {path}: {base} is a file, not a directory")
    _probe_writable(base, what, path)
    return path


def in_checkout(directory: Path | None = None) -> bool:
    """True when ``directory`` (default the current one) is the root of a taichipile
    checkout: its pyproject.toml names the project taichipile."""
    pyproject = (directory or Path.cwd()) / "pyproject.toml"
    try:
        text = pyproject.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return False
    return 'name = "taichipile"' in text


def default_output(in_a_checkout: Path, elsewhere: Path) -> Path:
    """Where results go by default: the checkout's own folder when run from a checkout's
    root, else a folder named after the run in the current directory."""
    return in_a_checkout if in_checkout() else elsewhere


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated()


def on_sigterm_raise() -> None:
    """SIGTERM raises :class:`Terminated` (handled like Ctrl-C by :func:`run`)."""
    signal.signal(signal.SIGTERM, _raise_terminated)


def run(prog: str, main: Callable[[Sequence[str] | None], int], argv=None) -> int:
    """``main(argv)`` with user errors and missing optional dependencies as one line and
    exit 2, and Ctrl-C / SIGTERM that reach here as one line and exit 130 (programs that
    checkpoint say more first)."""
    try:
        return main(argv)
    except (UserError, MissingExtra) as e:
        sys.stderr.write(f"{prog}: error: {one_line(e)}\n")
        return EXIT_USAGE
    except (KeyboardInterrupt, Terminated):
        sys.stderr.write(f"{prog}: interrupted\n")
        return EXIT_INTERRUPTED
