r"""The weights of V: the paper's (68) for an undirected graph, a diagonal weighting for a digraph.

V = ½Eᵀ(𝐑 ⊗ I_m)E + Σ_i w_i V_i, where V_i is agent i's part of (68) (½|z_i^q|² for
q ≥ 2, ½|ε_i^q|², ½|W̃_i^q|², 𝒟̃_i^qᵀP_i^q𝒟̃_i^q) and E the tracking error (X¹ for the
laws as printed):

* **undirected** (a symmetric graph, directed or not): 𝐑 = L + H, w_i = 1, the V of (68)
  (by (20), ½Eᵀ𝓛(L̃)E = ½Z¹ᵀΔZ¹: its gradient is z¹);
* **digraph** (``[graph] directed = true`` with a_ij ≠ a_ji somewhere): with a diagonal
  P = diag(p) ≻ 0, V₁ = ½Z¹ᵀ(P ⊗ I)Z¹ and Z¹ = (L̃ ⊗ I)E (16), so 𝐑 = L̃ᵀPL̃, and
  w_i = p_i L̃_ii = p_i(Σ_j a_ij + h_i), the diagonal of L̃ᵀP. The default p = L̃⁻ᵀ1 is the
  standard choice for a nonsingular M-matrix L̃ (Qu's lemma; Zhang, Lewis & Das 2011):
  then Q = PL̃ + L̃ᵀP ≻ 0 (:mod:`mascot.verify.digraph`, docs/check.md §4f). Any p > 0 gives
  a valid V: ``[analysis] graph_weight`` (every agent, e.g. written by ``mascot synth``) sets it.

The weights are decided from the design alone, so every consumer of V (the check's rate,
its region, ``refute``, the Lyapunov audit of ``simulate``) uses the same V.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mascot.design.resolved import Design

__all__ = ["LyapunovWeights", "lyapunov_weights", "augmented_laplacian", "closed_form_p", "design_p"]


@dataclass(frozen=True, eq=False)
class LyapunovWeights:
    """𝐑 (N x N) of the consensus part and the per-agent weights w (N,) of the rest of V.

    ``p`` is the diagonal of P for a digraph (None for the paper's V); ``kind`` is
    ``"undirected"`` or ``"digraph"``.
    """

    consensus: np.ndarray
    agent: np.ndarray
    p: np.ndarray | None
    kind: str

    @property
    def digraph(self) -> bool:
        return self.kind == "digraph"


def augmented_laplacian(adjacency: np.ndarray, pinning: np.ndarray) -> np.ndarray:
    """L̃ = L + H = diag(Σ_j a_ij) − A + diag(h) (21); row i is what agent i receives."""
    A = np.asarray(adjacency, dtype=float)
    return np.diag(A.sum(axis=1)) - A + np.diag(np.asarray(pinning, dtype=float))


def closed_form_p(L_tilde: np.ndarray) -> np.ndarray:
    """p = L̃⁻ᵀ1: positive for a nonsingular M-matrix L̃ (every agent reached from the leader)."""
    return np.linalg.solve(np.asarray(L_tilde, dtype=float).T, np.ones(L_tilde.shape[0]))


def design_p(design: Design) -> np.ndarray:
    """The diagonal of P a directed design's V uses: ``[analysis] graph_weight`` of every agent, else L̃⁻ᵀ1."""
    given = [a.analysis.graph_weight for a in design.agents]
    if all(g is not None for g in given):
        return np.asarray(given, dtype=float)
    return closed_form_p(augmented_laplacian(design.graph.adjacency, design.graph.pinning))


def lyapunov_weights(design: Design, p: np.ndarray | None = None) -> LyapunovWeights:
    """The weights of V for ``design`` (module notes); ``p`` overrides the digraph's diagonal P.

    ``p`` may also be given for a symmetric graph (the digraph form of V on it, for comparison).
    """
    Lt = augmented_laplacian(design.graph.adjacency, design.graph.pinning)
    N = Lt.shape[0]
    if p is None and not design.graph.one_way:
        return LyapunovWeights(Lt, np.ones(N), None, "undirected")
    if p is None:
        p = design_p(design)
    p = np.asarray(p, dtype=float).ravel()
    if p.shape != (N,) or not np.all(p > 0):
        raise ValueError(f"lyapunov_weights: p must be {N} positive numbers; found {p!r}")
    R = Lt.T @ np.diag(p) @ Lt
    return LyapunovWeights((R + R.T) / 2, p * np.diag(Lt), p, "digraph")
