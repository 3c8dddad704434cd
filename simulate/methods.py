"""The integration methods of each simulation backend."""

from __future__ import annotations

__all__ = ["PYTHON_METHODS", "C_METHODS"]

#: The CasADi backend: fixed-step RK4, CVODES (CasADi's SUNDIALS), scipy's BDF.
PYTHON_METHODS = ("rk4", "cvodes", "bdf")
#: The compiled simulator: fixed-step RK4, adaptive Dormand-Prince 5(4), adaptive Rosenbrock Rodas5P.
C_METHODS = ("rk4", "rk45", "rodas5p")
