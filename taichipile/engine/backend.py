"""The one Taichi entry point: a guarded ``ti.init`` (once per process).

Nothing here runs at import: :func:`init` is called by the first :class:`Engine`
(or explicitly, e.g. by a test fixture, to choose the backend or the thread count).

* ``arch``: ``"cpu"`` (default), ``"cuda"`` or ``"vulkan"``. ``ti.gpu`` and
  ``ti.opengl`` are never used: on machines without a GPU they crash the process.
  Taichi silently falls back to x64 when a GPU backend is unavailable; this module
  checks which arch actually started and raises :class:`BackendError` (naming the
  requested and the started arch) when it is not the one asked for.
* Floating point is ``ti.f64`` throughout (overlaps ~1e-3, forces ~1e-3 of m g), with
  ``fast_math`` off: Taichi's default lets LLVM fuse multiply-adds and reassociate, which
  rounds differently on each instruction set, and a pile is history-dependent; strict
  IEEE arithmetic costs nothing measurable here (see :mod:`taichipile.provenance`).
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading

ARCHS = ("cpu", "cuda", "vulkan")

_lock = threading.Lock()
_started: dict | None = None


class BackendError(RuntimeError):
    """The Taichi backend could not be started as requested."""

    def __init__(self, message: str, requested: str | None = None, started: str | None = None):
        super().__init__(message)
        self.requested = requested
        self.started = started


def _arch_name(arch) -> str:
    name = str(arch)
    return name.split(".")[-1]


def init(
    arch: str = "cpu",
    threads: int | None = None,
    debug: bool = False,
    offline_cache: bool = True,
) -> str:
    """Start Taichi once for this process; return the arch that started (e.g. ``"x64"``).

    A second call with the same arguments is a no-op; a second call asking for a
    different arch, thread count or debug mode raises :class:`BackendError` (Taichi
    can only be initialised once per process here: the engine's arrays would be
    lost).

    Args:
        arch: ``"cpu"``, ``"cuda"`` or ``"vulkan"``.
        threads: CPU threads (``cpu_max_num_threads``); None: Taichi's default.
        debug: Taichi debug mode (bounds checks; slow).
        offline_cache: keep compiled kernels on disk between processes.
    """
    global _started
    if arch not in ARCHS:
        raise BackendError(
            f"arch={arch!r} is invalid: allowed values are {', '.join(map(repr, ARCHS))}",
            requested=arch,
        )
    if threads is not None and (
        isinstance(threads, bool) or int(threads) != threads or threads < 1
    ):
        raise BackendError(f"threads={threads!r} is invalid: expected an integer >= 1")
    want = {"arch": arch, "threads": threads, "debug": bool(debug)}
    with _lock:
        if _started is not None:
            asked = {k: want[k] for k in want if want[k] is not None}
            have = {k: _started[k] for k in asked}
            if asked != have:
                raise BackendError(
                    f"Taichi already started in this process with {_started}; "
                    f"cannot restart it with {want}",
                    requested=arch,
                    started=_started["active"],
                )
            return _started["active"]
        # Taichi prints its banner and "Starting on arch" with print(); stdout holds only a
        # program's results: no banner, and ti.init's line goes to stderr (redirecting the
        # import would make Taichi log that it found a "graphical shell")
        os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")
        import taichi as ti

        kwargs = {
            "default_fp": ti.f64,
            "default_ip": ti.i32,
            "debug": bool(debug),
            "offline_cache": bool(offline_cache),
            "log_level": ti.WARN,
            "fast_math": False,
        }
        if threads is not None:
            kwargs["cpu_max_num_threads"] = int(threads)
        target = {"cpu": ti.cpu, "cuda": ti.cuda, "vulkan": ti.vulkan}[arch]
        with contextlib.redirect_stdout(sys.stderr):
            ti.init(arch=target, **kwargs)
        active = _arch_name(ti.lang.impl.current_cfg().arch)
        _started = {**want, "active": active}
        if arch == "cpu" and active not in ("x64", "arm64"):
            raise BackendError(f"requested arch 'cpu' but Taichi started {active!r}", arch, active)
        if arch in ("cuda", "vulkan") and active != arch:
            raise BackendError(
                f"requested arch {arch!r} but Taichi fell back to {active!r} "
                "(no such device here); use arch='cpu' explicitly",
                requested=arch,
                started=active,
            )
        return active


ARITHMETIC = "ieee754-strict"  # what init() asks for: fast_math off


def arithmetic() -> str | None:
    """How the running Taichi computes ("ieee754-strict"), or None before it started."""
    return None if _started is None else ARITHMETIC


def started() -> bool:
    """True once Taichi has been initialised by :func:`init`."""
    return _started is not None


def active_arch() -> str:
    """The arch Taichi actually started (``"x64"``, ``"cuda"``, ...); raises if not started."""
    if _started is None:
        raise BackendError("Taichi has not been started yet (taichipile.engine.init)")
    return _started["active"]


def ensure(default_arch: str | None = None) -> str:
    """Start Taichi with the defaults (or ``TAICHIPILE_ARCH``) unless already started."""
    if _started is not None:
        return _started["active"]
    return init(arch=default_arch or os.environ.get("TAICHIPILE_ARCH", "cpu"))
