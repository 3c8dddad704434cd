"""The work behind ``mascot simulate``: options -> runs -> files and one summary object.

:func:`run_simulate` validates the options, simulates the design's closed loop
(with the observer unless ``observer=False``; then, unless ``observer=False``, the same
variant without it, for Figs. 8-15 and the claim ``network_only_error_percent``),
writes ``trajectory.npz`` (``trajectory_no_observer.npz``; float32 signals unless
``full_trajectory``), the PNG figures and ``metrics.json`` to the output directory
(default :func:`default_out_dir`: ``<design>-simulation/<variant>`` in the current folder),
audits V̇ ≤ −κV + M (77) along the run with the observer (``lyapunov.png``, key ``lyapunov``
of the summary) while a second process draws the figures, and returns the summary that
``--json`` prints and its exit code (0, 1 when a run diverged, 130 when interrupted).
Every phase shows a line on a terminal (:class:`mascot.screen.Screen`); ``quiet`` shows none.
Claims are decided only on the configuration they describe: with ``network=False``
none is.
"""

from __future__ import annotations

import contextlib
import json
import math
import re
import signal
import threading
from typing import Any
from pathlib import Path

from mascot.kernel.errors import DesignError, UsageError
from mascot.design.values import as_option_number
from mascot.simulate.trajectory import json_safe

from .figure_process import FigureProcess, draw_figures, light
from .screen import Screen

__all__ = ["run_simulate", "sanitise", "default_out_dir"]

#: The figures of one run (mascot.reports.paper_figures.FIGURES, each a job of its own), and those of both.
RUN_FIGURES = ("outputs", "tracking_error", "consensus_error", "control_input")
COMPARISONS = ("compare_tracking", "compare_consensus")

_BANDS = {"tracking_error_percent": "tracking", "consensus_error_percent": "consensus",
          "network_only_error_percent": "network_only"}


def sanitise(name: str) -> str:
    """``name`` with every character outside [A-Za-z0-9._-] replaced by ``_`` (never '', '.', '..')."""
    out = re.sub(r"[^A-Za-z0-9._-]", "_", str(name))
    return "_" if out in ("", ".", "..") else out


def default_out_dir(design_name: str, variant: str) -> Path:
    """``<design>-simulation/<variant>`` in the current folder, both sanitised: one folder per design."""
    return Path(f"{sanitise(design_name)}-simulation") / sanitise(variant)


def _times(design, t_final: float | None, step: float | None) -> tuple[float, float]:
    T = design.simulation.t_final if t_final is None else t_final
    h = design.simulation.step if step is None else step
    for v, given, key in ((T, t_final, "--t-final"), (h, step, "--step")):
        if given is not None:  # finite, 1e-12 ... 1e12 as every number of a design (docs/limits.md)
            as_option_number(v, key, positive=True)
        elif not (math.isfinite(v) and v > 0):
            raise DesignError(f"must be a finite number > 0, found {v}", key="simulation." + key[2:].replace("-", "_"))
    if h > T:
        if step is None and t_final is None:
            raise DesignError(f"the step {h} is longer than the horizon t_final = {T}", key="simulation.step")
        raise UsageError(f"the step {h} is longer than the horizon t_final = {T}",
                         option="--step" if step is not None else "--t-final")
    return float(T), float(h)


def _layout_json(loop) -> list[dict]:
    def sl(s):
        return [s.start, s.stop]
    return [{"x": sl(a.x), "eta": {str(q): sl(s) for q, s in a.eta.items()},
             "W": {str(q): sl(s) for q, s in a.W.items()},
             "alpha_bar": {str(q): sl(s) for q, s in a.alpha_bar.items()}} for a in loop.layout]


def _run_summary(design, loop, res, metrics, claims, t_final: float) -> dict:
    return json_safe({
        "design": design.name, "variant": loop.variant, "observer": bool(loop.observer),
        "network": bool(loop.network), "has_observer": design.has_observer,
        "has_network": design.has_network, "method": res.method, "t_final": t_final,
        "t_end": float(res.t[-1]), "step": res.step, "output_step": res.output_step, "steps": res.steps,
        "rhs_evaluations": res.evaluations, **({"solver_counts": res.counts} if res.counts else {}),
        "diverged": res.diverged, "diverged_at": res.diverged_at, "diverged_agent": res.diverged_agent,
        "interrupted": res.interrupted, "message": res.message, "wall_time": round(res.wall_time, 3),
        "metrics": metrics.to_json(),
        "claims": [{"name": c.name, "claimed": c.claimed, "computed": c.computed, "agrees": c.agrees,
                    "meaning": c.meaning} for c in claims],
    })


