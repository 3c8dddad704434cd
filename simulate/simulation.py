"""Simulating a :class:`~mascot.symbolic.closed_loop.ClosedLoop`.

:func:`simulate` integrates ``rhs(t, w)`` from ``w0`` on a uniform output grid and
evaluates the loop's signals (y, y^d, z^1, u) on it with ``signals.map(K)``. Methods:

- ``"rk4"`` (default): classical RK4 with the fixed ``step``, run in chunks of
  ``chunk_steps`` steps; the steps of a chunk run inside one CasADi Function
  (:func:`~mascot.simulate.integrators.rk4_chunk`), Python only loops over chunks;
- ``"cvodes"``: ``casadi.integrator`` with CVODES, reltol 1e-8, abstol 1e-10, one
  call per chunk of the output grid;
- ``"bdf"``: scipy's BDF (the method of ``solve_ivp(method="BDF")``) with the CasADi
  rhs and its exact Jacobian, rtol 1e-8, atol 1e-10, sampled by its dense output.

Between chunks the run stops cleanly, keeping every sample before the first bad one,
when a sample is not finite or ``max |w| > state_limit`` (default 1e6: far above any
state of a converging loop, far below overflow) or the solver fails (both marked
``diverged``), and on Ctrl-C (marked ``interrupted``). Storage: :mod:`mascot.simulate.trajectory`.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from mascot.kernel.errors import UsageError
from .output_grid import sample_grid
from .trajectory import DEFAULT_OUTPUT_STEP, SimulationResult, load_npz, save_npz

__all__ = ["SimulationResult", "simulate", "save_npz", "load_npz", "METHODS", "DEFAULT_OUTPUT_STEP", "agent_of",
           "bad_sample_message", "state_name", "diverged_state", "finish_result", "TOLERANCES"]

#: The CasADi backend's methods: fixed-step RK4, CVODES (CasADi's SUNDIALS), scipy's BDF.
METHODS = ("rk4", "cvodes", "bdf")
#: The adaptive methods' default tolerances (cvodes and bdf here; the compiled simulator's adaptive methods too).
TOLERANCES = {"rtol": 1e-8, "atol": 1e-10}


@dataclass
class _Run:
    blocks: list = field(default_factory=list)  # arrays (k, size) of samples after w0
    steps: int = 0
    failed_at: float | None = None
    failed_comp: int | None = None
    message: str = ""
    interrupted: bool = False


def _first_bad(W: np.ndarray, limit: float) -> tuple[int, int] | None:
    """(sample, component) of the first non-finite or over-limit row of W (K, n)."""
    finite = np.isfinite(W)
    rows = np.flatnonzero((~finite | (np.abs(np.where(finite, W, 0.0)) > limit)).any(axis=1))
    if rows.size == 0:
        return None
    k = int(rows[0])
    nonfinite = np.flatnonzero(~finite[k])
    return k, int(nonfinite[0]) if nonfinite.size else int(np.argmax(np.abs(W[k])))


_SUPERSCRIPT = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")


def _locate(loop, comp: int) -> tuple[int, str] | None:
    """(agent from 1, its signal and component) of component ``comp`` of w; None outside every agent's block."""
    for i, lay in enumerate(loop.layout, start=1):
        m = (lay.alpha_bar[1].stop - lay.alpha_bar[1].start) if 1 in lay.alpha_bar else lay.x.stop - lay.x.start
        if lay.x.start <= comp < lay.x.stop:
            k = comp - lay.x.start
            return i, f"x{str(k // m + 1).translate(_SUPERSCRIPT)}[{k % m}]"
        for label, blocks in (("observer state η", lay.eta), ("network weights Ŵ", lay.W),
                              ("filter state ᾱ", lay.alpha_bar)):
            for q, sl in blocks.items():
                if sl.start <= comp < sl.stop:
                    return i, f"{label}{str(q).translate(_SUPERSCRIPT)}[{comp - sl.start}]"
        if lay.actuator is not None and lay.actuator.start <= comp < lay.actuator.stop:
            return i, f"actuator state[{comp - lay.actuator.start}]"
    return None


