"""The compiled closed-loop simulator as a simulation backend (``mascot simulate --backend c``).

:func:`simulate_c` builds (or takes from the cache, :func:`.build_cache.cached_build`) the
generated ``mascot_sim`` of the design's structure, runs it on the design's runtime
inputs (initial states and plant-only parameters, :mod:`.runtime_inputs`, ``-i``) with the
step, output spacing and number of samples of the Python RK4 backend, reads the raw
trajectory it writes (:func:`.raw_trajectory.read_raw`; layout in ``templates/simulator.c`` and
``docs/codegen.md``: per sample t, w and the controls u, which the simulator computes
with the generated controllers) and converts it into the same
:class:`~mascot.simulate.trajectory.SimulationResult` as :func:`mascot.simulate.simulation.simulate`:
the samples are cut before the first non-finite or over-limit one with the same
rules, and y, y^d, z^1 are evaluated from w with the closed loop's ``outputs``
Function, so metrics, figures and ``trajectory.npz`` are produced by the same code for
both backends.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from mascot.kernel.errors import DesignError, UsageError
from mascot.simulate.output_grid import sample_grid
from ..simulation import TOLERANCES, agent_of, bad_sample_message, finish_result
from ..trajectory import SimulationResult
from .raw_trajectory import DEFAULT_SIGNALS, RawBlock, RawRun
from .simulator_process import SimulatorProcess, run_simulator, simulator_command

__all__ = ["METHODS", "ADAPTIVE", "adaptive_options", "default_threads", "THREADS_MIN_AGENTS", "SIGNALS_ONLY",
           "StartedRun",
           "start_c", "simulate_c"]

#: Methods of the compiled simulator: the fixed-step RK4 of the CasADi backend, an
#: adaptive Dormand-Prince 5(4) (templates/dormand_prince.h: scipy RK45's error control) and
#: the adaptive Rosenbrock method Rodas5P (templates/rosenbrock_*.h, sparse_lu.h: the sparse closed-loop
#: Jacobian, the same error control; chosen by measurement, docs/codegen.md), the two switched on stiffness
#: (``auto``, templates/auto_switch.h) and Verner's 6(5) pair for tight tolerances (``vern6``, templates/verner.h).
METHODS = ("rk4", "rk45", "rodas5p", "auto", "vern6")
#: The adaptive methods (they take ``rtol`` and ``atol``; ``step`` only sets the output grid).
ADAPTIVE = ("rk45", "rodas5p", "auto", "vern6")
#: From this many agents a run alone evaluates the agents on every core (``mascot_sim -t``, a build with
#: OpenMP). Measured on the quadrotor ring at 2 threads against 1 (BENCHMARKS.md "Both cores"): 0.86x at
#: 20 agents, 1.08x at 50, 1.27x at 100, 1.44x at 200, 1.6-2.0x at 1000.
THREADS_MIN_AGENTS = 100
#: At most this many threads (a run's agents are shared out statically; more threads, more barriers).
THREADS_MAX = 8


def default_threads(n_agents: int) -> int:
    """The threads of a compiled run that has the machine to itself (:data:`THREADS_MIN_AGENTS`).

    ``$MASCOT_THREADS`` (a whole number >= 1) overrides the rule; a build without OpenMP has one.
    The results are the same bits for any number (templates/simulator.c, ``-t``).
    """
    import os

    from mascot.codegen.toolchain import openmp_flag

    env = os.environ.get("MASCOT_THREADS", "").strip()
    if env:
        if not env.isdigit() or not 1 <= int(env) <= 64:
            raise UsageError(f"expected a whole number of threads from 1 to 64, found {env!r}", option="MASCOT_THREADS")
        want = int(env)
    elif n_agents < THREADS_MIN_AGENTS:
        return 1
    else:
        want = min(os.cpu_count() or 1, THREADS_MAX)
    return want if want == 1 or openmp_flag() else 1


def adaptive_options(method: str, rtol: float = TOLERANCES["rtol"], atol: float = TOLERANCES["atol"]) -> dict:
    """The keyword arguments of :func:`run_simulator` for ``method``: rtol, atol and method when it is adaptive, else none."""
    return {"rtol": rtol, "atol": atol, "method": method} if method in ADAPTIVE else {}


#: The record of a run without its states (``simulate_c(states=False)``): what metrics and figures read.
SIGNALS_ONLY = ("u", "y", "yd", "z1")


def _rows(block, K: int, tail: tuple[int, ...]):
    """The first K samples of a block, each of shape ``tail``: a file-backed block stays one (nothing is read)."""
    return block.head(K, tail) if isinstance(block, RawBlock) else block[:K].reshape(K, *tail)


def _signals_result(design, loop, raw: RawRun, interrupted: bool, *, output_step: float, state_limit: float,
                    method: str, step: float, start: float, states_every: int | None = None) -> SimulationResult:
    """The :class:`SimulationResult` of a run recorded with :data:`SIGNALS_ONLY` (w with no columns).

    y, z¹ and u stay as the raw run holds them: read from its file on demand when it was read
    lazily (:class:`~.raw_trajectory.RawBlock`); y^d (K × m) is read. With ``states_every`` the
    states the run wrote at samples 0, k, 2k, ... and the last become ``audit_samples``.

    A run stopped at a bad sample (status 1) ends before it, and its message names the
    component and value the simulator reported, as :func:`~mascot.simulate.simulation.finish_result`
    words them from w.
    """
    N, m = len(design.agents), design.system.dim
    K = raw.t.size
    diverged, diverged_at, agent, message = False, None, None, ""
    if raw.status == 1 and K > 0:
        K -= 1
        diverged, diverged_at = True, K * output_step
        if raw.bad is not None:
            comp, value = raw.bad
            agent = agent_of(loop, comp)
            message = bad_sample_message(comp, value, diverged_at, state_limit, loop)
    elif raw.status == 3:
        diverged, diverged_at = True, K * output_step
        message = "mascot_sim: evaluation error"
    audit = None
    if raw.states is not None and raw.states.w is not None and states_every:
        # w at samples 0, k, 2k, ... and the last planned one; a run cut short keeps those before its cut
        keep = np.rint(raw.states.t / output_step).astype(np.int64) < K
        audit = (raw.states.t[keep].copy(), raw.states.w[keep].copy(), (int(states_every), K))
    res = SimulationResult(t=np.arange(K) * output_step, w=np.zeros((K, 0)), y=_rows(raw.y, K, (N, m)),
                           yd=np.asarray(_rows(raw.yd, K, (m,))), z1=_rows(raw.z1, K, (N, m)),
                           u=_rows(raw.u, K, (N, design.system.inputs)),
                           diverged=diverged, diverged_at=diverged_at, diverged_agent=agent, method=method,
                           step=float(step if method == "rk4" else output_step), steps=raw.steps,
                           wall_time=time.perf_counter() - start, interrupted=interrupted, output_step=output_step,
                           message=message)
    return replace(res, evaluations=raw.evals, counts=dict(raw.counts), audit_samples=audit)


class StartedRun:
    """A compiled run started ahead (:func:`start_c`): its temporary folder and process."""

    def __init__(self, design, t_final: float, step: float, *, project: Path, output_step: float | None,
                 method: str, state_limit: float, rtol: float, atol: float, states: bool = True,
                 threads: int = 1, states_every: int | None = None) -> None:
        from .runtime_inputs import runtime_inputs, write_inputs

        self.output_step, self.every, self.samples = sample_grid(t_final, step, output_step)
        self.key = (t_final, step, output_step, method, state_limit, bool(states), states_every)
        self.project = Path(project)
        self.start = time.perf_counter()
        self._tmp = tempfile.TemporaryDirectory(prefix="mascot-csim-")
        tmp = Path(self._tmp.name)
        inputs = write_inputs(tmp / "inputs.bin", runtime_inputs(design))
        tol = adaptive_options(method, rtol, atol)
        signals = DEFAULT_SIGNALS if states else SIGNALS_ONLY
        cmd = simulator_command(project / "mascot_sim", tmp / "traj.bin", step, self.every, self.samples, state_limit,
                       max(1, 5000 // self.every), tol.get("rtol"), tol.get("atol"), inputs, method, signals,
                       threads, states_every)
        shape = (len(design.agents), design.system.dim)
        self.process = SimulatorProcess(cmd, tmp / "traj.bin", shape, states_every is not None)

    def running(self) -> bool:
        """Whether the run's process has not ended yet."""
        return self.process.running()

    def wait(self, progress: Callable[[float], None] | None, lazy: bool = False) -> tuple[RawRun, bool]:
        """The run, once it has ended; ``lazy``: its blocks read from the file, which they then keep."""
        try:
            raw = self.process.wait(progress, self._tmp if lazy else None)
            if lazy:
                self._tmp = None  # the blocks own the folder now
            return raw
        finally:
            self.close()

    def close(self) -> None:
        """Stop the process (if it still runs) and remove the temporary folder (unless a lazy run keeps it)."""
        self.process.terminate()
        if self._tmp is not None:
            self._tmp.cleanup()


