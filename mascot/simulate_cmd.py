"""The work behind ``mascot simulate``: options -> runs -> files and one summary object.

:func:`run_simulate` validates the options, simulates the design's closed loop
(with the observer unless ``observer=False``; then, unless ``observer=False``, the same
variant without it, for Figs. 8-15 and the claim ``network_only_error_percent``),
writes ``trajectory.npz`` (``trajectory_no_observer.npz``), the PNG figures and
``metrics.json`` to the output directory, audits V̇ ≤ −κV + M (77) along the run with the
observer (``lyapunov.png``, key ``lyapunov`` of the summary), and returns the summary that ``--json``
prints and its exit code (0, 1 when a run diverged, 130 when interrupted).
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
from pathlib import Path

from mascot.design.errors import DesignError, UsageError
from mascot.simulate.trajectory import json_safe

__all__ = ["run_simulate", "print_simulate", "sanitise", "default_out_dir"]

_BANDS = {"tracking_error_percent": "tracking", "consensus_error_percent": "consensus",
          "network_only_error_percent": "network_only"}


def sanitise(name: str) -> str:
    """``name`` with every character outside [A-Za-z0-9._-] replaced by ``_`` (never '', '.', '..')."""
    out = re.sub(r"[^A-Za-z0-9._-]", "_", str(name))
    return "_" if out in ("", ".", "..") else out


def default_out_dir(design_name: str, variant: str) -> Path:
    """``mascot-out/<design>/<variant>``, both sanitised."""
    return Path("mascot-out") / sanitise(design_name) / sanitise(variant)


def _times(design, t_final: float | None, step: float | None) -> tuple[float, float]:
    T = design.simulation.t_final if t_final is None else t_final
    h = design.simulation.step if step is None else step
    for v, given, key in ((T, t_final, "--t-final"), (h, step, "--step")):
        if not (math.isfinite(v) and v > 0):
            if given is not None:
                raise UsageError(f"must be a finite number > 0, found {v}", option=key)
            raise DesignError(f"must be a finite number > 0, found {v}", key="simulation." + key[2:].replace("-", "_"))
    if h > T:
        if step is None and t_final is None:
            raise DesignError(f"the step {h} is longer than the horizon t_final = {T}", key="simulation.step")
        raise UsageError(f"the step {h} is longer than the horizon t_final = {T}",
                         option="--step" if step is not None else "--t-final")
    return float(T), float(h)


def _check_out(out: Path, force: bool) -> None:
    if out.exists():
        if not out.is_dir():
            raise UsageError(f"{out} exists and is not a directory", option="--out")
        if any(out.iterdir()) and not force:
            raise UsageError(f"{out} is not empty; use --force to write into it", option="--out")


def _layout_json(loop) -> list[dict]:
    def sl(s):
        return [s.start, s.stop]
    return [{"x": sl(a.x), "eta": {str(q): sl(s) for q, s in a.eta.items()},
             "W": {str(q): sl(s) for q, s in a.W.items()},
             "alpha_bar": {str(q): sl(s) for q, s in a.alpha_bar.items()}} for a in loop.layout]


def _run_summary(design, loop, res, metrics, claims, t_final: float) -> dict:
    return json_safe({
        "design": design.name, "variant": loop.variant, "observer": bool(loop.observer),
        "network": bool(loop.network), "method": res.method, "t_final": t_final,
        "t_end": float(res.t[-1]), "step": res.step, "output_step": res.output_step, "steps": res.steps,
        "diverged": res.diverged, "diverged_at": res.diverged_at, "diverged_agent": res.diverged_agent,
        "interrupted": res.interrupted, "message": res.message, "wall_time": round(res.wall_time, 3),
        "metrics": metrics.to_json(),
        "claims": [{"name": c.name, "claimed": c.claimed, "computed": c.computed, "agrees": c.agrees,
                    "meaning": c.meaning} for c in claims],
    })


def run_simulate(design_path, *, variant: str | None, observer: bool, network: bool, t_final: float | None,
                 step: float | None, method: str, out: Path | None, force: bool, quiet: bool,
                 lyapunov: bool = True, backend: str = "python") -> tuple[dict, int]:
    """Run ``mascot simulate``; return (summary, exit code). See the module docstring.

    ``backend`` ``"c"`` runs the generated, compiled simulator (:mod:`mascot.codegen.csim`; methods
    rk4 and rk45; built once per design and options, cached under ``$MASCOT_CACHE`` or ``~/.cache/mascot``).
    """
    from mascot.design.files import check_writable
    from mascot.design.limits import check_run_size
    from mascot.design.loader import load_design
    from mascot.simulate.backends import check_backend, simulate_design
    from mascot.simulate.metrics import claims_audit, compute_metrics
    from mascot.simulate.sampling import output_step_for
    from mascot.symbolic.closed_loop import build_closed_loop

    design = load_design(design_path)
    check_backend(design, backend, method)
    T, h = _times(design, t_final, step)
    if t_final is not None or step is not None:  # the design's own times were checked when it was loaded
        check_run_size(design.state_size, T, h, output_step_for(T, h),
                       option="--t-final" if t_final is not None else "--step")
    names = {a.variant for a in design.agents}  # as build_closed_loop names the design's own variants
    name = variant if variant is not None else names.pop() if len(names) == 1 else "per-agent"
    out = Path(out) if out is not None else default_out_dir(design.name, name)
    _check_out(out, force)
    check_writable(out, option="--out", folder=True)  # before the runs, not after them
    configs = [(observer, "trajectory.npz")] + ([(False, "trajectory_no_observer.npz")] if observer else [])
    runs = []
    phases: dict[bool, list[tuple[float, float]]] = {}
    stopped = ""  # the phase a Ctrl-C stopped, when one did
    for obs, fname in configs:
        try:
            loop = build_closed_loop(design, variant, observer=obs, network=network)
        except KeyboardInterrupt:
            if not runs:
                raise  # nothing computed yet: nothing to keep
            stopped = "building the run without the observer"
            break
        label = f"simulating ({'with' if obs else 'without'} observer{', C' if backend == 'c' else ''})"

        def run(cb, lp=loop, o=obs):
            r = simulate_design(design, variant=variant, observer=o, network=network, t_final=T, step=h,
                                output_step=output_step_for(T, h), backend=backend, method=method, progress=cb,
                                loop=lp, partial=True)
            if r.phases is not None:
                phases[o] = r.phases
            return r.result
        res = _with_progress(run, T, label, quiet)
        runs.append((loop, res, compute_metrics(res), fname))
        if res.interrupted:
            stopped = f"the run {'with' if obs else 'without'} the observer at t = {float(res.t[-1]):.6g} s"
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
    summary["backend"] = backend
    lyap = None
    if lyapunov and design.faults:
        summary["lyapunov_note"] = "not audited: V of (68) and (77) describe the fault-free closed loop"
    elif lyapunov and stopped:
        summary["lyapunov_note"] = "not audited: interrupted"
    elif lyapunov:
        from mascot.simulate.lyapunov_audit import run_audit
        from mascot.simulate.lyapunov_audit import summary as audit_summary

        try:
            lyap = run_audit(design, main[0], main[1].t, main[1].w)
        except KeyboardInterrupt:
            stopped = "the Lyapunov audit"
            summary["lyapunov_note"] = "not audited: interrupted"
    summary["lyapunov"] = None if lyap is None else audit_summary(lyap)
    summary["stopped"] = stopped or None
    stopped = _write(out, design, runs, claims, summary, lyap, backend) or stopped
    code = 130 if stopped else 1 if any(r[1].diverged for r in runs) else 0
    return summary, code


def _with_progress(fn, total: float, label: str, quiet: bool):
    if quiet:
        return fn(None)
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("t = {task.completed:.3f} s"),
                  TimeElapsedColumn(), console=Console(stderr=True), transient=False) as bar:
        task = bar.add_task(label, total=total)
        res = fn(lambda t: bar.update(task, completed=t))
        bar.update(task, completed=float(res.t[-1]))
    return res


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


def _write(out: Path, design, runs, claims, summary: dict, lyap=None, backend: str = "python") -> str:
    """Write the trajectories and ``metrics.json``, then the figures; return what a Ctrl-C stopped, or "".

    The trajectories and ``metrics.json`` are written with Ctrl-C held until they are
    complete; a Ctrl-C while the figures are drawn stops the drawing, and
    ``metrics.json`` then says so (key ``stopped``).
    """
    from mascot.design.files import write_file
    from mascot.reports.figures import write_figures
    from mascot.reports.lyapunov_figure import draw_lyapunov
    from mascot.simulate.simulation import save_npz

    def write_summary() -> None:
        write_file(out / "metrics.json", json.dumps(summary, indent=2, ensure_ascii=False) + "\n", option="--out")

    stopped = ""
    try:
        with _deferred_interrupt():
            out.mkdir(parents=True, exist_ok=True)
            for loop, res, _, fname in runs:
                meta = {"design": design.name, "source": design.source, "design_sha256": design.text_sha256,
                        "variant": loop.variant, "observer": bool(loop.observer), "network": bool(loop.network),
                        "layout": _layout_json(loop), "backend": backend}
                save_npz(res, out / fname, meta, option="--out")
            write_summary()
    except KeyboardInterrupt:  # held until the files above were complete
        stopped = "writing the trajectories"
    if stopped:
        summary["stopped"] = summary.get("stopped") or stopped
        return stopped
    loop, res, metrics, _ = runs[0]
    A = metrics.amplitude
    bands = {_BANDS[c.name]: c.claimed / 100.0 * A for c in claims}
    comparison = runs[1][1] if len(runs) > 1 else None
    title = f"{design.name}, variant {loop.variant}" + ("" if loop.network else ", no network") + (
        "" if loop.observer else ", no observer")
    try:
        write_figures(out, res, title=title, comparison=comparison, model=design.system.model, bands=bands,
                      window=metrics.window)
        if lyap is not None:
            draw_lyapunov(lyap, out / "lyapunov.png", f"{title}: Lyapunov audit, V of (68) and (77)")
    except KeyboardInterrupt:
        stopped = "drawing the figures"
        summary["stopped"] = summary.get("stopped") or stopped
        with _deferred_interrupt():
            write_summary()
    return stopped


def _fmt(x, digits: int = 4) -> str:
    return "—" if x is None else f"{x:.{digits}g}".replace("-", "−")


def print_simulate(summary: dict, console=None) -> None:
    """Print the summary of ``mascot simulate`` as rich tables."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    con = console or Console()
    for run in [summary, summary.get("comparison")]:
        if run is None:
            continue
        flags = f"observer {'on' if run['observer'] else 'off'}, network {'on' if run['network'] else 'off'}"
        backend = " (C)" if summary.get("backend") == "c" else ""
        con.print(f"[bold]{escape(run['design'])}[/bold], variant {run['variant']} ({flags}): {run['method']}{backend}, "
                  f"{run['steps']} steps, t = 0 … {_fmt(run['t_end'], 6)} s, {run['wall_time']} s wall")
        if run["diverged"]:
            agent = f", agent {run['diverged_agent']}" if run["diverged_agent"] else ""
            con.print(f"[red]diverged at t = {_fmt(run['diverged_at'], 6)} s{agent}[/red]: {run['message']}")
        if run["interrupted"]:
            con.print("[yellow]interrupted: the files hold the samples before Ctrl-C[/yellow]")
        m = run["metrics"]
        t = Table(title=f"final window t ∈ [{_fmt(m['window'][0])}, {_fmt(m['window'][1])}] s, "
                        f"leader amplitude A = {_fmt(m['amplitude'])}")
        for col in ("agent", "|y − y^d| max", "% of A", "|z¹| max", "% of A", "peak |u| (whole run)"):
            t.add_column(col, justify="right")
        for i, row in enumerate(zip(m["tracking_error_final"], m["tracking_error_final_percent"],
                                    m["consensus_error_final"], m["consensus_error_final_percent"],
                                    m["peak_input"]), start=1):
            t.add_row(str(i), *(_fmt(v) for v in row))
        con.print(t)
    lyap = summary.get("lyapunov")
    if lyap and lyap.get("verdict"):
        con.print(f"Theorem 1 verdict (mascot check): {lyap['verdict']}")
    if lyap:
        for c in lyap["checks"]:
            state = "holds" if c["holds"] else f"violated on {100 * c['fraction_violated']:.3g} % of samples"
            con.print(f"Lyapunov audit, {c['kappa_kind']} κ = {_fmt(c['kappa'])}: V̇ ≤ −κV + M "
                      f"(M = {_fmt(c['M_used'])}{'' if c['M_known'] else ', unknown'}) {state}; "
                      f"M required {_fmt(c['M_required'])}")
    if summary["claims"]:
        t = Table(title="claims (bounds: computed ≤ claimed)")
        for col in ("claim", "claimed %", "computed %", ""):
            t.add_column(col, justify="right")
        for c in summary["claims"]:
            t.add_row(c["name"], _fmt(c["claimed"]), _fmt(c["computed"]),
                      "[green]agrees[/green]" if c["agrees"] else "[red]DISAGREES[/red]")
        con.print(t)
    if summary.get("stopped"):
        con.print(f"[yellow]interrupted ({escape(summary['stopped'])}): {escape(summary['out'])} holds what was "
                  "computed before Ctrl-C[/yellow]")
    con.print(f"wrote {escape(summary['out'])}")
