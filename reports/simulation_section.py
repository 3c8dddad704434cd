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

from .mathfmt import num, num_column

__all__ = ["simulation_section", "planned_runs", "check_runs"]

_LABEL = {"outputs": "outputs yᵢ and the leader yᵈ (Fig. 3)",
          "tracking_error": "tracking errors yᵢ − yᵈ (Fig. 4)",
          "consensus_error": "consensus errors zᵢ¹ (Fig. 5)",
          "control_input": "control inputs uᵢ (Fig. 6)"}


def planned_runs(design, backend: str) -> list[tuple[str, bool, bool]]:
    """The section's runs, in order: (variant, observer, whether the run records the closed-loop states).

    On the C backend only the run the Lyapunov audit evaluates (the first, when the
    design schedules no faults) records its states; the python backend records them always.
    """
    variants = [design.agents[0].variant] + (["tracking"] if design.agents[0].variant == "as-printed" else [])
    return [(v, obs, backend != "c" or (k == 0 and obs and not design.faults))
            for k, v in enumerate(variants) for obs in (True, False)]


def check_runs(design, backend: str) -> None:
    """Refuse, before any work, a section whose runs would exceed the limits (:mod:`mascot.simulate.run_size`).

    Every run is counted as held at once (a conservative estimate: the section keeps two
    or three results at a time).
    """
    from mascot.simulate.run_size import check_runs as check
    from mascot.simulate.output_grid import output_step_for

    T, h = design.simulation.t_final, design.simulation.step
    check(design, T, h, output_step_for(T, h), [states for *_, states in planned_runs(design, backend)],
          hint="shorten [simulation] t_final, or run mascot report --no-simulate")


