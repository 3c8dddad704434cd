r"""Theorem 1: the decay rate κ of (77), as printed and as implied by V of (68).

The proof ends in V̇ ≤ −κV + M (77) for the V of (68),
V = ½X¹ᵀL(L̃)X¹ + Σ_i (Σ_{q≥2} ½|z_i^q|² + Σ_{q<n} ½|ε_i^q|² + Σ_q ½|W̃_i^q|² + Σ_q 𝒟̃_i^qᵀP_i^q𝒟̃_i^q).
:func:`printed_terms` lists the entries of κ's minimum exactly as printed in (77);
:func:`rigorous_terms` the largest rates that actually follow from (68) and (72)-(76).

Derivation. Before their last step, (72)-(76) give V̇ ≤ M − Σ_i [c_i|z_i¹+ϖ_i|²
+ Σ_q (v_i^q|z_i^q|² + f_i^q|ε_i^q|² + w_i^q|W̃_i^q|² + 𝒟̃_i^qᵀS_i^q𝒟̃_i^q)], with
c_i = λ_min(C_i¹) − (λ̄_i¹+1)/2 (72), v, f, w the virtual/final, filter and network
coefficients of (73)-(76), and S = Q − I/2 − (1/a + 1/b)PᵀP (76), the 1/b only where the W̃
coupling of (14) exists (observer and network on the same q).

1. A part ½|x|² of V bounded by −c|x|² decays at rate 2c: z, ε, W̃ rates are twice the
   printed coefficients.
2. −𝒟̃ᵀS𝒟̃ ≤ −μ𝒟̃ᵀP𝒟̃ for all 𝒟̃ iff S − μP ⪰ 0: the best μ is λ_min(P^-1/2 S P^-1/2), the
   smallest generalised eigenvalue of (S, P). The printed λ_min(S) follows when λ_max(P) ≤ 1
   and λ_min(S) ≥ 0, not in general (never when λ_min(P) > 1 and λ_min(S) > 0).
3. Z¹+ϖ = L(L̃)X¹ (16) and Δ = L(L̃)⁻¹ (28), so ½X¹ᵀL(L̃)X¹ = ½(Z¹+ϖ)ᵀΔ(Z¹+ϖ) ≤
   ½λ_max(Δ)|Z¹+ϖ|²: the consensus part decays at rate min_i 2c_i/λ_max(Δ) (:func:`kappa`
   takes the min over agents), whatever k_i. The paper uses C1 to replace c_i by
   (k_i/2)λ_max(Δ), which gives rate k_i: C1 for a given k_i is exactly "2c_i/λ_max(Δ) ≥ k_i".
4. Leakage, a discrepancy with (74): the laws (37), (46), (55), (64) read
   Ŵ̇ = Γ⁻¹[Φ ⊙ z − λŴ], so W̃ᵀW̃̇ contains λW̃ᵀΓ⁻¹Ŵ, not the printed λW̃ᵀŴ. With W̃ = W* − Ŵ
   and W̃ᵀΓ⁻¹W* ≤ (1/(2π))W̃ᵀΓ⁻¹W̃ + (π/2)W*ᵀΓ⁻¹W* this is at most
   −λ(λ_min(Γ⁻¹) − λ_max(Γ⁻¹)/(2π))|W̃|² + (λπ/2)λ_max(Γ⁻¹)|W*|²: for Γ = 10I the leakage
   term is 10 times weaker than printed, and the network part of M changes likewise.
5. Filter coupling, a term (73) drops (n ≥ 3): (45) and (54) carry no feed-forward of
   ᾱ̇^{q−1}, so ż^q = ... − ᾱ̇^{q−1} and, with ᾱ̇^{q−1} = −(Υ^{q−1})⁻¹ε^{q−1} (19), (65),
   z^{qT}ż^q keeps z^{qT}(Υ^{q−1})⁻¹ε^{q−1} for q = 2..n−1 (the final step (63) has the
   feed-forward). Young's inequality with σ = λ_max((Υ^{q−1})⁻¹) bounds it by
   (ρ/2)|z^q|² + (σ²/(2ρ))|ε^{q−1}|²; :func:`filter_coupling` takes the ρ that leaves the
   two coefficients equal, and the rigorous virtual and filter rates are twice what is
   left. No term moves into M.

6. Leader coupling (n = 2, laws as printed, ϖ_i = h_i y^d ≠ 0): (63) couples G¹ᵀz¹ where
   (45) and the proof use G¹ᵀ(z¹ + ϖ), so (72) leaves ϖ_iᵀG_i¹z_i². With
   |G_i¹ᵀϖ_i|² ≤ λ̄_i¹h_i²Ȳ² (Ȳ ≥ sup|y^d|, ``[analysis.bounds] leader``) and Young's
   inequality with ρ = v = λ_min(C_i²) − 1/2 (:func:`leader_coupling_rho`), it costs half
   the final coefficient and adds λ̄_i¹h_i²Ȳ²/(2ρ) to M.

Terms that are not bounded at all (the leader term of the ``tracking`` variant) are
listed by :mod:`.proof_gaps`; a design carrying one is not certified.

κ is the minimum over all entries. A negative entry means no rate follows; its value then
only says so (for c_i < 0 the exact figure would involve λ_min(Δ)).

Ultimate bounds: (78) gives V ≤ M/κ ultimately, and ½λ_min(L(L̃))|X¹|² ≤ ½X¹ᵀL(L̃)X¹,
λ_min(P)|𝒟̃|² ≤ 𝒟̃ᵀP𝒟̃, so (79) and (82) need λ_min where λ_max is printed; :class:`Bounds`
keeps both. 𝒟̃^q is stacked as in (14), [D̃^q; D̃^q(1); ...] in blocks of m; P_i^q is checked
against (15) for that K_i^q.

References
----------
F. Jin, L. Chen, W. Sun, Y. Wang, "Distributed Adaptive Neural Anti-Disturbance Cooperative
Control of High-Order MIMO Nonlinear Multi-Agent Systems", IEEE Access 11 (2023)
104393-104404, eqs. (14)-(16), (28), (37), (68)-(82).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from mascot.design.model import AgentSpec
from mascot.design.errors import DesignError

__all__ = ["Term", "Condition", "Bounds", "c1_condition", "printed_terms", "rigorous_terms",
           "kappa", "ultimate_bounds", "filter_coupling", "leader_coupling_rho"]


@dataclass(frozen=True)
class Term:
    """One entry of κ's minimum: ``term`` is ``"k"``, ``"consensus"``, ``"virtual"``,
    ``"final"``, ``"filter"``, ``"observer"`` or ``"network"``; ``subsystem`` is q (1-based),
    None for ``"k"``; ``formula`` is human-readable, e.g. ``"λ_min(C_1^2) − 1/2"``."""

    term: str
    agent: int
    subsystem: int | None
    value: float
    formula: str


@dataclass(frozen=True)
class Condition:
    """An inequality ``lhs >= rhs`` of the theorem (e.g. C1 below (37))."""

    name: str
    agent: int
    lhs: float
    rhs: float
    holds: bool


@dataclass(frozen=True)
class Bounds:
    """M of (77) and the ultimate radii of (79)-(82) for a given kappa.

    Attributes
    ----------
    M, kappa : float
    X_radius, X_radius_printed : float
        sqrt(2M/(λ_min(L(L̃)) κ)); the printed (79) with λ_max(L(L̃)).
    z_radius, W_radius : float
        sqrt(2M/κ) (80), (81).
    D_radius, D_radius_printed : dict of (int, int) to float
        (agent, q) -> sqrt(M/(λ_min(P_i^q) κ)); the printed (82) with λ_max(P_i^q).
    rigorous : bool
        Whether M uses the corrected network part of item 4 of the module notes.
    """

    M: float
    kappa: float
    X_radius: float
    X_radius_printed: float
    z_radius: float
    W_radius: float
    D_radius: dict[tuple[int, int], float]
    D_radius_printed: dict[tuple[int, int], float]
    rigorous: bool


def _lmin(M: np.ndarray, last: bool = False) -> float:
    """Smallest (``last``: largest) eigenvalue of the symmetric part, the quadratic form's."""
    M = np.atleast_2d(np.asarray(M, dtype=float))
    return float(np.linalg.eigvalsh((M + M.T) / 2)[-1 if last else 0])


