r"""The Lyapunov function V of (68) along the closed loop, component by component, and V̇.

:func:`lyapunov_terms` returns CasADi Functions of ``(t, w)``, w the closed-loop state of
:func:`~mascot.symbolic.closed_loop.build_closed_loop`:

.. math::

    V = \underbrace{\tfrac12 X^{1T}\mathcal L(\tilde L)X^1}_{V_{consensus}}
      + \sum_i\Big(\underbrace{\sum_{q=2}^n\tfrac12|z_i^q|^2}_{V_z}
      + \underbrace{\sum_{q=1}^{n-1}\tfrac12|\varepsilon_i^q|^2}_{V_\varepsilon}
      + \underbrace{\sum_{net\ q}\tfrac12|\tilde W_i^q|^2}_{V_W}
      + \underbrace{\sum_{obs\ q}\tilde{\mathcal D}_i^{qT}P_i^q\tilde{\mathcal D}_i^q}_{V_D}\Big)

- A digraph weighs the parts: ½Z¹ᵀ(P ⊗ I)Z¹ + Σ_i w_i(…) (:mod:`.lyapunov_weights`,
  docs/check.md §4f); the undirected V below has P-free weights 𝐑 = L + H, w_i = 1.
- :math:`X^1` is every :math:`x_i^1` stacked and :math:`\mathcal L(\tilde L) = (L + H)\otimes I_m`,
  exactly as (68) prints for the laws as printed: X¹ itself, not :math:`X^1 - 1\otimes y^d`.
  This part measures the distance of X¹ from **0**, not from the leader (by (20) it is
  ½(Z¹+ϖ)ᵀX¹). For a loop of the ``tracking`` variant it is :math:`\tfrac12 E^T\mathcal L(\tilde L)E`
  of the tracking error :math:`E = X^1 - 1\otimes y^d(t)` (its gradient is z¹, the ζ those
  laws use: docs/check.md §4c, :mod:`mascot.verify.theorem1` item 7); V then depends on t.
- :math:`z_i^q = x_i^q - \bar\alpha_i^{q-1}` (17)-(18); :math:`\varepsilon_i^q = \bar\alpha_i^q - \alpha_i^q`
  (65) is recovered from the filter (19): :math:`\varepsilon = -\Upsilon\dot{\bar\alpha}`, ᾱ̇ read from rhs.
- :math:`\tilde W = W^* - \hat W` with W* fitted by least squares (:func:`fit_optimal_weights`).
- :math:`\tilde{\mathcal D}_i^q = [D - \hat D^{(0)}; \dots; D^{(r-1)} - \hat D^{(r-1)}]` (14),
  :math:`\hat D^{(\ell-1)} = \eta^{q\ell} + k^{q\ell}x^q` (9), (11); P_i^q solves (15).

The true compounded disturbance follows from (6)-(7): :math:`D = \Delta f - \Gamma^{-1}(W^*\odot_m\Phi) + d`
where q carries an active network, :math:`D = \Delta f + d` elsewhere (the observer then sees
all of Δf). Its derivatives :math:`D^{(\ell)}` are total derivatives along the closed loop,
:math:`\tfrac{d}{dt}D = \partial_t D + \partial_w D\,\mathrm{rhs}(t, w)` (CasADi jtimes), applied
recursively; V̇ is built the same way. Only subsystems active in ``loop`` count: observer
q where ``layout.eta`` has q, network q where ``layout.W`` has q.

W* fit: Z = x^q (:mod:`.rbf`) is sampled on a regular grid in the hypercube
[min centre, max centre]^m, all other states and t held at 0; each row W*_l minimises
:math:`\sum |W_l^{*T}\bar\Phi(Z) - (\Gamma\Delta f)_l|^2` (numpy lstsq); the residual is
max |τ*| = max |ΓΔf − W*⊙_mΦ| on the samples.

References
----------
F. Jin, L. Chen, W. Sun, Y. Wang, IEEE Access 11 (2023) 104393-104404, eqs. (6)-(9), (11),
(14)-(15), (17)-(20), (65), (68)-(69).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg

from mascot.design.resolved import AgentSpec, Design
from mascot.kernel.errors import DesignError

from .closed_loop import ClosedLoop
from mascot.design.expressions import parse_vector
from .hodo import observer_matrix
from .lyapunov_weights import lyapunov_weights
from mascot.design.agent_models import build_model, expression_names
from .rbf import odot_m, rbf_basis

__all__ = ["TERM_NAMES", "WeightFit", "LyapunovFunctions", "fit_optimal_weights", "lyapunov_terms",
           "true_disturbance"]

TERM_NAMES = ("V_consensus", "V_z", "V_eps", "V_W", "V_D", "V")
"""Output names of :attr:`LyapunovFunctions.terms`, in order."""


@dataclass(frozen=True, eq=False)
class WeightFit:
    """The least-squares W_i^{q*} of (6) for one agent and network subsystem.

    Attributes
    ----------
    agent, subsystem : int
        i and q, counted from 1.
    W : ndarray, shape (m ι,)
        [W*_1; ...; W*_m], the layout of Ŵ.
    residual, rms : float
        max |τ*| and the root mean square of τ* over the samples (approximation error of (6)).
    samples : int
    box : tuple of float
        (low, high): every coordinate of Z sampled in [low, high].
    """

    agent: int
    subsystem: int
    W: np.ndarray
    residual: float
    rms: float
    samples: int
    box: tuple[float, float]


@dataclass(frozen=True, eq=False)
class LyapunovFunctions:
    """V of (68) and its derivative along one closed loop.

    Attributes
    ----------
    terms : casadi.Function
        ``mascot_lyapunov_terms(t, w) -> (V_consensus, V_z, V_eps, V_W, V_D, V)``.
    Vdot : casadi.Function
        ``mascot_lyapunov_vdot(t, w) -> (Vdot)``: ∂V/∂t + ∂V/∂w · rhs(t, w).
    disturbance : casadi.Function
        ``mascot_lyapunov_disturbance(t, w) -> (D, D_tilde)``: the true 𝒟 = [D; D^(1); ...] and
        𝒟̃ of every (agent, observer q) in ``blocks`` (m r values each), stacked in that order.
    size : int
        Length of w.
    blocks, fits, P
        (agent, observer q) pairs; one WeightFit per (agent, active network q); the P_i^q used.
    """

    terms: ca.Function
    Vdot: ca.Function
    disturbance: ca.Function
    size: int
    blocks: tuple[tuple[int, int], ...]
    fits: tuple[WeightFit, ...]
    P: dict[tuple[int, int], np.ndarray]
    coordinates: ca.Function | None = None
    """``mascot_lyapunov_coordinates(t, w) -> (xi)``: the error coordinates ξ of V in the layout of w
    (:mod:`.error_coordinates`: agent i's x slot [E_i or X_i; z_i^2..z_i^n], η^q slot 𝒟̃_i^q, Ŵ^q slot W̃_i^q,
    ᾱ^q slot ε_i^q)."""


def _known(agent: AgentSpec, x: tuple[ca.SX, ...], t: ca.SX, q: int, m: int) -> tuple[ca.SX, ca.SX]:
    """Δf^q and d^q of the agent (0 where absent), parsed as :mod:`.plant` does."""
    out = []
    for what, table in (("uncertainty", agent.uncertainty), ("disturbance", agent.disturbance)):
        out.append(parse_vector(table[q], scalars={**agent.parameters, "t": t}, vectors=expression_names(x, q),
                                key=f"agents[{agent.index}].{what}.{q}", length=m)
                   if q in table else ca.SX.zeros(m, 1))
    return out[0], out[1]


def _model(design: Design, agent: AgentSpec):
    s = design.system
    return build_model(s.model, s.order, s.dim, s.inputs, agent.parameters, s.F, s.G, key="system")


def fit_optimal_weights(design: Design, agent: AgentSpec, q: int, samples: int = 4096) -> WeightFit:
    """Least-squares W_i^{q*} of (6) on the network's region (module notes): ``agent`` must
    carry a network on q; ``samples``: about this many grid points, max(2, floor(samples^(1/m)))
    per coordinate."""
    net, m = agent.network, design.system.dim
    if net is None or q not in net.subsystems:
        raise DesignError(f"no network on subsystem {q}", key=f"agents[{agent.index}].network.subsystems")
    model = _model(design, agent)
    t = ca.SX.sym("t")
    df, _ = _known(agent, model.x, t, q, m)
    others = ca.vertcat(t, *[x for j, x in enumerate(model.x, start=1) if j != q])
    df = ca.substitute(df, others, ca.SX.zeros(others.shape[0]))  # other states and t held at 0
    Z = model.x[q - 1]
    f = ca.Function("mascot_lyapunov_fit", [Z], [df, rbf_basis(Z, net.centers, net.width)])
    lo, hi = float(np.min(net.centers)), float(np.max(net.centers))
    k = max(2, int(np.floor(samples ** (1.0 / m) + 1e-9)))
    grid = np.stack(np.meshgrid(*[np.linspace(lo, hi, k)] * m, indexing="ij"), axis=-1).reshape(-1, m)
    dfv, phiv = (np.array(v) for v in f.map(grid.shape[0])(grid.T))
    Y = (np.atleast_2d(net.learning_gain[q]) @ dfv).T  # (Γ Δf)_l, one column per l
    coef = np.linalg.lstsq(phiv.T, Y, rcond=None)[0]  # ι x m: column l is W*_l
    tau = Y - phiv.T @ coef  # τ* of (6)
    return WeightFit(agent.index, q, coef.T.ravel().copy(), float(np.max(np.abs(tau))), float(np.sqrt(np.mean(tau**2))),
                     grid.shape[0], (lo, hi))


def _arr(a) -> tuple:
    a = np.asarray(a, dtype=float)
    return a.shape, a.tobytes()


def _plant_key(agent: AgentSpec) -> tuple:
    """What :func:`_known` and :func:`_model` read of an agent: equal keys give equal expressions."""
    return (tuple(sorted(agent.parameters.items())), tuple(sorted(agent.uncertainty.items())),
            tuple(sorted(agent.disturbance.items())))


def _fit_key(agent: AgentSpec, q: int) -> tuple:
    net = agent.network
    return _plant_key(agent), q, _arr(net.centers), float(net.width), _arr(net.learning_gain[q])


def _solve_P(agent: AgentSpec, q: int) -> np.ndarray:
    """P_i^q of (15) for K_i^q of (14) and the design's Q (scipy), K checked Hurwitz first."""
    K = observer_matrix(agent.observer.gains[q])
    if not np.max(np.linalg.eigvals(K).real) < 0:
        raise DesignError(f"K_{agent.index}^{q} of (14) is not Hurwitz: (15) has no P > 0",
                          key=f"agents[{agent.index}].observer.gains")
    P = scipy.linalg.solve_continuous_lyapunov(K.T, -np.asarray(agent.analysis.Q[q], dtype=float))  # (15)
    return (P + P.T) / 2


