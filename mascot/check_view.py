"""Rendering a :class:`~mascot.verify.check.CheckReport` as rich tables."""

from __future__ import annotations

import math

import numpy as np


from rich.console import Console
from rich.markup import escape
from rich.table import Table

from mascot.design.resolved import Design
from mascot.verify.check import CheckReport, agent_list as _agents, group_terms
from mascot.design.claims import KNOWN_CLAIMS

__all__ = ["print_check", "final_poles", "print_poles"]


def _fmt(x: float | None, digits: int = 6) -> str:
    if x is None:
        return "—"
    return f"{x:.{digits}g}".replace("-", "−")


_VERDICT = {"certified": "[bold green]CERTIFIED[/bold green] (a positive rigorous rate and an invariant region "
                         "holding the initial states)",
            "rate-only": "[bold yellow]RATE-ONLY[/bold yellow] (the rigorous rate is positive, but no invariant "
                         "region holding the initial states was established)",
            "printed-only": "[bold yellow]PRINTED-ONLY[/bold yellow] (the paper's inequality holds, the sound one "
                            "does not)",
            "not feasible": "[bold red]NOT FEASIBLE[/bold red]"}


def _ok(flag: bool) -> str:
    return "[green]pass[/green]" if flag else "[red]FAIL[/red]"


def print_digraph(report: CheckReport, con: Console) -> None:
    """The digraph lemma (docs/check.md §1b) and the weights of V (§4f)."""
    dg = report.digraph
    t = Table(title="Directed graph: L̃ = L + H a nonsingular M-matrix, Q = PL̃ + L̃ᵀP ≻ 0", show_header=True)
    for col in ("quantity", "value", ""):
        t.add_column(col)
    t.add_row("min Re λ(L̃) (eigenvalues)", _fmt(float(dg.eigenvalues.real.min())), _ok(dg.m_matrix))
    src = "L̃⁻ᵀ1" if dg.closed_form else "given"
    t.add_row(f"p ({src})", ", ".join(_fmt(float(v), 4) for v in dg.p[:8]) + (" …" if dg.p.size > 8 else ""),
              _ok(bool(np.all(dg.p > 0))))
    t.add_row("λ_min(Q) … λ_max(Q)", f"{_fmt(dg.q_min, 4)} … {_fmt(dg.q_max, 4)}", "")
    t.add_row("Q ≻ 0 (Cholesky)", str(dg.cholesky), _ok(dg.cholesky))
    t.add_row("weights w_i = p_i L̃_ii", ", ".join(_fmt(float(v), 4) for v in dg.weights[:8])
              + (" …" if dg.weights.size > 8 else ""), "")
    if report.digraph_rate is not None:
        t.add_row("λ_min(𝓜) before the q = 1 signals", _fmt(report.digraph_rate.kappa0), "")
    con.print(t)


def print_switching(sw, con: Console) -> None:
    """The switching certificate (docs/check.md §5b): per graph its rate, the jump factors, the dwell time."""
    t = Table(title="Switching schedule: per graph V̇_σ ≤ −κ_σV_σ + M_σ, jumps V_σ' ≤ μV_σ (docs/check.md §5b)")
    for col in ("graph", "in force (s)", "rigorous rate κ_σ"):
        t.add_column(col, justify="right")
    for m in sw.modes:
        when = ", ".join(f"{_fmt(a)}…{'end' if not math.isfinite(b) else _fmt(b)}" for a, b in m.intervals)
        t.add_row(str(m.index), when, _fmt(m.kappa))
    con.print(t)
    if sw.jumps:
        con.print("jump factors μ: " + ", ".join(f"{a} → {b}: {_fmt(mu, 4)}" for a, b, mu in sw.jumps))
    if math.isfinite(sw.mu):
        con.print(f"μ = {_fmt(sw.mu, 4)}, κ = min κ_σ = {_fmt(sw.kappa, 4)}: the average dwell time must exceed "
                  f"ln μ/κ = {_fmt(sw.required_dwell, 4)} s; the schedule's shortest dwell is {_fmt(sw.min_dwell, 4)} s")
    if sw.certified:
        tau = "∞" if not math.isfinite(sw.tau_a) else f"{_fmt(sw.tau_a, 4)} s"
        con.print(f"[green]the schedule is certified[/green] with τ_a = {tau}, N₀ = {sw.N0}: V ≤ {_fmt(sw.p, 4)} "
                  f"throughout (|y_i − y^d| ≤ {_fmt(max(sw.tracking_bound), 4)}), ultimately V ≤ "
                  f"{_fmt(sw.p_final, 4)} in the last graph (|y_i − y^d| ≤ {_fmt(max(sw.tracking_bound_final), 4)})")
    else:
        con.print(f"[yellow]the schedule is not certified[/yellow]: {escape(sw.reason)}")