def _lmax(M: np.ndarray) -> float:
    return _lmin(M, last=True)


def _positive(value: float, key: str) -> float:
    if not (math.isfinite(value) and value > 0):
        raise DesignError(f"expected a finite positive number, found {value!r}", key=key)
    return float(value)


def _constant(table: Mapping[int, float], q: int, name: str, agent: AgentSpec) -> float:
    """A per-subsystem constant, or a DesignError naming it."""
    value = table.get(q)
    if value is None or not math.isfinite(value) or value <= 0:
        raise DesignError(f"expected a finite positive value, found {value!r}",
                          key=f"agents[{agent.index}].{name}[{q}]")
    return float(value)


def _g_bound(agent: AgentSpec, q: int) -> float:
    """lambda-bar_i^q of Assumption 3, which must be known where used."""
    value = agent.g_bounds[q - 1] if q <= len(agent.g_bounds) else math.nan
    if not math.isfinite(value):
        raise DesignError("λ̄ (a bound on λ_max(G G^T)) is needed here but unknown",
                          key=f"agents[{agent.index}].g_bounds[{q}]")
    return float(value)


def _K(gains: Sequence[np.ndarray]) -> np.ndarray:
    """K_i^q of (14): first block column −k^{qℓ}, identity blocks above the diagonal."""
    r, m = len(gains), np.atleast_2d(gains[0]).shape[0]
    K = np.kron(np.eye(r, k=1), np.eye(m))
    for ell, k in enumerate(gains):
        K[ell * m:(ell + 1) * m, :m] = -np.atleast_2d(k)  # (14)
    return K


