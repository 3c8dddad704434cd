"""The report's simulation section: the runs, their figures, metrics, claims and the Lyapunov audit.

The design's own variant is run with and without the observer (Figs. 3-15 and the
claims), and, when that variant is ``as-printed``, the ``tracking`` variant too, so a
reader sees both what the verbatim laws do and what the one-symbol repair (z¹ for
z¹ + ϖ) does.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from .mathfmt import num

__all__ = ["simulation_section"]

_LABEL = {"outputs": "outputs yᵢ and the leader yᵈ (Fig. 3)",
          "tracking_error": "tracking errors yᵢ − yᵈ (Fig. 4)",
          "consensus_error": "consensus errors zᵢ¹ (Fig. 5)",
          "control_input": "control inputs uᵢ (Fig. 6)"}


def simulation_section(design, work: Path, progress: Callable[[str, float, float], None] | None,
                       backend: str = "python") -> dict[str, Any]:
    """Run the section's simulations, draw its figures into ``work``; return the section's data.

    The design's own variant with and without the observer, and ``tracking`` too when
    that variant is ``as-printed``; fixed-step RK4 at the design's step on ``backend``
    (:func:`mascot.simulate.backends.simulate_design`). The Lyapunov audit of the first
    run is drawn to ``work / "lyapunov.png"``.
    """
    from mascot.simulate.backends import simulate_design
    from mascot.simulate.fault_run import phase_metrics
    from mascot.simulate.metrics import claims_audit, compute_metrics
    from mascot.simulate.sampling import output_step_for
    from mascot.symbolic.closed_loop import build_closed_loop

    from .figures import write_figures

    T, h = design.simulation.t_final, design.simulation.step
    variants = [design.agents[0].variant]
    if variants[0] == "as-printed":
        variants.append("tracking")
    rows: list[str] = ["variant", "observer", "agent", "tracking error (max, final window)", "% of A",
                       "consensus error", "% of A", "peak |u|"]
    cells: list[str] = []
    figures: list[dict[str, str]] = []
    claims_out: list[dict[str, Any]] = []
    summary: list[str] = []
    phase_rows: list[list[str]] = []
    lyap = None
    for v_index, variant in enumerate(variants):
        runs = {}
        for obs in (True, False):
            loop = build_closed_loop(design, variant, observer=obs, network=True)
            label = f"{variant}, {'with' if obs else 'without'} observer"
            cb = (lambda t, lab=label: progress(lab, t, T)) if progress else None
            run = simulate_design(design, variant=variant, observer=obs, network=True, t_final=T, step=h,
                                  output_step=output_step_for(T, h), backend=backend, progress=cb, loop=loop)
            res = run.result
            if run.phases is not None and obs:
                phase_rows += [[variant, f"{num(a)}–{num(b)} s", num(p['metrics']['tracking_error_percent'], 4),
                                num(p['metrics']['consensus_error_percent'], 4)]
                               for p, (a, b) in zip(phase_metrics(res, run.phases), run.phases)]
            runs[obs] = (res, compute_metrics(res))
        (res, met), (res0, met0) = runs[True], runs[False]
        if v_index == 0 and not design.faults:
            lyap = _lyapunov(design, build_closed_loop(design, variant, observer=True, network=True), res, work)
        sub = work / f"sim{v_index}"
        sub.mkdir()
        title = f"{design.name}, variant {variant}"
        bands = {}
        claims = claims_audit(met, met0, design.claims)
        for c in claims:
            key = {"tracking_error_percent": "tracking", "consensus_error_percent": "consensus",
                   "network_only_error_percent": "network_only"}[c.name]
            bands[key] = c.claimed / 100.0 * met.amplitude
        per_agent = len(design.agents) <= 12  # beyond that, no per-agent comparison figures (2 per agent)
        paths = write_figures(sub, res, title=title, comparison=res0 if per_agent else None,
                              model=design.system.model, bands=bands, window=met.window)
        for p in paths:
            stem = p.stem
            name = f"sim{v_index}-{stem}"
            if stem in _LABEL:
                caption = f"Variant {variant}: {_LABEL[stem]}."
            elif stem.startswith("compare_tracking_agent"):
                caption = (f"Variant {variant}, agent {stem.rsplit('agent', 1)[1]}: tracking error with (solid) and "
                           "without (dashed) the observer (Figs. 8–11).")
            else:
                caption = (f"Variant {variant}, agent {stem.rsplit('agent', 1)[1]}: consensus error with (solid) and "
                           "without (dashed) the observer (Figs. 12–15).")
            figures.append({"name": name, "file": f"{sub.name}/{p.name}", "caption": caption})
        for obs, (r, m) in ((True, runs[True]), (False, runs[False])):
            for i in range(min(len(design.agents), 12)):  # the first 12 agents, then the worst over all
                cells += [variant, "on" if obs else "off", str(i + 1), num(m.tracking_error_final[i], 4),
                          num(m.tracking_error_final_percent[i], 4), num(m.consensus_error_final[i], 4),
                          num(m.consensus_error_final_percent[i], 4), num(m.peak_input[i], 4)]
            if len(design.agents) > 12:
                cells += [variant, "on" if obs else "off", "max, all", num(m.tracking_error_final.max(), 4),
                          num(m.tracking_error_final_percent.max(), 4), num(m.consensus_error_final.max(), 4),
                          num(m.consensus_error_final_percent.max(), 4), num(m.peak_input.max(), 4)]
        for c in claims:
            claims_out.append({"name": f"{c.name} ({variant})", "meaning": c.meaning, "claimed": num(c.claimed),
                               "computed": num(c.computed, 4), "agrees": bool(c.agrees), "kind": "bound"})
        state = "diverged" if res.diverged else f"{num(met.tracking_error_percent, 3)} %"
        summary.append(f"{variant}: final tracking error {state} of the leader's amplitude"
                       f" (without the observer {num(met0.tracking_error_percent, 3)} %)")
    A = num(compute_metrics(res).amplitude, 4)
    description = (
        f"Fixed-step RK4 ({'compiled C, generated by mascot codegen' if backend == 'c' else 'CasADi'}), step {num(h)} s, horizon {num(T)} s, samples every "
        f"{num(output_step_for(T, h))} s. Final-window metrics: the largest |component| over the last 25 % of the "
        f"horizon; percent of the leader's amplitude A = {A}. Variants: as-printed uses the laws verbatim "
        "(z¹ + ϖ in (36), (37), (45)); tracking uses z¹ in their place. 'observer off' sets D̂ = 0."
        + (" The design schedules faults: the runs go through them phase by phase (the table below gives the "
           "final-window metrics of each phase, with the observer); the Lyapunov audit is left out, since (68) and "
           "(77) describe the fault-free loop." if design.faults else ""))
    return {
        "summary": "Simulation (" + "; ".join(summary) + ").",
        "description": description,
        "metrics": {"columns": len(rows), "cells": rows + cells},
        "figures": figures,
        "claims": claims_out,
        "lyapunov": lyap,
        "phases": None if not phase_rows else {
            "columns": 4, "cells": ["variant", "phase", "tracking error, % of A", "consensus error, % of A"]
            + [c for row in phase_rows for c in row]},
    }


def _lyapunov(design, loop, res, work: Path) -> dict[str, Any]:
    """The Lyapunov audit of the first run: its figure and a paragraph."""
    from mascot.simulate.lyapunov_audit import run_audit

    from .lyapunov_figure import draw_lyapunov

    audit = run_audit(design, loop, res.t, res.w)
    draw_lyapunov(audit, work / "lyapunov.png", f"{design.name}, variant {loop.variant}: V of (68) and (77)")
    spacing = num(float(res.t[1] - res.t[0]), 3) if res.t.size > 1 else "—"
    parts = [f"Along the run with the observer (variant {loop.variant}), evaluated on its {res.t.size} samples "
             f"(every {spacing} s; V̇ by automatic differentiation), V of (68) goes from {num(audit.V[0])} "
             f"to {num(audit.V[-1])}."]
    for c in audit.checks:
        kind = "printed κ" if c.label == "printed" else "rigorous rate"
        held = "holds at every sample" if c.holds else (
            f"is violated on {num(100 * c.fraction, 3)} % of the samples (first at t = {num(c.intervals[0][0], 4)} s)")
        parts.append(f"With the {kind} {num(c.kappa)} and M = {num(c.M)}{'' if c.M_known else ' (unknown, so 0)'}, "
                     f"V̇ ≤ −κV + M {held}; the smallest M for which it holds along this run is {num(c.M_required, 4)}.")
    parts += list(audit.notes)
    return {"text": " ".join(parts), "file": "lyapunov.png"}
