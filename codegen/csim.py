"""The compiled closed-loop simulator as a simulation backend (``mascot simulate --backend c``).

:func:`simulate_c` builds (or takes from the cache, :func:`.build.cached_build`) the
generated ``mascot_sim`` of the design's structure, runs it on the design's runtime
inputs (initial states and plant-only parameters, :mod:`.inputs`, ``-i``) with the
step, output spacing and number of samples of the Python RK4 backend, reads the raw
trajectory it writes (:func:`read_raw`; layout in ``templates/mascot_sim.c`` and
``docs/codegen.md``: per sample t, w and the controls u, which the simulator computes
with the generated controllers) and converts it into the same
:class:`~mascot.simulate.trajectory.SimulationResult` as :func:`mascot.simulate.simulation.simulate`:
the samples are cut before the first non-finite or over-limit one with the same
rules, and y, y^d, z^1 are evaluated from w with the closed loop's ``outputs``
Function, so metrics, figures and ``trajectory.npz`` are produced by the same code for
both backends.
"""

from __future__ import annotations

import struct
import subprocess
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from mascot.kernel.errors import DesignError, SolverError, UsageError
from mascot.simulate.trajectory import SimulationResult
from . import naming

__all__ = ["adaptive_options", "RawRun", "read_raw", "SIGNALS", "DEFAULT_SIGNALS", "SIGNALS_ONLY", "BatchRun", "run_batch", "run_simulator", "SimulatorProcess", "StartedRun", "start_c", "simulate_c", "STATUS",
           "METHODS", "ADAPTIVE", "ROSENBROCK", "TOLERANCES"]

#: Methods of the compiled simulator: the fixed-step RK4 of the CasADi backend, an
#: adaptive Dormand-Prince 5(4) (templates/mascot_dopri.h: scipy RK45's error control) and
#: the adaptive Rosenbrock method Rodas5P (templates/mascot_ros.h: the sparse closed-loop
#: Jacobian, the same error control; chosen by measurement, docs/codegen.md).
METHODS = ("rk4", "rk45", "rodas5p")
#: The adaptive methods (they take ``rtol`` and ``atol``; ``step`` only sets the output grid).
ADAPTIVE = ("rk45", "rodas5p")
#: Every Rosenbrock tableau the simulator knows (the candidates measured by bench/bench_codegen.py);
#: ``run_simulator(method=...)`` takes any of them, ``simulate_c`` only :data:`METHODS`.
ROSENBROCK = ("rodas5p", "rodas4p2", "rodas4", "ros34pw2")
#: The adaptive methods' default tolerances (those of the Python backend's cvodes and bdf).
TOLERANCES = {"rtol": 1e-8, "atol": 1e-10}

def adaptive_options(method: str, rtol: float = TOLERANCES["rtol"], atol: float = TOLERANCES["atol"]) -> dict:
    """The keyword arguments of :func:`run_simulator` for ``method``: rtol, atol and method when it is adaptive, else none."""
    return {"rtol": rtol, "atol": atol, "method": method} if method in ADAPTIVE else {}


_HEADER = struct.Struct("<8sIIQddQiId")
_SIGNALS_FIELD = struct.Struct("<II")  # version 3: the record's blocks (bits), reserved
#: The blocks a record can hold (``mascot_sim -s``), in the order they are written, with their bits.
SIGNALS = {"w": 1, "u": 2, "y": 4, "yd": 8, "z1": 16}
#: The default record (versions 1 and 2 of the file always held these).
DEFAULT_SIGNALS = ("w", "u")
#: Status codes of the raw file.
STATUS = {0: "done", 1: "stopped at a bad sample", 2: "stopped by a signal", 3: "evaluation error",
          -1: "still running or killed"}