def _check_P(agent: AgentSpec, q: int, P: np.ndarray | None) -> np.ndarray:
    """P_i^q: present, (m r) x (m r), symmetric positive definite, solving (15)."""
    key = f"agents[{agent.index}].P[{q}]"
    Q = agent.analysis.Q.get(q)
    if Q is None:
        raise DesignError("observer subsystem without Q", key=f"agents[{agent.index}].analysis.Q[{q}]")
    K = _K(agent.observer.gains[q])
    if P is None:
        raise DesignError("no P given for this observer subsystem", key=key)
    P = np.atleast_2d(np.asarray(P, dtype=float))
    if P.shape != K.shape:
        raise DesignError(f"expected shape {K.shape}, found {P.shape}", key=key)
    scale = 2 * np.linalg.norm(K) * np.linalg.norm(P) + np.linalg.norm(Q)
    if np.linalg.norm(P - P.T) > 1e-9 * np.linalg.norm(P) or _lmin(P) <= 0:
        raise DesignError("expected a symmetric positive definite matrix", key=key)
    if np.linalg.norm(K.T @ P + P @ K + Q) > 1e-6 * scale:  # (15)
        raise DesignError("does not solve K^T P + P K = −Q (15)", key=key)
    return P


def _observer_S(agent: AgentSpec, q: int, P: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, str]:
    """S = Q − I/2 − c PᵀP of (76)-(77), with P and the formula of c."""
    i = agent.index
    P = _check_P(agent, q, P)
    c, cf = 1 / _constant(agent.analysis.a, q, "analysis.a", agent), f"1/a_{i}^{q}"
    if agent.network is not None and q in agent.network.subsystems:  # W̃ coupling of (14), (76)
        c += 1 / _constant(agent.analysis.b, q, "analysis.b", agent)
        cf = f"(1/a_{i}^{q} + 1/b_{i}^{q})"
    S = agent.analysis.Q[q] - np.eye(P.shape[0]) / 2 - c * P.T @ P  # (76), (77)
    return S, P, f"Q_{i}^{q} − I/2 − {cf} P_{i}^{q}ᵀP_{i}^{q}"


def _network(agent: AgentSpec, q: int) -> tuple[float, float, np.ndarray, float]:
    """lambda, pi, Gamma^{-1} and the b-sum of (76) for network subsystem q."""
    net = agent.network
    lam = _constant(net.leakage, q, "network.leakage", agent)
    pi = _constant(agent.analysis.pi, q, "analysis.pi", agent)
    Gi = np.linalg.inv(np.atleast_2d(net.learning_gain[q]))
    coupling = 0.0
    if agent.observer is not None and q in agent.observer.subsystems:
        b = _constant(agent.analysis.b, q, "analysis.b", agent)
        coupling = b * sum(net.rules * _lmax(Gi.T @ k.T @ k @ Gi)  # (76)
                           for k in map(np.atleast_2d, agent.observer.gains[q]))
    return lam, pi, Gi, coupling


