r"""Directed graphs: the M-matrix lemma that replaces Lemma 4, and the rigorous rate of the weighted V.

**The lemma** (:func:`check_digraph`). With a_ij > 0 when agent i receives from j, L̃ = L + H
is a Z-matrix with positive diagonal. When every agent is reachable from the leader (a
spanning tree rooted at it: :func:`mascot.design.graph_structure.validate_graph`), L̃ is a
nonsingular M-matrix, so p = L̃⁻ᵀ1 > 0 and, with P = diag(p),

  Q = PL̃ + L̃ᵀP ≻ 0

(Q is a symmetric Z-matrix with Q1 = PL̃1 + L̃ᵀp = Ph + 1 > 0: strictly diagonally dominant
with positive diagonal; Qu's lemma, Zhang, Lewis & Das 2011). mascot computes p by a
solve, and cross-checks both facts independently: every eigenvalue of L̃ has a positive
real part (LAPACK's nonsymmetric eigensolver: the M-matrix property), and Q ≻ 0 by a
Cholesky factorisation (besides its smallest eigenvalue).

**The rate** (:func:`digraph_rate`, docs/check.md §4f). The symmetric proof's first part of
V, ½Eᵀ𝓛(L̃)E, has gradient z¹ only because L̃ = L̃ᵀ. For a digraph V weighs
(:mod:`mascot.symbolic.lyapunov_weights`):

  V = ½Σ_i p_i|z_i¹|² + Σ_i w_i V_i,  w_i = p_i L̃_ii,

with V_i agent i's part of (68). Along the loop V̇₁ = Σ_i ζ_iᵀ(ẋ_i¹ − ẏ^d) with ζ = (T ⊗ I)z¹,
T = L̃ᵀP: T_ii = w_i, T_ij = −a_ji p_j (j ≠ i). Writing ζ_i = w_i z_i¹ + r_i, the w_i part is
agent i's own derivation of §4, weighted by w_i (the cancellations of (45), (63) and the
update law (37) happen inside it, so every rate entry of agent i's rest is unchanged), and

  r_iᵀ(ẋ_i¹ − ẏ^d) = r_iᵀ(−C_i¹z_i¹ + G_i¹z_i² + G_i¹ε_i¹ + Γ⁻¹(W̃_i¹ ⊙ Φ_i¹) + D̃_i¹) − r_iᵀẏ^d

is left. Every part but the last is bilinear in error coordinates: r_i is linear in the
out-neighbours' z_j¹. In the coordinates ξ_b = √(part b of V) each is bounded by
|T_ij| β_b √(2/p_j) ξ_j ξ_b, β_b the bound of that signal per unit of ξ_b (√λ̄_i¹√(2/w_i) for
z_i² and ε_i¹, λ_max(Γ⁻¹)√ι√(2/w_i) for W̃_i¹ (|Φ̄|₂ ≤ √ι), √(λ_max(E₀P_i⁻¹E₀ᵀ)/w_i) for 𝒟̃_i¹),
and the z¹–z¹ products by |T_ij|λ_max(C_i¹)|z_j¹||z_i¹|. So −V̇ ≥ ξᵀ𝓜ξ − M with 𝓜 the
symmetric *comparison matrix*: on its diagonal the rate entries of §4 (2L̃_ii c_i for z_i¹,
c_i = λ_min(C_i¹) − (λ̄_i¹ + 1)/2), off it minus half those products. V = |ξ|², so the rate is
κ = λ_min(𝓜) (≤ every diagonal entry).

The signals (§4b) on q = 1 enter through ζ: Σ_i ζ_iᵀẏ^d = Σ_j h_j p_j z_j¹ᵀẏ^d (only pinned
agents, since 1ᵀL̃ᵀ = hᵀ), and an unobserved D_i¹ as Σ_j T_ij z_j¹ᵀD_i¹. Each z_j¹ they touch
gets Young's inequality with δ_j = κ₀/2 (κ₀ = λ_min(𝓜) before them): κ = λ_min(𝓜 − (κ₀/2)Σ_j e_je_jᵀ)
≥ κ₀/2, and each of the n_j signals of z_j¹ adds n_j s²/(p_j κ₀) to M (s its scaled bound;
(Σ_k a_k)² ≤ n Σ a_k²). Perturbations on q ≥ 2 stay inside agent i's own derivation
(halved entry, M term times w_i).

References
----------
H. Zhang, F. L. Lewis, A. Das, "Optimal design for synchronization of cooperative systems:
state feedback, observer and output feedback", IEEE TAC 56(8) (2011) 1948-1952, Lemma 3;
A. Das, F. L. Lewis, "Distributed adaptive control for synchronization of unknown nonlinear
networked systems", Automatica 46 (2010) 2014-2021.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from mascot.design.graph_structure import graph_structure, unreachable
from mascot.design.resolved import Design
from mascot.symbolic.lyapunov_weights import LyapunovWeights, augmented_laplacian, closed_form_p, lyapunov_weights
from .agent_constants import check_P, g_bound, lmax
from .lemma4 import PD_RTOL, pd_bound
from .m_constant import Contribution, Perturbation
from .theorem1 import Term, rigorous_terms

__all__ = ["DigraphLemma", "DigraphRate", "check_digraph", "digraph_rate"]


@dataclass(frozen=True, eq=False)
class DigraphLemma:
    """The M-matrix lemma for a digraph (module notes)."""

    L_tilde: np.ndarray
    """L̃ = L + H, N x N (row i: what agent i receives)."""
    eigenvalues: np.ndarray
    """Eigenvalues of L̃ (complex), by ascending real part."""
    m_matrix: bool
    """Every eigenvalue has a real part > PD_RTOL × max |λ| (L̃ a nonsingular M-matrix)."""
    p: np.ndarray
    """The diagonal of P (closed form L̃⁻ᵀ1 unless given)."""
    Q: np.ndarray
    """PL̃ + L̃ᵀP."""
    q_min: float
    q_max: float
    cholesky: bool
    """Q has a Cholesky factor (numpy): positive definite, independently of its eigenvalues."""
    unreachable: tuple[int, ...]
    """Agents (1-based) the leader reaches along no path of links."""
    closed_form: bool
    """p is L̃⁻ᵀ1 (False: given by the caller)."""

    @property
    def holds(self) -> bool:
        """L̃ is a nonsingular M-matrix, p > 0 and Q ≻ 0 (both by eigenvalues and by Cholesky)."""
        return bool(self.m_matrix and np.all(self.p > 0) and self.cholesky
                    and self.q_min > pd_bound(self.Q.shape[0], self.q_max))

    @property
    def weights(self) -> np.ndarray:
        """w_i = p_i L̃_ii, the weight of agent i's rest of V."""
        return self.p * np.diag(self.L_tilde)

    def to_json(self) -> dict:
        num = (lambda x: float(x) if math.isfinite(float(x)) else None)
        return {"holds": self.holds, "m_matrix": bool(self.m_matrix), "cholesky": bool(self.cholesky),
                "p": [num(v) for v in self.p], "q_min": num(self.q_min), "q_max": num(self.q_max),
                "min_real_eigenvalue": num(self.eigenvalues.real.min()), "closed_form": bool(self.closed_form),
                "unreachable": list(self.unreachable)}