def run_simulate(design_path, *, variant: str | None, observer: bool, network: bool, t_final: float | None,
                 step: float | None, method: str, out: Path | None, force: bool, quiet: bool,
                 lyapunov: bool = True, backend: str = "auto", full_trajectory: bool = False,
                 agents: str | None = None, output_step: float | None = None) -> tuple[dict, int]:
    """Run ``mascot simulate``; return (summary, exit code). See the module docstring.

    ``backend`` ``"c"`` runs the generated, compiled simulator (:mod:`mascot.simulate.compiled.backend`; methods
    rk4, rk45, rodas5p, auto and vern6; built once per design and options, cached under ``$MASCOT_CACHE`` or
    ``~/.cache/mascot``);
    ``"auto"`` (default) runs it when a C compiler is found and the run is long enough
    (:func:`mascot.simulate.backends.resolve_backend`), else ``"python"``; the summary says which (``backend``,
    ``backend_reason``). Metrics, claims and the audit use every sample; the trajectory
    files hold the signals in float32 unless ``full_trajectory`` (float64, exactly as run).
    ``agents`` (``--agents``: "3,17" or "all") picks the agents the figures draw
    (:mod:`mascot.simulate.agent_selection`; default all up to five, else pinned, worst, best).
    ``output_step`` (``--output-step``) spaces the samples (default
    :func:`~mascot.simulate.output_grid.output_step_for`, about 1e-3 s; a multiple of the step).
    Before any run, what the runs would keep is estimated (:func:`mascot.simulate.run_size.check_runs`):
    every state only for the run the trajectory stores or the audit evaluates.
    """
    from mascot.kernel.files import check_output_folder, check_writable
    from mascot.design.loader import load_design
    from mascot.simulate.backends import check_backend, resolve_backend, run_work, simulate_design
    from mascot.simulate.metrics import claims_audit, compute_metrics
    from mascot.symbolic.closed_loop import build_closed_loop

    from mascot.simulate.agent_selection import parse_agents

    design = load_design(design_path)
    requested = parse_agents(agents, len(design.agents))
    T, h = _times(design, t_final, step)
    used, reason = resolve_backend(design, backend, method, work=run_work(design, T, h))
    check_backend(design, used, method)
    dt = _output_step(T, h, output_step)
    _check_runs(design, T, h, dt, used=used, observer=observer, full_trajectory=full_trajectory,
                given={"--t-final": t_final, "--output-step": output_step, "--step": step})
    names = {a.variant for a in design.agents}  # as build_closed_loop names the design's own variants
    name = variant if variant is not None else names.pop() if len(names) == 1 else "per-agent"
    out = Path(out) if out is not None else default_out_dir(design.name, name)
    check_output_folder(out, option="--out", force=force)  # not a file, empty unless --force, no link below it
    check_writable(out, option="--out", folder=True)  # before the runs, not after them
    # a run without the observer is a comparison only when the design has one to switch off
    configs = [(observer, "trajectory.npz")] + ([(False, "trajectory_no_observer.npz")]
                                                if observer and design.has_observer else [])
    # the figures are drawn in a second process while this one audits; it starts up during the runs
    figures = FigureProcess() if lyapunov and not design.faults else None
    runs = []
    phases: dict[bool, list[tuple[float, float]]] = {}
    stopped = ""  # the phase a Ctrl-C stopped, when one did
    screen = Screen(quiet)
    ahead: dict[bool, Any] = {}  # compiled runs started before their turn (two at once on two cores)
    try:
        audit_planned = lyapunov and not design.faults
        if used == "c" and len(configs) == 2:  # the two compiled runs at once, one core each (_start_ahead)
            _start_ahead(design, variant, network, configs, T, h, dt, method, screen, ahead, full_trajectory)
        main_size = None  # the first run's loop size: whether the trajectories store w (_keeps_states)
        for obs, fname in configs:
            which = "with" if obs else "without"
            try:
                c_options = {}
                if obs in ahead:
                    loop, c_options["project"], c_options["started"] = ahead.pop(obs)
                else:
                    with screen.phase(f"building the closed loop ({which} observer)"):
                        loop = build_closed_loop(design, variant, observer=obs, network=network)
                    if used == "c":
                        from mascot.simulate.compiled.build_cache import cached_build

                        with screen.phase(f"compiling the C simulator ({which} observer)"):
                            c_options["project"] = cached_build(design, variant=variant, observer=obs,
                                                                network=network)
            except KeyboardInterrupt:
                if not runs:
                    raise  # nothing computed yet: nothing to keep
                stopped = "building the run without the observer"
                break
            main_size = loop.size if main_size is None else main_size
            if used == "c":  # every state only where it is stored; the audited (first) run's at its audit samples
                c_options["states"] = _keeps_states(T, h, dt, main_size, full_trajectory)
                if audit_planned and not runs and not c_options["states"]:
                    from mascot.simulate.lyapunov_audit import planned_stride

                    c_options["states_every"] = planned_stride(T, h, dt, loop.size)
                if ahead or "started" in c_options:  # two runs at once: one core each (threads would contend)
                    c_options["threads"] = 1
            task = screen.start(f"simulating ({which} observer, {used}, {method})", total=T)

            try:
                run = simulate_design(design, variant=variant, observer=obs, network=network, t_final=T, step=h,
                                      output_step=dt, backend=used, method=method,
                                      progress=lambda t, k=task: screen.advance(k, t), loop=loop, partial=True,
                                      **c_options)
            finally:
                screen.done(task)
            if run.phases is not None:
                phases[obs] = run.phases
            res = run.result
            runs.append((loop, res, compute_metrics(res), fname))
            if res.interrupted:
                stopped = f"the run {which} the observer at t = {float(res.t[-1]):.6g} s"
                break
        main, comp = runs[0], (runs[1] if len(runs) > 1 else None)
        with_obs = main[2] if observer else None
        without = comp[2] if comp else (main[2] if not observer else None)
        claims = claims_audit(with_obs, without, design.claims) if network else []
        summary = _run_summary(design, main[0], main[1], main[2], claims, T)
        summary["comparison"] = None if comp is None else _run_summary(
            design, comp[0], comp[1], comp[2], [c for c in claims if c.name == "network_only_error_percent"], T)
        summary["out"] = str(out)
        if design.faults:
            from mascot.simulate.fault_run import phase_metrics

            summary["faults"] = [{"kind": f.kind, "start": f.start, "end": None if f.end == float("inf") else f.end,
                                  "agents": list(f.agents)} for f in design.faults]
            summary["phases"] = phase_metrics(main[1], phases.get(main[0].observer, []))
            summary["switching"] = _switching_run(design, main[0], main[1])
        summary["backend"] = used
        summary["backend_requested"] = backend
        summary["backend_reason"] = reason or None
        summary["trajectory_precision"] = "float64" if full_trajectory else "float32"
        values = _planned_samples(T, h, dt) * int(main[0].size)
        summary["trajectory_states"] = "stored" if _keeps_states(T, h, dt, main[0].size, full_trajectory) else (
            f"not stored: {values:.3g} samples × states > {STATE_STORE_LIMIT:.0e} (--full-trajectory stores them); "
            "y, y^d, z1 and u are")
        audit = lyapunov and not design.faults and not stopped
        if lyapunov and design.faults:
            summary["lyapunov_note"] = "not audited: V of (68) and (77) describe the fault-free closed loop"
        elif lyapunov and stopped:
            summary["lyapunov_note"] = "not audited: interrupted"
        summary["lyapunov"] = None
        summary["stopped"] = stopped or None
        _agent_summary(summary, design, main[2], requested)
        main = comp = res = run = None  # runs holds the results: _write frees their states once written
        stopped = _write(out, design, runs, claims, summary, backend=used, screen=screen, force=force,
                         figures=figures if audit else None, precision=summary["trajectory_precision"]) or stopped
    finally:
        for *_, handle in ahead.values():  # a run started ahead and never waited for (Ctrl-C, an error)
            if handle is not None:
                handle.close()
        screen.close()
        if figures is not None:
            figures.stop()
    code = 130 if stopped else 1 if any(r[1].diverged for r in runs) else 0
    _contradictions(summary)
    return summary, code


