"""The closed loop, one agent's controller and one agent's plant (1) as python-control systems.

:func:`to_control` returns a ``control.NonlinearIOSystem`` whose update and output
functions call CasADi Functions built here from the same per-agent controller
(:func:`mascot.symbolic.agent.controller_function`) and plant
(:func:`mascot.symbolic.plant.plant_function`) Functions the simulator uses;
:func:`~.system_functions.system_functions` returns those Functions with the signal names, the initial
state and the map from a closed-loop state to the part's state and inputs (used by
:mod:`.linearize`). python-control is used through its public API only (``control.nlsys``).

Parts
-----
``"closed-loop"``
    The N agents over the design's graph, state w = [x_1; ξ_1; x_2; ξ_2; ...] in the
    order of :func:`mascot.symbolic.closed_loop.build_closed_loop` (ξ_i = [η_i; Ŵ_i; ᾱ_i]).
    Inputs: ``yd[k]`` (the leader output y^d, with ``leader="input"``) and
    ``agent<i>_d<q>[k]`` (every d_i^q, q = 1..n, with ``disturbances="inputs"``).
    Outputs: every ``agent<i>_y[k]`` (y_i = x_i^1), then every ``agent<i>_z1[k]``
    (z_i^1 of (16)), then every ``agent<i>_u[k]``.
``"controller"`` (``agent=i``)
    State ξ_i. Inputs: what the agent measures, its own state ``x<q>[k]``, the outputs
    ``agent<j>_y[k]`` of its neighbours j (a_ij > 0, increasing j) and, when pinned
    (h_i > 0), ``yd[k]``. Outputs ``u[k]``, the control of (63).
``"plant"`` (``agent=i``)
    State x_i = [x^1; ...; x^n] of (1). Inputs ``u[k]`` and, with
    ``disturbances="inputs"``, ``d<q>[k]``. Outputs: the whole state ``x<q>[k]`` (what
    the agent's own controller measures; ``x1`` is y_i, what its neighbours receive).

State names: ``x<q>[k]`` (component k of x^q, counted from 0 as in the design's
expressions), ``eta<q>[j]`` (the HODO states η^q = [η^{q1}; ...; η^{qr}] of (9),
j = (ℓ − 1) m + k), ``W<q>[j]`` (the weights Ŵ^q of (5), j = k ι + rule),
``alpha_bar<q>[k]`` (the DSC filter ᾱ^q of (19)); in the closed loop each is prefixed
``agent<i>.`` (``agent1.x1[0]``). python-control allows a dot in state names only, hence
``agent<i>_y`` for signals (its ``interconnect`` names the states of a subsystem
``plant1_x1[0]``).

The leader: the laws use y^d itself and none of its derivatives (the controller
Functions take ``yd`` only, :mod:`mascot.symbolic.agent`), so ``yd`` is the only leader
input; ``leader="design"`` evaluates the design's y^d(t) inside instead (a system without
that input, which reproduces ``mascot simulate`` without an input signal to interpolate).

Parameters of the systems (python-control ``params``), all factors on the design's
values, default 1: ``C<q>_scale`` (C_i^q, q = 1..n), ``Upsilon<q>_scale`` (Υ_i^q, q =
1..n − 1), ``Gamma<q>_scale`` and ``lambda<q>_scale`` (Γ_i^q and λ_i^q of a network
subsystem), ``observer<q>_bandwidth`` (ω: k^{qℓ} → ω^ℓ k^{qℓ}, which moves every root of
the observer polynomial, the eigenvalues of K^q of (14), by the factor ω). A value other
than the design's rebuilds the CasADi Functions once (then cached per value).

Not exported: ``[[faults]]`` (the nominal loop of the design is exported; model a fault
in python-control), the compiled simulator.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from mascot.kernel.errors import UsageError
from mascot.design.resolved import Design
from .system_functions import SystemFunctions, check_options, check_params, gain_parameters, system_functions

if TYPE_CHECKING:  # python-control is imported when a system is made (about 1 s)
    import control

__all__ = ["to_control", "initial_state"]

_PARAM_CACHE = 16  # rebuilt Functions kept per exported system (one per distinct params value)


# ----------------------------------------------------------------------------- python-control

class _Evaluator:
    """``f(t, x, u)`` through CasADi's buffer interface (about 7x less call overhead than ``f(t, x, u)`` here).

    Not re-entrant: the arguments are copied into arrays allocated once.
    """

    def __init__(self, f: ca.Function):
        self._t, self._x, self._u = np.zeros(1), np.zeros(f.size1_in(1)), np.zeros(f.size1_in(2))
        self._out = np.zeros(f.size1_out(0))
        self._buf, self._eval = f.buffer()
        for k, arr in enumerate((self._t, self._x, self._u)):
            self._buf.set_arg(k, memoryview(arr))
        self._buf.set_res(0, memoryview(self._out))

    def __call__(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        self._t[0] = t
        self._x[:] = np.ravel(x)
        self._u[:] = np.ravel(u)
        self._eval()
        return self._out.copy()


class _Functions:
    """The update and output of an exported system for each value of ``params`` it is called with.

    The Functions of a value other than the first are built on first use (:func:`system_functions`)
    and kept (at most :data:`_PARAM_CACHE` values).
    """

    def __init__(self, build: Callable[[dict[str, float]], SystemFunctions], defaults: dict[str, float],
                 start: dict[str, float], first: SystemFunctions):
        self._build, self._defaults, self._names = build, defaults, tuple(defaults)
        self._cache = {self._key(start): self._evaluators(first)}

    @staticmethod
    def _evaluators(f: SystemFunctions) -> tuple[_Evaluator, _Evaluator]:
        return _Evaluator(f.update), _Evaluator(f.output)

    def _key(self, params: Mapping[str, Any]) -> tuple:
        return tuple(params.get(k, self._defaults[k]) for k in self._names)

    def _get(self, params: Mapping[str, Any] | None) -> tuple[_Evaluator, _Evaluator]:
        key = self._key(params or {})
        hit = self._cache.get(key)
        if hit is None:
            hit = self._evaluators(self._build(check_params(params, self._defaults, strict=False)))
            if len(self._cache) >= _PARAM_CACHE:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = hit
        return hit

    def update(self, t: float, x: np.ndarray, u: np.ndarray, params: Mapping[str, Any] | None) -> np.ndarray:
        return self._get(params)[0](t, x, u)

    def output(self, t: float, x: np.ndarray, u: np.ndarray, params: Mapping[str, Any] | None) -> np.ndarray:
        return self._get(params)[1](t, x, u)


def to_control(design: Design, part: str = "closed-loop", *, agent: int | None = None, variant: str | None = None,
               observer: bool = True, network: bool = True, leader: str = "input", disturbances: str = "design",
               params: Mapping[str, float] | None = None, name: str | None = None) -> control.NonlinearIOSystem:
    """One part of ``design`` as a ``control.NonlinearIOSystem`` (see the module docstring).

    Parameters
    ----------
    design : Design
    part : {"closed-loop", "controller", "plant"}
        The N agents over the graph, agent ``agent``'s controller, or its plant (1).
    agent : int, optional
        The agent (1..N) of a ``"controller"`` or ``"plant"``.
    variant : {"as-printed", "tracking"}, optional
        The controller variant of every agent (None: each agent's own).
    observer, network : bool
        With the HODO, with the RBF networks.
    leader : {"input", "design"}
        y^d as the input ``yd[k]``, or the design's y^d(t) inside the system.
    disturbances : {"design", "inputs"}
        d_i^q from the design's expressions, or as inputs (``agent<i>_d<q>[k]`` of the
        closed loop, ``d<q>[k]`` of a plant); Δf stays the design's either way.
    params : dict, optional
        Starting values of the system's ``params`` (:func:`gain_parameters`: gain
        factors, default 1). A plant has none.
    name : str, optional
        The system name (default: the design's name, ``controller<i>``, ``plant<i>``).

    Returns
    -------
    control.NonlinearIOSystem
        Continuous time; ``updfcn`` and ``outfcn`` evaluate CasADi Functions. The initial
        state is :func:`initial_state` with the same arguments.

    Raises
    ------
    UsageError
        A bad argument, named by its option.

    Examples
    --------
    >>> import control, mascot
    >>> design = mascot.load_design()
    >>> loop = mascot.to_control(design)
    >>> loop.nstates, loop.ninputs, loop.noutputs
    (144, 3, 36)
    >>> loop.state_labels[0], loop.input_labels[0], loop.output_labels[0]
    ('agent1.x1[0]', 'yd[0]', 'agent1_y[0]')
    """
    import control

    check_options(design, part, agent, variant, leader, disturbances)
    defaults = {} if part == "plant" else gain_parameters(design, observer=observer, network=network)
    start = check_params(params, defaults, strict=True)
    options = dict(part=part, agent=agent, variant=variant, observer=observer, network=network, leader=leader,
                   disturbances=disturbances)
    first = system_functions(design, params=start, **options)
    functions = _Functions(lambda p: system_functions(design, params=p, **options), defaults, start, first)
    if name is not None and (not isinstance(name, str) or "." in name or not name):
        raise UsageError(f"expected a system name without '.', found {name!r}", option="name")
    return control.nlsys(functions.update, functions.output, inputs=list(first.inputs), outputs=list(first.outputs),
                         states=list(first.states), params=start, name=name or first.name, dt=0)


def initial_state(design: Design, part: str = "closed-loop", *, agent: int | None = None, variant: str | None = None,
                  observer: bool = True, network: bool = True, leader: str = "input", disturbances: str = "design",
                  params: Mapping[str, float] | None = None) -> np.ndarray:
    """The initial state of the system :func:`to_control` exports with the same arguments.

    The design's x_i(0) and the documented initial internal states (:mod:`mascot.symbolic.agent`),
    equal to ``build_closed_loop(...).w0`` for the closed loop.
    """
    return system_functions(design, part, agent=agent, variant=variant, observer=observer, network=network,
                            leader=leader, disturbances=disturbances, params=params).x0.copy()