def print_dwell(dw, con: Console) -> None:
    """The dwell-time certificate (docs/check.md §5c): every schedule of the graphs with a dwell time."""
    head = (f"dwell time (docs/check.md §5c): μ over every pair of the {dw.modes} graphs = {_fmt(dw.mu, 4)}, "
            f"κ = {_fmt(dw.kappa, 4)}")
    if dw.certified:
        con.print(f"{head}; [green]every schedule[/green] of these graphs from graph 1 with switches at least "
                  f"{_fmt(dw.tau, 4)} s apart is certified: V ≤ {_fmt(dw.p, 4)} (|y_i − y^d| ≤ "
                  f"{_fmt(max(dw.tracking_bound), 4)}), ultimately |y_i − y^d| ≤ {_fmt(max(dw.tracking_bound_final), 4)}")
    else:
        con.print(f"{head}; no dwell time is certified: {escape(dw.reason)}")


def print_check(report: CheckReport, design: Design, console: Console | None = None) -> None:
    """Print the check verdict: Lemma 4, observers, C1, κ terms, claims, reasons."""
    con = console or Console()
    lem = report.lemma4
    con.print(f"[bold]mascot check[/bold]  {escape(report.design)}  ({escape(str(report.source))})")
    con.print(f"Verdict: {_VERDICT[report.verdict]}")
    con.print(
        f"N = {design.system.agents}, n = {design.system.order}, m = {design.system.dim}, "
        f"s = {design.system.inputs}, model = {design.system.model}"
    )

    if lem is not None:
        t = Table(title="Lemma 4: L(L̃) = (L + H) ⊗ I_m", show_header=True)
        for col in ("quantity", "value", ""):
            t.add_column(col)
        t.add_row("positive definite", str(lem.positive_definite), _ok(lem.positive_definite))
        t.add_row("λ_min(L(L̃))", _fmt(lem.lambda_min), "")
        t.add_row("λ_max(L(L̃))", _fmt(lem.lambda_max), "")
        t.add_row("λ_max(Δ) = 1/λ_min", _fmt(lem.lambda_max_delta), "")
        t.add_row("identity (20), symbolic", f"residual {_fmt(lem.identity_residual, 3)}", _ok(lem.identity_verified))
        con.print(t)
    if report.digraph is not None:
        print_digraph(report, con)
    if report.switching is not None:
        print_switching(report.switching, con)
    if report.dwell is not None:
        print_dwell(report.dwell, con)

    if report.observers:
        t = Table(title="Observers: K_i^q of (14), Kᵀ P + P K = −Q of (15)")
        for col in ("agents", "q", "max Re λ(K)", "λ(P) min … max", "residual", "scipy vs Kronecker", ""):
            t.add_column(col, justify="right")
        groups: dict[tuple, list] = {}
        for o in report.observers:
            groups.setdefault((id(o.check), o.subsystem), []).append(o)
        for rows in groups.values():
            o, c = rows[0], rows[0].check
            t.add_row(
                _agents([r.agent for r in rows]), str(o.subsystem), _fmt(c.max_real_eig),
                f"{_fmt(c.P_min_eig, 4)} … {_fmt(c.P_max_eig, 4)}", _fmt(c.residual, 2),
                _fmt(c.backend_difference, 2), _ok(c.hurwitz and c.positive_definite),
            )
        con.print(t)

    if report.conditions:
        t = Table(title="Condition C1: λ_min(C_i^1) ≥ (k_i/2) λ_max(Δ) + (λ̄_i^1 + 1)/2")
        for col in ("agents", "lhs", "rhs", "margin", ""):
            t.add_column(col, justify="right")
        cgroups: dict[tuple, list] = {}
        for c in report.conditions:
            cgroups.setdefault((c.name, f"{c.lhs:.12g}", f"{c.rhs:.12g}"), []).append(c)
        for rows in cgroups.values():
            c = rows[0]
            t.add_row(_agents([r.agent for r in rows]), _fmt(c.lhs), _fmt(c.rhs), _fmt(c.lhs - c.rhs), _ok(c.holds))
        con.print(t)

    if report.terms:
        t = Table(title="κ of (77): each term as printed, and the rate that follows from V (68)")
        for col in ("term", "agents", "q", "printed", "rigorous", "formula (printed)"):
            t.add_column(col, justify="right" if col in ("q", "printed", "rigorous") else "left", overflow="fold")
        for row in group_terms(report.terms, report.terms_rigorous):
            term, agents, other = row
            value = _fmt(term.value)
            t.add_row(
                term.term, _agents(agents), "" if term.subsystem is None else str(term.subsystem),
                f"[red]{value}[/red]" if term.value <= 0 else value,
                _fmt(other.value if other else None), _generic(term.formula, term.agent),
            )
        con.print(t)

    if report.claims:
        t = Table(title="Claims: stated vs computed")
        for col in ("claim", "claimed", "computed", ""):
            t.add_column(col)
        for c in report.claims:
            boolean = KNOWN_CLAIMS.get(c.name) is not None and KNOWN_CLAIMS[c.name].kind == "bool"
            show = (lambda v: str(bool(v)).lower()) if boolean else _fmt
            t.add_row(c.name, show(c.claimed), show(c.computed), "[green]agrees[/green]" if c.agrees else "[red]disagrees[/red]")
        con.print(t)

    tracking = {a.variant for a in design.agents} == {"tracking"}  # the rigorous V measures E (docs/check.md §4c)
    for label, b in (("printed κ", report.bounds), ("rigorous rate", report.bounds_rigorous)):
        if b is not None:  # each rate with its own M (docs/check.md §5)
            first = "‖E‖ = ‖X¹ − 1⊗y^d‖" if tracking and b.rigorous else "‖X¹‖"
            con.print(f"{label} {_fmt(b.kappa)}: M = {_fmt(b.M)}; ultimately (79)-(81) {first} ≤ "
                      f"{_fmt(b.X_radius)}, ‖z‖, ‖W̃‖ ≤ {_fmt(b.z_radius)}")
    con.print(f"κ printed = {_fmt(report.kappa)}{_binding(report.binding)}; "
              f"rigorous rate = {_fmt(report.kappa_rigorous)}{_binding(report.binding_rigorous)}")
    _print_region(con, report)
    for r in report.reasons:
        con.print(f"  • {r}")
    region = "" if report.region is None else (", an invariant region holds the initial states"
                                                 if report.region.certified else ", no invariant region")
    con.print(f"Verdict: {_VERDICT[report.verdict].split(' (')[0]}: printed κ {'> 0' if report.feasible else 'not > 0'}, "
              f"rigorous rate {'> 0' if report.feasible_rigorous else 'not > 0'}"
              + (", a term of V̇ is left unbounded" if report.unbounded_terms else "") + region + ".")