def _switching_run(design, loop, res) -> dict | None:
    """A schedule of graphs (docs/check.md §5b): the run's tracking errors against the certificate's bound.

    The certificate bounds every sample (V_σ(t) ≤ p for all t), so one agent above its bound
    contradicts it. None when the faults do more than switch the graph.
    """
    import numpy as np

    from mascot.verify.check import check_design
    from mascot.verify.switching import is_switching

    if not is_switching(design):
        return None
    own = (loop.variant == design.agents[0].variant and (loop.observer or not design.has_observer)
           and (loop.network or not design.has_network))  # the laws the certificate is for
    if not own:
        return {"verdict": None, "note": "the switching certificate is for the design's own laws, not these"}
    rep = check_design(design)
    sw = rep.switching
    out = {"verdict": rep.verdict, "reason": None if rep.region is None else (rep.region.reason or None)}
    if rep.certified and sw is not None and not res.diverged:
        err = np.max(np.linalg.norm(np.asarray(res.y, float) - np.asarray(res.yd, float)[:, None, :], axis=2), axis=0)
        bound = np.asarray(sw.tracking_bound)
        out.update(tracking_bound=[float(b) for b in bound], max_tracking_error=[float(e) for e in err],
                   within=bool(np.all(err <= bound * (1 + 1e-6))))
        if not out["within"]:
            k = int(np.argmax(err / bound))
            out["contradiction"] = (f"contradiction: the schedule is certified, and agent {k + 1}'s tracking error "
                                    f"reaches {err[k]:.6g} > its bound {bound[k]:.6g}")
    return out


