"""What a simulation run costs, estimated from the design and the run's options before it starts.

The design file alone does not say what a command will hold: ``mascot check`` integrates
nothing, and ``mascot simulate`` records the closed-loop state w only for the run it stores
or audits. :func:`recorded_values` counts the values a run keeps per sample, and
:func:`check_runs` refuses, before any work, the runs a command would start when their
steps, their arithmetic or what they keep exceed the limits of :mod:`mascot.kernel.limits`.
"""

from __future__ import annotations

from collections.abc import Sequence

import math

from mascot.kernel.errors import DesignError, UsageError
from mascot.kernel.limits import MAX_TRAJECTORY_BYTES, check_run_size

from .output_grid import output_step_for, sample_grid

__all__ = ["signal_values", "recorded_values", "check_runs", "fits", "largest_fit"]


def signal_values(design) -> int:
    """Values of one sample without w: t, y (N m), y^d (m), z¹ (N m) and u (N s).

    >>> class S: dim, inputs = 3, 3
    >>> class D: system, agents = S(), [None] * 4
    >>> signal_values(D())  # the paper example: 1 + 12 + 3 + 12 + 12
    40
    """
    N, m = len(design.agents), design.system.dim
    s = design.system.inputs if design.system.inputs is not None else m
    return 1 + N * m + m + N * m + N * s


def recorded_values(design, states: bool) -> int:
    """Values a run keeps per sample: the signals, and every closed-loop state when ``states``."""
    return signal_values(design) + (design.state_size if states else 0)


def check_runs(design, t_final: float, step: float, output_step: float | None, states: Sequence[bool], *,
               key: str = "simulation.t_final", option: str | None = None, hint: str | None = None) -> None:
    """Refuse the runs a command would start (one per entry of ``states``) when they exceed the limits.

    Parameters
    ----------
    design : Design
    t_final, step : float
        Horizon and integration step of every run, s.
    output_step : float, optional
        Sample spacing, s (None: :func:`~.output_grid.output_step_for`).
    states : sequence of bool
        Per run held at once: whether it records the closed-loop state w at every sample.
    key, option : str
        The design key, or the command-line option, the refusal names.
    hint : str, optional
        What the user can change, appended to the refusal of what the runs would hold.

    Raises
    ------
    DesignError or UsageError
        Steps, state-steps or the memory of the recorded samples beyond
        :data:`~mascot.kernel.limits.MAX_STEPS`, :data:`~mascot.kernel.limits.MAX_STATE_STEPS`
        or :data:`~mascot.kernel.limits.MAX_TRAJECTORY_BYTES`.
    """
    if output_step is None:
        output_step = output_step_for(t_final, step)
    samples = sample_grid(t_final, step, output_step)[2] + 1
    values = sum(recorded_values(design, bool(s)) for s in states)
    check_run_size(design.state_size, t_final, step, output_step, samples=samples, recorded=values, key=key,
                   option=option, hint=hint)


def fits(design, t_final: float, step: float, output_step: float | None, states: Sequence[bool]) -> bool:
    """Whether :func:`check_runs` accepts these runs."""
    try:
        check_runs(design, t_final, step, output_step, states)
    except (DesignError, UsageError):
        return False
    return True


def largest_fit(design, t_final: float, step: float, output_step: float, states: Sequence[bool]) -> tuple[float, float]:
    """What would make the kept samples fit: (the longest horizon at ``output_step``, the
    shortest sample spacing, a multiple of ``step``, over ``t_final``).

    Only the memory of the samples is considered (steps and state-steps do not depend
    on the sample spacing).

    >>> class S: dim, inputs = 3, 3
    >>> class D: system, agents, state_size = S(), [None] * 1000, 36000
    >>> T, dt = largest_fit(D(), 20.0, 1e-4, 1e-3, [True, False])  # 9004 + 36000 + 9004 values a sample
    >>> round(T, 9), round(dt, 9)  # 4 GiB / (8 x 54008) = 9940 samples; 20 / 9939 = 20.1 steps of 1e-4
    (9.939, 0.0021)
    """
    values = sum(recorded_values(design, bool(s)) for s in states)
    samples = max(1, MAX_TRAJECTORY_BYTES // (8 * values))  # t = 0 included
    longest = (samples - 1) * output_step
    every = max(1, math.ceil(t_final / max(samples - 1, 1) / step - 1e-9))
    return float(longest), float(every * step)
