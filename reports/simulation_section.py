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

from .figure_jobs import draw_here
from .mathfmt import num, num_column, sentence

__all__ = ["simulation_section", "planned_runs", "check_runs", "diverged_text"]


def diverged_text(res) -> str:
    """"diverged at t = … s (agent i, signal[k])" for a run that diverged: what stands where its numbers would."""
    from mascot.simulate.simulation import diverged_state

    where = diverged_state(res.message)
    at = "" if res.diverged_at is None else f" at t = {num(res.diverged_at, 3)}\u00a0s"
    return f"diverged{at}" + (f" ({where})" if where else "")

_LABEL = {"outputs": "outputs yᵢ and the leader yᵈ (Fig. 3)",
          "tracking_error": "tracking errors yᵢ − yᵈ (Fig. 4)",
          "consensus_error": "consensus errors zᵢ¹ (Fig. 5)",
          "control_input": "control inputs uᵢ (Fig. 6)"}


#: How the section names the integrator of ``--method`` (docs/codegen.md, docs/simulation.md).
_METHOD_NAMES = {"rk45": "Dormand–Prince 5(4)", "rodas5p": "Rodas5P (Rosenbrock, sparse Jacobian)",
                 "auto": "Dormand–Prince 5(4) while not stiff, Rodas5P while stiff",
                 "vern6": "Verner's 6(5) pair", "cvodes": "CVODES (SUNDIALS, via CasADi)",
                 "bdf": "scipy's BDF"}


def planned_runs(design, backend: str) -> list[tuple[str, bool, bool]]:
    """The section's runs, in order: (variant, observer, whether the run records the closed-loop states at every sample).

    On the C backend no run does: the run the Lyapunov audit evaluates (the first, when the
    design schedules no faults) records w only at the audit's samples (:func:`audited_run`,
    ``simulate_c(states_every=...)``: a few MB, not counted), and every run its signals; the
    python backend records every state always.
    """
    variants = [design.agents[0].variant] + (["tracking"] if design.agents[0].variant == "as-printed" else [])
    return [(v, obs, backend != "c") for v in variants for obs in (True, False)]


