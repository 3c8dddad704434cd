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

from mascot.design.model import Design
from mascot.verify.check import agent_list
from .mathfmt import num

__all__ = ["synthesis_section"]


def synthesis_section(design: Design) -> dict[str, Any]:
    """The section's data: a summary paragraph, a table and a one-line ``headline`` for page 1.

    It speaks of the rate the verdict rests on (docs/check.md §4): the constants that
    maximise the rigorous rate for the design's gains, and, when none make it positive,
    the certificate and the smallest gain changes that do (``mascot synth --gains
    --rigorous``: the certified fix).
    """
    from mascot.verify.synth.constants import synth_constants
    from mascot.verify.synth.gains import synth_gains

    r = synth_constants(design, rigorous=True)
    parts: list[str] = []
    cells: list[str] = []
    if r.feasible:
        b = r.binding_rigorous
        parts.append(f"Constants exist for the design's gains ({r.solver}, {r.distinct_blocks} distinct block(s)): "
                     f"with them the rigorous rate is {num(r.kappa_rigorous)} (binding: "
                     f"{b.term if b else '—'}{f', agent {b.agent}' if b else ''}) and κ as printed {num(r.kappa)}.")
        cells = ["agent", "q", "a", "b", "π", "λ(P) min … max"]
        for c in r.constants:
            lam = np.linalg.eigvalsh(c.P) if c.P is not None else None
            cells += [str(c.agent), str(c.subsystem), num(c.a), num(c.b), num(c.pi),
                      "—" if lam is None else f"{num(lam[0], 4)} … {num(lam[-1], 4)}"]
        headline = (f"Constants exist for the design's gains: the rigorous rate is {num(r.kappa_rigorous)} with them "
                    "(constants per agent in the Synthesis section; `mascot synth --rigorous -o FILE` writes them).")
        return {"summary": " ".join(parts), "table": {"columns": 6, "cells": cells}, "headline": headline}
    cert = r.certificate
    parts.append(f"No constants P, a, b, π make the rigorous rate positive for the design's gains (best rate within "
                 f"the caps a ≤ {num(r.a_max)}, π ≤ {num(r.pi_max)}: {num(r.kappa_rigorous)}; solver {r.solver}).")
    if cert is not None:
        parts.append(f"Certificate ({cert.kind.replace('_', ' ')}): {cert.argument}")
        for it in cert.items:
            if "binding" in it:
                who = agent_list(list(it.get("agents", [])))
                parts.append(f"For agents {who}, subsystem {it.get('subsystem')}: {it['binding']}.")
            dual = it.get("dual")
            if dual:
                parts.append(f"The limiting LMI's optimal margin is {num(it.get('margin'))} < 0; its dual certificate "
                             f"Z (trace Z₁₁ = 1, λmin(Z) = {num(dual.get('Z_min_eig'), 3)}, λmin(W) = "
                             f"{num(dual.get('W_min_eig'), 3)}) bounds every admissible margin by "
                             f"{num(dual.get('robust_bound'))} (the JSON of `mascot synth --rigorous --json` holds Z "
                             "and the recipe to check it with numpy).")
    headline = (f"No constants P, a, b, π make the rigorous rate positive for these gains (best {num(r.kappa_rigorous)})"
                + (f"; certificate: {cert.kind.replace('_', ' ')}" if cert is not None else "") + ".")
    g = synth_gains(design, rigorous=True)
    if g.reachable and g.changes:
        parts.append(f"Gains that reach the rigorous rate {num(g.target)} (`mascot synth --gains --rigorous`: the "
                     "smallest change in the log-ratio norm within the caps):")
        cells = ["agents", "gain", "from", "to", "why"]
        for c in g.changes:
            cells += [agent_list(list(c.agents)), f"`{c.gain}`", str(c.old), str(c.new), c.why]
        headline += (" Proposed fix (`mascot synth --gains --rigorous`): "
                     + ", ".join(f"`{c.gain}` {c.old} → {c.new}" for c in g.changes)
                     + f" (agents {agent_list(sorted({a for c in g.changes for a in c.agents}))}) reaches the "
                       f"rigorous rate {num(g.target)}.")
    else:
        parts.append(f"No gain change within the caps makes the rigorous rate positive: {g.reason or '—'}.")
        headline += " No gain change within the caps makes the rigorous rate positive."
    out: dict[str, Any] = {"summary": " ".join(parts), "headline": headline}
    if cells:
        out["table"] = {"columns": 5, "cells": cells}
    return out
