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

6. Perturbations, bounded by Young's inequality (:class:`Perturbation`): an additive signal
   s in the derivative of z_i^q (q = 1: of the consensus part) leaves z^qᵀs in V̇. With
   |s| ≤ s̄ on the region and ρ > 0, |z^qᵀs| ≤ (ρ/2)|z^q|² + s̄²/(2ρ); mascot takes ρ = v,
   the coefficient v of |z^q|² itself (:func:`young_rho`), so the coefficient halves and M
   gains s̄²/(2v); several signals on the same q share one ρ: (Σ s̄)²/(2v). For v ≤ 0 there
   is no ρ > 0 that helps and no rate: the entry keeps 2v ≤ 0 and no M is computed. The
   signals (:mod:`.proof_gaps` decides where each is present):

   * ``leader`` (n = 2, laws as printed, ϖ_i = h_i y^d ≠ 0): (63) couples G¹ᵀz¹ where (45)
     and the proof use G¹ᵀ(z¹ + ϖ), so (72) leaves ϖ_iᵀG_i¹z_i², a signal of z_i² with
     |G_i¹ᵀϖ_i| ≤ √λ̄_i¹ h_i Ȳ (Ȳ ≥ sup|y^d|, ``[analysis.bounds] leader``);
   * ``leader_rate`` (variant ``tracking``, every agent): the first part of V is
     ½Eᵀ𝓛(L̃)E of the tracking error E = X¹ − 1⊗y^d (item 7), whose derivative keeps
     −z_i¹ᵀẏ^d, with Ȳ₁ ≥ sup|ẏ^d| (``[analysis.bounds] leader_rate``);
   * ``unobserved`` (a subsystem q without an observer whose compounded disturbance D_i^q
     = Δf^q + d^q (− Γ⁻¹W*⊙Φ with a network, (6)-(7)) is not identically 0): z^qᵀD^q
     stays in V̇ (no D̂ cancels it), with D̄ ≥ sup|D^q| (``[analysis.bounds] unobserved``).

7. The ``tracking`` variant: (36), (37), (45) use ζ = z¹ in place of z¹ + ϖ. V of (68) is
   taken with ½Eᵀ𝓛(L̃)E, E = X¹ − 1⊗y^d, in place of ½X¹ᵀ𝓛(L̃)X¹. Since 𝓛(L̃)1⊗y^d =
   h⊗y^d (L1 = 0), Z¹ = 𝓛(L̃)E (16): the gradient of the first part is z¹, and
   V̇₁ = Σ_i z_i¹ᵀ(ẋ_i¹ − ẏ^d). With (8), (17), (65) and (36) with ζ = z¹,
   ẋ_i¹ = −C¹z¹ + G¹z² + G¹ε¹ + Γ⁻¹(W̃¹⊙Φ¹) + D̃¹, which is (72) with z¹ + ϖ replaced by z¹
   throughout, plus −z_i¹ᵀẏ^d: the cross term z¹ᵀG¹z² cancels the −z²ᵀG¹ᵀz¹ of (45) or
   (63), and z¹ᵀΓ⁻¹(W̃¹⊙Φ¹) the update law (37) with ζ = z¹, as in the printed proof. Lemma 4
   applies to E as to X¹: ½Eᵀ𝓛E = ½Z¹ᵀΔZ¹ ≤ ½λ_max(Δ)|Z¹|², so item 3 is unchanged.

Terms that are not bounded at all (agents running different variants: V has no single
first part for both) are listed by :mod:`.proof_gaps`; a design carrying one is not certified.

κ is the minimum over all entries. A negative entry means no rate follows; its value then
only says so (for c_i < 0 the exact figure would involve λ_min(Δ)).

Ultimate bounds: (78) gives V ≤ M/κ ultimately (for κ > 0 only: M and the radii are
computed only for a positive rate), and ½λ_min(L(L̃))|X¹|² ≤ ½X¹ᵀL(L̃)X¹ (E in place of X¹
for ``tracking``),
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
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from mascot.design.model import AgentSpec
from mascot.kernel.errors import DesignError

