"""The work behind ``mascot report``: options -> the report's sections -> one PDF.

The sections live in :mod:`mascot.reports`: the simulation section
(:mod:`mascot.reports.simulation_section`; the design's horizon and step, fixed-step
RK4 on CasADi or the compiled simulator), the "Generated code" section
(:mod:`mascot.reports.codegen_section`, when a C compiler is available), the synthesis
section and one "Sweep" section per ``--sweep`` results file
(:mod:`mascot.reports.sweep_section`).
"""

from __future__ import annotations

import functools

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Callable

from mascot.kernel.errors import UsageError

__all__ = ["run_report"]


def run_report(design_path: Path | None, out: Path | None, *, force: bool, simulate: bool, backend: str,
               progress: Callable[[str, float, float], None] | None = None,
               sweeps: Sequence[Path] = (), screen: Any = None,
               refute: bool = False, agents: str | None = None, fmu: bool = False,
               method: str = "rk4") -> tuple[Path, dict[str, Any]]:
    """Write the report; return (path, its data).

    Independent work runs concurrently where that is safe: the synthesis section in a
    second process (``spawn``; CasADi is not thread-safe, processes are) while this one
    checks the design, simulates, audits and draws; the generated-code section and the
    sections' figures stay here. With ``screen`` (:class:`mascot.screen.Screen`)
    every phase shows a line: compiling the simulators, each simulation, the audit and
    figures after the runs of a variant, the synthesis, the generated code, the sweeps.
    (The typesetting and the graph figure run inside
    :func:`mascot.reports.pdf.build_report`, which takes no status hook; they take
    well under a second here.)

    Parameters
    ----------
    design_path : Path, optional
        The design file (None: the embedded paper example).
    out : Path, optional
        The PDF (default ``<design name>-report.pdf``).
    force : bool
        Overwrite an existing PDF.
    simulate : bool
        Run the simulation (and generated-code) sections.
    backend : str
        Simulation backend, one of :data:`mascot.simulate.backends.BACKEND_CHOICES`
        (``"auto"``: :func:`mascot.simulate.backends.resolve_backend`). The backend used is the
        returned data's ``"simulation_backend"``.
    progress : callable(label, t, t_final), optional
        Called as the simulations advance (besides ``screen``).
    sweeps : sequence of Path
        Sweep results files (``mascot sweep -o``), each summarised in the Sweep section.
        They are read and checked before anything runs.
    screen : Screen, optional
        Where the phases are shown (default: nowhere).
    agents : str, optional
        ``--agents``: the agents the simulation figures draw ("3,17" or "all";
        :mod:`mascot.simulate.agent_selection`).
    fmu : bool
        ``--fmu``: also build the FMI 2.0 FMUs (``mascot codegen --fmu --build`` in a
        temporary folder) and say in the generated-code section which were built and how
        FMPy validated them.
    method : str
        ``--method``: the simulations' integrator (:data:`mascot.simulate.backends.METHODS` of
        the backend used; default ``"rk4"`` at the design's step). The section says which.

    Raises
    ------
    DesignError
        On bad input (``--sweep`` for a results file that is missing or not one).
    """
    from mascot.design.loader import load_design
    from mascot.reports.pdf import build_report, report_timestamp
    from mascot.reports.sweep_section import read_results, sweep_section
    from mascot.kernel.files import check_replaceable, check_writable
    from mascot.reports.simulation_section import simulation_section
    from mascot.simulate.backends import check_backend, resolve_backend, run_work

    from .figure_process import FigureProcess
    from .screen import Screen
    from .simulate_cmd import sanitise

    from mascot.simulate.agent_selection import parse_agents

    design = load_design(design_path)
    requested = parse_agents(agents, len(design.agents))
    if fmu:
        if not simulate:
            raise UsageError("needs the generated-code section, which --no-simulate leaves out", option="--fmu")
        from mascot.deploy.fmu.writer import check_fmu_design, check_platform, fmi_headers

        fmi_headers()  # FMPy installed, the platform and the design fit: before anything runs
        check_platform()
        check_fmu_design(design)
    T, h = design.simulation.t_final, design.simulation.step
    used, reason = resolve_backend(design, backend, method, work=run_work(design, T, h))
    check_backend(design, used, method)
    if simulate:
        from mascot.reports.simulation_section import check_runs

        check_runs(design, used)  # what the section's runs would keep, before any of them starts
    text = design.text
    out = Path(out) if out is not None else Path(f"{sanitise(design.name)}-report.pdf")
    check_replaceable(out, option="--output", force=force)
    check_writable(out, option="--output")  # before the simulations, not after them
    report_timestamp()  # a malformed SOURCE_DATE_EPOCH is refused before the work too
    tables = [read_results(p) for p in sweeps]  # bad --sweep input fails before the simulations run
    from mascot.reports.codegen_section import cached_report_section

    screen = screen if screen is not None else Screen(quiet=True)
    side = _SynthesisProcess(design_path, screen)
    # the simulation section's figures are drawn in a second process while this one audits (it starts up now)
    figures = FigureProcess() if simulate else None
    try:
        from mascot.verify.check import check_design

        with screen.phase("checking Lemma 4, Theorem 1 and the region"):
            report = check_design(design)
        if simulate and used == "c":
            _build_simulators(design, screen)
        section = functools.partial(simulation_section, agents=requested, method=method,
                                    draw=None if figures is None else figures.offer, check=report)
        sim = (lambda work: _simulations(design, work, progress, used, screen, section)) if simulate else None

        def gen(work):
            with screen.phase("generated code: build and validation against CasADi"):
                section = cached_report_section(design)
            if fmu:
                with screen.phase("FMI 2.0 FMUs: build and validation with FMPy"):
                    section["text"] += " " + _fmu_text(design_path, work)
            return section

        def sweep(work, t, i):
            with screen.phase(f"sweep section {i}"):
                return sweep_section(t, work, i)

        data = build_report(design, text, out, force=force, simulation=sim, codegen=gen if simulate else None,
                            synthesis=lambda work: side.result(),
                            sweeps=[lambda work, t=t, i=i: sweep(work, t, i) for i, t in enumerate(tables, 1)],
                            refute=(lambda work: _refute(design, work, screen)) if refute else None, report=report,
                            draw=None if figures is None else figures.offer)
    finally:
        side.stop()
        if figures is not None:
            figures.stop()
    if simulate:
        data["simulation_backend"] = used
        data["simulation_backend_reason"] = reason or None
    return out, data


