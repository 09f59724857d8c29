"""Every docstring example in the library runs (the modules that import no optional extra)."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import taichipile

MODULES = sorted(m.name for m in pkgutil.walk_packages(taichipile.__path__, prefix="taichipile."))


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    try:
        module = importlib.import_module(name)
    except ImportError as e:  # an optional extra that is not installed
        pytest.skip(f"{name}: {e}")
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"
