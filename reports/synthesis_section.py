"""The report's synthesis section: do constants exist for the design's gains, and which gains would do.

Runs :func:`mascot.verify.synth.constants.synth_constants` for the rigorous rate (the
proof's constants P, a, b, π for the given gains, or the certificate that none exist)
and, when none exist, :func:`mascot.verify.synth.gains.synth_gains` with ``rigorous=True``
(the smallest gain changes within the documented caps that reach the target rate: the
certified fix).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mascot.design.resolved import Design
from mascot.verify.check import agent_list
from .mathfmt import num, sentence, value_text

__all__ = ["synthesis_section", "CERTIFICATE_NAMES"]

#: The certificates' kinds (:mod:`mascot.verify.synth.certificate`) as a reader names them.
CERTIFICATE_NAMES = {"limiting_lmi": "the limiting LMI", "gain_caps": "the gain caps", "caps": "the caps on a and π",
                     "fixed_terms": "terms without a free constant", "not_hurwitz": "a non-Hurwitz observer"}


def _kind(cert) -> str:
    return CERTIFICATE_NAMES.get(cert.kind, cert.kind.replace("_", " "))


def synthesis_section(design: Design) -> dict[str, Any]:
    """The section's data: a summary paragraph, a table and a one-line ``headline`` for page 1.

    It speaks of what the verdict rests on (docs/check.md): the constants that maximise
    the rigorous rate for the design's gains and a region for them (``mascot synth
    --rigorous``), and, when that does not certify the design, the gain changes that
    reach the rigorous rate and the region for them (``mascot synth --gains --rigorous``):
    the certified fix, or why there is none.
    """
    from mascot.verify.synth.pipeline import synthesize

    if design.graph.one_way:
        return _digraph_section(synthesize(design, rigorous=True))
    syn = synthesize(design, rigorous=True)
    r = syn.constants
    parts: list[str] = []
    cells: list[str] = []
    if r.feasible:
        b = r.binding_rigorous
        blocks = f"{r.distinct_blocks} distinct block" + ("s" if r.distinct_blocks != 1 else "")
        parts.append(f"Constants exist for the design's gains ({r.solver}, {blocks}): "
                     f"with them the rigorous rate is {num(r.kappa_rigorous)} (binding: "
                     f"{b.term if b else '—'}{f', agent {b.agent}' if b else ''}) and κ as printed {num(r.kappa)}.")
        parts.append(sentence(_region_sentence(syn)))
        cells = ["agent", "q", "a", "b", "π", "λ(P) min … max"]
        for c in r.constants:
            lam = np.linalg.eigvalsh(c.P) if c.P is not None else None
            cells += [str(c.agent), str(c.subsystem), num(c.a), num(c.b), num(c.pi),
                      "—" if lam is None else f"{num(lam[0], 4)} … {num(lam[-1], 4)}"]
        if syn.found:
            headline = (f"Certified with constants for the design's gains (`mascot synth --rigorous -o FILE` writes "
                        f"them): {_region_sentence(syn)}")
            return {"summary": " ".join(parts), "table": {"columns": 6, "cells": cells}, "headline": headline}
        headline = (f"Constants exist that make the rigorous rate {num(r.kappa_rigorous)} for these gains, but "
                    f"{_region_sentence(syn, short=True)}")
    else:
        cert = r.certificate
        parts.append(f"No constants P, a, b, π make the rigorous rate positive for the design's gains (best rate "
                     f"within the caps a ≤ {num(r.a_max)}, π ≤ {num(r.pi_max)}: {num(r.kappa_rigorous)}; solver "
                     f"{r.solver}).")
        if cert is not None:
            parts.append(f"Certificate ({_kind(cert)}): {cert.argument}")
            for it in cert.items:
                if "binding" in it:
                    who = agent_list(list(it.get("agents", [])))
                    parts.append(f"For agents {who}, subsystem {it.get('subsystem')}: {it['binding']}.")
                dual = it.get("dual")
                if dual:
                    parts.append(f"The limiting LMI's optimal margin (the largest t with its matrix ⪰ tI: a "
                                 f"measure of infeasibility, not a rate) is {num(it.get('margin'))} < 0; its dual "
                                 f"certificate Z (trace Z₁₁ = 1, λmin(Z) = {num(dual.get('Z_min_eig'), 3)}, λmin(W) = "
                                 f"{num(dual.get('W_min_eig'), 3)}) bounds every admissible margin by "
                                 f"{num(dual.get('robust_bound'))} (the JSON of `mascot synth --rigorous --json` "
                                 "holds Z and the recipe to check it with numpy).")
        headline = (f"No constants P, a, b, π make the rigorous rate positive for these gains (the best rate within "
                    f"the caps is {num(r.kappa_rigorous, 4)}" + (f"; certificate: {_kind(cert)}" if cert else "")
                    + ").")
    fix = synthesize(design, gains=True, rigorous=True)
    if fix.constants is not None and fix.changes:
        parts.append(f"Gains that reach the rigorous rate {num(fix.gains.target)} (`mascot synth --gains --rigorous`: "
                     "the smallest change in the log-ratio norm within the caps):")
        cells = ["agents", "gain", "from", "to", "why"]
        previous = None
        for c in fix.changes:  # a reason the row above gave is not repeated
            cells += [agent_list(list(c.agents)), f"`{c.gain}`", value_text(c.old), value_text(c.new),
                      "as above" if previous is not None and previous.startswith(c.why) else c.why]
            previous = c.why
        parts.append(sentence(_region_sentence(fix)))
        which = "Certified fix" if fix.found else "Proposed fix for the rate"
        headline += (f" {which} (`mascot synth --gains --rigorous`): "
                     + ", ".join(f"`{c.gain}` {value_text(c.old)} → {value_text(c.new)}" for c in fix.changes)
                     + f" (agents {agent_list(sorted({a for c in fix.changes for a in c.agents}))}) reaches the "
                       f"rigorous rate {num(fix.gains.target)}; " + _region_sentence(fix, short=True))
    else:
        why = fix.gains.reason if fix.gains is not None and fix.gains.reason else None
        if not why and fix.region is not None and fix.region.reason:
            why = fix.region.reason
        goal = "certifies the design" if r.feasible else "makes the rigorous rate positive"
        parts.append(f"No gain change within the caps {goal}" + (f": {why}." if why else "."))
        headline += f" No gain change within the caps {goal}."
    out: dict[str, Any] = {"summary": " ".join(parts), "headline": headline}
    if cells:
        out["table"] = {"columns": 5 if cells[0] == "agents" else 6, "cells": cells}
    return out


def _digraph_section(syn) -> dict[str, Any]:
    """A directed graph: the weights P and ρ_B `mascot synth --rigorous` chose (docs/synth.md), the gains unchanged."""
    dg = syn.digraph
    ncert = sum(t[2] == "certified" for t in dg.tried)
    p = ", ".join(num(float(v), 4) for v in dg.p[:8]) + (", …" if dg.p.size > 8 else "")
    parts = [f"The graph is directed: `mascot synth --rigorous` searches the weights P of V (the closed form "
             f"L̃⁻ᵀ1 and the largest consensus margin, by cvxpy) and the filter weight ρ_B, with the design's own "
             f"gains and Q, a, b, π (the gain search covers undirected graphs only). Of {len(dg.tried)} candidates "
             f"{ncert} are certified. The best: P = diag({p}) ({dg.p_source}), rigorous rate "
             f"{num(syn.constants.kappa_rigorous)}."]
    parts.append(sentence(_region_sentence(syn)))
    headline = ("Certified with the weights P and ρ_B `mascot synth --rigorous -o FILE` writes: "
                f"{_region_sentence(syn)}" if syn.found else
                f"No weights P and ρ_B certify the design ({_region_sentence(syn, short=True)})")
    return {"summary": " ".join(parts), "headline": headline}


def _region_sentence(syn, short: bool = False) -> str:
    """The region the synthesis found, or why none: one sentence."""
    reg = syn.region
    if reg is None:
        return "no region was searched (the rigorous rate is not positive)."
    if reg.certified:
        c = reg.certificate
        A = c.amplitude
        track = max(c.tracking_bound)
        pct = f" ({num(100 * track / A, 4)} % of the leader's amplitude)" if A and A > 0 else ""
        return (f"with the filter weight ρ_B = {num(reg.filter_weight, 4)}"
                + (f" and Υ × {num(reg.upsilon_scale)}" if reg.upsilon_scale != 1 else "")
                + f" the region V ≤ {num(c.p0, 4)} holds the initial states and is invariant; ultimately every "
                  f"agent's tracking error is at most {num(track, 4)}{pct}.")
    if short:
        return ("no invariant region holds the initial states with them, so the synthesis found no change within "
                "the caps that certifies the design (why: Synthesis section).")
    return f"No invariant region holds the initial states: {reg.reason}."
