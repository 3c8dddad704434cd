"""Running ``mascot_sim``: one run with progress, or many runs in one ``--batch`` process.

:func:`run_simulator` starts the built simulator of a project on a runtime inputs file
(:mod:`.runtime_inputs`) and reads its progress lines and exit lines (evaluations, the
Rosenbrock counts, the bad sample a run stopped at) into the :class:`~.raw_trajectory.RawRun`
it wrote; :class:`SimulatorProcess` is one such process started now and waited for later
(two runs at once on two cores); :func:`run_batch` runs a list of runs in one process.
Nothing of CasADi runs here.
"""

from __future__ import annotations

import subprocess
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from mascot.kernel.errors import SolverError, UsageError
from ..simulation import TOLERANCES
from .raw_trajectory import DEFAULT_SIGNALS, SIGNALS, RawRun, read_raw

__all__ = ["ROSENBROCK", "simulator_command", "run_simulator", "SimulatorProcess", "BatchRun",
           "run_batch"]

#: Every Rosenbrock tableau the simulator knows (the candidates measured by bench/bench_codegen.py);
#: ``run_simulator(method=...)`` takes any of them, ``simulate_c`` only :data:`METHODS`.
ROSENBROCK = ("rodas5p", "rodas4p2", "rodas4", "ros34pw2")


def simulator_command(exe: Path, out: Path, step: float, every: int, samples: int, state_limit: float,
             progress_every: int, rtol: float | None, atol: float | None, inputs: Path | None,
             method: str | None = None, signals: tuple[str, ...] | None = None, threads: int = 1,
             states_every: int | None = None) -> list[str]:
    cmd = [str(exe)] + (["-i", str(inputs)] if inputs is not None else [])
    if threads > 1:
        cmd += ["-t", str(int(threads))]
    if states_every is not None:
        cmd += ["-a", str(int(states_every))]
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
           "nonzeros": ("jacobian_nonzeros", "lu_nonzeros"), "auto": ("dp_steps", "ros_steps", "switches")}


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

    def read(self, path: Path, shape: tuple[int, int] | None, owner=None) -> RawRun:
        """The run's file (:func:`read_raw`) with these figures; with ``owner`` (what keeps the file) read
        lazily: file-backed blocks (:class:`~.raw_trajectory.RawBlock`)."""
        run = read_raw(path, **({} if shape is None else {"N": shape[0], "m": shape[1]}),
                       **({} if owner is None else {"lazy": True, "owner": owner}))
        if self.evals is not None or self.counts or self.bad is not None:
            run = replace(run, evals=self.evals, counts=dict(self.counts), bad=self.bad)
        return run


class SimulatorProcess:
    """One running ``mascot_sim`` (:func:`run_simulator`): started now, its output read by :meth:`wait`.

    Starting a second run before waiting for the first runs both at once on two cores
    (``mascot simulate`` does so for the runs with and without the observer); each
    process writes its own file, and nothing of CasADi runs in it.
    """

    def __init__(self, cmd: list[str], out: Path, shape: tuple[int, int] | None = None, states: bool = False) -> None:
        self.out = out
        self.shape = shape
        self.states = states  # the command has -a: the run writes OUT.bin.states
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def running(self) -> bool:
        """Whether the process has not ended yet (its output may still be unread)."""
        return self.proc.poll() is None

    def wait(self, progress: Callable[[float], None] | None = None, owner=None) -> tuple[RawRun, bool]:
        """Read the progress lines until the process ends; return the raw run and whether it was interrupted.

        ``owner``: read the file lazily (:meth:`_ExitLines.read`), its blocks keeping ``owner`` alive.
        """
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
        run = exit_lines.read(self.out, self.shape, owner)
        states = Path(str(self.out) + ".states")
        if self.states and states.exists():
            run = replace(run, states=read_raw(states))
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
                  shape: tuple[int, int] | None = None, threads: int = 1, owner=None,
                  states_every: int | None = None) -> tuple[RawRun, bool]:
    """Run ``exe``; return the raw run and whether it was interrupted.

    RK4 at ``step``, or with ``rtol``/``atol`` the adaptive ``method`` (default ``"rk45"``,
    Dormand-Prince; one of :data:`ROSENBROCK`; or ``"auto"``, Dormand-Prince while the problem is not
    stiff and Rodas5P while it is, templates/auto_switch.h; or ``"vern6"``, Verner's 6(5) pair,
    templates/verner.h). ``inputs``: a runtime inputs file
    (:func:`.runtime_inputs.write_inputs`); without it the simulator runs on the defaults compiled
    into its ``mascot_inputs.h``. ``signals``: what each sample records besides t, names
    of :data:`SIGNALS` (default :data:`DEFAULT_SIGNALS`, w and u); ``shape`` (N, m) is
    needed to read y, yd or z1. ``threads``: the right-hand side over the agents on that many threads
    (``mascot_sim -t``, a build with OpenMP; the same bits for any number). ``owner``: read ``out``
    lazily (file-backed blocks that keep ``owner``, e.g. its temporary folder, alive).
    ``states_every`` (k): also the whole state at sample 0, every k-th and the last planned one
    (``mascot_sim -a``, the raw run's ``states``), whatever ``signals`` records.
    """
    if method is not None and method not in ("rk45", *ROSENBROCK, "auto", "vern6"):
        raise UsageError(f"unknown adaptive method {method!r}, expected one of rk45, {', '.join(ROSENBROCK)}, auto, "
                         "vern6", option="--method")
    if signals is not None:
        bad = [x for x in signals if x not in SIGNALS]
        if bad or not signals:
            raise ValueError(f"unknown signals {bad or signals!r}, expected some of {', '.join(SIGNALS)}")
        if shape is None and set(signals) - {"w", "u"}:
            raise ValueError("run_simulator: reading y, yd or z1 needs shape=(N, m)")
        signals = tuple(x for x in SIGNALS if x in signals)  # the file's order
    cmd = simulator_command(exe, out, step, every, samples, state_limit, progress_every if progress else 0, rtol, atol, inputs,
                   method, signals, threads, states_every)
    return SimulatorProcess(cmd, out, shape, states_every is not None).wait(progress, owner)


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
        args = simulator_command(exe, r.out, r.step, r.every, r.samples, r.state_limit, 0, r.rtol, r.atol, r.inputs, r.method,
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