def _backstepping(agent: AgentSpec, factor: float) -> list[Term]:
    """virtual, final and filter entries of (77), multiplied by ``factor``."""
    i, n = agent.index, len(agent.C)
    if len(agent.Upsilon) != n - 1:
        raise DesignError(f"expected {n - 1} filter constants, found {len(agent.Upsilon)}",
                          key=f"agents[{i}].Upsilon")
    w = (lambda f: f) if factor == 1 else (lambda f: f"2[{f}]")
    out = [Term("virtual", i, q, factor * (_lmin(agent.C[q - 1]) - (_g_bound(agent, q) + 1) / 2),
                w(f"λ_min(C_{i}^{q}) − (λ̄_{i}^{q} + 1)/2")) for q in range(2, n)]  # (73)
    if n >= 2:
        out.append(Term("final", i, n, factor * (_lmin(agent.C[n - 1]) - 0.5),
                        w(f"λ_min(C_{i}^{n}) − 1/2")))  # (73)
    out += [Term("filter", i, q, factor * (_lmin(np.linalg.inv(np.atleast_2d(agent.Upsilon[q - 1]))) - 1),
                 w(f"λ_min((Υ_{i}^{q})^-1) − 1")) for q in range(1, n)]  # (72), (73), (75)
    return out


def _filter_coupled(agent: AgentSpec, printed: list[Term]) -> list[Term]:
    """The rigorous virtual, final and filter rates: twice the coefficients, after :func:`filter_coupling`.

    For q = 2..n−1 the virtual coefficient of z^q and the filter coefficient of ε^{q−1}
    share the cross term of item 5; the final step (63) has the feed-forward and keeps
    its coefficient.
    """
    i = agent.index
    coef = {(t.term, t.subsystem): t.value for t in printed}
    form = {(t.term, t.subsystem): t.formula for t in printed}
    for q in range(2, len(agent.C)):
        sigma = _lmax(np.linalg.inv(np.atleast_2d(agent.Upsilon[q - 2])))
        v, f, _ = filter_coupling(coef[("virtual", q)], coef[("filter", q - 1)], sigma)
        coef[("virtual", q)], coef[("filter", q - 1)] = v, f
        form[("virtual", q)] += f" − ρ_{i}^{q}/2"
        form[("filter", q - 1)] += f" − λ_max((Υ_{i}^{q-1})^-1)²/(2ρ_{i}^{q})"
    return [Term(t.term, i, t.subsystem, 2 * coef[(t.term, t.subsystem)], f"2[{form[(t.term, t.subsystem)]}]")
            for t in printed]


def c1_condition(agent: AgentSpec, lambda_max_delta: float) -> Condition:
    r"""Condition C1 (below (37)) for one agent, λ_max(Δ) of (28) given.

    .. math:: \lambda_{min}(C_i^1) \ge \frac{k_i}2\lambda_{max}(\Delta) + \frac12(\bar\lambda_i^1 + 1)

    It holds iff the ``consensus`` rate of :func:`rigorous_terms` is at least k_i.
    """
    lhs = _lmin(agent.C[0])
    rhs = agent.k / 2 * _positive(lambda_max_delta, "lambda_max_delta") + (_g_bound(agent, 1) + 1) / 2
    return Condition("C1", agent.index, lhs, rhs, bool(lhs >= rhs))


def printed_terms(agent: AgentSpec, P: Mapping[int, np.ndarray]) -> list[Term]:
    """The entries of kappa in (77) for one agent, exactly as printed.

    Parameters
    ----------
    agent : AgentSpec
    P : mapping of int to ndarray
        Observer subsystem q -> P_i^q solving (15) for K_i^q of (14), (m r) x (m r).

    Returns
    -------
    list of Term
        k, virtual (q = 2..n−1), final (q = n), filter (q < n), observer, network; each
        ``formula`` says what was computed.
    """
    i = agent.index
    terms = [Term("k", i, None, float(agent.k), f"k_{i}")] + _backstepping(agent, 1.0)
    for q in agent.observer.subsystems if agent.observer else ():
        S, _, f = _observer_S(agent, q, P.get(q))
        terms.append(Term("observer", i, q, _lmin(S), f"λ_min({f})"))  # (77)
    for q in agent.network.subsystems if agent.network else ():
        lam, pi, _, coupling = _network(agent, q)
        terms.append(Term("network", i, q, lam * (1 - 1 / (2 * pi)) - coupling,  # (74), (77)
                          f"λ_{i}^{q}(1 − 1/(2π_{i}^{q})) − b_{i}^{q} Σ_ℓ ι λ_max(Γ^-1 kᵀk Γ^-1)"))
    return terms


