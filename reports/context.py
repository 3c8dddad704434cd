"""The data of a stability report: everything the Typst template prints, as JSON.

:func:`report_context` turns a design, its check and (when run) its simulations,
synthesis and generated-code validation into one JSON-able dict. Numbers are
formatted here (real minus signs, significant digits); math is Typst math produced
by :mod:`.mathfmt`, never raw design text. Sweep results are summarised by
:mod:`.sweep_section`.
"""

from __future__ import annotations

import math
import re

import importlib.metadata as md
import platform
from typing import Any

import numpy as np

from mascot.design.resolved import Design
from mascot.design.agent_models import model_expressions
from mascot.verify.check import CheckReport, agent_list as _agents, group_terms
from mascot.design.claims import KNOWN_CLAIMS
from .mathfmt import expression, matrix, num, num_math, prose, sentence

__all__ = ["report_context", "versions", "assumptions_from_text", "TOOL_CHOICES", "distinct_topologies", "TOPOLOGY_ROWS"]

#: The tool-wide choices where the paper is silent or ambiguous (see docs/assumptions.md).
TOOL_CHOICES = [
    ("(10), the observer update", "the printed (10) adds the estimate of derivative ℓ − 1; mascot adds that of "
     "derivative ℓ, the only reading that gives the error dynamics (14) the proof uses"),
    ("(63), the input matrix", "Gⁿ(GⁿGⁿᵀ)⁻¹ as printed is not a right inverse; mascot uses Gⁿᵀ(GⁿGⁿᵀ)⁻¹ "
     "(the two agree for the symmetric G² of Section IV)"),
    ("(63), the derivative α̇ⁿ⁻¹", "the DSC filter derivative (Υⁿ⁻¹)⁻¹(αⁿ⁻¹ − ᾱⁿ⁻¹) of (19)"),
    ("(19), which filters", "printed for q = 2…n−1; mascot filters q = 1…n−1, as (38), (65) and (68) need ᾱ¹"),
    ("the network input Zᵢ^q", "Zᵢ^q = xᵢ^q, centres cⱼ·(1, …, 1) (the paper: centres in [−3, 3], width 1)"),
    ("the observer's initial state", "ηᵢ^{qℓ}(0) = −k^{qℓ}xᵢ^q(0), so that the estimates start at D̂(0) = 0"),
    ("(79), (82), the radii", "printed with λmax(Λ) and λmax(P); the valid radii use λmin, reported beside"),
    ("(74), the leakage term", "κ as printed; the rigorous rate uses λW̃ᵀΓ⁻¹Ŵ, which the update laws give"),
]

#: Above this many agents the report prints no N x N matrices and no per-agent tables or figures
#: beyond the first MAX_PRINTED agents (it says so).
MAX_PRINTED = 12

_PACKAGES = ("mascot", "casadi", "numpy", "scipy", "cvxpy", "clarabel", "control", "pydantic", "matplotlib", "typst")


def versions() -> list[dict[str, str]]:
    """The tool and dependency versions (a report states what produced it)."""
    out = [{"name": "python", "version": platform.python_version()}]
    for name in _PACKAGES:
        try:
            out.append({"name": name, "version": md.version(name)})
        except md.PackageNotFoundError:
            out.append({"name": name, "version": "not installed"})
    return out


def assumptions_from_text(text: str) -> list[str]:
    """The ``# ASSUMPTION:`` comment blocks of a design file, one string each.

    A block starts at a comment containing ``ASSUMPTION:`` and runs over the comment
    lines that follow it, up to the first line that is not a comment.
    """
    out: list[str] = []
    current: list[str] | None = None
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("#") and "ASSUMPTION:" in stripped:
            if current:
                out.append(" ".join(current))
            current = [stripped.lstrip("#").strip().split("ASSUMPTION:", 1)[1].strip()]
        elif current is not None and stripped.startswith("#") and stripped.lstrip("#").strip():
            current.append(stripped.lstrip("#").strip())
        elif current is not None:
            out.append(" ".join(current))
            current = None
    if current:
        out.append(" ".join(current))
    return out