def true_disturbance(design: Design, agent: AgentSpec, qs: tuple[int, ...],
                      W_star: Mapping[int, np.ndarray]) -> ca.Function:
    """``(t, x_i) -> D^q`` for q in ``qs``: (7) with (6), D = Δf − Γ⁻¹(W*⊙_mΦ) + d (network q in W_star)."""
    m, model, t = design.system.dim, _model(design, agent), ca.SX.sym("t")
    out = []
    for q in qs:
        df, d = _known(agent, model.x, t, q, m)
        D = df + d
        if q in W_star:
            phi = rbf_basis(model.x[q - 1], agent.network.centers, agent.network.width)  # Z = x^q
            G_inv = np.linalg.inv(np.atleast_2d(agent.network.learning_gain[q]))
            D -= ca.mtimes(ca.DM(G_inv), odot_m(ca.DM(W_star[q]), phi, m))  # (6), (7)
        out.append(D)
    return ca.Function(f"mascot_lyapunov_D{agent.index}", [t, ca.vertcat(*model.x)], out)


def _total_derivative(expr: ca.MX, t: ca.MX, w: ca.MX, dw: ca.MX) -> ca.MX:
    """d/dt expr(t, w(t)) along ẇ = dw."""
    return ca.jacobian(expr, t) + ca.jtimes(expr, w, dw)


