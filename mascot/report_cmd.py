"""The work behind ``mascot report``: check, simulate, draw, typeset one PDF.

For the report's simulation section the design's own variant is run with and without
the observer (Figs. 3-15 and the claims), and, when that variant is ``as-printed``,
the ``tracking`` variant too, so a reader sees both what the verbatim laws do and
what the one-symbol repair (z¹ for z¹ + ϖ) does. Runs use the design's horizon and
step with the fixed-step RK4 backend: CasADi (``backend="python"``) or the generated,
compiled simulator (``backend="c"``, :mod:`mascot.codegen.csim`). With the simulation
section, the "Generated code" section holds the validation figures of the generated C
(:func:`mascot.codegen_cmd.report_section`) when a C compiler is available. Each
``--sweep`` results file is summarised in the "Sweep" section
(:mod:`mascot.reports.sweep_section`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Callable

from .errors import DesignError
from .reports.mathfmt import num

__all__ = ["run_report", "BACKENDS"]

BACKENDS = ("python", "c")
_LABEL = {"outputs": "outputs yᵢ and the leader yᵈ (Fig. 3)",
          "tracking_error": "tracking errors yᵢ − yᵈ (Fig. 4)",
          "consensus_error": "consensus errors zᵢ¹ (Fig. 5)",
          "control_input": "control inputs uᵢ (Fig. 6)"}


def run_report(design_path: Path | None, out: Path | None, *, force: bool, simulate: bool, backend: str,
               progress: Callable[[str, float, float], None] | None = None,
               sweeps: Sequence[Path] = ()) -> tuple[Path, dict[str, Any]]:
    """Write the report; return (path, its data).

    Parameters
    ----------
    design_path : Path, optional
        The design file (None: the embedded paper example).
    out : Path, optional
        The PDF (default ``<design name>-report.pdf``).
    force : bool
        Overwrite an existing PDF.
    simulate : bool
        Run the simulation (and generated-code) sections.
    backend : str
        Simulation backend, one of :data:`BACKENDS`.
    progress : callable(label, t, t_final), optional
        Called as the simulations advance.
    sweeps : sequence of Path
        Sweep results files (``mascot sweep -o``), each summarised in the Sweep section.
        They are read and checked before anything runs.

    Raises
    ------
    DesignError
        On bad input (``--sweep`` for a results file that is missing or not one).
    """
    from .loader import load_design
    from .reports.build import build_report
    from .reports.sweep_section import read_results, sweep_section
    from .simulate_cmd import sanitise

    if backend not in BACKENDS:
        raise DesignError(
            f"unknown backend {backend!r}, expected one of {', '.join(BACKENDS)}", key="--backend")
    design = load_design(design_path)
    if design.faults and backend != "python":
        raise DesignError("the design schedules [[faults]], which only the python backend simulates", key="--backend")
    text = design.text
    out = Path(out) if out is not None else Path(f"{sanitise(design.name)}-report.pdf")
    if out.exists() and not force:
        raise DesignError(f"{out} exists; use --force to overwrite it", key="--output")
    tables = [read_results(p) for p in sweeps]  # bad --sweep input fails before the simulations run
    from .codegen_cmd import report_section

    sim = (lambda work: _simulation_section(design, work, progress, backend)) if simulate else None
    gen = (lambda work: report_section(design)) if simulate else None
    from .reports.synthesis_section import synthesis_section

    data = build_report(design, text, out, force=force, simulation=sim, codegen=gen,
                        synthesis=lambda work: synthesis_section(design),
                        sweeps=[lambda work, t=t, i=i: sweep_section(t, work, i) for i, t in enumerate(tables, 1)])
    return out, data


def _simulation_section(design, work: Path, progress, backend: str = "python") -> dict[str, Any]:
    from .metrics import claims_audit, compute_metrics
    from .reports.figures import write_figures
    from .simulate_cmd import output_step_for
    from .simulation import simulate
    from .symbolic.closed_loop import build_closed_loop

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
            if backend == "c":
                from .codegen.csim import simulate_c

                res = simulate_c(design, T, h, variant=variant, observer=obs, network=True,
                                 output_step=output_step_for(T, h), progress=cb, loop=loop)
            elif design.faults:
                from .fault_run import phase_metrics, simulate_with_faults

                _, res, phases = simulate_with_faults(design, variant, observer=obs, network=True, t_final=T, step=h,
                                                      output_step=output_step_for(T, h), progress=cb)
                if obs:
                    phase_rows += [[variant, f"{num(a)}–{num(b)} s", num(p['metrics']['tracking_error_percent'], 4),
                                    num(p['metrics']['consensus_error_percent'], 4)]
                                   for p, (a, b) in zip(phase_metrics(res, phases), phases)]
            else:
                res = simulate(loop, T, h, output_step=output_step_for(T, h), progress=cb)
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
    from .lyapunov_audit import run_audit
    from .reports.lyapunov_figure import draw_lyapunov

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
