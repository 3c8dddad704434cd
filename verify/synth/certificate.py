r"""Why no constants exist: a certificate a reviewer can check with numpy.

Three obstructions, tried in order (:func:`certify`):

``fixed_terms``
    k, virtual, final, filter (as printed; the consensus rate and twice the others for the
    rigorous rate) and condition C1 contain none of P, a, b, π: if one is ≤ 0, no constants help.
``limiting_lmi``
    For a block with observer and network on the same q, with e₁ = 1 as printed and
    e₁ = λ_min(Γ⁻¹) for the rigorous rate: a positive network term needs
    b < λ(e₁ − e₂/(2π))/s < λe₁/s, hence c = 1/a + 1/b > s/(λe₁); the observer term
    decreases in c (P² ⪰ 0; for the rigorous rate S − μP ⪰ 0 with μ > 0 needs S ≻ 0).
    So if {P ≻ 0, −(KᵀP + PK) − I/2 − (s/(λe₁))P² ≻ 0} is infeasible, no a, b, π > 0 make
    both terms positive. Its optimal margin t* < 0 (:func:`~.lmi.limiting_margin`) and the
    dual matrix Z (:func:`~.lmi.check_dual`) prove it; equivalently 2λe₁φ*(K) ≤ s.
    A non-Hurwitz K (``not_hurwitz``) is the extreme case: no P ≻ 0 at all.
``caps``
    Constants exist, but only beyond a_max or π_max: within the caps a positive level
    needs 1/a_max + s/(λ(e₁ − e₂/(2π_max))) < 2φ*(K).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mascot.verify.theorem1 import Condition, Term

from mascot.verify.lmi import check_dual, limiting_margin
from .blocks import Block, BlockSolver

__all__ = ["Certificate", "certify", "ARGUMENT"]

ARGUMENT = ("A positive network term needs b < λ(e₁ − e₂/(2π))/s < λe₁/s (e₁ = e₂ = 1 as printed, "
            "λ_min/λ_max(Γ⁻¹) for the rigorous rate), hence c = 1/a + 1/b > s/(λe₁); the observer term "
            "decreases in c. So if {P ≻ 0, −(KᵀP+PK) − I/2 − (s/(λe₁))P² ≻ 0} is infeasible, NO a, b, π > 0 "
            "make both terms positive.")
VERIFY = ("With numpy: n = K.shape[0]; Z = Z / trace(Z[:n,:n]); Z11, Z12, Z22 = Z[:n,:n], Z[:n,n:], Z[n:,n:]; "
          "W = K Z11 + Z11 Kᵀ − √c (Z12 + Z12ᵀ). If eigvalsh(Z) ≥ 0 and eigvalsh(W) ≥ 0 then every P ⪰ 0 with "
          "−(KᵀP+PK) − I/2 − cP² ⪰ tI has t ≤ trace(Z22) − 1/2, because 0 ≤ tr(G Z) + tr(P W) = "
          "trace(Z22) − 1/2 − t for the Schur block G = [[−(KᵀP+PK) − (1/2+t)I, √c P], [√c P, I]] ⪰ 0. "
          "robust_bound adds the small negative eigenvalues times bounds on ‖G‖, ‖P‖ (mascot.verify.lmi.check_dual).")


@dataclass(frozen=True)
class Certificate:
    """``kind`` (see the module notes), the ``argument`` in words and one item per cause."""

    kind: str
    argument: str
    items: tuple[dict[str, Any], ...]

    def to_json(self) -> dict[str, Any]:
        return {"kind": self.kind, "argument": self.argument, "items": list(self.items)}


def _g(x: float) -> str:
    return f"{x:.6g}".replace("-", "\u2212")


def _fixed(terms: list[Term], conditions: list[Condition]) -> Certificate | None:
    items = [{"term": t.term, "agent": t.agent, "subsystem": t.subsystem, "value": t.value, "formula": t.formula}
             for t in terms if not t.value > 0]
    items += [{"condition": c.name, "agent": c.agent, "lhs": c.lhs, "rhs": c.rhs} for c in conditions if not c.holds]
    if not items:
        return None
    return Certificate("fixed_terms", "These terms and conditions contain none of P, a, b, π: no constants can make "
                       "κ > 0; only the gains can (mascot synth --gains).", tuple(items))


def _limiting(blk: Block, agents: list[int], q: int, bs: BlockSolver) -> dict[str, Any] | None:
    e1 = blk.g_min if bs.rigorous else 1.0
    c = blk.s / (blk.lam * e1)
    phi = bs.capacity(blk.K, 0.0).phi  # φ*(K): c_max at level 0 is 2φ* for both rates
    if 2 * blk.lam * e1 * phi > blk.s:
        return None
    m = limiting_margin(blk.K, c, bs.solver)
    bs.solvers.add(m.solver)
    bs.solves += 1
    d = check_dual(blk.K, c, m.Z)
    slow = float(np.linalg.eigvals(blk.K).real.max())
    lam_need = blk.s / (2 * e1 * phi) if phi > 0 else math.inf
    scale = (math.sqrt(blk.s / (2 * blk.lam * phi)) if not bs.rigorous else blk.s / (2 * blk.lam * e1 * phi)) \
        if phi > 0 else math.inf
    rule = "2λφ* > s" if not bs.rigorous else "2λ λ_min(Γ⁻¹) φ* > s"
    words = (f"the observer K_i^{q} (slowest pole {_g(slow)}; its distance to instability, the smallest "
             f"complex perturbation of K in the spectral norm that makes it unstable, r_C = min_ω σ_min(K − jωI) "
             f"= √φ* = {_g(math.sqrt(max(phi, 0)))}"
             + (", below the distance of its slowest pole to the imaginary axis because K is not normal"
                if math.sqrt(max(phi, 0)) < -slow * (1 - 1e-9) else "")
             + f") cannot dominate the network coupling s = {_g(blk.s)}: Theorem 1 needs "
             f"{rule}, i.e. λ > {_g(lam_need)} (λ = {_g(blk.lam)}), or Γ scaled up by more than {_g(scale)}")
    return {"agents": agents, "subsystem": q, "s": blk.s, "lambda": blk.lam, "e1": e1, "c": c, "phi": phi,
            "slowest_pole": slow, "margin": m.t, "P_margin": m.P.tolist(), "solver": m.solver,
            "dual": {"Z": m.Z.tolist(), "trace_Z11": d.trace_Z11, "Z_min_eig": d.Z_min_eig,
                     "W_min_eig": d.W_min_eig, "bound": d.bound, "robust_bound": d.robust_bound},
            "verify": VERIFY, "needs": {"leakage_above": lam_need, "gamma_scale_above": scale},
            "binding": words}


def _caps(blk: Block, agents: list[int], q: int, bs: BlockSolver) -> dict[str, Any]:
    le1, le2, _ = bs.net_terms(blk) if blk.lam is not None else (None, None, None)
    item: dict[str, Any] = {"agents": agents, "subsystem": q, "kind": blk.kind, "a_max": bs.a_max,
                            "pi_max": bs.pi_max, "level": bs.max_level(blk)}
    if blk.K is not None:
        item["phi"] = bs.capacity(blk.K, 0.0).phi
    if blk.kind == "both":
        need = 1 / bs.a_max + blk.s / (le1 - le2 / (2 * bs.pi_max)) if le1 > le2 / (2 * bs.pi_max) else math.inf
        item["binding"] = (f"within the caps a positive level needs 1/a_max + s/(λ(e₁ − e₂/(2π_max))) = {_g(need)} "
                           f"< 2φ* = {_g(2 * item['phi'])}: raise --a-max / --pi-max")
    elif blk.kind == "observer":
        item["binding"] = f"needs a_max > 1/(2φ*) = {_g(1 / (2 * item['phi']))}: raise --a-max"
    else:
        item["binding"] = "needs π_max > λ_max(Γ⁻¹)/(2λ_min(Γ⁻¹)) (rigorous) or 1/2: raise --pi-max"
    return item


def certify(fixed_terms: list[Term], conditions: list[Condition], blocks: dict[tuple, tuple[Block, list, int]],
            bs: BlockSolver) -> Certificate | None:
    """The obstruction for a design without constants; None when the blocks are all positive.

    ``blocks`` maps a block key to (block, agents having it, q).
    """
    fixed = _fixed(fixed_terms, conditions)
    if fixed is not None:
        return fixed
    hurwitz = [{"agents": ag, "subsystem": q, "max_real_eig": blk.abscissa(),
                "binding": f"K_i^{q} is not Hurwitz (max Re λ = {_g(blk.abscissa())}): no P ≻ 0 solves (15)"}
               for blk, ag, q in blocks.values() if blk.K is not None and blk.abscissa() >= 0]
    if hurwitz:
        return Certificate("not_hurwitz", "The Lyapunov equation (15) has a solution P ≻ 0 for Q ≻ 0 only if K is "
                           "Hurwitz.", tuple(hurwitz))
    lim = [it for blk, ag, q in blocks.values() if blk.kind == "both" and (it := _limiting(blk, ag, q, bs))]
    if lim:
        return Certificate("limiting_lmi", ARGUMENT, tuple(lim))
    capped = [_caps(blk, ag, q, bs) for blk, ag, q in blocks.values() if not bs.max_level(blk) > 0]
    if capped:
        return Certificate("caps", "Constants making κ > 0 exist, but not within the caps on a and π (they enlarge "
                           "M of (77), so they are capped).", tuple(capped))
    return None