@dataclass(frozen=True)
class RawRun:
    """A raw trajectory: sample times t (K,), states w (K, nw), status, steps, step, output step, RHS evaluations,
    and the controls u (K, N s) at the samples.

    ``counts``: what the simulator printed on exit besides ``evals`` (the Rosenbrock methods:
    ``jacobians``, ``factorizations``, ``rejected``, ``jacobian_nonzeros``, ``lu_nonzeros``).
    ``y`` (K, N m), ``yd`` (K, m), ``z1`` (K, N m): the signals of a run with ``signals``
    naming them; ``w`` or ``u`` is None when the record does not hold it. ``bad``: (component,
    value) of the sample a run stopped at (status 1), as the simulator reports it."""

    t: np.ndarray
    w: np.ndarray | None
    status: int
    steps: int
    step: float
    output_step: float
    evals: int | None = None
    u: np.ndarray | None = None
    counts: dict = field(default_factory=dict)
    y: np.ndarray | None = None
    yd: np.ndarray | None = None
    z1: np.ndarray | None = None
    bad: tuple[int, float] | None = None


def _signal_names(bits: int) -> tuple[str, ...]:
    return tuple(name for name, bit in SIGNALS.items() if bits & bit)


def read_raw(path: Path, *, N: int | None = None, m: int | None = None) -> RawRun:
    """Read a ``mascot_sim`` output file (complete records only, whatever the header's count).

    One read into one float64 array; the blocks are views of it (no copies), except that
    beside ``w`` the other blocks are copied, so that dropping ``w`` frees the whole
    buffer.

    Parameters
    ----------
    path : path
        The file (versions 1-3 of the layout in ``templates/mascot_sim.c``).
    N, m : int, optional
        Agents and output dimension: needed only to split a record that holds y, yd or
        z1 (the header gives nw, not N and m).

    Returns
    -------
    RawRun
        Its ``w``, ``u``, ``y``, ``yd``, ``z1``: the blocks the record holds, else None.

    Raises
    ------
    DesignError
        Not a raw trajectory, a truncated header, or a record that does not split into
        its blocks.
    """
    path = Path(path)
    with open(path, "rb") as f:
        head = f.read(_HEADER.size + _SIGNALS_FIELD.size)
        if len(head) < _HEADER.size:
            raise DesignError("truncated raw trajectory (no header)", source=str(path))
        magic, version, nw, samples, step, output_step, steps, status, record, _limit = _HEADER.unpack_from(head)
        if magic != naming.RAW_MAGIC or version not in (1, 2, 3) or record < 1 or \
                (version == 1 and record != nw + 1):
            raise DesignError(f"not a mascot raw trajectory (magic {magic!r}, version {version})", source=str(path))
        if version == 3:
            if len(head) < _HEADER.size + _SIGNALS_FIELD.size:
                raise DesignError("truncated raw trajectory (no header)", source=str(path))
            bits, _ = _SIGNALS_FIELD.unpack_from(head, _HEADER.size)
            names = _signal_names(bits)
        else:
            names = ("w",) if version == 1 else DEFAULT_SIGNALS
        f.seek(_HEADER.size + (_SIGNALS_FIELD.size if version == 3 else 0))
        body = np.fromfile(f, dtype="<f8")
    K = body.size // record
    if status != -1:
        K = min(K, samples)
    rec = body[:K * record].reshape(K, record)
    nu = record - 1 - nw if names == DEFAULT_SIGNALS else None
    sizes = {"w": nw, "u": nu, "yd": m}
    if N is not None and m is not None:
        sizes.update(y=N * m, z1=N * m)
        if nu is None and "u" in names:
            sizes["u"] = record - 1 - sum(sizes[n] for n in names if n != "u")
    if any(sizes.get(n) is None for n in names) or 1 + sum(sizes[n] for n in names) != record:
        raise DesignError(f"a record of {record} values does not hold {', '.join(names)} for nw = {nw}"
                          + ("" if N is None else f", N = {N}, m = {m}"), source=str(path))
    blocks, at = {}, 1
    keep = "w" in names  # then copy the small blocks: freeing w frees the buffer
    for name in names:
        view = rec[:, at:at + sizes[name]]
        blocks[name] = view.copy() if keep and name != "w" else view
        at += sizes[name]
    t = rec[:, 0].copy() if keep else rec[:, 0]
    return RawRun(t, blocks.get("w"), int(status), int(steps), float(step), float(output_step), None, blocks.get("u"),
                  y=blocks.get("y"), yd=blocks.get("yd"), z1=blocks.get("z1"))