def state_name(loop, comp: int) -> str:
    """Component ``comp`` of the closed-loop state w as a reader names it: agent, signal, component.

    Components count from 0, as the report's "x_(q,j) is component j of x^q" does.

    >>> from mascot.design.loader import load_design
    >>> from mascot.symbolic.closed_loop import build_closed_loop
    >>> loop = build_closed_loop(load_design())
    >>> state_name(loop, 0), state_name(loop, 4)
    ('agent 1, x¹[0]', 'agent 1, x²[1]')
    """
    found = _locate(loop, comp)
    return f"closed-loop state {comp}" if found is None else f"agent {found[0]}, {found[1]}"


def bad_sample_message(comp: int, value: float, t: float, state_limit: float, loop=None) -> str:
    """Why a run stopped at its first bad sample (:func:`_first_bad`'s component and its value at time t).

    With ``loop`` the component is named (:func:`state_name`: agent, signal, component).
    """
    where = f"w[{comp}]" if loop is None else f"{state_name(loop, comp)} (w[{comp}])"
    return f"{where} = {value:.6g} at t = {t:.6g} s (state_limit {state_limit:g})"


def diverged_state(message: str) -> str | None:
    """The named state of a divergence message (:func:`bad_sample_message` with a loop), e.g. ``agent 5, x³[0]``.

    >>> diverged_state("agent 5, x³[0] (w[27]) = 2.1e+06 at t = 0.042 s (state_limit 1e+06)")
    'agent 5, x³[0]'
    >>> diverged_state("mascot_sim: evaluation error") is None
    True
    """
    found = re.match(r"(?:\w+: )?(agent \d+, [^()]+?) \(w\[\d+\]\)", message or "")
    return found.group(1) if found else None


def agent_of(loop, comp: int) -> int | None:
    """The agent (from 1) whose block of the closed-loop state holds component ``comp``; None if none does."""
    found = _locate(loop, comp)
    return None if found is None else found[0]