def check_digraph(adjacency, pinning, p: np.ndarray | None = None) -> DigraphLemma:
    """The lemma of the module notes for a (possibly non-symmetric) graph.

    Parameters
    ----------
    adjacency : array_like
        a_ij ≥ 0, agent i receives from j; zero diagonal.
    pinning : array_like
        h_i ≥ 0.
    p : array_like, optional
        The diagonal of P; default the closed form L̃⁻ᵀ1.

    Returns
    -------
    DigraphLemma
    """
    a, h = graph_structure(adjacency, pinning, directed=True)
    Lt = augmented_laplacian(a, h)
    lam = np.linalg.eigvals(Lt)
    lam = lam[np.argsort(lam.real)]
    scale = max(float(np.max(np.abs(lam))), 1e-300)
    m_matrix = bool(lam.real.min() > PD_RTOL * scale)
    closed = p is None
    if closed:
        try:
            p = closed_form_p(Lt)
        except np.linalg.LinAlgError:  # singular: an agent the leader does not reach
            p = np.full(Lt.shape[0], np.nan)
    else:
        p = np.asarray(p, dtype=float).ravel()
    if not np.all(np.isfinite(p)):
        return DigraphLemma(Lt, lam, m_matrix, p, np.full(Lt.shape, np.nan), math.nan, math.nan, False,
                            tuple(int(i) + 1 for i in unreachable(a, h)), closed)
    Q = np.diag(p) @ Lt + Lt.T @ np.diag(p)
    Q = (Q + Q.T) / 2
    ev = np.linalg.eigvalsh(Q)
    try:
        np.linalg.cholesky(Q)
        chol = True
    except np.linalg.LinAlgError:
        chol = False
    return DigraphLemma(Lt, lam, m_matrix, p, Q, float(ev[0]), float(ev[-1]), chol,
                        tuple(int(i) + 1 for i in unreachable(a, h)), closed)


