"""mascot: design and verification of distributed adaptive NN / HODO consensus controllers.

The front package: the ``mascot`` command line (:mod:`mascot.cli`) and design-file
loading (:mod:`mascot.schema`, :mod:`mascot.loader`, :mod:`mascot.design`). The
layers live beside it: :mod:`mascot.symbolic` (CasADi laws), :mod:`mascot.verify`
(Lemma 4, Lyapunov equations, Theorem 1), :mod:`mascot.codegen`, :mod:`mascot.reports`.
"""

from pathlib import Path as _Path

# The layer folders symbolic/, verify/, codegen/, reports/ sit beside this package in a
# source checkout and are installed as mascot.symbolic ... (setuptools package-dir).
# When this package is imported from a checkout rather than from an installation (for
# example `python -m pytest` run in the checkout after a non-editable install), let the
# subpackages resolve to the checkout's folders too, so that one tree is used throughout.
_root = _Path(__file__).resolve().parent.parent
if (_root / "pyproject.toml").is_file() and (_root / "symbolic" / "__init__.py").is_file():
    __path__.append(str(_root))  # noqa: F821 - __path__ is defined for packages

from .design import Design  # noqa: E402
from .errors import DesignError, MascotError, SolverError  # noqa: E402
from .loader import load_design, loads_design  # noqa: E402

__version__ = "0.1.0"

__all__ = ["Design", "DesignError", "MascotError", "SolverError", "load_design", "loads_design", "__version__"]