def simulate(loop, t_final: float, step: float, *, method: str = "rk4", output_step: float | None = None,
             progress: Callable[[float], None] | None = None, state_limit: float = 1e6,
             chunk_steps: int = 5000) -> SimulationResult:
    """Simulate ``loop`` on [0, t_final] and sample it every ``output_step``.

    Parameters
    ----------
    loop : ClosedLoop
    t_final, step : float
        Horizon and integration step, s, 0 < step <= t_final. The horizon is cut to
        the last whole output step.
    method : {"rk4", "cvodes", "bdf"}
    output_step : float, optional
        Spacing of the samples, a multiple of ``step``. Default 1e-3 s (``step`` when
        that is longer).
    progress : callable, optional
        Called with the simulated time after every chunk.
    state_limit : float
        A sample with ``max |w|`` above this counts as diverged.
    chunk_steps : int
        RK4 steps per chunk (rounded down to whole output steps, at least one);
        cvodes/bdf report progress and check divergence at the same times.

    Raises
    ------
    UsageError
        Invalid times (option ``t_final``, ``step``, ``output_step``) or method.
    """
    if method not in METHODS:
        raise UsageError(f"unknown method {method!r}, expected one of {', '.join(METHODS)}", option="method")
    output_step, every, samples = sample_grid(t_final, step, output_step)
    per_chunk = max(1, int(chunk_steps) // every)
    start = time.perf_counter()
    w0 = np.asarray(loop.w0, dtype=float).reshape(1, -1)
    backend = {"rk4": _run_rk4, "cvodes": _run_cvodes, "bdf": _run_bdf}[method]
    run = _Run()
    try:
        backend(run, loop, w0[0], step, output_step, every, samples, per_chunk, progress, state_limit)
    except KeyboardInterrupt:
        run.interrupted = True
    W = np.concatenate([w0, *run.blocks], axis=0)
    diverged, diverged_at, message = run.failed_at is not None, run.failed_at, run.message
    agent = None if run.failed_comp is None else agent_of(loop, run.failed_comp)
    return finish_result(loop, W, output_step=output_step, state_limit=state_limit, diverged=diverged,
                         diverged_at=diverged_at, agent=agent, message=message, method=method, step=step,
                         steps=run.steps, start=start, interrupted=run.interrupted)


def finish_result(loop, W: np.ndarray, *, output_step: float, state_limit: float, diverged: bool,
                  diverged_at: float | None, agent: int | None, message: str, method: str, step: float, steps: int,
                  start: float, interrupted: bool, U: np.ndarray | None = None) -> SimulationResult:
    """Cut ``W`` at its first non-finite or too large sample, add the signals, and wrap it up.

    Shared by every backend (the CasADi methods here and the compiled C simulator).
    ``U`` (K, N s), optional: u at the samples, computed by the backend (the compiled
    simulator does); then only y, y^d, z¹ are evaluated here (``loop.outputs``).
    """
    bad = _first_bad(W, state_limit)
    if bad is not None:
        k, comp = bad
        diverged, diverged_at, agent = True, k * output_step, agent_of(loop, comp)
        message = bad_sample_message(comp, W[k, comp], diverged_at, state_limit, loop)
        W = W[:k]
    t = np.arange(W.shape[0]) * output_step
    if U is not None and loop.outputs is not None:
        y, yd, z1, u = _outputs(loop, t, W, U[:W.shape[0]])
    else:
        y, yd, z1, u = _signals(loop, t, W)
    return SimulationResult(t=t, w=W, y=y, yd=yd, z1=z1, u=u, diverged=diverged, diverged_at=diverged_at,
                            diverged_agent=agent, method=method, step=float(step if method == "rk4" else output_step),
                            steps=steps, wall_time=time.perf_counter() - start, interrupted=interrupted,
                            output_step=output_step, message=message,
                            evaluations=4 * int(steps) if method == "rk4" else None)


def _take(run: _Run, block: np.ndarray, limit: float) -> bool:
    """Keep a chunk of samples; False when it holds a non-finite or too large one (stop there)."""
    run.blocks.append(block)
    return _first_bad(block, limit) is None


def _chunked(run: _Run, w: np.ndarray, samples: int, per_chunk: int, output_step: float, progress, limit: float,
             advance: Callable[[int, int, np.ndarray], np.ndarray | None]) -> None:
    """Advance ``w`` by chunks of ``per_chunk`` samples: ``advance(k, n, w)`` gives samples k+1 .. k+n
    (an (n, size) block) or None to stop; each block is kept (:func:`_take`) and progress reported."""
    k = 0
    while k < samples:
        n = min(per_chunk, samples - k)
        block = advance(k, n, w)
        if block is None:
            return
        k += n
        if not _take(run, block, limit):
            return
        w = block[-1]
        if progress is not None:
            progress(k * output_step)


def _run_rk4(run, loop, w, step, output_step, every, samples, per_chunk, progress, limit) -> None:
    from .integrators import rk4_chunk

    chunks: dict[int, object] = {}

    def advance(k: int, n: int, w: np.ndarray) -> np.ndarray:
        if n not in chunks:
            chunks[n] = rk4_chunk(loop.rhs, step, n * every, every)
        run.steps += n * every
        return np.asarray(chunks[n](k * output_step, w)[1]).T

    _chunked(run, w, samples, per_chunk, output_step, progress, limit, advance)


def _run_cvodes(run, loop, w, step, output_step, every, samples, per_chunk, progress, limit) -> None:
    import casadi as ca

    t, x, p = ca.MX.sym("t"), ca.MX.sym("w", loop.size), ca.MX.sym("t0")
    dae = {"t": t, "x": x, "p": p, "ode": loop.rhs(t + p, x)}
    opts = {"reltol": TOLERANCES["rtol"], "abstol": TOLERANCES["atol"], "max_num_steps": 100000,
            "show_eval_warnings": False, "disable_internal_warnings": True}
    integrators: dict[int, object] = {}

    def integrate(k: int, n: int, w: np.ndarray) -> np.ndarray:  # samples k+1 .. k+n, RuntimeError on failure
        if n not in integrators:
            grid = [j * output_step for j in range(1, n + 1)]
            integrators[n] = ca.integrator("mascot_cvodes", "cvodes", dae, 0.0, grid, opts)
        F = integrators[n]
        try:
            return np.asarray(F(x0=w, p=k * output_step)["xf"]).T
        finally:
            run.steps += int(F.stats().get("nsteps", 0))

    def advance(k: int, n: int, w: np.ndarray) -> np.ndarray | None:
        try:
            return integrate(k, n, w)
        except RuntimeError as exc:  # locate the failure: redo the chunk one sample at a time
            for j in range(n):
                try:
                    w = integrate(k + j, 1, w)[0]
                except RuntimeError:
                    run.failed_at, run.message = (k + j + 1) * output_step, "cvodes: " + str(exc).splitlines()[-1]
                    run.failed_comp = int(np.argmax(np.abs(w)))
                    return None
                run.blocks.append(w.reshape(1, -1))
            return run.blocks.pop()  # the chunk passed one sample at a time

    _chunked(run, w, samples, per_chunk, output_step, progress, limit, advance)


def _run_bdf(run, loop, w, step, output_step, every, samples, per_chunk, progress, limit) -> None:
    import casadi as ca
    from scipy.integrate import BDF

    t, x = ca.MX.sym("t"), ca.MX.sym("w", loop.size)
    jac = ca.Function("mascot_rhs_jac", [t, x], [ca.jacobian(loop.rhs(t, x), x)])
    solver = BDF(lambda tt, ww: np.asarray(loop.rhs(tt, ww)).ravel(), 0.0, w, samples * output_step,
                 jac=lambda tt, ww: np.asarray(jac(tt, ww)), **TOLERANCES)
    j, next_report = 1, per_chunk
    while j <= samples:
        msg = solver.step()
        run.steps += 1
        if solver.status == "failed":
            run.failed_at, run.message = j * output_step, f"bdf: {msg}"
            run.failed_comp = int(np.argmax(np.abs(solver.y)))
            return
        last = samples if solver.status == "finished" else min(samples, math.floor(solver.t / output_step + 1e-9))
        if last >= j:
            ts = np.arange(j, last + 1) * output_step
            run.blocks.append(np.asarray(solver.dense_output()(ts)).T)
            j = last + 1
        bad = _first_bad(solver.y.reshape(1, -1), limit)
        if bad is not None:
            run.failed_at, run.failed_comp = j * output_step, bad[1]
            run.message = f"bdf: {state_name(loop, bad[1])} (w[{bad[1]}]) beyond state_limit at t = {solver.t:.6g} s"
            return
        if progress is not None and j > next_report:
            progress((j - 1) * output_step)
            next_report += per_chunk


def _outputs(loop, t: np.ndarray, W: np.ndarray, U: np.ndarray):
    """y, y^d, z¹ from ``loop.outputs`` and the given u (K, N s).

    y and z¹ of (16) are affine in w: o(t, w) = J w + c(t), J = ∂o/∂w constant. When
    CasADi confirms it (``is_linear`` on the expanded SX, J free of t), o is evaluated as a sparse
    product plus c(t) on the samples' times, which avoids converting all of W to a
    CasADi matrix (about 100 ns a value); otherwise ``loop.outputs`` is mapped.
    """
    import scipy.sparse

    N = max(1, len(loop.layout))
    m = loop.outputs.size1_out(1)
    K = t.size
    if K == 0:  # pragma: no cover - w0 itself was bad
        return np.zeros((0, N, m)), np.zeros((0, m)), np.zeros((0, N, m)), np.zeros((0, N, U.shape[1] // N))
    f = loop.outputs.expand()
    ts, ws = ca.SX.sym("t"), ca.SX.sym("w", loop.size)
    out = ca.vertcat(*f(ts, ws))
    jac = ca.jacobian(out, ws)
    if ca.is_linear(out, ws) and not ca.depends_on(jac, ts):
        J = scipy.sparse.csc_matrix(ca.evalf(jac).sparse())
        c = ca.Function("mascot_outputs_offset", [ts], [ca.substitute(out, ws, ca.DM.zeros(loop.size))]).map(K)
        O = np.asarray(J @ W.T).T + np.asarray(c(t.reshape(1, -1)), dtype=float).T
    else:  # pragma: no cover - (16) is affine; kept for a future nonlinear output
        O = np.vstack([np.asarray(o, dtype=float) for o in loop.outputs.map(K)(t.reshape(1, -1), W.T)]).T
    y, yd, z1 = O[:, :N * m], O[:, N * m:N * m + m], O[:, N * m + m:]
    return y.reshape(K, N, m), yd.reshape(K, m), z1.reshape(K, N, m), np.asarray(U, dtype=float).reshape(K, N, -1)


def _signals(loop, t: np.ndarray, W: np.ndarray):
    N = max(1, len(loop.layout))
    m = loop.signals.size1_out(1)
    s = loop.signals.size1_out(3) // N
    K = t.size
    if K == 0:  # pragma: no cover - w0 itself was bad
        return np.zeros((0, N, m)), np.zeros((0, m)), np.zeros((0, N, m)), np.zeros((0, N, s))
    y, yd, z1, u = (np.asarray(o, dtype=float).T for o in loop.signals.map(K)(t.reshape(1, -1), W.T))
    return y.reshape(K, N, m), yd.reshape(K, m), z1.reshape(K, N, m), u.reshape(K, N, s)
