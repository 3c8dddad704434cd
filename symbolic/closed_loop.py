"""The closed loop of N agents: plant (1) + controller, assembled over the graph.

:func:`build_closed_loop` returns a :class:`ClosedLoop`: one CasADi right-hand side
``rhs(t, w) -> dw`` for the whole network and the layout of ``w``, plus a Function
of the signals the simulation reports. Per-agent controller and plant Functions are
built once per distinct agent (:mod:`.agent`), and the network-wide RHS calls them,
so its size grows with N and the number of edges, not with N².
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from mascot.design.resolved import Design

from .agent import controller_function
from .consensus import consensus_error
from mascot.design.expressions import parse_vector
from .laws import check_variant
from .plant import plant_function

__all__ = ["AgentLayout", "ClosedLoop", "PhaseFaults", "noise_signal", "NOISE_TERMS", "build_closed_loop", "leader_function"]


@dataclass(frozen=True)
class AgentLayout:
    """Where agent i's quantities sit in the closed-loop state ``w``.

    Attributes
    ----------
    x : slice
        x_i = [x_i^1; ...; x_i^n] (n m values).
    eta : dict of int to slice
        q -> η_i^q = [η^{q1}; ...; η^{qr}] (m r values), observer subsystems.
    W : dict of int to slice
        q -> Ŵ_i^q = [Ŵ_{i1}^q; ...; Ŵ_{im}^q] (m ι values), network subsystems.
    alpha_bar : dict of int to slice
        q -> ᾱ_i^q (m values), q = 1..n-1 (the DSC filter states of (19)).
    """

    x: slice
    eta: dict[int, slice] = field(default_factory=dict)
    W: dict[int, slice] = field(default_factory=dict)
    alpha_bar: dict[int, slice] = field(default_factory=dict)
    actuator: slice | None = None
    """The actuator state a_i (s values) of an agent with a rate-limit fault, else None."""


@dataclass(frozen=True)
class ClosedLoop:
    """The network-wide closed loop of one design, variant and switch setting.

    Attributes
    ----------
    rhs : casadi.Function
        ``rhs(t, w) -> dw``: scalar t, column w of length ``size``.
    signals : casadi.Function
        ``signals(t, w) -> (y, yd, z1, u)``: y (N m: every y_i = x_i^1 stacked),
        yd (m: y^d(t)), z1 (N m: every z_i^1 of (16)), u (N s: every u_i).
    w0 : ndarray
        The initial state: the design's x_i(0) and the documented initial
        internal states (η(0) with D̂(0) = 0, Ŵ(0) = 0, ᾱ(0) = α(0) of (19)).
    size : int
        Length of w.
    layout : tuple of AgentLayout
        One per agent, in order.
    variant : str
    observer, network : bool
        Whether the HODO and the RBF network are active.
    outputs : casadi.Function or None
        ``outputs(t, w) -> (y, yd, z1)``: the first three of ``signals``, without the
        controllers (for a backend that computes u itself: the compiled simulator).
    """

    rhs: ca.Function
    signals: ca.Function
    w0: np.ndarray
    size: int
    layout: tuple[AgentLayout, ...]
    variant: str
    observer: bool
    network: bool
    outputs: ca.Function | None = None


def _shift(slices: dict[int, slice], offset: int) -> dict[int, slice]:
    return {q: slice(offset + sl.start, offset + sl.stop) for q, sl in slices.items()}


def leader_function(design: Design) -> ca.Function:
    """``mascot_leader(t) -> (yd[m])``: the leader output y^d(t) of the design."""
    t = ca.SX.sym("t")
    yd = parse_vector(design.leader, scalars={**design.system.parameters, "t": t}, vectors={},
                      key="leader.output", length=design.system.dim)
    return ca.Function("mascot_leader", [t], [yd], ["t"], ["yd"])


@dataclass(frozen=True)
class PhaseFaults:
    """The non-topology faults acting during one phase of a run (see :mod:`mascot.design.faults`).

    Attributes
    ----------
    frozen : dict of int to ndarray
        agent -> the output x_i^1 its neighbours see instead of the live one (dropout, freeze).
    saturation : dict of int to float
        agent -> limit: each component of u_i is clipped to [-limit, limit] before the plant.
    noise : tuple of (tuple of int, float, int)
        (agents, std, seed): measurement noise on every state those agents' controllers see.
    disturbance_step : dict of (int, int) to ndarray
        (agent, q) -> a constant added to d_i^q.
    actuators : frozenset of int
        Agents given an actuator state a_i (every agent a rate limit acts on at any time
        of the run, so the state layout is the same in every phase).
    rate : dict of int to float
        agent -> rate limit (1/s) in force: the plant gets a_i, and
        ȧ_i = clip((u_i − a_i)/τ, −rate, rate) with τ = :data:`ACTUATOR_TAU`. Without a
        limit in force the plant gets u_i and a_i follows it, ȧ_i = (u_i − a_i)/τ.
    """

    frozen: dict[int, np.ndarray] = field(default_factory=dict)
    saturation: dict[int, float] = field(default_factory=dict)
    noise: tuple[tuple[tuple[int, ...], float, int], ...] = ()
    disturbance_step: dict[tuple[int, int], np.ndarray] = field(default_factory=dict)
    actuators: frozenset[int] = frozenset()
    rate: dict[int, float] = field(default_factory=dict)


#: Time constant (s) of the actuator state that carries a rate limit (see PhaseFaults).
ACTUATOR_TAU = 1e-3

#: Measurement noise: a sum of this many cosines per component (band-limited, smooth,
#: so fixed-step RK4 integrates it; frequencies uniform in [1, 100] Hz from the seed).
NOISE_TERMS = 24


def noise_signal(t: ca.MX, std: float, stream: tuple[int, ...], size: int) -> ca.MX:
    """Deterministic band-limited noise of standard deviation ``std``, one column of ``size``.

    n_k(t) = std·sqrt(2/K) Σ_j cos(2π f_j t + φ_j), K = :data:`NOISE_TERMS`, f_j uniform in
    [1, 100] Hz and φ_j uniform in [0, 2π) from ``numpy.random.default_rng((*stream, k))``:
    each component has mean 0 and variance std² over time. ``stream`` is (seed, agent) for
    an agent's own states and (seed, agent, neighbour) for a neighbour's output it receives,
    so every measurement has its own noise.
    """
    rows = []
    for k in range(size):
        rng = np.random.default_rng((*stream, k))
        f = rng.uniform(1.0, 100.0, NOISE_TERMS)
        phi = rng.uniform(0.0, 2 * np.pi, NOISE_TERMS)
        rows.append(std * np.sqrt(2.0 / NOISE_TERMS) * sum(ca.cos(2 * np.pi * fj * t + pj) for fj, pj in zip(f, phi)))
    return ca.vertcat(*rows)


def build_closed_loop(design: Design, variant: str | None = None, *, observer: bool = True, network: bool = True,
                      faults: PhaseFaults | None = None) -> ClosedLoop:
    """Build the closed loop of ``design`` (see :class:`ClosedLoop`).

    Parameters
    ----------
    design : mascot.design.resolved.Design
    variant : {"as-printed", "tracking"}, optional
        The controller variant for every agent. ``None`` uses each agent's
        ``controller.variant`` from the design; ``ClosedLoop.variant`` is then that
        variant, or ``"per-agent"`` if the agents differ.
    observer, network : bool
        Switch the HODO / the RBF network on or off for every agent (see :mod:`.agent`).
    faults : PhaseFaults, optional
        Non-topology faults in force (a faulted graph comes in as ``design.graph``).

    Returns
    -------
    ClosedLoop
        ``w = [x_1; ξ_1; x_2; ξ_2; ...]`` with ξ_i = [η_i; Ŵ_i; ᾱ_i] (AgentLayout slices
        are absolute in w). ``rhs`` and ``signals`` are MX Functions calling the shared
        per-agent controller and plant Functions; ``w0`` holds x_i(0) and ξ_i(0) from
        each controller's ``init`` at y^d(0).

    Raises
    ------
    DesignError
        An unknown variant (key ``controller.variant``).
    """
    if variant is not None:
        variants = [check_variant(variant)] * len(design.agents)
    else:
        variants = [check_variant(a.variant, key=f"agents[{a.index}].controller.variant") for a in design.agents]
    m, n = design.system.dim, design.system.order
    ctrls = [controller_function(design, a, variant=v, observer=observer, network=network)
             for a, v in zip(design.agents, variants)]
    plants = [plant_function(design, a) for a in design.agents]
    leader = leader_function(design)

    faults = faults or PhaseFaults()
    s_in = design.system.inputs
    layouts, at = [], 0
    for i, c in enumerate(ctrls, start=1):  # w = [x_1; ξ_1; (a_1); x_2; ξ_2; ...]
        off = at + n * m
        end = off + c.layout.size
        act = slice(end, end + s_in) if i in faults.actuators else None
        layouts.append(AgentLayout(slice(at, off), _shift(c.layout.eta, off), _shift(c.layout.W, off),
                                   _shift(c.layout.alpha_bar, off), act))
        at = end + (s_in if act is not None else 0)
    size = at

    t, w = ca.MX.sym("t"), ca.MX.sym("w", size)
    yd = leader(t)
    y = [w[lay.x.start:lay.x.start + m] for lay in layouts]
    seen = [ca.MX(ca.DM(faults.frozen[i + 1])) if i + 1 in faults.frozen else y[i] for i in range(len(y))]
    noisy = {i: (std, seed) for agents, std, seed in faults.noise for i in agents}
    dw, us, z1 = [], [], []
    for i, (c, p, lay) in enumerate(zip(ctrls, plants, layouts)):
        x_i = w[lay.x]
        xi_i = w[lay.x.stop:lay.x.stop + c.layout.size]
        x_meas, xn_list = x_i, [seen[j - 1] for j in c.neighbours]
        if i + 1 in noisy:  # measurement noise on what agent i's controller sees
            std, seed = noisy[i + 1]
            x_meas = x_i + noise_signal(t, std, (seed, i + 1), n * m)
            xn_list = [v + noise_signal(t, std, (seed, i + 1, j), m) for v, j in zip(xn_list, c.neighbours)]
        xn = ca.vertcat(*xn_list) if c.neighbours else ca.MX(0, 1)
        args = [x_meas, xn, yd, xi_i] if c.pinned else [x_meas, xn, xi_i]
        u_i, dxi_i = c.function(*args)
        da_i = None
        if lay.actuator is not None:  # a rate-limited actuator (PhaseFaults)
            a_i = w[lay.actuator]
            if i + 1 in faults.rate:
                r = faults.rate[i + 1]
                da_i = ca.fmin(ca.fmax((u_i - a_i) / ACTUATOR_TAU, -r), r)
                u_i = a_i
            else:
                da_i = (u_i - a_i) / ACTUATOR_TAU
        if i + 1 in faults.saturation:
            lim = faults.saturation[i + 1]
            u_i = ca.fmin(ca.fmax(u_i, -lim), lim)
        dx_i = p(t, x_i, u_i)
        for (agent, q), value in faults.disturbance_step.items():
            if agent == i + 1:
                dx_i = dx_i + ca.vertcat(ca.DM.zeros((q - 1) * m), ca.DM(value), ca.DM.zeros((n - q) * m))
        dw += [dx_i, dxi_i] + ([da_i] if da_i is not None else [])
        us.append(u_i)
        h = float(design.graph.pinning[i])
        z1.append(consensus_error(y[i], [y[j - 1] for j in c.neighbours], c.weights, h, yd))  # (16)
    rhs = ca.Function("mascot_closed_loop_rhs", [t, w], [ca.vertcat(*dw)], ["t", "w"], ["dw"])
    signals = ca.Function("mascot_closed_loop_signals", [t, w],
                          [ca.vertcat(*y), yd, ca.vertcat(*z1), ca.vertcat(*us)],
                          ["t", "w"], ["y", "yd", "z1", "u"])
    outputs = ca.Function("mascot_closed_loop_outputs", [t, w], [ca.vertcat(*y), yd, ca.vertcat(*z1)],
                          ["t", "w"], ["y", "yd", "z1"])

    w0 = np.zeros(size)
    yd0 = np.array(leader(0.0)).ravel()
    x0 = [np.asarray(a.initial_state, dtype=float) for a in design.agents]
    for c, lay, x_i0 in zip(ctrls, layouts, x0):
        w0[lay.x] = x_i0
        xn0 = np.concatenate([x0[j - 1][:m] for j in c.neighbours]) if c.neighbours else np.zeros(0)
        args = [x_i0, xn0, yd0] if c.pinned else [x_i0, xn0]
        xi0 = np.array(c.init(*args)).ravel()
        w0[lay.x.stop:lay.x.stop + c.layout.size] = xi0
        if lay.actuator is not None:  # the actuator starts at the commanded u_i(0)
            u0 = c.function(*([x_i0, xn0, yd0, xi0] if c.pinned else [x_i0, xn0, xi0]))[0]
            w0[lay.actuator] = np.array(u0).ravel()
    common = variants[0] if len(set(variants)) == 1 else "per-agent"
    return ClosedLoop(rhs, signals, w0, size, tuple(layouts), common, observer, network, outputs)
