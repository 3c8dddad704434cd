"""The work behind ``mascot report``: options -> the report's sections -> one PDF.

The sections live in :mod:`mascot.reports`: the simulation section
(:mod:`mascot.reports.simulation_section`; the design's horizon and step, fixed-step
RK4 on CasADi or the compiled simulator), the "Generated code" section
(:mod:`mascot.reports.codegen_section`, when a C compiler is available), the synthesis
section and one "Sweep" section per ``--sweep`` results file
(:mod:`mascot.reports.sweep_section`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Callable

from mascot.design.errors import UsageError

__all__ = ["run_report"]


def run_report(design_path: Path | None, out: Path | None, *, force: bool, simulate: bool, backend: str,
               progress: Callable[[str, float, float], None] | None = None,
               sweeps: Sequence[Path] = ()) -> tuple[Path, dict[str, Any]]:
    """Write the report; return (path, its data).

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
        Simulation backend, one of :data:`mascot.simulate.backends.BACKENDS`.
    progress : callable(label, t, t_final), optional
        Called as the simulations advance.
    sweeps : sequence of Path
        Sweep results files (``mascot sweep -o``), each summarised in the Sweep section.
        They are read and checked before anything runs.

    Raises
    ------
    DesignError
        On bad input (``--sweep`` for a results file that is missing or not one).
    """
    from mascot.design.loader import load_design
    from mascot.reports.build import build_report
    from mascot.reports.sweep_section import read_results, sweep_section
    from mascot.design.files import check_writable
    from mascot.reports.simulation_section import simulation_section
    from mascot.simulate.backends import check_backend

    from .simulate_cmd import sanitise

    design = load_design(design_path)
    check_backend(design, backend, "rk4")
    text = design.text
    out = Path(out) if out is not None else Path(f"{sanitise(design.name)}-report.pdf")
    if out.exists() and not force:
        raise UsageError(f"{out} exists; use --force to overwrite it", option="--output")
    check_writable(out, option="--output")  # before the simulations, not after them
    tables = [read_results(p) for p in sweeps]  # bad --sweep input fails before the simulations run
    from mascot.reports.codegen_section import report_section

    sim = (lambda work: simulation_section(design, work, progress, backend)) if simulate else None
    gen = (lambda work: report_section(design)) if simulate else None
    from mascot.reports.synthesis_section import synthesis_section

    data = build_report(design, text, out, force=force, simulation=sim, codegen=gen,
                        synthesis=lambda work: synthesis_section(design),
                        sweeps=[lambda work, t=t, i=i: sweep_section(t, work, i) for i, t in enumerate(tables, 1)])
    return out, data
