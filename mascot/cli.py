"""The ``mascot`` command line.

Exit codes (every command): 0 success / feasible, 1 a negative answer (not
feasible, diverged), 2 bad input (one line on stderr, no traceback), 3 a solver
failure, 4 an internal error (set ``MASCOT_DEBUG=1`` for the traceback).
Heavy modules are imported inside the commands so ``--help`` stays fast.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from .errors import DesignError, SolverError

__all__ = ["app", "main"]

app = typer.Typer(
    name="mascot",
    help="Design and verification of distributed adaptive NN / HODO consensus controllers "
    "(Jin et al., IEEE Access 2023). With no DESIGN, commands use the embedded paper example.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)

DesignArg = Annotated[
    Optional[Path],
    typer.Argument(help="Design file (TOML). Default: the embedded Section IV example.", show_default=False),
]


@app.callback()
def _root() -> None:
    """Design and verification of distributed adaptive NN / HODO consensus controllers."""


JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object instead of tables.")]


@app.command()
def check(design: DesignArg = None, json_out: JsonOpt = False) -> None:
    """Check Lemma 4, the observer Lyapunov equations (15) and Theorem 1's κ > 0.

    Exit 0 when the design is feasible as printed, 1 when not, 2 on bad input.
    """
    from .loader import load_design
    from .verify.check import check_design

    d = load_design(design)
    report = check_design(d)
    if json_out:
        typer.echo(json.dumps(report.to_json(), indent=2, ensure_ascii=False))
    else:
        from .check_view import print_check

        print_check(report, d)
    raise typer.Exit(0 if report.feasible else 1)


@app.command()
def simulate(
    design: DesignArg = None,
    variant: Annotated[Optional[str], typer.Option("--variant", help="Controller variant (default: the design's).")] = None,
    no_observer: Annotated[bool, typer.Option("--no-observer", help="Simulate without the HODO only.")] = False,
    no_network: Annotated[bool, typer.Option("--no-network", help="Switch the RBF networks off.")] = False,
    t_final: Annotated[Optional[float], typer.Option("--t-final", help="Horizon, s (default: the design's).")] = None,
    step: Annotated[Optional[float], typer.Option("--step", help="Integration step, s (default: the design's).")] = None,
    method: Annotated[str, typer.Option("--method", help="rk4 (fixed step), cvodes or bdf (adaptive).")] = "rk4",
    json_out: JsonOpt = False,
    out: Annotated[Optional[Path], typer.Option(
        "--out", help="Output directory (default: mascot-out/<design>/<variant>).", show_default=False)] = None,
    force: Annotated[bool, typer.Option("--force", help="Write into a non-empty output directory.")] = False,
    no_lyapunov: Annotated[bool, typer.Option("--no-lyapunov", help="Skip the Lyapunov audit of (77).")] = False,
) -> None:
    """Simulate the closed loop: trajectories, Figs. 3-15, metrics, claims, Lyapunov audit.

    Unless --no-observer is given, the same variant is ALSO simulated
    without the observer: the comparison Figs. 8-15 and the claim
    network_only_error_percent come from that second run. Samples every
    1e-3 s (the largest multiple of the step not above it). Writes
    trajectory.npz (trajectory_no_observer.npz), PNG figures,
    lyapunov.png (V, V̇ and −κV + M along the run with the observer) and
    metrics.json into --out, which must be new or empty unless --force.
    Exit 0, 1 when a run diverged, 2 on bad input, 130 after Ctrl-C
    (the samples before it are written).
    """
    from .simulate_cmd import print_simulate, run_simulate

    summary, code = run_simulate(design, variant=variant, observer=not no_observer, network=not no_network,
                                 t_final=t_final, step=step, method=method, out=out, force=force, quiet=json_out,
                                 lyapunov=not no_lyapunov)
    if json_out:
        typer.echo(json.dumps(summary, indent=2, ensure_ascii=False))
    else:
        print_simulate(summary)
    raise typer.Exit(code)


@app.command()
def report(
    design: DesignArg = None,
    output: Annotated[Optional[Path], typer.Option("-o", "--output", help="PDF to write "
                                                   "(default: <design name>-report.pdf).")] = None,
    no_simulate: Annotated[bool, typer.Option("--no-simulate", help="Leave out the simulation section.")] = False,
    backend: Annotated[str, typer.Option("--backend", help="Simulation backend: python.")] = "python",
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing PDF.")] = False,
) -> None:
    """Write the PDF stability report: system, Lemma 4, observers, Theorem 1, claims, simulation, assumptions.

    Exit 0 when the report was written (whatever its verdict), 2 on bad input.
    """
    from .report_cmd import run_report

    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    console = Console(stderr=True)
    with Progress(TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(), console=console,
                  transient=True) as bar:
        tasks: dict[str, int] = {}

        def progress(label: str, t: float, total: float) -> None:
            if label not in tasks:
                tasks[label] = bar.add_task(f"simulating {label}", total=total)
            bar.update(tasks[label], completed=t)

        path, data = run_report(design, output, force=force, simulate=not no_simulate, backend=backend,
                                progress=progress)
    verdict = "feasible" if data["check"]["feasible"] else "NOT feasible"
    typer.echo(f"wrote {path} ({verdict} as printed; κ = {data['check']['kappa']})")


def main(argv: list[str] | None = None) -> None:
    """Entry point of the console script: run the app and map errors to exit codes."""
    try:
        app(args=argv, standalone_mode=True)
    except DesignError as exc:
        _fail(2, f"error: {exc}")
    except SolverError as exc:
        _fail(3, f"solver error: {exc}")
    except KeyboardInterrupt:
        _fail(130, "interrupted")
    except SystemExit:
        raise
    except Exception as exc:  # noqa: BLE001 - the top level maps every failure to a code
        if os.environ.get("MASCOT_DEBUG"):
            raise
        _fail(4, f"internal error: {type(exc).__name__}: {exc} (set MASCOT_DEBUG=1 for a traceback)")


def _fail(code: int, message: str) -> None:
    print(" ".join(message.split()), file=sys.stderr)
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    main()
