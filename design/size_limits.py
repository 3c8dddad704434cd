"""The limits on what a design may ask for (docs/design-format.md, "Limits").

A design beyond them is refused with a :class:`~mascot.kernel.errors.DesignError` before
anything of that size is built; the limits of a run (steps, state-steps, samples) are
in :mod:`mascot.kernel.limits`.
"""

from __future__ import annotations

from mascot.kernel.limits import MAX_STEPS

__all__ = ["MAX_FILE_BYTES", "MAX_AGENTS", "MAX_ORDER", "MAX_DIM", "MAX_OBSERVER_ORDER", "MAX_RULES", "MAX_STATE",
           "MAX_STEPS"]

#: Design files larger than this are refused before parsing.
MAX_FILE_BYTES = 5_000_000
#: N, ``system.agents`` (the N x N adjacency of Lemma 4 is dense; 5 MB hold at most ~1,580 rows).
MAX_AGENTS = 1_000
#: n, ``system.order``.
MAX_ORDER = 50
#: m and s, ``system.dim`` and ``system.inputs``.
MAX_DIM = 100
#: r, ``observer.order`` (Q^q of (15) is m r x m r).
MAX_OBSERVER_ORDER = 10
#: ι, the number of RBF centres (rules) of ``network.centers``.
MAX_RULES = 1_000
#: The closed loop's state size, N (n m + observer r m + network ι m + filters (n - 1) m).
MAX_STATE = 100_000
#: Integration steps of ``[simulation]``, t_final / step.