__all__ = ["Term", "Condition", "Bounds", "Perturbation", "Contribution", "c1_condition", "printed_terms",
           "rigorous_terms", "young_rho", "m_contributions", "evaluate_M", "evaluate_M_squared", "design_bound", "kappa",
           "ultimate_bounds", "filter_coupling", "leader_coupling_rho"]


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
class Perturbation:
    """A signal in the derivative of z_i^q that V̇ keeps and Young's inequality bounds (module notes, item 6).

    ``kind`` is ``"leader"``, ``"leader_rate"`` or ``"unobserved"``; the bound it needs is
    ``scale`` times the bound of that signal (√λ̄¹ h_i for ``"leader"``, else 1).
    """

    kind: str
    agent: int
    subsystem: int
    scale: float
    formula: str


@dataclass(frozen=True)
class Contribution:
    """One term of M of (77): ``coefficient`` × (Σ scale × bound of each signal)².

    ``signals`` are (kind, subsystem, scale) of the agent's bounded signals:
    ``"filter"`` B̄^q (75), ``"disturbance"`` β^{qr} (76), ``"weight"`` ‖W^{q*}‖ (74),
    and the perturbations of item 6.
    """

    agent: int
    subsystem: int
    kind: str
    coefficient: float
    signals: tuple[tuple[str, int, float], ...]
    formula: str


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


def _coefficients(agent: AgentSpec) -> list[tuple[str, int, float, str]]:
    """The rigorous coefficients of |z^q|², |ε^q|² in −V̇, before the perturbations of item 6.

    (term, q, coefficient, formula): ``consensus`` c_i of |z_i¹(+ϖ_i)|² (72), then the
    virtual, final and filter coefficients after the filter coupling of item 5 (for
    q = 2..n−1 the virtual coefficient of z^q and the filter coefficient of ε^{q−1} share
    that cross term; the final step (63) has the feed-forward and keeps its coefficient).
    """
    i = agent.index
    c = _lmin(agent.C[0]) - (_g_bound(agent, 1) + 1) / 2  # (72)
    printed = _backstepping(agent, 1.0)
    coef = {(t.term, t.subsystem): t.value for t in printed}
    form = {(t.term, t.subsystem): t.formula for t in printed}
    for q in range(1, len(agent.C)):  # (75) with εᵀB ≤ (ρ_B/2)|ε|² + |B|²/(2ρ_B): ½ + ρ_B/2 in place of 1
        rho = _filter_weight(agent, q)
        if rho != 1.0:
            coef[("filter", q)] += 0.5 - rho / 2
            form[("filter", q)] = f"λ_min((Υ_{i}^{q})^-1) − 1/2 − ρ_B/2 (ρ_B = {rho:g})"
    for q in range(2, len(agent.C)):
        sigma = _lmax(np.linalg.inv(np.atleast_2d(agent.Upsilon[q - 2])))
        v, f, _ = filter_coupling(coef[("virtual", q)], coef[("filter", q - 1)], sigma)
        coef[("virtual", q)], coef[("filter", q - 1)] = v, f
        form[("virtual", q)] += f" − ρ_{i}^{q}/2"
        form[("filter", q - 1)] += f" − λ_max((Υ_{i}^{q-1})^-1)²/(2ρ_{i}^{q})"
    return [("consensus", 1, c, f"λ_min(C_{i}^1) − (λ̄_{i}^1 + 1)/2")] + [
        (t.term, t.subsystem, coef[(t.term, t.subsystem)], form[(t.term, t.subsystem)]) for t in printed]


def _filter_weight(agent: AgentSpec, q: int) -> float:
    """ρ_B of the filter coupling of subsystem q (docs/check.md §4e; 1 when not given: the paper's (75))."""
    return float(agent.analysis.filter_weight.get(q, 1.0))


def young_rho(agent: AgentSpec, q: int) -> float:
    """ρ of item 6 for subsystem q: the coefficient v of |z^q|² (q = 1: c_i of the consensus part) itself.

    ρ = v leaves v − ρ/2 = v/2 of the coefficient and adds (Σ s̄)²/(2v) to M; for v ≤ 0
    there is no rate, whatever ρ.
    """
    for term, sub, value, _ in _coefficients(agent):
        if sub == q and term in ("consensus", "virtual", "final") and (term == "consensus") == (q == 1):
            return value
    raise DesignError(f"no coefficient of |z^{q}|² (the order is {len(agent.C)})", key=f"agents[{agent.index}].C")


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
    """ρ of item 6 for the ``leader`` signal (n = 2, as printed): :func:`young_rho` of q = 2, λ_min(C_i²) − 1/2."""
    return young_rho(agent, 2)


