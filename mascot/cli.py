"""The ``mascot`` command line.

Exit codes (every command): 0 success / certified, 1 a negative answer (not
certified, diverged), 2 bad input (one line on stderr, no traceback), 3 a solver
failure, 4 an internal error (set ``MASCOT_DEBUG=1`` for the traceback), 5 an external
tool failed (the C compiler, make, the cross toolchain, QEMU: named, with the last line
it printed), 130 interrupted.
Heavy modules are imported inside the commands so ``--help`` stays fast.
"""

from __future__ import annotations

import inspect
import json
import os
import sys
from pathlib import Path
from collections.abc import Callable
from typing import Annotated, Literal, NoReturn, Optional

import typer
from typer.core import TyperCommand, TyperGroup

from mascot.kernel.errors import ContradictionError, DesignError, SolverError, ToolError, UsageError
from mascot.warning_lines import install as install_warning_lines

__all__ = ["app", "main"]

app = typer.Typer(
    name="mascot",
    help="Design and verification of distributed adaptive NN / HODO consensus controllers "
    "(Jin et al., IEEE Access 2023). With no DESIGN, commands use the embedded paper example.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)

#: The choices the help lists (tests/cli/test_latency.py checks them against the library's).
Variant = Literal["as-printed", "tracking"]
Backend = Literal["python", "c", "auto"]
Method = Literal["rk4", "rk45", "rodas5p", "auto", "vern6", "cvodes", "bdf"]


def _no_bool_placeholder(params: list) -> list:
    for p in params:
        if getattr(p, "is_flag", False) and p.metavar is None:
            p.metavar = ""  # typer shows the metavar, when one is set, instead of "<bool>"
    return params


class _Command(TyperCommand):
    """A command whose flags show no ``<bool>`` placeholder in ``--help`` (typer's rich help prints one)."""

    def get_params(self, ctx):  # noqa: ANN001, ANN201 - click's signature
        return _no_bool_placeholder(super().get_params(ctx))


class _Group(TyperGroup):
    """The ``mascot`` group, its ``--help`` without ``<bool>``."""

    def get_params(self, ctx):  # noqa: ANN001, ANN201 - click's signature
        return _no_bool_placeholder(super().get_params(ctx))


DesignArg = Annotated[
    Optional[Path],
    typer.Argument(help="Design file (TOML). Default: the embedded Section IV example.", show_default=False),
]


@app.callback()
def _root() -> None:
    """Design and verification of distributed adaptive NN / HODO consensus controllers."""


JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object instead of tables.")]
QuietOpt = Annotated[bool, typer.Option("--quiet", "-q", help="No progress lines on stderr.")]
AgentsOpt = Annotated[Optional[str], typer.Option(
    "--agents", metavar="LIST", help="Agents the per-agent figures draw: numbers such as 1,5,9, or all (default: "
    "every agent up to five, else the pinned, the worst and the best; a summary figure covers all).")]


@app.command()
def check(design: DesignArg = None, json_out: JsonOpt = False,
          printed: Annotated[bool, typer.Option("--printed", help="Exit 0 when the paper's printed inequality "
                                                "holds (κ of (77) > 0), even if the sound one does not.")] = False,
          poles: Annotated[float | None, typer.Option(
              "--poles", metavar="SECONDS", help="Also simulate the nominal closed loop to this time and print the "
              "poles of its linearisation there (frozen time, exact Jacobians: mascot.linearize) beside the rates.",
          )] = None,
          ) -> None:
    """Check Lemma 4, the observer equations (15), Theorem 1 and a region: certified, rate-only, printed-only, not feasible.

    Exit 0 when the design is certified (the rigorous rate is positive, nothing in V̇ is
    left unbounded, and an invariant sublevel set of V holds the initial states), 1 when
    not, 2 on bad input. With --printed: exit 0 when the printed κ > 0 (the meaning
    before the verdicts).
    """
    from mascot.design.loader import load_design
    from mascot.verify.check import check_design

    from .screen import Screen

    d = load_design(design)
    if poles is not None and not (poles >= 0 and poles < float("inf")):
        raise UsageError(f"must be a time >= 0 in seconds, found {poles!r}", option="--poles")
    screen = Screen()
    try:
        report = check_design(d, progress=screen.step)
        if poles is not None:
            from .check_view import final_poles

            screen.step(f"linearising at t = {poles:g} s (simulating the nominal closed loop)")
            linear = final_poles(d, poles)
    finally:
        screen.close()
    if json_out:
        typer.echo(json.dumps({**report.to_json(), **({"poles": linear} if poles is not None else {})},
                              indent=2, ensure_ascii=False))
    else:
        from .check_view import print_check, print_poles

        print_check(report, d)
        if poles is not None:
            print_poles(linear, report)
    raise typer.Exit(0 if (report.feasible if printed else report.certified) else 1)


@app.command()
def simulate(
    design: DesignArg = None,
    variant: Annotated[Optional[Variant], typer.Option("--variant", help="Controller variant (default: the design's).")] = None,
    no_observer: Annotated[bool, typer.Option("--no-observer", help="Simulate without the HODO only.")] = False,
    no_network: Annotated[bool, typer.Option("--no-network", help="Switch the RBF networks off.")] = False,
    t_final: Annotated[Optional[float], typer.Option("--t-final", help="Horizon, s (default: the design's).")] = None,
    step: Annotated[Optional[float], typer.Option("--step", help="Integration step, s (default: the design's).")] = None,
    output_step: Annotated[Optional[float], typer.Option("--output-step", help="Sample spacing, s, a multiple of "
                                                         "the step (default: the largest multiple not above "
                                                         "1e-3 s).")] = None,
    method: Annotated[Method, typer.Option("--method", help="rk4 (fixed step, both backends), rk45 (adaptive "
                                           "Dormand-Prince, c), rodas5p (adaptive Rosenbrock with the sparse "
                                           "closed-loop Jacobian, for stiff designs, c), auto (rk45 while not stiff, "
                                           "rodas5p while stiff, c), vern6 (adaptive Verner 6(5), for tight "
                                           "tolerances, c), cvodes or bdf (adaptive, python).")] = "rk4",
    json_out: JsonOpt = False,
    out: Annotated[Optional[Path], typer.Option(
        "--out", help="Output directory (default: <design>-simulation/<variant> in the current folder).",
        show_default=False)] = None,
    force: Annotated[bool, typer.Option("--force", help="Write into a non-empty output directory.")] = False,
    no_lyapunov: Annotated[bool, typer.Option("--no-lyapunov", help="Skip the Lyapunov audit of (77).")] = False,
    backend: Annotated[Backend, typer.Option("--backend", help="python (CasADi), c (generated and compiled "
                                             "simulator, cached) or auto: c when a C compiler is found and the run "
                                             "is long enough, else python.")] = "auto",
    full_trajectory: Annotated[bool, typer.Option("--full-trajectory", help="Store the trajectories in float64 "
                                                  "with the closed-loop state w (default float32, and w only up to "
                                                  "1e7 samples × states; metrics always use the full-precision "
                                                  "run).")] = False,
    agents: AgentsOpt = None,
    quiet: QuietOpt = False,
) -> None:
    """Simulate the closed loop: trajectories, Figs. 3-15, metrics, claims, Lyapunov audit.

    Unless --no-observer is given, the same variant is ALSO simulated
    without the observer: the comparison Figs. 8-15 and the claim
    network_only_error_percent come from that second run. Samples every
    1e-3 s (the largest multiple of the step not above it; --output-step
    to choose). Writes
    trajectory.npz (trajectory_no_observer.npz; float32 unless
    --full-trajectory), PNG figures, lyapunov.png (V, V̇ and −κV + M along
    the run with the observer) and metrics.json into --out (default
    <design>-simulation/<variant> here), which must be new or empty unless
    --force. The output names the backend that ran (--backend auto: the
    compiled simulator when a C compiler is found and the run is long enough).
    Exit 0, 1 when a run diverged, 2 on bad input, 130 after Ctrl-C
    (the samples before it are written).
    """
    from .simulate_cmd import run_simulate
    from .simulate_view import print_simulate

    summary, code = run_simulate(design, variant=variant, observer=not no_observer, network=not no_network,
                                 t_final=t_final, step=step, method=method, out=out, force=force,
                                 quiet=quiet, lyapunov=not no_lyapunov, backend=backend,
                                 full_trajectory=full_trajectory, agents=agents, output_step=output_step)
    _emit(summary, code, json_out, print_simulate)


@app.command()
def report(
    design: DesignArg = None,
    output: Annotated[Optional[Path], typer.Option("-o", "--output", help="PDF to write "
                                                   "(default: <design name>-report.pdf).")] = None,
    no_simulate: Annotated[bool, typer.Option("--no-simulate", help="Leave out the simulation section.")] = False,
    backend: Annotated[Backend, typer.Option("--backend", help="Simulation backend: python, c, or auto (c when a "
                                             "C compiler is found).")] = "auto",
    method: Annotated[Method, typer.Option("--method", help="The simulations' integrator, as for mascot simulate: "
                                           "rk4 at the design's step (default), or rk45, rodas5p, auto, vern6 (adaptive, "
                                           "c: for long runs of large designs), cvodes or bdf (python).")] = "rk4",
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing PDF.")] = False,
    sweeps: Annotated[Optional[list[Path]], typer.Option(
        "--sweep", metavar="RESULTS", help="Sweep results (.parquet or .csv of mascot sweep) to summarise in the "
        "Sweep section; repeatable.", show_default=False)] = None,
    refute: Annotated[bool, typer.Option("--refute", help="Also search for a state that breaks (77) (mascot "
                                         "refute, default budget) and show it on page 1 with V leaving the "
                                         "bound.")] = False,
    agents: AgentsOpt = None,
    fmu: Annotated[bool, typer.Option("--fmu", help="Also build the FMI 2.0 FMUs (as mascot codegen does) and say "
                                      "in the generated-code section which were built and how FMPy validated "
                                      "them.")] = False,
    quiet: QuietOpt = False,
) -> None:
    """Write the PDF stability report: system, Lemma 4, observers, Theorem 1, claims, simulation, sweep, assumptions.

    Exit 0 when the report was written (whatever its verdict), 2 on bad input
    (including a --sweep file that is missing or not a results file).
    """
    from .report_cmd import run_report
    from .screen import Screen

    screen = Screen(quiet)  # its first line appears at the first phase, so a bad design prints only its error
    try:
        path, data = run_report(design, output, force=force, simulate=not no_simulate, backend=backend,
                                screen=screen, sweeps=sweeps or (), refute=refute, agents=agents, fmu=fmu,
                                method=method)
    finally:
        screen.close()
    used = data.get("simulation_backend")
    typer.echo(f"wrote {path} (verdict: {data['check']['verdict']}; κ as printed = {data['check']['kappa']}, "
               f"rigorous rate = {data['check']['kappa_rigorous']}"
               + (f"; simulations on the {used} backend" if used else "") + ")")


@app.command()
def refute(
    design: DesignArg = None,
    rate: Annotated[Literal["printed", "rigorous", "both"], typer.Option(
        "--rate", help="The rate to attack: printed, rigorous or both.")] = "both",
    box: Annotated[float, typer.Option("--box", help="R: search t in [0, t_final] and every closed-loop "
                                       "state in [−R, R].")] = 1e6,
    region: Annotated[bool, typer.Option("--region", help="Instead: search the certified region {V ≤ p₀} (or "
                                         "{V ≤ V₀}) for states where a signal exceeds the supremum the "
                                         "certificate computed (a self-test of its enclosures).")] = False,
    starts: Annotated[int, typer.Option("--starts", help="IPOPT starts per rate (per signal with --region).")] = 9,
    samples: Annotated[int, typer.Option("--samples", help="Random states sampled per rate (per signal with "
                                         "--region).")] = 512,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the samples and directions.")] = 0,
    json_out: JsonOpt = False,
) -> None:
    """Search for a state where V̇ + κV − M > 0, breaking (77) for the printed κ or the rigorous rate.

    M is taken at that state: the smallest M for which the theorem's hypotheses hold
    there. Exit 0 when nothing was refuted (no counterexample found in the box with
    these starts: not a proof), 1 when a rate was refuted, 6 when there was nothing to
    attack (no rate asked is positive), 2 on bad input. With --region: exit 1 when a
    state of the region exceeds a computed supremum (a defect of the certificate), else 0.
    """
    from .refute_cmd import print_refute, run_refute

    summary, code = run_refute(design, rate=rate, box=box, starts=starts, samples=samples, seed=seed,
                               region_test=region)
    _emit(summary, code, json_out, print_refute)


@app.command()
def synth(
    design: DesignArg = None,
    gains: Annotated[bool, typer.Option("--gains", help="Also search gains (C, Υ, observer poles, Γ, λ).")] = False,
    out: Annotated[Optional[Path], typer.Option("-o", "--out", help="Write the design with the constants found.",
                                                show_default=False)] = None,
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing -o file.")] = False,
    a_max: Annotated[Optional[float], typer.Option("--a-max", help="Cap on a_i^q (default 100).")] = None,
    pi_max: Annotated[Optional[float], typer.Option("--pi-max", help="Cap on π_i^q (default 100).")] = None,
    target_kappa: Annotated[Optional[float], typer.Option(
        "--target-kappa", help="With --gains: the κ to reach (default: min k_i within the gain caps).")] = None,
    solver: Annotated[Literal["clarabel", "scs"], typer.Option(
        "--solver", help="clarabel or scs (the other is the fallback).")] = "clarabel",
    rigorous: Annotated[bool, typer.Option("--rigorous", help="Optimise the rigorous rate instead of the printed κ.")] = False,
    dwell: Annotated[Optional[float], typer.Option(
        "--dwell", help="With --rigorous, for a schedule of graphs: the gains C that certify every schedule of its "
                        "graphs switching at most once per DWELL seconds (docs/check.md §5c).")] = None,
    json_out: JsonOpt = False,
) -> None:
    """Find the constants P, a, b, π of Theorem 1 (and with --gains, gains) that make κ > 0.

    Exit 0 found, 1 certified impossible for the given gains (or no gains within the
    caps), 2 bad input, 3 solver failure. See docs/synth.md.
    """
    from .screen import Screen
    from .synth_cmd import print_synth, run_synth

    screen = Screen()  # every phase a line on stderr (on a terminal), with --json too
    try:
        summary, code = run_synth(design, gains=gains, out=out, force=force, a_max=a_max, pi_max=pi_max,
                                  target_kappa=target_kappa, solver=solver, rigorous=rigorous, dwell=dwell,
                                  progress=screen.step)
    finally:
        screen.close()
    _emit(summary, code, json_out, print_synth)


@app.command()
def codegen(
    design: DesignArg = None,
    out: Annotated[Path, typer.Option("-o", "--out", help="Folder to write (new or empty unless --force).")] = ...,
    build: Annotated[bool, typer.Option("--build", help="Compile, run the example and validate against CasADi.")] = False,
    force: Annotated[bool, typer.Option("--force", help="Write into a non-empty folder.")] = False,
    single: Annotated[bool, typer.Option("--float", help="casadi_real = float in the controller library.")] = False,
    variant: Annotated[Optional[Variant], typer.Option("--variant", help="Controller variant (default: the design's).")] = None,
    no_observer: Annotated[bool, typer.Option("--no-observer", help="Generate without the HODO.")] = False,
    no_network: Annotated[bool, typer.Option("--no-network", help="Generate without the RBF networks.")] = False,
    horizon: Annotated[Optional[float], typer.Option("--validation-horizon", help="Seconds of closed loop "
                                                     "compared with CasADi (default 1, or the design's if shorter).")] = None,
    full: Annotated[bool, typer.Option("--full-validation", help="Compare over the design's whole horizon.")] = False,
    target: Annotated[Optional[str], typer.Option("--target", help="Also write a Cortex-M test image: cortex-m4f "
                                                  "(single-precision FPU) or cortex-m3 (no FPU); with --build, run "
                                                  "it in qemu-system-arm and compare with the host.")] = None,
    fmu: Annotated[bool, typer.Option("--fmu", help="Also write FMI 2.0 co-simulation FMUs: the closed loop and "
                                      "each agent's controller (needs FMPy: pip install 'mascot[fmu]'); with "
                                      "--build, compile, zip and check them with FMPy.")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Generate C code of the controllers (one per distinct agent), a simulator, Makefile and CMakeLists.txt.

    With --build: make, run ./mascot_example, and print the two validation
    figures (compiled controller vs CasADi on 1000 random inputs, compiled
    closed loop vs the CasADi RK4 backend). Exit 0, 1 when a figure is
    above its tolerance, 2 on bad input, 3 when the build fails. With --target
    and --build also the target image in QEMU: outputs vs the host build,
    flash, RAM, stack and instructions per update of each controller. With
    --fmu also <name>_closed_loop.fmu and <name>_controller_<i>.fmu (with
    --build: compiled, zipped, validated by fmpy.validate_fmu and the closed-loop
    FMU compared with the compiled simulator).
    """
    from .codegen_cmd import print_codegen, run_codegen

    summary, code = run_codegen(design, out, build=build, force=force, real="float" if single else "double",
                                variant=variant, observer=not no_observer, network=not no_network,
                                validation_horizon=horizon, full=full, target=target, fmu=fmu)
    from mascot.simulate.trajectory import json_safe

    _emit(json_safe(summary), code, json_out, print_codegen)


@app.command()
def sweep(
    sweep_file: Annotated[Path, typer.Argument(metavar="SWEEP", help="Sweep file (TOML), see docs/sweep.md.")],
    output: Annotated[Optional[Path], typer.Option("-o", "--output", help="Results: .parquet or .csv "
                                                   "(default: <SWEEP>.results.parquet).", show_default=False)] = None,
    scheduler: Annotated[Optional[str], typer.Option("--scheduler", help="Address of a running dask scheduler, "
                                                     "e.g. tcp://10.0.0.5:8786 (default: a LocalCluster).",
                                                     show_default=False)] = None,
    workers: Annotated[Optional[int], typer.Option("--workers", help="LocalCluster worker processes "
                                                   "(default: CPU count, at most 8).", show_default=False)] = None,
    serial: Annotated[bool, typer.Option("--serial", help="Run the cases in this process, without dask.")] = False,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing -o file that is not this sweep's "
                                        "(no <OUTPUT>.cases.jsonl beside it).")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Run a parameter sweep or Monte Carlo campaign of check / simulate cases on Dask.

    One row per case (varied values, feasible, κ, binding term, final-window
    errors, diverged, wall time, error, hash) in the results file, written as
    the cases finish to <OUTPUT>.cases.jsonl; a rerun skips finished cases. An
    existing OUTPUT without that journal is replaced only with --force.
    Exit 0 when the sweep ran (failed cases are recorded), 2 on bad input.
    """
    from mascot.sweep.run import run_sweep

    if json_out:
        summary = run_sweep(sweep_file, output, scheduler=scheduler, workers=workers, serial=serial, force=force)
        typer.echo(json.dumps(summary, indent=2, ensure_ascii=False))
        raise typer.Exit(0)
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, \
        TimeRemainingColumn

    console = Console(stderr=True)
    bar = Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                   TimeRemainingColumn(), console=console, transient=True)
    task: list[int] = []

    def progress(done: int, total: int) -> None:
        if not task:
            bar.start()
            task.append(bar.add_task("sweep", total=total))
        bar.update(task[0], completed=done, total=total)

    try:
        summary = run_sweep(sweep_file, output, scheduler=scheduler, workers=workers, serial=serial,
                            progress=progress, force=force)
    finally:
        if task:
            bar.stop()
    rate = summary["cases_per_second"]
    typer.echo(f"{summary['cases']} cases ({summary['ran']} ran, {summary['skipped']} already done) on "
               f"{summary['cluster']}: {summary['certified']} certified, {summary['feasible']} feasible as printed, "
               f"{summary['diverged']} diverged, "
               f"{summary['failed']} failed otherwise" + (f"; {rate:.2f} cases/s" if rate else "")
               + (f"; {summary['simulators_built']} simulator build(s)" if summary["simulators_built"] else ""))
    typer.echo(f"wrote {summary['output']}" + (f" and {summary['figure']}" if summary["figure"] else ""))
    raise typer.Exit(0)


app.info.cls = _Group  # the group's own --help, too
def _reflow(doc: str | None) -> str | None:
    """A docstring as --help prints it: each paragraph one line, wrapped by the terminal, not broken mid-sentence."""
    if doc is None:
        return None
    paragraphs = inspect.cleandoc(doc).split("\n\n")
    return "\n\n".join(" ".join(line.strip() for line in p.splitlines()) for p in paragraphs)


for _info in app.registered_commands:  # every command: flags without "<bool>" in --help
    if _info.cls in (None, TyperCommand):
        _info.cls = _Command
    if _info.help is None and _info.callback is not None:
        _info.help = _reflow(_info.callback.__doc__)


def _emit(summary: dict, code: int, json_out: bool, view: Callable[[dict], None]) -> NoReturn:
    """Print a command's summary as one JSON object or with its rich view, and exit with ``code``."""
    if json_out:
        typer.echo(json.dumps(summary, indent=2, ensure_ascii=False))
    else:
        view(summary)
    raise typer.Exit(code)


def main(argv: list[str] | None = None) -> None:
    """Entry point of the console script: run the app and map errors to exit codes."""
    install_warning_lines()  # every warning one line (numpy's and scipy's too), never Python's raw block
    try:  # typer >= 0.29 vendors click: its command line raises these classes, not click's
        from typer._click import exceptions as click
    except ImportError:  # pragma: no cover - older typer on click
        from click import exceptions as click

    try:
        code = app(args=sys.argv[1:] if argv is None else argv, prog_name="mascot", standalone_mode=False)
        if code == 130:  # typer turns a KeyboardInterrupt into exit code 130, silently
            _fail(130, "interrupted")
        sys.exit(code if isinstance(code, int) else 0)
    except click.NoArgsIsHelpError as exc:  # bare "mascot": the help, as before
        print(exc.ctx.get_help() if exc.ctx is not None else str(exc))
        sys.exit(2)
    except click.UsageError as exc:  # a malformed command line: one line, naming the option
        _fail(2, f"error: {exc.format_message()}" + (f" (see: mascot {exc.ctx.info_name} --help)"
                                                     if exc.ctx is not None and exc.ctx.parent is not None else ""))
    except click.ClickException as exc:
        _fail(exc.exit_code, f"error: {exc.format_message()}")
    except typer.Abort:
        _fail(130, "interrupted")
    except (DesignError, UsageError) as exc:
        _fail(2, f"error: {exc}")
    except ToolError as exc:
        _fail(5, f"tool error: {exc}")
    except ContradictionError as exc:
        _fail(4, f"error: {exc}")
    except SolverError as exc:
        _fail(3, f"solver error: {exc}")
    except KeyboardInterrupt:
        _fail(130, "interrupted")
    except SystemExit:
        raise
    except Exception as exc:  # noqa: BLE001 - the top level maps every failure to a code
        if os.environ.get("MASCOT_DEBUG"):
            raise
        if type(exc).__name__ in ("LinAlgError", "OverflowError", "FloatingPointError"):  # numpy / scipy / math
            _fail(2, f"error: numerical failure ({type(exc).__name__}: {exc}): the design's numbers are beyond what "
                     "the analysis can certify (limits: docs/limits.md)")
        _fail(4, f"internal error: {type(exc).__name__}: {exc} (set MASCOT_DEBUG=1 for a traceback)")


def _fail(code: int, message: str) -> None:
    print(" ".join(message.split()), file=sys.stderr)
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    main()
