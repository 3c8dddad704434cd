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
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from mascot.design.resolved import AgentSpec
from mascot.kernel.errors import DesignError
from .agent_constants import filter_weight, g_bound, lmax, lmin, network_constants, observer_S, positive

__all__ = ["Term", "Condition", "c1_condition", "printed_terms", "rigorous_terms", "young_rho", "kappa",
           "filter_coupling", "leader_coupling_rho"]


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


def _backstepping(agent: AgentSpec, factor: float) -> list[Term]:
    """virtual, final and filter entries of (77), multiplied by ``factor``."""
    i, n = agent.index, len(agent.C)
    if len(agent.Upsilon) != n - 1:
        raise DesignError(f"expected {n - 1} filter constants, found {len(agent.Upsilon)}",
                          key=f"agents[{i}].Upsilon")
    w = (lambda f: f) if factor == 1 else (lambda f: f"2[{f}]")
    out = [Term("virtual", i, q, factor * (lmin(agent.C[q - 1]) - (g_bound(agent, q) + 1) / 2),
                w(f"λ_min(C_{i}^{q}) − (λ̄_{i}^{q} + 1)/2")) for q in range(2, n)]  # (73)
    if n >= 2:
        out.append(Term("final", i, n, factor * (lmin(agent.C[n - 1]) - 0.5),
                        w(f"λ_min(C_{i}^{n}) − 1/2")))  # (73)
    out += [Term("filter", i, q, factor * (lmin(np.linalg.inv(np.atleast_2d(agent.Upsilon[q - 1]))) - 1),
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
    c = lmin(agent.C[0]) - (g_bound(agent, 1) + 1) / 2  # (72)
    printed = _backstepping(agent, 1.0)
    coef = {(t.term, t.subsystem): t.value for t in printed}
    form = {(t.term, t.subsystem): t.formula for t in printed}
    for q in range(1, len(agent.C)):  # (75) with εᵀB ≤ (ρ_B/2)|ε|² + |B|²/(2ρ_B): ½ + ρ_B/2 in place of 1
        rho = filter_weight(agent, q)
        if rho != 1.0:
            coef[("filter", q)] += 0.5 - rho / 2
            form[("filter", q)] = f"λ_min((Υ_{i}^{q})^-1) − 1/2 − ρ_B/2 (ρ_B = {rho:g})"
    for q in range(2, len(agent.C)):
        sigma = lmax(np.linalg.inv(np.atleast_2d(agent.Upsilon[q - 2])))
        v, f, _ = filter_coupling(coef[("virtual", q)], coef[("filter", q - 1)], sigma)
        coef[("virtual", q)], coef[("filter", q - 1)] = v, f
        form[("virtual", q)] += f" − ρ_{i}^{q}/2"
        form[("filter", q - 1)] += f" − λ_max((Υ_{i}^{q-1})^-1)²/(2ρ_{i}^{q})"
    return [("consensus", 1, c, f"λ_min(C_{i}^1) − (λ̄_{i}^1 + 1)/2")] + [
        (t.term, t.subsystem, coef[(t.term, t.subsystem)], form[(t.term, t.subsystem)]) for t in printed]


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
    lhs = lmin(agent.C[0])
    rhs = agent.k / 2 * positive(lambda_max_delta, "lambda_max_delta") + (g_bound(agent, 1) + 1) / 2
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
        S, _, f = observer_S(agent, q, P.get(q))
        terms.append(Term("observer", i, q, lmin(S), f"λ_min({f})"))  # (77)
    for q in agent.network.subsystems if agent.network else ():
        lam, pi, _, coupling = network_constants(agent, q)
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
    i, delta = agent.index, positive(lambda_max_delta, "lambda_max_delta")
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
        S, Pq, f = observer_S(agent, q, P.get(q))
        mu = float(scipy.linalg.eigh((S + S.T) / 2, Pq, eigvals_only=True)[0])  # S − μP ⪰ 0
        terms.append(Term("observer", i, q, mu, f"λ_min(P^-1/2 S P^-1/2), S = {f}"))
    for q in agent.network.subsystems if agent.network else ():
        lam, pi, Gi, coupling = network_constants(agent, q)
        leak = lam * (lmin(Gi) - lmax(Gi) / (2 * pi))  # (37), (46), (55), (64)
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