def _contradictions(summary: dict) -> None:
    """A run against its own certificate (written to the files first): a :class:`ContradictionError`."""
    from mascot.kernel.errors import ContradictionError

    sw = summary.get("switching") or {}
    if sw.get("contradiction"):
        raise ContradictionError(sw["contradiction"] + f"; the run is in {summary['out']}")
    if sw.get("verdict") == "certified" and summary.get("diverged"):
        raise ContradictionError(f"contradiction: the schedule is certified, and the run diverges at "
                                 f"t = {summary['diverged_at']:.6g} s; the run is in {summary['out']}")

    lyap = summary.get("lyapunov") or {}
    if lyap.get("contradiction"):
        raise ContradictionError(lyap["contradiction"] + f"; the run is in {summary['out']}")
    if lyap.get("verdict") == "certified" and summary.get("diverged"):
        agent = summary.get("diverged_agent")
        raise ContradictionError(f"contradiction: the design is certified for these laws, and the run diverges at "
                                 f"t = {summary['diverged_at']:.6g} s" + (f" (agent {agent})" if agent else "")
                                 + f": {summary.get('message') or ''}; the run is in {summary['out']}")


STATE_STORE_LIMIT = 1e7
"""Samples × states up to which ``trajectory.npz`` holds the closed-loop state w by default
(40 MB in float32; the paper example: 2.9e6). Above, as for 1000 agents over 1 s (3.6e7,
144 MB per run), only the signals are stored unless ``--full-trajectory``."""


def _output_step(T: float, h: float, output_step: float | None) -> float:
    """The sample spacing of the runs: ``--output-step`` (validated, a multiple of the step) or the rule."""
    from mascot.simulate.output_grid import output_step_for, sample_grid

    if output_step is None:
        return output_step_for(T, h)
    as_option_number(output_step, "--output-step", positive=True)  # finite, 1e-12 ... 1e12 (docs/limits.md)
    try:
        return sample_grid(T, h, output_step)[0]
    except UsageError as exc:
        raise UsageError(exc.message, option="--output-step") from None


def _check_runs(design, T: float, h: float, dt: float, *, used: str, observer: bool,
                full_trajectory: bool, given: dict) -> None:
    """Refuse, before any work, runs whose steps or kept samples exceed the limits (:mod:`~mascot.simulate.run_size`).

    The runs keep every state only where they store them (the compiled simulator: the
    audited run records w only at the samples the audit evaluates, a few MB, not counted;
    the python backend keeps w always); the refusal names the first option
    given of ``given`` (else the design's ``simulation.t_final``) and the changes that
    would fit, computed: the longest ``--t-final``, the shortest ``--output-step``, and
    no ``--full-trajectory`` when that alone would do.
    """
    from mascot.simulate.run_size import check_runs, fits, largest_fit

    def plan(full: bool) -> list[bool]:
        keeps = _keeps_states(T, h, dt, design.state_size, full)
        python = used != "c"
        return [keeps or python] + ([keeps or python] if observer else [])

    states = plan(full_trajectory)
    longest, spacing = largest_fit(design, T, h, dt, states)
    hint = [f"with --t-final {longest:.4g} or less", f"with --output-step {spacing:.4g} or more"]
    if full_trajectory and fits(design, T, h, dt, plan(False)):
        hint.append("without --full-trajectory")
    option = next((o for o, v in given.items() if v is not None), None)
    check_runs(design, T, h, dt, states, option=option,
               hint="it fits " + ", ".join(hint[:-1]) + " or " + hint[-1])


