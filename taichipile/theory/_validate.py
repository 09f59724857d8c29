"""Argument checks shared by the theory modules: each raises ValueError naming the argument,
its value and the allowed range."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

PHI_RANGE = "(0, pi/4)"


def number(name: str, value: Any, rng: str = "(-inf, inf)") -> float:
    """``value`` as a finite float, or ValueError naming ``name`` and the allowed range."""
    msg = f"{name}={value!r} is invalid: expected a finite number in {rng}"
    if isinstance(value, bool):
        raise ValueError(msg)
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(msg) from None
    if not math.isfinite(x):
        raise ValueError(msg)
    return x


def phi(value: Any, name: str = "phi") -> float:
    """An angle of repose in radians, strictly inside (0, pi/4)."""
    rng = f"{PHI_RANGE} radians"
    x = number(name, value, rng)
    if not 0.0 < x < math.pi / 4:
        raise ValueError(
            f"{name}={value!r} is out of range: allowed range is {rng} "
            f"(0 < {name} < {math.pi / 4:.6f})"
        )
    return x


def positive(name: str, value: Any) -> float:
    x = number(name, value, "(0, inf)")
    if x <= 0.0:
        raise ValueError(f"{name}={value!r} is out of range: allowed range is (0, inf)")
    return x


def in_open(name: str, value: Any, lo: float, hi: float, text: str | None = None) -> float:
    rng = text or f"({lo!r}, {hi!r})"
    x = number(name, value, rng)
    if not lo < x < hi:
        raise ValueError(f"{name}={value!r} is out of range: allowed range is {rng}")
    return x


def at_least(name: str, value: Any, lo: float) -> float:
    x = number(name, value, f"[{lo!r}, inf)")
    if x < lo:
        raise ValueError(f"{name}={value!r} is out of range: allowed range is [{lo!r}, inf)")
    return x


def finite_array(name: str, values: Any, *, min_len: int = 1) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    if a.ndim != 1 or a.size < min_len:
        raise ValueError(f"{name} must be a 1-d array of at least {min_len} numbers")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains non-finite values: every entry must be finite")
    return a


def s_values(name: str, S: Any) -> np.ndarray:
    """Scaling-variable values, each in [0, 1]."""
    a = np.asarray(S, dtype=float)
    if not np.all(np.isfinite(a)) or np.any(a < 0.0) or np.any(a > 1.0):
        raise ValueError(f"{name}={S!r} is out of range: allowed range is [0, 1]")
    return a
