r"""Synthesis for a directed graph: the diagonal weighting P of V and the filter weight ρ_B.

A directed graph's V (docs/check.md §4f) is valid for every p > 0, so the search is free
and the check decides: each candidate is written into the design (``[analysis]
graph_weight``, ``filter_weight``) and evaluated by :func:`mascot.verify.check.check_design`.

* **P.** Besides the closed form p = L̃⁻ᵀ1, the p that maximises the consensus margin: the
  largest t with PL̃ + L̃ᵀP ⪰ tP over diagonal P ⪰ I (a generalised eigenvalue problem,
  quasi-convex in t: bisection, each step an LMI feasibility problem in cvxpy). For C_i¹ = cI
  the z¹ block of the comparison matrix is c·P^-½(PL̃ + L̃ᵀP)P^-½ less the Young terms, so
  this t is what the consensus part of the rate can reach with that P.
* **ρ_B.** The filter entry 2[λ_min(Υ⁻¹) − ½ − ρ_B/2] must stay positive, ρ_B < 2f with
  f = λ_min(Υ⁻¹) − ½; larger ρ_B shrinks the filter terms of M (§4e). The candidates are the
  design's own ρ_B and 2f(1 − 2^−k), k = 1..8.

The certified candidate with the smallest ultimate tracking bound wins; without one, the
largest rigorous rate. The agents' Q, a, b, π stay the design's (the constants search of
:mod:`.constants` is built on Lemma 4's symmetric L + H).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from mascot.design.resolved import Design
from mascot.symbolic.lyapunov_weights import augmented_laplacian, closed_form_p
from .region import with_filter_weight

__all__ = ["consensus_margin_weights", "DigraphSynthesis", "synth_digraph", "MAX_AGENTS_SDP", "FILTER_STEPS"]

#: Above this many agents only the closed form p is tried (the LMI is N x N per bisection step).
MAX_AGENTS_SDP = 60
#: The candidates 2f(1 − 2^−k), k = 1..FILTER_STEPS, for ρ_B.
FILTER_STEPS = 8


def consensus_margin_weights(L_tilde: np.ndarray, *, solver: str = "clarabel",
                             steps: int = 30) -> tuple[np.ndarray, float] | None:
    """(p, t): diagonal P ⪰ I maximising t with PL̃ + L̃ᵀP ⪰ tP (module notes), by bisection; None if the solver fails.

    t ≤ 2 min_i L̃_ii (the diagonal of P^-½QP^-½); the closed form p = L̃⁻ᵀ1 gives a feasible start.
    """
    import cvxpy as cp

    Lt = np.asarray(L_tilde, dtype=float)
    N = Lt.shape[0]
    p0 = closed_form_p(Lt)
    lo = float(np.linalg.eigvalsh(np.diag(p0 ** -0.5) @ (np.diag(p0) @ Lt + Lt.T @ np.diag(p0)) @ np.diag(p0 ** -0.5))[0])
    best = (p0 / p0.min(), lo)
    hi = 2.0 * float(np.min(np.diag(Lt)))
    p = cp.Variable(N)
    t = cp.Parameter(nonneg=True)
    P = cp.diag(p)
    Q = P @ Lt + Lt.T @ P
    S = Q - t * P
    problem = cp.Problem(cp.Minimize(0), [(S + S.T) / 2 >> 0, p >= 1, p <= 1e6])
    for _ in range(steps):
        if hi - lo <= 1e-6 * max(hi, 1e-12):
            break
        mid = 0.5 * (lo + hi)
        t.value = mid
        try:
            problem.solve(solver=solver.upper())
        except (cp.error.SolverError, ValueError):
            return best if best[1] > 0 else None
        if problem.status in ("optimal", "optimal_inaccurate") and p.value is not None:
            cand = np.maximum(np.asarray(p.value, dtype=float), 1.0)
            Pc = np.diag(cand)
            margin = float(np.linalg.eigvalsh(np.diag(cand ** -0.5) @ (Pc @ Lt + Lt.T @ Pc) @ np.diag(cand ** -0.5))[0])
            if margin > best[1]:  # re-checked in numpy: the solver's answer is not trusted
                best = (cand, margin)
            lo = mid
        else:
            hi = mid
    return best


@dataclass(frozen=True, eq=False)
class DigraphSynthesis:
    """The candidate the check preferred, and every candidate tried (p source, ρ_B, verdict, rate, bound)."""

    design: Design
    report: object
    p: np.ndarray
    p_source: str
    filter_weight: float
    tried: tuple[tuple[str, float, str, float | None, float | None], ...]
    reason: str = ""

    @property
    def certified(self) -> bool:
        return bool(self.report is not None and self.report.certified)


def _with(design: Design, p: np.ndarray, rho: float | None) -> Design:
    """``design`` with graph_weight p_i per agent and, unless None, ρ_B (:func:`.region.with_filter_weight`)."""
    base = design if rho is None else with_filter_weight(design, rho)
    return replace(base, agents=tuple(replace(a, analysis=replace(a.analysis, graph_weight=float(pi)))
                                      for a, pi in zip(base.agents, p)))


def synth_digraph(design: Design, *, solver: str = "clarabel", progress: Callable[[str], None] | None = None,
                  check=None) -> DigraphSynthesis:
    """P and ρ_B for a directed design (module notes); ``check`` is :func:`mascot.verify.check.check_design`."""
    say = progress or (lambda s: None)
    Lt = augmented_laplacian(design.graph.adjacency, design.graph.pinning)
    cands = [("closed form L̃⁻ᵀ1", closed_form_p(Lt))]
    if len(design.agents) <= MAX_AGENTS_SDP:
        say("directed graph: the weights P with the largest consensus margin (cvxpy, bisection)")
        found = consensus_margin_weights(Lt, solver=solver)
        if found is not None and not np.allclose(found[0] / found[0].sum(), cands[0][1] / cands[0][1].sum()):
            cands.append((f"largest margin of PL̃ + L̃ᵀP ⪰ tP (t = {found[1]:.4g})", found[0]))
    n = design.system.order
    f = min((float(np.min(np.linalg.eigvalsh(np.linalg.inv(np.atleast_2d(u))))) - 0.5 for a in design.agents
             for u in a.Upsilon), default=math.inf)
    own = sorted({float(w) for a in design.agents for w in a.analysis.filter_weight.values()} or {1.0})
    rhos = [None] if n < 2 or not math.isfinite(f) or f <= 0 else \
        sorted(set(own + [2 * f * (1 - 2.0 ** -k) for k in range(1, FILTER_STEPS + 1)]))
    tried, best, best_key = [], None, None
    for src, p in cands:
        for rho in rhos:
            say(f"directed graph: p from the {src.split(' (')[0]}, ρ_B = {'—' if rho is None else f'{rho:.4g}'}")
            trial = _with(design, p, rho)
            rep = check(trial)
            bound = max(rep.region.tracking_bound) if rep.certified else None
            tried.append((src, math.nan if rho is None else float(rho), rep.verdict, rep.kappa_rigorous, bound))
            key = (1, -bound) if rep.certified else (0, rep.kappa_rigorous if rep.kappa_rigorous is not None
                                                          else -math.inf)
            if best_key is None or key > best_key:
                best, best_key = (trial, rep, p, src, rho), key
    trial, rep, p, src, rho = best
    reason = "" if rep.certified else (rep.region.reason if rep.region is not None and rep.region.reason
                                       else "; ".join(rep.reasons) or "no candidate is certified")
    return DigraphSynthesis(trial, rep, np.asarray(p, dtype=float), src, math.nan if rho is None else float(rho),
                            tuple(tried), reason)
