r"""Terms of V̇ that the rigorous analysis of Theorem 1 does not bound: where they are present, nothing is certified.

:mod:`.theorem1` derives the rigorous rate from V of (68) and the bounds (72)-(76) for
the laws as printed. Three differences between the laws a design runs and that
derivation leave terms in V̇ that no bound in (72)-(77) covers. Each is zero when the
leader term ϖ_i = h_i y^d vanishes (y^d ≡ 0, or agent i unpinned), and is listed per
agent otherwise:

* **n = 2, variant ``as-printed``** (:mod:`mascot.symbolic.laws` item 6): (63) couples
  G_i^{1T} z_i^1 where (45) and the proof use G_i^{1T}(z_i^1 + ϖ_i), so the cross term of
  (72) leaves ϖ_iᵀG_i^1 z_i^2.
* **variant ``tracking``**: (36), (37), (45) use ζ = z^1 where the proof's V (68), whose
  first part is ½X^{1T}𝓛(L̃)X^1 with ∂/∂X^1 = z^1 + ϖ, needs z^1 + ϖ: V̇ keeps
  (z_i^1 + ϖ_i)ᵀC_i^1ϖ_i and the network coupling ϖ_iᵀ(Γ^{-1}W̃ ⊙ Φ).
* n ≥ 3 without the ᾱ̇ feed-forward in (45), (54): ż^q keeps z^{qT}(Υ^{q−1})^{-1}ε^{q−1};
  this one *is* bounded, by Young's inequality inside the rate (:mod:`.theorem1`, module
  notes item 5), so it is not listed here.

Each listed term is bounded by Young's inequality once sup_t |y^d(t)| is known (it
then moves into M); until mascot does so, a design carrying one is not certified.

References
----------
F. Jin, L. Chen, W. Sun, Y. Wang, IEEE Access 11 (2023) 104393-104404, eqs. (16), (36),
(37), (45), (63), (68), (72)-(77).
"""

from __future__ import annotations

import casadi as ca

from mascot.design.expressions import parse_vector
from mascot.design.model import Design

__all__ = ["leader_is_zero", "unbounded_terms"]


def leader_is_zero(design: Design) -> bool:
    """Whether y^d(t) ≡ 0 symbolically (every leader expression simplifies to 0)."""
    t = ca.SX.sym("t")
    yd = parse_vector(list(design.leader), scalars={"t": t, **design.system.parameters}, vectors={},
                      key="leader.output")
    return all(ca.SX(yd[j]).is_zero() for j in range(yd.numel()))


def unbounded_terms(design: Design) -> list[str]:
    """The terms of V̇ no bound covers, one sentence per kind and agents (empty: none; see the module notes)."""
    if leader_is_zero(design):
        return []
    pinned = [a for a in design.agents if design.graph.pinning[a.index - 1] > 0]
    n = design.system.order
    out = []
    printed_n2 = [a.index for a in pinned if a.variant == "as-printed" and n == 2]
    tracking = [a.index for a in pinned if a.variant == "tracking"]
    if printed_n2:
        out.append(f"ϖ_iᵀG_i¹z_i² for agents {_list(printed_n2)} (n = 2, variant as-printed: (63) couples G¹ᵀz¹ "
                   "where (45) and the proof use G¹ᵀ(z¹ + ϖ), ϖ_i = h_i y^d ≠ 0) is bounded nowhere in (72)-(77)")
    if tracking:
        net = any(a.network is not None and 1 in a.network.subsystems for a in pinned if a.variant == "tracking")
        out.append(f"(z_i¹ + ϖ_i)ᵀC_i¹ϖ_i{' and ϖ_iᵀ(Γ⁻¹W̃ ⊙ Φ)' if net else ''} for agents {_list(tracking)} "
                   "(variant tracking: the laws use z¹ where V of (68) needs z¹ + ϖ, ϖ_i = h_i y^d ≠ 0) "
                   f"{'are' if net else 'is'} bounded nowhere in (72)-(77)")
    return out


def _list(agents: list[int]) -> str:
    return ", ".join(map(str, agents))
