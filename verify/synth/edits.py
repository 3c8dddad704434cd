"""The gain changes of :mod:`.gains` as design-file edits (:class:`GainChange`, :func:`build_edits`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mascot.design.resolved import Design
from mascot.design.writer import Edit, per_q, toml_gain

from .poles import coefficients

__all__ = ["GainChange", "build_edits"]


@dataclass(frozen=True)
class GainChange:
    """One changed gain: key path, old and new values (design-file form), the reason."""

    agents: tuple[int, ...]
    gain: str
    old: object
    new: object
    why: str


def _g(x: float) -> str:
    return f"{x:.6g}"


def _changed(old, new) -> bool:
    return not np.array_equal(np.asarray(old, dtype=float), np.asarray(new, dtype=float))


def build_edits(design: Design, fixed, plans, searches, target: float, rigorous: bool = False):
    """Per-agent new values -> (list of GainChange, list of Edit); ``rigorous`` words the reasons for that rate."""
    from .design_blocks import blocks_of

    vals: dict[tuple[str, str], dict[int, object]] = {}
    dirty: set[tuple[str, str]] = set()
    notes: dict[tuple, list[int]] = {}

    def put(sec, key, i, value, changed, label=None, old=None, why=""):
        vals.setdefault((sec, key), {})[i] = value
        if changed:
            dirty.add((sec, key))
            notes.setdefault((label or f"{sec}.{key}", repr(old), repr(value), why), []).append(i)

    for ag in design.agents:
        i = ag.index
        k, C, U = fixed[i]
        put("controller", "k", i, k, k != ag.k, "controller.k", ag.k, f"κ ≤ k_i: raised to the target {_g(target)}")
        whyC = (["consensus rate 2[λ_min(C^1) − (λ̄^1 + 1)/2]/λ_max(Δ) ≥ κ"]
                + [f"rigorous rate of q = {q} ≥ κ" for q in range(2, len(C) + 1)]) if rigorous else (
            ["C1: λ_min(C^1) ≥ (k_i/2)λ_max(Δ) + (λ̄^1 + 1)/2"] + [f"term of q = {q} ≥ κ" for q in range(2, len(C) + 1)])
        put("controller", "C", i, [toml_gain(c) for c in C], any(_changed(a, b) for a, b in zip(C, ag.C)),
            "controller.C", [toml_gain(c) for c in ag.C], "; ".join(w for w, a, b in zip(whyC, C, ag.C) if _changed(a, b)))
        if ag.Upsilon:
            put("controller", "filter_time_constants", i, [toml_gain(u) for u in U],
                any(_changed(a, b) for a, b in zip(U, ag.Upsilon)), None, [toml_gain(u) for u in ag.Upsilon],
                f"rigorous filter rate ≥ κ = {_g(target)} (with the coupling of theorem1 item 5)" if rigorous else
                f"filter term λ_min(Υ⁻¹) − 1 ≥ κ = {_g(target)}")
        obs_g = {q: list(g) for q, g in (ag.observer.gains.items() if ag.observer else [])}
        gam = dict(ag.network.learning_gain) if ag.network else {}
        lea = dict(ag.network.leakage) if ag.network else {}
        why_q = {}
        for q, blk in blocks_of(ag):
            sub, cost, poles, lam, sig = plans[blk.key()]
            m = design.system.dim
            words = (f"q = {q}: the rigorous observer and network rates (S − κP ⪰ 0, "
                     f"2[λ(λ_min(Γ⁻¹) − λ_max(Γ⁻¹)/(2π)) − b s] ≥ κ) at κ = {_g(target)} need "
                     f"{', '.join(sub) or 'nothing'} (log-ratio norm {_g(cost)})") if rigorous else (
                f"q = {q}: (λe − κ)(φ*(K)/(1/2 + κ) − 1/a_max) ≥ s at κ = {_g(target)} needs "
                f"{', '.join(sub)} (log-ratio norm {_g(cost)})")
            if "poles" in sub:
                obs_g[q] = [float(f"{c:.12g}") * np.eye(m) for c in coefficients(poles)]
                why_q[("observer", q)] = words + f"; observer poles −{', −'.join(_g(p) for p in poles)}"
            if "leakage" in sub:
                lea[q] = float(lam)
                why_q[("leakage", q)] = words
            if "learning_gain" in sub:
                gam[q] = gam[q] * sig
                why_q[("learning_gain", q)] = words
        if ag.observer:
            new = [[toml_gain(k) for k in obs_g[q]] for q in ag.observer.subsystems]
            old = [[toml_gain(k) for k in ag.observer.gains[q]] for q in ag.observer.subsystems]
            put("observer", "gains", i, new, new != old, None, old,
                "; ".join(v for (w, _), v in why_q.items() if w == "observer"))
        if ag.network:
            for key, table, oldt in (("learning_gain", gam, ag.network.learning_gain), ("leakage", lea, ag.network.leakage)):
                new = per_q({q: toml_gain(v) if key == "learning_gain" else float(v) for q, v in table.items()})
                old = per_q({q: toml_gain(v) if key == "learning_gain" else float(v) for q, v in oldt.items()})
                put("network", key, i, new, new != old, None, old,
                    "; ".join(v for (w, _), v in why_q.items() if w == key))
    changes = [GainChange(tuple(ag), label, eval_repr(o), eval_repr(n), why)
               for (label, o, n, why), ag in notes.items()]
    edits = [Edit(sec, key, vals[(sec, key)], "") for sec, key in vals if (sec, key) in dirty]
    return changes, edits


def eval_repr(text: str):
    """Back from the repr used as a grouping key (numbers, lists, dicts of them)."""
    import ast

    return ast.literal_eval(text)
