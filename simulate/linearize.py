"""Linearisation of the exported systems by automatic differentiation: a ``control.StateSpace``.

:func:`linearize` differentiates the CasADi Functions behind :func:`.control_systems.to_control`
(the closed loop, one controller, one plant) with CasADi's algorithmic differentiation and
returns

.. math::

    \\dot{\\delta x} = A\\,\\delta x + B\\,\\delta u, \\quad \\delta y = C\\,\\delta x + D\\,\\delta u,
    \\qquad A = \\frac{\\partial f}{\\partial x},\\ B = \\frac{\\partial f}{\\partial u},\\
    C = \\frac{\\partial h}{\\partial x},\\ D = \\frac{\\partial h}{\\partial u}

at an operating point (t, x, u), exact to rounding: no finite-difference step (python-control's
own ``linearize`` uses forward differences of step 1e-6). The system is time varying
(y^d(t) or d(t) from the design): the linearisation freezes t. Operating points:

- a time t >= 0: the state of mascot's simulation of the design's nominal closed loop at t
  (:func:`mascot.simulate.simulation.simulate`; ``[[faults]]`` are not applied, like the
  export), with the inputs the design gives there (y^d(t), d(t, x), the controls u_i
  and measurements an agent's controller and plant see); t = 0 is the initial state;
- an :class:`OperatingPoint` (or a mapping with ``x``, ``u``, ``t``), e.g. an equilibrium
  the caller knows: :func:`linearize` does not check that f vanishes there.

:func:`linearized_poles` gives the poles of the linearised closed loop at the end of a short
simulation (the eigenvalues of A, ``control.poles``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from mascot.kernel.errors import SolverError, UsageError
from mascot.design.resolved import Design

from .system_functions import SystemFunctions, scaled_design, system_functions

if TYPE_CHECKING:  # python-control is imported when a system is made (about 1 s)
    import control

__all__ = ["MAX_STATES", "OperatingPoint", "operating_point", "jacobians", "linearize", "linearized_poles"]

#: The largest system :func:`linearize` returns: A is dense (5000 states: 200 MB).
MAX_STATES = 5000


@dataclass(frozen=True)
class OperatingPoint:
    """A point (t, x, u) of an exported system, in its state and input order.

    Attributes
    ----------
    t : float
        Time, s (the linearisation freezes it).
    x : ndarray
        State, in the order of the system's ``state_labels``.
    u : ndarray
        Inputs, in the order of its ``input_labels``.
    """

    t: float
    x: np.ndarray
    u: np.ndarray


def _options(part: str, agent: int | None, variant: str | None, observer: bool, network: bool, leader: str,
             disturbances: str, params: Mapping[str, float] | None) -> dict[str, Any]:
    return dict(part=part, agent=agent, variant=variant, observer=observer, network=network, leader=leader,
                disturbances=disturbances, params=params)


def _simulated_state(design: Design, t: float, *, variant: str | None, observer: bool, network: bool,
                     params: Mapping[str, float] | None, method: str, step: float | None) -> np.ndarray:
    """w(t) of mascot's simulation of the nominal closed loop (the step shortened so that t is a step).

    ``params`` were checked by the caller (:func:`.control_systems.system_functions`).
    """
    from mascot.symbolic.closed_loop import build_closed_loop

    from .simulation import simulate

    loop = build_closed_loop(scaled_design(design, params or {}), variant, observer=observer, network=network)
    if t == 0:
        return np.asarray(loop.w0, dtype=float)
    h = float(design.simulation.step if step is None else step)
    if isinstance(step, bool) or not math.isfinite(h) or h <= 0:
        raise UsageError(f"must be a finite number > 0, found {step!r}", option="step")
    h = t / max(1, math.ceil(t / h - 1e-9))
    result = simulate(loop, t, h, method=method, output_step=t)
    if result.diverged or result.t.size < 2:
        raise SolverError(f"the simulation stopped before t = {t:g} s: {result.message or 'diverged'}")
    return result.w[-1]


def operating_point(design: Design, t: float, *, part: str = "closed-loop", agent: int | None = None,
                    variant: str | None = None, observer: bool = True, network: bool = True, leader: str = "input",
                    disturbances: str = "design", params: Mapping[str, float] | None = None, method: str = "rk4",
                    step: float | None = None) -> OperatingPoint:
    """The point of the exported system where the design's simulated closed loop is at time ``t``.

    Parameters
    ----------
    design : Design
    t : float
        Time >= 0, s. The nominal closed loop is simulated from its initial state to t.
    part, agent, variant, observer, network, leader, disturbances, params
        As :func:`mascot.simulate.control_systems.to_control`.
    method : {"rk4", "cvodes", "bdf"}
        The method of :func:`mascot.simulate.simulation.simulate`.
    step : float, optional
        The integration step (default: the design's ``[simulation] step``), shortened so
        that t is a whole number of steps.

    Returns
    -------
    OperatingPoint
        t; the part's state there; its inputs: y^d(t) (``leader="input"``), d(t, x)
        (``disturbances="inputs"``), and for a controller its measurements, for a plant
        u_i(t) from its controller.

    Raises
    ------
    UsageError
        A bad argument (``at``, ``step``, ``method`` and those of ``to_control``).
    SolverError
        The simulation diverged before t.
    """
    if isinstance(t, bool) or not isinstance(t, (int, float, np.floating, np.integer)) \
            or not math.isfinite(t) or t < 0:
        raise UsageError(f"expected a time >= 0, an OperatingPoint or a dict of t, x, u; found {t!r}", option="at")
    fns = system_functions(design, **_options(part, agent, variant, observer, network, leader, disturbances, params))
    w = _simulated_state(design, float(t), variant=variant, observer=observer, network=network, params=params,
                         method=method, step=step)
    x, u = (np.array(v).ravel() for v in fns.point(float(t), w))
    return OperatingPoint(float(t), x, u)


def _explicit(at: OperatingPoint | Mapping[str, Any], fns: SystemFunctions) -> OperatingPoint:
    """``at`` checked against the sizes of ``fns``."""
    values = {"t": at.t, "x": at.x, "u": at.u} if isinstance(at, OperatingPoint) else at
    unknown = sorted(set(values) - {"t", "x", "u"})
    if unknown:
        raise UsageError(f"unknown key {unknown[0]!r} of the point (expected t, x, u)", option="at")
    t = values.get("t", 0.0)
    if isinstance(t, bool) or not isinstance(t, (int, float, np.floating, np.integer)) or not math.isfinite(t):
        raise UsageError(f"expected a finite time t, found {t!r}", option="at")
    out = []
    for key, names in (("x", fns.states), ("u", fns.inputs)):
        value = values.get(key, None if names else ())
        if value is None:
            raise UsageError(f"the point needs {key} ({len(names)} values)", option="at")
        arr = np.asarray(value, dtype=float).ravel()
        if arr.size != len(names) or not np.all(np.isfinite(arr)):
            raise UsageError(f"{key} must be {len(names)} finite values, found {arr.size}", option="at")
        out.append(arr)
    return OperatingPoint(float(t), out[0], out[1])


def jacobians(fns: SystemFunctions, point: OperatingPoint) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A, B, C, D of ``fns`` at ``point`` (dense), from CasADi's exact Jacobians."""
    t, x, u = ca.MX.sym("t"), ca.MX.sym("x", len(fns.states)), ca.MX.sym("u", len(fns.inputs))
    f, h = fns.update(t, x, u), fns.output(t, x, u)
    jac = ca.Function("mascot_linearize", [t, x, u],
                      [ca.jacobian(f, x), ca.jacobian(f, u), ca.jacobian(h, x), ca.jacobian(h, u)])
    return tuple(np.array(M.full(), dtype=float).reshape(M.shape) for M in jac(point.t, point.x, point.u))


def linearize(design: Design, at: float | OperatingPoint | Mapping[str, Any] = 0.0, *, part: str = "closed-loop",
              agent: int | None = None, variant: str | None = None, observer: bool = True, network: bool = True,
              leader: str = "input", disturbances: str = "design", params: Mapping[str, float] | None = None,
              method: str = "rk4", step: float | None = None, name: str | None = None) -> control.StateSpace:
    """The linearisation of an exported system at ``at``, by automatic differentiation.

    Parameters
    ----------
    design : Design
    at : float or OperatingPoint or dict
        A time >= 0 of the design's simulated nominal closed loop (:func:`operating_point`),
        or an explicit point (``{"x": ..., "u": ..., "t": 0.0}``; ``u`` may be left out
        when the system has no inputs).
    part, agent, variant, observer, network, leader, disturbances, params
        As :func:`mascot.simulate.control_systems.to_control`.
    method, step
        Of the simulation that finds a point in time (:func:`operating_point`).
    name : str, optional
        The name of the StateSpace (default: the exported system's name + ``"_lin"``).

    Returns
    -------
    control.StateSpace
        A, B, C, D as in the module docstring, with the exported system's state, input
        and output names.

    Raises
    ------
    UsageError
        A bad argument, or more than :data:`MAX_STATES` states (option ``part``).
    SolverError
        The simulation to ``at`` diverged.

    Examples
    --------
    >>> import mascot
    >>> lin = mascot.linearize(mascot.load_design(), at=0.0)
    >>> lin.nstates, lin.ninputs, lin.state_labels[0]
    (144, 3, 'agent1.x1[0]')
    """
    import control

    options = _options(part, agent, variant, observer, network, leader, disturbances, params)
    fns = system_functions(design, **options)
    if len(fns.states) > MAX_STATES:
        raise UsageError(f"{len(fns.states)} states: a dense linearisation is limited to {MAX_STATES} "
                         "(export one agent's controller or plant instead)", option="part")
    if isinstance(at, (OperatingPoint, Mapping)):
        point = _explicit(at, fns)
    else:
        point = operating_point(design, at, method=method, step=step, **options)
    A, B, C, D = jacobians(fns, point)
    return control.ss(A, B, C, D, states=list(fns.states), inputs=list(fns.inputs), outputs=list(fns.outputs),
                      name=name or f"{fns.name}_lin")


def linearized_poles(design: Design, at: float = 2.0, **options: Any) -> np.ndarray:
    """The poles of the closed loop linearised at time ``at`` of its simulation (frozen time).

    ``control.poles`` of :func:`linearize` (part ``"closed-loop"``; ``options`` as there),
    sorted by real part, largest first: a positive real part means the frozen-time
    linearisation is unstable there (for a time-varying loop this alone proves nothing).
    """
    import control

    poles = control.poles(linearize(design, at, **options))
    return poles[np.argsort(-poles.real, kind="stable")]
