r"""Terms of V̇ that the rigorous analysis of Theorem 1 does not bound: where they are present, nothing is certified.

:mod:`.theorem1` derives the rigorous rate from V of (68) and the bounds (72)-(76) for
the laws as printed. Three differences between the laws a design runs and that
derivation leave terms in V̇ that (72)-(77) do not cover. Each is zero when the leader
term ϖ_i = h_i y^d vanishes (y^d ≡ 0, or agent i unpinned):

* **n = 2, variant ``as-printed``** (:mod:`mascot.symbolic.laws` item 6): (63) couples
  G_i^{1T} z_i^1 where (45) and the proof use G_i^{1T}(z_i^1 + ϖ_i), so the cross term of
  (72) leaves ϖ_iᵀG_i^1 z_i^2. *Bounded*: Young's inequality moves it into half the final
  rate and into M (:mod:`.theorem1` item 6); :func:`leader_coupled_agents` names the agents.
* n ≥ 3 without the ᾱ̇ feed-forward in (45), (54): ż^q keeps z^{qT}(Υ^{q−1})^{-1}ε^{q−1}.
  *Bounded* inside the rates (:mod:`.theorem1` item 5).
* **variant ``tracking``**: (36), (37), (45) use ζ = z^1 where the proof's V (68), whose
  first part is ½X^{1T}𝓛(L̃)X^1 with ∂/∂X^1 = z^1 + ϖ, needs z^1 + ϖ: V̇ keeps
  (z_i^1 + ϖ_i)ᵀC_i^1ϖ_i and the network coupling ϖ_iᵀ(Γ^{-1}W̃ ⊙ Φ). *Not bounded yet*:
  :func:`unbounded_terms` lists it, and a design carrying it is not certified.

References
----------
F. Jin, L. Chen, W. Sun, Y. Wang, IEEE Access 11 (2023) 104393-104404, eqs. (16), (36),
(37), (45), (63), (68), (72)-(77).
"""

from __future__ import annotations

import casadi as ca

from mascot.design.expressions import parse_vector
from mascot.design.model import Design

__all__ = ["leader_is_zero", "unbounded_terms", "leader_coupled_agents"]


def leader_is_zero(design: Design) -> bool:
    """Whether y^d(t) ≡ 0 symbolically (every leader expression simplifies to 0)."""
    t = ca.SX.sym("t")
    yd = parse_vector(list(design.leader), scalars={"t": t, **design.system.parameters}, vectors={},
                      key="leader.output")
    return all(ca.SX(yd[j]).is_zero() for j in range(yd.numel()))


def leader_coupled_agents(design: Design) -> dict[int, float]:
    """Agent -> h_i where ϖ_iᵀG_i¹z_i² is present (n = 2, as printed, pinned, y^d ≢ 0): bounded by theorem1 item 6."""
    if design.system.order != 2 or leader_is_zero(design):
        return {}
    return {a.index: float(design.graph.pinning[a.index - 1]) for a in design.agents
            if a.variant == "as-printed" and design.graph.pinning[a.index - 1] > 0}


def unbounded_terms(design: Design) -> list[str]:
    """The terms of V̇ no bound covers, one sentence per kind and agents (empty: none; see the module notes)."""
    if leader_is_zero(design):
        return []
    pinned = [a for a in design.agents if design.graph.pinning[a.index - 1] > 0]
    out = []
    tracking = [a.index for a in pinned if a.variant == "tracking"]
    if tracking:
        net = any(a.network is not None and 1 in a.network.subsystems for a in pinned if a.variant == "tracking")
        out.append(f"(z_i¹ + ϖ_i)ᵀC_i¹ϖ_i{' and ϖ_iᵀ(Γ⁻¹W̃ ⊙ Φ)' if net else ''} for agents {_list(tracking)} "
                   "(variant tracking: the laws use z¹ where V of (68) needs z¹ + ϖ, ϖ_i = h_i y^d ≠ 0) "
                   f"{'are' if net else 'is'} bounded nowhere in (72)-(77)")
    return out


def _list(agents: list[int]) -> str:
    return ", ".join(map(str, agents))
