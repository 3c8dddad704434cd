"""The work behind ``mascot refute``: options -> the search of :mod:`mascot.simulate.refute` -> a summary.

Exit codes: 0 when no rate was refuted within the budget (never a proof: "no
counterexample found in region R with N starts"), 1 when a rate was refuted, 6 when
there was nothing to attack (no rate asked is positive: (77) then claims no decay), 2 on
bad input, 3 on a solver failure. The JSON's ``status`` says the same in words.
"""

from __future__ import annotations

import math

from mascot.design.errors import UsageError
from mascot.design.limits import MAX_MAGNITUDE

__all__ = ["run_refute", "print_refute", "RATES", "EXIT"]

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
    if region > MAX_MAGNITUDE:  # states beyond it overflow the closed loop's arithmetic (docs/limits.md)
        raise UsageError(f"must be at most {MAX_MAGNITUDE:g}, found {region:g}", option="--region")
    if not 0 <= seed < 2 ** 63:
        raise UsageError(f"must be an integer from 0 to 2^63 − 1, found {seed}", option="--seed")
    if not 1 <= starts <= MAX_STARTS:
        raise UsageError(f"must be between 1 and {MAX_STARTS}, found {starts}", option="--starts")
    if not 1 <= samples <= MAX_SAMPLES:
        raise UsageError(f"must be between 1 and {MAX_SAMPLES}, found {samples}", option="--samples")
    design = load_design(design_path)
    rates = ("printed", "rigorous") if rate == "both" else (rate,)
    from .simulate_cmd import Screen

    screen = Screen(quiet)  # on a terminal, with or without --json: every phase a line on stderr
    try:
        result = refute(design, rates=rates, region=region, starts=starts, samples=samples, seed=seed,
                        progress=screen.step)
    finally:
        screen.close()
    summary = result.to_json()
    summary["source"] = design.source
    return summary, EXIT[result.status]


#: Exit code per :attr:`mascot.simulate.refute.Refutation.status`.
EXIT = {"not refuted": 0, "refuted": 1, "nothing to attack": 6}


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
        elif r["status"] == "nothing to attack":
            con.print(f"[yellow]{name} κ = {kap}: nothing to attack[/yellow] — {escape(r['note'])}")
        else:
            con.print(f"[green]{name} κ = {kap}: not refuted[/green] — {escape(r['note'])}")
    if summary.get("trajectory_note"):
        con.print(f"Trajectory starts: {escape(summary['trajectory_note'])}.")
