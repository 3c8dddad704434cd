"""The output sampling rule shared by every command that simulates."""

from __future__ import annotations

import math

from .trajectory import DEFAULT_OUTPUT_STEP

__all__ = ["output_step_for"]


def output_step_for(t_final: float, step: float) -> float:
    """The sample spacing: the largest multiple of ``step`` not above 1e-3 s (and t_final), at least ``step``.

    Examples
    --------
    >>> output_step_for(20.0, 1e-4)  # every 10th step of the paper's 1e-4 s
    0.001
    >>> output_step_for(20.0, 0.01)  # a step above 1e-3 s: every step
    0.01
    """
    every = max(1, math.floor(min(DEFAULT_OUTPUT_STEP, t_final) / step + 1e-9))
    return every * step