def lyapunov_terms(design: Design, loop: ClosedLoop, *, P: Mapping[tuple[int, int], np.ndarray] | None = None,
                   fit_samples: int = 4096) -> LyapunovFunctions:
    """V of (68), its components and V̇ along ``loop`` (see the module notes).

    Parameters
    ----------
    design : Design
        The design ``loop`` was built from.
    loop : ClosedLoop
    P : mapping of (int, int) to ndarray, optional
        (agent, observer q) -> P_i^q (e.g. ``check_design(design).observers[k].check.P``);
        default: solved from (15) with the design's Q.
    fit_samples : int
        Grid size of :func:`fit_optimal_weights`.

    Raises
    ------
    ValueError
        ``loop`` does not match ``design`` (number of agents, state sizes), or a P of wrong shape.
    DesignError
        A non-Hurwitz K_i^q (no P given).
    """
    N, n, m = len(design.agents), design.system.order, design.system.dim
    if len(loop.layout) != N or any(lay.x.stop - lay.x.start != n * m for lay in loop.layout):
        raise ValueError(f"lyapunov_terms: the loop has {len(loop.layout)} agents, the design {N} "
                         f"(each with n m = {n * m} plant states)")
    t, w = ca.MX.sym("t"), ca.MX.sym("w", loop.size)
    dw = loop.rhs(t, w)
    weights = lyapunov_weights(design)  # (68); a digraph's diagonal weighting (docs/check.md §4f)
    X = ca.vertcat(*[w[lay.x.start:lay.x.start + m] for lay in loop.layout])
    if loop.variant == "tracking":  # docs/check.md §4c: the tracking error E = X¹ − 1⊗y^d
        X = X - ca.repmat(loop.signals(t, w)[1], N, 1)
    V_cons = 0.5 * ca.bilin(ca.DM(np.kron(weights.consensus, np.eye(m))), X, X)  # (68), (20)
    V_z = V_eps = V_W = V_D = ca.MX(0)
    xi = [None] * loop.size  # the error coordinates, slot by slot (error_coordinates' layout)

    def put(sl: slice, value: ca.MX) -> None:
        for j, k in enumerate(range(sl.start, sl.stop)):
            xi[k] = value[j]

    for k, lay in enumerate(loop.layout):
        put(slice(lay.x.start, lay.x.start + m), X[k * m:(k + 1) * m])
    fits, P_used, D_all, Dt_all, blocks = [], {}, [], [], []
    # agents of equal models share their W* fit and D Function (a ring of 1000 copies: one of each)
    fit_cache: dict[tuple, WeightFit] = {}
    D_cache: dict[tuple, ca.Function] = {}
    for agent, lay, wt in zip(design.agents, loop.layout, weights.agent):
        i = agent.index
        x = [w[lay.x.start + j * m:lay.x.start + (j + 1) * m] for j in range(n)]
        for q in range(2, n + 1):
            V_z += wt * 0.5 * ca.sumsqr(x[q - 1] - w[lay.alpha_bar[q - 1]])  # (17), (18)
            put(slice(lay.x.start + (q - 1) * m, lay.x.start + q * m), x[q - 1] - w[lay.alpha_bar[q - 1]])
        for q in range(1, n):
            eps = -ca.mtimes(ca.DM(np.atleast_2d(agent.Upsilon[q - 1])), dw[lay.alpha_bar[q]])  # (19), (65)
            put(lay.alpha_bar[q], eps)
            V_eps += wt * 0.5 * ca.sumsqr(eps)
        W_star = {}
        for q in lay.W:
            key = _fit_key(agent, q)
            if key not in fit_cache:
                fit_cache[key] = fit_optimal_weights(design, agent, q, fit_samples)
            fit = dataclasses.replace(fit_cache[key], agent=i)
            fits.append(fit)
            W_star[q] = fit.W
            V_W += wt * 0.5 * ca.sumsqr(ca.DM(fit.W) - w[lay.W[q]])  # W̃ = W* − Ŵ
            put(lay.W[q], ca.DM(fit.W) - w[lay.W[q]])
        if not lay.eta:
            continue
        dkey = (_plant_key(agent), tuple(lay.eta),
                tuple((q, _arr(W_star[q]), _fit_key(agent, q)) for q in sorted(W_star)))
        if dkey not in D_cache:
            D_cache[dkey] = true_disturbance(design, agent, tuple(lay.eta), W_star)
        Dfun = D_cache[dkey]
        for q, D in zip(lay.eta, Dfun.call([t, w[lay.x]])):
            gains = agent.observer.gains[q]
            stack = [D]
            for _ in range(1, len(gains)):  # D^(ℓ), total derivatives along the loop
                stack.append(_total_derivative(stack[-1], t, w, dw))
            eta = w[lay.eta[q]]
            Dhat = [eta[l * m:(l + 1) * m] + ca.mtimes(ca.DM(np.atleast_2d(k)), x[q - 1])
                    for l, k in enumerate(gains)]  # (9), (11)
            Dt = ca.vertcat(*stack) - ca.vertcat(*Dhat)  # (14)
            put(lay.eta[q], Dt)
            Pq = np.asarray(P[(i, q)], dtype=float) if P is not None and (i, q) in P else _solve_P(agent, q)
            if Pq.shape != (m * len(gains),) * 2:
                raise ValueError(f"lyapunov_terms: P[{(i, q)}] must be {m * len(gains)} square; found {Pq.shape}")
            P_used[(i, q)] = Pq
            V_D += wt * ca.bilin(ca.DM(Pq), Dt, Dt)  # (68)
            D_all.append(ca.vertcat(*stack))
            Dt_all.append(Dt)
            blocks.append((i, q))
    V = V_cons + V_z + V_eps + V_W + V_D  # (68)
    terms = ca.Function("mascot_lyapunov_terms", [t, w], [V_cons, V_z, V_eps, V_W, V_D, V], ["t", "w"],
                        list(TERM_NAMES))
    Vdot = ca.Function("mascot_lyapunov_vdot", [t, w], [_total_derivative(V, t, w, dw)], ["t", "w"], ["Vdot"])
    empty = ca.MX(0, 1)
    dist = ca.Function("mascot_lyapunov_disturbance", [t, w],
                       [ca.vertcat(*D_all) if D_all else empty, ca.vertcat(*Dt_all) if Dt_all else empty],
                       ["t", "w"], ["D", "D_tilde"])
    xi = [ca.MX(0) if v is None else v for v in xi]  # fault states (actuators) have no coordinate
    coords = ca.Function("mascot_lyapunov_coordinates", [t, w], [ca.vertcat(*xi)], ["t", "w"], ["xi"])
    return LyapunovFunctions(terms, Vdot, dist, loop.size, tuple(blocks), tuple(fits), P_used, coords)