def simulation_section(design, work: Path, progress: Callable[[str, float, float], None] | None,
                       backend: str = "python", agents: list[int] | str | None = None) -> dict[str, Any]:
    """Run the section's simulations, draw its figures into ``work``; return the section's data.

    The design's own variant with and without the observer, and ``tracking`` too when
    that variant is ``as-printed``; fixed-step RK4 at the design's step on ``backend``
    (:func:`mascot.simulate.backends.simulate_design`). The Lyapunov audit of the first
    run is drawn to ``work / "lyapunov.png"``; on the C backend only that run records its
    states (the others: u, y, y^d, z¹, all the figures and tables read). ``agents`` (from
    :func:`mascot.simulate.agent_selection.parse_agents`) picks the agents the figures and the
    per-agent table show (default: :func:`~mascot.simulate.agent_selection.select_agents`).
    """
    from mascot.simulate.agent_selection import select_agents
    from mascot.simulate.backends import simulate_design
    from mascot.simulate.fault_run import phase_metrics
    from mascot.simulate.metrics import claims_audit, compute_metrics
    from mascot.simulate.output_grid import output_step_for
    from mascot.symbolic.closed_loop import build_closed_loop

    from .small_multiples import MODEL_LABELS, report_figures

    T, h = design.simulation.t_final, design.simulation.step
    plan = planned_runs(design, backend)
    variants = list(dict.fromkeys(v for v, *_ in plan))
    units = MODEL_LABELS.get(design.system.model or "", ((), "", ""))
    yu, uu = (f" ({units[1]})" if units[1] else ""), (f" ({units[2]})" if units[2] else "")
    rows: list[str] = ["variant", "observer", "agent", f"tracking error{yu}", "% of A",
                       f"consensus error{yu}", "% of A", f"peak |u|{uu}"]
    raw_rows: list[list] = []
    figures: list[dict[str, str]] = []
    claims_out: list[dict[str, Any]] = []
    summary: list[str] = []
    phase_rows: list[list[str]] = []
    lyap = None
    observer_notes: list[str] = []
    brief: list[str] = ["variant", "observer", "tracking error, % of A (max over agents)",
                        "consensus error, % of A (max over agents)"]
    unit = MODEL_LABELS.get(design.system.model or "", ((), "", ""))[1]
    for v_index, variant in enumerate(variants):
        runs = {}
        for obs in (True, False):
            loop = build_closed_loop(design, variant, observer=obs, network=True)
            label = f"{variant}, {'with' if obs else 'without'} observer"
            cb = (lambda t, lab=label: progress(lab, t, T)) if progress else None
            # the compiled simulator records the states only for the run the audit evaluates
            states = {"states": plan[2 * v_index + (0 if obs else 1)][2]} if backend == "c" else {}
            run = simulate_design(design, variant=variant, observer=obs, network=True, t_final=T, step=h,
                                  output_step=output_step_for(T, h), backend=backend, progress=cb, loop=loop,
                                  **states)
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
        bands = {}
        claims = claims_audit(met, met0, design.claims)
        for c in claims:
            key = {"tracking_error_percent": "tracking", "consensus_error_percent": "consensus",
                   "network_only_error_percent": "network_only"}[c.name]
            bands[key] = c.claimed / 100.0 * met.amplitude
        shown = select_agents(met.tracking_error_final, met.consensus_error_final, design.graph.pinning, agents)
        drawn = report_figures(sub, res, res0, model=design.system.model, bands=bands, window=met.window,
                               agents=[a.index for a in shown], metrics=met)
        N = len(design.agents)
        which = "" if len(shown) == N else (" Agents drawn: " + "; ".join(f"{a.index + 1} ({a.why})" for a in shown)
                                            + f" of {N}; the summary figure covers all.")
        captions = {
            "overview": f"Variant {variant}: outputs yᵢ and the leader yᵈ (Fig. 3, top) and control inputs uᵢ "
                        "on a log-time axis (Fig. 6, bottom; their motion is over within about 0.1 s).",
            "errors": f"Variant {variant}: tracking errors yᵢ − yᵈ (Fig. 4) and consensus errors zᵢ¹ (Fig. 5) per "
                      "component, the whole run on a log-time axis and the final window zoomed, with the claimed "
                      "bounds (dotted).",
            "observer": f"Variant {variant}: the observer's effect (Figs. 8–15), per agent the largest |with − "
                        "without| over the components of the tracking and the consensus error, log scale (on "
                        "linear axes the two runs overlap).",
            "agents_summary": f"Variant {variant}, all {N} agents: per sample the percentiles across agents (min–max, "
                              "10–90 %, median) of the largest |component| of yᵢ − yᵈ and zᵢ¹ with the worst agent, "
                              "and histograms of the final-window errors.",
        }
        captions = {k: v + (which if k != "agents_summary" else "") for k, v in captions.items()}
        for p in drawn["paths"]:
            figures.append({"name": f"sim{v_index}-{p.stem}", "file": f"{sub.name}/{p.name}",
                            "caption": captions[p.stem], "variant": variant})
        if drawn["observer"]:
            worst = max(drawn["observer"], key=lambda d: d["tracking"])
            observer_notes.append(
                f"Variant {variant}: with and without the observer the outputs differ by at most "
                f"{num(worst['tracking'], 3)} {unit} (agent {worst['agent']}; largest consensus-error difference "
                f"{num(max(d['consensus'] for d in drawn['observer']), 3)} {unit}).")
        if v_index == 0:
            final = {"variant": variant, "diverged": bool(res.diverged), "amplitude": float(met.amplitude),
                     "tracking": [float(x) for x in met.tracking_error_final],
                     "consensus": [float(x) for x in met.consensus_error_final]}
        brief += [variant, "on", num(met.tracking_error_percent, 4), num(met.consensus_error_percent, 4),
                  variant, "off", num(met0.tracking_error_percent, 4), num(met0.consensus_error_percent, 4)]
        for obs, (r, m) in ((True, runs[True]), (False, runs[False])):
            for i in (a.index for a in shown):  # the agents drawn, then the worst over all
                raw_rows.append([variant, "on" if obs else "off", str(i + 1), m.tracking_error_final[i],
                                 m.tracking_error_final_percent[i], m.consensus_error_final[i],
                                 m.consensus_error_final_percent[i], m.peak_input[i]])
            if len(shown) < len(design.agents):
                raw_rows.append([variant, "on" if obs else "off", "max, all", m.tracking_error_final.max(),
                                 m.tracking_error_final_percent.max(), m.consensus_error_final.max(),
                                 m.consensus_error_final_percent.max(), m.peak_input.max()])
        for c in claims:
            claims_out.append({"name": f"{c.name} ({variant})", "meaning": c.meaning, "claimed": num(c.claimed),
                               "computed": num(c.computed, 4), "agrees": bool(c.agrees), "kind": "bound"})
        state = "diverged" if res.diverged else f"{num(met.tracking_error_percent, 3)}\u00a0%"
        summary.append(f"{variant}: final tracking error {state} of the leader's amplitude"
                       f" (without the observer {num(met0.tracking_error_percent, 3)}\u00a0%)")
    columns = [num_column([r[k] for r in raw_rows], 4) if k >= 3 else [r[k] for r in raw_rows] for k in range(8)]
    cells = [columns[k][i] for i in range(len(raw_rows)) for k in range(8)]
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
        "final": final,  # the design's own variant with the observer: what the region certificate bounds
        "description": description,
        "metrics": {"columns": len(rows), "cells": rows + cells},
        "brief": {"columns": 4, "cells": brief},
        "observer_notes": " ".join(observer_notes),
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
