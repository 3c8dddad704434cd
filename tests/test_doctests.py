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

_PACKAGES = ["mascot", "mascot.design", "mascot.symbolic", "mascot.verify", "mascot.verify.synth",
             "mascot.simulate", "mascot.codegen", "mascot.sweep", "mascot.reports"]


def _modules() -> list[str]:
    names = set(_PACKAGES)
    for pkg in _PACKAGES:
        for info in pkgutil.iter_modules(importlib.import_module(pkg).__path__, pkg + "."):
            if not info.ispkg and info.name != "mascot.__main__":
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
