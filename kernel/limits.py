"""What a request costs, estimated before any work, and the limits mascot enforces.

A design file can ask for more than this machine can do (a horizon of 1e5 s at the
paper's step, 8,000 RBF centres, thousands of faults on 1000 agents); so can the
command line (``--t-final 1e12``, ``--step 1e-12``). Every command estimates the work
and the memory of what it is asked, from the design and the options together, and
refuses, naming the key or the option and the estimate, what would not finish here.
The limits (documented in docs/limits.md):

* :data:`MAX_STEPS` integration steps of a run (fixed-step RK4: t_final / step);
* :data:`MAX_STATE_STEPS` state-steps (steps x closed-loop states: the arithmetic of
  one run grows with both);
* :data:`MAX_TRAJECTORY_BYTES` for the samples a command's runs keep (samples x recorded
  values x 8 bytes: every state only for a run that stores or audits them);
* :data:`MAX_TOPOLOGY_BYTES` for the dense topologies ``check`` builds, one N x N
  matrix per distinct fault phase;
* :data:`MAX_MAGNITUDE` and :data:`MIN_POSITIVE`: the magnitudes of numbers the
  analysis can certify (a gain of 1e308 overflows Lemma 4 and Theorem 1's products);
  every number of a design keeps them (weights and pinning gains, model parameters and
  initial states included: 0 or 1e-12 ... 1e12 where the size matters);
* :data:`MAX_DERIVED` for a quantity computed from them before the analysis multiplies
  it further (λ̄ = λ_max(G Gᵀ) of a constant G).
"""

from __future__ import annotations

import math

from .errors import DesignError, UsageError

__all__ = ["MAX_STEPS", "MAX_STATE_STEPS", "MAX_TRAJECTORY_BYTES", "MAX_TOPOLOGY_BYTES", "MAX_MAGNITUDE",
           "MIN_POSITIVE", "MAX_DERIVED", "MAX_WORKERS_PER_CPU", "check_run_size", "check_topologies"]

#: Integration steps of one run (the paper example: 2e5).
MAX_STEPS = 100_000_000
#: Steps x closed-loop states of one run (the paper example: 2.9e7; 1000 agents for 1 s: 3.6e8).
MAX_STATE_STEPS = 20_000_000_000
#: Bytes of the samples a command's runs keep at once (``mascot simulate`` of the paper example: 59 MB).
MAX_TRAJECTORY_BYTES = 4 * 1024 ** 3
#: Bytes of the dense N x N topologies of the fault phases that ``check`` examines.
MAX_TOPOLOGY_BYTES = 2 * 1024 ** 3
#: Largest magnitude of a number in a design (gains, Q, time constants, weights, parameters).
MAX_MAGNITUDE = 1e12
#: Smallest positive number where a design asks for one (time constants, gains, inertias).
MIN_POSITIVE = 1e-12
#: Largest derived quantity the loader passes on (λ̄ = λ_max(G Gᵀ); the paper example: 53890): far below the
#: float range, so the products of Theorem 1 with numbers inside :data:`MAX_MAGNITUDE` stay finite.
MAX_DERIVED = 1e100
#: ``mascot sweep --workers`` at most this many worker processes per CPU.
MAX_WORKERS_PER_CPU = 4


def _fail(message: str, key: str, option: str | None) -> None:
    if option is not None:
        raise UsageError(message, option=option)
    raise DesignError(message, key=key)


def check_run_size(states: int, t_final: float, step: float, output_step: float | None = None, *,
                   samples: int | None = None, recorded: int | None = None, key: str = "simulation.t_final",
                   option: str | None = None, hint: str | None = None) -> None:
    """Refuse a run whose steps, arithmetic or recorded samples exceed the limits.

    Parameters
    ----------
    states : int
        Size of the closed-loop state.
    t_final, step : float
        Horizon and integration step, s.
    output_step : float, optional
        Sample spacing, s (default: the commands' rule, about 1e-3 s and at least ``step``).
    samples : int, optional
        Samples of the run, t = 0 included (default: from ``t_final`` and ``output_step``).
    recorded : int, optional
        Values the run keeps per sample, all runs held at once together (default
        ``states``: every state at every sample; :func:`mascot.simulate.run_size.check_runs`
        counts what a command's runs really keep).
    key : str
        The design key to name (when the values come from the design file).
    option : str, optional
        The command-line option to name instead (when they come from the command line).
    hint : str, optional
        What to change, appended to the refusal of the recorded samples.

    Raises
    ------
    DesignError or UsageError
        With the estimate and the limit.

    Examples
    --------
    >>> check_run_size(144, 20.0, 1e-4, 1e-3)  # the paper example: 2e5 steps, 23 MB
    >>> check_run_size(144, 1e12, 1e-4, 1e-3, option="--t-final")
    Traceback (most recent call last):
    ...
    mascot.kernel.errors.UsageError: --t-final: 1e+16 integration steps (t_final / step), at most 1e+08
    """
    steps = t_final / step
    if output_step is None:
        output_step = max(step, min(1e-3, t_final))
    if not steps <= MAX_STEPS:
        _fail(f"{steps:.3g} integration steps (t_final / step), at most {MAX_STEPS:.0e}", key, option)
    if not steps * states <= MAX_STATE_STEPS:
        _fail(f"{steps:.3g} steps x {states} states = {steps * states:.3g} state-steps, at most "
              f"{MAX_STATE_STEPS:.0e} (a shorter horizon, a longer step or fewer agents)", key, option)
    if samples is None:
        samples = math.floor(t_final / output_step + 1e-9) + 1
    values = states if recorded is None else recorded
    size = samples * values * 8
    if not size <= MAX_TRAJECTORY_BYTES:
        _fail(f"the samples the runs keep would take {size / 1024 ** 3:.3g} GiB ({samples} samples x {values} "
              f"values x 8 bytes), at most {MAX_TRAJECTORY_BYTES / 1024 ** 3:.3g} GiB" + (f"; {hint}" if hint else ""),
              key, option)


def check_topologies(phases: int, agents: int, key: str = "faults") -> None:
    """Refuse fault schedules whose distinct topologies would not fit in memory as dense N x N matrices.

    Examples
    --------
    >>> check_topologies(6000, 1000)
    Traceback (most recent call last):
    ...
    mascot.kernel.errors.DesignError: faults: 6000 distinct topologies of 1000 x 1000 need 44.7 GiB, at most 2 GiB
    """
    size = phases * agents * agents * 8
    if size > MAX_TOPOLOGY_BYTES:
        raise DesignError(f"{phases} distinct topologies of {agents} x {agents} need {size / 1024 ** 3:.3g} GiB, "
                          f"at most {MAX_TOPOLOGY_BYTES / 1024 ** 3:.3g} GiB", key=key)