def rigorous_terms(agent: AgentSpec, P: Mapping[int, np.ndarray], lambda_max_delta: float, *,
                   perturbed: Collection[int] = ()) -> list[Term]:
    """The largest rates that follow from V of (68) and the bounds (72)-(76).

    ``consensus`` 2[λ_min(C^1) − (λ̄^1+1)/2]/λ_max(Δ) replaces k; virtual, final and filter
    are twice the printed values (after the filter coupling of item 5); every q in
    ``perturbed`` (a signal of item 6 enters z^q: q = 1 is the consensus part) has its
    coefficient halved by Young's inequality with ρ = v (:func:`young_rho`; a coefficient
    ≤ 0 stays as it is: no rate); observer is λ_min(P^-1/2 S P^-1/2); network is
    2[λ(λ_min(Γ^-1) − λ_max(Γ^-1)/(2π)) − b Σ_ℓ ι λ_max(Γ^-1 kᵀk Γ^-1)]. See the module notes.
    Parameters as :func:`printed_terms`, plus λ_max(Δ) > 0 of (28) and ``perturbed``.
    """
    i, delta = agent.index, _positive(lambda_max_delta, "lambda_max_delta")
    terms = []
    for term, q, v, f in _coefficients(agent):
        young = q in perturbed and term in ("consensus", "virtual", "final") and v > 0
        value = v / 2 if young else v  # item 6: ρ = v
        f = f"{f} − ρ/2, ρ = {'c' if term == 'consensus' else 'v'} (Young, item 6)" if young else f
        if term == "consensus":  # (28), (72)
            terms.append(Term(term, i, 1, 2 * value / delta, f"2[{f}]/λ_max(Δ)"))
        else:
            terms.append(Term(term, i, q, 2 * value, f"2[{f}]"))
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


def m_contributions(agent: AgentSpec, *, rigorous: bool,
                    perturbations: Sequence[Perturbation] = ()) -> list[Contribution]:
    """The terms of M of (77) for one agent (:class:`Contribution`), the one definition of M.

    Printed (``rigorous`` False): ½B̄^q² (75), a^q β^{qr2} (76), (λπ/2)‖W^{q*}‖² (74), as (77)
    prints them. Rigorous: B̄^q²/(2ρ_B) (ρ_B the agent's ``filter_weight``), the network part
    times λ_max((Γ^q)^-1) (item 4), and one term (Σ scale s̄)²/(2ρ_q) per perturbed q (item 6;
    none where ρ_q = v ≤ 0: then no rate).
    """
    i, an = agent.index, agent.analysis
    weights = {q: _filter_weight(agent, q) if rigorous else 1.0 for q in range(1, len(agent.C))}
    out = [Contribution(i, q, "filter", 1 / (2 * weights[q]), (("filter", q, 1.0),),  # (75), §4e
                        f"½(B̄_{i}^{q})²" if weights[q] == 1.0 else f"(B̄_{i}^{q})²/(2ρ_B)")
           for q in range(1, len(agent.C))]
    for q in agent.observer.subsystems if agent.observer else ():
        out.append(Contribution(i, q, "disturbance", _constant(an.a, q, "analysis.a", agent),  # (76)
                                (("disturbance", q, 1.0),), f"a_{i}^{q}(β_{i}^{q})²"))
    for q in agent.network.subsystems if agent.network else ():
        lam, pi, Gi, _ = _network(agent, q)
        c = _lmax(Gi) if rigorous else 1.0
        out.append(Contribution(i, q, "weight", lam * pi / 2 * c, (("weight", q, 1.0),),  # (74), item 4
                                f"(λ_{i}^{q}π_{i}^{q}/2){' λ_max(Γ^-1)' if rigorous else ''}‖W_{i}^{q}*‖²"))
    if rigorous:
        by_q: dict[int, list[Perturbation]] = {}
        for p in perturbations:
            by_q.setdefault(p.subsystem, []).append(p)
        for q, ps in sorted(by_q.items()):
            rho = young_rho(agent, q)
            if rho > 0:  # item 6
                out.append(Contribution(i, q, "perturbation", 1 / (2 * rho),
                                        tuple((p.kind, q, p.scale) for p in ps),
                                        f"({' + '.join(p.formula for p in ps)})²/(2ρ_{i}^{q})"))
    return out