def _command(exe: Path, out: Path, step: float, every: int, samples: int, state_limit: float,
             progress_every: int, rtol: float | None, atol: float | None, inputs: Path | None,
             method: str | None = None, signals: tuple[str, ...] | None = None) -> list[str]:
    cmd = [str(exe)] + (["-i", str(inputs)] if inputs is not None else [])
    if signals is not None and tuple(signals) != DEFAULT_SIGNALS:
        cmd += ["-s", ",".join(signals)]
    cmd += [str(out), repr(float(step)), str(int(every)), str(int(samples)), repr(float(state_limit)),
            str(int(progress_every))]
    if rtol is not None:
        cmd += [repr(float(rtol)), repr(float(atol if atol is not None else TOLERANCES["atol"]))]
        if method is not None and method != "rk45":
            cmd.append(method)
    return cmd


#: Exit lines of ``mascot_sim`` besides ``evals``: name -> keys of :attr:`RawRun.counts`.
_COUNTS = {"jacobians": ("jacobians",), "factorizations": ("factorizations",), "rejected": ("rejected",),
           "nonzeros": ("jacobian_nonzeros", "lu_nonzeros")}


class _ExitLines:
    """What one run printed on exit (``evals``, the Rosenbrock counts, ``bad``), gathered line by line."""

    def __init__(self) -> None:
        self.evals: int | None = None
        self.counts: dict = {}
        self.bad: tuple[int, float] | None = None

    def take(self, word: list[str]) -> bool:
        """Take one split line; False when it is not an exit line."""
        if word[:1] == ["evals"]:
            self.evals = int(word[1])
        elif word[:1] == ["bad"]:
            self.bad = (int(word[1]), float(word[2]))
        elif word and word[0] in _COUNTS:
            self.counts.update(zip(_COUNTS[word[0]], map(int, word[1:])))
        else:
            return False
        return True

    def read(self, path: Path, shape: tuple[int, int] | None) -> RawRun:
        """The run's file (:func:`read_raw`) with these figures."""
        run = read_raw(path, **({} if shape is None else {"N": shape[0], "m": shape[1]}))
        if self.evals is not None or self.counts or self.bad is not None:
            run = replace(run, evals=self.evals, counts=dict(self.counts), bad=self.bad)
        return run


class SimulatorProcess:
    """One running ``mascot_sim`` (:func:`run_simulator`): started now, its output read by :meth:`wait`.

    Starting a second run before waiting for the first runs both at once on two cores
    (``mascot simulate`` does so for the runs with and without the observer); each
    process writes its own file, and nothing of CasADi runs in it.
    """

    def __init__(self, cmd: list[str], out: Path, shape: tuple[int, int] | None = None) -> None:
        self.out = out
        self.shape = shape
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def wait(self, progress: Callable[[float], None] | None = None) -> tuple[RawRun, bool]:
        """Read the progress lines until the process ends; return the raw run and whether it was interrupted."""
        proc, interrupted, exit_lines = self.proc, False, _ExitLines()
        try:
            for line in proc.stdout:
                word = line.split()
                if progress is not None and word[:1] == ["t"]:
                    progress(float(word[1]))
                else:
                    exit_lines.take(word)
            proc.wait()
        except KeyboardInterrupt:
            interrupted = True
            self.terminate()
        if proc.returncode not in (0, 1, 130, -2, -15) and not interrupted:
            err = (proc.stderr.read() if proc.stderr else "").strip()
            raise SolverError(f"mascot_sim failed with exit code {proc.returncode}: {err}")
        run = exit_lines.read(self.out, self.shape)
        return run, interrupted or run.status == 2 or proc.returncode == 130

    def terminate(self) -> None:
        """Stop the process if it still runs, and reap it."""
        if self.proc.poll() is None:
            self.proc.terminate()
        self.proc.wait()
        for f in (self.proc.stdout, self.proc.stderr):
            if f is not None:
                f.close()


