"""The CasADi Functions behind the python-control systems: the closed loop, a controller, a plant (1).

:func:`system_functions` builds, for one part of a design (:data:`PARTS`), its update and
output Functions from the same per-agent controller and plant Functions the simulator
uses, with the signal names, the initial state and the map from a closed-loop state to
the part's state and inputs (:mod:`.linearize` uses it); :func:`gain_parameters` and
:func:`scaled_design` are the systems' ``params``. The names, parts and parameters are
documented in :mod:`.control_systems`, which wraps these Functions as
``control.NonlinearIOSystem``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from mascot.kernel.errors import UsageError
from mascot.design.resolved import VARIANTS, AgentSpec, Design
from mascot.symbolic.agent import AgentController, controller_function
from mascot.symbolic.closed_loop import leader_function
from mascot.symbolic.plant import disturbance_function, plant_function

__all__ = ["PARTS", "LEADER", "DISTURBANCES", "SystemFunctions", "system_functions", "gain_parameters",
           "scaled_design", "check_options", "check_params"]

#: What :func:`to_control` exports.
PARTS = ("closed-loop", "controller", "plant")
#: Where y^d comes from: an input of the system, or the design's expression inside it.
LEADER = ("input", "design")
#: Where d_i^q comes from: the design's expressions, or inputs of the system.
DISTURBANCES = ("design", "inputs")


@dataclass(frozen=True)
class SystemFunctions:
    """The CasADi Functions and signal names of one exported system.

    Attributes
    ----------
    part : str
        One of :data:`PARTS`.
    agent : int or None
        The agent of a ``"controller"`` or ``"plant"`` (counted from 1).
    update : casadi.Function
        ``(t, x, u) -> (dx)``: the right-hand side.
    output : casadi.Function
        ``(t, x, u) -> (y)``: the outputs.
    states, inputs, outputs : tuple of str
        Signal names, in the order of x, u, y (module docstring).
    x0 : ndarray
        The documented initial state: the design's x_i(0), η(0) with D̂(0) = 0, Ŵ(0) = 0,
        ᾱ(0) = α(0) (19) (:mod:`mascot.symbolic.agent`).
    point : casadi.Function
        ``(t, w) -> (x, u)``: this system's state and inputs when the nominal closed loop
        (its layout, the design's y^d and d) is at state w at time t.
    name : str
        The python-control system name.
    """

    part: str
    agent: int | None
    update: ca.Function
    output: ca.Function
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    x0: np.ndarray
    point: ca.Function
    name: str


# ----------------------------------------------------------------------------- parameters

def gain_parameters(design: Design, *, observer: bool = True, network: bool = True) -> dict[str, float]:
    """The ``params`` of the exported systems and their defaults (every factor 1.0).

    Examples
    --------
    >>> from mascot.design.loader import load_design
    >>> sorted(gain_parameters(load_design()))
    ['C1_scale', 'C2_scale', 'Gamma2_scale', 'Upsilon1_scale', 'lambda2_scale', 'observer2_bandwidth']
    """
    n = design.system.order
    names = [f"C{q}_scale" for q in range(1, n + 1)] + [f"Upsilon{q}_scale" for q in range(1, n)]
    obs = sorted({q for a in design.agents if observer and a.observer for q in a.observer.subsystems})
    net = sorted({q for a in design.agents if network and a.network for q in a.network.subsystems})
    names += [f"Gamma{q}_scale" for q in net] + [f"lambda{q}_scale" for q in net]
    names += [f"observer{q}_bandwidth" for q in obs]
    return {name: 1.0 for name in names}


def check_params(params: Mapping[str, Any] | None, defaults: dict[str, float], *, strict: bool) -> dict[str, float]:
    """``defaults`` updated by ``params``; unknown keys refused when ``strict`` (else ignored)."""
    if params is None:
        return dict(defaults)
    if not isinstance(params, Mapping):
        raise UsageError(f"expected a dict of gain factors, found {type(params).__name__}", option="params")
    out = dict(defaults)
    for key, value in params.items():
        if key not in defaults:
            if strict:
                raise UsageError(f"unknown parameter {key!r} (known: {', '.join(sorted(defaults))})",
                                 option="params")
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                or not math.isfinite(value) or value <= 0:
            raise UsageError(f"{key} must be a finite number > 0, found {value!r}", option="params")
        out[key] = float(value)
    return out


def scaled_design(design: Design, params: Mapping[str, float]) -> Design:
    """``design`` with its gains multiplied by the factors of :func:`gain_parameters` (module docstring).

    Returns ``design`` itself when every factor is 1.
    """
    factor = {k: float(v) for k, v in params.items() if float(v) != 1.0}
    if not factor:
        return design

    def scaled(a: AgentSpec) -> AgentSpec:
        C = tuple(c * factor.get(f"C{q}_scale", 1.0) for q, c in enumerate(a.C, start=1))
        Upsilon = tuple(u * factor.get(f"Upsilon{q}_scale", 1.0) for q, u in enumerate(a.Upsilon, start=1))
        obs, net = a.observer, a.network
        if obs is not None:
            gains = {q: tuple(k * factor.get(f"observer{q}_bandwidth", 1.0) ** ell for ell, k in enumerate(ks, start=1))
                     for q, ks in obs.gains.items()}
            obs = dataclasses.replace(obs, gains=gains)
        if net is not None:
            net = dataclasses.replace(
                net, learning_gain={q: g * factor.get(f"Gamma{q}_scale", 1.0) for q, g in net.learning_gain.items()},
                leakage={q: lam * factor.get(f"lambda{q}_scale", 1.0) for q, lam in net.leakage.items()})
        return dataclasses.replace(a, C=C, Upsilon=Upsilon, observer=obs, network=net)

    return dataclasses.replace(design, agents=tuple(scaled(a) for a in design.agents))


# ----------------------------------------------------------------------------- names

def _x_names(n: int, m: int, prefix: str = "") -> list[str]:
    return [f"{prefix}x{q}[{k}]" for q in range(1, n + 1) for k in range(m)]


def _xi_names(c: AgentController, prefix: str = "") -> list[str]:
    """Names of ξ in its layout order: η^q, Ŵ^q, ᾱ^q blocks sorted by where they start."""
    blocks = [(sl, f"eta{q}") for q, sl in c.layout.eta.items()] + [(sl, f"W{q}") for q, sl in c.layout.W.items()]
    blocks += [(sl, f"alpha_bar{q}") for q, sl in c.layout.alpha_bar.items()]
    names = []
    for sl, base in sorted(blocks, key=lambda b: b[0].start):
        names += [f"{prefix}{base}[{j}]" for j in range(sl.stop - sl.start)]
    if len(names) != c.layout.size:  # the layout is contiguous (agent._layout): a programming error otherwise
        raise RuntimeError(f"internal layout of {len(names)} names for {c.layout.size} states")
    return names


def _vec(prefix: str, size: int) -> list[str]:
    return [f"{prefix}[{k}]" for k in range(size)]


def _system_name(design: Design) -> str:
    return design.name.replace(".", "_") or "mascot"


# ----------------------------------------------------------------------------- checks

def check_options(design: Design, part: str, agent: int | None, variant: str | None, leader: str,
                   disturbances: str) -> None:
    if not isinstance(design, Design):
        raise UsageError(f"expected a mascot Design (mascot.load_design), found {type(design).__name__}",
                         option="design")
    if part not in PARTS:
        raise UsageError(f"unknown part {part!r}, expected one of {', '.join(PARTS)}", option="part")
    if part == "closed-loop":
        if agent is not None:
            raise UsageError("an agent is chosen only for part 'controller' or 'plant'", option="agent")
    elif isinstance(agent, bool) or not isinstance(agent, (int, np.integer)) \
            or not 1 <= agent <= len(design.agents):
        raise UsageError(f"part {part!r} needs an agent 1..{len(design.agents)}, found {agent!r}", option="agent")
    if variant is not None and variant not in VARIANTS:
        raise UsageError(f"unknown variant {variant!r}, expected one of {', '.join(VARIANTS)} or None",
                         option="variant")
    if leader not in LEADER:
        raise UsageError(f"unknown leader {leader!r}, expected one of {', '.join(LEADER)}", option="leader")
    if disturbances not in DISTURBANCES:
        raise UsageError(f"unknown disturbances {disturbances!r}, expected one of {', '.join(DISTURBANCES)}",
                         option="disturbances")


# ----------------------------------------------------------------------------- functions

def system_functions(design: Design, part: str = "closed-loop", *, agent: int | None = None,
                     variant: str | None = None, observer: bool = True, network: bool = True,
                     leader: str = "input", disturbances: str = "design",
                     params: Mapping[str, float] | None = None) -> SystemFunctions:
    """The CasADi Functions and names of one exported system (see the module docstring).

    Parameters
    ----------
    design : Design
    part, agent, variant, observer, network, leader, disturbances
        As :func:`to_control`.
    params : dict, optional
        Gain factors (:func:`gain_parameters`) to build with.

    Returns
    -------
    SystemFunctions

    Raises
    ------
    UsageError
        A bad argument, named (``part``, ``agent``, ``variant``, ``leader``,
        ``disturbances``, ``params``).
    """
    check_options(design, part, agent, variant, leader, disturbances)
    scales = check_params(params, gain_parameters(design, observer=observer, network=network), strict=True)
    design = scaled_design(design, scales)
    variants = [variant or a.variant for a in design.agents]
    ctrls = [controller_function(design, a, variant=v, observer=observer, network=network)
             for a, v in zip(design.agents, variants)]
    d_in = disturbances == "inputs"
    plants = [plant_function(design, a, disturbance_input=d_in) for a in design.agents]
    net = _Network(design, ctrls, plants)
    if part == "closed-loop":
        return _closed_loop(design, net, leader == "input", d_in)
    if part == "controller":
        return _controller(design, net, int(agent))
    return _plant(design, net, int(agent), d_in)


@dataclass(frozen=True)
class _Network:
    """The per-agent Functions of one design and the nominal closed-loop layout (as build_closed_loop)."""

    design: Design
    ctrls: list[AgentController]
    plants: list[ca.Function]

    def dist(self, i: int) -> ca.Function:
        """The design's d_i(t, x_i) (:func:`~mascot.symbolic.plant.disturbance_function`), agent i from 1."""
        return disturbance_function(self.design, self.design.agents[i - 1])

    @property
    def offsets(self) -> list[int]:
        """Where x_i starts in w, i = 1..N, and the size of w last."""
        nm, at, out = self.design.system.order * self.design.system.dim, 0, []
        for c in self.ctrls:
            out.append(at)
            at += nm + c.layout.size
        return out + [at]

    def x0(self) -> np.ndarray:
        """w(0): the design's x_i(0) and each controller's documented ξ_i(0) at y^d(0)."""
        m = self.design.system.dim
        yd0 = np.array(leader_function(self.design)(0.0)).ravel()
        x0 = [np.asarray(a.initial_state, dtype=float) for a in self.design.agents]
        parts = []
        for c, x_i0 in zip(self.ctrls, x0):
            xn0 = np.concatenate([x0[j - 1][:m] for j in c.neighbours]) if c.neighbours else np.zeros(0)
            parts += [x_i0, np.array(c.init(*([x_i0, xn0, yd0] if c.pinned else [x_i0, xn0]))).ravel()]
        return np.concatenate(parts)

    def agent_call(self, i: int, x_i: ca.MX, xn: list[ca.MX], yd: ca.MX | None, xi: ca.MX) -> tuple[ca.MX, ...]:
        """(u_i, ξ̇_i, z_i^1) of agent i's controller at its measurements."""
        c = self.ctrls[i - 1]
        xn_v = ca.vertcat(*xn) if xn else ca.MX(0, 1)
        args = [x_i, xn_v, yd] if c.pinned else [x_i, xn_v]
        u, dxi = c.function(*args, xi)
        return u, dxi, c.consensus(*args)


def _closed_loop(design: Design, net: _Network, yd_in: bool, d_in: bool) -> SystemFunctions:
    n, m, N = design.system.order, design.system.dim, len(design.agents)
    off = net.offsets
    t, w = ca.MX.sym("t"), ca.MX.sym("w", off[-1])
    v = ca.MX.sym("v", (m if yd_in else 0) + (N * n * m if d_in else 0))
    yd = v[:m] if yd_in else leader_function(design)(t)
    d0 = m if yd_in else 0
    x = [w[off[i]:off[i] + n * m] for i in range(N)]
    xi = [w[off[i] + n * m:off[i + 1]] for i in range(N)]
    dw, ys, zs, us = [], [], [], []
    for i in range(1, N + 1):
        c = net.ctrls[i - 1]
        u_i, dxi_i, z_i = net.agent_call(i, x[i - 1], [x[j - 1][:m] for j in c.neighbours], yd, xi[i - 1])
        if d_in:
            d_i = v[d0 + (i - 1) * n * m:d0 + i * n * m]
            dx_i = net.plants[i - 1](t, x[i - 1], u_i, d_i)
        else:
            dx_i = net.plants[i - 1](t, x[i - 1], u_i)
        dw += [dx_i, dxi_i]
        ys.append(x[i - 1][:m])
        zs.append(z_i)
        us.append(u_i)
    update = ca.Function("mascot_control_closed_loop", [t, w, v], [ca.vertcat(*dw)], ["t", "x", "u"], ["dx"])
    output = ca.Function("mascot_control_closed_loop_out", [t, w, v], [ca.vertcat(*ys, *zs, *us)],
                         ["t", "x", "u"], ["y"])
    states = []
    for i, c in enumerate(net.ctrls, start=1):
        states += _x_names(n, m, f"agent{i}.") + _xi_names(c, f"agent{i}.")
    inputs = (_vec("yd", m) if yd_in else []) + (
        [s for i in range(1, N + 1) for q in range(1, n + 1) for s in _vec(f"agent{i}_d{q}", m)] if d_in else [])
    s = design.system.inputs
    outputs = [s_ for i in range(1, N + 1) for s_ in _vec(f"agent{i}_y", m)]
    outputs += [s_ for i in range(1, N + 1) for s_ in _vec(f"agent{i}_z1", m)]
    outputs += [s_ for i in range(1, N + 1) for s_ in _vec(f"agent{i}_u", s)]
    parts = ([leader_function(design)(t)] if yd_in else []) + (
        [net.dist(i + 1)(t, x[i]) for i in range(N)] if d_in else [])
    point = ca.Function("mascot_control_point", [t, w], [w, ca.vertcat(*parts) if parts else ca.MX(0, 1)],
                        ["t", "w"], ["x", "u"])
    return SystemFunctions("closed-loop", None, update, output, tuple(states), tuple(inputs), tuple(outputs),
                           net.x0(), point, _system_name(design))


def _controller(design: Design, net: _Network, i: int) -> SystemFunctions:
    n, m = design.system.order, design.system.dim
    c = net.ctrls[i - 1]
    t, xi = ca.MX.sym("t"), ca.MX.sym("xi", c.layout.size)
    v = ca.MX.sym("v", n * m + len(c.neighbours) * m + (m if c.pinned else 0))  # [x; y_j...; (yd)]
    x = v[:n * m]
    xn = [v[n * m + k * m:n * m + (k + 1) * m] for k in range(len(c.neighbours))]
    yd = v[v.shape[0] - m:] if c.pinned else None
    u, dxi, _ = net.agent_call(i, x, xn, yd, xi)
    update = ca.Function("mascot_control_controller", [t, xi, v], [dxi], ["t", "x", "u"], ["dx"])
    output = ca.Function("mascot_control_controller_out", [t, xi, v], [u], ["t", "x", "u"], ["y"])
    inputs = _x_names(n, m) + [s for j in c.neighbours for s in _vec(f"agent{j}_y", m)] + (
        _vec("yd", m) if c.pinned else [])
    outputs = _vec("u", design.system.inputs)
    off = net.offsets
    tw, w = ca.MX.sym("t"), ca.MX.sym("w", off[-1])
    meas = [w[off[i - 1]:off[i - 1] + n * m]] + [w[off[j - 1]:off[j - 1] + m] for j in c.neighbours]
    if c.pinned:
        meas.append(leader_function(design)(tw))
    point = ca.Function("mascot_control_point", [tw, w], [w[off[i - 1] + n * m:off[i]], ca.vertcat(*meas)],
                        ["t", "w"], ["x", "u"])
    return SystemFunctions("controller", i, update, output, tuple(_xi_names(c)), tuple(inputs), tuple(outputs),
                           net.x0()[off[i - 1] + n * m:off[i]], point, f"controller{i}")


def _plant(design: Design, net: _Network, i: int, d_in: bool) -> SystemFunctions:
    n, m, s = design.system.order, design.system.dim, design.system.inputs
    t, x = ca.MX.sym("t"), ca.MX.sym("x", n * m)
    v = ca.MX.sym("u", s + (n * m if d_in else 0))
    p = net.plants[i - 1]
    dx = p(t, x, v[:s], v[s:]) if d_in else p(t, x, v[:s])
    update = ca.Function("mascot_control_plant", [t, x, v], [dx], ["t", "x", "u"], ["dx"])
    output = ca.Function("mascot_control_plant_out", [t, x, v], [x], ["t", "x", "u"], ["y"])
    inputs = _vec("u", s) + ([z for q in range(1, n + 1) for z in _vec(f"d{q}", m)] if d_in else [])
    off = net.offsets
    tw, w = ca.MX.sym("t"), ca.MX.sym("w", off[-1])
    c = net.ctrls[i - 1]
    x_i = w[off[i - 1]:off[i - 1] + n * m]
    u_i = net.agent_call(i, x_i, [w[off[j - 1]:off[j - 1] + m] for j in c.neighbours],
                         leader_function(design)(tw) if c.pinned else None, w[off[i - 1] + n * m:off[i]])[0]
    point = ca.Function("mascot_control_point", [tw, w],
                        [x_i, ca.vertcat(u_i, *([net.dist(i)(tw, x_i)] if d_in else []))], ["t", "w"], ["x", "u"])
    return SystemFunctions("plant", i, update, output, tuple(_x_names(n, m)), tuple(inputs), tuple(_x_names(n, m)),
                           np.asarray(design.agents[i - 1].initial_state, dtype=float), point, f"plant{i}")