@dataclass(frozen=True, eq=False)
class DigraphRate:
    """The rigorous rate of the weighted V and what M needs beyond agent i's own terms."""

    weights: LyapunovWeights
    kappa0: float
    """λ_min(𝓜) before the q = 1 signals."""
    kappa: float
    """λ_min(𝓜) after them: the rigorous rate."""
    matrix: np.ndarray
    """𝓜 (after the q = 1 signals)."""
    labels: tuple[tuple[int, str, int], ...]
    """(agent, term, q) of each row of 𝓜."""
    terms: tuple[Term, ...]
    """The diagonal entries, per agent, and the ``coupling`` entry λ_min(𝓜)."""
    q1_contributions: tuple[Contribution, ...] = field(default_factory=tuple)
    """The M terms of the q = 1 signals (Young with δ_j = κ₀/2)."""


def _block_gain(agent, term: Term, m: int, w: float, P: Mapping[int, np.ndarray]) -> float | None:
    """β_b: the bound of the signal block b puts into ẋ_i¹, per unit of ξ_b = √(w_i × part b of V)."""
    q = term.subsystem
    if term.term in ("virtual", "final") and q == 2 or term.term == "filter" and q == 1:
        return math.sqrt(g_bound(agent, 1)) * math.sqrt(2 / w)  # G¹z², G¹ε¹
    if term.term == "network" and q == 1:
        Gi = np.linalg.inv(np.atleast_2d(agent.network.learning_gain[1]))
        return lmax(Gi) * math.sqrt(agent.network.rules) * math.sqrt(2 / w)  # Γ⁻¹(W̃ ⊙ Φ), |Φ̄| ≤ √ι
    if term.term == "observer" and q == 1:
        Pq = check_P(agent, 1, P.get(1))
        Pinv = np.linalg.inv(Pq)
        return math.sqrt(lmax(Pinv[:m, :m]) / w)  # D̃¹⁰, the first block of 𝒟̃¹
    return None