def _planned_samples(T: float, h: float, dt: float) -> int:
    """The samples of a run over T at step h, spaced dt, that is not stopped early (t = 0 included)."""
    from mascot.simulate.output_grid import sample_grid

    return sample_grid(T, h, dt)[2] + 1


def _keeps_states(T: float, h: float, dt: float, size: int, full_trajectory: bool) -> bool:
    """Whether ``trajectory.npz`` holds w: ``--full-trajectory``, or planned samples × states ≤ STATE_STORE_LIMIT.

    Decided from the planned samples, before the runs: a run that does not need w (not
    stored, not audited) has the compiled simulator write only u, y, y^d and z¹.
    """
    return bool(full_trajectory) or _planned_samples(T, h, dt) * int(size) <= STATE_STORE_LIMIT


def _start_ahead(design, variant, network: bool, configs, T: float, h: float, dt: float, method: str, screen,
                 ahead: dict, full_trajectory: bool = False) -> None:
    """Build both loops and simulators, then start the second compiled run (it runs while the first does).

    ``ahead[observer]`` = (loop, project, started run) for the runs started here: the
    second one; the first is started by the caller as usual. Handles are closed by the caller.
    Measured on the paper example (2 cores, warm, three runs each, alternated, session 12): 5.03-5.21 s
    against 5.21-6.21 s one run after the other; on the 1000-agent ring over 1 s the runs take 10 s
    against 2 × 9.3 s.
    """
    from mascot.simulate.backends import start_compiled
    from mascot.simulate.compiled.build_cache import cached_build
    from mascot.symbolic.closed_loop import build_closed_loop

    built = []
    for obs, _ in configs:
        which = "with" if obs else "without"
        with screen.phase(f"building the closed loop ({which} observer)"):
            loop = build_closed_loop(design, variant, observer=obs, network=network)
        with screen.phase(f"compiling the C simulator ({which} observer)"):
            project = cached_build(design, variant=variant, observer=obs, network=network)
        built.append((obs, loop, project))
    first, (obs, loop, project) = built[0], built[1]
    states = _keeps_states(T, h, dt, first[1].size, full_trajectory)  # the second run is never the audited one
    ahead[obs] = (loop, project, start_compiled(design, T, h, project=project, output_step=dt,
                                         method=method, states=states))
    ahead[first[0]] = (first[1], first[2], None)


def _agent_summary(summary: dict, design, metrics, requested) -> None:
    """The agents the figures draw and the across-agent statistics, into ``summary``."""
    from mascot.simulate.agent_selection import agent_statistics, select_agents

    shown = select_agents(metrics.tracking_error_final, metrics.consensus_error_final, design.graph.pinning,
                          requested)
    summary["figure_agents"] = [a.to_json() for a in shown]
    summary["agent_statistics"] = agent_statistics(metrics.tracking_error_final, metrics.consensus_error_final)


