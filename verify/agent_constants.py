"""The constants of one agent that Theorem 1's rates and M are built from, each checked where it is read.

Eigenvalues of quadratic forms, per-subsystem constants of ``[analysis]`` (a, b, π),
λ̄ of Assumption 3, K and P of (14)-(15), S of (76), the network's λ, π, Γ⁻¹ and the
b-coupling of (76), the filter weight ρ_B (docs/check.md §4e). A missing or
non-positive constant is a :class:`~mascot.kernel.errors.DesignError` naming its key.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from mascot.design.resolved import AgentSpec
from mascot.kernel.errors import DesignError

__all__ = ["lmin", "lmax", "positive", "constant", "g_bound", "observer_K", "check_P", "observer_S",
           "network_constants", "filter_weight"]


def lmin(M: np.ndarray, last: bool = False) -> float:
    """Smallest (``last``: largest) eigenvalue of the symmetric part, the quadratic form's."""
    M = np.atleast_2d(np.asarray(M, dtype=float))
    return float(np.linalg.eigvalsh((M + M.T) / 2)[-1 if last else 0])


def lmax(M: np.ndarray) -> float:
    """Largest eigenvalue of the symmetric part."""
    return lmin(M, last=True)


def positive(value: float, key: str) -> float:
    """``value`` if it is finite and > 0, else a DesignError naming ``key``."""
    if not (math.isfinite(value) and value > 0):
        raise DesignError(f"expected a finite positive number, found {value!r}", key=key)
    return float(value)


def constant(table: Mapping[int, float], q: int, name: str, agent: AgentSpec) -> float:
    """A per-subsystem constant, or a DesignError naming it."""
    value = table.get(q)
    if value is None or not math.isfinite(value) or value <= 0:
        raise DesignError(f"expected a finite positive value, found {value!r}",
                          key=f"agents[{agent.index}].{name}[{q}]")
    return float(value)


def g_bound(agent: AgentSpec, q: int) -> float:
    """lambda-bar_i^q of Assumption 3, which must be known where used."""
    value = agent.g_bounds[q - 1] if q <= len(agent.g_bounds) else math.nan
    if not math.isfinite(value):
        raise DesignError("λ̄ (a bound on λ_max(G G^T)) is needed here but unknown",
                          key=f"agents[{agent.index}].g_bounds[{q}]")
    return float(value)


def observer_K(gains: Sequence[np.ndarray]) -> np.ndarray:
    """K_i^q of (14): first block column −k^{qℓ}, identity blocks above the diagonal."""
    r, m = len(gains), np.atleast_2d(gains[0]).shape[0]
    K = np.kron(np.eye(r, k=1), np.eye(m))
    for ell, k in enumerate(gains):
        K[ell * m:(ell + 1) * m, :m] = -np.atleast_2d(k)  # (14)
    return K


def check_P(agent: AgentSpec, q: int, P: np.ndarray | None) -> np.ndarray:
    """P_i^q: present, (m r) x (m r), symmetric positive definite, solving (15)."""
    key = f"agents[{agent.index}].P[{q}]"
    Q = agent.analysis.Q.get(q)
    if Q is None:
        raise DesignError("observer subsystem without Q", key=f"agents[{agent.index}].analysis.Q[{q}]")
    K = observer_K(agent.observer.gains[q])
    if P is None:
        raise DesignError("no P given for this observer subsystem", key=key)
    P = np.atleast_2d(np.asarray(P, dtype=float))
    if P.shape != K.shape:
        raise DesignError(f"expected shape {K.shape}, found {P.shape}", key=key)
    scale = 2 * np.linalg.norm(K) * np.linalg.norm(P) + np.linalg.norm(Q)
    if np.linalg.norm(P - P.T) > 1e-9 * np.linalg.norm(P) or lmin(P) <= 0:
        raise DesignError("expected a symmetric positive definite matrix", key=key)
    if np.linalg.norm(K.T @ P + P @ K + Q) > 1e-6 * scale:  # (15)
        raise DesignError("does not solve K^T P + P K = −Q (15)", key=key)
    return P


def observer_S(agent: AgentSpec, q: int, P: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, str]:
    """S = Q − I/2 − c PᵀP of (76)-(77), with P and the formula of c."""
    i = agent.index
    P = check_P(agent, q, P)
    c, cf = 1 / constant(agent.analysis.a, q, "analysis.a", agent), f"1/a_{i}^{q}"
    if agent.network is not None and q in agent.network.subsystems:  # W̃ coupling of (14), (76)
        c += 1 / constant(agent.analysis.b, q, "analysis.b", agent)
        cf = f"(1/a_{i}^{q} + 1/b_{i}^{q})"
    S = agent.analysis.Q[q] - np.eye(P.shape[0]) / 2 - c * P.T @ P  # (76), (77)
    return S, P, f"Q_{i}^{q} − I/2 − {cf} P_{i}^{q}ᵀP_{i}^{q}"


def network_constants(agent: AgentSpec, q: int) -> tuple[float, float, np.ndarray, float]:
    """lambda, pi, Gamma^{-1} and the b-sum of (76) for network subsystem q."""
    net = agent.network
    lam = constant(net.leakage, q, "network.leakage", agent)
    pi = constant(agent.analysis.pi, q, "analysis.pi", agent)
    Gi = np.linalg.inv(np.atleast_2d(net.learning_gain[q]))
    coupling = 0.0
    if agent.observer is not None and q in agent.observer.subsystems:
        b = constant(agent.analysis.b, q, "analysis.b", agent)
        coupling = b * sum(net.rules * lmax(Gi.T @ k.T @ k @ Gi)  # (76)
                           for k in map(np.atleast_2d, agent.observer.gains[q]))
    return lam, pi, Gi, coupling


def filter_weight(agent: AgentSpec, q: int) -> float:
    """ρ_B of the filter coupling of subsystem q (docs/check.md §4e; 1 when not given: the paper's (75))."""
    return float(agent.analysis.filter_weight.get(q, 1.0))
