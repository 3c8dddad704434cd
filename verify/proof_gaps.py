r"""Where the laws a design runs leave terms in V̇ that (72)-(77) do not print, and how each is covered.

:mod:`.theorem1` derives the rigorous rate from V of (68) and the bounds (72)-(76). The
laws a design runs differ from that derivation in places; each difference leaves a term
in V̇, and each is either bounded (a :class:`~.m_constant.Perturbation`, Young's inequality
into half a coefficient and into M, :mod:`.theorem1` item 6) or left unbounded (then
nothing is certified):

* **n = 2, variant ``as-printed``** (:mod:`mascot.symbolic.laws` item 6): (63) couples
  G_i^{1T} z_i^1 where (45) and the proof use G_i^{1T}(z_i^1 + ϖ_i), so the cross term of
  (72) leaves ϖ_iᵀG_i^1 z_i^2 for every pinned agent while y^d ≢ 0: the ``leader``
  perturbation of z_i², |G_i¹ᵀϖ_i| ≤ √λ̄_i¹ h_i |y^d|.
* **variant ``tracking``** (every agent): V's first part is ½Eᵀ𝓛(L̃)E of the tracking
  error E = X¹ − 1⊗y^d (:mod:`.theorem1` item 7); its derivative keeps −z_i¹ᵀẏ^d while
  ẏ^d ≢ 0: the ``leader_rate`` perturbation of z_i¹.
* **a subsystem q without an observer** (none declared, or switched off) whose
  compounded disturbance D_i^q = Δf_i^q + d_i^q (− Γ⁻¹W*⊙Φ with a network) is not
  identically 0: z^qᵀD^q stays in V̇ (no D̂ cancels it): the ``unobserved`` perturbation.
* n ≥ 3 without the ᾱ̇ feed-forward in (45), (54): ż^q keeps z^{qT}(Υ^{q−1})^{-1}ε^{q−1},
  bounded inside the rates (:mod:`.theorem1` item 5).
* **agents running different variants**: V has no single first part for all of them
  (½X¹ᵀ𝓛X¹ has gradient z¹ + ϖ, ½Eᵀ𝓛E gradient z¹). *Not bounded*:
  :func:`unbounded_terms` lists it, and such a design is not certified.

References
----------
F. Jin, L. Chen, W. Sun, Y. Wang, IEEE Access 11 (2023) 104393-104404, eqs. (6)-(8),
(16), (36), (37), (45), (63), (68), (72)-(77).
"""

from __future__ import annotations

import math

import casadi as ca

from mascot.design.expressions import parse_vector
from mascot.design.resolved import AgentSpec, Design
from mascot.design.agent_models import expression_names

from .m_constant import Perturbation

__all__ = ["leader_is_zero", "leader_rate_is_zero", "unbounded_terms", "leader_coupled_agents",
           "unobserved_subsystems", "perturbations", "variant_of"]


def _leader(design: Design) -> tuple[ca.SX, ca.SX]:
    t = ca.SX.sym("t")
    return t, parse_vector(list(design.leader), scalars={"t": t, **design.system.parameters}, vectors={},
                           key="leader.output")


def leader_is_zero(design: Design) -> bool:
    """Whether y^d(t) ≡ 0 symbolically (every leader expression simplifies to 0)."""
    _, yd = _leader(design)
    return all(ca.SX(yd[j]).is_zero() for j in range(yd.numel()))


def leader_rate_is_zero(design: Design) -> bool:
    """Whether ẏ^d(t) ≡ 0 symbolically (a constant leader)."""
    t, yd = _leader(design)
    dyd = ca.jacobian(yd, t)
    return all(ca.SX(dyd[j]).is_zero() for j in range(dyd.numel()))


def variant_of(design: Design) -> str | None:
    """The variant every agent runs, or None when they differ."""
    variants = {a.variant for a in design.agents}
    return variants.pop() if len(variants) == 1 else None


