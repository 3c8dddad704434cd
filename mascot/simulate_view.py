"""Rich rendering of the ``mascot simulate`` summary (see :func:`mascot.simulate_cmd.run_simulate`)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["print_simulate"]


def _fmt(x, digits: int = 4) -> str:
    return "—" if x is None else f"{x:.{digits}g}".replace("-", "−")


def _shown_agents(summary: dict, n: int) -> list[tuple[int, str]]:
    """(0-based agent, why) of the table: every agent up to MAX_SHOWN (five), else the figures' agents."""
    from mascot.simulate.agent_selection import MAX_SHOWN

    drawn = summary.get("figure_agents") or []
    if n <= MAX_SHOWN or not drawn:
        return [(i, "") for i in range(n)]
    return [(a["agent"] - 1, a["why"]) for a in drawn if 0 < a["agent"] <= n]


def _across_agents(metrics: dict) -> str:
    """One line of the percentiles across all agents of the final errors (% of A)."""
    import numpy as np

    parts = []
    for what, key in (("tracking", "tracking_error_final_percent"), ("consensus", "consensus_error_final_percent")):
        v = np.array([np.nan if x is None else x for x in metrics[key]], dtype=float)
        finite = v[np.isfinite(v)]
        if finite.size:
            q = np.percentile(finite, [50, 90, 100])
            parts.append(f"{what} median {_fmt(q[0])} %, 90 % {_fmt(q[1])} %, max {_fmt(q[2])} % of A"
                         + (f" ({v.size - finite.size} not finite)" if finite.size < v.size else ""))
    return f"across all {len(metrics['tracking_error_final'])} agents, final errors: " + "; ".join(parts)


def print_simulate(summary: dict, console=None) -> None:
    """Print the summary of ``mascot simulate`` as rich tables."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    con = console or Console()
    for run in [summary, summary.get("comparison")]:
        if run is None:
            continue
        flags = ", ".join(
            (f"{what} {'on' if run[what] else 'off'}" if run.get(f"has_{what}", True) else f"no {what} in the design")
            for what in ("observer", "network"))
        backend = f" on the {summary.get('backend') or 'python'} backend"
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
        rows = list(zip(m["tracking_error_final"], m["tracking_error_final_percent"], m["consensus_error_final"],
                        m["consensus_error_final_percent"], m["peak_input"]))
        shown = _shown_agents(summary, len(rows))
        some = len(shown) < len(rows)
        if some:
            t.caption = f"{len(shown)} of {len(rows)} agents: those the figures draw; metrics.json has every agent"
        for col in ("agent", "|y − y^d| max", "% of A", "|z¹| max", "% of A", "peak |u| (whole run)"):
            t.add_column(col, justify="right")
        if some and run is summary:
            t.add_column("drawn as")
        for i, why in shown:
            t.add_row(str(i + 1), *(_fmt(v) for v in rows[i]), *([why] if some and run is summary else []))
        con.print(t)
        if len(shown) < len(rows):
            con.print(_across_agents(m))
    sw = summary.get("switching")
    if sw and sw.get("verdict"):
        con.print(f"Switching schedule (docs/check.md §5b; mascot check of the design): {sw['verdict']}"
                  + (f": {escape(sw['reason'])}" if sw.get("reason") else ""))
        if sw.get("tracking_bound"):
            b, e = max(sw["tracking_bound"]), max(sw["max_tracking_error"])
            con.print(f"  every sample within the certified tracking bound {_fmt(b)} (largest simulated "
                      f"|y_i − y^d| {_fmt(e)})" if sw["within"] else "  [red]the run leaves the certified bound[/red]")
    lyap = summary.get("lyapunov")
    if lyap and lyap.get("verdict"):
        switches = ", ".join(
            (f"{what} {'on' if summary[what] else 'off'}" if summary.get(f"has_{what}", True) else f"no {what}")
            for what in ("observer", "network"))
        con.print(f"Theorem 1 verdict of the laws simulated (variant {summary['variant']}, {switches}; "
                  f"mascot check of the design as run): {lyap['verdict']}")
        reg = lyap.get("region")
        met = summary.get("metrics") or {}
        if reg and met.get("tracking_error_final") and not summary.get("diverged"):
            bound, sim = max(reg["tracking_bound"]), max(met["tracking_error_final"])
            con.print(f"Certified ultimate tracking bound {_fmt(bound)} (every agent, from V ≤ {_fmt(reg['p_final'])}); "
                      f"simulated final {_fmt(sim)}: the bound is {_fmt(bound / sim, 3)} times the simulated error"
                      if sim > 0 else f"Certified ultimate tracking bound {_fmt(bound)}")
    if lyap:
        for c in lyap["checks"]:
            state = "holds" if c["holds"] else f"violated on {100 * c['fraction_violated']:.3g} % of samples"
            con.print(f"Lyapunov audit, {c['kappa_kind']} κ = {_fmt(c['kappa'])}: V̇ ≤ −κV + M "
                      f"(M = {_fmt(c['M_used'])}{'' if c['M_known'] else ', unknown'}) {state}; "
                      f"M required {_fmt(c['M_required'])}")
        for note in lyap.get("notes", ()):
            con.print(f"  note: {escape(note)}")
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
    if summary.get("backend_reason"):
        con.print(f"backend {summary['backend']} ({escape(summary['backend_reason'])})")
    where = Path(summary["out"])
    precision = summary.get("trajectory_precision")
    con.print(f"wrote {escape(str(where))}" + ("" if where.is_absolute() else f" ({escape(str(where.resolve()))})")
              + (": trajectories in float32, --full-trajectory keeps float64" if precision == "float32" else ""),
              soft_wrap=True)  # one line, whatever the width: the path stays whole
    if summary.get("trajectory_states", "stored") != "stored":
        con.print(f"closed-loop states {escape(summary['trajectory_states'])}", soft_wrap=True)