def _eigs(eigenvalues: np.ndarray) -> str:
    """The distinct eigenvalues, or their range when there are many."""
    distinct = np.unique(np.round(eigenvalues, 12))
    if distinct.size <= MAX_PRINTED:
        return ", ".join(num(e, 6) for e in distinct)
    return f"{distinct.size} distinct values from {num(distinct[0], 6)} to {num(distinct[-1], 6)}"


def _system(design: Design) -> dict[str, Any]:
    s = design.system
    F, G = model_expressions(s.model, s.F, s.G)
    eqs = []
    for q in range(1, s.order + 1):
        eqs.append({
            "q": q,
            "F": "mat(" + "; ".join(expression(e) for e in F[q - 1]) + ")",
            "G": "mat(" + "; ".join(", ".join(expression(e) for e in row) for row in G[q - 1]) + ")",
        })
    agents = []
    for a in design.agents[:MAX_PRINTED]:
        agents.append({
            "index": a.index,
            "x0": "(" + ", ".join(num_math(v, 6) for v in np.ravel(a.initial_state)) + ")^T",
            "uncertainty": [{"q": q, "math": "mat(" + "; ".join(expression(e) for e in v) + ")"}
                            for q, v in sorted(a.uncertainty.items())],
            "disturbance": [{"q": q, "math": "mat(" + "; ".join(expression(e) for e in v) + ")"}
                            for q, v in sorted(a.disturbance.items())],
        })
    return {
        "N": s.agents, "n": s.order, "m": s.dim, "s": s.inputs, "model": s.model,
        "parameters": [{"name": k, "value": num(v, 8)} for k, v in s.parameters.items()],
        "equations": eqs,
        "leader": "mat(" + "; ".join(expression(e) for e in design.leader) + ")",
        "agents": agents,
        "agents_omitted": max(0, len(design.agents) - MAX_PRINTED),
    }


def _analysis(an) -> str:
    """The proof's constants of one agent as Typst math, per subsystem as they are (Q, a, b, π)."""
    qs = sorted(set(an.a) | set(an.b) | set(an.pi) | set(an.Q))
    same = len({(an.a.get(q), an.b.get(q), an.pi.get(q)) for q in qs}) == 1 and not an.Q
    parts = []
    for q in (qs[:1] if same else qs):
        vals = [f"{sym} = {num_math(d[q])}" for sym, d in (("a", an.a), ("b", an.b), ("pi", an.pi)) if q in d]
        if q in an.Q:
            vals.append(f"Q = {matrix(an.Q[q], 4, compact=True)}")
        parts.append(("" if same else f"q = {q}: ") + ", ".join(vals))
    return "; ".join(parts) if parts else "\"—\""


def _gains(design: Design) -> list[dict[str, Any]]:
    rows: dict[str, list[int]] = {}
    texts: dict[str, dict[str, str]] = {}
    for a in design.agents:
        g = {
            "k": num(a.k),
            "C": ", ".join(matrix(C, 4, compact=True) for C in a.C),
            "Upsilon": ", ".join(matrix(U, 4, compact=True) for U in a.Upsilon) or "\"—\"",
            "observer": "\"—\"" if a.observer is None else "; ".join(
                f"q = {q}: " + ", ".join(matrix(k, 4, compact=True) for k in a.observer.gains[q])
                for q in a.observer.subsystems),
            "network": "\"—\"" if a.network is None else "; ".join(
                f"q = {q}: Gamma = {matrix(a.network.learning_gain[q], 4, compact=True)}, "
                f"lambda = {num_math(a.network.leakage[q])}, iota = {a.network.rules}"
                for q in a.network.subsystems),
            "analysis": _analysis(a.analysis),
        }
        key = repr(sorted(g.items()))
        rows.setdefault(key, []).append(a.index)
        texts[key] = g
    return [{"agents": _agents(v), **texts[k]} for k, v in rows.items()]


