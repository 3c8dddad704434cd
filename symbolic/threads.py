"""One process-wide lock for CasADi's symbolic core.

CasADi's symbolic core (building SX/MX expressions, ``casadi.hessian``, creating
Functions, and the evaluation of Functions from Python) is not thread-safe: two
threads building expressions at once can abort the whole process ("Fatal Python
error: Aborted", "malloc(): unaligned fastbin chunk detected"). Processes are safe.

mascot's own code is single-threaded; the places where it can run in several threads
of one process are the dask tasks of :mod:`mascot.sweep` (a worker started with
``--nthreads 2`` or more, or a ``LocalCluster(processes=False)``). Each such task holds
:data:`casadi_lock` for all of its CasADi work, so tasks in threads of one process run
their symbolic work one at a time; separate worker processes still run in parallel.

A user who calls mascot's library functions from threads of their own holds the same
lock::

    from .threads import casadi_lock
    with casadi_lock:
        report = check_design(design)

The lock is reentrant, so code holding it may call code that takes it again.
"""

from __future__ import annotations

import threading

__all__ = ["casadi_lock"]

#: The process-wide reentrant lock around CasADi work (see the module docstring).
casadi_lock = threading.RLock()
