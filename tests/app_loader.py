"""Load a script of ``apps/`` as a module (they are scripts, not a package), for the
tests that call their functions directly."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

APPS = Path(__file__).parent.parent / "apps"


def load_app(name: str) -> ModuleType:
    """``apps/NAME.py`` as a fresh module."""
    spec = importlib.util.spec_from_file_location(f"{name}_app", APPS / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