def _digraph(report: CheckReport) -> dict[str, Any]:
    """The digraph lemma and the weights of V (docs/check.md §1b, §4f) for the report."""
    dg = report.digraph
    Lt = dg.L_tilde
    short = Lt.shape[0] <= MAX_PRINTED
    return {"holds": bool(dg.holds), "m_matrix": bool(dg.m_matrix), "cholesky": bool(dg.cholesky),
            "min_re": num(float(dg.eigenvalues.real.min())), "q_min": num(dg.q_min), "q_max": num(dg.q_max),
            "p": matrix(dg.p.reshape(1, -1), 4) if short else None,
            "w": matrix(dg.weights.reshape(1, -1), 4) if short else None,
            "L_tilde": matrix(Lt, 4) if short else None, "closed_form": bool(dg.closed_form),
            "kappa0": None if report.digraph_rate is None else num(report.digraph_rate.kappa0)}


def _switching(sw, dw=None) -> dict[str, Any]:
    """The switching certificate (docs/check.md §5b) and the dwell-time one (§5c) for the report."""
    if sw.certified:
        tau = "τ_a = ∞" if not math.isfinite(sw.tau_a) else f"τ_a = {num(sw.tau_a)} s"
        text = (f"The schedule is certified with {tau} and N₀ = {sw.N0}: V ≤ {num(sw.p)} throughout, so every "
                f"agent's tracking error stays below {num(max(sw.tracking_bound))}, and ultimately below "
                f"{num(max(sw.tracking_bound_final))} in the last graph.")
    else:
        text = f"The schedule is not certified: {sw.reason}."
    if dw is not None and dw.certified:
        text += (f" Every schedule of these {dw.modes} graphs that starts in graph 1 and switches at most once per "
                 f"{num(dw.tau)} s is certified (§5c: μ = {num(dw.mu)} over every pair of graphs): the tracking "
                 f"errors stay below {num(max(dw.tracking_bound))}, ultimately below "
                 f"{num(max(dw.tracking_bound_final))}.")
    elif dw is not None:
        text += f" No dwell time is certified for every schedule of these graphs (§5c): {dw.reason}."
    tau = "∞" if not math.isfinite(sw.tau_a) else f"{num(sw.tau_a)} s"
    return {"summary": prose(f"μ = {num(sw.mu)}, κ = {num(sw.kappa)}, τ_a = {tau}, N₀ = {sw.N0}"),
            "rates": ", ".join(f"graph {m.index}: {num(m.kappa)}" for m in sw.modes),
            "mu": num(sw.mu), "kappa": num(sw.kappa), "required": num(sw.required_dwell),
            "min_dwell": num(sw.min_dwell), "text": prose(sentence(text))}


#: Above this many intervals the report's Lemma 4 table lists each distinct result once (the schedule figure shows when).
TOPOLOGY_ROWS = 12


def distinct_topologies(topologies: list[dict]) -> list[dict] | None:
    """Lemma 4 per distinct result over a long schedule (None when it has at most :data:`TOPOLOGY_ROWS` intervals):
    the first interval's start, how many intervals, and the figures."""
    if len(topologies) <= TOPOLOGY_ROWS:
        return None
    rows: dict[tuple, dict] = {}
    for t in topologies:
        key = (bool(t["positive_definite"]), t["lambda_min"], t["lambda_max_delta"])
        if key not in rows:
            rows[key] = {"first": num(t["start"]), "count": 0, "pd": key[0], "lambda_min": num(t["lambda_min"]),
                         "lmd": num(t["lambda_max_delta"])}
        rows[key]["count"] += 1
    return list(rows.values())