def evaluate_M(contributions: Sequence[Contribution], bound: Callable[[int, str, int], object]):
    """M = Σ coefficient × (Σ scale × bound)² with ``bound(agent, kind, q)`` the bound of each signal.

    ``bound`` returns a number (then M is a float, or None when a bound is None) or a
    CasADi expression (``mascot refute``: the value of the signal's norm at a state).
    """
    M = 0.0
    for c in contributions:
        inner = 0.0
        for kind, q, scale in c.signals:
            b = bound(c.agent, kind, q)
            if b is None:
                return None
            inner = inner + scale * b
        M = M + c.coefficient * inner * inner
    return M


def evaluate_M_squared(contributions: Sequence[Contribution], norm2: Callable[[int, str, int], object]):
    """M from the squares of the signals' norms (``norm2(agent, kind, q)``), smooth where they vanish.

    A term of one signal is exact: coefficient × scale² × norm². A term of K signals uses
    (Σ_k a_k)² ≤ K Σ_k a_k², an upper bound of :func:`evaluate_M` (so a state where
    V̇ + κV exceeds this M exceeds the exact one too). For ``mascot refute``, whose
    gradient-based search needs M differentiable at zero signals.
    """
    M = 0.0
    for c in contributions:
        parts = [scale * scale * norm2(c.agent, kind, q) for kind, q, scale in c.signals]
        total = parts[0]
        for extra in parts[1:]:
            total = total + extra
        M = M + c.coefficient * len(parts) * total
    return M


_BOUND_ATTR = {"filter": "filter_bound", "disturbance": "disturbance_bound", "weight": "weight_bound",
               "unobserved": "unobserved_bound"}


def design_bound(agents: Sequence[AgentSpec]) -> Callable[[int, str, int], float | None]:
    """``bound(agent, kind, q)`` from the agents' ``[analysis.bounds]`` (None where not given)."""
    by = {a.index: a for a in agents}

    def bound(agent: int, kind: str, q: int) -> float | None:
        an = by[agent].analysis
        if kind == "leader":
            return an.leader_bound
        if kind == "leader_rate":
            return an.leader_rate_bound
        value = getattr(an, _BOUND_ATTR[kind]).get(q)
        return None if value is None else float(value)

    return bound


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
                    rigorous: bool = False, perturbations: Mapping[int, Sequence[Perturbation]] | None = None,
                    bound: Callable[[int, str, int], float | None] | None = None) -> Bounds | None:
    r"""M of (77) and the radii (79)-(82).

    .. math::

        M = \sum_i\Big[\sum_{q<n}\tfrac12\bar B_i^{q2} + \sum_{obs\ q} a_i^q(\beta_i^{qr})^2
            + \sum_{net\ q}\tfrac{\lambda_i^q\pi_i^q}2 \|W_i^{q*}\|^2\Big]

    (rigorous=True: network part times λ_max((Γ_i^q)^-1) and the perturbations of item 6,
    :func:`m_contributions`); radii as in :class:`Bounds`.

    Parameters
    ----------
    agents : sequence of AgentSpec
    P : mapping of (int, int) to ndarray
        (agent, observer q) -> P_i^q solving (15).
    kappa : float
    lambda_min_L, lambda_max_L : float
        Extreme eigenvalues of L(L̃) = (L + H) ⊗ I_m (Lemma 4).
    rigorous : bool
        M of the rigorous rate (module notes, items 4 and 6).
    perturbations : mapping of int to sequence of Perturbation, optional
        Agent -> the signals of item 6 bounded into M (rigorous only; :mod:`.proof_gaps`).
    bound : callable(agent, kind, q), optional
        The bound of each signal (default :func:`design_bound`: the design's ``[analysis.bounds]``).

    Returns
    -------
    Bounds or None
        None when kappa <= 0 (no bound follows from (78)) or a bound M needs is not given.
    """
    if not kappa > 0:
        return None
    if not _positive(lambda_min_L, "lambda_min_L") <= _positive(lambda_max_L, "lambda_max_L"):
        raise DesignError("expected λ_min(L(L̃)) <= λ_max(L(L̃))", key="lambda_max_L")
    perturbations = perturbations or {}
    contributions = [c for ag in agents
                     for c in m_contributions(ag, rigorous=rigorous, perturbations=perturbations.get(ag.index, ()))]
    M = evaluate_M(contributions, bound or design_bound(agents))
    if M is None:
        return None
    M = float(M)
    D, D_printed = {}, {}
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
