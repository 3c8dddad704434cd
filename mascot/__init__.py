"""mascot: design and verification of distributed adaptive NN / HODO consensus controllers.

The front package: the ``mascot`` command line (:mod:`mascot.cli`) and design-file
loading (:mod:`mascot.schema`, :mod:`mascot.loader`, :mod:`mascot.design`). The
layers live beside it: :mod:`mascot.symbolic` (CasADi laws), :mod:`mascot.verify`
(Lemma 4, Lyapunov equations, Theorem 1), :mod:`mascot.codegen`, :mod:`mascot.reports`.
"""

from .design import Design
from .errors import DesignError, MascotError, SolverError
from .loader import load_design, loads_design

__version__ = "0.1.0"

__all__ = ["Design", "DesignError", "MascotError", "SolverError", "load_design", "loads_design", "__version__"]
