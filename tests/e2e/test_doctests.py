"""The examples in docstrings run: every module of every layer through :mod:`doctest`.

Modules are imported by their installed names (``mascot.design.loader``), so relative
imports resolve as in use; a module without examples contributes none.
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import mascot

#: The layers (README, tests/test_layers.py); their subpackages are found below them.
_LAYERS = ["kernel", "design", "symbolic", "verify", "codegen", "simulate", "deploy", "sweep", "reports"]


def _modules() -> list[str]:
    names = {"mascot"} | {f"mascot.{layer}" for layer in _LAYERS}
    names |= {info.name for info in pkgutil.iter_modules(mascot.__path__, "mascot.") if info.name != "mascot.__main__"}
    for layer in _LAYERS:
        package = importlib.import_module(f"mascot.{layer}")
        for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
            if not info.name.endswith(".templates"):
                names.add(info.name)
    return sorted(names)


@pytest.mark.parametrize("name", _modules())
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"


def test_the_examples_exist():
    """At least the documented examples are found (a collector that finds none would pass above)."""
    finder = doctest.DocTestFinder()
    count = sum(len(t.examples) for n in _modules() for t in finder.find(importlib.import_module(n)))
    assert count >= 8, count
    assert mascot.__doc__ and ">>>" in mascot.__doc__