def start_c(design, t_final: float, step: float, *, project: Path, output_step: float | None = None,
            method: str = "rk4", state_limit: float = 1e6, rtol: float = TOLERANCES["rtol"],
            atol: float = TOLERANCES["atol"], states: bool = True, threads: int = 1,
            states_every: int | None = None) -> StartedRun:
    """Start the compiled run of :func:`simulate_c` now; pass the handle as its ``started`` to finish it.

    The caller must :meth:`StartedRun.close` a handle it does not finish (``try``/``finally``). A run
    started ahead shares the machine with the caller's, so ``threads`` defaults to 1. ``states_every``:
    as :func:`simulate_c`'s (given to both calls).
    """
    if method not in METHODS:
        raise UsageError(f"unknown method {method!r} for the c backend, expected one of {', '.join(METHODS)}",
                         option="--method")
    _check_states_every(states, states_every)
    return StartedRun(design, t_final, step, project=project, output_step=output_step, method=method,
                      state_limit=state_limit, rtol=rtol, atol=atol, states=states, threads=threads,
                      states_every=states_every)


def _check_states_every(states: bool, states_every: int | None) -> None:
    if states_every is not None and (states or int(states_every) < 1):
        raise ValueError("simulate_c: states_every (>= 1) is for a run without its states")