def leader_coupled_agents(design: Design) -> dict[int, float]:
    """Agent -> h_i where ϖ_iᵀG_i¹z_i² is present (n = 2, as printed, pinned, y^d ≢ 0): the ``leader`` perturbation."""
    if design.system.order != 2 or leader_is_zero(design):
        return {}
    return {a.index: float(design.graph.pinning[a.index - 1]) for a in design.agents
            if a.variant == "as-printed" and design.graph.pinning[a.index - 1] > 0}


_ZERO_CACHE: dict[tuple, bool] = {}


def _nonzero(design: Design, agent: AgentSpec, q: int) -> bool:
    """Whether Δf_i^q + d_i^q is not identically 0 (parsed with symbols for x̄^q and t)."""
    texts = tuple(tuple(table[q]) for table in (agent.uncertainty, agent.disturbance) if q in table)
    if not texts:
        return False
    key = (texts, q, design.system.dim, tuple(sorted(agent.parameters.items())))
    if key not in _ZERO_CACHE:
        m = design.system.dim
        x = tuple(ca.SX.sym(f"x{j}", m) for j in range(1, q + 1))
        t = ca.SX.sym("t")
        total = ca.SX.zeros(m, 1)
        for what, table in (("uncertainty", agent.uncertainty), ("disturbance", agent.disturbance)):
            if q in table:
                total += parse_vector(list(table[q]), scalars={**agent.parameters, "t": t},
                                      vectors=expression_names(x, q), key=f"agents[{agent.index}].{what}.{q}",
                                      length=m)
        _ZERO_CACHE[key] = not all(ca.SX(total[j]).is_zero() for j in range(m))
    return _ZERO_CACHE[key]


def unobserved_subsystems(design: Design, agent: AgentSpec) -> list[int]:
    """The q without an observer (in ``agent``) whose compounded disturbance D_i^q is not identically 0."""
    observed = set(agent.observer.subsystems) if agent.observer else set()
    return [q for q in range(1, design.system.order + 1) if q not in observed and _nonzero(design, agent, q)]


def perturbations(design: Design) -> dict[int, tuple[Perturbation, ...]]:
    """Agent -> the perturbations of :mod:`.theorem1` item 6 its V̇ keeps (module notes); agents without any omitted.

    The variant is each agent's own; with mixed variants the first part of V is
    undefined (:func:`unbounded_terms`) and the tracking signals are not listed.
    """
    out: dict[int, tuple[Perturbation, ...]] = {}
    pins = leader_coupled_agents(design)
    tracking = variant_of(design) == "tracking" and not leader_rate_is_zero(design)
    for a in design.agents:
        i, ps = a.index, []
        if tracking:
            ps.append(Perturbation("leader_rate", i, 1, 1.0, "Ȳ₁"))
        if i in pins:
            scale = math.sqrt(float(a.g_bounds[0])) * pins[i] if math.isfinite(a.g_bounds[0]) else math.nan
            ps.append(Perturbation("leader", i, 2, scale, f"√λ̄_{i}¹ h_{i} Ȳ"))
        for q in unobserved_subsystems(design, a):
            ps.append(Perturbation("unobserved", i, q, 1.0, f"D̄_{i}^{q}"))
        if ps:
            out[i] = tuple(ps)
    return out


def unbounded_terms(design: Design) -> list[str]:
    """The terms of V̇ no bound covers, one sentence per kind and agents (empty: none; see the module notes)."""
    if variant_of(design) is not None or leader_is_zero(design):
        return []
    by: dict[str, list[int]] = {}
    for a in design.agents:
        by.setdefault(a.variant, []).append(a.index)
    return [f"agents {_list(by['as-printed'])} run the laws as printed and agents {_list(by['tracking'])} the "
            "tracking variant: V of (68) has no first part whose gradient is both z¹ + ϖ and z¹, so V̇ keeps "
            "(z_i¹ + ϖ_i)ᵀC_i¹ϖ_i or z_i¹ᵀẏ^d terms that (72)-(77) bound nowhere"]


def _list(agents: list[int]) -> str:
    if len(agents) > 2 and agents == list(range(agents[0], agents[-1] + 1)):
        return f"{agents[0]}–{agents[-1]}"
    return ", ".join(map(str, agents))