def run_simulator(exe: Path, out: Path, step: float, every: int, samples: int, state_limit: float = 1e6,
                  progress: Callable[[float], None] | None = None, progress_every: int = 1000,
                  rtol: float | None = None, atol: float | None = None,
                  inputs: Path | None = None, method: str | None = None, signals: tuple[str, ...] | None = None,
                  shape: tuple[int, int] | None = None) -> tuple[RawRun, bool]:
    """Run ``exe``; return the raw run and whether it was interrupted.

    RK4 at ``step``, or with ``rtol``/``atol`` the adaptive ``method`` (default ``"rk45"``,
    Dormand-Prince; or one of :data:`ROSENBROCK`). ``inputs``: a runtime inputs file
    (:func:`.inputs.write_inputs`); without it the simulator runs on the defaults compiled
    into its ``mascot_inputs.h``. ``signals``: what each sample records besides t, names
    of :data:`SIGNALS` (default :data:`DEFAULT_SIGNALS`, w and u); ``shape`` (N, m) is
    needed to read y, yd or z1.
    """
    if method is not None and method not in ("rk45", *ROSENBROCK):
        raise UsageError(f"unknown adaptive method {method!r}, expected one of rk45, {', '.join(ROSENBROCK)}",
                         option="--method")
    if signals is not None:
        bad = [x for x in signals if x not in SIGNALS]
        if bad or not signals:
            raise ValueError(f"unknown signals {bad or signals!r}, expected some of {', '.join(SIGNALS)}")
        if shape is None and set(signals) - {"w", "u"}:
            raise ValueError("run_simulator: reading y, yd or z1 needs shape=(N, m)")
        signals = tuple(x for x in SIGNALS if x in signals)  # the file's order
    cmd = _command(exe, out, step, every, samples, state_limit, progress_every if progress else 0, rtol, atol, inputs,
                   method, signals)
    return SimulatorProcess(cmd, out, shape).wait(progress)


@dataclass(frozen=True)
class BatchRun:
    """One run of :func:`run_batch`: the arguments of :func:`run_simulator` (no progress)."""

    out: Path
    step: float
    every: int
    samples: int
    inputs: Path | None = None
    rtol: float | None = None
    atol: float | None = None
    method: str | None = None
    signals: tuple[str, ...] | None = None
    state_limit: float = 1e6


