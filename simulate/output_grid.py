"""The output sampling rule shared by every command that simulates."""

from __future__ import annotations

import math

from mascot.kernel.errors import UsageError
from .trajectory import DEFAULT_OUTPUT_STEP

__all__ = ["output_step_for", "sample_grid"]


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


def sample_grid(t_final: float, step: float, output_step: float | None) -> tuple[float, int, int]:
    """Validate the times; return (output_step, steps per sample, number of samples after t = 0).

    Every backend samples on this grid: sample k at k * output_step, output_step a whole
    number of steps (default :data:`~.trajectory.DEFAULT_OUTPUT_STEP` or the step).
    """
    for key, v in (("t_final", t_final), ("step", step)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise UsageError(f"must be a finite number > 0, found {v!r}", option=key)
    if step > t_final:
        raise UsageError(f"{step} is longer than t_final = {t_final}", option="step")
    if output_step is None:
        output_step = max(DEFAULT_OUTPUT_STEP, step)
    if not (math.isfinite(output_step) and output_step > 0):
        raise UsageError(f"must be a finite number > 0, found {output_step!r}", option="output_step")
    every = round(output_step / step)
    if every < 1 or abs(every * step - output_step) > 1e-9 * output_step:
        raise UsageError(f"{output_step} is not a multiple of the step {step}", option="output_step")
    samples = math.floor(t_final / output_step + 1e-9)
    if samples < 1:
        raise UsageError(f"{output_step} is longer than t_final = {t_final}", option="output_step")
    return float(output_step), every, samples
