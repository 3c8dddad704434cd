"""Simulating a :class:`~mascot.symbolic.closed_loop.ClosedLoop` and storing the result.

:func:`simulate` integrates ``rhs(t, w)`` from ``w0`` on a uniform output grid and
evaluates the loop's signals (y, y^d, z^1, u) on it. Three methods:

- ``"rk4"`` (default): classical RK4 with the fixed ``step``, run in chunks of
  ``chunk_steps`` steps; the steps of a chunk run inside one CasADi Function
  (:func:`~mascot.symbolic.integrators.rk4_chunk`), Python only loops over chunks;
- ``"cvodes"``: ``casadi.integrator`` with CVODES (BDF, Newton), reltol 1e-8,
  abstol 1e-10, one call per chunk of the output grid;
- ``"bdf"``: scipy's BDF (the method of ``solve_ivp(method="BDF")``) with the CasADi
  rhs and its exact Jacobian, rtol 1e-8, atol 1e-10, sampled by its dense output.

Between chunks the run stops cleanly, keeping every sample before the first bad one,
when a sample is not finite or ``max |w| > state_limit`` (default 1e6: far above any
state of a converging loop, far below overflow), when a solver fails (both marked
``diverged``), or on Ctrl-C (marked ``interrupted``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from .errors import DesignError
from .trajectory_io import load_npz, save_npz

__all__ = ["SimulationResult", "simulate", "save_npz", "load_npz", "METHODS", "DEFAULT_OUTPUT_STEP"]

METHODS = ("rk4", "cvodes", "bdf")
#: Default spacing of the output grid, s (the step itself when the step is longer).
DEFAULT_OUTPUT_STEP = 1e-3


@dataclass(frozen=True)
class SimulationResult:
    """Samples of one closed-loop run on the output grid.

    Attributes
    ----------
    t : ndarray (K,)
        Sample times, t[k] = k * output_step.
    w : ndarray (K, size)
        The closed-loop state (layout: ``ClosedLoop.layout``).
    y, z1 : ndarray (K, N, m)
        Outputs y_i = x_i^1 and consensus errors z_i^1 of (16).
    yd : ndarray (K, m)
        The leader's output y^d(t).
    u : ndarray (K, N, s)
        Control inputs u_i.
    diverged : bool
        A sample was not finite or beyond ``state_limit``, or the solver failed.
    diverged_at : float or None
        Time of the first bad sample (for a solver failure: the first output time the
        solver did not reach). ``t[-1]`` is the last good sample.
    diverged_agent : int or None
        The agent (1-based) whose state holds the first bad component, if any does.
    method : str
    step : float
        The RK4 step (for cvodes/bdf: the output step).
    steps : int
        Integration steps taken (RK4: whole chunks run; cvodes/bdf: the solver's steps).
    wall_time : float
        Seconds spent integrating and evaluating the signals.
    interrupted : bool
        The run was stopped by Ctrl-C; the result holds the samples before it.
    output_step : float
    message : str
        Why the run stopped early, empty otherwise.
    """

    t: np.ndarray
    w: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    z1: np.ndarray
    u: np.ndarray
    diverged: bool
    diverged_at: float | None
    diverged_agent: int | None
    method: str
    step: float
    steps: int
    wall_time: float
    interrupted: bool = False
    output_step: float = DEFAULT_OUTPUT_STEP
    message: str = ""


def _grid(t_final: float, step: float, output_step: float | None) -> tuple[float, int, int]:
    """Validate the times; return (output_step, every, number of output intervals)."""
    for key, v in (("t_final", t_final), ("step", step)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise DesignError(f"must be a finite number > 0, found {v!r}", key=key)
    if step > t_final:
        raise DesignError(f"step {step} is longer than t_final {t_final}", key="step")
    if output_step is None:
        output_step = DEFAULT_OUTPUT_STEP if step <= DEFAULT_OUTPUT_STEP else step
    if not (math.isfinite(output_step) and output_step > 0):
        raise DesignError(f"must be a finite number > 0, found {output_step!r}", key="output_step")
    every = round(output_step / step)
    if every < 1 or abs(every * step - output_step) > 1e-9 * output_step:
        raise DesignError(f"{output_step} is not a multiple of the step {step}", key="output_step")
    intervals = math.floor(t_final / output_step + 1e-9)
    if intervals < 1:
        raise DesignError(f"output_step {output_step} is longer than t_final {t_final}", key="output_step")
    return float(output_step), every, intervals


def _first_bad(W: np.ndarray, limit: float) -> tuple[int, int] | None:
    """(sample, component) of the first non-finite or over-limit sample of W (K, n)."""
    bad = ~np.isfinite(W) | (np.abs(W) > limit)
    rows = np.flatnonzero(bad.any(axis=1))
    if rows.size == 0:
        return None
    k = int(rows[0])
    nonfinite = np.flatnonzero(~np.isfinite(W[k]))
    comp = int(nonfinite[0]) if nonfinite.size else int(np.argmax(np.abs(W[k])))
    return k, comp


def _agent_of(layout, comp: int) -> int | None:
    for i, lay in enumerate(layout, start=1):
        slices = [lay.x, *lay.eta.values(), *lay.W.values(), *lay.alpha_bar.values()]
        if any(comp in range(*s.indices(comp + 1 if s.stop is None else max(s.stop, comp + 1))) for s in slices):
            return i
    return None


def simulate(loop, t_final: float, step: float, *, method: str = "rk4", output_step: float | None = None,
             progress: Callable[[float], None] | None = None, state_limit: float = 1e6,
             chunk_steps: int = 5000) -> SimulationResult:
    """Simulate ``loop`` on [0, t_final] and sample it every ``output_step``.

    Parameters
    ----------
    loop : ClosedLoop
    t_final, step : float
        Horizon and integration step, s (0 < step <= t_final). The horizon is cut to
        the last whole output step.
    method : {"rk4", "cvodes", "bdf"}
    output_step : float, optional
        Spacing of the samples, a multiple of ``step``. Default 1e-3 s (or ``step``
        when that is longer).
    progress : callable, optional
        Called with the simulated time after every chunk.
    state_limit : float
        A sample with ``max |w|`` above this counts as diverged.
    chunk_steps : int
        RK4 steps per chunk (rounded to whole output steps); cvodes/bdf use the same
        chunk length in time.

    Raises
    ------
    DesignError
        Invalid times or method.
    """
    from .sim_backends import run_bdf, run_cvodes, run_rk4

    if method not in METHODS:
        raise DesignError(f"unknown method {method!r}, expected one of {', '.join(METHODS)}", key="method")
    output_step, every, intervals = _grid(t_final, step, output_step)
    per_chunk = max(1, int(chunk_steps) // every)
    start = time.perf_counter()
    backend = {"rk4": run_rk4, "cvodes": run_cvodes, "bdf": run_bdf}[method]
    run = backend(loop, step, output_step, every, intervals, per_chunk, progress)

    W = np.concatenate([np.asarray(loop.w0, dtype=float).reshape(1, -1), *run.blocks], axis=0)
    diverged, diverged_at, agent, message = run.failed, run.failed_at, None, run.message
    bad = _first_bad(W, state_limit)
    if bad is not None:
        k, comp = bad
        diverged, diverged_at, agent = True, k * output_step, _agent_of(loop.layout, comp)
        message = f"w[{comp}] = {W[k, comp]:.6g} at t = {diverged_at:.6g} s (state_limit {state_limit:g})"
        W = W[:k]
    t = np.arange(W.shape[0]) * output_step
    y, yd, z1, u = _signals(loop, t, W)
    return SimulationResult(t=t, w=W, y=y, yd=yd, z1=z1, u=u, diverged=diverged, diverged_at=diverged_at,
                            diverged_agent=agent, method=method, step=float(step if method == "rk4" else output_step),
                            steps=run.steps, wall_time=time.perf_counter() - start, interrupted=run.interrupted,
                            output_step=output_step, message=message)


def _signals(loop, t: np.ndarray, W: np.ndarray):
    N = max(1, len(loop.layout))
    m = loop.signals.size1_out(1)
    s = loop.signals.size1_out(3) // N
    K = t.size
    if K == 0:
        return np.zeros((0, N, m)), np.zeros((0, m)), np.zeros((0, N, m)), np.zeros((0, N, s))
    out = loop.signals.map(K)(t.reshape(1, -1), W.T)
    y, yd, z1, u = (np.asarray(o.full() if hasattr(o, "full") else o, dtype=float).T for o in out)
    return y.reshape(K, N, m), yd.reshape(K, m), z1.reshape(K, N, m), u.reshape(K, N, s)


def with_wall_time(result: SimulationResult, wall_time: float) -> SimulationResult:
    """A copy of ``result`` with another ``wall_time`` (used by loaders)."""
    return replace(result, wall_time=float(wall_time))