def _check(report: CheckReport) -> dict[str, Any]:
    lem = report.lemma4
    observers: dict[int, dict[str, Any]] = {}
    for o in report.observers:
        c = o.check
        key = id(c)
        if key not in observers:
            observers[key] = {
                "agents": [], "q": o.subsystem, "K": matrix(c.K, 4),
                "eig": ", ".join(num(complex(e).real, 5) + (f" ± {num(abs(complex(e).imag), 4)}i" if abs(complex(e).imag) > 0 else "")
                                 for e in c.eigenvalues),
                "hurwitz": bool(c.hurwitz), "max_real": num(c.max_real_eig),
                "P_min": num(c.P_min_eig), "P_max": num(c.P_max_eig), "residual": num(c.residual, 2),
                "backend": num(c.backend_difference, 2),
            }
        observers[key]["agents"].append(o.agent)
    for v in observers.values():
        v["agents"] = _agents(v["agents"])
    conds: dict[tuple, dict[str, Any]] = {}
    for c in report.conditions:
        key = (c.name, f"{c.lhs:.12g}", f"{c.rhs:.12g}")
        conds.setdefault(key, {"name": c.name, "agents": [], "lhs": num(c.lhs), "rhs": num(c.rhs),
                               "margin": num(c.lhs - c.rhs), "holds": bool(c.holds)})["agents"].append(c.agent)
    for v in conds.values():
        v["agents"] = _agents(v["agents"])
    terms, notes = [], []
    for term, agents, other in group_terms(report.terms, report.terms_rigorous):
        note = None
        if other is not None and "Young" in other.formula:
            if not notes:
                notes.append({"mark": "a", "text": prose(
                    "Halved by Young's inequality (docs/check.md §4b, item 6): a signal the proof bounds "
                    "separately enters z^q of these agents (the leader's output through ϖᵀG¹z² for an agent "
                    "linked to the leader, the leader's rate for the tracking laws, a disturbance without an "
                    "observer), so their rigorous coefficient is v/2 and M gains (Σ s̄)²/(2v).")})
            note = "a"
        terms.append({
            "note": note,
            "term": term.term, "agents": _agents(agents), "q": "" if term.subsystem is None else str(term.subsystem),
            "printed": num(term.value), "rigorous": num(other.value if other else None),
            "holds": bool(term.value > 0), "rigorous_holds": bool(other is not None and other.value > 0),
            "status": ("pass" if term.value > 0 and other is not None and other.value > 0
                       else "printed only" if term.value > 0 else "FAIL"),
        })
    if report.digraph is not None:  # no printed κ: the entries of the comparison matrix (docs/check.md §4f)
        rows: dict[tuple, dict[str, Any]] = {}
        for t in report.terms_rigorous:
            text = (t.formula.split("; its eigenvector")[0] if t.term == "coupling" else
                    re.sub(r"L̃_(\d+)\1", "L̃_ii", re.sub(r"_(\d+)\^", "_i^", t.formula)))  # agent i, generic
            key = (t.term, t.subsystem, f"{t.value:.12g}", text)
            if key not in rows:
                rows[key] = {"note": None, "term": t.term, "agents": [], "q": "" if t.subsystem is None
                             else str(t.subsystem), "printed": "—", "rigorous": num(t.value),
                             "text": prose(text), "holds": False, "rigorous_holds": bool(t.value > 0),
                             "status": "pass" if t.value > 0 else "FAIL"}
            rows[key]["agents"].append(t.agent)
        terms = [{**r, "agents": _agents(r["agents"])} for r in rows.values()]
    b = report.binding
    bounds = None
    if report.bounds is not None:
        bb = report.bounds
        bounds = {"M": num(bb.M), "X": num(bb.X_radius), "X_printed": num(bb.X_radius_printed),
                  "z": num(bb.z_radius), "W": num(bb.W_radius)}
    return {
        "verdict": report.verdict, "certified": report.certified, "unbounded": list(report.unbounded_terms),
        "region": _region(report.region),
        "feasible": report.feasible, "feasible_rigorous": report.feasible_rigorous,
        "kappa": num(report.kappa), "kappa_rigorous": num(report.kappa_rigorous),
        "binding": None if b is None else {"term": b.term, "agent": b.agent, "q": b.subsystem, "formula": b.formula},
        "reasons": [prose(r) for r in report.reasons],
        # the reasons the sentence above the list does not already give (the printed κ and its binding term)
        "other_reasons": [prose(sentence(r)) for r in report.reasons if not r.startswith("κ = ")],
        "term_notes": notes,
        "unbounded_text": [prose(u) for u in report.unbounded_terms],
        "binding_rigorous": None if report.binding_rigorous is None else {
            "term": report.binding_rigorous.term, "agent": report.binding_rigorous.agent,
            "q": report.binding_rigorous.subsystem},
        "digraph": None if report.digraph is None else _digraph(report),
        "lemma4": None if lem is None else {
            "pd": bool(lem.positive_definite), "lambda_min": num(lem.lambda_min), "lambda_max": num(lem.lambda_max),
            "lmd": num(lem.lambda_max_delta), "identity": bool(lem.identity_verified),
            "residual": num(lem.identity_residual, 2), "components": int(lem.components),
            "eigs": _eigs(lem.eigenvalues),
            "L": matrix(lem.laplacian, 4) if lem.laplacian.shape[0] <= MAX_PRINTED else None,
            "H": matrix(np.diag(np.diag(lem.L_tilde - lem.laplacian)), 4) if lem.laplacian.shape[0] <= MAX_PRINTED
            else None,
        },
        "observers": list(observers.values()),
        "switching": None if report.switching is None else _switching(report.switching, report.dwell),
        "topologies": [
            {"start": num(t["start"]), "end": "end" if t["end"] is None else num(t["end"]),
             "pd": bool(t["positive_definite"]), "lambda_min": num(t["lambda_min"]),
             "lmd": num(t["lambda_max_delta"])} for t in report.topologies],
        "topologies_distinct": distinct_topologies(report.topologies),
        "conditions": list(conds.values()),
        "terms": terms,
        "bounds": bounds,
    }


