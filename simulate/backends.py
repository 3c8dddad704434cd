"""The one dispatch of a closed-loop simulation to its backend: python, c, or through faults.

Every command that simulates a design (``mascot simulate``, ``mascot report``, the cases
of ``mascot sweep``) and the library (:func:`simulate_design`, ``mascot.simulate_design``)
go through this module; it is the one home of the backend names (:data:`BACKENDS`),
their methods (:data:`METHODS`, each backend's own list) and the ``"auto"`` rule
(:func:`resolve_backend`):

* ``"python"``: the CasADi closed loop integrated by :func:`.simulation.simulate`
  (RK4, CVODES or BDF);
* ``"c"``: the generated, compiled simulator (:mod:`.compiled`: RK4, Dormand-Prince or
  Rodas5P), imported directly;
* a design with ``[[faults]]`` runs phase by phase (:mod:`.fault_run`), on the python
  backend only (:func:`check_backend` refuses ``"c"`` for it).

Many compiled runs of one build (a sweep's cases) run in one process through
:func:`run_compiled_batch`; a compiled run can be started ahead (:func:`start_compiled`)
and finished by :func:`simulate_design` (``started=``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mascot.kernel.errors import UsageError

from .compiled.backend import METHODS as C_METHODS
from .simulation import METHODS as PYTHON_METHODS
from .trajectory import SimulationResult

__all__ = ["BACKENDS", "BACKEND_CHOICES", "METHODS", "AUTO_MIN_WORK", "Run", "check_backend", "resolve_backend",
           "run_work", "simulate_design", "start_compiled", "run_compiled_batch"]

#: The simulation backends: CasADi in Python, or the generated C simulator.
BACKENDS = ("python", "c")

#: What a command line accepts: a backend, or ``"auto"`` (:func:`resolve_backend`).
BACKEND_CHOICES = (*BACKENDS, "auto")

#: The integration methods of each backend (defined by the backend itself).
METHODS = {"python": PYTHON_METHODS, "c": C_METHODS}

#: Steps × states below which ``"auto"`` stays on python: 4e6 is about 1 s of the CasADi
#: RK4 (0.24 µs per state and step for the paper example here); the paper example's
#: 20 s run is 2.9e7.
AUTO_MIN_WORK = 4e6


@dataclass(frozen=True)
class Run:
    """One simulation: its result, the backend that ran it (and why, for ``"auto"``), and for a design with
    faults the phases it ran through."""

    result: SimulationResult
    phases: list[tuple[float, float]] | None = None
    backend: str = "python"
    reason: str = ""


def check_backend(design, backend: str, method: str, option: str = "--backend") -> None:
    """Refuse an unknown backend, a method the backend lacks, or ``"c"`` for a design with faults.

    Raises
    ------
    UsageError
        Naming ``option`` (the backend) or ``--method``.
    """
    if backend not in BACKENDS:
        raise UsageError(f"unknown backend {backend!r}, expected one of {', '.join(BACKENDS)}", option=option)
    methods = METHODS[backend]
    if method not in methods:
        raise UsageError(f"unknown method {method!r} for the {backend} backend, expected one of "
                         f"{', '.join(methods)}", option="--method")
    if design.faults and backend != "python":
        raise UsageError("the design schedules [[faults]], which only the python backend simulates", option=option)


def run_work(design, t_final: float, step: float, runs: int = 1) -> float:
    """The work ``"auto"`` weighs: integration steps × closed-loop states, times ``runs`` runs of one build."""
    return float(t_final) / float(step) * design.state_size * max(1, int(runs))


def resolve_backend(design, backend: str, method: str, *, work: float | None = None, compiler: bool | None = None,
                    option: str = "--backend") -> tuple[str, str]:
    """The backend ``"auto"`` stands for, and why; any other backend is returned as it is.

    ``"auto"`` is ``"c"`` (the compiled simulator) when a C compiler is found, the
    design schedules no ``[[faults]]``, ``method`` is one of the c backend's methods and
    the runs are long enough to repay a first build (``work`` = steps × states of all the
    runs one build serves, :func:`run_work`, of at least :data:`AUTO_MIN_WORK`, about
    1 s of the CasADi RK4 here; a cold build takes 2-5 s, a cached one nothing);
    otherwise ``"python"``. ``"c"`` without a compiler is refused here, before any work.

    Parameters
    ----------
    design : Design
    backend : {"python", "c", "auto"}
    method : str
    work : float, optional
        Steps × states of the runs (None: long enough).
    compiler : bool, optional
        Whether a C compiler and make are on PATH; None: look
        (:func:`mascot.codegen.toolchain.have_compiler`, only for ``"auto"`` and ``"c"``).
    option : str
        The option or key named by an error.

    Returns
    -------
    (str, str)
        The backend (``"python"`` or ``"c"``) and a short reason ("" unless ``backend`` is ``"auto"``).

    Raises
    ------
    UsageError
        An unknown backend, or ``"c"`` and no C compiler.

    Examples
    --------
    >>> class D: faults = ()
    >>> resolve_backend(D(), "auto", "rk4", compiler=True)
    ('c', 'auto: a C compiler was found')
    >>> resolve_backend(D(), "auto", "bdf", compiler=True)
    ('python', 'auto: method bdf runs on the python backend only')
    """
    if backend not in BACKEND_CHOICES:
        raise UsageError(f"unknown backend {backend!r}, expected one of {', '.join(BACKEND_CHOICES)}", option=option)
    if compiler is None and backend in ("auto", "c"):
        from mascot.codegen.toolchain import have_compiler

        compiler = have_compiler()
    if backend == "c" and not compiler:
        raise UsageError("the c backend compiles a simulator, and no C compiler (cc, gcc, clang or $CC) and make "
                         "were found on PATH; use --backend python or auto", option=option)
    if backend != "auto":
        return backend, ""
    if design.faults:
        return "python", "auto: the design schedules [[faults]], which only the python backend simulates"
    if method not in C_METHODS:
        return "python", f"auto: method {method} runs on the python backend only"
    if not compiler:
        return "python", "auto: no C compiler (cc, gcc, clang or $CC) and make found"
    if work is not None and work < AUTO_MIN_WORK and method in PYTHON_METHODS:
        return "python", "auto: a short run (the CasADi backend is done before a C build would be)"
    return "c", "auto: a C compiler was found"


def simulate_design(design, *, variant: str | None = None, observer: bool = True, network: bool = True,
                    t_final: float | None = None, step: float | None = None, output_step: float | None = None,
                    backend: str = "auto", method: str = "rk4", progress: Callable[[float], None] | None = None,
                    loop: Any = None, partial: bool = False, **c_options: Any) -> Run:
    """Simulate ``design``'s closed loop on ``backend``; see the module docstring.

    The library's equivalent of ``mascot simulate`` without its files: by default the
    design's own horizon, step and sample spacing, on the backend ``"auto"`` chooses.

    Parameters
    ----------
    design : Design
    variant : str, optional
        Controller variant (None: each agent's own).
    observer, network : bool
        With the HODO, with the RBF networks.
    t_final, step, output_step : float, optional
        Horizon, integration step (the grid for adaptive methods) and sample spacing, s
        (default: the design's ``[simulation]`` and :func:`.output_grid.output_step_for`).
    backend : {"auto", "python", "c"}
        ``"auto"``: :func:`resolve_backend` for this run.
    method : str
        One of the backend's :data:`METHODS`.
    progress : callable(t), optional
        Called as the simulation advances.
    loop : ClosedLoop, optional
        The loop of these options, when the caller has built it already.
    partial : bool
        On Ctrl-C (SIGINT) during the run, return the samples computed so far, marked
        ``interrupted`` (``mascot simulate`` documents this). By default an interrupted
        run raises :class:`KeyboardInterrupt` instead, so that no caller can mistake a
        truncated run for a finished one (a report, a sweep case).
    **c_options
        Passed to the c backend (:func:`.compiled.backend.simulate_c`: ``project``, a
        built simulator's folder; ``started``, a run of :func:`start_compiled`; ``states``).

    Returns
    -------
    Run

    Raises
    ------
    KeyboardInterrupt
        The run was interrupted and ``partial`` is False.
    UsageError
        An unknown backend or method, or ``"c"`` for a design with faults or without a compiler.
    DesignError
        The run's steps, arithmetic or recorded samples exceed the limits (:mod:`.run_size`).

    Examples
    --------
    >>> import mascot
    >>> d = mascot.load_design()
    >>> run = mascot.simulate_design(d, t_final=0.01, backend="python")
    >>> run.backend, len(run.result.t)
    ('python', 11)
    """
    from .run_size import check_runs
    from .output_grid import output_step_for

    T = design.simulation.t_final if t_final is None else t_final
    h = design.simulation.step if step is None else step
    dt = output_step_for(T, h) if output_step is None else output_step
    used, reason = resolve_backend(design, backend, method, work=run_work(design, T, h), option="backend")
    # a last guard for library callers; commands check their own runs up front, naming their options
    check_runs(design, T, h, dt, [used != "c" or bool(c_options.get("states", True))])
    run = _dispatch(design, variant=variant, observer=observer, network=network, t_final=T, step=h,
                    output_step=dt, backend=used, method=method, progress=progress, loop=loop, **c_options)
    run = Run(run.result, run.phases, used, reason)
    if run.result.interrupted and not partial:
        raise KeyboardInterrupt
    return run


def _dispatch(design, *, variant, observer, network, t_final, step, output_step, backend, method, progress, loop,
              **c_options) -> Run:
    check_backend(design, backend, method)
    if backend == "c":
        from .compiled.backend import simulate_c

        return Run(simulate_c(design, t_final, step, variant=variant, observer=observer, network=network,
                              output_step=output_step, progress=progress, loop=loop, method=method, **c_options))
    if design.faults:
        from .fault_run import simulate_with_faults

        _, result, phases = simulate_with_faults(design, variant, observer=observer, network=network,
                                                 t_final=t_final, step=step, output_step=output_step,
                                                 method=method, progress=progress)
        return Run(result, phases)
    from .simulation import simulate

    if loop is None:
        from mascot.symbolic.closed_loop import build_closed_loop

        loop = build_closed_loop(design, variant, observer=observer, network=network)
    return Run(simulate(loop, t_final, step, method=method, output_step=output_step, progress=progress))


def start_compiled(design, t_final: float, step: float, *, project: Path, output_step: float | None = None,
                   method: str = "rk4", states: bool = True, states_every: int | None = None):
    """Start a compiled run now (it runs in its own process while the caller works); pass the handle to
    :func:`simulate_design` as ``started=`` (with ``backend="c"`` and the same options) to finish it.

    The caller must ``close()`` a handle it does not finish (``try``/``finally``).
    """
    from .compiled.backend import start_c

    check_backend(design, "c", method)
    return start_c(design, t_final, step, project=project, output_step=output_step, method=method, states=states,
                   states_every=states_every)


def run_compiled_batch(project: Path, inputs: list[Path], folder: Path, *, t_final: float, step: float,
                       method: str = "rk4", signals: tuple[str, ...],
                       shape: tuple[int, int]) -> tuple[list, int]:
    """Run a built simulator once per runtime inputs file, all in one ``mascot_sim --batch`` process.

    The runs take the sampling rule (:func:`.output_grid.output_step_for`) and the method's
    tolerances (:func:`.compiled.backend.adaptive_options`) of :func:`simulate_design`; each
    records ``signals`` (names of :data:`.compiled.raw_trajectory.SIGNALS`).

    Parameters
    ----------
    project : path
        A built project folder (its ``mascot_sim``).
    inputs : list of path
        Runtime inputs files (:func:`.compiled.runtime_inputs.write_inputs`), one per run.
    folder : path
        Where the runs' files and the run list are written.
    t_final, step : float
    method : str
        One of the c backend's :data:`METHODS`.
    signals : tuple of str
    shape : (int, int)
        (N, m), to read y, y^d or z¹.

    Returns
    -------
    (list of (RawRun or None, int), int)
        Per run, in order, its raw run and exit code (:func:`.compiled.simulator_process.run_batch`),
        and the number of samples after t = 0 of a complete run.
    """
    from .compiled.backend import adaptive_options
    from .compiled.simulator_process import BatchRun, run_batch
    from .output_grid import output_step_for, sample_grid

    if method not in C_METHODS:
        raise UsageError(f"unknown method {method!r} for the c backend, expected one of {', '.join(C_METHODS)}",
                         option="--method")
    _, every, samples = sample_grid(t_final, step, output_step_for(t_final, step))
    tol = adaptive_options(method)
    folder = Path(folder)
    runs = [BatchRun(folder / f"signals{k}.bin", step, every, samples, path, signals=tuple(signals), **tol)
            for k, path in enumerate(inputs)]
    return run_batch(Path(project) / "mascot_sim", runs, folder / "runs.txt", shape), samples
