"""The one dispatch of a closed-loop simulation to its backend: python, c, or through faults.

Every command that simulates a design (``mascot simulate``, ``mascot report``, the cases
of ``mascot sweep``) calls :func:`simulate_design`:

* ``"python"``: the CasADi closed loop integrated by :func:`.simulation.simulate`
  (RK4, CVODES or BDF);
* ``"c"``: the generated, compiled simulator (RK4 or Dormand-Prince). It lives in
  :mod:`mascot.codegen.csim`, a layer above this one, so this module never imports it:
  a backend is a plug-in, found in the ``mascot.backends`` entry-point group of the
  installed distributions (pyproject.toml declares ``c = "mascot.codegen.csim:simulate_c"``)
  or registered at run time with :func:`register_backend`;
* a design with ``[[faults]]`` runs phase by phase (:mod:`.fault_run`), on the python
  backend only (:func:`check_backend` refuses ``"c"`` for it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mascot.kernel.errors import DesignError, UsageError

from .methods import C_METHODS, PYTHON_METHODS
from .trajectory import SimulationResult

__all__ = ["BACKENDS", "BACKEND_CHOICES", "PYTHON_METHODS", "C_METHODS", "Run", "register_backend", "check_backend",
           "resolve_backend", "simulate_design"]

#: The simulation backends: CasADi in Python, or the generated C simulator.
BACKENDS = ("python", "c")

#: What a command line accepts: a backend, or ``"auto"`` (:func:`resolve_backend`).
BACKEND_CHOICES = (*BACKENDS, "auto")

#: Steps × states below which ``"auto"`` stays on python: 4e6 is about 1 s of the CasADi
#: RK4 (0.24 µs per state and step for the paper example here); the paper example's
#: 20 s run is 2.9e7.
AUTO_MIN_WORK = 4e6

#: The entry-point group where backends are found.
ENTRY_POINTS = "mascot.backends"

_REGISTERED: dict[str, Callable[..., SimulationResult]] = {}


def register_backend(name: str, runner: Callable[..., SimulationResult]) -> None:
    """Register ``runner(design, t_final, step, *, variant, observer, network, output_step, progress, loop,
    method)`` as the backend ``name`` (used by :mod:`mascot.codegen` for ``"c"``)."""
    if name not in BACKENDS:
        raise UsageError(f"unknown backend {name!r}, expected one of {', '.join(BACKENDS)}", option="backend")
    _REGISTERED[name] = runner


def _runner(name: str) -> Callable[..., SimulationResult]:
    """The registered runner of backend ``name``, else the one its entry point names."""
    if name not in _REGISTERED:
        from importlib.metadata import entry_points

        found = [ep for ep in entry_points(group=ENTRY_POINTS) if ep.name == name]
        if not found:
            raise DesignError(f"the {name} backend is not installed (no {ENTRY_POINTS!r} entry point {name!r}; "
                              "reinstall mascot)")
        _REGISTERED[name] = found[0].load()
    return _REGISTERED[name]


@dataclass(frozen=True)
class Run:
    """One simulation: its result and, for a design with faults, the phases it ran through."""

    result: SimulationResult
    phases: list[tuple[float, float]] | None = None


def check_backend(design, backend: str, method: str, option: str = "--backend") -> None:
    """Refuse an unknown backend, a method the backend lacks, or ``"c"`` for a design with faults.

    Raises
    ------
    UsageError
        Naming ``option`` (the backend) or ``--method``.
    """
    if backend not in BACKENDS:
        raise UsageError(f"unknown backend {backend!r}, expected one of {', '.join(BACKENDS)}", option=option)
    methods = C_METHODS if backend == "c" else PYTHON_METHODS
    if method not in methods:
        raise UsageError(f"unknown method {method!r} for the {backend} backend, expected one of "
                         f"{', '.join(methods)}", option="--method")
    if design.faults and backend != "python":
        raise UsageError("the design schedules [[faults]], which only the python backend simulates", option=option)


def resolve_backend(design, backend: str, method: str, *, compiler: bool,
                    work: float | None = None) -> tuple[str, str]:
    """The backend ``"auto"`` stands for, and why; any other backend is returned as it is.

    ``"auto"`` is ``"c"`` (the compiled simulator) when a C compiler is found, the
    design schedules no ``[[faults]]``, ``method`` is one of :data:`C_METHODS` and the
    run is long enough to repay a first build (``work`` = steps × states of at least
    :data:`AUTO_MIN_WORK`, about 1 s of the CasADi RK4 here; a cold build takes
    2-5 s, a cached one nothing); otherwise ``"python"``. This layer cannot look for a compiler itself (the C backend
    lives in :mod:`mascot.codegen`, a layer above): the caller passes ``compiler``
    (e.g. :func:`mascot.codegen.build.have_compiler`).

    Parameters
    ----------
    design : Design
    backend : {"python", "c", "auto"}
    method : str
    compiler : bool
        A C compiler and make were found.
    work : float, optional
        Integration steps times closed-loop states (None: long enough).

    Returns
    -------
    (str, str)
        The backend (``"python"`` or ``"c"``) and a short reason ("" unless ``backend`` is ``"auto"``).

    Raises
    ------
    UsageError
        An unknown backend (option ``--backend``).

    Examples
    --------
    >>> class D: faults = ()
    >>> resolve_backend(D(), "auto", "rk4", compiler=True)
    ('c', 'auto: a C compiler was found')
    >>> resolve_backend(D(), "auto", "bdf", compiler=True)
    ('python', 'auto: method bdf runs on the python backend only')
    """
    if backend not in BACKEND_CHOICES:
        raise UsageError(f"unknown backend {backend!r}, expected one of {', '.join(BACKEND_CHOICES)}",
                         option="--backend")
    if backend != "auto":
        return backend, ""
    if design.faults:
        return "python", "auto: the design schedules [[faults]], which only the python backend simulates"
    if method not in C_METHODS:
        return "python", f"auto: method {method} runs on the python backend only"
    if not compiler:
        return "python", "auto: no C compiler (cc, gcc, clang or $CC) and make found"
    if work is not None and work < AUTO_MIN_WORK:
        return "python", "auto: a short run (the CasADi backend is done before a C build would be)"
    return "c", "auto: a C compiler was found"


def simulate_design(design, *, variant: str | None, observer: bool, network: bool, t_final: float, step: float,
                    output_step: float, backend: str = "python", method: str = "rk4",
                    progress: Callable[[float], None] | None = None, loop: Any = None, partial: bool = False,
                    **c_options: Any) -> Run:
    """Simulate ``design``'s closed loop on ``backend``; see the module docstring.

    Parameters
    ----------
    design : Design
    variant : str, optional
        Controller variant (None: each agent's own).
    observer, network : bool
        With the HODO, with the RBF networks.
    t_final, step, output_step : float
        Horizon, integration step (the grid for adaptive methods) and sample spacing, s.
    backend : {"python", "c"}
    method : str
        One of :data:`PYTHON_METHODS` or :data:`C_METHODS`.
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
        Passed to the C backend (``project``: a built simulator's folder).

    Returns
    -------
    Run

    Raises
    ------
    KeyboardInterrupt
        The run was interrupted and ``partial`` is False.
    DesignError
        The run's steps, arithmetic or recorded samples exceed the limits (:mod:`.run_size`).
    """
    from .run_size import check_runs

    # a last guard for library callers; commands check their own runs up front, naming their options
    check_runs(design, t_final, step, output_step, [backend != "c" or bool(c_options.get("states", True))])
    run = _dispatch(design, variant=variant, observer=observer, network=network, t_final=t_final, step=step,
                    output_step=output_step, backend=backend, method=method, progress=progress, loop=loop,
                    **c_options)
    if run.result.interrupted and not partial:
        raise KeyboardInterrupt
    return run


def _dispatch(design, *, variant, observer, network, t_final, step, output_step, backend, method, progress, loop,
              **c_options) -> Run:
    check_backend(design, backend, method)
    if backend == "c":
        runner = _runner("c")
        return Run(runner(design, t_final, step, variant=variant, observer=observer, network=network,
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
