"""From a design to the blocks of :mod:`.blocks`, and the constants back into it.

* :func:`graph_spectrum`: λ_min, λ_max of L(L̃) and λ_max(Δ), by numpy/ARPACK;
* :func:`agent_signature`: identical agents are grouped and evaluated once;
* :func:`blocks_of`: one agent's observer/network subsystems as :class:`~.blocks.Block`;
* :func:`apply_constants`: Q = −(KᵀP + PK), a, b, π into each agent's analysis.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace

import numpy as np

from mascot.design.resolved import AgentSpec, Design
from mascot.kernel.errors import DesignError
from mascot.symbolic.hodo import observer_matrix

from mascot.verify.lemma4 import laplacian, pd_bound
from .blocks import Block

__all__ = ["GraphSpectrum", "graph_spectrum", "agent_signature", "blocks_of", "coupling", "bounds_given",
           "apply_constants"]

_K_CACHE: dict[bytes, np.ndarray] = {}


@dataclass(frozen=True)
class GraphSpectrum:
    """λ_min, λ_max of L(L̃) = (L + H) ⊗ I_m and λ_max(Δ) = 1/λ_min (28)."""

    lambda_min: float
    lambda_max: float
    lambda_max_delta: float


def graph_spectrum(design: Design) -> GraphSpectrum:
    """The spectrum Theorem 1 needs, by numpy/ARPACK (`mascot check` also verifies identity (20)).

    A directed, non-symmetric graph has none: synth's searches are built on Lemma 4's
    symmetric L + H and are refused for it (``mascot check`` derives the digraph's rate, §4f).
    """
    if design.graph.one_way:
        raise DesignError("mascot synth does not search gains for a directed, non-symmetric graph yet: its "
                          "searches use Lemma 4's symmetric L + H (mascot check derives the digraph's rate, "
                          "docs/check.md §4f)", key="graph.directed")
    Lt = laplacian(design.graph.adjacency) + np.diag(design.graph.pinning)  # (21)
    lam = None
    if Lt.shape[0] > 200:  # sparse extreme eigenvalues (shift-invert at 0 for the smallest)
        import scipy.sparse
        import scipy.sparse.linalg

        try:
            S = scipy.sparse.csc_matrix(Lt)
            lo = scipy.sparse.linalg.eigsh(S, k=1, sigma=0.0, which="LM", return_eigenvectors=False)[0]
            hi = scipy.sparse.linalg.eigsh(S, k=1, which="LA", return_eigenvectors=False)[0]
            lam = [float(lo), float(hi)]
        except (RuntimeError, ArithmeticError, ValueError):  # ARPACK trouble or singular: the dense way
            lam = None
    if lam is None:
        lam = [float(x) for x in np.linalg.eigvalsh(Lt)[[0, -1]]]
    if not (lam[-1] > 0 and lam[0] > pd_bound(Lt.shape[0], lam[-1])):
        raise DesignError("L(L̃) is not positive definite (Lemma 4): Theorem 1 does not apply", key="graph")
    return GraphSpectrum(lam[0], lam[-1], 1.0 / lam[0])


def bounds_given(design: Design) -> bool:
    for ag in design.agents:
        an = ag.analysis
        if any(an.filter_bound.get(q) is None for q in range(1, design.system.order)):
            return False
        if any(an.disturbance_bound.get(q) is None for q in (ag.observer.subsystems if ag.observer else ())):
            return False
        if any(an.weight_bound.get(q) is None for q in (ag.network.subsystems if ag.network else ())):
            return False
    return True  # the perturbations' bounds (leader, leader_rate, unobserved): constants._fixed_M


def apply_constants(design: Design, constants: list) -> Design:
    """The design with Q, a, b, π of ``constants`` (:class:`~.constants.BlockConstants`) applied."""
    by_agent: dict[int, list] = {}
    for c in constants:
        by_agent.setdefault(c.agent, []).append(c)
    agents = []
    for ag in design.agents:
        an = ag.analysis
        Q, a, b, pi = dict(an.Q), dict(an.a), dict(an.b), dict(an.pi)
        for c in by_agent.get(ag.index, []):
            for table, value in ((a, c.a), (b, c.b), (pi, c.pi)):
                if value is not None:
                    table[c.subsystem] = float(value)
            if c.Q is not None:
                Q[c.subsystem] = c.Q
        agents.append(replace(ag, analysis=replace(an, Q=Q, a=a, b=b, pi=pi)))
    return replace(design, agents=tuple(agents))


def _lmax(M: np.ndarray) -> float:
    return float(np.linalg.eigvalsh((M + M.T) / 2)[-1])


def coupling(gains, Gamma: np.ndarray, rules: int) -> float:
    """s = Σ_ℓ ι λ_max(Γ⁻¹ k^{qℓT} k^{qℓ} Γ⁻¹) of (76)."""
    Gi = np.linalg.inv(np.atleast_2d(Gamma))
    return float(sum(rules * _lmax(Gi.T @ k.T @ k @ Gi) for k in map(np.atleast_2d, gains)))  # (76)


def _K(gains) -> np.ndarray:
    key = b"".join(np.ascontiguousarray(g, dtype=float).tobytes() + bytes(str(np.shape(g)), "ascii") for g in gains)
    if key not in _K_CACHE:
        _K_CACHE[key] = observer_matrix(gains)  # (14), derived from the HODO (9)-(12)
    return _K_CACHE[key]


def _bytes(x) -> bytes:
    a = np.ascontiguousarray(x, dtype=float)
    return a.tobytes() + bytes(str(a.shape), "ascii")


def agent_signature(agent: AgentSpec, perturbations: tuple = ()) -> bytes:
    """A digest of every number of an agent that Theorem 1 reads (not its index or initial state).

    ``perturbations`` (:func:`mascot.verify.proof_gaps.perturbations` of the agent) count:
    they halve coefficients and add to M.
    """
    parts = [repr((agent.k, agent.g_bounds)).encode(), *map(_bytes, agent.C), b"|", *map(_bytes, agent.Upsilon)]
    parts += [repr([(p.kind, p.subsystem, p.scale) for p in perturbations]).encode()]
    if agent.observer:
        ob = agent.observer
        parts += [repr((ob.order, ob.subsystems)).encode()] + [_bytes(k) for q in ob.subsystems for k in ob.gains[q]]
    if agent.network:
        nw = agent.network
        parts += [repr((nw.subsystems, nw.rules, [nw.leakage[q] for q in nw.subsystems])).encode()]
        parts += [_bytes(nw.learning_gain[q]) for q in nw.subsystems]
    an = agent.analysis
    parts += [repr([sorted(d.items()) for d in (an.a, an.b, an.pi, an.filter_bound, an.disturbance_bound,
                                               an.weight_bound, an.unobserved_bound, an.filter_weight)]).encode()]
    parts += [repr((an.leader_bound, an.leader_rate_bound)).encode()]
    parts += [_bytes(an.Q[q]) for q in sorted(an.Q)]
    return hashlib.sha256(b"\x00".join(parts)).digest()


def blocks_of(agent: AgentSpec) -> list[tuple[int, Block]]:
    """The blocks (q, Block) of one agent, q ascending."""
    obs = agent.observer.subsystems if agent.observer else ()
    net = agent.network.subsystems if agent.network else ()
    an = agent.analysis
    out = []
    for q in sorted(set(obs) | set(net)):
        K = _K(agent.observer.gains[q]) if q in obs else None
        lam = g_min = g_max = None
        s = 0.0
        if q in net:
            nw = agent.network
            lam = float(nw.leakage[q])
            gi = np.linalg.eigvalsh(np.linalg.inv(np.atleast_2d(nw.learning_gain[q])))
            g_min, g_max = float(gi[0]), float(gi[-1])
            if K is not None:
                s = coupling(agent.observer.gains[q], nw.learning_gain[q], nw.rules)
        kind = "both" if K is not None and lam is not None else ("observer" if K is not None else "network")
        out.append((q, Block(kind, K, s, lam, g_min, g_max,
                             an.disturbance_bound.get(q) if K is not None else None,
                             an.weight_bound.get(q) if lam is not None else None)))
    return out


