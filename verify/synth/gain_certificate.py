r"""Why no gains within the caps reach a target: the certificate of ``synth --gains``.

A block (:mod:`.blocks`) reaches level ℓ with gains λ ≤ λ_max, Γ scaled by σ ∈ [1, σ_max]
and observer poles p_j ∈ [p_min, p_max] only if its observer can absorb the coupling:

* every term improves with a = a_max and π = π_max (monotone, :mod:`.blocks`), and with
  λ = λ_max; the network term then allows at most b ≤ b_max(σ), so the observer must carry
  c ≥ c_need = 1/a_max + 1/b_max (observer block alone: c_need = 1/a_max);
* as printed, b_max(σ) = σ²(λe − ℓ)/s₀ with e = 1 − 1/(2π_max) (largest at σ_max); for
  the rigorous rate, with e₁, e₂ the extreme eigenvalues of Γ⁻¹ at σ = 1,
  b_max(σ) = σ(A − ℓσ/2)/s₀, A = λ(e₁ − e₂/(2π_max)), largest at σ = A/ℓ clipped to
  [1, σ_max] (network terms of (37), (46), (55), (64) with Γ⁻¹ ∝ 1/σ, s ∝ 1/σ²);
* the observer term needs φ*(K)/c − 1/2 ≥ ℓ as printed (77) and φ*(K + (ℓ/2)I)/c ≥ 1/2
  for the rigorous rate (:mod:`mascot.verify.lmi`).

Two arguments, tried in order:

``all placements`` (exact over every pole placement within the caps)
    For an eigenvector Kv = −pv (‖v‖ = 1) and any R ⪰ 0,
    vᵀ(−(KᵀR + RK) − R²)v = 2p vᵀRv − ‖Rv‖² ≤ 2p‖Rv‖ − ‖Rv‖² ≤ p², so
    φ*(K) ≤ (min_j p_j)² ≤ p_max², and φ*(K + μI) ≤ max(p_max − μ, 0)². If c_need
    exceeds what that bound allows, no poles within the caps help.
``best placement`` (exact for one placement, the best of those searched)
    Otherwise the poles were searched on a grid (the problem is not convex in them); the
    limiting LMI of :func:`mascot.verify.lmi.limiting_margin` at c = c_need for the best
    placement has a dual Z (:func:`~mascot.verify.lmi.check_dual`) bounding its margin
    below the level needed: a proof for that placement, and a search result for the rest.

A network-only block needs λ_max(e₁ − e₂/(2π_max)) ≥ νℓ (ν = 1 as printed, 1/2 rigorous;
σ = 1 is best for the rigorous rate): plain arithmetic.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mascot.verify.lmi import check_dual, limiting_margin
from .certificate import Certificate
from .poles import coefficients, observer_block

__all__ = ["gain_caps_certificate", "ARGUMENT"]

ARGUMENT = ("With a = a_max, π = π_max, λ = λ_max and the best Γ scale σ (every term is monotone in them), the "
            "network term leaves b ≤ b_max, so the observer must carry c ≥ c_need = 1/a_max + 1/b_max. For any "
            "eigenvalue −p of K and R ⪰ 0: vᵀ(−(KᵀR+RK) − R²)v ≤ 2p‖Rv‖ − ‖Rv‖² ≤ p², so φ*(K) ≤ p_max² for every "
            "placement within the caps; otherwise the limiting LMI at c_need for the best searched placement has "
            "a dual Z that bounds its margin below what the level needs.")


def _g(x: float) -> str:
    return f"{x:.6g}".replace("-", "\u2212")


def _b_max(search, level: float) -> tuple[float, float]:
    """(β, σ): at λ = λ_max, π = π_max and the best σ the network term allows b ≤ β/s (β ≤ 0: it fails)."""
    blk, bs, caps = search.blk, search.bs, search.caps
    lam = caps.leakage_max
    if bs.rigorous:
        A = lam * (blk.g_min - blk.g_max / (2 * bs.pi_max))
        sig = min(max(A / level, 1.0), search.sigma_cap)
        return sig * (A - level * sig / 2), sig
    return search.sigma_cap ** 2 * (lam * (1 - 1 / (2 * bs.pi_max)) - level), search.sigma_cap


def _placements(search) -> list:
    return [None] + (search.grid() if search.blk.K is not None else [])


def _network_item(search, level: float) -> dict[str, Any]:
    blk, bs, lam = search.blk, search.bs, search.caps.leakage_max
    if bs.rigorous:
        top = 2 * lam * (blk.g_min - blk.g_max / (2 * bs.pi_max))
        words = (f"the rigorous network term 2λ(λ_min(Γ⁻¹) − λ_max(Γ⁻¹)/(2π)) at λ = leakage_max = {_g(lam)}, "
                 f"π = π_max = {_g(bs.pi_max)}, Γ unscaled (scaling Γ up only lowers it) is {_g(top)} < {_g(level)}")
    else:
        top = lam * (1 - 1 / (2 * bs.pi_max))
        words = (f"the network term λ(1 − 1/(2π)) of (74) at λ = leakage_max = {_g(lam)}, π = π_max = "
                 f"{_g(bs.pi_max)} is {_g(top)} < {_g(level)}")
    return {"kind": blk.kind, "level_needed": level, "level_at_caps": top, "argument": "arithmetic",
            "binding": words + ": raise --pi-max or GainCaps.leakage_max"}


def _observer_item(search, level: float, best_level: float, best_poles) -> dict[str, Any]:
    blk, bs, caps = search.blk, search.bs, search.caps
    mu = level / 2 if bs.rigorous else 0.0

    def phi_needed(c: float) -> float:  # φ* ≥ this is necessary for the observer term at c
        return c / 2 if bs.rigorous else c * (0.5 + level)

    beta, sig = (None, None)
    if blk.kind == "both":
        beta, sig = _b_max(search, level)
        if not beta > 0:
            return _network_item(search, level)
    # the fastest slowest pole among the candidates: the design's own K and every placement within the caps
    p_top = max(caps.pole_max, -blk.abscissa())
    phi_all = max(p_top - mu, 0.0) ** 2
    s_low = min(blk.s, search.coupling(np.full(len(search.c0), caps.pole_min))) if blk.kind == "both" else 0.0
    c_all = 1 / bs.a_max + (s_low / beta if blk.kind == "both" else 0.0)  # s grows with every pole
    item: dict[str, Any] = {"kind": blk.kind, "level_needed": level, "level_at_caps": best_level,
                            "a_max": bs.a_max, "pi_max": bs.pi_max, "leakage_max": caps.leakage_max,
                            "sigma": sig, "pole_min": caps.pole_min, "pole_max": caps.pole_max}
    shifted = " + ℓ/2 I" if mu else ""
    if phi_all < phi_needed(c_all):
        item.update(argument="all placements", proven=True, c_need=c_all, phi_needed=phi_needed(c_all),
                    phi_bound=phi_all,
                    binding=f"φ*(K{shifted}) ≤ (slowest pole{' − ℓ/2' if mu else ''})² ≤ {_g(phi_all)} for the "
                            f"design's poles and every placement within [{_g(caps.pole_min)}, {_g(caps.pole_max)}], "
                            f"but c_need ≥ {_g(c_all)} needs φ* ≥ {_g(phi_needed(c_all))}: raise --a-max"
                            + (", --pi-max, GainCaps.leakage_max, .gamma_max" if blk.kind == "both" else "")
                            + " or GainCaps.pole_max")
        return item
    poles = best_poles
    K = blk.K if poles is None else observer_block(coefficients(poles))
    b_max = beta / search.coupling(poles) if blk.kind == "both" else None
    c_need = 1 / bs.a_max + (1 / b_max if b_max else 0.0)
    where = "the design's poles" if poles is None else "poles " + ", ".join(_g(p) for p in poles)
    item.update(argument="best placement", poles=None if poles is None else [float(p) for p in poles],
                placements_searched=len(_placements(search)), c_need=c_need, b_max=b_max)
    Ks = K + mu * np.eye(K.shape[0])
    if float(np.linalg.eigvals(Ks).real.max()) >= 0:
        item.update(proven=True, binding=f"K{shifted} is not Hurwitz for {where}: no P ≻ 0 exists")
        return item
    m = limiting_margin(Ks, c_need, bs.solver)
    d = check_dual(Ks, c_need, m.Z)
    threshold = 0.0 if bs.rigorous else level
    proven = bool(d.robust_bound < threshold)
    item.update(margin=m.t, margin_needed=threshold, proven=proven,
                dual={"Z": m.Z.tolist(), "trace_Z11": d.trace_Z11, "Z_min_eig": d.Z_min_eig,
                      "W_min_eig": d.W_min_eig, "bound": d.bound, "robust_bound": d.robust_bound},
                binding=f"for the best of {len(_placements(search))} searched placements ({where}) the limiting "
                        f"LMI{' of K + ℓ/2 I' if mu else ''} at c_need = {_g(c_need)} has margin {_g(m.t)} < "
                        f"{_g(threshold)} needed; dual bound {_g(d.robust_bound)}"
                        f"{'' if proven else ' (not conclusive)'}; other placements were searched, not proven: "
                        "raise --a-max, --pi-max or the gain caps (GainCaps: leakage_max, gamma_max, pole_max)")
    return item


def _closest_placement(search, level: float):
    """The placement nearest to feasibility at ``level``: the largest φ*(K + μI)/φ_needed(c_need).

    The capacities are those the search computed at this level (cached by the block solver),
    so this costs no new SDP for a placement the search has tried.
    """
    bs, blk = search.bs, search.blk
    mu = level / 2 if bs.rigorous else 0.0
    beta = _b_max(search, level)[0] if blk.kind == "both" else None
    best, best_p = -math.inf, None
    for p in _placements(search):
        K = blk.K if p is None else observer_block(coefficients(p))
        if float(np.linalg.eigvals(K).real.max()) + mu >= 0:
            ratio = -1.0  # K + μI not Hurwitz: no P ≻ 0 at all
        else:
            c = 1 / bs.a_max + (search.coupling(p) / beta if beta and beta > 0 else 0.0)
            need = c / 2 if bs.rigorous else c * (0.5 + level)
            ratio = bs.capacity(K, level).phi / need
        if ratio > best:
            best, best_p = ratio, p
    return best_p


def gain_caps_certificate(search, level: float, agents: list[int], q: int) -> Certificate:
    """The certificate that one block misses ``level`` within the gain caps (see the module notes).

    ``search`` is the block's :class:`~mascot.verify.synth.gains._BlockSearch`.
    """
    best_poles = _closest_placement(search, level) if search.blk.K is not None else None
    best_level = search.level_at_caps(best_poles) if search.blk.K is not None else -math.inf
    item = _network_item(search, level) if search.blk.kind == "network" else \
        _observer_item(search, level, best_level, best_poles)
    item.update(agents=agents, subsystem=q)
    return Certificate("gain_caps", ARGUMENT, (item,))


def fixed_caps_certificate(why: str) -> Certificate:
    """A fixed term (k, C, Υ: closed forms) that misses the target within its cap."""
    return Certificate("gain_caps", "Terms with a closed form in one gain (C, Υ): the cap itself decides.",
                       ({"binding": why, "argument": "arithmetic"},))
