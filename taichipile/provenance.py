"""What grew a recording: library versions, the machine's kind and the arithmetic.

A pile is history-dependent: one rounding difference in one relaxation grows into another
realisation. The engine runs Taichi with ``fast_math`` off, so every floating-point
operation is rounded as IEEE 754 says, in program order (no fused multiply-adds, no
reassociation; ``tests/test_reproducible.py`` checks this bit for bit against numpy), and
the kernels use no transcendental functions; the recordings should therefore be the same
on every x86-64 machine. A machine can only vouch for its own kind, so each recording
stores the kind that grew it (:func:`machine_kind`) and the tests compare bits only where
the kinds match.

Nothing here starts Taichi; ``arithmetic`` is filled in by whoever started it.
"""

from __future__ import annotations

import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

# x86-64 micro-architecture levels (the psABI's), by the cpuinfo flags each adds
_X86_LEVELS = (
    ("x86-64-v2", {"cx16", "lahf_lm", "popcnt", "sse4_1", "sse4_2", "ssse3"}),
    ("x86-64-v3", {"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "movbe", "xsave"}),
    ("x86-64-v4", {"avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"}),
)
# the keys of machine_kind() that decide whether two machines can vouch for each other
KIND_KEYS = ("machine", "cpu_vendor", "cpu_model", "isa")


def _cpuinfo(path: Path = Path("/proc/cpuinfo")) -> dict[str, str]:
    """The first processor's fields of /proc/cpuinfo (empty where there is none)."""
    out: dict[str, str] = {}
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return out
    for line in text.splitlines():
        if not line.strip():
            if out:
                break
            continue
        key, _, value = line.partition(":")
        out.setdefault(key.strip(), value.strip())
    return out


def isa_level(flags: set[str]) -> str:
    """The highest x86-64 level whose flags are all present ("x86-64" at least).

    >>> isa_level({"sse4_2", "ssse3", "sse4_1", "popcnt", "cx16", "lahf_lm"})
    'x86-64-v2'
    >>> isa_level(set())
    'x86-64'
    """
    level = "x86-64"
    for name, needed in _X86_LEVELS:
        if not needed <= flags:
            break
        level = name
    return level


def machine_kind() -> dict[str, str]:
    """This machine's architecture, CPU vendor and model, and instruction-set level."""
    arch = platform.machine() or "unknown"
    info = _cpuinfo()
    kind = {
        "machine": arch,
        "cpu_vendor": info.get("vendor_id", info.get("CPU implementer", "unknown")),
        "cpu_model": info.get("model name", info.get("CPU part", platform.processor()))
        or "unknown",
    }
    flags = set(info.get("flags", "").split())
    kind["isa"] = isa_level(flags) if arch in ("x86_64", "AMD64") else arch
    return kind


def _version(name: str) -> str | None:
    try:
        return version(name)
    except PackageNotFoundError:
        return None


def provenance(arithmetic: str | None = None) -> dict[str, str]:
    """Versions, machine kind and arithmetic, as strings (stored with each recording)."""
    import h5py
    import numpy as np

    from . import __version__

    out = {
        "taichipile": __version__,
        "numpy": np.__version__,
        "h5py": h5py.__version__,
        "python": platform.python_version(),
    }
    taichi = _version("taichi")
    if taichi is not None:
        out["taichi"] = taichi
    out.update(machine_kind())
    if arithmetic is not None:
        out["arithmetic"] = arithmetic
    return out


def same_kind(a: dict[str, str], b: dict[str, str]) -> bool:
    """True when two provenances name the same machine kind and the same libraries that
    compute (taichi, numpy): only then can one vouch for the other's bits."""
    keys = (*KIND_KEYS, "taichi", "numpy", "arithmetic")
    return all(a.get(k) is not None and a.get(k) == b.get(k) for k in keys)