@contextlib.contextmanager
def _deferred_interrupt():
    """Hold a Ctrl-C (SIGINT) until the block has finished, then raise it: files are never half written."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


def _write(out: Path, design, runs, claims, summary: dict, backend: str = "python", *,
           figures: FigureProcess | None = None, screen: Screen | None = None, precision: str = "float32",
           force: bool = False) -> str:
    """Write the trajectories and ``metrics.json``, audit, draw the figures; return what a Ctrl-C stopped, or "".

    The trajectories and ``metrics.json`` are written with Ctrl-C held until they are
    complete. With ``figures`` (a started :class:`FigureProcess`), the Lyapunov audit
    (CasADi, this process) runs while the figures (matplotlib) are drawn in that second
    process (``spawn``: nothing of this process's CasADi state is shared), so the two
    take the time of the longer one on two cores; without it there is no audit and the
    figures are drawn here. A Ctrl-C in the audit or the
    drawing stops both, and ``metrics.json`` then says so (key ``stopped``).

    Without ``force`` the trajectories and the first ``metrics.json`` are written only where
    no file is by then (:func:`mascot.kernel.files.write_file`, ``replace=False``): a second
    ``mascot simulate`` into the same new ``--out``, started at the same time, fails at its
    first file instead of replacing the other's, and draws no figure.
    """
    from mascot.kernel.files import write_file
    from mascot.simulate.simulation import save_npz

    screen = screen or Screen(True)

    written: set[str] = set()  # the files this run wrote already: the second metrics.json replaces its first

    def write_summary() -> None:
        write_file(out / "metrics.json", json.dumps(summary, indent=2, ensure_ascii=False) + "\n", option="--out",
                   replace=force or "metrics.json" in written)
        written.add("metrics.json")

    stopped = ""
    try:
        with screen.phase("writing the trajectories"), _deferred_interrupt():
            out.mkdir(parents=True, exist_ok=True)
            for loop, res, _, fname in runs:
                meta = {"design": design.name, "source": design.source, "design_sha256": design.text_sha256,
                        "variant": loop.variant, "observer": bool(loop.observer), "network": bool(loop.network),
                        "layout": _layout_json(loop), "backend": backend}
                keep = summary.get("trajectory_states", "stored") == "stored"
                save_npz(res if keep else light(res), out / fname, {**meta, "states_stored": keep}, option="--out",
                         precision=precision, replace=force)
            write_summary()
    except KeyboardInterrupt:  # held until the files above were complete
        stopped = "writing the trajectories"
    if stopped:
        summary["stopped"] = summary.get("stopped") or stopped
        return stopped
    # the states w are needed no longer, but for the samples the audit evaluates: free them (2 x 288 MB
    # for 1000 agents over 1 s) before the audit builds its Function
    from mascot.simulate.lyapunov_audit import audited_samples

    thinned = None if figures is None else audited_samples(runs[0][1])
    runs[:] = [(lp, light(r), m, f) for lp, r, m, f in runs]
    loop, res, metrics, _ = runs[0]
    A = metrics.amplitude
    bands = {_BANDS[c.name]: c.claimed / 100.0 * A for c in claims}
    comparison = runs[1][1] if len(runs) > 1 else None
    title = f"{design.name}, variant {loop.variant}" + ("" if loop.network else ", no network") + (
        "" if loop.observer else ", no observer")
    from mascot.simulate.agent_selection import ShownAgent

    from mascot.simulate.figure_samples import figure_samples

    shown = [ShownAgent(a["agent"] - 1, a["why"]) for a in summary.get("figure_agents") or []] or None
    with screen.phase("taking the figures' samples"):  # the drawn agents and the bands: small, one pass each
        res = figure_samples(res, None if shown is None else [a.index for a in shown], metrics)
        comparison = None if comparison is None else figure_samples(comparison, res.agents)
    args = (out, res, comparison, title, design.system.model, bands, metrics.window, shown, metrics)
    figures_task = None
    try:
        if figures is not None:
            # one job per figure: the second process draws them in this order while this one audits, and this one
            # then draws those it has not begun, from the last (FigureProcess.offer)
            jobs = [(None, name) for name in RUN_FIGURES + (("agents_summary",) if len(res.agents) < len(design.agents)
                                                            else ())]
            jobs += [(comparison, name) for name in COMPARISONS] if comparison is not None else []
            takes = [figures.offer(draw_figures, out, res, comp, *args[3:], only=(name,)) for comp, name in jobs]
            figures_task = screen.start("drawing the figures (second process)")
            try:
                from mascot.simulate.lyapunov_audit import run_audit
                from mascot.simulate.lyapunov_audit import summary as audit_summary

                with screen.phase("Lyapunov audit of (77)"):
                    lyap = run_audit(design, loop, thinned[0], thinned[1], thinned=thinned[2])
            except KeyboardInterrupt:
                stopped = "the Lyapunov audit"
                summary["lyapunov_note"] = "not audited: interrupted"
                raise
            summary["lyapunov"] = None if lyap is None else audit_summary(lyap)
            if lyap is not None:
                from mascot.reports.lyapunov_figure import draw_lyapunov

                with screen.phase("drawing the Lyapunov figure"):
                    draw_lyapunov(lyap, out / "lyapunov.png", f"{title}: Lyapunov audit, V of (68) and (77)")
            for take in reversed(takes):  # here those the second process has not begun; then wait for its own
                take()
        else:
            figures_task = screen.start("drawing the figures")
            draw_figures(*args)
    except KeyboardInterrupt:
        stopped = stopped or "drawing the figures"
        summary["stopped"] = summary.get("stopped") or stopped
    finally:
        screen.done(figures_task)
        if figures is not None:
            figures.stop()
    with _deferred_interrupt():
        write_summary()
    return stopped