def audited_run(design, k: int, observer: bool) -> bool:
    """Whether run ``k`` of the section's variants (0: the design's own), with or without the observer, is audited."""
    return k == 0 and observer and not design.faults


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
                       backend: str = "python", agents: list[int] | str | None = None,
                       method: str = "rk4", draw: Callable[..., Callable[[], Any]] | None = None,
                       check=None) -> dict[str, Any]:
    """Run the section's simulations, draw its figures into ``work``; return the section's data.

    The design's own variant with and without the observer, and ``tracking`` too when
    that variant is ``as-printed``; fixed-step RK4 at the design's step on ``backend``
    (:func:`mascot.simulate.backends.simulate_design`), or ``method`` (an adaptive one of the
    backend, at its default tolerances). The Lyapunov audit of the first
    run is drawn to ``work / "lyapunov.png"``; on the C backend only that run records its
    states (the others: u, y, y^d, z¹, all the figures and tables read), and the next variant's runs are
    started before this variant's audit and figures (:func:`_start_ahead`). ``agents`` (from
    :func:`mascot.simulate.agent_selection.parse_agents`) picks the agents the figures and the
    per-agent table show (default: :func:`~mascot.simulate.agent_selection.select_agents`). ``draw``:
    ``draw(function, *args, **kwargs)`` takes a figure job and returns a function that gives its result
    (``mascot report`` passes its figure process's :meth:`~mascot.figure_process.FigureProcess.offer`, so the
    figures are drawn while the audit runs, and this process draws those the figure process has not begun
    when the section ends: the section asks for the results from the last job back); default here, at once.
    ``check``: the :class:`~mascot.verify.check.CheckReport` of ``design`` when the caller has it (the audit of
    a run of the design as it is reuses it: 2.7 s for the 1000-agent ring).
    """
    from mascot.simulate.agent_selection import select_agents
    from mascot.simulate.backends import simulate_design
    from mascot.simulate.fault_run import phase_metrics
    from mascot.simulate.metrics import claims_audit, compute_metrics
    from mascot.simulate.output_grid import output_step_for
    from mascot.simulate.simulation import TOLERANCES
    from mascot.symbolic.closed_loop import build_closed_loop

    from mascot.simulate.figure_samples import figure_samples

    from .small_multiples import EARLY_SAMPLES, LOG_START_STEPS, MODEL_LABELS

    draw = draw or draw_here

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
    dt = output_step_for(T, h)
    dense = not design.faults and dt > h and T >= EARLY_SAMPLES * dt  # the early transient re-run at every step
    # without an observer in the design there is nothing to switch off: one run per variant, "none" in the tables
    has_observer = design.has_observer
    switches = (True, False) if has_observer else (True,)
    ahead: dict[bool, Any] = {}  # the next variant's compiled runs, started before this one's audit and figures
    pending: list[tuple] = []  # per variant, what its figures' entries need, and the wait for its drawing
    takes: list[Callable[[], Any]] = []  # every figure job's wait, in the order the jobs were given to ``draw``
    try:
        for v_index, variant in enumerate(variants):
            runs, early = {}, {}
            loops = {obs: build_closed_loop(design, variant, observer=obs, network=True) for obs in switches}
            prepared = None  # the audit's Functions, built while the audited run ends (prepare_audit)
            order = switches
            if backend == "c" and not design.faults and has_observer and False not in ahead:  # the two runs at once
                _start_ahead(design, variant, v_index, switches, plan, T, h, dt, method, ahead, loops)
                if True in ahead and False in ahead:  # the run without the observer ends first (it has fewer states)
                    order = (False, True)
            for obs in order:
                loop = loops[obs]
                label = f"{variant}, {'with' if obs else 'without'} observer"
                cb = (lambda t, lab=label: progress(lab, t, T)) if progress else None
                # the compiled simulator records the signals, and w only at the samples the audit evaluates
                states = {}
                if backend == "c":
                    states["states"] = plan[2 * v_index + (0 if obs else 1)][2]
                    if audited_run(design, v_index, obs):
                        from mascot.simulate.lyapunov_audit import planned_stride

                        states["states_every"] = planned_stride(T, h, dt, loop.size)
                    if obs in ahead:
                        states["project"], states["started"] = ahead.pop(obs)
                    elif ahead:  # another of the section's runs goes on meanwhile: one core each
                        states["threads"] = 1
                if cb is not None:
                    cb(0.0)  # the run's phase opens now (a compiled run reports its first progress a while later)
                run = simulate_design(design, variant=variant, observer=obs, network=True, t_final=T, step=h,
                                      output_step=dt, backend=backend, method=method, progress=cb, loop=loop,
                                      **states)
                res = run.result
                if dense and not res.diverged:  # the first EARLY_SAMPLES output steps at every integration step
                    early[obs] = simulate_design(design, variant=variant, observer=obs, network=True,
                                                 t_final=EARLY_SAMPLES * dt, step=h, output_step=h, backend=backend,
                                                 method=method, loop=loop,
                                                 **({"states": False} if backend == "c" else {})).result
                if run.phases is not None and obs:
                    phase_rows += [[variant, f"{num(a)}–{num(b)} s", num(p['metrics']['tracking_error_percent'], 4),
                                    num(p['metrics']['consensus_error_percent'], 4)]
                                   for p, (a, b) in zip(phase_metrics(res, run.phases), run.phases)]
                runs[obs] = (res, compute_metrics(res))
                if not obs and True in ahead and audited_run(design, v_index, True):
                    # the audited run goes on: build what its audit needs on the core the run without it has left,
                    # V and V̇ first, then (if it still runs) their SX Function; once it has ended its figures come
                    # first (the 1000-agent ring: 4.8 s and 6.0 s; its run without the observer ends about 11 % sooner)
                    from mascot.simulate.lyapunov_audit import prepare_audit

                    prepared = prepare_audit(design, loops[True], _own_check(design, loops[True], check),
                                             evaluator=False)
                    if ahead[True][1].running():
                        prepared = prepared.complete()
            if not has_observer:  # the run is its own "without the observer" (the network-only claim reads it)
                runs[False] = runs[True]
            if backend == "c" and not design.faults and v_index + 1 < len(variants):
                _start_ahead(design, variants[v_index + 1], v_index + 1, switches, plan, T, h, dt, method, ahead)
            (res, met), (res0, met0) = runs[True], runs[False]
            sub = work / f"sim{v_index}"
            sub.mkdir()
            bands = {}
            claims = claims_audit(met, met0, design.claims)
            for c in claims:
                key = {"tracking_error_percent": "tracking", "consensus_error_percent": "consensus",
                       "network_only_error_percent": "network_only"}[c.name]
                bands[key] = c.claimed / 100.0 * met.amplitude
            shown = select_agents(met.tracking_error_final, met.consensus_error_final, design.graph.pinning, agents)
            # the figures' samples (the drawn agents, the summary's bands: small), drawn by ``draw`` (the report's
            # figure process) while the audit runs here
            samples = figure_samples(res, [a.index for a in shown], met)
            drawn = _figure_jobs(draw, sub, samples, figure_samples(res0, samples.agents) if has_observer else None,
                                 figure_samples(early[True], samples.agents) if True in early else None,
                                 design.system.model, bands, met, [a.index for a in shown], len(design.agents))
            takes += drawn
            if v_index == 0 and not design.faults:
                lyap, lyap_drawn = _lyapunov(design, loops[True], res, work, draw,  # the loop the run simulated
                                             prepared or _own_check(design, loops[True], check))
                takes.append(lyap_drawn)
            N = len(design.agents)
            which = "" if len(shown) == N else (" Agents drawn: " + "; ".join(f"{a.index + 1} ({a.why})" for a in shown)
                                                + f" of {N}; the summary figure covers all.")
            ended = (f" The run {diverged_text(res)}; the curves end there." if res.diverged else "")
            logs = ""
            if True in early:  # small_multiples draws the log-time axes from it up to EARLY_SAMPLES output steps
                every = (f"sampled at every integration step ({num(h, 3)}\u00a0s)" if method == "rk4" else
                         f"sampled every {num(h, 3)}\u00a0s (the design's step)")
                logs = (f" On the log-time axes the first {num(EARLY_SAMPLES * dt, 3)}\u00a0s come from a second run "
                        f"{every}, from t = {num(LOG_START_STEPS * h, 3)}\u00a0s.")
            elif res.t.size >= 100 * LOG_START_STEPS:
                logs = (f" Log-time axes start at t = {num(LOG_START_STEPS * float(res.t[1] - res.t[0]), 3)}\u00a0s "
                        f"(sample {LOG_START_STEPS}), where the samples are dense enough to draw.")
            captions = {
                "overview": f"Variant {variant}: outputs yᵢ and the leader yᵈ (top; the paper's Fig. 3) and control "
                            "inputs uᵢ on a log-time axis (bottom; the paper's Fig. 6)."
                            + logs + ended,
                "errors": f"Variant {variant}: tracking errors yᵢ − yᵈ (the paper's Fig. 4) and consensus errors zᵢ¹ "
                          "(its Fig. 5) per component, the whole run on a log-time axis and the final window zoomed, "
                          "with the claimed bounds as shaded bands." + logs + ended,
                "observer": f"Variant {variant}: the observer's effect (the paper's Figs. 8–15), per agent the largest "
                            "|with − without| over the components of the tracking and the consensus error, log scale "
                            "(on linear axes the two runs overlap)." + ended,
                "agents_summary": f"Variant {variant}, all {N} agents: per sample the percentiles across agents (min–max, "
                                  "10–90 %, median) of the largest |component| of yᵢ − yᵈ and zᵢ¹ with the worst agent, "
                                  "and histograms of the final-window errors.",
            }
            captions = {k: v + (which if k != "agents_summary" else "") for k, v in captions.items()}
            pending.append((v_index, variant, sub, captions, drawn))
            if v_index == 0:
                final = {"variant": variant, "diverged": bool(res.diverged), "amplitude": float(met.amplitude),
                         "tracking": [float(x) for x in met.tracking_error_final],
                         "consensus": [float(x) for x in met.consensus_error_final]}
            for r_, m_, o_ in ((res, met, "on"), (res0, met0, "off")) if has_observer else ((res, met, "none"),):
                brief += [variant, o_] + ([diverged_text(r_)] * 2 if r_.diverged else
                                          [num(m_.tracking_error_percent, 4), num(m_.consensus_error_percent, 4)])
            for obs in switches:
                r, m = runs[obs]
                state = ("on" if obs else "off") if has_observer else "none"
                gone = "diverged" if r.diverged else None  # a diverged run has no final window (the brief table says where)
                for i in (a.index for a in shown):  # the agents drawn, then the worst over all
                    raw_rows.append([variant, state, str(i + 1)] + ([gone] * 4 if gone else [
                        m.tracking_error_final[i], m.tracking_error_final_percent[i], m.consensus_error_final[i],
                        m.consensus_error_final_percent[i]]) + [m.peak_input[i]])
                if len(shown) < len(design.agents):
                    raw_rows.append([variant, state, "max, all"] + ([gone] * 4 if gone else [
                        m.tracking_error_final.max(), m.tracking_error_final_percent.max(),
                        m.consensus_error_final.max(), m.consensus_error_final_percent.max()]) + [m.peak_input.max()])
            for c in claims:
                run_of = res0 if c.name == "network_only_error_percent" else res  # the run the claim is about
                claims_out.append({"name": f"{c.name} ({variant})", "meaning": c.meaning, "claimed": num(c.claimed),
                                   "computed": diverged_text(run_of) if run_of.diverged else num(c.computed, 4),
                                   "agrees": bool(c.agrees) and not run_of.diverged, "kind": "bound"})

            def ending(r_, m_) -> str:
                return diverged_text(r_) if r_.diverged else f"{num(m_.tracking_error_percent, 3)}\u00a0%"

            summary.append(f"{variant}: " + (f"the run {diverged_text(res)}" if res.diverged else
                                             f"final tracking error {ending(res, met)} of the leader's amplitude")
                           + (f" (without the observer: {ending(res0, met0)})" if has_observer else ""))
    finally:
        for _, handle in ahead.values():  # started and never waited for (an error, a Ctrl-C)
            handle.close()
    for take in reversed(takes):  # every figure is in ``work`` before the section returns; see FigureProcess.offer
        take()
    for v_index, variant, sub, captions, drawn in pending:
        parts = [take() for take in drawn]
        drawn = {"paths": [p for part in parts for p in part["paths"]],
                 "observer": [d for part in parts for d in part["observer"]]}
        for p in drawn["paths"]:
            figures.append({"name": f"sim{v_index}-{p.stem}", "file": f"{sub.name}/{p.name}",
                            "caption": captions[p.stem], "variant": variant})
        if drawn["observer"]:
            worst = max(drawn["observer"], key=lambda d: d["tracking"])
            u_ = f"\u00a0{unit}" if unit else ""
            observer_notes.append(
                f"Variant {variant}: with and without the observer the outputs differ by at most "
                f"{num(worst['tracking'], 3)}{u_} (agent {worst['agent']}; the largest consensus-error difference is "
                f"{num(max(d['consensus'] for d in drawn['observer']), 3)}{u_}).")
    # one notation per quantity: the two errors share theirs, and so do the two "% of A" columns
    columns = [[r[k] for r in raw_rows] for k in range(8)]
    for ks in ((3, 5), (4, 6), (7,)):
        joint = _column([v for k in ks for v in columns[k]])
        for n, k in enumerate(ks):
            columns[k] = joint[n * len(raw_rows):(n + 1) * len(raw_rows)]
    cells = [columns[k][i] for i in range(len(raw_rows)) for k in range(8)]
    A = num(compute_metrics(res).amplitude, 4)
    where = 'compiled C, generated by mascot codegen' if backend == 'c' else 'CasADi'
    integrator = (f"Fixed-step RK4 ({where}), step {num(h)} s" if method == "rk4" else
                  f"{_METHOD_NAMES.get(method, method)} ({where}; adaptive steps, rtol {num(TOLERANCES['rtol'])}, "
                  f"atol {num(TOLERANCES['atol'])}; the step {num(h)} s sets the early samples)")
    description = (
        f"{integrator}, horizon {num(T)} s, samples every "
        f"{num(dt)} s. Final-window metrics: the largest |component| over the last 25 % of the "
        f"horizon; percent of the leader's amplitude A = {A}. Variants: as-printed uses the laws verbatim "
        "(z¹ + ϖ in (36), (37), (45)); tracking uses z¹ in their place. "
        + ("“Observer off” sets D̂ = 0." if has_observer else "The design has no observer: one run per variant.")
        + (" The design schedules faults: the runs go through them phase by phase (the table below gives the "
           "final-window metrics of each phase, with the observer); the Lyapunov audit is left out, since (68) and "
           "(77) describe the fault-free loop." if design.faults else ""))
    return {
        "summary": "; ".join(summary) + ".",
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


def _figure_jobs(draw: Callable, sub: Path, samples, comparison, early, model, bands: dict, met, agents: list[int],
                 N: int) -> list[Callable[[], Any]]:
    """One :func:`~.small_multiples.report_figures` job per figure of a variant, each with only what it draws, given to
    ``draw`` in print order; their waits."""
    from .small_multiples import report_figures

    common = {"model": model, "bands": bands, "window": met.window, "agents": agents}
    jobs = [(("overview",), None, early, None), (("errors",), None, early, None)]  # both read the early transient
    if comparison is not None:
        jobs.append((("observer",), comparison, None, None))
    if len(agents) < N:
        jobs.append((("agents_summary",), None, None, met))
    return [draw(report_figures, sub, samples, comp, early=e, metrics=m, only=names, **common)
            for names, comp, e, m in jobs]


def _start_ahead(design, variant: str, v_index: int, observers, plan, T: float, h: float, dt: float, method: str,
                 ahead: dict, loops: dict | None = None) -> None:
    """Start compiled runs of the section now, one thread each (they share the machine with this process's work
    and with each other): ``variant``'s runs with each of ``observers``; the audited one only with ``loops`` (its
    loop gives the stride of the states it records for the audit); ``ahead[observer]`` = (project, started run).

    Two uses: the next variant's runs before this one's audit and figures, and a variant's two runs side by side
    (the section then finishes the one without the observer first and builds the audit's Functions while the
    audited one ends).

    Measured on the paper example (2 cores, load about 1.1, warm, three runs each): ``mascot report`` 8.9-9.3 s
    against 9.8-9.9 s with the tracking runs after the audit and figures of as-printed (session 11); with the run
    without the observer beside the one with it too, 8.83-8.97 s against 9.09-9.47 s (session 12, alternated).
    """
    from mascot.simulate.backends import start_compiled
    from mascot.simulate.compiled.build_cache import cached_build

    for obs in observers:
        every = None
        if audited_run(design, v_index, obs):  # it records w at the audit's samples: their stride from its loop
            if loops is None or obs not in loops:
                continue
            from mascot.simulate.lyapunov_audit import planned_stride

            every = planned_stride(T, h, dt, loops[obs].size)
        project = cached_build(design, variant=variant, observer=obs, network=True)
        states = plan[2 * v_index + (0 if obs else 1)][2]
        ahead[obs] = (project, start_compiled(design, T, h, project=project, output_step=dt, method=method,
                                              states=states, states_every=every))


def _column(values: list) -> list[str]:
    """One column of the per-agent table: numbers in one notation (:func:`.mathfmt.num_column`), text as it is."""
    numbers = [v for v in values if not isinstance(v, str)]
    typeset = iter(num_column(numbers, 4))
    return [v if isinstance(v, str) else next(typeset) for v in values]


def _own_check(design, loop, check):
    """``check`` (of ``design``) when ``loop`` runs the design as it is, else None (the audit checks what it runs)."""
    return check if check is not None and design.as_run(loop.variant, observer=loop.observer,
                                                         network=loop.network) is design else None


def _lyapunov(design, loop, res, work: Path, draw: Callable, ready=None) -> tuple[dict[str, Any], Callable[[], Any]]:
    """The Lyapunov audit of the first run: a paragraph, and the wait for its figure (drawn by ``draw``).

    ``ready``: the audit's :class:`~mascot.simulate.lyapunov_audit.PreparedAudit`, or the check of the design
    as ``loop`` runs it, or None.
    """
    from mascot.simulate.lyapunov_audit import PreparedAudit, audited_samples, run_audit

    from .lyapunov_figure import draw_lyapunov

    t, w, thinned = audited_samples(res)  # those the compiled run recorded for the audit, else w thinned
    if isinstance(ready, PreparedAudit):
        audit = run_audit(design, loop, t, w, thinned=thinned, prepared=ready)
    else:
        audit = run_audit(design, loop, t, w, thinned=thinned, report=ready)
    drawn = draw(draw_lyapunov, audit, work / "lyapunov.png", f"{design.name}, variant {loop.variant}: V of (68) and (77)")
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
    items = [sentence(n) for n in audit.notes]
    poles = _final_poles(design, loop, res, [c.kappa for c in audit.checks])
    return {"text": " ".join(parts) + (" " + poles if poles else ""), "items": items, "file": "lyapunov.png"}, drawn


def _final_poles(design, loop, res, kappas: list[float]) -> str | None:
    """The poles of the closed loop linearised at the run's final state (frozen time), beside the rates.

    The Jacobian comes from CasADi's algorithmic differentiation of the exported closed loop
    (:func:`mascot.simulate.linearize.jacobians`), whose state is the run's w. None when the
    run diverged or the loop is larger than :data:`mascot.simulate.linearize.MAX_STATES`.
    """
    import numpy as np

    from mascot.simulate.linearize import MAX_STATES, OperatingPoint, jacobians
    from mascot.simulate.system_functions import system_functions

    if res.diverged or res.t.size == 0 or loop.size > MAX_STATES:
        return None
    t = float(res.t[-1])
    if res.w.shape[1]:
        w_end = res.w[-1]
    elif res.audit_samples is not None and res.audit_samples[0].size and res.audit_samples[0][-1] == t:
        w_end = res.audit_samples[1][-1]  # the audit's samples end with the run's last
    else:
        return None
    fns = system_functions(design, variant=loop.variant, observer=True, network=True)
    x, u = (np.array(v, dtype=float).ravel() for v in fns.point(t, w_end))
    A = jacobians(fns, OperatingPoint(t, x, u))[0]
    re = np.linalg.eigvals(A).real
    unstable = int(np.sum(re > 0))
    rates = " and ".join(num(k) for k in kappas)
    return (f"Linearised at the final state (t = {num(t, 4)}\u00a0s, time frozen; `mascot.linearize`), the closed "
            f"loop has {re.size} poles with real parts from {num(re.min(), 4)} to {num(re.max(), 4)}"
            + (f", {unstable} of them in the right half-plane" if unstable else ", all in the left half-plane")
            + f": the local picture beside the rates {rates} of Theorem 1 (for a time-varying loop it proves "
              "nothing by itself).")
