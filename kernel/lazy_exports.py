"""The one way every mascot package shows its face: names re-exported, modules imported on first use.

Each package ``__init__`` lists its public names and the module that defines each in
``_EXPORTS`` and calls :func:`lazy_exports`; ``from mascot.verify import check_design``
then imports :mod:`mascot.verify.check` only when asked, so importing one module of a
package (``mascot.symbolic.laws``) or the command line (``mascot --help``) does not
load every other one (PEP 562).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(package: str, exports: dict[str, str]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for the package ``package``.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    exports : dict
        Public name -> the module defining it, relative to ``package`` (``".loader"``) or
        absolute.

    Examples
    --------
    >>> getattr_, dir_ = lazy_exports("mascot.design", {"load_design": ".loader"})
    >>> getattr_("load_design").__name__
    'load_design'
    >>> "load_design" in dir_()
    True
    """

    def __getattr__(name: str) -> Any:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(module, package), name)

    def __dir__() -> list[str]:
        return sorted(exports)

    return __getattr__, __dir__