def filter_coupling(v: float, f: float, sigma: float) -> tuple[float, float, float]:
    r"""Young's inequality for the cross term z^{qT}(Υ^{q−1})^{-1}ε^{q−1} that (73) drops (module notes item 5).

    With |z^{qT}Υ^{-1}ε| ≤ (ρ/2)|z^q|² + (σ²/(2ρ))|ε|², σ = λ_max(Υ^{-1}), the coefficients
    v of |z^q|² and f of |ε^{q−1}|² in −V̇ become v − ρ/2 and f − σ²/(2ρ). The ρ that
    maximises the smaller of the two makes them equal:
    ρ = (v − f) + sqrt((v − f)² + σ²). Returns (v − ρ/2, f − σ²/(2ρ), ρ).

    >>> v, f, rho = filter_coupling(100.0, 99.0, 100.0)  # Υ = 0.01 I: ρ = 1 + √10001
    >>> round(rho, 4), round(v, 4), round(f, 4)
    (101.005, 49.4975, 49.4975)
    """
    rho = (v - f) + math.hypot(v - f, sigma)
    return v - rho / 2, f - sigma ** 2 / (2 * rho), rho


def leader_coupling_rho(agent: AgentSpec) -> float:
    """ρ of item 6 (n = 2, as printed): ρ = λ_min(C_i²) − 1/2, the final coefficient v itself.

    |ϖ_iᵀG_i¹z_i²| ≤ (ρ/2)|z_i²|² + λ̄_i¹h_i²Ȳ²/(2ρ) leaves v − ρ/2 = v/2 of the final
    coefficient (rate v, half the rate without the term) and adds λ̄_i¹h_i²Ȳ²/(2ρ) to M.
    """
    return _lmin(agent.C[1]) - 0.5


def rigorous_terms(agent: AgentSpec, P: Mapping[int, np.ndarray], lambda_max_delta: float, *,
                   leader_coupled: bool = False) -> list[Term]:
    """The largest rates that follow from V of (68) and the bounds (72)-(76).

    ``consensus`` 2[λ_min(C^1) − (λ̄^1+1)/2]/λ_max(Δ) replaces k; virtual, final and filter
    are twice the printed values (after the filter coupling of item 5; with
    ``leader_coupled``, n = 2 and the laws as printed with ϖ_i ≠ 0, the final rate is
    halved by item 6's Young bound, :func:`leader_coupling_rho`); observer is λ_min(P^-1/2 S P^-1/2); network is
    2[λ(λ_min(Γ^-1) − λ_max(Γ^-1)/(2π)) − b Σ_ℓ ι λ_max(Γ^-1 kᵀk Γ^-1)]. See the module notes.
    Parameters as :func:`printed_terms`, plus λ_max(Δ) > 0 of (28).
    """
    i, delta = agent.index, _positive(lambda_max_delta, "lambda_max_delta")
    c = _lmin(agent.C[0]) - (_g_bound(agent, 1) + 1) / 2  # (72)
    terms = [Term("consensus", i, 1, 2 * c / delta,  # (28), (72)
                  f"2[λ_min(C_{i}^1) − (λ̄_{i}^1 + 1)/2]/λ_max(Δ)")] + _filter_coupled(agent, _backstepping(agent, 1.0))
    if leader_coupled and len(agent.C) == 2:  # item 6: ϖᵀG¹z² absorbed with ρ = v
        terms = [Term(t.term, t.agent, t.subsystem, t.value / 2 if t.value > 0 else t.value,
                      f"{t.formula}/2 (ϖ_{i}ᵀG_{i}¹z_{i}² by Young, ρ = λ_min(C_{i}^2) − 1/2)")
                 if t.term == "final" else t for t in terms]
    for q in agent.observer.subsystems if agent.observer else ():
        S, Pq, f = _observer_S(agent, q, P.get(q))
        mu = float(scipy.linalg.eigh((S + S.T) / 2, Pq, eigvals_only=True)[0])  # S − μP ⪰ 0
        terms.append(Term("observer", i, q, mu, f"λ_min(P^-1/2 S P^-1/2), S = {f}"))
    for q in agent.network.subsystems if agent.network else ():
        lam, pi, Gi, coupling = _network(agent, q)
        leak = lam * (_lmin(Gi) - _lmax(Gi) / (2 * pi))  # (37), (46), (55), (64)
        terms.append(Term("network", i, q, 2 * (leak - coupling),
                          f"2[λ_{i}^{q}(λ_min(Γ^-1) − λ_max(Γ^-1)/(2π_{i}^{q})) − "
                          f"b_{i}^{q} Σ_ℓ ι λ_max(Γ^-1 kᵀk Γ^-1)]"))
    return terms


