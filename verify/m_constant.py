r"""M of (77): its terms (:class:`Contribution`), evaluated on the bounds of the signals, and the radii (79)-(82).

:func:`m_contributions` is the one definition of M, printed and rigorous (the network
part times λ_max(Γ⁻¹), ρ_B for the filter part, and the perturbations of
:class:`Perturbation` bounded by Young's inequality: items 4 and 6 of the notes of
:mod:`.theorem1`); :func:`evaluate_M` evaluates it on numbers (the design's
``[analysis.bounds]``, :func:`design_bound`; a region's suprema, :mod:`.region`) or on
CasADi expressions (``mascot refute``), :func:`evaluate_M_squared` on squared norms.
:func:`ultimate_bounds` gives the radii of (79)-(82) for a positive rate.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from mascot.design.resolved import AgentSpec
from mascot.kernel.errors import DesignError
from .agent_constants import check_P, constant, filter_weight, lmax, lmin, network_constants, positive
from .theorem1 import young_rho

__all__ = ["Perturbation", "Contribution", "Bounds", "m_contributions", "design_contributions", "evaluate_M",
           "evaluate_M_squared", "design_bound", "ultimate_bounds"]


@dataclass(frozen=True)
class Perturbation:
    """A signal in the derivative of z_i^q that V̇ keeps and Young's inequality bounds (:mod:`.theorem1`, item 6).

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
        Whether M uses the corrected network part of item 4 of the notes of :mod:`.theorem1`.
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


def m_contributions(agent: AgentSpec, *, rigorous: bool,
                    perturbations: Sequence[Perturbation] = ()) -> list[Contribution]:
    """The terms of M of (77) for one agent (:class:`Contribution`), the one definition of M.

    Printed (``rigorous`` False): ½B̄^q² (75), a^q β^{qr2} (76), (λπ/2)‖W^{q*}‖² (74), as (77)
    prints them. Rigorous: B̄^q²/(2ρ_B) (ρ_B the agent's ``filter_weight``), the network part
    times λ_max((Γ^q)^-1) (item 4), and one term (Σ scale s̄)²/(2ρ_q) per perturbed q (item 6;
    none where ρ_q = v ≤ 0: then no rate).
    """
    i, an = agent.index, agent.analysis
    weights = {q: filter_weight(agent, q) if rigorous else 1.0 for q in range(1, len(agent.C))}
    out = [Contribution(i, q, "filter", 1 / (2 * weights[q]), (("filter", q, 1.0),),  # (75), §4e
                        f"½(B̄_{i}^{q})²" if weights[q] == 1.0 else f"(B̄_{i}^{q})²/(2ρ_B)")
           for q in range(1, len(agent.C))]
    for q in agent.observer.subsystems if agent.observer else ():
        out.append(Contribution(i, q, "disturbance", constant(an.a, q, "analysis.a", agent),  # (76)
                                (("disturbance", q, 1.0),), f"a_{i}^{q}(β_{i}^{q})²"))
    for q in agent.network.subsystems if agent.network else ():
        lam, pi, Gi, _ = network_constants(agent, q)
        c = lmax(Gi) if rigorous else 1.0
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


def design_contributions(agents: Sequence[AgentSpec], *, rigorous: bool,
                         perturbations: Mapping[int, Sequence[Perturbation]] | None = None,
                         digraph=None) -> list[Contribution]:
    """Every agent's :func:`m_contributions`; for a digraph's weighted V (``digraph``, a
    :class:`~.digraph.DigraphRate`) agent i's terms times w_i, its q = 1 signals replaced by
    the digraph's own (docs/check.md §4f)."""
    perturbations = perturbations or {}
    if digraph is None:
        return [c for ag in agents
                for c in m_contributions(ag, rigorous=rigorous, perturbations=perturbations.get(ag.index, ()))]
    out = []
    for ag, w in zip(agents, digraph.weights.agent):
        own = [x for x in perturbations.get(ag.index, ()) if x.subsystem != 1]
        out += [replace(c, coefficient=c.coefficient * float(w))
                for c in m_contributions(ag, rigorous=rigorous, perturbations=own)]
    return out + list(digraph.q1_contributions)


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


def ultimate_bounds(agents: Sequence[AgentSpec], P: Mapping[tuple[int, int], np.ndarray],
                    kappa: float, lambda_min_L: float, lambda_max_L: float, *,
                    rigorous: bool = False, perturbations: Mapping[int, Sequence[Perturbation]] | None = None,
                    bound: Callable[[int, str, int], float | None] | None = None, digraph=None) -> Bounds | None:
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
        M of the rigorous rate (:mod:`.theorem1`, items 4 and 6).
    perturbations : mapping of int to sequence of Perturbation, optional
        Agent -> the signals of item 6 bounded into M (rigorous only; :mod:`.proof_gaps`).
    bound : callable(agent, kind, q), optional
        The bound of each signal (default :func:`design_bound`: the design's ``[analysis.bounds]``).
    digraph : DigraphRate, optional
        The weighted V of a digraph (:mod:`.digraph`): M by :func:`design_contributions`, the
        radii with the weights (``lambda_min_L`` is then λ_min(L̃ᵀPL̃), the E part of V).

    Returns
    -------
    Bounds or None
        None when kappa <= 0 (no bound follows from (78)) or a bound M needs is not given.
    """
    if not kappa > 0:
        return None
    if not positive(lambda_min_L, "lambda_min_L") <= positive(lambda_max_L, "lambda_max_L"):
        raise DesignError("expected λ_min(L(L̃)) <= λ_max(L(L̃))", key="lambda_max_L")
    contributions = design_contributions(agents, rigorous=rigorous, perturbations=perturbations, digraph=digraph)
    M = evaluate_M(contributions, bound or design_bound(agents))
    if M is None:
        return None
    M = float(M)
    D, D_printed = {}, {}
    wts = [1.0] * len(agents) if digraph is None else [float(x) for x in digraph.weights.agent]
    for ag, wt in zip(agents, wts):
        for q in ag.observer.subsystems if ag.observer else ():
            Pq = check_P(ag, q, P.get((ag.index, q)))
            D[(ag.index, q)] = math.sqrt(M / (wt * lmin(Pq) * kappa))  # (82), corrected
            D_printed[(ag.index, q)] = math.sqrt(M / (wt * lmax(Pq) * kappa))  # (82) as printed
    r = math.sqrt(2 * M / (kappa * min(wts)))  # (80), (81)
    return Bounds(M=M, kappa=float(kappa),
                  X_radius=math.sqrt(2 * M / (lambda_min_L * kappa)),  # (79), corrected
                  X_radius_printed=math.sqrt(2 * M / (lambda_max_L * kappa)),  # (79) as printed
                  z_radius=r, W_radius=r, D_radius=D, D_radius_printed=D_printed, rigorous=rigorous)