def digraph_rate(design: Design, P: Mapping[tuple[int, int], np.ndarray],
                 perturbed: Mapping[int, Sequence[Perturbation]], weights: LyapunovWeights | None = None) -> DigraphRate:
    """κ of the weighted V for ``design`` (module notes) with the observers' P_i^q given.

    Parameters
    ----------
    design : Design
    P : mapping of (int, int) to ndarray
        (agent, observer q) -> P_i^q of (15).
    perturbed : mapping of int to sequence of Perturbation
        :func:`mascot.verify.proof_gaps.perturbations` of the design.
    weights : LyapunovWeights, optional
        Default :func:`mascot.symbolic.lyapunov_weights.lyapunov_weights` of the design.
    """
    weights = weights or lyapunov_weights(design)
    if weights.p is None:
        raise ValueError("digraph_rate: the design's V is the undirected one (no diagonal P)")
    m = design.system.dim
    Lt = augmented_laplacian(design.graph.adjacency, design.graph.pinning)
    p, w = weights.p, weights.agent
    N = len(design.agents)
    T = Lt.T @ np.diag(p)  # ζ = (T ⊗ I) z¹
    labels: list[tuple[int, str, int]] = [(a.index, "consensus", 1) for a in design.agents]
    diag_z: list[float] = []  # the N z¹ rows first, then every agent's other entries (the order of ``labels``)
    diag: list[float] = []
    shown_z: list[Term] = []
    shown: list[Term] = []
    gains: list[tuple[int, float]] = []  # (agent row, β) of each non-z¹ row
    for k, agent in enumerate(design.agents):
        Pa = {q: P[(agent.index, q)] for q in (agent.observer.subsystems if agent.observer else ())
              if (agent.index, q) in P}
        own = {x.subsystem for x in perturbed.get(agent.index, ()) if x.subsystem != 1}
        terms = rigorous_terms(agent, Pa, 1.0, perturbed=own)
        for t in terms:
            if t.term == "consensus":
                value = Lt[k, k] * t.value  # 2 L̃_ii c_i
                diag_z.append(value)
                i = agent.index
                shown_z.append(Term("consensus", i, 1, value, f"2L̃_{i}{i}[λ_min(C_{i}^1) − (λ̄_{i}^1 + 1)/2]"))
        for t in terms:
            if t.term == "consensus":
                continue
            labels.append((agent.index, t.term, t.subsystem))
            diag.append(t.value)
            shown.append(t)
            gains.append((k, _block_gain(agent, t, m, w[k], Pa) or 0.0))
    diag, shown = diag_z + diag, shown_z + shown
    size = len(diag)
    Mx = np.diag(np.asarray(diag, dtype=float))
    lam_C = [lmax(a.C[0]) for a in design.agents]
    for i in range(N):  # z¹–z¹: |T_ij| λ_max(C_i¹) |z_j||z_i|, in ξ: × 2/√(p_i p_j)
        for j in range(N):
            if i != j and T[i, j] != 0:
                c = abs(T[i, j]) * lam_C[i] * 2 / math.sqrt(p[i] * p[j])
                Mx[i, j] -= c / 2
                Mx[j, i] -= c / 2
    for row, (k, beta) in enumerate(gains, start=N):  # r_kᵀ s_k: Σ_j |T_kj| β √(2/p_j) ξ_j ξ_b
        if beta == 0.0:
            continue
        for j in range(N):
            if j != k and T[k, j] != 0:
                c = abs(T[k, j]) * beta * math.sqrt(2 / p[j])
                Mx[row, j] -= c / 2
                Mx[j, row] -= c / 2
    kappa0 = float(np.linalg.eigvalsh(Mx)[0])
    # the q = 1 signals, through ζ (module notes)
    by_agent = {a.index: k for k, a in enumerate(design.agents)}
    sources: dict[int, list[tuple[int, str, float]]] = {}  # z¹ row j -> (owner agent, kind, scale)
    h = np.asarray(design.graph.pinning, dtype=float)
    for i_agent, ps in perturbed.items():
        k = by_agent[i_agent]
        for x in ps:
            if x.subsystem != 1:
                continue
            if x.kind == "leader_rate":
                if h[k] > 0:
                    sources.setdefault(k, []).append((i_agent, "leader_rate", h[k] * p[k]))
            else:  # unobserved D_k¹ enters ζ_k = Σ_j T_kj z_j
                for j in range(N):
                    if T[k, j] != 0:
                        sources.setdefault(j, []).append((i_agent, x.kind, abs(T[k, j]) * x.scale))
    contributions: list[Contribution] = []
    Mp = Mx.copy()
    if sources and kappa0 > 0:
        for j, src in sorted(sources.items()):
            Mp[j, j] -= kappa0 / 2
            n_j = len(src)
            for owner, kind, s in src:
                contributions.append(Contribution(owner, 1, "perturbation", n_j * s * s / (p[j] * kappa0),
                                                  ((kind, 1, 1.0),),
                                                  f"{n_j}({s:.4g}·{'Ȳ₁' if kind == 'leader_rate' else f'D̄_{owner}¹'})²"
                                                  f"/(p_{design.agents[j].index}κ₀)"))
            shown[j] = Term("consensus", shown[j].agent, 1, float(Mp[j, j]), f"{shown[j].formula} − κ₀/2 (Young, §4f)")
    lam, vec = np.linalg.eigh(Mp) if size else (np.array([kappa0]), np.ones((1, 1)))
    kappa = float(lam[0]) if sources and kappa0 > 0 else kappa0
    top = labels[int(np.argmax(np.abs(vec[:, 0])))] if size else (design.agents[0].index, "consensus", 1)
    shown.append(Term("coupling", top[0], None, kappa,
                      f"λ_min(𝓜), the comparison matrix of the digraph's V (§4f); its eigenvector lies most on "
                      f"the {top[1]} entry of agent {top[0]}, q = {top[2]}"))
    return DigraphRate(weights, kappa0, kappa, Mp, tuple(labels), tuple(shown), tuple(contributions))