def kappa(terms: Sequence[Term]) -> tuple[float, Term]:
    """kappa of (77): the smallest term value and the term that binds (ties: the first)."""
    if not terms:
        raise DesignError("kappa needs at least one term", key="terms")
    best = terms[0]
    for t in terms[1:]:
        if t.value < best.value:
            best = t
    return float(best.value), best


def ultimate_bounds(agents: Sequence[AgentSpec], P: Mapping[tuple[int, int], np.ndarray],
                    kappa: float, lambda_min_L: float, lambda_max_L: float, *,
                    rigorous: bool = False, leader_pins: Mapping[int, float] | None = None) -> Bounds | None:
    r"""M of (77) and the radii (79)-(82).

    .. math::

        M = \sum_i\Big[\sum_{q<n}\tfrac12\bar B_i^{q2} + \sum_{obs\ q} a_i^q(\beta_i^{qr})^2
            + \sum_{net\ q}\tfrac{\lambda_i^q\pi_i^q}2 \|W_i^{q*}\|^2\Big]

    (rigorous=True: network part times λ_max((Γ_i^q)^-1)); radii as in :class:`Bounds`.

    Parameters
    ----------
    agents : sequence of AgentSpec
    P : mapping of (int, int) to ndarray
        (agent, observer q) -> P_i^q solving (15).
    kappa : float
    lambda_min_L, lambda_max_L : float
        Extreme eigenvalues of L(L̃) = (L + H) ⊗ I_m (Lemma 4).
    rigorous : bool
        Use the corrected network part of M (module notes, item 4).
    leader_pins : mapping of int to float, optional
        Agent -> h_i for the agents whose ϖ_iᵀG_i¹z_i² is bounded into M (item 6, rigorous
        only): adds λ̄_i¹h_i²Ȳ²/(2ρ_i), Ȳ from ``[analysis.bounds] leader`` (None without it).

    Returns
    -------
    Bounds or None
        None when kappa <= 0 or any agent lacks a filter, disturbance or weight bound.
    """
    if not kappa > 0:
        return None
    if not _positive(lambda_min_L, "lambda_min_L") <= _positive(lambda_max_L, "lambda_max_L"):
        raise DesignError("expected λ_min(L(L̃)) <= λ_max(L(L̃))", key="lambda_max_L")
    M, D, D_printed = 0.0, {}, {}
    for ag in agents:
        an, obs, net = ag.analysis, ag.observer, ag.network
        for q in range(1, len(ag.C)):
            if an.filter_bound.get(q) is None:
                return None
            M += 0.5 * an.filter_bound[q] ** 2  # (75)
        for q in obs.subsystems if obs else ():
            if an.disturbance_bound.get(q) is None:
                return None
            M += _constant(an.a, q, "analysis.a", ag) * an.disturbance_bound[q] ** 2  # (76)
        for q in net.subsystems if net else ():
            if an.weight_bound.get(q) is None:
                return None
            lam, pi, Gi, _ = _network(ag, q)
            M += lam * pi / 2 * (_lmax(Gi) if rigorous else 1.0) * an.weight_bound[q] ** 2  # (74)
        if rigorous and leader_pins and ag.index in leader_pins:  # item 6
            if an.leader_bound is None:
                return None
            M += _g_bound(ag, 1) * leader_pins[ag.index] ** 2 * an.leader_bound ** 2 / (2 * leader_coupling_rho(ag))
    for ag in agents:
        for q in ag.observer.subsystems if ag.observer else ():
            Pq = _check_P(ag, q, P.get((ag.index, q)))
            D[(ag.index, q)] = math.sqrt(M / (_lmin(Pq) * kappa))  # (82), corrected
            D_printed[(ag.index, q)] = math.sqrt(M / (_lmax(Pq) * kappa))  # (82) as printed
    r = math.sqrt(2 * M / kappa)  # (80), (81)
    return Bounds(M=M, kappa=float(kappa),
                  X_radius=math.sqrt(2 * M / (lambda_min_L * kappa)),  # (79), corrected
                  X_radius_printed=math.sqrt(2 * M / (lambda_max_L * kappa)),  # (79) as printed
                  z_radius=r, W_radius=r, D_radius=D, D_radius_printed=D_printed, rigorous=rigorous)