def _print_region(con: Console, report: CheckReport) -> None:
    """The region certificate: the invariant level, V at the initial states, the ultimate bounds."""
    r = report.region
    if r is None:
        return
    if not r.certified:
        con.print(f"Region: none established: {escape(r.reason)}")
        return
    A = r.amplitude
    track, cons = max(r.tracking_bound), max(r.consensus_bound)
    pct = (lambda v: f" ({_fmt(100 * v / A, 4)} % of the leader's amplitude {_fmt(A, 4)})") if A > 0 else (
        lambda v: "")
    if r.notes:  # a schedule of graphs (docs/check.md §5b, §5c): V_σ ≤ p across the jumps, not one invariant set
        con.print(f"Region: {escape('; '.join(r.notes))}; V ≤ {_fmt(r.p0, 4)} from the initial states (V₀ = "
                  f"{_fmt(r.V0, 4)}) on, ultimately V ≤ {_fmt(r.p_final, 4)}, so for every agent |y_i − y^d| ≤ "
                  f"{_fmt(track, 4)}{pct(track)} and |z_i¹| ≤ {_fmt(cons, 4)}")
        return
    con.print(f"Region: Ω = {{V ≤ p}} with p = {_fmt(r.p0, 4)} is invariant and holds the initial states "
              f"(V₀ = {_fmt(r.V0, 4)}); ultimately V ≤ {_fmt(r.p_final, 4)}, so for every agent "
              f"|y_i − y^d| ≤ {_fmt(track, 4)}{pct(track)} and |z_i¹| ≤ {_fmt(cons, 4)} "
              f"(rigorous rate {_fmt(r.kappa)}; time enclosed over [0, 10¹⁵ s]; {r.seconds:.2g} s)")


def _binding(term) -> str:
    if term is None:
        return ""
    return f" (binding: {term.term}, agent {term.agent}" + (f", q = {term.subsystem})" if term.subsystem else ")")


def _generic(formula: str, agent: int) -> str:
    """Write a per-agent formula with i in place of the agent number."""
    return formula.replace(f"_{agent}^", "_i^").replace(f"_{agent} ", "_i ").replace(f"k_{agent}", "k_i")


def final_poles(design: Design, at: float) -> dict:
    """``mascot check --poles T``: the poles of the nominal closed loop linearised at t = T of its simulation.

    :func:`mascot.simulate.linearize.linearized_poles` (exact Jacobians by CasADi's AD, time
    frozen), as JSON: the time, the count, the range of real parts, how many lie in the
    right half-plane, and every pole as [re, im], slowest first.
    """
    from mascot.simulate.linearize import linearized_poles

    p = linearized_poles(design, at=at)
    return {"at": float(at), "count": int(p.size), "real_min": float(p.real.min()), "real_max": float(p.real.max()),
            "unstable": int((p.real > 0).sum()), "values": [[float(z.real), float(z.imag)] for z in p]}


def print_poles(poles: dict, report: CheckReport, console: Console | None = None) -> None:
    """The poles of :func:`final_poles` in one line, beside the rates of Theorem 1."""
    con = console or Console()
    where = (f"{poles['unstable']} in the right half-plane" if poles["unstable"] else "all in the left half-plane")
    con.print(f"Linearised at t = {_fmt(poles['at'])} s of its simulation (time frozen): {poles['count']} poles, real "
              f"parts from {_fmt(poles['real_min'], 4)} to {_fmt(poles['real_max'], 4)}, {where}; beside κ as printed "
              f"{_fmt(report.kappa)} and the rigorous rate {_fmt(report.kappa_rigorous)} (a frozen-time linearisation "
              "of a time-varying loop proves nothing by itself).")