def _refute(design, work: Path, screen) -> dict[str, Any]:
    """The counterexample section (``--refute``): :func:`mascot.reports.refute_section.refute_section`."""
    from mascot.reports.refute_section import refute_section

    if screen is None:
        return refute_section(design, work)
    with screen.phase("refute: searching for a state that breaks (77)"):
        return refute_section(design, work)


def _variants(design) -> list[str]:
    """The variants the simulation section runs (its own rule: the design's, and tracking after as-printed)."""
    first = design.agents[0].variant
    return [first, "tracking"] if first == "as-printed" else [first]


def _build_simulators(design, screen) -> None:
    """Compile (or find in the cache) the C simulator of every run of the simulation section, each a phase."""
    from mascot.simulate.compiled.build_cache import cached_build

    for variant in _variants(design):
        for obs in (True, False):
            with screen.phase(f"compiling the C simulator ({variant}, {'with' if obs else 'without'} observer)"):
                cached_build(design, variant=variant, observer=obs, network=True)


def _fmu_text(design_path, work: Path) -> str:
    """Build the FMUs (``mascot codegen --fmu --build`` into ``work``) and word what FMPy found."""
    from .codegen_cmd import fmu_lines, run_codegen

    summary, _ = run_codegen(design_path, work / "fmu-project", build=True, force=False, fmu=True)
    lines = [line.strip() for line in fmu_lines(summary["fmu"])]
    lines[0] = lines[0].replace("(binaries/linux64)", "built by mascot codegen --fmu --build (binaries/linux64)")
    return " ".join(line.rstrip(".") + "." for line in lines)


def _simulations(design, work: Path, progress, backend: str, screen, section) -> dict[str, Any]:
    """The simulation section with a line per phase.

    Each simulation shows its bar (the section's ``progress`` callback); the work the
    section does between and after the runs of a variant (the Lyapunov audit, the
    figures) shows as one phase, from the end of a variant's last run until the next
    run starts or the section returns.
    """
    tasks: dict[str, int | None] = {}
    running: list[int | None] = []  # the open phases: a run's bar, or the work after a variant's runs

    def close() -> None:
        while running:
            screen.done(running.pop())

    def cb(label: str, t: float, total: float) -> None:
        if progress is not None:
            progress(label, t, total)
        if label not in tasks:
            close()
            tasks[label] = screen.start(f"simulating {label} ({backend})", total=total)
            running.append(tasks[label])
        screen.advance(tasks[label], t)
        if t >= total * (1 - 1e-9) and tasks[label] in running:
            close()
            if label.endswith("without observer"):
                running.append(screen.start(f"Lyapunov audit and figures ({label.split(',')[0]})"))

    try:
        return section(design, work, cb, backend)
    finally:
        close()


def _synthesis_child(conn, design_path) -> None:
    """The synthesis section in the second process: send ``(True, data)`` or ``(False, exception)``."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides, and ends this process
    from .background import send_outcome

    def compute():
        from mascot.design.loader import load_design
        from mascot.kernel.result_cache import cached_result
        from mascot.reports.synthesis_section import synthesis_section

        design = load_design(design_path)  # the section depends on the design's text and the tool only
        return cached_result("report-synthesis", design.text_sha256, lambda: synthesis_section(design))

    send_outcome(conn, compute)


class _SynthesisProcess:
    """The synthesis section computed in a ``spawn`` process started now (it needs nothing of the others)."""

    def __init__(self, design_path: Path | None, screen) -> None:
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")
        self._conn, theirs = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_synthesis_child, args=(theirs, design_path), name="mascot-synthesis",
                                 daemon=True)
        self._proc.start()
        theirs.close()
        self._screen = screen
        self._task = screen.start("synthesis of the proof's constants (second process)")

    def result(self) -> dict[str, Any]:
        """The section's data; the child's exception is raised here."""
        try:
            try:
                ok, value = self._conn.recv()
            except EOFError:
                raise RuntimeError(f"the synthesis process ended with exit code {self._proc.exitcode}") from None
        finally:
            self._screen.done(self._task)
            self._task = None
        self._proc.join()
        if not ok:
            raise value
        return value

    def stop(self) -> None:
        """End the child if it still runs (ours, by its handle) and close the pipe."""
        if self._task is not None:
            self._screen.done(self._task)
            self._task = None
        if self._proc.is_alive():
            self._proc.terminate()
        self._proc.join()
        self._conn.close()
