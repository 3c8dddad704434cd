r"""Synthesis for a region: the filter weight ρ_B (and, with gains, the filter time constants Υ) that make a
sublevel set of V invariant around the initial states.

The suprema s̄(p) of the signals over Ω_p = {V ≤ p} (:mod:`mascot.verify.region`) do not
depend on ρ_B, the weight of the filter coupling ε^qᵀB^q ≤ (ρ_B/2)|ε^q|² + |B^q|²/(2ρ_B)
(docs/check.md §4e). With B2(p) = Σ B̄²(p) over every agent and filter, M_o(p) the rest
of M (77), f = min over the filters of λ_min(Υ⁻¹) − ½ (after the coupling of theorem1
item 5) and κ_o the rigorous rate without the filter entries, the level p is invariant
for a weight ρ when

.. math:: \frac{B_2(p)}{2\rho} + M_o(p) \le \kappa(\rho)\,p, \qquad \kappa(\rho) = \min(\kappa_o, 2f - \rho).

For fixed p the left side falls and κ(ρ) stays κ_o up to ρ = 2f − κ_o, beyond which the
slack (2f − ρ)p − M_o − B2/(2ρ) is concave with its maximum at ρ = √(B2/(2p)): the best ρ
is one of these two, and :func:`best_filter_weight` takes the better. The search runs on
the levels above V₀ (the first that works gives p₀), writes ρ_B into the design and
leaves the verdict to :func:`mascot.verify.region.region_certificate` on the result (an
independent re-check: the certificate, not this search, decides).

With ``gains``, when no weight works, Υ is divided by 10 (at most :data:`UPSILON_STEPS`
times, never below 10 integration steps, where RK4 would stop being accurate) and the
search repeated: a faster filter raises f, so larger weights become admissible.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from mascot.design.resolved import Design
from mascot.verify.m_constant import evaluate_M

__all__ = ["RegionSynthesis", "best_filter_weight", "synth_region", "with_filter_weight", "UPSILON_STEPS"]

#: Divisions of Υ by 10 that ``gains`` may try.
UPSILON_STEPS = 4


@dataclass(frozen=True, eq=False)
class RegionSynthesis:
    """What :func:`synth_region` found: the edited design and its certificate, or why not."""

    design: Design
    certificate: object
    filter_weight: float | None
    upsilon_scale: float
    reason: str = ""

    @property
    def certified(self) -> bool:
        return bool(self.certificate is not None and self.certificate.certified)


def best_filter_weight(B2: float, M_other: float, kappa_other: float, f: float, p: float) -> tuple[float, float]:
    """(ρ, slack) with the largest slack κ(ρ)p − M_other − B2/(2ρ) (module notes); slack < 0: no ρ works at p.

    >>> rho, slack = best_filter_weight(B2=48.0, M_other=0.525, kappa_other=1.0, f=99.5, p=1.0)
    >>> round(rho, 6), round(slack, 6)  # ρ = 2f − κ_o = 198 keeps κ = 1: 1 − 0.525 − 48/396
    (198.0, 0.353788)
    """
    candidates = [2 * f - kappa_other, math.sqrt(B2 / (2 * p)) if B2 > 0 and p > 0 else 2 * f - kappa_other]
    best = (math.nan, -math.inf)
    for rho in candidates:
        if not (0 < rho < 2 * f):
            continue
        kap = min(kappa_other, 2 * f - rho)
        slack = kap * p - M_other - (B2 / (2 * rho) if B2 > 0 else 0.0)
        if slack > best[1]:
            best = (float(rho), float(slack))
    return best


def with_filter_weight(design: Design, rho: float, upsilon_scale: float = 1.0) -> Design:
    """``design`` with ρ_B = ``rho`` on every filter of every agent and each Υ times ``upsilon_scale``."""
    agents = []
    for a in design.agents:
        an = replace(a.analysis, filter_weight={q: float(rho) for q in range(1, len(a.C))})
        U = tuple(np.asarray(u, dtype=float) * upsilon_scale for u in a.Upsilon)
        agents.append(replace(a, analysis=an, Upsilon=U))
    return replace(design, agents=tuple(agents))


def _filter_terms(report) -> tuple[float, float]:
    """(κ_o, f): the rigorous rate without the filter entries, and min over filters of λ_min(Υ⁻¹) − ½ (ρ_B removed)."""
    others = [t.value for t in report.terms_rigorous if t.term != "filter"]
    fs = []
    for t in report.terms_rigorous:
        if t.term == "filter":
            fs.append(t.value / 2)  # the coefficient f − ρ_B/2 of the design as it is
    return (min(others) if others else math.inf), fs


def synth_region(design: Design, *, gains: bool = False, progress: Callable[[str], None] | None = None,
                 check=None) -> RegionSynthesis:
    """ρ_B (and with ``gains`` Υ) for a region holding the initial states (module notes).

    ``design`` must have a sound rigorous rate (positive, nothing unbounded), e.g. the
    output of ``synth_constants(..., rigorous=True)``. ``check`` is
    :func:`mascot.verify.check.check_design` (passed in: this module sits below it).
    """
    from mascot.verify.region import LEVELS, UP_DECADES, initial_level, region_model

    say = progress or (lambda s: None)
    if design.system.order < 2:  # no DSC filter, so no ρ_B or Υ to choose: the design's own region decides
        rep = check(design)
        if rep.certified:
            return RegionSynthesis(design, rep.region, None, 1.0)
        return RegionSynthesis(design, None, None, 1.0, (rep.region.reason if rep.region is not None else "")
                               or "; ".join(rep.reasons) or "no region (n = 1: no filter weight to choose)")
    scales = [10.0 ** -k for k in range(UPSILON_STEPS + 1)] if gains else [1.0]
    h = float(design.simulation.step)
    last_reason = ""
    for scale in scales:
        trial = with_filter_weight(design, 1.0, scale)
        if scale < 1 and min(float(np.min(np.linalg.eigvalsh(np.atleast_2d(u)))) for a in trial.agents
                             for u in a.Upsilon) < 10 * h:
            last_reason += f"; Υ × {scale:g} would be below 10 integration steps ({10 * h:g} s)"
            break
        report = check(trial, region=False)
        if not report.rate_sound:
            last_reason = "the rigorous rate is not positive with these filters"
            continue
        say(f"region synthesis: suprema on the levels above V₀ (Υ × {scale:g})")
        model = region_model(trial, report)
        V0 = initial_level(model.lyap, model.loop)
        grid = V0 * 10.0 ** (np.arange(UP_DECADES * LEVELS + 1) / LEVELS)
        sup = model.suprema(grid)
        index = {s: j for j, s in enumerate(model.signals)}
        filters = [j for (kind, _, _), j in index.items() if kind == "filter"]
        rest = tuple(c for c in model.contributions if c.kind != "filter")
        kappa_o, fs = _filter_terms(report)
        f = min(v + 0.5 for v in fs) if fs else math.inf  # v = f − ρ_B/2 with ρ_B = 1 in the trial
        found, closest = None, -math.inf
        for k, p in enumerate(grid):
            B2 = float(np.sum(sup[filters, k] ** 2)) if filters else 0.0
            M_o = evaluate_M(rest, lambda agent, kind, q, k=k: float(sup[index[(kind, agent, q)], k])
                             if (kind, agent, q) in index else None)
            if M_o is None or not math.isfinite(B2) or not math.isfinite(M_o):
                continue
            rho, slack = best_filter_weight(B2, float(M_o), kappa_o, f, float(p))
            if slack >= 0:
                found = rho
                break
            if slack > closest:
                closest = slack
                parts = [(evaluate_M([c], lambda agent, kind, q, k=k: float(sup[index[(kind, agent, q)], k])
                                     if (kind, agent, q) in index else None) or 0.0, c) for c in rest]
                top = max(parts, key=lambda pc: pc[0])[1] if parts else None
                largest = "" if top is None else f", its largest term {top.kind} of agent {top.agent}, q = {top.subsystem}: {top.formula}"
                last_reason = (f"at p = {p:.4g} (V₀ = {V0:.4g}) the best filter weight ρ_B = {rho:.4g} leaves "
                               f"M(p) − κp = {-slack:.4g} > 0 (the filter part Σ B̄²/(2ρ_B) with Σ B̄² = {B2:.4g}; "
                               f"the rest of M {M_o:.4g}{largest}; κ without the filters {kappa_o:.4g}; "
                               f"Υ × {scale:g})")
        if found is None:
            continue
        out = with_filter_weight(design, found * (1 - 1e-9), scale)
        rep = check(out)
        if rep.certified:
            return RegionSynthesis(out, rep.region, found * (1 - 1e-9), scale)
        last_reason = rep.region.reason if rep.region is not None else "the check finds no region"
    return RegionSynthesis(design, None, None, 1.0, last_reason.lstrip("; ") or "no filter weight works")