def simulate_c(design, t_final: float, step: float, *, variant: str | None = None, observer: bool = True,
               network: bool = True, output_step: float | None = None, progress: Callable[[float], None] | None = None,
               state_limit: float = 1e6, loop=None, project: Path | None = None, method: str = "rk4",
               rtol: float = TOLERANCES["rtol"], atol: float = TOLERANCES["atol"],
               started: StartedRun | None = None, states: bool = True,
               threads: int | None = None, states_every: int | None = None) -> SimulationResult:
    """Simulate ``design`` with the compiled simulator; the result of :func:`mascot.simulate.simulation.simulate`.

    ``method`` ``"rk4"`` (fixed step ``step``, as the CasADi backend), ``"rk45"``
    (adaptive Dormand-Prince), ``"rodas5p"`` (adaptive Rosenbrock with the sparse
    closed-loop Jacobian), ``"auto"`` (the two, switched on stiffness) or ``"vern6"`` (Verner's 6(5) pair with its
    6th-order interpolant), the adaptive ones with ``rtol``, ``atol`` (``step`` then only sets the grid).
    ``loop`` (optional): the ClosedLoop of the same options, for the signals; built if not given.
    ``project`` (optional): a built project folder of the same options and structure
    (default: the cache's); it runs on ``design``'s own initial states and plant-only
    parameters, whatever defaults the project was generated with.
    ``started`` (optional): the same run started ahead by :func:`start_c` (then only waited for).
    ``states`` False: the simulator writes only u, y, y^d and z¹ (:data:`SIGNALS_ONLY`), the
    result's w has no columns, its y, z¹ and u are read from the run's file on demand
    (:class:`~.raw_trajectory.RawBlock`: the 1000-agent ring over 20 s holds 1.44 GB of them;
    the file is removed when they are dropped), and a run that stops at a bad sample is cut there with the
    component and value the simulator reports (the rule of the full-state path).
    ``threads``: the agents on that many threads (default :func:`default_threads`; the same bits for any).
    ``states_every`` (k, with ``states`` False): the simulator also writes w at sample 0, every k-th and the
    last planned one (``mascot_sim -a``), the result's ``audit_samples``: what the Lyapunov audit of a run
    too long to hold its states evaluates (:func:`mascot.simulate.lyapunov_audit.audit_stride`).
    """
    from mascot.symbolic.closed_loop import build_closed_loop
    from .build_cache import cached_build
    from .runtime_inputs import runtime_inputs, write_inputs

    if method not in METHODS:
        raise UsageError(f"unknown method {method!r} for the c backend, expected one of {', '.join(METHODS)}", option="--method")
    _check_states_every(states, states_every)
    if started is not None:
        if started.key != (t_final, step, output_step, method, state_limit, bool(states), states_every) or \
                (project is not None and Path(project) != started.project):
            started.close()
            raise ValueError("simulate_c: the started run has other options than this call")
        if loop is None:
            loop = build_closed_loop(design, variant, observer=observer, network=network)
        output_step, start = started.output_step, started.start
        raw, interrupted = started.wait(progress, lazy=not states)
    else:
        output_step, every, samples = sample_grid(t_final, step, output_step)
        start = time.perf_counter()
        if project is None:
            project = cached_build(design, variant=variant, observer=observer, network=network)
        if loop is None:
            loop = build_closed_loop(design, variant, observer=observer, network=network)
        used_threads = default_threads(len(design.agents)) if threads is None else int(threads)
        folder = tempfile.TemporaryDirectory(prefix="mascot-csim-")
        try:  # a signals-only run is read lazily: its blocks keep the folder (its file) until they are dropped
            tmp = folder.name
            tol = adaptive_options(method, rtol, atol)
            inputs = write_inputs(Path(tmp) / "inputs.bin", runtime_inputs(design))
            raw, interrupted = run_simulator(project / "mascot_sim", Path(tmp) / "traj.bin", step, every, samples,
                                             state_limit, progress, max(1, 5000 // every), inputs=inputs,
                                             signals=None if states else SIGNALS_ONLY,
                                             shape=(len(design.agents), design.system.dim),
                                             threads=used_threads, owner=None if states else folder,
                                             states_every=states_every, **tol)
        except BaseException:
            folder.cleanup()
            raise
        if states:
            folder.cleanup()
    if not states:
        return _signals_result(design, loop, raw, interrupted, output_step=output_step, state_limit=state_limit,
                               method=method, step=step, start=start, states_every=states_every)
    W = raw.w
    if W.shape[1] != loop.size:
        raise DesignError(f"the simulator's state has {W.shape[1]} values, the closed loop {loop.size}")
    nu = len(loop.layout) * design.system.inputs
    if raw.u is not None and raw.u.shape[1] != nu:
        raise DesignError(f"the simulator writes {raw.u.shape[1]} controls per sample, the closed loop has {nu}")
    diverged, diverged_at, agent, message = False, None, None, ""
    if raw.status == 3:
        diverged, diverged_at = True, W.shape[0] * output_step
        message = "mascot_sim: evaluation error"
    res = finish_result(loop, W, output_step=output_step, state_limit=state_limit, diverged=diverged,
                        diverged_at=diverged_at, agent=agent, message=message, method=method, step=step,
                        steps=raw.steps, start=start, interrupted=interrupted, U=raw.u)
    return replace(res, evaluations=raw.evals, counts=dict(raw.counts))