def _region(r) -> dict[str, Any] | None:
    """The region certificate for the report: its level, the initial states' V and the ultimate bounds."""
    if r is None:
        return None
    A = r.amplitude
    track = max(r.tracking_bound) if r.tracking_bound else None
    cons = max(r.consensus_bound) if r.consensus_bound else None
    return {
        "certified": r.certified, "reason": prose(r.reason) if r.reason else None, "V0": num(r.V0),
        "p0": num(r.p0), "p_final": num(r.p_final), "tracking": num(track, 4), "consensus": num(cons, 4),
        "tracking_value": track, "amplitude": A if A is not None and math.isfinite(A) else None,
        "tracking_percent": num(100 * track / A, 4) if track is not None and A and A > 0 else None,
        "consensus_percent": num(100 * cons / A, 4) if cons is not None and A and A > 0 else None,
        "levels": [{"p": num(lv.p), "M": num(lv.M), "invariant": lv.invariant, "largest": prose(lv.largest)}
                   for lv in r.levels],
        "bounds": [{"kind": b.kind, "agent": b.agent, "q": b.subsystem, "value": num(b.value, 4)}
                   for b in r.bounds0],
        "tracking_variant": r.tracking,
    }


def _claims(claims) -> list[dict[str, Any]]:
    out = []
    for c in claims:
        spec = KNOWN_CLAIMS.get(c.name)
        kind = spec.kind if spec else "value"
        show = (lambda v: "true" if v else "false") if kind == "bool" else num
        out.append({"name": c.name, "meaning": prose(c.meaning), "claimed": show(c.claimed), "computed": show(c.computed),
                    "agrees": bool(c.agrees), "kind": kind})
    return out


def verdict(design: Design, report: CheckReport) -> str:
    """One paragraph under the verdict box's lines: what the verdict means; no number the lines above give."""
    lem = report.lemma4
    word = {"certified": "CERTIFIED", "rate-only": "RATE-ONLY", "printed-only": "PRINTED-ONLY",
            "not feasible": "NOT FEASIBLE"}[report.verdict]
    meaning = {
        "certified": "The rate that follows from the Lyapunov function (68) is positive, no term of V̇ is left "
                     "unbounded, and a sublevel set of V that holds the initial states is invariant: the "
                     "trajectories stay in it and end within its ultimate bound.",
        "rate-only": "The rate that follows from the Lyapunov function (68) is positive and no term of V̇ is left "
                     "unbounded, but no invariant region holding the initial states was established (the region "
                     "line says why): the rate holds where the bounds of M hold, and nothing says the "
                     "trajectories stay there.",
        "printed-only": "The paper's printed inequality (77) gives a positive κ, but the rate that follows from the "
                        "Lyapunov function (68) is not positive: the printed κ is a claim the proof does not carry.",
        "not feasible": "Neither the printed κ of (77) nor the rate that follows from the Lyapunov function (68) is "
                        "positive: Theorem 1 proves nothing for these gains.",
    }[report.verdict]
    if lem is None:  # a directed, non-symmetric graph: the M-matrix lemma (docs/check.md §1b)
        dg = report.digraph
        lemma = (f" The graph is directed: L + H is a nonsingular M-matrix and PL̃ + L̃ᵀP is positive definite "
                 f"(smallest eigenvalue {num(dg.q_min)}), so V weighs the agents by P (§4f)." if dg.holds else
                 " The graph is directed and L + H is not a nonsingular M-matrix with PL̃ + L̃ᵀP positive definite.")
    else:
        lemma = (f" Lemma 4 holds: 𝓛(L̃) is positive definite (smallest eigenvalue {num(lem.lambda_min)})."
                 if lem.positive_definite else
                 f" Lemma 4 fails: 𝓛(L̃) is not positive definite (smallest eigenvalue {num(lem.lambda_min)}).")
    return f"Verdict: {word}. {meaning}{lemma}"