def run_batch(exe: Path, runs: list[BatchRun], batch_file: Path,
              shape: tuple[int, int] | None = None) -> list[tuple[RawRun | None, int]]:
    """Run ``runs`` one after the other in one ``mascot_sim --batch`` process (one start for many runs).

    Parameters
    ----------
    exe : path
        A built ``mascot_sim``.
    runs : list of BatchRun
    batch_file : path
        Where the run list is written (one argument per line, an empty line after each run).
    shape : (int, int), optional
        (N, m), to read runs that record y, yd or z1.

    Returns
    -------
    list of (RawRun or None, int)
        Per run, in order: its raw run (None when its exit code is 2, usage or I/O: no
        file) and its exit code (0 done, 1 stopped at a bad sample, 3 evaluation error,
        130 signal).

    Raises
    ------
    SolverError
        The process failed as a whole (an unreadable list) or was stopped.
    ValueError
        An argument is empty or holds a line break.
    """
    lines = []
    for r in runs:
        signals = None if r.signals is None else tuple(x for x in SIGNALS if x in r.signals)
        args = _command(exe, r.out, r.step, r.every, r.samples, r.state_limit, 0, r.rtol, r.atol, r.inputs, r.method,
                        signals)[1:]
        if any("\n" in a or "\r" in a or not a for a in args):
            raise ValueError(f"run_batch: an argument of run {len(lines) + 1} is empty or holds a line break")
        lines.append("\n".join(args) + "\n\n")
    Path(batch_file).write_text("".join(lines))
    proc = subprocess.run([str(exe), "--batch", str(batch_file)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise SolverError(f"mascot_sim --batch failed with exit code {proc.returncode}: {proc.stderr.strip()}")
    codes: dict[int, int] = {}
    lines: dict[int, _ExitLines] = {}
    pending = _ExitLines()  # a run's own lines come before its "run <k> <code>"
    for line in proc.stdout.splitlines():
        word = line.split()
        if word[:1] == ["run"]:
            codes[int(word[1])], lines[int(word[1])] = int(word[2]), pending
            pending = _ExitLines()
        else:
            pending.take(word)
    out: list[tuple[RawRun | None, int]] = []
    for k, r in enumerate(runs, start=1):
        code = codes.get(k, 2)
        raw = lines[k].read(r.out, shape) if code != 2 and Path(r.out).exists() else None
        out.append((raw, code))
    return out


#: The record of a run without its states (``simulate_c(states=False)``): what metrics and figures read.
SIGNALS_ONLY = ("u", "y", "yd", "z1")


def _signals_result(design, loop, raw: RawRun, interrupted: bool, *, output_step: float, state_limit: float,
                    method: str, step: float, start: float) -> SimulationResult:
    """The :class:`SimulationResult` of a run recorded with :data:`SIGNALS_ONLY` (w with no columns).

    A run stopped at a bad sample (status 1) ends before it, and its message names the
    component and value the simulator reported, as :func:`~mascot.simulate.simulation.finish_result`
    words them from w.
    """
    from mascot.simulate.simulation import _agent_of, bad_sample_message

    N, m = len(design.agents), design.system.dim
    K = raw.t.size
    diverged, diverged_at, agent, message = False, None, None, ""
    if raw.status == 1 and K > 0:
        K -= 1
        diverged, diverged_at = True, K * output_step
        if raw.bad is not None:
            comp, value = raw.bad
            agent = _agent_of(loop, comp)
            message = bad_sample_message(comp, value, diverged_at, state_limit)
    elif raw.status == 3:
        diverged, diverged_at = True, K * output_step
        message = "mascot_sim: evaluation error"
    res = SimulationResult(t=np.arange(K) * output_step, w=np.zeros((K, 0)), y=raw.y[:K].reshape(K, N, m),
                           yd=raw.yd[:K], z1=raw.z1[:K].reshape(K, N, m), u=raw.u[:K].reshape(K, N, design.system.inputs),
                           diverged=diverged, diverged_at=diverged_at, diverged_agent=agent, method=method,
                           step=float(step if method == "rk4" else output_step), steps=raw.steps,
                           wall_time=time.perf_counter() - start, interrupted=interrupted, output_step=output_step,
                           message=message)
    return replace(res, evaluations=raw.evals, counts=dict(raw.counts))


class StartedRun:
    """A compiled run started ahead (:func:`start_c`): its temporary folder and process."""

    def __init__(self, design, t_final: float, step: float, *, project: Path, output_step: float | None,
                 method: str, state_limit: float, rtol: float, atol: float, states: bool = True) -> None:
        from mascot.simulate.simulation import _grid
        from .inputs import runtime_inputs, write_inputs

        self.output_step, self.every, self.samples = _grid(t_final, step, output_step)
        self.key = (t_final, step, output_step, method, state_limit, bool(states))
        self.project = Path(project)
        self.start = time.perf_counter()
        self._tmp = tempfile.TemporaryDirectory(prefix="mascot-csim-")
        tmp = Path(self._tmp.name)
        inputs = write_inputs(tmp / "inputs.bin", runtime_inputs(design))
        tol = adaptive_options(method, rtol, atol)
        signals = DEFAULT_SIGNALS if states else SIGNALS_ONLY
        cmd = _command(project / "mascot_sim", tmp / "traj.bin", step, self.every, self.samples, state_limit,
                       max(1, 5000 // self.every), tol.get("rtol"), tol.get("atol"), inputs, method, signals)
        shape = (len(design.agents), design.system.dim)
        self.process = SimulatorProcess(cmd, tmp / "traj.bin", shape)

    def wait(self, progress: Callable[[float], None] | None) -> tuple[RawRun, bool]:
        try:
            return self.process.wait(progress)
        finally:
            self.close()

    def close(self) -> None:
        """Stop the process (if it still runs) and remove the temporary folder."""
        self.process.terminate()
        self._tmp.cleanup()


def start_c(design, t_final: float, step: float, *, project: Path, output_step: float | None = None,
            method: str = "rk4", state_limit: float = 1e6, rtol: float = TOLERANCES["rtol"],
            atol: float = TOLERANCES["atol"], states: bool = True) -> StartedRun:
    """Start the compiled run of :func:`simulate_c` now; pass the handle as its ``started`` to finish it.

    The caller must :meth:`StartedRun.close` a handle it does not finish (``try``/``finally``).
    """
    if method not in METHODS:
        raise UsageError(f"unknown method {method!r} for the c backend, expected one of {', '.join(METHODS)}",
                         option="--method")
    return StartedRun(design, t_final, step, project=project, output_step=output_step, method=method,
                      state_limit=state_limit, rtol=rtol, atol=atol, states=states)


def simulate_c(design, t_final: float, step: float, *, variant: str | None = None, observer: bool = True,
               network: bool = True, output_step: float | None = None, progress: Callable[[float], None] | None = None,
               state_limit: float = 1e6, loop=None, project: Path | None = None, method: str = "rk4",
               rtol: float = TOLERANCES["rtol"], atol: float = TOLERANCES["atol"],
               started: StartedRun | None = None, states: bool = True) -> SimulationResult:
    """Simulate ``design`` with the compiled simulator; the result of :func:`mascot.simulate.simulation.simulate`.

    ``method`` ``"rk4"`` (fixed step ``step``, as the CasADi backend), ``"rk45"``
    (adaptive Dormand-Prince) or ``"rodas5p"`` (adaptive Rosenbrock with the sparse
    closed-loop Jacobian), the adaptive ones with ``rtol``, ``atol`` (``step`` then only
    sets the grid).
    ``loop`` (optional): the ClosedLoop of the same options, for the signals; built if not given.
    ``project`` (optional): a built project folder of the same options and structure
    (default: the cache's); it runs on ``design``'s own initial states and plant-only
    parameters, whatever defaults the project was generated with.
    ``started`` (optional): the same run started ahead by :func:`start_c` (then only waited for).
    ``states`` False: the simulator writes only u, y, y^d and z¹ (:data:`SIGNALS_ONLY`), the
    result's w has no columns, and a run that stops at a bad sample is cut there with the
    component and value the simulator reports (the rule of the full-state path).
    """
    from mascot.simulate.simulation import _grid, finish_result
    from mascot.symbolic.closed_loop import build_closed_loop
    from .build import cached_build
    from .inputs import runtime_inputs, write_inputs

    if method not in METHODS:
        raise UsageError(f"unknown method {method!r} for the c backend, expected one of {', '.join(METHODS)}", option="--method")
    if started is not None:
        if started.key != (t_final, step, output_step, method, state_limit, bool(states)) or \
                (project is not None and Path(project) != started.project):
            started.close()
            raise ValueError("simulate_c: the started run has other options than this call")
        if loop is None:
            loop = build_closed_loop(design, variant, observer=observer, network=network)
        output_step, start = started.output_step, started.start
        raw, interrupted = started.wait(progress)
    else:
        output_step, every, samples = _grid(t_final, step, output_step)
        start = time.perf_counter()
        if project is None:
            project = cached_build(design, variant=variant, observer=observer, network=network)
        if loop is None:
            loop = build_closed_loop(design, variant, observer=observer, network=network)
        with tempfile.TemporaryDirectory(prefix="mascot-csim-") as tmp:
            tol = adaptive_options(method, rtol, atol)
            inputs = write_inputs(Path(tmp) / "inputs.bin", runtime_inputs(design))
            raw, interrupted = run_simulator(project / "mascot_sim", Path(tmp) / "traj.bin", step, every, samples,
                                             state_limit, progress, max(1, 5000 // every), inputs=inputs,
                                             signals=None if states else SIGNALS_ONLY,
                                             shape=(len(design.agents), design.system.dim), **tol)
    if not states:
        return _signals_result(design, loop, raw, interrupted, output_step=output_step, state_limit=state_limit,
                               method=method, step=step, start=start)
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
