"""The work behind ``mascot refute``: options -> the search of :mod:`mascot.simulate.refute` -> a summary.

Exit codes: 0 when no rate was refuted within the budget (never a proof: "no
counterexample found in region R with N starts"), 1 when a rate was refuted, 2 on bad
input, 3 on a solver failure.
"""

from __future__ import annotations

import math

from mascot.design.errors import UsageError

__all__ = ["run_refute", "print_refute", "RATES"]

#: ``--rate`` choices.
RATES = ("printed", "rigorous", "both")
MAX_STARTS = 200
MAX_SAMPLES = 100_000


def run_refute(design_path, *, rate: str = "both", region: float = 1e6, starts: int = 9, samples: int = 512,
               seed: int = 0, quiet: bool = False) -> tuple[dict, int]:
    """Run ``mascot refute``; return (summary, exit code)."""
    from mascot.design.loader import load_design
    from mascot.simulate.refute import refute

    if rate not in RATES:
        raise UsageError(f"expected one of {', '.join(RATES)}, found {rate!r}", option="--rate")
    if not (math.isfinite(region) and region > 0):
        raise UsageError(f"must be a finite number > 0, found {region}", option="--region")
    if not 1 <= starts <= MAX_STARTS:
        raise UsageError(f"must be between 1 and {MAX_STARTS}, found {starts}", option="--starts")
    if not 1 <= samples <= MAX_SAMPLES:
        raise UsageError(f"must be between 1 and {MAX_SAMPLES}, found {samples}", option="--samples")
    design = load_design(design_path)
    rates = ("printed", "rigorous") if rate == "both" else (rate,)
    result = _with_status(lambda say: refute(design, rates=rates, region=region, starts=starts, samples=samples,
                                             seed=seed, progress=say), quiet)
    summary = result.to_json()
    summary["source"] = design.source
    return summary, 1 if result.refuted else 0


def _with_status(fn, quiet: bool):
    if quiet:
        return fn(None)
    from rich.console import Console

    con = Console(stderr=True)
    with con.status("refute") as status:
        return fn(lambda text: status.update(f"refute: {text}"))


def print_refute(summary: dict, console=None) -> None:
    """Print the summary of ``mascot refute``."""
    from rich.console import Console
    from rich.markup import escape

    con = console or Console()
    con.print(f"[bold]mascot refute[/bold]  {escape(summary['design'])}  ({escape(str(summary['source']))}): "
              f"region R = {summary['region']:g} (t in [0, t_final], every state in [−R, R]), "
              f"{summary['samples']} samples, {summary['starts']} IPOPT starts, seed {summary['seed']}")
    for name, r in summary["rates"].items():
        kap = "undefined" if r["kappa"] is None else f"{r['kappa']:.6g}"
        if r["refuted"]:
            e = r["errors"]
            con.print(f"[bold red]{name} κ = {kap}: REFUTED[/bold red] — V̇ + κV − M = {r['g']:.4g} > 0 at "
                      f"t = {r['t']:.6g} s with V = {r['V']:.4g}, V̇ = {r['Vdot']:.4g}, M = {r['M']:.4g} (M from the "
                      "values the theorem's bounds must cover at that state)")
            con.print(f"  errors there: |X¹| = {e['X1']:.4g}, |z| = {e['z']:.4g}, |ε| = {e['epsilon']:.4g}, "
                      f"|W̃| = {e['W_tilde']:.4g}, D̃ᵀPD̃ = {e['D_tilde_P']:.4g}")
            con.print("  integrating the closed loop from it: V "
                      + ("leaves the bound (78): confirmed" if r["trajectory_confirms"] else
                         "stays inside the bound (78) on the horizons tried: not confirmed"))
        else:
            con.print(f"[green]{name} κ = {kap}: not refuted[/green] — {escape(r['note'])}")
