"""Rich rendering of the ``mascot synth`` summary (see :func:`mascot.synth_cmd.run_synth`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from mascot.reports.mathfmt import value_text

__all__ = ["print_summary"]


def _g(x: Any, digits: int = 6) -> str:
    if x is None:
        return "—"
    if isinstance(x, (int, float)):
        return f"{x:.{digits}g}".replace("-", "\u2212")
    return str(x)


def _agents(ids: list[int]) -> str:
    from mascot.design.values import agent_ranges

    return agent_ranges(ids)


def _eig(M: Any, last: bool = False) -> float | None:
    if M is None:
        return None
    w = np.linalg.eigvalsh(np.asarray(M, dtype=float))
    return float(w[-1] if last else w[0])


def print_summary(s: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    con = Console()
    what = "rigorous rate" if s["objective"] == "rigorous" else "printed κ of (77)"
    con.print(f"[bold]mascot synth[/bold]: {escape(s['design'])} ({escape(str(s['source']))}) — {what}, solver {s['solver']}, "
              f"caps a ≤ {_g(s['caps']['a_max'])}, π ≤ {_g(s['caps']['pi_max'])}")
    if s["gains_reason"]:
        con.print(f"[red]No gains within the caps:[/red] {s['gains_reason']}")
    if s["target_kappa"] is not None:
        con.print(f"target κ = {_g(s['target_kappa'])}")
    if s["gains_changed"]:
        t = Table(title="Gains changed")
        for col in ("gain", "agents", "old", "new", "why"):
            t.add_column(col, overflow="fold")
        for c in s["gains_changed"]:
            t.add_row(c["gain"], _agents(c["agents"]), value_text(c["old"], _g), value_text(c["new"], _g), c["why"])
        con.print(t)
    if s["constants"]:
        rows: dict[tuple, list[int]] = {}
        for c in s["constants"]:
            key = (c["subsystem"], c["kind"], _g(c["a"]), _g(c["b"]), _g(c["pi"]), _g(_eig(c["P"])),
                   _g(_eig(c["P"], True)), _g(_eig(c["Q"])))
            rows.setdefault(key, []).append(c["agent"])
        t = Table(title=f"Constants ({s['distinct_blocks']} distinct block(s), {s['solves']} SDP solve(s))")
        for col in ("agents", "q", "kind", "a", "b", "π", "λ_min(P)", "λ_max(P)", "λ_min(Q)"):
            t.add_column(col, justify="right")
        for key, ids in rows.items():
            t.add_row(_agents(ids), *map(str, key))
        con.print(t)
    dg = s.get("digraph")
    if dg:
        con.print(f"Directed graph: P = diag({', '.join(_g(v, 4) for v in dg['p'])}) ({dg['p_source']}); "
                  f"{len(dg['tried'])} candidates (P, ρ_B) checked, "
                  f"{sum(t['verdict'] == 'certified' for t in dg['tried'])} certified (docs/synth.md)")
    if s["feasible"] and dg:
        b = s["binding"]
        con.print(f"[green]Sound rate[/green]: rigorous rate = {_g(s['kappa_rigorous'], 10)}"
                  + (f" (binding: {b['term']}, agent {b['agent']})" if b else ""))
    elif s["feasible"]:
        b = s["binding"]
        bind = (f" (binding: {b['term']}, agent {b['agent']}" + (f", q = {b['subsystem']})" if b["subsystem"] else ")")
                if b else "")
        rig = s["objective"] == "rigorous"  # the binding term is that of the rate synth optimised
        con.print(f"[green]Constants found[/green]: κ = {_g(s['kappa'], 10)}{'' if rig else bind}, rigorous rate = "
                  f"{_g(s['kappa_rigorous'], 10)}{bind if rig else ''}"
                  + (f"; ultimate bound (80) sqrt(2M/κ) = {_g(s['bound'])}" if s["bound"] is not None else ""))
    elif s["kappa"] is not None:
        con.print(f"[red]No constants make κ > 0[/red]: best κ = {_g(s['kappa'], 10)}, "
                  f"rigorous rate = {_g(s['kappa_rigorous'], 10)}")
    reg = s.get("region")
    if reg:
        c = reg["certificate"] or {}
        if reg["certified"]:
            A = c.get("amplitude") or 0
            track = max(c.get("tracking_bound") or [float("nan")])
            how = ([] if reg["filter_weight"] is None else [f"the filter weight ρ_B = {_g(reg['filter_weight'], 6)}"]) \
                + ([f"Υ × {_g(reg['upsilon_scale'])}"] if reg["upsilon_scale"] != 1 else [])
            con.print("[green]Region[/green]: " + (f"with {' and '.join(how)}, " if how else "")
                      + f"Ω = {{V ≤ {_g(c.get('p0'), 4)}}} is invariant and holds the initial states "
                      f"(V₀ = {_g(c.get('V0'), 4)}); ultimately |y_i − y^d| ≤ {_g(track, 4)}"
                      + (f" ({_g(100 * track / A, 4)} % of the leader's amplitude)" if A else "")
                      + ("; with the design's own Q, a, b, π (they give the smaller region than the constants "
                         "above, which maximise the rate)" if reg.get("constants_used") == "design" else ""))
        else:
            con.print(f"[yellow]No region[/yellow] holding the initial states (the rate alone is sound): "
                      f"{escape(reg['reason'] or '')}")
    dw = s.get("dwell")
    if dw:
        c = dw["certificate"] or {}
        if dw["certified"]:
            how = "with the design's gains" if dw["scale"] == 1 else f"with {dw['gains']} × {_g(dw['scale'])}"
            con.print(f"[green]Dwell time {_g(dw['target'])} s[/green] {how}: every schedule of the "
                      f"{c.get('modes')} graphs from graph 1 with switches at least {_g(dw['target'])} s apart is "
                      f"certified (τ_min = {_g(c.get('tau_min'), 4)} s, μ = {_g(c.get('mu'), 4)}, κ = "
                      f"{_g(c.get('kappa'), 4)}; |y_i − y^d| ≤ {_g(max(c.get('tracking_bound') or [float('nan')]), 4)}"
                      f"; docs/check.md §5c)")
        else:
            con.print(f"[yellow]No gains for a dwell time of {_g(dw['target'])} s[/yellow] "
                      f"({len(dw['tried'])} candidates checked): {escape(dw['reason'] or '')}")
    cert = s["certificate"]
    if cert:
        con.print(f"[bold]Certificate ({cert['kind']})[/bold]: {cert['argument']}")
        for it in cert["items"]:
            where = f"agents {_agents(it['agents'])}, q = {it['subsystem']}: " if "agents" in it else \
                (f"agent {it['agent']}: " if it.get("agent") is not None else "")
            con.print(f"• {where}{it.get('binding') or it.get('formula') or it}")
            if "dual" in it and cert["kind"] == "gain_caps":
                d = it["dual"]
                con.print(f"  dual of the limiting LMI: tr Z₂₂ − 1/2 = {_g(d['bound'], 8)} (robust "
                          f"{_g(d['robust_bound'], 8)}; λ_min(Z) = {_g(d['Z_min_eig'], 3)}, "
                          f"λ_min(W) = {_g(d['W_min_eig'], 3)}); proven for this placement: {it['proven']}")
            elif "dual" in it:
                d = it["dual"]
                con.print(f"  limiting LMI at c = s/(λe₁) = {_g(it['c'])}: φ* = {_g(it['phi'])}, optimal margin "
                          f"max_P λ_min = {_g(it['margin'], 8)}; dual bound tr Z₂₂ − 1/2 = {_g(d['bound'], 8)} "
                          f"(robust {_g(d['robust_bound'], 8)}; λ_min(Z) = {_g(d['Z_min_eig'], 3)}, "
                          f"λ_min(W) = {_g(d['W_min_eig'], 3)})")
        if any("dual" in it for it in cert["items"]):
            con.print("  Check it: `mascot synth --json` gives Z; see docs/synth.md (verify.lmi.check_dual).")
    if s["out"]:
        chk = s["check"]
        con.print(f"Wrote [bold]{s['out']}[/bold]; mascot check on it: [bold]{chk['verdict'].upper()}[/bold] "
                  f"(κ = {_g(chk['kappa'], 10)}, rigorous rate = {_g(chk['kappa_rigorous'], 10)})")
        if s["diff"]:
            con.print(s["diff"], markup=False, highlight=False)
