"""The controller of one agent as a CasADi Function: laws (16)-(19), (36)-(64), HODO (9)-(12).

:func:`controller_function` returns an :class:`AgentController`. Its ``function`` maps the
agent's own state, its neighbours' outputs and (pinned agents only) the leader signal,
with the internal state ξ = [η; Ŵ; ᾱ], to the control u and ξ̇. Agents whose controllers
are identical (same model and parameters, gains, neighbour-weight pattern a_ij in order,
h_i, variant and switches) share one Function object (a cache keyed by those numbers).

Initial internal state (``init``)
---------------------------------
- :math:`\\eta^{q\\ell}(0) = -k^{q\\ell} x^q(0)`, so :math:`\\hat D^{q(\\ell-1)}(0) = 0` (the paper
  gives no η(0); this starts the observer from "no disturbance").
- :math:`\\hat W^q(0) = 0` (Section IV).
- :math:`\\bar\\alpha^q(0) = \\alpha^q(0)` (19), computed in order q = 1..n-1 (α^q needs ᾱ^{q-1}).

Switches: ``observer=False`` sets D̂ = 0 and drops the η states; ``network=False`` freezes
Ŵ at 0 (no Ŵ states, NN = 0). The ambiguities of the printed laws are listed in
:mod:`.laws`; the network input :math:`Z^q = x^q` is documented in :mod:`.rbf`.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass

import casadi as ca
import numpy as np

from mascot.design.resolved import AgentSpec, Design

from . import laws
from .consensus import consensus_error, leader_term, surface
from .hodo import hodo_estimates, hodo_eta_dot
from mascot.design.agent_models import AgentModelSX, build_model
from .plant import plant_parameters
from .rbf import network_input, rbf_basis

__all__ = ["InternalLayout", "AgentController", "controller_function"]

_CACHE_SIZE = 256
_CACHE: OrderedDict[tuple, tuple[ca.Function, ca.Function, "InternalLayout", ca.Function, ca.Function]] = OrderedDict()


@dataclass(frozen=True)
class InternalLayout:
    """Slices of the controller's internal state ξ (relative to ξ).

    Attributes
    ----------
    eta : dict of int to slice
        q -> η^q = [η^{q1}; ...; η^{qr}] (m r values), observer subsystems.
    W : dict of int to slice
        q -> Ŵ^q (m ι values), network subsystems.
    alpha_bar : dict of int to slice
        q -> ᾱ^q (m values), q = 1..n-1.
    size : int
        Length of ξ.
    """

    eta: dict[int, slice]
    W: dict[int, slice]
    alpha_bar: dict[int, slice]
    size: int


@dataclass(frozen=True)
class AgentController:
    """The controller of one agent.

    Attributes
    ----------
    function : casadi.Function
        ``(x[n m], xn[deg m], yd[m] (pinned agents only), xi[size]) -> (u[s], dxi[size])``.
    init : casadi.Function
        ``(x, xn, yd (pinned only)) -> (xi0)``, the documented initial internal state.
    neighbours : tuple of int
        The j (1-based, increasing) with a_ij > 0, in the order of ``xn``.
    weights : tuple of float
        a_ij of those neighbours.
    pinned : bool
        h_i > 0 (the Functions then take ``yd``).
    layout : InternalLayout
    consensus : casadi.Function
        ``(x, xn, yd (pinned only)) -> (z1)``: the consensus error z_i^1 of (16), the same
        expression the controller uses (the compiled simulator writes it as a signal).
    alpha : casadi.Function
        ``(x, xn, yd (pinned only), xi) -> (alpha)``: the virtual controls α^1..α^{n−1} of
        (36), (45), (54) stacked ((n − 1) m values; α^q reads ᾱ^{q−1}, never ᾱ^q): the
        error coordinates ε^q = ᾱ^q − α^q of (65) and their inverse (:mod:`.error_coordinates`).
    """

    function: ca.Function
    init: ca.Function
    neighbours: tuple[int, ...]
    weights: tuple[float, ...]
    pinned: bool
    layout: InternalLayout
    consensus: ca.Function | None = None
    alpha: ca.Function | None = None


def _nums(a: object) -> tuple:
    arr = np.asarray(a, dtype=float)
    return (arr.shape, tuple(arr.ravel().tolist()))


def _key(design: Design, agent: AgentSpec, weights: tuple[float, ...], h: float, variant: str,
         obs_q: tuple[int, ...], net_q: tuple[int, ...]) -> tuple:
    """Every number and string the controller Function depends on."""
    sysm, ob, nw = design.system, agent.observer, agent.network
    plant_only = plant_parameters(design, agent)  # only Δf and d use them: not the controller
    params = tuple(sorted((k, v) for k, v in agent.parameters.items() if k not in plant_only))
    return (
        sysm.model, sysm.order, sysm.dim, sysm.inputs, sysm.F, sysm.G, params,
        tuple(_nums(c) for c in agent.C), tuple(_nums(u) for u in agent.Upsilon),
        weights, h, variant, obs_q, net_q,
        tuple((q, ob.order, tuple(_nums(k) for k in ob.gains[q])) for q in obs_q),
        tuple((q, _nums(nw.centers), nw.width, _nums(nw.learning_gain[q]), nw.leakage[q]) for q in net_q),
    )


def _layout(m: int, n: int, r: int, iota: int, obs_q: tuple[int, ...], net_q: tuple[int, ...]) -> InternalLayout:
    at, eta, W, ab = 0, {}, {}, {}
    for q in obs_q:
        eta[q], at = slice(at, at + m * r), at + m * r
    for q in net_q:
        W[q], at = slice(at, at + m * iota), at + m * iota
    for q in range(1, n):
        ab[q], at = slice(at, at + m), at + m
    return InternalLayout(eta, W, ab, at)


def _chain(model: AgentModelSX, agent: AgentSpec, ze: ca.SX, z1: ca.SX, abar: dict[int, ca.SX],
           nn: dict[int, ca.SX], dhat: dict[int, ca.SX]) -> tuple[dict[int, ca.SX], dict[int, ca.SX], ca.SX]:
    """Surfaces z^q (17)-(18), virtual controls α^q (36), (45), (54) and u (63)."""
    x, F, G, C = model.x, model.F, model.G, agent.C
    n = len(x)
    if n == 1:
        return {1: z1}, {}, laws.control_first_order(G[0], C[0], ze, F[0], nn.get(1), dhat.get(1))
    z, alpha = {1: z1}, {}
    for q in range(1, n):
        if q >= 2:
            z[q] = surface(x[q - 1], abar[q - 1])  # (17)
        if q == 1:
            alpha[1] = laws.alpha_1(G[0], C[0], ze, F[0], nn.get(1), dhat.get(1))  # (36)
        elif q == 2:
            alpha[2] = laws.alpha_2(G[1], C[1], z[2], G[0], ze, F[1], nn.get(2), dhat.get(2))  # (45)
        else:
            alpha[q] = laws.alpha_q(G[q - 1], C[q - 1], z[q], G[q - 2], z[q - 1], F[q - 1],
                                    nn.get(q), dhat.get(q))  # (54)
    z[n] = surface(x[n - 1], abar[n - 1])  # (18)
    abar_dot = laws.filter_rate(agent.Upsilon[n - 2], alpha[n - 1], abar[n - 1])  # (19)
    e_prev = z1 if n == 2 else z[n - 1]  # (63) as printed: G^{1T} z^1 for n = 2 (laws, item 6)
    u = laws.control(G[n - 1], C[n - 1], z[n], G[n - 2], e_prev, F[n - 1], nn.get(n), abar_dot, dhat.get(n))
    return z, alpha, u


def _build(design: Design, agent: AgentSpec, weights: tuple[float, ...], h: float, variant: str,
           obs_q: tuple[int, ...], net_q: tuple[int, ...],
           name: str) -> tuple[ca.Function, ca.Function, InternalLayout, ca.Function, ca.Function]:
    sysm = design.system
    n, m, s = sysm.order, sysm.dim, sysm.inputs
    model = build_model(sysm.model, n, m, s, agent.parameters, sysm.F, sysm.G, key="system")
    x = model.x
    ob, nw = agent.observer, agent.network
    lay = _layout(m, n, ob.order if obs_q else 0, nw.rules if net_q else 0, obs_q, net_q)
    xv, xn, xi = ca.vertcat(*x), ca.SX.sym("xn", len(weights) * m), ca.SX.sym("xi", lay.size)
    yd = ca.SX.sym("yd", m) if h > 0 else None
    eta = {q: xi[sl] for q, sl in lay.eta.items()}
    W = {q: xi[sl] for q, sl in lay.W.items()}
    abar = {q: xi[sl] for q, sl in lay.alpha_bar.items()}

    z1 = consensus_error(x[0], [xn[k * m:(k + 1) * m] for k in range(len(weights))], weights, h, yd)  # (16)
    ze = laws.zeta(z1, leader_term(h, yd, m), variant)
    phi = {q: rbf_basis(network_input(x, q), nw.centers, nw.width) for q in net_q}  # (4), (6)
    nn = {q: laws.nn_term(nw.learning_gain[q], W[q], phi[q]) for q in net_q}
    dhat = {q: hodo_estimates(eta[q], x[q - 1], ob.gains[q])[0:m] for q in obs_q}  # (9): D̂^{q(0)}
    z, alpha, u = _chain(model, agent, ze, z1, abar, nn, dhat)

    rates = []
    for q in obs_q:  # (30)-(33), (40)-(43), (49)-(52), (58)-(61)
        drive = u if q == n else x[q]
        rates.append(hodo_eta_dot(eta[q], x[q - 1], laws.known_rate(model.F[q - 1], model.G[q - 1], drive,
                                                                     nn.get(q)), ob.gains[q]))
    for q in net_q:  # (37), (46), (55), (64)
        rates.append(laws.weight_rate(nw.learning_gain[q], nw.leakage[q], phi[q], ze if q == 1 else z[q], W[q]))
    for q in range(1, n):  # (19)
        rates.append(laws.filter_rate(agent.Upsilon[q - 1], alpha[q], abar[q]))
    dxi = ca.vertcat(*rates) if rates else ca.SX(0, 1)

    ins, names = [xv, xn], ["x", "xn"]
    if yd is not None:
        ins, names = [*ins, yd], [*names, "yd"]
    fun = ca.Function(name, [*ins, xi], [u, dxi], [*names, "xi"], ["u", "dxi"])

    parts: dict[int, ca.SX] = {}  # the blocks of ξ(0), in layout order
    for q in obs_q:
        parts[lay.eta[q].start] = ca.vertcat(*[-ca.mtimes(ca.DM(k), x[q - 1]) for k in ob.gains[q]])
    for q in net_q:
        parts[lay.W[q].start] = ca.SX.zeros(lay.W[q].stop - lay.W[q].start, 1)
    for q in range(1, n):
        parts[lay.alpha_bar[q].start] = ca.SX.zeros(m, 1)
    for q in range(1, n):  # ᾱ^q(0) = α^q(0), (19), in order: α^q needs ᾱ^{q-1}, ᾱ^{q-2}
        xi0 = ca.vertcat(*[parts[k] for k in sorted(parts)])
        parts[lay.alpha_bar[q].start] = ca.substitute(alpha[q], xi, xi0)
    xi0 = ca.vertcat(*[parts[k] for k in sorted(parts)]) if parts else ca.SX(0, 1)
    init = ca.Function(name + "_init", ins, [xi0], names, ["xi0"])
    consensus = ca.Function(name + "_z1", ins, [z1], names, ["z1"])  # (16)
    alphas = ca.vertcat(*[alpha[q] for q in range(1, n)]) if n > 1 else ca.SX(0, 1)
    alpha_fun = ca.Function(name + "_alpha", [*ins, xi], [alphas], [*names, "xi"], ["alpha"])  # (36), (45), (54)
    return fun, init, lay, consensus, alpha_fun


def controller_function(design: Design, agent: AgentSpec, *, variant: str, observer: bool = True,
                        network: bool = True) -> AgentController:
    """The controller Function of one agent (shared between identical agents).

    Parameters
    ----------
    design : Design
    agent : AgentSpec
        One of ``design.agents``.
    variant : {"as-printed", "tracking"}
        See :mod:`.laws`, item 1.
    observer, network : bool
        Use the agent's HODO / RBF network (if it has one).

    Returns
    -------
    AgentController

    Raises
    ------
    DesignError
        An unknown variant (key ``controller.variant``).
    """
    variant = laws.check_variant(variant)
    i = agent.index
    row = np.asarray(design.graph.adjacency, dtype=float)[i - 1]
    neighbours = tuple(j + 1 for j in range(row.size) if row[j] > 0 and j != i - 1)
    weights = tuple(float(row[j - 1]) for j in neighbours)
    h = float(design.graph.pinning[i - 1])
    obs_q = tuple(agent.observer.subsystems) if observer and agent.observer else ()
    net_q = tuple(agent.network.subsystems) if network and agent.network else ()
    key = _key(design, agent, weights, h, variant, obs_q, net_q)
    hit = _CACHE.get(key)
    if hit is None:
        digest = hashlib.sha1(repr(key).encode()).hexdigest()[:12]
        hit = _build(design, agent, weights, h, variant, obs_q, net_q, f"mascot_controller_{digest}")
        _CACHE[key] = hit
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    else:
        _CACHE.move_to_end(key)
    fun, init, lay, consensus, alpha = hit
    return AgentController(fun, init, neighbours, weights, h > 0, lay, consensus, alpha)