def _rich_synthesis(syn: dict[str, Any] | None) -> dict[str, Any] | None:
    """The synthesis section with its prose (summary, headline, table cells) as :func:`.mathfmt.prose` segments."""
    if syn is None:
        return None
    out = dict(syn)
    for key in ("summary", "headline"):
        if isinstance(out.get(key), str):
            out[key] = prose(out[key])
    if out.get("table"):
        out["table"] = {**out["table"], "cells": [prose(c) for c in out["table"]["cells"]]}
    return out


def _rich_simulation(sim: dict[str, Any] | None) -> dict[str, Any] | None:
    """The simulation section with its prose as :func:`.mathfmt.prose` segments."""
    if sim is None:
        return None
    out = dict(sim)
    for key in ("summary", "description", "observer_notes"):
        if isinstance(out.get(key), str):
            out[key] = prose(out[key])
    if out.get("lyapunov"):
        out["lyapunov"] = {**out["lyapunov"], "text": prose(out["lyapunov"]["text"]),
                           "items": [prose(x) for x in out["lyapunov"].get("items", [])]}
    for key in ("brief", "metrics"):  # a diverged run's cells are sentences
        if out.get(key):
            out[key] = {**out[key], "cells": [prose(c) if "diverged" in c else c for c in out[key]["cells"]]}
    out["claims"] = [{**c, "meaning": prose(c["meaning"]) if isinstance(c["meaning"], str) else c["meaning"]}
                     for c in out.get("claims", [])]
    return out


def report_context(
    design: Design,
    report: CheckReport,
    *,
    text: str,
    date: str,
    simulation: dict[str, Any] | None = None,
    synthesis: dict[str, Any] | None = None,
    codegen: dict[str, Any] | None = None,
    figures: dict[str, str] | None = None,
    sweeps: list[dict[str, Any]] | None = None,
    refute: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Collect the report's data (see the module docstring).

    ``simulation``, ``synthesis`` and ``codegen`` are their sections' data or None (the
    section says it was not run); ``sweeps`` holds one :func:`.sweep_section.sweep_section`
    per ``--sweep`` (empty: the Sweep section says none was given).
    """
    return {
        "meta": {
            "name": design.name, "source": design.source, "sha256": design.text_sha256, "date": date,
            "versions": versions(), "verdict": prose(verdict(design, report)),
        },
        "system": _system(design),
        "gains": _gains(design),
        "check": _check(report),
        "claims": _claims(report.claims),
        "simulation": _rich_simulation(simulation),
        "synthesis": _rich_synthesis(synthesis),
        "codegen": None if codegen is None else {**codegen, "text": prose(codegen["text"])},
        "sweeps": list(sweeps or []),
        "refute": None if refute is None else {**refute, "headline": prose(refute["headline"]),
                                               "lines": [prose(x) for x in refute["lines"]]},
        "figures": figures or {},
        "assumptions": [prose(sentence(a)) for a in assumptions_from_text(text)],
        "choices": [{"what": prose(w), "choice": prose(c)} for w, c in TOOL_CHOICES],
    }
