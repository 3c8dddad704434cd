"""The report's synthesis section: do constants exist for the design's gains, and which gains would do.

Runs :func:`mascot.verify.synth.constants.synth_constants` (the proof's constants P, a,
b, π for the given gains, or the certificate that none exist) and, when none exist,
:func:`mascot.verify.synth.gains.synth_gains` (the smallest gain changes within the
documented caps that reach the target κ). Both are cheap: one SDP per distinct block.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mascot.design.model import Design
from mascot.verify.check import agent_list
from .mathfmt import num

__all__ = ["synthesis_section"]


def synthesis_section(design: Design) -> dict[str, Any]:
    """The section's data: a summary paragraph, a table and a one-line ``headline`` for page 1."""
    from mascot.verify.synth.constants import synth_constants
    from mascot.verify.synth.gains import synth_gains

    r = synth_constants(design)
    parts: list[str] = []
    cells: list[str] = []
    if r.feasible:
        parts.append(f"Constants exist for the design's gains ({r.solver}, {r.distinct_blocks} distinct block(s)): "
                     f"with them κ = {num(r.kappa)} as printed (binding: {r.binding.term if r.binding else '—'}), "
                     f"rigorous rate {num(r.kappa_rigorous)}. Objective: {r.objective}.")
        cells = ["agent", "q", "a", "b", "π", "λ(P) min … max"]
        for c in r.constants:
            lam = np.linalg.eigvalsh(c.P) if c.P is not None else None
            cells += [str(c.agent), str(c.subsystem), num(c.a), num(c.b), num(c.pi),
                      "—" if lam is None else f"{num(lam[0], 4)} … {num(lam[-1], 4)}"]
        headline = (f"Constants exist for the design's gains: κ = {num(r.kappa)} as printed, rigorous rate "
                    f"{num(r.kappa_rigorous)} (constants per agent in the Synthesis section).")
        return {"summary": " ".join(parts), "table": {"columns": 6, "cells": cells}, "headline": headline}
    cert = r.certificate
    parts.append(f"No constants P, a, b, π make κ > 0 for the design's gains (best κ within the caps a ≤ {num(r.a_max)}, "
                 f"π ≤ {num(r.pi_max)}: {num(r.kappa)}; solver {r.solver}).")
    if cert is not None:
        parts.append(f"Certificate ({cert.kind}): {cert.argument}")
        for it in cert.items:
            if "binding" in it:
                who = agent_list(list(it.get("agents", [])))
                parts.append(f"For agents {who}, subsystem {it.get('subsystem')}: {it['binding']}.")
            dual = it.get("dual")
            if dual:
                parts.append(f"The limiting LMI's optimal margin is {num(it.get('margin'))} < 0; its dual certificate "
                             f"Z (trace Z₁₁ = 1, λmin(Z) = {num(dual.get('Z_min_eig'), 3)}, λmin(W) = "
                             f"{num(dual.get('W_min_eig'), 3)}) bounds every admissible margin by "
                             f"{num(dual.get('robust_bound'))} (the JSON of `mascot synth --json` holds Z and the "
                             f"recipe to check it with numpy).")
    headline = (f"No constants P, a, b, π make κ > 0 for these gains (best κ {num(r.kappa)})"
                + (f"; certificate: {cert.kind.replace('_', ' ')}" if cert is not None else "")
                + "".join(f", optimal margin {num(it.get('margin'))} < 0" for it in (cert.items if cert else [])
                          if it.get("dual")) + ".")
    g = synth_gains(design)
    if g.reachable and g.changes:
        parts.append(f"Gains that reach κ = {num(g.target)} (smallest change in the log-ratio norm within the caps):")
        cells = ["agents", "gain", "from", "to", "why"]
        for c in g.changes:
            cells += [agent_list(list(c.agents)), f"`{c.gain}`", str(c.old), str(c.new), c.why]
        headline += (" Proposed fix (`mascot synth --gains`): "
                     + ", ".join(f"`{c.gain}` {c.old} → {c.new}" for c in g.changes)
                     + f" (agents {agent_list(sorted({a for c in g.changes for a in c.agents}))}) reaches "
                       f"κ = {num(g.target)} as printed.")
    else:
        parts.append(f"No gain change within the caps reaches a positive κ: {g.reason or '—'}.")
        headline += " No gain change within the caps reaches a positive κ."
    out: dict[str, Any] = {"summary": " ".join(parts), "headline": headline}
    if cells:
        out["table"] = {"columns": 5, "cells": cells}
    return out
