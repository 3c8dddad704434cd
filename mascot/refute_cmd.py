"""The work behind ``mascot refute``: options -> the search of :mod:`mascot.simulate.refute` -> a summary.

Exit codes: 0 when no rate was refuted within the budget (never a proof: "no
counterexample found in region R with N starts"), 1 when a rate was refuted, 6 when
there was nothing to attack (no rate asked is positive: (77) then claims no decay), 2 on
bad input, 3 on a solver failure. The JSON's ``status`` says the same in words.
"""

from __future__ import annotations

from mascot.kernel.errors import UsageError
from mascot.design.values import as_option_number

__all__ = ["run_refute", "print_refute", "RATES", "EXIT"]

#: ``--rate`` choices.
RATES = ("printed", "rigorous", "both")
MAX_STARTS = 200
MAX_SAMPLES = 100_000


def run_refute(design_path, *, rate: str = "both", box: float = 1e6, starts: int = 9, samples: int = 512,
               seed: int = 0, quiet: bool = False, region_test: bool = False) -> tuple[dict, int]:
    """Run ``mascot refute``; return (summary, exit code).

    ``region_test``: the self-test of the region certificate's enclosures instead
    (:func:`mascot.simulate.refute_region.refute_region`).
    """
    from mascot.design.loader import load_design
    from mascot.simulate.refute import refute

    if rate not in RATES:
        raise UsageError(f"expected one of {', '.join(RATES)}, found {rate!r}", option="--rate")
    box = as_option_number(box, "--box", positive=True)  # finite, 1e-12 ... 1e12 (docs/limits.md)
    if not 0 <= seed < 2 ** 63:
        raise UsageError(f"must be an integer from 0 to 2^63 − 1, found {seed}", option="--seed")
    if not 1 <= starts <= MAX_STARTS:
        raise UsageError(f"must be between 1 and {MAX_STARTS}, found {starts}", option="--starts")
    if not 1 <= samples <= MAX_SAMPLES:
        raise UsageError(f"must be between 1 and {MAX_SAMPLES}, found {samples}", option="--samples")
    design = load_design(design_path)
    rates = ("printed", "rigorous") if rate == "both" else (rate,)
    from .screen import Screen

    screen = Screen(quiet)  # on a terminal, with or without --json: every phase a line on stderr
    try:
        if region_test:
            return _region_test(design, starts, samples, seed, screen)
        result = refute(design, rates=rates, region=box, starts=starts, samples=samples, seed=seed,
                        progress=screen.step)
    finally:
        screen.close()
    summary = result.to_json()
    summary["source"] = design.source
    return summary, EXIT[result.status]


def _region_test(design, starts: int, samples: int, seed: int, screen) -> tuple[dict, int]:
    from mascot.simulate.refute_region import refute_region
    from mascot.symbolic.error_coordinates import NotTriangular
    from mascot.verify.check import check_design

    if design.faults:
        raise UsageError("the design schedules [[faults]]: V of (68), hence its region, describes the fault-free "
                         "loop", option="--region")
    report = check_design(design, progress=screen.step)
    try:
        test = refute_region(design, report, samples=samples, starts=min(starts, 10), seed=seed, progress=screen.step)
    except NotTriangular as exc:
        raise UsageError(f"the laws cannot be written in the coordinates of V ({exc})", option="--region") from None
    summary = {"design": design.name, "source": design.source, "verdict": report.verdict,
               "status": "refuted" if test.refuted else "not refuted", "region_test": test.to_json()}
    return summary, 1 if test.refuted else 0


#: Exit code per :attr:`mascot.simulate.refute.Refutation.status`.
EXIT = {"not refuted": 0, "refuted": 1, "nothing to attack": 6}


def print_refute(summary: dict, console=None) -> None:
    """Print the summary of ``mascot refute``."""
    from rich.console import Console
    from rich.markup import escape

    con = console or Console()
    if "region_test" in summary:
        _print_region_test(summary, con)
        return
    con.print(f"[bold]mascot refute[/bold]  {escape(summary['design'])}  ({escape(str(summary['source']))}): "
              f"box R = {summary['box']:g} (t in [0, t_final], every state in [−R, R]), "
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


def _print_region_test(summary: dict, con) -> None:
    from rich.markup import escape

    t = summary["region_test"]
    where = "the certified level p₀" if t["level_kind"] == "p0" else "V₀, V at the initial states (no certified region)"
    con.print(f"[bold]mascot refute --region[/bold]  {escape(summary['design'])}: inside {{V ≤ {t['level']:.4g}}} "
              f"({where}), {t['samples']} samples and {t['starts']} IPOPT starts per signal")
    for s in t["signals"]:
        ratio = "—" if s["ratio"] is None else f"{s['ratio']:.3g}"
        tag = "[bold red]EXCEEDS its supremum[/bold red]" if s["exceeded"] else "inside its supremum"
        con.print(f"  {s['kind']} of agent {s['agent']}, q = {s['subsystem']}: largest found {s['found']:.4g}, "
                  f"supremum {s['bound']:.4g} (found/supremum {ratio}): {tag}")
    con.print("[bold red]The enclosures are wrong: please report it.[/bold red]" if t["refuted"] else
              "No state of the region exceeds a computed supremum (a search, not a proof).")
